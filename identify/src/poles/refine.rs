//! Nonlinear weighted least-squares refinement of the poles of the pole-residue model.
//!
//! Parameters are the real and imaginary parts of every pole and, per output, the linear
//! coefficients (residues, residuals). Each Levenberg–Marquardt step is computed on the full
//! Jacobian; after a step only the poles are kept and the linear coefficients are re-solved
//! (variable projection). The covariance `s² (JᵀJ)⁻¹` of the full problem gives the pole
//! uncertainties, marginalised over the linear coefficients; where the outputs' errors at a line
//! share the input's noise (known input shares), the sandwich `s² A⁻¹ (JᵀΣJ) A⁻¹` with
//! `A = JᵀJ` and `Σ` their correlation ([`correlated_meat`]).

use super::BandData;
use super::residues::{design, lstsq};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Refined poles with their standard deviations `(f_std, zeta_std)` (`None` for the poles
/// held fixed).
pub(crate) struct Refined {
    pub lambdas: Vec<Complex64>,
    pub std_f_zeta: Vec<Option<(f64, f64)>>,
}

struct State {
    cost: f64,
    coefs: Vec<DVector<f64>>,
}

fn solve_linear(data: &BandData, l: &[Complex64], upper: bool, lower: bool) -> State {
    let mut cost = 0.0;
    let mut coefs = Vec::new();
    for (h, w) in data.h.iter().zip(&data.w) {
        let (a, b) = design(&data.f_hz, h, w, l, upper, lower);
        let x = lstsq(&a, &b);
        cost += (&b - &a * &x).norm_squared();
        coefs.push(x);
    }
    State { cost, coefs }
}

/// Full real Jacobian of the weighted residual `w (H − Ĥ)` and the residual vector.
/// The pole columns are those of the free poles (`free[r]`), in pole order, two each (real and
/// imaginary part); the linear coefficients of every output follow.
fn jacobian(
    data: &BandData,
    l: &[Complex64],
    free: &[usize],
    st: &State,
    upper: bool,
    lower: bool,
) -> (DMatrix<f64>, DVector<f64>) {
    let np = l.len();
    let nfree = free.len();
    let nlin = 2 * np + 2 * (upper as usize) + 2 * (lower as usize);
    let nf = data.f_hz.len();
    let no = data.h.len();
    let ncol = 2 * nfree + no * nlin;
    let mut j = DMatrix::<f64>::zeros(2 * nf * no, ncol);
    let mut e = DVector::<f64>::zeros(2 * nf * no);
    let i = Complex64::new(0.0, 1.0);
    for o in 0..no {
        let (a, b) = design(&data.f_hz, &data.h[o], &data.w[o], l, upper, lower);
        let x = &st.coefs[o];
        let res = &b - &a * x;
        let row0 = 2 * nf * o;
        for rr in 0..2 * nf {
            e[row0 + rr] = res[rr];
            for c in 0..nlin {
                j[(row0 + rr, 2 * nfree + o * nlin + c)] = -a[(rr, c)];
            }
        }
        for k in 0..nf {
            let w = data.w[o][k];
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * data.f_hz[k]);
            for (q, &r) in free.iter().enumerate() {
                let rc = Complex64::new(x[2 * r], x[2 * r + 1]);
                let a1 = 1.0 / (s - l[r]);
                let b1 = 1.0 / (s - l[r].conj());
                let d_sigma = rc * a1 * a1 + rc.conj() * b1 * b1;
                let d_omega = i * rc * a1 * a1 - i * rc.conj() * b1 * b1;
                j[(row0 + 2 * k, 2 * q)] = -w * d_sigma.re;
                j[(row0 + 2 * k + 1, 2 * q)] = -w * d_sigma.im;
                j[(row0 + 2 * k, 2 * q + 1)] = -w * d_omega.re;
                j[(row0 + 2 * k + 1, 2 * q + 1)] = -w * d_omega.im;
            }
        }
    }
    (j, e)
}

/// Column-scaled normal matrix `Sᵀ JᵀJ S` and gradient `Sᵀ Jᵀ e`, with the scales `S`, for the
/// Jacobian [`jacobian`] builds of `no` outputs: the first `n_pole` columns (the poles) fill
/// every row, and each output's linear coefficients only that output's rows. The normal matrix
/// is assembled from those blocks (pole–pole summed over the outputs, pole–linear and
/// linear–linear per output), never multiplying the zeros.
fn normal(
    j: &DMatrix<f64>,
    e: &DVector<f64>,
    n_pole: usize,
    no: usize,
) -> (DMatrix<f64>, DVector<f64>, Vec<f64>) {
    let n = j.ncols();
    let scale: Vec<f64> = (0..n)
        .map(|c| {
            let v = j.column(c).norm();
            if v > 0.0 { 1.0 / v } else { 1.0 }
        })
        .collect();
    let mut js = j.clone();
    for (c, &sc) in scale.iter().enumerate() {
        js.column_mut(c).scale_mut(sc);
    }
    let rows = j.nrows() / no.max(1);
    let nlin = (n - n_pole) / no.max(1);
    let mut jtj = DMatrix::<f64>::zeros(n, n);
    let mut g = DVector::<f64>::zeros(n);
    for o in 0..no {
        let (r0, c0) = (o * rows, n_pole + o * nlin);
        let p = js.view((r0, 0), (rows, n_pole));
        let a = js.view((r0, c0), (rows, nlin));
        let eo = e.rows(r0, rows);
        let mut pp = jtj.view_mut((0, 0), (n_pole, n_pole));
        pp += p.transpose() * p;
        let pa = p.transpose() * a;
        jtj.view_mut((0, c0), (n_pole, nlin)).copy_from(&pa);
        jtj.view_mut((c0, 0), (nlin, n_pole))
            .copy_from(&pa.transpose());
        jtj.view_mut((c0, c0), (nlin, nlin))
            .copy_from(&(a.transpose() * a));
        let mut gp = g.rows_mut(0, n_pole);
        gp += p.transpose() * eo;
        g.rows_mut(c0, nlin).copy_from(&(a.transpose() * eo));
    }
    (jtj, g, scale)
}

/// Refines the poles, those with `fixed[r]` held where they are (their residues are still
/// fitted); `None` when the covariance is singular (a fit that no step improved keeps the
/// starting poles, with their covariance).
pub(crate) fn refine(
    data: &BandData,
    lambdas: &[Complex64],
    fixed: &[bool],
    upper: bool,
    lower: bool,
) -> Option<Refined> {
    debug_assert_eq!(fixed.len(), lambdas.len());
    let free: Vec<usize> = (0..lambdas.len()).filter(|&r| !fixed[r]).collect();
    let nfree = free.len();
    let mut l = lambdas.to_vec();
    let mut st = solve_linear(data, &l, upper, lower);
    let cost0 = st.cost;
    let mut mu = 1e-3;
    for _ in 0..60 {
        let (j, e) = jacobian(data, &l, &free, &st, upper, lower);
        let (jtj, g, scale) = normal(&j, &e, 2 * nfree, data.h.len());
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for d in 0..a.nrows() {
                a[(d, d)] += mu * jtj[(d, d)].max(1e-30);
            }
            // J δ ≈ −e  ⇒ (JᵀJ + μD) δ = −Jᵀe.
            let Some(ch) = a.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let d = ch.solve(&(-&g));
            let mut lt = l.clone();
            for (q, &r) in free.iter().enumerate() {
                lt[r] += Complex64::new(d[2 * q] * scale[2 * q], d[2 * q + 1] * scale[2 * q + 1]);
            }
            if lt.iter().any(|v| !(v.re < 0.0 && v.im > 0.0)) {
                mu *= 4.0;
                continue;
            }
            let sn = solve_linear(data, &lt, upper, lower);
            if sn.cost.is_finite() && sn.cost < st.cost {
                let rel = (st.cost - sn.cost) / st.cost.max(1e-300);
                l = lt;
                st = sn;
                mu = (mu / 3.0).max(1e-12);
                improved = true;
                if rel < 1e-12 {
                    return finish(data, &l, &free, &st, cost0, upper, lower);
                }
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    finish(data, &l, &free, &st, cost0, upper, lower)
}

/// [`refine`] pole group by pole group, each on the lines around it: a pole's window is
/// `f ± max(k ζ f, min_lines/2 line spacings)`, and windows that overlap make one group. A
/// group's poles are refined with the residual terms beside them standing for the modes far
/// away, so that a mode far off, nonlinear distortion elsewhere in the band or a mode the
/// selection missed does not pull them; the other poles whose peaks reach into the window
/// (their own windows, widened to twice, overlap it) are in its model too, held where they are.
/// Poles held `fixed`, and those of a group with fewer data than unknowns or a singular
/// covariance, keep their values and have no standard deviation.
pub(crate) fn refine_local(
    data: &BandData,
    lambdas: &[Complex64],
    fixed: &[bool],
    k: f64,
    min_lines: usize,
    upper: bool,
    lower: bool,
) -> Refined {
    debug_assert_eq!(fixed.len(), lambdas.len());
    let mut out = Refined {
        lambdas: lambdas.to_vec(),
        std_f_zeta: vec![None; lambdas.len()],
    };
    let n = data.f_hz.len();
    if n < 2 {
        return out;
    }
    let spacing = data.spacing();
    let windows: Vec<(f64, f64)> = lambdas
        .iter()
        .map(|&l| {
            let (f, zeta) = super::pole_f_zeta(l);
            let half = (k * zeta * f).max(0.5 * min_lines.max(4) as f64 * spacing);
            (f - half, f + half)
        })
        .collect();
    // The free poles' windows by their lower edge, merged where they overlap: (lo, hi, poles).
    let mut free: Vec<usize> = (0..lambdas.len()).filter(|&r| !fixed[r]).collect();
    free.sort_by(|&a, &b| windows[a].0.total_cmp(&windows[b].0));
    let mut groups: Vec<(f64, f64, Vec<usize>)> = Vec::new();
    for &r in &free {
        let (lo, hi) = windows[r];
        match groups.last_mut() {
            Some(g) if lo <= g.1 => {
                g.1 = g.1.max(hi);
                g.2.push(r);
            }
            _ => groups.push((lo, hi, vec![r])),
        }
    }
    let n_lin = 2 * usize::from(upper) + 2 * usize::from(lower);
    for (lo, hi, members) in groups {
        // The other poles reaching into the window, held.
        let reaching = (0..lambdas.len())
            .filter(|r| !members.contains(r))
            .filter(|&r| {
                let (a, b) = windows[r];
                let half = 0.5 * (b - a);
                a - half <= hi && b + half >= lo
            });
        let poles: Vec<usize> = members.iter().copied().chain(reaching).collect();
        let lines: Vec<usize> = (0..n)
            .filter(|&i| data.f_hz[i] >= lo && data.f_hz[i] <= hi)
            .collect();
        // Real data values against the unknowns (every pole's residue, the residual terms, the
        // free poles): a window that does not determine them keeps its values.
        let values = 2 * lines.len() * data.h.len();
        let unknowns = data.h.len() * (2 * poles.len() + n_lin) + 2 * members.len();
        if values <= unknowns {
            continue;
        }
        let window = data.lines(&lines);
        let start: Vec<Complex64> = poles.iter().map(|&r| lambdas[r]).collect();
        let held: Vec<bool> = (0..poles.len()).map(|q| q >= members.len()).collect();
        if let Some(r) = refine(&window, &start, &held, upper, lower) {
            for (q, &m) in members.iter().enumerate() {
                out.lambdas[m] = r.lambdas[q];
                out.std_f_zeta[m] = r.std_f_zeta[q];
            }
        }
    }
    out
}

/// `Sᵀ JᵀΣJ S` for the Jacobian of [`jacobian`] with column scales `S`, where `Σ` is the
/// correlation of the weighted residuals: the identity, plus, between outputs `a` and `b` at the
/// same line from the same run, the 2×2 block `√(q_a q_b) R(φ_a − φ_b)` (q the input shares, φ
/// the phases of the measured FRFs, R the rotation by that angle). The input's noise is one
/// relative error δ of every output at the line, `ΔH_a = H_a δ`; weighted by `1/(ε_a |H_a|)` it
/// is `e^{iφ_a} δ / ε_a`, and two such errors, as (re, im) pairs, correlate by that block.
/// `jtj` is `Sᵀ JᵀJ S`. `None` when no pair of outputs correlates.
fn correlated_meat(
    data: &BandData,
    j: &DMatrix<f64>,
    scale: &[f64],
    jtj: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let no = data.h.len();
    if data.share.len() != no || no < 2 {
        return None;
    }
    let nf = data.f_hz.len();
    let mut js = j.clone();
    for (c, &sc) in scale.iter().enumerate() {
        js.column_mut(c).scale_mut(sc);
    }
    let mut meat = jtj.clone();
    let mut any = false;
    for k in 0..nf {
        for a in 0..no {
            for b in a + 1..no {
                let rho = (data.share[a][k] * data.share[b][k]).sqrt();
                if !(rho.is_finite() && rho > 0.0) || data.source[a][k] != data.source[b][k] {
                    continue;
                }
                let dphi = data.h[a][k].arg() - data.h[b][k].arg();
                let (sn, cs) = dphi.sin_cos();
                let c = nalgebra::Matrix2::new(rho * cs, -rho * sn, rho * sn, rho * cs);
                let ja = js.rows(2 * nf * a + 2 * k, 2);
                let jb = js.rows(2 * nf * b + 2 * k, 2);
                let t = ja.transpose() * (c * jb);
                meat += &t + t.transpose();
                any = true;
            }
        }
    }
    any.then_some(meat)
}

fn finish(
    data: &BandData,
    l: &[Complex64],
    free: &[usize],
    st: &State,
    cost0: f64,
    upper: bool,
    lower: bool,
) -> Option<Refined> {
    if st.cost > cost0 {
        return None;
    }
    let (j, e) = jacobian(data, l, free, st, upper, lower);
    let (jtj, _, scale) = normal(&j, &e, 2 * free.len(), data.h.len());
    let dof = (j.nrows() as f64 - j.ncols() as f64).max(1.0);
    let s2 = st.cost / dof;
    let inv = jtj.clone().try_inverse()?;
    let inv = match correlated_meat(data, &j, &scale, &jtj) {
        Some(meat) => &inv * meat * &inv,
        None => inv,
    };
    let mut out = vec![None; l.len()];
    for (q, &r) in free.iter().enumerate() {
        let lr = &l[r];
        let (a, b) = (2 * q, 2 * q + 1);
        let var_s = inv[(a, a)] * scale[a] * scale[a] * s2;
        let var_w = inv[(b, b)] * scale[b] * scale[b] * s2;
        let cov_sw = inv[(a, b)] * scale[a] * scale[b] * s2;
        let (sigma, omega) = (lr.re, lr.im);
        let m3 = lr.norm().powi(3);
        let dz_ds = -omega * omega / m3;
        let dz_dw = sigma * omega / m3;
        let var_z = dz_ds * dz_ds * var_s + dz_dw * dz_dw * var_w + 2.0 * dz_ds * dz_dw * cov_sw;
        let f_std = var_w.max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
        out[r] = Some((f_std, var_z.max(0.0).sqrt()));
    }
    Some(Refined {
        lambdas: l.to_vec(),
        std_f_zeta: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The blockwise normal equations equal the dense `SᵀJᵀJS` and `SᵀJᵀe` of a Jacobian with
    /// the layout `jacobian` builds (poles in every row, linear terms in their output's rows).
    #[test]
    fn blockwise_normal_matrix_equals_the_dense_product() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (n_pole, no, nlin, rows) = (6, 3, 8, 40);
        let n = n_pole + no * nlin;
        let mut j = DMatrix::<f64>::zeros(rows * no, n);
        for o in 0..no {
            for r in o * rows..(o + 1) * rows {
                for c in (0..n_pole).chain(n_pole + o * nlin..n_pole + (o + 1) * nlin) {
                    j[(r, c)] = rng.random_range(-1.0..1.0) * 10f64.powi(c as i32 % 5);
                }
            }
        }
        let e = DVector::<f64>::from_fn(rows * no, |_, _| rng.random_range(-1.0..1.0));
        let (jtj, g, scale) = normal(&j, &e, n_pole, no);
        let s = DMatrix::from_diagonal(&DVector::from_vec(scale));
        let js = &j * &s;
        let dense = js.transpose() * &js;
        let dense_g = js.transpose() * &e;
        let tol = 1e-13;
        assert!((&jtj - &dense).amax() <= tol * dense.amax(), "JᵀJ");
        assert!((&g - &dense_g).amax() <= tol * dense_g.amax(), "Jᵀe");
    }
}
