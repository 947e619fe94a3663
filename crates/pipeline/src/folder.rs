//! The run folder: [`RunResults`] as files and back, and its manifest.
//!
//! Nothing here writes to disk: [`to_files`] gives each file's bytes and the caller puts them
//! in place by its own rules (the CLI's staging folder and atomic writes, Python's plain
//! writes). [`read`] reads a folder back into the very types, naming the file, line and column
//! of anything it cannot read.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::Context;
use drivecycle_sim::{Step, Vehicle};
use drivecycle_trace::{Columns, Trace};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::files;
use crate::results::{IngestSummary, ManifestEntry, NamedSeries, RunInfo, RunResults, SeriesTable};

/// One file of a run: its path relative to the folder, `/`-separated, and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutFile {
    pub path: String,
    pub bytes: Vec<u8>,
}

/// Every data file of the run (all but the charts and report.html), run.json first.
pub fn to_files(r: &RunResults) -> anyhow::Result<Vec<OutFile>> {
    let mut out = vec![json(files::RUN_JSON, &r.info)?];
    out.extend(ingest_files(&r.ingest, &r.traces)?);
    out.extend(result_files(r)?);
    Ok(out)
}

/// The ingest stage's files: the trace CSVs, then `ingest.json`.
pub fn ingest_files(ingest: &IngestSummary, traces: &[Trace]) -> anyhow::Result<Vec<OutFile>> {
    let listed: Vec<_> = ingest.inputs.iter().flat_map(|i| &i.traces).collect();
    if listed.len() != traces.len() {
        anyhow::bail!(
            "{} lists {} traces but the results hold {}",
            files::INGEST_JSON,
            listed.len(),
            traces.len()
        );
    }
    let mut out = Vec::new();
    for (t, entry) in traces.iter().zip(listed) {
        // A cleaned log's trace has every column of the schema; a trace taken as it is keeps
        // only the columns it has.
        let columns = if entry.report.is_some() {
            Columns::ALL
        } else {
            t.columns_used()
        };
        let mut bytes = Vec::new();
        t.write_csv_columns(columns, &mut bytes)?;
        out.push(OutFile {
            path: entry.csv.clone(),
            bytes,
        });
    }
    out.push(json(files::INGEST_JSON, ingest)?);
    Ok(out)
}

/// The files of the stages after ingest, `cycle.csv` to `sweep.json`, in the order they are
/// made.
pub fn result_files(r: &RunResults) -> anyhow::Result<Vec<OutFile>> {
    let mut cycle = Vec::new();
    let grade = r.cycle.points.iter().any(|p| p.grade.is_some());
    r.cycle.write_csv_columns(
        Columns {
            grade,
            ..Columns::CYCLE
        },
        &mut cycle,
    )?;
    Ok(vec![
        file(files::CYCLE_CSV, cycle),
        json(files::BUILD_JSON, &r.build)?,
        json(files::STATS_JSON, &r.stats)?,
        file(files::VEHICLE_TOML, r.vehicle.to_toml().into_bytes()),
        json(files::ANALYSIS_JSON, &r.analysis)?,
        json(files::SIM_SUMMARY_JSON, &r.summary)?,
        file(files::SIM_STEPS_CSV, steps_csv(&r.steps)?),
        json(files::REGEN_JSON, &r.regen)?,
        file(files::SIM_REGEN_CSV, series_csv(&r.regen_series)?),
        file(files::SIM_GEARS_CSV, series_csv(&r.gear_series)?),
        json(files::SWEEP_JSON, &r.sweeps)?,
    ])
}

/// `run.mcap` ([`crate::mcap::run_bytes`]), with what was run as its metadata: drawn with the
/// report (a view of the results, like the charts), so `report DIR` draws it again.
pub fn run_mcap(r: &RunResults) -> anyhow::Result<Vec<u8>> {
    let i = &r.info;
    let meta = [
        ("tool", i.tool.clone()),
        ("inputs", i.inputs.join("\n")),
        ("demo", i.demo.to_string()),
        ("vehicle", i.vehicle.clone()),
        ("seed", i.seed.to_string()),
        ("candidates", i.candidates.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    crate::mcap::run_bytes(&r.traces, &r.cycle, &r.steps, meta)
}

fn file(path: &str, bytes: Vec<u8>) -> OutFile {
    OutFile {
        path: path.to_string(),
        bytes,
    }
}

/// Pretty JSON with a final newline.
pub fn json(path: &str, v: &impl Serialize) -> anyhow::Result<OutFile> {
    let bytes = crate::encode::json_bytes(v).with_context(|| format!("writing {path}"))?;
    Ok(file(path, bytes))
}

fn steps_csv(steps: &[Step]) -> anyhow::Result<Vec<u8>> {
    let mut c = csv::Writer::from_writer(Vec::new());
    for s in steps {
        c.serialize(s)?;
    }
    c.into_inner()
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", files::SIM_STEPS_CSV))
}

fn series_csv(t: &SeriesTable) -> anyhow::Result<Vec<u8>> {
    let mut c = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["time_s".to_string()];
    header.extend(t.columns.iter().map(|s| s.name.clone()));
    c.write_record(&header)?;
    for (i, time) in t.time_s.iter().enumerate() {
        let mut rec = vec![time.to_string()];
        for s in &t.columns {
            rec.push(s.values.get(i).map_or_else(String::new, |x| x.to_string()));
        }
        c.write_record(&rec)?;
    }
    c.into_inner()
        .map_err(|e| anyhow::anyhow!("writing a series table: {e}"))
}

/// The manifest of `files` (run.json left out), in the order a walk of the folder gives.
pub fn manifest<'a>(files: impl IntoIterator<Item = &'a OutFile>) -> Vec<ManifestEntry> {
    let mut out: Vec<ManifestEntry> = files
        .into_iter()
        .filter(|f| f.path != files::RUN_JSON)
        .map(|f| ManifestEntry {
            path: f.path.clone(),
            size_bytes: f.bytes.len() as u64,
            sha256: sha256_hex(&f.bytes),
        })
        .collect();
    sort_manifest(&mut out);
    out
}

/// run.json's manifest once the report is drawn again as `rendered`: the entries of the data
/// files kept, those of the rendered files as they are now. Also gives the rendered files the
/// earlier rendering listed and this one did not draw, which are ours to remove.
pub fn rerendered(mut run: RunInfo, rendered: &[OutFile]) -> (RunInfo, Vec<String>) {
    let drawn: BTreeSet<&str> = rendered.iter().map(|f| f.path.as_str()).collect();
    let mut kept = Vec::new();
    let mut stale = Vec::new();
    for e in run.manifest.take().unwrap_or_default() {
        if !files::is_rendered(&e.path) {
            kept.push(e);
        } else if !drawn.contains(e.path.as_str()) {
            stale.push(e.path);
        }
    }
    kept.extend(manifest(rendered));
    sort_manifest(&mut kept);
    run.manifest = Some(kept);
    (run, stale)
}

/// Folder-walk order: by path component, so `traces/…` sorts as the folder `traces` does.
pub fn sort_manifest(m: &mut [ManifestEntry]) {
    m.sort_by(|a, b| a.path.split('/').cmp(b.path.split('/')));
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The SHA-256 of a file, in hex, and its size in bytes.
pub fn sha256_file(path: &Path) -> anyhow::Result<(u64, String)> {
    use sha2::Digest;
    let mut f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let mut h = sha2::Sha256::new();
    let size =
        std::io::copy(&mut f, &mut h).with_context(|| format!("reading {}", path.display()))?;
    let hex = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    Ok((size, hex))
}

/// Reads every result of the run in `dir`, naming the file (and line and column) of anything
/// that cannot be read.
pub fn read(dir: &Path) -> anyhow::Result<RunResults> {
    if !dir.is_dir() {
        anyhow::bail!("{} is not a directory of results", dir.display());
    }
    let any = [files::RUN_JSON, files::CYCLE_CSV, files::SIM_SUMMARY_JSON];
    if !any.iter().any(|f| dir.join(f).exists()) {
        anyhow::bail!(
            "{} holds no drivecycle results (no {}, {} or {}); make them with `drivecycle run -o {}`",
            dir.display(),
            files::RUN_JSON,
            files::CYCLE_CSV,
            files::SIM_SUMMARY_JSON,
            dir.display()
        );
    }
    if !dir.join(files::RUN_JSON).exists() {
        anyhow::bail!(
            "{} is missing: {} is not the folder of a complete drivecycle run",
            dir.join(files::RUN_JSON).display(),
            dir.display()
        );
    }
    let info: RunInfo = read_json(dir, files::RUN_JSON)?;
    let ingest: IngestSummary = read_json(dir, files::INGEST_JSON)?;
    let traces = ingest
        .inputs
        .iter()
        .flat_map(|i| &i.traces)
        .map(|t| read_trace(&dir.join(&t.csv)))
        .collect::<anyhow::Result<_>>()?;
    let vehicle_path = dir.join(files::VEHICLE_TOML);
    Ok(RunResults {
        info,
        ingest,
        traces,
        build: read_json(dir, files::BUILD_JSON)?,
        stats: read_json(dir, files::STATS_JSON)?,
        analysis: read_json(dir, files::ANALYSIS_JSON)?,
        summary: read_json(dir, files::SIM_SUMMARY_JSON)?,
        regen: read_json(dir, files::REGEN_JSON)?,
        sweeps: read_json(dir, files::SWEEP_JSON)?,
        cycle: read_cycle(&dir.join(files::CYCLE_CSV))?,
        vehicle: Vehicle::from_path(&vehicle_path)?,
        steps: read_steps(&dir.join(files::SIM_STEPS_CSV))?,
        regen_series: read_series(&dir.join(files::SIM_REGEN_CSV))?,
        gear_series: read_series(&dir.join(files::SIM_GEARS_CSV))?,
    })
}

fn read_json<T: DeserializeOwned>(dir: &Path, name: &str) -> anyhow::Result<T> {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))
}

/// A trace CSV as one trace, its segments one after the other.
fn read_trace(path: &Path) -> anyhow::Result<Trace> {
    let segments = match drivecycle_trace::read_csv_path(path) {
        Ok(s) => s,
        Err(drivecycle_trace::TraceError::Empty { .. }) => Vec::new(),
        Err(e) => return Err(e.into()),
    };
    Ok(Trace {
        name: path.display().to_string(),
        points: segments.into_iter().flat_map(|t| t.points).collect(),
        ..Trace::default()
    })
}

fn read_cycle(path: &Path) -> anyhow::Result<Trace> {
    let mut segments = drivecycle_trace::read_csv_path(path)?;
    match segments.len() {
        1 => Ok(segments.remove(0)),
        n => anyhow::bail!("{}: a built cycle is one segment, not {n}", path.display()),
    }
}

fn read_steps(path: &Path) -> anyhow::Result<Vec<Step>> {
    let mut rdr =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    rdr.deserialize()
        .enumerate()
        .map(|(i, rec)| rec.with_context(|| format!("{}: line {}", path.display(), i + 2)))
        .collect()
}

fn read_series(path: &Path) -> anyhow::Result<SeriesTable> {
    let mut rdr =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let names: Vec<String> = rdr
        .headers()
        .with_context(|| format!("reading the header of {}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    if names.first().map(String::as_str) != Some("time_s") {
        anyhow::bail!("{}: the first column is not time_s", path.display());
    }
    let mut data = vec![Vec::new(); names.len()];
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: record {}", path.display(), i + 1))?;
        for (j, (col, name)) in data.iter_mut().zip(&names).enumerate() {
            let cell = rec.get(j).unwrap_or("").trim();
            col.push(if cell.is_empty() {
                f64::NAN
            } else {
                cell.parse::<f64>().with_context(|| {
                    format!(
                        "{}: line {}, column {name:?}: {cell:?} is not a number",
                        path.display(),
                        i + 2
                    )
                })?
            });
        }
    }
    let mut data = data.into_iter();
    let time_s = data.next().unwrap_or_default();
    Ok(SeriesTable {
        time_s,
        columns: names
            .into_iter()
            .skip(1)
            .zip(data)
            .map(|(name, values)| NamedSeries { name, values })
            .collect(),
    })
}

/// The files of the previous run in `dir` (its manifest, and run.json itself); empty when `dir`
/// holds no run. A run.json that is not a drivecycle manifest is refused.
pub fn previous_run(dir: &Path) -> anyhow::Result<BTreeSet<PathBuf>> {
    let p = dir.join(files::RUN_JSON);
    let bytes = match std::fs::read(&p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeSet::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", p.display())),
    };
    let info: RunInfo = serde_json::from_slice(&bytes).map_err(|e| {
        anyhow::anyhow!(
            "{} is not the run.json of a drivecycle run ({e}); move it or choose another \
             output folder",
            p.display()
        )
    })?;
    let manifest = info.manifest.with_context(|| {
        format!(
            "{} lists no manifest of its files (an older drivecycle wrote it), so its files \
             cannot be told from yours; remove that run's files or choose another output folder",
            p.display()
        )
    })?;
    Ok(manifest
        .into_iter()
        .map(|e| PathBuf::from(e.path))
        .chain([PathBuf::from(files::RUN_JSON)])
        .collect())
}

/// Reads DIR's run.json and checks every result file it lists, by size and SHA-256: a folder
/// that is part one run, part another (or edited since) is refused, naming the file. The charts
/// and report.html are not checked: `report` draws them again.
pub fn check_manifest(dir: &Path) -> anyhow::Result<RunInfo> {
    let p = dir.join(files::RUN_JSON);
    if !p.exists() {
        anyhow::bail!(
            "{} is missing: {} is not the folder of a complete drivecycle run",
            p.display(),
            dir.display()
        );
    }
    let run: RunInfo = read_json(dir, files::RUN_JSON)?;
    let manifest = run.manifest.as_ref().with_context(|| {
        format!(
            "{} lists no manifest of its files (an older drivecycle wrote it); run again",
            p.display()
        )
    })?;
    for e in manifest {
        let rel = Path::new(&e.path);
        if !rel
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)))
        {
            anyhow::bail!(
                "{} lists {:?}, which is not inside the folder",
                p.display(),
                e.path
            );
        }
        if files::is_rendered(&e.path) {
            continue;
        }
        let f = dir.join(rel);
        let (size, sha) = sha256_file(&f).with_context(|| {
            format!(
                "{} is listed in {} but cannot be read",
                f.display(),
                p.display()
            )
        })?;
        if size != e.size_bytes || sha != e.sha256 {
            anyhow::bail!(
                "{} does not match {} ({} bytes, SHA-256 {}; listed: {} bytes, {}): the folder \
                 mixes runs or was edited; run again",
                f.display(),
                p.display(),
                size,
                sha,
                e.size_bytes,
                e.sha256
            );
        }
    }
    Ok(run)
}
