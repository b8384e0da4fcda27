//! `ident compare DIR... --out OUT`: one page and one JSON file across experiments.
//!
//! Each DIR gives one summary (`ident.summary/1`):
//! - an output directory of `ident run` (it holds `summary.json`): that file;
//! - an experiment directory whose `report/summary.json` is at least as new as `experiment.toml`
//!   and every recording it names: that file;
//! - any other experiment directory: the experiment is analysed again, in memory; nothing is
//!   written inside it.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::Context;

use ingest::Experiment;

use crate::cli::CompareArgs;
use crate::failure::Usage;
use crate::pipeline::{report, run};
use crate::progress::Progress;

/// Where a summary came from.
enum Source {
    /// Read from this file.
    File(PathBuf),
    /// Computed from the experiment.
    Analysed,
}

pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let mut experiments = Vec::new();
    let mut sources = Vec::new();
    for dir in &args.dirs {
        let (summary, source) = load(dir, args.quiet)?;
        experiments.push(reports::NamedSummary {
            name: summary.experiment.clone(),
            summary,
        });
        sources.push(source);
    }
    // Two inputs with the same experiment name are told apart by their directories.
    let names: Vec<String> = experiments.iter().map(|e| e.name.clone()).collect();
    for (i, e) in experiments.iter_mut().enumerate() {
        if names.iter().filter(|n| **n == e.name).count() > 1 {
            e.name = format!("{} ({})", e.name, args.dirs[i].display());
        }
    }
    let data = reports::CompareData { experiments };
    let comparison = reports::Comparison::new(&data);
    let version = report::version();
    reports::OutputDir::new(&args.out)
        .write(&[
            &reports::CompareHtml::new(&comparison, &version),
            &reports::CompareJson::new(&comparison),
        ])
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    if !args.quiet {
        for (e, s) in data.experiments.iter().zip(&sources) {
            let verdict = reports::Verdict::from_summary(&e.summary);
            let from = match s {
                Source::File(p) => p.display().to_string(),
                Source::Analysed => "analysed now".to_string(),
            };
            println!("{}: {} [{from}]", e.name, verdict.text);
        }
        for w in &comparison.warnings {
            println!("  warning [{}]: {}", w.code, w.message);
        }
        println!("report: {}", args.out.join("compare.html").display());
    }
    Ok(())
}

fn load(dir: &Path, quiet: bool) -> anyhow::Result<(reports::Summary, Source)> {
    let direct = dir.join("summary.json");
    if direct.is_file() {
        return Ok((read_summary(&direct)?, Source::File(direct)));
    }
    if !dir.join(ingest::MANIFEST_FILE).is_file() {
        return Err(Usage(format!(
            "{}: neither an experiment (no {}) nor an `ident run` output (no summary.json)",
            dir.display(),
            ingest::MANIFEST_FILE
        ))
        .into());
    }
    let exp = super::load(dir)?;
    let saved = dir.join("report").join("summary.json");
    if saved.is_file() && up_to_date(&saved, &exp) {
        return Ok((read_summary(&saved)?, Source::File(saved)));
    }
    let progress = Progress::new(run::stages(&exp), quiet);
    let analysis = run::analyse(&exp, &progress, false)
        .with_context(|| format!("analysing {}", dir.display()))?;
    Ok((analysis.summary, Source::Analysed))
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// Whether `summary` is at least as new as the manifest and every recording of `exp`.
fn up_to_date(summary: &Path, exp: &Experiment) -> bool {
    let Some(t) = modified(summary) else {
        return false;
    };
    std::iter::once(exp.dir.join(ingest::MANIFEST_FILE))
        .chain(exp.runs.iter().map(|r| r.path.clone()))
        .all(|p| modified(&p).is_some_and(|m| m <= t))
}

fn read_summary(path: &Path) -> anyhow::Result<reports::Summary> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    reports::Summary::from_json(&text).map_err(|e| Usage(format!("{}: {e}", path.display())).into())
}
