//! The bytes of a command's data file in the form its name asks for: MCAP for `.mcap`, Parquet
//! for `.parquet`, JSON for `.json`, else CSV. The caller puts them in place by its own rules.

use std::path::Path;

use drivecycle_cycle::Cycle;
use drivecycle_sim::Step;
use serde::Serialize;

fn has_ext(path: &Path, ext: &str) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// `value` as pretty JSON with a final newline.
pub fn json_bytes(value: &impl Serialize) -> anyhow::Result<Vec<u8>> {
    let mut out = serde_json::to_vec_pretty(value)?;
    out.push(b'\n');
    Ok(out)
}

/// The form of a cycle file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CycleFormat {
    /// drivecycle's trace CSV, or MCAP (Foxglove) for `.mcap`.
    Csv,
    /// NREL FASTSim 3's cycle CSV, or its JSON for `.json`.
    Fastsim,
}

impl CycleFormat {
    /// The bytes of `c` in this form for the file `path`.
    pub fn file(self, path: &Path, c: &Cycle) -> anyhow::Result<Vec<u8>> {
        match self {
            CycleFormat::Csv => cycle_file(path, c),
            CycleFormat::Fastsim => fastsim_cycle_file(path, c),
        }
    }
}

/// A cycle: MCAP (Foxglove) for `.mcap`, else the trace CSV (`time_s,speed_kmh[,grade_pct]`).
pub fn cycle_file(path: &Path, c: &Cycle) -> anyhow::Result<Vec<u8>> {
    if has_ext(path, "mcap") {
        return crate::mcap::cycle_bytes(c);
    }
    let mut out = Vec::new();
    c.write_csv(&mut out)?;
    Ok(out)
}

/// A cycle as NREL FASTSim 3 reads it: its JSON form for `.json`, else its cycle CSV.
pub fn fastsim_cycle_file(path: &Path, c: &Cycle) -> anyhow::Result<Vec<u8>> {
    use drivecycle_cycle::fastsim::{write_fastsim_csv, write_fastsim_json};
    let mut out = Vec::new();
    if has_ext(path, "json") {
        write_fastsim_json(c, &mut out)?;
    } else {
        write_fastsim_csv(c, &mut out)?;
    }
    Ok(out)
}

/// A simulation's steps: MCAP for `.mcap`, Parquet for `.parquet` (the CSV's columns, values
/// unrounded, units as field metadata), else CSV.
pub fn steps_file(path: &Path, steps: &[Step]) -> anyhow::Result<Vec<u8>> {
    if has_ext(path, "mcap") {
        return crate::mcap::steps_bytes(steps);
    }
    if drivecycle_trace::is_parquet_path(path) {
        return crate::parquet::records_bytes(steps);
    }
    let mut out = Vec::new();
    drivecycle_sim::csv::write_steps(&mut out, steps)?;
    Ok(out)
}

/// `rows` as a Parquet table for `.parquet`, else `json` as JSON.
pub fn rows_or_json<T: Serialize>(
    path: &Path,
    rows: &[T],
    json: &impl Serialize,
) -> anyhow::Result<Vec<u8>> {
    if drivecycle_trace::is_parquet_path(path) {
        crate::parquet::records_bytes(rows)
    } else {
        json_bytes(json)
    }
}
