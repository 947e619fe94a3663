//! Battery sizing (the study's section 4.2.2): the energy a range needs on the hungriest cycle,
//! then cells in series for the controller voltage and strings in parallel for that energy and
//! for the peak current, and a forward run of the sized pack to check it.

use drivecycle_cycle::Cycle;
use serde::Serialize;

use crate::analysis::analyze;
use crate::forward::{simulate_summary, SimOptions};
use crate::vehicle::{Cells, Vehicle};
use crate::SimError;

/// Which energy per km sizes the pack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum SizingBasis {
    /// The study's method: quasi-static traction energy at the wheels (Table 10), no losses,
    /// no auxiliaries, the whole nominal energy usable.
    QuasiStatic,
    /// The forward model's net battery energy (losses and auxiliaries included), and only the
    /// state-of-charge window usable.
    Forward,
}

/// The cell to build the pack from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CellSpec {
    /// Nominal voltage, V.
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
}

impl CellSpec {
    /// The vehicle file's cells (`None` when it gives a whole pack instead).
    pub fn from_vehicle(v: &Vehicle) -> Option<Self> {
        v.battery.cells.as_ref().map(|c| CellSpec {
            voltage_v: c.voltage_v,
            capacity_ah: c.capacity_ah,
            resistance_ohm: c.resistance_ohm,
            max_discharge_current_a: c.max_discharge_current_a,
            max_charge_current_a: c.max_charge_current_a,
            mass_kg: c.mass_kg,
        })
    }

    /// The vehicle file's `[battery.cells]` for this cell in `series` × `parallel`.
    pub fn arranged(&self, series: u32, parallel: u32) -> Cells {
        Cells {
            voltage_v: self.voltage_v,
            capacity_ah: self.capacity_ah,
            resistance_ohm: self.resistance_ohm,
            max_discharge_current_a: self.max_discharge_current_a,
            max_charge_current_a: self.max_charge_current_a,
            mass_kg: self.mass_kg,
            series,
            parallel,
        }
    }
}

/// What to size for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingRequest {
    /// Range wanted, km.
    pub range_km: f64,
    /// Voltage the motor controller needs, V (section 4.2.2: 96 V).
    pub controller_voltage_v: f64,
    /// Power the current check is made at, kW (section 4.2.2 uses the motor's rated 40 kW).
    pub peak_power_kw: f64,
    /// The cell.
    pub cell: CellSpec,
    /// Which energy per km.
    pub basis: SizingBasis,
    /// Energy per km to use instead of the cycles', Wh/km.
    pub wh_per_km: Option<f64>,
}

/// What is asked of a pack, before the vehicle fills in what is not given
/// ([`SizingRequest::for_vehicle`]). With the `clap` feature, `size-battery`'s flags.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SizingTarget {
    /// Range wanted, km.
    #[cfg_attr(feature = "clap", arg(long))]
    pub range_km: f64,
    /// Energy per km to size for instead of the cycles', Wh/km.
    #[cfg_attr(feature = "clap", arg(long))]
    pub wh_per_km: Option<f64>,
    /// Controller voltage, V (default: the vehicle's pack voltage).
    #[cfg_attr(feature = "clap", arg(long = "voltage-v", value_name = "VOLTAGE_V"))]
    pub controller_voltage_v: Option<f64>,
    /// Power for the peak-current check, kW (default: the motor's peak power).
    #[cfg_attr(feature = "clap", arg(long))]
    pub peak_power_kw: Option<f64>,
    /// Which energy per km sizes the pack.
    #[cfg_attr(
        feature = "clap",
        arg(long, value_enum, default_value = "quasi-static")
    )]
    pub basis: SizingBasis,
}

impl SizingRequest {
    /// The request `target` makes of `vehicle`'s cells: at the vehicle's pack voltage and its
    /// motor's peak power unless `target` gives them. Errors when the vehicle file gives a whole
    /// pack: sizing arranges cells.
    pub fn for_vehicle(vehicle: &Vehicle, target: &SizingTarget) -> Result<Self, SimError> {
        let SizingTarget {
            range_km,
            wh_per_km,
            controller_voltage_v,
            peak_power_kw,
            basis,
        } = *target;
        let cell = CellSpec::from_vehicle(vehicle).ok_or_else(|| SimError::Request {
            message: "the vehicle file gives [battery.pack]; sizing needs a cell spec in \
                      [battery.cells]"
                .into(),
        })?;
        Ok(SizingRequest {
            range_km,
            controller_voltage_v: controller_voltage_v.unwrap_or_else(|| vehicle.pack().voltage_v),
            peak_power_kw: peak_power_kw.unwrap_or(vehicle.motor.peak_power_kw),
            cell,
            basis,
            wh_per_km,
        })
    }
}

/// Energy per km on one cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleEnergy {
    /// Cycle name.
    pub cycle: String,
    /// Quasi-static traction energy per km, Wh/km.
    pub quasi_static_wh_per_km: f64,
    /// Forward model, net battery energy per km with the vehicle's own pack, Wh/km.
    pub forward_wh_per_km: f64,
}

/// The sized pack and its checks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizingResult {
    /// The request.
    pub request: SizingRequest,
    /// Energy per km on each cycle.
    pub cycles: Vec<CycleEnergy>,
    /// The energy per km sized for (the largest, as section 4.2.1 advises), Wh/km.
    pub design_wh_per_km: f64,
    /// The cycle it comes from (`None` when given).
    pub design_cycle: Option<String>,
    /// Energy the range needs, kWh (range × Wh/km, divided by the window on the forward basis).
    pub energy_needed_kwh: f64,
    /// Cells in series: ⌈controller voltage / cell voltage⌉.
    pub series: u32,
    /// Strings the energy needs.
    pub parallel_for_energy: u32,
    /// Strings the peak current needs.
    pub parallel_for_current: u32,
    /// Strings chosen: the larger of the two.
    pub parallel: u32,
    /// Cells in all.
    pub cells: u32,
    /// Pack voltage, V.
    pub pack_voltage_v: f64,
    /// Pack capacity, A·h.
    pub pack_capacity_ah: f64,
    /// Pack nominal energy, kWh.
    pub pack_energy_kwh: f64,
    /// Mass of the cells (casing and busbars not included), kg.
    pub cell_mass_kg: f64,
    /// Current at the check power and controller voltage, A (section 4.2.2: 417 A).
    pub peak_current_a: f64,
    /// The pack's continuous discharge limit, A.
    pub pack_max_current_a: f64,
    /// Whether the peak current is within it.
    pub current_ok: bool,
    /// Vehicle mass with the sized pack's cells in place of the vehicle file's, kg.
    pub sized_vehicle_mass_kg: f64,
    /// Forward run of the sized pack on the design cycle (or the first): range, km.
    pub sized_range_km: Option<f64>,
    /// …and its largest battery current, A.
    pub sized_max_current_a: f64,
}

fn ceil_count(x: f64) -> Result<u32, SimError> {
    let c = x.ceil().max(1.0);
    if c.is_finite() && c <= f64::from(u32::MAX) {
        Ok(c as u32)
    } else {
        Err(SimError::Request {
            message: format!("the pack would need {x} cells or strings"),
        })
    }
}

/// Sizes a pack for `req` on `cycles` with vehicle `v`.
pub fn size_battery(
    v: &Vehicle,
    cycles: &[Cycle],
    req: &SizingRequest,
) -> Result<SizingResult, SimError> {
    let positive = [
        ("range_km", req.range_km),
        ("controller_voltage_v", req.controller_voltage_v),
        ("peak_power_kw", req.peak_power_kw),
        ("cell voltage_v", req.cell.voltage_v),
        ("cell capacity_ah", req.cell.capacity_ah),
        ("cell resistance_ohm", req.cell.resistance_ohm),
        (
            "cell max_discharge_current_a",
            req.cell.max_discharge_current_a,
        ),
        ("cell max_charge_current_a", req.cell.max_charge_current_a),
        ("cell mass_kg", req.cell.mass_kg),
    ];
    for (what, x) in positive
        .into_iter()
        .chain(req.wh_per_km.map(|w| ("wh_per_km", w)))
    {
        if !(x.is_finite() && x > 0.0) {
            return Err(SimError::Request {
                message: format!("{what} = {x}; expected a finite number > 0"),
            });
        }
    }
    if cycles.is_empty() && req.wh_per_km.is_none() {
        return Err(SimError::Request {
            message: "give at least one cycle or an energy per km".into(),
        });
    }
    let mut energies = Vec::with_capacity(cycles.len());
    for c in cycles {
        energies.push(CycleEnergy {
            cycle: c.name.clone(),
            quasi_static_wh_per_km: analyze(v, c).wh_per_km,
            forward_wh_per_km: simulate_summary(v, c, &SimOptions::default())?.wh_per_km,
        });
    }
    let pick = |e: &CycleEnergy| match req.basis {
        SizingBasis::QuasiStatic => e.quasi_static_wh_per_km,
        SizingBasis::Forward => e.forward_wh_per_km,
    };
    let hungriest = energies.iter().max_by(|a, b| pick(a).total_cmp(&pick(b)));
    let (design_wh_per_km, design_cycle) = match (req.wh_per_km, hungriest) {
        (Some(w), _) => (w, None),
        (None, Some(e)) => (pick(e), Some(e.cycle.clone())),
        (None, None) => (f64::NAN, None),
    };
    let window = match req.basis {
        SizingBasis::QuasiStatic => 1.0,
        SizingBasis::Forward => (v.battery.soc_max_pct - v.battery.soc_min_pct) / 100.0,
    };
    let energy_needed_kwh = req.range_km * design_wh_per_km / 1000.0 / window;
    let c = req.cell;
    let series = ceil_count(req.controller_voltage_v / c.voltage_v - 1e-9)?;
    let pack_voltage_v = f64::from(series) * c.voltage_v;
    let string_kwh = pack_voltage_v * c.capacity_ah / 1000.0;
    let parallel_for_energy = ceil_count(energy_needed_kwh / string_kwh - 1e-9)?;
    let peak_current_a = req.peak_power_kw * 1000.0 / req.controller_voltage_v;
    let parallel_for_current = ceil_count(peak_current_a / c.max_discharge_current_a - 1e-9)?;
    let parallel = parallel_for_energy.max(parallel_for_current);
    let cells = series
        .checked_mul(parallel)
        .ok_or_else(|| SimError::Request {
            message: format!("{series} × {parallel} cells is too many"),
        })?;
    let pack_max_current_a = f64::from(parallel) * c.max_discharge_current_a;

    // Check the sized pack in the forward model, the vehicle heavier or lighter by the
    // difference in cell mass.
    let cell_mass_kg = f64::from(cells) * c.mass_kg;
    let mut sized = v.clone();
    sized.mass.curb_kg = (v.mass.curb_kg + cell_mass_kg - v.pack().mass_kg).max(1.0);
    sized.battery.pack = None;
    sized.battery.cells = Some(c.arranged(series, parallel));
    let check_cycle = design_cycle
        .as_ref()
        .and_then(|n| cycles.iter().find(|c| &c.name == n))
        .or(cycles.first());
    let (sized_range_km, sized_max_current_a) = match check_cycle {
        Some(cy) => {
            let s = simulate_summary(&sized, cy, &SimOptions::default())?;
            (s.range_soc_km, s.max_discharge_current_a)
        }
        None => (None, f64::NAN),
    };
    Ok(SizingResult {
        request: req.clone(),
        cycles: energies,
        design_wh_per_km,
        design_cycle,
        energy_needed_kwh,
        series,
        parallel_for_energy,
        parallel_for_current,
        parallel,
        cells,
        pack_voltage_v,
        pack_capacity_ah: f64::from(parallel) * c.capacity_ah,
        pack_energy_kwh: f64::from(parallel) * string_kwh,
        cell_mass_kg,
        sized_vehicle_mass_kg: sized.mass_kg(),
        peak_current_a,
        pack_max_current_a,
        current_ok: peak_current_a <= pack_max_current_a,
        sized_range_km,
        sized_max_current_a,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study_request(wh_per_km: Option<f64>) -> SizingRequest {
        let v = Vehicle::default_study();
        SizingRequest {
            range_km: 120.0,
            controller_voltage_v: 96.0,
            peak_power_kw: 40.0,
            cell: CellSpec::from_vehicle(&v).unwrap(),
            basis: SizingBasis::QuasiStatic,
            wh_per_km,
        }
    }

    #[test]
    fn section_4_2_2_with_the_studys_mileage() {
        // 120 km × 174.3 Wh/km = 20.916 kWh; 40 kW / 96 V = 416.7 A; 30 cells for 96 V;
        // 2 strings of 300 A for the current. The energy needs 3 strings (2 give 19.2 kWh),
        // which the study's 30S2P / 60-cell choice overlooks.
        let v = Vehicle::default_study();
        let hwfet = Cycle::load("hwfet").unwrap();
        let r = size_battery(&v, &[hwfet], &study_request(Some(174.3))).unwrap();
        assert!((r.energy_needed_kwh - 20.916).abs() < 1e-9);
        assert_eq!(r.peak_current_a.round(), 417.0);
        assert_eq!(r.series, 30);
        assert_eq!(r.parallel_for_current, 2);
        assert_eq!(r.series * r.parallel_for_current, 60);
        assert_eq!(r.parallel_for_energy, 3);
        assert!(r.current_ok);
    }

    #[test]
    fn section_4_2_2_from_the_bundled_hwfet() {
        // Our HWFET mileage is 174.0 Wh/km over 16.507 km (the study: 2867 Wh / 16.45 km).
        let v = Vehicle::default_study();
        let hwfet = Cycle::load("hwfet").unwrap();
        let r = size_battery(&v, &[hwfet], &study_request(None)).unwrap();
        assert!(
            (r.energy_needed_kwh - 20.916).abs() / 20.916 < 0.01,
            "{r:?}"
        );
        assert_eq!(r.design_cycle.as_deref(), Some("hwfet"));
    }

    #[test]
    fn a_request_for_the_vehicle_fills_what_is_not_given() {
        let v = Vehicle::default_study();
        let target = |voltage, power, basis, wh_per_km| SizingTarget {
            range_km: 120.0,
            wh_per_km,
            controller_voltage_v: voltage,
            peak_power_kw: power,
            basis,
        };
        let r = SizingRequest::for_vehicle(&v, &target(None, None, SizingBasis::Forward, None))
            .unwrap();
        assert_eq!(r.controller_voltage_v, v.pack().voltage_v);
        assert_eq!(r.peak_power_kw, v.motor.peak_power_kw);
        assert_eq!(Some(r.cell), CellSpec::from_vehicle(&v));
        let asked = target(
            Some(72.0),
            Some(30.0),
            SizingBasis::QuasiStatic,
            Some(150.0),
        );
        let r = SizingRequest::for_vehicle(&v, &asked).unwrap();
        assert_eq!((r.controller_voltage_v, r.peak_power_kw), (72.0, 30.0));
        assert_eq!(r.wh_per_km, Some(150.0));
    }

    #[test]
    fn a_whole_pack_cannot_be_sized() {
        let mut v = Vehicle::default_study();
        v.battery.cells = None;
        let target = SizingTarget {
            range_km: 120.0,
            wh_per_km: None,
            controller_voltage_v: None,
            peak_power_kw: None,
            basis: SizingBasis::QuasiStatic,
        };
        let e = SizingRequest::for_vehicle(&v, &target).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the vehicle file gives [battery.pack]; sizing needs a cell spec in [battery.cells]"
        );
    }
}
