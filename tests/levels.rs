//! `ident compare` of one softening structure tested at two levels: a Duffing oscillator with a
//! softening cubic spring under a full-grid multisine, its mode followed from the low level to
//! the high one and warned as `level-dependent`.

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

fn experiment(dir: &Path, name: &str, csv: &str) {
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::write(dir.join("runs/msine.csv"), csv).unwrap();
    std::fs::write(
        dir.join("experiment.toml"),
        format!(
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

[[run]]
name = "msine"
file = "runs/msine.csv"
kind = "periodic-chirp"
period_s = 8.0
band_hz = [2.0, 20.0]
"#
        ),
    )
    .unwrap();
}

/// `ident run` on the structure with spring `k3` at the low level `a` and at three times it
/// (output noise seeds 4 and 5), then `ident compare` of the two (high first): `compare.json`.
fn compare_levels(k3: f64, a: f64) -> Value {
    let tmp = tempfile::tempdir().unwrap();
    for (name, level, seed) in [("low", a, 4), ("high", 3.0 * a, 5)] {
        experiment(&tmp.path().join(name), name, &duffing_csv(k3, level, seed));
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
    assert!(
        track["trends"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t == "softening"),
        "{track}"
    );
    assert!(
        c["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["code"] == "level-dependent"),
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
