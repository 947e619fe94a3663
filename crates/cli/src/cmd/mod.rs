//! One module per command group; each owns its arguments and its `run`.

pub mod cycle;
pub mod cycles;
pub mod ingest;
pub mod privacy;
pub mod report;
pub mod run;
pub mod sim;
pub mod ulog;
pub mod ulog_table;
pub mod vehicle;
