//! The modal synthesis: the measured FRFs rebuilt from the measured modes plus residual terms,
//! and how well each output channel agrees with it.
//!
//! The residues of every measured pole (of every band) are fitted again together over the
//! analysis lines, with one upper and one lower residual per output, weighted by `1/σ` of each
//! line (the weights of the pole estimate): the synthesis is
//! `Ĥ_o(ω) = Σ_r [R_or/(iω − λ_r) + R_or*/(iω − λ_r*)] + U_o − L_o/ω²`. Its agreement with the
//! measured `H_o` over the analysis lines is stated as modal-analysis suites state it
//! (Simcenter Testlab's PolyMAX, for one):
//! - **error** `Σ|H − Ĥ|² / Σ|H|²`, 0 for a perfect synthesis;
//! - **correlation** `|Σ H·conj(Ĥ)|² / (Σ|H|² · Σ|Ĥ|²)`, 1 for a perfect one.
//!
//! A mode the selection missed shows as a peak of the measured curve that the synthesis lacks
//! and raises the error of the channels that see it.

use num_complex::Complex64;

use crate::poles::{PhysicalPole, fit_residues};

/// The modal synthesis of every output channel at the analysis lines.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalSynthesis {
    /// The lines, Hz.
    pub f_hz: Vec<f64>,
    /// One entry per output channel, in the measurement's order.
    pub channels: Vec<ChannelSynthesis>,
}

/// The synthesis of one output channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSynthesis {
    /// The output channel.
    pub channel: String,
    /// `Ĥ` at each line, in the measured FRF's units.
    pub h: Vec<Complex64>,
    /// `Σ|H − Ĥ|² / Σ|H|²`.
    pub error: f64,
    /// `|Σ H·conj(Ĥ)|² / (Σ|H|² · Σ|Ĥ|²)`.
    pub correlation: f64,
}

/// The synthesis of the FRFs `h` (one per name of `outputs`, at `f_hz`, weighted by `w`) from
/// `poles`; `None` without a pole, or when the residues cannot be fitted.
pub(crate) fn synthesize(
    outputs: &[String],
    f_hz: &[f64],
    h: &[Vec<Complex64>],
    w: &[Vec<f64>],
    poles: &[PhysicalPole],
) -> Option<ModalSynthesis> {
    if poles.is_empty() || f_hz.is_empty() {
        return None;
    }
    let lambdas: Vec<Complex64> = poles.iter().map(|p| p.lambda).collect();
    let hs: Vec<&[Complex64]> = h.iter().map(Vec::as_slice).collect();
    let ws: Vec<&[f64]> = w.iter().map(Vec::as_slice).collect();
    let fit = fit_residues(f_hz, &hs, Some(&ws), None, &lambdas, true, true).ok()?;
    let rebuilt = fit.synthesize(&lambdas, f_hz);
    let channels = outputs
        .iter()
        .zip(h.iter().zip(rebuilt))
        .map(|(channel, (measured, synthesized))| {
            let (error, correlation) = agreement(measured, &synthesized);
            ChannelSynthesis {
                channel: channel.clone(),
                h: synthesized,
                error,
                correlation,
            }
        })
        .collect();
    Some(ModalSynthesis {
        f_hz: f_hz.to_vec(),
        channels,
    })
}

/// The error `Σ|H − Ĥ|² / Σ|H|²` and the correlation `|Σ H·conj(Ĥ)|² / (Σ|H|² · Σ|Ĥ|²)` of a
/// synthesis `s` of `h` (NaN when either is zero throughout).
pub fn agreement(h: &[Complex64], s: &[Complex64]) -> (f64, f64) {
    let hh: f64 = h.iter().map(|z| z.norm_sqr()).sum();
    let ss: f64 = s.iter().map(|z| z.norm_sqr()).sum();
    let diff: f64 = h.iter().zip(s).map(|(a, b)| (a - b).norm_sqr()).sum();
    let cross: Complex64 = h.iter().zip(s).map(|(a, b)| a * b.conj()).sum();
    let ratio = |num: f64, den: f64| if den > 0.0 { num / den } else { f64::NAN };
    (ratio(diff, hh), ratio(cross.norm_sqr(), hh * ss))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poles::pole_from_f_zeta;

    #[test]
    fn agreement_is_zero_error_and_unit_correlation_for_a_perfect_synthesis() {
        let h: Vec<Complex64> = (0..50)
            .map(|k| Complex64::new((k as f64 * 0.3).sin(), (k as f64 * 0.2).cos()))
            .collect();
        let (e, c) = agreement(&h, &h);
        assert_eq!(e, 0.0);
        assert!((c - 1.0).abs() < 1e-15, "{c}");
        // Half the amplitude: the error is |1 − 0.5|² = 0.25, the shape (correlation) perfect.
        let half: Vec<Complex64> = h.iter().map(|z| z * 0.5).collect();
        let (e, c) = agreement(&h, &half);
        assert!((e - 0.25).abs() < 1e-15, "{e}");
        assert!((c - 1.0).abs() < 1e-15, "{c}");
        // Orthogonal in phase (×i): correlation |Σ H·conj(iH)|²/(Σ|H|²)² = 1 still, error 2.
        let turned: Vec<Complex64> = h.iter().map(|z| z * Complex64::i()).collect();
        assert!((agreement(&h, &turned).0 - 2.0).abs() < 1e-14);
        let (e, c) = agreement(&h, &vec![Complex64::new(0.0, 0.0); 50]);
        assert_eq!(e, 1.0);
        assert!(c.is_nan());
    }

    #[test]
    fn a_missing_mode_shows_in_the_error_of_the_channel_that_sees_it() {
        // Two modes; the second is seen by output "b" only.
        let f: Vec<f64> = (0..600).map(|k| 2.0 + 0.05 * k as f64).collect();
        let (l1, l2) = (pole_from_f_zeta(8.0, 0.01), pole_from_f_zeta(21.0, 0.01));
        let term = |l: Complex64, r: Complex64, fk: f64| {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * fk);
            r / (s - l) + r.conj() / (s - l.conj())
        };
        let r = Complex64::new(0.0, -50.0);
        let a: Vec<Complex64> = f.iter().map(|&x| term(l1, r, x)).collect();
        let b: Vec<Complex64> = f
            .iter()
            .map(|&x| term(l1, r, x) + term(l2, r * 2.0, x))
            .collect();
        let w = vec![vec![1.0; f.len()]; 2];
        let outputs = ["a".to_string(), "b".to_string()];
        let pole = |lambda: Complex64| PhysicalPole {
            f_hz: lambda.im / (2.0 * std::f64::consts::PI),
            zeta: 0.01,
            f_std: None,
            zeta_std: None,
            lambda,
            stable_orders: 10,
            stable_fraction: 0.5,
            residues: Vec::new(),
        };
        let h = [a, b];
        let both = synthesize(&outputs, &f, &h, &w, &[pole(l1), pole(l2)]).unwrap();
        for c in &both.channels {
            assert!(
                c.error < 1e-12 && (c.correlation - 1.0).abs() < 1e-12,
                "{c:?}"
            );
        }
        let one = synthesize(&outputs, &f, &h, &w, &[pole(l1)]).unwrap();
        assert!(one.channels[0].error < 1e-12, "{:?}", one.channels[0].error);
        assert!(one.channels[1].error > 0.1, "{:?}", one.channels[1].error);
        assert!(synthesize(&outputs, &f, &h, &w, &[]).is_none());
    }
}
