//! The files of a simulated experiment: `experiment.toml` (the nominal experiment and one
//! `[[run]]` per recording), `truth.toml` (schema `ident.truth/1`), `README.md` and the run's
//! recording.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use identify::{LinkTruth, ModeTruth, SimExcitation, Truth, ViolinTruth};
use serde::Serialize;
use toml::{Table, Value};

use super::spec::{SimulatedRun, SimulationSpec};
use crate::error::{Error, Result};
use crate::experiment::EXPERIMENT_SCHEMA;

/// The schema of the generated `truth.toml`.
pub const TRUTH_SCHEMA: &str = "ident.truth/1";
/// The truth's file name in a simulated experiment.
pub const TRUTH_FILE: &str = "truth.toml";
/// The MCAP topic of the one acquisition group of a simulated recording.
pub const GROUP_TOPIC: &str = "daq";

fn toml_error(file: &Path, e: toml::ser::Error) -> Error {
    Error::Write {
        file: file.to_path_buf(),
        message: e.to_string(),
    }
}

impl SimulatedRun {
    /// Its `[[run]]` entry in the generated manifest, recorded in `file`.
    pub fn manifest_entry(&self, file: &str) -> Table {
        let mut t = Table::new();
        t.insert("name".into(), Value::String(self.name.clone()));
        t.insert("file".into(), Value::String(file.into()));
        t.insert("kind".into(), Value::String(self.kind().to_string()));
        if let Some([lo, hi]) = self.band_hz {
            t.insert(
                "band_hz".into(),
                Value::Array(vec![Value::Float(lo), Value::Float(hi)]),
            );
        }
        // The period actually generated: a whole number of samples.
        let period = match &self.excitation {
            SimExcitation::Chirp { chirp, .. } => {
                Some(chirp.period_samples() / chirp.sample_rate_hz)
            }
            SimExcitation::Multisine(m) => Some(m.period_samples() as f64 / m.sample_rate_hz),
            _ => None,
        };
        if let Some(period) = period {
            t.insert("period_s".into(), Value::Float(period));
        }
        t
    }

    /// The path of its recording inside the experiment directory.
    pub fn file(&self) -> String {
        format!("runs/{}.mcap", self.name)
    }
}

impl SimulationSpec {
    /// `experiment.toml`: the nominal experiment as the spec gives it, with one `[[run]]` per
    /// run.
    pub fn manifest_text(&self) -> Result<String> {
        let mut table = self.experiment_table.clone();
        table.insert(
            "run".into(),
            Value::Array(
                self.runs
                    .iter()
                    .map(|r| Value::Table(r.manifest_entry(&r.file())))
                    .collect(),
            ),
        );
        let mut text = format!("schema = \"{EXPERIMENT_SCHEMA}\"\n");
        text.push_str(&toml::to_string(&table).map_err(|e| toml_error(&self.file, e))?);
        Ok(text)
    }

    /// `truth.toml`: what identification should recover.
    pub fn truth_text(&self, truth: &Truth) -> Result<String> {
        let s = &self.sensor;
        let file = TruthFile {
            schema: TRUTH_SCHEMA,
            experiment: &self.experiment.name,
            seed: self.seed,
            note: &self.truth.note,
            sensor: SensorTruth {
                snr_db: s.snr_db,
                noise_rms: s.noise_rms,
                rolloff_hz: s.rolloff_hz,
                adc_bits: s.adc_bits,
                headroom: s.headroom,
                clip_fraction: s.clip_fraction,
                skew_s: self
                    .experiment
                    .channels
                    .iter()
                    .zip(&s.delays_s)
                    .filter(|(_, d)| **d != 0.0)
                    .map(|(c, &d)| (c.name.clone(), d))
                    .collect(),
            },
            link: &truth.links,
            mode: truth.modes().map_err(|source| Error::Model {
                file: self.file.clone(),
                path: "truth".into(),
                source,
            })?,
            violin: &truth.violin,
            params: truth.params(),
        };
        let mut text = String::from(
            "# The truth behind this simulated experiment: what identification should recover.\n\
             # Modes: poles of the true model (f = |ω_d|/2π, ζ = −σ/|s|), its lumped modes moved to the\n\
             # full model's poles (violin coupling included); f_lumped_hz, zeta_lumped: the lumped\n\
             # model's, which free decays ring at. Violin modes are in [[violin]], not in [[mode]].\n\
             # Units: SI for chains; the model's own for others.\n",
        );
        text.push_str(&toml::to_string(&file).map_err(|e| toml_error(&self.file, e))?);
        Ok(text)
    }

    /// `README.md`: how the directory was made and what it holds; `spec_name` and `out_name` are
    /// the file names of the spec and of the experiment directory.
    pub fn readme(&self, spec_name: &str, out_name: &str, truth: &Truth) -> String {
        let mut s = String::new();
        // Writing to a String cannot fail.
        let _ = self.write_readme(&mut s, spec_name, out_name, truth);
        s
    }

    fn write_readme(
        &self,
        s: &mut String,
        spec_name: &str,
        out_name: &str,
        truth: &Truth,
    ) -> std::fmt::Result {
        let exp = &self.experiment;
        writeln!(s, "# {} (simulated)\n", exp.name)?;
        if !exp.description.is_empty() {
            writeln!(s, "{}\n", exp.description)?;
        }
        writeln!(
            s,
            "This directory is generated; do not edit it. Regenerate it, byte for byte, with\n\n\
             ```\ncargo run --release -- simulate fixtures/specs/{spec_name} --out fixtures/{out_name}\n```\n\n\
             from the repository root (seed {}). The spec documents every choice; `ident simulate --help`\n\
             and `fixtures/specs/README.md` describe the format.\n",
            self.seed
        )?;
        writeln!(s, "## Contents\n")?;
        writeln!(
            s,
            "- `experiment.toml`: the nominal (design) model, the channels and one `[[run]]` per recording."
        )?;
        writeln!(
            s,
            "- `truth.toml`: the truth the recordings were made from (what identification should recover)."
        )?;
        writeln!(
            s,
            "- `runs/*.mcap`: one `{GROUP_TOPIC}` group per file with every channel, i32 counts with a per-channel scale, zstd.\n"
        )?;
        writeln!(
            s,
            "Channels: {}.\n",
            exp.channels
                .iter()
                .map(|c| format!(
                    "`{}` ({}, {}{})",
                    c.name,
                    c.role,
                    c.quantity,
                    c.body
                        .as_ref()
                        .map(|b| format!(" of {b}"))
                        .unwrap_or_default()
                ))
                .collect::<Vec<_>>()
                .join(", ")
        )?;
        writeln!(s, "## Runs\n")?;
        writeln!(
            s,
            "| run | kind | sample rate | samples | excitation |\n|---|---|---|---|---|"
        )?;
        let dofs = self.model.dof_names();
        for run in &self.runs {
            let fs = run.sample_rate_hz;
            let (n, what) = match &run.excitation {
                SimExcitation::Chirp {
                    chirp: c,
                    band_limited,
                } => (
                    (c.period_samples() as usize) * c.n_periods,
                    format!(
                        "{:?} chirp {}–{} Hz{}, {} periods of {} s, peak {}",
                        c.shape,
                        c.f_start_hz,
                        c.f_stop_hz,
                        if *band_limited { " (band-limited)" } else { "" },
                        c.n_periods,
                        c.period_s,
                        c.amplitude
                    ),
                ),
                SimExcitation::Multisine(m) => (
                    m.period_samples() * m.n_periods,
                    format!(
                        "multisine {}–{} Hz ({} lines{}), {} periods of {} s, peak {}",
                        m.band_hz.0,
                        m.band_hz.1,
                        m.line_levels().iter().filter(|&&l| l > 0.0).count(),
                        if m.levels.is_empty() {
                            String::new()
                        } else {
                            format!(
                                "; relative levels {}",
                                m.levels
                                    .iter()
                                    .map(|l| format!("{} over {}–{} Hz", l.level, l.lo_hz, l.hi_hz))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )
                        },
                        m.n_periods,
                        m.period_s,
                        m.amplitude
                    ),
                ),
                SimExcitation::Noise(b) => (
                    b.n_samples,
                    format!(
                        "band noise {}–{} Hz, RMS {}",
                        b.band_hz.0, b.band_hz.1, b.rms
                    ),
                ),
                SimExcitation::Sweep(w) => (
                    ((w.duration_s + w.silence_s) * fs).round() as usize,
                    format!(
                        "log sweep {}–{} Hz over {} s, then {} s of silence, peak {}",
                        w.f_start_hz, w.f_stop_hz, w.duration_s, w.silence_s, w.amplitude
                    ),
                ),
                SimExcitation::Decay {
                    dof,
                    hold,
                    duration_s,
                } => {
                    let body = &dofs[*dof];
                    (
                        (duration_s * fs).round() as usize,
                        match hold {
                            identify::Hold::Force(f) => format!(
                                "free decay after releasing a static force of {f} N on {body}"
                            ),
                            identify::Hold::Displacement(d) => format!(
                                "free decay after releasing {body} from a static offset of {d} m"
                            ),
                        },
                    )
                }
            };
            writeln!(
                s,
                "| {} | {} | {fs} Hz | {n} | {what} |",
                run.name,
                run.kind()
            )?;
        }
        writeln!(s, "\n## Truth\n")?;
        if !self.truth.note.is_empty() {
            writeln!(s, "{}\n", self.truth.note)?;
        }
        for l in &truth.links {
            writeln!(
                s,
                "- link `{}`: stiffness {:.4e} N/m = {} × nominal {:.4e} N/m, damping {}",
                l.name, l.k_true_n_per_m, l.stiffness_factor, l.k_nominal_n_per_m, l.damping_ratio
            )?;
        }
        for (name, v) in &self.truth.params {
            writeln!(s, "- parameter `{name}` = {v}")?;
        }
        if let Ok(modes) = truth.modes() {
            let list: Vec<String> = modes
                .iter()
                .map(|m| format!("{:.3} Hz (ζ = {:.4})", m.f_hz, m.zeta))
                .collect();
            writeln!(s, "- modes: {}", list.join(", "))?;
        }
        if let Some(first) = truth.violin.first() {
            let list: Vec<String> = truth
                .violin
                .iter()
                .map(|v| format!("{} #{} at {:.1} Hz", v.link, v.order, v.f_hz))
                .collect();
            writeln!(
                s,
                "- violin coupling ε = {}, ζₙ = {}: {}",
                first.coupling,
                first.damping_ratio,
                list.join(", ")
            )?;
        }
        let sensor = &self.sensor;
        writeln!(
            s,
            "- sensors: {}, roll-off {}, {}-bit ADC, full scale {} × peak{}",
            match (sensor.snr_db, sensor.noise_rms) {
                (Some(db), _) => format!("white noise at {db} dB SNR per channel"),
                (_, Some(r)) => format!("white noise of RMS {r}"),
                _ => "no noise".into(),
            },
            if sensor.rolloff_hz > 0.0 {
                format!("2nd-order high-pass at {} Hz", sensor.rolloff_hz)
            } else {
                "off".into()
            },
            sensor.adc_bits,
            sensor.headroom,
            sensor
                .clip_fraction
                .map(|c| format!(", clipped at {c} × peak"))
                .unwrap_or_default()
        )?;
        let floors: Vec<String> = exp
            .channels
            .iter()
            .filter_map(|c| {
                c.noise_asd
                    .map(|a| format!("{} {a} {}/√Hz", c.name, c.unit))
            })
            .collect();
        if !floors.is_empty() {
            writeln!(
                s,
                "- channel noise floors (`noise_asd`, replacing the rule above for these channels): {}",
                floors.join(", ")
            )?;
        }
        writeln!(
            s,
            "\nThe exact numbers are in `truth.toml`. The clean signals are exact: steady states by DFT \
             through the truth FRF (violin coupling included), free decays by the matrix exponential of \
             the lumped truth model's state matrix (`identify::steady_state`, `identify::free_decay`)."
        )
    }
}

#[derive(Serialize)]
struct TruthFile<'a> {
    schema: &'a str,
    experiment: &'a str,
    seed: u64,
    note: &'a str,
    sensor: SensorTruth,
    #[serde(skip_serializing_if = "no_items")]
    link: &'a [LinkTruth],
    mode: Vec<ModeTruth>,
    #[serde(skip_serializing_if = "no_items")]
    violin: &'a [ViolinTruth],
    params: BTreeMap<String, f64>,
}

fn no_items<T>(v: &&[T]) -> bool {
    v.is_empty()
}

#[derive(Serialize)]
struct SensorTruth {
    #[serde(skip_serializing_if = "Option::is_none")]
    snr_db: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    noise_rms: Option<f64>,
    rolloff_hz: f64,
    adc_bits: u32,
    headroom: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    clip_fraction: Option<f64>,
    /// The drawn skew of each output channel that has one, s.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    skew_s: BTreeMap<String, f64>,
}
