//! Whether the measured FRFs support a fit: at least one fitted mode inside the analysis range
//! whose coherence reaches [`crate::LOW_COHERENCE`] over its half-power band.

use crate::fit::{FitData, FitResult, LOW_COHERENCE};

use super::IdentificationWarning;

/// Lines around a fitted mode over which its coherence is judged, at the least: a fit on noise
/// can end with a tiny ζ whose half-power band holds no line at all.
pub const MODE_COHERENCE_LINES: usize = 5;

/// Median coherence, all channels pooled, over the fit lines in the half-power band f(1 ± ζ) of
/// a mode, or over its [`MODE_COHERENCE_LINES`] nearest lines when the band holds fewer.
pub(crate) fn mode_coherence(data: &FitData, f_hz: f64, zeta: f64) -> Option<f64> {
    let half = f_hz * zeta.clamp(1e-4, 0.5);
    let mut idx: Vec<usize> = (0..data.f_hz.len()).collect();
    idx.sort_by(|&a, &b| {
        (data.f_hz[a] - f_hz)
            .abs()
            .total_cmp(&(data.f_hz[b] - f_hz).abs())
    });
    let in_band = idx
        .iter()
        .take_while(|&&i| (data.f_hz[i] - f_hz).abs() <= half)
        .count();
    let take = in_band.max(MODE_COHERENCE_LINES).min(idx.len());
    dsp::finite_median(
        idx[..take]
            .iter()
            .flat_map(|&i| data.outputs.iter().map(move |ch| ch.coherence[i]))
            .collect(),
    )
}

/// `Ok(())` when the FRFs support the fit `f`; otherwise the warning that says why.
pub(crate) fn supported_by_data(
    f: &FitResult,
    data: &FitData,
    range_hz: (f64, f64),
) -> Result<(), IdentificationWarning> {
    let coherences: Vec<Option<f64>> = f
        .modes
        .iter()
        .filter(|m| m.f_hz > 0.0 && m.f_hz >= range_hz.0 && m.f_hz <= range_hz.1)
        .map(|m| mode_coherence(data, m.f_hz, m.zeta))
        .collect();
    let in_band = coherences.len();
    let low = coherences
        .iter()
        .filter(|g| g.is_none_or(|g| g < LOW_COHERENCE))
        .count();
    if in_band > 0 && low < in_band {
        return Ok(());
    }
    Err(IdentificationWarning::Unsupported {
        low,
        in_band,
        range_hz,
        coherence_min: LOW_COHERENCE,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::FitChannel;

    fn data(coherence: impl Fn(f64) -> f64) -> FitData {
        let f_hz: Vec<f64> = (0..400).map(|i| 10.0 + 0.25 * i as f64).collect();
        FitData {
            window_decay_per_s: Vec::new(),
            outputs: vec![FitChannel {
                coherence: f_hz.iter().map(|&f| coherence(f)).collect(),
                ..Default::default()
            }],
            f_hz,
        }
    }

    #[test]
    fn coherence_is_judged_over_the_half_power_band_or_the_nearest_lines() {
        // Coherent only within ±1 Hz of 50 Hz.
        let d = data(|f| if (f - 50.0).abs() <= 1.0 { 0.99 } else { 0.1 });
        // ζ = 0.01: half-power band ±0.5 Hz, 5 lines, all coherent.
        assert_eq!(mode_coherence(&d, 50.0, 0.01), Some(0.99));
        // ζ = 0.2: ±10 Hz, 81 lines, mostly incoherent.
        assert_eq!(mode_coherence(&d, 50.0, 0.2), Some(0.1));
        // A tiny ζ still looks at the 5 nearest lines.
        assert_eq!(mode_coherence(&d, 50.0, 1e-9), Some(0.99));
        assert_eq!(mode_coherence(&d, 80.0, 1e-9), Some(0.1));
    }
}
