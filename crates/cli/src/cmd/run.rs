//! `drivecycle run [LOG…] -o DIR`: the whole job in one command — ingest the logs, build the
//! population's representative cycle, compare it with the population, simulate the vehicle on
//! it, and write every result and the report into DIR. The job is `drivecycle_pipeline::run`;
//! this command checks the arguments and the folder, writes the files and prints.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use drivecycle_pipeline::folder::{self, OutFile};
use drivecycle_pipeline::{checks, text, Job, OptionError, Progress, RunOption, RunOptions};
use indicatif::ProgressBar;

use crate::output::write_bytes;

#[derive(Subcommand)]
pub enum Commands {
    /// Run the whole job: logs → clean traces → built cycle → statistics → simulation → report.
    ///
    /// With no LOG it runs on the bundled demo fleet (data/demo-fleet: ten synthetic drives) and
    /// sets the study's Kathmandu cycle beside the built one. Writes every result and
    /// report.html into the output directory.
    Run(RunArgs),
}

#[derive(Args)]
pub struct RunArgs {
    /// Logs or folders of logs: ULog, MCAP, GPX, NMEA, GPS CSV, or a time–speed CSV
    /// (`time_s,speed_kmh`) used as it is. None: the bundled demo fleet.
    #[arg(value_name = "LOG")]
    logs: Vec<PathBuf>,
    /// Output directory.
    #[arg(short, long, default_value = "out", value_name = "DIR")]
    output: PathBuf,
    /// Vehicle file (TOML); default: the built-in Nissan Frontier EV of the study.
    #[arg(long, value_name = "FILE")]
    vehicle: Option<PathBuf>,
    #[command(flatten)]
    options: RunOptions,
    /// Write only SVG charts, no PNG copies.
    #[arg(long)]
    no_png: bool,
    #[command(flatten)]
    privacy: drivecycle_ingest::PrivacySettings,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

impl RunArgs {
    /// The job's settings with the privacy flags read (`Job::new` checks the rest).
    fn options(&self) -> anyhow::Result<RunOptions> {
        Ok(RunOptions {
            privacy: self.privacy.options()?,
            ..self.options.clone()
        })
    }
}

/// The library's refusal with the flag in place of the field (`--step must be …`): a user of
/// the command line knows the flags, not the library's fields.
fn flag_error(e: OptionError) -> anyhow::Error {
    let flag = match e.option {
        RunOption::Candidates => "--candidates",
        RunOption::Step => "--step",
        RunOption::Duration => "--duration",
        RunOption::EnergyWeight => "--energy-weight",
        RunOption::HoldoutPct => "--holdout-pct",
    };
    anyhow::anyhow!("{flag} {}", e.problem)
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Run(a) = self;
        run(a)
    }
}

/// A stage's spinner (or bar, once it says how much it has to do) on stderr.
struct Stage {
    bar: ProgressBar,
    started: Instant,
    /// The count the stage adds to, watched by a thread that moves the bar.
    watch: Option<(Arc<AtomicUsize>, std::thread::JoinHandle<()>)>,
}

/// The pipeline's progress as spinners and bars, one per stage (drawn only on a terminal,
/// never with --quiet), and its notes as stderr lines.
#[derive(Default)]
struct Spinners {
    stage: Option<Stage>,
}

impl Spinners {
    fn stop_watch(s: &mut Stage) {
        if let Some((count, handle)) = s.watch.take() {
            s.bar.set_position(count.load(Ordering::Relaxed) as u64);
            s.bar.finish();
            let _ = handle.join();
        }
    }
}

impl Progress for Spinners {
    fn start(&mut self, what: &str) {
        if let Some(mut s) = self.stage.take() {
            Self::stop_watch(&mut s);
            s.bar.finish_and_clear();
        }
        self.stage = Some(Stage {
            bar: crate::term::spinner(what),
            started: Instant::now(),
            watch: None,
        });
    }

    fn say(&mut self, what: &str) {
        if let Some(s) = &self.stage {
            s.bar.set_message(what.to_string());
        }
    }

    /// Turns the stage's spinner into a bar of `total` with count, percentage and time left.
    fn counter(&mut self, total: u64) -> Arc<AtomicUsize> {
        let count = Arc::new(AtomicUsize::new(0));
        let Some(s) = &mut self.stage else {
            return count;
        };
        Self::stop_watch(s);
        let what = s.bar.message();
        s.bar.finish_and_clear();
        s.bar = crate::term::bar(total, &what);
        let (bar, seen) = (s.bar.clone(), Arc::clone(&count));
        let handle = std::thread::spawn(move || {
            while !bar.is_finished() {
                bar.set_position(seen.load(Ordering::Relaxed) as u64);
                std::thread::sleep(Duration::from_millis(100));
            }
        });
        s.watch = Some((Arc::clone(&count), handle));
        count
    }

    /// Clears the spinner and leaves a one-line record of the stage on a terminal (always
    /// with --verbose, never with --quiet).
    fn done(&mut self, summary: &str) {
        if let Some(mut s) = self.stage.take() {
            Self::stop_watch(&mut s);
            s.bar.finish_and_clear();
            let line = format!(
                "  {:<62} {:>6.2} s",
                summary,
                s.started.elapsed().as_secs_f64()
            );
            if crate::term::draws() {
                crate::term::note(&line);
            } else {
                crate::term::detail(&line);
            }
        }
    }

    /// A line above the stage's bar or spinner, which is redrawn below it.
    fn note(&mut self, line: &str) {
        match &self.stage {
            Some(s) => s.bar.suspend(|| crate::term::note(line)),
            None => crate::term::note(line),
        }
    }
}

fn run(a: RunArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // Every input is checked before anything is written.
    // The job checks its settings first; a refused one is named by its flag.
    let job = Job::new(&a.logs, a.vehicle.as_deref(), a.options()?)
        .map_err(|e| e.downcast::<OptionError>().map_or_else(|e| e, flag_error))?;
    let dest = checks::results_dir(&a.output)?;
    let previous = folder::previous_run(&dest)?;
    checks::check_folder(&job, &a.output, &dest, &previous)?;
    let _lock = crate::output::DirLock::take(&dest)?;
    // Everything is written here and swapped into DIR at the end, so DIR holds the previous
    // run until this one is complete.
    let staging = crate::output::Staging::beside(&dest)?;
    let out = staging.path();
    let mut progress = Spinners::default();
    let mut data: Vec<OutFile> = Vec::new();
    let done = drivecycle_pipeline::run(&job, &mut progress, &mut |f| {
        write_bytes(&out.join(&f.path), &f.bytes)?;
        data.push(f.clone());
        Ok(())
    })?;
    progress.start("charts and report");
    let finished = drivecycle_pipeline::report::finish(
        out,
        &done.results.info,
        &data,
        !a.no_png,
        &mut progress,
    )?;
    for f in &finished.files {
        write_bytes(&out.join(&f.path), &f.bytes)?;
    }
    let (info, charts) = (finished.info, finished.charts.len());
    // The user's own files (anything the previous run did not write) are kept.
    staging.swap_into(&dest, &|rel: &Path| !previous.contains(rel))?;
    progress.done(&format!("report: {charts} charts"));
    if a.json {
        let seconds = t0.elapsed().as_secs_f64();
        let json = text::run_json(&a.output, &done, &info, charts, seconds);
        return crate::output::print_json(&json);
    }
    let seconds = t0.elapsed().as_secs_f64();
    crate::term::print(&text::run(&a.output, &done, &info, charts, seconds))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use drivecycle_pipeline::RunOptions;

    /// The flags' defaults are the library's (`RunOptions::default()`).
    #[test]
    fn unset_flags_are_the_library_defaults() {
        let super::Commands::Run(a) = super::super::parse(&["drivecycle", "run"]);
        assert_eq!(a.options, RunOptions::default());
    }
}
