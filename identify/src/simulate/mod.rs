//! Virtual measurements: the truth of a simulated experiment ([`Truth`]), the exact response of
//! a model to an excitation ([`simulate_run`] for a whole run), free decays from a static
//! offset, and a sensor model (noise, accelerometer roll-off, ADC quantisation, clipping).
//!
//! - **Steady state** ([`steady_state`]): the input's DFT times the model FRF H(f_k) at every
//!   bin (every frequency-dependent term included: violin coupling, continuous links, sky-hook,
//!   shunt), then the inverse DFT. For an input that is periodic over the record (a periodic
//!   chirp of whole periods, circular noise) this is the exact steady state. A non-periodic
//!   input (a sine sweep) is zero-padded by a tail ([`SteadyState::tail_s`], see
//!   [`decay_time_s`]) so that the circular wrap of the response is negligible: after a tail of
//!   T seconds the wrapped part is below e^{−T/τ} of the response, τ = 1/(ζω) of the slowest
//!   mode (4.5e-5 for T = 10τ).
//! - **Free decay** ([`free_decay`]): released at rest from the static offset x₀ = K⁻¹F of a
//!   force F on one dof (or that offset scaled to a given displacement of the dof), base fixed.
//!   The state z = [x; ẋ] advances exactly by the matrix exponential Φ = e^{AΔt} of the state
//!   matrix A = [[0, I], [−M⁻¹K, −M⁻¹B]] once per sample, so the samples are the exact solution
//!   of the lumped linear ODE (up to rounding, which grows like n·ε over n samples).
//! - **Sensor** ([`measure`]): per channel, a 2nd-order Butterworth high-pass H(s) = s²/(s² +
//!   √2ω_c s + ω_c²) in the frequency domain (the accelerometer roll-off, the same for input and
//!   output sensors, so measured FRF ratios are unaffected), then white Gaussian noise of an RMS
//!   set by an SNR in dB relative to the channel's clean RMS (or an absolute RMS), optional
//!   clipping at a fraction of the peak, and quantisation to i32 counts with a per-channel scale.
//!
//! Determinism: the noise of channel c in stream s (a run index) comes from
//! `ChaCha8Rng::seed_from_u64(seed)` with `set_stream((s << 16) | c)`; the same seed, stream and
//! inputs give bit-identical counts.

mod decay;
mod experiment;
mod sensor;
mod steady;
#[cfg(test)]
mod tests;
mod truth;

pub use decay::{Decay, DecayConfig, Release, decay_time_s, free_decay};
pub use experiment::{
    ChannelSource, Hold, MAX_RUN_SAMPLES, SWEEP_TAIL_TIME_CONSTANTS, SimExcitation, simulate_run,
};
pub use sensor::{Measured, Sensor, drawn_delays, measure};
pub use steady::{SteadyState, steady_state};
pub use truth::{
    LinkTruth, ModeTruth, Truth, TruthSpec, ViolinDraw, ViolinTruth, ViolinTruthSpec, true_model,
};
