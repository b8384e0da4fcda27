use serde::{Deserialize, Serialize};

/// The schema tag of `summary.json`.
pub const SCHEMA: &str = "ident.summary/1";

/// `summary.json`: the contract read by other tools (DESIGN.md §4).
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
    /// Damping from free decays.
    pub decays: Vec<DecayResult>,
    /// Violin modes found in the FRFs.
    pub violin: Vec<ViolinResult>,
    /// Fit diagnostics, `None` when no model was fitted.
    pub fit: Option<FitSummary>,
    /// Quality problems, in the order they were found.
    pub warnings: Vec<WarningEntry>,
}

impl Summary {
    /// An empty summary of the named experiment.
    pub fn new(experiment: impl Into<String>) -> Self {
        Summary {
            schema: SCHEMA.to_string(),
            experiment: experiment.into(),
            runs: Vec::new(),
            frf: Vec::new(),
            links: Vec::new(),
            modes: Vec::new(),
            decays: Vec::new(),
            violin: Vec::new(),
            fit: None,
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
}

/// Stiffness and damping of one link.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkResult {
    /// The link name.
    pub name: String,
    /// Predicted (design) stiffness, N/m.
    pub k_pred_n_per_m: Option<f64>,
    /// Fitted stiffness, N/m.
    pub k_fit_n_per_m: Option<f64>,
    /// k_fit / k_pred.
    pub correction: Option<f64>,
    /// One standard deviation of `correction`.
    pub correction_std: Option<f64>,
    /// The series attachment stiffness implied by 1/k_fit = 1/k_pred + 1/k_a, N/m; `None` when the
    /// fitted link is not softer than predicted.
    pub k_attach_n_per_m: Option<f64>,
    /// Predicted damping ratio.
    pub zeta_pred: Option<f64>,
    /// Fitted damping ratio.
    pub zeta_fit: Option<f64>,
    /// One standard deviation of `zeta_fit`.
    pub zeta_fit_std: Option<f64>,
}

/// One mode, as predicted, fitted and measured.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModeResult {
    /// 1-based mode index, in order of predicted frequency.
    pub index: usize,
    /// Predicted natural frequency, Hz.
    pub f_pred_hz: Option<f64>,
    /// Predicted damping ratio.
    pub zeta_pred: Option<f64>,
    /// Natural frequency of the fitted model, Hz.
    pub f_fit_hz: Option<f64>,
    /// Damping ratio of the fitted model.
    pub zeta_fit: Option<f64>,
    /// Natural frequency measured from the FRFs without a physical model, Hz.
    pub f_meas_hz: Option<f64>,
    /// Damping ratio measured from the FRFs without a physical model.
    pub zeta_meas: Option<f64>,
}

/// Damping from one free decay of one channel.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DecayResult {
    /// The run name.
    pub run: String,
    /// The channel analysed.
    pub channel: String,
    /// Frequency of the decaying mode, Hz.
    pub f_hz: Option<f64>,
    /// Damping ratio from the best estimator.
    pub zeta: Option<f64>,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// The estimator that gave `zeta` (e.g. `hilbert-envelope`).
    pub method: Option<String>,
}

/// A violin mode (or an unexplained peak) found in the FRFs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ViolinResult {
    /// The wire it belongs to; `None` for a peak no wire explains.
    pub link: Option<String>,
    /// Violin order (1 = first); `None` for an unexplained peak.
    pub order: Option<u32>,
    /// Predicted frequency, Hz.
    pub f_pred_hz: Option<f64>,
    /// Measured frequency, Hz.
    pub f_meas_hz: Option<f64>,
    /// Measured damping ratio.
    pub zeta_meas: Option<f64>,
    /// Standard deviation of `f_meas_hz` when the fit refined it, Hz (extension; absent in
    /// older files).
    #[serde(default)]
    pub f_meas_std_hz: Option<f64>,
    /// Standard deviation of `zeta_meas` when the fit refined it (extension).
    #[serde(default)]
    pub zeta_meas_std: Option<f64>,
    /// The wire's fitted coupling ε of its violin modes into its axial stiffness (PHYSICS.md §2;
    /// extension; shared by the wire's orders).
    #[serde(default)]
    pub coupling: Option<f64>,
    /// Standard deviation of `coupling` (extension).
    #[serde(default)]
    pub coupling_std: Option<f64>,
}

/// Diagnostics of the model fit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Whether the optimiser met its convergence criterion.
    pub converged: bool,
    /// Optimiser iterations.
    pub iterations: u32,
    /// Final weighted cost (half the sum of squared weighted residuals).
    pub cost: f64,
    /// RMS of the unweighted complex-log residuals.
    pub rms_log_residual: f64,
    /// Every free parameter of the fit (an extension of the contract: absent in older files).
    #[serde(default)]
    pub params: Vec<FitParamResult>,
}

/// One free parameter of the fit, in the model's units (`wire1.stiffness` in N/m,
/// `stiffness.scale` of an `mck` model as a factor of its matrix). `null` where the data do not
/// determine it or the fit is not usable.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FitParamResult {
    /// The parameter name (`stiffness.shared` for a shared correction).
    pub name: String,
    /// The nominal (design) value.
    pub nominal: f64,
    /// The fitted value.
    pub value: Option<f64>,
    /// Its standard deviation.
    pub std: Option<f64>,
    /// value / nominal.
    pub factor: Option<f64>,
    /// Standard deviation of `factor`.
    pub factor_std: Option<f64>,
    /// The fit ended on a bound of this parameter.
    pub at_bound: bool,
}

/// A quality problem: a machine-readable code and a message that says what to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarningEntry {
    /// A stable kebab-case code, e.g. `low-coherence`.
    pub code: String,
    /// The human-readable message.
    pub message: String,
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
