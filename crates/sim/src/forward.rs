//! The forward model (the study's section 3.9): a driver follows the cycle through the motor,
//! driveline, brakes and battery, one step per cycle sample or, with `solver.max_step_s`,
//! several equal sub-steps per sample.
//!
//! Each step runs from sample k to k+1 (any step length: 0.5 s, 1 s, 20 Hz) in component
//! steps, as FASTSim 3 splits its vehicle: driver (pedal), motor (torque, envelope, speed
//! limit), battery (window and limits), brakes (standstill), then the step's powers. Forces are taken at
//! the speed at the start of the step and powers at the step's mean speed, so that the kinetic
//! energy change of a step equals the work of the forces on it exactly, and the energy balance
//! closes to rounding. The loop allocates nothing: per-step records go to a caller's sink (a
//! preallocated `Vec`, or nothing at all for sweeps).

use drivecycle_cycle::{Cycle, KMH_PER_MPS};
use serde::Serialize;

use crate::components::{
    within, Battery, BatteryStep, Body, Brakes, Driveline, Driver, LossModel, Motor, Plant,
    RoadLoad,
};
use crate::vehicle::{
    air_density_kg_m3, AirDensity, DrivenAxle, LimitMode, ShiftStrategy, Vehicle, RADPS_PER_RPM,
};
use crate::SimError;

/// Choices for one run that override the vehicle file. With the `clap` feature, `sim`'s
/// `--gear` and `--regen-share` (the caller says whether to keep the steps).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SimOptions {
    /// Gear to run in (overrides gearbox.selected_gear).
    #[cfg_attr(feature = "clap", arg(long))]
    pub gear: Option<u8>,
    /// Share of braking asked of the motor, 0–1 (overrides brakes.regen_share).
    #[cfg_attr(feature = "clap", arg(long, value_name = "SHARE"))]
    pub regen_share: Option<f64>,
    /// Keep the per-step records (`SimResult::steps`); off for sweeps.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub record_steps: bool,
}

/// The state at the end of one step; power, torque and current are the step's values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Step {
    /// Time at the end of the step, s.
    pub time_s: f64,
    /// Cycle speed, km/h.
    pub target_speed_kmh: f64,
    /// Vehicle speed, km/h.
    pub speed_kmh: f64,
    /// Gear.
    pub gear: u8,
    /// Motor speed, rpm.
    pub motor_speed_rpm: f64,
    /// Motor torque, N·m (negative: regenerating).
    pub torque_nm: f64,
    /// Motor shaft power T·ω, kW.
    pub motor_power_kw: f64,
    /// Motor loss, kW.
    pub motor_loss_kw: f64,
    /// Battery terminal power, kW (negative: charging).
    pub battery_power_kw: f64,
    /// Battery current, A (negative: charging).
    pub current_a: f64,
    /// Terminal voltage, V.
    pub terminal_voltage_v: f64,
    /// State of charge, %.
    pub soc_pct: f64,
    /// Energy out of the battery terminals so far, kWh.
    pub energy_out_kwh: f64,
    /// Energy recovered by regenerative braking so far, kWh.
    pub energy_regen_kwh: f64,
    /// Energy into the battery terminals so far (charging by regeneration), kWh; the net energy
    /// so far is `energy_out_kwh - energy_in_kwh`. Kept in memory only (not serialised), so
    /// the step tables' columns stay as they are.
    #[serde(skip)]
    pub energy_in_kwh: f64,
    /// Open-circuit voltage over the step (read at its start), V.
    pub open_circuit_voltage_v: f64,
    /// Cell temperature at the end of the step, °C (the ambient temperature without
    /// `[battery.thermal]`).
    pub cell_temperature_c: f64,
}

/// Where the energy went over a run, kWh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct EnergyFlows {
    /// Net energy at the battery terminals (out − in).
    pub battery_net_kwh: f64,
    /// Energy out of the terminals.
    pub battery_out_kwh: f64,
    /// Energy into the terminals.
    pub battery_in_kwh: f64,
    /// Heat in the battery's internal resistance.
    pub battery_loss_kwh: f64,
    /// Energy recovered by regenerative braking: shaft power absorbed less the copper loss it
    /// adds (what the run saves against the same run without regeneration).
    pub regen_kwh: f64,
    /// Positive wheel energy from the motor (traction).
    pub traction_kwh: f64,
    /// Wheel energy absorbed by the motor (regenerative braking at the wheels).
    pub wheel_regen_kwh: f64,
    /// Motor losses.
    pub motor_loss_kwh: f64,
    /// Driveline losses.
    pub driveline_loss_kwh: f64,
    /// Auxiliary load.
    pub aux_kwh: f64,
    /// Demand the battery could not meet (depleted or full), at the terminals.
    pub unserved_kwh: f64,
    /// Aerodynamic drag.
    pub aero_kwh: f64,
    /// Rolling resistance.
    pub rolling_kwh: f64,
    /// Climbing (negative downhill).
    pub grade_kwh: f64,
    /// Friction brakes.
    pub friction_brake_kwh: f64,
    /// Kinetic energy at the end minus at the start.
    pub kinetic_change_kwh: f64,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Summary {
    /// Vehicle name.
    pub vehicle: String,
    /// Cycle name.
    pub cycle: String,
    /// Gear used (with a shift strategy, the gear the run started in).
    pub gear: u8,
    /// Regeneration share used.
    pub regen_share: f64,
    /// Cycle duration, s.
    pub duration_s: f64,
    /// Distance the cycle asks for, km.
    pub cycle_distance_km: f64,
    /// Distance driven, km.
    pub distance_km: f64,
    /// Energy flows.
    pub energy: EnergyFlows,
    /// Regenerated (electrical) energy as a share of what the run would have drawn without it:
    /// regen / (battery net + regen), %.
    pub regen_share_of_consumption_pct: f64,
    /// Net battery energy per km driven, Wh/km.
    pub wh_per_km: f64,
    /// State of charge at the start, %.
    pub soc_start_pct: f64,
    /// State of charge at the end, %.
    pub soc_final_pct: f64,
    /// Range by the study's section 3.10: (SoC_max − SoC_min)/(SoC_start − SoC_end) × distance,
    /// km (`None` when the state of charge did not drop).
    pub range_soc_km: Option<f64>,
    /// Range on the usable pack energy (window × nominal energy) at this run's Wh/km, km.
    pub range_energy_km: Option<f64>,
    /// Largest discharge current, A.
    pub max_discharge_current_a: f64,
    /// Largest charge (regeneration) current, A.
    pub max_regen_current_a: f64,
    /// Pack's discharge current limit, A, for comparison.
    pub pack_max_discharge_current_a: f64,
    /// Time above the pack's discharge current limit, s.
    pub time_over_current_limit_s: f64,
    /// Pack's charge current limit, A, for comparison.
    pub pack_max_charge_current_a: f64,
    /// Time above the pack's charge current limit (charging harder than it allows), s.
    pub time_over_charge_current_limit_s: f64,
    /// Whether the limits were enforced (`limits.mode = "enforce"`) or only reported.
    pub limits_enforced: bool,
    /// Battery terminal power limit out, kW (`None`: no power limit in the vehicle file).
    pub battery_discharge_power_limit_kw: Option<f64>,
    /// Battery terminal power limit in, kW (`None`: none).
    pub battery_charge_power_limit_kw: Option<f64>,
    /// Time above the discharge power limit, s.
    pub time_over_discharge_power_limit_s: f64,
    /// Time above the charge power limit, s.
    pub time_over_charge_power_limit_s: f64,
    /// Largest motor speed, rpm.
    pub max_motor_speed_rpm: f64,
    /// The motor's highest speed, rpm, for comparison.
    pub motor_max_speed_rpm: f64,
    /// Time with the motor above its highest speed, s.
    pub time_over_motor_speed_limit_s: f64,
    /// Time the motor's speed limit cut the torque or the friction brakes held the vehicle
    /// at it, s.
    pub time_at_motor_speed_limit_s: f64,
    /// Lowest terminal voltage, V.
    pub min_terminal_voltage_v: f64,
    /// Largest motor shaft power, kW.
    pub peak_motor_power_kw: f64,
    /// Largest regenerating shaft power, kW (as a magnitude).
    pub peak_regen_power_kw: f64,
    /// Largest battery terminal power, kW.
    pub peak_battery_power_kw: f64,
    /// Largest power into the battery terminals, kW (as a magnitude).
    pub peak_battery_charge_power_kw: f64,
    /// Largest motor torque, N·m.
    pub max_torque_nm: f64,
    /// Most negative (regenerating) motor torque, N·m.
    pub min_torque_nm: f64,
    /// Largest motor loss, kW.
    pub max_motor_loss_kw: f64,
    /// Smallest motor loss, kW.
    pub min_motor_loss_kw: f64,
    /// Time with the accelerator at the motor's torque limit, s.
    pub time_at_torque_limit_s: f64,
    /// Time the regeneration asked for exceeded the motor's regenerative limit, s.
    pub time_at_regen_limit_s: f64,
    /// Time the battery's state-of-charge window limited the motor, s.
    pub time_battery_limited_s: f64,
    /// Time the driven axle's adhesion limited traction or regeneration, s (0 without
    /// `[axles]`).
    pub time_at_adhesion_limit_s: f64,
    /// Gear changes (0 with a fixed gear).
    pub gear_shifts: u32,
    /// Highest cell temperature, °C.
    pub max_cell_temperature_c: f64,
    /// Cell temperature at the end, °C.
    pub final_cell_temperature_c: f64,
    /// First time the battery reached its lowest state of charge, s.
    pub depleted_at_s: Option<f64>,
    /// Largest |cycle speed − vehicle speed|, km/h.
    pub max_speed_error_kmh: f64,
    /// RMS of the speed error over the samples, km/h.
    pub rms_speed_error_kmh: f64,
    /// Time with the speed error beyond ±2 km/h, s.
    pub time_outside_2kmh_s: f64,
}

/// A run: its summary and, when asked for, its steps (the first is the start state).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SimResult {
    /// Totals and extremes.
    pub summary: Summary,
    /// One record per cycle sample (empty unless `record_steps`).
    pub steps: Vec<Step>,
}

/// Runs the vehicle on the cycle.
pub fn simulate(v: &Vehicle, cycle: &Cycle, opts: &SimOptions) -> Result<SimResult, SimError> {
    let mut steps = Vec::new();
    let summary = if opts.record_steps {
        steps.reserve_exact(cycle.len());
        run(v, cycle, opts, |s| steps.push(s))?
    } else {
        run(v, cycle, opts, |_| {})?
    };
    Ok(SimResult { summary, steps })
}

/// Runs the vehicle on the cycle keeping only the summary (no per-step storage).
pub fn simulate_summary(
    v: &Vehicle,
    cycle: &Cycle,
    opts: &SimOptions,
) -> Result<Summary, SimError> {
    run(v, cycle, opts, |_| {})
}

/// Running extremes and sums.
struct Acc {
    e: EnergyFlows,
    distance_m: f64,
    max_i: f64,
    min_i: f64,
    over_i_s: f64,
    over_chg_i_s: f64,
    over_p_dis_s: f64,
    over_p_chg_s: f64,
    min_v: f64,
    max_pm: f64,
    min_pm: f64,
    max_pt: f64,
    min_pt: f64,
    max_t: f64,
    min_t: f64,
    max_loss: f64,
    min_loss: f64,
    max_w: f64,
    over_w_s: f64,
    t_torque: f64,
    t_regen: f64,
    t_batt: f64,
    t_speed: f64,
    t_adhesion: f64,
    max_temp: f64,
    kinetic_j: f64,
    /// Σ terminal power × dt, J.
    battery_net_j: f64,
    /// Σ wheel power × dt, J.
    wheel_j: f64,
    /// Σ shaft power × dt, J.
    shaft_j: f64,
    depleted: Option<f64>,
    max_err: f64,
    sq_err: f64,
    t_out: f64,
}

const J_PER_KWH: f64 = 3.6e6;

/// `*m = m.max(x)` for a running extreme that is never NaN: a NaN `x` leaves it, as with
/// `f64::max`, but in one `maxsd` rather than `f64::max`'s NaN-checking sequence (a dozen
/// extremes a step: 6 % of the loop's instructions).
#[inline(always)]
fn raise(m: &mut f64, x: f64) {
    if x > *m {
        *m = x;
    }
}

/// `*sum += x` for a sum that grows in few steps (a time over a limit, unserved energy): out of
/// line, so that the loop branches past it rather than loading, adding zero and storing every
/// step. Skipping a zero leaves the sum as adding it would (a sum that starts at +0 and adds
/// nothing but ±0 and nonzero values is never −0).
#[cold]
#[inline(never)]
fn add_seldom(sum: &mut f64, x: f64) {
    *sum += x;
}

/// `*m = m.min(x)` for a running extreme that is never NaN (see [`raise`]).
#[inline(always)]
fn lower(m: &mut f64, x: f64) {
    if x < *m {
        *m = x;
    }
}

/// A value counts as over a limit only beyond rounding (an enforced limit lands on it).
const OVER: f64 = 1.0 + 1e-9;

/// The limits a run is reported against (whether or not they are enforced), SI, each already
/// widened by rounding (`OVER`).
#[derive(Clone, Copy)]
struct Reported {
    /// Whether the vehicle file gives a power limit (else both are ∞).
    power_limited: bool,
    i_dis_a: f64,
    i_chg_a: f64,
    p_dis_w: f64,
    p_chg_w: f64,
    w_max_radps: f64,
}

/// One gear's driveline and what depends on it.
#[derive(Clone, Copy)]
struct Gear {
    dl: Driveline,
    /// δ·m plus the wheels' and the rotor's inertia at this ratio, kg.
    inertial_mass_kg: f64,
    /// Vehicle speed at the motor's highest speed in this gear, m/s.
    v_top_mps: f64,
}

/// The driven axle's normal load: N = static + (F_x − F_roll)·transfer, where F_x is the sum
/// of the tyres' longitudinal forces (positive driving) and F_roll the rolling resistance; the
/// adhesion coefficient times N bounds the driven axle's force.
#[derive(Clone, Copy)]
struct Adhesion {
    mu: f64,
    /// Static share of the weight on the driven axle (b/L rear, a/L front... 1 for all).
    static_share: f64,
    /// ∂N/∂F_x: h/L rear, −h/L front, 0 all wheels.
    transfer: f64,
}

impl Adhesion {
    /// Largest driving force of the driven axle, N, on `weight_normal_n` = m·g·cos θ: solves
    /// F = μ·(share·W + (F − F_roll)·t).
    #[inline]
    fn traction_n(&self, weight_normal_n: f64, rolling_n: f64) -> f64 {
        let n0 = self.static_share * weight_normal_n - rolling_n * self.transfer;
        (self.mu * n0 / (1.0 - self.mu * self.transfer)).max(0.0)
    }

    /// Largest braking force of the driven axle, N, while the tyres brake with `brake_n` in
    /// all: μ·(share·W − (B + F_roll)·t).
    #[inline]
    fn braking_n(&self, weight_normal_n: f64, rolling_n: f64, brake_n: f64) -> f64 {
        (self.mu * (self.static_share * weight_normal_n - (brake_n + rolling_n) * self.transfer))
            .max(0.0)
    }
}

/// The components of one run, wired.
struct Powertrain {
    body: Body,
    motor: Motor,
    dl: Driveline,
    brakes: Brakes,
    battery: Battery,
    driver: Driver,
    aux_w: f64,
    inertial_mass_kg: f64,
    inv_m_i: f64,
    /// Vehicle speed at the motor's highest speed in this gear, m/s.
    v_top_mps: f64,
    /// The friction brakes keep the motor from overspeeding (limits enforced).
    hold_top_speed: bool,
    /// Every gear, 1st first.
    gears: Vec<Gear>,
    /// The gear in use (1-based).
    gear: u8,
    /// Shift up above, down below these motor speeds, rad/s (None: a fixed gear).
    shift_radps: Option<(f64, f64)>,
    /// The driven axle's adhesion limit, with `[axles]`.
    adhesion: Option<Adhesion>,
}

/// The vehicle's speed over one step as a function of wheel forces.
#[derive(Clone, Copy)]
struct Dynamics {
    speed: f64,
    /// dt / inertial mass, s/kg.
    h: f64,
    drag_n: f64,
    road_n: f64,
    dl: Driveline,
}

impl Dynamics {
    #[inline]
    fn next(&self, torque_nm: f64, friction_n: f64) -> f64 {
        self.speed
            + self.h * (self.dl.wheel_force_n(torque_nm) - self.drag_n - friction_n - self.road_n)
    }

    /// Motor speed at the step's mean vehicle speed when it ends at `v_next`, rad/s.
    #[inline]
    fn w_avg(&self, v_next: f64) -> f64 {
        self.dl
            .motor_speed_radps(0.5 * (self.speed + v_next.max(0.0)))
    }
}

/// Motor torque and friction brake force for one step, and which limits acted.
#[derive(Clone, Copy, Default)]
struct Actuation {
    torque_nm: f64,
    friction_n: f64,
    v_next: f64,
    w_avg: f64,
    at_torque_limit: bool,
    at_regen_limit: bool,
    at_speed_limit: bool,
    at_adhesion_limit: bool,
    battery_limited: bool,
}

/// A motor loss and the torque and speed it is for (their bits: the same inputs exactly).
#[derive(Clone, Copy)]
struct LossAt {
    at: (u64, u64),
    loss_w: f64,
}

/// One step's outcome.
#[derive(Clone, Copy)]
struct StepOut {
    a: Actuation,
    saturated: bool,
    load: RoadLoad,
    rolling_n: f64,
    v_avg: f64,
    p_mech: f64,
    loss: f64,
    p_wheel: f64,
    p_demand: f64,
    p_term: f64,
    b: BatteryStep,
}

impl Powertrain {
    /// The powertrain in `gear`, which stays fixed when `fixed` (else the file's strategy).
    fn new(v: &Vehicle, gear: u8, fixed: bool, regen_share: f64) -> Self {
        let body = Body::new(v);
        let motor = Motor::new(v);
        let mut brakes = Brakes::new(v);
        brakes.regen_share = regen_share;
        let r2 = v.wheel.radius_m * v.wheel.radius_m;
        let gears: Vec<Gear> = (1..=v.gearbox.ratios.len())
            .filter_map(|g| {
                let ratio = v.overall_ratio(u8::try_from(g).ok()?)?;
                let dl = Driveline::new(v, ratio);
                Some(Gear {
                    dl,
                    inertial_mass_kg: body.inertial_mass_kg
                        + (v.driveline.wheel_inertia_kg_m2
                            + v.driveline.motor_inertia_kg_m2 * ratio * ratio)
                            / r2,
                    v_top_mps: dl.vehicle_speed_mps(motor.max_speed_radps),
                })
            })
            .collect();
        let shift_radps = match (v.gearbox.shift, fixed) {
            (ShiftStrategy::Speed, false) => Some((
                v.gearbox.upshift_rpm.unwrap_or(f64::INFINITY) * RADPS_PER_RPM,
                v.gearbox.downshift_rpm.unwrap_or(0.0) * RADPS_PER_RPM,
            )),
            _ => None,
        };
        let adhesion = v.axles.as_ref().map(|ax| {
            let h_l = ax.cg_height_m / ax.wheelbase_m;
            let a_l = ax.cg_to_front_axle_m / ax.wheelbase_m;
            let (static_share, transfer) = match ax.driven {
                DrivenAxle::Rear => (a_l, h_l),
                DrivenAxle::Front => (1.0 - a_l, -h_l),
                DrivenAxle::All => (1.0, 0.0),
            };
            Adhesion {
                mu: v.road.adhesion_coefficient,
                static_share,
                transfer,
            }
        });
        let first = gears
            .get(usize::from(gear).saturating_sub(1))
            .copied()
            .unwrap_or(Gear {
                dl: Driveline::new(v, f64::NAN),
                inertial_mass_kg: f64::NAN,
                v_top_mps: f64::NAN,
            });
        Powertrain {
            body,
            motor,
            dl: first.dl,
            brakes,
            battery: Battery::new(v),
            driver: Driver::new(v),
            aux_w: v.aux_power_w(),
            inertial_mass_kg: first.inertial_mass_kg,
            inv_m_i: 1.0 / first.inertial_mass_kg,
            v_top_mps: first.v_top_mps,
            hold_top_speed: v.limits.mode == LimitMode::Enforce,
            gears,
            gear,
            shift_radps,
            adhesion,
        }
    }

    /// Puts the gearbox in `gear` (1-based, one that exists).
    fn engage(&mut self, gear: u8) {
        if let Some(g) = self.gears.get(usize::from(gear).saturating_sub(1)) {
            self.gear = gear;
            self.dl = g.dl;
            self.inertial_mass_kg = g.inertial_mass_kg;
            self.inv_m_i = 1.0 / g.inertial_mass_kg;
            self.v_top_mps = g.v_top_mps;
        }
    }

    /// The shift strategy at the start of a step at `speed`: at most one gear up or down.
    /// Returns whether it shifted.
    #[inline]
    fn shift(&mut self, speed: f64) -> bool {
        let Some((up, down)) = self.shift_radps else {
            return false;
        };
        let w = self.dl.motor_speed_radps(speed);
        let n = self.gears.len();
        if w > up && usize::from(self.gear) < n {
            self.engage(self.gear + 1);
            true
        } else if w < down && self.gear > 1 {
            self.engage(self.gear - 1);
            true
        } else {
            false
        }
    }

    /// One step of `dt` from `speed` towards the cycle speed `goal` at its end.
    #[inline(always)]
    fn step<const EXT: bool>(&mut self, speed: f64, goal: f64, dt: f64, grade: f64) -> StepOut {
        let standstill = speed <= 0.0 && goal <= 0.0;
        let moving = !standstill;
        let load = self.body.road_load(speed, grade, moving);
        let d = Dynamics {
            speed,
            h: dt * self.inv_m_i,
            drag_n: self.dl.drag_n(moving),
            road_n: load.total_n(),
            dl: self.dl,
        };
        if EXT {
            self.battery.refresh();
        }
        let w0 = self.dl.motor_speed_radps(speed);
        let mut t_env0 = self.motor.max_torque_below_top_nm(w0);
        let mut adhesion_bound = false;
        let mut weight_normal_n = 0.0;
        if let Some(ad) = self.adhesion.as_ref().filter(|_| EXT) {
            weight_normal_n = self.body.weight_n / (1.0 + grade * grade).sqrt();
            // The tyres' driving force: the wheel force less the driveline's drag.
            let f = ad.traction_n(weight_normal_n, load.rolling_n) + d.drag_n;
            let t_adh = self.dl.drive_torque_for_force_nm(f);
            if t_adh < t_env0 {
                t_env0 = t_adh;
                adhesion_bound = true;
            }
        }
        let (pedal, saturated) = if standstill {
            (0.0, false)
        } else {
            self.driver_step(goal, dt, t_env0, &d)
        };
        let mut a = self.motor_step::<EXT>(pedal, w0, t_env0, weight_normal_n, load.rolling_n, &d);
        if EXT {
            a.at_adhesion_limit |= adhesion_bound && a.at_torque_limit;
        }
        let (p_dis_max, p_chg_max, asked) = self.battery_limit::<EXT>(&mut a, dt, &d);
        let rolling_n = self.brakes_step(&mut a, load.rolling_n, dt, &d);

        // Powers over the step.
        let v_avg = 0.5 * (speed + a.v_next);
        let p_mech = a.torque_nm * a.w_avg;
        // The loss the battery check read, unless it or the brakes moved the torque or the
        // speed since (a FASTSim motor's loss is a table lookup and three divisions).
        let mut loss = if asked.at == (a.torque_nm.to_bits(), a.w_avg.to_bits()) {
            asked.loss_w
        } else {
            self.motor.loss_w_in::<EXT>(a.torque_nm, a.w_avg)
        };
        if standstill {
            loss += self.motor.standstill_loss_w() - self.motor.constant_w;
        }
        let p_elec = p_mech + loss;
        let p_wheel = (self.dl.wheel_force_n(a.torque_nm) - d.drag_n) * v_avg;
        let p_demand = p_elec + self.aux_w;
        let (p_term, b) = self.deliver::<EXT>(p_demand, p_dis_max, p_chg_max, dt);
        StepOut {
            a,
            saturated,
            load,
            rolling_n,
            v_avg,
            p_mech,
            loss,
            p_wheel,
            p_demand,
            p_term,
            b,
        }
    }

    /// A step standing still on level or rising ground (`at_rest`): `step` with no pedal,
    /// no torque and no motion, in a fraction of its work (UDDS stands still for 18 % of its
    /// samples). The same values `step` gives but for the brakes' holding force on a hill,
    /// which does no work and is left at zero, and for `step`'s battery check, which reads the
    /// motor's loss before its standstill share is taken off and so can flag a limit that the
    /// standing vehicle's demand does not reach.
    #[inline(always)]
    fn idle_step<const EXT: bool>(&mut self, dt: f64, idle_loss_w: f64) -> StepOut {
        if EXT {
            self.battery.refresh();
        }
        // No torque for the battery to cut (`battery_limited` stays false): a demand it cannot
        // meet is counted as unserved, and as battery-limited time, from `p_term` below.
        let a = Actuation::default();
        let (p_dis_max, p_chg_max) = self.battery.power_limits_w(dt);
        let loss = idle_loss_w + (self.motor.standstill_loss_w() - self.motor.constant_w);
        let p_demand = loss + self.aux_w;
        let (p_term, b) = self.deliver::<EXT>(p_demand, p_dis_max, p_chg_max, dt);
        StepOut {
            a,
            saturated: false,
            load: RoadLoad::default(),
            rolling_n: 0.0,
            v_avg: 0.0,
            p_mech: 0.0,
            loss,
            p_wheel: 0.0,
            p_demand,
            p_term,
            b,
        }
    }

    /// Battery: what it can deliver of `p_demand` within its limits out and in, W, for the
    /// step, and the step itself (heating the pack when that model is on).
    #[inline(always)]
    fn deliver<const EXT: bool>(
        &mut self,
        p_demand: f64,
        p_dis_max: f64,
        p_chg_max: f64,
        dt: f64,
    ) -> (f64, BatteryStep) {
        let p_term = within(p_demand, -p_chg_max, p_dis_max);
        let b = self.battery.step(p_term, dt);
        if EXT {
            self.battery.heat(b.loss_w, dt);
        }
        (p_term, b)
    }

    /// Driver: the pedal for the step, and whether it saturated.
    #[inline(always)]
    fn driver_step(&self, goal: f64, dt: f64, t_env0: f64, d: &Dynamics) -> (f64, bool) {
        let plant = Plant {
            dt_s: dt,
            h_s_per_kg: d.h,
            road_n: d.road_n,
            offset_n: -d.drag_n,
            slope_up_n: self.dl.wheel_force_n(t_env0),
            slope_down_n: self.brakes.max_force_n,
        };
        self.driver.pedal(goal, d.speed, &plant)
    }

    /// Motor: pedal → torque (and the friction share of a brake demand), the envelope at the
    /// step's mean speed, and the speed limit (the torque that ends the step at the motor's
    /// highest speed, so the torque holds there rather than switching on and off).
    #[inline(always)]
    fn motor_step<const EXT: bool>(
        &self,
        pedal: f64,
        w0: f64,
        t_env0: f64,
        weight_normal_n: f64,
        rolling_n: f64,
        d: &Dynamics,
    ) -> Actuation {
        let mut a = Actuation::default();
        if pedal >= 0.0 {
            a.torque_nm = pedal * t_env0;
            a.at_torque_limit = pedal >= 1.0;
        } else {
            let demand = -pedal * self.brakes.max_force_n;
            let request = self.brakes.regen_request_n(demand, d.speed);
            let mut limit = -self.dl.wheel_force_n(-self.motor.regen_limit_nm(w0));
            a.at_regen_limit = request > limit;
            if let Some(ad) = self.adhesion.as_ref().filter(|_| EXT) {
                let grip = ad.braking_n(weight_normal_n, rolling_n, demand);
                if grip < limit {
                    limit = grip;
                    a.at_adhesion_limit = request > grip;
                }
            }
            let regen_n = request.min(limit);
            a.torque_nm = self.dl.regen_torque_for_force_nm(regen_n);
            a.friction_n = demand - regen_n;
        }
        a.v_next = d.next(a.torque_nm, a.friction_n);
        if a.torque_nm > 0.0 {
            // The power limit at the step's mean motor speed (the envelope was read at its start),
            // read only when the torque may be over it.
            let w_avg = d.w_avg(a.v_next);
            if !self.motor.surely_within_envelope(a.torque_nm, w_avg) {
                let lim = self.motor.max_torque_below_top_nm(w_avg);
                if a.torque_nm > lim {
                    a.torque_nm = lim;
                    a.at_torque_limit = true;
                    a.v_next = d.next(a.torque_nm, a.friction_n);
                }
            }
            if a.v_next > self.v_top_mps {
                let force = (self.v_top_mps - d.speed) / d.h + d.drag_n + a.friction_n + d.road_n;
                let hold = self.dl.drive_torque_for_force_nm(force.max(0.0));
                a.torque_nm = hold.min(a.torque_nm);
                a.at_speed_limit = true;
                a.v_next = d.next(a.torque_nm, a.friction_n);
            }
        }
        a.w_avg = d.w_avg(a.v_next);
        a
    }

    /// Battery: its window and (when enforced) its current and power limits cut the traction
    /// torque, or move regeneration it cannot take to the friction brakes. Returns the terminal
    /// power limits out and in, W, and the motor loss it read.
    #[inline(always)]
    fn battery_limit<const EXT: bool>(
        &self,
        a: &mut Actuation,
        dt: f64,
        d: &Dynamics,
    ) -> (f64, f64, LossAt) {
        let (p_dis_max, p_chg_max) = self.battery.power_limits_w(dt);
        let aux_w = self.aux_w;
        let asked = LossAt {
            at: (a.torque_nm.to_bits(), a.w_avg.to_bits()),
            loss_w: self.motor.loss_w_in::<EXT>(a.torque_nm, a.w_avg),
        };
        // `Motor::electrical_w_in`, with the loss kept.
        let p_want = a.torque_nm * a.w_avg + asked.loss_w + aux_w;
        if p_want > p_dis_max {
            a.battery_limited = true;
            if a.torque_nm > 0.0 {
                a.torque_nm =
                    self.motor
                        .fit_torque_nm_in::<EXT>(p_dis_max - aux_w, a.w_avg, a.torque_nm);
                a.v_next = d.next(a.torque_nm, a.friction_n);
                a.w_avg = d.w_avg(a.v_next);
            }
        } else if p_want < -p_chg_max && a.torque_nm < 0.0 {
            a.battery_limited = true;
            let new_torque =
                self.motor
                    .fit_torque_nm_in::<EXT>(-p_chg_max - aux_w, a.w_avg, a.torque_nm);
            // The friction brakes take what the motor no longer can: same total brake force.
            a.friction_n += self.dl.wheel_force_n(new_torque) - self.dl.wheel_force_n(a.torque_nm);
            a.torque_nm = new_torque;
        }
        (p_dis_max, p_chg_max, asked)
    }

    /// Brakes: with limits enforced they keep the motor from overspeeding (downhill); standing
    /// still, only as much friction (then rolling resistance) acts as stops the vehicle, and a
    /// remainder (a hill) is held by the brakes. Returns the rolling resistance that acted, N.
    #[inline(always)]
    fn brakes_step(&self, a: &mut Actuation, rolling_n: f64, dt: f64, d: &Dynamics) -> f64 {
        if self.hold_top_speed && a.v_next > self.v_top_mps && d.speed <= self.v_top_mps {
            a.friction_n += (a.v_next - self.v_top_mps) / d.h;
            a.v_next = self.v_top_mps;
            a.w_avg = d.w_avg(a.v_next);
            a.at_speed_limit = true;
        }
        let mut rolling_n = rolling_n;
        if a.v_next < 0.0 {
            let mut deficit = -a.v_next * self.inertial_mass_kg / dt;
            let cut = deficit.min(a.friction_n.max(0.0));
            a.friction_n -= cut;
            deficit -= cut;
            let cut = deficit.min(rolling_n);
            rolling_n -= cut;
            deficit -= cut;
            a.friction_n -= deficit;
            a.v_next = 0.0;
            a.w_avg = self.dl.motor_speed_radps(0.5 * d.speed);
        }
        rolling_n
    }
}

impl Acc {
    fn new(voc_v: f64) -> Self {
        Acc {
            e: EnergyFlows::default(),
            distance_m: 0.0,
            max_i: 0.0,
            min_i: 0.0,
            over_i_s: 0.0,
            over_chg_i_s: 0.0,
            over_p_dis_s: 0.0,
            over_p_chg_s: 0.0,
            min_v: voc_v,
            max_pm: 0.0,
            min_pm: 0.0,
            max_pt: 0.0,
            min_pt: 0.0,
            max_t: 0.0,
            min_t: 0.0,
            max_loss: f64::NEG_INFINITY,
            min_loss: f64::INFINITY,
            max_w: 0.0,
            over_w_s: 0.0,
            t_torque: 0.0,
            t_regen: 0.0,
            t_batt: 0.0,
            t_speed: 0.0,
            t_adhesion: 0.0,
            max_temp: f64::NEG_INFINITY,
            kinetic_j: 0.0,
            battery_net_j: 0.0,
            wheel_j: 0.0,
            shaft_j: 0.0,
            depleted: None,
            max_err: 0.0,
            sq_err: 0.0,
            t_out: 0.0,
        }
    }

    /// The lowest terminal voltage and the extremes of terminal power of a pack with a constant
    /// V_OC and R (no optional model acts, `EXT` false): V_OC − R·I falls and (V_OC − R·I)·I
    /// rises with the current up to the matched load, which the current never passes, so both
    /// take their extremes at the current's.
    fn battery_extremes(&mut self, b: &Battery) {
        let at = |i: f64| {
            let v = b.voc_v - b.r_ohm * i;
            (v, v * i)
        };
        (self.min_v, self.max_pt) = at(self.max_i);
        self.min_pt = at(self.min_i).1;
    }

    /// The sums kept as net values: what goes into the battery, what the wheels regenerate and
    /// what the driveline loses, J.
    fn finish_sums(&mut self) {
        let e = &mut self.e;
        e.battery_in_kwh = e.battery_out_kwh - self.battery_net_j;
        e.wheel_regen_kwh = e.traction_kwh - self.wheel_j;
        e.driveline_loss_kwh = self.shaft_j - self.wheel_j;
    }

    /// Adds one step of `dt` (totals in J until the end).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn add<const EXT: bool>(
        &mut self,
        s: &StepOut,
        moving: bool,
        dt: f64,
        w_end: f64,
        motor: &Motor,
        lim: &Reported,
        m_i: f64,
        v_start: f64,
        temperature_c: f64,
    ) {
        let b = &s.b;
        let e = &mut self.e;
        // What goes in is found at the end as out less net (`Acc::finish_sums`).
        e.battery_out_kwh += b.terminal_w.max(0.0) * dt;
        self.battery_net_j += b.terminal_w * dt;
        e.battery_loss_kwh += b.loss_w * dt;
        e.motor_loss_kwh += s.loss * dt;
        if s.p_term != s.p_demand {
            // Zero in all but the steps the battery cut.
            add_seldom(&mut e.unserved_kwh, (s.p_demand - s.p_term) * dt);
        }
        if EXT {
            raise(&mut self.max_temp, temperature_c);
        }
        raise(&mut self.max_i, b.current_a);
        lower(&mut self.min_i, b.current_a);
        if b.current_a > lim.i_dis_a {
            add_seldom(&mut self.over_i_s, dt);
        }
        if -b.current_a > lim.i_chg_a {
            add_seldom(&mut self.over_chg_i_s, dt);
        }
        if lim.power_limited {
            if b.terminal_w > lim.p_dis_w {
                add_seldom(&mut self.over_p_dis_s, dt);
            }
            if -b.terminal_w > lim.p_chg_w {
                add_seldom(&mut self.over_p_chg_s, dt);
            }
        }
        if EXT {
            // Without the optional models the pack's voltage and power are functions of its
            // current, found from the current's extremes at the end (`Acc::battery_extremes`).
            lower(&mut self.min_v, b.voltage_v);
            raise(&mut self.max_pt, b.terminal_w);
            lower(&mut self.min_pt, b.terminal_w);
        }
        raise(&mut self.max_loss, s.loss);
        lower(&mut self.min_loss, s.loss);
        if s.a.battery_limited || s.p_term != s.p_demand {
            add_seldom(&mut self.t_batt, dt);
        }
        if moving {
            self.add_motion::<EXT>(s, dt, w_end, motor, lim, m_i, v_start);
        }
    }

    /// The part of [`Acc::add`] that standing still leaves as it is: every term in it is a
    /// zero then (no torque, no speed), so skipping it changes no sum and no extreme.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn add_motion<const EXT: bool>(
        &mut self,
        s: &StepOut,
        dt: f64,
        w_end: f64,
        motor: &Motor,
        lim: &Reported,
        m_i: f64,
        v_start: f64,
    ) {
        let (a, v_avg) = (&s.a, s.v_avg);
        let e = &mut self.e;
        // Regenerated: the shaft power absorbed less the copper loss its torque adds, i.e. what
        // the battery saves against coasting with zero torque along the same trajectory (which
        // blending keeps): the study's "energy saved by regeneration" (section 4.8).
        if a.torque_nm < 0.0 {
            let regen_w = motor
                .regen_saving_w_in::<EXT>(a.torque_nm, a.w_avg)
                .max(0.0);
            e.regen_kwh += regen_w * dt;
        }
        if EXT {
            // A shift changes the inertial mass; in one gear the sum telescopes (`run_in`).
            self.kinetic_j += 0.5 * m_i * (a.v_next * a.v_next - v_start * v_start);
        }
        // Regenerated at the wheels and lost in the driveline are found at the end from the
        // net wheel and shaft energies (`Acc::finish_sums`).
        e.traction_kwh += s.p_wheel.max(0.0) * dt;
        self.wheel_j += s.p_wheel * dt;
        self.shaft_j += s.p_mech * dt;
        let step_m = v_avg * dt;
        e.aero_kwh += s.load.aero_n * step_m;
        e.rolling_kwh += s.rolling_n * step_m;
        if s.load.grade_n != 0.0 {
            e.grade_kwh += s.load.grade_n * step_m;
        }
        if a.friction_n != 0.0 {
            e.friction_brake_kwh += a.friction_n * step_m;
        }
        self.distance_m += step_m;
        if w_end > lim.w_max_radps {
            add_seldom(&mut self.over_w_s, dt);
        }
        raise(&mut self.max_w, w_end);
        raise(&mut self.max_pm, s.p_mech);
        lower(&mut self.min_pm, s.p_mech);
        raise(&mut self.max_t, a.torque_nm);
        lower(&mut self.min_t, a.torque_nm);
        if a.at_torque_limit {
            add_seldom(&mut self.t_torque, dt);
        }
        if a.at_regen_limit {
            add_seldom(&mut self.t_regen, dt);
        }
        if a.at_speed_limit {
            add_seldom(&mut self.t_speed, dt);
        }
        if a.at_adhesion_limit {
            add_seldom(&mut self.t_adhesion, dt);
        }
    }
}

/// What one (sub-)step of the loop reads and moves: the powertrain, the sums, the speed.
struct Sub<'a> {
    pt: &'a mut Powertrain,
    acc: &'a mut Acc,
    speed: &'a mut f64,
    shifts: &'a mut u32,
    /// The sample stands still on level or rising ground (see [`Powertrain::idle_step`]).
    at_rest: bool,
    grade: f64,
    idle_loss_w: f64,
    reported: &'a Reported,
}

impl Sub<'_> {
    /// One step of `h_dt` towards `goal`, ending at `end_s`: the step, its sums, the driver's
    /// state. Returns the step and the motor speed it ends at, rad/s.
    #[inline(always)]
    fn step<const EXT: bool>(&mut self, goal: f64, h_dt: f64, end_s: f64) -> (StepOut, f64) {
        let (pt, speed) = (&mut *self.pt, *self.speed);
        if EXT && pt.shift(speed) {
            *self.shifts += 1;
        }
        let s = if self.at_rest {
            pt.idle_step::<EXT>(h_dt, self.idle_loss_w)
        } else {
            pt.step::<EXT>(speed, goal, h_dt, self.grade)
        };
        let w_end = pt.dl.motor_speed_radps(s.a.v_next);
        self.acc.add::<EXT>(
            &s,
            !self.at_rest,
            h_dt,
            w_end,
            &pt.motor,
            self.reported,
            pt.inertial_mass_kg,
            speed,
            pt.battery.temperature_c,
        );
        if self.acc.depleted.is_none() && pt.battery.soc_pct <= pt.battery.soc_min_pct {
            self.acc.depleted = Some(end_s);
        }
        pt.driver.update(goal - s.a.v_next, h_dt, s.saturated);
        *self.speed = s.a.v_next;
        (s, w_end)
    }
}

/// Sub-steps for a sample of `dt` under `max_step_s` (0: none). A sample spent standing still
/// on level or rising ground is one step: nothing in it changes with the step. With
/// `power_step_w` > 0 a sample is split only as far as it takes for the wheel power the cycle
/// asks for (`p_change_w` across the sample) to change by at most that much per sub-step: a
/// step's powers are its mean's, so a sub-step misses the peak inside it by about half that.
#[inline]
fn substeps(max_step_s: f64, power_step_w: f64, dt: f64, at_rest: bool, p_change_w: f64) -> usize {
    if max_step_s > 0.0 && dt > max_step_s && !at_rest {
        // Most samples of an adaptive run: decided without `ceil`, a call into libm.
        if power_step_w > 0.0 && p_change_w <= power_step_w {
            return 1;
        }
        // A sample a hair longer than a multiple of the step is not split once more.
        let finest = (dt / max_step_s - 1e-9).ceil() as usize;
        if power_step_w > 0.0 {
            ((p_change_w / power_step_w).ceil() as usize).clamp(1, finest)
        } else {
            finest
        }
    } else {
        1
    }
}

/// The power step of a sample whose demand runs from `p0` to `p1` W in a cycle whose highest
/// traction and braking demands are `peak_w`: peaks need the fine steps, energy does not (a
/// step's mean power is second-order accurate), so away from the cycle's peak demand of the
/// sign (within 70 % of it) the steps are 8× coarser.
#[inline]
fn power_step_near(p0: f64, p1: f64, peak_w: (f64, f64), power_step_w: f64) -> f64 {
    let near_peak = p0.max(p1) >= 0.7 * peak_w.0 || p0.min(p1) <= 0.7 * peak_w.1;
    let coarse = if near_peak { 1.0 } else { 8.0 };
    power_step_w * coarse
}

/// The wheel power the trace asks for at the two ends of a sample from `from` to `goal` m/s
/// over `dt` s, at its one acceleration (the trace is linear between samples), W.
#[inline]
fn demand_w(body: &Body, m_i: f64, from: f64, goal: f64, dt: f64, grade: f64) -> (f64, f64) {
    let f_acc = m_i * (goal - from) / dt;
    let p = |v: f64| (f_acc + body.road_load(v, grade, true).total_n()) * v;
    (p(from), p(goal))
}

/// The step loop, generic over the per-step sink so the summary-only path compiles the record
/// away, and over whether any optional model that acts inside a step is on (`EXT`: the
/// battery's tables or thermal model, the axle's adhesion, shifting, a motor map), so that a
/// vehicle without them runs the study's loop with none of their checks.
fn run(
    v: &Vehicle,
    cycle: &Cycle,
    opts: &SimOptions,
    sink: impl FnMut(Step),
) -> Result<Summary, SimError> {
    let b = &v.battery;
    let ext = b.ocv.is_some()
        || b.resistance.is_some()
        || b.thermal.is_some()
        || v.axles.is_some()
        // Any loss model but the polynomial (a map, or one added later) needs the full loop.
        || !matches!(Motor::new(v).losses, LossModel::Polynomial)
        // FASTSim's motor replaces the polynomial too (its battery hooks work in either loop).
        || v.fastsim.is_some()
        || (v.gearbox.shift != ShiftStrategy::Fixed && opts.gear.is_none());
    // Sub-steps only with a solver step: at one step a sample, the loop has no sub-step code.
    match (ext, v.solver.max_step_s > 0.0) {
        (true, true) => run_in::<true, true>(v, cycle, opts, sink),
        (true, false) => run_in::<true, false>(v, cycle, opts, sink),
        (false, true) => run_in::<false, true>(v, cycle, opts, sink),
        (false, false) => run_in::<false, false>(v, cycle, opts, sink),
    }
}

fn run_in<const EXT: bool, const SUB: bool>(
    v: &Vehicle,
    cycle: &Cycle,
    opts: &SimOptions,
    mut sink: impl FnMut(Step),
) -> Result<Summary, SimError> {
    cycle.validate()?;
    v.validate()?;
    let gear = opts.gear.unwrap_or(v.gearbox.selected_gear);
    if v.overall_ratio(gear).is_none() {
        return Err(SimError::Request {
            message: format!(
                "gear {gear} does not exist; the gearbox has gears 1 to {}",
                v.gearbox.ratios.len()
            ),
        });
    }
    let mut vehicle_regen = v.brakes.regen_share;
    if let Some(r) = opts.regen_share {
        if !(0.0..=1.0).contains(&r) {
            return Err(SimError::Request {
                message: format!("regen share {r} is outside [0, 1]"),
            });
        }
        vehicle_regen = r;
    }

    let mut pt = Powertrain::new(v, gear, opts.gear.is_some(), vehicle_regen);
    let pack = v.pack();
    let kw_limit = |x: Option<f64>| x.map_or(f64::INFINITY, |k| k * 1000.0);
    let reported = Reported {
        power_limited: v.limits.max_discharge_power_kw.is_some()
            || v.limits.max_charge_power_kw.is_some(),
        i_dis_a: pack.max_discharge_current_a * OVER,
        i_chg_a: pack.max_charge_current_a * OVER,
        p_dis_w: kw_limit(v.limits.max_discharge_power_kw) * OVER,
        p_chg_w: kw_limit(v.limits.max_charge_power_kw) * OVER,
        w_max_radps: pt.motor.max_speed_radps * OVER,
    };
    let max_step_s = v.solver.max_step_s;
    let power_step_w = if max_step_s > 0.0 {
        v.solver.power_step_kw * 1000.0
    } else {
        0.0
    };
    // Barometric air density: ½·C_d·A times ρ at each sample's altitude.
    let half_cda = 0.5 * v.body.drag_coefficient * v.frontal_area_m2();
    let barometric = v.ambient.air_density == AirDensity::Barometric;
    let altitudes = cycle.altitude_m.as_deref().filter(|_| barometric);
    if barometric {
        pt.body.aero_n_per_mps2 =
            half_cda * air_density_kg_m3(v.ambient.altitude_m, v.ambient.temperature_c);
    }
    let mut shifts = 0u32;

    let t = &cycle.time_s;
    let target = &cycle.speed_mps;
    let grades = cycle.grade.as_deref();
    let n = t.len();

    // ½·C_d·A·ρ over sample k at its mean altitude, when the trace sets the density.
    let sample_aero = |k: usize| -> Option<f64> {
        let alt = altitudes?;
        let (a, b) = (alt.get(k)?, alt.get(k + 1)?);
        Some(half_cda * air_density_kg_m3(0.5 * (a + b), v.ambient.temperature_c))
    };

    // The highest traction and braking power the trace asks for, W (adaptive sub-steps), with
    // each sample's road load as the step loop will have it.
    let mut peak_w = (0.0f64, 0.0f64);
    let demand: Vec<(f64, f64)> = if SUB && power_step_w > 0.0 {
        let mut body = pt.body;
        (0..n - 1)
            .map(|k| {
                let grade = grades
                    .and_then(|g| g.get(k).copied())
                    .unwrap_or(pt.body.default_grade);
                if let Some(aero) = sample_aero(k) {
                    body.aero_n_per_mps2 = aero;
                }
                let (p0, p1) = demand_w(
                    &body,
                    pt.inertial_mass_kg,
                    target[k],
                    target[k + 1],
                    t[k + 1] - t[k],
                    grade,
                );
                // Only compared against below, so the sign of a zero does not matter.
                raise(&mut peak_w.0, p0);
                raise(&mut peak_w.0, p1);
                lower(&mut peak_w.1, p0);
                lower(&mut peak_w.1, p1);
                (p0, p1)
            })
            .collect()
    } else {
        Vec::new()
    };

    let mut speed = target[0];
    let mut acc = Acc::new(pt.battery.voc_v);
    sink(Step {
        time_s: t[0],
        target_speed_kmh: target[0] * KMH_PER_MPS,
        speed_kmh: speed * KMH_PER_MPS,
        gear,
        motor_speed_rpm: pt.dl.motor_speed_radps(speed) / RADPS_PER_RPM,
        terminal_voltage_v: pt.battery.voc_v,
        soc_pct: pt.battery.soc_pct,
        open_circuit_voltage_v: pt.battery.voc_v,
        cell_temperature_c: pt.battery.temperature_c,
        ..Step::default()
    });
    let err_limit = 2.0 / KMH_PER_MPS;
    // The motor's loss at zero torque and speed, which every step standing still draws.
    let idle_loss_w = pt.motor.loss_w_in::<EXT>(0.0, 0.0);

    // `Cycle::distance_m` on the way, term for term.
    let mut cycle_m = 0.0;
    for k in 0..n - 1 {
        let dt = t[k + 1] - t[k];
        let (from, goal) = (target[k], target[k + 1]);
        cycle_m += dt * 0.5 * (from + goal);
        let grade = grades
            .and_then(|g| g.get(k).copied())
            .unwrap_or(pt.body.default_grade);
        if let Some(aero) = sample_aero(k) {
            pt.body.aero_n_per_mps2 = aero;
        }
        let at_rest = speed <= 0.0 && from <= 0.0 && goal <= 0.0 && grade >= 0.0;
        let (p_change_w, step_w) = if SUB && power_step_w > 0.0 && !at_rest {
            let (p0, p1) = demand[k];
            (
                (p1 - p0).abs(),
                power_step_near(p0, p1, peak_w, power_step_w),
            )
        } else {
            (0.0, power_step_w)
        };
        let m = if SUB {
            substeps(max_step_s, step_w, dt, at_rest, p_change_w)
        } else {
            1
        };
        let mut sub = Sub {
            pt: &mut pt,
            acc: &mut acc,
            speed: &mut speed,
            shifts: &mut shifts,
            at_rest,
            grade,
            idle_loss_w,
            reported: &reported,
        };
        // One step a sample is the common case: a path of its own, with no sub-step counter,
        // interpolation or division (7 % of a study run's instructions went on them).
        let (s, w_end) = if m == 1 {
            sub.step::<EXT>(goal, dt, t[k + 1])
        } else {
            let h_dt = dt / m as f64;
            for j in 1..m {
                let sub_goal = from + (goal - from) * (j as f64 / m as f64);
                sub.step::<EXT>(sub_goal, h_dt, t[k] + h_dt * j as f64);
            }
            sub.step::<EXT>(goal, h_dt, t[k + 1])
        };

        // The sample's record: its end state and its last (sub-)step's values.
        let err = goal - speed;
        raise(&mut acc.max_err, err.abs());
        acc.sq_err += err * err;
        if err.abs() > err_limit {
            acc.t_out += dt;
        }
        sink(Step {
            time_s: t[k + 1],
            target_speed_kmh: goal * KMH_PER_MPS,
            speed_kmh: speed * KMH_PER_MPS,
            gear: pt.gear,
            motor_speed_rpm: w_end / RADPS_PER_RPM,
            torque_nm: s.a.torque_nm,
            motor_power_kw: s.p_mech / 1000.0,
            motor_loss_kw: s.loss / 1000.0,
            battery_power_kw: s.b.terminal_w / 1000.0,
            current_a: s.b.current_a,
            terminal_voltage_v: s.b.voltage_v,
            soc_pct: pt.battery.soc_pct,
            energy_out_kwh: acc.e.battery_out_kwh / J_PER_KWH,
            energy_regen_kwh: acc.e.regen_kwh / J_PER_KWH,
            energy_in_kwh: (acc.e.battery_out_kwh - acc.battery_net_j) / J_PER_KWH,
            open_circuit_voltage_v: pt.battery.voc_v,
            cell_temperature_c: pt.battery.temperature_c,
        });
    }

    if !EXT {
        // One gear: the kinetic energy's changes add up to the change over the run.
        acc.kinetic_j = 0.5 * pt.inertial_mass_kg * (speed * speed - target[0] * target[0]);
        acc.battery_extremes(&pt.battery);
    }
    acc.e.aux_kwh = pt.aux_w * (t[n - 1] - t[0]);
    acc.finish_sums();
    let mut e = acc.e;
    e.kinetic_change_kwh = acc.kinetic_j;
    for x in [
        &mut e.battery_out_kwh,
        &mut e.battery_in_kwh,
        &mut e.battery_loss_kwh,
        &mut e.regen_kwh,
        &mut e.traction_kwh,
        &mut e.wheel_regen_kwh,
        &mut e.motor_loss_kwh,
        &mut e.driveline_loss_kwh,
        &mut e.aux_kwh,
        &mut e.unserved_kwh,
        &mut e.aero_kwh,
        &mut e.rolling_kwh,
        &mut e.grade_kwh,
        &mut e.friction_brake_kwh,
        &mut e.kinetic_change_kwh,
    ] {
        *x /= J_PER_KWH;
    }
    e.battery_net_kwh = e.battery_out_kwh - e.battery_in_kwh;
    let distance_km = acc.distance_m / 1000.0;
    let soc_start = v.battery.soc_start_pct;
    let soc_final = pt.battery.soc_pct;
    let wh_per_km = if distance_km > 0.0 {
        e.battery_net_kwh * 1000.0 / distance_km
    } else {
        0.0
    };
    let window = v.battery.soc_max_pct - v.battery.soc_min_pct;
    let drop = soc_start - soc_final;
    let usable_kwh = window / 100.0 * pack.energy_kwh();
    let gross = e.battery_net_kwh + e.regen_kwh;
    let samples = n as f64;
    Ok(Summary {
        vehicle: v.name.clone(),
        cycle: cycle.name.clone(),
        gear,
        regen_share: vehicle_regen,
        duration_s: cycle.duration_s(),
        cycle_distance_km: cycle_m / 1000.0,
        distance_km,
        energy: e,
        regen_share_of_consumption_pct: if gross > 0.0 {
            100.0 * e.regen_kwh / gross
        } else {
            0.0
        },
        wh_per_km,
        soc_start_pct: soc_start,
        soc_final_pct: soc_final,
        range_soc_km: (drop > 0.0 && distance_km > 0.0).then(|| window / drop * distance_km),
        range_energy_km: (wh_per_km > 0.0).then(|| usable_kwh * 1000.0 / wh_per_km),
        max_discharge_current_a: acc.max_i,
        max_regen_current_a: -acc.min_i,
        pack_max_discharge_current_a: pack.max_discharge_current_a,
        time_over_current_limit_s: acc.over_i_s,
        pack_max_charge_current_a: pack.max_charge_current_a,
        time_over_charge_current_limit_s: acc.over_chg_i_s,
        limits_enforced: v.limits.mode == LimitMode::Enforce,
        battery_discharge_power_limit_kw: v.limits.max_discharge_power_kw,
        battery_charge_power_limit_kw: v.limits.max_charge_power_kw,
        time_over_discharge_power_limit_s: acc.over_p_dis_s,
        time_over_charge_power_limit_s: acc.over_p_chg_s,
        max_motor_speed_rpm: acc.max_w / RADPS_PER_RPM,
        motor_max_speed_rpm: v.motor.max_speed_rpm,
        time_over_motor_speed_limit_s: acc.over_w_s,
        time_at_motor_speed_limit_s: acc.t_speed,
        min_terminal_voltage_v: acc.min_v,
        peak_motor_power_kw: acc.max_pm / 1000.0,
        peak_regen_power_kw: -acc.min_pm / 1000.0,
        peak_battery_power_kw: acc.max_pt / 1000.0,
        peak_battery_charge_power_kw: -acc.min_pt / 1000.0,
        max_torque_nm: acc.max_t,
        min_torque_nm: acc.min_t,
        max_motor_loss_kw: acc.max_loss / 1000.0,
        min_motor_loss_kw: acc.min_loss / 1000.0,
        time_at_torque_limit_s: acc.t_torque,
        time_at_regen_limit_s: acc.t_regen,
        time_battery_limited_s: acc.t_batt,
        time_at_adhesion_limit_s: acc.t_adhesion,
        gear_shifts: shifts,
        max_cell_temperature_c: acc.max_temp.max(pt.battery.temperature_c),
        final_cell_temperature_c: pt.battery.temperature_c,
        depleted_at_s: acc.depleted,
        max_speed_error_kmh: acc.max_err * KMH_PER_MPS,
        rms_speed_error_kmh: (acc.sq_err / samples).sqrt() * KMH_PER_MPS,
        time_outside_2kmh_s: acc.t_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_is_split_into_steps_of_at_most_the_solver_s() {
        // 0.1 s steps: a 1 s sample is 10, a 0.25 s one 3, and one a hair over 1 s still 10.
        assert_eq!(substeps(0.1, 0.0, 1.0, false, 0.0), 10);
        assert_eq!(substeps(0.1, 0.0, 0.25, false, 0.0), 3);
        assert_eq!(substeps(0.1, 0.0, 1.0 + 1e-12, false, 0.0), 10);
        // Standing still, or no step set: one.
        assert_eq!(substeps(0.1, 0.0, 1.0, true, 0.0), 1);
        assert_eq!(substeps(0.0, 0.0, 1.0, false, 0.0), 1);
        // Adaptive, 250 W a step: 1000 W of change is 4 steps, 200 W one, 5000 W capped at 10.
        assert_eq!(substeps(0.1, 250.0, 1.0, false, 1000.0), 4);
        assert_eq!(substeps(0.1, 250.0, 1.0, false, 200.0), 1);
        assert_eq!(substeps(0.1, 250.0, 1.0, false, 5000.0), 10);
    }

    #[test]
    fn samples_away_from_the_cycle_s_peak_demand_take_steps_eight_times_coarser() {
        // Peaks of 10 kW traction and 8 kW braking, 250 W steps: 70 % of them is 7 kW and
        // −5.6 kW. A sample reaching 7.5 kW, or one at −6 kW, is near a peak (250 W); one from
        // 1 to 2 kW, or from −5 to −1 kW, is not (2 000 W). Exactly at 7 kW counts as near.
        let peak = (10_000.0, -8_000.0);
        assert_eq!(power_step_near(6_000.0, 7_500.0, peak, 250.0), 250.0);
        assert_eq!(power_step_near(-6_000.0, -1_000.0, peak, 250.0), 250.0);
        assert_eq!(power_step_near(7_000.0, 0.0, peak, 250.0), 250.0);
        assert_eq!(power_step_near(1_000.0, 2_000.0, peak, 250.0), 2_000.0);
        assert_eq!(power_step_near(-5_000.0, -1_000.0, peak, 250.0), 2_000.0);
    }

    /// The study vehicle's powertrain in 2nd gear and a step from `speed` m/s over 1 s.
    fn stopping(speed: f64) -> (Powertrain, Dynamics) {
        let pt = Powertrain::new(&Vehicle::default_study(), 2, true, 0.5);
        let d = Dynamics {
            speed,
            h: 1.0 / pt.inertial_mass_kg,
            drag_n: 0.0,
            road_n: 0.0,
            dl: pt.dl,
        };
        (pt, d)
    }

    #[test]
    fn a_step_that_would_end_below_zero_stops_at_zero_taking_the_force_from_the_brakes_first() {
        // Ending at −0.5 m/s after 1 s takes 0.5 × m_i N too much braking (m_i = 1450 kg with
        // the study's δ = 1: 725 N). With 1 000 N of friction, it comes off the friction
        // brakes (275 N left) and the 213.3 N of rolling resistance stays.
        let (pt, d) = stopping(1.0);
        let m = pt.inertial_mass_kg;
        assert_eq!(m, 1450.0);
        let mut a = Actuation {
            v_next: -0.5,
            friction_n: 1_000.0,
            ..Actuation::default()
        };
        let rolling = pt.brakes_step(&mut a, 213.3, 1.0, &d);
        assert_eq!(a.v_next, 0.0);
        assert!((a.friction_n - 275.0).abs() < 1e-9, "{}", a.friction_n);
        assert_eq!(rolling, 213.3);
        // With 300 N of friction: 300 N off the brakes, then 213.3 N off the rolling
        // resistance, and the 211.7 N still over becomes a negative friction force (what holds
        // the vehicle at rest against the rest of the step's forces).
        let mut a = Actuation {
            v_next: -0.5,
            friction_n: 300.0,
            ..Actuation::default()
        };
        let rolling = pt.brakes_step(&mut a, 213.3, 1.0, &d);
        assert_eq!(rolling, 0.0);
        assert!((a.friction_n + 211.7).abs() < 1e-9, "{}", a.friction_n);
        // A negative friction force is not taken from: 213.3 N off the rolling resistance and
        // the 511.7 N left added to it, −10 − 511.7 = −521.7 N.
        let mut a = Actuation {
            v_next: -0.5,
            friction_n: -10.0,
            ..Actuation::default()
        };
        let rolling = pt.brakes_step(&mut a, 213.3, 1.0, &d);
        assert_eq!(rolling, 0.0);
        assert!((a.friction_n + 521.7).abs() < 1e-9, "{}", a.friction_n);
        // Ending at or above zero, nothing changes.
        let mut a = Actuation {
            v_next: 0.2,
            friction_n: 300.0,
            ..Actuation::default()
        };
        assert_eq!(pt.brakes_step(&mut a, 213.3, 1.0, &d), 213.3);
        assert_eq!((a.v_next, a.friction_n), (0.2, 300.0));
    }

    #[test]
    fn the_demand_at_a_sample_s_ends_is_inertia_plus_road_load_times_speed() {
        // The study's 1450 kg (δ = 1) from 10 to 12 m/s in 1 s: 2900 N to accelerate; road
        // load ½·1.206·0.4313·2.3·v² + 0.015·1450·9.80665 = 0.598170·v² + 213.2946 N.
        // At 10 m/s: (2900 + 59.817 + 213.295) × 10 = 31 731.12 W; at 12 m/s: (2900 + 86.136
        // + 213.295) × 12 = 38 393.17 W.
        let pt = Powertrain::new(&Vehicle::default_study(), 2, true, 0.5);
        let (p0, p1) = demand_w(&pt.body, pt.inertial_mass_kg, 10.0, 12.0, 1.0, 0.0);
        assert!((p0 - 31_731.116).abs() < 1e-2, "{p0}");
        assert!((p1 - 38_393.173).abs() < 1e-2, "{p1}");
    }
}
