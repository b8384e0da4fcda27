//! Simulation specs and the experiment directory `ident simulate` writes from one
//! (`docs/formats/simulation.md`): the spec is read into identify's truth and sensor models and
//! dsp's excitations ([`SimulationSpec::load`]); the manifest, the truth and the README are
//! written from it ([`SimulationSpec::manifest_text`], [`SimulationSpec::truth_text`],
//! [`SimulationSpec::readme`]).

mod plan;
mod spec;
#[cfg(test)]
mod tests;
mod write;

pub use plan::PlanSpec;
pub use spec::{SIMULATION_SCHEMA, SimulatedRun, SimulationSpec};
pub use write::{GROUP_TOPIC, TRUTH_FILE, TRUTH_SCHEMA};
