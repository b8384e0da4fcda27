//! Recovery tests: FRFs synthesised from a known three-mass truth are fitted back.

use super::synth::{
    Noise, TRUTH_FACTORS, TRUTH_ZETA, noise_only, stitched_lines, synthesize, synthesize_windowed,
    three_mass,
};
use super::*;
use crate::chain::ChainModel;
use crate::modes::damped_modes;
use crate::params::Parameterized;
use crate::testutil::{assert_abs_close, assert_rel_close};

const LINKS: [&str; 3] = ["wire1", "wires2", "wire3"];

fn truth() -> ChainModel {
    three_mass(TRUTH_FACTORS, TRUTH_ZETA)
}

/// The truth's damped modes as a peak picker would report them: frequency to 0.1 Hz, damping
/// 10 % high.
fn picked_modes(model: &dyn Model) -> Vec<MeasuredMode> {
    damped_modes(&model.mck().unwrap())
        .unwrap()
        .iter()
        .filter(|m| m.f_hz > 0.0)
        .map(|m| MeasuredMode {
            f_hz: (m.f_hz * 10.0).round() / 10.0,
            zeta: Some(1.1 * m.zeta),
        })
        .collect()
}

fn fitted_stiffness(r: &FitResult, link: &str) -> f64 {
    r.model.get(&format!("{link}.stiffness")).unwrap()
}

/// Checks every stiffness within ±1 % (as a factor of the truth), ζ within ±5 % relative and the
/// natural frequencies within ±0.1 %.
fn check_recovery(r: &FitResult, what: &str) {
    let t = truth();
    for (i, link) in LINKS.iter().enumerate() {
        let k_true = t.get(&format!("{link}.stiffness")).unwrap();
        assert_abs_close(
            fitted_stiffness(r, link) / k_true,
            1.0,
            0.01,
            &format!("{what}: {link} stiffness / truth"),
        );
        let z = r.model.get(&format!("{link}.damping_ratio")).unwrap();
        assert_rel_close(z, TRUTH_ZETA[i], 0.05, &format!("{what}: {link} zeta"));
    }
    let true_modes = damped_modes(&t.mck().unwrap()).unwrap();
    assert_eq!(r.modes.len(), true_modes.len());
    for (a, b) in r.modes.iter().zip(&true_modes) {
        assert_rel_close(a.f_hz, b.f_hz, 1e-3, &format!("{what}: mode frequency"));
    }
}

#[test]
fn recovers_the_three_mass_truth_from_the_physical_nominal() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 1);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let r = fit_model(&nominal, &data, &picked_modes(&t), &FitConfig::default()).unwrap();
    assert!(r.converged, "{r:?}");
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    check_recovery(&r, "nominal");
    for (i, link) in LINKS.iter().enumerate() {
        let p = r.param(&format!("{link}.stiffness")).unwrap();
        assert_abs_close(p.factor, TRUTH_FACTORS[i], 0.01, "correction factor");
        assert!(p.is_identified(), "{p:?}");
        // 1 % noise on ~6000 lines: the factor is known to better than 0.2 %.
        assert!(p.factor_std > 0.0 && p.factor_std < 2e-3, "{p:?}");
    }
    // Noise-floor lines scatter less than ε in the log, so the reduced χ² is a little below 1.
    assert!(
        (0.6..1.1).contains(&r.reduced_chi2),
        "reduced chi2 {}",
        r.reduced_chi2
    );
    assert!(r.rms_log_residual > 0.0 && r.rms_log_residual.is_finite());
    assert!(r.start.max_log_mismatch < 1e-6, "{:?}", r.start);
    assert_eq!(r.start.matches.len(), 3);
    assert!(r.is_usable());
    assert!(r.identified_value("wire1.stiffness").is_some());
}

/// The nominal model 50 % too soft, 50 % too stiff, and mixed: the same answer.
/// An impact test's FRFs are seen through the exponential window exp(−σt): the truth's FRF at
/// ω − iσ. Evaluated there, the fit recovers the structure's own stiffness and damping; read as
/// steady-state FRFs, the window's damping would be taken for the wires'.
#[test]
fn recovers_the_truth_through_an_impact_runs_exponential_window() {
    let t = truth();
    // An 8 s hit record (the 0.125 Hz lines) windowed to 1 % at its end: τ = 8 s / ln 100.
    let sigma = 100f64.ln() / 8.0;
    let data = synthesize_windowed(&t, &stitched_lines(), sigma, Noise::snr40(), 1);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let r = fit_model(&nominal, &data, &picked_modes(&t), &FitConfig::default()).unwrap();
    assert!(r.converged, "{r:?}");
    check_recovery(&r, "through the window");
    assert!(
        (0.6..1.1).contains(&r.reduced_chi2),
        "reduced chi2 {}",
        r.reduced_chi2
    );
    // The same data taken for steady-state FRFs: the window adds σ = 0.58/s to every mode's
    // ζ·ω, a damping that grows towards low frequency, which wire damping cannot give: the fit
    // misses the data and overstates the modes' damping.
    let steady = FitData {
        window_decay_per_s: Vec::new(),
        ..data
    };
    let wrong = fit_model(&nominal, &steady, &picked_modes(&t), &FitConfig::default()).unwrap();
    assert!(
        wrong.reduced_chi2 > 3.0 * r.reduced_chi2,
        "steady-state reading: reduced χ² {} against {}",
        wrong.reduced_chi2,
        r.reduced_chi2
    );
    let true_modes = damped_modes(&t.mck().unwrap()).unwrap();
    for (m, (a, b)) in wrong.modes.iter().zip(&true_modes).take(2).enumerate() {
        assert!(
            a.zeta > 1.1 * b.zeta,
            "mode {m}: ζ {} read as steady state, truth {}",
            a.zeta,
            b.zeta
        );
    }
}

#[test]
fn same_answer_from_every_start_between_half_and_one_and_a_half() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 2);
    let measured = picked_modes(&t);
    let mut answers = Vec::new();
    for start in [
        [0.5, 0.5, 0.5],
        [1.5, 1.5, 1.5],
        [0.5, 1.5, 0.5],
        [1.5, 0.5, 1.5],
        [1.5, 1.5, 0.5],
        [0.5, 0.5, 1.5],
    ] {
        // Start factors relative to the truth: nominal k = truth k · start.
        let f: Vec<f64> = (0..3).map(|i| TRUTH_FACTORS[i] * start[i]).collect();
        let nominal = three_mass([f[0], f[1], f[2]], [0.02; 3]);
        let r = fit_model(&nominal, &data, &measured, &FitConfig::default()).unwrap();
        assert!(r.converged, "start {start:?}: {r:?}");
        check_recovery(&r, &format!("start {start:?}"));
        answers.push(LINKS.map(|l| fitted_stiffness(&r, l)));
    }
    for a in &answers[1..] {
        for i in 0..3 {
            assert_rel_close(a[i], answers[0][i], 1e-6, "same optimum");
        }
    }
}

/// Without measured modes the modal start is skipped; from a mild start the FRF fit alone
/// still converges.
#[test]
fn fit_without_measured_modes_from_a_mild_start() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 3);
    let nominal = three_mass([0.75, 0.7, 0.72], [0.01; 3]);
    let r = fit_model(&nominal, &data, &[], &FitConfig::default()).unwrap();
    assert!(r.start.matches.is_empty());
    check_recovery(&r, "no modes");
}

#[test]
fn shared_correction_recovers_a_common_factor() {
    let t = three_mass([0.7; 3], TRUTH_ZETA);
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 4);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let cfg = FitConfig {
        params: FitParams::Shared,
        ..Default::default()
    };
    let r = fit_model(&nominal, &data, &picked_modes(&t), &cfg).unwrap();
    let p = r.param("stiffness.shared").unwrap();
    assert_eq!(p.targets.len(), 3);
    assert_abs_close(p.value, 0.7, 0.01, "shared factor");
    assert_eq!(r.params.len(), 4, "shared stiffness + 3 damping ratios");
    assert!(r.converged && r.warnings.is_empty(), "{r:?}");
}

#[test]
fn named_parameters_and_band_limit() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 5);
    let nominal = three_mass([0.7, 1.0, 0.69], TRUTH_ZETA);
    let cfg = FitConfig {
        params: FitParams::Named(vec!["wires2.stiffness".into()]),
        band_hz: Some((5.0, 300.0)),
        ..Default::default()
    };
    let r = fit_model(&nominal, &data, &picked_modes(&t), &cfg).unwrap();
    assert_eq!(r.params.len(), 1);
    assert_abs_close(r.params[0].factor, 0.72, 0.005, "wires2 factor");
    assert!(
        r.lines_used < 3 * 2400,
        "band limit applied: {}",
        r.lines_used
    );
}

/// Calibration of the reported 1σ over 60 seeds: the truth lies within 1σ in 60–80 % of
/// cases (68 % expected; over 360 values the binomial spread of the fraction is 2.5 %, so the band
/// is about ±3 of it). Runs in CI (a few seconds in a debug build);
/// `cargo test -p identify calibration -- --nocapture` prints the figure.
#[test]
fn one_sigma_calibration_over_seeds() {
    let t = truth();
    let f = stitched_lines();
    let measured = picked_modes(&t);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let (mut inside, mut total) = (0usize, 0usize);
    for seed in 0..60 {
        let data = synthesize(&t, &f, Noise::snr40(), 1000 + seed);
        let r = fit_model(&nominal, &data, &measured, &FitConfig::default()).unwrap();
        for (i, link) in LINKS.iter().enumerate() {
            let pk = r.param(&format!("{link}.stiffness")).unwrap();
            let pz = r.param(&format!("{link}.damping_ratio")).unwrap();
            let k_true = t.get(&format!("{link}.stiffness")).unwrap();
            inside += usize::from((pk.value - k_true).abs() <= pk.std);
            inside += usize::from((pz.value - TRUTH_ZETA[i]).abs() <= pz.std);
            total += 2;
        }
    }
    let frac = inside as f64 / total as f64;
    println!("1-sigma coverage: {inside}/{total} = {frac:.3}");
    assert!((0.6..=0.8).contains(&frac), "coverage {frac}");
}

/// 20 dB SNR: still a sensible answer, with honest (larger) uncertainties.
#[test]
fn twenty_db_snr_gives_honest_uncertainties() {
    let t = truth();
    let noise = Noise {
        rel: 0.1,
        floor: 1e-4,
        averages: 50.0,
    };
    let data = synthesize(&t, &stitched_lines(), noise, 6);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let r = fit_model(&nominal, &data, &picked_modes(&t), &FitConfig::default()).unwrap();
    for (i, link) in LINKS.iter().enumerate() {
        let p = r.param(&format!("{link}.stiffness")).unwrap();
        let k_true = t.get(&format!("{link}.stiffness")).unwrap();
        assert!(
            (p.value - k_true).abs() <= 4.0 * p.std || !p.is_identified(),
            "{link}: {p:?} vs truth {k_true}"
        );
        let z = r.param(&format!("{link}.damping_ratio")).unwrap();
        assert!(
            (z.value - TRUTH_ZETA[i]).abs() <= 4.0 * z.std || !z.is_identified(),
            "{link}: {z:?}"
        );
    }
    assert!(r.reduced_chi2 < LARGE_REDUCED_CHI2, "{r:?}");
}

/// Pure noise with coherence ~0: no panic, and nothing reported as identified.
#[test]
fn noise_only_data_identifies_nothing() {
    let f = stitched_lines();
    let data = noise_only(&f, 3, 1e-4, 50.0, 7);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let measured = [
        MeasuredMode {
            f_hz: 40.0,
            zeta: None,
        },
        MeasuredMode {
            f_hz: 250.0,
            zeta: Some(0.2),
        },
    ];
    let r = fit_model(&nominal, &data, &measured, &FitConfig::default()).unwrap();
    assert!(!r.warnings.is_empty());
    assert!(
        r.warnings.iter().any(|w| w.code() == "low-coherence"),
        "{:?}",
        r.warnings
    );
    for p in &r.params {
        assert!(r.identified_value(&p.name).is_none(), "{p:?} / {r:?}");
    }
}

#[test]
fn bound_and_coherence_warnings() {
    let t = truth();
    let mut data = synthesize(&t, &stitched_lines(), Noise::snr40(), 8);
    // Wreck the coherence around the lowest mode.
    let f0 = damped_modes(&t.mck().unwrap()).unwrap()[0].f_hz;
    for ch in &mut data.outputs {
        for (j, &f) in data.f_hz.iter().enumerate() {
            if (f - f0).abs() < 0.2 * f0 {
                ch.coherence[j] = 0.2;
            }
        }
    }
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let cfg = FitConfig {
        factor_bounds: (0.8, 1.25),
        ..Default::default()
    };
    let r = fit_model(&nominal, &data, &picked_modes(&t), &cfg).unwrap();
    let codes: Vec<&str> = r.warnings.iter().map(FitWarning::code).collect();
    assert!(codes.contains(&"fit-at-bound"), "{codes:?}");
    assert!(codes.contains(&"low-coherence"), "{codes:?}");
    assert!(codes.contains(&"large-residual"), "{codes:?}");
    let p = r.param("wire1.stiffness").unwrap();
    assert!(p.at_bound && !p.is_identified());
    assert_abs_close(p.factor, 0.8, 1e-9, "clamped at the lower bound");
    for w in &r.warnings {
        assert!(w.to_string().len() > 40, "{w}");
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let mut data = synthesize(&nominal, &[10.0, 20.0], Noise::snr40(), 9);
    data.outputs[1].rel_err.pop();
    let e = fit_model(&nominal, &data, &[], &FitConfig::default()).unwrap_err();
    assert!(matches!(e, FitError::Length { channel: 1, .. }), "{e}");
    data.outputs[1].rel_err.push(0.01);
    data.outputs[2].output_index = 7;
    let e = fit_model(&nominal, &data, &[], &FitConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            FitError::OutputIndex {
                output_index: 7,
                ..
            }
        ),
        "{e}"
    );
    data.outputs[2].output_index = 2;
    let cfg = FitConfig {
        band_hz: Some((100.0, 200.0)),
        ..Default::default()
    };
    let e = fit_model(&nominal, &data, &[], &cfg).unwrap_err();
    assert!(matches!(e, FitError::NoUsableLines { .. }), "{e}");
    let cfg = FitConfig {
        params: FitParams::Named(vec!["nope".into()]),
        ..Default::default()
    };
    assert!(fit_model(&nominal, &data, &[], &cfg).is_err());
}

/// The analytic Jacobian of the residuals equals central differences at a point away from the
/// optimum (every free parameter, every residual).
#[test]
fn jacobian_matches_central_differences() {
    let t = truth();
    let f = stitched_lines();
    let data = synthesize(&t, &f, Noise::snr40(), 3);
    let nominal = three_mass([1.0; 3], [0.02; 3]);
    let cfg = FitConfig::default();
    let free = params::select(&nominal, &cfg).unwrap();
    let mut problem = problem::Problem::new(&nominal, &data, free, &cfg).unwrap();
    let x = problem.initial_x().map(|v| v - 0.35)
        + nalgebra::DVector::from_fn(6, |i, _| 0.01 * i as f64);
    use super::lm::LeastSquares;
    let (_, j) = problem.residuals_and_jacobian(&x).unwrap();
    for k in 0..x.len() {
        let h = 1e-6;
        let mut xp = x.clone();
        xp[k] += h;
        let mut xm = x.clone();
        xm[k] -= h;
        let (rp, _) = problem.residuals_and_jacobian(&xp).unwrap();
        let (rm, _) = problem.residuals_and_jacobian(&xm).unwrap();
        let fd = (rp - rm) / (2.0 * h);
        let col = j.column(k);
        let err = (&fd - col).norm() / col.norm();
        assert!(
            err < 1e-5,
            "param {k}: analytic vs central difference {err:.2e}"
        );
    }
}

/// `r` held something known to ±σ, `plain` is the same fit without it, `up` and `down` take it
/// ¼σ off either way: every σ_sys of `r` is the optimum's shift per σ (to 3 %, the
/// linearisation), and σ² = σ_random² + σ_sys².
fn assert_systematic_is_the_shift(
    r: &FitResult,
    plain: &FitResult,
    up: &FitResult,
    down: &FitResult,
) {
    for p in &r.params {
        let (a, b) = (up.param(&p.name).unwrap(), down.param(&p.name).unwrap());
        let moved = 2.0 * (a.value - b.value).abs();
        assert_rel_close(p.std_systematic, moved, 0.03, &format!("{}: σ_sys", p.name));
        let random = plain.param(&p.name).unwrap();
        assert_eq!(random.std_systematic, 0.0);
        assert_rel_close(
            p.std,
            (random.std.powi(2) + p.std_systematic.powi(2)).sqrt(),
            1e-6,
            &format!("{}: σ² = σ_random² + σ_sys²", p.name),
        );
    }
}

/// A mass the fit holds but knows to ±2 % ([`FitConfig::consider`]): its systematic part of each
/// fitted σ is the shift of the optimum per standard deviation of the mass. Checked against the
/// shift itself: the same data fitted with the mass moved by ±¼σ move every correction and
/// damping ratio by ±¼σ_sys, to 3 % (the linearisation; at ±1σ the curvature of wire1's
/// response to disk2's mass makes it 14 %).
/// Without the consider parameter, the σ is the random part alone.
#[test]
fn the_systematic_part_is_the_optimum_shift_per_sigma_of_a_held_mass() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 3);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let mass = nominal.get("disk2.mass").unwrap();
    let std = 0.02 * mass;
    let cfg = |consider: Vec<ConsiderParam>| FitConfig {
        consider,
        ..FitConfig::default()
    };
    let held = cfg(vec![ConsiderParam::single("disk2.mass", std)]);
    let measured = picked_modes(&t);
    let r = fit_model(&nominal, &data, &measured, &held).unwrap();
    let plain = fit_model(&nominal, &data, &measured, &cfg(Vec::new())).unwrap();
    let shifted = |dm: f64| {
        let m = nominal.with_params(&[("disk2.mass", mass + dm)]).unwrap();
        fit_model(&m, &data, &measured, &cfg(Vec::new())).unwrap()
    };
    let (up, down) = (shifted(0.25 * std), shifted(-0.25 * std));
    assert_systematic_is_the_shift(&r, &plain, &up, &down);
    // An unknown name is refused.
    let bad = cfg(vec![ConsiderParam::single("disk9.mass", std)]);
    assert!(matches!(
        fit_model(&nominal, &data, &measured, &bad),
        Err(FitError::InvalidConfig { .. })
    ));
}

/// A channel whose timing is known to ±σ_τ ([`FitChannel::skew_std_s`]): the fit holds its skew
/// at zero and its systematic part of each σ is the shift of the optimum per σ_τ. Checked
/// against the shift itself: the same data with that channel delayed by ±¼σ_τ (its FRF times
/// e^{∓iωσ_τ/4}) move every correction and damping ratio by ±¼σ_sys, to 3 %.
#[test]
fn the_systematic_part_is_the_optimum_shift_per_sigma_of_a_channel_skew() {
    let t = truth();
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 3);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let measured = picked_modes(&t);
    // 20 ns on the cylinder's channel: 2.5e-4 rad at 2 kHz, against a random error of 1e-2 per
    // line.
    const SKEW_STD_S: f64 = 2e-8;
    let mut skewed = data.clone();
    skewed.outputs[2].skew_std_s = SKEW_STD_S;
    let cfg = FitConfig::default();
    let r = fit_model(&nominal, &skewed, &measured, &cfg).unwrap();
    let plain = fit_model(&nominal, &data, &measured, &cfg).unwrap();
    let delayed = |tau: f64| {
        let mut d = data.clone();
        for (h, &f) in d.outputs[2].h.iter_mut().zip(&data.f_hz) {
            *h *= Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * f * tau);
        }
        fit_model(&nominal, &d, &measured, &cfg).unwrap()
    };
    let (up, down) = (delayed(0.25 * SKEW_STD_S), delayed(-0.25 * SKEW_STD_S));
    assert_systematic_is_the_shift(&r, &plain, &up, &down);
}

/// Masses weighed to ±2 % and truly 1–3 % off, fitted the way `ident run` fits a base-driven
/// chain ([`FitConfig::gauge`]): disk2 and the cylinder freed relative to disk1, the common factor
/// placed by the three priors. The data see every mass and stiffness relative to the others, so
/// the fit leaves no residual (held at their nominal values, the same masses give a reduced χ²
/// above [`LARGE_REDUCED_CHI2`]); the placement puts the masses' mean log-factor at zero (the
/// priors' mean, equal σ), every mass and stiffness at its truth times the common factor
/// e^{−mean ln(m_true/m_nominal)} within 3σ of its random part, and the prior's spread of that
/// factor, 2 %/√3, is the systematic part of each of them; damping ratios do not move with it.
#[test]
fn masses_known_beforehand_are_fitted_relative_to_an_anchor_and_placed_by_their_priors() {
    const MASS_REL_STD: f64 = 0.02;
    const OFF: [(&str, f64); 3] = [
        ("disk1.mass", 1.01),
        ("disk2.mass", 1.03),
        ("cylinder.mass", 0.98),
    ];
    let mut t = truth();
    for (name, f) in OFF {
        let v = t.get(name).unwrap();
        t.set(name, v * f).unwrap();
    }
    let data = synthesize(&t, &stitched_lines(), Noise::snr40(), 5);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let measured = picked_modes(&t);
    let known = |name: &str| KnownParam {
        name: name.into(),
        rel_std: MASS_REL_STD,
    };
    let cfg = FitConfig {
        extra: vec!["disk2.mass".into(), "cylinder.mass".into()],
        gauge: Some(ScaleGauge {
            targets: nominal.scale_targets(),
            anchor: known("disk1.mass"),
            known: vec![known("disk2.mass"), known("cylinder.mass")],
        }),
        ..FitConfig::default()
    };
    let r = fit_model(&nominal, &data, &measured, &cfg).unwrap();
    assert!(r.is_usable(), "{:?}", r.warnings);
    let held = fit_model(&nominal, &data, &measured, &FitConfig::default()).unwrap();
    assert!(
        held.reduced_chi2 > LARGE_REDUCED_CHI2,
        "held masses: reduced χ² {}",
        held.reduced_chi2
    );
    let mean_log = OFF.iter().map(|(_, f)| f.ln()).sum::<f64>() / 3.0;
    let common = (-mean_log).exp();
    let placed_mean: f64 = OFF
        .iter()
        .map(|(name, _)| r.param(name).expect("every mass reported").factor.ln())
        .sum::<f64>()
        / 3.0;
    assert_abs_close(
        placed_mean,
        0.0,
        1e-12,
        "mean log-factor of the placed masses",
    );
    let prior = MASS_REL_STD / 3f64.sqrt();
    let along: Vec<String> = nominal.scale_targets();
    for p in &r.params {
        let truth_value = t.get(&p.targets[0]).unwrap();
        let random = (p.std.powi(2) - p.std_systematic.powi(2)).sqrt();
        if along.contains(&p.targets[0]) {
            let expected = truth_value * common;
            assert!(
                (p.value - expected).abs() <= 3.0 * random,
                "{}: {} vs {expected} ± {random}",
                p.name,
                p.value
            );
            assert_rel_close(p.std_systematic, prior * p.value, 1e-9, &p.name);
        } else {
            assert!(
                (p.value - truth_value).abs() <= 3.0 * p.std,
                "{}: {} vs {truth_value} ± {}",
                p.name,
                p.value,
                p.std
            );
            assert_eq!(p.std_systematic, 0.0, "{}", p.name);
        }
    }
    // The fitted model holds the placed values, the anchor's too.
    for p in &r.params {
        assert_rel_close(r.model.get(&p.targets[0]).unwrap(), p.value, 1e-12, &p.name);
    }
}
