//! The violin modes a planned test must find (target `violin=found`): for every predicted violin
//! mode of the prior in the analysis range, the probability that `ident run`'s violin search
//! (`crate::violin_match`) misses its narrow peak in the planned test.
//!
//! The search flags a line when q = |H_meas/H_fit − 1|²/(2ε²) exceeds the band's threshold
//! q* ([`crate::detection_threshold`] for the averages its errors rest on, its lines × channels
//! and the false-alarm probability [`crate::VIOLIN_FALSE_ALARM`]), on the channel where q is
//! largest. The fitted chain has no violin coupling, so near the mode H_fit is the prior
//! without it and H_meas the prior with it plus noise: √q = |a + z| with a = |R − 1|/(√2·ε), R
//! the ratio of the two FRFs, ε the planned random error and z complex Gaussian of unit
//! variance, so that P(q ≤ q*) ≈ Φ(√2·(√q* − a)) (the imaginary part of z neglected: the
//! Rician's normal approximation, good where a line can matter, a ≳ 2). The peak is missed
//! when every line near it (within six half-power half-widths and a line) stays below q* on
//! every channel: the product of those probabilities (the lines' and channels' noise are
//! independent).
//!
//! That probability is taken where the test sees least of the peak: the mode halfway between
//! two lines, at the low end, the middle and the high end of its uncertain frequency f(1 ± u),
//! the largest of the three. A line the search leaves out (its coherence, or its pooled error,
//! within reach of noise alone) sees nothing. The target is met when the miss probability is at
//! most 1 − [`DETECTION_PROBABILITY`].

use std::f64::consts::SQRT_2;

use dsp::RunFrfs;
use statrs::distribution::{ContinuousCDF, Normal};

use super::bands::{Resonance, ResonanceKind};
use crate::error::{Error, Result};
use crate::identification::BandSearch;
use crate::model::window_omega;
use crate::model_def::BuiltModel;
use crate::quantity::{ChannelMap, channel_frfs};
use crate::violin_match::ViolinConfig;

/// The probability with which a planned test finds each violin mode it is planned to find.
pub const DETECTION_PROBABILITY: f64 = 0.9;
/// The least reach, relative, of a violin mode's band either side of it: the violin search
/// divides each line's residual by its running median over ±10 % of the frequency
/// ([`crate::violin_match`]), which a band not much wider than the peak would let the peak
/// itself set, hiding it.
pub const MIN_BAND_HALF_WIDTH: f64 = 0.05;
/// The half-power half-widths ζf either side of a violin mode whose lines may see it.
const PEAK_HALF_WIDTHS: f64 = 6.0;
/// The most lines either side of a mode that are looked at.
const PEAK_LINES: usize = 64;

/// What is assumed of violin modes no earlier test measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViolinAssumption {
    /// Each wire's coupling ε of its violin modes into its axial stiffness.
    pub coupling: f64,
    /// Each order's damping ratio ζₙ.
    pub damping_ratio: f64,
    /// The relative uncertainty of a predicted violin frequency (the tension and the free
    /// length, which clamping shifts by a few percent; the violin search matches within ±5 %).
    pub frequency_uncertainty: f64,
}

impl Default for ViolinAssumption {
    /// ε = 0.05 (a weak coupling: the calibration studies use 0.15–0.6), ζₙ = 0.002 (the
    /// studies' median), ±5 %.
    fn default() -> Self {
        Self {
            coupling: 0.05,
            damping_ratio: 0.002,
            frequency_uncertainty: 0.05,
        }
    }
}

impl ViolinAssumption {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        Error::positive("plan: violin coupling", self.coupling)?;
        let z = self.damping_ratio;
        if !(z.is_finite() && z > 0.0 && z < 1.0) {
            return Err(Error::InvalidValue {
                what: "plan: violin damping ratio".into(),
                expected: "in (0, 1)".into(),
                got: z,
            });
        }
        let u = self.frequency_uncertainty;
        let most = ViolinConfig::default().tolerance_rel;
        if !(u.is_finite() && (0.0..=most).contains(&u)) {
            return Err(Error::InvalidValue {
                what: "plan: violin frequency uncertainty".into(),
                expected: format!(
                    "in [0, {most}]: the violin search attributes a peak to a violin mode \
                     within ±{} % of its prediction",
                    most * 100.0
                ),
                got: u,
            });
        }
        Ok(())
    }
}

/// A violin mode of the prior a planned test must find.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedViolin {
    /// The wire.
    pub link: String,
    /// Its order (1 = fundamental).
    pub order: usize,
    /// Its frequency in the prior, Hz.
    pub f_hz: f64,
    /// Its damping ratio in the prior.
    pub damping_ratio: f64,
    /// The relative uncertainty of `f_hz`.
    pub uncertainty: f64,
}

impl PlannedViolin {
    /// The target's name: `LINK violin ORDER`.
    pub fn name(&self) -> String {
        format!("{} violin {}", self.link, self.order)
    }

    /// The mode as a band must hold it; `index` is its place in the list of violin modes. The
    /// band reaches 5 % either side at least (`MIN_BAND_HALF_WIDTH`).
    pub fn resonance(&self, index: usize) -> Resonance {
        Resonance {
            kind: ResonanceKind::Violin,
            index,
            f_hz: self.f_hz,
            zeta: self.damping_ratio,
            uncertainty: self.uncertainty.max(MIN_BAND_HALF_WIDTH),
        }
    }

    /// Where it may be: f(1 ± u), cut to `range_hz` (the search looks nowhere else).
    pub fn region(&self, range_hz: (f64, f64)) -> (f64, f64) {
        (
            (self.f_hz * (1.0 - self.uncertainty)).max(range_hz.0),
            (self.f_hz * (1.0 + self.uncertainty)).min(range_hz.1),
        )
    }

    /// Whether `band_hz` holds the whole of its region in `range_hz`.
    pub fn held_by(&self, band_hz: (f64, f64), range_hz: (f64, f64)) -> bool {
        let (lo, hi) = self.region(range_hz);
        band_hz.0 <= lo && hi <= band_hz.1
    }

    /// The model parameter of its frequency.
    fn frequency_param(&self) -> String {
        format!("violin.{}.{}.frequency", self.link, self.order)
    }
}

/// What the violin target needs: the prior (with its violin coupling) and the same without it,
/// the chain the fit will have.
#[derive(Debug, Clone, Copy)]
pub struct ViolinCheck<'a> {
    /// The prior with its violin coupling (the structure the test will shake).
    pub structure: &'a BuiltModel,
    /// The prior without violin coupling.
    pub plain: &'a BuiltModel,
    /// The modes to find.
    pub modes: &'a [PlannedViolin],
}

impl ViolinCheck<'_> {
    /// The probability that the violin search misses `v` in the planned runs `runs` seen by the
    /// channels of `maps` (module documentation): the least over the runs whose band holds the
    /// whole of [`PlannedViolin::region`] in `range_hz`; 1 when none does.
    pub fn miss_probability(
        &self,
        maps: &[ChannelMap],
        runs: &[RunFrfs],
        range_hz: (f64, f64),
        v: &PlannedViolin,
    ) -> Result<f64> {
        let (lo, hi) = v.region(range_hz);
        let normal = Normal::standard();
        let mut best = 1.0f64;
        for run in runs {
            let Some(first) = run.frfs.first() else {
                continue;
            };
            if !v.held_by(run.band_hz, range_hz) || run.frfs.len() != maps.len() {
                continue;
            }
            let lines = run.lines();
            let search = BandSearch::of(first, lines.len() * maps.len());
            if lines.is_empty() || !search.threshold.is_finite() {
                continue;
            }
            let root = search.threshold.sqrt();
            let df = first.line_spacing_hz();
            let mut worst = 0.0f64;
            for f in [lo, v.f_hz, hi] {
                let mut shifted = self.structure.clone();
                shifted.set(&v.frequency_param(), f)?;
                // The lines either side when the mode lies halfway between two.
                let reach = PEAK_HALF_WIDTHS * v.damping_ratio * f + df;
                let side = ((reach / df).ceil() as usize).clamp(1, PEAK_LINES);
                let probes: Vec<f64> = (0..side)
                    .flat_map(|j| {
                        let d = (j as f64 + 0.5) * df;
                        [f - d, f + d]
                    })
                    .filter(|&p| p > 0.0)
                    .collect();
                let omega: Vec<_> = probes.iter().map(|&p| window_omega(p, 0.0)).collect();
                let with = channel_frfs(shifted.model(), maps, &omega)?;
                let without = channel_frfs(self.plain.model(), maps, &omega)?;
                let mut miss = 1.0;
                for (j, &p) in probes.iter().enumerate() {
                    let k = nearest(&first.f_hz, &lines, p);
                    for (c, e) in run.frfs.iter().enumerate() {
                        let eps = e.best().1[k];
                        if !(eps.is_finite() && eps > 0.0 && search.sees(e, k)) {
                            continue;
                        }
                        let a = (with[c][j] / without[c][j] - 1.0).norm() / (SQRT_2 * eps);
                        // A line where the ratio is not a number sees nothing.
                        if a.is_finite() {
                            miss *= normal.cdf(SQRT_2 * (root - a));
                        }
                    }
                }
                worst = worst.max(miss);
            }
            best = best.min(worst);
        }
        Ok(best)
    }
}

/// The line of `lines` nearest `f_hz` on the grid `f`.
fn nearest(f: &[f64], lines: &[usize], f_hz: f64) -> usize {
    *lines
        .iter()
        .min_by(|&&a, &&b| (f[a] - f_hz).abs().total_cmp(&(f[b] - f_hz).abs()))
        .expect("non-empty lines")
}

/// The violin modes of `model` (its wires' couplings) inside `range_hz`, each with the relative
/// uncertainty `uncertainty(link, order)`.
pub fn violin_modes(
    model: &BuiltModel,
    range_hz: (f64, f64),
    uncertainty: impl Fn(&str, usize) -> f64,
) -> Vec<PlannedViolin> {
    let Some(chain) = model.chain() else {
        return Vec::new();
    };
    let mut out: Vec<PlannedViolin> = chain
        .violin_couplings()
        .into_iter()
        .flat_map(|(link, c)| {
            c.modes
                .iter()
                .enumerate()
                .map(|(i, m)| PlannedViolin {
                    link: link.to_string(),
                    order: i + 1,
                    f_hz: m.frequency_hz,
                    damping_ratio: m.damping_ratio,
                    uncertainty: uncertainty(link, i + 1),
                })
                .collect::<Vec<_>>()
        })
        .filter(|v| v.f_hz >= range_hz.0 && v.f_hz <= range_hz.1)
        .collect();
    out.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    out
}
