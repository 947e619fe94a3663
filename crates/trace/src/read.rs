use std::collections::BTreeSet;
use std::io::Read;
use std::path::Path;

use crate::rows::Rows;
use crate::{segment_name, ColumnRef, Columns, Trace, TraceError, TracePoint, KMH_PER_MPS};

/// Where each known column sits in the file (0-based), and how speed is scaled to m/s.
#[derive(Debug, Clone, Copy)]
struct Layout {
    time: usize,
    speed: usize,
    /// Divisor from the file's speed unit to m/s (a division, not a reciprocal's product, so
    /// a value written from m/s reads back to the same bits).
    speed_per_mps: f64,
    segment: Option<usize>,
    lat: Option<usize>,
    lon: Option<usize>,
    altitude: Option<usize>,
    grade: Option<usize>,
    fix_type: Option<usize>,
    filled: Option<usize>,
}

/// Reads a trace CSV row by row, each row checked against the schema: a streaming reader that
/// holds one row at a time. Every error names the input, the 1-based line and the column.
///
/// Accepts any column order, `speed_mps` in place of `speed_kmh`, `alt_m` (written by
/// drivecycle before 0.2) for `altitude_m`, `#` comment lines, a UTF-8 byte-order mark, CRLF or
/// LF line ends and cells padded with spaces; other columns are ignored.
pub struct TraceReader<R: Read> {
    origin: String,
    rows: Rows<R>,
    headers: Vec<String>,
    layout: Layout,
    line: u64,
    /// Segment and time of the last row.
    last: Option<(u32, f64)>,
    /// Segments already finished.
    done: BTreeSet<u32>,
}

impl<R: Read> TraceReader<R> {
    /// Reads and checks the header. `origin` names the input in errors (a file path).
    pub fn new(origin: impl Into<String>, rdr: R) -> Result<Self, TraceError> {
        let origin = origin.into();
        let mut rows = Rows::new(rdr);
        let perr = |line: u64, message: String| TraceError::Parse {
            origin: origin.clone(),
            line,
            column: None,
            message,
        };
        let Some(hline) = rows.next_row().map_err(|e| perr(e.line, e.message))? else {
            return Err(perr(
                1,
                "the file is empty; expected a header with `time_s` and `speed_kmh`".into(),
            ));
        };
        let headers = rows.cells().to_vec();
        let col = |name: &str| headers.iter().position(|h| h == name);
        let shown = || headers.join(",");
        let time = col("time_s").ok_or_else(|| {
            perr(
                hline,
                format!("expected a `time_s` column; the header is `{}`", shown()),
            )
        })?;
        let (speed, speed_per_mps) = match (col("speed_kmh"), col("speed_mps")) {
            (Some(c), _) => (c, KMH_PER_MPS),
            (None, Some(c)) => (c, 1.0),
            _ => {
                return Err(perr(
                    hline,
                    format!(
                        "expected a `speed_kmh` or `speed_mps` column; the header is `{}`",
                        shown()
                    ),
                ))
            }
        };
        let (lat, lon) = (col("lat_deg"), col("lon_deg"));
        if lat.is_some() != lon.is_some() {
            return Err(perr(
                hline,
                "`lat_deg` and `lon_deg` come together; the header has only one of them".into(),
            ));
        }
        let layout = Layout {
            time,
            speed,
            speed_per_mps,
            segment: col("segment"),
            lat,
            lon,
            altitude: col("altitude_m").or_else(|| col("alt_m")),
            grade: col("grade_pct"),
            fix_type: col("fix_type"),
            filled: col("filled"),
        };
        Ok(TraceReader {
            origin,
            rows,
            headers,
            layout,
            line: hline,
            last: None,
            done: BTreeSet::new(),
        })
    }

    /// The input's name, as given.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The optional columns the file holds.
    pub fn columns(&self) -> Columns {
        let l = &self.layout;
        Columns {
            segment: l.segment.is_some(),
            position: l.lat.is_some(),
            altitude: l.altitude.is_some(),
            grade: l.grade.is_some(),
            fix_type: l.fix_type.is_some(),
            filled: l.filled.is_some(),
        }
    }

    /// The 1-based line of the last row read (the header's before the first).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The next sample, `None` at the end of the file.
    pub fn next_point(&mut self) -> Result<Option<TracePoint>, TraceError> {
        let row = self.rows.next_row().map_err(|e| TraceError::Parse {
            origin: self.origin.clone(),
            line: e.line,
            column: None,
            message: e.message,
        })?;
        let Some(line) = row else {
            return Ok(None);
        };
        self.line = line;
        let p = self.parse_row()?;
        Ok(Some(p))
    }

    fn err(&self, c: usize, message: String) -> TraceError {
        TraceError::Parse {
            origin: self.origin.clone(),
            line: self.line,
            column: Some(ColumnRef {
                index: c + 1,
                name: self.headers.get(c).cloned().unwrap_or_default(),
            }),
            message,
        }
    }

    /// The cell of column `c`, `None` when it is empty or the row is short.
    fn cell(&self, c: usize) -> Option<&str> {
        self.rows
            .cells()
            .get(c)
            .map(String::as_str)
            .filter(|s| !s.is_empty())
    }

    fn number(&self, c: usize) -> Result<Option<f64>, TraceError> {
        let Some(s) = self.cell(c) else {
            return Ok(None);
        };
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(self.err(c, format!("`{s}` is not a finite number"))),
        }
    }

    fn required(&self, c: usize) -> Result<f64, TraceError> {
        self.number(c)?
            .ok_or_else(|| self.err(c, "the cell is empty; a value is required".into()))
    }

    fn integer<T: std::str::FromStr>(&self, c: usize, what: &str) -> Result<Option<T>, TraceError> {
        let Some(s) = self.cell(c) else {
            return Ok(None);
        };
        s.parse::<T>()
            .map(Some)
            .map_err(|_| self.err(c, format!("`{s}` is not {what}")))
    }

    fn parse_row(&mut self) -> Result<TracePoint, TraceError> {
        let l = self.layout;
        let time_s = self.required(l.time)?;
        let speed = self.required(l.speed)?;
        if speed < 0.0 {
            return Err(self.err(l.speed, format!("speed {speed} is negative")));
        }
        let mut p = TracePoint::new(time_s, speed / l.speed_per_mps);
        if let Some(c) = l.segment {
            p.segment = self
                .integer::<u32>(c, "a segment number (an integer ≥ 0)")?
                .ok_or_else(|| {
                    self.err(c, "the cell is empty; a segment number is required".into())
                })?;
        }
        if let (Some(a), Some(b)) = (l.lat, l.lon) {
            match (self.number(a)?, self.number(b)?) {
                (Some(lat), Some(lon)) => {
                    if !(-90.0..=90.0).contains(&lat) {
                        return Err(self.err(a, format!("latitude {lat}° is outside ±90°")));
                    }
                    if !(-180.0..=180.0).contains(&lon) {
                        return Err(self.err(b, format!("longitude {lon}° is outside ±180°")));
                    }
                    (p.lat_deg, p.lon_deg) = (lat, lon);
                }
                (None, None) => {}
                (None, Some(_)) => {
                    return Err(self.err(a, "latitude is empty but longitude is not".into()))
                }
                (Some(_), None) => {
                    return Err(self.err(b, "longitude is empty but latitude is not".into()))
                }
            }
        }
        if let Some(c) = l.altitude {
            p.alt_m = self.number(c)?;
        }
        if let Some(c) = l.grade {
            p.grade = self.number(c)?.map(|g| g / 100.0);
        }
        if let Some(c) = l.fix_type {
            p.fix_type = self.integer::<u8>(c, "a fix type (an integer 0–255)")?;
        }
        if let Some(c) = l.filled {
            p.filled = match self.cell(c) {
                Some("1" | "true") => true,
                Some("0" | "false") => false,
                s => {
                    return Err(self.err(
                        c,
                        format!("`{}` is not a filled flag (0 or 1)", s.unwrap_or("")),
                    ))
                }
            };
        }
        match self.last {
            Some((seg, t)) if seg == p.segment && p.time_s <= t => {
                return Err(self.err(
                    l.time,
                    format!(
                        "time goes from {t} s to {} s; it must strictly increase within a segment",
                        p.time_s
                    ),
                ));
            }
            Some((seg, _)) if seg != p.segment => {
                self.done.insert(seg);
                if self.done.contains(&p.segment) {
                    let c = l.segment.unwrap_or(l.time);
                    return Err(self.err(
                        c,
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
        Ok(p)
    }
}

impl<R: Read> Iterator for TraceReader<R> {
    type Item = Result<TracePoint, TraceError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_point().transpose()
    }
}

/// Reads a whole trace CSV: one [`Trace`] per segment, in file order, each with the times and
/// segment number of its rows, named `ORIGIN` (or `ORIGIN segment K` when there are several),
/// and `step_s` set when its samples are evenly spaced. A plain `time_s,speed_kmh` cycle is one
/// segment.
pub fn read_csv(origin: impl Into<String>, rdr: impl Read) -> Result<Vec<Trace>, TraceError> {
    let mut r = TraceReader::new(origin, rdr)?;
    let mut points = Vec::new();
    while let Some(p) = r.next_point()? {
        points.push(p);
    }
    group_segments(r.origin(), points)
}

/// Samples already checked, one [`Trace`] per run of the same segment, named as [`read_csv`]
/// names them, `step_s` set when evenly spaced; [`TraceError::Empty`] when there are none.
pub(crate) fn group_segments(
    origin: &str,
    points: Vec<TracePoint>,
) -> Result<Vec<Trace>, TraceError> {
    let mut out: Vec<Trace> = Vec::new();
    for p in points {
        match out.last_mut() {
            Some(t) if t.points.last().is_some_and(|q| q.segment == p.segment) => t.points.push(p),
            _ => out.push(Trace {
                name: String::new(),
                start_utc_s: None,
                step_s: None,
                points: vec![p],
            }),
        }
    }
    if out.is_empty() {
        return Err(TraceError::Empty {
            origin: origin.to_string(),
        });
    }
    let several = out.len() > 1;
    for t in &mut out {
        t.name = segment_name(origin, t.points.first().map_or(0, |p| p.segment), several);
        t.step_s = uniform_step(&t.points);
    }
    Ok(out)
}

/// [`read_csv`] on a file, named by its path.
pub fn read_csv_path(path: &Path) -> Result<Vec<Trace>, TraceError> {
    let f = std::fs::File::open(path).map_err(|source| TraceError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_csv(path.display().to_string(), std::io::BufReader::new(f))
}

/// Every column name the reader knows (aliases included).
const KNOWN: [&str; 11] = [
    "time_s",
    "speed_kmh",
    "speed_mps",
    "segment",
    "lat_deg",
    "lon_deg",
    "altitude_m",
    "alt_m",
    "grade_pct",
    "fix_type",
    "filled",
];

/// True when the file is a CSV whose header has `time_s`, a speed, and no column outside the
/// schema: a drive cycle or a trace written by drivecycle, to read with this crate as it is
/// rather than to clean again as a GPS log. Reads only the header.
pub fn is_trace_csv(path: &Path) -> bool {
    std::fs::File::open(path).is_ok_and(|f| is_trace_csv_from(path, f))
}

/// [`is_trace_csv`] on a file's content (bytes fetched from object storage, say), `path`
/// giving its name.
pub fn is_trace_csv_from(path: &Path, content: impl Read) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        && TraceReader::new(String::new(), content)
            .is_ok_and(|r| r.headers.iter().all(|h| KNOWN.contains(&h.as_str())))
}

/// The step of evenly spaced samples (every step within 1 µs of the mean, which is rounded to
/// the nanosecond the writer keeps), or `None`.
pub(crate) fn uniform_step(p: &[TracePoint]) -> Option<f64> {
    let (a, b) = (p.first()?, p.last()?);
    if p.len() < 2 {
        return None;
    }
    let mean = (b.time_s - a.time_s) / (p.len() - 1) as f64;
    let even = p
        .windows(2)
        .all(|w| ((w[1].time_s - w[0].time_s) - mean).abs() <= 1e-6);
    even.then(|| (mean * 1e9).round() / 1e9)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(csv: &str) -> String {
        read_csv("t.csv", csv.as_bytes()).unwrap_err().to_string()
    }

    /// A trace using every column, with missing optional values and three segments.
    fn every_column() -> Trace {
        let mut pts = Vec::new();
        for (seg, t0) in [(0u32, 0.0), (1, 3600.5), (4, 90_000.25)] {
            for k in 0..4 {
                let t = t0 + f64::from(k) * 0.5;
                pts.push(TracePoint {
                    time_s: t,
                    // km/h values with few decimals: 12.345 km/h and the like.
                    speed_mps: (12.345 + f64::from(k) + f64::from(seg)) / KMH_PER_MPS,
                    lat_deg: if k == 2 { f64::NAN } else { -33.856_784_12 },
                    lon_deg: if k == 2 { f64::NAN } else { 151.215_297_3 },
                    alt_m: (k != 1).then_some(12.125 + f64::from(k)),
                    filled: k == 3,
                    segment: seg,
                    grade: (k != 0).then_some(-1.25 * f64::from(k) / 100.0),
                    fix_type: (k != 3).then_some(if seg == 4 { 6 } else { 3 }),
                });
            }
        }
        Trace {
            name: "trip.csv".into(),
            start_utc_s: None,
            step_s: Some(0.5),
            points: pts,
        }
    }

    #[test]
    fn every_column_round_trips_segment_by_segment() {
        let t = every_column();
        let mut out = Vec::new();
        t.write_csv(&mut out).unwrap();
        let back = read_csv("trip.csv", out.as_slice()).unwrap();
        assert_eq!(back, t.segment_traces());
        assert_eq!(back.len(), 3);
        assert_eq!(back[2].name, "trip.csv segment 4");
        assert_eq!(back[1].step_s, Some(0.5));
        // The streaming reader sees the same rows and reports every column present.
        let mut r = TraceReader::new("trip.csv", out.as_slice()).unwrap();
        assert_eq!(r.columns(), Columns::ALL);
        let rows: Vec<TracePoint> = r.by_ref().collect::<Result<_, _>>().unwrap();
        assert_eq!(rows, t.points);
    }

    #[test]
    fn a_cycle_writer_round_trips_its_own_columns() {
        let t = Trace {
            name: "c".into(),
            step_s: None,
            points: vec![
                TracePoint::new(0.125, 0.0),
                TracePoint::new(0.175_000_071, 1.0 / KMH_PER_MPS),
                TracePoint::new(1.0, 0.953 / KMH_PER_MPS),
            ],
            ..Trace::default()
        };
        let mut w = crate::TraceWriter::new(Vec::new(), Columns::CYCLE).unwrap();
        for p in &t.points {
            w.write(p).unwrap();
        }
        let out = w.finish().unwrap();
        assert_eq!(
            String::from_utf8(out.clone()).unwrap(),
            "time_s,speed_kmh\n0.125,0\n0.175000071,1\n1,0.953\n"
        );
        assert_eq!(read_csv("c", out.as_slice()).unwrap(), vec![t]);
    }

    #[test]
    fn crlf_line_numbers_are_right() {
        // Line 1 header, 2 a comment, 3 and 4 samples, 5 the bad one.
        let csv = "time_s,speed_kmh\r\n# note\r\n0,0\r\n1,5\r\n2,fast\r\n";
        let m = err(csv);
        assert!(m.contains("t.csv: line 5, column 2 `speed_kmh`"), "{m}");
        let lf = err(&csv.replace("\r\n", "\n"));
        assert!(lf.contains("line 5, column 2"), "{lf}");
        // A quoted cell spanning two lines: the next row's number still counts both.
        let q = "time_s,speed_kmh,note\r\n0,0,\"a\r\nb\"\r\n1,-3,x\r\n";
        let m = err(q);
        assert!(m.contains("line 4, column 2"), "{m}");
    }

    #[test]
    fn time_going_back_within_a_segment_names_line_and_column() {
        let m = err("time_s,speed_kmh,segment\n0,0,0\n2,5,0\n1,3,0\n");
        assert!(m.contains("line 4, column 1 `time_s`"), "{m}");
        // A new segment may start its clock anywhere.
        let ok = read_csv(
            "t",
            "time_s,speed_kmh,segment\n5,0,0\n6,5,0\n1,3,1\n2,3,1\n".as_bytes(),
        );
        assert_eq!(ok.unwrap().len(), 2);
    }

    #[test]
    fn bad_cells_name_their_column() {
        assert!(err("time_s,speed_kmh,filled\n0,0,yes\n").contains("line 2, column 3 `filled`"));
        assert!(err("time_s,speed_kmh,segment\n0,0,-1\n").contains("column 3 `segment`"));
        assert!(err("a,time_s,speed_kmh\nx,0,\n").contains("line 2, column 3 `speed_kmh`"));
        assert!(err("time_s,speed_kmh,lat_deg,lon_deg\n0,0,91,0\n").contains("column 3 `lat_deg`"));
        assert!(err("time_s,speed_kmh,lat_deg,lon_deg\n0,0,,5\n").contains("column 3"));
        assert!(err("time_s,speed_kmh,segment\n0,0,0\n1,0,1\n2,0,0\n")
            .contains("line 4, column 3 `segment`: segment 0 starts again"));
        assert!(err("time_s,lat_deg\n0,1\n").contains("line 1: expected a `speed_kmh`"));
        assert!(err("").contains("empty"));
        assert!(err("time_s,speed_kmh\n").contains("no samples"));
    }

    #[test]
    fn a_trace_csv_is_told_from_a_gps_log_by_its_header() {
        let dir = std::env::temp_dir().join(format!("drivecycle-trace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cases = [
            ("cycle.csv", "time_s,speed_kmh\n0,0\n", true),
            (
                "trace.csv",
                "time_s,speed_kmh,segment,lat_deg,lon_deg,altitude_m,grade_pct,fix_type,filled\n",
                true,
            ),
            ("gps.csv", "time_s,speed_kmh,lat_deg,lon_deg,hdop\n", false),
            ("cycle.txt", "time_s,speed_kmh\n", false),
        ];
        for (name, text, want) in cases {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            assert_eq!(is_trace_csv(&p), want, "{name}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn cut_and_scrambled_csv_gives_errors_never_panics() {
        let mut good = Vec::new();
        every_column().write_csv(&mut good).unwrap();
        good.extend_from_slice("1e9,1,9,\"q\"\"\r\n,#,\u{e9}\n".as_bytes());
        for cut in 0..good.len() {
            let _ = read_csv("cut", &good[..cut]);
        }
        for i in 0..good.len() {
            for b in [b'"', b',', b'\r', b'\n', b'-', b'#', 0xff, b'9'] {
                let mut v = good.clone();
                v[i] = b;
                let _ = read_csv("flip", v.as_slice());
            }
        }
    }

    #[test]
    fn older_alt_m_and_speed_mps_columns_are_read() {
        let t = read_csv("o", "time_s,speed_mps,alt_m\n0,2,100.5\n1,2,\n".as_bytes()).unwrap();
        assert_eq!(t[0].points[0].speed_mps, 2.0);
        assert_eq!(t[0].points[0].alt_m, Some(100.5));
        assert_eq!(t[0].points[1].alt_m, None);
    }
}
