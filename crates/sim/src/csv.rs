//! The simulator's results as CSV for people and spreadsheets: every step of a run, the rows
//! of a sweep. Units are in the column names; values are rounded to what the model resolves.

use std::io::{self, Write};

use crate::{Step, SweepRow};

/// The header of [`write_steps`].
pub const STEPS_HEADER: &str = "time_s,target_speed_kmh,speed_kmh,gear,motor_speed_rpm,\
torque_nm,motor_power_kw,motor_loss_kw,battery_power_kw,current_a,terminal_voltage_v,soc_pct,\
energy_out_kwh,energy_regen_kwh,open_circuit_voltage_v,cell_temperature_c";

/// Every step, one row each, under [`STEPS_HEADER`].
pub fn write_steps(w: &mut dyn Write, steps: &[Step]) -> io::Result<()> {
    writeln!(w, "{STEPS_HEADER}")?;
    for s in steps {
        writeln!(
            w,
            "{},{:.4},{:.4},{},{:.2},{:.3},{:.4},{:.4},{:.4},{:.3},{:.3},{:.5},{:.6},{:.6},\
             {:.4},{:.3}",
            s.time_s,
            s.target_speed_kmh,
            s.speed_kmh,
            s.gear,
            s.motor_speed_rpm,
            s.torque_nm,
            s.motor_power_kw,
            s.motor_loss_kw,
            s.battery_power_kw,
            s.current_a,
            s.terminal_voltage_v,
            s.soc_pct,
            s.energy_out_kwh,
            s.energy_regen_kwh,
            s.open_circuit_voltage_v,
            s.cell_temperature_c
        )?;
    }
    Ok(())
}

/// A sweep's rows; the first column is named for the parameter swept (`mass_kg`, …), and a
/// range the SoC never limits is an empty cell.
pub fn write_sweep(w: &mut dyn Write, param: &str, rows: &[SweepRow]) -> io::Result<()> {
    writeln!(
        w,
        "{param},cycle,qs_max_torque_nm,qs_peak_power_kw,qs_wh_per_km,max_torque_nm,\
         peak_motor_power_kw,wh_per_km,soc_final_pct,range_soc_km,max_discharge_current_a"
    )?;
    let opt = |x: Option<f64>| x.map_or(String::new(), |r| format!("{r:.2}"));
    for r in rows {
        writeln!(
            w,
            "{},{},{:.3},{:.4},{:.3},{:.3},{:.4},{:.3},{:.4},{},{:.2}",
            r.value,
            r.cycle,
            r.qs_max_torque_nm,
            r.qs_peak_power_kw,
            r.qs_wh_per_km,
            r.max_torque_nm,
            r.peak_motor_power_kw,
            r.wh_per_km,
            r.soc_final_pct,
            opt(r.range_soc_km),
            r.max_discharge_current_a
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_row_is_rounded_and_an_unlimited_range_is_empty() {
        let row = SweepRow {
            value: 1500.0,
            cycle: "UDDS".into(),
            qs_max_torque_nm: 123.45678,
            qs_peak_power_kw: 45.678912,
            qs_wh_per_km: 150.0,
            max_torque_nm: 120.0,
            peak_motor_power_kw: 44.44444,
            wh_per_km: 160.0,
            soc_final_pct: 80.123456,
            range_soc_km: None,
            max_discharge_current_a: 99.999,
        };
        let mut out = Vec::new();
        write_sweep(&mut out, "mass_kg", &[row]).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with("mass_kg,cycle,qs_max_torque_nm,"));
        // 123.45678 → 123.457 (3 places), 45.678912 → 45.6789 (4), 99.999 → 100.00 (2).
        assert_eq!(
            lines[1],
            "1500,UDDS,123.457,45.6789,150.000,120.000,44.4444,160.000,80.1235,,100.00"
        );
    }
}
