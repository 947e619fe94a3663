//! The pieces of a run that a cluster spreads over its workers (`drivecycle.spark`): one input
//! file read and cleaned, the population's members, per-member statistics, one range of the
//! candidate search; and the run finished on the driver from those pieces
//! (`drivecycle_pipeline::run_with`), so the run folder is `drivecycle run`'s.
//!
//! What crosses between tasks is bytes: a file's result and the population are CBOR of the
//! library's own types (every f64 bit for bit, NaN included, so a member rebuilt on a worker is
//! the member the driver has); search parts and per-member statistics are dicts.

use std::path::{Path, PathBuf};

use drivecycle_cycle::{BuildOptions, Cycle, MemberPartial, SearchPart, StatsOptions, Thresholds};
use drivecycle_ingest::CleanOptions;
use drivecycle_pipeline::stages::{self, FileIngest};
use drivecycle_pipeline::{Built, Engine, Ingested, Job, Population};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};
use serde::{Deserialize, Serialize};

use crate::{convert, error, fail, job, tables, vehicle_of};

fn to_cbor<T: Serialize>(v: &T) -> PyResult<Vec<u8>> {
    let mut out = Vec::new();
    ciborium::into_writer(v, &mut out).map_err(|e| fail(format!("encoding: {e}")))?;
    Ok(out)
}

fn from_cbor<T: for<'de> Deserialize<'de>>(what: &str, b: &[u8]) -> PyResult<T> {
    ciborium::from_reader(b).map_err(|e| fail(format!("{what}: not a drivecycle {what}: {e}")))
}

fn anyhow_err(e: anyhow::Error) -> PyErr {
    error(&*e)
}

/// A member of the population, field for field (`Cycle` itself has no serde form).
#[derive(Serialize, Deserialize)]
struct Member {
    name: String,
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    grade: Option<Vec<f64>>,
    altitude_m: Option<Vec<f64>>,
}

/// The population as the workers need it: its members in order.
#[derive(Serialize, Deserialize)]
struct PopulationBlob {
    members: Vec<Member>,
    set_aside: Vec<String>,
}

fn members_of(blob: &[u8]) -> PyResult<Vec<Cycle>> {
    let p: PopulationBlob = from_cbor("population", blob)?;
    Ok(p.members
        .into_iter()
        .map(|m| Cycle {
            name: m.name,
            time_s: m.time_s,
            speed_mps: m.speed_mps,
            grade: m.grade,
            altitude_m: m.altitude_m,
        })
        .collect())
}

fn clean_options(step_s: f64) -> PyResult<CleanOptions> {
    // As `Job::new` makes them.
    let clean = CleanOptions {
        step_s: Some(step_s),
        ..CleanOptions::default()
    };
    clean.validate().map_err(|e| error(&e))?;
    Ok(clean)
}

fn build_options(candidates: usize, seed: u64, duration_s: Option<f64>) -> BuildOptions {
    drivecycle_pipeline::RunOptions {
        candidates,
        seed,
        duration_s,
        ..Default::default()
    }
    .build_options()
}

fn assembled(files: &[Vec<u8>]) -> PyResult<Ingested> {
    let parts = files
        .iter()
        .map(|b| from_cbor::<FileIngest>("file result", b))
        .collect::<PyResult<Vec<_>>>()?;
    stages::assemble(parts).map_err(anyhow_err)
}

/// The input files of a run, folders expanded, in the order `drivecycle run` reads them.
#[pyfunction]
pub fn expand_inputs(inputs: Vec<PathBuf>) -> PyResult<Vec<String>> {
    let files = drivecycle_ingest::expand_inputs(&inputs).map_err(|e| error(&e))?;
    Ok(files.iter().map(|p| p.display().to_string()).collect())
}

/// One input file read and cleaned as `drivecycle run` does: (result bytes for
/// `finish_run`/`population`, its `ingest.json` entry, [(part slug, trace table)]).
#[pyfunction]
#[pyo3(signature = (path, *, step_s=1.0))]
pub fn ingest_file<'py>(
    py: Python<'py>,
    path: PathBuf,
    step_s: f64,
) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let clean = clean_options(step_s)?;
    let file = py
        .detach(|| stages::ingest_file(&path, &clean, None))
        .map_err(anyhow_err)?;
    ingested(py, &file)
}

/// What [`ingest_file`] and [`ingest_bytes`] return for one file.
fn ingested<'py>(
    py: Python<'py>,
    file: &stages::FileIngest,
) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let bytes = to_cbor(file)?;
    let tables = PyList::empty(py);
    for t in &file.traces {
        tables.append((&t.slug, convert::table(py, tables::trace(&t.trace)?)?))?;
    }
    Ok((
        PyBytes::new(py, &bytes),
        convert::any(py, &file.entry)?,
        tables,
    ))
}

/// [`ingest_file`] on a file's bytes (Spark's `binaryFiles` of a URI in object storage):
/// `name` names the file in the results as its path would.
#[pyfunction]
#[pyo3(signature = (name, data, *, step_s=1.0))]
pub fn ingest_bytes<'py>(
    py: Python<'py>,
    name: PathBuf,
    data: &[u8],
    step_s: f64,
) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let clean = clean_options(step_s)?;
    let file = py
        .detach(|| stages::ingest_bytes(data, &name, &clean, None))
        .map_err(anyhow_err)?;
    ingested(py, &file)
}

/// True when a folder entry of this name is a log a run takes from the folder (not hidden,
/// a log's extension), as `expand_inputs` chooses them.
#[pyfunction]
pub fn is_log_name(name: &str) -> bool {
    drivecycle_ingest::is_log_name(name)
}

/// The population from the files' results (in the inputs' order): (population bytes, number
/// of members, members set aside as not road driving).
#[pyfunction]
#[pyo3(signature = (files, *, keep_non_driving=false))]
pub fn population<'py>(
    py: Python<'py>,
    files: Vec<Vec<u8>>,
    keep_non_driving: bool,
) -> PyResult<(Bound<'py, PyBytes>, usize, Vec<String>)> {
    let (bytes, n, set_aside) = py.detach(|| -> PyResult<_> {
        let ingested = assembled(&files)?;
        let p = stages::population(&ingested, keep_non_driving).map_err(anyhow_err)?;
        let blob = PopulationBlob {
            members: p
                .members
                .into_iter()
                .map(|c| Member {
                    name: c.name,
                    time_s: c.time_s,
                    speed_mps: c.speed_mps,
                    grade: c.grade,
                    altitude_m: c.altitude_m,
                })
                .collect(),
            set_aside: p.set_aside.clone(),
        };
        Ok((to_cbor(&blob)?, blob.members.len(), p.set_aside))
    })?;
    Ok((PyBytes::new(py, &bytes), n, set_aside))
}

/// Members `start..end` of the population: [(member, its statistics' part, its micro-trips
/// table)], for `reduce_stats` and a micro-trip table of the whole population.
#[pyfunction]
pub fn member_stats<'py>(
    py: Python<'py>,
    population: Vec<u8>,
    start: usize,
    end: usize,
) -> PyResult<Bound<'py, PyList>> {
    let members = members_of(&population)?;
    let so = StatsOptions::default();
    let out = PyList::empty(py);
    for (k, c) in members.iter().enumerate().take(end).skip(start) {
        let part = drivecycle_cycle::member_partial(c, &so).map_err(|e| error(&e))?;
        let trips = drivecycle_cycle::split_microtrips(c, k, &Thresholds::default())
            .map_err(|e| error(&e))?;
        out.append((
            k,
            convert::any(py, &part)?,
            convert::table(py, tables::microtrips(&trips)?)?,
        ))?;
    }
    Ok(out)
}

/// The population's statistics from every member's part, in the members' order.
#[pyfunction]
pub fn reduce_stats<'py>(
    py: Python<'py>,
    parts: Vec<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let parts = parts
        .iter()
        .map(|p| pythonize::depythonize::<MemberPartial>(p).map_err(|e| fail(e.to_string())))
        .collect::<PyResult<Vec<_>>>()?;
    let s = drivecycle_cycle::reduce_partials(&parts, &StatsOptions::default())
        .map_err(|e| error(&e))?;
    convert::any(py, &s)
}

/// Candidates `start..end` of the search `drivecycle run --candidates N --seed S` runs on this
/// population: a search part (dict) for `merge_search`.
#[pyfunction]
#[pyo3(signature = (population, start, end, *, candidates, seed=1, duration_s=None))]
pub fn search_range<'py>(
    py: Python<'py>,
    population: Vec<u8>,
    start: usize,
    end: usize,
    candidates: usize,
    seed: u64,
    duration_s: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let opts = build_options(candidates, seed, duration_s);
    let part = py.detach(|| -> PyResult<SearchPart> {
        let members = members_of(&population)?;
        drivecycle_cycle::search_range(&members, &opts, start, end).map_err(|e| error(&e))
    })?;
    convert::any(py, &part)
}

fn part_of(p: &Bound<'_, PyAny>) -> PyResult<SearchPart> {
    pythonize::depythonize::<SearchPart>(p).map_err(|e| fail(format!("a search part: {e}")))
}

/// Search parts merged into one (any order gives the same).
#[pyfunction]
#[pyo3(signature = (parts, *, candidates, seed=1, duration_s=None))]
pub fn merge_search<'py>(
    py: Python<'py>,
    parts: Vec<Bound<'py, PyAny>>,
    candidates: usize,
    seed: u64,
    duration_s: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let opts = build_options(candidates, seed, duration_s);
    let mut merged = SearchPart {
        ranges: Vec::new(),
        rejected: 0,
        best: Vec::new(),
        convergence: Vec::new(),
    };
    for p in &parts {
        merged = merged.merge(part_of(p)?, &opts);
    }
    convert::any(py, &merged)
}

/// Ingest and build handed in from the cluster: the files' results and the merged search.
struct Given {
    ingested: Option<Ingested>,
    search: SearchPart,
}

impl Engine for Given {
    fn ingest(&mut self, _: &Job) -> anyhow::Result<Ingested> {
        self.ingested
            .take()
            .ok_or_else(|| anyhow::anyhow!("the files' results were used already"))
    }

    fn build(
        &mut self,
        population: &Population,
        opts: &BuildOptions,
        _done: &std::sync::atomic::AtomicUsize,
    ) -> anyhow::Result<Built> {
        stages::build_searched(population, opts, &self.search)
    }
}

/// The rest of the run on the driver, from the files' results (in the inputs' order) and the
/// merged search: the same run folder as `drivecycle.run` / `drivecycle run`.
#[pyfunction]
#[pyo3(signature = (inputs, out_dir, files, search, *, vehicle=None, candidates=20_000, seed=1, duration_s=None, step_s=1.0, keep_non_driving=false, listed=false))]
#[allow(clippy::too_many_arguments)]
pub fn finish_run<'py>(
    py: Python<'py>,
    inputs: Vec<PathBuf>,
    out_dir: PathBuf,
    files: Vec<Vec<u8>>,
    search: Bound<'py, PyAny>,
    vehicle: Option<PathBuf>,
    candidates: usize,
    seed: u64,
    duration_s: Option<f64>,
    step_s: f64,
    keep_non_driving: bool,
    listed: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let v = vehicle_of(vehicle)?;
    let search = part_of(&search)?;
    let opts = job::RunOptions {
        candidates,
        seed,
        duration_s,
        step_s,
        keep_non_driving,
        listed,
    };
    let done = py.detach(|| -> PyResult<_> {
        let mut engine = Given {
            ingested: Some(assembled(&files)?),
            search,
        };
        job::run_with(&inputs, Path::new(&out_dir), &v, &opts, &mut engine)
    })?;
    job::to_python(py, done)
}

/// The GPS topic the fleet writer logs: the fields the ULog reader uses, PX4's types.
const FLEET_GPS_FORMAT: &str = "vehicle_gps_position:uint64_t timestamp;uint64_t time_utc_usec;\
int32_t lat;int32_t lon;int32_t alt;float eph;float vel_m_s;uint8_t fix_type;\
uint8_t satellites_used;uint8_t[6] _padding0;";

/// A PX4 ULog with one `vehicle_gps_position` fix per sample (times s from `start_utc_s`,
/// degrees, metres, m/s, PX4 fix types), written by the project's ULog writer: the generated
/// fleet's logs (`drivecycle.fleet`).
#[pyfunction]
#[pyo3(signature = (path, time_s, lat_deg, lon_deg, alt_m, speed_mps, fix_type, *, start_utc_s=1.7e9))]
#[allow(clippy::too_many_arguments)]
pub fn write_gps_ulog(
    path: PathBuf,
    time_s: Vec<f64>,
    lat_deg: Vec<f64>,
    lon_deg: Vec<f64>,
    alt_m: Vec<f64>,
    speed_mps: Vec<f64>,
    fix_type: Vec<u8>,
    start_utc_s: f64,
) -> PyResult<()> {
    let n = time_s.len();
    if [
        lat_deg.len(),
        lon_deg.len(),
        alt_m.len(),
        speed_mps.len(),
        fix_type.len(),
    ]
    .iter()
    .any(|&k| k != n)
    {
        return Err(fail(
            "write_gps_ulog: every column needs one value per sample",
        ));
    }
    let bad = |e: String| fail(format!("{}: {e}", path.display()));
    let f = drivecycle_ulog::Format::parse(FLEET_GPS_FORMAT.as_bytes())
        .map_err(|e| bad(e.to_string()))?;
    let mut formats = std::collections::HashMap::new();
    formats.insert(f.name.clone(), f);
    let layout = drivecycle_ulog::Layout::flatten("vehicle_gps_position", &formats).map_err(bad)?;
    let io = |e: std::io::Error| bad(e.to_string());
    // Boot time of the first fix: PX4 logs start a few seconds after boot.
    const BOOT_US: u64 = 20_000_000;
    let mut w = drivecycle_ulog::Writer::new(Vec::new(), BOOT_US - 1_000_000).map_err(io)?;
    w.format_text(FLEET_GPS_FORMAT).map_err(io)?;
    w.info("sys_name", &drivecycle_ulog::InfoValue::Str("PX4".into()))
        .map_err(io)?;
    w.add_logged(0, 0, "vehicle_gps_position").map_err(io)?;
    let mut row = vec![0u8; layout.size];
    for k in 0..n {
        let us = |s: f64| (s.max(0.0) * 1e6).round() as u64;
        row.fill(0);
        layout.set_u64(&mut row, "timestamp", BOOT_US + us(time_s[k]));
        layout.set_u64(&mut row, "time_utc_usec", us(start_utc_s + time_s[k]));
        layout.set(&mut row, "lat", (lat_deg[k] * 1e7).round());
        layout.set(&mut row, "lon", (lon_deg[k] * 1e7).round());
        layout.set(&mut row, "alt", (alt_m[k] * 1e3).round());
        layout.set(&mut row, "eph", if fix_type[k] >= 3 { 1.8 } else { 99.0 });
        layout.set(&mut row, "vel_m_s", speed_mps[k]);
        layout.set(&mut row, "fix_type", f64::from(fix_type[k]));
        layout.set(
            &mut row,
            "satellites_used",
            if fix_type[k] >= 3 { 12.0 } else { 3.0 },
        );
        w.data(0, &row).map_err(io)?;
    }
    let bytes = w.finish().map_err(io)?;
    std::fs::write(&path, bytes).map_err(io)
}

/// A trace CSV (`time_s,speed_kmh,…`, the trace schema) written by the project's trace writer,
/// from times (s), speeds (m/s), positions (degrees) and altitudes (m).
#[pyfunction]
pub fn write_trace_csv(
    path: PathBuf,
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
    lat_deg: Vec<f64>,
    lon_deg: Vec<f64>,
    alt_m: Vec<f64>,
) -> PyResult<()> {
    let n = time_s.len();
    if [speed_mps.len(), lat_deg.len(), lon_deg.len(), alt_m.len()]
        .iter()
        .any(|&k| k != n)
    {
        return Err(fail(
            "write_trace_csv: every column needs one value per sample",
        ));
    }
    let trace = drivecycle_trace::Trace {
        name: path.display().to_string(),
        points: (0..n)
            .map(|k| drivecycle_trace::TracePoint {
                lat_deg: lat_deg[k],
                lon_deg: lon_deg[k],
                alt_m: Some(alt_m[k]),
                ..drivecycle_trace::TracePoint::new(time_s[k], speed_mps[k])
            })
            .collect(),
        ..Default::default()
    };
    let mut bytes = Vec::new();
    trace
        .write_csv_columns(
            drivecycle_trace::Columns {
                fix_type: false,
                grade: false,
                ..drivecycle_trace::Columns::ALL
            },
            &mut bytes,
        )
        .map_err(|e| fail(format!("{}: {e}", path.display())))?;
    std::fs::write(&path, bytes).map_err(|e| fail(format!("{}: {e}", path.display())))
}
