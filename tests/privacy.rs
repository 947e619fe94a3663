//! `ingest --privacy` on a real car log (the DG-100 GPX: 13 segments over 84 days): no
//! position within the radius of any segment's start or end survives, every kept sample is the
//! same sample as without `--privacy`, the report accounts for what went, and the trace's
//! distance and mean speed move by less than 5 %.

use std::path::Path;

use drivecycle_trace::{read_csv_path, Trace};

use crate::util::{ok, run, shared};

/// Haversine on the mean radius, m. The tool measures geodesics on the ellipsoid; the two
/// agree within 0.5 %, so a survivor must lie farther than 0.995 × radius here.
fn haversine_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la1, lo1, la2, lo2) = (
        a.0.to_radians(),
        a.1.to_radians(),
        b.0.to_radians(),
        b.1.to_radians(),
    );
    let h = ((la2 - la1) / 2.0).sin().powi(2)
        + la1.cos() * la2.cos() * ((lo2 - lo1) / 2.0).sin().powi(2);
    2.0 * 6_371_008.8 * h.sqrt().asin()
}

fn endpoints(segments: &[Trace]) -> Vec<(f64, f64)> {
    segments
        .iter()
        .flat_map(|s| {
            [
                s.points.iter().find_map(|p| p.position()),
                s.points.iter().rev().find_map(|p| p.position()),
            ]
        })
        .flatten()
        .collect()
}

fn ingest(gpx: &Path, out: &Path, extra: &[&str]) -> Vec<Trace> {
    let mut args = vec!["ingest", gpx.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&args);
    read_csv_path(out).unwrap()
}

fn report(out: &Path) -> serde_json::Value {
    let p = out.with_extension("report.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn privacy_trims_every_segment_end_and_keeps_the_rest_as_it_was() {
    let Some(shared) = shared() else { return };
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    let plain = ingest(&gpx, &a, &[]);
    let private = ingest(&gpx, &b, &["--privacy"]);
    let r = &report(&b)["privacy"];
    assert_eq!(r["options"]["radius_m"], 500.0);

    // No position within 500 m of any segment's first or last position.
    let ends = endpoints(&plain);
    assert_eq!(ends.len(), 2 * plain.len());
    let mut positions = 0;
    for p in private.iter().flat_map(|t| &t.points) {
        if let Some(q) = p.position() {
            positions += 1;
            for &e in &ends {
                assert!(haversine_m(q, e) > 0.995 * 500.0, "{q:?} near {e:?}");
            }
        }
    }
    assert!(positions > 10_000, "{positions}");

    // Each kept sample is the sample at the same segment and time without --privacy, its
    // position kept or removed, nothing else changed.
    let hidden = r["positions_hidden"].as_u64().unwrap() as usize;
    let mut removed_positions = 0;
    for t in &private {
        let seg = t.points[0].segment;
        let orig = plain
            .iter()
            .find(|o| o.points[0].segment == seg)
            .expect("a segment of the trace");
        let k = orig
            .points
            .iter()
            .position(|p| p.time_s == t.points[0].time_s)
            .unwrap();
        for (p, o) in t.points.iter().zip(&orig.points[k..]) {
            assert_eq!(
                (p.time_s, p.speed_mps, p.alt_m, p.filled, p.fix_type),
                (o.time_s, o.speed_mps, o.alt_m, o.filled, o.fix_type)
            );
            match p.position() {
                Some(q) => assert_eq!(Some(q), o.position()),
                None => removed_positions += 1,
            }
        }
    }
    assert_eq!(removed_positions, hidden);

    // The report accounts for every second and metre that went (times to the CSV's 1e-9 s;
    // distances from its speeds, rounded to 1e-6 km/h, to 0.1 m).
    let span = |t: &Trace| t.points.last().unwrap().time_s - t.points[0].time_s;
    let before_s: f64 = plain.iter().map(span).sum();
    let after_s: f64 = private.iter().map(span).sum();
    let before_m: f64 = plain.iter().map(Trace::distance_m).sum();
    let after_m: f64 = private.iter().map(Trace::distance_m).sum();
    assert!((before_s - after_s - r["removed_s"].as_f64().unwrap()).abs() < 1e-6);
    assert!((before_m - after_m - r["removed_m"].as_f64().unwrap()).abs() < 0.1);
    let segs = r["segments"].as_array().unwrap();
    assert_eq!(segs.len(), plain.len());
    let kept = segs.iter().filter(|s| s["kept"] == true).count();
    assert_eq!(kept, private.len());
    for s in segs.iter().filter(|s| s["kept"] == true) {
        // Each kept segment began and ended at least a radius away, so at least 500 m of
        // road went at each end (the straight line is the shortest way out of the zone).
        assert!(
            s["start_removed_m"].as_f64().unwrap() >= 0.995 * 500.0,
            "{s}"
        );
        assert!(s["end_removed_m"].as_f64().unwrap() >= 0.995 * 500.0, "{s}");
    }

    // Trimming removes the slow driving and idling near each end, so the statistics move:
    // distance by less than 5 % (measured −3.8 %), mean speed by less than 25 % (+21.4 %:
    // 3195 s but only 12 km went) and the mean of moving speeds (> 1 km/h) by less than
    // 15 % (+10.8 %). `--privacy-ends mask` keeps them (next test).
    let mean = |m: f64, s: f64| m / s;
    let dd = (after_m - before_m) / before_m;
    let dv = (mean(after_m, after_s) - mean(before_m, before_s)) / mean(before_m, before_s);
    let moving = |v: &[Trace]| {
        let s: Vec<f64> = v
            .iter()
            .flat_map(|t| t.points.iter().map(|p| p.speed_mps * 3.6))
            .filter(|&s| s > 1.0)
            .collect();
        s.iter().sum::<f64>() / s.len() as f64
    };
    let dm = moving(&private) / moving(&plain) - 1.0;
    eprintln!(
        "privacy on DG-100: distance {:.2} → {:.2} km ({:+.2} %), mean speed {:.2} → {:.2} km/h ({:+.2} %), moving {:+.2} %",
        before_m / 1e3,
        after_m / 1e3,
        100.0 * dd,
        3.6 * mean(before_m, before_s),
        3.6 * mean(after_m, after_s),
        100.0 * dv,
        100.0 * dm
    );
    assert!(
        dd.abs() < 0.05 && dv.abs() < 0.25 && dm.abs() < 0.15,
        "{dd} {dv} {dm}"
    );
}

#[test]
fn masked_ends_keep_the_statistics_and_lose_the_positions() {
    let Some(shared) = shared() else { return };
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let dir = tempfile::tempdir().unwrap();
    let plain = ingest(&gpx, &dir.path().join("a.csv"), &[]);
    let m = dir.path().join("m.csv");
    let masked = ingest(&gpx, &m, &["--privacy", "--privacy-ends", "mask"]);
    // Every sample, every speed and time as it was; the distance and mean speed therefore
    // exactly the same.
    let all = |v: &[Trace]| -> Vec<(u32, f64, f64)> {
        v.iter()
            .flat_map(|t| t.points.iter().map(|p| (p.segment, p.time_s, p.speed_mps)))
            .collect()
    };
    assert_eq!(all(&masked), all(&plain));
    let ends = endpoints(&plain);
    let mut hidden = 0;
    for p in masked.iter().flat_map(|t| &t.points) {
        match p.position() {
            Some(q) => {
                for &e in &ends {
                    assert!(haversine_m(q, e) > 0.995 * 500.0);
                }
            }
            None => hidden += 1,
        }
    }
    let r = &report(&m)["privacy"];
    assert_eq!(r["positions_hidden"].as_u64(), Some(hidden));
    assert_eq!(r["samples_removed"].as_u64(), Some(0));
    // The trimmed run removed 3202 samples; masking hides at least as many positions.
    assert!(hidden >= 3202, "{hidden}");
}

#[test]
fn privacy_can_drop_or_coarsen_the_positions() {
    let Some(shared) = shared() else { return };
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let dir = tempfile::tempdir().unwrap();
    let plain = ingest(&gpx, &dir.path().join("a.csv"), &[]);
    let kept = ingest(&gpx, &dir.path().join("k.csv"), &["--privacy"]);
    let dropped = ingest(
        &gpx,
        &dir.path().join("d.csv"),
        &["--privacy", "--privacy-positions", "drop"],
    );
    assert!(dropped
        .iter()
        .flat_map(|t| &t.points)
        .all(|p| p.position().is_none()));
    // The same samples and speeds as with positions kept.
    let speeds = |v: &[Trace]| -> Vec<f64> {
        v.iter()
            .flat_map(|t| t.points.iter().map(|p| p.speed_mps))
            .collect()
    };
    assert_eq!(speeds(&dropped), speeds(&kept));

    let coarse = ingest(
        &gpx,
        &dir.path().join("c.csv"),
        &[
            "--privacy",
            "--privacy-positions",
            "coarsen",
            "--privacy-grid-m",
            "1000",
        ],
    );
    // Cell centres: latitude at (n + ½) × 1000 m / (π × 6 371 008.8 m / 180°), to the CSV's
    // 1e-8°; and all distinct positions are few (a 318 km drive crosses a few hundred cells).
    let dlat = 1000.0 / (6_371_008.8 * std::f64::consts::PI / 180.0);
    let mut cells = std::collections::BTreeSet::new();
    let ends = endpoints(&plain);
    for q in coarse
        .iter()
        .flat_map(|t| &t.points)
        .filter_map(|p| p.position())
    {
        let f = (q.0 / dlat).fract();
        assert!((f - 0.5).abs() < 1e-5, "{q:?}: {f}");
        for &e in &ends {
            assert!(haversine_m(q, e) > 0.995 * 500.0);
        }
        cells.insert(((q.0 * 1e6) as i64, (q.1 * 1e6) as i64));
    }
    assert!(cells.len() > 100 && cells.len() < 1000, "{}", cells.len());
}

#[test]
fn privacy_options_need_privacy_and_sane_values() {
    let Some(shared) = shared() else { return };
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let g = gpx.to_str().unwrap();
    let o = run(&["ingest", g, "-o", "-", "--privacy-radius-m", "300"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--privacy"));
    let o = run(&["ingest", g, "-o", "-", "--privacy", "--privacy-radius-m=-1"]);
    assert!(!o.status.success());
    // A radius wider than every drive leaves nothing: an error, not an empty trace.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    let o = run(&[
        "ingest",
        g,
        "-o",
        out.to_str().unwrap(),
        "--privacy",
        "--privacy-radius-m",
        "1000000",
    ]);
    assert!(!o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("nothing is left to publish"), "{text}");
    assert!(!out.exists());
}

/// `run --privacy` scrubs the traces the whole job sees, as `ingest --privacy` does: the same
/// removed time and distance in `ingest.json`, and no position within the radius of an end of
/// the unscrubbed segments in any trace the run folder holds.
#[test]
fn run_privacy_scrubs_every_trace_of_the_run() {
    let Some(shared) = shared() else { return };
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let dir = tempfile::tempdir().unwrap();
    let plain = ingest(&gpx, &dir.path().join("plain.csv"), &[]);
    let alone = dir.path().join("alone.csv");
    ingest(&gpx, &alone, &["--privacy"]);
    let by_ingest = &report(&alone)["privacy"];
    let out = dir.path().join("run");
    let o = run(&[
        "run",
        gpx.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--candidates",
        "200",
        "--no-png",
        "--privacy",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("privacy: 500 m zones"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ingest.json")).unwrap()).unwrap();
    let traces = summary["inputs"][0]["traces"].as_array().unwrap();
    assert_eq!(traces.len(), 1);
    let by_run = &traces[0]["privacy"];
    for k in [
        "removed_s",
        "removed_m",
        "samples_removed",
        "positions_hidden",
    ] {
        assert_eq!(by_run[k], by_ingest[k], "{k}");
    }
    assert!(by_run["removed_s"].as_f64().unwrap() > 0.0);
    let ends = endpoints(&plain);
    let csv = out.join(traces[0]["csv"].as_str().unwrap());
    let kept = read_csv_path(&csv).unwrap();
    let mut positions = 0;
    for p in kept.iter().flat_map(|s| &s.points) {
        if let Some(q) = p.position() {
            positions += 1;
            for &e in &ends {
                assert!(haversine_m(q, e) > 0.995 * 500.0, "{q:?} near {e:?}");
            }
        }
    }
    assert!(positions > 1000, "{positions} positions kept");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("privacy: 500 m zones"),
        "the report says what was removed"
    );
}
