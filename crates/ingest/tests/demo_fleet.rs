//! The bundled demo fleet (`data/demo-fleet/`): the committed files are exactly what the
//! generator writes, and each writer's files read back to the fixes it was given.

#[path = "../examples/make_demo_fleet/fleet.rs"]
#[allow(dead_code)]
mod fleet;

use std::path::PathBuf;

use drivecycle_ingest::ulog::{read_ulog_gps, UlogGpsOptions};
use drivecycle_ingest::{read_csv, read_gpx, CsvOptions};
use fleet::{Container, Fault, FLEET};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/demo-fleet")
}

fn committed(name: &str) -> Vec<u8> {
    let p = dir().join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn committed_fleet_is_the_generators_output() {
    let files = fleet::files().unwrap();
    let mut names: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut made: Vec<String> = files.iter().map(|(n, _)| n.to_string()).collect();
    made.sort();
    assert_eq!(
        names, made,
        "data/demo-fleet holds exactly the generator's files"
    );
    let mut total = 0;
    for (name, bytes) in &files {
        let old = committed(name);
        assert!(
            old == *bytes,
            "data/demo-fleet/{name} differs from the generator's output ({} vs {} bytes): run \
             `cargo run -p drivecycle-ingest --example make_demo_fleet`",
            old.len(),
            bytes.len()
        );
        total += bytes.len();
    }
    // Issue 14: "2 MB in all at most".
    assert!(total <= 2_000_000, "{total} bytes");
    // 8–12 drives, in all three containers.
    assert!((8..=12).contains(&FLEET.len()));
    for c in [Container::Ulog, Container::Gpx, Container::Csv] {
        assert!(FLEET.iter().filter(|d| d.container == c).count() >= 3);
    }
}

/// Each file read back by the project's readers gives the generator's fixes: positions to the
/// written precision (1e-7°, ULog's int32 × 1e7 and the 7 decimals of GPX and CSV), speeds to
/// theirs (ULog float32; GPX 0.01 m/s; CSV 0.01 km/h), UTC times to the second.
#[test]
fn every_file_reads_back_to_its_fixes() {
    for (i, d) in FLEET.iter().enumerate() {
        let fx = fleet::fixes(d, i as u64).unwrap();
        let data = committed(d.file);
        let (track, speed_tol) = match d.container {
            Container::Ulog => (
                read_ulog_gps(&data, d.file, &UlogGpsOptions::default()).unwrap(),
                1e-5,
            ),
            Container::Gpx => (read_gpx(&data, d.file).unwrap().remove(0), 0.005 + 1e-9),
            Container::Csv => (
                read_csv(&data, d.file, &CsvOptions::default())
                    .unwrap()
                    .remove(0),
                0.005 / 3.6 + 1e-9,
            ),
        };
        // ULog keeps the fixes without a fix (fix_type 0); GPX and CSV leave them out.
        let mut want: Vec<&fleet::Fix> = fx
            .iter()
            .filter(|f| d.container == Container::Ulog || f.valid)
            .collect();
        let dup = d.faults.iter().find_map(|f| match f {
            Fault::DuplicateTimes(n) => Some(*n as usize),
            _ => None,
        });
        if let Some(n) = dup {
            // Every nth row twice.
            want = want
                .iter()
                .enumerate()
                .flat_map(|(k, f)| std::iter::repeat_n(*f, if k % n == n - 1 { 2 } else { 1 }))
                .collect();
        }
        let truncated = d
            .faults
            .iter()
            .any(|f| matches!(f, Fault::TruncatedTail(_)));
        if truncated {
            assert!(track.fixes.len() < want.len(), "{}: cut short", d.file);
            assert!(
                track.warnings.iter().any(|w| w.contains("cut off")),
                "{}: {:?}",
                d.file,
                track.warnings
            );
        } else {
            assert_eq!(track.fixes.len(), want.len(), "{}", d.file);
        }
        for (k, (got, f)) in track.fixes.iter().zip(&want).enumerate() {
            let at = format!("{} fix {k}", d.file);
            if f.valid {
                assert!((got.lat_deg - f.lat).abs() <= 0.5e-7 + 1e-12, "{at}");
                assert!((got.lon_deg - f.lon).abs() <= 0.5e-7 + 1e-12, "{at}");
                let utc = got.utc_s.unwrap_or(f64::NAN);
                assert!((utc - (d.start_unix_s + f.sec) as f64).abs() < 1e-6, "{at}");
                let v = got.speed_mps.unwrap_or(f64::NAN);
                assert!(
                    (v - f.speed_mps).abs() <= speed_tol,
                    "{at}: {v} vs {}",
                    f.speed_mps
                );
            } else {
                // No fix: fix_type 0 and no speed (vel_ned_valid false).
                assert_eq!(got.fix_type, Some(0), "{at}");
                assert_eq!(got.speed_mps, None, "{at}");
            }
        }
    }
}

/// The faults are in the files: the mid-drive start begins moving, the dropout is a gap.
#[test]
fn the_faults_are_there() {
    for (i, d) in FLEET.iter().enumerate() {
        let fx = fleet::fixes(d, i as u64).unwrap();
        for f in d.faults {
            match *f {
                Fault::StartsMidDrive(_) => {
                    assert!(fx[0].speed_mps > 1.0, "{}: moving at the first fix", d.file)
                }
                Fault::ColdStart(n) => {
                    let first_valid = fx.iter().position(|f| f.valid).unwrap();
                    assert_eq!(first_valid as u64, n, "{}", d.file);
                }
                Fault::Dropout { at, len } => {
                    let lost = fx.iter().filter(|f| !f.valid).count() as u64;
                    assert!(lost >= len, "{}", d.file);
                    assert!(!fx[at as usize].valid && fx[(at + len) as usize].valid);
                }
                Fault::Jump { at, m } => {
                    // The jump stands out from its neighbours' mean by about m (1 m noise).
                    let lat = |k: u64| fx[k as usize].lat;
                    let off_m = (lat(at) - 0.5 * (lat(at - 1) + lat(at + 1))) * 111_195.0;
                    assert!((off_m - m).abs() < 10.0, "{}: {off_m} m", d.file);
                }
                Fault::TruncatedTail(_) | Fault::DuplicateTimes(_) => {}
            }
        }
    }
}
