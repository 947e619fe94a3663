//! `drivecycle build --vehicle --holdout-pct --seeds`: the vehicle's energy per km as a term,
//! the hold-out and the spread over seeds, end to end.

use crate::util::{ok, root};

const POP: [&str; 4] = ["kathmandu", "udds", "wltc1", "nedc"];

fn vehicle() -> String {
    root()
        .join("vehicles/nissan-frontier-ev.toml")
        .display()
        .to_string()
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(args)).expect("JSON output")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// `drivecycle sim CYCLE --json`: (net battery Wh, km driven).
fn sim_wh_km(cycle: &str, vehicle: &str) -> (f64, f64) {
    let s = json(&["sim", cycle, "--vehicle", vehicle, "--json"]);
    let km = f(&s["distance_km"]);
    (f(&s["energy"]["battery_net_kwh"]) * 1000.0, km)
}

#[test]
fn build_energy_term_matches_the_simulator_on_the_population_and_the_cycle() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("c.csv").display().to_string();
    let veh = vehicle();
    let mut args = vec!["build"];
    args.extend(POP);
    args.extend([
        "--duration",
        "1200",
        "--candidates",
        "2000",
        "--top",
        "3",
        "--vehicle",
        &veh,
        "--energy-weight",
        "10",
        "--rerank",
        "64",
        "--holdout-pct",
        "50",
        "--seeds",
        "3",
        "-o",
        &out,
        "--json",
    ]);
    let v = json(&args);
    let e = &v["external"];
    // The population's value is the vehicle over every trace, distance-weighted, as `sim`
    // gives it trace by trace.
    let (mut wh, mut km) = (0.0, 0.0);
    for c in POP {
        let (a, b) = sim_wh_km(c, &veh);
        wh += a;
        km += b;
    }
    assert!((f(&e["population"]) - wh / km).abs() < 1e-6, "{e}");
    // The chosen cycle's value is `sim` on the cycle written (CSV rounding aside).
    let (cw, ck) = sim_wh_km(&out, &veh);
    assert!(
        (f(&e["candidate"]) - cw / ck).abs() < 0.05,
        "{e} vs {}",
        cw / ck
    );
    assert_eq!(e["candidates_evaluated"].as_u64(), Some(64));
    // Its weighted deviation is in the rank score on top of the statistics' score.
    let rank = f(&v["ranked"][0]["score"]);
    let stats_score = f(&v["assessment"]["score"]);
    assert!((rank - stats_score - 10.0 * f(&e["deviation_pct"]).abs()).abs() < 1e-9);

    // Three seeds, the build's first; the median of three is the middle one.
    let s = &v["validation"]["seeds"];
    let scores: Vec<f64> = s["scores"].as_array().unwrap().iter().map(f).collect();
    assert_eq!(s["seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(scores[0], rank);
    let mut sorted = scores.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(f(&s["median"]), sorted[1]);
    assert_eq!((f(&s["min"]), f(&s["max"])), (sorted[0], sorted[2]));

    // Half of four traces held out, disjoint from the two built on.
    let h = &v["validation"]["holdout"];
    let names = |k: &str| -> Vec<String> {
        h[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_string())
            .collect()
    };
    let (b, o) = (names("build_traces"), names("held_out_traces"));
    assert_eq!((b.len(), o.len()), (2, 2));
    assert!(b.iter().all(|x| !o.contains(x)));
    assert!(f(&h["holdout_score"]).is_finite() && f(&h["build_score"]).is_finite());
}

#[test]
fn convergence_ends_at_the_best_search_score_and_never_rises() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("c.csv").display().to_string();
    let mut args = vec!["build"];
    args.extend(POP);
    args.extend([
        "--duration",
        "1200",
        "--candidates",
        "3000",
        "-o",
        &out,
        "--json",
    ]);
    let v = json(&args);
    let c = v["convergence"].as_array().unwrap();
    let n: Vec<u64> = c
        .iter()
        .map(|x| x["candidates"].as_u64().unwrap())
        .collect();
    assert_eq!(n, [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 3000]);
    let best: Vec<f64> = c
        .iter()
        .filter_map(|x| x["best_search_score"].as_f64())
        .collect();
    assert!(best.windows(2).all(|w| w[1] <= w[0]), "{best:?}");
    // Without a late term the joined candidates are the search's best, so the lowest search
    // score among them is the search's.
    let lowest = v["ranked"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| f(&r["search_score"]))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(best.last().copied(), Some(lowest));
    assert!(v["external"].is_null());
}
