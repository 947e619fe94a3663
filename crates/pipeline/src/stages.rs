//! The job's stages, each a function from typed input to typed output that can be called on
//! its own: [`ingest`] → [`population`] → [`build`] → [`assess`] → [`analyze`] → [`simulate`]
//! → [`sweep`]. None writes a file; [`crate::folder`] turns their outputs into the run folder.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::Context;
use drivecycle_cycle::{
    BuildOptions, BuildResult, Cycle, Param as StatParam, SearchPart, KMH_PER_MPS,
};
use drivecycle_ingest::{apply_privacy, CleanOptions, FileOutcome, PrivacyOptions, ReadOptions};
use drivecycle_sim::{SimOptions, SimResult, Vehicle};
use drivecycle_trace::Trace;
use serde::{Deserialize, Serialize};

use crate::files;
use crate::results::{
    AnalysisFile, BuildSummary, CandidateRow, GroupRow, IngestInput, IngestSummary, IngestedTrace,
    MicroTripRow, MotorLimits, NamedSeries, PopulationSummary, RegenRun, SeriesTable, StatRow,
    StatsSummary, SteadyState, SweepFile, SweepSet,
};

/// Regeneration shares the study compares (section 4.4).
pub const REGEN_SHARES: [f64; 4] = [0.0, 0.3, 0.5, 0.8];

/// Standard cycles the built cycle is set beside in the per-gear analysis and the sweeps: the
/// study's own two (its sections 4.1–4.3).
pub const REFERENCE_CYCLES: [&str; 2] = ["hwfet", "wltc2"];

/// What [`ingest`] gives: the clean traces, what became of each input, and the population's
/// members (one per segment of a trace).
#[derive(Debug, Clone)]
pub struct Ingested {
    /// `ingest.json`.
    pub summary: IngestSummary,
    /// The clean traces, in the order of `summary`'s traces.
    pub traces: Vec<Trace>,
    /// One cycle per segment of every trace.
    pub members: Vec<Cycle>,
    /// For each member, the index of its trace in `traces`.
    pub member_trace: Vec<usize>,
}

impl Ingested {
    /// The inputs that could not be used, or not wholly.
    pub fn failed(&self) -> impl Iterator<Item = &IngestInput> {
        self.summary.inputs.iter().filter(|i| i.error.is_some())
    }
}

/// Reads and cleans every input (in parallel). A drive cycle or a trace written by drivecycle
/// (a CSV in the trace schema) is read as it is, not cleaned again as a GPS log; so is any
/// time–speed CSV the GPS reader refuses. An input that fails is recorded with its error and
/// the others go on; fails only when no input gives a usable trace.
pub fn ingest(inputs: &[PathBuf], clean: &CleanOptions) -> anyhow::Result<Ingested> {
    ingest_private(inputs, clean, None)
}

/// [`ingest`], each trace then scrubbed by `privacy` (when given) before its members are cut
/// from it: what it removed goes in the trace's `privacy` entry.
pub fn ingest_private(
    inputs: &[PathBuf],
    clean: &CleanOptions,
    privacy: Option<&PrivacyOptions>,
) -> anyhow::Result<Ingested> {
    let outcomes = drivecycle_ingest::ingest_paths(inputs, &ReadOptions::default(), clean);
    let files = outcomes
        .into_iter()
        .map(|o| ingest_outcome(o, None, privacy))
        .collect::<anyhow::Result<Vec<_>>>()?;
    assemble(files)
}

/// What one input file gives before it takes its place among the others: [`ingest_file`]
/// makes it anywhere (a worker of a cluster, one file per task), [`assemble`] puts the files
/// together in the inputs' order, exactly as [`ingest`] does on one machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileIngest {
    /// Its `ingest.json` entry; each trace's `csv` is left empty until [`assemble`] numbers it.
    pub entry: IngestInput,
    /// Its traces, one per entry of `entry.traces`.
    pub traces: Vec<FileTrace>,
}

impl FileIngest {
    /// A file's result with nothing in it yet.
    fn empty(path: &str) -> Self {
        FileIngest {
            entry: IngestInput {
                path: path.to_string(),
                error: None,
                traces: Vec::new(),
            },
            traces: Vec::new(),
        }
    }
}

/// One clean trace of a [`FileIngest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileTrace {
    /// The trace, as `traces/*.csv` holds it.
    pub trace: Trace,
    /// Its file name's slug (the `SLUG` of `traces/NN-SLUG.csv`).
    pub slug: String,
    /// For a time–speed CSV taken as it is, the segments it was read as (the members are made
    /// from them); `None` for a cleaned log, whose members are made from `trace` under its
    /// entry's name.
    pub segments: Option<Vec<Trace>>,
}

/// Reads and cleans one input file as [`ingest`] does each of its inputs.
pub fn ingest_file(
    path: &Path,
    clean: &CleanOptions,
    privacy: Option<&PrivacyOptions>,
) -> anyhow::Result<FileIngest> {
    ingest_outcome(
        drivecycle_ingest::ingest_path(path, &ReadOptions::default(), clean),
        None,
        privacy,
    )
}

/// [`ingest_file`] on a file's bytes already in memory (a Spark task's file from object
/// storage): `path` names it in the results as the path would.
pub fn ingest_bytes(
    data: &[u8],
    path: &Path,
    clean: &CleanOptions,
    privacy: Option<&PrivacyOptions>,
) -> anyhow::Result<FileIngest> {
    ingest_outcome(
        drivecycle_ingest::ingest_bytes(data, path, &ReadOptions::default(), clean),
        Some(data),
        privacy,
    )
}

/// `content`: the file's bytes when they were given rather than read from `o.path`.
fn ingest_outcome(
    o: FileOutcome,
    content: Option<&[u8]>,
    privacy: Option<&PrivacyOptions>,
) -> anyhow::Result<FileIngest> {
    let is_trace = match content {
        Some(data) => drivecycle_trace::is_trace_csv_from(&o.path, data),
        None => drivecycle_trace::is_trace_csv(&o.path),
    };
    let mut file = if is_trace || o.tracks.is_err() {
        ingest_as_trace(&o, content, is_trace)
    } else {
        ingest_tracks(o)?
    };
    if let Some(p) = privacy {
        scrub(&mut file, p)?;
    }
    Ok(file)
}

/// Applies `privacy` to every trace of `file`; the members are then cut from the scrubbed
/// trace, and what was removed goes in its entry.
fn scrub(file: &mut FileIngest, privacy: &PrivacyOptions) -> anyhow::Result<()> {
    for (listed, ft) in file.entry.traces.iter_mut().zip(&mut file.traces) {
        let (kept, report) = apply_privacy(&ft.trace, privacy);
        ft.trace = kept;
        ft.segments = None;
        listed.privacy = Some(serde_json::to_value(&report)?);
    }
    Ok(())
}

/// The files' results in order, as one [`Ingested`]: traces numbered, members made. Fails
/// when no input gives a usable trace.
pub fn assemble(files: Vec<FileIngest>) -> anyhow::Result<Ingested> {
    let mut out = Ingested {
        summary: IngestSummary::default(),
        traces: Vec::new(),
        members: Vec::new(),
        member_trace: Vec::new(),
    };
    for f in files {
        let mut entry = f.entry;
        if entry.traces.len() != f.traces.len() {
            anyhow::bail!(
                "{}: {} traces listed but {} given",
                entry.path,
                entry.traces.len(),
                f.traces.len()
            );
        }
        for (listed, ft) in entry.traces.iter_mut().zip(f.traces) {
            let index = out.traces.len();
            listed.csv = trace_csv(index, &ft.slug);
            // Member errors were recorded in the entry when the file was read.
            let members = match &ft.segments {
                Some(segs) => Cycle::from_segments(segs),
                None => {
                    let mut named = ft.trace.clone();
                    named.name = listed.name.clone();
                    Cycle::from_segments(std::slice::from_ref(&named))
                }
            };
            out.traces.push(ft.trace);
            for c in members.into_iter().flatten() {
                out.members.push(c);
                out.member_trace.push(index);
            }
        }
        out.summary.inputs.push(entry);
    }
    if out.members.is_empty() {
        let why: Vec<String> = out
            .failed()
            .map(|i| format!("{}: {}", i.path, i.error.as_deref().unwrap_or("")))
            .collect();
        anyhow::bail!("no input gave a usable trace:\n  {}", why.join("\n  "));
    }
    Ok(out)
}

/// A time–speed CSV taken as it is: one trace, each of its segments one member.
fn ingest_as_trace(o: &FileOutcome, content: Option<&[u8]>, is_trace: bool) -> FileIngest {
    let path = o.path.display().to_string();
    let mut file = FileIngest::empty(&path);
    let read = match content {
        Some(data) => drivecycle_trace::read_bytes(&o.path, data),
        None => drivecycle_trace::read_path(&o.path),
    }
    .map_err(drivecycle_cycle::CycleError::from)
    .and_then(|segs| Ok((Cycle::from_segments(&segs)?, segs)));
    match read {
        Ok((_, segs)) => {
            file.traces.push(FileTrace {
                trace: Trace {
                    name: path.clone(),
                    points: segs.iter().flat_map(|t| t.points.iter().copied()).collect(),
                    ..Default::default()
                },
                slug: slug(&path),
                segments: Some(segs),
            });
            file.entry.traces.push(IngestedTrace {
                name: path,
                csv: String::new(),
                report: None,
                privacy: None,
            });
        }
        // Not a trace: the GPS reader's error says more, unless it looked like one.
        Err(e) => {
            file.entry.error = Some(match &o.tracks {
                Err(ie) if !is_trace => format!("{ie:#}"),
                _ => format!("{e:#}"),
            })
        }
    }
    file
}

/// A GPS log's cleaned tracks: one trace each, each segment (the trace is split where the
/// logger fell silent) one member, with its grade from altitude.
fn ingest_tracks(o: FileOutcome) -> anyhow::Result<FileIngest> {
    let path = o.path.display().to_string();
    let mut file = FileIngest::empty(&path);
    let Ok(tracks) = o.tracks else {
        return Ok(file);
    };
    for t in tracks {
        let c = match t {
            Ok(c) => c,
            Err(e) => {
                file.entry.error = Some(format!("{e:#}"));
                continue;
            }
        };
        let name = if c.part.is_empty() {
            path.clone()
        } else {
            format!("{path} {}", c.part)
        };
        // The members carry the trace's full name; the trace keeps its own.
        let mut named = c.trace;
        let own_name = std::mem::replace(&mut named.name, name.clone());
        if let Err(e) = Cycle::from_segments(std::slice::from_ref(&named)) {
            file.entry.error = Some(format!("trace {name}: {e:#}"));
        }
        named.name = own_name;
        file.traces.push(FileTrace {
            trace: named,
            slug: trace_slug(&path, &c.part),
            segments: None,
        });
        file.entry.traces.push(IngestedTrace {
            name,
            csv: String::new(),
            report: Some(serde_json::to_value(&c.report)?),
            privacy: None,
        });
    }
    Ok(file)
}

/// `traces/NN-SLUG.csv` for the trace at `index` (from 0).
fn trace_csv(index: usize, slug: &str) -> String {
    format!("{}/{:02}-{}.csv", files::TRACES_DIR, index + 1, slug)
}

/// One line for what `--privacy` removed from all traces together; `None` when the run kept
/// the traces as cleaned.
pub fn privacy_line(ingest: &IngestSummary) -> Option<String> {
    let reports: Vec<&serde_json::Value> = ingest
        .inputs
        .iter()
        .flat_map(|i| &i.traces)
        .filter_map(|t| t.privacy.as_ref())
        .collect();
    let first = reports.first()?;
    let f = |k: &str| -> f64 { reports.iter().filter_map(|r| r[k].as_f64()).sum() };
    let n = |k: &str| -> u64 { reports.iter().filter_map(|r| r[k].as_u64()).sum() };
    let o = &first["options"];
    Some(format!(
        "privacy: {:.0} m zones at every segment's ends ({}, positions {}): {:.0} s and {:.2} km \
         removed, {} sample(s), {} segment(s) wholly inside a zone, {} position(s) hidden",
        o["radius_m"].as_f64().unwrap_or(f64::NAN),
        o["ends"].as_str().unwrap_or("?"),
        o["positions"]["mode"].as_str().unwrap_or("?"),
        f("removed_s"),
        f("removed_m") / 1000.0,
        n("samples_removed"),
        n("segments_removed"),
        n("positions_hidden"),
    ))
}

/// One line for the ingested traces together: segments, filled share, dropped fixes by reason
/// and split gaps, from the cleaners' reports; `None` when no input was cleaned.
pub fn ingest_line(ingest: &IngestSummary) -> Option<String> {
    let reports: Vec<&serde_json::Value> = ingest
        .inputs
        .iter()
        .flat_map(|i| &i.traces)
        .filter_map(|t| t.report.as_ref())
        .collect();
    if reports.is_empty() {
        return None;
    }
    let sum = |f: &dyn Fn(&serde_json::Value) -> Option<u64>| -> u64 {
        reports.iter().filter_map(|r| f(r)).sum()
    };
    let segments = sum(&|r| r["segments"].as_array().map(|a| a.len() as u64));
    let samples = sum(&|r| r["samples"].as_u64());
    let filled = sum(&|r| r["filled_samples"].as_u64());
    let read = sum(&|r| r["fixes_read"].as_u64());
    let split = sum(&|r| r["gaps"]["split"]["count"].as_u64());
    let mut dropped: std::collections::BTreeMap<String, u64> = Default::default();
    for r in &reports {
        if let Some(d) = r["dropped"].as_object() {
            for (k, n) in d {
                *dropped.entry(k.clone()).or_default() += n.as_u64().unwrap_or(0);
            }
        }
    }
    dropped.retain(|_, n| *n > 0);
    let why: Vec<String> = dropped.iter().map(|(k, n)| format!("{n} {k}")).collect();
    Some(format!(
        "traces: {} trace(s), {segments} segment(s), {:.1} % filled; {read} fixes, {} dropped{}; \
         {split} gap(s) split",
        reports.len(),
        if samples > 0 {
            filled as f64 / samples as f64 * 100.0
        } else {
            0.0
        },
        dropped.values().sum::<u64>(),
        if why.is_empty() {
            String::new()
        } else {
            format!(" ({})", why.join(", "))
        }
    ))
}

/// The members a cycle is built from.
#[derive(Debug, Clone)]
pub struct Population {
    /// Road-driving members (all of them with `keep_non_driving`).
    pub members: Vec<Cycle>,
    /// For each member, the index of its trace.
    pub member_trace: Vec<usize>,
    /// Members left out as walking or cycling, as `NAME: REASON`.
    pub set_aside: Vec<String>,
}

impl Population {
    /// Total duration of the members, s.
    pub fn duration_s(&self) -> f64 {
        self.members.iter().map(Cycle::duration_s).sum()
    }
}

/// Sets walking and cycling aside (no drive cycle's population), unless `keep_non_driving`;
/// fails when nothing is left.
pub fn population(ingested: &Ingested, keep_non_driving: bool) -> anyhow::Result<Population> {
    let mut p = Population {
        members: Vec::new(),
        member_trace: Vec::new(),
        set_aside: Vec::new(),
    };
    for (c, &m) in ingested.members.iter().zip(&ingested.member_trace) {
        let s = drivecycle_cycle::screen::screen(c, &Default::default());
        if keep_non_driving || s.is_driving() {
            p.members.push(c.clone());
            p.member_trace.push(m);
        } else {
            p.set_aside.push(format!("{}: {}", s.name, s.reason));
        }
    }
    if p.members.is_empty() {
        anyhow::bail!(
            "none of the traces is road driving (each set aside above); pass --keep-non-driving \
             to build from them anyway"
        );
    }
    Ok(p)
}

/// The built cycle and the candidate search that found it.
#[derive(Debug, Clone)]
pub struct Built {
    /// The build crate's whole result.
    pub result: BuildResult,
    /// The chosen cycle, named `built cycle`, on a clock from 0 s.
    pub cycle: Cycle,
    /// `build.json`.
    pub summary: BuildSummary,
}

/// Builds the population's representative cycle.
pub fn build(p: &Population, opts: &BuildOptions) -> anyhow::Result<Built> {
    build_counted(p, opts, &std::sync::atomic::AtomicUsize::new(0))
}

/// [`build`], adding to `done` the candidates assessed as the search goes.
pub fn build_counted(
    p: &Population,
    opts: &BuildOptions,
    done: &std::sync::atomic::AtomicUsize,
) -> anyhow::Result<Built> {
    let built =
        drivecycle_cycle::build_counted(&p.members, opts, done).context("building the cycle")?;
    Ok(built_from(p, built))
}

/// [`build`] from a candidate search run elsewhere (its ranges merged into one
/// [`SearchPart`]): the same cycle and files as [`build`] when the part covers every
/// candidate (`drivecycle_cycle::build_searched`).
pub fn build_searched(
    p: &Population,
    opts: &BuildOptions,
    part: &SearchPart,
) -> anyhow::Result<Built> {
    let built =
        drivecycle_cycle::build_searched(&p.members, opts, part).context("building the cycle")?;
    Ok(built_from(p, built))
}

fn built_from(p: &Population, built: BuildResult) -> Built {
    let mut cycle = built.cycle.clone();
    cycle.name = "built cycle".into();
    // The joined cycle keeps its first micro-trip's clock; a drive cycle starts at 0 s.
    if let Some(&t0) = cycle.time_s.first() {
        for t in &mut cycle.time_s {
            *t -= t0;
        }
    }
    let summary = build_summary(p, &built);
    Built {
        result: built,
        cycle,
        summary,
    }
}

fn build_summary(p: &Population, built: &BuildResult) -> BuildSummary {
    let chosen: BTreeSet<usize> = built
        .ranked
        .first()
        .map(|r| r.microtrips.iter().copied().collect())
        .unwrap_or_default();
    BuildSummary {
        method: format!("{:?}", built.method).to_lowercase(),
        seed: built.seed,
        candidates: built.candidates_generated,
        target_duration_s: built.target_duration_s,
        population: PopulationSummary {
            traces: p.members.iter().map(|c| c.name.clone()).collect(),
            duration_s: built.population.duration_s,
            distance_m: built.population.distance_m,
        },
        groups: built
            .groups
            .groups
            .iter()
            .map(|g| GroupRow {
                group: g.group,
                lo_kmh: g.lo_kmh,
                hi_kmh: g.hi_kmh,
                microtrips: g.microtrips,
                time_pct: g.time_pct,
            })
            .collect(),
        microtrips: built
            .microtrips
            .iter()
            .enumerate()
            .map(|(i, m)| MicroTripRow {
                trace: p.member_trace.get(m.trace).copied().unwrap_or(m.trace),
                index: m.index,
                start_s: m.start_s,
                end_s: m.end_s,
                distance_m: m.distance_m,
                avg_speed_kmh: m.avg_speed_mps * KMH_PER_MPS,
                group: m.group,
                chosen: chosen.contains(&i),
            })
            .collect(),
        score: built.assessment.score,
        top: built
            .ranked
            .iter()
            .map(|r| CandidateRow {
                rank: r.rank,
                score: r.score,
                duration_s: r.duration_s,
                microtrips: r
                    .microtrips
                    .iter()
                    .filter_map(|&i| built.microtrips.get(i))
                    .map(|m| format!("{}:{}", m.trace, m.index))
                    .collect(),
            })
            .collect(),
        warnings: built.warnings.iter().map(|w| w.message.clone()).collect(),
        set_aside: p.set_aside.clone(),
        energy: built.external.clone(),
        convergence: built.convergence.clone(),
        validation: None,
    }
}

/// The built cycle's statistics against the population's, in display units (`stats.json`).
pub fn assess(built: &BuildResult) -> StatsSummary {
    StatsSummary {
        rows: built
            .assessment
            .rows
            .iter()
            .map(|r| {
                let (label, k) = stat_label(r.param);
                StatRow {
                    name: r.param.name().into(),
                    label: label.into(),
                    population: r.population * k,
                    cycle: r.candidate * k,
                    deviation_pct: r.deviation_pct.is_finite().then_some(r.deviation_pct),
                    weight: r.weight,
                    weighted_pct: r.weighted_pct,
                }
            })
            .collect(),
        score: built.assessment.score,
        population: built.population.clone(),
        cycle: built.chosen.clone(),
    }
}

/// A statistic's label with its display unit, and the factor from the cycle crate's SI value.
pub(crate) fn stat_label(p: StatParam) -> (&'static str, f64) {
    match p {
        StatParam::AvgSpeed => ("average speed (km/h)", KMH_PER_MPS),
        StatParam::AvgRunningSpeed => ("average running speed (km/h)", KMH_PER_MPS),
        StatParam::AvgAccel => ("average acceleration (m/s²)", 1.0),
        StatParam::AvgDecel => ("average deceleration (m/s²)", 1.0),
        StatParam::IdlePct => ("idle share (%)", 1.0),
        StatParam::AccelPct => ("acceleration share (%)", 1.0),
        StatParam::DecelPct => ("deceleration share (%)", 1.0),
        StatParam::CruisePct => ("cruise share (%)", 1.0),
        StatParam::CreepPct => ("creep share (%)", 1.0),
        StatParam::Rpa => ("relative positive acceleration, RDE (m/s²)", 1.0),
        StatParam::RpaForward => ("relative positive acceleration, forward (m/s²)", 1.0),
        StatParam::Pke => ("positive kinetic energy (m/s²)", 1.0),
        StatParam::RmsAccel => ("RMS acceleration (m/s²)", 1.0),
        StatParam::StopsPerKm => ("stops per km (1/km)", 1.0),
        StatParam::MaxSpeed => ("maximum speed (km/h)", KMH_PER_MPS),
        StatParam::MaxAccel => ("maximum acceleration (m/s²)", 1.0),
        StatParam::MaxDecel => ("maximum deceleration (m/s²)", 1.0),
        StatParam::Safd => ("SAFD difference (%)", 1.0),
        StatParam::KineticIntensity => ("kinetic intensity (1/km)", 1.0),
        StatParam::Vsp => ("VSP-distribution difference (%)", 1.0),
        _ => ("other", 1.0),
    }
}

/// The built cycle followed by the [`REFERENCE_CYCLES`]: what [`analyze`] and [`sweep`] run on.
pub fn with_reference_cycles(cycle: &Cycle) -> anyhow::Result<Vec<Cycle>> {
    let mut cycles = vec![cycle.clone()];
    for name in REFERENCE_CYCLES {
        cycles.push(Cycle::load(name)?);
    }
    Ok(cycles)
}

/// The quasi-static analysis per gear of every cycle, the gear recommendation, and the
/// steady-state demand (`analysis.json`).
pub fn analyze(vehicle: &Vehicle, cycles: &[Cycle]) -> AnalysisFile {
    let analyses: Vec<drivecycle_sim::Analysis> = cycles
        .iter()
        .map(|c| drivecycle_sim::analyze(vehicle, c))
        .collect();
    AnalysisFile {
        gear_speeds: drivecycle_sim::gear_speeds(vehicle),
        recommendation: drivecycle_sim::recommend_gear(&analyses),
        cycles: analyses,
        motor: MotorLimits {
            peak_torque_nm: vehicle.motor.peak_torque_nm,
            peak_power_kw: vehicle.motor.peak_power_kw,
            max_speed_rpm: vehicle.motor.max_speed_rpm,
        },
        steady_state: steady_state(vehicle),
    }
}

/// The road load of the sim crate's body model at each whole km/h up to the selected gear's
/// top speed, referred to the motor as the quasi-static tables are (T = F·r/G, no driveline
/// loss).
fn steady_state(vehicle: &Vehicle) -> SteadyState {
    let body = drivecycle_sim::components::Body::new(vehicle);
    let ratio = vehicle.selected_ratio();
    let top_kmh = drivecycle_sim::gear_speeds(vehicle)
        .iter()
        .find(|g| g.gear == vehicle.gearbox.selected_gear)
        .map_or(0.0, |g| g.speed_at_max_rpm_kmh);
    let speed_kmh: Vec<f64> = (0..=top_kmh.floor() as u32).map(f64::from).collect();
    let force: Vec<f64> = speed_kmh
        .iter()
        .map(|&v| body.road_load(v / KMH_PER_MPS, 0.0, v > 0.0).total_n())
        .collect();
    SteadyState {
        gear: vehicle.gearbox.selected_gear,
        torque_nm: force
            .iter()
            .map(|f| f * vehicle.wheel.radius_m / ratio)
            .collect(),
        power_kw: force
            .iter()
            .zip(&speed_kmh)
            .map(|(f, v)| f * v / KMH_PER_MPS / 1000.0)
            .collect(),
        speed_kmh,
    }
}

/// The forward simulations of the built cycle: the vehicle as it is, at each of
/// [`REGEN_SHARES`], and in every gear.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The vehicle as its file says, with every step.
    pub main: SimResult,
    /// `regen.json`.
    pub regen: Vec<RegenRun>,
    /// `sim_regen.csv`.
    pub regen_series: SeriesTable,
    /// `sim_gears.csv`.
    pub gear_series: SeriesTable,
}

/// Runs the vehicle on the cycle as it is, at each regeneration share and in every gear.
/// `progress` is told which part is running.
pub fn simulate(
    vehicle: &Vehicle,
    cycle: &Cycle,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<Simulation> {
    let run = |opts: SimOptions| {
        drivecycle_sim::simulate(
            vehicle,
            cycle,
            &SimOptions {
                record_steps: true,
                ..opts
            },
        )
    };
    let main = run(SimOptions::default())?;
    let time_s: Vec<f64> = main.steps.iter().map(|s| s.time_s).collect();

    progress("regeneration shares 0, 30, 50, 80 %");
    let mut runs = Vec::new();
    for share in REGEN_SHARES {
        runs.push((
            share,
            run(SimOptions {
                regen_share: Some(share),
                ..SimOptions::default()
            })?,
        ));
    }
    let col = |name: String, values: Vec<f64>| NamedSeries { name, values };
    let mut regen_cols: Vec<NamedSeries> = runs
        .iter()
        .map(|(share, r)| {
            col(
                format!("soc_pct_regen_{:.0}", share * 100.0),
                r.steps.iter().map(|s| s.soc_pct).collect(),
            )
        })
        .collect();
    regen_cols.extend(runs.iter().map(|(share, r)| {
        col(
            format!("energy_net_kwh_regen_{:.0}", share * 100.0),
            r.steps
                .iter()
                // Net at the terminals, out − in: the quantity of regen.json's battery_net_kwh.
                .map(|s| s.energy_out_kwh - s.energy_in_kwh)
                .collect(),
        )
    }));

    progress("every gear");
    let mut gear_cols = Vec::new();
    // The quasi-static demand, T = F·r/G at every sample, beside the forward model's torque:
    // the study's Figures 21–23 plot the demand, which may pass the motor's limit.
    let force = drivecycle_sim::traction_force_n(vehicle, cycle);
    for g in 1..=vehicle.gearbox.ratios.len() {
        let gear = u8::try_from(g).context("too many gears")?;
        if let Some(ratio) = vehicle.overall_ratio(gear) {
            gear_cols.push(col(
                format!("demand_torque_nm_gear_{g}"),
                force
                    .iter()
                    .map(|f| f * vehicle.wheel.radius_m / ratio)
                    .collect(),
            ));
        }
        let r = run(SimOptions {
            gear: Some(gear),
            ..SimOptions::default()
        })?;
        gear_cols.push(col(
            format!("torque_nm_gear_{g}"),
            r.steps.iter().map(|s| s.torque_nm).collect(),
        ));
        gear_cols.push(col(
            format!("motor_power_kw_gear_{g}"),
            r.steps.iter().map(|s| s.motor_power_kw).collect(),
        ));
    }
    Ok(Simulation {
        regen: runs
            .into_iter()
            .map(|(regen_share, r)| RegenRun {
                regen_share,
                summary: r.summary,
            })
            .collect(),
        regen_series: SeriesTable {
            time_s: time_s.clone(),
            columns: regen_cols,
        },
        gear_series: SeriesTable {
            time_s,
            columns: gear_cols,
        },
        main,
    })
}

/// Sweeps of mass and rolling coefficient over the study's ranges (section 4.3: curb to gross
/// mass, good pavement to sand), on every cycle (`sweep.json`).
pub fn sweep(vehicle: &Vehicle, cycles: &[Cycle]) -> anyhow::Result<SweepFile> {
    use drivecycle_sim::Param;
    let sweeps = [
        (Param::MassKg, "vehicle mass (kg)", 1360.0, 2127.0, 8),
        (Param::RollingCoeff, "rolling coefficient", 0.01, 0.11, 11),
    ];
    let mut file = SweepFile { sweeps: Vec::new() };
    for (param, label, from, to, steps) in sweeps {
        let values = param.values(from, to, steps)?;
        file.sweeps.push(SweepSet {
            param: param.name().into(),
            label: label.into(),
            rows: drivecycle_sim::sweep(vehicle, param, &values, cycles)?,
        });
    }
    Ok(file)
}

/// `name` reduced to letters, digits, `-` and `_`, for file names.
pub fn slug(name: &str) -> String {
    let base = Path::new(name)
        .file_name()
        .map_or(name.to_string(), |f| f.to_string_lossy().into_owned());
    slug_text(&base)
}

/// A file name for a trace: its file's slug, then its part's (the track's label within the
/// file, up to any parenthesised description: a `/` in a topic or a note is no folder).
pub fn trace_slug(path: &str, part: &str) -> String {
    let part = part.split(" (").next().unwrap_or(part).trim();
    if part.is_empty() {
        slug(path)
    } else {
        format!("{}_{}", slug(path), slug_text(part))
    }
}

fn slug_text(base: &str) -> String {
    let mut s: String = base
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    let s = s.trim_matches('_').to_string();
    if s.is_empty() {
        "trace".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_s_bytes_ingest_as_the_file_does() {
        // Bytes fetched from object storage must give what the path gives: every format the
        // demo fleet holds, a trace CSV taken as it is, and a file that is neither.
        let fleet = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/demo-fleet");
        let dir = tempfile::tempdir().unwrap();
        let trace = dir.path().join("cycle.csv");
        std::fs::write(&trace, "time_s,speed_kmh\n0,0\n1,3.6\n2,7.2\n3,3.6\n4,0\n").unwrap();
        let junk = dir.path().join("junk.gpx");
        std::fs::write(&junk, "<gpx><trk><trkseg><trkpt lat=\"1\"").unwrap();
        let clean = CleanOptions::default();
        let mut paths: Vec<PathBuf> = [
            "d01-mon-peak.ulg",
            "d05-sat-morning.gpx",
            "d08-tue-morning.csv",
        ]
        .iter()
        .map(|f| fleet.join(f))
        .collect();
        paths.extend([trace, junk]);
        for p in &paths {
            let data = std::fs::read(p).unwrap();
            let by_path = ingest_file(p, &clean, None).unwrap();
            let by_bytes = ingest_bytes(&data, p, &clean, None).unwrap();
            assert_eq!(by_path, by_bytes, "{}", p.display());
        }
        let cycle = ingest_file(&paths[3], &clean, None).unwrap();
        assert!(cycle.entry.traces[0].report.is_none(), "taken as it is");
        assert!(ingest_file(&paths[4], &clean, None)
            .unwrap()
            .entry
            .error
            .is_some());
    }

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(slug("data/kathmandu-demo.ulg"), "kathmandu-demo_ulg");
        // A ULog track's label names its topic and layout; neither `/` nor the note is a path.
        assert_eq!(
            trace_slug(
                "data/kathmandu-demo.ulg",
                "vehicle_gps_position[0] (int32 lat/lon ×1e7, 1407 fixes, 1405 usable)"
            ),
            "kathmandu-demo_ulg_vehicle_gps_position_0"
        );
        assert_eq!(trace_slug("a/b.mcap", "/gps/fix"), "b_mcap_gps_fix");
        assert_eq!(
            slug("../x/bus log.csv vehicle 2205"),
            "bus_log_csv_vehicle_2205"
        );
        assert_eq!(slug("///"), "trace");
    }
}
