//! Stitching FRF estimates of the same channel from several runs (excitation bands) into one.

use num_complex::Complex64;

use crate::error::Error;
use crate::spectra::{FrfEstimate, Method};
use crate::warning::Warning;

/// One run's FRF estimate of a channel, with its excitation band.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BandEstimate {
    /// Name of the run (used in warnings).
    pub name: String,
    /// Excitation band `(low, high)`, Hz: lines outside are not used.
    pub band_hz: (f64, f64),
    /// Frequency of each line, Hz (strictly increasing; multiples of `line_spacing_hz` apart:
    /// a sparse excitation grid keeps only its excited lines).
    pub f_hz: Vec<f64>,
    /// The spacing of the estimate's lines, Hz.
    pub line_spacing_hz: f64,
    /// FRF at each line.
    pub h: Vec<Complex64>,
    /// Normalised random error of |H| at each line.
    pub rel_err: Vec<f64>,
    /// Coherence at each line.
    pub coherence: Vec<f64>,
    /// Share of each line's random error due to noise on the input
    /// (`AveragedFrf::input_share`); empty when not known.
    pub input_share: Vec<f64>,
    /// Whether the estimate is leakage-free (period-locked).
    pub leakage_free: bool,
    /// Resolution bandwidth `B_e` of a windowed estimate, Hz: the window's equivalent noise
    /// bandwidth times the line spacing (1.5 Δf for Hann).
    pub resolution_bandwidth_hz: f64,
}

impl BandEstimate {
    /// From an [`FrfEstimate`]: its [`FrfEstimate::best`] estimate (averaged spectra for a
    /// period-locked run, H1 otherwise) with that estimate's random error, and the coherence.
    pub fn from_frf(name: impl Into<String>, band_hz: (f64, f64), frf: &FrfEstimate) -> Self {
        let (h, rel_err) = frf.best();
        BandEstimate {
            name: name.into(),
            band_hz,
            f_hz: frf.f_hz.clone(),
            line_spacing_hz: frf.line_spacing_hz(),
            h: h.to_vec(),
            rel_err: rel_err.to_vec(),
            coherence: frf.coherence.clone(),
            input_share: frf.input_share().map_or_else(Vec::new, <[f64]>::to_vec),
            leakage_free: frf.method.is_leakage_free(),
            resolution_bandwidth_hz: match frf.method {
                Method::Welch {
                    segment_len,
                    window,
                    ..
                } => window.enbw_bins(segment_len) * frf.line_spacing_hz(),
                Method::Synchronous { .. } | Method::Sweep { .. } | Method::Impact { .. } => {
                    frf.line_spacing_hz()
                }
            },
        }
    }

    /// The estimate at `lines` alone (indices of its lines, increasing): the excited lines of
    /// a sparse excitation grid.
    pub fn at_lines(&self, lines: &[usize]) -> BandEstimate {
        let pick = |v: &[f64]| lines.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        BandEstimate {
            name: self.name.clone(),
            band_hz: self.band_hz,
            f_hz: pick(&self.f_hz),
            line_spacing_hz: self.line_spacing_hz,
            h: lines.iter().map(|&k| self.h[k]).collect(),
            rel_err: pick(&self.rel_err),
            coherence: pick(&self.coherence),
            input_share: if self.input_share.is_empty() {
                Vec::new()
            } else {
                pick(&self.input_share)
            },
            leakage_free: self.leakage_free,
            resolution_bandwidth_hz: self.resolution_bandwidth_hz,
        }
    }

    fn spacing(&self) -> f64 {
        self.line_spacing_hz
    }
}

/// Thresholds of [`stitch_with`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StitchConfig {
    /// Normalised difference beyond which an overlap line disagrees (default 3).
    pub mismatch_sigma: f64,
    /// Fraction of disagreeing overlap lines that triggers a warning (default 0.1).
    pub mismatch_fraction: f64,
    /// Minimum number of common lines for the mismatch test (default 8).
    pub min_overlap_lines: usize,
    /// A peak is only used for bias estimates if its random error is below this (default 0.2).
    pub max_peak_rel_err: f64,
    /// Lines where either band's random error exceeds this are left out of the mismatch test
    /// (default 0.1). Above it the error comes from a coherence estimated from few averages,
    /// which is biased up and scattered, and the normalised difference no longer follows its χ²
    /// law: the noisy end of a band would raise false mismatches.
    pub max_overlap_rel_err: f64,
}

impl Default for StitchConfig {
    fn default() -> Self {
        StitchConfig {
            mismatch_sigma: 3.0,
            mismatch_fraction: 0.1,
            min_overlap_lines: 8,
            max_peak_rel_err: 0.2,
            max_overlap_rel_err: 0.1,
        }
    }
}

/// A resonance peak found in the bands.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Peak {
    /// Peak frequency, Hz.
    pub f_hz: f64,
    /// Half-power (−3 dB) bandwidth, Hz.
    pub half_power_bandwidth_hz: f64,
}

/// Agreement of two bands in their common range.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OverlapReport {
    /// Index of the first band.
    pub band_a: usize,
    /// Index of the second band.
    pub band_b: usize,
    /// Lower edge of the common range, Hz.
    pub f_lo_hz: f64,
    /// Upper edge of the common range, Hz.
    pub f_hi_hz: f64,
    /// Number of common grid lines.
    pub n_lines: usize,
    /// Median of |H_b| / |H_a|.
    pub median_gain_ratio: f64,
    /// Median of arg(H_b / H_a), radians.
    pub median_phase_diff_rad: f64,
    /// Fraction of lines whose normalised difference exceeds `mismatch_sigma`.
    pub fraction_outside: f64,
}

/// The stitched FRF.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Stitched {
    /// Frequency of each line, Hz.
    pub f_hz: Vec<f64>,
    /// Combined FRF.
    pub h: Vec<Complex64>,
    /// Combined relative error (random error and bias estimate), `1/sqrt(Σ 1/σ²)`.
    pub rel_err: Vec<f64>,
    /// Coherence of the band with the largest weight.
    pub coherence: Vec<f64>,
    /// Index of the band with the largest weight at each line.
    pub dominant_band: Vec<usize>,
    /// [`BandEstimate::input_share`] of the band with the largest weight (NaN when not known).
    pub input_share: Vec<f64>,
    /// Resonances used for the bias estimates.
    pub peaks: Vec<Peak>,
    /// Agreement of each overlapping pair of bands.
    pub overlaps: Vec<OverlapReport>,
    /// Mismatches and gaps.
    pub warnings: Vec<Warning>,
}

/// Stitches with the default [`StitchConfig`].
pub fn stitch(bands: &[BandEstimate]) -> Result<Stitched, Error> {
    stitch_with(bands, &StitchConfig::default())
}

/// One band's value at a grid line.
#[derive(Debug, Clone, Copy)]
struct Contribution {
    band: usize,
    h: Complex64,
    rel_err: f64,
    coherence: f64,
    input_share: f64,
    bias: f64,
    /// The band has a line at this frequency (not an interpolation between two of its lines).
    exact: bool,
}

impl Contribution {
    fn variance(&self) -> f64 {
        self.rel_err * self.rel_err + self.bias * self.bias
    }
}

/// Stitches FRF estimates of one channel from several runs into one curve.
///
/// # Rule
///
/// - **Grid:** the union of the lines of all bands, each band contributing only its lines inside
///   its excitation band, and at each grid line only the bands that have that line: an
///   interpolation of another band between its two neighbouring lines would reuse measurements
///   the grid already holds, so its error would not be independent, and a fit over the stitched
///   lines would count them twice. (The mismatch test below compares overlapping bands on the
///   lines of either, with the other interpolated linearly in log f, real and imaginary parts,
///   with the larger of its two random errors.)
/// - **Resonances:** peaks of |H| with both half-power points inside a band give `f_r` and the
///   half-power bandwidth `B_r`; the same peak seen in several bands keeps its smallest `B_r`
///   (the best resolved).
/// - **Bias:** at a peak, a windowed (Welch) contribution with resolution bandwidth `B_e`
///   (window ENBW × line spacing `Δf`) carries the resolution bias `ε_b ≈ (B_e/B_r)²/3`
///   (Bendat & Piersol, §8.5.1; the peak is underestimated), and an interpolated contribution
///   adds `(Δf/B_r)²` (the linear
///   interpolation error at a peak of that width). Away from the peak both scale with the
///   curvature of a single-mode response, `1/(1 + u²)` with `u = 2(f − f_r)/B_r`; the largest
///   value over the peaks is used. Leakage-free (period-locked) own lines have no bias.
/// - **Weights:** inverse variance with `σ² = ε_r² + ε_b²` (random error of |H1| plus bias).
/// - **Preference:** a contribution whose bias exceeds its random error is dropped at a line
///   where another contribution's bias is within its random error. A line where no contribution
///   is that good but a leakage-free band covers it is dropped from the grid: near lightly
///   damped peaks the leakage-free band's own lines carry the curve.
/// - **Mismatch:** for each pair of bands with a common range, the normalised difference
///   `|H_a − H_b| / (|H| sqrt(σ_a² + σ_b²))` is computed at every common line (a χ² variable
///   with 2 degrees of freedom when they agree; beyond 3 it happens for 1.1 % of lines). More
///   than `mismatch_fraction` of lines beyond 3 gives a [`Warning::BandMismatch`], which catches
///   a wrong sensitivity or a nonlinearity.
pub fn stitch_with(bands: &[BandEstimate], config: &StitchConfig) -> Result<Stitched, Error> {
    if bands.is_empty() {
        return Err(Error::invalid("bands", "at least one band", "none"));
    }
    let ranges: Vec<(usize, usize)> = bands
        .iter()
        .enumerate()
        .map(|(i, b)| validate(i, b))
        .collect::<Result<_, _>>()?;
    let peaks = find_peaks(bands, &ranges, config);

    // Union of in-band lines.
    let mut grid: Vec<f64> = bands
        .iter()
        .zip(&ranges)
        .flat_map(|(b, &(lo, hi))| b.f_hz[lo..hi].iter().copied())
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1e-300));

    let mut out = Stitched {
        f_hz: Vec::new(),
        h: Vec::new(),
        rel_err: Vec::new(),
        coherence: Vec::new(),
        dominant_band: Vec::new(),
        input_share: Vec::new(),
        peaks: peaks.clone(),
        overlaps: Vec::new(),
        warnings: Vec::new(),
    };
    let mut per_line: Vec<(f64, Vec<Contribution>)> = Vec::with_capacity(grid.len());
    for &f in &grid {
        let mut contributions: Vec<Contribution> = bands
            .iter()
            .zip(&ranges)
            .enumerate()
            .filter_map(|(i, (b, &r))| contribution(i, b, r, f, &peaks))
            .collect();
        // A band measured at this line makes the other bands' interpolations redundant: an
        // interpolated value reuses two lines that are (or are next to) lines of the grid
        // themselves, so its error is not independent of theirs, and a fit over the stitched
        // lines would count those measurements several times.
        if contributions.iter().any(|c| c.exact) {
            contributions.retain(|c| c.exact);
        }
        let good = |c: &Contribution| c.bias <= c.rel_err;
        if contributions.iter().any(good) {
            contributions.retain(good);
        } else if bands
            .iter()
            .zip(&ranges)
            .any(|(b, &r)| b.leakage_free && covers(b, r, f))
        {
            continue;
        }
        if contributions.is_empty() {
            continue;
        }
        let weights: Vec<f64> = contributions
            .iter()
            .map(|c| {
                let v = c.variance();
                if v > 0.0 { 1.0 / v } else { f64::INFINITY }
            })
            .collect();
        let (h, rel_err) = if weights.iter().any(|w| w.is_infinite()) {
            let exact: Vec<&Contribution> = contributions
                .iter()
                .zip(&weights)
                .filter(|(_, w)| w.is_infinite())
                .map(|(c, _)| c)
                .collect();
            let h = exact.iter().map(|c| c.h).sum::<Complex64>() / exact.len() as f64;
            (h, 0.0)
        } else {
            let wsum: f64 = weights.iter().sum();
            if wsum > 0.0 {
                let h = contributions
                    .iter()
                    .zip(&weights)
                    .map(|(c, w)| c.h * *w)
                    .sum::<Complex64>()
                    / wsum;
                (h, 1.0 / wsum.sqrt())
            } else {
                (contributions[0].h, f64::INFINITY)
            }
        };
        let dominant = contributions
            .iter()
            .zip(&weights)
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(c, _)| *c)
            .expect("non-empty");
        out.f_hz.push(f);
        out.h.push(h);
        out.rel_err.push(rel_err);
        out.coherence.push(dominant.coherence);
        out.dominant_band.push(dominant.band);
        out.input_share.push(dominant.input_share);
        per_line.push((f, contributions));
    }

    // Mismatch between every overlapping pair, from all contributions (before preference).
    for a in 0..bands.len() {
        for b in a + 1..bands.len() {
            if let Some(rep) = overlap_report(bands, &ranges, &peaks, a, b, &grid, config) {
                if rep.n_lines >= config.min_overlap_lines
                    && rep.fraction_outside > config.mismatch_fraction
                {
                    out.warnings.push(Warning::BandMismatch {
                        band_a: bands[a].name.clone(),
                        band_b: bands[b].name.clone(),
                        f_lo_hz: rep.f_lo_hz,
                        f_hi_hz: rep.f_hi_hz,
                        median_gain_ratio: rep.median_gain_ratio,
                        fraction_outside_3sigma: rep.fraction_outside,
                    });
                }
                out.overlaps.push(rep);
            }
        }
    }

    // Gaps between excitation bands.
    let mut order: Vec<usize> = (0..bands.len()).collect();
    order.sort_by(|&i, &j| bands[i].band_hz.0.total_cmp(&bands[j].band_hz.0));
    let mut reach = bands[order[0]].band_hz.1;
    for &i in &order[1..] {
        let (lo, hi) = bands[i].band_hz;
        if lo > reach {
            out.warnings.push(Warning::BandGap {
                f_lo_hz: reach,
                f_hi_hz: lo,
            });
        }
        reach = reach.max(hi);
    }
    Ok(out)
}

/// Checks a band; returns the index range of its lines inside its excitation band.
fn validate(i: usize, b: &BandEstimate) -> Result<(usize, usize), Error> {
    let bad = |problem: String| Error::InvalidBand {
        band: i,
        name: b.name.clone(),
        problem,
    };
    let n = b.f_hz.len();
    if b.h.len() != n || b.rel_err.len() != n || b.coherence.len() != n {
        return Err(bad(format!(
            "f_hz, h, rel_err and coherence must have the same length (got {n}, {}, {}, {})",
            b.h.len(),
            b.rel_err.len(),
            b.coherence.len()
        )));
    }
    if n < 2 || b.f_hz.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(
            "f_hz must hold at least 2 strictly increasing lines".into()
        ));
    }
    let (lo_hz, hi_hz) = b.band_hz;
    if lo_hz.is_nan() || hi_hz.is_nan() || lo_hz >= hi_hz {
        return Err(bad(format!(
            "band_hz ({lo_hz}, {hi_hz}) must have low < high"
        )));
    }
    let lo = b.f_hz.partition_point(|f| *f < lo_hz);
    let hi = b.f_hz.partition_point(|f| *f <= hi_hz);
    if hi < lo + 2 {
        return Err(bad(format!(
            "fewer than 2 lines inside band_hz ({lo_hz}, {hi_hz}) Hz"
        )));
    }
    Ok((lo, hi))
}

fn covers(b: &BandEstimate, (lo, hi): (usize, usize), f: f64) -> bool {
    f >= b.f_hz[lo] && f <= b.f_hz[hi - 1]
}

/// Resolution bias factor at `f` for line spacing `df`: the largest over the peaks of
/// `(Δf/B_r)² / (1 + u²)`, `u = 2 (f − f_r) / B_r`. At the peak this is `(Δf/B_r)²`; away from
/// it, it follows the curvature `|H''|/|H| ∝ 1/(1 + u²)` of a single-mode response.
fn resolution_ratio_sq(f: f64, df: f64, peaks: &[Peak]) -> f64 {
    // `(Δf/B)² / (1 + u²) = Δf² / (B² + 4 (f − f_r)²) ≤ Δf² / (4 (f − f_r)²)`: walking out
    // from `f` through the peaks (sorted by frequency), a peak whose bound is below the best
    // value so far cannot be the largest, nor can any farther one. The margin covers rounding,
    // so the result is the maximum over every peak.
    let value = |p: &Peak| {
        let b = p.half_power_bandwidth_hz;
        let u = 2.0 * (f - p.f_hz) / b;
        (df / b).powi(2) / (1.0 + u * u)
    };
    let beyond = |p: &Peak, best: f64| {
        let d = f - p.f_hz;
        df * df / (4.0 * d * d) * (1.0 + 1e-9) < best
    };
    let split = peaks.partition_point(|p| p.f_hz < f);
    let mut best = 0.0f64;
    for p in peaks[split..].iter() {
        if beyond(p, best) {
            break;
        }
        best = best.max(value(p));
    }
    for p in peaks[..split].iter().rev() {
        if beyond(p, best) {
            break;
        }
        best = best.max(value(p));
    }
    best
}

fn contribution(
    band: usize,
    b: &BandEstimate,
    range: (usize, usize),
    f: f64,
    peaks: &[Peak],
) -> Option<Contribution> {
    if !covers(b, range, f) {
        return None;
    }
    let (lo, hi) = range;
    let df = b.spacing();
    let r2 = resolution_ratio_sq(f, df, peaks);
    let window_bias = if b.leakage_free {
        0.0
    } else {
        resolution_ratio_sq(f, b.resolution_bandwidth_hz, peaks) / 3.0
    };
    let i = lo + b.f_hz[lo..hi].partition_point(|x| *x < f);
    if i < hi && (b.f_hz[i] - f).abs() <= 1e-9 * df {
        return Some(Contribution {
            band,
            h: b.h[i],
            rel_err: b.rel_err[i],
            coherence: b.coherence[i],
            input_share: b.input_share.get(i).copied().unwrap_or(f64::NAN),
            bias: window_bias,
            exact: true,
        });
    }
    // f lies strictly between lines i-1 and i.
    let (f0, f1) = (b.f_hz[i - 1], b.f_hz[i]);
    let t = if f0 > 0.0 {
        (f / f0).ln() / (f1 / f0).ln()
    } else {
        (f - f0) / (f1 - f0)
    };
    Some(Contribution {
        band,
        h: b.h[i - 1] * (1.0 - t) + b.h[i] * t,
        rel_err: b.rel_err[i - 1].max(b.rel_err[i]),
        coherence: b.coherence[i - 1] * (1.0 - t) + b.coherence[i] * t,
        // Interpolations only enter the mismatch test, never the stitched curve.
        input_share: f64::NAN,
        bias: window_bias + r2,
        exact: false,
    })
}

/// Peaks of |H| with both half-power points inside the band, merged across bands.
fn find_peaks(
    bands: &[BandEstimate],
    ranges: &[(usize, usize)],
    config: &StitchConfig,
) -> Vec<Peak> {
    let mut found: Vec<Peak> = Vec::new();
    for (b, &(lo, hi)) in bands.iter().zip(ranges) {
        let mag: Vec<f64> = b.h.iter().map(|c| c.norm()).collect();
        let smaller = NearestSmaller::new(&mag, lo, hi);
        for i in lo + 1..hi - 1 {
            if !(mag[i] > mag[i - 1]
                && mag[i] >= mag[i + 1]
                && b.rel_err[i] < config.max_peak_rel_err)
            {
                continue;
            }
            let half = mag[i] / 2f64.sqrt();
            let crossing = |j: usize, k: usize| {
                // Between lines j (above half power) and k (below).
                let t = (mag[j] - half) / (mag[j] - mag[k]);
                b.f_hz[j] + t * (b.f_hz[k] - b.f_hz[j])
            };
            let left = smaller.before(&mag, i, half).map(|j| crossing(j + 1, j));
            let right = smaller.after(&mag, i, half).map(|j| crossing(j - 1, j));
            if let (Some(l), Some(r)) = (left, right) {
                found.push(Peak {
                    f_hz: b.f_hz[i],
                    half_power_bandwidth_hz: r - l,
                });
            }
        }
    }
    found.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    let mut merged: Vec<Peak> = Vec::new();
    for p in found {
        match merged.last_mut() {
            Some(m)
                if (p.f_hz - m.f_hz).abs()
                    <= m.half_power_bandwidth_hz.max(p.half_power_bandwidth_hz) =>
            {
                if p.half_power_bandwidth_hz < m.half_power_bandwidth_hz {
                    *m = p;
                }
            }
            _ => merged.push(p),
        }
    }
    merged
}

/// For each line of `lo..hi`, the nearest line before and after it (within the range) whose
/// magnitude is smaller (`usize::MAX`: none), so that the nearest line below any threshold is
/// found by jumping from line to smaller line: a line at or above the threshold has only lines
/// at or above it (or NaN) between it and its smaller neighbour. A noisy FRF has a local maximum
/// every few lines, each of whose half-power crossings a plain scan would walk to.
struct NearestSmaller {
    lo: usize,
    hi: usize,
    before: Vec<usize>,
    after: Vec<usize>,
}

impl NearestSmaller {
    fn new(mag: &[f64], lo: usize, hi: usize) -> NearestSmaller {
        const NONE: usize = usize::MAX;
        let mut before = vec![NONE; mag.len()];
        for j in lo..hi {
            let mut k = j.checked_sub(1).filter(|&k| k >= lo).unwrap_or(NONE);
            if !mag[j].is_nan() {
                while k != NONE && (mag[k] >= mag[j] || mag[k].is_nan()) {
                    k = if mag[k].is_nan() {
                        k.checked_sub(1).filter(|&k| k >= lo).unwrap_or(NONE)
                    } else {
                        before[k]
                    };
                }
            }
            before[j] = k;
        }
        let mut after = vec![NONE; mag.len()];
        for j in (lo..hi).rev() {
            let mut k = if j + 1 < hi { j + 1 } else { NONE };
            if !mag[j].is_nan() {
                while k != NONE && (mag[k] >= mag[j] || mag[k].is_nan()) {
                    k = if mag[k].is_nan() {
                        if k + 1 < hi { k + 1 } else { NONE }
                    } else {
                        after[k]
                    };
                }
            }
            after[j] = k;
        }
        NearestSmaller {
            lo,
            hi,
            before,
            after,
        }
    }

    /// The nearest line before `i` (within the range) with a magnitude below `threshold`.
    fn before(&self, mag: &[f64], i: usize, threshold: f64) -> Option<usize> {
        let mut j = i.checked_sub(1).filter(|&j| j >= self.lo)?;
        loop {
            if mag[j] < threshold {
                return Some(j);
            }
            j = if mag[j].is_nan() {
                j.checked_sub(1).filter(|&j| j >= self.lo)?
            } else {
                Some(self.before[j]).filter(|&j| j != usize::MAX)?
            };
        }
    }

    /// The nearest line after `i` (within the range) with a magnitude below `threshold`.
    fn after(&self, mag: &[f64], i: usize, threshold: f64) -> Option<usize> {
        let mut j = Some(i + 1).filter(|&j| j < self.hi)?;
        loop {
            if mag[j] < threshold {
                return Some(j);
            }
            j = if mag[j].is_nan() {
                Some(j + 1).filter(|&j| j < self.hi)?
            } else {
                Some(self.after[j]).filter(|&j| j != usize::MAX)?
            };
        }
    }
}

fn overlap_report(
    bands: &[BandEstimate],
    ranges: &[(usize, usize)],
    peaks: &[Peak],
    a: usize,
    b: usize,
    grid: &[f64],
    config: &StitchConfig,
) -> Option<OverlapReport> {
    let mut ratios = Vec::new();
    let mut phases = Vec::new();
    let mut outside = 0usize;
    let (mut f_lo, mut f_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &f in grid {
        let (Some(ca), Some(cb)) = (
            contribution(a, &bands[a], ranges[a], f, peaks),
            contribution(b, &bands[b], ranges[b], f, peaks),
        ) else {
            continue;
        };
        let var = ca.variance() + cb.variance();
        if !var.is_finite()
            || ca.rel_err > config.max_overlap_rel_err
            || cb.rel_err > config.max_overlap_rel_err
        {
            continue;
        }
        f_lo = f_lo.min(f);
        f_hi = f_hi.max(f);
        let mean = 0.5 * (ca.h + cb.h).norm();
        let d = (ca.h - cb.h).norm() / (mean * var.sqrt());
        if d > config.mismatch_sigma {
            outside += 1;
        }
        ratios.push(cb.h.norm() / ca.h.norm());
        phases.push((cb.h / ca.h).arg());
    }
    if ratios.is_empty() {
        return None;
    }
    let n_lines = ratios.len();
    Some(OverlapReport {
        band_a: a,
        band_b: b,
        f_lo_hz: f_lo,
        f_hi_hz: f_hi,
        n_lines,
        median_gain_ratio: crate::statistics::median(&mut ratios),
        median_phase_diff_rad: crate::statistics::median(&mut phases),
        fraction_outside: outside as f64 / n_lines as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{AnalysisConfig, Overlap};
    use crate::excitation::{BandNoise, ChirpShape, PeriodicChirp, generate};
    use crate::spectra::estimate;
    use crate::synchronous::{PeriodSpec, SyncConfig, synchronous_estimate};
    use crate::testutil::{filter_circular, random_signal};

    const FS: f64 = 1000.0;

    #[test]
    fn nearest_smaller_line_is_the_one_a_scan_finds() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        for case in 0..50 {
            let n = rng.random_range(3..400);
            // Noise on a resonance, with ties and the odd NaN.
            let mag: Vec<f64> = (0..n)
                .map(|i| {
                    if case % 5 == 0 && rng.random_range(0..20) == 0 {
                        f64::NAN
                    } else {
                        let u = (i as f64 - n as f64 / 2.0) / 10.0;
                        (1.0 / (1.0 + u * u) + rng.random_range(0.0..0.3) * 20.0).round() / 20.0
                    }
                })
                .collect();
            let lo = rng.random_range(0..n / 3);
            let hi = rng.random_range(2 * n / 3..=n);
            let smaller = NearestSmaller::new(&mag, lo, hi);
            for i in lo..hi {
                for threshold in [mag[i] / 2f64.sqrt(), mag[i], rng.random_range(0.0..1.5)] {
                    let left = (lo..i).rev().find(|&j| mag[j] < threshold);
                    let right = (i + 1..hi).find(|&j| mag[j] < threshold);
                    assert_eq!(
                        smaller.before(&mag, i, threshold),
                        left,
                        "case {case} i {i}"
                    );
                    assert_eq!(
                        smaller.after(&mag, i, threshold),
                        right,
                        "case {case} i {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn resolution_ratio_is_the_largest_over_every_peak() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut peaks: Vec<Peak> = (0..300)
            .map(|_| Peak {
                f_hz: rng.random_range(0.0..1000.0),
                half_power_bandwidth_hz: 10f64.powf(rng.random_range(-3.0..1.5)),
            })
            .collect();
        peaks.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
        let every = |f: f64, df: f64| {
            peaks
                .iter()
                .map(|p| {
                    let b = p.half_power_bandwidth_hz;
                    let u = 2.0 * (f - p.f_hz) / b;
                    (df / b).powi(2) / (1.0 + u * u)
                })
                .fold(0.0, f64::max)
        };
        for k in 0..3000 {
            // Every third line sits on a peak.
            let f = if k % 3 == 0 {
                peaks[k % peaks.len()].f_hz
            } else {
                rng.random_range(-10.0..1010.0)
            };
            let df = if k % 7 == 0 {
                0.0
            } else {
                rng.random_range(0.0..2.0)
            };
            assert_eq!(
                resolution_ratio_sq(f, df, &peaks).to_bits(),
                every(f, df).to_bits(),
                "f {f}, df {df}"
            );
        }
        assert_eq!(resolution_ratio_sq(5.0, 1.0, &[]), 0.0);
    }

    /// Two modes: 60 Hz (ζ 0.03) and 250 Hz (ζ 0.02, half the gain).
    fn truth(f: f64) -> Complex64 {
        let mode = |f_n: f64, zeta: f64| {
            let r = f / f_n;
            Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 2.0 * zeta * r)
        };
        mode(60.0, 0.03) + 0.5 * mode(250.0, 0.02)
    }

    fn run(band: (f64, f64), segment_len: usize, seed: u64, gain: f64) -> BandEstimate {
        let n = 1 << 18;
        let x = generate(&BandNoise {
            band_hz: band,
            sample_rate_hz: FS,
            n_samples: n,
            rms: 1.0,
            seed,
        })
        .unwrap();
        let noise = random_signal(n, seed + 1);
        let y: Vec<f64> = filter_circular(&x, FS, truth)
            .iter()
            .zip(&noise)
            .map(|(v, e)| gain * (v + 0.3 * e))
            .collect();
        let cfg = AnalysisConfig {
            segment_len,
            overlap: Overlap::Fraction(0.5),
            sample_rate_hz: FS,
            ..AnalysisConfig::default()
        };
        let frf = estimate(&cfg, &x, &[&y]).unwrap().frf(0).unwrap();
        BandEstimate::from_frf(format!("run-{seed}"), band, &frf)
    }

    #[test]
    fn two_bands_stitch_within_error_bounds() {
        let low = run((5.0, 120.0), 2048, 1, 1.0);
        let high = run((80.0, 400.0), 1024, 3, 1.0);
        let s = stitch(&[low, high]).unwrap();
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        assert_eq!(s.overlaps.len(), 1);
        assert!(s.overlaps[0].n_lines > 50);
        assert!((s.overlaps[0].median_gain_ratio - 1.0).abs() < 0.01);
        assert!(s.f_hz[0] <= 5.5 && *s.f_hz.last().unwrap() >= 399.0);
        // Peaks: 60 Hz with B = 2ζf = 3.6 Hz, 250 Hz with B = 10 Hz.
        assert_eq!(s.peaks.len(), 2, "{:?}", s.peaks);
        assert!(
            (s.peaks[0].half_power_bandwidth_hz - 3.6).abs() < 0.4,
            "{:?}",
            s.peaks
        );
        assert!(
            (s.peaks[1].half_power_bandwidth_hz - 10.0).abs() < 1.0,
            "{:?}",
            s.peaks
        );
        let (mut inside, mut worst) = (0usize, 0.0f64);
        for (k, f) in s.f_hz.iter().enumerate() {
            let t = truth(*f);
            let z = (s.h[k] - t).norm() / (t.norm() * s.rel_err[k]);
            worst = worst.max(z);
            if z <= 3.0 {
                inside += 1;
            }
        }
        let frac = inside as f64 / s.f_hz.len() as f64;
        eprintln!(
            "stitched: {} lines, {frac:.4} within 3σ, worst {worst:.2}σ",
            s.f_hz.len()
        );
        // Complex error per component σ: P(|Δ| ≤ 3σ) = 1 − e^{−4.5} = 98.9 %.
        assert!(frac >= 0.97, "{frac}");
        assert!(worst < 6.0, "{worst}");
    }

    /// In an overlap, a line of the finer band that the coarser band does not have keeps the finer
    /// band's own value and error: an interpolation of the coarser band would reuse its
    /// neighbouring lines, which the grid holds already, and count them twice.
    #[test]
    fn overlap_lines_are_not_filled_with_interpolations() {
        let low = run((5.0, 120.0), 2048, 1, 1.0);
        let high = run((80.0, 400.0), 1024, 3, 1.0);
        let s = stitch(&[low.clone(), high.clone()]).unwrap();
        let (mut own, mut shared) = (0, 0);
        for (k, &f) in s.f_hz.iter().enumerate() {
            if !(90.0..=110.0).contains(&f) {
                continue;
            }
            let find = |b: &BandEstimate| b.f_hz.iter().position(|&x| (x - f).abs() < 1e-9);
            let (il, ih) = (find(&low), find(&high));
            match (il, ih) {
                (Some(i), None) => {
                    own += 1;
                    assert!(
                        (s.h[k] - low.h[i]).norm() <= 1e-12 * low.h[i].norm(),
                        "line {f} Hz is the low band's own value"
                    );
                    // Its own random error, plus the window's bias term of a Welch band.
                    assert!(s.rel_err[k] >= low.rel_err[i], "line {f} Hz: its own error");
                }
                (Some(i), Some(j)) => {
                    shared += 1;
                    assert!(
                        s.rel_err[k] < low.rel_err[i].min(high.rel_err[j]),
                        "a common line combines both bands"
                    );
                    assert!((s.h[k] - low.h[i]).norm() > 1e-9 * low.h[i].norm());
                }
                _ => panic!("grid line {f} Hz belongs to no band"),
            }
        }
        assert!(own > 10 && shared > 10, "own {own}, shared {shared}");
    }

    #[test]
    fn wrong_sensitivity_triggers_the_mismatch_warning() {
        let low = run((5.0, 120.0), 2048, 1, 1.0);
        let high = run((80.0, 400.0), 1024, 3, 1.2);
        let s = stitch(&[low, high]).unwrap();
        let w = s
            .warnings
            .iter()
            .find(|w| matches!(w, Warning::BandMismatch { .. }))
            .expect("mismatch warning");
        if let Warning::BandMismatch {
            median_gain_ratio, ..
        } = w
        {
            assert!(
                (median_gain_ratio - 1.2).abs() < 0.02,
                "{median_gain_ratio}"
            );
        }
        assert!(w.to_string().contains("sensitivities"));
    }

    #[test]
    fn gap_between_bands_is_reported() {
        let low = run((5.0, 100.0), 1024, 5, 1.0);
        let high = run((150.0, 400.0), 1024, 7, 1.0);
        let s = stitch(&[low, high]).unwrap();
        assert!(s.warnings.contains(&Warning::BandGap {
            f_lo_hz: 100.0,
            f_hi_hz: 150.0
        }));
        assert!(s.overlaps.is_empty());
    }

    #[test]
    fn leakage_free_band_is_preferred_at_a_lightly_damped_peak() {
        // ζ = 0.004 at 100 Hz: B_r = 0.8 Hz.
        let h = |f: f64| {
            let r = f / 100.0;
            Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 2.0 * 0.004 * r)
        };
        // Period-locked: 2 s chirp periods (0.5 Hz lines), 20..200 Hz.
        let chirp = PeriodicChirp {
            f_start_hz: 20.0,
            f_stop_hz: 200.0,
            period_s: 2.0,
            n_periods: 1,
            sample_rate_hz: FS,
            shape: ChirpShape::Linear,
            ..PeriodicChirp::default()
        };
        let x1 = generate(&chirp).unwrap();
        let y1 = filter_circular(&x1, FS, h);
        let x: Vec<f64> = x1.iter().copied().cycle().take(8 * x1.len()).collect();
        let noise = random_signal(x.len(), 9);
        let y: Vec<f64> = y1
            .iter()
            .copied()
            .cycle()
            .zip(&noise)
            .map(|(v, e)| v + 1e-3 * e)
            .collect();
        let sync = synchronous_estimate(
            &SyncConfig {
                period: PeriodSpec::Seconds(2.0),
                sample_rate_hz: FS,
                ..SyncConfig::default()
            },
            &x,
            &[&y],
        )
        .unwrap()
        .frf(0)
        .unwrap();
        let sync_band = BandEstimate::from_frf("chirp", (20.0, 200.0), &sync);
        assert!(sync_band.leakage_free);
        // Windowed noise run with 1 Hz lines: strongly biased at the peak.
        let n = 1 << 18;
        let xn = generate(&BandNoise {
            band_hz: (20.0, 300.0),
            sample_rate_hz: FS,
            n_samples: n,
            rms: 1.0,
            seed: 11,
        })
        .unwrap();
        let en = random_signal(n, 12);
        let yn: Vec<f64> = filter_circular(&xn, FS, h)
            .iter()
            .zip(&en)
            .map(|(v, e)| v + 0.01 * e)
            .collect();
        let welch = estimate(
            &AnalysisConfig {
                segment_len: 1000,
                sample_rate_hz: FS,
                ..AnalysisConfig::default()
            },
            &xn,
            &[&yn],
        )
        .unwrap()
        .frf(0)
        .unwrap();
        let welch_band = BandEstimate::from_frf("noise", (20.0, 300.0), &welch);
        let k_peak = welch.f_hz.iter().position(|f| *f == 100.0).unwrap();
        let welch_err = (welch.h1[k_peak] - h(100.0)).norm() / h(100.0).norm();
        assert!(
            welch_err > 5.0 * welch.rel_err[k_peak],
            "windowed estimate is biased at the peak"
        );
        let s = stitch(&[welch_band, sync_band]).unwrap();
        let i = s.f_hz.iter().position(|f| *f == 100.0).unwrap();
        assert_eq!(
            s.dominant_band[i], 1,
            "peak line from the leakage-free band"
        );
        let err = (s.h[i] - h(100.0)).norm() / h(100.0).norm();
        assert!(err < 1e-3, "stitched peak error {err}");
        // Away from the peak both bands contribute and agree.
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    }
}
