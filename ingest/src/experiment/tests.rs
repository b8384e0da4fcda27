//! Manifest parsing: every key, every rule, every error naming its file and key.

use super::*;
use crate::error::Error;
use dsp::{Averaging, Detrend, Window, WindowKind};
use identify::{Boundary, DampingKind, Direction, Element, FitParams, Input, ModelDef, SeedKind};
use std::path::Path;

const ORIGIN: &str = "exp/experiment.toml";

fn parse(text: &str) -> Result<Experiment> {
    Experiment::from_str(text, Path::new(ORIGIN))
}

#[track_caller]
fn err(text: &str) -> (Error, String) {
    let e = parse(text).expect_err("manifest should be rejected");
    let msg = e.to_string();
    assert!(
        msg.starts_with(ORIGIN),
        "error does not name the file: {msg}"
    );
    (e, msg)
}

const HEAD: &str = "schema = \"ident.experiment/1\"\nname = \"t\"\n";

fn chain(extra_model: &str, body: &str, link: &str) -> String {
    format!(
        "{HEAD}[model]\nkind = \"chain\"\n{extra_model}\n[[model.body]]\nname = \"m1\"\n{body}\n\
         [[model.link]]\nname = \"l1\"\n{link}\n"
    )
}

const WIRE: &str =
    "element = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.0007\nlength_m = 0.151";

#[test]
fn full_chain_manifest_parses_with_defaults() {
    let text = format!(
        "{HEAD}description = \"d\"\n[model]\nkind = \"chain\"\ndirection = \"shear\"\n\
         [[model.body]]\nname = \"disk1\"\nmass_kg = 3\n\
         [[model.body]]\nname = \"cyl\"\nmass_kg = 15.88\n\
         [[model.link]]\nname = \"w1\"\n{WIRE}\ncount = 3\ndamping_ratio = 0\n\
         [[model.link]]\nname = \"r2\"\nelement = \"rod\"\nmaterial = \"brass\"\nsafety_factor = 3\nlength_m = 0.2\nboundary = \"cantilever\"\ncontinuous = true\n\
         [model.control]\nbody = \"disk1\"\ngain_n_per_m = 5e4\n\
         [[model.skyhook]]\nbody = \"cyl\"\ngain = 1\nomega0_rad_s = 1\nomega1_rad_s = 2\nomega2_rad_s = 3\n\
         [[model.shunt]]\nbody = \"cyl\"\ncoil_radius_m = 0.02\nturns = 100\nfield_t = 0.5\ninductance_h = 0.022\n\
         [materials.brass]\nyoungs_modulus_pa = 1.0e11\nshear_modulus_pa = 3.7e10\ndensity_kg_m3 = 8500\nyield_stress_pa = 2e8\n\
         [materials.steel]\nyoungs_modulus_pa = 2.0e11\n\
         [analysis]\nsegment_samples = 8192\noverlap = 0.5\nwindow = \"tukey\"\ntukey_alpha = 0.25\ndetrend = \"linear\"\naveraging = \"median\"\nfrequency_range_hz = [5, 2000]\nfit = \"shared\"\n"
    );
    let e = parse(&text).unwrap();
    assert_eq!(e.name, "t");
    assert_eq!(e.dir, Path::new("exp"));
    let Some(ModelDef::Chain(c)) = &e.model else {
        panic!("chain expected")
    };
    assert_eq!(c.direction, Direction::Shear);
    assert_eq!(c.damping, DampingKind::Viscous);
    assert_eq!(c.bodies[0].mass_kg, Some(3.0));
    assert_eq!(c.links[0].count, 3);
    assert_eq!(c.links[0].boundary, Boundary::Guided);
    assert!(!c.links[0].continuous);
    assert_eq!(c.links[1].element, Element::Rod);
    assert_eq!(c.links[1].safety_factor, Some(3.0));
    assert_eq!(c.links[1].boundary, Boundary::Cantilever);
    assert!(c.links[1].continuous);
    let ctl = c.control.as_ref().unwrap();
    assert_eq!((ctl.gain_n_per_m, ctl.derivative_time_s), (5e4, 0.0));
    assert!(c.skyhook.is_some());
    assert_eq!(c.shunt.as_ref().unwrap().resistance_ohm, None);
    // Links carry their resolved material: the manifest's brass, the overridden steel.
    assert_eq!(c.links[1].material.as_ref().unwrap().name, "brass");
    assert_eq!(
        c.links[0].material.as_ref().unwrap().youngs_modulus_pa,
        2.0e11
    );
    assert_eq!(e.materials["brass"].density_kg_m3, 8500.0);
    // A partial override keeps the built-in values it does not set.
    assert_eq!(e.materials["steel"].youngs_modulus_pa, 2.0e11);
    assert_eq!(e.materials["steel"].shear_modulus_pa, 8.08e10);
    assert_eq!(e.materials["copper"], Material::builtin("copper").unwrap());
    assert_eq!(
        e.analysis.spectral.window,
        Some(Window::Tukey { alpha: 0.25 })
    );
    assert_eq!(e.analysis.spectral.segment_samples, Some(8192));
    assert_eq!(e.analysis.spectral.frequency_range_hz, Some([5.0, 2000.0]));
    assert_eq!(e.analysis.fit, FitParams::Shared);
    assert_eq!(e.analysis.spectral.averaging, Some(Averaging::Median));
    assert_eq!(e.analysis.spectral.detrend, Some(Detrend::Linear));
    assert!(e.channels.is_empty() && e.runs.is_empty());
}

#[test]
fn prediction_only_experiment_is_valid() {
    let e = parse(&chain("", "mass_kg = 1", WIRE)).unwrap();
    assert!(e.runs.is_empty());
    assert_eq!(e.analysis, AnalysisSpec::default());
}

#[test]
fn schema_must_match_exactly() {
    let (e, msg) = err(&chain("", "mass_kg = 1", WIRE).replace("experiment/1", "experiment/2"));
    assert!(
        matches!(e, Error::InvalidValue { ref path, .. } if path == "schema"),
        "{msg}"
    );
    let (e, _) = err("name = \"x\"\n[model]\nkind = \"chain\"\n");
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "schema"));
}

#[test]
fn typo_gets_did_you_mean_and_valid_keys() {
    let (e, msg) = err(&chain("", "mas_kg = 1", WIRE));
    let Error::UnknownKey {
        table,
        key,
        suggestion,
        valid,
        ..
    } = e
    else {
        panic!("{msg}")
    };
    assert_eq!(table, "model.body[0]");
    assert_eq!(key, "mas_kg");
    assert_eq!(suggestion.as_deref(), Some("mass_kg"));
    assert!(valid.contains(&"inertia_kg_m2".to_string()));
    assert!(msg.contains("did you mean `mass_kg`?"), "{msg}");
    assert!(msg.contains("`inertia_kg_m2`"), "{msg}");
}

#[test]
fn unknown_key_without_close_match_has_no_suggestion() {
    let (e, msg) = err(&format!(
        "{}colour = \"red\"\n",
        chain("", "mass_kg = 1", WIRE)
    ));
    let Error::UnknownKey {
        table, suggestion, ..
    } = e
    else {
        panic!("{msg}")
    };
    assert_eq!(table, "model.link[0]");
    assert_eq!(suggestion, None);
    let (e, msg) = err(&format!("naem = 1\n{}", chain("", "mass_kg = 1", WIRE)));
    assert!(
        matches!(e, Error::UnknownKey { ref suggestion, .. } if suggestion.as_deref() == Some("name")),
        "{msg}"
    );
    assert!(msg.contains("(top level)"), "{msg}");
}

#[test]
fn positivity_and_finiteness_name_the_path() {
    let t = chain("", "mass_kg = 1", &WIRE.replace("0.0007", "-0.1"));
    let (_, msg) = err(&t);
    assert!(
        msg.ends_with("model.link[0].diameter_m: expected a positive number, got -0.1"),
        "{msg}"
    );
    let (_, msg) = err(&chain("", "mass_kg = nan", WIRE));
    assert!(
        msg.contains("model.body[0].mass_kg: expected a positive number, got NaN"),
        "{msg}"
    );
    let (_, msg) = err(&chain("", "mass_kg = inf", WIRE));
    assert!(msg.contains("got inf"), "{msg}");
    let (_, msg) = err(&chain("", "mass_kg = \"heavy\"", WIRE));
    assert!(msg.contains("got \"heavy\""), "{msg}");
    // Damping ratio 0 is allowed, negative is not.
    parse(&chain(
        "",
        "mass_kg = 1",
        &format!("{WIRE}\ndamping_ratio = 0"),
    ))
    .unwrap();
    let (_, msg) = err(&chain(
        "",
        "mass_kg = 1",
        &format!("{WIRE}\ndamping_ratio = -0.01"),
    ));
    assert!(
        msg.contains("model.link[0].damping_ratio: expected a number >= 0"),
        "{msg}"
    );
    // Integers are accepted for floats.
    let e = parse(&chain("", "mass_kg = 3", WIRE)).unwrap();
    let Some(ModelDef::Chain(c)) = e.model else {
        panic!()
    };
    assert_eq!(c.bodies[0].mass_kg, Some(3.0));
}

#[test]
fn element_requirements() {
    let (e, msg) = err(&chain(
        "",
        "mass_kg = 1",
        "element = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.001",
    ));
    assert!(
        matches!(e, Error::MissingKey { ref path, .. } if path == "model.link[0].length_m"),
        "{msg}"
    );
    let (e, _) = err(&chain("", "mass_kg = 1", "element = \"spring\""));
    assert!(
        matches!(e, Error::MissingKey { ref path, .. } if path == "model.link[0].stiffness_n_per_m")
    );
    parse(&chain(
        "",
        "mass_kg = 1",
        "element = \"spring\"\nstiffness_n_per_m = 1e5",
    ))
    .unwrap();
    let (e, _) = err(&chain(
        "",
        "mass_kg = 1",
        "element = \"rubber\"\nmaterial = \"neoprene\"\ndiameter_m = 0.05",
    ));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.link[0].thickness_m"));
    parse(&chain(
        "",
        "mass_kg = 1",
        "element = \"pendulum\"\nlength_m = 2",
    ))
    .unwrap();
    let (e, _) = err(&chain(
        "",
        "mass_kg = 1",
        "element = \"rod\"\nmaterial = \"steel\"\nlength_m = 1",
    ));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.link[0].diameter_m"));
    let (e, msg) = err(&chain("", "mass_kg = 1", "element = \"rope\""));
    assert!(msg.contains("one of \"wire\" | \"rod\""), "{msg}");
    assert!(matches!(e, Error::InvalidValue { .. }));
    let (_, msg) = err(&chain(
        "",
        "mass_kg = 1",
        &WIRE.replace("steel", "unobtainium"),
    ));
    assert!(
        msg.contains("model.link[0].material: `unobtainium` is not a known material"),
        "{msg}"
    );
    let (_, msg) = err(&chain("", "mass_kg = 1", &format!("{WIRE}\ncount = 0")));
    assert!(
        msg.contains("model.link[0].count: expected an integer >= 1, got 0"),
        "{msg}"
    );
    let (_, msg) = err(&chain("", "mass_kg = 1", &format!("{WIRE}\ncount = 1.5")));
    assert!(
        msg.contains("count: expected an integer >= 1, got 1.5"),
        "{msg}"
    );
}

#[test]
fn enum_typo_suggests_value() {
    let (_, msg) = err(&chain("damping = \"viscuos\"", "mass_kg = 1", WIRE));
    assert!(
        msg.contains("model.damping:") && msg.contains("did you mean `viscous`?"),
        "{msg}"
    );
}

#[test]
fn damping_key_must_match_model() {
    let (_, msg) = err(&chain(
        "",
        "mass_kg = 1",
        &format!("{WIRE}\nloss_factor = 0.1"),
    ));
    assert!(msg.contains("model.link[0].loss_factor"), "{msg}");
    let e = parse(&chain(
        "damping = \"hysteretic\"",
        "mass_kg = 1",
        &format!("{WIRE}\nloss_factor = 0.1"),
    ))
    .unwrap();
    let Some(ModelDef::Chain(c)) = e.model else {
        panic!()
    };
    assert_eq!(c.links[0].loss_factor, Some(0.1));
    let (_, msg) = err(&chain(
        "",
        "mass_kg = 1",
        &format!("{WIRE}\nboundary = \"guided\""),
    ));
    assert!(msg.contains("model.link[0].boundary"), "{msg}");
}

#[test]
fn body_mass_or_inertia_by_direction() {
    let (_, msg) = err(&chain("", "mass_kg = 1\ninertia_kg_m2 = 1", WIRE));
    assert!(msg.contains("model.body[0].inertia_kg_m2"), "{msg}");
    let (e, _) = err(&chain("", "radius_m = 1", WIRE));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.body[0].mass_kg"));
    parse(&chain(
        "direction = \"torsion\"",
        "inertia_kg_m2 = 0.01",
        WIRE,
    ))
    .unwrap();
    parse(&chain(
        "direction = \"torsion\"",
        "mass_kg = 1\nradius_m = 0.1",
        WIRE,
    ))
    .unwrap();
    let (e, _) = err(&chain("direction = \"torsion\"", "mass_kg = 1", WIRE));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.body[0].radius_m"));
    let (e, _) = err(&chain(
        "direction = \"rotation\"",
        "mass_kg = 1\nradius_m = 0.1",
        WIRE,
    ));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.body[0].height_m"));
}

#[test]
fn names_must_be_unique_and_links_match_bodies() {
    let text = format!(
        "{HEAD}[model]\nkind = \"chain\"\n[[model.body]]\nname = \"m\"\nmass_kg = 1\n[[model.body]]\nname = \"m\"\nmass_kg = 1\n"
    );
    let (e, msg) = err(&text);
    assert!(
        matches!(e, Error::DuplicateName { ref path, ref first, .. } if path == "model.body[1].name" && first == "model.body[0].name"),
        "{msg}"
    );
    let text = format!(
        "{}[[model.body]]\nname = \"m2\"\nmass_kg = 1\n",
        chain("", "mass_kg = 1", WIRE)
    );
    let (_, msg) = err(&text);
    assert!(
        msg.contains("model.link: expected one [[model.link]] per [[model.body]]"),
        "{msg}"
    );
}

#[test]
fn control_body_must_resolve() {
    let (e, msg) = err(&format!(
        "{}[model.control]\nbody = \"m7\"\ngain_n_per_m = 1\n",
        chain("", "mass_kg = 1", WIRE)
    ));
    assert!(
        matches!(e, Error::Unresolved { ref path, .. } if path == "model.control.body"),
        "{msg}"
    );
}

#[test]
fn mck_model_and_its_checks() {
    let mck = |m: &str, input: &str| {
        format!(
            "{HEAD}[model]\nkind = \"mck\"\ndofs = [\"a\", \"b\"]\nmass_matrix = {m}\n\
             stiffness_matrix = [[2, -1], [-1, 1]]\n{input}"
        )
    };
    let e = parse(&mck(
        "[[1, 0], [0, 2]]",
        "[model.input]\nkind = \"base\"\nstiffness = [1, 0]\n",
    ))
    .unwrap();
    let Some(ModelDef::Mck(m)) = &e.model else {
        panic!()
    };
    assert_eq!(m.m[(1, 1)], 2.0);
    assert_eq!(
        m.input,
        Input::base(
            identify::DVector::from_vec(vec![1.0, 0.0]),
            identify::DVector::from_vec(vec![0.0, 0.0])
        )
    );
    assert_eq!(e.model.as_ref().unwrap().dof_names(), vec!["a", "b"]);
    let (_, msg) = err(&mck("[[1, 0], [0]]", ""));
    assert!(
        msg.contains(
            "model.mass_matrix[1]: expected a row of 2 numbers (one per dof), got 1 numbers"
        ),
        "{msg}"
    );
    let (_, msg) = err(&mck("[[1, 0]]", ""));
    assert!(msg.contains("model.mass_matrix: expected 2 rows"), "{msg}");
    let (_, msg) = err(&mck("[[1, 0], [0, \"x\"]]", ""));
    assert!(msg.contains("model.mass_matrix[1][1]"), "{msg}");
    let (_, msg) = err(&mck(
        "[[1, 0], [0, 1]]",
        "[model.input]\nkind = \"force\"\ndof = \"c\"\n",
    ));
    assert!(
        msg.contains("model.input.dof: `c` is not a known dof"),
        "{msg}"
    );
    let (_, msg) = err(&mck(
        "[[1, 0], [0, 1]]",
        "[model.input]\nkind = \"base\"\nstiffness = [1]\n",
    ));
    assert!(
        msg.contains("model.input.stiffness: expected 2 numbers"),
        "{msg}"
    );
    let dup = mck("[[1, 0], [0, 1]]", "").replace("[\"a\", \"b\"]", "[\"a\", \"a\"]");
    let (e, _) = err(&dup);
    assert!(matches!(e, Error::DuplicateName { ref path, .. } if path == "model.dofs[1]"));
}

#[test]
fn seed_models_fill_defaults_and_check_keys() {
    let nasa = format!(
        "{HEAD}[model]\nkind = \"nasa-lateral-3dof\"\nsuspended_weight_lb = 99.48\ninertia_lb_in2 = 1777\n\
         wheel_inertia_lb_in2 = 338\nlength_in = 88.625\noffset_in = 3\nk_x_lb_per_in = 0.756\n\
         k_theta_lb_in_per_rad = 194.5\ncart_weight_lb = 2\n"
    );
    let e = parse(&nasa).unwrap();
    let Some(ModelDef::Seed(s)) = &e.model else {
        panic!()
    };
    assert_eq!(s.kind, SeedKind::NasaLateral3Dof);
    assert_eq!(s.get("g_in_per_s2"), Some(386.4));
    assert_eq!(s.get("h_in"), Some(0.0));
    assert_eq!(s.get("control_gain_lb_per_in"), Some(0.0));
    assert_eq!(s.get("suspended_weight_lb"), Some(99.48));
    assert_eq!(
        e.model.as_ref().unwrap().dof_names(),
        vec!["x_c", "phi", "theta"]
    );
    let (e, _) = err(&nasa.replace("cart_weight_lb = 2\n", ""));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.cart_weight_lb"));
    let (_, msg) = err(&nasa.replace("nasa-lateral-3dof", "nasa-lateral-2dof"));
    assert!(msg.contains("unknown key `cart_weight_lb`"), "{msg}");
    let zsr = format!(
        "{HEAD}[model]\nkind = \"zero-spring-rate\"\nload_weight_lb = 145\nspring_stiffness_lb_per_in = 10\n\
         member_length_in = 5\nvertical_length_in = 10\nside_offset_in = 2\n"
    );
    let (e, _) = err(&zsr);
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "model.preload_lb"));
    let e = parse(&format!("{zsr}target_frequency_hz = 0.105\n")).unwrap();
    let Some(ModelDef::Seed(s)) = &e.model else {
        panic!()
    };
    assert_eq!(s.get("target_frequency_hz"), Some(0.105));
    assert_eq!(s.get("preload_lb"), None);
    let (_, msg) = err(&format!("{zsr}target_frequency_hz = 0.1\npreload_lb = 3\n"));
    assert!(msg.contains("not both"), "{msg}");
    let ip = format!(
        "{HEAD}[model]\nkind = \"inverted-pendulum\"\nstiffness_n_m_per_rad = 100\nlength_m = 0.5\n\
         top_mass_kg = 10\nleg_mass_kg = 1\ninertia_kg_m2 = 0.02\n"
    );
    let e = parse(&ip).unwrap();
    let Some(ModelDef::Seed(s)) = &e.model else {
        panic!()
    };
    assert_eq!(s.get("g_m_per_s2"), Some(9.81));
    let cart = format!(
        "{HEAD}[model]\nkind = \"cart-pendulum\"\nsuspended_weight_lb = 100\ncart_weight_lb = 2\nlength_in = 88.6\nk_lb_per_in = 0.756\n"
    );
    let e = parse(&cart).unwrap();
    let Some(ModelDef::Seed(s)) = &e.model else {
        panic!()
    };
    assert_eq!(s.get("cart_damping_lb_s_per_in"), Some(0.0));
    let (_, msg) = err(&format!("{HEAD}[model]\nkind = \"chian\"\n"));
    assert!(msg.contains("did you mean `chain`?"), "{msg}");
}

fn with_runs(body_line: &str, extra: &str) -> String {
    format!(
        "{}[[channel]]\nname = \"base\"\nrole = \"input\"\nquantity = \"acceleration\"\nunit = \"m/s^2\"\n\
         [[channel]]\nname = \"m1\"\nrole = \"output\"\n{body_line}\nquantity = \"acceleration\"\nunit = \"m/s^2\"\nsensitivity = 0.01\n{extra}",
        chain("", "mass_kg = 1", WIRE)
    )
}

#[test]
fn channels_roles_units_and_bodies() {
    let e = parse(&with_runs("body = \"m1\"", "")).unwrap();
    assert_eq!(e.channels[1].sensitivity, 0.01);
    assert_eq!(e.channels[0].sensitivity, 1.0);
    assert_eq!(e.input_channel().unwrap().name, "base");
    let (e, msg) = err(&with_runs("body = \"m9\"", ""));
    assert!(
        matches!(e, Error::Unresolved { ref path, ref name, .. } if path == "channel[1].body" && name == "m9"),
        "{msg}"
    );
    let (e, _) = err(&with_runs("", ""));
    assert!(matches!(e, Error::MissingKey { ref path, .. } if path == "channel[1].body"));
    let (_, msg) =
        err(&with_runs("body = \"m1\"", "").replacen("unit = \"m/s^2\"", "unit = \"m/s\"", 1));
    assert!(
        msg.contains(
            "channel[0].unit: expected a unit of acceleration: m/s^2 or rad/s^2, got \"m/s\""
        ),
        "{msg}"
    );
    let torsion = with_runs("body = \"m1\"", "").replace("unit = \"m/s^2\"", "unit = \"rad/s^2\"");
    parse(&torsion).unwrap();
    let dup =
        with_runs("body = \"m1\"", "").replace("name = \"m1\"\nrole", "name = \"base\"\nrole");
    let (e, _) = err(&dup);
    assert!(matches!(e, Error::DuplicateName { ref path, .. } if path == "channel[1].name"));
    let two = with_runs("body = \"m1\"", "").replace("role = \"output\"", "role = \"input\"");
    let (e, msg) = err(&two);
    assert!(
        matches!(e, Error::InputChannelCount { found: 2, .. }),
        "{msg}"
    );
    let (_, msg) =
        err(&with_runs("body = \"m1\"", "").replace("sensitivity = 0.01", "sensitivity = 0"));
    assert!(
        msg.contains("channel[1].sensitivity: expected a positive number, got 0"),
        "{msg}"
    );
}

/// A channel's noise floor is read when given, absent otherwise, and must be positive.
#[test]
fn a_channel_may_give_its_noise_floor() {
    let text = with_runs("body = \"m1\"", "").replace("sensitivity = 0.01", "noise_asd = 2e-4");
    let e = parse(&text).unwrap();
    assert_eq!(e.channels[1].noise_asd, Some(2e-4));
    assert_eq!(e.channels[0].noise_asd, None);
    let (_, msg) = err(&text.replace("noise_asd = 2e-4", "noise_asd = -1"));
    assert!(
        msg.contains("channel[1].noise_asd: expected a positive number, got -1"),
        "{msg}"
    );
}

#[test]
fn runs_need_files_bands_and_one_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("runs")).unwrap();
    std::fs::write(dir.path().join("runs/a.csv"), "a\n1\n").unwrap();
    let origin = dir.path().join(MANIFEST_FILE);
    let run = |extra: &str| {
        with_runs(
            "body = \"m1\"",
            &format!("[[run]]\nname = \"r\"\nfile = \"runs/a.csv\"\n{extra}\n"),
        )
    };
    let load = |text: &str| Experiment::from_str(text, &origin);
    let e = load(&run(
        "kind = \"noise\"\nband_hz = [0, 100]\nsample_rate_hz = 1000",
    ))
    .unwrap();
    assert_eq!(e.runs[0].band_hz, Some([0.0, 100.0]));
    assert_eq!(e.runs[0].path, dir.path().join("runs/a.csv"));
    assert_eq!(e.read_options(&e.runs[0]).sensitivities["m1"], 0.01);
    load(&run("kind = \"free-decay\"")).unwrap();
    let e = load(&run("kind = \"noise\"")).unwrap_err();
    assert!(
        matches!(e, Error::MissingKey { ref path, .. } if path == "run[0].band_hz"),
        "{e}"
    );
    let e = load(&run("kind = \"noise\"\nband_hz = [100, 5]")).unwrap_err();
    assert!(
        e.to_string()
            .contains("run[0].band_hz: expected [lo, hi] with 0 <= lo < hi, got [100, 5]"),
        "{e}"
    );
    let e = load(&run("kind = \"noise\"\nband_hz = [-1, 5]")).unwrap_err();
    assert!(e.to_string().contains("run[0].band_hz[0]"), "{e}");
    let e = load(&run("kind = \"sweep\"\nband_hz = [1, 5]\nperiod_s = -2")).unwrap_err();
    assert!(e.to_string().contains("run[0].period_s"), "{e}");
    let missing = run("kind = \"noise\"\nband_hz = [1, 5]").replace("runs/a.csv", "runs/b.csv");
    let e = load(&missing).unwrap_err();
    let Error::RunFileMissing { path, resolved, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(path, "run[0].file");
    assert_eq!(resolved, &dir.path().join("runs/b.csv"));
    let no_input = run("kind = \"noise\"\nband_hz = [1, 5]").replacen(
        "role = \"input\"",
        "role = \"output\"\nbody = \"m1\"",
        1,
    );
    let e = load(&no_input).unwrap_err();
    assert!(
        matches!(e, Error::InputChannelCount { found: 0, .. }),
        "{e}"
    );
    let dup = format!(
        "{}[[run]]\nname = \"r\"\nfile = \"runs/a.csv\"\nkind = \"free-decay\"\n",
        run("kind = \"free-decay\"")
    );
    let e = load(&dup).unwrap_err();
    assert!(
        matches!(e, Error::DuplicateName { ref path, .. } if path == "run[1].name"),
        "{e}"
    );
}

#[test]
fn analysis_rules() {
    let a = |s: &str| format!("{}[analysis]\n{s}\n", chain("", "mass_kg = 1", WIRE));
    let (_, msg) = err(&a("segment_samples = 4"));
    assert!(
        msg.contains("analysis.segment_samples: expected an integer >= 8, got 4"),
        "{msg}"
    );
    let (_, msg) = err(&a("overlap = 1.0"));
    assert!(
        msg.contains("analysis.overlap: expected a number in [0, 1), got 1"),
        "{msg}"
    );
    let (_, msg) = err(&a("window = \"hann\"\ntukey_alpha = 0.5"));
    assert!(msg.contains("analysis.tukey_alpha"), "{msg}");
    let e = parse(&a("window = \"tukey\"")).unwrap();
    assert_eq!(
        e.analysis.spectral.window,
        Some(Window::Tukey {
            alpha: WindowKind::DEFAULT_TUKEY_ALPHA
        })
    );
    let (_, msg) = err(&a("frequency_range_hz = [10]"));
    assert!(msg.contains("analysis.frequency_range_hz"), "{msg}");
    let (_, msg) = err(&a("fit = \"perlink\""));
    assert!(msg.contains("did you mean `per-link`?"), "{msg}");
}

#[test]
fn invalid_toml_names_the_file() {
    let (e, msg) = err("schema = ");
    assert!(matches!(e, Error::Toml { .. }), "{msg}");
}

/// A model-free manifest: no `[model]`, channels without `body`; a body without a model, and a
/// command that needs the model, are errors that say so.
#[test]
fn a_manifest_without_a_model_is_model_free() {
    let channels = "[[channel]]\nname = \"f\"\nrole = \"input\"\nquantity = \"force\"\nunit = \"N\"\n\
                    [[channel]]\nname = \"a1\"\nrole = \"output\"\nquantity = \"acceleration\"\nunit = \"m/s^2\"\n";
    let e = parse(&format!("{HEAD}{channels}")).unwrap();
    assert_eq!(e.model, None);
    assert_eq!(e.channels.len(), 2);
    assert!(e.channels.iter().all(|c| c.body.is_none()));
    assert!(e.build_model().unwrap().is_none());
    let msg = e.require_model("`ident predict`").unwrap_err().to_string();
    assert!(
        msg.starts_with(ORIGIN) && msg.contains("`ident predict` needs a nominal model"),
        "{msg}"
    );
    let (_, msg) = err(&format!("{HEAD}{channels}body = \"m1\"\n"));
    assert!(
        msg.contains("channel[1].body") && msg.contains("no [model]"),
        "{msg}"
    );
}

/// `[shaker]`: one peak or breakpoints, a stroke and a test time; every malformed value is
/// refused naming its key path.
#[test]
fn the_shaker_limits_are_read_and_checked() {
    let base = with_runs("body = \"m1\"", "");
    let e = parse(&base).unwrap();
    assert_eq!(e.shaker, None);
    let e = parse(&format!(
        "{base}\n[shaker]\namplitude = 3.0\nstroke_m = 0.01\n"
    ))
    .unwrap();
    let s = e.shaker.unwrap();
    assert_eq!(s.amplitude.unwrap().over((1.0, 1e4)), Some(3.0));
    assert_eq!((s.stroke_m, s.max_test_s), (Some(0.01), None));
    let e = parse(&format!(
        "{base}\n[shaker]\namplitude = [[5, 2.0], [300.0, 10]]\nmax_test_s = 600\n"
    ))
    .unwrap();
    let s = e.shaker.unwrap();
    let a = s.amplitude.unwrap();
    assert_eq!(a.over((10.0, 100.0)), Some(2.0));
    assert_eq!(a.over((400.0, 500.0)), Some(10.0));
    assert_eq!(s.max_test_s, Some(600.0));
    for (bad, needle) in [
        (
            "amplitude = -1",
            "shaker.amplitude: expected a positive number",
        ),
        (
            "amplitude = [[5.0]]",
            "shaker.amplitude[0]: expected a pair",
        ),
        ("amplitude = [[5.0, \"x\"]]", "shaker.amplitude[0][1]"),
        (
            "amplitude = [[5.0, 2.0], [1.0, 3.0]]",
            "shaker.amplitude[1][0]",
        ),
        ("amplitude = []", "at least one"),
        ("amplitude = \"loud\"", "shaker.amplitude"),
        ("stroke_m = 0", "shaker.stroke_m"),
        ("max_test_s = -5", "shaker.max_test_s"),
        ("peak = 3", "unknown key"),
    ] {
        let (_, msg) = err(&format!("{base}\n[shaker]\n{bad}\n"));
        assert!(msg.contains(needle), "{bad}: {msg}");
    }
}
