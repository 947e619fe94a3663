use std::io::Read;
use std::path::Path;

use drivecycle_trace::{Columns, Trace, TracePoint, TraceWriter};

use crate::CycleError;

/// km/h in one m/s (exact).
pub use drivecycle_trace::KMH_PER_MPS;

/// Length of road over which grade is fitted to altitude, m (see `Cycle::grade_from_altitude`).
pub const GRADE_WINDOW_M: f64 = 100.0;

/// Fastest speed a cycle may hold, m/s (1000 km/h: above any road vehicle, so a larger value is
/// a corrupt or mis-scaled file; it also keeps distances and energies finite).
pub const MAX_SPEED_MPS: f64 = 1000.0 / KMH_PER_MPS;

/// Largest time a cycle may hold, in magnitude, s (about 31 700 years: Unix times fit).
pub const MAX_TIME_S: f64 = 1e12;

/// Largest altitude a cycle may hold, in magnitude, m (100 km, the edge of space: no road is
/// near it, and the grade fitted to altitudes stays finite).
pub const MAX_ALTITUDE_M: f64 = 1e5;

/// Steepest grade a cycle may hold, in magnitude, as rise over run (1000 %: the steepest
/// roads are about 35 %, so a larger value is a corrupt or mis-scaled file).
pub const MAX_GRADE: f64 = 10.0;

/// A time–speed trace: a standard drive cycle, a built cycle or a logged trace.
///
/// SI inside: seconds, m/s, and road grade as a fraction (rise over run). Samples need not be
/// evenly spaced, but time strictly increases and every value is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle {
    /// Where it came from: a bundled name or a file path.
    pub name: String,
    /// Sample times, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Speed at each sample, m/s, ≥ 0.
    pub speed_mps: Vec<f64>,
    /// Road grade at each sample (rise/run), when the source gives it.
    pub grade: Option<Vec<f64>>,
    /// Altitude at each sample, m, when the source gives it.
    pub altitude_m: Option<Vec<f64>>,
}

impl Cycle {
    /// A cycle from times (s) and speeds (m/s), checked.
    pub fn new(
        name: impl Into<String>,
        time_s: Vec<f64>,
        speed_mps: Vec<f64>,
    ) -> Result<Self, CycleError> {
        let c = Cycle {
            name: name.into(),
            time_s,
            speed_mps,
            grade: None,
            altitude_m: None,
        };
        c.validate()?;
        Ok(c)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Last time minus first time, s.
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Trapezoidal integral of speed over time, m.
    pub fn distance_m(&self) -> f64 {
        self.time_s
            .windows(2)
            .zip(self.speed_mps.windows(2))
            .map(|(t, v)| (t[1] - t[0]) * 0.5 * (v[0] + v[1]))
            .sum()
    }

    /// Grade at sample `i` (0 when the cycle has none).
    pub fn grade_at(&self, i: usize) -> f64 {
        self.grade
            .as_ref()
            .and_then(|g| g.get(i).copied())
            .unwrap_or(0.0)
    }

    /// Checks the invariants every consumer relies on.
    pub fn validate(&self) -> Result<(), CycleError> {
        let bad = |message: String| CycleError::Invalid {
            origin: self.name.clone(),
            message,
        };
        let n = self.time_s.len();
        if n < 2 {
            return Err(bad(format!("a cycle needs at least 2 samples, found {n}")));
        }
        if self.speed_mps.len() != n {
            return Err(bad(format!(
                "{n} times but {} speeds",
                self.speed_mps.len()
            )));
        }
        if self.samples_sound() {
            return Ok(());
        }
        for (what, col) in [("grade", &self.grade), ("altitude", &self.altitude_m)] {
            if let Some(c) = col {
                if c.len() != n {
                    return Err(bad(format!("{n} times but {} {what} values", c.len())));
                }
                if let Some(i) = c.iter().position(|x| !x.is_finite()) {
                    return Err(bad(format!("{what} at sample {i} is not a finite number")));
                }
                let (limit, unit) = if what == "grade" {
                    (MAX_GRADE, "(rise over run, 10 = 1000 %)")
                } else {
                    (MAX_ALTITUDE_M, "m")
                };
                if let Some(i) = c.iter().position(|x| x.abs() > limit) {
                    return Err(bad(format!(
                        "{what} at sample {i} is {}; expected within ±{limit} {unit}",
                        c[i]
                    )));
                }
            }
        }
        for i in 0..n {
            let (t, v) = (self.time_s[i], self.speed_mps[i]);
            if !t.is_finite() || t.abs() > MAX_TIME_S {
                return Err(bad(format!(
                    "time at sample {i} is {t} s; expected a finite value within ±{MAX_TIME_S:e} s"
                )));
            }
            if !v.is_finite() || !(0.0..=MAX_SPEED_MPS).contains(&v) {
                return Err(bad(format!(
                    "speed at sample {i} (t = {t} s) is {v} m/s; expected a finite value from 0 to \
                     {MAX_SPEED_MPS:.1} m/s (1000 km/h)"
                )));
            }
            if i > 0 && t <= self.time_s[i - 1] {
                return Err(bad(format!(
                    "time goes from {} s to {t} s at sample {i}; it must strictly increase",
                    self.time_s[i - 1]
                )));
            }
        }
        Ok(())
    }

    /// Whether every sample passes [`Cycle::validate`]'s checks (its lengths aside), in passes
    /// without an early exit that the compiler vectorises: a simulation validates its cycle on
    /// every run, and the walk that finds the first bad sample cost 5 % of a UDDS run.
    /// `x.abs() <= limit` is false for NaN and ±∞ as the walk's `is_finite` checks are.
    fn samples_sound(&self) -> bool {
        let within = |c: &[f64], limit: f64| c.iter().fold(true, |ok, x| ok & (x.abs() <= limit));
        let (t, v) = (&self.time_s, &self.speed_mps);
        let columns = [(&self.grade, MAX_GRADE), (&self.altitude_m, MAX_ALTITUDE_M)]
            .into_iter()
            .all(|(c, limit)| {
                c.as_ref()
                    .is_none_or(|c| c.len() == t.len() && within(c, limit))
            });
        columns
            && within(t, MAX_TIME_S)
            && v.iter()
                .fold(true, |ok, x| ok & (0.0..=MAX_SPEED_MPS).contains(x))
            && t.iter().zip(&t[1..]).fold(true, |ok, (a, b)| ok & (b > a))
    }

    /// A cycle from one segment of a trace: its times, speeds, and grade (from `grade_pct`, or
    /// else from altitude over distance). Samples that lack a grade or an altitude get one
    /// interpolated in time from their neighbours (held at the ends). A trace of several
    /// segments is refused: see [`Cycle::from_segments`].
    pub fn from_trace(t: &Trace) -> Result<Self, CycleError> {
        let segments = t.segments().count();
        if segments > 1 {
            return Err(CycleError::Segments {
                origin: t.name.clone(),
                segments,
            });
        }
        let time_s = t.time_s();
        let mut c = Cycle {
            name: t.name.clone(),
            speed_mps: t.speed_mps(),
            grade: bridge(&time_s, t.points.iter().map(|p| p.grade)),
            altitude_m: bridge(&time_s, t.points.iter().map(|p| p.alt_m)),
            time_s,
        };
        c.validate()?;
        if c.grade.is_none() && c.altitude_m.is_some() {
            c.grade = Some(c.grade_from_altitude());
        }
        Ok(c)
    }

    /// One cycle per segment of each trace, in order (segments of fewer than 2 samples carry
    /// no time or distance and are left out). Fails when none is left.
    pub fn from_segments(traces: &[Trace]) -> Result<Vec<Self>, CycleError> {
        let mut out = Vec::new();
        for t in traces {
            for s in t.segment_traces() {
                if s.len() >= 2 {
                    out.push(Cycle::from_trace(&s)?);
                }
            }
        }
        if out.is_empty() {
            return Err(CycleError::Invalid {
                origin: traces.first().map(|t| t.name.clone()).unwrap_or_default(),
                message: "no segment has 2 samples or more".into(),
            });
        }
        Ok(out)
    }

    /// The cycle as a one-segment trace (no position), for the trace writer.
    pub fn to_trace(&self) -> Trace {
        let points = (0..self.len())
            .map(|i| TracePoint {
                alt_m: self.altitude_m.as_ref().and_then(|a| a.get(i).copied()),
                grade: self.grade.as_ref().and_then(|g| g.get(i).copied()),
                ..TracePoint::new(self.time_s[i], self.speed_mps[i])
            })
            .collect();
        Trace {
            name: self.name.clone(),
            points,
            ..Trace::default()
        }
    }

    /// Reads a cycle from a file: see [`Cycle::from_csv_reader`]. A `.parquet` file is read
    /// as the trace schema's Parquet form (same columns; see `drivecycle_trace::read_path`).
    pub fn from_csv_path(path: &Path) -> Result<Self, CycleError> {
        if let Some(c) = crate::fastsim::read_path_if_fastsim(path)? {
            return Ok(c);
        }
        Self::one(
            drivecycle_trace::read_path(path)?,
            path.display().to_string(),
        )
    }

    /// Reads one cycle from a trace CSV (the schema of `drivecycle-trace`): `time_s` and
    /// `speed_kmh` (or `speed_mps`), optionally `grade_pct` or `altitude_m`; other columns are
    /// ignored. When only altitude is given the grade is derived from it over distance. A file
    /// of several segments is refused ([`CycleError::Segments`]): read it with
    /// [`Cycle::segments_from_csv_reader`]. A FASTSim 3 cycle CSV, told by its header
    /// (`time_seconds,speed_meters_per_second,…`), is read as FASTSim reads it
    /// ([`crate::fastsim`]).
    pub fn from_csv_reader(origin: impl Into<String>, rdr: impl Read) -> Result<Self, CycleError> {
        let origin = origin.into();
        let rdr = match crate::fastsim::sniff(&origin, rdr)? {
            crate::fastsim::Sniffed::Fastsim(c) => return Ok(c),
            crate::fastsim::Sniffed::Other(r) => r,
        };
        Self::one(drivecycle_trace::read_csv(origin.clone(), rdr)?, origin)
    }

    /// Every segment of a trace file (CSV, or Parquet by its `.parquet` name) as its own
    /// cycle: see [`Cycle::from_segments`].
    pub fn segments_from_csv_path(path: &Path) -> Result<Vec<Self>, CycleError> {
        if let Some(c) = crate::fastsim::read_path_if_fastsim(path)? {
            return Ok(vec![c]);
        }
        Self::from_segments(&drivecycle_trace::read_path(path)?)
    }

    /// Every segment of a trace CSV as its own cycle: see [`Cycle::from_segments`].
    pub fn segments_from_csv_reader(
        origin: impl Into<String>,
        rdr: impl Read,
    ) -> Result<Vec<Self>, CycleError> {
        let origin = origin.into();
        let rdr = match crate::fastsim::sniff(&origin, rdr)? {
            crate::fastsim::Sniffed::Fastsim(c) => return Ok(vec![c]),
            crate::fastsim::Sniffed::Other(r) => r,
        };
        Self::from_segments(&drivecycle_trace::read_csv(origin, rdr)?)
    }

    fn one(segments: Vec<Trace>, origin: String) -> Result<Self, CycleError> {
        match segments.as_slice() {
            [t] => Cycle::from_trace(t),
            _ => Err(CycleError::Segments {
                origin,
                segments: segments.len(),
            }),
        }
    }

    /// Grade from altitude over travelled distance: at each sample, the least-squares slope of
    /// altitude against distance over the samples within ±[`GRADE_WINDOW_M`]/2 of it along the
    /// road; 0 where that stretch spans less than 10 m (the vehicle has not moved yet), and
    /// clamped to ±30 % so altitude noise cannot invent cliffs.
    ///
    /// A fit over a stretch, not a difference of neighbours: GPS altitude scatters by metres
    /// from fix to fix, and over the 4–10 m a car covers between fixes that is a grade of tens
    /// of percent. Over 100 m, 1.5 m of independent scatter per fix at 4 m spacing leaves about
    /// 1 % of grade (σ/√(n·W²/12) with n = 25), while any climb longer than the window is kept.
    fn grade_from_altitude(&self) -> Vec<f64> {
        let Some(alt) = &self.altitude_m else {
            return vec![0.0; self.len()];
        };
        let n = self.len();
        let mut s = vec![0.0; n];
        for i in 1..n {
            s[i] = s[i - 1]
                + (self.time_s[i] - self.time_s[i - 1])
                    * 0.5
                    * (self.speed_mps[i] + self.speed_mps[i - 1]);
        }
        // Prefix sums of x, x², y, xy, with distance taken from the start of the trace (x) and
        // altitude from its first sample (y), so the sums stay small against their differences.
        let mut acc = vec![[0.0f64; 4]; n + 1];
        for i in 0..n {
            let (x, y) = (s[i], alt[i] - alt[0]);
            let a = acc[i];
            acc[i + 1] = [a[0] + x, a[1] + x * x, a[2] + y, a[3] + x * y];
        }
        let half = 0.5 * GRADE_WINDOW_M;
        let (mut lo, mut hi) = (0usize, 0usize);
        (0..n)
            .map(|i| {
                while s[lo] < s[i] - half {
                    lo += 1;
                }
                while hi + 1 < n && s[hi + 1] <= s[i] + half {
                    hi += 1;
                }
                if s[hi] - s[lo] < 10.0 {
                    return 0.0;
                }
                let (a, b) = (acc[lo], acc[hi + 1]);
                let k = (hi + 1 - lo) as f64;
                let (sx, sxx, sy, sxy) = (b[0] - a[0], b[1] - a[1], b[2] - a[2], b[3] - a[3]);
                let var = sxx - sx * sx / k;
                if var <= 0.0 {
                    return 0.0;
                }
                ((sxy - sx * sy / k) / var).clamp(-0.3, 0.3)
            })
            .collect()
    }

    /// Writes the cycle CSV format (`time_s,speed_kmh[,grade_pct]`) with the trace writer.
    pub fn write_csv(&self, w: impl std::io::Write) -> std::io::Result<()> {
        let columns = Columns {
            grade: self.grade.is_some(),
            ..Columns::CYCLE
        };
        let mut tw = TraceWriter::new(w, columns)?;
        for p in &self.to_trace().points {
            tw.write(p)?;
        }
        tw.finish().map(drop)
    }

    /// Loads a bundled cycle by name, or else a trace file (CSV or `.parquet`) at that path.
    pub fn load(name_or_path: &str) -> Result<Self, CycleError> {
        if let Some(b) = crate::bundled(name_or_path) {
            return b.load();
        }
        let p = Path::new(name_or_path);
        if p.exists() {
            return Self::from_csv_path(p);
        }
        Err(CycleError::Unknown {
            name: name_or_path.to_string(),
            known: crate::BUNDLED
                .iter()
                .map(|b| b.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// Loads a bundled cycle by name (one cycle), or else every segment of the trace CSV at
    /// that path (CSV or `.parquet`), each as its own cycle.
    pub fn load_segments(name_or_path: &str) -> Result<Vec<Self>, CycleError> {
        let p = Path::new(name_or_path);
        if crate::bundled(name_or_path).is_none() && p.exists() {
            return Self::segments_from_csv_path(p);
        }
        Self::load(name_or_path).map(|c| vec![c])
    }
}

impl TryFrom<&Trace> for Cycle {
    type Error = CycleError;

    /// [`Cycle::from_trace`]: one segment of a trace as a cycle.
    fn try_from(t: &Trace) -> Result<Self, CycleError> {
        Cycle::from_trace(t)
    }
}

/// An optional per-sample value as a full column: `None` when no sample has it; gaps filled by
/// linear interpolation in time between the samples around them, held at the ends.
fn bridge(time_s: &[f64], vals: impl Iterator<Item = Option<f64>>) -> Option<Vec<f64>> {
    let v: Vec<Option<f64>> = vals.collect();
    let known: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_some()).collect();
    let (&first, &last) = (known.first()?, known.last()?);
    let at = |i: usize| v[i].unwrap_or(0.0);
    let mut out = Vec::with_capacity(v.len());
    let mut k = 0; // known[k] is the last known sample at or before i
    for i in 0..v.len() {
        if i <= first {
            out.push(at(first));
        } else if i >= last {
            out.push(at(last));
        } else {
            while known[k + 1] <= i {
                k += 1;
            }
            let (a, b) = (known[k], known[k + 1]);
            let u = if a == i {
                0.0
            } else {
                (time_s[i] - time_s[a]) / (time_s[b] - time_s[a])
            };
            out.push(at(a) + u * (at(b) - at(a)));
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_finds_every_bad_sample_the_quick_pass_lets_through_none() {
        let ok = || Cycle {
            name: "c".into(),
            time_s: vec![0.0, 1.0, 2.0, 3.0],
            speed_mps: vec![0.0, 1.0, 2.0, 0.0],
            grade: Some(vec![0.0, 0.01, -0.01, 0.0]),
            altitude_m: Some(vec![1300.0, 1301.0, 1300.5, 1300.0]),
        };
        assert!(ok().validate().is_ok());
        // Each breaks one check, at sample 2; the message names it as the walk does.
        type Break = fn(&mut Cycle);
        let cases: [(Break, &str); 10] = [
            (|c| c.time_s[2] = f64::NAN, "time at sample 2 is NaN"),
            (|c| c.time_s[2] = f64::INFINITY, "time at sample 2 is inf"),
            (
                |c| c.time_s[2] = 1.0,
                "time goes from 1 s to 1 s at sample 2",
            ),
            (
                |c| c.speed_mps[2] = f64::NAN,
                "speed at sample 2 (t = 2 s) is NaN",
            ),
            (
                |c| c.speed_mps[2] = -0.5,
                "speed at sample 2 (t = 2 s) is -0.5",
            ),
            (
                |c| c.speed_mps[2] = 278.0,
                "speed at sample 2 (t = 2 s) is 278",
            ),
            (
                |c| c.grade.as_mut().unwrap()[2] = f64::NAN,
                "grade at sample 2 is not a finite",
            ),
            (
                |c| c.grade.as_mut().unwrap()[2] = 10.5,
                "grade at sample 2 is 10.5",
            ),
            (
                |c| c.altitude_m.as_mut().unwrap()[2] = 2e5,
                "altitude at sample 2 is 200000",
            ),
            (
                |c| c.altitude_m.as_mut().unwrap().pop().map_or((), drop),
                "4 times but 3 altitude",
            ),
        ];
        for (break_it, says) in cases {
            let mut c = ok();
            break_it(&mut c);
            let m = c.validate().unwrap_err().to_string();
            assert!(m.contains(says), "{m} (expected {says:?})");
        }
        // The limits themselves are allowed.
        let mut c = ok();
        c.speed_mps[2] = MAX_SPEED_MPS;
        c.grade.as_mut().unwrap()[1] = -MAX_GRADE;
        assert!(c.validate().is_ok());
    }

    #[test]
    fn parses_and_measures() {
        // 0→10 m/s over 10 s then hold 10 s: 50 m + 100 m.
        let csv = "time_s,speed_kmh\n0,0\n10,36\n20,36\n";
        let c = Cycle::from_csv_reader("t", csv.as_bytes()).unwrap();
        assert_eq!(c.len(), 3);
        assert!((c.distance_m() - 150.0).abs() < 1e-12);
        assert_eq!(c.duration_s(), 20.0);
    }

    #[test]
    fn time_going_backwards_is_rejected_with_its_line_and_column() {
        let csv = "time_s,speed_kmh\n0,0\n2,5\n1,3\n";
        let e = Cycle::from_csv_reader("back.csv", csv.as_bytes()).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("back.csv: line 4, column 1 `time_s`"), "{m}");
    }

    #[test]
    fn nan_speed_names_its_line() {
        let csv = "time_s,speed_kmh\n0,0\n1,NaN\n";
        let m = Cycle::from_csv_reader("nan.csv", csv.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 3"), "{m}");
    }

    #[test]
    fn written_csv_has_no_float_noise_and_reads_back() {
        // 0.953 km/h becomes 0.26472… m/s inside; writing must give 0.953 again, not
        // 0.9530000000000001, and 12 must stay 12.
        let c =
            Cycle::from_csv_reader("w", "time_s,speed_kmh\n0,0.953\n0.5,12\n".as_bytes()).unwrap();
        let mut out = Vec::new();
        c.write_csv(&mut out).unwrap();
        assert_eq!(
            String::from_utf8(out.clone()).unwrap(),
            "time_s,speed_kmh\n0,0.953\n0.5,12\n"
        );
        let back = Cycle::from_csv_reader("w", out.as_slice()).unwrap();
        assert!((back.speed_mps[0] - c.speed_mps[0]).abs() < 1e-12);
    }

    #[test]
    fn empty_and_header_only_are_rejected() {
        assert!(Cycle::from_csv_reader("e", "".as_bytes()).is_err());
        assert!(Cycle::from_csv_reader("h", "time_s,speed_kmh\n".as_bytes()).is_err());
    }

    /// The cycle_csv fuzz target, 2026-12-17: a speed of `01e308` km/h was accepted and made
    /// the distance infinite. 1000 km/h is the limit; a time of 1e300 s is refused too, and
    /// Unix times are kept (the nmea target's replay found a first limit of 1e9 s too tight).
    #[test]
    fn absurd_speeds_and_times_are_rejected() {
        let e = Cycle::from_csv_reader("f", "time_s,speed_kmh\n0,0\n1,01e308\n".as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed at sample 1"), "{e}");
        assert!(Cycle::from_csv_reader("f", "time_s,speed_kmh\n0,0\n1,1000\n".as_bytes()).is_ok());
        assert!(
            Cycle::from_csv_reader("f", "time_s,speed_kmh\n0,0\n1,1000.1\n".as_bytes()).is_err()
        );
        assert!(
            Cycle::from_csv_reader("f", "time_s,speed_kmh\n0,0\n1e300,5\n".as_bytes()).is_err()
        );
        let unix = "time_s,speed_kmh\n1765900000,0\n1765900001,5\n";
        assert!(Cycle::from_csv_reader("f", unix.as_bytes()).is_ok());
        // The fuzzer's find (2026-12-17): an altitude of 1e308 m squared to infinity in the
        // grade's least-squares fit. Altitudes beyond ±100 km and grades beyond ±1000 % are
        // refused, naming the sample.
        let e = Cycle::from_csv_reader(
            "f",
            "time_s,speed_kmh,alt_m\n4,036,1e308\n8,27.8\n".as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("altitude at sample 0"), "{e}");
        let ok = "time_s,speed_kmh,alt_m\n0,36,8848\n1,36,8849\n";
        assert!(Cycle::from_csv_reader("f", ok.as_bytes()).is_ok());
        let steep = "time_s,speed_kmh,grade_pct\n0,36,1000.5\n1,36,0\n";
        let e = Cycle::from_csv_reader("f", steep.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("grade at sample 0"), "{e}");
        let road = "time_s,speed_kmh,grade_pct\n0,36,35\n1,36,-35\n";
        assert!(Cycle::from_csv_reader("f", road.as_bytes()).is_ok());
    }

    #[test]
    fn grade_from_altitude_on_a_steady_climb() {
        // 10 m/s for 10 s, rising 1 m per second: a 10 % grade.
        let csv: String = std::iter::once("time_s,speed_kmh,altitude_m\n".to_string())
            .chain((0..=10).map(|i| format!("{i},36,{i}\n")))
            .collect();
        let c = Cycle::from_csv_reader("g", csv.as_bytes()).unwrap();
        let g = c.grade.unwrap();
        assert!((g[5] - 0.1).abs() < 1e-9, "{}", g[5]);
    }

    #[test]
    fn grade_from_noisy_gps_altitude_is_the_road_not_the_noise() {
        // A 5 % road at 4 m/s, 1 s fixes (4 m apart), altitude scattered by +1.5, -1.5, 0 m in
        // turn: neighbouring fixes differ by up to 3 m over 8 m (37 %), the road by 5 %.
        let csv: String = std::iter::once("time_s,speed_mps,altitude_m\n".to_string())
            .chain((0..300).map(|i| {
                let noise = [1.5, -1.5, 0.0][i % 3];
                format!("{i},4,{}\n", 0.05 * 4.0 * i as f64 + noise)
            }))
            .collect();
        let c = Cycle::from_csv_reader("hill", csv.as_bytes()).unwrap();
        let g = c.grade.unwrap();
        // Away from the ends (where the window is half empty), within 1 % of grade of the road.
        for (i, g) in g.iter().enumerate().take(280).skip(20) {
            assert!((g - 0.05).abs() < 0.01, "sample {i}: {g}");
        }
    }

    /// The columns `drivecycle ingest` writes, two segments 86 400 s apart.
    const INGESTED: &str =
        "time_s,speed_kmh,segment,lat_deg,lon_deg,altitude_m,grade_pct,fix_type,filled\n\
        0,36,0,27.7,85.3,1300,,3,0\n\
        1,36,0,27.7,85.3,,,3,1\n\
        2,36,0,27.7,85.3,1302,,3,0\n\
        86400,18,1,27.7,85.3,,,,0\n\
        86401,18,1,27.7,85.3,,,,0\n";

    #[test]
    fn each_segment_is_its_own_cycle_and_the_silence_is_not_driving() {
        let c = Cycle::segments_from_csv_reader("dg.csv", INGESTED.as_bytes()).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[1].name, "dg.csv segment 1");
        // 10 m/s for 2 s = 20 m, then 5 m/s for 1 s = 5 m; 3 s of driving, not 86 401 s.
        assert!((c[0].distance_m() - 20.0).abs() < 1e-9);
        assert!((c[1].distance_m() - 5.0).abs() < 1e-9);
        assert_eq!(c[0].duration_s() + c[1].duration_s(), 3.0);
        let e = Cycle::from_csv_reader("dg.csv", INGESTED.as_bytes()).unwrap_err();
        assert!(matches!(e, CycleError::Segments { segments: 2, .. }), "{e}");
    }

    #[test]
    fn ingested_altitude_reaches_the_grade_across_a_missing_value() {
        let c = Cycle::segments_from_csv_reader("dg.csv", INGESTED.as_bytes()).unwrap();
        // 1300 m, (missing: 1301 m interpolated), 1302 m over 10 m steps: a 10 % climb.
        assert_eq!(c[0].altitude_m, Some(vec![1300.0, 1301.0, 1302.0]));
        let g = c[0].grade.as_ref().unwrap();
        assert!(g.iter().all(|g| (g - 0.1).abs() < 1e-9), "{g:?}");
        // The second segment has no altitude: no grade.
        assert_eq!(c[1].grade, None);
    }

    #[test]
    fn a_cycle_writes_and_reads_back_its_grade() {
        let c = Cycle::from_csv_reader(
            "g",
            "time_s,speed_kmh,grade_pct\n0,0,1.5\n1,3.6,-2\n".as_bytes(),
        )
        .unwrap();
        let mut out = Vec::new();
        c.write_csv(&mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "time_s,speed_kmh,grade_pct\n0,0,1.5\n1,3.6,-2\n"
        );
    }
}
