//! The modal start: frequency-based model updating from measured modes (see the module
//! documentation of `fit`).
//!
//! Matching. Measured natural frequencies f_n = f_d/√(1 − ζ²) (ζ = 0 when not measured) are
//! paired with the model's elastic undamped modes in frequency order. With as many measured as
//! model modes the pairing is one to one in order. Otherwise an order-preserving alignment is
//! chosen that minimises Σ(ln f_meas − ln f_model − s)² over the pairs plus a penalty
//! [`SKIP_COST`] per unpaired mode, with s (one common log-scale, as a global stiffness error
//! would give) searched over factors 0.3…3 of frequency: a missed mode or an extra peak (a violin
//! mode) does not shift the pairing.
//!
//! Updating. Gauss–Newton on r_m = ln f_model,m − ln f_meas,m with
//! d ln f_m/dx = (φ_mᵀ(dK/dx − λ_m dM/dx)φ_m)/(2λ_m), φ mass-normalised, dK/dx and dM/dx central
//! differences of the lumped matrices (exact for parameters that enter linearly); a tiny
//! Levenberg term gives the minimum-norm step when fewer modes than parameters are measured;
//! steps are limited to 0.5 in x (a factor e^0.5) and clamped to the bounds.
//!
//! Damping. With u_i the new/old ratio of damping parameter i, the modal damping of mode m is
//! ζ_m ≈ c_m + Σ_i a_mi u_i, a_mi = φᵀ(dB/dx_i)φ/(2ω_m) + φᵀ(dK_loss/dx_i)φ/(2ω_m²) (exact
//! for ζ or η entering linearly, as in chains), solved in the least-squares sense relative to the
//! measured ζ_m, regularised towards u = 1.

use super::params::{Role, Transform, matrix_derivatives};
use super::problem::Problem;
use super::{FitResultOf, FitStart, MeasuredMode, ModeMatch};
use crate::modes::{Mode, undamped_modes};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Penalty for leaving a mode unpaired, in (ln f)² units: a pair off by more than about 25 %
/// after the common scale is worse than skipping.
pub(crate) const SKIP_COST: f64 = 0.0625;

fn elastic(modes: Vec<Mode>) -> Vec<Mode> {
    modes.into_iter().filter(|m| m.f_hz > 0.0).collect()
}

fn shape(m: &Mode) -> DVector<f64> {
    DVector::from_iterator(m.shape.len(), m.shape.iter().map(|v| v.re))
}

/// Order-preserving pairs (measured index, model index); both lists ascending.
pub(crate) fn match_modes(meas: &[f64], model: &[f64]) -> Vec<(usize, usize)> {
    if meas.len() == model.len() {
        return (0..meas.len()).map(|i| (i, i)).collect();
    }
    let (a, b) = (meas.len(), model.len());
    let mut best: Option<(f64, Vec<(usize, usize)>)> = None;
    for step in 0..=240 {
        let s = (0.3f64).ln() + (10.0f64).ln() * step as f64 / 240.0;
        // dp[i][j]: best cost aligning meas[..i] with model[..j].
        let mut dp = vec![vec![f64::INFINITY; b + 1]; a + 1];
        let mut from = vec![vec![0u8; b + 1]; a + 1];
        dp[0][0] = 0.0;
        for i in 0..=a {
            for j in 0..=b {
                let here = dp[i][j];
                if !here.is_finite() {
                    continue;
                }
                if i < a && here + SKIP_COST < dp[i + 1][j] {
                    dp[i + 1][j] = here + SKIP_COST;
                    from[i + 1][j] = 1;
                }
                if j < b && here + SKIP_COST < dp[i][j + 1] {
                    dp[i][j + 1] = here + SKIP_COST;
                    from[i][j + 1] = 2;
                }
                if i < a && j < b {
                    let d = meas[i].ln() - model[j].ln() - s;
                    let c = here + d * d;
                    if c < dp[i + 1][j + 1] {
                        dp[i + 1][j + 1] = c;
                        from[i + 1][j + 1] = 3;
                    }
                }
            }
        }
        let (mut i, mut j) = (a, b);
        let mut pairs = Vec::new();
        while i > 0 || j > 0 {
            match from[i][j] {
                1 => i -= 1,
                2 => j -= 1,
                _ => {
                    i -= 1;
                    j -= 1;
                    pairs.push((i, j));
                }
            }
        }
        pairs.reverse();
        if best.as_ref().is_none_or(|(c, _)| dp[a][b] < *c) {
            best = Some((dp[a][b], pairs));
        }
    }
    best.map(|b| b.1).unwrap_or_default()
}

/// Runs the modal start, updating `x` in place.
pub(crate) fn modal_start(
    problem: &mut Problem,
    x: &mut DVector<f64>,
    measured: &[MeasuredMode],
) -> FitResultOf<FitStart> {
    let mut meas: Vec<(f64, Option<f64>)> = measured
        .iter()
        .filter(|m| m.f_hz.is_finite() && m.f_hz > 0.0)
        .map(|m| {
            let z = m.zeta.filter(|z| z.is_finite() && *z >= 0.0 && *z < 1.0);
            (m.f_hz / (1.0 - z.unwrap_or(0.0).powi(2)).sqrt(), z)
        })
        .collect();
    meas.sort_by(|a, b| a.0.total_cmp(&b.0));
    let model0 = problem.model_at(x)?;
    let modes0 = elastic(undamped_modes(&model0.mck()?)?);
    let meas_f: Vec<f64> = meas.iter().map(|m| m.0).collect();
    let model_f: Vec<f64> = modes0.iter().map(|m| m.f_hz).collect();
    let pairs = match_modes(&meas_f, &model_f);
    let mut report = FitStart::default();
    if pairs.is_empty() {
        return Ok(report);
    }
    let stiff: Vec<usize> = (0..problem.free.len())
        .filter(|&i| problem.free[i].role == Role::Stiffness)
        .collect();
    let (lower, upper) = (problem.lower(), problem.upper());
    let mut mismatch = f64::INFINITY;
    if !stiff.is_empty() {
        for _ in 0..60 {
            let model = problem.model_at(x)?;
            let modes = elastic(undamped_modes(&model.mck()?)?);
            if modes.len() != modes0.len() {
                break;
            }
            let r = DVector::from_iterator(
                pairs.len(),
                pairs
                    .iter()
                    .map(|&(k, m)| modes[m].f_hz.ln() - meas_f[k].ln()),
            );
            mismatch = r.amax();
            if mismatch < 1e-11 {
                break;
            }
            let mut jac = DMatrix::zeros(pairs.len(), stiff.len());
            for (c, &pi) in stiff.iter().enumerate() {
                let [dk, dm, _, _] = matrix_derivatives(model.as_ref(), &problem.free[pi], x[pi])?;
                for (row, &(_, m)) in pairs.iter().enumerate() {
                    let phi = shape(&modes[m]);
                    let lam = (2.0 * PI * modes[m].f_hz).powi(2);
                    let dl = phi.dot(&((&dk - &dm * lam) * &phi));
                    jac[(row, c)] = dl / (2.0 * lam);
                }
            }
            let jtj = jac.transpose() * &jac;
            let mu = 1e-10 * jtj.trace().max(f64::MIN_POSITIVE) / stiff.len() as f64;
            let lhs = &jtj + DMatrix::identity(stiff.len(), stiff.len()) * mu;
            let Some(chol) = lhs.cholesky() else {
                break;
            };
            let mut step = chol.solve(&(-(jac.transpose() * &r)));
            let big = step.amax();
            if big > 0.5 {
                step *= 0.5 / big;
            }
            for (c, &pi) in stiff.iter().enumerate() {
                x[pi] = (x[pi] + step[c]).clamp(lower[pi], upper[pi]);
            }
            report.iterations += 1;
            if step.norm() < 1e-13 {
                break;
            }
        }
    }
    let model = problem.model_at(x)?;
    let mck = model.mck()?;
    let modes = elastic(undamped_modes(&mck)?);
    if modes.len() == modes0.len() {
        report.matches = pairs
            .iter()
            .map(|&(k, m)| ModeMatch {
                model_index: m,
                measured_hz: meas_f[k],
                nominal_hz: modes0[m].f_hz,
                updated_hz: modes[m].f_hz,
            })
            .collect();
        report.max_log_mismatch = report
            .matches
            .iter()
            .map(|p| (p.updated_hz / p.measured_hz).ln().abs())
            .fold(0.0, f64::max);
    } else {
        report.max_log_mismatch = mismatch;
        return Ok(report);
    }
    // Damping from the measured modal damping ratios.
    let damp: Vec<usize> = (0..problem.free.len())
        .filter(|&i| {
            problem.free[i].role == Role::Damping && problem.free[i].transform == Transform::Log
        })
        .collect();
    let rows: Vec<(usize, f64)> = pairs
        .iter()
        .filter_map(|&(k, m)| meas[k].1.filter(|z| *z > 0.0).map(|z| (m, z)))
        .collect();
    if damp.is_empty() || rows.is_empty() {
        return Ok(report);
    }
    let n = mck.n();
    let zero = DMatrix::zeros(n, n);
    let modal = |phi: &DVector<f64>, b: &DMatrix<f64>, l: &DMatrix<f64>, w: f64| {
        phi.dot(&(b * phi)) / (2.0 * w) + phi.dot(&(l * phi)) / (2.0 * w * w)
    };
    let mut a = DMatrix::zeros(rows.len(), damp.len());
    let mut rhs = DVector::zeros(rows.len());
    let derivs = damp
        .iter()
        .map(|&pi| matrix_derivatives(model.as_ref(), &problem.free[pi], x[pi]))
        .collect::<FitResultOf<Vec<_>>>()?;
    for (row, &(m, z)) in rows.iter().enumerate() {
        let phi = shape(&modes[m]);
        let w = 2.0 * PI * modes[m].f_hz;
        let total = modal(&phi, &mck.b, mck.k_loss.as_ref().unwrap_or(&zero), w);
        let mut free_part = 0.0;
        for (c, d) in derivs.iter().enumerate() {
            let v = modal(&phi, &d[2], &d[3], w);
            a[(row, c)] = v / z;
            free_part += v;
        }
        rhs[row] = (z - (total - free_part)) / z;
    }
    let ata = a.transpose() * &a;
    let eps = 1e-8 * ata.trace().max(f64::MIN_POSITIVE) / damp.len() as f64;
    let lhs = &ata + DMatrix::identity(damp.len(), damp.len()) * eps;
    if let Some(chol) = lhs.cholesky() {
        let u = chol.solve(&(a.transpose() * &rhs + DVector::from_element(damp.len(), eps)));
        for (c, &pi) in damp.iter().enumerate() {
            let ui = u[c].max(1e-3);
            x[pi] = (x[pi] + ui.ln()).clamp(lower[pi], upper[pi]);
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_counts_pair_in_order() {
        let pairs = match_modes(&[10.0, 30.0, 50.0], &[20.0, 60.0, 100.0]);
        assert_eq!(pairs, vec![(0, 0), (1, 1), (2, 2)]);
    }

    /// An extra measured peak and a globally 40 % low model: the pairing follows the common
    /// scale, not the nearest frequency.
    #[test]
    fn extra_peak_and_missing_mode_are_skipped() {
        let model = [20.0, 50.0, 120.0];
        let meas = [12.1, 30.2, 47.0, 71.8];
        assert_eq!(match_modes(&meas, &model), vec![(0, 0), (1, 1), (3, 2)]);
        let meas = [12.0, 72.0];
        assert_eq!(match_modes(&meas, &model), vec![(0, 0), (1, 2)]);
    }
}
