//! The model stage of `ident run`: predictions from the nominal model, nonparametric modes of the
//! stitched FRFs, the joint fit of every output channel, and violin modes.
//!
//! Rules (documented here because they shape `summary.json`):
//! - **Fit lines.** The stitched lines inside the analysis range, less a ±[`VIOLIN_GUARD`]
//!   window around every predicted violin frequency: a violin peak is a narrow resonance of the
//!   wire that the chain model lacks, and it would bias the chain's corrections.
//! - **Refit with violin coupling.** When violin modes are matched, the chain is fitted again
//!   with their coupling in the model ([`ViolinRefit`]; [`identify::violin_couplings`] has the
//!   rules), on the lines around the modes it holds as well. The refit's values replace the
//!   first fit's when it converges (its damping ratios are the links' own: the first fit's
//!   include the violin modes' loss below their frequencies), and the violin entries take its
//!   frequencies, damping ratios and couplings with their standard deviations. When it fails, a
//!   `violin-refit-failed` warning says so and the first fit stands.
//! - **Nulls.** A fitted value is reported only when the fit converged and the parameter is
//!   identified ([`identify::FittedParam::is_identified`]: finite, off its bounds, with a standard
//!   deviation below 20 % of the value); otherwise it is `null` and the warnings say why. A large
//!   residual is a warning: the standard deviations are already scaled by the reduced χ².
//! - **Data that support no answer.** When every fitted mode inside the analysis range has a
//!   median coherence below [`identify::LOW_COHERENCE`] over its half-power band (at least its
//!   [`MODE_COHERENCE_LINES`] nearest lines), or none lies in it, the FRFs are noise there (the
//!   shaker off, a disconnected sensor): the fitted values, measured modes and violin peaks are all
//!   withheld (`null`) and a `no-identification` warning says so; the fit diagnostics stay.
//! - **Measured modes** are the poles of the nonparametric (LSCF) estimate, made segment by
//!   segment ([`identify::estimate_poles_segmented`]); each model mode takes the nearest
//!   unclaimed pole within [`MODE_MATCH`] of its fitted frequency, else of its predicted one.

use identify::{ChainModel, Model, Parameterized};
use ingest::Experiment;

use crate::model;
use crate::pipeline::spectra::Spectra;

/// Relative half-width of the window around a predicted violin frequency left out of the fit.
pub const VIOLIN_GUARD: f64 = 0.03;
/// Violin orders predicted per wire.
pub const VIOLIN_ORDERS: usize = 3;
/// Lines with a lower coherence are left out of the fit: there the output is dominated by noise,
/// the first-order random-error formula no longer describes the scatter of ln H, and the line
/// carries almost no information about the model.
pub const FIT_COHERENCE_MIN: f64 = 0.5;
/// Family-wise probability that noise alone puts a false narrow peak into one band's violin
/// search (all its lines and channels together); see [`identify::detection_threshold`].
pub const VIOLIN_FALSE_ALARM: f64 = 1e-3;
/// Two detected peaks closer than this, relative, are the same peak (seen by two bands).
pub const VIOLIN_SAME_PEAK: f64 = 0.002;
/// The most unexplained peaks reported, the most significant first.
pub const MAX_UNEXPLAINED: usize = 10;
/// Largest relative distance between a model mode and the measured pole it is paired with.
pub const MODE_MATCH: f64 = 0.1;

/// What the model stage found, as summary entries.
#[derive(Default)]
pub struct Identification {
    /// Per link.
    pub links: Vec<reports::LinkResult>,
    /// Per model mode.
    pub modes: Vec<reports::ModeResult>,
    /// Violin modes and unexplained peaks.
    pub violin: Vec<reports::ViolinResult>,
    /// Fit diagnostics.
    pub fit: Option<reports::FitSummary>,
    /// Problems met.
    pub warnings: Vec<reports::WarningEntry>,
    /// The fitted model, when the fit ran.
    pub fitted: Option<Box<dyn Model>>,
    /// The nominal model.
    pub nominal: Option<Box<dyn Model>>,
}

fn warn(code: &str, message: String) -> reports::WarningEntry {
    reports::WarningEntry {
        code: code.into(),
        message,
    }
}

/// Runs the model stage.
pub fn identify(exp: &Experiment, measured: Option<&Spectra>) -> anyhow::Result<Identification> {
    let nominal = model::build_model(exp)?;
    let mck = nominal.mck()?;
    let pred_modes = identify::damped_modes(&mck)?;
    let chain = match &exp.model {
        ingest::ModelSpec::Chain(spec) => {
            Some(ChainModel::new(model::build_chain(spec, &exp.materials)?)?)
        }
        _ => None,
    };
    let link_pred = match &chain {
        Some(c) => c.link_predictions(VIOLIN_ORDERS)?,
        None => Vec::new(),
    };
    let links = link_pred
        .iter()
        .map(|l| reports::LinkResult {
            name: l.name.clone(),
            k_pred_n_per_m: Some(l.stiffness_n_per_m),
            zeta_pred: nominal.get(&format!("{}.damping_ratio", l.name)).ok(),
            ..Default::default()
        })
        .collect();
    let modes = pred_modes
        .iter()
        .filter(|m| m.f_hz > 0.0)
        .enumerate()
        .map(|(i, m)| reports::ModeResult {
            index: i + 1,
            f_pred_hz: Some(m.f_hz),
            zeta_pred: Some(m.zeta),
            ..Default::default()
        })
        .collect();
    let mut out = Identification {
        links,
        modes,
        ..Default::default()
    };
    let Some(spectra) = measured else {
        out.nominal = Some(nominal);
        return Ok(out);
    };
    let outputs = model::channel_outputs(exp, nominal.as_ref())?;
    let grid = &spectra.stitched[0].f_hz;
    let lines: Vec<usize> = (0..grid.len())
        .filter(|&k| {
            grid[k] >= spectra.range_hz.0 && grid[k] <= spectra.range_hz.1 && grid[k] > 0.0
        })
        .collect();
    // Nonparametric modes on the whole analysed band.
    let f_all: Vec<f64> = lines.iter().map(|&k| grid[k]).collect();
    let h_all: Vec<Vec<num_complex::Complex64>> = spectra
        .stitched
        .iter()
        .map(|st| lines.iter().map(|&k| st.h[k]).collect())
        .collect();
    let w_all: Vec<Vec<f64>> = spectra
        .stitched
        .iter()
        .map(|st| {
            lines
                .iter()
                .map(|&k| 1.0 / (st.rel_err[k].max(1e-6) * st.h[k].norm().max(1e-300)))
                .collect()
        })
        .collect();
    let poles = {
        let hs: Vec<&[num_complex::Complex64]> = h_all.iter().map(Vec::as_slice).collect();
        let ws: Vec<&[f64]> = w_all.iter().map(Vec::as_slice).collect();
        let cfg = identify::PolesConfig {
            band_hz: Some(spectra.range_hz),
            ..Default::default()
        };
        // One estimate per band the stitched FRF is made of (each cut to the analysis range),
        // merged by nearest band centre: each band's own dynamic range, not the whole curve's.
        let segments: Vec<(f64, f64)> = spectra
            .runs
            .iter()
            .filter(|r| spectra.stitched_runs.contains(&r.run.name))
            .map(|r| {
                (
                    r.band_hz.0.max(spectra.range_hz.0),
                    r.band_hz.1.min(spectra.range_hz.1),
                )
            })
            .filter(|s| s.1 > s.0)
            .collect();
        let est = identify::estimate_poles_over(&f_all, &hs, Some(&ws), &cfg, &segments);
        match est {
            Ok(est) => {
                for w in &est.warnings {
                    out.warnings
                        .push(warn(&w.code, format!("nonparametric modes: {}", w.message)));
                }
                est.poles
            }
            Err(e) => {
                out.warnings.push(warn(
                    "modes-not-estimated",
                    format!("nonparametric modes: {e}"),
                ));
                Vec::new()
            }
        }
    };
    // The fit, on every output channel at once, without the violin windows.
    let violin_pred: Vec<f64> = link_pred
        .iter()
        .flat_map(|l| l.violin_hz.iter().copied())
        .collect();
    let fit_lines: Vec<usize> = lines
        .iter()
        .copied()
        .filter(|&k| {
            violin_pred
                .iter()
                .all(|&fv| ((grid[k] - fv) / fv).abs() > VIOLIN_GUARD)
        })
        .collect();
    let data = fit_data(spectra, &outputs, &fit_lines);
    let mut measured_modes: Vec<identify::MeasuredMode> = poles
        .iter()
        .filter(|p| {
            violin_pred
                .iter()
                .all(|&fv| ((p.f_hz - fv) / fv).abs() > VIOLIN_GUARD)
        })
        .map(|p| identify::MeasuredMode {
            f_hz: p.f_hz,
            zeta: Some(p.zeta),
        })
        .collect();
    measured_modes.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    let cfg = identify::FitConfig {
        params: match exp.analysis.fit {
            Some(ingest::FitMode::Shared) => identify::FitParams::Shared,
            _ => identify::FitParams::PerLink,
        },
        coherence_min: FIT_COHERENCE_MIN,
        ..Default::default()
    };
    let fit = identify::fit_model(nominal.as_ref(), &data, &measured_modes, &cfg);
    let fit = match fit {
        Ok(f) => Some(f),
        Err(e) => {
            let usable = data.outputs.iter().any(|c| {
                c.coherence
                    .iter()
                    .zip(&c.rel_err)
                    .any(|(g, r)| *g >= FIT_COHERENCE_MIN && r.is_finite() && *r > 0.0)
            });
            out.warnings.push(if usable {
                warn("fit-failed", format!("model fit: {e}"))
            } else {
                warn(
                    "no-identification",
                    format!(
                        "the FRFs do not support an identification: no line in [{:.3}, {:.3}] Hz \
                         has a coherence of {FIT_COHERENCE_MIN} or more; the recordings look like \
                         noise (shaker off, excitation too weak, sensor disconnected), so no \
                         fitted or measured value is reported",
                        spectra.range_hz.0, spectra.range_hz.1
                    ),
                )
            });
            None
        }
    };
    let supported = fit
        .as_ref()
        .is_none_or(|f| supported_by_data(f, &data, spectra.range_hz, &mut out.warnings));
    let mut fit = fit;
    let mut violin = None;
    if let Some(f) = &fit
        && f.converged
        && supported
        && !link_pred.is_empty()
    {
        match detect_violin(spectra, &outputs, f.model.as_ref(), &link_pred) {
            Ok(report) => violin = Some(report),
            Err(e) => out
                .warnings
                .push(warn("violin-failed", format!("violin modes: {e}"))),
        }
    }
    if let (Some(first), Some(report), Some(chain)) = (&fit, &violin, &chain) {
        let refit = ViolinRefit {
            chain,
            first,
            report,
            link_pred: &link_pred,
            lines: &lines,
            measured: &measured_modes,
            cfg: &cfg,
        };
        match refit.run(spectra, &outputs) {
            Ok(Some(f)) => fit = Some(f),
            Ok(None) => {}
            Err(e) => out.warnings.push(warn(
                "violin-refit-failed",
                format!(
                    "the refit with violin coupling failed ({e}); the values are those of the \
                     chain without it, whose damping ratios include the violin modes' loss"
                ),
            )),
        }
    }
    if let Some(f) = &fit {
        fill_fit(&mut out, f, nominal.as_ref(), supported);
    }
    if let Some(report) = &violin {
        fill_violin(&mut out, report, fit.as_ref());
    }
    // Measured modes next to the model modes.
    let mut claimed = vec![false; poles.len()];
    for m in out.modes.iter_mut().filter(|_| supported) {
        // The fitted frequency first; the predicted one when no pole is near the fit (a fit
        // that went astray must not hide a measured mode).
        let best = [m.f_fit_hz, m.f_pred_hz]
            .into_iter()
            .flatten()
            .find_map(|target| {
                poles
                    .iter()
                    .enumerate()
                    .filter(|(j, p)| {
                        !claimed[*j] && ((p.f_hz - target) / target).abs() <= MODE_MATCH
                    })
                    .min_by(|a, b| {
                        (a.1.f_hz - target)
                            .abs()
                            .total_cmp(&(b.1.f_hz - target).abs())
                    })
            });
        if let Some((j, p)) = best {
            claimed[j] = true;
            m.f_meas_hz = Some(p.f_hz);
            m.zeta_meas = Some(p.zeta);
        }
    }
    out.fitted = fit.map(|f| f.model);
    out.nominal = Some(nominal);
    Ok(out)
}

/// The stitched FRFs at `lines` (indices into the stitched grid), in the model's quantity.
fn fit_data(
    spectra: &Spectra,
    outputs: &[model::ChannelOutput],
    lines: &[usize],
) -> identify::FitData {
    let grid = &spectra.stitched[0].f_hz;
    identify::FitData {
        f_hz: lines.iter().map(|&k| grid[k]).collect(),
        outputs: outputs
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let st = &spectra.stitched[i];
                identify::FitChannel {
                    output_index: o.output,
                    h: lines.iter().map(|&k| st.h[k] / o.factor(grid[k])).collect(),
                    rel_err: lines.iter().map(|&k| st.rel_err[k]).collect(),
                    coherence: lines.iter().map(|&k| st.coherence[k]).collect(),
                    input_share: lines.iter().map(|&k| st.input_share[k]).collect(),
                    source: lines.iter().map(|&k| st.dominant_band[k]).collect(),
                }
            })
            .collect(),
    }
}

/// The refit of the chain with violin coupling for the violin modes found
/// ([`identify::violin_couplings`] has the rules).
///
/// Its lines are the analysis range less the ±[`VIOLIN_GUARD`] windows of the predicted violin
/// orders the model does not hold (wires with no detected violin mode, orders above the band)
/// and of the orders it holds without having seen them (too weak to carry information on their
/// peaks, kept for their loss below). Its result replaces the first fit when it converges; its
/// damping ratios are then the links' own, not their effective damping.
struct ViolinRefit<'a> {
    chain: &'a ChainModel,
    first: &'a identify::FitResult,
    report: &'a identify::ViolinReport,
    link_pred: &'a [identify::LinkPrediction],
    /// The analysis range's lines (indices into the stitched grid).
    lines: &'a [usize],
    measured: &'a [identify::MeasuredMode],
    cfg: &'a identify::FitConfig,
}

impl ViolinRefit<'_> {
    /// The refit, or `None` when no violin mode was matched or it did not converge.
    fn run(
        &self,
        spectra: &Spectra,
        outputs: &[model::ChannelOutput],
    ) -> anyhow::Result<Option<identify::FitResult>> {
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
        let grid = &spectra.stitched[0].f_hz;
        let all = fit_data(spectra, outputs, self.lines);
        let cfg = identify::ViolinModelConfig {
            band_hi_hz: spectra.range_hz.1,
            ..Default::default()
        };
        let wires = identify::violin_couplings(&fitted, self.report, self.link_pred, &all, &cfg)?;
        if wires.is_empty() {
            return Ok(None);
        }
        let mut model = self.chain.clone();
        let mut extra = Vec::new();
        for w in &wires {
            model.set_violin(&w.link, w.coupling.clone())?;
            extra.extend(w.free_params());
        }
        let held: Vec<f64> = wires.iter().flat_map(|w| w.orders_hz(true)).collect();
        let guarded: Vec<f64> = self
            .link_pred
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
        let refit_lines: Vec<usize> = self
            .lines
            .iter()
            .copied()
            .filter(|&k| {
                let f = grid[k];
                held.iter().any(|&c| ((f - c) / c).abs() <= VIOLIN_GUARD)
                    || guarded.iter().all(|&c| ((f - c) / c).abs() > VIOLIN_GUARD)
            })
            .collect();
        let data = fit_data(spectra, outputs, &refit_lines);
        let cfg = identify::FitConfig {
            extra,
            ..self.cfg.clone()
        };
        let f = identify::fit_model(&model, &data, self.measured, &cfg)?;
        Ok(f.converged.then_some(f))
    }
}

/// Lines around a fitted mode over which its coherence is judged, at the least: a fit on noise
/// can end with a tiny ζ whose half-power band holds no line at all.
pub const MODE_COHERENCE_LINES: usize = 5;

/// Median coherence, all channels pooled, over the fit lines in the half-power band f(1 ± ζ) of
/// a mode, or over its [`MODE_COHERENCE_LINES`] nearest lines when the band holds fewer.
fn mode_coherence(data: &identify::FitData, f_hz: f64, zeta: f64) -> Option<f64> {
    let half = f_hz * zeta.clamp(1e-4, 0.5);
    let mut idx: Vec<usize> = (0..data.f_hz.len()).collect();
    idx.sort_by(|&a, &b| {
        (data.f_hz[a] - f_hz)
            .abs()
            .total_cmp(&(data.f_hz[b] - f_hz).abs())
    });
    let in_band = idx
        .iter()
        .take_while(|&&i| (data.f_hz[i] - f_hz).abs() <= half)
        .count();
    let take = in_band.max(MODE_COHERENCE_LINES).min(idx.len());
    crate::pipeline::results::median(
        idx[..take]
            .iter()
            .flat_map(|&i| data.outputs.iter().map(move |ch| ch.coherence[i]))
            .collect(),
    )
}

/// Whether the measured FRFs support the fit: at least one fitted mode inside the analysis range
/// whose coherence ([`mode_coherence`]) reaches [`identify::LOW_COHERENCE`]. Pushes a
/// `no-identification` warning when not.
fn supported_by_data(
    f: &identify::FitResult,
    data: &identify::FitData,
    range_hz: (f64, f64),
    warnings: &mut Vec<reports::WarningEntry>,
) -> bool {
    let coherences: Vec<Option<f64>> = f
        .modes
        .iter()
        .filter(|m| m.f_hz > 0.0 && m.f_hz >= range_hz.0 && m.f_hz <= range_hz.1)
        .map(|m| mode_coherence(data, m.f_hz, m.zeta))
        .collect();
    let in_band = coherences.len();
    let low = coherences
        .iter()
        .filter(|g| g.is_none_or(|g| g < identify::LOW_COHERENCE))
        .count();
    if in_band > 0 && low < in_band {
        return true;
    }
    warnings.push(warn(
        "no-identification",
        format!(
            "the FRFs do not support an identification: {low} of the {in_band} fitted modes in \
             [{:.3}, {:.3}] Hz have a median coherence below {} over their half-power band (at \
             least their {MODE_COHERENCE_LINES} nearest lines); the recordings look like noise \
             there (shaker off, excitation too weak, sensor disconnected), so no fitted or \
             measured value is reported",
            range_hz.0,
            range_hz.1,
            identify::LOW_COHERENCE
        ),
    ));
    false
}

/// Links, modes and diagnostics from a fit; `null` where not identified or not `supported` by
/// the data.
fn fill_fit(
    out: &mut Identification,
    f: &identify::FitResult,
    nominal: &dyn Model,
    supported: bool,
) {
    // A large residual is reported as a warning and already widens every standard deviation
    // (scaled by the reduced χ²); values are withheld when the fit did not converge, the data
    // do not support it, or the parameter is not determined by the data.
    let usable = f.converged && supported;
    for link in &mut out.links {
        let k_name = format!("{}.stiffness", link.name);
        let z_name = format!("{}.damping_ratio", link.name);
        if let Some(p) = f.params.iter().find(|p| p.targets.contains(&k_name))
            && usable
            && p.is_identified()
        {
            let k_pred = nominal.get(&k_name).ok().or(link.k_pred_n_per_m);
            link.correction = Some(p.factor);
            link.correction_std = Some(p.factor_std);
            link.k_fit_n_per_m = k_pred.map(|k| k * p.factor);
            link.k_attach_n_per_m = match (k_pred, link.k_fit_n_per_m) {
                (Some(kp), Some(kf)) if kf < kp => Some(1.0 / (1.0 / kf - 1.0 / kp)),
                _ => None,
            };
        }
        if let Some(p) = f.params.iter().find(|p| p.targets.contains(&z_name))
            && usable
            && p.is_identified()
        {
            link.zeta_fit = Some(p.value);
            link.zeta_fit_std = Some(p.std);
        }
    }
    if usable {
        let fitted: Vec<&identify::Mode> = f.modes.iter().filter(|m| m.f_hz > 0.0).collect();
        for (m, fm) in out.modes.iter_mut().zip(fitted) {
            m.f_fit_hz = Some(fm.f_hz);
            m.zeta_fit = Some(fm.zeta);
        }
    }
    out.fit = Some(reports::FitSummary {
        converged: f.converged,
        iterations: f.iterations as u32,
        cost: f.cost,
        rms_log_residual: f.rms_log_residual,
        params: f
            .params
            .iter()
            .map(|p| {
                let known = usable && p.is_identified();
                let keep = |v: f64| (known && v.is_finite()).then_some(v);
                reports::FitParamResult {
                    name: p.name.clone(),
                    nominal: p.nominal,
                    value: keep(p.value),
                    std: keep(p.std),
                    factor: keep(p.factor),
                    factor_std: keep(p.factor_std),
                    at_bound: p.at_bound,
                }
            })
            .collect(),
    });
    for w in &f.warnings {
        out.warnings.push(warn(w.code(), format!("model fit: {w}")));
    }
}

/// Narrow peaks the fitted model does not explain, searched band by band.
///
/// Each run the stitched FRF is made of is searched on its own lines and band (cut to the
/// analysis range): a band's H1, random error and number of averages belong together, while the
/// stitched curve mixes line spacings and error models. The threshold is
/// [`identify::detection_threshold`] for that band's averages, its lines × channels and a
/// family-wise false-alarm probability [`VIOLIN_FALSE_ALARM`]. A peak seen by two overlapping
/// bands is kept once, from the band where it is most significant.
fn detect_violin(
    spectra: &Spectra,
    outputs: &[model::ChannelOutput],
    fitted: &dyn Model,
    link_pred: &[identify::LinkPrediction],
) -> Result<identify::ViolinReport, identify::FitError> {
    let mut merged = identify::ViolinReport::default();
    for run in spectra
        .runs
        .iter()
        .filter(|r| spectra.stitched_runs.contains(&r.run.name))
    {
        let Some(first) = run.frfs.first() else {
            continue;
        };
        let lo = run.band_hz.0.max(spectra.range_hz.0);
        let hi = run.band_hz.1.min(spectra.range_hz.1);
        let lines: Vec<usize> = (0..first.f_hz.len())
            .filter(|&k| first.f_hz[k] > 0.0 && first.f_hz[k] >= lo && first.f_hz[k] <= hi)
            .collect();
        if lines.is_empty() {
            continue;
        }
        let n_tests = lines.len() * outputs.len();
        let coherence_min = FIT_COHERENCE_MIN.max(crate::pipeline::spectra::coherence_threshold(
            first.n_averages,
            n_tests,
            VIOLIN_FALSE_ALARM,
        ));
        let band_index = spectra
            .stitched_runs
            .iter()
            .position(|n| *n == run.run.name)
            .expect("filtered on stitched_runs");
        let data = identify::FitData {
            f_hz: lines.iter().map(|&k| first.f_hz[k]).collect(),
            outputs: outputs
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let e = &run.frfs[i];
                    let (h, rel_err) = e.best();
                    let st = &spectra.stitched[i];
                    identify::FitChannel {
                        output_index: o.output,
                        h: lines
                            .iter()
                            .map(|&k| h[k] / o.factor(first.f_hz[k]))
                            .collect(),
                        // Lines where another band dominates the stitched estimate, or whose
                        // coherence noise alone could give, are left out of this band's search
                        // (an infinite error): there the error formula does not describe the
                        // scatter, and the better band is searched instead.
                        rel_err: lines
                            .iter()
                            .map(|&k| {
                                let dominant = dominant_band(st, e.f_hz[k]) == Some(band_index);
                                if dominant && e.coherence[k] >= coherence_min {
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
        let cfg = identify::ViolinConfig {
            min_significance: identify::detection_threshold(
                first.n_averages,
                n_tests,
                VIOLIN_FALSE_ALARM,
            ),
            ..Default::default()
        };
        if !cfg.min_significance.is_finite() {
            continue;
        }
        let report = identify::match_violin(fitted, &data, link_pred, &cfg)?;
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

/// Violin matches, then the peaks no wire explains (with `link` and `order` null). A match's
/// frequency and damping are the refit's ([`ViolinRefit`]) when `fit` holds them identified,
/// with their standard deviations and the wire's coupling; otherwise the detection's.
fn fill_violin(
    out: &mut Identification,
    r: &identify::ViolinReport,
    fit: Option<&identify::FitResult>,
) {
    let fitted = |name: String| {
        fit.and_then(|f| f.param(&name))
            .filter(|p| p.is_identified())
            .map(|p| (p.value, p.std))
    };
    // One entry per (link, order): the most significant peak attributed to it.
    let mut best: Vec<&identify::ViolinMatch> = Vec::new();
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
    for m in best {
        let f = fitted(format!("violin.{}.{}.frequency", m.link, m.order));
        let z = fitted(format!("violin.{}.{}.damping_ratio", m.link, m.order));
        let eps = fitted(format!("violin.{}.coupling", m.link));
        out.violin.push(reports::ViolinResult {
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
    let mut strong: Vec<&identify::UnexplainedPeak> = r.unexplained.iter().collect();
    strong.sort_by(|a, b| b.significance.total_cmp(&a.significance));
    strong.truncate(MAX_UNEXPLAINED);
    strong.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    for p in strong {
        out.violin.push(reports::ViolinResult {
            link: None,
            order: None,
            f_pred_hz: None,
            f_meas_hz: Some(p.f_hz),
            zeta_meas: p.zeta,
            ..Default::default()
        });
        out.warnings.push(warn(
            "unexplained-peak",
            format!(
                "a narrow peak at {:.2} Hz is explained neither by the fitted model nor by a violin mode{}; \
                 look for an unmodelled resonance (a bracket, a cable, the shaker)",
                p.f_hz,
                p.nearest
                    .as_ref()
                    .map_or(String::new(), |(l, o, f)| format!(" (nearest: {l} order {o} at {f:.1} Hz)"))
            ),
        ));
    }
}
