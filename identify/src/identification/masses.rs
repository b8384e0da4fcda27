//! The masses a manifest gives to ±σ (`mass_std_kg`): fitted with the stiffnesses where the
//! data determine them, held with their spread where they do not.
//!
//! A mass error the fit cannot follow leaves a residual where the data are good: at 40 dB a 2 %
//! error in one of a three-mass chain's masses doubles the residual and moves the modes the
//! model predicts off the measured ones. So the masses are **freed** (`crate::fit`, "Masses known
//! beforehand"):
//! - a chain driven at its base ([`ChainModel::scale_is_invisible`]) shows its masses only
//!   relative to each other. When some body's mass is exact, it anchors the scale and every
//!   uncertain mass is freed; otherwise the first uncertain body is the anchor, the others are
//!   freed relative to it, and the common factor is placed by the priors ([`ScaleGauge`]);
//! - any other chain shows its masses themselves: every uncertain mass is freed.
//!
//! When the data do not determine a freed mass (its σ above [`crate::IDENTIFIED_MAX_REL_STD`],
//! a body no channel sees, a band without the modes that move it), the fit is repeated with
//! every uncertain mass **held** at its nominal value, its spread entering the covariance as a
//! systematic part ([`ConsiderParam`]), and a `masses-held` warning says so.

use crate::chain::ChainModel;
use crate::error::Result;
use crate::fit::{ConsiderParam, FitConfig, FitResult, KnownParam, ScaleGauge};
use crate::params::Parameterized;

/// How one fit treats the uncertain masses.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MassTreatment {
    /// The masses freed (inertia parameter names).
    pub freed: Vec<String>,
    /// The common scale's anchor and priors, when the scale is invisible and no mass is exact.
    pub gauge: Option<ScaleGauge>,
    /// The masses held, with their spread.
    pub held: Vec<ConsiderParam>,
}

impl MassTreatment {
    /// The masses freed (module documentation), `None` when no mass is uncertain. `f_hz` are
    /// the frequencies the scale's invisibility is checked at.
    pub fn freed(chain: &ChainModel, f_hz: &[f64]) -> Result<Option<Self>> {
        let uncertain = known(chain)?;
        let Some(first) = uncertain.first().cloned() else {
            return Ok(None);
        };
        let names = |k: &[KnownParam]| k.iter().map(|k| k.name.clone()).collect::<Vec<_>>();
        let anchored_by_a_prior =
            uncertain.len() == chain.definition().bodies.len() && chain.scale_is_invisible(f_hz)?;
        Ok(Some(if anchored_by_a_prior {
            let rest = uncertain[1..].to_vec();
            Self {
                freed: names(&rest),
                gauge: Some(ScaleGauge {
                    targets: chain.scale_targets(),
                    anchor: first,
                    known: rest,
                }),
                held: Vec::new(),
            }
        } else {
            Self {
                freed: names(&uncertain),
                gauge: None,
                held: Vec::new(),
            }
        }))
    }

    /// Every uncertain mass held at its nominal value with its spread.
    pub fn held(chain: &ChainModel) -> Self {
        Self {
            freed: Vec::new(),
            gauge: None,
            held: chain
                .inertia_uncertainties()
                .into_iter()
                .map(|(name, std)| ConsiderParam::single(name, std))
                .collect(),
        }
    }

    /// `cfg` with these masses freed, held or placed.
    pub fn apply(&self, cfg: &FitConfig) -> FitConfig {
        let mut out = cfg.clone();
        out.extra.extend(self.freed.iter().cloned());
        out.consider.extend(self.held.iter().cloned());
        out.gauge = self.gauge.clone();
        out
    }

    /// Whether `fit` determined every mass it freed (and the anchor it placed).
    pub fn determined_by(&self, fit: &FitResult) -> bool {
        let anchor = self.gauge.as_ref().map(|g| &g.anchor.name);
        self.freed.iter().chain(anchor).all(|name| {
            fit.param(name)
                .is_some_and(|p| fit.converged && p.is_identified())
        })
    }
}

/// The uncertain inertias of `chain` with their relative σ, in body order.
fn known(chain: &ChainModel) -> Result<Vec<KnownParam>> {
    chain
        .inertia_uncertainties()
        .into_iter()
        .map(|(name, std)| {
            let value = chain.get(&name)?;
            Ok(KnownParam {
                rel_std: std / value,
                name,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::ChainDef;
    use crate::testutil::grail_disk_on_wire;

    fn with_std(mut def: ChainDef, which: &[usize]) -> ChainModel {
        for &i in which {
            let m = def.bodies[i].mass_kg.expect("mass given");
            def.bodies[i].mass_std_kg = Some(0.02 * m);
        }
        ChainModel::new(def).expect("valid chain")
    }

    /// A base-driven chain with every mass uncertain is anchored on its first body and placed by
    /// the priors; with one mass exact, that mass anchors the scale and the others are freed;
    /// with none uncertain there is nothing to do; held, every uncertain mass is a consider
    /// direction of its σ.
    #[test]
    fn the_anchor_is_an_exact_mass_or_the_first_uncertain_one() {
        let def = crate::fit::synth::three_mass([1.0; 3], [0.01; 3])
            .definition()
            .clone();
        let f: Vec<f64> = [3.0, 30.0, 300.0].to_vec();
        let all = with_std(def.clone(), &[0, 1, 2]);
        let t = MassTreatment::freed(&all, &f).unwrap().unwrap();
        let g = t.gauge.as_ref().expect("every mass uncertain: a gauge");
        assert_eq!(g.anchor.name, "disk1.mass");
        assert!((g.anchor.rel_std - 0.02).abs() < 1e-12);
        assert_eq!(t.freed, ["disk2.mass", "cylinder.mass"]);
        assert_eq!(g.known.len(), 2);
        assert!(g.targets.contains(&"wires2.stiffness".to_string()));

        let some = with_std(def.clone(), &[1, 2]);
        let t = MassTreatment::freed(&some, &f).unwrap().unwrap();
        assert!(t.gauge.is_none(), "disk1's exact mass anchors the scale");
        assert_eq!(t.freed, ["disk2.mass", "cylinder.mass"]);

        assert!(
            MassTreatment::freed(&with_std(def.clone(), &[]), &f)
                .unwrap()
                .is_none()
        );

        let held = MassTreatment::held(&all);
        assert!(held.freed.is_empty() && held.gauge.is_none());
        assert_eq!(held.held.len(), 3);
        let cfg = held.apply(&FitConfig::default());
        assert_eq!(cfg.consider.len(), 3);
    }

    /// A fit of the three-mass chain's FRFs (40 dB, masses truly 1–3 % off) with the masses
    /// freed and placed determines every one of them, the anchor included; the same fit stopped
    /// after one iteration does not (not converged), nor one whose data hold only the lowest
    /// mode's quasi-static tail, which leaves the relative masses and the stiffnesses to one
    /// number: there `identify` holds the masses.
    #[test]
    fn the_masses_are_held_unless_the_fit_determines_every_one_it_freed() {
        use crate::fit::synth::{Noise, stitched_lines, synthesize};
        use crate::fit::{MeasuredMode, fit_model};
        let nominal = crate::fit::synth::three_mass([0.7, 0.72, 0.69], [0.01, 0.012, 0.009]);
        let chain = with_std(nominal.definition().clone(), &[0, 1, 2]);
        let mut truth = chain.clone();
        for (name, f) in [
            ("disk1.mass", 1.01),
            ("disk2.mass", 1.03),
            ("cylinder.mass", 0.98),
        ] {
            truth.set(name, truth.get(name).unwrap() * f).unwrap();
        }
        let lines = stitched_lines();
        let t = MassTreatment::freed(&chain, &lines).unwrap().unwrap();
        let cfg = t.apply(&FitConfig::default());
        let data = synthesize(&truth, &lines, Noise::snr40(), 11);
        let none: [MeasuredMode; 0] = [];
        let fit = fit_model(&chain, &data, &none, &cfg).unwrap();
        assert!(t.determined_by(&fit), "{:?}", fit.warnings);
        let stopped = FitConfig {
            max_iterations: 1,
            ..cfg.clone()
        };
        let fit = fit_model(&chain, &data, &none, &stopped).unwrap();
        assert!(!fit.converged);
        assert!(!t.determined_by(&fit));
        let low: Vec<f64> = (0..40).map(|i| 0.5 + 0.05 * i as f64).collect();
        let data = synthesize(&truth, &low, Noise::snr40(), 11);
        let fit = fit_model(&chain, &data, &none, &cfg).unwrap();
        assert!(!t.determined_by(&fit), "{:?}", fit.params);
    }

    /// The base-driven single disk on a wire cannot see its common scale.
    #[test]
    fn a_base_driven_chain_does_not_see_its_common_scale() {
        let chain = ChainModel::new(grail_disk_on_wire()).unwrap();
        assert!(
            chain
                .scale_is_invisible(&[1.0, 10.0, 100.0, 1000.0])
                .unwrap()
        );
    }
}
