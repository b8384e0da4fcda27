//! A planned band against the same band simulated and measured: the simulator's signals, the
//! sensor model's noise, `dsp`'s synchronous estimator.

use super::*;
use crate::fit::synth::three_mass;
use crate::model::Model;
use crate::quantity::{ChannelMap, Quantity};
use crate::simulate::{Sensor, SteadyState, measure, steady_state};
use dsp::ChannelNoise;

/// Noise RMS per sample of every channel of the simulated run, m/s².
const NOISE_RMS: f64 = 2e-4;
/// The error formula is first order in ε: where ε approaches 1 (the cylinder barely moves above
/// 200 Hz) the noise in |Ȳ| biases the estimator's own ε low. The comparison takes the lines
/// below this, which a fit weighs.
const FIRST_ORDER_MAX: f64 = 0.1;
/// The mean of ε²_measured/ε²_predicted over some 2000 line-channels, each a variance estimate
/// from 5 periods (8 degrees of freedom: relative spread 0.5), has a spread of about 1 %: 5 %
/// is five of them.
const MEAN_RATIO_TOL: f64 = 0.05;

fn band() -> BandDesign {
    BandDesign {
        name: "low".into(),
        band_hz: (5.0, 400.0),
        period_s: 2.0,
        periods: 6,
        sample_rate_hz: 1024.0,
        amplitude: 1.0,
        excitation: BandExcitation::Chirp(dsp::ChirpShape::Logarithmic),
    }
}

fn maps(model: &dyn Model) -> Vec<ChannelMap> {
    ["disk1", "disk2", "cylinder"]
        .iter()
        .map(|d| {
            ChannelMap::locate(
                model,
                d,
                Quantity::Acceleration,
                Some(Quantity::Acceleration),
            )
            .unwrap()
        })
        .collect()
}

/// The run `band` gives `model` through the simulator, the sensor model (white noise of
/// `noise_rms` on every channel, 24-bit ADC) and the synchronous estimator.
fn simulated_run(model: &dyn Model, band: &BandDesign, noise_rms: f64, seed: u64) -> dsp::RunFrfs {
    let chirp = dsp::PeriodicChirp {
        n_periods: band.periods,
        ..band.chirp().unwrap()
    };
    let input = dsp::generate(&dsp::BandLimitedChirp { chirp }).unwrap();
    let config = SteadyState {
        sample_rate_hz: band.sample_rate_hz,
        tail_s: None,
        derivative_order: 0,
    };
    let mut clean = vec![input.clone()];
    clean.extend(steady_state(model, &input, &config).unwrap());
    let sensor = Sensor {
        noise_rms: Some(noise_rms),
        ..Sensor::default()
    };
    let measured = measure(&clean, band.sample_rate_hz, true, &sensor, seed, 0).unwrap();
    let signals: Vec<Vec<f64>> = measured
        .counts
        .iter()
        .zip(&measured.scale)
        .map(|(c, s)| c.iter().map(|&v| v as f64 * s).collect())
        .collect();
    let outputs: Vec<String> = ["disk1", "disk2", "cylinder"].map(String::from).to_vec();
    let mut est = dsp::RunEstimator::periodic(
        Some(band.period_s),
        band.sample_rate_hz,
        dsp::AnalysisConfig::default(),
        outputs.len(),
    )
    .unwrap();
    est.push_owned(signals).unwrap();
    est.finish_run(
        band.name.clone(),
        band.band_hz,
        input.len() as u64,
        band.sample_rate_hz,
        &outputs,
    )
    .unwrap()
}

/// Over every excited line of every output (ε below [`FIRST_ORDER_MAX`]), the simulated run's own error estimate ε² and its
/// actual error |ΔH/H|²/2 (ε is the error of |H| and of the phase: half the complex one each)
/// average to the predicted ε² within [`MEAN_RATIO_TOL`]; so do the input's shares.
#[test]
fn a_simulated_band_has_the_predicted_random_errors() {
    let model = three_mass([0.7, 0.72, 0.69], [0.01, 0.012, 0.009]);
    let maps = maps(&model);
    let band = band();
    let asd = ChannelNoise::asd_of_rms(NOISE_RMS, band.sample_rate_hz);
    let noise = ChannelNoise {
        input_asd: asd,
        output_asd: vec![asd; 3],
    };
    let predicted = predicted_run(&model, &maps, &band, &noise).unwrap();
    let simulated = simulated_run(&model, &band, NOISE_RMS, 7);
    let (mut own, mut actual, mut share_p, mut share_s, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for (p, s) in predicted.frfs.iter().zip(&simulated.frfs) {
        let (pa, sa) = (p.averaged.as_ref().unwrap(), s.averaged.as_ref().unwrap());
        assert_eq!(p.f_hz.len(), s.f_hz.len(), "the same lines");
        for k in dsp::lines_within(&p.f_hz, band.band_hz) {
            let e2 = pa.rel_err[k].powi(2);
            if pa.rel_err[k] > FIRST_ORDER_MAX {
                continue;
            }
            own += sa.rel_err[k].powi(2) / e2;
            actual += ((sa.h[k] - pa.h[k]) / pa.h[k]).norm_sqr() / 2.0 / e2;
            share_p += pa.input_share[k];
            share_s += sa.input_share[k];
            n += 1;
        }
    }
    assert!(n > 1800, "{n} line-channels");
    let nf = n as f64;
    eprintln!(
        "{n} line-channels: ε²/ε²_predicted {:.4} (own estimate), {:.4} (actual error); input \
         share {:.4} vs {:.4} predicted",
        own / nf,
        actual / nf,
        share_s / nf,
        share_p / nf
    );
    for (what, ratio) in [("own estimate", own / nf), ("actual error", actual / nf)] {
        assert!(
            (ratio - 1.0).abs() < MEAN_RATIO_TOL,
            "{what}: mean ε²/ε²_predicted = {ratio}"
        );
    }
    let (qp, qs) = (share_p / nf, share_s / nf);
    assert!(
        (qs - qp).abs() < MEAN_RATIO_TOL,
        "input share {qs} vs predicted {qp}"
    );
}

/// The median of ~790 variance estimates of 8 degrees of freedom (relative spread 0.5) has a
/// relative spread of about 1.25·0.5/√790 ≈ 2 % (1 % in the ASD); 4 % in the ASD is four of them.
const NOISE_ASD_TOL: f64 = 0.04;
/// Noise RMS of the closed loop's channels, m/s²: random errors of 1–10 % per line at the
/// modes.
const LOOP_NOISE_RMS: f64 = 1e-2;
/// Planned σ within this fraction of the achieved one. A σ reported from one seed scatters
/// with its reduced χ² (a few % here: s² = max(1, χ²) over some 2000 residuals) and with the
/// noisy |H| its weights are first taken at; 10 % is three times the largest deviation seen,
/// and a third of the 30 % a planned test is to be held to.
const CLOSED_LOOP_TOL: f64 = 0.1;

/// The closed loop on one band: the identification of the predicted measurement (noise-free
/// FRFs with their expected errors) states the σ of every link's correction and damping ratio
/// within [`CLOSED_LOOP_TOL`] of the σ the identification of a simulated test of the same design
/// reports, on three seeds.
#[test]
fn the_planned_sigma_is_the_sigma_a_simulated_test_reports() {
    use crate::fit::FitParams;
    use crate::identification::identify;
    use crate::model_def::BuiltModel;
    let model = three_mass([0.7, 0.72, 0.69], [0.01, 0.012, 0.009]);
    let maps = maps(&model);
    let band = BandDesign {
        period_s: 4.0,
        ..band()
    };
    let asd = ChannelNoise::asd_of_rms(LOOP_NOISE_RMS, band.sample_rate_hz);
    let noise = ChannelNoise {
        input_asd: asd,
        output_asd: vec![asd; 3],
    };
    let outputs: Vec<String> = ["disk1", "disk2", "cylinder"].map(String::from).to_vec();
    let built = BuiltModel::Chain(model.clone());
    let planned = predicted_measurement(
        &model,
        &maps,
        outputs.clone(),
        std::slice::from_ref(&band),
        &noise,
        band.band_hz,
    )
    .unwrap();
    let planned = identify(&built, &maps, Some(&planned), &FitParams::PerLink).unwrap();
    for seed in [3, 4, 5] {
        let run = simulated_run(&model, &band, LOOP_NOISE_RMS, seed);
        let measured = dsp::Measurement::stitch(outputs.clone(), vec![run], band.band_hz).unwrap();
        let achieved = identify(&built, &maps, Some(&measured), &FitParams::PerLink).unwrap();
        for (p, a) in planned.links.iter().zip(&achieved.links) {
            for (what, ps, asd) in [
                ("correction", p.correction_std, a.correction_std),
                ("ζ", p.zeta_fit_std, a.zeta_fit_std),
            ] {
                let (ps, asd) = (ps.expect("planned σ"), asd.expect("achieved σ"));
                let ratio = ps / asd;
                eprintln!(
                    "seed {seed} {} {what}: planned σ {ps:.3e}, achieved {asd:.3e}",
                    p.name
                );
                assert!(
                    (ratio - 1.0).abs() < CLOSED_LOOP_TOL,
                    "seed {seed}, {} {what}: planned σ {ps:.3e}, achieved {asd:.3e}",
                    p.name
                );
            }
        }
    }
}

/// A design that cannot be measured is refused with the field named.
#[test]
fn a_band_design_names_what_is_wrong() {
    let model = three_mass([1.0; 3], [0.01; 3]);
    let maps = maps(&model);
    let noise = ChannelNoise {
        input_asd: 1e-5,
        output_asd: vec![1e-5; 3],
    };
    let err = |b: BandDesign, noise: &ChannelNoise| {
        predicted_run(&model, &maps, &b, noise)
            .unwrap_err()
            .to_string()
    };
    let over = BandDesign {
        band_hz: (5.0, 600.0),
        ..band()
    };
    assert!(err(over, &noise).contains("band_hz[1]"));
    let short = BandDesign {
        periods: 2,
        ..band()
    };
    assert!(err(short, &noise).contains("periods"));
    let two = ChannelNoise {
        output_asd: vec![1e-5; 2],
        ..noise.clone()
    };
    assert!(err(band(), &two).contains("output_asd"));
    let negative = ChannelNoise {
        input_asd: -1.0,
        ..noise
    };
    assert!(err(band(), &negative).contains("input_asd"));
}

/// Noise RMS of the search's channels, m/s²: loud enough that the targets below need tens of
/// periods, quiet enough that the lines near the modes keep a coherence above the fit's cut
/// (the coherence of one period does not grow with the periods averaged).
const SEARCH_NOISE_RMS: f64 = 2e-2;

/// Two bands of the three-mass chain (the first mode alone, then the other two) planned for
/// corrections to ±10⁻⁴ and damping ratios to ±0.5 %: the planned test meets every target, one
/// period fewer in any band misses one, and a simulated test of the plan reaches the planned σ
/// within [`CLOSED_LOOP_TOL`] (every link, both targets). Targets out of reach within the limits
/// are reported unmet, with the best values reached.
#[test]
fn the_planned_periods_are_the_fewest_that_reach_the_targets() {
    use crate::fit::FitParams;
    use crate::identification::identify;
    use crate::model_def::BuiltModel;
    let model = three_mass([0.7, 0.72, 0.69], [0.01, 0.012, 0.009]);
    let maps = maps(&model);
    let outputs: Vec<String> = ["disk1", "disk2", "cylinder"].map(String::from).to_vec();
    let built = BuiltModel::Chain(model.clone());
    let asd = ChannelNoise::asd_of_rms(SEARCH_NOISE_RMS, 1024.0);
    let noise = ChannelNoise {
        input_asd: asd,
        output_asd: vec![asd; 3],
    };
    let setting = PlanSetting {
        nominal: &built,
        maps: &maps,
        outputs: &outputs,
        noise: &noise,
        range_hz: (5.0, 400.0),
        params: &FitParams::PerLink,
        design_factors: &Default::default(),
        violin: None,
    };
    let bands = vec![
        BandDesign {
            name: "first".into(),
            band_hz: (5.0, 30.0),
            period_s: 8.0,
            ..band()
        },
        BandDesign {
            name: "upper".into(),
            band_hz: (30.0, 400.0),
            period_s: 2.0,
            ..band()
        },
    ];
    let targets = PlanTargets {
        correction_std: Some(1e-4),
        zeta_rel_std: Some(0.005),
        f_rel_std: None,
        violin_found: false,
    };
    let plan = plan_periods(&setting, &bands, &targets, &SearchConfig::default()).unwrap();
    for v in &plan.values {
        eprintln!(
            "{} {:?}: predicted {:.3e}, target {:.3e}",
            v.name, v.kind, v.predicted, v.target
        );
    }
    eprintln!(
        "periods {:?}, {:.0} s",
        plan.bands.iter().map(|b| b.periods).collect::<Vec<_>>(),
        plan.duration_s
    );
    assert!(plan.met && plan.values.iter().all(TargetValue::is_met));
    assert_eq!(plan.values.len(), 6, "two targets of three links");
    for b in 0..plan.bands.len() {
        if plan.bands[b].periods > 3 {
            let mut fewer = plan.bands.clone();
            fewer[b].periods -= 1;
            let v = setting.evaluate(&fewer, &targets).unwrap();
            assert!(
                !v.iter().all(TargetValue::is_met),
                "band {b} with one period fewer still meets every target"
            );
        }
    }
    let runs: Vec<dsp::RunFrfs> = plan
        .bands
        .iter()
        .enumerate()
        .map(|(i, b)| simulated_run(&model, b, SEARCH_NOISE_RMS, 20 + i as u64))
        .collect();
    let measured = dsp::Measurement::stitch(outputs.clone(), runs, (5.0, 400.0)).unwrap();
    let achieved = identify(&built, &maps, Some(&measured), &FitParams::PerLink).unwrap();
    for v in &plan.values {
        let link = achieved.links.iter().find(|l| l.name == v.name).unwrap();
        let got = match v.kind {
            TargetKind::CorrectionStd => link.correction_std.unwrap(),
            TargetKind::ZetaRelStd => link.zeta_fit_std.unwrap() / link.zeta_fit.unwrap(),
            TargetKind::FRelStd | TargetKind::ViolinFound => {
                unreachable!("no mode or violin target in this plan")
            }
        };
        eprintln!("{} {:?}: achieved {got:.3e}", v.name, v.kind);
        assert!(
            (v.predicted / got - 1.0).abs() < CLOSED_LOOP_TOL,
            "{} {:?}: planned {:.3e}, achieved {got:.3e}",
            v.name,
            v.kind,
            v.predicted
        );
    }
    // The naive test, one broadband chirp, planned for the same targets (printed beside).
    let broadband = [BandDesign {
        name: "broadband".into(),
        band_hz: (5.0, 400.0),
        period_s: 8.0,
        ..band()
    }];
    let naive = plan_periods(&setting, &broadband, &targets, &SearchConfig::default()).unwrap();
    assert!(naive.met);
    eprintln!(
        "one broadband chirp: {} periods, {:.0} s; the two bands: {:.0} s",
        naive.bands[0].periods, naive.duration_s, plan.duration_s
    );
    let tight = PlanTargets {
        correction_std: Some(1e-7),
        zeta_rel_std: None,
        f_rel_std: None,
        violin_found: false,
    };
    let limits = SearchConfig {
        max_periods: 9,
        ..SearchConfig::default()
    };
    let unmet = plan_periods(&setting, &bands, &tight, &limits).unwrap();
    assert!(!unmet.met);
    assert!(unmet.bands.iter().all(|b| b.periods <= 9));
    assert!(
        unmet.bands.iter().any(|b| b.periods == 9),
        "a band at its limit"
    );
    assert!(
        unmet
            .values
            .iter()
            .any(|v| !v.is_met() && v.predicted.is_finite())
    );
}

/// The noise a measured run shows between its periods is the sensor model's: every channel's
/// ASD within [`NOISE_ASD_TOL`] of the simulated white noise's.
#[test]
fn the_channels_noise_is_read_back_from_a_measured_run() {
    let model = three_mass([0.7, 0.72, 0.69], [0.01, 0.012, 0.009]);
    let band = band();
    let run = simulated_run(&model, &band, NOISE_RMS, 9);
    let noise = run.noise().expect("a period-locked run");
    let truth = ChannelNoise::asd_of_rms(NOISE_RMS, band.sample_rate_hz);
    assert_eq!(noise.output_asd.len(), 3);
    for (what, asd) in std::iter::once(("input", noise.input_asd))
        .chain(noise.output_asd.iter().map(|&a| ("output", a)))
    {
        assert!(
            (asd / truth - 1.0).abs() < NOISE_ASD_TOL,
            "{what}: ASD {asd:.4e} vs {truth:.4e}"
        );
    }
}

/// The test chosen on the three-mass chain (noise 10⁻³ m/s²/√Hz on every channel, 2 m/s² of
/// drive everywhere): tight targets are met by bands on the modes in a fraction of the time one
/// broadband chirp needs, and that chirp misses them in the planned time; loose ones are met by
/// the fewest periods of any band, and then the broadband chirp itself is the shortest test.
#[test]
fn bands_on_the_modes_beat_a_broadband_chirp_when_the_targets_bind() {
    use crate::fit::FitParams;
    use crate::model_def::BuiltModel;
    use crate::plan::bands::DesignConfig;
    use crate::plan::choice::{PlanInputs, plan_test};
    use crate::plan::limits::{AmplitudeLimit, ShakerLimits};
    use crate::plan::search::MIN_PERIODS;
    let model = three_mass([1.0; 3], [0.01; 3]);
    let maps = maps(&model);
    let outputs: Vec<String> = ["disk1", "disk2", "cylinder"].map(String::from).to_vec();
    let built = BuiltModel::Chain(model.clone());
    let noise = ChannelNoise {
        input_asd: 1e-3,
        output_asd: vec![1e-3; 3],
    };
    let setting = PlanSetting {
        nominal: &built,
        maps: &maps,
        outputs: &outputs,
        noise: &noise,
        range_hz: (5.0, 1000.0),
        params: &FitParams::PerLink,
        design_factors: &Default::default(),
        violin: None,
    };
    let resonances: Vec<_> = crate::modes::damped_modes(&model.mck().unwrap())
        .unwrap()
        .into_iter()
        .filter(|m| m.f_hz > 0.0)
        .enumerate()
        .map(|(i, m)| super::Resonance {
            kind: super::ResonanceKind::Mode,
            index: i + 1,
            f_hz: m.f_hz,
            zeta: m.zeta,
            uncertainty: 0.2,
        })
        .collect();
    let limits = ShakerLimits {
        amplitude: AmplitudeLimit::from_breakpoints("a", &[(0.0, 2.0)]).unwrap(),
        stroke_m: None,
        max_test_s: None,
    };
    let inputs = PlanInputs {
        resonances: &resonances,
        violin: &[],
        limits: &limits,
        input: Quantity::Acceleration,
    };
    let cfg = SearchConfig::default();
    let tight = PlanTargets {
        correction_std: Some(2e-5),
        zeta_rel_std: Some(0.002),
        f_rel_std: None,
        violin_found: false,
    };
    let plan = plan_test(&setting, &inputs, &tight, &DesignConfig::default(), &cfg).unwrap();
    assert!(plan.chosen.met && plan.naive.met);
    assert!(plan.chosen.bands.len() > 1, "{:?}", plan.chosen.bands);
    assert!(
        plan.chosen.duration_s < 0.5 * plan.naive.duration_s,
        "planned {} s, broadband {} s",
        plan.chosen.duration_s,
        plan.naive.duration_s
    );
    assert!(!plan.naive_same_time.met);
    // Every mode lies in a band, and the bands do not overlap.
    for m in &resonances {
        assert!(
            plan.chosen
                .bands
                .iter()
                .any(|b| m.f_hz > b.band_hz.0 && m.f_hz < b.band_hz.1)
        );
    }
    for w in plan.chosen.bands.windows(2) {
        assert!(w[0].band_hz.1 < w[1].band_hz.0);
    }
    let loose = PlanTargets {
        correction_std: Some(0.002),
        zeta_rel_std: Some(0.05),
        f_rel_std: None,
        violin_found: false,
    };
    let plan = plan_test(&setting, &inputs, &loose, &DesignConfig::default(), &cfg).unwrap();
    assert_eq!(plan.chosen.bands.len(), 1);
    assert_eq!(plan.chosen.bands[0].name, "broadband");
    assert_eq!(plan.chosen.bands[0].periods, MIN_PERIODS);
    assert!(plan.chosen.met);
}

/// Noise ASD of every channel in the violin tests, (m/s²)/√Hz.
const VIOLIN_NOISE_ASD: f64 = 1e-3;

/// The three-mass chain with the predicted first violin order of every wire (coupling 0.2,
/// ζ 0.002), the same chain without it, and wire1's violin mode (near 900 Hz, seen on disk1)
/// known to ±1 %.
fn violin_setting() -> (
    crate::model_def::BuiltModel,
    crate::model_def::BuiltModel,
    Vec<PlannedViolin>,
) {
    use crate::model_def::BuiltModel;
    let plain = three_mass([1.0; 3], [0.01; 3]);
    let structure = plain.clone().with_predicted_violin(1, 0.2, 0.002).unwrap();
    let structure = BuiltModel::Chain(structure);
    let modes = super::violin::violin_modes(&structure, (5.0, 2000.0), |_, _| 0.01);
    assert_eq!(modes.len(), 3, "one order per wire: {modes:?}");
    (structure, BuiltModel::Chain(plain), modes)
}

/// A band around wire1's violin mode: the more periods it averages, the less likely the search
/// misses the mode; from few periods it is missed, from many found; a band that does not hold
/// the mode's whole uncertain frequency never finds it.
#[test]
fn a_violin_mode_is_missed_less_the_more_periods_its_band_averages() {
    let (structure, plain, modes) = violin_setting();
    let v = modes.iter().find(|v| v.link == "wire1").unwrap();
    let maps = maps(structure.model());
    let check = ViolinCheck {
        structure: &structure,
        plain: &plain,
        modes: &modes,
    };
    let noise = ChannelNoise {
        input_asd: VIOLIN_NOISE_ASD,
        output_asd: vec![VIOLIN_NOISE_ASD; 3],
    };
    let around = |periods: usize, reach: f64| BandDesign {
        name: "violin".into(),
        band_hz: (v.f_hz * (1.0 - reach), v.f_hz * (1.0 + reach)),
        period_s: 1.0,
        periods,
        sample_rate_hz: 4096.0,
        amplitude: 10.0,
        excitation: BandExcitation::Chirp(dsp::ChirpShape::Linear),
    };
    let range = (5.0, 2000.0);
    let miss = |band: &BandDesign| {
        let run = predicted_run(structure.model(), &maps, band, &noise).unwrap();
        check
            .miss_probability(&maps, std::slice::from_ref(&run), range, v)
            .unwrap()
    };
    let periods = [3, 5, 9, 17, 33, 65, 129, 257];
    let p: Vec<f64> = periods.iter().map(|&n| miss(&around(n, 0.06))).collect();
    eprintln!("miss probability at {periods:?} periods: {p:?}");
    // Below five periods averaged the errors are pooled over lines (more degrees of freedom
    // than five to eight periods of one line give): monotone from nine periods on, and missed
    // almost surely before.
    assert!(p[2..].windows(2).all(|w| w[1] <= w[0]), "{p:?}");
    assert!(p[..3].iter().all(|&x| x > 0.99), "{p:?}");
    assert!(p[periods.len() - 1] < 0.01, "{p:?}");
    assert_eq!(
        miss(&around(257, 0.005)),
        1.0,
        "a band narrower than the uncertainty"
    );
}

/// With the `violin_found` target the band holding the violin mode gets the fewest periods
/// that find it (one fewer misses it); under a time limit too short for that, the mode is
/// stated unreachable with the best value its band reaches, the test is unmet and the band
/// takes no time for it.
#[test]
fn a_violin_band_gets_the_fewest_periods_that_find_its_mode() {
    use crate::fit::FitParams;
    let (structure, plain, modes) = violin_setting();
    let wire1: Vec<PlannedViolin> = modes.into_iter().filter(|v| v.link == "wire1").collect();
    let v = &wire1[0];
    let maps = maps(structure.model());
    let outputs: Vec<String> = ["disk1", "disk2", "cylinder"].map(String::from).to_vec();
    let noise = ChannelNoise {
        input_asd: VIOLIN_NOISE_ASD,
        output_asd: vec![VIOLIN_NOISE_ASD; 3],
    };
    let setting = PlanSetting {
        nominal: &structure,
        maps: &maps,
        outputs: &outputs,
        noise: &noise,
        range_hz: (5.0, 2000.0),
        params: &FitParams::PerLink,
        design_factors: &Default::default(),
        violin: Some(ViolinCheck {
            structure: &structure,
            plain: &plain,
            modes: &wire1,
        }),
    };
    let bands = vec![
        BandDesign {
            name: "modes".into(),
            band_hz: (5.0, 400.0),
            period_s: 2.0,
            ..band()
        },
        BandDesign {
            name: "violin".into(),
            band_hz: (v.f_hz * 0.94, v.f_hz * 1.06),
            period_s: 1.0,
            periods: 3,
            sample_rate_hz: 4096.0,
            amplitude: 10.0,
            excitation: BandExcitation::Chirp(dsp::ChirpShape::Linear),
        },
    ];
    let targets = PlanTargets {
        violin_found: true,
        ..PlanTargets::default()
    };
    let plan = plan_periods(&setting, &bands, &targets, &SearchConfig::default()).unwrap();
    let found = |p: &PlannedTest| {
        p.values
            .iter()
            .find(|t| t.kind == TargetKind::ViolinFound)
            .unwrap()
            .clone()
    };
    let value = found(&plan);
    eprintln!(
        "periods {:?}: miss probability {:.3}",
        plan.bands.iter().map(|b| b.periods).collect::<Vec<_>>(),
        value.predicted
    );
    assert!(plan.met && value.is_met() && value.best_reachable.is_none());
    assert_eq!(
        plan.bands[0].periods,
        super::search::MIN_PERIODS,
        "the modes' band holds no violin mode"
    );
    let n = plan.bands[1].periods;
    assert!(
        n > super::search::MIN_PERIODS,
        "the violin band needs more than the fewest periods"
    );
    let mut fewer = plan.bands.clone();
    fewer[1].periods = n - 1;
    let v_fewer = setting.evaluate(&fewer, &targets).unwrap();
    assert!(
        !v_fewer.iter().all(TargetValue::is_met),
        "{n} − 1 periods still find it"
    );
    // A time limit the violin band cannot find its mode within.
    let short = SearchConfig {
        max_duration_s: 0.5 * (n as f64),
        ..SearchConfig::default()
    };
    let unmet = plan_periods(&setting, &bands, &targets, &short).unwrap();
    let value = found(&unmet);
    assert!(!unmet.met && !value.is_met());
    let best = value
        .best_reachable
        .expect("the best within the limits is stated");
    assert!(
        best > 1.0 - DETECTION_PROBABILITY && best < 1.0,
        "best {best}"
    );
    assert_eq!(
        unmet.bands[1].periods,
        super::search::MIN_PERIODS,
        "an unreachable mode takes no time"
    );
}
