//! An independent check of the forward model: a slow integrator written here from the model's
//! equations (docs/vehicle.md, the study's section 3.9) without any of `forward.rs` or
//! `components.rs`, stepping 1 ms with explicit Euler and a continuous-time P driver. The
//! forward model (0.1 s sub-steps, implicit driver, step-mean powers) must agree with it on
//! several cycles: battery energy within 1 %, peak discharge current within 1.5 %, peak charge
//! current within 4 % (the brake loop is faster than 0.1 s: Kathmandu's is 3.6 % low, and
//! converges to the reference as the step shrinks, which the last test checks).
//!
//! Step independence is checked here too: a cycle at its own step and resampled to 0.1 s and
//! 0.05 s give the same peak currents and energy within 1 %.
//!
//! The optional models (docs/vehicle.md) are in the reference too, each written again here:
//! open-circuit voltage and resistance tables (its own interpolation), the lumped thermal
//! model (explicit Euler rather than the exact exponential), wheel and rotor inertia, gears
//! shifted at motor speeds, the driven axle's adhesion limit (the load transfer found by
//! fixed-point iteration rather than the closed form), the barometric air density (the
//! engineering form 101325·(1 − 2.25577e-5·h)^5.25588 and R = 287.05 J/(kg·K)), the HVAC
//! table and a motor efficiency map (its own bilinear over the points the test wrote).

mod common;

use drivecycle_cycle::{resample, Cycle};
use drivecycle_sim::{
    simulate_summary, AirDensity, DrivenAxle, LimitMode, ShiftStrategy, SimOptions, Summary,
    Vehicle, LIFEPO4_OCV_V,
};

/// The vehicle a new file gets: the study's Frontier with limits enforced, 0.1 s steps and no
/// constant loss at standstill.
fn new_defaults() -> Vehicle {
    let mut v = Vehicle::default_study();
    v.limits.mode = LimitMode::Enforce;
    v.solver.max_step_s = 0.1;
    v.motor.constant_loss_at_standstill = false;
    v
}

/// What the reference integrator reports.
#[derive(Debug)]
struct Ref {
    battery_net_kwh: f64,
    max_discharge_a: f64,
    max_charge_a: f64,
    distance_km: f64,
    final_temperature_c: f64,
    shifts: u32,
}

/// A motor efficiency map as the test wrote it: speeds (rpm) × torques (N·m), efficiency in
/// % row by row (one row per torque).
struct RefMap {
    speed_rpm: Vec<f64>,
    torque_nm: Vec<f64>,
    efficiency_pct: Vec<Vec<f64>>,
}

impl RefMap {
    fn csv(&self) -> String {
        let mut out = String::from("torque_nm,speed_rpm,efficiency_pct\n");
        for (j, t) in self.torque_nm.iter().enumerate() {
            for (i, s) in self.speed_rpm.iter().enumerate() {
                out += &format!("{t},{s},{}\n", self.efficiency_pct[j][i]);
            }
        }
        out
    }

    /// Efficiency (fraction) at |torque| and speed in rpm, held at the edges.
    fn eta(&self, torque: f64, rpm: f64) -> f64 {
        let bracket = |axis: &[f64], q: f64| {
            let q = q.clamp(axis[0], axis[axis.len() - 1]);
            let mut i = 0;
            while i + 2 < axis.len() && axis[i + 1] < q {
                i += 1;
            }
            (i, (q - axis[i]) / (axis[i + 1] - axis[i]))
        };
        let (i, fx) = bracket(&self.speed_rpm, rpm);
        let (j, fy) = bracket(&self.torque_nm, torque.abs());
        let e = &self.efficiency_pct;
        let at = |jj: usize| e[jj][i] * (1.0 - fx) + e[jj][i + 1] * fx;
        (at(j) * (1.0 - fy) + at(j + 1) * fy) / 100.0
    }
}

/// y(x) through points, linear, held beyond the ends.
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    for k in 1..xs.len() {
        if x <= xs[k] {
            return ys[k - 1] + (ys[k] - ys[k - 1]) * (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
        }
    }
    ys[ys.len() - 1]
}

/// Integrates the vehicle on the cycle with a fixed step of `h` seconds.
fn reference(v: &Vehicle, c: &Cycle, regen_share: f64, h: f64) -> Ref {
    reference_with(v, c, regen_share, h, None)
}

/// The same, with the motor's efficiency `map` instead of its loss polynomial.
fn reference_with(v: &Vehicle, c: &Cycle, regen_share: f64, h: f64, map: Option<&RefMap>) -> Ref {
    const G: f64 = 9.80665;
    let m = v.mass.curb_kg + v.mass.driver_kg + v.mass.payload_kg;
    let area = v
        .body
        .frontal_area_m2
        .expect("the study gives the frontal area");
    let r_w = v.wheel.radius_m;
    let gear_ratio = |g: usize| v.gearbox.ratios[g - 1] * v.gearbox.axle_ratio;
    let inertial = |ratio: f64| {
        m * v.mass.rotating_mass_factor
            + (v.driveline.wheel_inertia_kg_m2 + v.driveline.motor_inertia_kg_m2 * ratio * ratio)
                / (r_w * r_w)
    };
    let mut gear = usize::from(v.gearbox.selected_gear);
    let mut shifts = 0;
    let shifting = v.gearbox.shift == ShiftStrategy::Speed;
    let rpm_per_mps = |g: usize| gear_ratio(g) / r_w * 30.0 / std::f64::consts::PI;
    let eta = v.driveline.efficiency;
    let mo = &v.motor;
    let w_max = mo.max_speed_rpm * std::f64::consts::PI / 30.0;
    let rho_at = |alt: f64| {
        if v.ambient.air_density == AirDensity::Barometric {
            let p = 101_325.0 * (1.0 - 2.25577e-5 * alt).powf(5.25588);
            p / (287.05 * (v.ambient.temperature_c + 273.15))
        } else {
            v.body.air_density_kg_m3
        }
    };
    let aux_w = v.aux.power_w
        + match (&v.aux.hvac_temperature_c, &v.aux.hvac_power_w) {
            (Some(t), Some(p)) => interp(t, p, v.ambient.temperature_c),
            _ => 0.0,
        };
    let t_max = |w: f64| {
        if w > w_max * (1.0 + 1e-12) {
            0.0
        } else {
            mo.peak_torque_nm
                .min(mo.peak_power_kw * 1000.0 / w.max(1e-9))
        }
    };
    let cells = v.battery.cells.as_ref().expect("the study gives cells");
    let (s, p) = (f64::from(cells.series), f64::from(cells.parallel));
    let capacity_as = cells.capacity_ah * p * 3600.0;
    let mut soc = v.battery.soc_start_pct;
    let ambient_c = v.ambient.temperature_c;
    let mut temp_c = v
        .battery
        .thermal
        .as_ref()
        .and_then(|t| t.start_temperature_c)
        .unwrap_or(ambient_c);
    let heat_capacity = v.battery.thermal.as_ref().map(|t| {
        t.heat_capacity_j_per_k
            .unwrap_or_else(|| t.specific_heat_j_per_kg_k.unwrap() * cells.mass_kg * s * p)
    });
    let voc_at = |soc: f64| {
        s * match &v.battery.ocv {
            None => cells.voltage_v,
            Some(o) => match (&o.soc_pct, &o.voltage_v) {
                (Some(x), Some(y)) => interp(x, y, soc),
                _ => {
                    let x: Vec<f64> = (0..21).map(|i| i as f64 * 5.0).collect();
                    interp(&x, &LIFEPO4_OCV_V, soc) * cells.voltage_v / 3.2
                }
            },
        }
    };
    let r_at = |soc: f64, temp: f64| {
        s / p
            * match &v.battery.resistance {
                None => cells.resistance_ohm,
                Some(r) => {
                    // Along the state of charge in every row, then across the rows.
                    let rows: Vec<f64> = r
                        .resistance_ohm
                        .iter()
                        .map(|row| interp(&r.soc_pct, row, soc))
                        .collect();
                    interp(&r.temperature_c, &rows, temp)
                }
            }
    };
    let i_dis_max = cells.max_discharge_current_a * p;
    let i_chg_max = cells.max_charge_current_a * p;
    let enforce = v.limits.mode == LimitMode::Enforce;
    let loss = |t: f64, w: f64| {
        mo.constant_loss_w
            + match map {
                None => {
                    mo.k_c_w_per_nm2 * t * t
                        + mo.k_i_w_s_per_rad * w
                        + mo.k_w_w_s3_per_rad3 * w * w * w
                }
                Some(map) => {
                    let e = map.eta(t, w * 30.0 / std::f64::consts::PI);
                    let p_mech = t * w;
                    if p_mech >= 0.0 {
                        p_mech / e - p_mech
                    } else {
                        -p_mech * (1.0 - e)
                    }
                }
            }
    };
    let brake_max = v.road.adhesion_coefficient * m * G;
    // The driven axle's largest force for tyre forces `f_x` in all (positive driving), found
    // by iterating the load transfer N = static + (F_x − F_roll)·h/L to its fixed point.
    let axle_grip = |f_x: f64, f_roll: f64, braking: bool| -> f64 {
        let Some(ax) = &v.axles else {
            return f64::INFINITY;
        };
        let mu = v.road.adhesion_coefficient;
        let w = m * G;
        let (l, a, hgt) = (ax.wheelbase_m, ax.cg_to_front_axle_m, ax.cg_height_m);
        let normal = |fx: f64| match ax.driven {
            DrivenAxle::Rear => w * a / l + (fx - f_roll) * hgt / l,
            DrivenAxle::Front => w * (l - a) / l - (fx - f_roll) * hgt / l,
            DrivenAxle::All => w,
        };
        if braking {
            return (mu * normal(f_x)).max(0.0);
        }
        let mut f = 0.0;
        for _ in 0..200 {
            f = (mu * normal(f)).max(0.0);
        }
        f
    };

    let (t0, t_end) = (c.time_s[0], c.time_s[c.len() - 1]);
    let n = ((t_end - t0) / h).round() as usize;
    let mut seg = 0;
    let mut target_at = |t: f64| {
        while seg + 2 < c.len() && c.time_s[seg + 1] <= t {
            seg += 1;
        }
        let (ta, tb) = (c.time_s[seg], c.time_s[seg + 1]);
        let (va, vb) = (c.speed_mps[seg], c.speed_mps[seg + 1]);
        va + (vb - va) * ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
    };

    let altitude_at = |t: f64| match &c.altitude_m {
        Some(alt) => {
            let k = c.time_s.partition_point(|&x| x <= t).clamp(1, c.len() - 1);
            let f = ((t - c.time_s[k - 1]) / (c.time_s[k] - c.time_s[k - 1])).clamp(0.0, 1.0);
            alt[k - 1] + (alt[k] - alt[k - 1]) * f
        }
        None => v.ambient.altitude_m,
    };

    let mut speed = c.speed_mps[0];
    let (mut e_j, mut i_hi, mut i_lo, mut dist) = (0.0, 0.0f64, 0.0f64, 0.0);
    for k in 0..n {
        let t = t0 + (k + 1) as f64 * h;
        let goal = target_at(t);
        if shifting {
            let rpm = speed * rpm_per_mps(gear);
            if rpm > v.gearbox.upshift_rpm.unwrap() && gear < v.gearbox.ratios.len() {
                gear += 1;
                shifts += 1;
            } else if rpm < v.gearbox.downshift_rpm.unwrap() && gear > 1 {
                gear -= 1;
                shifts += 1;
            }
        }
        let ratio = gear_ratio(gear);
        let m_inertial = inertial(ratio);
        let v_top = w_max * r_w / ratio;
        let w = speed * ratio / r_w;
        let voc = voc_at(soc);
        let r_int = r_at(soc, temp_c);
        let current =
            |p_w: f64| (voc - (voc * voc - 4.0 * r_int * p_w).max(0.0).sqrt()) / (2.0 * r_int);
        let moving = speed > 0.0 || goal > 0.0;
        let f_roll = if moving {
            v.road.rolling_coefficient * m * G
        } else {
            0.0
        };
        let road =
            0.5 * rho_at(altitude_at(t - h)) * v.body.drag_coefficient * area * speed * speed
                + f_roll;
        let mut battery = |i: f64| {
            e_j += (voc - r_int * i) * i * h;
            soc -= i * h / capacity_as * 100.0;
            if let (Some(th), Some(cap)) = (&v.battery.thermal, heat_capacity) {
                temp_c += h
                    * (r_int * i * i - (temp_c - ambient_c) / th.thermal_resistance_k_per_w)
                    / cap;
            }
        };
        if speed <= 0.0 && goal <= 0.0 {
            let p_w = aux_w
                + if mo.constant_loss_at_standstill {
                    mo.constant_loss_w
                } else {
                    0.0
                };
            let i = current(p_w);
            battery(i);
            i_hi = i_hi.max(i);
            continue;
        }
        let u = (v.driver.kp_per_mps * (goal - speed)).clamp(-1.0, 1.0);
        let (mut torque, mut friction) = if u >= 0.0 {
            let grip = axle_grip(0.0, f_roll, false);
            (u * t_max(w).min(grip * r_w / (eta * ratio)), 0.0)
        } else {
            let demand = -u * brake_max;
            let request = if speed >= v.brakes.regen_cutoff_speed_mps {
                regen_share * demand
            } else {
                0.0
            };
            let limit = (mo.regen_torque_fraction * t_max(w) * ratio / (eta * r_w))
                .min(axle_grip(-demand, f_roll, true));
            let regen = request.min(limit);
            (-regen * eta * r_w / ratio, demand - regen)
        };
        let wheel = |torque: f64| {
            if torque >= 0.0 {
                torque * eta * ratio / r_w
            } else {
                torque / eta * ratio / r_w
            }
        };
        // The top speed: no more torque than holds it.
        if torque > 0.0 && speed + h * (wheel(torque) - road - friction) / m_inertial > v_top {
            let hold =
                ((v_top - speed) * m_inertial / h + road + friction).max(0.0) * r_w / (eta * ratio);
            torque = torque.min(hold);
        }
        let p_of = |torque: f64| torque * w + loss(torque, w) + aux_w;
        if enforce {
            // Bisect the torque onto the current limit (slow, and independent of the quadratic).
            let over = |torque: f64| {
                let i = current(p_of(torque));
                if torque > 0.0 {
                    i > i_dis_max
                } else {
                    i < -i_chg_max
                }
            };
            if torque != 0.0 && over(torque) {
                let (mut ok, mut bad) = (0.0, torque);
                for _ in 0..60 {
                    let mid = 0.5 * (ok + bad);
                    if over(mid) {
                        bad = mid;
                    } else {
                        ok = mid;
                    }
                }
                if torque < 0.0 {
                    friction += wheel(ok) - wheel(torque);
                }
                torque = ok;
            }
        }
        let i = current(p_of(torque));
        battery(i);
        i_hi = i_hi.max(i);
        i_lo = i_lo.min(i);
        let next = speed + h * (wheel(torque) - road - friction) / m_inertial;
        let next = next.max(0.0);
        dist += 0.5 * (speed + next) * h;
        speed = next;
    }
    Ref {
        battery_net_kwh: e_j / 3.6e6,
        max_discharge_a: i_hi,
        max_charge_a: -i_lo,
        distance_km: dist / 1000.0,
        final_temperature_c: temp_c,
        shifts,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn forward(v: &Vehicle, c: &Cycle, regen_share: f64) -> Summary {
    let opts = SimOptions {
        regen_share: Some(regen_share),
        ..SimOptions::default()
    };
    simulate_summary(v, c, &opts).unwrap()
}

#[test]
fn forward_model_agrees_with_a_fine_step_reference() {
    let v = new_defaults();
    for (name, share) in [
        ("udds", 0.5),
        ("hwfet", 0.8),
        ("us06", 0.8),
        ("wltc2", 0.5),
        ("kathmandu", 0.5),
    ] {
        let c = Cycle::load(name).unwrap();
        let f = forward(&v, &c, share);
        let r = reference(&v, &c, share, 1e-3);
        eprintln!(
            "{name}: energy {:.4} vs {:.4} kWh, discharge {:.1} vs {:.1} A, charge {:.1} vs {:.1} A, {:.3} vs {:.3} km",
            f.energy.battery_net_kwh, r.battery_net_kwh, f.max_discharge_current_a, r.max_discharge_a,
            f.max_regen_current_a, r.max_charge_a, f.distance_km, r.distance_km
        );
        assert!(
            rel(f.energy.battery_net_kwh, r.battery_net_kwh) < 0.01,
            "{name} energy"
        );
        assert!(
            rel(f.max_discharge_current_a, r.max_discharge_a) < 0.015,
            "{name} discharge"
        );
        assert!(
            rel(f.max_regen_current_a, r.max_charge_a) < 0.04,
            "{name} charge"
        );
        assert!(rel(f.distance_km, r.distance_km) < 0.002, "{name} distance");
    }
}

#[test]
fn results_do_not_depend_on_the_cycles_step() {
    let v = new_defaults();
    for name in ["udds", "hwfet", "us06", "kathmandu"] {
        let c = Cycle::load(name).unwrap();
        let own = forward(&v, &c, 0.8);
        for step in [0.1, 0.05] {
            let fine = forward(&v, &resample(&c, step).unwrap(), 0.8);
            eprintln!(
                "{name} at {step} s: energy {:.4} vs {:.4} kWh, discharge {:.1} vs {:.1} A, charge {:.1} vs {:.1} A",
                own.energy.battery_net_kwh, fine.energy.battery_net_kwh, own.max_discharge_current_a,
                fine.max_discharge_current_a, own.max_regen_current_a, fine.max_regen_current_a
            );
            let e = rel(own.energy.battery_net_kwh, fine.energy.battery_net_kwh);
            assert!(e < 0.01, "{name} {step} s: energy {e}");
            let d = rel(own.max_discharge_current_a, fine.max_discharge_current_a);
            assert!(d < 0.01, "{name} {step} s: discharge {d}");
            let g = rel(own.max_regen_current_a, fine.max_regen_current_a);
            assert!(g < 0.01, "{name} {step} s: charge {g}");
        }
    }
}

#[test]
fn the_backward_difference_inflates_the_quasi_static_energy() {
    // docs/validation.md: Table 10's 2867 Wh against the analysis's 2872.1 Wh on HWFET is the
    // backward difference (v_k − v_{k−1})/Δt paired with v_k, not the trace's length. The
    // converged integral of the same quasi-static power over the linearly interpolated trace
    // (constant acceleration in each interval, 1000 midpoints per interval) is 2866.13 Wh on
    // HWFET, 1992.37 Wh on UDDS and 2229.78 Wh on WLTC-2 (this integral, also written in Python
    // over cycles/*.csv, gives the same to 0.01 Wh).
    let v = Vehicle::default_study();
    let m = v.mass_kg();
    let area = v.frontal_area_m2();
    let force = |s: f64, a: f64| {
        0.5 * v.body.air_density_kg_m3 * v.body.drag_coefficient * area * s * s
            + if s > 0.0 {
                v.road.rolling_coefficient * m * 9.80665
            } else {
                0.0
            }
            + m * a.max(0.0)
    };
    for (name, converged_wh, inflation_pct) in [
        ("hwfet", 2866.13, 0.21),
        ("udds", 1992.37, 2.53),
        ("wltc2", 2229.78, 0.76),
    ] {
        let c = Cycle::load(name).unwrap();
        let mut e = 0.0;
        for i in 0..c.len() - 1 {
            let dt = c.time_s[i + 1] - c.time_s[i];
            let a = (c.speed_mps[i + 1] - c.speed_mps[i]) / dt;
            for j in 0..1000 {
                let s = c.speed_mps[i] + a * dt * (j as f64 + 0.5) / 1000.0;
                e += (force(s, a) * s).max(0.0) * dt / 1000.0;
            }
        }
        let e_wh = e / 3600.0;
        assert!((e_wh - converged_wh).abs() < 0.01, "{name}: {e_wh}");
        let backward = drivecycle_sim::analyze(&v, &c).traction_energy_wh;
        let pct = (backward / e_wh - 1.0) * 100.0;
        assert!((pct - inflation_pct).abs() < 0.01, "{name}: {pct} %");
    }
}
#[test]
fn forward_model_converges_to_the_reference_as_its_step_shrinks() {
    // At 0.1 s the brake application is where the two differ most (the driver's braking loop,
    // kp·φ·m·g / m = 5 × 0.7 × 9.81 = 34 s⁻¹, is faster than the step); at 5 ms the forward
    // model lands on the reference: its equations are the same, only the step differs.
    let mut v = new_defaults();
    v.solver.max_step_s = 0.005;
    // Every sample split to 5 ms: the adaptive sub-steps would stop short of that.
    v.solver.power_step_kw = 0.0;
    for (name, share) in [("kathmandu", 0.5), ("udds", 0.5)] {
        let c = Cycle::load(name).unwrap();
        let f = forward(&v, &c, share);
        let r = reference(&v, &c, share, 2e-4);
        eprintln!(
            "{name} at 5 ms: energy {:.4} vs {:.4} kWh, discharge {:.1} vs {:.1} A, charge {:.1} vs {:.1} A",
            f.energy.battery_net_kwh, r.battery_net_kwh, f.max_discharge_current_a, r.max_discharge_a,
            f.max_regen_current_a, r.max_charge_a
        );
        assert!(
            rel(f.energy.battery_net_kwh, r.battery_net_kwh) < 0.001,
            "{name}"
        );
        assert!(
            rel(f.max_discharge_current_a, r.max_discharge_a) < 0.002,
            "{name}"
        );
        assert!(rel(f.max_regen_current_a, r.max_charge_a) < 0.005, "{name}");
    }
}

/// The study's Frontier with every optional model on (values an engineer would guess for this
/// pickup; none is the study's): LiFePO4 voltage curve, resistance over state of charge and
/// temperature, lumped thermal model, wheel and rotor inertia, five gears shifted at 1500 and
/// 4500 rpm, rear-axle adhesion, barometric air at 1400 m (Kathmandu) and 30 °C, and an HVAC
/// load of 1333 W at 30 °C.
fn every_model() -> Vehicle {
    let mut v = new_defaults();
    common::every_optional_model(&mut v);
    if let Some(t) = v.battery.thermal.as_mut() {
        t.start_temperature_c = Some(20.0);
    }
    v.validate().unwrap();
    v
}

/// A map shaped like an induction motor's: poor at light load and low speed, 93 % at best.
fn test_map() -> RefMap {
    let speed_rpm: Vec<f64> = (0..=6).map(|i| 1000.0 * i as f64).collect();
    let torque_nm: Vec<f64> = (0..=8).map(|j| 25.0 * j as f64).collect();
    let efficiency_pct = torque_nm
        .iter()
        .map(|t| {
            speed_rpm
                .iter()
                .map(|n| {
                    let e = 93.0 - 15.0 * (-t / 30.0).exp() - 12.0 * (-n / 800.0).exp();
                    (e * 10.0).round() / 10.0
                })
                .collect()
        })
        .collect();
    RefMap {
        speed_rpm,
        torque_nm,
        efficiency_pct,
    }
}

fn check(name: &str, f: &Summary, r: &Ref, charge_tol: f64) {
    eprintln!(
        "{name}: energy {:.4} vs {:.4} kWh, discharge {:.1} vs {:.1} A, charge {:.1} vs {:.1} A, \
         {:.3} vs {:.3} km, {:.3} vs {:.3} °C, {} vs {} shifts",
        f.energy.battery_net_kwh,
        r.battery_net_kwh,
        f.max_discharge_current_a,
        r.max_discharge_a,
        f.max_regen_current_a,
        r.max_charge_a,
        f.distance_km,
        r.distance_km,
        f.final_cell_temperature_c,
        r.final_temperature_c,
        f.gear_shifts,
        r.shifts
    );
    assert!(
        rel(f.energy.battery_net_kwh, r.battery_net_kwh) < 0.01,
        "{name} energy"
    );
    assert!(
        rel(f.max_discharge_current_a, r.max_discharge_a) < 0.015,
        "{name} discharge"
    );
    assert!(
        rel(f.max_regen_current_a, r.max_charge_a) < charge_tol,
        "{name} charge"
    );
    assert!(rel(f.distance_km, r.distance_km) < 0.002, "{name} distance");
}

#[test]
fn every_optional_model_agrees_with_the_reference() {
    let v = every_model();
    for (name, share) in [("udds", 0.5), ("hwfet", 0.8), ("us06", 0.8)] {
        let c = Cycle::load(name).unwrap();
        let f = forward(&v, &c, share);
        let r = reference(&v, &c, share, 1e-3);
        check(name, &f, &r, 0.04);
        // Heating: the rise above the start within 2 % (explicit Euler against the exact
        // exponential, and the step's current against the 1 ms currents).
        let (rise_f, rise_r) = (
            f.final_cell_temperature_c - 20.0,
            r.final_temperature_c - 20.0,
        );
        assert!(rel(rise_f, rise_r) < 0.02, "{name}: {rise_f} vs {rise_r} K");
        assert!(f.gear_shifts > 0, "{name}");
        assert!(
            (f.gear_shifts as f64 - r.shifts as f64).abs() <= 2.0 + 0.02 * r.shifts as f64,
            "{name}: shifts"
        );
    }
}

#[test]
fn the_adhesion_limit_agrees_with_the_reference_on_a_slippery_road() {
    // φ = 0.35 (wet or packed snow): rear-axle grip caps 2nd-gear traction and regeneration.
    let mut v = every_model();
    v.road.adhesion_coefficient = 0.35;
    v.gearbox.shift = ShiftStrategy::Fixed;
    v.gearbox.upshift_rpm = None;
    v.gearbox.downshift_rpm = None;
    for (name, share) in [("us06", 0.8), ("udds", 0.8)] {
        let c = Cycle::load(name).unwrap();
        let f = forward(&v, &c, share);
        let r = reference(&v, &c, share, 1e-3);
        assert!(f.time_at_adhesion_limit_s > 0.0, "{name}");
        check(name, &f, &r, 0.04);
    }
}

#[test]
fn a_motor_efficiency_map_agrees_with_the_reference() {
    let map = test_map();
    let dir = std::env::temp_dir().join(format!("drivecycle-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("motor.csv");
    std::fs::write(&path, map.csv()).unwrap();
    let mut v = new_defaults();
    v.motor.efficiency_map_csv = Some(path.display().to_string());
    v.load_efficiency_map(std::path::Path::new("")).unwrap();
    for (name, share) in [
        ("udds", 0.5),
        ("hwfet", 0.8),
        ("us06", 0.8),
        ("kathmandu", 0.5),
    ] {
        let c = Cycle::load(name).unwrap();
        let f = forward(&v, &c, share);
        let r = reference_with(&v, &c, share, 1e-3, Some(&map));
        // Kathmandu's charge peak is the brake application faster than the 0.1 s step (see
        // the top of this file): 4.2 % low with this map.
        check(name, &f, &r, if name == "kathmandu" { 0.05 } else { 0.04 });
    }
    // Enforced limits with a map: the fitted torque holds the charge current at 200 A.
    let f = forward(&v, &Cycle::load("us06").unwrap(), 1.0);
    assert!(f.max_regen_current_a <= 200.0 + 1e-6 && f.max_regen_current_a > 199.0);
    std::fs::remove_dir_all(&dir).ok();
}
