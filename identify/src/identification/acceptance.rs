//! Whether the fitted model describes the data: a fit that converged can still be the best a
//! wrong model can do, and then its values are not a result.
//!
//! The model is rejected when its residuals are far above the random errors of the FRFs (reduced
//! χ² above [`REJECT_REDUCED_CHI2`]: ten times the noise), or above them at all (reduced χ² above
//! [`crate::LARGE_REDUCED_CHI2`]) while measured modes inside the fitted band have no mode of the
//! fitted model within [`super::MODE_MATCH`]: a model with fewer modes than the structure. A
//! model with fewer modes may still be fitted over a band that holds only its own modes (set
//! `[analysis] frequency_range_hz` to it).

use crate::fit::LARGE_REDUCED_CHI2;

use super::MODE_MATCH;

/// Reduced χ² above which the model is rejected whatever its modes: residuals ten times the
/// random error, far beyond what the parts a lumped model leaves out (violin orders, attachment
/// compliance) cost the fixtures (reduced χ² below 4).
pub const REJECT_REDUCED_CHI2: f64 = 100.0;

/// Why the model does not describe the data, or `None` when it does: `reduced_chi2` of the fit,
/// the fitted model's mode frequencies, and the measured mode frequencies inside the fitted
/// band.
pub(crate) fn rejection(
    reduced_chi2: f64,
    fitted_hz: &[f64],
    measured_hz: &[f64],
) -> Option<String> {
    let missing: Vec<f64> = measured_hz
        .iter()
        .copied()
        .filter(|&fm| {
            fitted_hz
                .iter()
                .all(|&ff| ((ff - fm) / fm).abs() > MODE_MATCH)
        })
        .collect();
    let far = reduced_chi2 > REJECT_REDUCED_CHI2;
    let lacking = reduced_chi2 > LARGE_REDUCED_CHI2 && !missing.is_empty();
    if !(far || lacking) {
        return None;
    }
    let mut reason = format!(
        "the residuals are {:.0} times the random error of the FRFs (reduced χ² = {reduced_chi2:.3e})",
        reduced_chi2.sqrt()
    );
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().map(|f| format!("{f:.3}")).collect();
        reason.push_str(&format!(
            " and the model has no mode near the measured mode{} at {} Hz",
            if missing.len() == 1 { "" } else { "s" },
            list.join(", ")
        ));
    }
    Some(reason)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_that_fits_to_the_noise_is_accepted() {
        assert_eq!(rejection(1.1, &[15.1, 55.9], &[15.13, 55.95]), None);
        // Residuals above the noise but every measured mode held: accepted, with its warning.
        assert_eq!(rejection(30.0, &[15.1, 55.9], &[15.13, 55.95]), None);
        // A measured mode missing but the residuals at the noise: the mode is too weak to matter.
        assert_eq!(rejection(2.0, &[15.1], &[15.13, 55.95]), None);
    }

    #[test]
    fn far_residuals_or_missing_modes_reject_the_model() {
        let r = rejection(1.0e4, &[7.3, 9.2], &[7.26, 9.12]).unwrap();
        assert!(r.contains("100 times") && !r.contains("no mode"), "{r}");
        let r = rejection(50.0, &[5.0], &[3.44, 5.14, 6.54]).unwrap();
        assert!(
            r.contains("no mode near the measured modes at 3.440, 6.540 Hz"),
            "{r}"
        );
    }
}
