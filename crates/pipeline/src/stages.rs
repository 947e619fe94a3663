//! The job's stages, each a function from typed input to typed output that can be called on
//! its own: [`ingest`] → [`population`] → [`build`] → [`assess`] → [`analyze`] → [`simulate`]
//! → [`sweep`]. None writes a file; [`crate::folder`] turns their outputs into the run folder.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::Context;
use drivecycle_cycle::{BuildOptions, BuildResult, Cycle, Param as StatParam, KMH_PER_MPS};
use drivecycle_ingest::{CleanOptions, FileOutcome, ReadOptions};
use drivecycle_sim::{SimOptions, SimResult, Vehicle};
use drivecycle_trace::Trace;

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
    let outcomes = drivecycle_ingest::ingest_paths(inputs, &ReadOptions::default(), clean);
    let mut out = Ingested {
        summary: IngestSummary::default(),
        traces: Vec::new(),
        members: Vec::new(),
        member_trace: Vec::new(),
    };
    for o in outcomes {
        let entry = if drivecycle_trace::is_trace_csv(&o.path) || o.tracks.is_err() {
            ingest_as_trace(&o, &mut out)
        } else {
            ingest_tracks(o, &mut out)?
        };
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
fn ingest_as_trace(o: &FileOutcome, out: &mut Ingested) -> IngestInput {
    let path = o.path.display().to_string();
    let mut entry = IngestInput {
        path: path.clone(),
        error: None,
        traces: Vec::new(),
    };
    let read = drivecycle_trace::read_path(&o.path)
        .map_err(drivecycle_cycle::CycleError::from)
        .and_then(|segs| Ok((Cycle::from_segments(&segs)?, segs)));
    match read {
        Ok((cycles, segs)) => {
            let csv = trace_csv(out.traces.len(), &slug(&path));
            out.traces.push(Trace {
                name: path.clone(),
                points: segs.into_iter().flat_map(|t| t.points).collect(),
                ..Default::default()
            });
            entry.traces.push(IngestedTrace {
                name: path,
                csv,
                report: None,
            });
            for c in cycles {
                out.members.push(c);
                out.member_trace.push(out.traces.len() - 1);
            }
        }
        // Not a trace: the GPS reader's error says more, unless it looked like one.
        Err(e) => {
            entry.error = Some(match &o.tracks {
                Err(ie) if !drivecycle_trace::is_trace_csv(&o.path) => format!("{ie:#}"),
                _ => format!("{e:#}"),
            })
        }
    }
    entry
}

/// A GPS log's cleaned tracks: one trace each, each segment (the trace is split where the
/// logger fell silent) one member, with its grade from altitude.
fn ingest_tracks(o: FileOutcome, out: &mut Ingested) -> anyhow::Result<IngestInput> {
    let path = o.path.display().to_string();
    let mut entry = IngestInput {
        path: path.clone(),
        error: None,
        traces: Vec::new(),
    };
    let Ok(tracks) = o.tracks else {
        return Ok(entry);
    };
    for t in tracks {
        let c = match t {
            Ok(c) => c,
            Err(e) => {
                entry.error = Some(format!("{e:#}"));
                continue;
            }
        };
        let name = if c.part.is_empty() {
            path.clone()
        } else {
            format!("{path} {}", c.part)
        };
        let csv = trace_csv(out.traces.len(), &trace_slug(&path, &c.part));
        // The members carry the trace's full name; the trace keeps its own (no copy of it).
        let mut trace = c.trace;
        let own_name = std::mem::replace(&mut trace.name, name.clone());
        let members = Cycle::from_segments(std::slice::from_ref(&trace));
        trace.name = own_name;
        out.traces.push(trace);
        match members {
            Ok(cycles) => {
                for cyc in cycles {
                    out.members.push(cyc);
                    out.member_trace.push(out.traces.len() - 1);
                }
            }
            Err(e) => entry.error = Some(format!("trace {name}: {e:#}")),
        }
        entry.traces.push(IngestedTrace {
            name,
            csv,
            report: Some(serde_json::to_value(&c.report)?),
        });
    }
    Ok(entry)
}

/// `traces/NN-SLUG.csv` for the trace at `index` (from 0).
fn trace_csv(index: usize, slug: &str) -> String {
    format!("{}/{:02}-{}.csv", files::TRACES_DIR, index + 1, slug)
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
    let built = drivecycle_cycle::build(&p.members, opts).context("building the cycle")?;
    let mut cycle = built.cycle.clone();
    cycle.name = "built cycle".into();
    // The joined cycle keeps its first micro-trip's clock; a drive cycle starts at 0 s.
    if let Some(&t0) = cycle.time_s.first() {
        for t in &mut cycle.time_s {
            *t -= t0;
        }
    }
    let summary = build_summary(p, &built);
    Ok(Built {
        result: built,
        cycle,
        summary,
    })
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
fn stat_label(p: StatParam) -> (&'static str, f64) {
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
