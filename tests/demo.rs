//! `drivecycle run` with no logs: the bundled demo fleet (`data/demo-fleet/`, made by
//! `crates/ingest/examples/make_demo_fleet`), a cycle built by genuine selection among its
//! drives, the study's Kathmandu cycle beside it, and the SAFD heat maps of the report.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use drivecycle_cycle::{population_stats, stats, Cycle, StatsOptions};
use serde_json::Value;

use crate::util::{bin, root};

struct Demo {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
}

/// One demo run shared by the tests below, from the repository root as `make run` does.
fn demo() -> &'static Demo {
    static D: OnceLock<Demo> = OnceLock::new();
    D.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("out");
        let o = bin()
            .args(["run", "-o", &dir.display().to_string()])
            .args(["--candidates", "2000", "--no-png"])
            .current_dir(root())
            .output()
            .expect("drivecycle runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        Demo { _tmp: tmp, dir }
    })
}

fn json(dir: &Path, name: &str) -> Value {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn demo_runs_on_the_whole_fleet_in_three_formats() {
    let d = demo();
    let run = json(&d.dir, "run.json");
    assert_eq!(run["demo"], Value::Bool(true));
    let inputs: Vec<&str> = run["inputs"]
        .as_array()
        .expect("inputs")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    // Every file of data/demo-fleet, which the generator makes: 4 ULog, 3 GPX, 3 CSV.
    let mut fleet: Vec<String> = std::fs::read_dir(root().join("data/demo-fleet"))
        .expect("data/demo-fleet")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    fleet.sort();
    assert_eq!(fleet.len(), 10);
    let names: Vec<String> = inputs
        .iter()
        .map(|p| {
            Path::new(p)
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(names, fleet);
    for (ext, n) in [("ulg", 4), ("gpx", 3), ("csv", 3)] {
        assert_eq!(
            names.iter().filter(|f| f.ends_with(ext)).count(),
            n,
            "{ext}"
        );
    }
    let ingest = json(&d.dir, "ingest.json");
    for i in ingest["inputs"].as_array().expect("inputs") {
        assert!(i["error"].is_null(), "{i}");
    }
    // A cycle chosen among several drives: not the one trace's micro-trips reordered, whose
    // statistics match it exactly (0.00 %).
    let build = json(&d.dir, "build.json");
    assert!(
        build["population"]["traces"]
            .as_array()
            .expect("traces")
            .len()
            >= 8
    );
    let score = build["score"].as_f64().expect("score");
    assert!(score > 0.5, "weighted deviation {score} %");
    let analysis = json(&d.dir, "analysis.json");
    let cycles: Vec<&str> = analysis["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .filter_map(|c| c["cycle"].as_str())
        .collect();
    assert!(cycles.contains(&"kathmandu"), "{cycles:?}");
}

#[test]
fn demo_report_says_the_fleet_is_synthetic_and_how_it_was_made() {
    let html = std::fs::read_to_string(demo().dir.join("report.html")).expect("html");
    let a = html.find("<section id=\"data\">").expect("data section");
    let data = &html[a..a + html[a..].find("</section>").expect("end")];
    for want in [
        "synthetic",
        "make_demo_fleet",
        "Kathmandu drive cycle",
        "micro-trips",
        "data/README.md",
    ] {
        assert!(data.contains(want), "{want}: {data}");
    }
}

/// The `<rect>`s of one heat-map panel: (title text, data-v).
fn cells<'a>(svg: &'a str, panel: &str) -> Vec<(&'a str, f64)> {
    let open = format!("class=\"dc-cells\" data-series=\"{panel}\"");
    let a = svg.find(&open).unwrap_or_else(|| panic!("panel {panel}"));
    let g = &svg[a..a + svg[a..].find("</g>").expect("group end")];
    g.split("<rect ")
        .skip(1)
        .map(|r| {
            let v = r
                .split("data-v=\"")
                .nth(1)
                .and_then(|s| s.split('"').next());
            let title = r
                .split("<title>")
                .nth(1)
                .and_then(|s| s.split("</title>").next());
            (
                title.expect("title"),
                v.expect("data-v").parse().expect("number"),
            )
        })
        .collect()
}

/// The SAFD bin of a cell's title `LO–HI km/h, ALO–AHI m/s²: …` on the default bins.
fn bin_of(title: &str) -> usize {
    let nums: Vec<f64> = title
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter(|s| !s.is_empty() && *s != "-")
        .filter_map(|s| s.parse().ok())
        .collect();
    let b = StatsOptions::default().safd;
    let speed = (nums[0] / b.speed_step_kmh).round() as usize;
    let half = (b.accel_max_mps2 / b.accel_step_mps2).round() as i64;
    // The acceleration bin centred between its two edges.
    let centre = (nums[2] + nums[3]) / 2.0;
    let accel = (centre / b.accel_step_mps2).round() as i64 + half;
    speed * (2 * half + 1) as usize + accel as usize
}

#[test]
fn demo_report_has_safd_heat_maps_matching_the_cycle_crate() {
    let d = demo();
    let html = std::fs::read_to_string(d.dir.join("report.html")).expect("html");
    let a = html
        .find("<svg id=\"chart-safd\"")
        .expect("the SAFD heat maps");
    let svg = &html[a..a + html[a..].find("</svg>").expect("svg end")];
    for want in [
        "speed (km/h)",
        "acceleration (m/s²)",
        "population",
        "built cycle",
    ] {
        assert!(svg.contains(want), "{want}");
    }
    assert!(d.dir.join("charts/safd.svg").is_file());
    let opts = StatsOptions::default();
    // The built cycle's SAFD straight from its CSV by crates/cycle.
    let cycle = Cycle::from_csv_path(&d.dir.join("cycle.csv")).expect("cycle.csv");
    let c = stats(&cycle, &opts).expect("stats").safd;
    // The population's from the trace files of the run's population.
    let build = json(&d.dir, "build.json");
    let ingest = json(&d.dir, "ingest.json");
    let set_aside = build["set_aside"].as_array().map_or(0, Vec::len);
    assert_eq!(set_aside, 0, "every drive is in the population");
    let mut traces = Vec::new();
    for i in ingest["inputs"].as_array().expect("inputs") {
        for t in i["traces"].as_array().expect("traces") {
            let p = d.dir.join(t["csv"].as_str().expect("csv"));
            traces.extend(Cycle::load_segments(&p.display().to_string()).expect("trace"));
        }
    }
    let p = population_stats(&traces, &opts).expect("population").safd;
    let built = cells(svg, "built cycle");
    assert!(!built.is_empty());
    // To 1e-6 percentage points: the CSVs round speeds, the report has the unrounded ones.
    for (title, v) in &built {
        let want = c.time_pct[bin_of(title)];
        assert!((v - want).abs() < 1e-6, "{title}: {v} vs {want}");
    }
    // Every share of the cycle's time is drawn: they add up to 100 %.
    let total: f64 = built.iter().map(|x| x.1).sum();
    assert!((total - 100.0).abs() < 1e-6, "{total}");
    for (title, v) in cells(svg, "population") {
        let want = p.time_pct[bin_of(title)];
        assert!((v - want).abs() < 1e-6, "{title}: {v} vs {want}");
    }
    let diff = cells(svg, "cycle − population");
    assert!(diff.iter().any(|x| x.1 > 0.0) && diff.iter().any(|x| x.1 < 0.0));
    for (title, v) in diff {
        let k = bin_of(title);
        let want = c.time_pct[k] - p.time_pct[k];
        assert!((v - want).abs() < 1e-6, "{title}: {v} vs {want}");
    }
}
