//! One softening structure tested at two levels, as two experiments given to `ident compare`
//! and as two runs of one experiment given to `ident run`: a Duffing oscillator with a
//! softening cubic spring under a full-grid multisine, its mode followed from the low level to
//! the high one and warned as `level-dependent`; a linear one is not.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde_json::Value;

use crate::common::*;

/// Sample rate, Hz; samples per period (8 s); periods recorded (the first is dropped).
const FS: f64 = 256.0;
const P: usize = 2048;
const PERIODS: usize = 4;
/// The linear mode: 10 Hz, ζ = 0.02.
const F0: f64 = 10.0;
const ZETA: f64 = 0.02;

/// The multisine on every line from 2 to 20 Hz (lines 16–160), random phases, `a` per line.
fn force(t: f64, phases: &[f64], a: f64) -> f64 {
    let period_s = P as f64 / FS;
    phases
        .iter()
        .enumerate()
        .map(|(i, ph)| a * (2.0 * PI * (16 + i) as f64 * t / period_s + ph).cos())
        .sum()
}

/// `x'' + 2ζω₀x' + ω₀²x + k3·x³ = f(t)` from rest by fourth-order Runge–Kutta, 8 steps per
/// sample, as `time_s,force,x` CSV with output noise of 1e-4 of the response's RMS (seeded by
/// `seed`; the multisine's phases are the same for every level).
fn duffing_csv(k3: f64, a: f64, seed: u64) -> String {
    let mut phase_rng = ChaCha8Rng::seed_from_u64(3);
    let phases: Vec<f64> = (16..=160)
        .map(|_| 2.0 * PI * phase_rng.random::<f64>())
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let w0 = 2.0 * PI * F0;
    let accel = |t: f64, x: f64, v: f64| {
        force(t, &phases, a) - 2.0 * ZETA * w0 * v - w0 * w0 * x - k3 * x.powi(3)
    };
    let h = 1.0 / (8.0 * FS);
    let (mut x, mut v, mut t) = (0.0f64, 0.0f64, 0.0f64);
    let mut rows = Vec::with_capacity(P * PERIODS);
    for _ in 0..P * PERIODS {
        rows.push((t, force(t, &phases, a), x));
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
    let rms = (rows.iter().map(|r| r.2 * r.2).sum::<f64>() / rows.len() as f64).sqrt();
    let mut csv = String::from("time_s,force,x\n");
    for (i, (_, f, x)) in rows.iter().enumerate() {
        let e: f64 = StandardNormal.sample(&mut rng);
        writeln!(csv, "{},{f},{}", i as f64 / FS, x + 1e-4 * rms * e).unwrap();
    }
    csv
}

/// An experiment `name` in `dir` with one multisine run per `(run name, CSV)`.
fn experiment(dir: &Path, name: &str, runs: &[(&str, &str)]) {
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let mut manifest = format!(
        r#"schema = "ident.experiment/1"
name = "{name}"

[[channel]]
name = "force"
role = "input"
quantity = "force"
unit = "N"

[[channel]]
name = "x"
role = "output"
quantity = "displacement"
unit = "m"
"#
    );
    for (run, csv) in runs {
        std::fs::write(dir.join(format!("runs/{run}.csv")), csv).unwrap();
        write!(
            manifest,
            r#"
[[run]]
name = "{run}"
file = "runs/{run}.csv"
kind = "periodic-chirp"
period_s = 8.0
band_hz = [2.0, 20.0]
"#
        )
        .unwrap();
    }
    std::fs::write(dir.join("experiment.toml"), manifest).unwrap();
}

/// Whether a `level_dependence` track's `trends` name `trend`.
fn has_trend(track: &Value, trend: &str) -> bool {
    track["trends"]
        .as_array()
        .unwrap()
        .iter()
        .any(|t| t == trend)
}

/// The first warning of `summary.json` or `compare.json` with `code`.
fn warning<'a>(v: &'a Value, code: &str) -> Option<&'a Value> {
    v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["code"] == code)
}

/// `ident run` on the structure with spring `k3` at the low level `a` and at three times it
/// (output noise seeds 4 and 5), then `ident compare` of the two (high first): `compare.json`.
fn compare_levels(k3: f64, a: f64) -> Value {
    let tmp = tempfile::tempdir().unwrap();
    for (name, level, seed) in [("low", a, 4), ("high", 3.0 * a, 5)] {
        let csv = duffing_csv(k3, level, seed);
        experiment(&tmp.path().join(name), name, &[("msine", &csv)]);
        run_quiet(
            tmp.path().join(name).to_str().unwrap(),
            &tmp.path().join(format!("{name}-out")),
        );
    }
    let out = tmp.path().join("compare");
    let o = ident(&[
        "compare",
        tmp.path().join("high-out").to_str().unwrap(),
        tmp.path().join("low-out").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap()
}

#[test]
fn a_softening_structure_at_two_levels_is_warned_level_dependent() {
    // The softening spring: −0.002 % of the linear spring force at 1 mm; the response is a few
    // mm RMS at the low level and three times that at the high level.
    let w0 = 2.0 * PI * F0;
    let c = compare_levels(-0.00002 * w0 * w0 / 1e-6, 0.6);
    let track = c["level_dependence"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| (t["points"][0]["f_hz"].as_f64().unwrap() - F0).abs() < 0.5)
        .unwrap_or_else(|| panic!("the 10 Hz mode is followed: {c}"));
    let points = track["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{track}");
    // Ordered by level, whatever the order given.
    assert_eq!(points[0]["experiment"], "low");
    let (f_low, f_high) = (
        points[0]["f_hz"].as_f64().unwrap(),
        points[1]["f_hz"].as_f64().unwrap(),
    );
    assert!(f_high < f_low, "softening: {f_low} → {f_high}");
    assert!(has_trend(track, "softening"), "{track}");
    assert!(
        warning(&c, "level-dependent").is_some(),
        "{}",
        c["warnings"]
    );
}

#[test]
fn a_linear_structure_at_two_levels_is_not_warned() {
    let c = compare_levels(0.0, 0.6);
    assert!(!c["level_dependence"].as_array().unwrap().is_empty(), "{c}");
    assert_eq!(c["warnings"], Value::Array(vec![]), "{}", c["warnings"]);
}

/// `ident run` of one experiment holding both levels as runs of one band (the high one first):
/// `summary.json`, and the report's text.
fn run_levels(k3: f64, a: f64) -> (Value, String) {
    let tmp = tempfile::tempdir().unwrap();
    let (high, low) = (duffing_csv(k3, 3.0 * a, 5), duffing_csv(k3, a, 4));
    let dir = tmp.path().join("levels");
    experiment(&dir, "levels", &[("high", &high), ("low", &low)]);
    let out = tmp.path().join("out");
    let summary = run_quiet(dir.to_str().unwrap(), &out);
    (
        summary,
        std::fs::read_to_string(out.join("report.html")).unwrap(),
    )
}

#[test]
fn levels_within_one_experiment_are_studied_and_its_frfs_are_the_highest_levels() {
    let w0 = 2.0 * PI * F0;
    let (s, html) = run_levels(-0.00002 * w0 * w0 / 1e-6, 0.6);
    // The FRFs are the high level's alone, and so are the measured modes.
    assert_eq!(
        s["frf"][0]["bands"],
        serde_json::json!(["high"]),
        "{}",
        s["frf"]
    );
    let track = s["level_dependence"]
        .as_array()
        .unwrap_or_else(|| panic!("no level_dependence: {s}"))
        .iter()
        .find(|t| (t["points"][0]["f_hz"].as_f64().unwrap() - F0).abs() < 0.5)
        .unwrap_or_else(|| panic!("the 10 Hz mode is followed: {}", s["level_dependence"]));
    let points = track["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{track}");
    assert_eq!(points[0]["experiment"], "low");
    assert_eq!(points[1]["experiment"], "high");
    let rms = |run: &str| {
        s["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["name"] == run)
            .unwrap()["input_rms"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(points[0]["level"].as_f64(), Some(rms("low")));
    assert_eq!(points[1]["level"].as_f64(), Some(rms("high")));
    let high_mode = s["measured_modes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| (m["f_hz"].as_f64().unwrap() - F0).abs() < 0.5)
        .unwrap();
    assert_eq!(
        high_mode["f_hz"], points[1]["f_hz"],
        "{high_mode} vs {track}"
    );
    assert!(has_trend(track, "softening"), "{track}");
    let w = warning(&s, "level-dependent")
        .unwrap_or_else(|| panic!("no level-dependent warning: {}", s["warnings"]));
    assert!(w["message"].as_str().unwrap().contains("softening"), "{w}");
    assert!(
        html.contains(r#"id="levels""#),
        "the report has no level section"
    );
}

#[test]
fn a_linear_structure_at_two_levels_of_one_experiment_is_not_warned() {
    let (s, html) = run_levels(0.0, 0.6);
    assert!(!s["level_dependence"].as_array().unwrap().is_empty(), "{s}");
    assert!(
        warning(&s, "level-dependent").is_none(),
        "{}",
        s["warnings"]
    );
    assert!(html.contains(r#"id="levels""#));
}
