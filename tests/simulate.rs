//! End-to-end tests of `ident simulate`: a spec in a temporary directory gives a valid,
//! byte-for-byte reproducible experiment; bad specs exit 2, name the key and write nothing; the
//! committed fixtures regenerate exactly from their specs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ident(args: &[&Path]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ident"))
        .args(args)
        .output()
        .expect("the ident binary runs")
}

fn simulate(spec: &Path, out: &Path) -> Output {
    ident(&[Path::new("simulate"), spec, Path::new("--out"), out])
}

/// Every file under `dir`, by relative path, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("readable directory") {
            let p = entry.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("under dir").to_path_buf();
                out.insert(rel, std::fs::read(&p).expect("readable file"));
            }
        }
    }
    out
}

const SPEC: &str = r#"
schema = "ident.simulation/1"
seed = 7

[experiment]
name = "tiny"
description = "One disk on one wire"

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
name = "disk1"
role = "output"
body = "disk1"
quantity = "acceleration"
unit = "m/s^2"

[truth]
stiffness_factor = 0.7

[truth.violin]
coupling = 0.03
damping_ratio = 0.002

[sensor]
snr_db = 40.0
rolloff_hz = 5.0

[[run]]
name = "chirp"
kind = "periodic-chirp"
sample_rate_hz = 1024.0
band_hz = [5.0, 400.0]
period_s = 1.0
periods = 3

[[run]]
name = "decay"
kind = "free-decay"
sample_rate_hz = 1024.0
body = "disk1"
force_n = 2.0
duration_s = 1.0
"#;

fn write_spec(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).expect("spec written");
    p
}

#[test]
fn a_spec_gives_a_valid_reproducible_experiment() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let (a, b) = (tmp.path().join("a/tiny"), tmp.path().join("b/tiny"));
    for out in [&a, &b] {
        let o = simulate(&spec, out);
        assert!(
            o.status.success(),
            "simulate failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let check = ident(&[Path::new("check"), &a]);
    assert!(
        check.status.success(),
        "check failed: {}",
        String::from_utf8_lossy(&check.stderr)
    );
    let stdout = String::from_utf8_lossy(&check.stdout);
    assert!(stdout.contains("2 runs checked"), "{stdout}");
    let (fa, fb) = (files(&a), files(&b));
    let names: Vec<String> = fa.keys().map(|p| p.display().to_string()).collect();
    for want in [
        "experiment.toml",
        "truth.toml",
        "README.md",
        "runs/chirp.mcap",
        "runs/decay.mcap",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    assert_eq!(fa, fb, "two runs of the same spec differ");
    // Regenerating in place replaces the previous output and gives the same bytes again.
    let o = simulate(&spec, &a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files(&a), fb);
    // Nothing is left beside the output.
    let siblings: Vec<_> = std::fs::read_dir(tmp.path().join("a")).unwrap().collect();
    assert_eq!(siblings.len(), 1, "staging directories left behind");

    let truth = String::from_utf8(fa[Path::new("truth.toml")].clone()).unwrap();
    assert!(truth.contains("schema = \"ident.truth/1\""), "{truth}");
    assert!(truth.contains("stiffness_factor = 0.7"), "{truth}");
    let manifest = String::from_utf8(fa[Path::new("experiment.toml")].clone()).unwrap();
    assert!(
        manifest.starts_with("schema = \"ident.experiment/1\""),
        "{manifest}"
    );
    assert!(
        manifest.contains("file = \"runs/chirp.mcap\""),
        "{manifest}"
    );
    assert!(
        !manifest.contains("violin"),
        "the manifest is the nominal model: {manifest}"
    );
}

/// Every file of a simulated experiment has the permissions of a newly created file (0666 less
/// the umask), the recordings too, though they are written to a temporary file and renamed.
#[cfg(unix)]
/// A channel that gives its noise floor (`noise_asd`) is simulated with it, in place of the
/// `[sensor]` SNR, and `ident run` reads it back off the spread between the chirp's periods
/// within [`FLOOR_TOL`]; the README says so.
#[test]
fn a_channels_noise_floor_is_simulated_and_read_back() {
    /// A median over ~395 lines of variance estimates of 10 degrees of freedom: about 1.5 % in
    /// the ASD; 5 % is over three of them.
    const FLOOR_TOL: f64 = 0.05;
    let floors = [("base", 1e-3), ("disk1", 3e-4)];
    let mut text = SPEC.replace("periods = 3", "periods = 6");
    for (name, asd) in floors {
        let line = format!("name = \"{name}\"\nrole = ");
        assert!(text.contains(&line), "{name} in the spec");
        text = text.replace(
            &line,
            &format!("name = \"{name}\"\nnoise_asd = {asd}\nrole = "),
        );
    }
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), &text);
    let exp = tmp.path().join("exp");
    let o = simulate(&spec, &exp);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let readme = std::fs::read_to_string(exp.join("README.md")).unwrap();
    assert!(readme.contains("noise_asd"), "{readme}");
    let out = tmp.path().join("out");
    let o = ident(&[
        Path::new("run"),
        &exp,
        Path::new("--out"),
        &out,
        Path::new("--quiet"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let chirp = s["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "chirp")
        .expect("the chirp run");
    let noise = chirp["noise"]
        .as_array()
        .expect("a period-locked run reports its noise");
    for ((name, asd), n) in floors.iter().zip(noise) {
        assert_eq!(n["channel"], *name);
        let got = n["asd"].as_f64().unwrap();
        assert!(
            (got / asd - 1.0).abs() < FLOOR_TOL,
            "{name}: read {got:.4e}, simulated {asd:.4e}"
        );
    }
}

#[test]
fn simulated_files_are_readable_by_group_and_others() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    // The umask is set for the child, so the test does not depend on the caller's.
    for (umask, want) in [("022", 0o644), ("027", 0o640)] {
        let out = tmp.path().join(format!("umask-{umask}"));
        let o = Command::new("sh")
            .arg("-c")
            .arg(format!("umask {umask} && exec \"$0\" \"$@\""))
            .arg(env!("CARGO_BIN_EXE_ident"))
            .arg("simulate")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("sh runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let all = files(&out);
        for name in ["experiment.toml", "runs/chirp.mcap", "runs/decay.mcap"] {
            assert!(all.contains_key(Path::new(name)), "{name} missing");
        }
        for rel in all.keys() {
            let mode = std::fs::metadata(out.join(rel))
                .unwrap()
                .permissions()
                .mode()
                & 0o777;
            assert_eq!(
                mode,
                want,
                "umask {umask}: {} has mode {mode:o}, want {want:o}",
                rel.display()
            );
        }
    }
}

#[test]
fn bad_specs_exit_2_name_the_key_and_write_nothing() {
    let cases = [
        (
            SPEC.replace("snr_db = 40.0", "snr = 40.0"),
            "sensor: unknown key `snr`",
        ),
        (
            SPEC.replacen("sample_rate_hz = 1024.0", "sample_rate_hz = -1.0", 1),
            "run[0].sample_rate_hz",
        ),
        (
            SPEC.replace("force_n = 2.0", "force_n = 2.0\nforce = 1.0"),
            "run[1]: unknown key `force`",
        ),
        (
            SPEC.replace("kind = \"free-decay\"", "kind = \"ring-down\""),
            "run[1].kind",
        ),
        (
            SPEC.replace("body = \"disk1\"\nforce_n", "body = \"disk9\"\nforce_n"),
            "run[1].body",
        ),
        (
            SPEC.replace(
                "stiffness_factor = 0.7",
                "stiffness_factors = { wire7 = 0.7 }",
            ),
            "truth.stiffness_factors.wire7",
        ),
        (
            SPEC.replace("band_hz = [5.0, 400.0]", "band_hz = [5.0, 600.0]"),
            "run[0].band_hz",
        ),
        (
            SPEC.replace("mass_kg = 3.35", "mass = 3.35"),
            "model.body[0]: unknown key `mass`",
        ),
    ];
    for (text, key) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let spec = write_spec(tmp.path(), &text);
        let out = tmp.path().join("out");
        let o = simulate(&spec, &out);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {stderr}");
        assert!(stderr.contains(key), "stderr does not name {key}: {stderr}");
        assert!(!out.exists(), "{key}: output created");
        let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
        assert_eq!(
            left.len(),
            1,
            "{key}: something besides the spec was written"
        );
    }
}

#[test]
fn an_existing_directory_that_is_not_a_simulation_is_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let out = tmp.path().join("precious");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    let o = simulate(&spec, &out);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(files(&out).len(), 1);
}

/// Every committed fixture made by `ident simulate` regenerates byte for byte from its spec
/// (about 10 s in a debug build).
#[test]
fn committed_fixtures_regenerate_byte_identically() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut checked = 0;
    for entry in std::fs::read_dir(root.join("specs")).unwrap() {
        let spec = entry.unwrap().path();
        if spec.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let stem = spec.file_stem().unwrap().to_string_lossy().into_owned();
        let committed = root.join(&stem);
        if !committed.join("truth.toml").is_file() {
            continue;
        }
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join(&stem);
        let o = simulate(&spec, &out);
        assert!(
            o.status.success(),
            "{stem}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        // `ident run DIR` (the README's first command) writes DIR/report/, which git ignores and
        // which is not part of the simulation.
        let mut want = files(&committed);
        want.retain(|path, _| !path.starts_with("report"));
        let got = files(&out);
        assert_eq!(
            want.keys().collect::<Vec<_>>(),
            got.keys().collect::<Vec<_>>(),
            "{stem}: file lists differ"
        );
        for (path, bytes) in &want {
            assert!(
                got[path] == *bytes,
                "{stem}: {} differs from its regeneration",
                path.display()
            );
        }
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} fixtures found");
}
