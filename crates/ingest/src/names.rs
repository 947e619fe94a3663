//! File names for the traces of a batch: a track's label made safe for a file name, the name of
//! one track among several of a file, the report beside a trace.

use std::path::{Path, PathBuf};

/// `out/trace.csv` + `vehicle 2205` → `out/trace.vehicle-2205.csv`.
pub fn with_part(p: &Path, part: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}.{}.{}", slug(part), e.to_string_lossy()),
        None => format!("{stem}.{}", slug(part)),
    };
    p.with_file_name(name)
}

/// `trace.csv` → `trace.report.json`.
pub fn report_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}.report.json"))
}

/// A file-name-safe form of a track label: `/gps/fix` → `gps-fix`, `vehicle 2205` → `vehicle-2205`.
pub fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '_' {
            out.push(c);
        } else if !out.is_empty() && !out.ends_with('-') {
            out.push('-');
        }
    }
    let out = out.trim_end_matches('-').to_string();
    if out.is_empty() {
        "track".into()
    } else {
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_become_file_names() {
        assert_eq!(slug("/gps/fix"), "gps-fix");
        assert_eq!(slug("vehicle 2205"), "vehicle-2205");
        assert_eq!(slug("--"), "track");
        assert_eq!(
            with_part(Path::new("out/trace.csv"), "vehicle 2205"),
            Path::new("out/trace.vehicle-2205.csv")
        );
        assert_eq!(
            with_part(Path::new("out/t"), "seg1"),
            Path::new("out/t.seg1")
        );
        assert_eq!(
            report_path(Path::new("out/trace.csv")),
            Path::new("out/trace.report.json")
        );
    }
}
