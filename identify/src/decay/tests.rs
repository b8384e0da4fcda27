use super::*;
use num_complex::Complex64;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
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
    let mut spectrum = dsp::rfft(x, n);
    for (k, v) in spectrum.iter_mut().enumerate() {
        let f = k as f64 * fs / n as f64;
        if f < lo || f > hi {
            *v = Complex64::new(0.0, 0.0);
        }
    }
    dsp::irfft(spectrum, n)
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
    let env = dsp::envelope(&x);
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
/// for white noise and for band-limited (coloured) noise of the same RMS (68 % expected; the
/// binomial spread of the fraction over 50 runs is 6.6 %). Runs in CI (a few seconds in a debug
/// build).
#[test]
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

/// Second-order Butterworth high-pass at `fc` (bilinear transform), the accelerometer roll-off of
/// the simulated sensors.
fn high_pass(x: &[f64], fs: f64, fc: f64) -> Vec<f64> {
    let k = (PI * fc / fs).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let (b0, b1, b2) = (norm, -2.0 * norm, norm);
    let (a1, a2) = (2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&v| {
            let y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, v, y1, y);
            y
        })
        .collect()
}

/// White noise alone holds no mode: with a family-wise false-alarm probability of 10⁻³ per
/// record, none of 100 records may show one (a chance of 10 % for an honest threshold; the old
/// −40 dB rule found a "mode" in every record).
#[test]
fn noise_alone_has_no_modes() {
    for seed in 0..100 {
        let mut rng = ChaCha8Rng::seed_from_u64(9000 + seed);
        let n = 2048 + 97 * seed as usize;
        let x: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let found = dominant_modes(&x, 1024.0, 3);
        assert!(found.is_empty(), "seed {seed}: noise peaks {found:?}");
    }
}

/// Decays with noise show exactly their modes over many seeds: one mode from ζ = 0.001 to 0.05
/// (the broad ζ = 0.05 peak must not split), two modes 40 dB apart, and the release seen
/// through the sensor's 5 Hz high-pass (whose heavily damped transient does not ring).
#[test]
fn decays_show_only_their_modes() {
    let fs = 1024.0;
    for seed in 0..12u64 {
        for &(f, z) in &[(53.2, 0.001), (53.2, 0.011), (53.2, 0.05), (15.1, 0.004)] {
            // At most 6 s (2 time constants at ζ = 0.001) keeps the test short.
            let dur = duration(f, z).min(6.0);
            let mut x = decay(f, z, fs, dur, 0.0, 0.001, 100 + seed);
            if seed % 2 == 1 {
                x = high_pass(&x, fs, 5.0);
            }
            let found = dominant_modes(&x, fs, 3);
            assert_eq!(found.len(), 1, "{f} Hz ζ {z} seed {seed}: {found:?}");
            assert!((found[0] - f).abs() < 0.01 * f, "{found:?}");
        }
        let clean_a = decay(15.1, 0.0037, fs, 6.0, 0.0, 0.0, 0);
        let clean_b = decay(56.0, 0.0165, fs, 6.0, 0.0, 0.0, 0);
        let mut rng = ChaCha8Rng::seed_from_u64(300 + seed);
        let x: Vec<f64> = clean_a
            .iter()
            .zip(&clean_b)
            .map(|(a, b)| {
                let e: f64 = StandardNormal.sample(&mut rng);
                a + 0.01 * b + 1e-4 * e
            })
            .collect();
        let x = high_pass(&x, fs, 5.0);
        let mut found = dominant_modes(&x, fs, 3);
        found.sort_by(f64::total_cmp);
        assert_eq!(found.len(), 2, "two modes, seed {seed}: {found:?}");
        assert!(
            (found[0] - 15.1).abs() < 0.05 && (found[1] - 56.0).abs() < 0.2,
            "{found:?}"
        );
    }
}

/// The components' fits are the decays: frequency, damping and amplitude of a clean two-mode
/// record, and the residual after subtracting both is the noise.
#[test]
fn components_are_the_fitted_decays() {
    let fs = 1024.0;
    let n = 10240;
    let a = decay(15.1, 0.0037, fs, 10.0, 0.5, 0.0, 0);
    let b = decay(56.0, 0.0165, fs, 10.0, 0.5, 0.0, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let e: f64 = StandardNormal.sample(&mut rng);
            a[i] + 0.1 * b[i] + 1e-4 * e
        })
        .collect();
    let comps = decay_components(&x, fs, &ModeSearchConfig::default());
    let ringing: Vec<&DecayComponent> = comps.iter().filter(|c| c.rings).collect();
    assert_eq!(ringing.len(), 2, "{comps:?}");
    for (c, &(f, z, amp)) in ringing
        .iter()
        .zip(&[(15.1, 0.0037, 1.0), (56.0, 0.0165, 0.1)])
    {
        let fd = f * (1.0f64 - z * z).sqrt();
        assert!((c.f_hz - fd).abs() < 1e-4 * fd, "{c:?}");
        assert_zeta_close(c.zeta, z, "component");
        assert!((c.amplitude - amp).abs() < 0.02 * amp, "{c:?}");
        assert!(c.start_sample.abs_diff(512) <= 2, "release {c:?}");
    }
    let mut r = x.clone();
    for c in &ringing {
        for (v, m) in r.iter_mut().zip(c.samples(n, fs)) {
            *v -= m;
        }
    }
    let rms = (r.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    assert!(rms < 3e-4, "residual RMS {rms}: {comps:?}");
}

/// The fitted envelope follows the true one, `e^{−ζωₙt}` of a unit decay, over the usable span:
/// within 1 % (the Hilbert envelope of a 40 dB decay scatters by about 1 % at the span's end,
/// and the fit averages thousands of samples).
#[test]
fn fitted_envelope_is_the_decay_envelope() {
    let (f, z, fs) = (15.2, 0.004, 1000.0);
    let x = decay(f, z, fs, duration(f, z), 0.5, 0.001, 11);
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert!(a.envelope_amplitude.is_some(), "{a:?}");
    let wn = 2.0 * PI * f;
    for k in (a.start_sample..a.end_sample).step_by(500) {
        let t = k as f64 / fs - 0.5;
        let truth = (-z * wn * t).exp();
        let got = a.fitted_envelope(k, fs).unwrap();
        assert!(
            (got - truth).abs() < 0.01 * truth,
            "sample {k}: {got} vs {truth}"
        );
    }
    // Noise alone: no estimate passes, so there is no envelope to draw.
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let noise: Vec<f64> = (0..4000).map(|_| StandardNormal.sample(&mut rng)).collect();
    let b = analyse_decay(&noise, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert!(
        b.best.is_none() && b.envelope_amplitude.is_none() && b.fitted_envelope(0, fs).is_none()
    );
}

fn coarse_sampling(a: &DecayAnalysis) -> Vec<&DecayWarning> {
    a.warnings
        .iter()
        .filter(|w| w.code == "coarse-sampling")
        .collect()
}

#[test]
fn coarse_sampling_is_warned_for_the_reported_mode() {
    // The three-mass third mode: 142.6 Hz at 1024 Hz sampling, 7.2 samples per period.
    let (f_n, zeta, fs) = (142.6, 0.005, 1024.0);
    let x = decay(f_n, zeta, fs, duration(f_n, zeta), 0.0, 0.01, 41);
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert!((a.f_hz - f_n).abs() < 0.1, "f = {}", a.f_hz);
    let w = coarse_sampling(&a);
    assert_eq!(w.len(), 1, "{:?}", a.warnings);
    assert!(
        w[0].message.contains("7.2 samples per period of the 142.")
            && w[0].message.contains("1024 Hz sampling"),
        "{}",
        w[0].message
    );
    // A mode with 10 samples per period is not warned about.
    let x = decay(102.4, zeta, fs, duration(102.4, zeta), 0.0, 0.01, 42);
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert!(coarse_sampling(&a).is_empty(), "{:?}", a.warnings);
}

#[test]
fn a_spurious_spectral_peak_gives_no_coarse_sampling_warning() {
    // A short decay of a 100 Hz mode (time constant 0.08 s) in a 4 s record with a steady
    // 300 Hz tone 60 dB below the initial amplitude: the Hann window of the peak search weighs
    // the decay, all near the start, at almost nothing, so the record's strongest spectral peak
    // is the tone (3.4 samples per period at 1024 Hz). The analysis reports the 100 Hz mode
    // (10.2 samples per period), and the tone is warned about nowhere.
    let (f_n, zeta, fs, dur) = (100.0, 0.02, 1024.0, 4.0);
    let tone = 1e-3;
    let x: Vec<f64> = decay(f_n, zeta, fs, dur, 0.0, 1e-4, 43)
        .iter()
        .enumerate()
        .map(|(i, v)| v + tone * (2.0 * PI * 300.0 * i as f64 / fs).sin())
        .collect();
    let peak = modes::strongest_peaks(&x, fs, 1)[0];
    assert!(
        (peak - 300.0).abs() < 1.0,
        "the strongest peak is the tone: {peak}"
    );
    let a = analyse_decay(&x, fs, None, &DecayAnalysisConfig::default()).unwrap();
    assert!((a.f_hz - f_n).abs() < 0.5, "f = {}", a.f_hz);
    assert!(coarse_sampling(&a).is_empty(), "{:?}", a.warnings);
}
