//! `ident`: measurement and system identification for vibration-isolation experiments.
//!
//! The binary only wires the library crates together: `ingest` reads experiments and recordings,
//! `dsp` estimates spectra and FRFs, `identify` predicts and fits physical models, and `reports`
//! writes the output files. See `ident --help`.

use std::process::ExitCode;

use clap::Parser;

/// mimalloc: the FRF pass allocates and frees a decompressed chunk, its decoded blocks and the
/// segment buffers on several threads; the system allocator returns those pages to the kernel
/// and faults them in again (see bench/frf).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod cli;
mod failure;
mod pipeline;
mod progress;

fn main() -> ExitCode {
    let args = cli::Args::parse();
    failure::install_panic_hook();
    match std::panic::catch_unwind(|| pipeline::dispatch(args)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(err)) => failure::report(&err),
        Err(panic) => failure::report_panic(panic.as_ref()),
    }
}
