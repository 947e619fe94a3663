//! Logger formats read in place from `../shared` (skipped with a printed reason when it is
//! absent), checked against GPSBabel's own conversion of the same file where the corpus has
//! one, and small inline samples whose values are worked out by hand beside them.

use std::collections::HashMap;
use std::io::{BufReader, Read};
use std::path::PathBuf;

use drivecycle_ingest::{
    clean, read_csv, read_gpx, read_nmea, CleanOptions, CsvFixes, CsvOptions, Fix, GpxFixes,
    NmeaFixes, SpeedUnit, Track,
};

/// `../shared/data` beside the checkout, or `None` with the reason printed.
fn data() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent", p.display());
        None
    }
}

fn corpus(rel: &str) -> Option<(Vec<u8>, String)> {
    let p = data()?.join("gps-corpus/reference").join(rel);
    Some((
        std::fs::read(&p).expect("corpus file reads"),
        rel.to_string(),
    ))
}

fn csv1(bytes: &[u8], name: &str) -> Track {
    let mut t = read_csv(bytes, name, &CsvOptions::default()).expect("reads");
    assert_eq!(t.len(), 1, "{name}: one track");
    t.remove(0)
}

fn gpx_points(bytes: &[u8], name: &str) -> Vec<Fix> {
    read_gpx(bytes, name)
        .expect("reads")
        .into_iter()
        .flat_map(|t| t.fixes)
        .collect()
}

/// Every field GPSBabel wrote in its GPX of the same log must equal what we read from the CSV.
fn same_as_gpsbabel(csv: &[Fix], gpx: &[Fix], speed_tol_mps: f64, name: &str) {
    assert_eq!(csv.len(), gpx.len(), "{name}: points");
    for (i, (c, g)) in csv.iter().zip(gpx).enumerate() {
        // The CSV has 6 decimals, GPSBabel's GPX 9.
        assert!((c.lat_deg - g.lat_deg).abs() < 1e-6, "{name} #{i} lat");
        assert!((c.lon_deg - g.lon_deg).abs() < 1e-6, "{name} #{i} lon");
        assert_eq!(c.utc_s, g.utc_s, "{name} #{i} time");
        if let (Some(a), Some(b)) = (c.alt_m, g.alt_m) {
            assert!((a - b).abs() < 2e-3, "{name} #{i} alt {a} {b}");
        }
        if let Some(b) = g.speed_mps {
            let a = c.speed_mps.expect("speed");
            assert!((a - b).abs() < speed_tol_mps, "{name} #{i} speed {a} {b}");
        }
        if g.fix_type.is_some() {
            assert_eq!(c.fix_type, g.fix_type, "{name} #{i} fix");
        }
    }
}

/// Regression: MTK logger CSVs (N/S and E/W columns, `374.812 m`, `0.865 km/h`, `SPS`/`DGPS`/
/// `No fix`, `11(11)` satellites, DATE + TIME) failed with "not a number".
#[test]
fn mtk_logger_csv_equals_gpsbabels_gpx() {
    for stem in ["track/mtk_logger_m241", "track/mtk_logger"] {
        let Some((c, cn)) = corpus(&format!("{stem}.csv")) else {
            return;
        };
        let Some((g, gn)) = corpus(&format!("{stem}.gpx")) else {
            return;
        };
        let t = csv1(&c, &cn);
        // The speed cells name km/h; GPSBabel writes m/s with 6 decimals of a 3-decimal km/h.
        same_as_gpsbabel(&t.fixes, &gpx_points(&g, &gn), 1e-3, &cn);
        // Fix words counted straight from the text: GPSBabel maps SPS to 3d, DGPS to dgps,
        // `No fix` to none, as we do.
        let text = String::from_utf8_lossy(&c);
        let count = |w: &str| text.lines().filter(|l| l.contains(w)).count();
        let ours = |k: u8| t.fixes.iter().filter(|f| f.fix_type == Some(k)).count();
        assert_eq!(ours(3), count(",SPS,"), "{cn}");
        assert_eq!(ours(4), count(",DGPS,"), "{cn}");
        assert_eq!(ours(0), count(",No fix,"), "{cn}");
    }
}

/// Regression: Columbus V-900 CSVs (`31.765973N`, YYMMDD + HHMMSS, NUL-padded cells, speed in
/// km/h without a unit) failed.
#[test]
fn columbus_v900_csv_equals_gpsbabels_gpx() {
    for stem in ["v900_basic_mode", "v900_advanced_mode"] {
        let Some((c, cn)) = corpus(&format!("{stem}.csv")) else {
            return;
        };
        let Some((g, gn)) = corpus(&format!("{stem}.gpx")) else {
            return;
        };
        let t = csv1(&c, &cn);
        // First row of the basic log: 090404,063510 is 2009-04-04T06:35:10Z = 1238826910 s,
        // speed 12 km/h = 3.333 m/s (GPSBabel: 3.333333).
        same_as_gpsbabel(&t.fixes, &gpx_points(&g, &gn), 1e-6, &cn);
        assert!(
            t.warnings.iter().any(|w| w.contains("read as km/h")),
            "{cn}: {:?}",
            t.warnings
        );
    }
    let Some((c, cn)) = corpus("v900_basic_mode.csv") else {
        return;
    };
    let f = csv1(&c, &cn).fixes[0];
    assert_eq!(f.utc_s, Some(1_238_826_910.0));
    assert!((f.speed_mps.expect("speed") - 12.0 / 3.6).abs() < 1e-12);
}

/// Regression: a western log with letters in its cells came out in the eastern hemisphere.
#[test]
fn hemisphere_letters_put_the_fixes_west() {
    let Some((c, cn)) = corpus("track/24173415.CSV") else {
        return;
    };
    let Some((g, gn)) = corpus("track/24173415.gpx") else {
        return;
    };
    let ours = csv1(&c, &cn).fixes;
    let theirs = gpx_points(&g, &gn);
    // `49.0733336N,125.7648551W` is GPSBabel's lat 49.073333600 lon -125.764855100.
    assert!((ours[0].lat_deg - theirs[0].lat_deg).abs() < 1e-9);
    assert!((ours[0].lon_deg - theirs[0].lon_deg).abs() < 1e-9);
    let range = |v: &[Fix]| {
        v.iter().fold((f64::MAX, f64::MIN), |(a, b), f| {
            (a.min(f.lon_deg), b.max(f.lon_deg))
        })
    };
    let (a, b) = (range(&ours), range(&theirs));
    assert!(
        (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
        "{a:?} {b:?}"
    );
}

/// The Garmin G1000 log: local date and time columns with a UTC offset column, header after
/// `#` lines, ground speed in knots (named only in a comment line, so decided from positions).
#[test]
fn garmin_g1000_local_time_and_knots() {
    let Some((c, cn)) = corpus("track/garmin_g1000.csv") else {
        return;
    };
    let Some((g, gn)) = corpus("track/garmin_g1000~gpx.gpx") else {
        return;
    };
    let t = csv1(&c, &cn);
    let by_time: HashMap<i64, (f64, f64)> = gpx_points(&g, &gn)
        .iter()
        .filter_map(|f| Some((f.utc_s? as i64, (f.lat_deg, f.lon_deg))))
        .collect();
    let mut matched = 0;
    for f in &t.fixes {
        let (la, lo) = by_time[&(f.utc_s.expect("utc") as i64)];
        assert!((f.lat_deg - la).abs() < 1e-7 && (f.lon_deg - lo).abs() < 1e-7);
        matched += 1;
    }
    assert!(matched > 400, "{matched}");
    assert!(
        t.warnings.iter().any(|w| w.contains("read as knots")),
        "{:?}",
        t.warnings
    );
    // First row: GndSpd 3.50 kt = 3.5 × 1852 / 3600 m/s.
    assert!((t.fixes[0].speed_mps.expect("speed") - 3.5 * 1852.0 / 3600.0).abs() < 1e-12);
}

/// unicsv's `utc_d`/`utc_t` with 12-hour times: `2021/11/10,11:00:00 AM` is 1636542000 s.
#[test]
fn utc_d_utc_t_with_am_pm() {
    let Some((c, cn)) = corpus("track/sim.csv") else {
        return;
    };
    let t = csv1(&c, &cn);
    // 48 rows, 11:00:00 to 11:00:47 AM.
    assert_eq!(t.fixes.len(), 48);
    assert_eq!(t.fixes[0].utc_s, Some(1_636_542_000.0));
    assert_eq!(t.fixes[47].utc_s, Some(1_636_542_047.0));
}

#[test]
fn twelve_hour_clock_edges() {
    // 12:00:01 AM is 00:00:01 (2024-05-01T00:00:01Z = 1714521601), 12:30 PM is 12:30
    // (1714566600), 01:15:00 PM is 13:15 (1714569300).
    let s = "date,time,lat,lon\n2024-05-01,12:00:01 AM,47,8\n2024-05-01,12:30:00 PM,47,8\n\
             2024-05-01,01:15:00 pm,47,8\n";
    let t = csv1(s.as_bytes(), "t.csv");
    let u: Vec<_> = t.fixes.iter().map(|f| f.utc_s).collect();
    assert_eq!(
        u,
        [
            Some(1_714_521_601.0),
            Some(1_714_566_600.0),
            Some(1_714_569_300.0)
        ]
    );
}

#[test]
fn hemisphere_columns_letters_and_degrees_minutes() {
    // S0 08.040 = -(0 + 8.04/60) = -0.134; W0 08'06.0" = -(8/60 + 6/3600) = -0.135;
    // 1°14.04′S = -(1 + 14.04/60) = -1.234; the N/S, E/W columns flip unsigned numbers.
    let s = "time,lat,N/S,lon,E/W,alt,speed\n\
             1,S0 08.040,,W0 08'06.0\",,1.0ft,36 km/h\n\
             2,1°14.04′S,,5°40.68′W,,98.470 m,10mph\n\
             3,12.5,S,7.25,W,,\n";
    let t = csv1(s.as_bytes(), "t.csv");
    let f = &t.fixes;
    assert!((f[0].lat_deg + 0.134).abs() < 1e-12 && (f[0].lon_deg + 0.135).abs() < 1e-12);
    assert!((f[1].lat_deg + 1.234).abs() < 1e-12 && (f[1].lon_deg + 5.678).abs() < 1e-12);
    assert_eq!((f[2].lat_deg, f[2].lon_deg), (-12.5, -7.25));
    // 1 ft = 0.3048 m; 36 km/h = 10 m/s; 10 mph = 4.4704 m/s.
    assert_eq!(f[0].alt_m, Some(0.3048));
    assert_eq!(f[1].alt_m, Some(98.47));
    assert!((f[0].speed_mps.expect("speed") - 10.0).abs() < 1e-12);
    assert!((f[1].speed_mps.expect("speed") - 4.4704).abs() < 1e-12);
    let bad = "time,lat,lon\n1,12.5E,8\n";
    let e = read_csv(bad.as_bytes(), "t.csv", &CsvOptions::default())
        .expect_err("E is no latitude")
        .to_string();
    assert!(e.contains("line 2, column `lat`"), "{e}");
}

#[test]
fn fix_status_words() {
    // Each word with the PX4 fix type docs/ingest.md gives it; `Unknown` says nothing.
    let words = [
        ("SPS", Some(3)),
        ("DGPS", Some(4)),
        ("No fix", Some(0)),
        ("Estimated", Some(0)),
        ("2D", Some(2)),
        ("3D", Some(3)),
        ("3DDiff", Some(4)),
        ("RTK", Some(6)),
        ("FRTK", Some(5)),
        ("PPS", Some(3)),
        ("Unknown", None),
    ];
    let mut s = String::from("time,lat,lon,valid\n");
    for (i, (w, _)) in words.iter().enumerate() {
        s.push_str(&format!("{i},47,8,{w}\n"));
    }
    let t = csv1(s.as_bytes(), "t.csv");
    let got: Vec<Option<u8>> = t.fixes.iter().map(|f| f.fix_type).collect();
    let want: Vec<Option<u8>> = words.iter().map(|w| w.1).collect();
    assert_eq!(got, want);
}

/// A track heading north at 10 m/s, one fix a second: 10 m/s is 0.0000899 ° of latitude
/// (10 / 111 195 m per degree on the mean sphere) per second.
fn northbound(speed_cell: f64, header: &str, n: usize) -> String {
    let mut s = format!("time,lat,lon,{header}\n");
    for i in 0..n {
        let lat = 47.0 + i as f64 * 10.0 / 111_195.0;
        s.push_str(&format!("{},{lat:.8},8,{speed_cell}\n", 1_700_000_000 + i));
    }
    s
}

#[test]
fn speed_unit_from_plausibility_or_an_error() {
    // 10 m/s written as 22.369 (mph: 10 × 3600 / 1609.344) and as 36 (km/h).
    for (cell, unit) in [(22.369, SpeedUnit::Mph), (36.0, SpeedUnit::Kmh)] {
        let t = csv1(northbound(cell, "speed", 40).as_bytes(), "t.csv");
        let v = t.fixes[0].speed_mps.expect("speed");
        assert!((v - cell * unit.to_mps()).abs() < 1e-9, "{unit:?} {v}");
        assert!((v - 10.0).abs() < 1e-3, "{v}");
    }
    // 50 is 5 × the speed from positions: no unit fits, so an error with the option to use.
    let s = northbound(50.0, "speed", 40);
    let e = read_csv(s.as_bytes(), "t.csv", &CsvOptions::default())
        .expect_err("ambiguous")
        .to_string();
    assert!(
        e.contains("column `speed`") && e.contains("--speed-unit") && e.contains("5.00 ×"),
        "{e}"
    );
    // The option resolves it; a named header needs nothing.
    let o = CsvOptions {
        speed_unit: Some(SpeedUnit::Kmh),
        ..CsvOptions::default()
    };
    let t = read_csv(s.as_bytes(), "t.csv", &o).expect("reads");
    assert!((t[0].fixes[0].speed_mps.expect("speed") - 50.0 / 3.6).abs() < 1e-12);
    for h in ["speed_kmh", "Speed(km/h)", "mph", "Speed (knots)"] {
        let t = csv1(northbound(50.0, h, 40).as_bytes(), "t.csv");
        assert!(t.warnings.is_empty(), "{h}: {:?}", t.warnings);
    }
}

#[test]
fn ten_hz_with_whole_second_times_keeps_every_fix() {
    // A 10 Hz log that writes whole seconds: it starts 4 rows before the end of second 100,
    // then four full seconds of 10. Spread evenly, the first second's rows are at
    // 100.6 … 100.9 (they end the second), the next at 101.0, 101.1, … 104.9: 44 fixes, 0.1 s
    // apart, none a duplicate.
    let mut s = String::from("time,lat,lon\n");
    let mut k = 0;
    for (sec, n) in [(100, 4), (101, 10), (102, 10), (103, 10), (104, 10)] {
        for _ in 0..n {
            s.push_str(&format!("{sec},{:.7},8\n", 47.0 + k as f64 * 1e-5));
            k += 1;
        }
    }
    let t = csv1(s.as_bytes(), "t.csv");
    let times: Vec<f64> = t.fixes.iter().map(|f| f.time_s).collect();
    assert_eq!(times.len(), 44);
    for (i, t) in times.iter().enumerate() {
        let want = 100.6 + i as f64 * 0.1;
        assert!((t - want).abs() < 1e-9, "#{i}: {t} want {want}");
    }
    assert!(
        t.warnings.iter().any(|w| w.contains("10 Hz")),
        "{:?}",
        t.warnings
    );
    let (_, report) = clean(&t, &CleanOptions::default()).expect("cleans");
    assert_eq!(report.dropped.duplicate_time, 0);
    // A 1 Hz log with one repeated row keeps its repeat (the cleaner drops it).
    let s = "time,lat,lon\n1,47,8\n2,47.0001,8\n2,47.0001,8\n3,47.0002,8\n4,47.0003,8\n";
    let t = csv1(s.as_bytes(), "t.csv");
    assert_eq!(t.fixes[2].time_s, 2.0);
}

/// Regression: errors in CRLF files named the line before the one at fault.
#[test]
fn crlf_and_cr_line_numbers() {
    for eol in ["\r\n", "\n", "\r"] {
        let s = ["time,lat,lon", "1,47,8", "", "2,47.0x,8", ""].join(eol);
        let e = read_csv(s.as_bytes(), "t.csv", &CsvOptions::default())
            .expect_err("bad cell")
            .to_string();
        assert!(e.starts_with("t.csv: line 4, column `lat`"), "{eol:?}: {e}");
    }
    // The real V-900 file is CRLF: spoil the latitude of its third line in memory.
    let Some((c, cn)) = corpus("v900_advanced_mode.csv") else {
        return;
    };
    let text = String::from_utf8_lossy(&c).replace("31.769621N", "31.76x621N");
    let e = read_csv(text.as_bytes(), &cn, &CsvOptions::default())
        .expect_err("bad cell")
        .to_string();
    assert!(e.contains("line 3, column `LATITUDE N/S`"), "{e}");
}

/// Regression: a GPX file cut short usually gave nothing.
#[test]
fn cut_gpx_keeps_the_points_before_the_cut() {
    let Some(dir) = data() else { return };
    let full = std::fs::read(dir.join("gps/gpsbabel_dg100_car.gpx")).expect("reads");
    // Cut mid-way inside a tag, inside an attribute, and inside text.
    for frac in [0.3, 0.5003, 0.77] {
        let cut = &full[..(full.len() as f64 * frac) as usize];
        let complete = String::from_utf8_lossy(cut).matches("</trkpt>").count();
        let t = read_gpx(cut, "cut.gpx").expect("keeps the points");
        assert_eq!(t[0].fixes.len(), complete, "{frac}");
        assert!(
            t[0].warnings.iter().any(|w| w.contains("truncated?")),
            "{frac}: {:?}",
            t[0].warnings
        );
    }
}

#[test]
fn untimed_gpx_points_are_named_untimed() {
    let Some((g, gn)) = corpus("track/track1-2~csv.gpx") else {
        return;
    };
    let e = read_gpx(&g, &gn).expect_err("untimed").to_string();
    assert!(e.contains("have no <time>") && e.contains("untimed"), "{e}");
    let s = r#"<gpx><trk><trkseg><trkpt lat="1" lon="2"><time>2024-05-01T00:00:00Z</time></trkpt>
        <trkpt lat="1.1" lon="2"/><trkpt lat="1.2" lon="2"><time>2024-05-01T00:00:09Z</time></trkpt>
        </trkseg></trk></gpx>"#;
    let t = read_gpx(s.as_bytes(), "u.gpx").expect("reads");
    assert_eq!(t[0].fixes.len(), 2);
    assert!(
        t[0].warnings[0].contains("1 of the track's 3 points have no <time> (untimed)"),
        "{:?}",
        t[0].warnings
    );
}

/// A reader that hands out one byte per call, as a slow pipe might.
struct Trickle<'a>(&'a [u8]);

impl Read for Trickle<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match (self.0.split_first(), buf.first_mut()) {
            (Some((b, rest)), Some(slot)) => {
                *slot = *b;
                self.0 = rest;
                Ok(1)
            }
            _ => Ok(0),
        }
    }
}

/// Streaming byte by byte gives exactly what the whole-slice readers give.
#[test]
fn streams_equal_slices() {
    let Some(dir) = data() else { return };
    let csv_file = dir.join("gps-corpus/reference/track/mtk_logger_m241.csv");
    let c = std::fs::read(&csv_file).expect("reads");
    let whole = read_csv(&c, "m", &CsvOptions::default()).expect("reads");
    let streamed: Vec<Fix> = CsvFixes::new(Trickle(&c), "m", &CsvOptions::default())
        .expect("header")
        .map(|r| r.expect("row").fix)
        .collect();
    assert_eq!(streamed, whole[0].fixes);

    let g = std::fs::read(dir.join("gps/gpsbabel_dg100_car.gpx")).expect("reads");
    let whole: Vec<Fix> = read_gpx(&g, "g").expect("reads").remove(0).fixes;
    let streamed: Vec<Fix> = GpxFixes::new(BufReader::with_capacity(1, Trickle(&g)), "g")
        .map(|r| r.expect("point").fix)
        .collect();
    assert_eq!(streamed.len(), 12_027);
    assert_eq!(streamed, whole);

    let n = std::fs::read(dir.join("gps/gpsbabel_track_nmea_2004.nmea")).expect("reads");
    let whole = read_nmea(&n, "n").expect("reads").fixes;
    let streamed: Vec<Fix> = NmeaFixes::new(BufReader::with_capacity(1, Trickle(&n)), "n")
        .map(|r| r.expect("fix").fix)
        .collect();
    assert_eq!(streamed.len(), 154);
    assert_eq!(streamed, whole);
}

/// GPSBabel's unicsv UTM columns (`utm_z,utm_c,utm_e,utm_n`) with US month/day/year dates:
/// the positions against GPSBabel's own conversion of the same file (its `~csv` sibling,
/// latitude and longitude to 6 decimals), and the speed the file's comment gives (10 m in
/// 0.2 s: 50 m/s on the ground, 50.02 m/s once the 0.9996 grid scale is undone).
#[test]
fn utm_columns_give_gpsbabel_s_positions() {
    let Some((c, cn)) = corpus("track/utm_subsecond_track.csv") else {
        return;
    };
    let Some((g, gn)) = corpus("track/utm_subsecond_track~csv.csv") else {
        return;
    };
    let ours = csv1(&c, &cn).fixes;
    let theirs = csv1(&g, &gn).fixes;
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(&theirs) {
        assert!((a.lat_deg - b.lat_deg).abs() <= 5e-7, "{a:?} {b:?}");
        assert!((a.lon_deg - b.lon_deg).abs() <= 5e-7, "{a:?} {b:?}");
        assert_eq!(a.time_s, b.time_s);
    }
    // By hand, on the equator in zone 31 (central meridian 3° E): 50 m west of the meridian on
    // the grid is 50 / 0.9996 m on the ground, 1° of longitude 111 319.49 m there:
    // 3 − 50.02 / 111 319.49 = 2.99955066°.
    assert!(
        (ours[0].lon_deg - 2.999_550_66).abs() < 1e-8,
        "{}",
        ours[0].lon_deg
    );
    assert!(ours[0].lat_deg.abs() < 1e-9);
    // Times: 1/1/2010 is 1 January (month/day/year), 0.2 s apart.
    assert_eq!(ours[0].utc_s, Some(1_262_304_000.0));
    assert!((ours[1].time_s - ours[0].time_s - 0.2).abs() < 1e-6);
}

#[test]
fn utm_bands_zones_and_bad_cells() {
    let read = |s: &str| drivecycle_ingest::read_csv(s.as_bytes(), "u.csv", &Default::default());
    // A zone with its band in one cell; band H is south of the equator (Cape Town, 34H
    // 261878 E 6243186 N is 33.92487° S 18.42406° E to 1e-5°, the utm crate's own example).
    let t = read("time,utm_z,utm_e,utm_n\n0,34H,261878,6243186\n1,34H,261880,6243186\n").unwrap();
    let f = &t[0].fixes[0];
    assert!((f.lat_deg + 33.924_87).abs() < 3e-5 && (f.lon_deg - 18.424_06).abs() < 3e-5);
    // GPSBabel's other spelling of the columns, with a date and a time column.
    let t = read("No,UTM-Zone,UTM-Ch,UTM-East,UTM-North,Date,Time\n1,13,T,500000,4400000,2023-01-01,00:00:00\n")
        .unwrap();
    // On zone 13's central meridian (105° W): the longitude is the meridian's.
    assert!(
        (t[0].fixes[0].lon_deg + 105.0).abs() < 1e-9,
        "{:?}",
        t[0].fixes[0]
    );
    // Errors name the column and say what was expected.
    let e = read("time,utm_z,utm_e,utm_n\n0,34,261878,6243186\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("utm_z") && e.contains("band letter"), "{e}");
    let e = read("time,utm_z,utm_c,utm_e,utm_n\n0,34,O,261878,6243186\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("utm_c") && e.contains("not a UTM latitude band"),
        "{e}"
    );
    let e = read("time,utm_z,utm_c,utm_e,utm_n\n0,61,H,261878,6243186\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a UTM zone"), "{e}");
    let e = read("time,utm_z,utm_c,utm_e,utm_n\n0,34,H,61878,6243186\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("utm_e") && e.contains("easting"), "{e}");
    // A day/month/year date is an error, not a date read the other way round.
    let e = read("utc_d,utc_t,lat,lon\n25/12/2010,10:00:00,1,2\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("day/month/year"), "{e}");
    let t = read("utc_d,utc_t,lat,lon\n12/25/2010,10:00:00,1,2\n").unwrap();
    assert_eq!(t[0].fixes[0].utc_s, Some(1_293_271_200.0));
}
