//! The bad-input corpus (`fixtures/bad/`): every case is refused with exit code 2, a message that
//! names the file and the offending item, and no output.

use crate::common::*;

/// `ident inspect` on a bad recording, run from an empty directory that must stay empty.
fn inspect_refuses(file: &str, needles: &[&str]) {
    inspect_refuses_in("recordings", file, needles);
}

/// [`inspect_refuses`] of `fixtures/bad/DIR/FILE`.
fn inspect_refuses_in(dir: &str, file: &str, needles: &[&str]) {
    let path = fixture(&format!("bad/{dir}/{file}"));
    let before = std::fs::read(&path).expect("the corpus file exists");
    let cwd = tempfile::tempdir().unwrap();
    let out = ident_in(cwd.path(), &["inspect", path.to_str().unwrap()]);
    let mut all = vec![file];
    all.extend_from_slice(needles);
    assert_refused(&out, &all);
    assert!(stdout(&out).is_empty(), "nothing may be printed on stdout");
    assert!(entries(cwd.path()).is_empty(), "inspect created files");
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "the input was modified"
    );
}

/// `ident check` on a bad experiment: refused, and nothing is written into the experiment.
fn check_refuses(case: &str, needles: &[&str]) {
    let dir = fixture(&format!("bad/experiments/{case}"));
    let before = entries(&dir);
    let out = ident(&["check", dir.to_str().unwrap()]);
    assert_refused(&out, needles);
    assert_eq!(entries(&dir), before, "check wrote into the experiment");
}

macro_rules! recording_cases {
    ($($name:ident: $file:literal => [$($needle:literal),*];)*) => {
        $(#[test] fn $name() { inspect_refuses($file, &[$($needle),*]); })*
    };
}

macro_rules! experiment_cases {
    ($($name:ident: $case:literal => [$($needle:literal),*];)*) => {
        $(#[test] fn $name() { check_refuses($case, &[$($needle),*]); })*
    };
}

recording_cases! {
    truncated: "truncated.mcap" => ["truncated"];
    bad_magic: "bad-magic.mcap" => ["magic"];
    crc_corrupted: "crc-corrupted.mcap" => ["CRC", "stored", "computed"];
    unknown_dtype: "unknown-dtype.mcap" => ["/daq", "dtype", "u8"];
    block_length: "block-length.mcap" => ["/daq", "sample index 100", "expected 176"];
    block_channels: "block-channels.mcap" => ["/daq", "n_channels"];
    gap: "gap.mcap" => ["/daq", "gap", "expected 200", "found 250"];
    overlap: "overlap.mcap" => ["/daq", "overlap", "expected 100", "found 90"];
    mismatched_rates: "mismatched-rates.mcap" => ["/daq/c", "/daq/ab", "sample_rate_hz"];
    mismatched_start: "mismatched-start.mcap" => ["/daq/c", "start"];
    nan: "nan.mcap" => ["channel `b`", "NaN", "sample index 137"];
    inf_csv: "inf.csv" => ["row 8", "column `b`", "inf"];
    empty: "empty.mcap" => ["empty"];
    wrong_encoding: "wrong-encoding.mcap" => ["x-ident-samples", "/log", "json", "/camera"];
    non_uniform_time: "non-uniform-time.csv" => ["row 13", "time_s"];
}

experiment_cases! {
    missing_channel: "missing-channel" => ["run.mcap", "`disk1`", "`base`, `disk2`"];
    missing_key: "missing-key" => ["experiment.toml", "model.link[0].length_m", "missing"];
    missing_run_file: "missing-run-file" => ["experiment.toml", "run[0].file", "absent.mcap"];
    negative_mass: "negative-mass" => ["experiment.toml", "model.body[0].mass_kg", "-3.35"];
    two_inputs: "two-inputs" => ["experiment.toml", "role = \"input\"", "`base`, `disk1`"];
    typo_key: "typo-key" => ["experiment.toml", "model.body[0]", "`mas_kg`", "did you mean `mass_kg`?"];
    unknown_key: "unknown-key" => ["experiment.toml", "`colour`", "valid keys are"];
    unresolved_body: "unresolved-body" => ["experiment.toml", "channel[1].body", "`disk9`"];
    wrong_schema: "wrong-schema" => ["experiment.toml", "schema", "ident.experiment/1"];
}

#[test]
fn every_corpus_file_has_a_test() {
    // A new corpus file without a case above would go untested.
    let listed = [
        "bad-magic.mcap",
        "block-channels.mcap",
        "block-length.mcap",
        "crc-corrupted.mcap",
        "empty.mcap",
        "gap.mcap",
        "inf.csv",
        "mismatched-rates.mcap",
        "mismatched-start.mcap",
        "nan.mcap",
        "non-uniform-time.csv",
        "overlap.mcap",
        "truncated.mcap",
        "unknown-dtype.mcap",
        "wrong-encoding.mcap",
    ];
    let on_disk: Vec<String> = entries(&fixture("bad/recordings"))
        .into_iter()
        .filter(|n| !n.ends_with(".md") && !n.ends_with(".py"))
        .collect();
    assert_eq!(on_disk, listed);
    for f in &on_disk {
        let size = std::fs::metadata(fixture(&format!("bad/recordings/{f}")))
            .unwrap()
            .len();
        assert!(size <= 100 * 1024, "{f} is {size} bytes, over 100 kB");
    }
    let experiments = entries(&fixture("bad/experiments"));
    assert_eq!(
        experiments,
        [
            "missing-channel",
            "missing-key",
            "missing-run-file",
            "negative-mass",
            "two-inputs",
            "typo-key",
            "unknown-key",
            "unresolved-body",
            "wrong-schema"
        ]
    );
}

#[test]
fn usage_errors_exit_2_and_name_the_flag() {
    let out = ident(&[
        "inspect",
        "fixtures/python-mcap/two-groups.mcap",
        "--sample-rate-hz=-5",
    ]);
    assert_refused(&out, &["--sample-rate-hz"]);
    let out = ident(&["inspect"]);
    assert_refused(&out, &["FILE"]);
    let out = ident(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

/// A run whose band lies outside the analysis range is refused with both ranges named, and
/// nothing is written.
#[test]
fn a_run_outside_the_analysis_range_is_refused_with_both_ranges() {
    let tmp = tempfile::tempdir().unwrap();
    let exp = tmp.path().join("three-mass");
    copy_dir(&fixture("three-mass"), &exp);
    let manifest = exp.join("experiment.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let range = "frequency_range_hz = [5.0, 2000.0]";
    assert!(text.contains(range));
    std::fs::write(
        &manifest,
        text.replace(range, "frequency_range_hz = [5.0, 30.0]"),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = ident(&["run", exp.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_refused(
        &o,
        &[
            "experiment.toml",
            "chirp-mid",
            "300–1000 Hz",
            "frequency_range_hz = [5, 30]",
        ],
    );
    assert!(!out.exists(), "nothing is written on refusal");
}

#[test]
fn a_missing_file_is_bad_input() {
    let out = ident(&["inspect", "fixtures/does-not-exist.mcap"]);
    assert_refused(&out, &["does-not-exist.mcap"]);
}

/// Polars panics on some malformed Parquet footers instead of returning an error; `ident` must
/// refuse such a file like any other bad file: exit 2, the file named, no panic message.
#[test]
fn a_corrupted_parquet_footer_is_refused_without_a_panic_message() {
    use polars::prelude::*;
    use rand::{Rng, SeedableRng};
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.parquet");
    let t: Vec<f64> = (0..2000).map(|i| i as f64 / 1000.0).collect();
    let x: Vec<f64> = t.iter().map(|t| (40.0 * t).sin()).collect();
    let mut df = df!("time_s" => t, "a" => x.clone(), "b" => x).unwrap();
    ParquetWriter::new(std::fs::File::create(&good).unwrap())
        .with_row_group_size(Some(500))
        .finish(&mut df)
        .unwrap();
    let bytes = std::fs::read(&good).unwrap();
    // The footer (metadata) is the last part of the file, before the 8-byte trailer.
    let footer = bytes.len() - bytes.len() / 4..bytes.len() - 8;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let mut refused = 0;
    for case in 0..120 {
        let mut m = bytes.clone();
        for _ in 0..3 {
            m[rng.random_range(footer.clone())] = rng.random();
        }
        let path = tmp.path().join(format!("mutant-{case}.parquet"));
        std::fs::write(&path, &m).unwrap();
        let out = ident(&["inspect", path.to_str().unwrap()]);
        let err = stderr(&out);
        assert!(
            !err.contains("panicked") && !err.contains("internal error"),
            "mutant {case}:\n{err}"
        );
        match out.status.code() {
            Some(0) => {}
            Some(2) => {
                assert!(err.contains(&format!("mutant-{case}.parquet")), "{err}");
                refused += 1;
            }
            code => panic!("mutant {case}: exit {code:?}\n{err}"),
        }
    }
    // Many footer bytes are statistics or padding that a reader may ignore; the test must still
    // have met refusals (38 of 120 with this seed).
    assert!(refused >= 20, "too few mutants refused ({refused})");
}

/// Every input a fuzz target found to crash a reader (`fixtures/bad/README.md`, `fuzz/`).
#[test]
fn what_the_fuzz_targets_found_is_refused_without_a_panic() {
    let found = entries(&fixture("bad/fuzz"));
    assert!(!found.is_empty());
    for file in &found {
        inspect_refuses_in("fuzz", file, &[]);
    }
}
