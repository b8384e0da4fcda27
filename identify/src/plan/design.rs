//! A planned excitation band and the noise of the channels that measure it.

use crate::error::{Error, Result};

/// One band of a planned test: a band-limited periodic chirp ([`dsp::BandLimitedChirp`]) of
/// `periods` periods, the first of which the estimator drops as the transient.
#[derive(Debug, Clone, PartialEq)]
pub struct BandDesign {
    /// The run's name.
    pub name: String,
    /// The excited band, Hz.
    pub band_hz: (f64, f64),
    /// Period, s (rounded to whole samples).
    pub period_s: f64,
    /// Periods recorded, the transient's included (≥ 3: two averaged at least).
    pub periods: usize,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Peak amplitude of the input, in the input channel's SI unit.
    pub amplitude: f64,
    /// Linear or logarithmic chirp.
    pub shape: dsp::ChirpShape,
}

impl BandDesign {
    /// The chirp this band is, as `ident simulate` generates it.
    pub fn chirp(&self) -> dsp::PeriodicChirp {
        dsp::PeriodicChirp {
            f_start_hz: self.band_hz.0,
            f_stop_hz: self.band_hz.1,
            period_s: self.period_s,
            n_periods: 1,
            sample_rate_hz: self.sample_rate_hz,
            amplitude: self.amplitude,
            shape: self.shape,
            whole_samples: true,
            whole_cycles: true,
        }
    }

    /// Samples in one period.
    pub fn period_samples(&self) -> usize {
        (self.period_s * self.sample_rate_hz).round() as usize
    }

    /// The periods averaged: those recorded but the transient's.
    pub fn averaged_periods(&self) -> usize {
        self.periods
            .saturating_sub(dsp::SyncConfig::default().skip_periods)
    }

    /// The time the band takes, s.
    pub fn duration_s(&self) -> f64 {
        self.periods as f64 * self.period_samples() as f64 / self.sample_rate_hz
    }

    /// Checks what the prediction needs: a band 0 ≤ lo < hi ≤ Nyquist, positive period, sample
    /// rate and amplitude, two periods averaged at least.
    pub fn validate(&self) -> Result<()> {
        let what = |field: &str| format!("planned band `{}`: {field}", self.name);
        Error::positive(what("sample_rate_hz"), self.sample_rate_hz)?;
        Error::positive(what("period_s"), self.period_s)?;
        Error::positive(what("amplitude"), self.amplitude)?;
        let (lo, hi) = self.band_hz;
        let nyquist = self.sample_rate_hz / 2.0;
        Error::non_negative(what("band_hz[0]"), lo)?;
        if !(hi.is_finite() && lo < hi && hi <= nyquist) {
            return Err(Error::InvalidValue {
                what: what("band_hz[1]"),
                expected: format!(
                    "above band_hz[0] = {lo} Hz and at most the Nyquist frequency, {nyquist} Hz"
                ),
                got: hi,
            });
        }
        if self.averaged_periods() < 2 {
            return Err(Error::InvalidValue {
                what: what("periods"),
                expected: "at least 3 (the first is the transient; two are averaged)".into(),
                got: self.periods as f64,
            });
        }
        Ok(())
    }
}

/// White noise on each channel, as an amplitude spectral density in the channel's SI unit per
/// √Hz (one-sided): σ² = ASD²·f_s/2 per sample at the sample rate f_s. Every channel has some
/// (a prediction is refused without: a noise-free line has no weight).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelNoise {
    /// The input channel's.
    pub input_asd: f64,
    /// Each output channel's, in the order of the channel maps.
    pub output_asd: Vec<f64>,
}

impl ChannelNoise {
    /// The ASD of white noise of RMS `rms` per sample at `sample_rate_hz`.
    pub fn asd_of_rms(rms: f64, sample_rate_hz: f64) -> f64 {
        rms * (2.0 / sample_rate_hz).sqrt()
    }

    /// The per-sample variance of noise of ASD `asd` at `sample_rate_hz`.
    pub fn variance(asd: f64, sample_rate_hz: f64) -> f64 {
        asd * asd * sample_rate_hz / 2.0
    }

    /// The noise of every channel of a measured period-locked run (density-scaled spectra, as
    /// `ident run` makes them): the median over the run's band of the spread between its
    /// periods ([`dsp::AveragedFrf::input_noise`], `output_noise`), divided by the median of
    /// s²/σ² (χ² with 2(M − 1) degrees of freedom over its own, ≈ (1 − 2/(9k))³ with
    /// k = 2(M − 1), Wilson–Hilferty). The median leaves out the lines where something besides
    /// noise varies between periods (a transient not yet settled, a drifting mode). `None` for a
    /// run without averaged spectra (not period-locked) or without lines in its band.
    pub fn from_run(run: &dsp::RunFrfs) -> Option<ChannelNoise> {
        let first = run.frfs.first()?;
        let lines = dsp::lines_within(&first.f_hz, run.band_hz);
        let k = 2.0 * (first.n_averages as f64 - 1.0);
        if lines.is_empty() || k <= 0.0 {
            return None;
        }
        let chi2_median = (1.0 - 2.0 / (9.0 * k)).powi(3);
        let asd = |v: &[f64]| -> Option<f64> {
            let mut at: Vec<f64> = lines
                .iter()
                .map(|&i| v[i])
                .filter(|x| x.is_finite())
                .collect();
            let m = dsp::median(&mut at);
            m.is_finite().then(|| (m / chi2_median).sqrt())
        };
        let averaged: Vec<&dsp::AveragedFrf> = run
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
}
