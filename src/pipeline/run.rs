//! `ident run DIR`: the whole pipeline — ingest, spectra, predictions, nonparametric modes, the
//! model fit, violin modes and free decays — written atomically to `OUT` (default `DIR/report`).

use std::io::Write;

use anyhow::Context;

use ingest::Experiment;

use crate::cli::RunArgs;
use crate::failure::Usage;
use crate::pipeline::identification::{self, Identification};
use crate::pipeline::{decays, report, results, spectra};
use crate::progress::Progress;

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    if args.rerun && !cfg!(feature = "rerun") {
        return Err(Usage(
            "--rerun: this ident was built without the `rerun` feature; rebuild with \
             `cargo build --release --features rerun`"
                .into(),
        )
        .into());
    }
    let exp = Experiment::load(&args.dir)
        .with_context(|| format!("experiment {} is invalid", args.dir.display()))?;
    let progress = Progress::new(stages(&exp) + 1 + u64::from(args.rerun), args.quiet);
    let Analysis {
        measured,
        ident,
        decays: decay_data,
        summary,
    } = analyse(&exp, &progress)?;
    let table = measured
        .as_ref()
        .map(results::frf_table)
        .unwrap_or_default();
    let data = report::report_data(&report::RunResults {
        exp: &exp,
        measured: measured.as_ref(),
        ident: &ident,
        decays: &decay_data,
        summary: &summary,
    })?;
    let uff_meta = report::uff_meta(&exp);
    let json = reports::JsonFile::new("summary.json", &summary);
    let parquet = reports::ParquetFrf::new(&table);
    let html = reports::HtmlReport::new(&data);
    let uff = reports::UffFrf::new(&table, &uff_meta);
    let mut files: Vec<&dyn reports::Exporter> = vec![&json, &parquet, &html];
    if measured.is_some() {
        files.push(&uff);
    }
    #[cfg(feature = "rerun")]
    let rrd = if args.rerun {
        progress.stage(format!("{}: recording.rrd (runs re-read)", exp.name));
        let rrd = crate::pipeline::recording::recording(&exp, &data)?;
        progress.done();
        Some(rrd)
    } else {
        None
    };
    #[cfg(feature = "rerun")]
    if let Some(rrd) = &rrd {
        files.push(rrd);
    }
    let out = args.out.clone().unwrap_or_else(|| exp.dir.join("report"));
    progress.stage(format!("writing {}", out.display()));
    reports::OutputDir::new(&out)
        .write(&files)
        .with_context(|| format!("cannot write {}", out.display()))?;
    progress.finish();
    if !args.quiet {
        print_summary(&summary, &out)?;
    }
    Ok(())
}

/// Everything `ident run` computes for one experiment, before anything is written.
pub struct Analysis {
    /// The spectral stage, when the experiment has FRF runs.
    pub measured: Option<spectra::Spectra>,
    /// The model stage.
    pub ident: Identification,
    /// The free decays.
    pub decays: Vec<decays::ChannelDecay>,
    /// The contents of summary.json.
    pub summary: reports::Summary,
}

/// The number of progress stages of [`analyse`] for `exp`.
pub fn stages(exp: &Experiment) -> u64 {
    let frf = exp.runs.iter().any(|r| spectra::is_frf_run(r.kind));
    let decay = exp.runs.iter().any(|r| !spectra::is_frf_run(r.kind));
    u64::from(frf) + 1 + u64::from(decay)
}

/// Runs every stage on `exp`; refuses an experiment without runs.
pub fn analyse(exp: &Experiment, progress: &Progress) -> anyhow::Result<Analysis> {
    if exp.runs.is_empty() {
        return Err(Usage(format!(
            "{}: the experiment has no [[run]]: `ident run` analyses recordings; use `ident predict {}` \
             for the nominal model alone",
            exp.dir.join(ingest::MANIFEST_FILE).display(),
            exp.dir.display()
        ))
        .into());
    }
    let measured = if exp.runs.iter().any(|r| spectra::is_frf_run(r.kind)) {
        progress.stage(format!("{}: spectra", exp.name));
        let m = spectra::measure(exp)?;
        progress.done();
        Some(m)
    } else {
        None
    };
    progress.stage(format!("{}: predictions, modes and model fit", exp.name));
    let ident = identification::identify(exp, measured.as_ref())?;
    progress.done();
    let (decays, decay_warnings) = if exp.runs.iter().any(|r| !spectra::is_frf_run(r.kind)) {
        progress.stage(format!("{}: free decays", exp.name));
        let d = decays::measure(exp)?;
        progress.done();
        d
    } else {
        (Vec::new(), Vec::new())
    };
    let summary = summary(exp, measured.as_ref(), &ident, &decays, decay_warnings)?;
    Ok(Analysis {
        measured,
        ident,
        decays,
        summary,
    })
}

fn summary(
    exp: &Experiment,
    measured: Option<&spectra::Spectra>,
    ident: &Identification,
    decay_data: &[decays::ChannelDecay],
    decay_warnings: Vec<reports::WarningEntry>,
) -> anyhow::Result<reports::Summary> {
    let mut s = reports::Summary::new(exp.name.clone());
    if let Some(m) = measured {
        s.runs = results::run_summaries(m);
        s.frf = results::channel_summaries(m);
        s.warnings.extend(results::spectral_warnings(m));
    }
    for d in decay_data {
        if !s.runs.iter().any(|r| r.name == d.run) {
            let run = exp
                .run(&d.run)
                .expect("decays come from the manifest's runs");
            s.runs.push(reports::RunSummary {
                name: run.name.clone(),
                kind: run.kind.to_string(),
                sample_rate_hz: d.sample_rate_hz,
                n_samples: d.signal.len() as u64,
                channels: exp.channels.iter().map(|c| c.name.clone()).collect(),
            });
        }
    }
    // Runs in manifest order.
    s.runs
        .sort_by_key(|r| exp.runs.iter().position(|m| m.name == r.name));
    s.links = ident.links.clone();
    s.modes = ident.modes.clone();
    s.violin = ident.violin.clone();
    s.fit = ident.fit.clone();
    s.warnings.extend(ident.warnings.iter().cloned());
    s.decays = decays::results(decay_data);
    s.warnings.extend(decay_warnings);
    for d in decay_data {
        for w in &d.analysis.warnings {
            s.warnings.push(reports::WarningEntry {
                code: w.code.clone(),
                message: format!("run `{}`, channel `{}`: {}", d.run, d.channel, w.message),
            });
        }
    }
    Ok(s)
}

/// `value ± σ` with σ to two significant digits and the value to the same decimal place.
fn pm(v: Option<f64>, sd: Option<f64>, default_digits: usize) -> String {
    match (v, sd) {
        (Some(v), Some(sd)) if sd > 0.0 && sd.is_finite() => {
            let decimals = (1 - sd.log10().floor() as i32).clamp(0, 12) as usize;
            format!("{v:.decimals$} ± {sd:.decimals$}")
        }
        (Some(v), _) => format!("{v:.default_digits$}"),
        _ => "—".into(),
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".to_string(), |x| format!("{x:.digits$}"))
}

fn print_summary(s: &reports::Summary, out: &std::path::Path) -> std::io::Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{}", s.experiment)?;
    if !s.links.is_empty() {
        writeln!(
            o,
            "  {:<10} {:>12} {:>12} {:>20} {:>20}",
            "link", "k_pred N/m", "k_fit N/m", "correction ± σ", "ζ_fit ± σ"
        )?;
        for l in &s.links {
            let corr = pm(l.correction, l.correction_std, 4);
            writeln!(
                o,
                "  {:<10} {:>12} {:>12} {:>20} {:>20}",
                l.name,
                l.k_pred_n_per_m.map_or("—".into(), |k| format!("{k:.4e}")),
                l.k_fit_n_per_m.map_or("—".into(), |k| format!("{k:.4e}")),
                corr,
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
    writeln!(o, "report: {}", out.join("report.html").display())?;
    Ok(())
}
