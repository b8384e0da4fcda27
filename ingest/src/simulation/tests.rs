//! Simulation specs: what they parse into, the errors that name the key, the files written.

use std::path::Path;

use identify::{ChannelSource, Hold, Quantity, SimExcitation, Truth};

use super::*;
use crate::experiment::RunKind;

const EXPERIMENT: &str = r#"
schema = "ident.simulation/1"
seed = 7

[experiment]
name = "one"
[experiment.model]
kind = "chain"
[[experiment.model.body]]
name = "disk1"
mass_kg = 3.35
[[experiment.model.link]]
name = "wire1"
element = "wire"
material = "steel"
diameter_m = 0.0007
length_m = 0.151
damping_ratio = 0.01
[[experiment.channel]]
name = "base"
role = "input"
quantity = "acceleration"
unit = "m/s^2"
[[experiment.channel]]
name = "acc1"
role = "output"
body = "disk1"
quantity = "acceleration"
unit = "m/s^2"
"#;

const RUNS: &str = r#"
[truth]
note = "a softer wire"
stiffness_factors = { wire1 = 0.7 }
[truth.violin]
coupling = 0.03
damping_ratio = 0.0015
[sensor]
snr_db = 40.0
[[run]]
name = "chirp"
kind = "periodic-chirp"
sample_rate_hz = 1024.0
band_hz = [5.0, 400.0]
period_s = 2.0
periods = 3
band_limited = true
[[run]]
name = "decay"
kind = "free-decay"
sample_rate_hz = 1024.0
body = "disk1"
force_n = 5.0
duration_s = 4.0
"#;

fn load(text: &str) -> Result<SimulationSpec, crate::Error> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("spec.toml");
    std::fs::write(&file, text).unwrap();
    SimulationSpec::load(&file)
}

#[track_caller]
fn refused(text: &str, needles: &[&str]) {
    let msg = load(text).err().expect("the spec is refused").to_string();
    assert!(msg.contains("spec.toml"), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "`{n}` not in: {msg}");
    }
}

#[test]
fn a_spec_parses_into_the_truth_sensor_and_runs() {
    let spec = load(&format!("{EXPERIMENT}{RUNS}")).unwrap();
    assert_eq!(spec.seed, 7);
    assert_eq!(spec.truth.stiffness_factors["wire1"], 0.7);
    assert_eq!(spec.truth.violin.unwrap().orders, 1);
    assert_eq!(spec.sensor.snr_db, Some(40.0));
    assert_eq!(
        spec.sources,
        vec![
            ChannelSource::Excitation,
            ChannelSource::Dof(0, Quantity::Acceleration)
        ]
    );
    assert_eq!(spec.runs[0].kind(), RunKind::PeriodicChirp);
    assert_eq!(
        spec.runs[0].block_samples,
        crate::WriterOptions::default().block_samples
    );
    assert!(matches!(
        spec.runs[0].excitation,
        SimExcitation::Chirp {
            band_limited: true,
            ..
        }
    ));
    assert_eq!(
        spec.runs[1].excitation,
        SimExcitation::Decay {
            dof: 0,
            hold: Hold::Force(5.0),
            duration_s: 4.0
        }
    );
    assert_eq!(spec.runs[1].band_hz, None);
}

#[test]
fn the_files_describe_the_runs_and_the_truth() {
    let spec = load(&format!("{EXPERIMENT}{RUNS}")).unwrap();
    let manifest = spec.manifest_text().unwrap();
    assert!(
        manifest.starts_with("schema = \"ident.experiment/1\"\n"),
        "{manifest}"
    );
    assert!(
        manifest.contains("file = \"runs/chirp.mcap\""),
        "{manifest}"
    );
    assert!(manifest.contains("period_s = 2.0"), "{manifest}");
    assert!(manifest.contains("kind = \"free-decay\""), "{manifest}");
    // The manifest is a valid experiment (its runs' files aside).
    let truth = Truth::build(&spec.model, &spec.truth).unwrap();
    assert!((truth.links[0].k_true_n_per_m / truth.links[0].k_nominal_n_per_m - 0.7).abs() < 1e-12);
    assert_eq!(truth.violin.len(), 1);
    let text = spec.truth_text(&truth).unwrap();
    assert!(text.contains("schema = \"ident.truth/1\""), "{text}");
    assert!(
        text.contains("[[violin]]") && text.contains("[[mode]]"),
        "{text}"
    );
    let readme = spec.readme("one.toml", "one", &truth);
    assert!(
        readme.contains("simulate fixtures/specs/one.toml --out fixtures/one"),
        "{readme}"
    );
    assert!(
        readme.contains("free decay after releasing a static force of 5 N on disk1"),
        "{readme}"
    );
    assert!(readme.contains("a softer wire"), "{readme}");
}

#[test]
fn errors_name_the_spec_and_the_key() {
    let runs = |extra: &str| format!("{EXPERIMENT}{extra}");
    refused(
        &runs("[truth]\nstiffness_factors = { wire9 = 0.7 }\n"),
        &["truth.stiffness_factors.wire9", "`wire1`"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"x\"\nkind = \"noise\"\nsample_rate_hz = 100.0\nband_hz = [1.0, 60.0]\nduration_s = 1.0\n",
        ),
        &["run[0].band_hz", "Nyquist"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"d\"\nkind = \"free-decay\"\nsample_rate_hz = 100.0\nbody = \"disk9\"\nforce_n = 1.0\nduration_s = 1.0\n",
        ),
        &["run[0].body", "disk9"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"d\"\nkind = \"free-decay\"\nsample_rate_hz = 100.0\nbody = \"disk1\"\nforce_n = 1.0\ndisplacement_m = 0.1\nduration_s = 1.0\n",
        ),
        &["run[0].displacement_m", "not both"],
    );
    refused(
        &runs("[truth]\nparams = { nope = 1.0 }\n"),
        &["truth.params.nope", "unknown parameter"],
    );
    refused(
        &runs("[sensor]\nsnr = 40\n"),
        &["sensor", "unknown key `snr`", "snr_db"],
    );
    refused(&runs(""), &["run", "at least one [[run]]"]);
    // A model-free experiment cannot be simulated: the truth is a model.
    let start = EXPERIMENT.find("[experiment.model]").unwrap();
    let end = EXPERIMENT.find("[[experiment.channel]]").unwrap();
    let free =
        format!("{}{}", &EXPERIMENT[..start], &EXPERIMENT[end..]).replace("body = \"disk1\"\n", "");
    refused(
        &format!(
            "{free}[[run]]\nname = \"n\"\nkind = \"noise\"\nsample_rate_hz = 1000.0\nband_hz = [1.0, 60.0]\nduration_s = 1.0\n"
        ),
        &["experiment.model", "nominal model"],
    );
    refused(
        &format!("{EXPERIMENT}\n[[run]]\nname = \"bad name\"\nkind = \"noise\"\n"),
        &["run[0].name"],
    );
    let multisine = |levels: &str| {
        runs(&format!(
            "[[run]]\nname = \"m\"\nkind = \"multisine\"\nsample_rate_hz = 1024.0\nband_hz = [5.0, 400.0]\nperiod_s = 2.0\nperiods = 3\n{levels}"
        ))
    };
    refused(
        &multisine("levels = [[100.0, 50.0, 0.1]]\n"),
        &["run[0].levels[0]", "lo_hz ≤ hi_hz"],
    );
    refused(
        &multisine("levels = [[100.0, 150.0, -0.1]]\n"),
        &["run[0].levels[0][2]"],
    );
    refused(
        &multisine("levels = [[100.0, 150.0]]\n"),
        &["run[0].levels[0]", "a row"],
    );
    refused(
        &multisine("levels = [[0.0, 1000.0, 0.0]]\n"),
        &["run[0].levels", "positive level"],
    );
    refused(
        &multisine("shape = \"log\"\n"),
        &["run[0]", "unknown key `shape`"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"x\"\nkind = \"noise\"\nsample_rate_hz = 1000.0\nband_hz = [1.0, 60.0]\nduration_s = 1e12\n",
        ),
        &["run[0].duration_s", "at most 134217728 samples"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"x\"\nkind = \"multisine\"\nsample_rate_hz = 1000.0\nband_hz = [1.0, 60.0]\nperiod_s = 1e4\nperiods = 1000\n",
        ),
        &["run[0].periods", "at most 134217728 samples"],
    );
    refused(
        &runs(
            "[[run]]\nname = \"x\"\nkind = \"multisine\"\nsample_rate_hz = 1000.0\nband_hz = [1.0, 60.0]\nperiod_s = 1e6\nperiods = 1\n",
        ),
        &["run[0].period_s", "2 to 33554432 samples"],
    );
    refused(
        &runs("[[run]]\nname = \"x\"\nkind = \"impact\"\nsample_rate_hz = 100.0\n"),
        &["run[0].kind", "multisine"],
    );
    assert!(Path::new(SIMULATION_SCHEMA).to_str().is_some());
}

/// A multisine run: parsed with its levels, recorded as a periodic run of its period (whole
/// samples), described in the README by its band, lines and levels.
#[test]
fn a_multisine_run_is_a_periodic_run_with_its_levels() {
    let text = format!(
        "{EXPERIMENT}[[run]]\nname = \"m\"\nkind = \"multisine\"\nsample_rate_hz = 1024.0\nband_hz = [5.0, 400.0]\nperiod_s = 2.0\nperiods = 4\namplitude = 3.0\nlevels = [[100.0, 200.0, 0.1]]\n"
    );
    let spec = load(&text).unwrap();
    assert_eq!(spec.runs[0].kind(), RunKind::PeriodicChirp);
    let SimExcitation::Multisine(m) = &spec.runs[0].excitation else {
        panic!("{:?}", spec.runs[0].excitation);
    };
    assert_eq!(
        (m.band_hz, m.n_periods, m.amplitude),
        ((5.0, 400.0), 4, 3.0)
    );
    assert_eq!(
        m.levels,
        vec![dsp::MultisineLevel {
            lo_hz: 100.0,
            hi_hz: 200.0,
            level: 0.1
        }]
    );
    let manifest = spec.manifest_text().unwrap();
    assert!(
        manifest.contains("kind = \"periodic-chirp\"") && manifest.contains("period_s = 2.0"),
        "{manifest}"
    );
    let truth = Truth::build(&spec.model, &spec.truth).unwrap();
    let readme = spec.readme("one.toml", "one", &truth);
    assert!(
        readme.contains("multisine 5–400 Hz (791 lines; relative levels 0.1 over 100–200 Hz)"),
        "{readme}"
    );
}

/// `truth.draw_masses` draws each uncertain body's true mass from N(mass_kg, mass_std_kg²) with
/// the spec's seed: the same seed gives the same mass, another seed another; the manifest keeps
/// the nominal mass and its σ. Without any `mass_std_kg` the key is refused, naming it.
#[test]
fn drawn_masses_follow_the_seed_and_need_a_mass_uncertainty() {
    let uncertain = EXPERIMENT.replace("mass_kg = 3.35\n", "mass_kg = 3.35\nmass_std_kg = 0.067\n");
    let with_draw = RUNS.replace("[truth]\n", "[truth]\ndraw_masses = true\n");
    let mass_of = |seed: u64| {
        let text = format!("{uncertain}{with_draw}").replace("seed = 7", &format!("seed = {seed}"));
        let spec = load(&text).unwrap();
        assert!(spec.truth.mass_seed.is_some());
        let truth = Truth::build(&spec.model, &spec.truth).unwrap();
        truth.model.get("disk1.mass").unwrap()
    };
    let (a, b) = (mass_of(7), mass_of(8));
    assert_eq!(a, mass_of(7), "the same seed, the same mass");
    assert_ne!(a, b, "another seed, another mass");
    for m in [a, b] {
        assert!(
            m != 3.35 && (m - 3.35).abs() < 5.0 * 0.067,
            "drawn mass {m}"
        );
    }
    // Without the key the truth keeps the nominal mass.
    let spec = load(&format!("{uncertain}{RUNS}")).unwrap();
    let truth = Truth::build(&spec.model, &spec.truth).unwrap();
    assert_eq!(truth.model.get("disk1.mass").unwrap(), 3.35);
    refused(
        &format!("{EXPERIMENT}{with_draw}"),
        &["truth.draw_masses", "mass_std_kg"],
    );
}

/// `[truth.violin] orders_max` and `damping_ratio_spread` draw each wire's violin series from the
/// spec's seed: its number of orders within `orders..=orders_max`, each ζₙ log-normal around
/// `damping_ratio`; the same seed gives the same series, and the truth lists what was drawn.
/// Without them every wire has `orders` orders at `damping_ratio`; `orders_max` below `orders`
/// is refused, naming the key.
#[test]
fn drawn_violin_series_follow_the_seed_and_stay_in_their_range() {
    let drawn = RUNS.replace(
        "damping_ratio = 0.0015\n",
        "damping_ratio = 0.0015\norders = 2\norders_max = 6\ndamping_ratio_spread = 0.3\n",
    );
    let series = |seed: u64| {
        let text = format!("{EXPERIMENT}{drawn}").replace("seed = 7", &format!("seed = {seed}"));
        let spec = load(&text).unwrap();
        let truth = Truth::build(&spec.model, &spec.truth).unwrap();
        truth
            .violin
            .iter()
            .map(|v| (v.order, v.damping_ratio))
            .collect::<Vec<_>>()
    };
    let all: Vec<Vec<(usize, f64)>> = (0..40).map(series).collect();
    assert_eq!(all[3], series(3), "the same seed, the same series");
    let counts: Vec<usize> = all.iter().map(Vec::len).collect();
    assert!(counts.iter().all(|n| (2..=6).contains(n)), "{counts:?}");
    // 40 draws from five counts: each is missed with probability 0.8⁴⁰ ≈ 1e-4.
    for n in 2..=6 {
        assert!(counts.contains(&n), "{n} orders never drawn: {counts:?}");
    }
    let ln: Vec<f64> = all
        .iter()
        .flatten()
        .map(|(_, z)| (z / 0.0015).ln())
        .collect();
    let mean = ln.iter().sum::<f64>() / ln.len() as f64;
    let sd = (ln.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (ln.len() - 1) as f64).sqrt();
    // About 160 draws: the sample σ is within 0.3·(1 ± 0.25) and the mean within 0.1 of 0 at
    // well over 3σ of their sampling spread.
    assert!(
        (sd - 0.3).abs() < 0.075 && mean.abs() < 0.1,
        "ln ζ: mean {mean}, σ {sd}"
    );
    let orders: Vec<usize> = all[0].iter().map(|(n, _)| *n).collect();
    assert_eq!(
        orders,
        (1..=orders.len()).collect::<Vec<_>>(),
        "orders 1, 2, … in turn"
    );
    // Without the keys: two orders at the given damping.
    let fixed = RUNS.replace(
        "damping_ratio = 0.0015\n",
        "damping_ratio = 0.0015\norders = 2\n",
    );
    let spec = load(&format!("{EXPERIMENT}{fixed}")).unwrap();
    assert!(spec.truth.violin.unwrap().draw.is_none());
    let truth = Truth::build(&spec.model, &spec.truth).unwrap();
    assert_eq!(truth.violin.len(), 2);
    assert!(truth.violin.iter().all(|v| v.damping_ratio == 0.0015));
    refused(
        &format!(
            "{EXPERIMENT}{}",
            RUNS.replace(
                "damping_ratio = 0.0015\n",
                "damping_ratio = 0.0015\norders = 3\norders_max = 2\n"
            )
        ),
        &["truth.violin.orders_max", "at least orders (3)"],
    );
    // A count is bounded before it sizes anything.
    refused(
        &format!(
            "{EXPERIMENT}{}",
            RUNS.replace(
                "damping_ratio = 0.0015\n",
                "damping_ratio = 0.0015\norders = 2\norders_max = 1000000000\n"
            )
        ),
        &["truth.violin.orders_max", "at most 64"],
    );
}

/// `skew_std_s` on an output channel reaches the channel's map (the fit holds the skew at zero,
/// known to that σ); on the input it is refused, naming the key. `truth.draw_skews` draws each
/// such channel's skew from the spec's seed into the sensor model and `truth.toml`'s
/// `[sensor.skew_s]`; without any `skew_std_s` it is refused.
#[test]
fn channel_skews_are_declared_on_outputs_and_drawn_from_the_seed() {
    let skewed = EXPERIMENT.replace(
        "body = \"disk1\"\nquantity = \"acceleration\"",
        "body = \"disk1\"\nskew_std_s = 1e-7\nquantity = \"acceleration\"",
    );
    assert_ne!(skewed, EXPERIMENT);
    let spec = load(&format!("{skewed}{RUNS}")).unwrap();
    let model = spec.experiment.build_model().unwrap().unwrap();
    let maps = spec.experiment.channel_maps(model.model()).unwrap();
    assert_eq!(maps[0].skew_std_s, 1e-7);
    assert!(
        spec.sensor.delays_s.is_empty(),
        "not drawn without draw_skews"
    );
    let drawn = RUNS.replace("[truth]\n", "[truth]\ndraw_skews = true\n");
    let delays = |seed: u64| {
        let text = format!("{skewed}{drawn}").replace("seed = 7", &format!("seed = {seed}"));
        load(&text).unwrap().sensor.delays_s
    };
    let d = delays(7);
    assert_eq!(d.len(), 2, "one per channel");
    assert_eq!(d[0], 0.0, "the input is the reference");
    assert!(d[1] != 0.0 && d[1].abs() < 5e-7, "{d:?}");
    assert_eq!(d, delays(7));
    assert_ne!(d, delays(8));
    let spec = load(&format!("{skewed}{drawn}")).unwrap();
    let truth = Truth::build(&spec.model, &spec.truth).unwrap();
    let text: toml::Table = spec.truth_text(&truth).unwrap().parse().unwrap();
    assert_eq!(
        text["sensor"]["skew_s"]["acc1"].as_float(),
        Some(d[1]),
        "truth.toml lists the drawn skew"
    );
    refused(
        &format!("{EXPERIMENT}{drawn}"),
        &["truth.draw_skews", "skew_std_s"],
    );
    let on_input = EXPERIMENT.replace(
        "role = \"input\"\n",
        "role = \"input\"\nskew_std_s = 1e-7\n",
    );
    refused(
        &format!("{on_input}{RUNS}"),
        &["channel[0].skew_std_s", "input"],
    );
}
