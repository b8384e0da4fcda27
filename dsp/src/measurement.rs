//! The FRFs of an experiment: one estimate per run and output channel ([`RunFrfs`], made block
//! by block by a [`RunEstimator`]), and the stitched FRF of every output channel on one
//! frequency grid ([`Measurement`]).
//!
//! **Estimators.** A periodic excitation (chirps, multisines) is averaged period by period with
//! no window ([`RunEstimator::Synchronous`]) when its period is a whole number of samples, given
//! or detected from the first [`DETECT_SAMPLES`] input samples (the blocks read meanwhile are
//! kept and replayed, so nothing is read twice); otherwise, and for noise, Welch. A sine sweep
//! is deconvolved from its whole record ([`RunEstimator::Sweep`], [`sweep_run_frfs`]).
//!
//! **Excited lines.** A period-locked run whose input leaves lines of its band unexcited (an odd
//! or random-grid multisine, [`ExcitationGrid`]) gives its FRF at the excited lines alone, and
//! its [`NonlinearDistortion`] at the others.
//!
//! **Stitching.** When any run is leakage-free (period-locked), the stitched FRF is made of the
//! leakage-free runs alone: a windowed estimate of a lightly damped structure is biased at every
//! peak and antiresonance by more than its random error says, and a Welch estimate over a sine
//! sweep has a low coherence away from the sweep's instantaneous frequency. The lines whose
//! coherence noise alone could give carry no weight ([`without_null_coherence`]). Every run keeps
//! its own estimate for comparison, also a run the caller leaves out of the stitched FRF
//! ([`Measurement::stitch_leaving_out`]: the lower levels of a band tested at several).

use crate::config::AnalysisConfig;
use crate::distortion::NonlinearDistortion;
use crate::error::Error;
use crate::excited::ExcitationGrid;
use crate::impact::impact_estimate;
use crate::noise::ChannelNoise;
use crate::null_coherence::without_null_coherence;
use crate::plan::SpectralPlan;
use crate::spectra::{CrossSpectra, FrfEstimate, Method, WelchAccumulator};
use crate::statistics::finite_median;
use crate::stitch::{BandEstimate, Stitched, stitch};
use crate::sweep::{SweepLaw, sweep_run_frfs};
use crate::synchronous::{PeriodSearch, PeriodSpec, SyncAccumulator, SyncConfig, detect_period};
use crate::warning::Warning;

/// Input samples a periodic run without a known period is searched for its period in.
pub const DETECT_SAMPLES: usize = 1 << 22;

/// A stitched channel whose median coherence is below this is flagged
/// ([`Warning::LowCoherence`]).
pub const LOW_COHERENCE: f64 = 0.5;

/// The lines of `f_hz` inside `range_hz` (inclusive) and above 0 Hz: the lines an analysis
/// uses. The one definition of "analysis lines".
pub fn lines_within(f_hz: &[f64], range_hz: (f64, f64)) -> Vec<usize> {
    (0..f_hz.len())
        .filter(|&k| f_hz[k] > 0.0 && f_hz[k] >= range_hz.0 && f_hz[k] <= range_hz.1)
        .collect()
}

/// The lines every stitched FRF of a [`Measurement`] shares, and the analysed range.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyGrid {
    f_hz: Vec<f64>,
    range_hz: (f64, f64),
}

impl FrequencyGrid {
    /// Every line, Hz.
    pub fn f_hz(&self) -> &[f64] {
        &self.f_hz
    }

    /// The analysed range `(lo, hi)`, Hz.
    pub fn range_hz(&self) -> (f64, f64) {
        self.range_hz
    }

    /// The analysis lines ([`lines_within`] the range).
    pub fn analysis_lines(&self) -> Vec<usize> {
        lines_within(&self.f_hz, self.range_hz)
    }
}

/// One run's FRFs, one per output channel.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFrfs {
    /// The run's name.
    pub name: String,
    /// The band it is stitched in: its excitation band cut to the analysis range, Hz.
    pub band_hz: (f64, f64),
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples per channel read.
    pub n_samples: u64,
    /// Per output channel, in [`Measurement::outputs`] order.
    pub frfs: Vec<FrfEstimate>,
    /// The lines the input excites (period-locked runs): the stitched FRF of a sparse grid is
    /// made of its excited lines alone.
    pub excitation: Option<ExcitationGrid>,
    /// The nonlinear distortion at the detection lines of a sparse grid.
    pub distortion: Option<NonlinearDistortion>,
    /// A sweep run's law, read off its input.
    pub sweep: Option<SweepLaw>,
    /// An impact run's hits, each with what it was found to be; empty for other runs.
    pub hits: Vec<crate::Hit>,
    /// Estimator warnings, then the distortion's.
    pub warnings: Vec<Warning>,
}

impl RunFrfs {
    /// A run's FRFs from its `spectra` (the outputs named `outputs`), with the excitation grid
    /// over `band_hz` and the distortion of a period-locked run.
    pub fn new(
        name: impl Into<String>,
        band_hz: (f64, f64),
        sample_rate_hz: f64,
        n_samples: u64,
        spectra: &CrossSpectra,
        outputs: &[String],
    ) -> RunFrfs {
        let excitation = ExcitationGrid::of(spectra, band_hz);
        let distortion = excitation
            .as_ref()
            .and_then(|g| NonlinearDistortion::of(spectra, g, outputs));
        let mut warnings = spectra.warnings.clone();
        warnings.extend(distortion.iter().flat_map(NonlinearDistortion::warnings));
        RunFrfs {
            name: name.into(),
            band_hz,
            sample_rate_hz,
            n_samples,
            frfs: spectra.frfs(),
            excitation,
            distortion,
            sweep: None,
            hits: Vec::new(),
            warnings,
        }
    }

    /// Adds a [`Warning::AnalysisSettingsUnused`] when `settings` give Welch keys and the run
    /// was not analysed by Welch (period-locked runs, sweeps).
    pub fn note_unused_settings(&mut self, settings: &crate::AnalysisSettings) {
        let keys = settings.welch_keys_given();
        let method = match self.frfs.first().map(|f| f.method) {
            Some(Method::Synchronous { .. }) => "period-locked averaging",
            Some(Method::Sweep { .. }) => "deconvolution of the whole sweep",
            Some(Method::Impact { .. }) => "averaging its hammer hits",
            _ => return,
        };
        if !keys.is_empty() {
            self.warnings
                .push(Warning::AnalysisSettingsUnused { keys, method });
        }
    }

    /// A [`Warning::SweepTooFast`] for every mode `(f_hz, zeta)` inside the run's band that its
    /// sweep crosses too fast; empty for other runs.
    pub fn sweep_warnings(&self, modes: impl IntoIterator<Item = (f64, f64)>) -> Vec<Warning> {
        let Some(law) = &self.sweep else {
            return Vec::new();
        };
        modes
            .into_iter()
            .filter(|(f, _)| *f >= self.band_hz.0 && *f <= self.band_hz.1)
            .filter_map(|(f, zeta)| law.check(f, zeta))
            .collect()
    }

    /// The lines the stitched FRF takes from the run: its excited lines when its grid is
    /// sparse, else `None` (every line of its band).
    pub fn excited_lines(&self) -> Option<&[usize]> {
        self.excitation
            .as_ref()
            .filter(|g| g.is_sparse())
            .map(|g| g.excited.as_slice())
    }

    /// The noise of every channel of a period-locked run with density-scaled spectra (as
    /// `ident run` makes them): the median over [`RunFrfs::lines`] of the spread between its
    /// periods ([`crate::AveragedFrf::input_noise`], `output_noise`), divided by the median of
    /// s²/σ² (χ² with k = 2(M − 1) degrees of freedom over k, ≈ (1 − 2/(9k))³, Wilson–Hilferty).
    /// The median leaves out the lines where something besides noise varies between periods (a
    /// transient not yet settled, a drifting mode). `None` for a run without averaged spectra
    /// (not period-locked) or without lines.
    pub fn noise(&self) -> Option<ChannelNoise> {
        let first = self.frfs.first()?;
        let k = 2.0 * (first.n_averages as f64 - 1.0);
        let lines = self.lines();
        if lines.is_empty() || k <= 0.0 {
            return None;
        }
        let chi2_median = (1.0 - 2.0 / (9.0 * k)).powi(3);
        let asd = |v: &[f64]| -> Option<f64> {
            let at = lines.iter().filter_map(|&i| v.get(i).copied()).collect();
            finite_median(at).map(|m| (m / chi2_median).sqrt())
        };
        let averaged: Vec<&crate::AveragedFrf> = self
            .frfs
            .iter()
            .map(|f| f.averaged.as_ref())
            .collect::<Option<_>>()?;
        Some(ChannelNoise {
            input_asd: asd(&averaged[0].input_noise)?,
            output_asd: averaged
                .iter()
                .map(|a| asd(&a.output_noise))
                .collect::<Option<_>>()?,
        })
    }

    /// Whether the run's estimates are leakage-free (period-locked).
    pub fn is_leakage_free(&self) -> bool {
        self.frfs
            .first()
            .is_some_and(|f| f.method.is_leakage_free())
    }

    /// Its analysis lines, on its own grid: its excited lines when its grid is sparse, else
    /// [`lines_within`] its band.
    pub fn lines(&self) -> Vec<usize> {
        if let Some(lines) = self.excited_lines() {
            return lines.to_vec();
        }
        self.frfs
            .first()
            .map_or_else(Vec::new, |f| lines_within(&f.f_hz, self.band_hz))
    }
}

/// Everything the spectral stage measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The output channel names.
    pub outputs: Vec<String>,
    /// The FRF runs, in the order given.
    pub runs: Vec<RunFrfs>,
    /// The grid of the stitched FRFs.
    pub grid: FrequencyGrid,
    /// The stitched FRF of every output channel (on [`Measurement::grid`]).
    pub stitched: Vec<Stitched>,
    /// The runs the stitched FRFs are made of, by name, in stitching order
    /// ([`Stitched::dominant_band`] indexes this list).
    pub stitched_runs: Vec<String>,
}

impl Measurement {
    /// Stitches every output channel of `runs` over `range_hz` (the rules above).
    pub fn stitch(
        outputs: Vec<String>,
        runs: Vec<RunFrfs>,
        range_hz: (f64, f64),
    ) -> Result<Measurement, StitchError> {
        Self::stitch_leaving_out(outputs, runs, range_hz, &[])
    }

    /// [`Measurement::stitch`] of the runs but those at `left_out` (indices into `runs`), which
    /// stay in [`Measurement::runs`] (runs below the highest level of a band tested at several
    /// levels: `identify::level_series`).
    pub fn stitch_leaving_out(
        outputs: Vec<String>,
        runs: Vec<RunFrfs>,
        range_hz: (f64, f64),
        left_out: &[usize],
    ) -> Result<Measurement, StitchError> {
        let candidates: Vec<&RunFrfs> = runs
            .iter()
            .enumerate()
            .filter(|(i, _)| !left_out.contains(i))
            .map(|(_, r)| r)
            .collect();
        let any_leakage_free = candidates.iter().any(|r| r.is_leakage_free());
        let used: Vec<&RunFrfs> = candidates
            .into_iter()
            .filter(|r| !any_leakage_free || r.is_leakage_free())
            .collect();
        let mut stitched = Vec::with_capacity(outputs.len());
        for (i, name) in outputs.iter().enumerate() {
            let bands: Vec<BandEstimate> = used
                .iter()
                .map(|r| {
                    let band = BandEstimate::from_frf(
                        r.name.clone(),
                        r.band_hz,
                        &without_null_coherence(&r.frfs[i], r.band_hz),
                    );
                    match r.excited_lines() {
                        Some(lines) => band.at_lines(lines),
                        None => band,
                    }
                })
                .collect();
            stitched.push(stitch(&bands).map_err(|source| StitchError {
                channel: name.clone(),
                source,
            })?);
        }
        let stitched_runs = used.iter().map(|r| r.name.clone()).collect();
        let f_hz = stitched.first().map_or_else(Vec::new, |s| s.f_hz.clone());
        Ok(Measurement {
            outputs,
            runs,
            grid: FrequencyGrid { f_hz, range_hz },
            stitched,
            stitched_runs,
        })
    }

    /// The runs the stitched FRFs are made of, with their index in
    /// [`Measurement::stitched_runs`].
    pub fn stitched_bands(&self) -> impl Iterator<Item = (usize, &RunFrfs)> {
        self.runs.iter().filter_map(|r| {
            self.stitched_runs
                .iter()
                .position(|n| *n == r.name)
                .map(|i| (i, r))
        })
    }

    /// The decay rate (1/s) of the exponential window each line of the stitched FRFs is seen
    /// through: 1/τ where the line's dominant band (output 0's) is an impact run, 0 elsewhere
    /// ([`crate::ExponentialWindow::decay_per_s`]).
    pub fn window_decay_per_s(&self) -> Vec<f64> {
        let mut by_band = vec![0.0; self.stitched_runs.len()];
        for (i, r) in self.stitched_bands() {
            if let Some(w) = r.frfs.first().and_then(|f| f.method.exponential_window()) {
                by_band[i] = w.decay_per_s();
            }
        }
        self.stitched.first().map_or_else(Vec::new, |st| {
            st.dominant_band
                .iter()
                .map(|&b| by_band.get(b).copied().unwrap_or(0.0))
                .collect()
        })
    }

    /// The median coherence of each output channel's stitched FRF over the analysis lines
    /// (`None` without lines).
    pub fn median_coherence(&self) -> Vec<Option<f64>> {
        let lines = self.grid.analysis_lines();
        self.stitched
            .iter()
            .map(|st| finite_median(lines.iter().map(|&k| st.coherence[k]).collect()))
            .collect()
    }

    /// A [`Warning::LowCoherence`] for every output channel whose median coherence is below
    /// [`LOW_COHERENCE`], with the channel's index.
    pub fn low_coherence(&self) -> Vec<(usize, Warning)> {
        self.median_coherence()
            .into_iter()
            .enumerate()
            .filter_map(|(i, g)| {
                g.filter(|&g| g < LOW_COHERENCE).map(|g| {
                    (
                        i,
                        Warning::LowCoherence {
                            median_coherence: g,
                            threshold: LOW_COHERENCE,
                        },
                    )
                })
            })
            .collect()
    }
}

/// Stitching a channel failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("stitching channel `{channel}`: {source}")]
pub struct StitchError {
    /// The output channel.
    pub channel: String,
    /// Why.
    #[source]
    pub source: Error,
}

/// How one run's FRFs are estimated, fed block by block (channel 0 the input, then the outputs).
#[derive(Debug)]
pub enum RunEstimator {
    /// Welch averaging of windowed segments.
    Welch(WelchAccumulator),
    /// Period-locked averaging (or its Welch fallback for a period that is not a whole number
    /// of samples).
    Synchronous(SyncAccumulator),
    /// A periodic run whose period is not known yet: blocks are kept until
    /// [`DETECT_SAMPLES`] input samples have been seen, then the period is detected and the
    /// kept blocks are replayed into the synchronous estimate.
    Detecting(Box<Detecting>),
    /// A sine sweep: the whole record is kept and deconvolved when it ends
    /// ([`sweep_run_frfs`]).
    Sweep(Box<WholeRecord>),
    /// Hammer hits: the whole record is kept and its hits found, checked and averaged when it
    /// ends ([`impact_estimate`]).
    Impact(Box<WholeRecord>),
}

/// The state of a [`RunEstimator::Sweep`] or [`RunEstimator::Impact`]: the record so far,
/// channel 0 the input.
#[derive(Debug)]
pub struct WholeRecord {
    sample_rate_hz: f64,
    /// The band is to be read off the input (an impact run whose manifest gives none).
    band_from_input: bool,
    kept: Vec<Vec<f64>>,
}

impl WholeRecord {
    fn new(sample_rate_hz: f64, band_from_input: bool, n: usize) -> Self {
        WholeRecord {
            sample_rate_hz,
            band_from_input,
            kept: vec![Vec::new(); n + 1],
        }
    }

    fn push(&mut self, block: &[&[f64]]) -> Result<(), Error> {
        if block.len() != self.kept.len() {
            return Err(Error::ChannelCount {
                expected: self.kept.len(),
                got: block.len(),
            });
        }
        for (kept, ch) in self.kept.iter_mut().zip(block) {
            kept.extend_from_slice(ch);
        }
        Ok(())
    }
}

/// The band of an impact run read off its force: the lines of the good hits' mean force power
/// within [`IMPACT_BAND_DB`] of the strongest (DC left out), inside `within`.
fn impact_band(spectra: &CrossSpectra, within: (f64, f64)) -> (f64, f64) {
    let top = spectra.sxx.iter().skip(1).copied().fold(0.0, f64::max);
    let floor = top * 10f64.powf(-IMPACT_BAND_DB / 10.0);
    let lines: Vec<f64> = spectra
        .f_hz
        .iter()
        .zip(&spectra.sxx)
        .skip(1)
        .filter(|(_, p)| **p >= floor)
        .map(|(f, _)| *f)
        .collect();
    let lo = lines.first().copied().unwrap_or(within.0).max(within.0);
    let hi = lines.last().copied().unwrap_or(within.1).min(within.1);
    (lo, hi)
}

/// An impact run without `band_hz` is analysed where its force spectrum lies within this many
/// dB of its strongest line: a hammer's pulse rolls off above a frequency set by its tip.
pub const IMPACT_BAND_DB: f64 = 20.0;

/// The state of a [`RunEstimator::Detecting`].
#[derive(Debug)]
pub struct Detecting {
    config: SyncConfig,
    search: PeriodSearch,
    n_outputs: usize,
    kept: Vec<Vec<f64>>,
}

impl RunEstimator {
    /// Welch averaging with `config`.
    pub fn welch(config: &AnalysisConfig, n_outputs: usize) -> Result<RunEstimator, Error> {
        Ok(RunEstimator::Welch(
            SpectralPlan::new(config)?.accumulator(n_outputs),
        ))
    }

    /// Period-locked averaging at `sample_rate_hz` with the period `period_s` (detected from
    /// the input when `None`), falling back to `welch` for a period that is not a whole number
    /// of samples.
    pub fn periodic(
        period_s: Option<f64>,
        sample_rate_hz: f64,
        welch: AnalysisConfig,
        n_outputs: usize,
    ) -> Result<RunEstimator, Error> {
        let config = SyncConfig {
            period: match period_s {
                Some(p) => PeriodSpec::Seconds(p),
                None => PeriodSpec::Detect(PeriodSearch::default()),
            },
            sample_rate_hz,
            fallback: welch,
            ..SyncConfig::default()
        };
        match config.period {
            PeriodSpec::Detect(search) => Ok(RunEstimator::Detecting(Box::new(Detecting {
                config,
                search,
                n_outputs,
                kept: vec![Vec::new(); n_outputs + 1],
            }))),
            _ => Ok(RunEstimator::Synchronous(SyncAccumulator::new(
                &config, n_outputs,
            )?)),
        }
    }

    /// A sweep at `sample_rate_hz`, deconvolved from the whole record over the band given to
    /// [`RunEstimator::finish_run`].
    pub fn sweep(sample_rate_hz: f64, n_outputs: usize) -> RunEstimator {
        RunEstimator::Sweep(Box::new(WholeRecord::new(sample_rate_hz, false, n_outputs)))
    }

    /// Hammer hits at `sample_rate_hz`, analysed over the band given to
    /// [`RunEstimator::finish_run`] (`band_from_input`: over the part of it the force excites,
    /// [`IMPACT_BAND_DB`]).
    pub fn impact(sample_rate_hz: f64, band_from_input: bool, n_outputs: usize) -> RunEstimator {
        RunEstimator::Impact(Box::new(WholeRecord::new(
            sample_rate_hz,
            band_from_input,
            n_outputs,
        )))
    }

    /// Consumes one block: channel 0 the input, then the outputs, all of one length.
    pub fn push(&mut self, block: &[&[f64]]) -> Result<(), Error> {
        match self {
            RunEstimator::Welch(a) => a.push(block),
            RunEstimator::Synchronous(a) => a.push(block),
            RunEstimator::Sweep(r) | RunEstimator::Impact(r) => r.push(block),
            RunEstimator::Detecting(d) => {
                if block.len() != d.kept.len() {
                    return Err(Error::ChannelCount {
                        expected: d.kept.len(),
                        got: block.len(),
                    });
                }
                let room = DETECT_SAMPLES.saturating_sub(d.kept[0].len());
                let take = block[0].len().min(room);
                for (kept, ch) in d.kept.iter_mut().zip(block) {
                    kept.extend_from_slice(&ch[..take.min(ch.len())]);
                }
                if d.kept[0].len() < DETECT_SAMPLES {
                    return Ok(());
                }
                let mut sync = d.detect()?;
                let rest: Vec<&[f64]> = block.iter().map(|ch| &ch[take.min(ch.len())..]).collect();
                if !rest[0].is_empty() {
                    sync.push(&rest)?;
                }
                *self = RunEstimator::Synchronous(sync);
                Ok(())
            }
        }
    }

    /// Consumes one block as [`RunEstimator::push`] does, taking its vectors: a Welch
    /// estimator keeps them instead of copying them.
    pub fn push_owned(&mut self, block: Vec<Vec<f64>>) -> Result<(), Error> {
        match self {
            RunEstimator::Welch(a) => a.push_owned(block),
            _ => {
                let slices: Vec<&[f64]> = block.iter().map(Vec::as_slice).collect();
                self.push(&slices)
            }
        }
    }

    /// The spectra of everything pushed (a sweep has none: see [`RunEstimator::finish_run`]).
    pub fn finish(self) -> Result<CrossSpectra, Error> {
        match self {
            RunEstimator::Welch(a) => a.finish(),
            RunEstimator::Synchronous(a) => a.finish(),
            RunEstimator::Detecting(mut d) => d.detect()?.finish(),
            RunEstimator::Impact(r) => {
                let ys: Vec<&[f64]> = r.kept[1..].iter().map(Vec::as_slice).collect();
                Ok(impact_estimate(&r.kept[0], &ys, r.sample_rate_hz)?.spectra)
            }
            RunEstimator::Sweep(_) => Err(Error::invalid(
                "estimator",
                "an averaging estimator (a sweep gives FRFs, not spectra)",
                "a sweep",
            )),
        }
    }

    /// The run's FRFs from everything pushed ([`RunFrfs::new`] from the spectra, or the sweep's
    /// deconvolution).
    pub fn finish_run(
        self,
        name: impl Into<String>,
        band_hz: (f64, f64),
        n_samples: u64,
        sample_rate_hz: f64,
        outputs: &[String],
    ) -> Result<RunFrfs, Error> {
        match self {
            RunEstimator::Sweep(r) => {
                let ys: Vec<&[f64]> = r.kept[1..].iter().map(Vec::as_slice).collect();
                Ok(RunFrfs {
                    name: name.into(),
                    band_hz,
                    sample_rate_hz,
                    n_samples,
                    frfs: sweep_run_frfs(&r.kept[0], &ys, r.sample_rate_hz, band_hz)?,
                    excitation: None,
                    distortion: None,
                    sweep: SweepLaw::detect(&r.kept[0], r.sample_rate_hz),
                    hits: Vec::new(),
                    warnings: Vec::new(),
                })
            }
            RunEstimator::Impact(r) => {
                let ys: Vec<&[f64]> = r.kept[1..].iter().map(Vec::as_slice).collect();
                let estimate = impact_estimate(&r.kept[0], &ys, r.sample_rate_hz)?;
                let spectra = estimate.spectra;
                let band = if r.band_from_input {
                    impact_band(&spectra, band_hz)
                } else {
                    band_hz
                };
                let mut run =
                    RunFrfs::new(name, band, sample_rate_hz, n_samples, &spectra, outputs);
                run.frfs.iter_mut().for_each(crate::impact::pool_errors);
                run.hits = estimate.hits;
                Ok(run)
            }
            other => Ok(RunFrfs::new(
                name,
                band_hz,
                sample_rate_hz,
                n_samples,
                &other.finish()?,
                outputs,
            )),
        }
    }
}

impl Detecting {
    /// Detects the period from the kept input and replays the kept blocks.
    fn detect(&mut self) -> Result<SyncAccumulator, Error> {
        let found = detect_period(&self.kept[0], &self.search)?;
        let config = SyncConfig {
            period: PeriodSpec::Samples(found.period_samples),
            ..self.config
        };
        let mut sync = SyncAccumulator::new(&config, self.n_outputs)?;
        let kept = std::mem::take(&mut self.kept);
        let slices: Vec<&[f64]> = kept.iter().map(Vec::as_slice).collect();
        if !slices[0].is_empty() {
            sync.push(&slices)?;
        }
        Ok(sync)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synchronous::{PeriodSpec, SyncConfig, synchronous_estimate};
    use crate::testutil::filter_circular;
    use num_complex::Complex64;
    use std::f64::consts::PI;

    /// A 20 Hz resonance (ζ 0.02).
    fn resonance(f: f64) -> Complex64 {
        let r = f / 20.0;
        Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 0.04 * r)
    }

    /// Four 64-sample periods at 64 Hz of a multisine of the harmonics 1..=`top`, and the
    /// period-locked settings that read them.
    fn four_periods(top: usize) -> (f64, Vec<f64>, SyncConfig) {
        let (fs, p) = (64.0, 64);
        let x: Vec<f64> = (0..4 * p)
            .map(|n| {
                (1..=top)
                    .map(|k| (2.0 * PI * (k * n) as f64 / p as f64 + k as f64).cos())
                    .sum()
            })
            .collect();
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(p as f64),
            sample_rate_hz: fs,
            ..SyncConfig::default()
        };
        (fs, x, cfg)
    }

    #[test]
    fn welch_settings_given_to_a_period_locked_run_are_noted_as_unused() {
        let (fs, p) = (64.0, 64);
        let x: Vec<f64> = (0..4 * p)
            .map(|n| (2.0 * PI * (5 * n) as f64 / p as f64).cos())
            .collect();
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(p as f64),
            sample_rate_hz: fs,
            ..SyncConfig::default()
        };
        let spectra = synchronous_estimate(&cfg, &x, &[&x]).unwrap();
        let outputs = vec!["y".to_string()];
        let mut run = RunFrfs::new("chirp", (1.0, 20.0), fs, 256, &spectra, &outputs);
        run.note_unused_settings(&crate::AnalysisSettings::default());
        assert!(run.warnings.is_empty());
        run.note_unused_settings(&crate::AnalysisSettings {
            segment_samples: Some(1024),
            window: Some(crate::Window::Hann),
            ..Default::default()
        });
        assert_eq!(run.warnings.len(), 1);
        let w = run.warnings[0].to_string();
        assert_eq!(run.warnings[0].code(), "analysis-settings-unused");
        assert!(
            w.contains("segment_samples, window are for Welch") && w.contains("period-locked"),
            "{w}"
        );
    }

    #[test]
    fn runs_left_out_stay_in_the_measurement_but_not_in_its_stitched_frfs() {
        let (fs, x, cfg) = four_periods(19);
        let y = filter_circular(&x, fs, resonance);
        let y2: Vec<f64> = y.iter().map(|v| 2.0 * v).collect();
        let outputs = vec!["y".to_string()];
        let run = |name: &str, y: &[f64]| {
            let spectra = synchronous_estimate(&cfg, &x, &[y]).unwrap();
            RunFrfs::new(name, (1.0, 19.0), fs, 256, &spectra, &outputs)
        };
        let runs = vec![run("low", &y), run("high", &y2)];
        let m = Measurement::stitch_leaving_out(outputs.clone(), runs.clone(), (1.0, 19.0), &[0])
            .unwrap();
        let names: Vec<&str> = m.runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["low", "high"]);
        assert_eq!(m.stitched_runs, vec!["high".to_string()]);
        let k = m.grid.f_hz().iter().position(|&f| f == 5.0).unwrap();
        let truth = 2.0 * resonance(5.0);
        assert!((m.stitched[0].h[k] - truth).norm() < 1e-9 * truth.norm());
        assert_eq!(
            Measurement::stitch(outputs, runs, (1.0, 19.0))
                .unwrap()
                .stitched_runs
                .len(),
            2
        );
    }

    /// The lines of an impact band carry its exponential window's decay rate; the others 0.
    #[test]
    fn each_line_carries_the_window_decay_of_its_band() {
        let (fs, x, cfg) = four_periods(31);
        let y = filter_circular(&x, fs, resonance);
        let outputs = vec!["y".to_string()];
        let spectra = synchronous_estimate(&cfg, &x, &[&y]).unwrap();
        let low = RunFrfs::new("shaker", (1.0, 12.0), fs, 256, &spectra, &outputs);
        let mut high = RunFrfs::new("hammer", (12.0, 30.0), fs, 256, &spectra, &outputs);
        for f in &mut high.frfs {
            f.method = Method::Impact {
                record_samples: 64,
                tau_s: 0.25,
            };
        }
        let m = Measurement::stitch(outputs, vec![low, high], (1.0, 30.0)).unwrap();
        let decay = m.window_decay_per_s();
        assert_eq!(decay.len(), m.grid.f_hz().len());
        for (&f, &d) in m.grid.f_hz().iter().zip(&decay) {
            if f < 11.0 {
                assert_eq!(d, 0.0, "{f} Hz: the shaker band");
            } else if f > 13.0 && f <= 30.0 {
                assert_eq!(d, 4.0, "{f} Hz: the hammer band, σ = 1/τ");
            }
        }
    }

    #[test]
    fn a_sparse_run_is_stitched_at_its_excited_lines_alone() {
        // Odd harmonics 5..=99 of a 1 s period at 256 Hz, every fourth one left out; four
        // periods (the first dropped), noise-free through a linear resonance.
        let (fs, p) = (256.0, 256);
        let lines: Vec<usize> = (5..=99).step_by(2).filter(|k| k % 8 != 7).collect();
        let one: Vec<f64> = (0..p)
            .map(|n| {
                lines
                    .iter()
                    .map(|&k| (2.0 * PI * (k * n) as f64 / p as f64 + 0.3 * k as f64).cos())
                    .sum()
            })
            .collect();
        let x: Vec<f64> = one.iter().copied().cycle().take(4 * p).collect();
        let y = filter_circular(&x, fs, resonance);
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(p as f64),
            sample_rate_hz: fs,
            ..SyncConfig::default()
        };
        let spectra = synchronous_estimate(&cfg, &x, &[&y]).unwrap();
        let band = (5.0, 99.0);
        let outputs = vec!["y".to_string()];
        let run = RunFrfs::new("msine", band, fs, x.len() as u64, &spectra, &outputs);
        assert_eq!(run.lines(), lines);
        // A linear system: the detection lines hold nothing but rounding.
        let d = run.distortion.as_ref().unwrap();
        assert!(
            d.channels[0].levels.iter().all(|l| !l.exceeds_noise),
            "{d:?}"
        );
        assert!(run.warnings.is_empty(), "{:?}", run.warnings);
        let m = Measurement::stitch(outputs, vec![run], band).unwrap();
        let expected: Vec<f64> = lines.iter().map(|&k| k as f64).collect();
        assert_eq!(m.grid.f_hz(), expected.as_slice());
        for (&f, h) in m.grid.f_hz().iter().zip(&m.stitched[0].h) {
            let truth = resonance(f);
            assert!(
                (h - truth).norm() <= 1e-9 * truth.norm(),
                "{f} Hz: {h} vs {truth}"
            );
        }
    }
}
