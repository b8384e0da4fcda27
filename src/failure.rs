//! Exit codes and error printing: 0 success, 2 bad input or usage, 1 anything else (a numerical
//! failure, a write that failed, a defect).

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

/// Whether the error was caused by the input (exit 2) rather than by ident or the machine
/// (exit 1): each library error variant says which it is.
pub fn is_bad_input(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.is::<Usage>()
            || e.downcast_ref::<ingest::Error>()
                .is_some_and(ingest::Error::is_bad_input)
            || e.downcast_ref::<dsp::Error>()
                .is_some_and(dsp::Error::is_bad_input)
            || e.downcast_ref::<dsp::StitchError>()
                .is_some_and(|s| s.source.is_bad_input())
            || e.downcast_ref::<identify::Error>()
                .is_some_and(identify::Error::is_bad_input)
            || e.downcast_ref::<identify::FitError>()
                .is_some_and(identify::FitError::is_bad_input)
    })
}

/// The error and its causes, one per line, each fact once: a cause whose text the lines above
/// already hold is left out.
pub fn chain_text(err: &anyhow::Error) -> String {
    let mut text = format!("error: {err}");
    for cause in err.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(&format!("\n  caused by: {cause}"));
        }
    }
    text
}

/// Prints the error chain to stderr and returns the exit code. A closed stdout (e.g. `| head`) is
/// not a failure.
pub fn report(err: &anyhow::Error) -> ExitCode {
    // A reader that stopped reading (`ident inspect … | head`): stop quietly, as command-line
    // tools do. The pipe's error may come wrapped by the JSON writer.
    let broken_pipe = err.chain().any(|e| {
        let kind = e
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind)
            .or_else(|| e.downcast_ref::<serde_json::Error>()?.io_error_kind());
        kind == Some(std::io::ErrorKind::BrokenPipe)
    });
    if broken_pipe {
        return ExitCode::SUCCESS;
    }
    eprintln!("{}", chain_text(err));
    ExitCode::from(if is_bad_input(err) { 2 } else { 1 })
}

/// Installs the panic hook: a panic inside polars, which `ingest` reports as a bad file, is not
/// printed (the error is); every other panic is a defect and goes to the default hook.
pub fn install_panic_hook() {
    ingest::hook_uncontained_panics(std::panic::take_hook());
}

/// A panic that reached `main` (one the hook did not print, or any other): said as an internal
/// error, exit 1.
pub fn report_panic(panic: &(dyn std::any::Any + Send)) -> ExitCode {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into());
    eprintln!("error: internal error (a defect of ident; please report it): {what}");
    ExitCode::from(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_pipe_ends_quietly_also_through_the_json_writer() {
        let pipe = || std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert_eq!(report(&anyhow::Error::from(pipe())), ExitCode::SUCCESS);
        let json = serde_json::Error::io(pipe());
        assert_eq!(report(&anyhow::Error::from(json)), ExitCode::SUCCESS);
        let other = serde_json::Error::io(std::io::Error::from(std::io::ErrorKind::NotFound));
        assert_eq!(report(&anyhow::Error::from(other)), ExitCode::from(1));
    }

    #[test]
    fn a_cause_already_said_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let err = anyhow::Error::from(io).context("x/experiment.toml: No such file");
        assert_eq!(chain_text(&err), "error: x/experiment.toml: No such file");
        let err = anyhow::anyhow!("inner").context("outer");
        assert_eq!(chain_text(&err), "error: outer\n  caused by: inner");
    }

    #[test]
    fn numerical_failures_are_not_bad_input() {
        let singular = anyhow::Error::from(identify::Error::Singular { f_hz: 3.0 });
        assert!(!is_bad_input(&singular));
        let missing = anyhow::Error::from(identify::Error::Missing {
            part: "link w".into(),
            key: "length_m".into(),
            hint: "a wire needs a length".into(),
        });
        assert!(is_bad_input(&missing));
        assert!(is_bad_input(&anyhow::Error::from(Usage("x".into()))));
    }
}
