//! Writes `data/kathmandu-demo.ulg`, the bundled demo log: a SYNTHETIC PX4 v1.11-style ULog
//! whose `vehicle_gps_position` follows the study's Kathmandu drive cycle (Appendix B,
//! `cycles/kathmandu.csv`) along a polyline from Tinkune to Radhe Radhe, Bhaktapur, at the
//! study's GPS logging rate (1 Hz: "the device recorded the data at every second"), with seeded
//! GPS noise and three bad fixes for the cleaner to drop. See `data/README.md`.
//!
//! `cargo run -p drivecycle-ingest --example make_demo_log [-- OUT.ulg]`

use std::f64::consts::PI;

use drivecycle_ingest::ulog::{InfoValue, Layout, Value, Writer};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "common/demo_route.rs"]
mod demo_route;
use demo_route::*;

/// 2022-06-15 12:45:00 UTC = 18:30 Nepal time ("around half past six in the evening"); the
/// date is made up, the study gives none.
const UTC_START_US: u64 = 1_655_297_100_000_000;
/// Boot time of the first fix, µs (PX4 logs start some seconds after boot).
const FIRST_FIX_US: u64 = 31_250_000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/kathmandu-demo.ulg").into()
    });
    let csv = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cycles/kathmandu.csv"
    ))?;
    let mut t = Vec::new();
    let mut v = Vec::new();
    for line in csv.lines().skip(1) {
        let (a, b) = line
            .split_once(',')
            .ok_or("cycles/kathmandu.csv: expected time_s,speed_kmh")?;
        t.push(a.trim().parse::<f64>()?);
        v.push(b.trim().parse::<f64>()? / 3.6);
    }
    // Distance along the cycle (trapezoids on its 0.5 s grid) at every sample.
    let mut s = vec![0.0];
    for i in 1..t.len() {
        s.push(s[i - 1] + 0.5 * (v[i] + v[i - 1]) * (t[i] - t[i - 1]));
    }
    let cycle_m = s[s.len() - 1];
    let seg = segments();
    let route_m: f64 = seg.iter().sum();
    // The route is stretched to the cycle's distance so positions and speeds agree.
    let stretch = route_m / cycle_m;

    let layout = {
        let f = drivecycle_ingest::ulog::Format::parse(GPS_FORMAT.as_bytes())?;
        let mut formats = std::collections::HashMap::new();
        formats.insert(f.name.clone(), f);
        Layout::flatten("vehicle_gps_position", &formats)?
    };
    let mut w = Writer::new(Vec::new(), FIRST_FIX_US - 1_750_000)?;
    w.format_text(GPS_FORMAT)?;
    let s_ = |x: &str| InfoValue::Str(x.to_string());
    w.info("sys_name", &s_("PX4"))?;
    w.info("sys_os_name", &s_("NuttX"))?;
    w.info("ver_hw", &s_("PX4_FMU_V5"))?;
    w.info("ver_sw_branch", &s_("v1.11.2"))?;
    w.info("sys_toolchain", &s_("GNU GCC"))?;
    w.info("time_ref_utc", &InfoValue::Scalar(Value::Int(20_700)))?;
    w.info(
        "drivecycle_note",
        &s_("SYNTHETIC demo log: the Kathmandu drive cycle (study Appendix B) along a Tinkune-Radhe Radhe route; made by crates/ingest/examples/make_demo_log.rs"),
    )?;
    for (k, val) in [
        ("GPS_UBX_DYNMODEL", 4),
        ("MAV_TYPE", 10),
        ("SDLOG_PROFILE", 1),
        ("SDLOG_UTC_OFFSET", 345),
    ] {
        w.parameter(k, &InfoValue::Scalar(Value::Int(val)))?;
    }
    w.parameter("EKF2_REQ_EPH", &InfoValue::Scalar(Value::F32(3.0)))?;
    w.add_logged(0, 0, "vehicle_gps_position")?;
    w.logging(
        b'6',
        FIRST_FIX_US - 1_200_000,
        "[logger] Start file log (type: full)",
    )?;

    let mut rng = ChaCha8Rng::seed_from_u64(20_230_615);
    let m_per_deg_lat = EARTH_RADIUS_M * PI / 180.0;
    let mut row = vec![0u8; layout.size];
    let mut last_good = ROUTE[0];
    let duration = t[t.len() - 1] as u64;
    for sec in 0..=duration {
        let i = (sec as usize * 2).min(t.len() - 1); // the cycle's 0.5 s grid → 1 Hz
        let speed = v[i];
        let ((lat, lon), brg) = along(s[i] * stretch, &seg);
        let m_per_deg_lon = m_per_deg_lat * lat.to_radians().cos();
        let (n_noise, e_noise) = (1.2 * normal(&mut rng), 1.2 * normal(&mut rng));
        let mut fix = (lat + n_noise / m_per_deg_lat, lon + e_noise / m_per_deg_lon);
        let mut vel = (speed + 0.08 * normal(&mut rng)).max(0.0);
        if speed < 0.05 {
            vel = (0.04 * normal(&mut rng)).abs();
        }
        let mut fix_type = 3u8;
        let mut sats = 12 + (rng.gen::<f64>() * 5.0) as u8;
        let mut eph = 1.6 + 0.8 * rng.gen::<f64>();
        let mut valid = true;
        match sec {
            // A multipath jump: 350 m north for one fix that still claims a 3D fix.
            300 => fix.0 += 350.0 / m_per_deg_lat,
            // Two fixes lost under the flyover: no fix, position frozen at the last good one.
            700 | 701 => {
                fix = last_good;
                fix_type = 0;
                sats = 3;
                eph = 99.99;
                vel = 0.0;
                valid = false;
            }
            _ => last_good = fix,
        }
        let jitter_us = (1500.0 * normal(&mut rng)).round() as i64;
        let ts = (FIRST_FIX_US + sec * 1_000_000).saturating_add_signed(jitter_us);
        row.fill(0);
        layout.set_u64(&mut row, "timestamp", ts);
        layout.set_u64(&mut row, "time_utc_usec", UTC_START_US + sec * 1_000_000);
        layout.set(&mut row, "lat", (fix.0 * 1e7).round());
        layout.set(&mut row, "lon", (fix.1 * 1e7).round());
        let alt_m = 1312.0 + 22.0 * s[i] / cycle_m + 1.5 * normal(&mut rng);
        layout.set(&mut row, "alt", (alt_m * 1e3).round());
        layout.set(&mut row, "alt_ellipsoid", ((alt_m - 44.0) * 1e3).round());
        layout.set(&mut row, "s_variance_m_s", 0.4 + 0.3 * rng.gen::<f64>());
        layout.set(&mut row, "c_variance_rad", 0.6 + 0.2 * rng.gen::<f64>());
        layout.set(&mut row, "eph", eph);
        layout.set(&mut row, "epv", eph * 1.8);
        layout.set(
            &mut row,
            "hdop",
            if valid {
                0.7 + 0.2 * rng.gen::<f64>()
            } else {
                99.99
            },
        );
        layout.set(
            &mut row,
            "vdop",
            if valid {
                1.2 + 0.3 * rng.gen::<f64>()
            } else {
                99.99
            },
        );
        layout.set(&mut row, "noise_per_ms", 98.0);
        layout.set(&mut row, "jamming_indicator", 40.0);
        layout.set(&mut row, "vel_m_s", vel);
        layout.set(&mut row, "vel_n_m_s", vel * brg.cos());
        layout.set(&mut row, "vel_e_m_s", vel * brg.sin());
        layout.set(&mut row, "vel_d_m_s", 0.05 * normal(&mut rng));
        layout.set(&mut row, "cog_rad", brg);
        layout.set(&mut row, "heading", f64::NAN);
        layout.set(&mut row, "fix_type", fix_type as f64);
        layout.set(&mut row, "vel_ned_valid", valid as u8 as f64);
        layout.set(&mut row, "satellites_used", sats as f64);
        w.data(0, &row)?;
        if sec % 5 == 4 {
            w.sync()?;
        }
    }
    w.logging(
        b'6',
        FIRST_FIX_US + (duration + 1) * 1_000_000,
        "[logger] closed logfile, bytes written",
    )?;
    let bytes = w.finish()?;
    std::fs::write(&out, &bytes)?;
    println!(
        "{out}: {} bytes, {} fixes at 1 Hz over {duration} s; cycle {:.0} m, route {:.0} m (stretch {:.4})",
        bytes.len(),
        duration + 1,
        cycle_m,
        route_m,
        stretch
    );
    Ok(())
}
