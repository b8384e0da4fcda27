//! Helpers shared by the end-to-end tests of the `ident` binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path under `fixtures/`.
pub fn fixture(rel: &str) -> PathBuf {
    root().join("fixtures").join(rel)
}

/// Runs `ident` with `args` in `cwd`.
pub fn ident_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ident"))
        .args(args)
        .current_dir(cwd)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the ident binary runs")
}

/// Runs `ident` with `args` in the repository root.
pub fn ident(args: &[&str]) -> Output {
    ident_in(&root(), args)
}

/// Runs `ident` with `args` in the repository root with the environment variables `env` set.
pub fn ident_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ident"))
        .args(args)
        .current_dir(root())
        .env_remove("RUST_BACKTRACE")
        .envs(env.iter().copied())
        .output()
        .expect("the ident binary runs")
}

/// Stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts a bad-input refusal: exit code 2, no panic, and every `needle` in stderr.
pub fn assert_refused(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, stderr:\n{err}");
    assert!(!err.contains("panicked"), "ident panicked:\n{err}");
    for n in needles {
        assert!(err.contains(n), "stderr does not name `{n}`:\n{err}");
    }
}

/// The names in a directory, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|it| {
            it.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `ident run DIR --out OUT --quiet` (exit 0, nothing printed), and the `summary.json` written.
pub fn run_quiet(dir: &str, out: &Path) -> serde_json::Value {
    let o = ident(&["run", dir, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "--quiet prints nothing");
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

/// The codes of a summary's warnings, in order.
pub fn warning_codes(summary: &serde_json::Value) -> Vec<&str> {
    summary["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect()
}

/// The lumped truth model's modes `(f_lumped_hz, zeta_lumped)` of a fixture's or simulation's
/// `truth.toml`: what a fitted lumped model's modes and the free decays (simulated from the
/// lumped model) are compared with.
pub fn truth_modes(t: &toml::Table) -> Vec<(f64, f64)> {
    mode_pairs(t, "f_lumped_hz", "zeta_lumped")
}

/// The full truth model's poles `(f_hz, zeta)` of `truth.toml`'s `[[mode]]` (violin coupling
/// included): what the model-free pole estimate of the FRFs is compared with.
pub fn truth_poles(t: &toml::Table) -> Vec<(f64, f64)> {
    mode_pairs(t, "f_hz", "zeta")
}

fn mode_pairs(t: &toml::Table, f: &str, zeta: &str) -> Vec<(f64, f64)> {
    t["mode"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m[f].as_float().unwrap(), m[zeta].as_float().unwrap()))
        .collect()
}

/// Copies the directory `from` to `to`, leaving out any `report/` directory (a previous run's
/// output).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            if e.file_name() != "report" {
                copy_dir(&e.path(), &target);
            }
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}
