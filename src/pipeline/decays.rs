//! The free-decay stage of `ident run`: damping of the dominant modes of every free-decay run.
//!
//! For each output channel of each `free-decay` run: the dominant modes are found in the decay's
//! spectrum; each is separated with a zero-phase band-pass whose edges lie at the geometric mean
//! of its frequency and its neighbours' (a factor √2 either side when it has none), and ζ is
//! estimated by `identify`'s four estimators on the band-passed signal and its Hilbert envelope.
//! Decay records are short (seconds to minutes of one mode), so each is read whole.

use anyhow::Context;

use ingest::{Experiment, RunKind, RunSpec};

/// Relative distance below which two spectral peaks of a decay count as one mode.
pub const MIN_SEPARATION: f64 = 0.05;
/// The most modes analysed per channel.
pub const MAX_MODES: usize = 3;

/// The analysis of one mode of one channel of one decay run.
pub struct ChannelDecay {
    /// The run.
    pub run: String,
    /// The channel.
    pub channel: String,
    /// The band-passed signal (calibrated units), its sample rate and the analysis.
    pub signal: Vec<f64>,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The estimates.
    pub analysis: identify::DecayAnalysis,
}

/// Every decay run's analysis, plus the problems met (as warnings: a decay that cannot be analysed
/// does not stop the other stages).
pub fn measure(
    exp: &Experiment,
) -> anyhow::Result<(Vec<ChannelDecay>, Vec<reports::WarningEntry>)> {
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for run in exp.runs.iter().filter(|r| r.kind == RunKind::FreeDecay) {
        let rec = {
            let mut source = exp.open_run(run)?;
            ingest::collect(source.as_mut()).with_context(|| format!("run `{}`", run.name))?
        };
        for ch in exp
            .channels
            .iter()
            .filter(|c| c.role == ingest::ChannelRole::Output)
        {
            let x = rec
                .channel(&ch.name)
                .expect("the reader checked every manifest channel");
            analyse_channel(
                run,
                &ch.name,
                x,
                rec.info.sample_rate_hz,
                &mut out,
                &mut warnings,
            );
        }
    }
    Ok((out, warnings))
}

fn analyse_channel(
    run: &RunSpec,
    channel: &str,
    x: &[f64],
    fs: f64,
    out: &mut Vec<ChannelDecay>,
    warnings: &mut Vec<reports::WarningEntry>,
) {
    let mut modes = identify::dominant_modes(x, fs, MAX_MODES);
    if modes.is_empty() {
        warnings.push(reports::WarningEntry {
            code: "no-decay".into(),
            message: format!(
                "run `{}`, channel `{channel}`: no decaying mode found; check that the structure was \
                 released and the channel is connected",
                run.name
            ),
        });
        return;
    }
    modes.sort_by(f64::total_cmp);
    // Two spectral peaks closer than MIN_SEPARATION are one mode split by noise or leakage.
    modes.dedup_by(|b, a| (*b - *a) / *a < MIN_SEPARATION);
    for (i, &f) in modes.iter().enumerate() {
        let lo = if i > 0 {
            (f * modes[i - 1]).sqrt()
        } else {
            f / 2f64.sqrt()
        };
        let hi = if i + 1 < modes.len() {
            (f * modes[i + 1]).sqrt()
        } else {
            f * 2f64.sqrt()
        };
        let hi = hi.min(0.49 * fs);
        let filter = dsp::BandPass {
            low_hz: lo,
            high_hz: hi,
            transition_hz: 0.25 * (hi - lo),
            sample_rate_hz: fs,
        };
        let result = dsp::band_pass(x, &filter)
            .map_err(anyhow::Error::from)
            .and_then(|bp| {
                let env = dsp::envelope(&bp);
                let analysis = identify::analyse_decay(
                    &bp,
                    fs,
                    Some(&env),
                    &identify::DecayAnalysisConfig::default(),
                )?;
                Ok((bp, analysis))
            });
        match result {
            Ok((signal, analysis)) => out.push(ChannelDecay {
                run: run.name.clone(),
                channel: channel.to_string(),
                signal,
                sample_rate_hz: fs,
                analysis,
            }),
            Err(e) => warnings.push(reports::WarningEntry {
                code: "decay-failed".into(),
                message: format!(
                    "run `{}`, channel `{channel}`, mode near {f:.4} Hz: {e:#}",
                    run.name
                ),
            }),
        }
    }
}

/// The `decays` entries of summary.json: the best estimate of each analysed mode, `null` where no
/// estimator passed its residual check.
pub fn results(decays: &[ChannelDecay]) -> Vec<reports::DecayResult> {
    decays
        .iter()
        .map(|d| {
            let best = d.analysis.best.map(|i| &d.analysis.estimates[i]);
            reports::DecayResult {
                run: d.run.clone(),
                channel: d.channel.clone(),
                f_hz: Some(d.analysis.f_hz),
                zeta: best.map(|e| e.zeta),
                zeta_std: best.map(|e| e.zeta_std),
                method: best.map(|e| e.method.as_str().to_string()),
            }
        })
        .collect()
}
