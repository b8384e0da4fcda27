//! Writes the synthetic three-mass FRF data of the fit benchmark, and the start values of the
//! fit, to `DIR/fit_data.json` for `bench/fit/scipy_fit.py`.
//!
//! Usage: `cargo run --release -p identify --example write_fit_data -- DIR`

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

use identify::{FitConfig, MeasuredMode, Model, Parameterized, damped_modes, fit_model};
use serde_json::json;
use synth::{Noise, TRUTH_FACTORS, TRUTH_ZETA, stitched_lines, synthesize, three_mass};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: write_fit_data DIR")?;
    let truth = three_mass(TRUTH_FACTORS, TRUTH_ZETA);
    let f = stitched_lines();
    let data = synthesize(&truth, &f, Noise::snr40(), 1);
    let nominal = three_mass([1.0; 3], [0.01; 3]);
    let measured: Vec<MeasuredMode> = damped_modes(&truth.mck()?)?
        .iter()
        .filter(|m| m.f_hz > 0.0)
        .map(|m| MeasuredMode {
            f_hz: (m.f_hz * 10.0).round() / 10.0,
            zeta: Some(1.1 * m.zeta),
        })
        .collect();
    let fit = fit_model(&nominal, &data, &measured, &FitConfig::default())?;
    let links = ["wire1", "wires2", "wire3"];
    let k_nominal: Vec<f64> = links
        .iter()
        .map(|l| nominal.get(&format!("{l}.stiffness")))
        .collect::<Result<_, _>>()?;
    let param = |name: String| fit.param(&name).ok_or(format!("no parameter {name}"));
    let mut start_k = Vec::new();
    let mut start_zeta = Vec::new();
    let mut fit_k = Vec::new();
    let mut fit_zeta = Vec::new();
    for l in links {
        let pk = param(format!("{l}.stiffness"))?;
        let pz = param(format!("{l}.damping_ratio"))?;
        start_k.push(pk.start);
        start_zeta.push(pz.start);
        fit_k.push(pk.value);
        fit_zeta.push(pz.value);
    }
    let channels: Vec<_> = data
        .outputs
        .iter()
        .map(|c| {
            json!({
                "output_index": c.output_index,
                "re": c.h.iter().map(|v| v.re).collect::<Vec<_>>(),
                "im": c.h.iter().map(|v| v.im).collect::<Vec<_>>(),
                "rel_err": c.rel_err,
            })
        })
        .collect();
    let out = json!({
        "masses_kg": [3.35, 3.35, 15.88],
        "k_nominal_n_per_m": k_nominal,
        "zeta_nominal": [0.01, 0.01, 0.01],
        "factor_bounds": [0.2, 5.0],
        "damping_bounds": [1e-5, 0.5],
        "start_k_n_per_m": start_k,
        "start_zeta": start_zeta,
        "ident_k_n_per_m": fit_k,
        "ident_zeta": fit_zeta,
        "ident_cost": fit.cost,
        "f_hz": f,
        "channels": channels,
    });
    let path = std::path::Path::new(&dir).join("fit_data.json");
    std::fs::write(&path, serde_json::to_string(&out)?)?;
    println!("{}", path.display());
    Ok(())
}
