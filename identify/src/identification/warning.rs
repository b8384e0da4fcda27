//! What the model stage found doubtful, as values.

use std::fmt;

use crate::fit::{FitError, FitWarning};
use crate::poles::{PolesError, PolesWarning};

/// A problem met by the model stage ([`super::identify`]). The stage still returns what it
/// could; the `Display` of each says what is wrong and what to do.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum IdentificationWarning {
    /// The nonparametric (LSCF) estimate flagged something.
    Poles(PolesWarning),
    /// The nonparametric estimate failed.
    PolesFailed(PolesError),
    /// The model fit failed although the data have usable lines.
    FitFailed(FitError),
    /// The fit reported a problem.
    Fit(FitWarning),
    /// No line of the analysis range has a usable coherence: the FRFs are noise.
    NoCoherentLine {
        /// The analysis range, Hz.
        range_hz: (f64, f64),
        /// The coherence a line needs ([`super::FIT_COHERENCE_MIN`]).
        coherence_min: f64,
    },
    /// Fitted modes inside the analysis range have too low a coherence over their half-power
    /// bands (or none lies inside it): the FRFs do not support the fit.
    Unsupported {
        /// Fitted modes inside the range whose coherence is too low.
        low: usize,
        /// Fitted modes inside the range.
        in_band: usize,
        /// The analysis range, Hz.
        range_hz: (f64, f64),
        /// The median coherence a mode needs ([`crate::LOW_COHERENCE`]).
        coherence_min: f64,
    },
    /// The violin search failed.
    ViolinFailed(FitError),
    /// The refit with violin coupling failed; the first fit stands.
    ViolinRefitFailed(FitError),
    /// The data did not determine the masses given to ±σ, so the fit held them at their
    /// nominal values (`identification::masses`).
    MassesHeld {
        /// The inertia parameters held.
        masses: Vec<String>,
    },
    /// The fitted model does not describe the data (`identification::acceptance`).
    ModelRejected {
        /// Why.
        reason: String,
    },
    /// A narrow peak that neither the fitted model nor a violin mode explains.
    UnexplainedPeak {
        /// Its frequency, Hz.
        f_hz: f64,
        /// The nearest predicted violin mode (link, order, Hz), if any.
        nearest: Option<(String, usize, f64)>,
    },
    /// A pole of an impact band that decays no faster than the band's exponential window.
    BelowWindowDamping {
        /// Its frequency, Hz.
        f_hz: f64,
        /// Its damping ratio as seen through the window.
        zeta_seen: f64,
        /// The damping ratio the window adds at that frequency.
        zeta_window: f64,
    },
}

impl IdentificationWarning {
    /// A stable kebab-case code, as in `summary.json`.
    pub fn code(&self) -> &str {
        match self {
            IdentificationWarning::Poles(w) => &w.code,
            IdentificationWarning::PolesFailed(_) => "modes-not-estimated",
            IdentificationWarning::FitFailed(_) => "fit-failed",
            IdentificationWarning::Fit(w) => w.code(),
            IdentificationWarning::NoCoherentLine { .. }
            | IdentificationWarning::Unsupported { .. } => "no-identification",
            IdentificationWarning::ViolinFailed(_) => "violin-failed",
            IdentificationWarning::ViolinRefitFailed(_) => "violin-refit-failed",
            IdentificationWarning::MassesHeld { .. } => "masses-held",
            IdentificationWarning::UnexplainedPeak { .. } => "unexplained-peak",
            IdentificationWarning::ModelRejected { .. } => "model-rejected",
            IdentificationWarning::BelowWindowDamping { .. } => "below-window-damping",
        }
    }
}

impl fmt::Display for IdentificationWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IdentificationWarning::Poles(w) => write!(f, "nonparametric modes: {}", w.message),
            IdentificationWarning::PolesFailed(e) => write!(f, "nonparametric modes: {e}"),
            IdentificationWarning::FitFailed(e) => write!(f, "model fit: {e}"),
            IdentificationWarning::Fit(w) => write!(f, "model fit: {w}"),
            IdentificationWarning::NoCoherentLine {
                range_hz,
                coherence_min,
            } => write!(
                f,
                "the FRFs do not support an identification: no line in [{:.3}, {:.3}] Hz \
                 has a coherence of {coherence_min} or more; the recordings look like \
                 noise (shaker off, excitation too weak, sensor disconnected), so no \
                 fitted or measured value is reported",
                range_hz.0, range_hz.1
            ),
            IdentificationWarning::Unsupported {
                low,
                in_band,
                range_hz,
                coherence_min,
            } => write!(
                f,
                "the FRFs do not support an identification: {low} of the {in_band} fitted modes in \
                 [{:.3}, {:.3}] Hz have a median coherence below {coherence_min} over their \
                 half-power band (at least their {} nearest lines); the recordings look like noise \
                 there (shaker off, excitation too weak, sensor disconnected), so no fitted or \
                 measured value is reported",
                range_hz.0,
                range_hz.1,
                super::MODE_COHERENCE_LINES
            ),
            IdentificationWarning::ViolinFailed(e) => write!(f, "violin modes: {e}"),
            IdentificationWarning::ViolinRefitFailed(e) => write!(
                f,
                "the refit with violin coupling failed ({e}); the values are those of the \
                 chain without it, whose damping ratios include the violin modes' loss"
            ),
            IdentificationWarning::MassesHeld { masses } => write!(
                f,
                "the data do not determine {} (given to ±σ by mass_std_kg): held at their \
                 nominal values, their spread is a systematic part of every standard deviation; \
                 a residual they leave may reject the model",
                masses.join(", ")
            ),
            IdentificationWarning::ModelRejected { reason } => write!(
                f,
                "model fit: the model does not describe the data: {reason}; its fitted values \
                 are not a result (a model with fewer modes than the structure may be fitted over \
                 a band that holds only its own modes: set [analysis] frequency_range_hz)"
            ),
            IdentificationWarning::UnexplainedPeak { f_hz, nearest } => write!(
                f,
                "a narrow peak at {f_hz:.2} Hz is explained neither by the fitted model nor by a \
                 violin mode{}; look for an unmodelled resonance (a bracket, a cable, the shaker)",
                nearest.as_ref().map_or(String::new(), |(l, o, fv)| format!(
                    " (nearest: {l} order {o} at {fv:.1} Hz)"
                ))
            ),
            IdentificationWarning::BelowWindowDamping {
                f_hz,
                zeta_seen,
                zeta_window,
            } => write!(
                f,
                "nonparametric modes: a pole at {f_hz:.4} Hz has a damping ratio of {zeta_seen:.2e} \
                 through the exponential window, which alone adds {zeta_window:.2e} there: nothing \
                 the structure does decays that slowly through the window (noise, or a response \
                 that had not decayed), so it is not reported as a mode"
            ),
        }
    }
}
