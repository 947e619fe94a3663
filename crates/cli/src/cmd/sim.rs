//! `drivecycle vehicle | analyze | sim | sweep | size-battery`: the EV drivetrain on drive
//! cycles.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use drivecycle_pipeline::commands::{load_cycle, load_cycles};
use drivecycle_sim::{
    gear_report, simulate, size_battery, sweep_counted, text, ControllerKind, SimOptions,
    SizingRequest, SizingTarget, SweepRange, SweepTable, Vehicle, DEFAULT_VEHICLE_TOML,
};

use crate::output::{print_json, write_bytes, write_file, write_json};

#[derive(Subcommand)]
pub enum Commands {
    /// Print the built-in vehicle file (copy and edit it), or check a vehicle file.
    Vehicle(VehicleArgs),
    /// Quasi-static motor demand per gear on one or more cycles, and the gear to couple in.
    Analyze(AnalyzeArgs),
    /// Forward simulation: driver, motor, driveline, brakes and battery on a cycle.
    Sim(SimArgs),
    /// Sweep one vehicle parameter over a range on one or more cycles.
    Sweep(SweepArgs),
    /// Size a battery pack for a range on one or more cycles.
    SizeBattery(SizeArgs),
}

#[derive(Args)]
pub struct VehicleOpt {
    /// Vehicle file (TOML); the built-in study vehicle when absent.
    #[arg(long, value_name = "FILE")]
    vehicle: Option<PathBuf>,
}

impl VehicleOpt {
    /// The vehicle file, when one is named.
    fn path(&self) -> Option<&Path> {
        self.vehicle.as_deref()
    }

    fn load(&self) -> anyhow::Result<Vehicle> {
        Ok(Vehicle::from_path_or_study(self.path())?)
    }
}

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct VehicleArgs {
    /// `import`: a FASTSim 3 vehicle file (cmd/vehicle.rs).
    #[command(subcommand)]
    action: Option<crate::cmd::vehicle::Action>,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Print the vehicle as JSON instead.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct AnalyzeArgs {
    /// Cycles: bundled names (`drivecycle cycles`) or CSV files.
    #[arg(required = true, value_name = "CYCLE")]
    cycles: Vec<String>,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SimArgs {
    /// Cycle: a bundled name or a CSV file.
    #[arg(value_name = "CYCLE")]
    cycle: String,
    #[command(flatten)]
    vehicle: VehicleOpt,
    #[command(flatten)]
    options: SimOptions,
    /// Driver controller (overrides driver.controller; `pi` uses driver.ki_per_m, or 0.5 if 0).
    #[arg(long, value_enum)]
    controller: Option<ControllerKind>,
    /// Write every step as CSV, or as MCAP (Foxglove) when FILE ends in `.mcap`, or as Parquet
    /// when it ends in `.parquet`.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write the summary as JSON.
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    range: SweepRange,
    /// Cycle (repeat for several): bundled name or CSV file.
    #[arg(long = "cycle", required = true, value_name = "CYCLE")]
    cycles: Vec<String>,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Write the rows as CSV.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SizeArgs {
    #[command(flatten)]
    target: SizingTarget,
    /// Cycle (repeat for several; the hungriest sizes the pack).
    #[arg(long = "cycle", value_name = "CYCLE")]
    cycles: Vec<String>,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            Commands::Vehicle(a) => run_vehicle(a),
            Commands::Analyze(a) => run_analyze(a),
            Commands::Sim(a) => run_sim(a),
            Commands::Sweep(a) => run_sweep(a),
            Commands::SizeBattery(a) => run_size(a),
        }
    }
}

fn run_vehicle(a: VehicleArgs) -> anyhow::Result<()> {
    if let Some(action) = a.action {
        return action.run();
    }
    let v = a.vehicle.load()?;
    if a.json {
        return print_json(&v);
    }
    match &a.vehicle.vehicle {
        None => crate::term::print(DEFAULT_VEHICLE_TOML)?,
        Some(p) => crate::term::print(&text::vehicle_check(p, &v))?,
    }
    Ok(())
}

fn run_analyze(a: AnalyzeArgs) -> anyhow::Result<()> {
    let v = a.vehicle.load()?;
    let cycles = load_cycles(&a.cycles)?;
    let report = gear_report(&v, &cycles);
    if a.json {
        return print_json(&report);
    }
    crate::term::print(&text::gear_report(&v, &report))?;
    Ok(())
}

fn run_sim(a: SimArgs) -> anyhow::Result<()> {
    crate::output::guard(
        a.vehicle.path().into_iter().chain([Path::new(&a.cycle)]),
        a.out.iter().chain(&a.summary).map(PathBuf::as_path),
    )?;
    let mut v = a.vehicle.load()?;
    if let Some(c) = a.controller {
        v.driver.set_controller(c);
    }
    let cycle = load_cycle(&a.cycle)?;
    let opts = SimOptions {
        record_steps: a.out.is_some(),
        ..a.options
    };
    let r = simulate(&v, &cycle, &opts)?;
    // Everything is computed before any file is touched, and each file is written whole.
    if let Some(p) = &a.out {
        write_bytes(p, &drivecycle_pipeline::encode::steps_file(p, &r.steps)?)?;
    }
    if let Some(p) = &a.summary {
        write_json(p, &r.summary)?;
    }
    if a.json {
        return print_json(&r.summary);
    }
    let to_stdout = a
        .out
        .iter()
        .chain(&a.summary)
        .any(|p| crate::output::is_stdout(p));
    crate::term::print_beside(&text::summary(&r.summary, &v), to_stdout)?;
    Ok(())
}

fn run_sweep(a: SweepArgs) -> anyhow::Result<()> {
    crate::output::guard(
        a.vehicle
            .path()
            .into_iter()
            .chain(a.cycles.iter().map(Path::new)),
        a.out.as_deref(),
    )?;
    let v = a.vehicle.load()?;
    let param = a.range.param;
    let cycles = load_cycles(&a.cycles)?;
    let values = a.range.values()?;
    let rows = crate::term::counted((values.len() * cycles.len()) as u64, "sweep", |done| {
        sweep_counted(&v, param, &values, &cycles, done)
    })?;
    let name = param.name();
    if let Some(p) = &a.out {
        write_file(p, |w| Ok(drivecycle_sim::csv::write_sweep(w, name, &rows)?))?;
    }
    if a.json {
        return print_json(&SweepTable {
            param: name,
            rows: &rows,
        });
    }
    crate::term::print(&text::sweep(name, &rows))?;
    Ok(())
}

fn run_size(a: SizeArgs) -> anyhow::Result<()> {
    let v = a.vehicle.load()?;
    let cycles = load_cycles(&a.cycles)?;
    let req = SizingRequest::for_vehicle(&v, &a.target)?;
    let r = size_battery(&v, &cycles, &req)?;
    if a.json {
        return print_json(&r);
    }
    crate::term::print(&text::sizing(&req, &r))?;
    Ok(())
}
