//! Benchmark data: one input and three outputs, deterministic from a seed, generated in blocks
//! so a streaming run needs no full record in memory. Shared by `benches/spectral.rs` and
//! `examples/write_bench_data.rs` (which writes the same data as .npy for the scipy script).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Sample rate of the benchmark data, Hz.
pub const SAMPLE_RATE_HZ: f64 = 10_000.0;
/// Samples per channel of the 10-minute record.
pub const N_SAMPLES: usize = 6_000_000;
/// Seed of the generator.
pub const SEED: u64 = 20_240_601;

/// Block generator: x is white Gaussian noise; y1 a one-pole low-pass of x, y2 a resonance
/// (biquad) of x, y3 x delayed by 7 samples, each plus independent noise.
pub struct BenchData {
    rng: ChaCha8Rng,
    lp: f64,
    bq: [f64; 4],
    delay: [f64; 7],
    pos: usize,
}

impl BenchData {
    /// A generator at sample 0.
    pub fn new() -> Self {
        BenchData {
            rng: ChaCha8Rng::seed_from_u64(SEED),
            lp: 0.0,
            bq: [0.0; 4],
            delay: [0.0; 7],
            pos: 0,
        }
    }

    /// Fills the four channel slices (same length) with the next samples.
    pub fn fill(&mut self, ch: [&mut [f64]; 4]) {
        let [x, y1, y2, y3] = ch;
        // Resonance near 500 Hz at 10 kHz, zeta about 0.05 (bilinear transform).
        let (b0, b1, b2, a1, a2) = (0.0234, 0.0468, 0.0234, -1.8695, 0.9631);
        for i in 0..x.len() {
            let n: [f64; 4] = std::array::from_fn(|_| StandardNormal.sample(&mut self.rng));
            let xi = n[0];
            self.lp += 0.05 * (xi - self.lp);
            let [x1, x2, w1, w2] = self.bq;
            let w = b0 * xi + b1 * x1 + b2 * x2 - a1 * w1 - a2 * w2;
            self.bq = [xi, x1, w, w1];
            let d = self.delay[self.pos % 7];
            self.delay[self.pos % 7] = xi;
            self.pos += 1;
            x[i] = xi;
            y1[i] = self.lp + 0.1 * n[1];
            y2[i] = w + 0.1 * n[2];
            y3[i] = d + 0.1 * n[3];
        }
    }

    /// The whole record of `n` samples per channel.
    pub fn record(n: usize) -> [Vec<f64>; 4] {
        let mut out: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; n]);
        let mut g = BenchData::new();
        let [a, b, c, d] = &mut out;
        g.fill([a, b, c, d]);
        out
    }
}
