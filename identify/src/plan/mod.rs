//! What a test will measure, before it is made: the FRFs a planned set of excitation bands gives
//! a model, with the random error of every line that the sensors' noise leaves.
//!
//! A planned band is a band-limited periodic chirp ([`BandDesign`]), measured the way
//! `ident run` measures one: its first period dropped as the transient, the spectra of the M
//! others averaged (`dsp`'s synchronous estimator). Each channel carries white noise of a given
//! amplitude spectral density ([`dsp::ChannelNoise`]): σ² = ASD²·f_s/2 per sample, N·σ² in the
//! variance of each unnormalised DFT coefficient of an N-sample period. With X_k the input's
//! coefficient at line k and Y_k = H_k·X_k an output's, the averaged-spectra estimate
//! H = Ȳ/X̄ has the random error (`dsp::AveragedFrf`, independent noise on input and output)
//!
//! ```text
//! ε_k² = (N σ_y²/|Y_k|² + N σ_x²/|X_k|²) / (2M),   q_k = (N σ_x²/|X_k|²) / (2M ε_k²)
//! ```
//!
//! q the input's share, common to every output. [`predicted_run`] writes these as the
//! [`dsp::RunFrfs`] the estimator would return on average (H noise-free, ε, q and the coherence
//! expected), so that stitching and the identification treat a predicted test exactly as a
//! measured one: [`crate::identify`] on a [`predicted_measurement`] reports the standard
//! deviations the test will give, from the fit's own weights, covariance and model-form terms
//! (its residuals are zero, its reduced χ² below 1, so they are the Fisher information's).
//!
//! [`plan_periods`] finds the fewest periods per band that reach given targets; the target that
//! every predicted violin mode be found is checked on the same predicted measurement
//! ([`ViolinCheck`]).
//!
//! The excitation's coefficients X_k are those of the very signal `ident simulate` generates
//! ([`dsp::BandLimitedChirp`]), so a simulated test of the same design has these errors on
//! average (`tests`).

mod bands;
mod choice;
mod design;
mod limits;
mod predict;
mod prior;
mod search;
mod violin;

pub use bands::{
    Cluster, DesignConfig, ExcitationKind, Resonance, ResonanceKind, round_period,
    round_sample_rate,
};
pub use choice::{PlanInputs, TestPlan, plan_test};
pub use design::{BandDesign, BandExcitation};
pub use limits::{AmplitudeLimit, LimitSegment, ShakerLimits};
pub use predict::{predicted_measurement, predicted_run};
pub use prior::{FIT_UNCERTAINTY_SIGMAS, MIN_FIT_UNCERTAINTY, Prior, PriorSource};
pub use search::{
    PlanSetting, PlanTargets, PlannedTest, SearchConfig, TargetKind, TargetValue, plan_periods,
};
pub use violin::{DETECTION_PROBABILITY, PlannedViolin, ViolinAssumption, ViolinCheck};

#[cfg(test)]
mod tests;
