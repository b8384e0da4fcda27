//! Recognising the excitation of a recording from its signals: periodic (chirps, multisines),
//! a sine sweep, impulsive (hammer hits), a free decay, or broadband noise, with the excited
//! band. `ident init` writes its guesses into a draft manifest for the user to confirm.
//!
//! The tests run in this order on at most [`RecogniseConfig::max_samples`] samples of each
//! channel; the first that holds decides:
//! 1. **Impulsive**: 90 % of the input's energy (mean removed) lies in fewer than
//!    [`IMPULSIVE_OCCUPANCY`] of its samples. The hits are the bursts above
//!    [`HIT_THRESHOLD`] × the largest |x|, separated by at least [`HIT_GAP_S`].
//! 2. **Periodic**: [`detect_period`] finds a candidate period P, the record holds at least
//!    [`MIN_PERIODS`] whole periods, and the mean period (of the rounded P) holds at least
//!    [`PERIODIC_FRACTION`] of the energy per period. Noise fails the last test whatever period
//!    the autocorrelation suggests: its mean over periods tends to zero.
//! 3. **Sweep**: in [`SWEEP_FRAMES`] frames, the spectral peak holds at least
//!    [`SWEEP_CONCENTRATION`] of the frame's energy (median over the frames with energy) and
//!    moves monotonically (at least [`SWEEP_MONOTONIC`] of the steps in one direction), over at
//!    least a factor [`SWEEP_SPAN`] in frequency.
//! 4. **Free decay**: an output's RMS over the first tenth of the record is at least
//!    [`DECAY_RATIO`] × its RMS over the last tenth.
//! 5. Otherwise **noise**.
//!
//! The band of a periodic excitation spans the lines of its mean period that stand
//! [`EXCITED_OVER_NOISE`](crate::EXCITED_OVER_NOISE) times above the noise of the mean (estimated from the spread of the
//! periods) and within [`PERIODIC_BAND_DB`](crate::PERIODIC_BAND_DB) of the strongest; of a sweep, the lowest and highest instantaneous frequency (averaged over [`SWEEP_BLOCKS`]
//! blocks); of
//! noise and hits, the lines of the input's Welch PSD (Hann, segments of at most 8192 samples)
//! within [`BAND_DB`] of the strongest, DC left out. Bands are rounded outwards to three
//! significant digits, never past the Nyquist frequency.

use crate::config::{AnalysisConfig, Averaging, Detrend, Overlap, Scaling};
use crate::error::Error;
use crate::excited::excited_floor;
use crate::fft::rfft;
use crate::spectra::estimate;
use crate::synchronous::{PeriodSearch, detect_period};
use crate::window::Window;

/// 90 % of an impulsive input's energy lies in fewer than this fraction of its samples.
pub const IMPULSIVE_OCCUPANCY: f64 = 0.05;
/// A hit is a burst above this fraction of the largest |x| of the input.
pub const HIT_THRESHOLD: f64 = 0.2;
/// Bursts closer than this, s, are one hit.
pub const HIT_GAP_S: f64 = 0.05;
/// Whole periods a record must hold to be called periodic.
pub const MIN_PERIODS: usize = 3;
/// The share of the energy per period that the mean period must hold.
pub const PERIODIC_FRACTION: f64 = 0.8;
/// Frames of the sweep test.
pub const SWEEP_FRAMES: usize = 64;
/// The median share of a frame's energy within ±3 lines of its peak for a sweep.
pub const SWEEP_CONCENTRATION: f64 = 0.5;
/// The share of the frame-to-frame steps of the peak frequency in one direction for a sweep.
pub const SWEEP_MONOTONIC: f64 = 0.9;
/// The factor between the first and last peak frequency of a sweep.
pub const SWEEP_SPAN: f64 = 1.5;
/// Blocks over which a sweep's instantaneous frequency is averaged to find its band.
pub const SWEEP_BLOCKS: usize = 256;
/// First-tenth over last-tenth RMS of an output in a free decay.
pub const DECAY_RATIO: f64 = 10.0;
/// The band of noise and hits: the PSD within this many dB of its strongest line.
pub const BAND_DB: f64 = 20.0;

/// Settings of [`recognise_excitation`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RecogniseConfig {
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The samples of each channel looked at, from the start (default 2²¹: periods up to 2²¹/3
    /// samples are found, and the memory stays bounded).
    pub max_samples: usize,
}

impl Default for RecogniseConfig {
    fn default() -> Self {
        RecogniseConfig {
            sample_rate_hz: 1.0,
            max_samples: 1 << 21,
        }
    }
}

/// What the signals look like.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum RecognisedExcitation {
    /// A periodic input (a periodic chirp or a multisine).
    Periodic {
        /// The period, samples (fractional when it is not a whole number of samples).
        period_samples: f64,
        /// The share of the energy per period in the mean period.
        periodic_fraction: f64,
        /// The excited band, Hz.
        band_hz: (f64, f64),
    },
    /// A sine sweep.
    Sweep {
        /// The band swept, Hz.
        band_hz: (f64, f64),
        /// Whether the frequency rises.
        rising: bool,
    },
    /// Impulses: hammer hits.
    Impulsive {
        /// The number of hits.
        hits: usize,
        /// The band of the hits' spectrum, Hz.
        band_hz: (f64, f64),
    },
    /// A free decay: an output dies away while the input is neither periodic, a sweep nor
    /// impulsive.
    FreeDecay {
        /// The largest first-tenth over last-tenth RMS ratio of the outputs.
        decay_ratio: f64,
    },
    /// Broadband random (or otherwise unrecognised, stationary) excitation.
    Noise {
        /// The band of the input's PSD, Hz.
        band_hz: (f64, f64),
    },
}

impl RecognisedExcitation {
    /// The excited band, Hz (`None` for a free decay).
    pub fn band_hz(&self) -> Option<(f64, f64)> {
        match self {
            RecognisedExcitation::Periodic { band_hz, .. }
            | RecognisedExcitation::Sweep { band_hz, .. }
            | RecognisedExcitation::Impulsive { band_hz, .. }
            | RecognisedExcitation::Noise { band_hz } => Some(*band_hz),
            RecognisedExcitation::FreeDecay { .. } => None,
        }
    }
}

/// Recognises the excitation of a run from its `input` and `outputs` (all at
/// `config.sample_rate_hz`, the same length); see the module documentation for the tests.
/// A run whose input is shorter than 64 samples, or constant, is an error.
pub fn recognise_excitation(
    input: &[f64],
    outputs: &[&[f64]],
    config: &RecogniseConfig,
) -> Result<RecognisedExcitation, Error> {
    let fs = config.sample_rate_hz;
    if !(fs > 0.0 && fs.is_finite()) {
        return Err(Error::InvalidParameter {
            parameter: "sample_rate_hz",
            expected: "positive and finite".into(),
            got: format!("{fs} Hz"),
        });
    }
    let n = input.len().min(config.max_samples);
    if n < 64 {
        return Err(Error::TooShort {
            what: "recognising the excitation",
            needed: 64,
            got: n,
        });
    }
    let x = centred(&input[..n]);
    if x.iter().all(|v| *v == 0.0) {
        return Err(Error::InvalidParameter {
            parameter: "input",
            expected: "a signal that varies (a constant input has no excitation)".into(),
            got: format!("{} samples all equal to {}", n, input[0]),
        });
    }
    if occupancy(&x) < IMPULSIVE_OCCUPANCY {
        return Ok(RecognisedExcitation::Impulsive {
            hits: count_hits(&x, fs),
            band_hz: psd_band(&x, fs)?,
        });
    }
    if let Some(p) = periodic(&x, fs)? {
        return Ok(p);
    }
    if let Some(s) = sweep(&x, fs) {
        return Ok(s);
    }
    let decay_ratio = outputs
        .iter()
        .map(|y| tenth_ratio(&y[..y.len().min(n)]))
        .fold(0.0, f64::max);
    if decay_ratio >= DECAY_RATIO {
        return Ok(RecognisedExcitation::FreeDecay { decay_ratio });
    }
    Ok(RecognisedExcitation::Noise {
        band_hz: psd_band(&x, fs)?,
    })
}

fn centred(x: &[f64]) -> Vec<f64> {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| v - mean).collect()
}

/// The fraction of the samples that hold 90 % of the energy (the largest first).
fn occupancy(x: &[f64]) -> f64 {
    let mut e: Vec<f64> = x.iter().map(|v| v * v).collect();
    e.sort_by(|a, b| b.total_cmp(a));
    let total: f64 = e.iter().sum();
    let mut acc = 0.0;
    for (i, v) in e.iter().enumerate() {
        acc += v;
        if acc >= 0.9 * total {
            return (i + 1) as f64 / x.len() as f64;
        }
    }
    1.0
}

fn count_hits(x: &[f64], fs: f64) -> usize {
    crate::impact::hit_starts(x, fs).len()
}

fn periodic(x: &[f64], fs: f64) -> Result<Option<RecognisedExcitation>, Error> {
    let search = PeriodSearch {
        // Two lags past a third of the record, so that a period of exactly a third is a
        // peak inside the search (the search takes local maxima below its last lag).
        max_samples: Some(x.len() / MIN_PERIODS + 2),
        ..PeriodSearch::default()
    };
    let estimate = match detect_period(x, &search) {
        Ok(e) => e,
        Err(Error::PeriodNotFound { .. } | Error::TooShort { .. }) => return Ok(None),
        Err(e) => return Err(e),
    };
    let p = estimate.period_samples.round() as usize;
    let periods = x.len() / p;
    if p < 2 || periods < MIN_PERIODS {
        return Ok(None);
    }
    // The spectrum of every period, their mean, and the variance of that mean from the
    // period-to-period spread.
    let spectra: Vec<Vec<num_complex::Complex64>> = (0..periods)
        .map(|k| rfft(&x[k * p..(k + 1) * p], p))
        .collect();
    let lines = spectra[0].len();
    let mean: Vec<num_complex::Complex64> = (0..lines)
        .map(|l| spectra.iter().map(|s| s[l]).sum::<num_complex::Complex64>() / periods as f64)
        .collect();
    let mut spread: Vec<f64> = (1..lines)
        .map(|l| {
            spectra
                .iter()
                .map(|s| (s[l] - mean[l]).norm_sqr())
                .sum::<f64>()
                / (periods * (periods - 1)) as f64
        })
        .collect();
    // Parseval over the one-sided lines (DC and Nyquist once, the rest twice).
    let energy = |s: &[num_complex::Complex64]| {
        s.iter()
            .enumerate()
            .map(|(l, c)| {
                let once = l == 0 || (p.is_multiple_of(2) && l == lines - 1);
                c.norm_sqr() * if once { 1.0 } else { 2.0 }
            })
            .sum::<f64>()
    };
    let per_period = spectra.iter().map(|s| energy(s)).sum::<f64>() / periods as f64;
    let fraction = energy(&mean) / per_period;
    if fraction < PERIODIC_FRACTION {
        return Ok(None);
    }
    let power: Vec<f64> = mean.iter().map(|c| c.norm_sqr()).collect();
    let noise = crate::statistics::median(&mut spread);
    let top = power.iter().skip(1).copied().fold(0.0, f64::max);
    let floor = excited_floor(top, noise);
    let df = fs / p as f64;
    let Some(band) = band_above(&power, df, floor) else {
        return Ok(None);
    };
    Ok(Some(RecognisedExcitation::Periodic {
        period_samples: estimate.period_samples,
        periodic_fraction: fraction,
        band_hz: band,
    }))
}

fn sweep(x: &[f64], fs: f64) -> Option<RecognisedExcitation> {
    let hop = x.len() / SWEEP_FRAMES;
    if hop < 16 {
        return None;
    }
    // The largest power of two that fits in a hop: frames do not overlap.
    let len = 1usize << (usize::BITS - 1 - hop.leading_zeros());
    let window = Window::Hann.samples(len);
    let frames: Vec<(f64, f64, f64)> = (0..SWEEP_FRAMES)
        .map(|k| {
            let seg: Vec<f64> = x[k * hop..k * hop + len]
                .iter()
                .zip(&window)
                .map(|(v, w)| v * w)
                .collect();
            let power: Vec<f64> = rfft(&seg, len).iter().map(|c| c.norm_sqr()).collect();
            let total: f64 = power[1..].iter().sum();
            let (peak, _) = power
                .iter()
                .enumerate()
                .skip(1)
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap_or((1, &0.0));
            let near: f64 = power[peak.saturating_sub(3).max(1)..(peak + 4).min(power.len())]
                .iter()
                .sum();
            // The peak to a fraction of a line by a parabola through its neighbours.
            let f = if peak + 1 < power.len() {
                let (a, b, c) = (power[peak - 1], power[peak], power[peak + 1]);
                let d = a - 2.0 * b + c;
                let delta = if d < 0.0 { 0.5 * (a - c) / d } else { 0.0 };
                (peak as f64 + delta.clamp(-0.5, 0.5)) * fs / len as f64
            } else {
                peak as f64 * fs / len as f64
            };
            (total, if total > 0.0 { near / total } else { 0.0 }, f)
        })
        .collect();
    let loudest = frames.iter().map(|f| f.0).fold(0.0, f64::max);
    let active: Vec<&(f64, f64, f64)> = frames.iter().filter(|f| f.0 >= 0.01 * loudest).collect();
    if active.len() < SWEEP_FRAMES / 4 {
        return None;
    }
    let mut concentration: Vec<f64> = active.iter().map(|f| f.1).collect();
    let concentration = crate::statistics::median(&mut concentration);
    if concentration < SWEEP_CONCENTRATION {
        return None;
    }
    let steps: Vec<f64> = active
        .windows(2)
        .map(|w| w[1].2 - w[0].2)
        .filter(|d| *d != 0.0)
        .collect();
    if steps.is_empty() {
        return None;
    }
    let up = steps.iter().filter(|d| **d > 0.0).count() as f64 / steps.len() as f64;
    let rising = up >= 0.5;
    if up.max(1.0 - up) < SWEEP_MONOTONIC {
        return None;
    }
    let (first, last) = (active[0].2, active[active.len() - 1].2);
    let (lo, hi) = if first < last {
        (first, last)
    } else {
        (last, first)
    };
    if !(lo > 0.0 && hi / lo >= SWEEP_SPAN) {
        return None;
    }
    let (lo, hi) = swept_band(x, fs).unwrap_or((lo, hi));
    Some(RecognisedExcitation::Sweep {
        band_hz: (round_down(lo), round_up(hi).min(fs / 2.0)),
        rising,
    })
}

/// The lowest and highest frequency a sweep passes through: the tones of [`SWEEP_BLOCKS`]
/// blocks of the analytic signal (`analytic::block_tones`), over the blocks holding at least
/// 1 % of the largest block's energy.
fn swept_band(x: &[f64], fs: f64) -> Option<(f64, f64)> {
    let blocks = crate::analytic::block_tones(x, fs, SWEEP_BLOCKS)?;
    let loudest = blocks.iter().map(|b| b.1).fold(0.0, f64::max);
    let active = blocks.iter().filter(|b| b.1 >= 0.01 * loudest && b.2 > 0.0);
    let (lo, hi) = active.fold((f64::INFINITY, 0.0f64), |(lo, hi), b| {
        (lo.min(b.2), hi.max(b.2))
    });
    (lo.is_finite() && hi > lo).then_some((lo, hi))
}

fn tenth_ratio(y: &[f64]) -> f64 {
    let t = y.len() / 10;
    if t == 0 {
        return 0.0;
    }
    let y = centred(y);
    let rms = |s: &[f64]| (s.iter().map(|v| v * v).sum::<f64>() / s.len() as f64).sqrt();
    let (head, tail) = (rms(&y[..t]), rms(&y[y.len() - t..]));
    if tail > 0.0 {
        head / tail
    } else if head > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// The band of the input's Welch PSD within [`BAND_DB`] of its strongest line.
fn psd_band(x: &[f64], fs: f64) -> Result<(f64, f64), Error> {
    let mut segment_len = 8192;
    while segment_len > 64 && x.len() < 4 * segment_len {
        segment_len /= 2;
    }
    let config = AnalysisConfig {
        segment_len,
        overlap: Overlap::Fraction(0.5),
        window: Window::Hann,
        detrend: Detrend::Constant,
        averaging: Averaging::Mean,
        scaling: Scaling::Density,
        sample_rate_hz: fs,
    };
    let spectra = estimate(&config, x, &[])?;
    Ok(band_of(&spectra.sxx, fs / segment_len as f64, BAND_DB).unwrap_or((0.0, fs / 2.0)))
}

/// The lowest and highest line above DC of `power` (line spacing `df`) within `db` of the
/// strongest, rounded outwards.
fn band_of(power: &[f64], df: f64, db: f64) -> Option<(f64, f64)> {
    let top = power.iter().skip(1).copied().fold(0.0, f64::max);
    band_above(power, df, top * 10f64.powf(-db / 10.0))
}

/// The lowest and highest line above DC of `power` at or above `floor` (> 0), rounded
/// outwards.
fn band_above(power: &[f64], df: f64, floor: f64) -> Option<(f64, f64)> {
    if floor.is_nan() || floor <= 0.0 {
        return None;
    }
    let lo = (1..power.len()).find(|&k| power[k] >= floor)?;
    let hi = (1..power.len()).rev().find(|&k| power[k] >= floor)?;
    // Rounded outwards, but never past the last line (the Nyquist frequency for an even
    // length), which a manifest's band may not exceed.
    let top = (power.len() - 1) as f64 * df;
    Some((
        round_down(lo as f64 * df),
        round_up(hi as f64 * df).min(top),
    ))
}

/// `v` rounded to three significant digits, towards zero / away from zero.
fn round_down(v: f64) -> f64 {
    round_sig(v, f64::floor)
}

fn round_up(v: f64) -> f64 {
    round_sig(v, f64::ceil)
}

fn round_sig(v: f64, how: fn(f64) -> f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(2 - v.log10().floor() as i32);
    // A value already on the grid (up to rounding noise) stays.
    let scaled = v * scale;
    let snapped = scaled.round();
    if (scaled - snapped).abs() < 1e-9 * scaled {
        snapped / scale
    } else {
        how(scaled) / scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::{
        BandLimitedChirp, BandNoise, ChirpShape, Excitation, LogSweep, PeriodicChirp,
    };
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    const FS: f64 = 1024.0;
    /// How close a sweep's recognised band edges come to the true ones (relative).
    const SWEEP_EDGE: f64 = 0.03;

    fn config() -> RecogniseConfig {
        RecogniseConfig {
            sample_rate_hz: FS,
            ..RecogniseConfig::default()
        }
    }

    /// Gaussian noise of standard deviation `sd`, seeded.
    fn noise(n: usize, sd: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = Normal::new(0.0, sd).unwrap();
        (0..n).map(|_| d.sample(&mut rng)).collect()
    }

    fn plus(a: &[f64], b: &[f64]) -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + y).collect()
    }

    /// A lightly damped resonance at `f_hz` driven by `x` (a discrete two-pole filter): an
    /// output that rings after the input stops.
    fn resonance(x: &[f64], f_hz: f64, zeta: f64) -> Vec<f64> {
        let w = 2.0 * std::f64::consts::PI * f_hz / FS;
        let r = (-zeta * w).exp();
        let (a1, a2) = (2.0 * r * w.cos(), -r * r);
        let mut y = vec![0.0; x.len()];
        for i in 0..x.len() {
            let y1 = if i >= 1 { y[i - 1] } else { 0.0 };
            let y2 = if i >= 2 { y[i - 2] } else { 0.0 };
            y[i] = x[i] + a1 * y1 + a2 * y2;
        }
        y
    }

    #[test]
    fn a_periodic_chirp_with_noise_is_periodic_with_its_period_and_band() {
        let x = PeriodicChirp {
            f_start_hz: 5.0,
            f_stop_hz: 200.0,
            period_s: 4.0,
            n_periods: 6,
            sample_rate_hz: FS,
            shape: ChirpShape::Logarithmic,
            ..PeriodicChirp::default()
        };
        let x = BandLimitedChirp { chirp: x }.generate().unwrap();
        let x = plus(&x, &noise(x.len(), 0.05, 1));
        match recognise_excitation(&x, &[], &config()).unwrap() {
            RecognisedExcitation::Periodic {
                period_samples,
                band_hz,
                periodic_fraction,
            } => {
                assert_eq!(period_samples, 4096.0);
                assert!(periodic_fraction > 0.9, "{periodic_fraction}");
                assert_eq!(band_hz, (5.0, 200.0));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_multisine_is_periodic() {
        // Odd lines 3..=61 of a 2-s period, random phases, at 512 Hz: 1.5–30.5 Hz.
        let fs = 512.0;
        let p = 1024;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let phases: Vec<f64> = (0..31)
            .map(|_| {
                rand_distr::Uniform::new(0.0, std::f64::consts::TAU)
                    .unwrap()
                    .sample(&mut rng)
            })
            .collect();
        let x: Vec<f64> = (0..8 * p)
            .map(|i| {
                (0..30)
                    .map(|j| {
                        let k = (3 + 2 * j) as f64;
                        (2.0 * std::f64::consts::PI * k * i as f64 / p as f64 + phases[j]).cos()
                    })
                    .sum()
            })
            .collect();
        let cfg = RecogniseConfig {
            sample_rate_hz: fs,
            ..config()
        };
        match recognise_excitation(&x, &[], &cfg).unwrap() {
            RecognisedExcitation::Periodic {
                period_samples,
                band_hz,
                ..
            } => {
                assert_eq!(period_samples, p as f64);
                assert_eq!(band_hz, (1.5, 30.5));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn band_limited_noise_is_noise_with_its_band() {
        for (seed, band) in [
            (5, (10.0, 300.0)),
            (6, (100.0, 110.0)),
            (7, (0.5, 511.0)),
            (8, (2.0, 512.0)),
        ] {
            let x = BandNoise {
                band_hz: band,
                sample_rate_hz: FS,
                n_samples: 1 << 17,
                rms: 1.0,
                seed,
            }
            .generate()
            .unwrap();
            let y = resonance(&x, 50.0, 0.02);
            match recognise_excitation(&x, &[&y], &config()).unwrap() {
                RecognisedExcitation::Noise { band_hz } => {
                    // The PSD's lines are 0.125 Hz apart (Hann leaks a line or two), the edges rounded
                    // outwards to three digits.
                    let near = |got: f64, want: f64| (got - want).abs() <= 0.25 + 0.01 * want;
                    assert!(
                        near(band_hz.0, band.0) && near(band_hz.1, band.1),
                        "{band:?}: {band_hz:?}"
                    );
                    assert!(band_hz.1 <= FS / 2.0, "past Nyquist: {band_hz:?}");
                }
                other => panic!("{band:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn sweeps_up_and_down_are_sweeps() {
        let x = LogSweep {
            f_start_hz: 10.0,
            f_stop_hz: 400.0,
            duration_s: 60.0,
            sample_rate_hz: FS,
            silence_s: 2.0,
            ..LogSweep::default()
        }
        .generate()
        .unwrap();
        let x = plus(&x, &noise(x.len(), 0.01, 8));
        let y = resonance(&x, 50.0, 0.02);
        match recognise_excitation(&x, &[&y], &config()).unwrap() {
            RecognisedExcitation::Sweep { band_hz, rising } => {
                assert!(rising);
                // Blocks of 0.24 s, in which the sweep moves by 1.5 %, and rounding to three
                // digits: within 3 % of the edges.
                assert!((band_hz.0 / 10.0 - 1.0).abs() < SWEEP_EDGE, "{band_hz:?}");
                assert!((band_hz.1 / 400.0 - 1.0).abs() < SWEEP_EDGE, "{band_hz:?}");
            }
            other => panic!("{other:?}"),
        }
        // A linear sweep 15 → 2 Hz at 0.05 Hz/s (the F-16's sweep rate) at 400 Hz.
        let fs = 400.0;
        let t_end = 13.0 / 0.05;
        let x: Vec<f64> = (0..(t_end * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                (2.0 * std::f64::consts::PI * (15.0 * t - 0.025 * t * t)).sin()
            })
            .collect();
        let cfg = RecogniseConfig {
            sample_rate_hz: fs,
            ..config()
        };
        match recognise_excitation(&x, &[], &cfg).unwrap() {
            RecognisedExcitation::Sweep { band_hz, rising } => {
                assert!(!rising);
                assert!((band_hz.0 / 2.0 - 1.0).abs() < SWEEP_EDGE, "{band_hz:?}");
                assert!((band_hz.1 / 15.0 - 1.0).abs() < SWEEP_EDGE, "{band_hz:?}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn hammer_hits_are_impulsive_and_counted() {
        // Five half-sine pulses of 2 ms, 2 s apart, on a noise floor.
        let n = 12 * FS as usize;
        let mut x = noise(n, 1e-3, 9);
        let width = (0.002 * FS) as usize + 1;
        for h in 0..5 {
            let start = (1.0 + 2.0 * h as f64) as usize * FS as usize;
            for j in 0..width {
                x[start + j] += 100.0 * (std::f64::consts::PI * j as f64 / width as f64).sin();
            }
        }
        let y = resonance(&x, 50.0, 0.01);
        match recognise_excitation(&x, &[&y], &config()).unwrap() {
            RecognisedExcitation::Impulsive { hits, band_hz } => {
                assert_eq!(hits, 5);
                // A 2-ms half sine is flat to within 20 dB up to about 400 Hz.
                assert!(band_hz.0 < 1.0 && band_hz.1 > 300.0, "{band_hz:?}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_ring_down_beside_a_quiet_input_is_a_free_decay() {
        // The output rings down from an initial displacement; the input sensor sees noise.
        let n = 20 * FS as usize;
        let x = noise(n, 1e-3, 10);
        let mut kick = vec![0.0; n];
        kick[0] = 1.0;
        let y = plus(&resonance(&kick, 5.0, 0.01), &noise(n, 1e-4, 11));
        match recognise_excitation(&x, &[&y], &config()).unwrap() {
            RecognisedExcitation::FreeDecay { decay_ratio } => {
                assert!(decay_ratio > 100.0, "{decay_ratio}")
            }
            other => panic!("{other:?}"),
        }
        // The same input with a steady output is noise.
        let steady = noise(n, 1.0, 12);
        assert!(matches!(
            recognise_excitation(&x, &[&steady], &config()).unwrap(),
            RecognisedExcitation::Noise { .. }
        ));
    }

    #[test]
    fn short_and_constant_inputs_are_errors() {
        assert!(matches!(
            recognise_excitation(&[1.0; 10], &[], &config()),
            Err(Error::TooShort { got: 10, .. })
        ));
        assert!(matches!(
            recognise_excitation(&[2.5; 1000], &[], &config()),
            Err(Error::InvalidParameter {
                parameter: "input",
                ..
            })
        ));
    }

    #[test]
    fn bands_round_outwards_to_three_digits() {
        assert_eq!(round_down(1.999), 1.99);
        assert_eq!(round_up(14.99), 15.0);
        assert_eq!(round_up(15.0), 15.0);
        assert_eq!(round_down(2000.0), 2000.0);
        assert_eq!(round_up(0.12341), 0.124);
        assert_eq!(round_down(0.0), 0.0);
    }
}
