//! `[[run]]`: the recorded runs and their excitation.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use strum::{Display, EnumString, IntoStaticStr, VariantNames};

use super::unique;
use crate::error::{Error, Result};
use crate::walk::{Rule, Tbl};

/// The excitation of a run.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Display, EnumString, IntoStaticStr, VariantNames,
)]
#[strum(serialize_all = "kebab-case")]
pub enum RunKind {
    /// A periodic excitation: chirps and multisines (synchronous averaging when the period is
    /// known or detected).
    PeriodicChirp,
    /// Broadband noise.
    Noise,
    /// A sine sweep.
    Sweep,
    /// Hammer hits (one or several in the record).
    Impact,
    /// A free decay (no excitation band).
    FreeDecay,
}

impl RunKind {
    /// Whether the run gives an FRF (every kind but the free decay).
    pub fn gives_frf(self) -> bool {
        self != RunKind::FreeDecay
    }
}

/// One `[[run]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Unique name.
    pub name: String,
    /// The recording, as written in the manifest (relative to the experiment directory).
    pub file: PathBuf,
    /// The recording resolved against the experiment directory.
    pub path: PathBuf,
    /// The excitation kind.
    pub kind: RunKind,
    /// Excitation band `[lo, hi]` in Hz (not for free decays).
    pub band_hz: Option<[f64; 2]>,
    /// Excitation period in s, when known.
    pub period_s: Option<f64>,
    /// Sample rate in Hz for tables without `time_s`.
    pub sample_rate_hz: Option<f64>,
}

const RUN_KEYS: &[&str] = &[
    "name",
    "file",
    "kind",
    "band_hz",
    "period_s",
    "sample_rate_hz",
];

/// Every `[[run]]`; each recording must exist (resolved against `dir`).
pub(crate) fn parse_runs(t: Tbl<'_>, dir: &Path) -> Result<Vec<RunSpec>> {
    let mut runs = Vec::new();
    let mut seen = BTreeMap::new();
    for r in t.array_of_tables("run")? {
        let r = r.view();
        r.check_keys(RUN_KEYS)?;
        let name = r.req_name("name")?;
        unique(&mut seen, r, "name", &name)?;
        let file = PathBuf::from(r.req_str("file")?);
        let kind: RunKind = r.req_choice("kind")?;
        let band_hz = r.opt_band("band_hz")?;
        // An impact run's band is read off its force when not given.
        if band_hz.is_none() && kind.gives_frf() && kind != RunKind::Impact {
            return Err(r.missing(
                "band_hz",
                Some(format!(
                    "{kind} runs give the excitation band [lo, hi] in Hz"
                )),
            ));
        }
        let period_s = r.opt_f64("period_s", Rule::Positive)?;
        let sample_rate_hz = r.opt_f64("sample_rate_hz", Rule::Positive)?;
        let path = dir.join(&file);
        if !path.is_file() {
            return Err(Error::RunFileMissing {
                file: r.file.to_path_buf(),
                path: r.key_path("file"),
                resolved: path,
            });
        }
        runs.push(RunSpec {
            name,
            file,
            path,
            kind,
            band_hz,
            period_s,
            sample_rate_hz,
        });
    }
    Ok(runs)
}
