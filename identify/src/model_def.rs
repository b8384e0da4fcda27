//! A model as a manifest's `[model]` defines it ([`ModelDef`]), and the model built from it
//! ([`BuiltModel`]).
//!
//! `ingest` parses `experiment.toml` into these definitions; nothing else declares the model
//! vocabulary (bodies, links, elements, materials, devices, seed parameters, dof names).

use crate::chain::{ChainDef, ChainModel};
use crate::error::Result;
use crate::mck::{Mck, MckModel};
use crate::model::Model;
use crate::seeds::{ModelUnits, SeedDef, SeedKind};

/// The `kind` of a `[model]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// Bodies in series from a driven base.
    Chain,
    /// Explicit M, B, K matrices.
    Mck,
    /// A seed model.
    Seed(SeedKind),
}

impl ModelKind {
    /// Every kind's name, as written in the manifest.
    pub fn names() -> Vec<&'static str> {
        let mut v = vec!["chain", "mck"];
        v.extend(<SeedKind as strum::VariantNames>::VARIANTS.iter().copied());
        v
    }

    /// The kind of a manifest name.
    pub fn from_name(name: &str) -> Option<ModelKind> {
        match name {
            "chain" => Some(ModelKind::Chain),
            "mck" => Some(ModelKind::Mck),
            other => other.parse().ok().map(ModelKind::Seed),
        }
    }

    /// The name as written in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Chain => "chain",
            ModelKind::Mck => "mck",
            ModelKind::Seed(k) => k.into(),
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The definition of a nominal (design) model.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelDef {
    /// A chain of bodies and links.
    Chain(ChainDef),
    /// Explicit matrices with their input and dof names.
    Mck(Mck),
    /// A seed model.
    Seed(SeedDef),
}

impl ModelDef {
    /// The kind.
    pub fn kind(&self) -> ModelKind {
        match self {
            ModelDef::Chain(_) => ModelKind::Chain,
            ModelDef::Mck(_) => ModelKind::Mck,
            ModelDef::Seed(s) => ModelKind::Seed(s.kind),
        }
    }

    /// The names channels may give as `body`: chain bodies, `mck` dofs, seed dofs.
    pub fn dof_names(&self) -> Vec<String> {
        match self {
            ModelDef::Chain(c) => c.bodies.iter().map(|b| b.name.clone()).collect(),
            ModelDef::Mck(m) => m.dofs.clone(),
            ModelDef::Seed(s) => s.kind.dofs().iter().map(|d| d.to_string()).collect(),
        }
    }

    /// The current name of a dof that `name` used to denote, if it is an older name.
    pub fn renamed_dof(&self, name: &str) -> Option<&'static str> {
        match self {
            ModelDef::Seed(s) => s
                .kind
                .renamed_dofs()
                .iter()
                .find(|(old, _)| *old == name)
                .map(|(_, new)| *new),
            _ => None,
        }
    }

    /// The units of the model's matrices (SI but for the inch-pound seed models).
    pub fn units(&self) -> ModelUnits {
        match self {
            ModelDef::Seed(s) => s.kind.units(),
            _ => ModelUnits::SI,
        }
    }

    /// The model.
    pub fn build(&self) -> Result<BuiltModel> {
        Ok(match self {
            ModelDef::Chain(c) => BuiltModel::Chain(ChainModel::new(c.clone())?),
            ModelDef::Mck(m) => BuiltModel::Other(Box::new(MckModel::new(m.clone()))),
            ModelDef::Seed(s) => BuiltModel::Other(s.build()?),
        })
    }
}

/// A built model: a chain (whose links have predictions of their own) or any other kind.
pub enum BuiltModel {
    /// A chain.
    Chain(ChainModel),
    /// Any other kind.
    Other(Box<dyn Model>),
}

impl BuiltModel {
    /// The model.
    pub fn model(&self) -> &dyn Model {
        match self {
            BuiltModel::Chain(c) => c,
            BuiltModel::Other(m) => m.as_ref(),
        }
    }

    /// The chain, when the model is one.
    pub fn chain(&self) -> Option<&ChainModel> {
        match self {
            BuiltModel::Chain(c) => Some(c),
            BuiltModel::Other(_) => None,
        }
    }

    /// Sets the named parameter.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        use crate::params::Parameterized;
        match self {
            BuiltModel::Chain(c) => c.set(name, value),
            BuiltModel::Other(m) => m.set(name, value),
        }
    }

    /// The model as a trait object.
    pub fn into_model(self) -> Box<dyn Model> {
        match self {
            BuiltModel::Chain(c) => Box::new(c),
            BuiltModel::Other(m) => m,
        }
    }
}

impl Clone for BuiltModel {
    fn clone(&self) -> Self {
        match self {
            BuiltModel::Chain(c) => BuiltModel::Chain(c.clone()),
            BuiltModel::Other(m) => BuiltModel::Other(m.clone_model()),
        }
    }
}

impl std::fmt::Debug for BuiltModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuiltModel::Chain(c) => f.debug_tuple("Chain").field(c).finish(),
            BuiltModel::Other(m) => f.debug_tuple("Other").field(&m.dof_names()).finish(),
        }
    }
}
