//! The truth of a simulated experiment: the nominal model changed as a simulation spec's
//! `[truth]` table says (stiffness factors, damping ratios, named parameters, violin coupling).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::chain::DampingKind;
use crate::element::Element;
use crate::error::Result;
use crate::model::Model;
use crate::model_def::{BuiltModel, ModelDef};
use crate::modes::{damped_modes, full_system_mode};
use crate::params::Parameterized;
use crate::seeds::ModelUnits;
use crate::violin::{ViolinCoupling, ViolinMode};

/// How the simulated system differs from the nominal one (a spec's `[truth]`). The spec's
/// reader has checked every name against the model.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TruthSpec {
    /// Free text, copied to `truth.toml` and the README.
    pub note: String,
    /// Chain: every link's stiffness times this; `mck`: the `stiffness.scale` parameter.
    pub stiffness_factor: Option<f64>,
    /// Chain: per link (every link, when given).
    pub stiffness_factors: BTreeMap<String, f64>,
    /// Chain: per-link damping ratios (or loss factors) replacing the nominal ones.
    pub damping_ratios: BTreeMap<String, f64>,
    /// Any named model parameter.
    pub params: BTreeMap<String, f64>,
    /// Chain: violin coupling of every wire.
    pub violin: Option<ViolinTruthSpec>,
    /// Chain: draw the true mass of every body with `mass_std_kg` from N(mass_kg, mass_std_kg²)
    /// with a generator seeded by this (the spec's `truth.draw_masses`), in body order; the
    /// inertia of a rotating body scales with it.
    pub mass_seed: Option<u64>,
    /// Draw the skew of every output channel with `skew_std_s` from N(0, skew_std_s²) with a
    /// generator seeded by this (the spec's `truth.draw_skews`), in channel order: the
    /// acquisition's part of the truth, applied by the sensor model ([`crate::Sensor::delays_s`]).
    pub skew_seed: Option<u64>,
}

/// Violin coupling of every wire of a simulated chain (docs/physics.md, "Strings and violin
/// modes").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViolinTruthSpec {
    /// ε.
    pub coupling: f64,
    /// ζₙ of every order (the median, when drawn).
    pub damping_ratio: f64,
    /// Orders per wire, at the frequencies of each wire's tension (the fewest, when drawn).
    pub orders: usize,
    /// Draws, when set: a truth the fitted model does not contain exactly.
    pub draw: Option<ViolinDraw>,
}

/// How the violin orders of each wire are drawn, with a generator of their own, wire by wire in
/// link order: the number of orders uniformly from `orders..=orders_max`, then each order's
/// ζₙ = damping_ratio·exp(spread·z), z standard normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViolinDraw {
    /// The most orders a wire has.
    pub orders_max: usize,
    /// Standard deviation of ln ζₙ.
    pub damping_spread: f64,
    /// The generator's seed.
    pub seed: u64,
}

/// One link of the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkTruth {
    /// The link.
    pub name: String,
    /// Its nominal stiffness, N/m.
    pub k_nominal_n_per_m: f64,
    /// The factor applied.
    pub stiffness_factor: f64,
    /// Its true stiffness, N/m.
    pub k_true_n_per_m: f64,
    /// The nominal damping ratio (or loss factor).
    pub damping_ratio_nominal: f64,
    /// The true damping ratio (or loss factor).
    pub damping_ratio: f64,
}

/// One violin mode of the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViolinTruth {
    /// The wire.
    pub link: String,
    /// The order (1 = fundamental).
    pub order: usize,
    /// Frequency, Hz.
    pub f_hz: f64,
    /// ζₙ.
    pub damping_ratio: f64,
    /// ε.
    pub coupling: f64,
}

/// One mode of the truth, with the nominal model's of the same index.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeTruth {
    /// 1-based index by frequency.
    pub index: usize,
    /// Damped frequency, Hz.
    pub f_hz: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// The damped frequency of the lumped truth model's mode, Hz (without the frequency-dependent
    /// parts; free decays are simulated from the lumped model and ring at its modes).
    pub f_lumped_hz: f64,
    /// The lumped truth model's damping ratio of the mode.
    pub zeta_lumped: f64,
    /// The nominal model's frequency, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub f_nominal_hz: Option<f64>,
    /// The nominal model's damping ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_nominal: Option<f64>,
}

/// The system a simulation is made from.
pub struct Truth {
    /// The nominal model.
    pub nominal: Box<dyn Model>,
    /// The true model.
    pub model: Box<dyn Model>,
    /// The units of the model's matrices.
    pub units: ModelUnits,
    /// Per link (chains).
    pub links: Vec<LinkTruth>,
    /// The violin modes (chains with violin coupling).
    pub violin: Vec<ViolinTruth>,
}

impl Truth {
    /// The nominal model of `def` changed as `spec` says.
    pub fn build(def: &ModelDef, spec: &TruthSpec) -> Result<Truth> {
        let (model, links, violin) = true_model(def, spec)?;
        Ok(Truth {
            nominal: def.build()?.into_model(),
            model: model.into_model(),
            units: def.units(),
            links,
            violin,
        })
    }

    /// The damped modes of the true model (f > 0), with the nominal model's of the same index:
    /// those of the lumped representation, each moved to the pole of the full model nearest it
    /// ([`full_system_mode`]: the violin coupling of the truth's wires adds a loss below every
    /// violin mode, which a model-free pole estimate sees in the chain's modes).
    pub fn modes(&self) -> Result<Vec<ModeTruth>> {
        // Per mode: the full system's (f, ζ), the lumped model's (f, ζ).
        type FullAndLumped = ((f64, f64), (f64, f64));
        let modes = |m: &dyn Model| -> Result<Vec<FullAndLumped>> {
            let mck = m.mck()?;
            damped_modes(&mck)?
                .into_iter()
                .filter(|mode| mode.f_hz > 0.0)
                .map(|mode| {
                    let full = full_system_mode(m, &mck, mode.f_hz, mode.zeta)?;
                    Ok((full, (mode.f_hz, mode.zeta)))
                })
                .collect()
        };
        let nominal: Vec<(f64, f64)> = modes(self.nominal.as_ref())?
            .into_iter()
            .map(|(full, _)| full)
            .collect();
        Ok(modes(self.model.as_ref())?
            .iter()
            .enumerate()
            .map(|(i, &((f, z), (f_lumped, z_lumped)))| ModeTruth {
                index: i + 1,
                f_hz: f,
                zeta: z,
                f_lumped_hz: f_lumped,
                zeta_lumped: z_lumped,
                f_nominal_hz: nominal.get(i).map(|m| m.0),
                zeta_nominal: nominal.get(i).map(|m| m.1),
            })
            .collect())
    }

    /// Every parameter of the true model with its value.
    pub fn params(&self) -> BTreeMap<String, f64> {
        self.model
            .param_names()
            .into_iter()
            .filter_map(|n| self.model.get(&n).ok().map(|v| (n, v)))
            .collect()
    }
}

/// The nominal model of `def` changed as `spec` says, built (a chain keeps its link
/// predictions), with what changed per link and the violin modes added.
pub fn true_model(
    def: &ModelDef,
    spec: &TruthSpec,
) -> Result<(BuiltModel, Vec<LinkTruth>, Vec<ViolinTruth>)> {
    let built = def.build()?;
    let mut links = Vec::new();
    let mut violin = Vec::new();
    let mut model: BuiltModel = match (def, built.chain()) {
        (ModelDef::Chain(c), Some(nominal_chain)) => {
            let mut chain = nominal_chain.clone();
            if let Some(v) = &spec.violin {
                use rand::{Rng, SeedableRng};
                use rand_distr::{Distribution, StandardNormal};
                let most = v.draw.map_or(v.orders, |d| d.orders_max.max(v.orders));
                let mut rng = v
                    .draw
                    .map(|d| rand_chacha::ChaCha8Rng::seed_from_u64(d.seed));
                for p in chain.link_predictions(most)? {
                    let is_wire = c
                        .links
                        .iter()
                        .any(|l| l.name == p.name && l.element == Element::Wire);
                    if !is_wire || p.violin_hz.is_empty() {
                        continue;
                    }
                    let count = match &mut rng {
                        Some(r) => r.random_range(v.orders..=most),
                        None => v.orders,
                    };
                    let mut modes = Vec::with_capacity(count);
                    for (n, &f) in p.violin_hz.iter().take(count).enumerate() {
                        let zeta = match (&mut rng, v.draw) {
                            (Some(r), Some(d)) => {
                                let z: f64 = StandardNormal.sample(r);
                                v.damping_ratio * (d.damping_spread * z).exp()
                            }
                            _ => v.damping_ratio,
                        };
                        modes.push(ViolinMode {
                            frequency_hz: f,
                            damping_ratio: zeta,
                        });
                        violin.push(ViolinTruth {
                            link: p.name.clone(),
                            order: n + 1,
                            f_hz: f,
                            damping_ratio: zeta,
                            coupling: v.coupling,
                        });
                    }
                    chain.set_violin(
                        &p.name,
                        ViolinCoupling {
                            coupling: v.coupling,
                            modes,
                        },
                    )?;
                }
            }
            if let Some(seed) = spec.mass_seed {
                use rand::SeedableRng;
                use rand_distr::{Distribution, StandardNormal};
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                for b in &c.bodies {
                    let (Some(std), Some(mass)) = (b.mass_std_kg, b.mass_kg) else {
                        continue;
                    };
                    let name = chain.inertia_param_name(&b.name);
                    let z: f64 = StandardNormal.sample(&mut rng);
                    let value = chain.get(&name)?;
                    chain.set(&name, value * (1.0 + z * std / mass))?;
                }
            }
            let damping_param = match c.damping {
                DampingKind::Hysteretic => "loss_factor",
                DampingKind::Viscous => "damping_ratio",
            };
            let k_nominal = nominal_chain.link_stiffnesses();
            for (i, l) in c.links.iter().enumerate() {
                let name = &l.name;
                let factor = spec
                    .stiffness_factors
                    .get(name)
                    .copied()
                    .or(spec.stiffness_factor)
                    .unwrap_or(1.0);
                chain.set(&format!("{name}.stiffness"), k_nominal[i] * factor)?;
                let zeta_nominal = chain.get(&format!("{name}.{damping_param}"))?;
                if let Some(&z) = spec.damping_ratios.get(name) {
                    chain.set(&format!("{name}.{damping_param}"), z)?;
                }
                links.push(LinkTruth {
                    name: name.clone(),
                    k_nominal_n_per_m: k_nominal[i],
                    stiffness_factor: factor,
                    k_true_n_per_m: k_nominal[i] * factor,
                    damping_ratio_nominal: zeta_nominal,
                    damping_ratio: chain.get(&format!("{name}.{damping_param}"))?,
                });
            }
            BuiltModel::Chain(chain)
        }
        _ => {
            let mut m = built.model().clone_model();
            if let Some(f) = spec.stiffness_factor {
                m.set("stiffness.scale", f)?;
            }
            BuiltModel::Other(m)
        }
    };
    for (name, &v) in &spec.params {
        model.set(name, v)?;
    }
    Ok((model, links, violin))
}
