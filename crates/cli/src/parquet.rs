//! Parquet bytes for the commands (feature `parquet`): any list of records as a table. The
//! bytes are then written through `crate::output` like any other file (Parquet needs a `Send`
//! writer, which `output`'s `&mut dyn Write` is not).

use std::path::Path;

/// True when the output path asks for Parquet by its name (`.parquet`).
pub fn wants_parquet(path: &Path) -> bool {
    drivecycle_trace::is_parquet_path(path)
}

/// The records as a Parquet table, one row each (see `drivecycle_trace::Table`).
#[cfg(feature = "parquet")]
pub fn records_bytes<T: serde::Serialize>(records: &[T]) -> anyhow::Result<Vec<u8>> {
    Ok(drivecycle_trace::Table::from_records(records)?.write_parquet(Vec::new())?)
}

#[cfg(not(feature = "parquet"))]
const NONE: &str = "this drivecycle was built without Parquet support (cargo feature `parquet`)";

#[cfg(not(feature = "parquet"))]
pub fn records_bytes<T: serde::Serialize>(_: &[T]) -> anyhow::Result<Vec<u8>> {
    anyhow::bail!(NONE)
}
