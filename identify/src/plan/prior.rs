//! What is believed of the structure before the test: the design model, or the model a
//! previous identification fitted ([`Prior::from_fit`]), with how well its mode frequencies are
//! known.
//!
//! The prior is a [`TruthSpec`] of the design model: planning predicts from the model it makes
//! ([`true_model`]), and the plan's simulation spec gives `ident simulate` the same table, so a
//! simulated execution of the plan has the prior as its truth.

use std::collections::BTreeMap;

use super::bands::{DesignConfig, Resonance, ResonanceKind};
use super::violin::{PlannedViolin, ViolinAssumption, ViolinCheck, violin_modes};
use crate::error::{Error, Result};
use crate::identification::{FitSummary, LinkResult, ViolinResult};
use crate::model_def::{BuiltModel, ModelDef};
use crate::modes::damped_modes;
use crate::simulate::{TruthSpec, ViolinTruthSpec, true_model};

/// The least relative frequency uncertainty a fitted prior is given: a fit's σ hold the
/// tested structure, not the one shaken again after remounting.
pub const MIN_FIT_UNCERTAINTY: f64 = 0.01;
/// The largest relative frequency uncertainty a prior may have (a band reaches f(1 − u)).
const MAX_UNCERTAINTY: f64 = 0.9;
/// A fitted prior's mode frequencies are known to this many standard deviations.
pub const FIT_UNCERTAINTY_SIGMAS: f64 = 3.0;

/// Where a prior comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum PriorSource {
    /// The design model.
    Design,
    /// A previous identification's fit.
    Fit,
}

/// The model a test is planned on.
#[derive(Debug, Clone)]
pub struct Prior {
    /// Where it comes from.
    pub source: PriorSource,
    /// The design model changed as the prior says; its `stiffness_factors` (the prior stiffness
    /// over the design's, per link; none for the design model) turn the corrections a fit
    /// started from the prior reports into the design's.
    pub spec: TruthSpec,
    /// The model it makes.
    pub model: BuiltModel,
    /// The relative uncertainty of its mode frequencies.
    pub frequency_uncertainty: f64,
    /// The violin modes a test must find, with [`Prior::with_violin`]; empty otherwise.
    pub violin: Vec<PlannedViolin>,
    /// The prior without violin coupling, with [`Prior::with_violin`]: the chain a fit has.
    pub plain: Option<BuiltModel>,
    /// The relative uncertainty of each violin mode an earlier test measured, by (link, order).
    measured_violin: BTreeMap<(String, usize), f64>,
}

impl Prior {
    /// The design model, its mode frequencies known to `cfg.nominal_frequency_uncertainty`.
    pub fn design(def: &ModelDef, cfg: &DesignConfig) -> Result<Prior> {
        let spec = TruthSpec::default();
        let (model, _, _) = true_model(def, &spec)?;
        Ok(Prior {
            source: PriorSource::Design,
            spec,
            model,
            frequency_uncertainty: cfg.nominal_frequency_uncertainty,
            violin: Vec::new(),
            plain: None,
            measured_violin: BTreeMap::new(),
        })
    }

    /// The model a previous identification fitted to `def`: every link's correction and
    /// damping, every fitted mass, and the violin modes it measured (as the wires' couplings,
    /// frequencies and damping ratios). Its mode frequencies are known to
    /// [`FIT_UNCERTAINTY_SIGMAS`] times the largest link's σ of f (half its correction's
    /// relative σ: f ∝ √k), at least [`MIN_FIT_UNCERTAINTY`]. `what` names the source in errors.
    pub fn from_fit(
        def: &ModelDef,
        what: &str,
        links: &[LinkResult],
        fit: Option<&FitSummary>,
        violin: &[ViolinResult],
    ) -> Result<Prior> {
        let fit = fit.ok_or_else(|| Error::Missing {
            part: what.into(),
            key: "fit".into(),
            hint: "the analysis fitted no model; plan on the design model instead".into(),
        })?;
        if !fit.accepted {
            return Err(Error::Unsupported {
                part: format!("{what}: fit"),
                reason: format!(
                    "the model was rejected ({}); its values are no prior",
                    fit.reason.as_deref().unwrap_or("no reason given")
                ),
            });
        }
        let mut spec = TruthSpec {
            note: format!("the prior: the model fitted in {what}"),
            ..TruthSpec::default()
        };
        let mut worst_rel = 0.0f64;
        for l in links {
            let missing = |key: &str| Error::Missing {
                part: format!("{what}: link `{}`", l.name),
                key: key.into(),
                hint: "every link must have been identified for its fit to be a prior".into(),
            };
            let c = l.correction.ok_or_else(|| missing("correction"))?;
            let s = l.correction_std.ok_or_else(|| missing("correction_std"))?;
            let z = l.zeta_fit.ok_or_else(|| missing("zeta_fit"))?;
            Error::positive(format!("{what}: link `{}`: correction", l.name), c)?;
            spec.stiffness_factors.insert(l.name.clone(), c);
            spec.damping_ratios.insert(l.name.clone(), z);
            worst_rel = worst_rel.max(0.5 * s / c);
        }
        let chain = matches!(def, ModelDef::Chain(_));
        for p in &fit.params {
            // A chain's links are set by their corrections and damping above; any other
            // model's fitted parameters (`stiffness.scale`, …) are its prior as they are.
            let mass = p.name.ends_with(".mass") || p.name.ends_with(".inertia");
            if let Some(v) = p.value
                && (mass || !chain)
            {
                spec.params.insert(p.name.clone(), v);
                if !chain && let Some(rel) = p.std.map(|s| s / v.abs()) {
                    worst_rel = worst_rel.max(0.5 * rel);
                }
            }
        }
        // (link, order, f, ζ, ε) of every violin mode the fit measured.
        type Found<'v> = (&'v str, u32, f64, Option<f64>, Option<f64>);
        let mut measured_violin = BTreeMap::new();
        let found: Vec<Found<'_>> = violin
            .iter()
            .filter_map(|v| {
                Some((
                    v.link.as_deref()?,
                    v.order?,
                    v.f_meas_hz?,
                    v.zeta_meas,
                    v.coupling,
                ))
            })
            .collect();
        if !found.is_empty() {
            let median = |mut v: Vec<f64>| -> Option<f64> {
                v.sort_by(f64::total_cmp);
                (!v.is_empty()).then(|| v[v.len() / 2])
            };
            let coupling = median(found.iter().filter_map(|f| f.4).collect());
            let zeta = median(found.iter().filter_map(|f| f.3).collect());
            if let (Some(coupling), Some(damping_ratio)) = (coupling, zeta) {
                spec.violin = Some(ViolinTruthSpec {
                    coupling,
                    damping_ratio,
                    orders: found.iter().map(|f| f.1 as usize).max().unwrap_or(1),
                    draw: None,
                });
                for v in violin {
                    if let (Some(link), Some(order), Some(f), Some(s)) =
                        (&v.link, v.order, v.f_meas_hz, v.f_meas_std_hz)
                    {
                        measured_violin.insert(
                            (link.clone(), order as usize),
                            (FIT_UNCERTAINTY_SIGMAS * s / f).max(MIN_FIT_UNCERTAINTY),
                        );
                    }
                }
                for &(link, order, f, z, c) in &found {
                    spec.params
                        .insert(format!("violin.{link}.{order}.frequency"), f);
                    if let Some(z) = z {
                        spec.params
                            .insert(format!("violin.{link}.{order}.damping_ratio"), z);
                    }
                    if let Some(c) = c {
                        spec.params.insert(format!("violin.{link}.coupling"), c);
                    }
                }
            }
        }
        let frequency_uncertainty = (FIT_UNCERTAINTY_SIGMAS * worst_rel).max(MIN_FIT_UNCERTAINTY);
        if !(frequency_uncertainty < MAX_UNCERTAINTY) {
            return Err(Error::InvalidValue {
                what: format!("{what}: the fit's relative σ of its mode frequencies, times 3"),
                expected: format!("below {MAX_UNCERTAINTY}: a fit this uncertain is no prior"),
                got: frequency_uncertainty,
            });
        }
        let (model, _, _) = true_model(def, &spec)?;
        Ok(Prior {
            source: PriorSource::Fit,
            spec,
            model,
            frequency_uncertainty,
            violin: Vec::new(),
            plain: None,
            measured_violin,
        })
    }

    /// The prior made ready for the `violin=found` target: a prior without violin coupling (the
    /// design model, or a fit that measured none) is given `assume`'s coupling and damping on
    /// every wire, with as many orders as the wire with the most below the top of `range_hz`;
    /// [`Prior::violin`] lists its violin modes inside `range_hz` (a measured one known to its
    /// fit's σ as the modes are, any other to `assume.frequency_uncertainty`), and
    /// [`Prior::plain`] is the prior without the coupling.
    pub fn with_violin(
        mut self,
        def: &ModelDef,
        assume: &ViolinAssumption,
        range_hz: (f64, f64),
    ) -> Result<Prior> {
        assume.validate()?;
        let refused = |reason: &str| Error::Unsupported {
            part: "test plan: target violin=found".into(),
            reason: reason.into(),
        };
        let Some(chain) = self.model.chain() else {
            return Err(refused("violin modes are predicted for chain models only"));
        };
        if self.spec.violin.is_none() {
            let orders = chain
                .link_predictions_up_to(range_hz.1, 64)?
                .iter()
                .map(|p| p.violin_hz.len())
                .max()
                .unwrap_or(0);
            if orders == 0 {
                return Err(refused(
                    "the model predicts no violin mode below the top of the analysis range (a \
                     wire with geometry and load)",
                ));
            }
            self.spec.violin = Some(ViolinTruthSpec {
                coupling: assume.coupling,
                damping_ratio: assume.damping_ratio,
                orders,
                draw: None,
            });
            self.model = true_model(def, &self.spec)?.0;
        }
        let mut plain = self.spec.clone();
        plain.violin = None;
        plain.params.retain(|name, _| !name.starts_with("violin."));
        self.plain = Some(true_model(def, &plain)?.0);
        let measured = &self.measured_violin;
        self.violin = violin_modes(&self.model, range_hz, |link, order| {
            measured
                .get(&(link.to_string(), order))
                .copied()
                .unwrap_or(assume.frequency_uncertainty)
        });
        if self.violin.is_empty() {
            return Err(refused(
                "no wire of the model has a violin mode inside the analysis range",
            ));
        }
        Ok(self)
    }

    /// What the `violin=found` target checks, after [`Prior::with_violin`].
    pub fn violin_check(&self) -> Option<ViolinCheck<'_>> {
        Some(ViolinCheck {
            structure: &self.model,
            plain: self.plain.as_ref()?,
            modes: &self.violin,
        })
    }

    /// Its violin modes as bands must hold them.
    pub fn violin_resonances(&self) -> Vec<Resonance> {
        self.violin
            .iter()
            .enumerate()
            .map(|(i, v)| v.resonance(i))
            .collect()
    }

    /// Its modes inside `range_hz`, each with the prior's frequency uncertainty.
    pub fn resonances(&self, range_hz: (f64, f64)) -> Result<Vec<Resonance>> {
        Ok(damped_modes(&self.model.model().mck()?)?
            .into_iter()
            .filter(|m| m.f_hz > 0.0)
            .enumerate()
            .filter(|(_, m)| m.f_hz >= range_hz.0 && m.f_hz <= range_hz.1)
            .map(|(i, m)| Resonance {
                kind: ResonanceKind::Mode,
                index: i + 1,
                f_hz: m.f_hz,
                zeta: m.zeta,
                uncertainty: self.frequency_uncertainty,
            })
            .collect())
    }
}
