//! Peak picking on the summed FRF magnitude.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A peak of the summed FRF magnitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Interpolated peak frequency in Hz.
    pub f_hz: f64,
    /// Interpolated summed magnitude `Σ_o |H_o|` at the peak.
    pub magnitude: f64,
    /// Prominence in dB: the peak over the higher of the two minima that separate it from the
    /// nearest higher ground on each side (or from the grid ends).
    pub prominence_db: f64,
    /// Index of the grid line of the local maximum.
    pub line: usize,
}

/// Vertex of the parabola through three points `(x_i, y_i)` (any spacing); `None` when the points
/// are collinear or the vertex falls outside `[x0, x2]`.
fn parabola_vertex(x: [f64; 3], y: [f64; 3]) -> Option<(f64, f64)> {
    let d0 = (x[0] - x[1]) * (x[0] - x[2]);
    let d1 = (x[1] - x[0]) * (x[1] - x[2]);
    let d2 = (x[2] - x[0]) * (x[2] - x[1]);
    let a = y[0] / d0 + y[1] / d1 + y[2] / d2;
    let b = -(y[0] * (x[1] + x[2]) / d0 + y[1] * (x[0] + x[2]) / d1 + y[2] * (x[0] + x[1]) / d2);
    let c = y[0] * x[1] * x[2] / d0 + y[1] * x[0] * x[2] / d1 + y[2] * x[0] * x[1] / d2;
    if a >= 0.0 || !a.is_finite() {
        return None;
    }
    let xv = -b / (2.0 * a);
    if xv < x[0] || xv > x[2] {
        return None;
    }
    Some((xv, a * xv * xv + b * xv + c))
}

/// Local maxima of `Σ_o |H_o(f)|` whose prominence is at least `min_prominence_db`, sorted by
/// frequency.
///
/// The peak frequency and height come from a parabola through the three lines around the maximum
/// in `(f, ln Σ|H|)`, valid on non-uniform grids. The prominence of a maximum is measured to the
/// higher of the lowest points between it and the nearest higher line on either side.
pub fn peak_pick(f_hz: &[f64], frfs: &[&[Complex64]], min_prominence_db: f64) -> Vec<Peak> {
    let n = f_hz.len();
    if n < 3 || frfs.iter().any(|h| h.len() != n) {
        return Vec::new();
    }
    let mag: Vec<f64> = (0..n)
        .map(|k| frfs.iter().map(|h| h[k].norm()).sum::<f64>())
        .collect();
    let mut out = Vec::new();
    for k in 1..n - 1 {
        if !(mag[k] > mag[k - 1] && mag[k] >= mag[k + 1]) || mag[k] <= 0.0 {
            continue;
        }
        let mut left_min = mag[k];
        let mut i = k;
        while i > 0 {
            i -= 1;
            if mag[i] > mag[k] {
                break;
            }
            left_min = left_min.min(mag[i]);
        }
        let mut right_min = mag[k];
        let mut i = k;
        while i + 1 < n {
            i += 1;
            if mag[i] > mag[k] {
                break;
            }
            right_min = right_min.min(mag[i]);
        }
        let base = left_min.max(right_min);
        let prominence_db = if base > 0.0 {
            20.0 * (mag[k] / base).log10()
        } else {
            f64::INFINITY
        };
        if prominence_db < min_prominence_db {
            continue;
        }
        let ly = [mag[k - 1].ln(), mag[k].ln(), mag[k + 1].ln()];
        let (f, m) = if ly.iter().all(|v| v.is_finite()) {
            parabola_vertex([f_hz[k - 1], f_hz[k], f_hz[k + 1]], ly)
                .map(|(x, y)| (x, y.exp()))
                .unwrap_or((f_hz[k], mag[k]))
        } else {
            (f_hz[k], mag[k])
        };
        out.push(Peak {
            f_hz: f,
            magnitude: m,
            prominence_db,
            line: k,
        });
    }
    out
}
