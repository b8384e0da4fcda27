//! The results of the model stage, as `summary.json` carries them (its `links`, `modes`,
//! `violin` and `fit` entries; the file's contract is in `docs/formats/outputs.md`).
//!
//! A value that was not identified is `None` (JSON `null`), never a made-up number. Fields
//! added after the first version of the contract carry `#[serde(default)]`, so older files
//! still read.

use serde::{Deserialize, Serialize};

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
    /// The systematic part of `correction_std` (in quadrature): what the uncertainty of the
    /// parameters the fit holds (masses given with `mass_std_kg`) leaves on it. Absent when the
    /// manifest declares no such uncertainty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction_std_systematic: Option<f64>,
    /// The systematic part of `zeta_fit_std`, likewise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta_fit_std_systematic: Option<f64>,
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
    /// One standard deviation of `f_fit_hz`, from the fitted parameters' covariance by the
    /// delta method (extension; absent in older files).
    #[serde(default)]
    pub f_fit_std_hz: Option<f64>,
    /// Natural frequency measured from the FRFs without a physical model, Hz.
    pub f_meas_hz: Option<f64>,
    /// Damping ratio measured from the FRFs without a physical model.
    pub zeta_meas: Option<f64>,
    /// The 1-based `index` of the measured mode (`measured_modes`) it is paired with.
    #[serde(default)]
    pub measured: Option<usize>,
}

/// A mode found in the FRFs with no model and no prior frequencies (a pole of the
/// nonparametric estimate).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasuredModeResult {
    /// 1-based, in order of frequency.
    pub index: usize,
    /// Damped natural frequency, Hz.
    pub f_hz: f64,
    /// One standard deviation of `f_hz`.
    pub f_std_hz: Option<f64>,
    /// Damping ratio.
    pub zeta: f64,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// The run (band) whose FRFs it was estimated from.
    pub band: Option<String>,
    /// Model orders of the estimate in which the pole was stable.
    pub stable_orders: usize,
    /// The mode shape: the pole's residue in every output channel, normalised to the largest
    /// (which is then 1 + 0i).
    pub shape: Vec<ShapeEntry>,
}

/// One output channel's entry of a mode shape.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ShapeEntry {
    /// The output channel.
    pub channel: String,
    /// Real part of the normalised residue.
    pub re: f64,
    /// Imaginary part of the normalised residue.
    pub im: f64,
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
    /// The wire's fitted coupling ε of its violin modes into its axial stiffness (docs/physics.md,
    /// "Violin modes"; extension; shared by the wire's orders).
    #[serde(default)]
    pub coupling: Option<f64>,
    /// Standard deviation of `coupling` (extension).
    #[serde(default)]
    pub coupling_std: Option<f64>,
}

/// Diagnostics of the model fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Whether the model describes the data; when `false`, the fitted values are not a result
    /// and `reason` says why (true in older files, which do not have it).
    #[serde(default = "accepted_by_default")]
    pub accepted: bool,
    /// Why the model was rejected.
    #[serde(default)]
    pub reason: Option<String>,
}

fn accepted_by_default() -> bool {
    true
}

impl Default for FitSummary {
    /// An empty, accepted fit.
    fn default() -> Self {
        FitSummary {
            converged: false,
            iterations: 0,
            cost: 0.0,
            rms_log_residual: 0.0,
            params: Vec::new(),
            accepted: true,
            reason: None,
        }
    }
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
