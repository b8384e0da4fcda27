//! A plausible three-mass experiment (docs/physics.md, "Reference numbers: one mass on one wire"): two 3.35 kg disks and a 15.88 kg cylinder
//! on 0.7 mm steel wires, with the wires 30 % softer than designed. Every curve is synthetic:
//! the FRFs of a viscous chain under base excitation, noise at a fixed seed, a free decay.
//! Used by the crate's tests and by `examples/sample_report.rs`.
#![allow(dead_code)]

use num_complex::Complex64 as C;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::*;

pub const MASSES_KG: [f64; 3] = [3.35, 3.35, 15.88];
/// E·A/l of one 0.7 mm steel wire of 0.151 m (E = 210 GPa).
pub const K_WIRE_N_PER_M: f64 = 5.35e5;
pub const LINKS: [&str; 3] = ["wire1", "wire2", "wire3"];
pub const CHANNELS: [&str; 3] = ["disk1", "disk2", "cylinder"];
pub const CORRECTIONS: [f64; 3] = [0.70, 0.72, 0.69];
pub const ZETA: f64 = 0.01;

pub fn k_pred() -> [f64; 3] {
    [K_WIRE_N_PER_M, 3.0 * K_WIRE_N_PER_M, K_WIRE_N_PER_M]
}

pub fn k_fit() -> [f64; 3] {
    let k = k_pred();
    [
        k[0] * CORRECTIONS[0],
        k[1] * CORRECTIONS[1],
        k[2] * CORRECTIONS[2],
    ]
}

/// x_i / x_base of a chain with link stiffnesses `k` and damping ratios ζ (c = 2ζ√(k m)).
pub fn chain_frf(k: [f64; 3], zeta: f64, f_hz: f64) -> [C; 3] {
    let w = 2.0 * std::f64::consts::PI * f_hz;
    let z: Vec<C> = (0..3)
        .map(|i| C::new(k[i], w * 2.0 * zeta * (k[i] * MASSES_KG[i]).sqrt()))
        .collect();
    // Tridiagonal dynamic stiffness: D x = b, b = z0·x_base with x_base = 1.
    let diag: Vec<C> = (0..3)
        .map(|i| {
            z[i] + if i + 1 < 3 {
                z[i + 1]
            } else {
                C::new(0.0, 0.0)
            } - w * w * MASSES_KG[i]
        })
        .collect();
    let off: Vec<C> = (1..3).map(|i| -z[i]).collect();
    let mut b = [z[0], C::new(0.0, 0.0), C::new(0.0, 0.0)];
    let mut d = diag.clone();
    for i in 1..3 {
        let m = off[i - 1] / d[i - 1];
        d[i] -= m * off[i - 1];
        b[i] -= m * b[i - 1];
    }
    let mut x = [C::new(0.0, 0.0); 3];
    x[2] = b[2] / d[2];
    for i in (0..2).rev() {
        x[i] = (b[i] - off[i] * x[i + 1]) / d[i];
    }
    x
}

/// Undamped natural frequencies of the chain, Hz (sign changes of det(K − ω²M), bisected).
pub fn chain_modes(k: [f64; 3]) -> Vec<f64> {
    let det = |f: f64| {
        let w2 = (2.0 * std::f64::consts::PI * f).powi(2);
        let d = [
            k[0] + k[1] - w2 * MASSES_KG[0],
            k[1] + k[2] - w2 * MASSES_KG[1],
            k[2] - w2 * MASSES_KG[2],
        ];
        d[0] * (d[1] * d[2] - k[2] * k[2]) - k[1] * k[1] * d[2]
    };
    let mut modes = Vec::new();
    let mut f = 0.5;
    while f < 2000.0 {
        let g = f * 1.001;
        if det(f).signum() != det(g).signum() {
            let (mut a, mut b) = (f, g);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if det(a).signum() == det(m).signum() {
                    a = m
                } else {
                    b = m
                }
            }
            modes.push(0.5 * (a + b));
        }
        f = g;
    }
    modes
}

/// Violin modes in the measured data: (link, f_pred, f_meas, ζ).
pub const VIOLIN: [(&str, f64, f64, f64); 2] = [
    ("wire1", 899.6, 897.0, 0.0010),
    ("wire3", 754.4, 751.2, 0.0012),
];

pub struct Sample {
    pub data: ReportData,
    pub table: FrfTable,
}

pub fn three_mass() -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(20_260_412);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let (kp, kf) = (k_pred(), k_fit());
    let zeta_fit = [0.0101, 0.0097, 0.0104];
    let modes_pred = chain_modes(kp);
    let modes_fit = chain_modes(kf);

    // Two bands: chirp-low 5–90 Hz at 0.25 Hz, chirp-high 90–2000 Hz at 1 Hz.
    let mut f_hz: Vec<f64> = (0..340).map(|i| 5.0 + 0.25 * i as f64).collect();
    f_hz.extend((90..=2000).map(|f| f as f64));
    let band_of_line: Vec<usize> = f_hz.iter().map(|f| usize::from(*f >= 90.0)).collect();
    let averages = 40.0;
    let mut table = FrfTable::default();
    let mut channels = Vec::new();
    let mut frf_summary = Vec::new();
    for (c, name) in CHANNELS.iter().enumerate() {
        let mut m = MeasuredCurve {
            bands: vec!["chirp-low".into(), "chirp-high".into()],
            band_of_line: band_of_line.clone(),
            ..Default::default()
        };
        let (mut pred, mut fit) = (ModelCurve::default(), ModelCurve::default());
        let mut syn = ModelCurve::default();
        for (i, &f) in f_hz.iter().enumerate() {
            let hp = chain_frf(kp, ZETA, f)[c];
            let hf = chain_frf(kf, 0.0101, f)[c];
            let mut h = hf;
            for (link, _, fv, zv) in VIOLIN {
                let on = (link == "wire1" && c == 0) || (link == "wire3" && c == 2);
                if on {
                    let r = f / fv;
                    h *= C::new(1.0, 0.0) + 0.04 * r * r / C::new(1.0 - r * r, 2.0 * zv * r);
                }
            }
            // Noise floor relative to the base motion: the high band drives harder.
            let floor = if band_of_line[i] == 0 { 2e-4 } else { 2e-7 };
            let coherence = 1.0 / (1.0 + (floor / h.norm()).powi(2));
            let eps = ((1.0 - coherence) / (2.0 * coherence * averages)).sqrt();
            let noise =
                C::new(normal.sample(&mut rng), normal.sample(&mut rng)) * (eps / 2f64.sqrt());
            let hm = h * (C::new(1.0, 0.0) + noise);
            m.f_hz.push(f);
            m.re.push(hm.re);
            m.im.push(hm.im);
            m.rel_err.push(eps);
            m.coherence.push(coherence);
            pred.f_hz.push(f);
            pred.re.push(hp.re);
            pred.im.push(hp.im);
            fit.f_hz.push(f);
            fit.re.push(hf.re);
            fit.im.push(hf.im);
            // The synthesis from the true modes: the FRF without its noise.
            syn.f_hz.push(f);
            syn.re.push(h.re);
            syn.im.push(h.im);
        }
        // The synthesis error and correlation of the noisy curve against the noise-free one.
        let complex = |re: &[f64], im: &[f64]| -> Vec<num_complex::Complex64> {
            re.iter()
                .zip(im)
                .map(|(&r, &i)| num_complex::Complex64::new(r, i))
                .collect()
        };
        let (error, correlation) =
            identify::synthesis_agreement(&complex(&m.re, &m.im), &complex(&syn.re, &syn.im));
        let mut sorted = m.coherence.clone();
        sorted.sort_by(f64::total_cmp);
        frf_summary.push(ChannelFrfSummary {
            channel: name.to_string(),
            bands: m.bands.clone(),
            f_min_hz: f_hz[0],
            f_max_hz: *f_hz.last().unwrap(),
            n_lines: f_hz.len(),
            median_coherence: Some(sorted[sorted.len() / 2]),
            synthesis_error: Some(error),
            synthesis_correlation: Some(correlation),
        });
        table.curves.push(FrfCurve {
            channel: name.to_string(),
            band: "stitched".into(),
            f_hz: m.f_hz.clone(),
            re: m.re.clone(),
            im: m.im.clone(),
            coherence: m.coherence.clone(),
            rel_err: m.rel_err.clone(),
        });
        let violin_hz = VIOLIN
            .iter()
            .filter(|(l, ..)| (*l == "wire1" && c == 0) || (*l == "wire3" && c == 2))
            .map(|v| v.2)
            .collect();
        channels.push(ChannelPlot {
            channel: name.to_string(),
            measured: m,
            predicted: Some(pred),
            fitted: Some(fit),
            synthesized: Some(syn),
            modes_pred_hz: modes_pred.clone(),
            modes_fit_hz: modes_fit.clone(),
            violin_hz,
            models_through_window: false,
        });
    }

    // A free decay of the first mode on the cylinder.
    let (f1, z1, rate) = (modes_fit[0], 0.0041, 1024.0);
    let w1 = 2.0 * std::f64::consts::PI * f1;
    let t_s: Vec<f64> = (0..(30.0 * rate) as usize)
        .map(|i| i as f64 / rate)
        .collect();
    let x: Vec<f64> = t_s
        .iter()
        .map(|t| 0.8 * (-z1 * w1 * t).exp() * (w1 * t).sin() + 0.004 * normal.sample(&mut rng))
        .collect();
    let envelope_t_s: Vec<f64> = (0..=300).map(|i| i as f64 * 0.1).collect();
    let envelope = envelope_t_s
        .iter()
        .map(|t| 0.8 * (-z1 * w1 * t).exp())
        .collect();
    let zeta_vs_amplitude = (0..14)
        .map(|i| {
            let t = 1.0 + 2.0 * i as f64;
            (
                0.8 * (-z1 * w1 * t).exp(),
                z1 * (1.0 + 0.02 * (i as f64 - 7.0) / 7.0) + 4e-5 * normal.sample(&mut rng),
            )
        })
        .collect();
    let decays = vec![DecayPlot {
        run: "decay-1".into(),
        channel: "cylinder".into(),
        f_hz: Some(f1),
        t_s,
        x,
        envelope_t_s,
        envelope,
        zeta_vs_amplitude,
        estimates: vec![
            DecayEstimateRow {
                method: "log-decrement".into(),
                zeta: Some(0.00432),
                zeta_std: Some(0.0004),
                passed: true,
            },
            DecayEstimateRow {
                method: "hilbert-envelope".into(),
                zeta: Some(0.00411),
                zeta_std: Some(0.00008),
                passed: true,
            },
            DecayEstimateRow {
                method: "damped-sine".into(),
                zeta: None,
                zeta_std: None,
                passed: false,
            },
        ],
    }];

    let mut s = Summary::new("three-mass");
    let runs = [
        (
            "chirp-low",
            "periodic-chirp",
            Some([5.0, 90.0]),
            64.0,
            4096.0,
        ),
        (
            "chirp-high",
            "periodic-chirp",
            Some([80.0, 2000.0]),
            32.0,
            8192.0,
        ),
        ("decay-1", "free-decay", None, 30.0, 1024.0),
    ];
    let all_channels: Vec<String> = std::iter::once("base")
        .chain(CHANNELS)
        .map(String::from)
        .collect();
    for (name, kind, _, dur, rate) in runs {
        s.runs.push(RunSummary {
            name: name.into(),
            kind: kind.into(),
            sample_rate_hz: rate,
            n_samples: (dur * rate) as u64,
            channels: all_channels.clone(),
            input_rms: Some(0.8),
            distortion: None,
            sweep: None,
            hits: Vec::new(),
            noise: Vec::new(),
        });
    }
    s.frf = frf_summary;
    for i in 0..3 {
        let attach = 1.0 / (1.0 / kf[i] - 1.0 / kp[i]);
        s.links.push(LinkResult {
            name: LINKS[i].into(),
            k_pred_n_per_m: Some(kp[i]),
            k_fit_n_per_m: Some(kf[i]),
            correction: Some(CORRECTIONS[i]),
            correction_std: Some([0.002, 0.004, 0.003][i]),
            k_attach_n_per_m: Some(attach),
            zeta_pred: Some(ZETA),
            zeta_fit: Some(zeta_fit[i]),
            zeta_fit_std: Some(0.0003),
            ..Default::default()
        });
    }
    for (i, (fp, ff)) in modes_pred.iter().zip(&modes_fit).enumerate() {
        s.modes.push(ModeResult {
            index: i + 1,
            f_pred_hz: Some(*fp),
            zeta_pred: Some(0.004 + 0.003 * i as f64),
            f_fit_hz: Some(*ff),
            zeta_fit: Some(0.0041 + 0.003 * i as f64),
            f_fit_std_hz: Some(ff * 2e-5),
            f_meas_hz: if i < 2 {
                Some(ff * (1.0 + 0.002 * (i as f64 - 0.5)))
            } else {
                None
            },
            zeta_meas: if i < 2 {
                Some(0.0042 + 0.003 * i as f64)
            } else {
                None
            },
            measured: (i < 2).then_some(i + 1),
        });
        if i < 2 {
            let f = ff * (1.0 + 0.002 * (i as f64 - 0.5));
            s.measured_modes.push(crate::MeasuredModeResult {
                index: i + 1,
                f_hz: f,
                f_std_hz: Some(1e-4 * f),
                zeta: 0.0042 + 0.003 * i as f64,
                zeta_std: Some(2e-5),
                band: Some("chirp-low".into()),
                stable_orders: 12,
                shape: ["disk1", "disk2", "cylinder"]
                    .iter()
                    .enumerate()
                    .map(|(c, name)| crate::ShapeEntry {
                        channel: (*name).into(),
                        re: if c == 2 { 1.0 } else { 0.5 - 0.6 * i as f64 },
                        im: 0.0,
                    })
                    .collect(),
            });
        }
    }
    s.decays.push(DecayResult {
        run: "decay-1".into(),
        channel: "cylinder".into(),
        f_hz: Some(f1),
        zeta: Some(0.00411),
        zeta_std: Some(0.00008),
        method: Some("hilbert-envelope".into()),
    });
    for (link, fp, fm, z) in VIOLIN {
        s.violin.push(ViolinResult {
            link: Some(link.into()),
            order: Some(1),
            f_pred_hz: Some(fp),
            f_meas_hz: Some(fm),
            zeta_meas: Some(z),
            ..Default::default()
        });
    }
    s.violin.push(ViolinResult {
        f_meas_hz: Some(1234.0),
        ..Default::default()
    });
    s.fit = Some(FitSummary {
        converged: true,
        iterations: 14,
        cost: 1.2e3,
        rms_log_residual: 0.021,
        ..Default::default()
    });
    s.warnings = vec![
        WarningEntry {
            code: "low-coherence".into(),
            message: "cylinder: coherence below 0.8 on 412 lines above 1200 Hz; drive the high band harder or average more periods".into(),
        },
        WarningEntry {
            code: "unexplained-peak".into(),
            message: "disk2: a peak at 1234 Hz matches no mode or violin mode; check for a loose sensor or a structural resonance of the frame".into(),
        },
    ];
    let header = ExperimentHeader {
        description: "Two 3.35 kg disks and a 15.88 kg cylinder on 0.7 mm steel wires".into(),
        input_channel: "base".into(),
        runs: runs
            .iter()
            .map(|(name, kind, band, dur, rate)| RunHeader {
                name: name.to_string(),
                kind: kind.to_string(),
                band_hz: *band,
                duration_s: *dur,
                sample_rate_hz: *rate,
                channels: all_channels.clone(),
            })
            .collect(),
    };
    Sample {
        data: ReportData {
            summary: s,
            version: "ident 0.1.0".into(),
            header,
            channels,
            decays,
            stabilisation: stabilisation(&modes_fit),
            distortion: vec![distortion()],
        },
        table,
    }
}

/// A stabilisation diagram over 5–2000 Hz, orders 2–40: the modes `f_hz` appear from order 6
/// on, stable in frequency, and in damping too from order 10; a noise pole wanders per order.
fn stabilisation(f_hz: &[f64]) -> Vec<identify::StabilisationOrder> {
    (1..=20)
        .map(|k| {
            let order = 2 * k;
            let mut poles: Vec<identify::StabilisationPole> = f_hz
                .iter()
                .filter(|_| order >= 6)
                .map(|&f| identify::StabilisationPole {
                    f_hz: f * (1.0 + 0.002 / order as f64),
                    zeta: 0.01,
                    stable_f: order >= 8,
                    stable_zeta: order >= 10,
                    stable_shape: order >= 10,
                })
                .collect();
            poles.push(identify::StabilisationPole {
                f_hz: 40.0 + 37.0 * order as f64,
                zeta: 0.05,
                stable_f: false,
                stable_zeta: false,
                stable_shape: false,
            });
            poles.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
            identify::StabilisationOrder {
                order,
                band_hz: (5.0, 2000.0),
                poles,
            }
        })
        .collect()
}

/// A distortion plot of an odd multisine on 40 lines: odd lines excited at 0 dB (one in four
/// left out), the unexcited odd lines at -30 dB, the even lines at -45 dB, noise at -60 dB.
fn distortion() -> crate::DistortionPlot {
    use dsp::LineClass;
    let class: Vec<LineClass> = (1..=80)
        .map(|k| match (k % 2, (k / 2) % 4) {
            (0, _) => LineClass::Even,
            (_, 2) => LineClass::Odd,
            _ => LineClass::Excited,
        })
        .collect();
    let level_db = class
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let ripple = (i as f64 * 0.7).sin();
            match c {
                LineClass::Excited => ripple,
                LineClass::Odd | LineClass::Unexcited => -30.0 + 3.0 * ripple,
                LineClass::Even => -45.0 + 3.0 * ripple,
            }
        })
        .collect();
    crate::DistortionPlot {
        run: "msine".into(),
        channel: CHANNELS[0].into(),
        f_hz: (1..=80).map(|k| 0.25 * k as f64).collect(),
        class,
        level_db,
        noise_db: (0..80).map(|i| -60.0 + (i as f64 * 1.3).cos()).collect(),
    }
}
