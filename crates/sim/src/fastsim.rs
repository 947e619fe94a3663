//! FASTSim 3 interchange: the component models of NREL FASTSim 3 (PyPI `fastsim` 3.1) that
//! drivecycle's own lack, and the import of its battery-electric vehicle files.
//!
//! FASTSim's electric machine has no torque–speed map: its efficiency is a function of the
//! output power as a share of its peak power (`eff_interp_achieved`), and it regenerates at the
//! efficiency of that table's first point (FASTSim 3.1 clamps a negative power share to the
//! grid's start: every regenerating step of its runs shows that one value). Its battery has no
//! voltage or resistance: a one-way efficiency, constant or a function of the C-rate of the
//! terminal power, turns terminal power into chemical power, and the state of charge is chemical
//! energy over the energy capacity. A vehicle file's `[fastsim]` table switches both on: the
//! motor's loss polynomial and the pack's resistance are then not used.

use serde::{Deserialize, Serialize};

use crate::vehicle::{
    Aux, Battery, Body, Brakes, ControllerKind, Driveline, Driver, Gearbox, LimitMode, Limits,
    Mass, Motor, Pack, Road, Solver, Vehicle, Wheel, RADPS_PER_RPM,
};
use crate::SimError;

/// Most points in a motor or battery efficiency table (FASTSim's own have 11).
pub const MAX_POINTS: usize = 32;

/// FASTSim's standard gravity, m/s² (its `uc::ACC_GRAV`; its rolling and grade powers use it).
pub const FASTSIM_GRAVITY_MPS2: f64 = 9.8;

/// The air density FASTSim 3.1 uses for drag, kg/m³: `Air::get_density(None, None)`, read off
/// its UDDS runs as drag power / (½·C_d·A·v̄³) (the same at every step; its history prints 1.2).
pub const FASTSIM_AIR_DENSITY_KG_M3: f64 = 1.172_847_69;

/// How a motor efficiency table is read between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Straight lines between points.
    Linear,
    /// The value of the point at or below (FASTSim's `Step: Lower`).
    StepLower,
}

/// The `[fastsim]` table of a vehicle file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastsimModel {
    /// Motor output power as a share of `motor.peak_power_kw`, increasing, from 0.
    pub motor_output_power_fraction: Vec<f64>,
    /// Motor efficiency (output / input) at each of those shares.
    pub motor_efficiency: Vec<f64>,
    /// `"linear"` or `"step_lower"`.
    pub motor_efficiency_interpolation: Interpolation,
    /// Efficiency while regenerating (electrical out / mechanical in).
    pub motor_regen_efficiency: f64,
    /// Battery one-way efficiency, constant (terminal / chemical power discharging, chemical /
    /// terminal charging); or give the two C-rate keys instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_efficiency: Option<f64>,
    /// C-rate of the terminal power (power / energy capacity per hour; negative charges),
    /// increasing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_c_rate_per_h: Option<Vec<f64>>,
    /// Battery one-way efficiency at each C-rate (linear between, held beyond the ends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_efficiency_by_c_rate: Option<Vec<f64>>,
}

/// A fixed-size table (so the motor and battery stay `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Table {
    n: usize,
    x: [f64; MAX_POINTS],
    y: [f64; MAX_POINTS],
    /// For each of `BUCKETS` equal parts of [x₀, xₙ₋₁], the first point above the part's start
    /// (within 1..n−1): where the segment search starts, so that a lookup costs a step or two
    /// rather than a binary search (the forward model reads the motor's table twice a step).
    first_above: [u8; BUCKETS],
    /// `BUCKETS` / (xₙ₋₁ − x₀); 0 when the points are not strictly increasing (then the
    /// lookup searches the whole table).
    buckets_per_x: f64,
}

/// Parts of a table's span with a precomputed segment (FASTSim's motor grid, 0 to 1 in steps of
/// 0.02 then 0.2, has at most one point in each of 64).
const BUCKETS: usize = 64;

impl Table {
    fn new(x: &[f64], y: &[f64]) -> Self {
        let mut t = Table {
            n: x.len().min(y.len()).min(MAX_POINTS),
            x: [0.0; MAX_POINTS],
            y: [0.0; MAX_POINTS],
            first_above: [0; BUCKETS],
            buckets_per_x: 0.0,
        };
        t.x[..t.n].copy_from_slice(&x[..t.n]);
        t.y[..t.n].copy_from_slice(&y[..t.n]);
        let xs = &t.x[..t.n];
        let increasing = xs.windows(2).all(|w| w[0] < w[1]);
        if let (true, Some(&x0), Some(&xn)) = (t.n >= 2 && increasing, xs.first(), xs.last()) {
            let width = (xn - x0) / BUCKETS as f64;
            // The bucket starts increase: one walk up the points finds each one's first above.
            let mut i = 1;
            for (b, first) in t.first_above.iter_mut().enumerate() {
                let start = x0 + b as f64 * width;
                while i + 1 < t.n && xs[i] <= start {
                    i += 1;
                }
                // n ≤ MAX_POINTS = 32, so i fits.
                *first = u8::try_from(i).unwrap_or(u8::MAX);
            }
            t.buckets_per_x = BUCKETS as f64 / (xn - x0);
        }
        t
    }

    /// The one value of a one-point table (held at every x).
    #[inline]
    fn constant(&self) -> Option<f64> {
        (self.n == 1).then_some(self.y[0])
    }

    /// The value at `x`, held beyond the ends.
    #[inline]
    fn at(&self, x: f64, interp: Interpolation) -> f64 {
        let (xs, ys) = (&self.x[..self.n], &self.y[..self.n]);
        let (Some(&x0), Some(&xn)) = (xs.first(), xs.last()) else {
            return 1.0;
        };
        if x <= x0 {
            return ys[0];
        }
        if x >= xn {
            return ys[self.n - 1];
        }
        // First point above x; 1 ≤ i < n because x0 < x < xn.
        let i = self.first_above_x(x);
        match interp {
            Interpolation::StepLower => ys[i - 1],
            Interpolation::Linear => {
                let u = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
                ys[i - 1] + u * (ys[i] - ys[i - 1])
            }
        }
    }

    /// The index of the first point above `x`, for x₀ < x < xₙ₋₁: what `partition_point`
    /// gives, found from x's bucket.
    #[inline]
    fn first_above_x(&self, x: f64) -> usize {
        let xs = &self.x[..self.n];
        if self.buckets_per_x <= 0.0 {
            return xs.partition_point(|&p| p <= x);
        }
        // `as` saturates (x − x₀ > 0 here); a bucket start that rounds to the other side of
        // a point only costs a step of the walks below, which end on the exact segment:
        // x_{i−1} ≤ x < x_i.
        let b = (((x - xs[0]) * self.buckets_per_x) as usize).min(BUCKETS - 1);
        let mut i = usize::from(self.first_above[b]);
        while i + 1 < self.n && xs[i] <= x {
            i += 1;
        }
        while i > 1 && xs[i - 1] > x {
            i -= 1;
        }
        i
    }
}

/// FASTSim's motor: efficiency by output power share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerMotor {
    table: Table,
    interp: Interpolation,
    regen_eff: f64,
    peak_w: f64,
}

impl PowerMotor {
    /// The motor of a vehicle with a `[fastsim]` table.
    pub fn new(v: &Vehicle) -> Option<Self> {
        let f = v.fastsim.as_ref()?;
        Some(PowerMotor {
            table: Table::new(&f.motor_output_power_fraction, &f.motor_efficiency),
            interp: f.motor_efficiency_interpolation,
            regen_eff: f.motor_regen_efficiency,
            peak_w: v.motor.peak_power_kw * 1000.0,
        })
    }

    /// Electrical input (negative: output) for shaft power `p_mech_w`, W.
    #[inline]
    pub fn electrical_w(&self, p_mech_w: f64) -> f64 {
        if p_mech_w >= 0.0 {
            p_mech_w / self.table.at(p_mech_w / self.peak_w, self.interp)
        } else {
            p_mech_w * self.regen_eff
        }
    }

    /// Loss for shaft power `p_mech_w`, W.
    #[inline]
    pub fn loss_w(&self, p_mech_w: f64) -> f64 {
        self.electrical_w(p_mech_w) - p_mech_w
    }

    /// The largest shaft power whose electrical input is at most `p_elec_w` (when charging,
    /// `p_elec_w` < 0: the shaft power that gives exactly that), W.
    pub fn mech_for_electrical_w(&self, p_elec_w: f64) -> f64 {
        if p_elec_w <= 0.0 {
            return p_elec_w / self.regen_eff;
        }
        // A step table makes the input fall where the efficiency steps up, so bisect for the
        // largest shaft power that fits rather than invert one segment.
        let (mut lo, mut hi) = (0.0, p_elec_w);
        if self.electrical_w(hi) <= p_elec_w {
            return hi;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.electrical_w(mid) <= p_elec_w {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The torque at `w_radps` whose electrical input is `p_elec_w` (see
    /// [`PowerMotor::mech_for_electrical_w`]), N·m; `None` when no torque draws that little.
    pub fn torque_for_electrical_w(&self, p_elec_w: f64, w_radps: f64) -> Option<f64> {
        if w_radps <= 0.0 {
            // No shaft power at rest: any torque draws nothing, and none regenerates.
            return Some(if p_elec_w >= 0.0 { f64::INFINITY } else { 0.0 });
        }
        Some(self.mech_for_electrical_w(p_elec_w) / w_radps)
    }
}

/// FASTSim's battery: a one-way efficiency between terminal and chemical power.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EfficiencyBattery {
    table: Table,
    /// Energy capacity per hour, W (C-rate 1).
    c1_w: f64,
}

impl EfficiencyBattery {
    /// The battery of a vehicle with a `[fastsim]` table.
    pub fn new(v: &Vehicle) -> Option<Self> {
        let f = v.fastsim.as_ref()?;
        let table = match (
            f.battery_efficiency,
            &f.battery_c_rate_per_h,
            &f.battery_efficiency_by_c_rate,
        ) {
            (Some(e), _, _) => Table::new(&[0.0], &[e]),
            (None, Some(x), Some(y)) => Table::new(x, y),
            _ => Table::new(&[0.0], &[1.0]),
        };
        Some(EfficiencyBattery {
            table,
            c1_w: v.pack().energy_kwh() * 1000.0,
        })
    }

    /// One-way efficiency at terminal power `p_w`.
    #[inline]
    pub fn efficiency(&self, p_w: f64) -> f64 {
        // A constant efficiency (FASTSim's `Constant`) needs no C-rate: no division.
        match self.table.constant() {
            Some(e) => e,
            None => self.table.at(p_w / self.c1_w, Interpolation::Linear),
        }
    }

    /// Chemical power for terminal power `p_w` (negative charges), W.
    #[inline]
    pub fn chemical_w(&self, p_w: f64) -> f64 {
        let e = self.efficiency(p_w);
        if p_w >= 0.0 {
            p_w / e
        } else {
            p_w * e
        }
    }
}

impl FastsimModel {
    /// Checks the table; errors name the key as `fastsim.KEY`.
    pub fn validate(&self, origin: &str) -> Result<(), SimError> {
        let bad = |key: &str, value: String, allowed: &str| SimError::InvalidParameter {
            origin: origin.to_string(),
            key: format!("fastsim.{key}"),
            value,
            allowed: allowed.to_string(),
        };
        let curve = |xk: &str, x: &[f64], yk: &str, y: &[f64]| -> Result<(), SimError> {
            if x.is_empty() || x.len() > MAX_POINTS {
                return Err(bad(
                    xk,
                    format!("{} points", x.len()),
                    &format!("1 to {MAX_POINTS} points"),
                ));
            }
            if x.len() != y.len() {
                return Err(bad(
                    yk,
                    format!("{} values", y.len()),
                    &format!("as many values as `{xk}` has points ({})", x.len()),
                ));
            }
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(bad(
                    &format!("{xk}[{i}]"),
                    x[i].to_string(),
                    "a finite number",
                ));
            }
            for (i, w) in x.windows(2).enumerate() {
                if w[1] <= w[0] {
                    return Err(bad(
                        &format!("{xk}[{}]", i + 1),
                        w[1].to_string(),
                        "finite numbers, strictly increasing",
                    ));
                }
            }
            if let Some(i) = y.iter().position(|&e| !(e > 0.0 && e <= 1.0)) {
                return Err(bad(
                    &format!("{yk}[{i}]"),
                    y[i].to_string(),
                    "an efficiency in (0, 1]",
                ));
            }
            Ok(())
        };
        curve(
            "motor_output_power_fraction",
            &self.motor_output_power_fraction,
            "motor_efficiency",
            &self.motor_efficiency,
        )?;
        if self.motor_output_power_fraction.first().copied() != Some(0.0) {
            return Err(bad(
                "motor_output_power_fraction[0]",
                format!("{:?}", self.motor_output_power_fraction.first()),
                "0 (the table starts at no power)",
            ));
        }
        let e = self.motor_regen_efficiency;
        if !(e > 0.0 && e <= 1.0) {
            return Err(bad(
                "motor_regen_efficiency",
                e.to_string(),
                "an efficiency in (0, 1]",
            ));
        }
        match (
            self.battery_efficiency,
            &self.battery_c_rate_per_h,
            &self.battery_efficiency_by_c_rate,
        ) {
            (Some(e), None, None) => {
                if !(e > 0.0 && e <= 1.0) {
                    return Err(bad(
                        "battery_efficiency",
                        e.to_string(),
                        "an efficiency in (0, 1]",
                    ));
                }
            }
            (None, Some(x), Some(y)) => {
                curve("battery_c_rate_per_h", x, "battery_efficiency_by_c_rate", y)?
            }
            _ => {
                return Err(bad(
                    "battery_efficiency",
                    "(see [fastsim])".into(),
                    "either battery_efficiency, or battery_c_rate_per_h with \
                     battery_efficiency_by_c_rate",
                ))
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Import of FASTSim 3 vehicle files (YAML).

/// Nominal pack voltage written for a FASTSim vehicle, V. FASTSim's battery has no voltage; with
/// the `[fastsim]` battery the voltage only scales the reported currents (and the current
/// limits are written from the same power, so they match).
pub const IMPORT_PACK_VOLTAGE_V: f64 = 360.0;

/// Top speed a FASTSim vehicle is given, km/h: FASTSim's motor has no speed limit, so the
/// imported one is far above any cycle.
pub const IMPORT_TOP_SPEED_KMH: f64 = 300.0;

/// A FASTSim 3 vehicle file read into a drivecycle vehicle, with notes on what was mapped how.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The vehicle (validated).
    pub vehicle: Vehicle,
    /// One line per derived value: what it is and where it comes from.
    pub notes: Vec<String>,
}

impl Imported {
    /// The vehicle file `vehicle import` writes: a header naming `origin` and the notes of how
    /// each value was mapped, as comments, then the vehicle's TOML.
    pub fn to_toml(&self, origin: &str) -> String {
        let mut out = format!(
            "# Imported by `drivecycle vehicle import` from the FASTSim 3 file {origin}.\n\
             # docs/vehicle.md (\"FASTSim vehicles\") says how each value is mapped:\n"
        );
        for n in &self.notes {
            out.push_str(&format!("#   {n}\n"));
        }
        out.push('\n');
        out.push_str(&self.vehicle.to_toml());
        out
    }
}

/// A dotted path into the YAML document and the value there.
struct Node<'a> {
    path: String,
    value: &'a serde_yaml_ng::Value,
}

impl<'a> Node<'a> {
    fn get(&self, key: &str, origin: &str) -> Result<Node<'a>, SimError> {
        let path = if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        };
        match self.value.get(key) {
            Some(v) if !v.is_null() => Ok(Node { path, value: v }),
            _ => Err(import_err(origin, format!("`{path}` is missing"))),
        }
    }

    fn opt(&self, key: &str) -> Option<Node<'a>> {
        let v = self.value.get(key)?;
        (!v.is_null()).then(|| Node {
            path: format!("{}.{key}", self.path),
            value: v,
        })
    }

    fn num(&self, origin: &str) -> Result<f64, SimError> {
        self.value
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| import_err(origin, format!("`{}` is not a finite number", self.path)))
    }

    fn nums(&self, origin: &str) -> Result<Vec<f64>, SimError> {
        let seq = self
            .value
            .as_sequence()
            .ok_or_else(|| import_err(origin, format!("`{}` is not a list", self.path)))?;
        seq.iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    import_err(
                        origin,
                        format!("`{}[{i}]` is not a finite number", self.path),
                    )
                })
            })
            .collect()
    }

    fn positive(&self, origin: &str) -> Result<f64, SimError> {
        let x = self.num(origin)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(import_err(
                origin,
                format!("`{}` = {x}; expected a number > 0", self.path),
            ))
        }
    }
}

fn import_err(origin: &str, message: String) -> SimError {
    SimError::Parse {
        origin: origin.to_string(),
        message,
    }
}

/// Reads a FASTSim 3 battery-electric vehicle (the YAML `Vehicle.to_yaml()` writes) and maps it
/// onto a drivecycle vehicle with a `[fastsim]` table. `origin` names the file in errors.
pub fn import_fastsim_yaml(text: &str, origin: &str) -> Result<Imported, SimError> {
    let doc: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(text).map_err(|e| import_err(origin, format!("not YAML: {e}")))?;
    let root = Node {
        path: String::new(),
        value: &doc,
    };
    let mut notes = Vec::new();
    let name = root
        .opt("name")
        .and_then(|n| n.value.as_str().map(str::to_string))
        .unwrap_or_else(|| "FASTSim vehicle".into());
    let pt = root.get("pt_type", origin)?;
    let Some(bev) = pt.opt("BEV") else {
        let kind = pt
            .value
            .as_mapping()
            .and_then(|m| m.keys().next())
            .and_then(|k| k.as_str())
            .unwrap_or("unknown");
        return Err(import_err(
            origin,
            format!("`pt_type` is {kind}; only battery-electric (BEV) vehicles can be imported"),
        ));
    };
    let eta_tx = match bev.get("transmission", origin)?.get("eff_interp", origin)? {
        n if n.value.is_number() => n.positive(origin)?,
        n => n.get("Constant", origin)?.positive(origin)?,
    };
    let chassis = ImportedChassis::read(&root, origin, &mut notes)?;
    let motor = ImportedMotor::read(&bev.get("em", origin)?, origin)?;
    let battery = ImportedBattery::read(&bev.get("res", origin)?, origin, &mut notes)?;
    let aux_w = root
        .get("pwr_aux_base_watts", origin)?
        .num(origin)?
        .max(0.0);
    let vehicle = mapped_vehicle(name, &chassis, eta_tx, motor, battery, aux_w, &mut notes);
    vehicle.validate_as_import(origin)?;
    Ok(Imported { vehicle, notes })
}

/// What the importer takes from FASTSim's `chassis` and the vehicle's mass.
struct ImportedChassis {
    mass_kg: f64,
    wheel_radius_m: f64,
    rotating_mass_factor: f64,
    /// Wheel–road friction coefficient.
    mu: f64,
    /// FASTSim's traction limit, N.
    traction_limit_n: f64,
    rolling_coefficient: f64,
    drag_coefficient: f64,
    frontal_area_m2: f64,
}

impl ImportedChassis {
    fn read(root: &Node<'_>, origin: &str, notes: &mut Vec<String>) -> Result<Self, SimError> {
        let ch = root.get("chassis", origin)?;
        // Mass: FASTSim's vehicle mass is the total every force uses.
        let mass_kg = root.get("mass_kilograms", origin)?.positive(origin)?;
        let r = ch.get("wheel_radius_meters", origin)?.positive(origin)?;
        let inertia = ch
            .get("wheel_inertia_kilogram_square_meters", origin)?
            .num(origin)?
            .max(0.0);
        let wheels = ch.get("num_wheels", origin)?.num(origin)?.max(0.0);
        // FASTSim adds ½·n·I·((v/r)² − (v₀/r)²)/dt to the tractive power: a mass of n·I/r².
        let delta = 1.0 + wheels * inertia / (r * r * mass_kg);
        notes.push(format!(
            "rotating_mass_factor {delta:.5} = 1 + {wheels} wheels × {inertia} kg·m² / ({r} m)² / {mass_kg} kg"
        ));
        // Traction limit as FASTSim computes it: μ·f_drive·m·g / (1 + h·μ/L), its cg height
        // signed by the drive axle.
        let mu = ch.get("wheel_fric_coef", origin)?.positive(origin)?;
        let f_drive = ch.get("drive_axle_weight_frac", origin)?.positive(origin)?;
        let h = ch.get("cg_height_meters", origin)?.num(origin)?;
        let l = ch.get("wheel_base_meters", origin)?.positive(origin)?;
        let f_trac_n = mu * f_drive * mass_kg * FASTSIM_GRAVITY_MPS2 / (1.0 + h * mu / l);
        Ok(Self {
            mass_kg,
            wheel_radius_m: r,
            rotating_mass_factor: delta,
            mu,
            traction_limit_n: f_trac_n,
            rolling_coefficient: ch.get("wheel_rr_coef", origin)?.num(origin)?,
            drag_coefficient: ch.get("drag_coef", origin)?.num(origin)?,
            frontal_area_m2: ch
                .get("frontal_area_square_meters", origin)?
                .positive(origin)?,
        })
    }
}

/// FASTSim's motor (`em`): peak output power and the efficiency table by output power share.
struct ImportedMotor {
    peak_power_w: f64,
    fractions: Vec<f64>,
    efficiencies: Vec<f64>,
    interpolation: Interpolation,
    regen_efficiency: f64,
}

impl ImportedMotor {
    fn read(em: &Node<'_>, origin: &str) -> Result<Self, SimError> {
        let peak_power_w = em.get("pwr_out_max_watts", origin)?.positive(origin)?;
        let ach = em.get("eff_interp_achieved", origin)?;
        let data = ach.get("data", origin)?;
        let grid = data.get("grid", origin)?;
        let grid0 = grid
            .value
            .as_sequence()
            .and_then(|s| s.first())
            .map(|v| Node {
                path: format!("{}[0]", grid.path),
                value: v,
            })
            .ok_or_else(|| {
                import_err(origin, format!("`{}` is not a list of one axis", grid.path))
            })?;
        let fractions = grid0.nums(origin)?;
        let efficiencies = data.get("values", origin)?.nums(origin)?;
        let strategy = ach.get("strategy", origin)?;
        let interpolation = if strategy.value.as_str() == Some("Linear") {
            Interpolation::Linear
        } else if strategy
            .opt("Step")
            .is_some_and(|s| s.value.as_str() == Some("Lower"))
        {
            Interpolation::StepLower
        } else {
            return Err(import_err(
                origin,
                format!(
                    "`{}`: only `Linear` and `Step: Lower` are supported",
                    strategy.path
                ),
            ));
        };
        Ok(Self {
            peak_power_w,
            regen_efficiency: efficiencies.first().copied().unwrap_or(1.0),
            fractions,
            efficiencies,
            interpolation,
        })
    }
}

/// FASTSim's battery (`res`).
struct ImportedBattery {
    energy_j: f64,
    peak_power_w: f64,
    soc_min: f64,
    soc_max: f64,
    mass_kg: f64,
    /// A constant one-way efficiency, or efficiencies by C-rate.
    efficiency: Option<f64>,
    c_rates_per_h: Option<Vec<f64>>,
    efficiency_by_c_rate: Option<Vec<f64>>,
}

impl ImportedBattery {
    fn read(res: &Node<'_>, origin: &str, notes: &mut Vec<String>) -> Result<Self, SimError> {
        let eff = res.get("eff_interp", origin)?;
        let (efficiency, c_rates_per_h, efficiency_by_c_rate) = if let Some(c) = eff.opt("Constant")
        {
            (Some(c.positive(origin)?), None, None)
        } else if let Some(ct) = eff.opt("CRateTemperature") {
            let (rates, at_t) = c_rate_column(res, &ct, origin, notes)?;
            (None, Some(rates), Some(at_t))
        } else {
            return Err(import_err(
                origin,
                format!(
                    "`{}`: only `Constant` and `CRateTemperature` are supported",
                    eff.path
                ),
            ));
        };
        Ok(Self {
            energy_j: res
                .get("energy_capacity_joules", origin)?
                .positive(origin)?,
            peak_power_w: res.get("pwr_out_max_watts", origin)?.positive(origin)?,
            soc_min: res.get("min_soc", origin)?.num(origin)?,
            soc_max: res.get("max_soc", origin)?.num(origin)?,
            mass_kg: res
                .opt("mass_kilograms")
                .and_then(|m| m.value.as_f64())
                .filter(|m| *m > 0.0)
                .unwrap_or(1.0),
            efficiency,
            c_rates_per_h,
            efficiency_by_c_rate,
        })
    }
}

/// A table over C-rate × temperature: FASTSim starts the pack at its thermal state's
/// temperature and, on these cycles, it stays within 0.2 K of it, so the column there
/// (C-rates, efficiencies).
fn c_rate_column(
    res: &Node<'_>,
    ct: &Node<'_>,
    origin: &str,
    notes: &mut Vec<String>,
) -> Result<(Vec<f64>, Vec<f64>), SimError> {
    let t_k = res
        .opt("thrml")
        .and_then(|t| t.opt("RESLumpedThermal"))
        .and_then(|t| t.opt("state"))
        .and_then(|s| s.opt("temperature_kelvin"))
        .map(|n| n.num(origin))
        .transpose()?
        .unwrap_or(295.15);
    let t_c = t_k - 273.15;
    let d = ct.get("data", origin)?;
    let g = d.get("grid", origin)?;
    let axes = g
        .value
        .as_sequence()
        .filter(|s| s.len() == 2)
        .ok_or_else(|| import_err(origin, format!("`{}` is not two axes", g.path)))?;
    let axis = |i: usize| {
        Node {
            path: format!("{}[{i}]", g.path),
            value: &axes[i],
        }
        .nums(origin)
    };
    let (rates, temps) = (axis(0)?, axis(1)?);
    let vals = d.get("values", origin)?;
    let rows = vals
        .value
        .as_sequence()
        .filter(|s| s.len() == rates.len())
        .ok_or_else(|| {
            import_err(
                origin,
                format!("`{}` is not {} rows", vals.path, rates.len()),
            )
        })?;
    let mut at_t = Vec::with_capacity(rates.len());
    for (i, row) in rows.iter().enumerate() {
        let row = Node {
            path: format!("{}[{i}]", vals.path),
            value: row,
        }
        .nums(origin)?;
        if row.len() != temps.len() {
            return Err(import_err(
                origin,
                format!(
                    "`{}[{i}]` has {} values, not {}",
                    vals.path,
                    row.len(),
                    temps.len()
                ),
            ));
        }
        at_t.push(Table::new(&temps, &row).at(t_c, Interpolation::Linear));
    }
    notes.push(format!(
        "battery efficiency by C-rate at the pack's starting {t_c:.2} °C (FASTSim's table is by C-rate and temperature)"
    ));
    Ok((rates, at_t))
}

/// The drivecycle vehicle the FASTSim parts map onto.
fn mapped_vehicle(
    name: String,
    ch: &ImportedChassis,
    eta_tx: f64,
    motor: ImportedMotor,
    battery: ImportedBattery,
    aux_w: f64,
    notes: &mut Vec<String>,
) -> Vehicle {
    let r = ch.wheel_radius_m;
    // A 1:1 drive: the motor turns with the wheels, its peak torque is the traction limit.
    let peak_torque_nm = ch.traction_limit_n * r / eta_tx;
    let w_top = IMPORT_TOP_SPEED_KMH / 3.6 / r;
    let base_rpm = motor.peak_power_w / peak_torque_nm / RADPS_PER_RPM;
    let max_rpm = (w_top / RADPS_PER_RPM).max(base_rpm * 1.01);
    notes.push(format!(
        "peak torque {peak_torque_nm:.1} N·m at the wheels = FASTSim's traction limit {:.0} N × {r} m / {eta_tx}",
        ch.traction_limit_n
    ));
    // 0.029 × 100 is 2.9000000000000004 in binary: round the shares to 1e-9 % for the file.
    let pct = |x: f64| (x * 1e11).round() / 1e9;
    let v_nom = IMPORT_PACK_VOLTAGE_V;
    let i_max = battery.peak_power_w / v_nom;
    Vehicle {
        name: format!("{name} (FASTSim 3)"),
        mass: Mass {
            curb_kg: ch.mass_kg,
            driver_kg: 0.0,
            payload_kg: 0.0,
            rotating_mass_factor: ch.rotating_mass_factor,
        },
        body: Body {
            drag_coefficient: ch.drag_coefficient,
            air_density_kg_m3: FASTSIM_AIR_DENSITY_KG_M3,
            frontal_area_m2: Some(ch.frontal_area_m2),
            width_m: None,
            height_m: None,
            area_factor: None,
        },
        road: Road {
            // FASTSim's rolling power uses g = 9.8; drivecycle's 9.80665.
            rolling_coefficient: ch.rolling_coefficient * FASTSIM_GRAVITY_MPS2
                / crate::GRAVITY_MPS2,
            grade_pct: 0.0,
            adhesion_coefficient: ch.mu.min(1.5),
        },
        wheel: Wheel { radius_m: r },
        gearbox: Gearbox {
            ratios: vec![1.0],
            axle_ratio: 1.0,
            selected_gear: 1,
            shift: Default::default(),
            upshift_rpm: None,
            downshift_rpm: None,
        },
        driveline: Driveline {
            efficiency: eta_tx,
            loss_torque_nm: 0.0,
            // FASTSim's wheel inertia is in the rotating-mass factor above.
            wheel_inertia_kg_m2: 0.0,
            motor_inertia_kg_m2: 0.0,
        },
        motor: Motor {
            peak_torque_nm,
            peak_power_kw: motor.peak_power_w / 1000.0,
            base_speed_rpm: base_rpm,
            max_speed_rpm: max_rpm,
            k_c_w_per_nm2: 0.0,
            k_i_w_s_per_rad: 0.0,
            k_w_w_s3_per_rad3: 0.0,
            constant_loss_w: 0.0,
            constant_loss_at_standstill: false,
            regen_torque_fraction: 1.0,
            efficiency_map_csv: None,
            efficiency_map: None,
        },
        battery: Battery {
            soc_min_pct: pct(battery.soc_min),
            soc_max_pct: pct(battery.soc_max),
            // FASTSim starts a battery-electric vehicle full.
            soc_start_pct: pct(battery.soc_max),
            cells: None,
            pack: Some(Pack {
                voltage_v: v_nom,
                capacity_ah: battery.energy_j / 3600.0 / v_nom,
                // Not used with the [fastsim] battery; a value the validation accepts.
                resistance_ohm: 1e-3,
                max_discharge_current_a: i_max,
                max_charge_current_a: i_max,
                mass_kg: battery.mass_kg,
            }),
            ocv: None,
            resistance: None,
            thermal: None,
        },
        aux: Aux {
            power_w: aux_w,
            hvac_temperature_c: None,
            hvac_power_w: None,
        },
        brakes: Brakes {
            // FASTSim regenerates all it can at any speed; friction brakes take the rest.
            regen_share: 1.0,
            regen_cutoff_speed_mps: 0.0,
        },
        driver: Driver {
            // FASTSim follows the trace exactly where it can: a stiff PI driver.
            controller: ControllerKind::Pi,
            kp_per_mps: 50.0,
            ki_per_m: 50.0,
        },
        limits: Limits {
            mode: LimitMode::Enforce,
            max_discharge_power_kw: Some(battery.peak_power_w / 1000.0),
            max_charge_power_kw: Some(battery.peak_power_w / 1000.0),
        },
        solver: Solver::default(),
        ambient: Default::default(),
        axles: None,
        fastsim: Some(FastsimModel {
            motor_output_power_fraction: motor.fractions,
            motor_efficiency: motor.efficiencies,
            motor_efficiency_interpolation: motor.interpolation,
            motor_regen_efficiency: motor.regen_efficiency,
            battery_efficiency: battery.efficiency,
            battery_c_rate_per_h: battery.c_rates_per_h,
            battery_efficiency_by_c_rate: battery.efficiency_by_c_rate,
        }),
    }
}

impl Vehicle {
    fn validate_as_import(&self, origin: &str) -> Result<(), SimError> {
        self.validate()
            .map_err(|e| import_err(origin, format!("the mapped vehicle is invalid: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_interpolate_as_fastsim_does() {
        let t = Table::new(&[0.0, 0.1, 0.2], &[0.8, 0.9, 0.95]);
        assert!((t.at(0.05, Interpolation::Linear) - 0.85).abs() < 1e-12);
        assert_eq!(t.at(0.05, Interpolation::StepLower), 0.8);
        assert_eq!(t.at(0.1, Interpolation::StepLower), 0.9);
        assert_eq!(t.at(-1.0, Interpolation::Linear), 0.8);
        assert_eq!(t.at(5.0, Interpolation::Linear), 0.95);
    }

    #[test]
    fn the_bucket_index_finds_the_segment_a_binary_search_finds() {
        // FASTSim's motor grid (two points in some buckets' reach), an uneven one, and a
        // C-rate axis that starts below zero; each read at its points, one ulp either side of
        // them and of every bucket start, and between: the segment must be the one
        // `partition_point` (the definition: first point above x) gives.
        let grids: [&[f64]; 3] = [
            &[0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0],
            &[0.0, 0.001, 0.0011, 0.5, 0.5000001, 0.9, 1.0],
            &[-3.0, -0.5, 0.1, 0.5, 2.0],
        ];
        for xs in grids {
            let t = Table::new(xs, &vec![0.9; xs.len()]);
            assert!(t.buckets_per_x > 0.0);
            let (x0, xn) = (xs[0], xs[xs.len() - 1]);
            let mut probes: Vec<f64> = xs.to_vec();
            for b in 0..=BUCKETS {
                probes.push(x0 + b as f64 * (xn - x0) / BUCKETS as f64);
            }
            probes.extend((0..1000).map(|k| x0 + (xn - x0) * k as f64 / 999.0));
            for x in probes.clone() {
                probes.push(x.next_up());
                probes.push(x.next_down());
            }
            let mut checked = 0;
            for x in probes.into_iter().filter(|&x| x > x0 && x < xn) {
                assert_eq!(
                    t.first_above_x(x),
                    xs.partition_point(|&p| p <= x),
                    "x = {x:e} on {xs:?}"
                );
                checked += 1;
            }
            assert!(checked > 1000);
        }
        // Points out of order (no bucket index): the whole-table search.
        let t = Table::new(&[0.0, 0.5, 0.2, 1.0], &[0.8, 0.9, 0.95, 0.9]);
        assert_eq!(t.buckets_per_x, 0.0);
        assert_eq!(
            t.first_above_x(0.6),
            [0.0, 0.5, 0.2, 1.0].partition_point(|&p| p <= 0.6)
        );
    }

    #[test]
    fn motor_power_matches_a_fastsim_step() {
        // FASTSim 3.1, 2022 Renault Zoe ZE50 on UDDS, step 100: 8674.044 W out of a 100 kW motor
        // (share 0.08674, between 0.08 → 0.91 and 0.1 → 0.92: 0.913370) draws 9496.745 W.
        let m = PowerMotor {
            table: Table::new(
                &[0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0],
                &[
                    0.84, 0.86, 0.88, 0.9, 0.91, 0.92, 0.94, 0.95, 0.95, 0.94, 0.93,
                ],
            ),
            interp: Interpolation::Linear,
            regen_eff: 0.84,
            peak_w: 100_000.0,
        };
        assert!((m.electrical_w(8674.044033) - 9496.744958).abs() < 1e-3);
        // Step 33 regenerates 942.090 W at the shaft and returns 791.356 W (× 0.84).
        assert!((m.electrical_w(-942.090470) + 791.355995).abs() < 1e-3);
        let p = m.mech_for_electrical_w(9496.744958);
        assert!((p - 8674.044033).abs() < 1e-3, "{p}");
    }

    #[test]
    fn battery_efficiency_by_c_rate_matches_a_fastsim_step() {
        // FASTSim 3.1, 2020 Chevrolet Bolt EV on UDDS, step 100: 8706.619 W at the terminals
        // of a 66 kWh pack (C-rate 0.13192) gives 8731.817 W chemical. Its table at 22 °C:
        // C 0.1 → 0.997884 − (1/23)·(0.997884 − 0.996494) = 0.997823, C 0.5 → 0.988930.
        let b = EfficiencyBattery {
            table: Table::new(&[0.1, 0.5], &[0.997823_2, 0.988929_7]),
            c1_w: 237_600_000.0 / 3600.0,
        };
        assert!((b.chemical_w(8706.619357) - 8731.817032).abs() < 0.05);
        // Charging: −23913.727 W at the terminals stores 23723.248 W (step 116, C −0.362: held
        // at the table's first point here, 0.997823, so only roughly).
        assert!((b.chemical_w(-23_913.727) + 23_861.6).abs() < 1.0);
    }

    /// The keys `import_fastsim_yaml` reads, in FASTSim 3.1's layout, written by hand (values
    /// like its Zoe's, rounded).
    const MINIMAL: &str = "\
name: Test BEV
pt_type:
  BEV:
    res:
      pwr_out_max_watts: 100000.0
      energy_capacity_joules: 180000000.0
      eff_interp:
        Constant: 0.98
      min_soc: 0.05
      max_soc: 0.95
    em:
      pwr_out_max_watts: 80000.0
      eff_interp_achieved:
        data:
          grid:
            - [0.0, 0.5, 1.0]
          values: [0.8, 0.95, 0.9]
        strategy:
          Step: Lower
    transmission:
      eff_interp: 0.95
chassis:
  drag_coef: 0.3
  frontal_area_square_meters: 2.5
  wheel_rr_coef: 0.008
  wheel_inertia_kilogram_square_meters: 0.8
  num_wheels: 4
  wheel_radius_meters: 0.32
  cg_height_meters: 0.5
  wheel_fric_coef: 0.7
  drive_axle_weight_frac: 0.6
  wheel_base_meters: 2.6
mass_kilograms: 1500.0
pwr_aux_base_watts: 300.0
";

    #[test]
    fn a_hand_written_fastsim_file_maps_value_by_value() {
        let v = import_fastsim_yaml(MINIMAL, "t.yaml").unwrap().vehicle;
        assert_eq!(v.mass_kg(), 1500.0);
        // δ = 1 + 4 × 0.8 / 0.32² / 1500 = 1 + 3.2 / 153.6 = 1.0208333
        assert!((v.mass.rotating_mass_factor - 1.020_833_3).abs() < 1e-7);
        // 180 MJ = 50 kWh.
        assert!((v.pack().energy_kwh() - 50.0).abs() < 1e-9);
        assert_eq!((v.battery.soc_min_pct, v.battery.soc_max_pct), (5.0, 95.0));
        assert_eq!(v.battery.soc_start_pct, 95.0);
        assert_eq!(v.aux.power_w, 300.0);
        assert_eq!(v.driveline.efficiency, 0.95);
        // Traction: 0.7 × 0.6 × 1500 × 9.8 / (1 + 0.5 × 0.7 / 2.6) = 6174 / 1.134615 = 5441.4 N;
        // × 0.32 m / 0.95 = 1832.9 N·m at the wheels.
        assert!(
            (v.motor.peak_torque_nm - 1832.93).abs() < 0.01,
            "{}",
            v.motor.peak_torque_nm
        );
        let f = v.fastsim.as_ref().unwrap();
        assert_eq!(f.motor_efficiency_interpolation, Interpolation::StepLower);
        assert_eq!(f.motor_regen_efficiency, 0.8);
        assert_eq!(f.battery_efficiency, Some(0.98));
        // The TOML it becomes reads back as the same vehicle.
        let again = Vehicle::from_toml_str(&v.to_toml(), "again").unwrap();
        assert_eq!(again, v);
    }

    #[test]
    fn import_errors_name_the_file_and_the_key() {
        let e = import_fastsim_yaml(&MINIMAL.replace("  drag_coef: 0.3\n", ""), "a.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.yaml") && e.contains("`chassis.drag_coef` is missing"),
            "{e}"
        );
        let e = import_fastsim_yaml(
            &MINIMAL.replace("mass_kilograms: 1500.0", "mass_kilograms: -1"),
            "b.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`mass_kilograms` = -1"), "{e}");
        let e = import_fastsim_yaml(&MINIMAL.replace("  BEV:", "  HEV:"), "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("HEV") && e.contains("only battery-electric"),
            "{e}"
        );
        let e = import_fastsim_yaml("name: [unclosed\n", "d.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.yaml") && e.contains("line"), "{e}");
        let e = import_fastsim_yaml(
            &MINIMAL.replace("values: [0.8, 0.95, 0.9]", "values: [0.8, 1.95, 0.9]"),
            "e.yaml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("fastsim.motor_efficiency[1]"), "{e}");
    }

    #[test]
    fn the_forward_model_with_fastsims_parts_closes_its_energy_balance() {
        let v = import_fastsim_yaml(MINIMAL, "t.yaml").unwrap().vehicle;
        let c = drivecycle_cycle::Cycle::load("udds").unwrap();
        let s = crate::simulate_summary(&v, &c, &crate::SimOptions::default()).unwrap();
        let e = &s.energy;
        // Terminal energy = traction + motor loss + driveline loss + aux − wheel regeneration.
        let sum = e.traction_kwh + e.motor_loss_kwh + e.driveline_loss_kwh + e.aux_kwh
            - e.wheel_regen_kwh;
        assert!((e.battery_net_kwh / sum - 1.0).abs() < 1e-3, "{e:?}");
        // The constant 0.98: heat = out × (1/0.98 − 1) + in × (1 − 0.98).
        let heat = e.battery_out_kwh * (1.0 / 0.98 - 1.0) + e.battery_in_kwh * 0.02;
        assert!((e.battery_loss_kwh / heat - 1.0).abs() < 1e-9, "{e:?}");
        // State of charge: the chemical energy over 50 kWh.
        let drop = (e.battery_net_kwh + e.battery_loss_kwh) / 50.0 * 100.0;
        assert!((s.soc_start_pct - s.soc_final_pct - drop).abs() < 1e-9);
        // No loss polynomial: the motor loses what its table says. UDDS never asks this car for
        // half of its 80 kW, so the step table gives 0.8 throughout: 1/0.8 − 1 = 25 % of the
        // shaft power out (traction / 0.95), 20 % of the shaft power in (wheel regen × 0.95).
        let table = 0.25 * e.traction_kwh / 0.95 + 0.2 * e.wheel_regen_kwh * 0.95;
        assert!(
            (e.motor_loss_kwh / table - 1.0).abs() < 1e-3,
            "{} vs {table}",
            e.motor_loss_kwh
        );
        assert!(s.max_speed_error_kmh < 0.1, "{}", s.max_speed_error_kmh);
    }
}
