//! The fit's data from a measurement: the stitched FRFs at chosen lines, converted to the
//! model's quantity by each channel's [`ChannelMap`], each line with the decay rate of the
//! exponential window it was measured through (impact bands; the model is then evaluated at
//! ω − iσ, [`window_omega`](crate::window_omega)).

use dsp::Measurement;
use num_complex::Complex64;

use crate::fit::{FitChannel, FitData};
use crate::model::window_omega;
use crate::quantity::ChannelMap;

/// The complex angular frequency at which a model gives each of `lines` (indices into the grid
/// of `measured`) as it was measured: ω − iσ with σ the decay rate of the exponential window of
/// the line's dominant band (impact runs), the real ω (σ = 0) elsewhere
/// ([`window_omega`](crate::window_omega)).
pub fn line_omegas(measured: &Measurement, lines: &[usize]) -> Vec<Complex64> {
    let grid = measured.grid.f_hz();
    let decay = measured.window_decay_per_s();
    lines
        .iter()
        .map(|&k| window_omega(grid[k], decay.get(k).copied().unwrap_or(0.0)))
        .collect()
}

/// The stitched FRFs of `measured` at `lines` (indices into its grid), in the model's quantity.
pub(crate) fn stitched_fit_data(
    measured: &Measurement,
    maps: &[ChannelMap],
    lines: &[usize],
) -> FitData {
    let grid = measured.grid.f_hz();
    let omega = line_omegas(measured, lines);
    FitData {
        f_hz: lines.iter().map(|&k| grid[k]).collect(),
        window_decay_per_s: omega.iter().map(|w| -w.im).collect(),
        outputs: maps
            .iter()
            .zip(&measured.stitched)
            .map(|(map, st)| FitChannel {
                output_index: map.output,
                h: lines
                    .iter()
                    .zip(&omega)
                    .map(|(&k, &w)| map.to_model_at(st.h[k], w))
                    .collect(),
                rel_err: lines.iter().map(|&k| st.rel_err[k]).collect(),
                coherence: lines.iter().map(|&k| st.coherence[k]).collect(),
                input_share: lines.iter().map(|&k| st.input_share[k]).collect(),
                source: lines.iter().map(|&k| st.dominant_band[k]).collect(),
                skew_std_s: map.skew_std_s,
            })
            .collect(),
    }
}

/// The lines of `lines` (indices into `f_hz`) outside a ±`guard` (relative) window around every
/// frequency of `centres`.
pub(crate) fn outside_windows(
    f_hz: &[f64],
    lines: &[usize],
    centres: &[f64],
    guard: f64,
) -> Vec<usize> {
    lines
        .iter()
        .copied()
        .filter(|&k| centres.iter().all(|&c| !near(f_hz[k], c, guard)))
        .collect()
}

/// Whether `f` lies within ±`guard` (relative) of `centre`.
pub(crate) fn near(f: f64, centre: f64, guard: f64) -> bool {
    ((f - centre) / centre).abs() <= guard
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_windows_are_relative_and_inclusive() {
        let f: Vec<f64> = (0..=20).map(|i| 90.0 + i as f64).collect();
        let lines: Vec<usize> = (0..f.len()).collect();
        // ±3 % of 100 Hz is [97, 103].
        let kept = outside_windows(&f, &lines, &[100.0], 0.03);
        let kept_f: Vec<f64> = kept.iter().map(|&k| f[k]).collect();
        assert!(kept_f.contains(&96.0) && kept_f.contains(&104.0));
        assert!(!kept_f.iter().any(|&x| (97.0..=103.0).contains(&x)));
        assert!(near(103.0, 100.0, 0.03) && !near(103.1, 100.0, 0.03));
        assert_eq!(outside_windows(&f, &lines, &[], 0.03), lines);
    }
}
