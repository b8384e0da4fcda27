//! Period-locked (synchronous) averaging for periodic excitation, and period detection.

use crate::config::{AnalysisConfig, Averaging, Detrend, Overlap, Scaling};
use crate::error::Error;
use crate::fft::{irfft_unnormalised, rfft};
use crate::plan::SpectralPlan;
use crate::spectra::{CrossSpectra, Method, WelchAccumulator};
use crate::warning::Warning;
use crate::window::Window;

/// Where the excitation period comes from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum PeriodSpec {
    /// Known, in samples (may be fractional; a fractional period falls back to Welch).
    Samples(f64),
    /// Known, in seconds (converted with the sample rate).
    Seconds(f64),
    /// Detected from the input channel with [`detect_period`] (in-memory estimates only).
    Detect(PeriodSearch),
}

/// Search range and acceptance threshold of [`detect_period`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PeriodSearch {
    /// Shortest period considered, samples (at least 2).
    pub min_samples: usize,
    /// Longest period considered, samples; `None` means half the record (so that at least two
    /// periods are seen).
    pub max_samples: Option<usize>,
    /// Minimum normalised autocorrelation at the period for it to be accepted.
    pub min_correlation: f64,
}

impl Default for PeriodSearch {
    fn default() -> Self {
        PeriodSearch {
            min_samples: 8,
            max_samples: None,
            min_correlation: 0.5,
        }
    }
}

/// A detected period.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PeriodEstimate {
    /// Period in samples (rounded when `is_whole`).
    pub period_samples: f64,
    /// Normalised (unbiased) autocorrelation at the period, in [−1, 1].
    pub correlation: f64,
    /// Whether the period is a whole number of samples (within 0.05 samples).
    pub is_whole: bool,
}

/// Detects the period of `x` from its autocorrelation.
///
/// The unbiased autocorrelation `r(τ) = Σ x[i] x[i+τ] / (L − τ)` (mean removed, normalised by
/// `r(0)`) is computed by FFT. The period is the first local maximum in the search range whose
/// value is within 90 % of the range's maximum (so multiples of the period are not chosen), and
/// it is refined to a fraction of a sample by a parabola through the peak of the largest
/// multiple of the period in the range, divided by the multiple.
pub fn detect_period(x: &[f64], search: &PeriodSearch) -> Result<PeriodEstimate, Error> {
    let l = x.len();
    let min_lag = search.min_samples.max(2);
    let max_lag = search.max_samples.unwrap_or(l / 2).min(l.saturating_sub(2));
    if max_lag < min_lag + 2 {
        return Err(Error::TooShort {
            what: "period detection (two periods of min_samples)",
            needed: 2 * (min_lag + 2),
            got: l,
        });
    }
    let r = autocorrelation(x);
    if r[0] <= 0.0 {
        return Err(Error::PeriodNotFound {
            min_samples: min_lag,
            max_samples: max_lag,
            best_correlation: 0.0,
            threshold: search.min_correlation,
        });
    }
    let rn = |t: usize| r[t] / r[0];
    let best = (min_lag..=max_lag)
        .map(rn)
        .fold(f64::NEG_INFINITY, f64::max);
    if best < search.min_correlation {
        return Err(Error::PeriodNotFound {
            min_samples: min_lag,
            max_samples: max_lag,
            best_correlation: best,
            threshold: search.min_correlation,
        });
    }
    let is_peak = |t: usize| rn(t) >= rn(t - 1) && rn(t) >= rn(t + 1);
    let t0 = (min_lag..max_lag)
        .find(|&t| is_peak(t) && rn(t) >= 0.9 * best)
        .unwrap_or(min_lag);
    let refine = |t: usize| {
        let (a, b, c) = (rn(t - 1), rn(t), rn(t + 1));
        let d = a - 2.0 * b + c;
        let delta = if d < 0.0 { 0.5 * (a - c) / d } else { 0.0 };
        t as f64 + delta.clamp(-0.5, 0.5)
    };
    let p0 = refine(t0);
    let q = (max_lag as f64 / p0).floor() as usize;
    let p = if q >= 2 {
        let centre = (q as f64 * p0).round() as usize;
        let lo = centre.saturating_sub(2).max(min_lag);
        let hi = (centre + 2).min(max_lag);
        let tq = (lo..=hi)
            .max_by(|&a, &b| rn(a).total_cmp(&rn(b)))
            .unwrap_or(centre);
        if tq > 1 && tq + 1 < r.len() {
            refine(tq) / q as f64
        } else {
            p0
        }
    } else {
        p0
    };
    let is_whole = (p - p.round()).abs() < 0.05;
    Ok(PeriodEstimate {
        period_samples: if is_whole { p.round() } else { p },
        correlation: rn(t0),
        is_whole,
    })
}

/// Unbiased autocorrelation of `x − mean(x)` for lags `0..len`, by zero-padded FFT.
fn autocorrelation(x: &[f64]) -> Vec<f64> {
    let l = x.len();
    let nfft = (2 * l).next_power_of_two();
    let mean = x.iter().sum::<f64>() / l as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let mut spec = rfft(&centred, nfft);
    for c in spec.iter_mut() {
        *c = c.norm_sqr().into();
    }
    let out = irfft_unnormalised(spec, nfft);
    (0..l).map(|t| out[t] / (l - t) as f64).collect()
}

/// Parameters of a synchronous estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SyncConfig {
    /// The excitation period.
    pub period: PeriodSpec,
    /// Whole periods dropped at the start (the transient). Default 1.
    pub skip_periods: usize,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Normalisation of the spectra.
    pub scaling: Scaling,
    /// The Welch analysis used when the period is not a whole number of samples (its sample
    /// rate is replaced by `sample_rate_hz`).
    pub fallback: AnalysisConfig,
}

impl Default for SyncConfig {
    fn default() -> Self {
        SyncConfig {
            period: PeriodSpec::Detect(PeriodSearch::default()),
            skip_periods: 1,
            sample_rate_hz: 1.0,
            scaling: Scaling::Density,
            fallback: AnalysisConfig::default(),
        }
    }
}

/// Streaming synchronous accumulator (known period). Falls back to a Welch accumulator, with a
/// [`Warning::NonIntegerPeriod`], when the period is not a whole number of samples.
#[derive(Debug)]
pub struct SyncAccumulator {
    inner: WelchAccumulator,
    /// `Some(period)` when period-locked, `None` for the Welch fallback.
    period: Option<usize>,
    skip_samples: u64,
    warnings: Vec<Warning>,
}

impl SyncAccumulator {
    /// A streaming accumulator for one input and `n_outputs` outputs. The period must be known
    /// ([`PeriodSpec::Samples`] or [`PeriodSpec::Seconds`]).
    pub fn new(config: &SyncConfig, n_outputs: usize) -> Result<SyncAccumulator, Error> {
        let p = match config.period {
            PeriodSpec::Samples(p) => p,
            PeriodSpec::Seconds(s) => s * config.sample_rate_hz,
            PeriodSpec::Detect(_) => {
                return Err(Error::invalid(
                    "period",
                    "known (Samples or Seconds) for a streaming estimate",
                    "Detect",
                ));
            }
        };
        let whole = (p - p.round()).abs() <= 1e-6 * p.abs().max(1.0);
        Self::with_period(config, n_outputs, p, whole)
    }

    fn with_period(
        config: &SyncConfig,
        n_outputs: usize,
        p: f64,
        whole: bool,
    ) -> Result<SyncAccumulator, Error> {
        if !(p.is_finite() && p >= 2.0) {
            return Err(Error::invalid(
                "period",
                "at least 2 samples",
                format!("{p} samples"),
            ));
        }
        let skip_samples = (config.skip_periods as f64 * p).round() as u64;
        if whole {
            let period = p.round() as usize;
            let plan = SpectralPlan::new(&AnalysisConfig {
                segment_len: period,
                overlap: Overlap::Samples(0),
                window: Window::Rectangular,
                detrend: Detrend::None,
                averaging: Averaging::Mean,
                scaling: config.scaling,
                sample_rate_hz: config.sample_rate_hz,
            })?;
            Ok(SyncAccumulator {
                inner: plan
                    .accumulator(n_outputs)
                    .skip_leading(skip_samples)
                    .with_method(Method::Synchronous {
                        period_samples: period,
                    }),
                period: Some(period),
                skip_samples,
                warnings: Vec::new(),
            })
        } else {
            let plan = SpectralPlan::new(&AnalysisConfig {
                sample_rate_hz: config.sample_rate_hz,
                ..config.fallback
            })?;
            Ok(SyncAccumulator {
                inner: plan.accumulator(n_outputs).skip_leading(skip_samples),
                period: None,
                skip_samples,
                warnings: vec![Warning::NonIntegerPeriod { period_samples: p }],
            })
        }
    }

    /// Whether the estimate is period-locked (not the Welch fallback).
    pub fn is_synchronous(&self) -> bool {
        self.period.is_some()
    }

    /// Consumes one block (channel 0 the input), as [`WelchAccumulator::push`].
    pub fn push(&mut self, block: &[&[f64]]) -> Result<(), Error> {
        self.inner.push(block)
    }

    /// Averages what was accumulated; warns about a trailing partial period.
    pub fn finish(self) -> Result<CrossSpectra, Error> {
        let total = self.inner.samples_pushed();
        let mut warnings = self.warnings;
        if let Some(period) = self.period {
            let used = total.saturating_sub(self.skip_samples);
            let remainder = (used % period as u64) as usize;
            if remainder != 0 && used >= period as u64 {
                warnings.push(Warning::PartialPeriod {
                    record_samples: total as usize,
                    period_samples: period,
                    remainder_samples: remainder,
                });
            }
        }
        let mut spectra = self.inner.finish()?;
        spectra.warnings.extend(warnings);
        Ok(spectra)
    }
}

/// In-memory synchronous estimate (detecting the period from `x` if asked).
///
/// Each whole period is one segment: no window, no detrend, no overlap. At the harmonics of the
/// period a periodic excitation then has no leakage at all, and the per-period spectra are
/// averaged like Welch segments, so coherence and random error come from the spread between
/// periods (`n_eff` = number of periods). The first `skip_periods` periods hold the transient of
/// the system settling into its periodic response and are dropped.
///
/// A trailing partial period is dropped with a [`Warning::PartialPeriod`]: the whole periods
/// are still leakage-free, so a Welch estimate would only be worse. A period that is not a
/// whole number of samples cannot be period-locked and gives a Welch estimate (with
/// `config.fallback`) and a [`Warning::NonIntegerPeriod`].
pub fn synchronous_estimate(
    config: &SyncConfig,
    x: &[f64],
    ys: &[&[f64]],
) -> Result<CrossSpectra, Error> {
    let mut acc = match config.period {
        PeriodSpec::Detect(search) => {
            let est = detect_period(x, &search)?;
            SyncAccumulator::with_period(config, ys.len(), est.period_samples, est.is_whole)?
        }
        _ => SyncAccumulator::new(config, ys.len())?,
    };
    let mut channels = Vec::with_capacity(ys.len() + 1);
    channels.push(x);
    channels.extend_from_slice(ys);
    acc.push(&channels)?;
    acc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::{ChirpShape, PeriodicChirp, generate};
    use crate::testutil::{filter_circular, random_signal};
    use num_complex::Complex64;

    fn resonance(f: f64) -> Complex64 {
        let r = f / 80.0;
        Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 2.0 * 0.02 * r)
    }

    /// One period of a whole-sample, whole-cycle chirp and its filtered response, tiled.
    fn chirp_record(n_periods: usize, extra: usize) -> (Vec<f64>, Vec<f64>) {
        let cfg = PeriodicChirp {
            f_start_hz: 20.0,
            f_stop_hz: 200.0,
            period_s: 1.0,
            n_periods: 1,
            sample_rate_hz: 1000.0,
            shape: ChirpShape::Logarithmic,
            ..PeriodicChirp::default()
        };
        let x1 = generate(&cfg).unwrap();
        let y1 = filter_circular(&x1, 1000.0, resonance);
        let len = n_periods * x1.len() + extra;
        let x = x1.iter().copied().cycle().take(len).collect();
        let y = y1.iter().copied().cycle().take(len).collect();
        (x, y)
    }

    fn sync_cfg(period: PeriodSpec) -> SyncConfig {
        SyncConfig {
            period,
            sample_rate_hz: 1000.0,
            ..SyncConfig::default()
        }
    }

    #[test]
    fn periodic_chirp_through_resonance_is_reproduced_to_1e9() {
        let (x, y) = chirp_record(6, 0);
        let s = synchronous_estimate(&sync_cfg(PeriodSpec::Seconds(1.0)), &x, &[&y]).unwrap();
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        assert_eq!(s.n_averages, 5);
        assert_eq!(
            s.method,
            Method::Synchronous {
                period_samples: 1000
            }
        );
        let frf = s.frf(0).unwrap();
        let mut worst = 0.0f64;
        for k in 25..=190 {
            let truth = resonance(frf.f_hz[k]);
            worst = worst.max((frf.h1[k] - truth).norm() / truth.norm());
            assert!(frf.coherence[k] > 1.0 - 1e-12);
        }
        eprintln!("synchronous chirp: worst relative error {worst:.2e}");
        assert!(worst <= 1e-9, "worst relative error {worst:.3e}");
    }

    #[test]
    fn trailing_partial_period_warns_and_is_dropped() {
        let (x, y) = chirp_record(6, 300);
        let s = synchronous_estimate(&sync_cfg(PeriodSpec::Samples(1000.0)), &x, &[&y]).unwrap();
        assert_eq!(
            s.warnings,
            vec![Warning::PartialPeriod {
                record_samples: 6300,
                period_samples: 1000,
                remainder_samples: 300
            }]
        );
        let frf = s.frf(0).unwrap();
        let truth = resonance(frf.f_hz[80]);
        assert!((frf.h1[80] - truth).norm() / truth.norm() < 1e-9);
    }

    #[test]
    fn non_integer_period_warns_and_falls_back_to_welch() {
        let cfg = PeriodicChirp {
            f_start_hz: 20.0,
            f_stop_hz: 200.0,
            period_s: 1.0005,
            n_periods: 12,
            sample_rate_hz: 1000.0,
            whole_samples: false,
            ..PeriodicChirp::default()
        };
        let x = generate(&cfg).unwrap();
        let config = SyncConfig {
            fallback: AnalysisConfig {
                segment_len: 1024,
                ..AnalysisConfig::default()
            },
            ..sync_cfg(PeriodSpec::Seconds(1.0005))
        };
        let s = synchronous_estimate(&config, &x, &[&x]).unwrap();
        assert_eq!(
            s.warnings,
            vec![Warning::NonIntegerPeriod {
                period_samples: 1000.5
            }]
        );
        assert!(matches!(
            s.method,
            Method::Welch {
                segment_len: 1024,
                ..
            }
        ));
        // Detection finds the fractional period and the same fallback happens.
        let est = detect_period(&x, &PeriodSearch::default()).unwrap();
        assert!((est.period_samples - 1000.5).abs() < 0.05, "{est:?}");
        assert!(!est.is_whole);
        let s = synchronous_estimate(
            &SyncConfig {
                period: PeriodSpec::Detect(PeriodSearch::default()),
                ..config
            },
            &x,
            &[&x],
        )
        .unwrap();
        assert!(matches!(s.warnings[0], Warning::NonIntegerPeriod { .. }));
    }

    #[test]
    fn detects_whole_period_in_noise_and_rejects_noise() {
        let (x, _) = chirp_record(8, 123);
        let noise = random_signal(x.len(), 5);
        let noisy: Vec<f64> = x.iter().zip(&noise).map(|(a, b)| a + 0.5 * b).collect();
        let est = detect_period(&noisy, &PeriodSearch::default()).unwrap();
        assert_eq!(est.period_samples, 1000.0);
        assert!(est.is_whole && est.correlation > 0.6, "{est:?}");
        assert!(matches!(
            detect_period(&noise, &PeriodSearch::default()),
            Err(Error::PeriodNotFound { .. })
        ));
    }

    #[test]
    fn streaming_equals_in_memory_and_noise_gives_error_bars() {
        let (x, clean) = chirp_record(41, 0);
        let noise = random_signal(x.len(), 6);
        let y: Vec<f64> = clean
            .iter()
            .zip(&noise)
            .map(|(c, e)| c + 0.05 * e)
            .collect();
        let config = sync_cfg(PeriodSpec::Samples(1000.0));
        let whole = synchronous_estimate(&config, &x, &[&y]).unwrap();
        let mut acc = SyncAccumulator::new(&config, 1).unwrap();
        assert!(acc.is_synchronous());
        for (cx, cy) in x.chunks(777).zip(y.chunks(777)) {
            acc.push(&[cx, cy]).unwrap();
        }
        let streamed = acc.finish().unwrap();
        assert_eq!(streamed, whole);
        let frf = whole.frf(0).unwrap();
        assert_eq!(frf.n_eff, 40.0);
        let (mut lines, mut inside) = (0, 0);
        for k in 25..=190 {
            let truth = resonance(frf.f_hz[k]);
            let err = (frf.h1[k].norm() - truth.norm()).abs() / truth.norm();
            lines += 1;
            if err <= frf.rel_err[k] {
                inside += 1;
            }
        }
        let frac = inside as f64 / lines as f64;
        eprintln!("synchronous with noise: {frac:.3} of {lines} lines within 1σ");
        assert!((0.58..=0.78).contains(&frac), "within 1σ: {frac}");
    }

    /// Noise on the input biases H1 low by S_nn/S_xx at every line, however many periods are
    /// averaged; the averaged-spectra estimate Ȳ/X̄ is not biased (its bias falls as 1/M), and its
    /// error bars, which include the input's noise, hold about 68 % of lines.
    #[test]
    fn averaged_spectra_are_unbiased_by_input_noise_where_h1_is_not() {
        let (clean_x, clean_y) = chirp_record(41, 0);
        let nx = random_signal(clean_x.len(), 11);
        let ny = random_signal(clean_x.len(), 12);
        let rms = (clean_x.iter().map(|v| v * v).sum::<f64>() / clean_x.len() as f64).sqrt();
        // Input noise at -20 dB of the input's RMS: S_nn/S_xx ≈ 1e-2 · 180/500 = 3.6e-3 per line
        // (the white noise spreads over 0–500 Hz, the chirp over 20–200 Hz), H1's bias.
        let x: Vec<f64> = clean_x
            .iter()
            .zip(&nx)
            .map(|(c, e)| c + 0.1 * rms * e)
            .collect();
        let y: Vec<f64> = clean_y.iter().zip(&ny).map(|(c, e)| c + 0.01 * e).collect();
        let s = synchronous_estimate(&sync_cfg(PeriodSpec::Samples(1000.0)), &x, &[&y]).unwrap();
        let frf = s.frf(0).unwrap();
        let avg = frf
            .averaged
            .as_ref()
            .expect("period-locked estimates carry Ȳ/X̄");
        assert_eq!(frf.best().0, avg.h.as_slice());
        let (mut bias_h1, mut bias_avg, mut var, mut inside, mut lines) = (0.0, 0.0, 0.0, 0, 0);
        for k in 25..=190 {
            let truth = resonance(frf.f_hz[k]);
            bias_h1 += (frf.h1[k] / truth).norm().ln();
            let e = (avg.h[k] / truth).norm().ln();
            bias_avg += e;
            inside += usize::from(e.abs() <= avg.rel_err[k]);
            var += avg.rel_err[k].powi(2);
            lines += 1;
            let q = avg.input_share[k];
            assert!((0.0..=1.0).contains(&q), "input share {q} at line {k}");
        }
        let n = lines as f64;
        let (bias_h1, bias_avg) = (bias_h1 / n, bias_avg / n);
        let frac = inside as f64 / n;
        eprintln!(
            "input noise: mean ln|H/H_true| H1 {bias_h1:.2e}, Ȳ/X̄ {bias_avg:.2e}; {frac:.3} within 1σ"
        );
        // Standard error of a mean over the lines, from the error bars.
        let se = var.sqrt() / n;
        assert!(
            (bias_h1 + 3.6e-3).abs() < 3.0 * se + 3e-4,
            "H1 biased low by S_nn/S_xx: {bias_h1:.2e}"
        );
        assert!(
            bias_avg.abs() < 3.0 * se,
            "Ȳ/X̄ bias {bias_avg:.2e}, 3σ {:.1e}",
            3.0 * se
        );
        assert!((0.58..=0.78).contains(&frac), "within 1σ: {frac}");
    }
}
