//! `drivecycle cycles`: the bundled drive cycles.

use std::path::Path;

use clap::{Args, Subcommand};
use drivecycle_pipeline::encode::CycleFormat;

#[derive(Subcommand)]
pub enum Commands {
    /// List the bundled drive cycles with duration, distance and source.
    Cycles(CyclesArgs),
}

#[derive(Args)]
pub struct CyclesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Write one cycle (bundled name or file) as CSV to stdout, or to `--output`.
    #[arg(long, value_name = "NAME")]
    export: Option<String>,
    /// With `--export`: the file to write; CSV, or MCAP (Foxglove) when it ends in `.mcap`.
    #[arg(short, long, value_name = "FILE", requires = "export")]
    output: Option<std::path::PathBuf>,
    /// With `--export`: `csv` (drivecycle's `time_s,speed_kmh[,grade_pct]`) or `fastsim`
    /// (NREL FASTSim 3's cycle CSV, `time_seconds,speed_meters_per_second,grade`; its JSON form,
    /// with `init_elev_meters`, when the output ends in `.json`).
    #[arg(long, value_enum, default_value_t = CycleFormat::Csv, requires = "export")]
    format: CycleFormat,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Cycles(a) = self;
        if let Some(name) = a.export {
            crate::output::guard([Path::new(&name)], a.output.as_deref())?;
            let c = drivecycle_cycle::Cycle::load(&name)?;
            let to = a.output.as_deref().unwrap_or(Path::new("-"));
            return crate::output::write_bytes(to, &a.format.file(to, &c)?);
        }
        let rows = drivecycle_pipeline::commands::bundled_cycles()?;
        if a.json {
            return crate::output::print_json(&rows);
        }
        crate::term::print(&drivecycle_pipeline::text::bundled_cycles(&rows))?;
        Ok(())
    }
}
