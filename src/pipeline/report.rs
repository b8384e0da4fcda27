//! The data behind `report.html` and `frf.uff`: the plain structs of `reports`, filled from the
//! results of `ident run`.
//!
//! - **Model curves** are the FRFs of the nominal and of the fitted model, evaluated at the
//!   analysis lines of the stitched measurement, for the model output each channel measures, in
//!   the channel's quantity ([`identify::ChannelMap::to_channel`]).
//! - **The fitted decay envelope** is `identify`'s (`DecayAnalysis::fitted_envelope`), drawn over
//!   the span the estimators used, and not at all when no estimator passed.

use std::time::{SystemTime, UNIX_EPOCH};

use ingest::Experiment;

use crate::pipeline::decays::{ChannelDecay, Decays};
use crate::pipeline::results::RunRead;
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
    pub spectra: Option<&'a Spectra>,
    /// The nominal model; `None` for a model-free experiment.
    pub nominal: Option<&'a dyn identify::Model>,
    /// The fitted model, when the fit ran.
    pub fitted: Option<&'a dyn identify::Model>,
    /// The model stage: the stabilisation diagram and the modal synthesis.
    pub ident: &'a identify::Identification,
    /// Where every output channel reads the models.
    pub maps: &'a [identify::ChannelMap],
    /// The free decays.
    pub decays: &'a Decays,
    /// The summary written to summary.json.
    pub summary: &'a reports::Summary,
}

/// The report's data.
pub fn report_data(r: &RunResults) -> anyhow::Result<reports::ReportData> {
    Ok(reports::ReportData {
        summary: r.summary.clone(),
        version: version(),
        header: header(r),
        channels: match r.spectra {
            Some(s) => channel_plots(r, &s.measured)?,
            None => Vec::new(),
        },
        decays: r.decays.modes.iter().map(decay_plot).collect(),
        stabilisation: r.ident.stabilisation.clone(),
        distortion: r
            .spectra
            .iter()
            .flat_map(|s| &s.measured.runs)
            .flat_map(|run| {
                run.distortion
                    .iter()
                    .flat_map(|d| reports::DistortionPlot::of(&run.name, d))
            })
            .collect(),
    })
}

fn header(r: &RunResults) -> reports::ExperimentHeader {
    let read: Vec<&RunRead> = r
        .spectra
        .into_iter()
        .flat_map(|s| &s.runs)
        .chain(&r.decays.runs)
        .collect();
    let runs = r
        .exp
        .runs
        .iter()
        .filter_map(|run| {
            let f = read.iter().find(|f| f.run == run.name)?;
            Some(reports::RunHeader {
                name: run.name.clone(),
                kind: run.kind.to_string(),
                band_hz: run.band_hz.filter(|_| run.kind.gives_frf()),
                duration_s: f.n_samples as f64 / f.sample_rate_hz,
                sample_rate_hz: f.sample_rate_hz,
                channels: f.channels.clone(),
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

/// One model curve per output channel: the model's FRF evaluated once at the complex angular
/// frequencies `omega` of the lines `f_hz` for every output, in each channel's quantity.
fn model_curves(
    model: &dyn identify::Model,
    maps: &[identify::ChannelMap],
    f_hz: &[f64],
    omega: &[dsp::Complex64],
) -> anyhow::Result<Vec<reports::ModelCurve>> {
    Ok(identify::channel_frfs(model, maps, omega)?
        .into_iter()
        .map(|h| reports::ModelCurve {
            f_hz: f_hz.to_vec(),
            re: h.iter().map(|z| z.re).collect(),
            im: h.iter().map(|z| z.im).collect(),
        })
        .collect())
}

fn channel_plots(
    r: &RunResults,
    m: &dsp::Measurement,
) -> anyhow::Result<Vec<reports::ChannelPlot>> {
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
    let keep = m.grid.analysis_lines();
    let grid = m.grid.f_hz();
    let f_hz: Vec<f64> = keep.iter().map(|&k| grid[k]).collect();
    // The models are drawn as the FRF was measured: through the exponential window of an impact
    // band (at ω − iσ), in the steady state elsewhere.
    let omega = identify::line_omegas(m, &keep);
    let through_window = omega.iter().any(|w| w.im != 0.0);
    // One curve per output channel of a model, or none.
    let curves = |model: Option<&dyn identify::Model>| -> anyhow::Result<Vec<_>> {
        Ok(match model {
            Some(model) => model_curves(model, r.maps, &f_hz, &omega)?
                .into_iter()
                .map(Some)
                .collect(),
            None => vec![None; m.outputs.len()],
        })
    };
    let predicted = curves(r.nominal)?;
    let fitted = curves(r.fitted)?;
    // The synthesis is computed at the analysis lines, the lines the plots show.
    let synthesized = |channel: &str| {
        let s = r.ident.synthesis.as_ref()?;
        let c = s.channels.iter().find(|c| c.channel == channel)?;
        Some(reports::ModelCurve {
            f_hz: s.f_hz.clone(),
            re: c.h.iter().map(|z| z.re).collect(),
            im: c.h.iter().map(|z| z.im).collect(),
        })
    };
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
            synthesized: synthesized(channel),
            modes_pred_hz: mode_hz(|m| m.f_pred_hz),
            modes_fit_hz: mode_hz(|m| m.f_fit_hz),
            violin_hz: violin_hz.clone(),
            models_through_window: through_window,
        });
    }
    Ok(plots)
}

fn decay_plot(d: &ChannelDecay) -> reports::DecayPlot {
    let fs = d.sample_rate_hz;
    let a = &d.mode.analysis;
    let signal = &d.mode.signal;
    let (envelope_t_s, envelope) =
        if a.envelope_amplitude.is_some() && a.end_sample > a.start_sample + 1 {
            // A few hundred points draw a smooth exponential.
            let span = a.start_sample..a.end_sample.min(signal.len());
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
        t_s: (0..signal.len()).map(|k| k as f64 / fs).collect(),
        x: signal.clone(),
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

fn uff_quantity(q: identify::Quantity) -> reports::UffQuantity {
    match q {
        identify::Quantity::Acceleration => reports::UffQuantity::Acceleration,
        identify::Quantity::Velocity => reports::UffQuantity::Velocity,
        identify::Quantity::Displacement => reports::UffQuantity::Displacement,
        identify::Quantity::Force => reports::UffQuantity::Force,
    }
}

/// The header of `frf.uff`: the channel quantities and the analysis date, the time of the
/// analysis in UTC or the `SOURCE_DATE_EPOCH` environment variable (seconds since 1970) when it
/// is set, so that a rebuild of the same inputs can give the same file.
pub fn uff_meta(exp: &Experiment) -> reports::UffMeta {
    let input = exp.input_channel();
    let when = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<i64>().ok())
        .unwrap_or_else(|| {
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs() as i64)
        });
    reports::UffMeta {
        experiment: exp.name.clone(),
        input_channel: input.map(|c| c.name.clone()).unwrap_or_default(),
        input_quantity: input.map_or(reports::UffQuantity::General, |c| uff_quantity(c.quantity)),
        output_quantity: reports::UffQuantity::General,
        channel_quantities: exp
            .output_channels()
            .map(|c| (c.name.clone(), uff_quantity(c.quantity)))
            .collect(),
        date: reports::uff_date(when),
    }
}
