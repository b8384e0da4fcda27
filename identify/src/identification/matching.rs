//! Pairing the model's modes with the measured (nonparametric) poles.

use crate::poles::PhysicalPole;

use super::ModeResult;

/// Largest relative distance between a model mode and the measured pole it is paired with.
pub const MODE_MATCH: f64 = 0.1;

/// Gives every mode of `modes` the nearest unclaimed pole within [`MODE_MATCH`] of its fitted
/// frequency, else of its predicted one (a fit that went astray must not hide a measured mode),
/// in mode order; `measured` is the pole's 1-based position in `poles` (the measured modes).
pub(crate) fn match_measured_modes(modes: &mut [ModeResult], poles: &[PhysicalPole]) {
    let mut claimed = vec![false; poles.len()];
    for m in modes.iter_mut() {
        let best = [m.f_fit_hz, m.f_pred_hz]
            .into_iter()
            .flatten()
            .find_map(|target| {
                poles
                    .iter()
                    .enumerate()
                    .filter(|(j, p)| {
                        !claimed[*j] && ((p.f_hz - target) / target).abs() <= MODE_MATCH
                    })
                    .min_by(|a, b| {
                        (a.1.f_hz - target)
                            .abs()
                            .total_cmp(&(b.1.f_hz - target).abs())
                    })
            });
        if let Some((j, p)) = best {
            claimed[j] = true;
            m.f_meas_hz = Some(p.f_hz);
            m.zeta_meas = Some(p.zeta);
            m.measured = Some(j + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pole(f_hz: f64, zeta: f64) -> PhysicalPole {
        PhysicalPole {
            f_hz,
            zeta,
            f_std: None,
            zeta_std: None,
            lambda: num_complex::Complex64::new(0.0, 0.0),
            stable_orders: 1,
            stable_fraction: 1.0,
            residues: Vec::new(),
        }
    }

    fn mode(f_pred: f64, f_fit: Option<f64>) -> ModeResult {
        ModeResult {
            f_pred_hz: Some(f_pred),
            f_fit_hz: f_fit,
            ..Default::default()
        }
    }

    #[test]
    fn each_pole_is_claimed_once_nearest_to_the_fit_first() {
        let poles = [pole(15.1, 0.004), pole(56.0, 0.016), pole(58.0, 0.02)];
        // Predicted 30 % high: only the fitted frequencies are near the poles.
        let mut modes = vec![
            mode(18.1, Some(15.0)),
            mode(67.0, Some(57.5)),
            mode(70.0, Some(57.0)),
        ];
        match_measured_modes(&mut modes, &poles);
        assert_eq!(modes[0].f_meas_hz, Some(15.1));
        assert_eq!(modes[1].f_meas_hz, Some(58.0));
        // 58.0 is taken: the third takes the remaining 56.0 (within 10 % of 57.0).
        assert_eq!(modes[2].f_meas_hz, Some(56.0));
        assert_eq!(modes[2].zeta_meas, Some(0.016));
    }

    #[test]
    fn the_prediction_is_tried_when_no_pole_is_near_the_fit() {
        let poles = [pole(100.0, 0.01)];
        let mut modes = vec![mode(102.0, Some(150.0))];
        match_measured_modes(&mut modes, &poles);
        assert_eq!(modes[0].f_meas_hz, Some(100.0));
        // Beyond 10 % of both: unmatched.
        let mut far = vec![mode(120.0, Some(150.0))];
        match_measured_modes(&mut far, &poles);
        assert_eq!(far[0].f_meas_hz, None);
    }
}
