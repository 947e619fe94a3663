//! The batch ingest job of `drivecycle ingest`: every input read and cleaned (in parallel), each
//! trace named and encoded, the per-file report rows and the summary composed. It writes no
//! file: the caller's [`Outputs`] spools the traces that stream, puts each trace's files in
//! place by its own rules, and says which of its errors end the job.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context;
use drivecycle_ingest::names::{report_path, slug, with_part};
use drivecycle_ingest::{
    apply_privacy, expand_inputs, ingest_path, stream_path, CleanOptions, CleanReport, FileOutcome,
    IngestError, PrivacyOptions, PrivacyReport, ReadOptions, StreamOutcome, Trace, TraceSink,
};
#[cfg(feature = "output")]
pub use files::{Files, Spooled};
use rayon::prelude::*;
use serde::Serialize;

/// The folder of the partitioned trace table, under the output folder.
pub const TRACES_DIR: &str = "traces";
#[cfg(feature = "output")]
mod files;

/// The reports table, in the output folder.
pub const REPORTS_FILE: &str = "reports.parquet";

/// The form of the trace files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TraceFormat {
    /// `time_s,speed_kmh,segment,lat_deg,lon_deg,altitude_m,grade_pct,fix_type,filled` (the
    /// trace schema; reads as one drive cycle per segment).
    Csv,
    /// Parquet with the CSV's columns and units. Into a folder: one table partitioned by
    /// source, `OUT/traces/source=NAME/part-0.parquet`, and `OUT/reports.parquet`.
    Parquet,
    /// MCAP with a foxglove.LocationFix channel and speed channels (opens in Foxglove).
    Mcap,
}

impl TraceFormat {
    /// `choice`, else the form the output's name asks for: Parquet for a `.parquet` name, CSV
    /// otherwise (an MCAP trace is only ever asked for by name of its format).
    pub fn for_output(choice: Option<TraceFormat>, output: &Path) -> TraceFormat {
        match choice {
            Some(f) => f,
            None if drivecycle_trace::is_parquet_path(output) => TraceFormat::Parquet,
            None => TraceFormat::Csv,
        }
    }

    /// The extension of the trace files.
    pub fn ext(self) -> &'static str {
        match self {
            TraceFormat::Csv => "csv",
            TraceFormat::Parquet => "parquet",
            TraceFormat::Mcap => "mcap",
        }
    }
}

/// What an ingest job reads, how it cleans, and where its traces go.
#[derive(Debug, Clone)]
pub struct IngestOptions {
    /// Input files or folders, as given.
    pub inputs: Vec<PathBuf>,
    /// A file for one input, else a folder.
    pub output: PathBuf,
    /// The report file of a single trace (`None`: beside it).
    pub report: Option<PathBuf>,
    pub format: TraceFormat,
    pub read: ReadOptions,
    pub clean: CleanOptions,
    pub privacy: Option<PrivacyOptions>,
    /// Also write each segment as a trace of its own.
    pub split_segments: bool,
}

/// The caller's side of an ingest job: its rules for output paths, and where files go.
pub trait Outputs {
    /// A trace written sample by sample while its input is read.
    type Spool: TraceSink + Send;
    /// True when `path` names stdout.
    fn is_stdout(&self, path: &Path) -> bool;
    /// True when `path` is written into as it is (stdout, a device, a FIFO): it has no folder
    /// to put a report beside.
    fn is_stream(&self, path: &Path) -> bool;
    /// A new spool for a trace that will go to `near` or beside it.
    fn spool(&self, near: &Path) -> Self::Spool;
    /// Puts one trace's files in place, all of them or none.
    fn put(&mut self, files: TraceFiles<Self::Spool>) -> anyhow::Result<()>;
    /// True when an error of [`Outputs::put`] ends the job rather than only its trace (a
    /// closed stdout).
    fn stops(&self, e: &anyhow::Error) -> bool;
}

/// A file's bytes and where they go.
#[derive(Debug, Clone)]
pub struct FileBytes {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
}

/// The samples of a trace on its way out.
pub enum TraceBody<S> {
    /// Encoded in memory.
    Bytes(Vec<u8>),
    /// Already written to the caller's spool.
    Spooled(S),
}

/// One trace's files: the trace, its report and its segments.
pub struct TraceFiles<S> {
    pub path: PathBuf,
    pub body: TraceBody<S>,
    pub report: Option<FileBytes>,
    pub segments: Vec<FileBytes>,
}

/// An ingest job, checked: its files, and where the traces go.
#[derive(Debug, Clone)]
pub struct IngestJob {
    pub options: IngestOptions,
    /// The input files (folders expanded).
    pub files: Vec<PathBuf>,
    /// One named input file and an output that looks like a file: write exactly there.
    pub file_mode: bool,
    /// Into a folder, Parquet is one partitioned table and one reports table.
    pub table: bool,
    /// The outputs named before anything is read (in file mode, the trace and its report),
    /// for the caller to refuse any that is an input.
    pub known_outputs: Vec<PathBuf>,
}

/// One written trace, for the summary.
#[derive(Debug, Clone, Serialize)]
pub struct Written {
    pub input: String,
    pub part: String,
    pub output: String,
    pub report: String,
    pub samples: usize,
    pub segments: usize,
    pub duration_s: f64,
    pub distance_km: f64,
    pub max_speed_kmh: f64,
    pub filled_share: f64,
    pub fixes_read: usize,
    pub fixes_dropped: usize,
    /// What `--privacy` removed, s and m (the other figures are of the trace written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub privacy_removed_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub privacy_removed_m: Option<f64>,
    /// Gaps the cleaner split the trace at.
    pub gaps_split: usize,
    /// Resampled samples whose speed the cleaner capped (the report's `capped_gaps` says which
    /// bound held them).
    pub speeds_capped: usize,
}

/// An input, or a track of one, and why it gave no trace.
#[derive(Debug, Clone, Serialize)]
pub struct Failed {
    pub input: String,
    pub error: String,
}

/// What the job did, file by file.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub files: usize,
    pub files_ok: usize,
    pub files_failed: usize,
    pub written: Vec<Written>,
    /// Whole files that gave no trace.
    pub failed: Vec<Failed>,
    /// Tracks inside otherwise good files that could not be cleaned (a bus with one ping, …).
    pub skipped_tracks: Vec<Failed>,
    /// Traces that were cleaned but could not be written (neither the trace nor its report is).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub write_failed: Vec<Failed>,
}

impl Summary {
    /// What failed, in a line that points at the summary's list; `None` when nothing did.
    pub fn failure(&self) -> Option<String> {
        if self.files_failed > 0 {
            Some(format!(
                "{} of {} files gave no trace (listed above)",
                self.files_failed, self.files
            ))
        } else if !self.write_failed.is_empty() {
            Some(format!(
                "{} trace(s) could not be written (listed above)",
                self.write_failed.len()
            ))
        } else {
            None
        }
    }
}

/// What [`IngestJob::write`] gives: the summary, and the reports table when the traces are one
/// (for the caller to write after the traces).
#[derive(Debug, Clone)]
pub struct IngestDone {
    pub summary: Summary,
    pub reports: Option<FileBytes>,
}

/// Every input read and cleaned, not yet written ([`IngestJob::read`]).
pub struct Read<S> {
    outcomes: Vec<Outcome<S>>,
}

impl IngestJob {
    /// Expands the inputs and decides where the traces go: one named file, or a folder (of CSV
    /// or MCAP files, or one partitioned Parquet table); refuses flags that do not apply.
    pub fn new(options: IngestOptions, outputs: &impl Outputs) -> anyhow::Result<IngestJob> {
        let files = expand_inputs(&options.inputs)?;
        if files.is_empty() {
            anyhow::bail!("no GPS files in {}", display_list(&options.inputs));
        }
        let out = &options.output;
        let file_mode = options.inputs.len() == 1
            && !options.inputs[0].is_dir()
            && !out.is_dir()
            && (out.extension().is_some() || outputs.is_stdout(out) || outputs.is_stream(out));
        let table = !file_mode && options.format == TraceFormat::Parquet;
        if table && options.split_segments {
            anyhow::bail!("--split-segments does not apply to a Parquet folder: each trace's segments are its rows with the same `segment`, one table for all");
        }
        if !file_mode && options.report.is_some() {
            anyhow::bail!("--report names one report file; with several inputs or an output folder each trace gets `<name>.report.json`");
        }
        let known_outputs = if file_mode {
            std::iter::once(out.clone())
                .chain(
                    options
                        .report
                        .clone()
                        .or_else(|| report_beside(outputs, out)),
                )
                .collect()
        } else {
            Vec::new()
        };
        Ok(IngestJob {
            options,
            files,
            file_mode,
            table,
            known_outputs,
        })
    }

    /// Reads and cleans every file, in parallel, adding to `done` as each file is read. A CSV
    /// trace streams from the input to the caller's spool, one track per cleaner, in memory
    /// bounded whatever the input's size; MCAP and Parquet output, split segments and privacy
    /// need the whole trace.
    pub fn read<O: Outputs + Sync>(&self, outputs: &O, done: &AtomicUsize) -> Read<O::Spool> {
        let o = &self.options;
        let stream = o.format == TraceFormat::Csv && !o.split_segments && o.privacy.is_none();
        let mut outcomes: Vec<Outcome<O::Spool>> = if stream {
            let near = if self.file_mode {
                o.output.clone()
            } else {
                o.output.join("trace.csv")
            };
            self.files
                .par_iter()
                .map(|p| {
                    let mut open = || Ok(outputs.spool(&near));
                    let r = Outcome::streamed(stream_path(p, &o.read, &o.clean, &mut open));
                    done.fetch_add(1, Ordering::Relaxed);
                    r
                })
                .collect()
        } else {
            self.files
                .par_iter()
                .map(|p| {
                    let r = Outcome::whole(ingest_path(p, &o.read, &o.clean));
                    done.fetch_add(1, Ordering::Relaxed);
                    r
                })
                .collect()
        };
        if let Some(p) = &o.privacy {
            for out in &mut outcomes {
                for t in out.tracks.iter_mut().flatten() {
                    if let Ok(c) = t {
                        if let Err(e) = c.scrub(p) {
                            *t = Err(e);
                        }
                    }
                }
            }
        }
        Read { outcomes }
    }

    /// Names and encodes every trace read and hands its files to `outputs`, one after another;
    /// a trace that cannot be written does not stop the others. Gives the summary and, for a
    /// Parquet folder, the reports table.
    pub fn write<O: Outputs>(
        &self,
        read: Read<O::Spool>,
        outputs: &mut O,
    ) -> anyhow::Result<IngestDone> {
        let mut summary = Summary {
            files: read.outcomes.len(),
            files_ok: 0,
            files_failed: 0,
            written: Vec::new(),
            failed: Vec::new(),
            skipped_tracks: Vec::new(),
            write_failed: Vec::new(),
        };
        let mut names = Names::default();
        let mut rows: Vec<ReportRow> = Vec::new();
        for o in read.outcomes {
            let input = o.path.display().to_string();
            let reason = failure_reason(&o);
            let mut ok = Vec::new();
            for t in o.tracks.into_iter().flatten() {
                match t {
                    Ok(t) => ok.push(t),
                    Err(e) => {
                        rows.push(ReportRow::failed(&input, "", "track_failed", &e));
                        summary.skipped_tracks.push(Failed {
                            input: input.clone(),
                            error: e.to_string(),
                        })
                    }
                }
            }
            if ok.is_empty() {
                rows.push(ReportRow::failed(&input, "", "failed", &reason));
                summary.files_failed += 1;
                summary.failed.push(Failed {
                    input,
                    error: reason,
                });
                continue;
            }
            let single = ok.len() == 1;
            if !single && self.file_mode && outputs.is_stdout(&self.options.output) {
                summary.write_failed.push(Failed {
                    input: input.clone(),
                    error: format!(
                        "{} traces (one per track) cannot all go to stdout; name an output folder",
                        ok.len()
                    ),
                });
                continue;
            }
            for c in ok {
                let (out, rep) = self.paths(&o.path, &c.part, single, &mut names, outputs);
                let written = self.written(&c, &input, single, &out, rep.as_deref());
                let source = out
                    .parent()
                    .and_then(|p| p.file_name())
                    .and_then(|n| n.to_str())
                    .and_then(|n| n.strip_prefix("source="))
                    .map(str::to_string);
                let mut row =
                    ReportRow::ok(&input, source.filter(|_| self.table), &c.part, &c.report);
                row.privacy_removed_s = written.privacy_removed_s;
                row.privacy_removed_m = written.privacy_removed_m;
                let part = c.part.clone();
                // One trace that cannot be written does not stop the others.
                if let Err(e) = self
                    .files_of(c, out, rep)
                    .and_then(|files| outputs.put(files))
                {
                    if outputs.stops(&e) {
                        return Err(e);
                    }
                    rows.push(ReportRow::failed(&input, &part, "not_written", &e));
                    summary.write_failed.push(Failed {
                        input: input.clone(),
                        error: format!("{e:#}"),
                    });
                    continue;
                }
                rows.push(row);
                summary.written.push(written);
            }
            summary.files_ok += 1;
        }
        let reports = if self.table {
            Some(FileBytes {
                path: self.options.output.join(REPORTS_FILE),
                bytes: crate::parquet::records_bytes(&rows)?,
            })
        } else {
            None
        };
        Ok(IngestDone { summary, reports })
    }

    /// Where a track of `input` goes, and its report: exactly the output (or the output with
    /// the track's label) in file mode, else a name in the output folder from the input's.
    fn paths(
        &self,
        input: &Path,
        part: &str,
        single: bool,
        names: &mut Names,
        outputs: &impl Outputs,
    ) -> (PathBuf, Option<PathBuf>) {
        let o = &self.options;
        if self.file_mode {
            let out = if single {
                o.output.clone()
            } else {
                with_part(&o.output, part)
            };
            let rep = match (&o.report, single) {
                (Some(r), true) => Some(r.clone()),
                (Some(r), false) => Some(with_part(r, part)),
                (None, _) => report_beside(outputs, &out),
            };
            return (out, rep);
        }
        let name = names.trace(input, part, single);
        if self.table {
            let source = names.source(&name);
            let out = o
                .output
                .join(TRACES_DIR)
                .join(format!("source={source}"))
                .join("part-0.parquet");
            (out, None)
        } else {
            let out = o.output.join(format!("{name}.{}", o.format.ext()));
            let rep = o.output.join(format!("{name}.report.json"));
            (out, Some(rep))
        }
    }

    /// The summary's line of a trace about to be written to `out` (and `rep`).
    fn written<S>(
        &self,
        c: &Track<S>,
        input: &str,
        single: bool,
        out: &Path,
        rep: Option<&Path>,
    ) -> Written {
        let f = match (&c.privacy, &c.body) {
            (Some(_), Body::Whole(t)) => Figures::of(t),
            _ => Figures::of_report(&c.report),
        };
        Written {
            input: input.to_string(),
            // The track's label only tells tracks of one file apart.
            part: if single {
                String::new()
            } else {
                c.part.clone()
            },
            output: out.display().to_string(),
            report: match rep {
                Some(r) => r.display().to_string(),
                None if self.table => self.options.output.join(REPORTS_FILE).display().to_string(),
                None => String::new(),
            },
            samples: f.samples,
            segments: f.segments,
            duration_s: f.duration_s,
            distance_km: f.distance_m / 1000.0,
            max_speed_kmh: f.max_speed_kmh,
            filled_share: f.filled_share,
            fixes_read: c.report.fixes_read,
            fixes_dropped: c.report.dropped.total(),
            privacy_removed_s: c.privacy.as_ref().map(|p| p.removed_s),
            privacy_removed_m: c.privacy.as_ref().map(|p| p.removed_m),
            gaps_split: c.report.gaps.split.count,
            speeds_capped: c.report.speeds_capped,
        }
    }

    /// A trace's files, encoded: the trace, its report and (asked for, and more than one) its
    /// segments.
    fn files_of<S>(
        &self,
        c: Track<S>,
        out: PathBuf,
        rep: Option<PathBuf>,
    ) -> anyhow::Result<TraceFiles<S>> {
        let format = self.options.format;
        let (body, whole) = match c.body {
            Body::Whole(t) => (TraceBody::Bytes(trace_bytes(&t, format, &out)?), Some(t)),
            Body::Spooled(s) => (TraceBody::Spooled(s), None),
        };
        let report = match rep {
            Some(path) => {
                let full = FullReport {
                    clean: &c.report,
                    privacy: c.privacy.as_ref(),
                };
                let bytes = crate::encode::json_bytes(&full)
                    .with_context(|| format!("writing {}", path.display()))?;
                Some(FileBytes { path, bytes })
            }
            None => None,
        };
        let mut segments = Vec::new();
        let split = self.options.split_segments && c.report.segments.len() > 1;
        if let (true, Some(t)) = (split, whole) {
            for (i, seg) in t.split_segments().iter().enumerate() {
                let path = with_part(&out, &format!("seg{i}"));
                let bytes = trace_bytes(seg, format, &path)?;
                segments.push(FileBytes { path, bytes });
            }
        }
        Ok(TraceFiles {
            path: out,
            body,
            report,
            segments,
        })
    }
}

/// The names given in an output folder so far: one per trace, and one partition value each.
#[derive(Default)]
struct Names(HashSet<String>);

impl Names {
    /// The input's stem, with the track's label when the file has several; a name already
    /// taken (`a.csv` and `a.gpx`) gets the input's extension.
    fn trace(&mut self, input: &Path, part: &str, single: bool) -> String {
        let stem = input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "trace".into());
        let mut name = if single || part.is_empty() {
            stem
        } else {
            format!("{stem}.{}", slug(part))
        };
        if !self.0.insert(name.clone()) {
            let e = input
                .extension()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            name = format!("{name}_{e}");
            self.0.insert(name.clone());
        }
        name
    }

    /// A hive partition value for the trace `name`: one per trace, no `=` or `/`.
    fn source(&mut self, name: &str) -> String {
        let mut source = slug(name);
        let mut k = 2;
        while !self.0.insert(format!("source={source}")) {
            source = format!("{}_{k}", slug(name));
            k += 1;
        }
        source
    }
}

/// A trace's bytes in `format`, bound for `path`.
fn trace_bytes(t: &Trace, format: TraceFormat, path: &Path) -> anyhow::Result<Vec<u8>> {
    match format {
        TraceFormat::Csv => {
            let mut bytes = Vec::new();
            t.write_csv(&mut bytes)
                .with_context(|| format!("writing {}", path.display()))?;
            Ok(bytes)
        }
        TraceFormat::Parquet => crate::parquet::trace_bytes(t),
        TraceFormat::Mcap => Ok(drivecycle_ingest::trace_to_mcap(t)?),
    }
}

/// A trace's `*.report.json`: the cleaner's report (of the trace before privacy), and what
/// privacy then removed.
#[derive(Serialize)]
struct FullReport<'a> {
    #[serde(flatten)]
    clean: &'a CleanReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy: Option<&'a PrivacyReport>,
}

/// Samples, segments, duration, distance, top speed and filled share of a trace.
struct Figures {
    samples: usize,
    segments: usize,
    duration_s: f64,
    distance_m: f64,
    max_speed_kmh: f64,
    filled_share: f64,
}

impl Figures {
    fn of(t: &Trace) -> Figures {
        let filled = t.points.iter().filter(|p| p.filled).count();
        Figures {
            samples: t.len(),
            segments: t.segments().count(),
            duration_s: t.duration_s(),
            distance_m: t.distance_m(),
            max_speed_kmh: t.points.iter().map(|p| p.speed_mps).fold(0.0, f64::max) * 3.6,
            filled_share: if t.is_empty() {
                0.0
            } else {
                filled as f64 / t.len() as f64
            },
        }
    }

    fn of_report(r: &CleanReport) -> Figures {
        Figures {
            samples: r.samples,
            segments: r.segments.len(),
            duration_s: r.duration_s,
            distance_m: r.distance_m,
            max_speed_kmh: r.max_speed_kmh,
            filled_share: r.filled_share,
        }
    }
}

/// One row of `reports.parquet`: a track written (`ok`), a track that could not be cleaned
/// (`track_failed`) or written (`not_written`), or a file that gave no trace (`failed`).
#[derive(Serialize)]
struct ReportRow {
    /// The partition value of the track's rows in `traces/` (null when not written).
    source: Option<String>,
    file: String,
    part: String,
    status: &'static str,
    reason: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    fixes_read: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    fixes_kept: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dropped: Option<drivecycle_ingest::Dropped>,
    #[serde(skip_serializing_if = "Option::is_none")]
    segments: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    samples: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    distance_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_speed_kmh: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    filled_share: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy_removed_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy_removed_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gaps_split: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speeds_capped: Option<usize>,
}

impl ReportRow {
    fn ok(file: &str, source: Option<String>, part: &str, r: &CleanReport) -> Self {
        ReportRow {
            source,
            file: file.to_string(),
            part: part.to_string(),
            status: "ok",
            reason: None,
            fixes_read: Some(r.fixes_read),
            fixes_kept: Some(r.fixes_kept),
            dropped: Some(r.dropped.clone()),
            segments: Some(r.segments.len()),
            samples: Some(r.samples),
            distance_m: Some(r.distance_m),
            duration_s: Some(r.duration_s),
            max_speed_kmh: Some(r.max_speed_kmh),
            filled_share: Some(r.filled_share),
            privacy_removed_s: None,
            privacy_removed_m: None,
            gaps_split: Some(r.gaps.split.count),
            speeds_capped: Some(r.speeds_capped),
        }
    }

    fn failed(file: &str, part: &str, status: &'static str, why: &dyn std::fmt::Display) -> Self {
        ReportRow {
            source: None,
            file: file.to_string(),
            part: part.to_string(),
            status,
            reason: Some(format!("{why:#}")),
            fixes_read: None,
            fixes_kept: None,
            dropped: None,
            segments: None,
            samples: None,
            distance_m: None,
            duration_s: None,
            max_speed_kmh: None,
            filled_share: None,
            privacy_removed_s: None,
            privacy_removed_m: None,
            gaps_split: None,
            speeds_capped: None,
        }
    }
}

/// One cleaned track on its way out.
struct Track<S> {
    part: String,
    report: CleanReport,
    body: Body<S>,
    /// What privacy removed from the body.
    privacy: Option<PrivacyReport>,
}

impl<S> Track<S> {
    /// Applies privacy to a trace held whole; a trace it leaves empty is an error.
    fn scrub(&mut self, o: &PrivacyOptions) -> Result<(), IngestError> {
        let Body::Whole(t) = &self.body else {
            return Ok(());
        };
        let (t, r) = apply_privacy(t, o);
        if t.is_empty() {
            return Err(IngestError::Unusable {
                origin: self.report.name.clone(),
                message: format!(
                    "--privacy: each of its {} segment(s) stays within {} m of where it begins or ends; nothing is left to publish",
                    r.segments.len(),
                    o.radius_m
                ),
            });
        }
        self.body = Body::Whole(t);
        self.privacy = Some(r);
        Ok(())
    }
}

/// A cleaned track's samples: held whole, or already written to the caller's spool.
enum Body<S> {
    Whole(Trace),
    Spooled(S),
}

/// What became of one input file, read whole or streamed.
struct Outcome<S> {
    path: PathBuf,
    tracks: Result<Vec<Result<Track<S>, IngestError>>, IngestError>,
}

impl<S> Outcome<S> {
    fn whole(o: FileOutcome) -> Self {
        Self::of(o.path, o.tracks, |c| {
            (c.part, c.report, Body::Whole(c.trace))
        })
    }

    fn streamed(o: StreamOutcome<S>) -> Self {
        Self::of(o.path, o.tracks, |s| {
            (s.part, s.report, Body::Spooled(s.sink))
        })
    }

    /// Each track of a reader's outcome as a `Track`, from its part, report and body.
    fn of<T>(
        path: PathBuf,
        tracks: Result<Vec<Result<T, IngestError>>, IngestError>,
        parts: impl Fn(T) -> (String, CleanReport, Body<S>),
    ) -> Self {
        let track = |t: T| {
            let (part, report, body) = parts(t);
            Track {
                part,
                report,
                body,
                privacy: None,
            }
        };
        Outcome {
            path,
            tracks: tracks.map(|ts| ts.into_iter().map(|t| t.map(&track)).collect()),
        }
    }
}

/// Why a file gave no trace: the read error, or each track's cleaning error.
fn failure_reason<S>(o: &Outcome<S>) -> String {
    match &o.tracks {
        Err(e) => e.to_string(),
        Ok(t) if t.is_empty() => format!("{}: no tracks", o.path.display()),
        Ok(t) => t
            .iter()
            .filter_map(|r| r.as_ref().err())
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join("; "),
    }
}

/// The report beside a trace: none for stdout, nor for a device or FIFO (`-o /dev/null`: no
/// `/dev/null.report.json`).
fn report_beside(outputs: &impl Outputs, out: &Path) -> Option<PathBuf> {
    (!outputs.is_stdout(out) && !outputs.is_stream(out)).then(|| report_path(out))
}

fn display_list(p: &[PathBuf]) -> String {
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_format_by_choice_else_by_name() {
        let f = |c, p: &str| TraceFormat::for_output(c, Path::new(p));
        assert_eq!(f(None, "out/t.parquet"), TraceFormat::Parquet);
        assert_eq!(f(None, "t.mcap"), TraceFormat::Csv);
        assert_eq!(f(None, "out"), TraceFormat::Csv);
        assert_eq!(f(Some(TraceFormat::Mcap), "t.parquet"), TraceFormat::Mcap);
    }

    /// A spool that keeps the samples.
    #[derive(Default)]
    struct Points(Vec<drivecycle_ingest::TracePoint>);

    impl TraceSink for Points {
        fn point(&mut self, p: drivecycle_ingest::TracePoint) {
            self.0.push(p);
        }
    }

    /// Files kept in memory.
    #[derive(Default)]
    struct Memory(Vec<TraceFiles<Points>>);

    impl Outputs for Memory {
        type Spool = Points;
        fn is_stdout(&self, path: &Path) -> bool {
            path.as_os_str() == "-"
        }
        fn is_stream(&self, _: &Path) -> bool {
            false
        }
        fn spool(&self, _: &Path) -> Self::Spool {
            Points::default()
        }
        fn put(&mut self, files: TraceFiles<Self::Spool>) -> anyhow::Result<()> {
            self.0.push(files);
            Ok(())
        }
        fn stops(&self, _: &anyhow::Error) -> bool {
            false
        }
    }

    fn demo(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/demo-fleet")
            .join(name)
    }

    fn options(inputs: Vec<PathBuf>, output: &str, format: TraceFormat) -> IngestOptions {
        IngestOptions {
            inputs,
            output: output.into(),
            report: None,
            format,
            read: ReadOptions::default(),
            clean: CleanOptions::default(),
            privacy: None,
            split_segments: false,
        }
    }

    #[test]
    fn a_name_taken_gets_the_extension_and_a_source_a_number() {
        let mut n = Names::default();
        assert_eq!(n.trace(Path::new("x/a.ulg"), "", true), "a");
        assert_eq!(n.trace(Path::new("y/a.gpx"), "", true), "a_gpx");
        assert_eq!(n.trace(Path::new("z/b.csv"), "bus 7", false), "b.bus-7");
        assert_eq!(n.source("a"), "a");
        assert_eq!(n.source("a"), "a_2");
    }

    #[test]
    fn a_folder_job_hands_every_trace_and_report_to_the_caller() {
        let inputs = vec![demo("d05-sat-morning.gpx"), demo("d08-tue-morning.csv")];
        let mut out = Memory::default();
        let job = IngestJob::new(options(inputs, "out", TraceFormat::Csv), &out).unwrap();
        assert!(!job.file_mode && !job.table && job.known_outputs.is_empty());
        let done = AtomicUsize::new(0);
        let read = job.read(&out, &done);
        assert_eq!(done.load(Ordering::Relaxed), 2);
        let r = job.write(read, &mut out).unwrap();
        assert_eq!((r.summary.files, r.summary.files_ok), (2, 2));
        assert!(r.reports.is_none());
        let paths: Vec<_> = out.0.iter().map(|f| f.path.clone()).collect();
        assert_eq!(
            paths,
            [
                Path::new("out/d05-sat-morning.csv"),
                Path::new("out/d08-tue-morning.csv")
            ]
        );
        for (f, w) in out.0.iter().zip(&r.summary.written) {
            // CSV streams: the samples are in the spool, the count in the summary.
            let TraceBody::Spooled(points) = &f.body else {
                panic!("{} was not streamed", f.path.display())
            };
            assert_eq!(points.0.len(), w.samples);
            let report = f.report.as_ref().unwrap();
            assert_eq!(report.path.extension().unwrap(), "json");
            assert!(report.bytes.ends_with(b"}\n"));
        }
    }

    #[test]
    fn one_track_to_stdout_comes_as_bytes_without_a_report() {
        let mut out = Memory::default();
        let job = IngestJob::new(
            options(vec![demo("d05-sat-morning.gpx")], "-", TraceFormat::Mcap),
            &out,
        )
        .unwrap();
        assert!(job.file_mode);
        let r = job
            .write(job.read(&out, &AtomicUsize::new(0)), &mut out)
            .unwrap();
        assert_eq!(r.summary.written.len(), 1);
        assert!(matches!(out.0[0].body, TraceBody::Bytes(_)) && out.0[0].report.is_none());
    }
}
