//! `ident check DIR`: validates an experiment without analysing it.

use std::io::Write;

use anyhow::Context;

use crate::cli::CheckArgs;
use crate::failure::Usage;

pub fn run(args: &CheckArgs) -> anyhow::Result<()> {
    let exp = super::load(&args.dir)?;
    let mut out = std::io::stdout().lock();
    let model = exp.model.as_ref().map_or_else(
        || "no model (model-free)".to_string(),
        |m| format!("model `{}`", m.kind()),
    );
    writeln!(
        out,
        "{}: manifest ok: {model}, {} channels, {} runs",
        exp.manifest().display(),
        exp.channels.len(),
        exp.runs.len()
    )?;
    let mut n_warnings = 0;
    for w in &exp.warnings {
        writeln!(out, "warning: {w}")?;
        n_warnings += 1;
    }
    for run in &exp.runs {
        let file = run.path.display().to_string();
        let mut source = exp
            .open_run(run)
            .with_context(|| format!("run `{}` is invalid", run.name))?;
        let info = source.info().clone();
        let (stats, warnings) = ingest::scan_stats(source.as_mut())
            .with_context(|| format!("run `{}` is invalid", run.name))?;
        let n = stats.first().map_or(0, |s| s.n_samples);
        let nyquist = info.sample_rate_hz / 2.0;
        if let Some([_, hi]) = run.band_hz
            && hi > nyquist
        {
            return Err(Usage(format!(
                "{}: run[{}].band_hz: the band ends at {hi} Hz, above the Nyquist frequency \
                 {nyquist} Hz of {file}; lower band_hz or record faster",
                exp.dir.join(ingest::MANIFEST_FILE).display(),
                exp.runs
                    .iter()
                    .position(|r| r.name == run.name)
                    .unwrap_or(0),
            ))
            .into());
        }
        writeln!(
            out,
            "{file}: run `{}` ({}) ok: {} channels, {n} samples at {} Hz = {:.3} s",
            run.name,
            run.kind,
            info.channels.len(),
            info.sample_rate_hz,
            n as f64 / info.sample_rate_hz
        )?;
        for w in &warnings {
            writeln!(out, "warning: {w}")?;
            n_warnings += 1;
        }
    }
    writeln!(
        out,
        "ok: {} runs checked, {n_warnings} warnings",
        exp.runs.len()
    )?;
    Ok(())
}
