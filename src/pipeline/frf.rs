//! `ident frf DIR`: the spectral stage alone — FRFs of every run and the stitched FRFs.

use std::io::Write;

use anyhow::Context;

use crate::cli::FrfArgs;
use crate::pipeline::{results, spectra};

pub fn run(args: &FrfArgs) -> anyhow::Result<()> {
    let exp = ingest::Experiment::load(&args.dir)
        .with_context(|| format!("experiment {} is invalid", args.dir.display()))?;
    let measured = spectra::measure(&exp)?;
    let table = results::frf_table(&measured);
    let summary = reports::FrfSummary {
        schema: "ident.frf-summary/1".into(),
        experiment: exp.name.clone(),
        runs: results::run_summaries(&measured),
        channels: results::channel_summaries(&measured),
        warnings: results::spectral_warnings(&measured),
    };
    let out = args.out.clone().unwrap_or_else(|| exp.dir.join("report"));
    reports::OutputDir::new(&out)
        .write(&[
            &reports::ParquetFrf::new(&table),
            &reports::JsonFile::new("frf-summary.json", &summary),
        ])
        .with_context(|| format!("cannot write {}", out.display()))?;
    let mut stdout = std::io::stdout().lock();
    for c in &summary.channels {
        writeln!(
            stdout,
            "{}: {} lines, {:.3}–{:.3} Hz from {}, median coherence {}",
            c.channel,
            c.n_lines,
            c.f_min_hz,
            c.f_max_hz,
            c.bands.join(" + "),
            c.median_coherence
                .map_or("n/a".into(), |g| format!("{g:.4}"))
        )?;
    }
    for w in &summary.warnings {
        writeln!(stdout, "warning [{}]: {}", w.code, w.message)?;
    }
    writeln!(stdout, "wrote {}", out.join("frf.parquet").display())?;
    Ok(())
}
