//! Impact (hammer) runs: the hits found in the record, checked one by one, windowed and
//! averaged into FRFs.
//!
//! 1. **Hits.** A hit starts where |force| first reaches [`HIT_THRESHOLD`] of the record's
//!    largest |force| after at least [`HIT_GAP_S`] below it. Each hit's record runs from a
//!    pre-trigger before its start to the next hit's pre-trigger (the last to the end of the
//!    file); all hits get the shortest such length, so their spectra share one grid. The
//!    pre-trigger is 1 % of that length, at most what the first hit leaves before it.
//! 2. **Checks per hit** (those of a hammer user, as sdypy-FRF's `is_data_ok`): a **double hit**
//!    (|force| back above [`DOUBLE_HIT_FRACTION`] of the hit's peak after the pulse) and an
//!    **overload** (the peak flat over [`CLIP_RUN`] samples or more, within 0.1 %: the
//!    amplifier or converter clipped) drop the hit with a warning that names it; force before
//!    the trigger above 5 % of the peak and a response that has not decayed by the end of the
//!    record (its last 5 % above 10 % of its peak, in RMS) are warnings.
//! 3. **Windows.** The force is kept over the pulse (until it last exceeds 5 % of its peak) and
//!    as long again, then faded out over that length by a half cosine (the force window); the
//!    response and the force are multiplied by the exponential window `w(t) = exp(−t/τ)` from
//!    the hit's start, with τ such that `w` is [`EXP_WINDOW_END`] at the record's end.
//! 4. **FRF.** The hits are aligned at their starts, so their spectra are averaged like the
//!    periods of a periodic run: `H = Ȳ/X̄`, with the random error from the hit-to-hit spread
//!    ([`crate::AveragedFrf`]); at least two good hits are needed.
//! 5. **Damping.** The exponential window turns a pole `−σ ± iω_d` into `−(σ + 1/τ) ± iω_d`:
//!    a mode measured at `(f', ζ')` has `σ = ζ'·2πf' − 1/τ`, `ω_d = 2πf'·√(1 − ζ'²)`, and the
//!    true `f = √(σ² + ω_d²)/2π`, `ζ = σ/(2πf)` ([`ExponentialWindow::remove`]).

use num_complex::Complex64;

use crate::error::Error;
use crate::fft::rfft;
use crate::recognise::{HIT_GAP_S, HIT_THRESHOLD};
use crate::spectra::{CrossSpectra, Method};
use crate::warning::Warning;

/// A second force peak above this fraction of the hit's own peak, after the pulse, is a double
/// hit.
pub const DOUBLE_HIT_FRACTION: f64 = 0.1;

/// A force peak flat (within 0.1 %) over at least this many samples is an overload.
pub const CLIP_RUN: usize = 3;

/// The exponential window's value at the end of a hit's record.
pub const EXP_WINDOW_END: f64 = 0.01;

/// The exponential window `exp(−t/τ)` of an impact run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExponentialWindow {
    /// Its time constant τ, s.
    pub tau_s: f64,
}

impl ExponentialWindow {
    /// Its decay rate σ = 1/τ, 1/s: a signal seen through the window has the spectrum
    /// X(ω − iσ), so a model gives the FRF measured through it at the complex angular frequency
    /// ω − iσ.
    pub fn decay_per_s(&self) -> f64 {
        1.0 / self.tau_s
    }

    /// The damping ratio the window adds to a lightly damped mode at `f_hz`: σ/(2πf). A mode
    /// measured through the window with no more than this is no decay of the structure
    /// ([`ExponentialWindow::remove`] gives it ζ ≤ 0).
    pub fn zeta_added(&self, f_hz: f64) -> f64 {
        self.decay_per_s() / (2.0 * std::f64::consts::PI * f_hz)
    }

    /// The natural frequency and damping ratio of a mode measured at `f_hz`, `zeta` through
    /// the window, with the window's damping removed (module docs, item 5).
    pub fn remove(&self, f_hz: f64, zeta: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI * f_hz;
        let sigma = zeta * w - 1.0 / self.tau_s;
        let wd2 = w * w * (1.0 - zeta * zeta);
        let wn = (sigma * sigma + wd2).sqrt();
        (wn / (2.0 * std::f64::consts::PI), sigma / wn)
    }
}

/// What a hit is found to be.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case", tag = "check")]
pub enum HitCheck {
    /// Used in the average.
    Good,
    /// The force comes back above [`DOUBLE_HIT_FRACTION`] of the peak after the pulse, at
    /// this time after the hit's start, s.
    DoubleHit {
        /// Time of the second peak after the hit's start, s.
        after_s: f64,
    },
    /// The force peak is flat over this many samples.
    Overload {
        /// Samples within 0.1 % of the peak.
        samples: usize,
    },
}

/// One hit (also the entries of `summary.json`'s `runs[].hits`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hit {
    /// 1-based, in time order.
    pub index: usize,
    /// Its start (the first sample at [`HIT_THRESHOLD`] of the largest force), s.
    pub t_s: f64,
    /// The largest |force| of the hit.
    pub peak: f64,
    /// Whether it is used.
    #[serde(flatten)]
    pub check: HitCheck,
}

/// The spectra of an impact run and what its hits were found to be.
#[derive(Debug, Clone)]
pub struct ImpactEstimate {
    /// The averaged spectra of the good hits (mean spectra included).
    pub spectra: CrossSpectra,
    /// Every hit.
    pub hits: Vec<Hit>,
    /// The exponential window.
    pub window: ExponentialWindow,
}

/// Finds, checks, windows and averages the hits of `x` (the force) with the responses `ys`
/// (module docs).
pub fn impact_estimate(
    x: &[f64],
    ys: &[&[f64]],
    sample_rate_hz: f64,
) -> Result<ImpactEstimate, Error> {
    let fs = sample_rate_hz;
    Error::check_outputs(x, ys)?;
    let starts = hit_starts(x, fs);
    if starts.is_empty() {
        return Err(Error::invalid(
            "input",
            "at least one hit (a force pulse)",
            "a constant force",
        ));
    }
    let next = |i: usize| starts.get(i + 1).copied().unwrap_or(x.len());
    let span = (0..starts.len())
        .map(|i| next(i) - starts[i])
        .min()
        .unwrap_or(0);
    let pre = (span / 100).min(starts[0]);
    let len = span;
    if len < 64 {
        return Err(Error::TooShort {
            what: "an impact hit's record",
            needed: 64,
            got: len,
        });
    }
    let tau_s = (len - pre) as f64 / fs / (1.0 / EXP_WINDOW_END).ln();
    let window = ExponentialWindow { tau_s };
    let exp: Vec<f64> = (0..len)
        .map(|j| {
            if j < pre {
                1.0
            } else {
                (-((j - pre) as f64) / fs / tau_s).exp()
            }
        })
        .collect();
    let mut hits = Vec::new();
    let mut warnings = Vec::new();
    let (mut xs, mut yss): (Vec<Vec<Complex64>>, Vec<Vec<Vec<Complex64>>>) =
        (Vec::new(), vec![Vec::new(); ys.len()]);
    for (i, &s) in starts.iter().enumerate() {
        let from = s - pre;
        let f = &x[from..from + len];
        let peak = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // The pulse: from the trigger to where |force| last exceeds 5 % of the peak before
        // falling below it for good... the first fall below 5 % after the peak.
        let at_peak = pre + f[pre..].iter().position(|v| v.abs() == peak).unwrap_or(0);
        let pulse_end = at_peak
            + f[at_peak..]
                .iter()
                .position(|v| v.abs() < 0.05 * peak)
                .unwrap_or(len - at_peak);
        let width = (pulse_end - pre).max(1);
        let keep = (pulse_end + width).min(len);
        let fade_end = (keep + width).min(len);
        let flat = f[pre..pulse_end.max(pre + 1)]
            .iter()
            .filter(|v| v.abs() >= 0.999 * peak)
            .count();
        let second = f[fade_end..]
            .iter()
            .position(|v| v.abs() >= DOUBLE_HIT_FRACTION * peak)
            .map(|j| (fade_end + j - pre) as f64 / fs);
        let check = if flat >= CLIP_RUN {
            HitCheck::Overload { samples: flat }
        } else if let Some(after_s) = second {
            HitCheck::DoubleHit { after_s }
        } else {
            HitCheck::Good
        };
        let index = i + 1;
        let t_s = s as f64 / fs;
        match check {
            HitCheck::Good => {}
            HitCheck::DoubleHit { after_s } => warnings.push(Warning::HitDropped {
                hit: index,
                t_s,
                reason: format!("a double hit ({after_s:.4} s after its start)"),
            }),
            HitCheck::Overload { samples } => warnings.push(Warning::HitDropped {
                hit: index,
                t_s,
                reason: format!(
                    "an overload (its force peak is flat over {samples} samples: clipped)"
                ),
            }),
        }
        // The pre-trigger up to one pulse width before the trigger (the pulse's own rising
        // edge lies within that width).
        let quiet = pre.saturating_sub(width);
        let before = f[..quiet].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if before > 0.05 * peak {
            warnings.push(Warning::HitPretrigger {
                hit: index,
                t_s,
                ratio: before / peak,
            });
        }
        hits.push(Hit {
            index,
            t_s,
            peak,
            check,
        });
        if check != HitCheck::Good {
            continue;
        }
        let windowed_force: Vec<f64> = f
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let force_window = if j < keep {
                    1.0
                } else if j < fade_end {
                    0.5 + 0.5 * (std::f64::consts::PI * (j - keep) as f64 / width as f64).cos()
                } else {
                    0.0
                };
                v * force_window * exp[j]
            })
            .collect();
        xs.push(rfft(&windowed_force, len));
        // The output whose response is least decayed at the record's end, if any is not.
        let mut undecayed: Option<(usize, f64)> = None;
        for (o, y) in ys.iter().enumerate() {
            let r = &y[from..from + len];
            let rms = |s: &[f64]| (s.iter().map(|v| v * v).sum::<f64>() / s.len() as f64).sqrt();
            let tail = rms(&r[len - len / 20..]);
            let top = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if tail > 0.1 * top && undecayed.is_none_or(|(_, worst)| tail / top > worst) {
                undecayed = Some((o, tail / top));
            }
            let windowed: Vec<f64> = r.iter().zip(&exp).map(|(v, w)| v * w).collect();
            yss[o].push(rfft(&windowed, len));
        }
        if let Some((output, ratio)) = undecayed {
            warnings.push(Warning::HitNotDecayed {
                hit: index,
                t_s,
                output,
                ratio,
            });
        }
    }
    let m = xs.len();
    if m < 2 {
        return Err(Error::invalid(
            "hits",
            "at least two good hits (the random error comes from their spread)",
            format!("{m} good of {}", hits.len()),
        ));
    }
    let nb = len / 2 + 1;
    let mean = |s: &[Vec<Complex64>]| -> Vec<Complex64> {
        (0..nb)
            .map(|k| s.iter().map(|v| v[k]).sum::<Complex64>() / m as f64)
            .collect()
    };
    let sxx: Vec<f64> = (0..nb)
        .map(|k| xs.iter().map(|v| v[k].norm_sqr()).sum::<f64>() / m as f64)
        .collect();
    let syy: Vec<Vec<f64>> = yss
        .iter()
        .map(|s| {
            (0..nb)
                .map(|k| s.iter().map(|v| v[k].norm_sqr()).sum::<f64>() / m as f64)
                .collect()
        })
        .collect();
    let sxy: Vec<Vec<Complex64>> = yss
        .iter()
        .map(|s| {
            (0..nb)
                .map(|k| {
                    xs.iter()
                        .zip(s)
                        .map(|(a, b)| a[k].conj() * b[k])
                        .sum::<Complex64>()
                        / m as f64
                })
                .collect()
        })
        .collect();
    let mut mean_spectra = vec![mean(&xs)];
    mean_spectra.extend(yss.iter().map(|s| mean(s)));
    Ok(ImpactEstimate {
        spectra: CrossSpectra {
            f_hz: (0..nb).map(|k| k as f64 * fs / len as f64).collect(),
            sxx,
            syy,
            sxy,
            n_averages: m,
            n_eff: m as f64,
            mean_spectra: Some(mean_spectra),
            scaling: crate::Scaling::Spectrum,
            averaging: crate::Averaging::Mean,
            method: Method::Impact {
                record_samples: len,
                tau_s,
            },
            warnings,
        },
        hits,
        window,
    })
}

/// Lines on each side over which [`pool_errors`] pools the noise of an impact FRF.
pub const POOL_HALF_WIDTH: usize = 4;

/// Pools the random error of an averaged impact FRF over `2·POOL_HALF_WIDTH + 1` neighbouring
/// lines: with few hits the variance at one line has few degrees of freedom (2(M − 1) for M
/// hits), and a line whose spread happens to be small would get a large weight in a fit. The
/// noise variance `(ε·|H|)²` varies slowly with frequency, so its mean over the neighbours has
/// about that many times the degrees of freedom; the error at the line is that over `|H|`.
pub fn pool_errors(frf: &mut crate::FrfEstimate) {
    let Some(a) = frf.averaged.as_mut() else {
        return;
    };
    let var: Vec<f64> = a
        .rel_err
        .iter()
        .zip(&a.h)
        .map(|(e, h)| (e * h.norm()).powi(2))
        .collect();
    let n = var.len();
    for k in 0..n {
        let (lo, hi) = (
            k.saturating_sub(POOL_HALF_WIDTH),
            (k + POOL_HALF_WIDTH + 1).min(n),
        );
        let near: Vec<f64> = var[lo..hi]
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let h = a.h[k].norm();
        if !near.is_empty() && h > 0.0 {
            a.rel_err[k] = (near.iter().sum::<f64>() / near.len() as f64).sqrt() / h;
        }
    }
}

/// The starts of the hits: where |x| first reaches [`HIT_THRESHOLD`] of its largest value
/// after at least [`HIT_GAP_S`] below it.
pub(crate) fn hit_starts(x: &[f64], fs: f64) -> Vec<usize> {
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak <= 0.0 {
        return Vec::new();
    }
    let gap = (HIT_GAP_S * fs).ceil() as usize;
    let mut starts = Vec::new();
    let mut last: Option<usize> = None;
    for (i, v) in x.iter().enumerate() {
        if v.abs() >= HIT_THRESHOLD * peak {
            if last.is_none_or(|l| i > l + gap) {
                starts.push(i);
            }
            last = Some(i);
        }
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn removing_the_window_undoes_its_shift_of_the_pole() {
        // A pole −σ ± iω_d seen through exp(−t/τ) is −(σ + 1/τ) ± iω_d.
        let (f, zeta, tau) = (60.0, 0.004, 0.4);
        let wn = 2.0 * PI * f;
        let (sigma, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
        let s2 = sigma + 1.0 / tau;
        let wn2 = (s2 * s2 + wd * wd).sqrt();
        let (f_seen, zeta_seen) = (wn2 / (2.0 * PI), s2 / wn2);
        assert!(
            zeta_seen > 2.0 * zeta,
            "the window more than doubles ζ here"
        );
        let (f_back, zeta_back) = ExponentialWindow { tau_s: tau }.remove(f_seen, zeta_seen);
        assert!((f_back - f).abs() < 1e-9 * f, "{f_back}");
        assert!((zeta_back - zeta).abs() < 1e-12, "{zeta_back}");
    }

    #[test]
    fn a_pole_with_no_more_damping_than_the_window_has_none_left() {
        let w = ExponentialWindow { tau_s: 0.25 };
        let f = 5028.0;
        let added = w.zeta_added(f);
        assert!((added - 4.0 / (2.0 * PI * f)).abs() < 1e-15);
        assert!(w.remove(f, added).1.abs() < 1e-9 * added);
        assert!(w.remove(f, 0.9 * added).1 < 0.0);
        assert!(w.remove(f, 1.1 * added).1 > 0.0);
    }

    #[test]
    fn hits_are_found_checked_and_averaged() {
        // Three 3-ms half-sine hits 1 s apart at 2048 Hz on one 50 Hz mode; the second hit
        // bounces back.
        let fs = 2048.0;
        let mut x = vec![0.0; 3 * 2048];
        for (h, bounce) in [(0, false), (1, true), (2, false)] {
            let at = 20 + h * 2048;
            for j in 0..6 {
                let v = 50.0 * (PI * j as f64 / 6.0).sin();
                x[at + j] += v;
                if bounce {
                    x[at + 30 + j] += 0.3 * v;
                }
            }
        }
        let y: Vec<f64> = (0..x.len())
            .map(|n| {
                (0..=n.min(400))
                    .map(|k| {
                        let t = k as f64 / fs;
                        x[n - k] * (-0.01 * 2.0 * PI * 50.0 * t).exp() * (2.0 * PI * 50.0 * t).sin()
                    })
                    .sum()
            })
            .collect();
        let est = impact_estimate(&x, &[&y], fs).unwrap();
        assert_eq!(est.hits.len(), 3);
        assert_eq!(est.hits[0].check, HitCheck::Good);
        assert!(
            matches!(est.hits[1].check, HitCheck::DoubleHit { .. }),
            "{:?}",
            est.hits
        );
        assert_eq!(est.spectra.n_averages, 2);
        assert_eq!(est.spectra.warnings.len(), 1);
        assert_eq!(est.spectra.warnings[0].code(), "hit-dropped");
        // One good hit is not enough.
        let one = impact_estimate(&x[..2 * 2048], &[&y[..2 * 2048]], fs);
        assert!(one.is_err());
    }

    /// The response of a mode at `f` Hz with damping `zeta` to the force `x` (a second-order
    /// recursion whose impulse response is the mode's, sampled).
    fn mode_response(x: &[f64], f: f64, zeta: f64, fs: f64) -> Vec<f64> {
        let w = 2.0 * PI * f / fs;
        let r = (-zeta * w).exp();
        let (a1, a2) = (2.0 * r * (w * (1.0 - zeta * zeta).sqrt()).cos(), -r * r);
        let mut y = vec![0.0; x.len()];
        for n in 1..x.len() {
            y[n] = a1 * y[n - 1] + if n > 1 { a2 * y[n - 2] } else { 0.0 } + x[n - 1];
        }
        y
    }

    #[test]
    fn a_response_still_ringing_at_the_end_of_its_record_is_named() {
        // Four clean hits 1 s apart; output 1 rings down within the record, output 2 (a mode
        // with a 10 s time constant) does not.
        let fs = 2048.0;
        let mut x = vec![0.0; 4 * 2048];
        for h in 0..4 {
            for j in 0..6 {
                x[20 + h * 2048 + j] += 50.0 * (PI * j as f64 / 6.0).sin();
            }
        }
        let quick = mode_response(&x, 50.0, 0.02, fs);
        let ringing = mode_response(&x, 80.0, 0.0002, fs);
        let not_decayed = |est: &ImpactEstimate| -> Vec<(usize, usize, f64)> {
            est.spectra
                .warnings
                .iter()
                .filter_map(|w| match w {
                    Warning::HitNotDecayed {
                        hit, output, ratio, ..
                    } => Some((*hit, *output, *ratio)),
                    _ => None,
                })
                .collect()
        };
        let clean = impact_estimate(&x, &[&quick], fs).unwrap();
        assert!(
            not_decayed(&clean).is_empty(),
            "{:?}",
            clean.spectra.warnings
        );
        let est = impact_estimate(&x, &[&quick, &ringing], fs).unwrap();
        let found = not_decayed(&est);
        assert_eq!(
            found.len(),
            est.hits.len(),
            "one warning per hit: {found:?}"
        );
        for (hit, output, ratio) in found {
            assert_eq!(output, 1, "hit {hit}: the second output rings");
            assert!(ratio > 0.1 && ratio < 1.0, "hit {hit}: ratio {ratio}");
        }
        let message = est
            .spectra
            .warnings
            .iter()
            .find(|w| w.code() == "hit-not-decayed")
            .unwrap()
            .to_string();
        assert!(message.contains("output 2"), "{message}");
    }
}
