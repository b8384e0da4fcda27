//! Products with the transpose of a tall Jacobian (m residuals ≫ n parameters): the normal
//! matrix JᵀJ and the gradient Jᵀr, by faer's blocked SIMD kernels (nalgebra's `tr_mul` takes
//! one dot product per entry, several times slower for m ≈ 4·10⁴).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::{DMatrix, DVector};

/// Aᵀ·B for column-major `a` (m × p) and `b` (m × q).
fn tr_mul(a: &[f64], b: &[f64], m: usize, p: usize, q: usize) -> Vec<f64> {
    let mut out = vec![0.0; p * q];
    let lhs = MatRef::from_column_major_slice(a, m, p).transpose();
    let rhs = MatRef::from_column_major_slice(b, m, q);
    let dst = MatMut::from_column_major_slice_mut(&mut out, p, q);
    matmul(dst, Accum::Replace, lhs, rhs, 1.0, Par::Seq);
    out
}

/// JᵀJ.
pub(crate) fn normal(j: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, n) = j.shape();
    DMatrix::from_vec(n, n, tr_mul(j.as_slice(), j.as_slice(), m, n, n))
}

/// Jᵀr.
pub(crate) fn gradient(j: &DMatrix<f64>, r: &DVector<f64>) -> DVector<f64> {
    let (m, n) = j.shape();
    DVector::from_vec(tr_mul(j.as_slice(), r.as_slice(), m, n, 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::assert_rel_close;
    use rand::{Rng, SeedableRng};

    /// Against nalgebra's reference products on a random 1000 × 5 Jacobian.
    #[test]
    fn products_match_nalgebra() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let j = DMatrix::from_fn(1000, 5, |_, _| rng.random_range(-1.0..1.0));
        let r = DVector::from_fn(1000, |_, _| rng.random_range(-1.0..1.0));
        let (a, want_a) = (normal(&j), j.tr_mul(&j));
        let (g, want_g) = (gradient(&j, &r), j.tr_mul(&r));
        for k in 0..5 {
            assert_rel_close(g[k], want_g[k], 1e-12, &format!("Jᵀr[{k}]"));
            for l in 0..5 {
                assert_rel_close(a[(k, l)], want_a[(k, l)], 1e-12, &format!("JᵀJ[{k}][{l}]"));
            }
        }
    }
}
