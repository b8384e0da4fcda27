//! `report.html`: one self-contained page (inline CSS and SVG, no scripts, no external resources).
//!
//! The page is a minijinja template (`templates/report.html`, extending `templates/base.html`)
//! filled with a view of [`ReportData`] in which every number is already formatted text; the
//! template only lays it out. Missing values are "—".
use minijinja::Environment;
use serde::Serialize;

use crate::format::{MISSING, opt, pm, pm2, rel_diff_percent, shape_text, sig};
use crate::plots::{self, PlotError};
use crate::report_data::{ChannelPlot, DecayPlot, ReportData};
use crate::verdict::{MODEL_TOLERANCE, Verdict};
use crate::{Error, Exporter, FitParamResult, LinkResult};

const FILE: &str = "report.html";

/// The templates, compiled into the binary.
pub(crate) fn environment() -> Environment<'static> {
    let mut env = Environment::new();
    env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
    for (name, source) in [
        ("base.html", include_str!("../templates/base.html")),
        ("report.html", include_str!("../templates/report.html")),
        ("compare.html", include_str!("../templates/compare.html")),
        ("levels.html", include_str!("../templates/levels.html")),
        ("plan.html", include_str!("../templates/plan.html")),
    ] {
        env.add_template(name, source)
            .expect("the bundled templates parse");
    }
    env
}

/// Renders `template` with `context`, naming `file` in errors.
pub(crate) fn render(
    file: &str,
    template: &str,
    context: &impl Serialize,
) -> Result<Vec<u8>, Error> {
    let env = environment();
    let tmpl = env
        .get_template(template)
        .map_err(|e| template_error(file, &e))?;
    let html = tmpl.render(context).map_err(|e| template_error(file, &e))?;
    Ok(html.into_bytes())
}

fn template_error(file: &str, e: &minijinja::Error) -> Error {
    Error::Serialize {
        file: file.into(),
        message: format!("template: {e:#}"),
    }
}

pub(crate) fn plot_error(file: &str, what: &str, e: PlotError) -> Error {
    Error::Serialize {
        file: file.into(),
        message: format!("{what}: {}", e.0),
    }
}

/// The "modes against excitation level" section of a page: the followed modes (found at two
/// levels at least) with their colours, and the frequency and damping plots (empty strings
/// when no mode was followed).
#[derive(Serialize, Default)]
pub(crate) struct LevelView {
    pub(crate) modes: Vec<LevelModeView>,
    pub(crate) svg_f: String,
    pub(crate) svg_zeta: String,
}

#[derive(Serialize)]
pub(crate) struct LevelModeView {
    index: usize,
    f: String,
    colour: String,
}

impl LevelView {
    /// The section of `tracks`, for the page `file`.
    pub(crate) fn of(file: &str, tracks: &[identify::ModeTrack]) -> Result<LevelView, Error> {
        let followed: Vec<&identify::ModeTrack> =
            tracks.iter().filter(|t| t.points.len() >= 2).collect();
        if followed.is_empty() {
            return Ok(LevelView::default());
        }
        Ok(LevelView {
            svg_f: plots::level_svg(&followed, plots::LevelQuantity::Frequency)
                .map_err(|e| plot_error(file, "frequency against level", e))?,
            svg_zeta: plots::level_svg(&followed, plots::LevelQuantity::Damping)
                .map_err(|e| plot_error(file, "damping against level", e))?,
            modes: followed
                .iter()
                .enumerate()
                .map(|(i, t)| LevelModeView {
                    index: t.index,
                    f: crate::format::sig(t.points[0].f_hz, 5),
                    colour: plots::experiment_css(i),
                })
                .collect(),
        })
    }
}

/// The CSS class of a verdict.
pub(crate) fn verdict_class(v: &Verdict) -> &'static str {
    match v.holds {
        Some(true) => "holds",
        Some(false) => "fails",
        None => "untested",
    }
}

/// The stiffness tolerance as text ("5 %").
pub(crate) fn tolerance_text() -> String {
    format!("{:.0} %", MODEL_TOLERANCE * 100.0)
}

/// The CSS class of a link correction: `bad` outside the tolerance, `ok` inside, empty when missing.
pub(crate) fn correction_class(l: &LinkResult) -> &'static str {
    match l.correction {
        Some(c) if c.is_finite() && (c - 1.0).abs() > MODEL_TOLERANCE => "bad",
        Some(c) if c.is_finite() => "ok",
        _ => "",
    }
}

/// `report.html` of one experiment.
pub struct HtmlReport<'a> {
    data: &'a ReportData,
}

impl<'a> HtmlReport<'a> {
    /// The exporter of `data`.
    pub fn new(data: &'a ReportData) -> Self {
        HtmlReport { data }
    }
}

impl Exporter for HtmlReport<'_> {
    fn file_name(&self) -> &str {
        FILE
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        render(FILE, "report.html", &View::new(self.data)?)
    }
}

#[derive(Serialize)]
struct View {
    version: String,
    experiment: String,
    description: String,
    input_channel: String,
    verdict: String,
    verdict_class: &'static str,
    tolerance: String,
    warnings: Vec<crate::WarningEntry>,
    runs: Vec<RunView>,
    links: Vec<LinkView>,
    modes: Vec<ModeView>,
    measured_modes: Vec<MeasuredModeView>,
    stabilisation: Vec<StabilisationView>,
    channels: Vec<ChannelView>,
    decays: Vec<DecayRowView>,
    decay_plots: Vec<DecayPlotView>,
    distortion: Vec<DistortionView>,
    levels: LevelView,
    excited_colour: String,
    odd_colour: String,
    even_colour: String,
    noise_colour: String,
    violin: Vec<ViolinView>,
    fit: Option<FitView>,
    params: Vec<FitParamView>,
    predicted_colour: String,
    fitted_colour: String,
    violin_colour: String,
    measured_colour: String,
    synthesis_colour: String,
    stable_colour: String,
    /// The stability rules of the diagram, as a phrase ("within 1 % in frequency, …").
    stability_rules: String,
}

#[derive(Serialize)]
struct DistortionView {
    run: String,
    channel: String,
    svg: String,
}

#[derive(Serialize)]
struct StabilisationView {
    band: String,
    svg: String,
}

#[derive(Serialize)]
struct RunView {
    name: String,
    kind: String,
    band: String,
    duration: String,
    rate: String,
    channels: String,
}

#[derive(Serialize)]
struct LinkView {
    name: String,
    k_pred: String,
    k_fit: String,
    correction: String,
    class: &'static str,
    k_attach: String,
    zeta_pred: String,
    zeta_fit: String,
}

#[derive(Serialize)]
struct MeasuredModeView {
    index: usize,
    f: String,
    zeta: String,
    band: String,
    orders: usize,
    shape: String,
}

#[derive(Serialize)]
struct ModeView {
    index: usize,
    f_pred: String,
    f_fit: String,
    f_meas: String,
    fit_vs_pred: String,
    meas_vs_fit: String,
    zeta_pred: String,
    zeta_fit: String,
    zeta_meas: String,
}

#[derive(Serialize)]
struct BandView {
    name: String,
    colour: String,
}

#[derive(Serialize)]
struct ChannelView {
    channel: String,
    info: String,
    bands: Vec<BandView>,
    has_predicted: bool,
    has_fitted: bool,
    has_modes_pred: bool,
    has_modes_fit: bool,
    has_violin: bool,
    has_synthesis: bool,
    models_through_window: bool,
    svg: String,
}

#[derive(Serialize)]
struct DecayRowView {
    run: String,
    channel: String,
    f: String,
    zeta: String,
    method: String,
}

#[derive(Serialize)]
struct EstimateView {
    method: String,
    zeta: String,
    passed: &'static str,
    class: &'static str,
}

#[derive(Serialize)]
struct DecayPlotView {
    run: String,
    channel: String,
    f: String,
    anchor: String,
    svg_time: String,
    svg_zeta: String,
    estimates: Vec<EstimateView>,
}

#[derive(Serialize)]
struct ViolinView {
    link: String,
    order: String,
    f_pred: String,
    f_meas: String,
    meas_vs_pred: String,
    zeta: String,
    coupling: String,
}

#[derive(Serialize)]
struct FitView {
    converged: &'static str,
    class: &'static str,
    iterations: u32,
    cost: String,
    rms: String,
}

#[derive(Serialize)]
struct FitParamView {
    name: String,
    nominal: String,
    value: String,
    factor: String,
    at_bound: &'static str,
    class: &'static str,
}

/// One row of the fitted-parameter table: nominal, value ± σ and factor ± σ with σ to two
/// significant digits, and "at bound" (marked) where the fit ended on a bound.
fn fit_param_view(p: &FitParamResult) -> FitParamView {
    FitParamView {
        name: p.name.clone(),
        nominal: sig(p.nominal, K_DIGITS),
        value: pm2(p.value, p.std, K_DIGITS),
        factor: pm2(p.factor, p.factor_std, C_DIGITS),
        at_bound: if p.at_bound { "at bound" } else { "" },
        class: if p.at_bound { "text bad" } else { "text" },
    }
}

/// Significant digits: frequencies 4, damping ratios 3, stiffnesses 4, corrections 3.
const F_DIGITS: usize = 4;
const ZETA_DIGITS: usize = 3;
const K_DIGITS: usize = 4;
const C_DIGITS: usize = 3;

/// The systematic part of a σ is shown when it is at least this share of it (a hundredth of the
/// variance): a smaller part does not change the σ's digits.
pub(crate) const SYSTEMATIC_SHOWN: f64 = 0.1;

/// The correction and ζ cells of a link row: value ± σ, and when the fit held parameters known
/// only to ±σ (uncertain masses, violin orders it could not measure) the systematic part of σ
/// beside it if it reaches [`SYSTEMATIC_SHOWN`] of σ (then both deviations to two significant
/// digits, so that they compare).
pub(crate) fn link_row_cells(l: &LinkResult) -> (String, String) {
    let cell = |value: Option<f64>, std: Option<f64>, sys: Option<f64>, digits: usize| match (
        value, sys,
    ) {
        (Some(_), Some(s)) if s.is_finite() && std.is_some_and(|sd| s >= SYSTEMATIC_SHOWN * sd) => {
            format!("{} (systematic {})", pm2(value, std, digits), sig(s, 2))
        }
        _ => pm(value, std, digits),
    };
    (
        cell(
            l.correction,
            l.correction_std,
            l.correction_std_systematic,
            C_DIGITS,
        ),
        cell(
            l.zeta_fit,
            l.zeta_fit_std,
            l.zeta_fit_std_systematic,
            ZETA_DIGITS,
        ),
    )
}

impl View {
    fn new(d: &ReportData) -> Result<Self, Error> {
        let s = &d.summary;
        let verdict = Verdict::from_summary(s);
        let runs = d
            .header
            .runs
            .iter()
            .map(|r| RunView {
                name: r.name.clone(),
                kind: r.kind.clone(),
                band: r.band_hz.map_or(MISSING.to_string(), |[a, b]| {
                    format!("{} – {}", sig(a, 3), sig(b, 3))
                }),
                duration: sig(r.duration_s, 3),
                rate: sig(r.sample_rate_hz, 4),
                channels: r.channels.join(", "),
            })
            .collect();
        let links = s
            .links
            .iter()
            .map(|l| {
                let (correction, zeta_fit) = link_row_cells(l);
                LinkView {
                    name: l.name.clone(),
                    k_pred: opt(l.k_pred_n_per_m, K_DIGITS),
                    k_fit: opt(l.k_fit_n_per_m, K_DIGITS),
                    correction,
                    class: correction_class(l),
                    k_attach: opt(l.k_attach_n_per_m, 3),
                    zeta_pred: opt(l.zeta_pred, ZETA_DIGITS),
                    zeta_fit,
                }
            })
            .collect();
        let modes = s
            .modes
            .iter()
            .map(|m| ModeView {
                index: m.index,
                f_pred: opt(m.f_pred_hz, F_DIGITS),
                f_fit: opt(m.f_fit_hz, F_DIGITS),
                f_meas: opt(m.f_meas_hz, F_DIGITS),
                fit_vs_pred: rel_diff_percent(m.f_fit_hz, m.f_pred_hz),
                meas_vs_fit: rel_diff_percent(m.f_meas_hz, m.f_fit_hz),
                zeta_pred: opt(m.zeta_pred, ZETA_DIGITS),
                zeta_fit: opt(m.zeta_fit, ZETA_DIGITS),
                zeta_meas: opt(m.zeta_meas, ZETA_DIGITS),
            })
            .collect();
        let measured_modes = s
            .measured_modes
            .iter()
            .map(|m| MeasuredModeView {
                index: m.index,
                f: pm2(Some(m.f_hz), m.f_std_hz, F_DIGITS),
                zeta: pm2(Some(m.zeta), m.zeta_std, ZETA_DIGITS),
                band: m.band.clone().unwrap_or_else(|| MISSING.into()),
                orders: m.stable_orders,
                shape: shape_text(&m.shape),
            })
            .collect();
        let channels = d
            .channels
            .iter()
            .map(|ch| channel_view(d, ch))
            .collect::<Result<Vec<_>, Error>>()?;
        let stabilisation = stabilisation_views(d)?;
        let decays = s
            .decays
            .iter()
            .map(|x| DecayRowView {
                run: x.run.clone(),
                channel: x.channel.clone(),
                f: opt(x.f_hz, F_DIGITS),
                zeta: pm(x.zeta, x.zeta_std, ZETA_DIGITS),
                method: x.method.clone().unwrap_or_else(|| MISSING.into()),
            })
            .collect();
        let decay_plots = d
            .decays
            .iter()
            .map(decay_view)
            .collect::<Result<Vec<_>, Error>>()?;
        let distortion = d
            .distortion
            .iter()
            .map(|p| {
                let what = format!("distortion plot of {}/{}", p.run, p.channel);
                Ok(DistortionView {
                    run: p.run.clone(),
                    channel: p.channel.clone(),
                    svg: plots::distortion_svg(p).map_err(|e| plot_error(FILE, &what, e))?,
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        let violin = s
            .violin
            .iter()
            .map(|v| ViolinView {
                link: v.link.clone().unwrap_or_else(|| "unexplained".into()),
                order: v.order.map_or(MISSING.to_string(), |o| o.to_string()),
                f_pred: opt(v.f_pred_hz, F_DIGITS),
                f_meas: pm2(v.f_meas_hz, v.f_meas_std_hz, F_DIGITS),
                meas_vs_pred: rel_diff_percent(v.f_meas_hz, v.f_pred_hz),
                zeta: pm2(v.zeta_meas, v.zeta_meas_std, ZETA_DIGITS),
                coupling: pm2(v.coupling, v.coupling_std, ZETA_DIGITS),
            })
            .collect();
        let fit = s.fit.as_ref().map(|f| FitView {
            converged: if f.converged { "yes" } else { "no" },
            class: if f.converged { "ok" } else { "bad" },
            iterations: f.iterations,
            cost: sig(f.cost, 4),
            rms: sig(f.rms_log_residual, 3),
        });
        let params = s
            .fit
            .iter()
            .flat_map(|f| &f.params)
            .map(fit_param_view)
            .collect();
        Ok(View {
            version: d.version.clone(),
            experiment: s.experiment.clone(),
            description: d.header.description.clone(),
            input_channel: d.header.input_channel.clone(),
            verdict_class: verdict_class(&verdict),
            verdict: verdict.text,
            tolerance: tolerance_text(),
            warnings: s.warnings.clone(),
            runs,
            links,
            modes,
            measured_modes,
            stabilisation,
            channels,
            decays,
            decay_plots,
            distortion,
            levels: LevelView::of(FILE, &s.level_dependence)?,
            excited_colour: plots::css(plots::DISTORTION_COLOURS[0]),
            odd_colour: plots::css(plots::DISTORTION_COLOURS[1]),
            even_colour: plots::css(plots::DISTORTION_COLOURS[2]),
            noise_colour: plots::css(plots::DISTORTION_COLOURS[3]),
            violin,
            fit,
            params,
            predicted_colour: plots::css(plots::PREDICTED),
            fitted_colour: plots::css(plots::FITTED),
            violin_colour: plots::css(plots::VIOLIN),
            measured_colour: plots::band_css(0),
            synthesis_colour: plots::css(plots::SYNTHESIS),
            stable_colour: plots::css(plots::STABLE),
            stability_rules: stability_rules(&identify::PolesConfig::default()),
        })
    }
}

/// The stability rules of the stabilisation diagram as the report states them. The measured
/// modes are estimated with the defaults of [`identify::PolesConfig`].
fn stability_rules(cfg: &identify::PolesConfig) -> String {
    format!(
        "within {:.0} % in frequency, {:.0} % in damping and a MAC of at least {:.2} in shape",
        100.0 * cfg.stable_df_rel,
        100.0 * cfg.stable_dzeta_rel,
        cfg.stable_mac
    )
}

fn channel_view(d: &ReportData, ch: &ChannelPlot) -> Result<ChannelView, Error> {
    let m = &ch.measured;
    let n = m.f_hz.len();
    for (column, len) in [
        ("re", m.re.len()),
        ("im", m.im.len()),
        ("rel_err", m.rel_err.len()),
        ("coherence", m.coherence.len()),
        ("band_of_line", m.band_of_line.len()),
    ] {
        if len != n {
            return Err(Error::ColumnLength {
                file: FILE.into(),
                channel: ch.channel.clone(),
                band: "measured".into(),
                column,
                expected: n,
                got: len,
            });
        }
    }
    for (band, c) in [
        ("predicted", &ch.predicted),
        ("fitted", &ch.fitted),
        ("synthesized", &ch.synthesized),
    ] {
        if let Some(c) = c {
            for (column, len) in [("re", c.re.len()), ("im", c.im.len())] {
                if len != c.f_hz.len() {
                    return Err(Error::ColumnLength {
                        file: FILE.into(),
                        channel: ch.channel.clone(),
                        band: band.into(),
                        column,
                        expected: c.f_hz.len(),
                        got: len,
                    });
                }
            }
        }
    }
    let svg = plots::bode_svg(ch)
        .map_err(|e| plot_error(FILE, &format!("Bode plot of {}", ch.channel), e))?;
    let summary = d.summary.frf.iter().find(|f| f.channel == ch.channel);
    let info = match summary {
        Some(f) => format!(
            "{} lines from {} to {} Hz, stitched from {}; median coherence {}.",
            f.n_lines,
            sig(f.f_min_hz, F_DIGITS),
            sig(f.f_max_hz, F_DIGITS),
            if f.bands.is_empty() {
                MISSING.to_string()
            } else {
                f.bands.join(", ")
            },
            opt(f.median_coherence, 3)
        ),
        None => format!("{n} lines."),
    };
    let info = match summary.and_then(|f| f.synthesis_error.zip(f.synthesis_correlation)) {
        Some((error, correlation)) => format!(
            "{info} Modal synthesis from the measured modes: error {} %, correlation {} %.",
            sig(100.0 * error, 2),
            sig(100.0 * correlation, 4)
        ),
        None => info,
    };
    Ok(ChannelView {
        channel: ch.channel.clone(),
        info,
        bands: m
            .bands
            .iter()
            .enumerate()
            .map(|(i, name)| BandView {
                name: name.clone(),
                colour: plots::band_css(i),
            })
            .collect(),
        has_predicted: ch.predicted.is_some(),
        has_fitted: ch.fitted.is_some(),
        has_modes_pred: !ch.modes_pred_hz.is_empty(),
        has_modes_fit: !ch.modes_fit_hz.is_empty(),
        has_violin: !ch.violin_hz.is_empty(),
        has_synthesis: ch.synthesized.is_some(),
        models_through_window: ch.models_through_window
            && (ch.predicted.is_some() || ch.fitted.is_some() || ch.synthesized.is_some()),
        svg,
    })
}

/// One stabilisation diagram per band of the estimate, in the order the bands were estimated,
/// with the measured modes inside the band marked; behind it the mean over the channels of
/// |H| normalised to each channel's largest, in dB (a plotting transform of the measured
/// curves).
fn stabilisation_views(d: &ReportData) -> Result<Vec<StabilisationView>, Error> {
    let mut bands: Vec<(f64, f64)> = Vec::new();
    for o in &d.stabilisation {
        if !bands.contains(&o.band_hz) {
            bands.push(o.band_hz);
        }
    }
    let background = mean_normalised_db(&d.channels);
    bands
        .into_iter()
        .map(|band| {
            let orders: Vec<&identify::StabilisationOrder> = d
                .stabilisation
                .iter()
                .filter(|o| o.band_hz == band)
                .collect();
            let selected: Vec<f64> = d
                .summary
                .measured_modes
                .iter()
                .map(|m| m.f_hz)
                .filter(|&f| f >= band.0 && f <= band.1)
                .collect();
            let title = format!("{} – {} Hz", sig(band.0, F_DIGITS), sig(band.1, F_DIGITS));
            let svg = plots::stabilisation_svg(band, &orders, &selected, &background)
                .map_err(|e| plot_error(FILE, &format!("stabilisation diagram {title}"), e))?;
            Ok(StabilisationView { band: title, svg })
        })
        .collect()
}

/// `(f, dB)` of the mean over the channels of `|H|/max|H|` at the lines of the first channel
/// (the channels of a report share the analysis lines; one that does not is left out).
fn mean_normalised_db(channels: &[ChannelPlot]) -> Vec<(f64, f64)> {
    let Some(first) = channels.first() else {
        return Vec::new();
    };
    let f = &first.measured.f_hz;
    let mut sum = vec![0.0; f.len()];
    let mut n = 0usize;
    for ch in channels.iter().filter(|c| c.measured.f_hz == *f) {
        let m = &ch.measured;
        let mag: Vec<f64> = m.re.iter().zip(&m.im).map(|(r, i)| r.hypot(*i)).collect();
        let top = mag
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if top > 0.0 {
            for (s, v) in sum.iter_mut().zip(&mag) {
                *s += v / top;
            }
            n += 1;
        }
    }
    if n == 0 {
        return Vec::new();
    }
    f.iter()
        .zip(sum)
        .map(|(&f, s)| (f, 20.0 * (s / n as f64).log10()))
        .filter(|p| p.1.is_finite())
        .collect()
}

fn decay_view(d: &DecayPlot) -> Result<DecayPlotView, Error> {
    let what = format!("decay plot of {}/{}", d.run, d.channel);
    let f = crate::format::opt(d.f_hz, F_DIGITS);
    Ok(DecayPlotView {
        run: d.run.clone(),
        channel: d.channel.clone(),
        anchor: match d.f_hz {
            Some(hz) => format!("{}-{}-{:.0}mHz", d.run, d.channel, hz * 1e3),
            None => format!("{}-{}", d.run, d.channel),
        },
        f,
        svg_time: plots::decay_svg(d).map_err(|e| plot_error(FILE, &what, e))?,
        svg_zeta: plots::zeta_amplitude_svg(d).map_err(|e| plot_error(FILE, &what, e))?,
        estimates: d
            .estimates
            .iter()
            .map(|e| EstimateView {
                method: e.method.clone(),
                zeta: pm(e.zeta, e.zeta_std, ZETA_DIGITS),
                passed: if e.passed { "yes" } else { "no" },
                class: if e.passed { "ok" } else { "bad" },
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_with_uncertain_masses_shows_the_systematic_part() {
        let mut l = LinkResult {
            correction: Some(0.7012),
            correction_std: Some(0.014),
            zeta_fit: Some(0.01),
            zeta_fit_std: Some(0.0002),
            ..Default::default()
        };
        let (c, z) = link_row_cells(&l);
        assert!(
            !c.contains("systematic") && !z.contains("systematic"),
            "{c} {z}"
        );
        l.correction_std_systematic = Some(0.0139);
        l.zeta_fit_std_systematic = Some(0.00019);
        let (c, z) = link_row_cells(&l);
        // Both deviations to two significant digits, so that they compare: ± 0.014, of which
        // 0.014 systematic.
        assert!(c.ends_with("± 0.014 (systematic 0.014)"), "{c}");
        assert!(
            z.ends_with(&format!("(systematic {})", sig(0.00019, 2))),
            "{z}"
        );
        // A part under a tenth of σ is not shown.
        l.correction_std_systematic = Some(0.0013);
        assert!(!link_row_cells(&l).0.contains("systematic"));
        // Withheld values carry no systematic part.
        l.correction_std_systematic = Some(0.0139);
        l.correction = None;
        assert!(!link_row_cells(&l).0.contains("systematic"));
    }
}
