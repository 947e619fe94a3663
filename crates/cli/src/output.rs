//! The files the commands write follow drivecycle-output's rules (docs/outputs.md); this
//! module adds what only a terminal program does: JSON on stdout, MCAP bytes put in place.

use std::io::Write;
use std::path::Path;

pub use drivecycle_output::*;

/// Prints `value` as pretty JSON on stdout.
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value)?;
    writeln!(out)?;
    Ok(())
}

/// Writes a cycle as MCAP (see `drivecycle_pipeline::mcap::cycle_bytes`).
pub fn write_cycle_mcap(path: &Path, c: &drivecycle_cycle::Cycle) -> anyhow::Result<()> {
    let bytes = drivecycle_pipeline::mcap::cycle_bytes(c)?;
    write_bytes(path, &bytes)
}
