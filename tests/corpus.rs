//! The real corpus: `ingest` on every one of the 330 files of `../shared/data/gps-corpus`
//! (GPSBabel's test suite, listed in its PROVENANCE.md), checked against the targets of issue 8
//! item 6 that the CLI's outputs show:
//!
//! * every file gives a trace or a clear reason; a file whose own text holds a timed track (this
//!   test's scan: GPX `<trkpt>` with `<time>`, NMEA RMC/GGA with time and latitude, a CSV header
//!   naming latitude, longitude and a time or date) gives a trace without options;
//! * each segment's length (the trace's integral of speed) is within 0.5 % of the geodesic
//!   length through the fixes it kept (the report's `path_length_m`), for segments of 100 m or
//!   more;
//! * no resampled peak above 1.1 × the peak of the kept fixes themselves (`ingest
//!   --no-resample`: the receiver's speed where it reports one, else the speed between fixes);
//! * the same track in two formats (a name with `~csv`/`~gpx`…, or a sibling with the same stem
//!   and another extension) gives the same length within 0.5 % (tracks of 100 m or more, as for
//!   the length target), and a trace from each.
//!
//! Files are named with their reasons: those run with an option (`DISTANCE_TRUE`), GPSBabel's
//! test inputs with timed points but no drive (`NO_DRIVE`), and the misses left
//! (`KNOWN_MISSES`). It prints a per-file table and fails listing every miss not named; `CORPUS_TABLE=FILE` also writes the
//! table as Markdown (`scripts/corpus_table.sh` puts it into docs/ingest.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::util;

/// Files whose receiver speed integrates to a different length than the chords between their
/// fixes (MTK, SkyTraq, Garmin, DG-100 and Lezyne loggers: 0.6–7 % under; the report's
/// `distance_m` against `path_length_m`), run with `--distance-true`, which scales the
/// receiver's speed to the chords over 15 intervals on each side. Without it each misses the
/// 0.5 % length target.
const DISTANCE_TRUE: &[&str] = &[
    "reference/dg-388.gpx",
    "reference/skytraq-2.gpx",
    "reference/skytraq-2.gpx",
    "reference/track/dg100.gpx",
    "reference/track/lezyne_super_gps-garmin_fit-sample-bad-endian.gpx",
    "reference/skytraq-miniHomer2_8.gpx",
    "reference/track/24173415.CSV",
    "reference/track/24173415.gpx",
    "reference/track/bike~gpx.gpx",
    "reference/track/bike~unicsv.csv",
    "reference/track/datalog.gpx",
    "reference/track/dg100.gpx",
    "reference/track/garmin-oregon-700-output.gpx",
    "reference/track/garmin_g1000.csv",
    "reference/track/garmin_g1000~gpx.gpx",
    "reference/track/lezyne_super_gps-garmin_fit-sample-bad-endian.gpx",
    "reference/track/mtk_logger.csv",
    "reference/track/mtk_logger.gpx",
    "reference/track/mtk_logger_gp245_fw_v2.gpx",
    "reference/track/mtk_logger_m241.csv",
    "reference/track/mtk_logger_m241.gpx",
    "reference/track/mtk_logger_m241_alternate.csv",
    "reference/track/sbn-v13.gpx",
    "reference/track/sbn.gpx",
    "reference/track/wahoo-element-bolt.gpx",
];

/// The options a file is run with (both runs: resampled and `--no-resample`).
fn options_for(rel: &str) -> &'static [&'static str] {
    if DISTANCE_TRUE.contains(&rel) {
        &["--distance-true"]
    } else {
        &[]
    }
}

/// GPSBabel's own test inputs that hold timed points but no drive: each gives a clear reason
/// and no trace, and is no miss.
const NO_DRIVE: &[(&str, &str)] = &[
    (
        "reference/dop-hdop.csv",
        "DOP-filter test: 2 fixes, one with HDOP above 5, one 2D",
    ),
    (
        "reference/dop-vdop.csv",
        "DOP-filter test: 2 fixes, one with HDOP above 5, one 2D",
    ),
    (
        "reference/dop-test.gpx",
        "DOP-filter test: 3 fixes, two with HDOP above 5, one 2D",
    ),
    (
        "reference/dotnet~csv.csv",
        "waypoints dated 0001-01-01, 70 km apart at one time",
    ),
    (
        "reference/humminbird~hwr.csv",
        "waypoints 1000 km apart, times without dates",
    ),
    (
        "reference/igc1_baro.gpx",
        "a barometric IGC track: every point at (0, 0)",
    ),
    (
        "reference/track/garmin-vivosmart-hr.gpx",
        "a watch without GPS: every point at (0, 0)",
    ),
    ("reference/localgmttime.csv", "2 waypoints 100 years apart"),
    (
        "reference/unicsv-local.csv",
        "a date-format test: one place, dates months apart",
    ),
    (
        "reference/unicsv-local~csv.csv",
        "a date-format test: one place, dates months apart",
    ),
    (
        "reference/unicsv-local~gpx.csv",
        "a date-format test: one place, dates months apart",
    ),
    (
        "reference/unicsv-utc.csv",
        "a date-format test: one place, dates months apart",
    ),
    (
        "reference/xsddatetime~kml.csv",
        "an XSD date-format test: one place, dates years apart",
    ),
    (
        "reference/track/addmultipledays.csv",
        "one place an hour apart: every fix its own segment",
    ),
    (
        "reference/track/addmultipledaysbkw.nmea",
        "one place an hour apart: every fix its own segment",
    ),
    (
        "reference/track/addmultipledaysfwd.nmea",
        "one place an hour apart: every fix its own segment",
    ),
    (
        "reference/track/addmultipledaysmid.nmea",
        "one place an hour apart: every fix its own segment",
    ),
    (
        "reference/track/interptrack.csv",
        "an interpolation test: 78 km between fixes 0.3 s apart",
    ),
    (
        "reference/track/interptrack.gpx",
        "an interpolation test: 78 km between fixes 0.3 s apart",
    ),
    (
        "reference/track/tinterptrack.csv",
        "an interpolation test: hundreds of km a second",
    ),
    (
        "reference/track/tinterptrack.gpx",
        "an interpolation test: hundreds of km a second",
    ),
    (
        "reference/track/simpletrack.gpx",
        "2 fixes 600 km apart in 10 s",
    ),
    (
        "reference/track/nmeadate.gpx",
        "6 fixes, 2 without a 3D fix, the rest days apart",
    ),
    (
        "reference/track/nmeadate.nmea",
        "6 fixes, 2 without a 3D fix, the rest days apart",
    ),
    (
        "reference/track/opentracks~kml.gpx",
        "2 fixes, each its own segment",
    ),
    ("reference/track/seg2trk_test-seg.gpx", "one fix per track"),
];

/// Files that still miss a target, by name, with what is left: the test fails on any other
/// miss, and says which of these meet their targets now.
const KNOWN_MISSES: &[(&str, &str)] = &[
    (
        "reference/track/kalman_prefilter_edge_out.gpx",
        "a 114 m synthetic filter test of 5 fixes: the receiver reads 1.2 m/s at a fix 13 m from the next one 1 s later; 8 % short",
    ),
    (
        "reference/track/lezyne_super_gps-garmin_fit-sample-bad-endian.gpx",
        "receiver speed 2–6 % under the chords, run with --distance-true: segment 0 is 1.0 % short, of which 11 m in its last fix, 19.1 m from the one 1 s before at 8 m/s, the start of a 155 m position step that splits the trace",
    ),
];

/// What one file gave.
#[derive(Default)]
struct FileResult {
    /// Path relative to the corpus folder.
    rel: String,
    /// The test's own scan found a timed track.
    timed: bool,
    traces: usize,
    segments: usize,
    km: f64,
    min: f64,
    /// The reason when no trace came out.
    reason: Option<String>,
    /// Targets missed.
    misses: Vec<String>,
}

/// The 330 files, from the PROVENANCE table (`| reference/… | bytes | sha |`).
fn corpus_files(corpus: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(corpus.join("PROVENANCE.md")).expect("PROVENANCE.md");
    text.lines()
        .filter_map(|l| l.strip_prefix("| "))
        .filter_map(|l| l.split(" |").next())
        .filter(|p| p.starts_with("reference/"))
        .map(str::to_string)
        .collect()
}

/// Does the file's own text hold a timed track (at least two timed points)?
fn has_timed_track(path: &Path) -> bool {
    let Ok(bytes) = std::fs::read(path) else {
        return false;
    };
    let text = String::from_utf8_lossy(&bytes);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "gpx" => {
            text.split("<trkpt")
                .skip(1)
                .filter(|c| {
                    let end = c.find("</trkpt>").unwrap_or(c.len());
                    let head_end = c.find('>').unwrap_or(0);
                    // `<trkpt …/>` holds nothing.
                    !c[..head_end.min(c.len())].ends_with('/') && c[..end].contains("<time>")
                })
                .count()
                >= 2
        }
        "nmea" | "txt" => {
            text.lines()
                .filter(|l| {
                    let f: Vec<&str> = l.trim().split(',').collect();
                    let kind = f.first().map_or("", |s| s.trim_start_matches('$'));
                    let lat = if kind.ends_with("RMC") {
                        3
                    } else if kind.ends_with("GGA") {
                        2
                    } else {
                        return false;
                    };
                    f.len() > lat + 1 && !f[1].is_empty() && !f[lat].is_empty()
                })
                .count()
                >= 2
        }
        _ => {
            let mut lines = text.lines().filter(|l| !l.trim().is_empty());
            let head = lines.next().unwrap_or("").to_lowercase();
            let has = |w: &[&str]| w.iter().any(|x| head.contains(x));
            has(&["lat"])
                && has(&["lon", "lng"])
                && has(&["time", "date", "utc"])
                && lines.count() >= 2
        }
    }
}

/// Files that hold the same track: the same folder and the same name up to the first `~` or
/// `.`, lower-cased.
fn sibling_key(rel: &str) -> String {
    let (dir, name) = rel.rsplit_once('/').unwrap_or(("", rel));
    let stem = name.split(['~', '.']).next().unwrap_or(name);
    format!("{dir}/{}", stem.to_lowercase())
}

fn ingest_json(dir: &Path, input: &Path, out: &str, extra: &[&str]) -> serde_json::Value {
    let o = util::bin()
        .current_dir(dir)
        .arg("ingest")
        .arg(input)
        .args(["-o", out, "--json"])
        .args(extra)
        .output()
        .expect("the drivecycle binary runs");
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        serde_json::json!({
            "failed": [{"error": format!(
                "no JSON summary ({e}); exit {:?}; stderr: {}",
                o.status.code(),
                String::from_utf8_lossy(&o.stderr).trim()
            )}]
        })
    })
}

/// IUGG mean Earth radius R₁, m.
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// The highest speed between consecutive fixes of one segment of a `--no-resample` trace CSV,
/// from their positions (haversine) and times, km/h.
fn chord_peak_kmh(csv: &str) -> f64 {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name);
    let (Some(t), Some(seg), Some(lat), Some(lon)) = (
        col("time_s"),
        col("segment"),
        col("lat_deg"),
        col("lon_deg"),
    ) else {
        return 0.0;
    };
    let mut prev: Option<(f64, &str, f64, f64)> = None;
    let mut peak: f64 = 0.0;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        let num = |i: usize| c.get(i).and_then(|x| x.parse::<f64>().ok());
        let (Some(ti), Some(la), Some(lo)) = (num(t), num(lat), num(lon)) else {
            prev = None;
            continue;
        };
        let s = c.get(seg).copied().unwrap_or("");
        if let Some((t0, s0, la0, lo0)) = prev {
            if s0 == s && ti > t0 {
                let (p1, p2) = (la0.to_radians(), la.to_radians());
                let dl = (lo - lo0).to_radians();
                let h = ((p2 - p1) / 2.0).sin().powi(2)
                    + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
                let d = 2.0 * EARTH_RADIUS_M * h.sqrt().min(1.0).asin();
                peak = peak.max(d / (ti - t0) * 3.6);
            }
        }
        prev = Some((ti, s, la, lo));
    }
    peak
}

fn check_file(corpus: &Path, rel: &str, work: &Path, k: usize) -> FileResult {
    let input = corpus.join(rel);
    let mut r = FileResult {
        rel: rel.to_string(),
        timed: has_timed_track(&input),
        ..FileResult::default()
    };
    let dir = work.join(format!("{k:03}"));
    std::fs::create_dir_all(&dir).expect("work folder");
    let extra = options_for(rel);
    let main = ingest_json(&dir, &input, "t.csv", extra);
    let mut raw_args = vec!["--no-resample"];
    raw_args.extend(extra);
    let raw = ingest_json(&dir, &input, "raw.csv", &raw_args);
    let written = main["written"].as_array().cloned().unwrap_or_default();
    // The fixes' peak: their own speed (the receiver's where it reports one), or the speed
    // between two consecutive kept fixes from their positions (haversine over the time).
    let raw_peak: BTreeMap<String, f64> = raw["written"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|w| {
            let own = w["max_speed_kmh"].as_f64()?;
            let chords = w["output"]
                .as_str()
                .and_then(|p| std::fs::read_to_string(dir.join(p)).ok())
                .map_or(0.0, |csv| chord_peak_kmh(&csv));
            Some((w["part"].as_str()?.to_string(), own.max(chords)))
        })
        .collect();
    for w in &written {
        r.traces += 1;
        r.km += w["distance_km"].as_f64().unwrap_or(f64::NAN);
        r.min += w["duration_s"].as_f64().unwrap_or(f64::NAN) / 60.0;
        let part = w["part"].as_str().unwrap_or("");
        let label = if part.is_empty() {
            String::new()
        } else {
            format!("{part}: ")
        };
        // Segment lengths against the fixes' path.
        let report = w["report"]
            .as_str()
            .and_then(|p| std::fs::read(dir.join(p)).ok())
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
        match &report {
            None => r.misses.push(format!("{label}no report JSON")),
            Some(rep) => {
                for s in rep["segments"].as_array().into_iter().flatten() {
                    r.segments += 1;
                    let (d, p) = (
                        s["distance_m"].as_f64().unwrap_or(f64::NAN),
                        s["path_length_m"].as_f64().unwrap_or(f64::NAN),
                    );
                    if p >= 100.0 && ((d - p) / p).abs() > 0.005 {
                        r.misses.push(format!(
                            "{label}segment {} is {d:.0} m against {p:.0} m through its fixes ({:+.1} %)",
                            s["index"],
                            (d - p) / p * 100.0
                        ));
                    }
                }
            }
        }
        // The resampled peak against the fixes' own.
        let peak = w["max_speed_kmh"].as_f64().unwrap_or(f64::NAN);
        match raw_peak.get(part) {
            Some(&fix_peak) if peak > 1.1 * fix_peak => r.misses.push(format!(
                "{label}resampled peak {peak:.1} km/h > 1.1 × the fixes' {fix_peak:.1} km/h"
            )),
            Some(_) => {}
            None => r.misses.push(format!(
                "{label}no --no-resample trace to compare the peak with"
            )),
        }
    }
    if written.is_empty() {
        let why = main["failed"]
            .as_array()
            .and_then(|f| f.first())
            .and_then(|f| f["error"].as_str())
            .unwrap_or("")
            .trim()
            .to_string();
        // Paths inside the reason are shown relative to the corpus folder, as in the table.
        let why = why
            .strip_prefix(&format!("{}: ", input.display()))
            .unwrap_or(&why)
            .replace(&format!("{}/", corpus.display()), "");
        if why.is_empty() {
            r.misses.push("no trace and no reason".into());
        } else if r.timed && !NO_DRIVE.iter().any(|(f, _)| *f == rel) {
            r.misses
                .push(format!("holds a timed track but gave no trace: {why}"));
        }
        r.reason = Some(why);
    }
    r
}

/// A Markdown-safe cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn table(results: &[FileResult]) -> String {
    let mut t = String::from(
        "| file | trace: segments, km, min — or the reason | misses |\n|---|---|---|\n",
    );
    for r in results {
        let what = match &r.reason {
            Some(why) => cell(why),
            None => format!(
                "{}{} segment(s), {:.3} km, {:.1} min{}",
                if r.traces > 1 {
                    format!("{} traces, ", r.traces)
                } else {
                    String::new()
                },
                r.segments,
                r.km,
                r.min,
                match options_for(&r.rel) {
                    [] => String::new(),
                    o => format!(" (with `{}`)", o.join(" ")),
                }
            ),
        };
        t.push_str(&format!(
            "| {} | {what} | {} |\n",
            cell(&r.rel),
            cell(&r.misses.join("; "))
        ));
    }
    t
}

#[test]
fn every_corpus_file_gives_a_trace_or_a_reason_and_meets_the_targets() {
    let Some(shared) = util::shared() else { return };
    let corpus = shared.join("data/gps-corpus");
    let files = corpus_files(&corpus);
    assert_eq!(
        files.len(),
        330,
        "PROVENANCE.md lists {} files",
        files.len()
    );
    let work = tempfile::tempdir().expect("temp dir");
    // Each file is two `ingest` runs; spread them over the machine's cores.
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let chunk = files.len().div_ceil(threads);
    let mut results: Vec<FileResult> = std::thread::scope(|s| {
        let handles: Vec<_> = files
            .chunks(chunk)
            .enumerate()
            .map(|(c, part)| {
                let (corpus, work) = (&corpus, work.path());
                s.spawn(move || {
                    part.iter()
                        .enumerate()
                        .map(|(i, rel)| check_file(corpus, rel, work, c * chunk + i))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a corpus worker panicked"))
            .collect()
    });

    // The same track in two formats.
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, r) in results.iter().enumerate() {
        groups.entry(sibling_key(&r.rel)).or_default().push(i);
    }
    for members in groups.values().filter(|m| m.len() > 1) {
        let with_trace: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&i| results[i].traces > 0)
            .collect();
        let Some(&first) = with_trace.first() else {
            continue;
        };
        for &i in members {
            if results[i].traces == 0 && !NO_DRIVE.iter().any(|(f, _)| *f == results[i].rel) {
                let msg = format!(
                    "no trace, but {} holds the same track and gives one",
                    results[first].rel
                );
                results[i].misses.push(msg);
            }
        }
        let km0 = results[first].km;
        for &i in &with_trace[1..] {
            let km = results[i].km;
            // Under 100 m, as for the length target, 0.5 % is below the GPS noise.
            if km0.max(km) >= 0.1 && ((km - km0) / km0).abs() > 0.005 {
                let msg = format!(
                    "{km:.3} km, {:+.1} % from {} ({km0:.3} km) of the same track",
                    (km - km0) / km0 * 100.0,
                    results[first].rel
                );
                results[i].misses.push(msg);
            }
        }
    }

    let t = table(&results);
    println!("{t}");
    if let Some(p) = std::env::var_os("CORPUS_TABLE") {
        std::fs::write(PathBuf::from(p), &t).expect("writing CORPUS_TABLE");
    }
    let ok = results.iter().filter(|r| r.traces > 0).count();
    let missed: Vec<&FileResult> = results.iter().filter(|r| !r.misses.is_empty()).collect();
    println!(
        "{} files: {ok} gave a trace, {} a reason; {} timed by the scan; {} miss a target",
        results.len(),
        results.len() - ok,
        results.iter().filter(|r| r.timed).count(),
        missed.len()
    );
    for r in &missed {
        println!("miss: {}: {}", r.rel, r.misses.join("; "));
    }
    // Every miss is a known one, by name; the list shrinks as they are fixed. Before the
    // distance-keeping grid and the fixes' peak taken from their chords too 24 files missed;
    // before the windowed distance-true speed 69 (79 before the whole-segment grid and the
    // distance-covering stops).
    let known = |rel: &str| KNOWN_MISSES.iter().any(|(f, _)| *f == rel);
    let unknown: Vec<&&FileResult> = missed.iter().filter(|r| !known(&r.rel)).collect();
    for (f, why) in KNOWN_MISSES {
        if !missed.iter().any(|r| r.rel == *f) {
            println!("known miss {f} ({why}) meets its targets now: take it off the list");
        }
    }
    for (f, _) in NO_DRIVE {
        if let Some(r) = results.iter().find(|r| r.rel == *f) {
            assert_eq!(r.traces, 0, "{f} gives a trace now: take it off NO_DRIVE");
            assert!(r.reason.is_some(), "{f} gives no reason");
        }
    }
    assert!(
        unknown.is_empty(),
        "{} of {} corpus files miss a target and are not in KNOWN_MISSES:\n{}",
        unknown.len(),
        results.len(),
        unknown
            .iter()
            .map(|r| format!("  {}: {}", r.rel, r.misses.join("; ")))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// Three real tracks of the corpus: `24173415.gpx` (95 % of its moving time under 6.4 km/h, a
/// walking pace: comfortable adult walking is 1.3–1.5 m/s), `bike~gpx.gpx` (a bicycle ride, by
/// its name) and `mtk_logger_m241.gpx` (95th-percentile moving speed 54 km/h, 39 % of the time
/// above 25 km/h: no bicycle). `build` keeps the drive and sets the other two aside with a note;
/// `--keep-non-driving` keeps all three.
#[test]
fn build_sets_aside_a_walk_and_a_ride_and_keeps_the_drive() {
    let Some(shared) = util::shared() else { return };
    let track = shared.join("data/gps-corpus/reference/track");
    let d = tempfile::tempdir().expect("temp dir");
    let mut csvs = Vec::new();
    for (f, out) in [
        ("24173415.gpx", "walk.csv"),
        ("bike~gpx.gpx", "bike.csv"),
        ("mtk_logger_m241.gpx", "car.csv"),
    ] {
        let out = d.path().join(out).display().to_string();
        util::ok(&["ingest", &track.join(f).display().to_string(), "-o", &out]);
        csvs.push(out);
    }
    let cycle = d.path().join("cycle.csv").display().to_string();
    let mut args = vec!["build"];
    args.extend(csvs.iter().map(String::as_str));
    args.extend(["-o", &cycle, "--candidates", "200", "--json"]);
    let o = util::run(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let aside: Vec<(String, String)> = j["set_aside"]
        .as_array()
        .expect("set_aside")
        .iter()
        .map(|s| {
            (
                s["name"].as_str().unwrap_or("").to_string(),
                s["activity"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    assert_eq!(aside.len(), 2, "{aside:?}");
    assert!(
        aside[0].0.ends_with("walk.csv") && aside[0].1 == "on_foot",
        "{aside:?}"
    );
    assert!(
        aside[1].0.ends_with("bike.csv") && aside[1].1 == "cycling",
        "{aside:?}"
    );
    assert_eq!(stderr.matches("note: set aside").count(), 2, "{stderr}");
    // Each trace file's own summary on stderr: one line per input, from its columns and report.
    assert_eq!(stderr.matches("segment(s)").count(), 3, "{stderr}");
    assert!(
        j["inputs"][2]["fixes_read"].as_u64().is_some_and(|n| n > 0),
        "{j}"
    );

    args.push("--keep-non-driving");
    let j: serde_json::Value = serde_json::from_str(&util::ok(&args)).expect("JSON");
    assert_eq!(j["set_aside"].as_array().map(Vec::len), Some(0));
    assert_eq!(
        j["population"]["name"]
            .as_str()
            .map(|n| n.contains("3 traces")),
        Some(true),
        "{}",
        j["population"]["name"]
    );
}

/// `run` on the same three tracks: the walk and the ride are set aside, and every speed group
/// with 5 % or more of the population's time but no chosen micro-trip (re-derived here from
/// build.json's groups and micro-trips) is a warning, shown in the report's summary.
#[test]
fn run_sets_aside_and_shows_its_warnings_in_the_report() {
    let Some(shared) = util::shared() else { return };
    let track = shared.join("data/gps-corpus/reference/track");
    let d = tempfile::tempdir().expect("temp dir");
    let out = d.path().join("out").display().to_string();
    let logs: Vec<String> = ["24173415.gpx", "bike~gpx.gpx", "mtk_logger_m241.gpx"]
        .iter()
        .map(|f| track.join(f).display().to_string())
        .collect();
    let mut args: Vec<&str> = vec!["run"];
    args.extend(logs.iter().map(String::as_str));
    args.extend(["-o", &out, "--no-png", "--candidates", "300"]);
    let o = util::run(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("traces: 3 trace(s)"), "{stderr}");
    let build: serde_json::Value = serde_json::from_slice(
        &std::fs::read(Path::new(&out).join("build.json")).expect("build.json"),
    )
    .expect("JSON");
    let aside: Vec<&str> = build["set_aside"]
        .as_array()
        .expect("set_aside")
        .iter()
        .filter_map(|s| s.as_str())
        .collect();
    assert_eq!(aside.len(), 2, "{aside:?}");
    assert!(aside[0].contains("24173415.gpx") && aside[0].ends_with("on foot"));
    assert!(aside[1].contains("bike~gpx.gpx") && aside[1].ends_with("cycling speeds"));
    let warnings: Vec<&str> = build["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|s| s.as_str())
        .collect();
    let chosen_groups: std::collections::BTreeSet<u64> = build["microtrips"]
        .as_array()
        .expect("microtrips")
        .iter()
        .filter(|m| m["chosen"].as_bool() == Some(true))
        .filter_map(|m| m["group"].as_u64())
        .collect();
    let mut expected = 0;
    for g in build["groups"].as_array().expect("groups") {
        let (k, pct) = (
            g["group"].as_u64().unwrap_or(99),
            g["time_pct"].as_f64().unwrap_or(0.0),
        );
        if pct >= 5.0 && !chosen_groups.contains(&k) {
            expected += 1;
            let want = format!("speed group {k} (");
            let share = format!("holds {pct:.1} %");
            assert!(
                warnings
                    .iter()
                    .any(|w| w.starts_with(&want) && w.contains(&share)),
                "group {k} ({pct:.1} %) is missing from the cycle without a warning: {warnings:?}"
            );
        }
    }
    // On these tracks group 1 (5.7 % of the time) is left out; the gate must say so.
    assert!(expected > 0, "{build}");
    assert_eq!(
        warnings
            .iter()
            .filter(|w| w.starts_with("speed group"))
            .count(),
        expected,
        "{warnings:?}"
    );
    let html = std::fs::read_to_string(Path::new(&out).join("report.html")).expect("report");
    let escape = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
            .replace('\'', "&#39;")
    };
    for w in &warnings {
        let note = format!("<p class=\"note\">Warning: {}</p>", escape(w));
        assert!(html.contains(&note), "the report lacks {note}");
    }
    assert!(html.contains("Set aside as not road driving (2 trace(s)"));
}
