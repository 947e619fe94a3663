//! The optional models of the vehicle file (docs/vehicle.md), each against a hand calculation
//! written beside it, and the vehicle file's checks of their keys.

mod common;

use drivecycle_cycle::Cycle;
use drivecycle_sim::{
    air_density_kg_m3, simulate, simulate_summary, AirDensity, Axles, DrivenAxle, LimitMode,
    ShiftStrategy, SimOptions, Thermal, Vehicle, DEFAULT_VEHICLE_TOML,
};

/// The study's Frontier as a new vehicle file gets it (limits enforced, 0.1 s steps, no
/// constant loss at standstill).
fn fresh() -> Vehicle {
    let mut v = Vehicle::default_study();
    v.limits.mode = LimitMode::Enforce;
    v.solver.max_step_s = 0.1;
    v.motor.constant_loss_at_standstill = false;
    v
}

/// Standing still for `seconds`, one sample a second.
fn standing(seconds: usize) -> Cycle {
    Cycle::new(
        "standing",
        (0..=seconds).map(|i| i as f64).collect(),
        vec![0.0; seconds + 1],
    )
    .unwrap()
}

fn steps(v: &Vehicle, c: &Cycle) -> Vec<drivecycle_sim::Step> {
    let opts = SimOptions {
        record_steps: true,
        ..SimOptions::default()
    };
    simulate(v, c, &opts).unwrap().steps
}

#[test]
fn the_study_vehicle_has_none_of_the_optional_models() {
    let v = Vehicle::default_study();
    assert!(v.battery.ocv.is_none() && v.battery.resistance.is_none());
    assert!(v.battery.thermal.is_none() && v.axles.is_none());
    assert!(v.motor.efficiency_map_csv.is_none());
    assert_eq!(v.gearbox.shift, ShiftStrategy::Fixed);
    assert_eq!(v.ambient.air_density, AirDensity::Fixed);
    assert_eq!(v.driveline.wheel_inertia_kg_m2, 0.0);
    assert_eq!(v.driveline.motor_inertia_kg_m2, 0.0);
    assert_eq!(v.aux_power_w(), 600.0);
}

/// The LiFePO4 voltage and resistance tables at 52.5 %, standing with 9600 W of auxiliary load.
fn lfp_drawing_9600_w() -> Vehicle {
    let mut v = fresh();
    v.aux.power_w = 9600.0;
    v.battery.soc_start_pct = 52.5;
    common::lfp_tables(&mut v);
    v
}

#[test]
fn voltage_and_resistance_follow_their_tables() {
    let mut v = lfp_drawing_9600_w();
    let s = steps(&v, &standing(1));
    // 52.5 % lies halfway between the curve's 50 % (3.265 V) and 55 % (3.268 V): 3.2665 V a
    // cell, 97.995 V for 30 in series. At 25 °C (the ambient default) the resistance is
    // 0.6 mΩ + (0.7 − 0.6) mΩ × 2.5/50 = 0.605 mΩ a cell, × 30 / 2 = 9.075 mΩ for the pack.
    // 9600 W: I = (97.995 − √(97.995² − 4 × 0.009075 × 9600)) / (2 × 0.009075) = 98.8694 A,
    // terminal 97.995 − 0.009075 × 98.8694 = 97.0978 V.
    assert!((s[1].open_circuit_voltage_v - 97.995).abs() < 1e-9);
    assert!(
        (s[1].current_a - 98.869_43).abs() < 1e-4,
        "{}",
        s[1].current_a
    );
    assert!((s[1].terminal_voltage_v - 97.097_76).abs() < 1e-4);
    // The same table in °C rows: at 0 °C the 0.0012 Ω row applies (5 °C below the axis holds).
    v.ambient.temperature_c = -5.0;
    let s = steps(&v, &standing(1));
    // R = (1.2 + 0.1 × 2.5/50) mΩ × 15 = 18.075 mΩ: I = 99.9 A or so, and V = V_OC − R·I.
    let i = s[1].current_a;
    assert!((s[1].terminal_voltage_v - (97.995 - 0.018_075 * i)).abs() < 1e-9);
    assert!((97.995 - 0.018_075 * i) * i - 9600.0 < 1e-6);
}

#[test]
fn either_table_alone_is_read() {
    // The voltage curve without a resistance table: 97.995 V at 52.5 % as above, with the
    // pack's own 9 mΩ (9600 W: I = (97.995 − √(97.995² − 4 × 0.009 × 9600)) / 0.018 =
    // 98.8606 A). The resistance table without a curve: 96 V behind 9.075 mΩ.
    let mut v = lfp_drawing_9600_w();
    let resistance = v.battery.resistance.take();
    let s = steps(&v, &standing(1));
    assert!((s[1].open_circuit_voltage_v - 97.995).abs() < 1e-9);
    let i = (97.995 - (97.995f64 * 97.995 - 4.0 * 0.009 * 9600.0).sqrt()) / 0.018;
    assert!(
        (s[1].current_a - i).abs() < 1e-6,
        "{} against {i}",
        s[1].current_a
    );
    v.battery.ocv = None;
    v.battery.resistance = resistance;
    let s = steps(&v, &standing(1));
    assert_eq!(s[1].open_circuit_voltage_v, 96.0);
    let i = (96.0 - (96.0f64 * 96.0 - 4.0 * 0.009_075 * 9600.0).sqrt()) / (2.0 * 0.009_075);
    assert!(
        (s[1].current_a - i).abs() < 1e-6,
        "{} against {i}",
        s[1].current_a
    );
}

#[test]
fn the_cells_heat_as_the_lumped_model_says() {
    let mut v = fresh();
    v.aux.power_w = 9600.0;
    v.battery.thermal = Some(Thermal {
        heat_capacity_j_per_k: Some(20_000.0),
        specific_heat_j_per_kg_k: None,
        thermal_resistance_k_per_w: 0.1,
        start_temperature_c: None,
    });
    let r = simulate_summary(&v, &standing(600), &SimOptions::default()).unwrap();
    // Constant 9600 W from 96 V behind 9 mΩ: I = (96 − √(96² − 4 × 0.009 × 9600)) / 0.018
    // = 100.9555 A, heat 0.009 × I² = 91.7281 W. From the ambient 25 °C with τ = 0.1 × 20000
    // = 2000 s: T(600 s) = 25 + 91.7281 × 0.1 × (1 − e^(−0.3)) = 27.37743 °C.
    assert!(
        (r.final_cell_temperature_c - 27.377_426).abs() < 1e-5,
        "{}",
        r.final_cell_temperature_c
    );
    assert!((r.max_cell_temperature_c - r.final_cell_temperature_c).abs() < 1e-12);
    // Specific heat instead: 1100 J/(kg·K) × 60 cells × 2.3 kg = 151 800 J/K.
    v.battery.thermal = Some(Thermal {
        heat_capacity_j_per_k: None,
        specific_heat_j_per_kg_k: Some(1100.0),
        thermal_resistance_k_per_w: 0.1,
        start_temperature_c: Some(10.0),
    });
    assert_eq!(v.pack_heat_capacity_j_per_k(), Some(151_800.0));
    let r = simulate_summary(&v, &standing(600), &SimOptions::default()).unwrap();
    // From 10 °C: settles at 25 + 9.17281 = 34.17281 °C with τ = 15180 s:
    // T(600) = 34.17281 + (10 − 34.17281) × e^(−600/15180) = 10.93681 °C.
    let want = 34.172_812 + (10.0 - 34.172_812) * (-600.0_f64 / 15_180.0).exp();
    assert!((want - 10.936_81).abs() < 1e-5);
    assert!((r.final_cell_temperature_c - want).abs() < 1e-5);
}

#[test]
fn wheel_and_rotor_inertia_add_to_the_mass_being_accelerated() {
    let mut v = fresh();
    v.driveline.wheel_inertia_kg_m2 = 4.0;
    v.driveline.motor_inertia_kg_m2 = 0.05;
    // 0 → 10 m/s in 10 s, then 2 s at 10 m/s.
    let t: Vec<f64> = (0..=12).map(f64::from).collect();
    let s: Vec<f64> = t.iter().map(|&x| x.min(10.0)).collect();
    let c = Cycle::new("ramp", t, s).unwrap();
    let run = simulate(
        &v,
        &c,
        &SimOptions {
            record_steps: true,
            ..SimOptions::default()
        },
    )
    .unwrap();
    // 2nd gear: G = 1.9 × 3.55 = 6.745, r = 0.34 m. m_eff = 1450 + 4 / 0.34² + 0.05 × 6.745²
    // / 0.34² = 1450 + 34.6021 + 19.6778 = 1504.2799 kg.
    let v_end = run.steps[12].speed_kmh / 3.6;
    let ke_j = run.summary.energy.kinetic_change_kwh * 3.6e6;
    let want = 0.5 * 1504.27986 * v_end * v_end;
    assert!((ke_j - want).abs() < 1e-6 * want, "{ke_j} vs {want}");
}

#[test]
fn air_density_follows_the_standard_atmosphere() {
    // ISA (ISO 2533) densities at its own temperatures: 1.2250 kg/m³ at 0 m and 15 °C,
    // 1.1117 at 1000 m and 8.5 °C, 1.0066 at 2000 m and 2 °C, 0.7364 at 5000 m and −17.5 °C.
    for (h, t, rho) in [
        (0.0, 15.0, 1.2250),
        (1000.0, 8.5, 1.1117),
        (2000.0, 2.0, 1.0066),
        (5000.0, -17.5, 0.7364),
    ] {
        let got = air_density_kg_m3(h, t);
        assert!((got - rho).abs() < 5e-4, "{h} m: {got}");
    }
    // The aero energy of a run scales with it: at 1400 m and 30 °C, ρ = 0.98365 kg/m³
    // (p = 85 598 Pa), 0.81563 of the study's 1.206. The trajectory barely changes.
    let mut v = fresh();
    let base = simulate_summary(&v, &Cycle::load("hwfet").unwrap(), &SimOptions::default())
        .unwrap()
        .energy
        .aero_kwh;
    v.ambient.air_density = AirDensity::Barometric;
    v.ambient.altitude_m = 1400.0;
    v.ambient.temperature_c = 30.0;
    let high = simulate_summary(&v, &Cycle::load("hwfet").unwrap(), &SimOptions::default())
        .unwrap()
        .energy
        .aero_kwh;
    let ratio = high / base;
    assert!((ratio - 0.983_652 / 1.206).abs() < 2e-3, "{ratio}");
    // The trace's own altitude, 1400 m at every sample, in place of the file's: the same
    // density, so the same aero energy (the adaptive sub-steps too are chosen from the demand
    // at the trace's altitude).
    v.ambient.altitude_m = 0.0;
    let mut hwfet = Cycle::load("hwfet").unwrap();
    hwfet.altitude_m = Some(vec![1400.0; hwfet.time_s.len()]);
    let traced = simulate_summary(&v, &hwfet, &SimOptions::default())
        .unwrap()
        .energy
        .aero_kwh;
    assert!((traced - high).abs() < 1e-12 * high, "{traced} vs {high}");
}

#[test]
fn the_hvac_load_follows_the_ambient_temperature() {
    let mut v = fresh();
    v.aux.hvac_temperature_c = Some(vec![-10.0, 20.0, 35.0]);
    v.aux.hvac_power_w = Some(vec![3000.0, 0.0, 2000.0]);
    v.ambient.temperature_c = 30.0;
    // 600 W + 2000 W × (30 − 20)/(35 − 20) = 1933.33 W; over UDDS's 1369 s, 0.735204 kWh.
    assert!((v.aux_power_w() - 1933.333333).abs() < 1e-6);
    let r = simulate_summary(&v, &Cycle::load("udds").unwrap(), &SimOptions::default()).unwrap();
    assert!(
        (r.energy.aux_kwh - 0.735_203_7).abs() < 1e-6,
        "{}",
        r.energy.aux_kwh
    );
    // Below the table: held at its first point, 600 + 3000 W.
    v.ambient.temperature_c = -20.0;
    assert_eq!(v.aux_power_w(), 3600.0);
}

/// A rear-driven pickup's axles: 2.65 m wheelbase, the centre of gravity 1.14 m behind the
/// front axle and 0.6 m up.
fn pickup_rear_axle() -> Axles {
    Axles {
        driven: DrivenAxle::Rear,
        wheelbase_m: 2.65,
        cg_to_front_axle_m: 1.14,
        cg_height_m: 0.6,
    }
}

#[test]
fn rear_axle_adhesion_caps_traction() {
    let mut v = fresh();
    v.road.adhesion_coefficient = 0.3;
    v.axles = Some(pickup_rear_axle());
    let us06 = Cycle::load("us06").unwrap();
    let r = simulate_summary(&v, &us06, &SimOptions::default()).unwrap();
    // W = 1450 × 9.80665 = 14219.64 N, static rear share a/L = 1.14/2.65, rolling 0.015·W =
    // 213.29 N, h/L = 0.6/2.65. F_max = μ(W·a/L − F_roll·h/L)/(1 − μ·h/L) = 0.3 × (6117.20
    // − 48.29)/0.932075 = 1953.330 N; at the motor in 2nd gear, ÷ (0.95 × 6.745 / 0.34) =
    // 103.6451 N·m (the motor alone would give 200).
    assert!(
        (r.max_torque_nm - 103.645_14).abs() < 1e-4,
        "{}",
        r.max_torque_nm
    );
    assert!(r.time_at_adhesion_limit_s > 0.0);
    // With 10 N·m of driveline drag at the motor (10 × 6.745 / 0.34 = 198.38 N at the wheels)
    // the tyres' force is capped the same, so the motor gives the drag on top:
    // (1953.330 + 198.382) / (0.95 × 6.745 / 0.34) = 103.6451 + 10/0.95 = 114.1714 N·m.
    let mut dragged = v.clone();
    dragged.driveline.loss_torque_nm = 10.0;
    let r = simulate_summary(&dragged, &us06, &SimOptions::default()).unwrap();
    assert!(
        (r.max_torque_nm - 114.171_45).abs() < 1e-4,
        "{}",
        r.max_torque_nm
    );
    // Front drive: μ(W·b/L + F_roll·h/L)/(1 + μ·h/L) = 2289.714 N, 121.4939 N·m; all wheels:
    // μ·W = 4265.89 N, above the motor's 200 N·m (3769 N), so no cap.
    if let Some(ax) = v.axles.as_mut() {
        ax.driven = DrivenAxle::Front;
    }
    let r = simulate_summary(&v, &us06, &SimOptions::default()).unwrap();
    assert!(
        (r.max_torque_nm - 121.493_94).abs() < 1e-4,
        "{}",
        r.max_torque_nm
    );
    if let Some(ax) = v.axles.as_mut() {
        ax.driven = DrivenAxle::All;
    }
    let r = simulate_summary(&v, &us06, &SimOptions::default()).unwrap();
    assert!(
        (r.max_torque_nm - 200.0).abs() < 1e-9,
        "{}",
        r.max_torque_nm
    );
    assert_eq!(r.time_at_adhesion_limit_s, 0.0);
}

#[test]
fn on_a_grade_the_axle_carries_the_weight_s_normal_share() {
    let mut v = fresh();
    v.road.adhesion_coefficient = 0.3;
    v.road.grade_pct = 10.0;
    v.axles = Some(pickup_rear_axle());
    let r = simulate_summary(&v, &Cycle::load("us06").unwrap(), &SimOptions::default()).unwrap();
    // As on the level (rear_axle_adhesion_caps_traction) with W·cos θ = 14219.64/√1.01 =
    // 14149.07 N and rolling 0.015 of it, 212.24 N: F_max = 0.3 × (6086.77 − 48.05)/0.932075
    // = 1943.636 N, 103.1308 N·m at the motor.
    assert!(
        (r.max_torque_nm - 103.130_77).abs() < 1e-4,
        "{}",
        r.max_torque_nm
    );
    assert!(r.time_at_adhesion_limit_s > 0.0);
}

#[test]
fn regeneration_on_the_rear_axle_is_capped_by_its_load_under_braking() {
    // Braking unloads the rear axle: with φ = 0.3 and all braking asked of the motor, the
    // regenerative force is at most μ(W·a/L − (B + F_roll)·h/L), so the friction brakes take
    // part even though the motor could take more. The run brakes the same either way.
    let mut v = fresh();
    v.road.adhesion_coefficient = 0.3;
    v.brakes.regen_cutoff_speed_mps = 0.0;
    let us06 = Cycle::load("us06").unwrap();
    let opts = SimOptions {
        regen_share: Some(1.0),
        ..SimOptions::default()
    };
    let free = simulate_summary(&v, &us06, &opts).unwrap();
    v.axles = Some(pickup_rear_axle());
    let held = simulate_summary(&v, &us06, &opts).unwrap();
    assert!(held.time_at_adhesion_limit_s > 0.0);
    assert!(held.energy.friction_brake_kwh > free.energy.friction_brake_kwh + 0.01);
    assert!(held.energy.regen_kwh < free.energy.regen_kwh);
    // With the whole demand B asked of the motor, regeneration is min(B, μ(W·a/L − (B +
    // F_roll)·h/L)), largest where the two meet: B = μ(W·a/L − F_roll·h/L)/(1 + μ·h/L) = 0.3 ×
    // 6068.91 / 1.067925 = 1704.850 N, i.e. T = −1704.850 × 0.95 × 0.34 / 6.745 = −81.6407 N·m.
    // Braking alone (30 m/s to rest at 3 m/s², so traction never nears its cap): the time at
    // the adhesion limit is braking time, and the regenerative torque stops at the same cap.
    let n = 11;
    let stop = Cycle::new(
        "stop",
        (0..n).map(f64::from).collect(),
        (0..n).map(|i| 30.0 - 3.0 * f64::from(i)).collect(),
    )
    .unwrap();
    let braking = simulate_summary(&v, &stop, &opts).unwrap();
    assert!(braking.max_torque_nm <= 0.0, "{}", braking.max_torque_nm);
    assert!(
        braking.time_at_adhesion_limit_s >= 5.0,
        "{}",
        braking.time_at_adhesion_limit_s
    );
    assert!(
        braking.min_torque_nm >= -81.641,
        "{}",
        braking.min_torque_nm
    );
    assert!(held.min_torque_nm >= -81.641, "{}", held.min_torque_nm);
    assert!(held.min_torque_nm < -81.0, "{}", held.min_torque_nm);
    assert!(free.min_torque_nm < -100.0, "{}", free.min_torque_nm);
}

#[test]
fn gears_shift_at_their_motor_speeds() {
    let mut v = fresh();
    v.gearbox.shift = ShiftStrategy::Speed;
    v.gearbox.upshift_rpm = Some(4500.0);
    v.gearbox.downshift_rpm = Some(1500.0);
    let us06 = Cycle::load("us06").unwrap();
    let s = steps(&v, &us06);
    let r = simulate_summary(&v, &us06, &SimOptions::default()).unwrap();
    // In 2nd gear alone US06 takes the motor to its 6000 rpm (issue 12); shifting keeps it
    // below the upshift speed plus one 0.1 s step.
    assert!(r.gear_shifts >= 10, "{}", r.gear_shifts);
    assert!(r.max_motor_speed_rpm < 4700.0, "{}", r.max_motor_speed_rpm);
    let ratios = [3.32, 1.9, 1.31, 1.0, 0.84];
    let mut gears = std::collections::BTreeSet::new();
    for st in &s {
        // rpm = v × G / r × 30/π, with G the recorded gear's ratio × 3.55.
        let g = usize::from(st.gear);
        gears.insert(g);
        let rpm = st.speed_kmh / 3.6 * ratios[g - 1] * 3.55 / 0.34 * 30.0 / std::f64::consts::PI;
        assert!((rpm - st.motor_speed_rpm).abs() < 1e-6, "{st:?}");
        if g < 5 {
            assert!(st.motor_speed_rpm < 4500.0 + 200.0, "{st:?}");
        }
    }
    assert!(gears.len() >= 4, "{gears:?}");
    // `--gear` fixes the gear whatever the strategy.
    let fixed = simulate_summary(
        &v,
        &us06,
        &SimOptions {
            gear: Some(2),
            ..SimOptions::default()
        },
    )
    .unwrap();
    assert_eq!(fixed.gear_shifts, 0);
}

fn with(edit: impl Fn(&str) -> String) -> Result<Vehicle, drivecycle_sim::SimError> {
    Vehicle::from_toml_str(&edit(DEFAULT_VEHICLE_TOML), "edited.toml")
}

fn message(text: &str) -> String {
    with(|t| format!("{t}\n{text}")).unwrap_err().to_string()
}

#[test]
fn bad_optional_tables_name_their_key() {
    let m = message("[battery.ocv]\nsoc_pct = [0.0, 50.0]\nvoltage_v = [3.0]\n");
    assert!(
        m.contains("battery.ocv.voltage_v") && m.contains("2 values"),
        "{m}"
    );
    let m = message("[battery.ocv]\nsoc_pct = [50.0, 10.0]\nvoltage_v = [3.0, 3.1]\n");
    assert!(
        m.contains("battery.ocv.soc_pct") && m.contains("increasing"),
        "{m}"
    );
    let m = message("[battery.ocv]\ncurve = \"nmc\"\n");
    assert!(m.contains("nmc"), "{m}");
    let m = message(
        "[battery.resistance]\nsoc_pct = [0.0, 100.0]\ntemperature_c = [0.0, 25.0]\n\
         resistance_ohm = [[0.001, 0.001], [0.001, -0.001]]\n",
    );
    assert!(m.contains("battery.resistance.resistance_ohm[1][1]"), "{m}");
    let m = message("[battery.thermal]\nthermal_resistance_k_per_w = 0.1\n");
    assert!(m.contains("heat_capacity_j_per_k"), "{m}");
    let m = message("[axles]\ndriven = \"rear\"\nwheelbase_m = 2.65\ncg_to_front_axle_m = 3.0\ncg_height_m = 0.6\n");
    assert!(m.contains("axles.cg_to_front_axle_m"), "{m}");
    let m = message("[ambient]\ntemperature_c = 99.0\n");
    assert!(m.contains("ambient.temperature_c"), "{m}");
    let e = with(|t| t.replace("power_w = 600.0", "power_w = 600.0\nhvac_power_w = [1.0]"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("hvac_temperature_c"), "{e}");
    // Shift speeds so close that an upshift from 1st (ratio 3.32 → 1.9) lands below the
    // downshift speed: 3000 × 1.9/3.32 = 1717 rpm < 2000 rpm.
    let e = with(|t| {
        t.replace(
            "selected_gear = 2",
            "selected_gear = 2\nshift = \"speed\"\nupshift_rpm = 3000.0\ndownshift_rpm = 2000.0",
        )
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("gearbox.ratios[1]"), "{e}");
    let e = with(|t| {
        t.replace(
            "selected_gear = 2",
            "selected_gear = 2\nupshift_rpm = 3000.0",
        )
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("shift = \"speed\""), "{e}");
}

#[test]
fn a_motor_map_file_is_found_beside_the_vehicle_file_and_its_errors_name_file_and_line() {
    let dir = std::env::temp_dir().join(format!("drivecycle-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let vehicle = dir.join("truck.toml");
    let text = DEFAULT_VEHICLE_TOML.replace(
        "regen_torque_fraction = 0.75",
        "regen_torque_fraction = 0.75\nefficiency_map_csv = \"motor.csv\"",
    );
    std::fs::write(&vehicle, &text).unwrap();
    let e = Vehicle::from_path(&vehicle).unwrap_err().to_string();
    assert!(e.contains("motor.csv"), "{e}");
    std::fs::write(
        dir.join("motor.csv"),
        "speed_rpm,torque_nm,efficiency_pct\n0,0,80\n6000,0,80\n0,200,90\n6000,200,nine\n",
    )
    .unwrap();
    let e = Vehicle::from_path(&vehicle).unwrap_err().to_string();
    assert!(
        e.contains("motor.csv") && e.contains("line 5") && e.contains("nine"),
        "{e}"
    );
    std::fs::write(
        dir.join("motor.csv"),
        "speed_rpm,torque_nm,efficiency_pct\n0,0,90\n6000,0,90\n0,200,90\n6000,200,90\n",
    )
    .unwrap();
    let v = Vehicle::from_path(&vehicle).unwrap();
    // 90 % everywhere: 100 N·m at 300 rad/s gives 30 kW at the shaft, and draws 30/0.9 kW
    // plus the constant 600 W: loss = 30000 × (1/0.9 − 1) + 600 = 3933.33 W.
    let m = drivecycle_sim::components::Motor::new(&v);
    assert!((m.loss_w(100.0, 300.0) - 3933.333333).abs() < 1e-6);
    // Regenerating: |P| × (1 − 0.9) + 600 = 3600 W.
    assert!((m.loss_w(-100.0, 300.0) - 3600.0).abs() < 1e-6);
    // The torque that draws 20 kW at 300 rad/s: (20000 − 600) × 0.9 / 300 = 58.2 N·m.
    assert!((m.fit_torque_nm(20_000.0, 300.0, 200.0) - 58.2).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_vehicle_with_every_optional_table_survives_a_toml_round_trip() {
    let text = format!(
        "{}\n{}",
        DEFAULT_VEHICLE_TOML
            .replace(
                "selected_gear = 2",
                "selected_gear = 2\nshift = \"speed\"\nupshift_rpm = 4500.0\ndownshift_rpm = 1500.0",
            )
            .replace(
                "loss_torque_nm = 0.0",
                "loss_torque_nm = 0.0\nwheel_inertia_kg_m2 = 4.0\nmotor_inertia_kg_m2 = 0.05",
            )
            .replace(
                "power_w = 600.0",
                "power_w = 600.0\nhvac_temperature_c = [-10.0, 20.0]\nhvac_power_w = [3000.0, 0.0]",
            ),
        "[battery.ocv]\ncurve = \"lifepo4\"\n\
         [battery.resistance]\nsoc_pct = [0.0, 100.0]\ntemperature_c = [0.0, 25.0]\n\
         resistance_ohm = [[0.001, 0.0009], [0.0007, 0.0006]]\n\
         [battery.thermal]\nspecific_heat_j_per_kg_k = 1100.0\nthermal_resistance_k_per_w = 0.05\n\
         [ambient]\ntemperature_c = 30.0\naltitude_m = 1400.0\nair_density = \"barometric\"\n\
         [axles]\ndriven = \"rear\"\nwheelbase_m = 2.65\ncg_to_front_axle_m = 1.14\ncg_height_m = 0.6\n"
    );
    let v = Vehicle::from_toml_str(&text, "every.toml").unwrap();
    assert_eq!(v.gearbox.shift, ShiftStrategy::Speed);
    assert_eq!(v.axles.as_ref().map(|a| a.driven), Some(DrivenAxle::Rear));
    let again = Vehicle::from_toml_str(&v.to_toml(), "round trip").unwrap();
    assert_eq!(again, v);
}
