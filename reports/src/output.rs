use std::fs;
use std::path::{Path, PathBuf};

use crate::{Error, Exporter};

/// Writes one output file (`std::fs::write`; tests put a failing writer in its place).
type FileWriter = fn(&Path, &[u8]) -> std::io::Result<()>;

/// An output directory written atomically.
///
/// [`OutputDir::write`] takes an exclusive lock on the destination's parent directory (a second
/// `ident` writing there waits for the first), removes what a killed writer left beside the
/// destination (`.NAME.staging-*`, `.NAME.old-*`), renders every exporter (side by side, one
/// thread each) into a staging directory beside the destination (`.NAME.staging-PID`), and puts
/// it in place: on Linux by exchanging it with the previous directory in one step
/// (`renameat2(RENAME_EXCHANGE)`), so that the destination is at every instant either the
/// previous complete directory or the new one, whenever the process is killed; elsewhere by
/// moving the previous one aside first. The previous directory is removed last. If any exporter
/// or write fails, the staging directory is removed and the destination is left exactly as it
/// was.
#[derive(Debug, Clone)]
pub struct OutputDir {
    dest: PathBuf,
    write_file: FileWriter,
}

impl OutputDir {
    /// An output directory at `dest` (created on [`write`](Self::write), with its parents).
    pub fn new(dest: impl AsRef<Path>) -> Self {
        OutputDir {
            dest: dest.as_ref().to_path_buf(),
            write_file: |path, bytes| fs::write(path, bytes),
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
        let _lock = lock_dir(&parent)?;
        remove_leftovers(&parent, &name);
        let pid = std::process::id();
        let staging = parent.join(format!(".{name}.staging-{pid}"));
        fs::create_dir(&staging).map_err(|source| Error::Io {
            path: staging.clone(),
            action: "creating the staging directory",
            source,
        })?;
        let result = self
            .fill(&staging, exporters)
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
    /// the first failure in exporter order is returned. A failed write names the file as it
    /// would be in the destination.
    fn fill(&self, staging: &Path, exporters: &[&dyn Exporter]) -> Result<(), Error> {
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
            (self.write_file)(&path, &bytes).map_err(|source| Error::Io {
                path: self.dest.join(exporter.file_name()),
                action: "writing an output file",
                source,
            })?;
        }
        Ok(())
    }

    fn swap_in(&self, staging: &Path, parent: &Path, name: &str, pid: u32) -> Result<(), Error> {
        match fs::symlink_metadata(&self.dest) {
            Ok(meta) if meta.is_dir() => {
                if exchange(staging, &self.dest).is_ok() {
                    // The staging path now holds the previous directory.
                    let _ = fs::remove_dir_all(staging);
                    return Ok(());
                }
                let old = parent.join(format!(".{name}.old-{pid}"));
                fs::rename(&self.dest, &old).map_err(|source| Error::Io {
                    path: self.dest.clone(),
                    action: "moving the previous output directory aside",
                    source,
                })?;
                if let Err(source) = fs::rename(staging, &self.dest) {
                    let _ = fs::rename(&old, &self.dest);
                    return Err(Error::Io {
                        path: self.dest.clone(),
                        action: "renaming the staging directory into place",
                        source,
                    });
                }
                let _ = fs::remove_dir_all(&old);
                Ok(())
            }
            Ok(_) => Err(Error::Io {
                path: self.dest.clone(),
                action: "replacing the output directory",
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "a file (not a directory) is in the way",
                ),
            }),
            Err(_) => fs::rename(staging, &self.dest).map_err(|source| Error::Io {
                path: self.dest.clone(),
                action: "renaming the staging directory into place",
                source,
            }),
        }
    }
}

/// An exclusive advisory lock on directory `dir`, held until the file is dropped (Unix; on other
/// systems no lock is taken and concurrent writers to one destination are not serialised).
fn lock_dir(dir: &Path) -> Result<Option<fs::File>, Error> {
    if !cfg!(unix) {
        return Ok(None);
    }
    let io = |source| Error::Io {
        path: dir.to_path_buf(),
        action: "locking the parent of the output directory",
        source,
    };
    let f = fs::File::open(dir).map_err(io)?;
    f.lock().map_err(io)?;
    Ok(Some(f))
}

/// Removes the staging and set-aside directories of `name` that a writer killed part-way left in
/// `parent`. Called under the parent's lock, so no live writer owns them.
fn remove_leftovers(parent: &Path, name: &str) {
    let (staging, old) = (format!(".{name}.staging-"), format!(".{name}.old-"));
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(n) = file_name.to_str() else {
            continue;
        };
        let tail = n.strip_prefix(&staging).or_else(|| n.strip_prefix(&old));
        if tail.is_some_and(|t| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit())) {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// Swaps the directories `a` and `b` in one step (Linux `renameat2(RENAME_EXCHANGE)`); an error
/// where the system or the file system cannot.
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fixed<'a>(&'static str, &'a [u8]);
    impl Exporter for Fixed<'_> {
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

    /// A temporary directory holding `report/` as a first write left it (`a.txt` = "one").
    fn written_once() -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        OutputDir::new(&out)
            .write(&[&Fixed("a.txt", b"one")])
            .unwrap();
        (tmp, out)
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
        let (tmp, out) = written_once();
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
    fn what_a_killed_writer_left_is_removed_by_the_next_write() {
        let (tmp, out) = written_once();
        // A writer killed while filling its staging directory, and one killed between moving
        // the previous directory aside and renaming its own into place; an unrelated entry.
        for left in [".report.staging-4242", ".report.old-77", ".report.notes"] {
            fs::create_dir(tmp.path().join(left)).unwrap();
            fs::write(tmp.path().join(left).join("x"), b"x").unwrap();
        }
        OutputDir::new(&out)
            .write(&[&Fixed("b.txt", b"two")])
            .unwrap();
        assert_eq!(entries(&out), vec!["b.txt"]);
        assert_eq!(entries(tmp.path()), vec![".report.notes", "report"]);
    }

    #[test]
    fn a_full_disk_is_an_error_naming_the_file_and_the_previous_output_stays() {
        let (tmp, out) = written_once();
        let mut dir = OutputDir::new(&out);
        dir.write_file = |path, bytes| {
            if path.ends_with("c.txt") {
                Err(std::io::Error::from(std::io::ErrorKind::StorageFull))
            } else {
                fs::write(path, bytes)
            }
        };
        let err = dir
            .write(&[&Fixed("b.txt", b"two"), &Fixed("c.txt", b"three")])
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(&out.join("c.txt").display().to_string()) && text.contains("space"),
            "{text}"
        );
        assert_eq!(entries(&out), vec!["a.txt"]);
        assert_eq!(fs::read(out.join("a.txt")).unwrap(), b"one");
        assert_eq!(entries(tmp.path()), vec!["report"]);
    }

    #[test]
    fn concurrent_writers_leave_one_complete_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        const WRITERS: usize = 8;
        let contents: Vec<Vec<u8>> = (0..WRITERS)
            .map(|w| format!("writer {w}").into_bytes())
            .collect();
        std::thread::scope(|scope| {
            for c in &contents {
                let out = &out;
                scope.spawn(move || {
                    let (a, b) = (Fixed("a.txt", c), Fixed("b.txt", c));
                    for _ in 0..5 {
                        OutputDir::new(out).write(&[&a, &b]).unwrap();
                    }
                });
            }
        });
        assert_eq!(entries(&out), vec!["a.txt", "b.txt"]);
        let (a, b) = (
            fs::read(out.join("a.txt")).unwrap(),
            fs::read(out.join("b.txt")).unwrap(),
        );
        assert_eq!(a, b, "the files of one writer, not a mix");
        assert!(contents.contains(&a));
        assert_eq!(entries(tmp.path()), vec!["report"]);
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
