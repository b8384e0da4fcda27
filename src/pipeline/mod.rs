//! The commands: each module validates its arguments against the input and wires the library
//! crates together. Nothing here does numerical work of its own.

use crate::cli::{Args, Command};

mod check;
mod compare;
mod decays;
mod frf;
mod init;
mod inspect;
mod plan;
mod predict;
mod report;
mod results;
mod run;
mod series;
mod simulate;
mod spectra;

/// Loads and validates the experiment in `dir` (the error names the manifest and the key).
/// A directory without one is pointed at `ident init`.
pub fn load(dir: &std::path::Path) -> anyhow::Result<ingest::Experiment> {
    let manifest = dir.join(ingest::MANIFEST_FILE);
    if dir.is_dir() && !manifest.exists() {
        return Err(crate::failure::Usage(format!(
            "{}: no manifest in this directory; `ident init {} RECORDING...` drafts one from \
             recordings (docs/formats/experiment.md describes it)",
            manifest.display(),
            dir.display()
        ))
        .into());
    }
    Ok(ingest::Experiment::load(dir)?)
}

/// Runs the chosen command.
pub fn dispatch(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Run(a) => run::run(&a),
        Command::Init(a) => init::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Check(a) => check::run(&a),
        Command::Frf(a) => frf::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Predict(a) => predict::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Plan(a) => plan::run(&a),
    }
}
