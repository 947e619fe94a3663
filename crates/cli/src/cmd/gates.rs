//! What the cycle commands say about the traces they read and the cycle they build: each trace
//! file's segments, filled share and the fixes its ingest dropped; traces set aside as not road
//! driving; the quality gates' warnings.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use drivecycle_cycle::screen::{screen, Screen, ScreenOptions};
use drivecycle_cycle::{Cycle, Warning};
use serde::Serialize;

/// What a trace file carries about its own quality (a CSV written by `drivecycle ingest`, and
/// the `.report.json` written beside it).
#[derive(Debug, Clone, Default, Serialize)]
pub struct InputSummary {
    /// The file as named.
    pub input: String,
    /// Samples read.
    pub samples: usize,
    /// Segments (from the `segment` column).
    pub segments: Option<usize>,
    /// Share of samples filled across gaps rather than measured, 0–1 (the `filled` column).
    pub filled_share: Option<f64>,
    /// The ingest report beside the file, when there is one.
    pub report: Option<String>,
    /// Fixes the logger recorded.
    pub fixes_read: Option<u64>,
    /// Fixes dropped by the cleaner, by reason (only reasons that dropped any).
    pub fixes_dropped: BTreeMap<String, u64>,
    /// Gaps the cleaner split the trace at.
    pub gaps_split: Option<u64>,
    /// Samples whose speed the cleaner capped, where the report counts them.
    pub speeds_capped: Option<u64>,
}

impl InputSummary {
    /// One line for people.
    pub fn line(&self) -> String {
        let mut parts = vec![format!("{} samples", self.samples)];
        if let Some(s) = self.segments {
            parts.push(format!("{s} segment(s)"));
        }
        if let Some(f) = self.filled_share {
            parts.push(format!("{:.1} % filled", f * 100.0));
        }
        if let Some(r) = self.fixes_read {
            let dropped: u64 = self.fixes_dropped.values().sum();
            let why: Vec<String> = self
                .fixes_dropped
                .iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect();
            parts.push(if why.is_empty() {
                format!("{r} fixes, none dropped")
            } else {
                format!("{r} fixes, {dropped} dropped ({})", why.join(", "))
            });
        }
        if let Some(n) = self.gaps_split {
            parts.push(format!("{n} gap(s) split"));
        }
        if let Some(n) = self.speeds_capped {
            parts.push(format!("{n} speed(s) capped"));
        }
        format!("trace {}: {}", self.input, parts.join(", "))
    }
}

/// The report `drivecycle ingest` writes beside `trace.csv`: `trace.report.json`.
fn report_beside(path: &Path) -> Option<PathBuf> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    let p = path.with_file_name(format!("{stem}.report.json"));
    p.is_file().then_some(p)
}

/// The summary of a trace CSV that carries `segment` or `filled` columns, or an ingest report;
/// `None` for bundled names and plain cycle CSVs (nothing to say).
pub fn summarize(input: &str) -> Option<InputSummary> {
    let path = Path::new(input);
    if !path.is_file() {
        return None;
    }
    let mut s = InputSummary {
        input: input.to_string(),
        ..InputSummary::default()
    };
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .ok()?;
    let headers = r.headers().ok()?.clone();
    let seg_col = headers.iter().position(|h| h == "segment");
    let fill_col = headers.iter().position(|h| h == "filled");
    let mut segs = std::collections::BTreeSet::new();
    let mut filled = 0usize;
    for rec in r.records().flatten() {
        s.samples += 1;
        if let Some(v) = seg_col.and_then(|c| rec.get(c)) {
            segs.insert(v.to_string());
        }
        if let Some(v) = fill_col.and_then(|c| rec.get(c)) {
            filled += usize::from(matches!(v, "1" | "true"));
        }
    }
    if seg_col.is_some() {
        s.segments = Some(segs.len());
    }
    if fill_col.is_some() && s.samples > 0 {
        s.filled_share = Some(filled as f64 / s.samples as f64);
    }
    if let Some(rp) = report_beside(path) {
        if let Some(v) = std::fs::read(&rp)
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        {
            s.report = Some(rp.display().to_string());
            s.fixes_read = v["fixes_read"].as_u64();
            if let Some(d) = v["dropped"].as_object() {
                for (k, n) in d {
                    if let Some(n) = n.as_u64().filter(|&n| n > 0) {
                        s.fixes_dropped.insert(k.clone(), n);
                    }
                }
            }
            s.gaps_split = v["gaps"]["split"]["count"].as_u64();
            s.speeds_capped = v["speeds_capped"]
                .as_u64()
                .or_else(|| v["capped_samples"].as_u64());
        }
    }
    (seg_col.is_some() || fill_col.is_some() || s.report.is_some()).then_some(s)
}

/// Summaries of the inputs that carry any, each also printed on stderr.
pub fn report_inputs(inputs: &[String]) -> Vec<InputSummary> {
    let out: Vec<InputSummary> = inputs.iter().filter_map(|i| summarize(i)).collect();
    for s in &out {
        crate::term::note(&format!("{}", s.line()));
    }
    out
}

/// Splits `population` into road driving and the rest (unless `keep`), printing a note on stderr
/// for each trace set aside. Errors when nothing would be left.
pub fn screen_population(
    population: Vec<Cycle>,
    keep: bool,
) -> anyhow::Result<(Vec<Cycle>, Vec<Screen>)> {
    let o = ScreenOptions::default();
    let mut kept = Vec::with_capacity(population.len());
    let mut set_aside = Vec::new();
    let n = population.len();
    for c in population {
        let s = screen(&c, &o);
        if keep || s.is_driving() {
            kept.push(c);
        } else {
            crate::term::note(&format!("note: set aside {}: {}", s.name, s.reason));
            set_aside.push(s);
        }
    }
    if kept.is_empty() {
        anyhow::bail!(
            "none of the {n} trace(s) is road driving (each set aside above); pass \
             --keep-non-driving to build from them anyway"
        );
    }
    if !set_aside.is_empty() {
        crate::term::note(&format!(
            "note: {} of {n} trace(s) set aside as not road driving (--keep-non-driving keeps them)",
            set_aside.len()
        ));
    }
    Ok((kept, set_aside))
}

/// Prints the warnings on stderr.
pub fn print_warnings(warnings: &[Warning]) {
    for w in warnings {
        crate::term::note(&format!("warning: {}", w.message));
    }
}
