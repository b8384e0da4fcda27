//! The `chain` model kind: bodies in series from a driven base (PHYSICS.md §1, \[GRAIL\] ch. 2).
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

use crate::continuous::{LongitudinalRod, StringModel, rod_two_port};
use crate::devices::{ShuntDamper, Skyhook, optimum_resistance};
use crate::element::{
    Boundary, Direction, Element, area_moment, bending_stiffness, circle_area, load_sized_area,
    pendulum_stiffness, polar_moment,
};
use crate::error::{Error, Result};
use crate::material::Material;
use crate::mck::{DynamicSystem, Input, Mck};
use crate::model::Model;
use crate::modes::undamped_modes;
use crate::params::{Parameterized, unknown_parameter};
use crate::violin::{ViolinCoupling, ViolinMode, ViolinParam};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// How link damping is modelled, as in the manifest key `damping`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DampingKind {
    /// bᵢ = 2ζᵢ√(kᵢmᵢ) from each link's `damping_ratio`.
    #[default]
    Viscous,
    /// kᵢ(1 + iηᵢ) from each link's `loss_factor`.
    Hysteretic,
}

/// The shape used to derive a moment of inertia from mass and radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyShape {
    /// A disk or cylinder: ½mr² about its axis, ¼mr² + mh²/12 about a diameter.
    #[default]
    Disk,
    /// A sphere: ⅖mr² about any axis.
    Sphere,
}

/// A body of the chain (manifest `[[model.body]]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Body {
    /// Name, also the dof and output name.
    pub name: String,
    /// Mass, kg (required for axial and shear chains, and for loads on links).
    pub mass_kg: Option<f64>,
    /// Moment of inertia about the chain's rotation axis, kg·m² (torsion, rotation).
    pub inertia_kg_m2: Option<f64>,
    /// Radius, m (to derive the inertia from the mass).
    pub radius_m: Option<f64>,
    /// Height, m (rotation chains: the mh²/12 term; 0 when absent).
    pub height_m: Option<f64>,
    /// Shape for the inertia formula.
    pub shape: BodyShape,
}

impl Body {
    /// A body of mass `mass_kg`.
    pub fn with_mass(name: &str, mass_kg: f64) -> Self {
        Self {
            name: name.into(),
            mass_kg: Some(mass_kg),
            ..Default::default()
        }
    }

    /// Its mass or inertia in `direction` (PHYSICS.md §1): the mass for axial and shear; for
    /// torsion ½mr² (disk) or ⅖mr² (sphere); for rotation ¼mr² + mh²/12 (disk) or ⅖mr²
    /// (sphere); an explicit `inertia_kg_m2` wins for the rotations.
    pub fn inertia(&self, direction: Direction) -> Result<f64> {
        let part = format!("body {}", self.name);
        if direction.is_translation() {
            let m = self.mass_kg.ok_or_else(|| Error::Missing {
                part: part.clone(),
                key: "mass_kg".into(),
                hint: "translational chains need the mass of every body".into(),
            })?;
            return Error::positive(format!("{part}: mass_kg"), m);
        }
        if let Some(i) = self.inertia_kg_m2 {
            return Error::positive(format!("{part}: inertia_kg_m2"), i);
        }
        let (Some(m), Some(r)) = (self.mass_kg, self.radius_m) else {
            return Err(Error::Missing {
                part,
                key: "inertia_kg_m2".into(),
                hint: "give inertia_kg_m2, or mass_kg and radius_m".into(),
            });
        };
        let h = self.height_m.unwrap_or(0.0);
        Ok(match (direction, self.shape) {
            (_, BodyShape::Sphere) => 0.4 * m * r * r,
            (Direction::Torsion, BodyShape::Disk) => 0.5 * m * r * r,
            _ => 0.25 * m * r * r + m * h * h / 12.0,
        })
    }
}

/// A link of the chain (manifest `[[model.link]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// Name, used in parameter names (`wire1.stiffness`).
    pub name: String,
    /// Element kind.
    pub element: Element,
    /// Material (built-in or user).
    pub material: Option<Material>,
    /// Diameter of one strand (wire, rod) or of the disk (rubber), m.
    pub diameter_m: Option<f64>,
    /// Length, m.
    pub length_m: Option<f64>,
    /// Rubber disk thickness h, m.
    pub thickness_m: Option<f64>,
    /// Identical elements in parallel.
    pub count: u32,
    /// Damping ratio ζ (viscous chains).
    pub damping_ratio: Option<f64>,
    /// Loss factor η (hysteretic chains).
    pub loss_factor: Option<f64>,
    /// Rod safety factor α: the total cross-section is A = α·m·g/σ_max, m the mass below.
    pub safety_factor: Option<f64>,
    /// Explicit stiffness (springs, or an override), N/m or N·m/rad.
    pub stiffness_n_per_m: Option<f64>,
    /// Bending boundary condition (shear chains).
    pub boundary: Boundary,
    /// Use the continuous (wave) model of this link instead of a massless spring.
    pub continuous: bool,
}

impl Link {
    /// A link with no geometry yet: one element, guided, lumped.
    pub fn new(name: &str, element: Element) -> Self {
        Self {
            name: name.into(),
            element,
            material: None,
            diameter_m: None,
            length_m: None,
            thickness_m: None,
            count: 1,
            damping_ratio: None,
            loss_factor: None,
            safety_factor: None,
            stiffness_n_per_m: None,
            boundary: Boundary::Guided,
            continuous: false,
        }
    }

    /// `count` wires of `material`, diameter `d` and length `l`, with damping ratio `zeta`.
    pub fn wire(name: &str, material: Material, d: f64, l: f64, count: u32, zeta: f64) -> Self {
        Self {
            material: Some(material),
            diameter_m: Some(d),
            length_m: Some(l),
            count,
            damping_ratio: Some(zeta),
            ..Self::new(name, Element::Wire)
        }
    }

    /// A spring of stiffness `k` with damping ratio `zeta`.
    pub fn spring(name: &str, k: f64, zeta: f64) -> Self {
        Self {
            stiffness_n_per_m: Some(k),
            damping_ratio: Some(zeta),
            ..Self::new(name, Element::Spring)
        }
    }
}

/// Active PD control of a body (\[GRAIL\] 2.6, App. E): F = −K_c x − K_c τ_d ẋ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PdControl {
    /// The controlled body.
    pub body: String,
    /// K_c, N/m (N·m/rad for rotations).
    pub gain_n_per_m: f64,
    /// τ_d, s.
    pub derivative_time_s: f64,
}

/// The definition of a chain (manifest `[model]` with `kind = "chain"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainDef {
    /// Direction of motion.
    pub direction: Direction,
    /// Damping model.
    pub damping: DampingKind,
    /// Bodies, from the base outward.
    pub bodies: Vec<Body>,
    /// Links, link i above body i.
    pub links: Vec<Link>,
    /// Optional PD control.
    pub control: Option<PdControl>,
    /// Optional sky-hook feedback.
    pub skyhook: Option<Skyhook>,
    /// Optional shunt damper.
    pub shunt: Option<ShuntDamper>,
    /// Gravity, m/s² (for load-sized rods, pendulum stiffness and wire tension).
    pub g_m_per_s2: f64,
}

impl Default for ChainDef {
    fn default() -> Self {
        Self {
            direction: Direction::Axial,
            damping: DampingKind::Viscous,
            bodies: Vec::new(),
            links: Vec::new(),
            control: None,
            skyhook: None,
            shunt: None,
            g_m_per_s2: 9.81,
        }
    }
}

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

#[derive(Debug, Clone, Copy, PartialEq)]
enum SkyField {
    Gain,
    Omega0,
    Omega1,
    Omega2,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum ShuntField {
    Resistance,
    Inductance,
    CoilRadius,
    Turns,
    Field,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum ParamId {
    Inertia(usize),
    Stiffness(usize),
    Damping(usize),
    ControlGain,
    ControlTime,
    Sky(SkyField),
    Shunt(ShuntField),
    ViolinCoupling(usize),
    ViolinFrequency(usize, usize),
    ViolinDamping(usize, usize),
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

    /// The current stiffness of every link, N/m.
    pub fn link_stiffnesses(&self) -> Vec<f64> {
        self.links.iter().map(|l| l.k).collect()
    }

    /// The shunt resistance in use (the optimum when the definition left it out), Ω.
    pub fn shunt_resistance(&self) -> Option<f64> {
        self.shunt.as_ref().map(|s| s.2)
    }

    /// Sets the violin coupling of link `link`.
    pub fn set_violin(&mut self, link: &str, violin: ViolinCoupling) -> Result<()> {
        let i = self.link_index(link)?;
        self.links[i].violin = Some(violin);
        Ok(())
    }

    /// Adds violin coupling to every wire link with known geometry: the first `orders` predicted
    /// violin modes ([`ChainModel::link_predictions`]), each with damping ratio `zeta`, and
    /// coupling `coupling`. The truth model of simulations uses this.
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
                    violin_hz = strand.violin_frequencies_hz(orders)?;
                    let rod =
                        LongitudinalRod::new(&g.material, g.area_total_m2, g.length_m, g.load_kg);
                    internal_hz = rod.mode_frequencies_hz(orders + 1)?;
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

    fn link_index(&self, name: &str) -> Result<usize> {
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

    fn inertia_param(&self) -> &'static str {
        if self.def.direction.is_translation() {
            "mass"
        } else {
            "inertia"
        }
    }

    fn damping_param(&self) -> &'static str {
        match self.def.damping {
            DampingKind::Viscous => "damping_ratio",
            DampingKind::Hysteretic => "loss_factor",
        }
    }

    fn parse(&self, name: &str) -> Result<ParamId> {
        let err = || unknown_parameter(name, self.param_names());
        if let Some(rest) = name.strip_prefix("violin.") {
            let (head, field) = rest.rsplit_once('.').ok_or_else(err)?;
            if field == "coupling" {
                let i = self.link_index(head).map_err(|_| err())?;
                return if self.links[i].violin.is_some() {
                    Ok(ParamId::ViolinCoupling(i))
                } else {
                    Err(err())
                };
            }
            let (link, order) = head.rsplit_once('.').ok_or_else(err)?;
            let i = self.link_index(link).map_err(|_| err())?;
            let n: usize = order.parse().map_err(|_| err())?;
            let count = self.links[i].violin.as_ref().map_or(0, |v| v.modes.len());
            if n == 0 || n > count {
                return Err(err());
            }
            return match field {
                "frequency" => Ok(ParamId::ViolinFrequency(i, n - 1)),
                "damping_ratio" => Ok(ParamId::ViolinDamping(i, n - 1)),
                _ => Err(err()),
            };
        }
        let (head, field) = name.rsplit_once('.').ok_or_else(err)?;
        match head {
            "control" if self.control.is_some() => match field {
                "gain" => return Ok(ParamId::ControlGain),
                "derivative_time" => return Ok(ParamId::ControlTime),
                _ => return Err(err()),
            },
            "skyhook" if self.skyhook.is_some() => {
                return Ok(ParamId::Sky(match field {
                    "gain" => SkyField::Gain,
                    "omega0" => SkyField::Omega0,
                    "omega1" => SkyField::Omega1,
                    "omega2" => SkyField::Omega2,
                    _ => return Err(err()),
                }));
            }
            "shunt" if self.shunt.is_some() => {
                return Ok(ParamId::Shunt(match field {
                    "resistance" => ShuntField::Resistance,
                    "inductance" => ShuntField::Inductance,
                    "coil_radius" => ShuntField::CoilRadius,
                    "turns" => ShuntField::Turns,
                    "field" => ShuntField::Field,
                    _ => return Err(err()),
                }));
            }
            _ => {}
        }
        if let Some(j) = self.def.bodies.iter().position(|b| b.name == head)
            && field == self.inertia_param()
        {
            return Ok(ParamId::Inertia(j));
        }
        if let Some(i) = self.links.iter().position(|l| l.name == head) {
            if field == "stiffness" {
                return Ok(ParamId::Stiffness(i));
            }
            if field == self.damping_param() {
                return Ok(ParamId::Damping(i));
            }
        }
        Err(err())
    }

    fn slot(&mut self, id: ParamId) -> &mut f64 {
        match id {
            ParamId::Inertia(j) => &mut self.inertia[j],
            ParamId::Stiffness(i) => &mut self.links[i].k,
            ParamId::Damping(i) => &mut self.links[i].damping,
            ParamId::ControlGain => &mut self.control.as_mut().expect("parsed").1,
            ParamId::ControlTime => &mut self.control.as_mut().expect("parsed").2,
            ParamId::Sky(f) => {
                let s = &mut self.skyhook.as_mut().expect("parsed").1;
                match f {
                    SkyField::Gain => &mut s.gain,
                    SkyField::Omega0 => &mut s.omega0_rad_s,
                    SkyField::Omega1 => &mut s.omega1_rad_s,
                    SkyField::Omega2 => &mut s.omega2_rad_s,
                }
            }
            ParamId::Shunt(f) => {
                let s = self.shunt.as_mut().expect("parsed");
                match f {
                    ShuntField::Resistance => &mut s.2,
                    ShuntField::Inductance => &mut s.1.inductance_h,
                    ShuntField::CoilRadius => &mut s.1.coil_radius_m,
                    ShuntField::Turns => &mut s.1.turns,
                    ShuntField::Field => &mut s.1.field_t,
                }
            }
            ParamId::ViolinCoupling(i) => {
                &mut self.links[i].violin.as_mut().expect("parsed").coupling
            }
            ParamId::ViolinFrequency(i, n) => {
                &mut self.links[i].violin.as_mut().expect("parsed").modes[n].frequency_hz
            }
            ParamId::ViolinDamping(i, n) => {
                &mut self.links[i].violin.as_mut().expect("parsed").modes[n].damping_ratio
            }
        }
    }

    fn value(&self, id: ParamId) -> f64 {
        let violin = |i: usize| self.links[i].violin.as_ref().expect("parsed");
        match id {
            ParamId::Inertia(j) => self.inertia[j],
            ParamId::Stiffness(i) => self.links[i].k,
            ParamId::Damping(i) => self.links[i].damping,
            ParamId::ControlGain => self.control.expect("parsed").1,
            ParamId::ControlTime => self.control.expect("parsed").2,
            ParamId::Sky(f) => {
                let s = &self.skyhook.as_ref().expect("parsed").1;
                match f {
                    SkyField::Gain => s.gain,
                    SkyField::Omega0 => s.omega0_rad_s,
                    SkyField::Omega1 => s.omega1_rad_s,
                    SkyField::Omega2 => s.omega2_rad_s,
                }
            }
            ParamId::Shunt(f) => {
                let s = self.shunt.as_ref().expect("parsed");
                match f {
                    ShuntField::Resistance => s.2,
                    ShuntField::Inductance => s.1.inductance_h,
                    ShuntField::CoilRadius => s.1.coil_radius_m,
                    ShuntField::Turns => s.1.turns,
                    ShuntField::Field => s.1.field_t,
                }
            }
            ParamId::ViolinCoupling(i) => violin(i).coupling,
            ParamId::ViolinFrequency(i, n) => violin(i).modes[n].frequency_hz,
            ParamId::ViolinDamping(i, n) => violin(i).modes[n].damping_ratio,
        }
    }

    /// Viscous damping constant of link i: 2ζ√(k·m_i).
    fn viscous_b(&self, i: usize) -> f64 {
        2.0 * self.links[i].damping * (self.links[i].k.abs() * self.inertia[i]).sqrt()
    }

    /// The two-port (d, o) of link i at ω, or its derivative with respect to `wrt`.
    fn link_port(&self, i: usize, omega: f64, wrt: Option<ParamId>) -> (Complex64, Complex64) {
        let zero = Complex64::new(0.0, 0.0);
        let l = &self.links[i];
        let v = l
            .violin
            .as_ref()
            .map_or(Complex64::new(1.0, 0.0), |v| v.factor(omega));
        let iw = Complex64::new(0.0, omega);
        let hyst = self.def.damping == DampingKind::Hysteretic;
        // A violin parameter of this link moves only the factor v: the derivative is the port's
        // with v replaced by dv/dp and the viscous term (independent of v) dropped.
        let dv = match wrt {
            Some(ParamId::ViolinCoupling(j)) if j == i => Some(ViolinParam::Coupling),
            Some(ParamId::ViolinFrequency(j, n)) if j == i => Some(ViolinParam::Frequency(n)),
            Some(ParamId::ViolinDamping(j, n)) if j == i => Some(ViolinParam::Damping(n)),
            _ => None,
        }
        .map(|p| {
            l.violin
                .as_ref()
                .expect("parsed")
                .factor_derivative(omega, p)
        });
        if let Some((rho_a, len)) = l.wave {
            let eta = if hyst { l.damping } else { 2.0 * l.damping };
            let loss = Complex64::new(1.0, eta);
            let s = l.k * len * loss * v;
            let (d, o, dd, dod) = rod_two_port(s, rho_a, len, omega);
            let ds = match wrt {
                None => return (d, o),
                _ if dv.is_some() => l.k * len * loss * dv.expect("checked"),
                Some(ParamId::Stiffness(j)) if j == i => len * loss * v,
                Some(ParamId::Damping(j)) if j == i => {
                    l.k * len * v * Complex64::new(0.0, if hyst { 1.0 } else { 2.0 })
                }
                _ => return (zero, zero),
            };
            return (dd * ds, dod * ds);
        }
        let kstar = match wrt {
            _ if dv.is_some() => {
                let dv = dv.expect("checked");
                if hyst {
                    l.k * dv * Complex64::new(1.0, l.damping)
                } else {
                    l.k * dv
                }
            }
            None => {
                if hyst {
                    l.k * v * Complex64::new(1.0, l.damping)
                } else {
                    l.k * v + iw * self.viscous_b(i)
                }
            }
            Some(ParamId::Stiffness(j)) if j == i => {
                if hyst {
                    v * Complex64::new(1.0, l.damping)
                } else if l.k != 0.0 {
                    v + iw * self.viscous_b(i) / (2.0 * l.k)
                } else {
                    v
                }
            }
            Some(ParamId::Damping(j)) if j == i => {
                if hyst {
                    l.k * v * Complex64::i()
                } else {
                    iw * 2.0 * (l.k.abs() * self.inertia[i]).sqrt()
                }
            }
            Some(ParamId::Inertia(j)) if j == i && !hyst && self.inertia[i] > 0.0 => {
                iw * self.viscous_b(i) / (2.0 * self.inertia[i])
            }
            _ => zero,
        };
        (kstar, -kstar)
    }

    /// Z and r at ω, or their derivatives with respect to `wrt` (`None` when the derivative is
    /// not available analytically).
    fn assemble(&self, omega: f64, wrt: Option<ParamId>) -> Option<DynamicSystem> {
        if matches!(wrt, Some(ParamId::Sky(_) | ParamId::Shunt(_))) {
            return None;
        }
        let n = self.inertia.len();
        let mut sys = DynamicSystem::zeros(n);
        let w2 = Complex64::new(omega * omega, 0.0);
        for j in 0..n {
            sys.z[(j, j)] += match wrt {
                None => -w2 * self.inertia[j],
                Some(ParamId::Inertia(k)) if k == j => -w2,
                _ => Complex64::new(0.0, 0.0),
            };
        }
        for i in 0..n {
            let (d, o) = self.link_port(i, omega, wrt);
            sys.z[(i, i)] += d;
            if i == 0 {
                sys.rhs[0] -= o;
            } else {
                sys.z[(i - 1, i - 1)] += d;
                sys.z[(i - 1, i)] += o;
                sys.z[(i, i - 1)] += o;
            }
        }
        if let Some((c, gain, tau)) = self.control {
            sys.z[(c, c)] += match wrt {
                None => gain * Complex64::new(1.0, omega * tau),
                Some(ParamId::ControlGain) => Complex64::new(1.0, omega * tau),
                Some(ParamId::ControlTime) => Complex64::new(0.0, omega * gain),
                _ => Complex64::new(0.0, 0.0),
            };
        }
        if let (Some((j, s, r)), None) = (&self.shunt, wrt) {
            let z = s.dynamic_stiffness(omega, *r);
            sys.z[(*j, *j)] += z;
            sys.rhs[*j] += z;
        }
        if let Some((j, sky)) = &self.skyhook {
            let t = sky.loop_term(omega);
            let col = &sys.rhs * t;
            for r in 0..n {
                sys.z[(r, *j)] += col[r];
            }
        }
        Some(sys)
    }
}

fn resolve_link(def: &ChainDef, i: usize) -> Result<LinkState> {
    let link = &def.links[i];
    let part = format!("link {}", link.name);
    let dir = def.direction;
    let load = || -> Result<f64> {
        def.bodies[i..]
            .iter()
            .map(|b| {
                b.mass_kg.ok_or_else(|| Error::Missing {
                    part: format!("body {}", b.name),
                    key: "mass_kg".into(),
                    hint: format!("the load on {part} needs the mass of every body below it"),
                })
            })
            .sum()
    };
    let need = |v: Option<f64>, key: &str, hint: &str| -> Result<f64> {
        let x = v.ok_or_else(|| Error::Missing {
            part: part.clone(),
            key: key.into(),
            hint: hint.into(),
        })?;
        Error::positive(format!("{part}: {key}"), x)
    };
    let material = || -> Result<&Material> {
        link.material.as_ref().ok_or_else(|| Error::Missing {
            part: part.clone(),
            key: "material".into(),
            hint: "name a built-in material or a [materials.NAME] table".into(),
        })
    };
    if link.count == 0 {
        return Err(Error::InvalidValue {
            what: format!("{part}: count"),
            expected: ">= 1".into(),
            got: 0.0,
        });
    }
    let n = f64::from(link.count);
    let unsupported = |reason: &str| Error::Unsupported {
        part: part.clone(),
        reason: reason.into(),
    };
    // Total cross-section of a wire or rod.
    let strand_area = || -> Result<f64> {
        match (link.diameter_m, link.safety_factor) {
            (Some(d), _) => Ok(n * circle_area(Error::positive(format!("{part}: diameter_m"), d)?)),
            (None, Some(alpha)) => Ok(load_sized_area(
                Error::positive(format!("{part}: safety_factor"), alpha)?,
                load()?,
                def.g_m_per_s2,
                material()?.sigma_max_pa,
            )),
            (None, None) => Err(Error::Missing {
                part: part.clone(),
                key: "diameter_m".into(),
                hint: "give diameter_m, or safety_factor to size the rod by its load".into(),
            }),
        }
    };
    let mut geometry = None;
    if matches!(link.element, Element::Wire | Element::Rod)
        && let (Some(mat), Some(l)) = (&link.material, link.length_m)
        && (link.diameter_m.is_some() || link.safety_factor.is_some())
        && let Ok(m) = load()
    {
        geometry = Some(Geometry {
            material: mat.clone(),
            area_total_m2: strand_area()?,
            length_m: Error::positive(format!("{part}: length_m"), l)?,
            count: link.count,
            load_kg: m,
        });
    }
    let k = if let Some(k) = link.stiffness_n_per_m {
        let k = Error::positive(format!("{part}: stiffness_n_per_m"), k)?;
        if link.element == Element::Spring {
            n * k
        } else {
            k
        }
    } else {
        match (link.element, dir) {
            (Element::Spring, _) => {
                return Err(Error::Missing {
                    part,
                    key: "stiffness_n_per_m".into(),
                    hint: "a spring needs its stiffness".into(),
                });
            }
            (Element::Wire | Element::Rod, Direction::Axial) => {
                material()?.youngs_modulus_pa * strand_area()?
                    / need(link.length_m, "length_m", "wires and rods need a length")?
            }
            (Element::Wire | Element::Rod, Direction::Torsion) => {
                let d = need(
                    link.diameter_m,
                    "diameter_m",
                    "torsion needs the rod diameter",
                )?;
                n * material()?.shear_modulus_pa * polar_moment(d)
                    / need(link.length_m, "length_m", "wires and rods need a length")?
            }
            (Element::Wire | Element::Rod, Direction::Shear) => bending_stiffness(
                material()?.youngs_modulus_pa,
                need(
                    link.diameter_m,
                    "diameter_m",
                    "bending needs the rod diameter",
                )?,
                need(link.length_m, "length_m", "wires and rods need a length")?,
                link.count,
                link.boundary,
            ),
            (Element::Wire | Element::Rod, Direction::Rotation) => {
                return Err(unsupported(
                    "wires and rods in a rotation chain need an explicit stiffness_n_per_m (N·m/rad)",
                ));
            }
            (Element::Rubber, _) => {
                let d = need(
                    link.diameter_m,
                    "diameter_m",
                    "a rubber disk needs its diameter",
                )?;
                let h = need(
                    link.thickness_m,
                    "thickness_m",
                    "a rubber disk needs its thickness",
                )?;
                let m = material()?;
                n * match dir {
                    Direction::Axial => m.youngs_modulus_pa * circle_area(d) / h,
                    Direction::Shear => m.shear_modulus_pa * circle_area(d) / h,
                    Direction::Torsion => m.shear_modulus_pa * polar_moment(d) / h,
                    Direction::Rotation => m.youngs_modulus_pa * area_moment(d) / h,
                }
            }
            (Element::Pendulum, Direction::Shear) => pendulum_stiffness(
                load()?,
                def.g_m_per_s2,
                need(link.length_m, "length_m", "a pendulum needs its length")?,
            ),
            (Element::Pendulum, _) => {
                return Err(unsupported(
                    "a pendulum link only acts in a shear chain; give stiffness_n_per_m otherwise",
                ));
            }
        }
    };
    let damping = match (def.damping, link.damping_ratio, link.loss_factor) {
        (DampingKind::Viscous, Some(z), None) => {
            Error::non_negative(format!("{part}: damping_ratio"), z)?
        }
        (DampingKind::Hysteretic, None, Some(eta)) => {
            Error::non_negative(format!("{part}: loss_factor"), eta)?
        }
        (_, None, None) => 0.0,
        (DampingKind::Viscous, _, Some(_)) => {
            return Err(unsupported(
                "loss_factor given in a viscous chain: use damping_ratio, or damping = \"hysteretic\"",
            ));
        }
        (DampingKind::Hysteretic, Some(_), _) => {
            return Err(unsupported(
                "damping_ratio given in a hysteretic chain: use loss_factor, or damping = \"viscous\"",
            ));
        }
    };
    let wave = if link.continuous {
        match (&geometry, dir) {
            (Some(g), Direction::Axial) => {
                Some((g.material.density_kg_m3 * g.area_total_m2, g.length_m))
            }
            _ => {
                return Err(unsupported(
                    "continuous = true needs an axial wire or rod with material, length and diameter (or safety_factor)",
                ));
            }
        }
    } else {
        None
    };
    Ok(LinkState {
        name: link.name.clone(),
        k,
        damping,
        wave,
        violin: None,
        geometry,
    })
}

impl Parameterized for ChainModel {
    fn param_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for b in &self.def.bodies {
            v.push(format!("{}.{}", b.name, self.inertia_param()));
        }
        for l in &self.links {
            v.push(format!("{}.stiffness", l.name));
            v.push(format!("{}.{}", l.name, self.damping_param()));
        }
        if self.control.is_some() {
            v.push("control.gain".into());
            v.push("control.derivative_time".into());
        }
        if self.skyhook.is_some() {
            for f in ["gain", "omega0", "omega1", "omega2"] {
                v.push(format!("skyhook.{f}"));
            }
        }
        if self.shunt.is_some() {
            for f in ["resistance", "inductance", "coil_radius", "turns", "field"] {
                v.push(format!("shunt.{f}"));
            }
        }
        for l in &self.links {
            if let Some(vc) = &l.violin {
                v.push(format!("violin.{}.coupling", l.name));
                for n in 1..=vc.modes.len() {
                    v.push(format!("violin.{}.{n}.frequency", l.name));
                    v.push(format!("violin.{}.{n}.damping_ratio", l.name));
                }
            }
        }
        v
    }

    fn get(&self, name: &str) -> Result<f64> {
        let id = self.parse(name)?;
        Ok(self.value(id))
    }

    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let id = self.parse(name)?;
        *self.slot(id) = value;
        Ok(())
    }
}

impl Model for ChainModel {
    fn dof_names(&self) -> Vec<String> {
        self.def.bodies.iter().map(|b| b.name.clone()).collect()
    }

    fn outputs(&self) -> Vec<usize> {
        (0..self.inertia.len()).collect()
    }

    fn mck(&self) -> Result<Mck> {
        let n = self.inertia.len();
        let m = DMatrix::from_diagonal(&DVector::from_vec(self.inertia.clone()));
        let mut k = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, n);
        let mut loss = DMatrix::zeros(n, n);
        let hyst = self.def.damping == DampingKind::Hysteretic;
        let mut k_g = DVector::zeros(n);
        let mut b_g = DVector::zeros(n);
        let mut l_g = DVector::zeros(n);
        for i in 0..n {
            let ki = self.links[i].k;
            let (bi, li) = if hyst {
                (0.0, ki * self.links[i].damping)
            } else {
                (self.viscous_b(i), 0.0)
            };
            for (mat, v) in [(&mut k, ki), (&mut b, bi), (&mut loss, li)] {
                mat[(i, i)] += v;
                if i > 0 {
                    mat[(i - 1, i - 1)] += v;
                    mat[(i - 1, i)] -= v;
                    mat[(i, i - 1)] -= v;
                }
            }
            if i == 0 {
                k_g[0] = ki;
                b_g[0] = bi;
                l_g[0] = li;
            }
        }
        if let Some((c, gain, tau)) = self.control {
            k[(c, c)] += gain;
            b[(c, c)] += gain * tau;
        }
        let mut mck = Mck::new(self.dof_names(), m, k)?.with_damping(b)?;
        if hyst {
            mck = mck.with_loss(loss)?;
        }
        mck.with_input(Input::Base {
            k_g,
            b_g,
            m_g: DVector::zeros(n),
            k_g_loss: l_g,
        })
    }

    fn dynamic_system(&self, omega: f64) -> Result<DynamicSystem> {
        Ok(self
            .assemble(omega, None)
            .expect("value is always available"))
    }

    fn dynamic_system_derivative(&self, omega: f64, name: &str) -> Result<Option<DynamicSystem>> {
        let id = self.parse(name)?;
        Ok(self.assemble(omega, Some(id)))
    }

    fn clone_model(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mck::MckModel;
    use crate::modes::damped_modes;
    use crate::testutil::{assert_abs_close, assert_rel_close};
    use std::f64::consts::PI;

    const L_WIRE: f64 = 0.151;

    /// The \[GRAIL\] ch. 4 stack: wire, disk 3.35 kg, 3 wires, disk 3.35 kg, wire, cylinder 15.88 kg.
    fn three_mass(damping: DampingKind) -> ChainDef {
        let steel = Material::steel();
        let mut links = vec![
            Link::wire("wire1", steel.clone(), 0.7e-3, L_WIRE, 1, 0.01),
            Link::wire("wire2", steel.clone(), 0.7e-3, L_WIRE, 3, 0.01),
            Link::wire("wire3", steel, 0.7e-3, L_WIRE, 1, 0.01),
        ];
        if damping == DampingKind::Hysteretic {
            for l in &mut links {
                l.damping_ratio = None;
                l.loss_factor = Some(0.02);
            }
        }
        ChainDef {
            damping,
            bodies: vec![
                Body::with_mass("disk1", 3.35),
                Body::with_mass("disk2", 3.35),
                Body::with_mass("cylinder", 15.88),
            ],
            links,
            ..Default::default()
        }
    }

    fn one_dof(k: f64, m: f64, zeta: f64) -> ChainDef {
        ChainDef {
            bodies: vec![Body::with_mass("mass", m)],
            links: vec![Link::spring("spring", k, zeta)],
            ..Default::default()
        }
    }

    fn freqs(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
            .collect()
    }

    fn max_rel_diff(a: &[Vec<Complex64>], b: &[Vec<Complex64>]) -> f64 {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).norm() / y.norm().max(1e-300))
            .fold(0.0, f64::max)
    }

    #[test]
    fn three_mass_matrices_and_frf_agree_with_mck() {
        for kind in [DampingKind::Viscous, DampingKind::Hysteretic] {
            let chain = ChainModel::new(three_mass(kind)).unwrap();
            let k1 = 2.1e11 * circle_area(0.7e-3) / L_WIRE;
            let ks = chain.link_stiffnesses();
            assert_rel_close(ks[0], k1, 1e-14, "k1 = EA/l");
            assert_rel_close(ks[1], 3.0 * k1, 1e-14, "k2 = 3EA/l");
            let mck = chain.mck().unwrap();
            // K tridiagonal as PHYSICS.md §1 writes it.
            assert_rel_close(mck.k[(0, 0)], 4.0 * k1, 1e-14, "K00");
            assert_rel_close(mck.k[(0, 1)], -3.0 * k1, 1e-14, "K01");
            assert_rel_close(mck.k[(2, 2)], k1, 1e-14, "K22");
            assert_eq!(mck.k[(0, 2)], 0.0);
            if kind == DampingKind::Viscous {
                let b1 = 2.0 * 0.01 * (k1 * 3.35f64).sqrt();
                assert_rel_close(
                    mck.b[(0, 0)] - 2.0 * 0.01 * (3.0 * k1 * 3.35f64).sqrt(),
                    b1,
                    1e-12,
                    "b1",
                );
            }
            let f = freqs(5.0, 2000.0, 200);
            let direct = chain.frf(&f).unwrap();
            let via = MckModel::new(mck).frf(&f).unwrap();
            assert!(max_rel_diff(&direct, &via) < 1e-10, "{kind:?}");
            let dc = chain.frf(&[1e-6]).unwrap();
            for h in &dc {
                assert_abs_close((h[0] - 1.0).norm(), 0.0, 1e-9, "H(0) = 1");
            }
        }
    }

    /// 2-mass chain against the hand-solved 2×2 inverse.
    #[test]
    fn two_mass_chain_hand_solved() {
        let (m1, m2, k1, k2, z) = (2.0, 1.0, 800.0, 300.0, 0.02);
        let def = ChainDef {
            bodies: vec![Body::with_mass("a", m1), Body::with_mass("b", m2)],
            links: vec![Link::spring("s1", k1, z), Link::spring("s2", k2, z)],
            ..Default::default()
        };
        let chain = ChainModel::new(def).unwrap();
        let (b1, b2) = (2.0 * z * (k1 * m1).sqrt(), 2.0 * z * (k2 * m2).sqrt());
        for f in [0.3, 2.0, 3.1, 4.5, 10.0] {
            let w = 2.0 * PI * f;
            let c = |k: f64, b: f64| Complex64::new(k, w * b);
            let z11 = c(k1 + k2, b1 + b2) - w * w * m1;
            let z22 = c(k2, b2) - w * w * m2;
            let z12 = -c(k2, b2);
            let det = z11 * z22 - z12 * z12;
            let r = c(k1, b1);
            let x1 = z22 * r / det;
            let x2 = -z12 * r / det;
            let h = chain.frf(&[f]).unwrap();
            assert!((h[0][0] - x1).norm() < 1e-12 * x1.norm());
            assert!((h[1][0] - x2).norm() < 1e-12 * x2.norm());
        }
    }

    fn check_derivatives(model: &ChainModel, f: &[f64], names: &[String]) {
        for name in names {
            let analytic = model.frf_derivative(f, name).unwrap();
            let p = model.get(name).unwrap();
            // A violin frequency moves a peak of relative half-width ~1e-3: a smaller step keeps
            // the truncation error below the tolerance. The other violin parameters move the FRF
            // only near the peaks, where it is small: a larger step keeps the roundoff of the
            // large FRF at low frequencies below it (truncation ~(1e-3)²/6 relative).
            let rel = match name {
                n if n.starts_with("violin.") && n.ends_with(".frequency") => 1e-6,
                n if n.starts_with("violin.") => 1e-3,
                _ => 1e-5,
            };
            let h = if p != 0.0 { rel * p.abs() } else { 1e-7 };
            let plus = model.with_params(&[(name, p + h)]).unwrap().frf(f).unwrap();
            let minus = model.with_params(&[(name, p - h)]).unwrap().frf(f).unwrap();
            let scale = analytic
                .iter()
                .flatten()
                .map(|v| v.norm())
                .fold(0.0, f64::max);
            for o in 0..analytic.len() {
                for j in 0..f.len() {
                    let fd = (plus[o][j] - minus[o][j]) / (2.0 * h);
                    let err = (analytic[o][j] - fd).norm() / scale;
                    assert!(
                        err < 1e-6,
                        "{name}, output {o}, f = {}: error {err:e}",
                        f[j]
                    );
                }
            }
        }
    }

    #[test]
    fn analytic_derivatives_match_central_differences() {
        let f = [8.0, 19.0, 45.0, 63.0, 120.0, 470.3, 900.0, 940.0, 1801.0];
        for kind in [DampingKind::Viscous, DampingKind::Hysteretic] {
            let mut def = three_mass(kind);
            def.control = Some(PdControl {
                body: "disk1".into(),
                gain_n_per_m: 2e5,
                derivative_time_s: 1e-3,
            });
            def.skyhook = Some(Skyhook {
                body: "cylinder".into(),
                gain: 0.01,
                omega0_rad_s: 5.0,
                omega1_rad_s: 50.0,
                omega2_rad_s: 80.0,
            });
            def.links[1].continuous = true;
            let mut model = ChainModel::new(def).unwrap();
            // Violin coupling on a lumped link and on the continuous one, with a line on a peak.
            for (link, f1) in [("wire1", 900.0), ("wire2", 470.0)] {
                let violin = ViolinCoupling {
                    coupling: 0.03,
                    modes: vec![
                        ViolinMode {
                            frequency_hz: f1,
                            damping_ratio: 1.5e-3,
                        },
                        ViolinMode {
                            frequency_hz: 2.0 * f1,
                            damping_ratio: 2e-3,
                        },
                    ],
                };
                model.set_violin(link, violin).unwrap();
            }
            // Every analytic parameter: masses, stiffnesses, damping, control, violin.
            let names: Vec<String> = model
                .param_names()
                .into_iter()
                .filter(|n| !n.starts_with("skyhook"))
                .collect();
            assert!(names.contains(&"wire2.stiffness".to_string()));
            assert!(names.contains(&"violin.wire2.2.damping_ratio".to_string()));
            for n in &names {
                assert!(
                    model.dynamic_system_derivative(100.0, n).unwrap().is_some(),
                    "{n} should be analytic"
                );
            }
            check_derivatives(&model, &f, &names);
            // Sky-hook parameters fall back to central differences, which must also agree.
            check_derivatives(&model, &f, &["skyhook.gain".to_string()]);
        }
    }

    /// PHYSICS.md §1 one-DOF example: m = 10 kg, k = 1e5 N/m, b = 100 N·s/m, K_c = 5e4 N/m,
    /// τ_d = 0.005 s.
    #[test]
    fn pd_control_lowers_the_peak_without_losing_isolation() {
        let zeta = 100.0 / (2.0 * (1.0e5f64 * 10.0).sqrt());
        let open = ChainModel::new(one_dof(1.0e5, 10.0, zeta)).unwrap();
        assert_rel_close(open.mck().unwrap().b[(0, 0)], 100.0, 1e-12, "b = 100");
        let mut def = one_dof(1.0e5, 10.0, zeta);
        def.control = Some(PdControl {
            body: "mass".into(),
            gain_n_per_m: 5.0e4,
            derivative_time_s: 0.005,
        });
        let closed = ChainModel::new(def).unwrap();
        let f = freqs(1.0, 1000.0, 4000);
        let peak = |m: &ChainModel| {
            m.frf(&f).unwrap()[0]
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max)
        };
        let (p_open, p_closed) = (peak(&open), peak(&closed));
        assert!(p_closed < 0.5 * p_open, "peak {p_closed} vs {p_open}");
        // Below the resonance the transfer drops below 1: k/(k + K_c) at DC.
        let dc = closed.frf(&[1e-3]).unwrap()[0][0];
        assert_rel_close(dc.norm(), 1.0e5 / 1.5e5, 1e-6, "DC transfer");
        // High-frequency isolation is kept.
        let hi_o = open.frf(&[1000.0]).unwrap()[0][0].norm();
        let hi_c = closed.frf(&[1000.0]).unwrap()[0][0].norm();
        assert_rel_close(hi_c, hi_o, 0.01, "isolation at 1 kHz");
        // The control parameters are exposed.
        assert_eq!(closed.get("control.gain").unwrap(), 5.0e4);
        // Multi-DOF example (K_c = 1e8 N/m, τ_d = 0.1 s) on the three-mass stack: peaks fall.
        let mut def3 = three_mass(DampingKind::Viscous);
        let open3 = ChainModel::new(def3.clone()).unwrap();
        def3.control = Some(PdControl {
            body: "disk1".into(),
            gain_n_per_m: 1.0e8,
            derivative_time_s: 0.1,
        });
        let closed3 = ChainModel::new(def3).unwrap();
        let f3 = freqs(5.0, 2000.0, 3000);
        let peak3 = |m: &ChainModel| {
            m.frf(&f3).unwrap()[2]
                .iter()
                .map(|v| v.norm())
                .fold(0.0, f64::max)
        };
        assert!(peak3(&closed3) < peak3(&open3));
    }

    #[test]
    fn continuous_link_reproduces_h_long() {
        let steel = Material::steel();
        let mut def = ChainDef {
            bodies: vec![Body::with_mass("disk", 3.35)],
            links: vec![Link::wire("wire", steel.clone(), 0.7e-3, L_WIRE, 1, 0.0)],
            ..Default::default()
        };
        def.links[0].continuous = true;
        let chain = ChainModel::new(def).unwrap();
        let rod = LongitudinalRod::new(&steel, circle_area(0.7e-3), L_WIRE, 3.35);
        let f = freqs(5.0, 30000.0, 300);
        let h = chain.frf(&f).unwrap();
        for (j, &fi) in f.iter().enumerate() {
            let exact = rod.transfer(2.0 * PI * fi);
            assert!((h[0][j] - exact).norm() < 1e-9 * exact.norm(), "f = {fi}");
        }
    }

    #[test]
    fn violin_coupling_adds_narrow_peaks() {
        let plain = ChainModel::new(three_mass(DampingKind::Viscous)).unwrap();
        let violin = plain.clone().with_predicted_violin(3, 0.05, 1e-3).unwrap();
        let names = violin.param_names();
        assert!(names.contains(&"violin.wire1.1.frequency".to_string()));
        assert!(names.contains(&"violin.wire2.3.damping_ratio".to_string()));
        assert!(names.contains(&"violin.wire3.coupling".to_string()));
        let f1 = violin.get("violin.wire1.1.frequency").unwrap();
        let preds = plain.link_predictions(3).unwrap();
        assert_eq!(f1, preds[0].violin_hz[0]);
        // Far from every violin mode the FRFs agree; at the mode they differ.
        let far = plain.frf(&[30.0]).unwrap();
        let far_v = violin.frf(&[30.0]).unwrap();
        assert!(max_rel_diff(&far_v, &far) < 1e-3);
        let at = plain.frf(&[f1]).unwrap();
        let at_v = violin.frf(&[f1]).unwrap();
        assert!(max_rel_diff(&at_v, &at) > 0.01);
        // Moving the mode by name moves the disturbance.
        let moved = violin
            .with_params(&[("violin.wire1.1.frequency", f1 * 1.2)])
            .unwrap();
        assert!(max_rel_diff(&moved.frf(&[f1]).unwrap(), &at) < max_rel_diff(&at_v, &at));
        assert!(violin.get("violin.wire1.4.frequency").is_err());
        assert!(plain.get("violin.wire1.1.frequency").is_err());
        // The numeric derivative of a violin parameter is finite and nonzero near the mode.
        let d = violin
            .frf_derivative(&[f1 * 1.001], "violin.wire1.1.frequency")
            .unwrap();
        assert!(d[0][0].norm() > 0.0 && d[0][0].is_finite());
    }

    #[test]
    fn skyhook_matches_closed_loop_formula() {
        // ω₁ ≪ ω_n ≪ ω₀ = ω₂: C ≈ gain/s, s²C ≈ gain·s, a damper to the inertial frame.
        let sky = Skyhook {
            body: "mass".into(),
            gain: 0.01,
            omega0_rad_s: 500.0,
            omega1_rad_s: 0.5,
            omega2_rad_s: 500.0,
        };
        let open = ChainModel::new(one_dof(1.0e4, 5.0, 0.01)).unwrap();
        let mut def = one_dof(1.0e4, 5.0, 0.01);
        def.skyhook = Some(sky.clone());
        let closed = ChainModel::new(def).unwrap();
        let f = freqs(0.5, 200.0, 200);
        let g = open.frf(&f).unwrap();
        let h = closed.frf(&f).unwrap();
        for j in 0..f.len() {
            let exact = sky.closed_loop(g[0][j], 2.0 * PI * f[j]);
            assert!((h[0][j] - exact).norm() < 1e-10 * exact.norm());
        }
        let pk = |v: &Vec<Complex64>| v.iter().map(|x| x.norm()).fold(0.0, f64::max);
        // Open-loop peak 50 (ζ = 0.01); closed loop about 2.2, and no loss at high frequency.
        assert!(pk(&h[0]) < 0.1 * pk(&g[0]), "sky-hook damps the resonance");
        let n = f.len() - 1;
        assert_rel_close(
            h[0][n].norm(),
            g[0][n].norm(),
            0.01,
            "high-frequency isolation",
        );
    }

    #[test]
    fn shunt_damper_in_chain() {
        let shunt = ShuntDamper {
            body: "mass".into(),
            coil_radius_m: 0.03,
            turns: 200.0,
            field_t: 0.5,
            inductance_h: 22e-3,
            resistance_ohm: None,
        };
        let (k, m) = (2.0e4, 50.0);
        let mut def = one_dof(k, m, 0.0);
        def.shunt = Some(shunt.clone());
        let chain = ChainModel::new(def).unwrap();
        let w0 = (k / m).sqrt();
        let wi = ((k + shunt.stiffness()) / m).sqrt();
        let r = chain.shunt_resistance().unwrap();
        assert_rel_close(
            r,
            optimum_resistance(22e-3, w0, wi),
            1e-9,
            "chain optimum R",
        );
        for f in [0.5, 3.0, 3.2, 10.0] {
            let w = 2.0 * PI * f;
            let z = shunt.dynamic_stiffness(w, r);
            let exact = (k + z) / (k - w * w * m + z);
            let h = chain.frf(&[f]).unwrap()[0][0];
            assert!((h - exact).norm() < 1e-10 * exact.norm());
        }
        assert!(
            chain
                .param_names()
                .contains(&"shunt.resistance".to_string())
        );
    }

    #[test]
    fn grail_link_predictions() {
        let def = ChainDef {
            bodies: vec![Body::with_mass("disk1", 3.35)],
            links: vec![Link::wire(
                "wire1",
                Material::steel(),
                0.7e-3,
                L_WIRE,
                1,
                0.01,
            )],
            ..Default::default()
        };
        let p = ChainModel::new(def).unwrap().link_predictions(2).unwrap();
        assert_rel_close(p[0].violin_hz[0], 346.5, 2e-3, "violin");
        assert_rel_close(p[0].internal_hz[0], 17181.5, 2e-3, "internal");
        assert_eq!(p[0].violin_hz.len(), 2);
        // Three wires in parallel share the load: the same tension per strand as one wire
        // carrying a third of the mass.
        let three = three_mass(DampingKind::Viscous);
        let p3 = ChainModel::new(three).unwrap().link_predictions(1).unwrap();
        let strand = StringModel::new(
            &Material::steel(),
            circle_area(0.7e-3),
            L_WIRE,
            (3.35 + 15.88) / 3.0,
        );
        assert_rel_close(
            p3[1].violin_hz[0],
            strand.violin_frequencies_hz(1).unwrap()[0],
            1e-12,
            "3 strands",
        );
    }

    #[test]
    fn inertia_formulas_and_other_directions() {
        let disk = Body {
            name: "d".into(),
            mass_kg: Some(2.0),
            radius_m: Some(0.1),
            height_m: Some(0.05),
            ..Default::default()
        };
        assert_rel_close(
            disk.inertia(Direction::Torsion).unwrap(),
            0.5 * 2.0 * 0.01,
            1e-14,
            "½mr²",
        );
        assert_rel_close(
            disk.inertia(Direction::Rotation).unwrap(),
            0.25 * 2.0 * 0.01 + 2.0 * 0.0025 / 12.0,
            1e-14,
            "¼mr² + mh²/12",
        );
        let sphere = Body {
            shape: BodyShape::Sphere,
            ..disk.clone()
        };
        assert_rel_close(
            sphere.inertia(Direction::Torsion).unwrap(),
            0.4 * 2.0 * 0.01,
            1e-14,
            "⅖mr²",
        );
        assert!(
            Body::with_mass("x", 1.0)
                .inertia(Direction::Torsion)
                .is_err()
        );
        // Torsion chain: a rod of G I_p / l under the disk.
        let steel = Material::steel();
        let mut rod = Link::new("rod", Element::Rod);
        rod.material = Some(steel.clone());
        rod.diameter_m = Some(2e-3);
        rod.length_m = Some(0.3);
        let def = ChainDef {
            direction: Direction::Torsion,
            bodies: vec![disk.clone()],
            links: vec![rod.clone()],
            ..Default::default()
        };
        let chain = ChainModel::new(def).unwrap();
        let kt = steel.shear_modulus_pa * polar_moment(2e-3) / 0.3;
        assert_rel_close(chain.link_stiffnesses()[0], kt, 1e-14, "torsion k");
        assert!(chain.param_names().contains(&"d.inertia".to_string()));
        // Shear chain with a pendulum: k = m g / l.
        let mut pend = Link::new("p", Element::Pendulum);
        pend.length_m = Some(2.0);
        let def = ChainDef {
            direction: Direction::Shear,
            bodies: vec![Body::with_mass("m", 10.0)],
            links: vec![pend.clone()],
            ..Default::default()
        };
        let f = undamped_modes(&ChainModel::new(def).unwrap().mck().unwrap()).unwrap();
        assert_rel_close(
            f[0].f_hz,
            (9.81f64 / 2.0).sqrt() / (2.0 * PI),
            1e-12,
            "pendulum",
        );
        // Axial pendulum is refused; rotation rod without stiffness is refused.
        let def = ChainDef {
            bodies: vec![Body::with_mass("m", 10.0)],
            links: vec![pend],
            ..Default::default()
        };
        assert!(matches!(
            ChainModel::new(def),
            Err(Error::Unsupported { .. })
        ));
        let def = ChainDef {
            direction: Direction::Rotation,
            bodies: vec![disk],
            links: vec![rod],
            ..Default::default()
        };
        assert!(matches!(
            ChainModel::new(def),
            Err(Error::Unsupported { .. })
        ));
    }

    #[test]
    fn load_sized_rod_and_definition_errors() {
        let steel = Material::steel();
        let mut rod = Link::new("rod", Element::Rod);
        rod.material = Some(steel.clone());
        rod.safety_factor = Some(3.0);
        rod.length_m = Some(0.5);
        let def = ChainDef {
            bodies: vec![Body::with_mass("a", 60.0), Body::with_mass("b", 40.0)],
            links: vec![rod.clone(), Link::spring("s", 1e6, 0.0)],
            ..Default::default()
        };
        let chain = ChainModel::new(def).unwrap();
        // The first rod carries both bodies: A = 3·100·9.81/2.4e8.
        let a = 3.0 * 100.0 * 9.81 / 2.4e8;
        assert_rel_close(
            chain.link_stiffnesses()[0],
            2.1e11 * a / 0.5,
            1e-12,
            "load-sized k",
        );
        // Missing diameter and safety factor.
        let mut bad = rod.clone();
        bad.safety_factor = None;
        let def = ChainDef {
            bodies: vec![Body::with_mass("a", 1.0)],
            links: vec![bad],
            ..Default::default()
        };
        match ChainModel::new(def) {
            Err(Error::Missing { part, key, .. }) => {
                assert_eq!(part, "link rod");
                assert_eq!(key, "diameter_m");
            }
            other => panic!("expected Missing, got {other:?}"),
        }
        // Loss factor in a viscous chain.
        let mut lf = Link::spring("s", 1e3, 0.0);
        lf.damping_ratio = None;
        lf.loss_factor = Some(0.01);
        let def = ChainDef {
            bodies: vec![Body::with_mass("a", 1.0)],
            links: vec![lf],
            ..Default::default()
        };
        assert!(matches!(
            ChainModel::new(def),
            Err(Error::Unsupported { .. })
        ));
        // Unknown body in control, mismatched counts, unknown parameters.
        let mut def = one_dof(1e3, 1.0, 0.0);
        def.control = Some(PdControl {
            body: "nobody".into(),
            gain_n_per_m: 1.0,
            derivative_time_s: 0.0,
        });
        assert!(matches!(
            ChainModel::new(def),
            Err(Error::UnknownName { .. })
        ));
        let mut def = one_dof(1e3, 1.0, 0.0);
        def.bodies.push(Body::with_mass("extra", 1.0));
        assert!(matches!(ChainModel::new(def), Err(Error::Dimension { .. })));
        let chain = ChainModel::new(one_dof(1e3, 1.0, 0.0)).unwrap();
        assert!(matches!(
            chain.get("spring.stifness"),
            Err(Error::UnknownParameter { .. })
        ));
        assert!(chain.get("control.gain").is_err());
    }

    #[test]
    fn every_parameter_name_round_trips() {
        let mut def = three_mass(DampingKind::Viscous);
        def.control = Some(PdControl {
            body: "disk2".into(),
            gain_n_per_m: 1e5,
            derivative_time_s: 1e-3,
        });
        def.skyhook = Some(Skyhook {
            body: "cylinder".into(),
            gain: 0.01,
            omega0_rad_s: 1.0,
            omega1_rad_s: 2.0,
            omega2_rad_s: 3.0,
        });
        def.shunt = Some(ShuntDamper {
            body: "disk1".into(),
            coil_radius_m: 0.02,
            turns: 100.0,
            field_t: 0.4,
            inductance_h: 0.01,
            resistance_ohm: Some(0.5),
        });
        let model = ChainModel::new(def)
            .unwrap()
            .with_predicted_violin(2, 0.01, 1e-3)
            .unwrap();
        let names = model.param_names();
        assert_eq!(names.len(), 3 + 6 + 2 + 4 + 5 + 3 * 5);
        let mut m = model.clone();
        for (i, n) in names.iter().enumerate() {
            let v = 1.0 + i as f64;
            m.set(n, v).unwrap();
            assert_eq!(m.get(n).unwrap(), v, "{n}");
        }
        // Setting each name changed exactly that value.
        for (i, n) in names.iter().enumerate() {
            assert_eq!(m.get(n).unwrap(), 1.0 + i as f64, "{n} after all sets");
        }
    }

    #[test]
    fn parameters_round_trip_and_drive_the_model() {
        let chain = ChainModel::new(three_mass(DampingKind::Viscous)).unwrap();
        let names = chain.param_names();
        for n in [
            "disk1.mass",
            "wire1.stiffness",
            "wire1.damping_ratio",
            "cylinder.mass",
        ] {
            assert!(names.contains(&n.to_string()), "{n}");
        }
        let k1 = chain.get("wire1.stiffness").unwrap();
        let soft = chain
            .with_params(&[
                ("wire1.stiffness", 0.7 * k1),
                ("wire2.stiffness", 0.7 * 3.0 * k1),
            ])
            .unwrap();
        assert_rel_close(
            soft.get("wire1.stiffness").unwrap(),
            0.7 * k1,
            1e-15,
            "set/get",
        );
        // A 30 % softer stack lowers every mode.
        let a = damped_modes(&chain.mck().unwrap()).unwrap();
        let b = damped_modes(&soft.mck().unwrap()).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!(y.f_hz < x.f_hz);
        }
        // ζ of the stack's modes is of the order of the link damping ratio.
        assert!(a.iter().all(|m| m.zeta > 1e-3 && m.zeta < 0.05));
    }
}
