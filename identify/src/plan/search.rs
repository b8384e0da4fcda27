//! The fewest periods per band that reach the targets: the test time a set of bands needs.
//! Targets bound every link's correction and damping σ and every fitted mode's frequency σ, and
//! ask every predicted violin mode to be found.
//!
//! The random error of every line of a band falls as 1/√M with the M periods averaged, and the
//! test time grows as M + 1 periods; the systematic parts of σ (held masses, skews, violin
//! orders) do not fall at all. With the `violin_found` target each band first gets the fewest
//! periods that find the violin modes it holds ([`PlanSetting::violin_floors`]; a mode no number
//! of periods within the limits finds is stated, with the best value reached, and takes no
//! time). Starting from these floors ([`MIN_AVERAGED_PERIODS`] per band otherwise), the search doubles
//! the averaged periods of the band that lowers the worst target ratio (predicted σ over its
//! target, the largest over every link and target) most per second of test time added, until
//! every target is met or no band can lower it; then it takes each band down to the fewest
//! periods that still meet every target (a bisection per band). Each step is one
//! identification of a predicted measurement ([`super::predicted_measurement`]).

use std::collections::BTreeMap;

use super::design::BandDesign;
use super::predict::{predicted_measurement, predicted_run};
use super::violin::{DETECTION_PROBABILITY, ViolinCheck};
use crate::error::{Error, Result};
use crate::fit::FitParams;
use crate::identification::identify;
use crate::model_def::BuiltModel;
use crate::quantity::ChannelMap;
use crate::simulate::MAX_RUN_SAMPLES;
use dsp::ChannelNoise;

/// The fewest periods averaged in a band: two, whose random error the estimator pools over
/// neighbouring lines ([`dsp::LINE_ERROR_DOF`]).
pub const MIN_AVERAGED_PERIODS: usize = 2;
/// Periods of a band at the start of the search: the transient and [`MIN_AVERAGED_PERIODS`].
pub const MIN_PERIODS: usize = MIN_AVERAGED_PERIODS + 1;
/// The ratio that stands for a σ the identification withholds (not identified).
const WITHHELD_RATIO: f64 = 1e12;

/// What a planned test must reach; `None`: no target of that kind.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanTargets {
    /// Every link's `correction_std` at most this.
    pub correction_std: Option<f64>,
    /// Every link's `zeta_fit_std / zeta_fit` at most this.
    pub zeta_rel_std: Option<f64>,
    /// Every fitted mode's `f_fit_std_hz / f_fit_hz` in the analysis range at most this.
    pub f_rel_std: Option<f64>,
    /// Every predicted violin mode in the analysis range found by the violin search
    /// ([`super::ViolinCheck`]).
    pub violin_found: bool,
}

impl PlanTargets {
    /// Whether no target is given.
    pub fn is_empty(&self) -> bool {
        self.correction_std.is_none()
            && self.zeta_rel_std.is_none()
            && self.f_rel_std.is_none()
            && !self.violin_found
    }
}

/// Limits of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchConfig {
    /// Periods of one band at most.
    pub max_periods: usize,
    /// The whole test's time at most, s.
    pub max_duration_s: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            max_periods: 4096,
            max_duration_s: 4.0 * 3600.0,
        }
    }
}

/// A kind of target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetKind {
    /// A link's `correction_std`.
    CorrectionStd,
    /// A link's `zeta_fit_std / zeta_fit`.
    ZetaRelStd,
    /// A mode's `f_fit_std_hz / f_fit_hz`.
    FRelStd,
    /// A violin mode's detection: the probability that the violin search misses it
    /// ([`super::ViolinCheck`]; at most 1 − [`super::DETECTION_PROBABILITY`]: found).
    ViolinFound,
}

/// One target of one link or mode, with the value the planned test is predicted to reach
/// (infinite when the identification would withhold it).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetValue {
    /// The link, the mode (`mode N`) or the violin mode (`LINK violin N`).
    pub name: String,
    /// Which target.
    pub kind: TargetKind,
    /// The predicted value.
    pub predicted: f64,
    /// The target.
    pub target: f64,
    /// For a violin mode no band can find within the limits, the best value the band holding
    /// it reaches there (at the most periods the limits allow).
    pub best_reachable: Option<f64>,
}

impl TargetValue {
    /// Whether the predicted value meets the target.
    pub fn is_met(&self) -> bool {
        self.predicted <= self.target
    }
}

/// The outcome of [`plan_periods`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedTest {
    /// The bands with their periods.
    pub bands: Vec<BandDesign>,
    /// Every target of every link, predicted.
    pub values: Vec<TargetValue>,
    /// The test's time, s.
    pub duration_s: f64,
    /// Every target met; otherwise `values` holds the best reached within the limits.
    pub met: bool,
}

/// The test the channels of `maps` (named `outputs`) give the prior model `nominal` under
/// `noise`, over the analysis range `range_hz`.
#[derive(Debug, Clone, Copy)]
pub struct PlanSetting<'a> {
    /// The prior model.
    pub nominal: &'a BuiltModel,
    /// The output channels.
    pub maps: &'a [ChannelMap],
    /// Their names.
    pub outputs: &'a [String],
    /// The channels' noise.
    pub noise: &'a ChannelNoise,
    /// The analysis range, Hz.
    pub range_hz: (f64, f64),
    /// The fit's parameters.
    pub params: &'a FitParams,
    /// Per link, the prior's stiffness over the design's (the prior's `stiffness_factors`):
    /// corrections are reported relative to the design. A link not named has 1.
    pub design_factors: &'a BTreeMap<String, f64>,
    /// The violin modes to find, for the `violin_found` target.
    pub violin: Option<ViolinCheck<'a>>,
}

impl PlanSetting<'_> {
    /// The range `ident run` analyses a test of `bands` over: the union of their bands cut to
    /// `range_hz`.
    pub fn analysed_range(&self, bands: &[BandDesign]) -> (f64, f64) {
        let lo = bands
            .iter()
            .map(|b| b.band_hz.0)
            .fold(f64::INFINITY, f64::min);
        let hi = bands.iter().map(|b| b.band_hz.1).fold(0.0, f64::max);
        (lo.max(self.range_hz.0), hi.min(self.range_hz.1))
    }

    /// Every target of every link that `bands` reach.
    pub fn evaluate(
        &self,
        bands: &[BandDesign],
        targets: &PlanTargets,
    ) -> Result<Vec<TargetValue>> {
        let measured = predicted_measurement(
            self.nominal.model(),
            self.maps,
            self.outputs.to_vec(),
            bands,
            self.noise,
            self.analysed_range(bands),
        )?;
        let id = identify(self.nominal, self.maps, Some(&measured), self.params)?;
        let mut out = Vec::new();
        for link in &id.links {
            if let Some(target) = targets.correction_std {
                out.push(TargetValue {
                    name: link.name.clone(),
                    kind: TargetKind::CorrectionStd,
                    predicted: link.correction_std.map_or(f64::INFINITY, |s| {
                        s * self.design_factors.get(&link.name).copied().unwrap_or(1.0)
                    }),
                    target,
                    best_reachable: None,
                });
            }
            if let Some(target) = targets.zeta_rel_std {
                let rel = match (link.zeta_fit_std, link.zeta_fit) {
                    (Some(s), Some(z)) if z > 0.0 => s / z,
                    _ => f64::INFINITY,
                };
                out.push(TargetValue {
                    name: link.name.clone(),
                    kind: TargetKind::ZetaRelStd,
                    predicted: rel,
                    target,
                    best_reachable: None,
                });
            }
        }
        if let Some(target) = targets.f_rel_std {
            let (lo, hi) = self.range_hz;
            for m in &id.modes {
                if !m.f_pred_hz.is_some_and(|f| f >= lo && f <= hi) {
                    continue;
                }
                let rel = match (m.f_fit_std_hz, m.f_fit_hz) {
                    (Some(s), Some(f)) if f > 0.0 => s / f,
                    _ => f64::INFINITY,
                };
                out.push(TargetValue {
                    name: format!("mode {}", m.index),
                    kind: TargetKind::FRelStd,
                    predicted: rel,
                    target,
                    best_reachable: None,
                });
            }
        }
        if targets.violin_found
            && let Some(check) = &self.violin
        {
            for v in check.modes {
                out.push(TargetValue {
                    name: v.name(),
                    kind: TargetKind::ViolinFound,
                    predicted: check.miss_probability(
                        self.maps,
                        &measured.runs,
                        self.range_hz,
                        v,
                    )?,
                    target: 1.0 - DETECTION_PROBABILITY,
                    best_reachable: None,
                });
            }
        }
        Ok(out)
    }
}

/// Per band, the fewest periods that find every violin mode it holds; and the violin modes (by
/// index) that no band finds within the limits, with the best value their band reaches.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct ViolinFloors {
    periods: Vec<usize>,
    unreachable: Vec<(usize, f64)>,
}

impl PlanSetting<'_> {
    /// The violin modes' floors of `bands` (with the `violin_found` target; every band
    /// [`MIN_PERIODS`] otherwise). A band's violin modes are found on its own run (its lines,
    /// error and averages; the violin search searches each band on its own): the periods are
    /// doubled until every one of them is found or the limits stop it, and then bisected to the
    /// fewest that find those that can be.
    fn violin_floors(
        &self,
        bands: &[BandDesign],
        targets: &PlanTargets,
        cfg: &SearchConfig,
    ) -> Result<ViolinFloors> {
        let mut floors = ViolinFloors {
            periods: vec![MIN_PERIODS; bands.len()],
            unreachable: Vec::new(),
        };
        let Some(check) = self.violin.filter(|_| targets.violin_found) else {
            return Ok(floors);
        };
        let mut held_somewhere = vec![false; check.modes.len()];
        for (b, band) in bands.iter().enumerate() {
            let held: Vec<usize> = (0..check.modes.len())
                .filter(|&i| check.modes[i].held_by(band.band_hz, self.range_hz))
                .collect();
            // The most periods the limits give the band on its own.
            let cap = most_periods(band, cfg).min(
                (cfg.max_duration_s * band.sample_rate_hz / band.period_samples() as f64 + 1e-9)
                    .floor() as usize,
            );
            if held.is_empty() || cap < MIN_PERIODS {
                continue;
            }
            let ratios = |periods: usize| -> Result<Vec<f64>> {
                let run = predicted_run(
                    self.nominal.model(),
                    self.maps,
                    &BandDesign {
                        periods,
                        ..band.clone()
                    },
                    self.noise,
                )?;
                held.iter()
                    .map(|&i| {
                        check.miss_probability(
                            self.maps,
                            std::slice::from_ref(&run),
                            self.range_hz,
                            &check.modes[i],
                        )
                    })
                    .collect()
            };
            let miss_max = 1.0 - DETECTION_PROBABILITY;
            let found = |r: &[f64]| r.iter().all(|&x| x <= miss_max);
            // Doubling until every one is found or the cap; each try kept.
            let mut tried = vec![(MIN_PERIODS, ratios(MIN_PERIODS)?)];
            while let Some((p, r)) = tried.last()
                && !found(r)
                && *p < cap
            {
                let next = (2 * (p - 1) + 1).min(cap);
                tried.push((next, ratios(next)?));
            }
            let (_, last) = tried.last().expect("one try at least");
            let reachable: Vec<bool> = last.iter().map(|&x| x <= miss_max).collect();
            for (j, &i) in held.iter().enumerate() {
                if reachable[j] {
                    held_somewhere[i] = true;
                } else {
                    // The least this band reaches of it, over every number of periods tried.
                    let least = tried.iter().map(|(_, r)| r[j]).fold(1.0, f64::min);
                    floors.unreachable.push((i, least));
                }
            }
            if !reachable.iter().any(|&r| r) {
                continue;
            }
            // Bisection: the fewest periods that find every reachable one, between the most
            // tried that do not and the fewest tried that do.
            let enough = |r: &[f64]| {
                r.iter()
                    .zip(&reachable)
                    .all(|(&x, &ok)| !ok || x <= miss_max)
            };
            let mut hi = tried
                .iter()
                .find(|(_, r)| enough(r))
                .map(|(p, _)| *p)
                .expect("the last try finds every reachable one");
            let mut lo = tried
                .iter()
                .filter(|(p, r)| *p < hi && !enough(r))
                .map(|(p, _)| *p)
                .max();
            while let Some(l) = lo
                && hi - l > 1
            {
                let mid = (l + hi) / 2;
                if enough(&ratios(mid)?) {
                    hi = mid;
                } else {
                    lo = Some(mid);
                }
            }
            floors.periods[b] = hi;
        }
        // A mode some band finds is not unreachable for another; of the others, the least
        // any band reaches (1 for a mode no band holds: its region beyond the limits' cover).
        let mut unreachable = Vec::new();
        for i in (0..check.modes.len()).filter(|&i| !held_somewhere[i]) {
            let least = floors
                .unreachable
                .iter()
                .filter(|(j, _)| *j == i)
                .map(|(_, r)| *r)
                .fold(1.0, f64::min);
            unreachable.push((i, least));
        }
        floors.unreachable = unreachable;
        Ok(floors)
    }
}

/// The worst ratio of predicted value to target.
pub(super) fn worst(values: &[TargetValue]) -> f64 {
    worst_of(values.iter())
}

/// The worst ratio over the targets the fit's σ set (not the violin modes, whose bands are
/// given their periods first: [`PlanSetting::violin_floors`]).
pub(super) fn worst_fit(values: &[TargetValue]) -> f64 {
    worst_of(values.iter().filter(|v| v.kind != TargetKind::ViolinFound))
}

/// How many violin modes are missed.
pub(super) fn violin_missed(values: &[TargetValue]) -> usize {
    values
        .iter()
        .filter(|v| v.kind == TargetKind::ViolinFound && !v.is_met())
        .count()
}

/// Whether `values` find every violin mode of `floors` that some band can find (the miss
/// probability does not fall steadily with the periods: below five averaged the line errors
/// are pooled over more degrees of freedom than five to eight periods give a line, so more
/// periods can lose a mode fewer found).
fn violins_kept(values: &[TargetValue], floors: &ViolinFloors, setting: &PlanSetting<'_>) -> bool {
    values
        .iter()
        .filter(|v| v.kind == TargetKind::ViolinFound && floors.best(&v.name, setting).is_none())
        .all(TargetValue::is_met)
}

impl ViolinFloors {
    /// For the violin mode named `name` that no band finds within the limits, the least miss
    /// probability reached; `None` for every other.
    fn best(&self, name: &str, setting: &PlanSetting<'_>) -> Option<f64> {
        let modes = setting.violin?.modes;
        self.unreachable
            .iter()
            .find(|(i, _)| modes[*i].name() == name)
            .map(|(_, r)| *r)
    }
}

fn worst_of<'v>(values: impl Iterator<Item = &'v TargetValue>) -> f64 {
    values
        .map(|v| {
            let r = v.predicted / v.target;
            if r.is_finite() { r } else { WITHHELD_RATIO }
        })
        .fold(0.0, f64::max)
}

/// The most periods a band may have: `cfg.max_periods`, and no more samples than one simulated
/// run records ([`MAX_RUN_SAMPLES`]).
fn most_periods(band: &BandDesign, cfg: &SearchConfig) -> usize {
    cfg.max_periods
        .min(MAX_RUN_SAMPLES / band.period_samples().max(1))
        .max(MIN_PERIODS)
}

fn duration(bands: &[BandDesign]) -> f64 {
    bands.iter().map(BandDesign::duration_s).sum()
}

/// The fewest periods per band of `bands` (their `periods` are ignored) that reach `targets`
/// (module documentation), within `cfg`'s limits.
pub fn plan_periods(
    setting: &PlanSetting<'_>,
    bands: &[BandDesign],
    targets: &PlanTargets,
    cfg: &SearchConfig,
) -> Result<PlannedTest> {
    if targets.is_empty() {
        return Err(Error::Unsupported {
            part: "test plan".into(),
            reason: "no target given".into(),
        });
    }
    for (what, t) in [
        ("correction_std", targets.correction_std),
        ("zeta_rel_std", targets.zeta_rel_std),
        ("f_rel_std", targets.f_rel_std),
    ] {
        if let Some(t) = t {
            Error::positive(format!("test plan: target {what}"), t)?;
        }
    }
    if cfg.max_periods < MIN_PERIODS {
        return Err(Error::InvalidValue {
            what: "test plan: max_periods".into(),
            expected: format!("at least {MIN_PERIODS}"),
            got: cfg.max_periods as f64,
        });
    }
    let floors = setting.violin_floors(bands, targets, cfg)?;
    let mut current: Vec<BandDesign> = bands
        .iter()
        .zip(&floors.periods)
        .map(|(b, &periods)| BandDesign {
            periods,
            ..b.clone()
        })
        .collect();
    let mut values = setting.evaluate(&current, targets)?;
    for (kind, given, what) in [
        (TargetKind::CorrectionStd, targets.correction_std, "a link"),
        (TargetKind::ZetaRelStd, targets.zeta_rel_std, "a link"),
        (
            TargetKind::FRelStd,
            targets.f_rel_std,
            "a mode of the prior in the analysis range",
        ),
        (
            TargetKind::ViolinFound,
            targets.violin_found.then_some(1.0),
            "predicted violin mode in the analysis range",
        ),
    ] {
        if given.is_some() && !values.iter().any(|v| v.kind == kind) {
            return Err(Error::Unsupported {
                part: format!("test plan: target {kind:?}"),
                reason: format!("the model has no {what} for it to bound"),
            });
        }
    }
    // Doubling: the band whose doubled averages lower the worst ratio most per second.
    while worst_fit(&values) > 1.0 {
        let now = worst_fit(&values).ln();
        // (gain, band, periods, values)
        let mut best: Option<(f64, usize, usize, Vec<TargetValue>)> = None;
        for b in 0..current.len() {
            let p = current[b].periods;
            let doubled = (2 * (p - 1) + 1).min(most_periods(&current[b], cfg));
            if doubled <= p {
                continue;
            }
            let mut candidate = current.clone();
            candidate[b].periods = doubled;
            if duration(&candidate) > cfg.max_duration_s {
                continue;
            }
            let v = setting.evaluate(&candidate, targets)?;
            if !violins_kept(&v, &floors, setting) {
                continue;
            }
            let gain = (now - worst_fit(&v).ln()) / (duration(&candidate) - duration(&current));
            if gain > 0.0 && best.as_ref().is_none_or(|(g, ..)| gain > *g) {
                best = Some((gain, b, doubled, v));
            }
        }
        let Some((_, b, periods, v)) = best else {
            break;
        };
        current[b].periods = periods;
        values = v;
    }
    let fits = worst_fit(&values) <= 1.0 && duration(&current) <= cfg.max_duration_s;
    if fits {
        // Bisection per band: the fewest periods (no fewer than its violin floor) that still
        // meet every target of the fit.
        for b in 0..current.len() {
            // `hi` always meets every target; `at_hi` holds its values once evaluated.
            let (mut lo, mut hi) = (floors.periods[b], current[b].periods);
            let mut at_hi = None;
            while lo < hi {
                let mid = (lo + hi) / 2;
                let mut candidate = current.clone();
                candidate[b].periods = mid;
                let v = setting.evaluate(&candidate, targets)?;
                if worst_fit(&v) <= 1.0 && violins_kept(&v, &floors, setting) {
                    hi = mid;
                    at_hi = Some(v);
                } else {
                    lo = mid + 1;
                }
            }
            if let Some(v) = at_hi {
                current[b].periods = hi;
                values = v;
            }
        }
    }
    for v in values
        .iter_mut()
        .filter(|v| v.kind == TargetKind::ViolinFound)
    {
        v.best_reachable = floors.best(&v.name, setting);
    }
    let met = worst(&values) <= 1.0 && duration(&current) <= cfg.max_duration_s;
    Ok(PlannedTest {
        duration_s: duration(&current),
        bands: current,
        values,
        met,
    })
}
