//! `drivecycle cycles`: the bundled drive cycles.

use std::io::Write;

use clap::{Args, Subcommand, ValueEnum};
use drivecycle_cycle::{BUNDLED, KMH_PER_MPS};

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

#[derive(serde::Serialize)]
struct Row {
    name: &'static str,
    samples: usize,
    step_s: f64,
    duration_s: f64,
    distance_km: f64,
    avg_speed_kmh: f64,
    max_speed_kmh: f64,
    source: &'static str,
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
        let mut rows = Vec::new();
        for b in BUNDLED {
            let c = b.load()?;
            rows.push(Row {
                name: b.name,
                samples: c.len(),
                step_s: c.time_s[1] - c.time_s[0],
                duration_s: c.duration_s(),
                distance_km: c.distance_m() / 1000.0,
                avg_speed_kmh: c.distance_m() / c.duration_s() * KMH_PER_MPS,
                max_speed_kmh: c.speed_mps.iter().fold(0.0f64, |m, &v| m.max(v)) * KMH_PER_MPS,
                source: b.source,
            });
        }
        if a.json {
            return crate::output::print_json(&rows);
        }
        let mut out = std::io::stdout().lock();
        writeln!(
            out,
            "{:<13} {:>7} {:>6} {:>10} {:>11} {:>8} {:>8}",
            "name", "samples", "step_s", "duration_s", "distance_km", "avg_kmh", "max_kmh"
        )?;
        for r in rows {
            writeln!(
                out,
                "{:<13} {:>7} {:>6} {:>10} {:>11.3} {:>8.2} {:>8.2}",
                r.name,
                r.samples,
                r.step_s,
                r.duration_s,
                r.distance_km,
                r.avg_speed_kmh,
                r.max_speed_kmh,
            )?;
            // The source under its row, wrapped, so the table stays within 80 columns.
            super::ingest::wrap(&mut out, r.source, "  ")?;
        }
        Ok(())
    }
}
