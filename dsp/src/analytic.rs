//! Analytic signal (FFT Hilbert transform), envelope, instantaneous frequency, and a zero-phase
//! band-pass filter.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::error::Error;
use crate::fft::{fft_in_place, ifft_unnormalised_in_place, irfft_unnormalised, rfft};

/// The analytic signal `x + i·Hilbert(x)`, computed as `scipy.signal.hilbert` does: FFT of the
/// whole record, negative frequencies zeroed, positive ones doubled (DC and, for even length,
/// Nyquist kept once), inverse FFT. The record is treated as periodic, so its ends show
/// wrap-around effects unless the signal is periodic in the record or tapered.
pub fn analytic_signal(x: &[f64]) -> Vec<Complex64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft_in_place(&mut buf);
    let half = if n.is_multiple_of(2) {
        n / 2
    } else {
        n.div_ceil(2)
    };
    let inv_n = 1.0 / n as f64;
    for (k, c) in buf.iter_mut().enumerate() {
        let g = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            1.0
        } else if k < half {
            2.0
        } else {
            0.0
        };
        *c *= g * inv_n;
    }
    ifft_unnormalised_in_place(&mut buf);
    buf
}

/// Amplitude envelope `|analytic_signal(x)|`.
pub fn envelope(x: &[f64]) -> Vec<f64> {
    analytic_signal(x).iter().map(|c| c.norm()).collect()
}

/// The tone of each of `n_blocks` equal blocks of `x`'s analytic signal (the first and last
/// 0.1 % of the record, the transform's wrap-around, left out): `(middle time s, energy,
/// frequency Hz)`, the frequency the mean phase increment over the block (weighted by
/// amplitude, so a block's value is its tone's frequency at its middle). `None` when a block
/// would hold fewer than 4 samples.
pub(crate) fn block_tones(
    x: &[f64],
    sample_rate_hz: f64,
    n_blocks: usize,
) -> Option<Vec<(f64, f64, f64)>> {
    let fs = sample_rate_hz;
    let z = analytic_signal(x);
    let skip = z.len() / 1000;
    let inner = &z[skip..z.len() - skip];
    let block = inner.len() / n_blocks.max(1);
    if block < 4 {
        return None;
    }
    Some(
        inner
            .chunks_exact(block)
            .enumerate()
            .map(|(i, b)| {
                let turn: Complex64 = b.windows(2).map(|w| w[1] * w[0].conj()).sum();
                let energy: f64 = b.iter().map(|c| c.norm_sqr()).sum();
                let t = (skip + i * block) as f64 / fs + 0.5 * block as f64 / fs;
                (t, energy, turn.arg() * fs / (2.0 * PI))
            })
            .collect(),
    )
}

/// Instantaneous frequency in Hz from the unwrapped phase of the analytic signal, by central
/// differences (one-sided at the ends); same length as `x`.
pub fn instantaneous_frequency_hz(x: &[f64], sample_rate_hz: f64) -> Vec<f64> {
    let z = analytic_signal(x);
    let n = z.len();
    if n < 2 {
        return vec![0.0; n];
    }
    // Phase increment between neighbours, wrapped to (−π, π].
    let d: Vec<f64> = z.windows(2).map(|w| (w[1] * w[0].conj()).arg()).collect();
    let k = sample_rate_hz / (2.0 * PI);
    (0..n)
        .map(|i| {
            let v = if i == 0 {
                d[0]
            } else if i == n - 1 {
                d[n - 2]
            } else {
                0.5 * (d[i - 1] + d[i])
            };
            v * k
        })
        .collect()
}

/// A zero-phase FFT band-pass: gain 1 in `[low_hz, high_hz]`, raised-cosine transitions of
/// width `transition_hz` outside the band edges, 0 beyond.
///
/// The gain is real and non-negative, so the filter has no phase shift and no delay. The record
/// is zero-padded to at least twice its length before the FFT so the filter's impulse response
/// (about `1/transition_hz` long) does not wrap around from one end to the other; samples within
/// about `1/transition_hz` s of the ends still see the record's edges. `low_hz = 0` makes it a
/// low-pass, `high_hz ≥ fs/2` a high-pass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BandPass {
    /// Lower band edge, Hz (≥ 0).
    pub low_hz: f64,
    /// Upper band edge, Hz.
    pub high_hz: f64,
    /// Width of each raised-cosine transition, Hz (> 0).
    pub transition_hz: f64,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
}

impl Default for BandPass {
    fn default() -> Self {
        BandPass {
            low_hz: 1.0,
            high_hz: 100.0,
            transition_hz: 1.0,
            sample_rate_hz: 1000.0,
        }
    }
}

impl BandPass {
    /// The filter's gain at `f_hz`.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let t = self.transition_hz;
        if f_hz >= self.low_hz && f_hz <= self.high_hz {
            1.0
        } else if f_hz < self.low_hz && f_hz > self.low_hz - t {
            0.5 + 0.5 * (PI * (self.low_hz - f_hz) / t).cos()
        } else if f_hz > self.high_hz && f_hz < self.high_hz + t {
            0.5 + 0.5 * (PI * (f_hz - self.high_hz) / t).cos()
        } else {
            0.0
        }
    }

    fn validate(&self) -> Result<(), Error> {
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return Err(Error::invalid(
                "sample_rate_hz",
                "positive and finite",
                format!("{} Hz", self.sample_rate_hz),
            ));
        }
        if !(self.transition_hz.is_finite() && self.transition_hz > 0.0) {
            return Err(Error::invalid(
                "transition_hz",
                "positive and finite",
                format!("{} Hz", self.transition_hz),
            ));
        }
        if !(self.low_hz >= 0.0 && self.high_hz > self.low_hz) {
            return Err(Error::invalid(
                "high_hz",
                format!("above low_hz ({} Hz)", self.low_hz),
                format!("{} Hz", self.high_hz),
            ));
        }
        Ok(())
    }
}

/// Filters `x` with the zero-phase band-pass `filter`; same length as `x`.
pub fn band_pass(x: &[f64], filter: &BandPass) -> Result<Vec<f64>, Error> {
    filter.validate()?;
    let n = x.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let nfft = (2 * n).next_power_of_two();
    let mut spec = rfft(x, nfft);
    let df = filter.sample_rate_hz / nfft as f64;
    for (k, c) in spec.iter_mut().enumerate() {
        *c *= filter.gain(k as f64 * df) / nfft as f64;
    }
    spec[0].im = 0.0;
    let last = spec.len() - 1;
    spec[last].im = 0.0;
    let mut out = irfft_unnormalised(spec, nfft);
    out.truncate(n);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_rel_close;

    #[test]
    fn analytic_signal_of_on_bin_cosine_is_the_complex_exponential() {
        for &n in &[64usize, 63] {
            let w = 2.0 * PI * 5.0 / n as f64;
            let x: Vec<f64> = (0..n).map(|i| (w * i as f64).cos()).collect();
            let z = analytic_signal(&x);
            for (i, c) in z.iter().enumerate() {
                let e = Complex64::from_polar(1.0, w * i as f64);
                assert!((c - e).norm() < 1e-12, "n={n} i={i}");
            }
        }
    }

    #[test]
    fn envelope_and_instantaneous_frequency_of_an_am_tone() {
        let n = 4000;
        let fs = 1000.0;
        // Carrier 100 Hz, modulation 2 Hz: both on-bin over 4 s.
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                (1.0 + 0.5 * (2.0 * PI * 2.0 * t).cos()) * (2.0 * PI * 100.0 * t).cos()
            })
            .collect();
        let env = envelope(&x);
        let f = instantaneous_frequency_hz(&x, fs);
        for i in 0..n {
            let t = i as f64 / fs;
            let expected = 1.0 + 0.5 * (2.0 * PI * 2.0 * t).cos();
            assert!((env[i] - expected).abs() < 1e-10, "envelope at {i}");
            assert!((f[i] - 100.0).abs() < 1e-6, "frequency at {i}: {}", f[i]);
        }
    }

    #[test]
    fn band_pass_keeps_the_band_with_zero_phase() {
        let fs = 1000.0;
        let n = 5000;
        let tone = |f: f64, i: usize| (2.0 * PI * f * i as f64 / fs + 0.4).sin();
        let x: Vec<f64> = (0..n)
            .map(|i| tone(10.0, i) + tone(100.0, i) + tone(300.0, i))
            .collect();
        let filter = BandPass {
            low_hz: 50.0,
            high_hz: 150.0,
            transition_hz: 20.0,
            sample_rate_hz: fs,
        };
        let y = band_pass(&x, &filter).unwrap();
        // Away from the ends (1/transition = 50 ms = 50 samples; keep 500).
        for (i, v) in y.iter().enumerate().take(n - 500).skip(500) {
            let expected = tone(100.0, i);
            assert!((v - expected).abs() < 1e-3, "sample {i}: {v} vs {expected}");
        }
        assert_rel_close(filter.gain(40.0), 0.5, 1e-12, "mid-transition gain");
        assert_eq!(filter.gain(29.0), 0.0);
        assert!(
            band_pass(
                &x,
                &BandPass {
                    transition_hz: 0.0,
                    ..filter
                }
            )
            .is_err()
        );
    }
}
