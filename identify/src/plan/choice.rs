//! The test: every way of grouping the prior's modes into bands ([`super::bands`]), each given
//! its fewest periods ([`plan_periods`]), the shortest that meets every target chosen; beside
//! it the naive test, one chirp over the whole analysis range, with the periods it needs and
//! with the chosen test's time.

use super::bands::{
    Cluster, DesignConfig, ExcitationKind, Resonance, band_for, clusters, partitions,
};
use super::design::BandDesign;
use super::limits::ShakerLimits;
use super::search::{
    MIN_PERIODS, PlanSetting, PlanTargets, PlannedTest, SearchConfig, plan_periods, violin_missed,
    worst, worst_fit,
};
use crate::error::{Error, Result};
use crate::quantity::Quantity;

/// The designs compared and the one chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct TestPlan {
    /// The chosen test.
    pub chosen: PlannedTest,
    /// Every grouping tried, with its fewest periods, the chosen among them.
    pub candidates: Vec<PlannedTest>,
    /// One chirp over the analysis range with the fewest periods that meet the targets.
    pub naive: PlannedTest,
    /// The same chirp, as many periods as fit in the chosen test's time.
    pub naive_same_time: PlannedTest,
    /// The prior's modes and violin modes in the analysis range that no band can hold (the
    /// limits cover no frequency near them).
    pub unexcited: Vec<Resonance>,
}

/// What a test is planned for: the prior's modes, the limits and the input's quantity.
#[derive(Debug, Clone, Copy)]
pub struct PlanInputs<'a> {
    /// The prior's modes in the analysis range.
    pub resonances: &'a [Resonance],
    /// The violin modes a band must hold (for the `violin_found` target; else empty).
    pub violin: &'a [Resonance],
    /// What the shaker can do.
    pub limits: &'a ShakerLimits,
    /// The input channel's quantity.
    pub input: Quantity,
}

/// The bands of one grouping, named `band-1`, `band-2`, … in frequency order.
fn grouping_bands(
    groups: &[Cluster],
    inputs: &PlanInputs<'_>,
    cfg: &DesignConfig,
    max_period_s: f64,
) -> Option<Vec<BandDesign>> {
    groups
        .iter()
        .enumerate()
        .map(|(i, g)| {
            band_for(
                format!("band-{}", i + 1),
                g.band_hz,
                &g.modes,
                inputs.limits,
                inputs.input,
                cfg,
                max_period_s,
            )
        })
        .collect()
}

/// The naive band: one chirp over the longest stretch of `range_hz` the limits cover.
fn naive_band(
    inputs: &PlanInputs<'_>,
    range_hz: (f64, f64),
    cfg: &DesignConfig,
    max_period_s: f64,
) -> Option<BandDesign> {
    let stretch = inputs
        .limits
        .amplitude
        .covered(range_hz)
        .into_iter()
        .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))?;
    let inside: Vec<Resonance> = inputs
        .resonances
        .iter()
        .chain(inputs.violin)
        .filter(|m| m.f_hz >= stretch.0 && m.f_hz <= stretch.1)
        .copied()
        .collect();
    // The naive test is a chirp whatever the planned bands are.
    let chirp = DesignConfig {
        excitation: ExcitationKind::Chirp,
        ..*cfg
    };
    band_for(
        "broadband".into(),
        stretch,
        &inside,
        inputs.limits,
        inputs.input,
        &chirp,
        max_period_s,
    )
}

/// Met first, by time; then those meeting every target of the fit; then the fewest violin
/// modes missed; then, meeting the fit's targets, by time, else by how near they come.
fn better(a: &PlannedTest, b: &PlannedTest) -> bool {
    match (a.met, b.met) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.duration_s < b.duration_s,
        (false, false) => {
            let (wa, wb) = (worst_fit(&a.values), worst_fit(&b.values));
            let (fa, fb) = (wa <= 1.0, wb <= 1.0);
            let (va, vb) = (violin_missed(&a.values), violin_missed(&b.values));
            if fa != fb {
                fa
            } else if va != vb {
                va < vb
            } else if fa {
                a.duration_s < b.duration_s
            } else {
                wa < wb
            }
        }
    }
}

/// The shortest test that meets `targets` (module documentation).
pub fn plan_test(
    setting: &PlanSetting<'_>,
    inputs: &PlanInputs<'_>,
    targets: &PlanTargets,
    design: &DesignConfig,
    search: &SearchConfig,
) -> Result<TestPlan> {
    design.validate()?;
    inputs.limits.validate(inputs.input)?;
    let every: Vec<Resonance> = inputs
        .resonances
        .iter()
        .chain(inputs.violin)
        .copied()
        .collect();
    for m in &every {
        if !(m.zeta.is_finite() && m.zeta > 0.0 && m.f_hz.is_finite() && m.f_hz > 0.0) {
            return Err(Error::Unsupported {
                part: format!("test plan: the prior's mode {} at {} Hz", m.index, m.f_hz),
                reason: format!(
                    "its damping ratio is {}: a band's period resolves a mode's half-power band, \
                     which an undamped mode does not have; give the model damping",
                    m.zeta
                ),
            });
        }
    }
    // The longest period: the fewest periods of one band within the test's time.
    let max_period_s = search.max_duration_s / MIN_PERIODS as f64;
    let (groups, unexcited) = clusters(&every, setting.range_hz, inputs.limits, design);
    let groupings = partitions(&groups);
    let naive_design =
        naive_band(inputs, setting.range_hz, design, max_period_s).ok_or_else(|| {
            Error::Unsupported {
                part: "test plan".into(),
                reason: format!(
                    "the shaker limits cover no part of the analysis range {}–{} Hz",
                    setting.range_hz.0, setting.range_hz.1
                ),
            }
        })?;
    // A grouping that cannot be planned (a band beyond the samples one period may have) is
    // left out; the naive band's error stands when nothing can be.
    let mut candidates = Vec::new();
    for g in &groupings {
        if let Some(bands) = grouping_bands(g, inputs, design, max_period_s)
            && let Ok(p) = plan_periods(setting, &bands, targets, search)
        {
            candidates.push(p);
        }
    }
    let naive = plan_periods(
        setting,
        std::slice::from_ref(&naive_design),
        targets,
        search,
    )?;
    // The broadband chirp is a design too: a test need not split at all.
    let mut chosen = naive.clone();
    for c in &candidates {
        if better(c, &chosen) {
            chosen = c.clone();
        }
    }
    let periods =
        ((chosen.duration_s / naive.bands[0].duration_s() * naive.bands[0].periods as f64).floor()
            as usize)
            .max(MIN_PERIODS);
    let same_time_bands = vec![BandDesign {
        periods,
        ..naive.bands[0].clone()
    }];
    let values = setting.evaluate(&same_time_bands, targets)?;
    let naive_same_time = PlannedTest {
        met: worst(&values) <= 1.0,
        values,
        duration_s: same_time_bands[0].duration_s(),
        bands: same_time_bands,
    };
    Ok(TestPlan {
        chosen,
        candidates,
        naive,
        naive_same_time,
        unexcited,
    })
}
