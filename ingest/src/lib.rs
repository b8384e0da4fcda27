//! Experiment manifests and recordings for `ident`.
//!
//! This crate reads and validates what an experiment directory holds
//! (`docs/formats/experiment.md`, `docs/formats/recordings.md`):
//!
//! - **Manifests.** [`Experiment::load`] parses `experiment.toml` (schema
//!   `ident.experiment/1`) into the types of the crates that use them: the model as an
//!   [`identify::ModelDef`] (materials as [`identify::Material`], quantities as
//!   [`identify::Quantity`]), the analysis settings as [`dsp::AnalysisSettings`] and
//!   [`identify::FitParams`], plus the experiment's own [`ChannelSpec`] and [`RunSpec`]. Every
//!   error names the file and the TOML key path, with array entries indexed from 0
//!   (`model.link[2].diameter_m`). Unknown keys are errors that list the valid keys and
//!   suggest the closest one.
//! - **Draft manifests.** [`Draft`] writes a model-free `experiment.toml` for recordings that
//!   have none, every guess (units from channel names, the input channel, run kinds and bands
//!   from `dsp::recognise_excitation`) marked for the user to confirm.
//! - **Recordings.** [`open_recording`] returns a [`BlockSource`] that streams
//!   [`SampleBlock`]s of calibrated samples from MCAP (`x-ident-samples` groups), CSV or
//!   Parquet files; [`read_all`] loads a small file whole; [`open_read_ahead`] reads and decodes
//!   on a thread of its own while the caller works ([`Experiment::open_run`] uses it).
//!   [`McapWriter`] writes the same contract atomically.
//!
//! # Conventions
//! - **Units.** Everything is SI after calibration: stored value × `scale` ÷ sensitivity,
//!   where `scale` (MCAP metadata) maps stored values to the recorded unit (e.g. counts to
//!   volts) and the manifest's `sensitivity` is recorded value per SI unit (e.g. V per m/s²).
//! - **Timebase.** The sample index, not `log_time`, is the timebase. Blocks carry the index
//!   of their first sample; blocks are contiguous unless [`ReadOptions::allow_gaps`] is set.
//! - **Channel order.** Block channels are in [`RecordingInfo::channels`] order: groups in
//!   MCAP channel-id order, storage order within a group (tables: column order).
//! - **Validation.** Readers check MCAP chunk, data-section and summary CRCs, the end magic,
//!   block lengths and channel counts, index continuity, finiteness, and the channels the
//!   manifest requires. An error found late in a file is returned after earlier blocks; a
//!   source never ends silently short.
//! - **Warnings.** Clipping is not an error: [`StatsAccumulator`] reports it as a
//!   [`Warning`]: runs of at least [`CLIP_MIN_RUN`] equal samples at an integer full scale,
//!   or of at least [`CLIP_MIN_RUN_AT_EXTREME`] at the channel's own minimum or maximum.
//!
//! # Example
//! ```no_run
//! use std::path::Path;
//! use ingest::{Experiment, collect};
//!
//! let exp = Experiment::load(Path::new("fixtures/three-mass"))?;
//! for run in &exp.runs {
//!     let mut source = exp.open_run(run)?;
//!     let rec = collect(source.as_mut())?;
//!     assert_eq!(rec.info.channels.len(), exp.channels.len());
//! }
//! # Ok::<(), ingest::Error>(())
//! ```
//!
//! The vocabulary of models (elements, materials, devices, seed parameters and dof names) is
//! declared once, in `identify`; this crate only reads it from TOML.
#![deny(missing_docs)]

mod dtype;
mod error;
mod experiment;
mod mcap;
mod read_ahead;
mod recording;
mod simulation;
mod stats;
mod suggest;
mod table;
mod walk;
mod warning;

#[cfg(test)]
mod corpus_tests;
#[cfg(test)]
mod fuzz_tests;
#[cfg(test)]
mod testutil;

pub use dtype::Dtype;
pub use error::{CrcSection, Error, Result};
pub use experiment::{
    AnalysisSpec, ChannelRole, ChannelSpec, Draft, DraftChannel, DraftRun, EXPERIMENT_SCHEMA,
    Experiment, MANIFEST_FILE, RunKind, RunSpec, ShakerSpec, Unit, guess_input, guess_unit,
};
pub use mcap::{
    BLOCK_HEADER_BYTES, GroupId, GroupSpec, McapSource, McapWriter, SAMPLES_ENCODING,
    WriterOptions, write_recording,
};
pub use read_ahead::{READ_AHEAD_BLOCKS, open_read_ahead};
pub use recording::{
    BlockSource, DEFAULT_BLOCK_SAMPLES, Format, GroupInfo, ReadOptions, Recording, RecordingInfo,
    SampleBlock, collect, open_recording, read_all, scan_stats,
};
pub use simulation::{
    GROUP_TOPIC, PlanSpec, SIMULATION_SCHEMA, SimulatedRun, SimulationSpec, TRUTH_FILE,
    TRUTH_SCHEMA,
};
pub use stats::{CLIP_MIN_RUN, CLIP_MIN_RUN_AT_EXTREME, ChannelStats, StatsAccumulator};
pub use table::{
    TIME_COLUMN, TIME_REL_TOL, TableSource, hook_uncontained_panics, panic_is_contained,
};
pub use warning::Warning;
