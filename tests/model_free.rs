//! Model-free experiments (no `[model]`, channels without `body`): the three-mass recordings
//! analysed as a test engineer would analyse a structure with no lumped model. The measured
//! modes are checked against the truth the recordings were simulated from (`truth.toml`), which
//! the analysis never sees.

use std::path::{Path, PathBuf};

use crate::common::*;
use serde_json::Value;

/// The three-mass experiment without its model: `[model]` and every `body` removed, the
/// recordings copied beside the manifest.
fn model_free_experiment(tmp: &Path) -> PathBuf {
    let text = std::fs::read_to_string(fixture("three-mass/experiment.toml")).unwrap();
    let (start, end) = (
        text.find("[model]").expect("the fixture has a model"),
        text.find("[[run]]").expect("the fixture has runs"),
    );
    assert!(
        start < end,
        "the model comes before the runs in the fixture"
    );
    let free: String = format!("{}{}", &text[..start], &text[end..])
        .lines()
        .filter(|l| !l.starts_with("body = "))
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        .replace("name = \"three-mass\"", "name = \"three-mass-free\"");
    let dir = tmp.join("free");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::write(dir.join("experiment.toml"), free).unwrap();
    for entry in std::fs::read_dir(fixture("three-mass/runs")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join("runs").join(path.file_name().unwrap())).unwrap();
    }
    dir
}

fn summary(out: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("expected a number, got {v}"))
}

/// Frequencies to 2e-5 relative and within 5σ, damping ratios to 2 %: the fixture's 40 dB
/// chirps give σ_f/f of a few 1e-6 and σ_ζ/ζ below 0.1 %, and the truth's violin coupling
/// (which no lumped pole estimate holds) moves the poles by less than that.
const F_REL: f64 = 2e-5;
const F_SIGMAS: f64 = 5.0;
const ZETA_REL: f64 = 0.02;
/// The modal synthesis' largest error (and one less its smallest correlation) per channel.
const SYNTHESIS_ERROR: f64 = 1e-3;

#[test]
fn a_model_free_experiment_runs_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = model_free_experiment(tmp.path());
    let d = dir.to_str().unwrap();

    let o = ident(&["check", d]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(
        stdout(&o).contains("no model (model-free)"),
        "{}",
        stdout(&o)
    );

    let out = tmp.path().join("report");
    let o = ident(&["run", d, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("measured"),
        "the text lists the measured modes:\n{text}"
    );
    let s = summary(&out);
    assert_eq!(s["links"], Value::Array(vec![]));
    assert_eq!(s["modes"], Value::Array(vec![]));
    assert_eq!(s["fit"], Value::Null);
    // The modal synthesis from the three modes rebuilds each FRF to within its noise (the
    // fixture's 40 dB chirps: error about 1e-5) and the violin peaks the modes lack.
    for ch in s["frf"].as_array().unwrap() {
        let (e, c) = (
            num(&ch["synthesis_error"]),
            num(&ch["synthesis_correlation"]),
        );
        assert!(
            e < SYNTHESIS_ERROR && c > 1.0 - SYNTHESIS_ERROR,
            "{}: synthesis error {e}, correlation {c}",
            ch["channel"]
        );
    }
    let modes = s["measured_modes"].as_array().unwrap();
    let text = std::fs::read_to_string(fixture("three-mass/truth.toml")).unwrap();
    let truth = truth_poles(&text.parse().unwrap());
    assert_eq!(modes.len(), truth.len(), "{modes:?}");
    for (i, (m, (f, zeta))) in modes.iter().zip(&truth).enumerate() {
        assert_eq!(m["index"], i + 1);
        let (fm, sf) = (num(&m["f_hz"]), num(&m["f_std_hz"]));
        assert!(
            ((fm - f) / f).abs() < F_REL && (fm - f).abs() < F_SIGMAS * sf,
            "mode {}: f {fm} ± {sf}, truth {f}",
            i + 1
        );
        let zm = num(&m["zeta"]);
        assert!(
            ((zm - zeta) / zeta).abs() < ZETA_REL,
            "mode {}: ζ {zm}, truth {zeta}",
            i + 1
        );
        assert!(m["band"].is_string(), "{m}");
        let shape = m["shape"].as_array().unwrap();
        let channels: Vec<&str> = shape
            .iter()
            .map(|e| e["channel"].as_str().unwrap())
            .collect();
        assert_eq!(channels, ["disk1", "disk2", "cylinder"]);
        let mags: Vec<f64> = shape
            .iter()
            .map(|e| num(&e["re"]).hypot(num(&e["im"])))
            .collect();
        let largest = mags.iter().copied().fold(0.0, f64::max);
        assert_eq!(largest, 1.0, "normalised to the largest: {shape:?}");
    }
    // The chain's mode shapes: all in phase; the cylinder against the disks; the disks against
    // each other.
    let signs = |i: usize| -> Vec<bool> {
        modes[i]["shape"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| num(&e["re"]) > 0.0)
            .collect::<Vec<_>>()
    };
    let same = |v: Vec<bool>, a: usize, b: usize| v[a] == v[b];
    assert!(
        same(signs(0), 0, 1) && same(signs(0), 1, 2),
        "mode 1 in phase"
    );
    assert!(
        same(signs(1), 0, 1) && !same(signs(1), 1, 2),
        "mode 2: cylinder against the disks"
    );
    assert!(!same(signs(2), 0, 1), "mode 3: disk1 against disk2");

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("id=\"measured-modes\""),
        "the report has the measured-mode table"
    );
    assert!(
        html.contains("id=\"stabilisation\"") && html.contains("modal synthesis"),
        "the report has the stabilisation diagram and the synthesis"
    );
    assert!(
        html.contains("model-free experiment"),
        "the verdict says there is no model"
    );

    let frf_out = tmp.path().join("frf");
    let o = ident(&["frf", d, "--out", frf_out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(frf_out.join("frf.parquet").is_file());

    // What needs a model says so.
    let o = ident(&["predict", d]);
    assert_refused(
        &o,
        &[
            "experiment.toml",
            "`ident predict` needs a nominal model",
            "[model]",
        ],
    );
}

#[test]
fn a_body_without_a_model_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = model_free_experiment(tmp.path());
    let manifest = dir.join("experiment.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let with_body = text.replacen(
        "name = \"disk1\"\n",
        "name = \"disk1\"\nbody = \"disk1\"\n",
        1,
    );
    assert_ne!(with_body, text);
    std::fs::write(&manifest, with_body).unwrap();
    let o = ident(&["check", dir.to_str().unwrap()]);
    assert_refused(&o, &["experiment.toml", "channel[1].body", "no [model]"]);
}

/// With a model, every model mode paired with a measured mode points at it.
#[test]
fn model_modes_point_at_their_measured_modes() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_quiet("fixtures/three-mass", &tmp.path().join("report"));
    let measured = s["measured_modes"].as_array().unwrap();
    let mut paired = 0;
    for m in s["modes"].as_array().unwrap() {
        if let Some(j) = m["measured"].as_u64() {
            let mm = &measured[j as usize - 1];
            assert_eq!(mm["index"], j);
            assert_eq!(mm["f_hz"], m["f_meas_hz"]);
            assert_eq!(mm["zeta"], m["zeta_meas"]);
            paired += 1;
        }
    }
    assert_eq!(paired, 3, "the three chain modes are measured");
}

/// `ident init` on the three-mass recordings (copied into the directory) drafts a manifest
/// whose run kinds, periods and bands are the fixture's own, which `ident check` accepts and
/// `ident run` analyses into the fixture's three modes.
#[test]
fn init_drafts_the_manifest_of_the_fixture_from_its_recordings() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("drafted");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let mut files = Vec::new();
    for entry in std::fs::read_dir(fixture("three-mass/runs")).unwrap() {
        let path = entry.unwrap().path();
        let copy = dir.join("runs").join(path.file_name().unwrap());
        std::fs::copy(&path, &copy).unwrap();
        files.push(copy);
    }
    files.sort();
    let d = dir.to_str().unwrap();
    let mut args = vec!["init", d];
    args.extend(files.iter().map(|f| f.to_str().unwrap()));
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let o = ident(&args);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).contains("next: ident check"), "{}", stdout(&o));
    let after: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    assert!(before == after, "the recordings are not modified");

    let text = std::fs::read_to_string(dir.join("experiment.toml")).unwrap();
    assert!(text.contains("# guessed:"), "{text}");
    let drafted: toml::Table = text.parse().unwrap();
    let fixture_manifest: toml::Table =
        std::fs::read_to_string(fixture("three-mass/experiment.toml"))
            .unwrap()
            .parse()
            .unwrap();
    let channels = drafted["channel"].as_array().unwrap();
    let role = |name: &str| {
        channels
            .iter()
            .find(|c| c["name"].as_str() == Some(name))
            .map(|c| c["role"].as_str().unwrap().to_string())
    };
    assert_eq!(role("base").as_deref(), Some("input"), "{text}");
    for out in ["disk1", "disk2", "cylinder"] {
        assert_eq!(role(out).as_deref(), Some("output"), "{text}");
    }
    let runs = drafted["run"].as_array().unwrap();
    assert_eq!(runs.len(), 7);
    for want in fixture_manifest["run"].as_array().unwrap() {
        let name = want["name"].as_str().unwrap();
        let got = runs
            .iter()
            .find(|r| r["name"].as_str() == Some(name))
            .unwrap_or_else(|| panic!("run {name} missing:\n{text}"));
        assert_eq!(got["file"], want["file"], "run {name}");
        assert_eq!(got["kind"], want["kind"], "run {name}:\n{text}");
        let f = |v: &toml::Value| v.as_float().unwrap();
        if let Some(p) = want.get("period_s") {
            assert!(
                (f(&got["period_s"]) / f(p) - 1.0).abs() < 1e-9,
                "run {name}"
            );
        }
        if let Some(band) = want.get("band_hz") {
            // The drafted band is where the input is: within 5 % of the band the simulation
            // was asked for, whose edges the chirps and the noise reach; within 10 % for the
            // sweep, whose 0.1-s fade-in (half a period at 5 Hz) blurs the frequency of its
            // first 0.3 s, in which it climbs 9 %.
            let tolerance = if name == "sweep" { 0.10 } else { 0.05 };
            let (w, g) = (band.as_array().unwrap(), got["band_hz"].as_array().unwrap());
            for (w, g) in w.iter().zip(g) {
                assert!(
                    (f(g) / f(w) - 1.0).abs() < tolerance,
                    "run {name}: {g} vs {w}"
                );
            }
        } else {
            assert!(got.get("band_hz").is_none(), "run {name}");
        }
    }

    let o = ident(&["check", d]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let out = tmp.path().join("report");
    let s = run_quiet(d, &out);
    assert_eq!(s["measured_modes"].as_array().unwrap().len(), 3, "{s}");

    // A second init never replaces the manifest.
    let o = ident(&args);
    assert_refused(&o, &["experiment.toml", "a manifest exists already"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("experiment.toml")).unwrap(),
        text
    );
    // A directory without a manifest points at `ident init`.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = ident(&["run", empty.to_str().unwrap()]);
    assert_refused(&o, &["experiment.toml", "no manifest", "ident init"]);
}

/// `ident init` refuses what it cannot draft, names the file and what to give, and writes
/// nothing: a recording that does not exist, a CSV without `time_s` and no rate; with the rate
/// the CSV is drafted with it.
#[test]
fn init_refuses_clearly_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("exp");
    let d = dir.to_str().unwrap();
    let missing = tmp.path().join("nowhere.csv");
    let o = ident(&["init", d, missing.to_str().unwrap()]);
    assert_refused(&o, &["nowhere.csv"]);
    assert!(!dir.join("experiment.toml").exists());

    // Two columns of a noise input and a resonant output, no time column.
    let csv = tmp.path().join("untimed.csv");
    let mut text = String::from("force,acc\n");
    let mut state = 12345u64;
    let (mut y1, mut y2) = (0.0f64, 0.0f64);
    for _ in 0..20_000 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let x = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let y = x + 1.96 * y1 - 0.98 * y2;
        (y2, y1) = (y1, y);
        text.push_str(&format!("{x},{y}\n"));
    }
    std::fs::write(&csv, text).unwrap();
    let c = csv.to_str().unwrap();
    let o = ident(&["init", d, c]);
    assert_refused(&o, &["untimed.csv", "--sample-rate-hz"]);
    assert!(!dir.join("experiment.toml").exists());

    let o = ident(&["init", d, c, "--sample-rate-hz", "2048", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");
    let drafted: toml::Table = std::fs::read_to_string(dir.join("experiment.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let run = &drafted["run"].as_array().unwrap()[0];
    assert_eq!(run["kind"].as_str(), Some("noise"));
    assert_eq!(run["sample_rate_hz"].as_float(), Some(2048.0));
    assert_eq!(
        run["file"].as_str(),
        Some(c),
        "outside DIR: the absolute path"
    );
    let o = ident(&["check", d]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
}
