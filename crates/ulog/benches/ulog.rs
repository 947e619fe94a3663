//! ULog read speed, this crate beside yule_log 0.4, on the files in `ULOG_BENCH_FILES`
//! (colon-separated; default: the largest shared log). `scripts/bench-ingest.sh` runs it next
//! to pyulog. Each figure is the best of several runs over a memory-mapped file already in the
//! page cache (best-of, because the machine is shared): wall time, and the process's CPU time
//! (every thread's, kernel time included: page faults on fresh memory count), which a loaded
//! machine inflates far less.

use std::time::{Duration, Instant};

use drivecycle_ulog::{BaseType, ReadOptions, TopicFilter, Ulog};

const GPS_TOPICS: [&str; 3] = [
    "vehicle_gps_position",
    "sensor_gps",
    "vehicle_global_position",
];

/// CPU time of this process, all threads.
fn process_cpu() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// The best wall time and the best CPU time of several runs.
fn best<T>(mut f: impl FnMut() -> T) -> (Duration, Duration) {
    let (mut wall, mut cpu) = (Duration::MAX, Duration::MAX);
    let start = Instant::now();
    let mut runs = 0;
    while runs < 3 || (start.elapsed() < Duration::from_secs(2) && runs < 200) {
        let (t, c) = (Instant::now(), process_cpu());
        std::hint::black_box(f());
        wall = wall.min(t.elapsed());
        cpu = cpu.min(process_cpu().saturating_sub(c));
        runs += 1;
    }
    (wall, cpu)
}

/// Decodes every field of every sample into typed columns, as pyulog's `ULog` does into NumPy
/// arrays of the fields' types: the like-for-like comparison with pyulog. On `threads`
/// threads, or as many as [`Ulog::columns`] takes.
fn every_field(u: &Ulog, threads: Option<usize>) -> usize {
    let cols = threads.map_or_else(|| u.columns(), |n| u.columns_on(n));
    std::hint::black_box(&cols);
    cols.iter().map(Vec::len).sum()
}

/// The same, each field as `f64` (`decode_f64`); the sum keeps the work from being optimised out.
fn every_field_f64(u: &Ulog) -> f64 {
    let mut acc = 0.0;
    let mut col = Vec::new();
    for d in &u.datasets {
        for f in d.fields() {
            col.clear();
            d.decode_f64(f, &mut col);
            acc += col.iter().sum::<f64>();
        }
    }
    acc
}

/// The same, one value at a time through [`Value`](drivecycle_ulog::Value) (the row API).
fn every_field_by_row(u: &Ulog) -> f64 {
    let mut acc = 0.0;
    for d in &u.datasets {
        for row in d.rows() {
            for f in d.fields() {
                if f.ty != BaseType::Char {
                    if let Some(v) = d.layout.value(f, row) {
                        acc += v.as_f64();
                    }
                }
            }
        }
    }
    acc
}

fn yule_full(data: &[u8]) -> usize {
    let parser = yule_log::builder::ULogParserBuilder::new(data)
        .include_timestamp(true)
        .build()
        .expect("yule_log opens the file");
    parser.take_while(|m| m.is_ok()).count()
}

fn yule_gps(data: &[u8]) -> usize {
    let parser = yule_log::builder::ULogParserBuilder::new(data)
        .include_timestamp(true)
        .set_subscription_allow_list(GPS_TOPICS)
        .build()
        .expect("yule_log opens the file");
    parser
        .take_while(|m| m.is_ok())
        .filter(|m| matches!(m, Ok(yule_log::model::msg::UlogMessage::LoggedData(_))))
        .count()
}

fn main() {
    let files = std::env::var("ULOG_BENCH_FILES").unwrap_or_else(|_| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/ulog/pyulog_sample.ulg"
        )
        .into()
    });
    // Rows start with `|` so a script can pick them out (yule_log prints to stdout too).
    println!(
        "| {:<34} {:>8} {:>14} {:>9} {:>9} {:>9}",
        "file: what", "MB", "reader", "ms", "MB/s", "CPU ms"
    );
    for path in files.split(':').filter(|p| !p.is_empty()) {
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) => {
                println!("skipped {path}: {e}");
                continue;
            }
        };
        // SAFETY: the benchmark maps a file nobody modifies while it runs; a change under the
        // map could only give wrong numbers, and the library itself never maps (it forbids
        // unsafe code and reads slices).
        let map = unsafe { memmap2::Mmap::map(&file) }.expect("mmap");
        let data: &[u8] = &map;
        if std::env::var("ULOG_BENCH_RECOVERY").is_ok() {
            // Samples read from a damaged file, against yule_log (pyulog: the script).
            let ours: usize = Ulog::parse(data, path)
                .map(|u| u.datasets.iter().map(|d| d.len()).sum())
                .unwrap_or(0);
            let yule = yule_log::builder::ULogParserBuilder::new(data)
                .build()
                .map(|p| {
                    p.take_while(|m| m.is_ok())
                        .filter(|m| {
                            matches!(m, Ok(yule_log::model::msg::UlogMessage::LoggedData(_)))
                        })
                        .count()
                })
                .unwrap_or(0);
            let base = std::path::Path::new(path)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            println!("| recovery {base}: drivecycle {ours} samples, yule_log 0.4 {yule} samples");
            continue;
        }
        let mb = data.len() as f64 / 1e6;
        let name = std::path::Path::new(path)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if std::env::var("ULOG_BENCH_ONLY_FULL").is_ok() {
            // A damaged file: how fast the reader gets through it (resynchronisation).
            // With ULOG_BENCH_EVERY_FIELD, the every-field decode alone (for profiling, and for
            // the script's run under another allocator setting).
            let every = std::env::var("ULOG_BENCH_EVERY_FIELD").is_ok();
            let d = if every {
                best(|| Ulog::parse(data, path).map(|u| every_field(&u, None)))
            } else {
                best(|| Ulog::parse(data, path).map(|u| u.datasets.len()))
            };
            let s = d.0.as_secs_f64();
            println!(
                "| {:<34} {:>8.1} {:>14} {:>9.2} {:>9.0} {:>9.2}",
                format!(
                    "{name}: full decode{}",
                    if every { " + every field" } else { "" }
                ),
                mb,
                "drivecycle",
                s * 1e3,
                mb / s,
                d.1.as_secs_f64() * 1e3
            );
            continue;
        }
        let gps = ReadOptions {
            topics: TopicFilter::only(GPS_TOPICS),
        };
        let gps_samples = |u: Ulog<'_>| u.datasets.iter().map(|d| d.len()).sum::<usize>();
        let rows: [(&str, &str, (Duration, Duration)); 9] = [
            (
                "full decode",
                "drivecycle",
                best(|| Ulog::parse(data, path).map(|u| u.datasets.len())),
            ),
            (
                "full decode + every field",
                "drivecycle",
                best(|| Ulog::parse(data, path).map(|u| every_field(&u, None))),
            ),
            (
                "full decode + every field, 1 thread",
                "drivecycle",
                best(|| Ulog::parse(data, path).map(|u| every_field(&u, Some(1)))),
            ),
            (
                "full decode + every field as f64",
                "drivecycle",
                best(|| Ulog::parse(data, path).map(|u| every_field_f64(&u))),
            ),
            (
                "full decode + every field, by row",
                "drivecycle",
                best(|| Ulog::parse(data, path).map(|u| every_field_by_row(&u))),
            ),
            ("full decode", "yule_log 0.4", best(|| yule_full(data))),
            (
                "GPS only (mmap)",
                "drivecycle",
                best(|| Ulog::parse_with(data, path, &gps).map(gps_samples)),
            ),
            (
                "GPS only (read, 256 KiB)",
                "drivecycle",
                best(|| {
                    std::fs::File::open(path)
                        .ok()
                        .map(|f| Ulog::read(f, path, &gps).map(gps_samples))
                }),
            ),
            ("GPS only", "yule_log 0.4", best(|| yule_gps(data))),
        ];
        for (what, reader, (d, cpu)) in rows {
            let s = d.as_secs_f64();
            println!(
                "| {:<34} {:>8.1} {:>14} {:>9.2} {:>9.0} {:>9.2}",
                format!("{name}: {what}"),
                mb,
                reader,
                s * 1e3,
                mb / s,
                cpu.as_secs_f64() * 1e3
            );
        }
    }
}
