//! The validated, reusable Welch plan: FFT plan, window, scale factors and frequency axis.

use std::sync::Arc;

use num_complex::Complex64;
use realfft::RealToComplex;

use crate::config::{AnalysisConfig, Detrend, Scaling};
use crate::error::Error;
use crate::fft::real_forward_plan;
use crate::statistics::LaneSum;
use crate::window::effective_averages;

/// A validated [`AnalysisConfig`] with everything that does not depend on the data computed once:
/// the real FFT plan, the window samples, the scale factor and the frequency axis.
///
/// Cloning is cheap (the FFT plan is shared).
#[derive(Clone)]
pub struct SpectralPlan {
    config: AnalysisConfig,
    overlap_samples: usize,
    step: usize,
    window: Vec<f64>,
    scale: f64,
    f_hz: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
}

impl std::fmt::Debug for SpectralPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectralPlan")
            .field("config", &self.config)
            .field("overlap_samples", &self.overlap_samples)
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

/// Scratch memory for [`SpectralPlan::process_segment_with_scratch`]: the time-domain working
/// buffer and the FFT's own scratch. Make one per thread with [`SpectralPlan::make_scratch`].
#[derive(Debug, Clone)]
pub struct SegmentScratch {
    pub(crate) input: Vec<f64>,
    fft: Vec<Complex64>,
}

impl SpectralPlan {
    /// Validates `config` and builds the plan.
    ///
    /// Errors name the parameter, e.g. "overlap (8192 samples) must be less than segment_len (8192)".
    pub fn new(config: &AnalysisConfig) -> Result<SpectralPlan, Error> {
        let n = config.segment_len;
        let overlap_samples = config.validate()?;
        let window = config.window.samples(n);
        let s1: f64 = window.iter().sum();
        let s2: f64 = window.iter().map(|w| w * w).sum();
        let scale = match config.scaling {
            Scaling::Density => 1.0 / (config.sample_rate_hz * s2),
            Scaling::Spectrum => 1.0 / (s1 * s1),
        };
        let df = config.sample_rate_hz / n as f64;
        let f_hz = (0..n / 2 + 1).map(|k| k as f64 * df).collect();
        let fft = real_forward_plan(n);
        Ok(SpectralPlan {
            config: *config,
            overlap_samples,
            step: n - overlap_samples,
            window,
            scale,
            f_hz,
            fft,
        })
    }

    /// The configuration the plan was built from.
    pub fn config(&self) -> &AnalysisConfig {
        &self.config
    }

    /// Segment (and FFT) length in samples.
    pub fn segment_len(&self) -> usize {
        self.config.segment_len
    }

    /// Overlap between consecutive segments, in samples.
    pub fn overlap_samples(&self) -> usize {
        self.overlap_samples
    }

    /// Distance between the starts of consecutive segments, in samples.
    pub fn step(&self) -> usize {
        self.step
    }

    /// Number of one-sided frequency lines, `segment_len / 2 + 1`.
    pub fn n_bins(&self) -> usize {
        self.f_hz.len()
    }

    /// Frequency of each line in Hz (`k · fs / n`).
    pub fn f_hz(&self) -> &[f64] {
        &self.f_hz
    }

    /// The window samples.
    pub fn window(&self) -> &[f64] {
        &self.window
    }

    /// The scale applied to `conj(X)·Y` before one-sided doubling: `1/(fs Σw²)` (density) or
    /// `1/(Σw)²` (spectrum).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Number of whole segments in a record of `n_samples` (scipy's `(n − noverlap) // step`);
    /// trailing samples that do not fill a segment are not used.
    pub fn n_segments(&self, n_samples: usize) -> usize {
        if n_samples < self.config.segment_len {
            0
        } else {
            (n_samples - self.overlap_samples) / self.step
        }
    }

    /// Effective number of independent averages for `n_segments` segments under this plan's
    /// window and overlap (Welch 1967; see the crate docs).
    pub fn effective_averages(&self, n_segments: usize) -> f64 {
        effective_averages(&self.window, self.step, n_segments)
    }

    /// Scratch memory for the `*_with_scratch` calls.
    pub fn make_scratch(&self) -> SegmentScratch {
        SegmentScratch {
            input: vec![0.0; self.config.segment_len],
            fft: self.fft.make_scratch_vec(),
        }
    }

    /// An output buffer of `n_bins()` complex values.
    pub fn make_output_vec(&self) -> Vec<Complex64> {
        vec![Complex64::new(0.0, 0.0); self.n_bins()]
    }

    /// Detrends, windows and transforms one segment: `out[k] = Σ_j w[j]·d[j]·e^{−2πijk/n}`, where
    /// `d` is the detrended segment. Unscaled; scale with [`SpectralPlan::scale`].
    pub fn process_segment_with_scratch(
        &self,
        segment: &[f64],
        out: &mut [Complex64],
        scratch: &mut SegmentScratch,
    ) -> Result<(), Error> {
        let n = self.config.segment_len;
        if segment.len() != n {
            return Err(Error::BufferLength {
                buffer: "segment",
                expected: n,
                got: segment.len(),
            });
        }
        if out.len() != self.n_bins() {
            return Err(Error::BufferLength {
                buffer: "out",
                expected: self.n_bins(),
                got: out.len(),
            });
        }
        if scratch.input.len() != n || scratch.fft.len() != self.fft.get_scratch_len() {
            *scratch = self.make_scratch();
        }
        scratch.input.copy_from_slice(segment);
        self.transform_loaded(scratch, out);
        Ok(())
    }

    /// Allocating version of [`SpectralPlan::process_segment_with_scratch`].
    pub fn process_segment(&self, segment: &[f64]) -> Result<Vec<Complex64>, Error> {
        let mut out = self.make_output_vec();
        let mut scratch = self.make_scratch();
        self.process_segment_with_scratch(segment, &mut out, &mut scratch)?;
        Ok(out)
    }

    /// Transforms `scratch.input` (already holding the raw segment) into `out`.
    pub(crate) fn transform_loaded(&self, scratch: &mut SegmentScratch, out: &mut [Complex64]) {
        let buf = &mut scratch.input;
        if self.config.detrend == Detrend::Constant {
            // Fused mean removal and windowing: one pass fewer over the segment.
            let mean = lane_sum(buf) / buf.len() as f64;
            for (v, w) in buf.iter_mut().zip(&self.window) {
                *v = (*v - mean) * w;
            }
        } else {
            detrend(buf, self.config.detrend);
            for (v, w) in buf.iter_mut().zip(&self.window) {
                *v *= w;
            }
        }
        self.fft
            .process_with_scratch(buf, out, &mut scratch.fft)
            .expect("buffer lengths are fixed by the plan");
    }

    /// Transforms the segment made of `pieces` (consecutive stretches of the record, as many
    /// samples in all as a segment) into `out`, as [`SpectralPlan::transform_loaded`] does; with
    /// constant detrending the mean is taken from the pieces and the windowed samples written
    /// in the same pass that copies them (the same bits as loading them first).
    pub(crate) fn transform_pieces(
        &self,
        scratch: &mut SegmentScratch,
        pieces: &[&[f64]],
        out: &mut [Complex64],
    ) {
        let buf = &mut scratch.input;
        debug_assert_eq!(pieces.iter().map(|p| p.len()).sum::<usize>(), buf.len());
        if self.config.detrend != Detrend::Constant {
            let mut at = 0;
            for p in pieces {
                buf[at..at + p.len()].copy_from_slice(p);
                at += p.len();
            }
            return self.transform_loaded(scratch, out);
        }
        let mut sum = LaneSum::default();
        for p in pieces {
            sum.add(p);
        }
        let mean = sum.total() / buf.len() as f64;
        let mut at = 0;
        for p in pieces {
            let (b, w) = (&mut buf[at..at + p.len()], &self.window[at..at + p.len()]);
            for ((b, v), w) in b.iter_mut().zip(p.iter()).zip(w) {
                *b = (v - mean) * w;
            }
            at += p.len();
        }
        self.fft
            .process_with_scratch(buf, out, &mut scratch.fft)
            .expect("buffer lengths are fixed by the plan");
    }

    /// One-sided doubling factor of line `k`: 1 at DC and (even `n`) Nyquist, else 2.
    pub(crate) fn one_sided_factor(&self, k: usize) -> f64 {
        let n = self.config.segment_len;
        if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            1.0
        } else {
            2.0
        }
    }
}

/// `Σ x` in the eight lanes of [`LaneSum`].
fn lane_sum(x: &[f64]) -> f64 {
    let mut sum = LaneSum::default();
    sum.add(x);
    sum.total()
}

/// Removes the mean or the least-squares line from `x` in place.
pub(crate) fn detrend(x: &mut [f64], kind: Detrend) {
    let n = x.len();
    if n == 0 {
        return;
    }
    match kind {
        Detrend::None => {}
        Detrend::Constant => {
            let mean = x.iter().sum::<f64>() / n as f64;
            x.iter_mut().for_each(|v| *v -= mean);
        }
        Detrend::Linear => {
            let nf = n as f64;
            let tm = (nf - 1.0) / 2.0;
            let mean = x.iter().sum::<f64>() / nf;
            let mut sxy = 0.0;
            let mut sxx = 0.0;
            for (i, v) in x.iter().enumerate() {
                let t = i as f64 - tm;
                sxy += t * (v - mean);
                sxx += t * t;
            }
            let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
            for (i, v) in x.iter_mut().enumerate() {
                *v -= mean + slope * (i as f64 - tm);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Averaging;
    use crate::config::Overlap;
    use crate::testutil::{assert_rel_close, naive_dft, random_signal};
    use crate::window::Window;

    /// The interleaved sum equals an exact (integer-valued) sum for every tail length, and a
    /// compensated sum of random values to within rounding.
    #[test]
    fn lane_sum_is_the_sum_for_every_length() {
        for n in 0..40 {
            let ints: Vec<f64> = (0..n).map(|i| (i * i) as f64 - 7.0).collect();
            let exact: i64 = (0..n as i64).map(|i| i * i - 7).sum();
            assert_eq!(lane_sum(&ints), exact as f64, "n = {n}");
        }
        let x = random_signal(8195, 11);
        let (mut s, mut c) = (0.0f64, 0.0f64);
        for v in &x {
            let y = v - c;
            let t = s + y;
            c = (t - s) - y;
            s = t;
        }
        // Rounding error of a sum is bounded by n·ε·Σ|x|; the two orders differ by far less.
        let abs: f64 = x.iter().map(|v| v.abs()).sum();
        assert!((lane_sum(&x) - s).abs() <= 1e-13 * abs, "random");
    }

    #[test]
    fn a_segment_in_pieces_transforms_to_the_bits_of_the_loaded_one() {
        let x = random_signal(1000, 13);
        for detrend in [Detrend::None, Detrend::Constant, Detrend::Linear] {
            let plan = SpectralPlan::new(&AnalysisConfig {
                segment_len: 1000,
                detrend,
                ..AnalysisConfig::default()
            })
            .unwrap();
            let mut scratch = plan.make_scratch();
            let mut loaded = plan.make_output_vec();
            scratch.input.copy_from_slice(&x);
            plan.transform_loaded(&mut scratch, &mut loaded);
            for cuts in [vec![], vec![1], vec![3, 500], vec![7, 8, 9, 993]] {
                let mut parts = Vec::new();
                let mut at = 0;
                for &c in cuts.iter().chain(std::iter::once(&1000)) {
                    parts.push(&x[at..c]);
                    at = c;
                }
                let mut pieced = plan.make_output_vec();
                plan.transform_pieces(&mut scratch, &parts, &mut pieced);
                assert!(
                    loaded
                        .iter()
                        .zip(&pieced)
                        .all(|(a, b)| a.re.to_bits() == b.re.to_bits()
                            && a.im.to_bits() == b.im.to_bits()),
                    "{detrend:?}, cuts {cuts:?}"
                );
            }
        }
    }

    #[test]
    fn overlap_error_names_the_parameters() {
        let cfg = AnalysisConfig {
            overlap: Overlap::Samples(8192),
            ..AnalysisConfig::default()
        };
        let err = SpectralPlan::new(&cfg).unwrap_err();
        assert_eq!(
            err.to_string(),
            "overlap (8192 samples) must be less than segment_len (8192)"
        );
        let cfg = AnalysisConfig {
            sample_rate_hz: -1.0,
            ..AnalysisConfig::default()
        };
        assert!(
            SpectralPlan::new(&cfg)
                .unwrap_err()
                .to_string()
                .starts_with("sample_rate_hz")
        );
        let cfg = AnalysisConfig {
            overlap: Overlap::Fraction(1.0),
            ..AnalysisConfig::default()
        };
        assert!(SpectralPlan::new(&cfg).is_err());
    }

    #[test]
    fn segment_transform_matches_naive_dft_with_dirty_scratch() {
        for &n in &[16usize, 17, 31, 64, 97] {
            for detrend_kind in [Detrend::None, Detrend::Constant, Detrend::Linear] {
                let cfg = AnalysisConfig {
                    segment_len: n,
                    window: Window::Hann,
                    detrend: detrend_kind,
                    averaging: Averaging::Mean,
                    ..AnalysisConfig::default()
                };
                let plan = SpectralPlan::new(&cfg).unwrap();
                let x = random_signal(n, 7 + n as u64);
                let mut d = x.clone();
                naive_detrend(&mut d, detrend_kind);
                let w = Window::Hann.samples(n);
                let xw: Vec<f64> = d.iter().zip(&w).map(|(a, b)| a * b).collect();
                let reference = naive_dft(&xw);
                let mut scratch = plan.make_scratch();
                scratch.input.iter_mut().for_each(|v| *v = 1e300);
                let mut out = plan.make_output_vec();
                plan.process_segment_with_scratch(&x, &mut out, &mut scratch)
                    .unwrap();
                let peak = reference.iter().map(|c| c.norm()).fold(0.0, f64::max);
                for k in 0..plan.n_bins() {
                    assert!(
                        (out[k] - reference[k]).norm() <= 1e-12 * peak,
                        "n={n} k={k}"
                    );
                }
                // Second pass with the now dirty scratch gives the same result.
                let mut again = plan.make_output_vec();
                plan.process_segment_with_scratch(&x, &mut again, &mut scratch)
                    .unwrap();
                assert_eq!(out, again);
            }
        }
    }

    /// Detrending written from its definition: normal equations of a + b·t.
    fn naive_detrend(x: &mut [f64], kind: Detrend) {
        let n = x.len() as f64;
        match kind {
            Detrend::None => {}
            Detrend::Constant => {
                let m = x.iter().sum::<f64>() / n;
                x.iter_mut().for_each(|v| *v -= m);
            }
            Detrend::Linear => {
                let (mut st, mut stt, mut sy, mut sty) = (0.0, 0.0, 0.0, 0.0);
                for (i, v) in x.iter().enumerate() {
                    let t = i as f64;
                    st += t;
                    stt += t * t;
                    sy += v;
                    sty += t * v;
                }
                let b = (n * sty - st * sy) / (n * stt - st * st);
                let a = (sy - b * st) / n;
                for (i, v) in x.iter_mut().enumerate() {
                    *v -= a + b * i as f64;
                }
            }
        }
    }

    #[test]
    fn segment_count_matches_scipy_rule() {
        let cfg = AnalysisConfig {
            segment_len: 100,
            overlap: Overlap::Samples(30),
            ..AnalysisConfig::default()
        };
        let plan = SpectralPlan::new(&cfg).unwrap();
        assert_eq!(plan.n_segments(99), 0);
        assert_eq!(plan.n_segments(100), 1);
        assert_eq!(plan.n_segments(169), 1);
        assert_eq!(plan.n_segments(170), 2);
        assert_rel_close(plan.f_hz()[50], 0.5, 1e-15, "Nyquist of a 1 Hz plan");
    }
}
