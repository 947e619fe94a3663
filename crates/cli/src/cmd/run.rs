//! `drivecycle run [LOG…] -o DIR`: the whole job in one command — ingest the logs, build the
//! population's representative cycle, compare it with the population, simulate the vehicle on
//! it, and write every result and the report into DIR. The job is `drivecycle_pipeline::run`;
//! this command checks the arguments and the folder, writes the files and prints.

use std::collections::BTreeSet;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{Args, Subcommand};
use drivecycle_cycle::KMH_PER_MPS;
use drivecycle_pipeline::folder::{self, OutFile};
use drivecycle_pipeline::results::RunInfo;
use drivecycle_pipeline::{files, Done, Job, Progress, RunOptions};
use indicatif::{ProgressBar, ProgressStyle};

use crate::output::{write_file, write_json};

#[derive(Subcommand)]
pub enum Commands {
    /// Run the whole job: logs → clean traces → built cycle → statistics → simulation → report.
    ///
    /// With no LOG it runs on the bundled demo log (data/kathmandu-demo.ulg). Writes every result
    /// and report.html into the output directory.
    Run(RunArgs),
}

#[derive(Args)]
pub struct RunArgs {
    /// Logs or folders of logs: ULog, MCAP, GPX, NMEA, GPS CSV, or a time–speed CSV
    /// (`time_s,speed_kmh`) used as it is. None: the bundled demo.
    #[arg(value_name = "LOG")]
    logs: Vec<PathBuf>,
    /// Output directory.
    #[arg(short, long, default_value = "out", value_name = "DIR")]
    output: PathBuf,
    /// Vehicle file (TOML); default: the built-in Nissan Frontier EV of the study.
    #[arg(long, value_name = "FILE")]
    vehicle: Option<PathBuf>,
    /// Candidate cycles to assess.
    #[arg(long, default_value_t = 20_000, value_name = "N")]
    candidates: usize,
    /// Seed of the candidate search (same seed, same cycle).
    #[arg(long, default_value_t = 1, value_name = "N")]
    seed: u64,
    /// Target cycle duration, s; default: the population's mean trace duration, kept within
    /// 1200–1800 s and within the usable micro-trips' total.
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Keep traces that look like walking or cycling in the population (set aside by default).
    #[arg(long)]
    keep_non_driving: bool,
    /// Resampling step of the traces, s.
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS")]
    step: f64,
    /// Write only SVG charts, no PNG copies.
    #[arg(long)]
    no_png: bool,
    /// Another cycle to set beside the built one, HWFET and WLTC class 2 (a bundled cycle's
    /// name or a time–speed CSV); repeatable.
    #[arg(long = "compare-cycle", value_name = "NAME_OR_CSV")]
    compare_cycles: Vec<String>,
}

impl RunArgs {
    /// The job's settings, checked here first so that an error names the flag.
    fn options(&self) -> anyhow::Result<RunOptions> {
        if self.candidates == 0 {
            anyhow::bail!("--candidates must be at least 1");
        }
        if !(self.step.is_finite() && self.step > 0.0) {
            anyhow::bail!(
                "--step must be a positive number of seconds, not {}",
                self.step
            );
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                anyhow::bail!("--duration must be a positive number of seconds, not {d}");
            }
        }
        Ok(RunOptions {
            candidates: self.candidates,
            seed: self.seed,
            duration_s: self.duration,
            keep_non_driving: self.keep_non_driving,
            step_s: self.step,
            compare_cycles: self.compare_cycles.clone(),
        })
    }
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Run(a) = self;
        run(a)
    }
}

/// A stage's spinner on stderr; drawn only when stderr is a terminal.
struct Stage {
    bar: ProgressBar,
    started: Instant,
}

/// The pipeline's progress as spinners, one per stage, and its notes as stderr lines.
#[derive(Default)]
struct Spinners {
    stage: Option<Stage>,
}

impl Progress for Spinners {
    fn start(&mut self, what: &str) {
        let bar = if std::io::stderr().is_terminal() {
            ProgressBar::new_spinner()
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} {elapsed:.dim}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(80));
        self.stage = Some(Stage {
            bar,
            started: Instant::now(),
        });
    }

    fn say(&mut self, what: &str) {
        if let Some(s) = &self.stage {
            s.bar.set_message(what.to_string());
        }
    }

    /// Clears the spinner and leaves a one-line record of the stage on a terminal.
    fn done(&mut self, summary: &str) {
        if let Some(s) = self.stage.take() {
            s.bar.finish_and_clear();
            if std::io::stderr().is_terminal() {
                eprintln!(
                    "  {:<62} {:>6.2} s",
                    summary,
                    s.started.elapsed().as_secs_f64()
                );
            }
        }
    }

    fn note(&mut self, line: &str) {
        eprintln!("{line}");
    }
}

/// The results folder `-o` names: a symlink to a folder is followed (the link stays), and a
/// path that is something other than a folder is refused.
fn results_dir(p: &Path) -> anyhow::Result<PathBuf> {
    match std::fs::symlink_metadata(p) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(p.to_path_buf()),
        Err(e) => Err(e).with_context(|| format!("looking at {}", p.display())),
        Ok(m) if m.is_dir() => Ok(p.to_path_buf()),
        Ok(m) if m.file_type().is_symlink() && p.is_dir() => {
            std::fs::canonicalize(p).with_context(|| format!("following the link {}", p.display()))
        }
        Ok(_) => anyhow::bail!(
            "{} exists and is not a folder; `run -o` names a results folder",
            p.display()
        ),
    }
}

/// Refuses a run that would replace an input (a log or the vehicle file that is a file of the
/// previous run in DIR) or a file of the user's (one with the name of a file this run writes),
/// now rather than after the work.
fn check_folder(
    job: &Job,
    shown: &Path,
    dest: &Path,
    previous: &BTreeSet<PathBuf>,
) -> anyhow::Result<()> {
    if let Ok(real_dest) = std::fs::canonicalize(dest) {
        for p in job.inputs.iter().chain(&job.vehicle_path) {
            let real = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            if let Ok(rel) = real.strip_prefix(&real_dest) {
                if previous.contains(rel) {
                    anyhow::bail!(
                        "refusing to run on {}: it is a file of the previous run in {}, which \
                         this run replaces; copy it elsewhere first",
                        p.display(),
                        shown.display()
                    );
                }
            }
        }
    }
    for name in files::FIXED {
        let p = dest.join(name);
        if !previous.contains(Path::new(name)) && std::fs::symlink_metadata(&p).is_ok() {
            anyhow::bail!(
                "{} is not a file of an earlier drivecycle run (no run.json lists it), and this \
                 run writes a file of that name; move it or choose another output folder",
                p.display()
            );
        }
    }
    Ok(())
}

/// Draws the report from the folder as written (so that `drivecycle report` gives the same
/// bytes), then writes run.json with the manifest of `data` and the report. Returns run.json
/// and the number of charts.
fn write_report(
    out: &Path,
    info: &RunInfo,
    data: &[OutFile],
    png: bool,
    p: &mut Spinners,
) -> anyhow::Result<(RunInfo, usize)> {
    let back = folder::read(out)?;
    let rendered = drivecycle_pipeline::report::render(&back, png, &mut |name| {
        p.say(&format!("drawing: {name}"))
    })?;
    for f in &rendered.files {
        write_file(&out.join(&f.path), |w| Ok(w.write_all(&f.bytes)?))?;
    }
    // run.json last: the manifest of every file above, which `report` and the next run trust.
    let info = RunInfo {
        manifest: Some(folder::manifest(data.iter().chain(&rendered.files))),
        ..info.clone()
    };
    write_json(&out.join(files::RUN_JSON), &info)?;
    Ok((info, rendered.charts.len()))
}

fn run(a: RunArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // Every input is checked before anything is written.
    let job = Job::new(&a.logs, a.vehicle.as_deref(), a.options()?)?;
    let dest = results_dir(&a.output)?;
    let previous = folder::previous_run(&dest)?;
    check_folder(&job, &a.output, &dest, &previous)?;
    let _lock = crate::output::DirLock::take(&dest)?;
    // Everything is written here and swapped into DIR at the end, so DIR holds the previous
    // run until this one is complete.
    let staging = crate::output::Staging::beside(&dest)?;
    let out = staging.path();
    let mut progress = Spinners::default();
    let mut data: Vec<OutFile> = Vec::new();
    let done = drivecycle_pipeline::run(&job, &mut progress, &mut |f| {
        write_file(&out.join(&f.path), |w| Ok(w.write_all(&f.bytes)?))?;
        data.push(f.clone());
        Ok(())
    })?;
    progress.start("charts and report");
    let (info, charts) = write_report(out, &done.results.info, &data, !a.no_png, &mut progress)?;
    // The user's own files (anything the previous run did not write) are kept.
    staging.swap_into(&dest, &|rel: &Path| !previous.contains(rel))?;
    progress.done(&format!("report: {charts} charts"));
    print_summary(&a.output, &done, &info, charts, t0)
}

/// What a person reads.
fn print_summary(
    output: &Path,
    done: &Done,
    info: &RunInfo,
    charts: usize,
    t0: Instant,
) -> anyhow::Result<()> {
    let built = &done.built.result;
    let cycle = &done.built.cycle;
    let s = &done.results.summary;
    let gear = done
        .results
        .analysis
        .recommendation
        .gear
        .map_or_else(|| "none".to_string(), |g| g.to_string());
    let range = |x: Option<f64>| x.map_or_else(|| "–".to_string(), |x| format!("{x:.1}"));
    let mut o = std::io::stdout().lock();
    writeln!(
        o,
        "population   {} trace(s), {:.2} km, {:.1} min, {} micro-trips in {} groups",
        done.population.members.len(),
        built.population.distance_m / 1000.0,
        built.population.duration_s / 60.0,
        built.microtrips.len(),
        built.groups.groups.len()
    )?;
    writeln!(
        o,
        "cycle        {:.0} s, {:.3} km, avg {:.1} km/h, weighted deviation {:.2} % (best of {})",
        cycle.duration_s(),
        cycle.distance_m() / 1000.0,
        built.chosen.avg_speed_mps * KMH_PER_MPS,
        built.assessment.score,
        built.candidates_generated
    )?;
    writeln!(
        o,
        "vehicle      {} (gear {}, regen {:.0} %)",
        done.results.vehicle.name,
        s.gear,
        s.regen_share * 100.0
    )?;
    writeln!(
        o,
        "energy       {:.1} Wh/km, {:.3} kWh net, {:.3} kWh regenerated",
        s.wh_per_km, s.energy.battery_net_kwh, s.energy.regen_kwh
    )?;
    writeln!(
        o,
        "battery      SoC {:.1} → {:.2} %, max {:.1} A discharge, {:.1} A regen",
        s.soc_start_pct, s.soc_final_pct, s.max_discharge_current_a, s.max_regen_current_a
    )?;
    writeln!(
        o,
        "motor        max {:.1} N·m, peak {:.1} kW; recommended gear: {gear}",
        s.max_torque_nm, s.peak_motor_power_kw
    )?;
    writeln!(
        o,
        "range        {} km (SoC method), {} km (usable energy)",
        range(s.range_soc_km),
        range(s.range_energy_km)
    )?;
    for w in &built.warnings {
        writeln!(o, "warning      {}", w.message)?;
    }
    for i in done.ingested.failed() {
        writeln!(
            o,
            "failed       {}: {}",
            i.path,
            i.error.as_deref().unwrap_or("")
        )?;
    }
    writeln!(
        o,
        "wrote        {} ({} files, {} charts) in {:.2} s",
        output.join(files::REPORT_HTML).display(),
        info.files.len(),
        charts,
        t0.elapsed().as_secs_f64()
    )?;
    Ok(())
}
