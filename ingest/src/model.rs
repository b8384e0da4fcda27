//! The `[model]` table: chains, explicit M/C/K models and the seed models.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::material::Material;
use crate::walk::{Rule, Tbl, choice_enum};

choice_enum! {
    /// The direction a chain moves in (PHYSICS.md §1).
    Direction {
        /// Vertical translation along the wires.
        Axial = "axial",
        /// Rotation about the vertical axis (moments of inertia instead of masses).
        Torsion = "torsion",
        /// Horizontal translation.
        Shear = "shear",
        /// Rotation about a horizontal axis.
        Rotation = "rotation",
    }
}

choice_enum! {
    /// The damping model of a chain.
    DampingModel {
        /// Viscous dampers b = 2ζ√(km) per link (`damping_ratio`).
        Viscous = "viscous",
        /// Complex stiffness k(1 + iη) per link (`loss_factor`).
        Hysteretic = "hysteretic",
    }
}

choice_enum! {
    /// The physical element of a link.
    Element {
        /// A wire (axial stiffness EA/l; violin modes).
        Wire = "wire",
        /// A rod, optionally sized by its load (`safety_factor`).
        Rod = "rod",
        /// A spring of given stiffness.
        Spring = "spring",
        /// A rubber disk (E A / h axially, G A / h in shear).
        Rubber = "rubber",
        /// Gravity (pendulum) stiffness m_t g / l.
        Pendulum = "pendulum",
    }
}

choice_enum! {
    /// End conditions of a rod in bending (shear chains).
    Boundary {
        /// Both ends clamped and kept parallel: 12EI/l³.
        Guided = "guided",
        /// One end free: 3EI/l³.
        Cantilever = "cantilever",
    }
}

choice_enum! {
    /// What drives an explicit M/C/K model.
    MckInputKind {
        /// A force on one dof.
        Force = "force",
        /// Base motion through given stiffness and damping vectors.
        Base = "base",
    }
}

/// One body of a chain, ordered from the base outward.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySpec {
    /// Unique name.
    pub name: String,
    /// Mass [kg] (axial and shear chains; or, with `radius_m`, to derive an inertia).
    pub mass_kg: Option<f64>,
    /// Moment of inertia [kg·m²] (torsion and rotation chains).
    pub inertia_kg_m2: Option<f64>,
    /// Radius [m], with `mass_kg`, for a derived inertia.
    pub radius_m: Option<f64>,
    /// Height [m], with `mass_kg` and `radius_m`, for a derived inertia about a diameter.
    pub height_m: Option<f64>,
}

/// One link of a chain: link i joins body i−1 (the base for the first) to body i.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkSpec {
    /// Unique name.
    pub name: String,
    /// The element type.
    pub element: Element,
    /// Material name, resolved in [`Experiment::materials`](crate::Experiment::materials).
    pub material: Option<String>,
    /// Diameter [m].
    pub diameter_m: Option<f64>,
    /// Length [m].
    pub length_m: Option<f64>,
    /// Thickness [m] (rubber).
    pub thickness_m: Option<f64>,
    /// Identical elements in parallel (>= 1).
    pub count: u32,
    /// Viscous damping ratio ζ (viscous chains), >= 0.
    pub damping_ratio: f64,
    /// Loss factor η (hysteretic chains), >= 0.
    pub loss_factor: f64,
    /// Rod safety factor α: the cross-section is A = α·m·g/σ_max (instead of `diameter_m`).
    pub safety_factor: Option<f64>,
    /// Stiffness [N/m] (springs, or an explicit override on any element).
    pub stiffness_n_per_m: Option<f64>,
    /// End conditions in bending (shear chains).
    pub boundary: Boundary,
    /// Model the link as a continuous rod/string rather than a massless spring.
    pub continuous: bool,
}

/// A PD controller on one body (PHYSICS.md §1): F = −K_c x − K_c τ_d ẋ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlSpec {
    /// The controlled body.
    pub body: String,
    /// K_c [N/m].
    pub gain_n_per_m: f64,
    /// τ_d [s] (default 0).
    pub derivative_time_s: f64,
}

/// A sky-hook force-feedback damper (PHYSICS.md §6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkyhookSpec {
    /// The body it acts on.
    pub body: String,
    /// Loop gain.
    pub gain: f64,
    /// ω₀ [rad/s].
    pub omega0_rad_s: f64,
    /// ω₁ [rad/s].
    pub omega1_rad_s: f64,
    /// ω₂ [rad/s].
    pub omega2_rad_s: f64,
}

/// An electromagnetic shunt damper (PHYSICS.md §6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShuntSpec {
    /// The body it acts on.
    pub body: String,
    /// Coil radius r [m].
    pub coil_radius_m: f64,
    /// Number of turns N.
    pub turns: f64,
    /// Field B [T].
    pub field_t: f64,
    /// Shunt inductance L [H].
    pub inductance_h: f64,
    /// Shunt resistance R [Ω]; `None` means "use the optimum".
    pub resistance_ohm: Option<f64>,
}

/// A chain of bodies and links from a driven base.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChainSpec {
    /// Direction of motion (default axial).
    pub direction: Direction,
    /// Damping model (default viscous).
    pub damping: DampingModel,
    /// Bodies from the base outward.
    pub bodies: Vec<BodySpec>,
    /// Links, as many as bodies.
    pub links: Vec<LinkSpec>,
    /// Optional PD control.
    pub control: Option<ControlSpec>,
    /// Sky-hook dampers.
    pub skyhooks: Vec<SkyhookSpec>,
    /// Shunt dampers.
    pub shunts: Vec<ShuntSpec>,
}

/// What drives an explicit model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum MckInput {
    /// A force on the named dof.
    Force {
        /// The driven dof.
        dof: String,
    },
    /// Base motion: the force is `damping · ẋ_g + stiffness · x_g`.
    Base {
        /// Base stiffness vector (length n).
        stiffness: Vec<f64>,
        /// Base damping vector (length n; zeros when omitted).
        damping: Vec<f64>,
    },
}

/// An explicit model M ẍ + C ẋ + K x = f, in any consistent units with time in seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MckSpec {
    /// Dof names (unique).
    pub dofs: Vec<String>,
    /// M, n×n.
    pub mass_matrix: Vec<Vec<f64>>,
    /// K, n×n (may be singular).
    pub stiffness_matrix: Vec<Vec<f64>>,
    /// C, n×n (zeros when omitted).
    pub damping_matrix: Option<Vec<Vec<f64>>>,
    /// The input, when given.
    pub input: Option<MckInput>,
}

choice_enum! {
    /// The seed models of [NASA] and [EIB] (PHYSICS.md §4–6).
    SeedKind {
        /// [NASA] 2-DOF lateral/torsion, cart fixed, dofs `phi`, `theta`.
        NasaLateral2Dof = "nasa-lateral-2dof",
        /// [NASA] 2-DOF in zero g, dofs `x_o`, `x_e`.
        NasaZeroG2Dof = "nasa-zero-g-2dof",
        /// [NASA] 3-DOF, cart free, dofs `x_c`, `phi`, `theta`.
        NasaLateral3Dof = "nasa-lateral-3dof",
        /// [NASA] eq. 12 cart pendulum, dofs `x_1` (cart), `x_2` (structure).
        CartPendulum = "cart-pendulum",
        /// [NASA] zero-spring-rate vertical mechanism, dof `x`.
        ZeroSpringRate = "zero-spring-rate",
        /// [EIB] inverted pendulum, dof `x_1`.
        InvertedPendulum = "inverted-pendulum",
    }
}

/// One parameter of a seed model: `(key, default, rule)`; `None` default means required.
type Param = (&'static str, Option<f64>, Rule);

const NASA_COMMON: &[Param] = &[
    ("suspended_weight_lb", None, Rule::Positive),
    ("g_in_per_s2", Some(386.4), Rule::Positive),
    ("inertia_lb_in2", None, Rule::Positive),
    ("wheel_inertia_lb_in2", None, Rule::NonNegative),
    ("length_in", None, Rule::Positive),
    ("offset_in", None, Rule::Positive),
    ("k_x_lb_per_in", None, Rule::Positive),
    ("k_theta_lb_in_per_rad", None, Rule::Positive),
    ("h_in", Some(0.0), Rule::Finite),
];
const NASA_3DOF_EXTRA: &[Param] = &[
    ("cart_weight_lb", None, Rule::Positive),
    ("cart_damping_lb_s_per_in", Some(0.0), Rule::NonNegative),
    ("control_gain_lb_per_in", Some(0.0), Rule::NonNegative),
];
const CART_PENDULUM: &[Param] = &[
    ("suspended_weight_lb", None, Rule::Positive),
    ("cart_weight_lb", None, Rule::Positive),
    ("length_in", None, Rule::Positive),
    ("k_lb_per_in", None, Rule::NonNegative),
    ("g_in_per_s2", Some(386.4), Rule::Positive),
    ("cart_damping_lb_s_per_in", Some(0.0), Rule::NonNegative),
    ("control_gain_lb_per_in", Some(0.0), Rule::NonNegative),
];
/// `preload_lb` and `target_frequency_hz` are handled apart: exactly one of them is required.
const ZERO_SPRING_RATE: &[Param] = &[
    ("load_weight_lb", None, Rule::Positive),
    ("spring_stiffness_lb_per_in", None, Rule::Positive),
    ("member_length_in", None, Rule::Positive),
    ("vertical_length_in", None, Rule::Positive),
    ("side_offset_in", None, Rule::Positive),
    ("damping_ratio", Some(0.0), Rule::NonNegative),
    ("g_in_per_s2", Some(386.4), Rule::Positive),
];
const ZSR_CHOICE: [&str; 2] = ["preload_lb", "target_frequency_hz"];
const INVERTED_PENDULUM: &[Param] = &[
    ("stiffness_n_m_per_rad", None, Rule::Positive),
    ("length_m", None, Rule::Positive),
    ("top_mass_kg", None, Rule::Positive),
    ("leg_mass_kg", None, Rule::NonNegative),
    ("inertia_kg_m2", None, Rule::NonNegative),
    ("g_m_per_s2", Some(9.81), Rule::Positive),
    ("damping_ratio", Some(0.0), Rule::NonNegative),
];

impl SeedKind {
    /// The parameter table of this kind: `(key, default, rule)`, `None` = required.
    ///
    /// | kind | parameters (default) |
    /// |---|---|
    /// | nasa-lateral-2dof, nasa-zero-g-2dof | suspended_weight_lb, g_in_per_s2 (386.4), inertia_lb_in2 (I·g), wheel_inertia_lb_in2, length_in, offset_in (b), k_x_lb_per_in, k_theta_lb_in_per_rad, h_in (0) |
    /// | nasa-lateral-3dof | the above plus cart_weight_lb, cart_damping_lb_s_per_in (0), control_gain_lb_per_in (0) |
    /// | cart-pendulum | suspended_weight_lb, cart_weight_lb, length_in, k_lb_per_in, g_in_per_s2 (386.4), cart_damping_lb_s_per_in (0), control_gain_lb_per_in (0) |
    /// | zero-spring-rate | load_weight_lb, spring_stiffness_lb_per_in (K_m), member_length_in (r), vertical_length_in (L), side_offset_in (a), exactly one of preload_lb (P_c) or target_frequency_hz, damping_ratio (0), g_in_per_s2 (386.4) |
    /// | inverted-pendulum | stiffness_n_m_per_rad (k), length_m (L₁), top_mass_kg (m₁), leg_mass_kg (m₂), inertia_kg_m2 (J₀), g_m_per_s2 (9.81), damping_ratio (0) |
    pub fn params(self) -> Vec<(&'static str, Option<f64>)> {
        self.param_table()
            .into_iter()
            .map(|(k, d, _)| (k, d))
            .collect()
    }

    fn param_table(self) -> Vec<Param> {
        match self {
            SeedKind::NasaLateral2Dof | SeedKind::NasaZeroG2Dof => NASA_COMMON.to_vec(),
            SeedKind::NasaLateral3Dof => [NASA_COMMON, NASA_3DOF_EXTRA].concat(),
            SeedKind::CartPendulum => CART_PENDULUM.to_vec(),
            SeedKind::ZeroSpringRate => ZERO_SPRING_RATE.to_vec(),
            SeedKind::InvertedPendulum => INVERTED_PENDULUM.to_vec(),
        }
    }

    /// The names of the model's degrees of freedom, which channels may name as `body`.
    pub fn dofs(self) -> &'static [&'static str] {
        match self {
            SeedKind::NasaLateral2Dof => &["phi", "theta"],
            SeedKind::NasaZeroG2Dof => &["x_o", "x_e"],
            SeedKind::NasaLateral3Dof => &["x_c", "phi", "theta"],
            SeedKind::CartPendulum => &["x_1", "x_2"],
            SeedKind::ZeroSpringRate => &["x"],
            SeedKind::InvertedPendulum => &["x_1"],
        }
    }
}

/// A seed model with every parameter filled in (defaults applied).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedSpec {
    /// Which model.
    pub kind: SeedKind,
    /// Parameter values by key (units in the key).
    pub params: BTreeMap<String, f64>,
}

impl SeedSpec {
    /// A parameter by key.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.params.get(key).copied()
    }
}

/// The nominal model of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ModelSpec {
    /// `kind = "chain"`.
    Chain(ChainSpec),
    /// `kind = "mck"`.
    Mck(MckSpec),
    /// One of the seed kinds.
    Seed(SeedSpec),
}

impl ModelSpec {
    /// The names channels may use as `body`: chain bodies or model dofs.
    pub fn body_names(&self) -> Vec<String> {
        match self {
            ModelSpec::Chain(c) => c.bodies.iter().map(|b| b.name.clone()).collect(),
            ModelSpec::Mck(m) => m.dofs.clone(),
            ModelSpec::Seed(s) => s.kind.dofs().iter().map(|s| s.to_string()).collect(),
        }
    }
}

choice_enum! {
    /// The `kind` key of `[model]`.
    ModelKind {
        /// A chain.
        Chain = "chain",
        /// Explicit matrices.
        Mck = "mck",
        /// Seed.
        NasaLateral2Dof = "nasa-lateral-2dof",
        /// Seed.
        NasaZeroG2Dof = "nasa-zero-g-2dof",
        /// Seed.
        NasaLateral3Dof = "nasa-lateral-3dof",
        /// Seed.
        CartPendulum = "cart-pendulum",
        /// Seed.
        ZeroSpringRate = "zero-spring-rate",
        /// Seed.
        InvertedPendulum = "inverted-pendulum",
    }
}

const CHAIN_KEYS: &[&str] = &[
    "kind",
    "direction",
    "damping",
    "body",
    "link",
    "control",
    "skyhook",
    "shunt",
];
const BODY_KEYS: &[&str] = &["name", "mass_kg", "inertia_kg_m2", "radius_m", "height_m"];
const LINK_KEYS: &[&str] = &[
    "name",
    "element",
    "material",
    "diameter_m",
    "length_m",
    "thickness_m",
    "count",
    "damping_ratio",
    "loss_factor",
    "safety_factor",
    "stiffness_n_per_m",
    "boundary",
    "continuous",
];
const MCK_KEYS: &[&str] = &[
    "kind",
    "dofs",
    "mass_matrix",
    "stiffness_matrix",
    "damping_matrix",
    "input",
];

/// Checks that `name` (at `path`) is one of `known`.
pub(crate) fn resolve(
    t: Tbl<'_>,
    key: &str,
    name: &str,
    what: &'static str,
    known: &[String],
) -> Result<()> {
    if known.iter().any(|k| k == name) {
        Ok(())
    } else {
        Err(Error::Unresolved {
            file: t.file.to_path_buf(),
            path: t.key_path(key),
            name: name.to_string(),
            what,
            known: known.to_vec(),
        })
    }
}

/// Records `name` at `path`, erroring if it was seen before.
pub(crate) fn unique(
    seen: &mut BTreeMap<String, String>,
    t: Tbl<'_>,
    key: &str,
    name: &str,
) -> Result<()> {
    if let Some(first) = seen.get(name) {
        return Err(Error::DuplicateName {
            file: t.file.to_path_buf(),
            path: t.key_path(key),
            name: name.to_string(),
            first: first.clone(),
        });
    }
    seen.insert(name.to_string(), t.key_path(key));
    Ok(())
}

impl ModelSpec {
    pub(crate) fn parse(t: Tbl<'_>, materials: &BTreeMap<String, Material>) -> Result<ModelSpec> {
        let kind: ModelKind = t.req_choice("kind")?;
        let seed = match kind {
            ModelKind::Chain => return parse_chain(t, materials).map(ModelSpec::Chain),
            ModelKind::Mck => return parse_mck(t).map(ModelSpec::Mck),
            ModelKind::NasaLateral2Dof => SeedKind::NasaLateral2Dof,
            ModelKind::NasaZeroG2Dof => SeedKind::NasaZeroG2Dof,
            ModelKind::NasaLateral3Dof => SeedKind::NasaLateral3Dof,
            ModelKind::CartPendulum => SeedKind::CartPendulum,
            ModelKind::ZeroSpringRate => SeedKind::ZeroSpringRate,
            ModelKind::InvertedPendulum => SeedKind::InvertedPendulum,
        };
        parse_seed(t, seed).map(ModelSpec::Seed)
    }
}

fn parse_seed(t: Tbl<'_>, kind: SeedKind) -> Result<SeedSpec> {
    let table = kind.param_table();
    let mut keys: Vec<&str> = vec!["kind"];
    keys.extend(table.iter().map(|p| p.0));
    if kind == SeedKind::ZeroSpringRate {
        keys.extend(ZSR_CHOICE);
    }
    t.check_keys(&keys)?;
    let mut params = BTreeMap::new();
    for (key, default, rule) in table {
        let v = match (t.opt_f64(key, rule)?, default) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => return Err(t.missing(key, None)),
        };
        params.insert(key.to_string(), v);
    }
    if kind == SeedKind::ZeroSpringRate {
        let given: Vec<&str> = ZSR_CHOICE.iter().copied().filter(|k| t.has(k)).collect();
        match given.as_slice() {
            [one] => {
                params.insert(one.to_string(), t.req_f64(one, Rule::Positive)?);
            }
            [] => {
                return Err(t.missing(
                    "preload_lb",
                    Some("give preload_lb or target_frequency_hz".into()),
                ));
            }
            _ => {
                return Err(t.invalid(
                    "target_frequency_hz",
                    "either preload_lb or target_frequency_hz, not both",
                    "both",
                ));
            }
        }
    }
    Ok(SeedSpec { kind, params })
}

fn parse_chain(t: Tbl<'_>, materials: &BTreeMap<String, Material>) -> Result<ChainSpec> {
    t.check_keys(CHAIN_KEYS)?;
    let direction = t.opt_choice("direction")?.unwrap_or(Direction::Axial);
    let damping = t.opt_choice("damping")?.unwrap_or(DampingModel::Viscous);
    let mut seen = BTreeMap::new();
    let mut bodies = Vec::new();
    for b in t.array_of_tables("body")? {
        let b = b.view();
        b.check_keys(BODY_KEYS)?;
        let name = b.req_name("name")?;
        unique(&mut seen, b, "name", &name)?;
        bodies.push(parse_body(b, name, direction)?);
    }
    if bodies.is_empty() {
        return Err(t.missing(
            "body",
            Some("a chain needs at least one [[model.body]]".into()),
        ));
    }
    let mut seen_links = BTreeMap::new();
    let mut links = Vec::new();
    let link_tables = t.array_of_tables("link")?;
    for l in &link_tables {
        let l = l.view();
        l.check_keys(LINK_KEYS)?;
        let name = l.req_name("name")?;
        unique(&mut seen_links, l, "name", &name)?;
        links.push(parse_link(l, name, direction, damping, materials)?);
    }
    if links.len() != bodies.len() {
        return Err(t.invalid(
            "link",
            format!(
                "one [[model.link]] per [[model.body]] ({} bodies; link i joins body i-1 to body i)",
                bodies.len()
            ),
            format!("{} links", links.len()),
        ));
    }
    let body_names: Vec<String> = bodies.iter().map(|b| b.name.clone()).collect();
    let control = match t.opt_table("control")? {
        None => None,
        Some(c) => {
            let c = c.view();
            c.check_keys(&["body", "gain_n_per_m", "derivative_time_s"])?;
            let body = c.req_str("body")?;
            resolve(c, "body", &body, "model body", &body_names)?;
            Some(ControlSpec {
                body,
                gain_n_per_m: c.req_f64("gain_n_per_m", Rule::Positive)?,
                derivative_time_s: c
                    .opt_f64("derivative_time_s", Rule::NonNegative)?
                    .unwrap_or(0.0),
            })
        }
    };
    let mut skyhooks = Vec::new();
    for s in t.array_of_tables("skyhook")? {
        let s = s.view();
        s.check_keys(&[
            "body",
            "gain",
            "omega0_rad_s",
            "omega1_rad_s",
            "omega2_rad_s",
        ])?;
        let body = s.req_str("body")?;
        resolve(s, "body", &body, "model body", &body_names)?;
        skyhooks.push(SkyhookSpec {
            body,
            gain: s.req_f64("gain", Rule::Positive)?,
            omega0_rad_s: s.req_f64("omega0_rad_s", Rule::Positive)?,
            omega1_rad_s: s.req_f64("omega1_rad_s", Rule::Positive)?,
            omega2_rad_s: s.req_f64("omega2_rad_s", Rule::Positive)?,
        });
    }
    let mut shunts = Vec::new();
    for s in t.array_of_tables("shunt")? {
        let s = s.view();
        s.check_keys(&[
            "body",
            "coil_radius_m",
            "turns",
            "field_t",
            "inductance_h",
            "resistance_ohm",
        ])?;
        let body = s.req_str("body")?;
        resolve(s, "body", &body, "model body", &body_names)?;
        shunts.push(ShuntSpec {
            body,
            coil_radius_m: s.req_f64("coil_radius_m", Rule::Positive)?,
            turns: s.req_f64("turns", Rule::Positive)?,
            field_t: s.req_f64("field_t", Rule::Positive)?,
            inductance_h: s.req_f64("inductance_h", Rule::Positive)?,
            resistance_ohm: s.opt_f64("resistance_ohm", Rule::Positive)?,
        });
    }
    Ok(ChainSpec {
        direction,
        damping,
        bodies,
        links,
        control,
        skyhooks,
        shunts,
    })
}

fn parse_body(b: Tbl<'_>, name: String, direction: Direction) -> Result<BodySpec> {
    let spec = BodySpec {
        name,
        mass_kg: b.opt_f64("mass_kg", Rule::Positive)?,
        inertia_kg_m2: b.opt_f64("inertia_kg_m2", Rule::Positive)?,
        radius_m: b.opt_f64("radius_m", Rule::Positive)?,
        height_m: b.opt_f64("height_m", Rule::Positive)?,
    };
    if spec.mass_kg.is_some() && spec.inertia_kg_m2.is_some() {
        return Err(b.invalid(
            "inertia_kg_m2",
            "exactly one of mass_kg or inertia_kg_m2",
            "both",
        ));
    }
    match direction {
        Direction::Axial | Direction::Shear => {
            if spec.inertia_kg_m2.is_some() {
                return Err(b.invalid(
                    "inertia_kg_m2",
                    format!("mass_kg ({direction} chains move in translation)"),
                    "inertia_kg_m2",
                ));
            }
            if spec.mass_kg.is_none() {
                return Err(b.missing("mass_kg", None));
            }
        }
        Direction::Torsion | Direction::Rotation => {
            if spec.inertia_kg_m2.is_none() {
                let needs = if direction == Direction::Rotation {
                    "inertia_kg_m2, or mass_kg with radius_m and height_m"
                } else {
                    "inertia_kg_m2, or mass_kg with radius_m"
                };
                if spec.mass_kg.is_none() {
                    return Err(b.missing("inertia_kg_m2", Some(needs.into())));
                }
                if spec.radius_m.is_none() {
                    return Err(b.missing("radius_m", Some(needs.into())));
                }
                if direction == Direction::Rotation && spec.height_m.is_none() {
                    return Err(b.missing("height_m", Some(needs.into())));
                }
            }
        }
    }
    Ok(spec)
}

fn parse_link(
    l: Tbl<'_>,
    name: String,
    direction: Direction,
    damping: DampingModel,
    materials: &BTreeMap<String, Material>,
) -> Result<LinkSpec> {
    let element: Element = l.req_choice("element")?;
    let material = l.opt_str("material")?;
    if let Some(m) = &material {
        let known: Vec<String> = materials.keys().cloned().collect();
        resolve(l, "material", m, "material", &known)?;
    }
    let count = l.opt_int("count", 1)?.unwrap_or(1);
    let count = u32::try_from(count)
        .map_err(|_| l.invalid("count", "an integer >= 1", count.to_string()))?;
    let damping_ratio = l.opt_f64("damping_ratio", Rule::NonNegative)?;
    let loss_factor = l.opt_f64("loss_factor", Rule::NonNegative)?;
    match damping {
        DampingModel::Viscous if loss_factor.is_some() => {
            return Err(l.invalid(
                "loss_factor",
                "damping_ratio (this chain has damping = \"viscous\"; set damping = \"hysteretic\" to use loss_factor)",
                "loss_factor",
            ));
        }
        DampingModel::Hysteretic if damping_ratio.is_some() => {
            return Err(l.invalid(
                "damping_ratio",
                "loss_factor (this chain has damping = \"hysteretic\")",
                "damping_ratio",
            ));
        }
        _ => {}
    }
    let boundary = l.opt_choice("boundary")?;
    if boundary.is_some() && direction != Direction::Shear {
        return Err(l.invalid(
            "boundary",
            "no boundary key (it applies to shear chains only)",
            format!("boundary in a {direction} chain"),
        ));
    }
    let spec = LinkSpec {
        name,
        element,
        material,
        diameter_m: l.opt_f64("diameter_m", Rule::Positive)?,
        length_m: l.opt_f64("length_m", Rule::Positive)?,
        thickness_m: l.opt_f64("thickness_m", Rule::Positive)?,
        count,
        damping_ratio: damping_ratio.unwrap_or(0.0),
        loss_factor: loss_factor.unwrap_or(0.0),
        safety_factor: l.opt_f64("safety_factor", Rule::Positive)?,
        stiffness_n_per_m: l.opt_f64("stiffness_n_per_m", Rule::Positive)?,
        boundary: boundary.unwrap_or(Boundary::Guided),
        continuous: l.opt_bool("continuous")?.unwrap_or(false),
    };
    let need = |ok: bool, key: &str, hint: &str| -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(l.missing(key, Some(format!("{element}: {hint}"))))
        }
    };
    match element {
        Element::Wire => {
            need(
                spec.material.is_some(),
                "material",
                "needs material, length_m and diameter_m",
            )?;
            need(
                spec.length_m.is_some(),
                "length_m",
                "needs material, length_m and diameter_m",
            )?;
            need(
                spec.diameter_m.is_some(),
                "diameter_m",
                "needs material, length_m and diameter_m",
            )?;
        }
        Element::Rod => {
            let hint = "needs material, length_m and diameter_m or safety_factor";
            need(spec.material.is_some(), "material", hint)?;
            need(spec.length_m.is_some(), "length_m", hint)?;
            if spec.diameter_m.is_some() && spec.safety_factor.is_some() {
                return Err(l.invalid(
                    "safety_factor",
                    "either diameter_m or safety_factor, not both",
                    "both",
                ));
            }
            need(
                spec.diameter_m.is_some() || spec.safety_factor.is_some(),
                "diameter_m",
                hint,
            )?;
        }
        Element::Spring => {
            need(
                spec.stiffness_n_per_m.is_some(),
                "stiffness_n_per_m",
                "needs stiffness_n_per_m",
            )?;
        }
        Element::Rubber => {
            let hint = "needs material, diameter_m and thickness_m";
            need(spec.material.is_some(), "material", hint)?;
            need(spec.diameter_m.is_some(), "diameter_m", hint)?;
            need(spec.thickness_m.is_some(), "thickness_m", hint)?;
        }
        Element::Pendulum => {
            need(spec.length_m.is_some(), "length_m", "needs length_m")?;
        }
    }
    Ok(spec)
}

fn parse_mck(t: Tbl<'_>) -> Result<MckSpec> {
    t.check_keys(MCK_KEYS)?;
    let dofs = t
        .opt_str_array("dofs")?
        .ok_or_else(|| t.missing("dofs", None))?;
    if dofs.is_empty() {
        return Err(t.invalid("dofs", "at least one dof name", "an empty array"));
    }
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    for (i, d) in dofs.iter().enumerate() {
        let path = format!("{}[{i}]", t.key_path("dofs"));
        if let Some(first) = seen.get(d) {
            return Err(Error::DuplicateName {
                file: t.file.to_path_buf(),
                path,
                name: d.clone(),
                first: first.clone(),
            });
        }
        seen.insert(d.clone(), path);
    }
    let n = dofs.len();
    let mass_matrix = t
        .opt_matrix("mass_matrix", n)?
        .ok_or_else(|| t.missing("mass_matrix", None))?;
    let stiffness_matrix = t
        .opt_matrix("stiffness_matrix", n)?
        .ok_or_else(|| t.missing("stiffness_matrix", None))?;
    let damping_matrix = t.opt_matrix("damping_matrix", n)?;
    let input = match t.opt_table("input")? {
        None => None,
        Some(i) => {
            let i = i.view();
            i.check_keys(&["kind", "dof", "stiffness", "damping"])?;
            match i.req_choice::<MckInputKind>("kind")? {
                MckInputKind::Force => {
                    if i.has("stiffness") || i.has("damping") {
                        let key = if i.has("stiffness") {
                            "stiffness"
                        } else {
                            "damping"
                        };
                        return Err(i.invalid(key, "only dof for kind = \"force\"", key));
                    }
                    let dof = i.req_str("dof")?;
                    resolve(i, "dof", &dof, "dof", &dofs)?;
                    Some(MckInput::Force { dof })
                }
                MckInputKind::Base => {
                    if i.has("dof") {
                        return Err(i.invalid(
                            "dof",
                            "stiffness and damping vectors for kind = \"base\"",
                            "dof",
                        ));
                    }
                    let vec_n = |key: &str| -> Result<Option<Vec<f64>>> {
                        match i.opt_f64_array(key, Rule::Finite)? {
                            Some(v) if v.len() != n => Err(i.invalid(
                                key,
                                format!("{n} numbers (one per dof)"),
                                format!("{} numbers", v.len()),
                            )),
                            other => Ok(other),
                        }
                    };
                    let stiffness =
                        vec_n("stiffness")?.ok_or_else(|| i.missing("stiffness", None))?;
                    let damping = vec_n("damping")?.unwrap_or_else(|| vec![0.0; n]);
                    Some(MckInput::Base { stiffness, damping })
                }
            }
        }
    };
    Ok(MckSpec {
        dofs,
        mass_matrix,
        stiffness_matrix,
        damping_matrix,
        input,
    })
}
