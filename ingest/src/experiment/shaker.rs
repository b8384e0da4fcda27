//! `[shaker]`: what the exciter may do, for `ident plan` (every key optional; the table too,
//! in which case the plan takes the limits from the recorded runs).

use identify::{AmplitudeLimit, ShakerLimits};

use crate::error::{Error, Result};
use crate::walk::{Rule, Tbl};

const SHAKER_KEYS: &[&str] = &["amplitude", "stroke_m", "max_test_s"];

/// `[shaker]` as given: the limits, and which of them the manifest states.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ShakerSpec {
    /// The peak input amplitude per frequency (`amplitude`), if given.
    pub amplitude: Option<AmplitudeLimit>,
    /// The peak displacement of a base motion, m.
    pub stroke_m: Option<f64>,
    /// The whole test's time at most, s.
    pub max_test_s: Option<f64>,
}

impl ShakerSpec {
    /// The limits, with `amplitude` (e.g. read off the recorded runs) where the manifest gives
    /// none.
    pub fn limits_or(
        &self,
        amplitude: impl FnOnce() -> Option<AmplitudeLimit>,
    ) -> Option<ShakerLimits> {
        let amplitude = self.amplitude.clone().or_else(amplitude)?;
        Some(ShakerLimits {
            amplitude,
            stroke_m: self.stroke_m,
            max_test_s: self.max_test_s,
        })
    }
}

/// `amplitude` is one number (the same peak at every frequency) or breakpoints
/// `[[f_hz, peak], ...]` in increasing frequency, each peak holding from its frequency up.
pub(crate) fn parse_shaker(t: Tbl<'_>) -> Result<ShakerSpec> {
    t.check_keys(SHAKER_KEYS)?;
    let amplitude = if matches!(t.table.get("amplitude"), Some(toml::Value::Array(_))) {
        t.opt_pairs("amplitude")?
    } else {
        t.opt_f64("amplitude", Rule::Positive)?
            .map(|peak| vec![[0.0, peak]])
    };
    let amplitude = amplitude
        .map(|points| {
            let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p[0], p[1])).collect();
            AmplitudeLimit::from_breakpoints(&t.key_path("amplitude"), &pairs).map_err(|source| {
                Error::Model {
                    file: t.file.to_path_buf(),
                    path: t.key_path("amplitude"),
                    source,
                }
            })
        })
        .transpose()?;
    Ok(ShakerSpec {
        amplitude,
        stroke_m: t.opt_f64("stroke_m", Rule::Positive)?,
        max_test_s: t.opt_f64("max_test_s", Rule::Positive)?,
    })
}
