//! `drivecycle._native`: the library crates (ulog, ingest, cycle, sim) called from Python.
//! Tables cross to pyarrow through the Arrow C data interface (the column buffers built here
//! are handed over, not copied); result structs become dicts through their `Serialize`.

mod convert;
mod fleet;
mod job;
mod tables;

use std::path::{Path, PathBuf};

use drivecycle_cycle::{BuildOptions, Cycle, StatsOptions, Thresholds};
use drivecycle_ingest::{CleanOptions, Format, ReadOptions};
use drivecycle_sim::{SimOptions, Vehicle};
use drivecycle_ulog::{TopicFilter, Ulog};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

pyo3::create_exception!(
    drivecycle,
    DrivecycleError,
    PyValueError,
    "An input drivecycle cannot use: the message is the Rust library's error, naming the file \
     and where in it."
);

/// The error as the Rust library words it, with the causes it wraps that its own message
/// does not already show (as the CLI prints them).
pub(crate) fn error(e: &(dyn std::error::Error + 'static)) -> PyErr {
    DrivecycleError::new_err(message(e))
}

/// The text of [`error`].
pub(crate) fn message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let m = s.to_string();
        if !msg.contains(&m) {
            msg.push_str(": ");
            msg.push_str(&m);
        }
        src = s.source();
    }
    msg
}

pub(crate) fn fail(msg: impl Into<String>) -> PyErr {
    DrivecycleError::new_err(msg.into())
}

fn vehicle_of(vehicle: Option<PathBuf>) -> PyResult<Vehicle> {
    match vehicle {
        Some(p) => Vehicle::from_path(&p).map_err(|e| error(&e)),
        None => Ok(Vehicle::default_study()),
    }
}

/// Every topic instance of a ULog as a pyarrow table.
#[pyfunction]
#[pyo3(signature = (path, topics=None))]
fn read_ulog<'py>(
    py: Python<'py>,
    path: PathBuf,
    topics: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let batches = py.detach(|| -> PyResult<_> {
        let data = std::fs::read(&path).map_err(|e| fail(format!("{}: {e}", path.display())))?;
        let opts = drivecycle_ulog::ReadOptions {
            topics: topics.map_or(TopicFilter::All, TopicFilter::only),
        };
        let log =
            Ulog::parse_with(&data, &path.display().to_string(), &opts).map_err(|e| error(&e))?;
        // Every field decoded window by window of the file, on several threads for a large log.
        log.datasets
            .iter()
            .zip(log.columns())
            .map(|(d, cols)| {
                let key = if d.multi_id == 0 {
                    d.name.clone()
                } else {
                    format!("{}_{}", d.name, d.multi_id)
                };
                tables::dataset(d, cols).map(|b| (key, b))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| fail(format!("{}: {e}", path.display())))
    })?;
    let out = PyDict::new(py);
    for (k, b) in batches {
        out.set_item(k, convert::table(py, b)?)?;
    }
    Ok(out)
}

fn parse_format(s: &str) -> PyResult<Format> {
    [
        Format::Ulog,
        Format::Mcap,
        Format::Gpx,
        Format::Nmea,
        Format::Csv,
    ]
    .into_iter()
    .find(|f| f.name() == s)
    .ok_or_else(|| {
        fail(format!(
            "unknown format {s:?}: ulog, mcap, gpx, nmea or csv"
        ))
    })
}

/// One GPS log to cleaned traces: a list of (trace table, cleaning report).
#[pyfunction]
#[pyo3(signature = (path, *, format=None, topic=None, multi_id=None, step_s=Some(1.0), min_fix_type=None, max_speed_mps=None, split_gap_s=None))]
#[allow(clippy::too_many_arguments)]
fn ingest<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<String>,
    topic: Option<String>,
    multi_id: Option<u8>,
    step_s: Option<f64>,
    min_fix_type: Option<u8>,
    max_speed_mps: Option<f64>,
    split_gap_s: Option<f64>,
) -> PyResult<Bound<'py, PyList>> {
    let read = ReadOptions {
        format: format.as_deref().map(parse_format).transpose()?,
        topic,
        multi_id,
        ..ReadOptions::default()
    };
    let mut clean = CleanOptions {
        step_s,
        ..CleanOptions::default()
    };
    if let Some(v) = min_fix_type {
        clean.min_fix_type = v;
    }
    if let Some(v) = max_speed_mps {
        clean.max_speed_mps = v;
    }
    if let Some(v) = split_gap_s {
        clean.split_gap_s = v;
    }
    clean.validate().map_err(|e| error(&e))?;
    let outcome = py.detach(|| drivecycle_ingest::ingest_path(&path, &read, &clean));
    let tracks = outcome.tracks.map_err(|e| error(&e))?;
    let out = PyList::empty(py);
    let mut first_err = None;
    for t in tracks {
        match t {
            Ok(c) => {
                let table = convert::table(py, tables::trace(&c.trace)?)?;
                let report = convert::dict(py, &c.report)?;
                report.set_item("part", &c.part)?;
                out.append((table, report))?;
            }
            Err(e) => {
                let err = error(&e);
                if first_err.is_none() {
                    first_err = Some(err);
                } else {
                    warn(py, &err)?;
                }
            }
        }
    }
    if let Some(e) = first_err {
        if out.is_empty() {
            return Err(e);
        }
        warn(py, &e)?;
    }
    Ok(out)
}

/// A track that failed beside others that did not: a Python warning, not an exception.
fn warn(py: Python<'_>, e: &PyErr) -> PyResult<()> {
    let msg = e.value(py).str()?.to_string();
    let w = py.import("warnings")?;
    w.call_method1("warn", (msg,))?;
    Ok(())
}

/// The statistics of a cycle (or, for a list, of the population as one).
#[pyfunction]
fn stats<'py>(py: Python<'py>, cycle: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let opts = StatsOptions::default();
    let s = if cycle.is_instance_of::<PyList>() {
        let pop = convert::population(cycle)?;
        drivecycle_cycle::population_stats(&pop, &opts)
    } else {
        drivecycle_cycle::stats(&convert::cycle(cycle)?, &opts)
    }
    .map_err(|e| error(&e))?;
    convert::any(py, &s)
}

/// The micro-trips of a cycle or a population, one row each.
#[pyfunction]
fn microtrips<'py>(py: Python<'py>, cycles: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let pop = convert::population(cycles)?;
    let trips =
        drivecycle_cycle::split_population(&pop, &Thresholds::default()).map_err(|e| error(&e))?;
    convert::table(py, tables::microtrips(&trips)?)
}

/// The candidate search: the population's representative cycle.
#[pyfunction]
#[pyo3(signature = (population, *, candidates=20_000, seed=1, duration_s=None, top=None))]
fn build<'py>(
    py: Python<'py>,
    population: &Bound<'py, PyAny>,
    candidates: usize,
    seed: u64,
    duration_s: Option<f64>,
    top: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let pop = convert::population(population)?;
    let mut opts = BuildOptions {
        candidates,
        seed,
        duration_s,
        ..BuildOptions::default()
    };
    if let Some(t) = top {
        opts.top = t;
    }
    let built = py
        .detach(|| drivecycle_cycle::build(&pop, &opts))
        .map_err(|e| error(&e))?;
    let out = convert::dict(py, &built)?;
    out.set_item("cycle", convert::table(py, tables::cycle(&built.cycle)?)?)?;
    Ok(out.into_any())
}

/// Quasi-static analysis of the vehicle on a cycle, gear by gear.
#[pyfunction]
#[pyo3(signature = (cycle, vehicle=None))]
fn analyze<'py>(
    py: Python<'py>,
    cycle: &Bound<'py, PyAny>,
    vehicle: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let c = convert::cycle(cycle)?;
    let v = vehicle_of(vehicle)?;
    let out = convert::dict(py, &drivecycle_sim::analyze(&v, &c))?;
    // Speed in each gear at the motor's base and top speed (the study's Table 6), as
    // `drivecycle analyze --json` gives it beside the cycles.
    out.set_item(
        "gear_speeds",
        convert::any(py, &drivecycle_sim::gear_speeds(&v))?,
    )?;
    Ok(out.into_any())
}

/// Forward simulation of the vehicle on a cycle: (summary, steps table or None).
#[pyfunction]
#[pyo3(signature = (cycle, vehicle=None, *, gear=None, regen_share=None, steps=true))]
fn simulate<'py>(
    py: Python<'py>,
    cycle: &Bound<'py, PyAny>,
    vehicle: Option<PathBuf>,
    gear: Option<u8>,
    regen_share: Option<f64>,
    steps: bool,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
    let c = convert::cycle(cycle)?;
    let v = vehicle_of(vehicle)?;
    let opts = SimOptions {
        gear,
        regen_share,
        record_steps: steps,
    };
    let r = py
        .detach(|| drivecycle_sim::simulate(&v, &c, &opts))
        .map_err(|e| error(&e))?;
    let summary = convert::any(py, &r.summary)?;
    let table = if steps {
        Some(convert::table(py, tables::steps(&r.steps)?)?)
    } else {
        None
    };
    Ok((summary, table))
}

/// The bundled standard cycle `name` (or a cycle CSV) as a table.
#[pyfunction]
fn load_cycle<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let c = Cycle::load(name).map_err(|e| error(&e))?;
    convert::table(py, tables::cycle(&c)?)
}

/// The whole job: see `run.rs` and the Python docstring.
#[pyfunction]
#[pyo3(signature = (inputs, out_dir, *, vehicle=None, candidates=20_000, seed=1, duration_s=None, step_s=1.0, keep_non_driving=false))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    inputs: Vec<PathBuf>,
    out_dir: PathBuf,
    vehicle: Option<PathBuf>,
    candidates: usize,
    seed: u64,
    duration_s: Option<f64>,
    step_s: f64,
    keep_non_driving: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let v = vehicle_of(vehicle)?;
    let opts = job::RunOptions {
        candidates,
        seed,
        duration_s,
        step_s,
        keep_non_driving,
        listed: false,
    };
    let done = py.detach(|| job::run(&inputs, Path::new(&out_dir), &v, &opts))?;
    job::to_python(py, done)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DrivecycleError", m.py().get_type::<DrivecycleError>())?;
    m.add_function(wrap_pyfunction!(read_ulog, m)?)?;
    m.add_function(wrap_pyfunction!(ingest, m)?)?;
    m.add_function(wrap_pyfunction!(stats, m)?)?;
    m.add_function(wrap_pyfunction!(microtrips, m)?)?;
    m.add_function(wrap_pyfunction!(build, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(load_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::expand_inputs, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::ingest_file, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::ingest_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::is_log_name, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::population, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::member_stats, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::reduce_stats, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::search_range, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::merge_search, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::finish_run, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::write_gps_ulog, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::write_trace_csv, m)?)?;
    Ok(())
}
