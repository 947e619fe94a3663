//! The simulator against the study (chapter 4) and against physics.
//!
//! Study figures: each test names its table or section and the tolerance, and why the
//! tolerance is what it is; `docs/validation.md` lists every figure with ours beside it.

use drivecycle_cycle::Cycle;
use drivecycle_sim::components::Body;
use drivecycle_sim::{simulate, simulate_summary, SimOptions, Summary, Vehicle};

fn cycle(name: &str) -> Cycle {
    Cycle::load(name).unwrap()
}

fn run(name: &str, regen_share: f64) -> Summary {
    simulate_summary(
        &Vehicle::default_study(),
        &cycle(name),
        &SimOptions {
            regen_share: Some(regen_share),
            ..SimOptions::default()
        },
    )
    .unwrap()
}

fn rel(got: f64, want: f64) -> f64 {
    ((got - want) / want).abs()
}

/// Peak quasi-static traction power, kW, with a chosen acceleration estimate.
fn peak_power_kw(c: &Cycle, accel: impl Fn(&Cycle, usize) -> f64) -> f64 {
    let body = Body::new(&Vehicle::default_study());
    (0..c.len())
        .map(|i| {
            let v = c.speed_mps[i];
            let f = body.road_load(v, 0.0, v > 0.0).total_n() + body.mass_kg * accel(c, i).max(0.0);
            f * v / 1000.0
        })
        .fold(0.0, f64::max)
}

#[test]
fn only_the_backward_difference_reproduces_both_peak_powers() {
    // Tried on the bundled traces (section 4.2.1 prints 28.5 kW for HWFET, 23.24 kW for
    // WLTC class 2):
    //   backward (v_k − v_{k−1})/Δt at v_k:      28.50 kW, 23.24 kW   ← the study's numbers
    //   forward  (v_{k+1} − v_k)/Δt at v_k:      27.02 kW, 22.48 kW
    //   central  (v_{k+1} − v_{k−1})/2Δt at v_k: 26.95 kW, 22.84 kW
    // so the analysis uses the backward difference.
    let last = |c: &Cycle| c.len() - 1;
    let dt = |c: &Cycle, a: usize, b: usize| c.time_s[b] - c.time_s[a];
    let backward = |c: &Cycle, i: usize| {
        if i == 0 {
            0.0
        } else {
            (c.speed_mps[i] - c.speed_mps[i - 1]) / dt(c, i - 1, i)
        }
    };
    let forward = |c: &Cycle, i: usize| {
        if i == last(c) {
            0.0
        } else {
            (c.speed_mps[i + 1] - c.speed_mps[i]) / dt(c, i, i + 1)
        }
    };
    let central = |c: &Cycle, i: usize| {
        if i == 0 || i == last(c) {
            0.0
        } else {
            (c.speed_mps[i + 1] - c.speed_mps[i - 1]) / dt(c, i - 1, i + 1)
        }
    };
    for (name, study) in [("hwfet", 28.5), ("wltc2", 23.24)] {
        let c = cycle(name);
        assert!(rel(peak_power_kw(&c, backward), study) < 0.01, "{name}");
        assert!(rel(peak_power_kw(&c, forward), study) > 0.02, "{name}");
        assert!(rel(peak_power_kw(&c, central), study) > 0.015, "{name}");
    }
    // And the library's analysis is that backward difference.
    let a = drivecycle_sim::analyze(&Vehicle::default_study(), &cycle("hwfet"));
    assert!((a.peak_power_kw - peak_power_kw(&cycle("hwfet"), backward)).abs() < 1e-9);
}

// ---- Physics invariants ----------------------------------------------------------------

fn closes(s: &Summary) {
    let e = &s.energy;
    // Electrical side: battery terminals = traction + motor and driveline losses + aux − regen
    // at the wheels (− demand the battery could not meet).
    let electrical = e.traction_kwh + e.motor_loss_kwh + e.driveline_loss_kwh + e.aux_kwh
        - e.wheel_regen_kwh
        - e.unserved_kwh;
    assert!(
        (e.battery_net_kwh - electrical).abs() <= 1e-3 * (e.battery_out_kwh + e.battery_in_kwh),
        "{}: battery {} vs {}",
        s.cycle,
        e.battery_net_kwh,
        electrical
    );
    // Vehicle side: wheel energy = kinetic energy change + drag + rolling + grade + friction.
    let mechanical =
        e.kinetic_change_kwh + e.aero_kwh + e.rolling_kwh + e.grade_kwh + e.friction_brake_kwh;
    let wheel = e.traction_kwh - e.wheel_regen_kwh;
    assert!(
        (wheel - mechanical).abs() <= 1e-3 * (e.traction_kwh + e.wheel_regen_kwh),
        "{}: wheel {} vs {}",
        s.cycle,
        wheel,
        mechanical
    );
}

#[test]
fn energy_balance_closes_on_every_bundled_cycle() {
    for b in drivecycle_cycle::BUNDLED {
        for share in [0.0, 0.5, 1.0] {
            let s = simulate_summary(
                &Vehicle::default_study(),
                &b.load().unwrap(),
                &SimOptions {
                    regen_share: Some(share),
                    ..SimOptions::default()
                },
            )
            .unwrap();
            closes(&s);
        }
    }
}

#[test]
fn energy_balance_closes_with_driveline_drag() {
    // 10 N·m of drag at the motor takes wheel force in the dynamics exactly as in the wheel
    // power the balance reads (`p_wheel` = (F − drag)·v̄): the balance must still close.
    let mut v = Vehicle::default_study();
    v.driveline.loss_torque_nm = 10.0;
    for name in ["udds", "hwfet", "us06"] {
        let s = simulate_summary(&v, &Cycle::load(name).unwrap(), &SimOptions::default()).unwrap();
        assert!(s.energy.driveline_loss_kwh > 0.0);
        closes(&s);
    }
}

#[test]
fn energy_balance_closes_on_grades_in_sub_steps() {
    // 0.1 s sub-steps: each term is a power times the sub-step, the grade's too.
    let mut v = Vehicle::default_study();
    v.solver.max_step_s = 0.1;
    for grade in [0.03, -0.03] {
        let mut c = Cycle::load("udds").unwrap();
        c.grade = Some(vec![grade; c.time_s.len()]);
        let s = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
        assert!(s.energy.grade_kwh.abs() > 0.1, "{}", s.energy.grade_kwh);
        closes(&s);
    }
}

#[test]
fn a_driver_of_unbounded_gain_lands_on_the_cycle_despite_driveline_drag() {
    // The pedal solves the step's dynamics for the cycle's speed (backward Euler on the
    // driver's own plant model): with a gain far past any error, and a cycle that asks for no
    // more than the motor gives, every step ends on the cycle's speed whatever the drag, as
    // long as the driver's model takes the drag off the wheel force as the dynamics do.
    // (Taken the wrong way, it would miss by 2·h·F_drag ≈ 2 × 188 N / 1450 kg ≈ 0.26 m/s.)
    let mut v = Vehicle::default_study();
    v.driveline.loss_torque_nm = 10.0;
    v.driver.kp_per_mps = 1e9;
    let s = simulate_summary(&v, &Cycle::load("hwfet").unwrap(), &SimOptions::default()).unwrap();
    assert_eq!(s.time_at_torque_limit_s, 0.0);
    assert!(s.max_speed_error_kmh < 1e-3, "{}", s.max_speed_error_kmh);
}

#[test]
fn gentle_braking_is_not_at_the_regeneration_limit() {
    // 30 → 20 km/h in 10 s: 0.28 m/s², a brake demand of about 0.28 × 1450 = 400 N less the
    // road load, of which the motor is asked half; its limit at these speeds (below the
    // motor's base speed) is 0.75 × 200 N·m, about 2800 N at the wheels.
    let t: Vec<f64> = (0..=10).map(f64::from).collect();
    let v: Vec<f64> = (0..=10).map(|i| (30 - i) as f64 / 3.6).collect();
    let c = Cycle::new("stop", t, v).unwrap();
    let s = simulate_summary(&Vehicle::default_study(), &c, &SimOptions::default()).unwrap();
    assert!(s.energy.regen_kwh > 0.0);
    assert_eq!(s.time_at_regen_limit_s, 0.0);
}

#[test]
fn the_first_record_is_the_state_the_run_starts_from() {
    // A cycle that starts at 36 km/h, 5 s in: 10 m/s in 2nd (6.745 overall, 0.34 m wheels) is
    // 10 / 0.34 × 6.745 = 198.38 rad/s, 1894.41 rpm; the pack at rest at 95 %, 96 V.
    let c = Cycle::new("rolling start", vec![5.0, 6.0], vec![10.0, 10.0]).unwrap();
    let opts = SimOptions {
        record_steps: true,
        ..SimOptions::default()
    };
    let r = drivecycle_sim::simulate(&Vehicle::default_study(), &c, &opts).unwrap();
    let first = &r.steps[0];
    assert_eq!((first.time_s, first.gear), (5.0, 2));
    assert!((first.speed_kmh - 36.0).abs() < 1e-12);
    assert!((first.target_speed_kmh - 36.0).abs() < 1e-12);
    assert!(
        (first.motor_speed_rpm - 1894.412).abs() < 1e-3,
        "{}",
        first.motor_speed_rpm
    );
    assert_eq!(first.soc_pct, 95.0);
    assert_eq!(
        (first.terminal_voltage_v, first.open_circuit_voltage_v),
        (96.0, 96.0)
    );
    assert_eq!(first.cell_temperature_c, 25.0);
}

#[test]
fn the_cycle_distance_is_the_trace_s() {
    // UDDS is 7.45 mi = 11.99 km (EPA); the summary's cycle distance is the trace's own.
    let c = Cycle::load("udds").unwrap();
    let s = simulate_summary(&Vehicle::default_study(), &c, &SimOptions::default()).unwrap();
    assert!(
        (s.cycle_distance_km - 11.99).abs() < 0.01,
        "{}",
        s.cycle_distance_km
    );
    assert!((s.cycle_distance_km - c.distance_m() / 1000.0).abs() < 1e-12);
}

#[test]
fn standstill_draws_only_aux_and_constant_loss() {
    let c = Cycle::new("parked", (0..=100).map(f64::from).collect(), vec![0.0; 101]).unwrap();
    let s = simulate_summary(&Vehicle::default_study(), &c, &SimOptions::default()).unwrap();
    // (600 W aux + 600 W constant motor loss) × 100 s = 120 kJ = 0.0333… kWh at the terminals.
    let want_kwh = 1200.0 * 100.0 / 3.6e6;
    assert!(rel(s.energy.battery_net_kwh, want_kwh) < 1e-12);
    assert_eq!(s.distance_km, 0.0);
    // Parked, the pack drains but no distance is covered: no range either way, no energy per km.
    assert!(s.soc_final_pct < s.soc_start_pct);
    assert_eq!(
        (s.range_soc_km, s.range_energy_km, s.wh_per_km),
        (None, None, 0.0)
    );
    assert_eq!(s.energy.regen_kwh, 0.0);
    assert_eq!(s.max_torque_nm, 0.0);
    // I = 1200 W from 96 V through 9 mΩ: (96 − √(96² − 4·0.009·1200))/0.018 = 12.5147 A.
    assert!((s.max_discharge_current_a - 12.5147).abs() < 1e-3);
}

#[test]
fn a_parked_vehicle_on_an_empty_battery_is_battery_limited_and_its_draw_unserved() {
    // Parked 100 s at the bottom of the window (5 %): the window leaves no charge to give, so
    // the battery delivers nothing and the 600 W aux + 600 W constant loss go unserved.
    let c = Cycle::new("parked", (0..=100).map(f64::from).collect(), vec![0.0; 101]).unwrap();
    let mut v = Vehicle::default_study();
    v.battery.soc_start_pct = v.battery.soc_min_pct;
    let s = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    assert_eq!(s.energy.battery_net_kwh, 0.0);
    assert!(rel(s.energy.unserved_kwh, 1200.0 * 100.0 / 3.6e6) < 1e-12);
    assert_eq!(s.time_battery_limited_s, 100.0);
    assert_eq!(s.depleted_at_s, Some(1.0));
}

#[test]
fn standing_still_is_battery_limited_only_when_the_standing_demand_is_cut() {
    // Without the constant loss at standstill a parked second draws the 600 W aux alone. Left
    // with 0.0015 % of 200 Ah (10.8 A·s) above its floor, the 96 V, 9 mΩ pack can give
    // 96 × 10.8 − 0.009 × 10.8² = 1035.8 W for that second: the aux is met, the 1200 W the
    // motor's constant loss would add is not drawn, and nothing is limited.
    let c = Cycle::new("parked", vec![0.0, 1.0], vec![0.0, 0.0]).unwrap();
    let mut v = Vehicle::default_study();
    v.motor.constant_loss_at_standstill = false;
    v.battery.soc_start_pct = v.battery.soc_min_pct + 0.0015;
    let s = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    assert_eq!(s.energy.unserved_kwh, 0.0);
    assert_eq!(s.time_battery_limited_s, 0.0);
    assert!(rel(s.energy.aux_kwh, 600.0 / 3.6e6) < 1e-12);
    // With 0.0005 % left (3.6 A·s: 96 × 3.6 − 0.009 × 3.6² = 345.5 W) the aux is cut.
    v.battery.soc_start_pct = v.battery.soc_min_pct + 0.0005;
    let s = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    assert_eq!(s.time_battery_limited_s, 1.0);
    let served_w = 96.0 * 3.6 - 0.009 * 3.6 * 3.6;
    assert!(rel(s.energy.unserved_kwh, (600.0 - served_w) / 3.6e6) < 1e-9);
}

#[test]
fn regen_never_exceeds_the_braking_energy() {
    for name in ["udds", "wltc2", "kathmandu", "us06", "hwfet"] {
        let s = run(name, 1.0);
        let e = &s.energy;
        let braking = e.wheel_regen_kwh + e.friction_brake_kwh;
        assert!(e.regen_kwh > 0.0, "{name}");
        // What reaches the battery is less than what the motor absorbed at the wheels, which
        // is less than all the braking at the wheels.
        assert!(e.regen_kwh < e.wheel_regen_kwh, "{name}");
        assert!(e.wheel_regen_kwh <= braking + 1e-12, "{name}");
    }
}

fn repeated(name: &str, times: usize) -> Cycle {
    let one = cycle(name);
    let (mut t, mut v) = (Vec::new(), Vec::new());
    let span = one.duration_s() + 1.0;
    for k in 0..times {
        for (ti, vi) in one.time_s.iter().zip(&one.speed_mps) {
            t.push(ti + span * k as f64);
            v.push(*vi);
        }
    }
    Cycle::new(format!("{name}×{times}"), t, v).unwrap()
}

#[test]
fn soc_never_leaves_its_window_when_the_pack_runs_flat() {
    // Eight HWFETs need ~130 km; the default pack gives ~98 km.
    let v = Vehicle::default_study();
    let c = repeated("hwfet", 8);
    let r = simulate(
        &v,
        &c,
        &SimOptions {
            record_steps: true,
            ..SimOptions::default()
        },
    )
    .unwrap();
    assert!(r.steps.iter().all(|s| (5.0..=100.0).contains(&s.soc_pct)));
    let t_empty = r.summary.depleted_at_s.expect("the pack runs flat");
    assert_eq!(r.summary.soc_final_pct, 5.0);
    // After that the motor has no power: the vehicle falls behind the cycle.
    assert!(r.summary.time_outside_2kmh_s > 100.0);
    // It is the time of the steps more than 2 km/h off the trace (one step a sample), which
    // the vehicle falling further behind passes through every size of.
    let off = |lo: f64, hi: f64| -> f64 {
        r.steps
            .windows(2)
            .filter(|w| (lo..hi).contains(&(w[1].target_speed_kmh - w[1].speed_kmh).abs()))
            .map(|w| w[1].time_s - w[0].time_s)
            .sum()
    };
    assert!(off(2.0 + 1e-9, 7.0) > 10.0);
    assert!((r.summary.time_outside_2kmh_s - off(2.0 + 1e-12, f64::INFINITY)).abs() < 1e-9);
    assert!(r.summary.time_battery_limited_s > 0.0);
    let after: Vec<_> = r
        .steps
        .iter()
        .filter(|s| s.time_s > t_empty + 1.0)
        .collect();
    assert!(after.iter().all(|s| s.torque_nm <= 1e-9));
    closes(&r.summary);
}

#[test]
fn soc_never_exceeds_its_top_on_a_long_descent() {
    // 20 min at 60 km/h down a 6 % grade from 99 %: regeneration would overfill the pack.
    let mut v = Vehicle::default_study();
    v.battery.soc_start_pct = 99.0;
    v.brakes.regen_share = 1.0;
    let n = 1201;
    let mut c = Cycle::new(
        "descent",
        (0..n).map(|i| i as f64).collect(),
        vec![60.0 / 3.6; n],
    )
    .unwrap();
    c.grade = Some(vec![-0.06; n]);
    let r = simulate(
        &v,
        &c,
        &SimOptions {
            record_steps: true,
            ..SimOptions::default()
        },
    )
    .unwrap();
    assert!(r.steps.iter().all(|s| s.soc_pct <= 100.0));
    assert_eq!(r.summary.soc_final_pct, 100.0);
    assert!(r.summary.time_battery_limited_s > 0.0);
    // The friction brakes took over: the cycle is still followed.
    assert!(r.summary.max_speed_error_kmh < 1.0);
    closes(&r.summary);
}

#[test]
fn step_length_does_not_change_the_answer_much() {
    // Kathmandu at its own 0.5 s and resampled to 1 s: same energy within 3 %.
    let k = cycle("kathmandu");
    let idx: Vec<usize> = (0..k.len()).step_by(2).collect();
    let k1 = Cycle::new(
        "kathmandu 1 s",
        idx.iter().map(|&i| k.time_s[i]).collect(),
        idx.iter().map(|&i| k.speed_mps[i]).collect(),
    )
    .unwrap();
    let v = Vehicle::default_study();
    let a = simulate_summary(&v, &k, &SimOptions::default()).unwrap();
    let b = simulate_summary(&v, &k1, &SimOptions::default()).unwrap();
    assert!(
        rel(a.energy.battery_net_kwh, b.energy.battery_net_kwh) < 0.03,
        "{} vs {}",
        a.energy.battery_net_kwh,
        b.energy.battery_net_kwh
    );
}

#[test]
fn pi_controller_removes_the_p_controllers_lag() {
    // A P controller needs an error to hold any pedal; the PI integral removes it.
    let mut v = Vehicle::default_study();
    let c = cycle("hwfet");
    let p = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    v.driver.controller = drivecycle_sim::ControllerKind::Pi;
    v.driver.ki_per_m = 0.5;
    let pi = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    let short = |s: &Summary| (s.cycle_distance_km - s.distance_km).abs();
    assert!(
        short(&pi) < 0.1 * short(&p),
        "{} vs {}",
        short(&pi),
        short(&p)
    );
    assert!(pi.rms_speed_error_kmh < p.rms_speed_error_kmh);
}

// ---- Study figures the model reproduces (section 4.4 onward) -----------------------------

#[test]
fn kathmandu_peak_current_torque_and_battery_power_section_4_9() {
    // Section 4.9: max current 241.3 A, max torque 144.8 N·m, max battery power 22.04 kW.
    // Within 5 %: the driver's gain is not given in the study, and it moves these peaks by ~2 %.
    let s = run("kathmandu", 0.5);
    assert!(
        rel(s.max_discharge_current_a, 241.3) < 0.05,
        "{}",
        s.max_discharge_current_a
    );
    assert!(rel(s.max_torque_nm, 144.8) < 0.05, "{}", s.max_torque_nm);
    assert!(
        rel(s.peak_battery_power_kw, 22.04) < 0.05,
        "{}",
        s.peak_battery_power_kw
    );
}

#[test]
fn regen_current_at_80_pct_on_hwfet_section_4_6() {
    // Section 4.6: 211.3 A at 80 % regeneration on HWFET. Within 5 %.
    let s = run("hwfet", 0.8);
    assert!(
        rel(s.max_regen_current_a, 211.3) < 0.05,
        "{}",
        s.max_regen_current_a
    );
}

#[test]
fn kathmandu_regen_current_at_80_pct_section_4_9() {
    // Section 4.9.3: max regenerative current 179.4 A (the share is not stated; 80 % is the
    // highest the study runs). Within 5 %.
    let s = run("kathmandu", 0.8);
    assert!(
        rel(s.max_regen_current_a, 179.4) < 0.05,
        "{}",
        s.max_regen_current_a
    );
}

#[test]
fn energy_saved_by_regen_at_50_pct_sections_4_8_and_4_9() {
    // Sections 4.8/4.9 at 50 %: HWFET 0.052, WLTC-2 0.131, Kathmandu 0.112 kWh (consumption
    // without regeneration minus with). Within 15 %: the study's 10 m/s cut-off cannot give
    // Kathmandu's figure (it leaves 0.031 kWh), and 5 m/s, the vehicle file's choice, puts all
    // three within ±11 %.
    for (name, study) in [("hwfet", 0.052), ("wltc2", 0.131), ("kathmandu", 0.112)] {
        let with = run(name, 0.5);
        let without = run(name, 0.0);
        let saved = without.energy.battery_net_kwh - with.energy.battery_net_kwh;
        assert!(rel(saved, study) < 0.15, "{name}: {saved}");
        // The summary's regenerated energy is that saving (to the battery's I²R difference).
        assert!(
            rel(with.energy.regen_kwh, saved) < 0.03,
            "{name}: {} vs {saved}",
            with.energy.regen_kwh
        );
    }
}

#[test]
fn final_soc_section_4_4() {
    // Section 4.4, SoC at the end starting from 95 %: HWFET 77.6 / 77.93 (0 / 80 %), WLTC-2
    // 81.2 / 82.2, Kathmandu (4.9.4) 88.83 / 89.59. Within 1.5 points of SoC: the study's kWh
    // and SoC figures disagree with each other (docs/validation.md), its SoC drops are what
    // the 19.2 kWh pack gives for our energies.
    for (name, share, study) in [
        ("hwfet", 0.0, 77.6),
        ("hwfet", 0.8, 77.93),
        ("wltc2", 0.0, 81.2),
        ("wltc2", 0.8, 82.2),
        ("kathmandu", 0.0, 88.83),
        ("kathmandu", 0.8, 89.59),
    ] {
        let s = run(name, share);
        assert!(
            (s.soc_final_pct - study).abs() < 1.5,
            "{name} {share}: {}",
            s.soc_final_pct
        );
    }
}

#[test]
fn minimum_motor_loss_is_the_constant_loss_section_4_7() {
    // Section 4.7: the minimum loss is 0.62 kW on every cycle; the model's floor is C = 600 W
    // at standstill (0.62 kW is C plus iron and windage at low speed). Within 5 %.
    for name in ["hwfet", "wltc2"] {
        let s = run(name, 0.5);
        assert!(
            rel(s.min_motor_loss_kw, 0.62) < 0.05,
            "{name}: {}",
            s.min_motor_loss_kw
        );
    }
}

#[test]
fn a_pack_running_flat_inside_a_sample_is_flat_at_the_sub_step_it_ran_out() {
    // 10 s at a steady 5 m/s in 0.1 s sub-steps, with 0.018 % of 200 A·h (130 A·s) above the
    // floor: about 2.5 kW (road load 228 N × 5 m/s, 600 W constant loss, 600 W aux) is ~26 A
    // at 96 V, so the pack runs flat about 5 s in, inside the one sample. The time is that of
    // the sub-step, as in the same cycle sampled every 0.1 s without sub-steps.
    let mut v = Vehicle::default_study();
    v.battery.soc_start_pct = v.battery.soc_min_pct + 0.018;
    v.solver.max_step_s = 0.1;
    v.solver.power_step_kw = 0.0;
    let coarse = Cycle::new("steady", vec![0.0, 10.0], vec![5.0, 5.0]).unwrap();
    let t = simulate_summary(&v, &coarse, &SimOptions::default())
        .unwrap()
        .depleted_at_s
        .expect("the pack runs flat");
    assert!((3.0..7.0).contains(&t), "{t}");
    let fine = Cycle::new(
        "steady",
        (0..=100).map(|i| f64::from(i) / 10.0).collect(),
        vec![5.0; 101],
    )
    .unwrap();
    let t_fine = simulate_summary(&v, &fine, &SimOptions::default())
        .unwrap()
        .depleted_at_s
        .unwrap();
    assert!((t - t_fine).abs() < 1e-6, "{t} against {t_fine}");
}

#[test]
fn the_step_table_adds_up_to_the_summary() {
    // One step a sample (the study vehicle): each step's powers held over its sample sum to the
    // summary's energies, its running energies end at them, and the energy per km and range
    // follow from them: net Wh / km, and the SoC window's kWh over that.
    for name in ["udds", "kathmandu"] {
        let r = simulate(
            &Vehicle::default_study(),
            &cycle(name),
            &SimOptions {
                record_steps: true,
                ..SimOptions::default()
            },
        )
        .unwrap();
        let (s, e) = (&r.summary, &r.summary.energy);
        let last = r.steps.last().unwrap();
        assert_eq!(last.energy_out_kwh, e.battery_out_kwh, "{name}");
        assert_eq!(last.energy_in_kwh, e.battery_in_kwh, "{name}");
        assert_eq!(last.energy_regen_kwh, e.regen_kwh, "{name}");
        let held = |f: &dyn Fn(&drivecycle_sim::Step) -> f64| -> f64 {
            r.steps
                .windows(2)
                .map(|w| f(&w[1]) * (w[1].time_s - w[0].time_s))
                .sum::<f64>()
                / 3600.0
        };
        assert!(
            rel(held(&|st| st.motor_loss_kw), e.motor_loss_kwh) < 1e-9,
            "{name}"
        );
        assert!(
            rel(held(&|st| st.battery_power_kw), e.battery_net_kwh) < 1e-9,
            "{name}"
        );
        assert!(e.motor_loss_kwh > 0.1 && e.battery_out_kwh > 1.0, "{name}");
        let wh_per_km = e.battery_net_kwh * 1000.0 / s.distance_km;
        assert!(rel(s.wh_per_km, wh_per_km) < 1e-12, "{name}");
        let v = Vehicle::default_study();
        let usable_kwh =
            (v.battery.soc_max_pct - v.battery.soc_min_pct) / 100.0 * v.pack().energy_kwh();
        let range = s.range_energy_km.unwrap();
        assert!(
            rel(range, usable_kwh * 1000.0 / wh_per_km) < 1e-12,
            "{name}"
        );
        // By state of charge: the window over the drop, times the distance.
        let window = v.battery.soc_max_pct - v.battery.soc_min_pct;
        let drop = s.soc_start_pct - s.soc_final_pct;
        assert!(drop > 0.1, "{name}: {drop}");
        let range_soc = s.range_soc_km.unwrap();
        assert!(
            rel(range_soc, window / drop * s.distance_km) < 1e-12,
            "{name}"
        );
        // Peaks and the speed error over the step records (the first record is the start,
        // 0 off the trace; the RMS is over every record).
        let most = |f: &dyn Fn(&drivecycle_sim::Step) -> f64| {
            r.steps.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
        };
        assert_eq!(
            s.peak_motor_power_kw,
            most(&|st| st.motor_power_kw),
            "{name}"
        );
        assert_eq!(
            s.peak_regen_power_kw,
            most(&|st| -st.motor_power_kw),
            "{name}"
        );
        assert!(s.peak_regen_power_kw > 1.0, "{name}");
        let err = |st: &drivecycle_sim::Step| st.target_speed_kmh - st.speed_kmh;
        let sq: f64 = r.steps.iter().map(|st| err(st) * err(st)).sum();
        let rms = (sq / r.steps.len() as f64).sqrt();
        assert!(
            rms > 0.01 && rel(s.rms_speed_error_kmh, rms) < 1e-9,
            "{name}: {rms}"
        );
        assert!(
            rel(s.max_speed_error_kmh, most(&|st| err(st).abs())) < 1e-9,
            "{name}"
        );
        // Regeneration's share of what the motor drew: regen / (net + regen).
        let share = 100.0 * e.regen_kwh / (e.battery_net_kwh + e.regen_kwh);
        assert!(share > 1.0, "{name}: {share}");
        assert!(
            rel(s.regen_share_of_consumption_pct, share) < 1e-12,
            "{name}"
        );
    }
}
