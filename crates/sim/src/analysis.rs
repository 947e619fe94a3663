//! Quasi-static analysis: what the cycle asks of the motor in each gear (the study's sections
//! 3.5–3.7 and 4.1–4.2, Tables 6–10).
//!
//! The demand is the road load of section 3.3 at the wheels referred to the motor through the
//! overall ratio, T = F·r/G (the study's eq. 3.3 writes P where it means F), with no driveline
//! loss, as the study's tables were made. Section 3.6's rule: while the cycle decelerates the
//! inertial force is taken as zero, but the motor still overcomes drag, rolling and grade, and
//! nothing is regenerated.
//!
//! Acceleration is the backward difference a_k = (v_k − v_{k−1}) / (t_k − t_{k−1}), paired with
//! the speed v_k at the end of the interval: of forward, backward and central differences it is
//! the only one that reproduces both peak powers the study prints (HWFET 28.5 kW, WLTC class 2
//! 23.24 kW); it is also what a Simulink derivative block fed by a 1 Hz table produces.

use drivecycle_cycle::{Cycle, KMH_PER_MPS};
use serde::Serialize;

use crate::components::Body;
use crate::vehicle::{Vehicle, RADPS_PER_RPM};

/// Vehicle speed at a motor speed in one gear (the study's Table 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct GearSpeeds {
    /// Gear, 1-based.
    pub gear: u8,
    /// Gearbox × axle.
    pub overall_ratio: f64,
    /// Vehicle speed at the motor's maximum speed, km/h.
    pub speed_at_max_rpm_kmh: f64,
    /// Vehicle speed at the motor's base speed, km/h.
    pub speed_at_base_rpm_kmh: f64,
}

/// Table 6 for a vehicle: v = 2πN/60 · r/G for each gear.
pub fn gear_speeds(v: &Vehicle) -> Vec<GearSpeeds> {
    let r = v.wheel.radius_m;
    (1..=v.gearbox.ratios.len())
        .filter_map(|g| {
            let gear = u8::try_from(g).ok()?;
            let ratio = v.overall_ratio(gear)?;
            let at = |rpm: f64| rpm * RADPS_PER_RPM * r / ratio * KMH_PER_MPS;
            Some(GearSpeeds {
                gear,
                overall_ratio: ratio,
                speed_at_max_rpm_kmh: at(v.motor.max_speed_rpm),
                speed_at_base_rpm_kmh: at(v.motor.base_speed_rpm),
            })
        })
        .collect()
}

/// Which motor limit a gear exceeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Limit {
    /// Torque above the motor's peak torque.
    Torque,
    /// Power above the motor's peak power.
    Power,
    /// Motor speed above its maximum.
    Speed,
}

impl Limit {
    /// A word for tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Limit::Torque => "torque",
            Limit::Power => "power",
            Limit::Speed => "speed",
        }
    }
}

/// The worst excursion outside the motor envelope in one gear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Violation {
    /// Which limit.
    pub limit: Limit,
    /// The cycle time where the demand is furthest beyond it, s.
    pub time_s: f64,
    /// The demand there (N·m, kW or rpm).
    pub value: f64,
    /// The limit (N·m, kW or rpm).
    pub allowed: f64,
}

/// What the cycle asks of the motor in one gear.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct GearDemand {
    /// Gear, 1-based.
    pub gear: u8,
    /// Gearbox × axle.
    pub overall_ratio: f64,
    /// Largest motor torque, N·m (Tables 7–9).
    pub max_torque_nm: f64,
    /// When it occurs, s.
    pub max_torque_time_s: f64,
    /// Highest motor speed, rpm.
    pub max_motor_speed_rpm: f64,
    /// Motor limits exceeded, in the order speed, torque, power (empty: inside the envelope).
    pub violations: Vec<Violation>,
}

/// The quasi-static demand of one cycle.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Analysis {
    /// Cycle name.
    pub cycle: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Distance, km.
    pub distance_km: f64,
    /// Largest traction force, N.
    pub max_traction_force_n: f64,
    /// Peak traction power, kW (Table 10's figures of section 4.2.1).
    pub peak_power_kw: f64,
    /// When it occurs, s.
    pub peak_power_time_s: f64,
    /// Positive traction energy at the wheels, Wh (Table 10).
    pub traction_energy_wh: f64,
    /// Traction energy per km, Wh/km (Table 10 in kWh/km × 1000).
    pub wh_per_km: f64,
    /// Per gear.
    pub gears: Vec<GearDemand>,
}

/// Quasi-static traction force at sample `i`, N, and the step that ends there, s: the road load
/// plus the inertial force while accelerating (none while decelerating, section 3.6), with the
/// acceleration as the backward difference (v_i − v_{i−1})/Δt, the one that reproduces the
/// study's peak powers.
fn demand_at(body: &Body, cycle: &Cycle, i: usize) -> (f64, f64) {
    let (t, s) = (&cycle.time_s, &cycle.speed_mps);
    let v_i = s[i];
    let (a, dt) = if i == 0 {
        (0.0, 0.0)
    } else {
        let dt = t[i] - t[i - 1];
        ((v_i - s[i - 1]) / dt, dt)
    };
    let grade = cycle
        .grade
        .as_ref()
        .and_then(|g| g.get(i).copied())
        .unwrap_or(body.default_grade);
    let load = body.road_load(v_i, grade, v_i > 0.0);
    (load.total_n() + body.inertial_mass_kg * a.max(0.0), dt)
}

/// The quasi-static traction force at every sample of the cycle, N (what Tables 7–10 are made
/// from); the motor torque it asks for in a gear is F·r/G.
pub fn traction_force_n(v: &Vehicle, cycle: &Cycle) -> Vec<f64> {
    let body = Body::new(v);
    let n = cycle.time_s.len().min(cycle.speed_mps.len());
    (0..n).map(|i| demand_at(&body, cycle, i).0).collect()
}

/// Analyses one cycle for every gear of the vehicle.
pub fn analyze(v: &Vehicle, cycle: &Cycle) -> Analysis {
    let body = Body::new(v);
    let t = &cycle.time_s;
    let s = &cycle.speed_mps;
    let n = t.len().min(s.len());
    let mut f_max = 0.0f64;
    let mut f_max_i = 0usize;
    let mut p_max = 0.0f64;
    let mut p_max_i = 0usize;
    let mut energy_j = 0.0;
    let mut v_max = 0.0f64;
    let mut v_max_i = 0usize;
    for (i, &v_i) in s.iter().enumerate().take(n) {
        let (f, dt) = demand_at(&body, cycle, i);
        let p = f * v_i;
        if f > f_max {
            f_max = f;
            f_max_i = i;
        }
        if p > p_max {
            p_max = p;
            p_max_i = i;
        }
        if v_i > v_max {
            v_max = v_i;
            v_max_i = i;
        }
        energy_j += p.max(0.0) * dt;
    }
    let distance_km = cycle.distance_m() / 1000.0;
    let r = v.wheel.radius_m;
    let t_peak = v.motor.peak_torque_nm;
    let p_peak_w = v.motor.peak_power_kw * 1000.0;
    let time = |i: usize| t.get(i).copied().unwrap_or(0.0);
    let gears = (1..=v.gearbox.ratios.len())
        .filter_map(|g| {
            let gear = u8::try_from(g).ok()?;
            let ratio = v.overall_ratio(gear)?;
            let mut violations = Vec::new();
            let rpm_max = v_max * ratio / r / RADPS_PER_RPM;
            if rpm_max > v.motor.max_speed_rpm {
                violations.push(Violation {
                    limit: Limit::Speed,
                    time_s: time(v_max_i),
                    value: rpm_max,
                    allowed: v.motor.max_speed_rpm,
                });
            }
            let torque_max = f_max * r / ratio;
            if torque_max > t_peak {
                violations.push(Violation {
                    limit: Limit::Torque,
                    time_s: time(f_max_i),
                    value: torque_max,
                    allowed: t_peak,
                });
            }
            if p_max > p_peak_w {
                violations.push(Violation {
                    limit: Limit::Power,
                    time_s: time(p_max_i),
                    value: p_max / 1000.0,
                    allowed: p_peak_w / 1000.0,
                });
            }
            Some(GearDemand {
                gear,
                overall_ratio: ratio,
                max_torque_nm: torque_max,
                max_torque_time_s: time(f_max_i),
                max_motor_speed_rpm: rpm_max,
                violations,
            })
        })
        .collect();
    Analysis {
        cycle: cycle.name.clone(),
        duration_s: cycle.duration_s(),
        distance_km,
        max_traction_force_n: f_max,
        peak_power_kw: p_max / 1000.0,
        peak_power_time_s: time(p_max_i),
        traction_energy_wh: energy_j / 3600.0,
        wh_per_km: if distance_km > 0.0 {
            energy_j / 3600.0 / distance_km
        } else {
            0.0
        },
        gears,
    }
}

/// A vehicle's per-gear analysis on several cycles (`drivecycle analyze`): the speed in each
/// gear, each cycle's demand, and the gear to couple in.
#[derive(Debug, Clone, Serialize)]
pub struct GearReport {
    /// The vehicle's name.
    pub vehicle: String,
    pub gear_speeds: Vec<GearSpeeds>,
    pub cycles: Vec<Analysis>,
    pub recommendation: GearChoice,
}

/// [`analyze`] on every cycle, [`gear_speeds`] and [`recommend_gear`] from them.
pub fn gear_report(v: &Vehicle, cycles: &[Cycle]) -> GearReport {
    let analyses: Vec<Analysis> = cycles.iter().map(|c| analyze(v, c)).collect();
    GearReport {
        vehicle: v.name.clone(),
        gear_speeds: gear_speeds(v),
        recommendation: recommend_gear(&analyses),
        cycles: analyses,
    }
}

/// The gear to couple the motor in, and why.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct GearChoice {
    /// The highest gear (lowest ratio) inside the envelope on every cycle; `None` if none is.
    pub gear: Option<u8>,
    /// The next higher gear, the first cycle that rules it out and the first limit it exceeds.
    pub decided_by: Option<Decider>,
    /// One sentence for people.
    pub reason: String,
}

/// What rules out the next higher gear.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Decider {
    /// The gear ruled out.
    pub gear: u8,
    /// The cycle that rules it out.
    pub cycle: String,
    /// How.
    pub violation: Violation,
}

fn unit(l: Limit) -> &'static str {
    match l {
        Limit::Torque => "N·m",
        Limit::Power => "kW",
        Limit::Speed => "rpm",
    }
}

/// Chooses the gear: the highest gear whose torque, power and speed stay inside the motor
/// envelope on every analysed cycle.
pub fn recommend_gear(analyses: &[Analysis]) -> GearChoice {
    let n_gears = analyses.iter().map(|a| a.gears.len()).min().unwrap_or(0);
    let fails = |g: usize| -> Option<(String, Violation)> {
        analyses.iter().find_map(|a| {
            a.gears
                .get(g)
                .and_then(|d| d.violations.first().map(|v| (a.cycle.clone(), *v)))
        })
    };
    // The envelope check is not monotone in the ratio (a low gear over-speeds, a high gear
    // runs out of torque), so every gear is checked.
    let best = (0..n_gears).rev().find(|&g| fails(g).is_none());
    let gear_no = |g: usize| u8::try_from(g + 1).unwrap_or(u8::MAX);
    match best {
        Some(g) => {
            let decided_by = if g + 1 < n_gears {
                fails(g + 1).map(|(cycle, violation)| Decider {
                    gear: gear_no(g + 1),
                    cycle,
                    violation,
                })
            } else {
                None
            };
            let reason = match &decided_by {
                Some(d) => format!(
                    "gear {} is the highest gear inside the motor envelope on every cycle; gear {} \
                     fails on {}: {} {:.1} {} > {:.1} {} at t = {} s",
                    g + 1,
                    d.gear,
                    d.cycle,
                    d.violation.limit.as_str(),
                    d.violation.value,
                    unit(d.violation.limit),
                    d.violation.allowed,
                    unit(d.violation.limit),
                    d.violation.time_s
                ),
                None => format!(
                    "gear {} (the top gear) is inside the motor envelope on every cycle",
                    g + 1
                ),
            };
            GearChoice {
                gear: Some(gear_no(g)),
                decided_by,
                reason,
            }
        }
        None => GearChoice {
            gear: None,
            decided_by: None,
            reason: "no gear keeps the motor inside its envelope on every cycle".into(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The study truncates Table 6 to two decimals (114.0197 → 114.01, 216.637 → 216.63,
    /// 27.188 → 27.18); rounding would print 114.02, 216.64, 27.19.
    fn trunc2(x: f64) -> f64 {
        (x * 100.0 + 1e-9).floor() / 100.0
    }

    #[test]
    fn table_6_to_the_printed_digits() {
        let rows = gear_speeds(&Vehicle::default_study());
        let table6 = [
            (11.786, 65.25, 27.18),
            (6.745, 114.01, 47.5),
            (4.6505, 165.37, 68.90),
            (3.55, 216.63, 90.26),
            (2.982, 257.90, 107.45),
        ];
        assert_eq!(rows.len(), 5);
        for (r, (g, vmax, vbase)) in rows.iter().zip(table6) {
            assert!((r.overall_ratio - g).abs() < 1e-9);
            assert_eq!(trunc2(r.speed_at_max_rpm_kmh), vmax, "{r:?}");
            assert_eq!(trunc2(r.speed_at_base_rpm_kmh), vbase, "{r:?}");
        }
    }

    fn bundled(name: &str) -> Cycle {
        drivecycle_cycle::bundled(name).unwrap().load().unwrap()
    }

    fn within(got: f64, want: f64, pct: f64) -> bool {
        ((got - want) / want).abs() * 100.0 <= pct
    }

    #[test]
    fn table_7_hwfet_torque_within_1_pct() {
        let a = analyze(&Vehicle::default_study(), &bundled("hwfet"));
        for (g, want) in a.gears.iter().zip([67.0, 117.0, 169.0, 222.0, 264.0]) {
            assert!(within(g.max_torque_nm, want, 1.0), "{g:?} vs {want}");
        }
    }

    #[test]
    fn table_10_hwfet_row_within_1_pct() {
        let a = analyze(&Vehicle::default_study(), &bundled("hwfet"));
        assert!(within(a.traction_energy_wh, 2867.0, 1.0), "{a:?}");
        assert!(within(a.peak_power_kw, 28.5, 1.0), "{a:?}");
        // Wh/km over the bundled 16.507 km (the study divides by its misprinted 16.45 km).
        assert!(within(a.wh_per_km, 2867.0 / 16.507, 1.0), "{}", a.wh_per_km);
    }

    #[test]
    fn wltc2_peak_power_within_1_pct_and_table_8_within_5_pct() {
        let a = analyze(&Vehicle::default_study(), &bundled("wltc2"));
        assert!(within(a.peak_power_kw, 23.24, 1.0), "{}", a.peak_power_kw);
        for (g, want) in a.gears.iter().zip([49.0, 86.0, 125.0, 163.0, 194.0]) {
            assert!(within(g.max_torque_nm, want, 5.0), "{g:?} vs {want}");
        }
    }

    #[test]
    fn gear_choice_names_the_deciding_cycle_and_limit() {
        let v = Vehicle::default_study();
        let a = [
            analyze(&v, &bundled("hwfet")),
            analyze(&v, &bundled("wltc2")),
        ];
        let c = recommend_gear(&a);
        // Section 4.1.3: on HWFET the highest usable gear is 3rd; 4th needs 222 N·m > 200.
        assert_eq!(c.gear, Some(3), "{c:?}");
        let d = c.decided_by.unwrap();
        assert_eq!((d.gear, d.cycle.as_str()), (4, "hwfet"));
        assert_eq!(d.violation.limit, Limit::Torque);
        // 1st gear over-speeds on HWFET: 96.4 km/h > 65.25 km/h at 6000 rpm.
        assert_eq!(a[0].gears[0].violations[0].limit, Limit::Speed);
    }

    #[test]
    fn the_force_series_is_what_the_tables_are_made_from() {
        let v = Vehicle::default_study();
        let c = drivecycle_cycle::Cycle::load("hwfet").unwrap();
        let f = traction_force_n(&v, &c);
        assert_eq!(f.len(), c.len());
        let a = analyze(&v, &c);
        let f_max = f.iter().copied().fold(0.0, f64::max);
        assert_eq!(f_max, a.max_traction_force_n);
        // Table 7, gear 2: 117 N·m (66.7/116.6/… in ours) is F_max·r/G.
        let g2 = &a.gears[1];
        assert!((f_max * v.wheel.radius_m / g2.overall_ratio - g2.max_torque_nm).abs() < 1e-9);
    }
}
