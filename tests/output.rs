//! Output files (docs/outputs.md): devices, FIFOs and links are written through, never renamed
//! over; `-` is stdout; plain files are replaced whole with the umask's mode; an output that is
//! an input is refused; a run folder is replaced whole or not at all, under a lock, and the
//! user's own files in it survive.

use std::collections::BTreeMap;
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::util::{bin, ok, root, run};

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `drivecycle cycles --export udds` on stdout: what every file below must hold.
fn udds_csv() -> Vec<u8> {
    ok(&["cycles", "--export", "udds"]).into_bytes()
}

/// The binary under `sh -c 'umask MASK; exec …'`.
fn with_umask(mask: &str, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!("umask {mask}; exec \"$@\""))
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_drivecycle"))
        .args(args)
        .output()
        .expect("sh runs")
}

/// Names in `dir` (not recursive) that a write or a run left behind.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp") || n.contains(".staging-") || n.ends_with(".old"))
        .collect()
}

/// Relative path → bytes of every file under `dir`.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).expect("list") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).expect("inside").display().to_string();
                out.insert(rel, std::fs::read(&p).expect("read"));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A quick run of the bundled demo into `dir`.
fn quick_run(dir: &Path, seed: &str) -> Output {
    run(&[
        "run",
        "-o",
        &s(dir),
        "--candidates",
        "300",
        "--seed",
        seed,
        "--no-png",
    ])
}

#[test]
fn a_device_node_stays_a_device() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let null = tmp.path().join("null");
    let made = Command::new("mknod")
        .arg(&null)
        .args(["c", "1", "3"])
        .status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: mknod failed (not root, or no device nodes allowed here)");
        return;
    }
    let n = s(&null);
    let demo = s(&root().join("data/kathmandu-demo.ulg"));
    for args in [
        vec!["cycles", "--export", "udds", "-o", &n],
        // A device has no extension: still the one output file, and no report beside it.
        vec!["ingest", &demo, "-o", &n],
        vec!["sim", "udds", "--out", &n, "--summary", &n],
        vec!["sim", "udds", "--out", &n, "--summary", &n],
        vec![
            "sweep", "--param", "gear", "--from", "2", "--to", "3", "--steps", "2", "--cycle",
            "udds", "--out", &n,
        ],
    ] {
        ok(&args);
        let m = std::fs::symlink_metadata(&null).expect("still there");
        assert!(
            m.file_type().is_char_device(),
            "{args:?} replaced the device"
        );
        assert_eq!(
            m.rdev(),
            std::fs::metadata("/dev/null").expect("/dev/null").rdev()
        );
    }
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    // The system's own /dev/null too.
    ok(&["cycles", "--export", "udds", "-o", "/dev/null"]);
    assert!(std::fs::metadata("/dev/null")
        .expect("/dev/null")
        .file_type()
        .is_char_device());
}

#[test]
fn dash_and_dev_stdout_write_to_stdout() {
    let want = udds_csv();
    assert_eq!(
        ok(&["cycles", "--export", "udds", "-o", "-"]).into_bytes(),
        want
    );
    assert_eq!(
        ok(&["cycles", "--export", "udds", "-o", "/dev/stdout"]).into_bytes(),
        want
    );
    assert!(std::fs::symlink_metadata("/dev/stdout")
        .expect("/dev/stdout")
        .file_type()
        .is_symlink());
    // The cycle on stdout, the table on stderr.
    let o = run(&["sim", "udds", "--summary", "-"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert!(v["wh_per_km"].is_number(), "{v}");
    assert!(stderr(&o).contains("battery energy"), "{}", stderr(&o));
}

#[test]
fn a_fifo_is_written_through() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let fifo = tmp.path().join("pipe");
    if !Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        eprintln!("skipped: mkfifo failed");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).expect("read the FIFO"))
    };
    ok(&["cycles", "--export", "udds", "-o", &s(&fifo)]);
    // Checked before joining: a FIFO renamed over would leave the reader waiting for ever.
    assert!(std::fs::symlink_metadata(&fifo)
        .expect("still there")
        .file_type()
        .is_fifo());
    let got = reader.join().expect("reader");
    assert_eq!(got, udds_csv());
    assert!(leftovers(tmp.path()).is_empty());
}

#[test]
fn a_symlink_stays_a_link_and_its_file_keeps_its_mode() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let real = tmp.path().join("real.csv");
    std::fs::write(&real, "old").expect("write");
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o640)).expect("chmod");
    let link = tmp.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).expect("symlink");
    ok(&["cycles", "--export", "udds", "-o", &s(&link)]);
    assert!(std::fs::symlink_metadata(&link)
        .expect("link")
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&real).expect("real"), udds_csv());
    let mode = std::fs::metadata(&real).expect("real").permissions().mode() & 0o777;
    assert_eq!(mode, 0o640, "mode {mode:o}");
    assert!(leftovers(tmp.path()).is_empty());
}

#[test]
fn new_files_get_the_umask_mode_and_replaced_files_keep_theirs() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let a = tmp.path().join("a.csv");
    // 0666 & !022 = 0644; 0666 & !077 = 0600; 0666 & !002 = 0664.
    for (mask, want) in [("022", 0o644), ("077", 0o600), ("002", 0o664)] {
        let _ = std::fs::remove_file(&a);
        let o = with_umask(mask, &["cycles", "--export", "udds", "-o", &s(&a)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mode = std::fs::metadata(&a).expect("a").permissions().mode() & 0o777;
        assert_eq!(mode, want, "umask {mask}: mode {mode:o}");
    }
    std::fs::set_permissions(&a, std::fs::Permissions::from_mode(0o600)).expect("chmod");
    let o = with_umask("022", &["cycles", "--export", "udds", "-o", &s(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::metadata(&a).expect("a").permissions().mode() & 0o777,
        0o600
    );
    // A run's folder and files, under umask 022.
    let out = tmp.path().join("out");
    let o = with_umask(
        "022",
        &["run", "-o", &s(&out), "--candidates", "200", "--no-png"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["report.html", "run.json", "cycle.csv", "charts/cycle.svg"] {
        let mode = std::fs::metadata(out.join(f))
            .expect(f)
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(mode, 0o644, "{f}: {mode:o}");
    }
    let mode = std::fs::metadata(&out).expect("out").permissions().mode() & 0o777;
    assert_eq!(mode, 0o755, "out: {mode:o}");
}

#[test]
fn a_read_only_folder_gives_an_error_and_leaves_nothing() {
    let tmp = tempfile::tempdir().expect("temp dir");
    std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o755)).expect("chmod");
    let ro = tmp.path().join("ro");
    std::fs::create_dir(&ro).expect("mkdir");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).expect("chmod");
    // Root writes anywhere: the binary runs as `nobody` (uid 65534) so the mode counts.
    let o = Command::new(env!("CARGO_BIN_EXE_drivecycle"))
        .args(["cycles", "--export", "udds", "-o", &s(&ro.join("x.csv"))])
        .uid(65534)
        .gid(65534)
        .output();
    let o = match o {
        Ok(o) => o,
        Err(e) => {
            eprintln!("skipped: cannot run the binary as uid 65534: {e}");
            return;
        }
    };
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains(&s(&ro)) && err.contains("Permission denied"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&ro).expect("list").count(), 0);
}

#[test]
fn an_output_that_is_an_input_is_refused_before_reading() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let log = tmp.path().join("drive.ulg");
    std::fs::copy(root().join("data/kathmandu-demo.ulg"), &log).expect("copy");
    let before = std::fs::read(&log).expect("read");
    let hard = tmp.path().join("hard.ulg");
    std::fs::hard_link(&log, &hard).expect("hard link");
    let soft = tmp.path().join("soft.csv");
    std::os::unix::fs::symlink(&log, &soft).expect("symlink");
    for out in [&log, &hard, &soft] {
        let o = run(&["ingest", &s(&log), "-o", &s(out)]);
        assert!(!o.status.success(), "ingest -o {}", out.display());
        let err = stderr(&o);
        assert!(
            err.contains("refusing to write") && err.contains("is the input"),
            "{err}"
        );
        // Refused before reading: no table on stdout.
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert_eq!(std::fs::read(&log).expect("read"), before);
    }
    // The report named as the input too.
    let o = run(&[
        "ingest",
        &s(&log),
        "-o",
        &s(&tmp.path().join("t.csv")),
        "--report",
        &s(&hard),
    ]);
    assert!(!o.status.success());
    assert!(!tmp.path().join("t.csv").exists());
    // A cycle CSV given to sim and build as input and output.
    let cyc = tmp.path().join("c.csv");
    std::fs::write(&cyc, udds_csv()).expect("write");
    let c = &s(&cyc);
    for args in [
        vec!["sim", c, "--out", c],
        vec!["sim", c, "--summary", c],
        vec!["build", c, "-o", c],
        vec!["cycles", "--export", c, "-o", c],
    ] {
        let o = run(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains("is the input"), "{}", stderr(&o));
        assert_eq!(std::fs::read(&cyc).expect("read"), udds_csv());
    }
    assert!(leftovers(tmp.path()).is_empty());
}

#[test]
fn ingest_writes_trace_and_report_both_or_neither() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let log = root().join("data/kathmandu-demo.ulg");
    // A report whose folder is a plain file cannot be written.
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "x").expect("write");
    let trace = tmp.path().join("trace.csv");
    let o = run(&[
        "ingest",
        &s(&log),
        "-o",
        &s(&trace),
        "--report",
        &s(&blocker.join("r.json")),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("r.json") || String::from_utf8_lossy(&o.stdout).contains("r.json"));
    assert!(!trace.exists(), "the trace was written without its report");
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
}

#[test]
fn ingest_folder_mode_goes_on_after_a_write_error() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let logs = tmp.path().join("logs");
    std::fs::create_dir(&logs).expect("mkdir");
    for n in ["a.ulg", "b.ulg"] {
        std::fs::copy(root().join("data/kathmandu-demo.ulg"), logs.join(n)).expect("copy");
    }
    let out = tmp.path().join("traces");
    // a's trace cannot be written: a folder holds its name.
    std::fs::create_dir_all(out.join("a.csv")).expect("mkdir");
    let o = run(&["ingest", &s(&logs), "-o", &s(&out)]);
    assert!(!o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("NOT WRITTEN") && stdout.contains("a.ulg"),
        "{stdout}"
    );
    assert!(
        stdout.contains("2 files: 2 ok, 0 failed; 1 traces written"),
        "{stdout}"
    );
    assert!(
        stderr(&o).contains("could not be written"),
        "{}",
        stderr(&o)
    );
    assert!(out.join("b.csv").is_file() && out.join("b.report.json").is_file());
    assert!(
        !out.join("a.report.json").exists(),
        "a's report without its trace"
    );
    assert!(leftovers(&out).is_empty());
}

#[test]
fn run_checks_every_input_before_writing_anything() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let bad_vehicle = tmp.path().join("truck.toml");
    std::fs::write(&bad_vehicle, "[mass]\ncurb_kgs = 1\n").expect("write");
    let out = tmp.path().join("out");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--vehicle".into(), s(&bad_vehicle)], "truck.toml"),
        // The library's checks, named by the flag (the settings named by their field keep it).
        (
            vec!["--step".into(), "0".into()],
            "--step must be a positive number of seconds, not 0",
        ),
        (
            vec!["--candidates".into(), "0".into()],
            "--candidates must be at least 1",
        ),
        (
            vec!["--duration=-5".into()],
            "--duration must be a positive number of seconds, not -5",
        ),
        (
            vec!["--energy-weight=-1".into()],
            "--energy-weight must be a finite number ≥ 0, not -1",
        ),
        (
            vec!["--holdout-pct".into(), "100".into()],
            "--holdout-pct must be between 0 and 100 %, not 100",
        ),
        (vec![s(&tmp.path().join("missing.ulg"))], "missing.ulg"),
    ];
    for (extra, named) in cases {
        let mut args = vec!["run".to_string(), "-o".into(), s(&out)];
        args.extend(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(named), "{args:?}: {}", stderr(&o));
        // Nothing at all: no folder, no lock, no staging.
        let names: Vec<_> = std::fs::read_dir(tmp.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("truck.toml")],
            "{args:?}"
        );
    }
}

#[test]
fn the_users_files_in_a_run_folder_survive() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("out");
    let o = quick_run(&out, "1");
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(out.join("charts/mine.svg"), "<svg>mine</svg>").expect("write");
    std::fs::write(out.join("traces/mine.csv"), "time_s,speed_kmh\n").expect("write");
    std::fs::write(out.join("notes.txt"), "mine").expect("write");
    let first = std::fs::read(out.join("build.json")).expect("build.json");
    let o = quick_run(&out, "2");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(
        std::fs::read(out.join("build.json")).expect("build.json"),
        first
    );
    assert_eq!(
        std::fs::read_to_string(out.join("charts/mine.svg")).expect("kept"),
        "<svg>mine</svg>"
    );
    assert!(out.join("traces/mine.csv").is_file());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).expect("kept"),
        "mine"
    );
    // The user's files are not the run's: the manifest does not list them.
    let manifest = std::fs::read_to_string(out.join("run.json")).expect("run.json");
    assert!(!manifest.contains("mine"), "{manifest}");
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    ok(&["report", &s(&out)]);

    // A folder that holds no run and a file of the user's named like one the run writes.
    let theirs = tmp.path().join("theirs");
    std::fs::create_dir(&theirs).expect("mkdir");
    std::fs::write(theirs.join("report.html"), "my page").expect("write");
    let o = quick_run(&theirs, "1");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("report.html"), "{}", stderr(&o));
    assert_eq!(snapshot(&theirs).len(), 1);
    assert_eq!(
        std::fs::read_to_string(theirs.join("report.html")).expect("kept"),
        "my page"
    );
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
}

#[test]
fn report_refuses_files_that_do_not_match_the_manifest() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("out");
    let o = quick_run(&out, "1");
    assert!(o.status.success(), "{}", stderr(&o));
    ok(&["report", &s(&out)]);
    // Still valid JSON, but not what the run wrote.
    let stats = out.join("stats.json");
    let mut bytes = std::fs::read(&stats).expect("stats");
    bytes.extend_from_slice(b"\n");
    std::fs::write(&stats, &bytes).expect("write");
    let html = std::fs::read(out.join("report.html")).expect("html");
    let o = run(&["report", &s(&out)]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("stats.json") && err.contains("does not match"),
        "{err}"
    );
    assert_eq!(std::fs::read(out.join("report.html")).expect("html"), html);
    bytes.pop();
    std::fs::write(&stats, &bytes).expect("restore");
    ok(&["report", &s(&out)]);
    // A listed file gone.
    std::fs::remove_file(out.join("sim_steps.csv")).expect("rm");
    let o = run(&["report", &s(&out)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("sim_steps.csv"), "{}", stderr(&o));
}

/// Waits until `p` exists, for at most `limit`.
fn wait_for(p: &Path, limit: Duration) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if p.exists() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn a_run_killed_part_way_or_locked_out_leaves_the_previous_run() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("out");
    let o = quick_run(&out, "1");
    assert!(o.status.success(), "{}", stderr(&o));
    let before = snapshot(&out);

    // A long run into the same folder: millions of candidates keep it in the search.
    let mut child = bin()
        .args([
            "run",
            "-o",
            &s(&out),
            "--candidates",
            "50000000",
            "--no-png",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let staging: PathBuf = tmp.path().join(format!(".out.staging-{}", child.id()));
    // The traces are written into staging before the search starts.
    assert!(
        wait_for(&staging.join("ingest.json"), Duration::from_secs(60)),
        "no staging folder appeared"
    );

    // A second run meanwhile gets the lock message and changes nothing.
    let o = quick_run(&out, "3");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("in use by another drivecycle"),
        "{}",
        stderr(&o)
    );

    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let status = child.wait().expect("wait");
    assert_eq!(status.signal(), Some(15), "{status:?}");
    assert_eq!(snapshot(&out), before, "the previous run changed");
    assert!(!staging.exists(), "staging left behind");
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    ok(&["report", &s(&out)]);
    // The lock went with the killed run.
    let o = quick_run(&out, "2");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn several_tracks_cannot_all_go_to_stdout() {
    let Some(shared) = crate::util::shared() else {
        return;
    };
    // One CSV, one trace per bus.
    let avl = shared.join("data/gps/capmetrics_bus_avl_2015-12-30.csv");
    let tmp = tempfile::tempdir().expect("temp dir");
    let o = bin()
        .args(["ingest", &s(&avl), "-o", "-"])
        .current_dir(tmp.path())
        .output()
        .expect("runs");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("cannot all go to stdout"),
        "{}",
        stderr(&o)
    );
    assert!(o.stdout.is_empty());
    // No file named after `-`.
    assert_eq!(std::fs::read_dir(tmp.path()).expect("list").count(), 0);
}
