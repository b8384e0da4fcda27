//! Per-link predictions of a chain: stiffness, violin modes of the strands under their load and
//! internal longitudinal modes (\[GRAIL\] ch. 3, App. G).

use super::ChainModel;
use crate::continuous::{
    LongitudinalRod, OptimumLength, OptimumLengthConfig, StringModel, optimum_length,
};
use crate::element::Element;
use crate::error::{Error, Result};
use crate::violin::{ViolinCoupling, ViolinMode};
use serde::Serialize;

/// Predictions for one link (`ident predict`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkPrediction {
    /// Link name.
    pub name: String,
    /// Stiffness, N/m (N·m/rad for rotations).
    pub stiffness_n_per_m: f64,
    /// Violin modes of one strand under the tension of the load below, orders 1…, Hz
    /// (wires and rods with known geometry; empty otherwise).
    pub violin_hz: Vec<f64>,
    /// Internal longitudinal modes with the load below as end mass, Hz (the roots after the
    /// normal mode of α tan α = β; wires and rods with known geometry).
    pub internal_hz: Vec<f64>,
}

impl ChainModel {
    /// Adds violin coupling to every wire link with known geometry: the first `orders` predicted
    /// violin modes ([`ChainModel::link_predictions`]), each with damping ratio `zeta`, and
    /// coupling `coupling` (a truth with the same series on every wire).
    pub fn with_predicted_violin(
        mut self,
        orders: usize,
        coupling: f64,
        zeta: f64,
    ) -> Result<Self> {
        let preds = self.link_predictions(orders)?;
        for (state, pred) in self.links.iter_mut().zip(preds) {
            let is_wire = self
                .def
                .links
                .iter()
                .any(|l| l.name == state.name && l.element == Element::Wire);
            if is_wire && !pred.violin_hz.is_empty() {
                state.violin = Some(ViolinCoupling {
                    coupling,
                    modes: pred
                        .violin_hz
                        .iter()
                        .map(|&f| ViolinMode {
                            frequency_hz: f,
                            damping_ratio: zeta,
                        })
                        .collect(),
                });
            }
        }
        Ok(self)
    }

    /// Per-link predictions: stiffness, the first `orders` violin modes and internal
    /// longitudinal modes.
    pub fn link_predictions(&self, orders: usize) -> Result<Vec<LinkPrediction>> {
        self.predictions(orders, |strand| strand.violin_frequencies_hz(orders))
    }

    /// Per-link predictions with every violin order up to `f_max_hz` (at most `max_orders` per
    /// strand: a string's orders lie near n·f₁), and the first three internal longitudinal modes.
    pub fn link_predictions_up_to(
        &self,
        f_max_hz: f64,
        max_orders: usize,
    ) -> Result<Vec<LinkPrediction>> {
        self.predictions(3, |strand| {
            // The orders lie near n·f₁ (a little below: the string's own mass), so f_max/f₁ + 1
            // orders is a start; more are asked while the last is still inside.
            let f1 = strand.violin_frequencies_hz(1)?[0];
            let mut n = ((f_max_hz / f1).floor() as usize + 1).clamp(1, max_orders);
            loop {
                let mut f = strand.violin_frequencies_hz(n)?;
                if n == max_orders || f.last().is_none_or(|&l| l > f_max_hz) {
                    f.retain(|&x| x <= f_max_hz);
                    return Ok(f);
                }
                n = (2 * n).min(max_orders);
            }
        })
    }

    /// Predictions with `internal` internal modes and the violin orders `violin(strand)` per
    /// link.
    fn predictions(
        &self,
        internal: usize,
        violin: impl Fn(&StringModel) -> Result<Vec<f64>>,
    ) -> Result<Vec<LinkPrediction>> {
        self.links
            .iter()
            .map(|l| {
                let (mut violin_hz, mut internal_hz) = (Vec::new(), Vec::new());
                if let Some(g) = &l.geometry {
                    let strand = StringModel {
                        g_m_per_s2: self.def.g_m_per_s2,
                        ..StringModel::new(
                            &g.material,
                            g.area_total_m2 / f64::from(g.count),
                            g.length_m,
                            g.load_kg / f64::from(g.count),
                        )
                    };
                    violin_hz = violin(&strand)?;
                    let rod =
                        LongitudinalRod::new(&g.material, g.area_total_m2, g.length_m, g.load_kg);
                    internal_hz = rod.mode_frequencies_hz(internal + 1)?;
                    internal_hz.remove(0);
                }
                Ok(LinkPrediction {
                    name: l.name.clone(),
                    stiffness_n_per_m: l.k,
                    violin_hz,
                    internal_hz,
                })
            })
            .collect()
    }

    /// The length of link `link`, a rod sized by the load below it, that isolates best at
    /// `f_hz` ([`optimum_length`]): its material, the mass hanging below it, its safety factor
    /// (3, as in \[GRAIL\], when the link gives none) and its loss factor.
    pub fn optimum_length(&self, link: &str, f_hz: f64) -> Result<OptimumLength> {
        let i = self.link_index(link)?;
        let l = &self.def.links[i];
        let material = l.material.clone().ok_or_else(|| Error::Missing {
            part: format!("link {link}"),
            key: "material".into(),
            hint: format!(
                "an optimum length needs the material of the rod (a {} element)",
                l.element
            ),
        })?;
        let end_mass_kg: f64 = self.def.bodies[i..]
            .iter()
            .map(|b| b.mass_kg.unwrap_or(0.0))
            .sum();
        if end_mass_kg <= 0.0 {
            return Err(Error::Missing {
                part: format!("link {link}"),
                key: "mass_kg".into(),
                hint: "the bodies below the link need their masses".into(),
            });
        }
        optimum_length(&OptimumLengthConfig {
            material,
            end_mass_kg,
            safety_factor: l.safety_factor.unwrap_or(3.0),
            frequency_hz: f_hz,
            g_m_per_s2: self.def.g_m_per_s2,
            loss_factor: l.loss_factor.unwrap_or(0.0),
            ..Default::default()
        })
    }
}
