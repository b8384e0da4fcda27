//! The workspace's FFTs: cached plans and the few transforms the spectral, decay and simulation
//! code needs.
//!
//! # Conventions
//!
//! - **Forward:** `X[k] = Σ_j x[j] e^{−2πijk/n}`, unnormalised (numpy's `fft`/`rfft`).
//! - **Inverse:** `x[j] = (1/n) Σ_k X[k] e^{+2πijk/n}` for [`irfft`] (numpy's `irfft`), where the
//!   `1/n` is one multiplication of every output sample by `1/n` after the transform; the
//!   `*_unnormalised` transforms leave the `1/n` out (callers that scale the spectrum before the
//!   transform use those).
//! - **Order:** a real transform of length `n` has the `n/2 + 1` one-sided lines `k = 0..=n/2`,
//!   DC first (for even `n` the last one is Nyquist). A complex transform keeps all `n` lines in
//!   natural order: `k = 0..n`, the negative frequencies `k − n` in the upper half.
//! - **Real inverse input:** the imaginary parts of DC and, for even `n`, Nyquist are ignored
//!   (taken as 0), as the spectrum of a real signal has none.
//!
//! # Plans
//!
//! A plan (twiddle factors and the factorisation of `n`) is built the first time a length is
//! transformed and kept for the process's lifetime: one cache per kind (real forward, real
//! inverse, complex forward, complex inverse), keyed by length, shared by every thread. Each plan
//! is made by a planner of its own: a planner that has already planned other lengths may build a
//! length from the sub-plans it holds, so the algorithm (and the last bits of the result) would
//! depend on which lengths the thread transformed before, which is a matter of scheduling. The
//! plans themselves are read-only and usable from any thread; the same length always gets the
//! same algorithm, so a transform gives the same bits on every thread and in every run.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

/// A process-wide cache of plans by length.
struct PlanCache<T: ?Sized>(OnceLock<Mutex<HashMap<usize, Arc<T>>>>);

impl<T: ?Sized> PlanCache<T> {
    const fn new() -> Self {
        Self(OnceLock::new())
    }

    /// The plan of length `n`, made by `make` the first time.
    fn get(&self, n: usize, make: impl FnOnce() -> Arc<T>) -> Arc<T> {
        let map = self.0.get_or_init(|| Mutex::new(HashMap::new()));
        // A poisoned lock only means another thread panicked while planning: the map itself is
        // still consistent (a plan is inserted whole or not at all).
        let mut map = map.lock().unwrap_or_else(|e| e.into_inner());
        map.entry(n).or_insert_with(make).clone()
    }
}

static REAL_FORWARD: PlanCache<dyn RealToComplex<f64>> = PlanCache::new();
static REAL_INVERSE: PlanCache<dyn ComplexToReal<f64>> = PlanCache::new();
static COMPLEX_FORWARD: PlanCache<dyn Fft<f64>> = PlanCache::new();
static COMPLEX_INVERSE: PlanCache<dyn Fft<f64>> = PlanCache::new();

/// The cached real forward plan of length `n`.
pub(crate) fn real_forward_plan(n: usize) -> Arc<dyn RealToComplex<f64>> {
    REAL_FORWARD.get(n, || RealFftPlanner::new().plan_fft_forward(n))
}

/// The cached real inverse plan of length `n`.
fn real_inverse_plan(n: usize) -> Arc<dyn ComplexToReal<f64>> {
    REAL_INVERSE.get(n, || RealFftPlanner::new().plan_fft_inverse(n))
}

/// The cached complex plan of length `n`, forward or inverse.
fn complex_plan(n: usize, forward: bool) -> Arc<dyn Fft<f64>> {
    if forward {
        COMPLEX_FORWARD.get(n, || FftPlanner::new().plan_fft_forward(n))
    } else {
        COMPLEX_INVERSE.get(n, || FftPlanner::new().plan_fft_inverse(n))
    }
}

/// The one-sided spectrum (`n/2 + 1` lines) of `x` zero-padded to `n` samples (no lines for
/// `n = 0`).
///
/// # Panics
/// If `n < x.len()`.
pub fn rfft(x: &[f64], n: usize) -> Vec<Complex64> {
    assert!(
        n >= x.len(),
        "rfft: length {n} is shorter than the record ({} samples)",
        x.len()
    );
    if n == 0 {
        return Vec::new();
    }
    let plan = real_forward_plan(n);
    let mut input = vec![0.0; n];
    input[..x.len()].copy_from_slice(x);
    let mut out = plan.make_output_vec();
    plan.process(&mut input, &mut out)
        .expect("buffers sized by the plan");
    out
}

/// The real signal of length `n` whose one-sided spectrum is `spectrum` (`n/2 + 1` lines),
/// with the `1/n` applied after the transform.
///
/// # Panics
/// If `spectrum.len() != n/2 + 1` (for `n > 0`).
pub fn irfft(spectrum: Vec<Complex64>, n: usize) -> Vec<f64> {
    let mut out = irfft_unnormalised(spectrum, n);
    let scale = 1.0 / n as f64;
    out.iter_mut().for_each(|v| *v *= scale);
    out
}

/// [`irfft`] without the `1/n`: `x[j] = Σ_k X[k] e^{+2πijk/n}` over the full (Hermitian)
/// spectrum.
///
/// # Panics
/// If `spectrum.len() != n/2 + 1` (for `n > 0`).
pub fn irfft_unnormalised(mut spectrum: Vec<Complex64>, n: usize) -> Vec<f64> {
    if n == 0 {
        return Vec::new();
    }
    assert_eq!(
        spectrum.len(),
        n / 2 + 1,
        "irfft: a length-{n} signal has n/2 + 1 lines"
    );
    let plan = real_inverse_plan(n);
    let mut out = vec![0.0; n];
    // The only error left once the lengths are right says that DC or Nyquist had an imaginary
    // part, which the transform has then ignored, as documented.
    let _ = plan.process(&mut spectrum, &mut out);
    out
}

/// In-place complex forward transform, unnormalised, natural order.
pub(crate) fn fft_in_place(buf: &mut [Complex64]) {
    if !buf.is_empty() {
        complex_plan(buf.len(), true).process(buf);
    }
}

/// In-place complex inverse transform without the `1/n`, natural order.
pub(crate) fn ifft_unnormalised_in_place(buf: &mut [Complex64]) {
    if !buf.is_empty() {
        complex_plan(buf.len(), false).process(buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{assert_complex_close_to_max, naive_dft, random_signal};

    /// Error of a transform relative to its largest line: a few ulps times log n.
    const FFT_TOL: f64 = 1e-13;

    /// Lengths covering odd, even, prime and power-of-two sizes.
    const LENGTHS: [usize; 10] = [1, 2, 3, 8, 15, 17, 64, 97, 100, 256];

    /// The naive inverse DFT `(1/n) Σ X[k] e^{+2πijk/n}` over all `n` lines.
    fn naive_idft(spectrum: &[Complex64]) -> Vec<Complex64> {
        let n = spectrum.len();
        (0..n)
            .map(|j| {
                spectrum
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let ph = 2.0 * std::f64::consts::PI * ((j * k) % n) as f64 / n as f64;
                        c * Complex64::from_polar(1.0, ph)
                    })
                    .sum::<Complex64>()
                    / n as f64
            })
            .collect()
    }

    fn real(x: &[f64]) -> Vec<Complex64> {
        x.iter().map(|&v| Complex64::new(v, 0.0)).collect()
    }

    #[test]
    fn rfft_is_the_first_half_of_the_naive_dft() {
        for n in LENGTHS {
            let x = random_signal(n, 11 + n as u64);
            let reference = naive_dft(&x);
            let got = rfft(&x, n);
            assert_eq!(got.len(), n / 2 + 1, "n = {n}");
            assert_complex_close_to_max(&got, &reference[..n / 2 + 1], FFT_TOL, &format!("n={n}"));
        }
    }

    #[test]
    fn rfft_zero_pads_to_the_requested_length() {
        for (len, n) in [(5usize, 8usize), (10, 17), (60, 97), (1, 2), (0, 4)] {
            let x = random_signal(len, 3 + n as u64);
            let mut padded = x.clone();
            padded.resize(n, 0.0);
            let reference = naive_dft(&padded);
            let got = rfft(&x, n);
            assert_complex_close_to_max(
                &got,
                &reference[..n / 2 + 1],
                FFT_TOL,
                &format!("{len} samples padded to {n}"),
            );
        }
    }

    #[test]
    fn irfft_is_the_naive_inverse_and_undoes_rfft() {
        for n in LENGTHS {
            let x = random_signal(n, 29 + n as u64);
            let full = naive_dft(&x);
            let back = irfft(full[..n / 2 + 1].to_vec(), n);
            let reference = naive_idft(&full);
            let re: Vec<f64> = reference.iter().map(|c| c.re).collect();
            assert_complex_close_to_max(&real(&back), &real(&re), FFT_TOL, &format!("n={n}"));
            assert_complex_close_to_max(&real(&back), &real(&x), FFT_TOL, &format!("n={n}"));
            let unnormalised = irfft_unnormalised(rfft(&x, n), n);
            for (u, b) in unnormalised.iter().zip(&back) {
                assert!((u / n as f64 - b).abs() <= FFT_TOL * n as f64, "n={n}");
            }
        }
    }

    #[test]
    fn irfft_ignores_the_imaginary_part_of_dc_and_nyquist() {
        for n in [8usize, 9] {
            let x = random_signal(n, 5);
            let mut spectrum = rfft(&x, n);
            spectrum[0].im = 1.0;
            let last = spectrum.len() - 1;
            if n % 2 == 0 {
                spectrum[last].im = -2.0;
            }
            let back = irfft(spectrum, n);
            assert_complex_close_to_max(&real(&back), &real(&x), FFT_TOL, &format!("n={n}"));
        }
    }

    #[test]
    fn complex_transforms_match_the_naive_dft() {
        for n in LENGTHS {
            let re = random_signal(n, 41 + n as u64);
            let im = random_signal(n, 43 + n as u64);
            let z: Vec<Complex64> = re
                .iter()
                .zip(&im)
                .map(|(&a, &b)| Complex64::new(a, b))
                .collect();
            // DFT of a complex signal from the naive real DFTs of its parts.
            let (dr, di) = (naive_dft(&re), naive_dft(&im));
            let reference: Vec<Complex64> = dr
                .iter()
                .zip(&di)
                .map(|(a, b)| a + Complex64::i() * b)
                .collect();
            let mut buf = z.clone();
            fft_in_place(&mut buf);
            assert_complex_close_to_max(&buf, &reference, FFT_TOL, &format!("forward n={n}"));
            let expected: Vec<Complex64> = naive_idft(&reference)
                .iter()
                .map(|c| c * n as f64)
                .collect();
            ifft_unnormalised_in_place(&mut buf);
            assert_complex_close_to_max(&buf, &expected, FFT_TOL, &format!("inverse n={n}"));
        }
    }

    #[test]
    fn a_plan_gives_the_same_bits_on_every_thread() {
        let x = random_signal(1000, 17);
        let here = rfft(&x, 1024);
        let there = std::thread::spawn(move || rfft(&x, 1024)).join().unwrap();
        assert_eq!(here, there);
    }

    /// A length's transform has the same bits whichever lengths a thread transformed before:
    /// rustfft's and realfft's planners build some lengths from the sub-plans they already hold
    /// (with a planner that had planned 215, 144, 864, 430, 432, 12800, 6400 and 1280 first, 431
    /// came out different in its last bits, as did 432, 643, 1103, 1139 and 1153), so per-thread
    /// planners made the results depend on scheduling.
    #[test]
    fn a_transform_does_not_depend_on_the_lengths_planned_before() {
        for n in [431usize, 432, 643, 1103] {
            let x = random_signal(n, 3 + n as u64);
            let alone = {
                let x = x.clone();
                std::thread::spawn(move || rfft(&x, n)).join().unwrap()
            };
            let after_others = {
                let x = x.clone();
                std::thread::spawn(move || {
                    for m in [n / 2, n / 3 + 1, 2 * n + 2, n - 1, n + 1, 12800, 6400, 1280] {
                        rfft(&vec![1.0; m], m);
                    }
                    rfft(&x, n)
                })
                .join()
                .unwrap()
            };
            assert!(alone == after_others, "n = {n}: the bits differ");
            let back_alone = irfft(alone.clone(), n);
            let back_after = std::thread::spawn(move || {
                for m in [n / 2, 2 * n + 2, n + 1] {
                    irfft(vec![Complex64::new(1.0, 0.0); m / 2 + 1], m);
                }
                irfft(after_others, n)
            })
            .join()
            .unwrap();
            assert!(
                back_alone == back_after,
                "inverse, n = {n}: the bits differ"
            );
        }
    }
}
