//! The model stage: predictions from the nominal model, nonparametric modes of the stitched
//! FRFs, the joint fit of every output channel, and violin modes ([`identify`]).
//!
//! Rules (they shape `summary.json`):
//! - **Fit lines.** The stitched lines inside the analysis range, less a ±[`VIOLIN_GUARD`]
//!   window around every predicted violin frequency: a violin peak is a narrow resonance of the
//!   wire that the chain model lacks, and it would bias the chain's corrections. Lines with a
//!   coherence below [`FIT_COHERENCE_MIN`] are left out by the fit.
//! - **Refit with violin coupling.** When violin modes are matched, the chain is fitted again
//!   with their coupling in the model (`refit` module; [`crate::violin_couplings`] has the
//!   rules), on the lines around the modes it holds as well. The refit's values replace the
//!   first fit's when it converges (its damping ratios are the links' own: the first fit's
//!   include the violin modes' loss below their frequencies), and the violin entries take its
//!   frequencies, damping ratios and couplings with their standard deviations. When it fails, a
//!   `violin-refit-failed` warning says so and the first fit stands.
//! - **Nulls.** A fitted value is reported only when the fit converged and the parameter is
//!   identified ([`crate::FittedParam::is_identified`]: finite, off its bounds, with a standard
//!   deviation below 20 % of the value); otherwise it is `null` and the warnings say why. A large
//!   residual is a warning: the standard deviations are already scaled by the reduced χ².
//! - **Data that support no answer.** When every fitted mode inside the analysis range has a
//!   median coherence below [`crate::LOW_COHERENCE`] over its half-power band (at least its
//!   [`MODE_COHERENCE_LINES`] nearest lines), or none lies in it, the FRFs are noise there (the
//!   shaker off, a disconnected sensor): the fitted values, measured modes and violin peaks are all
//!   withheld (`null`) and a `no-identification` warning says so; the fit diagnostics stay.
//! - **Measured modes** are the poles of the nonparametric (LSCF) estimate, made band by band
//!   ([`crate::estimate_poles_over`]); each model mode takes the nearest unclaimed pole within
//!   [`MODE_MATCH`] of its fitted frequency, else of its predicted one.
//! - **Attachment stiffness.** A link fitted softer than predicted is read as the predicted
//!   element in series with an attachment: 1/k_fit = 1/k_pred + 1/k_attach
//!   ([`attachment_stiffness`]).

mod acceptance;
mod fit_data;
mod masses;
mod matching;
mod refit;
mod results;
mod support;
mod synthesis;
mod violin_search;
mod warning;

pub use acceptance::REJECT_REDUCED_CHI2;
pub use fit_data::line_omegas;
pub use matching::MODE_MATCH;
pub use results::{
    FitParamResult, FitSummary, LinkResult, MeasuredModeResult, ModeResult, ShapeEntry,
    ViolinResult,
};
pub use support::MODE_COHERENCE_LINES;
pub use synthesis::{ChannelSynthesis, ModalSynthesis, agreement as synthesis_agreement};
pub(crate) use violin_search::BandSearch;
pub use violin_search::{MAX_UNEXPLAINED, VIOLIN_FALSE_ALARM, VIOLIN_SAME_PEAK};
pub use warning::IdentificationWarning;

use dsp::Measurement;

use crate::error::Result;
use crate::fit::{FitConfig, FitParams, FitResult, MeasuredMode, fit_model};
use crate::model::Model;
use crate::model_def::BuiltModel;
use crate::modes::damped_modes;
use crate::poles::{
    LineNoise, LscfWeighting, PhysicalPole, PoleSegment, PolesConfig, StabilisationOrder,
    estimate_poles_over,
};
use crate::quantity::ChannelMap;

use fit_data::{outside_windows, stitched_fit_data};
use masses::MassTreatment;
use refit::ViolinRefit;

/// Relative half-width of the window around a predicted violin frequency left out of the fit.
pub const VIOLIN_GUARD: f64 = 0.03;
/// Violin orders predicted per wire without measured FRFs.
pub const VIOLIN_ORDERS: usize = 3;
/// With measured FRFs, every violin order up to this multiple of the analysis range's top is
/// predicted: those inside are guarded, searched for and held by the refit, those in the octave
/// above are held by the refit for their loss below their frequency (`crate::violin_couplings`).
pub const VIOLIN_ABOVE_BAND: f64 = 2.0;
/// At most this many violin orders per wire.
pub const VIOLIN_MAX_ORDERS: usize = 32;
/// Lines with a lower coherence are left out of the fit: there the output is dominated by noise,
/// the first-order random-error formula no longer describes the scatter of ln H, and the line
/// carries almost no information about the model.
pub const FIT_COHERENCE_MIN: f64 = 0.5;

/// What the model stage found, as summary entries.
#[derive(Default)]
pub struct Identification {
    /// Every mode the FRFs support, found without the model.
    pub measured_modes: Vec<MeasuredModeResult>,
    /// Per link.
    pub links: Vec<LinkResult>,
    /// Per model mode.
    pub modes: Vec<ModeResult>,
    /// Violin modes and unexplained peaks.
    pub violin: Vec<ViolinResult>,
    /// Fit diagnostics.
    pub fit: Option<FitSummary>,
    /// Problems met.
    pub warnings: Vec<IdentificationWarning>,
    /// The fitted model, when the fit ran.
    pub fitted: Option<Box<dyn Model>>,
    /// The stabilisation diagram of the nonparametric estimate: every order of every band
    /// (`StabilisationOrder::band_hz` says which).
    pub stabilisation: Vec<StabilisationOrder>,
    /// The FRFs rebuilt from the measured modes, when there are any.
    pub synthesis: Option<ModalSynthesis>,
}

/// The series attachment stiffness k_a implied by 1/k_fit = 1/k_pred + 1/k_a; `None` when the
/// fitted link is not softer than predicted.
pub fn attachment_stiffness(k_pred: f64, k_fit: f64) -> Option<f64> {
    (k_fit < k_pred).then(|| 1.0 / (1.0 / k_fit - 1.0 / k_pred))
}

/// Runs the model stage on the nominal model, with the measured FRFs when there are any;
/// `maps` says where every output channel of `measured` reads the model.
pub fn identify(
    nominal: &BuiltModel,
    maps: &[ChannelMap],
    measured: Option<&Measurement>,
    params: &FitParams,
) -> Result<Identification> {
    let model = nominal.model();
    let pred_modes = damped_modes(&model.mck()?)?;
    let link_pred = match (nominal.chain(), measured) {
        (Some(c), Some(m)) => {
            c.link_predictions_up_to(VIOLIN_ABOVE_BAND * m.grid.range_hz().1, VIOLIN_MAX_ORDERS)?
        }
        (Some(c), None) => c.link_predictions(VIOLIN_ORDERS)?,
        (None, _) => Vec::new(),
    };
    let mut out = Identification {
        links: link_pred
            .iter()
            .map(|l| LinkResult {
                name: l.name.clone(),
                k_pred_n_per_m: Some(l.stiffness_n_per_m),
                zeta_pred: model.get(&format!("{}.damping_ratio", l.name)).ok(),
                ..Default::default()
            })
            .collect(),
        modes: pred_modes
            .iter()
            .filter(|m| m.f_hz > 0.0)
            .enumerate()
            .map(|(i, m)| ModeResult {
                index: i + 1,
                f_pred_hz: Some(m.f_hz),
                zeta_pred: Some(m.zeta),
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    };
    let Some(measured) = measured else {
        return Ok(out);
    };
    let range_hz = measured.grid.range_hz();
    let grid = measured.grid.f_hz();
    let lines = measured.grid.analysis_lines();
    let bands = PoleBands::of(measured);
    let analysis = AnalysisFrfs::of(measured, &lines);
    let poles = nonparametric_poles(&analysis, range_hz, &bands, &mut out);
    // The fit, on every output channel at once, without the violin windows.
    let violin_pred: Vec<f64> = link_pred
        .iter()
        .flat_map(|l| l.violin_hz.iter().copied())
        .collect();
    let fit_lines = outside_windows(grid, &lines, &violin_pred, VIOLIN_GUARD);
    let data = stitched_fit_data(measured, maps, &fit_lines);
    let mut measured_modes: Vec<MeasuredMode> = poles
        .iter()
        .filter(|p| {
            violin_pred
                .iter()
                .all(|&fv| !fit_data::near(p.f_hz, fv, VIOLIN_GUARD))
        })
        .map(|p| MeasuredMode {
            f_hz: p.f_hz,
            zeta: Some(p.zeta),
        })
        .collect();
    measured_modes.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    let base_cfg = FitConfig {
        params: params.clone(),
        coherence_min: FIT_COHERENCE_MIN,
        ..Default::default()
    };
    // Masses known only to ±σ (manifest `mass_std_kg`) are fitted where the data determine
    // them, else held with their spread (`masses` module).
    let check_hz: Vec<f64> = [range_hz.0, range_hz.1]
        .into_iter()
        .chain(pred_modes.iter().map(|m| m.f_hz).filter(|&f| f > 0.0))
        .collect();
    let freed = match nominal.chain() {
        Some(c) => MassTreatment::freed(c, &check_hz)?,
        None => None,
    };
    let mut cfg = freed
        .as_ref()
        .map_or(base_cfg.clone(), |t| t.apply(&base_cfg));
    let mut result = fit_model(model, &data, &measured_modes, &cfg);
    if let (Some(t), Some(chain)) = (&freed, nominal.chain())
        && !matches!(&result, Ok(f) if t.determined_by(f))
    {
        cfg = MassTreatment::held(chain).apply(&base_cfg);
        result = fit_model(model, &data, &measured_modes, &cfg);
        // Said only of a fit that stands: a failed one has its own warning.
        if result.is_ok() {
            out.warnings.push(IdentificationWarning::MassesHeld {
                masses: chain
                    .inertia_uncertainties()
                    .into_iter()
                    .map(|(name, _)| name)
                    .collect(),
            });
        }
    }
    let mut fit = match result {
        Ok(f) => Some(f),
        Err(e) => {
            let usable = data.outputs.iter().any(|c| {
                c.coherence
                    .iter()
                    .zip(&c.rel_err)
                    .any(|(g, r)| *g >= FIT_COHERENCE_MIN && r.is_finite() && *r > 0.0)
            });
            out.warnings.push(if usable {
                IdentificationWarning::FitFailed(e)
            } else {
                IdentificationWarning::NoCoherentLine {
                    range_hz,
                    coherence_min: FIT_COHERENCE_MIN,
                }
            });
            None
        }
    };
    let supported = match &fit {
        Some(f) => match support::supported_by_data(f, &data, range_hz) {
            Ok(()) => true,
            Err(w) => {
                out.warnings.push(w);
                false
            }
        },
        None => true,
    };
    let mut violin = None;
    if let Some(f) = &fit
        && f.converged
        && supported
        && !link_pred.is_empty()
    {
        match violin_search::detect_violin(measured, maps, f.model.as_ref(), &link_pred) {
            Ok(report) => violin = Some(report),
            Err(e) => out.warnings.push(IdentificationWarning::ViolinFailed(e)),
        }
    }
    if let (Some(first), Some(report), Some(chain)) = (&fit, &violin, nominal.chain()) {
        let refit = ViolinRefit {
            chain,
            first,
            report,
            link_pred: &link_pred,
            lines: &lines,
            measured: &measured_modes,
            cfg: &cfg,
        };
        match refit.run(measured, maps) {
            Ok(Some(f)) => fit = Some(f),
            Ok(None) => {}
            Err(e) => out
                .warnings
                .push(IdentificationWarning::ViolinRefitFailed(e)),
        }
    }
    if let Some(f) = &fit {
        fill_fit(&mut out, f, model, supported);
        // Whether the model describes the data: its residuals against the measured modes it
        // should hold, those the fit started from (the violin modes are the violin model's).
        let measured_hz: Vec<f64> = measured_modes
            .iter()
            .map(|m| m.f_hz)
            .filter(|&fm| fm >= range_hz.0 && fm <= range_hz.1)
            .collect();
        let fitted_hz: Vec<f64> = f
            .modes
            .iter()
            .map(|m| m.f_hz)
            .filter(|&x| x > 0.0)
            .collect();
        if supported
            && f.converged
            && let Some(reason) = acceptance::rejection(f.reduced_chi2, &fitted_hz, &measured_hz)
            && let Some(summary) = &mut out.fit
        {
            summary.accepted = false;
            summary.reason = Some(reason.clone());
            out.warnings
                .push(IdentificationWarning::ModelRejected { reason });
        }
    }
    if let Some(report) = &violin {
        out.violin = violin_search::violin_results(report, fit.as_ref(), &mut out.warnings);
    }
    if supported {
        matching::match_measured_modes(&mut out.modes, &poles);
        out.measured_modes =
            measured_mode_results(&measured.outputs, &poles, &bands, &mut out.warnings);
        out.synthesis = analysis.synthesize(&measured.outputs, &poles);
    } else {
        out.stabilisation.clear();
    }
    out.fitted = fit.map(|f| f.model);
    Ok(out)
}

/// The model stage of a model-free experiment: the measured modes of the FRFs, when there are
/// any (no links, no model modes, no fit).
pub fn identify_model_free(measured: Option<&Measurement>) -> Identification {
    let mut out = Identification::default();
    if let Some(measured) = measured {
        let lines = measured.grid.analysis_lines();
        let bands = PoleBands::of(measured);
        let analysis = AnalysisFrfs::of(measured, &lines);
        let poles = nonparametric_poles(&analysis, measured.grid.range_hz(), &bands, &mut out);
        out.measured_modes =
            measured_mode_results(&measured.outputs, &poles, &bands, &mut out.warnings);
        out.synthesis = analysis.synthesize(&measured.outputs, &poles);
    }
    out
}

/// The stitched FRFs at the analysis lines, with the weights `1/σ` of each line (σ the random
/// error of H): what the pole estimate and the modal synthesis are computed on.
struct AnalysisFrfs {
    f_hz: Vec<f64>,
    h: Vec<Vec<num_complex::Complex64>>,
    w: Vec<Vec<f64>>,
    /// The input share of each output's error at each line (NaN where not known).
    input_share: Vec<Vec<f64>>,
    /// The band each output's line comes from.
    source: Vec<Vec<usize>>,
}

impl AnalysisFrfs {
    fn of(measured: &Measurement, lines: &[usize]) -> AnalysisFrfs {
        let grid = measured.grid.f_hz();
        AnalysisFrfs {
            f_hz: lines.iter().map(|&k| grid[k]).collect(),
            h: measured
                .stitched
                .iter()
                .map(|st| lines.iter().map(|&k| st.h[k]).collect())
                .collect(),
            w: measured
                .stitched
                .iter()
                .map(|st| {
                    lines
                        .iter()
                        .map(|&k| 1.0 / (st.rel_err[k].max(1e-6) * st.h[k].norm().max(1e-300)))
                        .collect()
                })
                .collect(),
            input_share: measured
                .stitched
                .iter()
                .map(|st| lines.iter().map(|&k| st.input_share[k]).collect())
                .collect(),
            source: measured
                .stitched
                .iter()
                .map(|st| lines.iter().map(|&k| st.dominant_band[k]).collect())
                .collect(),
        }
    }

    fn synthesize(&self, outputs: &[String], poles: &[PhysicalPole]) -> Option<ModalSynthesis> {
        synthesis::synthesize(outputs, &self.f_hz, &self.h, &self.w, poles)
    }
}

/// The frequency segments the poles are estimated over: the band of every run the stitched FRF
/// is made of, cut to the analysis range, with the run's name.
struct PoleBands {
    names: Vec<String>,
    segments: Vec<(f64, f64)>,
    /// How the LSCF weights each band's lines ([`lscf_weighting`]).
    weightings: Vec<LscfWeighting>,
    /// The exponential window of each band's run (impact runs), whose damping is removed from
    /// the modes measured in it.
    windows: Vec<Option<dsp::ExponentialWindow>>,
}

impl PoleBands {
    fn of(measured: &Measurement) -> PoleBands {
        let range_hz = measured.grid.range_hz();
        let mut windows = Vec::new();
        let mut weightings = Vec::new();
        let (names, segments) = measured
            .stitched_bands()
            .map(|(_, r)| {
                let method = r.frfs.first().map(|f| &f.method);
                (
                    r.name.clone(),
                    (r.band_hz.0.max(range_hz.0), r.band_hz.1.min(range_hz.1)),
                    method,
                )
            })
            .filter(|(_, s, _)| s.1 > s.0)
            .map(|(n, s, method)| {
                windows.push(method.and_then(dsp::Method::exponential_window));
                weightings.push(method.map_or(LscfWeighting::default(), lscf_weighting));
                (n, s)
            })
            .unzip();
        PoleBands {
            names,
            segments,
            weightings,
            windows,
        }
    }

    /// The bands as segments of the pole estimate.
    fn pole_segments(&self) -> Vec<PoleSegment> {
        self.segments
            .iter()
            .zip(&self.weightings)
            .map(|(&band_hz, &lscf_weighting)| PoleSegment {
                band_hz,
                lscf_weighting,
            })
            .collect()
    }
}

/// How the pole estimate's LSCF weights the lines of a band measured by `method`: by their
/// signal-to-noise ratio `|H|/σ` where σ is the scatter of many averages (Welch segments,
/// periods), each output at unit RMS where it is not (a sweep's σ is the residual of its
/// deconvolution, concentrated where the structure is nonlinear; an impact test's is the scatter
/// of a few hits). The poles module's documentation says why.
fn lscf_weighting(method: &dsp::Method) -> LscfWeighting {
    match method {
        dsp::Method::Welch { .. } | dsp::Method::Synchronous { .. } => LscfWeighting::SignalToNoise,
        dsp::Method::Sweep { .. } | dsp::Method::Impact { .. } => LscfWeighting::PerOutput,
    }
}

/// The measured modes: every pole in order of frequency, with the band it was estimated in and
/// its residues (one per name of `outputs`) normalised to the largest as the shape. A pole of an
/// impact band that decays no faster than the band's exponential window is not a mode of the
/// structure (nothing seen through the window can): it is left out with a
/// `below-window-damping` warning.
fn measured_mode_results(
    outputs: &[String],
    poles: &[PhysicalPole],
    bands: &PoleBands,
    warnings: &mut Vec<IdentificationWarning>,
) -> Vec<MeasuredModeResult> {
    poles
        .iter()
        .filter_map(|p| {
            let band = crate::poles::nearest_segment(&bands.segments, p.f_hz);
            let (f_hz, zeta) = match band.and_then(|j| bands.windows[j]) {
                Some(w) => w.remove(p.f_hz, p.zeta),
                None => (p.f_hz, p.zeta),
            };
            if zeta > 0.0 {
                return Some((p, band, f_hz, zeta));
            }
            let window = band.and_then(|j| bands.windows[j]);
            warnings.push(IdentificationWarning::BelowWindowDamping {
                f_hz: p.f_hz,
                zeta_seen: p.zeta,
                zeta_window: window.map_or(0.0, |w| w.zeta_added(p.f_hz)),
            });
            None
        })
        .enumerate()
        .map(|(i, (p, band, f_hz, zeta))| {
            let largest = p
                .residues
                .iter()
                .copied()
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))
                .filter(|r| r.norm() > 0.0 && r.is_finite());
            let shape = outputs
                .iter()
                .zip(&p.residues)
                .map(|(channel, r)| {
                    let v = largest.map_or(*r, |l| r / l);
                    ShapeEntry {
                        channel: channel.clone(),
                        re: v.re,
                        im: v.im,
                    }
                })
                .collect();
            MeasuredModeResult {
                index: i + 1,
                f_hz,
                f_std_hz: p.f_std,
                zeta,
                zeta_std: p.zeta_std,
                band: band.map(|j| bands.names[j].clone()),
                stable_orders: p.stable_orders,
                shape,
            }
        })
        .collect()
}

/// The poles of the nonparametric estimate over the analysis lines, one estimate per band the
/// stitched FRF is made of (each cut to the analysis range), merged by nearest band centre: each
/// band's own dynamic range, not the whole curve's. The stabilisation diagram goes to `out`;
/// problems become its warnings.
fn nonparametric_poles(
    analysis: &AnalysisFrfs,
    range_hz: (f64, f64),
    bands: &PoleBands,
    out: &mut Identification,
) -> Vec<PhysicalPole> {
    let hs: Vec<&[num_complex::Complex64]> = analysis.h.iter().map(Vec::as_slice).collect();
    let ws: Vec<&[f64]> = analysis.w.iter().map(Vec::as_slice).collect();
    let qs: Vec<&[f64]> = analysis.input_share.iter().map(Vec::as_slice).collect();
    let sources: Vec<&[usize]> = analysis.source.iter().map(Vec::as_slice).collect();
    let noise = LineNoise {
        weights: &ws,
        input_share: &qs,
        source: &sources,
    };
    let cfg = PolesConfig {
        band_hz: Some(range_hz),
        ..Default::default()
    };
    match estimate_poles_over(
        &analysis.f_hz,
        &hs,
        Some(&noise),
        &cfg,
        &bands.pole_segments(),
    ) {
        Ok(est) => {
            out.warnings
                .extend(est.warnings.into_iter().map(IdentificationWarning::Poles));
            out.stabilisation = est.stabilisation;
            est.poles
        }
        Err(e) => {
            out.warnings.push(IdentificationWarning::PolesFailed(e));
            Vec::new()
        }
    }
}

/// Links, modes and diagnostics from a fit; `null` where not identified or not `supported` by
/// the data.
fn fill_fit(out: &mut Identification, f: &FitResult, nominal: &dyn Model, supported: bool) {
    // A large residual is reported as a warning and already widens every standard deviation
    // (scaled by the reduced χ²); values are withheld when the fit did not converge, the data
    // do not support it, or the parameter is not determined by the data.
    let usable = f.converged && supported;
    // The systematic parts are reported when the fit held or placed parameters known to ±σ: masses
    // (`mass_std_kg`) or the damping of violin orders it could not measure.
    let has_consider = f.params.iter().any(|p| p.std_systematic > 0.0);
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
            link.correction_std_systematic = has_consider.then_some(p.factor_std_systematic);
            link.k_fit_n_per_m = k_pred.map(|k| k * p.factor);
            link.k_attach_n_per_m = match (k_pred, link.k_fit_n_per_m) {
                (Some(kp), Some(kf)) => attachment_stiffness(kp, kf),
                _ => None,
            };
        }
        if let Some(p) = f.params.iter().find(|p| p.targets.contains(&z_name))
            && usable
            && p.is_identified()
        {
            link.zeta_fit = Some(p.value);
            link.zeta_fit_std = Some(p.std);
            link.zeta_fit_std_systematic = has_consider.then_some(p.std_systematic);
        }
    }
    if usable {
        let stds = fitted_mode_stds(f).unwrap_or_default();
        let fitted = f.modes.iter().filter(|m| m.f_hz > 0.0);
        for (i, (m, fm)) in out.modes.iter_mut().zip(fitted).enumerate() {
            m.f_fit_hz = Some(fm.f_hz);
            m.zeta_fit = Some(fm.zeta);
            m.f_fit_std_hz = stds.get(i).copied().filter(|s| s.is_finite());
        }
    }
    out.fit = Some(FitSummary {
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
                FitParamResult {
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
        accepted: true,
        reason: None,
    });
    out.warnings
        .extend(f.warnings.iter().cloned().map(IdentificationWarning::Fit));
}

/// A parameter's step, in its standard deviations, for [`fitted_mode_stds`].
const MODE_STD_STEP: f64 = 0.01;

/// The standard deviation of every fitted mode's frequency (f > 0, in frequency order), by the
/// delta method: g_i = ∂f/∂p_i·σ_i from the fitted model's modes with each identified parameter
/// moved by [`MODE_STD_STEP`] of its σ (every target by the same relative step), and
/// σ_f² = Σ g_i ρ_ij g_j with the fit's correlations. `None` where a mode cannot be followed.
fn fitted_mode_stds(f: &FitResult) -> Option<Vec<f64>> {
    let positive = |modes: Vec<crate::modes::Mode>| -> Vec<f64> {
        modes
            .into_iter()
            .filter(|m| m.f_hz > 0.0)
            .map(|m| m.f_hz)
            .collect()
    };
    let base = positive(damped_modes(&f.model.mck().ok()?).ok()?);
    let mut g: Vec<Vec<f64>> = Vec::with_capacity(f.params.len());
    for p in &f.params {
        let rel = p.std / p.value.abs();
        if !(p.is_identified() && rel.is_finite() && rel > 0.0) {
            g.push(vec![0.0; base.len()]);
            continue;
        }
        let mut m = f.model.clone_model();
        for t in &p.targets {
            let v = m.get(t).ok()?;
            m.set(t, v * (1.0 + MODE_STD_STEP * rel)).ok()?;
        }
        let moved = positive(damped_modes(&m.mck().ok()?).ok()?);
        if moved.len() != base.len() {
            return None;
        }
        g.push(
            moved
                .iter()
                .zip(&base)
                .map(|(a, b)| (a - b) / MODE_STD_STEP)
                .collect(),
        );
    }
    let n = f.params.len();
    if f.correlation.nrows() != n || f.correlation.ncols() != n {
        return None;
    }
    Some(
        (0..base.len())
            .map(|k| {
                let mut v = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        let (gi, gj) = (g[i][k], g[j][k]);
                        let r = if i == j { 1.0 } else { f.correlation[(i, j)] };
                        if gi != 0.0 && gj != 0.0 && r.is_finite() {
                            v += gi * r * gj;
                        }
                    }
                }
                v.max(0.0).sqrt()
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn measured_modes_are_normalised_to_the_largest_residue_and_named_by_band() {
        let pole = |f_hz: f64, residues: Vec<Complex64>| PhysicalPole {
            f_hz,
            zeta: 0.01,
            f_std: Some(1e-3),
            zeta_std: None,
            lambda: Complex64::new(-0.1, 2.0 * std::f64::consts::PI * f_hz),
            stable_orders: 7,
            stable_fraction: 0.5,
            residues,
        };
        let bands = PoleBands {
            names: vec!["low".into(), "high".into()],
            segments: vec![(5.0, 400.0), (300.0, 2000.0)],
            weightings: vec![LscfWeighting::SignalToNoise; 2],
            windows: vec![None, None],
        };
        let outputs = ["a".to_string(), "b".to_string()];
        let poles = [
            pole(
                15.0,
                vec![Complex64::new(0.0, 2.0), Complex64::new(0.0, -4.0)],
            ),
            pole(
                900.0,
                vec![Complex64::new(3.0, 0.0), Complex64::new(1.5, 1.5)],
            ),
            pole(
                3000.0,
                vec![Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0)],
            ),
        ];
        let m = measured_mode_results(&outputs, &poles, &bands, &mut Vec::new());
        assert_eq!(m.len(), 3);
        assert_eq!((m[0].index, m[0].band.as_deref()), (1, Some("low")));
        assert_eq!(m[1].band.as_deref(), Some("high"));
        assert_eq!(m[2].band, None, "outside every band");
        // Residues j2 and −j4: normalised by the largest, b is 1 and a is −0.5.
        assert_eq!((m[0].shape[1].re, m[0].shape[1].im), (1.0, 0.0));
        assert_eq!((m[0].shape[0].re, m[0].shape[0].im), (-0.5, 0.0));
        assert_eq!(m[1].shape[0].re, 1.0);
        assert_eq!((m[1].shape[1].re, m[1].shape[1].im), (0.5, 0.5));
        // No residue to normalise by: the residues as they are.
        assert_eq!(m[2].shape[0].re, 0.0);
        assert_eq!(
            (m[0].f_std_hz, m[0].zeta_std, m[0].stable_orders),
            (Some(1e-3), None, 7)
        );
    }

    #[test]
    fn a_pole_no_more_damped_than_its_impact_window_is_no_mode() {
        let window = dsp::ExponentialWindow { tau_s: 0.25 };
        let pole = |f_hz: f64, zeta: f64| PhysicalPole {
            f_hz,
            zeta,
            f_std: None,
            zeta_std: None,
            lambda: crate::poles::pole_from_f_zeta(f_hz, zeta),
            stable_orders: 10,
            stable_fraction: 0.5,
            residues: vec![Complex64::new(1.0, 0.0)],
        };
        let bands = PoleBands {
            names: vec!["hits".into()],
            segments: vec![(70.0, 7000.0)],
            weightings: vec![LscfWeighting::PerOutput],
            windows: vec![Some(window)],
        };
        let added = window.zeta_added(5028.0);
        let poles = [
            pole(900.0, 0.0015 + window.zeta_added(900.0)),
            pole(5028.0, 0.5 * added),
            pole(6077.0, 0.0005 + window.zeta_added(6077.0)),
        ];
        let mut warnings = Vec::new();
        let m = measured_mode_results(&["acc".to_string()], &poles, &bands, &mut warnings);
        assert_eq!(m.len(), 2, "{m:?}");
        assert_eq!((m[0].index, m[1].index), (1, 2), "numbered without the gap");
        assert!((m[0].zeta - 0.0015).abs() < 1e-6, "{}", m[0].zeta);
        assert!((m[1].f_hz - 6077.0).abs() < 0.01);
        assert_eq!(warnings.len(), 1);
        assert_eq!(warnings[0].code(), "below-window-damping");
        let text = warnings[0].to_string();
        assert!(text.contains("5028.0000 Hz"), "{text}");
    }

    #[test]
    fn a_softer_link_implies_a_series_attachment() {
        // k_pred = 3, k_fit = 2: 1/2 = 1/3 + 1/k_a, k_a = 6.
        let ka = attachment_stiffness(3.0, 2.0).unwrap();
        assert!((ka - 6.0).abs() < 1e-12);
        assert!((1.0 / 2.0 - (1.0 / 3.0 + 1.0 / ka)).abs() < 1e-15);
        assert_eq!(attachment_stiffness(3.0, 3.0), None);
        assert_eq!(attachment_stiffness(3.0, 4.0), None);
    }
}
