use super::*;
use num_complex::Complex64;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rustfft::FftPlanner;
use std::f64::consts::PI;

/// Relative tolerance on the reported damping ratio.
const ZETA_REL_TOL: f64 = 0.02;

fn assert_zeta_close(got: f64, truth: f64, what: &str) {
    let rel = (got - truth).abs() / truth;
    assert!(
        rel <= ZETA_REL_TOL,
        "{what}: zeta = {got:.6}, truth {truth}, relative error {rel:.4} > {ZETA_REL_TOL}"
    );
}

/// A free decay of one mode (`f_n`, `ζ`, amplitude 1) released after `hold_s` seconds of rest,
/// with white Gaussian noise of RMS `noise` (0.01: 40 dB below the initial amplitude).
fn decay(f_n: f64, zeta: f64, fs: f64, dur_s: f64, hold_s: f64, noise: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let wn = 2.0 * PI * f_n;
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let n = ((dur_s + hold_s) * fs) as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / fs - hold_s;
            let e: f64 = StandardNormal.sample(&mut rng);
            let x = if t >= 0.0 {
                (-zeta * wn * t).exp() * (wd * t + 0.3).cos()
            } else {
                0.0
            };
            x + noise * e
        })
        .collect()
}

/// Zero-phase brick-wall band-pass by FFT: every bin outside `[lo, hi]` Hz is zeroed.
fn brickwall(x: &[f64], fs: f64, lo: f64, hi: f64) -> Vec<f64> {
    let n = x.len();
    let mut planner = FftPlanner::<f64>::new();
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut buf);
    for (k, v) in buf.iter_mut().enumerate() {
        let f = (k.min(n - k)) as f64 * fs / n as f64;
        if f < lo || f > hi {
            *v = Complex64::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|v| v.re / n as f64).collect()
}

/// Record length: eight time constants, at least 30 periods, at most ten minutes.
fn duration(f_n: f64, zeta: f64) -> f64 {
    let tau = 1.0 / (zeta * 2.0 * PI * f_n);
    (8.0 * tau).max(30.0 / f_n).min(600.0)
}

fn best(a: &DecayAnalysis) -> &DecayEstimate {
    a.best_estimate()
        .unwrap_or_else(|| panic!("no confident estimate: {:?}", a))
}

#[test]
fn single_mode_decays_from_0p1_to_200_hz() {
    let cases = [
        (0.105, 0.001, 20.0),
        (0.105, 0.01, 20.0),
        (0.105, 0.05, 20.0),
        (1.0, 0.005, 50.0),
        (15.2, 0.004, 1000.0),
        (63.6, 0.01, 2048.0),
        (200.0, 0.001, 4096.0),
        (200.0, 0.01, 4096.0),
        (200.0, 0.05, 4096.0),
    ];
    for (i, &(f, z, fs)) in cases.iter().enumerate() {
        let x = decay(f, z, fs, duration(f, z), 3.0 / f, 0.01, 7 + i as u64);
        let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
        let b = best(&a);
        assert_zeta_close(
            b.zeta,
            z,
            &format!("{f} Hz, zeta {z}, {}", b.method.as_str()),
        );
        let fd = f * (1.0 - z * z).sqrt();
        assert!((a.f_hz - fd).abs() < 1e-3 * fd, "f {} vs {fd}", a.f_hz);
        // The release (after 3 periods of rest) is skipped.
        assert!(
            a.start_sample as f64 >= 3.0 / f * fs,
            "start {}",
            a.start_sample
        );
        assert!(
            a.estimates.iter().filter(|e| e.passed).count() >= 2,
            "{a:?}"
        );
    }
}

#[test]
fn every_method_is_close_on_a_clean_decay() {
    let (f, z, fs) = (15.2, 0.004, 1000.0);
    let x = decay(f, z, fs, duration(f, z), 0.0, 0.001, 3);
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    for m in [
        Damping::LogDecrement,
        Damping::HalfAmplitude,
        Damping::HilbertEnvelope,
        Damping::DampedSine,
    ] {
        let e = a
            .estimates
            .iter()
            .find(|e| e.method == m)
            .unwrap_or_else(|| panic!("{} missing", m.as_str()));
        assert!(e.passed, "{e:?}");
        assert_zeta_close(e.zeta, z, m.as_str());
    }
    assert!(a.noise_floor.is_some());
}

#[test]
fn given_envelope_is_used() {
    let (f, z, fs) = (63.6, 0.01, 2048.0);
    let x = decay(f, z, fs, duration(f, z), 0.1, 0.01, 5);
    let env = hilbert_envelope(&x);
    let a = analyse_decay(&x, fs, Some(&env), &DecayAnalysisConfig::default()).unwrap();
    let b = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert_eq!(a, b);
    let flat = vec![1.0; x.len()];
    let c = analyse_decay(&x, fs, Some(&flat), &DecayAnalysisConfig::default()).unwrap();
    assert!(
        !c.estimates
            .iter()
            .any(|e| e.method == Damping::HilbertEnvelope && e.passed),
        "a flat envelope cannot pass: {c:?}"
    );
}

#[test]
fn two_mode_decay_separated_by_band_pass() {
    let fs = 1000.0;
    let modes = [(15.2, 0.004, 1.0), (41.0, 0.006, 0.6)];
    let dur = 25.0;
    let mut x = vec![0.0; (dur * fs) as usize];
    for &(f, z, amp) in &modes {
        let d = decay(f, z, fs, dur, 0.0, 0.0, 0);
        for (xi, di) in x.iter_mut().zip(d) {
            *xi += amp * di;
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for v in &mut x {
        let e: f64 = StandardNormal.sample(&mut rng);
        *v += 0.01 * e;
    }
    let found = dominant_modes(&x, fs, 2);
    assert_eq!(found.len(), 2, "{found:?}");
    let mut found_sorted = found.clone();
    found_sorted.sort_by(f64::total_cmp);
    for (fd, &(f, _, _)) in found_sorted.iter().zip(&modes) {
        assert!((fd - f).abs() < 0.01 * f, "dominant mode {fd} vs {f}");
    }
    let split = 0.5 * (found_sorted[0] + found_sorted[1]);
    let bands = [(5.0, split), (split, 80.0)];
    for (&(f, z, _), &(lo, hi)) in modes.iter().zip(&bands) {
        let y = brickwall(&x, fs, lo, hi);
        let a = analyse_decay(&y, fs, None, &DecayAnalysisConfig::default()).unwrap();
        let b = best(&a);
        assert_zeta_close(b.zeta, z, &format!("two-mode {f} Hz {}", b.method.as_str()));
    }
}

#[test]
fn pure_noise_gives_no_confident_damping() {
    for seed in 0..3 {
        let fs = 1000.0;
        let mut rng = ChaCha8Rng::seed_from_u64(500 + seed);
        let white: Vec<f64> = (0..10000)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let narrow = brickwall(&white, fs, 14.0, 16.0);
        for (label, x) in [("white", &white), ("narrow-band", &narrow)] {
            let a = analyse_decay(x, fs, None, &DecayAnalysisConfig::default()).unwrap();
            assert!(
                a.best.is_none(),
                "{label} noise, seed {seed}: confident {:?}",
                a.best_estimate()
            );
        }
    }
}

#[test]
fn amplitude_dependent_damping_is_visible() {
    // ζ(A) = 0.002 (1 + 2A): integrate the envelope, dA/dt = −ζ(A) ω A.
    let (f, fs) = (10.0, 500.0);
    let w = 2.0 * PI * f;
    let n = (40.0 * fs) as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut amp = 1.0;
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            let v = amp * (w * t).cos();
            amp -= 0.002 * (1.0 + 2.0 * amp) * w * amp / fs;
            let e: f64 = StandardNormal.sample(&mut rng);
            v + 0.001 * e
        })
        .collect();
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    let ad = &a.amplitude_dependence;
    assert!(ad.len() >= 4, "{ad:?}");
    for p in ad.windows(2) {
        assert!(p[0].0 > p[1].0 && p[0].1 > p[1].1, "{ad:?}");
    }
    for &(amp, z) in ad {
        let truth = 0.002 * (1.0 + 2.0 * amp);
        assert!(
            (z - truth).abs() < 0.1 * truth,
            "A = {amp}: zeta {z} vs {truth}"
        );
    }
}

#[test]
fn nasa_helpers() {
    assert!((half_amplitude_zeta(1.0) - 0.1103).abs() < 1e-4);
    // 0.11 · T · (W/L) / (π N½) with T = 2.3 s, W = 145 lb, L = 88.6 in, N½ = 5.
    let cv = nasa_viscous_constant(2.3, 145.0, 88.6, 5.0);
    assert!((cv - 0.11 * 2.3 * (145.0 / 88.6) / (PI * 5.0)).abs() < 1e-15);
    assert_eq!(Damping::HilbertEnvelope.as_str(), "hilbert-envelope");
    assert_eq!(Damping::LogDecrement.as_str(), "log-decrement");
    assert_eq!(Damping::HalfAmplitude.as_str(), "half-amplitude");
    assert_eq!(Damping::DampedSine.as_str(), "damped-sine");
}

#[test]
fn invalid_inputs_are_errors() {
    let x = vec![0.0; 100];
    assert!(matches!(
        analyse_decay(&x, 0.0, None, &DecayAnalysisConfig::default()),
        Err(DecayError::InvalidSampleRate { .. })
    ));
    assert!(matches!(
        analyse_decay(&x[..10], 100.0, None, &DecayAnalysisConfig::default()),
        Err(DecayError::TooShort { samples: 10, .. })
    ));
    let mut y = x.clone();
    y[7] = f64::NAN;
    assert!(matches!(
        analyse_decay(&y, 100.0, None, &DecayAnalysisConfig::default()),
        Err(DecayError::NonFinite { index: 7, .. })
    ));
    assert!(matches!(
        analyse_decay(&x, 100.0, Some(&x[..50]), &DecayAnalysisConfig::default()),
        Err(DecayError::EnvelopeLength { got: 50, .. })
    ));
    assert!(matches!(
        analyse_decay(&x, 100.0, None, &DecayAnalysisConfig::default()),
        Err(DecayError::NoOscillation)
    ));
}

/// Over 50 seeds the truth lies within one reported σ of the reported ζ in 55–85 % of the runs,
/// for white noise and for band-limited (coloured) noise of the same RMS.
/// About a minute in an unoptimised build; run with `cargo test -- --ignored`.
#[test]
#[ignore]
fn reported_sigma_is_calibrated() {
    let (f, z, fs) = (15.2, 0.004, 1000.0);
    for coloured in [false, true] {
        let mut inside = 0;
        let seeds = 50;
        for seed in 0..seeds {
            let clean = decay(f, z, fs, duration(f, z), 0.2, 0.0, 0);
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let mut noise: Vec<f64> = (0..clean.len())
                .map(|_| StandardNormal.sample(&mut rng))
                .collect();
            if coloured {
                noise = brickwall(&noise, fs, 10.0, 20.0);
            }
            let rms = (noise.iter().map(|v| v * v).sum::<f64>() / noise.len() as f64).sqrt();
            let x: Vec<f64> = clean
                .iter()
                .zip(&noise)
                .map(|(c, n)| c + 0.01 * n / rms)
                .collect();
            let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
            let b = best(&a);
            assert_zeta_close(b.zeta, z, "calibration run");
            if (b.zeta - z).abs() <= b.zeta_std {
                inside += 1;
            }
        }
        let frac = inside as f64 / seeds as f64;
        println!("coloured noise {coloured}: truth within 1 sigma in {frac:.2} of {seeds} runs");
        assert!(
            (0.55..=0.85).contains(&frac),
            "coloured noise {coloured}: truth within 1 sigma in {frac:.2} of the runs"
        );
    }
}

/// Accuracy survey over seeds for every single-mode case; prints the worst relative error, the
/// fraction of truths within one σ and the chosen methods.
/// Run with `cargo test -- --ignored --nocapture decay_accuracy_survey`.
#[test]
#[ignore]
fn decay_accuracy_survey() {
    let cases = [
        (0.105, 0.001, 20.0),
        (0.105, 0.01, 20.0),
        (0.105, 0.05, 20.0),
        (1.0, 0.005, 50.0),
        (15.2, 0.004, 1000.0),
        (63.6, 0.01, 2048.0),
        (200.0, 0.001, 4096.0),
        (200.0, 0.01, 4096.0),
        (200.0, 0.05, 4096.0),
    ];
    for &(f, z, fs) in &cases {
        let seeds = 50;
        let (mut worst, mut inside, mut none) = (0.0f64, 0, 0);
        let mut methods = std::collections::BTreeMap::new();
        for seed in 0..seeds {
            let x = decay(f, z, fs, duration(f, z), 3.0 / f, 0.01, 5000 + seed);
            let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
            let Some(b) = a.best_estimate() else {
                none += 1;
                continue;
            };
            worst = worst.max((b.zeta - z).abs() / z);
            if (b.zeta - z).abs() <= b.zeta_std {
                inside += 1;
            }
            *methods.entry(b.method.as_str()).or_insert(0) += 1;
        }
        println!(
            "f {f:>6} Hz zeta {z:<6}: worst rel err {worst:.4}, within 1 sigma {:.2}, no estimate {none}, methods {methods:?}",
            inside as f64 / (seeds - none).max(1) as f64
        );
    }
}
