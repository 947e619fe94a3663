//! `drivecycle report DIR`: charts and `report.html` from the results `drivecycle run` saved.
//!
//! The results are read back as the pipeline's typed results and the report is composed by
//! `drivecycle_pipeline::report`, the same code `run` draws with, so re-rendering gives
//! identical files.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use drivecycle_pipeline::{files, folder, text};

use crate::output::write_bytes;

#[derive(Subcommand)]
pub enum Commands {
    /// Re-render the charts and report.html from the results `drivecycle run` saved in DIR.
    Report(ReportArgs),
}

#[derive(Args)]
pub struct ReportArgs {
    /// The results directory (`drivecycle run -o DIR`).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Write only SVG charts, no PNG copies.
    #[arg(long)]
    no_png: bool,
    /// Print what was written as JSON instead of a line of text.
    #[arg(long)]
    json: bool,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Report(a) = self;
        let _lock = if a.dir.is_dir() {
            Some(crate::output::DirLock::take(&a.dir)?)
        } else {
            None
        };
        // The results are checked against the manifest after they are read (so a damaged file
        // is named with its line) and before anything is written.
        let results = folder::read(&a.dir)?;
        let run = folder::check_manifest(&a.dir)?;
        let r = drivecycle_pipeline::report::render(
            &results,
            !a.no_png,
            &mut drivecycle_pipeline::Quiet,
        )?;
        for f in &r.files {
            write_bytes(&a.dir.join(&f.path), &f.bytes)?;
        }
        // Charts the earlier rendering drew and this one did not are listed, so ours to remove.
        let (run, stale) = folder::rerendered(run, &r.files);
        for rel in stale {
            let p = a.dir.join(rel);
            if std::fs::symlink_metadata(&p).is_ok() {
                std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
            }
        }
        crate::output::write_json(&a.dir.join(files::RUN_JSON), &run)?;
        if a.json {
            return crate::output::print_json(&text::report_json(&a.dir, &r));
        }
        crate::term::print(&text::report(&a.dir, &r))?;
        Ok(())
    }
}
