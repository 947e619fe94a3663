//! End-to-end streaming ingest of one GPS file through the library, as `drivecycle ingest`
//! does it: `stream_path` (reader → one `Cleaner` per track → a `TraceWriter` per track), the
//! trace CSV written to a discarding sink. Prints MB/s of wall time and of CPU time and the
//! peak resident memory.
//!
//! ```text
//! scripts/make_big_csv.sh /tmp/drivecycle-big.csv       # 20 M fixes, about 1 GB
//! cargo run --release -p drivecycle-ingest --example stream_bench -- /tmp/drivecycle-big.csv
//! ```

use std::path::Path;
use std::time::Instant;

use drivecycle_ingest::{stream_path, CleanOptions, ReadOptions, TracePoint, TraceSink};
use drivecycle_trace::{Columns, TraceWriter};

/// A trace CSV written to nowhere, counting its samples.
struct Discard {
    w: TraceWriter<std::io::Sink>,
    samples: u64,
}

impl TraceSink for Discard {
    fn point(&mut self, p: TracePoint) {
        self.samples += 1;
        if let Err(e) = self.w.write(&p) {
            eprintln!("writing a sample: {e}");
        }
    }
}

/// A line of /proc/self/status, kB.
fn status_kb(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// User + system CPU seconds of this process (getrusage through /proc/self/stat's ticks).
fn cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = s.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 of stat (utime, stime), counted from after the command name.
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if files.is_empty() {
        eprintln!("usage: stream_bench FILE… (see scripts/make_big_csv.sh)");
        return Ok(());
    }
    for path in files {
        let bytes = std::fs::metadata(&path)?.len() as f64;
        let (t0, c0) = (Instant::now(), cpu_s().unwrap_or(0.0));
        let out = stream_path(
            Path::new(&path),
            &ReadOptions::default(),
            &CleanOptions::default(),
            &mut || {
                Ok(Discard {
                    w: TraceWriter::new(std::io::sink(), Columns::ALL).map_err(|source| {
                        drivecycle_ingest::IngestError::Io {
                            path: path.clone().into(),
                            source,
                        }
                    })?,
                    samples: 0,
                })
            },
        );
        let wall = t0.elapsed().as_secs_f64();
        let cpu = cpu_s().unwrap_or(0.0) - c0;
        let tracks = out.tracks?;
        let mut samples = 0;
        let mut km = 0.0;
        for t in tracks {
            let t = t?;
            samples += t.sink.samples;
            km += t.report.distance_m / 1000.0;
        }
        println!(
            "{path}: {:.1} MB in {wall:.2} s wall, {cpu:.2} s CPU: {:.0} MB/s wall, {:.0} MB/s CPU; \
             {samples} samples, {km:.2} km; peak RSS {} MB",
            bytes / 1e6,
            bytes / 1e6 / wall,
            bytes / 1e6 / cpu,
            status_kb("VmHWM:").unwrap_or(0) / 1024,
        );
    }
    Ok(())
}
