//! `drivecycle ingest`: GPS logs of any format to clean time–speed traces.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, Subcommand};
use drivecycle_ingest::{CleanOptions, CsvSettings, ReadOptions, ResampleSettings};
use drivecycle_pipeline::ingest_job::{Files, IngestJob, IngestOptions, Summary, TraceFormat};

use crate::output::is_stdout;

#[derive(Subcommand)]
pub enum Commands {
    /// Read GPS logs (ULog, MCAP, GPX, NMEA, CSV; detected) and write clean time–speed traces
    /// with a JSON report of what was dropped and filled.
    Ingest(IngestArgs),
}

#[derive(Args)]
pub struct IngestArgs {
    /// Input files or folders (a folder: its .ulg .mcap .gpx .nmea .csv .txt .log files).
    #[arg(required = true, value_name = "FILE")]
    inputs: Vec<PathBuf>,
    /// Output: a file (`trace.csv`) for one input, else a folder.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Report file for a single trace (default: `<OUT stem>.report.json` beside it).
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Output format (default: parquet when OUT ends in `.parquet`, else csv).
    #[arg(long, value_enum)]
    format: Option<TraceFormat>,
    #[command(flatten)]
    resample: ResampleSettings,
    #[command(flatten)]
    clean: CleanOptions,
    #[command(flatten)]
    read: ReadOptions,
    #[command(flatten)]
    csv: CsvSettings,
    /// Also write each segment as a trace of its own starting at 0 s (`<name>.seg<N>.csv`), for
    /// tools that read a trace as one continuous drive.
    #[arg(long)]
    split_segments: bool,
    #[command(flatten)]
    privacy: drivecycle_ingest::PrivacySettings,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Ingest(a) = self;
        a.run()
    }
}

impl IngestArgs {
    fn options(&self) -> anyhow::Result<(ReadOptions, CleanOptions)> {
        let read = ReadOptions {
            csv: self.csv.options()?,
            ..self.read.clone()
        };
        let clean = CleanOptions {
            step_s: self.resample.step_s(),
            ..self.clean.clone()
        };
        clean.validate()?;
        Ok((read, clean))
    }

    fn run(self) -> anyhow::Result<()> {
        let (read, clean) = self.options()?;
        let privacy = self.privacy.options()?;
        let mut files = Files;
        let job = IngestJob::new(
            IngestOptions {
                inputs: self.inputs.clone(),
                output: self.output.clone(),
                report: self.report.clone(),
                format: TraceFormat::for_output(self.format, &self.output),
                read,
                clean,
                privacy,
                split_segments: self.split_segments,
            },
            &files,
        )?;
        crate::output::guard(
            job.files.iter().map(PathBuf::as_path),
            job.known_outputs.iter().map(PathBuf::as_path),
        )?;
        let read = crate::term::counted(job.files.len() as u64, "ingest", |done| {
            job.read(&files, done)
        });
        let done = job.write(read, &mut files)?;
        if let Some(r) = &done.reports {
            crate::output::write_bytes(&r.path, &r.bytes)?;
        }
        self.finish(&done.summary, job.file_mode)
    }

    /// Prints the summary and turns what failed into the command's outcome: some traces
    /// written and some not is a partial failure (exit 3), none written a failure.
    fn finish(&self, summary: &Summary, file_mode: bool) -> anyhow::Result<()> {
        // With the trace on stdout, the summary goes to stderr so as not to mix with it.
        let on_stdout = file_mode && is_stdout(&self.output);
        let text = if self.json {
            format!("{}\n", serde_json::to_string_pretty(summary)?)
        } else {
            drivecycle_pipeline::text::ingest(summary)
        };
        crate::term::print_beside(&text, on_stdout)?;
        let Some(failed) = summary.failure() else {
            return Ok(());
        };
        if summary.written.is_empty() {
            bail!(failed)
        }
        Err(crate::exit::Partial(failed).into())
    }
}

#[cfg(test)]
mod tests {
    use drivecycle_ingest::{CleanOptions, ReadOptions};

    /// The flags' defaults are the library's (written once, as `CleanOptions::default()`; the
    /// km/h flag's default, 252, is its 70 m/s).
    #[test]
    fn unset_flags_are_the_library_defaults() {
        let super::Commands::Ingest(a) = super::super::parse(&["d", "ingest", "i", "-o", "o"]);
        assert_eq!(a.clean, CleanOptions::default());
        assert_eq!(a.read, ReadOptions::default());
        assert_eq!(a.resample.step_s(), CleanOptions::default().step_s);
        let super::Commands::Ingest(a) =
            super::super::parse(&["d", "ingest", "i", "-o", "o", "--max-speed-kmh", "90"]);
        assert!((a.clean.max_speed_mps - 25.0).abs() < 1e-12);
    }
}
