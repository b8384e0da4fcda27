//! The spectral stage shared by `ident frf` and `ident run`: one streaming pass over each FRF
//! run ([`dsp::RunEstimator`]: period-locked averaging for periodic excitations, Welch
//! otherwise), then the stitched FRF of every output channel ([`dsp::Measurement`]).

use anyhow::Context;

use ingest::{Experiment, RunKind, RunSpec};

use crate::failure::Usage;
use crate::pipeline::results::RunRead;
use crate::pipeline::series::SeriesKeeper;

/// The spectral stage's result: the FRFs, and what was read of each run.
pub struct Spectra {
    /// The FRFs of every FRF run, stitched.
    pub measured: dsp::Measurement,
    /// Every FRF run's recording, in manifest order.
    pub runs: Vec<RunRead>,
    /// The bands tested at several levels (indices into `measured.runs`); the runs below each
    /// band's highest level are not stitched.
    pub levels: Vec<identify::LevelSeries>,
    /// Every channel of every FRF run, decimated, when asked for (`--rerun`).
    // Read only by the `rerun` feature.
    #[cfg_attr(not(feature = "rerun"), allow(dead_code))]
    pub series: Vec<reports::TimeSeries>,
}

/// The input channel of `exp` and the names of its outputs; refused without either.
pub fn channels(exp: &Experiment) -> anyhow::Result<(&ingest::ChannelSpec, Vec<String>)> {
    let input = exp.input_channel().ok_or_else(|| {
        Usage(format!(
            "{}: no input channel: add a [[channel]] with role = \"input\"",
            exp.manifest().display()
        ))
    })?;
    let outputs: Vec<String> = exp.output_channels().map(|c| c.name.clone()).collect();
    if outputs.is_empty() {
        return Err(Usage(format!(
            "{}: no output channel: add a [[channel]] with role = \"output\"",
            exp.manifest().display()
        ))
        .into());
    }
    Ok((input, outputs))
}

/// The FRFs of every FRF run of `exp`, stitched; with `keep_series`, the decimated time series
/// of the runs as well.
pub fn measure(exp: &Experiment, keep_series: bool) -> anyhow::Result<Spectra> {
    let (input, outputs) = channels(exp)?;
    let frf_runs: Vec<&RunSpec> = exp.runs.iter().filter(|r| r.kind.gives_frf()).collect();
    if frf_runs.is_empty() {
        return Err(Usage(format!(
            "{}: no FRF run: every [[run]] is a free decay; add a periodic-chirp, noise or sweep run",
            exp.manifest().display()
        ))
        .into());
    }
    let mut runs = Vec::new();
    let mut read = Vec::new();
    let mut series = Vec::new();
    for run in frf_runs {
        let (frfs, info, kept) = measure_run(exp, run, &input.name, &outputs, keep_series)
            .with_context(|| format!("run `{}` ({})", run.name, run.path.display()))?;
        runs.push(frfs);
        read.push(info);
        series.extend(kept);
    }
    let settings = &exp.analysis.spectral;
    let range_hz = settings.analysis_range(runs.iter().map(|r| r.band_hz));
    // Every run has an estimate (the outputs were checked above), so every run has an excitation.
    let levels = runs
        .iter()
        .zip(&read)
        .map(|(r, info)| identify::RunExcitation::of(r, info.input_rms))
        .collect::<Option<Vec<_>>>()
        .map_or_else(Vec::new, |e| identify::level_series(&e));
    let lower: Vec<usize> = levels.iter().flat_map(|s| s.lower_runs()).collect();
    Ok(Spectra {
        measured: dsp::Measurement::stitch_leaving_out(outputs, runs, range_hz, &lower)?,
        runs: read,
        levels,
        series,
    })
}

/// One run's FRFs, read block by block.
fn measure_run(
    exp: &Experiment,
    run: &RunSpec,
    input: &str,
    outputs: &[String],
    keep_series: bool,
) -> anyhow::Result<(dsp::RunFrfs, RunRead, Vec<reports::TimeSeries>)> {
    let mut source = exp.open_run(run)?;
    let info = source.info().clone();
    let fs = info.sample_rate_hz;
    let index = |name: &str| {
        info.channel_index(name)
            .expect("the reader checked that every manifest channel is present")
    };
    let order: Vec<usize> = std::iter::once(index(input))
        .chain(outputs.iter().map(|o| index(o)))
        .collect();
    let settings = &exp.analysis.spectral;
    let band_hz = settings.run_band(run.band_hz, fs / 2.0);
    if band_hz.0 >= band_hz.1 {
        let [lo, hi] = run.band_hz.unwrap_or([0.0, fs / 2.0]);
        let [a, b] = settings.frequency_range_hz.unwrap_or([lo, hi]);
        return Err(Usage(format!(
            "{}: run `{}`: its band {lo}–{hi} Hz has no overlap with [analysis] \
             frequency_range_hz = [{a}, {b}]; leave the run out of [[run]] or widen the range",
            exp.manifest().display(),
            run.name,
        ))
        .into());
    }
    let welch = settings
        .welch_config(fs, info.n_samples)
        .map_err(|e| Usage(format!("{}: [analysis]: {e}", exp.manifest().display())))?;
    let mut estimator = match run.kind {
        RunKind::PeriodicChirp => {
            dsp::RunEstimator::periodic(run.period_s, fs, welch, outputs.len())?
        }
        RunKind::Sweep => dsp::RunEstimator::sweep(fs, outputs.len()),
        RunKind::Impact => dsp::RunEstimator::impact(fs, run.band_hz.is_none(), outputs.len()),
        _ => dsp::RunEstimator::welch(&welch, outputs.len())?,
    };
    // A period detection that fails says which run and channel, and what to set.
    let detecting = run.kind == RunKind::PeriodicChirp && run.period_s.is_none();
    let explain = |e: dsp::Error| -> anyhow::Error {
        match e {
            dsp::Error::TooShort { .. } | dsp::Error::PeriodNotFound { .. } if detecting => {
                anyhow::Error::from(e).context(format!(
                    "run `{}` has no period_s and none could be detected from channel \
                     `{input}`; set period_s",
                    run.name
                ))
            }
            e => e.into(),
        }
    };
    let mut keeper = keep_series.then(|| SeriesKeeper::new(&info));
    let mut n_samples = 0u64;
    let mut level = dsp::RunningRms::default();
    while let Some(block) = source.next_block()? {
        if let Some(k) = &mut keeper {
            k.push(&block);
        }
        level.push(&block.channels[order[0]]);
        n_samples += block.len() as u64;
        // The estimator takes the block's vectors (a channel named twice is copied).
        let mut channels = block.channels;
        let owned: Vec<Vec<f64>> = order
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                if order[k + 1..].contains(&i) {
                    channels[i].clone()
                } else {
                    std::mem::take(&mut channels[i])
                }
            })
            .collect();
        estimator.push_owned(owned).map_err(explain)?;
    }
    let mut frfs = estimator
        .finish_run(run.name.clone(), band_hz, n_samples, fs, outputs)
        .map_err(explain)?;
    frfs.note_unused_settings(settings);
    let read = RunRead {
        run: run.name.clone(),
        sample_rate_hz: fs,
        n_samples,
        channels: info.channels,
        input_rms: level.rms(),
    };
    let kept = keeper.map_or_else(Vec::new, |k| k.finish(&run.name));
    Ok((frfs, read, kept))
}
