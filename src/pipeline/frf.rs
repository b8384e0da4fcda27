//! `ident frf DIR`: the spectral stage alone — FRFs of every run and the stitched FRFs.

use std::io::Write;

use anyhow::Context;

use crate::cli::FrfArgs;
use crate::pipeline::{results, spectra};

pub fn run(args: &FrfArgs) -> anyhow::Result<()> {
    let exp = super::load(&args.dir)?;
    let s = spectra::measure(&exp, false)?;
    let table = results::frf_table(&s.measured);
    let mut warnings: Vec<reports::WarningEntry> = exp
        .warnings
        .iter()
        .map(|w| results::warning(w.code(), w.to_string()))
        .collect();
    warnings.extend(results::spectral_warnings(&s.measured));
    let summary = reports::FrfSummary {
        schema: "ident.frf-summary/1".into(),
        experiment: exp.name.clone(),
        runs: results::run_summaries(&exp, &s.runs, Some(&s.measured)),
        channels: results::channel_summaries(&s.measured),
        warnings,
    };
    let out = args.out.clone().unwrap_or_else(|| exp.dir.join("report"));
    reports::OutputDir::new(&out)
        .write(&[
            &reports::ParquetFrf::new(&table),
            &reports::JsonFile::new("frf-summary.json", &summary),
        ])
        .with_context(|| format!("cannot write {}", out.display()))?;
    if !args.quiet {
        std::io::stdout()
            .lock()
            .write_all(reports::frf_summary(&summary, &out).as_bytes())?;
    }
    Ok(())
}
