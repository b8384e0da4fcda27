//! `ident inspect FILE`: what a recording holds, validated like in every command.

use std::io::Write;

use serde::Serialize;

use crate::cli::InspectArgs;

/// The `--json` output.
#[derive(Debug, Serialize)]
struct Inspection {
    file: String,
    format: ingest::Format,
    groups: Vec<Group>,
    sample_rate_hz: Option<f64>,
    n_samples: u64,
    duration_s: Option<f64>,
    channels: Vec<Channel>,
    warnings: Vec<WarningOut>,
}

#[derive(Debug, Serialize)]
struct Group {
    topic: String,
    channels: Vec<String>,
    dtype: ingest::Dtype,
}

#[derive(Debug, Serialize)]
struct Channel {
    name: String,
    dtype: ingest::Dtype,
    min: f64,
    max: f64,
    mean: f64,
    rms: f64,
    clipped_samples: u64,
}

#[derive(Debug, Serialize)]
struct WarningOut {
    code: &'static str,
    message: String,
}

pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let inspection = inspect(args)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &inspection)?;
        writeln!(out)?;
    } else {
        write_table(&mut out, &inspection)?;
    }
    Ok(())
}

fn inspect(args: &InspectArgs) -> anyhow::Result<Inspection> {
    let mut opts = ingest::ReadOptions {
        sample_rate_hz: args.sample_rate_hz,
        ..Default::default()
    };
    let file = args.file.display().to_string();
    let mut known_rate = true;
    let mut source = match ingest::open_recording(&args.file, &opts) {
        Err(ingest::Error::NoTimebase { .. }) if args.sample_rate_hz.is_none() => {
            // Statistics do not need the rate: read per sample and report the rate as unknown.
            known_rate = false;
            opts.sample_rate_hz = Some(1.0);
            ingest::open_recording(&args.file, &opts)
        }
        other => other,
    }?;
    let info = source.info().clone();
    let (stats, warnings) = ingest::scan_stats(source.as_mut())?;
    let n_samples = stats.first().map_or(0, |s| s.n_samples);
    let sample_rate_hz = known_rate.then_some(info.sample_rate_hz);
    Ok(Inspection {
        file,
        format: info.format,
        groups: info
            .groups
            .iter()
            .map(|g| Group {
                topic: g.topic.clone(),
                channels: g.channels.clone(),
                dtype: g.dtype,
            })
            .collect(),
        sample_rate_hz,
        n_samples,
        duration_s: sample_rate_hz.map(|r| n_samples as f64 / r),
        channels: stats
            .iter()
            .zip(&info.dtypes)
            .map(|(s, &dtype)| Channel {
                name: s.channel.clone(),
                dtype,
                min: s.min,
                max: s.max,
                mean: s.mean,
                rms: s.rms,
                clipped_samples: s.clipped_samples,
            })
            .collect(),
        warnings: warnings
            .iter()
            .map(|w| WarningOut {
                code: match w {
                    ingest::Warning::Clipping { .. } => "clipping",
                    _ => "recording",
                },
                message: w.to_string(),
            })
            .collect(),
    })
}

fn write_table(out: &mut impl Write, r: &Inspection) -> std::io::Result<()> {
    writeln!(
        out,
        "{} ({})",
        r.file,
        format!("{:?}", r.format).to_lowercase()
    )?;
    match (r.sample_rate_hz, r.duration_s) {
        (Some(rate), Some(duration)) => writeln!(
            out,
            "  {} samples at {rate} Hz = {duration:.3} s",
            r.n_samples
        )?,
        _ => writeln!(
            out,
            "  {} samples, sample rate unknown (no time_s column; pass --sample-rate-hz)",
            r.n_samples
        )?,
    }
    for g in &r.groups {
        writeln!(
            out,
            "  group {}: {} [{}]",
            g.topic,
            g.channels.join(", "),
            g.dtype
        )?;
    }
    let width = r
        .channels
        .iter()
        .map(|c| c.name.len())
        .max()
        .unwrap_or(7)
        .max(7);
    writeln!(
        out,
        "  {:<width$}  {:>5}  {:>13}  {:>13}  {:>13}  {:>13}  {:>8}",
        "channel", "dtype", "min", "max", "mean", "rms", "clipped"
    )?;
    for c in &r.channels {
        writeln!(
            out,
            "  {:<width$}  {:>5}  {:>13.6e}  {:>13.6e}  {:>13.6e}  {:>13.6e}  {:>8}",
            c.name,
            c.dtype.to_string(),
            c.min,
            c.max,
            c.mean,
            c.rms,
            c.clipped_samples
        )?;
    }
    for w in &r.warnings {
        writeln!(out, "warning: {}", w.message)?;
    }
    Ok(())
}
