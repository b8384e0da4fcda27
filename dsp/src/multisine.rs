//! Periodic multisines: one sine at every line of an N-sample period's DFT inside a band, each
//! at its own relative amplitude, with phases that keep the peak low.
//!
//! The lines are those of the period's grid, k/T for T = N/f_s (N = round(period_s·f_s)), 0 Hz
//! and the Nyquist line excepted, so
//! the signal is periodic in N samples and leaks nowhere under synchronous averaging. Line k
//! with relative level a_k is the sine a_k·A·sin(2πkt/T + φ_k) before scaling; the phases start
//! from Schroeder's for the amplitude spectrum given, φ_k = −2π Σ_{l<k} (k − l)·p_l with
//! p_l = a_l²/Σa² (\[Schroeder\]), and are then improved by time–frequency swapping
//! (\[VdO\]): the period is clipped at a fraction of its peak, the clipped signal's phases
//! are kept and its amplitudes restored, a fixed number of times, keeping the lowest crest
//! factor seen. The result is scaled to the peak `amplitude`. Everything is deterministic.
//!
//! A chirp of peak A over B Hz drives the power spectral density A²/(2B) at every line of its
//! band; a multisine of the same peak and crest factor c drives Σ (a_k A/c)²/2 in all, placed
//! where the levels say: its use is a spectrum shaped to where the information is.

use std::f64::consts::PI;

use crate::error::Error;
use crate::excitation::Excitation;
use crate::fft::{irfft_unnormalised, rfft};

/// The relative amplitude of the lines of a multisine between two frequencies.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MultisineLevel {
    /// From, Hz (inclusive).
    pub lo_hz: f64,
    /// To, Hz (inclusive).
    pub hi_hz: f64,
    /// The lines' amplitude relative to the others' 1 (≥ 0).
    pub level: f64,
}

/// A periodic multisine (module documentation).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Multisine {
    /// The band whose lines it excites, Hz (inclusive).
    pub band_hz: (f64, f64),
    /// Period, s (rounded to a whole number of samples).
    pub period_s: f64,
    /// Periods generated.
    pub n_periods: usize,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Peak amplitude.
    pub amplitude: f64,
    /// Relative levels of stretches of the band (the last that holds a line applies; 1
    /// elsewhere).
    pub levels: Vec<MultisineLevel>,
}

/// The most samples one period of a multisine may have (2^25: 20 s at 1.6 MHz).
pub const MAX_MULTISINE_PERIOD: usize = 1 << 25;
/// Clipping passes of the crest-factor reduction.
const SWAP_ITERATIONS: usize = 40;
/// The most samples the passes handle in all, so that a long period takes fewer of them.
const SWAP_SAMPLES: usize = 1 << 26;
/// The fraction of the peak each pass clips at.
const CLIP_FRACTION: f64 = 0.9;

impl Multisine {
    /// The period in samples.
    pub fn period_samples(&self) -> usize {
        (self.period_s * self.sample_rate_hz).round() as usize
    }

    /// The relative level of every line of one period's DFT (0 outside the band, at 0 Hz and at
    /// the Nyquist line).
    pub fn line_levels(&self) -> Vec<f64> {
        let n = self.period_samples();
        let df = self.sample_rate_hz / n as f64;
        (0..n / 2 + 1)
            .map(|k| {
                let f = k as f64 * df;
                // No sine at 0 Hz nor at the Nyquist line (whose phase a real signal cannot
                // carry).
                if k == 0 || 2 * k == n || f < self.band_hz.0 || f > self.band_hz.1 {
                    return 0.0;
                }
                self.levels
                    .iter()
                    .rev()
                    .find(|l| f >= l.lo_hz && f <= l.hi_hz)
                    .map_or(1.0, |l| l.level)
            })
            .collect()
    }

    /// Checks that it can be generated: a positive rate, period and amplitude, a band within
    /// Nyquist, levels ≥ 0, a period of 2 to [`MAX_MULTISINE_PERIOD`] samples, and a line of
    /// the band at a positive level.
    pub fn check(&self) -> Result<(), Error> {
        let fs = self.sample_rate_hz;
        let positive = |what: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(what, "positive and finite", format!("{v}")))
            }
        };
        positive("sample_rate_hz", fs)?;
        positive("period_s", self.period_s)?;
        positive("amplitude", self.amplitude)?;
        let (lo, hi) = self.band_hz;
        if !(lo.is_finite() && lo >= 0.0 && hi > lo && hi <= fs / 2.0) {
            return Err(Error::invalid(
                "band_hz",
                format!("0 ≤ low < high ≤ Nyquist ({} Hz)", fs / 2.0),
                format!("[{lo}, {hi}] Hz"),
            ));
        }
        for l in &self.levels {
            if !(l.level.is_finite() && l.level >= 0.0 && l.lo_hz <= l.hi_hz) {
                return Err(Error::invalid(
                    "levels",
                    "[low_hz, high_hz, level] with low ≤ high and a level ≥ 0",
                    format!("[{}, {}, {}]", l.lo_hz, l.hi_hz, l.level),
                ));
            }
        }
        let n = self.period_s * fs;
        if !(2.0..=MAX_MULTISINE_PERIOD as f64).contains(&n.round()) {
            return Err(Error::invalid(
                "period_s",
                format!("2 to {MAX_MULTISINE_PERIOD} samples long"),
                format!("{n:.0} samples"),
            ));
        }
        if self.period_samples().checked_mul(self.n_periods).is_none() {
            return Err(Error::invalid(
                "n_periods",
                "a record whose length is a number",
                format!("{} periods", self.n_periods),
            ));
        }
        if !self.line_levels().iter().any(|&l| l > 0.0) {
            return Err(Error::invalid(
                "levels",
                format!(
                    "a line of the {} Hz grid inside band_hz at a positive level",
                    fs / self.period_samples() as f64
                ),
                format!("none in [{lo}, {hi}] Hz"),
            ));
        }
        Ok(())
    }

    /// One period, before scaling to the peak.
    fn period(&self) -> Result<Vec<f64>, Error> {
        let passes = SWAP_ITERATIONS.min(SWAP_SAMPLES / self.period_samples());
        let n = self.period_samples();
        let a = self.line_levels();
        let total: f64 = a.iter().map(|v| v * v).sum();
        // Schroeder's phases: φ_k = −2π Σ_{l<k} (k − l) p_l, accumulated in one pass.
        let mut spectrum = vec![num_complex::Complex64::new(0.0, 0.0); a.len()];
        let (mut power_below, mut moment_below) = (0.0, 0.0);
        for (k, &ak) in a.iter().enumerate() {
            let kf = k as f64;
            let phase = -2.0 * PI * (kf * power_below - moment_below);
            if ak > 0.0 {
                spectrum[k] = num_complex::Complex64::from_polar(ak, phase);
            }
            let p = ak * ak / total;
            power_below += p;
            moment_below += kf * p;
        }
        let mut best = irfft_unnormalised(spectrum.clone(), n);
        let mut best_crest = crest(&best);
        let mut x = best.clone();
        for _ in 0..passes {
            let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let clip = CLIP_FRACTION * peak;
            x.iter_mut().for_each(|v| *v = v.clamp(-clip, clip));
            let clipped = rfft(&x, n);
            for (k, s) in spectrum.iter_mut().enumerate() {
                let c = clipped[k];
                *s = if a[k] > 0.0 && c.norm() > 0.0 {
                    c * (a[k] / c.norm())
                } else {
                    num_complex::Complex64::new(0.0, 0.0)
                };
            }
            x = irfft_unnormalised(spectrum.clone(), n);
            let c = crest(&x);
            if c < best_crest {
                best_crest = c;
                best = x.clone();
            }
        }
        Ok(best)
    }
}

/// Peak over RMS.
pub fn crest(x: &[f64]) -> f64 {
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    if rms > 0.0 { peak / rms } else { f64::INFINITY }
}

impl Excitation for Multisine {
    fn generate(&self) -> Result<Vec<f64>, Error> {
        self.check()?;
        let mut one = self.period()?;
        let peak = one.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = self.amplitude / peak;
        one.iter_mut().for_each(|v| *v *= scale);
        let n = one.len();
        Ok(one
            .iter()
            .copied()
            .cycle()
            .take(n * self.n_periods)
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::generate;

    fn multisine(levels: Vec<MultisineLevel>) -> Multisine {
        Multisine {
            band_hz: (10.0, 200.0),
            period_s: 2.0,
            n_periods: 3,
            sample_rate_hz: 1024.0,
            amplitude: 2.5,
            levels,
        }
    }

    /// Every line of the band, and no other, carries its level (relative to the others, to
    /// rounding), the signal repeats every period, its peak is the amplitude, and its crest
    /// factor is below a flat multisine's Schroeder value (about 1.7) and near a chirp's √2.
    #[test]
    fn a_multisine_puts_its_levels_on_the_lines_of_its_band() {
        let gap = MultisineLevel {
            lo_hz: 60.0,
            hi_hz: 120.0,
            level: 0.1,
        };
        let m = multisine(vec![gap]);
        let x = generate(&m).unwrap();
        let n = m.period_samples();
        assert_eq!(x.len(), 3 * n);
        assert!(x[..n].iter().zip(&x[n..2 * n]).all(|(a, b)| a == b));
        let peak = x.iter().fold(0.0f64, |p, v| p.max(v.abs()));
        assert!((peak - 2.5).abs() < 1e-12);
        let spectrum = rfft(&x[..n], n);
        let levels = m.line_levels();
        let full = spectrum[100].norm();
        for (k, (s, &l)) in spectrum.iter().zip(&levels).enumerate() {
            let f = k as f64 / 2.0;
            let expect = if (10.0..=200.0).contains(&f) {
                if (60.0..=120.0).contains(&f) {
                    0.1
                } else {
                    1.0
                }
            } else {
                0.0
            };
            assert_eq!(l, expect, "line {k}");
            assert!(
                (s.norm() - expect * full).abs() <= 1e-9 * full,
                "line {k} at {f} Hz: {} against {}",
                s.norm(),
                expect * full
            );
        }
        let flat = generate(&multisine(Vec::new())).unwrap();
        let c = crest(&flat[..n]);
        assert!(c < 1.7 && c > 1.2, "crest factor {c}");
        // Deterministic.
        assert_eq!(generate(&m).unwrap(), x);
    }

    #[test]
    fn a_multisine_names_what_is_wrong() {
        let bad = Multisine {
            band_hz: (10.0, 600.0),
            ..multisine(Vec::new())
        };
        assert!(generate(&bad).unwrap_err().to_string().contains("band_hz"));
        let bad = multisine(vec![MultisineLevel {
            lo_hz: 0.0,
            hi_hz: 1e3,
            level: -1.0,
        }]);
        assert!(generate(&bad).unwrap_err().to_string().contains("levels"));
        let silent = multisine(vec![MultisineLevel {
            lo_hz: 0.0,
            hi_hz: 1e3,
            level: 0.0,
        }]);
        assert!(
            generate(&silent)
                .unwrap_err()
                .to_string()
                .contains("band_hz")
        );
    }
}
