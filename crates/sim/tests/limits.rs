//! Battery current and power limits and the motor's speed limit, enforced or reported; the
//! constant motor loss at standstill.

use drivecycle_cycle::Cycle;
use drivecycle_sim::{simulate, simulate_summary, LimitMode, SimOptions, Summary, Vehicle};

fn cycle(name: &str) -> Cycle {
    Cycle::load(name).unwrap()
}

fn study(mode: LimitMode) -> Vehicle {
    let mut v = Vehicle::default_study();
    v.limits.mode = mode;
    v
}

fn run(v: &Vehicle, name: &str, regen_share: f64) -> Summary {
    let opts = SimOptions {
        regen_share: Some(regen_share),
        ..SimOptions::default()
    };
    simulate_summary(v, &cycle(name), &opts).unwrap()
}

#[test]
fn a_vehicle_file_without_limits_enforces_them_and_the_study_file_reports() {
    assert_eq!(Vehicle::default_study().limits.mode, LimitMode::Report);
    assert!(Vehicle::default_study().motor.constant_loss_at_standstill);
    assert_eq!(Vehicle::default_study().solver.max_step_s, 0.0);
    let text = drivecycle_sim::DEFAULT_VEHICLE_TOML;
    let start = text.find("\n[limits]").unwrap();
    let bare = text[..start]
        .replace("constant_loss_at_standstill = true", "")
        .to_string();
    let v = Vehicle::from_toml_str(&bare, "new.toml").unwrap();
    assert_eq!(v.limits.mode, LimitMode::Enforce);
    assert!(!v.motor.constant_loss_at_standstill);
    assert_eq!(v.solver.max_step_s, 0.1);
    let e = Vehicle::from_toml_str(&format!("{bare}\n[limits]\nmode = \"clamp\"\n"), "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.toml") && e.contains("clamp"), "{e}");
    let e = Vehicle::from_toml_str(
        &format!("{bare}\n[limits]\nmax_charge_power_kw = -3.0\n"),
        "bad.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("limits.max_charge_power_kw"), "{e}");
}

#[test]
fn regen_over_the_charge_limit_is_reported_in_the_studys_mode() {
    // Issue 12: HWFET at 80 % regeneration charges at ~211 A (section 4.6 prints 211.3 A)
    // against the pack's 2 × 100 A = 200 A (Table 11: 1C).
    let s = run(&study(LimitMode::Report), "hwfet", 0.8);
    assert_eq!(s.pack_max_charge_current_a, 200.0);
    assert!(s.max_regen_current_a > 205.0, "{}", s.max_regen_current_a);
    assert!(s.time_over_charge_current_limit_s > 0.0);
    assert!(!s.limits_enforced);
}

#[test]
fn enforced_charge_limit_moves_braking_to_the_friction_brakes() {
    for name in ["hwfet", "us06"] {
        let rep = run(&study(LimitMode::Report), name, 0.8);
        let enf = run(&study(LimitMode::Enforce), name, 0.8);
        assert!(rep.time_over_charge_current_limit_s > 0.0, "{name}");
        // Held at 200 A (to rounding), never over.
        assert!(
            enf.max_regen_current_a <= 200.0 + 1e-6,
            "{name}: {}",
            enf.max_regen_current_a
        );
        assert!(
            enf.max_regen_current_a > 199.0,
            "{name}: {}",
            enf.max_regen_current_a
        );
        assert_eq!(enf.time_over_charge_current_limit_s, 0.0, "{name}");
        // The same trace is followed: the friction brakes took the difference.
        assert!((enf.distance_km - rep.distance_km).abs() < 1e-3, "{name}");
        assert!(
            enf.energy.friction_brake_kwh > rep.energy.friction_brake_kwh,
            "{name}"
        );
        assert!(enf.energy.regen_kwh < rep.energy.regen_kwh, "{name}");
    }
}

#[test]
fn enforced_discharge_power_limit_cuts_traction() {
    // A 15 kW terminal limit on a cycle whose peak is ~29 kW (HWFET, section 4.2.1 28.5 kW).
    let mut v = study(LimitMode::Enforce);
    v.limits.max_discharge_power_kw = Some(15.0);
    v.limits.max_charge_power_kw = Some(5.0);
    let enf = run(&v, "hwfet", 0.8);
    assert!(
        enf.peak_battery_power_kw <= 15.0 + 1e-9,
        "{}",
        enf.peak_battery_power_kw
    );
    assert!(enf.peak_battery_charge_power_kw <= 5.0 + 1e-9);
    assert_eq!(enf.time_over_discharge_power_limit_s, 0.0);
    assert_eq!(enf.time_over_charge_power_limit_s, 0.0);
    assert!(enf.time_battery_limited_s > 0.0);
    v.limits.mode = LimitMode::Report;
    let rep = run(&v, "hwfet", 0.8);
    assert!(rep.peak_battery_power_kw > 20.0);
    assert!(rep.time_over_discharge_power_limit_s > 0.0);
    assert!(rep.time_over_charge_power_limit_s > 0.0);
}

#[test]
fn enforced_discharge_current_limit_holds_the_pack_current() {
    // The pack's 600 A (2 × 300 A) is not reached by the study's cycles; a 150 A pack is.
    let mut v = study(LimitMode::Enforce);
    if let Some(c) = v.battery.cells.as_mut() {
        c.max_discharge_current_a = 75.0;
    }
    let s = run(&v, "us06", 0.5);
    assert_eq!(s.pack_max_discharge_current_a, 150.0);
    assert!(
        s.max_discharge_current_a <= 150.0 + 1e-6,
        "{}",
        s.max_discharge_current_a
    );
    assert_eq!(s.time_over_current_limit_s, 0.0);
    v.limits.mode = LimitMode::Report;
    let s = run(&v, "us06", 0.5);
    assert!(
        s.max_discharge_current_a > 200.0,
        "{}",
        s.max_discharge_current_a
    );
    assert!(s.time_over_current_limit_s > 10.0);
}

/// Reversals of the torque's direction of change (ΔT > 0 then < 0 or the reverse, by more
/// than 1 N·m each) per second over the steps where the cycle asks for more than the motor's
/// top speed `top_kmh` (the motor is pinned there; below it the driver follows the trace's
/// wiggles, which is no chatter), and the largest motor speed.
fn reversals_per_s(v: &Vehicle, name: &str, gear: u8, top_kmh: f64) -> (f64, f64) {
    let opts = SimOptions {
        gear: Some(gear),
        record_steps: true,
        ..SimOptions::default()
    };
    let r = simulate(v, &cycle(name), &opts).unwrap();
    let st = &r.steps;
    let (mut n, mut time) = (0usize, 0.0);
    for k in 2..st.len() {
        if st[k - 2].target_speed_kmh <= top_kmh || st[k].target_speed_kmh <= top_kmh {
            continue;
        }
        time += st[k].time_s - st[k - 1].time_s;
        let d1 = st[k - 1].torque_nm - st[k - 2].torque_nm;
        let d2 = st[k].torque_nm - st[k - 1].torque_nm;
        if d1.abs() > 1.0 && d2.abs() > 1.0 && d1.signum() != d2.signum() {
            n += 1;
        }
    }
    (n as f64 / time.max(1e-9), r.summary.max_motor_speed_rpm)
}

#[test]
fn us06_in_2nd_gear_holds_6000_rpm_without_torque_chatter() {
    // Issue 12: the motor reached 6011.9 rpm and the torque alternated 64 ↔ 0 N·m each step
    // (one reversal per second). 6000 rpm in 2nd is 628.3 rad/s × 0.34 m / 6.745 = 31.67 m/s
    // = 114.02 km/h; US06 goes to 129 km/h, so the motor holds its top speed for a while.
    let top_kmh = 6000.0 * std::f64::consts::PI / 30.0 * 0.34 / 6.745 * 3.6;
    assert!((top_kmh - 114.02).abs() < 0.01);
    for mode in [LimitMode::Report, LimitMode::Enforce] {
        let v = study(mode);
        let (per_s, max_rpm) = reversals_per_s(&v, "us06", 2, top_kmh + 0.5);
        assert!(per_s < 0.05, "{mode:?}: {per_s} reversals per second");
        assert!(max_rpm <= 6000.0 * (1.0 + 1e-9), "{mode:?}: {max_rpm}");
        assert!(max_rpm > 5999.0, "{mode:?}: {max_rpm}");
        let s = simulate_summary(
            &v,
            &cycle("us06"),
            &SimOptions {
                gear: Some(2),
                ..SimOptions::default()
            },
        )
        .unwrap();
        assert!(s.time_at_motor_speed_limit_s > 10.0, "{mode:?}");
        assert_eq!(s.time_over_motor_speed_limit_s, 0.0, "{mode:?}");
    }
}

#[test]
fn downhill_over_top_speed_is_held_by_the_friction_brakes_when_enforced() {
    // 100 → 130 km/h asked down a 10 % grade in 2nd (top speed 114 km/h): with limits only
    // reported, gravity overspeeds the motor; enforced, the brakes hold it at 6000 rpm.
    let n = 301;
    let mut c = Cycle::new(
        "fast descent",
        (0..n).map(|i| i as f64).collect(),
        (0..n)
            .map(|i| (100.0 + 30.0 * i as f64 / (n - 1) as f64) / 3.6)
            .collect(),
    )
    .unwrap();
    c.grade = Some(vec![-0.10; n]);
    let opts = SimOptions {
        gear: Some(2),
        ..SimOptions::default()
    };
    let rep = simulate(
        &study(LimitMode::Report),
        &c,
        &SimOptions {
            record_steps: true,
            ..opts.clone()
        },
    )
    .unwrap();
    // The time over is that of the steps over 6000 rpm, counted from the first step past it
    // (gravity adds about 0.2 km/h, 10 rpm, a second: a limit widened by 1 rad/s = 9.5 rpm
    // rather than by its rounding factor would miss a step).
    let over: f64 = rep
        .steps
        .windows(2)
        .filter(|w| w[1].motor_speed_rpm > 6000.0)
        .map(|w| w[1].time_s - w[0].time_s)
        .sum();
    let rep = rep.summary;
    assert!(rep.time_over_motor_speed_limit_s > 10.0);
    assert!((rep.time_over_motor_speed_limit_s - over).abs() < 1e-9);
    assert!(
        rep.max_motor_speed_rpm > 6100.0,
        "{}",
        rep.max_motor_speed_rpm
    );
    let enf = simulate_summary(&study(LimitMode::Enforce), &c, &opts).unwrap();
    assert_eq!(enf.time_over_motor_speed_limit_s, 0.0);
    assert!(enf.max_motor_speed_rpm <= 6000.0 * (1.0 + 1e-9));
    // The brakes' holding work is in the balance: wheel energy = kinetic change + drag +
    // rolling + grade + friction.
    let e = &enf.energy;
    assert!(e.friction_brake_kwh > 0.0);
    let wheel = e.traction_kwh - e.wheel_regen_kwh;
    let mechanical =
        e.kinetic_change_kwh + e.aero_kwh + e.rolling_kwh + e.grade_kwh + e.friction_brake_kwh;
    assert!(
        (wheel - mechanical).abs() <= 1e-3 * (e.traction_kwh + e.wheel_regen_kwh),
        "wheel {wheel} vs {mechanical}"
    );
}

#[test]
fn constant_loss_at_standstill_is_a_setting() {
    let c = Cycle::new("parked", (0..=100).map(f64::from).collect(), vec![0.0; 101]).unwrap();
    let mut v = Vehicle::default_study();
    v.motor.constant_loss_at_standstill = false;
    let s = simulate_summary(&v, &c, &SimOptions::default()).unwrap();
    // Only the 600 W aux: 600 W × 100 s = 60 kJ = 0.016667 kWh; the motor loses nothing.
    assert!((s.energy.battery_net_kwh - 600.0 * 100.0 / 3.6e6).abs() < 1e-12);
    assert_eq!(s.energy.motor_loss_kwh, 0.0);

    // UDDS: switching C off at standstill saves 600 W × the time standing still (at the
    // terminals, where the demand is met exactly). Standing: a step that starts and ends at
    // rest with the cycle at 0 (the vehicle lags the trace by a step into each stop, so this is
    // read from the run's steps, not the trace).
    let k = cycle("udds");
    let opts = SimOptions {
        record_steps: true,
        ..SimOptions::default()
    };
    let on = simulate(&Vehicle::default_study(), &k, &opts).unwrap();
    let off = simulate(&v, &k, &opts).unwrap();
    let st = &on.steps;
    let standing_s: f64 = (1..st.len())
        .filter(|&i| st[i - 1].speed_kmh <= 0.0 && st[i].target_speed_kmh <= 0.0)
        .map(|i| st[i].time_s - st[i - 1].time_s)
        .sum();
    assert!(standing_s > 200.0, "{standing_s}");
    let saved_kwh = on.summary.energy.battery_net_kwh - off.summary.energy.battery_net_kwh;
    let want_kwh = 600.0 * standing_s / 3.6e6;
    assert!(
        ((saved_kwh - want_kwh) / want_kwh).abs() < 1e-9,
        "{saved_kwh} vs {want_kwh} ({standing_s} s standing)"
    );
}

#[test]
fn the_time_over_each_reported_limit_is_the_time_of_the_steps_over_it() {
    // Reported battery limits set under the run's own peaks by less than a unit (0.4 A,
    // 0.5 W), so a limit widened by adding rather than by its rounding factor
    // would miss the steps between it and the peak. The summary's time over each limit is
    // the sum of the sample steps (one step a sample for the study vehicle) over it.
    let c = cycle("us06");
    let opts = SimOptions {
        regen_share: Some(0.8),
        record_steps: true,
        ..SimOptions::default()
    };
    let free = simulate(&study(LimitMode::Report), &c, &opts).unwrap();
    let fold = |f: &dyn Fn(&drivecycle_sim::Step) -> f64| {
        free.steps.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
    };
    let i_dis = fold(&|s| s.current_a) - 0.4;
    let i_chg = fold(&|s| -s.current_a) - 0.4;
    let p_dis_kw = fold(&|s| s.battery_power_kw) - 0.0005;
    let p_chg_kw = fold(&|s| -s.battery_power_kw) - 0.0005;
    assert!(i_dis > 100.0 && i_chg > 100.0 && p_dis_kw > 20.0 && p_chg_kw > 10.0);

    let mut v = study(LimitMode::Report);
    let cells = v.battery.cells.as_mut().unwrap();
    let parallel = f64::from(cells.parallel);
    cells.max_discharge_current_a = i_dis / parallel;
    cells.max_charge_current_a = i_chg / parallel;
    v.limits.max_discharge_power_kw = Some(p_dis_kw);
    v.limits.max_charge_power_kw = Some(p_chg_kw);
    let r = simulate(&v, &c, &opts).unwrap();
    let s = &r.summary;
    let over = |f: &dyn Fn(&drivecycle_sim::Step) -> bool| -> f64 {
        r.steps
            .windows(2)
            .filter(|w| f(&w[1]))
            .map(|w| w[1].time_s - w[0].time_s)
            .sum()
    };
    let want = [
        over(&|st| st.current_a > i_dis),
        over(&|st| -st.current_a > i_chg),
        over(&|st| st.battery_power_kw > p_dis_kw),
        over(&|st| -st.battery_power_kw > p_chg_kw),
    ];
    let got = [
        s.time_over_current_limit_s,
        s.time_over_charge_current_limit_s,
        s.time_over_discharge_power_limit_s,
        s.time_over_charge_power_limit_s,
    ];
    for (w, g) in want.iter().zip(&got) {
        assert!(*w >= 1.0, "{want:?}");
        assert!((w - g).abs() < 1e-9, "{want:?} against {got:?}");
    }
}

#[test]
fn the_battery_extremes_of_a_run_are_those_of_its_steps() {
    // The study vehicle's loop finds the lowest terminal voltage and the terminal power peaks
    // from the current's extremes (its V_OC and R are constant); with an open-circuit voltage
    // curve they are kept step by step. Either way they are the extremes of the recorded steps
    // (one step a sample; the first record is the start, at V_OC and no power).
    let mut curve = study(LimitMode::Report);
    curve.battery.ocv = Some(drivecycle_sim::Ocv {
        curve: Some(drivecycle_sim::OcvCurve::Lifepo4),
        soc_pct: None,
        voltage_v: None,
    });
    for v in [study(LimitMode::Report), curve] {
        for name in ["udds", "hwfet", "us06", "kathmandu"] {
            let opts = SimOptions {
                regen_share: Some(0.8),
                record_steps: true,
                ..SimOptions::default()
            };
            let r = simulate(&v, &cycle(name), &opts).unwrap();
            let (s, steps) = (&r.summary, &r.steps);
            let fold = |f: &dyn Fn(&drivecycle_sim::Step) -> f64| {
                steps.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
            };
            let want = [
                -fold(&|st| -st.terminal_voltage_v),
                fold(&|st| st.battery_power_kw),
                fold(&|st| -st.battery_power_kw),
            ];
            let got = [
                s.min_terminal_voltage_v,
                s.peak_battery_power_kw,
                s.peak_battery_charge_power_kw,
            ];
            assert!(want[1] > 20.0 && want[2] > 5.0, "{name}: {want:?}");
            for (w, g) in want.iter().zip(&got) {
                assert!((w - g).abs() < 1e-9, "{name}: {want:?} against {got:?}");
            }
        }
    }
}
