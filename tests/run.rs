//! `ident run` on the bundled experiments, three-mass above all: the truth it was simulated from
//! (`truth.toml`) is recovered, the summary follows the `ident.summary/1` contract, and the
//! output is deterministic and atomic.

use crate::common::*;
use serde_json::Value;

fn truth() -> toml::Table {
    let text = std::fs::read_to_string(fixture("three-mass/truth.toml"))
        .expect("the fixture has its truth");
    text.parse().unwrap()
}

fn run_three_mass(out: &std::path::Path) -> Value {
    run_quiet("fixtures/three-mass", out)
}

fn num(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("expected a number, got {v}"))
}

/// The three-mass fixture's sensors carry white noise at 40 dB below each channel's RMS: every
/// period-locked run reports its channels' noise, the input's within [`NOISE_ASD_TOL`] of
/// 0.01 × its RMS as an ASD (σ·√(2/f_s)); runs that are not period-locked report none.
#[test]
fn period_locked_runs_report_each_channels_noise() {
    /// A median of some thousand variance estimates of 2(M − 1) ≥ 8 degrees of freedom: about
    /// 1 % in the ASD; 5 % is five of them.
    const NOISE_ASD_TOL: f64 = 0.05;
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    let mut locked = 0;
    for r in s["runs"].as_array().unwrap() {
        let noise = r["noise"].as_array();
        if r["kind"] != "periodic-chirp" {
            assert!(noise.is_none(), "{}: no noise entry", r["name"]);
            continue;
        }
        locked += 1;
        let noise = noise.expect("a period-locked run reports its noise");
        let names: Vec<&str> = noise
            .iter()
            .map(|n| n["channel"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["base", "disk1", "disk2", "cylinder"]);
        let expected = 0.01 * num(&r["input_rms"]) * (2.0 / num(&r["sample_rate_hz"])).sqrt();
        let input = num(&noise[0]["asd"]);
        assert!(
            (input / expected - 1.0).abs() < NOISE_ASD_TOL,
            "{}: input noise ASD {input:.4e}, the sensor's {expected:.4e}",
            r["name"]
        );
        assert!(noise[1..].iter().all(|n| num(&n["asd"]) > 0.0));
    }
    assert_eq!(locked, 3, "the three chirp runs");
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
    // the simulated SNR is 40 dB with 12–15 synchronous averages per band, for which the fit's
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
        // With the violin coupling in the refit, ζ is the link's own, not its effective damping
        // (which is 1.5–4.5σ above it on this fixture): within 3σ of the truth.
        let zsd = num(&got["zeta_fit_std"]);
        assert!(
            (z - zt).abs() <= 3.0 * zsd,
            "{name}: ζ {z} ± {zsd}, truth {zt}"
        );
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

/// Relative distance.
fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn three_mass_nonparametric_modes_match_the_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    let t = truth();
    // The LSCF poles of the stitched FRFs, independent of the physical model: f within ±0.1 %,
    // ζ within ±5 % (issue #5). The leakage-free synchronous averages are unbiased at the lines,
    // and with 12 averages at 40 dB the pole scatter is well below these bounds.
    for (m, tm) in s["modes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(t["mode"].as_array().unwrap())
    {
        let (f, ft) = (num(&m["f_meas_hz"]), tm["f_hz"].as_float().unwrap());
        assert!(
            rel(f, ft) <= 1e-3,
            "mode {}: f_meas {f}, truth {ft}",
            m["index"]
        );
        let (z, zt) = (num(&m["zeta_meas"]), tm["zeta"].as_float().unwrap());
        assert!(
            rel(z, zt) <= 0.05,
            "mode {}: ζ_meas {z}, truth {zt}",
            m["index"]
        );
    }
}

#[test]
fn three_mass_first_violin_mode_of_every_wire_is_found() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    let t = truth();
    let violin = s["violin"].as_array().unwrap();
    // Issue #5: the first violin mode of every wire within ±0.5 %. Each band's line spacing is
    // 0.125–0.5 Hz, 0.1 % or less of these frequencies, and the local fit of the violin shape
    // interpolates between lines.
    let truth_violin = t["violin"].as_array().unwrap();
    let mut firsts = 0;
    for tv in truth_violin
        .iter()
        .filter(|v| v["order"].as_integer() == Some(1))
    {
        let link = tv["link"].as_str().unwrap();
        let ft = tv["f_hz"].as_float().unwrap();
        let got = violin
            .iter()
            .find(|v| v["link"] == link && v["order"] == 1)
            .unwrap_or_else(|| panic!("{link}: violin order 1 ({ft:.1} Hz) not found"));
        let f = num(&got["f_meas_hz"]);
        assert!(rel(f, ft) <= 5e-3, "{link} order 1: {f} Hz, truth {ft} Hz");
        firsts += 1;
    }
    assert_eq!(
        firsts, 3,
        "every wire has a first violin mode in the 5–2000 Hz band"
    );
    // The refit with violin coupling gives every matched mode its coupling, frequency and
    // damping with standard deviations; the truth within 4σ.
    for v in violin.iter().filter(|v| v["link"].is_string()) {
        let (link, order) = (v["link"].as_str().unwrap(), v["order"].as_i64().unwrap());
        let tv = truth_violin
            .iter()
            .find(|t| t["link"].as_str() == Some(link) && t["order"].as_integer() == Some(order))
            .unwrap_or_else(|| panic!("{link} order {order} is not in the truth"));
        for (key, std, tkey) in [
            ("coupling", "coupling_std", "coupling"),
            ("zeta_meas", "zeta_meas_std", "damping_ratio"),
            ("f_meas_hz", "f_meas_std_hz", "f_hz"),
        ] {
            let (got, sd, want) = (num(&v[key]), num(&v[std]), tv[tkey].as_float().unwrap());
            assert!(
                (got - want).abs() <= 4.0 * sd,
                "{link} order {order} {key}: {got} ± {sd}, truth {want}"
            );
        }
    }
    // Nothing is reported where the truth has no resonance: every peak, matched or not, lies
    // within 1 % of a truth violin mode or chain mode.
    let resonances: Vec<f64> = truth_violin
        .iter()
        .chain(t["mode"].as_array().unwrap())
        .map(|v| v["f_hz"].as_float().unwrap())
        .collect();
    for v in violin {
        let f = num(&v["f_meas_hz"]);
        assert!(
            resonances.iter().any(|&r| rel(f, r) <= 0.01),
            "a peak at {f} Hz ({}) where the truth has no resonance",
            v["link"]
        );
    }
    for w in s["warnings"].as_array().unwrap() {
        assert_ne!(w["code"], "unexplained-peak", "{}", w["message"]);
    }
}

#[test]
fn lateral_nonparametric_modes_include_the_sub_hz_mode() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_quiet("fixtures/lateral", &tmp.path().join("report"));
    let text = std::fs::read_to_string(fixture("lateral/truth.toml")).unwrap();
    let t: toml::Table = text.parse().unwrap();
    let tm = &t["mode"].as_array().unwrap()[0];
    let (ft, zt) = (
        tm["f_hz"].as_float().unwrap(),
        tm["zeta"].as_float().unwrap(),
    );
    assert!(ft < 1.0, "the fixture's first mode is below 1 Hz");
    // The 0.26 Hz pendulum mode (ζ ≈ 0.11), from the LSCF poles: ±0.1 % in f, ±5 % in ζ.
    let m = &s["modes"].as_array().unwrap()[0];
    let (f, z) = (num(&m["f_meas_hz"]), num(&m["zeta_meas"]));
    assert!(rel(f, ft) <= 1e-3, "f_meas {f}, truth {ft}");
    assert!(rel(z, zt) <= 0.05, "ζ_meas {z}, truth {zt}");
    // The model fit (stiffness.scale and damping.scale of the mck model, accelerations over a
    // force: the fit divides the measured FRF by (iω)²) puts both modes on the truth, the
    // heavily damped 2.07 Hz one (ζ ≈ 0.4) too: ±0.1 % in f, ±5 % in ζ.
    assert_eq!(s["fit"]["converged"], true);
    assert!(
        s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .all(|w| w["code"] != "fit-at-bound" && w["code"] != "large-residual"),
        "{:?}",
        s["warnings"]
    );
    // The fitted parameters themselves, in fit.params (the mck model has no links): within 4σ
    // and ±1 % of the truth's stiffness.scale = 0.92 and damping.scale = 1.5.
    let params = s["fit"]["params"].as_array().unwrap();
    for name in ["stiffness.scale", "damping.scale"] {
        let p = params.iter().find(|p| p["name"] == name).unwrap();
        let want = t["params"][name].as_float().unwrap();
        let (v, sd) = (num(&p["value"]), num(&p["std"]));
        assert!(
            rel(v, want) <= 0.01 && (v - want).abs() <= 4.0 * sd,
            "{name}: {v} ± {sd}, truth {want}"
        );
    }
    for (m, tm) in s["modes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(t["mode"].as_array().unwrap())
    {
        let (ft, zt) = (
            tm["f_hz"].as_float().unwrap(),
            tm["zeta"].as_float().unwrap(),
        );
        let (f, z) = (num(&m["f_fit_hz"]), num(&m["zeta_fit"]));
        assert!(rel(f, ft) <= 1e-3, "f_fit {f}, truth {ft}");
        assert!(rel(z, zt) <= 0.05, "ζ_fit {z}, truth {zt}");
    }
}

#[test]
fn free_decays_give_the_damping_of_the_mode_they_ring_in() {
    let tmp = tempfile::tempdir().unwrap();
    let s = run_three_mass(&tmp.path().join("report"));
    let t = truth();
    // Free decays are simulated from the lumped truth model: they ring at its modes.
    let modes = truth_modes(&t);
    let decays = s["decays"].as_array().unwrap();
    assert!(!decays.is_empty());
    let mut checked = 0;
    for d in decays {
        let f = num(&d["f_hz"]);
        // The truth mode this decay rings in.
        let &(ft, zt) = modes
            .iter()
            .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
            .unwrap();
        assert!(
            ((f - ft) / ft).abs() < 0.01,
            "decay at {f} Hz matches no mode"
        );
        if d["zeta"].is_null() {
            continue;
        }
        let z = num(&d["zeta"]);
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
    coarse_sampling_is_warned_for_reported_decays_only(&s);
}

/// Every `coarse-sampling` warning names a reported decay of its run and channel, and every
/// reported decay with fewer than 8 samples per period has one. The three-mass decays are
/// sampled at 1280 Hz, 9 samples per period of its 142.6 Hz mode, so it has none (at 1024 Hz it
/// had five; `decay::tests::coarse_sampling_is_warned_for_the_reported_mode` makes one).
fn coarse_sampling_is_warned_for_reported_decays_only(s: &Value) {
    let decays = s["decays"].as_array().unwrap();
    // (run, channel, f_hz) of every warning: "run `R`, channel `C`: … of the F Hz mode; …".
    let warned: Vec<(String, String, f64)> = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["code"] == "coarse-sampling")
        .map(|w| {
            let m = w["message"].as_str().unwrap();
            let field = |after: &str| m.split(after).nth(1).unwrap().split('`').next().unwrap();
            let f = m
                .split(" of the ")
                .nth(1)
                .and_then(|r| r.split(" Hz mode").next())
                .and_then(|f| f.parse::<f64>().ok())
                .unwrap_or_else(|| panic!("no frequency in {m:?}"));
            (field("run `").into(), field("channel `").into(), f)
        })
        .collect();
    for (run, channel, f) in &warned {
        assert!(
            decays.iter().any(|d| d["run"] == run.as_str()
                && d["channel"] == channel.as_str()
                && (num(&d["f_hz"]) - f).abs() < 1e-3),
            "coarse-sampling warning of {run}/{channel} at {f} Hz, which is no reported decay"
        );
    }
    let mut coarse = 0;
    for d in decays {
        let rate = s["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["name"] == d["run"])
            .map(|r| num(&r["sample_rate_hz"]))
            .unwrap();
        let f = num(&d["f_hz"]);
        if rate < 8.0 * f {
            coarse += 1;
            assert!(
                warned.iter().any(|(r, c, wf)| d["run"] == r.as_str()
                    && d["channel"] == c.as_str()
                    && (wf - f).abs() < 1e-3),
                "{} / {} at {f} Hz has {:.1} samples per period and no warning",
                d["run"],
                d["channel"],
                rate / f
            );
        }
    }
    assert_eq!(warned.len(), coarse, "{warned:?}");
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

/// The spectral pass, the decays and the fit split their work over threads; the sums run in a
/// fixed order, so one thread gives the same bits as several.
#[test]
fn one_thread_gives_the_same_files_as_several() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, threads: &str| {
        let out = tmp.path().join(name);
        let o = ident_env(
            &[
                "run",
                "fixtures/three-mass",
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ],
            &[
                ("RAYON_NUM_THREADS", threads),
                ("SOURCE_DATE_EPOCH", "1700000000"),
            ],
        );
        assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
        out
    };
    let one = run("one", "1");
    let three = run("three", "3");
    for file in ["summary.json", "frf.parquet", "frf.uff"] {
        let a = std::fs::read(one.join(file)).unwrap();
        let b = std::fs::read(three.join(file)).unwrap();
        assert!(a == b, "{file} differs between 1 and 3 threads");
    }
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

/// The item of `items` whose frequency `f_of` is nearest `f`, if one is within 2 %.
fn nearest_within_2_percent<T>(items: &[T], f: f64, f_of: impl Fn(&T) -> f64) -> Option<&T> {
    items
        .iter()
        .filter(|g| (f_of(g) / f - 1.0).abs() <= 0.02)
        .min_by(|a, b| (f_of(a) - f).abs().total_cmp(&(f_of(b) - f).abs()))
}

/// For each kind of reported value, how many of them its 1σ holds the truth for, and how many
/// there are, over 50 seeds of `spec` (simulate → run): the links' corrections and damping
/// ratios, the violin modes' f and ζ (matched to the truth by link and order) and the wires' ε,
/// the measured modes' f and ζ (matched to the truth's modes within 2 %), and the free decays' ζ
/// (matched to the lumped truth's modes, which they ring at, within 2 %).
fn one_sigma_coverage(spec: &str) -> std::collections::BTreeMap<&'static str, (usize, usize)> {
    let mut cells: std::collections::BTreeMap<&'static str, (usize, usize)> = Default::default();
    let mut count = |kind: &'static str, value: &Value, std: &Value, truth: f64| {
        if let (Some(v), Some(s)) = (value.as_f64(), std.as_f64()) {
            let cell = cells.entry(kind).or_default();
            cell.0 += usize::from((v - truth).abs() <= s);
            cell.1 += 1;
        }
    };
    let float = |v: &toml::Value| v.as_float().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    for seed in 0..50u64 {
        let text = with_seed(spec, 7000 + seed);
        let spec_path = tmp.path().join(format!("s{seed}.toml"));
        std::fs::write(&spec_path, text).unwrap();
        let exp = tmp.path().join(format!("e{seed}"));
        let o = ident(&[
            "simulate",
            spec_path.to_str().unwrap(),
            "--out",
            exp.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let o = ident(&["run", exp.to_str().unwrap(), "--quiet"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let s: Value =
            serde_json::from_slice(&std::fs::read(exp.join("report/summary.json")).unwrap())
                .unwrap();
        // This seed's truth (its masses may be drawn, and its modes with them).
        let t: toml::Table = std::fs::read_to_string(exp.join("truth.toml"))
            .unwrap()
            .parse()
            .unwrap();
        for link in t["link"].as_array().unwrap() {
            let got = s["links"]
                .as_array()
                .unwrap()
                .iter()
                .find(|l| l["name"] == link["name"].as_str().unwrap())
                .unwrap();
            for (kind, value, std, truth) in [
                (
                    "corrections",
                    "correction",
                    "correction_std",
                    "stiffness_factor",
                ),
                ("link ζ", "zeta_fit", "zeta_fit_std", "damping_ratio"),
            ] {
                count(kind, &got[value], &got[std], float(&link[truth]));
            }
        }
        let mut wires_counted = Vec::new();
        for v in t["violin"].as_array().unwrap() {
            let (link, order) = (
                v["link"].as_str().unwrap(),
                v["order"].as_integer().unwrap(),
            );
            let Some(got) =
                s["violin"].as_array().unwrap().iter().find(|g| {
                    g["link"] == link && g["order"] == order && !g["f_meas_hz"].is_null()
                })
            else {
                continue;
            };
            for (kind, value, std, truth) in [
                ("violin f", "f_meas_hz", "f_meas_std_hz", "f_hz"),
                ("violin ζ", "zeta_meas", "zeta_meas_std", "damping_ratio"),
            ] {
                count(kind, &got[value], &got[std], float(&v[truth]));
            }
            // One coupling per wire, shared by its orders.
            if !wires_counted.contains(&link) {
                wires_counted.push(link);
                count(
                    "violin ε",
                    &got["coupling"],
                    &got["coupling_std"],
                    float(&v["coupling"]),
                );
            }
        }
        for m in t["mode"].as_array().unwrap() {
            let f = float(&m["f_hz"]);
            let index = m["index"].as_integer().unwrap();
            if let Some(g) = s["modes"]
                .as_array()
                .unwrap()
                .iter()
                .find(|g| g["index"].as_i64() == Some(index))
            {
                count("fitted-mode f", &g["f_fit_hz"], &g["f_fit_std_hz"], f);
            }
            if let Some(g) =
                nearest_within_2_percent(s["measured_modes"].as_array().unwrap(), f, |g| {
                    num(&g["f_hz"])
                })
            {
                count("measured-mode f", &g["f_hz"], &g["f_std_hz"], f);
                count(
                    "measured-mode ζ",
                    &g["zeta"],
                    &g["zeta_std"],
                    float(&m["zeta"]),
                );
            }
        }
        // Fitted masses (manifests that give them to ±σ), against the drawn truth.
        if let Some(params) = s["fit"]["params"].as_array() {
            for p in params {
                let name = p["name"].as_str().unwrap();
                if name.ends_with(".mass") {
                    count("masses", &p["value"], &p["std"], float(&t["params"][name]));
                }
            }
        }
        // Free decays ring at the lumped model's modes (they are simulated from it).
        for d in s["decays"].as_array().unwrap() {
            let f = num(&d["f_hz"]);
            let lumped = |m: &toml::Value| float(&m["f_lumped_hz"]);
            if let Some(m) = nearest_within_2_percent(t["mode"].as_array().unwrap(), f, lumped) {
                count(
                    "decay ζ",
                    &d["zeta"],
                    &d["zeta_std"],
                    float(&m["zeta_lumped"]),
                );
            }
        }
        std::fs::remove_dir_all(&exp).unwrap();
    }
    cells
}

/// `spec` with its top-level `seed = …` line set to `seed`.
fn with_seed(spec: &str, seed: u64) -> String {
    let at = spec.find("\nseed = ").expect("a spec has a seed") + 1;
    let end = at + spec[at..].find('\n').unwrap();
    format!("{}seed = {seed}{}", &spec[..at], &spec[end..])
}

/// The reported 1σ is calibrated (issue #5): over 50 seeds of the three-mass spec (its
/// periodic-chirp and free-decay runs), simulate → run, the truth lies within 1σ of the reported value in 60–80 % of the cases
/// (68 % for a Gaussian estimate with a correct error), for the corrections, the links' damping
/// ratios, the violin modes' f and ζ, the wires' ε, the measured modes' f and ζ and the free
/// decays' ζ (about 17 per seed: three modes on three channels of two decays). The truth's
/// wires couple their violin modes into their stiffness; the damping ratios are the links' own
/// because the refit holds that coupling (without it, the fitted ζ is the effective damping,
/// 1.6–3.4σ above; bench/fit/calibrate.py prints the pulls). The measured modes (the model-free
/// pole estimate) are held to the poles of the full truth model (`[[mode]]`, violin loss
/// included: the lumped model's ζ of the 142.6 Hz mode is 0.1 % lower, 1.5σ), and their σ counts
/// the input channel's noise, which enters every output's FRF alike (`LineNoise`; taken as
/// independent, the outputs gave 43 % and 35 %). Over the 150–250 values of each kind the
/// binomial spread of the fraction is 3–3.8 %, so 60–80 % is about −2 to +3 of it around 68 %.
///
/// It runs in CI (50 simulations, about two minutes in a debug build);
/// `cargo test --test main run::three_mass_one_sigma -- --nocapture` prints the figures.
#[test]
fn three_mass_one_sigma_is_calibrated_over_50_seeds() {
    let cells = one_sigma_coverage(&spec_with_runs("three-mass", &THREE_MASS_RUNS));
    assert_calibrated(&cells, &EVERY_KIND);
}

/// The spec `fixtures/specs/NAME.toml` with only the runs `keep`.
fn spec_with_runs(name: &str, keep: &[&str]) -> String {
    let spec = std::fs::read_to_string(root().join(format!("fixtures/specs/{name}.toml"))).unwrap();
    let mut parts = spec.split("[[run]]\n");
    let mut out = parts.next().unwrap().to_string();
    let mut kept = 0;
    for run in parts {
        if keep
            .iter()
            .any(|k| run.starts_with(&format!("name = \"{k}\"\n")))
        {
            out.push_str("[[run]]\n");
            out.push_str(run);
            kept += 1;
        }
    }
    assert_eq!(kept, keep.len(), "{keep:?} in {name}");
    out
}

/// The three-mass spec's periodic-chirp and free-decay runs.
const THREE_MASS_RUNS: [&str; 5] = [
    "chirp-low",
    "chirp-mid",
    "chirp-high",
    "decay-cylinder",
    "decay-disk1",
];

/// Every kind of value [`one_sigma_coverage`] counts in every study (`masses` only where the
/// manifest gives them to ±σ).
const EVERY_KIND: [&str; 9] = [
    "corrections",
    "link ζ",
    "fitted-mode f",
    "violin f",
    "violin ζ",
    "violin ε",
    "measured-mode f",
    "measured-mode ζ",
    "decay ζ",
];

/// Prints every cell of a coverage study, and holds each of `kinds` (at least 100 values) to
/// 60–80 % within 1σ.
fn assert_calibrated(
    cells: &std::collections::BTreeMap<&'static str, (usize, usize)>,
    kinds: &[&str],
) {
    for (kind, (inside, n)) in cells {
        println!(
            "{kind}: truth within 1σ in {inside}/{n} = {:.3}",
            *inside as f64 / *n as f64
        );
    }
    for kind in kinds {
        let (inside, n) = cells[kind];
        assert!(n >= 100, "{kind}: only {n} values");
        let frac = inside as f64 / n as f64;
        assert!(
            (0.6..=0.8).contains(&frac),
            "{kind}: truth within 1σ in {frac:.3}"
        );
    }
}

/// A second truth the model does not contain exactly: the three-mass spec with every body's
/// mass known only to ±2 % (`mass_std_kg` in the manifest) and the true masses drawn from that
/// spread per seed (`truth.draw_masses`), besides the violin coupling. The chain is driven at its
/// base, so the data see the masses only relative to each other: the fit frees disk2's and the
/// cylinder's relative to disk1's and places their common factor by the three priors, whose
/// spread (2 %/√3) is then nearly the whole of each correction's σ and of each mass's. Over 50
/// seeds every σ kind holds the truth within 1σ in 60–80 % of the cases, the fitted masses too;
/// the residual no longer grows with the mass error (a held mass 2 % off doubled the reduced χ²
/// at 40 dB and the model was rejected in half the seeds).
#[test]
fn three_mass_with_uncertain_masses_one_sigma_is_calibrated_over_50_seeds() {
    let mut spec = spec_with_runs("three-mass", &THREE_MASS_RUNS);
    for (body, mass) in [("disk1", 3.35), ("disk2", 3.35), ("cylinder", 15.88)] {
        let line = format!("name = \"{body}\"\nmass_kg = {mass}\n");
        assert!(spec.contains(&line), "{body} in the spec");
        spec = spec.replace(&line, &format!("{line}mass_std_kg = {:.6}\n", 0.02 * mass));
    }
    let spec = spec.replacen("[truth]\n", "[truth]\ndraw_masses = true\n", 1);
    let mut kinds = EVERY_KIND.to_vec();
    kinds.push("masses");
    assert_calibrated(&one_sigma_coverage(&spec), &kinds);
}

/// A truth whose recordings are timed off: the three-mass spec with every output channel's
/// sampling instant known only to ±100 ns relative to the input (`skew_std_s` in the manifest)
/// and the true skews drawn from that spread per seed (`truth.draw_skews`): the outputs' FRFs
/// carry e^{−iωτ}, a phase growing with frequency that a fit taking it as exact reads as
/// damping. The fit holds τ = 0 and adds its spread to each σ as a systematic part (the whole of
/// the damping ratios' σ, 81 % of the corrections'); the corrections and the links' damping
/// ratios hold the truth within 1σ in 60–80 % of the cases (random part alone: 30 % and 10 %),
/// the measured modes, the free decays and the violin modes, which so small a phase does not
/// move, likewise.
#[test]
fn three_mass_with_channel_skews_one_sigma_is_calibrated_over_50_seeds() {
    let spec = spec_with_runs("three-mass", &THREE_MASS_RUNS);
    assert_eq!(spec.matches("role = \"output\"\n").count(), 3);
    let spec = spec
        .replace(
            "role = \"output\"\n",
            "role = \"output\"\nskew_std_s = 1e-7\n",
        )
        .replacen("[truth]\n", "[truth]\ndraw_skews = true\n", 1);
    assert_calibrated(&one_sigma_coverage(&spec), &EVERY_KIND);
}

/// A third truth the model does not contain exactly, with violin orders above the band: the
/// two-mass spec's two-band runs (5–400 and 650–2000 Hz) with strongly coupled violin modes
/// (ε = 0.6) whose series each wire draws per seed (`[truth.violin] orders_max`,
/// `damping_ratio_spread`): 4 to 8 orders, each ζₙ log-normal around 0.002 with σ(ln ζ) = 0.3.
/// wire1's series (490 Hz apart) reaches the band's top after four orders and goes on above it
/// for 0–4 more, which no line of the band shows but whose loss below their frequency counts in
/// wire1's damping; the refit holds them at their expected damping, with the spread of the
/// stopping point and of the measured violin damping ratios as the systematic part of every σ
/// (without it wire1's ζ is 0 of 50 within 1σ: bench/fit/calibrate.py prints the random part
/// alone). wires2's series (200 Hz apart) ends inside the band, where the data show it. Every
/// kind of value but one holds the truth within 1σ in 60–80 % of the cases. The exception is the
/// fitted modes' frequency: `f_fit_hz` is a mode of the fitted lumped model, and with couplings
/// this strong the structure's poles (the truth's `f_hz`, violin coupling included) lie off the
/// lumped modes by more than their σ: 36 of 100 within 1σ. It is printed, and held only where
/// the coupling is weak (the other studies).
#[test]
fn two_mass_with_violin_orders_above_the_band_one_sigma_is_calibrated_over_50_seeds() {
    let spec = spec_with_runs("two-mass", &["chirp-low", "chirp-high", "decay-disk2"]);
    let violin = "[truth.violin]\ncoupling = 0.03\ndamping_ratio = 0.0015\norders = 2\n";
    assert!(spec.contains(violin), "the spec's violin truth");
    let spec = spec.replace(
        violin,
        "[truth.violin]\ncoupling = 0.6\ndamping_ratio = 0.002\norders = 4\norders_max = 8\n\
         damping_ratio_spread = 0.3\n",
    );
    let kinds: Vec<&str> = EVERY_KIND
        .into_iter()
        .filter(|k| *k != "fitted-mode f")
        .collect();
    assert_calibrated(&one_sigma_coverage(&spec), &kinds);
}

/// The two-mass recordings fitted with a one-body model: the fit converges as far as a wrong
/// model can, and is rejected (`fit.accepted: false`, the reason naming the measured modes it
/// lacks, the verdict saying so), while the right model on the same data is accepted.
#[test]
fn a_wrong_model_is_rejected_not_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let right = run_quiet("fixtures/two-mass", &tmp.path().join("right"));
    assert_eq!(right["fit"]["accepted"], true);
    assert_eq!(right["fit"]["reason"], Value::Null);

    let dir = tmp.path().join("wrong");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(fixture("two-mass/experiment.toml")).unwrap();
    let mut wrong = text.replace("[[model.body]]\nmass_kg = 3.35\nname = \"disk2\"\n\n", "");
    let (a, b) = (
        wrong.find("[[model.link]]\ncount = 3").unwrap(),
        wrong.find("[[run]]").unwrap(),
    );
    wrong.replace_range(a..b, "");
    let wrong = wrong.replace("body = \"disk2\"", "body = \"disk1\"");
    assert_ne!(wrong, text);
    std::fs::write(dir.join("experiment.toml"), wrong).unwrap();
    let runs = dir.join("runs");
    std::fs::create_dir_all(&runs).unwrap();
    for e in std::fs::read_dir(fixture("two-mass/runs")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, runs.join(p.file_name().unwrap())).unwrap();
    }
    let out = tmp.path().join("wrong-report");
    let o = ident(&["run", dir.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).contains("model rejected"), "{}", stdout(&o));
    let s: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["fit"]["accepted"], false);
    let reason = s["fit"]["reason"].as_str().unwrap();
    assert!(
        reason.contains("no mode near the measured mode"),
        "{reason}"
    );
    assert!(
        s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["code"] == "model-rejected")
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("The model does not describe the data"),
        "the verdict rejects it"
    );
}

/// A pole at the lower edge of a run's band (the one- and two-mass 300–1000 Hz runs start at
/// 300 Hz) wanders across its own bandwidth from order to order: it is not a measured mode, and
/// where it is stable in enough orders to be a candidate it is named in a `drifting-pole`
/// warning. Every measured mode is a resonance of the truth, a chain mode or a violin mode,
/// within 0.5 %. (The edge pole is stable in about 4 of the 20 orders, the least a candidate
/// needs, so a change of the spectra at the rounding level can take it below: the warning is
/// required of one fixture at least, not of each.)
#[test]
fn a_band_edge_pole_is_not_a_measured_mode() {
    let mut named = Vec::new();
    for name in ["one-mass", "two-mass"] {
        let tmp = tempfile::tempdir().unwrap();
        let s = run_quiet(&format!("fixtures/{name}"), &tmp.path().join("report"));
        let truth: toml::Table = std::fs::read_to_string(fixture(&format!("{name}/truth.toml")))
            .unwrap()
            .parse()
            .unwrap();
        let violins = truth["violin"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v["f_hz"].as_float().unwrap());
        let resonances: Vec<f64> = truth_poles(&truth)
            .into_iter()
            .map(|m| m.0)
            .chain(violins)
            .collect();
        let measured = s["measured_modes"].as_array().unwrap();
        assert!(!measured.is_empty());
        for m in measured {
            let f = m["f_hz"].as_f64().unwrap();
            assert!(
                resonances.iter().any(|&r| (f - r).abs() <= 0.005 * r),
                "{name}: measured mode at {f} Hz is none of the truth's {resonances:?}"
            );
        }
        let drifting: Vec<&str> = s["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|w| w["code"] == "drifting-pole")
            .map(|w| w["message"].as_str().unwrap())
            .collect();
        if drifting.iter().any(|m| m.contains("pole near 30")) {
            named.push(name);
        }
    }
    assert!(
        !named.is_empty(),
        "no fixture names its band-edge pole in a drifting-pole warning"
    );
}
