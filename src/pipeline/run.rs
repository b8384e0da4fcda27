//! `ident run DIR`: the whole pipeline — ingest, spectra, predictions, nonparametric modes, the
//! model fit, violin modes and free decays — written atomically to `OUT` (default `DIR/report`).

use std::io::Write;

use anyhow::Context;

use ingest::Experiment;

use crate::cli::RunArgs;
use crate::failure::Usage;
use crate::pipeline::decays::{self, Decays};
use crate::pipeline::spectra::{self, Spectra};
use crate::pipeline::{report, results};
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
    let exp = super::load(&args.dir)?;
    let progress = Progress::new(stages(&exp) + 1 + u64::from(args.rerun), args.quiet);
    let analysis = analyse(&exp, &progress, args.rerun)?;
    let measured = analysis.spectra.as_ref().map(|s| &s.measured);
    let table = measured.map(results::frf_table).unwrap_or_default();
    let data = report::report_data(&report::RunResults {
        exp: &exp,
        spectra: analysis.spectra.as_ref(),
        nominal: analysis.nominal.as_ref().map(identify::BuiltModel::model),
        fitted: analysis.ident.fitted.as_deref(),
        ident: &analysis.ident,
        maps: &analysis.maps,
        decays: &analysis.decays,
        summary: &analysis.summary,
    })?;
    let uff_meta = report::uff_meta(&exp);
    let json = reports::JsonFile::new("summary.json", &analysis.summary);
    let parquet = reports::ParquetFrf::new(&table);
    let html = reports::HtmlReport::new(&data);
    let uff = reports::UffFrf::new(&table, &uff_meta);
    let mut files: Vec<&dyn reports::Exporter> = vec![&json, &parquet, &html];
    if measured.is_some() {
        files.push(&uff);
    }
    #[cfg(feature = "rerun")]
    let rrd = if args.rerun {
        progress.stage(format!("{}: recording.rrd", exp.name));
        let series: Vec<reports::TimeSeries> = analysis
            .spectra
            .iter()
            .flat_map(|s| s.series.iter())
            .chain(&analysis.decays.series)
            .cloned()
            .collect();
        let units = exp
            .channels
            .iter()
            .map(|c| (c.name.clone(), c.unit.to_string()))
            .collect();
        let rrd =
            reports::RerunRecording::new(&exp.name, &exp.description, &series, &units, &data)?;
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
        std::io::stdout()
            .lock()
            .write_all(reports::run_summary(&analysis.summary, &out).as_bytes())?;
    }
    Ok(())
}

/// Everything `ident run` computes for one experiment, before anything is written.
pub struct Analysis {
    /// The nominal model, built once; `None` for a model-free experiment.
    pub nominal: Option<identify::BuiltModel>,
    /// Where every output channel reads the model (none without a model).
    pub maps: Vec<identify::ChannelMap>,
    /// The spectral stage, when the experiment has FRF runs.
    pub spectra: Option<Spectra>,
    /// The model stage.
    pub ident: identify::Identification,
    /// The free decays.
    pub decays: Decays,
    /// The contents of summary.json.
    pub summary: reports::Summary,
}

/// The number of progress stages of [`analyse`] for `exp`.
pub fn stages(exp: &Experiment) -> u64 {
    let frf = exp.runs.iter().any(|r| r.kind.gives_frf());
    let decay = exp.runs.iter().any(|r| !r.kind.gives_frf());
    u64::from(frf) + 1 + u64::from(decay)
}

/// Runs every stage on `exp`; refuses an experiment without runs. With `keep_series`, the
/// passes keep the decimated time series of every run (for `recording.rrd`).
pub fn analyse(
    exp: &Experiment,
    progress: &Progress,
    keep_series: bool,
) -> anyhow::Result<Analysis> {
    if exp.runs.is_empty() {
        return Err(Usage(format!(
            "{}: the experiment has no [[run]]: `ident run` analyses recordings; use `ident predict {}` \
             for the nominal model alone",
            exp.manifest().display(),
            exp.dir.display()
        ))
        .into());
    }
    let nominal = exp.build_model()?;
    let maps = match &nominal {
        Some(n) => exp.channel_maps(n.model())?,
        None => Vec::new(),
    };
    // The free decays depend on nothing else: they run beside the spectral and model stages.
    let (front, decays) = std::thread::scope(|scope| {
        let decays = scope.spawn(|| -> anyhow::Result<Decays> {
            if !exp.runs.iter().any(|r| !r.kind.gives_frf()) {
                return Ok(Decays::default());
            }
            progress.stage(format!("{}: free decays", exp.name));
            let d = decays::measure(exp, keep_series)?;
            progress.done();
            Ok(d)
        });
        type Front = (
            Option<Spectra>,
            identify::Identification,
            Vec<identify::ModeTrack>,
        );
        let front = (|| -> anyhow::Result<Front> {
            let spectra = if exp.runs.iter().any(|r| r.kind.gives_frf()) {
                progress.stage(format!("{}: spectra", exp.name));
                let s = spectra::measure(exp, keep_series)?;
                progress.done();
                Some(s)
            } else {
                None
            };
            let measured = spectra.as_ref().map(|s| &s.measured);
            let ident = match &nominal {
                Some(nominal) => {
                    progress.stage(format!("{}: predictions, modes and model fit", exp.name));
                    identify::identify(nominal, &maps, measured, &exp.analysis.fit).with_context(
                        || format!("{}: the model stage failed", exp.manifest().display()),
                    )?
                }
                None => {
                    progress.stage(format!("{}: measured modes", exp.name));
                    identify::identify_model_free(measured)
                }
            };
            // Every band tested at several levels: its modes level by level.
            let levels = match &spectra {
                Some(s) if !s.levels.is_empty() => identify::level_study(
                    &s.measured.outputs,
                    &s.measured.runs,
                    s.measured.grid.range_hz(),
                    &s.levels,
                )
                .with_context(|| format!("{}: the level study failed", exp.manifest().display()))?,
                _ => Vec::new(),
            };
            progress.done();
            Ok((spectra, ident, levels))
        })();
        let decays = decays
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (front, decays)
    });
    let (spectra, ident, level_dependence) = front?;
    let decays = decays?;
    let mut summary = summary(exp, spectra.as_ref(), &ident, &decays);
    summary
        .warnings
        .extend(reports::level_warnings(&level_dependence));
    summary.level_dependence = level_dependence;
    Ok(Analysis {
        nominal,
        maps,
        spectra,
        ident,
        decays,
        summary,
    })
}

fn summary(
    exp: &Experiment,
    spectra: Option<&Spectra>,
    ident: &identify::Identification,
    decays: &Decays,
) -> reports::Summary {
    let mut s = reports::Summary::new(exp.name.clone());
    s.warnings.extend(
        exp.warnings
            .iter()
            .map(|w| results::warning(w.code(), w.to_string())),
    );
    s.runs = results::run_summaries(
        exp,
        spectra
            .into_iter()
            .flat_map(|s| &s.runs)
            .chain(&decays.runs),
        spectra.map(|s| &s.measured),
    );
    if let Some(sp) = spectra {
        s.frf = results::channel_summaries(&sp.measured);
        s.warnings.extend(results::spectral_warnings(&sp.measured));
    }
    s.links = ident.links.clone();
    s.modes = ident.modes.clone();
    s.measured_modes = ident.measured_modes.clone();
    if let Some(synthesis) = &ident.synthesis {
        for f in &mut s.frf {
            if let Some(c) = synthesis.channels.iter().find(|c| c.channel == f.channel) {
                f.synthesis_error = Some(c.error).filter(|v| v.is_finite());
                f.synthesis_correlation = Some(c.correlation).filter(|v| v.is_finite());
            }
        }
    }
    if let Some(sp) = spectra {
        s.warnings
            .extend(results::sweep_warnings(&sp.measured, &ident.measured_modes));
    }
    s.violin = ident.violin.clone();
    s.fit = ident.fit.clone();
    s.warnings.extend(
        ident
            .warnings
            .iter()
            .map(|w| results::warning(w.code(), w.to_string())),
    );
    s.decays = results::decay_results(decays);
    s.warnings.extend(decays.warnings.iter().cloned());
    s.warnings.extend(results::decay_warnings(decays));
    s
}
