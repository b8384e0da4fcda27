//! The outputs of `ident plan`: `plan.json` ([`PlanSummary`], schema `ident.plan/1`), `plan.html`
//! ([`PlanHtml`]), the excitation of every band as CSV ([`ExcitationCsv`]) and WAV
//! ([`ExcitationWav`]), the header of
//! `plan.toml` ([`plan_toml_header`]) and what the command prints ([`plan_text`]).

use std::fmt::Write as _;
use std::io::Cursor;
use std::path::Path;

use plotters::prelude::*;
use polars::prelude::{Column, CsvWriter, DataFrame, SerWriter};
use serde::{Deserialize, Serialize};

use identify::{
    BandExcitation, DETECTION_PROBABILITY, LinkPrediction, PlanTargets, PlannedTest, Resonance,
    ShakerLimits, TargetKind, TestPlan, ViolinAssumption,
};

use crate::format::sig;
use crate::{ChannelNoiseEntry, Error, Exporter};

/// The schema tag of `plan.json`.
pub const PLAN_SCHEMA: &str = "ident.plan/1";

/// What a plan is made of, gathered by the command.
pub struct PlanFacts<'a> {
    /// The experiment's name.
    pub experiment: &'a str,
    /// The input channel and its unit.
    pub input: &'a str,
    /// Its unit.
    pub input_unit: &'a str,
    /// Where the prior comes from.
    pub prior: String,
    /// The relative uncertainty of the prior's mode frequencies.
    pub frequency_uncertainty: f64,
    /// The analysis range, Hz.
    pub range_hz: (f64, f64),
    /// The targets.
    pub targets: &'a PlanTargets,
    /// Every channel's noise, the input first.
    pub noise: &'a [ChannelNoiseEntry],
    /// Where the noise comes from.
    pub noise_source: &'a str,
    /// The shaker's limits.
    pub limits: &'a ShakerLimits,
    /// Where they come from.
    pub limits_source: &'a str,
    /// The prior's modes in the analysis range.
    pub resonances: &'a [Resonance],
    /// What the `violin_found` target assumes, when it is given.
    pub violin: Option<&'a ViolinAssumption>,
    /// The links' violin and internal modes, predicted.
    pub parasitic: &'a [LinkPrediction],
    /// The plan.
    pub plan: &'a TestPlan,
    /// The excitation file of every chosen band, in band order.
    pub excitation_files: &'a [String],
    /// Its WAV file, where the band's sample rate is a whole number of Hz.
    pub excitation_wavs: &'a [Option<String>],
}

/// `plan.json`: the planned test, the naive one and what each reaches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Always [`PLAN_SCHEMA`].
    pub schema: String,
    /// The experiment.
    pub experiment: String,
    /// The input channel.
    pub input: String,
    /// Its unit.
    pub input_unit: String,
    /// Where the prior comes from.
    pub prior: String,
    /// The relative uncertainty of the prior's mode frequencies that every band covers.
    pub frequency_uncertainty: f64,
    /// The analysis range, Hz.
    pub range_hz: [f64; 2],
    /// The targets, by name (`correction_std`, `zeta_rel_std`, `f_rel_std`, `violin_found`).
    pub targets: Vec<PlanTargetEntry>,
    /// What the `violin_found` target assumes of violin modes no earlier test measured
    /// (extension; absent without that target).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub violin: Option<ViolinAssumptionEntry>,
    /// The noise assumed, per channel (one-sided ASD, unit/√Hz).
    pub noise: Vec<ChannelNoiseEntry>,
    /// Where it comes from.
    pub noise_source: String,
    /// The peak input amplitude allowed, piecewise constant.
    pub limits: Vec<LimitEntry>,
    /// The stroke, m.
    pub stroke_m: Option<f64>,
    /// The longest test allowed, s.
    pub max_test_s: Option<f64>,
    /// Where the limits come from.
    pub limits_source: String,
    /// The prior's modes in the analysis range, with the band that holds each.
    pub modes: Vec<PlanModeEntry>,
    /// The predicted violin and internal modes in the analysis range, with the band that holds
    /// each (`null`: not excited, a stated choice of the plan).
    pub parasitic: Vec<ParasiticEntry>,
    /// The test chosen.
    pub planned: PlannedEntry,
    /// One chirp over the analysis range with the fewest periods that meet the targets.
    pub naive: PlannedEntry,
    /// The same chirp in the planned test's time.
    pub naive_same_time: PlannedEntry,
    /// Every grouping of the modes into bands that was tried.
    pub candidates: Vec<PlannedEntry>,
}

/// One target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanTargetEntry {
    /// `correction_std`, `zeta_rel_std` or `f_rel_std`.
    pub kind: String,
    /// Its bound.
    pub value: f64,
}

/// What the `violin_found` target assumes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViolinAssumptionEntry {
    /// Each wire's coupling ε of its violin modes into its stiffness.
    pub coupling: f64,
    /// Each violin mode's damping ratio.
    pub damping_ratio: f64,
    /// The relative uncertainty of a predicted violin frequency.
    pub frequency_uncertainty: f64,
    /// The probability with which each is to be found.
    pub detection_probability: f64,
}

/// One piece of the amplitude limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitEntry {
    /// From, Hz.
    pub lo_hz: f64,
    /// To, Hz (`null`: no upper end).
    pub hi_hz: Option<f64>,
    /// Peak input amplitude, input unit.
    pub peak: f64,
}

/// A mode of the prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanModeEntry {
    /// 1-based index.
    pub index: usize,
    /// Frequency, Hz.
    pub f_hz: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// The planned band that holds it, `null` when none can.
    pub band: Option<String>,
}

/// A predicted violin or internal mode of a link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParasiticEntry {
    /// The link.
    pub link: String,
    /// `violin` or `internal`.
    pub kind: String,
    /// Order (1-based).
    pub order: usize,
    /// Predicted frequency, Hz.
    pub f_hz: f64,
    /// The planned band that excites it, `null` when none does.
    pub band: Option<String>,
}

/// A test: its bands, time and predicted values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedEntry {
    /// The bands, in frequency order.
    pub bands: Vec<BandEntry>,
    /// The whole test's time, s.
    pub duration_s: f64,
    /// Whether every target is met.
    pub met: bool,
    /// Every target of every link.
    pub values: Vec<TargetValueEntry>,
}

/// One band of a test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandEntry {
    /// The run's name.
    pub name: String,
    /// The chirp's band, Hz.
    pub band_hz: [f64; 2],
    /// Period, s.
    pub period_s: f64,
    /// Periods recorded, the first (the transient) included.
    pub periods: usize,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Peak input amplitude, input unit.
    pub amplitude: f64,
    /// The input's power spectral density at the lines driven at the full level, unit²/Hz
    /// (A²/(2B) for a chirp of peak A over B Hz).
    pub psd: f64,
    /// `chirp` (a band-limited periodic chirp) or `multisine` (extension; `chirp` in older
    /// files).
    #[serde(default = "chirp")]
    pub excitation: String,
    /// A multisine's relative line amplitudes `[lo_hz, hi_hz, level]` where they are not 1
    /// (extension; absent for a chirp or a flat multisine).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub levels: Vec<[f64; 3]>,
    /// Its time, s.
    pub duration_s: f64,
    /// One period of its excitation (`excitation-BAND.csv`), for the chosen test.
    #[serde(default)]
    pub file: Option<String>,
    /// The same as a WAV file normalised to a peak of 1 (`excitation-BAND.wav`), for the
    /// chosen test where the sample rate is a whole number of Hz (extension).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wav: Option<String>,
}

/// A target of a link or a mode, predicted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetValueEntry {
    /// The link, the mode (`mode N`) or the violin mode (`LINK violin N`).
    pub name: String,
    /// `correction_std`, `zeta_rel_std`, `f_rel_std` or `violin_found` (the probability that
    /// the violin search misses the violin mode; at most 1 − `detection_probability`: found).
    pub kind: String,
    /// The predicted value (`null`: the identification would withhold it).
    pub predicted: Option<f64>,
    /// The target.
    pub target: f64,
    /// Whether it is met.
    pub met: bool,
    /// For a violin mode no band finds within the limits, the best value its band reaches
    /// there (extension; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_reachable: Option<f64>,
}

fn chirp() -> String {
    "chirp".into()
}

impl BandEntry {
    /// The stretches of its band with their input PSD: the full level's, times each relative
    /// level squared where `levels` gives one.
    fn pieces(&self) -> Vec<(f64, f64, f64)> {
        let [lo, hi] = self.band_hz;
        let mut cuts = vec![lo, hi];
        for l in &self.levels {
            cuts.extend([l[0].clamp(lo, hi), l[1].clamp(lo, hi)]);
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        cuts.windows(2)
            .map(|w| {
                let mid = 0.5 * (w[0] + w[1]);
                let level = self
                    .levels
                    .iter()
                    .rev()
                    .find(|l| mid >= l[0] && mid <= l[1])
                    .map_or(1.0, |l| l[2]);
                (w[0], w[1], self.psd * level * level)
            })
            .collect()
    }
}

fn kind_name(k: TargetKind) -> &'static str {
    match k {
        TargetKind::CorrectionStd => "correction_std",
        TargetKind::ZetaRelStd => "zeta_rel_std",
        TargetKind::FRelStd => "f_rel_std",
        TargetKind::ViolinFound => "violin_found",
    }
}

fn entry(t: &PlannedTest, files: &[String], wavs: &[Option<String>]) -> PlannedEntry {
    PlannedEntry {
        bands: t
            .bands
            .iter()
            .enumerate()
            .map(|(i, b)| BandEntry {
                name: b.name.clone(),
                band_hz: [b.band_hz.0, b.band_hz.1],
                period_s: b.period_samples() as f64 / b.sample_rate_hz,
                periods: b.periods,
                sample_rate_hz: b.sample_rate_hz,
                amplitude: b.amplitude,
                psd: b.psd().unwrap_or(f64::NAN),
                excitation: match b.excitation {
                    BandExcitation::Chirp(_) => "chirp".into(),
                    BandExcitation::Multisine(_) => "multisine".into(),
                },
                levels: match &b.excitation {
                    BandExcitation::Multisine(levels) => {
                        levels.iter().map(|l| [l.lo_hz, l.hi_hz, l.level]).collect()
                    }
                    BandExcitation::Chirp(_) => Vec::new(),
                },
                duration_s: b.duration_s(),
                file: files.get(i).cloned(),
                wav: wavs.get(i).cloned().flatten(),
            })
            .collect(),
        duration_s: t.duration_s,
        met: t.met,
        values: t
            .values
            .iter()
            .map(|v| TargetValueEntry {
                name: v.name.clone(),
                kind: kind_name(v.kind).into(),
                predicted: Some(v.predicted).filter(|p| p.is_finite()),
                target: v.target,
                met: v.is_met(),
                best_reachable: v.best_reachable,
            })
            .collect(),
    }
}

fn band_holding(t: &PlannedTest, f: f64) -> Option<String> {
    t.bands
        .iter()
        .find(|b| f >= b.band_hz.0 && f <= b.band_hz.1)
        .map(|b| b.name.clone())
}

impl PlanSummary {
    /// The summary of `facts`.
    pub fn new(facts: &PlanFacts<'_>) -> PlanSummary {
        let plan = facts.plan;
        let mut targets = Vec::new();
        if let Some(v) = facts.targets.correction_std {
            targets.push(PlanTargetEntry {
                kind: "correction_std".into(),
                value: v,
            });
        }
        if let Some(v) = facts.targets.zeta_rel_std {
            targets.push(PlanTargetEntry {
                kind: "zeta_rel_std".into(),
                value: v,
            });
        }
        if let Some(v) = facts.targets.f_rel_std {
            targets.push(PlanTargetEntry {
                kind: "f_rel_std".into(),
                value: v,
            });
        }
        if facts.targets.violin_found {
            targets.push(PlanTargetEntry {
                kind: "violin_found".into(),
                value: 1.0 - DETECTION_PROBABILITY,
            });
        }
        let (lo, hi) = facts.range_hz;
        let mut parasitic = Vec::new();
        for l in facts.parasitic {
            for (kind, list) in [("violin", &l.violin_hz), ("internal", &l.internal_hz)] {
                for (i, &f) in list.iter().enumerate() {
                    if f >= lo && f <= hi {
                        parasitic.push(ParasiticEntry {
                            link: l.name.clone(),
                            kind: kind.into(),
                            order: i + 1,
                            f_hz: f,
                            band: band_holding(&plan.chosen, f),
                        });
                    }
                }
            }
        }
        parasitic.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
        PlanSummary {
            schema: PLAN_SCHEMA.into(),
            experiment: facts.experiment.into(),
            input: facts.input.into(),
            input_unit: facts.input_unit.into(),
            prior: facts.prior.clone(),
            frequency_uncertainty: facts.frequency_uncertainty,
            range_hz: [lo, hi],
            targets,
            violin: facts.violin.map(|v| ViolinAssumptionEntry {
                coupling: v.coupling,
                damping_ratio: v.damping_ratio,
                frequency_uncertainty: v.frequency_uncertainty,
                detection_probability: DETECTION_PROBABILITY,
            }),
            noise: facts.noise.to_vec(),
            noise_source: facts.noise_source.into(),
            limits: facts
                .limits
                .amplitude
                .segments()
                .iter()
                .map(|s| LimitEntry {
                    lo_hz: s.lo_hz,
                    hi_hz: Some(s.hi_hz).filter(|h| h.is_finite()),
                    peak: s.peak,
                })
                .collect(),
            stroke_m: facts.limits.stroke_m,
            max_test_s: facts.limits.max_test_s,
            limits_source: facts.limits_source.into(),
            modes: facts
                .resonances
                .iter()
                .map(|m| PlanModeEntry {
                    index: m.index,
                    f_hz: m.f_hz,
                    zeta: m.zeta,
                    band: band_holding(&plan.chosen, m.f_hz),
                })
                .collect(),
            parasitic,
            planned: entry(&plan.chosen, facts.excitation_files, facts.excitation_wavs),
            naive: entry(&plan.naive, &[], &[]),
            naive_same_time: entry(&plan.naive_same_time, &[], &[]),
            candidates: plan.candidates.iter().map(|c| entry(c, &[], &[])).collect(),
        }
    }

    /// The worst predicted value over its target of `t`, by kind.
    fn worst(t: &PlannedEntry, kind: &str) -> Option<(f64, f64)> {
        t.values
            .iter()
            .filter(|v| v.kind == kind)
            .map(|v| (v.predicted.unwrap_or(f64::INFINITY), v.target))
            .max_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)))
    }
}

fn bands_text(t: &PlannedEntry) -> String {
    t.bands
        .iter()
        .map(|b| {
            format!(
                "{}–{} Hz {} × {} s",
                sig(b.band_hz[0], 4),
                sig(b.band_hz[1], 4),
                b.periods,
                sig(b.period_s, 4)
            )
        })
        .collect::<Vec<_>>()
        .join(" + ")
}

fn verdict(t: &PlannedEntry) -> String {
    let violin = |v: &&TargetValueEntry| v.kind == "violin_found";
    let (found, of) = (
        t.values.iter().filter(violin).filter(|v| v.met).count(),
        t.values.iter().filter(violin).count(),
    );
    let others_met = t.values.iter().filter(|v| !violin(v)).all(|v| v.met);
    if t.met {
        "meets every target".into()
    } else if of > found && others_met {
        format!("finds {found} of {of} violin modes and meets every other target")
    } else {
        "misses a target".into()
    }
}

/// The comment lines that open `plan.toml`.
pub fn plan_toml_header(s: &PlanSummary) -> Vec<String> {
    let mut h = vec![
        format!(
            "The test `ident plan` designed for {} on {}; `ident simulate plan.toml --out DIR`",
            s.experiment, s.prior
        ),
        "executes it with the prior as the truth and the planned noise (each channel's noise_asd)."
            .into(),
        format!(
            "Planned: {:.1} s ({}), {}.",
            s.planned.duration_s,
            bands_text(&s.planned),
            verdict(&s.planned)
        ),
        format!(
            "One broadband chirp: {:.1} s to {} ({}).",
            s.naive.duration_s,
            if s.naive.met {
                "meet every target"
            } else {
                "come nearest the targets"
            },
            bands_text(&s.naive)
        ),
    ];
    for t in &s.targets {
        if let Some((p, target)) = PlanSummary::worst(&s.planned, &t.kind) {
            h.push(format!(
                "{} ≤ {}: predicted worst {}",
                t.kind,
                sig(target, 3),
                sig(p, 3)
            ));
        }
    }
    h
}

/// What `ident plan` prints.
pub fn plan_text(s: &PlanSummary, out: &Path) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{}: test plan on {}", s.experiment, s.prior);
    for (name, t) in [
        ("planned", &s.planned),
        ("broadband", &s.naive),
        ("broadband, same time", &s.naive_same_time),
    ] {
        let _ = writeln!(
            o,
            "  {name:<21} {:>8.1} s  {}  ({})",
            t.duration_s,
            verdict(t),
            bands_text(t)
        );
    }
    let _ = writeln!(
        o,
        "  {:<16} {:<15} {:>12} {:>12} {:>12}",
        "link/mode", "target", "bound", "planned", "broadband"
    );
    for (v, n) in s.planned.values.iter().zip(&s.naive_same_time.values) {
        let show = |p: Option<f64>| p.map_or(unknown(&v.kind).to_string(), |p| sig(p, 3));
        let _ = writeln!(
            o,
            "  {:<16} {:<15} {:>12} {:>12} {:>12}{}",
            v.name,
            v.kind,
            sig(v.target, 3),
            show(v.predicted),
            show(n.predicted),
            v.best_reachable.map_or(String::new(), |b| format!(
                "  (out of reach: {} at best)",
                sig(b, 2)
            ))
        );
    }
    for p in s.parasitic.iter().filter(|p| p.band.is_none()) {
        let _ = writeln!(
            o,
            "  not excited: {} {} #{} at {} Hz",
            p.link,
            p.kind,
            p.order,
            sig(p.f_hz, 4)
        );
    }
    let _ = writeln!(o, "plan: {}", out.join("plan.toml").display());
    o
}

/// Any text file.
pub struct TextFile<'a> {
    name: &'a str,
    text: &'a str,
}

impl<'a> TextFile<'a> {
    /// A file named `name` holding `text`.
    pub fn new(name: &'a str, text: &'a str) -> Self {
        TextFile { name, text }
    }
}

impl Exporter for TextFile<'_> {
    fn file_name(&self) -> &str {
        self.name
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        Ok(self.text.as_bytes().to_vec())
    }
}

/// One period of a band's excitation as CSV: `time_s` and the input channel's column.
pub struct ExcitationCsv<'a> {
    name: &'a str,
    channel: &'a str,
    sample_rate_hz: f64,
    samples: &'a [f64],
}

impl<'a> ExcitationCsv<'a> {
    /// The file `name` of `samples` of `channel` at `sample_rate_hz`.
    pub fn new(name: &'a str, channel: &'a str, sample_rate_hz: f64, samples: &'a [f64]) -> Self {
        ExcitationCsv {
            name,
            channel,
            sample_rate_hz,
            samples,
        }
    }
}

impl Exporter for ExcitationCsv<'_> {
    fn file_name(&self) -> &str {
        self.name
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let err = |e: polars::error::PolarsError| Error::Serialize {
            file: self.name.into(),
            message: e.to_string(),
        };
        let n = self.samples.len();
        let time: Vec<f64> = (0..n).map(|i| i as f64 / self.sample_rate_hz).collect();
        let mut df = DataFrame::new(
            n,
            vec![
                Column::new("time_s".into(), time),
                Column::new(self.channel.into(), self.samples.to_vec()),
            ],
        )
        .map_err(err)?;
        let mut buf = Cursor::new(Vec::new());
        CsvWriter::new(&mut buf).finish(&mut df).map_err(err)?;
        Ok(buf.into_inner())
    }
}

/// One period of a band's excitation as a WAV file: mono, 32-bit float samples at the band's
/// sample rate, normalised to a peak of 1 (a signal generator scales it to the band's
/// `amplitude`; the CSV holds the input's SI values).
pub struct ExcitationWav<'a> {
    name: &'a str,
    sample_rate_hz: u32,
    samples: &'a [f64],
}

impl<'a> ExcitationWav<'a> {
    /// The file `name` of `samples` at `sample_rate_hz`; `None` when the rate is not a whole
    /// number of Hz (which WAV requires).
    pub fn new(name: &'a str, sample_rate_hz: f64, samples: &'a [f64]) -> Option<Self> {
        let whole = sample_rate_hz.round();
        ((sample_rate_hz - whole).abs() < 1e-9 && whole >= 1.0 && whole <= f64::from(u32::MAX))
            .then_some(ExcitationWav {
                name,
                sample_rate_hz: whole as u32,
                samples,
            })
    }
}

impl Exporter for ExcitationWav<'_> {
    fn file_name(&self) -> &str {
        self.name
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let err = |e: hound::Error| Error::Serialize {
            file: self.name.into(),
            message: e.to_string(),
        };
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: self.sample_rate_hz,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
        };
        let peak = self.samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if peak > 0.0 { 1.0 / peak } else { 0.0 };
        let mut buf = Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut buf, spec).map_err(err)?;
            for &v in self.samples {
                w.write_sample((v * scale) as f32).map_err(err)?;
            }
            w.finalize().map_err(err)?;
        }
        Ok(buf.into_inner())
    }
}

/// `plan.html`.
pub struct PlanHtml<'a> {
    summary: &'a PlanSummary,
    version: &'a str,
}

impl<'a> PlanHtml<'a> {
    /// The page of `summary`; `version` is shown in its footer.
    pub fn new(summary: &'a PlanSummary, version: &'a str) -> Self {
        PlanHtml { summary, version }
    }
}

const HTML_FILE: &str = "plan.html";

#[derive(Serialize)]
struct TestView {
    name: &'static str,
    duration: String,
    verdict: String,
    class: &'static str,
    bands: Vec<BandView>,
}

#[derive(Serialize)]
struct BandView {
    name: String,
    excitation: String,
    band: String,
    period: String,
    periods: usize,
    rate: String,
    amplitude: String,
    psd: String,
    duration: String,
    file: String,
    wav: String,
}

#[derive(Serialize)]
struct ValueView {
    link: String,
    kind: String,
    target: String,
    planned: String,
    planned_class: &'static str,
    naive: String,
    naive_class: &'static str,
    same: String,
    same_class: &'static str,
}

#[derive(Serialize)]
struct ModeView {
    what: String,
    f: String,
    zeta: String,
    band: String,
}

fn test_view(name: &'static str, t: &PlannedEntry) -> TestView {
    TestView {
        name,
        duration: format!("{:.1}", t.duration_s),
        verdict: verdict(t),
        class: if t.met { "good" } else { "bad" },
        bands: t
            .bands
            .iter()
            .map(|b| BandView {
                name: b.name.clone(),
                excitation: match b.levels.len() {
                    0 => b.excitation.clone(),
                    1 => format!("{} (a stretch at a lower level)", b.excitation),
                    n => format!("{} ({n} stretches at a lower level)", b.excitation),
                },
                band: format!("{}–{}", sig(b.band_hz[0], 4), sig(b.band_hz[1], 4)),
                period: sig(b.period_s, 4),
                periods: b.periods,
                rate: sig(b.sample_rate_hz, 5),
                amplitude: sig(b.amplitude, 3),
                psd: sig(b.psd, 3),
                duration: format!("{:.1}", b.duration_s),
                file: b.file.clone().unwrap_or_default(),
                wav: b.wav.clone().unwrap_or_default(),
            })
            .collect(),
    }
}

/// What an infinite predicted value of a target of `kind` means.
fn unknown(kind: &str) -> &'static str {
    if kind == "violin_found" {
        "not seen"
    } else {
        "withheld"
    }
}

fn value_cell(v: Option<&TargetValueEntry>) -> (String, &'static str) {
    match v {
        Some(v) => (
            v.predicted.map_or(unknown(&v.kind).into(), |p| sig(p, 3))
                + &v.best_reachable.map_or(String::new(), |b| {
                    format!(" (out of reach: {} at best)", sig(b, 2))
                }),
            if v.met { "ok" } else { "bad" },
        ),
        None => ("—".into(), ""),
    }
}

impl Exporter for PlanHtml<'_> {
    fn file_name(&self) -> &str {
        HTML_FILE
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let s = self.summary;
        fn find<'t>(t: &'t PlannedEntry, v: &TargetValueEntry) -> Option<&'t TargetValueEntry> {
            t.values
                .iter()
                .find(|w| w.name == v.name && w.kind == v.kind)
        }
        let values: Vec<ValueView> = s
            .planned
            .values
            .iter()
            .map(|v| {
                let (planned, planned_class) = value_cell(Some(v));
                let (naive, naive_class) = value_cell(find(&s.naive, v));
                let (same, same_class) = value_cell(find(&s.naive_same_time, v));
                ValueView {
                    link: v.name.clone(),
                    kind: v.kind.clone(),
                    target: sig(v.target, 3),
                    planned,
                    planned_class,
                    naive,
                    naive_class,
                    same,
                    same_class,
                }
            })
            .collect();
        let mut modes: Vec<ModeView> = s
            .modes
            .iter()
            .map(|m| ModeView {
                what: format!("mode {}", m.index),
                f: sig(m.f_hz, 5),
                zeta: sig(m.zeta, 3),
                band: m.band.clone().unwrap_or_else(|| "not excited".into()),
            })
            .collect();
        modes.extend(s.parasitic.iter().map(|p| {
            ModeView {
                what: format!("{} {} #{}", p.link, p.kind, p.order),
                f: sig(p.f_hz, 5),
                zeta: "—".into(),
                band: p
                    .band
                    .clone()
                    .unwrap_or_else(|| "not excited (stated choice)".into()),
            }
        }));
        let spectrum =
            spectrum_svg(s).map_err(|e| crate::html::plot_error(HTML_FILE, "spectra", e))?;
        let drive = drive_svg(s).map_err(|e| crate::html::plot_error(HTML_FILE, "drive", e))?;
        let context = minijinja::context! {
            version => self.version,
            s => s,
            planned => test_view("planned", &s.planned),
            naive => test_view("one broadband chirp, fewest periods", &s.naive),
            same => test_view("one broadband chirp, the planned time", &s.naive_same_time),
            values => values,
            modes => modes,
            noise => s.noise.iter().map(|n| (n.channel.clone(), sig(n.asd, 3))).collect::<Vec<_>>(),
            limits => s.limits.iter().map(|l| (sig(l.lo_hz, 4), l.hi_hz.map_or("∞".into(), |h| sig(h, 4)), sig(l.peak, 3))).collect::<Vec<_>>(),
            spectrum => spectrum,
            drive => drive,
            candidates => s.candidates.iter().map(|c| (format!("{:.1}", c.duration_s), verdict(c), bands_text(c))).collect::<Vec<_>>(),
        };
        crate::html::render(HTML_FILE, "plan.html", &context)
    }
}

/// The input's power spectral density of every planned band (A²/(2B)) and of the broadband
/// chirp of the same time, against the density the amplitude limit would allow over the same
/// band and the input's noise floor, with the prior's modes marked.
fn spectrum_svg(s: &PlanSummary) -> Result<String, crate::plots::PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let [lo, hi] = s.range_hz;
        let lo = lo.max(hi * 1e-4);
        let bands = s.planned.bands.iter().chain(&s.naive_same_time.bands);
        let floor = s.noise.first().map(|n| n.asd * n.asd);
        let ys: Vec<f64> = bands
            .clone()
            .flat_map(BandEntry::pieces)
            .map(|p| p.2)
            .filter(|&p| p > 0.0)
            .chain(floor)
            .collect();
        let y_hi = ys.iter().copied().fold(f64::MIN_POSITIVE, f64::max) * 10.0;
        let y_lo = ys.iter().copied().fold(f64::INFINITY, f64::min) / 10.0;
        let mut chart = log_log(
            &root,
            (lo, hi),
            (y_lo, y_hi),
            &format!("input PSD ({}²/Hz)", s.input_unit),
        )?;
        for m in &s.modes {
            chart.draw_series(DashedLineSeries::new(
                [(m.f_hz, y_lo), (m.f_hz, y_hi)],
                4,
                4,
                RGBColor(120, 120, 120).stroke_width(1),
            ))?;
        }
        for p in &s.parasitic {
            chart.draw_series(DashedLineSeries::new(
                [(p.f_hz, y_lo), (p.f_hz, y_hi)],
                2,
                4,
                crate::plots::VIOLIN.mix(0.6).stroke_width(1),
            ))?;
        }
        if let Some(f) = floor {
            chart.draw_series(LineSeries::new(
                [(lo, f), (hi, f)],
                RGBColor(160, 20, 60).stroke_width(1),
            ))?;
        }
        for b in &s.naive_same_time.bands {
            chart.draw_series(LineSeries::new(
                [(b.band_hz[0], b.psd), (b.band_hz[1], b.psd)],
                crate::plots::PREDICTED.stroke_width(2),
            ))?;
        }
        for (lo, hi, psd) in s.planned.bands.iter().flat_map(BandEntry::pieces) {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(lo, y_lo), (hi, psd)],
                crate::plots::FITTED.mix(0.35).filled(),
            )))?;
            chart.draw_series(LineSeries::new(
                [(lo, psd), (hi, psd)],
                crate::plots::FITTED.stroke_width(3),
            ))?;
        }
        root.present()?;
    }
    Ok(crate::plots::finish(buf))
}

/// The peak drive of every planned band and of the broadband chirp against the amplitude limit
/// (piecewise constant; nothing where it covers no frequency) and, for a base motion, the
/// stroke's bound at each frequency.
fn drive_svg(s: &PlanSummary) -> Result<String, crate::plots::PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 320)).into_drawing_area();
        root.fill(&WHITE)?;
        let [lo, hi] = s.range_hz;
        let lo = lo.max(hi * 1e-4);
        let peaks: Vec<f64> = s
            .limits
            .iter()
            .map(|l| l.peak)
            .chain(s.planned.bands.iter().map(|b| b.amplitude))
            .chain(s.naive.bands.iter().map(|b| b.amplitude))
            .collect();
        let y_hi = peaks.iter().copied().fold(f64::MIN_POSITIVE, f64::max) * 3.0;
        let y_lo = peaks.iter().copied().fold(f64::INFINITY, f64::min) / 3.0;
        let mut chart = log_log(
            &root,
            (lo, hi),
            (y_lo, y_hi),
            &format!("peak drive ({})", s.input_unit),
        )?;
        for l in &s.limits {
            let (a, b) = (l.lo_hz.max(lo), l.hi_hz.unwrap_or(hi).min(hi));
            if a < b {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, y_lo), (b, l.peak)],
                    RGBColor(0, 158, 115).mix(0.15).filled(),
                )))?;
                chart.draw_series(LineSeries::new(
                    [(a, l.peak), (b, l.peak)],
                    RGBColor(0, 158, 115).stroke_width(2),
                ))?;
            }
        }
        if let (Some(stroke), "m/s^2") = (s.stroke_m, s.input_unit.as_str()) {
            let curve: Vec<(f64, f64)> = (0..=100)
                .map(|i| lo * (hi / lo).powf(i as f64 / 100.0))
                .map(|f| (f, stroke * (std::f64::consts::TAU * f).powi(2)))
                .filter(|p| p.1 <= y_hi)
                .collect();
            chart.draw_series(DashedLineSeries::new(
                curve,
                6,
                4,
                RGBColor(0, 158, 115).stroke_width(1),
            ))?;
        }
        for b in &s.naive.bands {
            chart.draw_series(LineSeries::new(
                [(b.band_hz[0], b.amplitude), (b.band_hz[1], b.amplitude)],
                crate::plots::PREDICTED.stroke_width(2),
            ))?;
        }
        for b in &s.planned.bands {
            chart.draw_series(LineSeries::new(
                [(b.band_hz[0], b.amplitude), (b.band_hz[1], b.amplitude)],
                crate::plots::FITTED.stroke_width(4),
            ))?;
        }
        root.present()?;
    }
    Ok(crate::plots::finish(buf))
}

/// A log–log chart over frequency `x` and `y`, its axes labelled.
fn log_log<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    (lo, hi): (f64, f64),
    (y_lo, y_hi): (f64, f64),
    y_desc: &str,
) -> Result<
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    crate::plots::PlotError,
> {
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((lo..hi).log_scale(), (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc(y_desc)
        .y_label_formatter(&|v| sig(*v, 2))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    Ok(chart)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// WAV needs a whole number of samples per second: a band at 2.5 Hz has its CSV only.
    #[test]
    fn a_wav_is_written_only_at_a_whole_sample_rate() {
        let x = [0.5, -2.0, 1.0];
        assert!(ExcitationWav::new("a.wav", 2.5, &x).is_none());
        assert!(ExcitationWav::new("a.wav", 0.0, &x).is_none());
        let bytes = ExcitationWav::new("a.wav", 640.0, &x)
            .unwrap()
            .serialize()
            .unwrap();
        assert_eq!(&bytes[..4], b"RIFF");
        assert_eq!(&bytes[8..12], b"WAVE");
        let samples: Vec<f32> = bytes[bytes.len() - 12..]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(samples, vec![0.25, -1.0, 0.5], "normalised to a peak of 1");
    }

    /// A multisine band's drawn stretches: the full level's PSD, the gap's at its level squared.
    #[test]
    fn a_multisine_band_is_drawn_in_its_stretches() {
        let b = BandEntry {
            name: "band-1".into(),
            band_hz: [10.0, 100.0],
            period_s: 1.0,
            periods: 3,
            sample_rate_hz: 256.0,
            amplitude: 1.0,
            psd: 2.0,
            excitation: "multisine".into(),
            levels: vec![[20.0, 50.0, 0.1]],
            duration_s: 3.0,
            file: None,
            wav: None,
        };
        let p = b.pieces();
        assert_eq!(p.len(), 3);
        assert_eq!((p[0].0, p[0].1, p[0].2), (10.0, 20.0, 2.0));
        assert!((p[1].2 - 0.02).abs() < 1e-15 && p[1].0 == 20.0 && p[1].1 == 50.0);
        assert_eq!((p[2].0, p[2].1, p[2].2), (50.0, 100.0, 2.0));
    }
}
