//! Analytic signal (FFT Hilbert transform) and the strongest spectral peaks of a signal.

use num_complex::Complex64;
use rustfft::FftPlanner;

/// Analytic signal `x + i·H[x]` by the FFT method: the spectrum is kept at DC (and Nyquist for an
/// even length), doubled at positive frequencies and zeroed at negative ones.
pub fn analytic_signal(signal: &[f64]) -> Vec<Complex64> {
    let n = signal.len();
    if n == 0 {
        return Vec::new();
    }
    let mut planner = FftPlanner::<f64>::new();
    let mut buf: Vec<Complex64> = signal.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    planner.plan_fft_forward(n).process(&mut buf);
    let half = n / 2;
    for (k, v) in buf.iter_mut().enumerate() {
        if k == 0 || (n.is_multiple_of(2) && k == half) {
            continue;
        }
        if k < n.div_ceil(2) {
            *v *= 2.0;
        } else {
            *v = Complex64::new(0.0, 0.0);
        }
    }
    planner.plan_fft_inverse(n).process(&mut buf);
    let s = 1.0 / n as f64;
    buf.iter().map(|v| v * s).collect()
}

/// Hilbert envelope `|x + i·H[x]|` of a signal.
pub fn hilbert_envelope(signal: &[f64]) -> Vec<f64> {
    analytic_signal(signal).iter().map(|v| v.norm()).collect()
}

/// Frequencies (Hz) of the strongest spectral peaks of a signal, strongest first, at most
/// `max_modes`, without any test against the noise (for a signal already band-passed around one
/// mode; [`super::dominant_modes`] finds the modes of a raw decay).
///
/// The mean is removed, a Hann window applied and the spectrum zero-padded four times; local
/// maxima of the magnitude that are at least 1 % of the largest one (−40 dB) and not within the
/// window's main lobe of a stronger peak are kept, and each frequency is refined by a parabola
/// through the three bins around the maximum in `ln|X|`. DC is excluded.
pub(crate) fn strongest_peaks(signal: &[f64], fs_hz: f64, max_modes: usize) -> Vec<f64> {
    let n = signal.len();
    if n < 8
        || fs_hz.is_nan()
        || fs_hz <= 0.0
        || max_modes == 0
        || signal.iter().any(|v| !v.is_finite())
    {
        return Vec::new();
    }
    let mean = signal.iter().sum::<f64>() / n as f64;
    let nfft = (4 * n).next_power_of_two();
    let mut buf = vec![Complex64::new(0.0, 0.0); nfft];
    for (i, &v) in signal.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
        buf[i] = Complex64::new((v - mean) * w, 0.0);
    }
    FftPlanner::<f64>::new()
        .plan_fft_forward(nfft)
        .process(&mut buf);
    let mag: Vec<f64> = buf[..nfft / 2 + 1].iter().map(|v| v.norm()).collect();
    let pad = nfft as f64 / n as f64;
    // Hann main lobe half-width: 2 bins of the unpadded transform.
    let lobe = (2.0 * pad).ceil() as usize;
    let first = lobe.max(1);
    let mut peaks: Vec<(f64, usize)> = (first..mag.len() - 1)
        .filter(|&k| mag[k] > mag[k - 1] && mag[k] >= mag[k + 1])
        .map(|k| (mag[k], k))
        .collect();
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
    let Some(&(top, _)) = peaks.first() else {
        return Vec::new();
    };
    let mut chosen: Vec<usize> = Vec::new();
    for &(m, k) in &peaks {
        if m < 0.01 * top || chosen.len() >= max_modes {
            break;
        }
        if chosen.iter().any(|&c| c.abs_diff(k) <= lobe) {
            continue;
        }
        chosen.push(k);
    }
    let df = fs_hz / nfft as f64;
    chosen
        .into_iter()
        .map(|k| {
            let (a, b, c) = (mag[k - 1].ln(), mag[k].ln(), mag[k + 1].ln());
            let den = a - 2.0 * b + c;
            let d = if den < 0.0 && den.is_finite() {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            (k as f64 + d) * df
        })
        .collect()
}
