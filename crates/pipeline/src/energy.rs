//! The vehicle's energy per km as a term of the cycle search: the forward model of
//! `crates/sim` behind the cycle crate's [`PerKm`] trait, so `crates/cycle` need not depend on
//! `crates/sim`.

use std::sync::Arc;

use drivecycle_cycle::{Cycle, ExternalTerm, PerKm};
use drivecycle_sim::{SimOptions, Vehicle};

/// The term's name in tables and JSON.
pub const EV_WH_PER_KM: &str = "ev_wh_per_km";

/// The vehicle driven over a cycle by the forward model: net battery energy (Wh) and distance
/// driven (km).
#[derive(Debug, Clone)]
pub struct VehicleEnergy {
    vehicle: Vehicle,
}

impl VehicleEnergy {
    /// The evaluator for `vehicle`.
    pub fn new(vehicle: Vehicle) -> Self {
        VehicleEnergy { vehicle }
    }
}

impl PerKm for VehicleEnergy {
    fn over(&self, cycle: &Cycle) -> Result<(f64, f64), String> {
        let s = drivecycle_sim::simulate_summary(&self.vehicle, cycle, &SimOptions::default())
            .map_err(|e| format!("the forward simulation failed: {e}"))?;
        Ok((s.energy.battery_net_kwh * 1000.0, s.distance_km))
    }
}

/// The vehicle's net battery Wh/km as a term weighing `weight` (0: reported, not scored).
pub fn energy_term(vehicle: &Vehicle, weight: f64) -> ExternalTerm {
    ExternalTerm {
        name: EV_WH_PER_KM.into(),
        unit: "Wh/km".into(),
        weight,
        eval: Arc::new(VehicleEnergy::new(vehicle.clone())),
    }
}
