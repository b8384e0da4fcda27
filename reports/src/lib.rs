//! Renderers for `ident` results.
//!
//! `reports` turns the plain result structs of an analysis into the files of an output directory
//! (`docs/formats/outputs.md`): `summary.json` (the `ident.summary/1` contract), `frf.parquet` (one row per
//! frequency line: `channel, band, f_hz, re, im, coherence, rel_err`), `frf-summary.json`,
//! `report.html` ([`HtmlReport`] of a [`ReportData`]), `frf.uff` ([`UffFrf`], universal file
//! dataset 58) and, for `ident compare`, `compare.html` / `compare.json` ([`CompareHtml`],
//! [`CompareJson`] of a [`Comparison`], aligned once from a [`CompareData`]). The caller fills
//! plain structs; the crate formats them (it uses `dsp` and `identify` types, never their
//! algorithms, but for the level tracking of a comparison).
//!
//! Nothing is computed here: every number is taken from the result structs as given. The only
//! arithmetic is presentation: |H| in dB and phase in degrees for the plots, the ±1σ band
//! |H|·(1 ± ε), relative differences in percent in the mode and violin tables, and the
//! [`Verdict`] sentence built from the link corrections with the documented
//! [`MODEL_TOLERANCE`] of 5 %.
//!
//! # HTML
//! The pages are minijinja templates (`templates/`) compiled into the crate, filled with already
//! formatted text; they are self-contained (inline CSS and SVG, no scripts, no external
//! resources) and open from disk. Plots are drawn with plotters' SVG backend without font files:
//! text is written as SVG `<text>` elements and laid out by the browser. A value that was not
//! identified is shown as "—", never as 0 or NaN.
//!
//! # Conventions
//! - Values that were not identified are `None` and serialise as JSON `null`, never a made-up number.
//! - Frequencies are in Hz, stiffnesses in N/m, damping as a ratio of critical; phases do not appear
//!   in the files (FRFs are stored as real and imaginary parts).
//! - Each output format is one [`Exporter`]; [`OutputDir`] writes a set of exporters atomically:
//!   the files are built in a staging directory beside the destination and renamed into place, so a
//!   failure never leaves a half-written report.
//!
//! # Example
//! ```
//! use reports::{Exporter, FrfCurve, FrfTable, OutputDir, ParquetFrf};
//! let table = FrfTable {
//!     curves: vec![FrfCurve {
//!         channel: "disk1".into(),
//!         band: "stitched".into(),
//!         f_hz: vec![1.0, 2.0],
//!         re: vec![1.0, 0.9],
//!         im: vec![0.0, -0.1],
//!         coherence: vec![0.99, 0.98],
//!         rel_err: vec![0.01, 0.02],
//!     }],
//! };
//! let dir = tempfile::tempdir().unwrap();
//! let out = dir.path().join("report");
//! OutputDir::new(&out).write(&[&ParquetFrf::new(&table)]).unwrap();
//! assert!(out.join("frf.parquet").is_file());
//! ```
#![deny(missing_docs)]

mod compare;
mod error;
mod exporter;
mod format;
mod html;
mod json;
mod output;
mod parquet;
mod plan;
mod plots;
mod prediction;
#[cfg(test)]
mod report_content_tests;
mod report_data;
#[cfg(feature = "rerun")]
mod rerun;
#[cfg(test)]
mod sample;
mod summary;
mod text;
mod uff;
mod verdict;

pub use compare::{
    COMPARE_SCHEMA, CompareData, CompareHtml, CompareJson, ComparedExperiment, Comparison,
    DecayComparison, LinkComparison, LinkValues, ModeComparison, ModeValues, NamedSummary,
    UnsharedLink, excitation_level,
};
pub use format::MISSING;
pub use html::HtmlReport;
pub use prediction::{
    FrfBasis, PredictedFrf, PredictedLink, PredictedMode, PredictedOptimum, Prediction, SweepPoint,
    prediction_text,
};
pub use report_data::{
    ChannelPlot, DecayEstimateRow, DecayPlot, DistortionPlot, ExperimentHeader, MeasuredCurve,
    ModelCurve, ReportData, RunHeader, TimeSeries,
};
#[cfg(feature = "rerun")]
pub use rerun::{FILE_NAME as RERUN_FILE, RerunRecording};
pub use text::{frf_summary, run_summary};
pub use uff::{UffFrf, UffMeta, UffQuantity, uff_date};
pub use verdict::{MODEL_TOLERANCE, Verdict};

pub use error::Error;
pub use exporter::Exporter;
pub use json::JsonFile;
pub use output::OutputDir;
pub use parquet::{FrfCurve, FrfTable, ParquetFrf, read_frf_parquet};
pub use plan::{
    BandEntry, ExcitationCsv, ExcitationWav, LimitEntry, PLAN_SCHEMA, ParasiticEntry, PlanFacts,
    PlanHtml, PlanModeEntry, PlanSummary, PlanTargetEntry, PlannedEntry, TargetValueEntry,
    TextFile, plan_text, plan_toml_header,
};
pub use summary::{
    ChannelDistortionSummary, ChannelFrfSummary, ChannelNoiseEntry, DecayResult, DistortionSummary,
    FitParamResult, FitSummary, FrfSummary, LinkResult, MeasuredModeResult, ModeResult, RunSummary,
    SCHEMA, ShapeEntry, Summary, SummaryError, ViolinResult, WarningEntry, level_warnings,
};
