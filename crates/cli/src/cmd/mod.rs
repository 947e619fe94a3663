//! One module per command group; each owns its arguments and its `run`.

pub mod cycle;
pub mod cycles;
pub mod ingest;
pub mod report;
pub mod run;
pub mod sim;
pub mod ulog;
pub mod ulog_table;
pub mod vehicle;

/// `args` parsed as one command group's line (for the tests of a group's flags).
#[cfg(test)]
pub(crate) fn parse<C: clap::Subcommand>(args: &[&str]) -> C {
    use clap::{FromArgMatches, Parser};
    #[derive(Parser)]
    struct Line<C: clap::Subcommand + FromArgMatches> {
        #[command(subcommand)]
        command: C,
    }
    match Line::<C>::try_parse_from(args) {
        Ok(l) => l.command,
        Err(e) => panic!("{args:?}: {e}"),
    }
}
