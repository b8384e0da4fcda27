//! End-to-end tests of the `ident` binary, one module per command or concern, linked into one
//! test binary (`cargo test --test main`; one area: `cargo test --test main run::`).

mod common;

mod bad_input;
mod cli;
mod faults;
mod frf;
mod impact;
mod inspect;
mod levels;
mod model_free;
mod plan;
mod predict;
mod real_data;
mod report;
#[cfg(feature = "rerun")]
mod rerun;
mod robustness;
mod run;
mod simulate;
