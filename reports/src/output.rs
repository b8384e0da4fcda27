use std::fs;
use std::path::{Path, PathBuf};

use crate::{Error, Exporter};

/// An output directory written atomically.
///
/// [`OutputDir::write`] renders every exporter (side by side, one thread each) into a staging
/// directory beside the destination (`.NAME.staging-PID`), then renames it into place. A previous directory at the destination is
/// moved aside first and removed only after the new one is in place. If any exporter fails, the
/// staging directory is removed and the destination is left exactly as it was.
#[derive(Debug, Clone)]
pub struct OutputDir {
    dest: PathBuf,
}

impl OutputDir {
    /// An output directory at `dest` (created on [`write`](Self::write), with its parents).
    pub fn new(dest: impl AsRef<Path>) -> Self {
        OutputDir {
            dest: dest.as_ref().to_path_buf(),
        }
    }

    /// The destination path.
    pub fn path(&self) -> &Path {
        &self.dest
    }

    /// Renders every exporter and moves the finished directory into place.
    pub fn write(&self, exporters: &[&dyn Exporter]) -> Result<(), Error> {
        let (parent, name) = self.split()?;
        fs::create_dir_all(&parent).map_err(|source| Error::Io {
            path: parent.clone(),
            action: "creating the parent of the output directory",
            source,
        })?;
        let pid = std::process::id();
        let staging = parent.join(format!(".{name}.staging-{pid}"));
        let _ = fs::remove_dir_all(&staging);
        fs::create_dir(&staging).map_err(|source| Error::Io {
            path: staging.clone(),
            action: "creating the staging directory",
            source,
        })?;
        let result = Self::fill(&staging, exporters)
            .and_then(|()| self.swap_in(&staging, &parent, &name, pid));
        if result.is_err() {
            let _ = fs::remove_dir_all(&staging);
        }
        result
    }

    fn split(&self) -> Result<(PathBuf, String), Error> {
        let name = self
            .dest
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| Error::Io {
                path: self.dest.clone(),
                action: "choosing the output directory",
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "the output path must end in a directory name",
                ),
            })?
            .to_string();
        let parent = match self.dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok((parent, name))
    }

    /// Renders the exporters side by side (one thread each), then writes their files in order;
    /// the first failure in exporter order is returned.
    fn fill(staging: &Path, exporters: &[&dyn Exporter]) -> Result<(), Error> {
        let rendered: Vec<Result<Vec<u8>, Error>> = std::thread::scope(|scope| {
            let handles: Vec<_> = exporters
                .iter()
                .map(|exporter| scope.spawn(move || exporter.serialize()))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                })
                .collect()
        });
        for (exporter, bytes) in exporters.iter().zip(rendered) {
            let bytes = bytes?;
            let path = staging.join(exporter.file_name());
            fs::write(&path, bytes).map_err(|source| Error::Io {
                path,
                action: "writing an output file",
                source,
            })?;
        }
        Ok(())
    }

    fn swap_in(&self, staging: &Path, parent: &Path, name: &str, pid: u32) -> Result<(), Error> {
        let old = parent.join(format!(".{name}.old-{pid}"));
        let had_old = match fs::symlink_metadata(&self.dest) {
            Ok(meta) if meta.is_dir() => {
                let _ = fs::remove_dir_all(&old);
                fs::rename(&self.dest, &old).map_err(|source| Error::Io {
                    path: self.dest.clone(),
                    action: "moving the previous output directory aside",
                    source,
                })?;
                true
            }
            Ok(_) => {
                return Err(Error::Io {
                    path: self.dest.clone(),
                    action: "replacing the output directory",
                    source: std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        "a file (not a directory) is in the way",
                    ),
                });
            }
            Err(_) => false,
        };
        if let Err(source) = fs::rename(staging, &self.dest) {
            if had_old {
                let _ = fs::rename(&old, &self.dest);
            }
            return Err(Error::Io {
                path: self.dest.clone(),
                action: "renaming the staging directory into place",
                source,
            });
        }
        if had_old {
            let _ = fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fixed(&'static str, &'static [u8]);
    impl Exporter for Fixed {
        fn file_name(&self) -> &str {
            self.0
        }
        fn serialize(&self) -> Result<Vec<u8>, Error> {
            Ok(self.1.to_vec())
        }
    }

    struct Failing;
    impl Exporter for Failing {
        fn file_name(&self) -> &str {
            "bad.json"
        }
        fn serialize(&self) -> Result<Vec<u8>, Error> {
            Err(Error::Serialize {
                file: "bad.json".into(),
                message: "refused".into(),
            })
        }
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_all_files_and_replaces_previous_output() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("nested").join("report");
        OutputDir::new(&out)
            .write(&[&Fixed("a.txt", b"one")])
            .unwrap();
        assert_eq!(fs::read(out.join("a.txt")).unwrap(), b"one");
        OutputDir::new(&out)
            .write(&[&Fixed("b.txt", b"two"), &Fixed("c.txt", b"three")])
            .unwrap();
        assert_eq!(entries(&out), vec!["b.txt", "c.txt"]);
        // Nothing but the destination remains beside it.
        assert_eq!(entries(&tmp.path().join("nested")), vec!["report"]);
    }

    #[test]
    fn a_failing_exporter_leaves_the_previous_output_untouched() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        OutputDir::new(&out)
            .write(&[&Fixed("a.txt", b"one")])
            .unwrap();
        let err = OutputDir::new(&out)
            .write(&[&Fixed("b.txt", b"two"), &Failing])
            .unwrap_err();
        assert!(err.to_string().contains("bad.json"), "{err}");
        assert_eq!(entries(&out), vec!["a.txt"]);
        assert_eq!(entries(tmp.path()), vec!["report"]);
    }

    #[test]
    fn a_failing_first_write_creates_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        assert!(OutputDir::new(&out).write(&[&Failing]).is_err());
        assert!(entries(tmp.path()).is_empty());
    }

    #[test]
    fn a_file_in_the_way_is_an_error() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        fs::write(&out, b"not a dir").unwrap();
        let err = OutputDir::new(&out)
            .write(&[&Fixed("a.txt", b"x")])
            .unwrap_err();
        assert!(err.to_string().contains("in the way"), "{err}");
        assert_eq!(fs::read(&out).unwrap(), b"not a dir");
    }
}
