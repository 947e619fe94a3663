//! `drivecycle cycles`: the bundled drive cycles.

use clap::{Args, Subcommand, ValueEnum};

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
    #[arg(long, value_enum, default_value_t = Format::Csv, requires = "export")]
    format: Format,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    Csv,
    Fastsim,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Cycles(a) = self;
        if let Some(name) = a.export {
            crate::output::guard([std::path::Path::new(&name)], a.output.as_deref())?;
            let c = drivecycle_cycle::Cycle::load(&name)?;
            if a.format == Format::Fastsim {
                use drivecycle_cycle::fastsim::{write_fastsim_csv, write_fastsim_json};
                let json = |p: &std::path::Path| {
                    p.extension()
                        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
                };
                match &a.output {
                    Some(p) if json(p) => {
                        crate::output::write_file(p, |w| Ok(write_fastsim_json(&c, w)?))?
                    }
                    Some(p) => crate::output::write_file(p, |w| Ok(write_fastsim_csv(&c, w)?))?,
                    None => write_fastsim_csv(&c, std::io::stdout().lock())?,
                }
                return Ok(());
            }
            match &a.output {
                Some(p) if crate::output::wants_mcap(p) => crate::output::write_cycle_mcap(p, &c)?,
                Some(p) => crate::output::write_file(p, |w| Ok(c.write_csv(w)?))?,
                None => c.write_csv(std::io::stdout().lock())?,
            }
            return Ok(());
        }
        let rows = drivecycle_pipeline::commands::bundled_cycles()?;
        if a.json {
            return crate::output::print_json(&rows);
        }
        crate::term::print(&drivecycle_pipeline::text::bundled_cycles(&rows))?;
        Ok(())
    }
}
