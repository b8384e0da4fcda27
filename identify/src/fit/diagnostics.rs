//! Covariance, correlation and warnings at the optimum.

use super::gauge::Placement;
use super::lm::Outcome;
use super::problem::Problem;
use super::{
    CORRELATION_LIMIT, FitResultOf, FitWarning, FittedParam, LARGE_REDUCED_CHI2, LOW_COHERENCE,
    Weighting,
};
use crate::modes::Mode;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// What [`assess`] finds.
pub(crate) struct Report {
    pub params: Vec<FittedParam>,
    pub correlation: DMatrix<f64>,
    pub rms_log_residual: f64,
    pub reduced_chi2: f64,
    pub warnings: Vec<FitWarning>,
}

/// Relative eigenvalue of the scaled JᵀJ below which a direction counts as undetermined.
const RANK_TOLERANCE: f64 = 1e-12;

/// s²(JᵀJ)⁻¹ through the eigen-decomposition of the Jacobi-scaled JᵀJ; parameters with a
/// component in an undetermined direction get infinite variance.
pub(crate) fn covariance(j: &DMatrix<f64>, s2: f64) -> DMatrix<f64> {
    let n = j.ncols();
    let a = super::gram::normal(j);
    let scale = DVector::from_iterator(
        n,
        (0..n).map(|i| {
            let v = a[(i, i)];
            if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 }
        }),
    );
    let mut s = a.clone();
    for r in 0..n {
        for c in 0..n {
            s[(r, c)] *= scale[r] * scale[c];
        }
    }
    let eig = SymmetricEigen::new(s);
    let top = eig.eigenvalues.amax();
    let mut cov = DMatrix::zeros(n, n);
    let mut undetermined = vec![false; n];
    for i in 0..n {
        if scale[i] == 0.0 {
            undetermined[i] = true;
        }
    }
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(k);
        if lam > RANK_TOLERANCE * top && top > 0.0 {
            cov += (v * v.transpose()) / lam;
        } else {
            for i in 0..n {
                if v[i].abs() > 1e-3 {
                    undetermined[i] = true;
                }
            }
        }
    }
    for r in 0..n {
        for c in 0..n {
            cov[(r, c)] *= scale[r] * scale[c] * s2;
        }
    }
    let determined: Vec<bool> = undetermined.iter().map(|u| !u).collect();
    undetermined_to_infinity(cov, &determined)
}

/// `cov` with each variance raised to at least `floor`'s, correlations kept: D·cov·D with
/// D = diag(max(1, floor_ii/cov_ii))^½.
fn floor_variances(mut cov: DMatrix<f64>, floor: &DMatrix<f64>) -> DMatrix<f64> {
    let n = cov.nrows();
    let d: Vec<f64> = (0..n)
        .map(|i| {
            let (c, f) = (cov[(i, i)], floor[(i, i)]);
            if c.is_finite() && c > 0.0 && f.is_finite() {
                (f / c).max(1.0).sqrt()
            } else {
                1.0
            }
        })
        .collect();
    for r in 0..n {
        for c in 0..n {
            cov[(r, c)] *= d[r] * d[c];
        }
    }
    cov
}

/// (JᵀJ)⁻¹ with the rows and columns of undetermined parameters ([`covariance`]) set to 0, and
/// which parameters are determined.
pub(crate) fn determined_inverse(j: &DMatrix<f64>) -> (DMatrix<f64>, Vec<bool>) {
    let n = j.ncols();
    let a_inv = covariance(j, 1.0);
    let determined: Vec<bool> = (0..n).map(|i| a_inv[(i, i)].is_finite()).collect();
    let a_fin = DMatrix::from_fn(n, n, |r, c| {
        if determined[r] && determined[c] {
            a_inv[(r, c)]
        } else {
            0.0
        }
    });
    (a_fin, determined)
}

/// `cov` with an infinite variance (and NaN covariances) for every undetermined parameter.
fn undetermined_to_infinity(mut cov: DMatrix<f64>, determined: &[bool]) -> DMatrix<f64> {
    let n = cov.nrows();
    for i in (0..n).filter(|&i| !determined[i]) {
        for k in 0..n {
            cov[(i, k)] = f64::NAN;
            cov[(k, i)] = f64::NAN;
        }
        cov[(i, i)] = f64::INFINITY;
    }
    cov
}

/// s²·A⁻¹BA⁻¹ with A = JᵀJ and B = JᵀΣJ, Σ the correlation of the weighted residuals: 1 on
/// the diagonal, ρ at the given row pairs. This is the covariance of a least-squares estimate
/// whose errors correlate in a known way (here the input's noise, shared by every channel at a
/// line): it keeps the stable error model of s²(JᵀJ)⁻¹ and adds the correlation it leaves out.
pub(crate) fn covariance_correlated(
    j: &DMatrix<f64>,
    pairs: &[(usize, usize, f64)],
    s2: f64,
) -> DMatrix<f64> {
    let n = j.ncols();
    let (a_fin, determined) = determined_inverse(j);
    let mut b = super::gram::normal(j);
    for &(ra, rb, rho) in pairs {
        let (ja, jb) = (j.row(ra), j.row(rb));
        for p in 0..n {
            for q in 0..n {
                b[(p, q)] += rho * (ja[p] * jb[q] + jb[p] * ja[q]);
            }
        }
    }
    undetermined_to_infinity(&a_fin * b * &a_fin * s2, &determined)
}

/// Cluster-robust (sandwich) covariance A⁻¹BA⁻¹ of the weighted least-squares estimate, with
/// A = JᵀJ and B = Σ_g s_g s_gᵀ, s_g = J_gᵀ (I − H_gg)⁻¹ r_g over the rows of cluster g, H_gg =
/// J_g A⁻¹ J_gᵀ its block of the hat matrix, times the small-sample factor G/(G − 1).
///
/// This is the CR3 estimator (Bell & McCaffrey 2002), the cluster form of MacKinnon & White's
/// (1985) HC3, close to the cluster jackknife. It stays valid when the weights are only
/// proportional to the true errors and when the residuals inside a cluster correlate: the input's
/// noise enters every output channel's FRF at a line in the same way, so the channels of one line
/// are not independent, and s²(JᵀJ)⁻¹ counts them as if they were. The (I − H_gg)⁻¹ factor undoes
/// the shrinking of the residuals of influential clusters, which matters here: a lightly damped
/// mode whose half-power band is narrower than the line spacing is seen on two or three lines,
/// which then hold most of the information on its stiffness (cluster leverages reach 0.5 on the
/// three-mass fixture). Parameters [`covariance`] finds undetermined stay infinite.
pub(crate) fn covariance_robust(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    clusters: &[usize],
    n_clusters: usize,
) -> DMatrix<f64> {
    let n = j.ncols();
    let (a_fin, determined) = determined_inverse(j);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n_clusters];
    for (row, &g) in clusters.iter().enumerate() {
        members[g].push(row);
    }
    members.retain(|m| !m.is_empty());
    // Per cluster J_gᵀ(I − J_g A⁺ J_gᵀ)⁻¹ r_g, by the push-through identity
    // (I − A_g A⁺)⁻¹ J_gᵀ r_g with A_g = J_gᵀ J_g: an n × n solve instead of a q × q one.
    let mut b = DMatrix::<f64>::zeros(n, n);
    let mut ag = DMatrix::<f64>::zeros(n, n);
    let mut jr = DVector::<f64>::zeros(n);
    for rows in &members {
        ag.fill(0.0);
        jr.fill(0.0);
        for &i in rows {
            for k in 0..n {
                let jk = j[(i, k)];
                jr[k] += jk * r[i];
                for l in 0..=k {
                    ag[(k, l)] += jk * j[(i, l)];
                }
            }
        }
        for k in 0..n {
            for l in 0..k {
                ag[(l, k)] = ag[(k, l)];
            }
        }
        let i_minus = DMatrix::<f64>::identity(n, n) - &ag * &a_fin;
        let sg = i_minus.lu().solve(&jr).unwrap_or_else(|| jr.clone());
        b.ger(1.0, &sg, &sg, 1.0);
    }
    let g = members.len();
    let small = if g > 1 {
        g as f64 / (g - 1) as f64
    } else {
        1.0
    };
    undetermined_to_infinity(&a_fin * b * &a_fin * small, &determined)
}

/// Builds the parameter table, correlation and warnings.
pub(crate) fn assess(
    problem: &Problem,
    out: &Outcome,
    x_start: &DVector<f64>,
    modes: &[Mode],
    consider: &[super::ConsiderParam],
    placement: Option<&Placement>,
) -> FitResultOf<Report> {
    let n = out.x.len();
    let m = out.r.len();
    let dof = m.saturating_sub(n).max(1);
    let reduced_chi2 = out.r.norm_squared() / dof as f64;
    // With random-error weights the a priori errors are a floor: a reduced χ² below 1 (lines
    // whose log-error is less than ε, as for noise-floor lines) does not shrink them.
    let s2 = match problem.weighting {
        Weighting::RandomError => reduced_chi2.max(1.0),
        Weighting::Uniform => reduced_chi2,
    };
    let model_cov = covariance(&out.jacobian, s2);
    let cov = match (problem.weighting, problem.correlated_rows()) {
        (Weighting::RandomError, Some(pairs)) => covariance_correlated(&out.jacobian, &pairs, s2),
        (Weighting::RandomError, None) => {
            let (clusters, n_clusters) = problem.clusters();
            let robust = covariance_robust(&out.jacobian, &out.r, &clusters, n_clusters);
            floor_variances(robust, &model_cov)
        }
        (Weighting::Uniform, _) => model_cov,
    };
    // The held parameters' part (module documentation of `fit`): G = A⁻¹Jᵀ(∂r/∂ν·σ_ν), G·Gᵀ.
    let systematic = if !problem.holds_uncertain(consider) {
        DMatrix::zeros(n, n)
    } else {
        let jc = problem.consider_jacobian(&out.x, consider)?;
        let (a_inv, _) = determined_inverse(&out.jacobian);
        let g = a_inv * (out.jacobian.transpose() * jc);
        &g * g.transpose()
    };
    // Whether the data separate two parameters is a question of the random part alone: the
    // held parameters' part is of low rank and correlates everything it moves.
    let random_correlation = correlation_of(&cov);
    // A gauge's placement (`gauge` module): the values move by the common factor, the
    // covariance is carried through it and gains the prior's spread; the anchor is one more
    // entry, after the free parameters.
    let (x, cov, systematic) = match placement {
        Some(p) => (
            p.placed(&out.x),
            p.covariance(&cov, false),
            p.covariance(&systematic, true),
        ),
        None => (out.x.clone(), cov, systematic),
    };
    let cov = cov + &systematic;
    let correlation = correlation_of(&cov);
    let mut warnings = Vec::new();
    let mut params = Vec::with_capacity(n + 1);
    for (i, p) in problem.free.iter().enumerate() {
        let sx = cov[(i, i)].sqrt();
        let sx_sys = systematic[(i, i)].max(0.0).sqrt();
        let (value, factor, dv, df) = p.report(x[i]);
        let (start, _, _, _) = p.report(x_start[i]);
        // Bounds hold the fitted x, before any placement.
        let xi = out.x[i];
        let tol = 1e-9 * (1.0 + xi.abs());
        let at_lower = p.lower.is_finite() && xi <= p.lower + tol;
        let at_upper = p.upper.is_finite() && xi >= p.upper - tol;
        if at_lower || at_upper {
            let bx = if at_lower { p.lower } else { p.upper };
            let (bound_value, bound_factor, _, _) = p.report(bx);
            let (shown, bound) = if factor.is_finite() && !p.name.ends_with("damping_ratio") {
                (factor, bound_factor)
            } else {
                (value, bound_value)
            };
            warnings.push(FitWarning::FitAtBound {
                param: p.name.clone(),
                value: shown,
                bound,
            });
        }
        params.push(FittedParam {
            name: p.name.clone(),
            targets: p.targets.clone(),
            nominal: p.reported_nominal(),
            value,
            std: (dv * sx).abs(),
            factor,
            factor_std: (df * sx).abs(),
            std_systematic: (dv * sx_sys).abs(),
            factor_std_systematic: (df * sx_sys).abs(),
            start,
            at_bound: at_lower || at_upper,
        });
    }
    if let Some(p) = placement {
        let factor = p.shift(&out.x).exp();
        let value = p.anchor_nominal * factor;
        let (sx, sx_sys) = (cov[(n, n)].sqrt(), systematic[(n, n)].max(0.0).sqrt());
        params.push(FittedParam {
            name: p.anchor.clone(),
            targets: vec![p.anchor.clone()],
            nominal: p.anchor_nominal,
            value,
            std: value * sx,
            factor,
            factor_std: factor * sx,
            std_systematic: value * sx_sys,
            factor_std_systematic: factor * sx_sys,
            start: p.anchor_nominal,
            at_bound: false,
        });
    }
    if !out.converged {
        warnings.push(FitWarning::NotConverged {
            iterations: out.iterations,
        });
    }
    for r in 0..n {
        for c in r + 1..n {
            let rho = random_correlation[(r, c)];
            if rho.abs() > CORRELATION_LIMIT {
                warnings.push(FitWarning::CorrelatedParameters {
                    a: problem.free[r].name.clone(),
                    b: problem.free[c].name.clone(),
                    rho,
                });
            }
        }
    }
    if reduced_chi2 > LARGE_REDUCED_CHI2 {
        warnings.push(FitWarning::LargeResidual { reduced_chi2 });
    }
    warnings.extend(low_coherence(problem, modes));
    Ok(Report {
        params,
        correlation,
        rms_log_residual: problem.rms_log_residual(&out.x)?,
        reduced_chi2,
        warnings,
    })
}

/// The correlation matrix of covariance `cov` (NaN where a variance is not finite and positive).
fn correlation_of(cov: &DMatrix<f64>) -> DMatrix<f64> {
    let n = cov.nrows();
    let mut correlation = DMatrix::from_element(n, n, f64::NAN);
    for r in 0..n {
        for c in 0..n {
            let d = (cov[(r, r)] * cov[(c, c)]).sqrt();
            if d.is_finite() && d > 0.0 {
                correlation[(r, c)] = cov[(r, c)] / d;
            }
        }
    }
    correlation
}

/// Median coherence over each fitted mode's half-power band f(1 ± ζ), all channels pooled.
fn low_coherence(problem: &Problem, modes: &[Mode]) -> Vec<FitWarning> {
    let data = &problem.data;
    let mut out = Vec::new();
    for mode in modes.iter().filter(|m| m.f_hz > 0.0) {
        let half = mode.f_hz * mode.zeta.clamp(1e-4, 0.5);
        let (lo, hi) = (mode.f_hz - half, mode.f_hz + half);
        if problem
            .band_hz
            .is_some_and(|(a, b)| mode.f_hz < a || mode.f_hz > b)
        {
            continue;
        }
        let mut g: Vec<f64> = data
            .outputs
            .iter()
            .flat_map(|ch| {
                data.f_hz
                    .iter()
                    .zip(&ch.coherence)
                    .filter(|(f, _)| **f >= lo && **f <= hi)
                    .map(|(_, c)| *c)
            })
            .filter(|c| c.is_finite())
            .collect();
        if g.is_empty() {
            continue;
        }
        g.sort_by(f64::total_cmp);
        let k = g.len();
        let median = if k % 2 == 1 {
            g[k / 2]
        } else {
            0.5 * (g[k / 2 - 1] + g[k / 2])
        };
        if median < LOW_COHERENCE {
            out.push(FitWarning::LowCoherence {
                mode_hz: mode.f_hz,
                median_coherence: median,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_rel_close;

    /// The push-through form of CR3 against its definition, J_gᵀ(I − H_gg)⁻¹r_g with the q × q
    /// leverage block H_gg = J_g A⁻¹ J_gᵀ, on a random Jacobian with clusters of 6 rows.
    #[test]
    fn cluster_robust_covariance_matches_its_definition() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (m, n) = (60, 4);
        let j = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let r = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
        let clusters: Vec<usize> = (0..m).map(|i| (i * 7) % 10).collect();
        let got = covariance_robust(&j, &r, &clusters, 10);
        let a_inv = (j.transpose() * &j).try_inverse().unwrap();
        let mut b = DMatrix::<f64>::zeros(n, n);
        for g in 0..10 {
            let rows: Vec<usize> = (0..m).filter(|&i| clusters[i] == g).collect();
            let jg = DMatrix::from_fn(rows.len(), n, |a, k| j[(rows[a], k)]);
            let rg = DVector::from_iterator(rows.len(), rows.iter().map(|&i| r[i]));
            let h = &jg * &a_inv * jg.transpose();
            let adj = (DMatrix::identity(rows.len(), rows.len()) - h)
                .lu()
                .solve(&rg)
                .unwrap();
            let sg = jg.transpose() * adj;
            b += &sg * sg.transpose();
        }
        let want = &a_inv * b * &a_inv * (10.0 / 9.0);
        for k in 0..n {
            for l in 0..n {
                assert_rel_close(got[(k, l)], want[(k, l)], 1e-10, &format!("cov[{k}][{l}]"));
            }
        }
    }

    /// Linear regression y = a + b t with unit errors: the covariance is (XᵀX)⁻¹.
    #[test]
    fn covariance_of_a_straight_line() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let j = DMatrix::from_fn(4, 2, |r, c| if c == 0 { 1.0 } else { t[r] });
        let cov = covariance(&j, 1.0);
        // XᵀX = [[4, 6], [6, 14]], inverse = [[14, −6], [−6, 4]]/20.
        assert_rel_close(cov[(0, 0)], 0.7, 1e-12, "var a");
        assert_rel_close(cov[(1, 1)], 0.2, 1e-12, "var b");
        assert_rel_close(cov[(0, 1)], -0.3, 1e-12, "cov ab");
        let dup = DMatrix::from_fn(4, 2, |_, _| 1.0);
        let c2 = covariance(&dup, 1.0);
        assert!(c2[(0, 0)].is_infinite() && c2[(1, 1)].is_infinite());
    }
}
