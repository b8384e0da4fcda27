//! `ident init DIR RECORDING...`: a model-free `experiment.toml` drafted from recordings, every
//! guess marked for the user to confirm. Nothing but `DIR/experiment.toml` is written, never
//! over an existing one.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};

use crate::cli::InitArgs;
use crate::failure::Usage;

/// Channels whose name says they record something with no unit in `ident` (they are left out
/// of the draft, with a note).
const NOT_A_SENSOR: &[&str] = &["volt", "current", "temp", "trigger", "time"];

/// What was read of one recording.
struct Head {
    file: PathBuf,
    channels: Vec<String>,
    samples: Vec<Vec<f64>>,
    sample_rate_hz: f64,
    /// The rate had to come from `--sample-rate-hz` (a table without `time_s`).
    rate_given: bool,
}

pub fn run(args: &InitArgs) -> anyhow::Result<()> {
    let manifest = args.dir.join(ingest::MANIFEST_FILE);
    if manifest.exists() {
        return Err(Usage(format!(
            "{}: a manifest exists already; `ident init` never replaces one (edit it, or give \
             another directory)",
            manifest.display()
        ))
        .into());
    }
    let config = dsp::RecogniseConfig::default();
    let heads = args
        .recordings
        .iter()
        .map(|f| read_head(f, args.sample_rate_hz, config.max_samples))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let draft = draft(args, &heads, &config)?;
    let text = draft.to_toml();
    // What is written must load: `ident check` and `ident run` take it as it is.
    // A failure here is a defect of the draft, not of the input.
    ingest::Experiment::from_str(&text, &manifest).map_err(|e| {
        anyhow!("the drafted manifest does not validate ({e}); nothing was written:\n{text}")
    })?;
    write_new(&manifest, &text)?;
    if !args.quiet {
        print_summary(&manifest, &draft);
    }
    Ok(())
}

/// The first `max_samples` samples of every channel of `file`.
fn read_head(file: &Path, rate: Option<f64>, max_samples: usize) -> anyhow::Result<Head> {
    let mut opts = ingest::ReadOptions::default();
    let (mut source, rate_given) = match ingest::open_recording(file, &opts) {
        Err(ingest::Error::NoTimebase { .. }) if rate.is_some() => {
            opts.sample_rate_hz = rate;
            (ingest::open_recording(file, &opts)?, true)
        }
        Err(e @ ingest::Error::NoTimebase { .. }) => {
            return Err(anyhow::Error::new(e).context(format!(
                "{}: give its sample rate with --sample-rate-hz",
                file.display()
            )));
        }
        other => (other?, false),
    };
    let info = source.info().clone();
    let mut samples = vec![Vec::new(); info.channels.len()];
    let mut held = 0usize;
    while held < max_samples {
        let Some(block) = source.next_block()? else {
            break;
        };
        let take = block.len().min(max_samples - held);
        for (s, c) in samples.iter_mut().zip(&block.channels) {
            s.extend_from_slice(&c[..take]);
        }
        held += take;
    }
    Ok(Head {
        file: file.to_path_buf(),
        channels: info.channels,
        samples,
        sample_rate_hz: info.sample_rate_hz,
        rate_given,
    })
}

fn draft(
    args: &InitArgs,
    heads: &[Head],
    config: &dsp::RecogniseConfig,
) -> anyhow::Result<ingest::Draft> {
    let mut notes = Vec::new();
    // The channels every recording has, in the first one's order.
    let first = &heads[0];
    let mut names: Vec<String> = Vec::new();
    for name in &first.channels {
        let lower = name.to_ascii_lowercase();
        if NOT_A_SENSOR.iter().any(|w| lower.contains(w)) {
            notes.push(format!(
                "channel `{name}` left out: ident has no unit for it"
            ));
        } else if let Some(h) = heads.iter().find(|h| !h.channels.contains(name)) {
            notes.push(format!(
                "channel `{name}` left out: {} does not have it",
                h.file.display()
            ));
        } else {
            names.push(name.clone());
        }
    }
    if names.is_empty() {
        return Err(Usage(format!(
            "{}: no channel to write a manifest for (channels: {})",
            first.file.display(),
            first.channels.join(", ")
        ))
        .into());
    }
    let input = if names.len() >= 2 {
        ingest::guess_input(&names)
    } else {
        None
    };
    let channels = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let (unit, from_name) = ingest::guess_unit(name);
            let role = if Some(i) == input {
                ingest::ChannelRole::Input
            } else {
                ingest::ChannelRole::Output
            };
            let mut guessed = vec![if from_name {
                format!("the unit, from the name `{name}`")
            } else {
                "the unit (the name does not say: acceleration is assumed)".to_string()
            }];
            if role == ingest::ChannelRole::Input {
                guessed.push("the input (the excitation every FRF is taken over)".into());
            }
            ingest::DraftChannel {
                name: name.clone(),
                role,
                unit,
                guessed,
            }
        })
        .collect::<Vec<_>>();
    let dir = args.dir.canonicalize().ok();
    let name = dir
        .as_deref()
        .unwrap_or(&args.dir)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "experiment".into());
    let mut runs: Vec<ingest::DraftRun> = Vec::new();
    for h in heads {
        let column = |name: &str| {
            let i = h.channels.iter().position(|c| c == name).expect("kept");
            h.samples[i].as_slice()
        };
        let outputs: Vec<&[f64]> = channels
            .iter()
            .filter(|c| c.role == ingest::ChannelRole::Output)
            .map(|c| column(&c.name))
            .collect();
        let cfg = dsp::RecogniseConfig {
            sample_rate_hz: h.sample_rate_hz,
            ..*config
        };
        let recognised = match input {
            Some(i) => dsp::recognise_excitation(column(&names[i]), &outputs, &cfg)
                .with_context(|| format!("{}: channel {}", h.file.display(), names[i]))?,
            // One channel: no FRF can be taken; a decay is what it can show.
            None => dsp::RecognisedExcitation::FreeDecay {
                decay_ratio: f64::NAN,
            },
        };
        let mut run = ingest::DraftRun::recognised(
            run_name(&h.file, &runs),
            manifest_path(&h.file, dir.as_deref())?,
            &recognised,
            h.sample_rate_hz,
        );
        if input.is_none() {
            run.guessed = vec!["one channel, so no FRF: analysed as a free decay".into()];
        }
        if h.rate_given {
            run.sample_rate_hz = Some(h.sample_rate_hz);
        }
        runs.push(run);
    }
    Ok(ingest::Draft {
        name,
        description: format!(
            "drafted by `ident init` from {} recording(s); say what was tested",
            heads.len()
        ),
        channels,
        runs,
        notes,
    })
}

/// A unique run name from the file's stem.
fn run_name(file: &Path, runs: &[ingest::DraftRun]) -> String {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "run".into());
    let mut name = stem.clone();
    let mut k = 2;
    while runs.iter().any(|r| r.name == name) {
        name = format!("{stem}-{k}");
        k += 1;
    }
    name
}

/// The recording as the manifest names it: relative to the experiment directory when inside
/// it, else its absolute path.
fn manifest_path(file: &Path, dir: Option<&Path>) -> anyhow::Result<String> {
    let abs = file
        .canonicalize()
        .with_context(|| format!("{}: cannot resolve the path", file.display()))?;
    let shown = match dir.and_then(|d| abs.strip_prefix(d).ok()) {
        Some(rel) => rel.to_path_buf(),
        None => abs,
    };
    shown
        .to_str()
        .map(str::to_string)
        .with_context(|| format!("{}: the path is not valid UTF-8", file.display()))
}

/// Writes `text` to `path`, which must not exist, so that a reader sees the whole file or
/// none: written beside it, then linked into place (which fails if `path` appeared meanwhile).
fn write_new(path: &Path, text: &str) -> anyhow::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let staging = dir.join(format!(
        ".{}.{}.tmp",
        ingest::MANIFEST_FILE,
        std::process::id()
    ));
    std::fs::write(&staging, text).with_context(|| format!("writing {}", staging.display()))?;
    let linked = std::fs::hard_link(&staging, path);
    let _ = std::fs::remove_file(&staging);
    linked.with_context(|| format!("writing {}", path.display()))
}

fn print_summary(manifest: &Path, d: &ingest::Draft) {
    println!(
        "wrote {} (model-free; confirm the lines marked `guessed:`)",
        manifest.display()
    );
    for c in &d.channels {
        println!(
            "  {:<6}  {:<16}  {} in {}",
            c.role.to_string(),
            c.name,
            c.unit.quantity(),
            c.unit.as_str()
        );
    }
    for r in &d.runs {
        let band = r
            .band_hz
            .map(|[lo, hi]| format!("{lo}–{hi} Hz"))
            .unwrap_or_default();
        let period = r
            .period_s
            .map(|p| format!(", period {p} s"))
            .unwrap_or_default();
        println!(
            "  run {:<14}  {:<14}  {band}{period}",
            r.name,
            r.kind.to_string()
        );
    }
    for n in &d.notes {
        println!("  note: {n}");
    }
    let dir = manifest.parent().unwrap_or(Path::new("."));
    println!("next: ident check {0}, then ident run {0}", dir.display());
}
