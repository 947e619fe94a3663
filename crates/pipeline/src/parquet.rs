//! Parquet bytes (feature `parquet`): traces, and any list of records as a table, one row
//! each (see `drivecycle_trace::Table`). Without the feature each says it is missing.

use drivecycle_trace::Trace;
use serde::Serialize;

/// A trace as Parquet, the CSV's columns with their units.
#[cfg(feature = "parquet")]
pub fn trace_bytes(t: &Trace) -> anyhow::Result<Vec<u8>> {
    Ok(t.write_parquet(Vec::new())?)
}

/// The records as a Parquet table, one row each, columns named as they serialize.
#[cfg(feature = "parquet")]
pub fn records_bytes<T: Serialize>(records: &[T]) -> anyhow::Result<Vec<u8>> {
    Ok(drivecycle_trace::Table::from_records(records)?.write_parquet(Vec::new())?)
}

/// Why there are no Parquet bytes in a build without the feature.
#[cfg(not(feature = "parquet"))]
pub(crate) const MISSING: &str =
    "this drivecycle was built without Parquet support (cargo feature `parquet`)";

#[cfg(not(feature = "parquet"))]
pub fn trace_bytes(_: &Trace) -> anyhow::Result<Vec<u8>> {
    anyhow::bail!(MISSING)
}

#[cfg(not(feature = "parquet"))]
pub fn records_bytes<T: Serialize>(_: &[T]) -> anyhow::Result<Vec<u8>> {
    anyhow::bail!(MISSING)
}
