//! Robustness of `ident run` (issue #5): experiments simulated from a known truth with poor data
//! (20 dB SNR, the shaker switched off, decays only) give `null` values with warnings where the
//! data do not support an answer, and values within their reported σ of the truth elsewhere — no
//! confident nonsense; free decays give ζ within ±2 % from ζ = 0.001 to 0.05 and near 0.1 Hz.
//!
//! The experiments are simulated into temporary directories from the specs in `tests/specs/`
//! (kept short so that the whole file runs in well under a minute in a debug build).

use std::path::Path;

use crate::common::*;
use serde_json::Value;

/// Values with a reported σ must lie within this many σ of the truth. With honest σ, 4σ is
/// exceeded by chance in 6e-5 of the cases (normal errors), so a failure means a biased value
/// or an underestimated σ.
const SIGMA_TOL: f64 = 4.0;
/// Free-decay damping ratios at 40 dB SNR: relative tolerance (issue #5).
const DECAY_ZETA_REL_TOL: f64 = 0.02;
/// A decay whose frequency is within this relative distance of a truth mode rings in that mode.
const MODE_MATCH_REL: f64 = 0.02;

fn spec(name: &str) -> String {
    std::fs::read_to_string(root().join("tests/specs").join(name))
        .unwrap_or_else(|e| panic!("tests/specs/{name}: {e}"))
}

/// Simulates `spec_text` into `dir/exp` and returns that directory.
fn simulate(spec_text: &str, dir: &Path) -> std::path::PathBuf {
    let spec_path = dir.join("spec.toml");
    std::fs::write(&spec_path, spec_text).unwrap();
    let exp = dir.join("exp");
    let o = ident(&[
        "simulate",
        spec_path.to_str().unwrap(),
        "--out",
        exp.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "simulate:\n{}", stderr(&o));
    exp
}

/// `ident run EXP --out OUT`: exit 0 without a panic, and a summary.json with every contract key.
fn run(exp: &Path, out: &Path) -> Value {
    let o = ident(&[
        "run",
        exp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "ident panicked:\n{err}");
    assert_eq!(o.status.code(), Some(0), "run:\n{err}");
    let s: Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap())
        .expect("summary.json is valid JSON");
    assert_eq!(s["schema"], "ident.summary/1");
    for key in [
        "runs", "frf", "links", "modes", "decays", "violin", "fit", "warnings",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks `{key}`");
    }
    assert!(out.join("frf.parquet").is_file());
    s
}

fn truth(exp: &Path) -> toml::Table {
    std::fs::read_to_string(exp.join("truth.toml"))
        .unwrap()
        .parse()
        .unwrap()
}

fn opt(v: &Value) -> Option<f64> {
    if v.is_null() {
        None
    } else {
        Some(
            v.as_f64()
                .unwrap_or_else(|| panic!("expected a number or null, got {v}")),
        )
    }
}

fn arr(v: &Value) -> &Vec<Value> {
    v.as_array()
        .unwrap_or_else(|| panic!("expected an array, got {v}"))
}

fn warning_codes(s: &Value) -> Vec<String> {
    arr(&s["warnings"])
        .iter()
        .map(|w| w["code"].as_str().unwrap().to_string())
        .collect()
}

/// A value with its σ is either `null` (then the summary carries warnings) or within
/// [`SIGMA_TOL`] σ of the truth; a value without a σ is a failure.
fn assert_null_or_within_sigma(s: &Value, what: &str, value: &Value, std: &Value, truth: f64) {
    match (opt(value), opt(std)) {
        (None, _) => assert!(
            !arr(&s["warnings"]).is_empty(),
            "{what} is null without a warning"
        ),
        (Some(v), Some(sd)) => {
            assert!(sd > 0.0 && sd.is_finite(), "{what}: σ = {sd}");
            assert!(
                (v - truth).abs() <= SIGMA_TOL * sd,
                "{what}: {v} ± {sd}, truth {truth}: {:.1} σ away",
                (v - truth).abs() / sd
            );
        }
        (Some(v), None) => panic!("{what} = {v} is reported without its σ"),
    }
}

/// A value without a σ of its own is either `null` or within `rel_tol` (relative) of the truth.
fn assert_null_or_close(what: &str, value: &Value, truth: f64, rel_tol: f64) {
    if let Some(v) = opt(value) {
        assert!(
            ((v - truth) / truth).abs() <= rel_tol,
            "{what}: {v}, truth {truth}, relative error {:.2e} > {rel_tol:.2e}",
            ((v - truth) / truth).abs()
        );
    }
}

/// Every decay entry: a ζ is reported only for a decay that rings in a truth mode, and then
/// within [`SIGMA_TOL`] of its reported σ; otherwise it is null with a warning.
fn check_decays(s: &Value, modes: &[(f64, f64)]) {
    for d in arr(&s["decays"]) {
        let what = format!("decay {} / {}", d["run"], d["channel"]);
        let f = opt(&d["f_hz"]);
        let mode = f.and_then(|f| {
            modes
                .iter()
                .find(|(ft, _)| ((f - ft) / ft).abs() <= MODE_MATCH_REL)
        });
        match mode {
            Some(&(_, zt)) => assert_null_or_within_sigma(s, &what, &d["zeta"], &d["zeta_std"], zt),
            None => assert!(
                d["zeta"].is_null(),
                "{what}: ζ = {} at {f:?} Hz, where the truth has no mode",
                d["zeta"]
            ),
        }
    }
}

#[test]
fn twenty_db_snr_gives_values_within_their_sigma_or_null() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = simulate(&spec("two-mass-20db.toml"), tmp.path());
    let s = run(&exp, &tmp.path().join("out"));
    let t = truth(&exp);
    let mut max_rel_std_c = 0.0f64;
    let mut max_rel_std_z = 0.0f64;
    for link in t["link"].as_array().unwrap() {
        let name = link["name"].as_str().unwrap();
        let got = arr(&s["links"])
            .iter()
            .find(|l| l["name"] == name)
            .unwrap_or_else(|| panic!("link {name} reported"));
        let c = link["stiffness_factor"].as_float().unwrap();
        let z = link["damping_ratio"].as_float().unwrap();
        assert_null_or_within_sigma(
            &s,
            &format!("{name} correction"),
            &got["correction"],
            &got["correction_std"],
            c,
        );
        assert_null_or_within_sigma(
            &s,
            &format!("{name} zeta_fit"),
            &got["zeta_fit"],
            &got["zeta_fit_std"],
            z,
        );
        if let (Some(v), Some(sd)) = (opt(&got["correction"]), opt(&got["correction_std"])) {
            max_rel_std_c = max_rel_std_c.max(sd / v);
        }
        if let (Some(v), Some(sd)) = (opt(&got["zeta_fit"]), opt(&got["zeta_fit_std"])) {
            max_rel_std_z = max_rel_std_z.max(sd / v);
        }
    }
    // The modes carry no σ of their own; bound it from the links'. The masses are fixed, so a
    // chain's ω² is homogeneous of degree 1 in the stiffnesses: the log-sensitivities of f to the
    // corrections are non-negative and sum to ½, so σ_f/f ≤ ½ max σ_c/c whatever the
    // correlations. A mode's ζ is homogeneous of degree 1 in the links' damping ratios (the
    // damping matrix is linear in them), and its dependence on the stiffnesses is of the same
    // order: σ_ζ/ζ ≤ max σ_ζ/ζ + ½ max σ_c/c. The nonparametric estimates come from the same
    // lines, with more free parameters: twice that.
    let rel_f = 0.5 * max_rel_std_c;
    let rel_z = max_rel_std_z + 0.5 * max_rel_std_c;
    let fitted = arr(&s["links"]).iter().any(|l| !l["correction"].is_null());
    for (m, (ft, zt)) in arr(&s["modes"]).iter().zip(truth_modes(&t)) {
        let i = &m["index"];
        if fitted {
            assert_null_or_close(
                &format!("mode {i} f_fit"),
                &m["f_fit_hz"],
                ft,
                SIGMA_TOL * rel_f,
            );
            assert_null_or_close(
                &format!("mode {i} zeta_fit"),
                &m["zeta_fit"],
                zt,
                SIGMA_TOL * rel_z,
            );
            assert_null_or_close(
                &format!("mode {i} f_meas"),
                &m["f_meas_hz"],
                ft,
                2.0 * SIGMA_TOL * rel_f,
            );
            assert_null_or_close(
                &format!("mode {i} zeta_meas"),
                &m["zeta_meas"],
                zt,
                2.0 * SIGMA_TOL * rel_z,
            );
        } else {
            assert!(m["f_fit_hz"].is_null(), "mode {i}: f_fit without a fit");
        }
    }
    check_decays(&s, &truth_modes(&t));
    // At 20 dB the fit still identifies the two links of this chain: the test would pass
    // vacuously on all-null output otherwise.
    assert!(fitted, "no link identified at 20 dB: {}", s["links"]);
    assert!(
        arr(&s["decays"]).iter().any(|d| !d["zeta"].is_null()),
        "no decay identified at 20 dB"
    );
}

/// The two-mass-20db truth has no violin modes and no other resonance: every violin entry or
/// unexplained peak reported on it is a noise peak.
#[test]
fn twenty_db_snr_reports_no_peaks_the_truth_lacks() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = simulate(&spec("two-mass-20db.toml"), tmp.path());
    let s = run(&exp, &tmp.path().join("out"));
    assert!(truth(&exp).get("violin").is_none());
    assert!(arr(&s["violin"]).is_empty(), "violin: {}", s["violin"]);
}

#[test]
fn shaker_off_gives_nulls_and_a_low_coherence_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = simulate(&spec("one-mass-shaker-off.toml"), tmp.path());
    let s = run(&exp, &tmp.path().join("out"));
    for l in arr(&s["links"]) {
        for key in ["correction", "k_fit_n_per_m", "zeta_fit"] {
            assert!(
                l[key].is_null(),
                "noise only: link {} {key} = {}",
                l["name"],
                l[key]
            );
        }
    }
    for m in arr(&s["modes"]) {
        for key in ["f_fit_hz", "zeta_fit", "f_meas_hz", "zeta_meas"] {
            assert!(
                m[key].is_null(),
                "noise only: mode {} {key} = {}",
                m["index"],
                m[key]
            );
        }
        assert!(m["f_pred_hz"].as_f64().is_some(), "the prediction stays");
    }
    assert!(
        arr(&s["violin"]).is_empty(),
        "noise only: violin entries {}",
        s["violin"]
    );
    let codes = warning_codes(&s);
    assert!(codes.iter().any(|c| c == "low-coherence"), "{codes:?}");
    assert!(codes.iter().any(|c| c == "no-identification"), "{codes:?}");
}

/// The one-mass decay spec with the truth's damping ratio `zeta`, about six time constants
/// long (the end of the record is noise, as in a real decay), seed `seed`.
fn one_mass_decay(zeta: f64, seed: u64) -> String {
    let f = 53.16;
    let tau = 1.0 / (zeta * 2.0 * std::f64::consts::PI * f);
    let dur = (6.0 * tau).max(0.5);
    let mut doc: toml::Table = spec("one-mass-decay.toml").parse().unwrap();
    doc.insert("seed".into(), toml::Value::Integer(seed as i64));
    let mut ratios = toml::Table::new();
    ratios.insert("wire1".into(), toml::Value::Float(zeta));
    doc.get_mut("truth")
        .and_then(toml::Value::as_table_mut)
        .expect("the spec has [truth]")
        .insert("damping_ratios".into(), ratios.into());
    doc.get_mut("run")
        .and_then(toml::Value::as_array_mut)
        .and_then(|runs| runs[0].as_table_mut())
        .expect("the spec has a [[run]]")
        .insert("duration_s".into(), toml::Value::Float(dur));
    toml::to_string(&doc).unwrap()
}

/// ζ through `ident run` on a decay-only one-mass experiment (issue #5 item 7: the fit is null,
/// the decays present) is within ±2 % of the truth, and within [`SIGMA_TOL`] of its σ.
fn check_one_mass_decay(zeta: f64, seed: u64) {
    {
        let tmp = tempfile::tempdir().unwrap();
        let exp = simulate(&one_mass_decay(zeta, seed), tmp.path());
        let s = run(&exp, &tmp.path().join("out"));
        let t = truth(&exp);
        let modes = truth_modes(&t);
        let (ft, zt) = modes[0];
        // A decay-only experiment (issue #5 item 7): no FRF, no fit, the prediction stays.
        assert!(s["fit"].is_null(), "ζ {zeta}: fit {}", s["fit"]);
        assert!(arr(&s["frf"]).is_empty());
        for l in arr(&s["links"]) {
            assert!(l["correction"].is_null() && l["zeta_fit"].is_null());
        }
        assert!(arr(&s["modes"])[0]["f_pred_hz"].as_f64().is_some());
        check_decays(&s, &modes);
        let d: Vec<&Value> = arr(&s["decays"])
            .iter()
            .filter(|d| !d["zeta"].is_null())
            .collect();
        assert_eq!(d.len(), 1, "ζ {zeta}: one mode, one ζ: {}", s["decays"]);
        let (z, f) = (opt(&d[0]["zeta"]).unwrap(), opt(&d[0]["f_hz"]).unwrap());
        assert!(((f - ft) / ft).abs() < 1e-3, "ζ {zeta}: f {f}, truth {ft}");
        assert!(
            ((z - zt) / zt).abs() <= DECAY_ZETA_REL_TOL,
            "ζ {zeta}: got {z} ({}), relative error {:.4}",
            d[0]["method"],
            ((z - zt) / zt).abs()
        );
    }
}

#[test]
fn free_decays_give_zeta_within_two_percent_from_0p001_to_0p02() {
    for (i, zeta) in [0.001, 0.005, 0.02].into_iter().enumerate() {
        check_one_mass_decay(zeta, 40 + i as u64);
    }
}

/// ζ = 0.05 at 53 Hz: the decay lasts about 25 periods above the noise and its spectral peak
/// is broad (half-power width 5 Hz on a 2 Hz resolution); it must stay one mode, in a band wide
/// enough not to distort it.
#[test]
fn free_decay_gives_zeta_within_two_percent_at_0p05() {
    check_one_mass_decay(0.05, 43);
}

#[test]
fn zsrm_fixture_decay_is_within_two_percent() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = fixture("zsrm");
    let s = run(&exp, &tmp.path().join("out"));
    let t = truth(&exp);
    let modes = truth_modes(&t);
    assert!(s["fit"].is_null(), "decays only: no fit");
    check_decays(&s, &modes);
    let d = arr(&s["decays"]);
    assert_eq!(d.len(), 1, "{}", s["decays"]);
    let z = opt(&d[0]["zeta"]).expect("ζ identified");
    let (ft, zt) = modes[0];
    assert!(((opt(&d[0]["f_hz"]).unwrap() - ft) / ft).abs() < 1e-3);
    assert!(
        ((z - zt) / zt).abs() <= DECAY_ZETA_REL_TOL,
        "ζ {z}, truth {zt}"
    );
}

/// The decay stage lists only modes that ring (issue #5): over several seeds, every decay entry
/// of the three-mass decays (modes at 15.1, 56 and 143 Hz, seen through the sensors' 5 Hz
/// high-pass) is a truth mode, the 15.1 and 56 Hz modes are found with a ζ on every channel of
/// the disk release (where they ring 30–70 dB above the noise), and a one-mass decay lists its
/// one mode and nothing else (the former −40 dB peak rule also listed noise peaks there).
#[test]
fn decays_list_only_true_modes() {
    let base: toml::Table = spec("three-mass-decays.toml").parse().unwrap();
    for seed in [11, 12] {
        let tmp = tempfile::tempdir().unwrap();
        let mut doc = base.clone();
        doc.insert("seed".into(), toml::Value::Integer(seed));
        let exp = simulate(&toml::to_string(&doc).unwrap(), tmp.path());
        let s = run(&exp, &tmp.path().join("out"));
        let modes = truth_modes(&truth(&exp));
        let decays = arr(&s["decays"]);
        for d in decays {
            let f = opt(&d["f_hz"]).expect("a decay entry has a frequency");
            assert!(
                modes
                    .iter()
                    .any(|(ft, _)| ((f - ft) / ft).abs() <= MODE_MATCH_REL),
                "seed {seed}: decay {} / {} at {f} Hz, where the truth has no mode",
                d["run"],
                d["channel"]
            );
        }
        for channel in ["disk1", "disk2", "cylinder"] {
            for &(ft, _) in &modes[..2] {
                assert!(
                    decays.iter().any(|d| d["run"] == "decay-disk1"
                        && d["channel"] == channel
                        && !d["zeta"].is_null()
                        && ((opt(&d["f_hz"]).unwrap() - ft) / ft).abs() <= MODE_MATCH_REL),
                    "seed {seed}: the {ft:.1} Hz mode is missing from decay-disk1 / {channel}: {}",
                    s["decays"]
                );
            }
        }
        check_decays(&s, &modes);
    }
    for seed in [21, 22, 23] {
        let tmp = tempfile::tempdir().unwrap();
        let exp = simulate(&one_mass_decay(0.011, seed), tmp.path());
        let s = run(&exp, &tmp.path().join("out"));
        assert_eq!(
            arr(&s["decays"]).len(),
            1,
            "seed {seed}: one mode, one decay entry: {}",
            s["decays"]
        );
    }
}

/// Calibration of `zeta_std` through the whole decay path (simulation with the fixture's sensors,
/// band-pass separation of the modes, the four estimators, the selection rule): the free decays
/// of fixtures/three-mass over 30 seeds. For an honest σ the truth lies within 1σ in 68 % of the
/// cases; 60–80 % is accepted (over the 510 decays the binomial spread of the fraction is 2.1 %;
/// the band allows for the correlation of a mode's decays on three channels of one release).
/// Prints the figure per mode and channel with `-- --nocapture`. Runs in CI (about 20 s in a
/// debug build).
#[test]
fn three_mass_decay_sigma_is_calibrated() {
    let base: toml::Table = spec("three-mass-decays.toml").parse().unwrap();
    let seeds = 30;
    let mut cells: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    for seed in 0..seeds {
        let tmp = tempfile::tempdir().unwrap();
        let mut doc = base.clone();
        doc.insert("seed".into(), toml::Value::Integer(3000 + seed));
        let exp = simulate(&toml::to_string(&doc).unwrap(), tmp.path());
        let s = run(&exp, &tmp.path().join("out"));
        let modes = truth_modes(&truth(&exp));
        for d in arr(&s["decays"]) {
            let (Some(f), Some(z), Some(sd)) =
                (opt(&d["f_hz"]), opt(&d["zeta"]), opt(&d["zeta_std"]))
            else {
                continue;
            };
            let Some(&(ft, zt)) = modes
                .iter()
                .find(|(ft, _)| ((f - ft) / ft).abs() <= MODE_MATCH_REL)
            else {
                panic!("a ζ at {f} Hz, where the truth has no mode");
            };
            let key = format!("{} / {} @ {ft:.1} Hz", d["run"], d["channel"]);
            let cell = cells.entry(key).or_default();
            cell.0 += 1;
            if (z - zt).abs() <= sd {
                cell.1 += 1;
            }
        }
    }
    let (mut n, mut inside) = (0, 0);
    for (key, (cn, ci)) in &cells {
        println!("{key}: truth within 1σ in {ci}/{cn}");
        n += cn;
        inside += ci;
    }
    let frac = inside as f64 / n as f64;
    println!("all decays: truth within 1σ in {inside}/{n} = {frac:.2}");
    assert!((0.6..=0.8).contains(&frac), "coverage {frac:.2}");
}
