//! The spectral stage shared by `ident frf` and `ident run`: one streaming pass over each FRF run,
//! then the stitched FRF of every output channel.
//!
//! Estimators, by run kind:
//! - `periodic-chirp`: synchronous (period-locked) averaging with no window when the period is a
//!   whole number of samples (`period_s` from the manifest, or detected from the first
//!   [`DETECT_SAMPLES`] samples of the input channel); Welch otherwise, with a warning.
//! - `noise`: Welch with the `[analysis]` settings.
//! - `sweep`: Welch H1 over the sweep. A single sweep gives one deconvolution and no spread to
//!   estimate a random error from, and the stitching weights need that error; Welch averages give
//!   coherence and error bars at every line.
//!
//! Stitching: when any run is leakage-free (period-locked), the stitched FRF is built from the
//! leakage-free runs alone. A windowed estimate of a lightly damped structure is biased at every
//! peak and antiresonance by more than its random error says, and a Welch estimate over a sine
//! sweep has a low coherence away from the sweep's instantaneous frequency; both stay in
//! `frf.parquet` under their run names for comparison.
//!
//! Default analysis: 8192-sample Hann segments with 50 % overlap, reduced (by powers of two, to no
//! fewer than 256 samples) until the record holds at least [`MIN_SEGMENTS`] segments.

use anyhow::{Context, bail};

use ingest::{Experiment, RunKind, RunSpec};

use crate::failure::Usage;

/// Input samples read for period detection when `period_s` is not given.
pub const DETECT_SAMPLES: usize = 1 << 22;
/// The fewest Welch segments a default segment length leaves in a record.
pub const MIN_SEGMENTS: usize = 8;

/// The FRFs of one run, one per output channel.
pub struct RunFrfs {
    /// The run.
    pub run: RunSpec,
    /// What the recording holds.
    pub info: ingest::RecordingInfo,
    /// Samples per channel.
    pub n_samples: u64,
    /// The band used for stitching: the excitation band cut to the analysis range.
    pub band_hz: (f64, f64),
    /// Per output channel, in the order of [`Spectra::outputs`].
    pub frfs: Vec<dsp::FrfEstimate>,
    /// Estimator warnings.
    pub warnings: Vec<dsp::Warning>,
}

/// Everything the spectral stage measured.
pub struct Spectra {
    /// The output channel names.
    pub outputs: Vec<String>,
    /// The FRF runs, in manifest order.
    pub runs: Vec<RunFrfs>,
    /// The stitched FRF of every output channel.
    pub stitched: Vec<dsp::Stitched>,
    /// The runs the stitched FRFs are made of.
    pub stitched_runs: Vec<String>,
    /// The analysis frequency range, Hz.
    pub range_hz: (f64, f64),
}

/// Whether a run kind gives an FRF.
pub fn is_frf_run(kind: RunKind) -> bool {
    !matches!(kind, RunKind::FreeDecay)
}

/// Runs the spectral stage over every FRF run of the experiment.
pub fn measure(exp: &Experiment) -> anyhow::Result<Spectra> {
    let input = exp.input_channel().ok_or_else(|| {
        Usage(format!(
            "{}: no input channel: add a [[channel]] with role = \"input\"",
            manifest(exp)
        ))
    })?;
    let outputs: Vec<String> = exp
        .channels
        .iter()
        .filter(|c| c.role == ingest::ChannelRole::Output)
        .map(|c| c.name.clone())
        .collect();
    if outputs.is_empty() {
        bail!(Usage(format!(
            "{}: no output channel: add a [[channel]] with role = \"output\"",
            manifest(exp)
        )));
    }
    let frf_runs: Vec<&RunSpec> = exp.runs.iter().filter(|r| is_frf_run(r.kind)).collect();
    if frf_runs.is_empty() {
        bail!(Usage(format!(
            "{}: no FRF run: every [[run]] is a free decay; add a periodic-chirp, noise or sweep run",
            manifest(exp)
        )));
    }
    let mut runs = Vec::new();
    for run in frf_runs {
        runs.push(
            measure_run(exp, run, &input.name, &outputs)
                .with_context(|| format!("run `{}` ({})", run.name, run.path.display()))?,
        );
    }
    let range_hz = analysis_range(exp, &runs);
    let leakage_free = |r: &RunFrfs| r.frfs.first().is_some_and(|f| f.method.is_leakage_free());
    let any_leakage_free = runs.iter().any(leakage_free);
    let mut stitched = Vec::new();
    for (i, name) in outputs.iter().enumerate() {
        let bands: Vec<dsp::BandEstimate> = runs
            .iter()
            .filter(|r| !any_leakage_free || leakage_free(r))
            .map(|r| {
                dsp::BandEstimate::from_frf(
                    r.run.name.clone(),
                    r.band_hz,
                    &without_null_coherence(&r.frfs[i], r.band_hz),
                )
            })
            .collect();
        stitched.push(dsp::stitch(&bands).with_context(|| format!("stitching channel `{name}`"))?);
    }
    let stitched_runs = runs
        .iter()
        .filter(|r| !any_leakage_free || leakage_free(r))
        .map(|r| r.run.name.clone())
        .collect();
    Ok(Spectra {
        outputs,
        runs,
        stitched,
        stitched_runs,
        range_hz,
    })
}

/// The estimated coherence that noise alone (true coherence 0) exceeds with probability
/// `false_alarm / n_tests`: with `N` independent averages the estimate of a null coherence
/// follows Beta(1, N − 1), so P(γ̂² > x) = (1 − x)^(N−1) (Bendat & Piersol, §9.2.3). Below it a
/// line's coherence, and the random error computed from it, say nothing. With one average (or
/// none) every coherence is 1 and nothing can be told apart: the threshold is 1.
pub fn coherence_threshold(n_averages: usize, n_tests: usize, false_alarm: f64) -> f64 {
    if n_averages < 2 {
        return 1.0;
    }
    let p = false_alarm / n_tests.max(1) as f64;
    1.0 - p.powf(1.0 / (n_averages - 1) as f64)
}

/// Family-wise probability, per band and channel, that a noise-only line keeps a finite error
/// in the stitching (see [`without_null_coherence`]).
pub const NULL_COHERENCE_FALSE_ALARM: f64 = 0.01;

/// A band's estimate for stitching, with an infinite random error (no weight) at the lines whose
/// coherence noise alone could give ([`coherence_threshold`] over the band's lines at
/// [`NULL_COHERENCE_FALSE_ALARM`]). At such a line the first-order error formula, fed an
/// estimated coherence that is biased up and scattered by few averages, can claim a small error
/// for a pure-noise value: with 12 averages one noise line in 2000 shows γ̂² > 0.5. One such line
/// with a large weight dominated the stitched curve and the fit's χ² (the cylinder above 300 Hz
/// in the low band of the three-mass fixture). Every band keeps its own estimate untouched in
/// `frf.parquet`.
fn without_null_coherence(frf: &dsp::FrfEstimate, band_hz: (f64, f64)) -> dsp::FrfEstimate {
    let n_lines = frf
        .f_hz
        .iter()
        .filter(|&&f| f >= band_hz.0 && f <= band_hz.1)
        .count();
    let threshold = coherence_threshold(frf.n_averages, n_lines, NULL_COHERENCE_FALSE_ALARM);
    let mut out = frf.clone();
    let averaged = out.averaged.as_mut().map(|a| &mut a.rel_err);
    for errs in std::iter::once(&mut out.rel_err).chain(averaged) {
        for (e, &g) in errs.iter_mut().zip(&frf.coherence) {
            if g < threshold {
                *e = f64::INFINITY;
            }
        }
    }
    out
}

fn manifest(exp: &Experiment) -> String {
    exp.dir.join(ingest::MANIFEST_FILE).display().to_string()
}

fn analysis_range(exp: &Experiment, runs: &[RunFrfs]) -> (f64, f64) {
    let lo = runs
        .iter()
        .map(|r| r.band_hz.0)
        .fold(f64::INFINITY, f64::min);
    let hi = runs
        .iter()
        .map(|r| r.band_hz.1)
        .fold(f64::NEG_INFINITY, f64::max);
    match exp.analysis.frequency_range_hz {
        Some([a, b]) => (a.max(lo), b.min(hi)),
        None => (lo, hi),
    }
}

fn run_band(exp: &Experiment, run: &RunSpec, nyquist: f64) -> (f64, f64) {
    let [lo, hi] = run.band_hz.unwrap_or([0.0, nyquist]);
    let (mut lo, mut hi) = (lo, hi.min(nyquist));
    if let Some([a, b]) = exp.analysis.frequency_range_hz {
        lo = lo.max(a);
        hi = hi.min(b);
    }
    (lo, hi)
}

fn measure_run(
    exp: &Experiment,
    run: &RunSpec,
    input: &str,
    outputs: &[String],
) -> anyhow::Result<RunFrfs> {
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
    let band_hz = run_band(exp, run, fs / 2.0);
    if band_hz.0 >= band_hz.1 {
        bail!(Usage(format!(
            "{}: run `{}`: its band {:?} Hz has no overlap with [analysis] frequency_range_hz",
            manifest(exp),
            run.name,
            run.band_hz
        )));
    }
    let welch = welch_config(exp, fs, info.n_samples)?;
    let mut acc = match run.kind {
        RunKind::PeriodicChirp => {
            let period = match run.period_s {
                Some(p) => dsp::PeriodSpec::Seconds(p),
                None => dsp::PeriodSpec::Samples(detect_period(exp, run, input)?),
            };
            let cfg = dsp::SyncConfig {
                period,
                sample_rate_hz: fs,
                fallback: welch,
                ..Default::default()
            };
            Accumulator::Sync(dsp::SyncAccumulator::new(&cfg, outputs.len())?)
        }
        _ => Accumulator::Welch(dsp::SpectralPlan::new(&welch)?.accumulator(outputs.len())),
    };
    let mut n_samples = 0u64;
    while let Some(block) = source.next_block()? {
        let slices: Vec<&[f64]> = order
            .iter()
            .map(|&i| block.channels[i].as_slice())
            .collect();
        acc.push(&slices)?;
        n_samples += block.len() as u64;
    }
    let spectra = acc.finish()?;
    Ok(RunFrfs {
        run: run.clone(),
        info,
        n_samples,
        band_hz,
        frfs: spectra.frfs(),
        warnings: spectra.warnings.clone(),
    })
}

enum Accumulator {
    Welch(dsp::WelchAccumulator),
    Sync(dsp::SyncAccumulator),
}

impl Accumulator {
    fn push(&mut self, block: &[&[f64]]) -> Result<(), dsp::Error> {
        match self {
            Accumulator::Welch(a) => a.push(block),
            Accumulator::Sync(a) => a.push(block),
        }
    }

    fn finish(self) -> Result<dsp::CrossSpectra, dsp::Error> {
        match self {
            Accumulator::Welch(a) => a.finish(),
            Accumulator::Sync(a) => a.finish(),
        }
    }
}

/// The period of a periodic-chirp run without `period_s`, from the start of its input channel.
fn detect_period(exp: &Experiment, run: &RunSpec, input: &str) -> anyhow::Result<f64> {
    let mut source = exp.open_run(run)?;
    let i = source
        .info()
        .channel_index(input)
        .expect("checked by the reader");
    let mut x = Vec::new();
    while x.len() < DETECT_SAMPLES {
        match source.next_block()? {
            Some(block) => x.extend_from_slice(&block.channels[i]),
            None => break,
        }
    }
    x.truncate(DETECT_SAMPLES);
    let found = dsp::detect_period(&x, &dsp::PeriodSearch::default()).with_context(|| {
        format!("run `{}` has no period_s and none could be detected from channel `{input}`; set period_s", run.name)
    })?;
    Ok(found.period_samples)
}

/// The Welch configuration from `[analysis]`, with defaults fitted to the record length.
fn welch_config(
    exp: &Experiment,
    fs: f64,
    n_samples: Option<u64>,
) -> anyhow::Result<dsp::AnalysisConfig> {
    let a = &exp.analysis;
    let segment_len = match (a.segment_samples, n_samples) {
        (Some(n), _) => n,
        (None, Some(n)) => {
            let mut len = 8192usize;
            while len > 256 && (n as usize) < MIN_SEGMENTS * len / 2 {
                len /= 2;
            }
            len
        }
        (None, None) => 8192,
    };
    let window = match a.window {
        None | Some(ingest::WindowSpec::Hann) => dsp::Window::Hann,
        Some(ingest::WindowSpec::Hamming) => dsp::Window::Hamming,
        Some(ingest::WindowSpec::Blackman) => dsp::Window::Blackman,
        Some(ingest::WindowSpec::Flattop) => dsp::Window::FlatTop,
        Some(ingest::WindowSpec::Rectangular) => dsp::Window::Rectangular,
        Some(ingest::WindowSpec::Tukey { alpha }) => dsp::Window::Tukey { alpha },
        Some(ingest::WindowSpec::Exponential) => dsp::Window::Exponential { tau_fraction: 0.25 },
        Some(ingest::WindowSpec::Force) => dsp::Window::Force {
            width_fraction: 0.1,
        },
    };
    let cfg = dsp::AnalysisConfig {
        segment_len,
        overlap: dsp::Overlap::Fraction(a.overlap.unwrap_or(0.5)),
        window,
        detrend: match a.detrend {
            None | Some(ingest::Detrend::Constant) => dsp::Detrend::Constant,
            Some(ingest::Detrend::None) => dsp::Detrend::None,
            Some(ingest::Detrend::Linear) => dsp::Detrend::Linear,
        },
        averaging: match a.averaging {
            None | Some(ingest::Averaging::Mean) => dsp::Averaging::Mean,
            Some(ingest::Averaging::Median) => dsp::Averaging::Median,
        },
        scaling: dsp::Scaling::Density,
        sample_rate_hz: fs,
    };
    dsp::SpectralPlan::new(&cfg)
        .map_err(|e| Usage(format!("{}: [analysis]: {e}", manifest(exp))))?;
    Ok(cfg)
}
