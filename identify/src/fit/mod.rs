//! Fitting a physical model to measured FRFs (docs/physics.md, "The model fit" and "Stiffness
//! corrections").
//!
//! [`fit_model`] frees a chosen set of named model parameters ([`FitParams`]) and fits **all
//! output channels jointly** by weighted nonlinear least squares on the complex logarithm of the
//! FRF. For channel c and line j the two residuals are
//!
//! ```text
//! r_re = w_cj · (ln|H_model| − ln|H_meas|)
//! r_im = w_cj · wrap(arg H_model − arg H_meas)          wrap to (−π, π]
//! ```
//!
//! with w_cj = 1/ε_cj, ε the random error of H1 (docs/physics.md, "Spectral estimation": the relative error of |H| and,
//! about equally, the standard deviation of the phase in radians), so that for a correct model
//! each residual is about N(0, 1). The cost is ½Σr².
//!
//! # Parameters
//! The optimiser works on x = ln(value / reference) for each free parameter (a stiffness
//! correction factor c = k_fit/k_pred is e^x), which keeps values positive and makes factors of
//! 0.5 and 2 equally far from 1. A *shared* parameter moves several model parameters by the same
//! factor. The Jacobian is analytic: d ln H/dx = (dH/dp)/H · dp/dx, with dH/dp from the model's
//! dZ/dp and dr/dp (`Model::dynamic_system_derivative`). When a model's Z(ω) and r(ω) are
//! quadratic polynomials in ω (every lumped chain or M/B/K model), the FRF and its derivatives are
//! evaluated from the polynomial coefficients with a small in-place complex LU per line; a
//! parameter's dZ/dp touches only a few entries, so dH/dp = Z⁻¹(dr − dZ·x) takes only the
//! columns of Z⁻¹ at the rows it touches. Other models (violin coupling, continuous links) are
//! evaluated line by line from `Model::dynamic_system` with one LU per line shared by every
//! parameter whose derivative is analytic, and `Model::frf_derivative` for the others. Buffers
//! are reused between evaluations; JᵀJ and Jᵀr use faer's matrix-product kernels.
//!
//! Parameters beyond the selection ([`FitConfig::extra`]) are freed the same way: `ident run`
//! refits a chain with the couplings of the violin modes it found
//! ([`crate::violin_couplings`]), freeing each wire's coupling and each detected mode's frequency
//! and damping.
//!
//! # Start (frequency-based model updating)
//! The nominal model can be 30–50 % off, enough for lightly damped peaks to pass each other, which
//! traps an FRF fit in a local minimum. The fit therefore starts from the measured modes
//! ([`MeasuredMode`]): they are matched to the model's undamped modes in frequency order, the
//! stiffness-like parameters are solved by Gauss–Newton on the eigenvalue sensitivities
//! dλ/dp = φᵀ(dK/dp − λ dM/dp)φ (φ mass-normalised) so that the model's natural frequencies fall
//! on the measured ones, and the damping parameters are solved from the measured modal damping
//! ratios with ζ_m ≈ φᵀBφ/(2ω_m) + φᵀK_lossφ/(2ω_m²). Only then is the full FRF fit run.
//!
//! # Weights
//! Each line's error is split into an output-noise part, absolute (the output power not coherent
//! with the input, over the input power: (1 − q)·(ε·|H_meas|)²), and an input-noise part, relative
//! (q·ε²), with q the line's input share ([`FitChannel::input_share`]; q = 0 when not known).
//! Both are smooth in frequency and are averaged over neighbouring lines of the same recording
//! (each line's estimate has only 2(M − 1) degrees of freedom). The weight is w = 1/ε_model with
//! ε_model² = out/|H|² + in. The first fit takes |H| = |H_meas|; the measured magnitude is not
//! independent of its own noise, and thousands of lines weighted by it bias the fit by about one
//! standard deviation. The fit is therefore repeated with |H| = |H_model| at the previous
//! optimum (clamped to a factor 3 of |H_meas|) until the Gauss–Newton step under the new weights
//! moves no parameter by more than 1 % of its standard deviation (at most [`REWEIGHT_PASSES`]
//! passes).
//!
//! # Uncertainties and diagnostics
//! With input shares known (period-locked runs) the covariance of x is A⁻¹(JᵀΣJ)A⁻¹·s² with
//! A = JᵀJ, J the weighted Jacobian at the optimum, Σ the correlation of the weighted residuals
//! (√(q_a q_b) between two channels of one line from the same recording: the input's noise enters
//! both; `diagnostics::covariance_correlated`) and s² = max(1, reduced χ²), reduced χ² =
//! Σr²/(m − n) (m residuals, n parameters). Otherwise it is the cluster-robust sandwich (CR3,
//! `diagnostics::covariance_robust`, clusters of adjacent lines with all their channels), never
//! below s²(JᵀJ)⁻¹. Standard deviations of values and factors follow by the delta method
//! (σ_value = value·σ_x). Directions that the data do not determine (eigenvalues of the scaled
//! JᵀJ below 1e-12 of the largest) give an infinite standard deviation. Problems are returned as
//! [`FitWarning`] values.
//!
//! Parameters the fit holds but knows only to ±σ_ν ([`FitConfig::consider`], e.g. a mass weighed
//! to ±2 %) add a systematic part (the "consider covariance" of orbit determination): at the
//! optimum a change δν moves the fitted x by G δν, G = −A⁻¹Jᵀ(∂r/∂ν) (the Gauss–Newton step
//! that the shifted residuals ask for), so the covariance of x gains G C_ν Gᵀ (C_ν = diag(σ_ν²)
//! for independent ones; correlated ones are given as the directions of a factor of C_ν). That part is
//! not scaled by the reduced χ² (σ_ν is a prior, not a misfit), and `FittedParam::std_systematic`
//! reports it. A channel whose sampling instant is known only to ±σ_τ
//! ([`FitChannel::skew_std_s`]) is held the same way at τ = 0: a skew multiplies its model by
//! e^{−iωτ}, so ∂r/∂τ = (0, −ω·w) on its rows.
//!
//! # Masses known beforehand
//! A chain driven at its base shows its masses only relative to each other: scaling every
//! stiffness, inertia and damper by one factor leaves its transmissibilities unchanged. A mass
//! weighed to ±σ is then freed ([`FitConfig::extra`]) relative to an *anchor* held at its nominal
//! value, and [`FitConfig::gauge`] places the common factor after the fit where the masses'
//! priors put it (the prior-weighted mean of their log-factors at zero), adding its spread, the
//! prior's, as a systematic part of every parameter along it; the anchor is reported as one more
//! fitted parameter (`gauge` module). The modal start holds the masses (their role is
//! `Inertia`): it solves the stiffnesses.
//!
//! # Turning a result into nulls
//! A caller reports a parameter as identified only when [`FitResult::is_usable`] and
//! [`FittedParam::is_identified`] both hold; otherwise it writes `null` (`summary.json`: a value that
//! was not identified is never a made-up number). The warnings say why.

mod diagnostics;
mod eval;
mod gauge;
mod gram;
mod lm;
mod params;
mod problem;
mod start;
#[cfg(test)]
#[allow(dead_code)]
pub(crate) mod synth {
    use super::{FitChannel, FitData};
    use crate::chain::{Body, ChainDef, ChainModel, Link};
    use crate::material::Material;
    use crate::model::{Model, window_omega};
    use crate::params::Parameterized;
    use num_complex::Complex64;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};
    include!("synth.rs");
}
#[cfg(test)]
mod tests;

use crate::model::Model;
use crate::modes::{Mode, damped_modes};
pub use gauge::{KnownParam, ScaleGauge};
use lm::Outcome;
use nalgebra::DMatrix;
use num_complex::Complex64;
use serde::Serialize;
use std::fmt;
use thiserror::Error;

/// Relative standard deviation above which [`FittedParam::is_identified`] is false.
pub const IDENTIFIED_MAX_REL_STD: f64 = 0.2;

/// Reduced χ² above which [`FitWarning::LargeResidual`] is raised. For a correct model and honest
/// random errors the reduced χ² is 1 ± a few percent; 4 means the residuals are twice the noise.
pub const LARGE_REDUCED_CHI2: f64 = 4.0;

/// Largest number of reweighting passes after the first fit with random-error weights; the
/// passes stop once the Gauss–Newton step under the new weights moves no parameter by more than
/// 1 % of its standard deviation.
const REWEIGHT_PASSES: usize = 4;

/// |ρ| above which two parameters are reported as [`FitWarning::CorrelatedParameters`].
pub const CORRELATION_LIMIT: f64 = 0.95;

/// Median coherence over a mode's half-power band below which [`FitWarning::LowCoherence`] is
/// raised.
pub const LOW_COHERENCE: f64 = 0.5;

/// Errors of the fitter.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum FitError {
    /// The model could not be built, evaluated or decomposed.
    #[error(transparent)]
    Model(#[from] crate::error::Error),
    /// The parameter selection names nothing the model can free.
    #[error("no parameters to fit: {reason}")]
    NoParameters {
        /// Why the selection is empty and what to use instead.
        reason: String,
    },
    /// A data vector has the wrong length.
    #[error(
        "fit data, channel {channel}: {what} has {got} values, expected {expected} (one per line of f_hz)"
    )]
    Length {
        /// Position of the channel in [`FitData::outputs`].
        channel: usize,
        /// Which vector: `h`, `rel_err` or `coherence`.
        what: String,
        /// The number of lines.
        expected: usize,
        /// The number of values given.
        got: usize,
    },
    /// A channel names an output the model does not have.
    #[error(
        "fit data, channel {channel}: output_index {output_index} but the model has {outputs} outputs"
    )]
    OutputIndex {
        /// Position of the channel in [`FitData::outputs`].
        channel: usize,
        /// The index given.
        output_index: usize,
        /// The number of model outputs.
        outputs: usize,
    },
    /// No line passes the band, coherence and error filters.
    #[error("no usable lines: {reason}")]
    NoUsableLines {
        /// Which filter removed them, and how to relax it.
        reason: String,
    },
    /// A configuration value is out of range.
    #[error("fit config: {what} must be {expected}, got {got}")]
    InvalidConfig {
        /// The key, e.g. `factor_bounds`.
        what: String,
        /// The requirement.
        expected: String,
        /// The offending value, printed.
        got: String,
    },
}

impl FitError {
    /// Whether the error comes from the input (the model, the data) rather than from a
    /// numerical failure or a malformed call.
    pub fn is_bad_input(&self) -> bool {
        match self {
            FitError::Model(e) => e.is_bad_input(),
            FitError::NoParameters { .. } | FitError::NoUsableLines { .. } => true,
            FitError::Length { .. }
            | FitError::OutputIndex { .. }
            | FitError::InvalidConfig { .. } => false,
        }
    }
}

/// Result alias of the fitter.
pub type FitResultOf<T> = std::result::Result<T, FitError>;

/// Which model parameters the fit frees.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum FitParams {
    /// One stiffness correction per link (every `LINK.stiffness`), plus each link's damping
    /// parameter when [`FitConfig::free_damping`]. Models without links free `stiffness.scale`
    /// (and `damping.scale`).
    #[default]
    PerLink,
    /// One stiffness correction shared by all links, plus per-link damping when
    /// [`FitConfig::free_damping`].
    Shared,
    /// Exactly these model parameters, each as a factor of its nominal value (an additive
    /// offset when the nominal value is not positive). [`FitConfig::free_damping`] is ignored.
    Named(Vec<String>),
}

impl FitParams {
    /// The name of a selection a manifest can give (`[analysis] fit`), `None` for
    /// [`FitParams::Named`].
    pub fn name(&self) -> Option<&'static str> {
        match self {
            FitParams::PerLink => Some("per-link"),
            FitParams::Shared => Some("shared"),
            FitParams::Named(_) => None,
        }
    }
}

impl strum::VariantNames for FitParams {
    /// The selections a manifest can name.
    const VARIANTS: &'static [&'static str] = &["per-link", "shared"];
}

impl std::str::FromStr for FitParams {
    type Err = strum::ParseError;

    /// `per-link` or `shared`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [FitParams::PerLink, FitParams::Shared]
            .into_iter()
            .find(|p| p.name() == Some(s))
            .ok_or(strum::ParseError::VariantNotFound)
    }
}

/// How lines are weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weighting {
    /// w = 1/ε with ε the random error ([`FitChannel::rel_err`]) split into its output- and
    /// input-noise parts and taken at the model (module documentation, "Weights"); the
    /// covariance accounts for the input's noise shared by the channels.
    #[default]
    RandomError,
    /// Every line weighs 1 (the reported standard deviations then rely on the reduced χ² alone).
    Uniform,
}

/// Convergence tolerances of the Levenberg–Marquardt iteration; it stops at the first that holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative decrease of the cost, both actual and predicted, below this.
    pub cost_rel: f64,
    /// Step in x (log-factor) below `step_abs·(‖x‖ + step_abs)`.
    pub step_abs: f64,
    /// Largest cosine between the residual vector and a Jacobian column below this (MINPACK's
    /// gtol), with parameters at a bound left out when the gradient pushes them outward.
    pub gradient: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            cost_rel: 1e-12,
            step_abs: 1e-10,
            gradient: 1e-10,
        }
    }
}

/// Settings of [`fit_model`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitConfig {
    /// The parameters to free.
    pub params: FitParams,
    /// Free each link's damping parameter too (`PerLink` and `Shared`).
    pub free_damping: bool,
    /// Bounds on every factor (value / nominal) of a positive parameter other than damping.
    pub factor_bounds: (f64, f64),
    /// Bounds on damping ratios and loss factors (absolute).
    pub damping_bounds: (f64, f64),
    /// Largest number of Levenberg–Marquardt iterations.
    pub max_iterations: usize,
    /// Convergence tolerances.
    pub tolerances: Tolerances,
    /// Only lines inside [lo, hi] Hz are used; `None` uses all.
    pub band_hz: Option<(f64, f64)>,
    /// How lines are weighted.
    pub weighting: Weighting,
    /// Lines with coherence below this are left out (0 keeps all; the weights already
    /// discount noisy lines).
    pub coherence_min: f64,
    /// Start from the measured modes (frequency-based model updating) before the FRF fit.
    pub modal_start: bool,
    /// Model parameters freed in addition to those of [`FitConfig::params`], each as a factor
    /// of its nominal value (an absolute bound for damping ratios), e.g. the violin couplings
    /// `violin.wire1.coupling`, `violin.wire1.1.frequency` of a model that holds them. Names
    /// already selected are not freed twice.
    pub extra: Vec<String>,
    /// Model parameters held at their values but known only to a standard deviation (a mass
    /// weighed to ±2 %): each one's effect on the fitted parameters enters their covariance as a
    /// systematic part (module documentation, "Uncertainties and diagnostics").
    pub consider: Vec<ConsiderParam>,
    /// A direction the data cannot see (the common scale of a base-driven chain's stiffnesses
    /// and inertias), held at an anchor during the fit and placed after it by the priors of the
    /// parameters along it (module documentation, "Masses known beforehand").
    pub gauge: Option<ScaleGauge>,
}

/// Parameters the fit holds at their values, known to one standard deviation along a direction:
/// moving every `targets[i]` by `steps[i]` together is one σ (in the model's units). One target
/// is a parameter known to ±σ ([`ConsiderParam::single`]); several correlated ones are given as
/// several directions, the columns of a factor of their covariance ([`ConsiderParam::factor`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ConsiderParam {
    /// The model parameter names, e.g. `disk1.mass`.
    pub targets: Vec<String>,
    /// The step of each target per standard deviation.
    pub steps: Vec<f64>,
}

impl ConsiderParam {
    /// One parameter known to ±`std`.
    pub fn single(name: impl Into<String>, std: f64) -> Self {
        Self {
            targets: vec![name.into()],
            steps: vec![std],
        }
    }

    /// Parameters `targets` with covariance `cov` (symmetric, positive semi-definite): one
    /// direction per positive eigenvalue λ with eigenvector v, steps √λ·v (their outer products
    /// sum to `cov`).
    pub fn factor(targets: &[String], cov: &nalgebra::DMatrix<f64>) -> Vec<Self> {
        let eig = nalgebra::SymmetricEigen::new(cov.clone());
        let top = eig.eigenvalues.iter().fold(0.0f64, |a, &b| a.max(b));
        (0..eig.eigenvalues.len())
            .filter(|&k| eig.eigenvalues[k] > 1e-12 * top)
            .map(|k| {
                let scale = eig.eigenvalues[k].sqrt();
                Self {
                    targets: targets.to_vec(),
                    steps: eig
                        .eigenvectors
                        .column(k)
                        .iter()
                        .map(|v| v * scale)
                        .collect(),
                }
            })
            .collect()
    }
}

impl Default for FitConfig {
    fn default() -> Self {
        Self {
            params: FitParams::PerLink,
            free_damping: true,
            factor_bounds: (0.2, 5.0),
            damping_bounds: (1e-5, 0.5),
            max_iterations: 100,
            tolerances: Tolerances::default(),
            band_hz: None,
            weighting: Weighting::RandomError,
            coherence_min: 0.0,
            modal_start: true,
            extra: Vec::new(),
            consider: Vec::new(),
            gauge: None,
        }
    }
}

/// One measured output channel: FRF, random error and coherence on the lines of [`FitData`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitChannel {
    /// Position of this output in the model's `Model::outputs` list.
    pub output_index: usize,
    /// The measured (stitched) FRF.
    pub h: Vec<Complex64>,
    /// Random error ε of H1 per line (relative error of |H|, ≈ phase σ in rad). Non-finite or
    /// non-positive values drop the line.
    pub rel_err: Vec<f64>,
    /// Coherence γ² per line.
    pub coherence: Vec<f64>,
    /// Share q ∈ [0, 1] of each line's ε² due to noise on the input (NaN when not known; empty:
    /// not known at any line). At a line where two channels have the same [`FitChannel::source`]
    /// their errors correlate with coefficient √(q_a q_b), which the covariance accounts for.
    pub input_share: Vec<f64>,
    /// The recording each line's estimate comes from (any label; empty: the same for all lines
    /// and channels).
    pub source: Vec<usize>,
    /// Standard deviation of the channel's sampling instant relative to the input's, s (0:
    /// exact). A skew τ multiplies the measured FRF by e^{−iωτ}; the fit holds τ at zero and
    /// adds its spread to the covariance as a systematic part, like a held parameter
    /// ([`FitConfig::consider`]).
    pub skew_std_s: f64,
}

/// Measured FRFs on a common set of lines (not necessarily sorted or evenly spaced).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitData {
    /// Frequency of every line, Hz.
    pub f_hz: Vec<f64>,
    /// The decay rate σ (1/s) of the exponential window each line was measured through (an
    /// impact run's): the model is evaluated there at ω − iσ
    /// ([`window_omega`](crate::window_omega)). Empty when
    /// every line is a steady-state one (σ = 0).
    pub window_decay_per_s: Vec<f64>,
    /// The measured channels.
    pub outputs: Vec<FitChannel>,
}

/// A measured mode (from the nonparametric pole estimate or a peak picker).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeasuredMode {
    /// Damped natural frequency, Hz.
    pub f_hz: f64,
    /// Modal damping ratio, when measured.
    pub zeta: Option<f64>,
}

/// One fitted parameter.
///
/// For a per-link or named parameter `value` and `nominal` are in the model's units (N/m for a
/// stiffness) and `factor = value/nominal`; for the shared stiffness correction
/// (`name = "stiffness.shared"`) `nominal = 1` and `value = factor`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParam {
    /// The parameter name (a model parameter name, or `stiffness.shared`).
    pub name: String,
    /// The model parameters it moves (one, except for shared corrections).
    pub targets: Vec<String>,
    /// The nominal value.
    pub nominal: f64,
    /// The fitted value.
    pub value: f64,
    /// Standard deviation of `value` (infinite when the data do not determine it).
    pub std: f64,
    /// value / nominal (NaN when the nominal value is 0).
    pub factor: f64,
    /// Standard deviation of `factor`.
    pub factor_std: f64,
    /// The part of `std` (in quadrature) that the held parameters' uncertainty leaves
    /// ([`FitConfig::consider`]; 0 without them). The random part is √(std² − this²).
    pub std_systematic: f64,
    /// The same part of `factor_std`.
    pub factor_std_systematic: f64,
    /// The value at the start of the FRF fit (after the modal start).
    pub start: f64,
    /// The fitted value sits on a bound.
    pub at_bound: bool,
}

impl FittedParam {
    /// The value is determined by the data: finite, with a finite standard deviation below
    /// [`IDENTIFIED_MAX_REL_STD`] of the value, and not on a bound.
    pub fn is_identified(&self) -> bool {
        self.value.is_finite()
            && self.std.is_finite()
            && self.std <= IDENTIFIED_MAX_REL_STD * self.value.abs()
            && !self.at_bound
    }
}

/// A measured mode paired with a model mode by the modal start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeMatch {
    /// Index of the model's mode (0 = lowest elastic mode).
    pub model_index: usize,
    /// The measured natural frequency, Hz.
    pub measured_hz: f64,
    /// The model's undamped natural frequency before updating, Hz.
    pub nominal_hz: f64,
    /// The model's undamped natural frequency after updating, Hz.
    pub updated_hz: f64,
}

/// What the modal start did.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FitStart {
    /// The mode pairs used.
    pub matches: Vec<ModeMatch>,
    /// Gauss–Newton iterations of the frequency updating.
    pub iterations: usize,
    /// The largest remaining |ln(f_model/f_measured)| after updating.
    pub max_log_mismatch: f64,
}

/// A quality problem of a fit, returned as a value.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "code", rename_all = "kebab-case")]
pub enum FitWarning {
    /// A parameter ended on a bound.
    FitAtBound {
        /// The parameter.
        param: String,
        /// The factor (or value, for damping) at the bound.
        value: f64,
        /// The bound.
        bound: f64,
    },
    /// The iteration stopped before any tolerance was met.
    NotConverged {
        /// Iterations done.
        iterations: usize,
    },
    /// Two parameters are strongly correlated.
    CorrelatedParameters {
        /// First parameter.
        a: String,
        /// Second parameter.
        b: String,
        /// Their correlation coefficient.
        rho: f64,
    },
    /// The residuals are much larger than the random errors.
    LargeResidual {
        /// The reduced χ².
        reduced_chi2: f64,
    },
    /// Low coherence over a fitted mode.
    LowCoherence {
        /// The fitted mode's frequency, Hz.
        mode_hz: f64,
        /// Median coherence over its half-power band.
        median_coherence: f64,
    },
}

impl FitWarning {
    /// The kebab-case code used in `summary.json`.
    pub fn code(&self) -> &'static str {
        match self {
            FitWarning::FitAtBound { .. } => "fit-at-bound",
            FitWarning::NotConverged { .. } => "not-converged",
            FitWarning::CorrelatedParameters { .. } => "correlated-parameters",
            FitWarning::LargeResidual { .. } => "large-residual",
            FitWarning::LowCoherence { .. } => "low-coherence",
        }
    }
}

impl fmt::Display for FitWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitWarning::FitAtBound {
                param,
                value,
                bound,
            } => write!(
                f,
                "{param} ended on its bound {bound} ({value}); the data may not constrain it, or the \
                 nominal model is far off: check the model, widen factor_bounds or fix the parameter"
            ),
            FitWarning::NotConverged { iterations } => write!(
                f,
                "the fit did not converge in {iterations} iterations; raise max_iterations, give \
                 measured modes for the start, or free fewer parameters"
            ),
            FitWarning::CorrelatedParameters { a, b, rho } => write!(
                f,
                "{a} and {b} are strongly correlated (rho = {rho:.3}): the data determine a \
                 combination of them better than either (their standard deviations hold this); to \
                 separate them, measure over a wider band, fit the links shared, or hold one"
            ),
            FitWarning::LargeResidual { reduced_chi2 } => write!(
                f,
                "the residuals are {:.1} times the random error (reduced chi2 = {reduced_chi2:.1}); \
                 the model misses something (violin or internal modes, a missing body, bad \
                 channels) or the random error is underestimated; standard deviations are scaled \
                 by it",
                reduced_chi2.sqrt()
            ),
            FitWarning::LowCoherence {
                mode_hz,
                median_coherence,
            } => write!(
                f,
                "median coherence {median_coherence:.2} over the half-power band of the mode at \
                 {mode_hz:.2} Hz; the mode is poorly measured: average more, excite harder in \
                 that band, or check the sensor"
            ),
        }
    }
}

/// The outcome of [`fit_model`].
pub struct FitResult {
    /// The fitted model.
    pub model: Box<dyn Model>,
    /// The free parameters.
    pub params: Vec<FittedParam>,
    /// Correlation matrix of the parameters, in `params` order (NaN where undetermined).
    pub correlation: DMatrix<f64>,
    /// A tolerance was met.
    pub converged: bool,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// Final cost ½Σr².
    pub cost: f64,
    /// Root mean square of |ln H_model − ln H_meas| over the used lines (unweighted).
    pub rms_log_residual: f64,
    /// Σr²/(m − n).
    pub reduced_chi2: f64,
    /// Number of (channel, line) pairs used.
    pub lines_used: usize,
    /// Damped modes of the fitted model's lumped representation.
    pub modes: Vec<Mode>,
    /// What the modal start did.
    pub start: FitStart,
    /// Quality warnings.
    pub warnings: Vec<FitWarning>,
}

impl fmt::Debug for FitResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FitResult")
            .field("params", &self.params)
            .field("converged", &self.converged)
            .field("iterations", &self.iterations)
            .field("cost", &self.cost)
            .field("rms_log_residual", &self.rms_log_residual)
            .field("reduced_chi2", &self.reduced_chi2)
            .field("start", &self.start)
            .field("warnings", &self.warnings)
            .finish_non_exhaustive()
    }
}

impl FitResult {
    /// The fit as a whole can be trusted: it converged and its residuals are consistent with
    /// the random errors (no [`FitWarning::LargeResidual`]).
    pub fn is_usable(&self) -> bool {
        self.converged
            && !self
                .warnings
                .iter()
                .any(|w| matches!(w, FitWarning::LargeResidual { .. }))
    }

    /// The fitted parameter called `name`.
    pub fn param(&self, name: &str) -> Option<&FittedParam> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The value of `name`, or `None` when it is not identified (the rule a caller uses to write
    /// `null`): see the module documentation.
    pub fn identified_value(&self, name: &str) -> Option<f64> {
        self.param(name)
            .filter(|p| self.is_usable() && p.is_identified())
            .map(|p| p.value)
    }
}

/// `outcome` under new weights at the same point: residual rows and Jacobian rows scaled by
/// `scale` (new/old weight per row).
fn rescale(outcome: &mut Outcome, scale: &nalgebra::DVector<f64>) {
    outcome.r.component_mul_assign(scale);
    for (i, mut row) in outcome.jacobian.row_iter_mut().enumerate() {
        row *= scale[i];
    }
    outcome.cost = 0.5 * outcome.r.norm_squared();
}

/// Whether the optimum in `outcome` holds under its weights: the Gauss–Newton step from it moves
/// no determined parameter by more than 1 % of its standard deviation.
fn settled(outcome: &Outcome) -> bool {
    let (a_inv, determined) = diagnostics::determined_inverse(&outcome.jacobian);
    let step = -(&a_inv * gram::gradient(&outcome.jacobian, &outcome.r));
    (0..step.len()).all(|i| !determined[i] || step[i].abs() <= 0.01 * a_inv[(i, i)].sqrt())
}

/// Fits `model` to `data` (see the module documentation), starting from `measured` modes when
/// [`FitConfig::modal_start`] is set and any are given.
pub fn fit_model(
    model: &dyn Model,
    data: &FitData,
    measured: &[MeasuredMode],
    cfg: &FitConfig,
) -> FitResultOf<FitResult> {
    let free = params::select(model, cfg)?;
    let names = model.param_names();
    for c in &cfg.consider {
        if c.targets.is_empty() || c.targets.len() != c.steps.len() {
            return Err(FitError::InvalidConfig {
                what: "consider direction".into(),
                expected: "one step per target, at least one target".into(),
                got: format!("{} targets, {} steps", c.targets.len(), c.steps.len()),
            });
        }
        for (t, &step) in c.targets.iter().zip(&c.steps) {
            if !names.contains(t) {
                return Err(FitError::InvalidConfig {
                    what: format!("consider parameter {t}"),
                    expected: format!("one of the model's parameters ({})", names.join(", ")),
                    got: t.clone(),
                });
            }
            if !step.is_finite() {
                return Err(FitError::InvalidConfig {
                    what: format!("standard deviation of {t}"),
                    expected: "finite".into(),
                    got: format!("{step}"),
                });
            }
        }
        if c.steps.iter().all(|&s| s == 0.0) {
            return Err(FitError::InvalidConfig {
                what: format!("standard deviation of {}", c.targets.join(", ")),
                expected: "positive".into(),
                got: "0".into(),
            });
        }
    }
    let mut problem = problem::Problem::new(model, data, free, cfg)?;
    let placement = cfg
        .gauge
        .as_ref()
        .map(|g| gauge::Placement::new(g, &problem.free, model))
        .transpose()?;
    let mut x = problem.initial_x();
    let mut start_report = FitStart::default();
    if cfg.modal_start && !measured.is_empty() {
        start_report = start::modal_start(&mut problem, &mut x, measured)?;
    }
    let x_start = x.clone();
    let settings = lm::Settings {
        max_iterations: cfg.max_iterations,
        tolerances: cfg.tolerances,
        lower: problem.lower(),
        upper: problem.upper(),
    };
    let mut outcome = lm::minimise(&mut problem, x, &settings)?;
    let mut iterations = outcome.iterations;
    if cfg.weighting == Weighting::RandomError {
        // Iteratively reweighted: weights from the model, not from the estimate (Problem::reweight).
        for _ in 0..REWEIGHT_PASSES {
            let scale = problem.reweight(&outcome.x)?;
            rescale(&mut outcome, &scale);
            if settled(&outcome) {
                break;
            }
            let Outcome { x, r, jacobian, .. } = outcome;
            outcome = lm::minimise_from(&mut problem, x, r, jacobian, &settings)?;
            iterations += outcome.iterations;
        }
    }
    outcome.iterations = iterations;
    let fitted = match &placement {
        Some(p) => {
            let mut m = problem.model_at(&p.placed(&outcome.x))?;
            m.set(&p.anchor, p.anchor_nominal * p.shift(&outcome.x).exp())?;
            m
        }
        None => problem.model_at(&outcome.x)?,
    };
    let modes = damped_modes(&fitted.mck()?)?;
    let report = diagnostics::assess(
        &problem,
        &outcome,
        &x_start,
        &modes,
        &cfg.consider,
        placement.as_ref(),
    )?;
    Ok(FitResult {
        model: fitted,
        params: report.params,
        correlation: report.correlation,
        converged: outcome.converged,
        iterations: outcome.iterations,
        cost: outcome.cost,
        rms_log_residual: report.rms_log_residual,
        reduced_chi2: report.reduced_chi2,
        lines_used: problem.lines_used(),
        modes,
        start: start_report,
        warnings: report.warnings,
    })
}
