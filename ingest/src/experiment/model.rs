//! `[model]`: chains, explicit M/C/K models and the seed models, parsed into
//! [`identify::ModelDef`].

use std::collections::BTreeMap;

use identify::{
    Body, Boundary, ChainDef, DMatrix, DVector, DampingKind, Direction, Element, Input, Link,
    Material, Mck, ModelDef, ModelKind, ParamRange, PdControl, SeedDef, SeedKind, ShuntDamper,
    Skyhook,
};

use super::{resolve, unique};
use crate::error::{Error, Result};
use crate::walk::{Rule, Tbl};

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
const BODY_KEYS: &[&str] = &[
    "name",
    "mass_kg",
    "mass_std_kg",
    "inertia_kg_m2",
    "radius_m",
    "height_m",
];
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

/// The `[model]` table; `materials` are the built-ins and the manifest's `[materials.NAME]`.
pub(crate) fn parse_model(t: Tbl<'_>, materials: &BTreeMap<String, Material>) -> Result<ModelDef> {
    let name = t.req_str("kind")?;
    let Some(kind) = ModelKind::from_name(&name) else {
        let names = ModelKind::names();
        let hint = crate::suggest::closest(&name, names.iter().copied())
            .map(|c| format!(" (did you mean `{c}`?)"))
            .unwrap_or_default();
        let valid: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
        return Err(t.invalid(
            "kind",
            format!("one of {}", valid.join(" | ")),
            format!("{name:?}{hint}"),
        ));
    };
    match kind {
        ModelKind::Chain => parse_chain(t, materials).map(ModelDef::Chain),
        ModelKind::Mck => parse_mck(t).map(ModelDef::Mck),
        ModelKind::Seed(seed) => parse_seed(t, seed).map(ModelDef::Seed),
    }
}

fn rule(range: ParamRange) -> Rule {
    match range {
        ParamRange::Finite => Rule::Finite,
        ParamRange::Positive => Rule::Positive,
        ParamRange::NonNegative => Rule::NonNegative,
    }
}

fn parse_seed(t: Tbl<'_>, kind: SeedKind) -> Result<SeedDef> {
    let params = kind.params();
    let one_of = kind.one_of();
    let mut keys: Vec<&str> = vec!["kind"];
    keys.extend(params.iter().map(|p| p.name));
    keys.extend(one_of);
    t.check_keys(&keys)?;
    let mut values = BTreeMap::new();
    for p in &params {
        let v = match (t.opt_f64(p.name, rule(p.range))?, p.default) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => return Err(t.missing(p.name, None)),
        };
        values.insert(p.name.to_string(), v);
    }
    if !one_of.is_empty() {
        let given: Vec<&str> = one_of.iter().copied().filter(|k| t.has(k)).collect();
        match given.as_slice() {
            [one] => {
                values.insert(one.to_string(), t.req_f64(one, Rule::Positive)?);
            }
            [] => {
                return Err(t.missing(one_of[0], Some(format!("give {}", one_of.join(" or ")))));
            }
            _ => {
                return Err(t.invalid(
                    one_of[one_of.len() - 1],
                    format!("either {}, not both", one_of.join(" or ")),
                    "both",
                ));
            }
        }
    }
    Ok(SeedDef {
        kind,
        params: values,
    })
}

fn parse_chain(t: Tbl<'_>, materials: &BTreeMap<String, Material>) -> Result<ChainDef> {
    t.check_keys(CHAIN_KEYS)?;
    let direction = t.opt_choice("direction")?.unwrap_or(Direction::Axial);
    let damping = t.opt_choice("damping")?.unwrap_or(DampingKind::Viscous);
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
    for l in &t.array_of_tables("link")? {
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
            Some(PdControl {
                body,
                gain_n_per_m: c.req_f64("gain_n_per_m", Rule::Positive)?,
                derivative_time_s: c
                    .opt_f64("derivative_time_s", Rule::NonNegative)?
                    .unwrap_or(0.0),
            })
        }
    };
    let skyhook = at_most_one(t, "skyhook", &body_names, |s, body| {
        s.check_keys(&[
            "body",
            "gain",
            "omega0_rad_s",
            "omega1_rad_s",
            "omega2_rad_s",
        ])?;
        Ok(Skyhook {
            body,
            gain: s.req_f64("gain", Rule::Positive)?,
            omega0_rad_s: s.req_f64("omega0_rad_s", Rule::Positive)?,
            omega1_rad_s: s.req_f64("omega1_rad_s", Rule::Positive)?,
            omega2_rad_s: s.req_f64("omega2_rad_s", Rule::Positive)?,
        })
    })?;
    let shunt = at_most_one(t, "shunt", &body_names, |s, body| {
        s.check_keys(&[
            "body",
            "coil_radius_m",
            "turns",
            "field_t",
            "inductance_h",
            "resistance_ohm",
        ])?;
        Ok(ShuntDamper {
            body,
            coil_radius_m: s.req_f64("coil_radius_m", Rule::Positive)?,
            turns: s.req_f64("turns", Rule::Positive)?,
            field_t: s.req_f64("field_t", Rule::Positive)?,
            inductance_h: s.req_f64("inductance_h", Rule::Positive)?,
            resistance_ohm: s.opt_f64("resistance_ohm", Rule::Positive)?,
        })
    })?;
    Ok(ChainDef {
        direction,
        damping,
        bodies,
        links,
        control,
        skyhook,
        shunt,
        ..ChainDef::default()
    })
}

/// A device a chain takes at most once (`[[model.skyhook]]`, `[[model.shunt]]`), on a body.
fn at_most_one<T>(
    t: Tbl<'_>,
    key: &str,
    bodies: &[String],
    parse: impl Fn(Tbl<'_>, String) -> Result<T>,
) -> Result<Option<T>> {
    let tables = t.array_of_tables(key)?;
    if tables.len() > 1 {
        return Err(Error::InvalidValue {
            file: t.file.to_path_buf(),
            path: format!("{}[1]", t.key_path(key)),
            expected: format!("at most one [[model.{key}]] in a chain; merge them or keep one"),
            got: format!("{} tables", tables.len()),
        });
    }
    match tables.first() {
        None => Ok(None),
        Some(s) => {
            let s = s.view();
            let body = s.req_str("body")?;
            resolve(s, "body", &body, "model body", bodies)?;
            parse(s, body).map(Some)
        }
    }
}

fn parse_body(b: Tbl<'_>, name: String, direction: Direction) -> Result<Body> {
    let body = Body {
        name,
        mass_kg: b.opt_f64("mass_kg", Rule::Positive)?,
        mass_std_kg: b.opt_f64("mass_std_kg", Rule::Positive)?,
        inertia_kg_m2: b.opt_f64("inertia_kg_m2", Rule::Positive)?,
        radius_m: b.opt_f64("radius_m", Rule::Positive)?,
        height_m: b.opt_f64("height_m", Rule::Positive)?,
        ..Body::default()
    };
    if body.mass_std_kg.is_some() && body.mass_kg.is_none() {
        return Err(b.invalid(
            "mass_std_kg",
            "mass_kg beside it (the uncertainty of a given mass)",
            "no mass_kg",
        ));
    }
    if body.mass_kg.is_some() && body.inertia_kg_m2.is_some() {
        return Err(b.invalid(
            "inertia_kg_m2",
            "exactly one of mass_kg or inertia_kg_m2",
            "both",
        ));
    }
    if direction.is_translation() {
        if body.inertia_kg_m2.is_some() {
            return Err(b.invalid(
                "inertia_kg_m2",
                format!("mass_kg ({direction} chains move in translation)"),
                "inertia_kg_m2",
            ));
        }
        if body.mass_kg.is_none() {
            return Err(b.missing("mass_kg", None));
        }
    } else if body.inertia_kg_m2.is_none() {
        let needs = if direction == Direction::Rotation {
            "inertia_kg_m2, or mass_kg with radius_m and height_m"
        } else {
            "inertia_kg_m2, or mass_kg with radius_m"
        };
        if body.mass_kg.is_none() {
            return Err(b.missing("inertia_kg_m2", Some(needs.into())));
        }
        if body.radius_m.is_none() {
            return Err(b.missing("radius_m", Some(needs.into())));
        }
        if direction == Direction::Rotation && body.height_m.is_none() {
            return Err(b.missing("height_m", Some(needs.into())));
        }
    }
    Ok(body)
}

fn parse_link(
    l: Tbl<'_>,
    name: String,
    direction: Direction,
    damping: DampingKind,
    materials: &BTreeMap<String, Material>,
) -> Result<Link> {
    let element: Element = l.req_choice("element")?;
    let material = match l.opt_str("material")? {
        None => None,
        Some(m) => {
            let known: Vec<String> = materials.keys().cloned().collect();
            resolve(l, "material", &m, "material", &known)?;
            Some(materials[&m].clone())
        }
    };
    let count = l.opt_int("count", 1)?.unwrap_or(1);
    let count = u32::try_from(count)
        .map_err(|_| l.invalid("count", "an integer >= 1", count.to_string()))?;
    let damping_ratio = l.opt_f64("damping_ratio", Rule::NonNegative)?;
    let loss_factor = l.opt_f64("loss_factor", Rule::NonNegative)?;
    match damping {
        DampingKind::Viscous if loss_factor.is_some() => {
            return Err(l.invalid(
                "loss_factor",
                "damping_ratio (this chain has damping = \"viscous\"; set damping = \"hysteretic\" to use loss_factor)",
                "loss_factor",
            ));
        }
        DampingKind::Hysteretic if damping_ratio.is_some() => {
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
    let (damping_ratio, loss_factor) = match damping {
        DampingKind::Viscous => (Some(damping_ratio.unwrap_or(0.0)), None),
        DampingKind::Hysteretic => (None, Some(loss_factor.unwrap_or(0.0))),
    };
    let link = Link {
        material,
        diameter_m: l.opt_f64("diameter_m", Rule::Positive)?,
        length_m: l.opt_f64("length_m", Rule::Positive)?,
        thickness_m: l.opt_f64("thickness_m", Rule::Positive)?,
        count,
        damping_ratio,
        loss_factor,
        safety_factor: l.opt_f64("safety_factor", Rule::Positive)?,
        stiffness_n_per_m: l.opt_f64("stiffness_n_per_m", Rule::Positive)?,
        boundary: boundary.unwrap_or(Boundary::Guided),
        continuous: l.opt_bool("continuous")?.unwrap_or(false),
        ..Link::new(&name, element)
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
            let hint = "needs material, length_m and diameter_m";
            need(link.material.is_some(), "material", hint)?;
            need(link.length_m.is_some(), "length_m", hint)?;
            need(link.diameter_m.is_some(), "diameter_m", hint)?;
        }
        Element::Rod => {
            let hint = "needs material, length_m and diameter_m or safety_factor";
            need(link.material.is_some(), "material", hint)?;
            need(link.length_m.is_some(), "length_m", hint)?;
            if link.diameter_m.is_some() && link.safety_factor.is_some() {
                return Err(l.invalid(
                    "safety_factor",
                    "either diameter_m or safety_factor, not both",
                    "both",
                ));
            }
            need(
                link.diameter_m.is_some() || link.safety_factor.is_some(),
                "diameter_m",
                hint,
            )?;
        }
        Element::Spring => {
            need(
                link.stiffness_n_per_m.is_some(),
                "stiffness_n_per_m",
                "needs stiffness_n_per_m",
            )?;
        }
        Element::Rubber => {
            let hint = "needs material, diameter_m and thickness_m";
            need(link.material.is_some(), "material", hint)?;
            need(link.diameter_m.is_some(), "diameter_m", hint)?;
            need(link.thickness_m.is_some(), "thickness_m", hint)?;
        }
        Element::Pendulum => {
            need(link.length_m.is_some(), "length_m", "needs length_m")?;
        }
    }
    Ok(link)
}

fn parse_mck(t: Tbl<'_>) -> Result<Mck> {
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
    let matrix = |key: &str| -> Result<Option<DMatrix<f64>>> {
        Ok(t.opt_matrix(key, n)?
            .map(|rows| DMatrix::from_fn(n, n, |r, c| rows[r][c])))
    };
    let mass = matrix("mass_matrix")?.ok_or_else(|| t.missing("mass_matrix", None))?;
    let stiffness =
        matrix("stiffness_matrix")?.ok_or_else(|| t.missing("stiffness_matrix", None))?;
    let invalid = |key: &str| {
        let path = t.key_path(key);
        move |source| Error::Model {
            file: t.file.to_path_buf(),
            path,
            source,
        }
    };
    let mut mck = Mck::new(dofs.clone(), mass, stiffness).map_err(invalid("mass_matrix"))?;
    if let Some(c) = matrix("damping_matrix")? {
        mck = mck.with_damping(c).map_err(invalid("damping_matrix"))?;
    }
    let input = match t.opt_table("input")? {
        // Without [model.input] the model is driven by a force on its first dof.
        None => Input::Force { dof: 0 },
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
                    Input::Force {
                        dof: dofs.iter().position(|d| *d == dof).expect("resolved"),
                    }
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
                    Input::base(
                        DVector::from_column_slice(&stiffness),
                        DVector::from_column_slice(&damping),
                    )
                }
            }
        }
    };
    mck.with_input(input).map_err(invalid("input"))
}

/// What drives an explicit M/C/K model (`[model.input] kind`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, strum::EnumString, strum::Display, strum::VariantNames,
)]
#[strum(serialize_all = "kebab-case")]
enum MckInputKind {
    /// A force on one dof.
    Force,
    /// Base motion through given stiffness and damping vectors.
    Base,
}
