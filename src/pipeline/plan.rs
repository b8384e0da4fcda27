//! `ident plan DIR --target KEY=VALUE... [--prior SUMMARY] --out OUT`: the shortest test that
//! reaches the targets (`identify::plan_test`), written as a simulation spec `ident simulate`
//! executes (`plan.toml`), one period of every band's excitation (`excitation-BAND.csv`, and
//! `excitation-BAND.wav` where the band's sample rate is a whole number of Hz), `plan.json` and
//! `plan.html`.
//!
//! The channels' noise comes from their `noise_asd` in the manifest, or else from the spread
//! between periods of the recorded period-locked runs (the noisiest run, per channel, so the
//! plan holds under every recorded condition); the shaker's amplitude limit from `[shaker]
//! amplitude`, or else from what the recorded runs drove (√2 × the input's RMS over each run's
//! band).

use std::collections::BTreeMap;

use anyhow::Context;

use ingest::Experiment;

use crate::cli::{Excitation, PlanArgs, Target};
use crate::failure::Usage;
use crate::pipeline::{report, spectra};

pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let exp = super::load(&args.dir)?;
    // OUT replaces a directory as a whole: only an earlier plan, never the experiment or
    // anything holding it.
    if args.out.exists() {
        let out = std::fs::canonicalize(&args.out)
            .with_context(|| format!("--out {}", args.out.display()))?;
        let dir =
            std::fs::canonicalize(&exp.dir).with_context(|| format!("{}", exp.dir.display()))?;
        if dir.starts_with(&out) || !out.join("plan.json").is_file() {
            return Err(Usage(format!(
                "--out {}: exists and is not the output of an earlier `ident plan` (no \
                 plan.json){}; remove it or choose another directory",
                args.out.display(),
                if dir.starts_with(&out) {
                    ", and it holds the experiment"
                } else {
                    ""
                }
            ))
            .into());
        }
    }
    let def = exp
        .model
        .as_ref()
        .ok_or_else(|| ingest::Error::NoModel {
            file: exp.manifest(),
            what: "`ident plan`".into(),
        })?
        .clone();
    let (input, outputs) = spectra::channels(&exp)?;
    let mut targets = identify::PlanTargets::default();
    for t in &args.targets {
        match *t {
            Target::CorrectionStd(v) => targets.correction_std = Some(v),
            Target::ZetaRelStd(v) => targets.zeta_rel_std = Some(v),
            Target::FRelStd(v) => targets.f_rel_std = Some(v),
            Target::ViolinFound => targets.violin_found = true,
        }
    }
    let mut design = identify::DesignConfig {
        excitation: match args.excitation {
            Excitation::Chirp => identify::ExcitationKind::Chirp,
            Excitation::Multisine => identify::ExcitationKind::Multisine,
        },
        ..identify::DesignConfig::default()
    };
    if let Some(u) = args.frequency_uncertainty {
        design.nominal_frequency_uncertainty = u;
    }
    let prior = match &args.prior {
        None => identify::Prior::design(&def, &design)
            .with_context(|| format!("{}: [model]", exp.manifest().display()))?,
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("--prior {}: cannot read it", path.display()))?;
            let s = reports::Summary::from_json(&text)
                .map_err(|e| Usage(format!("--prior {}: {e}", path.display())))?;
            identify::Prior::from_fit(
                &def,
                &path.display().to_string(),
                &s.links,
                s.fit.as_ref(),
                &s.violin,
            )
            .map_err(|e| Usage(format!("--prior {}: {e}", path.display())))?
        }
    };
    let recorded = Recorded::of(&exp, input.noise_asd.is_some())?;
    let noise = channel_noise(&exp, &outputs, recorded.as_ref())?;
    let shaker = exp.shaker.clone().unwrap_or_default();
    let limits = shaker
        .limits_or(|| recorded.as_ref().and_then(|r| r.amplitude.clone()))
        .ok_or_else(|| {
            Usage(format!(
                "{}: no [shaker] amplitude and no recorded run to take the shaker's limit from; \
                 add [shaker] amplitude = PEAK (docs/formats/experiment.md)",
                exp.manifest().display()
            ))
        })?;
    let range_hz = analysis_range(&exp, recorded.as_ref())?;
    if !targets.violin_found
        && let Some(flag) = [
            ("--violin-coupling", args.violin_coupling),
            ("--violin-damping", args.violin_damping),
            ("--violin-uncertainty", args.violin_uncertainty),
        ]
        .iter()
        .find_map(|(flag, v)| v.map(|_| flag))
    {
        return Err(Usage(format!(
            "{flag} is for --target violin=found, which is not given"
        ))
        .into());
    }
    let d = identify::ViolinAssumption::default();
    let assume = identify::ViolinAssumption {
        coupling: args.violin_coupling.unwrap_or(d.coupling),
        damping_ratio: args.violin_damping.unwrap_or(d.damping_ratio),
        frequency_uncertainty: args.violin_uncertainty.unwrap_or(d.frequency_uncertainty),
    };
    let prior = if targets.violin_found {
        prior
            .with_violin(&def, &assume, range_hz)
            .map_err(|e| Usage(format!("{}: {e}", exp.manifest().display())))?
    } else {
        prior
    };
    let maps = exp.channel_maps(prior.model.model())?;
    let resonances = prior.resonances(range_hz)?;
    let violin = prior.violin_resonances();
    let setting = identify::PlanSetting {
        nominal: &prior.model,
        maps: &maps,
        outputs: &outputs,
        noise: &noise.noise,
        range_hz,
        params: &exp.analysis.fit,
        design_factors: &prior.spec.stiffness_factors,
        violin: prior.violin_check(),
    };
    let inputs = identify::PlanInputs {
        resonances: &resonances,
        violin: &violin,
        limits: &limits,
        input: input.quantity,
    };
    let search = identify::SearchConfig {
        max_duration_s: limits
            .max_test_s
            .unwrap_or(identify::SearchConfig::default().max_duration_s),
        ..identify::SearchConfig::default()
    };
    let plan = identify::plan_test(&setting, &inputs, &targets, &design, &search)
        .with_context(|| format!("{}: planning failed", exp.manifest().display()))?;
    let parasitic = match prior.model.chain() {
        Some(c) => c.link_predictions_up_to(range_hz.1, 64)?,
        None => Vec::new(),
    };
    let excitations: Vec<(String, Vec<f64>)> = plan
        .chosen
        .bands
        .iter()
        .map(|b| {
            let x = b.signal()?;
            Ok((format!("excitation-{}.csv", b.name), x))
        })
        .collect::<anyhow::Result<_>>()?;
    let wav_names: Vec<String> = plan
        .chosen
        .bands
        .iter()
        .map(|b| format!("excitation-{}.wav", b.name))
        .collect();
    let wavs: Vec<Option<reports::ExcitationWav>> = excitations
        .iter()
        .zip(&plan.chosen.bands)
        .zip(&wav_names)
        .map(|(((_, x), b), name)| reports::ExcitationWav::new(name, b.sample_rate_hz, x))
        .collect();
    let summary = reports::PlanSummary::new(&reports::PlanFacts {
        experiment: &exp.name,
        input: &input.name,
        input_unit: &input.unit.to_string(),
        prior: match &args.prior {
            None => "the design model".into(),
            Some(p) => format!("the fit in {}", p.display()),
        },
        frequency_uncertainty: prior.frequency_uncertainty,
        range_hz,
        targets: &targets,
        noise: &noise.entries,
        noise_source: &noise.source,
        limits: &limits,
        limits_source: if shaker.amplitude.is_some() {
            "the manifest's [shaker] amplitude"
        } else {
            "the recorded runs (the peak of a chirp of each run's input RMS, over its band)"
        },
        resonances: &resonances,
        violin: targets.violin_found.then_some(&assume),
        parasitic: &parasitic,
        plan: &plan,
        excitation_files: &excitations.iter().map(|e| e.0.clone()).collect::<Vec<_>>(),
        excitation_wavs: &wavs
            .iter()
            .zip(&wav_names)
            .map(|(w, name)| w.as_ref().map(|_| name.clone()))
            .collect::<Vec<_>>(),
    });
    let asd: BTreeMap<String, f64> = noise
        .entries
        .iter()
        .map(|e| (e.channel.clone(), e.asd))
        .collect();
    let header = reports::plan_toml_header(&summary);
    let spec_text = ingest::PlanSpec {
        manifest: &exp.manifest(),
        seed: args.seed,
        truth: &prior.spec,
        noise_asd: &asd,
        bands: &plan.chosen.bands,
        header: &header,
    }
    .text()?;
    let version = report::version();
    let toml_file = reports::TextFile::new("plan.toml", &spec_text);
    let json = reports::JsonFile::new("plan.json", &summary);
    let html = reports::PlanHtml::new(&summary, &version);
    let csvs: Vec<reports::ExcitationCsv> = excitations
        .iter()
        .zip(&plan.chosen.bands)
        .map(|((name, x), b)| reports::ExcitationCsv::new(name, &input.name, b.sample_rate_hz, x))
        .collect();
    let mut files: Vec<&dyn reports::Exporter> = vec![&toml_file, &json, &html];
    files.extend(csvs.iter().map(|c| c as &dyn reports::Exporter));
    files.extend(wavs.iter().flatten().map(|w| w as &dyn reports::Exporter));
    reports::OutputDir::new(&args.out)
        .write(&files)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    if !args.quiet {
        print!("{}", reports::plan_text(&summary, &args.out));
    }
    Ok(())
}

/// What the recorded runs say of the noise and of the shaker, read when the manifest does not.
struct Recorded {
    /// Per period-locked run: its name and its channels' noise.
    noise: Vec<(String, dsp::ChannelNoise)>,
    /// The envelope of what the runs drove.
    amplitude: Option<identify::AmplitudeLimit>,
    /// The union of the runs' bands.
    bands: Vec<(f64, f64)>,
}

impl Recorded {
    /// The recorded runs' spectra, when some channel lacks `noise_asd` or the manifest lacks
    /// `[shaker] amplitude`; `None` when nothing is needed of them or there are none.
    fn of(exp: &Experiment, input_has_noise: bool) -> anyhow::Result<Option<Recorded>> {
        let every_noise = input_has_noise && exp.output_channels().all(|c| c.noise_asd.is_some());
        let has_amplitude = exp.shaker.as_ref().is_some_and(|s| s.amplitude.is_some());
        if (every_noise && has_amplitude) || !exp.runs.iter().any(|r| r.kind.gives_frf()) {
            return Ok(None);
        }
        let s = spectra::measure(exp, false)?;
        let noise = s
            .measured
            .runs
            .iter()
            .filter_map(|r| r.noise().map(|n| (r.name.clone(), n)))
            .collect();
        let driven: Vec<((f64, f64), f64)> = s
            .measured
            .runs
            .iter()
            .zip(&s.runs)
            .filter_map(|(r, read)| Some((r.band_hz, std::f64::consts::SQRT_2 * read.input_rms?)))
            .filter(|(_, peak)| *peak > 0.0)
            .collect();
        let amplitude = if driven.is_empty() {
            None
        } else {
            Some(identify::AmplitudeLimit::from_runs(&driven)?)
        };
        Ok(Some(Recorded {
            noise,
            amplitude,
            bands: s.measured.runs.iter().map(|r| r.band_hz).collect(),
        }))
    }
}

/// The noise the plan assumes, per channel, and where it came from.
struct PlanNoise {
    noise: dsp::ChannelNoise,
    entries: Vec<reports::ChannelNoiseEntry>,
    source: String,
}

/// Every channel's noise: its manifest `noise_asd`, or the largest the recorded runs show.
fn channel_noise(
    exp: &Experiment,
    outputs: &[String],
    recorded: Option<&Recorded>,
) -> anyhow::Result<PlanNoise> {
    let input = exp.input_channel().expect("checked by the caller");
    let runs = recorded.map_or(&[][..], |r| &r.noise[..]);
    let from_runs = |pick: &dyn Fn(&dsp::ChannelNoise) -> f64| -> Option<f64> {
        runs.iter()
            .map(|(_, n)| pick(n))
            .filter(|v| v.is_finite())
            .reduce(f64::max)
    };
    let missing = |name: &str| {
        Usage(format!(
            "{}: channel `{name}` has no noise_asd and no recorded period-locked run shows its \
             noise; add noise_asd to its [[channel]] (docs/formats/experiment.md)",
            exp.manifest().display()
        ))
    };
    let input_asd = match input.noise_asd {
        Some(a) => a,
        None => from_runs(&|n| n.input_asd).ok_or_else(|| missing(&input.name))?,
    };
    let mut output_asd = Vec::new();
    for (i, name) in outputs.iter().enumerate() {
        let c = exp
            .channels
            .iter()
            .find(|c| &c.name == name)
            .expect("an output channel");
        output_asd.push(match c.noise_asd {
            Some(a) => a,
            None => from_runs(&|n| n.output_asd.get(i).copied().unwrap_or(f64::NAN))
                .ok_or_else(|| missing(name))?,
        });
    }
    let all_manifest =
        input.noise_asd.is_some() && exp.output_channels().all(|c| c.noise_asd.is_some());
    let source = if all_manifest {
        "the manifest's noise_asd".to_string()
    } else {
        format!(
            "the spread between periods of the recorded runs ({}), the largest per channel{}",
            runs.iter()
                .map(|r| r.0.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            if exp.channels.iter().any(|c| c.noise_asd.is_some()) {
                "; noise_asd where the manifest gives it"
            } else {
                ""
            }
        )
    };
    let mut entries = vec![reports::ChannelNoiseEntry {
        channel: input.name.clone(),
        asd: input_asd,
    }];
    entries.extend(
        outputs
            .iter()
            .zip(&output_asd)
            .map(|(c, &asd)| reports::ChannelNoiseEntry {
                channel: c.clone(),
                asd,
            }),
    );
    Ok(PlanNoise {
        noise: dsp::ChannelNoise {
            input_asd,
            output_asd,
        },
        entries,
        source,
    })
}

/// The manifest's `[analysis] frequency_range_hz`, or the union of the recorded runs' bands
/// (as read, or as the manifest gives them).
fn analysis_range(exp: &Experiment, recorded: Option<&Recorded>) -> anyhow::Result<(f64, f64)> {
    if let Some([lo, hi]) = exp.analysis.spectral.frequency_range_hz {
        return Ok((lo, hi));
    }
    let given: Vec<(f64, f64)> = exp
        .runs
        .iter()
        .filter_map(|r| r.band_hz.map(|[lo, hi]| (lo, hi)))
        .collect();
    let bands = recorded.map_or(&given[..], |r| &r.bands[..]);
    let lo = bands.iter().map(|b| b.0).fold(f64::INFINITY, f64::min);
    let hi = bands.iter().map(|b| b.1).fold(0.0, f64::max);
    if lo < hi {
        return Ok((lo, hi));
    }
    Err(Usage(format!(
        "{}: no [analysis] frequency_range_hz and no recorded run to take the range from",
        exp.manifest().display()
    ))
    .into())
}
