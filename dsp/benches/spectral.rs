//! Spectral benchmark: one input and three outputs, 10 min at 10 kHz (6 M samples per channel),
//! 8192-sample Hann segments with 50 % overlap; H1, H2 and coherence for the three outputs.
//!
//! Prints one JSON line with the median of several repetitions of:
//! - `ident_s`: the whole in-memory estimate (`SpectralPlan::estimate` + `frfs`);
//! - `floor_s`: realfft forward transforms alone (a copy into the FFT buffer and the transform)
//!   for the same number of segments × 4 channels;
//! - the peak RSS of a streaming run over the 1× and 10× record (a child process each, the
//!   data generated block by block).
//!
//! Run with `cargo bench -p dsp --bench spectral`.

mod common;

use std::hint::black_box;
use std::time::Instant;

use common::{BenchData, N_SAMPLES, SAMPLE_RATE_HZ};
use dsp::{AnalysisConfig, Overlap, SpectralPlan, Window};
use realfft::RealFftPlanner;

const SEGMENT: usize = 8192;
const REPS: usize = 7;
const BLOCK: usize = 65_536;

fn config() -> AnalysisConfig {
    AnalysisConfig {
        segment_len: SEGMENT,
        overlap: Overlap::Fraction(0.5),
        window: Window::Hann,
        sample_rate_hz: SAMPLE_RATE_HZ,
        ..AnalysisConfig::default()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// Child mode: stream `multiple` × the record through the accumulator, print the peak RSS.
fn stream(multiple: usize) {
    let plan = SpectralPlan::new(&config()).expect("valid config");
    let mut acc = plan.accumulator(3);
    let mut source = BenchData::new();
    let mut bufs: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; BLOCK]);
    let mut left = multiple * N_SAMPLES;
    while left > 0 {
        let n = left.min(BLOCK);
        let [a, b, c, d] = &mut bufs;
        source.fill([&mut a[..n], &mut b[..n], &mut c[..n], &mut d[..n]]);
        acc.push(&[&a[..n], &b[..n], &c[..n], &d[..n]])
            .expect("push");
        left -= n;
    }
    let frfs = acc.finish().expect("finish").frfs();
    black_box(&frfs);
    println!("{}", peak_rss_kb());
}

fn child_rss(multiple: usize) -> Option<u64> {
    let exe = std::env::current_exe().ok()?;
    let out = std::process::Command::new(exe)
        .env("DSP_BENCH_STREAM", multiple.to_string())
        .output()
        .ok()?;
    String::from_utf8(out.stdout).ok()?.trim().parse().ok()
}

fn main() {
    if let Ok(m) = std::env::var("DSP_BENCH_STREAM") {
        stream(m.parse().expect("multiple"));
        return;
    }
    let [x, y1, y2, y3] = BenchData::record(N_SAMPLES);
    let plan = SpectralPlan::new(&config()).expect("valid config");
    let n_segments = plan.n_segments(N_SAMPLES);

    let mut ident = Vec::new();
    for _ in 0..REPS {
        let t = Instant::now();
        let spectra = plan.estimate(&x, &[&y1, &y2, &y3]).expect("estimate");
        let frfs = spectra.frfs();
        black_box(&frfs);
        ident.push(t.elapsed().as_secs_f64());
    }

    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(SEGMENT);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    let mut floor = Vec::new();
    for _ in 0..REPS {
        let t = Instant::now();
        for s in 0..n_segments {
            let start = s * plan.step();
            for ch in [&x, &y1, &y2, &y3] {
                input.copy_from_slice(&ch[start..start + SEGMENT]);
                fft.process_with_scratch(&mut input, &mut output, &mut scratch)
                    .expect("fft");
                black_box(&output);
            }
        }
        floor.push(t.elapsed().as_secs_f64());
    }
    let ident_s = median(ident);
    let floor_s = median(floor);
    let rss_1x = child_rss(1);
    let rss_10x = child_rss(10);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let opt = |v: Option<u64>| v.map_or("null".to_string(), |v| v.to_string());
    println!(
        "{{\"bench\": \"dsp-spectral\", \"n_samples\": {N_SAMPLES}, \"channels\": 4, \
         \"segment_len\": {SEGMENT}, \"n_segments\": {n_segments}, \"reps\": {REPS}, \
         \"ident_s\": {ident_s:.6}, \"floor_s\": {floor_s:.6}, \"floor_ratio\": {:.3}, \
         \"stream_peak_rss_kb_1x\": {}, \"stream_peak_rss_kb_10x\": {}, \"cores\": {cores}}}",
        ident_s / floor_s,
        opt(rss_1x),
        opt(rss_10x)
    );
}
