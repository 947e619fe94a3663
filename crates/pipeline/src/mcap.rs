//! MCAP files that Foxglove opens, as bytes: rows of named numbers on JSON channels, a drive
//! cycle, a simulation's steps. The caller writes the bytes where it likes.

use drivecycle_cycle::{Cycle, KMH_PER_MPS};
use drivecycle_sim::Step;

/// One JSON channel of an MCAP file: a topic, its schema name, its named columns and how to get
/// them from one row.
pub struct McapSeries<'a, T> {
    pub topic: &'a str,
    pub schema: &'a str,
    pub fields: &'a [&'a str],
    /// The row's values, in the order of `fields`.
    pub value: &'a dyn Fn(&T) -> Vec<f64>,
}

/// Every row at `time_s(row)` on every series, as an MCAP file.
pub fn series_bytes<T>(
    rows: impl IntoIterator<Item = T>,
    time_s: &dyn Fn(&T) -> f64,
    series: &[McapSeries<'_, T>],
) -> anyhow::Result<Vec<u8>> {
    let mut w = drivecycle_ingest::SeriesWriter::new(std::io::Cursor::new(Vec::new()), None)?;
    let ids = series
        .iter()
        .map(|s| w.add_series(s.topic, s.schema, s.fields))
        .collect::<Result<Vec<_>, _>>()?;
    for row in rows {
        for (s, id) in series.iter().zip(&ids) {
            w.write(*id, time_s(&row), &(s.value)(&row))?;
        }
    }
    Ok(w.finish()?.into_inner())
}

/// A cycle as MCAP: `/speed` with `speed_kmh` and `speed_mps` (and `/grade` when known).
pub fn cycle_bytes(c: &Cycle) -> anyhow::Result<Vec<u8>> {
    // MCAP log times cannot be negative: a cycle that starts before 0 s is shifted to 0.
    let t0 = c.time_s.first().copied().unwrap_or(0.0).min(0.0);
    let speed = |&i: &usize| vec![c.speed_mps[i] * KMH_PER_MPS, c.speed_mps[i]];
    let grade = |&i: &usize| vec![c.grade_at(i) * 100.0];
    let mut series = vec![McapSeries {
        topic: "/speed",
        schema: "drivecycle.CycleSpeed",
        fields: &["speed_kmh", "speed_mps"],
        value: &speed,
    }];
    if c.grade.is_some() {
        series.push(McapSeries {
            topic: "/grade",
            schema: "drivecycle.CycleGrade",
            fields: &["grade_pct"],
            value: &grade,
        });
    }
    series_bytes(0..c.len(), &|&i| c.time_s[i] - t0, &series)
}

/// A simulation's steps as MCAP JSON channels that Foxglove plots: speed, motor, battery,
/// energy.
pub fn steps_bytes(steps: &[Step]) -> anyhow::Result<Vec<u8>> {
    series_bytes(
        steps,
        &|s: &&Step| s.time_s,
        &[
            McapSeries {
                topic: "/speed",
                schema: "drivecycle.SimSpeed",
                fields: &["speed_kmh", "target_speed_kmh", "gear"],
                value: &|s: &&Step| vec![s.speed_kmh, s.target_speed_kmh, f64::from(s.gear)],
            },
            McapSeries {
                topic: "/motor",
                schema: "drivecycle.SimMotor",
                fields: &[
                    "torque_nm",
                    "motor_speed_rpm",
                    "motor_power_kw",
                    "motor_loss_kw",
                ],
                value: &|s: &&Step| {
                    vec![
                        s.torque_nm,
                        s.motor_speed_rpm,
                        s.motor_power_kw,
                        s.motor_loss_kw,
                    ]
                },
            },
            McapSeries {
                topic: "/battery",
                schema: "drivecycle.SimBattery",
                fields: &[
                    "current_a",
                    "terminal_voltage_v",
                    "battery_power_kw",
                    "soc_pct",
                    "open_circuit_voltage_v",
                    "cell_temperature_c",
                ],
                value: &|s: &&Step| {
                    vec![
                        s.current_a,
                        s.terminal_voltage_v,
                        s.battery_power_kw,
                        s.soc_pct,
                        s.open_circuit_voltage_v,
                        s.cell_temperature_c,
                    ]
                },
            },
            McapSeries {
                topic: "/energy",
                schema: "drivecycle.SimEnergy",
                fields: &["energy_out_kwh", "energy_regen_kwh"],
                value: &|s: &&Step| vec![s.energy_out_kwh, s.energy_regen_kwh],
            },
        ],
    )
}
