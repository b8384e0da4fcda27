//! Violin peaks synthesised on the three-mass truth are found and attributed.

use super::*;
use crate::chain::ChainModel;
use crate::chain::LinkPrediction;
use crate::fit::synth::{Noise, TRUTH_FACTORS, TRUTH_ZETA, stitched_lines, synthesize, three_mass};
use crate::fit::{FitConfig, MeasuredMode, fit_model};
use crate::modes::damped_modes;
use crate::testutil::assert_rel_close;

/// Coupling and damping ratio of the synthetic violin modes.
const COUPLING: f64 = 0.2;
const VIOLIN_ZETA: f64 = 2e-3;
/// An extra narrow peak that no wire predicts.
const EXTRA_HZ: f64 = 250.0;

/// The measured modes a fit starts from: the damped elastic modes of `model`.
pub(crate) fn modes_of(model: &dyn Model) -> Vec<MeasuredMode> {
    damped_modes(&model.mck().unwrap())
        .unwrap()
        .iter()
        .filter(|m| m.f_hz > 0.0)
        .map(|m| MeasuredMode {
            f_hz: m.f_hz,
            zeta: Some(m.zeta),
        })
        .collect()
}

/// The truth with violin coupling on every wire plus an extra narrow peak at [`EXTRA_HZ`] on
/// every channel, measured with noise floor `floor`; returns the report and the truth's first
/// violin predictions.
fn violin_case(floor: f64, seed: u64) -> (ViolinReport, Vec<LinkPrediction>) {
    let truth: ChainModel = three_mass(TRUTH_FACTORS, TRUTH_ZETA)
        .with_predicted_violin(1, COUPLING, VIOLIN_ZETA)
        .unwrap();
    let f = stitched_lines();
    let noise = Noise {
        floor,
        ..Noise::snr40()
    };
    let mut data = synthesize(&truth, &f, noise, seed);
    for ch in &mut data.outputs {
        for (h, &fj) in ch.h.iter_mut().zip(&f) {
            *h *= 1.0 + COUPLING * shape(fj, EXTRA_HZ, VIOLIN_ZETA);
        }
    }
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let fit = fit_model(&nominal, &data, &modes_of(&truth), &FitConfig::default()).unwrap();
    let predictions = nominal.link_predictions(3).unwrap();
    let report = match_violin(
        fit.model.as_ref(),
        &data,
        &predictions,
        &ViolinConfig::default(),
    )
    .unwrap();
    (report, truth.link_predictions(1).unwrap())
}

fn check_found(report: &ViolinReport, pred: &LinkPrediction) {
    let m = report
        .matches
        .iter()
        .find(|m| m.link == pred.name)
        .unwrap_or_else(|| panic!("{} not matched: {report:#?}", pred.name));
    assert_eq!(m.order, 1);
    assert_rel_close(
        m.f_meas_hz,
        pred.violin_hz[0],
        5e-3,
        &format!("{} violin", m.link),
    );
    let z = m.zeta_meas.expect("damping estimated");
    assert_rel_close(z, VIOLIN_ZETA, 0.3, &format!("{} violin zeta", m.link));
}

fn check_extra(report: &ViolinReport) {
    assert_eq!(report.unexplained.len(), 1, "{report:#?}");
    assert_rel_close(
        report.unexplained[0].f_hz,
        EXTRA_HZ,
        5e-3,
        "unexplained peak",
    );
}

/// With a low noise floor every wire's first violin mode is visible (wire3's only on the
/// cylinder, 150 dB below the base at 750 Hz): all three are found and attributed.
#[test]
fn first_violin_modes_are_found_and_attributed() {
    let (report, first) = violin_case(1e-9, 11);
    assert_eq!(report.matches.len(), 3, "{report:#?}");
    for pred in &first {
        check_found(&report, pred);
    }
    check_extra(&report);
}

/// With the 1e-5 floor of the recovery tests wire3's violin mode is below the noise floor of
/// every channel that sees it: the other two are still found, and nothing is misattributed.
#[test]
fn violin_modes_below_the_noise_floor_are_not_invented() {
    let (report, first) = violin_case(1e-5, 13);
    assert_eq!(report.matches.len(), 2, "{report:#?}");
    check_found(&report, &first[0]);
    check_found(&report, &first[1]);
    check_extra(&report);
}

#[test]
fn clean_data_have_no_peaks() {
    let truth = three_mass(TRUTH_FACTORS, TRUTH_ZETA);
    let data = synthesize(&truth, &stitched_lines(), Noise::snr40(), 12);
    let report = match_violin(
        &truth,
        &data,
        &truth.link_predictions(2).unwrap(),
        &ViolinConfig::default(),
    )
    .unwrap();
    assert!(
        report.matches.is_empty() && report.unexplained.is_empty(),
        "{report:#?}"
    );
}

#[test]
fn local_fit_recovers_an_exact_violin_shape() {
    let f: Vec<f64> = (0..40).map(|i| 470.0 + 0.5 * i as f64).collect();
    let y: Vec<Complex64> = f
        .iter()
        .map(|&x| Complex64::new(1.01, 0.02) + Complex64::new(0.1, -0.05) * shape(x, 479.3, 2e-3))
        .collect();
    let w = vec![1.0; f.len()];
    let (fp, z) = local_fit(&f, &y, &w, 479.5, 0.5);
    assert_rel_close(fp, 479.3, 1e-6, "peak frequency");
    assert_rel_close(z.unwrap(), 2e-3, 1e-3, "peak damping");
}

#[test]
fn detection_threshold_inverts_the_f_tail() {
    // At the threshold the F(2, 2(N − 1)) survival equals the per-test probability.
    for (n, tests) in [(4usize, 10_000usize), (15, 4_200), (100, 1)] {
        let x = detection_threshold(n, tests, 1e-3);
        let d = (n - 1) as f64;
        let survival = (1.0 + x / d).powf(-d);
        assert!(
            ((survival - 1e-3 / tests as f64) / (1e-3 / tests as f64)).abs() < 1e-9,
            "N = {n}: survival {survival} at {x}"
        );
    }
    // Few averages need a far higher threshold than the known-error value −ln p.
    assert!(detection_threshold(4, 10_000, 1e-3) > 10.0 * -(1e-7f64).ln());
    // Many averages tend to −ln p.
    let x = detection_threshold(1_000_000, 1, 1e-3);
    assert!((x + 1e-3f64.ln()).abs() < 1e-3, "{x}");
    assert!(detection_threshold(1, 10, 1e-3).is_infinite());
}
