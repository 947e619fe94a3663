//! `drivecycle stats | microtrips | build | compare`, end to end.

use crate::util::*;

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("JSON output")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

#[test]
fn stats_of_kathmandu_match_table_13_where_the_appendix_allows() {
    let v = json(&["stats", "kathmandu", "--json"]);
    let k = &v[0];
    // Table 13: 23 min 26 s; 6.09 km (the appendix trace integrates to 6.064 km); 15.5 km/h;
    // 53.6 km/h (the appendix's largest sample is 53.315); 1.766 m/s² (forward difference, 0.5 s).
    // The file's figures checked with numpy on cycles/kathmandu.csv: trapezoid distance
    // 6064.069 m, 6064.069 / 1406 × 3.6 = 15.527 km/h, largest diff(v)/diff(t) 1.76611 m/s² at
    // t = 1367 s (8.534 → 11.713 km/h).
    assert_eq!(f(&k["duration_s"]), 1406.0);
    assert!((f(&k["distance_m"]) - 6064.07).abs() < 0.01);
    assert!((f(&k["avg_speed_mps"]) * 3.6 - 15.53).abs() < 0.005);
    assert!((f(&k["max_speed_mps"]) * 3.6 - 53.315).abs() < 1e-9);
    assert!((f(&k["max_accel_mps2"]) - 1.766).abs() < 0.0005);
    // 15 stops, 6 micro-trips (tests/reference.py; see the library's Kathmandu test).
    assert_eq!(k["stops"], 15);
    assert_eq!(k["microtrips"], 6);
}

#[test]
fn stats_table_puts_cycles_side_by_side() {
    let out = ok(&["stats", "kathmandu", "udds"]);
    let head = out.lines().next().unwrap();
    assert!(
        head.contains("kathmandu") && head.contains("udds"),
        "{head}"
    );
    // UDDS (PROVENANCE.md): 1369 s, 11.99024 km, 31.53 km/h.
    let avg = out
        .lines()
        .find(|l| l.starts_with("avg_speed_kmh"))
        .unwrap();
    let cols: Vec<&str> = avg.split_whitespace().collect();
    assert_eq!(cols[1..], ["15.53", "31.53"]);
}

#[test]
fn microtrips_of_kathmandu() {
    let v = json(&["microtrips", "kathmandu", "--json"]);
    let m = v["microtrips"].as_array().unwrap();
    // Six, checked by eye on the plot and by tests/reference.py (see crates/cycle/src/microtrip.rs).
    let starts: Vec<f64> = m.iter().map(|m| f(&m["start_s"])).collect();
    assert_eq!(starts, [0.0, 93.0, 465.5, 675.0, 753.5, 1071.0]);
    let d: f64 = m.iter().map(|m| f(&m["distance_m"])).sum();
    assert!((d - 6064.07).abs() < 0.01);
    let g = v["groups"]["groups"].as_array().unwrap();
    assert_eq!(g.len(), 3);
    let n: u64 = g.iter().map(|g| g["microtrips"].as_u64().unwrap()).sum();
    assert_eq!(n, 6);
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn build_is_reproducible_from_its_seed() {
    let d = tempfile::tempdir().unwrap();
    let out = |name: &str, seed: &str| {
        let p = d.path().join(name);
        let ps = p.display().to_string();
        ok(&[
            "build",
            "kathmandu",
            "udds",
            "--duration",
            "900",
            "--candidates",
            "2000",
            "--seed",
            seed,
            "-o",
            &ps,
        ]);
        std::fs::read(p).unwrap()
    };
    let (a, b, c) = (out("a.csv", "5"), out("b.csv", "5"), out("c.csv", "6"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(String::from_utf8(a)
        .unwrap()
        .starts_with("time_s,speed_kmh\n"));
}

#[test]
fn build_explains_degenerate_populations_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let idle: String = std::iter::once("time_s,speed_kmh\n".to_string())
        .chain((0..60).map(|i| format!("{i},0.2\n")))
        .collect();
    let idle = write(d.path(), "idle.csv", &idle);
    let cruise: String = std::iter::once("time_s,speed_kmh\n".to_string())
        .chain((0..60).map(|i| format!("{i},{}\n", 40 + i % 5)))
        .collect();
    let cruise = write(d.path(), "cruise.csv", &cruise);
    let target = d.path().join("out.csv");
    let ts = target.display().to_string();
    for (args, says) in [
        (vec![idle.as_str()], "never moves"),
        (
            vec![cruise.as_str()],
            "no micro-trip starts and ends at rest",
        ),
        (
            vec!["kathmandu", "--duration", "3600"],
            "1406 s in total, shorter than the target 3600 s",
        ),
    ] {
        let mut a = vec!["build"];
        a.extend(&args);
        a.extend(["-o", &ts]);
        let o = run(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!target.exists(), "{args:?} left a file");
    }
    let o = run(&["stats", &idle]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("never moves"));
}

/// A folder named where trace files go is refused with what to name instead, said once (the
/// error ends with its cause's text, which the chain would repeat).
#[test]
fn a_folder_of_traces_is_refused_with_what_to_name() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().display().to_string();
    let out = d.path().join("out.csv").display().to_string();
    let o = run(&["build", &dir, "-o", &out]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let says =
        format!("{dir}: a folder, not a trace file: name the trace files in it ({dir}/*.csv)");
    assert_eq!(err, format!("error: loading {dir}\n  caused by: {says}\n"));
}

#[test]
fn compare_scores_a_cycle_against_itself_zero() {
    let v = json(&[
        "compare",
        "kathmandu",
        "udds",
        "--population",
        "kathmandu",
        "--json",
    ]);
    let a = v["assessments"].as_array().unwrap();
    assert!(f(&a[0]["score"]).abs() < 1e-9);
    // UDDS against Kathmandu: average speed 31.53 km/h (PROVENANCE.md: 11.99024 km in 1369 s)
    // vs 15.527 km/h (numpy: 6064.069 m in 1406 s), +103.1 %.
    let row = a[1]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["param"] == "avg_speed")
        .unwrap();
    assert!((f(&row["deviation_pct"]) - (31.530 / 15.527 - 1.0) * 100.0).abs() < 0.1);
    assert!(f(&a[1]["score"]) > 100.0);
}

/// Population: the two shared car GPS traces (1 Hz interpolated reference series, read in
/// place). The dg100 logger records nothing while stopped, so its interpolated trace has no stop
/// and none of it is usable; the 70mai trace has stops at 291, 428, 2376 and 2438 s, giving three
/// usable micro-trips of 137, 1948 and 71 s. A 2000 s ±5 % target takes the long one plus one
/// short one. The built cycle then runs through `drivecycle sim`.
#[test]
fn car_gps_traces_to_a_built_cycle_to_a_simulation() {
    let Some(shared) = shared() else { return };
    let r = shared.join("data/derived/ref");
    let a = r.join("drive_70mai_v1_11.1hz_interp.csv");
    let b = r.join("drive_dg100_navsatfix.1hz_interp.csv");
    let (a, b) = (a.display().to_string(), b.display().to_string());
    let d = tempfile::tempdir().unwrap();
    let cyc = d.path().join("built.csv");
    let cs = cyc.display().to_string();
    let v = json(&[
        "build",
        &a,
        &b,
        "--duration",
        "2000",
        "--candidates",
        "500",
        "-o",
        &cs,
        "--json",
    ]);
    let dur = f(&v["chosen"]["duration_s"]);
    assert!((1900.0..=2100.0).contains(&dur), "{dur}");
    let usable = v["microtrips"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["starts_at_rest"] == true && m["ends_at_rest"] == true)
        .count();
    assert_eq!(usable, 3);
    assert!(v["notes"].as_array().unwrap().iter().any(|n| n
        .as_str()
        .unwrap()
        .contains("drive_dg100_navsatfix.1hz_interp.csv: 0 of 1")));
    let built = drivecycle_cycle::Cycle::from_csv_path(&cyc).unwrap();
    assert!((built.duration_s() - dur).abs() < 1e-9);
    let sim = run(&["sim", &cs, "--json"]);
    assert!(
        sim.status.success(),
        "drivecycle sim on the built cycle failed: {}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    // The simulator drove the cycle that was written: same duration and distance.
    assert_eq!(f(&s["duration_s"]), built.duration_s());
    assert!((f(&s["cycle_distance_km"]) - built.distance_m() / 1000.0).abs() < 1e-9);
    assert!(f(&s["energy"]["battery_net_kwh"]) > 0.0);
}

/// A 20 Hz trace with uneven steps (the JC08 dyno schedule in ../shared/cycles): PROVENANCE.md
/// gives 1203.875 s and 8.17208 km for it, and JC08's official idle share is 29.7 % (358 zero
/// samples of the 1 Hz table's 1205). Here idle is the time between two samples both below
/// 1 km/h, 29.5 %: within 0.3 points, the two counting idle differently.
#[test]
fn stats_work_on_a_20_hz_trace() {
    let Some(shared) = shared() else { return };
    let p = shared.join("cycles/jc08_dyno_schedule_20hz.csv");
    let v = json(&["stats", &p.display().to_string(), "--json"]);
    let s = &v[0];
    assert_eq!(f(&s["duration_s"]), 1203.875);
    assert!(
        (f(&s["distance_m"]) - 8172.08).abs() < 0.01,
        "{}",
        s["distance_m"]
    );
    assert!((f(&s["idle_pct"]) - 29.7).abs() < 0.3, "{}", s["idle_pct"]);
}

/// UDDS from ../shared/cycles at 1 Hz and resampled to 10 Hz along the same lines: every
/// statistic within 1 % (`compare`'s deviation of the 10 Hz trace from the 1 Hz one, the SAFD
/// difference included) and the same stops and micro-trips: 16 and 16 (tests/reference.py,
/// whose counts of idle samples give 18 at 1 Hz and 16 at 10 Hz, and idle 19.01 % at both where
/// both-ends-idle intervals gave 18.1 % and 18.9 %). The forward-difference RPA is the one
/// figure that moves with the step (0.1646 against 0.1740 m/s², reference.py), which is why the
/// RDE one, on a 1 Hz line, is the default.
#[test]
fn statistics_do_not_move_with_the_sample_rate() {
    let Some(shared) = shared() else { return };
    let p = shared.join("cycles/udds.csv");
    let c = drivecycle_cycle::Cycle::from_csv_path(&p).unwrap();
    let fine = drivecycle_cycle::resample(&c, 0.1).unwrap();
    assert_eq!(fine.len(), 13_691);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("udds_10hz.csv");
    fine.write_csv(std::fs::File::create(&out).unwrap())
        .unwrap();
    let (ps, fs) = (p.display().to_string(), out.display().to_string());
    let v = json(&["compare", &fs, "--population", &ps, "--json"]);
    let rows = v["assessments"][0]["rows"].as_array().unwrap();
    // Param::ALL: the 18 of before, kinetic intensity and the VSP difference.
    assert_eq!(rows.len(), 20);
    for r in rows {
        let dev = f(&r["deviation_pct"]);
        if r["param"] == "rpa_forward" {
            assert!(dev > 5.0, "{r}");
            continue;
        }
        assert!(dev.abs() < 1.0, "{r}");
    }
    let s = json(&["stats", &ps, &fs, "--json"]);
    for k in &s.as_array().unwrap()[..] {
        assert_eq!(k["stops"], 16, "{}", k["name"]);
        assert_eq!(k["microtrips"], 16, "{}", k["name"]);
        assert!(
            (f(&k["idle_pct"]) - 19.0121).abs() < 1e-3,
            "{}",
            k["idle_pct"]
        );
        assert!(
            (f(&k["rpa_mps2"]) - 0.16594).abs() < 1e-5,
            "{}",
            k["rpa_mps2"]
        );
    }
}

/// `--method markov`: the walk ends at rest within ±5 % of the target, and the walks' idle share
/// is within 1 point of the resampled population's (the stationary share would match by
/// construction; the walks' can drift, see the library test).
#[test]
fn markov_build_ends_at_rest_near_the_target() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("m.csv");
    let ps = p.display().to_string();
    let v = json(&[
        "build",
        "kathmandu",
        "udds",
        "--method",
        "markov",
        "--duration",
        "900",
        "--candidates",
        "400",
        "-o",
        &ps,
        "--json",
    ]);
    let c = drivecycle_cycle::Cycle::from_csv_path(&p).unwrap();
    assert!(
        (855.0..=945.0).contains(&c.duration_s()),
        "{}",
        c.duration_s()
    );
    assert_eq!(*c.speed_mps.last().unwrap(), 0.0);
    let m = &v["markov"];
    assert!(
        (f(&m["walk_idle_pct"]) - f(&m["observed_idle_pct"])).abs() < 1.0,
        "{m}"
    );
}

/// `--method local` reports the moves it scored, `microtrips` still names the random draw, and
/// a Markov order past 3 is an error that names it.
#[test]
fn build_methods_on_the_command_line() {
    let d = tempfile::tempdir().unwrap();
    let ps = d.path().join("l.csv").display().to_string();
    let base = [
        "build",
        "kathmandu",
        "--duration",
        "900",
        "-o",
        &ps,
        "--json",
    ];
    let v = json(&[&base[..], &["--method", "local", "--candidates", "200"]].concat());
    assert_eq!(v["method"], "local");
    assert!(
        v["evaluations"].as_u64().unwrap() > 0,
        "{}",
        v["evaluations"]
    );
    let v = json(&[&base[..], &["--method", "microtrips", "--candidates", "50"]].concat());
    assert_eq!(v["method"], "random");
    let out = run(&[&base[..], &["--method", "markov", "--order", "4"]].concat());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("order is 4; expected 1 to 3"), "{err}");
}

/// `--offer`: a population's own trace, offered, is assessed with the candidates; offered alone
/// (no candidates) against itself it scores 0.
#[test]
fn an_offered_cycle_is_ranked_with_the_candidates() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("o.csv");
    let ps = p.display().to_string();
    let v = json(&[
        "build",
        "kathmandu",
        "--candidates",
        "0",
        "--offer",
        "kathmandu",
        "--offer",
        "udds",
        "-o",
        &ps,
        "--json",
    ]);
    let r = v["ranked"].as_array().unwrap();
    assert_eq!(r[0]["source"]["name"], "kathmandu");
    assert!(f(&r[0]["score"]).abs() < 1e-9);
    assert!(f(&r[1]["score"]) > 100.0);
}

/// `run --method` builds the cycle with that method, as `build --method` does, and says so in
/// `build.json`: on the demo fleet, local search from the same 200 random candidates ends
/// below the best of them (it starts from them and keeps only improvements).
#[test]
fn run_builds_with_the_method_asked_for() {
    let d = tempfile::tempdir().unwrap();
    let built = |method: &str| {
        let out = d.path().join(method);
        let o = run(&[
            "run",
            "-o",
            &out.display().to_string(),
            "--method",
            method,
            "--candidates",
            "200",
            "--no-png",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("build.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let (random, local) = (built("random"), built("local"));
    assert_eq!(random["method"], "random");
    assert_eq!(local["method"], "local");
    let score = |b: &serde_json::Value| b["score"].as_f64().unwrap();
    assert!(
        score(&local) < score(&random),
        "{} {}",
        score(&local),
        score(&random)
    );
}
