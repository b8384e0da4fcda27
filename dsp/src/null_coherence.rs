//! Which lines carry information: the coherence that noise alone reaches.
//!
//! With `N` independent averages, the estimated coherence of two uncorrelated signals (true
//! coherence 0) follows Beta(1, N − 1), so P(γ̂² > x) = (1 − x)^(N−1) (Bendat & Piersol, §9.2.3).
//! Over `n_tests` lines (and channels), the threshold that noise exceeds anywhere with
//! probability `false_alarm` is x = 1 − (false_alarm/n_tests)^(1/(N−1)). Below it a line's
//! coherence, and the random error computed from it, say nothing about the system.

use crate::spectra::FrfEstimate;

/// Family-wise probability, per band and channel, that a noise-only line keeps a finite error
/// in the stitching (see [`without_null_coherence`]).
pub const NULL_COHERENCE_FALSE_ALARM: f64 = 0.01;

/// The estimated coherence that noise alone (true coherence 0) exceeds with probability
/// `false_alarm / n_tests`. With one average (or none) every coherence is 1 and nothing can be
/// told apart: the threshold is 1.
pub fn coherence_threshold(n_averages: usize, n_tests: usize, false_alarm: f64) -> f64 {
    if n_averages < 2 {
        return 1.0;
    }
    let p = false_alarm / n_tests.max(1) as f64;
    1.0 - p.powf(1.0 / (n_averages - 1) as f64)
}

/// A band's estimate for stitching, with an infinite random error (no weight) at the lines whose
/// coherence noise alone could give ([`coherence_threshold`] over the band's lines at
/// [`NULL_COHERENCE_FALSE_ALARM`]). At such a line the first-order error formula, fed an
/// estimated coherence that is biased up and scattered by few averages, can claim a small error
/// for a pure-noise value: with 12 averages one noise line in 2000 shows γ̂² > 0.5. One such line
/// with a large weight can dominate a stitched curve and a fit's χ². The band's own estimate is
/// not changed.
pub fn without_null_coherence(frf: &FrfEstimate, band_hz: (f64, f64)) -> FrfEstimate {
    // A sweep's deconvolution has no averages, and a few hammer hits few: their error is
    // measured from their own noise (the residual, the hit-to-hit spread), not from an
    // estimated coherence.
    if matches!(
        frf.method,
        crate::Method::Sweep { .. } | crate::Method::Impact { .. }
    ) {
        return frf.clone();
    }
    let n_lines = frf
        .f_hz
        .iter()
        .filter(|&&f| f >= band_hz.0 && f <= band_hz.1)
        .count();
    let mut out = frf.clone();
    if let Some(limit) = pooled_error_threshold(frf, n_lines, NULL_COHERENCE_FALSE_ALARM) {
        let averaged = out
            .averaged
            .as_mut()
            .expect("a pooled estimate is averaged");
        for (k, e) in averaged.rel_err.iter_mut().enumerate() {
            if !(*e <= limit) {
                *e = f64::INFINITY;
                out.rel_err[k] = f64::INFINITY;
            }
        }
        return out;
    }
    let threshold = coherence_threshold(frf.n_averages, n_lines, NULL_COHERENCE_FALSE_ALARM);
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

/// For a period-locked estimate whose line errors are pooled over neighbouring lines (fewer
/// than [`crate::POOLED_BELOW_AVERAGES`] periods averaged), the largest averaged error a
/// line with a response may have; `None` for any other estimate. The estimated coherence of so
/// few averages tells nothing (with two, every γ̂² below 0.99999 is within reach of noise over a
/// thousand lines), but the pooled noise does: where an output records noise alone, |Ȳ|² is its
/// noise's variance of the mean s²_ny/M times an exponential variable E, so
/// ε² ≈ s²_ny/(2M|Ȳ|²) = 1/(2E), and ε < e₀ with probability exp(−1/(2e₀²)). That is
/// `false_alarm / n_tests` at e₀ = 1/√(2·ln(n_tests/false_alarm)) (0.2 over a thousand lines
/// at 1 %).
pub fn pooled_error_threshold(frf: &FrfEstimate, n_tests: usize, false_alarm: f64) -> Option<f64> {
    frf.averaged.as_ref()?;
    if !matches!(frf.method, crate::Method::Synchronous { .. })
        || frf.n_averages >= crate::spectra::POOLED_BELOW_AVERAGES
    {
        return None;
    }
    let x = (n_tests.max(1) as f64 / false_alarm).ln();
    Some(1.0 / (2.0 * x).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AnalysisConfig;
    use crate::plan::SpectralPlan;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// Two periods averaged: an output that records noise alone loses every line (the
    /// family-wise false alarm is 1 %), one that responds 20 dB above its noise keeps them.
    #[test]
    fn two_periods_are_tested_on_their_pooled_error() {
        use crate::spectra::{AveragedFrf, Method, pooled_tests::moments_of};
        let n = 2000;
        let estimate = |silent: bool| {
            let (x, y, sxx, syy, sxy) = moments_of(2, n, (0.01, 0.05), silent, 11);
            let averaged = AveragedFrf::from_moments(&x, &y, &sxx, &syy, &sxy, 2);
            let f_hz: Vec<f64> = (0..n).map(|k| k as f64).collect();
            let e = FrfEstimate::from_spectra(
                f_hz,
                sxx,
                syy,
                sxy,
                averaged,
                2,
                2.0,
                Method::Synchronous {
                    period_samples: 2 * n,
                },
            );
            let kept = without_null_coherence(&e, (0.0, n as f64));
            kept.averaged
                .unwrap()
                .rel_err
                .iter()
                .filter(|e| e.is_finite())
                .count()
        };
        assert_eq!(estimate(true), 0, "noise alone");
        assert!(
            estimate(false) > n * 99 / 100,
            "a response 20 dB above the noise"
        );
    }

    #[test]
    fn threshold_is_the_beta_quantile() {
        // P(γ̂² > x) = (1 − x)^(N−1): at the threshold it equals false_alarm / n_tests.
        for (n, tests, fa) in [(12, 2000, 0.01), (4, 10, 0.05), (100, 1, 1e-3)] {
            let x = coherence_threshold(n, tests, fa);
            let p = (1.0 - x).powi(n as i32 - 1);
            assert!((p - fa / tests as f64).abs() < 1e-12 * p, "{n} {tests}");
        }
        assert_eq!(coherence_threshold(1, 100, 0.01), 1.0);
        assert_eq!(coherence_threshold(0, 100, 0.01), 1.0);
    }

    /// Over many independent noise pairs the fraction of lines above the per-line threshold is
    /// the false-alarm probability asked for.
    #[test]
    fn noise_exceeds_the_threshold_as_often_as_claimed() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 1 << 16;
        let mut noise =
            || -> Vec<f64> { (0..n).map(|_| StandardNormal.sample(&mut rng)).collect() };
        let (x, y) = (noise(), noise());
        let plan = SpectralPlan::new(&AnalysisConfig {
            segment_len: 512,
            overlap: crate::Overlap::Fraction(0.0),
            sample_rate_hz: 1.0,
            ..AnalysisConfig::default()
        })
        .unwrap();
        let frf = plan.estimate(&x, &[&y]).unwrap().frf(0).unwrap();
        // Per-line probability 0.2 (n_tests = 1): about 20 % of the lines exceed it.
        let t = coherence_threshold(frf.n_averages, 1, 0.2);
        let above = frf.coherence[1..].iter().filter(|&&g| g > t).count() as f64;
        let frac = above / (frf.coherence.len() - 1) as f64;
        // 256 lines: binomial σ = √(0.2·0.8/256) = 0.025; allow 4σ.
        assert!((frac - 0.2).abs() < 0.1, "fraction {frac}");
        // The family-wise masking keeps no pure-noise line with a finite error (most of the time).
        let masked = without_null_coherence(&frf, (0.0, 0.5));
        let finite = masked.rel_err[1..].iter().filter(|e| e.is_finite()).count();
        assert!(finite <= 2, "{finite} noise lines kept a finite error");
    }
}
