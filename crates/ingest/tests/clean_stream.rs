//! The streaming cleaner: samples come out as the fixes go in, memory does not grow with the
//! track, and a position step the receiver's speed can't explain splits the trace.

use std::cell::Cell;

use drivecycle_ingest::{
    clean, CleanOptions, Cleaner, Fix, GapKind, SplitReason, TracePoint, Track,
};

/// 1° of longitude at 45°N on WGS 84, m (the tests' tolerances allow for the geodesic along the
/// parallel being a hair shorter).
const M_PER_DEG_LON_45N: f64 = 78_846.8;

/// A fix `x_m` metres east of 45°N 0°E at `t` s with receiver speed `v` m/s.
fn fx(t: f64, x_m: f64, v: f64) -> Fix {
    Fix {
        time_s: t,
        lat_deg: 45.0,
        lon_deg: x_m / M_PER_DEG_LON_45N,
        speed_mps: Some(v),
        fix_type: Some(3),
        ..Fix::default()
    }
}

/// A drive that goes on forever: 10 m/s for 60 s, a 20 s stop, again (one fix a second).
fn endless(i: usize) -> Fix {
    let t = i as f64;
    let (lap, k) = (i / 80, i % 80);
    let x0 = lap as f64 * 600.0;
    if k < 60 {
        fx(t, x0 + 10.0 * k as f64, 10.0)
    } else {
        fx(t, x0 + 600.0, 0.0)
    }
}

/// Peak resident memory of this process, kB (Linux).
fn vm_hwm_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

#[test]
fn samples_leave_within_a_few_fixes_and_memory_stays_flat() {
    const N: usize = 300_000;
    let o = CleanOptions::default();
    let emitted = Cell::new(0usize);
    let last_t = Cell::new(-1.0);
    let before = vm_hwm_kb();
    let mut c = Cleaner::new(&o, |p: TracePoint| {
        assert!(p.time_s > last_t.get(), "time goes forward");
        last_t.set(p.time_s);
        emitted.set(emitted.get() + 1);
    })
    .unwrap();
    let mut worst_lag = 0usize;
    for i in 0..N {
        c.push(&endless(i));
        // At 1 Hz on a 1 s step one sample per fix: the three-fix jump look-ahead and the
        // speed and gap decisions hold back only a handful.
        worst_lag = worst_lag.max(i + 1 - emitted.get().min(i + 1));
    }
    let rep = c.finish().unwrap();
    let after = vm_hwm_kb();
    // A resampled sample also waits for the grid step after it.
    assert!(worst_lag <= 5 + 1, "samples held back: {worst_lag}");
    assert_eq!(emitted.get(), N);
    assert_eq!((rep.samples, rep.fixes_kept), (N, N));
    // 3750 laps of 600 m (59 s at 10 m/s, two 1 s ramps of 5 m, the stop), less the last
    // lap's start-up ramp, which has no fix after it.
    assert!(
        (rep.distance_m - (3750.0 * 600.0 - 5.0)).abs() < 1e-3,
        "{}",
        rep.distance_m
    );
    // The samples held in memory would be 16.8 MB (TracePoint is 56 bytes); the stream must
    // stay within a few MB of where it started.
    if let (Some(a), Some(b)) = (before, after) {
        assert!(b.saturating_sub(a) < 8 * 1024, "peak RSS grew {} kB", b - a);
    }
}

#[test]
fn a_step_the_receiver_speed_cant_explain_splits_the_trace() {
    // The MTK M-241 case: 0.5 m/s on the receiver, then 238.8 m in 5 s and on from there at
    // 0.5 m/s. Filled, that makes 172 km/h; the trace must be split there instead.
    let mut f: Vec<Fix> = (0..10).map(|i| fx(i as f64, 0.5 * i as f64, 0.5)).collect();
    for i in 0..10 {
        let t = 14.0 + i as f64;
        f.push(fx(t, 4.5 + 238.8 + 0.5 * i as f64, 0.5));
    }
    let track = Track {
        name: "mtk".into(),
        fixes: f,
        warnings: vec![],
    };
    let (tr, rep) = clean(&track, &CleanOptions::default()).unwrap();
    assert_eq!(rep.segments.len(), 2);
    assert_eq!(rep.dropped.total(), 0);
    let s = &rep.gaps.splits[0];
    assert_eq!(s.reason, SplitReason::PositionStep);
    assert_eq!(s.at_s, 9.0);
    assert_eq!(s.duration_s, 5.0);
    assert!((s.distance_m - 238.8).abs() < 0.1, "{}", s.distance_m);
    let peak = tr.points.iter().fold(0.0f64, |m, p| m.max(p.speed_mps));
    assert!((peak - 0.5).abs() < 1e-9, "peak {peak} m/s");
    assert!(rep
        .warnings
        .iter()
        .any(|w| w.contains("position steps 239 m")));
}

#[test]
fn a_lone_fix_the_receiver_speed_cant_reach_is_dropped() {
    // 1 m/s, then one fix 41 m on in 1 s (from 1 m/s to 1 m/s, 10 m/s² reaches 6 m/s at
    // 0.5 s: at most 3.5 m, plus 20 m of position error), then back on the line.
    let mut f: Vec<Fix> = (0..6).map(|i| fx(i as f64, i as f64, 1.0)).collect();
    f.push(fx(6.0, 46.0, 1.0));
    f.extend((7..12).map(|i| fx(i as f64, i as f64, 1.0)));
    let track = Track {
        name: "t".into(),
        fixes: f,
        warnings: vec![],
    };
    let (_, rep) = clean(&track, &CleanOptions::default()).unwrap();
    assert_eq!(rep.dropped.jump_against_receiver_speed, 1);
    assert_eq!(rep.segments.len(), 1);
}

#[test]
fn a_gap_fill_ramps_to_a_plateau_no_faster_than_the_fixes_support() {
    // 8 m/s at both ends of a 20 s gap covering 200 m (mean 10 m/s). At 1.5 m/s² the plateau
    // v = 8 + w solves 20 (8 + w) − w² / 1.5 = 200: w² − 30 w + 60 = 0, w = 2.155, v = 10.155 m/s
    // (ramps of 1.44 s), within 1.1 × 10.
    let f = vec![
        fx(0.0, 0.0, 8.0),
        fx(1.0, 8.0, 8.0),
        fx(21.0, 208.0, 8.0),
        fx(22.0, 216.0, 8.0),
    ];
    let track = Track {
        name: "t".into(),
        fixes: f,
        warnings: vec![],
    };
    let (tr, rep) = clean(&track, &CleanOptions::default()).unwrap();
    assert_eq!(rep.gaps.interpolated.count, 1);
    let peak = tr.points.iter().fold(0.0f64, |m, p| m.max(p.speed_mps));
    assert!((peak - 10.155).abs() < 0.001, "peak {peak}");
    // On the ramp at 1.5 m/s²: 1 s into the gap the profile is at 8 + 1.5 = 9.5 m/s, and it
    // reaches the plateau 10.1548 m/s at 1 + 2.1548 / 1.5 = 2.4365 s, inside the next grid
    // step. That step holds 0.4365 × (9.5 + 10.1548) / 2 + 0.5635 × 10.1548 = 10.0119 m where
    // the trapezoid of its ends gives (9.5 + 10.1548) / 2 = 9.8274 m; the sample at 3 s is on
    // the plateau (no room above it), so the sample at 2 s takes the 0.1845 m over its 1 s
    // weight: 9.6845 m/s, and the trace covers the profile's distance.
    assert!(
        (tr.points[2].speed_mps - 9.6845).abs() < 1e-4,
        "{}",
        tr.points[2].speed_mps
    );
    assert!((tr.distance_m() - 216.0).abs() < 0.5, "{}", tr.distance_m());

    // 30 m in 3 s between fixes whose receiver reads 0 m/s: from standstill to standstill,
    // 10 m/s² covers at most 2 × 10 × 1.5² / 2 = 22.5 m; the jump check lets it through (22.5 m
    // plus 20 m of position error), the gap can't be bridged.
    let f = vec![
        fx(0.0, 0.0, 0.0),
        fx(1.0, 0.0, 0.0),
        fx(4.0, 30.0, 0.0),
        fx(5.0, 30.0, 0.0),
    ];
    let track = Track {
        name: "t".into(),
        fixes: f,
        warnings: vec![],
    };
    let (_, rep) = clean(&track, &CleanOptions::default()).unwrap();
    assert_eq!(rep.gaps.split.count, 1, "{:?}", rep.gaps);
    assert_eq!(rep.gaps.longest[0].kind, GapKind::Split);
    assert_eq!(rep.gaps.splits[0].reason, SplitReason::Unbridgeable);
}
