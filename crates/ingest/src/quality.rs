//! What a trace file says about its own quality: the segments and filled share of a trace CSV
//! written by [`crate::Trace::write_csv`], and the fixes its ingest dropped, from the
//! `.report.json` written beside it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_and_its_report_are_summarized() {
        let dir = std::env::temp_dir().join(format!("dc-quality-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("t.csv");
        // 4 samples in segments 0 and 1, one of them filled: 2 segments, 1/4 = 0.25 filled.
        std::fs::write(
            &csv,
            "time_s,speed_kmh,segment,filled\n0,0,0,0\n1,5,0,1\n10,5,1,0\n11,0,1,0\n",
        )
        .unwrap();
        std::fs::write(
            dir.join("t.report.json"),
            r#"{"fixes_read": 9, "dropped": {"hdop": 0, "jump": 3}, "gaps": {"split": {"count": 1}}, "speeds_capped": 2}"#,
        )
        .unwrap();
        let s = summarize(csv.to_str().unwrap()).unwrap();
        assert_eq!(
            (s.samples, s.segments, s.filled_share),
            (4, Some(2), Some(0.25))
        );
        assert_eq!(s.fixes_read, Some(9));
        // Only the reasons that dropped any.
        assert_eq!(
            s.fixes_dropped.into_iter().collect::<Vec<_>>(),
            [("jump".to_string(), 3)]
        );
        assert_eq!((s.gaps_split, s.speeds_capped), (Some(1), Some(2)));
        // A plain cycle CSV has nothing to say.
        std::fs::write(dir.join("c.csv"), "time_s,speed_kmh\n0,0\n1,1\n").unwrap();
        assert!(summarize(dir.join("c.csv").to_str().unwrap()).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
