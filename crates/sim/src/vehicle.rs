//! The vehicle file: every parameter of the model, with its unit in its key.
//!
//! Read with [`Vehicle::from_toml_str`] or [`Vehicle::from_path`]; both reject unknown keys
//! (serde's `deny_unknown_fields`, so a typo fails loudly) and then [`Vehicle::validate`] every
//! value, naming the key and its allowed range.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::motor_map::EfficiencyMap;
use crate::table::{Curve, Grid};
use crate::SimError;

/// The embedded default vehicle file: the study's converted Nissan Frontier.
pub const DEFAULT_VEHICLE_TOML: &str = include_str!("../../../vehicles/nissan-frontier-ev.toml");

/// Standard gravity, m/s² (exact by definition).
pub const GRAVITY_MPS2: f64 = 9.80665;

/// rad/s in one rpm.
pub const RADPS_PER_RPM: f64 = std::f64::consts::PI / 30.0;

/// A vehicle: body, road, driveline, motor, battery, brakes and driver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// A name for reports.
    pub name: String,
    /// Masses.
    pub mass: Mass,
    /// Aerodynamics.
    pub body: Body,
    /// Road and tyres.
    pub road: Road,
    /// Wheel.
    pub wheel: Wheel,
    /// Gearbox and final drive.
    pub gearbox: Gearbox,
    /// Losses between motor shaft and wheels.
    pub driveline: Driveline,
    /// Traction motor.
    pub motor: Motor,
    /// Traction battery.
    pub battery: Battery,
    /// Auxiliary load.
    pub aux: Aux,
    /// Brake blending.
    pub brakes: Brakes,
    /// Driver (speed controller).
    pub driver: Driver,
    /// Battery and motor limits: enforced (the default) or only reported.
    #[serde(default)]
    pub limits: Limits,
    /// Integration step.
    #[serde(default)]
    pub solver: Solver,
    /// FASTSim 3's motor and battery models instead of the loss polynomial and the resistance
    /// (`drivecycle vehicle import`; see `crate::fastsim`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fastsim: Option<crate::fastsim::FastsimModel>,
    /// Air temperature, altitude and air density (optional: the study's fixed density).
    #[serde(default)]
    pub ambient: Ambient,
    /// Axle loads for the adhesion limit of the driven axle (optional: no such limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axles: Option<Axles>,
}

/// Where the air density comes from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AirDensity {
    /// `body.air_density_kg_m3`, the same everywhere (the study's way).
    #[default]
    Fixed,
    /// From the altitude (the cycle's `altitude_m`, else `ambient.altitude_m`) by the
    /// barometric formula, and the ambient temperature by the ideal gas law.
    Barometric,
}

/// The air around the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ambient {
    /// Air temperature, °C (25 when absent): the battery's start and surroundings, the
    /// resistance table, the auxiliary load table and the barometric air density.
    #[serde(default = "Ambient::default_temperature_c")]
    pub temperature_c: f64,
    /// Altitude where the cycle gives none, m (0 when absent).
    #[serde(default)]
    pub altitude_m: f64,
    /// `"fixed"` (default) or `"barometric"`.
    #[serde(default)]
    pub air_density: AirDensity,
}

impl Ambient {
    fn default_temperature_c() -> f64 {
        25.0
    }
}

impl Default for Ambient {
    fn default() -> Self {
        Ambient {
            temperature_c: Self::default_temperature_c(),
            altitude_m: 0.0,
            air_density: AirDensity::Fixed,
        }
    }
}

/// Which axle the motor drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DrivenAxle {
    /// Rear-wheel drive: acceleration loads it, braking unloads it.
    Rear,
    /// Front-wheel drive.
    Front,
    /// All wheels: the whole weight.
    All,
}

/// Axle geometry for the driven axle's normal load (static share plus longitudinal load
/// transfer), which times `road.adhesion_coefficient` bounds traction and regeneration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axles {
    /// `"rear"`, `"front"` or `"all"`.
    pub driven: DrivenAxle,
    /// Wheelbase L, m.
    pub wheelbase_m: f64,
    /// Horizontal distance from the front axle to the centre of gravity, m.
    pub cg_to_front_axle_m: f64,
    /// Height of the centre of gravity above the road, m.
    pub cg_height_m: f64,
}

/// Whether the limits act on the run or are only reported.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitMode {
    /// The battery's current and power limits cut traction (the friction brakes take the
    /// braking the motor may no longer regenerate), and the friction brakes keep the motor
    /// below its highest speed.
    #[default]
    Enforce,
    /// The limits are only reported (time over, peak): the study's way.
    Report,
}

/// The battery's current and power limits and how they act. The current limits are the
/// pack's (`max_discharge_current_a`, `max_charge_current_a`); the motor's speed limit is
/// `motor.max_speed_rpm`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// `"enforce"` (default) or `"report"`.
    #[serde(default)]
    pub mode: LimitMode,
    /// Largest power out of the battery terminals, kW (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_discharge_power_kw: Option<f64>,
    /// Largest power into the battery terminals, kW (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_charge_power_kw: Option<f64>,
}

/// The integration step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// Longest step, s: a cycle sample longer than this is split into equal sub-steps (the
    /// cycle speed interpolated linearly), so results do not depend on the cycle's own step.
    /// 0: one step per cycle sample (the study's way).
    #[serde(default = "Solver::default_max_step_s")]
    pub max_step_s: f64,
    /// Adaptive sub-steps, kW: a sample is split only as finely as it takes for the wheel
    /// power the cycle asks for to change by at most this much within a sub-step (never finer
    /// than `max_step_s`), so cruising and standing take one step and hard accelerations
    /// and braking the most. 0: every sample split to `max_step_s`.
    #[serde(default = "Solver::default_power_step_kw")]
    pub power_step_kw: f64,
}

impl Solver {
    fn default_max_step_s() -> f64 {
        0.1
    }

    fn default_power_step_kw() -> f64 {
        POWER_STEP_KW
    }
}

/// The default of `solver.power_step_kw` (docs/vehicle.md, `[solver]`: the largest that keeps
/// peak currents and energy within 1 % of a 0.05 s run on the bundled cycles).
pub const POWER_STEP_KW: f64 = 0.25;

impl Default for Solver {
    fn default() -> Self {
        Solver {
            max_step_s: Self::default_max_step_s(),
            power_step_kw: Self::default_power_step_kw(),
        }
    }
}

/// Masses, kg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mass {
    /// Curb mass after the conversion, kg.
    pub curb_kg: f64,
    /// Driver, kg.
    pub driver_kg: f64,
    /// Payload, kg.
    pub payload_kg: f64,
    /// δ: inertial mass / mass, for the rotating parts.
    pub rotating_mass_factor: f64,
}

/// Aerodynamic drag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// C_d.
    pub drag_coefficient: f64,
    /// ρ, kg/m³.
    pub air_density_kg_m3: f64,
    /// A_f, m²; or give `width_m` and `height_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frontal_area_m2: Option<f64>,
    /// Overall width, m (with `height_m`, instead of `frontal_area_m2`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_m: Option<f64>,
    /// Overall height, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_m: Option<f64>,
    /// Share of width × height that is frontal area (0.85 when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area_factor: Option<f64>,
}

/// Road and tyres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Road {
    /// k_R.
    pub rolling_coefficient: f64,
    /// Constant grade, % (rise/run × 100), used when the cycle has none.
    pub grade_pct: f64,
    /// φ: tyre–road adhesion, sets the largest brake force φ·m·g.
    pub adhesion_coefficient: f64,
}

/// Wheel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wheel {
    /// Rolling radius, m.
    pub radius_m: f64,
}

/// Gearbox and final drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gearbox {
    /// Gearbox ratios, 1st gear first.
    pub ratios: Vec<f64>,
    /// Final drive (axle) ratio.
    pub axle_ratio: f64,
    /// The gear the motor runs in (1-based); the conversion keeps it fixed. With a shift
    /// strategy, the gear a run starts in.
    pub selected_gear: u8,
    /// `"fixed"` (default: `selected_gear` throughout) or `"speed"` (shift at motor speeds).
    #[serde(default)]
    pub shift: ShiftStrategy,
    /// With `shift = "speed"`: shift up when the motor turns faster than this, rpm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upshift_rpm: Option<f64>,
    /// With `shift = "speed"`: shift down when the motor turns slower than this, rpm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub downshift_rpm: Option<f64>,
}

/// When the gearbox changes gear.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShiftStrategy {
    /// One gear, `selected_gear` (the study's conversion).
    #[default]
    Fixed,
    /// Up above `upshift_rpm`, down below `downshift_rpm` (motor speed, checked at the start
    /// of each step).
    Speed,
}

/// Losses between motor shaft and wheels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driveline {
    /// Share of shaft power that reaches the wheels (and, regenerating, of wheel power that
    /// reaches the shaft).
    pub efficiency: f64,
    /// Drag torque at the motor shaft while the vehicle moves, N·m.
    pub loss_torque_nm: f64,
    /// Moment of inertia of all wheels (with tyres, hubs, brake discs and half-shafts), kg·m²
    /// (0 when absent). Adds J/r² to the inertial mass.
    #[serde(default)]
    pub wheel_inertia_kg_m2: f64,
    /// Moment of inertia of the motor's rotor (and what turns at its speed), kg·m² (0 when
    /// absent). Adds J·G²/r² to the inertial mass, G the overall ratio of the gear in use.
    #[serde(default)]
    pub motor_inertia_kg_m2: f64,
}

/// Traction motor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// Peak torque, N·m.
    pub peak_torque_nm: f64,
    /// Peak power, kW.
    pub peak_power_kw: f64,
    /// Catalogue base speed (end of the constant-torque range), rpm.
    pub base_speed_rpm: f64,
    /// Highest speed, rpm; no torque above it.
    pub max_speed_rpm: f64,
    /// k_c: copper loss k_c·T², W/(N·m)².
    pub k_c_w_per_nm2: f64,
    /// k_i: iron loss k_i·ω, W/(rad/s).
    pub k_i_w_s_per_rad: f64,
    /// k_w: windage loss k_w·ω³, W/(rad/s)³.
    pub k_w_w_s3_per_rad3: f64,
    /// C: constant loss, W, drawn whenever the vehicle moves (and at standstill too when
    /// `constant_loss_at_standstill`).
    pub constant_loss_w: f64,
    /// Whether C is drawn while the vehicle stands still (false when absent: an idle drive
    /// switches its inverter off; the study's model keeps it on).
    #[serde(default)]
    pub constant_loss_at_standstill: bool,
    /// Regenerative torque limit as a share of the motoring limit at the same speed.
    pub regen_torque_fraction: f64,
    /// A CSV file of efficiency over torque × speed (path relative to the vehicle file) that
    /// replaces the loss polynomial k_c, k_i, k_w (`constant_loss_w` still adds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub efficiency_map_csv: Option<String>,
    /// The map read from `efficiency_map_csv` when the vehicle file was loaded.
    #[serde(skip)]
    pub efficiency_map: Option<Arc<EfficiencyMap>>,
}

/// Traction battery: a state-of-charge window and either cells in an arrangement or a pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Battery {
    /// Lowest usable state of charge, %.
    pub soc_min_pct: f64,
    /// Highest state of charge, %.
    pub soc_max_pct: f64,
    /// State of charge at the start of a run, %.
    pub soc_start_pct: f64,
    /// Cells and their arrangement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<Cells>,
    /// Or a whole pack.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pack: Option<Pack>,
    /// Open-circuit voltage against state of charge (optional: constant `voltage_v`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ocv: Option<Ocv>,
    /// Internal resistance against state of charge and temperature (optional: constant
    /// `resistance_ohm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resistance: Option<ResistanceTable>,
    /// Lumped thermal model of the pack (optional: the pack stays at the ambient temperature).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<Thermal>,
}

/// A built-in open-circuit voltage curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OcvCurve {
    /// A LiFePO4 cell's rest voltage at 5 % steps (Libre Solar BMS firmware), scaled by
    /// `voltage_v` / 3.2 V.
    Lifepo4,
}

/// Open-circuit voltage as a function of state of charge: a built-in `curve` or a table. The
/// voltages are per cell with `[battery.cells]` and for the pack with `[battery.pack]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ocv {
    /// A built-in curve, instead of the table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<OcvCurve>,
    /// State of charge at each point, %, increasing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soc_pct: Option<Vec<f64>>,
    /// Open-circuit voltage at each point, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage_v: Option<Vec<f64>>,
}

/// Internal resistance over state of charge × temperature, bilinear between the points and
/// held at the table's edges. Per cell with `[battery.cells]`, for the pack with
/// `[battery.pack]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResistanceTable {
    /// State of charge axis, %, increasing.
    pub soc_pct: Vec<f64>,
    /// Temperature axis, °C, increasing.
    pub temperature_c: Vec<f64>,
    /// One row per temperature, one value per state of charge, Ω.
    pub resistance_ohm: Vec<Vec<f64>>,
}

/// The pack as one thermal mass behind one thermal resistance to the ambient air, heated by
/// the I²R loss of its internal resistance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thermal {
    /// Heat capacity of the pack, J/K; or give `specific_heat_j_per_kg_k`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heat_capacity_j_per_k: Option<f64>,
    /// Specific heat of the cells, J/(kg·K), times the pack's cell mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specific_heat_j_per_kg_k: Option<f64>,
    /// Thermal resistance from the cells to the ambient air, K/W.
    pub thermal_resistance_k_per_w: f64,
    /// Temperature at the start of a run, °C (the ambient temperature when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_temperature_c: Option<f64>,
}

/// One cell type in `series` × `parallel`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cells {
    /// Nominal (open-circuit) voltage, V.
    pub voltage_v: f64,
    /// Capacity, A·h.
    pub capacity_ah: f64,
    /// Internal resistance, Ω.
    pub resistance_ohm: f64,
    /// Largest continuous discharge current, A.
    pub max_discharge_current_a: f64,
    /// Largest continuous charge current, A.
    pub max_charge_current_a: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Cells in series.
    pub series: u32,
    /// Strings in parallel.
    pub parallel: u32,
}

/// A whole pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pack {
    /// Nominal (open-circuit) voltage, V.
    pub voltage_v: f64,
    /// Capacity, A·h.
    pub capacity_ah: f64,
    /// Internal resistance, Ω.
    pub resistance_ohm: f64,
    /// Largest discharge current, A.
    pub max_discharge_current_a: f64,
    /// Largest charge current, A.
    pub max_charge_current_a: f64,
    /// Mass, kg.
    pub mass_kg: f64,
}

/// Auxiliary load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aux {
    /// Constant electrical load, W.
    pub power_w: f64,
    /// Heating and cooling: ambient temperatures, °C, increasing (optional, with
    /// `hvac_power_w`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hvac_temperature_c: Option<Vec<f64>>,
    /// The heating and cooling load at each of `hvac_temperature_c`, W, added to `power_w`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hvac_power_w: Option<Vec<f64>>,
}

/// Brake blending between the motor (regeneration) and the friction brakes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Brakes {
    /// Share of the demanded brake force asked of the motor, 0–1.
    pub regen_share: f64,
    /// Below this speed the friction brakes do all the braking, m/s.
    pub regen_cutoff_speed_mps: f64,
}

/// Which speed controller the driver is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Proportional only, as in the study.
    P,
    /// Proportional + integral with anti-windup (the integral stops while the pedal is saturated).
    Pi,
}

/// The driver: a controller from speed error to pedal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driver {
    /// P or PI.
    pub controller: ControllerKind,
    /// Pedal fraction per m/s of speed error.
    pub kp_per_mps: f64,
    /// Pedal fraction per metre of integrated speed error.
    pub ki_per_m: f64,
}

impl Driver {
    /// Switches to `kind`; a PI driver with no integral gain set gets 0.5 per metre.
    pub fn set_controller(&mut self, kind: ControllerKind) {
        self.controller = kind;
        if kind == ControllerKind::Pi && self.ki_per_m == 0.0 {
            self.ki_per_m = 0.5;
        }
    }
}

/// The allowed range of one parameter.
#[derive(Clone, Copy)]
enum Allowed {
    /// (0, ∞)
    Positive,
    /// [0, ∞)
    NonNegative,
    /// (lo, hi]
    OpenClosed(f64, f64),
    /// [lo, hi]
    Closed(f64, f64),
    /// (lo, hi)
    Open(f64, f64),
}

impl Allowed {
    fn holds(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                Allowed::Positive => x > 0.0,
                Allowed::NonNegative => x >= 0.0,
                Allowed::OpenClosed(a, b) => x > a && x <= b,
                Allowed::Closed(a, b) => x >= a && x <= b,
                Allowed::Open(a, b) => x > a && x < b,
            }
    }

    fn describe(self) -> String {
        match self {
            Allowed::Positive => "a finite number in (0, ∞)".into(),
            Allowed::NonNegative => "a finite number in [0, ∞)".into(),
            Allowed::OpenClosed(a, b) => format!("a finite number in ({a}, {b}]"),
            Allowed::Closed(a, b) => format!("a finite number in [{a}, {b}]"),
            Allowed::Open(a, b) => format!("a finite number in ({a}, {b})"),
        }
    }
}

/// The parameter checks of [`Vehicle::validate`], each error naming the file and key.
struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn bad(&self, key: &str, value: String, allowed: String) -> SimError {
        SimError::InvalidParameter {
            origin: self.origin.to_string(),
            key: key.to_string(),
            value,
            allowed,
        }
    }

    fn num(&self, key: &str, x: f64, a: Allowed) -> Result<(), SimError> {
        if a.holds(x) {
            Ok(())
        } else {
            Err(self.bad(key, x.to_string(), a.describe()))
        }
    }

    fn axis(&self, key: &str, a: &[f64]) -> Result<(), SimError> {
        crate::table::check_axis(a).map_err(|why| self.bad(key, format!("{a:?}"), why))
    }

    /// An axis of state of charge, %: increasing, within 0–100.
    fn soc_axis(&self, key: &str, a: &[f64]) -> Result<(), SimError> {
        self.axis(key, a)?;
        match a.iter().find(|x| !(0.0..=100.0).contains(*x)) {
            Some(x) => Err(self.bad(key, x.to_string(), "values in [0, 100]".into())),
            None => Ok(()),
        }
    }

    /// A table's values, one per point of its axis.
    fn same_len(&self, key: &str, len: usize, n: usize) -> Result<(), SimError> {
        if len == n {
            Ok(())
        } else {
            Err(self.bad(
                key,
                format!("{len} values"),
                format!("{n} values, one per point of its axis"),
            ))
        }
    }
}

impl Vehicle {
    /// The study's converted Nissan Frontier (the embedded `vehicles/nissan-frontier-ev.toml`).
    pub fn default_study() -> Self {
        match Self::from_toml_str(DEFAULT_VEHICLE_TOML, "built-in") {
            Ok(v) => v,
            // The embedded file is checked by this crate's tests; reaching this is a build bug.
            Err(e) => unreachable!("the embedded vehicle file is invalid: {e}"),
        }
    }

    /// Parses and validates a vehicle file's text. `origin` names it in errors. A motor
    /// efficiency map's path is taken relative to the working directory.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SimError> {
        Self::from_toml_in(text, origin, Path::new(""))
    }

    fn from_toml_in(text: &str, origin: &str, dir: &Path) -> Result<Self, SimError> {
        let mut v: Vehicle = toml::from_str(text).map_err(|e| SimError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        v.load_efficiency_map(dir)?;
        v.validate_as(origin)?;
        Ok(v)
    }

    /// The vehicle file at `path` ([`Vehicle::from_path`]), or the study's vehicle without one.
    pub fn from_path_or_study(path: Option<&Path>) -> Result<Self, SimError> {
        path.map_or_else(|| Ok(Vehicle::default_study()), Vehicle::from_path)
    }

    /// Reads, parses and validates a vehicle file. A motor efficiency map's path is taken
    /// relative to the file's directory.
    pub fn from_path(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        Self::from_toml_in(&text, &path.display().to_string(), dir)
    }

    /// Reads `motor.efficiency_map_csv` (relative to `dir`) into `motor.efficiency_map`; none
    /// when the file names no map.
    pub fn load_efficiency_map(&mut self, dir: &Path) -> Result<(), SimError> {
        self.motor.efficiency_map = match &self.motor.efficiency_map_csv {
            Some(name) => Some(Arc::new(EfficiencyMap::from_path(&dir.join(name))?)),
            None => None,
        };
        Ok(())
    }

    /// The vehicle as TOML (without the default file's comments).
    pub fn to_toml(&self) -> String {
        // Every field is a plain number, string, array or table, which TOML always represents.
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every parameter; the error names the key and its allowed range.
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_as("vehicle")
    }

    fn validate_as(&self, origin: &str) -> Result<(), SimError> {
        let ck = Check { origin };
        self.check_mass_body_road(&ck)?;
        self.check_gearbox(&ck)?;
        self.check_driveline_motor(&ck)?;
        self.check_battery(&ck)?;
        self.check_the_rest(&ck)
    }

    /// Masses, body, road and wheel.
    fn check_mass_body_road(&self, ck: &Check) -> Result<(), SimError> {
        use Allowed::*;
        let m = &self.mass;
        ck.num("mass.curb_kg", m.curb_kg, Positive)?;
        ck.num("mass.driver_kg", m.driver_kg, NonNegative)?;
        ck.num("mass.payload_kg", m.payload_kg, NonNegative)?;
        ck.num(
            "mass.rotating_mass_factor",
            m.rotating_mass_factor,
            Closed(1.0, 3.0),
        )?;

        let b = &self.body;
        ck.num("body.drag_coefficient", b.drag_coefficient, NonNegative)?;
        ck.num("body.air_density_kg_m3", b.air_density_kg_m3, Positive)?;
        match (b.frontal_area_m2, b.width_m, b.height_m) {
            (Some(a), None, None) => {
                ck.num("body.frontal_area_m2", a, Positive)?;
                if let Some(f) = b.area_factor {
                    return Err(ck.bad(
                        "body.area_factor",
                        f.to_string(),
                        "no area_factor beside frontal_area_m2 (it applies to width_m × height_m)"
                            .into(),
                    ));
                }
            }
            (None, Some(w), Some(h)) => {
                ck.num("body.width_m", w, Positive)?;
                ck.num("body.height_m", h, Positive)?;
                if let Some(f) = b.area_factor {
                    ck.num("body.area_factor", f, OpenClosed(0.0, 1.0))?;
                }
            }
            _ => {
                return Err(ck.bad(
                    "body.frontal_area_m2",
                    "(see body)".into(),
                    "either frontal_area_m2, or width_m and height_m (not both, not neither)"
                        .into(),
                ))
            }
        }

        let r = &self.road;
        ck.num(
            "road.rolling_coefficient",
            r.rolling_coefficient,
            NonNegative,
        )?;
        ck.num("road.grade_pct", r.grade_pct, Closed(-30.0, 30.0))?;
        ck.num(
            "road.adhesion_coefficient",
            r.adhesion_coefficient,
            OpenClosed(0.0, 1.5),
        )?;
        ck.num("wheel.radius_m", self.wheel.radius_m, Positive)?;

        Ok(())
    }

    /// Gear ratios and the shift strategy.
    fn check_gearbox(&self, ck: &Check) -> Result<(), SimError> {
        use Allowed::*;
        let g = &self.gearbox;
        if g.ratios.is_empty() {
            return Err(ck.bad(
                "gearbox.ratios",
                "[]".into(),
                "at least one gear ratio".into(),
            ));
        }
        for (i, &x) in g.ratios.iter().enumerate() {
            ck.num(&format!("gearbox.ratios[{i}]"), x, Positive)?;
        }
        ck.num("gearbox.axle_ratio", g.axle_ratio, Positive)?;
        if g.selected_gear == 0 || usize::from(g.selected_gear) > g.ratios.len() {
            return Err(ck.bad(
                "gearbox.selected_gear",
                g.selected_gear.to_string(),
                format!("a gear from 1 to {}", g.ratios.len()),
            ));
        }

        if g.shift == ShiftStrategy::Speed {
            let (Some(up), Some(down)) = (g.upshift_rpm, g.downshift_rpm) else {
                return Err(ck.bad(
                    "gearbox.upshift_rpm",
                    "(missing)".into(),
                    "upshift_rpm and downshift_rpm with shift = \"speed\"".into(),
                ));
            };
            ck.num("gearbox.downshift_rpm", down, Positive)?;
            ck.num(
                "gearbox.upshift_rpm",
                up,
                OpenClosed(down, self.motor.max_speed_rpm),
            )?;
            for (i, w) in g.ratios.windows(2).enumerate() {
                // After an upshift the motor must still turn faster than the downshift speed,
                // or the gearbox would shift back at once.
                if w[1] >= w[0] || up * w[1] / w[0] <= down {
                    return Err(ck.bad(
                        &format!("gearbox.ratios[{}]", i + 1),
                        w[1].to_string(),
                        format!(
                            "a ratio below ratios[{i}] = {} with upshift_rpm × ratios[{}] / \
                             ratios[{i}] above downshift_rpm (no shift back at once)",
                            w[0],
                            i + 1
                        ),
                    ));
                }
            }
        } else if let Some(x) = g.upshift_rpm.or(g.downshift_rpm) {
            return Err(ck.bad(
                "gearbox.upshift_rpm",
                x.to_string(),
                "shift speeds only with shift = \"speed\"".into(),
            ));
        }

        Ok(())
    }

    /// Driveline losses and inertias, and the motor.
    fn check_driveline_motor(&self, ck: &Check) -> Result<(), SimError> {
        use Allowed::*;
        let d = &self.driveline;
        ck.num("driveline.efficiency", d.efficiency, OpenClosed(0.0, 1.0))?;
        ck.num("driveline.loss_torque_nm", d.loss_torque_nm, NonNegative)?;
        ck.num(
            "driveline.wheel_inertia_kg_m2",
            d.wheel_inertia_kg_m2,
            NonNegative,
        )?;
        ck.num(
            "driveline.motor_inertia_kg_m2",
            d.motor_inertia_kg_m2,
            NonNegative,
        )?;

        let mo = &self.motor;
        ck.num("motor.peak_torque_nm", mo.peak_torque_nm, Positive)?;
        ck.num("motor.peak_power_kw", mo.peak_power_kw, Positive)?;
        ck.num("motor.base_speed_rpm", mo.base_speed_rpm, Positive)?;
        ck.num(
            "motor.max_speed_rpm",
            mo.max_speed_rpm,
            Open(mo.base_speed_rpm, f64::INFINITY),
        )?;
        ck.num("motor.k_c_w_per_nm2", mo.k_c_w_per_nm2, NonNegative)?;
        ck.num("motor.k_i_w_s_per_rad", mo.k_i_w_s_per_rad, NonNegative)?;
        ck.num("motor.k_w_w_s3_per_rad3", mo.k_w_w_s3_per_rad3, NonNegative)?;
        ck.num("motor.constant_loss_w", mo.constant_loss_w, NonNegative)?;
        ck.num(
            "motor.regen_torque_fraction",
            mo.regen_torque_fraction,
            Closed(0.0, 1.0),
        )?;
        if let (Some(name), None) = (&mo.efficiency_map_csv, &mo.efficiency_map) {
            return Err(ck.bad(
                "motor.efficiency_map_csv",
                name.clone(),
                "a map loaded with the vehicle (Vehicle::load_efficiency_map)".into(),
            ));
        }

        Ok(())
    }

    /// The battery: SoC window, cells or pack, OCV and resistance tables, thermal model.
    fn check_battery(&self, ck: &Check) -> Result<(), SimError> {
        use Allowed::*;
        let ba = &self.battery;
        ck.num("battery.soc_min_pct", ba.soc_min_pct, Closed(0.0, 100.0))?;
        ck.num(
            "battery.soc_max_pct",
            ba.soc_max_pct,
            OpenClosed(ba.soc_min_pct, 100.0),
        )?;
        ck.num(
            "battery.soc_start_pct",
            ba.soc_start_pct,
            Closed(ba.soc_min_pct, ba.soc_max_pct),
        )?;
        match (&ba.cells, &ba.pack) {
            (Some(c), None) => {
                ck.num("battery.cells.voltage_v", c.voltage_v, Positive)?;
                ck.num("battery.cells.capacity_ah", c.capacity_ah, Positive)?;
                ck.num("battery.cells.resistance_ohm", c.resistance_ohm, Positive)?;
                ck.num(
                    "battery.cells.max_discharge_current_a",
                    c.max_discharge_current_a,
                    Positive,
                )?;
                ck.num(
                    "battery.cells.max_charge_current_a",
                    c.max_charge_current_a,
                    Positive,
                )?;
                ck.num("battery.cells.mass_kg", c.mass_kg, Positive)?;
                for (key, n) in [
                    ("battery.cells.series", c.series),
                    ("battery.cells.parallel", c.parallel),
                ] {
                    if n == 0 {
                        return Err(ck.bad(key, "0".into(), "a whole number ≥ 1".into()));
                    }
                }
            }
            (None, Some(p)) => {
                ck.num("battery.pack.voltage_v", p.voltage_v, Positive)?;
                ck.num("battery.pack.capacity_ah", p.capacity_ah, Positive)?;
                ck.num("battery.pack.resistance_ohm", p.resistance_ohm, Positive)?;
                ck.num(
                    "battery.pack.max_discharge_current_a",
                    p.max_discharge_current_a,
                    Positive,
                )?;
                ck.num(
                    "battery.pack.max_charge_current_a",
                    p.max_charge_current_a,
                    Positive,
                )?;
                ck.num("battery.pack.mass_kg", p.mass_kg, Positive)?;
            }
            (c, _) => {
                return Err(ck.bad(
                    "battery.cells",
                    if c.is_some() {
                        "cells and pack"
                    } else {
                        "neither"
                    }
                    .into(),
                    "exactly one of [battery.cells] and [battery.pack]".into(),
                ))
            }
        }

        if let Some(o) = &ba.ocv {
            match (o.curve, &o.soc_pct, &o.voltage_v) {
                (Some(_), None, None) => {}
                (None, Some(s), Some(v)) => {
                    ck.soc_axis("battery.ocv.soc_pct", s)?;
                    ck.same_len("battery.ocv.voltage_v", v.len(), s.len())?;
                    for (i, &x) in v.iter().enumerate() {
                        ck.num(&format!("battery.ocv.voltage_v[{i}]"), x, Positive)?;
                    }
                }
                _ => {
                    return Err(ck.bad(
                        "battery.ocv",
                        "(see battery.ocv)".into(),
                        "either curve, or soc_pct and voltage_v".into(),
                    ))
                }
            }
        }
        if let Some(r) = &ba.resistance {
            ck.soc_axis("battery.resistance.soc_pct", &r.soc_pct)?;
            ck.axis("battery.resistance.temperature_c", &r.temperature_c)?;
            ck.same_len(
                "battery.resistance.resistance_ohm",
                r.resistance_ohm.len(),
                r.temperature_c.len(),
            )?;
            for (j, row) in r.resistance_ohm.iter().enumerate() {
                let key = format!("battery.resistance.resistance_ohm[{j}]");
                ck.same_len(&key, row.len(), r.soc_pct.len())?;
                for (i, &x) in row.iter().enumerate() {
                    ck.num(&format!("{key}[{i}]"), x, Positive)?;
                }
            }
        }
        if let Some(t) = &ba.thermal {
            match (t.heat_capacity_j_per_k, t.specific_heat_j_per_kg_k) {
                (Some(c), None) => ck.num("battery.thermal.heat_capacity_j_per_k", c, Positive)?,
                (None, Some(c)) => {
                    ck.num("battery.thermal.specific_heat_j_per_kg_k", c, Positive)?
                }
                _ => {
                    return Err(ck.bad(
                        "battery.thermal.heat_capacity_j_per_k",
                        "(see battery.thermal)".into(),
                        "either heat_capacity_j_per_k or specific_heat_j_per_kg_k".into(),
                    ))
                }
            }
            ck.num(
                "battery.thermal.thermal_resistance_k_per_w",
                t.thermal_resistance_k_per_w,
                Positive,
            )?;
            if let Some(x) = t.start_temperature_c {
                ck.num(
                    "battery.thermal.start_temperature_c",
                    x,
                    Closed(-60.0, 100.0),
                )?;
            }
        }

        Ok(())
    }

    /// Power limits, solver, FASTSim parts, auxiliaries, ambient, axles, brakes and driver.
    fn check_the_rest(&self, ck: &Check) -> Result<(), SimError> {
        use Allowed::*;
        let l = &self.limits;
        if let Some(p) = l.max_discharge_power_kw {
            ck.num("limits.max_discharge_power_kw", p, Positive)?;
        }
        if let Some(p) = l.max_charge_power_kw {
            ck.num("limits.max_charge_power_kw", p, Positive)?;
        }
        ck.num(
            "solver.max_step_s",
            self.solver.max_step_s,
            Closed(0.0, 10.0),
        )?;
        ck.num(
            "solver.power_step_kw",
            self.solver.power_step_kw,
            NonNegative,
        )?;

        if let Some(f) = &self.fastsim {
            f.validate(ck.origin)?;
        }
        ck.num("aux.power_w", self.aux.power_w, NonNegative)?;
        match (&self.aux.hvac_temperature_c, &self.aux.hvac_power_w) {
            (None, None) => {}
            (Some(t), Some(p)) => {
                ck.axis("aux.hvac_temperature_c", t)?;
                ck.same_len("aux.hvac_power_w", p.len(), t.len())?;
                for (i, &x) in p.iter().enumerate() {
                    ck.num(&format!("aux.hvac_power_w[{i}]"), x, NonNegative)?;
                }
            }
            (t, _) => {
                return Err(ck.bad(
                    if t.is_some() {
                        "aux.hvac_power_w"
                    } else {
                        "aux.hvac_temperature_c"
                    },
                    "(missing)".into(),
                    "hvac_temperature_c and hvac_power_w together".into(),
                ))
            }
        }
        let am = &self.ambient;
        ck.num(
            "ambient.temperature_c",
            am.temperature_c,
            Closed(-60.0, 60.0),
        )?;
        ck.num(
            "ambient.altitude_m",
            am.altitude_m,
            Closed(-500.0, 11_000.0),
        )?;
        if let Some(ax) = &self.axles {
            ck.num("axles.wheelbase_m", ax.wheelbase_m, Positive)?;
            ck.num(
                "axles.cg_to_front_axle_m",
                ax.cg_to_front_axle_m,
                Open(0.0, ax.wheelbase_m),
            )?;
            ck.num("axles.cg_height_m", ax.cg_height_m, Positive)?;
            let mu_h_l = self.road.adhesion_coefficient * ax.cg_height_m / ax.wheelbase_m;
            if ax.driven == DrivenAxle::Rear && mu_h_l >= 1.0 {
                return Err(ck.bad(
                    "axles.cg_height_m",
                    ax.cg_height_m.to_string(),
                    format!(
                        "adhesion × cg height / wheelbase below 1 for a rear drive (it is \
                         {mu_h_l}: the vehicle would tip over before the tyres slip)"
                    ),
                ));
            }
        }
        ck.num(
            "brakes.regen_share",
            self.brakes.regen_share,
            Closed(0.0, 1.0),
        )?;
        ck.num(
            "brakes.regen_cutoff_speed_mps",
            self.brakes.regen_cutoff_speed_mps,
            NonNegative,
        )?;
        ck.num("driver.kp_per_mps", self.driver.kp_per_mps, Positive)?;
        ck.num("driver.ki_per_m", self.driver.ki_per_m, NonNegative)?;
        if self.driver.controller == ControllerKind::Pi && self.driver.ki_per_m == 0.0 {
            return Err(ck.bad(
                "driver.ki_per_m",
                "0".into(),
                "a number in (0, ∞) when controller = \"pi\"".into(),
            ));
        }
        Ok(())
    }

    /// Total mass: curb + driver + payload, kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass.curb_kg + self.mass.driver_kg + self.mass.payload_kg
    }

    /// Frontal area, m²: as given, or width × height × area factor (0.85 by default).
    pub fn frontal_area_m2(&self) -> f64 {
        let b = &self.body;
        match (b.frontal_area_m2, b.width_m, b.height_m) {
            (Some(a), _, _) => a,
            (None, Some(w), Some(h)) => w * h * b.area_factor.unwrap_or(0.85),
            _ => f64::NAN,
        }
    }

    /// Overall ratio (gearbox × axle) of `gear` (1-based), if the gearbox has it.
    pub fn overall_ratio(&self, gear: u8) -> Option<f64> {
        let i = usize::from(gear).checked_sub(1)?;
        self.gearbox
            .ratios
            .get(i)
            .map(|r| r * self.gearbox.axle_ratio)
    }

    /// Overall ratio of the selected gear.
    pub fn selected_ratio(&self) -> f64 {
        self.overall_ratio(self.gearbox.selected_gear)
            .unwrap_or(f64::NAN)
    }

    /// The pack as a whole, from cells × arrangement or as given.
    pub fn pack(&self) -> PackSpec {
        match (&self.battery.cells, &self.battery.pack) {
            (Some(c), _) => {
                let (s, p) = (f64::from(c.series), f64::from(c.parallel));
                PackSpec {
                    voltage_v: c.voltage_v * s,
                    capacity_ah: c.capacity_ah * p,
                    resistance_ohm: c.resistance_ohm * s / p,
                    max_discharge_current_a: c.max_discharge_current_a * p,
                    max_charge_current_a: c.max_charge_current_a * p,
                    mass_kg: c.mass_kg * s * p,
                }
            }
            (None, Some(p)) => PackSpec {
                voltage_v: p.voltage_v,
                capacity_ah: p.capacity_ah,
                resistance_ohm: p.resistance_ohm,
                max_discharge_current_a: p.max_discharge_current_a,
                max_charge_current_a: p.max_charge_current_a,
                mass_kg: p.mass_kg,
            },
            (None, None) => PackSpec {
                voltage_v: f64::NAN,
                capacity_ah: f64::NAN,
                resistance_ohm: f64::NAN,
                max_discharge_current_a: f64::NAN,
                max_charge_current_a: f64::NAN,
                mass_kg: f64::NAN,
            },
        }
    }
}

/// A LiFePO4 cell's open-circuit voltage, V, at 0, 5, … 100 % state of charge: the table of
/// Libre Solar's BMS firmware (github.com/LibreSolar/bms-firmware, `app/src/bms_common.c`,
/// `ocv_lfp`, listed there from 100 % down), for a 3.2 V nominal cell.
pub const LIFEPO4_OCV_V: [f64; 21] = [
    2.833, 3.132, 3.177, 3.190, 3.213, 3.226, 3.240, 3.252, 3.262, 3.264, 3.265, 3.268, 3.271,
    3.275, 3.283, 3.296, 3.304, 3.308, 3.309, 3.314, 3.392,
];

/// Air density at `altitude_m` and `temperature_c`, kg/m³: the pressure of the International
/// Standard Atmosphere's troposphere, p = p₀·(1 − L·h/T₀)^(g·M/(R·L)) (ISO 2533; the
/// "barometric formula"), and the ideal gas at the actual air temperature, ρ = p·M/(R·T).
/// Altitudes are held to −500…11 000 m, where that formula holds.
pub fn air_density_kg_m3(altitude_m: f64, temperature_c: f64) -> f64 {
    const P0_PA: f64 = 101_325.0;
    const T0_K: f64 = 288.15;
    const LAPSE_K_PER_M: f64 = 0.0065;
    const M_KG_PER_MOL: f64 = 0.028_964_4;
    const R_J_PER_MOL_K: f64 = 8.314_462_618;
    let h = altitude_m.clamp(-500.0, 11_000.0);
    let exponent = GRAVITY_MPS2 * M_KG_PER_MOL / (R_J_PER_MOL_K * LAPSE_K_PER_M);
    let p = P0_PA * (1.0 - LAPSE_K_PER_M * h / T0_K).powf(exponent);
    p * M_KG_PER_MOL / (R_J_PER_MOL_K * (temperature_c + 273.15))
}

impl Vehicle {
    /// Cells in series and strings in parallel (1, 1 for a pack given whole).
    fn arrangement(&self) -> (f64, f64) {
        match &self.battery.cells {
            Some(c) => (f64::from(c.series), f64::from(c.parallel)),
            None => (1.0, 1.0),
        }
    }

    /// The pack's open-circuit voltage against state of charge (%), if the file gives one.
    pub fn pack_ocv_curve(&self) -> Option<Curve> {
        let o = self.battery.ocv.as_ref()?;
        let (s, _) = self.arrangement();
        match (o.curve, &o.soc_pct, &o.voltage_v) {
            (Some(OcvCurve::Lifepo4), _, _) => {
                let soc = (0..LIFEPO4_OCV_V.len()).map(|i| 5.0 * i as f64).collect();
                let nominal = match (&self.battery.cells, &self.battery.pack) {
                    (Some(c), _) => c.voltage_v,
                    (None, Some(p)) => p.voltage_v,
                    (None, None) => f64::NAN,
                };
                Some(Curve::new(soc, LIFEPO4_OCV_V.to_vec()).scaled(s * nominal / 3.2))
            }
            (None, Some(x), Some(y)) => Some(Curve::new(x.clone(), y.clone()).scaled(s)),
            _ => None,
        }
    }

    /// The pack's internal resistance over (state of charge %, temperature °C), if given.
    pub fn pack_resistance_grid(&self) -> Option<Grid> {
        let r = self.battery.resistance.as_ref()?;
        let (s, p) = self.arrangement();
        let z = r
            .resistance_ohm
            .iter()
            .flat_map(|row| row.iter().map(|x| x * s / p))
            .collect();
        Some(Grid::new(r.soc_pct.clone(), r.temperature_c.clone(), z))
    }

    /// The pack's heat capacity, J/K, with the thermal model on.
    pub fn pack_heat_capacity_j_per_k(&self) -> Option<f64> {
        let t = self.battery.thermal.as_ref()?;
        // The pack's mass is the cells' (cell mass × count) or the pack's as given.
        t.heat_capacity_j_per_k
            .or_else(|| t.specific_heat_j_per_kg_k.map(|c| c * self.pack().mass_kg))
    }

    /// Auxiliary load at the ambient temperature, W: `power_w` plus the heating and cooling
    /// table's value there (linear between its points, held beyond its ends).
    pub fn aux_power_w(&self) -> f64 {
        let a = &self.aux;
        let hvac = match (&a.hvac_temperature_c, &a.hvac_power_w) {
            (Some(t), Some(p)) => Curve::new(t.clone(), p.clone()).at(self.ambient.temperature_c),
            _ => 0.0,
        };
        a.power_w + hvac
    }
}

/// Pack-level battery figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PackSpec {
    /// Open-circuit voltage, V.
    pub voltage_v: f64,
    /// Capacity, A·h.
    pub capacity_ah: f64,
    /// Internal resistance, Ω.
    pub resistance_ohm: f64,
    /// Largest discharge current, A.
    pub max_discharge_current_a: f64,
    /// Largest charge current, A.
    pub max_charge_current_a: f64,
    /// Cell (or pack) mass, kg.
    pub mass_kg: f64,
}

impl PackSpec {
    /// Energy at the nominal voltage, kWh.
    pub fn energy_kwh(&self) -> f64 {
        self.voltage_v * self.capacity_ah / 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(edit: impl Fn(&str) -> String) -> Result<Vehicle, SimError> {
        Vehicle::from_toml_str(&edit(DEFAULT_VEHICLE_TOML), "edited.toml")
    }

    #[test]
    fn default_file_is_the_study_vehicle() {
        let v = Vehicle::default_study();
        assert_eq!(v.mass_kg(), 1450.0); // section 3.4.1.3
        assert_eq!(v.frontal_area_m2(), 2.3);
        // Table 6's overall ratios are gearbox × 3.55.
        let overall: Vec<f64> = (1..=5).map(|g| v.overall_ratio(g).unwrap()).collect();
        for (got, want) in overall.iter().zip([11.786, 6.745, 4.6505, 3.55, 2.982]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        let p = v.pack();
        assert!((p.voltage_v - 96.0).abs() < 1e-9); // 30 × 3.2 V
        assert!((p.capacity_ah - 200.0).abs() < 1e-9); // 2 × 100 A·h
        assert!((p.resistance_ohm - 0.009).abs() < 1e-12); // 30 × 0.6 mΩ / 2
        assert!((p.max_discharge_current_a - 600.0).abs() < 1e-9); // section 4.2.2
        assert!((p.energy_kwh() - 19.2).abs() < 1e-9);
    }

    #[test]
    fn width_times_height_gives_the_studys_area() {
        let v = with(|t| t.replace("frontal_area_m2 = 2.3", "width_m = 1.689\nheight_m = 1.595"))
            .unwrap();
        // 0.85 × 1.689 × 1.595 = 2.28986 (section 3.4.1.2 prints 2.290).
        assert!((v.frontal_area_m2() - 2.289_861_75).abs() < 1e-9);
    }

    #[test]
    fn validation_is_idempotent_and_survives_a_round_trip() {
        let v = Vehicle::default_study();
        assert!(v.validate().is_ok());
        assert!(v.validate().is_ok());
        let again = Vehicle::from_toml_str(&v.to_toml(), "round trip").unwrap();
        assert_eq!(again, v);
        assert!(again.validate().is_ok());
        let e1 = with(|t| t.replace("curb_kg = 1355.0", "curb_kg = -1.0")).unwrap_err();
        let mut bad = v.clone();
        bad.mass.curb_kg = -1.0;
        let (a, b) = (bad.validate().unwrap_err(), bad.validate().unwrap_err());
        assert_eq!(a.to_string(), b.to_string());
        assert!(e1.to_string().contains("mass.curb_kg"));
    }

    #[test]
    fn a_typo_names_the_unknown_key() {
        let e = with(|t| t.replace("drag_coefficient", "drag_coeficient")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("edited.toml") && m.contains("drag_coeficient"),
            "{m}"
        );
    }

    #[test]
    fn negative_zero_nan_and_missing_name_the_key_and_range() {
        let e = with(|t| t.replace("peak_torque_nm = 200.0", "peak_torque_nm = -200.0"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("motor.peak_torque_nm") && e.contains("(0, ∞)"),
            "{e}"
        );
        let e = with(|t| t.replace("radius_m = 0.34", "radius_m = 0.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("wheel.radius_m") && e.contains("(0, ∞)"), "{e}");
        let e = with(|t| t.replace("drag_coefficient = 0.4313", "drag_coefficient = nan"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("body.drag_coefficient") && e.contains("NaN"),
            "{e}"
        );
        let e = with(|t| t.replace("regen_share = 0.5", "regen_share = 1.5"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("brakes.regen_share") && e.contains("[0, 1]"),
            "{e}"
        );
        let e = with(|t| t.replace("axle_ratio = 3.55", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("axle_ratio"), "{e}");
        let e = with(|t| t.replace("selected_gear = 2", "selected_gear = 6"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("gearbox.selected_gear") && e.contains("1 to 5"),
            "{e}"
        );
    }

    #[test]
    fn a_pack_can_replace_the_cells() {
        // Table 12's CTS96120 pack.
        let start = DEFAULT_VEHICLE_TOML.find("\n[battery.cells]").unwrap() + 1;
        let end = DEFAULT_VEHICLE_TOML.find("\n[aux]").unwrap() + 1;
        let text = format!(
            "{}[battery.pack]\nvoltage_v = 96.0\ncapacity_ah = 150.0\nresistance_ohm = 0.030\n\
             max_discharge_current_a = 300.0\nmax_charge_current_a = 150.0\nmass_kg = 140.0\n\n{}",
            &DEFAULT_VEHICLE_TOML[..start],
            &DEFAULT_VEHICLE_TOML[end..]
        );
        let v = Vehicle::from_toml_str(&text, "pack.toml").unwrap();
        assert!((v.pack().energy_kwh() - 14.4).abs() < 1e-9); // Table 12: 14.4 kWh
        let both = format!(
            "{}\n[battery.pack]\nvoltage_v = 96.0\ncapacity_ah = 150.0\nresistance_ohm = 0.030\n\
             max_discharge_current_a = 300.0\nmax_charge_current_a = 150.0\nmass_kg = 140.0\n",
            DEFAULT_VEHICLE_TOML
        );
        let e = Vehicle::from_toml_str(&both, "both.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("exactly one"), "{e}");
    }
}
