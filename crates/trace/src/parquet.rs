//! The trace as a Parquet file (feature `parquet`): one row per sample, one column per CSV
//! column with the CSV's name and unit (`time_s` in s, `speed_kmh` in km/h, …), written through
//! Arrow so that the Arrow schema stored in the file gives each column its unit as field
//! metadata (`unit`), which pyarrow, Polars and DuckDB read.
//!
//! Columns and types: `time_s`, `speed_kmh`: float64, required; `segment`: uint32, required;
//! `lat_deg`, `lon_deg`, `altitude_m`, `grade_pct`: float64, null where the sample has none;
//! `fix_type`: uint8, nullable; `filled`: boolean, required. Values are stored exactly (no
//! decimal rounding, unlike the CSV). The file's key–value metadata holds the trace's name
//! (`drivecycle.name`) and, when known, the UTC of `time_s = 0` (`drivecycle.start_utc_s`).
//!
//! The reader takes any file with `time_s` and `speed_kmh` (or `speed_mps`) columns of any
//! numeric type, the optional columns where present, and checks every value as the CSV reader
//! does; an error names the file, the 1-based row and the column.

use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{
    Float32Type, Float64Type, Int16Type, Int32Type, Int64Type, Int8Type, UInt16Type, UInt32Type,
    UInt64Type, UInt8Type,
};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, UInt32Array, UInt8Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::read::group_segments;
use crate::{Columns, Trace, TraceError, TracePoint, KMH_PER_MPS};

/// Key of the trace's name in the file's key–value metadata.
pub const NAME_KEY: &str = "drivecycle.name";
/// Key of the UTC of `time_s = 0` (Unix seconds) in the file's key–value metadata.
pub const START_UTC_KEY: &str = "drivecycle.start_utc_s";

/// Rows per record batch and row group: a day of 1 Hz samples is one group.
const BATCH_ROWS: usize = 1 << 17;

/// `(name, type, nullable, unit, description)` of every column, in the CSV's order.
const FIELDS: [(&str, DataType, bool, &str, &str); 9] = [
    ("time_s", DataType::Float64, false, "s", "time"),
    (
        "speed_kmh",
        DataType::Float64,
        false,
        "km/h",
        "ground speed",
    ),
    (
        "segment",
        DataType::UInt32,
        false,
        "",
        "segment number, from 0",
    ),
    (
        "lat_deg",
        DataType::Float64,
        true,
        "deg",
        "WGS 84 latitude, north",
    ),
    (
        "lon_deg",
        DataType::Float64,
        true,
        "deg",
        "WGS 84 longitude, east",
    ),
    ("altitude_m", DataType::Float64, true, "m", "altitude"),
    ("grade_pct", DataType::Float64, true, "%", "road grade"),
    (
        "fix_type",
        DataType::UInt8,
        true,
        "",
        "receiver fix type, PX4 numbering",
    ),
    (
        "filled",
        DataType::Boolean,
        false,
        "",
        "true: filled in, not measured",
    ),
];

/// The Arrow schema of a trace file with these columns, each field carrying its `unit` (where
/// it has one) and `description` as metadata.
pub fn arrow_schema(columns: Columns) -> Schema {
    let header = columns.header();
    let fields: Vec<Field> = FIELDS
        .iter()
        .filter(|f| header.contains(&f.0))
        .map(|(name, dt, nullable, unit, description)| {
            let mut m = HashMap::from([("description".to_string(), description.to_string())]);
            if !unit.is_empty() {
                m.insert("unit".to_string(), unit.to_string());
            }
            Field::new(*name, dt.clone(), *nullable).with_metadata(m)
        })
        .collect();
    Schema::new(fields)
}

impl Trace {
    /// Writes the trace as Parquet with every column of the schema ([`Columns::ALL`]).
    pub fn write_parquet<W: Write + Send>(&self, w: W) -> std::io::Result<W> {
        self.write_parquet_columns(Columns::ALL, w)
    }

    /// Writes the trace as Parquet with the given columns (Snappy-compressed). Refuses what
    /// the CSV writer refuses (see [`crate::TraceWriter`]), before writing anything.
    pub fn write_parquet_columns<W: Write + Send>(
        &self,
        columns: Columns,
        w: W,
    ) -> std::io::Result<W> {
        // The CSV writer's checks, on a sink: one rule for both forms.
        let mut check = crate::TraceWriter::new(std::io::sink(), columns)?;
        for p in &self.points {
            check.write(p)?;
        }
        let schema = Arc::new(arrow_schema(columns));
        let mut kv = vec![KeyValue::new(NAME_KEY.to_string(), self.name.clone())];
        if let Some(u) = self.start_utc_s {
            kv.push(KeyValue::new(START_UTC_KEY.to_string(), format!("{u}")));
        }
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_row_count(Some(BATCH_ROWS))
            .set_key_value_metadata(Some(kv))
            .build();
        let mut writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io)?;
        for chunk in self.points.chunks(BATCH_ROWS) {
            let batch = RecordBatch::try_new(schema.clone(), arrays(columns, chunk)).map_err(io)?;
            writer.write(&batch).map_err(io)?;
        }
        writer.into_inner().map_err(io)
    }
}

fn io(e: impl std::error::Error + Send + Sync + 'static) -> std::io::Error {
    std::io::Error::other(e)
}

/// The columns of a run of samples, in the schema's order.
fn arrays(c: Columns, p: &[TracePoint]) -> Vec<ArrayRef> {
    let f = |g: &dyn Fn(&TracePoint) -> Option<f64>| -> ArrayRef {
        Arc::new(p.iter().map(g).collect::<Float64Array>())
    };
    let mut out: Vec<ArrayRef> = vec![
        Arc::new(p.iter().map(|p| p.time_s).collect::<Float64Array>()),
        Arc::new(
            p.iter()
                .map(|p| p.speed_mps * KMH_PER_MPS)
                .collect::<Float64Array>(),
        ),
    ];
    if c.segment {
        out.push(Arc::new(
            p.iter().map(|p| p.segment).collect::<UInt32Array>(),
        ));
    }
    if c.position {
        out.push(f(&|p| p.position().map(|q| q.0)));
        out.push(f(&|p| p.position().map(|q| q.1)));
    }
    if c.altitude {
        out.push(f(&|p| p.alt_m.filter(|a| a.is_finite())));
    }
    if c.grade {
        out.push(f(&|p| p.grade.filter(|g| g.is_finite()).map(|g| g * 100.0)));
    }
    if c.fix_type {
        out.push(Arc::new(
            p.iter().map(|p| p.fix_type).collect::<UInt8Array>(),
        ));
    }
    if c.filled {
        out.push(Arc::new(
            p.iter().map(|p| Some(p.filled)).collect::<BooleanArray>(),
        ));
    }
    out
}

/// Reads a trace Parquet file: one [`Trace`] per segment, named and split exactly as
/// [`crate::read_csv`] does for the same trace's CSV, with `start_utc_s` from the file's
/// metadata when it is there.
pub fn read_parquet_path(path: &Path) -> Result<Vec<Trace>, TraceError> {
    let f = std::fs::File::open(path).map_err(|source| TraceError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_parquet_from(path.display().to_string(), f)
}

/// [`read_parquet_path`] on the bytes of a file, named `origin` in errors and traces.
pub fn read_parquet_bytes(
    origin: impl Into<String>,
    bytes: Vec<u8>,
) -> Result<Vec<Trace>, TraceError> {
    read_parquet_from(origin.into(), bytes::Bytes::from(bytes))
}

fn read_parquet_from<R: parquet::file::reader::ChunkReader + 'static>(
    origin: String,
    r: R,
) -> Result<Vec<Trace>, TraceError> {
    let o = Origin(&origin);
    let builder = ParquetRecordBatchReaderBuilder::try_new(r)
        .map_err(|e| o.bad(None, None, format!("not a readable Parquet file: {e}")))?;
    let start_utc_s = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == START_UTC_KEY))
        .and_then(|k| k.value.as_deref())
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite());
    let schema = builder.schema().clone();
    let has = |n: &str| schema.field_with_name(n).is_ok();
    let speed = if has("speed_kmh") {
        ("speed_kmh", KMH_PER_MPS)
    } else if has("speed_mps") {
        ("speed_mps", 1.0)
    } else {
        return Err(o.bad(None, None, "no `speed_kmh` (or `speed_mps`) column".into()));
    };
    if !has("time_s") {
        return Err(o.bad(None, None, "no `time_s` column".into()));
    }
    let reader = builder
        .with_batch_size(BATCH_ROWS)
        .build()
        .map_err(|e| o.bad(None, None, format!("cannot read: {e}")))?;
    let mut check = Check::default();
    let mut points = Vec::new();
    let mut row0: u64 = 0;
    for batch in reader {
        let batch = batch.map_err(|e| o.bad(None, None, format!("cannot read rows: {e}")))?;
        let cols = BatchColumns::of(&batch, speed.0, o)?;
        for i in 0..batch.num_rows() {
            let row = Some(row0 + i as u64 + 1);
            let p = cols.point(i, speed, |c, m| o.bad(row, Some(c), m))?;
            check
                .next(&p)
                .map_err(|(c, m)| o.bad(row, Some(if c { "segment" } else { "time_s" }), m))?;
            points.push(p);
        }
        row0 += batch.num_rows() as u64;
    }
    let mut out = group_segments(&origin, points)?;
    for t in &mut out {
        t.start_utc_s = start_utc_s;
    }
    Ok(out)
}

/// The file a Parquet error is about.
#[derive(Clone, Copy)]
struct Origin<'a>(&'a str);

impl Origin<'_> {
    fn bad(self, row: Option<u64>, column: Option<&str>, message: String) -> TraceError {
        TraceError::Parquet {
            origin: self.0.to_string(),
            row,
            column: column.map(str::to_string),
            message,
        }
    }
}

/// One record batch's trace columns as values (a column the file lacks is `None`).
struct BatchColumns {
    time: Vec<Option<f64>>,
    speed: Vec<Option<f64>>,
    segment: Option<Vec<Option<i64>>>,
    lat: Option<Vec<Option<f64>>>,
    lon: Option<Vec<Option<f64>>>,
    alt: Option<Vec<Option<f64>>>,
    grade: Option<Vec<Option<f64>>>,
    fix: Option<Vec<Option<i64>>>,
    filled: Option<Vec<Option<bool>>>,
}

impl BatchColumns {
    fn of(batch: &RecordBatch, speed_col: &str, o: Origin) -> Result<Self, TraceError> {
        let col = |n: &str| batch.column_by_name(n);
        let typed = |n: &str, a: &ArrayRef, what: &str| {
            o.bad(
                None,
                Some(n),
                format!("type {} is not {what}", a.data_type()),
            )
        };
        let floats = |n: &str| -> Result<Option<Vec<Option<f64>>>, TraceError> {
            col(n)
                .map(|a| floats(a).ok_or_else(|| typed(n, a, "a number")))
                .transpose()
        };
        let ints = |n: &str| -> Result<Option<Vec<Option<i64>>>, TraceError> {
            col(n)
                .map(|a| ints(a).ok_or_else(|| typed(n, a, "an integer")))
                .transpose()
        };
        Ok(BatchColumns {
            time: floats("time_s")?.unwrap_or_default(),
            speed: floats(speed_col)?.unwrap_or_default(),
            segment: ints("segment")?,
            lat: floats("lat_deg")?,
            lon: floats("lon_deg")?,
            alt: match floats("altitude_m")? {
                Some(a) => Some(a),
                None => floats("alt_m")?,
            },
            grade: floats("grade_pct")?,
            fix: ints("fix_type")?,
            filled: col("filled")
                .map(|a| flags(a).ok_or_else(|| typed("filled", a, "a boolean")))
                .transpose()?,
        })
    }

    /// Row `i` as a trace point; `bad(column, message)` makes the row's error.
    fn point(
        &self,
        i: usize,
        (speed_col, speed_per_mps): (&str, f64),
        bad: impl Fn(&str, String) -> TraceError,
    ) -> Result<TracePoint, TraceError> {
        let at = |v: &Option<Vec<Option<f64>>>| v.as_ref().and_then(|v| v.get(i).copied()?);
        let need = |v: &[Option<f64>], n: &str| -> Result<f64, TraceError> {
            match v.get(i).copied().flatten() {
                Some(x) if x.is_finite() => Ok(x),
                Some(x) => Err(bad(n, format!("{x} is not a finite number"))),
                None => Err(bad(n, "null; a value is required".into())),
            }
        };
        let finite = |x: Option<f64>, n: &str| -> Result<Option<f64>, TraceError> {
            match x {
                Some(x) if !x.is_finite() => Err(bad(n, format!("{x} is not a finite number"))),
                x => Ok(x),
            }
        };
        let t = need(&self.time, "time_s")?;
        let v = need(&self.speed, speed_col)?;
        if v < 0.0 {
            return Err(bad(speed_col, format!("speed {v} is negative")));
        }
        let mut p = TracePoint::new(t, v / speed_per_mps);
        if let Some(s) = &self.segment {
            p.segment = match s.get(i).copied().flatten() {
                Some(s) => u32::try_from(s).map_err(|_| {
                    bad(
                        "segment",
                        format!("{s} is not a segment number (0 to 2³²−1)"),
                    )
                })?,
                None => return Err(bad("segment", "null; a segment number is required".into())),
            };
        }
        match (
            finite(at(&self.lat), "lat_deg")?,
            finite(at(&self.lon), "lon_deg")?,
        ) {
            (Some(a), Some(b)) => {
                if !(-90.0..=90.0).contains(&a) {
                    return Err(bad("lat_deg", format!("latitude {a}° is outside ±90°")));
                }
                if !(-180.0..=180.0).contains(&b) {
                    return Err(bad("lon_deg", format!("longitude {b}° is outside ±180°")));
                }
                (p.lat_deg, p.lon_deg) = (a, b);
            }
            (None, None) => {}
            (None, Some(_)) => {
                return Err(bad(
                    "lat_deg",
                    "latitude is null but longitude is not".into(),
                ))
            }
            (Some(_), None) => {
                return Err(bad(
                    "lon_deg",
                    "longitude is null but latitude is not".into(),
                ))
            }
        }
        p.alt_m = finite(at(&self.alt), "altitude_m")?;
        p.grade = finite(at(&self.grade), "grade_pct")?.map(|g| g / 100.0);
        if let Some(f) = self.fix.as_ref().and_then(|f| f.get(i).copied().flatten()) {
            p.fix_type = Some(
                u8::try_from(f)
                    .map_err(|_| bad("fix_type", format!("{f} is not a fix type (0–255)")))?,
            );
        }
        if let Some(f) = &self.filled {
            p.filled = match f.get(i).copied().flatten() {
                Some(b) => b,
                None => return Err(bad("filled", "null; 0 or 1 is required".into())),
            };
        }
        Ok(p)
    }
}

/// Time strictly increasing within a segment, segments contiguous: the CSV reader's rules.
#[derive(Default)]
struct Check {
    last: Option<(u32, f64)>,
    done: BTreeSet<u32>,
}

impl Check {
    /// `Err((true, _))` blames the segment column, `Err((false, _))` the time.
    fn next(&mut self, p: &TracePoint) -> Result<(), (bool, String)> {
        match self.last {
            Some((seg, t)) if seg == p.segment && p.time_s <= t => {
                return Err((
                    false,
                    format!(
                        "time goes from {t} s to {} s; it must strictly increase within a segment",
                        p.time_s
                    ),
                ))
            }
            Some((seg, _)) if seg != p.segment => {
                self.done.insert(seg);
                if self.done.contains(&p.segment) {
                    return Err((
                        true,
                        format!(
                            "segment {} starts again after segment {seg}; segments must be contiguous",
                            p.segment
                        ),
                    ));
                }
            }
            _ => {}
        }
        self.last = Some((p.segment, p.time_s));
        Ok(())
    }
}

/// A numeric column as floats; `None` when it is not numeric.
fn floats(a: &ArrayRef) -> Option<Vec<Option<f64>>> {
    macro_rules! each {
        ($($t:ty),*) => {$(
            if let Some(x) = a.as_primitive_opt::<$t>() {
                return Some(x.iter().map(|v| v.map(|v| v as f64)).collect());
            }
        )*};
    }
    each!(
        Float64Type,
        Float32Type,
        Int8Type,
        Int16Type,
        Int32Type,
        Int64Type
    );
    each!(UInt8Type, UInt16Type, UInt32Type, UInt64Type);
    None
}

/// An integer column as i64 (a u64 above i64's range reads as -1, which every check refuses);
/// `None` when it is not integer.
fn ints(a: &ArrayRef) -> Option<Vec<Option<i64>>> {
    macro_rules! each {
        ($($t:ty),*) => {$(
            if let Some(x) = a.as_primitive_opt::<$t>() {
                return Some(x.iter().map(|v| v.map(|v| i64::try_from(v).unwrap_or(-1))).collect());
            }
        )*};
    }
    each!(Int8Type, Int16Type, Int32Type, Int64Type);
    each!(UInt8Type, UInt16Type, UInt32Type, UInt64Type);
    None
}

/// A boolean column, or an integer one of 0 and 1; `None` otherwise (a 2 reads as null, which
/// the reader refuses).
fn flags(a: &ArrayRef) -> Option<Vec<Option<bool>>> {
    if let Some(b) = a.as_boolean_opt() {
        return Some(b.iter().collect());
    }
    let n = ints(a)?;
    Some(
        n.into_iter()
            .map(|v| match v {
                Some(0) => Some(false),
                Some(1) => Some(true),
                _ => None,
            })
            .collect(),
    )
}

/// The unit a column name ends in, by the project's naming (`time_s` → `s`, `speed_kmh` →
/// `km/h`, `soc_pct` → `%`); `None` for a name without a unit suffix (counts, labels).
pub fn unit_of(name: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 22] = [
        ("_kmh", "km/h"),
        ("_mps2", "m/s²"),
        ("_mps", "m/s"),
        ("_rpm", "rpm"),
        ("_nm", "N·m"),
        ("_kwh", "kWh"),
        ("_wh", "Wh"),
        ("_kw", "kW"),
        ("_w", "W"),
        ("_a", "A"),
        ("_v", "V"),
        ("_pct", "%"),
        ("_deg", "deg"),
        ("_km", "km"),
        ("_m", "m"),
        ("_s", "s"),
        ("_kg", "kg"),
        ("_m2", "m²"),
        ("_hz", "Hz"),
        ("_mps3", "m/s³"),
        ("_utc_s", "s"),
        ("_whkm", "Wh/km"),
    ];
    SUFFIXES
        .iter()
        .filter(|(suffix, _)| name.ends_with(suffix))
        .max_by_key(|(suffix, _)| suffix.len())
        .map(|(_, unit)| *unit)
}

/// One column of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum TableColumn {
    /// float64.
    F64(Vec<Option<f64>>),
    /// int64.
    I64(Vec<Option<i64>>),
    /// boolean.
    Bool(Vec<Option<bool>>),
    /// UTF-8 text.
    Str(Vec<Option<String>>),
}

impl TableColumn {
    fn len(&self) -> usize {
        match self {
            TableColumn::F64(v) => v.len(),
            TableColumn::I64(v) => v.len(),
            TableColumn::Bool(v) => v.len(),
            TableColumn::Str(v) => v.len(),
        }
    }
}

/// A table of named columns, written as one Parquet file whose fields carry their unit (from
/// the column name, [`unit_of`]) as metadata: simulation steps, statistics, micro-trips,
/// cleaning reports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// `(name, values)`, in order.
    pub columns: Vec<(String, TableColumn)>,
}

impl Table {
    /// A table of one row per record: each scalar field of the serialized record (nested
    /// objects flattened with `_`: `dropped.no_3d_fix` → `dropped_no_3d_fix`) is a column, in
    /// the first record's field order; integers are int64, other numbers float64, a field
    /// missing or null in a record is null. Arrays inside a record are left out.
    pub fn from_records<T: serde::Serialize>(records: &[T]) -> Result<Table, TraceError> {
        use serde_json::Value;
        fn flat(prefix: &str, v: Node, out: &mut Vec<(String, Value)>) {
            match v {
                Node::Object(m) => {
                    for (k, v) in m {
                        let name = if prefix.is_empty() {
                            k
                        } else {
                            format!("{prefix}_{k}")
                        };
                        flat(&name, v, out);
                    }
                }
                Node::Skip => {}
                Node::Leaf(v) => out.push((prefix.to_string(), v)),
            }
        }
        let mut rows: Vec<HashMap<String, Value>> = Vec::with_capacity(records.len());
        let mut order: Vec<String> = Vec::new();
        for r in records {
            let v = serde_json::to_string(r)
                .and_then(|j| serde_json::from_str::<Node>(&j))
                .map_err(|e| TraceError::Parquet {
                    origin: "table".into(),
                    row: Some(rows.len() as u64 + 1),
                    column: None,
                    message: format!("cannot serialize: {e}"),
                })?;
            let mut cells = Vec::new();
            flat("", v, &mut cells);
            for (k, _) in &cells {
                if !order.contains(k) {
                    order.push(k.clone());
                }
            }
            rows.push(cells.into_iter().collect());
        }
        let mut t = Table::default();
        for name in order {
            let cells: Vec<Option<&Value>> = rows
                .iter()
                .map(|r| r.get(&name).filter(|v| !v.is_null()))
                .collect();
            let all = |f: &dyn Fn(&Value) -> bool| cells.iter().flatten().all(|v| f(v));
            let col = if all(&|v| v.is_i64() || v.is_u64()) {
                TableColumn::I64(cells.iter().map(|v| v.and_then(Value::as_i64)).collect())
            } else if all(&Value::is_number) {
                TableColumn::F64(cells.iter().map(|v| v.and_then(Value::as_f64)).collect())
            } else if all(&Value::is_boolean) {
                TableColumn::Bool(cells.iter().map(|v| v.and_then(Value::as_bool)).collect())
            } else {
                TableColumn::Str(
                    cells
                        .iter()
                        .map(|v| {
                            v.map(|v| match v {
                                Value::String(s) => s.clone(),
                                v => v.to_string(),
                            })
                        })
                        .collect(),
                )
            };
            t.columns.push((name, col));
        }
        Ok(t)
    }

    /// Writes the table as Parquet (Snappy), one row group per [`BATCH_ROWS`] rows.
    pub fn write_parquet<W: Write + Send>(&self, w: W) -> std::io::Result<W> {
        let rows = self.columns.first().map_or(0, |c| c.1.len());
        if let Some((n, _)) = self.columns.iter().find(|c| c.1.len() != rows) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("column `{n}` has a length other than the first column's {rows}"),
            ));
        }
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|(n, c)| {
                let dt = match c {
                    TableColumn::F64(_) => DataType::Float64,
                    TableColumn::I64(_) => DataType::Int64,
                    TableColumn::Bool(_) => DataType::Boolean,
                    TableColumn::Str(_) => DataType::Utf8,
                };
                let f = Field::new(n, dt, true);
                match unit_of(n) {
                    Some(u) => f.with_metadata(HashMap::from([("unit".into(), u.into())])),
                    None => f,
                }
            })
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|(_, c)| -> ArrayRef {
                match c {
                    TableColumn::F64(v) => Arc::new(Float64Array::from(v.clone())),
                    TableColumn::I64(v) => Arc::new(arrow_array::Int64Array::from(v.clone())),
                    TableColumn::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
                    TableColumn::Str(v) => Arc::new(arrow_array::StringArray::from(v.clone())),
                }
            })
            .collect();
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_row_count(Some(BATCH_ROWS))
            .build();
        let mut writer = ArrowWriter::try_new(w, schema.clone(), Some(props)).map_err(io)?;
        let batch = if arrays.is_empty() {
            RecordBatch::new_empty(schema)
        } else {
            RecordBatch::try_new(schema, arrays).map_err(io)?
        };
        writer.write(&batch).map_err(io)?;
        writer.into_inner().map_err(io)
    }
}

/// A serialized record with its fields in their declared order (serde_json's own map sorts
/// them).
enum Node {
    Object(Vec<(String, Node)>),
    Leaf(serde_json::Value),
    /// An array: not a column.
    Skip,
}

impl<'de> serde::Deserialize<'de> for Node {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Node;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_bool<E>(self, v: bool) -> Result<Node, E> {
                Ok(Node::Leaf(v.into()))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Node, E> {
                Ok(Node::Leaf(v.into()))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Node, E> {
                Ok(Node::Leaf(v.into()))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Node, E> {
                Ok(Node::Leaf(v.into()))
            }
            fn visit_str<E>(self, v: &str) -> Result<Node, E> {
                Ok(Node::Leaf(v.into()))
            }
            fn visit_unit<E>(self) -> Result<Node, E> {
                Ok(Node::Leaf(serde_json::Value::Null))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
                while a.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(Node::Skip)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
                let mut m = Vec::new();
                while let Some((k, v)) = a.next_entry::<String, Node>()? {
                    m.push((k, v));
                }
                Ok(Node::Object(m))
            }
        }
        d.deserialize_any(V)
    }
}

/// True when the file starts with Parquet's magic `PAR1`.
pub fn is_parquet(path: &Path) -> bool {
    use std::io::Read;
    let mut m = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut m))
        .is_ok()
        && &m == b"PAR1"
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Trace {
        let mut pts = Vec::new();
        for i in 0..5 {
            pts.push(TracePoint {
                lat_deg: 45.0 + 1e-5 * i as f64,
                lon_deg: -77.5,
                alt_m: (i != 2).then_some(296.0 + 0.125 * i as f64),
                filled: i == 3,
                segment: u32::from(i >= 3),
                grade: (i == 1).then_some(-0.025),
                fix_type: (i != 4).then_some(3),
                ..TracePoint::new(
                    if i >= 3 {
                        100.0 + i as f64
                    } else {
                        0.5 * i as f64
                    },
                    0.953 * i as f64,
                )
            });
        }
        pts[4].lat_deg = f64::NAN;
        pts[4].lon_deg = f64::NAN;
        Trace {
            name: "t".into(),
            start_utc_s: Some(1_700_000_000.25),
            step_s: None,
            points: pts,
        }
    }

    #[test]
    fn round_trip_keeps_every_column_exactly() {
        let t = sample();
        let bytes = t.write_parquet(Vec::new()).unwrap();
        let back = read_parquet_bytes("t", bytes).unwrap();
        // Each segment comes back as its own trace, as read_csv gives them.
        let want: Vec<Trace> = t
            .segment_traces()
            .into_iter()
            .map(|mut s| {
                s.step_s = crate::read::uniform_step(&s.points);
                s
            })
            .collect();
        assert_eq!(back, want);
        let all: Vec<TracePoint> = back.into_iter().flat_map(|t| t.points).collect();
        // Speed goes through km/h and back: 0.953·3 m/s ·3.6 /3.6 may differ from the input in
        // the last bit, not more.
        for (a, b) in all.iter().zip(&t.points) {
            assert!((a.speed_mps - b.speed_mps).abs() <= 1e-15 * b.speed_mps.max(1.0));
        }
        assert_eq!(all.len(), 5);
    }

    #[test]
    fn schema_has_the_csv_columns_and_their_units() {
        let s = arrow_schema(Columns::ALL);
        let names: Vec<&str> = s.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(names, Columns::ALL.header());
        let unit = |n: &str| {
            s.field_with_name(n)
                .unwrap()
                .metadata()
                .get("unit")
                .cloned()
        };
        assert_eq!(unit("time_s").as_deref(), Some("s"));
        assert_eq!(unit("speed_kmh").as_deref(), Some("km/h"));
        assert_eq!(unit("grade_pct").as_deref(), Some("%"));
        assert_eq!(unit("segment"), None);
        let cycle = arrow_schema(Columns::CYCLE);
        assert_eq!(cycle.fields().len(), 2);
    }

    #[test]
    fn a_table_of_records_is_typed_and_united_by_name() {
        #[derive(serde::Serialize)]
        struct Inner {
            no_fix: usize,
        }
        #[derive(serde::Serialize)]
        struct R {
            file: String,
            distance_m: f64,
            dropped: Inner,
            reason: Option<String>,
        }
        let t = Table::from_records(&[
            R {
                file: "a".into(),
                distance_m: 1.5,
                dropped: Inner { no_fix: 2 },
                reason: None,
            },
            R {
                file: "b".into(),
                distance_m: 3.0,
                dropped: Inner { no_fix: 0 },
                reason: Some("x".into()),
            },
        ])
        .unwrap();
        let names: Vec<&str> = t.columns.iter().map(|c| c.0.as_str()).collect();
        assert_eq!(names, ["file", "distance_m", "dropped_no_fix", "reason"]);
        assert_eq!(t.columns[1].1, TableColumn::F64(vec![Some(1.5), Some(3.0)]));
        assert_eq!(t.columns[2].1, TableColumn::I64(vec![Some(2), Some(0)]));
        assert_eq!(
            t.columns[3].1,
            TableColumn::Str(vec![None, Some("x".into())])
        );
        let bytes = t.write_parquet(Vec::new()).unwrap();
        let r = ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::from(bytes)).unwrap();
        let f = r.schema().field_with_name("distance_m").unwrap().clone();
        assert_eq!(f.metadata().get("unit").map(String::as_str), Some("m"));
        let rows: usize = r.build().unwrap().map(|b| b.unwrap().num_rows()).sum();
        assert_eq!(rows, 2);
        assert_eq!(unit_of("energy_regen_kwh"), Some("kWh"));
        assert_eq!(unit_of("start_utc_s"), Some("s"));
        assert_eq!(unit_of("gear"), None);
    }

    #[test]
    fn bad_values_name_the_row_and_column() {
        // Time going back in row 3 (1-based) within segment 0.
        let schema = Arc::new(arrow_schema(Columns::CYCLE));
        let batch = RecordBatch::try_new(
            schema.clone(),
            vec![
                Arc::new(Float64Array::from(vec![0.0, 1.0, 0.5])),
                Arc::new(Float64Array::from(vec![0.0, 10.0, 20.0])),
            ],
        )
        .unwrap();
        let mut w = ArrowWriter::try_new(Vec::new(), schema, None).unwrap();
        w.write(&batch).unwrap();
        let bytes = w.into_inner().unwrap();
        let e = read_parquet_bytes("x.parquet", bytes)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.parquet: row 3, column `time_s`"), "{e}");
        let e = read_parquet_bytes("y.parquet", b"PAR1 not really".to_vec())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("y.parquet: not a readable Parquet file"),
            "{e}"
        );
    }

    #[test]
    fn a_cut_file_is_an_error_not_a_panic() {
        let bytes = sample().write_parquet(Vec::new()).unwrap();
        for n in [0, 4, 8, bytes.len() / 2, bytes.len() - 1] {
            let mut b = bytes.clone();
            b.truncate(n);
            assert!(read_parquet_bytes("cut", b).is_err(), "cut at {n}");
        }
        // Scrambled bytes inside: an error or, where they land in values, a valid read.
        for i in (0..bytes.len()).step_by(7) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            let _ = read_parquet_bytes("scrambled", b);
        }
    }
}
