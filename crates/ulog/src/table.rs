//! Fields of several topics of a ULog on one time base: one aligned table instead of one CSV
//! per topic (the request of PX4/pyulog #60).
//!
//! Each [`Column`] follows one topic instance. At each time of the grid a column holds the
//! value of its topic's last sample (hold-last) or the straight line between the samples
//! around it (linear); where the topic has no sample close enough (its *max age*) the cell is
//! [`Cell::Empty`], never filled. A grid time that is a sample time gives that sample's value
//! exactly, printed as pyulog's `ulog2csv` prints it ([`Cell::csv`]).
//!
//! ```no_run
//! use drivecycle_ulog::table::{self, MethodChoice};
//! use drivecycle_ulog::{ReadOptions, TopicFilter, Ulog};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let bytes = std::fs::read("flight.ulg")?;
//! let specs = table::parse_specs("vehicle_gps_position.lat,sensor_accel.x")?;
//! let topics = TopicFilter::only(specs.iter().map(|s| s.topic.clone()));
//! let log = Ulog::parse_with(&bytes, "flight.ulg", &ReadOptions { topics })?;
//! let (mut cols, _) = table::columns(&log, "flight.ulg", &specs, MethodChoice::Auto, None)?;
//! let grid = table::grid(&cols, 10.0, None, None, "flight.ulg")?;
//! for k in 0..grid.rows {
//!     let t = grid.time_us(k);
//!     let row: Vec<String> = cols.iter_mut().map(|c| c.at(t).csv()).collect();
//!     println!("{t},{}", row.join(","));
//! }
//! # Ok(())
//! # }
//! ```

use crate::{pyfmt, BaseType, Dataset, Field, Ulog, Value};

/// More rows than this is a rate chosen by mistake (a day at 1 kHz is 86 million).
pub const MAX_ROWS: u64 = 100_000_000;

/// What can be wrong with a table request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// One item of the column list cannot be read.
    #[error("`{item}`: {message}")]
    Spec {
        /// The item as written.
        item: String,
        /// What is wrong with it.
        message: String,
    },
    /// The column list names nothing.
    #[error("-m names no topic")]
    NoSpecs,
    /// The topic has samples, but not of this instance.
    #[error("{origin}: topic `{topic}` has no instance {instance}; its instances: {}", .instances.join(", "))]
    NoInstance {
        /// The log's name.
        origin: String,
        /// The topic asked for.
        topic: String,
        /// The instance asked for.
        instance: u8,
        /// The instances it has.
        instances: Vec<String>,
    },
    /// The log has no sample of the topic.
    #[error("{origin}: no samples of topic `{topic}`{}", if .topics.is_empty() { String::new() } else { format!("; topics with samples: {}", list(.topics, 200)) })]
    NoTopic {
        /// The log's name.
        origin: String,
        /// The topic asked for.
        topic: String,
        /// The topics with samples (`name` or `name:N`), when known.
        topics: Vec<String>,
    },
    /// The topic has no field of that name.
    #[error("{origin}: topic `{topic}` has no field `{field}`; its fields: {}", list(.fields, 60))]
    NoField {
        /// The log's name.
        origin: String,
        /// The topic.
        topic: String,
        /// The field asked for.
        field: String,
        /// The fields it has.
        fields: Vec<String>,
    },
    /// Linear interpolation asked of a `char` array.
    #[error("`{column}` is text (a char array): it can only be held, not interpolated")]
    TextInterpolated {
        /// `topic.field`.
        column: String,
    },
    /// The same column asked for twice.
    #[error("column `{name}` is asked for twice in -m")]
    Duplicate {
        /// The column's name.
        name: String,
    },
    /// None of the chosen topics has a sample.
    #[error("{origin}: the chosen topics have no samples")]
    Empty {
        /// The log's name.
        origin: String,
    },
    /// The grid's end lies before its start.
    #[error("the table would end ({end_s} s) before it starts ({start_s} s)")]
    EndsBeforeStart {
        /// First grid time, s of the log clock.
        start_s: f64,
        /// Last allowed grid time, s of the log clock.
        end_s: f64,
    },
    /// More than [`MAX_ROWS`] rows.
    #[error("{span_s:.1} s at {rate_hz} Hz is {rows:.0} rows, more than {MAX_ROWS}; choose a lower --rate")]
    TooManyRows {
        /// The span of the grid, s.
        span_s: f64,
        /// Rows per second.
        rate_hz: f64,
        /// Rows it would take.
        rows: f64,
    },
}

/// How a column gets its value between samples.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Method {
    /// Straight line between the samples around each grid time.
    Linear,
    /// The last sample at or before each grid time.
    Hold,
}

impl Method {
    /// `linear` or `hold`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Linear => "linear",
            Method::Hold => "hold",
        }
    }
}

/// The method of the columns that do not name their own.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum MethodChoice {
    /// Linear for float and double fields, hold-last for integers, bools, chars and enums (a
    /// state is not interpolated).
    Auto,
    /// Linear for every numeric column.
    Linear,
    /// Hold-last for every column.
    Hold,
}

/// One requested item of the column list, before it is looked up.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub topic: String,
    pub multi_id: Option<u8>,
    pub field: Option<String>,
    pub method: Option<Method>,
}

/// Parses `TOPIC[:N][.FIELD][=METHOD],…`.
pub fn parse_specs(s: &str) -> Result<Vec<Spec>, TableError> {
    let mut out = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let bad = |message: String| TableError::Spec {
            item: item.to_string(),
            message,
        };
        let (body, method) = match item.rsplit_once('=') {
            Some((b, "linear")) => (b, Some(Method::Linear)),
            Some((b, "hold")) => (b, Some(Method::Hold)),
            Some((_, m)) => return Err(bad(format!("unknown method `{m}` (linear or hold)"))),
            None => (item, None),
        };
        let (topic, field) = match body.split_once('.') {
            Some((t, f)) if !f.is_empty() => (t, Some(f.to_string())),
            Some(_) => return Err(bad("nothing after the `.`".into())),
            None => (body, None),
        };
        let (topic, multi_id) = match topic.split_once(':') {
            Some((t, n)) => match n.parse::<u8>() {
                Ok(n) => (t, Some(n)),
                Err(e) => return Err(bad(format!("instance `{n}` is not a number 0–255: {e}"))),
            },
            None => (topic, None),
        };
        if topic.is_empty() {
            return Err(bad("no topic name".into()));
        }
        out.push(Spec {
            topic: topic.to_string(),
            multi_id,
            field,
            method,
        });
    }
    if out.is_empty() {
        return Err(TableError::NoSpecs);
    }
    Ok(out)
}

/// What a column reads from each sample.
#[derive(Clone)]
enum Source {
    /// One primitive field.
    Scalar(Field),
    /// A `char` array, as one text (up to its first NUL), as `ulog2csv` joins it.
    Text(Vec<Field>),
}

/// What a column's cells hold, for a typed output (Parquet).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ColumnKind {
    /// Text ([`Cell::Text`]).
    Text,
    /// Whole numbers: an integer, bool, char or enum field held, never interpolated.
    Integer,
    /// Floating-point numbers (a float field, or any field interpolated).
    Float,
}

/// One output column.
pub struct Column<'d, 'a> {
    name: String,
    ds: &'d Dataset<'a>,
    source: Source,
    method: Method,
    max_age_us: u64,
    /// Sample indices in time order, when the log's order is not (a damaged timestamp).
    order: Option<Vec<u32>>,
    /// Position in time order of the last sample at or before the current grid time, plus 1
    /// (0: none yet).
    next: usize,
}

/// What a column is, for a sidecar description of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnInfo {
    /// `topic.field`, or `topic:N.field` for instance N > 0.
    pub name: String,
    pub topic: String,
    pub multi_id: u8,
    pub field: String,
    /// The field's C type (`float`, `uint8_t`, `char[]`, …).
    pub type_name: &'static str,
    pub method: Method,
    pub max_age_s: f64,
    pub samples: usize,
    pub median_interval_s: Option<f64>,
    /// The topic's samples were not in time order in the log and were sorted by timestamp.
    pub reordered: bool,
}

impl<'d, 'a> Column<'d, 'a> {
    /// The column's name (see [`ColumnInfo::name`]).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The column's method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// What its cells hold.
    pub fn kind(&self) -> ColumnKind {
        match (&self.source, self.method) {
            (Source::Text(_), _) => ColumnKind::Text,
            (Source::Scalar(f), Method::Hold) if !f.ty.is_float() => ColumnKind::Integer,
            _ => ColumnKind::Float,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ds.len()
    }

    /// True when the topic has no sample.
    pub fn is_empty(&self) -> bool {
        self.ds.is_empty()
    }

    fn index(&self, k: usize) -> usize {
        match &self.order {
            Some(o) => o.get(k).map_or(usize::MAX, |&i| i as usize),
            None => k,
        }
    }

    /// The time of the `k`-th sample in time order, µs.
    pub fn time(&self, k: usize) -> Option<u64> {
        let r = self.ds.row(self.index(k))?;
        Some(self.ds.layout.timestamp(r))
    }

    fn value(&self, k: usize) -> Option<Value> {
        let Source::Scalar(f) = &self.source else {
            return None;
        };
        self.ds.layout.value(f, self.ds.row(self.index(k))?)
    }

    fn text(&self, k: usize) -> Option<String> {
        let Source::Text(fs) = &self.source else {
            return None;
        };
        let row = self.ds.row(self.index(k))?;
        let mut s = String::new();
        for f in fs {
            match row.get(f.offset) {
                Some(0) | None => break,
                Some(&b) => s.push(b as char),
            }
        }
        Some(s)
    }

    /// The cell at grid time `t` (µs); grid times must come in increasing order.
    pub fn at(&mut self, t: u64) -> Cell {
        while self.next < self.len() && self.time(self.next).is_some_and(|s| s <= t) {
            self.next += 1;
        }
        let Some(k) = self.next.checked_sub(1) else {
            return Cell::Empty;
        };
        let Some(t0) = self.time(k) else {
            return Cell::Empty;
        };
        if matches!(self.source, Source::Text(_)) {
            return match self.text(k) {
                Some(s) if t - t0 <= self.max_age_us => Cell::Text(s),
                _ => Cell::Empty,
            };
        }
        let Some(v0) = self.value(k) else {
            return Cell::Empty;
        };
        if t == t0 {
            return Cell::Sample(v0);
        }
        match self.method {
            Method::Hold if t - t0 <= self.max_age_us => Cell::Sample(v0),
            Method::Hold => Cell::Empty,
            Method::Linear => {
                let (Some(t1), Some(v1)) = (self.time(k + 1), self.value(k + 1)) else {
                    return Cell::Empty;
                };
                if t1 - t0 > self.max_age_us {
                    return Cell::Empty;
                }
                let (a, b) = (v0.as_f64(), v1.as_f64());
                let w = (t - t0) as f64 / (t1 - t0) as f64;
                Cell::Interpolated(a + (b - a) * w)
            }
        }
    }
}

/// One cell of the table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// No sample within the max age.
    Empty,
    /// A logged value (at its sample time, or held).
    Sample(Value),
    /// Between two samples.
    Interpolated(f64),
    /// A `char` array's text.
    Text(String),
}

impl Cell {
    /// The cell as `ulog2csv` prints values (empty for [`Cell::Empty`]).
    pub fn csv(&self) -> String {
        match self {
            Cell::Empty => String::new(),
            Cell::Sample(v) => pyfmt::np_value(*v),
            Cell::Interpolated(x) => pyfmt::py_float(*x),
            Cell::Text(s) => s.clone(),
        }
    }
}

fn type_name(s: &Source) -> &'static str {
    match s {
        Source::Scalar(f) => f.ty.c_name(),
        Source::Text(_) => "char[]",
    }
}

/// The median of the positive intervals between a dataset's samples, µs.
fn median_interval_us(ts: &[u64]) -> Option<u64> {
    let mut d: Vec<u64> = ts
        .windows(2)
        .filter_map(|w| w[1].checked_sub(w[0]))
        .filter(|&d| d > 0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    Some(*d.select_nth_unstable(mid).1)
}

/// `name[i]` split into (`name`, i).
fn array_base(name: &str) -> Option<&str> {
    let inner = name.strip_suffix(']')?;
    let open = inner.rfind('[')?;
    inner.get(open + 1..)?.parse::<usize>().ok()?;
    inner.get(..open)
}

/// The sources a field request stands for in `ds`: the field itself, or every element of an
/// array or member of a nested type named without an index; `char` arrays as one text.
fn sources(ds: &Dataset<'_>, field: Option<&str>) -> Vec<(String, Source)> {
    let wanted = |n: &str| match field {
        None => n != "timestamp" && !n.starts_with("_padding") && !n.contains("._padding"),
        Some(f) => {
            n == f
                || (n.starts_with(f)
                    && matches!(n.as_bytes().get(f.len()), Some(b'[') | Some(b'.'))
                    && !n.contains("_padding"))
        }
    };
    let mut out: Vec<(String, Source)> = Vec::new();
    for f in ds.fields().iter().filter(|f| wanted(&f.name)) {
        match array_base(&f.name) {
            Some(base) if f.ty == BaseType::Char => match out.iter_mut().find(|(n, _)| n == base) {
                Some((_, Source::Text(v))) => v.push(f.clone()),
                _ => out.push((base.to_string(), Source::Text(vec![f.clone()]))),
            },
            _ => out.push((f.name.clone(), Source::Scalar(f.clone()))),
        }
    }
    out
}

/// At most `max` items, comma-separated, then how many in all.
fn list(items: &[String], max: usize) -> String {
    match items.get(..max) {
        Some(head) if items.len() > max => {
            format!("{}, … ({} in all)", head.join(", "), items.len())
        }
        _ => items.join(", "),
    }
}

/// The topics of `u` with samples, as `name` or `name:N`, in the log's order.
pub fn topic_names(u: &Ulog<'_>) -> Vec<String> {
    let mut names: Vec<String> = u
        .datasets
        .iter()
        .map(|d| match d.multi_id {
            0 => d.name.clone(),
            n => format!("{}:{n}", d.name),
        })
        .collect();
    names.dedup();
    names
}

/// The columns for `specs` in the log `u` (named `origin` in errors), with a description of
/// each. `max_age_s`: every column's max age; `None`: twice its topic's median interval, so
/// one lost sample is bridged and a longer silence shows as empty cells.
pub fn columns<'d, 'a>(
    u: &'d Ulog<'a>,
    origin: &str,
    specs: &[Spec],
    method: MethodChoice,
    max_age_s: Option<f64>,
) -> Result<(Vec<Column<'d, 'a>>, Vec<ColumnInfo>), TableError> {
    let mut cols = Vec::new();
    let mut infos: Vec<ColumnInfo> = Vec::new();
    for s in specs {
        let inst = s.multi_id.unwrap_or(0);
        let Some(ds) = u.dataset(&s.topic, inst) else {
            let instances: Vec<String> = u
                .datasets
                .iter()
                .filter(|d| d.name == s.topic)
                .map(|d| d.multi_id.to_string())
                .collect();
            if !instances.is_empty() {
                return Err(TableError::NoInstance {
                    origin: origin.to_string(),
                    topic: s.topic.clone(),
                    instance: inst,
                    instances,
                });
            }
            return Err(TableError::NoTopic {
                origin: origin.to_string(),
                topic: s.topic.clone(),
                topics: Vec::new(),
            });
        };
        let found = sources(ds, s.field.as_deref());
        if found.is_empty() {
            return Err(TableError::NoField {
                origin: origin.to_string(),
                topic: s.topic.clone(),
                field: s.field.clone().unwrap_or_default(),
                fields: sources(ds, None).into_iter().map(|(n, _)| n).collect(),
            });
        }
        let ts: Vec<u64> = ds.timestamps().collect();
        let order = if ts.windows(2).all(|w| w[0] <= w[1]) {
            None
        } else {
            let mut o: Vec<u32> = (0..ts.len() as u32).collect();
            o.sort_by_key(|&i| ts.get(i as usize).copied().unwrap_or(u64::MAX));
            Some(o)
        };
        let sorted: Vec<u64> = match &order {
            Some(o) => o
                .iter()
                .filter_map(|&i| ts.get(i as usize).copied())
                .collect(),
            None => ts,
        };
        let median = median_interval_us(&sorted);
        let max_age_us = match max_age_s {
            Some(a) => (a * 1e6).round() as u64,
            None => median.map_or(0, |m| m.saturating_mul(2)),
        };
        for (field, source) in found {
            let method = s.method.unwrap_or(match (method, &source) {
                (_, Source::Text(_)) => Method::Hold,
                (MethodChoice::Linear, _) => Method::Linear,
                (MethodChoice::Hold, _) => Method::Hold,
                (MethodChoice::Auto, Source::Scalar(f)) if f.ty.is_float() => Method::Linear,
                (MethodChoice::Auto, _) => Method::Hold,
            });
            if method == Method::Linear && matches!(source, Source::Text(_)) {
                return Err(TableError::TextInterpolated {
                    column: format!("{}.{field}", s.topic),
                });
            }
            let name = match inst {
                0 => format!("{}.{field}", s.topic),
                n => format!("{}:{n}.{field}", s.topic),
            };
            if infos.iter().any(|i| i.name == name) {
                return Err(TableError::Duplicate { name });
            }
            infos.push(ColumnInfo {
                name: name.clone(),
                topic: s.topic.clone(),
                multi_id: inst,
                field: field.clone(),
                type_name: type_name(&source),
                method,
                max_age_s: max_age_us as f64 / 1e6,
                samples: ds.len(),
                median_interval_s: median.map(|m| m as f64 / 1e6),
                reordered: order.is_some(),
            });
            cols.push(Column {
                name,
                ds,
                source,
                method,
                max_age_us,
                order: order.clone(),
                next: 0,
            });
        }
    }
    Ok((cols, infos))
}

/// The table's time base: `rows` times from `start_us` at `rate_hz`, at whole microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub start_us: u64,
    pub rows: u64,
    pub rate_hz: f64,
}

impl Grid {
    /// The time of row `k`, µs of the log clock.
    pub fn time_us(&self, k: u64) -> u64 {
        self.start_us + (k as f64 * 1e6 / self.rate_hz).round() as u64
    }

    /// The time of row `k` from the first row, s.
    pub fn time_s(&self, k: u64) -> f64 {
        (self.time_us(k) - self.start_us) as f64 / 1e6
    }
}

/// The grid at `rate_hz` (> 0) from `start_us` (default: the first sample of the columns) to
/// no later than `end_us` (default: their last sample).
pub fn grid(
    cols: &[Column<'_, '_>],
    rate_hz: f64,
    start_us: Option<u64>,
    end_us: Option<u64>,
    origin: &str,
) -> Result<Grid, TableError> {
    let first = cols.iter().filter_map(|c| c.time(0)).min();
    let last = cols
        .iter()
        .filter_map(|c| c.len().checked_sub(1).and_then(|k| c.time(k)))
        .max();
    let (Some(first), Some(last)) = (first, last) else {
        return Err(TableError::Empty {
            origin: origin.to_string(),
        });
    };
    let start = start_us.unwrap_or(first);
    let end = end_us.unwrap_or(last);
    if end < start {
        return Err(TableError::EndsBeforeStart {
            start_s: start as f64 / 1e6,
            end_s: end as f64 / 1e6,
        });
    }
    let span_s = (end - start) as f64 / 1e6;
    let rows_f = (span_s * rate_hz).floor() + 1.0;
    if rows_f > MAX_ROWS as f64 {
        return Err(TableError::TooManyRows {
            span_s,
            rate_hz,
            rows: rows_f,
        });
    }
    let g = Grid {
        start_us: start,
        rows: rows_f as u64,
        rate_hz,
    };
    // The last grid time may round past `end` by less than a microsecond's rounding.
    let rows = (0..g.rows)
        .rev()
        .find(|&k| g.time_us(k) <= end)
        .map_or(1, |k| k + 1);
    Ok(Grid { rows, ..g })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_topic_instance_field_and_method() {
        let s = parse_specs("vehicle_gps_position.lat, sensor_accel:1.x=hold,esc_status.esc[0].esc_rpm,actuator_outputs:2=linear").unwrap();
        assert_eq!(
            s,
            [
                Spec {
                    topic: "vehicle_gps_position".into(),
                    multi_id: None,
                    field: Some("lat".into()),
                    method: None
                },
                Spec {
                    topic: "sensor_accel".into(),
                    multi_id: Some(1),
                    field: Some("x".into()),
                    method: Some(Method::Hold)
                },
                Spec {
                    topic: "esc_status".into(),
                    multi_id: None,
                    field: Some("esc[0].esc_rpm".into()),
                    method: None
                },
                Spec {
                    topic: "actuator_outputs".into(),
                    multi_id: Some(2),
                    field: None,
                    method: Some(Method::Linear)
                },
            ]
        );
        assert!(parse_specs("a:x.y").is_err());
        assert!(parse_specs("a.b=cubic").is_err());
        assert!(parse_specs(",").is_err());
        assert!(parse_specs(".x").is_err());
    }

    #[test]
    fn median_interval_ignores_repeats() {
        // Intervals 10, 0, 10, 30 → positive ones 10, 10, 30 → median 10.
        assert_eq!(median_interval_us(&[0, 10, 10, 20, 50]), Some(10));
        assert_eq!(median_interval_us(&[5]), None);
    }

    #[test]
    fn array_base_splits_an_index() {
        assert_eq!(array_base("accel[2]"), Some("accel"));
        assert_eq!(array_base("esc[0].esc_rpm"), None);
        assert_eq!(array_base("x[a]"), None);
    }

    #[test]
    fn list_cuts_long_lists() {
        let v: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        assert_eq!(list(&v, 2), "a, b, … (3 in all)");
        assert_eq!(list(&v, 3), "a, b, c");
    }
}
