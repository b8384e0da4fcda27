//! The refit of a chain with the violin coupling of the violin modes found
//! ([`crate::violin_couplings`] has the rules of which orders enter the model).
//!
//! Its lines are the analysis range less the ±[`super::VIOLIN_GUARD`] windows of the predicted
//! violin orders the model does not hold (wires with no detected violin mode, orders the data
//! showed absent) and of the orders it holds without having seen them (too weak to carry information on
//! their peaks, kept for their loss below). Its result replaces the first fit when it converges;
//! its damping ratios are then the links' own, not their effective damping.

use dsp::Measurement;

use crate::chain::{ChainModel, LinkPrediction};
use crate::fit::{FitConfig, FitResult, FitResultOf, MeasuredMode, fit_model};
use crate::params::Parameterized;
use crate::quantity::ChannelMap;
use crate::violin_match::ViolinReport;
use crate::violin_model::{ViolinModelConfig, WireViolin, violin_couplings};

use super::VIOLIN_GUARD;
use super::fit_data::{near, stitched_fit_data};

/// What the refit starts from.
pub(crate) struct ViolinRefit<'a> {
    /// The nominal chain.
    pub chain: &'a ChainModel,
    /// The first fit (without violin coupling).
    pub first: &'a FitResult,
    /// The violin modes found.
    pub report: &'a ViolinReport,
    /// The predicted violin orders per link.
    pub link_pred: &'a [LinkPrediction],
    /// The analysis range's lines (indices into the stitched grid).
    pub lines: &'a [usize],
    /// The measured modes the fit starts from.
    pub measured: &'a [MeasuredMode],
    /// The first fit's configuration.
    pub cfg: &'a FitConfig,
}

impl ViolinRefit<'_> {
    /// The refit, or `None` when no violin mode was matched, no wire enters the model, or it did
    /// not converge.
    pub(crate) fn run(
        &self,
        measured: &Measurement,
        maps: &[ChannelMap],
    ) -> FitResultOf<Option<FitResult>> {
        if self.report.matches.is_empty() {
            return Ok(None);
        }
        // The chain at the first fit's values, for the coupling scan.
        let mut fitted = self.chain.clone();
        for p in &self.first.params {
            for t in &p.targets {
                fitted.set(t, self.first.model.get(t)?)?;
            }
        }
        let all = stitched_fit_data(measured, maps, self.lines);
        let cfg = ViolinModelConfig {
            band_hi_hz: measured.grid.range_hz().1,
            ..Default::default()
        };
        let wires = violin_couplings(&fitted, self.report, self.link_pred, &all, &cfg)?;
        if wires.is_empty() {
            return Ok(None);
        }
        let mut model = self.chain.clone();
        let mut extra = self.cfg.extra.clone();
        let mut consider = self.cfg.consider.clone();
        for w in &wires {
            model.set_violin(&w.link, w.coupling.clone())?;
            extra.extend(w.free_params());
            consider.extend(w.consider_params());
        }
        let refit_lines = refit_lines(measured.grid.f_hz(), self.lines, self.link_pred, &wires);
        let data = stitched_fit_data(measured, maps, &refit_lines);
        let cfg = FitConfig {
            extra,
            consider,
            ..self.cfg.clone()
        };
        let f = fit_model(&model, &data, self.measured, &cfg)?;
        Ok(f.converged.then_some(f))
    }
}

/// The refit's lines (module docs): inside a held order's window, or outside every guarded
/// order's window.
pub(crate) fn refit_lines(
    f_hz: &[f64],
    lines: &[usize],
    link_pred: &[LinkPrediction],
    wires: &[WireViolin],
) -> Vec<usize> {
    let held: Vec<f64> = wires.iter().flat_map(|w| w.orders_hz(true)).collect();
    let guarded: Vec<f64> = link_pred
        .iter()
        .flat_map(|l| {
            let wire = wires.iter().find(|w| w.link == l.name);
            l.violin_hz
                .iter()
                .enumerate()
                .filter_map(move |(n, &f)| match wire {
                    Some(w) if w.detected.get(n) == Some(&true) => None,
                    Some(w) if n < w.detected.len() => Some(w.coupling.modes[n].frequency_hz),
                    _ => Some(f),
                })
        })
        .collect();
    lines
        .iter()
        .copied()
        .filter(|&k| {
            let f = f_hz[k];
            held.iter().any(|&c| near(f, c, VIOLIN_GUARD))
                || guarded.iter().all(|&c| !near(f, c, VIOLIN_GUARD))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::violin::{ViolinCoupling, ViolinMode};

    #[test]
    fn held_orders_keep_their_windows_and_the_others_are_guarded() {
        let f: Vec<f64> = (0..2000).map(|i| 1.0 * i as f64).collect();
        let lines: Vec<usize> = (1..f.len()).collect();
        let link_pred = vec![
            LinkPrediction {
                name: "a".into(),
                stiffness_n_per_m: 1.0,
                violin_hz: vec![500.0, 1000.0, 1500.0],
                internal_hz: vec![],
            },
            LinkPrediction {
                name: "b".into(),
                stiffness_n_per_m: 1.0,
                violin_hz: vec![700.0],
                internal_hz: vec![],
            },
        ];
        // Wire a: order 1 detected at 490 Hz, order 2 held undetected at 980 Hz, order 3 dropped.
        let mode = |f: f64| ViolinMode {
            frequency_hz: f,
            damping_ratio: 1e-3,
        };
        let wires = vec![WireViolin {
            link: "a".into(),
            coupling: ViolinCoupling {
                coupling: 0.03,
                modes: vec![mode(490.0), mode(980.0)],
            },
            detected: vec![true, false],
            above_band: 0,
            damping_mean: 1e-3,
            damping_std: 5e-4,
        }];
        let kept = refit_lines(&f, &lines, &link_pred, &wires);
        let has = |x: f64| kept.contains(&(x as usize));
        assert!(has(490.0), "a detected order's window is fitted");
        assert!(!has(980.0), "an undetected held order is guarded");
        assert!(!has(1500.0), "an order the model does not hold is guarded");
        assert!(!has(700.0), "a wire without a detected mode is guarded");
        assert!(has(1200.0) && has(100.0));
    }
}
