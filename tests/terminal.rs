//! What a terminal user expects of the command line: completions, a man page, `--json`
//! everywhere, `--quiet`, documented exit codes, tables within 80 columns.

use std::path::Path;
use std::process::Command;

use crate::util::{bin, ok, root, run, shared};

fn json(args: &[&str]) -> serde_json::Value {
    let out = ok(args);
    serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("drivecycle {args:?}: not JSON ({e}):\n{out}"))
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn bash_completions_parse_and_name_the_commands() {
    let script = ok(&["completions", "bash"]);
    for cmd in ["ingest", "run", "ulog", "completions", "man", "--quiet"] {
        assert!(script.contains(cmd), "no `{cmd}` in the bash completions");
    }
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("drivecycle.bash");
    std::fs::write(&f, &script).unwrap();
    match Command::new("bash").arg("-n").arg(&f).output() {
        Ok(o) => assert!(
            o.status.success(),
            "bash -n refuses the completions: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => eprintln!("skipped: bash -n: no bash ({e})"),
    }
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        assert!(!ok(&["completions", shell]).is_empty());
    }
}

#[test]
fn the_man_page_renders_with_every_command_and_the_exit_codes() {
    let page = ok(&["man"]);
    // roff: the title line names the page and section 1.
    assert!(
        page.contains(".TH drivecycle 1"),
        "{}",
        &page[..page.len().min(300)]
    );
    assert!(page.contains(".SH \"EXIT STATUS\""));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("drivecycle.1");
    std::fs::write(&f, &page).unwrap();
    let rendered = Command::new("man")
        .arg("-l")
        .arg(&f)
        .env("MANPAGER", "cat")
        .env("MANWIDTH", "80")
        .output();
    match rendered {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            for w in ["NAME", "SYNOPSIS", "EXIT STATUS", "ingest", "--quiet"] {
                assert!(text.contains(w), "man -l output lacks `{w}`:\n{text}");
            }
            // The codes as README.md lists them.
            for code in ["0", "1", "2", "3", "128+N"] {
                let tagged = |l: &str| l.split_whitespace().next() == Some(code);
                assert!(text.lines().any(tagged), "no exit code {code}:\n{text}");
            }
        }
        _ => eprintln!("skipped: `man -l` is not available; the roff headers were checked"),
    }
}

#[test]
fn exit_codes_are_the_documented_ones() {
    // README.md, "Exit codes": 0 ok, 1 failed, 2 usage, 3 partial batch.
    assert_eq!(run(&["cycles"]).status.code(), Some(0));
    assert_eq!(run(&["--help"]).status.code(), Some(0));
    assert_eq!(run(&["cycles", "--no-such-flag"]).status.code(), Some(2));
    assert_eq!(run(&["no-such-command"]).status.code(), Some(2));
    assert_eq!(run(&["sim", "--gear"]).status.code(), Some(2));
    assert_eq!(
        run(&["stats", "/nonexistent/cycle.csv"]).status.code(),
        Some(1)
    );
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    std::fs::create_dir(&logs).unwrap();
    std::fs::copy(
        root().join("data/kathmandu-demo.ulg"),
        logs.join("demo.ulg"),
    )
    .unwrap();
    std::fs::write(logs.join("empty.nmea"), "").unwrap();
    let out = dir.path().join("out");
    let o = run(&["ingest", &s(&logs), "-o", &s(&out)]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("demo.csv").is_file(), "the good file is written");
    // Nothing written at all is a failure, not a partial one.
    std::fs::remove_file(logs.join("demo.ulg")).unwrap();
    let o = run(&["ingest", &s(&logs), "-o", &s(&dir.path().join("out2"))]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn quiet_prints_nothing_on_stderr_and_verbose_prints_the_stages() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = run(&[
        "-q",
        "run",
        "--candidates",
        "300",
        "--no-png",
        "-o",
        &s(&out),
    ]);
    assert!(o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stderr),
        "",
        "--quiet run wrote on stderr"
    );
    assert!(out.join("report.html").is_file());
    // Without -q the same run notes the traces; with -v it also records each stage.
    let o = run(&["run", "--candidates", "300", "--no-png", "-o", &s(&out)]);
    let normal = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !normal.is_empty() && !normal.contains("ingest: "),
        "{normal}"
    );
    let o = run(&[
        "--verbose",
        "run",
        "--candidates",
        "300",
        "--no-png",
        "-o",
        &s(&out),
    ]);
    let verbose = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        verbose.contains("ingest: 10 file(s)") && verbose.contains("cycle: "),
        "{verbose}"
    );
    // A trace on stdout puts its summary on stderr, except with --quiet.
    let demo = s(&root().join("data/kathmandu-demo.ulg"));
    let o = run(&["ingest", &demo, "-o", "-", "--quiet"]);
    assert!(o.status.success() && !o.stdout.is_empty());
    assert_eq!(String::from_utf8_lossy(&o.stderr), "");
    assert!(!run(&["ingest", &demo, "-o", "-"]).stderr.is_empty());
}

#[test]
fn run_and_report_json_carry_what_they_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let r = json(&[
        "-q",
        "run",
        "--candidates",
        "300",
        "--no-png",
        "-o",
        &s(&out),
        "--json",
    ]);
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(r["files"], info["files"].as_array().unwrap().len());
    assert_eq!(r["cycle"]["candidates"], 300);
    // The demo is the fleet's ten files, one drive each, all road driving (data/README.md).
    assert_eq!(r["population"]["traces"], 10);
    let sim: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sim_summary.json")).unwrap()).unwrap();
    assert_eq!(r["simulation"]["wh_per_km"], sim["wh_per_km"]);
    // cycle.csv: one sample a second from 0 s, so its duration is its rows less one.
    let rows = std::fs::read_to_string(out.join("cycle.csv"))
        .unwrap()
        .lines()
        .count()
        - 2;
    assert_eq!(r["cycle"]["duration_s"].as_f64(), Some(rows as f64));
    let charts = std::fs::read_dir(out.join("charts")).unwrap().count();
    assert_eq!(r["charts"].as_u64(), Some(charts as u64));

    let rep = json(&["report", &s(&out), "--no-png", "--json"]);
    assert_eq!(rep["charts"].as_u64(), Some(charts as u64));
    assert_eq!(rep["report"], s(&out.join("report.html")));
    assert!(rep["files"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "report.html"));
}

#[test]
fn ulog_json_matches_pyulog() {
    let Some(shared) = shared() else { return };
    let log = s(&shared.join("data/ulog/pyulog_sample.ulg"));
    let want: serde_json::Value = serde_json::from_slice(
        &std::fs::read(shared.join("data/ref/pyulog_sample/summary.json")).unwrap(),
    )
    .unwrap();
    let info = json(&["ulog", "info", &log, "--json"]);
    assert_eq!(
        info["start_timestamp_us"],
        want["header_start_timestamp_us"]
    );
    assert_eq!(info["last_timestamp_us"], want["last_timestamp_us"]);
    assert_eq!(info["info"], want["info"]);
    assert_eq!(
        info["dropouts"].as_array().unwrap().len() as u64,
        want["n_dropouts"].as_u64().unwrap()
    );
    let ms: u64 = info["dropouts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["duration_ms"].as_u64().unwrap())
        .sum();
    assert_eq!(ms, want["dropout_total_ms"].as_u64().unwrap());
    for t in want["topics"].as_array().unwrap() {
        let got = info["topics"]
            .as_array()
            .unwrap()
            .iter()
            .find(|g| g["name"] == t["name"] && g["multi_id"] == t["multi_id"])
            .unwrap_or_else(|| panic!("no topic {}", t["name"]));
        assert_eq!(got["samples"], t["n_samples"], "{}", t["name"]);
    }
    let params = json(&["ulog", "params", &log, "--json"]);
    let p = params["parameters"].as_array().unwrap();
    assert_eq!(
        p.len() as u64,
        want["n_initial_parameters"].as_u64().unwrap()
    );
    let changes: usize = p
        .iter()
        .map(|x| x["changes"].as_array().unwrap().len())
        .sum();
    assert_eq!(
        changes as u64,
        want["n_changed_parameters"].as_u64().unwrap()
    );
    // ulog_params.csv (pyulog's own output): ATT_BIAS_MAX,0.05000000074505806.
    let bias = p.iter().find(|x| x["name"] == "ATT_BIAS_MAX").unwrap();
    assert_eq!(bias["value"].as_f64(), Some(0.05000000074505806));
    let msgs = json(&["ulog", "messages", &log, "--json"]);
    let m = msgs["messages"].as_array().unwrap();
    assert_eq!(m.len() as u64, want["n_logged_messages"].as_u64().unwrap());
    // ulog_messages.txt: "0:02:38.215 ERROR: [sensors] no barometer found on /dev/baro0 (2)".
    assert_eq!(m[0]["level"], "ERROR");
    assert_eq!(m[0]["timestamp_us"].as_u64().unwrap() / 1000, 158_215);
    assert_eq!(
        m[0]["text"],
        "[sensors] no barometer found on /dev/baro0 (2)"
    );

    let dir = tempfile::tempdir().unwrap();
    let csv = json(&["ulog", "csv", &log, "-o", &s(dir.path()), "--json"]);
    assert_eq!(
        csv["files"].as_array().unwrap().len(),
        want["topics"].as_array().unwrap().len()
    );
    let table = dir.path().join("t.csv");
    let t = json(&[
        "ulog",
        "table",
        &log,
        "-m",
        "sensor_combined",
        "--rate",
        "10",
        "-o",
        &s(&table),
        "--json",
    ]);
    let rows = std::fs::read_to_string(&table).unwrap().lines().count() - 1;
    assert_eq!(t["rows"].as_u64(), Some(rows as u64));
    let mcap = dir.path().join("x.mcap");
    let m = json(&["ulog", "mcap", &log, "-o", &s(&mcap), "--json"]);
    assert_eq!(
        m["log_messages"].as_u64(),
        want["n_logged_messages"].as_u64()
    );
}

#[test]
fn the_ingest_table_fits_80_columns() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    // Long file names, several formats, failures with long messages.
    let o = bin()
        .args([
            "ingest",
            &s(&shared.join("data/gps")),
            "-o",
            &s(&dir.path().join("out")),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("traces written"), "{text}");
    for line in text.lines() {
        assert!(
            line.chars().count() <= 80,
            "{} columns: {line}",
            line.chars().count()
        );
    }
    // Each trace's figures sit under the header's columns.
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with("input ") && header.ends_with("capped"),
        "{header}"
    );
}

#[test]
fn the_sweep_tables_fit_80_columns() {
    // The longest parameter name: each table still fits.
    let o = bin()
        .args([
            "sweep",
            "--param",
            "rolling_coeff",
            "--from",
            "0.01",
            "--to",
            "0.015",
            "--steps",
            "2",
            "--cycle",
            "kathmandu",
            "--cycle",
            "udds",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    for line in text.lines() {
        assert!(
            line.chars().count() <= 80,
            "{} columns: {line}",
            line.chars().count()
        );
    }
    // Both tables, each with a row per value and cycle (2 × 2), under a header with units.
    let forward = text.lines().position(|l| l == "Forward model:").unwrap();
    let qs = text
        .lines()
        .position(|l| l.starts_with("Quasi-static demand"))
        .unwrap();
    assert_eq!(qs - forward, 1 + 1 + 4, "{text}");
    assert_eq!(text.lines().count() - qs, 1 + 1 + 4, "{text}");
    assert!(
        text.contains("soc_end_pct") && text.contains("torque_nm"),
        "{text}"
    );
}

#[test]
fn the_tables_and_summaries_fit_80_columns() {
    // Each trace's name heads its rows, each cycle's source goes under its row, and long
    // label–value lines continue under their value: wrapped by design.
    for args in [
        &["microtrips", "kathmandu", "udds"][..],
        &["cycles"][..],
        &["sim", "udds"][..],
        &["size-battery", "--range-km", "120", "--cycle", "hwfet"][..],
        &["stats", "kathmandu", "udds", "hwfet"][..],
    ] {
        let o = bin().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        for line in text.lines() {
            assert!(
                line.chars().count() <= 80,
                "{args:?}: {} columns: {line}",
                line.chars().count()
            );
        }
    }
    // microtrips: both traces head their rows (the study's 6 micro-trips and UDDS's 16).
    let o = bin()
        .args(["microtrips", "kathmandu", "udds"])
        .output()
        .unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let k = lines.iter().position(|l| *l == "kathmandu").unwrap();
    let u = lines.iter().position(|l| *l == "udds").unwrap();
    assert_eq!(u - k, 2 + 6, "{text}");
}

#[test]
fn a_reader_that_leaves_early_is_not_an_error() {
    // `drivecycle … | head -1`: the pipe closes before the output is written. Both the JSON
    // and the text outputs end quietly with exit code 0 (README, "Exit codes").
    use std::process::Stdio;
    for args in [
        &["cycles", "--json"][..],
        &["cycles"],
        &["stats", "udds", "--json"],
    ] {
        let mut child = bin()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Closed before the program can have written a byte.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "drivecycle {args:?}: {err}");
        assert!(err.is_empty(), "drivecycle {args:?}: {err}");
    }
}
