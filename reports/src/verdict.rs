use serde::{Deserialize, Serialize};

use crate::LinkResult;
use crate::format::{percent, percent_std};

/// The largest relative stiffness deviation |k_fit/k_pred − 1| for which a link "holds": 5 %.
///
/// 5 % is the scale below which a stiffness correction is within the usual spread of the material
/// constants and wire diameters of the design (\[GRAIL\] Table A.2 gives E to two or three digits),
/// whereas the unmodelled clamp compliance of the \[GRAIL\] experiment made the wires about 30 %
/// softer (docs/physics.md, "Stiffness of physical elements").
pub const MODEL_TOLERANCE: f64 = 0.05;

/// The one-line answer to "does the design model hold?", built from the link corrections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// `Some(true)` when every fitted link is within [`MODEL_TOLERANCE`] of its prediction,
    /// `Some(false)` when at least one is not, `None` when no link correction was identified.
    pub holds: Option<bool>,
    /// The sentence shown at the top of the report.
    pub text: String,
}

impl Verdict {
    /// The verdict of a run's summary: on its links ([`Verdict::from_links`]), or, for a
    /// model-free experiment (no link and no model mode), what the data show without a model.
    pub fn from_summary(s: &crate::Summary) -> Self {
        if let Some(f) = s.fit.as_ref().filter(|f| !f.accepted) {
            return Verdict {
                holds: Some(false),
                text: format!(
                    "The model does not describe the data: {}. Its fitted values are not a result.",
                    f.reason.as_deref().unwrap_or("the fit was rejected")
                ),
            };
        }
        if !(s.links.is_empty() && s.modes.is_empty()) {
            return Self::from_links(&s.links);
        }
        let text = match (s.measured_modes.first(), s.measured_modes.last()) {
            (Some(lo), Some(hi)) => format!(
                "No design model (a model-free experiment): {} measured mode{} from {} to {} Hz.",
                s.measured_modes.len(),
                if s.measured_modes.len() == 1 { "" } else { "s" },
                crate::format::sig(lo.f_hz, 4),
                crate::format::sig(hi.f_hz, 4),
            ),
            _ => "No design model (a model-free experiment), and no measured mode.".into(),
        };
        Verdict { holds: None, text }
    }

    /// The verdict on `links`: each link with a `correction` is compared with [`MODEL_TOLERANCE`];
    /// links without one are ignored (and named when nothing was fitted at all).
    ///
    /// The deviations are quoted in percent of the predicted stiffness, with their standard
    /// deviation when known: "The design model does not hold: wire1 is 30 % ± 0.2 % softer than
    /// predicted; wire2 holds within 5 %."
    pub fn from_links(links: &[LinkResult]) -> Self {
        let fitted: Vec<(&LinkResult, f64)> = links
            .iter()
            .filter_map(|l| l.correction.filter(|c| c.is_finite()).map(|c| (l, c)))
            .collect();
        if fitted.is_empty() {
            return Verdict {
                holds: None,
                text: "No link stiffness was fitted, so the design model was not tested.".into(),
            };
        }
        let tol_pct = format!("{:.0}", MODEL_TOLERANCE * 100.0);
        let (off, within): (Vec<_>, Vec<_>) = fitted
            .iter()
            .partition(|(_, c)| (c - 1.0).abs() > MODEL_TOLERANCE);
        if off.is_empty() {
            let (worst, c) = fitted
                .iter()
                .max_by(|a, b| (a.1 - 1.0).abs().total_cmp(&(b.1 - 1.0).abs()))
                .expect("fitted is not empty");
            return Verdict {
                holds: Some(true),
                text: format!(
                    "The design model holds within {tol_pct} %: the largest deviation is {} ({}).",
                    amount(worst, *c),
                    worst.name
                ),
            };
        }
        let mut text = format!(
            "The design model does not hold: {} than predicted",
            off.iter()
                .map(|(l, c)| deviation(l, *c))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if !within.is_empty() {
            let names: Vec<&str> = within.iter().map(|(l, _)| l.name.as_str()).collect();
            let verb = if names.len() == 1 { "holds" } else { "hold" };
            text.push_str(&format!("; {} {verb} within {tol_pct} %", names.join(", ")));
        }
        text.push('.');
        Verdict {
            holds: Some(false),
            text,
        }
    }
}

/// "wire1 is 30 % ± 0.2 % softer".
fn deviation(link: &LinkResult, correction: f64) -> String {
    format!("{} is {}", link.name, amount(link, correction))
}

/// "30 % ± 0.2 % softer".
fn amount(link: &LinkResult, correction: f64) -> String {
    let dev = (correction - 1.0) * 100.0;
    let sigma = link
        .correction_std
        .filter(|s| s.is_finite())
        .map(|s| format!(" ± {} %", percent_std(s * 100.0)))
        .unwrap_or_default();
    let word = if dev < 0.0 { "softer" } else { "stiffer" };
    format!("{} %{sigma} {word}", percent(dev.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(name: &str, c: Option<f64>, s: Option<f64>) -> LinkResult {
        LinkResult {
            name: name.into(),
            correction: c,
            correction_std: s,
            ..Default::default()
        }
    }

    #[test]
    fn a_soft_link_fails_the_model_and_the_others_are_named() {
        let v = Verdict::from_links(&[
            link("wire1", Some(0.70), Some(0.002)),
            link("wire2", Some(1.02), Some(0.01)),
            link("wire3", Some(1.12), None),
        ]);
        assert_eq!(v.holds, Some(false));
        assert_eq!(
            v.text,
            "The design model does not hold: wire1 is 30 % ± 0.2 % softer, wire3 is 12 % stiffer \
             than predicted; wire2 holds within 5 %."
        );
    }

    #[test]
    fn small_deviations_hold_and_quote_the_largest() {
        let v = Verdict::from_links(&[
            link("a", Some(0.99), Some(0.001)),
            link("b", Some(1.049), None),
        ]);
        assert_eq!(v.holds, Some(true));
        assert_eq!(
            v.text,
            "The design model holds within 5 %: the largest deviation is 4.9 % stiffer (b)."
        );
    }

    #[test]
    fn no_fitted_link_is_not_a_verdict() {
        let v = Verdict::from_links(&[link("wire1", None, None)]);
        assert_eq!(v.holds, None);
        assert!(v.text.contains("not tested"));
    }

    #[test]
    fn a_model_free_summary_says_what_the_data_show() {
        let mut s = crate::Summary::new("free");
        let v = Verdict::from_summary(&s);
        assert_eq!(v.holds, None);
        assert!(v.text.contains("no measured mode"), "{}", v.text);
        for (i, f) in [3.51, 9.2].into_iter().enumerate() {
            s.measured_modes.push(crate::MeasuredModeResult {
                index: i + 1,
                f_hz: f,
                ..Default::default()
            });
        }
        assert_eq!(
            Verdict::from_summary(&s).text,
            "No design model (a model-free experiment): 2 measured modes from 3.510 to 9.200 Hz."
        );
        // With links, the verdict is the links' one.
        s.links.push(link("wire1", Some(0.7), Some(0.002)));
        assert_eq!(Verdict::from_summary(&s), Verdict::from_links(&s.links));
        // A rejected fit is the verdict, whatever its links say.
        s.fit = Some(crate::FitSummary {
            accepted: false,
            reason: Some("the residuals are 40 times the random error".into()),
            ..Default::default()
        });
        let v = Verdict::from_summary(&s);
        assert_eq!(v.holds, Some(false));
        assert_eq!(
            v.text,
            "The model does not describe the data: the residuals are 40 times the random error. \
             Its fitted values are not a result."
        );
    }
}
