//! Nothing is lost under faults: two `ident run` of one experiment at once both finish with one
//! complete `report/`; a run killed at any moment leaves the previous `report/` in place and the
//! next run leaves nothing of the killed one behind; every command that reads an experiment
//! leaves it byte-identical. (A full disk is injected at the output writer, in
//! `reports/src/output.rs`.)

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use crate::common::*;

/// Kill points spread over one run's duration.
const KILLS: usize = 10;

/// Every file under `dir` (relative path → bytes), leaving out the top-level `skip` entries.
fn tree(dir: &Path, skip: &[&str]) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, skip: &[&str], out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let rel = path.strip_prefix(root).unwrap().to_path_buf();
            if dir == root && skip.iter().any(|s| rel == Path::new(s)) {
                continue;
            }
            if path.is_dir() {
                walk(root, &path, skip, out);
            } else {
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, skip, &mut out);
    out
}

/// A copy of the one-mass fixture in `tmp` (without a report).
fn one_mass(tmp: &Path) -> PathBuf {
    let src = fixture("one-mass");
    let dir = tmp.join("one-mass");
    for (rel, bytes) in tree(&src, &["report"]) {
        let to = dir.join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::write(to, bytes).unwrap();
    }
    dir
}

fn run_command(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ident"));
    c.args(["run", dir.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// The report's file names and its `summary.json`.
fn report(dir: &Path) -> (Vec<String>, Vec<u8>) {
    let out = dir.join("report");
    (
        entries(&out),
        std::fs::read(out.join("summary.json")).unwrap_or_default(),
    )
}

/// What a run leaves beside `report/` in the experiment directory: nothing but the inputs.
fn leftovers(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|n| n.starts_with(".report."))
        .collect()
}

#[test]
fn two_runs_of_one_experiment_at_once_both_finish_with_one_complete_report() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = one_mass(tmp.path());
    assert!(run_command(&dir).status().unwrap().success());
    let reference = report(&dir);
    assert!(!reference.1.is_empty());
    for _ in 0..3 {
        let (a, b) = (
            run_command(&dir).spawn().unwrap(),
            run_command(&dir).spawn().unwrap(),
        );
        for child in [a, b] {
            let o = child.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        assert_eq!(report(&dir), reference, "one complete report, not a mix");
        assert_eq!(leftovers(&dir), Vec::<String>::new());
    }
}

#[test]
fn a_run_killed_at_any_moment_leaves_the_previous_report_and_the_next_run_nothing_of_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = one_mass(tmp.path());
    let t0 = Instant::now();
    assert!(run_command(&dir).status().unwrap().success());
    let duration = t0.elapsed();
    let reference = report(&dir);
    let inputs = tree(&dir, &["report"]);
    for k in 0..KILLS {
        let mut child = run_command(&dir).spawn().unwrap();
        // From early in the pass to past the end of the writing.
        std::thread::sleep(duration.mul_f64((k as f64 + 0.5) / KILLS as f64 * 1.2));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        assert_eq!(
            report(&dir),
            reference,
            "kill {k} of {KILLS}: report/ is the previous or the new complete one"
        );
    }
    assert!(run_command(&dir).status().unwrap().success());
    assert_eq!(report(&dir), reference);
    assert_eq!(leftovers(&dir), Vec::<String>::new(), "after the next run");
    assert!(
        tree(&dir, &["report"]) == inputs,
        "the inputs are unchanged"
    );
}

#[test]
fn every_command_that_reads_an_experiment_leaves_it_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = one_mass(tmp.path());
    let before = tree(&dir, &[]);
    let d = dir.to_str().unwrap();
    let out = |name: &str| tmp.path().join(name).to_str().unwrap().to_string();
    let recording = dir.join("runs/chirp-low.mcap");
    let commands: Vec<Vec<String>> = vec![
        vec!["check".into(), d.into()],
        vec![
            "inspect".into(),
            recording.to_str().unwrap().into(),
            "--json".into(),
        ],
        vec![
            "frf".into(),
            d.into(),
            "--out".into(),
            out("frf"),
            "--quiet".into(),
        ],
        vec!["predict".into(), d.into(), "--json".into()],
        vec![
            "run".into(),
            d.into(),
            "--out".into(),
            out("run"),
            "--quiet".into(),
        ],
    ];
    for args in &commands {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = ident(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(
            tree(&dir, &[]) == before,
            "{args:?} changed the experiment directory"
        );
    }
    // With the default output, only report/ is new.
    let o = ident(&["run", d, "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(tree(&dir, &["report"]) == before);
    assert_eq!(leftovers(&dir), Vec::<String>::new());
}
