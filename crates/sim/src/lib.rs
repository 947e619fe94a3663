//! EV drivetrain simulation on a drive cycle: the vehicle file, the quasi-static analysis of the
//! study's Tables 6–10, the forward model of its section 3.9, sweeps and battery sizing.
//!
//! ```
//! use drivecycle_sim::{analyze, simulate, SimOptions, Vehicle};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let v = Vehicle::default_study();
//! let hwfet = drivecycle_cycle::Cycle::load("hwfet")?;
//! let a = analyze(&v, &hwfet);
//! assert!((a.peak_power_kw - 28.5).abs() < 0.285); // the study's 28.5 kW, within 1 %
//! let run = simulate(&v, &hwfet, &SimOptions::default())?;
//! assert!(run.summary.soc_final_pct < 95.0);
//! # Ok(())
//! # }
//! ```
#![forbid(unsafe_code)]

mod analysis;
pub mod components;
pub mod csv;
mod error;
pub mod fastsim;
mod forward;
pub mod motor_map;
mod sizing;
mod sweep;
pub mod table;
pub mod text;
mod vehicle;

pub use analysis::{
    analyze, gear_report, gear_speeds, recommend_gear, traction_force_n, Analysis, Decider,
    GearChoice, GearDemand, GearReport, GearSpeeds, Limit, Violation,
};
pub use error::SimError;
pub use forward::{simulate, simulate_summary, EnergyFlows, SimOptions, SimResult, Step, Summary};
pub use sizing::{size_battery, CellSpec, SizingBasis, SizingRequest, SizingResult, SizingTarget};
pub use sweep::{sweep, sweep_counted, Param, SweepRange, SweepRow, SweepTable};
pub use vehicle::{
    air_density_kg_m3, AirDensity, Ambient, Aux, Axles, Battery, Body, Brakes, Cells,
    ControllerKind, Driveline, DrivenAxle, Driver, Gearbox, LimitMode, Limits, Mass, Motor, Ocv,
    OcvCurve, Pack, PackSpec, ResistanceTable, Road, ShiftStrategy, Solver, Thermal, Vehicle,
    Wheel, DEFAULT_VEHICLE_TOML, GRAVITY_MPS2, LIFEPO4_OCV_V, RADPS_PER_RPM,
};
