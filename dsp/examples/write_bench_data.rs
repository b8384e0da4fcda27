//! Writes the spectral benchmark's data (one input, three outputs, 6 M samples each) as
//! `x.npy`, `y1.npy`, `y2.npy`, `y3.npy` (little-endian f64) into the directory given as the
//! first argument, for `bench/spectral/scipy_spectral.py`.
//!
//! ```sh
//! cargo run --release -p dsp --example write_bench_data -- /tmp/dsp-bench
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use std::io::Write;
use std::path::Path;

fn write_npy(path: &Path, data: &[f64]) -> std::io::Result<()> {
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({},), }}",
        data.len()
    );
    // Magic (6) + version (2) + header length (2) + header, padded with spaces to a multiple of 64, ending in '\n'.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&(header.len() as u16).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    for v in data {
        f.write_all(&v.to_le_bytes())?;
    }
    f.flush()
}

fn main() -> std::io::Result<()> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| ".".to_string());
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir)?;
    let record = common::BenchData::record(common::N_SAMPLES);
    for (name, data) in ["x", "y1", "y2", "y3"].iter().zip(&record) {
        write_npy(&dir.join(format!("{name}.npy")), data)?;
    }
    println!(
        "{{\"dir\": \"{}\", \"n_samples\": {}, \"sample_rate_hz\": {}}}",
        dir.display(),
        common::N_SAMPLES,
        common::SAMPLE_RATE_HZ
    );
    Ok(())
}
