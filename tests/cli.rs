//! The command line as a whole: every command's help and text output ends with a newline, the
//! flags shared by commands are spelled alike, and an error chain says each fact once.

use crate::common::{ident, stderr, stdout};

const COMMANDS: [&str; 7] = [
    "run", "inspect", "check", "frf", "compare", "predict", "simulate",
];

#[test]
fn every_help_ends_with_a_newline() {
    for args in [vec!["--help"], vec!["-h"], vec!["--version"]] {
        let out = ident(&args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(stdout(&out).ends_with('\n'), "{args:?}: {:?}", stdout(&out));
    }
    for cmd in COMMANDS {
        for flag in ["--help", "-h"] {
            let out = ident(&[cmd, flag]);
            assert_eq!(out.status.code(), Some(0), "{cmd} {flag}");
            let text = stdout(&out);
            assert!(
                text.ends_with('\n') && !text.ends_with("\n\n\n"),
                "{cmd} {flag} ends {:?}",
                &text[text.len().saturating_sub(40)..]
            );
        }
    }
}

#[test]
fn text_output_ends_with_a_newline() {
    let cases: [&[&str]; 5] = [
        &["inspect", "fixtures/python-mcap/two-groups.mcap"],
        &["inspect", "fixtures/python-mcap/two-groups.mcap", "--json"],
        &["check", "fixtures/one-mass"],
        &["predict", "fixtures/one-mass"],
        &["predict", "fixtures/one-mass", "--json"],
    ];
    for args in cases {
        let out = ident(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        let text = stdout(&out);
        assert!(
            text.ends_with('\n') && !text.ends_with("\n\n"),
            "{args:?} ends {:?}",
            &text[text.len().saturating_sub(40)..]
        );
    }
}

#[test]
fn commands_with_progress_take_quiet() {
    for cmd in ["run", "frf", "compare", "simulate"] {
        let out = ident(&[cmd, "--help"]);
        assert!(stdout(&out).contains("--quiet"), "{cmd} has no --quiet");
    }
    for cmd in ["run", "frf", "compare"] {
        let out = ident(&[cmd, "--help"]);
        assert!(stdout(&out).contains("--out"), "{cmd} has no --out");
    }
}

#[test]
fn a_missing_manifest_points_at_init() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().to_str().unwrap();
    for cmd in ["run", "check", "predict", "frf"] {
        let out = ident(&[cmd, path]);
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = stderr(&out);
        for needle in ["experiment.toml", "no manifest", "ident init"] {
            assert_eq!(
                err.matches(needle).count(),
                1,
                "{cmd}: `{needle}` once:\n{err}"
            );
        }
        assert!(err.ends_with('\n'), "{cmd}: {err:?}");
    }
    // A directory that does not exist is the OS's error, said once.
    let missing = dir.path().join("nowhere");
    let out = ident(&["run", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}
