//! The free-decay stage of `ident run`: damping of the dominant modes of every free-decay run.
//!
//! For each output channel of each `free-decay` run: `identify::decay_components` finds what
//! rings in the record (spectral peaks above the noise floor by a false-alarm test, each removed
//! by a fitted damped sine before the next is sought, so that neither noise nor the skirt of a
//! stronger mode counts as a mode); the ringing components are grouped into modes; each mode is
//! separated by subtracting the fitted decays of every other component and band-passing the rest
//! with a zero-phase band-pass whose edges lie at the geometric mean of its frequency and its
//! neighbours' (a factor √2 either side when it has none), and ζ is estimated by `identify`'s
//! four estimators on the band-passed signal and its Hilbert envelope. Decay records are short
//! (seconds to minutes of one mode), so each is read whole.
//!
//! - **One mode, one peak.** A weaker component within [`MIN_SEPARATION`] (relative) or
//!   [`MIN_SEPARATION_BINS`] frequency bins of the record (`fs/n`) of a stronger one is the same
//!   mode (the residue of a misfit of its decay). Modes closer than that cannot be separated by a
//!   band-pass without cutting into their half-power bands, which distorts the decay: they are
//!   analysed as one (and the estimators' residual checks then reject what beats).
//! - **Other modes subtracted.** The band-pass alone leaves the skirt of a strong neighbour in the
//!   band (the abrupt release spreads every mode far in frequency): a 15 Hz mode 30 dB above a
//!   56 Hz one biased the latter's ζ by several σ. Subtracting the neighbours' fitted decays first
//!   leaves only their misfit.
//! - **Transitions.** The filter's raised-cosine transitions are [`TRANSITION_FRACTION`] of the
//!   room between each band edge and the next mode outside it (the lower edge itself for the
//!   lowest mode), as wide as the neighbours allow, so that a transition does not reach a
//!   neighbour's residue.
//! - **No filter transient.** A band-pass spreads the abrupt release over about
//!   `1/transition_hz`, which distorts the first cycles and biased the estimators differently
//!   (their disagreement then inflated the reported σ). Before filtering, the mode's own fitted
//!   decay continued backwards from the release, faded in over [`LEAD_IN_TRANSITIONS`] times
//!   `1/transition_hz`, is put before the release, so the filter sees no step; the lead-in is
//!   dropped afterwards.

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
/// Length of the lead-in put before the release for the band-pass, in units of
/// `1/transition_hz` (the time over which the band-pass spreads an abrupt start).
pub const LEAD_IN_TRANSITIONS: f64 = 3.0;
/// The most modes analysed per channel.
pub const MAX_MODES: usize = 3;
/// Ringing components searched for those modes (a misfit of one mode's decay may leave a
/// second component within the same mode).
const COMPONENTS_SEARCHED: usize = 2 * MAX_MODES;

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
    let search = identify::ModeSearchConfig {
        max_modes: COMPONENTS_SEARCHED,
        ..Default::default()
    };
    let components = identify::decay_components(x, fs, &search);
    let ringing: Vec<f64> = components
        .iter()
        .filter(|c| c.rings)
        .map(|c| c.f_hz)
        .collect();
    let modes = distinct_modes(&ringing, fs, x.len());
    if modes.is_empty() {
        warnings.push(reports::WarningEntry {
            code: "no-decay".into(),
            message: format!(
                "run `{}`, channel `{channel}`: no decaying mode stands above the noise; check that \
                 the structure was released and the channel is connected",
                run.name
            ),
        });
        return;
    }
    for (i, &f) in modes.iter().enumerate() {
        let filter = mode_filter(&modes, i, fs);
        let result = separate(x, fs, &components, f, &filter)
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
            Ok((signal, mut analysis)) => {
                outside_band(&mut analysis, &filter);
                out.push(ChannelDecay {
                    run: run.name.clone(),
                    channel: channel.to_string(),
                    signal,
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

/// Mode `f` of the record `x` alone: the fitted decays of every other component of the record
/// are subtracted, and the rest is band-passed by `filter`. The band-pass would spread the
/// abrupt release over about `1/transition_hz` and distort the first cycles; so the mode's own
/// fitted decay, continued backwards from the release and faded in by a raised cosine over
/// [`LEAD_IN_TRANSITIONS`]` / transition_hz`, is put before the release for the filter, and the
/// filtered record before the release is that of the record alone.
fn separate(
    x: &[f64],
    fs: f64,
    components: &[identify::DecayComponent],
    f: f64,
    filter: &dsp::BandPass,
) -> Result<Vec<f64>, dsp::Error> {
    let n = x.len();
    let mut y = x.to_vec();
    for c in components.iter().filter(|c| !same_mode(c.f_hz, f, fs, n)) {
        for (v, m) in y.iter_mut().zip(c.samples(n, fs)) {
            *v -= m;
        }
    }
    let own = components
        .iter()
        .find(|c| c.rings && c.zeta.is_finite() && same_mode(c.f_hz, f, fs, n));
    let Some(own) = own else {
        return dsp::band_pass(&y, filter);
    };
    let r = own.start_sample.min(n);
    let lead = ((LEAD_IN_TRANSITIONS / filter.transition_hz) * fs).ceil() as usize;
    let mut z: Vec<f64> = (0..lead)
        .map(|k| {
            let fade = 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / lead as f64).cos();
            fade * own.at(-((lead - k) as f64) / fs)
        })
        .collect();
    z.extend_from_slice(&y[r..]);
    let after = dsp::band_pass(&z, filter)?;
    let mut out = if r > 0 {
        dsp::band_pass(&y[..r], filter)?
    } else {
        Vec::new()
    };
    out.extend_from_slice(&after[lead..]);
    Ok(out)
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
    let mut modes: Vec<f64> = Vec::new();
    for &f in peaks {
        if modes.len() < MAX_MODES && modes.iter().all(|&m| !same_mode(f, m, fs, n)) {
            modes.push(f);
        }
    }
    modes.sort_by(f64::total_cmp);
    modes
}

/// Whether two frequencies of a record of `n` samples at `fs` belong to one mode: closer than
/// [`MIN_SEPARATION`] (relative) or [`MIN_SEPARATION_BINS`].
fn same_mode(a: f64, b: f64, fs: f64, n: usize) -> bool {
    let bins = MIN_SEPARATION_BINS * fs / n.max(1) as f64;
    (a - b).abs() <= (MIN_SEPARATION * a.min(b)).max(bins)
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
                zeta_std: d.analysis.zeta_std,
                method: best.map(|e| e.method.as_str().to_string()),
            }
        })
        .collect()
}
