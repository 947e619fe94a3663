//! `drivecycle stats | microtrips | build | compare`: statistics of cycles and traces, their
//! micro-trips, and building a representative cycle from a population of traces.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use drivecycle_cycle::{
    BuildOptions, Gates, Grouping, MarkovOptions, Method, SafdBins, StatsOptions, Thresholds,
    Weights,
};
use drivecycle_pipeline::commands::{self, load_all};
use drivecycle_pipeline::text;

use crate::term::Notes;

#[derive(Subcommand)]
pub enum Commands {
    /// Statistics of drive cycles or traces, side by side (bundled names or CSV files).
    Stats(StatsArgs),
    /// Split traces at their stops into micro-trips and group them by average speed.
    Microtrips(MicrotripsArgs),
    /// Build a representative cycle from a population of traces.
    Build(Box<BuildArgs>),
    /// Every statistic of each cycle against a population, with deviations and the score.
    Compare(CompareArgs),
}

#[derive(Args, Clone)]
struct ThresholdArgs {
    /// A sample slower than this is idle, km/h (also the stop speed).
    #[arg(long, value_name = "KMH", default_value_t = Thresholds::default().idle_speed_kmh)]
    idle_kmh: f64,
    /// Moving slower than this at steady speed is creeping, km/h; a micro-trip must exceed it.
    #[arg(long, value_name = "KMH", default_value_t = Thresholds::default().creep_speed_kmh)]
    creep_kmh: f64,
    /// |acceleration| above this is accelerating or decelerating, m/s².
    #[arg(long, value_name = "MPS2", default_value_t = Thresholds::default().accel_threshold_mps2)]
    accel_threshold_mps2: f64,
    /// An idle period must last this long to be a stop, s.
    #[arg(long, value_name = "S", default_value_t = Thresholds::default().min_stop_s)]
    min_stop_s: f64,
    /// SAFD speed bin width, km/h.
    #[arg(long, value_name = "KMH", default_value_t = SafdBins::default().speed_step_kmh)]
    safd_speed_step_kmh: f64,
    /// SAFD top speed (the last bin holds everything faster), km/h.
    #[arg(long, value_name = "KMH", default_value_t = SafdBins::default().speed_max_kmh)]
    safd_speed_max_kmh: f64,
    /// SAFD acceleration bin width, m/s².
    #[arg(long, value_name = "MPS2", default_value_t = SafdBins::default().accel_step_mps2)]
    safd_accel_step_mps2: f64,
    /// SAFD outermost acceleration bin centre, ±m/s².
    #[arg(long, value_name = "MPS2", default_value_t = SafdBins::default().accel_max_mps2)]
    safd_accel_max_mps2: f64,
}

impl ThresholdArgs {
    fn options(&self) -> anyhow::Result<StatsOptions> {
        let o = StatsOptions {
            thresholds: Thresholds {
                idle_speed_kmh: self.idle_kmh,
                creep_speed_kmh: self.creep_kmh,
                accel_threshold_mps2: self.accel_threshold_mps2,
                min_stop_s: self.min_stop_s,
            },
            safd: SafdBins {
                speed_step_kmh: self.safd_speed_step_kmh,
                speed_max_kmh: self.safd_speed_max_kmh,
                accel_step_mps2: self.safd_accel_step_mps2,
                accel_max_mps2: self.safd_accel_max_mps2,
            },
        };
        o.validate()?;
        Ok(o)
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum GroupingKind {
    /// Bins of equal width over the population's range of average speeds.
    Fixed,
    /// Bins with equal numbers of micro-trips.
    Quantiles,
}

#[derive(Args, Clone)]
struct GroupArgs {
    /// Number of speed groups.
    #[arg(long, default_value_t = 3)]
    groups: usize,
    /// How the group edges are chosen.
    #[arg(long, value_enum, default_value_t = GroupingKind::Fixed)]
    grouping: GroupingKind,
    /// Explicit inner group edges of average speed, km/h (e.g. `15,30`); overrides the two above.
    #[arg(long, value_name = "KMH,…", value_delimiter = ',')]
    group_edges_kmh: Vec<f64>,
}

impl GroupArgs {
    fn grouping(&self) -> Grouping {
        if !self.group_edges_kmh.is_empty() {
            return Grouping::Edges {
                edges_kmh: self.group_edges_kmh.clone(),
            };
        }
        match self.grouping {
            GroupingKind::Fixed => Grouping::Fixed {
                groups: self.groups,
            },
            GroupingKind::Quantiles => Grouping::Quantiles {
                groups: self.groups,
            },
        }
    }
}

#[derive(Args, Clone)]
struct WeightArgs {
    /// Weight of a target parameter, NAME=W (repeatable; 0 drops it). Names: avg_speed,
    /// avg_running_speed, avg_accel, avg_decel, idle_pct, accel_pct, decel_pct, cruise_pct,
    /// creep_pct, rpa (EU RDE), rpa_forward, pke, rms_accel, stops_per_km, max_speed, max_accel,
    /// max_decel, safd.
    #[arg(long = "weight", value_name = "NAME=W")]
    weights: Vec<String>,
}

impl WeightArgs {
    fn weights(&self) -> anyhow::Result<Weights> {
        let mut w = Weights::default();
        for s in &self.weights {
            w.set_from_str(s)?;
        }
        Ok(w)
    }
}

#[derive(Args)]
pub struct StatsArgs {
    /// Cycles or traces: bundled names or CSV files (`time_s,speed_kmh`, other columns ignored;
    /// each segment of a trace is shown as its own column).
    #[arg(value_name = "CYCLE", required = true)]
    cycles: Vec<String>,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    /// Print JSON (SI units, as named in each key) instead of a table.
    #[arg(long)]
    json: bool,
    /// Also write the statistics to FILE: Parquet when it ends in `.parquet` (one row per
    /// cycle, nested values as `group_key` columns, the SAFD left out), else the JSON.
    #[arg(short, long, value_name = "FILE")]
    output: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub struct MicrotripsArgs {
    /// Traces: bundled names or CSV files.
    #[arg(value_name = "TRACE", required = true)]
    traces: Vec<String>,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    groups: GroupArgs,
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,
    /// Also write the micro-trips to FILE: Parquet when it ends in `.parquet` (one row per
    /// micro-trip), else the JSON.
    #[arg(short, long, value_name = "FILE")]
    output: Option<std::path::PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum MethodArg {
    /// Micro-trips drawn at random from the speed groups in proportion (the study's method).
    #[value(alias = "microtrips")]
    Random,
    /// The best random candidates improved by hill climbing (swap, add, remove micro-trips).
    Local,
    /// Simulated annealing over the same moves.
    Anneal,
    /// Random draws from k-means clusters of the micro-trips' statistics.
    Cluster,
    /// Random walks on a speed × acceleration Markov chain learnt from the population.
    Markov,
}

impl MethodArg {
    pub(crate) fn method(self) -> Method {
        match self {
            MethodArg::Random => Method::Random,
            MethodArg::Local => Method::Local,
            MethodArg::Anneal => Method::Anneal,
            MethodArg::Cluster => Method::Cluster,
            MethodArg::Markov => Method::Markov,
        }
    }
}

#[derive(Args)]
pub struct BuildArgs {
    /// The population: traces as bundled names or CSV files.
    #[arg(value_name = "TRACE", required = true)]
    traces: Vec<String>,
    /// Where to write the chosen cycle (CSV `time_s,speed_kmh`).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Target duration, s (default: the population's mean trace duration, kept within
    /// 1200–1800 s and within the usable micro-trips' total).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Warn when a speed group holding at least this share of the population's time is
    /// missing from the chosen cycle, %.
    #[arg(long, value_name = "PCT", default_value_t = Gates::default().min_group_share_pct)]
    min_group_share_pct: f64,
    /// Warn when the weighted deviation per scored statistic (score / Σ weights) is above this,
    /// %.
    #[arg(long, value_name = "PCT", default_value_t = Gates::default().max_deviation_pct)]
    max_deviation_pct: f64,
    /// Keep traces that look like walking or cycling in the population (set aside by default).
    #[arg(long)]
    keep_non_driving: bool,
    /// Accepted relative distance from the target duration.
    #[arg(long, value_name = "FRACTION", default_value_t = BuildOptions::default().tolerance)]
    tolerance: f64,
    /// Number of candidates to generate.
    #[arg(long, default_value_t = BuildOptions::default().candidates)]
    candidates: usize,
    /// Seed of the candidate streams (same seed, same cycle).
    #[arg(long, default_value_t = BuildOptions::default().seed)]
    seed: u64,
    /// Number of ranked candidates to show.
    #[arg(long, default_value_t = BuildOptions::default().top)]
    top: usize,
    /// How candidates are made.
    #[arg(long, value_enum, default_value_t = MethodArg::Random)]
    method: MethodArg,
    /// local, anneal: moves scored after the random draws, all starts together.
    #[arg(long, value_name = "N", default_value_t = BuildOptions::default().evaluations)]
    evaluations: usize,
    /// local, anneal: number of the best random candidates to start from.
    #[arg(long, value_name = "K", default_value_t = BuildOptions::default().starts)]
    starts: usize,
    /// cluster: number of k-means clusters (default: the number of speed groups).
    #[arg(long, value_name = "K")]
    clusters: Option<usize>,
    /// Draw the micro-trips at trace ends that start or end moving as snippets, ramped to rest
    /// (by default they are left out).
    #[arg(long)]
    snippets: bool,
    /// Markov: order of the chain (a state is the last N speed × acceleration bins).
    #[arg(long, value_name = "N", default_value_t = MarkovOptions::default().order)]
    order: usize,
    /// Markov: reject walks whose SAFD difference from the population is above this, %.
    #[arg(long, value_name = "PCT")]
    markov_max_safd_pct: Option<f64>,
    /// Markov: uniform step the traces are resampled to, s.
    #[arg(long, value_name = "S", default_value_t = MarkovOptions::default().step_s)]
    markov_step_s: f64,
    /// Markov: speed bin width, km/h.
    #[arg(long, value_name = "KMH", default_value_t = MarkovOptions::default().speed_bin_kmh)]
    markov_speed_bin_kmh: f64,
    /// Markov: acceleration bin width, m/s².
    #[arg(long, value_name = "MPS2", default_value_t = MarkovOptions::default().accel_bin_mps2)]
    markov_accel_bin_mps2: f64,
    /// A whole cycle to assess and rank beside the candidates (repeatable).
    #[arg(long, value_name = "CYCLE")]
    offer: Vec<String>,
    /// A vehicle file: its net battery Wh/km (forward model) on the re-ranked candidates
    /// against the population's (the vehicle over every trace, distance-weighted).
    #[arg(long, value_name = "FILE")]
    vehicle: Option<PathBuf>,
    /// Weight of the vehicle's Wh/km deviation in the score (0: reported only).
    #[arg(long, value_name = "W", default_value_t = 1.0, requires = "vehicle")]
    energy_weight: f64,
    /// Joined candidates re-ranked on exact figures when the vehicle's energy or the VSP
    /// distribution is weighted (else --top).
    #[arg(long, value_name = "N", default_value_t = BuildOptions::default().rerank)]
    rerank: usize,
    /// Also build on the rest after holding out this share of the traces (seeded by --seed)
    /// and assess that cycle on the held-out ones, %.
    #[arg(long, value_name = "PCT")]
    holdout_pct: Option<f64>,
    /// Search with this many seeds (--seed, --seed + 1, …) and report the spread of the score;
    /// the cycle written stays --seed's.
    #[arg(long, value_name = "N", default_value_t = 1)]
    seeds: usize,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    groups: GroupArgs,
    #[command(flatten)]
    weights: WeightArgs,
    /// Print the whole result as JSON instead of tables (the cycle still goes to --output).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct CompareArgs {
    /// Cycles to compare: bundled names or CSV files.
    #[arg(value_name = "CYCLE", required = true)]
    cycles: Vec<String>,
    /// The population to compare against (without it, the cycles are shown side by side).
    #[arg(long, value_name = "TRACE", num_args = 1..)]
    population: Vec<String>,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    weights: WeightArgs,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            Commands::Stats(a) => run_stats(a),
            Commands::Microtrips(a) => run_microtrips(a),
            Commands::Build(a) => run_build(*a),
            Commands::Compare(a) => run_compare(a),
        }
    }
}

fn run_stats(a: StatsArgs) -> anyhow::Result<()> {
    let o = a.thresholds.options()?;
    commands::input_summaries(&a.cycles, &mut Notes);
    let cycles = load_all(&a.cycles)?;
    let stats = drivecycle_cycle::stats_each(&cycles, &o)?;
    if let Some(p) = &a.output {
        write_table_or_json(&a.cycles, p, &stats, &stats)?;
    }
    if a.json {
        return crate::output::print_json(&stats);
    }
    crate::term::print(&text::stats(&stats, &o))?;
    Ok(())
}

/// Writes `rows` as a Parquet table when `path` ends in `.parquet`, else `json` as JSON; never
/// over one of the `inputs`.
fn write_table_or_json<T: serde::Serialize>(
    inputs: &[String],
    path: &std::path::Path,
    rows: &[T],
    json: &impl serde::Serialize,
) -> anyhow::Result<()> {
    let inputs: Vec<&std::path::Path> = inputs.iter().map(std::path::Path::new).collect();
    crate::output::guard(inputs.iter().copied(), [path])?;
    if drivecycle_trace::is_parquet_path(path) {
        let bytes = drivecycle_pipeline::parquet::records_bytes(rows)?;
        crate::output::write_bytes(path, &bytes)
    } else {
        crate::output::write_json(path, json)
    }
}

fn run_microtrips(a: MicrotripsArgs) -> anyhow::Result<()> {
    let o = a.thresholds.options()?;
    let r = commands::microtrips(&a.traces, o.thresholds, &a.groups.grouping(), &mut Notes)?;
    if let Some(p) = &a.output {
        write_table_or_json(&a.traces, p, &r.microtrips, &r)?;
    }
    if a.json {
        return crate::output::print_json(&r);
    }
    crate::term::print(&text::microtrips(&r))?;
    Ok(())
}

fn run_build(a: BuildArgs) -> anyhow::Result<()> {
    crate::output::guard(
        a.traces
            .iter()
            .chain(&a.offer)
            .map(std::path::Path::new)
            .chain(a.vehicle.as_deref()),
        [a.output.as_path()],
    )?;
    let external = commands::vehicle_energy(a.vehicle.as_deref(), a.energy_weight)?;
    let stats = a.thresholds.options()?;
    let population = commands::build_population(&a.traces, a.keep_non_driving, &mut Notes)?;
    let offered = load_all(&a.offer)?;
    let opts = BuildOptions {
        stats,
        grouping: a.groups.grouping(),
        weights: a.weights.weights()?,
        duration_s: a.duration,
        tolerance: a.tolerance,
        candidates: a.candidates,
        seed: a.seed,
        top: a.top,
        method: a.method.method(),
        markov: MarkovOptions {
            step_s: a.markov_step_s,
            speed_bin_kmh: a.markov_speed_bin_kmh,
            accel_bin_mps2: a.markov_accel_bin_mps2,
            order: a.order,
            max_safd_pct: a.markov_max_safd_pct,
        },
        evaluations: a.evaluations,
        starts: a.starts,
        clusters: a.clusters,
        snippets: a.snippets,
        offered,
        gates: Gates {
            min_group_share_pct: a.min_group_share_pct,
            max_deviation_pct: a.max_deviation_pct,
        },
        external,
        rerank: a.rerank,
    };
    let report = commands::build(
        population,
        &opts,
        &drivecycle_cycle::validate::ValidationOptions {
            holdout_pct: a.holdout_pct,
            seeds: a.seeds,
        },
    )?;
    let r = &report.result;
    for w in &r.warnings {
        crate::term::note(&format!("warning: {}", w.message));
    }
    if crate::output::wants_mcap(&a.output) {
        crate::output::write_cycle_mcap(&a.output, &r.cycle)?;
    } else {
        crate::output::write_file(&a.output, |w| Ok(r.cycle.write_csv(w)?))?;
    }
    if a.json {
        return crate::output::print_json(&report);
    }
    crate::term::print_beside(
        &text::build(&report, &a.output),
        crate::output::is_stdout(&a.output),
    )?;
    Ok(())
}

fn run_compare(a: CompareArgs) -> anyhow::Result<()> {
    let o = a.thresholds.options()?;
    let weights = a.weights.weights()?;
    let r = commands::compare(&a.cycles, &a.population, &o, &weights, &mut Notes)?;
    if a.json {
        return crate::output::print_json(&r);
    }
    crate::term::print(&text::compare(&r, &weights))?;
    Ok(())
}
