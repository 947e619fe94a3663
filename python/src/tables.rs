//! Arrow record batches of the library's data: ULog topics, traces, cycles, micro-trips and
//! simulation steps. Column names carry their units, as the CSV files have them.

use std::collections::HashMap;
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float32Array, Float64Array, Int16Array, Int32Array, Int64Array,
    Int8Array, RecordBatch, UInt16Array, UInt32Array, UInt64Array, UInt8Array,
};
use arrow_schema::{ArrowError, Field, Schema};
use drivecycle_cycle::{Cycle, MicroTrip, KMH_PER_MPS};
use drivecycle_sim::Step;
use drivecycle_trace::Trace;
use drivecycle_ulog::{Column, Dataset};
use pyo3::PyErr;

fn arrow_err(e: ArrowError) -> PyErr {
    crate::fail(e.to_string())
}

fn batch(
    cols: Vec<(&str, ArrayRef)>,
    meta: HashMap<String, String>,
) -> Result<RecordBatch, ArrowError> {
    let fields: Vec<Field> = cols
        .iter()
        .map(|(n, a)| Field::new(*n, a.data_type().clone(), a.null_count() > 0))
        .collect();
    let schema = Schema::new(fields).with_metadata(meta);
    RecordBatch::try_new(Arc::new(schema), cols.into_iter().map(|(_, a)| a).collect())
}

/// One topic instance from its columns ([`drivecycle_ulog::Ulog::columns`]): a column per
/// flattened field (pyulog's names, `_padding` left out), `timestamp` as int64 µs, `bool` as
/// Arrow booleans (non-zero is true). The value vectors become the arrays' buffers, uncopied
/// (but for the booleans, which Arrow packs into bits).
pub fn dataset(d: &Dataset<'_>, cols: Vec<Column>) -> Result<RecordBatch, ArrowError> {
    let mut names: Vec<String> = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    for (f, c) in d.fields().iter().zip(cols) {
        if f.name.starts_with("_padding") {
            continue;
        }
        let a: ArrayRef = match c {
            // In place: u64 and i64 have one size, so the collect reuses the allocation.
            Column::UInt64(v) if f.name == "timestamp" => Arc::new(Int64Array::from(
                v.into_iter().map(|t| t as i64).collect::<Vec<i64>>(),
            )),
            Column::Int8(v) => Arc::new(Int8Array::from(v)),
            Column::UInt8(v) | Column::Char(v) => Arc::new(UInt8Array::from(v)),
            Column::Bool(v) => Arc::new(BooleanArray::from(
                v.iter().map(|&b| b != 0).collect::<Vec<bool>>(),
            )),
            Column::Int16(v) => Arc::new(Int16Array::from(v)),
            Column::UInt16(v) => Arc::new(UInt16Array::from(v)),
            Column::Int32(v) => Arc::new(Int32Array::from(v)),
            Column::UInt32(v) => Arc::new(UInt32Array::from(v)),
            Column::Int64(v) => Arc::new(Int64Array::from(v)),
            Column::UInt64(v) => Arc::new(UInt64Array::from(v)),
            Column::Float(v) => Arc::new(Float32Array::from(v)),
            Column::Double(v) => Arc::new(Float64Array::from(v)),
        };
        names.push(f.name.clone());
        arrays.push(a);
    }
    let meta = HashMap::from([
        ("topic".to_string(), d.name.clone()),
        ("multi_id".to_string(), d.multi_id.to_string()),
        ("msg_id".to_string(), d.msg_id.to_string()),
    ]);
    batch(names.iter().map(String::as_str).zip(arrays).collect(), meta)
}

fn f64s(v: impl Iterator<Item = f64>) -> ArrayRef {
    Arc::new(Float64Array::from_iter_values(v))
}

fn opt_f64s(v: impl Iterator<Item = Option<f64>>) -> ArrayRef {
    Arc::new(v.collect::<Float64Array>())
}

fn named(name: &str) -> HashMap<String, String> {
    HashMap::from([("name".to_string(), name.to_string())])
}

/// A trace in the trace CSV's schema (`time_s`, `speed_kmh`, `segment`, `lat_deg`, `lon_deg`,
/// `altitude_m`, `grade_pct`, `fix_type`, `filled`); missing values are nulls.
pub fn trace(t: &Trace) -> Result<RecordBatch, PyErr> {
    let p = &t.points;
    let pos =
        |i: usize| move |q: &drivecycle_trace::TracePoint| q.position().map(|x| [x.0, x.1][i]);
    batch(
        vec![
            ("time_s", f64s(p.iter().map(|q| q.time_s))),
            (
                "speed_kmh",
                f64s(p.iter().map(|q| q.speed_mps * KMH_PER_MPS)),
            ),
            (
                "segment",
                Arc::new(UInt32Array::from_iter_values(p.iter().map(|q| q.segment))),
            ),
            ("lat_deg", opt_f64s(p.iter().map(pos(0)))),
            ("lon_deg", opt_f64s(p.iter().map(pos(1)))),
            ("altitude_m", opt_f64s(p.iter().map(|q| q.alt_m))),
            (
                "grade_pct",
                opt_f64s(p.iter().map(|q| q.grade.map(|g| g * 100.0))),
            ),
            (
                "fix_type",
                Arc::new(p.iter().map(|q| q.fix_type).collect::<UInt8Array>()),
            ),
            (
                "filled",
                Arc::new(BooleanArray::from(
                    p.iter().map(|q| q.filled).collect::<Vec<_>>(),
                )),
            ),
        ],
        named(&t.name),
    )
    .map_err(arrow_err)
}

/// A cycle: `time_s`, `speed_kmh`, and `grade_pct` when it has a grade.
pub fn cycle(c: &Cycle) -> Result<RecordBatch, PyErr> {
    let mut cols = vec![
        ("time_s", f64s(c.time_s.iter().copied())),
        (
            "speed_kmh",
            f64s(c.speed_mps.iter().map(|v| v * KMH_PER_MPS)),
        ),
    ];
    if let Some(g) = &c.grade {
        cols.push(("grade_pct", f64s(g.iter().map(|g| g * 100.0))));
    }
    batch(cols, named(&c.name)).map_err(arrow_err)
}

/// One row per micro-trip, speeds in km/h.
pub fn microtrips(m: &[MicroTrip]) -> Result<RecordBatch, PyErr> {
    let u64s = |f: fn(&MicroTrip) -> usize| -> ArrayRef {
        Arc::new(UInt64Array::from_iter_values(m.iter().map(|t| f(t) as u64)))
    };
    let bools = |f: fn(&MicroTrip) -> bool| -> ArrayRef {
        Arc::new(BooleanArray::from(m.iter().map(f).collect::<Vec<_>>()))
    };
    batch(
        vec![
            ("trace", u64s(|t| t.trace)),
            (
                "trace_name",
                Arc::new(arrow_array::StringArray::from_iter_values(
                    m.iter().map(|t| t.trace_name.as_str()),
                )),
            ),
            ("index", u64s(|t| t.index)),
            ("first_sample", u64s(|t| t.first_sample)),
            ("last_sample", u64s(|t| t.last_sample)),
            ("start_s", f64s(m.iter().map(|t| t.start_s))),
            ("end_s", f64s(m.iter().map(|t| t.end_s))),
            ("duration_s", f64s(m.iter().map(|t| t.duration_s))),
            ("distance_m", f64s(m.iter().map(|t| t.distance_m))),
            (
                "avg_speed_kmh",
                f64s(m.iter().map(|t| t.avg_speed_mps * KMH_PER_MPS)),
            ),
            (
                "max_speed_kmh",
                f64s(m.iter().map(|t| t.max_speed_mps * KMH_PER_MPS)),
            ),
            ("idle_s", f64s(m.iter().map(|t| t.idle_s))),
            ("starts_at_rest", bools(|t| t.starts_at_rest)),
            ("ends_at_rest", bools(|t| t.ends_at_rest)),
            ("ends_in_stop", bools(|t| t.ends_in_stop)),
            ("group", u64s(|t| t.group)),
        ],
        HashMap::new(),
    )
    .map_err(arrow_err)
}

/// The simulation's steps, the columns of `sim_steps.csv`.
pub fn steps(s: &[Step]) -> Result<RecordBatch, PyErr> {
    let col = |f: fn(&Step) -> f64| f64s(s.iter().map(f));
    batch(
        vec![
            ("time_s", col(|x| x.time_s)),
            ("target_speed_kmh", col(|x| x.target_speed_kmh)),
            ("speed_kmh", col(|x| x.speed_kmh)),
            (
                "gear",
                Arc::new(UInt8Array::from_iter_values(s.iter().map(|x| x.gear))),
            ),
            ("motor_speed_rpm", col(|x| x.motor_speed_rpm)),
            ("torque_nm", col(|x| x.torque_nm)),
            ("motor_power_kw", col(|x| x.motor_power_kw)),
            ("motor_loss_kw", col(|x| x.motor_loss_kw)),
            ("battery_power_kw", col(|x| x.battery_power_kw)),
            ("current_a", col(|x| x.current_a)),
            ("terminal_voltage_v", col(|x| x.terminal_voltage_v)),
            ("soc_pct", col(|x| x.soc_pct)),
            ("energy_out_kwh", col(|x| x.energy_out_kwh)),
            ("energy_regen_kwh", col(|x| x.energy_regen_kwh)),
        ],
        HashMap::new(),
    )
    .map_err(arrow_err)
}
