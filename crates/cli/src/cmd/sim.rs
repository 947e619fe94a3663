//! `drivecycle vehicle | analyze | sim | sweep | size-battery`: the EV drivetrain on drive
//! cycles.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use drivecycle_cycle::Cycle;
use drivecycle_sim::{
    gear_report, simulate, size_battery, sweep_counted, ControllerKind, Param, SimOptions,
    SizingBasis, SizingRequest, Summary, Vehicle, DEFAULT_VEHICLE_TOML,
};

use crate::output::{print_json, write_file, write_json};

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
        match &self.vehicle {
            Some(p) => Ok(Vehicle::from_path(p)?),
            None => Ok(Vehicle::default_study()),
        }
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

#[derive(Clone, Copy, ValueEnum)]
enum Controller {
    /// Proportional (the study's driver).
    P,
    /// Proportional + integral with anti-windup.
    Pi,
}

#[derive(Args)]
pub struct SimArgs {
    /// Cycle: a bundled name or a CSV file.
    #[arg(value_name = "CYCLE")]
    cycle: String,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Gear to run in (overrides gearbox.selected_gear).
    #[arg(long)]
    gear: Option<u8>,
    /// Share of braking asked of the motor, 0–1 (overrides brakes.regen_share).
    #[arg(long, value_name = "SHARE")]
    regen_share: Option<f64>,
    /// Driver controller (overrides driver.controller; `pi` uses driver.ki_per_m, or 0.5 if 0).
    #[arg(long, value_enum)]
    controller: Option<Controller>,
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

#[derive(Clone, Copy, ValueEnum)]
enum SweepParam {
    #[value(name = "mass_kg")]
    MassKg,
    #[value(name = "rolling_coeff")]
    RollingCoeff,
    #[value(name = "drag_coeff")]
    DragCoeff,
    #[value(name = "regen_share")]
    RegenShare,
    #[value(name = "gear")]
    Gear,
    #[value(name = "aux_w")]
    AuxW,
}

impl From<SweepParam> for Param {
    fn from(p: SweepParam) -> Param {
        match p {
            SweepParam::MassKg => Param::MassKg,
            SweepParam::RollingCoeff => Param::RollingCoeff,
            SweepParam::DragCoeff => Param::DragCoeff,
            SweepParam::RegenShare => Param::RegenShare,
            SweepParam::Gear => Param::Gear,
            SweepParam::AuxW => Param::AuxW,
        }
    }
}

#[derive(Args)]
pub struct SweepArgs {
    /// The parameter to vary (mass_kg is the total mass; the curb mass takes the change).
    #[arg(long, value_enum)]
    param: SweepParam,
    /// First value.
    #[arg(long, allow_negative_numbers = true)]
    from: f64,
    /// Last value.
    #[arg(long, allow_negative_numbers = true)]
    to: f64,
    /// Number of values, evenly spaced (ends included).
    #[arg(long, default_value_t = 5)]
    steps: usize,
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

#[derive(Clone, Copy, ValueEnum)]
enum Basis {
    /// The study's method: quasi-static traction energy, no losses, whole pack usable.
    QuasiStatic,
    /// Forward model's battery energy (losses and aux included), SoC window usable.
    Forward,
}

#[derive(Args)]
pub struct SizeArgs {
    /// Range wanted, km.
    #[arg(long)]
    range_km: f64,
    /// Cycle (repeat for several; the hungriest sizes the pack).
    #[arg(long = "cycle", value_name = "CYCLE")]
    cycles: Vec<String>,
    /// Energy per km to size for instead of the cycles', Wh/km.
    #[arg(long)]
    wh_per_km: Option<f64>,
    /// Controller voltage, V (default: the vehicle's pack voltage).
    #[arg(long)]
    voltage_v: Option<f64>,
    /// Power for the peak-current check, kW (default: the motor's peak power).
    #[arg(long)]
    peak_power_kw: Option<f64>,
    /// Which energy per km sizes the pack.
    #[arg(long, value_enum, default_value = "quasi-static")]
    basis: Basis,
    #[command(flatten)]
    vehicle: VehicleOpt,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// One cycle. A trace of several segments is refused, not simulated as one drive: the time
/// between its segments is silence, and which segment (or which joining of them) a user means
/// is theirs to say.
fn load_cycle(name: &str) -> anyhow::Result<Cycle> {
    match Cycle::load(name) {
        Err(e @ drivecycle_cycle::CycleError::Segments { .. }) => Err(anyhow::Error::new(e)
            .context(format!(
                "loading cycle `{name}`: simulate one segment at a time \
                 (`drivecycle ingest --split-segments` writes each as its own file)"
            ))),
        r => r.with_context(|| format!("loading cycle `{name}`")),
    }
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
    let mut out = std::io::stdout().lock();
    match &a.vehicle.vehicle {
        None => out.write_all(DEFAULT_VEHICLE_TOML.as_bytes())?,
        Some(p) => {
            let pack = v.pack();
            writeln!(out, "{}: valid", p.display())?;
            writeln!(out, "  name            {}", v.name)?;
            writeln!(out, "  mass            {:.1} kg", v.mass_kg())?;
            writeln!(out, "  frontal area    {:.3} m²", v.frontal_area_m2())?;
            writeln!(
                out,
                "  gear            {} (overall ratio {:.4})",
                v.gearbox.selected_gear,
                v.selected_ratio()
            )?;
            writeln!(
                out,
                "  pack            {:.1} V, {:.1} A·h, {:.2} kWh, {:.1} mΩ, {:.0} A max",
                pack.voltage_v,
                pack.capacity_ah,
                pack.energy_kwh(),
                pack.resistance_ohm * 1000.0,
                pack.max_discharge_current_a
            )?;
        }
    }
    Ok(())
}

fn run_analyze(a: AnalyzeArgs) -> anyhow::Result<()> {
    let v = a.vehicle.load()?;
    let cycles: Vec<Cycle> = a
        .cycles
        .iter()
        .map(|c| load_cycle(c))
        .collect::<anyhow::Result<_>>()?;
    let report = gear_report(&v, &cycles);
    if a.json {
        return print_json(&report);
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "Vehicle: {} ({:.0} kg); motor {:.0} N·m, {:.0} kW, {:.0}–{:.0} rpm",
        v.name,
        v.mass_kg(),
        v.motor.peak_torque_nm,
        v.motor.peak_power_kw,
        v.motor.base_speed_rpm,
        v.motor.max_speed_rpm
    )?;
    writeln!(out)?;
    writeln!(out, "Speed in each gear (Table 6)")?;
    writeln!(
        out,
        "{:>4} {:>8} {:>14} {:>14}",
        "gear",
        "ratio",
        format!("@{:.0}rpm_kmh", v.motor.max_speed_rpm),
        format!("@{:.0}rpm_kmh", v.motor.base_speed_rpm)
    )?;
    for s in &report.gear_speeds {
        writeln!(
            out,
            "{:>4} {:>8.4} {:>14.3} {:>14.3}",
            s.gear, s.overall_ratio, s.speed_at_max_rpm_kmh, s.speed_at_base_rpm_kmh
        )?;
    }
    for an in &report.cycles {
        writeln!(out)?;
        writeln!(
            out,
            "{}: {:.3} km in {:.0} s; peak traction power {:.2} kW at t = {} s; \
             traction energy {:.0} Wh = {:.1} Wh/km",
            an.cycle,
            an.distance_km,
            an.duration_s,
            an.peak_power_kw,
            an.peak_power_time_s,
            an.traction_energy_wh,
            an.wh_per_km
        )?;
        writeln!(
            out,
            "{:>4} {:>8} {:>14} {:>13}  envelope",
            "gear", "ratio", "max_torque_nm", "max_motor_rpm"
        )?;
        for g in &an.gears {
            let verdict = if g.violations.is_empty() {
                "inside".to_string()
            } else {
                let parts: Vec<String> = g
                    .violations
                    .iter()
                    .map(|x| format!("{} {:.1} > {:.1}", x.limit.as_str(), x.value, x.allowed))
                    .collect();
                format!("exceeds {}", parts.join(", "))
            };
            writeln!(
                out,
                "{:>4} {:>8.4} {:>14.1} {:>13.0}  {}",
                g.gear, g.overall_ratio, g.max_torque_nm, g.max_motor_speed_rpm, verdict
            )?;
        }
    }
    writeln!(out)?;
    writeln!(out, "Recommended gear: {}", report.recommendation.reason)?;
    Ok(())
}

fn run_sim(a: SimArgs) -> anyhow::Result<()> {
    crate::output::guard(
        a.vehicle.path().into_iter().chain([Path::new(&a.cycle)]),
        a.out.iter().chain(&a.summary).map(PathBuf::as_path),
    )?;
    let mut v = a.vehicle.load()?;
    if let Some(c) = a.controller {
        v.driver.set_controller(match c {
            Controller::P => ControllerKind::P,
            Controller::Pi => ControllerKind::Pi,
        });
    }
    let cycle = load_cycle(&a.cycle)?;
    let opts = SimOptions {
        gear: a.gear,
        regen_share: a.regen_share,
        record_steps: a.out.is_some(),
    };
    let r = simulate(&v, &cycle, &opts)?;
    // Everything is computed before any file is touched, and each file is written whole.
    if let Some(p) = &a.out {
        if crate::output::wants_mcap(p) {
            write_steps_mcap(p, &r.steps)?;
        } else if crate::parquet::wants_parquet(p) {
            // The CSV's columns, values unrounded, units as field metadata.
            let bytes = crate::parquet::records_bytes(&r.steps)?;
            write_file(p, |w| Ok(w.write_all(&bytes)?))?;
        } else {
            write_steps(p, &r.steps)?;
        }
    }
    if let Some(p) = &a.summary {
        write_json(p, &r.summary)?;
    }
    if a.json {
        return print_json(&r.summary);
    }
    // With a file on stdout, the text goes to stderr so as not to mix with it.
    let to_stdout = a
        .out
        .iter()
        .chain(&a.summary)
        .any(|p| crate::output::is_stdout(p));
    if to_stdout && crate::term::level() == crate::term::Level::Quiet {
        Ok(())
    } else if to_stdout {
        print_summary_fit(&mut std::io::stderr().lock(), &r.summary, &v)
    } else {
        print_summary_fit(&mut std::io::stdout().lock(), &r.summary, &v)
    }
}

/// The steps as MCAP (see `drivecycle_pipeline::mcap::steps_bytes`).
fn write_steps_mcap(path: &Path, steps: &[drivecycle_sim::Step]) -> anyhow::Result<()> {
    let bytes = drivecycle_pipeline::mcap::steps_bytes(steps)?;
    write_file(path, |w| Ok(w.write_all(&bytes)?))
}

fn write_steps(path: &Path, steps: &[drivecycle_sim::Step]) -> anyhow::Result<()> {
    write_file(path, |w| Ok(drivecycle_sim::csv::write_steps(w, steps)?))
}

fn opt_km(x: Option<f64>) -> String {
    x.map_or("— (no SoC drop)".to_string(), |r| format!("{r:.1} km"))
}

/// [`print_summary`] within 80 columns.
fn print_summary_fit(o: &mut impl Write, s: &Summary, v: &Vehicle) -> anyhow::Result<()> {
    let mut buf = Vec::new();
    print_summary(&mut buf, s, v)?;
    o.write_all(crate::term::fit_80(&String::from_utf8_lossy(&buf)).as_bytes())?;
    Ok(())
}

fn print_summary(o: &mut impl Write, s: &Summary, v: &Vehicle) -> anyhow::Result<()> {
    let e = &s.energy;
    writeln!(
        o,
        "{} on {}, gear {}, regen {} %",
        s.vehicle,
        s.cycle,
        s.gear,
        (s.regen_share * 1e4).round() / 1e2
    )?;
    writeln!(
        o,
        "  distance           {:.3} km driven ({:.3} km asked) in {} s",
        s.distance_km, s.cycle_distance_km, s.duration_s
    )?;
    writeln!(
        o,
        "  battery energy     {:.3} kWh net at the terminals ({:.3} out, {:.3} in) = {:.1} Wh/km",
        e.battery_net_kwh, e.battery_out_kwh, e.battery_in_kwh, s.wh_per_km
    )?;
    writeln!(
        o,
        "  regenerated        {:.3} kWh = {:.1} % of the consumption without regeneration",
        e.regen_kwh, s.regen_share_of_consumption_pct
    )?;
    writeln!(
        o,
        "  where it went      traction {:.3}, motor loss {:.3}, driveline loss {:.3}, aux {:.3}, \
         battery heat {:.3} kWh",
        e.traction_kwh, e.motor_loss_kwh, e.driveline_loss_kwh, e.aux_kwh, e.battery_loss_kwh
    )?;
    writeln!(
        o,
        "  state of charge    {:.2} % → {:.2} %{}",
        s.soc_start_pct,
        s.soc_final_pct,
        s.depleted_at_s
            .map_or(String::new(), |t| format!(" (empty at t = {t} s)"))
    )?;
    writeln!(
        o,
        "  range              {} by SoC (section 3.10), {} on usable energy",
        opt_km(s.range_soc_km),
        s.range_energy_km
            .map_or("—".to_string(), |r| format!("{r:.1} km"))
    )?;
    writeln!(
        o,
        "  battery current    {:.1} A max discharge (pack limit {:.0} A{}), {:.1} A max regen; \
         lowest voltage {:.1} V",
        s.max_discharge_current_a,
        s.pack_max_discharge_current_a,
        if s.time_over_current_limit_s > 0.0 {
            format!(", exceeded for {} s", s.time_over_current_limit_s)
        } else {
            String::new()
        },
        s.max_regen_current_a,
        s.min_terminal_voltage_v
    )?;
    let over = |t: f64| {
        if t > 0.0 {
            format!(" (over for {t:.1} s)")
        } else {
            String::new()
        }
    };
    let kw = |x: Option<f64>| x.map_or("none".to_string(), |k| format!("{k:.1} kW"));
    writeln!(
        o,
        "  limits             {}: charge current {:.1} A of {:.0} A{}; battery power {:.2} kW out \
         (limit {}){}, {:.2} kW in (limit {}){}; motor speed {:.0} of {:.0} rpm{}",
        if s.limits_enforced {
            "enforced"
        } else {
            "reported only"
        },
        s.max_regen_current_a,
        s.pack_max_charge_current_a,
        over(s.time_over_charge_current_limit_s),
        s.peak_battery_power_kw,
        kw(s.battery_discharge_power_limit_kw),
        over(s.time_over_discharge_power_limit_s),
        s.peak_battery_charge_power_kw,
        kw(s.battery_charge_power_limit_kw),
        over(s.time_over_charge_power_limit_s),
        s.max_motor_speed_rpm,
        s.motor_max_speed_rpm,
        over(s.time_over_motor_speed_limit_s)
    )?;
    writeln!(
        o,
        "  motor              peak {:.2} kW, regen {:.2} kW; torque {:.1} to {:.1} N·m; \
         loss {:.2}–{:.2} kW",
        s.peak_motor_power_kw,
        s.peak_regen_power_kw,
        s.min_torque_nm,
        s.max_torque_nm,
        s.min_motor_loss_kw,
        s.max_motor_loss_kw
    )?;
    writeln!(
        o,
        "  at a limit         torque {} s, regen {} s, battery {} s, motor speed {} s, \
         adhesion {} s",
        s.time_at_torque_limit_s,
        s.time_at_regen_limit_s,
        s.time_battery_limited_s,
        s.time_at_motor_speed_limit_s,
        s.time_at_adhesion_limit_s
    )?;
    if v.battery.thermal.is_some() {
        writeln!(
            o,
            "  cell temperature   {:.1} °C at the end, {:.1} °C highest",
            s.final_cell_temperature_c, s.max_cell_temperature_c
        )?;
    }
    if s.gear_shifts > 0 {
        writeln!(o, "  gearbox            {} gear changes", s.gear_shifts)?;
    }
    writeln!(
        o,
        "  cycle following    max error {:.2} km/h, RMS {:.2} km/h, {} s outside ±2 km/h",
        s.max_speed_error_kmh, s.rms_speed_error_kmh, s.time_outside_2kmh_s
    )?;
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
    let param = Param::from(a.param);
    let cycles: Vec<Cycle> = a
        .cycles
        .iter()
        .map(|c| load_cycle(c))
        .collect::<anyhow::Result<_>>()?;
    let values = param.values(a.from, a.to, a.steps)?;
    let rows = crate::term::counted((values.len() * cycles.len()) as u64, "sweep", |done| {
        sweep_counted(&v, param, &values, &cycles, done)
    })?;
    let name = param.name();
    if let Some(p) = &a.out {
        write_file(p, |w| Ok(drivecycle_sim::csv::write_sweep(w, name, &rows)?))?;
    }
    if a.json {
        #[derive(serde::Serialize)]
        struct Out<'a> {
            param: &'a str,
            rows: &'a [drivecycle_sim::SweepRow],
        }
        return print_json(&Out {
            param: name,
            rows: &rows,
        });
    }
    print_sweep(&mut std::io::stdout().lock(), name, &rows)?;
    Ok(())
}

/// The sweep as two tables that fit 80 columns: the forward model's results, then the
/// quasi-static demand (the study's section 4.3), each row keyed by value and cycle.
fn print_sweep(
    o: &mut impl Write,
    name: &str,
    rows: &[drivecycle_sim::SweepRow],
) -> std::io::Result<()> {
    let pw = name.len().max(8);
    let cw = rows.iter().map(|r| r.cycle.len()).max().unwrap_or(0).max(5);
    let value = |r: &drivecycle_sim::SweepRow| format!("{}", (r.value * 1e6).round() / 1e6);
    writeln!(o, "Forward model:")?;
    writeln!(
        o,
        "{name:>pw$} {:<cw$} {:>9} {:>7} {:>6} {:>11} {:>8} {:>7}",
        "cycle", "torque_nm", "peak_kw", "wh_km", "soc_end_pct", "range_km", "i_max_a"
    )?;
    for r in rows {
        writeln!(
            o,
            "{:>pw$} {:<cw$} {:>9.1} {:>7.2} {:>6.1} {:>11.2} {:>8} {:>7.1}",
            value(r),
            r.cycle,
            r.max_torque_nm,
            r.peak_motor_power_kw,
            r.wh_per_km,
            r.soc_final_pct,
            r.range_soc_km.map_or("—".into(), |x| format!("{x:.1}")),
            r.max_discharge_current_a
        )?;
    }
    writeln!(
        o,
        "Quasi-static demand in the selected gear (study section 4.3):"
    )?;
    writeln!(
        o,
        "{name:>pw$} {:<cw$} {:>9} {:>7} {:>6}",
        "cycle", "torque_nm", "peak_kw", "wh_km"
    )?;
    for r in rows {
        writeln!(
            o,
            "{:>pw$} {:<cw$} {:>9.1} {:>7.2} {:>6.1}",
            value(r),
            r.cycle,
            r.qs_max_torque_nm,
            r.qs_peak_power_kw,
            r.qs_wh_per_km
        )?;
    }
    Ok(())
}

fn run_size(a: SizeArgs) -> anyhow::Result<()> {
    let v = a.vehicle.load()?;
    let cycles: Vec<Cycle> = a
        .cycles
        .iter()
        .map(|c| load_cycle(c))
        .collect::<anyhow::Result<_>>()?;
    let req = SizingRequest::for_vehicle(
        &v,
        a.range_km,
        a.voltage_v,
        a.peak_power_kw,
        match a.basis {
            Basis::QuasiStatic => SizingBasis::QuasiStatic,
            Basis::Forward => SizingBasis::Forward,
        },
        a.wh_per_km,
    )?;
    let cell = req.cell;
    let r = size_battery(&v, &cycles, &req)?;
    if a.json {
        return print_json(&r);
    }
    // Written whole, then wrapped within 80 columns.
    let mut o: Vec<u8> = Vec::new();
    writeln!(
        o,
        "Energy per km (quasi-static at the wheels | forward model at the battery):"
    )?;
    for c in &r.cycles {
        writeln!(
            o,
            "  {:<12} {:>7.1} Wh/km | {:>7.1} Wh/km",
            c.cycle, c.quasi_static_wh_per_km, c.forward_wh_per_km
        )?;
    }
    let basis = match req.basis {
        SizingBasis::QuasiStatic => "quasi-static, the study's method",
        SizingBasis::Forward => "forward model, within the SoC window",
    };
    writeln!(
        o,
        "Sizing for {} km at {:.1} Wh/km ({}{}): {:.3} kWh needed",
        req.range_km,
        r.design_wh_per_km,
        basis,
        r.design_cycle
            .as_ref()
            .map_or(String::new(), |c| format!(", from {c}")),
        r.energy_needed_kwh
    )?;
    writeln!(
        o,
        "Cells: {:.2} V {:.0} A·h, {:.0} A max, {:.2} kg",
        cell.voltage_v, cell.capacity_ah, cell.max_discharge_current_a, cell.mass_kg
    )?;
    writeln!(
        o,
        "  series           {} for {:.0} V → {:.1} V",
        r.series, req.controller_voltage_v, r.pack_voltage_v
    )?;
    writeln!(
        o,
        "  parallel         {} for the energy, {} for the current → {}",
        r.parallel_for_energy, r.parallel_for_current, r.parallel
    )?;
    writeln!(
        o,
        "  pack             {}S{}P = {} cells, {:.1} A·h, {:.2} kWh, {:.1} kg of cells",
        r.series, r.parallel, r.cells, r.pack_capacity_ah, r.pack_energy_kwh, r.cell_mass_kg
    )?;
    writeln!(
        o,
        "  peak current     {:.0} kW / {:.0} V = {:.1} A against {:.0} A: {}",
        req.peak_power_kw,
        req.controller_voltage_v,
        r.peak_current_a,
        r.pack_max_current_a,
        if r.current_ok { "ok" } else { "TOO HIGH" }
    )?;
    if let Some(range) = r.sized_range_km {
        writeln!(
            o,
            "  forward check    {:.1} km range by SoC, {:.1} A max battery current at {:.0} kg{}",
            range,
            r.sized_max_current_a,
            r.sized_vehicle_mass_kg,
            r.design_cycle
                .as_ref()
                .or(r.cycles.first().map(|c| &c.cycle))
                .map_or(String::new(), |c| format!(" on {c}"))
        )?;
    }
    std::io::stdout()
        .lock()
        .write_all(crate::term::fit_80(&String::from_utf8_lossy(&o)).as_bytes())?;
    Ok(())
}
