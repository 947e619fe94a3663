//! The job as a library: stages called on their own, the run folder read back as the very
//! types that wrote it, the report's sections, and the crate layering.

use std::path::{Path, PathBuf};

use drivecycle_pipeline::folder::{self, OutFile};
use drivecycle_pipeline::results::RunInfo;
use drivecycle_pipeline::{files, stages, Job, Quiet, RunOptions};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The bundled UDDS as a plain `time_s,speed_kmh` trace: the EPA schedule, 1369 s long.
fn udds() -> PathBuf {
    repo().join("cycles/udds.csv")
}

fn quick_job() -> Job {
    let options = RunOptions {
        candidates: 200,
        ..RunOptions::default()
    };
    Job::new(&[udds()], None, options).expect("job")
}

fn run_quick() -> (drivecycle_pipeline::Done, Vec<OutFile>) {
    let mut sunk = Vec::new();
    let done = drivecycle_pipeline::run(&quick_job(), &mut Quiet, &mut |f| {
        sunk.push(f.clone());
        Ok(())
    })
    .expect("run");
    (done, sunk)
}

fn write(dir: &Path, files: &[OutFile]) {
    for f in files {
        let p = dir.join(&f.path);
        std::fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
        std::fs::write(&p, &f.bytes).expect("write");
    }
}

#[test]
fn the_stages_run_on_their_own() {
    let job = quick_job();
    let ingested = stages::ingest(&job.inputs, &job.clean).expect("ingest");
    // A time–speed CSV is taken as it is: one trace, one member, UDDS's 1369 s.
    assert_eq!(ingested.members.len(), 1);
    assert_eq!(ingested.members[0].duration_s(), 1369.0);
    assert!(ingested.summary.inputs[0].traces[0].report.is_none());
    let population = stages::population(&ingested, false).expect("population");
    assert!(population.set_aside.is_empty(), "UDDS is road driving");
    let built = stages::build(&population, &job.build_options()).expect("build");
    assert_eq!(
        built.cycle.time_s.first(),
        Some(&0.0),
        "a cycle starts at 0 s"
    );
    let stats = stages::assess(&built.result);
    let avg = stats
        .rows
        .iter()
        .find(|r| r.name == "avg_speed")
        .expect("average speed row");
    assert_eq!(avg.label, "average speed (km/h)");
    // UDDS: 11.99 km in 1369 s is 31.5 km/h on average (EPA's published 31.5 km/h).
    assert!((avg.population - 31.5).abs() < 0.1, "{}", avg.population);

    let cycles = stages::with_reference_cycles(&built.cycle).expect("cycles");
    let analysis = stages::analyze(&job.vehicle, &cycles);
    assert_eq!(
        analysis
            .cycles
            .iter()
            .map(|a| a.cycle.as_str())
            .collect::<Vec<_>>(),
        ["built cycle", "hwfet", "wltc2"]
    );
    let sim = stages::simulate(&job.vehicle, &built.cycle, &mut |_| {}).expect("simulate");
    // The vehicle file's regeneration share is 0.5: the 50 % run is the main run.
    let half = sim
        .regen
        .iter()
        .find(|r| r.regen_share == 0.5)
        .expect("50 % run");
    assert_eq!(half.summary, sim.main.summary);
    // The quasi-static demand per gear is T = F·r/G at every sample; its largest value is
    // the analysis' maximum torque in that gear (the study's Tables 7–9).
    let demand = sim.gear_series.numbered::<u8>("demand_torque_nm_gear_");
    assert_eq!(demand.len(), job.vehicle.gearbox.ratios.len());
    for (g, col) in demand {
        let max = col.iter().copied().fold(f64::MIN, f64::max);
        let table = analysis.cycles[0].gears[usize::from(g) - 1].max_torque_nm;
        assert!((max - table).abs() < 1e-9, "gear {g}: {max} vs {table}");
    }
    let sweeps = stages::sweep(&job.vehicle, &cycles).expect("sweep");
    // The study's ranges: 8 masses and 11 rolling coefficients, on three cycles each.
    let rows: Vec<usize> = sweeps.sweeps.iter().map(|s| s.rows.len()).collect();
    assert_eq!(rows, [8 * 3, 11 * 3]);
}

#[test]
fn the_run_folder_reads_back_as_the_types_that_wrote_it() {
    let (done, sunk) = run_quick();
    // The sink got every file of `to_files`, ingest's first and run.json last.
    let all = folder::to_files(&done.results).expect("files");
    let mut names: Vec<&str> = sunk.iter().map(|f| f.path.as_str()).collect();
    assert_eq!(names.pop(), Some(files::RUN_JSON));
    assert_eq!(names.first().copied(), Some("traces/01-udds_csv.csv"));
    assert_eq!(names.get(1).copied(), Some(files::INGEST_JSON));
    assert_eq!(sunk.len(), all.len());
    // run.json lists every file the folder will hold.
    for f in &all {
        assert!(done.results.info.files.contains(&f.path), "{}", f.path);
    }

    let tmp = tempfile::tempdir().expect("temp dir");
    write(tmp.path(), &all);
    let back = folder::read(tmp.path()).expect("read back");
    // Written again, the results read back give the same bytes: nothing is lost or reordered.
    let again = folder::to_files(&back).expect("files again");
    assert_eq!(again.len(), all.len());
    for (a, b) in all.iter().zip(&again) {
        assert_eq!(a.path, b.path);
        assert!(a.bytes == b.bytes, "{} differs once read back", a.path);
    }
    // JSON results are the very values (floats round-trip); the CSVs keep their decimals.
    assert_eq!(back.summary, done.results.summary);
    assert_eq!(back.analysis, done.results.analysis);
    assert_eq!(back.sweeps, done.results.sweeps);
    assert_eq!(back.regen, done.results.regen);
    assert_eq!(back.steps.len(), done.results.steps.len());
    // The whole result set goes through serde as one value, too.
    let json = serde_json::to_string(&back.build).expect("to json");
    assert_eq!(
        serde_json::from_str::<drivecycle_pipeline::results::BuildSummary>(&json)
            .expect("from json"),
        back.build
    );
}

#[test]
fn a_damaged_file_is_named_with_its_line() {
    let (done, _) = run_quick();
    let tmp = tempfile::tempdir().expect("temp dir");
    write(tmp.path(), &folder::to_files(&done.results).expect("files"));
    let p = tmp.path().join(files::SIM_REGEN_CSV);
    let text = std::fs::read_to_string(&p).expect("read");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<&str> = lines[3].split(',').collect();
    cells[1] = "x";
    lines[3] = cells.join(",");
    std::fs::write(&p, lines.join("\n")).expect("damage");
    let e = format!("{:#}", folder::read(tmp.path()).expect_err("damaged"));
    assert!(
        e.contains("sim_regen.csv") && e.contains("line 4") && e.contains("soc_pct_regen_0"),
        "{e}"
    );
    // An empty folder holds no results.
    let empty = tempfile::tempdir().expect("temp dir");
    let e = format!("{:#}", folder::read(empty.path()).expect_err("empty"));
    assert!(e.contains("holds no drivecycle results"), "{e}");
}

#[test]
fn the_manifest_lists_every_file_but_run_json_with_its_sha256() {
    let files = [
        OutFile {
            path: "traces/01-a.csv".into(),
            bytes: b"abc".to_vec(),
        },
        OutFile {
            path: files::RUN_JSON.into(),
            bytes: b"{}".to_vec(),
        },
        OutFile {
            path: "cycle.csv".into(),
            bytes: Vec::new(),
        },
    ];
    let m = folder::manifest(&files);
    let paths: Vec<&str> = m.iter().map(|e| e.path.as_str()).collect();
    // Folder-walk order: `cycle.csv` before the folder `traces`.
    assert_eq!(paths, ["cycle.csv", "traces/01-a.csv"]);
    // `printf abc | sha256sum` and `sha256sum /dev/null`.
    assert_eq!(
        m[1].sha256,
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    assert_eq!(
        m[0].sha256,
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
    assert_eq!((m[0].size_bytes, m[1].size_bytes), (0, 3));
}

#[test]
fn the_report_has_every_section_from_the_typed_results() {
    let (done, _) = run_quick();
    let tmp = tempfile::tempdir().expect("temp dir");
    write(tmp.path(), &folder::to_files(&done.results).expect("files"));
    let back = folder::read(tmp.path()).expect("read back");
    let mut drawn = Vec::new();
    let c = drivecycle_pipeline::report::compose(&back, &mut |s| drawn.push(s.to_string()));
    let ids: Vec<&str> = c.doc.sections.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "summary",
            "vehicle",
            "data",
            "representative",
            "ingest",
            "population",
            "cycle",
            "safd",
            "validation",
            "analysis",
            "simulation",
            "regeneration",
            "cycles",
            "sweeps",
            "files"
        ]
    );
    // A time–speed trace has no positions, so no route: the 24 other charts of docs/report.md
    // (the SAFD heat maps and `convergence` among them), and four per cycle set beside the
    // built one (HWFET, WLTC class 2).
    let stems: Vec<&str> = c.charts.iter().map(|(s, _)| s.as_str()).collect();
    assert!(!stems.contains(&"route"));
    assert!(stems.contains(&"safd"));
    assert!(stems.contains(&"convergence"));
    assert_eq!(stems.len(), 24 + 2 * 4, "{stems:?}");
    let rendered =
        drivecycle_pipeline::report::render(&back, false, &mut drivecycle_pipeline::Quiet)
            .expect("render");
    assert_eq!(
        rendered.files.last().map(|f| f.path.as_str()),
        Some(files::REPORT_HTML)
    );
    assert_eq!(
        rendered.files.len(),
        24 + 2 * 4 + 2,
        "SVG only, then run.mcap and the page"
    );
    assert_eq!(
        rendered.files.iter().rev().nth(1).map(|f| f.path.as_str()),
        Some(files::RUN_MCAP)
    );
}

/// `report::finish` (the end of `drivecycle run` and of Python's `run`): the report's files,
/// then run.json whose manifest lists the data files and the report's.
#[test]
fn finish_gives_the_report_then_run_json_with_the_whole_manifest() {
    let (done, sunk) = run_quick();
    let tmp = tempfile::tempdir().expect("temp dir");
    write(tmp.path(), &sunk);
    let f = drivecycle_pipeline::report::finish(
        tmp.path(),
        &done.results.info,
        &sunk,
        false,
        &mut Quiet,
    )
    .expect("finish");
    // As counted in the report test: 24 + 2 × 4 charts (SVG only), run.mcap, the page; run.json.
    assert_eq!(f.charts.len(), 32);
    assert_eq!(f.files.len(), 32 + 2 + 1);
    let last = f.files.last().expect("files");
    assert_eq!(last.path, files::RUN_JSON);
    // run.json is pretty JSON of `info`, with a final newline.
    let written: serde_json::Value = serde_json::from_slice(&last.bytes).expect("run.json");
    assert_eq!(written, serde_json::to_value(&f.info).expect("info"));
    assert_eq!(last.bytes.last(), Some(&b'\n'));
    // Every file but run.json, once: the data files the sink got, then the 34 rendered.
    let manifest = f.info.manifest.as_ref().expect("manifest");
    assert_eq!(manifest.len(), sunk.len() - 1 + 34);
    assert!(manifest.iter().all(|e| e.path != files::RUN_JSON));
    assert!(manifest.iter().any(|e| e.path == files::REPORT_HTML));
    // The rest of run.json is the run's own.
    assert_eq!(
        RunInfo {
            manifest: None,
            ..f.info.clone()
        },
        RunInfo {
            manifest: None,
            ..done.results.info.clone()
        }
    );
}

/// Every crate of the workspace uses only crates of lower layers (docs/architecture.md).
#[test]
fn the_crates_depend_only_downwards() {
    let layer = |c: &str| match c {
        "ulog" | "trace" | "report" | "output" => 0,
        "cycle" => 1,
        "ingest" | "sim" => 2,
        "pipeline" => 3,
        "cli" => 4,
        other => panic!("crate {other} has no layer in docs/architecture.md"),
    };
    let crates = repo().join("crates");
    let mut seen = 0;
    for e in std::fs::read_dir(&crates).expect("crates") {
        let dir = e.expect("entry").path();
        let Some(name) = dir.file_name().and_then(|n| n.to_str()).map(str::to_string) else {
            continue;
        };
        let Ok(text) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let manifest: toml::Table = text.parse().expect("Cargo.toml");
        let deps = manifest
            .get("dependencies")
            .and_then(|d| d.as_table())
            .cloned()
            .unwrap_or_default();
        for dep in deps.keys().filter_map(|k| k.strip_prefix("drivecycle-")) {
            assert!(
                layer(dep) < layer(&name),
                "crates/{name} (layer {}) uses drivecycle-{dep} (layer {})",
                layer(&name),
                layer(dep)
            );
        }
        seen += 1;
    }
    assert!(seen >= 8, "only {seen} crates found");
}
