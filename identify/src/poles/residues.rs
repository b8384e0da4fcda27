//! Linear least-squares fit of the pole-residue model with upper and lower residuals.

use super::{BandData, PolesError, band_data};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// Result of [`fit_residues`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidueFit {
    /// `residues[o][r]`: residue of pole `r` on output `o`.
    pub residues: Vec<Vec<Complex64>>,
    /// Upper residual `U_o` per output (zero when not fitted).
    pub upper: Vec<Complex64>,
    /// Lower residual `L_o` per output, the model term being `−L_o/ω²` (zero when not fitted).
    pub lower: Vec<Complex64>,
    /// Relative weighted RMS misfit `‖w (H − Ĥ)‖ / ‖w H‖` per output.
    pub rel_error: Vec<f64>,
    /// Per pole, how far its term stands above the fit's noise: the largest weighted magnitude
    /// of `R/(iω − λ) + conj(R)/(iω − conj λ)` over the lines, over the RMS weighted residual
    /// (per real component) of the same output, the largest over the outputs.
    pub significance: Vec<f64>,
}

impl ResidueFit {
    /// The pole-residue model of every output at the lines `f_hz` (Hz):
    /// `Ĥ_o(ω) = Σ_r [R_or/(iω − λ_r) + R_or*/(iω − λ_r*)] + U_o − L_o/ω²`, with the poles
    /// `lambdas` the residues were fitted for (residual terms not fitted are zero), evaluated
    /// with the basis the fit used (`basis_row`).
    pub fn synthesize(&self, lambdas: &[Complex64], f_hz: &[f64]) -> Vec<Vec<Complex64>> {
        let mut row = Vec::new();
        let rows: Vec<Vec<Complex64>> = f_hz
            .iter()
            .map(|&f| {
                basis_row(
                    2.0 * std::f64::consts::PI * f,
                    lambdas,
                    true,
                    true,
                    &mut row,
                );
                row.clone()
            })
            .collect();
        self.residues
            .iter()
            .zip(self.upper.iter().zip(&self.lower))
            .map(|(residues, (upper, lower))| {
                // The real coefficients of the basis: Re and Im of every residue, then of U and L.
                let coefficients: Vec<f64> = residues
                    .iter()
                    .chain([upper, lower])
                    .flat_map(|c| [c.re, c.im])
                    .collect();
                rows.iter()
                    .map(|row| row.iter().zip(&coefficients).map(|(b, &x)| b * x).sum())
                    .collect()
            })
            .collect()
    }
}

/// Complex basis functions of the model at one line: for every pole the pair of columns whose
/// coefficients are `Re R` and `Im R`, then the residual terms.
pub(crate) fn basis_row(
    omega: f64,
    lambdas: &[Complex64],
    upper: bool,
    lower: bool,
    out: &mut Vec<Complex64>,
) {
    out.clear();
    let s = Complex64::new(0.0, omega);
    let i = Complex64::new(0.0, 1.0);
    for &l in lambdas {
        let a = 1.0 / (s - l);
        let b = 1.0 / (s - l.conj());
        out.push(a + b);
        out.push(i * (a - b));
    }
    if upper {
        out.push(Complex64::new(1.0, 0.0));
        out.push(i);
    }
    if lower {
        let v = -1.0 / (omega * omega);
        out.push(Complex64::new(v, 0.0));
        out.push(Complex64::new(0.0, v));
    }
}

/// Least squares `min ‖A x − b‖` with column scaling and an SVD.
pub(crate) fn lstsq(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let ncol = a.ncols();
    let scale: Vec<f64> = (0..ncol)
        .map(|j| {
            let n = a.column(j).norm();
            if n > 0.0 { 1.0 / n } else { 1.0 }
        })
        .collect();
    let mut as_ = a.clone();
    for (j, &sc) in scale.iter().enumerate() {
        as_.column_mut(j).scale_mut(sc);
    }
    let svd = as_.svd(true, true);
    let smax = svd.singular_values.max();
    let y = svd
        .solve(b, smax * 1e-13)
        .unwrap_or_else(|_| DVector::zeros(ncol));
    DVector::from_iterator(ncol, (0..ncol).map(|j| y[j] * scale[j]))
}

/// Real design matrix and right-hand side of one output.
pub(crate) fn design(
    f_hz: &[f64],
    h: &[Complex64],
    w: &[f64],
    lambdas: &[Complex64],
    upper: bool,
    lower: bool,
) -> (DMatrix<f64>, DVector<f64>) {
    let ncol = 2 * lambdas.len() + 2 * (upper as usize) + 2 * (lower as usize);
    let n = f_hz.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, ncol);
    let mut b = DVector::<f64>::zeros(2 * n);
    let mut row = Vec::with_capacity(ncol);
    for k in 0..n {
        let omega = 2.0 * std::f64::consts::PI * f_hz[k];
        basis_row(omega, lambdas, upper, lower, &mut row);
        for (j, v) in row.iter().enumerate() {
            a[(2 * k, j)] = w[k] * v.re;
            a[(2 * k + 1, j)] = w[k] * v.im;
        }
        b[2 * k] = w[k] * h[k].re;
        b[2 * k + 1] = w[k] * h[k].im;
    }
    (a, b)
}

/// Fits the residues of fixed poles on band data.
pub(crate) fn fit_band(
    data: &BandData,
    lambdas: &[Complex64],
    upper: bool,
    lower: bool,
) -> ResidueFit {
    let np = lambdas.len();
    let mut fit = ResidueFit {
        residues: Vec::new(),
        upper: Vec::new(),
        lower: Vec::new(),
        rel_error: Vec::new(),
        significance: vec![0.0; np],
    };
    for (h, w) in data.h.iter().zip(&data.w) {
        let (a, b) = design(&data.f_hz, h, w, lambdas, upper, lower);
        let x = if a.ncols() > 0 {
            lstsq(&a, &b)
        } else {
            DVector::zeros(0)
        };
        let res = if a.ncols() > 0 {
            &b - &a * &x
        } else {
            b.clone()
        };
        let bn = b.norm();
        fit.rel_error
            .push(if bn > 0.0 { res.norm() / bn } else { 0.0 });
        let dof = a.nrows().saturating_sub(a.ncols()).max(1) as f64;
        let noise = res.norm() / dof.sqrt();
        for (r, sig) in fit.significance.iter_mut().enumerate() {
            let (cr, ci) = (2 * r, 2 * r + 1);
            let peak = (0..a.nrows() / 2)
                .map(|k| {
                    let re = a[(2 * k, cr)] * x[cr] + a[(2 * k, ci)] * x[ci];
                    let im = a[(2 * k + 1, cr)] * x[cr] + a[(2 * k + 1, ci)] * x[ci];
                    re.hypot(im)
                })
                .fold(0.0, f64::max);
            let s = if noise > 0.0 {
                peak / noise
            } else {
                f64::INFINITY
            };
            *sig = sig.max(s);
        }
        fit.residues.push(
            (0..np)
                .map(|r| Complex64::new(x[2 * r], x[2 * r + 1]))
                .collect(),
        );
        let mut j = 2 * np;
        if upper {
            fit.upper.push(Complex64::new(x[j], x[j + 1]));
            j += 2;
        } else {
            fit.upper.push(Complex64::new(0.0, 0.0));
        }
        if lower {
            fit.lower.push(Complex64::new(x[j], x[j + 1]));
        } else {
            fit.lower.push(Complex64::new(0.0, 0.0));
        }
    }
    fit
}

/// Fits the residues (mode shapes) and the optional upper/lower residuals of given poles
/// (`Im λ > 0`, rad/s) on FRFs, in weighted linear least squares over the band.
///
/// The model is `H_o(ω) = Σ_r [R_or/(iω − λ_r) + R_or*/(iω − λ_r*)] + U_o − L_o/ω²`.
pub fn fit_residues(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    weights: Option<&[&[f64]]>,
    band_hz: Option<(f64, f64)>,
    poles: &[Complex64],
    upper_residual: bool,
    lower_residual: bool,
) -> Result<ResidueFit, PolesError> {
    let data = band_data(
        f_hz,
        frfs,
        weights.map(super::LineNoise::independent).as_ref(),
        band_hz,
        super::LscfWeighting::SignalToNoise,
    )?;
    Ok(fit_band(&data, poles, upper_residual, lower_residual))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Agreement of the fitted model with its noise-free data: the least squares solve in
    /// double precision, column-scaled.
    const EXACT: f64 = 1e-9;

    #[test]
    fn the_fitted_model_rebuilds_the_frf_it_was_fitted_to() {
        let pole = |f: f64, zeta: f64| {
            let w = 2.0 * std::f64::consts::PI * f;
            Complex64::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt())
        };
        let lambdas = [pole(12.0, 0.02), pole(31.0, 0.005)];
        let residues = [
            [Complex64::new(0.3, -2.0), Complex64::new(-0.1, 4.0)],
            [Complex64::new(1.0, 0.5), Complex64::new(0.2, -1.5)],
        ];
        let (upper, lower) = (
            [Complex64::new(1e-3, 0.0), Complex64::new(-2e-3, 1e-4)],
            [Complex64::new(50.0, 0.0), Complex64::new(-20.0, 5.0)],
        );
        let f: Vec<f64> = (0..400).map(|k| 5.0 + 0.1 * k as f64).collect();
        let truth = ResidueFit {
            residues: residues.iter().map(|r| r.to_vec()).collect(),
            upper: upper.to_vec(),
            lower: lower.to_vec(),
            rel_error: vec![0.0; 2],
            significance: vec![0.0; 2],
        };
        // The truth evaluated term by term, independently of `synthesize`.
        let h: Vec<Vec<Complex64>> = (0..2)
            .map(|o| {
                f.iter()
                    .map(|&fk| {
                        let w = 2.0 * std::f64::consts::PI * fk;
                        let s = Complex64::new(0.0, w);
                        let mut v = upper[o] - lower[o] / (w * w);
                        for (l, r) in lambdas.iter().zip(&residues[o]) {
                            v += r / (s - l) + r.conj() / (s - l.conj());
                        }
                        v
                    })
                    .collect()
            })
            .collect();
        let close = |rebuilt: Vec<Vec<Complex64>>, what: &str| {
            for (o, (got, want)) in rebuilt.iter().zip(&h).enumerate() {
                for (k, (g, w)) in got.iter().zip(want).enumerate() {
                    assert!(
                        (g - w).norm() <= EXACT * w.norm(),
                        "{what}, output {o} line {k}: {g} != {w}"
                    );
                }
            }
        };
        close(truth.synthesize(&lambdas, &f), "the true terms");
        let refs: Vec<&[Complex64]> = h.iter().map(Vec::as_slice).collect();
        let fit = fit_residues(&f, &refs, None, None, &lambdas, true, true).unwrap();
        close(fit.synthesize(&lambdas, &f), "the fitted terms");
    }
}
