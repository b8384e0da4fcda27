//! The definition of a chain: what a manifest's `[model]` with `kind = "chain"` says, before
//! any stiffness is resolved.

use crate::devices::{ShuntDamper, Skyhook};
use crate::element::{Boundary, Direction, Element};
use crate::error::{Error, Result};
use crate::material::Material;
use serde::{Deserialize, Serialize};
use strum::{Display, EnumString, IntoStaticStr, VariantNames};

/// How link damping is modelled, as in the manifest key `damping`.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    Serialize,
    Deserialize,
    Display,
    EnumString,
    IntoStaticStr,
    VariantNames,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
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
    /// Standard deviation of `mass_kg`, kg: the mass is known only to ±this (a weighed body's
    /// scale, a mass estimated from drawings). The fit holds the mass at `mass_kg`; the spread it
    /// leaves on every fitted parameter enters that parameter's σ as a systematic part
    /// ([`crate::FitConfig::consider`]). The body's inertia, when derived from the mass, has the
    /// same relative uncertainty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_std_kg: Option<f64>,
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

    /// Its mass or inertia in `direction` (docs/physics.md, "Chains under base excitation"): the mass for axial and shear; for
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
