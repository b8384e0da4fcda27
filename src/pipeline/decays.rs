//! The free-decay stage of `ident run`: every output channel of every free-decay run, read
//! block by block, then analysed by [`identify::analyse_free_decays`] (every channel of every
//! run in parallel).

use anyhow::Context;

use ingest::{Experiment, RunKind};

use crate::pipeline::results::RunRead;
use crate::pipeline::series::SeriesKeeper;

/// The analysis of one mode of one channel of one decay run.
pub struct ChannelDecay {
    /// The run.
    pub run: String,
    /// The channel.
    pub channel: String,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The separated mode.
    pub mode: identify::ModeDecay,
}

/// What the free-decay stage found.
#[derive(Default)]
pub struct Decays {
    /// The runs analysed.
    pub runs: Vec<RunRead>,
    /// Every analysed mode, by run, channel and frequency.
    pub modes: Vec<ChannelDecay>,
    /// Problems of whole channels, as summary warnings.
    pub warnings: Vec<reports::WarningEntry>,
    /// Every channel of every decay run, decimated, when asked for (`--rerun`).
    // Read only by the `rerun` feature.
    #[cfg_attr(not(feature = "rerun"), allow(dead_code))]
    pub series: Vec<reports::TimeSeries>,
}

/// Every free-decay run's analysis (a decay that cannot be analysed is a warning and does not
/// stop the other stages); with `keep_series`, the decimated time series of the runs as well.
///
/// The runs are read one after the other, then every output channel of every run is analysed
/// in one parallel pass: a free decay is short, and its analysis needs the whole record.
pub fn measure(exp: &Experiment, keep_series: bool) -> anyhow::Result<Decays> {
    let outputs: Vec<&str> = exp.output_channels().map(|c| c.name.as_str()).collect();
    let mut out = Decays::default();
    // Per run, its output channels' records in `outputs` order.
    let mut records: Vec<Vec<Vec<f64>>> = Vec::new();
    for run in exp.runs.iter().filter(|r| r.kind == RunKind::FreeDecay) {
        let mut source = exp.open_run(run)?;
        let info = source.info().clone();
        let index: Vec<usize> = outputs
            .iter()
            .map(|o| {
                info.channel_index(o)
                    .expect("the reader checked every manifest channel")
            })
            .collect();
        let input = exp
            .input_channel()
            .and_then(|c| info.channel_index(&c.name));
        let mut level = dsp::RunningRms::default();
        let mut run_records: Vec<Vec<f64>> = vec![Vec::new(); outputs.len()];
        let mut keeper = keep_series.then(|| SeriesKeeper::new(&info));
        while let Some(block) = source
            .next_block()
            .with_context(|| format!("run `{}`", run.name))?
        {
            if let Some(k) = &mut keeper {
                k.push(&block);
            }
            for (record, &i) in run_records.iter_mut().zip(&index) {
                record.extend_from_slice(&block.channels[i]);
            }
            if let Some(i) = input {
                level.push(&block.channels[i]);
            }
        }
        if let Some(k) = keeper {
            out.series.extend(k.finish(&run.name));
        }
        out.runs.push(RunRead {
            run: run.name.clone(),
            sample_rate_hz: info.sample_rate_hz,
            n_samples: run_records.first().map_or(0, |r| r.len() as u64),
            channels: info.channels.clone(),
            input_rms: level.rms(),
        });
        records.push(run_records);
    }
    let tasks: Vec<(&[f64], f64)> = records
        .iter()
        .zip(&out.runs)
        .flat_map(|(run, read)| run.iter().map(|r| (r.as_slice(), read.sample_rate_hz)))
        .collect();
    let mut analysed = identify::analyse_free_decays(&tasks).into_iter();
    for read in &out.runs {
        for channel in &outputs {
            let decay = analysed.next().expect("one analysis per record");
            for w in &decay.warnings {
                out.warnings.push(reports::WarningEntry {
                    code: w.code().into(),
                    message: format!("run `{}`, channel `{channel}`: {w}", read.run),
                });
            }
            out.modes
                .extend(decay.modes.into_iter().map(|mode| ChannelDecay {
                    run: read.run.clone(),
                    channel: channel.to_string(),
                    sample_rate_hz: read.sample_rate_hz,
                    mode,
                }));
        }
    }
    Ok(out)
}
