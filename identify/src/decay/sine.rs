//! Nonlinear damped-sine fit `y(t) = A e^{−σt} cos(ωt + φ) + c` by Levenberg–Marquardt with an
//! analytic Jacobian.

use nalgebra::{DMatrix, DVector, Matrix5, Vector5};
use realfft::RealFftPlanner;

/// Result of the damped-sine fit.
pub(crate) struct SineFit {
    /// `[A, σ, ω, φ, c]`.
    pub p: Vector5<f64>,
    /// Covariance of the parameters, corrected for coloured residuals.
    pub cov: Matrix5<f64>,
    /// `SS_res / SS_tot`.
    pub unexplained: f64,
}

fn model_and_jacobian(p: &Vector5<f64>, t: &[f64], j: Option<&mut DMatrix<f64>>) -> Vec<f64> {
    let (a, s, w, ph, c) = (p[0], p[1], p[2], p[3], p[4]);
    let mut y = Vec::with_capacity(t.len());
    match j {
        Some(j) => {
            for (i, &ti) in t.iter().enumerate() {
                let e = (-s * ti).exp();
                let (sn, cs) = (w * ti + ph).sin_cos();
                y.push(a * e * cs + c);
                j[(i, 0)] = e * cs;
                j[(i, 1)] = -ti * a * e * cs;
                j[(i, 2)] = -ti * a * e * sn;
                j[(i, 3)] = -a * e * sn;
                j[(i, 4)] = 1.0;
            }
        }
        None => {
            for &ti in t {
                let e = (-s * ti).exp();
                y.push(a * e * (w * ti + ph).cos() + c);
            }
        }
    }
    y
}

/// Ratio of the residual power near the carrier to its mean power: the factor by which a white
/// noise covariance understates the variance when the residual is coloured (e.g. band-passed).
/// The band is ±max(8 bins, 3·σ/(2π)) around `ω/2π`.
fn spectral_inflation(r: &[f64], fs: f64, omega: f64, sigma: f64) -> f64 {
    let n = r.len();
    if n < 32 {
        return 1.0;
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut input = r.to_vec();
    let mut spec = fft.make_output_vec();
    if fft.process(&mut input, &mut spec).is_err() {
        return 1.0;
    }
    let p: Vec<f64> = spec.iter().map(|v| v.norm_sqr()).collect();
    let mean = p[1..].iter().sum::<f64>() / (p.len() - 1) as f64;
    if mean.is_nan() || mean <= 0.0 {
        return 1.0;
    }
    let df = fs / n as f64;
    let kc = omega / (2.0 * std::f64::consts::PI) / df;
    let half = (3.0 * sigma / (2.0 * std::f64::consts::PI) / df).max(8.0);
    let lo = (kc - half).floor().max(1.0) as usize;
    let hi = ((kc + half).ceil() as usize).min(p.len() - 1);
    if lo > hi {
        return 1.0;
    }
    let near = p[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
    near / mean
}

/// Fits the damped sine to `y` sampled at `fs` (time zero at the first sample), seeded with
/// `(σ, ω)`; amplitude, phase and offset seeds come from a linear least-squares solve.
pub(crate) fn fit_damped_sine(y: &[f64], fs: f64, sigma0: f64, omega0: f64) -> Option<SineFit> {
    let n = y.len();
    if n < 16 {
        return None;
    }
    let t: Vec<f64> = (0..n).map(|i| i as f64 / fs).collect();
    // Linear seed: y ≈ e^{−σt}(a cos ωt + b sin ωt) + c.
    let mut a = DMatrix::<f64>::zeros(n, 3);
    for (i, &ti) in t.iter().enumerate() {
        let e = (-sigma0 * ti).exp();
        let (sn, cs) = (omega0 * ti).sin_cos();
        a[(i, 0)] = e * cs;
        a[(i, 1)] = e * sn;
        a[(i, 2)] = 1.0;
    }
    let b = DVector::from_column_slice(y);
    let x = (a.transpose() * &a)
        .cholesky()?
        .solve(&(a.transpose() * &b));
    let mut p = Vector5::new(x[0].hypot(x[1]), sigma0, omega0, (-x[1]).atan2(x[0]), x[2]);
    let cost_of = |p: &Vector5<f64>| -> f64 {
        model_and_jacobian(p, &t, None)
            .iter()
            .zip(y)
            .map(|(m, v)| (v - m).powi(2))
            .sum()
    };
    let mut cost = cost_of(&p);
    let mut mu = 1e-3;
    let mut j = DMatrix::<f64>::zeros(n, 5);
    for _ in 0..100 {
        let m = model_and_jacobian(&p, &t, Some(&mut j));
        let r = DVector::from_iterator(n, m.iter().zip(y).map(|(m, v)| v - m));
        let jtj: Matrix5<f64> = (j.transpose() * &j).fixed_view::<5, 5>(0, 0).into_owned();
        let g: Vector5<f64> = (j.transpose() * &r).fixed_rows::<5>(0).into_owned();
        let mut accepted = false;
        for _ in 0..16 {
            let mut aa = jtj;
            for d in 0..5 {
                aa[(d, d)] += mu * jtj[(d, d)].max(1e-300);
            }
            let Some(ch) = aa.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let step = ch.solve(&g);
            let pn = p + step;
            let cn = cost_of(&pn);
            if cn.is_finite() && cn <= cost {
                let rel = (cost - cn) / cost.max(1e-300);
                p = pn;
                cost = cn;
                mu = (mu / 3.0).max(1e-15);
                accepted = true;
                if rel < 1e-14 {
                    mu = -1.0;
                }
                break;
            }
            mu *= 4.0;
        }
        if !accepted || mu < 0.0 {
            break;
        }
    }
    if p[0] < 0.0 {
        p[0] = -p[0];
        p[3] += std::f64::consts::PI;
    }
    let m = model_and_jacobian(&p, &t, Some(&mut j));
    let r: Vec<f64> = m.iter().zip(y).map(|(m, v)| v - m).collect();
    let ss: f64 = r.iter().map(|v| v * v).sum();
    let ym = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - ym).powi(2)).sum();
    let jtj: Matrix5<f64> = (j.transpose() * &j).fixed_view::<5, 5>(0, 0).into_owned();
    // Scale for a well-conditioned inverse.
    let d: Vector5<f64> = Vector5::from_fn(|i, _| 1.0 / jtj[(i, i)].max(1e-300).sqrt());
    let scaled = Matrix5::from_fn(|i, k| jtj[(i, k)] * d[i] * d[k]);
    let inv = scaled.try_inverse()?;
    let s2 = ss / (n as f64 - 5.0);
    let infl = spectral_inflation(&r, fs, p[2], p[1]);
    let cov = Matrix5::from_fn(|i, k| inv[(i, k)] * d[i] * d[k] * s2 * infl);
    Some(SineFit {
        p,
        cov,
        unexplained: if sst > 0.0 { ss / sst } else { 1.0 },
    })
}
