//! SVG figures drawn with plotters (SVG backend, no font files: text is written as `<text>`
//! elements and laid out by the browser).
//!
//! The only arithmetic here is the plotting transform: |H| in dB (20·log₁₀|H|), phase in degrees
//! (wrapped to (−180°, 180°]), the ±1σ band |H|·(1 ± ε), and min/max decimation of long time
//! histories to the pixel width.
use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;

use identify::StabilisationOrder;

use dsp::LineClass;

use crate::report_data::{ChannelPlot, DecayPlot, DistortionPlot, ModelCurve};

/// A plotting failure, with the backend's message.
#[derive(Debug)]
pub(crate) struct PlotError(pub(crate) String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError(e.to_string())
    }
}

type Plot<T> = Result<T, PlotError>;

/// Colours of the stitched bands, in legend order (colour-blind-safe Okabe–Ito hues).
const BAND_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(120, 94, 240),
];
/// The predicted (design) model: dashed, dark grey.
pub(crate) const PREDICTED: RGBColor = RGBColor(60, 60, 60);
/// The fitted model: solid vermilion.
pub(crate) const FITTED: RGBColor = RGBColor(213, 94, 0);
/// Violin-mode markers.
pub(crate) const VIOLIN: RGBColor = RGBColor(150, 40, 150);
/// The modal synthesis (the FRF rebuilt from the measured modes): dotted crimson.
pub(crate) const SYNTHESIS: RGBColor = RGBColor(160, 20, 60);
/// Poles stable in frequency, damping and shape, and the chosen modes, in the stabilisation
/// diagram.
pub(crate) const STABLE: RGBColor = RGBColor(0, 114, 178);
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
const FONT: &str = "sans-serif";

/// The colour of band `i` as CSS `#rrggbb`.
pub(crate) fn band_css(i: usize) -> String {
    css(band_colour(i))
}

/// A colour as CSS `#rrggbb`.
pub(crate) fn css(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

fn band_colour(i: usize) -> RGBColor {
    BAND_COLOURS[i % BAND_COLOURS.len()]
}

/// Makes the figure scale with the page: plotters writes fixed `width`/`height` attributes beside
/// its `viewBox`; the page's CSS sets the displayed width.
pub(crate) fn finish(buf: String) -> String {
    buf.replacen(
        "<svg ",
        "<svg class=\"figure\" preserveAspectRatio=\"xMinYMin meet\" ",
        1,
    )
}

/// A logarithmic axis over `lo..hi` whose labelled (bold) points are chosen here: 1, 2 and
/// 5 × 10ⁿ, or every 1…9 × 10ⁿ when the axis spans less than a factor 20, so that a narrow
/// band (the F-16's 2–15 Hz) is labelled too (plotters' own log axis starts its points at the
/// first power of ten inside the range); light lines at every 1…9 × 10ⁿ.
fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let (bold, light) = log_points(lo, hi);
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// The bold and the light points of [`log_axis`].
fn log_points(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (bold, light);
    }
    let narrow = hi / lo < 20.0;
    for exp in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
        let decade = 10f64.powi(exp);
        for m in 1..=9 {
            let v = m as f64 * decade;
            if v < lo * (1.0 - 1e-9) || v > hi * (1.0 + 1e-9) {
                continue;
            }
            if narrow || matches!(m, 1 | 2 | 5) {
                bold.push(v);
            } else {
                light.push(v);
            }
        }
    }
    (bold, light)
}

/// A log-axis tick label: the value, without trailing zeros.
fn log_tick(v: &f64) -> String {
    if *v <= 0.0 {
        return String::new();
    }
    if *v >= 1.0 {
        format!("{}", v.round())
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').to_string()
    }
}

fn lin_tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.replace('-', "−")
    }
}

/// Tick labels for a linear axis over `lo..hi`: as many decimals as the finest tick spacing
/// plotters picks (at least a twentieth of the span) needs to tell neighbours apart, and exactly 0 for values that are zero up to
/// rounding (no `1.4 × 10⁻¹⁷` at the origin).
fn span_ticks(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = ((hi - lo).abs() / 20.0).max(f64::MIN_POSITIVE);
    let decimals = (-step.log10().floor() as i32).clamp(0, 12) as usize;
    move |v: &f64| {
        if v.abs() < 1e-3 * step {
            return "0".into();
        }
        let exp = v.abs().log10().floor() as i32;
        if !(-4..6).contains(&exp) {
            return crate::format::sig(*v, (exp + decimals as i32 + 1).clamp(1, 6) as usize);
        }
        format!("{v:.decimals$}").replace('-', "−")
    }
}

fn magnitude_db(re: f64, im: f64) -> f64 {
    20.0 * re.hypot(im).log10()
}

fn phase_deg(re: f64, im: f64) -> f64 {
    im.atan2(re).to_degrees()
}

/// Unwraps a phase curve (degrees): each step is taken modulo 360° into (−180°, 180°].
fn unwrap_deg(points: &mut [(f64, f64)]) {
    let mut offset = 0.0;
    for i in 1..points.len() {
        let raw = points[i].1 + offset;
        let step = raw - points[i - 1].1;
        let k = ((step + 180.0) / 360.0).floor();
        offset -= 360.0 * k;
        points[i].1 = raw - 360.0 * k;
    }
}

/// Unwraps a measured phase curve (degrees) across its `trusted` lines only: every line is put
/// on the branch nearest the last trusted line before it (the previous line until one is
/// trusted), and only trusted lines move that reference. A noise-dominated line is then drawn
/// within 180° of the curve and never carries the curve to another branch. With every line
/// trusted it is [`unwrap_deg`].
fn unwrap_deg_trusted(points: &mut [(f64, f64)], trusted: &[bool]) {
    let mut reference: Option<(f64, bool)> = None;
    for (p, &t) in points.iter_mut().zip(trusted) {
        if let Some((r, _)) = reference {
            let k = ((p.1 - r + 180.0) / 360.0).floor();
            p.1 -= 360.0 * k;
        }
        if t || !matches!(reference, Some((_, true))) {
            reference = Some((p.1, t));
        }
    }
}

/// Lines whose coherence is at least this are trusted in the phase plot: they set the phase's
/// branch and the plotted range.
const PHASE_COHERENCE_MIN: f64 = 0.5;

/// Splits a curve into runs of consecutive finite points inside `lo..=hi`, so nothing is drawn
/// along the plot edge.
fn inside_segments(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for p in points {
        if p.1.is_finite() && p.1 >= lo && p.1 <= hi {
            current.push(*p);
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// Runs of consecutive lines that share a band: `(band, first, end)` with `end` exclusive.
fn band_runs(band_of_line: &[usize], n: usize) -> Vec<(usize, usize, usize)> {
    let band = |i: usize| band_of_line.get(i).copied().unwrap_or(0);
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=n {
        if i == n || band(i) != band(start) {
            runs.push((band(start), start, i));
            start = i;
        }
    }
    runs
}

/// The positive frequency range spanned by every curve of the channel.
fn frequency_range(ch: &ChannelPlot) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let curves = [
        Some(&ch.measured.f_hz),
        ch.predicted.as_ref().map(|c| &c.f_hz),
        ch.fitted.as_ref().map(|c| &c.f_hz),
        ch.synthesized.as_ref().map(|c| &c.f_hz),
    ];
    for f in curves.into_iter().flatten().flatten() {
        if *f > 0.0 && f.is_finite() {
            lo = lo.min(*f);
            hi = hi.max(*f);
        }
    }
    if !lo.is_finite() || hi <= lo {
        (1.0, 1000.0)
    } else {
        (lo, hi)
    }
}

fn model_points(c: &ModelCurve, f: impl Fn(f64, f64) -> f64) -> Vec<(f64, f64)> {
    c.f_hz
        .iter()
        .zip(c.re.iter().zip(&c.im))
        .filter(|(x, _)| **x > 0.0)
        .map(|(x, (r, i))| (*x, f(*r, *i)))
        .filter(|p| p.1.is_finite())
        .collect()
}

/// The Bode magnitude, phase and coherence of one channel, stacked on a shared log-frequency axis.
pub(crate) fn bode_svg(ch: &ChannelPlot) -> Plot<String> {
    const W: u32 = 1100;
    const H_MAG: u32 = 400;
    const H_PHASE: u32 = 230;
    const H_COH: u32 = 210;
    let mut buf = String::new();
    {
        let root =
            SVGBackend::with_string(&mut buf, (W, H_MAG + H_PHASE + H_COH)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_by_breakpoints([] as [u32; 0], [H_MAG, H_MAG + H_PHASE]);
        let (f_lo, f_hi) = frequency_range(ch);
        let m = &ch.measured;
        let n = m.f_hz.len();
        let runs = band_runs(&m.band_of_line, n);

        // Magnitude.
        let mag: Vec<f64> = (0..n).map(|i| magnitude_db(m.re[i], m.im[i])).collect();
        let upper: Vec<f64> = (0..n)
            .map(|i| mag[i] + 20.0 * (1.0 + m.rel_err[i].max(0.0)).log10())
            .collect();
        let pred_mag = ch
            .predicted
            .as_ref()
            .map(|c| model_points(c, magnitude_db))
            .unwrap_or_default();
        let fit_mag = ch
            .fitted
            .as_ref()
            .map(|c| model_points(c, magnitude_db))
            .unwrap_or_default();
        let syn_mag = ch
            .synthesized
            .as_ref()
            .map(|c| model_points(c, magnitude_db))
            .unwrap_or_default();
        // Every measured line is shown; the models may reach 20 dB below the lowest measured line
        // (deep anti-resonances would otherwise squash the data), or 200 dB below the peak when
        // nothing was measured.
        let meas_range = finite_range(mag.iter().copied());
        let model_range =
            finite_range(pred_mag.iter().chain(&fit_mag).chain(&syn_mag).map(|p| p.1));
        let (y_lo, y_hi) = match (meas_range, model_range) {
            (Some((ml, mh)), Some((pl, ph))) => (ml.min(pl.max(ml - 20.0)), mh.max(ph)),
            (Some(r), None) => r,
            (None, Some((pl, ph))) => (pl.max(ph - 200.0), ph),
            (None, None) => (-60.0, 20.0),
        };
        let (y_lo, y_hi) = (
            10.0 * ((y_lo - 5.0) / 10.0).floor(),
            10.0 * ((y_hi + 5.0) / 10.0).ceil(),
        );
        let lower: Vec<f64> = (0..n)
            .map(|i| {
                let factor = 1.0 - m.rel_err[i].max(0.0);
                if factor > 0.0 {
                    (mag[i] + 20.0 * factor.log10()).max(y_lo)
                } else {
                    y_lo
                }
            })
            .collect();
        let mut chart = ChartBuilder::on(&panels[0])
            .margin_top(12)
            .margin_right(24)
            .x_label_area_size(0)
            .y_label_area_size(72)
            .build_cartesian_2d(log_axis(f_lo, f_hi), y_lo..y_hi)?;
        chart
            .configure_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_label_formatter(&log_tick)
            .y_label_formatter(&lin_tick)
            .y_desc("|H| (dB)")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        draw_mode_markers(&mut chart, ch, y_lo, y_hi)?;
        for &(b, s, e) in &runs {
            let colour = band_colour(b);
            let mut poly: Vec<(f64, f64)> = (s..e)
                .map(|i| (m.f_hz[i], upper[i].clamp(y_lo, y_hi)))
                .collect();
            poly.extend((s..e).rev().map(|i| (m.f_hz[i], lower[i])));
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                colour.mix(0.22).filled(),
            )))?;
        }
        for seg in inside_segments(&pred_mag, y_lo, y_hi) {
            chart.draw_series(DashedLineSeries::new(seg, 9, 5, PREDICTED.stroke_width(2)))?;
        }
        for seg in inside_segments(&fit_mag, y_lo, y_hi) {
            chart.draw_series(LineSeries::new(seg, FITTED.stroke_width(2)))?;
        }
        for seg in inside_segments(&syn_mag, y_lo, y_hi) {
            chart.draw_series(DashedLineSeries::new(seg, 3, 3, SYNTHESIS.stroke_width(2)))?;
        }
        for &(b, s, e) in &runs {
            let colour = band_colour(b);
            let pts: Vec<(f64, f64)> = (s..e).map(|i| (m.f_hz[i], mag[i])).collect();
            for seg in inside_segments(&pts, y_lo, y_hi) {
                chart.draw_series(LineSeries::new(seg, colour.mix(0.35).stroke_width(1)))?;
            }
            chart.draw_series(
                pts.iter()
                    .step_by(marker_step(n))
                    .filter(|p| p.1 >= y_lo && p.1 <= y_hi)
                    .map(|p| Circle::new(*p, 2, colour.filled())),
            )?;
        }
        let violin_y = y_hi - (y_hi - y_lo) * 0.03;
        chart.draw_series(
            ch.violin_hz
                .iter()
                .filter(|f| **f >= f_lo && **f <= f_hi)
                .map(|f| TriangleMarker::new((*f, violin_y), 6, VIOLIN.filled())),
        )?;

        // Phase, unwrapped across the coherent lines (γ² ≥ PHASE_COHERENCE_MIN). The range covers
        // the models and the coherent measured lines; noise-dominated lines outside it are not
        // drawn.
        let mut meas_phase: Vec<(f64, f64)> = (0..n)
            .map(|i| (m.f_hz[i], phase_deg(m.re[i], m.im[i])))
            .collect();
        let trusted: Vec<bool> = m
            .coherence
            .iter()
            .map(|&g| g >= PHASE_COHERENCE_MIN)
            .collect();
        unwrap_deg_trusted(&mut meas_phase, &trusted);
        let model_phase = |c: &Option<ModelCurve>| {
            let mut p = c
                .as_ref()
                .map(|c| model_points(c, phase_deg))
                .unwrap_or_default();
            unwrap_deg(&mut p);
            p
        };
        let (pred_phase, fit_phase) = (model_phase(&ch.predicted), model_phase(&ch.fitted));
        let mut syn_phase = model_phase(&ch.synthesized);
        // Start the measured curve on the same branch as a model at its first line.
        if let (Some(first), Some(reference)) = (
            meas_phase.first().copied(),
            fit_phase.first().or(pred_phase.first()),
        ) {
            let shift = 360.0 * ((reference.1 - first.1) / 360.0).round();
            meas_phase.iter_mut().for_each(|p| p.1 += shift);
        }
        // The synthesis is drawn on the measured curve's branch at its first line.
        if let (Some(first), Some(reference)) = (syn_phase.first().copied(), meas_phase.first()) {
            let shift = 360.0 * ((reference.1 - first.1) / 360.0).round();
            syn_phase.iter_mut().for_each(|p| p.1 += shift);
        }
        let coherent = (0..n).filter(|&i| trusted[i]).map(|i| meas_phase[i].1);
        let (p_lo, p_hi) = finite_range(
            pred_phase
                .iter()
                .chain(&fit_phase)
                .chain(&syn_phase)
                .map(|p| p.1)
                .chain(coherent),
        )
        .unwrap_or((-180.0, 180.0));
        let (p_lo, p_hi) = (
            90.0 * ((p_lo - 20.0) / 90.0).floor(),
            90.0 * ((p_hi + 20.0) / 90.0).ceil(),
        );
        let mut chart = ChartBuilder::on(&panels[1])
            .margin_top(6)
            .margin_right(24)
            .x_label_area_size(0)
            .y_label_area_size(72)
            .build_cartesian_2d(log_axis(f_lo, f_hi), p_lo..p_hi)?;
        chart
            .configure_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_label_formatter(&log_tick)
            .y_labels(6)
            .y_label_formatter(&lin_tick)
            .y_desc("phase (°)")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        draw_mode_markers(&mut chart, ch, p_lo, p_hi)?;
        for seg in inside_segments(&pred_phase, p_lo, p_hi) {
            chart.draw_series(DashedLineSeries::new(seg, 9, 5, PREDICTED.stroke_width(2)))?;
        }
        for seg in inside_segments(&fit_phase, p_lo, p_hi) {
            chart.draw_series(LineSeries::new(seg, FITTED.stroke_width(2)))?;
        }
        for seg in inside_segments(&syn_phase, p_lo, p_hi) {
            chart.draw_series(DashedLineSeries::new(seg, 3, 3, SYNTHESIS.stroke_width(2)))?;
        }
        for &(b, s, e) in &runs {
            let colour = band_colour(b);
            for seg in inside_segments(&meas_phase[s..e], p_lo, p_hi) {
                chart.draw_series(LineSeries::new(seg, colour.mix(0.35).stroke_width(1)))?;
            }
            chart.draw_series(
                meas_phase[s..e]
                    .iter()
                    .step_by(marker_step(n))
                    .filter(|p| p.1 >= p_lo && p.1 <= p_hi)
                    .map(|p| Circle::new(*p, 2, colour.filled())),
            )?;
        }

        // Coherence.
        let mut chart = ChartBuilder::on(&panels[2])
            .margin_top(6)
            .margin_right(24)
            .margin_bottom(6)
            .x_label_area_size(46)
            .y_label_area_size(72)
            .build_cartesian_2d(log_axis(f_lo, f_hi), 0.0..1.05)?;
        chart
            .configure_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_label_formatter(&log_tick)
            .y_labels(6)
            .y_label_formatter(&lin_tick)
            .x_desc("frequency (Hz)")
            .y_desc("coherence γ²")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        draw_mode_markers(&mut chart, ch, 0.0, 1.05)?;
        for &(b, s, e) in &runs {
            let pts: Vec<(f64, f64)> = (s..e).map(|i| (m.f_hz[i], m.coherence[i])).collect();
            chart.draw_series(LineSeries::new(pts, band_colour(b).stroke_width(2)))?;
        }
        root.present()?;
    }
    Ok(finish(buf))
}

/// The stabilisation diagram of one band: every pole of every model order at its frequency
/// (log axis) and order, a filled circle when stable in frequency, damping and shape, an open one
/// when stable in frequency but not in all three, a grey dot otherwise; the chosen modes as vertical lines; and, in
/// light grey behind them, `background` (frequency, dB): the mean normalised |H| of the
/// channels, its part inside the band scaled to the order axis (its own scale is not drawn).
pub(crate) fn stabilisation_svg(
    band_hz: (f64, f64),
    orders: &[&StabilisationOrder],
    selected_hz: &[f64],
    background: &[(f64, f64)],
) -> Plot<String> {
    const W: u32 = 1100;
    const H: u32 = 420;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE)?;
        let (f_lo, f_hi) = if band_hz.0 > 0.0 && band_hz.1 > band_hz.0 {
            band_hz
        } else {
            (1.0, 1000.0)
        };
        let top = orders.iter().map(|o| o.order).max().unwrap_or(1) as f64 + 2.0;
        let mut chart = ChartBuilder::on(&root)
            .margin_top(12)
            .margin_right(24)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d(log_axis(f_lo, f_hi), 0.0..top)?;
        chart
            .configure_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_label_formatter(&log_tick)
            .y_label_formatter(&lin_tick)
            .x_desc("frequency (Hz)")
            .y_desc("model order")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        // The band's own part of the curve, scaled to its own range.
        let inside: Vec<(f64, f64)> = background
            .iter()
            .copied()
            .filter(|p| p.0 >= f_lo && p.0 <= f_hi && p.1.is_finite())
            .collect();
        if let Some((lo, hi)) = finite_range(inside.iter().map(|p| p.1))
            && hi > lo
        {
            let scaled: Vec<(f64, f64)> = inside
                .iter()
                .map(|p| (p.0, 1.0 + (top - 2.0) * (p.1 - lo) / (hi - lo)))
                .collect();
            chart.draw_series(LineSeries::new(
                scaled,
                RGBColor(150, 150, 150).stroke_width(1),
            ))?;
        }
        for &f in selected_hz.iter().filter(|f| **f >= f_lo && **f <= f_hi) {
            chart.draw_series(LineSeries::new(
                [(f, 0.0), (f, top)],
                STABLE.mix(0.5).stroke_width(2),
            ))?;
        }
        // Three series: poles stable in f, ζ and shape, in f but not in all three, and the others.
        let (mut both, mut f_only, mut other) = (Vec::new(), Vec::new(), Vec::new());
        for o in orders {
            for p in o.poles.iter().filter(|p| p.f_hz >= f_lo && p.f_hz <= f_hi) {
                let at = (p.f_hz, o.order as f64);
                if p.is_stable() {
                    both.push(at);
                } else if p.stable_f {
                    f_only.push(at);
                } else {
                    other.push(at);
                }
            }
        }
        chart.draw_series(
            other
                .into_iter()
                .map(|at| Circle::new(at, 1, RGBColor(140, 140, 140).filled())),
        )?;
        chart.draw_series(
            f_only
                .into_iter()
                .map(|at| Circle::new(at, 3, STABLE.stroke_width(1))),
        )?;
        chart.draw_series(
            both.into_iter()
                .map(|at| Circle::new(at, 3, STABLE.filled())),
        )?;
    }
    Ok(finish(buf))
}

/// At most about 400 markers per curve; the thin line joins the rest.
fn marker_step(n: usize) -> usize {
    n.div_ceil(400).max(1)
}

type LogChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<WithKeyPoints<LogCoord<f64>>, plotters::coord::types::RangedCoordf64>,
>;

/// Predicted modes as dashed grey verticals, fitted modes as solid vermilion verticals.
fn draw_mode_markers(
    chart: &mut LogChart<'_, '_>,
    ch: &ChannelPlot,
    y_lo: f64,
    y_hi: f64,
) -> Plot<()> {
    let (x_lo, x_hi) = {
        let r = chart.x_range();
        (r.start, r.end)
    };
    let inside = |f: &&f64| **f >= x_lo && **f <= x_hi;
    for f in ch.modes_pred_hz.iter().filter(inside) {
        chart.draw_series(DashedLineSeries::new(
            [(*f, y_lo), (*f, y_hi)],
            4,
            4,
            PREDICTED.mix(0.55).stroke_width(1),
        ))?;
    }
    for f in ch.modes_fit_hz.iter().filter(inside) {
        chart.draw_series(LineSeries::new(
            [(*f, y_lo), (*f, y_hi)],
            FITTED.mix(0.45).stroke_width(1),
        ))?;
    }
    Ok(())
}

/// Min/max decimation of `(t, x)` to about `buckets` pairs, keeping the visual envelope.
fn decimate(t: &[f64], x: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(x.len());
    if n <= 2 * buckets {
        return (0..n).map(|i| (t[i], x[i])).collect();
    }
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut imin, mut imax) = (start, start);
        for i in start..end {
            if x[i] < x[imin] {
                imin = i;
            }
            if x[i] > x[imax] {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((t[a], x[a]));
        if b != a {
            out.push((t[b], x[b]));
        }
    }
    out
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// A chart with linear axes over `x` × `y` on `root`, its mesh drawn with the report's grid,
/// ticks and fonts, with `y_area` pixels for the y labels.
fn linear_chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    y_area: u32,
    (x_desc, y_desc): (&str, &str),
) -> Plot<
    ChartContext<
        'a,
        SVGBackend<'b>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
> {
    let (y_lo, y_hi) = (y.start, y.end);
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(44)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .x_label_formatter(&lin_tick)
        .y_label_formatter(&span_ticks(y_lo, y_hi))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()?;
    Ok(chart)
}

/// Pads a range by 5 % (and widens a degenerate one).
fn pad((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// The time history of a free decay with the fitted envelope (± envelope).
pub(crate) fn decay_svg(d: &DecayPlot) -> Plot<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (760, 340)).into_drawing_area();
        root.fill(&WHITE)?;
        let pts = decimate(&d.t_s, &d.x, 1500);
        let env: Vec<(f64, f64)> = d
            .envelope_t_s
            .iter()
            .copied()
            .zip(d.envelope.iter().copied())
            .collect();
        let (t_lo, t_hi) = finite_range(pts.iter().map(|p| p.0).chain(env.iter().map(|p| p.0)))
            .unwrap_or((0.0, 1.0));
        let amp = finite_range(
            pts.iter()
                .map(|p| p.1.abs())
                .chain(env.iter().map(|p| p.1.abs())),
        )
        .map_or(1.0, |r| r.1);
        let (y_lo, y_hi) = pad((-amp, amp));
        let mut chart = linear_chart(
            &root,
            (t_lo..t_hi.max(t_lo + 1e-9), y_lo..y_hi),
            72,
            ("time (s)", &format!("{} response", d.channel)),
        )?;
        chart.draw_series(LineSeries::new(
            pts,
            BAND_COLOURS[0].mix(0.8).stroke_width(1),
        ))?;
        chart.draw_series(LineSeries::new(env.iter().copied(), FITTED.stroke_width(2)))?;
        chart.draw_series(LineSeries::new(
            env.iter().map(|(t, e)| (*t, -e)),
            FITTED.stroke_width(2),
        ))?;
        root.present()?;
    }
    Ok(finish(buf))
}

/// The colours of a distortion plot's classes of lines: the excited lines, the odd and even
/// detection lines (the other unexcited lines as the odd ones), and the noise.
pub(crate) const DISTORTION_COLOURS: [RGBColor; 4] = [
    BAND_COLOURS[0],
    FITTED,
    BAND_COLOURS[1],
    RGBColor(150, 150, 150),
];

/// A sparse run's output at each line in dB against frequency: the excited lines, the odd and
/// even detection lines and the noise, as dots (Pintelon & Schoukens' figure).
pub(crate) fn distortion_svg(d: &DistortionPlot) -> Plot<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (760, 340)).into_drawing_area();
        root.fill(&WHITE)?;
        let (f_lo, f_hi) = finite_range(d.f_hz.iter().copied()).unwrap_or((0.0, 1.0));
        let (y_lo, y_hi) = pad(
            finite_range(d.level_db.iter().chain(&d.noise_db).copied()).unwrap_or((-60.0, 0.0))
        );
        let mut chart = linear_chart(
            &root,
            (f_lo..f_hi.max(f_lo + 1e-9), y_lo..y_hi),
            72,
            ("frequency (Hz)", &format!("{} (dB)", d.channel)),
        )?;
        let dots = |values: &[f64], keep: &dyn Fn(LineClass) -> bool| -> Vec<(f64, f64)> {
            d.f_hz
                .iter()
                .zip(values)
                .zip(&d.class)
                .filter(|((_, v), c)| v.is_finite() && keep(**c))
                .map(|((f, v), _)| (*f, *v))
                .collect()
        };
        let series = [
            (dots(&d.noise_db, &|_| true), DISTORTION_COLOURS[3], 2),
            (
                dots(&d.level_db, &|c| c == LineClass::Excited),
                DISTORTION_COLOURS[0],
                2,
            ),
            (
                dots(&d.level_db, &|c| {
                    matches!(c, LineClass::Odd | LineClass::Unexcited)
                }),
                DISTORTION_COLOURS[1],
                3,
            ),
            (
                dots(&d.level_db, &|c| c == LineClass::Even),
                DISTORTION_COLOURS[2],
                3,
            ),
        ];
        for (pts, colour, size) in series {
            chart.draw_series(
                pts.into_iter()
                    .map(|p| Circle::new(p, size, colour.filled())),
            )?;
        }
        root.present()?;
    }
    Ok(finish(buf))
}

/// Damping ratio against amplitude (log amplitude axis when every amplitude is positive).
pub(crate) fn zeta_amplitude_svg(d: &DecayPlot) -> Plot<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (500, 340)).into_drawing_area();
        root.fill(&WHITE)?;
        let pts: Vec<(f64, f64)> = d
            .zeta_vs_amplitude
            .iter()
            .copied()
            .filter(|(a, z)| a.is_finite() && z.is_finite() && *a > 0.0)
            .collect();
        let (a_lo, a_hi) = finite_range(pts.iter().map(|p| p.0)).unwrap_or((1e-3, 1.0));
        let (a_lo, a_hi) = if a_hi > a_lo {
            (a_lo / 1.2, a_hi * 1.2)
        } else {
            (a_lo / 2.0, a_lo * 2.0)
        };
        let (z_lo, z_hi) = pad(finite_range(pts.iter().map(|p| p.1)).unwrap_or((0.0, 0.02)));
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(44)
            .y_label_area_size(90)
            .build_cartesian_2d(log_axis(a_lo, a_hi), z_lo.max(0.0)..z_hi)?;
        chart
            .configure_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_label_formatter(&|v: &f64| crate::format::sig(*v, 1))
            .y_label_formatter(&span_ticks(z_lo.max(0.0), z_hi))
            .x_desc(format!("{} amplitude", d.channel))
            .y_desc("damping ratio ζ")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()?;
        chart.draw_series(
            pts.iter()
                .map(|p| Circle::new(*p, 4, BAND_COLOURS[0].filled())),
        )?;
        root.present()?;
    }
    Ok(finish(buf))
}

/// What [`level_svg`] draws against the excitation level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LevelQuantity {
    /// The frequency change from the lowest level, %.
    Frequency,
    /// The damping ratio.
    Damping,
}

/// Each followed mode's frequency change (%, from its lowest level) or damping ratio against
/// the excitation level, ±1σ error bars, one colour per mode (in the order given).
pub(crate) fn level_svg(tracks: &[&identify::ModeTrack], q: LevelQuantity) -> Plot<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (560, 360)).into_drawing_area();
        root.fill(&WHITE)?;
        // (level, value, one standard deviation) per point of each track.
        let series: Vec<Vec<(f64, f64, f64)>> = tracks
            .iter()
            .map(|t| {
                let f0 = t.points[0].f_hz;
                t.points
                    .iter()
                    .map(|p| match q {
                        LevelQuantity::Frequency => (
                            p.level,
                            100.0 * (p.f_hz / f0 - 1.0),
                            100.0 * p.f_std_hz.unwrap_or(0.0) / f0,
                        ),
                        LevelQuantity::Damping => (p.level, p.zeta, p.zeta_std.unwrap_or(0.0)),
                    })
                    .collect()
            })
            .collect();
        let all = || series.iter().flatten();
        let (x_lo, x_hi) = finite_range(all().map(|p| p.0)).unwrap_or((0.0, 1.0));
        let span = (x_hi - x_lo).max(x_hi.abs() * 1e-3).max(1e-12);
        let (x_lo, x_hi) = (x_lo - 0.08 * span, x_hi + 0.08 * span);
        let (y_lo, y_hi) =
            pad(finite_range(all().flat_map(|p| [p.1 - p.2, p.1 + p.2])).unwrap_or((0.0, 1.0)));
        let y_desc = match q {
            LevelQuantity::Frequency => "f change from lowest level (%)",
            LevelQuantity::Damping => "damping ratio ζ",
        };
        let mut chart = linear_chart(
            &root,
            (x_lo..x_hi, y_lo..y_hi),
            80,
            ("excitation level (input RMS)", y_desc),
        )?;
        for (i, pts) in series.iter().enumerate() {
            let colour = band_colour(i);
            chart.draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                colour.mix(0.6).stroke_width(1),
            ))?;
            for &(x, y, s) in pts {
                if s.is_finite() && s > 0.0 {
                    chart.draw_series(std::iter::once(PathElement::new(
                        [(x, y - s), (x, y + s)],
                        colour.stroke_width(2),
                    )))?;
                }
                chart.draw_series(std::iter::once(Circle::new((x, y), 4, colour.filled())))?;
            }
        }
        root.present()?;
    }
    Ok(finish(buf))
}

/// One experiment's stiffness correction of one link, for [`corrections_svg`].
pub(crate) struct CorrectionPoint {
    /// Index of the link on the x axis.
    pub(crate) link: usize,
    /// Index of the experiment (colour and offset).
    pub(crate) experiment: usize,
    /// k_fit / k_pred.
    pub(crate) correction: f64,
    /// One standard deviation, when known.
    pub(crate) std: Option<f64>,
}

/// Stiffness corrections with ±1σ error bars, side by side per link, with the line k_fit = k_pred
/// and the ±[`MODEL_TOLERANCE`](crate::MODEL_TOLERANCE) band.
pub(crate) fn corrections_svg(
    links: &[String],
    n_experiments: usize,
    points: &[CorrectionPoint],
) -> Plot<String> {
    let mut buf = String::new();
    {
        let width = (180 + 120 * links.len().max(1)).clamp(760, 1100) as u32;
        let root = SVGBackend::with_string(&mut buf, (width, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let tol = crate::MODEL_TOLERANCE;
        let (lo, hi) = finite_range(points.iter().flat_map(|p| {
            let s = p.std.unwrap_or(0.0);
            [p.correction - s, p.correction + s]
        }))
        .unwrap_or((1.0, 1.0));
        let (y_lo, y_hi) = pad((lo.min(1.0 - tol), hi.max(1.0 + tol)));
        let n_links = links.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(40)
            .y_label_area_size(72)
            .build_cartesian_2d(-0.5..(n_links as f64 - 0.5), y_lo..y_hi)?;
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                links.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID_BOLD)
            .light_line_style(GRID_LIGHT)
            .x_labels(n_links * 2 + 1)
            .x_label_formatter(&label)
            .y_label_formatter(&lin_tick)
            .y_desc("k_fit / k_pred")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        let x_end = n_links as f64 - 0.5;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(-0.5, 1.0 - tol), (x_end, 1.0 + tol)],
            RGBColor(0, 158, 115).mix(0.12).filled(),
        )))?;
        chart.draw_series(DashedLineSeries::new(
            [(-0.5, 1.0), (x_end, 1.0)],
            6,
            4,
            PREDICTED.stroke_width(1),
        ))?;
        let slot = 0.7 / n_experiments.max(1) as f64;
        for p in points {
            let x = p.link as f64 - 0.35 + slot * (p.experiment as f64 + 0.5);
            let colour = band_colour(p.experiment);
            if let Some(s) = p.std.filter(|s| s.is_finite()) {
                chart.draw_series(std::iter::once(PathElement::new(
                    [(x, p.correction - s), (x, p.correction + s)],
                    colour.stroke_width(2),
                )))?;
                for y in [p.correction - s, p.correction + s] {
                    chart.draw_series(std::iter::once(PathElement::new(
                        [(x - slot * 0.2, y), (x + slot * 0.2, y)],
                        colour.stroke_width(2),
                    )))?;
                }
            }
            chart.draw_series(std::iter::once(Circle::new(
                (x, p.correction),
                5,
                colour.filled(),
            )))?;
        }
        root.present()?;
    }
    Ok(finish(buf))
}

/// The colour of experiment `i` in the comparison plot, as CSS.
pub(crate) fn experiment_css(i: usize) -> String {
    band_css(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_axes_label_one_two_five_or_every_digit_on_a_narrow_span() {
        let (bold, light) = log_points(5.0, 2000.0);
        assert_eq!(
            bold,
            [5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0]
        );
        assert_eq!(light.len(), 4 + 6 + 6);
        assert!(light.contains(&7.0) && light.contains(&300.0) && !light.contains(&3000.0));
        // 2–15 Hz: every digit, 2 … 9, then 10.
        let (bold, light) = log_points(2.0, 15.0);
        assert_eq!(bold, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        assert!(light.is_empty());
        let labels: Vec<String> = [10.0, 2000.0, 0.5, 0.03].iter().map(log_tick).collect();
        assert_eq!(labels, ["10", "2000", "0.5", "0.03"]);
    }

    #[test]
    fn phase_is_unwrapped_and_clipped_curves_are_split() {
        let mut p = vec![
            (1.0, 170.0),
            (2.0, 179.0),
            (3.0, -178.0),
            (4.0, -170.0),
            (5.0, 10.0),
        ];
        unwrap_deg(&mut p);
        let ys: Vec<f64> = p.iter().map(|q| q.1).collect();
        assert_eq!(ys, [170.0, 179.0, 182.0, 190.0, 10.0]);
        let segs = inside_segments(
            &[
                (1.0, 0.0),
                (2.0, -200.0),
                (3.0, 1.0),
                (4.0, f64::NAN),
                (5.0, 2.0),
            ],
            -100.0,
            100.0,
        );
        assert_eq!(
            segs,
            vec![vec![(1.0, 0.0)], vec![(3.0, 1.0)], vec![(5.0, 2.0)]]
        );
    }

    /// A phase falling through −900° with noise lines (random phase, untrusted) among the lines:
    /// the trusted lines are unwrapped as if the noise were not there, the noise lines sit within
    /// 180° of the curve, and with every line trusted it is the plain unwrap.
    #[test]
    fn phase_is_unwrapped_across_trusted_lines_only() {
        let truth: Vec<f64> = (0..200).map(|i| -4.5 * i as f64).collect();
        let wrap = |x: f64| x - 360.0 * ((x + 180.0) / 360.0).floor();
        let noisy = |i: usize| i % 7 == 3;
        let mut p: Vec<(f64, f64)> = truth
            .iter()
            .enumerate()
            .map(|(i, &y)| {
                let y = if noisy(i) { 97.0 * i as f64 } else { y };
                (i as f64, wrap(y))
            })
            .collect();
        let trusted: Vec<bool> = (0..p.len()).map(|i| !noisy(i)).collect();
        let raw = p.clone();
        let mut plain = p.clone();
        unwrap_deg(&mut plain);
        unwrap_deg_trusted(&mut p, &trusted);
        for (i, q) in p.iter().enumerate() {
            if trusted[i] {
                assert!(
                    (q.1 - truth[i]).abs() < 1e-9,
                    "line {i}: {} vs {}",
                    q.1,
                    truth[i]
                );
            } else {
                assert!((q.1 - truth[i - 1]).abs() <= 180.0, "line {i}: {}", q.1);
            }
        }
        let drift = plain
            .iter()
            .zip(&truth)
            .map(|(q, t)| (q.1 - t).abs())
            .fold(0.0, f64::max);
        assert!(
            drift >= 360.0,
            "the plain unwrap is carried off by the noise ({drift})"
        );
        let mut all = raw.clone();
        let mut again = raw;
        unwrap_deg(&mut all);
        unwrap_deg_trusted(&mut again, &vec![true; all.len()]);
        assert_eq!(all, again);
    }

    #[test]
    fn band_runs_cover_every_line_once() {
        let runs = band_runs(&[0, 0, 1, 1, 1, 0], 6);
        assert_eq!(runs, vec![(0, 0, 2), (1, 2, 5), (0, 5, 6)]);
    }

    #[test]
    fn span_ticks_tell_neighbours_apart_and_print_zero() {
        let f = span_ticks(-0.3, 0.3);
        assert_eq!(f(&1.4e-17), "0");
        assert_eq!(f(&0.1), "0.10");
        assert_eq!(f(&-0.2), "−0.20");
        let z = span_ticks(0.003655, 0.003705);
        let labels: Vec<String> = (0..6).map(|i| z(&(0.00366 + 0.00001 * i as f64))).collect();
        let mut unique = labels.clone();
        unique.dedup();
        assert_eq!(unique, labels, "neighbouring ticks must differ: {labels:?}");
        assert_eq!(labels[0], "0.003660");
    }

    #[test]
    fn decimation_keeps_the_extremes() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| (-t).exp() * (2.0 * std::f64::consts::PI * 15.0 * t).sin())
            .collect();
        let d = decimate(&t, &x, 500);
        assert!(d.len() <= 1000, "{} points", d.len());
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(max(&mut d.iter().map(|p| p.1)), max(&mut x.iter().copied()));
    }
}
