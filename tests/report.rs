//! `ident run` writes a report a reader can trust: report.html shows the numbers of summary.json
//! (parsed back from the tables and compared within the printed precision), has the plots of
//! every output channel and every decay, reaches nothing outside the file, and renders in a real
//! browser; frf.uff reads back with pyuff; `ident compare` agrees with the single-experiment
//! summaries.
//!
//! The browser and pyuff checks need Debian's `chromium` and the `pyuff` Python package. When one
//! is missing the check is skipped with a note, unless `IDENT_REQUIRE_TOOLS=1` (set by CI), which
//! makes a missing tool a failure.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::common::*;
use serde_json::Value;

/// The three-mass report, made once for every test of this file.
fn three_mass() -> &'static Path {
    static OUT: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &OUT.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("report");
        let o = ident(&["run", "fixtures/three-mass", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
        // stderr is not a terminal here: no progress bar is drawn.
        assert!(stderr(&o).is_empty(), "stderr:\n{}", stderr(&o));
        let text = stdout(&o);
        let html = out.join("report.html");
        assert!(
            text.trim_end()
                .ends_with(&format!("report: {}", html.display())),
            "the summary ends with the report's path:\n{text}"
        );
        (tmp, out)
    })
    .1
}

fn summary(out: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

fn html(out: &Path) -> String {
    std::fs::read_to_string(out.join("report.html")).unwrap()
}

fn require_tools() -> bool {
    std::env::var("IDENT_REQUIRE_TOOLS").is_ok_and(|v| v == "1")
}

/// Whether an external tool is usable; a missing one fails the test under `IDENT_REQUIRE_TOOLS=1`.
fn tool_available(what: &str, probe: &mut Command) -> bool {
    let ok = probe.output().is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            !require_tools(),
            "IDENT_REQUIRE_TOOLS=1 but {what} is not available"
        );
        eprintln!("skipped: {what} is not available");
    }
    ok
}

/// A number as the report prints it, with the half-unit of its last printed digit:
/// `0.70008`, `−16 %`, `5.352 × 10⁵`, `1.2 × 10⁻³`. `None` for "—".
fn parse_number(cell: &str) -> Option<(f64, f64)> {
    let cell = cell.trim().trim_end_matches('%').trim().replace('−', "-");
    if cell == "—" {
        return None;
    }
    let (mantissa, exponent) = match cell.split_once(" × 10") {
        Some((m, e)) => {
            let e: String = e
                .chars()
                .map(|c| match c {
                    '⁻' => '-',
                    '⁰' => '0',
                    '¹' => '1',
                    '²' => '2',
                    '³' => '3',
                    c @ '⁴'..='⁹' => char::from_digit(c as u32 - '⁴' as u32 + 4, 10).unwrap(),
                    c => panic!("unexpected exponent character {c:?} in {cell:?}"),
                })
                .collect();
            (m.to_string(), e.parse::<i32>().unwrap())
        }
        None => (cell.clone(), 0),
    };
    let value: f64 = mantissa
        .parse()
        .unwrap_or_else(|_| panic!("not a number: {cell:?}"));
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    let scale = 10f64.powi(exponent);
    Some((
        value * scale,
        0.5 * 10f64.powi(-decimals) * scale * 1.000_001,
    ))
}

/// The cells of the table row whose first cell is `key`, in the section that starts at `id`.
fn row(html: &str, section: &str, key: &str) -> Vec<String> {
    let start = html
        .find(&format!("<h2 id=\"{section}\">"))
        .unwrap_or_else(|| panic!("no section {section}"));
    let body = &html[start..];
    let body = &body[..body[4..].find("<h2 ").map_or(body.len(), |e| e + 4)];
    let at = body
        .find(&format!("<tr><td>{key}</td>"))
        .unwrap_or_else(|| panic!("section {section} has no row {key}"));
    let tr = &body[at..at + body[at..].find("</tr>").unwrap()];
    tr.split("</td>")
        .filter_map(|c| c.rsplit_once('>').map(|(_, v)| v.to_string()))
        .collect()
}

/// Asserts that a printed cell shows `want` (or "—" for null), within its printed precision.
fn assert_shows(cell: &str, want: &Value, what: &str) {
    match (parse_number(cell), want.as_f64()) {
        (None, None) => {}
        (Some((got, half_ulp)), Some(w)) => assert!(
            (got - w).abs() <= half_ulp,
            "{what}: the report shows {cell:?}, summary.json has {w}"
        ),
        (got, w) => panic!("{what}: the report shows {cell:?} ({got:?}), summary.json has {w:?}"),
    }
}

/// The value and σ of a `value ± σ` cell.
fn split_pm(cell: &str) -> (&str, &str) {
    let (value, std) = cell.split_once(" ± ").unwrap_or((cell, "—"));
    // "σ (systematic s)": the σ alone.
    (value, std.split(" (systematic").next().unwrap_or(std))
}

#[test]
fn the_output_directory_holds_every_file() {
    let out = three_mass();
    assert_eq!(
        entries(out),
        ["frf.parquet", "frf.uff", "report.html", "summary.json"]
    );
}

#[test]
fn link_and_mode_tables_show_the_summary_numbers() {
    let out = three_mass();
    let (s, html) = (summary(out), html(out));
    let links = s["links"].as_array().unwrap();
    assert_eq!(links.len(), 3);
    for l in links {
        let name = l["name"].as_str().unwrap();
        let cells = row(&html, "links", name);
        assert_eq!(cells.len(), 7, "{name}: {cells:?}");
        assert_shows(&cells[1], &l["k_pred_n_per_m"], &format!("{name} k_pred"));
        assert_shows(&cells[2], &l["k_fit_n_per_m"], &format!("{name} k_fit"));
        let (c, c_std) = split_pm(&cells[3]);
        assert_shows(c, &l["correction"], &format!("{name} correction"));
        assert_shows(c_std, &l["correction_std"], &format!("{name} correction σ"));
        assert_shows(
            &cells[4],
            &l["k_attach_n_per_m"],
            &format!("{name} k_attach"),
        );
        assert_shows(&cells[5], &l["zeta_pred"], &format!("{name} ζ_pred"));
        let (z, z_std) = split_pm(&cells[6]);
        assert_shows(z, &l["zeta_fit"], &format!("{name} ζ_fit"));
        assert_shows(z_std, &l["zeta_fit_std"], &format!("{name} ζ_fit σ"));
    }
    let modes = s["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    for m in modes {
        let index = m["index"].to_string();
        let cells = row(&html, "modes", &index);
        for (i, key) in [
            (1, "f_pred_hz"),
            (2, "f_fit_hz"),
            (3, "f_meas_hz"),
            (6, "zeta_pred"),
            (7, "zeta_fit"),
            (8, "zeta_meas"),
        ] {
            assert_shows(&cells[i], &m[key], &format!("mode {index} {key}"));
        }
    }
    // Every warning of the summary is listed at the top, before the experiment header.
    let experiment = html.find("id=\"experiment\"").unwrap();
    for w in s["warnings"].as_array().unwrap() {
        let code = w["code"].as_str().unwrap();
        let at = html
            .find(&format!("<code>{code}</code>"))
            .unwrap_or_else(|| panic!("warning {code} is not shown"));
        assert!(at < experiment, "warning {code} is below the header");
    }
}

#[test]
fn fitted_parameter_table_shows_every_parameter() {
    let out = three_mass();
    let (s, html) = (summary(out), html(out));
    let params = s["fit"]["params"].as_array().unwrap();
    assert!(!params.is_empty(), "the three-mass fit frees parameters");
    for p in params {
        let name = p["name"].as_str().unwrap();
        let cells = row(&html, "fit", name);
        assert_eq!(cells.len(), 5, "{name}: {cells:?}");
        assert_shows(&cells[1], &p["nominal"], &format!("{name} nominal"));
        let (f, f_std) = split_pm(&cells[3]);
        assert_shows(f, &p["factor"], &format!("{name} factor"));
        assert_shows(f_std, &p["factor_std"], &format!("{name} factor σ"));
        let at_bound = p["at_bound"].as_bool().unwrap();
        assert_eq!(cells[4] == "at bound", at_bound, "{name}: {cells:?}");
    }
}

#[test]
fn decay_table_shows_every_decay() {
    let out = three_mass();
    let (s, html) = (summary(out), html(out));
    let decays = s["decays"].as_array().unwrap();
    assert!(!decays.is_empty());
    for d in decays {
        let best = d["zeta"]
            .as_f64()
            .expect("the fixture's decays are identified");
        let method = d["method"].as_str().unwrap();
        // The estimator table of this decay lists the reported estimate.
        let shown = html
            .match_indices(&format!("<tr><td>{method}</td>"))
            .map(|(at, _)| {
                let tr = &html[at..at + html[at..].find("</tr>").unwrap()];
                let cell = tr
                    .split("</td>")
                    .nth(1)
                    .unwrap()
                    .rsplit_once('>')
                    .unwrap()
                    .1;
                parse_number(split_pm(cell).0).unwrap()
            })
            .any(|(z, half)| (z - best).abs() <= half);
        assert!(
            shown,
            "decay {}/{}: ζ = {best} by {method} is not in any estimator table",
            d["run"], d["channel"]
        );
    }
}

#[test]
fn every_channel_and_decay_has_its_figures() {
    let out = three_mass();
    let (s, html) = (summary(out), html(out));
    let figures = html.matches("<svg class=\"figure\"").count();
    let channels = s["frf"].as_array().unwrap();
    let decays = s["decays"].as_array().unwrap();
    // One Bode + coherence figure per channel; a time history and ζ(amplitude) per decay; a
    // stabilisation diagram per band of the pole estimate (at least one).
    let diagrams = html
        .matches("<div class=\"plot stabilisation\"><svg class=\"figure\"")
        .count();
    assert!(diagrams >= 1, "a stabilisation diagram");
    assert_eq!(figures, channels.len() + 2 * decays.len() + diagrams);
    for ch in channels {
        let name = ch["channel"].as_str().unwrap();
        let at = html
            .find(&format!("<h3 id=\"frf-{name}\">{name} / base</h3>"))
            .unwrap_or_else(|| panic!("channel {name} has no section"));
        let section = &html[at + 4..];
        let section = &section[..section.find("<h").unwrap_or(section.len())];
        for label in [
            "predicted",
            "fitted",
            "measured (chirp-low)",
            "measured (chirp-high)",
        ] {
            assert!(
                section.contains(&format!("</svg>{label}</span>")),
                "{name}: the legend lacks {label:?}"
            );
        }
        let figure = &section[section.find("<svg class=\"figure\"").expect("a figure")..];
        let figure = &figure[..figure.find("</svg>").unwrap()];
        assert!(figure.contains("coherence γ²"), "{name}: no coherence axis");
        // Measured points and the two model curves are drawn (several polylines each).
        assert!(
            figure.matches("<polyline").count() >= 6,
            "{name}: too few curves in the figure"
        );
    }
}

/// Only impact bands are measured through a window: a report of shaker runs draws the models in
/// the steady state and says nothing of a window.
#[test]
fn a_shaker_report_does_not_speak_of_a_window() {
    let html = html(three_mass());
    assert!(!html.contains("drawn through the same window"));
}

#[test]
fn the_report_is_self_contained() {
    let html = html(three_mass());
    assert!(html.starts_with("<!DOCTYPE html>"));
    let namespaces = html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count();
    assert_eq!(html.matches("http://").count(), namespaces);
    for external in [
        "https://", "src=", "href=", "<script", "<link", "@import", "url(",
    ] {
        assert!(!html.contains(external), "external reference {external:?}");
    }
    assert!(!html.contains("NaN") && !html.contains("inf<"));
}

#[test]
fn the_report_renders_in_chromium() {
    if !tool_available("chromium", Command::new("chromium").arg("--version")) {
        return;
    }
    let out = three_mass();
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("report.png");
    let o = Command::new("bash")
        .arg(root().join("tests/browser/screenshot.sh"))
        .arg(out.join("report.html"))
        .arg(&png)
        .env("WINDOW_SIZE", "1400,9000")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "screenshot.sh failed:\n{}{}",
        stdout(&o),
        stderr(&o)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
}

#[test]
fn frf_uff_reads_back_with_pyuff() {
    if !tool_available(
        "python3 with pyuff",
        Command::new("python3").args(["-c", "import pyuff"]),
    ) {
        return;
    }
    let out = three_mass();
    let s = summary(out);
    // The expected curves: the stitched FRFs of frf.parquet, in channel order.
    let table = reports::read_frf_parquet(&out.join("frf.parquet")).unwrap();
    let curves: Vec<Value> = s["frf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let name = c["channel"].as_str().unwrap();
            let c = table
                .curves
                .iter()
                .find(|c| c.channel == name && c.band == "stitched")
                .unwrap_or_else(|| panic!("frf.parquet has no stitched curve of {name}"));
            serde_json::json!({
                "channel": name, "f_hz": c.f_hz, "re": c.re, "im": c.im, "coherence": c.coherence,
            })
        })
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let sidecar = tmp.path().join("expected.json");
    std::fs::write(
        &sidecar,
        serde_json::to_vec(&serde_json::json!({ "curves": curves })).unwrap(),
    )
    .unwrap();
    let o = Command::new("python3")
        .arg(root().join("tests/uff/check_uff.py"))
        .arg(out.join("frf.uff"))
        .arg("--expected")
        .arg(&sidecar)
        .args(["--channels", "3"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "check_uff.py:\n{}{}",
        stdout(&o),
        stderr(&o)
    );
}

/// The `[link].correction` of every link of a summary, by name.
fn corrections(s: &Value) -> Vec<(String, Option<f64>, Option<f64>)> {
    s["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            (
                l["name"].as_str().unwrap().to_string(),
                l["correction"].as_f64(),
                l["correction_std"].as_f64(),
            )
        })
        .collect()
}

#[test]
fn compare_agrees_with_the_single_summaries() {
    let tmp = tempfile::tempdir().unwrap();
    // One-mass and two-mass from copies of their experiment directories (no saved report: they
    // are analysed by `compare` itself), three-mass from the output directory of `ident run`.
    let mut dirs = Vec::new();
    let mut singles = Vec::new();
    for name in ["one-mass", "two-mass"] {
        let copy = tmp.path().join(name);
        copy_dir(&fixture(name), &copy);
        let single = tmp.path().join(format!("{name}-report"));
        let o = ident(&[
            "run",
            copy.to_str().unwrap(),
            "--out",
            single.to_str().unwrap(),
            "-q",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        singles.push(summary(&single));
        dirs.push(copy);
    }
    dirs.push(three_mass().to_path_buf());
    singles.push(summary(three_mass()));
    let out = tmp.path().join("compare");
    let mut args = vec!["compare".to_string()];
    args.extend(dirs.iter().map(|d| d.display().to_string()));
    args.extend(["--out".into(), out.display().to_string()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ident(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(entries(&out), ["compare.html", "compare.json"]);
    assert!(stdout(&o).contains(&format!("report: {}", out.join("compare.html").display())));
    let c: Value =
        serde_json::from_slice(&std::fs::read(out.join("compare.json")).unwrap()).unwrap();
    let names: Vec<&str> = c["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["one-mass", "two-mass", "three-mass"]);
    // Every link of every experiment appears once, shared or not, with the single summary's values.
    for (i, single) in singles.iter().enumerate() {
        for (name, correction, std) in corrections(single) {
            let shared = c["shared_links"]
                .as_array()
                .unwrap()
                .iter()
                .find(|l| l["name"] == name.as_str())
                .map(|l| l["per_experiment"][i].clone());
            let values = shared.unwrap_or_else(|| {
                c["unshared_links"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|l| l["name"] == name.as_str() && l["experiment"] == names[i])
                    .unwrap_or_else(|| panic!("{}: link {name} missing", names[i]))["values"]
                    .clone()
            });
            assert_eq!(
                values["correction"].as_f64(),
                correction,
                "{} {name}",
                names[i]
            );
            assert_eq!(
                values["correction_std"].as_f64(),
                std,
                "{} {name}",
                names[i]
            );
        }
    }
    // wire1 is shared by all three: its corrections sit side by side.
    let wire1 = c["shared_links"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == "wire1")
        .expect("wire1 is shared");
    assert_eq!(wire1["per_experiment"].as_array().unwrap().len(), 3);
    let page = std::fs::read_to_string(out.join("compare.html")).unwrap();
    for n in names {
        assert!(page.contains(n), "compare.html does not name {n}");
    }
}

#[test]
fn compare_refuses_what_is_not_an_experiment() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("compare");
    let o = ident(&[
        "compare",
        tmp.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["neither an experiment", "summary.json"]);
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), r#"{"schema": "other/2"}"#).unwrap();
    let o = ident(&[
        "compare",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(
        &o,
        &["summary.json", "schema", "ident.summary/1", "other/2"],
    );
    assert!(!out.exists(), "nothing is written on refusal");
}
