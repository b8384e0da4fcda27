//! Exit codes and error printing (DESIGN.md §4): 0 success, 2 bad input or usage, 1 anything else.

use std::process::ExitCode;

/// A usage problem found after argument parsing (a flag value that makes no sense with the input).
#[derive(Debug)]
pub struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// Whether the error was caused by the input (exit 2) rather than by ident itself (exit 1).
pub fn is_bad_input(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.is::<ingest::Error>()
            || e.is::<Usage>()
            || e.is::<dsp::Error>()
            || e.is::<identify::Error>()
    })
}

/// Prints the error chain to stderr and returns the exit code. A closed stdout (e.g. `| head`) is
/// not a failure.
pub fn report(err: &anyhow::Error) -> ExitCode {
    let broken_pipe = err.chain().any(|e| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    });
    if broken_pipe {
        return ExitCode::SUCCESS;
    }
    let mut text = format!("error: {err}");
    for cause in err.chain().skip(1) {
        text.push_str(&format!("\n  caused by: {cause}"));
    }
    eprintln!("{text}");
    ExitCode::from(if is_bad_input(err) { 2 } else { 1 })
}
