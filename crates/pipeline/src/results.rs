//! The typed results of a run: one type per file of the run folder, and [`RunResults`], all of
//! them together. Each serializes to its file and deserializes from it (see [`crate::folder`]),
//! so what the report draws is exactly what the folder holds.

use drivecycle_cycle::CycleStats;
use drivecycle_sim::{Analysis, GearChoice, GearSpeeds, Step, Summary, SweepRow, Vehicle};
use drivecycle_trace::Trace;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Every file of a run, typed: what `drivecycle run` writes and `drivecycle report` reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResults {
    /// `run.json`.
    pub info: RunInfo,
    /// `ingest.json`.
    pub ingest: IngestSummary,
    /// `traces/*.csv`, one per trace of `ingest.json`, in its order.
    pub traces: Vec<Trace>,
    /// `cycle.csv`: the built cycle (one segment, starting at 0 s).
    pub cycle: Trace,
    /// `build.json`.
    pub build: BuildSummary,
    /// `stats.json`.
    pub stats: StatsSummary,
    /// `vehicle.toml`.
    pub vehicle: Vehicle,
    /// `analysis.json`.
    pub analysis: AnalysisFile,
    /// `sim_summary.json`.
    pub summary: Summary,
    /// `sim_steps.csv`.
    pub steps: Vec<Step>,
    /// `regen.json`.
    pub regen: Vec<RegenRun>,
    /// `sim_regen.csv`: `soc_pct_regen_K` and `energy_net_kwh_regen_K` per share K %.
    pub regen_series: SeriesTable,
    /// `sim_gears.csv`: `demand_torque_nm_gear_G`, `torque_nm_gear_G`, `motor_power_kw_gear_G`.
    pub gear_series: SeriesTable,
    /// `sweep.json`.
    pub sweeps: SweepFile,
}

/// `run.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// `drivecycle <version>`.
    pub tool: String,
    /// The input paths as given (the bundled demo when none was).
    pub inputs: Vec<String>,
    /// Whether the inputs were the bundled demo data.
    pub demo: bool,
    /// Vehicle name.
    pub vehicle: String,
    /// Candidate-search seed.
    pub seed: u64,
    /// Candidates assessed.
    pub candidates: usize,
    /// Files written, relative to the output directory.
    pub files: Vec<String>,
    /// Every file of the run but run.json, with its size and SHA-256. Absent only while the
    /// run is being written (and in folders of older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manifest: Option<Vec<ManifestEntry>>,
}

/// One file of a run, as `sha256sum` would see it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Relative to the output directory, `/`-separated.
    pub path: String,
    pub size_bytes: u64,
    /// Lower-case hex.
    pub sha256: String,
}

/// `ingest.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IngestSummary {
    /// One entry per input file.
    pub inputs: Vec<IngestInput>,
}

/// One input file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IngestInput {
    /// As given on the command line.
    pub path: String,
    /// Why it could not be used, when it could not.
    pub error: Option<String>,
    /// The traces it gave.
    pub traces: Vec<IngestedTrace>,
}

/// One clean trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IngestedTrace {
    /// Trace name.
    pub name: String,
    /// Its CSV, relative to the output directory.
    pub csv: String,
    /// The cleaner's report (`drivecycle ingest`'s JSON, keys sorted); absent for inputs that
    /// were already clean time–speed traces, whose CSV then has only the columns they use.
    pub report: Option<Value>,
    /// What `--privacy` removed from the trace (`drivecycle ingest`'s `privacy` part); absent
    /// when the run kept the traces as cleaned.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub privacy: Option<Value>,
}

/// `build.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildSummary {
    /// Construction method (`microtrip` or `markov`).
    pub method: String,
    /// Seed.
    pub seed: u64,
    /// Candidates assessed.
    pub candidates: usize,
    /// Target duration, s.
    pub target_duration_s: f64,
    /// The population.
    pub population: PopulationSummary,
    /// Speed groups.
    pub groups: Vec<GroupRow>,
    /// Every micro-trip of the population.
    pub microtrips: Vec<MicroTripRow>,
    /// Weighted deviation of the chosen candidate, %.
    pub score: f64,
    /// Best candidates, best first.
    pub top: Vec<CandidateRow>,
    /// Reasons to doubt that the cycle represents the population (the quality gates).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Traces left out of the population as not road driving, each with the reason.
    #[serde(default)]
    pub set_aside: Vec<String>,
    /// The vehicle's net battery Wh/km on the chosen cycle against the population's (the
    /// vehicle over every trace, distance-weighted); its weighted deviation is part of the
    /// candidates' rank scores, not of `score`.
    #[serde(default)]
    pub energy: Option<drivecycle_cycle::TermRow>,
    /// The best search score after growing numbers of candidates.
    #[serde(default)]
    pub convergence: Vec<drivecycle_cycle::Checkpoint>,
    /// Hold-out and multi-seed validation, when asked for.
    #[serde(default)]
    pub validation: Option<drivecycle_cycle::validate::Validation>,
}

/// The traces the cycle was built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PopulationSummary {
    /// Trace names, in population order.
    pub traces: Vec<String>,
    /// Total duration, s.
    pub duration_s: f64,
    /// Total distance, m.
    pub distance_m: f64,
}

/// One speed group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupRow {
    /// Index from 0.
    pub group: usize,
    /// Lower edge of average speed, km/h.
    pub lo_kmh: f64,
    /// Upper edge, km/h.
    pub hi_kmh: f64,
    /// Micro-trips in it.
    pub microtrips: usize,
    /// Share of the population's time, %.
    pub time_pct: f64,
}

/// One micro-trip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MicroTripRow {
    /// Index of its trace in `ingest.json` order (the trace CSV it lies on).
    pub trace: usize,
    /// Index within its trace.
    pub index: usize,
    /// Start, s on its trace's clock.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
    /// Distance, m.
    pub distance_m: f64,
    /// Average speed, km/h.
    pub avg_speed_kmh: f64,
    /// Speed group.
    pub group: usize,
    /// Used in the chosen cycle.
    pub chosen: bool,
}

/// One ranked candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateRow {
    /// 1 = chosen.
    pub rank: usize,
    /// Weighted deviation, %.
    pub score: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Its micro-trips as `trace:index`, in order.
    pub microtrips: Vec<String>,
}

/// `stats.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsSummary {
    /// One row per statistic, in display units.
    pub rows: Vec<StatRow>,
    /// Weighted deviation, % (the sum of `weighted_pct`).
    pub score: f64,
    /// The population's full statistics (`drivecycle stats --json`, keys sorted).
    #[serde(serialize_with = "sorted_keys")]
    pub population: CycleStats,
    /// The built cycle's full statistics.
    #[serde(serialize_with = "sorted_keys")]
    pub cycle: CycleStats,
}

/// One statistic of population and cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatRow {
    /// Machine name (`avg_speed`).
    pub name: String,
    /// Human label with unit (`average speed (km/h)`).
    pub label: String,
    /// Population value, display unit.
    pub population: f64,
    /// Built cycle value, display unit.
    pub cycle: f64,
    /// (cycle − population) / |population|, %.
    pub deviation_pct: Option<f64>,
    /// Weight in the assessment (0: not a target).
    pub weight: f64,
    /// weight × |deviation|, %.
    pub weighted_pct: f64,
}

/// `analysis.json`: the quasi-static analysis of the built cycle and the reference cycles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisFile {
    /// Vehicle speed at the motor's base and top speed in each gear (Table 6).
    pub gear_speeds: Vec<GearSpeeds>,
    /// The built cycle, then the reference cycles.
    pub cycles: Vec<Analysis>,
    /// The gear to couple the motor in.
    pub recommendation: GearChoice,
    /// The motor's limits, for the charts' reference lines.
    pub motor: MotorLimits,
    /// Torque and power at constant speed on the level (the study's Figure 35).
    pub steady_state: SteadyState,
}

/// The motor's envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotorLimits {
    pub peak_torque_nm: f64,
    pub peak_power_kw: f64,
    pub max_speed_rpm: f64,
}

/// Torque and power at constant speed on the level in the selected gear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteadyState {
    pub gear: u8,
    pub speed_kmh: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub power_kw: Vec<f64>,
}

/// One run of `regen.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegenRun {
    /// Share of the braking the motor regenerates, 0–1.
    pub regen_share: f64,
    pub summary: Summary,
}

/// `sweep.json`: one sweep per parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepFile {
    /// Sweeps in display order.
    pub sweeps: Vec<SweepSet>,
}

/// One parameter's sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSet {
    /// The sim crate's parameter name.
    pub param: String,
    /// Axis label with unit.
    pub label: String,
    /// The sim crate's rows (`drivecycle sweep --json`, keys sorted).
    #[serde(serialize_with = "sorted_keys")]
    pub rows: Vec<SweepRow>,
}

/// Named series over one time axis (a CSV of `time_s` and one column per series; a missing
/// value is an empty cell, NaN here).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SeriesTable {
    pub time_s: Vec<f64>,
    pub columns: Vec<NamedSeries>,
}

/// One column of a [`SeriesTable`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedSeries {
    /// Column name with its unit (`soc_pct_regen_30`).
    pub name: String,
    pub values: Vec<f64>,
}

impl SeriesTable {
    /// The column called `name`.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }

    /// The columns `PREFIX<K>` with K a number, in order of K.
    pub fn numbered<K: std::str::FromStr + Ord + Copy>(&self, prefix: &str) -> Vec<(K, &[f64])> {
        let mut out: Vec<(K, &[f64])> = self
            .columns
            .iter()
            .filter_map(|c| {
                let k = c.name.strip_prefix(prefix)?.parse::<K>().ok()?;
                Some((k, c.values.as_slice()))
            })
            .collect();
        out.sort_by_key(|(k, _)| *k);
        out
    }
}

/// Serializes `v` through a JSON value, whose objects keep their keys sorted: the layout the
/// run folder has always had for the libraries' own structs nested in its files.
fn sorted_keys<S: serde::Serializer, T: Serialize>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(v)
        .map_err(serde::ser::Error::custom)?
        .serialize(s)
}
