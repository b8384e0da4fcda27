//! The free-decay stage of `ident run`: damping of the dominant modes of every free-decay run.
//!
//! For each output channel of each `free-decay` run: the dominant modes are found in the decay's
//! spectrum; each is separated with a zero-phase band-pass whose edges lie at the geometric mean
//! of its frequency and its neighbours' (a factor √2 either side when it has none), and ζ is
//! estimated by `identify`'s four estimators on the band-passed signal and its Hilbert envelope.
//! Decay records are short (seconds to minutes of one mode), so each is read whole.
//!
//! - **One mode, one peak.** A short or heavily damped decay has a broad spectral peak that noise
//!   and the window's side lobes split into several local maxima. Peaks are taken strongest
//!   first, and a weaker peak within [`MIN_SEPARATION`] (relative) or [`MIN_SEPARATION_BINS`]
//!   frequency bins of the record (`fs/n`) of a stronger one is the same mode. Modes closer than
//!   that cannot be separated by a band-pass without cutting into their half-power bands, which
//!   distorts the decay: they are analysed as one (and the estimators' residual checks then
//!   reject what beats).
//! - **Transitions.** The filter's raised-cosine transitions are [`TRANSITION_FRACTION`] of the
//!   room between each band edge and the next mode outside it (the lower edge itself for the
//!   lowest mode), as wide as the neighbours allow: a sharp transition rings for about
//!   `1/transition_hz` after the abrupt release and biases the envelope's slope (a 0.18 f
//!   transition biased ζ by +0.03 % at ζ = 0.004 and −0.7 % at ζ = 0.05, several reported σ; a
//!   0.64 f one leaves no measurable bias), and a transition reaching a neighbour leaks it into
//!   the band.

use anyhow::Context;

use ingest::{Experiment, RunKind, RunSpec};

/// Relative distance below which two spectral peaks of a decay count as one mode.
pub const MIN_SEPARATION: f64 = 0.2;
/// Distance in frequency bins of the record (`fs/n`) below which two spectral peaks count as one
/// mode: twice the half-width of the Hann main lobe the peaks are found with.
pub const MIN_SEPARATION_BINS: f64 = 4.0;
/// Width of the band-pass transitions as a fraction of the room between a band edge and the
/// next mode beyond it (or, below the lowest mode, of the lower band edge).
pub const TRANSITION_FRACTION: f64 = 0.9;
/// The most modes analysed per channel.
pub const MAX_MODES: usize = 3;
/// Spectral peaks searched for those modes (one mode may give several).
const PEAKS_SEARCHED: usize = 4 * MAX_MODES;

/// The analysis of one mode of one channel of one decay run.
pub struct ChannelDecay {
    /// The run.
    pub run: String,
    /// The channel.
    pub channel: String,
    /// The band-passed signal (calibrated units), its sample rate and the analysis.
    pub signal: Vec<f64>,
    /// The Hilbert envelope of `signal`, as the estimators used it.
    pub envelope: Vec<f64>,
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
    let peaks = identify::dominant_modes(x, fs, PEAKS_SEARCHED);
    let modes = distinct_modes(&peaks, fs, x.len());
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
    for (i, &f) in modes.iter().enumerate() {
        let filter = mode_filter(&modes, i, fs);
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
                Ok((bp, env, analysis))
            });
        match result {
            Ok((signal, envelope, mut analysis)) => {
                outside_band(&mut analysis, &filter);
                out.push(ChannelDecay {
                    run: run.name.clone(),
                    channel: channel.to_string(),
                    signal,
                    envelope,
                    sample_rate_hz: fs,
                    analysis,
                })
            }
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

/// A band whose decay rings outside the band's pass region holds the skirt of a mode beyond
/// it (leaked through the transition), not a mode: its estimate is withdrawn with a warning.
fn outside_band(analysis: &mut identify::DecayAnalysis, filter: &dsp::BandPass) {
    let f = analysis.f_hz;
    if analysis.best.is_some() && !(f >= filter.low_hz && f <= filter.high_hz) {
        analysis.best = None;
        analysis.warnings.push(identify::DecayWarning {
            code: "not-a-mode".into(),
            message: format!(
                "the decay separated in [{:.4}, {:.4}] Hz rings at {f:.4} Hz, outside that band: \
                 it is the skirt of a mode beyond the band, not a mode of its own",
                filter.low_hz, filter.high_hz
            ),
        });
    }
}

/// The [`MAX_MODES`] strongest distinct modes among spectral peaks given strongest first, in
/// ascending frequency: a peak within [`MIN_SEPARATION`] or [`MIN_SEPARATION_BINS`] of a stronger
/// one is the same mode.
fn distinct_modes(peaks: &[f64], fs: f64, n: usize) -> Vec<f64> {
    let bins = MIN_SEPARATION_BINS * fs / n.max(1) as f64;
    let mut modes: Vec<f64> = Vec::new();
    for &f in peaks {
        if modes.len() < MAX_MODES
            && modes
                .iter()
                .all(|&m| (f - m).abs() > (MIN_SEPARATION * f.min(m)).max(bins))
        {
            modes.push(f);
        }
    }
    modes.sort_by(f64::total_cmp);
    modes
}

/// The band-pass separating mode `i` of `modes` (ascending): edges at the geometric means with the
/// neighbours (a factor √2 without one), transitions [`TRANSITION_FRACTION`] of the room left
/// before the neighbours.
fn mode_filter(modes: &[f64], i: usize, fs: f64) -> dsp::BandPass {
    let f = modes[i];
    let nyquist = 0.49 * fs;
    let lo = if i > 0 {
        (f * modes[i - 1]).sqrt()
    } else {
        f / 2f64.sqrt()
    };
    let hi = if i + 1 < modes.len() {
        (f * modes[i + 1]).sqrt()
    } else {
        f * 2f64.sqrt()
    }
    .min(nyquist);
    let below = if i > 0 { lo - modes[i - 1] } else { lo };
    let above = if i + 1 < modes.len() {
        modes[i + 1] - hi
    } else {
        f64::INFINITY
    };
    dsp::BandPass {
        low_hz: lo,
        high_hz: hi,
        transition_hz: TRANSITION_FRACTION * below.min(above),
        sample_rate_hz: fs,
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
