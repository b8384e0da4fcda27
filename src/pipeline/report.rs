//! The data behind `report.html` and `frf.uff`: the plain structs of `reports`, filled from the
//! results of `ident run`.
//!
//! Everything the renderer shows is computed here or earlier, never in `reports`:
//! - **Model curves** are the FRFs of the nominal and of the fitted model, evaluated at the lines of
//!   the stitched measurement, for the model output each channel measures.
//! - **The fitted decay envelope** is `identify`'s (`DecayAnalysis::fitted_envelope`:
//!   `A·exp(−ζ·ωₙ·(t − t₀))` with the reported ζ and damped frequency, `A` fitted to the Hilbert
//!   envelope over the usable span, the span the estimators used). It is drawn over that span
//!   only, and not at all when no estimator passed.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use ingest::{Experiment, Quantity};

use crate::model;
use crate::pipeline::decays::ChannelDecay;
use crate::pipeline::identification::Identification;
use crate::pipeline::spectra::Spectra;

/// The version line shown in the report.
pub fn version() -> String {
    format!("ident {}", env!("CARGO_PKG_VERSION"))
}

/// What `ident run` produced, by reference.
pub struct RunResults<'a> {
    /// The experiment.
    pub exp: &'a Experiment,
    /// The spectral stage, when the experiment has FRF runs.
    pub measured: Option<&'a Spectra>,
    /// The model stage.
    pub ident: &'a Identification,
    /// The free decays.
    pub decays: &'a [ChannelDecay],
    /// The summary written to summary.json.
    pub summary: &'a reports::Summary,
}

/// The report's data.
pub fn report_data(r: &RunResults) -> anyhow::Result<reports::ReportData> {
    Ok(reports::ReportData {
        summary: r.summary.clone(),
        version: version(),
        header: header(r),
        channels: match r.measured {
            Some(m) => channel_plots(r, m)?,
            None => Vec::new(),
        },
        decays: r.decays.iter().map(decay_plot).collect(),
    })
}

fn header(r: &RunResults) -> reports::ExperimentHeader {
    let runs = r
        .exp
        .runs
        .iter()
        .filter_map(|run| {
            if let Some(m) = r.measured
                && let Some(f) = m.runs.iter().find(|f| f.run.name == run.name)
            {
                return Some(reports::RunHeader {
                    name: run.name.clone(),
                    kind: run.kind.to_string(),
                    band_hz: run.band_hz,
                    duration_s: f.n_samples as f64 / f.info.sample_rate_hz,
                    sample_rate_hz: f.info.sample_rate_hz,
                    channels: f.info.channels.clone(),
                });
            }
            let d = r.decays.iter().find(|d| d.run == run.name)?;
            Some(reports::RunHeader {
                name: run.name.clone(),
                kind: run.kind.to_string(),
                band_hz: None,
                duration_s: d.signal.len() as f64 / d.sample_rate_hz,
                sample_rate_hz: d.sample_rate_hz,
                channels: r.exp.channels.iter().map(|c| c.name.clone()).collect(),
            })
        })
        .collect();
    reports::ExperimentHeader {
        description: r.exp.description.clone(),
        input_channel: r
            .exp
            .input_channel()
            .map(|c| c.name.clone())
            .unwrap_or_default(),
        runs,
    }
}

/// One model curve per output channel, in the order of `outputs`: the model's FRF evaluated once
/// at `f_hz` for every output.
fn model_curves(
    model: &dyn identify::Model,
    outputs: &[model::ChannelOutput],
    f_hz: &[f64],
) -> anyhow::Result<Vec<reports::ModelCurve>> {
    let h = model.frf(f_hz)?;
    Ok(outputs
        .iter()
        .map(|o| {
            // In the channel's quantity, as measured.
            let h: Vec<_> = h[o.output]
                .iter()
                .zip(f_hz)
                .map(|(z, &f)| z * o.factor(f))
                .collect();
            reports::ModelCurve {
                f_hz: f_hz.to_vec(),
                re: h.iter().map(|z| z.re).collect(),
                im: h.iter().map(|z| z.im).collect(),
            }
        })
        .collect())
}

fn channel_plots(r: &RunResults, m: &Spectra) -> anyhow::Result<Vec<reports::ChannelPlot>> {
    let outputs = match &r.ident.nominal {
        Some(nominal) => Some(model::channel_outputs(r.exp, nominal.as_ref())?),
        None => None,
    };
    let mode_hz = |f: fn(&reports::ModeResult) -> Option<f64>| -> Vec<f64> {
        r.summary.modes.iter().filter_map(f).collect()
    };
    let violin_hz: Vec<f64> = r
        .summary
        .violin
        .iter()
        .filter(|v| v.link.is_some())
        .filter_map(|v| v.f_meas_hz)
        .collect();
    // Every stitched FRF shares one frequency grid (the identification stage relies on it too).
    let grid = &m.stitched[0].f_hz;
    let keep: Vec<usize> = (0..grid.len())
        .filter(|&k| grid[k] > 0.0 && grid[k] >= m.range_hz.0 && grid[k] <= m.range_hz.1)
        .collect();
    let f_hz: Vec<f64> = keep.iter().map(|&k| grid[k]).collect();
    let curves = |model: &Option<Box<dyn identify::Model>>| -> anyhow::Result<Vec<Option<reports::ModelCurve>>> {
        Ok(match (model, &outputs) {
            (Some(model), Some(o)) => model_curves(model.as_ref(), o, &f_hz)?
                .into_iter()
                .map(Some)
                .collect(),
            _ => vec![None; m.outputs.len()],
        })
    };
    let predicted = curves(&r.ident.nominal)?;
    let fitted = curves(&r.ident.fitted)?;
    let mut plots = Vec::new();
    for (((channel, st), predicted), fitted) in
        m.outputs.iter().zip(&m.stitched).zip(predicted).zip(fitted)
    {
        plots.push(reports::ChannelPlot {
            channel: channel.clone(),
            measured: reports::MeasuredCurve {
                f_hz: f_hz.clone(),
                re: keep.iter().map(|&k| st.h[k].re).collect(),
                im: keep.iter().map(|&k| st.h[k].im).collect(),
                rel_err: keep.iter().map(|&k| st.rel_err[k]).collect(),
                coherence: keep.iter().map(|&k| st.coherence[k]).collect(),
                bands: m.stitched_runs.clone(),
                band_of_line: keep.iter().map(|&k| st.dominant_band[k]).collect(),
            },
            predicted,
            fitted,
            modes_pred_hz: mode_hz(|m| m.f_pred_hz),
            modes_fit_hz: mode_hz(|m| m.f_fit_hz),
            violin_hz: violin_hz.clone(),
        });
    }
    Ok(plots)
}

fn decay_plot(d: &ChannelDecay) -> reports::DecayPlot {
    let fs = d.sample_rate_hz;
    let a = &d.analysis;
    let (envelope_t_s, envelope) =
        if a.envelope_amplitude.is_some() && a.end_sample > a.start_sample + 1 {
            // A few hundred points draw a smooth exponential.
            let span = a.start_sample..a.end_sample.min(d.signal.len());
            let step = (span.len() / 400).max(1);
            span.step_by(step)
                .filter_map(|k| a.fitted_envelope(k, fs).map(|e| (k as f64 / fs, e)))
                .unzip()
        } else {
            (Vec::new(), Vec::new())
        };
    reports::DecayPlot {
        run: d.run.clone(),
        channel: d.channel.clone(),
        f_hz: Some(a.f_hz).filter(|f| f.is_finite() && *f > 0.0),
        t_s: (0..d.signal.len()).map(|k| k as f64 / fs).collect(),
        x: d.signal.clone(),
        envelope_t_s,
        envelope,
        zeta_vs_amplitude: a.amplitude_dependence.clone(),
        estimates: a
            .estimates
            .iter()
            .map(|e| reports::DecayEstimateRow {
                method: e.method.as_str().to_string(),
                zeta: Some(e.zeta),
                zeta_std: Some(e.zeta_std),
                passed: e.passed,
            })
            .collect(),
    }
}

fn uff_quantity(q: Quantity) -> reports::UffQuantity {
    match q {
        Quantity::Acceleration => reports::UffQuantity::Acceleration,
        Quantity::Velocity => reports::UffQuantity::Velocity,
        Quantity::Displacement => reports::UffQuantity::Displacement,
        Quantity::Force => reports::UffQuantity::Force,
    }
}

/// The header of `frf.uff`: the channel quantities and the analysis date.
///
/// The date is the time of the analysis in UTC, or the `SOURCE_DATE_EPOCH` environment variable
/// (seconds since 1970) when it is set, so that a rebuild of the same inputs can give the same file.
pub fn uff_meta(exp: &Experiment) -> reports::UffMeta {
    let input = exp.input_channel();
    let when = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map_or_else(SystemTime::now, |s| UNIX_EPOCH + Duration::from_secs(s));
    reports::UffMeta {
        experiment: exp.name.clone(),
        input_channel: input.map(|c| c.name.clone()).unwrap_or_default(),
        input_quantity: input.map_or(reports::UffQuantity::General, |c| uff_quantity(c.quantity)),
        output_quantity: reports::UffQuantity::General,
        channel_quantities: exp
            .channels
            .iter()
            .filter(|c| c.role == ingest::ChannelRole::Output)
            .map(|c| (c.name.clone(), uff_quantity(c.quantity)))
            .collect(),
        date: uff_date(when),
    }
}

/// `DD-MMM-YY HH:MM:SS` in UTC, the date format of universal-file ID lines.
fn uff_date(t: SystemTime) -> String {
    const MONTHS: [&str; 12] = [
        "JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT", "NOV", "DEC",
    ];
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Days since 1970-01-01 to a proleptic Gregorian date (H. Hinnant, "chrono-Compatible
    // Low-Level Date Algorithms", civil_from_days).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{day:02}-{}-{:02} {:02}:{:02}:{:02}",
        MONTHS[(month - 1) as usize],
        year.rem_euclid(100),
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uff_dates_are_utc_day_month_year() {
        // 2026-12-12 09:14:43 UTC.
        let t = UNIX_EPOCH + Duration::from_secs(1_797_066_883);
        assert_eq!(uff_date(t), "12-DEC-26 09:14:43");
        assert_eq!(uff_date(UNIX_EPOCH), "01-JAN-70 00:00:00");
        // A leap day: 2024-02-29 23:59:59 UTC.
        assert_eq!(
            uff_date(UNIX_EPOCH + Duration::from_secs(1_709_251_199)),
            "29-FEB-24 23:59:59"
        );
    }
}
