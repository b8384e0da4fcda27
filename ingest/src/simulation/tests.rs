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
    assert!(Path::new(SIMULATION_SCHEMA).to_str().is_some());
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
