//! One-pass, many-channel, streaming Welch estimation of auto- and cross-spectra, and the FRF
//! quantities derived from them (H1, H2, coherence, random errors).

use num_complex::Complex64;
use rayon::prelude::*;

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
}

impl FrfEstimate {
    /// The estimate to use downstream: [`FrfEstimate::averaged`] when present (period-locked
    /// runs), H1 otherwise, with its random error.
    pub fn best(&self) -> (&[Complex64], &[f64]) {
        match &self.averaged {
            Some(a) => (&a.h, &a.rel_err),
            None => (&self.h1, &self.rel_err),
        }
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
        let sxx = &self.sxx;
        let syy = &self.syy[index];
        let sxy = &self.sxy[index];
        let nb = sxx.len();
        let mut h1 = Vec::with_capacity(nb);
        let mut h2 = Vec::with_capacity(nb);
        let mut coherence = Vec::with_capacity(nb);
        let mut rel_err = Vec::with_capacity(nb);
        let root_two_n = (2.0 * self.n_eff).sqrt();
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
        let averaged = self.mean_spectra.as_ref().and_then(|mean| {
            averaged_frf(&mean[0], &mean[index + 1], sxx, syy, sxy, self.n_averages)
        });
        Ok(FrfEstimate {
            f_hz: self.f_hz.clone(),
            sxx: sxx.clone(),
            syy: syy.clone(),
            sxy: sxy.clone(),
            h1,
            h2,
            coherence,
            phase_std_rad: rel_err.clone(),
            rel_err,
            averaged,
            n_averages: self.n_averages,
            n_eff: self.n_eff,
            method: self.method,
        })
    }

    /// The FRF quantities of every output.
    pub fn frfs(&self) -> Vec<FrfEstimate> {
        (0..self.n_outputs())
            .map(|i| self.frf(i).expect("index in range"))
            .collect()
    }
}

/// [`AveragedFrf`] from the mean spectra and the mean-averaged auto- and cross-spectra (same
/// scaling) of `m` periods; `None` for fewer than two periods.
fn averaged_frf(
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
    let mut h = Vec::with_capacity(x.len());
    let mut rel_err = Vec::with_capacity(x.len());
    let mut input_share = Vec::with_capacity(x.len());
    for k in 0..x.len() {
        h.push(y[k] / x[k]);
        let (px, py) = (x[k].norm_sqr(), y[k].norm_sqr());
        let (e, q) = if px > 0.0 && py > 0.0 {
            let s2x = (unbias * (sxx[k] - px)).max(0.0);
            let s2y = (unbias * (syy[k] - py)).max(0.0);
            let sxy_c = unbias * (sxy[k] - x[k].conj() * y[k]);
            let v = s2y / py + s2x / px - 2.0 * (sxy_c / (x[k].conj() * y[k])).re;
            let q = if v > 0.0 {
                (s2x / px / v).clamp(0.0, 1.0)
            } else {
                f64::NAN
            };
            ((v.max(0.0) / (2.0 * mf)).sqrt(), q)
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
    })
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

/// Samples per channel that one batch of segments spans at most (at least one segment): bounds
/// the memory of the batch's spectra (for 8192-sample segments and four channels, 4 MiB),
/// while handing the thread pool enough work at a time that it seldom waits.
const BATCH_SAMPLES: usize = 1 << 17;

/// Runs of jobs per thread in a batch: more than one, so that a thread that finishes early
/// takes over part of another's work.
const TASKS_PER_THREAD: usize = 2;

/// Samples per channel a thread transforms at least at a time, so that short segments are not
/// handed out one by one.
const TASK_SAMPLES: usize = 1 << 13;

/// Streaming Welch accumulator for one input and `n_outputs` outputs.
///
/// [`WelchAccumulator::push`] takes blocks of any length (one slice per channel, channel 0 the
/// input); segments that span block boundaries are assembled from a carry-over buffer, which
/// holds the samples from the next segment start on: less than one batch's span (below) plus
/// one block per channel, so memory does not depend on the record length (except with
/// [`Averaging::Median`], which keeps every segment's spectra). Each segment of each channel is
/// transformed once and all spectra accumulate together.
///
/// The segments of a block are taken in batches (as many as fit in `BATCH_SAMPLES` samples,
/// at least one) whose transforms, one per segment and channel, run on the rayon thread pool
/// (`RAYON_NUM_THREADS` threads; one per core by default). Every line of every spectrum is then
/// summed in segment order, one channel per task, so the result has the same bits for any
/// number of threads.
#[derive(Debug, Clone)]
pub struct WelchAccumulator {
    plan: SpectralPlan,
    n_outputs: usize,
    /// Samples `[pending_start, total)` not yet consumed, per channel.
    pending: Vec<Vec<f64>>,
    pending_start: u64,
    next_start: u64,
    total: u64,
    /// Segments per batch.
    batch_segments: usize,
    /// The spectra of one batch, segment-major: `batch[s · (1 + n_outputs) + channel]`.
    batch: Vec<Vec<Complex64>>,
    /// One scratch buffer per run of jobs of a batch.
    scratch: Vec<SegmentScratch>,
    sxx: Vec<f64>,
    syy: Vec<Vec<f64>>,
    sxy: Vec<Vec<Complex64>>,
    median: Option<MedianStore>,
    /// Σ_m X_m per channel, for period-locked estimates ([`CrossSpectra::mean_spectra`]).
    sums: Option<Vec<Vec<Complex64>>>,
    n_segments: usize,
    method: Method,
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
        acc.push(&channels)?;
        acc.finish()
    }
}

/// Validates `config`, then estimates the spectra of `x` (input) and `ys` (outputs) in memory.
pub fn estimate(config: &AnalysisConfig, x: &[f64], ys: &[&[f64]]) -> Result<CrossSpectra, Error> {
    SpectralPlan::new(config)?.estimate(x, ys)
}

impl WelchAccumulator {
    /// A new accumulator for `plan` (cloned) with `n_outputs` outputs.
    pub fn new(plan: &SpectralPlan, n_outputs: usize) -> WelchAccumulator {
        let nb = plan.n_bins();
        let nch = n_outputs + 1;
        let zero = Complex64::new(0.0, 0.0);
        let batch_segments = (BATCH_SAMPLES / plan.segment_len()).max(1);
        let median = (plan.config().averaging == Averaging::Median).then(|| MedianStore {
            sxx: Vec::new(),
            syy: vec![Vec::new(); n_outputs],
            sxy_re: vec![Vec::new(); n_outputs],
            sxy_im: vec![Vec::new(); n_outputs],
        });
        WelchAccumulator {
            plan: plan.clone(),
            n_outputs,
            pending: vec![Vec::with_capacity(plan.segment_len()); nch],
            pending_start: 0,
            next_start: 0,
            total: 0,
            batch_segments,
            batch: Vec::new(),
            scratch: Vec::new(),
            sxx: vec![0.0; nb],
            syy: vec![vec![0.0; nb]; n_outputs],
            sxy: vec![vec![zero; nb]; n_outputs],
            median,
            sums: None,
            n_segments: 0,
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
        if method.is_leakage_free() && self.median.is_none() {
            let zero = Complex64::new(0.0, 0.0);
            self.sums = Some(vec![vec![zero; self.plan.n_bins()]; self.n_outputs + 1]);
        }
        self.method = method;
        self
    }

    /// Samples pushed so far, per channel.
    pub fn samples_pushed(&self) -> u64 {
        self.total
    }

    /// Segments accumulated so far.
    pub fn n_segments(&self) -> usize {
        self.n_segments
    }

    /// Consumes one block: `block[0]` is the input, `block[1..]` the outputs, all the same
    /// length (any length, including 0).
    pub fn push(&mut self, block: &[&[f64]]) -> Result<(), Error> {
        let nch = self.n_outputs + 1;
        if block.len() != nch {
            return Err(Error::ChannelCount {
                expected: nch,
                got: block.len(),
            });
        }
        let len = block[0].len();
        for (channel, b) in block.iter().enumerate() {
            if b.len() != len {
                return Err(Error::ChannelLength {
                    channel,
                    expected: len,
                    got: b.len(),
                });
            }
        }
        let block_start = self.total;
        self.total += len as u64;
        // Segments are transformed here once at least a quarter of a batch is ready: a block
        // that completes fewer (a recording read message by message) waits in the carry-over
        // for the next one, so that the pool gets enough work at a time whatever the block
        // length, while a large block is transformed where it lies instead of being copied
        // into the carry-over first; `finish` transforms the rest. Each segment is transformed
        // alone and the sums run in segment order, so where the batches split does not change
        // a bit.
        while self.ready_segments() >= self.batch_segments.div_ceil(4) {
            self.transform_ready(block, block_start);
        }
        // Keep the samples from the next segment start on.
        let keep_from = self.next_start.max(self.pending_start).min(self.total);
        for (samples, pending) in block.iter().zip(self.pending.iter_mut()) {
            if keep_from >= block_start {
                pending.clear();
                pending.extend_from_slice(&samples[(keep_from - block_start) as usize..]);
            } else {
                pending.drain(..(keep_from - self.pending_start) as usize);
                pending.extend_from_slice(samples);
            }
        }
        self.pending_start = keep_from;
        Ok(())
    }

    /// Segments that the samples pushed so far complete and that are not transformed yet.
    fn ready_segments(&self) -> usize {
        let n = self.plan.segment_len() as u64;
        if self.next_start + n > self.total {
            return 0;
        }
        ((self.total - n - self.next_start) / self.plan.step() as u64) as usize + 1
    }

    /// Transforms and accumulates the next batch of ready segments (at most
    /// `batch_segments`), which lie in the carry-over and `block` (starting at `block_start`).
    fn transform_ready(&mut self, block: &[&[f64]], block_start: u64) {
        let n = self.plan.segment_len() as u64;
        let step = self.plan.step() as u64;
        let mut starts = Vec::with_capacity(self.batch_segments);
        while starts.len() < self.batch_segments && self.next_start + n <= self.total {
            starts.push(self.next_start);
            self.next_start += step;
        }
        self.transform_batch(block, block_start, &starts);
        self.accumulate(starts.len());
    }

    /// Transforms the segments starting at `starts` (within the carry-over and `block`, which
    /// starts at `block_start`) of every channel into `self.batch`: the jobs (one per segment
    /// and channel) in a few runs of consecutive jobs, one scratch buffer each, kept from batch
    /// to batch. Each job is computed alone, so the split does not change a bit.
    fn transform_batch(&mut self, block: &[&[f64]], block_start: u64, starts: &[u64]) {
        let nch = self.n_outputs + 1;
        let jobs = starts.len() * nch;
        if self.batch.len() < jobs {
            self.batch
                .resize(jobs, vec![Complex64::new(0.0, 0.0); self.plan.n_bins()]);
        }
        let plan = &self.plan;
        let min_len = (TASK_SAMPLES / plan.segment_len()).max(1);
        let per_task = jobs
            .div_ceil(TASKS_PER_THREAD * rayon::current_num_threads())
            .max(min_len);
        let tasks = jobs.div_ceil(per_task);
        while self.scratch.len() < tasks {
            self.scratch.push(plan.make_scratch());
        }
        let (pending, pending_start) = (&self.pending, self.pending_start);
        self.batch[..jobs]
            .par_chunks_mut(per_task)
            .zip(self.scratch[..tasks].par_iter_mut())
            .enumerate()
            .for_each(|(task, (spectra, scratch))| {
                for (i, spectrum) in spectra.iter_mut().enumerate() {
                    let job = task * per_task + i;
                    let (segment, channel) = (job / nch, job % nch);
                    load_segment(
                        &mut scratch.input,
                        &pending[channel],
                        pending_start,
                        block[channel],
                        block_start,
                        starts[segment],
                    );
                    plan.transform_loaded(scratch, spectrum);
                }
            });
    }

    /// Adds the first `count` segments of `self.batch` to the sums, in segment order.
    fn accumulate(&mut self, count: usize) {
        self.n_segments += count;
        let nch = self.n_outputs + 1;
        let batch = &self.batch[..count * nch];
        if let Some(store) = &mut self.median {
            for spectra in batch.chunks_exact(nch) {
                let x = &spectra[0];
                store.sxx.extend(x.iter().map(|c| c.norm_sqr()));
                for i in 0..self.n_outputs {
                    let y = &spectra[i + 1];
                    store.syy[i].extend(y.iter().map(|c| c.norm_sqr()));
                    for (xk, yk) in x.iter().zip(y) {
                        let c = xk.conj() * yk;
                        store.sxy_re[i].push(c.re);
                        store.sxy_im[i].push(c.im);
                    }
                }
            }
            return;
        }
        // One task per channel: its auto-spectrum, its cross-spectrum with the input (outputs)
        // and its spectrum sum (period-locked runs).
        let mut sums = self.sums.as_mut().map(|sums| sums.iter_mut());
        let mut tasks = Vec::with_capacity(nch);
        tasks.push(ChannelSums {
            channel: 0,
            auto: &mut self.sxx,
            cross: None,
            sum: sums.as_mut().and_then(Iterator::next),
        });
        for (i, (syy, sxy)) in self.syy.iter_mut().zip(self.sxy.iter_mut()).enumerate() {
            tasks.push(ChannelSums {
                channel: i + 1,
                auto: syy,
                cross: Some(sxy),
                sum: sums.as_mut().and_then(Iterator::next),
            });
        }
        tasks
            .par_iter_mut()
            .for_each(|task| task.add(batch.chunks_exact(nch)));
    }

    /// Averages and scales what was accumulated (after transforming the segments still
    /// waiting in the carry-over).
    pub fn finish(mut self) -> Result<CrossSpectra, Error> {
        let empty: Vec<&[f64]> = vec![&[]; self.n_outputs + 1];
        while self.ready_segments() > 0 {
            self.transform_ready(&empty, self.total);
        }
        if self.n_segments == 0 {
            return Err(Error::TooShort {
                what: "one segment",
                needed: (self.next_start + self.plan.segment_len() as u64) as usize,
                got: self.total as usize,
            });
        }
        let plan = &self.plan;
        let nb = plan.n_bins();
        let k = self.n_segments;
        let (mut sxx, mut syy, mut sxy, norm) = match self.median {
            None => (self.sxx, self.syy, self.sxy, 1.0 / k as f64),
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
        let mean_spectra = self.sums.map(|sums| {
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

/// The running sums of one channel, added to segment by segment.
struct ChannelSums<'a> {
    channel: usize,
    /// `Σ |X|²` (input) or `Σ |Y|²` (output).
    auto: &'a mut [f64],
    /// `Σ conj(X)·Y` (outputs).
    cross: Option<&'a mut [Complex64]>,
    /// `Σ X` (period-locked runs).
    sum: Option<&'a mut Vec<Complex64>>,
}

impl ChannelSums<'_> {
    /// Adds the channel's spectrum of each segment in turn; `segments` yields every channel's
    /// spectra of one segment, the input first.
    fn add<'s>(&mut self, segments: impl Iterator<Item = &'s [Vec<Complex64>]>) {
        for spectra in segments {
            let y = &spectra[self.channel];
            if let Some(sum) = &mut self.sum {
                for (a, b) in sum.iter_mut().zip(y) {
                    *a += b;
                }
            }
            for (s, yk) in self.auto.iter_mut().zip(y) {
                *s += yk.norm_sqr();
            }
            if let Some(cross) = &mut self.cross {
                for ((s, xk), yk) in cross.iter_mut().zip(&spectra[0]).zip(y) {
                    *s += xk.conj() * yk;
                }
            }
        }
    }
}

/// Copies samples `[seg_start, seg_start + out.len())` into `out` from the carry-over buffer
/// (starting at global index `pending_start`) and the current block (at `block_start`).
fn load_segment(
    out: &mut [f64],
    pending: &[f64],
    pending_start: u64,
    block: &[f64],
    block_start: u64,
    seg_start: u64,
) {
    let n = out.len();
    let mut filled = 0;
    if seg_start < block_start {
        let from = (seg_start - pending_start) as usize;
        let take = (pending.len() - from).min(n);
        out[..take].copy_from_slice(&pending[from..from + take]);
        filled = take;
    }
    if filled < n {
        let from = (seg_start + filled as u64 - block_start) as usize;
        out[filled..].copy_from_slice(&block[from..from + n - filled]);
    }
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
                // Fewer than a batch of whole segments wait: less than the batch's span.
                let span = (acc.batch_segments - 1) * plan.step() + n;
                assert!(
                    acc.pending[0].len() < span,
                    "carry-over stays below one batch's span"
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
