//! Named parameters: the generic interface a fitter uses to free any subset of a model's
//! parameters, whatever the model kind.

use crate::error::{Error, Result};

/// A model whose parameters can be read and written by name.
///
/// Names are dotted paths: `wire1.stiffness`, `wire1.damping_ratio`, `disk1.mass`,
/// `violin.wire1.1.frequency`, `stiffness.scale`, `h_in`. Values are in the units the name's
/// model documents (SI for chains, the source's units for the seed models).
pub trait Parameterized {
    /// Every parameter name the model exposes, in a stable order.
    fn param_names(&self) -> Vec<String>;

    /// The current value of parameter `name`.
    fn get(&self, name: &str) -> Result<f64>;

    /// Sets parameter `name` to `value`.
    fn set(&mut self, name: &str, value: f64) -> Result<()>;

    /// A copy of the model with the given parameters set, in order.
    fn with_params(&self, params: &[(&str, f64)]) -> Result<Self>
    where
        Self: Sized + Clone,
    {
        let mut out = self.clone();
        for (name, value) in params {
            out.set(name, *value)?;
        }
        Ok(out)
    }

    /// The current values of the named parameters.
    fn get_many(&self, names: &[&str]) -> Result<Vec<f64>> {
        names.iter().map(|n| self.get(n)).collect()
    }
}

/// The error for a parameter name that `model` does not expose.
pub(crate) fn unknown_parameter(name: &str, names: Vec<String>) -> Error {
    Error::UnknownParameter {
        name: name.into(),
        valid: names.join(", "),
    }
}
