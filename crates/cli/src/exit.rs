//! The exit codes, defined once (README.md, "Exit codes", lists them).

use std::process::ExitCode;

/// Everything asked was done (a closed stdout, `drivecycle … | head`, included).
pub const OK: u8 = 0;
/// The command failed: an input that cannot be read or used, a check that refused, an I/O
/// error. Nothing was written, or what was written is complete and listed.
pub const FAILED: u8 = 1;
/// The command line is wrong: an unknown flag or command, a missing or malformed value
/// (clap's own code for usage errors).
pub const USAGE: u8 = 2;
/// Part of a batch failed: `ingest` of several files wrote the traces it could, and some
/// inputs gave no trace or some traces could not be written (listed in the summary).
pub const PARTIAL: u8 = 3;
/// Killed by signal N (SIGINT 130, SIGTERM 143) after removing its temporary files.
pub const SIGNAL_BASE: u8 = 128;

/// A batch that did part of its work; the command's summary lists what failed.
#[derive(Debug)]
pub struct Partial(pub String);

impl std::fmt::Display for Partial {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Partial {}

/// The exit code of a command's outcome; errors are printed here with their chain of causes.
pub fn code(result: anyhow::Result<()>) -> ExitCode {
    let Err(e) = result else {
        return ExitCode::from(OK);
    };
    if crate::output::is_broken_pipe(&e) {
        return ExitCode::from(OK);
    }
    eprintln!("error: {e}");
    let mut said = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        // Errors like `path: what the OS said` end with their source's text: say it once.
        if !said.ends_with(&c) {
            eprintln!("  caused by: {c}");
        }
        said = c;
    }
    if e.downcast_ref::<Partial>().is_some() {
        ExitCode::from(PARTIAL)
    } else {
        ExitCode::from(FAILED)
    }
}
