//! `experiment.toml` (schema `ident.experiment/1`): parsing and validation into the types of the
//! crates that use them: the model as an [`identify::ModelDef`], the channel quantities as
//! [`identify::Quantity`], the analysis settings as `dsp` and `identify` settings.
//!
//! The format is documented in `docs/formats/experiment.md`.

mod analysis;
#[cfg(test)]
mod build_tests;
mod channel;
mod draft;
mod material;
mod model;
mod run;
mod shaker;
#[cfg(test)]
mod tests;

pub use analysis::AnalysisSpec;
pub use channel::{ChannelRole, ChannelSpec, Unit};
pub use draft::{Draft, DraftChannel, DraftRun, guess_input, guess_unit};
pub use run::{RunKind, RunSpec};
pub use shaker::ShakerSpec;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use identify::{BuiltModel, ChannelMap, Material, ModelDef};

use crate::error::{Error, Result};
use crate::walk::Tbl;
use crate::warning::Warning;

/// The schema string a manifest must declare.
pub const EXPERIMENT_SCHEMA: &str = "ident.experiment/1";

/// The manifest's file name inside an experiment directory.
pub const MANIFEST_FILE: &str = "experiment.toml";

/// A parsed and validated experiment manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// `name`.
    pub name: String,
    /// `description` (empty when absent).
    pub description: String,
    /// The experiment directory (run files are relative to it).
    pub dir: PathBuf,
    /// The nominal model; `None` for a model-free experiment (no `[model]`: a structure no
    /// lumped model describes, whose channels name no body).
    pub model: Option<ModelDef>,
    /// Channels (empty for prediction-only experiments).
    pub channels: Vec<ChannelSpec>,
    /// Runs (empty for prediction-only experiments).
    pub runs: Vec<RunSpec>,
    /// Analysis settings.
    pub analysis: AnalysisSpec,
    /// Every material links may name: the built-ins plus `[materials.NAME]` (which override).
    pub materials: BTreeMap<String, Material>,
    /// What the manifest says that is accepted but should change (an old dof name).
    pub warnings: Vec<Warning>,
    /// `[shaker]`: the exciter's limits, for planning.
    pub shaker: Option<ShakerSpec>,
}

const TOP_KEYS: &[&str] = &[
    "schema",
    "name",
    "description",
    "model",
    "materials",
    "channel",
    "run",
    "analysis",
    "shaker",
];

impl Experiment {
    /// Loads and validates `dir/experiment.toml`.
    pub fn load(dir: &Path) -> Result<Experiment> {
        let file = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&file).map_err(|source| Error::Io {
            file: file.clone(),
            source,
        })?;
        Self::from_str(&text, &file)
    }

    /// Parses and validates manifest text; `origin` is the manifest's path (its parent is the
    /// experiment directory, and it is named in errors).
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, origin: &Path) -> Result<Experiment> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| Error::Toml {
            file: origin.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let dir = origin.parent().map(Path::to_path_buf).unwrap_or_default();
        let t = Tbl {
            file: origin,
            table: &table,
            path: "",
        };
        t.check_keys(TOP_KEYS)?;
        let schema = t.req_str("schema")?;
        if schema != EXPERIMENT_SCHEMA {
            return Err(t.invalid(
                "schema",
                format!("\"{EXPERIMENT_SCHEMA}\""),
                format!("{schema:?}"),
            ));
        }
        let name = t.req_name("name")?;
        let description = t.opt_str("description")?.unwrap_or_default();
        let materials = material::parse_materials(t)?;
        let model = match t.opt_table("model")? {
            Some(m) => Some(model::parse_model(m.view(), &materials)?),
            None => None,
        };
        let mut warnings = Vec::new();
        let channels = channel::parse_channels(t, model.as_ref(), &mut warnings)?;
        let runs = run::parse_runs(t, &dir)?;
        let inputs: Vec<String> = channels
            .iter()
            .filter(|c| c.role == ChannelRole::Input)
            .map(|c| c.name.clone())
            .collect();
        if (!runs.is_empty() && inputs.len() != 1) || inputs.len() > 1 {
            return Err(Error::InputChannelCount {
                file: origin.to_path_buf(),
                found: inputs.len(),
                names: inputs,
            });
        }
        let analysis = match t.opt_table("analysis")? {
            None => AnalysisSpec::default(),
            Some(a) => analysis::parse_analysis(a.view())?,
        };
        let shaker = match t.opt_table("shaker")? {
            None => None,
            Some(s) => Some(shaker::parse_shaker(s.view())?),
        };
        Ok(Experiment {
            shaker,
            name,
            description,
            dir,
            model,
            channels,
            runs,
            analysis,
            materials,
            warnings,
        })
    }

    /// The manifest's path.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join(MANIFEST_FILE)
    }

    /// The input channel, if any.
    pub fn input_channel(&self) -> Option<&ChannelSpec> {
        self.channels.iter().find(|c| c.role == ChannelRole::Input)
    }

    /// The output channels, in manifest order.
    pub fn output_channels(&self) -> impl Iterator<Item = &ChannelSpec> {
        self.channels
            .iter()
            .filter(|c| c.role == ChannelRole::Output)
    }

    /// A run by name.
    pub fn run(&self, name: &str) -> Option<&RunSpec> {
        self.runs.iter().find(|r| r.name == name)
    }

    /// The nominal model, built once for a command; `None` for a model-free experiment. An
    /// error names the manifest.
    pub fn build_model(&self) -> Result<Option<BuiltModel>> {
        self.model
            .as_ref()
            .map(|m| {
                m.build().map_err(|source| Error::Model {
                    file: self.manifest(),
                    path: "model".into(),
                    source,
                })
            })
            .transpose()
    }

    /// The nominal model built, or [`Error::NoModel`] naming the manifest and what needs it
    /// (`what`, e.g. "`ident predict`") for a model-free experiment.
    pub fn require_model(&self, what: &str) -> Result<BuiltModel> {
        self.build_model()?.ok_or_else(|| Error::NoModel {
            file: self.manifest(),
            what: what.to_string(),
        })
    }

    /// Where every output channel reads `model`, in the order of [`Experiment::output_channels`]:
    /// the model output of its body and the time derivatives between the model's quantity and
    /// the channel's over the input channel's ([`identify::ChannelMap`]).
    pub fn channel_maps(&self, model: &dyn identify::Model) -> Result<Vec<ChannelMap>> {
        let input = self.input_channel().map(|c| c.quantity);
        self.channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.role == ChannelRole::Output)
            .map(|(i, c)| {
                let body = c.body.as_deref().unwrap_or_default();
                let map = ChannelMap::locate(model, body, c.quantity, input).map_err(|source| {
                    Error::Model {
                        file: self.manifest(),
                        path: format!("channel[{i}].body"),
                        source,
                    }
                })?;
                Ok(ChannelMap {
                    skew_std_s: c.skew_std_s.unwrap_or(0.0),
                    ..map
                })
            })
            .collect()
    }

    /// Reader options for a run: every manifest channel is required, its sensitivity applied,
    /// and the run's sample rate used for tables without `time_s`.
    pub fn read_options(&self, run: &RunSpec) -> crate::ReadOptions {
        crate::ReadOptions {
            channels: self.channels.iter().map(|c| c.name.clone()).collect(),
            sensitivities: self
                .channels
                .iter()
                .map(|c| (c.name.clone(), c.sensitivity))
                .collect(),
            sample_rate_hz: run.sample_rate_hz,
            ..crate::ReadOptions::default()
        }
    }

    /// Opens a run's recording with [`Experiment::read_options`], read ahead on a thread of
    /// its own ([`crate::open_read_ahead`]).
    pub fn open_run(&self, run: &RunSpec) -> Result<Box<dyn crate::BlockSource>> {
        crate::open_read_ahead(&run.path, &self.read_options(run))
    }
}

/// Records `name` at `path`, erroring if it was seen before.
pub(crate) fn unique(
    seen: &mut BTreeMap<String, String>,
    t: Tbl<'_>,
    key: &str,
    name: &str,
) -> Result<()> {
    if let Some(first) = seen.get(name) {
        return Err(Error::DuplicateName {
            file: t.file.to_path_buf(),
            path: t.key_path(key),
            name: name.to_string(),
            first: first.clone(),
        });
    }
    seen.insert(name.to_string(), t.key_path(key));
    Ok(())
}

/// Checks that `name` (at `key`) is one of `known`.
pub(crate) fn resolve(
    t: Tbl<'_>,
    key: &str,
    name: &str,
    what: &'static str,
    known: &[String],
) -> Result<()> {
    if known.iter().any(|k| k == name) {
        Ok(())
    } else {
        Err(Error::Unresolved {
            file: t.file.to_path_buf(),
            path: t.key_path(key),
            name: name.to_string(),
            what,
            known: known.to_vec(),
        })
    }
}
