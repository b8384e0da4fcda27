//! A planned excitation band: a periodic chirp or multisine.

use crate::error::{Error, Result};

/// The most samples one planned period may have (2^25: 20 s at 1.6 MHz), so that a manifest's
/// range never sizes an allocation beyond it.
pub const MAX_PERIOD_SAMPLES: usize = dsp::MAX_MULTISINE_PERIOD;

/// What drives a planned band.
#[derive(Debug, Clone, PartialEq)]
pub enum BandExcitation {
    /// A band-limited periodic chirp ([`dsp::BandLimitedChirp`]) of this sweep law.
    Chirp(dsp::ChirpShape),
    /// A multisine on every line of the band ([`dsp::Multisine`]), at these relative levels
    /// (1 elsewhere).
    Multisine(Vec<dsp::MultisineLevel>),
}

/// One band of a planned test: a periodic excitation of `periods` periods, the first of which
/// the estimator drops as the transient.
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
    /// The excitation.
    pub excitation: BandExcitation,
}

impl BandDesign {
    /// The chirp of a chirp band, as `ident simulate` generates it (one period).
    pub fn chirp(&self) -> Option<dsp::PeriodicChirp> {
        let BandExcitation::Chirp(shape) = self.excitation else {
            return None;
        };
        Some(dsp::PeriodicChirp {
            f_start_hz: self.band_hz.0,
            f_stop_hz: self.band_hz.1,
            period_s: self.period_s,
            n_periods: 1,
            sample_rate_hz: self.sample_rate_hz,
            amplitude: self.amplitude,
            shape,
            whole_samples: true,
            whole_cycles: true,
        })
    }

    /// The multisine of a multisine band, as `ident simulate` generates it (one period).
    pub fn multisine(&self) -> Option<dsp::Multisine> {
        let BandExcitation::Multisine(levels) = &self.excitation else {
            return None;
        };
        Some(dsp::Multisine {
            band_hz: self.band_hz,
            period_s: self.period_s,
            n_periods: 1,
            sample_rate_hz: self.sample_rate_hz,
            amplitude: self.amplitude,
            levels: levels.clone(),
        })
    }

    /// One period of its drive signal, as `ident simulate` generates it.
    pub fn signal(&self) -> Result<Vec<f64>> {
        let what = || format!("planned band `{}`", self.name);
        let x = match (self.chirp(), self.multisine()) {
            (Some(chirp), _) => dsp::generate(&dsp::BandLimitedChirp { chirp }),
            (_, Some(m)) => dsp::generate(&m),
            (None, None) => unreachable!("a band is a chirp or a multisine"),
        };
        x.map_err(|e| Error::Unsupported {
            part: what(),
            reason: e.to_string(),
        })
    }

    /// The input's one-sided power spectral density at the lines its excitation drives at the
    /// full level, unit²/Hz: A²/(2B) for a chirp of peak A over B Hz; a multisine's from its
    /// line amplitudes a_k, a_k²/(2Δf).
    pub fn psd(&self) -> Result<f64> {
        let Some(m) = self.multisine() else {
            return Ok(self.amplitude * self.amplitude / (2.0 * (self.band_hz.1 - self.band_hz.0)));
        };
        let x = self.signal()?;
        let n = x.len();
        let spectrum = dsp::rfft(&x, n);
        let df = self.sample_rate_hz / n as f64;
        let (sum, count) = m
            .line_levels()
            .iter()
            .zip(&spectrum)
            .filter(|(l, _)| **l == 1.0)
            .fold((0.0, 0usize), |(s, c), (_, x)| {
                let a = 2.0 * x.norm() / n as f64;
                (s + a * a / (2.0 * df), c + 1)
            });
        Ok(if count > 0 { sum / count as f64 } else { 0.0 })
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
