//! Writes the FRF benchmark experiment: the spectral benchmark's data (one input, three outputs,
//! 10 min at 10 kHz, from `dsp/benches/common`) as an MCAP recording (f64le, zstd chunks) with an
//! `experiment.toml` holding one noise run analysed with 8192-sample Hann segments at 50 % overlap.
//!
//! ```sh
//! cargo run --release --example write_bench_recording -- DIR [REPEAT]
//! ```
//! `REPEAT` (default 1) writes the record that many times over (continuing the same generator),
//! to show that the memory of `ident frf` does not grow with the record length.

#[path = "../dsp/benches/common/mod.rs"]
#[allow(dead_code)]
mod common;

use std::path::PathBuf;

const MANIFEST: &str = r#"schema = "ident.experiment/1"
name = "frf-bench"
description = "One input and three outputs, white-noise input through a low-pass, a resonance and a delay"

[model]
kind = "chain"
[[model.body]]
name = "y1"
mass_kg = 1.0
[[model.body]]
name = "y2"
mass_kg = 1.0
[[model.body]]
name = "y3"
mass_kg = 1.0
[[model.link]]
name = "k1"
element = "spring"
stiffness_n_per_m = 1.0e6
[[model.link]]
name = "k2"
element = "spring"
stiffness_n_per_m = 1.0e6
[[model.link]]
name = "k3"
element = "spring"
stiffness_n_per_m = 1.0e6

[[channel]]
name = "x"
role = "input"
quantity = "acceleration"
unit = "m/s^2"
[[channel]]
name = "y1"
role = "output"
body = "y1"
quantity = "acceleration"
unit = "m/s^2"
[[channel]]
name = "y2"
role = "output"
body = "y2"
quantity = "acceleration"
unit = "m/s^2"
[[channel]]
name = "y3"
role = "output"
body = "y3"
quantity = "acceleration"
unit = "m/s^2"

[[run]]
name = "noise"
file = "runs/noise.mcap"
kind = "noise"
band_hz = [0.0, 5000.0]

[analysis]
segment_samples = 8192
overlap = 0.5
window = "hann"
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or("usage: write_bench_recording DIR [REPEAT]")?,
    );
    let repeat: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    std::fs::create_dir_all(dir.join("runs"))?;
    std::fs::write(dir.join("experiment.toml"), MANIFEST)?;
    let mut writer = ingest::McapWriter::create(
        &dir.join("runs").join("noise.mcap"),
        common::SAMPLE_RATE_HZ,
        &ingest::WriterOptions::default(),
    )?;
    let group = writer.add_group(&ingest::GroupSpec {
        topic: "/daq".into(),
        channels: ["x", "y1", "y2", "y3"].map(String::from).to_vec(),
        dtype: ingest::Dtype::F64,
        scale: None,
    })?;
    let mut data = common::BenchData::new();
    let block = 65_536;
    let mut bufs = vec![vec![0.0; block]; 4];
    let mut left = common::N_SAMPLES * repeat;
    while left > 0 {
        let n = left.min(block);
        let [a, b, c, d] = &mut bufs[..] else {
            unreachable!()
        };
        data.fill([&mut a[..n], &mut b[..n], &mut c[..n], &mut d[..n]]);
        let slices: Vec<&[f64]> = bufs.iter().map(|v| &v[..n]).collect();
        writer.write(group, &slices)?;
        left -= n;
    }
    writer.finish()?;
    Ok(())
}
