//! The whole job from Python: `drivecycle_pipeline::run`, the same stages `drivecycle run`
//! calls, writing the same run folder (data files, run.json with its manifest, the report
//! with SVG charts) in place, without the CLI's staging folder and lock.

use std::io::Write;
use std::path::{Path, PathBuf};

use drivecycle_pipeline::folder::OutFile;
use drivecycle_pipeline::results::RunInfo;
use drivecycle_pipeline::{files, Job, Quiet};
use drivecycle_sim::Vehicle;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{convert, error, tables};

pub struct RunOptions {
    pub candidates: usize,
    pub seed: u64,
    pub duration_s: Option<f64>,
    pub step_s: f64,
    pub keep_non_driving: bool,
    /// The inputs are URIs an engine reads itself: named as given, not opened here.
    pub listed: bool,
}

pub struct Done {
    out_dir: PathBuf,
    done: drivecycle_pipeline::Done,
    info: RunInfo,
}

fn write(out: &Path, f: &OutFile) -> PyResult<()> {
    let path = out.join(&f.path);
    let io = |e: std::io::Error| crate::fail(format!("writing {}: {e}", path.display()));
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(io)?;
    }
    let mut w = std::fs::File::create(&path).map_err(io)?;
    w.write_all(&f.bytes).map_err(io)
}

fn pipeline_error(e: anyhow::Error) -> PyErr {
    error(&*e)
}

pub fn run(inputs: &[PathBuf], out: &Path, vehicle: &Vehicle, o: &RunOptions) -> PyResult<Done> {
    run_with(inputs, out, vehicle, o, &mut drivecycle_pipeline::Local)
}

/// [`run`] with ingest and build done by `engine` (`drivecycle_pipeline::run_with`).
pub fn run_with(
    inputs: &[PathBuf],
    out: &Path,
    vehicle: &Vehicle,
    o: &RunOptions,
    engine: &mut dyn drivecycle_pipeline::Engine,
) -> PyResult<Done> {
    let options = drivecycle_pipeline::RunOptions {
        candidates: o.candidates,
        seed: o.seed,
        duration_s: o.duration_s,
        keep_non_driving: o.keep_non_driving,
        step_s: o.step_s,
        ..drivecycle_pipeline::RunOptions::default()
    };
    if inputs.is_empty() {
        return Err(crate::fail(format!("no input files in {inputs:?}")));
    }
    let job = if o.listed {
        Job::listed(inputs, None, options)
    } else {
        Job::new(inputs, None, options)
    };
    let mut job = job.map_err(pipeline_error)?;
    job.vehicle = vehicle.clone();
    let mut data: Vec<OutFile> = Vec::new();
    let mut sink = |f: &OutFile| -> anyhow::Result<()> {
        data.push(f.clone());
        Ok(())
    };
    let done = drivecycle_pipeline::run_with(&job, engine, &mut Quiet, &mut sink)
        .map_err(pipeline_error)?;
    for f in &data {
        write(out, f)?;
    }
    // The report and run.json as `drivecycle run` writes them (SVG charts only).
    let finished = drivecycle_pipeline::report::finish(
        out,
        &done.results.info,
        &data,
        false,
        &mut Quiet,
    )
    .map_err(pipeline_error)?;
    for f in &finished.files {
        write(out, f)?;
    }
    let info = finished.info;
    Ok(Done {
        out_dir: out.to_path_buf(),
        done,
        info,
    })
}

pub fn to_python(py: Python<'_>, d: Done) -> PyResult<Bound<'_, PyAny>> {
    let r = &d.done.results;
    let out = PyDict::new(py);
    out.set_item("out_dir", &d.out_dir)?;
    out.set_item("files", &d.info.files)?;
    out.set_item("report", d.out_dir.join(files::REPORT_HTML))?;
    out.set_item("inputs", convert::any(py, &r.ingest.inputs)?)?;
    out.set_item("set_aside", &d.done.population.set_aside)?;
    out.set_item(
        "cycle",
        convert::table(py, tables::cycle(&d.done.built.cycle)?)?,
    )?;
    out.set_item("build", convert::dict(py, &d.done.built.result)?)?;
    out.set_item("stats", convert::any(py, &r.stats)?)?;
    out.set_item("analysis", convert::any(py, &r.analysis.cycles)?)?;
    out.set_item("summary", convert::any(py, &r.summary)?)?;
    out.set_item("steps", convert::table(py, tables::steps(&r.steps)?)?)?;
    out.set_item("regen", convert::any(py, &r.regen)?)?;
    out.set_item("sweeps", convert::any(py, &r.sweeps)?)?;
    Ok(out.into_any())
}
