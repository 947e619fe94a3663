//! `drivecycle ulog table`: fields of several topics of a ULog on one time base, one table
//! instead of one CSV per topic. The table is `drivecycle_ulog::table`; this command checks
//! the flags, writes the CSV or Parquet and the `.columns.json` sidecar.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::{Args, ValueEnum};
use drivecycle_pipeline::ulog_table::{
    parquet_bytes, reordered_warnings, sidecar_path, write_csv, Sidecar, Written,
};
use drivecycle_ulog::table::{self, Column, Grid, MethodChoice};
use drivecycle_ulog::TopicFilter;

#[derive(Args)]
pub struct TableArgs {
    /// The .ulg file.
    file: PathBuf,
    /// Columns, comma-separated: `TOPIC` (all its fields), `TOPIC.FIELD` (a flattened field as
    /// `ulog csv` names it: `accel[2]`, `esc[0].esc_rpm`; an array or nested name without an
    /// index takes all its elements), `TOPIC:N…` for instance N, and `…=linear` or `…=hold` to
    /// set that column's method. Example: `vehicle_gps_position.lat,sensor_accel:1.x=hold`.
    #[arg(short = 'm', long, value_name = "TOPIC[:N][.FIELD][=METHOD],…")]
    messages: String,
    /// Rows per second of the time base. Rows run from the first sample of the chosen topics
    /// to the last, at whole microseconds of the log clock.
    #[arg(long, value_name = "HZ")]
    rate: f64,
    /// Output: `.csv`, `.parquet`, or `-` for CSV on stdout. The columns' methods and max ages
    /// go to `<OUT stem>.columns.json` beside it (to stderr for `-`).
    #[arg(short = 'o', long, value_name = "OUT")]
    output: PathBuf,
    /// Method of every column without its own `=METHOD`. `auto`: linear for float and double
    /// fields, hold-last for integers, bools, chars and enums (a state is not interpolated).
    #[arg(long, value_enum, default_value = "auto")]
    method: MethodChoice,
    /// Max age, s: a cell is empty when no sample of its topic lies this close (hold-last:
    /// since the last sample; linear: the samples around it are farther apart than this).
    /// Default: twice the topic's median sample interval, so one lost sample is bridged and a
    /// longer silence shows as empty cells.
    #[arg(long, value_name = "SECONDS")]
    max_age: Option<f64>,
    /// First row at this log time, s (the log clock: `timestamp` / 1e6). Default: the first
    /// sample of the chosen topics.
    #[arg(long, value_name = "SECONDS")]
    start: Option<f64>,
    /// No row after this log time, s. Default: the last sample of the chosen topics.
    #[arg(long, value_name = "SECONDS")]
    end: Option<f64>,
    /// Output format (default: parquet when OUT ends in `.parquet`, else csv).
    #[arg(long, value_enum)]
    format: Option<TableFormat>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum TableFormat {
    /// Comma-separated, header row, empty cells for gaps.
    Csv,
    /// Parquet, nulls for gaps.
    Parquet,
}

/// `--start`/`--end` as µs of the log clock.
fn log_us(s: Option<f64>, what: &str) -> anyhow::Result<Option<u64>> {
    match s {
        None => Ok(None),
        Some(s) if s.is_finite() && s >= 0.0 && s * 1e6 < u64::MAX as f64 => {
            Ok(Some((s * 1e6).round() as u64))
        }
        Some(s) => bail!("--{what} must be a log time in seconds ≥ 0, not {s}"),
    }
}

pub fn run(a: &TableArgs, json: bool) -> anyhow::Result<()> {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        bail!(
            "--rate must be a positive number of rows per second, not {}",
            a.rate
        );
    }
    if let Some(m) = a.max_age {
        if !(m.is_finite() && m >= 0.0) {
            bail!("--max-age must be a number of seconds ≥ 0, not {m}");
        }
    }
    let specs = table::parse_specs(&a.messages)?;
    let parquet = match a.format {
        Some(f) => f == TableFormat::Parquet,
        None => drivecycle_trace::is_parquet_path(&a.output),
    };
    let stdout = crate::output::is_stdout(&a.output);
    if parquet && stdout {
        bail!("Parquet does not go to stdout; name a .parquet file");
    }
    let sidecar_path =
        (!stdout && !crate::output::is_stream(&a.output)).then(|| sidecar_path(&a.output));
    crate::output::guard(
        [a.file.as_path()],
        std::iter::once(a.output.as_path()).chain(sidecar_path.as_deref()),
    )?;
    let data = super::ulog::read(&a.file)?;
    let origin = a.file.display().to_string();
    let topics = TopicFilter::only(specs.iter().map(|s| s.topic.clone()));
    let u = super::ulog::parse(&data, &a.file, topics)?;
    if let Some(s) = specs
        .iter()
        .find(|s| !u.datasets.iter().any(|d| d.name == s.topic))
    {
        // Only the chosen topics were read: read the rest to say what there is.
        let all = super::ulog::parse(&data, &a.file, TopicFilter::All)?;
        return Err(table::TableError::NoTopic {
            origin,
            topic: s.topic.clone(),
            topics: table::topic_names(&all),
        }
        .into());
    }
    let (mut cols, infos) = table::columns(&u, &origin, &specs, a.method, a.max_age)?;
    for w in reordered_warnings(&origin, &infos) {
        crate::term::note(&w);
    }
    let grid = table::grid(
        &cols,
        a.rate,
        log_us(a.start, "start")?,
        log_us(a.end, "end")?,
        &origin,
    )?;
    let sidecar = Sidecar::new(origin.clone(), a.rate, &grid, &infos);
    write_outputs(
        a,
        parquet,
        &mut cols,
        &grid,
        &sidecar,
        sidecar_path.as_deref(),
    )?;
    if sidecar_path.is_none() && crate::term::level() > crate::term::Level::Quiet {
        std::io::stderr()
            .lock()
            .write_all(sidecar.methods_text().as_bytes())?;
    }
    super::ulog::warn_each(&a.file, &u.damage.summary_lines());
    if json && !stdout {
        crate::output::print_json(&Written {
            output: a.output.display().to_string(),
            columns_json: sidecar_path.as_ref().map(|p| p.display().to_string()),
            table: &sidecar,
        })?;
    }
    Ok(())
}

/// The table and its sidecar, both or neither.
fn write_outputs(
    a: &TableArgs,
    parquet: bool,
    cols: &mut [Column<'_, '_>],
    grid: &Grid,
    sidecar: &Sidecar,
    sidecar_path: Option<&Path>,
) -> anyhow::Result<()> {
    if !parquet && sidecar_path.is_none() {
        return crate::output::write_file(&a.output, |w| write_csv(cols, grid, w));
    }
    let table = if parquet {
        crate::output::prepare_bytes(&a.output, &parquet_bytes(cols, grid)?)?
    } else {
        crate::output::prepare(&a.output, |w| write_csv(cols, grid, w))?
    };
    let mut pending = vec![table];
    if let Some(p) = sidecar_path {
        pending.push(crate::output::prepare_json(p, sidecar)?);
    }
    crate::output::commit_all(pending)
}
