//! A planned excitation band and the noise of the channels that measure it.

use crate::error::{Error, Result};

/// The most samples one planned period may have (2^25: 20 s at 1.6 MHz), so that a manifest's
/// range never sizes an allocation beyond it.
pub const MAX_PERIOD_SAMPLES: usize = 1 << 25;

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
        let n = self.period_s * self.sample_rate_hz;
        if !(n.is_finite() && n <= MAX_PERIOD_SAMPLES as f64) {
            return Err(Error::InvalidValue {
                what: what("period_s × sample_rate_hz"),
                expected: format!(
                    "at most {MAX_PERIOD_SAMPLES} samples per period (narrow the band or the \
                     analysis range)"
                ),
                got: n,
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
