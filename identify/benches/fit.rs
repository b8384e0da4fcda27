//! Benchmark of the joint three-channel FRF fit of the three-mass stack (`fit_model` with the
//! modal start, six free parameters, 6361 lines per channel: 0.125 Hz over 5–400 Hz and 0.5 Hz
//! over 400–2000 Hz), the data of `examples/write_fit_data.rs`.
//!
//! Prints one JSON line with the median wall time of `REPS` fits. Run with
//! `cargo bench -p identify --bench fit`; `bench/fit/run.sh` compares it with scipy.

#[allow(dead_code)]
mod synth {
    use identify::{
        Body, ChainDef, ChainModel, FitChannel, FitData, Link, Material, Model, Parameterized,
        window_omega,
    };
    use num_complex::Complex64;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};
    include!("../src/fit/synth.rs");
}

use std::hint::black_box;
use std::time::Instant;

use identify::{FitConfig, MeasuredMode, Model, damped_modes, fit_model};
use synth::{Noise, TRUTH_FACTORS, TRUTH_ZETA, stitched_lines, synthesize, three_mass};

const REPS: usize = 21;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let truth = three_mass(TRUTH_FACTORS, TRUTH_ZETA);
    let f = stitched_lines();
    let data = synthesize(&truth, &f, Noise::snr40(), 1);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let measured: Vec<MeasuredMode> = damped_modes(&truth.mck().expect("mck"))
        .expect("modes")
        .iter()
        .filter(|m| m.f_hz > 0.0)
        .map(|m| MeasuredMode {
            f_hz: (m.f_hz * 10.0).round() / 10.0,
            zeta: Some(1.1 * m.zeta),
        })
        .collect();
    let cfg = FitConfig::default();
    let mut times = Vec::with_capacity(REPS);
    let mut last = None;
    for _ in 0..REPS {
        let t = Instant::now();
        let r = fit_model(black_box(&nominal), black_box(&data), &measured, &cfg).expect("fit");
        times.push(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    let r = last.expect("REPS > 0");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "{{\"bench\": \"identify-fit\", \"ident_s\": {:.6}, \"reps\": {REPS}, \"lines_per_channel\": {}, \
         \"channels\": {}, \"params\": {}, \"iterations\": {}, \"converged\": {}, \"cost\": {:.6}, \
         \"cores\": {cores}}}",
        median(times),
        f.len(),
        data.outputs.len(),
        r.params.len(),
        r.iterations,
        r.converged,
        r.cost
    );
}
