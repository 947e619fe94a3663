//! Parquet outputs read back by other tools: pyarrow for the columns, units and values, DuckDB
//! for the partitioned folder as one table; and Parquet traces as inputs.

use std::path::Path;
use std::process::Command;

use crate::util::{ok, shared};

/// `python3 -c SCRIPT ARGS…`, or `None` (with a printed reason) when python3, pyarrow or
/// duckdb is missing.
fn python(script: &str, args: &[&str]) -> Option<String> {
    let probe = Command::new("python3")
        .args(["-c", "import pyarrow, pyarrow.parquet, duckdb"])
        .output();
    match probe {
        Ok(o) if o.status.success() => {}
        _ => {
            eprintln!("skipped: python3 with pyarrow and duckdb is not available (pip install pyarrow duckdb)");
            return None;
        }
    }
    let o = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        o.status.success(),
        "python check failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    Some(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// Checks each Parquet trace against the CSV of the same ingest (argv[1]: JSON list of
/// [csv, parquet] pairs), then the partitioned folder (argv[2]) with DuckDB against the sum
/// over the CSVs. The tolerances are the CSV's decimals (write.rs): 1e-9 s, 1e-6 km/h, 1e-8°,
/// 1e-3 m, 1e-6 %.
const CHECK_TRACES: &str = r#"
import csv, json, sys, math
import pyarrow.parquet as pq, duckdb
pairs = json.loads(sys.argv[1]); out = sys.argv[2]
tol = {"time_s": 1e-9, "speed_kmh": 1e-6, "lat_deg": 1e-8, "lon_deg": 1e-8,
       "altitude_m": 1e-3, "grade_pct": 1e-6, "segment": 0, "fix_type": 0, "filled": 0}
units = {"time_s": "s", "speed_kmh": "km/h", "lat_deg": "deg", "lon_deg": "deg",
         "altitude_m": "m", "grade_pct": "%"}
rows = 0; speed_sum = 0.0; dist = 0.0
for c, p in pairs:
    with open(c, newline="") as f:
        r = list(csv.reader(f))
    head, body = r[0], r[1:]
    t = pq.read_table(p)
    assert t.column_names == head, (p, t.column_names, head)
    for f in t.schema:
        got = (f.metadata or {}).get(b"unit")
        want = units.get(f.name)
        assert got == (want.encode() if want else None), (p, f.name, got)
    assert t.num_rows == len(body), (p, t.num_rows, len(body))
    cols = t.to_pydict()
    for j, name in enumerate(head):
        for i, cell in enumerate(row[j] for row in body):
            v = cols[name][i]
            if cell == "":
                assert v is None, (p, name, i, v)
                continue
            x = float(cell)
            v = float(v)
            assert abs(v - x) <= tol[name] * 0.5 + 1e-12 * abs(x), (p, name, i, v, x)
    rows += len(body)
    speed_sum += sum(float(row[1]) for row in body)
q = duckdb.sql(f"SELECT count(*), sum(speed_kmh), count(DISTINCT source) FROM read_parquet('{out}/traces/**/*.parquet', hive_partitioning=true)").fetchall()[0]
assert q[0] == rows, (q, rows)
assert abs(q[1] - speed_sum) <= 1e-6 * rows, (q, speed_sum)
assert q[2] == len(pairs), (q, len(pairs))
rep = duckdb.sql(f"SELECT count(*), sum(samples) FROM '{out}/reports.parquet' WHERE status = 'ok'").fetchall()[0]
assert rep == (len(pairs), rows), (rep, len(pairs), rows)
j = duckdb.sql(f"SELECT count(*) FROM read_parquet('{out}/traces/**/*.parquet', hive_partitioning=true) t JOIN '{out}/reports.parquet' r USING (source)").fetchall()[0]
assert j[0] == rows, j
u = pq.read_schema(f"{out}/reports.parquet").field("distance_m").metadata
assert u[b"unit"] == b"m", u
print(rows, len(pairs))
"#;

fn outputs(summary: &str) -> Vec<(String, String, String)> {
    let v: serde_json::Value = serde_json::from_str(summary).expect("summary JSON");
    let mut out: Vec<(String, String, String)> = v["written"]
        .as_array()
        .expect("written")
        .iter()
        .map(|w| {
            let s = |k: &str| w[k].as_str().unwrap_or_default().to_string();
            (s("input"), s("part"), s("output"))
        })
        .collect();
    out.sort();
    out
}

#[test]
fn ingest_folder_as_parquet_equals_the_csv_and_reads_as_one_table() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let gps = shared.join("data/gps");
    let gps = gps.to_str().unwrap();
    let csv_dir = dir.path().join("csv");
    let pq_dir = dir.path().join("pq");
    let a = ok(&["ingest", gps, "-o", csv_dir.to_str().unwrap(), "--json"]);
    let b = ok(&[
        "ingest",
        gps,
        "-o",
        pq_dir.to_str().unwrap(),
        "--format",
        "parquet",
        "--json",
    ]);
    let (a, b) = (outputs(&a), outputs(&b));
    assert_eq!(a.len(), b.len());
    assert!(a.len() >= 10, "the six logs give {} traces", a.len());
    let pairs: Vec<[&str; 2]> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| {
            assert_eq!((&x.0, &x.1), (&y.0, &y.1));
            assert!(y.2.ends_with("/part-0.parquet"), "{}", y.2);
            [x.2.as_str(), y.2.as_str()]
        })
        .collect();
    let pairs = serde_json::to_string(&pairs).unwrap();
    if let Some(out) = python(CHECK_TRACES, &[&pairs, pq_dir.to_str().unwrap()]) {
        eprintln!("rows, traces: {out}");
    }
}

#[test]
fn a_parquet_trace_reads_wherever_a_trace_csv_does() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let gpx = shared.join("data/gps/gpsbabel_dg100_car.gpx");
    let csv = dir.path().join("t.csv");
    let pq = dir.path().join("t.parquet");
    for o in [&csv, &pq] {
        ok(&["ingest", gpx.to_str().unwrap(), "-o", o.to_str().unwrap()]);
    }
    assert_eq!(
        &std::fs::read(&pq).unwrap()[..4],
        b"PAR1",
        "-o x.parquet picks Parquet"
    );
    let stats = |p: &Path| {
        let s = ok(&["stats", p.to_str().unwrap(), "--json"]);
        let mut v: serde_json::Value = serde_json::from_str(&s).unwrap();
        strip_names(&mut v);
        v
    };
    let (a, b) = (stats(&csv), stats(&pq));
    // The CSV rounds speed to 1e-6 km/h, the Parquet file keeps it exact: the statistics agree
    // within 1e-6 relative.
    assert_close(&a, &b);
}

fn strip_names(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            // The speed–acceleration and VSP histograms move a sample that sits on a bin edge to the
            // next bin when the CSV's 1e-6 km/h rounding crosses the edge: the exact values
            // are not the rounded ones, so their bins are not compared.
            m.retain(|k, x| !x.is_string() && k != "safd" && k != "vsp");
            m.values_mut().for_each(strip_names);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_names),
        _ => {}
    }
}

fn assert_close(a: &serde_json::Value, b: &serde_json::Value) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Number(x), V::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-6 * x.abs().max(1.0), "{x} vs {y}");
        }
        (V::Object(x), V::Object(y)) => {
            assert_eq!(x.len(), y.len());
            for (k, v) in x {
                if k == "kinetic_intensity_per_km" {
                    // PKE over ∫v³dt: its relative error is PKE's, which on a segment crawling
                    // at 1 m/s is 3e-5 from the CSV's rounding (gpsbabel_dg100_car segment 5:
                    // PKE 0.0012 m/s², hidden by the absolute floor; KI 0.49 1/km, not).
                    let (p, q) = (v.as_f64().unwrap(), y[k].as_f64().unwrap());
                    assert!((p - q).abs() <= 1e-4 * p.abs().max(1e-3), "{k}: {p} vs {q}");
                    continue;
                }
                assert_close(v, &y[k]);
            }
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(x, y)| assert_close(x, y));
        }
        (x, y) => assert_eq!(x, y),
    }
}

/// Steps as Parquet against the steps CSV of the same run: same columns, units, and values
/// within the CSV's decimals (sim.rs writes 4 to 6; 0.5e-2 covers the coarsest, rpm at 2).
const CHECK_STEPS: &str = r#"
import csv, sys
import pyarrow.parquet as pq
with open(sys.argv[1], newline="") as f:
    r = list(csv.reader(f))
t = pq.read_table(sys.argv[2])
assert t.column_names == r[0], (t.column_names, r[0])
assert t.num_rows == len(r) - 1
assert t.schema.field("energy_out_kwh").metadata[b"unit"] == b"kWh"
assert t.schema.field("soc_pct").metadata[b"unit"] == b"%"
assert t.schema.field("motor_speed_rpm").metadata[b"unit"] == b"rpm"
d = t.to_pydict()
for j, n in enumerate(r[0]):
    for i, row in enumerate(r[1:]):
        assert abs(float(d[n][i]) - float(row[j])) <= 0.5e-2, (n, i, d[n][i], row[j])
print(t.num_rows)
"#;

#[test]
fn sim_steps_as_parquet_match_the_steps_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("steps.csv");
    let pq = dir.path().join("steps.parquet");
    for o in [&csv, &pq] {
        ok(&["sim", "UDDS", "--out", o.to_str().unwrap()]);
    }
    assert_eq!(&std::fs::read(&pq).unwrap()[..4], b"PAR1");
    if let Some(n) = python(CHECK_STEPS, &[csv.to_str().unwrap(), pq.to_str().unwrap()]) {
        // UDDS: 1370 s at 1 Hz, 1370 steps after t = 0 (EPA's table has 1370 + 1 rows).
        eprintln!("steps: {n}");
    }
}

/// Statistics and micro-trips as Parquet tables against the JSON of the same run (argv[1],
/// argv[2]: stats JSON and Parquet; argv[3], argv[4]: micro-trips JSON and Parquet).
const CHECK_TABLES: &str = r#"
import json, sys
import pyarrow.parquet as pq
s = json.load(open(sys.argv[1])); t = pq.read_table(sys.argv[2])
assert t.num_rows == len(s) == 1, t.num_rows
d = t.to_pylist()[0]
assert d["distance_m"] == s[0]["distance_m"] and d["avg_speed_mps"] == s[0]["avg_speed_mps"]
assert t.schema.field("distance_m").metadata[b"unit"] == b"m"
assert t.schema.field("max_accel_mps2").metadata[b"unit"] == "m/s²".encode()
# EPA: UDDS is 7.45 mi (11.99 km) in 1369 s.
assert abs(d["distance_m"] - 11990) < 10, d["distance_m"]
m = json.load(open(sys.argv[3]))["microtrips"]; u = pq.read_table(sys.argv[4])
assert u.num_rows == len(m) > 5, (u.num_rows, len(m))
assert u.column("duration_s").to_pylist() == [x["duration_s"] for x in m]
assert u.schema.field("duration_s").metadata[b"unit"] == b"s"
print(u.num_rows)
"#;

#[test]
fn stats_and_microtrips_write_parquet_tables() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let (sj, sp, mj, mp) = (f("s.json"), f("s.parquet"), f("m.json"), f("m.parquet"));
    for o in [&sj, &sp] {
        ok(&["stats", "UDDS", "-o", o]);
    }
    for o in [&mj, &mp] {
        ok(&["microtrips", "UDDS", "-o", o]);
    }
    assert_eq!(&std::fs::read(&sp).unwrap()[..4], b"PAR1");
    if let Some(n) = python(CHECK_TABLES, &[&sj, &sp, &mj, &mp]) {
        eprintln!("micro-trips: {n}");
    }
}

#[test]
fn the_reports_table_lists_a_file_that_gave_no_trace() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.gpx");
    std::fs::write(&bad, "<gpx><trk><trkseg><trkpt lat=\"x\"").unwrap();
    let good = shared.join("data/gps/gpsd_nl2008u_car.nmea");
    let out = dir.path().join("pq");
    let o = crate::util::run(&[
        "ingest",
        good.to_str().unwrap(),
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--format",
        "parquet",
    ]);
    // One file gave no trace: the command fails, and says so in the table too.
    assert!(!o.status.success());
    let script = r#"
import sys, pyarrow.parquet as pq
t = pq.read_table(sys.argv[1] + "/reports.parquet").to_pylist()
st = sorted((r["status"], r["file"].rsplit("/", 1)[-1]) for r in t)
assert st == [("failed", "broken.gpx"), ("ok", "gpsd_nl2008u_car.nmea")], st
bad = [r for r in t if r["status"] == "failed"][0]
assert bad["source"] is None and bad["samples"] is None and "broken.gpx" in bad["reason"], bad
good = [r for r in t if r["status"] == "ok"][0]
assert good["source"] == "gpsd_nl2008u_car" and good["samples"] > 0, good
n = pq.read_table(sys.argv[1] + "/traces/source=gpsd_nl2008u_car/part-0.parquet").num_rows
assert n == good["samples"], (n, good)
"#;
    python(script, &[out.to_str().unwrap()]);
}
