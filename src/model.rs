//! From the manifest's `[model]` (an [`ingest::ModelSpec`]) to an [`identify::Model`].
//!
//! Every model kind converts: chains (every element, direction, damping model, PD control,
//! sky-hook and shunt), explicit `mck` models with their input, and every seed kind. Errors
//! name the manifest key (`model.link[1].material`, `model.skyhook[1]`, `channel[2].body`).
//!
//! Channels map to outputs by name: a chain body is the dof of that name, an `mck` dof likewise.
//! The seed models list their dofs in the same order in `ingest` and `identify`, but under
//! different names for some kinds (`x_1`/`x_cart`), so seed dofs map by position in
//! [`ingest::SeedKind::dofs`].

use std::collections::BTreeMap;

use anyhow::Context;
use identify::{
    Body, ChainDef, ChainModel, DampingKind, Input, Link, Mck, MckModel, Model, PdControl,
    ShuntDamper, Skyhook, ZeroSpringTuning,
};
use identify::{DMatrix, DVector};
use ingest::{
    ChainSpec, ChannelRole, Experiment, MckInput, MckSpec, ModelSpec, SeedKind, SeedSpec,
};

use crate::failure::Usage;

/// The nominal model of an experiment as an [`identify::Model`].
pub fn build_model(exp: &Experiment) -> anyhow::Result<Box<dyn Model>> {
    let file = exp.dir.join(ingest::MANIFEST_FILE);
    let model: Box<dyn Model> =
        match &exp.model {
            ModelSpec::Chain(c) => {
                let def = build_chain(c, &exp.materials)
                    .with_context(|| format!("{}: the chain model is invalid", file.display()))?;
                Box::new(ChainModel::new(def).with_context(|| {
                    format!("{}: model: the chain cannot be built", file.display())
                })?)
            }
            ModelSpec::Mck(m) => Box::new(MckModel::new(build_mck(m).with_context(|| {
                format!("{}: model: the matrices are invalid", file.display())
            })?)),
            ModelSpec::Seed(s) => build_seed(s).with_context(|| {
                format!(
                    "{}: model (kind = \"{}\") is invalid",
                    file.display(),
                    s.kind
                )
            })?,
        };
    Ok(model)
}

/// One output channel and where it reads the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelOutput {
    /// Index of the channel in [`Experiment::channels`].
    pub channel: usize,
    /// Index of the dof in [`Model::dof_names`].
    pub dof: usize,
    /// Index into [`Model::outputs`] (the row of [`Model::frf`]).
    pub output: usize,
    /// The channel's FRF is (iω)^order times the model's: the model gives X/F for a force input
    /// and X/X_g for a base input, the channel measures its own quantity over the input
    /// channel's (an accelerometer over a force sensor: order 2; accelerometers on the base and
    /// the body: order 0).
    pub order: i32,
}

impl ChannelOutput {
    /// (iω)^order at `f_hz`: measured FRF = factor · model FRF.
    pub fn factor(&self, f_hz: f64) -> dsp::Complex64 {
        dsp::Complex64::new(0.0, 2.0 * std::f64::consts::PI * f_hz).powi(self.order)
    }
}

/// How many times a quantity differentiates displacement: 0 for displacement and force, 1 for
/// velocity, 2 for acceleration.
pub fn derivative_order(q: ingest::Quantity) -> i32 {
    match q {
        ingest::Quantity::Displacement | ingest::Quantity::Force => 0,
        ingest::Quantity::Velocity => 1,
        ingest::Quantity::Acceleration => 2,
    }
}

/// Maps every output channel of `exp` to the model output it measures, in channel order.
pub fn channel_outputs(exp: &Experiment, model: &dyn Model) -> anyhow::Result<Vec<ChannelOutput>> {
    let outputs = model.outputs();
    let spec_names = exp.model.body_names();
    // A base-driven model's input channel measures the base motion in its own quantity; a
    // force-driven one measures the force, which the model's receptance is already per.
    let input_order = exp
        .input_channel()
        .map_or(0, |c| derivative_order(c.quantity));
    let mut map = Vec::new();
    for (i, ch) in exp.channels.iter().enumerate() {
        if ch.role != ChannelRole::Output {
            continue;
        }
        let body = ch.body.as_deref().unwrap_or_default();
        let dof = dof_index(exp, model, body);
        let unknown = || {
            Usage(format!(
                "{}: channel[{i}].body: `{body}` is not a dof of the model; valid: {}",
                exp.dir.join(ingest::MANIFEST_FILE).display(),
                spec_names.join(", ")
            ))
        };
        let dof = dof.ok_or_else(unknown)?;
        let output = outputs.iter().position(|&o| o == dof).ok_or_else(unknown)?;
        map.push(ChannelOutput {
            channel: i,
            dof,
            output,
            order: derivative_order(ch.quantity) - input_order,
        });
    }
    Ok(map)
}

/// The index in [`Model::dof_names`] of the body or dof a manifest names (`channel.body`,
/// a free decay's `body`): by name, or by position for the seed kinds.
pub fn dof_index(exp: &Experiment, model: &dyn Model, body: &str) -> Option<usize> {
    match &exp.model {
        ModelSpec::Seed(_) => exp.model.body_names().iter().position(|n| n == body),
        _ => model.dof_names().iter().position(|n| n == body),
    }
}

/// A chain definition from its manifest spec; `materials` are the experiment's materials
/// (built-ins and `[materials.NAME]`).
pub fn build_chain(
    spec: &ChainSpec,
    materials: &BTreeMap<String, ingest::Material>,
) -> anyhow::Result<ChainDef> {
    let damping = match spec.damping {
        ingest::DampingModel::Viscous => DampingKind::Viscous,
        ingest::DampingModel::Hysteretic => DampingKind::Hysteretic,
    };
    let bodies = spec
        .bodies
        .iter()
        .map(|b| Body {
            name: b.name.clone(),
            mass_kg: b.mass_kg,
            inertia_kg_m2: b.inertia_kg_m2,
            radius_m: b.radius_m,
            height_m: b.height_m,
            ..Default::default()
        })
        .collect();
    let mut links = Vec::with_capacity(spec.links.len());
    for (i, l) in spec.links.iter().enumerate() {
        let material = match &l.material {
            None => None,
            Some(name) => {
                let m = materials.get(name).ok_or_else(|| {
                    let valid: Vec<&str> = materials.keys().map(String::as_str).collect();
                    Usage(format!(
                        "model.link[{i}].material: unknown material `{name}`; valid: {}",
                        valid.join(", ")
                    ))
                })?;
                Some(material(name, m))
            }
        };
        let (damping_ratio, loss_factor) = match damping {
            DampingKind::Viscous => (Some(l.damping_ratio), None),
            DampingKind::Hysteretic => (None, Some(l.loss_factor)),
        };
        links.push(Link {
            material,
            diameter_m: l.diameter_m,
            length_m: l.length_m,
            thickness_m: l.thickness_m,
            count: l.count,
            damping_ratio,
            loss_factor,
            safety_factor: l.safety_factor,
            stiffness_n_per_m: l.stiffness_n_per_m,
            boundary: match l.boundary {
                ingest::Boundary::Guided => identify::Boundary::Guided,
                ingest::Boundary::Cantilever => identify::Boundary::Cantilever,
            },
            continuous: l.continuous,
            ..Link::new(&l.name, element(l.element))
        });
    }
    let at_most_one = |what: &str, n: usize| -> anyhow::Result<()> {
        if n > 1 {
            return Err(Usage(format!(
                "model.{what}[1]: a chain takes at most one [[model.{what}]] ({n} given); \
                 merge them or keep one"
            ))
            .into());
        }
        Ok(())
    };
    at_most_one("skyhook", spec.skyhooks.len())?;
    at_most_one("shunt", spec.shunts.len())?;
    Ok(ChainDef {
        direction: direction(spec.direction),
        damping,
        bodies,
        links,
        control: spec.control.as_ref().map(|c| PdControl {
            body: c.body.clone(),
            gain_n_per_m: c.gain_n_per_m,
            derivative_time_s: c.derivative_time_s,
        }),
        skyhook: spec.skyhooks.first().map(|s| Skyhook {
            body: s.body.clone(),
            gain: s.gain,
            omega0_rad_s: s.omega0_rad_s,
            omega1_rad_s: s.omega1_rad_s,
            omega2_rad_s: s.omega2_rad_s,
        }),
        shunt: spec.shunts.first().map(|s| ShuntDamper {
            body: s.body.clone(),
            coil_radius_m: s.coil_radius_m,
            turns: s.turns,
            field_t: s.field_t,
            inductance_h: s.inductance_h,
            resistance_ohm: s.resistance_ohm,
        }),
        ..Default::default()
    })
}

/// The matrices of an `mck` model. Without `[model.input]` the model is driven by a force on
/// its first dof (the identify convention); every dof is an output.
pub fn build_mck(spec: &MckSpec) -> anyhow::Result<Mck> {
    let n = spec.dofs.len();
    let matrix = |rows: &[Vec<f64>]| DMatrix::from_fn(n, n, |r, c| rows[r][c]);
    let mut mck = Mck::new(
        spec.dofs.clone(),
        matrix(&spec.mass_matrix),
        matrix(&spec.stiffness_matrix),
    )
    .context("model.mass_matrix / model.stiffness_matrix")?;
    if let Some(c) = &spec.damping_matrix {
        mck = mck
            .with_damping(matrix(c))
            .context("model.damping_matrix")?;
    }
    let input = match &spec.input {
        None => Input::Force { dof: 0 },
        Some(MckInput::Force { dof }) => Input::Force {
            dof: mck.dof_index(dof).context("model.input.dof")?,
        },
        Some(MckInput::Base { stiffness, damping }) => Input::base(
            DVector::from_column_slice(stiffness),
            DVector::from_column_slice(damping),
        ),
    };
    mck.with_input(input).context("model.input")
}

/// A seed model from its parameters (ingest fills every default).
pub fn build_seed(spec: &SeedSpec) -> anyhow::Result<Box<dyn Model>> {
    let p = |key: &str| -> anyhow::Result<f64> {
        spec.get(key)
            .ok_or_else(|| Usage(format!("model.{key}: missing (kind = \"{}\")", spec.kind)).into())
    };
    let nasa = || -> anyhow::Result<identify::NasaLateral2Dof> {
        Ok(identify::NasaLateral2Dof {
            suspended_weight_lb: p("suspended_weight_lb")?,
            g_in_per_s2: p("g_in_per_s2")?,
            inertia_lb_in2: p("inertia_lb_in2")?,
            wheel_inertia_lb_in2: p("wheel_inertia_lb_in2")?,
            length_in: p("length_in")?,
            offset_in: p("offset_in")?,
            k_x_lb_per_in: p("k_x_lb_per_in")?,
            k_theta_lb_in_per_rad: p("k_theta_lb_in_per_rad")?,
            h_in: p("h_in")?,
        })
    };
    let model: Box<dyn Model> = match spec.kind {
        SeedKind::NasaLateral2Dof => Box::new(nasa()?),
        SeedKind::NasaZeroG2Dof => Box::new(identify::NasaZeroG2Dof { base: nasa()? }),
        SeedKind::NasaLateral3Dof => {
            let b = nasa()?;
            Box::new(identify::NasaLateral3Dof {
                suspended_weight_lb: b.suspended_weight_lb,
                g_in_per_s2: b.g_in_per_s2,
                inertia_lb_in2: b.inertia_lb_in2,
                wheel_inertia_lb_in2: b.wheel_inertia_lb_in2,
                length_in: b.length_in,
                offset_in: b.offset_in,
                k_x_lb_per_in: b.k_x_lb_per_in,
                k_theta_lb_in_per_rad: b.k_theta_lb_in_per_rad,
                h_in: b.h_in,
                cart_weight_lb: p("cart_weight_lb")?,
                cart_damping_lb_s_per_in: p("cart_damping_lb_s_per_in")?,
                control_gain_lb_per_in: p("control_gain_lb_per_in")?,
            })
        }
        SeedKind::CartPendulum => Box::new(identify::CartPendulum {
            suspended_weight_lb: p("suspended_weight_lb")?,
            cart_weight_lb: p("cart_weight_lb")?,
            length_in: p("length_in")?,
            k_lb_per_in: p("k_lb_per_in")?,
            g_in_per_s2: p("g_in_per_s2")?,
            cart_damping_lb_s_per_in: p("cart_damping_lb_s_per_in")?,
            control_gain_lb_per_in: p("control_gain_lb_per_in")?,
        }),
        SeedKind::ZeroSpringRate => {
            let tuning = match (spec.get("preload_lb"), spec.get("target_frequency_hz")) {
                (Some(pc), _) => ZeroSpringTuning::PreloadLb(pc),
                (None, Some(f)) => ZeroSpringTuning::TargetFrequencyHz(f),
                (None, None) => {
                    return Err(Usage(
                        "model.preload_lb: missing (give preload_lb or target_frequency_hz)".into(),
                    )
                    .into());
                }
            };
            Box::new(identify::ZeroSpringRate {
                load_weight_lb: p("load_weight_lb")?,
                spring_stiffness_lb_per_in: p("spring_stiffness_lb_per_in")?,
                member_length_in: p("member_length_in")?,
                vertical_length_in: p("vertical_length_in")?,
                side_offset_in: p("side_offset_in")?,
                tuning,
                damping_ratio: p("damping_ratio")?,
                g_in_per_s2: p("g_in_per_s2")?,
            })
        }
        SeedKind::InvertedPendulum => Box::new(identify::InvertedPendulum {
            stiffness_n_m_per_rad: p("stiffness_n_m_per_rad")?,
            length_m: p("length_m")?,
            top_mass_kg: p("top_mass_kg")?,
            leg_mass_kg: p("leg_mass_kg")?,
            inertia_kg_m2: p("inertia_kg_m2")?,
            g_m_per_s2: p("g_m_per_s2")?,
            damping_ratio: p("damping_ratio")?,
        }),
    };
    // Build the matrices once so that bad parameter values surface here, not in a later stage.
    model.mck()?;
    Ok(model)
}

fn material(name: &str, m: &ingest::Material) -> identify::Material {
    identify::Material {
        name: name.to_string(),
        sigma_max_pa: m.yield_stress_pa,
        youngs_modulus_pa: m.youngs_modulus_pa,
        shear_modulus_pa: m.shear_modulus_pa,
        density_kg_m3: m.density_kg_m3,
        poisson_ratio: m.poisson_ratio,
    }
}

fn element(e: ingest::Element) -> identify::Element {
    match e {
        ingest::Element::Wire => identify::Element::Wire,
        ingest::Element::Rod => identify::Element::Rod,
        ingest::Element::Spring => identify::Element::Spring,
        ingest::Element::Rubber => identify::Element::Rubber,
        ingest::Element::Pendulum => identify::Element::Pendulum,
    }
}

fn direction(d: ingest::Direction) -> identify::Direction {
    match d {
        ingest::Direction::Axial => identify::Direction::Axial,
        ingest::Direction::Torsion => identify::Direction::Torsion,
        ingest::Direction::Shear => identify::Direction::Shear,
        ingest::Direction::Rotation => identify::Direction::Rotation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use identify::{damped_modes, undamped_modes};
    use std::path::Path;

    const HEAD: &str = "schema = \"ident.experiment/1\"\nname = \"t\"\n";

    fn parse(text: &str) -> Experiment {
        let origin = Path::new(env!("CARGO_MANIFEST_DIR")).join("virtual/experiment.toml");
        Experiment::from_str(&format!("{HEAD}{text}"), &origin).expect("valid manifest")
    }

    #[track_caller]
    fn assert_rel_close(a: f64, b: f64, tol: f64, what: &str) {
        let rel = (a - b).abs() / a.abs().max(b.abs());
        assert!(
            rel <= tol,
            "{what}: {a} vs {b}, relative error {rel:e} > {tol:e}"
        );
    }

    const ONE_MASS: &str = "[model]\nkind = \"chain\"\n\
        [[model.body]]\nname = \"disk1\"\nmass_kg = 3.35\n\
        [[model.link]]\nname = \"wire1\"\nelement = \"wire\"\nmaterial = \"steel\"\n\
        diameter_m = 0.0007\nlength_m = 0.151\ndamping_ratio = 0.01\n\
        [[channel]]\nname = \"base\"\nrole = \"input\"\nquantity = \"acceleration\"\nunit = \"m/s^2\"\n\
        [[channel]]\nname = \"acc1\"\nrole = \"output\"\nbody = \"disk1\"\nquantity = \"acceleration\"\nunit = \"m/s^2\"\n";

    #[test]
    fn one_mass_grail_chain_is_at_63_6_hz() {
        let exp = parse(ONE_MASS);
        let model = build_model(&exp).unwrap();
        let modes = undamped_modes(&model.mck().unwrap()).unwrap();
        assert_eq!(modes.len(), 1);
        // PHYSICS.md §3: 63.6 Hz, printed to one decimal.
        assert!(
            (modes[0].f_hz - 63.6).abs() <= 0.05,
            "f = {}",
            modes[0].f_hz
        );
        let k = 2.10e11 * std::f64::consts::PI * 0.0007f64.powi(2) / 4.0 / 0.151;
        let f = (k / 3.35).sqrt() / (2.0 * std::f64::consts::PI);
        assert_rel_close(modes[0].f_hz, f, 1e-12, "EA/l spring");
        let damped = damped_modes(&model.mck().unwrap()).unwrap();
        assert_rel_close(damped[0].zeta, 0.01, 1e-9, "zeta");
        let map = channel_outputs(&exp, model.as_ref()).unwrap();
        assert_eq!(
            map,
            vec![ChannelOutput {
                channel: 1,
                dof: 0,
                output: 0,
                order: 0,
            }]
        );
    }

    #[test]
    fn three_mass_chain_keeps_counts_and_names() {
        let exp = parse(
            "[model]\nkind = \"chain\"\n\
             [[model.body]]\nname = \"disk1\"\nmass_kg = 3.35\n\
             [[model.body]]\nname = \"disk2\"\nmass_kg = 3.35\n\
             [[model.body]]\nname = \"cylinder\"\nmass_kg = 15.88\n\
             [[model.link]]\nname = \"wire1\"\nelement = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.0007\nlength_m = 0.151\ndamping_ratio = 0.01\n\
             [[model.link]]\nname = \"wires2\"\nelement = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.0007\nlength_m = 0.151\ncount = 3\ndamping_ratio = 0.01\n\
             [[model.link]]\nname = \"wire3\"\nelement = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.0007\nlength_m = 0.151\ndamping_ratio = 0.01\n\
             [model.control]\nbody = \"disk1\"\ngain_n_per_m = 1000\n",
        );
        let model = build_model(&exp).unwrap();
        assert_eq!(model.dof_names(), vec!["disk1", "disk2", "cylinder"]);
        let mck = model.mck().unwrap();
        let k1 = 2.10e11 * std::f64::consts::PI * 0.0007f64.powi(2) / 4.0 / 0.151;
        // K[0][0] = k1 + k2 + K_c with k2 = 3 k1.
        assert_rel_close(mck.k[(0, 0)], 4.0 * k1 + 1000.0, 1e-12, "K[0][0]");
        assert_rel_close(-mck.k[(1, 2)], k1, 1e-12, "K[1][2]");
        let f: Vec<f64> = undamped_modes(&mck)
            .unwrap()
            .iter()
            .map(|m| m.f_hz)
            .collect();
        // DESIGN/brief nominal values 18.1, 67.2, 168.5 Hz (without control the first shifts
        // by < 0.1 Hz for K_c = 1000 N/m).
        assert!(
            (f[0] - 18.1).abs() < 0.2 && (f[1] - 67.2).abs() < 0.2 && (f[2] - 168.5).abs() < 0.3,
            "{f:?}"
        );
    }

    #[test]
    fn nasa_seed_gives_its_published_frequencies() {
        let exp = parse(
            "[model]\nkind = \"nasa-lateral-3dof\"\nsuspended_weight_lb = 99.48\ninertia_lb_in2 = 1777\n\
             wheel_inertia_lb_in2 = 338\nlength_in = 88.625\noffset_in = 3\nk_x_lb_per_in = 0.756\n\
             k_theta_lb_in_per_rad = 194.5\ncart_weight_lb = 2\n",
        );
        let model = build_model(&exp).unwrap();
        let mut f: Vec<f64> = undamped_modes(&model.mck().unwrap())
            .unwrap()
            .iter()
            .map(|m| m.f_hz)
            .collect();
        f.sort_by(f64::total_cmp);
        // PHYSICS.md §5, h = 0: 2.3675, 0.2650, 0.9666 Hz (printed to 4 decimals).
        for (got, printed) in f.iter().zip([0.2650, 0.9666, 2.3675]) {
            assert!(
                (got - printed).abs() <= 0.5e-4 * 1.001,
                "{got} vs {printed}"
            );
        }
    }

    #[test]
    fn zero_spring_rate_seed_is_tuned_and_maps_by_position() {
        let exp = parse(
            "[model]\nkind = \"zero-spring-rate\"\nload_weight_lb = 145\nspring_stiffness_lb_per_in = 20\n\
             member_length_in = 12\nvertical_length_in = 24\nside_offset_in = 6\ntarget_frequency_hz = 0.105\n\
             damping_ratio = 0.02\n\
             [[channel]]\nname = \"load\"\nrole = \"output\"\nbody = \"x\"\nquantity = \"displacement\"\nunit = \"m\"\n",
        );
        let model = build_model(&exp).unwrap();
        let modes = damped_modes(&model.mck().unwrap()).unwrap();
        assert_rel_close(
            modes[0].f_hz,
            0.105 * (1.0 - 0.02f64.powi(2)).sqrt(),
            1e-9,
            "f_d",
        );
        assert_rel_close(modes[0].zeta, 0.02, 1e-9, "zeta");
        let map = channel_outputs(&exp, model.as_ref()).unwrap();
        assert_eq!(map[0].dof, 0);
    }

    #[test]
    fn every_seed_kind_builds() {
        let cases = [
            "kind = \"nasa-lateral-2dof\"\nsuspended_weight_lb = 99.48\ninertia_lb_in2 = 1777\nwheel_inertia_lb_in2 = 338\nlength_in = 88.625\noffset_in = 3\nk_x_lb_per_in = 0.756\nk_theta_lb_in_per_rad = 194.5\nh_in = 2.0\n",
            "kind = \"nasa-zero-g-2dof\"\nsuspended_weight_lb = 99.48\ninertia_lb_in2 = 1777\nwheel_inertia_lb_in2 = 338\nlength_in = 88.625\noffset_in = 3\nk_x_lb_per_in = 0.756\nk_theta_lb_in_per_rad = 194.5\n",
            "kind = \"cart-pendulum\"\nsuspended_weight_lb = 100\ncart_weight_lb = 2\nlength_in = 88.6\nk_lb_per_in = 0.756\n",
            "kind = \"inverted-pendulum\"\nstiffness_n_m_per_rad = 60\nlength_m = 0.5\ntop_mass_kg = 10\nleg_mass_kg = 1\ninertia_kg_m2 = 0.0208\n",
        ];
        let expected: [&[f64]; 4] = [&[0.4299, 1.3686], &[0.2677, 0.9666], &[], &[]];
        for (case, want) in cases.iter().zip(expected) {
            let exp = parse(&format!("[model]\n{case}"));
            let model = build_model(&exp).unwrap();
            let mut f: Vec<f64> = undamped_modes(&model.mck().unwrap())
                .unwrap()
                .iter()
                .map(|m| m.f_hz)
                .collect();
            f.sort_by(f64::total_cmp);
            assert_eq!(f.len(), exp.model.body_names().len(), "{case}");
            for (got, printed) in f.iter().zip(want) {
                assert!(
                    (got - printed).abs() <= 0.5e-4 * 1.001,
                    "{case}: {got} vs {printed}"
                );
            }
        }
        // The cart pendulum with c_v = 0: the zero-g lateral mode near 0.27 Hz (PHYSICS.md §5).
        let exp = parse(&format!("[model]\n{}", cases[2]));
        let f = undamped_modes(&build_model(&exp).unwrap().mck().unwrap()).unwrap();
        assert!(f.iter().any(|m| (m.f_hz - 0.27).abs() < 0.01), "{f:?}");
    }

    #[test]
    fn mck_manifest_reproduces_its_matrices_and_input() {
        let exp = parse(
            "[model]\nkind = \"mck\"\ndofs = [\"a\", \"b\"]\n\
             mass_matrix = [[2.0, 0.0], [0.0, 1.0]]\n\
             stiffness_matrix = [[300.0, -100.0], [-100.0, 100.0]]\n\
             damping_matrix = [[0.6, -0.2], [-0.2, 0.2]]\n\
             [model.input]\nkind = \"base\"\nstiffness = [200.0, 0.0]\ndamping = [0.4, 0.0]\n\
             [[channel]]\nname = \"base\"\nrole = \"input\"\nquantity = \"displacement\"\nunit = \"m\"\n\
             [[channel]]\nname = \"top\"\nrole = \"output\"\nbody = \"b\"\nquantity = \"displacement\"\nunit = \"m\"\n",
        );
        let model = build_model(&exp).unwrap();
        let mck = model.mck().unwrap();
        assert_eq!(mck.m, DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]));
        assert_eq!(
            mck.k,
            DMatrix::from_row_slice(2, 2, &[300.0, -100.0, -100.0, 100.0])
        );
        assert_eq!(
            mck.b,
            DMatrix::from_row_slice(2, 2, &[0.6, -0.2, -0.2, 0.2])
        );
        assert_eq!(
            mck.input,
            Input::base(
                DVector::from_vec(vec![200.0, 0.0]),
                DVector::from_vec(vec![0.4, 0.0])
            )
        );
        let map = channel_outputs(&exp, model.as_ref()).unwrap();
        assert_eq!(
            map,
            vec![ChannelOutput {
                channel: 1,
                dof: 1,
                output: 1,
                order: 0,
            }]
        );

        let force = parse(
            "[model]\nkind = \"mck\"\ndofs = [\"a\", \"b\"]\nmass_matrix = [[1.0, 0.0], [0.0, 1.0]]\n\
             stiffness_matrix = [[1.0, 0.0], [0.0, 1.0]]\n[model.input]\nkind = \"force\"\ndof = \"b\"\n",
        );
        assert_eq!(
            build_model(&force).unwrap().mck().unwrap().input,
            Input::Force { dof: 1 }
        );
    }

    #[test]
    fn hysteretic_chain_uses_loss_factors() {
        let exp = parse(
            "[model]\nkind = \"chain\"\ndamping = \"hysteretic\"\n\
             [[model.body]]\nname = \"m\"\nmass_kg = 2.0\n\
             [[model.link]]\nname = \"k\"\nelement = \"spring\"\nstiffness_n_per_m = 800.0\nloss_factor = 0.05\n",
        );
        let mck = build_model(&exp).unwrap().mck().unwrap();
        assert_rel_close(mck.k_loss.as_ref().unwrap()[(0, 0)], 40.0, 1e-12, "η k");
        assert_eq!(mck.b[(0, 0)], 0.0);
    }

    #[test]
    fn errors_name_the_manifest_key() {
        let exp = parse(ONE_MASS);
        let ModelSpec::Chain(spec) = &exp.model else {
            unreachable!()
        };
        let mut spec = spec.clone();
        spec.links[0].material = Some("stel".into());
        let msg = format!("{:#}", build_chain(&spec, &exp.materials).unwrap_err());
        assert!(
            msg.contains("model.link[0].material: unknown material `stel`; valid: copper"),
            "{msg}"
        );
        assert!(msg.contains("steel"), "{msg}");

        let two_hooks = parse(
            "[model]\nkind = \"chain\"\n[[model.body]]\nname = \"m\"\nmass_kg = 1.0\n\
             [[model.link]]\nname = \"k\"\nelement = \"spring\"\nstiffness_n_per_m = 100.0\n\
             [[model.skyhook]]\nbody = \"m\"\ngain = 1\nomega0_rad_s = 1\nomega1_rad_s = 2\nomega2_rad_s = 3\n\
             [[model.skyhook]]\nbody = \"m\"\ngain = 1\nomega0_rad_s = 1\nomega1_rad_s = 2\nomega2_rad_s = 3\n",
        );
        let msg = format!("{:#}", build_model(&two_hooks).err().unwrap());
        assert!(msg.contains("model.skyhook[1]"), "{msg}");
        assert!(msg.contains("experiment.toml"), "{msg}");
    }
}
