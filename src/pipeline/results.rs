//! The summary entries and output tables of the spectral and free-decay stages (the model
//! stage's come from `identify` as they are).

use ingest::Experiment;

use crate::pipeline::decays::Decays;

/// What was read of one run: its recording's rate, length and channels.
#[derive(Debug, Clone)]
pub struct RunRead {
    /// The run.
    pub run: String,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples per channel read.
    pub n_samples: u64,
    /// The recording's channels, in storage order.
    pub channels: Vec<String>,
    /// The RMS of the input channel over the samples read.
    pub input_rms: Option<f64>,
}

/// Every per-run FRF (inside its band) and every stitched FRF (inside the analysis range), as
/// `frf.parquet` rows.
pub fn frf_table(m: &dsp::Measurement) -> reports::FrfTable {
    let mut curves = Vec::new();
    for (i, channel) in m.outputs.iter().enumerate() {
        for run in &m.runs {
            let frf = &run.frfs[i];
            let (h, rel_err) = frf.best();
            let keep = run.lines();
            curves.push(reports::FrfCurve {
                channel: channel.clone(),
                band: run.name.clone(),
                f_hz: keep.iter().map(|&k| frf.f_hz[k]).collect(),
                re: keep.iter().map(|&k| h[k].re).collect(),
                im: keep.iter().map(|&k| h[k].im).collect(),
                coherence: keep.iter().map(|&k| frf.coherence[k]).collect(),
                rel_err: keep.iter().map(|&k| rel_err[k]).collect(),
            });
        }
        let st = &m.stitched[i];
        let keep = m.grid.analysis_lines();
        curves.push(reports::FrfCurve {
            channel: channel.clone(),
            band: "stitched".into(),
            f_hz: keep.iter().map(|&k| st.f_hz[k]).collect(),
            re: keep.iter().map(|&k| st.h[k].re).collect(),
            im: keep.iter().map(|&k| st.h[k].im).collect(),
            coherence: keep.iter().map(|&k| st.coherence[k]).collect(),
            rel_err: keep.iter().map(|&k| st.rel_err[k]).collect(),
        });
    }
    reports::FrfTable { curves }
}

/// The analysed runs, in manifest order, with the distortion `measured` found in each.
pub fn run_summaries<'a>(
    exp: &Experiment,
    runs: impl IntoIterator<Item = &'a RunRead>,
    measured: Option<&dsp::Measurement>,
) -> Vec<reports::RunSummary> {
    let frfs = |name: &str| measured.and_then(|m| m.runs.iter().find(|r| r.name == name));
    let distortion = |name: &str| {
        frfs(name)
            .and_then(|r| r.distortion.as_ref())
            .map(reports::DistortionSummary::of)
    };
    // A period-locked run's noise per channel, the input first.
    let noise = |name: &str| -> Vec<reports::ChannelNoiseEntry> {
        let (Some(m), Some(n)) = (measured, frfs(name).and_then(|f| f.noise())) else {
            return Vec::new();
        };
        let input = exp
            .input_channel()
            .map_or_else(String::new, |c| c.name.clone());
        std::iter::once((input, n.input_asd))
            .chain(m.outputs.iter().cloned().zip(n.output_asd))
            .map(|(channel, asd)| reports::ChannelNoiseEntry { channel, asd })
            .collect()
    };
    let mut out: Vec<reports::RunSummary> = runs
        .into_iter()
        .map(|r| reports::RunSummary {
            name: r.run.clone(),
            kind: exp
                .run(&r.run)
                .map_or(String::new(), |m| m.kind.to_string()),
            sample_rate_hz: r.sample_rate_hz,
            n_samples: r.n_samples,
            channels: r.channels.clone(),
            input_rms: r.input_rms,
            distortion: distortion(&r.run),
            sweep: frfs(&r.run).and_then(|f| f.sweep),
            hits: frfs(&r.run).map_or_else(Vec::new, |f| f.hits.clone()),
            noise: noise(&r.run),
        })
        .collect();
    out.sort_by_key(|r| exp.runs.iter().position(|m| m.name == r.name));
    out
}

/// Per output channel: bands, range, lines and median coherence of the stitched FRF.
pub fn channel_summaries(m: &dsp::Measurement) -> Vec<reports::ChannelFrfSummary> {
    let lines = m.grid.analysis_lines();
    let f = m.grid.f_hz();
    m.outputs
        .iter()
        .zip(m.median_coherence())
        .map(|(channel, median_coherence)| reports::ChannelFrfSummary {
            channel: channel.clone(),
            bands: m.stitched_runs.clone(),
            f_min_hz: lines.first().map_or(f64::NAN, |&k| f[k]),
            f_max_hz: lines.last().map_or(f64::NAN, |&k| f[k]),
            n_lines: lines.len(),
            median_coherence,
            synthesis_error: None,
            synthesis_correlation: None,
        })
        .collect()
}

/// A warning entry of `summary.json`.
pub fn warning(code: &str, message: String) -> reports::WarningEntry {
    reports::WarningEntry {
        code: code.into(),
        message,
    }
}

/// Estimator and stitching warnings, and low coherence.
pub fn spectral_warnings(m: &dsp::Measurement) -> Vec<reports::WarningEntry> {
    let mut out = Vec::new();
    for r in &m.runs {
        for w in &r.warnings {
            out.push(warning(w.code(), format!("run `{}`: {w}", r.name)));
        }
    }
    let low = m.low_coherence();
    for (i, (channel, st)) in m.outputs.iter().zip(&m.stitched).enumerate() {
        let channel_warnings = st
            .warnings
            .iter()
            .chain(low.iter().filter(|(j, _)| *j == i).map(|(_, w)| w));
        for w in channel_warnings {
            out.push(warning(w.code(), format!("channel `{channel}`: {w}")));
        }
    }
    out
}

/// The rate check of every sweep run against the measured modes in its band.
pub fn sweep_warnings(
    m: &dsp::Measurement,
    modes: &[identify::MeasuredModeResult],
) -> Vec<reports::WarningEntry> {
    m.runs
        .iter()
        .flat_map(|r| {
            r.sweep_warnings(modes.iter().map(|mode| (mode.f_hz, mode.zeta)))
                .into_iter()
                .map(|w| warning(w.code(), format!("run `{}`: {w}", r.name)))
        })
        .collect()
}

/// The `decays` entries of summary.json.
pub fn decay_results(decays: &Decays) -> Vec<reports::DecayResult> {
    decays
        .modes
        .iter()
        .map(|d| reports::DecayResult::new(&d.run, &d.channel, &d.mode.analysis))
        .collect()
}

/// The per-mode warnings of the decay analyses (the channel-wide ones are in [`Decays`]).
pub fn decay_warnings(decays: &Decays) -> Vec<reports::WarningEntry> {
    decays
        .modes
        .iter()
        .flat_map(|d| {
            d.mode.analysis.warnings.iter().map(move |w| {
                warning(
                    &w.code,
                    format!("run `{}`, channel `{}`: {}", d.run, d.channel, w.message),
                )
            })
        })
        .collect()
}
