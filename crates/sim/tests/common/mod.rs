//! Fixtures shared by the sim tests and the bench (`#[path]`-included there).

use drivecycle_sim::{
    AirDensity, Axles, DrivenAxle, Ocv, OcvCurve, ResistanceTable, ShiftStrategy, Thermal, Vehicle,
};

/// Puts the LiFePO4 open-circuit voltage curve and a 3 × 3 pack resistance table (Ω over SoC
/// 0/50/100 % × 0/25/45 °C: highest when cold and empty) on `v`. The hand calculations in
/// `models.rs` read their values from this table.
pub fn lfp_tables(v: &mut Vehicle) {
    v.battery.ocv = Some(Ocv {
        curve: Some(OcvCurve::Lifepo4),
        soc_pct: None,
        voltage_v: None,
    });
    v.battery.resistance = Some(ResistanceTable {
        soc_pct: vec![0.0, 50.0, 100.0],
        temperature_c: vec![0.0, 25.0, 45.0],
        resistance_ohm: vec![
            vec![0.0015, 0.0012, 0.0013],
            vec![0.0008, 0.0006, 0.0007],
            vec![0.0006, 0.00045, 0.0005],
        ],
    });
}

/// Every optional model of the vehicle file on `v` (values an engineer would guess for the
/// study's pickup; none is the study's): [`lfp_tables`], a lumped thermal model (1100 J/(kg·K),
/// 0.05 K/W, starting at the ambient), wheel and rotor inertia, gears shifted at 1500 and 4500 rpm,
/// rear-axle adhesion, barometric air at 1400 m and 30 °C, and an HVAC table (1333 W at 30 °C).
// Each test binary that includes this module uses a part of it (models.rs only the tables).
#[allow(dead_code)]
pub fn every_optional_model(v: &mut Vehicle) {
    lfp_tables(v);
    v.battery.thermal = Some(Thermal {
        heat_capacity_j_per_k: None,
        specific_heat_j_per_kg_k: Some(1100.0),
        thermal_resistance_k_per_w: 0.05,
        start_temperature_c: None,
    });
    v.driveline.wheel_inertia_kg_m2 = 4.0;
    v.driveline.motor_inertia_kg_m2 = 0.05;
    v.gearbox.shift = ShiftStrategy::Speed;
    v.gearbox.upshift_rpm = Some(4500.0);
    v.gearbox.downshift_rpm = Some(1500.0);
    v.axles = Some(Axles {
        driven: DrivenAxle::Rear,
        wheelbase_m: 2.65,
        cg_to_front_axle_m: 1.14,
        cg_height_m: 0.6,
    });
    v.ambient.temperature_c = 30.0;
    v.ambient.altitude_m = 1400.0;
    v.ambient.air_density = AirDensity::Barometric;
    v.aux.hvac_temperature_c = Some(vec![-10.0, 20.0, 35.0]);
    v.aux.hvac_power_w = Some(vec![3000.0, 0.0, 2000.0]);
}
