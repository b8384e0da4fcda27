//! `ident run` on impact (hammer) runs: simulated hits on two lightly damped modes with a known
//! truth, one double hit and one clipped hit among them.

use std::f64::consts::PI;
use std::fmt::Write as _;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::common::*;

/// Sample rate, Hz, and seconds between hits.
const FS: f64 = 4096.0;
const HIT_EVERY_S: f64 = 2.0;
/// The modes: (natural frequency Hz, damping ratio, gain).
const MODES: [(f64, f64, f64); 2] = [(60.0, 0.004, 1.0), (190.0, 0.006, 0.6)];
/// The issue's standard for ζ after the exponential window's damping is removed.
const ZETA_TOL: f64 = 0.03;

/// A half-sine force pulse of `width_s` and `peak`, starting at sample `at`.
fn pulse(force: &mut [f64], at: usize, width_s: f64, peak: f64) {
    let n = (width_s * FS).round() as usize;
    for j in 0..n {
        force[at + j] += peak * (PI * j as f64 / n as f64).sin();
    }
}

/// The response of the modes to `force`: each mode the sampled impulse response
/// `g·e^{−σt}·sin(ω_d t)` exactly (poles at `e^{(−σ ± iω_d)/fs}`), summed.
fn response(force: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; force.len()];
    for (f_n, zeta, gain) in MODES {
        let wn = 2.0 * PI * f_n;
        let (sigma, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
        let (r, th) = ((-sigma / FS).exp(), wd / FS);
        let (a1, a2, b1) = (2.0 * r * th.cos(), -r * r, r * th.sin());
        let (mut y1, mut y2) = (0.0, 0.0);
        for (n, yn) in y.iter_mut().enumerate() {
            let f1 = if n > 0 { force[n - 1] } else { 0.0 };
            let v = a1 * y1 + a2 * y2 + gain * b1 * f1;
            *yn += v;
            y2 = y1;
            y1 = v;
        }
    }
    y
}

/// Six hits 2 s apart (the third a double hit, the fifth clipped at 80 % of its peak), with
/// noise on both channels, as `time_s,force,acc` CSV.
fn hits_csv() -> String {
    let n_hits = 6;
    let n = (n_hits as f64 * HIT_EVERY_S * FS) as usize;
    let mut force = vec![0.0; n];
    for h in 0..n_hits {
        let at = (0.05 * FS) as usize + (h as f64 * HIT_EVERY_S * FS) as usize;
        let peak = 100.0 + 7.0 * h as f64;
        pulse(&mut force, at, 0.003, peak);
        if h == 2 {
            // The hammer bounces back 12 ms later.
            pulse(&mut force, at + (0.012 * FS) as usize, 0.003, 0.4 * peak);
        }
        if h == 4 {
            for v in &mut force[at..at + (0.003 * FS) as usize] {
                *v = v.min(0.8 * peak);
            }
        }
    }
    let y = response(&force);
    noisy_csv("force,acc", &force, &y, 5)
}

/// `time_s,HEADER` CSV of an input `x` and a response `y` at [`FS`], with Gaussian noise of
/// 0.01 on `x` and 10⁻⁴ of `y`'s peak on `y` (seeded).
fn noisy_csv(header: &str, x: &[f64], y: &[f64], seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let y_peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut csv = format!("time_s,{header}\n");
    for (i, (x, y)) in x.iter().zip(y).enumerate() {
        let e_x: f64 = StandardNormal.sample(&mut rng);
        let e_y: f64 = StandardNormal.sample(&mut rng);
        writeln!(
            csv,
            "{},{},{}",
            i as f64 / FS,
            x + 0.01 * e_x,
            y + 1e-4 * y_peak * e_y
        )
        .unwrap();
    }
    csv
}

const MANIFEST: &str = r#"schema = "ident.experiment/1"
name = "hammer"

[[channel]]
name = "force"
role = "input"
quantity = "force"
unit = "N"

[[channel]]
name = "acc"
role = "output"
quantity = "displacement"
unit = "m"

[[run]]
name = "hits"
file = "runs/hits.csv"
kind = "impact"
"#;

#[test]
fn hammer_hits_give_the_damping_with_the_window_removed_and_bad_hits_named() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("hammer");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::write(dir.join("experiment.toml"), MANIFEST).unwrap();
    std::fs::write(dir.join("runs/hits.csv"), hits_csv()).unwrap();
    let s = run_quiet(dir.to_str().unwrap(), &tmp.path().join("out"));
    let modes: Vec<(f64, f64)> = s["measured_modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["f_hz"].as_f64().unwrap(), m["zeta"].as_f64().unwrap()))
        .collect();
    for (f_n, zeta, _) in MODES {
        let (f, z) = modes
            .iter()
            .copied()
            .find(|(f, _)| (f / f_n - 1.0).abs() < 0.01)
            .unwrap_or_else(|| panic!("no mode near {f_n} Hz: {modes:?}"));
        assert!((f / f_n - 1.0).abs() < 1e-3, "{f} vs {f_n} Hz");
        assert!(
            (z / zeta - 1.0).abs() <= ZETA_TOL,
            "{f_n} Hz: ζ {z:.5} vs the truth {zeta} (window removed)"
        );
    }
    let warnings: Vec<(&str, &str)> = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["code"].as_str().unwrap(), w["message"].as_str().unwrap()))
        .collect();
    let dropped: Vec<&str> = warnings
        .iter()
        .filter(|(c, _)| *c == "hit-dropped")
        .map(|(_, m)| *m)
        .collect();
    assert_eq!(dropped.len(), 2, "{warnings:?}");
    assert!(
        dropped[0].contains("hit 3") && dropped[0].contains("double hit"),
        "{dropped:?}"
    );
    assert!(
        dropped[1].contains("hit 5") && dropped[1].contains("overload"),
        "{dropped:?}"
    );
    assert!(
        !warnings.iter().any(|(c, _)| *c == "hit-pretrigger"),
        "{warnings:?}"
    );
    // Every hit in summary.json, with what it was found to be.
    let checks: Vec<&str> = s["runs"][0]["hits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["check"].as_str().unwrap())
        .collect();
    assert_eq!(
        checks,
        ["good", "good", "double-hit", "good", "overload", "good"]
    );
}

/// Hammer hits on the base of the one-mass wire stack (a disk of 3.35 kg on one 0.7 mm steel
/// wire of 0.151 m, base acceleration in, disk acceleration out), with a model to fit: the
/// truth's wire is 20 % softer than E·A/l and has ζ = 0.01. Through the exponential window
/// (τ ≈ 0.43 s here, σ = 2.3/s beside the mode's own ζω ≈ 3.6/s) the fit must still give the
/// wire's own damping, and the measured mode the same.
#[test]
fn a_model_fitted_to_hammer_hits_gives_the_structure_not_the_window() {
    let (mass, zeta, factor) = (3.35, 0.01, 0.8);
    let steel = identify::Material::steel();
    let area = PI * 0.35e-3f64.powi(2);
    let k = factor * steel.youngs_modulus_pa * area / 0.151;
    let b = 2.0 * zeta * (k * mass).sqrt();
    // Six half-sine base-acceleration pulses of 2 ms, 2 s apart.
    let (n_hits, n) = (6, (6.0 * HIT_EVERY_S * FS) as usize);
    let mut base = vec![0.0; n];
    for h in 0..n_hits {
        let at = (0.05 * FS) as usize + (h as f64 * HIT_EVERY_S * FS) as usize;
        pulse(&mut base, at, 0.002, 50.0 + 3.0 * h as f64);
    }
    // The disk's acceleration: the base transmissibility (k + iωb)/(k − ω²m + iωb), applied
    // over a record twice as long so that nothing wraps around.
    let padded = 2 * n;
    let mut spectrum = dsp::rfft(&base, padded);
    for (j, c) in spectrum.iter_mut().enumerate() {
        let w = 2.0 * PI * j as f64 * FS / padded as f64;
        let (nr, ni) = (k, w * b);
        let (dr, di) = (k - w * w * mass, w * b);
        let d2 = dr * dr + di * di;
        let (hr, hi) = ((nr * dr + ni * di) / d2, (ni * dr - nr * di) / d2);
        let (re, im) = (c.re * hr - c.im * hi, c.re * hi + c.im * hr);
        c.re = re;
        c.im = im;
    }
    let disk = dsp::irfft(spectrum, padded);
    let csv = noisy_csv("base,disk1", &base, &disk[..n], 11);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("hammer-on-base");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::write(dir.join("runs/hits.csv"), csv).unwrap();
    std::fs::write(
        dir.join("experiment.toml"),
        r#"schema = "ident.experiment/1"
name = "hammer-on-base"

[analysis]
fit = "per-link"
frequency_range_hz = [5.0, 400.0]

[[channel]]
name = "base"
role = "input"
quantity = "acceleration"
unit = "m/s^2"

[[channel]]
name = "disk1"
body = "disk1"
role = "output"
quantity = "acceleration"
unit = "m/s^2"

[model]
kind = "chain"
direction = "axial"
damping = "viscous"

[[model.body]]
name = "disk1"
mass_kg = 3.35

[[model.link]]
name = "wire1"
element = "wire"
material = "steel"
diameter_m = 0.0007
length_m = 0.151
count = 1
damping_ratio = 0.02

[[run]]
name = "hits"
file = "runs/hits.csv"
kind = "impact"
"#,
    )
    .unwrap();
    let s = run_quiet(dir.to_str().unwrap(), &tmp.path().join("out"));
    // Read as steady-state FRFs, the same hits gave ζ 0.0126 with a large residual and the
    // model rejected.
    let codes = warning_codes(&s);
    assert!(
        !codes.contains(&"large-residual") && !codes.contains(&"model-rejected"),
        "{codes:?}"
    );
    let link = &s["links"][0];
    let (correction, zeta_fit) = (
        link["correction"].as_f64().unwrap(),
        link["zeta_fit"].as_f64().unwrap(),
    );
    assert!(
        (correction / factor - 1.0).abs() < 0.005,
        "stiffness correction {correction} vs the truth {factor}"
    );
    assert!(
        (zeta_fit / zeta - 1.0).abs() <= ZETA_TOL,
        "the wire's ζ {zeta_fit} vs the truth {zeta}: the window's damping must not be in it"
    );
    let modes = s["measured_modes"].as_array().unwrap();
    let f_n = (k / mass).sqrt() / (2.0 * PI);
    let m = modes
        .iter()
        .find(|m| (m["f_hz"].as_f64().unwrap() / f_n - 1.0).abs() < 0.01)
        .unwrap_or_else(|| panic!("no measured mode near {f_n} Hz: {modes:?}"));
    let z = m["zeta"].as_f64().unwrap();
    assert!((z / zeta - 1.0).abs() <= ZETA_TOL, "measured ζ {z}");
    // The report draws the models through the hits' window, as the FRF was measured, and says so.
    let html = std::fs::read_to_string(tmp.path().join("out/report.html")).unwrap();
    assert!(
        html.contains("the model curves are drawn through the same window"),
        "the report does not say that its model curves are windowed"
    );
}
