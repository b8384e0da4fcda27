//! Violin-mode coupling into the axial stiffness of a wire (PHYSICS.md §2, "Coupling into the
//! vertical FRFs").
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
    /// The stiffness factor k(ω)/k.
    pub fn factor(&self, omega: f64) -> Complex64 {
        let sum: Complex64 = self
            .modes
            .iter()
            .map(|m| {
                let wn = 2.0 * PI * m.frequency_hz;
                let num = Complex64::new(0.0, 2.0 * m.damping_ratio * wn * omega);
                num / (wn * wn - omega * omega + num)
            })
            .sum();
        1.0 + self.coupling * sum
    }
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
        assert_abs_close((v.factor(0.0) - 1.0).norm(), 0.0, 1e-15, "static");
        // At ωₙ the sum term is exactly 1: factor 1 + ε.
        let at = v.factor(2.0 * PI * 346.5);
        assert_abs_close(at.re, 1.05, 1e-12, "factor at the mode");
        assert!((v.factor(2.0 * PI * 3000.0) - 1.0).norm() < 1e-3);
    }
}
