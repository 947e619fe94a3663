//! `drivecycle vehicle import`: a FASTSim 3 vehicle file as a drivecycle vehicle file.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use drivecycle_sim::fastsim::import_fastsim_yaml;

/// What `drivecycle vehicle` does besides printing or checking a vehicle file.
#[derive(Subcommand)]
pub enum Action {
    /// Read a FASTSim 3 battery-electric vehicle (YAML, as `fastsim.Vehicle.to_yaml()` writes
    /// it) and write it as a drivecycle vehicle file with a `[fastsim]` table.
    Import(ImportArgs),
}

#[derive(Args)]
pub struct ImportArgs {
    /// The FASTSim 3 vehicle file (.yaml).
    #[arg(value_name = "FILE.yaml")]
    file: PathBuf,
    /// The vehicle file to write (TOML); stdout when absent.
    #[arg(short, long, value_name = "FILE.toml")]
    output: Option<PathBuf>,
    /// Print the imported vehicle and the mapping notes as JSON (the TOML still goes to
    /// --output when given).
    #[arg(long)]
    json: bool,
}

impl Action {
    pub fn run(self) -> anyhow::Result<()> {
        let Action::Import(a) = self;
        let origin = a.file.display().to_string();
        let text =
            std::fs::read_to_string(&a.file).map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
        let imp = import_fastsim_yaml(&text, &origin)?;
        let out = imp.to_toml(&origin);
        match &a.output {
            Some(p) => {
                crate::output::guard([a.file.as_path()], [p.as_path()])?;
                crate::output::write_bytes(p, out.as_bytes())?
            }
            None if a.json => {}
            None => crate::term::print(&out)?,
        }
        if a.json {
            return crate::output::print_json(&serde_json::json!({
                "input": origin,
                "output": a.output.as_ref().map(|p| p.display().to_string()),
                "notes": imp.notes,
                "vehicle": imp.vehicle,
            }));
        }
        Ok(())
    }
}
