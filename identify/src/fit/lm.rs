//! A bounded Levenberg–Marquardt iteration on nalgebra (Marquardt 1963, with the gain-ratio
//! damping update of Nielsen 1999 and MINPACK's scaled gradient test).
//!
//! Step: (JᵀJ + μD)δ = −Jᵀr with D the running maximum of diag(JᵀJ) (scale invariance), then
//! projected onto the box. The step is accepted when the gain ratio ρ = actual / predicted
//! decrease of ½‖r‖² exceeds 1e-4; then μ ← μ·max(1/3, 1 − (2ρ − 1)³), otherwise μ ← μν,
//! ν ← 2ν.

use super::{FitError, FitResultOf, Tolerances};
use nalgebra::{DMatrix, DVector};

/// A least-squares problem: residuals r(x) and their Jacobian. `None` means x cannot be
/// evaluated (the step is then rejected).
pub(crate) trait LeastSquares {
    /// r(x) and J(x) = dr/dx.
    fn residuals_and_jacobian(&mut self, x: &DVector<f64>) -> Option<(DVector<f64>, DMatrix<f64>)>;
}

/// Iteration settings.
#[derive(Debug, Clone)]
pub(crate) struct Settings {
    pub max_iterations: usize,
    pub tolerances: Tolerances,
    pub lower: DVector<f64>,
    pub upper: DVector<f64>,
}

/// The result of [`minimise`].
#[derive(Debug, Clone)]
pub(crate) struct Outcome {
    pub x: DVector<f64>,
    pub r: DVector<f64>,
    pub jacobian: DMatrix<f64>,
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
}

fn clamp(x: &DVector<f64>, s: &Settings) -> DVector<f64> {
    DVector::from_iterator(
        x.len(),
        x.iter()
            .enumerate()
            .map(|(i, &v)| v.clamp(s.lower[i], s.upper[i])),
    )
}

/// The largest |cos| between r and a column of J, leaving out parameters at a bound whose
/// gradient points outward.
fn scaled_gradient(x: &DVector<f64>, r: &DVector<f64>, j: &DMatrix<f64>, s: &Settings) -> f64 {
    let g = super::gram::gradient(j, r);
    let rn = r.norm();
    if rn == 0.0 {
        return 0.0;
    }
    let mut worst = 0.0f64;
    for i in 0..x.len() {
        let at_lower = x[i] <= s.lower[i] && g[i] > 0.0;
        let at_upper = x[i] >= s.upper[i] && g[i] < 0.0;
        if at_lower || at_upper {
            continue;
        }
        let cn = j.column(i).norm();
        if cn > 0.0 {
            worst = worst.max(g[i].abs() / (cn * rn));
        }
    }
    worst
}

/// The damped Gauss–Newton step with an active set: parameters on a bound whose step points
/// outward are held fixed and the step of the others is solved again, until no new bound is
/// activated. `None` when the damped normal matrix is not positive definite.
fn bounded_step(
    a: &DMatrix<f64>,
    g: &DVector<f64>,
    d: &DVector<f64>,
    mu: f64,
    x: &DVector<f64>,
    s: &Settings,
) -> Option<DVector<f64>> {
    let n = x.len();
    let mut fixed = vec![false; n];
    loop {
        let free: Vec<usize> = (0..n).filter(|&i| !fixed[i]).collect();
        let mut step = DVector::zeros(n);
        if free.is_empty() {
            return Some(step);
        }
        let k = free.len();
        let lhs = DMatrix::from_fn(k, k, |r, c| {
            a[(free[r], free[c])] + if r == c { mu * d[free[r]] } else { 0.0 }
        });
        let rhs = DVector::from_iterator(k, free.iter().map(|&i| -g[i]));
        let sol = lhs.cholesky()?.solve(&rhs);
        for (r, &i) in free.iter().enumerate() {
            step[i] = sol[r];
        }
        let mut changed = false;
        for &i in &free {
            let out_low = x[i] <= s.lower[i] && step[i] < 0.0;
            let out_high = x[i] >= s.upper[i] && step[i] > 0.0;
            if out_low || out_high {
                fixed[i] = true;
                changed = true;
            }
        }
        if !changed {
            return Some(step);
        }
    }
}

/// Minimises ½‖r(x)‖² from `x0` within the box of `s`.
pub(crate) fn minimise(
    problem: &mut impl LeastSquares,
    x0: DVector<f64>,
    s: &Settings,
) -> FitResultOf<Outcome> {
    let x = clamp(&x0, s);
    let (r, j) = problem
        .residuals_and_jacobian(&x)
        .ok_or_else(|| FitError::NoUsableLines {
            reason: "the model cannot be evaluated at the start values".into(),
        })?;
    minimise_from(problem, x, r, j, s)
}

/// [`minimise`] from a point `x` (inside the bounds) whose residuals `r` and Jacobian `j` are
/// already known.
pub(crate) fn minimise_from(
    problem: &mut impl LeastSquares,
    x: DVector<f64>,
    r: DVector<f64>,
    j: DMatrix<f64>,
    s: &Settings,
) -> FitResultOf<Outcome> {
    let n = x.len();
    let (mut x, mut r, mut j) = (x, r, j);
    let mut cost = 0.5 * r.norm_squared();
    let mut a = super::gram::normal(&j);
    let mut g = super::gram::gradient(&j, &r);
    let mut d = DVector::from_iterator(n, (0..n).map(|i| a[(i, i)]));
    let dmax = d.amax().max(f64::MIN_POSITIVE);
    d.apply(|v| *v = v.max(1e-12 * dmax));
    let mut mu = 1e-3;
    let mut nu = 2.0;
    let tol = s.tolerances;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < s.max_iterations {
        if scaled_gradient(&x, &r, &j, s) <= tol.gradient {
            converged = true;
            break;
        }
        iterations += 1;
        let Some(step) = bounded_step(&a, &g, &d, mu, &x, s) else {
            mu *= nu;
            nu *= 2.0;
            continue;
        };
        let x_new = clamp(&(&x + &step), s);
        let dx = &x_new - &x;
        if dx.norm() <= tol.step_abs * (x.norm() + tol.step_abs) {
            converged = true;
            break;
        }
        let predicted = -(g.dot(&dx) + 0.5 * dx.dot(&(&a * &dx)));
        // Most steps are accepted: evaluate the Jacobian with the trial residuals.
        let trial = problem.residuals_and_jacobian(&x_new);
        let accepted = match trial {
            Some((r2, j2)) => {
                let cost_new = 0.5 * r2.norm_squared();
                let rho = if predicted > 0.0 {
                    (cost - cost_new) / predicted
                } else {
                    -1.0
                };
                if rho > 1e-4 {
                    let decrease = cost - cost_new;
                    x = x_new;
                    r = r2;
                    j = j2;
                    cost = 0.5 * r.norm_squared();
                    a = super::gram::normal(&j);
                    g = super::gram::gradient(&j, &r);
                    for i in 0..n {
                        d[i] = d[i].max(a[(i, i)]);
                    }
                    mu *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    if decrease <= tol.cost_rel * cost && predicted <= tol.cost_rel * cost {
                        converged = true;
                        break;
                    }
                    true
                } else {
                    false
                }
            }
            None => false,
        };
        if !accepted {
            mu *= nu;
            nu *= 2.0;
            if mu > 1e30 {
                break;
            }
        }
    }
    Ok(Outcome {
        x,
        r,
        jacobian: j,
        cost,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_abs_close;

    /// Rosenbrock as least squares: r = (10(x₁ − x₀²), 1 − x₀), minimum at (1, 1).
    struct Rosenbrock;

    impl LeastSquares for Rosenbrock {
        fn residuals_and_jacobian(
            &mut self,
            x: &DVector<f64>,
        ) -> Option<(DVector<f64>, DMatrix<f64>)> {
            let r = DVector::from_vec(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]]);
            let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
            Some((r, j))
        }
    }

    fn settings(lo: f64, hi: f64) -> Settings {
        Settings {
            max_iterations: 200,
            tolerances: Tolerances::default(),
            lower: DVector::from_element(2, lo),
            upper: DVector::from_element(2, hi),
        }
    }

    #[test]
    fn rosenbrock_converges_to_the_minimum() {
        let out = minimise(
            &mut Rosenbrock,
            DVector::from_vec(vec![-1.2, 1.0]),
            &settings(-5.0, 5.0),
        )
        .unwrap();
        assert!(out.converged, "{out:?}");
        assert_abs_close(out.x[0], 1.0, 1e-8, "x0");
        assert_abs_close(out.x[1], 1.0, 1e-8, "x1");
    }

    /// With the box x ≤ 0.5 the constrained minimum of Rosenbrock is at x₀ = 0.5, x₁ = 0.25.
    #[test]
    fn bounds_hold_and_the_constrained_minimum_is_found() {
        let out = minimise(
            &mut Rosenbrock,
            DVector::from_vec(vec![-1.2, 0.0]),
            &settings(-5.0, 0.5),
        )
        .unwrap();
        assert!(out.converged, "{out:?}");
        assert_abs_close(out.x[0], 0.5, 1e-8, "x0 on the bound");
        assert_abs_close(out.x[1], 0.25, 1e-8, "x1");
    }
}
