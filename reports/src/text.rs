//! The text summaries the commands print on the terminal: `ident run`'s links, modes, violin
//! modes, decays and warnings, `ident frf`'s channels, `ident compare`'s verdicts. Plain ASCII
//! numbers ([`crate::format::plain_pm`]); every line ends with a newline.

use std::fmt::Write;
use std::path::Path;

use crate::format::{plain_fixed as opt, plain_pm as pm, shape_text, sig};
use crate::{FrfSummary, Summary};

/// What `ident run` prints: the experiment, a table of links and of modes, the violin modes,
/// decays and warnings, and the path of `report.html` in `out`.
pub fn run_summary(s: &Summary, out: &Path) -> String {
    let mut o = String::new();
    // Writing to a String cannot fail.
    let _ = write_run_summary(&mut o, s, out);
    o
}

fn write_run_summary(o: &mut String, s: &Summary, out: &Path) -> std::fmt::Result {
    writeln!(o, "{}", s.experiment)?;
    if let Some(f) = s.fit.as_ref().filter(|f| !f.accepted) {
        writeln!(
            o,
            "  model rejected: {}; the fitted values below are not a result",
            f.reason
                .as_deref()
                .unwrap_or("the model does not describe the data")
        )?;
    }
    if !s.links.is_empty() {
        writeln!(
            o,
            "  {:<10} {:>12} {:>12} {:>20} {:>20}",
            "link", "k_pred N/m", "k_fit N/m", "correction ± σ", "ζ_fit ± σ"
        )?;
        for l in &s.links {
            writeln!(
                o,
                "  {:<10} {:>12} {:>12} {:>20} {:>20}",
                l.name,
                l.k_pred_n_per_m.map_or("—".into(), |k| format!("{k:.4e}")),
                l.k_fit_n_per_m.map_or("—".into(), |k| format!("{k:.4e}")),
                pm(l.correction, l.correction_std, 4),
                pm(l.zeta_fit, l.zeta_fit_std, 5)
            )?;
        }
    }
    if !s.modes.is_empty() {
        writeln!(
            o,
            "  {:<4} {:>10} {:>10} {:>10} {:>9} {:>9}",
            "mode", "f_pred Hz", "f_fit Hz", "f_meas Hz", "ζ_fit", "ζ_meas"
        )?;
        for m in &s.modes {
            writeln!(
                o,
                "  {:<4} {:>10} {:>10} {:>10} {:>9} {:>9}",
                m.index,
                opt(m.f_pred_hz, 3),
                opt(m.f_fit_hz, 3),
                opt(m.f_meas_hz, 3),
                opt(m.zeta_fit, 5),
                opt(m.zeta_meas, 5)
            )?;
        }
    }
    if !s.measured_modes.is_empty() {
        writeln!(
            o,
            "  {:<8} {:>20} {:>20} {:<12} shape",
            "measured", "f Hz ± σ", "ζ ± σ", "band"
        )?;
        for m in &s.measured_modes {
            writeln!(
                o,
                "  {:<8} {:>20} {:>20} {:<12} {}",
                m.index,
                pm(Some(m.f_hz), m.f_std_hz, 4),
                pm(Some(m.zeta), m.zeta_std, 5),
                m.band.as_deref().unwrap_or("—"),
                shape_text(&m.shape)
            )?;
        }
    }
    for t in s.level_dependence.iter().filter(|t| t.points.len() >= 2) {
        let (a, b) = (&t.points[0], &t.points[t.points.len() - 1]);
        let sigma = |v: Option<f64>| v.map_or_else(|| "—".to_string(), |v| format!("{v:+.1} σ"));
        writeln!(
            o,
            "  level    mode {} from `{}` to `{}` (input RMS {} → {}): f {} → {} Hz ({}), ζ {} → {} ({})",
            t.index,
            a.experiment,
            b.experiment,
            sig(a.level, 4),
            sig(b.level, 4),
            opt(Some(a.f_hz), 4),
            opt(Some(b.f_hz), 4),
            sigma(t.f_change_sigma),
            opt(Some(a.zeta), 5),
            opt(Some(b.zeta), 5),
            sigma(t.zeta_change_sigma),
        )?;
    }
    for v in &s.violin {
        match (&v.link, v.order) {
            (Some(link), Some(order)) => writeln!(
                o,
                "  violin {link} #{order}: predicted {} Hz, measured {} Hz, ζ {}, ε {}",
                opt(v.f_pred_hz, 1),
                pm(v.f_meas_hz, v.f_meas_std_hz, 2),
                pm(v.zeta_meas, v.zeta_meas_std, 5),
                pm(v.coupling, v.coupling_std, 4),
            )?,
            _ => writeln!(o, "  unexplained peak at {} Hz", opt(v.f_meas_hz, 2))?,
        }
    }
    for d in &s.decays {
        writeln!(
            o,
            "  decay {} / {}: {} Hz, ζ = {} ({})",
            d.run,
            d.channel,
            opt(d.f_hz, 4),
            pm(d.zeta, d.zeta_std, 5),
            d.method.as_deref().unwrap_or("no estimator passed")
        )?;
    }
    for w in &s.warnings {
        writeln!(o, "  warning [{}]: {}", w.code, w.message)?;
    }
    writeln!(o, "report: {}", out.join("report.html").display())
}

/// What `ident frf` prints: per output channel its lines, range, bands and median coherence,
/// the warnings, and the path of `frf.parquet` in `out`.
pub fn frf_summary(s: &FrfSummary, out: &Path) -> String {
    let mut o = String::new();
    for c in &s.channels {
        let _ = writeln!(
            o,
            "{}: {} lines, {:.3}–{:.3} Hz from {}, median coherence {}",
            c.channel,
            c.n_lines,
            c.f_min_hz,
            c.f_max_hz,
            c.bands.join(" + "),
            c.median_coherence
                .map_or("n/a".into(), |g| format!("{g:.4}"))
        );
    }
    for w in &s.warnings {
        let _ = writeln!(o, "warning [{}]: {}", w.code, w.message);
    }
    let _ = writeln!(o, "wrote {}", out.join("frf.parquet").display());
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{LinkResult, ModeResult, ViolinResult, WarningEntry};

    #[test]
    fn the_run_summary_tabulates_links_modes_violins_and_warnings() {
        let mut s = Summary::new("three-mass");
        s.links.push(LinkResult {
            name: "wire1".into(),
            k_pred_n_per_m: Some(5.3522e5),
            k_fit_n_per_m: Some(3.7465e5),
            correction: Some(0.700008),
            correction_std: Some(0.000021),
            zeta_fit: Some(0.0100003),
            zeta_fit_std: Some(0.0000011),
            ..Default::default()
        });
        s.modes.push(ModeResult {
            index: 1,
            f_pred_hz: Some(18.0994),
            f_fit_hz: Some(15.1361),
            zeta_fit: Some(0.003671),
            ..Default::default()
        });
        s.violin.push(ViolinResult {
            f_meas_hz: Some(612.345),
            ..Default::default()
        });
        s.warnings.push(WarningEntry {
            code: "low-coherence".into(),
            message: "channel `x`: …".into(),
        });
        let text = run_summary(&s, Path::new("out"));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "three-mass");
        assert_eq!(
            lines[2],
            "  wire1          5.3522e5     3.7465e5  0.700008 ± 0.000021 0.0100003 ± 0.0000011"
        );
        assert_eq!(
            lines[4],
            "  1        18.099     15.136          —   0.00367         —"
        );
        assert_eq!(lines[5], "  unexplained peak at 612.35 Hz");
        assert_eq!(lines[6], "  warning [low-coherence]: channel `x`: …");
        assert_eq!(
            lines[7],
            format!("report: {}", Path::new("out/report.html").display())
        );
        assert!(text.ends_with('\n'));
    }
}
