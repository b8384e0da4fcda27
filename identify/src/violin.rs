//! Violin-mode coupling into the axial stiffness of a wire (docs/physics.md, "Strings and violin
//! modes": the coupling into the vertical FRFs).
//!
//! k(ω) = k·(1 + ε·Σₙ 2iζₙωₙω / (ωₙ² − ω² + 2iζₙωₙω)): a narrow-band disturbance at each violin
//! frequency ωₙ with coupling ε and damping ζₙ. The factor is 1 at ω = 0, so the static stiffness
//! is unchanged; it tends to 1 again far above each ωₙ.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// One violin mode of a wire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViolinMode {
    /// Frequency fₙ, Hz.
    pub frequency_hz: f64,
    /// Damping ratio ζₙ.
    pub damping_ratio: f64,
}

/// The violin modes of one wire and their coupling ε into its axial stiffness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViolinCoupling {
    /// Coupling ε (dimensionless).
    pub coupling: f64,
    /// The modes, order 1 first.
    pub modes: Vec<ViolinMode>,
}

impl ViolinCoupling {
    /// The stiffness factor k(ω)/k, at a complex angular frequency ω ([`window_omega`](crate::window_omega)).
    pub fn factor(&self, omega: Complex64) -> Complex64 {
        let sum: Complex64 = self
            .modes
            .iter()
            .map(|m| {
                let wn = 2.0 * PI * m.frequency_hz;
                let num = Complex64::i() * ((2.0 * m.damping_ratio * wn) * omega);
                num / (wn * wn - omega * omega + num)
            })
            .sum();
        1.0 + self.coupling * sum
    }

    /// d(k(ω)/k)/dp for one of the coupling's parameters, analytic.
    ///
    /// With tₙ = Nₙ/Dₙ, Nₙ = 2iζₙωₙω and Dₙ = ωₙ² − ω² + Nₙ:
    /// ∂/∂ε = Σₙ tₙ, ε·∂tₙ/∂ζₙ = ε·2iωₙω(ωₙ² − ω²)/Dₙ², and
    /// ε·∂tₙ/∂fₙ = ε·2π·2iζₙω(−ωₙ² − ω²)/Dₙ².
    pub fn factor_derivative(&self, omega: Complex64, wrt: ViolinParam) -> Complex64 {
        let i = Complex64::i();
        let parts = |m: &ViolinMode| {
            let wn = 2.0 * PI * m.frequency_hz;
            let z = m.damping_ratio;
            (
                wn,
                z,
                wn * wn - omega * omega + i * ((2.0 * z * wn) * omega),
            )
        };
        match wrt {
            ViolinParam::Coupling => self
                .modes
                .iter()
                .map(|m| {
                    let (wn, z, d) = parts(m);
                    i * ((2.0 * z * wn) * omega) / d
                })
                .sum(),
            ViolinParam::Frequency(n) => {
                let (wn, z, d) = parts(&self.modes[n]);
                let dt = i * (-2.0 * z * omega * (wn * wn + omega * omega)) / (d * d);
                self.coupling * 2.0 * PI * dt
            }
            ViolinParam::Damping(n) => {
                let (wn, _, d) = parts(&self.modes[n]);
                let dt = i * (2.0 * wn * omega * (wn * wn - omega * omega)) / (d * d);
                self.coupling * dt
            }
        }
    }
}

/// One parameter of a [`ViolinCoupling`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViolinParam {
    /// The coupling ε.
    Coupling,
    /// Frequency fₙ of mode n (0-based position in `modes`), Hz.
    Frequency(usize),
    /// Damping ratio ζₙ of mode n (0-based position in `modes`).
    Damping(usize),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_abs_close;

    #[test]
    fn factor_is_static_neutral_and_peaks_at_the_mode() {
        let v = ViolinCoupling {
            coupling: 0.05,
            modes: vec![ViolinMode {
                frequency_hz: 346.5,
                damping_ratio: 1e-3,
            }],
        };
        assert_abs_close(
            (v.factor(Complex64::from(0.0)) - 1.0).norm(),
            0.0,
            1e-15,
            "static",
        );
        // At ωₙ the sum term is exactly 1: factor 1 + ε.
        let at = v.factor(Complex64::from(2.0 * PI * 346.5));
        assert_abs_close(at.re, 1.05, 1e-12, "factor at the mode");
        assert!((v.factor(Complex64::from(2.0 * PI * 3000.0)) - 1.0).norm() < 1e-3);
    }

    /// The analytic derivatives against central differences, on the peak and off it.
    #[test]
    fn factor_derivative_matches_central_differences() {
        let v = ViolinCoupling {
            coupling: 0.03,
            modes: vec![
                ViolinMode {
                    frequency_hz: 346.5,
                    damping_ratio: 1.5e-3,
                },
                ViolinMode {
                    frequency_hz: 693.0,
                    damping_ratio: 2e-3,
                },
            ],
        };
        type Field = fn(&mut ViolinCoupling) -> &mut f64;
        let cases: [(ViolinParam, Field); 5] = [
            (ViolinParam::Coupling, |v| &mut v.coupling),
            (ViolinParam::Frequency(0), |v| &mut v.modes[0].frequency_hz),
            (ViolinParam::Frequency(1), |v| &mut v.modes[1].frequency_hz),
            (ViolinParam::Damping(0), |v| &mut v.modes[0].damping_ratio),
            (ViolinParam::Damping(1), |v| &mut v.modes[1].damping_ratio),
        ];
        // Steps: ε enters linearly (any step is exact); fₙ and ζₙ move a peak of half-width
        // ζₙfₙ, so steps of 1e-4 of that scale leave a truncation error of ~1e-8. Errors are
        // relative to the largest derivative over the lines, as the roundoff is absolute.
        let lines = [10.0, 346.0, 346.5, 347.2, 692.0, 2000.0];
        for (wrt, field) in cases {
            let p0 = *field(&mut v.clone());
            let h = match wrt {
                ViolinParam::Coupling => 0.1 * p0,
                ViolinParam::Frequency(n) => 1e-4 * v.modes[n].damping_ratio * p0,
                ViolinParam::Damping(_) => 1e-4 * p0,
            };
            let (mut plus, mut minus) = (v.clone(), v.clone());
            *field(&mut plus) = p0 + h;
            *field(&mut minus) = p0 - h;
            // At the steady state and seen through an exponential window (σ = 2/s).
            for sigma in [0.0, 2.0] {
                let omegas = lines.map(|f| crate::model::window_omega(f, sigma));
                let numeric = omegas.map(|w| (plus.factor(w) - minus.factor(w)) / (2.0 * h));
                let scale = numeric.iter().map(|d| d.norm()).fold(0.0, f64::max);
                for (k, &w) in omegas.iter().enumerate() {
                    let analytic = v.factor_derivative(w, wrt);
                    assert_abs_close(
                        (analytic - numeric[k]).norm() / scale,
                        0.0,
                        1e-7,
                        &format!("{wrt:?} at {} Hz, σ = {sigma}", lines[k]),
                    );
                }
            }
        }
    }
}
