//! The bundled SYNTHETIC demo fleet (`data/demo-fleet/`): ten drives along the demo route on
//! different days, at different times and in different traffic, written as PX4 ULog (the
//! project's ULog writer), GPX 1.0 and GPS CSV, some with the faults real loggers have.
//!
//! Speed profiles are the study's Kathmandu drive cycle (Appendix B, `cycles/kathmandu.csv`)
//! cut into its micro-trips (each stop and the driving up to the next stop), drawn at random
//! with replacement, stretched by the drive's traffic (slower speeds and longer stops in heavy
//! traffic) and perturbed per micro-trip, until the drive covers the route; the whole drive is
//! then scaled by a few percent so it ends exactly at the route's end. Everything is drawn from
//! ChaCha8 seeded per drive, so the files are the same bytes on every run. Shared by the
//! `make_demo_fleet` example (which writes them) and `tests/demo_fleet.rs` (which checks that
//! the committed files are its output).

use std::f64::consts::PI;

use drivecycle_ingest::ulog::{Format, InfoValue, Layout, Value, Writer};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "../common/demo_route.rs"]
mod demo_route;
use demo_route::*;

/// The study's Kathmandu cycle, the source of every micro-trip.
const KATHMANDU_CSV: &str = include_str!("../../../../cycles/kathmandu.csv");

/// The seed every drive's generator is derived from.
pub const SEED: u64 = 20_260_614;

/// Below this the cycle counts as stopped (its idle samples read 0.03–0.3 km/h).
const STOP_KMH: f64 = 0.5;
/// The cycle's time step, s.
const CYCLE_STEP_S: f64 = 0.5;

#[derive(Clone, Copy, PartialEq)]
pub enum Container {
    Ulog,
    Gpx,
    Csv,
}

#[derive(Clone, Copy, PartialEq)]
pub enum Fault {
    /// The first `n` s before the receiver has a fix (ULog: fix_type 0 at 0,0; others: no rows).
    ColdStart(u64),
    /// No fixes for `len` s from `at` s (under a flyover): ULog fix_type 0, others no rows.
    Dropout { at: u64, len: u64 },
    /// One fix `m` metres north of the road at `at` s, still claiming a 3D fix.
    Jump { at: u64, m: f64 },
    /// The file ends at this fraction of its bytes, mid-message (a logger losing power).
    TruncatedTail(f64),
    /// Every `n`th row written twice with the same timestamp.
    DuplicateTimes(u64),
    /// The logger was switched on at this fraction of the route, the car already moving.
    StartsMidDrive(f64),
}

/// One drive of the fleet.
pub struct Drive {
    pub file: &'static str,
    pub container: Container,
    /// Start, unix time, s (the traffic label gives Nepal time, UTC+05:45).
    pub start_unix_s: u64,
    /// Traffic: speed factor (× the cycle's speeds) and stop factor (× its stop times).
    pub traffic: &'static str,
    pub speed_factor: f64,
    pub stop_factor: f64,
    pub faults: &'static [Fault],
}

/// The fleet: weekdays and a weekend, morning and evening peaks and quiet hours.
pub const FLEET: [Drive; 10] = [
    Drive {
        file: "d01-mon-peak.ulg",
        container: Container::Ulog,
        start_unix_s: 1_655_089_200,
        traffic: "heavy (Mon 08:45)",
        speed_factor: 0.95,
        stop_factor: 1.8,
        faults: &[],
    },
    Drive {
        file: "d02-tue-midday.ulg",
        container: Container::Ulog,
        start_unix_s: 1_655_188_200,
        traffic: "moderate (Tue 12:15)",
        speed_factor: 1.0,
        stop_factor: 1.0,
        faults: &[Fault::ColdStart(35)],
    },
    Drive {
        file: "d03-wed-evening.ulg",
        container: Container::Ulog,
        start_unix_s: 1_655_297_100,
        traffic: "heavy (Wed 18:30)",
        speed_factor: 0.97,
        stop_factor: 1.5,
        faults: &[Fault::TruncatedTail(0.93)],
    },
    Drive {
        file: "d04-thu-morning.ulg",
        container: Container::Ulog,
        start_unix_s: 1_655_342_100,
        traffic: "light (Thu 07:00)",
        speed_factor: 1.12,
        stop_factor: 0.6,
        faults: &[
            Fault::Jump { at: 240, m: 320.0 },
            Fault::Dropout { at: 610, len: 3 },
        ],
    },
    Drive {
        file: "d05-sat-morning.gpx",
        container: Container::Gpx,
        start_unix_s: 1_655_520_300,
        traffic: "light (Sat 08:30)",
        speed_factor: 1.15,
        stop_factor: 0.5,
        faults: &[],
    },
    Drive {
        file: "d06-sun-afternoon.gpx",
        container: Container::Gpx,
        start_unix_s: 1_655_630_100,
        traffic: "moderate (Sun 15:00)",
        speed_factor: 1.03,
        stop_factor: 0.9,
        faults: &[Fault::Dropout { at: 420, len: 40 }],
    },
    Drive {
        file: "d07-mon-evening.gpx",
        container: Container::Gpx,
        start_unix_s: 1_655_727_300,
        traffic: "heavy (Mon 18:00)",
        speed_factor: 0.93,
        stop_factor: 2.0,
        faults: &[Fault::StartsMidDrive(0.3)],
    },
    Drive {
        file: "d08-tue-morning.csv",
        container: Container::Csv,
        start_unix_s: 1_655_782_200,
        traffic: "heavy (Tue 09:15)",
        speed_factor: 1.0,
        stop_factor: 1.8,
        faults: &[Fault::DuplicateTimes(37)],
    },
    Drive {
        file: "d09-wed-night.csv",
        container: Container::Csv,
        start_unix_s: 1_655_911_800,
        traffic: "light (Wed 21:15)",
        speed_factor: 1.18,
        stop_factor: 0.4,
        faults: &[],
    },
    Drive {
        file: "d10-thu-midday.csv",
        container: Container::Csv,
        start_unix_s: 1_655_967_600,
        traffic: "moderate (Thu 12:45)",
        speed_factor: 1.0,
        stop_factor: 1.1,
        faults: &[Fault::ColdStart(20), Fault::Jump { at: 515, m: 260.0 }],
    },
];

/// A micro-trip of the cycle: its stop (s) and the speeds of its driving, m/s on the 0.5 s grid.
struct MicroTrip {
    stop_s: f64,
    moving_mps: Vec<f64>,
}

fn kathmandu_mps() -> Result<Vec<f64>, String> {
    let mut v = Vec::new();
    for (n, line) in KATHMANDU_CSV.lines().enumerate().skip(1) {
        let cell = line
            .split(',')
            .nth(1)
            .ok_or_else(|| format!("cycles/kathmandu.csv line {}: no speed", n + 1))?;
        let kmh: f64 = cell
            .trim()
            .parse()
            .map_err(|e| format!("cycles/kathmandu.csv line {}: {e}", n + 1))?;
        v.push(kmh / 3.6);
    }
    Ok(v)
}

/// Cuts the cycle at each start of a stop: a micro-trip is a stop and the driving after it.
fn microtrips(v: &[f64]) -> Vec<MicroTrip> {
    let stopped = |x: f64| x * 3.6 < STOP_KMH;
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let s0 = i;
        while i < v.len() && stopped(v[i]) {
            i += 1;
        }
        let m0 = i;
        while i < v.len() && !stopped(v[i]) {
            i += 1;
        }
        if i > m0 {
            out.push(MicroTrip {
                stop_s: (m0 - s0) as f64 * CYCLE_STEP_S,
                moving_mps: v[m0..i].to_vec(),
            });
        }
    }
    out
}

/// A drive's speeds, m/s on the 0.5 s grid: micro-trips drawn until the route is covered,
/// then scaled so the drive is exactly `route_m` long.
fn speed_profile(d: &Drive, trips: &[MicroTrip], route_m: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut v: Vec<f64> = Vec::new();
    let mut dist = 0.0;
    loop {
        let t = &trips[rng.gen_range(0..trips.len())];
        // Stops: the traffic's factor, ±30 % per stop.
        let stop = t.stop_s * d.stop_factor * rng.gen_range(0.7..1.3);
        let n_stop = ((stop / CYCLE_STEP_S).round() as usize).max(2);
        // Driving: the traffic's factor, ±8 % per micro-trip, a slow ±4 % wave within it.
        let k = d.speed_factor * rng.gen_range(0.92..1.08);
        let (period, phase) = (rng.gen_range(40.0..120.0), rng.gen_range(0.0..2.0 * PI));
        let moving: Vec<f64> = t
            .moving_mps
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let t_s = i as f64 * CYCLE_STEP_S;
                (x * k * (1.0 + 0.04 * (2.0 * PI * t_s / period + phase).sin())).min(60.0 / 3.6)
            })
            .collect();
        let add: f64 = moving.iter().sum::<f64>() * CYCLE_STEP_S;
        // Stop at the micro-trip that ends nearest the route's end.
        if dist > 0.0 && (dist + add - route_m).abs() > (dist - route_m).abs() {
            break;
        }
        v.extend(std::iter::repeat_n(0.0, n_stop));
        v.extend(moving);
        dist += add;
        if dist >= route_m {
            break;
        }
    }
    v.extend(std::iter::repeat_n(0.0, 10));
    let scale = route_m / (v.iter().sum::<f64>() * CYCLE_STEP_S);
    v.iter().map(|x| x * scale).collect()
}

/// One GPS fix as the loggers write it.
pub struct Fix {
    /// Seconds since the drive's start.
    pub sec: u64,
    pub lat: f64,
    pub lon: f64,
    pub alt_m: f64,
    pub speed_mps: f64,
    pub cog_rad: f64,
    /// false: the receiver had no fix (ULog writes it with fix_type 0, others leave it out).
    pub valid: bool,
    pub sats: u8,
    pub hdop: f64,
    pub eph_m: f64,
}

/// The drive's fixes at 1 Hz, faults applied (but not the container's: truncation, duplicates).
pub fn fixes(d: &Drive, index: u64) -> Result<Vec<Fix>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + index);
    let trips = microtrips(&kathmandu_mps()?);
    if trips.is_empty() {
        return Err("cycles/kathmandu.csv has no micro-trips".into());
    }
    let seg = segments();
    let route_m: f64 = seg.iter().sum();
    let v = speed_profile(d, &trips, route_m, &mut rng);
    let mut s = vec![0.0];
    for i in 1..v.len() {
        s.push(s[i - 1] + 0.5 * (v[i] + v[i - 1]) * CYCLE_STEP_S);
    }
    let m_per_deg_lat = EARTH_RADIUS_M * PI / 180.0;
    let start_m = d.faults.iter().find_map(|f| match f {
        Fault::StartsMidDrive(x) => Some(x * route_m),
        _ => None,
    });
    let mut out = Vec::new();
    for (i, (&speed, &dist)) in v.iter().zip(&s).enumerate().step_by(2) {
        if start_m.is_some_and(|m| dist < m) {
            continue;
        }
        let ((lat, lon), brg) = along(dist, &seg);
        let m_per_deg_lon = m_per_deg_lat * lat.to_radians().cos();
        let (n_noise, e_noise) = (normal(&mut rng), normal(&mut rng)); // σ = 1 m
        let mut f = Fix {
            sec: (i / 2) as u64,
            lat: lat + n_noise / m_per_deg_lat,
            lon: lon + e_noise / m_per_deg_lon,
            alt_m: 1312.0 + 22.0 * dist / route_m + 1.5 * normal(&mut rng),
            speed_mps: if speed < 0.05 {
                (0.04 * normal(&mut rng)).abs()
            } else {
                (speed + 0.08 * normal(&mut rng)).max(0.0)
            },
            cog_rad: brg,
            valid: true,
            sats: 11 + (rng.gen::<f64>() * 6.0) as u8,
            hdop: 0.7 + 0.3 * rng.gen::<f64>(),
            eph_m: 1.5 + rng.gen::<f64>(),
        };
        for fault in d.faults {
            match *fault {
                Fault::ColdStart(n) if f.sec < n => f.valid = false,
                Fault::Dropout { at, len } if (at..at + len).contains(&f.sec) => f.valid = false,
                Fault::Jump { at, m } if f.sec == at => f.lat += m / m_per_deg_lat,
                _ => {}
            }
        }
        if !f.valid {
            (f.lat, f.lon, f.speed_mps, f.sats, f.hdop, f.eph_m) = (0.0, 0.0, 0.0, 3, 99.99, 99.99);
        }
        out.push(f);
    }
    // A file that starts mid-drive counts its seconds from its first fix.
    if let Some(first) = out.first().map(|f| f.sec) {
        for f in &mut out {
            f.sec -= first;
        }
    }
    Ok(out)
}

/// `YYYY-MM-DDTHH:MM:SSZ` of a unix time (days from civil, H. Hinnant's algorithm).
fn iso_utc(unix_s: u64) -> String {
    let (days, rem) = ((unix_s / 86_400) as i64, unix_s % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn note(d: &Drive) -> String {
    format!(
        "SYNTHETIC drive of the drivecycle demo fleet, traffic {}: the study's Kathmandu cycle's \
         micro-trips recombined; made by crates/ingest/examples/make_demo_fleet (seed {SEED})",
        d.traffic
    )
}

fn ulog_bytes(d: &Drive, fx: &[Fix], rng: &mut ChaCha8Rng) -> Result<Vec<u8>, String> {
    let e = |x: std::io::Error| format!("{}: {x}", d.file);
    let layout = {
        let f = Format::parse(GPS_FORMAT.as_bytes()).map_err(|x| x.to_string())?;
        let mut formats = std::collections::HashMap::new();
        formats.insert(f.name.clone(), f);
        Layout::flatten("vehicle_gps_position", &formats).map_err(|x| x.to_string())?
    };
    // PX4 logs start some seconds after boot; the first fix a little after the log.
    let first_fix_us: u64 = 24_000_000 + rng.gen_range(0..10_000_000);
    let mut w = Writer::new(Vec::new(), first_fix_us - 1_750_000).map_err(e)?;
    w.format_text(GPS_FORMAT).map_err(e)?;
    let s_ = |x: &str| InfoValue::Str(x.to_string());
    for (k, v) in [
        ("sys_name", "PX4"),
        ("sys_os_name", "NuttX"),
        ("ver_hw", "PX4_FMU_V5"),
        ("ver_sw_branch", "v1.11.2"),
    ] {
        w.info(k, &s_(v)).map_err(e)?;
    }
    w.info("time_ref_utc", &InfoValue::Scalar(Value::Int(20_700)))
        .map_err(e)?;
    w.info("drivecycle_note", &s_(&note(d))).map_err(e)?;
    w.parameter("GPS_UBX_DYNMODEL", &InfoValue::Scalar(Value::Int(4)))
        .map_err(e)?;
    w.add_logged(0, 0, "vehicle_gps_position").map_err(e)?;
    w.logging(
        b'6',
        first_fix_us - 1_200_000,
        "[logger] Start file log (type: full)",
    )
    .map_err(e)?;
    let mut row = vec![0u8; layout.size];
    for f in fx {
        let jitter_us = (1500.0 * normal(rng)).round() as i64;
        let ts = (first_fix_us + f.sec * 1_000_000).saturating_add_signed(jitter_us);
        row.fill(0);
        layout.set_u64(&mut row, "timestamp", ts);
        let utc = if f.valid {
            (d.start_unix_s + f.sec) * 1_000_000
        } else {
            0
        };
        layout.set_u64(&mut row, "time_utc_usec", utc);
        layout.set(&mut row, "lat", (f.lat * 1e7).round());
        layout.set(&mut row, "lon", (f.lon * 1e7).round());
        layout.set(&mut row, "alt", (f.alt_m * 1e3).round());
        layout.set(&mut row, "alt_ellipsoid", ((f.alt_m - 44.0) * 1e3).round());
        layout.set(&mut row, "eph", f.eph_m);
        layout.set(&mut row, "epv", f.eph_m * 1.8);
        layout.set(&mut row, "hdop", f.hdop);
        layout.set(&mut row, "vdop", f.hdop * 1.5);
        layout.set(&mut row, "vel_m_s", f.speed_mps);
        layout.set(&mut row, "vel_n_m_s", f.speed_mps * f.cog_rad.cos());
        layout.set(&mut row, "vel_e_m_s", f.speed_mps * f.cog_rad.sin());
        layout.set(&mut row, "cog_rad", f.cog_rad);
        layout.set(&mut row, "heading", f64::NAN);
        layout.set(&mut row, "fix_type", if f.valid { 3.0 } else { 0.0 });
        layout.set(&mut row, "vel_ned_valid", if f.valid { 1.0 } else { 0.0 });
        layout.set(&mut row, "satellites_used", f64::from(f.sats));
        w.data(0, &row).map_err(e)?;
        if f.sec % 5 == 4 {
            w.sync().map_err(e)?;
        }
    }
    let end_us = first_fix_us + fx.last().map_or(0, |f| f.sec + 1) * 1_000_000;
    w.logging(b'6', end_us, "[logger] closed logfile, bytes written")
        .map_err(e)?;
    let mut bytes = w.finish().map_err(e)?;
    for f in d.faults {
        if let Fault::TruncatedTail(frac) = *f {
            // Cut at an odd offset so the last message is left half written.
            let cut = ((bytes.len() as f64 * frac) as usize) | 1;
            bytes.truncate(cut);
        }
    }
    Ok(bytes)
}

fn gpx_bytes(d: &Drive, fx: &[Fix]) -> Vec<u8> {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    s.push_str(
        "<gpx version=\"1.0\" creator=\"drivecycle make_demo_fleet\" \
         xmlns=\"http://www.topografix.com/GPX/1/0\">\n",
    );
    s.push_str(&format!(
        "<desc>{}</desc>\n<time>{}</time>\n<trk><name>{}</name><trkseg>\n",
        note(d),
        iso_utc(d.start_unix_s),
        d.file.trim_end_matches(".gpx")
    ));
    for f in fx.iter().filter(|f| f.valid) {
        s.push_str(&format!(
            "<trkpt lat=\"{:.7}\" lon=\"{:.7}\"><ele>{:.1}</ele><time>{}</time>\
             <course>{:.1}</course><speed>{:.2}</speed><sat>{}</sat><hdop>{:.1}</hdop></trkpt>\n",
            f.lat,
            f.lon,
            f.alt_m,
            iso_utc(d.start_unix_s + f.sec),
            f.cog_rad.to_degrees(),
            f.speed_mps,
            f.sats,
            f.hdop
        ));
    }
    s.push_str("</trkseg></trk>\n</gpx>\n");
    s.into_bytes()
}

fn csv_bytes(d: &Drive, fx: &[Fix]) -> Vec<u8> {
    let dup = d.faults.iter().find_map(|f| match f {
        Fault::DuplicateTimes(n) => Some(*n),
        _ => None,
    });
    let mut s = String::from("time_utc,lat_deg,lon_deg,alt_m,speed_kmh,course_deg,sats,hdop\n");
    for (k, f) in fx.iter().filter(|f| f.valid).enumerate() {
        let line = format!(
            "{},{:.7},{:.7},{:.1},{:.2},{:.1},{},{:.1}\n",
            iso_utc(d.start_unix_s + f.sec),
            f.lat,
            f.lon,
            f.alt_m,
            f.speed_mps * 3.6,
            f.cog_rad.to_degrees(),
            f.sats,
            f.hdop
        );
        s.push_str(&line);
        if dup.is_some_and(|n| k as u64 % n == n - 1) {
            s.push_str(&line);
        }
    }
    s.into_bytes()
}

/// Every file of the fleet: name and bytes, in fleet order.
pub fn files() -> Result<Vec<(&'static str, Vec<u8>)>, String> {
    let mut out = Vec::new();
    for (i, d) in FLEET.iter().enumerate() {
        let fx = fixes(d, i as u64)?;
        let bytes = match d.container {
            Container::Ulog => {
                let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1000 + i as u64);
                ulog_bytes(d, &fx, &mut rng)?
            }
            Container::Gpx => gpx_bytes(d, &fx),
            Container::Csv => csv_bytes(d, &fx),
        };
        out.push((d.file, bytes));
    }
    Ok(out)
}

/// The drive's duration (s) and number of fixes as generated, for the example's summary.
pub fn summary(i: usize) -> Result<(u64, usize), String> {
    let fx = fixes(&FLEET[i], i as u64)?;
    Ok((fx.last().map_or(0, |f| f.sec), fx.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_dates() {
        // 2022-06-15 12:45:00 UTC is 1655297100 (make_demo_log.rs's UTC_START_US).
        assert_eq!(iso_utc(1_655_297_100), "2022-06-15T12:45:00Z");
        assert_eq!(iso_utc(0), "1970-01-01T00:00:00Z");
        // 2000-02-29, a leap day of a century leap year: 951782400 (date -d @951782400).
        assert_eq!(iso_utc(951_782_400), "2000-02-29T00:00:00Z");
    }
}
