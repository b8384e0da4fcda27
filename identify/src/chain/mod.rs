//! The `chain` model kind: bodies in series from a driven base (docs/physics.md, "Chains under base excitation"; \[GRAIL\] ch. 2).
//!
//! Link i joins body i−1 (the base for the first link) to body i. Each link's stiffness kᵢ is
//! resolved once, when the [`ChainModel`] is built, from its element, material and geometry
//! (see [`ChainModel::new`]); parameters then act on the resolved values. Damping is either
//! viscous, bᵢ = 2ζᵢ√(kᵢmᵢ) with mᵢ the mass (or inertia) of body i (\[GRAIL\] A.39), or
//! hysteretic, kᵢ(1 + iηᵢ).
//!
//! The FRF is the base transmissibility H = Z⁻¹ r of every body, where Z(ω) is assembled from
//! per-link two-ports and may hold frequency-dependent parts:
//! - a continuous link (`continuous = true`, axial wire or rod) uses the exact rod two-port
//!   d = EAκ·cot(κl), o = −EAκ/sin(κl), κ = ω√(ρA/EA), with EA = k·l and complex modulus
//!   E(1 + iη) (viscous links use η = 2ζ);
//! - violin coupling multiplies a link's axial stiffness by the factor of [`ViolinCoupling`];
//! - a PD controller adds K_c(1 + iωτ_d) to its body's diagonal;
//! - a shunt damper adds T_v² s/(R + Ls) between its body and the base;
//! - sky-hook feedback adds s²C(s)·r to its body's column (see [`Skyhook`]).
//!
//! The lumped [`ChainModel::mck`] keeps the static stiffnesses, the viscous or hysteretic
//! damping and the PD controller; it leaves out violin coupling, sky-hook and shunt (their
//! effect is only in the FRF), and treats continuous links as massless springs.

mod definition;
mod params;
mod predictions;
mod resolve;
mod response;
#[cfg(test)]
mod tests;

pub use definition::{Body, BodyShape, ChainDef, DampingKind, Link, PdControl};
pub use predictions::LinkPrediction;

use resolve::resolve_link;

use crate::devices::{ShuntDamper, Skyhook, optimum_resistance};
use crate::error::{Error, Result};
use crate::material::Material;
use crate::model::Model;
use crate::modes::undamped_modes;
use crate::params::Parameterized;
use crate::violin::ViolinCoupling;

#[derive(Debug, Clone, PartialEq)]
struct Geometry {
    material: Material,
    area_total_m2: f64,
    length_m: f64,
    count: u32,
    load_kg: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct LinkState {
    name: String,
    k: f64,
    /// ζ (viscous) or η (hysteretic).
    damping: f64,
    /// (ρA, l) for continuous links.
    wave: Option<(f64, f64)>,
    violin: Option<ViolinCoupling>,
    geometry: Option<Geometry>,
}

/// A resolved chain: the [`Model`] of kind `chain`.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainModel {
    def: ChainDef,
    inertia: Vec<f64>,
    links: Vec<LinkState>,
    control: Option<(usize, f64, f64)>,
    skyhook: Option<(usize, Skyhook)>,
    shunt: Option<(usize, ShuntDamper, f64)>,
}

impl ChainModel {
    /// Resolves a chain definition.
    ///
    /// Stiffness of link i (an explicit `stiffness_n_per_m` always wins; A is the total
    /// cross-section: `count`·πd²/4, or α·m·g/σ_max for a load-sized rod; m the mass below):
    ///
    /// | element | axial | torsion | shear | rotation |
    /// |---|---|---|---|---|
    /// | wire, rod | EA/l | n·G·I_p/l | n·12EI/l³ (guided), n·3EI/l³ (cantilever) | explicit only |
    /// | rubber | n·EA/h | n·G·I_p/h | n·GA/h | n·EI/h |
    /// | spring | explicit × n | explicit × n | explicit × n | explicit × n |
    /// | pendulum | – | – | m·g/l | – |
    pub fn new(def: ChainDef) -> Result<Self> {
        if def.bodies.is_empty() || def.bodies.len() != def.links.len() {
            return Err(Error::Dimension {
                what: "chain: links (one above each body)".into(),
                expected: format!("{} (and at least 1)", def.bodies.len()),
                got: format!("{}", def.links.len()),
            });
        }
        let inertia = def
            .bodies
            .iter()
            .map(|b| b.inertia(def.direction))
            .collect::<Result<Vec<_>>>()?;
        let links = (0..def.links.len())
            .map(|i| resolve_link(&def, i))
            .collect::<Result<Vec<_>>>()?;
        let body_index = |name: &str| -> Result<usize> {
            def.bodies
                .iter()
                .position(|b| b.name == name)
                .ok_or_else(|| Error::UnknownName {
                    kind: "body".into(),
                    name: name.into(),
                    valid: def
                        .bodies
                        .iter()
                        .map(|b| b.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
        };
        let control = match &def.control {
            Some(c) => Some((body_index(&c.body)?, c.gain_n_per_m, c.derivative_time_s)),
            None => None,
        };
        let skyhook = match &def.skyhook {
            Some(s) => Some((body_index(&s.body)?, s.clone())),
            None => None,
        };
        let mut model = Self {
            inertia,
            links,
            control,
            skyhook,
            shunt: None,
            def: def.clone(),
        };
        if let Some(s) = &def.shunt {
            let j = body_index(&s.body)?;
            Error::positive("shunt: inductance_h", s.inductance_h)?;
            let r = match s.resistance_ohm {
                Some(r) => Error::positive("shunt: resistance_ohm", r)?,
                None => model.optimum_shunt_resistance(j, s)?,
            };
            model.shunt = Some((j, s.clone(), r));
        }
        Ok(model)
    }

    /// The definition this model was built from.
    pub fn definition(&self) -> &ChainDef {
        &self.def
    }

    /// The inertia parameter of body `body` (`BODY.mass` in translation, `BODY.inertia` in
    /// rotation).
    pub fn inertia_param_name(&self, body: &str) -> String {
        format!("{body}.{}", self.inertia_param())
    }

    /// The uncertain inertias: for each body with `mass_std_kg`, its inertia parameter and the
    /// standard deviation of its current value (the mass's relative one: the inertia derived
    /// from the mass is proportional to it).
    pub fn inertia_uncertainties(&self) -> Vec<(String, f64)> {
        self.def
            .bodies
            .iter()
            .zip(&self.inertia)
            .filter_map(|(b, &value)| {
                let rel = b.mass_std_kg? / b.mass_kg?;
                Some((self.inertia_param_name(&b.name), rel * value))
            })
            .collect()
    }

    /// The parameters one common factor scales without changing the transmissibilities of a
    /// chain driven at its base: every inertia and every link stiffness (the dampers follow at
    /// fixed damping ratio, b = 2ζ√(km)).
    pub fn scale_targets(&self) -> Vec<String> {
        let inertias = self
            .def
            .bodies
            .iter()
            .map(|b| self.inertia_param_name(&b.name));
        let stiffnesses = self.links.iter().map(|l| format!("{}.stiffness", l.name));
        inertias.chain(stiffnesses).collect()
    }

    /// Whether scaling [`ChainModel::scale_targets`] by one factor leaves every output's FRF at
    /// `f_hz` unchanged (to 1e-9 relative): true for a chain driven at its base with no device
    /// that sets a scale of its own (a force-driven chain, a shunt, a feedback gain).
    pub fn scale_is_invisible(&self, f_hz: &[f64]) -> Result<bool> {
        const FACTOR: f64 = 1.01;
        const SAME: f64 = 1e-9;
        let mut scaled = self.clone();
        for t in self.scale_targets() {
            scaled.set(&t, self.get(&t)? * FACTOR)?;
        }
        let (a, b) = (self.frf(f_hz)?, scaled.frf(f_hz)?);
        Ok(a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| {
            let size = x.norm().max(y.norm());
            size == 0.0 || (x - y).norm() <= SAME * size
        }))
    }

    /// The current stiffness of every link, N/m.
    pub fn link_stiffnesses(&self) -> Vec<f64> {
        self.links.iter().map(|l| l.k).collect()
    }

    /// The shunt resistance in use (the optimum when the definition left it out), Ω.
    pub fn shunt_resistance(&self) -> Option<f64> {
        self.shunt.as_ref().map(|s| s.2)
    }

    /// Every link's violin coupling, by link name, in link order (links without none).
    pub fn violin_couplings(&self) -> Vec<(&str, &ViolinCoupling)> {
        self.links
            .iter()
            .filter_map(|l| Some((l.name.as_str(), l.violin.as_ref()?)))
            .collect()
    }

    /// Sets the violin coupling of link `link`.
    pub fn set_violin(&mut self, link: &str, violin: ViolinCoupling) -> Result<()> {
        let i = self.link_index(link)?;
        self.links[i].violin = Some(violin);
        Ok(())
    }

    /// The index of link `name`.
    pub(crate) fn link_index(&self, name: &str) -> Result<usize> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "link".into(),
                name: name.into(),
                valid: self
                    .links
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    fn optimum_shunt_resistance(&self, j: usize, s: &ShuntDamper) -> Result<f64> {
        // The lowest mode, open coil and shorted coil (k_sys added between body j and base).
        let mck = self.mck()?;
        let open = undamped_modes(&mck)?;
        let mut shorted = mck.clone();
        shorted.k[(j, j)] += s.stiffness();
        let short = undamped_modes(&shorted)?;
        let w0 = 2.0 * std::f64::consts::PI * open[0].f_hz;
        let wi = 2.0 * std::f64::consts::PI * short[0].f_hz;
        Error::positive("shunt: open-circuit mode frequency", w0)?;
        Ok(optimum_resistance(s.inductance_h, w0, wi))
    }
}
