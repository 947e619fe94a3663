//! End-to-end tests: they run the real `drivecycle` binary. One topic per module.

mod util;

mod corpus;
mod cycle;
mod cycles;
mod demo;
mod fastsim;
mod ingest;
mod output;
mod parquet;
mod privacy;
mod report;
mod sim;
mod stream;
mod terminal;
mod trace;
mod ulog;
mod ulog_mcap;
mod ulog_table;
mod validation;
