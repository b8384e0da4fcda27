//! Damping devices of \[EIB\] (docs/physics.md, "Sky-hook damping", "Electromagnetic shunt damping"): sky-hook force feedback and the electromagnetic
//! shunt damper. Both act in the frequency domain (they enter the FRF, not the lumped
//! [`crate::Mck`]).

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Sky-hook (force feedback) damping on a body.
///
/// The controller is C(s) = gain·(s + ω₀)/((s + ω₁)(s + ω₂)) acting on the body's acceleration
/// s²x₁; its output is subtracted from the base motion seen by the system, so for a single
/// body with open-loop transmissibility G the closed loop is x₁/x₀ = G/(1 + G s² C). In a chain
/// the same law is applied exactly: with Z x = r x₀ the closed loop is
/// (Z + s²C(s)·r e_bᵀ) x = r x₀, which reduces to the formula above for one body.
/// `gain` has units of s (C is in s², s²C is dimensionless). With ω₁ ≪ ω ≪ ω₀ ≈ ω₂ the
/// controller is C ≈ gain/s, so s²C ≈ gain·s: the feedback acts as a damper to the inertial
/// frame (sky-hook) and a positive gain damps the resonance. Outside that band s²C also acts
/// as mass or stiffness, and the closed loop can peak higher than the open loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skyhook {
    /// The body whose acceleration is fed back.
    pub body: String,
    /// Controller gain, s.
    pub gain: f64,
    /// Controller zero ω₀, rad/s.
    pub omega0_rad_s: f64,
    /// First controller pole ω₁, rad/s.
    pub omega1_rad_s: f64,
    /// Second controller pole ω₂, rad/s.
    pub omega2_rad_s: f64,
}

impl Skyhook {
    /// C(iω), at a complex angular frequency ω ([`window_omega`](crate::window_omega)).
    pub fn controller(&self, omega: Complex64) -> Complex64 {
        let s = Complex64::i() * omega;
        self.gain * (s + self.omega0_rad_s) / ((s + self.omega1_rad_s) * (s + self.omega2_rad_s))
    }

    /// The loop term s²C(s) at s = iω.
    pub fn loop_term(&self, omega: Complex64) -> Complex64 {
        -omega * omega * self.controller(omega)
    }

    /// The single-body closed loop G/(1 + G s² C) from the open-loop transmissibility `g_open`.
    pub fn closed_loop(&self, g_open: Complex64, omega: Complex64) -> Complex64 {
        g_open / (1.0 + g_open * self.loop_term(omega))
    }
}

/// Electromagnetic shunt damper: a coil of radius r and N turns in a field B, closed on a
/// shunt of inductance L and resistance R, between a body and the base.
///
/// The transduction constant is T_v = 2πrNB. The coil force is F = −T_v² s/(R + L s)·(x − x_g):
/// a spring k_sys = T_v²/L in series with a damper b_sys = T_v²/R (a Maxwell element), i.e.
/// damping at low frequency and stiffness at high frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShuntDamper {
    /// The body carrying the coil.
    pub body: String,
    /// Coil radius r, m.
    pub coil_radius_m: f64,
    /// Number of turns N.
    pub turns: f64,
    /// Magnetic field B, T.
    pub field_t: f64,
    /// Shunt inductance L, H.
    pub inductance_h: f64,
    /// Shunt resistance R, Ω; `None` means the optimum ([`optimum_resistance`]).
    pub resistance_ohm: Option<f64>,
}

impl ShuntDamper {
    /// T_v = 2πrNB, N/A (= V·s/m).
    pub fn transduction(&self) -> f64 {
        2.0 * PI * self.coil_radius_m * self.turns * self.field_t
    }

    /// k_sys = T_v²/L, N/m.
    pub fn stiffness(&self) -> f64 {
        self.transduction().powi(2) / self.inductance_h
    }

    /// b_sys = T_v²/R, N·s/m.
    pub fn damping(&self, resistance_ohm: f64) -> f64 {
        self.transduction().powi(2) / resistance_ohm
    }

    /// The dynamic stiffness T_v² s/(R + L s) at s = iω, ω complex ([`window_omega`](crate::window_omega)).
    pub fn dynamic_stiffness(&self, omega: Complex64, resistance_ohm: f64) -> Complex64 {
        let s = Complex64::i() * omega;
        self.transduction().powi(2) * s / (resistance_ohm + self.inductance_h * s)
    }
}

/// The shunt resistance that maximises the damping ratio of the mode the shunt acts on.
///
/// `omega_open` is that mode's angular frequency with the coil open (R → ∞: no coil force),
/// `omega_shorted` with the coil shorted (R → 0: the coil is the spring k_sys = T_v²/L).
///
/// Rule: for a mass-spring mode (m, k) with the Maxwell element (k_s = k_sys in series with
/// c = b_sys), the characteristic equation is c·m·s³ + k_s·m·s² + c(k + k_s)s + k·k_s = 0, and
/// only the relaxation time τ = c/k_s = L/R is free. The damping ratio ζ = −σ/|s| of the
/// oscillating root is largest for 1/τ = ω_∞·√(ω_∞/ω₀), with ω₀ = √(k/m), ω_∞ = √((k+k_s)/m),
/// where it reaches ζ_max = (ω_∞ − ω₀)/(2ω₀). Hence R_opt = L·ω_∞·√(ω_∞/ω₀). (For weak coupling
/// this tends to the familiar geometric-mean rule R = L·√(ω₀ω_∞).) The unit tests confirm the
/// rule against a brute-force maximisation of ζ over R.
pub fn optimum_resistance(inductance_h: f64, omega_open: f64, omega_shorted: f64) -> f64 {
    inductance_h * omega_shorted * (omega_shorted / omega_open).sqrt()
}

/// The largest damping ratio the optimum shunt gives: (ω_∞ − ω₀)/(2ω₀).
pub fn optimum_shunt_damping_ratio(omega_open: f64, omega_shorted: f64) -> f64 {
    (omega_shorted - omega_open) / (2.0 * omega_open)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_rel_close;
    use nalgebra::DMatrix;

    /// ζ of the oscillating root of c m s³ + k_s m s² + c(k + k_s) s + k k_s = 0.
    fn zeta_of(m: f64, k: f64, ks: f64, c: f64) -> f64 {
        // Companion matrix of s³ + a2 s² + a1 s + a0.
        let (a2, a1, a0) = (ks / c, (k + ks) / m, k * ks / (c * m));
        let comp = DMatrix::from_row_slice(3, 3, &[-a2, -a1, -a0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        let s = comp
            .complex_eigenvalues()
            .iter()
            .copied()
            .find(|v| v.im > 1e-9)
            .expect("oscillating root");
        -s.re / s.norm()
    }

    #[test]
    fn optimum_resistance_maximises_damping() {
        let shunt = ShuntDamper {
            body: "table".into(),
            coil_radius_m: 0.03,
            turns: 200.0,
            field_t: 0.5,
            inductance_h: 22e-3,
            resistance_ohm: None,
        };
        let tv = shunt.transduction();
        assert_rel_close(tv, 2.0 * PI * 0.03 * 200.0 * 0.5, 1e-15, "T_v");
        let (m, k): (f64, f64) = (50.0, 2.0e4);
        let ks = shunt.stiffness();
        let w0 = (k / m).sqrt();
        let wi = ((k + ks) / m).sqrt();
        let r_opt = optimum_resistance(shunt.inductance_h, w0, wi);
        let z_opt = zeta_of(m, k, ks, shunt.damping(r_opt));
        assert_rel_close(z_opt, optimum_shunt_damping_ratio(w0, wi), 1e-8, "zeta_max");
        for f in [0.9, 0.99, 1.01, 1.1] {
            assert!(
                zeta_of(m, k, ks, shunt.damping(r_opt * f)) < z_opt,
                "R × {f}"
            );
        }
        // Brute force over a wide range of R.
        let best = (0..4000)
            .map(|i| r_opt * 10f64.powf(-1.0 + 2.0 * i as f64 / 3999.0))
            .map(|r| zeta_of(m, k, ks, shunt.damping(r)))
            .fold(0.0, f64::max);
        assert!(best <= z_opt * (1.0 + 1e-9));
        // Maxwell element: T_v² s/(R + Ls) = (k_s c s)/(k_s + c s).
        let w = 7.0;
        let s = Complex64::new(0.0, w);
        let (kk, c) = (ks, shunt.damping(r_opt));
        let maxwell = kk * c * s / (kk + c * s);
        assert!(
            (shunt.dynamic_stiffness(Complex64::from(w), r_opt) - maxwell).norm()
                < 1e-9 * maxwell.norm()
        );
    }

    #[test]
    fn skyhook_closed_loop_formula() {
        let sky = Skyhook {
            body: "x".into(),
            gain: 0.5,
            omega0_rad_s: 1.0,
            omega1_rad_s: 10.0,
            omega2_rad_s: 20.0,
        };
        let w = 3.0;
        let s = Complex64::new(0.0, w);
        let c = 0.5 * (s + 1.0) / ((s + 10.0) * (s + 20.0));
        assert!((sky.controller(Complex64::from(w)) - c).norm() < 1e-15);
        let g = Complex64::new(2.0, -1.0);
        let cl = sky.closed_loop(g, Complex64::from(w));
        assert!((cl - g / (1.0 + g * s * s * c)).norm() < 1e-15);
    }
}
