//! The files the commands write follow drivecycle-output's rules (docs/outputs.md); this
//! module adds what only a terminal program does: JSON on stdout.

use std::io::Write;

pub use drivecycle_output::*;

/// Prints `value` as pretty JSON on stdout.
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    // As an io::Error, so that a closed stdout (`| head`) is seen as the reader leaving.
    serde_json::to_writer_pretty(&mut out, value).map_err(std::io::Error::from)?;
    writeln!(out)?;
    Ok(())
}
