//! The report of a synthetic three-mass experiment holds what a reader needs, formatted from the
//! input, and nothing that reaches outside the file.

use crate::sample;
use crate::{Exporter, FitParamResult, HtmlReport};

fn render() -> (sample::Sample, String) {
    let s = sample::three_mass();
    let html = String::from_utf8(HtmlReport::new(&s.data).serialize().unwrap()).unwrap();
    (s, html)
}

/// Every `<svg …>…</svg>` element at the top level of the page.
fn svgs(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(start) = rest.find("<svg class=\"figure\"") {
        let end = rest[start..]
            .find("</svg>")
            .expect("every figure is closed")
            + start
            + 6;
        out.push(&rest[start..end]);
        rest = &rest[end..];
    }
    out
}

#[test]
fn every_channel_has_a_bode_and_coherence_figure() {
    let (s, html) = render();
    let figures = svgs(&html);
    // The sample's stabilisation diagram (one band), one Bode figure per channel, one
    // distortion figure per channel of a sparse run, then the decay time history and
    // ζ(amplitude).
    assert_eq!(
        figures.len(),
        1 + s.data.channels.len() + s.data.distortion.len() + 2 * s.data.decays.len()
    );
    let first_distortion = 1 + s.data.channels.len();
    for (d, svg) in s.data.distortion.iter().zip(&figures[first_distortion..]) {
        assert!(html.contains(&format!("<h3>{} · {}</h3>", d.run, d.channel)));
        assert!(
            svg.contains(&format!("{} (dB)", d.channel)),
            "distortion axis label"
        );
        // Every line is a dot: the excited, odd and even lines and the noise of each.
        assert_eq!(svg.matches("<circle").count(), 2 * d.f_hz.len());
    }
    assert!(html.contains("id=\"stabilisation\""));
    for (ch, svg) in s.data.channels.iter().zip(&figures[1..]) {
        assert!(html.contains(&format!("<h3 id=\"frf-{0}\">{0} / base</h3>", ch.channel)));
        for label in ["|H| (dB)", "phase (°)", "coherence γ²", "frequency (Hz)"] {
            assert!(
                svg.contains(label),
                "{}: axis label {label:?} missing",
                ch.channel
            );
        }
        // Axis tick labels are text: the 1-2-5 log ticks of 5..2000 Hz.
        for tick in [">\n10\n</text>", ">\n100\n</text>", ">\n1000\n</text>"] {
            assert!(svg.contains(tick), "{}: tick {tick} missing", ch.channel);
        }
        assert!(
            svg.contains("<polyline") && svg.contains("<polygon"),
            "{}: curves or band missing",
            ch.channel
        );
        assert!(svg.contains("viewBox=\"0 0 1100 840\""));
        assert_eq!(svg.matches("<svg").count(), 1);
    }
}

#[test]
fn tables_show_the_input_numbers_formatted() {
    let (_, html) = render();
    for needle in [
        // links: k_pred, k_fit, correction ± σ, ζ fit ± σ
        "<td>wire1</td><td>5.350 × 10⁵</td><td>3.745 × 10⁵</td><td class=\"bad\">0.700 ± 0.002</td>",
        "<td>0.0101 ± 0.0003</td>",
        "<td>1.605 × 10⁶</td>",
        // decays: estimator table with a failed estimator shown as —
        "<td>hilbert-envelope</td><td>0.00411 ± 0.00008</td><td class=\"ok\">yes</td>",
        "<td>damped-sine</td><td>—</td><td class=\"bad\">no</td>",
        // violin modes and the unexplained peak
        "<td>wire1</td><td>1</td><td>899.6</td><td>897.0</td><td>−0.3 %</td><td>0.00100</td>",
        "<td>unexplained</td><td>—</td><td>—</td><td>1234</td><td>—</td><td>—</td>",
        // fit diagnostics
        "<td class=\"ok\">yes</td><td>14</td><td>1200</td><td>0.0210</td>",
        // the experiment header
        "<td>chirp-high</td><td class=\"text\">periodic-chirp</td><td>80.0 – 2000</td><td>32.0</td><td>8192</td>",
        "<td>decay-1</td><td class=\"text\">free-decay</td><td>—</td>",
        "ident 0.1.0",
    ] {
        assert!(html.contains(needle), "report lacks {needle:?}");
    }
    // Mode 3 was not measured: dashes, not zeros or NaN.
    let mode3 = html
        .split("<tr><td>3</td>")
        .nth(1)
        .expect("mode 3 row")
        .split("</tr>")
        .next()
        .unwrap();
    assert_eq!(mode3.matches("<td>—</td>").count(), 3, "{mode3}");
    assert!(!html.contains("NaN") && !html.contains("inf<"));
}

#[test]
fn verdict_and_warnings_come_first() {
    let (_, html) = render();
    let verdict = html.find("id=\"verdict\"").expect("verdict");
    let warnings = html.find("id=\"warnings\"").expect("warnings");
    let experiment = html.find("id=\"experiment\"").expect("experiment header");
    assert!(verdict < warnings && warnings < experiment);
    assert!(html.contains(
        "The design model does not hold: wire1 is 30 % ± 0.2 % softer, wire2 is 28 % ± 0.4 % softer, \
         wire3 is 31 % ± 0.3 % softer than predicted."
    ));
    assert!(html.contains("<code>low-coherence</code> cylinder: coherence below 0.8"));
    assert!(html.contains("<code>unexplained-peak</code>"));
}

#[test]
fn the_page_is_self_contained() {
    let (_, html) = render();
    let xmlns = html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count();
    assert_eq!(
        html.matches("http://").count(),
        xmlns,
        "only SVG namespaces may name a URL"
    );
    assert!(!html.contains("https://"));
    for attr in ["src=", "href=", "<script", "<link", "@import", "url("] {
        assert!(!html.contains(attr), "external reference {attr:?}");
    }
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
}

#[test]
fn names_are_escaped() {
    let mut s = sample::three_mass();
    s.data.summary.warnings[0].message = "a <b> & c".into();
    s.data.header.description = "<script>".into();
    let html = String::from_utf8(HtmlReport::new(&s.data).serialize().unwrap()).unwrap();
    assert!(html.contains("a &lt;b&gt; &amp; c"));
    assert!(!html.contains("<script>"));
}

/// Fitted parameters of any model kind: a stiffness in N/m, a determined factor, one at a bound
/// and one the data do not determine.
fn fit_params() -> Vec<FitParamResult> {
    vec![
        FitParamResult {
            name: "wire1.stiffness".into(),
            nominal: 5.35e5,
            value: Some(3.745e5),
            std: Some(1.07e3),
            factor: Some(0.7),
            factor_std: Some(0.002),
            at_bound: false,
        },
        FitParamResult {
            name: "stiffness.scale".into(),
            nominal: 1.0,
            value: Some(0.953),
            std: Some(0.0046),
            factor: Some(0.953),
            factor_std: Some(0.0046),
            at_bound: false,
        },
        FitParamResult {
            name: "damping.scale".into(),
            nominal: 1.0,
            value: Some(10.0),
            std: None,
            factor: Some(10.0),
            factor_std: None,
            at_bound: true,
        },
        FitParamResult {
            name: "violin.wire1.1.<frequency> & co".into(),
            nominal: 899.6,
            value: None,
            std: None,
            factor: None,
            factor_std: None,
            at_bound: false,
        },
    ]
}

#[test]
fn fitted_parameters_are_tabulated_with_two_digit_deviations() {
    let mut s = sample::three_mass();
    s.data
        .summary
        .fit
        .as_mut()
        .expect("the sample has a fit")
        .params = fit_params();
    let html = String::from_utf8(HtmlReport::new(&s.data).serialize().unwrap()).unwrap();
    assert!(html.contains("<h3 id=\"fit-params\">Fitted parameters</h3>"));
    for needle in [
        // value ± σ and factor ± σ, σ to two significant digits
        "<tr><td>wire1.stiffness</td><td>5.350 × 10⁵</td><td>(3.745 ± 0.011) × 10⁵</td>\
         <td>0.7000 ± 0.0020</td><td class=\"text\"></td></tr>",
        "<tr><td>stiffness.scale</td><td>1.000</td><td>0.9530 ± 0.0046</td>\
         <td>0.9530 ± 0.0046</td><td class=\"text\"></td></tr>",
        // a parameter at a bound is marked
        "<tr><td>damping.scale</td><td>1.000</td><td>10.00</td><td>10.0</td>\
         <td class=\"text bad\">at bound</td></tr>",
        // undetermined: dashes; the name is escaped
        "<tr><td>violin.wire1.1.&lt;frequency&gt; &amp; co</td><td>899.6</td>\
         <td>—</td><td>—</td><td class=\"text\"></td></tr>",
    ] {
        assert!(html.contains(needle), "report lacks {needle:?}");
    }
    assert!(!html.contains("<frequency>"));
}

#[test]
fn no_parameter_table_without_parameters() {
    let (s, html) = render();
    assert!(s.data.summary.fit.as_ref().unwrap().params.is_empty());
    assert!(html.contains("id=\"fit\""));
    assert!(!html.contains("Fitted parameters"));
}
