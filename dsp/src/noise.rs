//! White noise on the channels of a recording, as amplitude spectral densities.

/// White noise on each channel, as a one-sided amplitude spectral density in the channel's unit
/// per √Hz: σ² = ASD²·f_s/2 per sample at the sample rate f_s. Read off a period-locked run
/// ([`crate::RunFrfs::noise`]) or given to plan a test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelNoise {
    /// The input channel's.
    pub input_asd: f64,
    /// Each output channel's, in the order of the run's outputs (a plan's channel maps).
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// σ² = ASD²·f_s/2 both ways.
    #[test]
    fn asd_and_rms_are_inverse() {
        let asd = ChannelNoise::asd_of_rms(0.3, 2048.0);
        assert!((asd - 0.3 * (2.0f64 / 2048.0).sqrt()).abs() < 1e-15);
        assert!((ChannelNoise::variance(asd, 2048.0) - 0.09).abs() < 1e-15);
    }
}
