//! `drivecycle stats | microtrips | build | compare`: statistics of cycles and traces, their
//! micro-trips, and building a representative cycle from a population of traces.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use drivecycle_cycle::validate::ValidationOptions;
use drivecycle_cycle::{BuildOptions, GroupingSettings, StatsOptions, WeightSettings};
use drivecycle_pipeline::commands::{self, load_all};
use drivecycle_pipeline::{encode, text};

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

#[derive(Args)]
pub struct StatsArgs {
    /// Cycles or traces: bundled names or CSV files (`time_s,speed_kmh`, other columns ignored;
    /// each segment of a trace is shown as its own column).
    #[arg(value_name = "CYCLE", required = true)]
    cycles: Vec<String>,
    #[command(flatten)]
    stats: StatsOptions,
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
    stats: StatsOptions,
    #[command(flatten)]
    groups: GroupingSettings,
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,
    /// Also write the micro-trips to FILE: Parquet when it ends in `.parquet` (one row per
    /// micro-trip), else the JSON.
    #[arg(short, long, value_name = "FILE")]
    output: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub struct BuildArgs {
    /// The population: traces as bundled names or CSV files.
    #[arg(value_name = "TRACE", required = true)]
    traces: Vec<String>,
    /// Where to write the chosen cycle (CSV `time_s,speed_kmh`).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Keep traces that look like walking or cycling in the population (set aside by default).
    #[arg(long)]
    keep_non_driving: bool,
    #[command(flatten)]
    build: BuildOptions,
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
    #[command(flatten)]
    validation: ValidationOptions,
    #[command(flatten)]
    stats: StatsOptions,
    #[command(flatten)]
    groups: GroupingSettings,
    #[command(flatten)]
    weights: WeightSettings,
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
    stats: StatsOptions,
    #[command(flatten)]
    weights: WeightSettings,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// The statistics' settings, checked.
fn checked(o: StatsOptions) -> anyhow::Result<StatsOptions> {
    o.validate()?;
    Ok(o)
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
    let o = checked(a.stats)?;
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
    path: &Path,
    rows: &[T],
    json: &impl serde::Serialize,
) -> anyhow::Result<()> {
    crate::output::guard(inputs.iter().map(Path::new), [path])?;
    crate::output::write_bytes(path, &encode::rows_or_json(path, rows, json)?)
}

fn run_microtrips(a: MicrotripsArgs) -> anyhow::Result<()> {
    let o = checked(a.stats)?;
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
            .map(Path::new)
            .chain(a.vehicle.as_deref()),
        [a.output.as_path()],
    )?;
    let external = commands::vehicle_energy(a.vehicle.as_deref(), a.energy_weight)?;
    let stats = checked(a.stats)?;
    let population = commands::build_population(&a.traces, a.keep_non_driving, &mut Notes)?;
    let offered = load_all(&a.offer)?;
    let opts = BuildOptions {
        stats,
        grouping: a.groups.grouping(),
        weights: a.weights.weights()?,
        offered,
        external,
        ..a.build
    };
    let report = commands::build(population, &opts, &a.validation)?;
    let r = &report.result;
    for w in &r.warnings {
        crate::term::note(&format!("warning: {}", w.message));
    }
    crate::output::write_bytes(&a.output, &encode::cycle_file(&a.output, &r.cycle)?)?;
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
    let o = checked(a.stats)?;
    let weights = a.weights.weights()?;
    let r = commands::compare(&a.cycles, &a.population, &o, &weights, &mut Notes)?;
    if a.json {
        return crate::output::print_json(&r);
    }
    crate::term::print(&text::compare(&r, &weights))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use drivecycle_cycle::{BuildOptions, StatsOptions};

    /// The flags' defaults are the library's (`BuildOptions::default()`, whose statistics,
    /// grouping and weights the command sets from flags of its own).
    #[test]
    fn unset_flags_are_the_library_defaults() {
        let super::Commands::Build(a) =
            super::super::parse(&["d", "build", "t.csv", "-o", "c.csv"])
        else {
            panic!("not build");
        };
        let (b, d) = (&a.build, BuildOptions::default());
        assert_eq!(a.stats, StatsOptions::default());
        assert_eq!(b.stats, d.stats);
        assert_eq!(b.duration_s, d.duration_s);
        assert_eq!(b.gates, d.gates);
        assert_eq!(b.tolerance, d.tolerance);
        assert_eq!(b.candidates, d.candidates);
        assert_eq!(b.seed, d.seed);
        assert_eq!(b.top, d.top);
        assert_eq!(b.method, d.method);
        assert_eq!(b.evaluations, d.evaluations);
        assert_eq!(b.starts, d.starts);
        assert_eq!(b.clusters, d.clusters);
        assert_eq!(b.snippets, d.snippets);
        assert_eq!(b.markov, d.markov);
        assert_eq!(b.rerank, d.rerank);
        assert_eq!(a.groups, drivecycle_cycle::GroupingSettings::default());
        assert_eq!(
            a.validation,
            drivecycle_cycle::validate::ValidationOptions::default()
        );
    }
}
