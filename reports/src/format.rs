//! Number formatting: typeset for the HTML pages and the verdict (significant digits, the
//! typographic minus, × 10ⁿ), and plain for the terminal ([`plain_pm`], [`plain_fixed`]: ASCII,
//! fixed decimals).
//!
//! Missing values are [`MISSING`] ("—"), never 0 or NaN; non-finite values are treated as missing.

/// The text shown for a value that was not identified.
pub const MISSING: &str = "—";

/// `x` with `sig` significant digits: fixed notation for 10⁻³ ≤ |x| < 10⁵, else `m.mmm × 10ⁿ`.
pub(crate) fn sig(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return MISSING.to_string();
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let sig = sig.max(1);
    let exp = x.abs().log10().floor() as i32;
    if (-3..5).contains(&exp) {
        let decimals = (sig as i32 - 1 - exp).max(0) as usize;
        let text = format!("{x:.decimals$}");
        // Rounding may carry into a new digit (9.996 → 10.00); the extra digit is harmless.
        return minus(&text);
    }
    let mantissa = x / 10f64.powi(exp);
    let mut m = format!("{mantissa:.prec$}", prec = sig - 1);
    let mut e = exp;
    if m.trim_start_matches('-').starts_with("10") {
        e += 1;
        m = format!("{:.prec$}", mantissa / 10.0, prec = sig - 1);
    }
    format!("{} × 10{}", minus(&m), superscript(e))
}

/// An optional value with `digits` significant digits, or "—".
pub(crate) fn opt(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => sig(v, digits),
        _ => MISSING.to_string(),
    }
}

/// `value ± std`: the deviation to one significant digit (two when it starts with 1) and the value
/// rounded to the same decimal place (0.700 ± 0.002, 0.0104 ± 0.0012), as in metrology practice;
/// values outside the fixed-notation range fall back to `digits` significant digits. The deviation
/// is left out when missing, and the whole is "—" when the value is missing.
pub(crate) fn pm(value: Option<f64>, std: Option<f64>, digits: usize) -> String {
    pm_with(value, std, digits, |lead| if lead < 2.0 { 2 } else { 1 })
}

/// `value ± std` with the deviation always to two significant digits (0.7000 ± 0.0023), as the
/// text summary of `ident run` prints it; otherwise as [`pm`].
pub(crate) fn pm2(value: Option<f64>, std: Option<f64>, digits: usize) -> String {
    pm_with(value, std, digits, |_| 2)
}

/// [`pm`] with the significant digits of the deviation chosen by `std_digits` from the deviation's
/// leading digit (1 ≤ lead < 10).
fn pm_with(
    value: Option<f64>,
    std: Option<f64>,
    digits: usize,
    std_digits: fn(f64) -> i32,
) -> String {
    match (
        value.filter(|v| v.is_finite()),
        std.filter(|s| s.is_finite() && *s > 0.0),
    ) {
        (None, _) => MISSING.to_string(),
        (Some(v), None) => sig(v, digits),
        (Some(v), Some(s)) => {
            let exp = s.log10().floor() as i32;
            let lead = s / 10f64.powi(exp);
            let decimals = std_digits(lead) - 1 - exp;
            if (0..=9).contains(&decimals) && v.abs() < 1e5 && s < 1e5 {
                let d = decimals as usize;
                let value = minus(&format!("{v:.d$}"));
                format!("{value} ± {s:.d$}")
            } else if v.abs() >= 1e5 || v.abs() < 1e-3 && v != 0.0 {
                // Share the value's power of ten: (5.350 ± 0.020) × 10⁵.
                let e = v.abs().log10().floor() as i32;
                let scale = 10f64.powi(e);
                format!(
                    "({}) × 10{}",
                    pm_with(Some(v / scale), Some(s / scale), digits, std_digits),
                    superscript(e)
                )
            } else {
                format!("{} ± {}", sig(v, digits), sig(s, 2))
            }
        }
    }
}

/// `value ± std` for the terminal: the deviation to two significant digits and the value to the
/// same decimal place (at most 12), ASCII digits; `default_decimals` when the deviation is
/// missing; "—" without a value.
pub(crate) fn plain_pm(value: Option<f64>, std: Option<f64>, default_decimals: usize) -> String {
    match (value, std) {
        (Some(v), Some(sd)) if sd > 0.0 && sd.is_finite() => {
            let decimals = (1 - sd.log10().floor() as i32).clamp(0, 12) as usize;
            format!("{v:.decimals$} ± {sd:.decimals$}")
        }
        (Some(v), _) => format!("{v:.default_decimals$}"),
        _ => MISSING.into(),
    }
}

/// A value for the terminal with `decimals` decimals, or "—".
pub(crate) fn plain_fixed(value: Option<f64>, decimals: usize) -> String {
    value.map_or(MISSING.to_string(), |x| format!("{x:.decimals$}"))
}

/// A percentage (already multiplied by 100) for prose: no decimals from 10 %, one below.
pub(crate) fn percent(p: f64) -> String {
    if !p.is_finite() {
        return MISSING.to_string();
    }
    let text = if p.abs() >= 10.0 {
        format!("{p:.0}")
    } else {
        format!("{p:.1}")
    };
    minus(&text)
}

/// An uncertainty in percent (already multiplied by 100): one significant digit below 1 %, one
/// decimal from 1 % to 10 %, none above.
pub(crate) fn percent_std(p: f64) -> String {
    if !p.is_finite() {
        return MISSING.to_string();
    }
    if p.abs() >= 10.0 {
        format!("{p:.0}")
    } else if p.abs() >= 0.1 {
        format!("{p:.1}")
    } else {
        sig(p, 1)
    }
}

/// The relative difference `(value − reference) / reference` in percent, signed, or "—".
pub(crate) fn rel_diff_percent(value: Option<f64>, reference: Option<f64>) -> String {
    match (value, reference) {
        (Some(v), Some(r)) if r != 0.0 && v.is_finite() && r.is_finite() => {
            let p = (v - r) / r * 100.0;
            let sign = if p > 0.0 { "+" } else { "" };
            format!("{sign}{} %", percent(p))
        }
        _ => MISSING.to_string(),
    }
}

/// Replaces the ASCII hyphen-minus of a number with the typographic minus sign.
fn minus(text: &str) -> String {
    text.replace('-', "−")
}

fn superscript(e: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_in_fixed_and_scientific_notation() {
        assert_eq!(sig(15.2, 4), "15.20");
        assert_eq!(sig(346.5, 4), "346.5");
        assert_eq!(sig(0.0101, 3), "0.0101");
        assert_eq!(sig(5.35e5, 4), "5.350 × 10⁵");
        assert_eq!(sig(1.25e6, 3), "1.25 × 10⁶");
        assert_eq!(sig(2.0e-4, 2), "2.0 × 10⁻⁴");
        assert_eq!(sig(9.9996e5, 4), "1.000 × 10⁶");
        assert_eq!(sig(-0.7, 2), "−0.70");
    }

    #[test]
    fn missing_and_non_finite_values_are_a_dash() {
        assert_eq!(opt(None, 3), MISSING);
        assert_eq!(opt(Some(f64::NAN), 3), MISSING);
        assert_eq!(pm(None, Some(0.1), 3), MISSING);
        assert_eq!(pm(Some(0.7), None, 3), "0.700");
        assert_eq!(pm(Some(0.7), Some(0.002), 3), "0.700 ± 0.002");
        assert_eq!(pm(Some(0.0104), Some(0.0012), 3), "0.0104 ± 0.0012");
        assert_eq!(pm(Some(0.00411), Some(0.00008), 3), "0.00411 ± 0.00008");
        assert_eq!(pm(Some(-1.3), Some(0.1), 3), "−1.30 ± 0.10");
        assert_eq!(pm(Some(5.35e5), Some(2.0e3), 4), "(5.35 ± 0.02) × 10⁵");
        assert_eq!(rel_diff_percent(Some(1.0), None), MISSING);
        assert_eq!(rel_diff_percent(Some(1.0), Some(0.0)), MISSING);
    }

    #[test]
    fn two_digit_deviations() {
        assert_eq!(pm2(Some(0.7), Some(0.002), 3), "0.7000 ± 0.0020");
        assert_eq!(pm2(Some(0.0104), Some(0.0012), 3), "0.0104 ± 0.0012");
        assert_eq!(pm2(Some(-1.3), Some(0.46), 3), "−1.30 ± 0.46");
        assert_eq!(pm2(Some(5.35e5), Some(2.0e3), 4), "(5.350 ± 0.020) × 10⁵");
        assert_eq!(pm2(Some(0.7), None, 3), "0.700");
        assert_eq!(pm2(None, Some(0.1), 3), MISSING);
    }

    #[test]
    fn plain_values_for_the_terminal() {
        assert_eq!(
            plain_pm(Some(0.700008), Some(0.000021), 4),
            "0.700008 ± 0.000021"
        );
        assert_eq!(plain_pm(Some(-1.3), Some(0.46), 4), "-1.30 ± 0.46");
        assert_eq!(plain_pm(Some(15.1358), Some(12.0), 4), "15 ± 12");
        assert_eq!(plain_pm(Some(0.7), None, 4), "0.7000");
        assert_eq!(plain_pm(None, Some(0.1), 4), MISSING);
        assert_eq!(plain_fixed(Some(18.0994), 3), "18.099");
        assert_eq!(plain_fixed(None, 3), MISSING);
    }

    #[test]
    fn percentages() {
        assert_eq!(percent(30.0), "30");
        assert_eq!(percent(-2.04), "−2.0");
        assert_eq!(percent_std(0.2), "0.2");
        assert_eq!(percent_std(0.04), "0.04");
        assert_eq!(rel_diff_percent(Some(15.2), Some(18.1)), "−16 %");
        assert_eq!(rel_diff_percent(Some(15.3), Some(15.2)), "+0.7 %");
    }
}

/// A mode shape as `channel magnitude∠phase°` per channel (`disk1 0.471∠0°, disk2 1∠180°`): the
/// residues normalised to the largest (so magnitudes are at most 1), magnitude to three
/// decimals, phase in whole degrees in (−180, 180].
pub(crate) fn shape_text(shape: &[crate::ShapeEntry]) -> String {
    shape
        .iter()
        .map(|e| {
            let mut phase = e.im.atan2(e.re).to_degrees().round();
            if phase <= -180.0 {
                phase += 360.0;
            }
            // −0° reads as 0°.
            phase += 0.0;
            format!("{} {:.3}∠{phase:.0}°", e.channel, e.re.hypot(e.im))
        })
        .collect::<Vec<_>>()
        .join(", ")
}
