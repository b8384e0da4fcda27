//! The user's analysis choices (a manifest's `[analysis]` table) and the defaults that complete
//! them for a given record: the one place where spectral defaults are chosen.
//!
//! - **Segments.** Without `segment_samples`, Welch segments are [`DEFAULT_SEGMENT`] samples,
//!   halved (to no fewer than [`MIN_DEFAULT_SEGMENT`]) until the record holds at least
//!   [`MIN_SEGMENTS`] half-overlapping segments, so a short record still averages.
//! - **Window, overlap, detrending, averaging.** Hann, 50 %, the mean removed, the mean of the
//!   segment spectra; density scaling.
//! - **Band.** A run's band is its excitation band cut to the Nyquist frequency and to
//!   `frequency_range_hz`; the analysis range is the union of the runs' bands cut to
//!   `frequency_range_hz`.

use crate::config::{AnalysisConfig, Averaging, Detrend, Overlap, Scaling};
use crate::error::Error;
use crate::window::Window;

/// The segment length when the record is long enough, samples.
pub const DEFAULT_SEGMENT: usize = 8192;
/// The shortest default segment, samples.
pub const MIN_DEFAULT_SEGMENT: usize = 256;
/// The fewest half-overlapping Welch segments a default segment length leaves in a record.
pub const MIN_SEGMENTS: usize = 8;

/// The analysis choices of `[analysis]`, each optional (`None`: ident chooses).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct AnalysisSettings {
    /// Samples per Welch segment.
    pub segment_samples: Option<usize>,
    /// Segment overlap fraction in [0, 1).
    pub overlap: Option<f64>,
    /// The window.
    pub window: Option<Window>,
    /// Trend removal per segment.
    pub detrend: Option<Detrend>,
    /// Averaging of the segment spectra.
    pub averaging: Option<Averaging>,
    /// The analysed range `[lo, hi]`, Hz.
    pub frequency_range_hz: Option<[f64; 2]>,
}

impl AnalysisSettings {
    /// The `[analysis]` keys given that only a Welch estimate uses (segments, overlap, window,
    /// detrending, averaging), in that order.
    pub fn welch_keys_given(&self) -> Vec<&'static str> {
        [
            ("segment_samples", self.segment_samples.is_some()),
            ("overlap", self.overlap.is_some()),
            ("window", self.window.is_some()),
            ("detrend", self.detrend.is_some()),
            ("averaging", self.averaging.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// The Welch configuration of a record of `n_samples` (when known) at `sample_rate_hz`,
    /// with the defaults above, validated ([`AnalysisConfig::validate`]).
    pub fn welch_config(
        &self,
        sample_rate_hz: f64,
        n_samples: Option<u64>,
    ) -> Result<AnalysisConfig, Error> {
        let segment_len = match (self.segment_samples, n_samples) {
            (Some(n), _) => n,
            (None, Some(n)) => {
                let mut len = DEFAULT_SEGMENT;
                while len > MIN_DEFAULT_SEGMENT && (n as usize) < MIN_SEGMENTS * len / 2 {
                    len /= 2;
                }
                len
            }
            (None, None) => DEFAULT_SEGMENT,
        };
        let cfg = AnalysisConfig {
            segment_len,
            overlap: Overlap::Fraction(self.overlap.unwrap_or(0.5)),
            window: self.window.unwrap_or(Window::Hann),
            detrend: self.detrend.unwrap_or(Detrend::Constant),
            averaging: self.averaging.unwrap_or(Averaging::Mean),
            scaling: Scaling::Density,
            sample_rate_hz,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The band a run is analysed in: its excitation band (all of `[0, nyquist]` when none is
    /// given) cut to the Nyquist frequency and to `frequency_range_hz`. Empty when `lo >= hi`.
    pub fn run_band(&self, band_hz: Option<[f64; 2]>, nyquist_hz: f64) -> (f64, f64) {
        let [lo, hi] = band_hz.unwrap_or([0.0, nyquist_hz]);
        let (mut lo, mut hi) = (lo, hi.min(nyquist_hz));
        if let Some([a, b]) = self.frequency_range_hz {
            lo = lo.max(a);
            hi = hi.min(b);
        }
        (lo, hi)
    }

    /// The analysis range: the union of the runs' bands, cut to `frequency_range_hz`.
    pub fn analysis_range(&self, bands: impl IntoIterator<Item = (f64, f64)>) -> (f64, f64) {
        let (lo, hi) = bands
            .into_iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            });
        match self.frequency_range_hz {
            Some([a, b]) => (a.max(lo), b.min(hi)),
            None => (lo, hi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_segments_halve_until_the_record_holds_eight() {
        let s = AnalysisSettings::default();
        let len = |n: u64| s.welch_config(1024.0, Some(n)).unwrap().segment_len;
        assert_eq!(len(1 << 20), DEFAULT_SEGMENT);
        // 8 half-overlapping segments of 8192 need 32768 samples.
        assert_eq!(len(32_768), 8192);
        assert_eq!(len(32_767), 4096);
        assert_eq!(len(16_384), 4096);
        assert_eq!(len(1000), MIN_DEFAULT_SEGMENT);
        assert_eq!(
            s.welch_config(1024.0, None).unwrap().segment_len,
            DEFAULT_SEGMENT
        );
        let given = AnalysisSettings {
            segment_samples: Some(512),
            ..Default::default()
        };
        assert_eq!(
            given
                .welch_config(1024.0, Some(1 << 20))
                .unwrap()
                .segment_len,
            512
        );
    }

    #[test]
    fn defaults_are_hann_half_overlap_mean_removed_density() {
        let cfg = AnalysisSettings::default()
            .welch_config(2048.0, Some(1 << 16))
            .unwrap();
        assert_eq!(cfg.window, Window::Hann);
        assert_eq!(cfg.overlap, Overlap::Fraction(0.5));
        assert_eq!(cfg.detrend, Detrend::Constant);
        assert_eq!(cfg.averaging, Averaging::Mean);
        assert_eq!(cfg.scaling, Scaling::Density);
        assert_eq!(cfg.sample_rate_hz, 2048.0);
    }

    #[test]
    fn invalid_settings_are_refused() {
        let bad = AnalysisSettings {
            segment_samples: Some(1),
            ..Default::default()
        };
        assert!(bad.welch_config(1024.0, None).is_err());
    }

    #[test]
    fn bands_are_cut_to_nyquist_and_range() {
        let s = AnalysisSettings {
            frequency_range_hz: Some([10.0, 300.0]),
            ..Default::default()
        };
        assert_eq!(s.run_band(Some([5.0, 400.0]), 512.0), (10.0, 300.0));
        assert_eq!(s.run_band(None, 200.0), (10.0, 200.0));
        let open = AnalysisSettings::default();
        assert_eq!(open.run_band(Some([5.0, 900.0]), 512.0), (5.0, 512.0));
        assert_eq!(
            s.analysis_range([(5.0, 100.0), (80.0, 450.0)]),
            (10.0, 300.0)
        );
        assert_eq!(
            open.analysis_range([(5.0, 100.0), (80.0, 450.0)]),
            (5.0, 450.0)
        );
    }
}
