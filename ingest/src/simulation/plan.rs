//! A test plan as a simulation spec (`plan.toml`): the planned experiment (the manifest it was
//! planned from, every channel given the noise the plan assumed as `noise_asd`), the prior as
//! `[truth]`, and one `[[run]]` per planned band (a band-limited periodic chirp or a
//! multisine). `ident simulate` executes it as it is; its `[[run]]` tables are what a signal
//! generator is set to.

use std::collections::BTreeMap;
use std::path::Path;

use identify::{BandDesign, BandExcitation, TruthSpec};
use toml::{Table, Value};

use super::spec::SIMULATION_SCHEMA;
use crate::error::{Error, Result};

/// What a plan spec holds besides its bands.
pub struct PlanSpec<'a> {
    /// The manifest the plan was made from.
    pub manifest: &'a Path,
    /// The seed of the simulated execution's noise.
    pub seed: u64,
    /// The prior, the truth of a simulated execution.
    pub truth: &'a TruthSpec,
    /// The noise ASD of every channel, by name, in its SI unit per √Hz.
    pub noise_asd: &'a BTreeMap<String, f64>,
    /// The planned bands.
    pub bands: &'a [BandDesign],
    /// Comment lines to put first (without `#`).
    pub header: &'a [String],
}

fn float_map(m: &BTreeMap<String, f64>) -> Value {
    Value::Table(
        m.iter()
            .map(|(k, v)| (k.clone(), Value::Float(*v)))
            .collect(),
    )
}

/// The `[truth]` table of `t`, `None` when it is the design model.
fn truth_table(t: &TruthSpec) -> Option<Table> {
    let mut out = Table::new();
    if !t.note.is_empty() {
        out.insert("note".into(), Value::String(t.note.clone()));
    }
    if let Some(f) = t.stiffness_factor {
        out.insert("stiffness_factor".into(), Value::Float(f));
    }
    if !t.stiffness_factors.is_empty() {
        out.insert("stiffness_factors".into(), float_map(&t.stiffness_factors));
    }
    if !t.damping_ratios.is_empty() {
        out.insert("damping_ratios".into(), float_map(&t.damping_ratios));
    }
    if !t.params.is_empty() {
        out.insert("params".into(), float_map(&t.params));
    }
    if let Some(v) = &t.violin {
        let mut vt = Table::new();
        vt.insert("coupling".into(), Value::Float(v.coupling));
        vt.insert("damping_ratio".into(), Value::Float(v.damping_ratio));
        vt.insert("orders".into(), Value::Integer(v.orders as i64));
        out.insert("violin".into(), Value::Table(vt));
    }
    let design = t.stiffness_factor.is_none()
        && t.stiffness_factors.is_empty()
        && t.damping_ratios.is_empty()
        && t.params.is_empty()
        && t.violin.is_none();
    (!design).then_some(out)
}

fn band_table(b: &BandDesign) -> Table {
    let mut t = Table::new();
    t.insert("name".into(), Value::String(b.name.clone()));
    let kind = match b.excitation {
        BandExcitation::Chirp(_) => "periodic-chirp",
        BandExcitation::Multisine(_) => "multisine",
    };
    t.insert("kind".into(), Value::String(kind.into()));
    t.insert("sample_rate_hz".into(), Value::Float(b.sample_rate_hz));
    t.insert(
        "band_hz".into(),
        Value::Array(vec![Value::Float(b.band_hz.0), Value::Float(b.band_hz.1)]),
    );
    t.insert("period_s".into(), Value::Float(b.period_s));
    t.insert("periods".into(), Value::Integer(b.periods as i64));
    t.insert("amplitude".into(), Value::Float(b.amplitude));
    match &b.excitation {
        BandExcitation::Chirp(shape) => {
            let shape = match shape {
                dsp::ChirpShape::Linear => "linear",
                dsp::ChirpShape::Logarithmic => "log",
            };
            t.insert("shape".into(), Value::String(shape.into()));
            t.insert("band_limited".into(), Value::Boolean(true));
        }
        BandExcitation::Multisine(levels) if !levels.is_empty() => {
            let rows = levels
                .iter()
                .map(|l| {
                    Value::Array(vec![
                        Value::Float(l.lo_hz),
                        Value::Float(l.hi_hz),
                        Value::Float(l.level),
                    ])
                })
                .collect();
            t.insert("levels".into(), Value::Array(rows));
        }
        BandExcitation::Multisine(_) => {}
    }
    t
}

impl PlanSpec<'_> {
    /// The spec's text.
    pub fn text(&self) -> Result<String> {
        let file = self.manifest;
        let text = std::fs::read_to_string(file).map_err(|source| Error::Io {
            file: file.to_path_buf(),
            source,
        })?;
        let mut experiment: Table = text.parse().map_err(|e: toml::de::Error| Error::Toml {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        experiment.remove("schema");
        experiment.remove("run");
        if let Some(Value::Array(channels)) = experiment.get_mut("channel") {
            for c in channels {
                let Value::Table(c) = c else { continue };
                let name = c.get("name").and_then(Value::as_str).map(str::to_string);
                if let Some(asd) = name.and_then(|n| self.noise_asd.get(&n)) {
                    c.insert("noise_asd".into(), Value::Float(*asd));
                }
            }
        }
        let mut top = Table::new();
        top.insert("schema".into(), Value::String(SIMULATION_SCHEMA.into()));
        top.insert("seed".into(), Value::Integer(self.seed as i64));
        top.insert("experiment".into(), Value::Table(experiment));
        if let Some(t) = truth_table(self.truth) {
            top.insert("truth".into(), Value::Table(t));
        }
        top.insert(
            "run".into(),
            Value::Array(
                self.bands
                    .iter()
                    .map(|b| Value::Table(band_table(b)))
                    .collect(),
            ),
        );
        let mut out: String = self.header.iter().map(|l| format!("# {l}\n")).collect();
        out.push_str(&toml::to_string(&top).map_err(|e| Error::Write {
            file: file.to_path_buf(),
            message: e.to_string(),
        })?);
        Ok(out)
    }
}
