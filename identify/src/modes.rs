//! Modal analysis of an [`Mck`] (docs/physics.md, "Chains under base excitation").
//!
//! - **Undamped modes** solve K φ = λ M φ: with M = L Lᵀ (Cholesky), the symmetric matrix
//!   L⁻¹ K L⁻ᵀ is diagonalised, f = √λ / 2π, and the shapes φ = L⁻ᵀ y are mass-normalised
//!   (φᵀ M φ = 1). Eigenvalues with |λ| ≤ 1e-9·max|λ| are rigid-body modes, reported with
//!   f_hz = 0. A clearly negative λ (an unstable system, e.g. a too-soft inverted pendulum) gives
//!   f_hz = 0, eigenvalue s = +√(−λ) and zeta = −1.
//! - **Damped modes** come from the 2n-state matrix A = [[−M⁻¹B, −M⁻¹K], [I, 0]] (with K
//!   replaced by K + iK_loss when there is hysteretic damping), eigen-decomposed with faer.
//!   For each eigenvalue s = σ + iω_d: f = |ω_d| / 2π and ζ = −σ / |s|, the convention of
//!   \[NASA\]'s scripts. One mode is reported per conjugate pair (the one with ω_d > 0). Real
//!   eigenvalues (rigid-body or overdamped motion) are paired by magnitude; each pair (s₁, s₂)
//!   gives one mode with f_hz = 0 and ζ = −(s₁ + s₂)/(2√(s₁s₂)) (0 for a rigid-body pair), and its
//!   eigenvalue is the slower root. Shapes are the displacement half of the eigenvector, scaled so
//!   that the largest component is 1.
//!
//! Modes are sorted by frequency (rigid-body and overdamped modes first).

use crate::error::{Error, Result};
use crate::mck::Mck;
use crate::model::Model;
use faer::Mat;
use nalgebra::{DMatrix, SymmetricEigen};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// One mode of vibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural (damped: |ω_d|/2π) frequency in Hz; 0 for rigid-body and non-oscillating modes.
    pub f_hz: f64,
    /// Damping ratio ζ = −σ/|s| (0 for undamped modes).
    pub zeta: f64,
    /// The eigenvalue s = σ + iω_d in rad/s (undamped: i·√λ).
    pub eigenvalue: Complex64,
    /// The mode shape over the dofs (undamped: real and mass-normalised).
    pub shape: Vec<Complex64>,
}

impl Mode {
    /// The real part of the mode shape scaled so that its largest component (by modulus) is 1;
    /// zeros for a zero shape.
    pub fn unit_peak_shape(&self) -> Vec<f64> {
        let peak = self
            .shape
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .unwrap_or_default();
        if peak.norm() > 0.0 {
            self.shape.iter().map(|c| (c / peak).re).collect()
        } else {
            vec![0.0; self.shape.len()]
        }
    }
}

/// Undamped modes from eig(K, M), sorted by frequency.
pub fn undamped_modes(mck: &Mck) -> Result<Vec<Mode>> {
    let n = mck.n();
    let m = symmetrize(&mck.m);
    let k = symmetrize(&mck.k);
    let chol = m.cholesky().ok_or_else(|| Error::MassNotPositiveDefinite {
        reason: "Cholesky factorisation failed".into(),
    })?;
    let l = chol.l();
    let y = l
        .solve_lower_triangular(&k)
        .ok_or_else(|| Error::MassNotPositiveDefinite {
            reason: "singular Cholesky factor".into(),
        })?;
    let a =
        l.solve_lower_triangular(&y.transpose())
            .ok_or_else(|| Error::MassNotPositiveDefinite {
                reason: "singular Cholesky factor".into(),
            })?;
    let eig = SymmetricEigen::new(symmetrize(&a));
    let phi = l
        .transpose()
        .solve_upper_triangular(&eig.eigenvectors)
        .ok_or_else(|| Error::MassNotPositiveDefinite {
            reason: "singular Cholesky factor".into(),
        })?;
    let scale = eig.eigenvalues.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut modes: Vec<Mode> = (0..n)
        .map(|j| {
            let lam = eig.eigenvalues[j];
            let (f_hz, zeta, s) = if lam.abs() <= 1e-9 * scale {
                (0.0, 0.0, Complex64::new(0.0, 0.0))
            } else if lam > 0.0 {
                (
                    lam.sqrt() / (2.0 * PI),
                    0.0,
                    Complex64::new(0.0, lam.sqrt()),
                )
            } else {
                (0.0, -1.0, Complex64::new((-lam).sqrt(), 0.0))
            };
            Mode {
                f_hz,
                zeta,
                eigenvalue: s,
                shape: phi
                    .column(j)
                    .iter()
                    .map(|&v| Complex64::new(v, 0.0))
                    .collect(),
            }
        })
        .collect();
    sort_modes(&mut modes);
    Ok(modes)
}

/// Damped modes from the 2n-state matrix, sorted by frequency.
pub fn damped_modes(mck: &Mck) -> Result<Vec<Mode>> {
    let n = mck.n();
    let chol = symmetrize(&mck.m)
        .cholesky()
        .ok_or_else(|| Error::MassNotPositiveDefinite {
            reason: "Cholesky factorisation failed".into(),
        })?;
    let minv_b = chol.solve(&mck.b);
    let minv_k = chol.solve(&mck.k);
    let minv_l = mck.k_loss.as_ref().map(|l| chol.solve(l));
    let a = Mat::<Complex64>::from_fn(2 * n, 2 * n, |r, c| {
        if r < n {
            if c < n {
                Complex64::new(-minv_b[(r, c)], 0.0)
            } else {
                let loss = minv_l.as_ref().map_or(0.0, |l| l[(r, c - n)]);
                Complex64::new(-minv_k[(r, c - n)], -loss)
            }
        } else if c == r - n {
            Complex64::new(1.0, 0.0)
        } else {
            Complex64::new(0.0, 0.0)
        }
    });
    let eig = a.eigen().map_err(|e| Error::Eigen {
        reason: format!("{e:?}"),
    })?;
    let s = eig.S().column_vector();
    let u = eig.U();
    let vals: Vec<Complex64> = (0..2 * n).map(|i| s[i]).collect();
    let scale = vals.iter().fold(0.0f64, |a, v| a.max(v.norm()));
    let tol = 1e-6 * scale;
    let shape_of = |j: usize| -> Vec<Complex64> {
        let x: Vec<Complex64> = (n..2 * n).map(|r| u[(r, j)]).collect();
        let big = x
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .unwrap_or(Complex64::new(1.0, 0.0));
        if big.norm() > 0.0 {
            x.iter().map(|v| v / big).collect()
        } else {
            x
        }
    };
    let mut modes = Vec::with_capacity(n);
    let mut real = Vec::new();
    for (j, &v) in vals.iter().enumerate() {
        if v.im > tol {
            modes.push(Mode {
                f_hz: v.im / (2.0 * PI),
                zeta: -v.re / v.norm(),
                eigenvalue: v,
                shape: shape_of(j),
            });
        } else if v.im.abs() <= tol {
            real.push(j);
        }
    }
    real.sort_by(|&a, &b| vals[a].norm().total_cmp(&vals[b].norm()));
    for pair in real.chunks(2) {
        let s1 = vals[pair[0]].re;
        let s2 = pair.get(1).map_or(s1, |&j| vals[j].re);
        let zeta = if s1.abs() <= tol || s2.abs() <= tol {
            0.0
        } else {
            let p = s1 * s2;
            if p > 0.0 {
                -(s1 + s2) / (2.0 * p.sqrt())
            } else {
                -1.0
            }
        };
        let s = if s1.abs() <= tol { 0.0 } else { s1 };
        modes.push(Mode {
            f_hz: 0.0,
            zeta,
            eigenvalue: Complex64::new(s, 0.0),
            shape: shape_of(pair[0]),
        });
    }
    sort_modes(&mut modes);
    Ok(modes)
}

/// One point of a root locus: the damped modes at one value of the swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocusPoint {
    /// The parameter value.
    pub value: f64,
    /// The damped modes of the model's [`Model::mck`] at that value.
    pub modes: Vec<Mode>,
}

/// The damped mode `(f_hz, ζ)` of the lumped representation `mck` of `model`, moved to the
/// nearest pole of the model's full dynamic stiffness (with the frequency-dependent parts the
/// lumped one leaves out, such as violin coupling): the root of det Z(ω) at ω = −iλ (λ the
/// lumped pole, `Z(ω) = −ω²M + iωB + K + …`, so that λ = iω), by Newton's method from there,
/// with each row of Z scaled by its size at the start. The mode is returned unchanged where the
/// full system equals the lumped one at the lumped pole (to 1e-12), and where Newton does not
/// settle within 5 % of |λ| of it (no pole of the full system follows the lumped one).
pub fn full_system_mode(model: &dyn Model, mck: &Mck, f_hz: f64, zeta: f64) -> Result<(f64, f64)> {
    let i = Complex64::i();
    let lambda = crate::poles::pole_from_f_zeta(f_hz, zeta);
    let omega0 = -i * lambda;
    let size = |z: &DMatrix<Complex64>| z.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let lumped = mck.dynamic_system(omega0).z;
    let full = model.dynamic_system(omega0)?.z;
    // Z at its pole is near zero: the parts' size is that of K and ω²M.
    let real = |m: &DMatrix<f64>| m.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let parts = real(&mck.k) + omega0.norm_sqr() * real(&mck.m);
    if size(&(&full - &lumped)) <= 1e-12 * parts {
        return Ok((f_hz, zeta));
    }
    let row_scale: Vec<f64> = (0..full.nrows())
        .map(|r| {
            1.0 / full
                .row(r)
                .iter()
                .map(|v| v.norm())
                .fold(f64::MIN_POSITIVE, f64::max)
        })
        .collect();
    let det = |omega: Complex64| -> Option<Complex64> {
        let mut z = model.dynamic_system(omega).ok()?.z;
        for (r, &s) in row_scale.iter().enumerate() {
            z.row_mut(r).iter_mut().for_each(|v| *v *= s);
        }
        Some(z.lu().determinant())
    };
    match crate::roots::newton_complex(det, omega0, 1e-13) {
        Some(omega) if (omega - omega0).norm() <= 0.05 * omega0.norm() => {
            Ok(crate::poles::pole_f_zeta(i * omega))
        }
        _ => Ok((f_hz, zeta)),
    }
}

/// The damped modes of `model` as parameter `name` takes each of `values` (root locus as data).
pub fn root_locus(model: &dyn Model, name: &str, values: &[f64]) -> Result<Vec<LocusPoint>> {
    let mut m = model.clone_model();
    values
        .iter()
        .map(|&value| {
            m.set(name, value)?;
            Ok(LocusPoint {
                value,
                modes: damped_modes(&m.mck()?)?,
            })
        })
        .collect()
}

fn symmetrize(a: &DMatrix<f64>) -> DMatrix<f64> {
    (a + a.transpose()) * 0.5
}

fn sort_modes(modes: &mut [Mode]) {
    modes.sort_by(|a, b| {
        a.f_hz
            .total_cmp(&b.f_hz)
            .then(a.eigenvalue.norm().total_cmp(&b.eigenvalue.norm()))
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mck::MckModel;
    use crate::testutil::{assert_abs_close, assert_rel_close};

    fn two_mass(m1: f64, m2: f64, k1: f64, k2: f64) -> Mck {
        let m = DMatrix::from_row_slice(2, 2, &[m1, 0.0, 0.0, m2]);
        let k = DMatrix::from_row_slice(2, 2, &[k1 + k2, -k2, -k2, k2]);
        Mck::new(vec!["x1".into(), "x2".into()], m, k).unwrap()
    }

    /// Hand-solved 2×2: m1 = m2 = 1, k1 = k2 = 1 gives λ = (3 ∓ √5)/2.
    /// A disk on one wire with one violin order: the full system's pole is a root of
    /// (m s² + c s + k)(s² + 2ζ₁ω₁ s + ω₁²) + 2kεζ₁ω₁ s = 0 (Z = −ω²m + iωc + k·v(ω), s = iω),
    /// found here as an eigenvalue of the quartic's companion matrix; the violin loss raises ζ.
    #[test]
    fn full_system_mode_is_the_root_of_the_characteristic_polynomial() {
        use crate::chain::ChainModel;
        use crate::params::Parameterized;
        let def = crate::testutil::grail_disk_on_wire();
        let (eps, zeta_v) = (0.05, 0.002);
        let chain = ChainModel::new(def)
            .unwrap()
            .with_predicted_violin(1, eps, zeta_v)
            .unwrap();
        let mck = chain.mck().unwrap();
        let lumped = damped_modes(&mck).unwrap()[0].clone();
        let (f, zeta) = full_system_mode(&chain, &mck, lumped.f_hz, lumped.zeta).unwrap();
        let (m, c, k) = (mck.m[(0, 0)], mck.b[(0, 0)], mck.k[(0, 0)]);
        let w1 = 2.0 * PI * chain.get("violin.wire1.1.frequency").unwrap();
        // Monic quartic s⁴ + a₃s³ + a₂s² + a₁s + a₀, from the product and the coupling term.
        let (b1, b0) = (2.0 * zeta_v * w1, w1 * w1);
        let a = [
            k * b0 / m,
            (c * b0 + k * b1 + k * eps * b1) / m,
            (m * b0 + c * b1 + k) / m,
            (m * b1 + c) / m,
        ];
        let mut companion = DMatrix::<f64>::zeros(4, 4);
        for r in 1..4 {
            companion[(r, r - 1)] = 1.0;
        }
        for (r, &ar) in a.iter().enumerate() {
            companion[(r, 3)] = -ar;
        }
        let lambda0 = crate::poles::pole_from_f_zeta(lumped.f_hz, lumped.zeta);
        let root = companion
            .complex_eigenvalues()
            .iter()
            .copied()
            .min_by(|x, y| (x - lambda0).norm().total_cmp(&(y - lambda0).norm()))
            .unwrap();
        let (f_ref, zeta_ref) = crate::poles::pole_f_zeta(root);
        assert_rel_close(f, f_ref, 1e-9, "f");
        assert_rel_close(zeta, zeta_ref, 1e-7, "ζ");
        assert!(
            zeta > lumped.zeta * 1.001,
            "violin loss: ζ {zeta} vs lumped {}",
            lumped.zeta
        );
        // Without the coupling the lumped mode is the full system's, unchanged.
        let plain = chain
            .with_params(&[("violin.wire1.coupling", 0.0)])
            .unwrap();
        let same = full_system_mode(&plain, &mck, lumped.f_hz, lumped.zeta).unwrap();
        assert_eq!(same, (lumped.f_hz, lumped.zeta));
    }

    #[test]
    fn two_mass_chain_hand_solution() {
        let modes = undamped_modes(&two_mass(1.0, 1.0, 1.0, 1.0)).unwrap();
        let l1 = (3.0 - 5f64.sqrt()) / 2.0;
        let l2 = (3.0 + 5f64.sqrt()) / 2.0;
        assert_rel_close(modes[0].f_hz, l1.sqrt() / (2.0 * PI), 1e-12, "f1");
        assert_rel_close(modes[1].f_hz, l2.sqrt() / (2.0 * PI), 1e-12, "f2");
        // Shape of mode 1: x2/x1 = 1 + ... = (k1 + k2 − λ m1)/k2 = 2 − λ1 = golden ratio.
        let r = modes[0].shape[1].re / modes[0].shape[0].re;
        assert_rel_close(r, 2.0 - l1, 1e-12, "shape ratio");
        // Mass normalisation φᵀMφ = 1 (M = I).
        for md in &modes {
            let nrm: f64 = md.shape.iter().map(|v| v.re * v.re).sum();
            assert_rel_close(nrm, 1.0, 1e-12, "mass normalisation");
        }
    }

    #[test]
    fn mass_normalisation_with_nonunit_mass() {
        let mck = two_mass(2.0, 5.0, 300.0, 100.0);
        for md in undamped_modes(&mck).unwrap() {
            let phi: Vec<f64> = md.shape.iter().map(|v| v.re).collect();
            let mm = 2.0 * phi[0] * phi[0] + 5.0 * phi[1] * phi[1];
            assert_rel_close(mm, 1.0, 1e-12, "phi^T M phi");
            // K φ = λ M φ, residual check.
            let lam = (2.0 * PI * md.f_hz).powi(2);
            let r0 = 400.0 * phi[0] - 100.0 * phi[1] - lam * 2.0 * phi[0];
            let r1 = -100.0 * phi[0] + 100.0 * phi[1] - lam * 5.0 * phi[1];
            assert!(r0.abs() + r1.abs() < 1e-9 * lam, "residual {r0} {r1}");
        }
    }

    /// 1-DOF: s = −ζω_n ± iω_n√(1−ζ²).
    #[test]
    fn one_dof_damped_closed_form() {
        let (m, k, b) = (10.0, 1.0e5, 100.0);
        let mck = Mck::new(
            vec!["x".into()],
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )
        .unwrap()
        .with_damping(DMatrix::from_element(1, 1, b))
        .unwrap();
        let wn = (k / m).sqrt();
        let zeta = b / (2.0 * (k * m).sqrt());
        let d = damped_modes(&mck).unwrap();
        assert_eq!(d.len(), 1);
        assert_rel_close(d[0].zeta, zeta, 1e-10, "zeta");
        assert_rel_close(
            d[0].f_hz,
            wn * (1.0 - zeta * zeta).sqrt() / (2.0 * PI),
            1e-10,
            "f_d",
        );
        let u = undamped_modes(&mck).unwrap();
        assert_rel_close(u[0].f_hz, wn / (2.0 * PI), 1e-12, "f_n");
    }

    #[test]
    fn damped_modes_approach_undamped_as_damping_vanishes() {
        let base = two_mass(2.0, 5.0, 300.0, 100.0);
        let und = undamped_modes(&base).unwrap();
        let bshape = DMatrix::from_row_slice(2, 2, &[0.4, -0.1, -0.1, 0.1]);
        let mut last_err = f64::INFINITY;
        for eps in [1e-1, 1e-2, 1e-3, 1e-4] {
            let d = damped_modes(&base.clone().with_damping(&bshape * eps).unwrap()).unwrap();
            let err: f64 = d
                .iter()
                .zip(&und)
                .map(|(a, b)| (a.f_hz - b.f_hz).abs() / b.f_hz)
                .fold(0.0, f64::max);
            assert!(err < last_err, "error {err} did not decrease at eps {eps}");
            last_err = err;
        }
        assert!(last_err < 1e-7, "final relative error {last_err}");
        // And undamped input to the state-space path: ζ = 0, same frequencies.
        let d = damped_modes(&base).unwrap();
        for (a, b) in d.iter().zip(&und) {
            assert_rel_close(a.f_hz, b.f_hz, 1e-9, "undamped state-space f");
            assert_abs_close(a.zeta, 0.0, 1e-9, "undamped state-space zeta");
        }
    }

    #[test]
    fn free_free_mck_has_rigid_body_mode() {
        // Two masses joined by one spring, nothing to ground.
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 3.0]);
        let k = DMatrix::from_row_slice(2, 2, &[50.0, -50.0, -50.0, 50.0]);
        let mck = Mck::new(vec!["a".into(), "b".into()], m, k).unwrap();
        let u = undamped_modes(&mck).unwrap();
        assert_eq!(u[0].f_hz, 0.0);
        let f_el = (50.0f64 * (1.0 + 1.0 / 3.0)).sqrt() / (2.0 * PI);
        assert_rel_close(u[1].f_hz, f_el, 1e-12, "elastic mode");
        let d = damped_modes(&mck).unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].f_hz, 0.0);
        assert_rel_close(d[1].f_hz, f_el, 1e-8, "elastic damped-path mode");
        // With damping to ground on one mass: the rigid mode becomes a real pair (0, −b/m_tot).
        let d2 = damped_modes(
            &mck.with_damping(DMatrix::from_row_slice(2, 2, &[0.1, 0.0, 0.0, 0.0]))
                .unwrap(),
        )
        .unwrap();
        assert_eq!(d2[0].f_hz, 0.0);
        assert_abs_close(d2[0].zeta, 0.0, 1e-12, "rigid zeta");
    }

    #[test]
    fn hysteretic_modes_have_zeta_half_eta() {
        let (m, k, eta) = (2.0, 800.0, 0.02);
        let mck = Mck::new(
            vec!["x".into()],
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )
        .unwrap()
        .with_loss(DMatrix::from_element(1, 1, eta * k))
        .unwrap();
        let d = damped_modes(&mck).unwrap();
        // s² = −(k/m)(1 + iη): ζ = sin(atan(η)/2) ≈ η/2.
        assert_rel_close(d[0].zeta, (eta.atan() / 2.0).sin(), 1e-9, "zeta");
        assert!(d[0].zeta > 0.0);
    }

    #[test]
    fn root_locus_sweeps_damping() {
        let mck = two_mass(1.0, 1.0, 1.0, 1.0)
            .with_damping(DMatrix::from_row_slice(2, 2, &[0.02, -0.01, -0.01, 0.01]))
            .unwrap();
        let model = MckModel::new(mck);
        let locus = root_locus(&model, "damping.scale", &[0.0, 1.0, 4.0]).unwrap();
        assert_eq!(locus.len(), 3);
        assert_abs_close(locus[0].modes[0].zeta, 0.0, 1e-9, "zeta at 0");
        assert!(locus[2].modes[0].zeta > locus[1].modes[0].zeta);
        assert!(root_locus(&model, "nope", &[1.0]).is_err());
    }

    #[test]
    fn unit_peak_shapes_are_scaled_by_the_largest_component() {
        let m = Mode {
            f_hz: 1.0,
            zeta: 0.0,
            eigenvalue: Default::default(),
            shape: vec![Complex64::new(0.0, 2.0), Complex64::new(0.0, -4.0)],
        };
        assert_eq!(m.unit_peak_shape(), vec![-0.5, 1.0]);
        let zero = Mode {
            shape: vec![Complex64::new(0.0, 0.0); 2],
            ..m
        };
        assert_eq!(zero.unit_peak_shape(), vec![0.0, 0.0]);
    }
}
