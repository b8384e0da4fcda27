//! Models built from manifests: the reference numbers of the sources, matrices as written,
//! channels mapped to dofs by name.

use super::*;
use identify::{ChannelMap, DMatrix, DVector, Input, damped_modes, undamped_modes};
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
    let built = exp.build_model().unwrap().unwrap();
    let model = built.model();
    let modes = undamped_modes(&model.mck().unwrap()).unwrap();
    assert_eq!(modes.len(), 1);
    // The [GRAIL] one-mass reference: 63.6 Hz, printed to one decimal.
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
    let map = exp.channel_maps(model).unwrap();
    assert_eq!(
        map,
        vec![ChannelMap {
            output: 0,
            dof: 0,
            order: 0,
            skew_std_s: 0.0,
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
    let built = exp.build_model().unwrap().unwrap();
    let model = built.model();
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
    // The nominal three-mass values 18.1, 67.2, 168.5 Hz (without control the first shifts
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
    let built = exp.build_model().unwrap().unwrap();
    let model = built.model();
    let mut f: Vec<f64> = undamped_modes(&model.mck().unwrap())
        .unwrap()
        .iter()
        .map(|m| m.f_hz)
        .collect();
    f.sort_by(f64::total_cmp);
    // [NASA], h = 0: 2.3675, 0.2650, 0.9666 Hz (printed to 4 decimals).
    for (got, printed) in f.iter().zip([0.2650, 0.9666, 2.3675]) {
        assert!(
            (got - printed).abs() <= 0.5e-4 * 1.001,
            "{got} vs {printed}"
        );
    }
}

#[test]
fn zero_spring_rate_seed_is_tuned_and_maps_its_dof_by_name() {
    let exp = parse(
        "[model]\nkind = \"zero-spring-rate\"\nload_weight_lb = 145\nspring_stiffness_lb_per_in = 20\n\
         member_length_in = 12\nvertical_length_in = 24\nside_offset_in = 6\ntarget_frequency_hz = 0.105\n\
         damping_ratio = 0.02\n\
         [[channel]]\nname = \"load\"\nrole = \"output\"\nbody = \"x\"\nquantity = \"displacement\"\nunit = \"m\"\n",
    );
    let built = exp.build_model().unwrap().unwrap();
    let model = built.model();
    let modes = damped_modes(&model.mck().unwrap()).unwrap();
    assert_rel_close(
        modes[0].f_hz,
        0.105 * (1.0 - 0.02f64.powi(2)).sqrt(),
        1e-9,
        "f_d",
    );
    assert_rel_close(modes[0].zeta, 0.02, 1e-9, "zeta");
    let map = exp.channel_maps(model).unwrap();
    assert_eq!(map[0].dof, 0);
    assert_eq!(model.dof_names(), vec!["x"]);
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
        let built = exp.build_model().unwrap().unwrap();
        let model = built.model();
        let mut f: Vec<f64> = undamped_modes(&model.mck().unwrap())
            .unwrap()
            .iter()
            .map(|m| m.f_hz)
            .collect();
        f.sort_by(f64::total_cmp);
        assert_eq!(
            f.len(),
            exp.model.as_ref().unwrap().dof_names().len(),
            "{case}"
        );
        assert_eq!(
            model.dof_names(),
            exp.model.as_ref().unwrap().dof_names(),
            "{case}"
        );
        for (got, printed) in f.iter().zip(want) {
            assert!(
                (got - printed).abs() <= 0.5e-4 * 1.001,
                "{case}: {got} vs {printed}"
            );
        }
    }
    // The cart pendulum with c_v = 0: the zero-g lateral mode near 0.27 Hz ([NASA]).
    let exp = parse(&format!("[model]\n{}", cases[2]));
    let f = undamped_modes(&exp.build_model().unwrap().unwrap().model().mck().unwrap()).unwrap();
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
    let built = exp.build_model().unwrap().unwrap();
    let model = built.model();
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
    let map = exp.channel_maps(model).unwrap();
    assert_eq!(
        map,
        vec![ChannelMap {
            output: 1,
            dof: 1,
            order: 0,
            skew_std_s: 0.0,
        }]
    );

    let force = parse(
        "[model]\nkind = \"mck\"\ndofs = [\"a\", \"b\"]\nmass_matrix = [[1.0, 0.0], [0.0, 1.0]]\n\
         stiffness_matrix = [[1.0, 0.0], [0.0, 1.0]]\n[model.input]\nkind = \"force\"\ndof = \"b\"\n",
    );
    assert_eq!(
        force
            .build_model()
            .unwrap()
            .unwrap()
            .model()
            .mck()
            .unwrap()
            .input,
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
    let mck = exp.build_model().unwrap().unwrap().model().mck().unwrap();
    assert_rel_close(mck.k_loss.as_ref().unwrap()[(0, 0)], 40.0, 1e-12, "η k");
    assert_eq!(mck.b[(0, 0)], 0.0);
}

#[test]
fn old_seed_dof_names_are_read_as_the_new_ones_with_a_warning() {
    let exp = parse(
        "[model]\nkind = \"cart-pendulum\"\nsuspended_weight_lb = 100\ncart_weight_lb = 2\n\
         length_in = 88.6\nk_lb_per_in = 0.756\n\
         [[channel]]\nname = \"cart\"\nrole = \"output\"\nbody = \"x_cart\"\nquantity = \"displacement\"\nunit = \"m\"\n",
    );
    assert_eq!(exp.channels[0].body.as_deref(), Some("x_1"));
    assert_eq!(exp.warnings.len(), 1);
    let w = exp.warnings[0].to_string();
    assert_eq!(exp.warnings[0].code(), "renamed-dof");
    assert!(
        w.contains("channel[0].body") && w.contains("`x_cart`") && w.contains("`x_1`"),
        "{w}"
    );
    let built = exp.build_model().unwrap().unwrap();
    assert_eq!(exp.channel_maps(built.model()).unwrap()[0].dof, 0);
}

#[test]
fn build_errors_name_the_manifest() {
    // A wire in a rotation chain has no stiffness formula: the model cannot be built, and the
    // error names the manifest and the model.
    let exp = parse(
        "[model]\nkind = \"chain\"\ndirection = \"rotation\"\n\
         [[model.body]]\nname = \"m\"\ninertia_kg_m2 = 1.0\n\
         [[model.link]]\nname = \"w\"\nelement = \"wire\"\nmaterial = \"steel\"\ndiameter_m = 0.001\nlength_m = 0.1\n",
    );
    let msg = exp.build_model().unwrap_err().to_string();
    assert!(msg.contains("experiment.toml: model: link w"), "{msg}");
    assert!(msg.contains("stiffness_n_per_m"), "{msg}");
}

#[test]
fn a_chain_takes_one_skyhook_and_known_materials() {
    let origin = Path::new("exp/experiment.toml");
    let two_hooks = format!(
        "{HEAD}[model]\nkind = \"chain\"\n[[model.body]]\nname = \"m\"\nmass_kg = 1.0\n\
         [[model.link]]\nname = \"k\"\nelement = \"spring\"\nstiffness_n_per_m = 100.0\n\
         [[model.skyhook]]\nbody = \"m\"\ngain = 1\nomega0_rad_s = 1\nomega1_rad_s = 2\nomega2_rad_s = 3\n\
         [[model.skyhook]]\nbody = \"m\"\ngain = 1\nomega0_rad_s = 1\nomega1_rad_s = 2\nomega2_rad_s = 3\n"
    );
    let msg = Experiment::from_str(&two_hooks, origin)
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("exp/experiment.toml: model.skyhook[1]: expected at most one"),
        "{msg}"
    );
    let stel = ONE_MASS.replace("material = \"steel\"", "material = \"stel\"");
    let msg = Experiment::from_str(&format!("{HEAD}{stel}"), origin)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("model.link[0].material: `stel` is not a known material"),
        "{msg}"
    );
    assert!(msg.contains("`steel`"), "{msg}");
}

/// `mass_std_kg` is the uncertainty of a given mass: parsed into the body, turned by the chain
/// into the σ of its inertia parameter; refused without `mass_kg` beside it, or when not
/// positive, naming the key.
#[test]
fn a_mass_uncertainty_is_parsed_and_needs_its_mass() {
    let exp = parse(&ONE_MASS.replace("mass_kg = 3.35\n", "mass_kg = 3.35\nmass_std_kg = 0.067\n"));
    let built = exp.build_model().unwrap().unwrap();
    let chain = built.chain().expect("a chain");
    assert_eq!(
        chain.inertia_uncertainties(),
        vec![("disk1.mass".to_string(), 0.067)]
    );
    let origin = Path::new("exp/experiment.toml");
    for text in [
        ONE_MASS.replace("mass_kg = 3.35\n", "mass_std_kg = 0.067\n"),
        ONE_MASS.replace("mass_kg = 3.35\n", "mass_kg = 3.35\nmass_std_kg = -0.1\n"),
    ] {
        let msg = Experiment::from_str(&format!("{HEAD}{text}"), origin)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("model.body[0].mass_std_kg"), "{msg}");
    }
}
