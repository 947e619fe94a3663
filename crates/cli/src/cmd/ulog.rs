//! `drivecycle ulog`: look inside PX4 ULog files, with the output of pyulog's tools
//! (`ulog_info -v`, `ulog_params`, `ulog_messages`, `ulog2csv`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use drivecycle_ingest::{UlogMcapOptions, UlogMcapReport};
use drivecycle_ulog::pyfmt::{self, CsvExportOptions};
use drivecycle_ulog::text::{self, ParamsOptions};
use drivecycle_ulog::{ReadOptions, TopicFilter, Ulog};

#[derive(Subcommand)]
pub enum Commands {
    /// Read PX4 ULog files: info, parameters, logged messages, CSV export (as pyulog does).
    Ulog {
        /// Print JSON instead of pyulog's text (info, params, messages) or of the list of
        /// files written (csv, table, mcap).
        #[arg(long, global = true)]
        json: bool,
        #[command(subcommand)]
        cmd: UlogCmd,
    },
}

#[derive(Subcommand)]
pub enum UlogCmd {
    /// Header facts, info messages, dropouts and every topic with its sample count
    /// (pyulog's `ulog_info -v`), plus what was lost to damage.
    Info(InfoArgs),
    /// Parameters as `name,value` lines (pyulog's `ulog_params`).
    Params(ParamsArgs),
    /// Logged text messages with their time (pyulog's `ulog_messages`).
    Messages(FileArg),
    /// One CSV per topic and instance, `<log>_<topic>_<multi_id>.csv` (pyulog's `ulog2csv`).
    Csv(CsvArgs),
    /// Chosen fields of several topics on one time base at a fixed rate, one table (CSV or
    /// Parquet): linear or hold-last per column, gaps left empty.
    Table(super::ulog_table::TableArgs),
    /// The whole log as MCAP for Foxglove: every topic, logged messages, GPS, parameters, info.
    #[command(long_about = MCAP_ABOUT)]
    Mcap(McapArgs),
}

const MCAP_ABOUT: &str = "The whole log as one MCAP file that Foxglove opens, read and written \
in one pass with bounded memory.

What goes where:
  /TOPIC, /TOPIC/N   every topic instance with samples (instance 0 as /TOPIC); the schema is the
                     log's format definition (nested types and arrays). ros1msg: the message is
                     the logged payload byte for byte (field names that ROS 1 forbids get an x in
                     front: _padding0 is x_padding0). json: one JSON object per sample.
                     Log and publish time: the sample's timestamp (boot clock) in ns.
  /log               logged and tagged strings as foxglove.Log (tag in `name` and `tag`)
  /TOPIC[/N]/fix     vehicle_gps_position, sensor_gps, vehicle_global_position as
                     foxglove.LocationFix (the Map panel)
  /parameter_changes parameters changed during the log, at the time of the change
  /dropouts          the logger's dropouts with their duration
  metadata           ulog.file (header, flags, damage, dropout count), ulog.info,
                     ulog.info_multiple, ulog.parameters (initial), ulog.parameters.changed,
                     ulog.parameters.default.system / .current_setup";

#[derive(Args)]
pub struct McapArgs {
    /// The .ulg file.
    file: PathBuf,
    /// The MCAP file to write (`-` for stdout).
    #[arg(short = 'o', long, value_name = "FILE")]
    output: PathBuf,
    #[command(flatten)]
    options: UlogMcapOptions,
}

#[derive(Args)]
pub struct FileArg {
    /// The .ulg file.
    file: PathBuf,
}

#[derive(Args)]
pub struct InfoArgs {
    /// The .ulg file.
    file: PathBuf,
    /// Print only the message counts of multi-info keys and skip `perf_*` info
    /// (pyulog's `ulog_info` without `-v`).
    #[arg(long)]
    brief: bool,
}

#[derive(Args)]
pub struct ParamsArgs {
    /// The .ulg file.
    file: PathBuf,
    #[command(flatten)]
    options: ParamsOptions,
}

#[derive(Args)]
pub struct CsvArgs {
    /// The .ulg file.
    file: PathBuf,
    /// Output directory (created if missing).
    #[arg(short = 'o', long, value_name = "DIR")]
    output: PathBuf,
    #[command(flatten)]
    options: CsvExportOptions,
}

/// A log's bytes: memory-mapped, so a big log is file-backed pages the kernel can drop
/// rather than a heap copy; read into memory where mapping fails (a pipe, an empty file).
pub(crate) enum Bytes {
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

impl std::ops::Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Bytes::Mapped(m) => m,
            Bytes::Read(v) => v,
        }
    }
}

pub(crate) fn read(path: &Path) -> anyhow::Result<Bytes> {
    let f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    if f.metadata().is_ok_and(|m| m.is_file() && m.len() > 0) {
        // SAFETY: the map is only read. A file truncated by another process while we read
        // it would fault (SIGBUS) rather than give wrong data; logs are not written in place
        // while these commands look at them.
        if let Ok(m) = unsafe { memmap2::Mmap::map(&f) } {
            return Ok(Bytes::Mapped(m));
        }
    }
    std::fs::read(path)
        .map(Bytes::Read)
        .with_context(|| format!("reading {}", path.display()))
}

/// The log in `data` (the file's bytes; its samples stay there).
pub(crate) fn parse<'a>(
    data: &'a [u8],
    path: &Path,
    topics: TopicFilter,
) -> anyhow::Result<Ulog<'a>> {
    Ok(Ulog::parse_with(
        data,
        &path.display().to_string(),
        &ReadOptions { topics },
    )?)
}

/// A warning on stderr for each of `lines` about the log `path`.
pub(crate) fn warn_each(path: &Path, lines: &[String]) {
    for line in lines {
        crate::term::note(&format!("warning: {}: {line}", path.display()));
    }
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Ulog { json, cmd } = self;
        match cmd {
            UlogCmd::Info(a) => info(&a, json),
            UlogCmd::Params(a) => params(&a, json),
            UlogCmd::Messages(a) => messages(&a.file, json),
            UlogCmd::Csv(a) => csv(&a, json),
            UlogCmd::Table(a) => super::ulog_table::run(&a, json),
            UlogCmd::Mcap(a) => mcap(&a, json),
        }
    }
}

fn info(a: &InfoArgs, json: bool) -> anyhow::Result<()> {
    let data = read(&a.file)?;
    let u = parse(&data, &a.file, TopicFilter::All)?;
    if json {
        return crate::output::print_json(&drivecycle_ulog::json::info(&u));
    }
    crate::term::print(&text::info(&u, a.brief))?;
    warn_each(&a.file, &u.warnings);
    Ok(())
}

fn params(a: &ParamsArgs, json: bool) -> anyhow::Result<()> {
    let data = read(&a.file)?;
    let u = parse(&data, &a.file, TopicFilter::All)?;
    let o = &a.options;
    let Some(params) = text::listed_params(&u, o.default) else {
        bail!(
            "{}: log does not contain default parameters",
            a.file.display()
        );
    };
    if json {
        let listing = drivecycle_ulog::json::params(&u, params, o.initial_only());
        return crate::output::print_json(&listing);
    }
    crate::term::print(&text::params(&u, params, o.changes(), &o.delimiter))?;
    Ok(())
}

fn messages(path: &Path, json: bool) -> anyhow::Result<()> {
    let data = read(path)?;
    let u = parse(&data, path, TopicFilter::only(["event"]))?;
    let (list, failed) = text::messages(&u);
    if let Some(e) = failed {
        crate::term::note(&format!(
            "warning: {}: PX4 events not decoded: {e}",
            path.display()
        ));
    }
    if json {
        let origin = path.display().to_string();
        return crate::output::print_json(&drivecycle_ulog::json::messages(&origin, &list));
    }
    crate::term::print(&text::message_lines(&list))?;
    Ok(())
}

fn csv(a: &CsvArgs, json: bool) -> anyhow::Result<()> {
    crate::output::guard([a.file.as_path()], [])?;
    let data = read(&a.file)?;
    let u = parse(&data, &a.file, a.options.topics())?;
    let log_file = a
        .file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut written = Vec::new();
    for d in &u.datasets {
        let path = a.output.join(pyfmt::csv_file_name(&log_file, d));
        if !json {
            println!("Writing {} ({} data points)", path.display(), d.len());
        }
        crate::output::write_file(&path, |w| {
            pyfmt::write_csv(d, &a.options.delimiter, w)?;
            Ok(())
        })?;
        written.push((path.display().to_string(), d));
    }
    if json {
        let origin = a.file.display().to_string();
        let damage = u.damage.summary_lines();
        crate::output::print_json(&drivecycle_ulog::json::csv_files(
            &origin, &written, &damage,
        ))?;
    }
    warn_each(&a.file, &u.damage.summary_lines());
    Ok(())
}

fn mcap(a: &McapArgs, json: bool) -> anyhow::Result<()> {
    crate::output::guard([a.file.as_path()], [a.output.as_path()])?;
    let f =
        std::fs::File::open(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let start = std::time::Instant::now();
    let mut sum = None;
    crate::output::write_file(&a.output, |w| {
        sum = Some(drivecycle_ingest::ulog_to_mcap(
            f,
            &a.file.display().to_string(),
            w,
            &a.options,
        )?);
        Ok(())
    })?;
    let Some(s) = sum else { return Ok(()) };
    if json && !crate::output::is_stdout(&a.output) {
        crate::output::print_json(&UlogMcapReport {
            log: a.file.display().to_string(),
            output: a.output.display().to_string(),
            seconds: start.elapsed().as_secs_f64(),
            summary: &s,
        })?;
    }
    warn_each(&a.file, &s.damage);
    let seconds = start.elapsed().as_secs_f64();
    crate::term::note(&s.describe(&a.file, &a.output, seconds));
    Ok(())
}
