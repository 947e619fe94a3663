//! `ulog table`'s files: the table `drivecycle_ulog::table` samples, as CSV or Parquet bytes,
//! and the `<OUT stem>.columns.json` sidecar that says what each column is.

use std::io::Write;
use std::path::{Path, PathBuf};

use drivecycle_ingest::ulog::pyfmt;
use drivecycle_ingest::ulog::table::{self, Column, ColumnInfo, Grid, MethodChoice, Spec};
#[cfg(feature = "parquet")]
use drivecycle_ingest::ulog::table::{Cell, ColumnKind};
use drivecycle_ingest::ulog::{ReadOptions, Ulog};

/// What `ulog table` samples: which columns, on what time base, by which method. With the
/// `clap` feature these are `ulog table`'s flags.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct TableOptions {
    /// Columns, comma-separated: `TOPIC` (all its fields), `TOPIC.FIELD` (a flattened field as
    /// `ulog csv` names it: `accel[2]`, `esc[0].esc_rpm`; an array or nested name without an
    /// index takes all its elements), `TOPIC:N…` for instance N, and `…=linear` or `…=hold` to
    /// set that column's method. Example: `vehicle_gps_position.lat,sensor_accel:1.x=hold`.
    #[cfg_attr(
        feature = "clap",
        arg(
            short = 'm',
            long = "messages",
            value_name = "TOPIC[:N][.FIELD][=METHOD],…"
        )
    )]
    pub columns: String,
    /// Rows per second of the time base. Rows run from the first sample of the chosen topics
    /// to the last, at whole microseconds of the log clock.
    #[cfg_attr(feature = "clap", arg(long = "rate", value_name = "HZ"))]
    pub rate_hz: f64,
    /// Method of every column without its own `=METHOD`. `auto`: linear for float and double
    /// fields, hold-last for integers, bools, chars and enums (a state is not interpolated).
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value = "auto"))]
    pub method: MethodChoice,
    /// Max age, s: a cell is empty when no sample of its topic lies this close (hold-last:
    /// since the last sample; linear: the samples around it are farther apart than this).
    /// Default: twice the topic's median sample interval, so one lost sample is bridged and a
    /// longer silence shows as empty cells.
    #[cfg_attr(feature = "clap", arg(long = "max-age", value_name = "SECONDS"))]
    pub max_age_s: Option<f64>,
    /// First row at this log time, s (the log clock: `timestamp` / 1e6). Default: the first
    /// sample of the chosen topics.
    #[cfg_attr(feature = "clap", arg(long = "start", value_name = "SECONDS"))]
    pub start_s: Option<f64>,
    /// No row after this log time, s. Default: the last sample of the chosen topics.
    #[cfg_attr(feature = "clap", arg(long = "end", value_name = "SECONDS"))]
    pub end_s: Option<f64>,
}

/// The table's file form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TableFormat {
    /// Comma-separated, header row, empty cells for gaps.
    Csv,
    /// Parquet, nulls for gaps.
    Parquet,
}

impl TableFormat {
    /// `choice`, else the form the output's name asks for: Parquet for a `.parquet` name, CSV
    /// otherwise.
    pub fn for_output(choice: Option<TableFormat>, output: &Path) -> TableFormat {
        match choice {
            Some(f) => f,
            None if drivecycle_trace::is_parquet_path(output) => TableFormat::Parquet,
            None => TableFormat::Csv,
        }
    }
}

impl TableOptions {
    /// The column list, once the rate, max age, start and end are checked.
    pub fn specs(&self) -> anyhow::Result<Vec<Spec>> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            anyhow::bail!(
                "--rate must be a positive number of rows per second, not {}",
                self.rate_hz
            );
        }
        if let Some(m) = self.max_age_s {
            if !(m.is_finite() && m >= 0.0) {
                anyhow::bail!("--max-age must be a number of seconds ≥ 0, not {m}");
            }
        }
        log_us(self.start_s, "start")?;
        log_us(self.end_s, "end")?;
        Ok(table::parse_specs(&self.columns)?)
    }
}

/// `--start`/`--end` as µs of the log clock.
fn log_us(s: Option<f64>, what: &str) -> anyhow::Result<Option<u64>> {
    match s {
        None => Ok(None),
        Some(s) if s.is_finite() && s >= 0.0 && s * 1e6 < u64::MAX as f64 => {
            Ok(Some((s * 1e6).round() as u64))
        }
        Some(s) => anyhow::bail!("--{what} must be a log time in seconds ≥ 0, not {s}"),
    }
}

/// A table sampled from a log: its columns (which read the log), its time base, its sidecar,
/// and the warnings about the log's samples.
pub struct Sampled<'d, 'a> {
    pub columns: Vec<Column<'d, 'a>>,
    pub grid: Grid,
    pub sidecar: Sidecar,
    pub warnings: Vec<String>,
}

/// The table `opts` asks of the log `u` (read from `data` with only the topics of `specs`),
/// named `origin`. A topic with no samples is an error that lists the topics the log has.
pub fn sample<'d, 'a>(
    data: &'a [u8],
    u: &'d Ulog<'a>,
    origin: &str,
    specs: &[Spec],
    opts: &TableOptions,
) -> anyhow::Result<Sampled<'d, 'a>> {
    if let Some(s) = specs
        .iter()
        .find(|s| !u.datasets.iter().any(|d| d.name == s.topic))
    {
        // Only the chosen topics were read: read the rest to say what there is.
        let all = Ulog::parse_with(data, origin, &ReadOptions::default())?;
        return Err(table::TableError::NoTopic {
            origin: origin.to_string(),
            topic: s.topic.clone(),
            topics: table::topic_names(&all),
        }
        .into());
    }
    let (columns, infos) = table::columns(u, origin, specs, opts.method, opts.max_age_s)?;
    let warnings = reordered_warnings(origin, &infos);
    let start = log_us(opts.start_s, "start")?;
    let grid = table::grid(
        &columns,
        opts.rate_hz,
        start,
        log_us(opts.end_s, "end")?,
        origin,
    )?;
    let sidecar = Sidecar::new(origin.to_string(), opts.rate_hz, &grid, &infos);
    Ok(Sampled {
        columns,
        grid,
        sidecar,
        warnings,
    })
}

/// What `<OUT stem>.columns.json` says of one column.
#[derive(serde::Serialize)]
pub struct ColumnJson {
    pub name: String,
    pub topic: String,
    pub multi_id: u8,
    pub field: String,
    #[serde(rename = "type")]
    pub ty: &'static str,
    /// `linear` or `hold`.
    pub method: &'static str,
    pub max_age_s: f64,
    pub samples: usize,
    pub median_interval_s: Option<f64>,
}

impl From<&ColumnInfo> for ColumnJson {
    fn from(c: &ColumnInfo) -> Self {
        ColumnJson {
            name: c.name.clone(),
            topic: c.topic.clone(),
            multi_id: c.multi_id,
            field: c.field.clone(),
            ty: c.type_name,
            method: c.method.as_str(),
            max_age_s: c.max_age_s,
            samples: c.samples,
            median_interval_s: c.median_interval_s,
        }
    }
}

/// `<OUT stem>.columns.json`: the table's time base and what each column is.
#[derive(serde::Serialize)]
pub struct Sidecar {
    pub log: String,
    pub rate_hz: f64,
    pub start_timestamp_us: u64,
    pub rows: u64,
    pub time_columns: [&'static str; 2],
    pub gaps: &'static str,
    pub columns: Vec<ColumnJson>,
}

/// `ulog table --json`: the table file, its sidecar's file, and the sidecar.
#[derive(serde::Serialize)]
pub struct Written<'a> {
    pub output: String,
    pub columns_json: Option<String>,
    #[serde(flatten)]
    pub table: &'a Sidecar,
}

impl Sidecar {
    /// The sidecar of the table of the log `log` on `grid` at `rate_hz`, its columns `infos`.
    pub fn new(log: String, rate_hz: f64, grid: &Grid, infos: &[ColumnInfo]) -> Sidecar {
        Sidecar {
            log,
            rate_hz,
            start_timestamp_us: grid.start_us,
            rows: grid.rows,
            time_columns: ["timestamp_us", "time_s"],
            gaps: "an empty cell (CSV) or null (Parquet): no sample within the column's max age",
            columns: infos.iter().map(ColumnJson::from).collect(),
        }
    }

    /// Each column's method and max age, a line each (what the sidecar says, for a table
    /// that has none: on stdout).
    pub fn methods_text(&self) -> String {
        let mut s = String::new();
        for c in &self.columns {
            let m = match c.method {
                "linear" => "linear",
                _ => "hold-last",
            };
            s.push_str(&format!("{}: {m}, max age {} s\n", c.name, c.max_age_s));
        }
        s
    }
}

/// A warning for each topic instance of the log `origin` whose samples the table took sorted
/// because they were not in time order, once per instance.
pub fn reordered_warnings(origin: &str, infos: &[ColumnInfo]) -> Vec<String> {
    let mut seen = Vec::new();
    let mut out = Vec::new();
    for c in infos.iter().filter(|c| c.reordered) {
        if !seen.contains(&(&c.topic, c.multi_id)) {
            seen.push((&c.topic, c.multi_id));
            out.push(format!(
                "warning: {origin}: samples of `{}` instance {} are not in time order; the table takes them sorted by timestamp",
                c.topic, c.multi_id
            ));
        }
    }
    out
}

/// `out/table.csv` → `out/table.columns.json`.
pub fn sidecar_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}.columns.json"))
}

/// The table as CSV: `timestamp_us`, `time_s`, then the columns; an empty cell for a gap.
pub fn write_csv(
    cols: &mut [Column<'_, '_>],
    grid: &Grid,
    w: &mut dyn Write,
) -> anyhow::Result<()> {
    let mut out = csv::Writer::from_writer(w);
    let mut record: Vec<String> = vec!["timestamp_us".into(), "time_s".into()];
    record.extend(cols.iter().map(|c| c.name().to_string()));
    out.write_record(&record)?;
    for k in 0..grid.rows {
        let t = grid.time_us(k);
        record.clear();
        record.push(t.to_string());
        record.push(pyfmt::py_float(grid.time_s(k)));
        for c in cols.iter_mut() {
            record.push(c.at(t).csv());
        }
        out.write_record(&record)?;
    }
    out.flush()?;
    Ok(())
}

/// The table as Parquet: the CSV's columns, integers as int64, nulls for gaps.
#[cfg(feature = "parquet")]
pub fn parquet_bytes(cols: &mut [Column<'_, '_>], grid: &Grid) -> anyhow::Result<Vec<u8>> {
    use drivecycle_trace::{Table, TableColumn};
    let n = usize::try_from(grid.rows)?;
    let mut ts = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    let mut values: Vec<TableColumn> = cols
        .iter()
        .map(|c| match c.kind() {
            ColumnKind::Text => TableColumn::Str(Vec::with_capacity(n)),
            ColumnKind::Integer => TableColumn::I64(Vec::with_capacity(n)),
            _ => TableColumn::F64(Vec::with_capacity(n)),
        })
        .collect();
    for k in 0..grid.rows {
        let t = grid.time_us(k);
        ts.push(i64::try_from(t).ok());
        time.push(Some(grid.time_s(k)));
        for (c, v) in cols.iter_mut().zip(values.iter_mut()) {
            let cell = c.at(t);
            match v {
                TableColumn::Str(v) => v.push(match cell {
                    Cell::Text(s) => Some(s),
                    _ => None,
                }),
                TableColumn::I64(v) => v.push(match cell {
                    Cell::Sample(x) => match x.as_i128().map(i64::try_from) {
                        Some(Ok(i)) => Some(i),
                        _ => anyhow::bail!(
                            "`{}`: the value {} does not fit a Parquet int64",
                            c.name(),
                            pyfmt::np_value(x)
                        ),
                    },
                    _ => None,
                }),
                TableColumn::F64(v) => v.push(match cell {
                    Cell::Sample(x) => Some(x.as_f64()),
                    Cell::Interpolated(x) => Some(x),
                    _ => None,
                }),
                TableColumn::Bool(_) => {}
            }
        }
    }
    let mut t = Table::default();
    t.columns
        .push(("timestamp_us".into(), TableColumn::I64(ts)));
    t.columns.push(("time_s".into(), TableColumn::F64(time)));
    for (c, v) in cols.iter().zip(values) {
        t.columns.push((c.name().to_string(), v));
    }
    Ok(t.write_parquet(Vec::new())?)
}

/// Built without Parquet: an error that says so.
#[cfg(not(feature = "parquet"))]
pub fn parquet_bytes(_: &mut [Column<'_, '_>], _: &Grid) -> anyhow::Result<Vec<u8>> {
    anyhow::bail!(crate::parquet::MISSING)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_format_by_choice_else_by_name() {
        let f = |c, p: &str| TableFormat::for_output(c, Path::new(p));
        assert_eq!(f(None, "t.PARQUET"), TableFormat::Parquet);
        assert_eq!(f(None, "-"), TableFormat::Csv);
        assert_eq!(f(Some(TableFormat::Csv), "t.parquet"), TableFormat::Csv);
    }
}
