//! NREL FASTSim 3 drive cycles (PyPI `fastsim` 3.1, `fastsim.Cycle`): reading its CSV files and
//! writing its CSV and JSON forms.
//!
//! FASTSim's CSV has a column per field with the unit in the name (`time_seconds`,
//! `speed_meters_per_second`, `grade`, and the aliases its reader accepts: `time`, `cycSecs`,
//! `speed`, `cycMps`, `…_kilometers_per_hour`, `…_miles_per_hour`, `grade_percent`, …), one row
//! per sample. Its grade at sample i is the grade of the stretch from sample i−1 to i (its
//! elevation is `init_elev_meters` + Σ sin(atan(grade_i))·speed_i·dt_i), where drivecycle's grade
//! at sample k is that of the step from k to k+1: the reader and the writer shift it by one.
//! A CSV cannot carry an elevation (FASTSim rejects an `elev_meters` column and starts at its
//! default 121.92 m); the JSON form carries `init_elev_meters`, the cycle's first altitude.

use std::io::{BufRead, BufReader, Chain, Cursor, Read, Write};
use std::path::Path;

use crate::{Cycle, CycleError};

/// m/s in one mile per hour (1 mile = 1609.344 m exactly).
const MPS_PER_MPH: f64 = 0.447_04;

/// What a column of a FASTSim cycle CSV holds.
#[derive(Clone, Copy, PartialEq)]
enum Field {
    /// Time, in s per unit of the column.
    Time(f64),
    /// Speed, in m/s per unit.
    Speed(f64),
    /// Grade, as rise/run per unit.
    Grade(f64),
    /// Read by FASTSim but not by a drivecycle cycle (charging power, ambient temperature,
    /// solar load).
    Other,
}

/// The column names FASTSim 3.1's `Cycle` reader accepts (its error message lists them).
fn field(name: &str) -> Option<Field> {
    const KMH: f64 = 1.0 / 3.6;
    Some(match name {
        "cycSecs" | "cycSecs_seconds" | "time" | "time_seconds" => Field::Time(1.0),
        "cycSecs_minutes" | "time_minutes" => Field::Time(60.0),
        "cycSecs_hours" | "time_hours" => Field::Time(3600.0),
        "cycMps"
        | "cycMps_meters_per_second"
        | "speed"
        | "speed_meters_per_second"
        | "speed_mps"
        | "speed_mps_meters_per_second" => Field::Speed(1.0),
        "cycMps_kilometers_per_hour"
        | "speed_kilometers_per_hour"
        | "speed_mps_kilometers_per_hour" => Field::Speed(KMH),
        "cycMps_miles_per_hour" | "speed_miles_per_hour" | "speed_mps_miles_per_hour" => {
            Field::Speed(MPS_PER_MPH)
        }
        "cycGrade" | "cycGrade_ratio" | "grade" | "grade_ratio" => Field::Grade(1.0),
        "cycGrade_percent" | "grade_percent" => Field::Grade(0.01),
        n if n.starts_with("pwr_max_charge")
            || n.starts_with("temp_amb_air")
            || n.starts_with("pwr_solar_load") =>
        {
            Field::Other
        }
        _ => return None,
    })
}

/// Whether a CSV header line is a FASTSim cycle's: a FASTSim time and speed column, and no
/// column FASTSim would not read (so a drivecycle trace, `time_s,speed_kmh,…`, never is).
pub fn is_fastsim_header(line: &str) -> bool {
    let names: Vec<&str> = line.trim_end().split(',').map(str::trim).collect();
    let fields: Option<Vec<Field>> = names.iter().map(|n| field(n)).collect();
    fields.is_some_and(|f| {
        f.iter().any(|x| matches!(x, Field::Time(_)))
            && f.iter().any(|x| matches!(x, Field::Speed(_)))
    })
}

/// Reads a FASTSim cycle CSV. Errors name `origin`, the line and the column.
pub fn read_fastsim_csv(origin: &str, rdr: impl BufRead) -> Result<Cycle, CycleError> {
    let err = |line: u64, message: String| CycleError::Parse {
        origin: origin.to_string(),
        line,
        message,
    };
    let mut lines = rdr.lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => return Err(err(1, e.to_string())),
        None => return Err(err(1, "empty file".into())),
    };
    let names: Vec<String> = header
        .trim_start_matches('\u{feff}')
        .trim_end()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut fields = Vec::with_capacity(names.len());
    for n in &names {
        fields.push(field(n).ok_or_else(|| {
            err(
                1,
                format!("column `{n}` is not one FASTSim 3's cycle reader accepts"),
            )
        })?);
    }
    let find = |want: fn(&Field) -> bool, what: &str| {
        let hits: Vec<usize> = (0..fields.len()).filter(|&i| want(&fields[i])).collect();
        match hits.as_slice() {
            [i] => Ok(Some(*i)),
            [] => Ok(None),
            _ => Err(err(1, format!("more than one {what} column"))),
        }
    };
    let time_col = find(|f| matches!(f, Field::Time(_)), "time")?
        .ok_or_else(|| err(1, "no time column (`time_seconds`)".into()))?;
    let speed_col = find(|f| matches!(f, Field::Speed(_)), "speed")?
        .ok_or_else(|| err(1, "no speed column (`speed_meters_per_second`)".into()))?;
    let grade_col = find(|f| matches!(f, Field::Grade(_)), "grade")?;
    let scale = |i: usize| match fields[i] {
        Field::Time(k) | Field::Speed(k) | Field::Grade(k) => k,
        Field::Other => 1.0,
    };
    let (kt, kv) = (scale(time_col), scale(speed_col));
    let kg = grade_col.map(scale).unwrap_or(1.0);

    let (mut t, mut v, mut g) = (Vec::new(), Vec::new(), Vec::new());
    for (i, line) in lines.enumerate() {
        let no = i as u64 + 2;
        let line = line.map_err(|e| err(no, e.to_string()))?;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(err(
                no,
                format!("{} fields; the header has {}", cells.len(), names.len()),
            ));
        }
        let num = |c: usize| -> Result<f64, CycleError> {
            let s = cells[c].trim();
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        no,
                        format!(
                            "column {} `{}`: `{s}` is not a finite number",
                            c + 1,
                            names[c]
                        ),
                    )
                })
        };
        t.push(num(time_col)? * kt);
        v.push(num(speed_col)? * kv);
        if let Some(c) = grade_col {
            g.push(num(c)? * kg);
        }
    }
    let mut c = Cycle::new(origin, t, v)?;
    if grade_col.is_some() {
        // FASTSim's grade i is of the stretch ending at sample i; drivecycle's k of the one
        // starting at k.
        let n = g.len();
        c.grade = Some((0..n).map(|k| g[(k + 1).min(n - 1)]).collect());
    }
    Ok(c)
}

/// A cycle input after a look at its first line.
pub(crate) enum Sniffed<R> {
    /// A FASTSim cycle CSV, read.
    Fastsim(Cycle),
    /// Anything else: the input again, whole, for the trace reader.
    Other(Chain<Cursor<Vec<u8>>, BufReader<R>>),
}

/// Reads the first line of `rdr`: a FASTSim header makes the whole input a FASTSim cycle;
/// otherwise the input is handed back unread (streaming, nothing buffered but that line).
pub(crate) fn sniff<R: Read>(origin: &str, rdr: R) -> Result<Sniffed<R>, CycleError> {
    let mut r = BufReader::new(rdr);
    let mut first = Vec::new();
    r.read_until(b'\n', &mut first)
        .map_err(|e| CycleError::Parse {
            origin: origin.to_string(),
            line: 1,
            message: e.to_string(),
        })?;
    let fastsim = std::str::from_utf8(&first)
        .is_ok_and(|h| is_fastsim_header(h.trim_start_matches('\u{feff}')));
    let whole = Cursor::new(first).chain(r);
    if fastsim {
        read_fastsim_csv(origin, BufReader::new(whole)).map(Sniffed::Fastsim)
    } else {
        Ok(Sniffed::Other(whole))
    }
}

/// The FASTSim cycle at `path`, when the file is one (judged by its header; a `.parquet` file
/// never is).
pub(crate) fn read_path_if_fastsim(path: &Path) -> Result<Option<Cycle>, CycleError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))
    {
        return Ok(None);
    }
    // A folder opens on Unix and fails at the first read ("line 1: Is a directory").
    if path.is_dir() {
        return Err(CycleError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                format!(
                    "a folder, not a trace file: name the trace files in it ({})",
                    path.join("*.csv").display()
                ),
            ),
        });
    }
    let f = std::fs::File::open(path).map_err(|source| CycleError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    match sniff(&path.display().to_string(), f)? {
        Sniffed::Fastsim(c) => Ok(Some(c)),
        Sniffed::Other(_) => Ok(None),
    }
}

/// FASTSim's grade column for a cycle: the grade of the stretch ending at each sample (the
/// first sample gets its own), 0 without a grade.
fn fastsim_grade(c: &Cycle) -> Vec<f64> {
    let n = c.len();
    (0..n).map(|i| c.grade_at(i.saturating_sub(1))).collect()
}

/// Writes a cycle as a FASTSim 3 cycle CSV: `time_seconds,speed_meters_per_second,grade`.
pub fn write_fastsim_csv(c: &Cycle, mut w: impl Write) -> std::io::Result<()> {
    writeln!(w, "time_seconds,speed_meters_per_second,grade")?;
    for ((t, v), g) in c.time_s.iter().zip(&c.speed_mps).zip(fastsim_grade(c)) {
        writeln!(w, "{t},{v},{g}")?;
    }
    Ok(())
}

/// Writes a cycle in FASTSim 3's JSON form: `init_elev_meters` (the cycle's first altitude, when
/// it has one), `time_seconds`, `speed_meters_per_second`, `grade`; `fastsim.Cycle.from_file`
/// reads it.
pub fn write_fastsim_json(c: &Cycle, mut w: impl Write) -> std::io::Result<()> {
    fn list(w: &mut impl Write, key: &str, xs: &[f64]) -> std::io::Result<()> {
        write!(w, "  \"{key}\": [")?;
        for (i, x) in xs.iter().enumerate() {
            write!(w, "{}{x}", if i > 0 { ", " } else { "" })?;
        }
        write!(w, "]")
    }
    writeln!(w, "{{")?;
    if let Some(a) = c.altitude_m.as_ref().and_then(|a| a.first()) {
        writeln!(w, "  \"init_elev_meters\": {a},")?;
    }
    list(&mut w, "time_seconds", &c.time_s)?;
    writeln!(w, ",")?;
    list(&mut w, "speed_meters_per_second", &c.speed_mps)?;
    writeln!(w, ",")?;
    list(&mut w, "grade", &fastsim_grade(c))?;
    writeln!(w, "\n}}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder named as a trace says so, and what to name instead.
    #[test]
    fn a_folder_is_not_read_as_a_trace() {
        let dir = std::env::temp_dir().join(format!("drivecycle-folder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let name = dir.display().to_string();
        for e in [
            Cycle::load(&name).unwrap_err(),
            Cycle::load_segments(&name).unwrap_err(),
        ] {
            let m = e.to_string();
            assert_eq!(
                m,
                format!(
                    "{name}: a folder, not a trace file: name the trace files in it ({name}/*.csv)"
                )
            );
        }
        std::fs::remove_dir(&dir).unwrap();
    }

    #[test]
    fn headers_are_told_apart() {
        assert!(is_fastsim_header(
            "time_seconds,speed_meters_per_second,grade,pwr_max_charge_watts,temp_amb_air_kelvin,pwr_solar_load_watts"
        ));
        assert!(is_fastsim_header("cycSecs,cycMps\r\n"));
        assert!(!is_fastsim_header("time_s,speed_kmh,grade_pct"));
        assert!(!is_fastsim_header(
            "time_seconds,speed_meters_per_second,altitude_m"
        ));
        assert!(!is_fastsim_header("time_seconds,grade"));
    }

    #[test]
    fn units_and_the_grade_shift() {
        // 36 km/h = 10 m/s; 10 % is 0.1; FASTSim's grade at t = 1 s is that of 0 → 1 s.
        let csv = "time_seconds,speed_kilometers_per_hour,grade_percent\n0,0,0\n1,36,10\n2,36,-5\n";
        let c = read_fastsim_csv("f.csv", csv.as_bytes()).unwrap();
        assert_eq!(c.time_s, vec![0.0, 1.0, 2.0]);
        assert_eq!(c.speed_mps, vec![0.0, 10.0, 10.0]);
        assert_eq!(c.grade, Some(vec![0.1, -0.05, -0.05]));
        let mut out = Vec::new();
        write_fastsim_csv(&c, &mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "time_seconds,speed_meters_per_second,grade\n0,0,0.1\n1,10,0.1\n2,10,-0.05\n"
        );
        // 1 mph = 0.44704 m/s exactly.
        let c =
            read_fastsim_csv("m.csv", "time,speed_miles_per_hour\n0,0\n1,10\n".as_bytes()).unwrap();
        assert!((c.speed_mps[1] - 4.4704).abs() < 1e-12);
    }

    #[test]
    fn bad_rows_name_their_line_and_column() {
        let e = read_fastsim_csv(
            "b.csv",
            "time_seconds,speed_meters_per_second\n0,0\n1,x\n".as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("b.csv: line 3") && e.contains("column 2 `speed_meters_per_second`"),
            "{e}"
        );
        let e = read_fastsim_csv(
            "s.csv",
            "time_seconds,speed_meters_per_second\n0,0\n1\n".as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 3") && e.contains("1 fields"), "{e}");
        let e = read_fastsim_csv(
            "t.csv",
            "time_seconds,speed_meters_per_second\n0,0\n0,1\n".as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("strictly increase"), "{e}");
    }
}
