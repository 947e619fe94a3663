//! GPS logs as CSV: phone apps, GPSBabel `unicsv`, PX4's `ulog2csv`, dash cams, fleet AVL feeds.
//!
//! Columns are found from the header by their common names (`lat`, `Latitude`, `speed (km/h)`,
//! `timestamp`, `Date` + `Time`, …), or given with [`ColumnMap`]s (`lat=3` or `lat=Breite`) for
//! anything else, including headerless files. Two layouts are recognised by their shape: PX4's
//! converter output (`timestamp` in µs, `lat`/`lon` as int32 × 1e7 or `latitude_deg`) and the
//! 70mai dash-cam log (headerless, `$V02` lines starting each track, speed in cm/s).
//!
//! Logger conventions read without options: hemisphere columns (`N/S`, `E/W`) and letters in
//! cells (`31.765973N`, `S0 08.040`), units in cells (`98.470 m`, `12.3 km/h`), fix-status words
//! (`SPS`, `DGPS`, `No fix`, `3D`, …), 12-hour times, `DATE`/`TIME` or `utc_d`/`utc_t` columns,
//! `YYMMDD` + `HHMMSS` (Columbus V-900), and whole-second times repeated by a faster logger.
//!
//! [`CsvFixes`] reads from any `io::Read` and hands out fixes one at a time in memory that does
//! not grow with the file; [`read_csv`] collects them into tracks.

use std::collections::{HashMap, HashSet, VecDeque};
use std::io::{Chain, Cursor, Read};
use std::str::FromStr;

use chrono::{DateTime, NaiveDate, NaiveDateTime, NaiveTime};

use crate::{Fix, IngestError, Track, TrackFix};

/// A speed unit, for columns whose name does not say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SpeedUnit {
    /// m/s.
    Mps,
    /// km/h.
    Kmh,
    /// Miles per hour (1 mi = 1609.344 m).
    Mph,
    /// Knots (1 kn = 1852 m / h).
    Knots,
    /// cm/s (70mai dash cams).
    CmPerS,
}

impl SpeedUnit {
    /// Metres per second in one of this unit.
    pub fn to_mps(self) -> f64 {
        match self {
            SpeedUnit::Mps => 1.0,
            SpeedUnit::Kmh => 1.0 / 3.6,
            SpeedUnit::Mph => 1609.344 / 3600.0,
            SpeedUnit::Knots => 1852.0 / 3600.0,
            SpeedUnit::CmPerS => 0.01,
        }
    }

    /// The unit named in a column name or unit label (`kmh`, `km/h`, `mph`, …), if any.
    fn from_label(s: &str) -> Option<SpeedUnit> {
        let s: String = s
            .to_ascii_lowercase()
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .collect();
        Some(match s.as_str() {
            "ms" | "mps" | "msec" | "meterspersecond" => SpeedUnit::Mps,
            "kmh" | "kph" | "kmph" | "kmhr" => SpeedUnit::Kmh,
            "mph" => SpeedUnit::Mph,
            "kn" | "kt" | "kts" | "knot" | "knots" => SpeedUnit::Knots,
            "cms" | "cmps" => SpeedUnit::CmPerS,
            _ => return None,
        })
    }
}

impl FromStr for SpeedUnit {
    type Err = IngestError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SpeedUnit::from_label(s).ok_or_else(|| IngestError::BadOption {
            option: "speed-unit".into(),
            message: format!("`{s}` is not a speed unit; expected m/s, km/h, mph, knots or cm/s"),
        })
    }
}

/// What a CSV column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Field {
    /// Time: unix s/ms/µs, seconds, ISO 8601, or time of day when a `Date` column exists.
    Time,
    /// Calendar date, combined with a time-of-day `Time`.
    Date,
    /// Latitude, degrees.
    Lat,
    /// Longitude, degrees.
    Lon,
    /// Altitude, m.
    Alt,
    /// Ground speed (unit from the name, `--speed-unit`, or m/s).
    Speed,
    /// Course over ground, degrees.
    Course,
    /// Fix validity or type (`A`/`V`, `3d`, `1`/`0`, PX4 fix_type, GGA quality).
    Fix,
    /// HDOP.
    Hdop,
    /// Horizontal accuracy, m.
    Eph,
    /// Satellites used.
    Sats,
    /// Vehicle or device id: one track per id.
    Vehicle,
    /// Latitude hemisphere letter (`N`/`S`) for an unsigned latitude column.
    LatHemisphere,
    /// Longitude hemisphere letter (`E`/`W`) for an unsigned longitude column.
    LonHemisphere,
    /// Offset of local time from UTC (`+02:00`, `-6`), for loggers that write local time.
    UtcOffset,
    /// UTM zone number (1–60), optionally with its latitude band letter (`31N`).
    UtmZone,
    /// UTM latitude band letter (`C`–`X`; `N` and after are north of the equator).
    UtmBand,
    /// UTM easting, m (with `UtmZone` and `Northing`, in place of latitude and longitude).
    Easting,
    /// UTM northing, m.
    Northing,
}

/// How many [`Field`]s there are (the size of a layout's column table).
const N_FIELDS: usize = 19;

impl FromStr for Field {
    type Err = IngestError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match norm(s).as_str() {
            "time" | "timestamp" | "t" => Field::Time,
            "date" => Field::Date,
            "lat" | "latitude" => Field::Lat,
            "lon" | "lng" | "longitude" => Field::Lon,
            "alt" | "altitude" | "ele" | "elevation" => Field::Alt,
            "speed" => Field::Speed,
            "course" | "heading" => Field::Course,
            "fix" | "valid" | "status" => Field::Fix,
            "hdop" => Field::Hdop,
            "eph" | "accuracy" => Field::Eph,
            "sats" | "satellites" => Field::Sats,
            "vehicle" | "vehicle_id" | "id" => Field::Vehicle,
            "ns" | "n_s" | "lat_hemisphere" => Field::LatHemisphere,
            "ew" | "e_w" | "lon_hemisphere" => Field::LonHemisphere,
            "utc_offset" | "utcofst" => Field::UtcOffset,
            "utm_zone" | "zone" => Field::UtmZone,
            "utm_band" | "band" => Field::UtmBand,
            "easting" => Field::Easting,
            "northing" => Field::Northing,
            _ => {
                return Err(IngestError::BadOption {
                    option: "col".into(),
                    message: format!(
                        "`{s}` is not a field; expected time, date, lat, lon, alt, speed, \
                         course, fix, hdop, eph, sats, vehicle, ns, ew, utc_offset, utm_zone, \
                         utm_band, easting or northing"
                    ),
                })
            }
        })
    }
}

/// Where a field is: a header name or a 1-based column number.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum Column {
    /// By header name (case-insensitive).
    Name(String),
    /// By position, 0-based.
    Index(usize),
}

/// One explicit `field=column` mapping.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ColumnMap {
    /// The field.
    pub field: Field,
    /// Its column.
    pub column: Column,
}

impl FromStr for ColumnMap {
    type Err = IngestError;
    /// `lat=3` (1-based) or `lat=Breite`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (f, c) = s.split_once('=').ok_or_else(|| IngestError::BadOption {
            option: "col".into(),
            message: format!("`{s}`: expected FIELD=COLUMN, e.g. lat=3 or lat=Breite"),
        })?;
        let field = f.trim().parse()?;
        let c = c.trim();
        let column = match c.parse::<usize>() {
            Ok(0) => {
                return Err(IngestError::BadOption {
                    option: "col".into(),
                    message: format!("`{s}`: column numbers start at 1"),
                })
            }
            Ok(n) => Column::Index(n - 1),
            Err(_) => Column::Name(c.to_string()),
        };
        Ok(ColumnMap { field, column })
    }
}

/// How to read a GPS CSV. The default reads any file whose header names its columns.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CsvOptions {
    /// Explicit column mappings; they win over the header.
    pub columns: Vec<ColumnMap>,
    /// Unit of the speed column when its name does not say (default m/s).
    pub speed_unit: Option<SpeedUnit>,
    /// Keep only this vehicle id (else one track per vehicle).
    pub vehicle: Option<String>,
}

/// [`CsvOptions`] as text settings, the form a command line gives (`lat=3`, `km/h`), parsed by
/// [`CsvSettings::options`]. With the `clap` feature, `ingest`'s `--vehicle`, `--col` and
/// `--speed-unit`.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct CsvSettings {
    /// CSV: keep only this vehicle id (default: one trace per vehicle).
    #[cfg_attr(feature = "clap", arg(long))]
    pub vehicle: Option<String>,
    /// CSV: FIELD=COLUMN (name or 1-based number); fields: time, date, lat, lon, alt, speed,
    /// course, fix, hdop, eph, sats, vehicle. Repeatable.
    #[cfg_attr(feature = "clap", arg(long = "col", value_name = "FIELD=COLUMN"))]
    pub columns: Vec<String>,
    /// CSV: unit of a speed column whose name does not say (m/s, km/h, mph, knots, cm/s).
    #[cfg_attr(feature = "clap", arg(long))]
    pub speed_unit: Option<String>,
}

impl CsvSettings {
    /// The options, each column mapping and the unit parsed ([`ColumnMap`]'s and
    /// [`SpeedUnit`]'s `FromStr`).
    pub fn options(&self) -> Result<CsvOptions, IngestError> {
        Ok(CsvOptions {
            columns: self
                .columns
                .iter()
                .map(|c| c.parse())
                .collect::<Result<_, _>>()?,
            speed_unit: self.speed_unit.as_deref().map(str::parse).transpose()?,
            vehicle: self.vehicle.clone(),
        })
    }
}

/// Lower case, units in brackets removed, non-alphanumerics as `_`.
fn norm(s: &str) -> String {
    let s = s.trim().trim_matches('"').trim_start_matches('\u{feff}');
    let base = s.split(['(', '[']).next().unwrap_or(s);
    let mut out = String::new();
    for c in base.trim().chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// The unit written in brackets after a name: `speed (km/h)` → `km/h`.
fn bracket_unit(s: &str) -> Option<&str> {
    let open = s.find(['(', '['])?;
    let rest = &s[open + 1..];
    let close = rest.find([')', ']'])?;
    Some(&rest[..close])
}

/// Which field a header name is, with the speed unit or time scale it implies.
fn guess(name: &str) -> Option<(Field, Option<SpeedUnit>)> {
    let n = norm(name);
    let unit_in_brackets = bracket_unit(name).and_then(SpeedUnit::from_label);
    let f = match n.as_str() {
        "time" | "timestamp" | "utc" | "utc_time" | "utc_t" | "time_utc" | "datetime"
        | "date_time" | "gps_time" | "gpstime" | "unix_time" | "unixtime" | "epoch" | "time_s"
        | "timestamp_s" | "timestamp_ms" | "time_ms" | "unix_ms" | "iso_time" | "recorded_at"
        | "fix_time" | "timestamp_utc" | "date_time_utc" | "lcl_time" | "local_time" => Field::Time,
        "date" | "utc_date" | "utc_d" | "gps_date" | "lcl_date" | "local_date" => Field::Date,
        "lat" | "latitude" | "lat_deg" | "latitude_deg" | "latitude_n_s" | "lat_n_s" => Field::Lat,
        "lon" | "lng" | "long" | "longitude" | "lon_deg" | "longitude_deg" | "longitude_e_w"
        | "lon_e_w" => Field::Lon,
        "n_s" | "ns" | "lat_hemisphere" | "lat_ref" | "latitude_ref" => Field::LatHemisphere,
        "e_w" | "ew" | "lon_hemisphere" | "lon_ref" | "longitude_ref" => Field::LonHemisphere,
        "utcofst" | "utc_offset" | "utcoffset" | "tz_offset" => Field::UtcOffset,
        // GPSBabel's unicsv writes UTM as utm_z, utm_c (the band letter), utm_e, utm_n.
        "utm_z" | "utm_zone" => Field::UtmZone,
        "utm_c" | "utm_ch" | "utm_band" | "utm_letter" => Field::UtmBand,
        "utm_e" | "utm_east" | "easting" | "utm_easting" | "easting_m" => Field::Easting,
        "utm_n" | "utm_north" | "northing" | "utm_northing" | "northing_m" => Field::Northing,
        "alt" | "altitude" | "ele" | "elevation" | "alt_m" | "altitude_m" | "height"
        | "altitude_msl_m" | "elevation_m" | "alt_msl" => Field::Alt,
        "course" | "heading" | "bearing" | "cog" | "track" | "direction" | "course_deg"
        | "heading_deg" => Field::Course,
        "fix" | "fix_type" | "fixtype" | "valid" | "validity" | "status" | "fix_quality"
        | "quality" | "gps_fix" | "gpsfix" | "fix_mode" => Field::Fix,
        "hdop" => Field::Hdop,
        "eph" | "eph_m" | "accuracy" | "accuracy_m" | "horizontal_accuracy" | "hacc" | "h_acc" => {
            Field::Eph
        }
        "sats" | "satellites" | "sat" | "num_sats" | "numsats" | "satellites_used" | "nsat"
        | "n_sat" | "nsat_used_view" => Field::Sats,
        "vehicle_id" | "vehicle" | "vehicleid" | "device_id" | "device" | "unit_id" | "bus_id"
        | "tracker_id" | "imei" => Field::Vehicle,
        _ => {
            let speedish = [
                "speed",
                "spd",
                "velocity",
                "ground_speed",
                "groundspeed",
                "gps_speed",
                "sog",
            ];
            let (head, tail) = match n.split_once('_') {
                Some((h, t)) => (h, t),
                None => (n.as_str(), ""),
            };
            if n == "vel_m_s" {
                return Some((Field::Speed, Some(SpeedUnit::Mps)));
            }
            // A column named only by its unit (`km/h`, `MPH`, `knots`).
            if let Some(u) = SpeedUnit::from_label(&n).filter(|_| n != "ms" && n != "cms") {
                return Some((Field::Speed, Some(u)));
            }
            if n == "gndspd" || n == "gnd_spd" {
                return Some((Field::Speed, unit_in_brackets));
            }
            if speedish.contains(&n.as_str()) || speedish.contains(&head) {
                let unit = unit_in_brackets
                    .or_else(|| SpeedUnit::from_label(tail))
                    .or((n == "sog").then_some(SpeedUnit::Knots));
                if tail.is_empty() || unit.is_some() || n == "ground_speed" || n == "gps_speed" {
                    return Some((Field::Speed, unit));
                }
            }
            return None;
        }
    };
    Some((f, None))
}

/// How a time column's numbers are scaled.
#[derive(Clone, Copy, PartialEq)]
enum TimeScale {
    /// By magnitude: seconds, or ms/µs/ns since 1970 when the number is that large.
    Auto,
    Micros,
    Millis,
}

/// The resolved layout of one file.
#[derive(Default)]
struct Layout {
    cols: HashMap<Field, usize>,
    /// `cols` as a table indexed by `Field as usize`, for the per-row lookups.
    at: [Option<usize>; N_FIELDS],
    speed_unit: Option<SpeedUnit>,
    time_scale: Option<TimeScale>,
    /// PX4 `lat`/`lon` int32 × 1e7 and `alt` in mm.
    px4_int: bool,
    /// PX4 `fix_type` meaning (else text/boolean/GGA-quality guessing).
    px4_fix: bool,
    /// PX4 `cog_rad` course.
    course_rad: bool,
    /// PX4 `time_utc_usec` column.
    utc_us: Option<usize>,
    /// PX4 `vel_ned_valid` column.
    vel_valid: Option<usize>,
    /// GGA quality numbers in the fix column.
    fix_is_quality: bool,
    names: Vec<String>,
}

impl Layout {
    fn finish(mut self) -> Layout {
        for (&f, &c) in &self.cols {
            self.at[f as usize] = Some(c);
        }
        self
    }

    fn col(&self, f: Field) -> Option<usize> {
        self.at[f as usize]
    }

    fn name(&self, c: usize) -> String {
        self.names
            .get(c)
            .cloned()
            .unwrap_or(format!("column {}", c + 1))
    }
}

/// The 70mai dash-cam layout (see PROVENANCE: unix s, status, lat, lon, course in 1/100°,
/// speed in cm/s, then accelerometer and video-file columns).
fn layout_70mai() -> Layout {
    let mut l = Layout::default();
    for (f, c) in [
        (Field::Time, 0),
        (Field::Fix, 1),
        (Field::Lat, 2),
        (Field::Lon, 3),
        (Field::Course, 4),
        (Field::Speed, 5),
    ] {
        l.cols.insert(f, c);
    }
    l.speed_unit = Some(SpeedUnit::CmPerS);
    l.names = (1..=13).map(|i| format!("column {i}")).collect();
    l
}

fn is_70mai_marker(rec: &csv::ByteRecord) -> bool {
    rec.len() == 1
        && rec
            .get(0)
            .map(<[u8]>::trim_ascii)
            .is_some_and(|c| c.starts_with(b"$V") && c.len() <= 6)
}

fn looks_like_70mai(first: &[String]) -> bool {
    (first.len() == 1 && first[0].starts_with("$V") && first[0].len() <= 6)
        || (first.len() == 13
            && first[0].len() >= 9
            && first[0].bytes().all(|b| b.is_ascii_digit())
            && (first[1] == "A" || first[1] == "V"))
}

fn skip_record(rec: &csv::ByteRecord) -> bool {
    rec.iter().all(|c| c.trim_ascii().is_empty())
        || rec
            .get(0)
            .is_some_and(|c| c.trim_ascii_start().starts_with(b"#"))
}

/// Bytes read ahead to find the delimiter.
const SNIFF_BYTES: usize = 64 * 1024;
/// Rows held back at most while the speed unit is decided from positions.
const UNIT_LOOKAHEAD_ROWS: usize = 20_000;
/// Moving fix pairs that decide a speed unit.
const UNIT_PAIRS: usize = 20;
/// Rows one second may hold for it to be a logger's rate (more is a clock that stands still).
const MAX_ROWS_PER_SECOND: usize = 100;
/// Whole-second groups looked at before deciding whether seconds repeat at a steady rate.
const SPREAD_PROBE_GROUPS: usize = 8;

/// A fix on its way through the reader, with whether its speed still waits for a unit.
struct Row {
    tf: TrackFix,
    raw_speed: bool,
    /// The speed cell named its own unit (`12.3 km/h`).
    cell_unit: bool,
    line: u64,
}

/// Streaming GPS CSV reader: an iterator of [`TrackFix`]es in file order.
///
/// A pull iterator rather than a push callback: the caller can stop early, feed a streaming
/// cleaner (`for f in reader { cleaner.push(&f?.fix) }`), or collect; a callback can be built on
/// an iterator but not the other way round without a thread. Memory is bounded: the csv crate's
/// buffer, one record, and at most [`UNIT_LOOKAHEAD_ROWS`] rows held while a unitless speed
/// column's unit is decided (plus one second's rows while repeated seconds are spread). Rows of
/// a fleet feed come out in file order; [`read_csv`] sorts each vehicle's rows by time.
pub struct CsvFixes<R: Read> {
    rdr: csv::Reader<Lines<Chain<Cursor<Vec<u8>>, R>>>,
    rec: csv::ByteRecord,
    origin: String,
    layout: Layout,
    dashcam: bool,
    pending_first: Option<(csv::ByteRecord, u64)>,
    trip: usize,
    vehicle_filter: Option<String>,
    names: Vec<String>,
    by_key: HashMap<Vec<u8>, usize>,
    seen_vehicles: Vec<String>,
    seen_set: HashSet<Vec<u8>>,
    warnings: Vec<String>,
    spread: Spread,
    unit: UnitProbe,
    mid: VecDeque<Row>,
    out: VecDeque<TrackFix>,
    done: bool,
    line: u64,
}

impl<R: Read> CsvFixes<R> {
    /// Reads the header (or the first row of a headerless file) and resolves the columns.
    pub fn new(mut reader: R, origin: &str, opts: &CsvOptions) -> Result<Self, IngestError> {
        let io = |source| IngestError::Io {
            path: origin.into(),
            source,
        };
        let mut head = Vec::with_capacity(SNIFF_BYTES.min(8192));
        (&mut reader)
            .take(SNIFF_BYTES as u64)
            .read_to_end(&mut head)
            .map_err(io)?;
        let delim = sniff_delimiter(&String::from_utf8_lossy(&head));
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .delimiter(delim)
            // Cells are trimmed where they are read (`cell`), cheaper than trimming every one.
            .buffer_capacity(1 << 16)
            .from_reader(Lines::new(Cursor::new(head).chain(reader)));
        let text_err = |line: u64, message: String| IngestError::Text {
            origin: origin.to_string(),
            line,
            column: None,
            message,
        };
        let mut rec = csv::ByteRecord::new();
        let first_line = loop {
            match rdr.read_byte_record(&mut rec) {
                Ok(false) => return Err(text_err(1, "the file has no rows".into())),
                Err(e) => return Err(csv_error(origin, &e)),
                Ok(true) if skip_record(&rec) => continue,
                Ok(true) => break rdr.get_mut().line_of(&rec),
            }
        };
        let first: Vec<String> = rec
            .iter()
            .map(|c| String::from_utf8_lossy(c.trim_ascii()).into_owned())
            .collect();
        let dashcam = opts.columns.is_empty() && looks_like_70mai(&first);
        let has_header = !dashcam && first.iter().any(|c| guess(c).is_some() || is_name(c, opts));
        let mut layout = if dashcam {
            layout_70mai()
        } else {
            resolve(&first, has_header, opts).map_err(|m| text_err(first_line, m))?
        };
        if let Some(u) = opts.speed_unit {
            layout.speed_unit = Some(u);
        }
        let layout = layout.finish();
        let speed_col = layout.col(Field::Speed);
        let unit = UnitProbe {
            pending: speed_col.is_some() && layout.speed_unit.is_none(),
            column: speed_col.map_or_else(String::new, |c| layout.name(c)),
            ..UnitProbe::default()
        };
        let spread = Spread {
            enabled: layout.col(Field::Vehicle).is_none(),
            probing: true,
            ..Spread::default()
        };
        let pending_first = (!has_header).then(|| (rec.clone(), first_line));
        Ok(CsvFixes {
            rdr,
            rec,
            origin: origin.to_string(),
            layout,
            dashcam,
            pending_first,
            trip: 0,
            vehicle_filter: opts.vehicle.clone(),
            names: Vec::new(),
            by_key: HashMap::new(),
            seen_vehicles: Vec::new(),
            seen_set: HashSet::new(),
            warnings: Vec::new(),
            spread,
            unit,
            mid: VecDeque::new(),
            out: VecDeque::new(),
            done: false,
            line: first_line,
        })
    }

    /// The name of track `i` (file name, plus `vehicle ID` or `trip N`).
    pub fn track_name(&self, i: usize) -> &str {
        self.names.get(i).map_or("", String::as_str)
    }

    /// How many tracks have been seen so far.
    pub fn track_count(&self) -> usize {
        self.names.len()
    }

    /// Notes about the whole file so far (how a unitless speed column was read, spread seconds).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// True when the file has a vehicle column: [`read_csv`] then puts each vehicle's rows in
    /// time order, which a streaming caller must do too (or fall back to `read_csv`).
    pub(crate) fn has_vehicle_column(&self) -> bool {
        self.layout.col(Field::Vehicle).is_some()
    }

    /// True for a 70mai dash-cam file, whose single trip takes the file's own name.
    pub(crate) fn is_dashcam(&self) -> bool {
        self.dashcam
    }

    /// The next row as a fix, or `None` at the end; skipped rows (comments, dash-cam markers,
    /// other vehicles) are passed over.
    fn read_row(&mut self) -> Option<Result<Row, IngestError>> {
        loop {
            let line = match self.pending_first.take() {
                Some((r, line)) => {
                    self.rec = r;
                    line
                }
                None => match self.rdr.read_byte_record(&mut self.rec) {
                    Ok(false) => return None,
                    Err(e) => return Some(Err(csv_error(&self.origin, &e))),
                    Ok(true) => self.rdr.get_mut().line_of(&self.rec),
                },
            };
            self.line = line;
            let rec = &self.rec;
            if skip_record(rec) {
                continue;
            }
            if self.dashcam && is_70mai_marker(rec) {
                self.trip += 1;
                continue;
            }
            if self.trip == 0 {
                self.trip = 1;
            }
            let (fix, cell_unit) = match parse_row(rec, &self.layout) {
                Ok(f) => f,
                Err((c, m)) => {
                    return Some(Err(IngestError::Text {
                        origin: self.origin.clone(),
                        line,
                        column: Some(self.layout.name(c)),
                        message: m,
                    }))
                }
            };
            let track = if let Some(c) = self.layout.col(Field::Vehicle) {
                let v = rec.get(c).unwrap_or(b"").trim_ascii();
                if !self.seen_set.contains(v) {
                    self.seen_set.insert(v.to_vec());
                    self.seen_vehicles
                        .push(String::from_utf8_lossy(v).into_owned());
                }
                if self
                    .vehicle_filter
                    .as_ref()
                    .is_some_and(|want| want.as_bytes() != v)
                {
                    continue;
                }
                match self.by_key.get(v) {
                    Some(&i) => i,
                    None => {
                        let i = self.names.len();
                        self.names.push(format!(
                            "{} vehicle {}",
                            self.origin,
                            String::from_utf8_lossy(v)
                        ));
                        self.by_key.insert(v.to_vec(), i);
                        i
                    }
                }
            } else if self.dashcam {
                let i = self.trip - 1;
                while self.names.len() <= i {
                    let n = self.names.len() + 1;
                    self.names.push(format!("{} trip {n}", self.origin));
                }
                i
            } else {
                if self.names.is_empty() {
                    self.names.push(self.origin.clone());
                }
                0
            };
            let raw_speed = self.unit.pending && fix.speed_mps.is_some() && !cell_unit;
            return Some(Ok(Row {
                tf: TrackFix { track, fix },
                raw_speed,
                cell_unit,
                line,
            }));
        }
    }
}

impl<R: Read> Iterator for CsvFixes<R> {
    type Item = Result<TrackFix, IngestError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(f) = self.out.pop_front() {
                return Some(Ok(f));
            }
            if self.done {
                return None;
            }
            let eof = match self.read_row() {
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Some(Ok(row)) => {
                    if !self.spread.enabled && !self.unit.pending && self.mid.is_empty() {
                        // Nothing held back: no queue to pass through.
                        return Some(Ok(row.tf));
                    }
                    self.spread.push(row, &mut self.mid, &mut self.warnings);
                    false
                }
                None => {
                    self.spread.finish(&mut self.mid, &mut self.warnings);
                    self.done = true;
                    true
                }
            };
            while let Some(row) = self.mid.pop_front() {
                if let Err(e) = self
                    .unit
                    .push(row, &mut self.layout, &mut self.out, &self.origin)
                {
                    self.done = true;
                    return Some(Err(e));
                }
            }
            if eof {
                if let Err(e) = self.unit.finish(
                    &mut self.layout,
                    &mut self.out,
                    &mut self.warnings,
                    &self.origin,
                    self.line,
                ) {
                    return Some(Err(e));
                }
            } else if let Some(note) = self.unit.note.take() {
                self.warnings.push(note);
            }
        }
    }
}

/// Decides the unit of a speed column that does not name it, from how its values compare with
/// the speed from positions (ratio 1 m/s, 3.6 km/h, 2.237 mph, 1.944 knots).
#[derive(Default)]
struct UnitProbe {
    pending: bool,
    column: String,
    held: VecDeque<TrackFix>,
    /// Each track's last fix: (time s, lat, lon, raw speed).
    last: HashMap<usize, (f64, f64, f64, f64)>,
    ratios: Vec<f64>,
    max_raw: f64,
    note: Option<String>,
}

/// Candidate units and how many of them make one m/s.
const UNIT_RATIOS: [(SpeedUnit, f64, &str); 4] = [
    (SpeedUnit::Mps, 1.0, "m/s"),
    (SpeedUnit::Kmh, 3.6, "km/h"),
    (SpeedUnit::Mph, 3600.0 / 1609.344, "mph"),
    (SpeedUnit::Knots, 3600.0 / 1852.0, "knots"),
];

impl UnitProbe {
    fn push(
        &mut self,
        mut row: Row,
        layout: &mut Layout,
        out: &mut VecDeque<TrackFix>,
        origin: &str,
    ) -> Result<(), IngestError> {
        if row.cell_unit && self.pending {
            // The cells name their unit (`0.865 km/h`): nothing to decide.
            self.release(SpeedUnit::Mps, layout, out, false);
        }
        if !row.raw_speed {
            if self.pending {
                self.held.push_back(row.tf);
            } else {
                out.push_back(row.tf);
            }
            return Ok(());
        }
        if !self.pending {
            // Parsed before the unit was known, arriving after it was decided.
            let k = layout.speed_unit.unwrap_or(SpeedUnit::Mps).to_mps();
            row.tf.fix.speed_mps = row.tf.fix.speed_mps.map(|v| v * k);
            out.push_back(row.tf);
            return Ok(());
        }
        let f = row.tf.fix;
        if let Some(v) = f.speed_mps {
            self.max_raw = self.max_raw.max(v.abs());
            if let Some(&(t0, la0, lo0, v0)) = self.last.get(&row.tf.track) {
                let dt = f.time_s - t0;
                // Up to 180 s so that fleet pings (30–120 s apart) are compared too; over such
                // intervals the mean speed from positions runs low (stops, curves), which the
                // ±25 % rule allows for.
                if dt > 0.0 && dt <= 180.0 {
                    let pos_mps = haversine_m(la0, lo0, f.lat_deg, f.lon_deg) / dt;
                    // Below 1 m/s GPS scatter is a large share of the distance.
                    if (1.0..150.0).contains(&pos_mps) && v > 0.0 && v0 > 0.0 {
                        self.ratios.push(0.5 * (v + v0) / pos_mps);
                    }
                }
            }
            if f.time_s.is_finite() && f.lat_deg.is_finite() && f.lon_deg.is_finite() {
                self.last
                    .insert(row.tf.track, (f.time_s, f.lat_deg, f.lon_deg, v));
            }
        }
        self.held.push_back(row.tf);
        if self.ratios.len() >= UNIT_PAIRS {
            if let Some(u) = self.decide() {
                self.release(u, layout, out, true);
                return Ok(());
            }
        }
        if self.held.len() > UNIT_LOOKAHEAD_ROWS {
            return Err(self.ambiguous(origin, row.line));
        }
        Ok(())
    }

    fn median_ratio(&self) -> Option<f64> {
        let mut r = self.ratios.clone();
        r.sort_by(f64::total_cmp);
        r.get(r.len() / 2).copied()
    }

    fn decide(&self) -> Option<SpeedUnit> {
        let m = self.median_ratio()?;
        let mut d: Vec<(f64, SpeedUnit)> = UNIT_RATIOS
            .iter()
            .map(|&(u, k, _)| ((m / k).ln().abs(), u))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (best, next) = (d[0], d[1]);
        // Units 15 % apart (mph and knots) stay apart within ±7 %; further off (a smoothed or
        // lagging receiver speed) the nearest unit wins only when it is 2× nearer than any other.
        (best.0 < 0.07 || (best.0 < 0.25 && next.0 > 2.0 * best.0)).then_some(best.1)
    }

    fn release(
        &mut self,
        u: SpeedUnit,
        layout: &mut Layout,
        out: &mut VecDeque<TrackFix>,
        note: bool,
    ) {
        let label = UNIT_RATIOS.iter().find(|x| x.0 == u).map_or("m/s", |x| x.2);
        self.note = note.then(|| format!(
            "the speed column `{}` does not name its unit; read as {label}: its values are {:.3} × the speed from positions (median of {} moving fix pairs)",
            self.column,
            self.median_ratio().unwrap_or(f64::NAN),
            self.ratios.len()
        ));
        layout.speed_unit = Some(u);
        self.pending = false;
        let k = u.to_mps();
        for mut tf in self.held.drain(..) {
            tf.fix.speed_mps = tf.fix.speed_mps.map(|v| v * k);
            out.push_back(tf);
        }
        self.last = HashMap::new();
        self.ratios = Vec::new();
    }

    fn ambiguous(&self, origin: &str, line: u64) -> IngestError {
        let seen = match self.median_ratio() {
            Some(m) => format!(
                "its values are {m:.2} × the speed from positions over {} moving fix pairs, which fits none of m/s (1), km/h (3.6), mph (2.237), knots (1.944)",
                self.ratios.len()
            ),
            None => "too few moving fixes to compare it with the speed from positions".into(),
        };
        IngestError::Text {
            origin: origin.to_string(),
            line,
            column: Some(self.column.clone()),
            message: format!(
                "the speed column does not name its unit and {seen}; say which with --speed-unit km/h (or m/s, mph, knots)"
            ),
        }
    }

    fn finish(
        &mut self,
        layout: &mut Layout,
        out: &mut VecDeque<TrackFix>,
        warnings: &mut Vec<String>,
        origin: &str,
        line: u64,
    ) -> Result<(), IngestError> {
        if !self.pending {
            if let Some(n) = self.note.take() {
                warnings.push(n);
            }
            return Ok(());
        }
        // A short file: fewer pairs decide, if they agree.
        let u = if self.ratios.len() >= 3 {
            self.decide()
        } else {
            None
        };
        if let Some(u) = u {
            self.release(u, layout, out, true);
        } else if self.max_raw <= 1.0 {
            // Every unit reads values this small as under 1 m/s: the choice changes nothing
            // that matters (a stationary receiver's noise, or all zeros).
            self.release(SpeedUnit::Mps, layout, out, false);
            self.note = Some(format!(
                "the speed column `{}` does not name its unit; its values are all ≤ 1 (largest {}), read as m/s",
                self.column, self.max_raw
            ));
        } else {
            self.held.clear();
            return Err(self.ambiguous(origin, line));
        }
        if let Some(n) = self.note.take() {
            warnings.push(n);
        }
        Ok(())
    }
}

/// Great-circle distance on a sphere of the mean Earth radius, m: plenty to tell units apart.
fn haversine_m(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let dp = p2 - p1;
    let dl = (lon2 - lon1).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * 6_371_008.8 * a.sqrt().min(1.0).asin()
}

/// Spreads the rows of a faster-than-1 Hz logger that writes whole-second times evenly within
/// each second, once the rate is clear: the commonest count of rows per second among the first
/// [`SPREAD_PROBE_GROUPS`] seconds, at least 2, and held by at least half of them. Without it
/// every row after the first in a second has the same time, and the cleaner drops it as a
/// duplicate (9 of 10 fixes of a 10 Hz log).
#[derive(Default)]
struct Spread {
    enabled: bool,
    probing: bool,
    groups: VecDeque<Vec<Row>>,
    cur: Vec<Row>,
    rate: usize,
    first: bool,
    spread_rows: usize,
}

impl Spread {
    fn push(&mut self, row: Row, mid: &mut VecDeque<Row>, warnings: &mut Vec<String>) {
        if !self.enabled {
            mid.push_back(row);
            return;
        }
        let t = row.tf.fix.time_s;
        if !t.is_finite() || t.fract() != 0.0 {
            // Times with fractions have nothing to spread; a row without a time (the cleaner
            // drops it) must not count as a second while the rate is probed.
            if t.is_finite() || self.probing {
                self.disable(mid);
            } else {
                self.close(mid, warnings, false);
            }
            mid.push_back(row);
            return;
        }
        if self.cur.first().is_some_and(|r| r.tf.fix.time_s != t) {
            self.close(mid, warnings, false);
            if !self.enabled {
                // That second ended the probe without a steady rate.
                mid.push_back(row);
                return;
            }
        }
        self.cur.push(row);
        if self.cur.len() > MAX_ROWS_PER_SECOND {
            self.disable(mid);
        }
    }

    fn disable(&mut self, mid: &mut VecDeque<Row>) {
        self.enabled = false;
        for g in self.groups.drain(..) {
            mid.extend(g);
        }
        mid.extend(self.cur.drain(..));
    }

    fn close(&mut self, mid: &mut VecDeque<Row>, warnings: &mut Vec<String>, eof: bool) {
        if self.cur.is_empty() && !eof {
            return;
        }
        let g = std::mem::take(&mut self.cur);
        if !self.probing {
            self.emit(g, mid);
            return;
        }
        if !g.is_empty() {
            self.groups.push_back(g);
        }
        if self.groups.len() < SPREAD_PROBE_GROUPS && !eof {
            return;
        }
        // The first second is usually partial, and so is the last one at the end of the file.
        let n = self.groups.len();
        let inner: Vec<usize> = self
            .groups
            .iter()
            .enumerate()
            .filter(|&(i, _)| i > 0 && !(eof && i + 1 == n))
            .map(|(_, g)| g.len())
            .collect();
        let mut counts: HashMap<usize, usize> = HashMap::new();
        for &k in &inner {
            *counts.entry(k).or_default() += 1;
        }
        let mode = counts
            .iter()
            .max_by_key(|&(&k, &c)| (c, std::cmp::Reverse(k)))
            .map(|(&k, &c)| (k, c));
        self.probing = false;
        match mode {
            Some((k, c)) if k >= 2 && inner.len() >= 3 && 2 * c >= inner.len() => {
                self.rate = k;
                self.first = true;
                warnings.push(format!(
                    "times are whole seconds with {k} rows in most seconds: spread evenly within each second ({k} Hz)"
                ));
                let gs: Vec<Vec<Row>> = self.groups.drain(..).collect();
                for g in gs {
                    self.emit(g, mid);
                }
            }
            _ => self.disable(mid),
        }
    }

    fn emit(&mut self, mut g: Vec<Row>, mid: &mut VecDeque<Row>) {
        if self.rate >= 2 {
            let k = g.len();
            let den = k.max(self.rate) as f64;
            // A partial first second ends at the second's end: the log began part way in.
            let off = if self.first { den - k as f64 } else { 0.0 };
            for (i, r) in g.iter_mut().enumerate() {
                if r.tf.fix.time_s.is_finite() {
                    r.tf.fix.time_s += (off + i as f64) / den;
                    if let Some(u) = r.tf.fix.utc_s.as_mut() {
                        *u += (off + i as f64) / den;
                    }
                }
            }
            self.spread_rows += k.saturating_sub(1);
        }
        self.first = false;
        mid.extend(g);
    }

    fn finish(&mut self, mid: &mut VecDeque<Row>, warnings: &mut Vec<String>) {
        if self.enabled {
            self.close(mid, warnings, true);
        }
    }
}

/// Counts line breaks (`\n`, `\r\n`, or a lone `\r`) in the bytes the csv reader takes, so a
/// record's line is right in every convention: the csv crate's own count is one low in CRLF
/// files (a record starts after the `\r`, before its `\n` is counted) and never moves in CR-only
/// files. Holds only the CR/LF offsets inside the csv reader's read-ahead.
struct Lines<R> {
    inner: R,
    offset: u64,
    /// A `\r` at the end of the last chunk, not yet known to be a break or half of `\r\n`.
    pending_cr: Option<u64>,
    /// Offsets of CR and LF bytes, and whether each ends a line (the `\r` of `\r\n` does not).
    eol: VecDeque<(u64, bool)>,
    counted: u64,
}

impl<R: Read> Lines<R> {
    fn new(inner: R) -> Self {
        Lines {
            inner,
            offset: 0,
            pending_cr: None,
            eol: VecDeque::new(),
            counted: 0,
        }
    }

    /// The 1-based line a record's first byte is on.
    fn line_of(&mut self, rec: &csv::ByteRecord) -> u64 {
        // The csv reader's record position can lie before line ends it skipped (the `\n` of a
        // CRLF, blank lines): the record starts after the run of CR/LF bytes at that position.
        let mut at = rec.position().map_or(0, csv::Position::byte);
        while let Some(&(o, brk)) = self.eol.front() {
            if o <= at {
                if o == at {
                    at += 1;
                }
                self.eol.pop_front();
                self.counted += u64::from(brk);
            } else {
                break;
            }
        }
        1 + self.counted
    }
}

impl<R: Read> Read for Lines<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n == 0 {
            if let Some(c) = self.pending_cr.take() {
                self.eol.push_back((c, true));
            }
            return Ok(0);
        }
        let chunk = &buf[..n];
        if let Some(c) = self.pending_cr.take() {
            self.eol.push_back((c, chunk[0] != b'\n'));
        }
        for i in memchr::memchr2_iter(b'\n', b'\r', chunk) {
            let o = self.offset + i as u64;
            if chunk[i] == b'\n' {
                self.eol.push_back((o, true));
            } else if i + 1 == n {
                self.pending_cr = Some(o);
            } else {
                self.eol.push_back((o, chunk[i + 1] != b'\n'));
            }
        }
        self.offset += n as u64;
        Ok(n)
    }
}

fn csv_error(origin: &str, e: &csv::Error) -> IngestError {
    match e.kind() {
        csv::ErrorKind::Io(io) => IngestError::Io {
            path: origin.into(),
            source: std::io::Error::new(io.kind(), io.to_string()),
        },
        _ => IngestError::Text {
            origin: origin.to_string(),
            line: e.position().map_or(0, csv::Position::line),
            column: None,
            message: e.to_string(),
        },
    }
}

/// Reads a GPS CSV. One track per vehicle id (or per dash-cam trip), in order of appearance.
pub fn read_csv(data: &[u8], origin: &str, opts: &CsvOptions) -> Result<Vec<Track>, IngestError> {
    let mut rdr = CsvFixes::new(data, origin, opts)?;
    let mut tracks: Vec<Track> = Vec::new();
    while let Some(tf) = rdr.next() {
        let tf = tf?;
        while tracks.len() <= tf.track {
            tracks.push(Track {
                name: rdr.track_name(tracks.len()).to_string(),
                fixes: Vec::new(),
                warnings: Vec::new(),
            });
        }
        tracks[tf.track].fixes.push(tf.fix);
    }
    for t in &mut tracks {
        t.warnings = rdr
            .warnings()
            .iter()
            .map(|w| format!("{origin}: {w}"))
            .collect();
    }
    tracks.retain(|t| !t.fixes.is_empty());
    if let Some(want) = &opts.vehicle {
        if tracks.is_empty() {
            let seen = &rdr.seen_vehicles;
            let listed: Vec<&str> = seen.iter().take(40).map(String::as_str).collect();
            return Err(IngestError::NoGps {
                origin: origin.to_string(),
                message: format!(
                    "no rows for vehicle `{want}`; the {} vehicles are: {}{}",
                    seen.len(),
                    listed.join(", "),
                    if seen.len() > 40 { ", …" } else { "" }
                ),
            });
        }
    }
    if tracks.is_empty() {
        return Err(IngestError::NoGps {
            origin: origin.to_string(),
            message: "the file has a header but no rows".into(),
        });
    }
    // Fleet feeds list a vehicle's rows by trip, not by time (CapMetrics puts a bus's 04:17
    // trip before its 00:08 one): put each vehicle's fixes in time order.
    if rdr.layout.col(Field::Vehicle).is_some() {
        for t in &mut tracks {
            let out_of_order = t
                .fixes
                .windows(2)
                .filter(|w| w[1].time_s < w[0].time_s)
                .count();
            if out_of_order > 0 {
                t.fixes.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
                t.warnings.push(format!(
                    "{}: rows not in time order ({out_of_order} steps back); sorted by time",
                    t.name
                ));
            }
        }
    }
    // A dash-cam file with a single trip is just the file.
    if rdr.dashcam && tracks.len() == 1 {
        tracks[0].name = origin.to_string();
    }
    Ok(tracks)
}

fn is_name(c: &str, opts: &CsvOptions) -> bool {
    opts.columns
        .iter()
        .any(|m| matches!(&m.column, Column::Name(n) if n.eq_ignore_ascii_case(c.trim())))
}

fn sniff_delimiter(text: &str) -> u8 {
    let line = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .unwrap_or("");
    [b',', b';', b'\t']
        .into_iter()
        .max_by_key(|&d| line.bytes().filter(|&b| b == d).count())
        .filter(|&d| line.as_bytes().contains(&d))
        .unwrap_or(b',')
}

fn resolve(first: &[String], has_header: bool, opts: &CsvOptions) -> Result<Layout, String> {
    let mut l = Layout {
        names: if has_header {
            first.to_vec()
        } else {
            (1..=first.len()).map(|i| format!("column {i}")).collect()
        },
        ..Layout::default()
    };
    let idx = |name: &str| first.iter().position(|h| norm(h) == name);
    if has_header {
        let px4 = idx("timestamp").is_some()
            && idx("fix_type").is_some()
            && (idx("lat").is_some() || idx("latitude_deg").is_some());
        if px4 {
            // pyulog `ulog2csv` of vehicle_gps_position / sensor_gps, both layouts.
            l.time_scale = Some(TimeScale::Micros);
            l.px4_fix = true;
            l.utc_us = idx("time_utc_usec");
            l.vel_valid = idx("vel_ned_valid");
            let put = |l: &mut Layout, f: Field, name: &str| {
                if let Some(c) = idx(name) {
                    l.cols.insert(f, c);
                }
            };
            put(&mut l, Field::Time, "timestamp");
            if idx("latitude_deg").is_some() {
                put(&mut l, Field::Lat, "latitude_deg");
                put(&mut l, Field::Lon, "longitude_deg");
                put(&mut l, Field::Alt, "altitude_msl_m");
            } else {
                l.px4_int = true;
                put(&mut l, Field::Lat, "lat");
                put(&mut l, Field::Lon, "lon");
                put(&mut l, Field::Alt, "alt");
            }
            put(&mut l, Field::Speed, "vel_m_s");
            l.speed_unit = Some(SpeedUnit::Mps);
            if idx("cog_rad").is_some() {
                put(&mut l, Field::Course, "cog_rad");
                l.course_rad = true;
            }
            put(&mut l, Field::Fix, "fix_type");
            put(&mut l, Field::Eph, "eph");
            put(&mut l, Field::Hdop, "hdop");
            put(&mut l, Field::Sats, "satellites_used");
        } else {
            for (c, h) in first.iter().enumerate() {
                if let Some((f, unit)) = guess(h) {
                    // The first column of a kind wins (`Speed` before `speed_kmh_filtered`).
                    if l.cols.contains_key(&f) {
                        continue;
                    }
                    l.cols.insert(f, c);
                    if f == Field::Speed {
                        l.speed_unit = unit;
                    }
                    let n = norm(h);
                    if f == Field::Time {
                        if n.ends_with("_ms") || n == "unix_ms" {
                            l.time_scale = Some(TimeScale::Millis);
                        } else if n.ends_with("usec") || n.ends_with("_us") {
                            l.time_scale = Some(TimeScale::Micros);
                        }
                    }
                    if f == Field::Fix && (n == "quality" || n == "fix_quality") {
                        l.fix_is_quality = true;
                    }
                }
            }
        }
    }
    for m in &opts.columns {
        let c = match &m.column {
            Column::Index(i) => *i,
            Column::Name(n) => first
                .iter()
                .position(|h| h.trim().eq_ignore_ascii_case(n.trim()))
                .ok_or_else(|| {
                    format!(
                        "--col {:?}={n}: no column `{n}` in the header `{}`",
                        m.field,
                        first.join(",")
                    )
                })?,
        };
        if m.field == Field::Speed && has_header {
            l.speed_unit = guess(&first[c.min(first.len().saturating_sub(1))]).and_then(|g| g.1);
        }
        l.cols.insert(m.field, c);
    }
    // A UTM grid position stands in for latitude and longitude.
    let utm = [Field::UtmZone, Field::Easting, Field::Northing]
        .iter()
        .all(|f| l.cols.contains_key(f));
    let missing: Vec<&str> = [
        (Field::Lat, "lat"),
        (Field::Lon, "lon"),
        (Field::Time, "time"),
    ]
    .iter()
    .filter(|(f, _)| !(l.cols.contains_key(f) || (utm && *f != Field::Time)))
    .map(|(_, n)| *n)
    .collect();
    if !missing.is_empty() {
        return Err(if has_header {
            format!(
                "no {} column in the header `{}`; name them with --col, e.g. --col lat=Breite",
                missing.join("/"),
                first.join(",")
            )
        } else {
            format!(
                "no header and no column mapping; give the columns with --col, e.g. \
                 --col time=1 --col lat=2 --col lon=3 (missing: {})",
                missing.join(", ")
            )
        });
    }
    Ok(l)
}

/// A cell's bytes without ASCII padding: whitespace, NUL (the Columbus V-900 pads its cells
/// with NUL bytes) and quotes.
fn cell_bytes(rec: &csv::ByteRecord, c: usize) -> &[u8] {
    let pad = |b: &u8| b.is_ascii_whitespace() || *b == 0 || *b == b'"' || *b == 0x0b;
    let mut b = rec.get(c).unwrap_or(b"");
    while let [first, rest @ ..] = b {
        if !pad(first) {
            break;
        }
        b = rest;
    }
    while let [rest @ .., last] = b {
        if !pad(last) {
            break;
        }
        b = rest;
    }
    b
}

/// A cell that is a plain number, read straight from its bytes: most cells are, and this
/// spares the text path (UTF-8, units, hemispheres) that gives the same value for them.
fn plain_number(rec: &csv::ByteRecord, c: usize) -> Option<f64> {
    fast_float2::parse::<f64, _>(cell_bytes(rec, c)).ok()
}

fn cell(rec: &csv::ByteRecord, c: usize) -> Result<&str, (usize, String)> {
    // ASCII padding off the bytes first, which spares decoding every character of a cell.
    let b = cell_bytes(rec, c);
    let s = std::str::from_utf8(b).map_err(|_| (c, "the cell is not UTF-8 text".to_string()))?;
    // Padding beyond ASCII (a no-break space, say) the slow way.
    if b.first().is_some_and(|x| !x.is_ascii()) || b.last().is_some_and(|x| !x.is_ascii()) {
        return Ok(s.trim_matches(|c: char| c.is_whitespace() || c == '\0' || c == '"'));
    }
    Ok(s)
}

/// A decimal number, as `str::parse::<f64>` reads it (fast-float2 rounds the same way).
fn parse_f64(s: &str) -> Option<f64> {
    fast_float2::parse::<f64, _>(s).ok()
}

fn num(s: &str) -> Result<Option<f64>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    parse_f64(s)
        .map(Some)
        .ok_or_else(|| format!("`{s}` is not a number"))
}

/// A number with an optional unit after it: `98.470 m`, `0.865 km/h`, `1.0ft`.
fn num_unit(s: &str) -> Result<Option<(f64, &str)>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    if let Some(v) = parse_f64(s) {
        return Ok(Some((v, "")));
    }
    let split = s
        .char_indices()
        .find(|&(i, ch)| {
            (ch.is_alphabetic() || ch == '/')
                // An exponent (`1.0e+03`) is part of the number.
                && !((ch == 'e' || ch == 'E')
                    && i > 0
                    && s[i + 1..].starts_with(|d: char| d.is_ascii_digit() || d == '+' || d == '-'))
        })
        .map_or(s.len(), |(i, _)| i);
    let (n, unit) = (s[..split].trim(), s[split..].trim());
    match n.parse::<f64>() {
        Ok(v) if !unit.is_empty() => Ok(Some((v, unit))),
        _ => Err(format!("`{s}` is not a number")),
    }
}

/// A coordinate: decimal degrees, optionally with a hemisphere letter before or after
/// (`31.765973N`, `S0.134`, `1.234°S`) and as degrees-minutes(-seconds) (`S0 08.040`,
/// `1°14.04′S`, `N0 08'02.4"`).
fn coord(s: &str, lat: bool) -> Result<Option<f64>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    if let Some(v) = parse_f64(s) {
        return Ok(Some(v));
    }
    let (pos, neg) = if lat { ('N', 'S') } else { ('E', 'W') };
    let bad = || {
        format!(
            "`{s}` is not a number (a {}: degrees, with {pos}/{neg} or degrees and minutes)",
            if lat { "latitude" } else { "longitude" }
        )
    };
    let mut sign = 1.0;
    let mut body = s;
    let hemi = |c: char| {
        let c = c.to_ascii_uppercase();
        (c == pos || c == neg).then_some(if c == neg { -1.0 } else { 1.0 })
    };
    if let Some(h) = body.chars().next().and_then(hemi) {
        sign = h;
        body = &body[1..];
    } else if let Some(h) = body.chars().last().and_then(hemi) {
        sign = h;
        body = &body[..body.len() - 1];
    }
    let mut parts = body
        .split(['°', 'º', '\'', '′', '"', '″', ' ', ':'])
        .filter(|p| !p.is_empty());
    let deg: f64 = parts.next().and_then(|p| p.parse().ok()).ok_or_else(bad)?;
    let mut value = deg.abs();
    for scale in [60.0, 3600.0] {
        if let Some(p) = parts.next() {
            let v: f64 = p.parse().map_err(|_| bad())?;
            if !(0.0..60.0).contains(&v) {
                return Err(bad());
            }
            value += v / scale;
        }
    }
    if parts.next().is_some() {
        return Err(bad());
    }
    if deg < 0.0 {
        sign = -sign;
    }
    Ok(Some(sign * value))
}

/// A hemisphere cell: `N`/`S` (`E`/`W`), or the word.
fn hemisphere(s: &str, lat: bool) -> Result<Option<f64>, String> {
    let u = s.to_ascii_uppercase();
    Ok(match (lat, u.as_str()) {
        (_, "") => None,
        (true, "N" | "NORTH") | (false, "E" | "EAST") => Some(1.0),
        (true, "S" | "SOUTH") | (false, "W" | "WEST") => Some(-1.0),
        _ => {
            return Err(format!(
                "`{s}` is not a hemisphere (expected {})",
                if lat { "N or S" } else { "E or W" }
            ))
        }
    })
}

/// Metres in one of a length unit written in a cell.
fn length_unit(u: &str) -> Option<f64> {
    Some(match u.to_ascii_lowercase().as_str() {
        "" | "m" | "meter" | "meters" | "metre" | "metres" => 1.0,
        "ft" | "feet" | "foot" => 0.3048,
        "km" => 1000.0,
        _ => return None,
    })
}

/// An offset from UTC, s: `+02:00`, `-0600`, `-6`.
fn utc_offset(s: &str) -> Result<Option<f64>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    let bad = || format!("`{s}` is not a UTC offset (expected +HH:MM)");
    let (sign, rest) = match s.as_bytes().first() {
        Some(b'-') => (-1.0, &s[1..]),
        Some(b'+') => (1.0, &s[1..]),
        _ => (1.0, s),
    };
    let (h, m) = match rest.split_once(':') {
        Some((h, m)) => (h, m),
        None if rest.len() == 4 => rest.split_at(2),
        None => (rest, "0"),
    };
    let h: f64 = h.parse().map_err(|_| bad())?;
    let m: f64 = m.parse().map_err(|_| bad())?;
    if !(0.0..=14.0).contains(&h) || !(0.0..60.0).contains(&m) {
        return Err(bad());
    }
    Ok(Some(sign * (h * 3600.0 + m * 60.0)))
}

/// One row as a fix, and whether its speed cell named its own unit.
fn parse_row(rec: &csv::ByteRecord, l: &Layout) -> Result<(Fix, bool), (usize, String)> {
    let get = |f: Field| -> Result<Option<(usize, &str)>, (usize, String)> {
        match l.col(f) {
            None => Ok(None),
            Some(c) => cell(rec, c).map(|s| Some((c, s))),
        }
    };
    let number = |f: Field| -> Result<Option<f64>, (usize, String)> {
        if let Some(v) = l.col(f).and_then(|c| plain_number(rec, c)) {
            return Ok(Some(v));
        }
        match get(f)? {
            None => Ok(None),
            Some((c, s)) => num(s).map_err(|m| (c, m)),
        }
    };
    let mut fix = Fix {
        lat_deg: f64::NAN,
        lon_deg: f64::NAN,
        time_s: f64::NAN,
        ..Fix::default()
    };
    for (f, hf, lat) in [
        (Field::Lat, Field::LatHemisphere, true),
        (Field::Lon, Field::LonHemisphere, false),
    ] {
        let Some(c) = l.col(f) else { continue };
        let plain = plain_number(rec, c);
        let mut v = match plain {
            Some(x) if l.px4_int => Some(x * 1e-7),
            Some(x) => Some(x),
            None => {
                let s = cell(rec, c)?;
                if l.px4_int {
                    num(s).map_err(|m| (c, m))?.map(|v| v * 1e-7)
                } else {
                    coord(s, lat).map_err(|m| (c, m))?
                }
            }
        };
        if let Some((hc, hs)) = get(hf)? {
            if let Some(sign) = hemisphere(hs, lat).map_err(|m| (hc, m))? {
                v = v.map(|x| sign * x.abs());
            }
        }
        let v = v.unwrap_or(f64::NAN);
        if lat {
            fix.lat_deg = v;
        } else {
            fix.lon_deg = v;
        }
    }
    if l.col(Field::Lat).is_none() {
        if let Some((la, lo)) = utm_position(rec, l)? {
            (fix.lat_deg, fix.lon_deg) = (la, lo);
        }
    }
    if let Some(v) = l.col(Field::Alt).and_then(|c| plain_number(rec, c)) {
        let k = if l.px4_int { 1e-3 } else { 1.0 };
        fix.alt_m = Some(v * k).filter(|v| v.is_finite());
    } else if let Some((c, s)) = get(Field::Alt)? {
        fix.alt_m = match num_unit(s).map_err(|m| (c, m))? {
            None => None,
            Some((v, u)) => {
                let k = if l.px4_int {
                    1e-3
                } else {
                    length_unit(u).ok_or_else(|| (c, format!("`{s}`: unknown length unit")))?
                };
                Some(v * k).filter(|v| v.is_finite())
            }
        };
    }
    let mut cell_unit = false;
    if let Some(v) = l.col(Field::Speed).and_then(|c| plain_number(rec, c)) {
        fix.speed_mps =
            Some(v * l.speed_unit.unwrap_or(SpeedUnit::Mps).to_mps()).filter(|v| v.is_finite());
    } else if let Some((c, s)) = get(Field::Speed)? {
        fix.speed_mps = match num_unit(s).map_err(|m| (c, m))? {
            None => None,
            Some((v, "")) => Some(v * l.speed_unit.unwrap_or(SpeedUnit::Mps).to_mps()),
            Some((v, u)) => {
                cell_unit = true;
                let k = SpeedUnit::from_label(u)
                    .ok_or_else(|| (c, format!("`{s}`: unknown speed unit")))?;
                Some(v * k.to_mps())
            }
        }
        .filter(|v| v.is_finite());
    }
    if let Some(c) = l.vel_valid {
        if num(cell(rec, c)?)
            .map_err(|m| (c, m))?
            .is_some_and(|v| v == 0.0)
        {
            fix.speed_mps = None;
        }
    }
    fix.course_deg = number(Field::Course)?
        .map(|v| {
            if l.course_rad {
                v.to_degrees()
            } else if l.speed_unit == Some(SpeedUnit::CmPerS) {
                v / 100.0 // 70mai: 1/100 degree
            } else {
                v
            }
        })
        .filter(|v| v.is_finite() && *v >= 0.0);
    fix.hdop = number(Field::Hdop)?.filter(|v| v.is_finite() && *v > 0.0);
    fix.eph_m = number(Field::Eph)?.filter(|v| v.is_finite() && *v > 0.0);
    if let Some((c, s)) = get(Field::Sats)? {
        // MTK loggers write used(in view): `11(11)`.
        let used = s.split('(').next().unwrap_or(s).trim();
        fix.satellites = num(used)
            .map_err(|m| (c, m))?
            .filter(|v| v.is_finite() && *v >= 0.0)
            .map(|v| v.min(u16::MAX as f64) as u16);
    }
    if let Some((c, s)) = get(Field::Fix)? {
        fix.fix_type = parse_fix(s, l).map_err(|m| (c, m))?;
    }
    // Time.
    let (tc, ts) = get(Field::Time)?.unwrap_or((0, ""));
    let date = match get(Field::Date)? {
        Some((dc, ds)) if !ds.is_empty() => Some(parse_date(ds).map_err(|m| (dc, m))?),
        _ => None,
    };
    if !ts.is_empty() {
        let (mut t, mut utc) =
            parse_time(ts, date, l.time_scale.unwrap_or(TimeScale::Auto)).map_err(|m| (tc, m))?;
        if let Some((oc, os)) = get(Field::UtcOffset)? {
            if let Some(off) = utc_offset(os).map_err(|m| (oc, m))? {
                t -= off;
                utc = utc.map(|u| u - off);
            }
        }
        fix.time_s = t;
        fix.utc_s = utc;
    }
    if let Some(c) = l.utc_us {
        if let Some(us) = num(cell(rec, c)?).map_err(|m| (c, m))? {
            if us > 0.0 {
                fix.utc_s = Some(us * 1e-6);
            }
        }
    }
    Ok((fix, cell_unit))
}

/// Latitude and longitude, degrees, from a row's UTM zone, band letter, easting and northing
/// (WGS 84); `None` when the row has no position (empty cells).
fn utm_position(rec: &csv::ByteRecord, l: &Layout) -> Result<Option<(f64, f64)>, (usize, String)> {
    let (Some(zc), Some(ec), Some(nc)) = (
        l.col(Field::UtmZone),
        l.col(Field::Easting),
        l.col(Field::Northing),
    ) else {
        return Ok(None);
    };
    let zone = cell(rec, zc)?;
    let (e, n) = (cell(rec, ec)?, cell(rec, nc)?);
    if zone.is_empty() || e.is_empty() || n.is_empty() {
        return Ok(None);
    }
    // `31` beside a band column, or `31N` in one cell.
    let digits = zone.bytes().take_while(u8::is_ascii_digit).count();
    let zone_no: u8 = zone[..digits]
        .parse()
        .ok()
        .filter(|z| (1..=60).contains(z))
        .ok_or_else(|| {
            (
                zc,
                format!("`{zone}` is not a UTM zone (1–60, e.g. 31 or 31N)"),
            )
        })?;
    let band = match (zone[digits..].trim(), l.col(Field::UtmBand)) {
        (b, _) if !b.is_empty() => (zc, b.to_string()),
        ("", Some(bc)) => (bc, cell(rec, bc)?.to_string()),
        _ => {
            return Err((
                zc,
                format!("`{zone}`: a UTM zone without its latitude band letter (C–X)"),
            ))
        }
    };
    let letter = match band.1.to_ascii_uppercase().as_str() {
        b if b.len() == 1 && ("C"..="X").contains(&b) && b != "I" && b != "O" => {
            b.chars().next().unwrap_or('N')
        }
        _ => {
            return Err((
                band.0,
                format!("`{}` is not a UTM latitude band letter (C–X)", band.1),
            ))
        }
    };
    let metres = |c: usize, s: &str| match num(s) {
        Ok(Some(v)) => Ok(v),
        Ok(None) | Err(_) => Err((c, format!("`{s}` is not a number of metres"))),
    };
    let (e_m, n_m) = (metres(ec, e)?, metres(nc, n)?);
    use utm::WSG84ToLatLonError as E;
    utm::wsg84_utm_to_lat_lon(e_m, n_m, zone_no, letter)
        .map(Some)
        .map_err(|err| match err {
            E::NorthingOutOfRange => (nc, format!("northing {n_m} m is outside 0–10 000 000 m")),
            _ => (
                ec,
                format!("easting {e_m} m is outside 100 000–1 000 000 m"),
            ),
        })
}

/// A fix-status cell as a PX4 fix type (see docs/ingest.md for the words and where they come
/// from); `None` where the logger says it does not know.
fn parse_fix(s: &str, l: &Layout) -> Result<Option<u8>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    if let Ok(n) = s.parse::<f64>() {
        let n = n.clamp(0.0, 255.0) as u8;
        return Ok(Some(if l.px4_fix {
            n
        } else if l.fix_is_quality {
            // NMEA GGA quality: 0 none, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 estimated.
            match n {
                1 => 3,
                2 | 3 => 4,
                4 => 6,
                5 => 5,
                _ => 0,
            }
        } else if n <= 1 {
            // A validity flag.
            if n == 1 {
                3
            } else {
                0
            }
        } else {
            n
        }));
    }
    let word: String = s
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .map(|c| c.to_ascii_lowercase())
        .collect();
    Ok(Some(match word.as_str() {
        "a" | "valid" | "true" | "yes" | "y" | "ok" | "3d" | "3" | "sps" | "gps" | "pps" => 3,
        "d" | "dgps" | "sbas" | "3ddiff" | "diff" | "waas" => 4,
        "rtk" | "rtkfixed" | "fixed" => 6,
        "float" | "rtkfloat" | "frtk" => 5,
        "2d" | "2ddiff" => 2,
        "v" | "invalid" | "false" | "no" | "n" | "none" | "nofix" | "0" | "nosoln"
        | "estimated" | "dr" | "deadreckoning" | "manual" | "simulation" | "simulator" => 0,
        "unknown" => return Ok(None),
        _ => {
            return Err(format!(
                "`{s}` is not a fix status (expected A/V, 3D/2D/No fix, SPS/DGPS/RTK, 1/0)"
            ))
        }
    }))
}

fn parse_date(s: &str) -> Result<NaiveDate, String> {
    for f in ["%Y-%m-%d", "%Y/%m/%d", "%d.%m.%Y", "%Y%m%d"] {
        if let Ok(d) = NaiveDate::parse_from_str(s, f) {
            return Ok(d);
        }
    }
    // Slashes with the year last are month/day/year, as GPSBabel's unicsv reads them; a first
    // part above 12 is a day/month/year date, which this rule would misread: an error.
    if let Ok(d) = NaiveDate::parse_from_str(s, "%m/%d/%Y") {
        return Ok(d);
    }
    if NaiveDate::parse_from_str(s, "%d/%m/%Y").is_ok() {
        return Err(format!(
            "`{s}` is day/month/year; a date with slashes and the year last is read \
             month/day/year (as GPSBabel reads it): write it as YYYY-MM-DD or DD.MM.YYYY"
        ));
    }
    // Six digits: YYMMDD as the Columbus V-900 and its kin write it.
    if s.len() == 6 && s.bytes().all(|b| b.is_ascii_digit()) {
        if let Ok(d) = NaiveDate::parse_from_str(s, "%y%m%d") {
            return Ok(d);
        }
    }
    Err(format!(
        "`{s}` is not a date (expected YYYY-MM-DD, YYYY/MM/DD, DD.MM.YYYY, MM/DD/YYYY or YYMMDD)"
    ))
}

/// A stand-alone time (GPX `<time>`): ISO 8601 or unix seconds.
pub(crate) fn parse_time_cell(s: &str) -> Result<(f64, Option<f64>), String> {
    parse_time(s, None, TimeScale::Auto)
}

/// `HHMMSS` or `HHMMSS.sss` (all digits): a time of day, only beside a date column.
fn compact_time(s: &str) -> Option<NaiveTime> {
    let (whole, _) = s.split_once('.').unwrap_or((s, ""));
    (whole.len() == 6 && whole.bytes().all(|b| b.is_ascii_digit()))
        .then(|| NaiveTime::parse_from_str(s, "%H%M%S%.f").ok())
        .flatten()
}

/// Parses a time cell into (log time s, UTC Unix s if known).
fn parse_time(
    s: &str,
    date: Option<NaiveDate>,
    scale: TimeScale,
) -> Result<(f64, Option<f64>), String> {
    let s = s.trim().trim_matches('"');
    let unix = |t: NaiveDateTime| {
        let u = t.and_utc();
        u.timestamp() as f64 + f64::from(u.timestamp_subsec_nanos()) * 1e-9
    };
    let of_day = |t: NaiveTime| match date {
        Some(d) => {
            let u = unix(d.and_time(t));
            (u, Some(u))
        }
        None => {
            let since_midnight = (t - NaiveTime::MIN).num_nanoseconds().unwrap_or(0);
            (since_midnight as f64 * 1e-9, None)
        }
    };
    if date.is_some() {
        if let Some(t) = compact_time(s) {
            return Ok(of_day(t));
        }
    }
    if let Some(v) = parse_f64(s) {
        if !v.is_finite() {
            return Err(format!("`{s}` is not a time"));
        }
        // Whole seconds and the fraction apart, so a µs count since 1970 keeps its digits.
        let exact = |per_s: i64| {
            if v.fract() == 0.0 && v.abs() < 9e15 {
                let i = v as i64;
                i.div_euclid(per_s) as f64 + i.rem_euclid(per_s) as f64 / per_s as f64
            } else {
                v / per_s as f64
            }
        };
        let secs = match scale {
            TimeScale::Micros => exact(1_000_000),
            TimeScale::Millis => exact(1_000),
            TimeScale::Auto => {
                let a = v.abs();
                if a >= 1e17 {
                    v * 1e-9
                } else if a >= 1e14 {
                    exact(1_000_000)
                } else if a >= 1e11 {
                    exact(1_000)
                } else {
                    v
                }
            }
        };
        // Seconds since 1973 or so are wall-clock; smaller values are time since some start.
        let utc = (scale == TimeScale::Auto && secs > 1e8).then_some(secs);
        return Ok((secs, utc));
    }
    if let Ok(t) = DateTime::parse_from_rfc3339(s) {
        let u = t.timestamp() as f64 + f64::from(t.timestamp_subsec_nanos()) * 1e-9;
        return Ok((u, Some(u)));
    }
    for f in [
        "%Y-%m-%d %H:%M:%S%.f%:z",
        "%Y-%m-%dT%H:%M:%S%.f%z",
        "%Y-%m-%d %H:%M:%S%.f%z",
    ] {
        if let Ok(t) = DateTime::parse_from_str(s, f) {
            let u = t.timestamp() as f64 + f64::from(t.timestamp_subsec_nanos()) * 1e-9;
            return Ok((u, Some(u)));
        }
    }
    let naive = s.trim_end_matches('Z').trim_end_matches(" UTC");
    for f in [
        "%Y-%m-%dT%H:%M:%S%.f",
        "%Y-%m-%d %H:%M:%S%.f",
        "%Y/%m/%d %H:%M:%S%.f",
        "%Y-%m-%dT%H:%M",
        "%Y-%m-%d %H:%M",
        "%d.%m.%Y %H:%M:%S%.f",
        "%Y-%m-%d %I:%M:%S%.f %p",
        "%Y/%m/%d %I:%M:%S%.f %p",
        "%m/%d/%Y %I:%M:%S%.f %p",
    ] {
        if let Ok(t) = NaiveDateTime::parse_from_str(naive, f) {
            let u = unix(t);
            return Ok((u, Some(u)));
        }
    }
    for f in ["%H:%M:%S%.f", "%H:%M", "%I:%M:%S%.f %p", "%I:%M %p"] {
        if let Ok(t) = NaiveTime::parse_from_str(naive, f) {
            return Ok(of_day(t));
        }
    }
    Err(format!(
        "`{s}` is not a time (expected unix seconds/ms, ISO 8601 like 2015-12-30T00:13:22-06:00, HH:MM:SS (AM/PM) or HHMMSS with a date column)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_settings_parse_each_mapping_and_the_unit() {
        let s = CsvSettings {
            vehicle: Some("bus 7".into()),
            columns: vec!["lat=3".into(), "speed=Tempo".into()],
            speed_unit: Some("km/h".into()),
        };
        let o = s.options().unwrap();
        assert_eq!(o.vehicle.as_deref(), Some("bus 7"));
        assert_eq!(o.speed_unit, Some(SpeedUnit::Kmh));
        let want = [
            (Field::Lat, Column::Index(2)),
            (Field::Speed, Column::Name("Tempo".into())),
        ];
        let got: Vec<_> = o.columns.into_iter().map(|m| (m.field, m.column)).collect();
        assert_eq!(got, want);
        assert_eq!(
            CsvSettings::default().options().unwrap(),
            CsvOptions::default()
        );
        let bad = |s: CsvSettings| s.options().unwrap_err().to_string();
        let col = bad(CsvSettings {
            columns: vec!["lat=0".into()],
            ..CsvSettings::default()
        });
        assert!(col.contains("start at 1"), "{col}");
        let unit = bad(CsvSettings {
            speed_unit: Some("furlongs".into()),
            ..CsvSettings::default()
        });
        assert!(unit.contains("not a speed unit"), "{unit}");
    }

    fn read(s: &str, o: &CsvOptions) -> Result<Vec<Track>, IngestError> {
        read_csv(s.as_bytes(), "t.csv", o)
    }

    #[test]
    fn fast_float_reads_numbers_as_str_parse_does() {
        for c in [
            "1",
            "+1.5",
            "-0.0",
            "1e5",
            "1E-3",
            ".5",
            "5.",
            "inf",
            "-infinity",
            "NaN",
            "1.0e+03",
            "47.0000001",
            "8.1234567",
            "1700000000.10",
            "abc",
            "1,5",
            " 1",
            "1 ",
            "0x10",
            "1e",
            "--1",
            "1.2.3",
            "98.470 m",
            "31.765973N",
        ] {
            let std = c.parse::<f64>().ok();
            let fast = parse_f64(c);
            assert!(
                std.map(f64::to_bits) == fast.map(f64::to_bits)
                    || std.is_some_and(f64::is_nan) && fast.is_some_and(f64::is_nan),
                "{c:?}: {std:?} against {fast:?}"
            );
        }
    }

    #[test]
    fn header_names_and_units_are_recognised() {
        let s = "Time,Latitude,Lng,Speed (km/h),Elevation,HDOP\n\
                 2024-05-01T10:00:00Z,47.1,8.5,36,400,0.9\n\
                 2024-05-01T10:00:01.5Z,47.1001,8.5,72,401,\n";
        let t = &read(s, &CsvOptions::default()).unwrap()[0];
        assert_eq!(t.fixes.len(), 2);
        let (a, b) = (&t.fixes[0], &t.fixes[1]);
        assert_eq!(a.utc_s, Some(1_714_557_600.0));
        assert_eq!(b.time_s - a.time_s, 1.5);
        assert!((a.speed_mps.unwrap() - 10.0).abs() < 1e-12);
        assert!((b.speed_mps.unwrap() - 20.0).abs() < 1e-12);
        assert_eq!((a.alt_m, a.hdop, b.hdop), (Some(400.0), Some(0.9), None));
        assert!(t.warnings.is_empty());
    }

    #[test]
    fn unix_milliseconds_and_semicolons() {
        let s =
            "timestamp;lat;lon;speed_mph\n1714557600000;47.1;8.5;10\n1714557601000;47.1;8.5;20\n";
        let t = &read(s, &CsvOptions::default()).unwrap()[0];
        assert_eq!(t.fixes[1].time_s, 1_714_557_601.0);
        assert!((t.fixes[0].speed_mps.unwrap() - 4.4704).abs() < 1e-12);
    }

    #[test]
    fn headerless_with_a_mapping() {
        let s = "x,1714557600,47.1,8.5,5\nx,1714557601,47.1,8.5,6\n";
        let mut o = CsvOptions {
            speed_unit: Some(SpeedUnit::Kmh),
            ..CsvOptions::default()
        };
        for m in ["time=2", "lat=3", "lon=4", "speed=5"] {
            o.columns.push(m.parse().unwrap());
        }
        let t = &read(s, &o).unwrap()[0];
        assert_eq!(t.fixes.len(), 2);
        assert!((t.fixes[1].speed_mps.unwrap() - 6.0 / 3.6).abs() < 1e-12);
        let e = read(s, &CsvOptions::default()).unwrap_err().to_string();
        assert!(e.contains("t.csv: line 1") && e.contains("--col"), "{e}");
    }

    #[test]
    fn bad_cell_names_file_line_and_column() {
        let s = "time,lat,lon\n1,47,8\n2,47.0x,8\n";
        let e = read(s, &CsvOptions::default()).unwrap_err().to_string();
        assert_eq!(
            e,
            "t.csv: line 3, column `lat`: `47.0x` is not a number (a latitude: degrees, with N/S or degrees and minutes)"
        );
    }

    #[test]
    fn vehicles_split_or_picked() {
        let s = "vehicle_id,timestamp,latitude,longitude\n\
                 7,2015-12-30T00:00:00-06:00,30,-97\n\
                 9,2015-12-30T00:00:05-06:00,30,-97\n\
                 7,2015-12-30T00:01:00-06:00,30.001,-97\n";
        let all = read(s, &CsvOptions::default()).unwrap();
        assert_eq!(all.len(), 2);
        let s2 = s.replace("7,2015-12-30T00:00:00", "7,2015-12-30T00:02:00");
        let sorted = read(&s2, &CsvOptions::default()).unwrap();
        assert_eq!(sorted[0].fixes[0].utc_s, Some(1_451_455_260.0));
        assert!(
            sorted[0]
                .warnings
                .iter()
                .any(|w| w.contains("sorted by time")),
            "{:?}",
            sorted[0].warnings
        );
        assert_eq!(all[0].name, "t.csv vehicle 7");
        assert_eq!(all[0].fixes.len(), 2);
        // -06:00 is six hours behind UTC.
        assert_eq!(all[0].fixes[0].utc_s, Some(1_451_455_200.0));
        let o = CsvOptions {
            vehicle: Some("9".into()),
            ..CsvOptions::default()
        };
        assert_eq!(read(s, &o).unwrap().len(), 1);
        let o = CsvOptions {
            vehicle: Some("8".into()),
            ..CsvOptions::default()
        };
        let e = read(s, &o).unwrap_err().to_string();
        assert!(e.contains("vehicle `8`") && e.contains("7, 9"), "{e}");
    }

    #[test]
    fn date_and_time_columns_combine() {
        let s = "No,Latitude,Longitude,Speed,Date,Time\n1,45.5,-77.7,0.89,2020/02/14,18:04:30\n";
        let t = &read(s, &CsvOptions::default()).unwrap()[0];
        assert_eq!(t.fixes[0].utc_s, Some(1_581_703_470.0));
        // `Speed` without a unit: m/s, with a warning saying so.
        assert_eq!(t.fixes[0].speed_mps, Some(0.89));
        assert!(t.warnings[0].contains("read as m/s"), "{:?}", t.warnings);
    }
}
