//! Parameter sweeps (the study's sections 4.3 and 4.4 in one call): one row per value and cycle,
//! with the quasi-static demand in the selected gear and the forward model's energy and range.
//! Runs are independent and spread over all cores.

use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

use drivecycle_cycle::Cycle;
use rayon::prelude::*;
use serde::Serialize;

use crate::analysis::analyze;
use crate::forward::{simulate_summary, SimOptions};
use crate::vehicle::Vehicle;
use crate::SimError;

/// A vehicle parameter to sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(
    feature = "clap",
    derive(clap::ValueEnum),
    value(rename_all = "snake_case")
)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Param {
    /// Total vehicle mass, kg (curb + driver + payload; the curb mass absorbs the change).
    MassKg,
    /// Rolling resistance coefficient k_R.
    RollingCoeff,
    /// Drag coefficient C_d.
    DragCoeff,
    /// Regeneration share, 0–1.
    RegenShare,
    /// Gear, 1-based (values are rounded to whole gears).
    Gear,
    /// Auxiliary load, W.
    AuxW,
}

/// A parameter and the evenly spaced values it is swept over. With the `clap` feature,
/// `sweep`'s flags.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SweepRange {
    /// The parameter to vary (mass_kg is the total mass; the curb mass takes the change).
    #[cfg_attr(feature = "clap", arg(long, value_enum))]
    pub param: Param,
    /// First value.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub from: f64,
    /// Last value.
    #[cfg_attr(feature = "clap", arg(long, allow_negative_numbers = true))]
    pub to: f64,
    /// Number of values, evenly spaced (ends included).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub steps: usize,
}

impl SweepRange {
    /// The values, checked ([`Param::values`]).
    pub fn values(&self) -> Result<Vec<f64>, SimError> {
        self.param.values(self.from, self.to, self.steps)
    }
}

/// `sweep --json`: the parameter's name and the rows.
#[derive(Debug, Serialize)]
pub struct SweepTable<'a> {
    pub param: &'a str,
    pub rows: &'a [SweepRow],
}

impl Param {
    /// Every parameter, in the order the command line lists them.
    pub const ALL: [Param; 6] = [
        Param::MassKg,
        Param::RollingCoeff,
        Param::DragCoeff,
        Param::RegenShare,
        Param::Gear,
        Param::AuxW,
    ];

    /// The name used on the command line and in output.
    pub fn name(self) -> &'static str {
        match self {
            Param::MassKg => "mass_kg",
            Param::RollingCoeff => "rolling_coeff",
            Param::DragCoeff => "drag_coeff",
            Param::RegenShare => "regen_share",
            Param::Gear => "gear",
            Param::AuxW => "aux_w",
        }
    }

    /// The vehicle with this parameter set to `x`, validated.
    pub fn apply(self, v: &Vehicle, x: f64) -> Result<Vehicle, SimError> {
        let mut out = v.clone();
        match self {
            Param::MassKg => out.mass.curb_kg = x - v.mass.driver_kg - v.mass.payload_kg,
            Param::RollingCoeff => out.road.rolling_coefficient = x,
            Param::DragCoeff => out.body.drag_coefficient = x,
            Param::RegenShare => out.brakes.regen_share = x,
            Param::Gear => {
                let g = x.round();
                if !(1.0..=255.0).contains(&g) {
                    return Err(SimError::Request {
                        message: format!("gear {x} is not a gear number"),
                    });
                }
                out.gearbox.selected_gear = g as u8;
            }
            Param::AuxW => out.aux.power_w = x,
        }
        out.validate().map_err(|e| SimError::Request {
            message: format!("{} = {x}: {e}", self.name()),
        })?;
        Ok(out)
    }

    /// `steps` evenly spaced values from `from` to `to` (whole numbers for gears).
    pub fn values(self, from: f64, to: f64, steps: usize) -> Result<Vec<f64>, SimError> {
        if !from.is_finite() || !to.is_finite() || steps == 0 {
            return Err(SimError::Request {
                message: format!(
                    "a sweep needs finite --from/--to and --steps ≥ 1 (got {from}, {to}, {steps})"
                ),
            });
        }
        let mut vals: Vec<f64> = if steps == 1 {
            vec![from]
        } else {
            let d = (to - from) / (steps - 1) as f64;
            (0..steps).map(|i| from + d * i as f64).collect()
        };
        if self == Param::Gear {
            for x in &mut vals {
                *x = x.round();
            }
            vals.dedup();
        }
        Ok(vals)
    }
}

impl FromStr for Param {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        Param::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| SimError::Request {
                message: format!(
                    "unknown sweep parameter `{s}`; expected one of {}",
                    Param::ALL.map(Param::name).join(", ")
                ),
            })
    }
}

/// One value on one cycle.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SweepRow {
    /// The parameter's value.
    pub value: f64,
    /// Cycle name.
    pub cycle: String,
    /// Quasi-static: largest motor torque in the selected gear, N·m (section 4.3.1).
    pub qs_max_torque_nm: f64,
    /// Quasi-static: peak traction power, kW (section 4.3.3).
    pub qs_peak_power_kw: f64,
    /// Quasi-static: traction energy per km, Wh/km (section 4.3.2).
    pub qs_wh_per_km: f64,
    /// Forward model: largest motor torque, N·m.
    pub max_torque_nm: f64,
    /// Forward model: peak motor shaft power, kW.
    pub peak_motor_power_kw: f64,
    /// Forward model: net battery energy per km, Wh/km.
    pub wh_per_km: f64,
    /// Forward model: state of charge at the end, %.
    pub soc_final_pct: f64,
    /// Forward model: range by section 3.10, km.
    pub range_soc_km: Option<f64>,
    /// Forward model: largest discharge current, A.
    pub max_discharge_current_a: f64,
}

/// Runs every value on every cycle, in parallel; rows in value order, then cycle order.
pub fn sweep(
    v: &Vehicle,
    param: Param,
    values: &[f64],
    cycles: &[Cycle],
) -> Result<Vec<SweepRow>, SimError> {
    let vehicles: Vec<Vehicle> = values
        .iter()
        .map(|&x| param.apply(v, x))
        .collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, usize)> = (0..values.len())
        .flat_map(|i| (0..cycles.len()).map(move |j| (i, j)))
        .collect();
    jobs.par_iter()
        .map(|&(i, j)| {
            let (veh, cyc) = (&vehicles[i], &cycles[j]);
            let a = analyze(veh, cyc);
            let s = simulate_summary(veh, cyc, &SimOptions::default())?;
            let gear = usize::from(veh.gearbox.selected_gear).saturating_sub(1);
            Ok(SweepRow {
                value: values[i],
                cycle: cyc.name.clone(),
                qs_max_torque_nm: a.gears.get(gear).map_or(f64::NAN, |g| g.max_torque_nm),
                qs_peak_power_kw: a.peak_power_kw,
                qs_wh_per_km: a.wh_per_km,
                max_torque_nm: s.max_torque_nm,
                peak_motor_power_kw: s.peak_motor_power_kw,
                wh_per_km: s.wh_per_km,
                soc_final_pct: s.soc_final_pct,
                range_soc_km: s.range_soc_km,
                max_discharge_current_a: s.max_discharge_current_a,
            })
        })
        .collect()
}

/// [`sweep`] one value at a time on all cores, adding each value's runs to `done` as they
/// finish (a front end draws the count); rows in value order, then cycle order.
pub fn sweep_counted(
    v: &Vehicle,
    param: Param,
    values: &[f64],
    cycles: &[Cycle],
    done: &AtomicUsize,
) -> Result<Vec<SweepRow>, SimError> {
    let rows = values
        .par_iter()
        .map(|&x| {
            let r = sweep(v, param, &[x], cycles);
            done.fetch_add(cycles.len(), Ordering::Relaxed);
            r
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(rows.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_grows_linearly_with_mass() {
        // Section 4.3.1: max torque varies linearly with mass. Quasi-static torque is
        // (k_R·m·g + m·a)·r/G + drag·r/G: affine in m, so equal steps give equal increments.
        let v = Vehicle::default_study();
        let hwfet = Cycle::load("hwfet").unwrap();
        let vals = Param::MassKg.values(1360.0, 2127.0, 3).unwrap();
        let rows = sweep(&v, Param::MassKg, &vals, &[hwfet]).unwrap();
        let d1 = rows[1].qs_max_torque_nm - rows[0].qs_max_torque_nm;
        let d2 = rows[2].qs_max_torque_nm - rows[1].qs_max_torque_nm;
        assert!(d1 > 0.0 && ((d1 - d2) / d1).abs() < 1e-6, "{d1} {d2}");
        // At the default 1450 kg the row equals the plain analysis (Table 7, gear 2: 117 N·m).
        let one = sweep(
            &v,
            Param::MassKg,
            &[1450.0],
            &[Cycle::load("hwfet").unwrap()],
        )
        .unwrap();
        assert!((one[0].qs_max_torque_nm - 117.0).abs() / 117.0 < 0.01);
    }

    #[test]
    fn more_regen_never_costs_energy() {
        let v = Vehicle::default_study();
        let c = Cycle::load("udds").unwrap();
        let vals = Param::RegenShare.values(0.0, 0.8, 5).unwrap();
        let rows = sweep(&v, Param::RegenShare, &vals, &[c]).unwrap();
        for w in rows.windows(2) {
            assert!(w[1].wh_per_km <= w[0].wh_per_km + 1e-9, "{w:?}");
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        assert!("mass"
            .parse::<Param>()
            .unwrap_err()
            .to_string()
            .contains("mass_kg"));
        let v = Vehicle::default_study();
        let e = Param::RegenShare.apply(&v, 2.0).unwrap_err().to_string();
        assert!(e.contains("regen_share = 2") && e.contains("[0, 1]"), "{e}");
        assert_eq!(
            Param::Gear.values(1.0, 5.0, 9).unwrap(),
            [1.0, 2.0, 3.0, 4.0, 5.0]
        );
    }

    #[test]
    fn the_counted_sweep_gives_the_rows_of_the_sweep_and_counts_every_run() {
        let v = Vehicle::default_study();
        let cycles = [Cycle::load("hwfet").unwrap(), Cycle::load("wltc2").unwrap()];
        let vals = Param::MassKg.values(1400.0, 1800.0, 3).unwrap();
        let done = AtomicUsize::new(0);
        let counted = sweep_counted(&v, Param::MassKg, &vals, &cycles, &done).unwrap();
        assert_eq!(counted, sweep(&v, Param::MassKg, &vals, &cycles).unwrap());
        assert_eq!(done.load(Ordering::Relaxed), 6);
    }
}
