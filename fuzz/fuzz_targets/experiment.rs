//! `experiment.toml` on arbitrary text, in a directory holding a valid recording at
//! `runs/run.mcap`: an experiment (whose model is then built) or an error, never a panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// The experiment directory, with the recording every seed manifest names.
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("ident-fuzz-exp-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("runs")).expect("the directory is made");
        let run = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/one-mass/runs/decay-disk1.mcap"
        );
        std::fs::copy(run, dir.join("runs/run.mcap")).expect("the recording is copied");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(exp) = ingest::Experiment::from_str(text, &dir().join("experiment.toml")) {
        let _ = exp.build_model();
    }
});
