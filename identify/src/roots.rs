//! Root finding and one-dimensional minimisation.
//!
//! Real roots use Brent's method (inverse quadratic interpolation with bisection fallback) on an
//! interval with a sign change, so it never leaves the bracket. Complex roots of an analytic
//! function near a good start use Newton's method ([`newton_complex`]). Minima use golden-section
//! search on an interval assumed unimodal (the caller first scans to find that interval).

use num_complex::Complex64;

use crate::error::{Error, Result};

/// Finds a root of `f` in `[lo, hi]`, where `f(lo)` and `f(hi)` have opposite signs (or one is
/// zero), to an absolute tolerance `tol` in x.
pub fn brent_root(f: impl Fn(f64) -> f64, lo: f64, hi: f64, tol: f64) -> Result<f64> {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f(a), f(b));
    if fa == 0.0 {
        return Ok(a);
    }
    if fb == 0.0 {
        return Ok(b);
    }
    if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
        return Err(Error::Root {
            lo,
            hi,
            reason: format!("no sign change (f(lo) = {fa:e}, f(hi) = {fb:e})"),
        });
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = d;
            }
        } else {
            d = m;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
    }
    Err(Error::Root {
        lo,
        hi,
        reason: "no convergence in 200 iterations".into(),
    })
}

/// A root of the analytic function `g` by Newton's method from `z0`, the derivative a central
/// difference of step `1e-7·|z|` (exact to O(h²) for an analytic function); stops when a step
/// is below `tol·|z|`. `None` when `g` fails, the derivative vanishes or the iteration has not
/// settled within 50 steps.
pub fn newton_complex(
    g: impl Fn(Complex64) -> Option<Complex64>,
    z0: Complex64,
    tol: f64,
) -> Option<Complex64> {
    let mut z = z0;
    for _ in 0..50 {
        let h = 1e-7 * z.norm().max(f64::MIN_POSITIVE);
        let v = g(z)?;
        let d = (g(z + h)? - g(z - h)?) / (2.0 * h);
        if !(d.is_finite() && d.norm() > 0.0) {
            return None;
        }
        let step = v / d;
        z -= step;
        if !z.is_finite() {
            return None;
        }
        if step.norm() <= tol * z.norm() {
            return Some(z);
        }
    }
    None
}

/// Minimises `f` on `[lo, hi]` by golden-section search to an absolute tolerance `tol` in x.
/// Returns `(x_min, f(x_min))`.
pub fn golden_section_min(f: impl Fn(f64) -> f64, lo: f64, hi: f64, tol: f64) -> (f64, f64) {
    let invphi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - invphi * (b - a);
    let mut x2 = a + invphi * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    while (b - a).abs() > tol {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - invphi * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + invphi * (b - a);
            f2 = f(x2);
        }
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_abs_close;

    #[test]
    fn newton_finds_complex_roots_from_nearby_starts() {
        // z² + 2z + 5 = 0: z = −1 ± 2i.
        let g = |z: Complex64| Some(z * z + 2.0 * z + 5.0);
        let r = newton_complex(g, Complex64::new(-0.8, 1.7), 1e-14).unwrap();
        assert_abs_close(r.re, -1.0, 1e-12, "re");
        assert_abs_close(r.im, 2.0, 1e-12, "im");
        // A function without a root, and one that fails, give none.
        assert!(newton_complex(|z| Some(z.exp()), Complex64::new(0.0, 1.0), 1e-14).is_none());
        assert!(newton_complex(|_| None, Complex64::new(0.0, 1.0), 1e-14).is_none());
    }

    #[test]
    fn brent_finds_cubic_root_and_refuses_no_bracket() {
        let r = brent_root(|x| x * x * x - 2.0 * x - 5.0, 2.0, 3.0, 1e-14).unwrap();
        assert_abs_close(r, 2.094_551_481_542_326_5, 1e-12, "Wallis root");
        assert!(brent_root(|x| x * x + 1.0, -1.0, 1.0, 1e-12).is_err());
    }

    #[test]
    fn golden_section_finds_parabola_minimum() {
        let (x, fx) = golden_section_min(|x| (x - 0.3).powi(2) + 1.0, -1.0, 2.0, 1e-10);
        // A smooth minimum is only located to about √ε in x: f is flat there.
        assert_abs_close(x, 0.3, 1e-7, "x_min");
        assert_abs_close(fx, 1.0, 1e-15, "f_min");
    }
}
