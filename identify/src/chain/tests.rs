//! Tests of the chain model against hand-solved systems, the lumped M/B/K form, central
//! differences and the \[GRAIL\] reference numbers.

use super::*;
use crate::continuous::{LongitudinalRod, StringModel};
use crate::devices::{ShuntDamper, Skyhook};
use crate::element::{Direction, Element, circle_area, polar_moment};
use crate::mck::MckModel;
use crate::modes::damped_modes;
use crate::params::Parameterized;
use crate::testutil::{assert_abs_close, assert_rel_close};
use crate::violin::{ViolinCoupling, ViolinMode};
use num_complex::Complex64;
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
        // K tridiagonal, as docs/physics.md ("Chains under base excitation") writes it.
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
                model
                    .dynamic_system_derivative(Complex64::from(100.0), n)
                    .unwrap()
                    .is_some(),
                "{n} should be analytic"
            );
        }
        check_derivatives(&model, &f, &names);
        // Sky-hook parameters fall back to central differences, which must also agree.
        check_derivatives(&model, &f, &["skyhook.gain".to_string()]);
    }
}

/// The \[GRAIL\] one-DOF control example (docs/physics.md, "Active PD control"): m = 10 kg, k = 1e5 N/m, b = 100 N·s/m, K_c = 5e4 N/m,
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
        let exact = sky.closed_loop(g[0][j], Complex64::from(2.0 * PI * f[j]));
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
        let z = shunt.dynamic_stiffness(Complex64::from(w), r);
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
    let p = ChainModel::new(crate::testutil::grail_disk_on_wire())
        .unwrap()
        .link_predictions(2)
        .unwrap();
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

/// Every violin order up to a frequency: the orders of `link_predictions` that are not above it,
/// whatever their count (346.5 Hz apart: 11 below 4 kHz), and no more than the cap.
#[test]
fn violin_orders_up_to_a_frequency() {
    let chain = ChainModel::new(crate::testutil::grail_disk_on_wire()).unwrap();
    let many = chain.link_predictions(20).unwrap()[0].violin_hz.clone();
    for f_max in [300.0, 346.0, 1000.0, 4000.0] {
        let up = chain.link_predictions_up_to(f_max, 32).unwrap();
        let expected: Vec<f64> = many.iter().copied().filter(|&f| f <= f_max).collect();
        assert_eq!(up[0].violin_hz, expected, "up to {f_max} Hz");
        assert_eq!(up[0].internal_hz.len(), 3);
    }
    assert_eq!(
        chain.link_predictions_up_to(4000.0, 32).unwrap()[0]
            .violin_hz
            .len(),
        11
    );
    assert_eq!(
        chain.link_predictions_up_to(4000.0, 5).unwrap()[0]
            .violin_hz
            .len(),
        5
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
