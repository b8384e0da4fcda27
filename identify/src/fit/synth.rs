// Synthetic measured FRFs of the [GRAIL] ch. 4 three-mass stack, shared by the fit tests, the
// `write_fit_data` example and the `fit` bench through `include!`. The including module imports
// ChainDef, ChainModel, Body, Link, Material, Model, FitData, FitChannel, Complex64, ChaCha8Rng,
// SeedableRng, Distribution and StandardNormal.

/// The stack: disk1 3.35 kg, disk2 3.35 kg, cylinder 15.88 kg on wire1 (1 wire), wires2
/// (3 wires), wire3 (1 wire), all 0.7 mm steel, 0.151 m; link stiffness = factor·EA/l.
pub fn three_mass(factors: [f64; 3], zeta: [f64; 3]) -> ChainModel {
    let steel = Material::steel();
    let def = ChainDef {
        bodies: vec![
            Body::with_mass("disk1", 3.35),
            Body::with_mass("disk2", 3.35),
            Body::with_mass("cylinder", 15.88),
        ],
        links: vec![
            Link::wire("wire1", steel.clone(), 0.7e-3, 0.151, 1, zeta[0]),
            Link::wire("wires2", steel.clone(), 0.7e-3, 0.151, 3, zeta[1]),
            Link::wire("wire3", steel, 0.7e-3, 0.151, 1, zeta[2]),
        ],
        ..Default::default()
    };
    let mut chain = ChainModel::new(def).expect("valid stack");
    for (name, f) in ["wire1", "wires2", "wire3"].iter().zip(factors) {
        let key = format!("{name}.stiffness");
        let k = chain.get(&key).expect("link exists");
        chain.set(&key, k * f).expect("link exists");
    }
    chain
}

/// The truth of the recovery tests: factors 0.70, 0.72, 0.69 and ζ 0.010, 0.012, 0.009.
pub const TRUTH_FACTORS: [f64; 3] = [0.70, 0.72, 0.69];
/// Truth damping ratios.
pub const TRUTH_ZETA: [f64; 3] = [0.010, 0.012, 0.009];

/// Lines of the stitched FRF: 0.125 Hz over 5–400 Hz, then 0.5 Hz up to 2000 Hz.
pub fn stitched_lines() -> Vec<f64> {
    let mut f: Vec<f64> = (0..=3160).map(|i| 5.0 + 0.125 * i as f64).collect();
    f.extend((1..=3200).map(|i| 400.0 + 0.5 * i as f64));
    f
}

/// Noise of the synthetic measurement: relative σ `rel` on every line plus an absolute floor
/// `floor`·|H_ref| (|H_ref| = 1, the static transmissibility), so ε = √(rel² + (floor/|H|)²);
/// coherence from ε = √(1 − γ²)/(γ√(2 n_d)), i.e. γ² = 1/(1 + 2 n_d ε²).
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    /// Relative σ on resonant lines (0.01 for 40 dB SNR).
    pub rel: f64,
    /// Noise floor relative to |H_ref| = 1.
    pub floor: f64,
    /// Number of averages n_d.
    pub averages: f64,
}

impl Noise {
    /// 40 dB SNR: 1 % relative error, floor 1e-5.
    pub fn snr40() -> Self {
        Self {
            rel: 0.01,
            floor: 1e-5,
            averages: 50.0,
        }
    }
}

/// Measured FRFs of every output of `truth`: H_meas = H·(1 + ε(n₁ + i n₂)), n ~ N(0, 1).
pub fn synthesize(truth: &dyn Model, f: &[f64], noise: Noise, seed: u64) -> FitData {
    synthesize_windowed(truth, f, 0.0, noise, seed)
}

/// [`synthesize`] as measured through an exponential window of decay rate `sigma` (1/s): the
/// truth's FRF at ω − iσ (an impact run's view of it, `crate::model`).
pub fn synthesize_windowed(
    truth: &dyn Model,
    f: &[f64],
    sigma: f64,
    noise: Noise,
    seed: u64,
) -> FitData {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let omega: Vec<Complex64> = f.iter().map(|&f| window_omega(f, sigma)).collect();
    let h = truth.frf_at(&omega).expect("truth FRF");
    let outputs = h
        .iter()
        .enumerate()
        .map(|(o, ho)| {
            let mut ch = FitChannel {
                output_index: o,
                ..Default::default()
            };
            for &v in ho {
                let eps = (noise.rel.powi(2) + (noise.floor / v.norm()).powi(2)).sqrt();
                let n1: f64 = StandardNormal.sample(&mut rng);
                let n2: f64 = StandardNormal.sample(&mut rng);
                ch.h.push(v * Complex64::new(1.0 + eps * n1, eps * n2));
                ch.rel_err.push(eps);
                ch.coherence
                    .push(1.0 / (1.0 + 2.0 * noise.averages * eps * eps));
            }
            ch
        })
        .collect();
    FitData {
        f_hz: f.to_vec(),
        window_decay_per_s: if sigma == 0.0 {
            Vec::new()
        } else {
            vec![sigma; f.len()]
        },
        outputs,
    }
}

/// Pure noise on `channels` channels: |H| ~ `floor`, coherence uniform in [0, 0.05] and the
/// random error that coherence implies with `averages` averages.
pub fn noise_only(f: &[f64], channels: usize, floor: f64, averages: f64, seed: u64) -> FitData {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let outputs = (0..channels)
        .map(|o| {
            let mut ch = FitChannel {
                output_index: o,
                ..Default::default()
            };
            for _ in f {
                let n1: f64 = StandardNormal.sample(&mut rng);
                let n2: f64 = StandardNormal.sample(&mut rng);
                let u: f64 = StandardNormal.sample(&mut rng);
                let g2 = 0.05 * (0.5 + 0.5 * (u / 3.0).tanh()).clamp(1e-4, 1.0);
                ch.h.push(Complex64::new(floor * n1, floor * n2));
                ch.coherence.push(g2);
                ch.rel_err.push(((1.0 - g2) / (g2 * 2.0 * averages)).sqrt());
            }
            ch
        })
        .collect();
    FitData {
        f_hz: f.to_vec(),
        outputs,
        ..Default::default()
    }
}
