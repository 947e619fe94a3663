//! `drivecycle run` end to end, `drivecycle report` re-rendering, and the HTML report in a real
//! browser.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;

use crate::util::{bin, root, run};

/// One pipeline run shared by the tests below (it takes a few seconds in a debug build).
struct Results {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    stdout: String,
}

/// The input of the shared run: the single-log demo when it is there, else the study's
/// Kathmandu cycle as a ready-made trace (both are the same route and speeds), so the values
/// below can be checked against the study's. The default run, on the demo fleet, is tests/demo.rs's.
fn input() -> Vec<String> {
    let demo = root().join("data/kathmandu-demo.ulg");
    if demo.is_file() {
        vec![demo.display().to_string()]
    } else {
        vec![root().join("cycles/kathmandu.csv").display().to_string()]
    }
}

fn results() -> &'static Results {
    static R: OnceLock<Results> = OnceLock::new();
    R.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("out");
        let mut args: Vec<String> = vec!["run".into()];
        args.extend(input());
        args.extend([
            "-o".into(),
            dir.display().to_string(),
            "--candidates".into(),
            "2000".into(),
        ]);
        // From the repository root, as `make run` does, so the demo log is found by its path.
        let o = bin()
            .args(&args)
            .current_dir(root())
            .output()
            .expect("drivecycle runs");
        assert!(
            o.status.success(),
            "drivecycle {args:?} failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        Results {
            _tmp: tmp,
            dir,
            stdout: String::from_utf8(o.stdout).expect("utf-8"),
        }
    })
}

fn json(dir: &Path, name: &str) -> Value {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Columns of a CSV by header name.
fn columns(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rdr = csv::Reader::from_path(path).expect("csv opens");
    let names: Vec<String> = rdr
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let mut cols = vec![Vec::new(); names.len()];
    for rec in rdr.records() {
        let rec = rec.expect("record");
        for (j, c) in cols.iter_mut().enumerate() {
            c.push(rec[j].parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    (names, cols)
}

fn col<'a>(names: &[String], cols: &'a [Vec<f64>], name: &str) -> &'a [f64] {
    let i = names
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no column {name} in {names:?}"));
    &cols[i]
}

/// Trapezoidal distance of a time (s) – speed (km/h) trace, km.
fn distance_km(t: &[f64], v_kmh: &[f64]) -> f64 {
    t.windows(2)
        .zip(v_kmh.windows(2))
        .map(|(tt, vv)| (tt[1] - tt[0]) * (vv[0] + vv[1]) / 2.0 / 3600.0)
        .sum()
}

fn num(v: &Value, key: &str) -> f64 {
    v.get(key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number {key} in {v}"))
}

#[test]
fn run_writes_every_file_it_lists() {
    let r = results();
    let info = json(&r.dir, "run.json");
    let files = info["files"].as_array().expect("files list");
    assert!(files.len() >= 15, "{files:?}");
    for f in files {
        let f = f.as_str().expect("file name");
        assert!(
            r.dir.join(f).exists(),
            "run.json lists {f} but it is not there"
        );
    }
    for f in [
        "ingest.json",
        "cycle.csv",
        "build.json",
        "stats.json",
        "analysis.json",
        "sim_summary.json",
        "sim_steps.csv",
        "report.html",
    ] {
        assert!(files.iter().any(|x| x == f), "{f} is not listed");
    }
    // No temporary file of the atomic writes is left behind.
    for e in std::fs::read_dir(&r.dir).expect("out dir") {
        let name = e.expect("entry").file_name().to_string_lossy().into_owned();
        assert!(!name.starts_with(".tmp"), "left over: {name}");
    }
    // The terminal summary names the report.
    assert!(r.stdout.contains("report.html"), "{}", r.stdout);
}

#[test]
fn the_simulation_drives_the_built_cycle() {
    let r = results();
    let (n, c) = columns(&r.dir.join("cycle.csv"));
    let t = col(&n, &c, "time_s");
    let v = col(&n, &c, "speed_kmh");
    assert_eq!(t[0], 0.0, "a built cycle starts at 0 s");
    let d = distance_km(t, v);
    let s = json(&r.dir, "sim_summary.json");
    // The distance the simulation was asked to drive is the built cycle's, to rounding of the
    // CSV's decimal speeds; the distance driven is within 1 % of it (the driver follows).
    assert!(
        (num(&s, "cycle_distance_km") - d).abs() < 1e-6,
        "{} vs {d}",
        s["cycle_distance_km"]
    );
    assert!(
        (num(&s, "distance_km") - d).abs() < 0.01 * d,
        "{} vs {d}",
        s["distance_km"]
    );
    assert!((num(&s, "duration_s") - (t[t.len() - 1] - t[0])).abs() < 1e-9);
    // Per-step records: one per cycle sample, ending in the summary's state of charge.
    let (sn, sc) = columns(&r.dir.join("sim_steps.csv"));
    let soc = col(&sn, &sc, "soc_pct");
    assert_eq!(soc.len(), t.len());
    assert!((soc[soc.len() - 1] - num(&s, "soc_final_pct")).abs() < 1e-9);
    // Wh/km is the net battery energy over the distance driven.
    let wh_km = num(&s["energy"], "battery_net_kwh") * 1000.0 / num(&s, "distance_km");
    assert!((wh_km - num(&s, "wh_per_km")).abs() < 1e-6 * wh_km);
}

#[test]
fn population_statistics_match_the_traces() {
    let r = results();
    let ing = json(&r.dir, "ingest.json");
    let mut dist = 0.0;
    let mut dur = 0.0;
    for t in ing["inputs"]
        .as_array()
        .expect("inputs")
        .iter()
        .flat_map(|i| i["traces"].as_array().expect("traces").clone())
    {
        let (n, c) = columns(&r.dir.join(t["csv"].as_str().expect("csv")));
        let tt = col(&n, &c, "time_s");
        dist += distance_km(tt, col(&n, &c, "speed_kmh"));
        dur += tt[tt.len() - 1] - tt[0];
    }
    let stats = json(&r.dir, "stats.json");
    let row = stats["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .find(|r| r["name"] == "avg_speed")
        .expect("avg_speed row")
        .clone();
    // Average speed of the population = its distance over its duration, km/h.
    let want = dist / (dur / 3600.0);
    assert!(
        (num(&row, "population") - want).abs() < 1e-3 * want,
        "{row} vs {want}"
    );
    // The study's Table 13: 6.09 km in 23 min 26 s at 15.5 km/h for the Kathmandu route; our
    // trapezoid over the Appendix B samples gives 6.06 km (the study's figure is rounded up
    // from the same data, or integrates differently).
    assert!((dist - 6.06).abs() < 0.1, "population distance {dist} km");
    assert!(
        (want - 15.5).abs() < 0.2,
        "population average speed {want} km/h"
    );
    // Deviations are (cycle − population) / population.
    let dev = num(&row, "deviation_pct");
    let calc = (num(&row, "cycle") - num(&row, "population")) / num(&row, "population") * 100.0;
    assert!((dev - calc).abs() < 1e-6, "{dev} vs {calc}");
    let b = json(&r.dir, "build.json");
    assert!((num(&b, "score") - num(&stats, "score")).abs() < 1e-9);
    assert!(!b["microtrips"].as_array().expect("microtrips").is_empty());
}

#[test]
fn regeneration_and_gears_follow_the_physics() {
    let r = results();
    let runs = json(&r.dir, "regen.json");
    let runs = runs.as_array().expect("regen runs");
    let shares: Vec<f64> = runs.iter().map(|x| num(x, "regen_share")).collect();
    assert_eq!(shares, [0.0, 0.3, 0.5, 0.8]);
    // No regeneration at 0 %; more regeneration, more charge left and less energy drawn.
    assert_eq!(num(&runs[0]["summary"]["energy"], "regen_kwh"), 0.0);
    for w in runs.windows(2) {
        assert!(num(&w[1]["summary"], "soc_final_pct") > num(&w[0]["summary"], "soc_final_pct"));
        assert!(
            num(&w[1]["summary"]["energy"], "battery_net_kwh")
                < num(&w[0]["summary"]["energy"], "battery_net_kwh")
        );
    }
    // Table 6 of the study (gear 2, 6.745: 114.01 km/h at 6000 rpm, truncated).
    let a = json(&r.dir, "analysis.json");
    let g2 = &a["gear_speeds"][1];
    assert!(
        (num(g2, "speed_at_max_rpm_kmh") - 114.02).abs() < 0.01,
        "{g2}"
    );
    // Lower gears turn the motor faster, so the same wheel torque needs less motor torque:
    // the largest torque falls from gear 1 to gear 5 ... on the quasi-static demand.
    let gears = a["cycles"][0]["gears"].as_array().expect("gears");
    for w in gears.windows(2) {
        assert!(num(&w[0], "max_torque_nm") < num(&w[1], "max_torque_nm"));
    }
}

#[test]
fn the_per_gear_demand_is_the_quasi_static_analysis_at_every_sample() {
    let r = results();
    let a = json(&r.dir, "analysis.json");
    let (names, cols) = columns(&r.dir.join("sim_gears.csv"));
    let gears = a["cycles"][0]["gears"].as_array().expect("gears");
    assert!(!gears.is_empty());
    for g in gears {
        let k = num(g, "gear");
        let demand = col(&names, &cols, &format!("demand_torque_nm_gear_{k}"));
        // Its largest value is the Tables 7–9 figure of analysis.json for that gear (the CSV
        // prints full f64 precision).
        let max = demand.iter().copied().fold(f64::MIN, f64::max);
        let want = num(g, "max_torque_nm");
        assert!(
            (max - want).abs() < 1e-9 * want.max(1.0),
            "gear {k}: {max} vs {want}"
        );
        // The forward model's torque never passes the motor's envelope, the demand may.
        let fwd = col(&names, &cols, &format!("torque_nm_gear_{k}"));
        assert!(fwd
            .iter()
            .all(|t| *t <= num(&a["motor"], "peak_torque_nm") + 1e-9));
    }
}

#[test]
fn the_report_inlines_every_chart_and_needs_no_network() {
    let r = results();
    let html = std::fs::read_to_string(r.dir.join("report.html")).expect("report.html");
    let charts: Vec<PathBuf> = std::fs::read_dir(r.dir.join("charts"))
        .expect("charts dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    assert!(charts.len() >= 15, "{} charts", charts.len());
    for c in &charts {
        let svg = std::fs::read_to_string(c).expect("svg");
        assert!(html.contains(svg.trim()), "{} is not inlined", c.display());
        let png = c.with_extension("png");
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{} is not a PNG",
            png.display()
        );
    }
    assert_eq!(html.matches("<svg ").count(), charts.len());
    // Nothing is fetched: the only URL is the SVG namespace name, which is never loaded.
    let without_ns = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for bad in [
        "http://",
        "https://",
        "<link",
        "<script src",
        "<img",
        "@import",
        "fetch(",
        "XMLHttpRequest",
    ] {
        assert!(!without_ns.contains(bad), "the report contains {bad}");
    }
    // One script, inline, the project's own (crates/report/assets/interactive.js).
    assert_eq!(html.matches("<script").count(), 1);
    assert!(html.contains("<script>\n// drivecycle report: hover read-outs"));
    for id in [
        "summary",
        "cycle",
        "analysis",
        "simulation",
        "regeneration",
        "sweeps",
    ] {
        assert!(
            html.contains(&format!("<section id=\"{id}\">")),
            "no section {id}"
        );
    }
}

#[test]
fn report_rerenders_identically() {
    let r = results();
    let tmp = tempfile::tempdir().expect("temp dir");
    let copy = tmp.path().join("out");
    copy_dir(&r.dir, &copy);
    std::fs::remove_file(copy.join("report.html")).expect("rm report");
    std::fs::remove_dir_all(copy.join("charts")).expect("rm charts");
    let o = run(&["report", &copy.display().to_string()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = std::fs::read(r.dir.join("report.html")).expect("original");
    let b = std::fs::read(copy.join("report.html")).expect("re-rendered");
    assert!(a == b, "report.html differs after re-rendering");
    for e in std::fs::read_dir(r.dir.join("charts")).expect("charts") {
        let p = e.expect("entry").path();
        let name = p.file_name().expect("name");
        let again = std::fs::read(copy.join("charts").join(name)).expect("re-rendered chart");
        assert!(
            std::fs::read(&p).expect("chart") == again,
            "{name:?} differs"
        );
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read dir") {
        let e = e.expect("entry");
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).expect("copy");
        }
    }
}

#[test]
fn report_without_results_says_so() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let o = run(&["report", &tmp.path().display().to_string()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holds no drivecycle results"), "{err}");
    assert!(!tmp.path().join("report.html").exists());
    let o = run(&["report", "/nonexistent/drivecycle-out"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/drivecycle-out"));
}

#[test]
fn run_reports_a_bad_input_and_goes_on() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let bad = tmp.path().join("broken.gpx");
    std::fs::write(&bad, "<?xml version=\"1.0\"?><gpx><trk><trkseg><trkpt lat=").expect("write");
    let out = tmp.path().join("out");
    // Files of the user's in a folder that holds no run: kept, whatever their names.
    std::fs::create_dir_all(out.join("charts")).expect("mkdir");
    std::fs::create_dir_all(out.join("traces")).expect("mkdir");
    std::fs::write(out.join("charts/route.svg"), "<svg/>").expect("write");
    std::fs::write(out.join("traces/07-old.csv"), "time_s,speed_kmh\n").expect("write");
    std::fs::write(out.join("notes.txt"), "mine").expect("write");
    let good = root().join("cycles/kathmandu.csv");
    let o = run(&[
        "run",
        &bad.display().to_string(),
        &good.display().to_string(),
        "-o",
        &out.display().to_string(),
        "--candidates",
        "200",
        "--no-png",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("failed") && stdout.contains("broken.gpx"),
        "{stdout}"
    );
    let ing = json(&out, "ingest.json");
    let inputs = ing["inputs"].as_array().expect("inputs");
    assert!(inputs[0]["error"].is_string(), "{}", inputs[0]);
    assert!(inputs[1]["error"].is_null(), "{}", inputs[1]);
    // A time–speed CSV has no positions, so no route chart this time; the user's files stay.
    assert!(
        !String::from_utf8_lossy(&std::fs::read(out.join("run.json")).expect("run.json"))
            .contains("charts/route.svg")
    );
    assert_eq!(
        std::fs::read_to_string(out.join("charts/route.svg")).expect("kept"),
        "<svg/>"
    );
    assert!(out.join("traces/07-old.csv").exists());
    assert!(out.join("traces/01-kathmandu_csv.csv").exists());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).expect("kept"),
        "mine"
    );

    // Nothing usable at all: a clear error, and no report.
    let out2 = tmp.path().join("out2");
    let o = run(&[
        "run",
        &bad.display().to_string(),
        "-o",
        &out2.display().to_string(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no input gave a usable trace") && err.contains("broken.gpx"),
        "{err}"
    );
    assert!(!out2.join("report.html").exists());
}

/// The Chromium binary, if one is installed.
fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(o) = Command::new("which").arg(name).output() {
            let p = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if o.status.success() && !p.is_empty() {
                return Some(PathBuf::from(p));
            }
        }
    }
    None
}

fn chromium_args(profile: &Path) -> Vec<String> {
    [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("--user-data-dir={}", profile.display())])
    .collect()
}

#[test]
fn the_report_renders_its_charts_in_chromium() {
    let Some(browser) = chromium() else {
        eprintln!("skipped: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let r = results();
    let url = format!("file://{}", r.dir.join("report.html").display());
    let tmp = tempfile::tempdir().expect("temp dir");

    // The DOM after rendering holds every chart as an SVG element with its drawing inside.
    let o = Command::new(&browser)
        .args(chromium_args(&tmp.path().join("profile-dom")))
        .args(["--dump-dom", &url])
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dom = String::from_utf8_lossy(&o.stdout);
    let charts = std::fs::read_dir(r.dir.join("charts"))
        .expect("charts")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "svg"))
        })
        .count();
    assert_eq!(
        dom.matches("<svg ").count(),
        charts,
        "SVG elements in the rendered DOM"
    );
    assert!(
        dom.matches("<polyline").count() >= charts,
        "charts have their lines"
    );

    // A screenshot of the top of the page: the summary and its narrative, the route, the first
    // charts in colour.
    let shot = tmp.path().join("report.png");
    let o = Command::new(&browser)
        .args(chromium_args(&tmp.path().join("profile-shot")))
        .args([
            format!("--screenshot={}", shot.display()),
            "--window-size=1280,9000".into(),
            url.clone(),
        ])
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let file = std::fs::File::open(&shot).expect("screenshot written");
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    assert_eq!((info.width, info.height), (1280, 9000));
    let px = info.color_type.samples();
    let mut colours = std::collections::HashSet::new();
    // Pixels in the charts' first two series colours (Tableau blue #4e79a7, orange #f28e2b):
    // the report's text and tables use neither.
    let (mut blue, mut orange) = (0usize, 0usize);
    let near = |p: &[u8], c: [u8; 3]| (0..3).all(|i| p[i].abs_diff(c[i]) <= 6);
    for p in buf[..info.buffer_size()].chunks_exact(px) {
        colours.insert((p[0], p[1], p[2]));
        blue += usize::from(near(p, [0x4e, 0x79, 0xa7]));
        orange += usize::from(near(p, [0xf2, 0x8e, 0x2b]));
    }
    // Measured on the Kathmandu run: about 1300 colours and 100 000 pixels of each; a page of
    // text with empty chart frames has a few hundred grey levels and none of either colour.
    assert!(colours.len() > 500, "{} distinct colours", colours.len());
    assert!(
        blue > 10_000 && orange > 10_000,
        "{blue} blue and {orange} orange pixels"
    );
    if let Ok(keep) = std::env::var("DRIVECYCLE_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).expect("keep screenshot");
    }
}

/// The DOM of the report after its script ran, opened at `fragment`.
fn dom_after_script(browser: &Path, profile: &Path, fragment: &str) -> String {
    let url = format!(
        "file://{}#{fragment}",
        results().dir.join("report.html").display()
    );
    let o = Command::new(browser)
        .args(chromium_args(profile))
        .args(["--virtual-time-budget=5000", "--dump-dom", &url])
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn hovering_a_chart_in_chromium_reads_back_the_simulated_values() {
    let Some(browser) = chromium() else {
        eprintln!("skipped: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let r = results();
    let tmp = tempfile::tempdir().expect("temp dir");
    // A synthetic mouse move over the speed chart at t = 600 s (the script's #hover= link).
    let dom = dom_after_script(&browser, &tmp.path().join("p1"), "hover=speed_follow@600");
    let shown: Vec<&str> = dom
        .split("<div class=\"dc-readout\">")
        .skip(1)
        .filter_map(|d| d.split("</div>").next())
        .collect();
    assert_eq!(shown.len(), 1, "one read-out shown: {shown:?}");
    // "time 598.7 s · simulated vehicle: 8.382 km/h · cycle: 8.488 km/h"
    let text = shown[0];
    let value = |label: &str| -> f64 {
        let at = text
            .find(label)
            .unwrap_or_else(|| panic!("no {label} in {text}"))
            + label.len();
        text[at..]
            .split_whitespace()
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no number after {label} in {text}"))
    };
    let t = value("time ");
    assert!((t - 600.0).abs() < 3.0, "hovered at {t} s, not near 600 s");
    // The values at that time in sim_steps.csv, interpolated as the line is drawn.
    let (names, cols) = columns(&r.dir.join("sim_steps.csv"));
    let time = col(&names, &cols, "time_s");
    let at = |name: &str| {
        let y = col(&names, &cols, name);
        let k = time.iter().position(|x| *x > t).expect("inside the run");
        y[k - 1] + (t - time[k - 1]) / (time[k] - time[k - 1]) * (y[k] - y[k - 1])
    };
    for (label, column) in [
        ("simulated vehicle: ", "speed_kmh"),
        ("cycle: ", "target_speed_kmh"),
    ] {
        let (got, want) = (value(label), at(column));
        assert!(
            (got - want).abs() < 0.01,
            "{label}{got} km/h read back, {want} km/h in sim_steps.csv at {t} s"
        );
    }
    // Every chart with several series gets a toggle for each.
    assert!(
        dom.contains("<button type=\"button\" aria-pressed=\"true\">simulated vehicle</button>")
    );

    // Zoom to 200–400 s: the lines are redrawn from their data over that range only.
    let dom = dom_after_script(
        &browser,
        &tmp.path().join("p2"),
        "zoom=speed_follow@200-400",
    );
    let svg_at = dom.find("id=\"chart-speed_follow\"").expect("chart");
    let svg = &dom[svg_at..svg_at + dom[svg_at..].find("</svg>").expect("end")];
    assert!(svg.contains("data-zoom=\"200.0 400.0\""), "not zoomed");
    let lines = lines_of(&format!("<svg {svg}"));
    let sim = lines
        .iter()
        .find(|l| l.0 == "simulated vehicle")
        .expect("line");
    assert!(
        sim.2.iter().all(|p| p.0 > 198.0 && p.0 < 402.0),
        "points outside the zoom"
    );
    assert!(
        sim.2.len() > 150 && sim.2.len() < 260,
        "{} points in 200 s",
        sim.2.len()
    );
}

#[test]
fn report_names_a_damaged_result_file_and_writes_nothing() {
    let r = results();
    let tmp = tempfile::tempdir().expect("temp dir");
    let copy = tmp.path().join("out");
    copy_dir(&r.dir, &copy);
    std::fs::remove_file(copy.join("report.html")).expect("rm report");
    std::fs::write(copy.join("stats.json"), "{\"rows\": [").expect("damage");
    let o = run(&["report", &copy.display().to_string()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("stats.json"), "{err}");
    assert!(
        !copy.join("report.html").exists(),
        "no report from damaged results"
    );
    // A CSV with a non-number names the file, line and column.
    copy_dir(&r.dir, &copy);
    std::fs::write(copy.join("cycle.csv"), "time_s,speed_kmh\n0,0\n1,fast\n").expect("damage");
    let o = run(&["report", &copy.display().to_string()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cycle.csv") && err.contains("line 3") && err.contains("speed_kmh"),
        "{err}"
    );
}

/// A chart of the shared run, as SVG text.
fn chart(name: &str) -> String {
    let p = results().dir.join("charts").join(format!("{name}.svg"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The value of attribute `name` in an SVG element's text.
fn attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = element.find(&key)? + key.len();
    element[at..].split('"').next()
}

/// A drawn line: series name, panel, points (x, y) in data units.
type DrawnLine = (String, Option<String>, Vec<(f64, f64)>);

/// Every hand-drawn line of a chart: its series name, panel, and points in data units (read
/// back through its `data-map`).
fn lines_of(svg: &str) -> Vec<DrawnLine> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|e| {
            // Up to the tag's end: "/>" in a file, ">" in a browser's DOM.
            let e = &e[..e.find('>')?];
            let series = attr(e, "data-series")?.to_string();
            let m: Vec<f64> = attr(e, "data-map")?
                .split(' ')
                .map(|v| v.parse().expect("map number"))
                .collect();
            let inv =
                |p: f64, lo: f64, hi: f64, p0: f64, p1: f64| lo + (p - p0) / (p1 - p0) * (hi - lo);
            let pts = attr(e, "points")?
                .split(' ')
                .filter_map(|xy| {
                    let (a, b) = xy.split_once(',')?;
                    let (a, b): (f64, f64) = (a.parse().ok()?, b.parse().ok()?);
                    Some((
                        inv(a, m[0], m[1], m[2], m[3]),
                        inv(b, m[4], m[5], m[6], m[7]),
                    ))
                })
                .collect();
            Some((series, attr(e, "data-panel").map(String::from), pts))
        })
        .collect()
}

#[test]
fn the_regeneration_chart_and_csv_agree_with_the_regeneration_table() {
    let r = results();
    let runs = json(&r.dir, "regen.json");
    let runs = runs.as_array().expect("regen runs");
    let (names, cols) = columns(&r.dir.join("sim_regen.csv"));
    let energy = chart("energy_regen");
    let lines = lines_of(&energy);
    let html = std::fs::read_to_string(r.dir.join("report.html")).expect("report.html");
    let net = |x: &Value| num(&x["summary"]["energy"], "battery_net_kwh");
    for x in runs {
        let share = (num(x, "regen_share") * 100.0).round();
        let e = &x["summary"]["energy"];
        // The table's battery energy is out − in at the terminals (regen.json).
        let want = num(e, "battery_out_kwh") - num(e, "battery_in_kwh");
        assert!((net(x) - want).abs() < 1e-9);
        let csv_last = *col(&names, &cols, &format!("energy_net_kwh_regen_{share}"))
            .last()
            .expect("rows");
        assert!(
            (csv_last - want).abs() < 1e-9,
            "sim_regen.csv at {share} %: {csv_last} against out − in {want}"
        );
        // The chart's line ends there too (to the SVG's 0.01 px).
        let (_, _, pts) = lines
            .iter()
            .find(|l| l.0 == format!("regen {share} %"))
            .unwrap_or_else(|| panic!("no line for {share} %"));
        let end = pts.last().expect("points").1;
        assert!((end - want).abs() < 2e-3, "chart {end} against {want}");
        // The caption's saving is the table's 0 % energy less this share's.
        if share > 0.0 {
            let saves = format!("{:.3} kWh at {share} %", net(&runs[0]) - net(x));
            assert!(html.contains(&saves), "the caption does not say {saves}");
        }
    }
}

#[test]
fn the_cycle_line_is_drawn_dashed_over_the_simulated_speed() {
    let svg = chart("speed_follow");
    let sim = svg
        .find("data-series=\"simulated vehicle\"")
        .expect("simulated line");
    let cycle = svg.find("data-series=\"cycle\"").expect("cycle line");
    assert!(
        cycle > sim,
        "the cycle is drawn first, under the simulated speed"
    );
    let e = &svg[cycle..];
    let e = &e[..e.find("/>").expect("end")];
    assert!(
        e.contains("stroke-dasharray"),
        "the cycle line is not dashed"
    );
}

#[test]
fn smooth_curves_are_drawn_at_sub_pixel_precision() {
    // Plotters rounds to whole pixels: a state of charge falling 5 % over 300 px was a staircase.
    for name in ["soc_regen", "steady_torque", "steady_power"] {
        let svg = chart(name);
        let pts: Vec<&str> = svg
            .split("points=\"")
            .skip(1)
            .filter(|_| true)
            .flat_map(|p| p.split('"').next().unwrap_or("").split(' '))
            .collect();
        let fractional = pts
            .iter()
            .filter(|p| p.split(',').any(|v| v.contains('.') && !v.ends_with(".00")))
            .count();
        assert!(fractional > 50, "{name}: {fractional} sub-pixel points");
    }
}

#[test]
fn per_gear_charts_are_one_panel_per_gear() {
    let a = json(&results().dir, "analysis.json");
    let gears = a["gear_speeds"].as_array().expect("gears").len();
    for name in ["torque_gears", "torque_demand_gears"] {
        let panels: std::collections::BTreeSet<String> = lines_of(&chart(name))
            .into_iter()
            .filter_map(|l| l.1)
            .collect();
        assert_eq!(panels.len(), gears, "{name}: panels {panels:?}");
    }
}

#[test]
fn operating_point_charts_carry_the_motor_envelope_and_efficiency_contours() {
    let a = json(&results().dir, "analysis.json");
    let m = &a["motor"];
    let g = &a["gear_speeds"][1];
    // The default vehicle runs in gear 2: Table 6's 114.02 km/h at 6000 rpm is the top speed.
    for (name, peak) in [
        ("torque_speed", num(m, "peak_torque_nm")),
        ("power_speed", num(m, "peak_power_kw")),
    ] {
        let lines = lines_of(&chart(name));
        let env: Vec<(f64, f64)> = lines
            .iter()
            .filter(|l| l.0 == "motor envelope, gear 2")
            .flat_map(|l| l.2.clone())
            .collect();
        assert!(!env.is_empty(), "{name}: no envelope");
        let top = env.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert!(
            (top - peak).abs() < 1e-3 * peak,
            "{name}: envelope top {top}, motor {peak}"
        );
        let v_max = env.iter().map(|p| p.0).fold(f64::MIN, f64::max);
        assert!(
            (v_max - num(g, "speed_at_max_rpm_kmh")).abs() < 0.1,
            "{name}: envelope ends at {v_max} km/h"
        );
        assert!(
            lines.iter().any(|l| l.0.starts_with("efficiency ")),
            "{name}: no efficiency contour"
        );
    }
}

#[test]
fn reference_labels_keep_off_the_data() {
    let svg = chart("sweep_mass_kg_power");
    let at = svg.find(">\nmotor limit\n</text>").expect("label");
    let tag = &svg[svg[..at].rfind("<text").expect("text")..at];
    let x: f64 = attr(tag, "x").and_then(|v| v.parse().ok()).expect("x");
    let y: f64 = attr(tag, "y").and_then(|v| v.parse().ok()).expect("y");
    let right = attr(tag, "text-anchor") == Some("end");
    // The label's box: about 80 px wide, 14 px tall, above its anchor point.
    let (x0, x1) = if right { (x - 80.0, x) } else { (x, x + 80.0) };
    for c in svg.split("<circle").skip(1) {
        let cx: f64 = attr(c, "cx")
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN);
        let cy: f64 = attr(c, "cy")
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN);
        assert!(
            !(cx > x0 - 4.0 && cx < x1 + 4.0 && cy > y - 20.0 && cy < y + 8.0),
            "a data point at ({cx}, {cy}) is under the label at ({x}, {y})"
        );
    }
}

#[test]
fn every_line_chart_names_units_on_both_axes_and_the_footer_is_plain_text() {
    let dir = results().dir.join("charts");
    for e in std::fs::read_dir(&dir).expect("charts") {
        let p = e.expect("entry").path();
        if p.extension().is_none_or(|x| x != "svg") {
            continue;
        }
        let svg = std::fs::read_to_string(&p).expect("svg");
        for e in svg
            .split("<polyline")
            .skip(1)
            .filter(|e| e.contains("data-x="))
        {
            for axis in ["data-x", "data-y"] {
                let label = attr(e, axis).unwrap_or("");
                assert!(
                    label.contains('(') && label.ends_with(')'),
                    "{}: axis {label:?} has no unit",
                    p.display()
                );
            }
        }
    }
    let html = std::fs::read_to_string(results().dir.join("report.html")).expect("html");
    let footer = &html[html.find("<footer>").expect("footer")..];
    assert!(!footer.contains('`'), "raw Markdown in the footer");
}

/// The plain text of a report section.
fn section_text(html: &str, id: &str) -> String {
    let a = html
        .find(&format!("<section id=\"{id}\">"))
        .unwrap_or_else(|| panic!("no section {id}"));
    let b = a + html[a..].find("</section>").expect("section end");
    let mut out = String::new();
    let mut in_tag = false;
    for c in html[a..b].chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            c if !in_tag => out.push(c),
            _ => {}
        }
    }
    out.replace("&#39;", "'").replace("&gt;", ">")
}

#[test]
fn the_narrative_says_where_the_data_came_from_and_what_it_means() {
    let r = results();
    let html = std::fs::read_to_string(r.dir.join("report.html")).expect("html");
    let run = json(&r.dir, "run.json");
    let data = section_text(&html, "data");
    assert_eq!(
        data.contains("synthetic"),
        run["demo"] == Value::Bool(true),
        "the demo, and only the demo, is flagged synthetic: {data}"
    );
    let build = json(&r.dir, "build.json");
    let one = build["population"]["traces"]
        .as_array()
        .expect("traces")
        .len()
        == 1;
    let rep = section_text(&html, "representative");
    assert_eq!(rep.contains("The population is one trace"), one, "{rep}");
    // The range and the limiting component from sim_summary.json, by hand: each peak over its
    // limit; on the Kathmandu run torque leads (142.7 of 200 N·m, 71 %).
    let s = json(&r.dir, "sim_summary.json");
    let veh = section_text(&html, "vehicle");
    let range = format!(
        "{:.1} km using the state of charge",
        num(&s, "range_soc_km")
    );
    assert!(veh.contains(&range), "{veh}");
    let a = json(&r.dir, "analysis.json");
    let m = &a["motor"];
    let mut shares = [
        (
            "motor torque",
            num(&s, "max_torque_nm") / num(m, "peak_torque_nm"),
        ),
        (
            "motor power",
            num(&s, "peak_motor_power_kw") / num(m, "peak_power_kw"),
        ),
        (
            "motor speed",
            num(&s, "max_motor_speed_rpm") / num(m, "max_speed_rpm"),
        ),
        (
            "battery discharge current",
            num(&s, "max_discharge_current_a") / num(&s, "pack_max_discharge_current_a"),
        ),
        (
            "battery charge current",
            num(&s, "max_regen_current_a") / num(&s, "pack_max_charge_current_a"),
        ),
    ];
    shares.sort_by(|a, b| b.1.total_cmp(&a.1));
    let want = format!(
        "The limiting component on this cycle is the {}",
        shares[0].0
    );
    assert!(veh.contains(&want), "{veh}");
    let gear = &a["recommendation"]["gear"];
    assert!(veh.contains(&format!("Recommended gear: {gear}")), "{veh}");
    // 120 km × Wh/km of the summary.
    let usable = format!("{:.1} kWh usable", 120.0 * num(&s, "wh_per_km") / 1000.0);
    assert!(veh.contains(&usable), "{veh}");
}

#[test]
fn every_compared_cycle_gets_the_studys_per_cycle_figures() {
    // HWFET and WLTC class 2 always; a CSV named with --compare-cycle too.
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path().join("out");
    let udds = root().join("cycles/udds.csv").display().to_string();
    let kathmandu = root().join("cycles/kathmandu.csv").display().to_string();
    let dir_s = dir.display().to_string();
    crate::util::ok(&[
        "run",
        &udds,
        "-o",
        &dir_s,
        "--candidates",
        "200",
        "--no-png",
        "--compare-cycle",
        &kathmandu,
    ]);
    let a = json(&dir, "analysis.json");
    let names: Vec<&str> = a["cycles"]
        .as_array()
        .expect("cycles")
        .iter()
        .filter_map(|c| c["cycle"].as_str())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
    assert_eq!(&names[1..3], ["hwfet", "wltc2"]);
    assert!(names[3].ends_with("kathmandu.csv"), "{names:?}");
    for (k, stem) in [(1, "hwfet"), (2, "wltc2"), (3, "kathmandu")] {
        for fig in [
            "torque_demand_gears",
            "motor_power",
            "soc_regen",
            "energy_regen",
        ] {
            let p = dir.join(format!("charts/cycle{k}_{stem}_{fig}.svg"));
            assert!(p.is_file(), "{} missing", p.display());
        }
    }
    // HWFET's net energy at 50 % is what `drivecycle sim` gives on its own.
    let sim = crate::util::ok(&["sim", "hwfet", "--regen-share", "0.5", "--json"]);
    let sim: Value = serde_json::from_str(&sim).expect("sim json");
    let want = num(&sim["energy"], "battery_net_kwh");
    let svg =
        std::fs::read_to_string(dir.join("charts/cycle1_hwfet_energy_regen.svg")).expect("svg");
    let (_, _, pts) = lines_of(&svg)
        .into_iter()
        .find(|l| l.0 == "regen 50 %")
        .expect("50 % line");
    let end = pts.last().expect("points").1;
    assert!(
        (end - want).abs() < 2e-3,
        "chart ends at {end}, sim says {want}"
    );
    let html = std::fs::read_to_string(dir.join("report.html")).expect("html");
    assert!(
        html.contains(&format!("<td class=\"num\">{want:.3}</td>")),
        "table has {want:.3}"
    );
}

/// `run.mcap` holds what the run folder holds, for Foxglove: each trace's positions as a
/// `foxglove.LocationFix` channel, the cycle and every simulation step, values as in the CSVs.
#[test]
fn run_mcap_holds_the_route_the_cycle_and_every_step() {
    let r = results();
    let bytes = std::fs::read(r.dir.join("run.mcap")).expect("run.mcap");
    let mut by_topic: std::collections::BTreeMap<String, Vec<(u64, Value)>> = Default::default();
    let mut schemas: std::collections::BTreeMap<String, String> = Default::default();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a message");
        let topic = m.channel.topic.clone();
        if let Some(s) = &m.channel.schema {
            schemas.insert(topic.clone(), s.name.clone());
        }
        let v: Value = serde_json::from_slice(&m.data).expect("JSON");
        by_topic.entry(topic).or_default().push((m.log_time, v));
    }
    // The route: every position of the first trace, in order, on its own clock from 0 s.
    let trace_csv = std::fs::read_dir(r.dir.join("traces"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .min()
        .expect("a trace");
    let (names, cols) = columns(&trace_csv);
    let col = |n: &str| &cols[names.iter().position(|c| c == n).expect(n)];
    if names.iter().any(|n| n == "lat_deg") {
        let (t, lat, lon) = (col("time_s"), col("lat_deg"), col("lon_deg"));
        let fixes: Vec<usize> = (0..t.len()).filter(|&i| lat[i].is_finite()).collect();
        let route = &by_topic["/route/01"];
        assert_eq!(schemas["/route/01"], "foxglove.LocationFix");
        assert_eq!(route.len(), fixes.len());
        for (k, &i) in fixes.iter().enumerate().step_by(97) {
            let (ns, v) = &route[k];
            assert!((*ns as f64 / 1e9 - (t[i] - t[0])).abs() < 1e-6);
            // The CSV keeps 7 decimals of a degree (1 cm); the MCAP file every digit.
            assert!((v["latitude"].as_f64().unwrap() - lat[i]).abs() <= 5.1e-8);
            assert!((v["longitude"].as_f64().unwrap() - lon[i]).abs() <= 5.1e-8);
        }
    }
    // The cycle and the simulation: one message per row of cycle.csv and sim_steps.csv.
    let (cn, cc) = columns(&r.dir.join("cycle.csv"));
    let speed = &cc[cn.iter().position(|c| c == "speed_kmh").unwrap()];
    assert_eq!(by_topic["/cycle/speed"].len(), speed.len());
    let (sn, sc) = columns(&r.dir.join("sim_steps.csv"));
    let s = |n: &str| &sc[sn.iter().position(|c| c == n).expect(n)];
    let battery = &by_topic["/sim/battery"];
    assert_eq!(battery.len(), s("time_s").len());
    for name in ["/sim/speed", "/sim/motor", "/sim/energy"] {
        assert_eq!(by_topic[name].len(), battery.len(), "{name}");
    }
    for i in (0..battery.len()).step_by(101) {
        let v = &battery[i].1;
        for f in ["current_a", "soc_pct", "terminal_voltage_v"] {
            let (got, want) = (v[f].as_f64().unwrap(), s(f)[i]);
            assert!(
                (got - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{f} at row {i}"
            );
        }
        let torque = by_topic["/sim/motor"][i].1["torque_nm"].as_f64().unwrap();
        assert!((torque - s("torque_nm")[i]).abs() <= 1e-6 * torque.abs().max(1.0));
    }
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let ix = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "drivecycle.run")
        .expect("the run's metadata");
    let md = mcap::read::metadata(&bytes, ix).unwrap();
    let run_json = json(&r.dir, "run.json");
    assert_eq!(
        md.metadata["vehicle"],
        run_json["vehicle"].as_str().unwrap()
    );
}
