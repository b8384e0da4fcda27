//! The real-data validation suite (`bench/real/`): model-free runs of the F-16 ground vibration
//! test ([F16] in docs/physics.md) against what the source states and against two independent
//! references, both in `bench/real/reference.json`: sdypy-EMA's LSCF (`bench/real/peer_lscf.py`)
//! and local rational-fraction fits around each peak in scipy (`bench/real/local_fit.py`). The data are not in the repository: the suite runs when
//! `IDENT_REAL_DATA` names the directory that holds them, and says that it skipped otherwise.

use std::path::{Path, PathBuf};

use crate::common::*;
use serde_json::Value;

/// The data directory, or `None` (with a note on stderr) when the suite is skipped.
fn data_dir() -> Option<PathBuf> {
    match std::env::var_os("IDENT_REAL_DATA") {
        Some(d) => Some(PathBuf::from(d)),
        None => {
            eprintln!("real_data: skipped: IDENT_REAL_DATA does not name the real-data directory");
            None
        }
    }
}

/// Runs the manifest `bench/real/NAME` on the data file `FILE` of `data`, returns summary.json.
fn run_real(data: &Path, name: &str, file: &str, tmp: &Path) -> Value {
    let dir = tmp.join(name);
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::copy(
        root().join("bench/real").join(name).join("experiment.toml"),
        dir.join("experiment.toml"),
    )
    .unwrap();
    let src = data.join(file);
    assert!(src.is_file(), "IDENT_REAL_DATA has no {}", src.display());
    std::fs::copy(&src, dir.join("runs").join(file)).unwrap();
    run_quiet(dir.to_str().unwrap(), &tmp.join(format!("{name}-report")))
}

/// The modes of data set `set` in `bench/real/reference.json`: the peer's LSCF (`source` null)
/// or the local fits (`source` `"local_fit"`).
fn reference(source: Option<&str>, set: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(root().join("bench/real/reference.json")).unwrap();
    let r: Value = serde_json::from_str(&text).unwrap();
    let r = match source {
        Some(s) => &r[s],
        None => &r,
    };
    r[set]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["f_hz"].as_f64().unwrap(), m["zeta"].as_f64().unwrap()))
        .collect()
}

fn measured(s: &Value) -> Vec<(f64, f64)> {
    s["measured_modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["f_hz"].as_f64().unwrap(), m["zeta"].as_f64().unwrap()))
        .collect()
}

/// The issue's standard: within 1.5 % in f and a factor 1.6 in ζ of the reference.
const F_REL: f64 = 0.015;
const ZETA_FACTOR: f64 = 1.6;

/// The largest modal-synthesis error (and one less the smallest correlation) of a channel
/// whose modes were all found, at level 3 and at level 5.
const SYNTHESIS_ERROR: f64 = 0.05;
const SYNTHESIS_ERROR_L5: f64 = 0.08;

/// The measured mode that matches `(f, zeta)` of the reference, if any.
fn matching(modes: &[(f64, f64)], f: f64, zeta: f64) -> Option<(f64, f64)> {
    modes.iter().copied().find(|&(fm, zm)| {
        ((fm - f) / f).abs() <= F_REL && zm / zeta <= ZETA_FACTOR && zeta / zm <= ZETA_FACTOR
    })
}

#[test]
fn f16_multisine_modes_match_the_source_and_the_peer() {
    let Some(data) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let l3 = run_real(
        &data,
        "f16-fullmsine-l3",
        "f16_fullmsine_L3.csv",
        tmp.path(),
    );
    assert_eq!(l3["links"], Value::Array(vec![]));
    assert_eq!(l3["fit"], Value::Null);
    let m3 = measured(&l3);
    // Level 3: every mode of both references (the six resonances an engineer sees in the FRFs:
    // two below 5 Hz, wing bending near 5.2 Hz, 6.6, wing torsion near 7.3 Hz, 9.2).
    for source in [None, Some("local_fit")] {
        for (f, zeta) in reference(source, "f16_fullmsine_L3") {
            assert!(
                matching(&m3, f, zeta).is_some(),
                "level 3: no measured mode matches the reference ({source:?}) {f:.3} Hz, \
                 ζ {zeta:.4}: {m3:?}"
            );
        }
    }
    // The source: rigid-body modes below 5 Hz, bending near 5.2 Hz, torsion near 7.3 Hz.
    assert!(m3.iter().filter(|m| m.0 < 5.0).count() >= 2, "{m3:?}");
    let near = |modes: &[(f64, f64)], f: f64| {
        modes
            .iter()
            .copied()
            .filter(|m| (m.0 - f).abs() < 0.3)
            .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
    };
    assert!(near(&m3, 5.2).is_some(), "bending: {m3:?}");
    let torsion3 = near(&m3, 7.3).expect("torsion at level 3");

    // Level 5 (twice the force): the same six modes, against the local fits. The peer's LSCF is
    // not the reference here: at this level its poles sit at the edge of its stability criteria
    // and its answer for the weak 6.4 Hz mode and the torsion mode's damping changes with the
    // numpy it runs on (bench/real/README.md).
    let l5 = run_real(
        &data,
        "f16-fullmsine-l5",
        "f16_fullmsine_L5.csv",
        tmp.path(),
    );
    let m5 = measured(&l5);
    for (f, zeta) in reference(Some("local_fit"), "f16_fullmsine_L5") {
        assert!(
            matching(&m5, f, zeta).is_some(),
            "level 5: no measured mode matches the reference {f:.3} Hz, ζ {zeta:.4}: {m5:?}"
        );
    }
    // The modal synthesis from these modes rebuilds every channel's FRF: with the modes an
    // engineer sees all found, what is left is the noise, the nonlinear distortion and the
    // weak modes above 10 Hz (at level 3 an error of 1–2 % and a correlation above 0.98 as
    // measured; at level 5, with twice the distortion, 3–7 % and above 0.94).
    for (summary, bound) in [(&l3, SYNTHESIS_ERROR), (&l5, SYNTHESIS_ERROR_L5)] {
        for ch in summary["frf"].as_array().unwrap() {
            let (e, c) = (
                ch["synthesis_error"].as_f64().unwrap(),
                ch["synthesis_correlation"].as_f64().unwrap(),
            );
            assert!(
                e < bound && c > 1.0 - bound,
                "{}, {}: synthesis error {e}, correlation {c}",
                summary["experiment"],
                ch["channel"]
            );
        }
    }
    let torsion5 = near(&m5, 7.2).expect("torsion at level 5");
    // The source's levels: 36.8 N and 73.6 N RMS of force (over the whole record here).
    let level = |s: &Value| s["runs"][0]["input_rms"].as_f64().unwrap();
    let (rms3, rms5) = (level(&l3), level(&l5));
    assert!(
        (rms3 - 36.8).abs() < 0.05 * 36.8,
        "level 3 force RMS {rms3}"
    );
    assert!(
        (rms5 - 73.6).abs() < 0.05 * 73.6,
        "level 5 force RMS {rms5}"
    );
    assert!(
        torsion5.0 < torsion3.0 && torsion5.1 > torsion3.1,
        "the torsion mode softens and gains damping with the level: {torsion3:?} → {torsion5:?}"
    );

    // `ident compare` of the two levels follows every mode by frequency and shape and says what
    // the source describes of the torsion mode: softening, and more damping with level.
    let out = tmp.path().join("compare");
    let reports = |name: &str| tmp.path().join(format!("{name}-report"));
    let o = ident(&[
        "compare",
        reports("f16-fullmsine-l5").to_str().unwrap(),
        reports("f16-fullmsine-l3").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let tracks = c["level_dependence"].as_array().unwrap();
    let torsion = tracks
        .iter()
        .find(|t| (t["points"][0]["f_hz"].as_f64().unwrap() - torsion3.0).abs() < 1e-9)
        .expect("the torsion mode is followed");
    let points = torsion["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{torsion}");
    // Ordered by level, whatever the order given.
    assert_eq!(points[0]["experiment"], "f16-fullmsine-l3");
    assert!((points[1]["f_hz"].as_f64().unwrap() - torsion5.0).abs() < 1e-9);
    assert_eq!(
        torsion["trends"],
        serde_json::json!(["softening", "more-damping-with-level"])
    );
    let warned = c["warnings"].as_array().unwrap().iter().any(|w| {
        w["code"] == "level-dependent"
            && w["message"]
                .as_str()
                .unwrap()
                .contains("softening, more damping with level")
    });
    assert!(warned, "{}", c["warnings"]);

    // Both levels as two runs of one experiment: `ident run` studies them level by level and
    // finds what the comparison of the two experiments found, to the bit; its own FRFs and
    // modes are level 5's.
    let dir = tmp.path().join("f16-fullmsine-levels");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let manifest =
        std::fs::read_to_string(root().join("bench/real/f16-fullmsine-l3/experiment.toml"))
            .unwrap()
            .replace(
                r#"name = "f16-fullmsine-l3""#,
                r#"name = "f16-fullmsine-levels""#,
            );
    let manifest = format!(
        "{manifest}\n[[run]]\nname = \"msine-l5\"\nfile = \"runs/f16_fullmsine_L5.csv\"\n\
         kind = \"periodic-chirp\"\nperiod_s = 20.48\nband_hz = [2.0, 15.0]\n"
    );
    std::fs::write(dir.join("experiment.toml"), manifest).unwrap();
    for file in ["f16_fullmsine_L3.csv", "f16_fullmsine_L5.csv"] {
        std::fs::copy(data.join(file), dir.join("runs").join(file)).unwrap();
    }
    let both = run_quiet(dir.to_str().unwrap(), &tmp.path().join("levels-report"));
    assert_eq!(both["frf"][0]["bands"], serde_json::json!(["msine-l5"]));
    assert_eq!(measured(&both), measured(&l5));
    let within = both["level_dependence"].as_array().unwrap();
    assert_eq!(within.len(), tracks.len(), "{within:?}");
    for (w, t) in within.iter().zip(tracks) {
        assert_eq!(w["trends"], t["trends"], "{w} vs {t}");
        for (a, b) in w["points"]
            .as_array()
            .unwrap()
            .iter()
            .zip(t["points"].as_array().unwrap())
        {
            assert_eq!(a["f_hz"], b["f_hz"], "{w} vs {t}");
            assert_eq!(a["zeta"], b["zeta"], "{w} vs {t}");
        }
    }
    assert_eq!(
        within[0]["points"][0]["experiment"], "msine",
        "the lower level is named by its run"
    );
    let warned = both["warnings"].as_array().unwrap().iter().any(|w| {
        w["code"] == "level-dependent"
            && w["message"]
                .as_str()
                .unwrap()
                .contains("softening, more damping with level")
    });
    assert!(warned, "{}", both["warnings"]);
}

/// `ident init` on every real recording recognises what the source says was done: the
/// multisines as periodic with their period and band, the sine sweep as a sweep over its band,
/// the hammer test as its three hits; the shaker's voltage channel is left out.
#[test]
fn init_recognises_the_real_excitations() {
    let Some(data) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    // (file, kind, period_s, band_hz within 5 %)
    type Case<'a> = (&'a str, &'a str, Option<f64>, Option<(f64, f64)>);
    let cases: [Case; 4] = [
        (
            "f16_fullmsine_L3.csv",
            "periodic-chirp",
            Some(20.48),
            Some((2.0, 15.0)),
        ),
        (
            "f16_fullmsine_L5.csv",
            "periodic-chirp",
            Some(20.48),
            Some((2.0, 15.0)),
        ),
        ("f16_sinesw_L3.csv", "sweep", None, Some((2.0, 15.0))),
        (
            "f16_specialoddmsine_L2_validation.csv",
            "periodic-chirp",
            Some(40.96),
            None,
        ),
    ];
    for (i, (file, kind, period, band)) in cases.iter().enumerate() {
        let src = data.join(file);
        assert!(src.is_file(), "IDENT_REAL_DATA has no {}", src.display());
        let dir = tmp.path().join(format!("case{i}"));
        let o = ident(&[
            "init",
            dir.to_str().unwrap(),
            src.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(0), "{file}: {}", stderr(&o));
        let text = std::fs::read_to_string(dir.join("experiment.toml")).unwrap();
        let t: toml::Table = text.parse().unwrap();
        let run = &t["run"].as_array().unwrap()[0];
        assert_eq!(run["kind"].as_str(), Some(*kind), "{file}:\n{text}");
        if let Some(p) = period {
            let got = run["period_s"].as_float().unwrap();
            assert!((got / p - 1.0).abs() < 1e-9, "{file}: period {got}");
        }
        if let Some((lo, hi)) = band {
            let b = run["band_hz"].as_array().unwrap();
            let (glo, ghi) = (b[0].as_float().unwrap(), b[1].as_float().unwrap());
            assert!(
                (glo / lo - 1.0).abs() < 0.05 && (ghi / hi - 1.0).abs() < 0.05,
                "{file}: band {glo}–{ghi}"
            );
        }
        let channels = t["channel"].as_array().unwrap();
        let names: Vec<&str> = channels
            .iter()
            .map(|c| c["name"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            ["force", "acc_exc", "acc_wing", "acc_payload"],
            "{file}"
        );
        assert_eq!(channels[0]["role"].as_str(), Some("input"));
        assert_eq!(channels[0]["unit"].as_str(), Some("N"));
        assert!(
            text.contains("channel `voltage` left out"),
            "{file}:\n{text}"
        );
    }
    let src = data.join("impact_hits_1-3.csv");
    let dir = tmp.path().join("impact");
    let o = ident(&[
        "init",
        dir.to_str().unwrap(),
        src.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("experiment.toml")).unwrap();
    assert!(text.contains("the input is 3 impulse(s)"), "{text}");
    assert!(text.contains("kind = \"impact\""), "{text}");
}

/// The odd random-grid multisine at level 2: three periods of 16 384 samples, every excited line
/// odd and one in four odd lines left out (the README of the data). The FRF at the excited lines
/// gives the six modes of the full-grid data sets, and the unexcited lines show the distortion
/// the source describes: present at every level of this series, largest at the torsion mode.
#[test]
fn f16_odd_multisine_gives_the_modes_and_the_distortion_at_the_torsion_mode() {
    let Some(data) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let s = run_real(
        &data,
        "f16-oddmsine-l2",
        "f16_specialoddmsine_L2_validation.csv",
        tmp.path(),
    );
    // Level 2 is below level 3, and the modes move with level by less than the tolerances
    // (level 5 moves the torsion mode by 0.6 % and ζ by 2.5 times; see the test above).
    let modes = measured(&s);
    for (f, zeta) in reference(Some("local_fit"), "f16_fullmsine_L3") {
        assert!(
            matching(&modes, f, zeta).is_some(),
            "level 3's mode {f:.3} Hz, ζ {zeta:.4} not among {modes:?}"
        );
    }
    for ch in s["frf"].as_array().unwrap() {
        let e = ch["synthesis_error"].as_f64().unwrap();
        assert!(e <= SYNTHESIS_ERROR, "synthesis error {e} of {ch}");
    }
    // The grid: the odd lines 83..=613 of the 2-15 Hz range (0.0244 Hz apart), one in four
    // left out, so about 200 of its 533 lines excited.
    let d = &s["runs"][0]["distortion"];
    assert_eq!(d["odd_grid"], true, "{d}");
    let excited = d["excited_lines"].as_u64().unwrap();
    assert!((190..=210).contains(&excited), "{excited} excited lines");
    assert_eq!(excited + d["detection_lines"].as_u64().unwrap(), 533);
    let warned: Vec<&str> = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["code"] == "nonlinear-distortion")
        .map(|w| w["message"].as_str().unwrap())
        .collect();
    for c in d["channels"].as_array().unwrap() {
        let name = c["channel"].as_str().unwrap();
        assert!(
            warned.iter().any(|m| m.contains(&format!("`{name}`"))),
            "no nonlinear-distortion warning for {name}: {warned:?}"
        );
        let odd = c["levels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["class"] == "odd")
            .unwrap();
        assert_eq!(odd["exceeds_noise"], true, "{odd}");
        let peak = odd["peak_hz"].as_f64().unwrap();
        assert!(
            (7.0..7.7).contains(&peak),
            "{name}: odd-line distortion strongest at {peak} Hz, not at the torsion mode"
        );
    }
}

/// The sine sweep at level 3 (15 → 2 Hz at 0.05 Hz/s), deconvolved from its whole record: the
/// modes of the level-3 multisine, which Welch segments over the sweep do not give (a coherence
/// of 0.53 at the torsion mode, erratic shapes).
#[test]
fn f16_sine_sweep_is_deconvolved_into_the_multisine_modes() {
    let Some(data) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let s = run_real(&data, "f16-sinesw-l3", "f16_sinesw_L3.csv", tmp.path());
    let modes = measured(&s);
    // Every mode, the weak one near 6.5 Hz too: it stands 50–300 times above the sweep's noise
    // (bench/real/f16_sweep_65hz.py); weighted by the sweep's σ, which is large around the
    // nonlinear torsion mode beside it, the LSCF had not found it.
    for (f, zeta) in reference(Some("local_fit"), "f16_fullmsine_L3") {
        let found = modes
            .iter()
            .copied()
            .find(|&(fm, _)| ((fm - f) / f).abs() <= F_REL)
            .unwrap_or_else(|| panic!("no mode within 1.5 % of {f:.3} Hz: {modes:?}"));
        // The sweep dwells on each resonance with a sine of 28.8 N: the torsion mode, where the
        // joint's nonlinearity is largest, is more damped than under the multisine's 36.8 N RMS
        // spread over all lines; the others agree within the usual factor.
        if (f - 7.3).abs() < 0.2 {
            assert!(
                found.1 > zeta,
                "torsion ζ {} vs the multisine's {zeta}",
                found.1
            );
        } else {
            assert!(
                found.1 / zeta <= ZETA_FACTOR && zeta / found.1 <= ZETA_FACTOR,
                "{f:.3} Hz: ζ {} vs {zeta}",
                found.1
            );
        }
    }
    for ch in s["frf"].as_array().unwrap() {
        let e = ch["synthesis_error"].as_f64().unwrap();
        assert!(e <= SYNTHESIS_ERROR_L5, "synthesis error {e} of {ch}");
        assert!(ch["median_coherence"].as_f64().unwrap() > 0.9, "{ch}");
    }
}

/// The three measured hammer hits (pyFRF's showcase data), with a manifest that gives only the
/// kind and the file: the hits are found and all used, and the damping of the two strongest
/// modes, with the exponential window's share removed, agrees with the ring-down envelope of
/// each (`bench/real/impact_envelope.py`, `reference.json` `impact_envelope`) to the suite's
/// standard (a factor 1.6); the 2.64 kHz mode within 5 %.
#[test]
fn impact_hits_give_the_ring_down_damping() {
    let Some(data) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let s = run_real(&data, "impact-hits", "impact_hits_1-3.csv", tmp.path());
    let codes = warning_codes(&s);
    assert!(
        !codes.iter().any(|c| c.starts_with("hit-")),
        "every hit used: {codes:?}"
    );
    let modes = measured(&s);
    let text = std::fs::read_to_string(root().join("bench/real/reference.json")).unwrap();
    let r: Value = serde_json::from_str(&text).unwrap();
    for m in r["impact_envelope"]["modes"].as_array().unwrap() {
        let (f, zeta) = (m["f_hz"].as_f64().unwrap(), m["zeta"].as_f64().unwrap());
        let (_, z) = modes
            .iter()
            .copied()
            .find(|(fm, _)| (fm / f - 1.0).abs() < 0.002)
            .unwrap_or_else(|| panic!("no mode at {f} Hz: {modes:?}"));
        assert!(
            z / zeta <= ZETA_FACTOR && zeta / z <= ZETA_FACTOR,
            "{f} Hz: ζ {z} vs the envelope's {zeta}"
        );
        if f > 2000.0 {
            assert!((z / zeta - 1.0).abs() < 0.05, "{f} Hz: ζ {z} vs {zeta}");
        }
    }
    // The 900 Hz mode has a weak neighbour at 906 Hz, and its envelope's ζ grows late in the
    // decay (bench/real/impact_900hz_modes.py): its reference is the time-domain fit of three
    // damped exponentials over 0.03–0.6 s, per hit. Within 10 % of their mean (the frequency-
    // domain fits of that script with two and three modes give 0.00128–0.00151).
    let r900 =
        &r["impact_900hz"]["summary_900Hz_main_mode_zeta"]["time_domain_esprit_3exp_0.03-0.6s"];
    let span: Vec<f64> = r900
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let zeta_900 = 0.5 * (span[0] + span[1]);
    let (_, z) = modes
        .iter()
        .copied()
        .find(|(fm, _)| (fm / 900.0 - 1.0).abs() < 0.002)
        .unwrap();
    assert!(
        (z / zeta_900 - 1.0).abs() < 0.10,
        "900 Hz: ζ {z} vs the time-domain fits' {zeta_900}"
    );
    // The neighbours of H1's peaks at 810 and 851.5 Hz are modes too.
    for f in [810.0, 851.5] {
        assert!(
            modes.iter().any(|(fm, _)| (fm / f - 1.0).abs() < 0.002),
            "no mode at {f} Hz: {modes:?}"
        );
    }
    for ch in s["frf"].as_array().unwrap() {
        let e = ch["synthesis_error"].as_f64().unwrap();
        assert!(e <= 0.1, "synthesis error {e} of {ch}");
    }
}
