//! `ident plan`: the planned test executed by `ident simulate` (the prior as the truth, the
//! planned noise) and analysed by `ident run` reports the σ the plan predicted; it is shorter
//! than one broadband chirp reaching the same targets; a plan on a previous run's fit is
//! tighter; bad input is refused.

use std::path::Path;

use serde_json::Value;

use crate::common::{assert_refused, fixture, ident, stderr, stdout};

/// The closed loop's tolerance on every σ, relative: ±30 %, what a plan must hold to. The simulated test's σ
/// is itself an estimate (from each line's spread between periods, pooled over its neighbours
/// in short runs: a few per cent, up to some 15 % at two periods averaged).
const CLOSED_LOOP_TOL: f64 = 0.3;

fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn plan(dir: &Path, targets: &[&str], prior: Option<&Path>, out: &Path) -> Value {
    let mut args = vec!["plan", dir.to_str().unwrap()];
    for t in targets {
        args.extend(["--target", t]);
    }
    if let Some(p) = prior {
        args.extend(["--prior", p.to_str().unwrap()]);
    }
    args.extend(["--out", out.to_str().unwrap(), "--quiet"]);
    let o = ident(&args);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");
    read_json(&out.join("plan.json"))
}

/// `ident simulate OUT/plan.toml` then `ident run`: the summary.
fn execute(plan_dir: &Path, work: &Path) -> Value {
    let sim = work.join("sim");
    let o = ident(&[
        "simulate",
        plan_dir.join("plan.toml").to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let run = work.join("run");
    let o = ident(&[
        "run",
        sim.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    read_json(&run.join("summary.json"))
}

/// Every link's achieved correction_std and zeta_fit_std/zeta_fit against the planned value.
fn assert_closed_loop(plan: &Value, summary: &Value) {
    let planned = plan["planned"]["values"].as_array().unwrap();
    assert!(!planned.is_empty());
    for v in planned {
        let link = v["name"].as_str().unwrap();
        let in_summary = |key: &str, field: &str, want: Value| {
            summary[key]
                .as_array()
                .unwrap()
                .iter()
                .find(|l| l[field] == want)
                .unwrap_or_else(|| panic!("{link} in the summary"))
                .clone()
        };
        let l = match link.strip_prefix("mode ") {
            Some(i) => in_summary("modes", "index", Value::from(i.parse::<u64>().unwrap())),
            None => in_summary("links", "name", Value::from(link)),
        };
        let achieved = match v["kind"].as_str().unwrap() {
            "f_rel_std" => l["f_fit_std_hz"]
                .as_f64()
                .zip(l["f_fit_hz"].as_f64())
                .map(|(s, f)| s / f),
            "correction_std" => l["correction_std"].as_f64(),
            "zeta_rel_std" => l["zeta_fit_std"]
                .as_f64()
                .zip(l["zeta_fit"].as_f64())
                .map(|(s, z)| s / z),
            other => panic!("unknown kind {other}"),
        }
        .unwrap_or_else(|| panic!("{link}: {} not identified", v["kind"]));
        let predicted = v["predicted"].as_f64().unwrap();
        let ratio = achieved / predicted;
        assert!(
            (ratio - 1.0).abs() <= CLOSED_LOOP_TOL,
            "{link} {}: achieved {achieved:.3e}, planned {predicted:.3e} (ratio {ratio:.3})",
            v["kind"]
        );
        assert!(v["met"].as_bool().unwrap() && achieved <= v["target"].as_f64().unwrap() * 1.3);
    }
}

#[test]
fn three_mass_plan_is_shorter_than_a_broadband_chirp_and_its_sigma_hold_when_executed() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plan");
    let p = plan(
        &fixture("three-mass"),
        &[
            "correction_std=5e-5",
            "zeta_rel_std=0.005",
            "f_rel_std=2e-5",
        ],
        None,
        &out,
    );
    assert_eq!(p["schema"], "ident.plan/1");
    let (planned, naive, same) = (&p["planned"], &p["naive"], &p["naive_same_time"]);
    assert!(planned["met"].as_bool().unwrap(), "{planned}");
    let (tp, tn) = (
        planned["duration_s"].as_f64().unwrap(),
        naive["duration_s"].as_f64().unwrap(),
    );
    assert!(
        tp < tn,
        "planned {tp} s, one broadband chirp {tn} s to the same targets"
    );
    assert!(
        !same["met"].as_bool().unwrap(),
        "the broadband chirp of the planned time misses"
    );
    // The noise came from the recorded runs, the limits from what they drove.
    assert!(p["noise_source"].as_str().unwrap().contains("chirp-low"));
    assert!(
        p["limits_source"]
            .as_str()
            .unwrap()
            .contains("recorded runs")
    );
    // Every mode is in a band; the violin modes, none of which a band excites, are said to be.
    for m in p["modes"].as_array().unwrap() {
        assert!(m["band"].is_string(), "{m}");
    }
    let violin: Vec<&Value> = p["parasitic"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["kind"] == "violin")
        .collect();
    assert!(!violin.is_empty() && violin.iter().all(|v| v["band"].is_null()));
    // One period of each band, for a signal generator.
    for b in planned["bands"].as_array().unwrap() {
        let file = out.join(b["file"].as_str().unwrap());
        let text = std::fs::read_to_string(&file).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("time_s,base"));
        let samples: Vec<f64> = lines
            .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        let n = (b["period_s"].as_f64().unwrap() * b["sample_rate_hz"].as_f64().unwrap()).round();
        assert_eq!(samples.len() as f64, n, "{}", file.display());
        let peak = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let amplitude = b["amplitude"].as_f64().unwrap();
        assert!(peak <= amplitude * (1.0 + 1e-9) && peak > 0.5 * amplitude);
        // The same period as WAV: 32-bit float at the band's rate, the peak at 1.
        let wav = hound::WavReader::open(out.join(b["wav"].as_str().unwrap())).unwrap();
        let spec = wav.spec();
        assert_eq!(
            (spec.channels, spec.bits_per_sample, spec.sample_format),
            (1, 32, hound::SampleFormat::Float)
        );
        assert_eq!(
            f64::from(spec.sample_rate),
            b["sample_rate_hz"].as_f64().unwrap()
        );
        let wav: Vec<f32> = wav.into_samples::<f32>().map(Result::unwrap).collect();
        assert_eq!(wav.len(), samples.len());
        for (w, s) in wav.iter().zip(&samples) {
            assert!(
                (f64::from(*w) - s / peak).abs() < 1e-6,
                "{w} against {}",
                s / peak
            );
        }
    }
    let html = std::fs::read_to_string(out.join("plan.html")).unwrap();
    for needle in [
        "Predicted σ against the targets",
        "<svg",
        "Designs compared",
        "not excited",
    ] {
        assert!(html.contains(needle), "plan.html lacks {needle}");
    }
    let summary = execute(&out, tmp.path());
    assert_closed_loop(&p, &summary);
    // Asked to find the violin modes with the fixture's recorded noise: wire1's first order
    // (on disk1, just below it) is found; the orders seen only on the deeper channels are
    // stated out of reach, with the best their bands reach, and the prior's violin coupling
    // is the executed truth.
    let violin_out = tmp.path().join("violin-plan");
    let pv = plan(&fixture("three-mass"), &["violin=found"], None, &violin_out);
    let found: Vec<&Value> = pv["planned"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["kind"] == "violin_found")
        .collect();
    assert!(found.len() >= 5, "{found:?}");
    let wire1 = found
        .iter()
        .find(|v| v["name"] == "wire1 violin 1")
        .unwrap();
    assert!(wire1["met"].as_bool().unwrap() && wire1["predicted"].as_f64().unwrap() <= 0.1);
    assert!(
        found
            .iter()
            .any(|v| !v["met"].as_bool().unwrap() && v["best_reachable"].is_number())
    );
    assert!(
        std::fs::read_to_string(violin_out.join("plan.html"))
            .unwrap()
            .contains("out of reach")
    );
    assert!(
        std::fs::read_to_string(violin_out.join("plan.toml"))
            .unwrap()
            .contains("[truth.violin]")
    );
    // On the fit of the fixture's own recordings, whose violin modes it measured: the prior
    // carries them into plan.toml's [truth], and `ident simulate` executes it.
    let fitted = tmp.path().join("fixture-run");
    let o = ident(&[
        "run",
        fixture("three-mass").to_str().unwrap(),
        "--out",
        fitted.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let again = tmp.path().join("again");
    std::fs::create_dir(&again).unwrap();
    let p2 = plan(
        &fixture("three-mass"),
        &["correction_std=0.002"],
        Some(&fitted.join("summary.json")),
        &again.join("plan"),
    );
    assert!(p2["planned"]["met"].as_bool().unwrap());
    let spec = std::fs::read_to_string(again.join("plan/plan.toml")).unwrap();
    assert!(spec.contains("[truth.violin]") && spec.contains("violin.wires2.1.frequency"));
    let o = ident(&[
        "simulate",
        again.join("plan/plan.toml").to_str().unwrap(),
        "--out",
        again.join("sim").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
}

/// `--excitation multisine` on the three-mass fixture: bands that join modes put their power on
/// the modes' regions (a tenth of the amplitude between them), so the plan that meets
/// corrections to ±5·10⁻⁵ and ζ to ±0.5 % is shorter than the chirps'; `plan.toml` runs are
/// multisines that `ident simulate` executes, each band's period is in its CSV at the planned
/// peak, and the executed σ hold.
#[test]
fn three_mass_multisine_plan_is_shorter_than_the_chirps_and_holds_when_executed() {
    let tmp = tempfile::tempdir().unwrap();
    let targets = ["correction_std=5e-5", "zeta_rel_std=0.005"];
    let out = tmp.path().join("plan");
    let dir = fixture("three-mass");
    let o = ident(&[
        "plan",
        dir.to_str().unwrap(),
        "--target",
        targets[0],
        "--target",
        targets[1],
        "--excitation",
        "multisine",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let p = read_json(&out.join("plan.json"));
    let chirps = plan(&dir, &targets, None, &tmp.path().join("chirps"));
    let planned = &p["planned"];
    assert!(planned["met"].as_bool().unwrap(), "{planned}");
    let (tm, tc) = (
        planned["duration_s"].as_f64().unwrap(),
        chirps["planned"]["duration_s"].as_f64().unwrap(),
    );
    assert!(tm < tc, "multisines {tm} s, chirps {tc} s");
    assert_eq!(
        p["naive"]["bands"][0]["excitation"], "chirp",
        "the naive test is a chirp"
    );
    let bands = planned["bands"].as_array().unwrap();
    assert!(bands.iter().all(|b| b["excitation"] == "multisine"));
    assert!(
        bands
            .iter()
            .any(|b| !b["levels"].as_array().map_or(true, Vec::is_empty)),
        "a band joins modes and lowers the gap between them"
    );
    let spec = std::fs::read_to_string(out.join("plan.toml")).unwrap();
    assert!(spec.contains("kind = \"multisine\"") && spec.contains("levels = ["));
    for b in bands {
        let text = std::fs::read_to_string(out.join(b["file"].as_str().unwrap())).unwrap();
        let peak = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap().abs())
            .fold(0.0, f64::max);
        let amplitude = b["amplitude"].as_f64().unwrap();
        assert!(
            (peak / amplitude - 1.0).abs() < 1e-9,
            "{peak} against {amplitude}"
        );
    }
    let summary = execute(&out, tmp.path());
    assert_closed_loop(&p, &summary);
}

#[test]
fn four_mass_closed_loop_holds_and_a_plan_on_its_fit_is_tighter() {
    let tmp = tempfile::tempdir().unwrap();
    let targets = ["correction_std=2e-5", "zeta_rel_std=0.002"];
    let first = tmp.path().join("first");
    std::fs::create_dir(&first).unwrap();
    let p1 = plan(&fixture("four-mass"), &targets, None, &first.join("plan"));
    // Noise and limits from the manifest.
    assert_eq!(p1["noise_source"], "the manifest's noise_asd");
    assert!(p1["limits_source"].as_str().unwrap().contains("[shaker]"));
    assert!(p1["planned"]["met"].as_bool().unwrap());
    assert!(p1["stroke_m"].as_f64() == Some(0.005) && p1["max_test_s"].as_f64() == Some(3600.0));
    let s1 = execute(&first.join("plan"), &first);
    assert_closed_loop(&p1, &s1);
    // The first test's fit as the prior: the modes are known to 1 %, not 20 %; the bands are
    // narrower, their density higher, the test shorter.
    let second = tmp.path().join("second");
    std::fs::create_dir(&second).unwrap();
    let p2 = plan(
        &fixture("four-mass"),
        &targets,
        Some(&first.join("run/summary.json")),
        &second.join("plan"),
    );
    assert!(p2["prior"].as_str().unwrap().contains("summary.json"));
    assert!(p2["frequency_uncertainty"].as_f64().unwrap() <= 0.011);
    assert!(p2["planned"]["met"].as_bool().unwrap());
    let (t1, t2) = (
        p1["planned"]["duration_s"].as_f64().unwrap(),
        p2["planned"]["duration_s"].as_f64().unwrap(),
    );
    assert!(
        t2 < 0.8 * t1,
        "the prior's plan takes {t2} s, the design's {t1} s"
    );
    let width = |p: &Value| -> f64 {
        p["planned"]["bands"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["band_hz"][1].as_f64().unwrap() - b["band_hz"][0].as_f64().unwrap())
            .sum()
    };
    assert!(width(&p2) < 0.5 * width(&p1));
    let s2 = execute(&second.join("plan"), &second);
    assert_closed_loop(&p2, &s2);
}

/// Seeds of the violin closed loop.
const VIOLIN_SEEDS: u64 = 20;

/// `violin=found` on the one-mass chain (its wire's violin orders seen on the mass itself), each
/// order's frequency taken as known (`--violin-uncertainty 0`) and put where a test sees least
/// of it, halfway between two lines of its band: over [`VIOLIN_SEEDS`] executions the violin
/// search misses the orders the plan finds about as often as it predicts (its miss probability,
/// each at most 0.1), and every order the plan states unreachable within the limits is missed.
#[test]
fn violin_modes_are_missed_as_often_as_the_plan_predicts() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plan");
    let o = ident(&[
        "plan",
        fixture("one-mass").to_str().unwrap(),
        "--target",
        "violin=found",
        "--violin-uncertainty",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    let p = read_json(&out.join("plan.json"));
    assert_eq!(p["violin"]["detection_probability"].as_f64(), Some(0.9));
    let values: Vec<&Value> = p["planned"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["kind"] == "violin_found")
        .collect();
    // (name, predicted miss probability, reachable) per order; its frequency halfway between
    // two lines of the band holding it.
    let mut orders = Vec::new();
    let mut truth = String::from("\n[truth.params]\n");
    for v in p["parasitic"].as_array().unwrap() {
        if v["kind"] != "violin" || v["band"].is_null() {
            continue;
        }
        let band = p["planned"]["bands"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["name"] == v["band"])
            .unwrap();
        let t = band["period_s"].as_f64().unwrap();
        let halfway = ((v["f_hz"].as_f64().unwrap() * t).floor() + 0.5) / t;
        let (link, order) = (v["link"].as_str().unwrap(), v["order"].as_u64().unwrap());
        truth += &format!("\"violin.{link}.{order}.frequency\" = {halfway}\n");
        let name = format!("{link} violin {order}");
        let planned = values.iter().find(|x| x["name"] == name.as_str()).unwrap();
        let miss = planned["predicted"].as_f64().unwrap();
        let reachable = planned["best_reachable"].is_null();
        assert_eq!(reachable, miss <= 0.1, "{name}: {planned}");
        orders.push((link.to_string(), order, miss, reachable));
    }
    assert!(
        orders.iter().filter(|o| o.3).count() >= 3,
        "three orders at least are found within the limits: {orders:?}"
    );
    assert!(
        orders.iter().any(|o| !o.3),
        "the highest are not: {orders:?}"
    );
    let spec = std::fs::read_to_string(out.join("plan.toml")).unwrap();
    assert!(!spec.contains("[truth.params]"));
    let mut missed = vec![0u64; orders.len()];
    for seed in 1..=VIOLIN_SEEDS {
        let dir = tmp.path().join(format!("seed-{seed}"));
        std::fs::create_dir(&dir).unwrap();
        let text = spec.replacen("\nseed = 1\n", &format!("\nseed = {seed}\n"), 1) + &truth;
        std::fs::write(dir.join("plan.toml"), text).unwrap();
        let summary = execute(&dir, &dir);
        for (i, (link, order, ..)) in orders.iter().enumerate() {
            let found = summary["violin"].as_array().unwrap().iter().any(|v| {
                v["link"].as_str() == Some(link.as_str()) && v["order"].as_u64() == Some(*order)
            });
            missed[i] += u64::from(!found);
        }
    }
    let n = VIOLIN_SEEDS as f64;
    let (mut expected, mut variance, mut observed) = (0.0, 0.0, 0.0);
    for ((name, order, miss, reachable), &m) in orders.iter().zip(&missed) {
        eprintln!("{name} violin {order}: predicted miss {miss:.3}, missed {m} of {VIOLIN_SEEDS}");
        if *reachable {
            expected += n * miss;
            variance += n * miss * (1.0 - miss);
            observed += m as f64;
        } else if *miss > 0.99 {
            assert_eq!(
                m, VIOLIN_SEEDS,
                "{name} {order}: planned all but missed, found"
            );
        }
    }
    // Binomial: at most three standard deviations (and one miss) above the predicted count,
    // and a miss at least: with no miss at all in 60 tries of miss probability 0.09 (p = 0.3 %)
    // the plan would overstate the misses, its tests longer than they need be.
    let sd = variance.sqrt();
    assert!(
        observed <= expected + 3.0 * sd + 1.0 && observed >= 1.0,
        "missed {observed} times, predicted {expected:.1} ± {sd:.1}"
    );
}

#[test]
fn plan_refuses_bad_targets_priors_and_limits_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let three = fixture("three-mass");
    let dir = three.to_str().unwrap();
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "f_std=0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(
        &o,
        &["unknown target `f_std`", "correction_std, zeta_rel_std"],
    );
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "correction_std=-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["correction_std", "positive"]);
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "violin=maybe",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["violin: expected `found`"]);
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "correction_std=0.01",
        "--violin-coupling",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--violin-coupling", "--target violin=found"]);
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "violin=found",
        "--violin-uncertainty",
        "0.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["violin frequency uncertainty", "±5 %"]);
    // A model that predicts no violin mode (a mass-spring matrix model).
    let o = ident(&[
        "plan",
        fixture("lateral").to_str().unwrap(),
        "--target",
        "violin=found",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(
        &o,
        &["experiment.toml", "violin=found", "chain models only"],
    );
    let not_summary = tmp.path().join("not-summary.json");
    std::fs::write(&not_summary, "{\"schema\": \"ident.plan/1\"}").unwrap();
    let o = ident(&[
        "plan",
        dir,
        "--target",
        "correction_std=0.01",
        "--prior",
        not_summary.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--prior", "not-summary.json", "ident.summary/1"]);
    // A four-mass experiment whose shaker limit is negative, and one with no noise model and
    // no recording to read it from.
    let text = std::fs::read_to_string(fixture("four-mass/experiment.toml")).unwrap();
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    for (manifest, needles) in [
        (
            text.replace("[300.0, 10.0]", "[300.0, -10.0]"),
            ["experiment.toml", "shaker.amplitude[1][1]"],
        ),
        (
            text.replace("noise_asd = 1e-3\n", ""),
            ["channel `base`", "noise_asd"],
        ),
        (
            text.replace("[5.0, 1000.0]", "[5.0, 1e9]"),
            ["broadband", "samples per period"],
        ),
    ] {
        std::fs::write(bad.join("experiment.toml"), manifest).unwrap();
        let o = ident(&[
            "plan",
            bad.to_str().unwrap(),
            "--target",
            "correction_std=0.01",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_refused(&o, &needles);
    }
    assert!(!out.exists(), "nothing written");
    // OUT may not be the experiment, nor any directory but an earlier plan.
    let copy = tmp.path().join("copy");
    crate::common::copy_dir(&fixture("four-mass"), &copy);
    let o = ident(&[
        "plan",
        copy.to_str().unwrap(),
        "--target",
        "correction_std=0.01",
        "--out",
        copy.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--out", "holds the experiment"]);
    assert!(
        copy.join("experiment.toml").is_file(),
        "the experiment is intact"
    );
}
