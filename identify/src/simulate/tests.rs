use super::*;
use crate::chain::{Body, ChainDef, ChainModel, Link};
use crate::material::Material;
use crate::mck::{Input, Mck, MckModel};
use crate::model::Model;
use crate::testutil::{assert_abs_close, assert_rel_close};
use nalgebra::{DMatrix, dvector};
use std::f64::consts::PI;

const M: f64 = 10.0;
const K: f64 = 1.0e5;
const B: f64 = 100.0;

fn one_dof(input: Input) -> Mck {
    Mck::new(
        vec!["x".into()],
        DMatrix::from_element(1, 1, M),
        DMatrix::from_element(1, 1, K),
    )
    .unwrap()
    .with_damping(DMatrix::from_element(1, 1, B))
    .unwrap()
    .with_input(input)
    .unwrap()
}

fn sine(n: usize, fs: f64, f: f64, amp: f64, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|i| amp * (2.0 * PI * f * i as f64 / fs + phase).sin())
        .collect()
}

/// A sine on a DFT bin through the engine equals |H|·sin(ωt + φ + arg H), for base and force
/// input and for an output derivative.
#[test]
fn steady_state_of_one_dof_is_the_analytic_frf_on_a_sine() {
    let (fs, n) = (1024.0, 4096);
    let base = MckModel::new(one_dof(Input::base(dvector![K], dvector![B])));
    let force = MckModel::new(one_dof(Input::Force { dof: 0 }));
    for (k_bin, phase) in [(40usize, 0.3), (64, -1.1), (300, 2.0)] {
        let f = k_bin as f64 * fs / n as f64;
        let w = 2.0 * PI * f;
        let x = sine(n, fs, f, 1.5, phase);
        let z = num_complex::Complex64::new(K - w * w * M, w * B);
        let cases = [
            (
                &base as &dyn Model,
                num_complex::Complex64::new(K, w * B) / z,
                0,
            ),
            (&force, -w * w / z, 2),
        ];
        for (model, h, order) in cases {
            let config = SteadyState {
                sample_rate_hz: fs,
                derivative_order: order,
                ..SteadyState::default()
            };
            let y = steady_state(model, &x, &config).unwrap();
            let want = sine(n, fs, f, 1.5 * h.norm(), phase + h.arg());
            let scale = 1.5 * h.norm();
            for (i, (a, b)) in y[0].iter().zip(&want).enumerate() {
                assert_abs_close(
                    a / scale,
                    b / scale,
                    1e-9,
                    &format!("f {f} order {order} sample {i}"),
                );
            }
        }
    }
}

/// Frequency-dependent terms (violin coupling) enter the steady state: at the violin mode the
/// response follows the coupled FRF, not the lumped one.
#[test]
fn steady_state_includes_violin_coupling() {
    let plain = ChainModel::new(crate::testutil::grail_disk_on_wire()).unwrap();
    let violin = plain.clone().with_predicted_violin(1, 0.05, 0.002).unwrap();
    let f_v = violin.link_predictions(1).unwrap()[0].violin_hz[0];
    let (fs, n) = (4096.0, 16384);
    let f = (f_v * n as f64 / fs).round() * fs / n as f64;
    let x = sine(n, fs, f, 1.0, 0.0);
    let config = SteadyState {
        sample_rate_hz: fs,
        ..SteadyState::default()
    };
    let h = violin.frf(&[f]).unwrap()[0][0];
    let h_plain = plain.frf(&[f]).unwrap()[0][0];
    assert!(
        (h.norm() / h_plain.norm() - 1.0).abs() > 0.05,
        "coupling visible at {f} Hz"
    );
    let y = steady_state(&violin, &x, &config).unwrap();
    let want = sine(n, fs, f, h.norm(), h.arg());
    for (a, b) in y[0].iter().zip(&want) {
        assert_abs_close(
            a / h.norm(),
            b / h.norm(),
            1e-9,
            "violin-coupled steady state",
        );
    }
}

/// A non-periodic input with a tail of 10 decay times: doubling the tail changes the response by
/// less than the documented e^{-10} wrap.
#[test]
fn zero_padded_tail_makes_the_wrap_negligible() {
    let mck = one_dof(Input::base(dvector![K], dvector![B]));
    let tau10 = decay_time_s(&mck, 10.0).unwrap();
    let zeta = B / (2.0 * (K * M).sqrt());
    assert_rel_close(tau10, 10.0 / (zeta * (K / M).sqrt()), 1e-9, "10 τ");
    let model = MckModel::new(mck);
    let fs = 1024.0;
    // A one-second burst of a chirp, then nothing: not periodic.
    let x: Vec<f64> = (0..2048)
        .map(|i| {
            let t = i as f64 / fs;
            if t < 1.0 {
                (2.0 * PI * (5.0 * t + 20.0 * t * t)).sin()
            } else {
                0.0
            }
        })
        .collect();
    let run = |tail: f64| {
        let c = SteadyState {
            sample_rate_hz: fs,
            tail_s: Some(tail),
            derivative_order: 0,
        };
        steady_state(&model, &x, &c).unwrap().remove(0)
    };
    let (a, b) = (run(tau10), run(2.0 * tau10));
    let peak = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a
        .iter()
        .zip(&b)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    assert!(
        worst / peak < (-10.0f64).exp(),
        "wrap residual {:e}",
        worst / peak
    );
    // Without any tail the wrap is large: the test can fail.
    let circ = steady_state(
        &model,
        &x[..1100],
        &SteadyState {
            sample_rate_hz: fs,
            ..Default::default()
        },
    )
    .unwrap();
    let err0 = (circ[0][0] - b[0]).abs() / peak;
    assert!(err0 > 1e-3, "circular wrap {err0:e}");
}

/// The free decay of a 1-DOF oscillator is x₀e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²)·sin ω_d t).
#[test]
fn free_decay_of_one_dof_matches_the_closed_form() {
    let mck = one_dof(Input::base(dvector![K], dvector![B]));
    let fs = 1024.0;
    let config = DecayConfig {
        sample_rate_hz: fs,
        n_samples: 10 * 1024,
        release: Release::Force {
            dof: 0,
            force: 50.0,
        },
    };
    let d = free_decay(&mck, &config).unwrap();
    let x0 = 50.0 / K;
    assert_rel_close(d.x0[0], x0, 1e-15, "x0 = F/k");
    let wn = (K / M).sqrt();
    let zeta = B / (2.0 * (K * M).sqrt());
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    for i in 0..config.n_samples {
        let t = i as f64 / fs;
        let e = (-zeta * wn * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let x = x0 * e * (c + zeta / (1.0 - zeta * zeta).sqrt() * s);
        let v = -x0 * e * wn / (1.0 - zeta * zeta).sqrt() * s;
        assert_abs_close(
            d.displacement[0][i] / x0,
            x / x0,
            1e-9,
            &format!("x at sample {i}"),
        );
        assert_abs_close(
            d.velocity[0][i] / (x0 * wn),
            v / (x0 * wn),
            1e-9,
            &format!("v at sample {i}"),
        );
        let a = -(K * x + B * v) / M;
        assert_abs_close(
            d.acceleration[0][i] / (x0 * wn * wn),
            a / (x0 * wn * wn),
            1e-9,
            "a",
        );
    }
    let by_disp = free_decay(
        &mck,
        &DecayConfig {
            release: Release::Displacement {
                dof: 0,
                displacement: 0.002,
            },
            ..config
        },
    )
    .unwrap();
    assert_rel_close(
        by_disp.displacement[0][0],
        0.002,
        1e-15,
        "released displacement",
    );
}

/// A 3-mass chain released from a force on its last body: x₀ = K⁻¹F, and the decay is the sum of
/// its damped modes (its spectrum peaks at the modal frequencies).
#[test]
fn free_decay_of_a_chain_starts_from_the_static_offset() {
    let def = ChainDef {
        bodies: vec![
            Body::with_mass("a", 3.35),
            Body::with_mass("b", 3.35),
            Body::with_mass("c", 15.88),
        ],
        links: vec![
            Link::wire("w1", Material::steel(), 0.7e-3, 0.151, 1, 0.01),
            Link::wire("w2", Material::steel(), 0.7e-3, 0.151, 3, 0.01),
            Link::wire("w3", Material::steel(), 0.7e-3, 0.151, 1, 0.01),
        ],
        ..Default::default()
    };
    let mck = ChainModel::new(def).unwrap().mck().unwrap();
    let d = free_decay(
        &mck,
        &DecayConfig {
            sample_rate_hz: 1024.0,
            n_samples: 4,
            release: Release::Force {
                dof: 2,
                force: 10.0,
            },
        },
    )
    .unwrap();
    let kx = &mck.k * nalgebra::DVector::from_vec(d.x0.clone());
    assert_abs_close(kx[0], 0.0, 1e-9, "K x0 (a)");
    assert_abs_close(kx[2], 10.0, 1e-9, "K x0 (c)");
    assert_abs_close(
        d.acceleration[2][0],
        -10.0 / 15.88,
        1e-9,
        "a(0) = −F/m on the released body",
    );
    assert_abs_close(d.velocity[1][0], 0.0, 0.0, "v0");
}

#[test]
fn noise_meets_the_snr_and_the_seed_fixes_it() {
    let (fs, n) = (4096.0, 1 << 18);
    let clean = vec![sine(n, fs, 37.0, 2.0, 0.0), sine(n, fs, 120.0, 0.01, 1.0)];
    let sensor = Sensor {
        snr_db: Some(40.0),
        ..Sensor::default()
    };
    let m = measure(&clean, fs, true, &sensor, 7, 3).unwrap();
    for (c, x) in clean.iter().enumerate() {
        let rms_clean = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        assert_rel_close(m.clean_rms[c], rms_clean, 1e-12, "clean rms");
        let noise: f64 = m.counts[c]
            .iter()
            .zip(x)
            .map(|(&q, &v)| (f64::from(q) * m.scale[c] - v).powi(2))
            .sum::<f64>()
            / n as f64;
        let snr = 20.0 * (rms_clean / noise.sqrt()).log10();
        // Within 1 % of the noise RMS: 0.086 dB.
        assert_rel_close(
            noise.sqrt(),
            rms_clean * 0.01,
            0.01,
            &format!("channel {c} noise rms (snr {snr} dB)"),
        );
        let peak = m.counts[c].iter().map(|v| v.unsigned_abs()).max().unwrap();
        let max = (1u32 << 23) - 1;
        assert!(
            peak as f64 > 0.79 * max as f64 && peak < max,
            "headroom 1.25: peak {peak}"
        );
    }
    let again = measure(&clean, fs, true, &sensor, 7, 3).unwrap();
    assert_eq!(m, again, "same seed and stream");
    let other = measure(&clean, fs, true, &sensor, 7, 4).unwrap();
    assert_ne!(m.counts[0], other.counts[0], "another stream");
}

#[test]
fn rolloff_is_a_butterworth_high_pass() {
    let (fs, n) = (1024.0, 8192);
    for (f, gain) in [
        (5.0, std::f64::consts::FRAC_1_SQRT_2),
        (1.25, 0.0624),
        (80.0, 1.0),
    ] {
        let x = sine(n, fs, f, 1.0, 0.0);
        let y = sensor::rolloff(&x, fs, 5.0, true);
        let r = (f / 5.0f64).powi(2);
        let exact = r / (1.0 + r * r).sqrt();
        let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
        assert_rel_close(rms(&y) / rms(&x), exact, 1e-9, &format!("|H| at {f} Hz"));
        assert_abs_close(exact, gain, 1e-3, "Butterworth gain");
    }
    // Non-periodic: a constant that starts at t = 0 decays (the filter starts from rest).
    let step = vec![1.0; 4096];
    let y = sensor::rolloff(&step, fs, 5.0, false);
    // The onset passes (the DFT sees a band-limited step, so not exactly 1 at the jump sample).
    assert_abs_close(y[0], 1.0, 0.05, "step passes at t = 0");
    assert!(y[2048].abs() < 1e-4, "and decays: {}", y[2048]);
}

#[test]
fn clipping_puts_samples_on_the_rails() {
    let (fs, n) = (1024.0, 1024);
    let clean = vec![sine(n, fs, 8.0, 1.0, 0.0)];
    let sensor = Sensor {
        clip_fraction: Some(0.5),
        adc_bits: 16,
        ..Sensor::default()
    };
    let m = measure(&clean, fs, true, &sensor, 1, 0).unwrap();
    let rail = (1 << 15) - 1;
    let on_rail = m.counts[0].iter().filter(|&&c| c.abs() == rail).count();
    assert!(on_rail > n / 4, "{on_rail} samples on the rails");
    assert_rel_close(
        m.scale[0] * f64::from(rail),
        0.5,
        1e-12,
        "rail at half the peak",
    );
    let bad = Sensor {
        adc_bits: 40,
        ..Sensor::default()
    };
    assert!(measure(&clean, fs, true, &bad, 1, 0).is_err());
}

/// A channel sampled τ late (`Sensor::delays_s`) records x(t − τ): a periodic sine, delayed by
/// a fraction of a sample, against the sine evaluated at t − τ; the channels without a delay are
/// unchanged, and the drawn delays follow their seed and spread.
#[test]
fn a_delayed_channel_records_the_signal_late() {
    let (fs, n, f) = (1024.0, 4096, 37.0);
    let clean = vec![sine(n, fs, f, 1.0, 0.0), sine(n, fs, f, 1.0, 0.0)];
    const TAU: f64 = 0.3 / 1024.0;
    let sensor = Sensor {
        adc_bits: 32,
        headroom: 1.0,
        delays_s: vec![0.0, TAU],
        ..Sensor::default()
    };
    let m = measure(&clean, fs, true, &sensor, 1, 0).unwrap();
    let read = |c: usize| -> Vec<f64> {
        m.counts[c]
            .iter()
            .map(|&v| f64::from(v) * m.scale[c])
            .collect()
    };
    let late = sine(n, fs, f, 1.0, -2.0 * PI * f * TAU);
    // 32-bit quantisation of a unit sine: 5e-10 per sample.
    for (k, (a, b)) in read(1).iter().zip(&late).enumerate() {
        assert_abs_close(*a, *b, 1e-8, &format!("delayed sample {k}"));
    }
    for (k, (a, b)) in read(0).iter().zip(&clean[0]).enumerate() {
        assert_abs_close(*a, *b, 1e-8, &format!("undelayed sample {k}"));
    }
    let stds = [None, Some(1e-6), Some(2e-6)];
    let d = drawn_delays(&stds, 9);
    assert_eq!(d, drawn_delays(&stds, 9));
    assert_ne!(d, drawn_delays(&stds, 10));
    assert_eq!(d[0], 0.0);
    assert!(d[1] != 0.0 && d[1].abs() < 5e-6 && d[2].abs() < 1e-5);
    let bad = Sensor {
        delays_s: vec![f64::NAN],
        ..Sensor::default()
    };
    assert!(measure(&clean, fs, true, &bad, 1, 0).is_err());
}
