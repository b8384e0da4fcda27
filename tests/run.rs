//! `ident run` on the bundled three-mass experiment: the truth it was simulated from
//! (`truth.toml`) is recovered, the summary follows the `ident.summary/1` contract, and the
//! output is deterministic and atomic.

mod common;

use common::*;
use serde_json::Value;

fn truth() -> toml::Table {
    let text = std::fs::read_to_string(fixture("three-mass/truth.toml"))
        .expect("the fixture has its truth");
    text.parse().unwrap()
}

fn run_three_mass(out: &std::path::Path) -> Value {
    let o = ident(&[
        "run",
        "fixtures/three-mass",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("expected a number, got {v}"))
}

#[test]
fn three_mass_recovers_the_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    assert_eq!(s["schema"], "ident.summary/1");
    assert_eq!(s["experiment"], "three-mass");
    for key in [
        "runs", "frf", "links", "modes", "decays", "violin", "fit", "warnings",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks `{key}`");
    }
    let t = truth();
    // Stiffness corrections within ±0.01 (absolute, on the factor) and damping within ±5 %:
    // the simulated SNR is 40 dB with five synchronous periods per band, for which the fit's
    // own 1σ is below 0.001 on every factor.
    for link in t["link"].as_array().unwrap() {
        let name = link["name"].as_str().unwrap();
        let got = s["links"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["name"] == name)
            .expect("every link reported");
        let want = link["stiffness_factor"].as_float().unwrap();
        let c = num(&got["correction"]);
        assert!(
            (c - want).abs() <= 0.01,
            "{name}: correction {c}, truth {want}"
        );
        assert!(num(&got["correction_std"]) > 0.0);
        let z = num(&got["zeta_fit"]);
        let zt = link["damping_ratio"].as_float().unwrap();
        assert!(((z - zt) / zt).abs() <= 0.05, "{name}: ζ {z}, truth {zt}");
        // The attachment stiffness closes 1/k_fit = 1/k_pred + 1/k_a.
        let (kp, kf, ka) = (
            num(&got["k_pred_n_per_m"]),
            num(&got["k_fit_n_per_m"]),
            num(&got["k_attach_n_per_m"]),
        );
        assert!(((1.0 / kf - 1.0 / kp - 1.0 / ka) * kf).abs() < 1e-9);
    }
    // Fitted natural frequencies within ±0.1 %, ζ within ±5 %.
    for (m, tm) in s["modes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(t["mode"].as_array().unwrap())
    {
        let (f, ft) = (num(&m["f_fit_hz"]), tm["f_hz"].as_float().unwrap());
        assert!(
            ((f - ft) / ft).abs() <= 1e-3,
            "mode {}: f {f}, truth {ft}",
            m["index"]
        );
        let (z, zt) = (num(&m["zeta_fit"]), tm["zeta"].as_float().unwrap());
        assert!(
            ((z - zt) / zt).abs() <= 0.05,
            "mode {}: ζ {z}, truth {zt}",
            m["index"]
        );
        assert!(
            num(&m["f_pred_hz"]) > f,
            "the nominal model is stiffer than the truth"
        );
    }
    assert_eq!(s["fit"]["converged"], true);
}

#[test]
fn free_decays_give_the_damping_of_the_mode_they_ring_in() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    let t = truth();
    let modes = t["mode"].as_array().unwrap();
    let decays = s["decays"].as_array().unwrap();
    assert!(!decays.is_empty());
    let mut checked = 0;
    for d in decays {
        let f = num(&d["f_hz"]);
        // The truth mode this decay rings in.
        let tm = modes
            .iter()
            .min_by(|a, b| {
                let da = (a["f_hz"].as_float().unwrap() - f).abs();
                let db = (b["f_hz"].as_float().unwrap() - f).abs();
                da.total_cmp(&db)
            })
            .unwrap();
        let ft = tm["f_hz"].as_float().unwrap();
        assert!(
            ((f - ft) / ft).abs() < 0.01,
            "decay at {f} Hz matches no mode"
        );
        if d["zeta"].is_null() {
            continue;
        }
        let (z, zt) = (num(&d["zeta"]), tm["zeta"].as_float().unwrap());
        assert!(
            ((z - zt) / zt).abs() <= 0.02,
            "{} / {}: ζ {z}, truth {zt}",
            d["run"],
            d["channel"]
        );
        assert!(d["method"].is_string() && num(&d["zeta_std"]) > 0.0);
        checked += 1;
    }
    assert!(
        checked >= 3,
        "at least three decays must have a confident ζ"
    );
}

#[test]
fn the_same_inputs_give_the_same_summary() {
    let tmp = tempfile::tempdir().unwrap();
    run_three_mass(&tmp.path().join("a"));
    run_three_mass(&tmp.path().join("b"));
    let a = std::fs::read(tmp.path().join("a/summary.json")).unwrap();
    let b = std::fs::read(tmp.path().join("b/summary.json")).unwrap();
    assert_eq!(a, b);
    assert!(tmp.path().join("a/frf.parquet").is_file());
}

#[test]
fn a_prediction_only_experiment_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("experiment.toml"),
        "schema = \"ident.experiment/1\"\nname = \"p\"\ndescription = \"\"\n[model]\nkind = \"chain\"\n\
         [[model.body]]\nname = \"m\"\nmass_kg = 1.0\n[[model.link]]\nname = \"k\"\nelement = \"spring\"\n\
         stiffness_n_per_m = 100.0\n",
    )
    .unwrap();
    let o = ident(&["run", tmp.path().to_str().unwrap()]);
    assert_refused(&o, &["experiment.toml", "[[run]]", "ident predict"]);
    assert_eq!(entries(tmp.path()), ["experiment.toml"]);
}
