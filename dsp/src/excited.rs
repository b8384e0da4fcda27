//! Which lines a periodic input excites: the excitation grid of a period-locked run and the
//! detection lines it leaves unexcited.
//!
//! Averaged over whole periods, a periodic input's mean spectrum X̄ holds the excitation at the
//! lines the signal excites and elsewhere only noise (whose power in the mean falls as 1/M over
//! M periods) and what the actuator's own distortion puts there. A line is **excited** when its
//! mean power |X̄|² stands [`EXCITED_OVER_NOISE`] times above the noise of the mean (the median
//! over the lines of the period-to-period variance divided by M) and within
//! [`PERIODIC_BAND_DB`] of the strongest line ([`excited_floor`]; `ident init` finds the band of
//! a periodic input by the same rule).
//!
//! A grid is **sparse** when at least [`SPARSE_FRACTION`] of the lines in the run's band are not
//! excited: a multisine on an odd or a random grid. Its unexcited lines in the band are the
//! **detection lines**, where the output holds only noise and the structure's nonlinear
//! distortion ([`crate::NonlinearDistortion`]); its FRF is estimated at the excited lines alone.
//! A grid with fewer unexcited lines (the edges of a chirp's band) is **full**: every line of
//! the band is used. The grid is **odd** when every excited line is an odd harmonic of the
//! period (line `k` of a period-locked spectrum is harmonic `k`): then the even detection lines
//! show even-order distortion and the odd ones odd-order distortion (Pintelon & Schoukens,
//! *System Identification: a Frequency Domain Approach*, 2nd ed., §3.7 [PS]).

use crate::spectra::CrossSpectra;
use crate::statistics::median;

/// An excited line stands this many times above the noise power of the mean spectrum (the
/// median over the lines of the period-to-period variance over the number of periods): a line
/// of noise alone exceeds it with probability e⁻³⁰.
pub const EXCITED_OVER_NOISE: f64 = 30.0;

/// An excited line lies within this many dB of the strongest line (a measured force also
/// carries the structure's harmonics, 40 dB down on the F-16).
pub const PERIODIC_BAND_DB: f64 = 30.0;

/// A grid with at least this fraction of its band's lines unexcited is sparse.
pub const SPARSE_FRACTION: f64 = 0.05;

/// The power above which a line of a mean spectrum is excited: [`EXCITED_OVER_NOISE`] × `noise`
/// (the noise power of the mean at a line) or [`PERIODIC_BAND_DB`] below `top` (the strongest
/// line's power), whichever is higher.
pub fn excited_floor(top: f64, noise: f64) -> f64 {
    (EXCITED_OVER_NOISE * noise).max(top * 10f64.powf(-PERIODIC_BAND_DB / 10.0))
}

/// The lines of a period-locked run's band, split into excited and detection lines.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExcitationGrid {
    /// The excited lines in the band (indices of the run's spectrum), increasing; for a full
    /// grid every line of the band.
    pub excited: Vec<usize>,
    /// The unexcited lines in the band, increasing; empty for a full grid.
    pub detection: Vec<usize>,
    /// Every excited line is an odd harmonic of the period.
    pub odd: bool,
    /// Lines in the band the input does not excite (also for a full grid, where they are still
    /// used).
    pub n_unexcited: usize,
}

impl ExcitationGrid {
    /// Finds the excited lines of a period-locked estimate over `band_hz`; `None` for a Welch
    /// estimate, fewer than two periods, or a band without lines.
    pub fn of(spectra: &CrossSpectra, band_hz: (f64, f64)) -> Option<ExcitationGrid> {
        if !matches!(spectra.method, crate::Method::Synchronous { .. }) {
            return None;
        }
        let mean = spectra.mean_spectra.as_ref()?.first()?;
        let m = spectra.n_averages;
        if m < 2 {
            return None;
        }
        let band: Vec<usize> = crate::lines_within(&spectra.f_hz, band_hz);
        if band.is_empty() {
            return None;
        }
        let power: Vec<f64> = mean.iter().map(|c| c.norm_sqr()).collect();
        // The variance of the mean at each line from the spread of the periods: S_xx is the
        // mean of |X_m|², so Σ|X_m − X̄|²/(M − 1) = M/(M − 1)·(S_xx − |X̄|²), over M.
        let mut spread: Vec<f64> = (1..power.len())
            .map(|k| ((spectra.sxx[k] - power[k]) / (m as f64 - 1.0)).max(0.0))
            .collect();
        let noise = median(&mut spread);
        let top = power.iter().skip(1).copied().fold(0.0, f64::max);
        let floor = excited_floor(top, noise);
        let (excited, unexcited): (Vec<usize>, Vec<usize>) =
            band.iter().partition(|&&k| power[k] >= floor);
        if excited.is_empty() {
            return None;
        }
        let sparse = unexcited.len() as f64 >= SPARSE_FRACTION * band.len() as f64;
        let odd = excited.iter().all(|k| k % 2 == 1);
        let n_unexcited = unexcited.len();
        Some(if sparse {
            ExcitationGrid {
                excited,
                detection: unexcited,
                odd,
                n_unexcited,
            }
        } else {
            ExcitationGrid {
                excited: band,
                detection: Vec::new(),
                odd,
                n_unexcited,
            }
        })
    }

    /// Whether the band has detection lines (the grid is sparse).
    pub fn is_sparse(&self) -> bool {
        !self.detection.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synchronous::{PeriodSpec, SyncConfig, synchronous_estimate};
    use crate::testutil::random_signal;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;

    /// `periods` periods of `p` samples of a multisine on `lines` (random phases), plus white
    /// noise of standard deviation `noise`.
    fn multisine(p: usize, periods: usize, lines: &[usize], noise: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let phases: Vec<f64> = lines
            .iter()
            .map(|_| 2.0 * PI * rand::Rng::random::<f64>(&mut rng))
            .collect();
        (0..p * periods)
            .map(|n| {
                let t = (n % p) as f64 / p as f64;
                let s: f64 = lines
                    .iter()
                    .zip(&phases)
                    .map(|(&k, ph)| (2.0 * PI * k as f64 * t + ph).cos())
                    .sum();
                let e: f64 = StandardNormal.sample(&mut rng);
                s + noise * e
            })
            .collect()
    }

    fn grid_of(x: &[f64], p: usize, band_hz: (f64, f64)) -> ExcitationGrid {
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(p as f64),
            sample_rate_hz: p as f64,
            ..SyncConfig::default()
        };
        let y = x.to_vec();
        let s = synchronous_estimate(&cfg, x, &[&y]).unwrap();
        ExcitationGrid::of(&s, band_hz).unwrap()
    }

    #[test]
    fn an_odd_multisine_with_skipped_lines_is_a_sparse_odd_grid() {
        // Odd lines 11..=201 with one in four skipped: the excited lines, and the even and
        // skipped odd lines as detection lines. The sample rate equals the period, so line k
        // is at k Hz.
        let p = 1024;
        let odd: Vec<usize> = (11..=201).step_by(2).collect();
        let lines: Vec<usize> = odd
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 4 != 2)
            .map(|(_, &k)| k)
            .collect();
        let x = multisine(p, 4, &lines, 0.01, 1);
        let g = grid_of(&x, p, (11.0, 201.0));
        assert_eq!(g.excited, lines);
        assert!(g.odd && g.is_sparse());
        let expected: Vec<usize> = (11..=201).filter(|k| !lines.contains(k)).collect();
        assert_eq!(g.detection, expected);
    }

    #[test]
    fn a_full_grid_uses_every_line_of_its_band() {
        let p = 512;
        let lines: Vec<usize> = (20..=120).collect();
        let x = multisine(p, 3, &lines, 0.01, 2);
        // The band reaches two lines past the excitation on each side: 4 of 105 lines (under
        // SPARSE_FRACTION) unexcited, which a full grid still uses.
        let g = grid_of(&x, p, (18.0, 122.0));
        assert!(!g.is_sparse() && !g.odd);
        assert_eq!(g.excited, (18..=122).collect::<Vec<_>>());
        assert_eq!(g.n_unexcited, 4);
    }

    #[test]
    fn noise_alone_excites_nothing_and_a_welch_estimate_has_no_grid() {
        let p = 256;
        let x = random_signal(4 * p, 3);
        let cfg = SyncConfig {
            period: PeriodSpec::Samples(p as f64),
            sample_rate_hz: p as f64,
            ..SyncConfig::default()
        };
        let s = synchronous_estimate(&cfg, &x, &[&x]).unwrap();
        // Aperiodic noise: no line of the mean stands 30 times above the noise of the mean,
        // except by a chance of about e^-30 per line.
        assert_eq!(ExcitationGrid::of(&s, (1.0, 100.0)), None);
        let welch = crate::estimate(
            &crate::AnalysisConfig {
                segment_len: 64,
                ..crate::AnalysisConfig::default()
            },
            &x,
            &[&x],
        )
        .unwrap();
        assert_eq!(ExcitationGrid::of(&welch, (0.0, 0.5)), None);
    }
}
