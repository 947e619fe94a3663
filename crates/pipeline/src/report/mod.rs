//! The report's composition: which sections, which charts and tables, with what captions,
//! from a run's typed results. `drivecycle-report` draws the charts and writes the HTML.
//!
//! The report is a function of the run folder alone: `run` draws it from the results read
//! back from the folder it wrote, `report DIR` from the folder as it is, so both give the same
//! bytes.

mod cycles;
mod motor;
mod narrative;
mod safd;
mod sections;
mod validation;

use std::path::Path;
use std::sync::atomic::AtomicUsize;

use drivecycle_cycle::KMH_PER_MPS;
use drivecycle_report::html::{Block, Cell, Column, Document, Section, Table};
use drivecycle_report::{route_map, RouteMap, Svg};
use drivecycle_trace::Trace;
use serde_json::Value;

use crate::files;
use crate::folder::OutFile;
use crate::results::{RunInfo, RunResults};
use crate::Progress;

/// What a render produced.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// Chart file stems, in report order.
    pub charts: Vec<String>,
    /// `charts/STEM.svg` (and `.png`) of each chart, then `report.html`.
    pub files: Vec<OutFile>,
}

/// The page and its charts, not yet turned into files.
pub struct Composed {
    pub doc: Document,
    /// File stem and chart, in report order.
    pub charts: Vec<(String, Svg)>,
}

/// Draws the report of `r`: every chart as SVG (and PNG when `png`) and the page that
/// inlines them. `progress` is told each part's name as it is drawn.
pub fn render(r: &RunResults, png: bool, progress: &mut dyn Progress) -> anyhow::Result<Rendered> {
    let composed = compose(r, &mut |part| {
        progress.say(&format!("charts and report: {part}"))
    });
    let pngs = if png {
        progress.say("charts and report: PNG copies");
        let done = progress.counter(composed.charts.len() as u64);
        rasterise(&composed.charts, &done)?
    } else {
        vec![None; composed.charts.len()]
    };
    let mut files_out = Vec::new();
    for ((stem, svg), png) in composed.charts.iter().zip(pngs) {
        files_out.push(OutFile {
            path: format!("{}/{stem}.svg", files::CHARTS_DIR),
            bytes: svg.as_str().as_bytes().to_vec(),
        });
        if let Some(bytes) = png {
            files_out.push(OutFile {
                path: format!("{}/{stem}.png", files::CHARTS_DIR),
                bytes,
            });
        }
    }
    files_out.push(OutFile {
        path: files::RUN_MCAP.into(),
        bytes: crate::folder::run_mcap(r)?,
    });
    files_out.push(OutFile {
        path: files::REPORT_HTML.into(),
        bytes: composed.doc.to_html().into_bytes(),
    });
    Ok(Rendered {
        charts: composed.charts.into_iter().map(|(s, _)| s).collect(),
        files: files_out,
    })
}

/// A run folder's last files: the report and run.json with the manifest.
#[derive(Debug, Clone)]
pub struct Finished {
    /// run.json's contents: the run's facts with the manifest of every file of the folder.
    pub info: RunInfo,
    /// The report's files as [`render`] gives them, then run.json.
    pub files: Vec<OutFile>,
    /// The chart file stems, in report order.
    pub charts: Vec<String>,
}

/// The end of a run (`drivecycle run` and Python's `drivecycle.run` alike): the report of the
/// folder `dir`, in which the caller has written the files `data` that [`crate::run`] gave,
/// and run.json with `info` and the manifest of `data` and the report. The report is drawn
/// from the folder read back, so that `drivecycle report` gives the same bytes. Nothing is
/// written here: the caller writes [`Finished::files`] in order, run.json last, because the
/// manifest it holds is what `report` and the next run trust.
pub fn finish(
    dir: &Path,
    info: &RunInfo,
    data: &[OutFile],
    png: bool,
    progress: &mut dyn Progress,
) -> anyhow::Result<Finished> {
    let back = crate::folder::read(dir)?;
    let Rendered {
        charts,
        files: mut out,
    } = render(&back, png, progress)?;
    let info = RunInfo {
        manifest: Some(crate::folder::manifest(data.iter().chain(&out))),
        ..info.clone()
    };
    out.push(crate::folder::json(files::RUN_JSON, &info)?);
    Ok(Finished {
        info,
        files: out,
        charts,
    })
}

/// Rasterising is most of the report's time; the charts are independent, so all cores share it.
/// `done` counts the charts drawn, for a progress bar.
#[cfg(feature = "png")]
fn rasterise(charts: &[(String, Svg)], done: &AtomicUsize) -> anyhow::Result<Vec<Option<Vec<u8>>>> {
    use anyhow::Context;
    use rayon::prelude::*;
    charts
        .par_iter()
        .map(|(stem, svg)| {
            let png = svg
                .to_png(1.5)
                .map(Some)
                .with_context(|| format!("rendering charts/{stem}.png"));
            done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            png
        })
        .collect()
}

#[cfg(not(feature = "png"))]
fn rasterise(
    _charts: &[(String, Svg)],
    _done: &AtomicUsize,
) -> anyhow::Result<Vec<Option<Vec<u8>>>> {
    anyhow::bail!("this build draws no PNG charts (drivecycle-pipeline's `png` feature is off)")
}

/// The report's sections, in order: summary, ingest, population, cycle, analysis,
/// simulation, regeneration, sweeps, files.
pub fn compose(r: &RunResults, progress: &mut dyn FnMut(&str)) -> Composed {
    let mut charts = Charts { list: Vec::new() };
    let what = if r.info.demo {
        format!(
            "the bundled demo fleet ({} files of {}, synthetic drives: see below)",
            r.info.inputs.len(),
            crate::DEMO_FLEET
        )
    } else {
        r.info.inputs.join(", ")
    };
    let mut doc = Document {
        title: "drivecycle report".into(),
        intro: vec![format!(
            "From {what} to a drive cycle and the {} on it.",
            r.info.vehicle
        )],
        footer: format!(
            "Made by {} (drivecycle run, seed {}, {} candidates). Draw it again from this folder with: drivecycle report DIR",
            r.info.tool, r.info.seed, r.info.candidates
        ),
        ..Document::default()
    };
    let traces = named_traces(r);
    doc.sections
        .push(summary_section(r, &traces, &mut charts, progress));
    doc.sections.push(narrative::vehicle(r));
    doc.sections.push(narrative::data_source(r));
    doc.sections.push(narrative::representativeness(r));
    doc.sections.push(sections::ingest(&r.ingest));
    progress("population");
    doc.sections
        .push(sections::population(&r.build, &traces, &mut charts));
    progress("cycle");
    doc.sections.push(sections::cycle(r, &mut charts));
    progress("speed–acceleration distribution");
    doc.sections.push(safd::section(r, &mut charts));
    doc.sections
        .push(validation::section(&r.build, &mut charts));
    progress("analysis");
    doc.sections
        .push(sections::analysis(&r.analysis, &r.gear_series, &mut charts));
    progress("simulation");
    doc.sections.push(sections::simulation(r, &mut charts));
    progress("regeneration");
    doc.sections.push(sections::regeneration(
        &r.regen,
        &r.regen_series,
        &mut charts,
    ));
    progress("every cycle compared");
    doc.sections.push(cycles::section(r, &mut charts, progress));
    progress("sweeps");
    doc.sections
        .push(sections::sweeps(&r.sweeps, &r.analysis.motor, &mut charts));
    doc.sections.push(files_section(&r.info.files));
    Composed {
        doc,
        charts: charts.list,
    }
}

/// The traces with the names `ingest.json` gives them, in population order.
fn named_traces(r: &RunResults) -> Vec<(&str, &Trace)> {
    r.ingest
        .inputs
        .iter()
        .flat_map(|i| &i.traces)
        .map(|t| t.name.as_str())
        .zip(&r.traces)
        .collect()
}

fn summary_section(
    r: &RunResults,
    traces: &[(&str, &Trace)],
    charts: &mut Charts,
    progress: &mut dyn FnMut(&str),
) -> Section {
    let (b, s) = (&r.build, &r.summary);
    let (d, dur) = distance_duration(&r.cycle.time_s(), &speed_kmh(&r.cycle));
    let facts = vec![
        (
            "population".to_string(),
            format!(
                "{} trace(s), {} km, {} min",
                b.population.traces.len(),
                f(b.population.distance_m / 1000.0, 2),
                f(b.population.duration_s / 60.0, 1)
            ),
        ),
        (
            "micro-trips".into(),
            format!("{} in {} speed groups", b.microtrips.len(), b.groups.len()),
        ),
        (
            "candidate search".into(),
            format!("{} candidates, seed {}", b.candidates, b.seed),
        ),
        ("weighted deviation".into(), format!("{} %", f(b.score, 2))),
        (
            "built cycle".into(),
            format!("{} km in {} min", f(d / 1000.0, 3), f(dur / 60.0, 1)),
        ),
        (
            "energy use".into(),
            format!(
                "{} Wh/km (gear {}, regen {} %)",
                f(s.wh_per_km, 1),
                s.gear,
                f(s.regen_share * 100.0, 0)
            ),
        ),
        (
            "state of charge".into(),
            format!("{} % → {} %", f(s.soc_start_pct, 1), f(s.soc_final_pct, 2)),
        ),
        (
            "range".into(),
            format!(
                "{} km (SoC method), {} km (usable energy)",
                opt(s.range_soc_km, 1),
                opt(s.range_energy_km, 1)
            ),
        ),
        (
            "peaks".into(),
            format!(
                "{} N·m, {} kW, {} A",
                f(s.max_torque_nm, 1),
                f(s.peak_motor_power_kw, 1),
                f(s.max_discharge_current_a, 1)
            ),
        ),
        (
            "recommended gear".into(),
            r.analysis
                .recommendation
                .gear
                .map_or_else(|| "none".into(), |g| format!("gear {g}")),
        ),
    ];
    let mut blocks = vec![Block::Facts(facts)];
    for w in &b.warnings {
        blocks.push(Block::Note(format!("Warning: {w}")));
    }
    if !b.set_aside.is_empty() {
        blocks.push(Block::Note(format!(
            "Set aside as not road driving ({} trace(s), not in the population): {}",
            b.set_aside.len(),
            b.set_aside.join("; ")
        )));
    }
    // The route (the study's Figure 20), from the first trace with positions.
    if let Some((name, t)) = traces
        .iter()
        .find(|(_, t)| t.points.iter().any(|p| p.lat_deg.is_finite()))
    {
        progress("route");
        let la: Vec<f64> = t.points.iter().map(|p| p.lat_deg).collect();
        let lo: Vec<f64> = t.points.iter().map(|p| p.lon_deg).collect();
        let v = speed_kmh(t);
        let short = Path::new(name.split(' ').next().unwrap_or(name))
            .file_name()
            .map_or_else(|| name.to_string(), |f| f.to_string_lossy().into_owned());
        let title = format!("Route of {short}, coloured by speed");
        blocks.push(charts.add_or_note(
            "route",
            "The logged route, each stretch coloured by its speed (the study's Figure 20)",
            route_map(&RouteMap::new(&title, &la, &lo, &v)),
        ));
    }
    Section {
        id: "summary".into(),
        heading: "Summary".into(),
        blocks,
    }
}

fn files_section(names: &[String]) -> Section {
    let t = Table {
        caption: "Files in this directory".into(),
        columns: vec![Column::text("file"), Column::text("what it holds")],
        rows: names
            .iter()
            .map(|name| vec![Cell::new(name.clone()), Cell::new(files::describe(name))])
            .collect(),
    };
    Section {
        id: "files".into(),
        heading: "Files".into(),
        blocks: vec![Block::Table(t)],
    }
}

/// Speed of every sample, km/h.
fn speed_kmh(t: &Trace) -> Vec<f64> {
    t.points.iter().map(|p| p.speed_mps * KMH_PER_MPS).collect()
}

/// Charts as they are collected: file stem and chart.
struct Charts {
    list: Vec<(String, Svg)>,
}

impl Charts {
    /// The chart as a figure of the report; one that could not be drawn becomes a note rather
    /// than failing the whole report.
    fn add_or_note(
        &mut self,
        stem: &str,
        caption: &str,
        svg: Result<Svg, drivecycle_report::ReportError>,
    ) -> Block {
        match svg {
            Ok(svg) => {
                let svg = svg.with_id(&format!("chart-{stem}"));
                self.list.push((stem.to_string(), svg.clone()));
                Block::Figure {
                    svg,
                    caption: format!("{caption} (charts/{stem}.svg)"),
                }
            }
            Err(e) => Block::Note(format!("{caption}: not drawn ({e})")),
        }
    }
}

/// Trapezoidal distance (m) and duration (s) of a time–speed (km/h) trace.
fn distance_duration(t: &[f64], v_kmh: &[f64]) -> (f64, f64) {
    let d = t
        .windows(2)
        .zip(v_kmh.windows(2))
        .map(|(tt, vv)| (tt[1] - tt[0]) * (vv[0] + vv[1]) / 2.0 / 3.6)
        .sum();
    let dur = match (t.first(), t.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    (d, dur)
}

/// A number for tables, `decimals` after the point, without a minus sign on a zero.
fn f(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        let s = format!("{v:.decimals$}");
        match s.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            _ => s,
        }
    } else {
        "–".to_string()
    }
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "–".to_string(), |x| f(x, decimals))
}

/// A JSON scalar as table text.
fn scalar(v: &Value) -> String {
    match v {
        Value::Null => "–".into(),
        Value::Bool(b) => if *b { "yes" } else { "no" }.into(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => {
                let a = x.abs();
                let d = if a >= 1000.0 {
                    0
                } else if a >= 100.0 {
                    1
                } else if a >= 1.0 {
                    2
                } else {
                    3
                };
                f(x, d)
            }
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(scalar).collect::<Vec<_>>().join(", "),
        Value::Object(_) => v.to_string(),
    }
}

/// Flattens a JSON object into `a.b.c` → value rows (keys in sorted order).
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        _ => out.push((prefix.to_string(), scalar(v))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_for_tables() {
        assert_eq!(f(-0.0001, 2), "0.00");
        assert_eq!(f(-1.5, 1), "-1.5");
        assert_eq!(f(f64::NAN, 1), "–");
        // 1 km at 36 km/h for 100 s: (36 + 36)/2/3.6 · 100 = 1000 m.
        assert_eq!(
            distance_duration(&[0.0, 100.0], &[36.0, 36.0]),
            (1000.0, 100.0)
        );
    }
}
