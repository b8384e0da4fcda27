//! Order statistics shared by the estimators, and the running RMS of a streamed signal.

/// The median of `v` (reordered in place): the middle value, or the mean of the two middle
/// values for an even length; NaN for an empty slice. NaNs sort last ([`f64::total_cmp`]).
pub fn median(v: &mut [f64]) -> f64 {
    let k = v.len();
    if k == 0 {
        return f64::NAN;
    }
    let mid = k / 2;
    let (_, upper, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *upper;
    if k % 2 == 1 {
        upper
    } else {
        let lower = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    }
}

/// The median of the finite values of `v`, `None` when it has none.
pub fn finite_median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    (!v.is_empty()).then(|| median(&mut v))
}

/// The upper median of `v` (reordered in place): the element of rank `len/2` (the upper of the
/// two middle values for an even length); NaN for an empty slice. A robust level that is always
/// one of the values.
pub fn upper_median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *m
}

/// `Σ x` in eight interleaved partial sums (element `i` of the sequence into sum `i mod 8`),
/// combined pairwise: one fixed order, so the same bits on every run and however the sequence
/// is given in consecutive pieces, and vectorised, unlike a plain sum whose order the compiler
/// must keep.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct LaneSum {
    lanes: [f64; 8],
    n: u64,
}

impl LaneSum {
    /// Adds the next piece of the sequence.
    pub(crate) fn add(&mut self, x: &[f64]) {
        self.add_mapped(x, |v| v);
    }

    /// Adds `f` of each element of the next piece.
    fn add_mapped(&mut self, x: &[f64], f: impl Fn(f64) -> f64) {
        let lane = (self.n % 8) as usize;
        let head = ((8 - lane) % 8).min(x.len());
        for (i, &v) in x[..head].iter().enumerate() {
            self.lanes[lane + i] += f(v);
        }
        let chunks = x[head..].chunks_exact(8);
        let tail = chunks.remainder();
        for c in chunks {
            for (l, &v) in self.lanes.iter_mut().zip(c) {
                *l += f(v);
            }
        }
        for (l, &v) in self.lanes.iter_mut().zip(tail) {
            *l += f(v);
        }
        self.n += x.len() as u64;
    }

    /// The sum of everything added.
    pub(crate) fn total(&self) -> f64 {
        let [a, b, c, d, e, f, g, h] = self.lanes;
        ((a + b) + (c + d)) + ((e + f) + (g + h))
    }
}

/// The RMS of a signal pushed block by block: `√(Σx²/n)`, `None` before any sample. The squares
/// are summed in eight lanes (`LaneSum`), so the same bits however the record is split into
/// blocks.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunningRms {
    sum_sq: LaneSum,
}

impl RunningRms {
    /// Adds a block of samples.
    pub fn push(&mut self, x: &[f64]) {
        self.sum_sq.add_mapped(x, |v| v * v);
    }

    /// The RMS of every sample pushed so far.
    pub fn rms(&self) -> Option<f64> {
        let n = self.sum_sq.n;
        (n > 0).then(|| (self.sum_sq.total() / n as f64).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_even_and_empty_sets() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
        assert_eq!(upper_median(&mut [4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(upper_median(&mut [5.0]), 5.0);
        assert!(upper_median(&mut []).is_nan());
        assert_eq!(
            finite_median(vec![f64::NAN, 1.0, f64::INFINITY, 3.0]),
            Some(2.0)
        );
        assert_eq!(finite_median(vec![f64::NAN]), None);
    }

    #[test]
    fn median_agrees_with_sorting() {
        // A fixed pseudo-random sequence (Weyl), odd and even lengths.
        for n in 1..40 {
            let v: Vec<f64> = (0..n)
                .map(|i| (i as f64 * 0.618_033_988_7).fract())
                .collect();
            let mut s = v.clone();
            s.sort_by(f64::total_cmp);
            let want = if n % 2 == 1 {
                s[n / 2]
            } else {
                0.5 * (s[n / 2 - 1] + s[n / 2])
            };
            assert_eq!(median(&mut v.clone()), want, "n = {n}");
        }
    }

    #[test]
    fn running_rms_of_blocks_is_the_rms_of_the_record() {
        let mut r = RunningRms::default();
        assert_eq!(r.rms(), None);
        // A sine of amplitude 2 over whole periods has RMS √2, in blocks of any length.
        let x: Vec<f64> = (0..1000)
            .map(|i| 2.0 * (2.0 * std::f64::consts::PI * i as f64 / 50.0).sin())
            .collect();
        for block in x.chunks(37) {
            r.push(block);
        }
        r.push(&[]);
        assert!((r.rms().unwrap() - 2f64.sqrt()).abs() < 1e-12);
        // Split otherwise, the same bits.
        let mut whole = RunningRms::default();
        whole.push(&x);
        assert_eq!(r.rms().unwrap().to_bits(), whole.rms().unwrap().to_bits());
    }
}
