//! What the cycle commands `microtrips`, `build` and `compare` compute, as typed results a front
//! end prints or serialises whole (their `Serialize` is the command's `--json`). Inputs are
//! bundled cycle names or trace files; notes a person should read (each input's quality, the
//! traces set aside) go to [`Progress::note`] in the order the work finds them, so a front end
//! shows them before any later error.

use std::path::Path;

use anyhow::Context;
use drivecycle_cycle::build::compare as compare_cycles;
use drivecycle_cycle::screen::{screen, Screen, ScreenOptions};
use drivecycle_cycle::validate::{validate, Validation, ValidationOptions};
use drivecycle_cycle::{
    split_population, Assessment, BuildOptions, BuildResult, Cycle, CycleStats, ExternalTerm,
    Grouping, Groups, MicroTrip, StatsOptions, Thresholds, Weights, KMH_PER_MPS,
};
pub use drivecycle_ingest::quality::InputSummary;
use serde::Serialize;

use crate::Progress;

/// Every cycle or trace named, each segment of a trace CSV as its own member: the time between
/// segments is the logger's silence, never driving.
pub fn load_all(names: &[String]) -> anyhow::Result<Vec<Cycle>> {
    let mut out = Vec::new();
    for n in names {
        out.extend(Cycle::load_segments(n).with_context(|| format!("loading {n}"))?);
    }
    Ok(out)
}

/// One cycle to drive a vehicle on. A trace of several segments is refused, not simulated as
/// one drive: the time between its segments is silence, and which segment (or which joining of
/// them) a user means is theirs to say.
pub fn load_cycle(name: &str) -> anyhow::Result<Cycle> {
    match Cycle::load(name) {
        Err(e @ drivecycle_cycle::CycleError::Segments { .. }) => Err(anyhow::Error::new(e)
            .context(format!(
                "loading cycle `{name}`: simulate one segment at a time \
                 (`drivecycle ingest --split-segments` writes each as its own file)"
            ))),
        r => r.with_context(|| format!("loading cycle `{name}`")),
    }
}

/// [`load_cycle`] of each name, in order.
pub fn load_cycles(names: &[String]) -> anyhow::Result<Vec<Cycle>> {
    names.iter().map(|c| load_cycle(c)).collect()
}

/// Summaries of the inputs that carry any (trace files with ingest's quality columns), each
/// also noted as its one-line form.
pub fn input_summaries(names: &[String], progress: &mut dyn Progress) -> Vec<InputSummary> {
    let out: Vec<InputSummary> = names
        .iter()
        .filter_map(|i| drivecycle_ingest::quality::summarize(i))
        .collect();
    for s in &out {
        progress.note(&s.line());
    }
    out
}

/// Splits `population` into road driving and the rest (unless `keep`), noting each trace set
/// aside. Errors when nothing would be left.
pub fn screen_population(
    population: Vec<Cycle>,
    keep: bool,
    progress: &mut dyn Progress,
) -> anyhow::Result<(Vec<Cycle>, Vec<Screen>)> {
    let o = ScreenOptions::default();
    let mut kept = Vec::with_capacity(population.len());
    let mut set_aside = Vec::new();
    let n = population.len();
    for c in population {
        let s = screen(&c, &o);
        if keep || s.is_driving() {
            kept.push(c);
        } else {
            progress.note(&format!("note: set aside {}: {}", s.name, s.reason));
            set_aside.push(s);
        }
    }
    if kept.is_empty() {
        anyhow::bail!(
            "none of the {n} trace(s) is road driving (each set aside above); pass \
             --keep-non-driving to build from them anyway"
        );
    }
    if !set_aside.is_empty() {
        progress.note(&format!(
            "note: {} of {n} trace(s) set aside as not road driving (--keep-non-driving keeps them)",
            set_aside.len()
        ));
    }
    Ok((kept, set_aside))
}

/// `microtrips`: the traces split at their stops and grouped by average speed.
#[derive(Debug, Clone, Serialize)]
pub struct MicrotripsReport {
    pub inputs: Vec<InputSummary>,
    pub thresholds: Thresholds,
    pub microtrips: Vec<MicroTrip>,
    pub groups: Groups,
    /// Traces read (each segment of a trace file counts).
    #[serde(skip)]
    pub traces: usize,
}

/// Splits the traces `names` into micro-trips and groups them.
pub fn microtrips(
    names: &[String],
    thresholds: Thresholds,
    grouping: &Grouping,
    progress: &mut dyn Progress,
) -> anyhow::Result<MicrotripsReport> {
    let inputs = input_summaries(names, progress);
    let traces = load_all(names)?;
    let mut trips = split_population(&traces, &thresholds)?;
    let groups = Groups::assign(&mut trips, grouping)?;
    Ok(MicrotripsReport {
        inputs,
        thresholds,
        microtrips: trips,
        groups,
        traces: traces.len(),
    })
}

/// The population `build` draws from, read and screened.
#[derive(Debug, Clone)]
pub struct BuildPopulation {
    pub inputs: Vec<InputSummary>,
    /// The road-driving traces (all of them when kept).
    pub traces: Vec<Cycle>,
    pub set_aside: Vec<Screen>,
}

/// Reads the traces `names` and sets aside what is not road driving (unless `keep`).
pub fn build_population(
    names: &[String],
    keep: bool,
    progress: &mut dyn Progress,
) -> anyhow::Result<BuildPopulation> {
    let inputs = input_summaries(names, progress);
    let (traces, set_aside) = screen_population(load_all(names)?, keep, progress)?;
    Ok(BuildPopulation {
        inputs,
        traces,
        set_aside,
    })
}

/// The energy term of `build --vehicle`: the vehicle file's Wh/km at `weight`; `None` without
/// a vehicle.
pub fn vehicle_energy(vehicle: Option<&Path>, weight: f64) -> anyhow::Result<Option<ExternalTerm>> {
    let Some(p) = vehicle else {
        return Ok(None);
    };
    let v = drivecycle_sim::Vehicle::from_path(p)?;
    if !(weight.is_finite() && weight >= 0.0) {
        anyhow::bail!("--energy-weight is {weight}; expected a finite value ≥ 0");
    }
    Ok(Some(crate::energy::energy_term(&v, weight)))
}

/// `build`: the cycle built, its validation and what was read.
#[derive(Debug, Clone, Serialize)]
pub struct BuildReport {
    #[serde(flatten)]
    pub result: BuildResult,
    pub validation: Validation,
    pub inputs: Vec<InputSummary>,
    pub set_aside: Vec<Screen>,
    /// The traces built from.
    #[serde(skip)]
    pub population: Vec<Cycle>,
}

/// Builds a cycle from `population` and validates it.
pub fn build(
    population: BuildPopulation,
    opts: &BuildOptions,
    validation: &ValidationOptions,
) -> anyhow::Result<BuildReport> {
    let result = drivecycle_cycle::build(&population.traces, opts)?;
    let validation = validate(&population.traces, opts, &result, validation)?;
    Ok(BuildReport {
        result,
        validation,
        inputs: population.inputs,
        set_aside: population.set_aside,
        population: population.traces,
    })
}

/// `compare`: each cycle's statistics, and against a population its assessment.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    pub inputs: Vec<InputSummary>,
    /// The population's statistics (`None`: the cycles side by side).
    pub population: Option<CycleStats>,
    pub cycles: Vec<CycleStats>,
    /// One per cycle, in order; empty without a population.
    pub assessments: Vec<Assessment>,
    /// Traces in the population (each segment of a trace file counts).
    #[serde(skip)]
    pub population_traces: usize,
}

/// The cycles `names` against the traces `population` (side by side when it is empty).
pub fn compare(
    names: &[String],
    population: &[String],
    o: &StatsOptions,
    weights: &Weights,
    progress: &mut dyn Progress,
) -> anyhow::Result<CompareReport> {
    let mut inputs = input_summaries(names, progress);
    inputs.extend(input_summaries(population, progress));
    let cycles = load_all(names)?;
    if population.is_empty() {
        return Ok(CompareReport {
            inputs,
            population: None,
            cycles: drivecycle_cycle::stats_each(&cycles, o)?,
            assessments: Vec::new(),
            population_traces: 0,
        });
    }
    let traces = load_all(population)?;
    let (pop, results) = compare_cycles(&cycles, &traces, o, weights)?;
    let (cycles, assessments) = results.into_iter().unzip();
    Ok(CompareReport {
        inputs,
        population: Some(pop),
        cycles,
        assessments,
        population_traces: traces.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Collects the notes.
    #[derive(Default)]
    struct Lines(Vec<String>);

    impl Progress for Lines {
        fn note(&mut self, line: &str) {
            self.0.push(line.to_string());
        }
    }

    /// 20 minutes at walking pace with a stop every 200 s.
    fn walk() -> Cycle {
        let t: Vec<f64> = (0..1200).map(f64::from).collect();
        let v: Vec<f64> = (0..1200)
            .map(|i| if i % 200 < 20 { 0.0 } else { 4.5 / 3.6 })
            .collect();
        Cycle::new("walk", t, v).unwrap()
    }

    #[test]
    fn a_walk_alone_is_set_aside_with_a_note_then_refused() {
        let mut notes = Lines::default();
        let e = screen_population(vec![walk()], false, &mut notes).unwrap_err();
        assert!(e.to_string().starts_with("none of the 1 trace(s)"), "{e}");
        assert_eq!(notes.0.len(), 1);
        assert!(
            notes.0[0].starts_with("note: set aside walk: "),
            "{:?}",
            notes.0
        );
    }

    #[test]
    fn kept_when_asked_and_the_set_aside_counted() {
        let mut notes = Lines::default();
        let (kept, aside) = screen_population(vec![walk()], true, &mut notes).unwrap();
        assert_eq!((kept.len(), aside.len(), notes.0.len()), (1, 0, 0));
        let udds = Cycle::load("udds").unwrap();
        let (kept, aside) = screen_population(vec![walk(), udds], false, &mut notes).unwrap();
        assert_eq!((kept.len(), aside.len()), (1, 1));
        assert_eq!(
            notes.0.last().map(String::as_str),
            Some(
                "note: 1 of 2 trace(s) set aside as not road driving (--keep-non-driving keeps \
                 them)"
            )
        );
    }

    /// A bundled cycle loads; a trace of two segments is refused with the way to split it,
    /// while `load_all` takes each segment as its own member.
    #[test]
    fn a_cycle_to_drive_is_one_segment() {
        assert_eq!(load_cycle("udds").unwrap().name, "udds");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("two.csv");
        std::fs::write(
            &p,
            "time_s,speed_kmh,segment\n0,0,0\n1,10,0\n2,0,0\n100,0,1\n101,20,1\n102,0,1\n",
        )
        .unwrap();
        let name = p.display().to_string();
        let e = format!("{:#}", load_cycle(&name).unwrap_err());
        assert!(e.contains("--split-segments"), "{e}");
        assert_eq!(load_all(&[name]).unwrap().len(), 2);
        assert!(load_cycles(&["udds".into(), "nonesuch".into()]).is_err());
    }

    #[test]
    fn compare_without_a_population_is_side_by_side() {
        let names = ["udds".to_string(), "hwfet".to_string()];
        let r = compare(
            &names,
            &[],
            &StatsOptions::default(),
            &Weights::default(),
            &mut Lines::default(),
        )
        .unwrap();
        assert!(r.population.is_none() && r.assessments.is_empty());
        assert_eq!(r.cycles.len(), 2);
        let json = serde_json::to_value(&r).unwrap();
        assert!(json.get("population_traces").is_none());
        assert!(json["population"].is_null());
    }
}

/// `cycles`: one bundled cycle, its figures and where it comes from.
#[derive(Debug, Clone, Serialize)]
pub struct BundledCycle {
    pub name: &'static str,
    pub samples: usize,
    pub step_s: f64,
    pub duration_s: f64,
    pub distance_km: f64,
    pub avg_speed_kmh: f64,
    pub max_speed_kmh: f64,
    pub source: &'static str,
}

/// Every bundled cycle, in the order `drivecycle_cycle::BUNDLED` lists them.
pub fn bundled_cycles() -> anyhow::Result<Vec<BundledCycle>> {
    let mut rows = Vec::new();
    for b in drivecycle_cycle::BUNDLED {
        let c = b.load()?;
        rows.push(BundledCycle {
            name: b.name,
            samples: c.len(),
            step_s: c
                .time_s
                .get(1)
                .zip(c.time_s.first())
                .map_or(0.0, |(t1, t0)| t1 - t0),
            duration_s: c.duration_s(),
            distance_km: c.distance_m() / 1000.0,
            avg_speed_kmh: c.distance_m() / c.duration_s() * KMH_PER_MPS,
            max_speed_kmh: c.speed_mps.iter().fold(0.0f64, |m, &v| m.max(v)) * KMH_PER_MPS,
            source: b.source,
        });
    }
    Ok(rows)
}
