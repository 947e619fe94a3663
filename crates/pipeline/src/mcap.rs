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

/// The simulation's channels: topic (under `/` or `/sim/`), schema, fields, values of a step.
type StepSeries = (
    &'static str,
    &'static str,
    &'static [&'static str],
    fn(&Step) -> Vec<f64>,
);

const STEP_SERIES: [StepSeries; 4] = [
    (
        "speed",
        "drivecycle.SimSpeed",
        &["speed_kmh", "target_speed_kmh", "gear"],
        |s| vec![s.speed_kmh, s.target_speed_kmh, f64::from(s.gear)],
    ),
    (
        "motor",
        "drivecycle.SimMotor",
        &[
            "torque_nm",
            "motor_speed_rpm",
            "motor_power_kw",
            "motor_loss_kw",
        ],
        |s| {
            vec![
                s.torque_nm,
                s.motor_speed_rpm,
                s.motor_power_kw,
                s.motor_loss_kw,
            ]
        },
    ),
    (
        "battery",
        "drivecycle.SimBattery",
        &[
            "current_a",
            "terminal_voltage_v",
            "battery_power_kw",
            "soc_pct",
            "open_circuit_voltage_v",
            "cell_temperature_c",
        ],
        |s| {
            vec![
                s.current_a,
                s.terminal_voltage_v,
                s.battery_power_kw,
                s.soc_pct,
                s.open_circuit_voltage_v,
                s.cell_temperature_c,
            ]
        },
    ),
    (
        "energy",
        "drivecycle.SimEnergy",
        &["energy_out_kwh", "energy_regen_kwh"],
        |s| vec![s.energy_out_kwh, s.energy_regen_kwh],
    ),
];

/// A simulation's steps as MCAP JSON channels that Foxglove plots: `/speed`, `/motor`,
/// `/battery`, `/energy`.
pub fn steps_bytes(steps: &[Step]) -> anyhow::Result<Vec<u8>> {
    let mut w = drivecycle_ingest::SeriesWriter::new(std::io::Cursor::new(Vec::new()), None)?;
    write_steps(&mut w, "/", steps, 0.0)?;
    Ok(w.finish()?.into_inner())
}

/// The steps on channels `PREFIX` + speed, motor, battery, energy, at their time less `t0`.
fn write_steps<W: std::io::Write + std::io::Seek>(
    w: &mut drivecycle_ingest::SeriesWriter<W>,
    prefix: &str,
    steps: &[Step],
    t0: f64,
) -> anyhow::Result<()> {
    let ids = STEP_SERIES
        .iter()
        .map(|s| w.add_series(&format!("{prefix}{}", s.0), s.1, s.2))
        .collect::<Result<Vec<_>, _>>()?;
    for st in steps {
        for (s, id) in STEP_SERIES.iter().zip(&ids) {
            w.write(*id, st.time_s - t0, &(s.3)(st))?;
        }
    }
    Ok(())
}

/// A whole run as one MCAP file for Foxglove (`run.mcap`): each trace's positions as
/// `/route/NN` (`foxglove.LocationFix`, the Map panel's input, on the trace's own clock from
/// 0 s), the built cycle as `/cycle/speed` and the forward simulation on it as `/sim/speed`,
/// `/sim/motor`, `/sim/battery`, `/sim/energy` (on the cycle's clock), and what was run as a
/// `drivecycle.run` metadata record.
pub fn run_bytes(
    traces: &[drivecycle_trace::Trace],
    cycle: &drivecycle_trace::Trace,
    steps: &[Step],
    metadata: std::collections::BTreeMap<String, String>,
) -> anyhow::Result<Vec<u8>> {
    let mut w = drivecycle_ingest::SeriesWriter::new(std::io::Cursor::new(Vec::new()), None)?;
    w.metadata("drivecycle.run", metadata)?;
    for (k, t) in traces.iter().enumerate() {
        let Some(t0) = t.points.first().map(|p| p.time_s) else {
            continue;
        };
        if !t.points.iter().any(|p| p.position().is_some()) {
            continue;
        }
        let id = w.add_location(&format!("/route/{:02}", k + 1))?;
        for p in &t.points {
            if let Some((lat, lon)) = p.position() {
                w.write_location(id, p.time_s - t0, lat, lon, p.alt_m, Some(p.speed_mps))?;
            }
        }
    }
    // MCAP log times cannot be negative: a cycle that starts before 0 s is shifted to 0.
    let c0 = cycle.points.first().map_or(0.0, |p| p.time_s).min(0.0);
    let speed = w.add_series(
        "/cycle/speed",
        "drivecycle.CycleSpeed",
        &["speed_kmh", "speed_mps"],
    )?;
    for p in &cycle.points {
        w.write(
            speed,
            p.time_s - c0,
            &[p.speed_mps * KMH_PER_MPS, p.speed_mps],
        )?;
    }
    write_steps(&mut w, "/sim/", steps, c0)?;
    Ok(w.finish()?.into_inner())
}
