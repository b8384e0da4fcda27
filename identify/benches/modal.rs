//! Benchmark of the modal stage on a measured FRF: the LSCF pole estimate with stabilisation,
//! clustering and refinement (`estimate_poles`), then the modal synthesis' residue fit, on the
//! FRF file that `bench/modal/sdypy_lscf.py` writes (the F-16's three accelerations over the
//! force at its 267 excited lines) so that sdypy-EMA's LSCF is timed on the same numbers.
//!
//! Two configurations: orders 2–100 in steps of 2 (sdypy's `pol_order_high = 100` evaluates
//! every order up to 100), and ident's own defaults (orders 2–40, what `ident run` uses).
//! Prints one JSON line with the median wall time of `REPS` runs of each.
//! Run with `bench/modal/run.sh DATA_DIR`.

use std::hint::black_box;
use std::time::Instant;

use identify::{PolesConfig, estimate_poles, fit_residues};
use num_complex::Complex64;

const REPS: usize = 11;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `f_hz,re_0,im_0,re_1,im_1,...` with a header line.
fn read_frf(path: &str) -> (Vec<f64>, Vec<Vec<Complex64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines();
    let header = lines.next().expect("a header line");
    let outputs = (header.split(',').count() - 1) / 2;
    let (mut f, mut h) = (Vec::new(), vec![Vec::new(); outputs]);
    for (i, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| {
                s.trim()
                    .parse()
                    .unwrap_or_else(|e| panic!("{path} line {}: {e}", i + 2))
            })
            .collect();
        f.push(v[0]);
        for (o, h) in h.iter_mut().enumerate() {
            h.push(Complex64::new(v[1 + 2 * o], v[2 + 2 * o]));
        }
    }
    (f, h)
}

fn time(f: &[f64], h: &[&[Complex64]], cfg: &PolesConfig) -> (f64, usize) {
    let mut times = Vec::with_capacity(REPS);
    let mut n_poles = 0;
    for _ in 0..REPS {
        let t = Instant::now();
        let est = estimate_poles(f, h, None, cfg).expect("poles");
        let lambdas: Vec<Complex64> = est.poles.iter().map(|p| p.lambda).collect();
        let fit = fit_residues(f, h, None, None, &lambdas, true, true).expect("residues");
        black_box(fit);
        times.push(t.elapsed().as_secs_f64());
        n_poles = est.poles.len();
    }
    (median(times), n_poles)
}

fn main() {
    let path = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with("--"))
        .expect("usage: cargo bench -p identify --bench modal -- FRF_CSV");
    let (f, h) = read_frf(&path);
    let hs: Vec<&[Complex64]> = h.iter().map(Vec::as_slice).collect();
    let orders_100 = PolesConfig {
        max_order: 100,
        ..PolesConfig::default()
    };
    let (t100, p100) = time(&f, &hs, &orders_100);
    let (t40, p40) = time(&f, &hs, &PolesConfig::default());
    println!(
        "{{\"bench\": \"identify-modal\", \"ident_orders_100_s\": {t100:.5}, \"poles_orders_100\": {p100}, \
         \"ident_default_s\": {t40:.5}, \"poles_default\": {p40}, \"lines\": {}, \"channels\": {}, \
         \"cores\": {}}}",
        f.len(),
        h.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
}
