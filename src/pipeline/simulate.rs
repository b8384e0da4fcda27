//! `ident simulate SPEC --out DIR`: a virtual experiment from a truth model, an excitation plan
//! and a sensor model (the spec format: `docs/formats/simulation.md`). The fixtures under
//! `fixtures/` are made with it.
//!
//! `DIR` gets `experiment.toml` (the nominal experiment plus one `[[run]]` per run),
//! `runs/<run>.mcap` (one group `daq` with every channel, i32 counts with a per-channel scale,
//! zstd), `truth.toml` (what recovery tests compare against) and `README.md`. The directory is
//! built beside DIR, validated with `ingest::Experiment::load`, then renamed into place; an
//! existing DIR is replaced only when it is itself a simulation output. The same spec always
//! gives byte-identical files.

use std::path::{Path, PathBuf};

use anyhow::Context;

use identify::{Truth, measure, simulate_run};
use ingest::{Experiment, SimulationSpec, TRUTH_FILE};

use crate::cli::SimulateArgs;
use crate::failure::Usage;

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let spec = SimulationSpec::load(&args.spec)?;
    let out = &args.out;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = out
        .file_name()
        .ok_or_else(|| Usage(format!("--out {}: not a directory name", out.display())))?
        .to_string_lossy()
        .into_owned();
    if out.exists()
        && !(out.join(TRUTH_FILE).is_file() && out.join(ingest::MANIFEST_FILE).is_file())
    {
        return Err(Usage(format!(
            "--out {}: exists and is not a simulation output (no {TRUTH_FILE}); remove it or choose another directory",
            out.display()
        ))
        .into());
    }
    std::fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
    let staging = parent.join(format!(".{name}.staging-{}", std::process::id()));
    if staging.exists() {
        std::fs::remove_dir_all(&staging)
            .with_context(|| format!("removing {}", staging.display()))?;
    }
    let spec_name = args
        .spec
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if let Err(e) = write_all(&spec, &spec_name, &name, &staging) {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(e);
    }
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    if out.exists() {
        std::fs::rename(out, &old)
            .with_context(|| format!("moving the old {} aside", out.display()))?;
    }
    std::fs::rename(&staging, out).with_context(|| format!("renaming into {}", out.display()))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).with_context(|| format!("removing {}", old.display()))?;
    }
    if args.quiet {
        return Ok(());
    }
    println!(
        "{}: {} runs written ({})",
        out.display(),
        spec.runs.len(),
        spec.runs
            .iter()
            .map(|r| r.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// Every file of the experiment, into `staging`.
fn write_all(
    spec: &SimulationSpec,
    spec_name: &str,
    out_name: &str,
    staging: &Path,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(staging.join("runs"))
        .with_context(|| format!("creating {}", staging.display()))?;
    let file = spec.file.display();
    let truth =
        Truth::build(&spec.model, &spec.truth).with_context(|| format!("{file}: [truth]"))?;
    let input = spec
        .experiment
        .input_channel()
        .expect("the spec has an input channel")
        .quantity;
    for (i, run) in spec.runs.iter().enumerate() {
        let signals = simulate_run(
            &truth,
            &spec.sources,
            input,
            &run.excitation,
            run.sample_rate_hz,
        )
        .with_context(|| format!("{file}: run[{i}] (`{}`)", run.name))?;
        let measured = measure(
            &signals,
            run.sample_rate_hz,
            run.excitation.is_periodic(),
            &spec.sensor,
            spec.seed,
            i as u64,
        )
        .with_context(|| format!("{file}: [sensor]"))?;
        let group = ingest::GroupSpec {
            topic: ingest::GROUP_TOPIC.into(),
            channels: spec
                .experiment
                .channels
                .iter()
                .map(|c| c.name.clone())
                .collect(),
            dtype: ingest::Dtype::I32,
            scale: Some(measured.scale.clone()),
        };
        let data: Vec<Vec<f64>> = measured
            .counts
            .iter()
            .zip(&measured.scale)
            .map(|(c, s)| c.iter().map(|&v| f64::from(v) * s).collect())
            .collect();
        let opts = ingest::WriterOptions {
            block_samples: run.block_samples,
            ..Default::default()
        };
        ingest::write_recording(
            &staging.join(run.file()),
            run.sample_rate_hz,
            &[(group, data)],
            &opts,
        )?;
    }
    std::fs::write(staging.join(ingest::MANIFEST_FILE), spec.manifest_text()?)?;
    std::fs::write(staging.join(TRUTH_FILE), spec.truth_text(&truth)?)?;
    std::fs::write(
        staging.join("README.md"),
        spec.readme(spec_name, out_name, &truth),
    )?;
    Experiment::load(staging).context("the written experiment does not validate")?;
    Ok(())
}
