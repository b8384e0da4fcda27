//! One-pass, many-channel, streaming Welch estimation of auto- and cross-spectra, and the FRF
//! quantities derived from them (H1, H2, coherence, random errors).

use num_complex::Complex64;
use std::collections::{BTreeMap, VecDeque};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crate::config::{AnalysisConfig, Averaging, Scaling};
use crate::error::Error;
use crate::plan::{SegmentScratch, SpectralPlan};
use crate::statistics::median;
use crate::warning::Warning;
use crate::window::Window;

/// How an estimate was made.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Method {
    /// Windowed, overlapped Welch averaging (has leakage).
    Welch {
        /// Segment length, samples.
        segment_len: usize,
        /// Overlap, samples.
        overlap_samples: usize,
        /// Window.
        window: Window,
    },
    /// Period-locked averaging: each segment is one whole period, no window (leakage-free at
    /// the harmonics of the period).
    Synchronous {
        /// Period, samples.
        period_samples: usize,
    },
    /// The deconvolution of a whole sweep record ([`crate::sweep_run_frfs`]): no averages; the
    /// random error comes from the noise of the deconvolved impulse response.
    Sweep {
        /// Samples of impulse response kept (the lines are `fs / ir_samples` apart).
        ir_samples: usize,
    },
    /// Hammer hits aligned at their starts, force- and exponentially windowed, their spectra
    /// averaged ([`crate::impact_estimate`]).
    Impact {
        /// Samples per hit record (the lines are `fs / record_samples` apart).
        record_samples: usize,
        /// The exponential window's time constant, s: its damping is removed from the modes.
        tau_s: f64,
    },
}

impl Method {
    /// Whether the estimate is free of window leakage (period-locked).
    pub fn is_leakage_free(&self) -> bool {
        matches!(self, Method::Synchronous { .. })
    }

    /// The exponential window the estimate is seen through (impact runs), if any.
    pub fn exponential_window(&self) -> Option<crate::ExponentialWindow> {
        match *self {
            Method::Impact { tau_s, .. } => Some(crate::ExponentialWindow { tau_s }),
            _ => None,
        }
    }
}

/// Averaged auto- and cross-spectra of one input and `m` outputs, on the one-sided frequency
/// axis. Convention: `S_xy = E[conj(X)·Y]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrossSpectra {
    /// Frequency of each line, Hz.
    pub f_hz: Vec<f64>,
    /// Input auto-spectrum `S_xx` (units² /Hz or units², see `scaling`).
    pub sxx: Vec<f64>,
    /// Output auto-spectra `S_yy`, one vector per output.
    pub syy: Vec<Vec<f64>>,
    /// Cross-spectra `S_xy = E[conj(X)·Y]`, one vector per output.
    pub sxy: Vec<Vec<Complex64>>,
    /// Number of segments averaged.
    pub n_averages: usize,
    /// Effective number of independent averages (Welch's overlap correction; equal to
    /// `n_averages` without overlap).
    pub n_eff: f64,
    /// Period-locked runs with mean averaging only: the mean complex spectrum over the periods of
    /// every channel (input first), X̄ = (1/M) Σ_m X_m, scaled so that |X̄|² has the units of
    /// `sxx`. `None` for Welch estimates, whose segments are not phase-locked.
    pub mean_spectra: Option<Vec<Vec<Complex64>>>,
    /// Normalisation of the spectra.
    pub scaling: Scaling,
    /// Averaging used.
    pub averaging: Averaging,
    /// How the estimate was made.
    pub method: Method,
    /// Quality warnings.
    pub warnings: Vec<Warning>,
}

/// FRF estimate of one output against the input, with its random-error bounds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrfEstimate {
    /// Frequency of each line, Hz.
    pub f_hz: Vec<f64>,
    /// Input auto-spectrum.
    pub sxx: Vec<f64>,
    /// Output auto-spectrum.
    pub syy: Vec<f64>,
    /// Cross-spectrum `E[conj(X)·Y]`.
    pub sxy: Vec<Complex64>,
    /// `H1 = S_xy / S_xx` (unbiased by output noise); NaN where `S_xx = 0`.
    pub h1: Vec<Complex64>,
    /// `H2 = S_yy / S_yx` with `S_yx = conj(S_xy)` (unbiased by input noise); not finite where
    /// `S_xy = 0`.
    pub h2: Vec<Complex64>,
    /// Ordinary coherence `γ² = |S_xy|² / (S_xx S_yy)` in [0, 1] (0 where a spectrum is 0).
    pub coherence: Vec<f64>,
    /// Normalised random error of `|H1|`: `sqrt(1 − γ²) / (|γ| sqrt(2 n_eff))` (Bendat &
    /// Piersol); infinite where `γ² = 0`.
    pub rel_err: Vec<f64>,
    /// Standard deviation of the phase of H1, radians (≈ `rel_err`, Bendat & Piersol).
    pub phase_std_rad: Vec<f64>,
    /// The averaged-spectra estimate of a period-locked run ([`CrossSpectra::mean_spectra`]).
    pub averaged: Option<AveragedFrf>,
    /// Number of segments averaged.
    pub n_averages: usize,
    /// Effective number of independent averages used in the error formulas.
    pub n_eff: f64,
    /// How the estimate was made.
    pub method: Method,
}

/// The averaged-spectra FRF of a period-locked run, H = Ȳ/X̄ over M periods (Pintelon &
/// Schoukens, *System Identification: a Frequency Domain Approach*, 2nd ed., §2.5).
///
/// Noise on the input biases H1 = S_xy/S_xx by the factor S_xx/(S_xx + S_nn) at every line, and
/// more averages do not reduce it. With the periods' spectra averaged first, the noise in X̄ falls
/// as 1/M while the periodic input stays, so the bias is M times smaller. Noise on the input is
/// common to every output channel, so this is also what keeps a joint fit of several channels
/// unbiased. The random error comes from the sample (co)variances over the periods,
/// s²_X = (1/(M−1)) Σ|X_m − X̄|² and likewise s²_Y and s_XY = (1/(M−1)) Σ conj(X_m − X̄)(Y_m − Ȳ), to
/// first order:
///
/// ```text
/// ε² = (s²_Y/|Ȳ|² + s²_X/|X̄|² − 2 Re(s_XY / (conj(X̄) Ȳ))) / (2M)
/// ```
///
/// the relative error of |H| and about the phase standard deviation, as `rel_err` is for H1.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AveragedFrf {
    /// H = Ȳ/X̄; NaN where X̄ = 0.
    pub h: Vec<Complex64>,
    /// Normalised random error of |H| at each line (infinite where Ȳ or X̄ is 0).
    pub rel_err: Vec<f64>,
    /// Share of ε² that the input's noise contributes, (s²_X/|X̄|²)/(2Mε²) in [0, 1] (NaN where ε
    /// is not finite and positive). That part of the error is the same for every output of the
    /// run at the line: the outputs' errors correlate with coefficient √(q_a q_b).
    pub input_share: Vec<f64>,
    /// s²_X at each line, in the auto-spectra's scaling: with density scaling (the default) the
    /// one-sided PSD of the input channel's noise, units²/Hz (a periodic excitation is the same
    /// in every period, so the spread between periods is the noise's).
    pub input_noise: Vec<f64>,
    /// s²_Y at each line, likewise: the output channel's noise.
    pub output_noise: Vec<f64>,
    /// The degrees of freedom each line's `rel_err` rests on: 2(M − 1) times the lines its
    /// noise is pooled over ([`LINE_ERROR_DOF`]).
    pub error_dof: usize,
}

impl FrfEstimate {
    /// The estimate from the averaged auto- and cross-spectra of `n_averages` segments
    /// (`n_eff` independent ones): H1, H2, the coherence and the random error of H1 at every
    /// line, with the averaged-spectra estimate `averaged` of a period-locked run.
    #[allow(clippy::too_many_arguments)]
    pub fn from_spectra(
        f_hz: Vec<f64>,
        sxx: Vec<f64>,
        syy: Vec<f64>,
        sxy: Vec<Complex64>,
        averaged: Option<AveragedFrf>,
        n_averages: usize,
        n_eff: f64,
        method: Method,
    ) -> FrfEstimate {
        let nb = sxx.len();
        let mut h1 = Vec::with_capacity(nb);
        let mut h2 = Vec::with_capacity(nb);
        let mut coherence = Vec::with_capacity(nb);
        let mut rel_err = Vec::with_capacity(nb);
        let root_two_n = (2.0 * n_eff).sqrt();
        for k in 0..nb {
            h1.push(sxy[k] / sxx[k]);
            h2.push(Complex64::new(syy[k], 0.0) / sxy[k].conj());
            let denom = sxx[k] * syy[k];
            let g2 = if denom > 0.0 {
                (sxy[k].norm_sqr() / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            coherence.push(g2);
            rel_err.push(random_error(g2, root_two_n));
        }
        FrfEstimate {
            f_hz,
            sxx,
            syy,
            sxy,
            h1,
            h2,
            coherence,
            phase_std_rad: rel_err.clone(),
            rel_err,
            averaged,
            n_averages,
            n_eff,
            method,
        }
    }

    /// The estimate to use downstream: [`FrfEstimate::averaged`] when present (period-locked
    /// runs), H1 otherwise, with its random error.
    pub fn best(&self) -> (&[Complex64], &[f64]) {
        match &self.averaged {
            Some(a) => (&a.h, &a.rel_err),
            None => (&self.h1, &self.rel_err),
        }
    }

    /// The averages a line's random error rests on, as a number of averages N whose error has
    /// 2(N − 1) degrees of freedom: `error_dof / 2 + 1` for a period-locked estimate (its
    /// pooled lines counted), `n_averages` otherwise.
    pub fn error_averages(&self) -> usize {
        self.averaged
            .as_ref()
            .map_or(self.n_averages, |a| a.error_dof / 2 + 1)
    }

    /// `AveragedFrf::input_share` of a period-locked run, `None` otherwise.
    pub fn input_share(&self) -> Option<&[f64]> {
        self.averaged.as_ref().map(|a| a.input_share.as_slice())
    }

    /// Frequency spacing between lines, Hz.
    pub fn line_spacing_hz(&self) -> f64 {
        if self.f_hz.len() > 1 {
            self.f_hz[1] - self.f_hz[0]
        } else {
            0.0
        }
    }
}

impl CrossSpectra {
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.syy.len()
    }

    /// The FRF quantities of output `index`.
    pub fn frf(&self, index: usize) -> Result<FrfEstimate, Error> {
        if index >= self.n_outputs() {
            return Err(Error::NoSuchOutput {
                index,
                n_outputs: self.n_outputs(),
            });
        }
        let averaged = self.mean_spectra.as_ref().and_then(|mean| {
            AveragedFrf::from_moments(
                &mean[0],
                &mean[index + 1],
                &self.sxx,
                &self.syy[index],
                &self.sxy[index],
                self.n_averages,
            )
        });
        Ok(FrfEstimate::from_spectra(
            self.f_hz.clone(),
            self.sxx.clone(),
            self.syy[index].clone(),
            self.sxy[index].clone(),
            averaged,
            self.n_averages,
            self.n_eff,
            self.method,
        ))
    }

    /// The FRF quantities of every output.
    pub fn frfs(&self) -> Vec<FrfEstimate> {
        (0..self.n_outputs())
            .map(|i| self.frf(i).expect("index in range"))
            .collect()
    }
}

impl AveragedFrf {
    /// From the mean spectra X̄, Ȳ and the mean-averaged auto- and cross-spectra (same scaling)
    /// of `m` periods; `None` for fewer than two periods. The sample (co)variances are
    /// m/(m − 1)·(S − X̄*Ȳ).
    pub fn from_moments(
        x: &[Complex64],
        y: &[Complex64],
        sxx: &[f64],
        syy: &[f64],
        sxy: &[Complex64],
        m: usize,
    ) -> Option<AveragedFrf> {
        if m < 2 {
            return None;
        }
        let mf = m as f64;
        let unbias = mf / (mf - 1.0);
        let n = x.len();
        let h: Vec<Complex64> = (0..n).map(|k| y[k] / x[k]).collect();
        let mut input_noise = Vec::with_capacity(n);
        let mut output_noise = Vec::with_capacity(n);
        // Per line: the spread of the input's and the output's sensor noise and of the true
        // input, s²_X = s²_nx + s²_t, s²_Y = s²_ny + |H|²s²_t, s_XY = H·s²_t (docs/physics.md).
        let mut parts: Vec<[f64; 3]> = Vec::with_capacity(n);
        for k in 0..n {
            let (px, py) = (x[k].norm_sqr(), y[k].norm_sqr());
            let s2x = (unbias * (sxx[k] - px)).max(0.0);
            let s2y = (unbias * (syy[k] - py)).max(0.0);
            input_noise.push(s2x);
            output_noise.push(s2y);
            let sxy_c = unbias * (sxy[k] - x[k].conj() * y[k]);
            let true_input = if py > 0.0 { (sxy_c / h[k]).re } else { 0.0 };
            parts.push([
                s2x - true_input,
                s2y - h[k].norm_sqr() * true_input,
                true_input,
            ]);
        }
        let (pooled, lines) = pool_lines(&parts, x, m);
        let mut rel_err = Vec::with_capacity(n);
        let mut input_share = Vec::with_capacity(n);
        for k in 0..n {
            let (px, py) = (x[k].norm_sqr(), y[k].norm_sqr());
            let (e, q) = if px > 0.0 && py > 0.0 {
                // ε² = (s²_ny/|Ȳ|² + s²_nx/|X̄|²)/(2M): the true input's variation cancels.
                // No positive variance: nothing is known of the line's error, it has no weight.
                let [nx, ny, t] = pooled[k];
                let v = ny / py + nx / px;
                if v > 0.0 {
                    ((v / (2.0 * mf)).sqrt(), ((nx + t) / px / v).clamp(0.0, 1.0))
                } else {
                    (f64::INFINITY, f64::NAN)
                }
            } else {
                (f64::INFINITY, f64::NAN)
            };
            rel_err.push(e);
            input_share.push(q);
        }
        Some(AveragedFrf {
            h,
            rel_err,
            input_share,
            input_noise,
            output_noise,
            error_dof: 2 * (m - 1) * lines,
        })
    }
}

/// The fewest degrees of freedom the random error of a period-locked line rests on. A line's own
/// spread over M periods has 2(M − 1); the fit weighs the line by the inverse of the variance it
/// gives, whose mean is ν/(ν − 2) times the true inverse for ν degrees of freedom: infinite at
/// two periods, where a few lines whose spread is small by chance carry a fit. Below this, the
/// noise parts of each line are pooled with those of its nearest excited lines until
/// 2(M − 1)·lines reaches it (at 20: weights 1.11 times theirs on average, σ about 5 % small),
/// in runs of fewer than [`POOLED_BELOW_AVERAGES`] periods averaged.
pub const LINE_ERROR_DOF: usize = 20;

/// Runs averaging this many periods or more keep every line's own spread (and the coherence
/// test for a response): from five the weights' mean is at most 1.33 times theirs, and a line's
/// own spread also sees what is confined to it (the distortion and the unsettled transient at a
/// lightly damped mode of a real structure).
pub const POOLED_BELOW_AVERAGES: usize = 5;

/// `parts` pooled over the nearest lines where X̄ ≠ 0 (see [`LINE_ERROR_DOF`]): the mean over
/// a window of L lines, L odd, the fewest with 2(M − 1)·L ≥ [`LINE_ERROR_DOF`], kept inside
/// the excited lines at the edges; every line as it is from [`POOLED_BELOW_AVERAGES`] periods.
/// With the lines pooled (1: none).
fn pool_lines(parts: &[[f64; 3]], x: &[Complex64], m: usize) -> (Vec<[f64; 3]>, usize) {
    if m >= POOLED_BELOW_AVERAGES {
        return (parts.to_vec(), 1);
    }
    let dof = 2 * (m - 1);
    let mut lines = LINE_ERROR_DOF.div_ceil(dof);
    if lines <= 1 {
        return (parts.to_vec(), 1);
    }
    if lines % 2 == 0 {
        lines += 1;
    }
    let excited: Vec<usize> = (0..x.len()).filter(|&k| x[k].norm_sqr() > 0.0).collect();
    let mut out = parts.to_vec();
    if excited.len() < lines {
        return (out, 1);
    }
    let half = lines / 2;
    for (i, &k) in excited.iter().enumerate() {
        let start = i.saturating_sub(half).min(excited.len() - lines);
        let mut sum = [0.0; 3];
        for &j in &excited[start..start + lines] {
            for (s, p) in sum.iter_mut().zip(&parts[j]) {
                *s += p;
            }
        }
        out[k] = sum.map(|s| s / lines as f64);
    }
    (out, lines)
}

/// `sqrt(1 − γ²) / (|γ| sqrt(2 n))`, with `root_two_n = sqrt(2 n)`.
fn random_error(g2: f64, root_two_n: f64) -> f64 {
    if g2 <= 0.0 {
        f64::INFINITY
    } else {
        (1.0 - g2).sqrt() / (g2.sqrt() * root_two_n)
    }
}

/// Per-segment spectra kept for median averaging.
#[derive(Debug, Clone, Default)]
struct MedianStore {
    sxx: Vec<f64>,
    syy: Vec<Vec<f64>>,
    sxy_re: Vec<Vec<f64>>,
    sxy_im: Vec<Vec<f64>>,
}

/// Samples per channel that the in-memory estimate hands the accumulator at a time, so that it
/// holds a bounded copy of the record, not all of it.
const BATCH_SAMPLES: usize = 1 << 17;

/// Samples per channel of one group of consecutive segments (at least one segment): the unit of
/// work of one task, whose segments are transformed and summed together while their spectra
/// are in cache.
const GROUP_SAMPLES: usize = 1 << 15;

/// Groups in flight per thread of the pool: enough that a thread that finishes a group finds
/// another while the caller reads the next block, few enough to bound the samples they hold.
const GROUPS_IN_FLIGHT_PER_THREAD: usize = 2;

/// Streaming Welch accumulator for one input and `n_outputs` outputs.
///
/// [`WelchAccumulator::push`] takes blocks of any length (one slice per channel, channel 0 the
/// input; [`WelchAccumulator::push_owned`] takes the vectors themselves and copies nothing).
/// The segments are taken in groups of consecutive segments (`GROUP_SAMPLES` samples, at least
/// one segment), each group a task on the rayon thread pool (`RAYON_NUM_THREADS` threads; one
/// per core by default) that transforms its segments channel by channel and adds each
/// segment's products to the group's sums while the spectra are in cache. The tasks run while
/// the caller reads on: `push` returns once a block's complete groups are handed out, waiting
/// only when `GROUPS_IN_FLIGHT_PER_THREAD` groups per thread are in flight (and then running
/// pool work itself if called from the pool). The group sums are added to the totals in group
/// order, by whichever task completes the sequence.
///
/// Where the groups start depends only on the segment's number in the record, and a group is
/// handed out only when complete, so the result has the same bits for any number of threads and
/// any division of the record into blocks. The accumulator holds the samples from the next
/// group on and those of the groups in flight (shared with their tasks, not copied), so memory
/// does not depend on the record length (except with [`Averaging::Median`], which keeps every
/// segment's spectra).
pub struct WelchAccumulator {
    plan: Arc<SpectralPlan>,
    n_outputs: usize,
    /// The samples from (the piece holding) the next segment start on, in record order.
    pieces: VecDeque<Piece>,
    next_start: u64,
    total: u64,
    /// Segments per group.
    group_segments: usize,
    /// Groups handed to the pool, and their segments.
    groups_spawned: usize,
    segments_spawned: usize,
    shared: Arc<Shared>,
    median: bool,
    sums: bool,
    method: Method,
}

impl std::fmt::Debug for WelchAccumulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WelchAccumulator")
            .field("plan", &self.plan)
            .field("n_outputs", &self.n_outputs)
            .field("samples_pushed", &self.total)
            .field("segments", &self.segments_spawned)
            .field("method", &self.method)
            .finish_non_exhaustive()
    }
}

/// A stretch of the record, one vector per channel, shared with the tasks that read it.
#[derive(Debug, Clone)]
struct Piece {
    start: u64,
    channels: Arc<Vec<Vec<f64>>>,
}

impl Piece {
    fn end(&self) -> u64 {
        self.start + self.channels[0].len() as u64
    }
}

/// What the caller and the tasks share.
struct Shared {
    state: Mutex<State>,
    /// Signalled whenever a task ends.
    changed: Condvar,
}

struct State {
    totals: Totals,
    /// The next group to add to the totals.
    next: usize,
    /// Groups done but not added yet (a group before them is still running).
    finished: BTreeMap<usize, GroupSlot>,
    /// Buffers of groups added, for the next groups.
    free: Vec<GroupSlot>,
    in_flight: usize,
    /// The first panic of a task, handed on to the caller.
    panic: Option<Box<dyn std::any::Any + Send>>,
}

/// What the segments accumulated so far add up to.
#[derive(Debug, Clone)]
struct Totals {
    sxx: Vec<f64>,
    syy: Vec<Vec<f64>>,
    sxy: Vec<Vec<Complex64>>,
    median: Option<MedianStore>,
    /// Σ_m X_m per channel, for period-locked estimates ([`CrossSpectra::mean_spectra`]).
    sums: Option<Vec<Vec<Complex64>>>,
    n_segments: usize,
}

/// One task's buffers: its scratch, its segment's spectra and its group's sums.
#[derive(Debug)]
struct GroupSlot {
    scratch: SegmentScratch,
    /// The spectra of the segment being added, one per channel; with median averaging, of every
    /// segment of the group (segment-major).
    spectra: Vec<Vec<Complex64>>,
    /// The group's sums, laid out as the totals (their median store unused).
    sums: Totals,
}

/// One group handed to the pool.
struct GroupTask {
    plan: Arc<SpectralPlan>,
    shared: Arc<Shared>,
    group: usize,
    starts: Vec<u64>,
    /// The pieces that the group's segments lie in.
    pieces: Vec<Piece>,
    slot: GroupSlot,
    median: bool,
}

impl SpectralPlan {
    /// A streaming accumulator for one input and `n_outputs` outputs.
    pub fn accumulator(&self, n_outputs: usize) -> WelchAccumulator {
        WelchAccumulator::new(self, n_outputs)
    }

    /// In-memory estimate: `x` is the input, `ys` the outputs (all of the same length).
    pub fn estimate(&self, x: &[f64], ys: &[&[f64]]) -> Result<CrossSpectra, Error> {
        let mut acc = self.accumulator(ys.len());
        let mut channels = Vec::with_capacity(ys.len() + 1);
        channels.push(x);
        channels.extend_from_slice(ys);
        // In pieces, so that the accumulator copies a bounded part of the record at a time;
        // where the record is divided does not change a bit.
        let len = x.len();
        let mut at = 0;
        loop {
            let end = (at + BATCH_SAMPLES).min(len);
            let block: Vec<&[f64]> = channels
                .iter()
                .map(|c| c.get(at..end.min(c.len())).unwrap_or(&[]))
                .collect();
            acc.push(&block)?;
            if end >= len {
                break;
            }
            at = end;
        }
        acc.finish()
    }
}

/// Validates `config`, then estimates the spectra of `x` (input) and `ys` (outputs) in memory.
pub fn estimate(config: &AnalysisConfig, x: &[f64], ys: &[&[f64]]) -> Result<CrossSpectra, Error> {
    SpectralPlan::new(config)?.estimate(x, ys)
}

impl Totals {
    fn zeros(nb: usize, n_outputs: usize, median: bool, sums: bool) -> Totals {
        let zero = Complex64::new(0.0, 0.0);
        Totals {
            sxx: vec![0.0; nb],
            syy: vec![vec![0.0; nb]; n_outputs],
            sxy: vec![vec![zero; nb]; n_outputs],
            median: median.then(|| MedianStore {
                sxx: Vec::new(),
                syy: vec![Vec::new(); n_outputs],
                sxy_re: vec![Vec::new(); n_outputs],
                sxy_im: vec![Vec::new(); n_outputs],
            }),
            sums: sums.then(|| vec![vec![zero; nb]; n_outputs + 1]),
            n_segments: 0,
        }
    }

    /// Sets (`first`) or adds to the sums the products of one segment's `spectra` (input
    /// first).
    fn add_segment(&mut self, spectra: &[Vec<Complex64>], first: bool) {
        let x = &spectra[0];
        add_power(&mut self.sxx, x, first);
        for ((syy, sxy), y) in self.syy.iter_mut().zip(&mut self.sxy).zip(&spectra[1..]) {
            add_power(syy, y, first);
            add_cross(sxy, x, y, first);
        }
        if let Some(sums) = &mut self.sums {
            for (sum, y) in sums.iter_mut().zip(spectra) {
                if first {
                    sum.copy_from_slice(y);
                } else {
                    for (a, b) in sum.iter_mut().zip(y) {
                        *a += b;
                    }
                }
            }
        }
        self.n_segments += 1;
    }

    /// Adds a group's sums (mean averaging).
    fn add_group(&mut self, group: &Totals) {
        for (a, b) in self.sxx.iter_mut().zip(&group.sxx) {
            *a += b;
        }
        for (a, b) in self.syy.iter_mut().zip(&group.syy) {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b;
            }
        }
        for (a, b) in self.sxy.iter_mut().zip(&group.sxy) {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b;
            }
        }
        if let (Some(a), Some(b)) = (&mut self.sums, &group.sums) {
            for (a, b) in a.iter_mut().zip(b) {
                for (a, b) in a.iter_mut().zip(b) {
                    *a += b;
                }
            }
        }
        self.n_segments += group.n_segments;
    }

    /// Keeps the products of every segment of `spectra` (segment-major, `nch` channels each)
    /// for the medians, in segment order.
    fn keep_segments(&mut self, spectra: &[Vec<Complex64>], nch: usize) {
        let store = self.median.as_mut().expect("median averaging");
        for segment in spectra.chunks_exact(nch) {
            let x = &segment[0];
            store.sxx.extend(x.iter().map(|c| c.norm_sqr()));
            for (i, y) in segment[1..].iter().enumerate() {
                store.syy[i].extend(y.iter().map(|c| c.norm_sqr()));
                for (xk, yk) in x.iter().zip(y) {
                    let c = xk.conj() * yk;
                    store.sxy_re[i].push(c.re);
                    store.sxy_im[i].push(c.im);
                }
            }
            self.n_segments += 1;
        }
    }
}

// The per-line sums of a segment, compiled also for AVX2 and chosen at run time: the same
// multiplications and additions in the same order (no fused multiply-add), so the same bits.

/// Sets (`first`) or adds |z|² of each line of `z` into `sum`.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn add_power(sum: &mut [f64], z: &[Complex64], first: bool) {
    if first {
        for (s, zk) in sum.iter_mut().zip(z) {
            *s = zk.norm_sqr();
        }
    } else {
        for (s, zk) in sum.iter_mut().zip(z) {
            *s += zk.norm_sqr();
        }
    }
}

/// Sets (`first`) or adds conj(x)·y of each line into `sum`.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn add_cross(sum: &mut [Complex64], x: &[Complex64], y: &[Complex64], first: bool) {
    if first {
        for ((c, xk), yk) in sum.iter_mut().zip(x).zip(y) {
            *c = xk.conj() * yk;
        }
    } else {
        for ((c, xk), yk) in sum.iter_mut().zip(x).zip(y) {
            *c += xk.conj() * yk;
        }
    }
}

impl GroupTask {
    /// Transforms the group's segments, then adds the group (and every done group after it,
    /// when the ones before are in) to the totals.
    fn run(self) {
        let GroupTask {
            plan,
            shared,
            group,
            starts,
            pieces,
            mut slot,
            median,
        } = self;
        let filled = catch_unwind(AssertUnwindSafe(|| {
            fill_group(&plan, &mut slot, &starts, &pieces, median);
        }));
        // The samples are no longer needed: let the caller's memory go before the merge.
        drop(pieces);
        let mut state = lock(&shared.state);
        let st = &mut *state;
        st.in_flight -= 1;
        match filled {
            Ok(()) => {
                st.finished.insert(group, slot);
                let nch = st.totals.syy.len() + 1;
                while let Some(slot) = st.finished.remove(&st.next) {
                    if median {
                        let used = slot.sums.n_segments;
                        st.totals.keep_segments(&slot.spectra[..used * nch], nch);
                    } else {
                        st.totals.add_group(&slot.sums);
                    }
                    st.free.push(slot);
                    st.next += 1;
                }
            }
            Err(panic) => {
                st.panic.get_or_insert(panic);
            }
        }
        drop(state);
        shared.changed.notify_all();
    }
}

/// Transforms the segments starting at `starts` (within `pieces`) of every channel into
/// `slot`, adding their products to its sums (mean averaging) or keeping their spectra
/// (median).
fn fill_group(
    plan: &SpectralPlan,
    slot: &mut GroupSlot,
    starts: &[u64],
    pieces: &[Piece],
    median: bool,
) {
    let GroupSlot {
        scratch,
        spectra,
        sums,
    } = slot;
    let nch = sums.syy.len() + 1;
    sums.n_segments = 0;
    for (k, &start) in starts.iter().enumerate() {
        let spectra = if median {
            &mut spectra[k * nch..(k + 1) * nch]
        } else {
            &mut spectra[..]
        };
        for (channel, spectrum) in spectra.iter_mut().enumerate() {
            let parts = segment_parts(pieces, channel, start, plan.segment_len());
            plan.transform_pieces(scratch, &parts, spectrum);
        }
        if median {
            sums.n_segments += 1;
        } else {
            sums.add_segment(spectra, k == 0);
        }
    }
}

impl WelchAccumulator {
    /// A new accumulator for `plan` (cloned) with `n_outputs` outputs.
    pub fn new(plan: &SpectralPlan, n_outputs: usize) -> WelchAccumulator {
        let median = plan.config().averaging == Averaging::Median;
        WelchAccumulator {
            plan: Arc::new(plan.clone()),
            n_outputs,
            pieces: VecDeque::new(),
            next_start: 0,
            total: 0,
            group_segments: (GROUP_SAMPLES / plan.segment_len()).max(1),
            groups_spawned: 0,
            segments_spawned: 0,
            shared: Arc::new(Shared {
                state: Mutex::new(State {
                    totals: Totals::zeros(plan.n_bins(), n_outputs, median, false),
                    next: 0,
                    finished: BTreeMap::new(),
                    free: Vec::new(),
                    in_flight: 0,
                    panic: None,
                }),
                changed: Condvar::new(),
            }),
            median,
            sums: false,
            method: Method::Welch {
                segment_len: plan.segment_len(),
                overlap_samples: plan.overlap_samples(),
                window: plan.config().window,
            },
        }
    }

    /// Skips the first `samples` samples of the record (used to drop a transient).
    pub(crate) fn skip_leading(mut self, samples: u64) -> Self {
        self.next_start = samples;
        self
    }

    pub(crate) fn with_method(mut self, method: Method) -> Self {
        if method.is_leakage_free() && !self.median {
            self.sums = true;
            let zero = Complex64::new(0.0, 0.0);
            let mut st = lock(&self.shared.state);
            st.totals.sums = Some(vec![vec![zero; self.plan.n_bins()]; self.n_outputs + 1]);
            st.free.clear();
        }
        self.method = method;
        self
    }

    /// Samples pushed so far, per channel.
    pub fn samples_pushed(&self) -> u64 {
        self.total
    }

    /// Segments taken so far (transformed, or being transformed on the pool).
    pub fn n_segments(&self) -> usize {
        self.segments_spawned
    }

    /// Samples per channel the accumulator holds for segments not yet handed out.
    pub fn samples_held(&self) -> u64 {
        self.pieces.front().map_or(0, |p| self.total - p.start)
    }

    /// Consumes one block: `block[0]` is the input, `block[1..]` the outputs, all the same
    /// length (any length, including 0). The samples are copied.
    pub fn push(&mut self, block: &[&[f64]]) -> Result<(), Error> {
        let len = self.check_block(block.iter().map(|c| c.len()))?;
        if len == 0 {
            return Ok(());
        }
        if !self.extend_last(block, len) {
            let channels = block.iter().map(|c| c.to_vec()).collect();
            self.add_piece(channels, len);
        }
        self.spawn_ready(false);
        Ok(())
    }

    /// Consumes one block as [`WelchAccumulator::push`] does, taking its vectors (no copy,
    /// unless the block is shorter than a segment and follows another short one).
    pub fn push_owned(&mut self, block: Vec<Vec<f64>>) -> Result<(), Error> {
        let len = self.check_block(block.iter().map(Vec::len))?;
        if len == 0 {
            return Ok(());
        }
        let slices: Vec<&[f64]> = block.iter().map(Vec::as_slice).collect();
        if len >= self.plan.segment_len() || !self.extend_last(&slices, len) {
            self.add_piece(block, len);
        }
        self.spawn_ready(false);
        Ok(())
    }

    /// The block's length, after checking its channel count and lengths.
    fn check_block(&self, lens: impl ExactSizeIterator<Item = usize>) -> Result<usize, Error> {
        let nch = self.n_outputs + 1;
        if lens.len() != nch {
            return Err(Error::ChannelCount {
                expected: nch,
                got: lens.len(),
            });
        }
        let mut len = None;
        for (channel, got) in lens.enumerate() {
            let expected = *len.get_or_insert(got);
            if got != expected {
                return Err(Error::ChannelLength {
                    channel,
                    expected,
                    got,
                });
            }
        }
        Ok(len.unwrap_or(0))
    }

    /// Appends a block to the last piece when that piece is shorter than a segment and no task
    /// holds it (blocks read message by message then make few pieces); false otherwise.
    fn extend_last(&mut self, block: &[&[f64]], len: usize) -> bool {
        let n = self.plan.segment_len();
        let Some(last) = self.pieces.back_mut() else {
            return false;
        };
        if last.channels[0].len() >= n {
            return false;
        }
        let Some(channels) = Arc::get_mut(&mut last.channels) else {
            return false;
        };
        for (c, b) in channels.iter_mut().zip(block) {
            c.extend_from_slice(b);
        }
        self.total += len as u64;
        true
    }

    fn add_piece(&mut self, channels: Vec<Vec<f64>>, len: usize) {
        self.pieces.push_back(Piece {
            start: self.total,
            channels: Arc::new(channels),
        });
        self.total += len as u64;
    }

    /// Segments that the samples pushed so far complete and that are not handed out yet.
    fn ready_segments(&self) -> usize {
        let n = self.plan.segment_len() as u64;
        if self.next_start + n > self.total {
            return 0;
        }
        ((self.total - n - self.next_start) / self.plan.step() as u64) as usize + 1
    }

    /// Hands the complete groups to the pool (and with `at_end`, the last, partial one), then
    /// lets go of the pieces no later segment needs.
    fn spawn_ready(&mut self, at_end: bool) {
        let g = self.group_segments;
        let n = self.plan.segment_len() as u64;
        let step = self.plan.step() as u64;
        let limit = GROUPS_IN_FLIGHT_PER_THREAD * rayon::current_num_threads();
        loop {
            let ready = self.ready_segments();
            let count = if ready >= g || (at_end && ready > 0) {
                ready.min(g)
            } else {
                0
            };
            if count == 0 {
                break;
            }
            self.wait(|st| st.in_flight < limit);
            let starts: Vec<u64> = (0..count as u64)
                .map(|i| self.next_start + i * step)
                .collect();
            let (first, end) = (starts[0], starts[count - 1] + n);
            let pieces: Vec<Piece> = self
                .pieces
                .iter()
                .filter(|p| p.end() > first && p.start < end)
                .cloned()
                .collect();
            let slot = {
                let mut st = lock(&self.shared.state);
                st.in_flight += 1;
                st.free.pop()
            }
            .unwrap_or_else(|| self.make_slot());
            let task = GroupTask {
                plan: Arc::clone(&self.plan),
                shared: Arc::clone(&self.shared),
                group: self.groups_spawned,
                starts,
                pieces,
                slot,
                median: self.median,
            };
            rayon::spawn(move || task.run());
            self.groups_spawned += 1;
            self.segments_spawned += count;
            self.next_start += count as u64 * step;
        }
        while self
            .pieces
            .front()
            .is_some_and(|p| p.end() <= self.next_start)
        {
            self.pieces.pop_front();
        }
    }

    fn make_slot(&self) -> GroupSlot {
        let nch = self.n_outputs + 1;
        let buffers = if self.median {
            self.group_segments * nch
        } else {
            nch
        };
        GroupSlot {
            scratch: self.plan.make_scratch(),
            spectra: vec![self.plan.make_output_vec(); buffers],
            sums: Totals::zeros(self.plan.n_bins(), self.n_outputs, false, self.sums),
        }
    }

    /// Waits until `done` holds for the shared state or a task has panicked (whose panic is
    /// then handed on). Called from a thread of the pool, it runs the pool's work meanwhile, so
    /// that it never waits on a task queued behind it.
    fn wait(&self, done: impl Fn(&State) -> bool) {
        loop {
            {
                let mut st = lock(&self.shared.state);
                if let Some(panic) = st.panic.take() {
                    drop(st);
                    resume_unwind(panic);
                }
                if done(&st) {
                    return;
                }
            }
            if let Some(rayon::Yield::Executed) = rayon::yield_now() {
                continue;
            }
            let st = lock(&self.shared.state);
            if st.panic.is_none() && !done(&st) {
                // A timeout as well: a pool thread looks for work to run again.
                let _ = self
                    .shared
                    .changed
                    .wait_timeout(st, Duration::from_millis(1));
            }
        }
    }

    /// Averages and scales what was accumulated (after transforming the segments still
    /// waiting).
    pub fn finish(mut self) -> Result<CrossSpectra, Error> {
        self.spawn_ready(true);
        self.wait(|st| st.in_flight == 0);
        let totals = {
            let mut st = lock(&self.shared.state);
            debug_assert_eq!(st.next, self.groups_spawned, "every group added");
            std::mem::replace(&mut st.totals, Totals::zeros(0, 0, false, false))
        };
        if totals.n_segments == 0 {
            return Err(Error::TooShort {
                what: "one segment",
                needed: (self.next_start + self.plan.segment_len() as u64) as usize,
                got: self.total as usize,
            });
        }
        let plan = &self.plan;
        let nb = plan.n_bins();
        let k = totals.n_segments;
        let (mut sxx, mut syy, mut sxy, norm) = match totals.median {
            None => (totals.sxx, totals.syy, totals.sxy, 1.0 / k as f64),
            Some(store) => {
                let bias = median_bias(k);
                let sxx = column_medians(&store.sxx, nb, k);
                let syy = store.syy.iter().map(|s| column_medians(s, nb, k)).collect();
                let sxy = store
                    .sxy_re
                    .iter()
                    .zip(&store.sxy_im)
                    .map(|(re, im)| {
                        column_medians(re, nb, k)
                            .into_iter()
                            .zip(column_medians(im, nb, k))
                            .map(|(r, i)| Complex64::new(r, i))
                            .collect()
                    })
                    .collect();
                (sxx, syy, sxy, 1.0 / bias)
            }
        };
        let base = plan.scale() * norm;
        let factors: Vec<f64> = (0..nb).map(|j| base * plan.one_sided_factor(j)).collect();
        for (s, f) in sxx.iter_mut().zip(&factors) {
            *s *= f;
        }
        for i in 0..self.n_outputs {
            for ((a, b), f) in syy[i].iter_mut().zip(sxy[i].iter_mut()).zip(&factors) {
                *a *= f;
                *b *= f;
            }
        }
        let mean_spectra = totals.sums.map(|sums| {
            let inv = 1.0 / k as f64;
            sums.into_iter()
                .map(|sum| {
                    sum.into_iter()
                        .enumerate()
                        .map(|(j, v)| v * (inv * (plan.scale() * plan.one_sided_factor(j)).sqrt()))
                        .collect()
                })
                .collect()
        });
        Ok(CrossSpectra {
            f_hz: plan.f_hz().to_vec(),
            sxx,
            syy,
            sxy,
            n_averages: k,
            n_eff: plan.effective_averages(k),
            mean_spectra,
            scaling: plan.config().scaling,
            averaging: plan.config().averaging,
            method: self.method,
            warnings: Vec::new(),
        })
    }
}

/// Locks `m`; a task that panicked holding it left nothing half-done that matters here (the
/// panic is handed on by the pool).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Channel `channel`'s samples `[start, start + n)`, as the slices of `pieces` (in record
/// order, covering those samples) that hold them.
fn segment_parts(pieces: &[Piece], channel: usize, start: u64, n: usize) -> Vec<&[f64]> {
    let mut parts = Vec::with_capacity(2);
    let mut filled = 0;
    for p in pieces {
        let at = start + filled as u64;
        if p.end() <= at {
            continue;
        }
        let from = (at - p.start) as usize;
        let samples = &p.channels[channel];
        let take = (samples.len() - from).min(n - filled);
        parts.push(&samples[from..from + take]);
        filled += take;
        if filled == n {
            return parts;
        }
    }
    unreachable!("a group's pieces cover its segments");
}

/// scipy's median bias `1 + Σ_{i=1}^{⌊(K−1)/2⌋} (1/(2i+1) − 1/(2i))`: the ratio of the median to
/// the mean of a χ²₂ variable for `K` samples.
pub(crate) fn median_bias(k: usize) -> f64 {
    1.0 + (1..=(k.saturating_sub(1)) / 2)
        .map(|i| {
            let ii = 2.0 * i as f64;
            1.0 / (ii + 1.0) - 1.0 / ii
        })
        .sum::<f64>()
}

/// Median of each of `nb` columns of a row-major `k × nb` array (numpy's median: the mean of
/// the two middle values for even `k`).
fn column_medians(data: &[f64], nb: usize, k: usize) -> Vec<f64> {
    let mut col = vec![0.0; k];
    (0..nb)
        .map(|j| {
            for (r, c) in col.iter_mut().enumerate() {
                *c = data[r * nb + j];
            }
            median(&mut col)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Detrend, Overlap};
    use crate::testutil::{
        assert_all_close_to_max, assert_complex_close_to_max, assert_rel_close, filter_circular,
        naive_welch, random_signal,
    };
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::PI;

    fn cfg(n: usize, overlap: usize, window: Window, scaling: Scaling) -> AnalysisConfig {
        AnalysisConfig {
            segment_len: n,
            overlap: Overlap::Samples(overlap),
            window,
            detrend: Detrend::Constant,
            averaging: Averaging::Mean,
            scaling,
            sample_rate_hz: 250.0,
        }
    }

    #[test]
    fn matches_naive_welch_for_odd_even_and_prime_lengths() {
        for (i, &(n, ov)) in [(16usize, 8usize), (15, 7), (17, 5), (31, 0), (64, 48)]
            .iter()
            .enumerate()
        {
            for window in [Window::Hann, Window::FlatTop, Window::Tukey { alpha: 0.3 }] {
                for scaling in [Scaling::Density, Scaling::Spectrum] {
                    let seed = 100 + i as u64;
                    let x = random_signal(20 * n + 3, seed);
                    let y1 = random_signal(20 * n + 3, seed + 1000);
                    let y2: Vec<f64> = x.iter().zip(&y1).map(|(a, b)| 0.3 * a - b).collect();
                    let plan = SpectralPlan::new(&cfg(n, ov, window, scaling)).unwrap();
                    let s = plan.estimate(&x, &[&y1, &y2]).unwrap();
                    let w = window.samples(n);
                    let what = format!("n={n} {window:?} {scaling:?}");
                    let rxx = naive_welch(&x, &x, &w, n - ov, plan.scale());
                    let rxx: Vec<f64> = rxx.iter().map(|c| c.re).collect();
                    assert_all_close_to_max(&s.sxx, &rxx, 1e-12, &format!("Sxx {what}"));
                    for (j, y) in [&y1, &y2].iter().enumerate() {
                        let ryy: Vec<f64> = naive_welch(y, y, &w, n - ov, plan.scale())
                            .iter()
                            .map(|c| c.re)
                            .collect();
                        assert_all_close_to_max(&s.syy[j], &ryy, 1e-12, &format!("Syy {what}"));
                        let rxy = naive_welch(&x, y, &w, n - ov, plan.scale());
                        assert_complex_close_to_max(&s.sxy[j], &rxy, 1e-12, &format!("Sxy {what}"));
                        // Derived quantities from the naive spectra.
                        let frf = s.frf(j).unwrap();
                        for k in 0..rxy.len() {
                            let h1 = rxy[k] / rxx[k];
                            let h2 = ryy[k] / rxy[k].conj();
                            let g2 = rxy[k].norm_sqr() / (rxx[k] * ryy[k]);
                            assert!(
                                (frf.h1[k] - h1).norm() <= 1e-9 * h1.norm(),
                                "H1 {what} k={k}"
                            );
                            assert!(
                                (frf.h2[k] - h2).norm() <= 1e-9 * h2.norm(),
                                "H2 {what} k={k}"
                            );
                            assert!((frf.coherence[k] - g2).abs() <= 1e-9, "γ² {what} k={k}");
                        }
                    }
                    assert_eq!(s.n_averages, plan.n_segments(x.len()));
                }
            }
        }
    }

    #[test]
    fn streaming_with_random_blocks_equals_in_memory() {
        for averaging in [Averaging::Mean, Averaging::Median] {
            let n = 64;
            let config = AnalysisConfig {
                averaging,
                ..cfg(n, 40, Window::Hann, Scaling::Density)
            };
            let plan = SpectralPlan::new(&config).unwrap();
            let len = 5000;
            let x = random_signal(len, 1);
            let y = random_signal(len, 2);
            let reference = plan.estimate(&x, &[&y]).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut acc = plan.accumulator(1);
            let mut pos = 0;
            while pos < len {
                let size = match rng.random_range(0..4) {
                    0 => 0,
                    1 => rng.random_range(1..8),
                    2 => rng.random_range(1..2 * n),
                    _ => rng.random_range(1..700),
                }
                .min(len - pos);
                acc.push(&[&x[pos..pos + size], &y[pos..pos + size]])
                    .unwrap();
                // Less than a whole group waits, in the piece that holds the next segment
                // start and the ones after it (a piece is at most a segment plus a block).
                let group_span = (acc.group_segments - 1) * plan.step() + n;
                assert!(
                    acc.samples_held() < (group_span + 3 * n + 700) as u64,
                    "the accumulator holds less than a group's span and a piece"
                );
                pos += size;
            }
            let streamed = acc.finish().unwrap();
            assert_eq!(streamed.n_averages, reference.n_averages);
            assert_all_close_to_max(&streamed.sxx, &reference.sxx, 1e-15, "Sxx");
            assert_complex_close_to_max(&streamed.sxy[0], &reference.sxy[0], 1e-15, "Sxy");
        }
    }

    /// Every number of an estimate, as bits.
    fn bits(s: &CrossSpectra) -> Vec<u64> {
        let complex = |v: &[Complex64]| {
            v.iter()
                .flat_map(|c| [c.re.to_bits(), c.im.to_bits()])
                .collect::<Vec<_>>()
        };
        let mut out: Vec<u64> = s.sxx.iter().map(|v| v.to_bits()).collect();
        for (syy, sxy) in s.syy.iter().zip(&s.sxy) {
            out.extend(syy.iter().map(|v| v.to_bits()));
            out.extend(complex(sxy));
        }
        for mean in s.mean_spectra.iter().flatten() {
            out.extend(complex(mean));
        }
        out.push(s.n_averages as u64);
        out
    }

    #[test]
    fn an_accumulator_dropped_with_groups_in_flight_leaves_the_pool_working() {
        // A run that fails part-way drops its accumulator while its tasks still run: they end
        // by themselves, and the next estimate on the same pool is unaffected.
        let x = random_signal(400_000, 41);
        let plan = SpectralPlan::new(&cfg(8192, 4096, Window::Hann, Scaling::Density)).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            for _ in 0..5 {
                let mut acc = plan.accumulator(1);
                acc.push(&[&x, &x]).unwrap();
                assert!(acc.n_segments() > 0);
                drop(acc);
            }
            let again = plan.estimate(&x, &[&x]).unwrap();
            let once = plan.estimate(&x, &[&x]).unwrap();
            assert!(bits(&again) == bits(&once));
        });
    }

    #[test]
    fn owned_blocks_give_the_bits_of_borrowed_ones() {
        let len = 200_000;
        let x = random_signal(len, 31);
        let y = random_signal(len, 32);
        let plan = SpectralPlan::new(&cfg(4096, 2048, Window::Hann, Scaling::Density)).unwrap();
        let whole = plan.estimate(&x, &[&y]).unwrap();
        let mut acc = plan.accumulator(1);
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let mut pos = 0;
        while pos < len {
            // Short blocks (joined into one piece) and long ones (kept as they are).
            let size = if rng.random_range(0..2) == 0 {
                rng.random_range(0..300)
            } else {
                rng.random_range(1..30_000)
            }
            .min(len - pos);
            acc.push_owned(vec![
                x[pos..pos + size].to_vec(),
                y[pos..pos + size].to_vec(),
            ])
            .unwrap();
            pos += size;
        }
        let streamed = acc.finish().unwrap();
        assert!(bits(&streamed) == bits(&whole), "owned and borrowed differ");
        let wrong = plan
            .accumulator(1)
            .push_owned(vec![vec![0.0; 5], vec![0.0; 4]])
            .unwrap_err();
        assert!(matches!(
            wrong,
            Error::ChannelLength {
                channel: 1,
                expected: 5,
                got: 4
            }
        ));
    }

    #[test]
    fn one_and_two_threads_give_the_same_bits() {
        let len = 300_000;
        let x = random_signal(len, 21);
        let ys: Vec<Vec<f64>> = (0..3).map(|i| random_signal(len, 22 + i)).collect();
        let cases = [
            (cfg(8192, 4096, Window::Hann, Scaling::Density), None),
            (cfg(64, 40, Window::Hann, Scaling::Spectrum), None),
            (
                AnalysisConfig {
                    averaging: Averaging::Median,
                    ..cfg(1000, 500, Window::Hann, Scaling::Density)
                },
                None,
            ),
            (
                cfg(4000, 0, Window::Rectangular, Scaling::Density),
                Some(Method::Synchronous {
                    period_samples: 4000,
                }),
            ),
        ];
        for (config, method) in cases {
            let plan = SpectralPlan::new(&config).unwrap();
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut acc = plan.accumulator(3);
                    if let Some(m) = method {
                        acc = acc.with_method(m);
                    }
                    // One block longer than a batch, then blocks of random lengths.
                    let mut rng = ChaCha8Rng::seed_from_u64(5);
                    let mut pos = 0;
                    while pos < len {
                        let size = if pos == 0 {
                            3 * BATCH_SAMPLES + 17
                        } else {
                            rng.random_range(0..40_000)
                        }
                        .min(len - pos);
                        let block: Vec<&[f64]> = std::iter::once(&x[pos..pos + size])
                            .chain(ys.iter().map(|y| &y[pos..pos + size]))
                            .collect();
                        acc.push(&block).unwrap();
                        pos += size;
                    }
                    acc.finish().unwrap()
                })
            };
            let one = run(1);
            let two = run(2);
            assert!(one.n_averages > 1, "{config:?}");
            assert_eq!(one.mean_spectra.is_some(), method.is_some());
            assert!(
                bits(&one) == bits(&two),
                "{config:?}: 1 and 2 threads differ"
            );
            // And the same as the in-memory estimate (a single block).
            let ys_ref: Vec<&[f64]> = ys.iter().map(Vec::as_slice).collect();
            let whole = plan.estimate(&x, &ys_ref).unwrap();
            if method.is_none() {
                assert!(
                    bits(&one) == bits(&whole),
                    "{config:?}: streamed and in memory differ"
                );
            }
        }
    }

    #[test]
    fn channel_errors_are_reported() {
        let plan = SpectralPlan::new(&cfg(16, 8, Window::Hann, Scaling::Density)).unwrap();
        let mut acc = plan.accumulator(2);
        let a = [0.0; 10];
        let b = [0.0; 9];
        assert_eq!(
            acc.push(&[&a, &a]).unwrap_err(),
            Error::ChannelCount {
                expected: 3,
                got: 2
            }
        );
        assert_eq!(
            acc.push(&[&a, &a, &b]).unwrap_err(),
            Error::ChannelLength {
                channel: 2,
                expected: 10,
                got: 9
            }
        );
        assert!(matches!(
            plan.estimate(&a, &[&a]),
            Err(Error::TooShort {
                needed: 16,
                got: 10,
                ..
            })
        ));
        let s = plan.estimate(&[1.0; 32], &[&[1.0; 32]]).unwrap();
        assert!(matches!(
            s.frf(1),
            Err(Error::NoSuchOutput {
                index: 1,
                n_outputs: 1
            })
        ));
    }

    #[test]
    fn on_bin_sine_gives_half_amplitude_squared() {
        let n = 256;
        let fs = 1024.0;
        let amp = 3.0;
        let k0 = 37;
        for window in [
            Window::Hann,
            Window::Rectangular,
            Window::Blackman,
            Window::FlatTop,
        ] {
            let config = AnalysisConfig {
                sample_rate_hz: fs,
                ..cfg(n, 128, window, Scaling::Spectrum)
            };
            let x: Vec<f64> = (0..4096)
                .map(|i| amp * (2.0 * PI * k0 as f64 * i as f64 / n as f64 + 0.3).sin())
                .collect();
            let s = estimate(&config, &x, &[&x]).unwrap();
            assert_rel_close(s.sxx[k0], amp * amp / 2.0, 1e-12, "peak A²/2");
            assert_rel_close(
                s.f_hz[k0],
                k0 as f64 * fs / n as f64,
                1e-15,
                "frequency axis",
            );
        }
    }

    #[test]
    fn density_integrates_to_the_variance() {
        // Rectangular, no overlap, no detrend: exact (DFT Parseval), odd and even lengths.
        for &n in &[128usize, 127] {
            let config = AnalysisConfig {
                detrend: Detrend::None,
                ..cfg(n, 0, Window::Rectangular, Scaling::Density)
            };
            let x: Vec<f64> = random_signal(10 * n, 9)
                .iter()
                .map(|v| 2.0 * v + 0.5)
                .collect();
            let s = estimate(&config, &x, &[&x]).unwrap();
            let df = config.sample_rate_hz / n as f64;
            let integral: f64 = s.sxx.iter().sum::<f64>() * df;
            let mean_square = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
            assert_rel_close(integral, mean_square, 1e-12, "Parseval, rectangular");
        }
        // Hann with overlap: in expectation; 2^18 samples of white noise, variance 4.
        let config = cfg(1024, 512, Window::Hann, Scaling::Density);
        let x: Vec<f64> = random_signal(1 << 18, 10).iter().map(|v| 2.0 * v).collect();
        let s = estimate(&config, &x, &[&x]).unwrap();
        let integral: f64 = s.sxx.iter().sum::<f64>() * config.sample_rate_hz / 1024.0;
        assert_rel_close(integral, 4.0, 0.01, "Parseval, Hann");
    }

    #[test]
    fn coherence_of_scaled_copy_is_one_and_of_independent_noise_about_one_over_n() {
        let config = cfg(128, 0, Window::Rectangular, Scaling::Density);
        let x = random_signal(128 * 64, 11);
        let y: Vec<f64> = x.iter().map(|v| -2.5 * v).collect();
        let z = random_signal(128 * 64, 12);
        let s = estimate(&config, &x, &[&y, &z]).unwrap();
        let frf = s.frfs();
        for k in 1..64 {
            assert_rel_close(frf[0].coherence[k], 1.0, 1e-12, "coherence of a·x");
            assert_rel_close(frf[0].h1[k].re, -2.5, 1e-12, "H1 of a·x");
            assert_rel_close(frf[0].h2[k].re, -2.5, 1e-12, "H2 of a·x");
            assert!(frf[0].rel_err[k] < 1e-7, "rel_err of a·x");
        }
        let mean: f64 = frf[1].coherence[1..64].iter().sum::<f64>() / 63.0;
        // E[γ²] = 1/n_d for independent Gaussian noise; 63 lines → ±13 % (1σ).
        assert!(
            (mean * 64.0 - 1.0).abs() < 0.4,
            "mean coherence {mean} vs 1/64"
        );
        assert_eq!(s.n_eff, 64.0);
    }

    /// A 2nd-order resonance `H = 1 / (1 − r² + 2iζr)`, `r = f/f_n`.
    fn resonance(f: f64, f_n: f64, zeta: f64) -> Complex64 {
        let r = f / f_n;
        Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 2.0 * zeta * r)
    }

    #[test]
    fn h1_of_a_resonance_converges_and_one_sigma_holds_68_percent() {
        let fs = 1000.0;
        let (f_n, zeta) = (100.0, 0.05);
        let n = 1024;
        let len = 512 * 201;
        let x = random_signal(len, 21);
        let noise = random_signal(len, 22);
        let clean = filter_circular(&x, fs, |f| resonance(f, f_n, zeta));
        let y: Vec<f64> = clean.iter().zip(&noise).map(|(c, e)| c + 0.7 * e).collect();
        let config = AnalysisConfig {
            sample_rate_hz: fs,
            ..cfg(n, n / 2, Window::Hann, Scaling::Density)
        };
        let frf = estimate(&config, &x, &[&y]).unwrap().frf(0).unwrap();
        assert_eq!(frf.n_averages, 200);
        assert!(
            (frf.n_eff - 200.0 / 1.0556).abs() < 0.5,
            "n_eff {}",
            frf.n_eff
        );
        let (mut lines, mut mag_in, mut phase_in) = (0usize, 0usize, 0usize);
        for k in 1..frf.f_hz.len() - 1 {
            let g2 = frf.coherence[k];
            if !(0.2..0.98).contains(&g2) {
                continue;
            }
            let truth = resonance(frf.f_hz[k], f_n, zeta);
            lines += 1;
            let mag_err = (frf.h1[k].norm() - truth.norm()).abs() / truth.norm();
            if mag_err <= frf.rel_err[k] {
                mag_in += 1;
            }
            let phase_err = (frf.h1[k] / truth).arg().abs();
            if phase_err <= frf.phase_std_rad[k] {
                phase_in += 1;
            }
            // Convergence: nothing beyond 5 sigma.
            assert!(
                mag_err < 5.0 * frf.rel_err[k],
                "line {k}: {mag_err} vs {}",
                frf.rel_err[k]
            );
        }
        assert!(lines > 150, "enough lines with moderate coherence: {lines}");
        let mag_frac = mag_in as f64 / lines as f64;
        let phase_frac = phase_in as f64 / lines as f64;
        eprintln!("lines {lines}: |H1| within 1σ {mag_frac:.3}, phase within 1σ {phase_frac:.3}");
        assert!(
            (0.60..=0.76).contains(&mag_frac),
            "|H1| within 1σ: {mag_frac}"
        );
        assert!(
            (0.60..=0.76).contains(&phase_frac),
            "phase within 1σ: {phase_frac}"
        );
    }

    #[test]
    fn median_bias_matches_scipy_values() {
        assert_eq!(median_bias(1), 1.0);
        assert_eq!(median_bias(2), 1.0);
        assert_rel_close(median_bias(3), 1.0 + 1.0 / 3.0 - 0.5, 1e-15, "bias(3)");
        // Tends to ln 2 for many segments.
        assert!((median_bias(100001) - 2f64.ln()).abs() < 1e-5);
        let mut v = [3.0, 1.0, 2.0, 10.0];
        assert_eq!(median(&mut v), 2.5);
    }
}

#[cfg(test)]
pub(crate) mod pooled_tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// Mean spectra X̄, Ȳ and mean auto- and cross-spectra of some periods.
    pub(crate) type Moments = (
        Vec<Complex64>,
        Vec<Complex64>,
        Vec<f64>,
        Vec<f64>,
        Vec<Complex64>,
    );

    /// The moments of `m` periods of `n` lines whose mean spectra are `x` and `y` (H = 2 − i, or
    /// no response at all with `silent`), each period's coefficients carrying complex white
    /// noise of variance `vx` and `vy`.
    pub(crate) fn moments_of(
        m: usize,
        n: usize,
        (vx, vy): (f64, f64),
        silent: bool,
        seed: u64,
    ) -> Moments {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut noise = |v: f64| {
            let (a, b): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            Complex64::new(a, b) * (v / 2.0).sqrt()
        };
        let h = if silent {
            Complex64::default()
        } else {
            Complex64::new(2.0, -1.0)
        };
        let (mut xm, mut ym) = (vec![Complex64::default(); n], vec![Complex64::default(); n]);
        let (mut sxx, mut syy, mut sxy) =
            (vec![0.0; n], vec![0.0; n], vec![Complex64::default(); n]);
        for k in 0..n {
            let x0 = Complex64::new(1.0, 0.5);
            for _ in 0..m {
                let x = x0 + noise(vx);
                let y = h * x0 + noise(vy);
                xm[k] += x / m as f64;
                ym[k] += y / m as f64;
                sxx[k] += x.norm_sqr() / m as f64;
                syy[k] += y.norm_sqr() / m as f64;
                sxy[k] += x.conj() * y / m as f64;
            }
        }
        (xm, ym, sxx, syy, sxy)
    }

    /// The fit weighs a line by 1/ε̂². From a line's own two periods its mean is unbounded (a few
    /// lines carry everything); pooled over eleven lines it is ν/(ν − 2) = 1.1 times 1/ε² with
    /// ν = 22, within [`MEAN_WEIGHT_TOL`] over 4000 lines. From five periods on the line's
    /// own spread is kept: the estimate at a line is the one-line formula.
    #[test]
    fn two_periods_pool_their_noise_over_eleven_lines_and_the_weights_stay_bounded() {
        /// The mean of 4000 weights with ν = 22 has a relative spread of about 0.5 %.
        const MEAN_WEIGHT_TOL: f64 = 0.05;
        let (vx, vy, n) = (0.01, 0.04, 4000);
        let (x, y, sxx, syy, sxy) = moments_of(2, n, (vx, vy), false, 3);
        let a = AveragedFrf::from_moments(&x, &y, &sxx, &syy, &sxy, 2).unwrap();
        // ε² from the mean's |X̄|², |Ȳ|² (noisy themselves): compare each line with its own.
        let mean_weight: f64 = (0..n)
            .map(|k| {
                let e2 = (vy / y[k].norm_sqr() + vx / x[k].norm_sqr()) / 4.0;
                e2 / a.rel_err[k].powi(2)
            })
            .sum::<f64>()
            / n as f64;
        assert!(
            (mean_weight - 22.0 / 20.0).abs() < MEAN_WEIGHT_TOL,
            "mean weight {mean_weight}"
        );
        assert_eq!(
            a.error_dof, 22,
            "two degrees of freedom on each of eleven lines"
        );
        // Five periods averaged: no pooling, the one-line formula.
        let (x, y, sxx, syy, sxy) = moments_of(5, 50, (vx, vy), false, 4);
        let a = AveragedFrf::from_moments(&x, &y, &sxx, &syy, &sxy, 5).unwrap();
        assert_eq!(a.error_dof, 8);
        for k in 0..50 {
            let unbias = 5.0 / 4.0;
            let (px, py) = (x[k].norm_sqr(), y[k].norm_sqr());
            let s2x = unbias * (sxx[k] - px);
            let s2y = unbias * (syy[k] - py);
            let c = unbias * (sxy[k] - x[k].conj() * y[k]);
            let v = s2y / py + s2x / px - 2.0 * (c / (x[k].conj() * y[k])).re;
            let e = (v.max(0.0) / 10.0).sqrt();
            assert!((a.rel_err[k] - e).abs() <= 1e-12 * e, "line {k}");
        }
    }
}
