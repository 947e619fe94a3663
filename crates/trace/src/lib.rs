//! The clean time–speed trace every log ends as, defined once: the [`Trace`] and [`TracePoint`]
//! types, the CSV columns that store them ([`Columns`]), one incremental writer
//! ([`TraceWriter`]) and one reader ([`TraceReader`], [`read_csv`]).
//!
//! The CSV columns, in this order (a writer may leave optional ones out; a reader accepts any
//! order and ignores columns it does not know):
//!
//! | column | meaning | in [`TracePoint`] |
//! |---|---|---|
//! | `time_s` | time, s (required) | `time_s` |
//! | `speed_kmh` | ground speed, km/h (required; a reader also takes `speed_mps`) | `speed_mps` |
//! | `segment` | segment number (absent: 0) | `segment` |
//! | `lat_deg`, `lon_deg` | WGS 84 position, degrees (empty: none) | `lat_deg`, `lon_deg` (NaN: none) |
//! | `altitude_m` | altitude, m (empty: none) | `alt_m` |
//! | `grade_pct` | road grade, % (empty: none) | `grade` (a fraction) |
//! | `fix_type` | receiver fix type, PX4's numbering (empty: none) | `fix_type` |
//! | `filled` | `1` when the sample was filled in, not measured (absent: 0) | `filled` |
//!
//! Each run of rows with the same `segment` is a segment: a stretch of continuous logging. The
//! time between two segments is silence, never driving, so [`read_csv`] gives each segment as a
//! [`Trace`] of its own.
//!
//! The same columns, with their units as field metadata, make the Parquet form (feature
//! `parquet`: `Trace::write_parquet`, `read_parquet_path`); [`read_path`] reads either.
//!
//! The types hold no CSV detail (units are SI inside, absent values are `None` or NaN, the
//! column set is [`Columns`]), so a columnar form such as Parquet can be another writer and
//! reader over the same types, one nullable column per CSV column.
#![forbid(unsafe_code)]

mod error;
#[cfg(feature = "parquet")]
mod parquet;
mod read;
mod rows;
mod write;

pub use error::{ColumnRef, TraceError};
#[cfg(feature = "parquet")]
pub use parquet::{
    arrow_schema, is_parquet, read_parquet_bytes, read_parquet_path, unit_of, Table, TableColumn,
    NAME_KEY, START_UTC_KEY,
};
pub use read::{is_trace_csv, is_trace_csv_from, read_csv, read_csv_path, TraceReader};
pub use write::TraceWriter;

/// True when the path names a Parquet file by its extension (`.parquet`).
pub fn is_parquet_path(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))
}

/// Reads a trace file of either form: Parquet when the name ends in `.parquet`, else CSV
/// ([`read_csv_path`]). Without the `parquet` feature a Parquet file is an error saying so.
pub fn read_path(path: &std::path::Path) -> Result<Vec<Trace>, TraceError> {
    if !is_parquet_path(path) {
        return read_csv_path(path);
    }
    #[cfg(feature = "parquet")]
    return read_parquet_path(path);
    #[cfg(not(feature = "parquet"))]
    Err(no_parquet(path))
}

/// [`read_path`] on a file's bytes already in memory, `path` naming them.
pub fn read_bytes(path: &std::path::Path, data: &[u8]) -> Result<Vec<Trace>, TraceError> {
    if !is_parquet_path(path) {
        return read_csv(path.display().to_string(), data);
    }
    #[cfg(feature = "parquet")]
    return read_parquet_bytes(path.display().to_string(), data.to_vec());
    #[cfg(not(feature = "parquet"))]
    Err(no_parquet(path))
}

#[cfg(not(feature = "parquet"))]
fn no_parquet(path: &std::path::Path) -> TraceError {
    TraceError::Parquet {
        origin: path.display().to_string(),
        row: None,
        column: None,
        message: "this build of drivecycle has no Parquet support (feature `parquet`)".into(),
    }
}

/// km/h in one m/s (exact).
pub const KMH_PER_MPS: f64 = 3.6;

/// One sample of a trace. SI units.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct TracePoint {
    /// Time, s: since the trace's first sample for a trace from `ingest`; a cycle's own clock
    /// otherwise.
    pub time_s: f64,
    /// Ground speed, m/s, ≥ 0.
    pub speed_mps: f64,
    /// Latitude, degrees north (WGS 84); NaN when the sample has no position (a drive cycle).
    pub lat_deg: f64,
    /// Longitude, degrees east (WGS 84); NaN when the sample has no position.
    pub lon_deg: f64,
    /// Altitude, m, where the source has one (column `altitude_m`).
    pub alt_m: Option<f64>,
    /// True when no fix lies within half a step of this sample: the value was filled in
    /// (interpolated across a gap, or zero speed across an idle gap), not measured.
    pub filled: bool,
    /// Segment number, from 0: the trace is split where the logger was silent too long.
    pub segment: u32,
    /// Road grade, rise over run (0.05 is 5 %), where the source gives one (column `grade_pct`).
    pub grade: Option<f64>,
    /// The receiver's fix type with PX4's numbering (0–1 none, 2 = 2D, 3 = 3D, 4 = DGPS/SBAS,
    /// 5 = RTK float, 6 = RTK fixed), where the source says.
    pub fix_type: Option<u8>,
}

impl TracePoint {
    /// A sample with only time (s) and speed (m/s): no position, altitude, grade or fix type,
    /// measured, in segment 0.
    pub fn new(time_s: f64, speed_mps: f64) -> Self {
        TracePoint {
            time_s,
            speed_mps,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            alt_m: None,
            filled: false,
            segment: 0,
            grade: None,
            fix_type: None,
        }
    }

    /// The position `(lat_deg, lon_deg)`, when the sample has one.
    pub fn position(&self) -> Option<(f64, f64)> {
        (self.lat_deg.is_finite() && self.lon_deg.is_finite())
            .then_some((self.lat_deg, self.lon_deg))
    }
}

/// Equal when every field is; two samples without a position (NaN latitude and longitude) are
/// equal in that respect, so a trace read back from its CSV compares equal to the one written.
impl PartialEq for TracePoint {
    fn eq(&self, o: &Self) -> bool {
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        self.time_s == o.time_s
            && self.speed_mps == o.speed_mps
            && same(self.lat_deg, o.lat_deg)
            && same(self.lon_deg, o.lon_deg)
            && self.alt_m == o.alt_m
            && self.filled == o.filled
            && self.segment == o.segment
            && self.grade == o.grade
            && self.fix_type == o.fix_type
    }
}

/// A time–speed trace, on a uniform step or on the kept fixes themselves.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Trace {
    /// What it is: the track's name (file, topic, vehicle, trip).
    pub name: String,
    /// UTC of `time_s = 0` as Unix seconds, when the source gave wall-clock time. The CSV form
    /// does not carry it (a reader gives `None`).
    pub start_utc_s: Option<f64>,
    /// The uniform step, s; `None` when the samples are not evenly spaced. A reader finds it
    /// from the times of each segment.
    pub step_s: Option<f64>,
    /// The samples, time strictly increasing within each segment.
    pub points: Vec<TracePoint>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Sample times, s.
    pub fn time_s(&self) -> Vec<f64> {
        self.points.iter().map(|p| p.time_s).collect()
    }

    /// Speeds, m/s.
    pub fn speed_mps(&self) -> Vec<f64> {
        self.points.iter().map(|p| p.speed_mps).collect()
    }

    /// The segments, in order, each a run of samples with the same `segment` number.
    pub fn segments(&self) -> impl Iterator<Item = &[TracePoint]> {
        self.points.chunk_by(|a, b| a.segment == b.segment)
    }

    /// Each segment as a trace of its own, times and segment numbers as they are: what
    /// [`read_csv`] gives for the trace's CSV. Named `NAME segment K` when there are several.
    pub fn segment_traces(&self) -> Vec<Trace> {
        let several = self.segments().nth(1).is_some();
        self.segments()
            .map(|s| Trace {
                name: segment_name(&self.name, s.first().map_or(0, |p| p.segment), several),
                start_utc_s: self.start_utc_s,
                step_s: self.step_s,
                points: s.to_vec(),
            })
            .collect()
    }

    /// Each segment as a trace of its own, its time starting at 0 (and `start_utc_s` moved to
    /// match), segment number 0: stand-alone drives for tools that read a trace as continuous.
    pub fn split_segments(&self) -> Vec<Trace> {
        self.segments()
            .map(|s| {
                let t0 = s.first().map_or(0.0, |p| p.time_s);
                Trace {
                    name: format!(
                        "{} segment {}",
                        self.name,
                        s.first().map_or(0, |p| p.segment)
                    ),
                    start_utc_s: self.start_utc_s.map(|u| u + t0),
                    step_s: self.step_s,
                    points: s
                        .iter()
                        .map(|p| TracePoint {
                            time_s: p.time_s - t0,
                            segment: 0,
                            ..*p
                        })
                        .collect(),
                }
            })
            .collect()
    }

    /// Time covered by the segments (the silent time between segments is not counted), s.
    pub fn duration_s(&self) -> f64 {
        self.segments()
            .map(|s| match (s.first(), s.last()) {
                (Some(a), Some(b)) => b.time_s - a.time_s,
                _ => 0.0,
            })
            .sum()
    }

    /// Trapezoidal integral of speed within each segment, m.
    pub fn distance_m(&self) -> f64 {
        self.segments().map(segment_distance_m).sum()
    }

    /// Writes the trace as CSV with every column of the schema ([`Columns::ALL`]), whatever the
    /// samples hold: the file `drivecycle ingest` writes.
    pub fn write_csv(&self, w: impl std::io::Write) -> std::io::Result<()> {
        self.write_csv_columns(Columns::ALL, w)
    }

    /// Writes the trace as CSV with the given columns.
    pub fn write_csv_columns(
        &self,
        columns: Columns,
        w: impl std::io::Write,
    ) -> std::io::Result<()> {
        let mut tw = TraceWriter::new(w, columns)?;
        for p in &self.points {
            tw.write(p)?;
        }
        tw.finish().map(drop)
    }

    /// The columns the samples need: `segment` when there is more than one segment or a number
    /// other than 0, and each optional column that some sample has a value for.
    pub fn columns_used(&self) -> Columns {
        let any = |f: &dyn Fn(&TracePoint) -> bool| self.points.iter().any(f);
        Columns {
            segment: any(&|p| p.segment != 0),
            position: any(&|p| p.position().is_some()),
            altitude: any(&|p| p.alt_m.is_some()),
            grade: any(&|p| p.grade.is_some()),
            fix_type: any(&|p| p.fix_type.is_some()),
            filled: any(&|p| p.filled),
        }
    }
}

/// A segment's trace name: the trace's own when it is the only segment.
pub(crate) fn segment_name(name: &str, segment: u32, several: bool) -> String {
    if several {
        format!("{name} segment {segment}")
    } else {
        name.to_string()
    }
}

/// Trapezoidal integral of speed over one run of samples, m.
pub fn segment_distance_m(s: &[TracePoint]) -> f64 {
    s.windows(2)
        .map(|w| (w[1].time_s - w[0].time_s) * 0.5 * (w[0].speed_mps + w[1].speed_mps))
        .sum()
}

/// Which optional columns a CSV holds (`time_s` and `speed_kmh` always are there).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Columns {
    /// `segment`.
    pub segment: bool,
    /// `lat_deg` and `lon_deg`.
    pub position: bool,
    /// `altitude_m`.
    pub altitude: bool,
    /// `grade_pct`.
    pub grade: bool,
    /// `fix_type`.
    pub fix_type: bool,
    /// `filled`.
    pub filled: bool,
}

impl Columns {
    /// Every column of the schema.
    pub const ALL: Columns = Columns {
        segment: true,
        position: true,
        altitude: true,
        grade: true,
        fix_type: true,
        filled: true,
    };

    /// Only `time_s,speed_kmh`: a plain drive cycle.
    pub const CYCLE: Columns = Columns {
        segment: false,
        position: false,
        altitude: false,
        grade: false,
        fix_type: false,
        filled: false,
    };

    /// The header row for these columns, in the schema's order.
    pub fn header(&self) -> Vec<&'static str> {
        let mut h = vec!["time_s", "speed_kmh"];
        let opt = [
            (self.segment, &["segment"][..]),
            (self.position, &["lat_deg", "lon_deg"][..]),
            (self.altitude, &["altitude_m"][..]),
            (self.grade, &["grade_pct"][..]),
            (self.fix_type, &["fix_type"][..]),
            (self.filled, &["filled"][..]),
        ];
        for (on, names) in opt {
            if on {
                h.extend_from_slice(names);
            }
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(t: f64, v: f64, seg: u32) -> TracePoint {
        TracePoint {
            lat_deg: 45.0,
            lon_deg: -77.5,
            alt_m: (seg == 0).then_some(296.0),
            filled: t == 1.0,
            segment: seg,
            ..TracePoint::new(t, v)
        }
    }

    #[test]
    fn distance_and_duration_skip_the_silence_between_segments() {
        // Segment 0: 0→10 m/s over 2 s = 10 m; segment 1: 10 m/s for 1 s = 10 m. The 98 s
        // between them count for neither.
        let t = Trace {
            name: "t".into(),
            points: vec![
                pt(0.0, 0.0, 0),
                pt(1.0, 5.0, 0),
                pt(2.0, 10.0, 0),
                pt(100.0, 10.0, 1),
                pt(101.0, 10.0, 1),
            ],
            ..Trace::default()
        };
        assert_eq!(t.segments().count(), 2);
        let parts = t.split_segments();
        assert_eq!(parts[1].time_s(), vec![0.0, 1.0]);
        assert_eq!(parts[1].points[0].segment, 0);
        assert!((parts[0].distance_m() + parts[1].distance_m() - t.distance_m()).abs() < 1e-12);
        assert!((t.distance_m() - 20.0).abs() < 1e-12);
        assert!((t.duration_s() - 3.0).abs() < 1e-12);
        assert_eq!(
            t.columns_used(),
            Columns {
                grade: false,
                fix_type: false,
                ..Columns::ALL
            }
        );
        let kept = t.segment_traces();
        assert_eq!(kept[1].name, "t segment 1");
        assert_eq!(kept[1].time_s(), vec![100.0, 101.0]);
    }

    #[test]
    fn csv_has_the_documented_columns_and_empty_missing_values() {
        let mut b = pt(1.0, 12.5, 1);
        b.lat_deg = f64::NAN;
        b.grade = Some(-0.025);
        b.fix_type = Some(3);
        let t = Trace {
            points: vec![pt(0.0, 10.0, 0), b],
            ..Trace::default()
        };
        let mut out = Vec::new();
        t.write_csv(&mut out).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert_eq!(
            s,
            "time_s,speed_kmh,segment,lat_deg,lon_deg,altitude_m,grade_pct,fix_type,filled\n\
             0,36,0,45,-77.5,296,,,0\n\
             1,45,1,,,,-2.5,3,1\n"
        );
    }
}
