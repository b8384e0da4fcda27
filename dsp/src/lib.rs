//! Spectral estimation for `ident`: windows, Welch plans, auto- and cross-spectra, H1/H2,
//! coherence and random-error bounds, period-locked (synchronous) averaging, sine-sweep FRFs,
//! band stitching, excitation generators and the analytic signal.
//!
//! # Conventions
//!
//! - **Cross-spectrum:** `S_xy = E[conj(X)·Y]` (scipy's `csd` convention; MATLAB writes the same
//!   quantity `Pyx`). `S_yx = conj(S_xy)`.
//! - **FRFs:** `H1 = S_xy / S_xx` (unbiased by output noise), `H2 = S_yy / S_yx` (unbiased by input
//!   noise), coherence `γ² = |S_xy|² / (S_xx·S_yy)`.
//! - **One-sided spectra:** lines `0..=n/2`; every line is doubled except DC and, for even `n`,
//!   Nyquist.
//! - **Scaling:** [`Scaling::Density`] is units²/Hz with scale `1/(fs·Σw²)` (scipy
//!   `scaling='density'`), [`Scaling::Spectrum`] is units² with scale `1/(Σw)²`.
//! - **Units:** frequencies in Hz, phases in radians, times in seconds, lengths in samples.
//! - **Windows** are periodic and equal `scipy.signal.get_window(name, n, fftbins=True)`.
//! - **Random errors** (Bendat & Piersol, *Random Data*, 4th ed., §9.2): the normalised error of
//!   `|H1|` is `ε = sqrt(1 − γ²) / (|γ| sqrt(2 n_eff))`, and the phase standard deviation is
//!   about `ε` radians. With overlap, `n_eff` is Welch's (1967) effective number of independent
//!   averages, `n_eff = K / (1 + 2 Σ_{j≥1} (1 − j/K) ρ(j·step)²)` with the window overlap
//!   correlation `ρ(s) = Σ w[k] w[k+s] / Σ w²` (Hann at 50 %: `ρ = 0.167`, `n_eff ≈ K/1.056`).
//!
//! # What is where
//!
//! - **Welch:** [`SpectralPlan::new`] validates an [`AnalysisConfig`] once and caches the FFT
//!   plan, window, scale and frequency axis. [`SpectralPlan::estimate`] (or [`estimate`]) takes
//!   one input and `m` outputs; each segment of each channel is transformed once and `S_xx`,
//!   `S_yy,i`, `S_xy,i` accumulate together. [`CrossSpectra::frf`] derives H1, H2, coherence and
//!   the random errors ([`FrfEstimate`]). Hot paths can drive
//!   [`SpectralPlan::process_segment_with_scratch`] with [`SpectralPlan::make_scratch`].
//! - **Streaming:** [`SpectralPlan::accumulator`] gives a [`WelchAccumulator`] that takes blocks
//!   of any length (`push(&[x, y1, ..])`, or `push_owned` to hand over the vectors); groups of
//!   consecutive segments are transformed and summed on the rayon pool while the caller reads on,
//!   and their sums added in group order, so the bits do not depend on the threads or the blocks.
//!   Memory is a few groups' samples and spectra per thread, independent of the record length,
//!   except with [`Averaging::Median`], which keeps `K × (n/2 + 1) × (1 + 3m)` values for `K`
//!   segments.
//! - **Periodic excitation:** [`synchronous_estimate`] / [`SyncAccumulator`] average whole
//!   periods without a window (leakage-free at the harmonics of the period), after dropping the
//!   leading transient period; [`detect_period`] finds the period by autocorrelation. A period
//!   that is not a whole number of samples falls back to Welch with a [`Warning`].
//! - **Sweeps:** [`sweep_frf`] deconvolves the output by the measured input (Farina's method,
//!   with an impulse-response window that removes harmonic distortion of exponential sweeps).
//! - **Stitching:** [`stitch`] combines runs with different excitation bands on the union of
//!   their lines, by inverse-variance weights that include a resolution-bias estimate, and
//!   prefers period-locked estimates at lightly damped peaks; disagreement in the overlap gives
//!   a [`Warning::BandMismatch`].
//! - **Excitation:** [`PeriodicChirp`], [`BandLimitedChirp`], [`Multisine`], [`BandNoise`],
//!   [`LogSweep`], each a config struct with [`generate`].
//! - **Recognising an excitation:** [`recognise_excitation`] tells periodic, sweep, impulsive,
//!   free-decay and noise records apart and finds their band (for draft manifests).
//! - **Analytic signal:** [`analytic_signal`], [`envelope`], [`instantaneous_frequency_hz`]
//!   (scipy's `hilbert`), and the zero-phase FFT band-pass [`band_pass`].
//! - **FFTs:** [`rfft`], [`irfft`] and [`irfft_unnormalised`] (numpy's conventions), on plans
//!   cached per length and thread; every transform of the crate goes through them.
//! - **Problems:** [`Error`] for unusable input (naming the parameter, channel or sample count),
//!   [`Warning`] values for doubtful results (their `Display` suggests the fix).
//!
//! # References
//!
//! - J. S. Bendat, A. G. Piersol, *Random Data: Analysis and Measurement Procedures*, Wiley.
//! - P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
//!   IEEE Trans. Audio Electroacoust. AU-15 (1967) 70–73.
//! - F. J. Harris, "On the use of windows for harmonic analysis with the DFT", Proc. IEEE 66
//!   (1978) 51–83.
//! - A. Farina, "Simultaneous measurement of impulse response and distortion with a swept-sine
//!   technique", AES 108th Convention (2000).
//! - `scipy.signal` (`get_window`, `csd`, `welch`, `coherence`, `hilbert`), matched to 1e-10 by
//!   the golden tests.
//!
//! # Example
//!
//! ```
//! use dsp::{AnalysisConfig, SpectralPlan, Window};
//!
//! let fs = 1000.0;
//! let x: Vec<f64> = (0..8192).map(|i| (0.37 * i as f64).sin() + (0.011 * (i * i) as f64).cos()).collect();
//! let y: Vec<f64> = x.iter().map(|v| 2.0 * v).collect();
//! let plan = SpectralPlan::new(&AnalysisConfig {
//!     segment_len: 1024,
//!     window: Window::Hann,
//!     sample_rate_hz: fs,
//!     ..AnalysisConfig::default()
//! })?;
//! let spectra = plan.estimate(&x, &[&y])?;
//! let frf = spectra.frf(0)?;
//! assert!((frf.h1[100].re - 2.0).abs() < 1e-9);
//! assert!((frf.coherence[100] - 1.0).abs() < 1e-9);
//! # Ok::<(), dsp::Error>(())
//! ```
#![deny(missing_docs)]

mod analytic;
mod config;
mod decimate;
mod distortion;
mod error;
mod excitation;
mod excited;
mod fft;
#[cfg(test)]
mod golden_tests;
mod impact;
mod measurement;
mod multisine;
mod noise;
mod null_coherence;
mod plan;
mod recognise;
mod settings;
mod spectra;
mod statistics;
mod stitch;
mod sweep;
mod synchronous;
#[cfg(test)]
mod testutil;
mod warning;
mod window;

pub use analytic::{BandPass, analytic_signal, band_pass, envelope, instantaneous_frequency_hz};
pub use config::{AnalysisConfig, Averaging, Detrend, Overlap, Scaling};
pub use decimate::{MAX_BUCKETS, MinMaxDecimator};
pub use distortion::{
    ChannelDistortion, DISTORTION_FALSE_ALARM, DISTORTION_FLOOR_DB, DetectionLevel, LineClass,
    NonlinearDistortion,
};
pub use error::Error;
pub use excitation::{
    BandLimitedChirp, BandNoise, ChirpShape, Excitation, LogSweep, PeriodicChirp, generate,
};
pub use excited::{
    EXCITED_OVER_NOISE, ExcitationGrid, PERIODIC_BAND_DB, SPARSE_FRACTION, excited_floor,
};
pub use fft::{irfft, irfft_unnormalised, rfft};
pub use impact::{
    CLIP_RUN, DOUBLE_HIT_FRACTION, EXP_WINDOW_END, ExponentialWindow, Hit, HitCheck,
    ImpactEstimate, impact_estimate,
};
pub use measurement::{
    DETECT_SAMPLES, Detecting, FrequencyGrid, IMPACT_BAND_DB, LOW_COHERENCE, Measurement,
    RunEstimator, RunFrfs, StitchError, WholeRecord, lines_within,
};
pub use multisine::{MAX_MULTISINE_PERIOD, Multisine, MultisineLevel, crest};
pub use noise::ChannelNoise;
pub use null_coherence::{
    NULL_COHERENCE_FALSE_ALARM, coherence_threshold, pooled_error_threshold, without_null_coherence,
};
pub use num_complex::Complex64;
pub use plan::{SegmentScratch, SpectralPlan};
pub use recognise::{
    BAND_DB, DECAY_RATIO, HIT_GAP_S, HIT_THRESHOLD, IMPULSIVE_OCCUPANCY, MIN_PERIODS,
    PERIODIC_FRACTION, RecogniseConfig, RecognisedExcitation, SWEEP_BLOCKS, SWEEP_CONCENTRATION,
    SWEEP_FRAMES, SWEEP_MONOTONIC, SWEEP_SPAN, recognise_excitation,
};
pub use settings::{AnalysisSettings, DEFAULT_SEGMENT, MIN_DEFAULT_SEGMENT, MIN_SEGMENTS};
pub use spectra::{
    AveragedFrf, CrossSpectra, FrfEstimate, LINE_ERROR_DOF, Method, POOLED_BELOW_AVERAGES,
    WelchAccumulator, estimate,
};
pub use statistics::{RunningRms, finite_median, median, upper_median};
pub use stitch::{BandEstimate, OverlapReport, Peak, StitchConfig, Stitched, stitch, stitch_with};
pub use sweep::{
    IR_FLOOR_FACTOR, LAW_BLOCKS, LAW_FIT_REL, MAX_IR_FRACTION, MIN_IR_SAMPLES, SweepFrf,
    SweepFrfConfig, SweepLaw, sweep_frf, sweep_run_frfs,
};
pub use synchronous::{
    PeriodEstimate, PeriodSearch, PeriodSpec, SyncAccumulator, SyncConfig, detect_period,
    synchronous_estimate,
};
pub use warning::Warning;
pub use window::{Window, WindowKind};
