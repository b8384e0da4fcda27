//! Nonlinear distortion measured at the detection lines of a sparse periodic excitation.
//!
//! A multisine that leaves lines of its band unexcited ([`crate::ExcitationGrid`]) measures
//! how far the structure is from linear with one realisation (the robust method of Pintelon &
//! Schoukens, *System Identification: a Frequency Domain Approach*, 2nd ed., §3.7 and §4.3
//! [PS]). A linear system answers only at the excited lines; a nonlinear one also puts
//! power at the others: odd-order terms (a cubic spring) at odd harmonics, even-order terms (a
//! quadratic one, a clearance that is not symmetric) at even harmonics. Under an odd multisine
//! (every excited line odd) the unexcited odd lines show the odd distortion and the even lines
//! the even distortion; the excited lines hold, besides the best linear approximation (BLA)
//! that the FRF estimates, about the same level of distortion as their unexcited neighbours.
//!
//! Per output channel and line, with M periods of spectra Y_m, the mean Ȳ and the variance of
//! that mean from the period-to-period spread, σ² = Σ_m |Y_m − Ȳ|² / (M (M − 1)) =
//! (S_yy − |Ȳ|²)/(M − 1). At a detection line E|Ȳ|² = D + σ², D the distortion power. Over
//! the `L` lines of a class the estimate is `D̂ = mean|Ȳ|² − mean σ²`, stated in dB relative to
//! the mean output power at the excited lines (the FRF level), beside the noise `mean σ²` on
//! the same scale. Without distortion the ratio `R = mean|Ȳ|² / mean σ²` follows Fisher's F
//! with `(2L, 2L(M − 1))` degrees of freedom (each line's Ȳ is complex Gaussian, its σ² a
//! χ² of 2(M − 1) degrees over as many): the distortion **exceeds the noise** when `D̂` is above
//! the noise (R > 2), R is above the F quantile at [`DISTORTION_FALSE_ALARM`] and `D̂` is above
//! [`DISTORTION_FLOOR_DB`].

use statrs::distribution::{ContinuousCDF, FisherSnedecor};

use crate::excited::ExcitationGrid;
use crate::spectra::CrossSpectra;
use crate::warning::Warning;

/// Probability that noise alone makes a class of detection lines of one channel exceed the
/// significance threshold of [`NonlinearDistortion`].
pub const DISTORTION_FALSE_ALARM: f64 = 1e-3;

/// A distortion this many dB below the output at the excited lines is not reported as
/// exceeding the noise whatever its ratio: it lies below the dynamic range of any measurement
/// chain (a 24-bit converter gives about 120 dB in practice), and in noise-free simulated data
/// it is rounding.
pub const DISTORTION_FLOOR_DB: f64 = -120.0;

/// What a line of a sparse grid's band is.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, strum::Display,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum LineClass {
    /// Excited by the input.
    Excited,
    /// An unexcited odd harmonic of an odd grid: odd-order distortion.
    Odd,
    /// An even harmonic of an odd grid: even-order distortion.
    Even,
    /// An unexcited line of a grid that is not odd: distortion of any order.
    Unexcited,
}

/// The distortion of one output channel at one class of detection lines (also the entries of
/// `summary.json`'s `runs[].distortion.channels[].levels`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DetectionLevel {
    /// The class of lines (never [`LineClass::Excited`]).
    pub class: LineClass,
    /// Lines of the class.
    pub n_lines: usize,
    /// The distortion power `D̂` over the output power at the excited lines, dB; `None` when
    /// the lines hold no more than their noise.
    pub distortion_db: Option<f64>,
    /// The noise `mean σ²` over the output power at the excited lines, dB.
    pub noise_db: f64,
    /// `R = mean|Ȳ|² / mean σ²`.
    pub ratio: f64,
    /// The distortion is above the noise (R > 2) by more than noise alone could make it.
    pub exceeds_noise: bool,
    /// The line of the class with the most power, Hz: where the distortion is strongest.
    pub peak_hz: f64,
    /// Its power over the output power at the excited lines, dB.
    pub peak_db: f64,
}

/// The distortion of one output channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelDistortion {
    /// The output channel.
    pub channel: String,
    /// Mean |Ȳ|² over the excited lines (the spectra's units).
    pub output_power: f64,
    /// The noise at the excited lines (mean σ²) over `output_power`, dB.
    pub noise_db: f64,
    /// One entry per class of detection lines present.
    pub levels: Vec<DetectionLevel>,
    /// |Ȳ|² at each line of [`NonlinearDistortion::f_hz`].
    pub power: Vec<f64>,
    /// σ² at each line.
    pub noise: Vec<f64>,
}

/// The nonlinear distortion of a run with a sparse periodic excitation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NonlinearDistortion {
    /// The lines of the band, excited and detection, Hz.
    pub f_hz: Vec<f64>,
    /// The class of each line.
    pub class: Vec<LineClass>,
    /// Periods averaged.
    pub n_periods: usize,
    /// Per output channel, in the spectra's order.
    pub channels: Vec<ChannelDistortion>,
}

impl NonlinearDistortion {
    /// The distortion of every output of the period-locked `spectra` (named `outputs`) at the
    /// detection lines of `grid`; `None` for a full grid or without mean spectra.
    pub fn of(
        spectra: &CrossSpectra,
        grid: &ExcitationGrid,
        outputs: &[String],
    ) -> Option<NonlinearDistortion> {
        let mean = spectra.mean_spectra.as_ref()?;
        let m = spectra.n_averages;
        if !grid.is_sparse() || m < 2 || mean.len() != outputs.len() + 1 {
            return None;
        }
        let mut lines: Vec<(usize, LineClass)> = grid
            .excited
            .iter()
            .map(|&k| (k, LineClass::Excited))
            .chain(grid.detection.iter().map(|&k| {
                let class = match (grid.odd, k % 2 == 1) {
                    (false, _) => LineClass::Unexcited,
                    (true, true) => LineClass::Odd,
                    (true, false) => LineClass::Even,
                };
                (k, class)
            }))
            .collect();
        lines.sort_by_key(|&(k, _)| k);
        let class: Vec<LineClass> = lines.iter().map(|&(_, c)| c).collect();
        let f_hz: Vec<f64> = lines.iter().map(|&(k, _)| spectra.f_hz[k]).collect();
        let channels = outputs
            .iter()
            .enumerate()
            .map(|(o, name)| {
                let ybar = &mean[o + 1];
                let syy = &spectra.syy[o];
                let power: Vec<f64> = lines.iter().map(|&(k, _)| ybar[k].norm_sqr()).collect();
                let noise: Vec<f64> = lines
                    .iter()
                    .map(|&(k, _)| ((syy[k] - ybar[k].norm_sqr()) / (m as f64 - 1.0)).max(0.0))
                    .collect();
                channel(name, &f_hz, &class, &power, &noise, m)
            })
            .collect();
        Some(NonlinearDistortion {
            f_hz,
            class,
            n_periods: m,
            channels,
        })
    }

    /// A [`Warning::NonlinearDistortion`] for every channel with a class of detection lines
    /// whose distortion exceeds the noise.
    pub fn warnings(&self) -> Vec<Warning> {
        self.channels
            .iter()
            .filter_map(|c| {
                let above: Vec<&DetectionLevel> =
                    c.levels.iter().filter(|l| l.exceeds_noise).collect();
                (!above.is_empty()).then(|| Warning::NonlinearDistortion {
                    channel: c.channel.clone(),
                    levels: above
                        .iter()
                        .map(|l| (l.class, l.distortion_db.unwrap_or(f64::NEG_INFINITY)))
                        .collect(),
                    noise_db: above
                        .iter()
                        .map(|l| l.noise_db)
                        .fold(f64::INFINITY, f64::min),
                })
            })
            .collect()
    }
}

/// One channel's levels from its per-line power and noise.
fn channel(
    name: &str,
    f_hz: &[f64],
    class: &[LineClass],
    power: &[f64],
    noise: &[f64],
    m: usize,
) -> ChannelDistortion {
    let mean_of = |c: LineClass, v: &[f64]| {
        let (sum, n) = class
            .iter()
            .zip(v)
            .filter(|(k, _)| **k == c)
            .fold((0.0, 0usize), |(s, n), (_, x)| (s + x, n + 1));
        (sum / n.max(1) as f64, n)
    };
    let (output_power, _) = mean_of(LineClass::Excited, power);
    let (excited_noise, _) = mean_of(LineClass::Excited, noise);
    let db = |p: f64| 10.0 * (p / output_power).log10();
    let levels = [LineClass::Odd, LineClass::Even, LineClass::Unexcited]
        .into_iter()
        .filter_map(|c| {
            let (p, n) = mean_of(c, power);
            let (peak, peak_power) = class
                .iter()
                .zip(power)
                .enumerate()
                .filter(|(_, (k, _))| **k == c)
                .map(|(i, (_, &v))| (i, v))
                .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
            let (s2, _) = mean_of(c, noise);
            (n > 0).then(|| {
                let ratio = p / s2;
                let dof = 2.0 * n as f64;
                let threshold = FisherSnedecor::new(dof, dof * (m as f64 - 1.0))
                    .map_or(f64::INFINITY, |f| {
                        f.inverse_cdf(1.0 - DISTORTION_FALSE_ALARM)
                    });
                DetectionLevel {
                    class: c,
                    n_lines: n,
                    distortion_db: (p > s2).then(|| db(p - s2)),
                    noise_db: db(s2),
                    ratio,
                    exceeds_noise: ratio > 2.0
                        && ratio > threshold
                        && p - s2 > output_power * 10f64.powf(DISTORTION_FLOOR_DB / 10.0),
                    peak_hz: f_hz.get(peak).copied().unwrap_or(f64::NAN),
                    peak_db: db(peak_power),
                }
            })
        })
        .collect();
    ChannelDistortion {
        channel: name.to_string(),
        output_power,
        noise_db: db(excited_noise),
        levels,
        power: power.to_vec(),
        noise: noise.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synchronous::{PeriodSpec, SyncConfig, synchronous_estimate};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;

    /// Sample rate, Hz, and samples per period (lines 0.25 Hz apart).
    const FS: f64 = 1024.0;
    const P: usize = 4096;
    /// Periods simulated: the first is dropped as the transient.
    const PERIODS: usize = 5;
    /// The claimed accuracy of the distortion level, dB.
    const LEVEL_TOL_DB: f64 = 2.0;
    const K3: f64 = 1e5;

    /// An odd multisine on the odd harmonics 9..=239 (2.25–59.75 Hz), one of every four
    /// successive odd lines left out at random, random phases: (lines, phases).
    fn odd_multisine(seed: u64) -> (Vec<usize>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let odd: Vec<usize> = (9..=239).step_by(2).collect();
        let mut lines = Vec::new();
        for group in odd.chunks(4) {
            let skip = rng.random_range(0..group.len());
            lines.extend(
                group
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != skip)
                    .map(|(_, &k)| k),
            );
        }
        let phases = lines
            .iter()
            .map(|_| 2.0 * PI * rng.random::<f64>())
            .collect();
        (lines, phases)
    }

    /// The force of the multisine at time `t` (amplitude `a` per line).
    fn force(t: f64, lines: &[usize], phases: &[f64], a: f64) -> f64 {
        let period_s = P as f64 / FS;
        lines
            .iter()
            .zip(phases)
            .map(|(&k, ph)| a * (2.0 * PI * k as f64 * t / period_s + ph).cos())
            .sum()
    }

    /// The displacement of `x'' + 2ζω₀x' + ω₀²x + k3·x³ = f(t)` (f₀ = 20 Hz, ζ = 0.05) from rest,
    /// by fourth-order Runge–Kutta with 8 steps per sample: (force, displacement) per sample.
    fn duffing(k3: f64, lines: &[usize], phases: &[f64], a: f64) -> (Vec<f64>, Vec<f64>) {
        let w0 = 2.0 * PI * 20.0;
        let (c, k) = (2.0 * 0.05 * w0, w0 * w0);
        let accel =
            |t: f64, x: f64, v: f64| force(t, lines, phases, a) - c * v - k * x - k3 * x.powi(3);
        let h = 1.0 / (8.0 * FS);
        let (mut x, mut v, mut t) = (0.0f64, 0.0f64, 0.0f64);
        let n = P * PERIODS;
        let (mut fs, mut xs) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for _ in 0..n {
            fs.push(force(t, lines, phases, a));
            xs.push(x);
            for _ in 0..8 {
                let (k1x, k1v) = (v, accel(t, x, v));
                let (k2x, k2v) = (
                    v + 0.5 * h * k1v,
                    accel(t + 0.5 * h, x + 0.5 * h * k1x, v + 0.5 * h * k1v),
                );
                let (k3x, k3v) = (
                    v + 0.5 * h * k2v,
                    accel(t + 0.5 * h, x + 0.5 * h * k2x, v + 0.5 * h * k2v),
                );
                let (k4x, k4v) = (v + h * k3v, accel(t + h, x + h * k3x, v + h * k3v));
                x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                t += h;
            }
        }
        (fs, xs)
    }

    /// The distortion of `y` against `f`, with white noise of standard deviation `noise` added
    /// to `y` (seeded).
    fn analyse(f: &[f64], y: &[f64], noise: f64, seed: u64) -> NonlinearDistortion {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let y: Vec<f64> = y
            .iter()
            .map(|v| {
                v + noise * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
            })
            .collect::<Vec<f64>>();
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(P as f64),
            sample_rate_hz: FS,
            ..SyncConfig::default()
        };
        let s = synchronous_estimate(&cfg, f, &[&y]).unwrap();
        let grid = ExcitationGrid::of(&s, (2.0, 60.0)).unwrap();
        NonlinearDistortion::of(&s, &grid, &["x".to_string()]).unwrap()
    }

    fn level(d: &NonlinearDistortion, class: LineClass) -> &DetectionLevel {
        d.channels[0]
            .levels
            .iter()
            .find(|l| l.class == class)
            .unwrap()
    }

    fn rms(y: &[f64]) -> f64 {
        (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt()
    }

    #[test]
    fn a_cubic_spring_shows_at_the_odd_detection_lines_at_its_true_level() {
        let (lines, phases) = odd_multisine(7);
        // A cubic spring force about 0.3 % of the linear one at the response's RMS, which the
        // resonance (Q = 10) raises to a distortion of about -40 dB.
        let (f, x) = duffing(K3, &lines, &phases, 20.0);
        let truth = analyse(&f, &x, 0.0, 0);
        let true_odd = level(&truth, LineClass::Odd).distortion_db.unwrap();
        let true_even = level(&truth, LineClass::Even).distortion_db;
        eprintln!(
            "noise-free: odd {true_odd:.1} dB, even {true_even:?} dB, rms {:.3e}",
            rms(&x)
        );
        assert!((-60.0..-15.0).contains(&true_odd), "{true_odd}");
        // With noise 10 dB or so below the distortion at the detection lines.
        let noisy = analyse(&f, &x, 0.02 * rms(&x), 1);
        let odd = level(&noisy, LineClass::Odd);
        let even = level(&noisy, LineClass::Even);
        eprintln!("noisy: odd {odd:?}\n even {even:?}");
        let got = odd.distortion_db.unwrap();
        assert!(
            (got - true_odd).abs() <= LEVEL_TOL_DB,
            "{got:.2} vs {true_odd:.2} dB"
        );
        assert!(odd.exceeds_noise && odd.noise_db < got);
        // A cubic term has no even-order distortion: the even lines hold noise alone.
        assert!(!even.exceeds_noise, "{even:?}");
        let warnings = noisy.warnings();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(warnings[0].code(), "nonlinear-distortion");
    }

    #[test]
    fn a_linear_system_gives_no_distortion_above_the_noise() {
        let (lines, phases) = odd_multisine(8);
        let (f, x) = duffing(0.0, &lines, &phases, 20.0);
        for seed in 0..5 {
            let d = analyse(&f, &x, 0.02 * rms(&x), seed);
            for l in &d.channels[0].levels {
                assert!(!l.exceeds_noise, "seed {seed}: {l:?}");
                assert!((0.5..2.0).contains(&l.ratio), "seed {seed}: {l:?}");
            }
            assert!(d.warnings().is_empty());
        }
    }
}
