//! LSCF common-denominator fit with the reduced normal equations (see the module docs).

use super::{BandData, PolesConfig, PolesError};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Poles of one model order.
pub(crate) struct OrderPoles {
    /// Model order.
    pub order: usize,
    /// Continuous poles with `Im λ > 0`.
    pub lambdas: Vec<Complex64>,
    /// The mode shape of each pole, one value per output: the numerator `N_o(z_r)` at the
    /// pole's root. The residue of output `o` is `N_o(z_r) / A'(z_r)` (in z), and the factor
    /// `1/A'(z_r)` is common to the outputs, so these are the residues up to one complex factor
    /// per pole: what the modal assurance criterion compares.
    pub shapes: Vec<Vec<Complex64>>,
}

/// Toeplitz sequences of one output, for lags `−n..=n` (index `m + n`).
struct Sequences {
    r: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
}

fn sequences(z: &[Complex64], h: &[Complex64], w: &[f64], n: usize) -> Sequences {
    let len = 2 * n + 1;
    let mut r = vec![Complex64::new(0.0, 0.0); len];
    let mut s = vec![Complex64::new(0.0, 0.0); len];
    let mut t = vec![Complex64::new(0.0, 0.0); len];
    for k in 0..z.len() {
        let w2 = w[k] * w[k];
        if w2 == 0.0 {
            continue;
        }
        let a = Complex64::new(w2, 0.0);
        let b = -h[k] * w2;
        let c = Complex64::new(w2 * h[k].norm_sqr(), 0.0);
        // z^m for m = 0..=n; negative lags are the conjugates.
        let mut zm = Complex64::new(1.0, 0.0);
        let zc = z[k].conj();
        let mut zmc = Complex64::new(1.0, 0.0);
        for m in 0..=n {
            r[n + m] += a * zm;
            s[n + m] += b * zm;
            t[n + m] += c * zm;
            if m > 0 {
                r[n - m] += a * zmc;
                s[n - m] += b * zmc;
                t[n - m] += c * zmc;
            }
            zm *= z[k];
            zmc *= zc;
        }
    }
    Sequences {
        r: r.iter().map(|v| v.re).collect(),
        s: s.iter().map(|v| v.re).collect(),
        t: t.iter().map(|v| v.re).collect(),
    }
}

fn toeplitz(seq: &[f64], nmax: usize, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n + 1, n + 1, |i, j| {
        seq[(nmax as isize + j as isize - i as isize) as usize]
    })
}

/// Roots of the real polynomial `Σ_j a_j x^j` with `a_n = 1` (companion matrix eigenvalues).
fn poly_roots(a: &[f64]) -> Vec<Complex64> {
    let n = a.len() - 1;
    if n == 0 {
        return Vec::new();
    }
    let mut c = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        c[(i, n - 1)] = -a[i];
    }
    c.complex_eigenvalues().iter().copied().collect()
}

/// The polynomial coefficients of order `n` from the reduced normal equations, or `None` when
/// they are singular.
struct Coefficients {
    /// The denominator `α_0 … α_n`, with `α_n = 1`.
    alpha: Vec<f64>,
    /// The numerator `β_o0 … β_on` of every output: `β_o = −R_o⁻¹ S_o α`.
    beta: Vec<Vec<f64>>,
}

fn coefficients(seqs: &[Sequences], nmax: usize, n: usize) -> Option<Coefficients> {
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    // R_o⁻¹ S_o of every output, kept for the numerators.
    let mut xs = Vec::with_capacity(seqs.len());
    for sq in seqs {
        let r = toeplitz(&sq.r, nmax, n);
        let s = toeplitz(&sq.s, nmax, n);
        let t = toeplitz(&sq.t, nmax, n);
        let x = r.cholesky()?.solve(&s);
        m += t - s.transpose() * &x;
        xs.push(x);
    }
    // Constraint α_n = 1: M[0..n, 0..n] α = −M[0..n, n].
    let maa = m.view((0, 0), (n, n)).into_owned();
    let rhs: DVector<f64> = -m.view((0, n), (n, 1)).column(0).into_owned();
    let alpha = match maa.clone().cholesky() {
        Some(c) => c.solve(&rhs),
        None => maa.lu().solve(&rhs)?,
    };
    let mut alpha: Vec<f64> = alpha.iter().copied().collect();
    alpha.push(1.0);
    let a = DVector::from_column_slice(&alpha);
    let beta = xs
        .iter()
        .map(|x| (-(x * &a)).iter().copied().collect())
        .collect();
    Some(Coefficients { alpha, beta })
}

/// `Σ_j c_j z^j` by Horner's rule.
fn polyval(c: &[f64], z: Complex64) -> Complex64 {
    c.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &cj| acc * z + cj)
}

/// Runs LSCF for every order and returns the poles with `Im λ > 0`. Orders above the first
/// whose normal equations are singular are not evaluated.
pub(crate) fn lscf_orders(
    data: &BandData,
    cfg: &PolesConfig,
) -> Result<Vec<OrderPoles>, PolesError> {
    let f_max = *data.f_hz.last().unwrap_or(&1.0);
    let dt = 1.0 / (2.0 * f_max);
    let z: Vec<Complex64> = data
        .f_hz
        .iter()
        .map(|&f| Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * f * dt))
        .collect();
    let nmax = cfg.max_order;
    let seqs: Vec<Sequences> = data
        .h
        .iter()
        .zip(&data.w_lscf)
        .map(|(h, w)| sequences(&z, h, w, nmax))
        .collect();
    let mut out = Vec::new();
    let mut n = cfg.min_order;
    while n <= nmax {
        let Some(c) = coefficients(&seqs, nmax, n) else {
            // The data no longer determine a polynomial this long (too few lines, or a basis
            // too ill-conditioned): the higher orders are not evaluated. Only a failure at the
            // lowest order is an error.
            if out.is_empty() {
                return Err(PolesError::Singular { order: n });
            }
            break;
        };
        let roots: Vec<Complex64> = poly_roots(&c.alpha)
            .into_iter()
            .filter(|zr| zr.im > 0.0 && zr.norm() > 0.0)
            .collect();
        let shapes = roots
            .iter()
            .map(|&zr| c.beta.iter().map(|b| polyval(b, zr)).collect())
            .collect();
        let lambdas = roots.iter().map(|zr| zr.ln() / dt).collect();
        out.push(OrderPoles {
            order: n,
            lambdas,
            shapes,
        });
        n += cfg.order_step;
    }
    Ok(out)
}
