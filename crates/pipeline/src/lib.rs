//! The whole drivecycle job as a library: typed stages (ingest → population → build → assess
//! → analyze → simulate → sweep, in [`stages`]), each callable on its own; [`RunResults`], the
//! typed result set whose files are the run folder ([`folder`]); and the report composed from
//! those results ([`report`]). The CLI's `run` and `report` and Python's `drivecycle.run` call
//! this crate; it writes no file itself, so each caller keeps its own rules for putting files
//! in place (with the `output` feature, `ingest_job::Files` puts the ingest job's files in
//! place by drivecycle-output's rules, for a front end that takes those).
//!
//! ```no_run
//! use drivecycle_pipeline::{Job, Quiet, RunOptions};
//! # fn main() -> anyhow::Result<()> {
//! let job = Job::new(&["data/kathmandu-demo.ulg".into()], None, RunOptions::default())?;
//! let mut files = Vec::new();
//! let done = drivecycle_pipeline::run(&job, &mut Quiet, &mut |f| {
//!     files.push(f.path.clone());
//!     Ok(())
//! })?;
//! println!("{:.1} Wh/km; files {files:?}", done.results.summary.wh_per_km);
//! # Ok(())
//! # }
//! ```
#![forbid(unsafe_code)]

pub mod checks;
pub mod commands;
pub mod encode;
pub mod energy;
pub mod files;
pub mod folder;
pub mod ingest_job;
pub mod mcap;
pub mod parquet;
pub mod report;
pub mod results;
pub mod stages;
pub mod text;
pub mod ulog_table;

use std::path::{Path, PathBuf};

use anyhow::Context;
use drivecycle_cycle::{BuildOptions, Cycle, Method};
use drivecycle_ingest::{CleanOptions, PrivacyOptions};
use drivecycle_sim::Vehicle;

pub use results::RunResults;
pub use stages::{Built, Ingested, Population, Simulation};

/// The bundled single-log demo, relative to the repository root.
pub const DEMO_LOG: &str = "data/kathmandu-demo.ulg";

/// The bundled demo fleet that a run with no logs reads, relative to the repository root:
/// ten SYNTHETIC drives as ULog, GPX and CSV (`data/README.md`).
pub const DEMO_FLEET: &str = "data/demo-fleet";

/// The study's cycle that a demo run sets beside the built one (its Appendix B).
pub const DEMO_COMPARE_CYCLE: &str = "kathmandu";

/// The settings of a run. New settings get a default here, so callers that do not know them
/// keep working. With the `clap` feature they are `drivecycle run`'s flags (all but the
/// privacy settings, which the caller sets).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct RunOptions {
    /// Candidate cycles to assess.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = RunOptions::default().candidates))]
    pub candidates: usize,
    /// Seed of the candidate search (same seed, same cycle).
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = RunOptions::default().seed))]
    pub seed: u64,
    /// Target cycle duration, s; default: the population's mean trace duration, kept within
    /// 1200–1800 s and within the usable micro-trips' total.
    #[cfg_attr(feature = "clap", arg(long = "duration", value_name = "SECONDS"))]
    pub duration_s: Option<f64>,
    /// Keep traces that look like walking or cycling in the population (set aside by default).
    #[cfg_attr(feature = "clap", arg(long))]
    pub keep_non_driving: bool,
    /// Resampling step of the traces, s.
    #[cfg_attr(feature = "clap", arg(long = "step", value_name = "SECONDS",
        default_value_t = RunOptions::default().step_s))]
    pub step_s: f64,
    /// Scrub every trace's ends and positions before anything else sees it
    /// (`drivecycle_ingest::apply_privacy`); `None` keeps the traces as cleaned.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub privacy: Option<PrivacyOptions>,
    /// Another cycle to set beside the built one, HWFET and WLTC class 2 (a bundled cycle's
    /// name or a time–speed CSV), in the per-gear analysis, the sweeps and the per-cycle
    /// figures; repeatable.
    #[cfg_attr(
        feature = "clap",
        arg(long = "compare-cycle", value_name = "NAME_OR_CSV")
    )]
    pub compare_cycles: Vec<String>,
    /// Weight of the vehicle's Wh/km deviation in the candidates' score (0: reported only).
    #[cfg_attr(feature = "clap", arg(long, value_name = "W",
        default_value_t = RunOptions::default().energy_weight))]
    pub energy_weight: f64,
    /// Also build on the rest after holding out this share of the traces and assess that
    /// cycle on the held-out ones, %.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PCT"))]
    pub holdout_pct: Option<f64>,
    /// Search with this many seeds and report the score's spread (the cycle stays --seed's;
    /// below 2: no spread).
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = RunOptions::default().seeds))]
    pub seeds: usize,
    /// How candidate cycles are made, as for `build --method` (with its defaults for the
    /// method's own settings).
    #[cfg_attr(feature = "clap", arg(long, value_enum,
        default_value_t = RunOptions::default().method))]
    pub method: Method,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            candidates: 20_000,
            seed: 1,
            duration_s: None,
            keep_non_driving: false,
            step_s: 1.0,
            privacy: None,
            compare_cycles: Vec::new(),
            energy_weight: 0.0,
            holdout_pct: None,
            seeds: 1,
            method: Method::Random,
        }
    }
}

impl RunOptions {
    /// The candidate search's settings: what every part of a split search must share.
    pub fn build_options(&self) -> BuildOptions {
        BuildOptions {
            candidates: self.candidates,
            seed: self.seed,
            duration_s: self.duration_s,
            method: self.method,
            ..BuildOptions::default()
        }
    }
}

impl RunOptions {
    /// Checks the settings that have a range, in the order [`Job::new`] checks them; the
    /// error says which setting, so that each front end can name it as its user knows it.
    pub fn check(&self) -> Result<(), OptionError> {
        let bad = |option, problem: String| Err(OptionError { option, problem });
        if self.candidates == 0 {
            return bad(RunOption::Candidates, "must be at least 1".into());
        }
        let step = self.step_s;
        if !(step.is_finite() && step > 0.0) {
            return bad(
                RunOption::Step,
                format!("must be a positive number of seconds, not {step}"),
            );
        }
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0) {
                return bad(
                    RunOption::Duration,
                    format!("must be a positive number of seconds, not {d}"),
                );
            }
        }
        let w = self.energy_weight;
        if !(w.is_finite() && w >= 0.0) {
            return bad(
                RunOption::EnergyWeight,
                format!("must be a finite number ≥ 0, not {w}"),
            );
        }
        if let Some(p) = self.holdout_pct {
            if !(p.is_finite() && p > 0.0 && p < 100.0) {
                return bad(
                    RunOption::HoldoutPct,
                    format!("must be between 0 and 100 %, not {p}"),
                );
            }
        }
        Ok(())
    }
}

/// A setting of [`RunOptions`] that [`RunOptions::check`] can refuse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunOption {
    Candidates,
    Step,
    Duration,
    EnergyWeight,
    HoldoutPct,
}

impl RunOption {
    /// The field of [`RunOptions`] (also the keyword of Python's `run`).
    pub fn field(self) -> &'static str {
        match self {
            RunOption::Candidates => "candidates",
            RunOption::Step => "step_s",
            RunOption::Duration => "duration_s",
            RunOption::EnergyWeight => "energy_weight",
            RunOption::HoldoutPct => "holdout_pct",
        }
    }
}

/// A setting out of its range: which one and what is wrong. Displayed with the field's name
/// (`step_s must be a positive number of seconds, not 0`); the CLI puts its flag there.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionError {
    pub option: RunOption,
    /// What follows the name: `must be at least 1`.
    pub problem: String,
}

impl std::fmt::Display for OptionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.option.field(), self.problem)
    }
}

impl std::error::Error for OptionError {}

/// A run, checked and ready: its input files, vehicle and settings.
#[derive(Debug, Clone)]
pub struct Job {
    /// The input files (folders expanded).
    pub inputs: Vec<PathBuf>,
    /// Whether the inputs are the bundled demo fleet.
    pub demo: bool,
    /// The vehicle simulated.
    pub vehicle: Vehicle,
    /// The vehicle file it came from (`None`: the study's default).
    pub vehicle_path: Option<PathBuf>,
    pub options: RunOptions,
    /// The cleaner's settings (the step from `options`).
    pub clean: CleanOptions,
}

impl Job {
    /// Checks every setting and input before anything is read in earnest: `logs` (files or
    /// folders; none: the bundled demo fleet, with the study's Kathmandu cycle set beside the
    /// built one), the vehicle file, the options.
    pub fn new(
        logs: &[PathBuf],
        vehicle: Option<&Path>,
        options: RunOptions,
    ) -> anyhow::Result<Job> {
        Self::checked(logs, vehicle, options, true)
    }

    /// [`Job::new`] on inputs that an [`Engine`] reads itself (URIs of files in object storage,
    /// read by Spark): each named as given, neither expanded as a folder nor opened here.
    pub fn listed(
        inputs: &[PathBuf],
        vehicle: Option<&Path>,
        options: RunOptions,
    ) -> anyhow::Result<Job> {
        if inputs.is_empty() {
            anyhow::bail!("no input files");
        }
        Self::checked(inputs, vehicle, options, false)
    }

    fn checked(
        logs: &[PathBuf],
        vehicle: Option<&Path>,
        mut options: RunOptions,
        local: bool,
    ) -> anyhow::Result<Job> {
        options.check()?;
        let vehicle_file = Vehicle::from_path_or_study(vehicle)?;
        let demo = logs.is_empty();
        let inputs: Vec<PathBuf> = if demo {
            let fleet = demo_path().with_context(|| {
                format!(
                    "the bundled demo fleet {DEMO_FLEET} is missing; run from the repository \
                     root or name logs to run on"
                )
            })?;
            if !options
                .compare_cycles
                .iter()
                .any(|c| c == DEMO_COMPARE_CYCLE)
            {
                options.compare_cycles.push(DEMO_COMPARE_CYCLE.into());
            }
            drivecycle_ingest::expand_inputs(&[fleet])?
        } else if local {
            drivecycle_ingest::expand_inputs(logs)?
        } else {
            logs.to_vec()
        };
        if inputs.is_empty() {
            anyhow::bail!("no input files in {logs:?}");
        }
        if local {
            for p in &inputs {
                std::fs::File::open(p).with_context(|| format!("reading {}", p.display()))?;
            }
        }
        for c in &options.compare_cycles {
            Cycle::load(c).with_context(|| format!("compare cycle {c}"))?;
        }
        let clean = CleanOptions {
            step_s: Some(options.step_s),
            ..CleanOptions::default()
        };
        clean.validate()?;
        if let Some(p) = &options.privacy {
            p.validate()?;
        }
        Ok(Job {
            inputs,
            demo,
            vehicle: vehicle_file,
            vehicle_path: vehicle.map(Path::to_path_buf),
            options,
            clean,
        })
    }

    /// The candidate search's settings, with the vehicle's energy per km as a term.
    pub fn build_options(&self) -> BuildOptions {
        BuildOptions {
            external: Some(energy::energy_term(
                &self.vehicle,
                self.options.energy_weight,
            )),
            ..self.options.build_options()
        }
    }

    /// What to validate the built cycle by.
    pub fn validation(&self) -> drivecycle_cycle::validate::ValidationOptions {
        drivecycle_cycle::validate::ValidationOptions {
            holdout_pct: self.options.holdout_pct,
            seeds: self.options.seeds,
        }
    }
}

/// The bundled demo fleet's folder: in the working directory's `data/`, or in this checkout's.
pub fn demo_path() -> Option<PathBuf> {
    [
        PathBuf::from(DEMO_FLEET),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(DEMO_FLEET),
    ]
    .into_iter()
    .find(|p| p.is_dir())
}

/// Told what a run is doing, for a person watching. Every method does nothing by default.
pub trait Progress {
    /// A stage begins.
    fn start(&mut self, _what: &str) {}
    /// What the current stage is doing now.
    fn say(&mut self, _what: &str) {}
    /// The stage ended, with a one-line record of it.
    fn done(&mut self, _summary: &str) {}
    /// A line a person should read (`traces: …`, `note: …`, `warning: …`).
    fn note(&mut self, _line: &str) {}
    /// The current stage does `total` things and adds to the counter returned as each is
    /// done (from any thread); a front end may watch it until [`Progress::done`].
    fn counter(&mut self, _total: u64) -> std::sync::Arc<std::sync::atomic::AtomicUsize> {
        std::sync::Arc::default()
    }
}

/// Progress that nobody watches.
pub struct Quiet;

impl Progress for Quiet {}

/// What a run computed: its results (the run folder, report not yet drawn) and the stages'
/// own outputs for a caller that wants more than the files.
#[derive(Debug, Clone)]
pub struct Done {
    pub results: RunResults,
    pub ingested: Ingested,
    pub population: Population,
    pub built: Built,
    pub simulation: Simulation,
}

/// Where a run's files go as each stage makes them (see [`run`]).
pub type Sink<'a> = dyn FnMut(&folder::OutFile) -> anyhow::Result<()> + 'a;

/// Where a run's two heavy stages run: reading and cleaning the logs, and the candidate search
/// with its build. The defaults are this machine's ([`Local`]); a cluster front end (Python's
/// `drivecycle.spark`) reads the files and searches the candidate ranges on its workers and
/// hands the results in here, so the rest of the job, its files and report are `run`'s own.
pub trait Engine {
    /// The inputs read and cleaned ([`stages::ingest`]).
    fn ingest(&mut self, job: &Job) -> anyhow::Result<Ingested> {
        stages::ingest_private(&job.inputs, &job.clean, job.options.privacy.as_ref())
    }

    /// The population's cycle built ([`stages::build_counted`]), adding to `done` the
    /// candidates assessed as the search goes.
    fn build(
        &mut self,
        population: &Population,
        opts: &BuildOptions,
        done: &std::sync::atomic::AtomicUsize,
    ) -> anyhow::Result<Built> {
        stages::build_counted(population, opts, done)
    }
}

/// Every stage on this machine.
pub struct Local;

impl Engine for Local {}

/// Runs every stage of `job` in order. Each file of the run folder is given to `sink` as soon
/// as its stage has made it: the traces and `ingest.json` before the candidate search starts,
/// the other results and `run.json` (without its manifest) at the end. The report is not
/// drawn: see [`report::render`].
pub fn run(job: &Job, p: &mut dyn Progress, sink: &mut Sink<'_>) -> anyhow::Result<Done> {
    run_with(job, &mut Local, p, sink)
}

/// [`run`] with ingest and build done by `engine`.
pub fn run_with(
    job: &Job,
    engine: &mut dyn Engine,
    p: &mut dyn Progress,
    sink: &mut Sink<'_>,
) -> anyhow::Result<Done> {
    p.start("reading and cleaning the logs");
    let ingested = engine.ingest(job)?;
    for f in folder::ingest_files(&ingested.summary, &ingested.traces)? {
        sink(&f)?;
    }
    if let Some(line) = stages::ingest_line(&ingested.summary) {
        p.note(&line);
    }
    if let Some(line) = stages::privacy_line(&ingested.summary) {
        p.note(&line);
    }
    let population = stages::population(&ingested, job.options.keep_non_driving)?;
    for s in &population.set_aside {
        p.note(&format!("note: set aside {s}"));
    }
    if !population.set_aside.is_empty() {
        p.note(&format!(
            "note: {} trace(s) set aside as not road driving (--keep-non-driving keeps them)",
            population.set_aside.len()
        ));
    }
    let failed = ingested.failed().count();
    p.done(&format!(
        "ingest: {} file(s), {} trace(s), {:.0} s{}",
        job.inputs.len(),
        population.members.len(),
        population.duration_s(),
        if failed == 0 {
            String::new()
        } else {
            format!(", {failed} failed")
        }
    ));

    p.start(&format!(
        "assessing {} candidate cycles",
        job.options.candidates
    ));
    let counter = p.counter(job.options.candidates as u64);
    let mut built = engine.build(&population, &job.build_options(), &counter)?;
    let v = job.validation();
    if v.holdout_pct.is_some() || v.seeds >= 2 {
        p.say("validating: hold-out and seeds");
        built.summary.validation = Some(
            drivecycle_cycle::validate::validate(
                &population.members,
                &job.build_options(),
                &built.result,
                &v,
            )
            .context("validating the cycle")?,
        );
    }
    for w in &built.result.warnings {
        p.note(&format!("warning: {}", w.message));
    }
    let stats = stages::assess(&built.result);
    p.done(&format!(
        "cycle: {:.0} s, {:.2} km, deviation {:.2} % ({} candidates)",
        built.cycle.duration_s(),
        built.cycle.distance_m() / 1000.0,
        built.result.assessment.score,
        built.result.candidates_generated
    ));

    p.start("quasi-static analysis per gear");
    let mut cycles = stages::with_reference_cycles(&built.cycle)?;
    for name in &job.options.compare_cycles {
        let mut c = Cycle::load(name).with_context(|| format!("compare cycle {name}"))?;
        // A file is named by its absolute path, so the report can read it again.
        if drivecycle_cycle::bundled(name).is_none() {
            c.name = std::fs::canonicalize(name)
                .map_or_else(|_| name.clone(), |p| p.display().to_string());
        }
        if !cycles.iter().any(|x| x.name == c.name) {
            cycles.push(c);
        }
    }
    let analysis = stages::analyze(&job.vehicle, &cycles);
    p.done(&format!(
        "analysis: {} cycles, recommended gear {}",
        cycles.len(),
        analysis
            .recommendation
            .gear
            .map_or_else(|| "none".to_string(), |g| g.to_string())
    ));

    p.start("forward simulation");
    let simulation = stages::simulate(&job.vehicle, &built.cycle, &mut |what| p.say(what))?;
    p.say("sweeps of mass and rolling coefficient");
    let sweeps = stages::sweep(&job.vehicle, &cycles)?;
    let s = &simulation.main.summary;
    p.done(&format!(
        "simulation: {:.1} Wh/km, SoC {:.1} → {:.2} %, {} + {} + {} runs",
        s.wh_per_km,
        s.soc_start_pct,
        s.soc_final_pct,
        1 + stages::REGEN_SHARES.len(),
        job.vehicle.gearbox.ratios.len(),
        sweeps.sweeps.iter().map(|x| x.rows.len()).sum::<usize>()
    ));

    let results = RunResults {
        info: run_info(job, &ingested, &built),
        traces: ingested.traces.clone(),
        ingest: ingested.summary.clone(),
        cycle: built.cycle.to_trace(),
        build: built.summary.clone(),
        stats,
        vehicle: job.vehicle.clone(),
        analysis,
        summary: simulation.main.summary.clone(),
        steps: simulation.main.steps.clone(),
        regen: simulation.regen.clone(),
        regen_series: simulation.regen_series.clone(),
        gear_series: simulation.gear_series.clone(),
        sweeps,
    };
    for f in folder::result_files(&results)? {
        sink(&f)?;
    }
    sink(&folder::json(files::RUN_JSON, &results.info)?)?;
    Ok(Done {
        results,
        ingested,
        population,
        built,
        simulation,
    })
}

/// `run.json` before its manifest is known: what was run, and every file the run writes, in
/// the order they are made.
fn run_info(job: &Job, ingested: &Ingested, built: &Built) -> results::RunInfo {
    let traces = ingested
        .summary
        .inputs
        .iter()
        .flat_map(|i| &i.traces)
        .map(|t| t.csv.clone());
    let data = [
        files::INGEST_JSON,
        files::CYCLE_CSV,
        files::BUILD_JSON,
        files::STATS_JSON,
        files::VEHICLE_TOML,
        files::ANALYSIS_JSON,
        files::SIM_SUMMARY_JSON,
        files::SIM_STEPS_CSV,
        files::REGEN_JSON,
        files::SIM_REGEN_CSV,
        files::SIM_GEARS_CSV,
        files::SWEEP_JSON,
    ];
    let charts = format!("{}/", files::CHARTS_DIR);
    results::RunInfo {
        tool: format!("drivecycle {}", env!("CARGO_PKG_VERSION")),
        inputs: job.inputs.iter().map(|p| p.display().to_string()).collect(),
        demo: job.demo,
        vehicle: job.vehicle.name.clone(),
        seed: job.options.seed,
        candidates: built.result.candidates_generated,
        files: std::iter::once(files::RUN_JSON.to_string())
            .chain(traces)
            .chain(data.iter().map(|s| s.to_string()))
            .chain([
                charts,
                files::RUN_MCAP.to_string(),
                files::REPORT_HTML.to_string(),
            ])
            .collect(),
        manifest: None,
    }
}

/// A cycle from the run's `cycle.csv` trace, for callers that want to simulate it again.
pub fn cycle_of(r: &RunResults) -> anyhow::Result<Cycle> {
    let mut c = Cycle::from_trace(&r.cycle)?;
    c.name = "built cycle".into();
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::{OptionError, RunOption, RunOptions};

    fn refused(o: RunOptions) -> OptionError {
        o.check().expect_err("refused")
    }

    /// Each refusal names its setting; the text is the one `Job::new` has always given.
    #[test]
    fn check_names_the_setting_it_refuses() {
        assert_eq!(RunOptions::default().check(), Ok(()));
        let e = refused(RunOptions {
            step_s: 0.0,
            ..RunOptions::default()
        });
        assert_eq!(e.option, RunOption::Step);
        assert_eq!(
            e.to_string(),
            "step_s must be a positive number of seconds, not 0"
        );
        let e = refused(RunOptions {
            candidates: 0,
            ..RunOptions::default()
        });
        assert_eq!(e.to_string(), "candidates must be at least 1");
        let e = refused(RunOptions {
            duration_s: Some(f64::NAN),
            ..RunOptions::default()
        });
        assert_eq!(
            (e.option, e.problem.as_str()),
            (
                RunOption::Duration,
                "must be a positive number of seconds, not NaN"
            )
        );
        let e = refused(RunOptions {
            holdout_pct: Some(100.0),
            ..RunOptions::default()
        });
        assert_eq!(
            e.to_string(),
            "holdout_pct must be between 0 and 100 %, not 100"
        );
        // The first bad setting in Job::new's order.
        let e = refused(RunOptions {
            candidates: 0,
            energy_weight: -1.0,
            ..RunOptions::default()
        });
        assert_eq!(e.option, RunOption::Candidates);
    }

    /// `Job::new` gives the typed error, so a caller can tell which setting it was.
    #[test]
    fn job_new_refuses_with_the_typed_error() {
        let o = RunOptions {
            energy_weight: f64::INFINITY,
            ..RunOptions::default()
        };
        let e = super::Job::new(&["x.ulg".into()], None, o).expect_err("refused");
        let typed = e.downcast_ref::<OptionError>().expect("OptionError");
        assert_eq!(typed.option, RunOption::EnergyWeight);
        assert_eq!(
            e.to_string(),
            "energy_weight must be a finite number ≥ 0, not inf"
        );
    }
}
