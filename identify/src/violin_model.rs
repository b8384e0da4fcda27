//! Violin coupling for the violin modes found in measured FRFs, so that a refit of the chain
//! can describe them (docs/physics.md, "Strings and violin modes").
//!
//! A chain fitted without violin coupling reports each link's *effective* damping: below a violin
//! mode the coupling term ε·2iζₙωₙω/(ωₙ² − ω² + 2iζₙωₙω) ≈ iω·(2εζₙ/ωₙ) is a viscous loss of
//! the wire, which the link's damping ratio absorbs (on the three-mass fixture, +0.02 to +0.06 %
//! of ζ: several standard deviations). With the coupling in the model the damping ratio is the
//! link's own.
//!
//! # Rules
//! - **Wires.** Every link with at least one matched violin mode ([`ViolinReport::matches`]) gets
//!   a coupling; the other links keep none.
//! - **Orders.** Orders 1…N of its predicted series ([`LinkPrediction::violin_hz`]), with N the
//!   highest order that is detected or predicted at or below
//!   [`ViolinModelConfig::band_hi_hz`]. A detected order starts at its measured frequency and
//!   damping and both are freed. An order that was not detected (its peak below the noise) still
//!   loses energy below its frequency: it is kept at the predicted frequency scaled by the wire's
//!   measured/predicted ratio, with the mean measured damping ζ̄ of the wire (of all wires when
//!   the wire has none; [`ViolinModelConfig::default_damping`] when nothing was measured), both
//!   held. A trailing undetected order is dropped when the data decide it is absent
//!   ([`ViolinModelConfig::decisive_chi2`]). When none was dropped, the series is not seen to end
//!   in the band and its predicted orders above the band (the caller predicts them up to where
//!   it wants them held) are held too, at the expected damping pⱼ·ζ̄ of a series that stops after
//!   any of them with equal probability ([`above_band_presence`]).
//! - **What the held orders leave on σ.** Their damping ratios are held, not known:
//!   [`WireViolin::consider_params`] gives the refit their spread (an undetected order in the
//!   band: ± the scatter of the measured violin damping ratios, with fewer than three of them
//!   ± [`ViolinModelConfig::default_damping_spread`]; the orders above the band: the covariance of
//!   the stopping prior, [`above_band_covariance`]), which enters each fitted σ as its
//!   systematic part (docs/physics.md, "Strings and violin modes").
//! - **Coupling start.** One ε per wire (shared by its orders), started at the value of a scan
//!   over a geometric grid in [`ViolinModelConfig::coupling_range`] that minimises the weighted
//!   complex-log misfit of the fitted chain on the lines within
//!   [`ViolinModelConfig::window_rel`] of the wire's detected orders. The refit frees it.

use crate::chain::{ChainModel, LinkPrediction};
use crate::fit::{ConsiderParam, FitData, FitResultOf};
use crate::model::Model;
use crate::violin::{ViolinCoupling, ViolinMode};
use crate::violin_match::ViolinReport;
use num_complex::Complex64;

/// Settings of [`violin_couplings`].
#[derive(Debug, Clone, PartialEq)]
pub struct ViolinModelConfig {
    /// Highest analysed frequency, Hz: undetected orders above it are left out.
    pub band_hi_hz: f64,
    /// ζₙ of an undetected order when no violin damping was measured at all.
    pub default_damping: f64,
    /// Relative standard deviation of an undetected order's ζₙ when fewer than three violin
    /// damping ratios were measured (with three or more, their scatter).
    pub default_damping_spread: f64,
    /// Range of the coupling scan (ε).
    pub coupling_range: (f64, f64),
    /// Points of the coupling scan (geometric).
    pub coupling_points: usize,
    /// Relative half-width of the window around a detected order used by the scan.
    pub window_rel: f64,
    /// χ² by which the FRFs with and without an undetected order must differ (module docs,
    /// "Orders") for the data to decide whether it is there.
    pub decisive_chi2: f64,
}

impl Default for ViolinModelConfig {
    fn default() -> Self {
        Self {
            band_hi_hz: f64::INFINITY,
            default_damping: 1e-3,
            default_damping_spread: 0.5,
            coupling_range: (1e-4, 0.5),
            coupling_points: 36,
            window_rel: 0.03,
            decisive_chi2: 16.0,
        }
    }
}

/// The violin coupling of one wire for a refit.
#[derive(Debug, Clone, PartialEq)]
pub struct WireViolin {
    /// The link.
    pub link: String,
    /// Its coupling: modes are orders 1, 2, … in turn.
    pub coupling: ViolinCoupling,
    /// Whether each order was detected (and is freed by [`WireViolin::free_params`]).
    pub detected: Vec<bool>,
    /// Of the orders, how many (the last ones) lie above the band.
    pub above_band: usize,
    /// The damping ratio of an undetected order: the mean of the measured ones.
    pub damping_mean: f64,
    /// Its standard deviation: the scatter of the measured ones.
    pub damping_std: f64,
}

/// P(order j of J above the band is there) when the series stops after K ∈ {0, …, J} of them
/// with equal probability: P(K ≥ j) = (J + 1 − j)/(J + 1), j = 1…J.
pub fn above_band_presence(j: usize, count: usize) -> f64 {
    (count + 1 - j) as f64 / (count + 1) as f64
}

/// Covariance of the effective damping ratios νⱼ = zⱼζⱼ of `count` orders above the band:
/// zⱼ = [K ≥ j] (K uniform on 0…J, [`above_band_presence`]), ζⱼ independent with `mean` and
/// `std`: Cov(νᵢ, νⱼ) = p_max(i,j)·(mean² + δᵢⱼ·std²) − pᵢ·pⱼ·mean².
pub fn above_band_covariance(count: usize, mean: f64, std: f64) -> nalgebra::DMatrix<f64> {
    let p = |j: usize| above_band_presence(j, count);
    nalgebra::DMatrix::from_fn(count, count, |a, b| {
        let (i, j) = (a + 1, b + 1);
        let diag = if i == j { std * std } else { 0.0 };
        p(i.max(j)) * (mean * mean + diag) - p(i) * p(j) * mean * mean
    })
}

impl WireViolin {
    /// Model parameters a refit frees: the coupling, and the frequency and damping ratio of every
    /// detected order.
    pub fn free_params(&self) -> Vec<String> {
        let mut out = vec![format!("violin.{}.coupling", self.link)];
        for (n, _) in self.detected.iter().enumerate().filter(|(_, d)| **d) {
            out.push(format!("violin.{}.{}.frequency", self.link, n + 1));
            out.push(format!("violin.{}.{}.damping_ratio", self.link, n + 1));
        }
        out
    }

    /// The damping ratios the refit holds but knows only to a standard deviation (module docs,
    /// "Orders"): those of the undetected orders inside the band, each independently to
    /// ±[`WireViolin::damping_std`], and those of the orders above it jointly, from the prior that
    /// the series stops after 0…J of them with equal probability.
    pub fn consider_params(&self) -> Vec<ConsiderParam> {
        let name = |n: usize| format!("violin.{}.{}.damping_ratio", self.link, n + 1);
        let first_above = self.detected.len() - self.above_band;
        let mut out: Vec<ConsiderParam> = self.detected[..first_above]
            .iter()
            .enumerate()
            .filter(|(_, d)| !**d)
            .map(|(n, _)| ConsiderParam::single(name(n), self.damping_std))
            .collect();
        if self.above_band > 0 {
            let targets: Vec<String> = (first_above..self.detected.len()).map(name).collect();
            let cov = above_band_covariance(self.above_band, self.damping_mean, self.damping_std);
            out.extend(ConsiderParam::factor(&targets, &cov));
        }
        out
    }

    /// The frequencies of the orders that were (`detected = true`) or were not detected, Hz.
    pub fn orders_hz(&self, detected: bool) -> Vec<f64> {
        self.coupling
            .modes
            .iter()
            .zip(&self.detected)
            .filter(|(_, d)| **d == detected)
            .map(|(m, _)| m.frequency_hz)
            .collect()
    }
}

/// Violin couplings for the matched violin modes of `report` (module docs, "Rules"), with each
/// wire's coupling started by a scan against `data` (in the model's quantity) on `fitted`, the
/// chain fitted without violin coupling.
pub fn violin_couplings(
    fitted: &ChainModel,
    report: &ViolinReport,
    link_pred: &[LinkPrediction],
    data: &FitData,
    cfg: &ViolinModelConfig,
) -> FitResultOf<Vec<WireViolin>> {
    let measured: Vec<f64> = report.matches.iter().filter_map(|m| m.zeta_meas).collect();
    let all_zeta = DampingPrior::of(&measured, cfg);
    // The wires are independent: each is scanned on its own thread, and the results are taken
    // in the links' order (the first error in that order is returned).
    use rayon::prelude::*;
    let wires: Vec<FitResultOf<Option<WireViolin>>> = link_pred
        .par_iter()
        .map(|pred| wire_coupling(fitted, report, pred, data, cfg, all_zeta))
        .collect();
    let mut out = Vec::new();
    for wire in wires {
        out.extend(wire?);
    }
    Ok(out)
}

/// The violin coupling of the wire `pred` ([`violin_couplings`]), `None` when none of its
/// orders was matched; `all_zeta` is the damping for orders without a measured one.
fn wire_coupling(
    fitted: &ChainModel,
    report: &ViolinReport,
    pred: &LinkPrediction,
    data: &FitData,
    cfg: &ViolinModelConfig,
    all_zeta: DampingPrior,
) -> FitResultOf<Option<WireViolin>> {
    // The most significant match per order.
    let mut best: Vec<Option<&crate::violin_match::ViolinMatch>> = vec![None; pred.violin_hz.len()];
    for m in report.matches.iter().filter(|m| m.link == pred.name) {
        if let Some(slot) = best.get_mut(m.order.wrapping_sub(1))
            && slot.is_none_or(|b| b.significance < m.significance)
        {
            *slot = Some(m);
        }
    }
    let Some(last_detected) = best.iter().rposition(Option::is_some) else {
        return Ok(None);
    };
    let in_band = pred
        .violin_hz
        .iter()
        .rposition(|&f| f <= cfg.band_hi_hz)
        .unwrap_or(0);
    let orders = last_detected.max(in_band) + 1;
    let detected: Vec<&crate::violin_match::ViolinMatch> = best.iter().flatten().copied().collect();
    let ratio = detected
        .iter()
        .map(|m| m.f_meas_hz / m.f_pred_hz)
        .sum::<f64>()
        / detected.len() as f64;
    let wire_zeta: Vec<f64> = detected.iter().filter_map(|m| m.zeta_meas).collect();
    let zeta = mean(&wire_zeta).unwrap_or(all_zeta.mean);
    let modes = (0..orders)
        .map(|n| match best[n] {
            Some(m) => ViolinMode {
                frequency_hz: m.f_meas_hz,
                damping_ratio: m.zeta_meas.unwrap_or(zeta),
            },
            None => ViolinMode {
                frequency_hz: pred.violin_hz[n] * ratio,
                damping_ratio: zeta,
            },
        })
        .collect();
    let mut wire = WireViolin {
        link: pred.name.clone(),
        coupling: ViolinCoupling {
            coupling: cfg.coupling_range.0,
            modes,
        },
        detected: best[..orders].iter().map(Option::is_some).collect(),
        above_band: 0,
        damping_mean: zeta,
        damping_std: all_zeta.std,
    };
    wire.coupling.coupling = scan_coupling(fitted, &wire, data, cfg)?;
    // A trailing undetected order is dropped when the data can tell (D ≥ decisive) and
    // prefer its absence (Δ > 0).
    let mut ends_in_band = false;
    while wire.detected.last() == Some(&false) {
        let n = wire.detected.len() - 1;
        let (d, delta) = order_evidence(fitted, &wire, n, data, cfg)?;
        if d < cfg.decisive_chi2 || delta <= 0.0 {
            break;
        }
        wire.detected.pop();
        wire.coupling.modes.pop();
        ends_in_band = true;
    }
    // A series not seen to end in the band goes on above it (module docs, "Orders").
    if !ends_in_band {
        let above = &pred.violin_hz[orders.min(pred.violin_hz.len())..];
        for (j, &f) in above.iter().enumerate() {
            wire.coupling.modes.push(ViolinMode {
                frequency_hz: f * ratio,
                damping_ratio: above_band_presence(j + 1, above.len()) * zeta,
            });
            wire.detected.push(false);
        }
        wire.above_band = above.len();
    }
    Ok(Some(wire))
}

/// What the measured violin modes say of the damping of those not measured: the population's
/// mean and spread (module docs, "Orders").
#[derive(Debug, Clone, Copy)]
struct DampingPrior {
    mean: f64,
    std: f64,
}

impl DampingPrior {
    fn of(measured: &[f64], cfg: &ViolinModelConfig) -> Self {
        let Some(mean) = mean(measured) else {
            return Self {
                mean: cfg.default_damping,
                std: cfg.default_damping_spread * cfg.default_damping,
            };
        };
        let std = if measured.len() >= MIN_DAMPING_SAMPLE {
            let var = measured.iter().map(|z| (z - mean).powi(2)).sum::<f64>()
                / (measured.len() - 1) as f64;
            var.sqrt()
        } else {
            cfg.default_damping_spread * mean
        };
        Self { mean, std }
    }
}

/// Fewest measured violin damping ratios whose scatter is taken as the spread of the others.
const MIN_DAMPING_SAMPLE: usize = 3;

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Indices of the lines within `rel` (relative) of any of `centres`.
fn window_lines(f_hz: &[f64], centres: &[f64], rel: f64) -> Vec<usize> {
    (0..f_hz.len())
        .filter(|&k| centres.iter().any(|&c| ((f_hz[k] - c) / c).abs() <= rel))
        .collect()
}

/// FRFs of `fitted` with `coupling` on `link`, at `f_hz`.
fn frf_with(
    fitted: &ChainModel,
    link: &str,
    coupling: ViolinCoupling,
    f_hz: &[f64],
) -> FitResultOf<Vec<Vec<Complex64>>> {
    let mut m = fitted.clone();
    m.set_violin(link, coupling)?;
    Ok(m.frf(f_hz)?)
}

/// Σ|ln(a/b)|²/ε² over the channels of `data` and the lines `lines` (a, b: curves on those lines,
/// per model output; `None` takes the measured FRF for b).
fn chi2(
    data: &FitData,
    lines: &[usize],
    a: &[Vec<Complex64>],
    b: Option<&[Vec<Complex64>]>,
) -> f64 {
    let mut sum = 0.0;
    for ch in data.outputs.iter().filter(|c| c.output_index < a.len()) {
        for (j, &k) in lines.iter().enumerate() {
            let e = ch.rel_err[k];
            let (x, y) = (
                a[ch.output_index][j],
                b.map_or(ch.h[k], |b| b[ch.output_index][j]),
            );
            if e.is_finite() && e > 0.0 && x.norm_sqr() > 0.0 && y.norm_sqr() > 0.0 {
                sum += (x / y).ln().norm_sqr() / (e * e);
            }
        }
    }
    sum
}

/// The ε of the grid with the smallest weighted complex-log misfit near the wire's detected
/// orders.
fn scan_coupling(
    fitted: &ChainModel,
    wire: &WireViolin,
    data: &FitData,
    cfg: &ViolinModelConfig,
) -> FitResultOf<f64> {
    let lines = window_lines(&data.f_hz, &wire.orders_hz(true), cfg.window_rel);
    let (lo, hi) = cfg.coupling_range;
    if lines.is_empty() {
        return Ok(lo);
    }
    let f: Vec<f64> = lines.iter().map(|&k| data.f_hz[k]).collect();
    let points = cfg.coupling_points.max(2);
    let mut best = (f64::INFINITY, lo);
    for i in 0..points {
        let coupling = ViolinCoupling {
            coupling: lo * (hi / lo).powf(i as f64 / (points - 1) as f64),
            modes: wire.coupling.modes.clone(),
        };
        let eps = coupling.coupling;
        let h = frf_with(fitted, &wire.link, coupling, &f)?;
        let cost = chi2(data, &lines, &h, None);
        if cost < best.0 {
            best = (cost, eps);
        }
    }
    Ok(best.1)
}

/// What the data say about order `n` (0-based) of `wire`, on the lines within its window:
/// (D, Δ) with D = Σ|ln(H_with/H_without)|²/ε² over channels and lines, the χ² by which the
/// fitted chain with the wire's coupling and the same without that order differ, and
/// Δ = χ²_with − χ²_without of the measured FRF.
fn order_evidence(
    fitted: &ChainModel,
    wire: &WireViolin,
    n: usize,
    data: &FitData,
    cfg: &ViolinModelConfig,
) -> FitResultOf<(f64, f64)> {
    let c = wire.coupling.modes[n].frequency_hz;
    let lines = window_lines(&data.f_hz, &[c], cfg.window_rel);
    if lines.is_empty() {
        return Ok((0.0, 0.0));
    }
    let f: Vec<f64> = lines.iter().map(|&k| data.f_hz[k]).collect();
    let with = frf_with(fitted, &wire.link, wire.coupling.clone(), &f)?;
    let mut less = wire.coupling.clone();
    less.modes.remove(n);
    let without = frf_with(fitted, &wire.link, less, &f)?;
    let d = chi2(data, &lines, &with, Some(&without));
    let delta = chi2(data, &lines, &with, None) - chi2(data, &lines, &without, None);
    Ok((d, delta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::synth::{
        Noise, TRUTH_FACTORS, TRUTH_ZETA, stitched_lines, synthesize, three_mass,
    };
    use crate::fit::{FitChannel, FitConfig, FitResult, fit_model};
    use crate::params::Parameterized;
    use crate::violin_match::{ViolinConfig, match_violin};

    /// Coupling and damping of the truth's violin modes (orders 1 and 2 of every wire).
    const COUPLING: f64 = 0.15;
    const VIOLIN_ZETA: f64 = 2e-3;
    /// Relative half-width of the windows left out of the first fit.
    const GUARD: f64 = 0.03;

    fn subset(data: &FitData, keep: impl Fn(f64) -> bool) -> FitData {
        let idx: Vec<usize> = (0..data.f_hz.len())
            .filter(|&k| keep(data.f_hz[k]))
            .collect();
        let pick = |v: &[f64]| idx.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        FitData {
            f_hz: pick(&data.f_hz),
            window_decay_per_s: idx
                .iter()
                .filter_map(|&k| data.window_decay_per_s.get(k).copied())
                .collect(),
            outputs: data
                .outputs
                .iter()
                .map(|c| FitChannel {
                    output_index: c.output_index,
                    h: idx.iter().map(|&k| c.h[k]).collect(),
                    rel_err: pick(&c.rel_err),
                    coherence: pick(&c.coherence),
                    ..Default::default()
                })
                .collect(),
        }
    }

    fn zeta_pulls(fit: &FitResult) -> Vec<f64> {
        ["wire1", "wires2", "wire3"]
            .iter()
            .zip(TRUTH_ZETA)
            .map(|(l, t)| {
                let p = fit.param(&format!("{l}.damping_ratio")).unwrap();
                (p.value - t) / p.std
            })
            .collect()
    }

    /// The three-mass truth with violin orders 1 and 2 on every wire, synthesised with a low
    /// noise floor (so that every violin peak stands out: the cylinder's response at 754 Hz is
    /// ~1e-6 of the static one); the chain fitted without coupling outside the guard windows of
    /// the predicted orders `pred`, and the violin modes found in the data.
    struct Scenario {
        nominal: ChainModel,
        data: FitData,
        measured: Vec<crate::fit::MeasuredMode>,
        violin_hz: Vec<f64>,
        first: FitResult,
        wires: Vec<WireViolin>,
    }

    impl Scenario {
        fn new(pred: impl Fn(&ChainModel) -> Vec<LinkPrediction>) -> Self {
            let truth = three_mass(TRUTH_FACTORS, TRUTH_ZETA)
                .with_predicted_violin(2, COUPLING, VIOLIN_ZETA)
                .unwrap();
            let nominal = three_mass([1.0; 3], [0.01; 3]);
            let pred = pred(&nominal);
            let noise = Noise {
                floor: 1e-9,
                ..Noise::snr40()
            };
            let data = synthesize(&truth, &stitched_lines(), noise, 11);
            let violin_hz: Vec<f64> = pred.iter().flat_map(|l| l.violin_hz.clone()).collect();
            let measured = crate::violin_match::tests::modes_of(&truth);
            let outside = subset(&data, |f| {
                violin_hz.iter().all(|&v| ((f - v) / v).abs() > GUARD)
            });
            let first = fit_model(&nominal, &outside, &measured, &FitConfig::default()).unwrap();
            let report =
                match_violin(first.model.as_ref(), &data, &pred, &ViolinConfig::default()).unwrap();
            let mut fitted = nominal.clone();
            for p in &first.params {
                for t in &p.targets {
                    fitted.set(t, first.model.get(t).unwrap()).unwrap();
                }
            }
            let cfg = ViolinModelConfig {
                band_hi_hz: BAND_TOP,
                ..Default::default()
            };
            let wires = violin_couplings(&fitted, &report, &pred, &data, &cfg).unwrap();
            Self {
                nominal,
                data,
                measured,
                violin_hz,
                first,
                wires,
            }
        }

        /// The refit with every wire's coupling, its free parameters and (with `consider`) its
        /// held damping ratios, on the lines of the held orders' windows and outside every
        /// predicted order's.
        fn refit(&self, consider: bool) -> FitResult {
            let mut model = self.nominal.clone();
            let (mut extra, mut held_params) = (Vec::new(), Vec::new());
            for w in &self.wires {
                model.set_violin(&w.link, w.coupling.clone()).unwrap();
                extra.extend(w.free_params());
                if consider {
                    held_params.extend(w.consider_params());
                }
            }
            let held: Vec<f64> = self.wires.iter().flat_map(|w| w.orders_hz(true)).collect();
            let refit_data = subset(&self.data, |f| {
                held.iter().any(|&c| ((f - c) / c).abs() <= GUARD)
                    || self.violin_hz.iter().all(|&v| ((f - v) / v).abs() > GUARD)
            });
            let cfg = FitConfig {
                extra,
                consider: held_params,
                ..Default::default()
            };
            let refit = fit_model(&model, &refit_data, &self.measured, &cfg).unwrap();
            assert!(refit.converged);
            refit
        }
    }

    /// The top of the synthesised band, Hz.
    const BAND_TOP: f64 = 2000.0;

    /// The truth's wires carry violin orders 1 and 2; the model predicts three per wire. The
    /// chain fitted without coupling reports effective damping ratios, biased by many σ; the
    /// couplings of [`violin_couplings`] keep the two orders of every wire, drop wires2's third
    /// (1438 Hz, inside the band, whose predicted peak the data would show), and the refit with
    /// them recovers the truth's own damping ratios and couplings.
    #[test]
    fn refit_with_couplings_recovers_the_intrinsic_damping() {
        let sc = Scenario::new(|nominal| nominal.link_predictions(3).unwrap());
        // The violin loss makes each ζ of the first fit effective: it is off by more than 4σ
        // somewhere (else this test could not fail).
        assert!(
            zeta_pulls(&sc.first).iter().any(|p| p.abs() > 4.0),
            "{:?}",
            zeta_pulls(&sc.first)
        );
        assert_eq!(sc.wires.len(), 3, "{:#?}", sc.wires);
        for w in &sc.wires {
            // The third predicted order of wire1 and wire3 lies above the band: held, not seen.
            let in_band = w.coupling.modes.len() - w.above_band;
            assert_eq!(in_band, 2, "{} orders: {w:#?}", w.link);
            // The scan's grid steps by a factor 1.33; the start is within a step or two.
            let eps = w.coupling.coupling;
            assert!(
                eps > COUPLING / 2.0 && eps < COUPLING * 2.0,
                "{}: ε {eps}",
                w.link
            );
        }
        let refit = sc.refit(false);
        // 4σ: three Gaussian pulls stay inside with probability 0.9998.
        for (l, p) in ["wire1", "wires2", "wire3"].iter().zip(zeta_pulls(&refit)) {
            assert!(p.abs() < 4.0, "{l}: ζ pull {p}");
        }
        for w in &sc.wires {
            let p = refit.param(&format!("violin.{}.coupling", w.link)).unwrap();
            assert!(
                (p.value - COUPLING).abs() < 4.0 * p.std,
                "{}: ε {} ± {}",
                w.link,
                p.value,
                p.std
            );
        }
    }

    /// The prior of the orders above the band against a Monte Carlo of what it says: the series
    /// stops after K ∈ {0, …, J} of them with equal probability, and each present order's ζ is
    /// drawn with the given mean and spread.
    #[test]
    fn above_band_covariance_is_that_of_a_series_stopping_anywhere() {
        use rand::{Rng, SeedableRng};
        use rand_distr::{Distribution, Normal};
        let (count, mean, std) = (4, 2e-3, 5e-4);
        let cov = above_band_covariance(count, mean, std);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let zeta = Normal::new(mean, std).unwrap();
        const DRAWS: usize = 400_000;
        let mut sum = vec![0.0; count];
        let mut sum2 = nalgebra::DMatrix::<f64>::zeros(count, count);
        for _ in 0..DRAWS {
            let k = rng.random_range(0..=count);
            let nu: Vec<f64> = (1..=count)
                .map(|j| if j <= k { zeta.sample(&mut rng) } else { 0.0 })
                .collect();
            for a in 0..count {
                sum[a] += nu[a];
                for b in 0..count {
                    sum2[(a, b)] += nu[a] * nu[b];
                }
            }
        }
        let n = DRAWS as f64;
        // Sampling errors: of a mean, std(ν)/√DRAWS ≤ 1.5e-6; of a covariance entry,
        // √E[ν⁴]/√DRAWS ≤ 7e-9. Five of each.
        const TOL_MEAN: f64 = 7.5e-6;
        const TOL: f64 = 3.5e-8;
        for a in 0..count {
            let m = sum[a] / n;
            assert!(
                (m - above_band_presence(a + 1, count) * mean).abs() < TOL_MEAN,
                "mean of order {}: {m}",
                a + 1
            );
            for b in 0..count {
                let c = sum2[(a, b)] / n - (sum[a] / n) * (sum[b] / n);
                assert!(
                    (c - cov[(a, b)]).abs() < TOL,
                    "cov[{a}, {b}]: Monte Carlo {c}, prior {}",
                    cov[(a, b)]
                );
            }
        }
        // Its factor's directions add up to it.
        let names: Vec<String> = (0..count).map(|j| format!("z{j}")).collect();
        let dirs = ConsiderParam::factor(&names, &cov);
        let mut back = nalgebra::DMatrix::<f64>::zeros(count, count);
        for d in &dirs {
            let v = nalgebra::DVector::from_column_slice(&d.steps);
            back += &v * v.transpose();
        }
        assert!((back - &cov).norm() < 1e-12 * cov.norm());
    }

    /// With every order up to twice the band's top predicted: a wire whose series reaches the
    /// top (wire1, wire3: orders 1 and 2 in the band, seen) gets the orders of the octave above
    /// held at their expected damping; one whose series is seen to end inside the band (wires2:
    /// orders 3 and 4 predicted in the band, absent) gets none. The refit holds them with their
    /// spread as a systematic part of the damping ratios' σ, and still recovers the truth.
    #[test]
    fn orders_above_the_band_are_held_where_the_series_reaches_the_top() {
        let sc =
            Scenario::new(|nominal| nominal.link_predictions_up_to(2.0 * BAND_TOP, 32).unwrap());
        let wire = |name: &str| sc.wires.iter().find(|w| w.link == name).unwrap();
        for (name, above) in [("wire1", 2), ("wires2", 0), ("wire3", 3)] {
            let w = wire(name);
            assert_eq!(w.above_band, above, "{name}: {w:#?}");
            assert_eq!(w.detected.len(), 2 + above, "{name}: {w:#?}");
            for j in 1..=above {
                let m = w.coupling.modes[1 + j];
                assert!(m.frequency_hz > BAND_TOP);
                let expected = above_band_presence(j, above) * w.damping_mean;
                assert!(
                    (m.damping_ratio - expected).abs() < 1e-15,
                    "{name} #{}",
                    2 + j
                );
            }
            // One direction per undetected order in the band, one per order above it.
            let undetected = w.detected[..2].iter().filter(|d| !**d).count();
            assert_eq!(w.consider_params().len(), undetected + above, "{name}");
        }
        let refit = sc.refit(true);
        for (l, p) in ["wire1", "wires2", "wire3"].iter().zip(zeta_pulls(&refit)) {
            assert!(p.abs() < 4.0, "{l}: ζ pull {p}");
        }
        let sys = |l: &str| {
            refit
                .param(&format!("{l}.damping_ratio"))
                .unwrap()
                .std_systematic
        };
        assert!(sys("wire1") > 0.0 && sys("wire3") > 0.0);
    }
}
