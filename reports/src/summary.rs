use serde::{Deserialize, Serialize};

pub use identify::{
    DecayResult, FitParamResult, FitSummary, LinkResult, MeasuredModeResult, ModeResult,
    ShapeEntry, ViolinResult,
};

/// The schema tag of `summary.json`.
pub const SCHEMA: &str = "ident.summary/1";

/// `summary.json`: the contract read by other tools (`docs/formats/outputs.md`).
///
/// Every value that was not identified is `None` (JSON `null`). Extra keys may be added in later
/// versions; existing keys never change meaning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The experiment name from `experiment.toml`.
    pub experiment: String,
    /// The runs that were analysed.
    pub runs: Vec<RunSummary>,
    /// One entry per output channel with a measured FRF.
    pub frf: Vec<ChannelFrfSummary>,
    /// Per-link stiffness and damping, predicted and fitted.
    pub links: Vec<LinkResult>,
    /// Modes: predicted, fitted and measured (nonparametric).
    pub modes: Vec<ModeResult>,
    /// Every mode the FRFs support, found without the model (`modes[].measured` points here).
    #[serde(default)]
    pub measured_modes: Vec<MeasuredModeResult>,
    /// Damping from free decays.
    pub decays: Vec<DecayResult>,
    /// Violin modes found in the FRFs.
    pub violin: Vec<ViolinResult>,
    /// Fit diagnostics, `None` when no model was fitted.
    pub fit: Option<FitSummary>,
    /// The measured modes of every band tested at several levels, followed from its lowest
    /// level to its highest (`identify::level_study`); absent when no band was.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub level_dependence: Vec<identify::ModeTrack>,
    /// Quality problems, in the order they were found.
    pub warnings: Vec<WarningEntry>,
}

/// Why a text is not a `summary.json` [`Summary::from_json`] accepts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SummaryError {
    /// Not JSON.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// The `schema` key is missing or another.
    #[error("schema: expected \"{SCHEMA}\", got {}", .got.as_ref().map_or("none".to_string(), |s| format!("\"{s}\"")))]
    Schema {
        /// The schema found, if any.
        got: Option<String>,
    },
    /// JSON of the right schema whose keys do not have the documented types.
    #[error("not an {SCHEMA} summary: {0}")]
    Shape(String),
}

impl Summary {
    /// Parses a `summary.json` (what `ident compare` reads): the schema is checked first, so a
    /// file of another kind says so rather than which key it lacks.
    pub fn from_json(text: &str) -> Result<Summary, SummaryError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| SummaryError::Json(e.to_string()))?;
        let schema = value.get("schema").and_then(|s| s.as_str());
        if schema != Some(SCHEMA) {
            return Err(SummaryError::Schema {
                got: schema.map(str::to_string),
            });
        }
        serde_json::from_value(value).map_err(|e| SummaryError::Shape(e.to_string()))
    }

    /// An empty summary of the named experiment.
    pub fn new(experiment: impl Into<String>) -> Self {
        Summary {
            schema: SCHEMA.to_string(),
            experiment: experiment.into(),
            runs: Vec::new(),
            frf: Vec::new(),
            links: Vec::new(),
            modes: Vec::new(),
            measured_modes: Vec::new(),
            decays: Vec::new(),
            violin: Vec::new(),
            fit: None,
            level_dependence: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

/// One analysed run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run name.
    pub name: String,
    /// The run kind as written in `experiment.toml` (`periodic-chirp`, `noise`, `sweep`, `free-decay`).
    pub kind: String,
    /// Sample rate in Hz.
    pub sample_rate_hz: f64,
    /// Number of samples per channel.
    pub n_samples: u64,
    /// The channels recorded, in storage order.
    pub channels: Vec<String>,
    /// The RMS of the input channel over the run, in its unit: the run's level.
    #[serde(default)]
    pub input_rms: Option<f64>,
    /// The nonlinear distortion of a run whose periodic input leaves lines of its band
    /// unexcited (odd and random-grid multisines); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<DistortionSummary>,
    /// A sweep run's law, direction and rate, read off its input; absent for other runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<dsp::SweepLaw>,
    /// An impact run's hits and what each was found to be; absent for other runs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hits: Vec<dsp::Hit>,
    /// A period-locked run's noise per channel, the input first (`dsp::RunFrfs::noise`);
    /// absent for other runs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub noise: Vec<ChannelNoiseEntry>,
}

/// `runs[].noise[]`: one channel's white-noise level read off the spread between periods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelNoiseEntry {
    /// The channel.
    pub channel: String,
    /// One-sided amplitude spectral density, in the channel's unit per √Hz.
    pub asd: f64,
}

/// `runs[].distortion`: the excitation grid of a sparse periodic run and each output's
/// distortion at its detection lines (`dsp::NonlinearDistortion`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistortionSummary {
    /// Periods averaged (after the dropped transient).
    pub n_periods: usize,
    /// Every excited line is an odd harmonic of the period.
    pub odd_grid: bool,
    /// Excited lines in the analysed band.
    pub excited_lines: usize,
    /// Unexcited (detection) lines in the analysed band.
    pub detection_lines: usize,
    /// Per output channel.
    pub channels: Vec<ChannelDistortionSummary>,
}

/// One output's distortion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelDistortionSummary {
    /// The output channel.
    pub channel: String,
    /// The noise at the excited lines relative to the output there, dB.
    pub noise_db: f64,
    /// One entry per class of detection lines.
    pub levels: Vec<dsp::DetectionLevel>,
}

impl DistortionSummary {
    /// The summary of `d`.
    pub fn of(d: &dsp::NonlinearDistortion) -> DistortionSummary {
        let count = |excited: bool| {
            d.class
                .iter()
                .filter(|c| (**c == dsp::LineClass::Excited) == excited)
                .count()
        };
        DistortionSummary {
            n_periods: d.n_periods,
            odd_grid: d.class.contains(&dsp::LineClass::Odd)
                || d.class.contains(&dsp::LineClass::Even),
            excited_lines: count(true),
            detection_lines: count(false),
            channels: d
                .channels
                .iter()
                .map(|c| ChannelDistortionSummary {
                    channel: c.channel.clone(),
                    noise_db: c.noise_db,
                    levels: c.levels.clone(),
                })
                .collect(),
        }
    }
}

/// The measured FRF of one output channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelFrfSummary {
    /// The output channel.
    pub channel: String,
    /// The runs that contributed to the stitched FRF.
    pub bands: Vec<String>,
    /// Lowest frequency line of the stitched FRF, Hz.
    pub f_min_hz: f64,
    /// Highest frequency line of the stitched FRF, Hz.
    pub f_max_hz: f64,
    /// Number of frequency lines.
    pub n_lines: usize,
    /// Median coherence over the stitched lines, `None` when there are no lines.
    pub median_coherence: Option<f64>,
    /// The modal synthesis' error `Σ|H − Ĥ|² / Σ|H|²` over the analysis lines (`Ĥ` rebuilt
    /// from the measured modes and residual terms); `None` without measured modes.
    #[serde(default)]
    pub synthesis_error: Option<f64>,
    /// The modal synthesis' correlation `|Σ H·conj(Ĥ)|² / (Σ|H|² · Σ|Ĥ|²)`; `None` without
    /// measured modes.
    #[serde(default)]
    pub synthesis_correlation: Option<f64>,
}

/// A quality problem: a machine-readable code and a message that says what to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarningEntry {
    /// A stable kebab-case code, e.g. `low-coherence`.
    pub code: String,
    /// The human-readable message.
    pub message: String,
}

/// A `level-dependent` warning for every followed mode that moved with the level by more than
/// [`identify::LEVEL_SIGMA`] (in `summary.json` and `compare.json` alike).
pub fn level_warnings(tracks: &[identify::ModeTrack]) -> Vec<WarningEntry> {
    tracks
        .iter()
        .filter_map(identify::ModeTrack::warning)
        .map(|message| WarningEntry {
            code: "level-dependent".into(),
            message,
        })
        .collect()
}

/// `frf-summary.json`, written by `ident frf`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrfSummary {
    /// Always `ident.frf-summary/1`.
    pub schema: String,
    /// The experiment name.
    pub experiment: String,
    /// The runs whose FRFs were computed.
    pub runs: Vec<RunSummary>,
    /// Per output channel.
    pub channels: Vec<ChannelFrfSummary>,
    /// Quality problems.
    pub warnings: Vec<WarningEntry>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unidentified_values_are_null_and_schema_is_tagged() {
        let mut s = Summary::new("three-mass");
        s.links.push(LinkResult {
            name: "wire1".into(),
            k_pred_n_per_m: Some(5.35e5),
            ..Default::default()
        });
        let v: serde_json::Value = serde_json::to_value(&s).unwrap();
        assert_eq!(v["schema"], "ident.summary/1");
        assert_eq!(v["fit"], serde_json::Value::Null);
        assert_eq!(v["links"][0]["k_fit_n_per_m"], serde_json::Value::Null);
        assert_eq!(v["links"][0]["k_pred_n_per_m"], 5.35e5);
        for key in [
            "runs", "frf", "links", "modes", "decays", "violin", "fit", "warnings",
        ] {
            assert!(v.get(key).is_some(), "missing key {key}");
        }
        let back: Summary = serde_json::from_value(v).unwrap();
        assert_eq!(back, s);
    }
}

#[cfg(test)]
mod from_json_tests {
    use super::*;

    #[test]
    fn a_summary_reads_back_and_other_texts_say_what_they_are() {
        let s = Summary::new("three-mass");
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(Summary::from_json(&text).unwrap(), s);
        assert!(matches!(
            Summary::from_json("{not json"),
            Err(SummaryError::Json(_))
        ));
        let e = Summary::from_json(r#"{"schema": "ident.compare/1"}"#).unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"schema: expected "ident.summary/1", got "ident.compare/1""#
        );
        let e = Summary::from_json("[1, 2]").unwrap_err();
        assert_eq!(
            e.to_string(),
            r#"schema: expected "ident.summary/1", got none"#
        );
        let e = Summary::from_json(r#"{"schema": "ident.summary/1", "runs": 3}"#).unwrap_err();
        assert!(matches!(e, SummaryError::Shape(_)), "{e}");
    }
}
