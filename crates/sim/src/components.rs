//! The powertrain parts of the forward model. Each has its parameters (SI, taken from a
//! [`Vehicle`] once), its own state where it has one, and a small step interface; the loop in
//! `forward.rs` only wires them together.

use crate::fastsim::{EfficiencyBattery, PowerMotor};
use std::sync::Arc;

use crate::motor_map::EfficiencyMap;
use crate::table::{Curve, Grid};
use crate::vehicle::{ControllerKind, LimitMode, Vehicle, GRAVITY_MPS2, RADPS_PER_RPM};

/// `x.clamp(lo, hi)` as a branch that is almost never taken (the battery's limits seldom act):
/// predicted, it keeps the state of charge the limits are read from off the chain of
/// dependent instructions from one step to the next, which `clamp`'s `minsd`/`maxsd` put it on.
#[inline(always)]
pub(crate) fn within(x: f64, lo: f64, hi: f64) -> f64 {
    if x > hi || x < lo {
        x.clamp(lo, hi)
    } else {
        x
    }
}

/// Road-load forces at one speed, N (positive opposes forward motion).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RoadLoad {
    /// ½·ρ·C_d·A·v².
    pub aero_n: f64,
    /// k_R·m·g·cos θ (0 when standing still).
    pub rolling_n: f64,
    /// m·g·sin θ.
    pub grade_n: f64,
}

impl RoadLoad {
    /// Sum of the three, N.
    pub fn total_n(&self) -> f64 {
        self.aero_n + self.rolling_n + self.grade_n
    }
}

/// The vehicle body on the road: masses and resistances (the study's section 3.3).
#[derive(Debug, Clone, Copy)]
pub struct Body {
    /// m, kg.
    pub mass_kg: f64,
    /// δ·m, kg.
    pub inertial_mass_kg: f64,
    /// ½·ρ·C_d·A, N/(m/s)².
    pub aero_n_per_mps2: f64,
    /// k_R·m·g, N (on the level).
    pub rolling_n: f64,
    /// m·g, N.
    pub weight_n: f64,
    /// Grade used where the cycle gives none (rise/run).
    pub default_grade: f64,
}

impl Body {
    /// From the vehicle file.
    pub fn new(v: &Vehicle) -> Self {
        let m = v.mass_kg();
        Body {
            mass_kg: m,
            inertial_mass_kg: m * v.mass.rotating_mass_factor,
            aero_n_per_mps2: 0.5
                * v.body.air_density_kg_m3
                * v.body.drag_coefficient
                * v.frontal_area_m2(),
            rolling_n: v.road.rolling_coefficient * m * GRAVITY_MPS2,
            weight_n: m * GRAVITY_MPS2,
            default_grade: v.road.grade_pct / 100.0,
        }
    }

    /// Road load at speed `v_mps` on `grade` (rise/run). Rolling resistance acts only while
    /// the vehicle moves or is about to (`moving`).
    #[inline]
    pub fn road_load(&self, v_mps: f64, grade: f64, moving: bool) -> RoadLoad {
        // cos/sin of atan(grade) without the trigonometry.
        let (cos, sin) = if grade == 0.0 {
            (1.0, 0.0)
        } else {
            let h = (1.0 + grade * grade).sqrt();
            (1.0 / h, grade / h)
        };
        RoadLoad {
            aero_n: self.aero_n_per_mps2 * v_mps * v_mps,
            rolling_n: if moving { self.rolling_n * cos } else { 0.0 },
            grade_n: self.weight_n * sin,
        }
    }
}

/// How the motor's loss (besides the constant C) depends on torque and speed. Another model
/// (say, efficiency against the output power's share of the peak) is one more variant with
/// its arms in `loss_w`, `regen_saving_w_in` and `fit_torque_nm_in` (whose bisection serves
/// any loss that rises with torque); the simulation takes its full loop for any variant but
/// `Polynomial`.
#[derive(Debug, Clone)]
pub enum LossModel {
    /// k_c·T² + k_i·ω + k_w·ω³ (the study's Appendix A.2).
    Polynomial,
    /// An efficiency map over torque × speed (`motor.efficiency_map_csv`).
    Map(Arc<EfficiencyMap>),
}

/// Traction motor: torque envelope, regeneration limit and losses (section 3.9.2).
#[derive(Debug, Clone)]
pub struct Motor {
    /// Peak torque, N·m.
    pub peak_torque_nm: f64,
    /// Peak power, W.
    pub peak_power_w: f64,
    /// No torque at or above this speed, rad/s.
    pub max_speed_radps: f64,
    /// k_c, W/(N·m)².
    pub k_c: f64,
    /// k_i, W/(rad/s).
    pub k_i: f64,
    /// k_w, W/(rad/s)³.
    pub k_w: f64,
    /// C, W.
    pub constant_w: f64,
    /// Whether C is drawn at standstill.
    pub constant_at_standstill: bool,
    /// Regenerative limit / motoring limit.
    pub regen_fraction: f64,
    /// FASTSim's efficiency by output power share, replacing the loss polynomial.
    pub power: Option<PowerMotor>,
    /// What k_c, k_i, k_w stand for, or the map that replaces them.
    pub losses: LossModel,
}

impl Motor {
    /// From the vehicle file.
    pub fn new(v: &Vehicle) -> Self {
        let m = &v.motor;
        Motor {
            peak_torque_nm: m.peak_torque_nm,
            peak_power_w: m.peak_power_kw * 1000.0,
            max_speed_radps: m.max_speed_rpm * RADPS_PER_RPM,
            k_c: m.k_c_w_per_nm2,
            k_i: m.k_i_w_s_per_rad,
            k_w: m.k_w_w_s3_per_rad3,
            constant_w: m.constant_loss_w,
            constant_at_standstill: m.constant_loss_at_standstill,
            regen_fraction: m.regen_torque_fraction,
            power: PowerMotor::new(v),
            losses: match &m.efficiency_map {
                Some(map) => LossModel::Map(Arc::clone(map)),
                None => LossModel::Polynomial,
            },
        }
    }

    /// Largest motoring torque at `w_radps`, N·m: constant torque, then constant power, none
    /// at or above the maximum speed.
    #[inline]
    pub fn max_torque_nm(&self, w_radps: f64) -> f64 {
        let w = w_radps.abs();
        if w >= self.max_speed_radps {
            0.0
        } else if w * self.peak_torque_nm <= self.peak_power_w {
            self.peak_torque_nm
        } else {
            self.peak_power_w / w
        }
    }

    /// Largest motoring torque at `w_radps` read as if the speed were at most the maximum
    /// (the constant-power value there rather than zero above it), N·m. The speed limit itself
    /// is a separate step that holds the motor at its maximum speed without the on-off torque
    /// the bare envelope gives there.
    #[inline]
    pub fn max_torque_below_top_nm(&self, w_radps: f64) -> f64 {
        let w = w_radps.abs();
        if w >= self.max_speed_radps {
            (self.peak_power_w / self.max_speed_radps).min(self.peak_torque_nm)
        } else {
            self.max_torque_nm(w)
        }
    }

    /// Whether `torque_nm` (≥ 0) at `w_radps` (≥ 0) is within [`Motor::max_torque_below_top_nm`]
    /// by a margin that rounding cannot cross: a product and compares, no division. False
    /// says only "look closer".
    #[inline]
    pub fn surely_within_envelope(&self, torque_nm: f64, w_radps: f64) -> bool {
        torque_nm <= self.peak_torque_nm && torque_nm * w_radps <= self.peak_power_w * (1.0 - 1e-9)
    }

    /// Loss at standstill (zero torque and speed), W.
    #[inline]
    pub fn standstill_loss_w(&self) -> f64 {
        if self.constant_at_standstill {
            self.constant_w
        } else {
            0.0
        }
    }

    /// Largest regenerative torque (as a magnitude) at `w_radps`, N·m.
    #[inline]
    pub fn regen_limit_nm(&self, w_radps: f64) -> f64 {
        self.regen_fraction * self.max_torque_nm(w_radps)
    }

    /// Loss k_c·T² + k_i·ω + k_w·ω³ + C (or the map's loss + C), W.
    #[inline]
    pub fn loss_w(&self, torque_nm: f64, w_radps: f64) -> f64 {
        if let Some(p) = &self.power {
            return p.loss_w(torque_nm * w_radps);
        }
        match &self.losses {
            LossModel::Polynomial => self.poly_loss_w(torque_nm, w_radps),
            LossModel::Map(m) => m.loss_w(torque_nm, w_radps) + self.constant_w,
        }
    }

    /// The polynomial's loss k_c·T² + k_i·ω + k_w·ω³ + C, W, whatever the loss model.
    #[inline]
    fn poly_loss_w(&self, torque_nm: f64, w_radps: f64) -> f64 {
        let w = w_radps.abs();
        self.k_c * torque_nm * torque_nm + self.k_i * w + self.k_w * w * w * w + self.constant_w
    }

    /// [`Motor::loss_w`] for a run that knows at compile time whether the motor may have a map
    /// (`MAP`); without, the polynomial directly (the simulation loop's fast path).
    #[inline(always)]
    pub fn loss_w_in<const MAP: bool>(&self, torque_nm: f64, w_radps: f64) -> f64 {
        if MAP {
            self.loss_w(torque_nm, w_radps)
        } else {
            self.poly_loss_w(torque_nm, w_radps)
        }
    }

    /// [`Motor::electrical_w`] with the loss of [`Motor::loss_w_in`].
    #[inline(always)]
    pub fn electrical_w_in<const MAP: bool>(&self, torque_nm: f64, w_radps: f64) -> f64 {
        torque_nm * w_radps + self.loss_w_in::<MAP>(torque_nm, w_radps)
    }

    /// What regenerating at `torque_nm` (< 0) saves the battery against zero torque at the same
    /// speed, W: −(T·ω + loss(T) − loss(0)), i.e. the shaft power absorbed less the loss the
    /// torque adds (k_c·T² for the polynomial).
    #[inline]
    pub fn regen_saving_w(&self, torque_nm: f64, w_radps: f64) -> f64 {
        self.regen_saving_w_in::<true>(torque_nm, w_radps)
    }

    /// [`Motor::regen_saving_w`], the polynomial's without `MAP`.
    #[inline(always)]
    pub fn regen_saving_w_in<const MAP: bool>(&self, torque_nm: f64, w_radps: f64) -> f64 {
        if !MAP {
            return -torque_nm * w_radps - self.k_c * torque_nm * torque_nm;
        }
        match &self.losses {
            LossModel::Polynomial => -torque_nm * w_radps - self.k_c * torque_nm * torque_nm,
            LossModel::Map(m) => {
                -torque_nm * w_radps - m.loss_w(torque_nm, w_radps) + m.loss_w(0.0, w_radps)
            }
        }
    }

    /// The torque between 0 and `bound` (either sign) whose electrical input is `p_w` at
    /// `w_radps`, where the input at 0 is above (for a positive bound: below) it and at
    /// `bound` beyond it; 0 when no torque in between draws that little.
    #[inline]
    pub fn fit_torque_nm(&self, p_w: f64, w_radps: f64, bound: f64) -> f64 {
        self.fit_torque_nm_in::<true>(p_w, w_radps, bound)
    }

    /// [`Motor::fit_torque_nm`], the polynomial's quadratic without `MAP`.
    #[inline]
    pub fn fit_torque_nm_in<const MAP: bool>(&self, p_w: f64, w_radps: f64, bound: f64) -> f64 {
        let lo = bound.min(0.0);
        let hi = bound.max(0.0);
        let poly = || {
            self.torque_for_electrical_w(p_w, w_radps)
                .unwrap_or(0.0)
                .clamp(lo, hi)
        };
        if !MAP {
            return poly();
        }
        match &self.losses {
            LossModel::Polynomial => poly(),
            LossModel::Map(_) => {
                // The electrical input rises with torque at a fixed speed (η ≤ 1); bisect,
                // keeping the end that stays within the limit.
                let (mut ok, mut over) = (0.0, bound);
                if (self.electrical_w(0.0, w_radps) - p_w) * bound.signum() > 0.0 {
                    return 0.0;
                }
                for _ in 0..48 {
                    let mid = 0.5 * (ok + over);
                    if (self.electrical_w(mid, w_radps) - p_w) * bound.signum() > 0.0 {
                        over = mid;
                    } else {
                        ok = mid;
                    }
                }
                ok.clamp(lo, hi)
            }
        }
    }

    /// Electrical input (negative: output) for `torque_nm` at `w_radps`, W.
    #[inline]
    pub fn electrical_w(&self, torque_nm: f64, w_radps: f64) -> f64 {
        torque_nm * w_radps + self.loss_w(torque_nm, w_radps)
    }

    /// The torque whose electrical input is `p_w` at `w_radps` (root of the loss quadratic
    /// nearest zero torque): the battery's limit turned into a torque limit. `None` when no
    /// torque draws that little.
    #[inline]
    pub fn torque_for_electrical_w(&self, p_w: f64, w_radps: f64) -> Option<f64> {
        if let Some(p) = &self.power {
            return p.torque_for_electrical_w(p_w, w_radps);
        }
        // k_c·T² + ω·T + (P_idle − p) = 0
        let c = self.poly_loss_w(0.0, w_radps) - p_w;
        if self.k_c == 0.0 {
            return if w_radps > 0.0 {
                Some(-c / w_radps)
            } else {
                (c <= 0.0).then_some(0.0)
            };
        }
        let disc = w_radps * w_radps - 4.0 * self.k_c * c;
        if disc < 0.0 {
            return None;
        }
        Some((-w_radps + disc.sqrt()) / (2.0 * self.k_c))
    }
}

/// Gear, final drive and wheel with their losses (section 3.9.4).
#[derive(Debug, Clone, Copy)]
pub struct Driveline {
    /// Overall ratio (gearbox × axle).
    pub ratio: f64,
    /// Wheel radius, m.
    pub wheel_radius_m: f64,
    /// Efficiency each way.
    pub efficiency: f64,
    /// Drag at the motor shaft while moving, N·m.
    pub loss_torque_nm: f64,
    /// ratio / radius: wheel force per motor N·m, 1/m, and motor rad/s per m/s.
    per_m: f64,
    /// Wheel force per motor N·m driving (η·ratio/r) and braking (ratio/(η·r)), 1/m, and
    /// their inverses: the step converts torque and force several times, in multiplications.
    drive_n_per_nm: f64,
    regen_n_per_nm: f64,
    drive_nm_per_n: f64,
    regen_nm_per_n: f64,
}

impl Driveline {
    /// From the vehicle file, with overall ratio `ratio`.
    pub fn new(v: &Vehicle, ratio: f64) -> Self {
        let per_m = ratio / v.wheel.radius_m;
        let eff = v.driveline.efficiency;
        Driveline {
            ratio,
            wheel_radius_m: v.wheel.radius_m,
            efficiency: eff,
            loss_torque_nm: v.driveline.loss_torque_nm,
            per_m,
            drive_n_per_nm: eff * per_m,
            regen_n_per_nm: per_m / eff,
            drive_nm_per_n: 1.0 / (eff * per_m),
            regen_nm_per_n: eff / per_m,
        }
    }

    /// Motor speed at vehicle speed `v_mps`, rad/s.
    #[inline]
    pub fn motor_speed_radps(&self, v_mps: f64) -> f64 {
        v_mps * self.per_m
    }

    /// Force at the wheels per N·m at the motor, 1/m.
    #[inline]
    fn n_per_nm(&self) -> f64 {
        self.per_m
    }

    /// Wheel force from motor torque (positive drives), without the drag torque, N.
    #[inline]
    pub fn wheel_force_n(&self, motor_torque_nm: f64) -> f64 {
        if motor_torque_nm >= 0.0 {
            motor_torque_nm * self.drive_n_per_nm
        } else {
            motor_torque_nm * self.regen_n_per_nm
        }
    }

    /// Motor torque (≥ 0) that gives a driving force `force_n` (≥ 0) at the wheels, N·m.
    #[inline]
    pub fn drive_torque_for_force_nm(&self, force_n: f64) -> f64 {
        force_n * self.drive_nm_per_n
    }

    /// Vehicle speed at motor speed `w_radps`, m/s.
    #[inline]
    pub fn vehicle_speed_mps(&self, w_radps: f64) -> f64 {
        w_radps / self.per_m
    }

    /// Motor torque (negative) that absorbs a braking force `force_n` (≥ 0) at the wheels, N·m.
    #[inline]
    pub fn regen_torque_for_force_nm(&self, force_n: f64) -> f64 {
        -force_n * self.regen_nm_per_n
    }

    /// The drag of `loss_torque_nm` as a wheel force, N (0 at rest).
    #[inline]
    pub fn drag_n(&self, moving: bool) -> f64 {
        if moving {
            self.loss_torque_nm * self.n_per_nm()
        } else {
            0.0
        }
    }
}

/// Result of one battery step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatteryStep {
    /// Current, A (positive discharges).
    pub current_a: f64,
    /// Terminal voltage, V.
    pub voltage_v: f64,
    /// Power at the terminals, W (positive discharges).
    pub terminal_w: f64,
    /// Heat in the internal resistance, W.
    pub loss_w: f64,
}

/// The pack's lumped thermal model: one heat capacity behind one thermal resistance to the air.
#[derive(Debug, Clone, Copy)]
pub struct PackThermal {
    /// Heat capacity, J/K.
    pub heat_capacity_j_per_k: f64,
    /// Thermal resistance to the ambient air, K/W.
    pub resistance_k_per_w: f64,
    /// Ambient temperature, °C.
    pub ambient_c: f64,
}

impl PackThermal {
    /// The temperature after `dt_s` from `t_c` with a heat input `heat_w` held over the step:
    /// the exact solution of C·dT/dt = P − (T − T_amb)/R_th, stable at any step.
    #[inline]
    pub fn advance(&self, t_c: f64, heat_w: f64, dt_s: f64) -> f64 {
        let settled = self.ambient_c + heat_w * self.resistance_k_per_w;
        let tau_s = self.resistance_k_per_w * self.heat_capacity_j_per_k;
        settled + (t_c - settled) * (-dt_s / tau_s).exp()
    }
}

/// Battery: open-circuit voltage and internal resistance (section 3.9.3), with its state of
/// charge kept inside the window. The voltage may follow the state of charge and the
/// resistance the state of charge and temperature (tables read at the start of each step),
/// and the temperature a lumped thermal model.
#[derive(Debug, Clone)]
pub struct Battery {
    /// V_OC, V.
    pub voc_v: f64,
    /// R_int, Ω.
    pub r_ohm: f64,
    /// Capacity, A·s.
    pub capacity_as: f64,
    /// Window, % of capacity.
    pub soc_min_pct: f64,
    /// Window, % of capacity.
    pub soc_max_pct: f64,
    /// State: state of charge, %.
    pub soc_pct: f64,
    /// capacity / 100, A·s per % of state of charge.
    as_per_pct: f64,
    /// Its inverse.
    pct_per_as: f64,
    /// The matched-load current V_OC / 2R, A: the most power the pack can give.
    i_match_a: f64,
    /// Whether the current and power limits below are enforced.
    enforced: bool,
    /// Enforced discharge current limit, A (∞ when limits are only reported).
    i_dis_max_a: f64,
    /// Enforced charge current limit, A (as a magnitude; ∞ when only reported).
    i_chg_max_a: f64,
    /// Enforced terminal power limit out, W (∞ when none or only reported).
    p_dis_max_w: f64,
    /// Enforced terminal power limit in, W (as a magnitude; ∞ when none or only reported).
    p_chg_max_w: f64,
    /// FASTSim's one-way efficiency, replacing the resistance (terminal voltage = V_OC).
    chem: Option<EfficiencyBattery>,
    /// Open-circuit voltage against state of charge, when not constant.
    ocv: Option<Curve>,
    /// Resistance over (state of charge, temperature), when not constant.
    r_grid: Option<Grid>,
    /// The thermal model, when on.
    pub thermal: Option<PackThermal>,
    /// State: cell temperature, °C (the ambient temperature without the thermal model).
    pub temperature_c: f64,
}

impl Battery {
    /// From the vehicle file, at its start state of charge.
    pub fn new(v: &Vehicle) -> Self {
        let p = v.pack();
        let capacity_as = p.capacity_ah * 3600.0;
        let l = &v.limits;
        let enforce = l.mode == LimitMode::Enforce;
        let on = |x: f64| if enforce { x } else { f64::INFINITY };
        let kw = |x: Option<f64>| x.map_or(f64::INFINITY, |k| on(k * 1000.0));
        let mut b = Battery {
            enforced: enforce,
            i_dis_max_a: on(p.max_discharge_current_a),
            i_chg_max_a: on(p.max_charge_current_a),
            p_dis_max_w: kw(l.max_discharge_power_kw),
            p_chg_max_w: kw(l.max_charge_power_kw),
            voc_v: p.voltage_v,
            r_ohm: p.resistance_ohm,
            capacity_as,
            soc_min_pct: v.battery.soc_min_pct,
            soc_max_pct: v.battery.soc_max_pct,
            soc_pct: v.battery.soc_start_pct,
            as_per_pct: capacity_as / 100.0,
            pct_per_as: 100.0 / capacity_as,
            i_match_a: p.voltage_v / (2.0 * p.resistance_ohm),
            chem: EfficiencyBattery::new(v),
            ocv: v.pack_ocv_curve(),
            r_grid: v.pack_resistance_grid(),
            thermal: v.pack_heat_capacity_j_per_k().and_then(|c| {
                v.battery.thermal.as_ref().map(|t| PackThermal {
                    heat_capacity_j_per_k: c,
                    resistance_k_per_w: t.thermal_resistance_k_per_w,
                    ambient_c: v.ambient.temperature_c,
                })
            }),
            temperature_c: v
                .battery
                .thermal
                .as_ref()
                .and_then(|t| t.start_temperature_c)
                .unwrap_or(v.ambient.temperature_c),
        };
        b.refresh();
        b
    }

    /// Reads the voltage and resistance tables at the present state (a no-op without them).
    #[inline]
    pub fn refresh(&mut self) {
        if self.ocv.is_none() && self.r_grid.is_none() {
            return;
        }
        if let Some(c) = &self.ocv {
            self.voc_v = c.at(self.soc_pct);
        }
        if let Some(g) = &self.r_grid {
            self.r_ohm = g.at(self.soc_pct, self.temperature_c);
        }
        self.i_match_a = self.voc_v / (2.0 * self.r_ohm);
    }

    /// Most terminal power the battery can give and take over the next `dt_s` without leaving
    /// its window or, when they are enforced, its current and power limits, W (discharge never
    /// above the matched-load maximum V_OC²/4R).
    #[inline]
    pub fn power_limits_w(&self, dt_s: f64) -> (f64, f64) {
        let per_s = self.as_per_pct / dt_s;
        if let Some(c) = &self.chem {
            return self.chemical_power_limits_w(c, per_s);
        }
        let mut i_dis = ((self.soc_pct - self.soc_min_pct).max(0.0) * per_s).min(self.i_match_a);
        let mut i_chg = (self.soc_max_pct - self.soc_pct).max(0.0) * per_s;
        if !self.enforced {
            return (
                self.voc_v * i_dis - self.r_ohm * i_dis * i_dis,
                self.voc_v * i_chg + self.r_ohm * i_chg * i_chg,
            );
        }
        i_dis = i_dis.min(self.i_dis_max_a);
        i_chg = i_chg.min(self.i_chg_max_a);
        (
            (self.voc_v * i_dis - self.r_ohm * i_dis * i_dis).min(self.p_dis_max_w),
            (self.voc_v * i_chg + self.r_ohm * i_chg * i_chg).min(self.p_chg_max_w),
        )
    }

    /// `power_limits_w` for the efficiency battery: the state-of-charge window in chemical
    /// power, turned into terminal power at the efficiency of that power.
    fn chemical_power_limits_w(&self, c: &EfficiencyBattery, per_s: f64) -> (f64, f64) {
        let room_dis_w = (self.soc_pct - self.soc_min_pct).max(0.0) * per_s * self.voc_v;
        let room_chg_w = (self.soc_max_pct - self.soc_pct).max(0.0) * per_s * self.voc_v;
        let mut dis = room_dis_w * c.efficiency(room_dis_w);
        let mut chg = room_chg_w / c.efficiency(-room_chg_w);
        if self.enforced {
            dis = dis.min(self.i_dis_max_a * self.voc_v).min(self.p_dis_max_w);
            chg = chg.min(self.i_chg_max_a * self.voc_v).min(self.p_chg_max_w);
        }
        (dis, chg)
    }

    /// Most terminal power the battery can give over the next `dt_s`, W.
    pub fn max_discharge_w(&self, dt_s: f64) -> f64 {
        self.power_limits_w(dt_s).0
    }

    /// Most terminal power the battery can take over the next `dt_s`, W (as a magnitude).
    pub fn max_charge_w(&self, dt_s: f64) -> f64 {
        self.power_limits_w(dt_s).1
    }

    /// Current for terminal power `p_w`: I = (V_OC − √(V_OC² − 4·R·P)) / (2R). Power beyond the
    /// matched-load maximum is capped there.
    #[inline]
    pub fn current_for_a(&self, p_w: f64) -> f64 {
        if self.chem.is_some() {
            return p_w / self.voc_v;
        }
        let disc = (self.voc_v * self.voc_v - 4.0 * self.r_ohm * p_w).max(0.0);
        // Written as 2P / (V + √disc): the same root without cancellation at small P.
        2.0 * p_w / (self.voc_v + disc.sqrt())
    }

    /// Advances the thermal model (if on) by `dt_s` with the step's heat `loss_w`.
    #[inline]
    pub fn heat(&mut self, loss_w: f64, dt_s: f64) {
        if let Some(th) = &self.thermal {
            self.temperature_c = th.advance(self.temperature_c, loss_w, dt_s);
        }
    }

    /// Delivers terminal power `p_w` (negative charges) for `dt_s` and updates the state of
    /// charge, clamped to the window. The temperature moves with [`Battery::heat`].
    // Always inlined: returned through memory, its fields were stored one by one and loaded
    // two at a time by the step loop, a load that waits for both stores (store forwarding).
    #[inline(always)]
    pub fn step(&mut self, p_w: f64, dt_s: f64) -> BatteryStep {
        if let Some(c) = &self.chem {
            // State of charge is chemical energy over the energy capacity (V_OC × A·s).
            let p_chem = c.chemical_w(p_w);
            let d_pct = p_chem * dt_s * self.pct_per_as / self.voc_v;
            self.soc_pct = (self.soc_pct - d_pct).clamp(self.soc_min_pct, self.soc_max_pct);
            return BatteryStep {
                current_a: p_w / self.voc_v,
                voltage_v: self.voc_v,
                terminal_w: p_w,
                loss_w: p_chem - p_w,
            };
        }
        let i = self.current_for_a(p_w);
        let v = self.voc_v - self.r_ohm * i;
        self.soc_pct = within(
            self.soc_pct - i * dt_s * self.pct_per_as,
            self.soc_min_pct,
            self.soc_max_pct,
        );
        let loss_w = self.r_ohm * i * i;
        BatteryStep {
            current_a: i,
            voltage_v: v,
            terminal_w: v * i,
            loss_w,
        }
    }
}

/// Brake blending (section 3.9.5): the demanded brake force is split between the motor and the
/// friction brakes; the friction brakes make up whatever the motor cannot take.
#[derive(Debug, Clone, Copy)]
pub struct Brakes {
    /// Largest brake force φ·m·g, N.
    pub max_force_n: f64,
    /// Share of the demand asked of the motor.
    pub regen_share: f64,
    /// No regeneration below this speed, m/s.
    pub cutoff_mps: f64,
}

impl Brakes {
    /// From the vehicle file.
    pub fn new(v: &Vehicle) -> Self {
        Brakes {
            max_force_n: v.road.adhesion_coefficient * v.mass_kg() * GRAVITY_MPS2,
            regen_share: v.brakes.regen_share,
            cutoff_mps: v.brakes.regen_cutoff_speed_mps,
        }
    }

    /// The part of `demand_n` asked of the motor at `v_mps`, before the motor's own limit, N.
    #[inline]
    pub fn regen_request_n(&self, demand_n: f64, v_mps: f64) -> f64 {
        if v_mps < self.cutoff_mps {
            0.0
        } else {
            self.regen_share * demand_n
        }
    }
}

/// The driver: a P (or PI with anti-windup) controller from speed error to a pedal in
/// [−1, 1] (positive: accelerator as a share of the motor's limit; negative: brake as a share of
/// the largest brake force).
#[derive(Debug, Clone, Copy)]
pub struct Driver {
    /// Pedal per m/s of error.
    pub kp: f64,
    /// Pedal per metre of integrated error.
    pub ki: f64,
    /// State: integral of the speed error, m.
    pub integral_m: f64,
}

/// What the driver sees of the vehicle for one step: the wheel force is `offset_n` plus the
/// pedal times `slope_up_n` (pedal ≥ 0) or `slope_down_n` (pedal < 0), against `road_n`.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    /// Step, s.
    pub dt_s: f64,
    /// dt / inertial mass, s/kg.
    pub h_s_per_kg: f64,
    /// Road load, N.
    pub road_n: f64,
    /// Wheel force at zero pedal (driveline drag, ≤ 0), N.
    pub offset_n: f64,
    /// Wheel force per unit of accelerator, N.
    pub slope_up_n: f64,
    /// Brake force per unit of brake pedal, N.
    pub slope_down_n: f64,
}

impl Driver {
    /// From the vehicle file.
    pub fn new(v: &Vehicle) -> Self {
        Driver {
            kp: v.driver.kp_per_mps,
            ki: match v.driver.controller {
                ControllerKind::P => 0.0,
                ControllerKind::Pi => v.driver.ki_per_m,
            },
            integral_m: 0.0,
        }
    }

    /// Pedal for the step from speed `v_mps` towards `target_mps` (the cycle speed at the end
    /// of the step), and whether it saturated.
    ///
    /// The controller acts on the error at the end of the step (backward Euler): the pedal u
    /// solves u = K·(v_target − v_next) + Ki·∫e with v_next from the plant. That is the
    /// continuous loop the study ran in Simulink, integrated so that it stays stable at the
    /// cycle's own 0.5–1 s step for any gain.
    #[inline]
    pub fn pedal(&self, target_mps: f64, v_mps: f64, p: &Plant) -> (f64, bool) {
        let k = self.kp + self.ki * p.dt_s;
        let h = p.h_s_per_kg;
        let c = k * (target_mps - v_mps + h * (p.road_n - p.offset_n)) + self.ki * self.integral_m;
        let slope = if c >= 0.0 {
            p.slope_up_n
        } else {
            p.slope_down_n
        };
        let u = c / (1.0 + k * h * slope);
        (u.clamp(-1.0, 1.0), !(-1.0..=1.0).contains(&u))
    }

    /// Integrates the error at the end of the step; frozen while the pedal is saturated
    /// (anti-windup by conditional integration).
    #[inline]
    pub fn update(&mut self, error_mps: f64, dt_s: f64, saturated: bool) {
        if self.ki > 0.0 && !saturated {
            self.integral_m += error_mps * dt_s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_is_constant_torque_then_constant_power_then_zero() {
        let m = Motor::new(&Vehicle::default_study());
        // 40 kW / 200 N·m = 200 rad/s (1910 rpm) is where power takes over.
        assert_eq!(m.max_torque_nm(100.0), 200.0);
        assert!((m.max_torque_nm(400.0) - 100.0).abs() < 1e-12);
        assert_eq!(m.max_torque_nm(6000.0 * RADPS_PER_RPM), 0.0);
        assert!((m.regen_limit_nm(100.0) - 150.0).abs() < 1e-12);
    }

    #[test]
    fn a_torque_surely_within_the_envelope_is_within_it() {
        let m = Motor::new(&Vehicle::default_study());
        // 200 N·m up to 200 rad/s, then 40 kW: 100 N·m at 300 rad/s is 30 kW, 150 N·m 45 kW.
        assert!(m.surely_within_envelope(100.0, 300.0));
        assert!(!m.surely_within_envelope(150.0, 300.0));
        assert!(!m.surely_within_envelope(200.5, 10.0));
        assert!(m.surely_within_envelope(200.0, 0.0));
        // Never "surely within" when the envelope says otherwise, above the top speed too.
        let top = m.max_speed_radps;
        for i in 0..=400 {
            let w = f64::from(i) * 1.1 * top / 400.0;
            for j in 0..=220 {
                let t = f64::from(j);
                if m.surely_within_envelope(t, w) {
                    assert!(t <= m.max_torque_below_top_nm(w), "{t} N·m at {w} rad/s");
                }
            }
        }
    }

    #[test]
    fn losses_follow_appendix_a() {
        let m = Motor::new(&Vehicle::default_study());
        // 100 N·m at 300 rad/s: 0.3·10⁴ + 0.01·300 + 5e-6·2.7e7 + 600 = 3000 + 3 + 135 + 600.
        assert!((m.loss_w(100.0, 300.0) - 3738.0).abs() < 1e-9);
        assert_eq!(m.loss_w(0.0, 0.0), 600.0);
        // The inverse gives back the torque.
        let p = m.electrical_w(80.0, 250.0);
        assert!((m.torque_for_electrical_w(p, 250.0).unwrap() - 80.0).abs() < 1e-9);
        let p = m.electrical_w(-60.0, 250.0);
        assert!((m.torque_for_electrical_w(p, 250.0).unwrap() + 60.0).abs() < 1e-9);
    }

    #[test]
    fn battery_current_solves_the_quadratic() {
        let b = Battery::new(&Vehicle::default_study());
        // 20 kW from 96 V, 9 mΩ: I = (96 − √(96² − 4·0.009·20000))/(2·0.009) = 212.5695 A.
        let i = b.current_for_a(20_000.0);
        assert!((i - 212.569_5).abs() < 1e-3, "{i}");
        assert!((b.voc_v * i - b.r_ohm * i * i - 20_000.0).abs() < 1e-6);
        // Charging: negative current, terminal voltage above V_OC.
        let mut b2 = b;
        let s = b2.step(-10_000.0, 1.0);
        assert!(s.current_a < 0.0 && s.voltage_v > 96.0);
        assert!((s.terminal_w + 10_000.0).abs() < 1e-6);
    }

    #[test]
    fn battery_limits_keep_the_window() {
        let mut b = Battery::new(&Vehicle::default_study());
        b.soc_pct = 5.0 + 1e-4;
        let p = b.max_discharge_w(1.0);
        b.step(p, 1.0);
        assert!((b.soc_pct - 5.0).abs() < 1e-9);
        b.soc_pct = 100.0 - 1e-4;
        let p = b.max_charge_w(1.0);
        b.step(-p, 1.0);
        assert!((b.soc_pct - 100.0).abs() < 1e-9);
    }

    #[test]
    fn driver_is_stable_at_any_gain() {
        // A bare mass with unlimited drive: the backward-Euler pedal tracks without overshoot.
        let mut d = Driver::new(&Vehicle::default_study());
        d.kp = 1e6;
        let p = Plant {
            dt_s: 1.0,
            h_s_per_kg: 1.0 / 1000.0,
            road_n: 0.0,
            offset_n: 0.0,
            slope_up_n: 10_000.0,
            slope_down_n: 10_000.0,
        };
        let (u, sat) = d.pedal(5.0, 0.0, &p);
        // v_next = 0 + 1/1000 · u·10⁴ ≈ 5 m/s.
        assert!(!sat && (u * 10.0 - 5.0).abs() < 1e-3, "{u}");
    }

    #[test]
    fn the_pi_pedal_weighs_the_integral_gain_by_the_step() {
        // u = K·(v_target − v + h·(F_road − F_offset)) + Ki·∫e over (1 + K·h·slope), K = Kp +
        // Ki·dt. Kp 0.5, Ki 0.2, dt 0.5 s: K = 0.6; h = 0.5/1000; 100 N of road load; ∫e = 2 m;
        // 2 m/s short: c = 0.6 × (2 + 0.05) + 0.4 = 1.63; slope 1 000 N: u = 1.63 / 1.3 =
        // 1.253846… → saturated at 1. With 4 000 N of slope: 1.63 / 2.2 = 0.740909….
        let mut d = Driver::new(&Vehicle::default_study());
        d.kp = 0.5;
        d.ki = 0.2;
        d.integral_m = 2.0;
        let mut p = Plant {
            dt_s: 0.5,
            h_s_per_kg: 0.5 / 1000.0,
            road_n: 100.0,
            offset_n: 0.0,
            slope_up_n: 1_000.0,
            slope_down_n: 1_000.0,
        };
        assert_eq!(d.pedal(12.0, 10.0, &p), (1.0, true));
        p.slope_up_n = 4_000.0;
        let (u, sat) = d.pedal(12.0, 10.0, &p);
        assert!(!sat && (u - 1.63 / 2.2).abs() < 1e-12, "{u}");
    }

    #[test]
    fn an_efficiency_battery_s_charge_limit_reads_its_table_at_the_charging_c_rate() {
        // Efficiency 80 % at −1 C, 90 % at 0, 95 % at +1 C (1 C = 19.2 kW for the 96 V, 200 A·h
        // pack). 0.01 % below the top in 1 s is 6912 W of chemical power, −0.36 C: 86.4 %, so
        // the terminals may take 6912 / 0.864 = 8000 W (at +0.36 C it would read 91.8 %).
        let mut b = efficiency_battery(None, Some((vec![-1.0, 0.0, 1.0], vec![0.8, 0.9, 0.95])));
        b.soc_pct = 99.99;
        assert!(
            (b.max_charge_w(1.0) - 8000.0).abs() < 1e-6,
            "{}",
            b.max_charge_w(1.0)
        );
    }

    #[test]
    fn an_efficiency_battery_step_draws_its_power_over_v_oc() {
        let mut b = efficiency_battery(Some(0.9), None);
        // 20 kW at 96 V: 208.333 A at the V_OC, and 20/0.9 − 20 = 2.222 kW lost inside.
        let s = b.step(20_000.0, 1.0);
        assert!((s.current_a - 20_000.0 / 96.0).abs() < 1e-9);
        assert_eq!((s.voltage_v, s.terminal_w), (96.0, 20_000.0));
        assert!(
            (s.loss_w - (20_000.0 / 0.9 - 20_000.0)).abs() < 1e-6,
            "{}",
            s.loss_w
        );
    }

    #[test]
    fn road_load_on_a_grade_splits_the_weight_by_its_angle() {
        let b = Body::new(&Vehicle::default_study());
        // A 10 % grade: θ = atan 0.1, cos θ = 1/√1.01 = 0.995 037 190, sin θ = 0.099 503 719.
        let r = b.road_load(10.0, 0.1, true);
        assert!((r.rolling_n - b.rolling_n * 0.995_037_190).abs() < 1e-6 * b.rolling_n);
        assert!((r.grade_n - b.weight_n * 0.099_503_719).abs() < 1e-6 * b.weight_n);
        assert!((r.aero_n - b.aero_n_per_mps2 * 100.0).abs() < 1e-9 * r.aero_n);
        // Level: all the weight on the road, none along it; standing still, no rolling.
        let flat = b.road_load(10.0, 0.0, true);
        assert_eq!((flat.rolling_n, flat.grade_n), (b.rolling_n, 0.0));
        assert_eq!(b.road_load(0.0, 0.1, false).rolling_n, 0.0);
    }

    #[test]
    fn above_its_top_speed_the_motor_reads_the_power_at_the_top() {
        let m = Motor::new(&Vehicle::default_study());
        // 40 kW at 6000 rpm = 628.3185 rad/s: 63.662 N·m, below the 200 N·m peak.
        let top = 6000.0 * RADPS_PER_RPM;
        for w in [top, 1.5 * top] {
            assert!((m.max_torque_below_top_nm(w) - 63.662).abs() < 1e-3);
        }
        assert_eq!(m.max_torque_nm(top), 0.0);
        assert_eq!(m.max_torque_below_top_nm(100.0), 200.0);
    }

    #[test]
    fn within_clamps_to_either_bound_and_leaves_the_inside() {
        assert_eq!(within(-5.0, -1.0, 2.0), -1.0);
        assert_eq!(within(5.0, -1.0, 2.0), 2.0);
        assert_eq!(within(0.5, -1.0, 2.0), 0.5);
        assert_eq!(within(-1.0, -1.0, 2.0), -1.0);
        assert_eq!(within(2.0, -1.0, 2.0), 2.0);
    }

    /// The study vehicle's battery as FASTSim's efficiency battery: a constant one-way
    /// efficiency, or one by C-rate (rates, efficiencies).
    fn efficiency_battery(
        constant: Option<f64>,
        by_c_rate: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Battery {
        let mut v = Vehicle::default_study();
        let (rates, effs) = by_c_rate.unzip();
        v.fastsim = Some(crate::fastsim::FastsimModel {
            motor_output_power_fraction: vec![0.0, 1.0],
            motor_efficiency: vec![0.9, 0.9],
            motor_efficiency_interpolation: crate::fastsim::Interpolation::Linear,
            motor_regen_efficiency: 0.9,
            battery_efficiency: constant,
            battery_c_rate_per_h: rates,
            battery_efficiency_by_c_rate: effs,
        });
        Battery::new(&v)
    }

    /// The study's motor with the 2 × 2 map of `motor_map`'s tests (80 % at 0 N·m, 90 % at
    /// 100 N·m, any speed; regeneration reads |T|) in place of the polynomial.
    fn mapped_motor() -> Motor {
        let map = "speed_rpm,torque_nm,efficiency_pct\n\
                   0,0,80\n1000,0,80\n0,100,90\n1000,100,90\n";
        let mut m = Motor::new(&Vehicle::default_study());
        m.losses = LossModel::Map(Arc::new(EfficiencyMap::from_csv_str(map, "m.csv").unwrap()));
        m
    }

    #[test]
    fn electrical_input_is_shaft_power_plus_loss() {
        let m = Motor::new(&Vehicle::default_study());
        // 100 N·m at 300 rad/s: 30 000 W on the shaft + 3738 W of loss (losses_follow_appendix_a).
        assert!((m.electrical_w_in::<false>(100.0, 300.0) - 33_738.0).abs() < 1e-9);
        assert!((m.electrical_w(100.0, 300.0) - 33_738.0).abs() < 1e-9);
        // The map at 50 N·m (85 %), 500 rpm = 52.3599 rad/s: P = 2617.99 W, loss
        // P·(1/0.85 − 1) = 462.00 W, input 3079.99 W, plus C = 600 W.
        let w = 500.0 * RADPS_PER_RPM;
        let mm = mapped_motor();
        assert!((mm.electrical_w_in::<true>(50.0, w) - (2617.994 / 0.85 + 600.0)).abs() < 1e-2);
    }

    #[test]
    fn regeneration_saves_the_shaft_power_less_the_loss_the_torque_adds() {
        let m = Motor::new(&Vehicle::default_study());
        // −100 N·m at 300 rad/s: 30 000 W absorbed less k_c·T² = 0.3·10⁴ = 3000 W.
        assert!((m.regen_saving_w(-100.0, 300.0) - 27_000.0).abs() < 1e-9);
        assert!((m.regen_saving_w_in::<false>(-100.0, 300.0) - 27_000.0).abs() < 1e-9);
        // The map: −50 N·m at 52.3599 rad/s absorbs 2617.99 W, of which the loss |P|·(1 − 0.85)
        // = 392.70 W; at zero torque the map loses nothing: 2225.30 W saved (the polynomial's
        // k_c·T² would give 2617.99 − 750 = 1867.99 W).
        let w = 500.0 * RADPS_PER_RPM;
        let mm = mapped_motor();
        assert!((mm.regen_saving_w(-50.0, w) - 0.85 * 2617.994).abs() < 1e-2);
        assert!((mm.regen_saving_w_in::<true>(-50.0, w) - 2225.295).abs() < 1e-2);
    }

    #[test]
    fn without_copper_loss_the_torque_for_a_power_is_linear() {
        let mut m = Motor::new(&Vehicle::default_study());
        m.k_c = 0.0;
        // At 300 rad/s the loss without torque is 0.01·300 + 5e-6·300³ + 600 = 738 W, so
        // 10 738 W of input is 10 000 W on the shaft: 33.33 N·m.
        let t = m.torque_for_electrical_w(10_738.0, 300.0).unwrap();
        assert!((t - 10_000.0 / 300.0).abs() < 1e-9, "{t}");
        // Standing still: only a power at or above the 600 W loss is met, at zero torque.
        assert_eq!(m.torque_for_electrical_w(1000.0, 0.0), Some(0.0));
        assert_eq!(m.torque_for_electrical_w(100.0, 0.0), None);
    }

    #[test]
    fn power_limits_are_the_window_s_current_at_the_terminals() {
        // The study's pack: 96 V, 9 mΩ, 200 Ah = 7200 A·s per percent of state of charge.
        let mut b = Battery::new(&Vehicle::default_study());
        // 0.01 % below the top in 1 s: 72 A in, 96·72 + 0.009·72² = 6958.656 W at the
        // terminals; over 2 s, 36 A: 3456 + 11.664 W.
        b.soc_pct = 99.99;
        assert!((b.max_charge_w(1.0) - 6958.656).abs() < 1e-6);
        assert!((b.max_charge_w(2.0) - 3467.664).abs() < 1e-6);
        // 0.01 % above the bottom: 72 A out, 6912 − 46.656 W.
        b.soc_pct = 5.01;
        assert!((b.max_discharge_w(1.0) - 6865.344).abs() < 1e-6);
        // Mid-window the current that gives most power, V/2R = 5333.3 A: V²/4R = 256 kW.
        b.soc_pct = 50.0;
        assert!((b.max_discharge_w(1.0) - 256_000.0).abs() < 1e-6);
    }

    #[test]
    fn an_efficiency_battery_s_limits_are_its_window_s_chemical_power_through_the_efficiency() {
        let mut b = efficiency_battery(Some(0.9), None);
        // 0.01 % of 7200 A·s per percent at 96 V in 1 s: 6912 W of chemical power; the
        // terminals give 90 % of it out, and take it over 90 % in.
        b.soc_pct = 99.99;
        assert!((b.max_charge_w(1.0) - 6912.0 / 0.9).abs() < 1e-6);
        b.soc_pct = 5.01;
        assert!((b.max_discharge_w(1.0) - 6912.0 * 0.9).abs() < 1e-6);
        // No resistance in it: the current is the terminal power over V_OC (20 kW at 96 V:
        // 208.333 A; charging 10 kW: −104.167 A).
        assert!((b.current_for_a(20_000.0) - 20_000.0 / 96.0).abs() < 1e-9);
        assert!((b.current_for_a(-10_000.0) + 10_000.0 / 96.0).abs() < 1e-9);
    }

    #[test]
    fn the_integrator_adds_the_error_unless_saturated_or_off() {
        let mut d = Driver::new(&Vehicle::default_study());
        d.ki = 0.5;
        d.integral_m = 1.0;
        // 2 m/s short for 1.5 s: 3 m more.
        d.update(2.0, 1.5, false);
        assert_eq!(d.integral_m, 4.0);
        d.update(2.0, 1.5, true);
        assert_eq!(d.integral_m, 4.0);
        d.ki = 0.0;
        d.update(2.0, 1.5, false);
        assert_eq!(d.integral_m, 4.0);
    }
}
