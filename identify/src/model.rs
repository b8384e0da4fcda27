//! The [`Model`] trait: what every model kind provides, and the FRF computed from it.
//!
//! For each frequency f (Hz), ω = 2πf, the response per unit input is X = Z(ω)⁻¹ r(ω)
//! ([`DynamicSystem`]). Models are evaluated at a complex ω: a signal seen through the
//! exponential window `exp(−σt)` (an impact run's) has the spectrum X(ω − iσ), so the FRF
//! measured through that window is the model's at ω − iσ ([`window_omega`]); every model's
//! Z(ω) is analytic in ω (polynomials, rational functions, trigonometric functions of ω), and a
//! real ω gives the steady state. The FRF of an output is the entry of X at that output's dof: the base
//! transmissibility X/X_g for base input, the receptance X/F for force input. Acceleration ratios
//! equal displacement ratios for base input.
//!
//! The derivative with respect to a parameter p follows from Z X = r:
//! dX/dp = Z⁻¹ (dr/dp − (dZ/dp) X). Models provide dZ/dp and dr/dp where that is cheap
//! ([`Model::dynamic_system_derivative`]); otherwise the derivative is a central difference with
//! a relative step of 1e-6.

use crate::error::{Error, Result};
use crate::mck::{DynamicSystem, Mck};
use crate::params::Parameterized;
use nalgebra::DVector;
use num_complex::Complex64;
use std::f64::consts::PI;

/// An FRF: `frf[output][frequency]`, outputs in [`Model::outputs`] order.
pub type Frf = Vec<Vec<Complex64>>;

/// The two perturbed models and the step of a central difference.
type CentralDifference = (Box<dyn Model>, Box<dyn Model>, f64);

/// A model of any kind: chain, mck, seed model. Models are plain data, shared between the
/// threads that evaluate a fit's lines (hence `Send + Sync`).
pub trait Model: Parameterized + Send + Sync {
    /// Names of the degrees of freedom.
    fn dof_names(&self) -> Vec<String>;

    /// Indices of the output dofs.
    fn outputs(&self) -> Vec<usize>;

    /// The lumped (frequency-independent) representation, used for modes and time simulation.
    /// Frequency-dependent parts (continuous links, violin coupling, sky-hook, shunt) are left out
    /// or replaced by their static equivalent, as each model documents.
    fn mck(&self) -> Result<Mck>;

    /// The complex dynamic stiffness and right-hand side at the complex angular frequency
    /// `omega` (rad/s; real for the steady state, module docs), including every
    /// frequency-dependent part.
    fn dynamic_system(&self, omega: Complex64) -> Result<DynamicSystem>;

    /// dZ/dp and dr/dp at `omega` for parameter `name`, when available analytically.
    /// `Ok(None)` means: use central differences.
    fn dynamic_system_derivative(
        &self,
        omega: Complex64,
        name: &str,
    ) -> Result<Option<DynamicSystem>> {
        let _ = (omega, name);
        Ok(None)
    }

    /// A boxed copy (used for finite differences on trait objects).
    fn clone_model(&self) -> Box<dyn Model>;

    /// Names of the output dofs.
    fn output_names(&self) -> Vec<String> {
        let dofs = self.dof_names();
        self.outputs().iter().map(|&i| dofs[i].clone()).collect()
    }

    /// The FRF of every output at the frequencies `f_hz` (the steady state).
    fn frf(&self, f_hz: &[f64]) -> Result<Frf> {
        self.frf_at(&steady(f_hz))
    }

    /// The FRF of every output at the complex angular frequencies `omega` (module docs).
    fn frf_at(&self, omega: &[Complex64]) -> Result<Frf> {
        let outputs = self.outputs();
        let mut out = vec![Vec::with_capacity(omega.len()); outputs.len()];
        for &w in omega {
            let x = solve(&self.dynamic_system(w)?, hz(w))?;
            for (o, &dof) in outputs.iter().enumerate() {
                out[o].push(x[dof]);
            }
        }
        Ok(out)
    }

    /// dFRF/dp for parameter `name` at the frequencies `f_hz`, same layout as [`Model::frf`].
    fn frf_derivative(&self, f_hz: &[f64], name: &str) -> Result<Frf> {
        self.frf_derivative_at(&steady(f_hz), name)
    }

    /// dFRF/dp for parameter `name` at the complex angular frequencies `omega`.
    fn frf_derivative_at(&self, omega: &[Complex64], name: &str) -> Result<Frf> {
        let outputs = self.outputs();
        let mut out = vec![Vec::with_capacity(omega.len()); outputs.len()];
        let p0 = self.get(name)?;
        let mut numeric: Option<CentralDifference> = None;
        for &omega in omega {
            let f = hz(omega);
            let dx = match self.dynamic_system_derivative(omega, name)? {
                Some(d) => {
                    let sys = self.dynamic_system(omega)?;
                    let lu = sys.z.clone().lu();
                    let x = lu.solve(&sys.rhs).ok_or(Error::Singular { f_hz: f })?;
                    let r = &d.rhs - &d.z * &x;
                    lu.solve(&r).ok_or(Error::Singular { f_hz: f })?
                }
                None => {
                    if numeric.is_none() {
                        let h = if p0 != 0.0 { 1e-6 * p0.abs() } else { 1e-9 };
                        let mut plus = self.clone_model();
                        plus.set(name, p0 + h)?;
                        let mut minus = self.clone_model();
                        minus.set(name, p0 - h)?;
                        numeric = Some((plus, minus, h));
                    }
                    let (plus, minus, h) = numeric.as_ref().expect("set above");
                    let xp = solve(&plus.dynamic_system(omega)?, f)?;
                    let xm = solve(&minus.dynamic_system(omega)?, f)?;
                    (xp - xm) / Complex64::new(2.0 * h, 0.0)
                }
            };
            for (o, &dof) in outputs.iter().enumerate() {
                out[o].push(dx[dof]);
            }
        }
        Ok(out)
    }

    /// Attenuation 20·log₁₀|H| in dB of every output at `f_hz`.
    fn attenuation_db(&self, f_hz: &[f64]) -> Result<Vec<Vec<f64>>> {
        Ok(self
            .frf(f_hz)?
            .into_iter()
            .map(|h| h.into_iter().map(|v| 20.0 * v.norm().log10()).collect())
            .collect())
    }
}

/// The real angular frequencies of the lines `f_hz`: the steady state.
pub fn steady(f_hz: &[f64]) -> Vec<Complex64> {
    f_hz.iter().map(|&f| window_omega(f, 0.0)).collect()
}

/// The complex angular frequency ω − iσ (rad/s) at which a model gives the FRF of the line
/// `f_hz` measured through the exponential window `exp(−σt)` (`sigma` in 1/s; 0 for the steady
/// state). A signal seen through the window has the spectrum X(ω − iσ); when input and output
/// are both windowed (impact runs), the measured FRF is H(ω − iσ), i.e. H(s) at s = iω + σ:
/// each pole moved by −σ. Every model's Z(ω) is analytic in ω, so [`Model::dynamic_system`]
/// takes this complex ω as it takes a real one.
pub fn window_omega(f_hz: f64, sigma: f64) -> Complex64 {
    Complex64::new(2.0 * PI * f_hz, -sigma)
}

/// The frequency (Hz) of a complex angular frequency's line, for messages.
pub(crate) fn hz(omega: Complex64) -> f64 {
    omega.re / (2.0 * PI)
}

/// Solves Z X = r (LU with partial pivoting).
pub(crate) fn solve(sys: &DynamicSystem, f_hz: f64) -> Result<DVector<Complex64>> {
    let x = sys
        .z
        .clone()
        .lu()
        .solve(&sys.rhs)
        .ok_or(Error::Singular { f_hz })?;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(Error::Singular { f_hz });
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mck::{Input, MckModel};
    use crate::testutil::assert_abs_close;
    use nalgebra::{DMatrix, dvector};

    /// A base-excited oscillator of mass `m`, stiffness `k` and damping `b`.
    fn one_dof(m: f64, k: f64, b: f64) -> MckModel {
        let mck = Mck::new(
            vec!["x".into()],
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )
        .unwrap()
        .with_damping(DMatrix::from_element(1, 1, b))
        .unwrap()
        .with_input(Input::base(dvector![k], dvector![b]))
        .unwrap();
        MckModel::new(mck)
    }

    /// 1-DOF base-excited oscillator: H = (k + iωb)/(k − ω²m + iωb).
    #[test]
    fn one_dof_base_excitation_closed_form() {
        let (m, k, b) = (10.0, 1.0e5, 100.0);
        let model = one_dof(m, k, b);
        let f: Vec<f64> = (1..400).map(|i| i as f64 * 0.5).collect();
        let h = model.frf(&f).unwrap();
        for (j, &fi) in f.iter().enumerate() {
            let w = 2.0 * PI * fi;
            let exact = Complex64::new(k, w * b) / Complex64::new(k - w * w * m, w * b);
            let rel = (h[0][j] - exact).norm() / exact.norm();
            assert!(rel < 1e-12, "f = {fi} Hz: relative error {rel:e}");
        }
        let att = model.attenuation_db(&[1000.0]).unwrap();
        let w = 2.0 * PI * 1000.0;
        let exact = Complex64::new(k, w * b) / Complex64::new(k - w * w * m, w * b);
        assert_abs_close(att[0][0], 20.0 * exact.norm().log10(), 1e-9, "dB");
    }

    /// Seen through the window exp(−σt), the 1-DOF FRF is H(s) at s = iω + σ: its pole moves
    /// by −σ (the window's added damping).
    #[test]
    fn a_windowed_line_is_the_model_at_omega_minus_i_sigma() {
        let (m, k, b, sigma) = (10.0, 1.0e5, 20.0, 3.0);
        let model = one_dof(m, k, b);
        let f: Vec<f64> = (1..200).map(|i| i as f64 * 0.5).collect();
        let omega: Vec<Complex64> = f.iter().map(|&f| window_omega(f, sigma)).collect();
        let h = model.frf_at(&omega).unwrap();
        for (j, &fi) in f.iter().enumerate() {
            let s = Complex64::new(sigma, 2.0 * PI * fi);
            let exact = (k + s * b) / (k + s * b + s * s * m);
            let rel = (h[0][j] - exact).norm() / exact.norm();
            assert!(rel < 1e-12, "f = {fi} Hz: relative error {rel:e}");
        }
        assert_eq!(model.frf(&f).unwrap(), model.frf_at(&steady(&f)).unwrap());
    }

    #[test]
    fn mck_scale_derivatives_match_central_differences() {
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let k = DMatrix::from_row_slice(2, 2, &[300.0, -100.0, -100.0, 100.0]);
        let b = DMatrix::from_row_slice(2, 2, &[0.6, -0.2, -0.2, 0.2]);
        let mck = Mck::new(vec!["a".into(), "b".into()], m, k)
            .unwrap()
            .with_damping(b)
            .unwrap()
            .with_input(Input::base(dvector![200.0, 0.0], dvector![0.4, 0.0]))
            .unwrap();
        let model = MckModel::new(mck);
        let f = [0.5, 1.1, 2.3, 5.0];
        for name in ["mass.scale", "damping.scale", "stiffness.scale"] {
            let analytic = model.frf_derivative(&f, name).unwrap();
            let h = 1e-6;
            let p = model
                .with_params(&[(name, 1.0 + h)])
                .unwrap()
                .frf(&f)
                .unwrap();
            let q = model
                .with_params(&[(name, 1.0 - h)])
                .unwrap()
                .frf(&f)
                .unwrap();
            for o in 0..2 {
                for j in 0..f.len() {
                    let fd = (p[o][j] - q[o][j]) / (2.0 * h);
                    let err = (analytic[o][j] - fd).norm() / fd.norm().max(1e-12);
                    assert!(err < 1e-6, "{name} output {o} f {}: rel err {err:e}", f[j]);
                }
            }
        }
    }
}
