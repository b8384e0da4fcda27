//! FRFs and their parameter derivatives at the data lines.
//!
//! Fast path: when Z(ω) and r(ω) are quadratic polynomials in ω (checked at the band edges to a
//! relative 1e-9), their coefficients come from three evaluations (Lagrange interpolation at ω =
//! w, 2w, 3w), and so do those of dZ/dp and dr/dp. Each line then needs one small complex LU
//! and one solve per free parameter, all in reused buffers. Otherwise the model's own
//! `Model::frf` and `Model::frf_derivative` are used.
//!
//! Each line is evaluated at its complex angular frequency ω − iσ
//! ([`window_omega`](crate::window_omega)): σ = 0 for
//! a steady-state line, 1/τ for a line measured through an impact run's exponential window.
//! The quadratic's coefficients are fitted and checked at real ω; a polynomial in ω continues
//! to complex ω unchanged.

use crate::error::{Error, Result};
use crate::mck::DynamicSystem;
use crate::model::{Model, hz, window_omega};
use num_complex::Complex64;
use std::f64::consts::PI;

/// How one free parameter moves the model: its targets and dvalue/dx of each.
pub(crate) struct Direction<'a> {
    /// Model parameter names.
    pub targets: &'a [String],
    /// dvalue/dx of each target.
    pub slopes: Vec<f64>,
}

/// FRF `h[channel][line]` and derivatives `dh[param][channel][line]` (d/dx).
pub(crate) type Evaluation = (Vec<Vec<Complex64>>, Vec<Vec<Vec<Complex64>>>);

/// Evaluates FRFs of chosen output positions at fixed lines.
#[derive(Debug, Clone)]
pub(crate) struct Evaluator {
    f_hz: Vec<f64>,
    /// The complex angular frequency of each line.
    omega: Vec<Complex64>,
    /// Output positions (into `Model::outputs`), one per channel.
    positions: Vec<usize>,
    /// Buffers of a spent evaluation ([`Evaluator::recycle`]), reused by the next one: an
    /// evaluation holds megabytes, which freshly allocated cost page faults every time.
    spare: std::cell::RefCell<Option<Evaluation>>,
}

/// `v` resized to `len` vectors of `inner` zeros, reusing its allocations.
fn zeroed(v: &mut Vec<Vec<Complex64>>, len: usize, inner: usize) {
    v.resize_with(len, Vec::new);
    for x in v.iter_mut() {
        x.clear();
        x.resize(inner, Complex64::new(0.0, 0.0));
    }
}

/// Coefficients c0 + ω c1 + ω² c2 of an n×n matrix (row-major) and an n-vector.
struct Quadratic {
    z: [Vec<Complex64>; 3],
    r: [Vec<Complex64>; 3],
}

fn flatten(sys: &DynamicSystem) -> (Vec<Complex64>, Vec<Complex64>) {
    let n = sys.rhs.len();
    let mut z = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            z.push(sys.z[(i, j)]);
        }
    }
    (z, sys.rhs.iter().copied().collect())
}

/// Lagrange coefficients of the quadratic through values a, b, c at t = 1, 2, 3 (t = ω/w).
fn lagrange(a: &[Complex64], b: &[Complex64], c: &[Complex64], w: f64) -> [Vec<Complex64>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for i in 0..a.len() {
        let c0 = 3.0 * a[i] - 3.0 * b[i] + c[i];
        let c1 = -2.5 * a[i] + 4.0 * b[i] - 1.5 * c[i];
        let c2 = 0.5 * a[i] - b[i] + 0.5 * c[i];
        out[0].push(c0);
        out[1].push(c1 / w);
        out[2].push(c2 / (w * w));
    }
    out
}

fn poly(c: &[Vec<Complex64>; 3], omega: Complex64, out: &mut [Complex64]) {
    let w2 = omega * omega;
    for (i, o) in out.iter_mut().enumerate() {
        *o = c[0][i] + c[1][i] * omega + c[2][i] * w2;
    }
}

fn close(a: &[Complex64], b: &[Complex64]) -> bool {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).norm()));
    err.is_finite() && err <= 1e-9 * scale.max(f64::MIN_POSITIVE)
}

impl Quadratic {
    /// Fits the quadratic through `sys(ω)` at w, 2w, 3w and checks it at each of `checks`.
    fn fit(
        sys: impl Fn(Complex64) -> Result<Option<DynamicSystem>>,
        w: f64,
        checks: &[f64],
    ) -> Result<Option<Self>> {
        let mut vals = Vec::with_capacity(3);
        for t in [1.0, 2.0, 3.0] {
            match sys(Complex64::from(t * w))? {
                Some(s) => vals.push(flatten(&s)),
                None => return Ok(None),
            }
        }
        let q = Quadratic {
            z: lagrange(&vals[0].0, &vals[1].0, &vals[2].0, w),
            r: lagrange(&vals[0].1, &vals[1].1, &vals[2].1, w),
        };
        for &omega in checks {
            let omega = Complex64::from(omega);
            let Some(s) = sys(omega)? else {
                return Ok(None);
            };
            let (z, r) = flatten(&s);
            let mut zp = vec![Complex64::new(0.0, 0.0); z.len()];
            let mut rp = vec![Complex64::new(0.0, 0.0); r.len()];
            poly(&q.z, omega, &mut zp);
            poly(&q.r, omega, &mut rp);
            let (z_ok, r_ok) = (close(&zp, &z), close(&rp, &r));
            if !(z_ok && r_ok) {
                return Ok(None);
            }
        }
        Ok(Some(q))
    }
}

/// An in-place LU factorisation with partial pivoting of a small dense complex matrix.
struct SmallLu {
    n: usize,
    a: Vec<Complex64>,
    piv: Vec<usize>,
    /// Reciprocals of U's diagonal.
    inv: Vec<Complex64>,
}

impl SmallLu {
    fn new(n: usize) -> Self {
        Self {
            n,
            a: vec![Complex64::new(0.0, 0.0); n * n],
            piv: vec![0; n],
            inv: vec![Complex64::new(0.0, 0.0); n],
        }
    }

    /// Factors `self.a` in place; false when singular.
    fn factor(&mut self) -> bool {
        let n = self.n;
        let a = &mut self.a;
        for k in 0..n {
            let mut p = k;
            let mut best = a[k * n + k].norm_sqr();
            for i in k + 1..n {
                let v = a[i * n + k].norm_sqr();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            let inv = 1.0 / a[k * n + k];
            self.inv[k] = inv;
            for i in k + 1..n {
                let l = a[i * n + k] * inv;
                a[i * n + k] = l;
                for j in k + 1..n {
                    let u = a[k * n + j];
                    a[i * n + j] -= l * u;
                }
            }
        }
        true
    }

    /// Factors `self.a` and solves A x = b in place (b holds r on entry, x on return), or the
    /// line's `Singular` error when A is singular or x is not finite.
    fn factor_solve(&mut self, b: &mut [Complex64], f_hz: f64) -> Result<()> {
        if !self.factor() {
            return Err(Error::Singular { f_hz });
        }
        self.solve(b);
        if b.iter().any(|v| !v.is_finite()) {
            return Err(Error::Singular { f_hz });
        }
        Ok(())
    }

    /// Solves A y = b in place.
    fn solve(&self, b: &mut [Complex64]) {
        let n = self.n;
        let a = &self.a;
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                b.swap(k, p);
            }
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= a[i * n + j] * b[j];
            }
            b[i] = s * self.inv[i];
        }
    }
}

/// Fewest lines per thread worth spawning for.
const PARALLEL_MIN_LINES: usize = 2000;

/// The nonzero entries of a direction's dZ/dx and dr/dx as quadratics: a link parameter touches
/// at most four entries of Z and one of r, so dH/dx = Z⁻¹(dr − dZ·x) needs only the columns of
/// Z⁻¹ at the rows it touches.
struct SparseQuadratic {
    /// (row, column, coefficients) of dZ.
    z: Vec<(usize, usize, [Complex64; 3])>,
    /// (row, coefficients) of dr.
    r: Vec<(usize, [Complex64; 3])>,
    /// The rows touched, each once.
    rows: Vec<usize>,
}

impl SparseQuadratic {
    fn new(q: &Quadratic) -> Self {
        let n = q.r[0].len();
        let zero = Complex64::new(0.0, 0.0);
        let coef = |c: &[Vec<Complex64>; 3], k: usize| [c[0][k], c[1][k], c[2][k]];
        let z: Vec<(usize, usize, [Complex64; 3])> = (0..n * n)
            .map(|k| (k / n, k % n, coef(&q.z, k)))
            .filter(|(_, _, c)| c.iter().any(|v| *v != zero))
            .collect();
        let r: Vec<(usize, [Complex64; 3])> = (0..n)
            .map(|i| (i, coef(&q.r, i)))
            .filter(|(_, c)| c.iter().any(|v| *v != zero))
            .collect();
        let mut rows: Vec<usize> = z.iter().map(|e| e.0).chain(r.iter().map(|e| e.0)).collect();
        rows.sort_unstable();
        rows.dedup();
        Self { z, r, rows }
    }
}

fn at(c: &[Complex64; 3], omega: Complex64) -> Complex64 {
    c[0] + c[1] * omega + c[2] * (omega * omega)
}

/// H and dH/dx at the lines' complex angular frequencies `omega` from the quadratic
/// coefficients `q` and `dq` (one per direction), written to `h[c][i]` and `dh[k·channels + c][i]`
/// for line i.
fn lines(
    q: &Quadratic,
    dq: &[SparseQuadratic],
    dofs: &[usize],
    omega: &[Complex64],
    h: &mut [&mut [Complex64]],
    dh: &mut [&mut [Complex64]],
) -> Result<()> {
    let zero = Complex64::new(0.0, 0.0);
    let n = q.r[0].len();
    let nc = dofs.len();
    // The rows any direction touches: the columns of Z⁻¹ that are needed.
    let mut needed: Vec<usize> = dq.iter().flat_map(|d| d.rows.iter().copied()).collect();
    needed.sort_unstable();
    needed.dedup();
    let mut lu = SmallLu::new(n);
    let mut x = vec![zero; n];
    // zinv[i·n + c] = (Z⁻¹)[dofs[c], i] for the needed rows i.
    let mut zinv = vec![zero; n * nc];
    let mut e = vec![zero; n];
    let mut v = vec![zero; n];
    for (line, &omega) in omega.iter().enumerate() {
        poly(&q.z, omega, &mut lu.a);
        poly(&q.r, omega, &mut x);
        lu.factor_solve(&mut x, hz(omega))?;
        for (c, &dof) in dofs.iter().enumerate() {
            h[c][line] = x[dof];
        }
        for &i in &needed {
            e.fill(zero);
            e[i] = Complex64::new(1.0, 0.0);
            lu.solve(&mut e);
            for (c, &dof) in dofs.iter().enumerate() {
                zinv[i * nc + c] = e[dof];
            }
        }
        for (k, d) in dq.iter().enumerate() {
            for &(i, j, ref cz) in &d.z {
                v[i] -= at(cz, omega) * x[j];
            }
            for &(i, ref cr) in &d.r {
                v[i] += at(cr, omega);
            }
            for c in 0..nc {
                let mut s = zero;
                for &i in &d.rows {
                    s += zinv[i * nc + c] * v[i];
                }
                dh[k * nc + c][line] = s;
            }
            for &i in &d.rows {
                v[i] = zero;
            }
        }
    }
    Ok(())
}

impl Evaluator {
    /// An evaluator at lines `f_hz` (the steady state) of the model outputs at `positions`.
    #[cfg(test)]
    pub fn new(f_hz: Vec<f64>, positions: Vec<usize>) -> Self {
        let sigma = vec![0.0; f_hz.len()];
        Self::windowed(f_hz, &sigma, positions)
    }

    /// An evaluator at lines `f_hz`, each measured through an exponential window of decay rate
    /// `sigma` (1/s; 0 for the steady state), of the model outputs at `positions`.
    pub fn windowed(f_hz: Vec<f64>, sigma: &[f64], positions: Vec<usize>) -> Self {
        debug_assert_eq!(f_hz.len(), sigma.len());
        Self {
            omega: f_hz
                .iter()
                .zip(sigma)
                .map(|(&f, &s)| window_omega(f, s))
                .collect(),
            f_hz,
            positions,
            spare: std::cell::RefCell::new(None),
        }
    }

    /// Hands the buffers of an evaluation back for reuse.
    pub fn recycle(&self, evaluation: Evaluation) {
        *self.spare.borrow_mut() = Some(evaluation);
    }

    /// The lines.
    pub fn f_hz(&self) -> &[f64] {
        &self.f_hz
    }

    /// H of each channel, and dH/dx along each direction.
    pub fn evaluate(&self, model: &dyn Model, dirs: &[Direction<'_>]) -> Result<Evaluation> {
        if let Some(out) = self.fast(model, dirs)? {
            return Ok(out);
        }
        self.generic(model, dirs)
    }

    fn band(&self) -> (f64, f64) {
        let lo = self.f_hz.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self.f_hz.iter().copied().fold(0.0, f64::max);
        (lo.max(1e-3), hi.max(lo.max(1e-3)))
    }

    fn fast(&self, model: &dyn Model, dirs: &[Direction<'_>]) -> Result<Option<Evaluation>> {
        if self.f_hz.is_empty() {
            return Ok(None);
        }
        let (lo, hi) = self.band();
        let w = 2.0 * PI * (lo * hi).sqrt() / 2.0;
        let checks = [2.0 * PI * lo, 2.0 * PI * hi];
        let Some(q) = Quadratic::fit(|om| model.dynamic_system(om).map(Some), w, &checks)? else {
            return Ok(None);
        };
        let n = q.r[0].len();
        // Per direction: Σ_t slope_t·(dZ_t, dr_t) as quadratics.
        let mut dq: Vec<SparseQuadratic> = Vec::with_capacity(dirs.len());
        for d in dirs {
            let mut acc = Quadratic {
                z: std::array::from_fn(|_| vec![Complex64::new(0.0, 0.0); n * n]),
                r: std::array::from_fn(|_| vec![Complex64::new(0.0, 0.0); n]),
            };
            for (t, &s) in d.targets.iter().zip(&d.slopes) {
                let Some(qt) =
                    Quadratic::fit(|om| model.dynamic_system_derivative(om, t), w, &checks[1..])?
                else {
                    return Ok(None);
                };
                for c in 0..3 {
                    for (a, b) in acc.z[c].iter_mut().zip(&qt.z[c]) {
                        *a += b * s;
                    }
                    for (a, b) in acc.r[c].iter_mut().zip(&qt.r[c]) {
                        *a += b * s;
                    }
                }
            }
            dq.push(SparseQuadratic::new(&acc));
        }
        let outputs = model.outputs();
        let dofs: Vec<usize> = self.positions.iter().map(|&p| outputs[p]).collect();
        // Lines are independent: split them over the available cores for large problems, each
        // thread writing its own range of every output vector.
        let nl = self.f_hz.len();
        let threads = std::thread::available_parallelism()
            .map_or(1, |t| t.get())
            .min(nl / PARALLEL_MIN_LINES)
            .max(1);
        let chunk = nl.div_ceil(threads);
        let (mut h, mut dh) = self.spare.borrow_mut().take().unwrap_or_default();
        zeroed(&mut h, dofs.len(), nl);
        dh.resize_with(dirs.len(), Vec::new);
        for d in &mut dh {
            zeroed(d, dofs.len(), nl);
        }
        let mut h_parts: Vec<Vec<&mut [Complex64]>> = (0..threads).map(|_| Vec::new()).collect();
        for hc in &mut h {
            for (t, part) in hc.chunks_mut(chunk).enumerate() {
                h_parts[t].push(part);
            }
        }
        let mut dh_parts: Vec<Vec<&mut [Complex64]>> = (0..threads).map(|_| Vec::new()).collect();
        for dk in &mut dh {
            for dkc in dk.iter_mut() {
                for (t, part) in dkc.chunks_mut(chunk).enumerate() {
                    dh_parts[t].push(part);
                }
            }
        }
        let jobs = self.omega.chunks(chunk).zip(h_parts).zip(dh_parts);
        let results: Vec<Result<()>> = if threads == 1 {
            jobs.map(|((f, mut hp), mut dp)| lines(&q, &dq, &dofs, f, &mut hp, &mut dp))
                .collect()
        } else {
            std::thread::scope(|scope| {
                let handles: Vec<_> = jobs
                    .map(|((f, mut hp), mut dp)| {
                        let (q, dq, dofs) = (&q, &dq, &dofs);
                        scope.spawn(move || lines(q, dq, dofs, f, &mut hp, &mut dp))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().expect("evaluation thread panicked"))
                    .collect()
            })
        };
        for r in results {
            r?;
        }
        Ok(Some((h, dh)))
    }

    /// Line by line from `Model::dynamic_system`: one LU per line, reused by every direction
    /// whose targets have analytic dZ/dp and dr/dp; the other directions go through
    /// `Model::frf_derivative` (central differences). The lines are split in blocks evaluated on
    /// the rayon pool and joined in line order: each line is computed alone, so the result has
    /// the same bits for any number of threads, and the first failing line's error is returned.
    fn generic(&self, model: &dyn Model, dirs: &[Direction<'_>]) -> Result<Evaluation> {
        use rayon::prelude::*;
        let nl = self.f_hz.len();
        let outputs = model.outputs();
        let dofs: Vec<usize> = self.positions.iter().map(|&p| outputs[p]).collect();
        let nc = dofs.len();
        let Some(&w0) = self.omega.first() else {
            return Ok((vec![Vec::new(); nc], vec![vec![Vec::new(); nc]; dirs.len()]));
        };
        let mut analytic = Vec::with_capacity(dirs.len());
        for d in dirs {
            let mut all = true;
            for t in d.targets {
                all &= model.dynamic_system_derivative(w0, t)?.is_some();
            }
            analytic.push(all);
        }
        let n = model.dynamic_system(w0)?.rhs.len();
        let line_block = GenericLines {
            model,
            dirs,
            analytic: &analytic,
            dofs: &dofs,
            n,
        };
        let blocks: Vec<Result<Evaluation>> = self
            .omega
            .par_chunks(GENERIC_BLOCK_LINES)
            .map(|w| line_block.evaluate(w))
            .collect();
        let mut h = vec![Vec::with_capacity(nl); nc];
        let mut dh = vec![vec![Vec::with_capacity(nl); nc]; dirs.len()];
        for block in blocks {
            let (bh, bdh) = block?;
            for (a, b) in h.iter_mut().zip(bh) {
                a.extend(b);
            }
            for (ak, bk) in dh.iter_mut().zip(bdh) {
                for (a, b) in ak.iter_mut().zip(bk) {
                    a.extend(b);
                }
            }
        }
        for (k, d) in dirs.iter().enumerate().filter(|(k, _)| !analytic[*k]) {
            for (t, &s) in d.targets.iter().zip(&d.slopes) {
                let dt = model.frf_derivative_at(&self.omega, t)?;
                for (c, &p) in self.positions.iter().enumerate() {
                    for (a, b) in dh[k][c].iter_mut().zip(&dt[p]) {
                        *a += b * s;
                    }
                }
            }
        }
        Ok((h, dh))
    }
}

/// Lines per block of the line-by-line evaluation: enough work per block to be worth a task.
const GENERIC_BLOCK_LINES: usize = 64;

/// What the line-by-line evaluation of one block of lines needs.
struct GenericLines<'a> {
    model: &'a dyn Model,
    dirs: &'a [Direction<'a>],
    /// Whether each direction has analytic dZ/dp and dr/dp.
    analytic: &'a [bool],
    dofs: &'a [usize],
    /// Size of the dynamic system.
    n: usize,
}

impl GenericLines<'_> {
    /// H and dH/dx of the analytic directions at the complex angular frequencies `omega` (zero
    /// for the other directions).
    fn evaluate(&self, omega: &[Complex64]) -> Result<Evaluation> {
        let zero = Complex64::new(0.0, 0.0);
        let (n, nl, nc) = (self.n, omega.len(), self.dofs.len());
        let mut h = vec![vec![zero; nl]; nc];
        let mut dh = vec![vec![vec![zero; nl]; nc]; self.dirs.len()];
        let mut lu = SmallLu::new(n);
        let mut x = vec![zero; n];
        let mut dz = vec![zero; n * n];
        let mut dr = vec![zero; n];
        for (line, &omega) in omega.iter().enumerate() {
            let f = hz(omega);
            let sys = self.model.dynamic_system(omega)?;
            for (i, xi) in x.iter_mut().enumerate() {
                for j in 0..n {
                    lu.a[i * n + j] = sys.z[(i, j)];
                }
                *xi = sys.rhs[i];
            }
            lu.factor_solve(&mut x, f)?;
            for (c, &dof) in self.dofs.iter().enumerate() {
                h[c][line] = x[dof];
            }
            for (k, d) in self
                .dirs
                .iter()
                .enumerate()
                .filter(|(k, _)| self.analytic[*k])
            {
                dz.fill(zero);
                dr.fill(zero);
                for (t, &slope) in d.targets.iter().zip(&d.slopes) {
                    let ds = self
                        .model
                        .dynamic_system_derivative(omega, t)?
                        .ok_or(Error::Singular { f_hz: f })?;
                    for i in 0..n {
                        for j in 0..n {
                            dz[i * n + j] += ds.z[(i, j)] * slope;
                        }
                        dr[i] += ds.rhs[i] * slope;
                    }
                }
                for i in 0..n {
                    let mut s = dr[i];
                    for j in 0..n {
                        s -= dz[i * n + j] * x[j];
                    }
                    dr[i] = s;
                }
                lu.solve(&mut dr);
                for (c, &dof) in self.dofs.iter().enumerate() {
                    dh[k][c][line] = dr[dof];
                }
            }
        }
        Ok((h, dh))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{Body, ChainDef, ChainModel, Link};
    use crate::material::Material;
    use crate::violin::{ViolinCoupling, ViolinMode};

    fn chain() -> ChainModel {
        let steel = Material::steel();
        ChainModel::new(ChainDef {
            bodies: vec![Body::with_mass("a", 3.35), Body::with_mass("b", 15.88)],
            links: vec![
                Link::wire("w1", steel.clone(), 0.7e-3, 0.151, 1, 0.01),
                Link::wire("w2", steel, 0.7e-3, 0.151, 3, 0.02),
            ],
            ..Default::default()
        })
        .unwrap()
    }

    fn max_rel(a: &[Vec<Complex64>], b: &[Vec<Complex64>]) -> f64 {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).norm() / y.norm().max(1e-300))
            .fold(0.0, f64::max)
    }

    /// The fast path agrees with `Model::frf` and `Model::frf_derivative`, and a model with
    /// violin coupling (not quadratic in ω) falls back to the generic path.
    #[test]
    fn fast_path_matches_model_frf_and_derivatives() {
        let m = chain();
        let f: Vec<f64> = (1..2000).map(|i| i as f64 * 0.7).collect();
        let ev = Evaluator::new(f.clone(), vec![1, 0]);
        let targets = ["w1.stiffness".to_string(), "w2.damping_ratio".to_string()];
        let dirs = stiffness_and_damping(&targets);
        fast_equals_generic(&ev, &m, &dirs);
        let mut v = m.clone();
        v.set_violin(
            "w1",
            ViolinCoupling {
                coupling: 0.05,
                modes: vec![ViolinMode {
                    frequency_hz: 700.0,
                    damping_ratio: 1e-3,
                }],
            },
        )
        .unwrap();
        assert!(
            ev.fast(&v, &dirs).unwrap().is_none(),
            "violin is not quadratic"
        );
        let (h, _) = ev.evaluate(&v, &dirs).unwrap();
        let direct = v.frf(&f).unwrap();
        assert!(max_rel(&h, &[direct[1].clone(), direct[0].clone()]) < 1e-12);
        // The line-by-line path: analytic violin derivatives, one LU per line for all
        // directions, against `Model::frf_derivative` target by target.
        let vt = [
            "violin.w1.coupling".to_string(),
            "violin.w1.1.frequency".to_string(),
            "w1.stiffness".to_string(),
        ];
        let vdirs: Vec<Direction> = (0..3)
            .map(|k| Direction {
                targets: &vt[k..k + 1],
                slopes: vec![1.5],
            })
            .collect();
        let (_, dh) = ev.evaluate(&v, &vdirs).unwrap();
        for (k, t) in vt.iter().enumerate() {
            let d = v.frf_derivative(&f, t).unwrap();
            let want: Vec<Vec<Complex64>> = [&d[1], &d[0]]
                .iter()
                .map(|c| c.iter().map(|z| z * 1.5).collect())
                .collect();
            let e = max_rel(&dh[k], &want);
            assert!(e < 1e-9, "{t}: {e:e}");
        }
    }

    /// A direction along each of `targets` (a stiffness, then a damping ratio).
    fn stiffness_and_damping(targets: &[String; 2]) -> [Direction<'_>; 2] {
        [
            Direction {
                targets: &targets[..1],
                slopes: vec![2.0],
            },
            Direction {
                targets: &targets[1..],
                slopes: vec![0.5],
            },
        ]
    }

    /// The fast path's evaluation, checked against the line-by-line one.
    fn fast_equals_generic(ev: &Evaluator, m: &dyn Model, dirs: &[Direction<'_>]) -> Evaluation {
        let fast = ev.fast(m, dirs).unwrap().expect("a chain is quadratic");
        let slow = ev.generic(m, dirs).unwrap();
        assert!(max_rel(&fast.0, &slow.0) < 1e-9, "H");
        for k in 0..dirs.len() {
            let e = max_rel(&fast.1[k], &slow.1[k]);
            assert!(e < 1e-7, "dH direction {k}: {e:e}");
        }
        fast
    }

    /// Lines seen through an exponential window (ω − iσ): the quadratic fast path continues to
    /// complex ω and agrees with the line-by-line path and with `Model::frf_at`; the window
    /// lowers and broadens the resonance peaks.
    #[test]
    fn windowed_lines_agree_between_the_paths() {
        let m = chain();
        let f: Vec<f64> = (1..2000).map(|i| i as f64 * 0.7).collect();
        let sigma: Vec<f64> = f
            .iter()
            .map(|&f| if f < 500.0 { 0.6 } else { 2.0 })
            .collect();
        let ev = Evaluator::windowed(f.clone(), &sigma, vec![1, 0]);
        let targets = ["w1.stiffness".to_string(), "w2.damping_ratio".to_string()];
        let dirs = stiffness_and_damping(&targets);
        let fast = fast_equals_generic(&ev, &m, &dirs);
        let omega: Vec<Complex64> = f
            .iter()
            .zip(&sigma)
            .map(|(&f, &s)| window_omega(f, s))
            .collect();
        let direct = m.frf_at(&omega).unwrap();
        assert!(max_rel(&fast.0, &[direct[1].clone(), direct[0].clone()]) < 1e-9);
        let steady = m.frf(&f).unwrap();
        let peak = |h: &[Complex64]| h.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!(
            peak(&direct[0]) < 0.9 * peak(&steady[0]),
            "the window lowers the peaks"
        );
    }
}
