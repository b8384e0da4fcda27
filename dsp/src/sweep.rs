//! FRF from a sine sweep by deconvolution with the measured input (Farina 2000).

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::error::Error;
use crate::fft::{irfft, rfft};
use crate::spectra::{FrfEstimate, Method};

/// Parameters of [`sweep_frf`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepFrfConfig {
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Excitation band `(low, high)`, Hz: lines outside it are not reported, and `H_raw` is
    /// tapered to zero outside it. `None`: every line from DC to Nyquist, no taper.
    pub band_hz: Option<(f64, f64)>,
    /// Length of the linear impulse response kept, s. `None`: no time window (harmonic
    /// distortion stays in the estimate).
    pub ir_length_s: Option<f64>,
    /// Pre-roll kept before `t = 0` (the acausal ringing of the band taper, which lasts about
    /// the inverse of the lower transition width), as a fraction of `ir_length_s`; default 0.5.
    /// Pre-roll plus the system's decay must stay below the harmonic advance `L·ln 2`.
    pub pre_roll_fraction: f64,
    /// Tikhonov regularisation `λ`, relative to `max|X|²`.
    pub regularization: f64,
}

impl Default for SweepFrfConfig {
    fn default() -> Self {
        SweepFrfConfig {
            sample_rate_hz: 1.0,
            band_hz: None,
            ir_length_s: None,
            pre_roll_fraction: 0.5,
            regularization: 1e-10,
        }
    }
}

/// FRF estimated from a sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepFrf {
    /// Frequency of each line, Hz (spacing `fs/N`).
    pub f_hz: Vec<f64>,
    /// The FRF at each line.
    pub h: Vec<Complex64>,
    /// The windowed impulse response (length `N`; negative times wrapped to the end).
    pub impulse_response: Vec<f64>,
}

/// Raised-cosine band taper: 1 inside `[lo, hi]`, half-octave transitions outside.
fn band_taper(f: f64, lo: f64, hi: f64) -> f64 {
    let lo0 = lo / 2f64.sqrt();
    let hi1 = hi * 2f64.sqrt();
    if f >= lo && f <= hi {
        1.0
    } else if f < lo && f > lo0 {
        0.5 - 0.5 * (PI * (f - lo0) / (lo - lo0)).cos()
    } else if f > hi && f < hi1 {
        0.5 + 0.5 * (PI * (f - hi) / (hi1 - hi)).cos()
    } else {
        0.0
    }
}

/// The FRF from input `x` to output `y` of a sweep measurement.
///
/// The harmonic estimate follows the sweep by deconvolution rather than by demodulation at the
/// instantaneous frequency:
///
/// 1. Both records are zero-padded to `N ≥ 2L` (a power of two) so the deconvolution is linear,
///    not circular, and transformed.
/// 2. `H_raw = Y·conj(X) / (|X|² + λ·max|X|²)`: division by the *measured* input (not the ideal
///    sweep), so the shaker's own response cancels; `λ` (default 1e-10) only acts where the
///    sweep put no energy. With `band_hz`, `H_raw` is tapered to zero outside the band by
///    half-octave raised-cosine transitions.
/// 3. The impulse response `h = IFFT(H_raw)` is windowed to `[−pre, ir_length_s)`. For an
///    exponential sweep, the impulse responses of the `k`-th harmonic distortion products
///    arrive `L·ln k` seconds *before* the linear one (`L = T/ln(f₂/f₁)`,
///    [`crate::LogSweep::harmonic_advance_s`]), so choosing `ir_length_s` and the pre-roll
///    below `L·ln 2` removes them and keeps the linear FRF.
/// 4. `H = FFT(h_windowed)` on the `fs/N` grid.
///
/// Why not demodulation: deconvolution gives every line of the grid, not only the instantaneous
/// frequency track, needs no tracking filter whose bandwidth trades against the sweep rate, and
/// separates the distortion products in time. A plain Welch `H1` over the sweep record
/// ([`crate::estimate`]) is the other, windowed, estimate.
pub fn sweep_frf(x: &[f64], y: &[f64], config: &SweepFrfConfig) -> Result<SweepFrf, Error> {
    let fs = config.sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return Err(Error::invalid(
            "sample_rate_hz",
            "positive and finite",
            format!("{fs} Hz"),
        ));
    }
    if y.len() != x.len() {
        return Err(Error::ChannelLength {
            channel: 1,
            expected: x.len(),
            got: y.len(),
        });
    }
    if x.len() < 2 {
        return Err(Error::TooShort {
            what: "a sweep FRF",
            needed: 2,
            got: x.len(),
        });
    }
    if let Some((lo, hi)) = config.band_hz
        && !(lo > 0.0 && hi > lo)
    {
        return Err(Error::invalid(
            "band_hz",
            "0 < low < high",
            format!("({lo}, {hi}) Hz"),
        ));
    }
    if config.regularization.is_nan() || config.regularization < 0.0 {
        return Err(Error::invalid(
            "regularization",
            "non-negative",
            format!("{}", config.regularization),
        ));
    }
    let n = (2 * x.len()).next_power_of_two();
    if let Some(l) = config.ir_length_s {
        let samples = l * fs * (1.0 + config.pre_roll_fraction);
        if !(l > 0.0 && samples < n as f64 && config.pre_roll_fraction >= 0.0) {
            return Err(Error::invalid(
                "ir_length_s",
                format!(
                    "positive and, with the pre-roll, shorter than {} s",
                    n as f64 / fs
                ),
                format!("{l} s"),
            ));
        }
    }
    let xs = rfft(x, n);
    let ys = rfft(y, n);
    let max_x2 = xs.iter().map(|c| c.norm_sqr()).fold(0.0, f64::max);
    let lambda = config.regularization * max_x2;
    let df = fs / n as f64;
    let mut h: Vec<Complex64> = xs
        .iter()
        .zip(&ys)
        .enumerate()
        .map(|(k, (xk, yk))| {
            let d = xk.norm_sqr() + lambda;
            let mut v = if d > 0.0 {
                yk * xk.conj() / d
            } else {
                0.0.into()
            };
            if let Some((lo, hi)) = config.band_hz {
                v *= band_taper(k as f64 * df, lo, hi);
            }
            v
        })
        .collect();
    h[0].im = 0.0;
    let last = h.len() - 1;
    h[last].im = 0.0;
    let mut ir = irfft(h.clone(), n);
    if let Some(l) = config.ir_length_s {
        let keep = (l * fs).round() as usize;
        let pre = (config.pre_roll_fraction * keep as f64).round() as usize;
        let fade_out = (keep / 10).max(1);
        for (i, v) in ir.iter_mut().enumerate() {
            let w = if i < keep {
                let from_end = keep - 1 - i;
                if from_end < fade_out {
                    0.5 - 0.5 * (PI * from_end as f64 / fade_out as f64).cos()
                } else {
                    1.0
                }
            } else if i >= n - pre {
                // Negative times: half-Hann fade-in over the pre-roll.
                let from_start = i - (n - pre);
                0.5 - 0.5 * (PI * from_start as f64 / pre as f64).cos()
            } else {
                0.0
            };
            *v *= w;
        }
        h = rfft(&ir, n);
    }
    let (lo, hi) = config.band_hz.unwrap_or((0.0, fs / 2.0));
    let (f_hz, h): (Vec<f64>, Vec<Complex64>) = h
        .into_iter()
        .enumerate()
        .map(|(k, v)| (k as f64 * df, v))
        .filter(|(f, _)| *f >= lo && *f <= hi)
        .unzip();
    Ok(SweepFrf {
        f_hz,
        h,
        impulse_response: ir,
    })
}

/// Blocks of the analytic signal over which a sweep's instantaneous frequency is followed.
pub const LAW_BLOCKS: usize = 256;

/// A sweep's law is told when the better of the two fits follows the instantaneous frequency
/// within this relative RMS deviation.
pub const LAW_FIT_REL: f64 = 0.05;

/// The law, direction and rate of a sine sweep, read off its input.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepLaw {
    /// `true`: frequency linear in time; `false`: exponential (logarithmic sweep).
    pub linear: bool,
    /// The frequency where the sweep starts and where it ends, Hz (start > stop: downwards).
    pub f_start_hz: f64,
    /// Where it ends, Hz.
    pub f_stop_hz: f64,
    /// Its rate: Hz/s for a linear sweep, octaves/s for a logarithmic one (negative downwards).
    pub rate: f64,
}

impl SweepLaw {
    /// The law of the sweep `x` sampled at `sample_rate_hz`: its instantaneous frequency
    /// (the mean phase increment of the analytic signal over [`LAW_BLOCKS`] blocks, over the
    /// blocks with at least 1 % of the loudest block's energy) fitted by least squares as linear
    /// in time and as exponential in time; the better fit, if it follows the frequency within
    /// [`LAW_FIT_REL`] (RMS relative deviation). `None` for a signal that is not a sweep.
    pub fn detect(x: &[f64], sample_rate_hz: f64) -> Option<SweepLaw> {
        let blocks = crate::analytic::block_tones(x, sample_rate_hz, LAW_BLOCKS)?;
        let loudest = blocks.iter().map(|b| b.1).fold(0.0, f64::max);
        let pts: Vec<(f64, f64)> = blocks
            .iter()
            .filter(|b| b.1 >= 0.01 * loudest && b.2 > 0.0)
            .map(|b| (b.0, b.2))
            .collect();
        if pts.len() < LAW_BLOCKS / 4 {
            return None;
        }
        let fit = |g: &dyn Fn(f64) -> f64| {
            let n = pts.len() as f64;
            let (st, sg) = pts
                .iter()
                .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + g(p.1)));
            let (mt, mg) = (st / n, sg / n);
            let (stt, stg) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
                (a + (p.0 - mt).powi(2), b + (p.0 - mt) * (g(p.1) - mg))
            });
            let slope = stg / stt;
            (mg - slope * mt, slope)
        };
        let (a_lin, r_lin) = fit(&|f| f);
        let (a_log, r_log) = fit(&|f: f64| f.ln());
        let dev = |model: &dyn Fn(f64) -> f64| {
            (pts.iter()
                .map(|p| ((p.1 - model(p.0)) / p.1).powi(2))
                .sum::<f64>()
                / pts.len() as f64)
                .sqrt()
        };
        let dev_lin = dev(&|t| a_lin + r_lin * t);
        let dev_log = dev(&|t| (a_log + r_log * t).exp());
        let (t0, t1) = (pts[0].0, pts[pts.len() - 1].0);
        let law = if dev_lin <= dev_log {
            (dev_lin <= LAW_FIT_REL).then_some(SweepLaw {
                linear: true,
                f_start_hz: a_lin + r_lin * t0,
                f_stop_hz: a_lin + r_lin * t1,
                rate: r_lin,
            })
        } else {
            (dev_log <= LAW_FIT_REL).then(|| SweepLaw {
                linear: false,
                f_start_hz: (a_log + r_log * t0).exp(),
                f_stop_hz: (a_log + r_log * t1).exp(),
                rate: r_log / std::f64::consts::LN_2,
            })
        };
        law.filter(|l| l.f_start_hz > 0.0 && l.f_stop_hz > 0.0 && l.rate != 0.0)
    }

    /// The sweep's rate where it passes `f_hz`, Hz/s (positive).
    pub fn rate_hz_per_s_at(&self, f_hz: f64) -> f64 {
        if self.linear {
            self.rate.abs()
        } else {
            self.rate.abs() * std::f64::consts::LN_2 * f_hz
        }
    }

    /// The fastest rate at which the sweep still spends one time constant `1/(2πζf)` of a mode
    /// at `f_hz` with damping ratio `zeta` inside its half-power band `2ζf`, Hz/s:
    /// `4π ζ² f²` ([`SweepLaw::too_fast_for`]).
    pub fn max_rate_hz_per_s(f_hz: f64, zeta: f64) -> f64 {
        4.0 * PI * zeta * zeta * f_hz * f_hz
    }

    /// `Some(max rate, Hz/s)` when the sweep crosses the mode's half-power band in less than
    /// one of its time constants: its response never builds up to the steady state there,
    /// and the energy the sweep leaves in the band is small (the FRF's error there is large).
    pub fn too_fast_for(&self, f_hz: f64, zeta: f64) -> Option<f64> {
        let max = Self::max_rate_hz_per_s(f_hz, zeta);
        (self.rate_hz_per_s_at(f_hz) > max).then_some(max)
    }

    /// A [`crate::Warning::SweepTooFast`] when the sweep is too fast for the mode at `f_hz` with
    /// damping ratio `zeta`.
    pub fn check(&self, f_hz: f64, zeta: f64) -> Option<crate::Warning> {
        let max = self.too_fast_for(f_hz, zeta)?;
        Some(crate::Warning::SweepTooFast {
            f_hz,
            zeta,
            rate_hz_per_s: self.rate_hz_per_s_at(f_hz),
            max_rate_hz_per_s: max,
            max_rate_own: self.in_own_unit(max, f_hz),
            unit: self.unit(),
        })
    }

    /// The rate in the sweep's own unit (Hz/s or octaves/s) that equals `hz_per_s` at `f_hz`.
    pub fn in_own_unit(&self, hz_per_s: f64, f_hz: f64) -> f64 {
        if self.linear {
            hz_per_s
        } else {
            hz_per_s / (std::f64::consts::LN_2 * f_hz)
        }
    }

    /// The unit of [`SweepLaw::rate`].
    pub fn unit(&self) -> &'static str {
        if self.linear { "Hz/s" } else { "octaves/s" }
    }
}

/// Raw impulse-response lengths within which a sweep run's decay is searched: the kept length
/// is at most this fraction of the zero-padded deconvolution (the rest gives the noise).
pub const MAX_IR_FRACTION: f64 = 0.25;

/// The impulse response is kept until its smoothed energy stays below this many times the
/// noise floor, and then for as long again (the fade-out and a margin for the decay's tail).
pub const IR_FLOOR_FACTOR: f64 = 4.0;

/// The shortest impulse response kept, samples.
pub const MIN_IR_SAMPLES: usize = 256;

/// The FRFs of a sweep run from its whole record: the deconvolution of [`sweep_frf`] with the
/// impulse response kept only as long as it stands above the noise, on the grid that length
/// gives, with the random error measured from the noise of the same deconvolution.
///
/// 1. `H_raw = Y·conj(X)/(|X|² + λ max|X|²)` over the zero-padded records (`N ≥ 2L`), tapered
///    outside `band_hz`, and `h_raw = IFFT(H_raw)`.
/// 2. **Noise floor**: the median of `h_raw²` over the lags `[L/4, L/2)` (L the record
///    length), past any decay kept, where the noise of most of the record still overlaps.
/// 3. **Kept length K**: the last lag below L/4 at which `h_raw²`, smoothed over 1 % of L/4,
///    is above [`IR_FLOOR_FACTOR`] × the floor (over every output), doubled, a power of two,
///    at least [`MIN_IR_SAMPLES`] and at most L/4. The response is kept over `[−K/4, 3K/4)`
///    with half-Hann fades (its last tenth and the pre-roll) and transformed with K points: the
///    lines are `fs/K` apart.
/// 4. **Random error** from the residual `e = y − h_K ∗ x` (the output less what the kept
///    response predicts: noise, distortion and anything the window cut). At the fine lines
///    the error of `H_raw` is `E/X`; the noise of the record (L samples) fills about L lags of
///    `h_raw` near the response, with a variance per lag of `mean|E|²/|X|² / L` over the K-grid
///    line's cell, so `σ²(f) = (Σw²/L) · mean_cell |E|²/|X|² · L/(L − K)` (the last factor for
///    the K values fitted); `rel_err = σ/(√2 |H|)` (the standard deviation of |H| for complex
///    Gaussian noise of variance σ²), and the coherence is `|H|²/(|H|² + σ²)`.
///
/// For a linear system the deconvolution is exact whatever the sweep's rate or law: a sweep
/// that is too fast for a mode costs signal-to-noise ratio (less energy in its band), not bias.
pub fn sweep_run_frfs(
    x: &[f64],
    ys: &[&[f64]],
    sample_rate_hz: f64,
    band_hz: (f64, f64),
) -> Result<Vec<FrfEstimate>, Error> {
    let fs = sample_rate_hz;
    if x.len() < 4 * MIN_IR_SAMPLES {
        return Err(Error::TooShort {
            what: "a sweep run's deconvolution",
            needed: 4 * MIN_IR_SAMPLES,
            got: x.len(),
        });
    }
    Error::check_outputs(x, ys)?;
    let n = (2 * x.len()).next_power_of_two();
    let xs = rfft(x, n);
    let max_x2 = xs.iter().map(|c| c.norm_sqr()).fold(0.0, f64::max);
    let lambda = SweepFrfConfig::default().regularization * max_x2;
    let df = fs / n as f64;
    let raw: Vec<Vec<f64>> = ys
        .iter()
        .map(|y| {
            let yk = rfft(y, n);
            let mut h: Vec<Complex64> = xs
                .iter()
                .zip(&yk)
                .enumerate()
                .map(|(k, (xk, yk))| {
                    let d = xk.norm_sqr() + lambda;
                    let v = if d > 0.0 {
                        yk * xk.conj() / d
                    } else {
                        0.0.into()
                    };
                    v * band_taper(k as f64 * df, band_hz.0, band_hz.1)
                })
                .collect();
            h[0].im = 0.0;
            let last = h.len() - 1;
            h[last].im = 0.0;
            irfft(h, n)
        })
        .collect();
    let l = x.len();
    // The noise floor from positive lags [L/4, L/2): past any decay kept (K ≤ L/4), where the
    // noise of most of the record still overlaps the lag.
    let (quiet_lo, quiet_hi) = (l / 4, l / 2);
    let limit = ((MAX_IR_FRACTION * l as f64) as usize).max(MIN_IR_SAMPLES);
    let smooth = (limit / 100).max(1);
    let mut decay = 0usize;
    for h in &raw {
        let mut quiet: Vec<f64> = h[quiet_lo..quiet_hi].iter().map(|v| v * v).collect();
        let floor = crate::statistics::median(&mut quiet);
        let energy: Vec<f64> = h[..limit].iter().map(|v| v * v).collect();
        let mut run = 0.0;
        for (i, e) in energy.iter().enumerate() {
            run += e;
            if i >= smooth {
                run -= energy[i - smooth];
            }
            if run / smooth.min(i + 1) as f64 > IR_FLOOR_FACTOR * floor {
                decay = decay.max(i + 1);
            }
        }
    }
    let mut k = (2 * decay).max(MIN_IR_SAMPLES).next_power_of_two();
    while k > MIN_IR_SAMPLES && k > limit {
        k /= 2;
    }
    let window = ir_window(k);
    let pre = k / 4;
    let sw2: f64 = window.iter().map(|w| w * w).sum();
    let line_df = fs / k as f64;
    let lines: Vec<usize> = (0..=k / 2)
        .filter(|&j| {
            let f = j as f64 * line_df;
            f > 0.0 && f >= band_hz.0 && f <= band_hz.1
        })
        .collect();
    Ok(raw
        .iter()
        .zip(ys)
        .map(|(h, y)| {
            // The kept response on N points (pre-roll wrapped to the end) and on K points.
            let mut long = vec![0.0; n];
            let mut short = vec![0.0; k];
            for (j, w) in window.iter().enumerate() {
                let (t_long, t_short) = if j < k - pre { (j, j) } else { (n - k + j, j) };
                long[t_long] = w * h[t_long];
                short[t_short] = w * h[t_long];
            }
            let hk = rfft(&short, k);
            // The residual: the output less the kept response's prediction, on the fine grid
            // relative to the input: |E|²/|X|², averaged over each K-grid line's cell.
            let h_fine = rfft(&long, n);
            let pred = irfft(h_fine.iter().zip(&xs).map(|(a, b)| a * b).collect(), n);
            let e: Vec<f64> = y.iter().zip(&pred).map(|(a, b)| a - b).collect();
            let es = rfft(&e, n);
            let ratio: Vec<f64> = es
                .iter()
                .zip(&xs)
                .map(|(e, x)| e.norm_sqr() / (x.norm_sqr() + lambda))
                .collect();
            let unbias = l as f64 / (l - k.min(l - 1)) as f64;
            let noise: Vec<f64> = (0..=k / 2)
                .map(|j| {
                    let f = j as f64 * line_df;
                    let lo = ((f - 0.5 * line_df) / df).ceil().max(0.0) as usize;
                    let hi = (((f + 0.5 * line_df) / df).floor() as usize).min(ratio.len() - 1);
                    let cell = &ratio[lo.min(hi)..=hi];
                    let mean = cell.iter().sum::<f64>() / cell.len() as f64;
                    sw2 / l as f64 * mean * unbias
                })
                .collect();
            sweep_estimate(&lines, line_df, &hk, &noise, k)
        })
        .collect())
}

/// The window of [`sweep_run_frfs`] on K points: 1 over `[0, K − K/4)` but for a half-Hann
/// fade over its last tenth, then the pre-roll `[−K/4, 0)` with a half-Hann fade-in.
fn ir_window(k: usize) -> Vec<f64> {
    let pre = k / 4;
    let keep = k - pre;
    let fade = (keep / 10).max(1);
    (0..k)
        .map(|j| {
            if j < keep {
                let from_end = keep - 1 - j;
                if from_end < fade {
                    0.5 - 0.5 * (PI * from_end as f64 / fade as f64).cos()
                } else {
                    1.0
                }
            } else {
                let from_start = j - keep;
                0.5 - 0.5 * (PI * from_start as f64 / pre as f64).cos()
            }
        })
        .collect()
}

/// One output's [`FrfEstimate`] at `lines` of the K-point grid.
fn sweep_estimate(
    lines: &[usize],
    line_df: f64,
    h: &[Complex64],
    noise: &[f64],
    k: usize,
) -> FrfEstimate {
    let f_hz: Vec<f64> = lines.iter().map(|&j| j as f64 * line_df).collect();
    let hs: Vec<Complex64> = lines.iter().map(|&j| h[j]).collect();
    let s2: Vec<f64> = lines.iter().map(|&j| noise[j]).collect();
    let rel_err: Vec<f64> = hs
        .iter()
        .zip(&s2)
        .map(|(h, s)| {
            let a = h.norm();
            if a > 0.0 {
                s.sqrt() / (std::f64::consts::SQRT_2 * a)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let coherence: Vec<f64> = hs
        .iter()
        .zip(&s2)
        .map(|(h, s)| {
            let p = h.norm_sqr();
            if p + s > 0.0 { p / (p + s) } else { 0.0 }
        })
        .collect();
    FrfEstimate {
        sxx: vec![1.0; f_hz.len()],
        syy: hs.iter().zip(&s2).map(|(h, s)| h.norm_sqr() + s).collect(),
        sxy: hs.clone(),
        h2: hs.clone(),
        h1: hs,
        coherence,
        phase_std_rad: rel_err.clone(),
        rel_err,
        averaged: None,
        n_averages: 1,
        n_eff: 1.0,
        method: Method::Sweep { ir_samples: k },
        f_hz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{AnalysisConfig, Overlap};
    use crate::excitation::{LogSweep, generate};
    use crate::spectra::estimate;

    /// Bilinear-transformed 2nd-order low-pass resonance: coefficients and exact response.
    struct Biquad {
        b: [f64; 3],
        a: [f64; 3],
    }

    impl Biquad {
        fn resonance(f_n: f64, zeta: f64, fs: f64) -> Biquad {
            let w = 2.0 * PI * f_n;
            let k = 2.0 * fs;
            let a0 = k * k + 2.0 * zeta * w * k + w * w;
            Biquad {
                b: [w * w / a0, 2.0 * w * w / a0, w * w / a0],
                a: [
                    1.0,
                    (2.0 * w * w - 2.0 * k * k) / a0,
                    (k * k - 2.0 * zeta * w * k + w * w) / a0,
                ],
            }
        }

        fn filter(&self, x: &[f64]) -> Vec<f64> {
            let mut y = vec![0.0; x.len()];
            for i in 0..x.len() {
                let xm = |d: usize| if i >= d { x[i - d] } else { 0.0 };
                let ym = |d: usize, y: &[f64]| if i >= d { y[i - d] } else { 0.0 };
                y[i] = self.b[0] * x[i] + self.b[1] * xm(1) + self.b[2] * xm(2)
                    - self.a[1] * ym(1, &y)
                    - self.a[2] * ym(2, &y);
            }
            y
        }

        fn response(&self, f: f64, fs: f64) -> Complex64 {
            let z1 = Complex64::from_polar(1.0, -2.0 * PI * f / fs);
            let z2 = z1 * z1;
            (self.b[0] + self.b[1] * z1 + self.b[2] * z2)
                / (self.a[0] + self.a[1] * z1 + self.a[2] * z2)
        }
    }

    fn sweep() -> LogSweep {
        LogSweep {
            f_start_hz: 20.0,
            f_stop_hz: 2000.0,
            duration_s: 4.0,
            sample_rate_hz: 8000.0,
            amplitude: 1.0,
            fade_in_s: 0.05,
            fade_out_s: 0.02,
            silence_s: 0.5,
        }
    }

    fn worst_error(est: &SweepFrf, filt: &Biquad, fs: f64, lo: f64, hi: f64) -> f64 {
        est.f_hz
            .iter()
            .zip(&est.h)
            .filter(|(f, _)| **f >= lo && **f <= hi)
            .map(|(f, h)| {
                let t = filt.response(*f, fs);
                (h - t).norm() / t.norm()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn deconvolution_reproduces_an_analytic_resonance() {
        let s = sweep();
        let fs = s.sample_rate_hz;
        let x = generate(&s).unwrap();
        let filt = Biquad::resonance(200.0, 0.05, fs);
        let y = filt.filter(&x);
        let est = sweep_frf(
            &x,
            &y,
            &SweepFrfConfig {
                sample_rate_hz: fs,
                ..SweepFrfConfig::default()
            },
        )
        .unwrap();
        let err = worst_error(&est, &filt, fs, 30.0, 1900.0);
        eprintln!("sweep deconvolution, linear: worst relative error {err:.2e}");
        assert!(err < 1e-6, "{err}");
    }

    #[test]
    fn ir_window_removes_harmonic_distortion() {
        let s = sweep();
        let fs = s.sample_rate_hz;
        let x = generate(&s).unwrap();
        let filt = Biquad::resonance(200.0, 0.05, fs);
        let lin = filt.filter(&x);
        // A static quadratic nonlinearity after the linear system.
        let y: Vec<f64> = lin.iter().map(|v| v + 0.1 * v * v).collect();
        assert!(s.harmonic_advance_s(2) > 0.6);
        let base = SweepFrfConfig {
            sample_rate_hz: fs,
            band_hz: Some((20.0, 2000.0)),
            ..SweepFrfConfig::default()
        };
        let raw = sweep_frf(&x, &y, &base).unwrap();
        let windowed = sweep_frf(
            &x,
            &y,
            &SweepFrfConfig {
                ir_length_s: Some(0.4),
                ..base
            },
        )
        .unwrap();
        let e_raw = worst_error(&raw, &filt, fs, 40.0, 1000.0);
        let e_win = worst_error(&windowed, &filt, fs, 40.0, 1000.0);
        eprintln!("sweep with distortion: raw {e_raw:.2e}, IR-windowed {e_win:.2e}");
        assert!(
            e_raw > 0.05,
            "distortion visible without the window: {e_raw}"
        );
        assert!(e_win < 2e-3, "distortion removed by the window: {e_win}");
    }

    #[test]
    fn welch_h1_over_the_sweep_is_close() {
        let s = sweep();
        let fs = s.sample_rate_hz;
        let x = generate(&s).unwrap();
        let filt = Biquad::resonance(200.0, 0.05, fs);
        let y = filt.filter(&x);
        let cfg = AnalysisConfig {
            segment_len: 8192,
            overlap: Overlap::Fraction(0.5),
            sample_rate_hz: fs,
            ..AnalysisConfig::default()
        };
        let frf = estimate(&cfg, &x, &[&y]).unwrap().frf(0).unwrap();
        for (f, h) in frf.f_hz.iter().zip(&frf.h1) {
            if (50.0..=1500.0).contains(f) {
                let t = filt.response(*f, fs);
                assert!((h - t).norm() / t.norm() < 0.05, "{f} Hz");
            }
        }
    }

    /// Two lightly damped modes (ζ = 0.5 % at 20 and 45 Hz, 256 Hz sampling) as two bilinear
    /// resonances in parallel, their exact response, and 60 dB SNR output noise (seeded).
    fn two_modes(x: &[f64], seed: u64) -> (Vec<f64>, impl Fn(f64) -> Complex64) {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let fs = 256.0;
        let (a, b) = (
            Biquad::resonance(20.0, 0.005, fs),
            Biquad::resonance(45.0, 0.005, fs),
        );
        let (ya, yb) = (a.filter(x), b.filter(x));
        let clean: Vec<f64> = ya.iter().zip(&yb).map(|(p, q)| p + 0.5 * q).collect();
        let rms = (clean.iter().map(|v| v * v).sum::<f64>() / clean.len() as f64).sqrt();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let y = clean
            .iter()
            .map(|v| {
                let e: f64 = StandardNormal.sample(&mut rng);
                v + 1e-3 * rms * e
            })
            .collect();
        (y, move |f: f64| a.response(f, fs) + 0.5 * b.response(f, fs))
    }

    /// The largest relative error of `frf` over the lines within the half-power band of each
    /// mode (|f − f_r| ≤ ζ f_r).
    fn error_at_resonances(frf: &FrfEstimate, truth: &dyn Fn(f64) -> Complex64) -> f64 {
        let mut worst = 0.0f64;
        let mut seen = 0;
        for (f, h) in frf.f_hz.iter().zip(&frf.h1) {
            if [20.0f64, 45.0]
                .iter()
                .any(|fr| (f - fr).abs() <= 0.005 * fr)
            {
                let t = truth(*f);
                worst = worst.max((h - t).norm() / t.norm());
                seen += 1;
            }
        }
        assert!(seen >= 4, "{seen} lines at the resonances");
        worst
    }

    /// The claimed accuracy at the resonances of ζ = 0.5 % modes.
    const RESONANCE_TOL: f64 = 0.01;

    #[test]
    fn a_linear_sweep_run_gives_the_frf_at_lightly_damped_resonances() {
        // 5 → 80 Hz at 0.375 Hz/s over 200 s, then 30 s of ring-out.
        let fs = 256.0;
        let (f0, rate, t_sweep) = (5.0, 0.375, 200.0);
        let x: Vec<f64> = (0..((t_sweep + 30.0) * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                if t < t_sweep {
                    (2.0 * PI * (f0 * t + 0.5 * rate * t * t)).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let (y, truth) = two_modes(&x, 1);
        let frfs = sweep_run_frfs(&x, &[&y], fs, (5.0, 80.0)).unwrap();
        let err = error_at_resonances(&frfs[0], &truth);
        eprintln!(
            "linear sweep: {} lines {} Hz apart, worst error at the resonances {err:.2e}",
            frfs[0].f_hz.len(),
            frfs[0].line_spacing_hz()
        );
        assert!(err < RESONANCE_TOL, "{err}");
        assert!(matches!(frfs[0].method, Method::Sweep { .. }));
    }

    #[test]
    fn a_logarithmic_sweep_run_gives_the_frf_and_a_calibrated_error() {
        let s = LogSweep {
            f_start_hz: 5.0,
            f_stop_hz: 80.0,
            duration_s: 200.0,
            sample_rate_hz: 256.0,
            amplitude: 1.0,
            fade_in_s: 0.5,
            fade_out_s: 0.2,
            silence_s: 30.0,
        };
        let x = generate(&s).unwrap();
        let mut inside = 0usize;
        let mut total = 0usize;
        for seed in 0..4 {
            let (y, truth) = two_modes(&x, 10 + seed);
            let frfs = sweep_run_frfs(&x, &[&y], 256.0, (5.0, 80.0)).unwrap();
            let frf = &frfs[0];
            let err = error_at_resonances(frf, &truth);
            assert!(err < RESONANCE_TOL, "seed {seed}: {err}");
            // The error bars: |H| within ±1σ of the truth at about 68 % of the lines.
            for ((f, h), e) in frf.f_hz.iter().zip(&frf.h1).zip(&frf.rel_err) {
                if (6.0..78.0).contains(f) {
                    let t = truth(*f).norm();
                    total += 1;
                    inside += usize::from((h.norm() - t).abs() <= e * h.norm());
                }
            }
        }
        let share = inside as f64 / total as f64;
        eprintln!("log sweep: |H| within 1σ at {share:.3} of {total} lines");
        assert!((0.6..0.76).contains(&share), "{share}");
    }

    #[test]
    fn the_law_rate_and_direction_are_read_off_the_input() {
        let fs = 256.0;
        // Down from 80 to 5 Hz at 0.375 Hz/s.
        let down: Vec<f64> = (0..(200.0 * fs) as usize)
            .map(|i| {
                let t = i as f64 / fs;
                (2.0 * PI * (80.0 * t - 0.5 * 0.375 * t * t)).sin()
            })
            .collect();
        let l = SweepLaw::detect(&down, fs).unwrap();
        assert!(l.linear && l.f_start_hz > l.f_stop_hz, "{l:?}");
        assert!((l.rate + 0.375).abs() < 0.005, "{l:?}");
        assert!(
            (l.f_start_hz - 80.0).abs() < 1.5 && (l.f_stop_hz - 5.0).abs() < 1.5,
            "{l:?}"
        );
        // Up from 5 to 80 Hz in 200 s, exponentially: 4 octaves in 200 s.
        let s = LogSweep {
            f_start_hz: 5.0,
            f_stop_hz: 80.0,
            duration_s: 200.0,
            sample_rate_hz: fs,
            amplitude: 1.0,
            fade_in_s: 0.5,
            fade_out_s: 0.2,
            silence_s: 0.0,
        };
        let l = SweepLaw::detect(&generate(&s).unwrap(), fs).unwrap();
        assert!(!l.linear, "{l:?}");
        assert!((l.rate - 0.02).abs() < 0.0005, "{l:?}");
        // Noise is no sweep.
        assert_eq!(
            SweepLaw::detect(&crate::testutil::random_signal(50_000, 3), fs),
            None
        );
    }

    #[test]
    fn a_sweep_too_fast_for_a_mode_is_told_with_the_rate_that_would_do() {
        let linear = SweepLaw {
            linear: true,
            f_start_hz: 5.0,
            f_stop_hz: 80.0,
            rate: 0.375,
        };
        // ζ = 0.5 % at 20 Hz: one time constant in the 0.2 Hz band needs at most
        // 4π·0.005²·20² = 0.126 Hz/s; at 45 Hz, 0.636 Hz/s.
        let max = linear.too_fast_for(20.0, 0.005).unwrap();
        assert!((max - 4.0 * PI * 0.005f64.powi(2) * 400.0).abs() < 1e-12);
        assert_eq!(linear.too_fast_for(45.0, 0.005), None);
        // A logarithmic sweep at 0.02 octaves/s passes 20 Hz at 0.277 Hz/s.
        let log = SweepLaw {
            linear: false,
            rate: 0.02,
            ..linear
        };
        assert!((log.rate_hz_per_s_at(20.0) - 0.02 * std::f64::consts::LN_2 * 20.0).abs() < 1e-12);
        assert!(log.too_fast_for(20.0, 0.005).is_some());
        let w = linear.check(20.0, 0.005).unwrap();
        assert_eq!(w.code(), "sweep-too-fast");
        assert!(w.to_string().contains("0.1257 Hz/s"), "{w}");
        assert!(linear.check(45.0, 0.005).is_none());
        assert!((log.in_own_unit(max, 20.0) - max / (std::f64::consts::LN_2 * 20.0)).abs() < 1e-12);
    }
}
