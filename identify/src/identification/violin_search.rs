//! Narrow peaks the fitted model does not explain, searched band by band, and their summary
//! entries.
//!
//! Each run the stitched FRF is made of is searched on its own lines and band (cut to the
//! analysis range): a band's H1, random error and number of averages belong together, while the
//! stitched curve mixes line spacings and error models. The threshold is
//! [`crate::detection_threshold`] for the averages that band's line errors rest on (a short
//! period-locked run's pooled lines count), its lines × channels and a
//! family-wise false-alarm probability [`VIOLIN_FALSE_ALARM`]. A peak seen by two overlapping
//! bands is kept once, from the band where it is most significant.

use dsp::Measurement;

use crate::chain::LinkPrediction;
use crate::fit::{FitChannel, FitData, FitResult, FitResultOf};
use crate::model::{Model, window_omega};
use crate::quantity::ChannelMap;
use crate::violin_match::{
    UnexplainedPeak, ViolinConfig, ViolinMatch, ViolinReport, detection_threshold, match_violin,
};

use super::{FIT_COHERENCE_MIN, IdentificationWarning, ViolinResult};

/// Family-wise probability that noise alone puts a false narrow peak into one band's violin
/// search (all its lines and channels together); see [`crate::detection_threshold`].
pub const VIOLIN_FALSE_ALARM: f64 = 1e-3;
/// Two detected peaks closer than this, relative, are the same peak (seen by two bands).
pub const VIOLIN_SAME_PEAK: f64 = 0.002;
/// The most unexplained peaks reported, the most significant first.
pub const MAX_UNEXPLAINED: usize = 10;

/// How one band is searched: the threshold on the normalised residual q and the lines whose
/// error says something of the system.
pub(crate) struct BandSearch {
    /// [`detection_threshold`] for the averages the band's line errors rest on
    /// ([`dsp::FrfEstimate::error_averages`]: a short period-locked run's pooled lines count),
    /// its lines × channels and [`VIOLIN_FALSE_ALARM`].
    pub threshold: f64,
    coherence_min: f64,
    error_max: Option<f64>,
}

impl BandSearch {
    /// The search of a band whose first output's estimate is `first`, over `n_tests` lines ×
    /// channels.
    pub(crate) fn of(first: &dsp::FrfEstimate, n_tests: usize) -> BandSearch {
        let error_max = dsp::pooled_error_threshold(first, n_tests, VIOLIN_FALSE_ALARM);
        // A line is searched when its coherence is not within reach of noise alone; with the
        // errors pooled over lines the estimated coherence of so few periods tells nothing, and
        // the pooled error is tested instead (dsp::pooled_error_threshold).
        let coherence_min = match error_max {
            Some(_) => FIT_COHERENCE_MIN,
            None => FIT_COHERENCE_MIN.max(dsp::coherence_threshold(
                first.n_averages,
                n_tests,
                VIOLIN_FALSE_ALARM,
            )),
        };
        BandSearch {
            threshold: detection_threshold(first.error_averages(), n_tests, VIOLIN_FALSE_ALARM),
            coherence_min,
            error_max,
        }
    }

    /// Whether line `k` of `e` is searched.
    pub(crate) fn sees(&self, e: &dsp::FrfEstimate, k: usize) -> bool {
        e.coherence[k] >= self.coherence_min && self.error_max.is_none_or(|m| e.best().1[k] < m)
    }
}

/// The violin matches and unexplained peaks of every stitched band of `measured`, merged.
pub(crate) fn detect_violin(
    measured: &Measurement,
    maps: &[ChannelMap],
    fitted: &dyn Model,
    link_pred: &[LinkPrediction],
) -> FitResultOf<ViolinReport> {
    let mut merged = ViolinReport::default();
    for (band_index, run) in measured.stitched_bands() {
        let Some(first) = run.frfs.first() else {
            continue;
        };
        let lines = run.lines();
        if lines.is_empty() {
            continue;
        }
        let search = BandSearch::of(first, lines.len() * maps.len());
        // An impact band is seen through its exponential window: the model is compared there
        // at ω − iσ (crate::model).
        let sigma = first
            .method
            .exponential_window()
            .map_or(0.0, |w| w.decay_per_s());
        let data = FitData {
            f_hz: lines.iter().map(|&k| first.f_hz[k]).collect(),
            window_decay_per_s: vec![sigma; lines.len()],
            outputs: maps
                .iter()
                .enumerate()
                .map(|(i, map)| {
                    let e = &run.frfs[i];
                    let (h, rel_err) = e.best();
                    let st = &measured.stitched[i];
                    FitChannel {
                        output_index: map.output,
                        h: lines
                            .iter()
                            .map(|&k| map.to_model_at(h[k], window_omega(first.f_hz[k], sigma)))
                            .collect(),
                        // Lines where another band dominates the stitched estimate, or whose
                        // coherence noise alone could give, are left out of this band's search
                        // (an infinite error): there the error formula does not describe the
                        // scatter, and the better band is searched instead.
                        rel_err: lines
                            .iter()
                            .map(|&k| {
                                let dominant = dominant_band(st, e.f_hz[k]) == Some(band_index);
                                if dominant && search.sees(e, k) {
                                    rel_err[k]
                                } else {
                                    f64::INFINITY
                                }
                            })
                            .collect(),
                        coherence: lines.iter().map(|&k| e.coherence[k]).collect(),
                        ..Default::default()
                    }
                })
                .collect(),
        };
        let cfg = ViolinConfig {
            min_significance: search.threshold,
            ..Default::default()
        };
        if !cfg.min_significance.is_finite() {
            continue;
        }
        let report = match_violin(fitted, &data, link_pred, &cfg)?;
        merge(&mut merged, report);
    }
    // A peak matched in one band and left unexplained in another is the match.
    merged.unexplained.retain(|p| {
        !merged
            .matches
            .iter()
            .any(|m| (m.f_meas_hz - p.f_hz).abs() <= VIOLIN_SAME_PEAK * p.f_hz)
    });
    merged
        .matches
        .sort_by(|a, b| a.f_meas_hz.total_cmp(&b.f_meas_hz));
    merged.unexplained.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    Ok(merged)
}

/// Adds one band's report to `merged`: a peak already seen (within [`VIOLIN_SAME_PEAK`]) keeps
/// the more significant detection.
fn merge(merged: &mut ViolinReport, report: ViolinReport) {
    let same = |a: f64, b: f64| (a - b).abs() <= VIOLIN_SAME_PEAK * a.max(b);
    for m in report.matches {
        match merged
            .matches
            .iter_mut()
            .find(|x| same(x.f_meas_hz, m.f_meas_hz))
        {
            Some(x) if x.significance < m.significance => *x = m,
            Some(_) => {}
            None => merged.matches.push(m),
        }
    }
    for p in report.unexplained {
        match merged.unexplained.iter_mut().find(|x| same(x.f_hz, p.f_hz)) {
            Some(x) if x.significance < p.significance => *x = p,
            Some(_) => {}
            None => merged.unexplained.push(p),
        }
    }
}

/// The band that dominates the stitched estimate at the line nearest `f_hz`.
fn dominant_band(st: &dsp::Stitched, f_hz: f64) -> Option<usize> {
    let j = st.f_hz.partition_point(|&x| x < f_hz);
    let best = [j.checked_sub(1), Some(j)]
        .into_iter()
        .flatten()
        .filter(|&i| i < st.f_hz.len())
        .min_by(|&a, &b| {
            (st.f_hz[a] - f_hz)
                .abs()
                .total_cmp(&(st.f_hz[b] - f_hz).abs())
        })?;
    st.dominant_band.get(best).copied()
}

/// The `violin` entries: one per (link, order), the most significant peak attributed to it, then
/// the [`MAX_UNEXPLAINED`] most significant peaks no wire explains (with `link` and `order`
/// null, each with a warning). A match's frequency and damping are the refit's when `fit` holds
/// them identified, with their standard deviations and the wire's coupling; otherwise the
/// detection's.
pub(crate) fn violin_results(
    r: &ViolinReport,
    fit: Option<&FitResult>,
    warnings: &mut Vec<IdentificationWarning>,
) -> Vec<ViolinResult> {
    let fitted = |name: String| {
        fit.and_then(|f| f.param(&name))
            .filter(|p| p.is_identified())
            .map(|p| (p.value, p.std))
    };
    let mut best: Vec<&ViolinMatch> = Vec::new();
    for m in &r.matches {
        match best
            .iter_mut()
            .find(|b| b.link == m.link && b.order == m.order)
        {
            Some(b) if b.significance < m.significance => *b = m,
            Some(_) => {}
            None => best.push(m),
        }
    }
    best.sort_by(|a, b| a.f_meas_hz.total_cmp(&b.f_meas_hz));
    let mut out = Vec::new();
    for m in best {
        let f = fitted(format!("violin.{}.{}.frequency", m.link, m.order));
        let z = fitted(format!("violin.{}.{}.damping_ratio", m.link, m.order));
        let eps = fitted(format!("violin.{}.coupling", m.link));
        out.push(ViolinResult {
            link: Some(m.link.clone()),
            order: Some(m.order as u32),
            f_pred_hz: Some(m.f_pred_hz),
            f_meas_hz: Some(f.map_or(m.f_meas_hz, |v| v.0)),
            zeta_meas: z.map(|v| v.0).or(m.zeta_meas),
            f_meas_std_hz: f.map(|v| v.1),
            zeta_meas_std: z.map(|v| v.1),
            coupling: eps.map(|v| v.0),
            coupling_std: eps.map(|v| v.1),
        });
    }
    let mut strong: Vec<&UnexplainedPeak> = r.unexplained.iter().collect();
    strong.sort_by(|a, b| b.significance.total_cmp(&a.significance));
    strong.truncate(MAX_UNEXPLAINED);
    strong.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    for p in strong {
        out.push(ViolinResult {
            f_meas_hz: Some(p.f_hz),
            zeta_meas: p.zeta,
            ..Default::default()
        });
        warnings.push(IdentificationWarning::UnexplainedPeak {
            f_hz: p.f_hz,
            nearest: p.nearest.clone(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matched(link: &str, order: usize, f: f64, significance: f64) -> ViolinMatch {
        ViolinMatch {
            link: link.into(),
            order,
            f_pred_hz: f,
            f_meas_hz: f,
            zeta_meas: Some(1e-3),
            significance,
        }
    }

    fn unexplained(f: f64, significance: f64) -> UnexplainedPeak {
        UnexplainedPeak {
            f_hz: f,
            zeta: None,
            significance,
            nearest: None,
        }
    }

    #[test]
    fn a_peak_seen_by_two_bands_keeps_the_more_significant_detection() {
        let mut merged = ViolinReport::default();
        merge(
            &mut merged,
            ViolinReport {
                matches: vec![matched("w", 1, 479.30, 40.0)],
                unexplained: vec![unexplained(612.0, 30.0)],
            },
        );
        merge(
            &mut merged,
            ViolinReport {
                // 0.1 % away: the same peak, more significant in this band.
                matches: vec![matched("w", 1, 479.78, 90.0), matched("w", 2, 958.5, 20.0)],
                unexplained: vec![unexplained(612.5, 10.0)],
            },
        );
        assert_eq!(merged.matches.len(), 2);
        assert_eq!(merged.matches[0].f_meas_hz, 479.78);
        assert_eq!(merged.unexplained.len(), 1);
        assert_eq!(merged.unexplained[0].significance, 30.0);
    }

    #[test]
    fn one_entry_per_order_and_the_strongest_unexplained_peaks_with_warnings() {
        let r = ViolinReport {
            matches: vec![matched("w", 1, 480.0, 5.0), matched("w", 1, 481.5, 50.0)],
            unexplained: (0..12)
                .map(|i| unexplained(600.0 + 10.0 * i as f64, i as f64))
                .collect(),
        };
        let mut warnings = Vec::new();
        let out = violin_results(&r, None, &mut warnings);
        assert_eq!(out[0].f_meas_hz, Some(481.5));
        assert_eq!(out.len(), 1 + MAX_UNEXPLAINED);
        assert_eq!(warnings.len(), MAX_UNEXPLAINED);
        // The two weakest (600 and 610 Hz) are left out; the rest by frequency.
        assert_eq!(out[1].f_meas_hz, Some(620.0));
        assert!(out[1].link.is_none() && out[1].order.is_none());
        assert_eq!(warnings[0].code(), "unexplained-peak");
    }
}
