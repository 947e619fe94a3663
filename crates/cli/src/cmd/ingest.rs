//! `drivecycle ingest`: GPS logs of any format to clean time–speed traces.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use drivecycle_ingest::names::{report_path, slug, with_part};
use drivecycle_ingest::{
    apply_privacy, expand_inputs, ingest_path, stream_path, CleanOptions, CleanReport, ColumnMap,
    FileOutcome, Format, IngestError, PrivacyOptions, PrivacyReport, ReadOptions, SpeedUnit,
    StreamOutcome, Trace, TracePoint, TraceSink,
};
use drivecycle_trace::{Columns, TraceWriter};
use rayon::prelude::*;

use crate::output::{is_stdout, prepare, prepare_json, Pending, Spool};

#[derive(Subcommand)]
pub enum Commands {
    /// Read GPS logs (ULog, MCAP, GPX, NMEA, CSV; detected) and write clean time–speed traces
    /// with a JSON report of what was dropped and filled.
    Ingest(IngestArgs),
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum OutFormat {
    /// `time_s,speed_kmh,segment,lat_deg,lon_deg,altitude_m,grade_pct,fix_type,filled` (the
    /// trace schema; reads as one drive cycle per segment).
    Csv,
    /// Parquet with the CSV's columns and units. Into a folder: one table partitioned by
    /// source, `OUT/traces/source=NAME/part-0.parquet`, and `OUT/reports.parquet`.
    Parquet,
    /// MCAP with a foxglove.LocationFix channel and speed channels (opens in Foxglove).
    Mcap,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum InFormat {
    Ulog,
    Mcap,
    Gpx,
    Nmea,
    Csv,
}

#[derive(Args)]
pub struct IngestArgs {
    /// Input files or folders (a folder: its .ulg .mcap .gpx .nmea .csv .txt .log files).
    #[arg(required = true, value_name = "FILE")]
    inputs: Vec<PathBuf>,
    /// Output: a file (`trace.csv`) for one input, else a folder.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Report file for a single trace (default: `<OUT stem>.report.json` beside it).
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Output format (default: parquet when OUT ends in `.parquet`, else csv).
    #[arg(long, value_enum)]
    format: Option<OutFormat>,
    /// Read every input as this format instead of detecting it.
    #[arg(long, value_enum)]
    input_format: Option<InFormat>,
    /// Resampling step, seconds.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 1.0,
        conflicts_with = "no_resample"
    )]
    step: f64,
    /// Keep the fixes that survive cleaning as they are: no resampling, no filling.
    #[arg(long)]
    no_resample: bool,
    /// Centred moving average of speed over this window, seconds (0 = off).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    smooth: f64,
    /// Drop fixes whose fix type is below this (3 = 3D; 2D and no-fix dropped).
    #[arg(long, default_value_t = 3)]
    min_fix_type: u8,
    /// Drop fixes whose horizontal accuracy (eph) is above this, m.
    #[arg(long, default_value_t = 10.0)]
    max_eph_m: f64,
    /// Drop fixes whose HDOP is above this.
    #[arg(long, default_value_t = 5.0)]
    max_hdop: f64,
    /// Drop fixes that need more than this speed to reach, km/h; also the largest receiver
    /// speed believed.
    #[arg(long, default_value_t = 252.0)]
    max_speed_kmh: f64,
    /// The physical acceleration bound, m/s²: fixes whose receiver speed changes faster, or that
    /// lie farther than their receiver speeds allow at it, are dropped; gaps it can't bridge
    /// split the trace.
    #[arg(long, default_value_t = 10.0)]
    max_accel_mps2: f64,
    /// Position error allowed per fix when a jump is checked against the receiver's speed, m
    /// (a fix's own accuracy estimate is used where there is one).
    #[arg(long, default_value_t = 5.0)]
    position_noise_m: f64,
    /// Interpolate gaps in which the vehicle moved up to this long, s (longer ones split).
    #[arg(long, default_value_t = 180.0)]
    max_interp_gap_s: f64,
    /// Split the trace at any gap longer than this, s.
    #[arg(long, default_value_t = 300.0)]
    split_gap_s: f64,
    /// Intervals between fixes up to this long are interpolated straight; longer ones are gaps,
    /// checked for stops and matched to their distance, s.
    #[arg(long, default_value_t = 2.5)]
    min_gap_s: f64,
    /// A gap ending within this distance of its start is idle (zero speed), m.
    #[arg(long, default_value_t = 5.0)]
    idle_radius_m: f64,
    /// A gap also holds a stop when it covers less than this fraction of the distance the
    /// slower of its end speeds would cover.
    #[arg(long, default_value_t = 0.8)]
    stop_distance_ratio: f64,
    /// Fill moving gaps by straight-line speed interpolation instead of matching the distance
    /// between their fixes.
    #[arg(long)]
    linear_fill: bool,
    /// Drop segments with fewer fixes than this.
    #[arg(long, default_value_t = 2)]
    min_segment_fixes: usize,
    /// Scale the receiver's speed so the trace covers the chords between the fixes (a window
    /// of 15 intervals each side): for receivers whose speed under- or over-reads (MTK loggers,
    /// about 6 % low). Off by default: the trace carries the receiver's own series.
    #[arg(long)]
    distance_true: bool,
    /// MCAP or ULog topic to read (default: the best GPS topic).
    #[arg(long)]
    topic: Option<String>,
    /// ULog instance (multi_id) to read.
    #[arg(long)]
    multi_id: Option<u8>,
    /// CSV: keep only this vehicle id (default: one trace per vehicle).
    #[arg(long)]
    vehicle: Option<String>,
    /// CSV: FIELD=COLUMN (name or 1-based number); fields: time, date, lat, lon, alt, speed,
    /// course, fix, hdop, eph, sats, vehicle. Repeatable.
    #[arg(long = "col", value_name = "FIELD=COLUMN")]
    columns: Vec<String>,
    /// CSV: unit of a speed column whose name does not say (m/s, km/h, mph, knots, cm/s).
    #[arg(long)]
    speed_unit: Option<String>,
    /// Also write each segment as a trace of its own starting at 0 s (`<name>.seg<N>.csv`), for
    /// tools that read a trace as one continuous drive.
    #[arg(long)]
    split_segments: bool,
    #[command(flatten)]
    privacy: super::privacy::PrivacyArgs,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Where `ingest` writes (see `IngestArgs::plan`).
struct Plan {
    /// The extension of the trace files.
    ext: &'static str,
    /// One named input file and an output that looks like a file: write exactly there.
    file_mode: bool,
    /// Into a folder, Parquet is one partitioned table and one reports table.
    table: bool,
}

/// One written trace, for the summary.
#[derive(serde::Serialize)]
struct Written {
    input: String,
    part: String,
    output: String,
    report: String,
    samples: usize,
    segments: usize,
    duration_s: f64,
    distance_km: f64,
    max_speed_kmh: f64,
    filled_share: f64,
    fixes_read: usize,
    fixes_dropped: usize,
    /// What `--privacy` removed, s and m (the other figures are of the trace written).
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy_removed_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy_removed_m: Option<f64>,
    /// Gaps the cleaner split the trace at.
    gaps_split: usize,
    /// Resampled samples whose speed the cleaner capped (the report's `capped_gaps` says which
    /// bound held them).
    speeds_capped: usize,
}

#[derive(serde::Serialize)]
struct Failed {
    input: String,
    error: String,
}

#[derive(serde::Serialize)]
struct Summary {
    files: usize,
    files_ok: usize,
    files_failed: usize,
    written: Vec<Written>,
    /// Whole files that gave no trace.
    failed: Vec<Failed>,
    /// Tracks inside otherwise good files that could not be cleaned (a bus with one ping, …).
    skipped_tracks: Vec<Failed>,
    /// Traces that were cleaned but could not be written (neither the trace nor its report is).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    write_failed: Vec<Failed>,
}

impl Commands {
    pub fn run(self) -> anyhow::Result<()> {
        let Commands::Ingest(a) = self;
        a.run()
    }
}

impl IngestArgs {
    fn options(&self) -> anyhow::Result<(ReadOptions, CleanOptions)> {
        let mut read = ReadOptions {
            format: self.input_format.map(|f| match f {
                InFormat::Ulog => Format::Ulog,
                InFormat::Mcap => Format::Mcap,
                InFormat::Gpx => Format::Gpx,
                InFormat::Nmea => Format::Nmea,
                InFormat::Csv => Format::Csv,
            }),
            topic: self.topic.clone(),
            multi_id: self.multi_id,
            ..ReadOptions::default()
        };
        read.csv.vehicle = self.vehicle.clone();
        for c in &self.columns {
            read.csv.columns.push(c.parse::<ColumnMap>()?);
        }
        if let Some(u) = &self.speed_unit {
            read.csv.speed_unit = Some(u.parse::<SpeedUnit>()?);
        }
        let clean = CleanOptions {
            min_fix_type: self.min_fix_type,
            max_eph_m: self.max_eph_m,
            max_hdop: self.max_hdop,
            max_speed_mps: self.max_speed_kmh / 3.6,
            max_accel_mps2: self.max_accel_mps2,
            position_noise_m: self.position_noise_m,
            max_interp_gap_s: self.max_interp_gap_s,
            split_gap_s: self.split_gap_s,
            min_gap_s: self.min_gap_s,
            idle_radius_m: self.idle_radius_m,
            stop_distance_ratio: self.stop_distance_ratio,
            match_gap_distance: !self.linear_fill,
            step_s: (!self.no_resample).then_some(self.step),
            smooth_s: self.smooth,
            min_segment_fixes: self.min_segment_fixes,
            distance_true_speed: self.distance_true,
        };
        clean.validate()?;
        Ok((read, clean))
    }

    fn format(&self) -> OutFormat {
        self.format
            .unwrap_or(if crate::parquet::wants_parquet(&self.output) {
                OutFormat::Parquet
            } else {
                OutFormat::Csv
            })
    }

    fn run(self) -> anyhow::Result<()> {
        let (read, clean) = self.options()?;
        let privacy = self.privacy.options()?;
        let files = expand_inputs(&self.inputs)?;
        if files.is_empty() {
            bail!("no GPS files in {}", display_list(&self.inputs));
        }
        let Plan {
            ext,
            file_mode,
            table,
        } = self.plan(&files)?;
        let outcomes = self.read_all(&files, &read, &clean, privacy.as_ref(), file_mode);
        let mut summary = Summary {
            files: outcomes.len(),
            files_ok: 0,
            files_failed: 0,
            written: Vec::new(),
            failed: Vec::new(),
            skipped_tracks: Vec::new(),
            write_failed: Vec::new(),
        };
        let mut used_names = std::collections::HashSet::new();
        let mut report_rows: Vec<ReportRow> = Vec::new();
        for o in outcomes {
            let input = o.path.display().to_string();
            let reason = failure_reason(&o);
            let mut ok = Vec::new();
            for t in o.tracks.into_iter().flatten() {
                match t {
                    Ok(t) => ok.push(t),
                    Err(e) => {
                        report_rows.push(ReportRow::failed(&input, "", "track_failed", &e));
                        summary.skipped_tracks.push(Failed {
                            input: input.clone(),
                            error: e.to_string(),
                        })
                    }
                }
            }
            if ok.is_empty() {
                report_rows.push(ReportRow::failed(&input, "", "failed", &reason));
                summary.files_failed += 1;
                summary.failed.push(Failed {
                    input,
                    error: reason,
                });
                continue;
            }
            let single = ok.len() == 1;
            if !single && file_mode && is_stdout(&self.output) {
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
                let (out, rep) = if file_mode {
                    let out = if single {
                        self.output.clone()
                    } else {
                        with_part(&self.output, &c.part)
                    };
                    let rep = match (&self.report, single) {
                        (Some(r), true) => Some(r.clone()),
                        (Some(r), false) => Some(with_part(r, &c.part)),
                        (None, _) => report_beside(&out),
                    };
                    (out, rep)
                } else {
                    let stem = o
                        .path
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_else(|| "trace".into());
                    let mut name = if single || c.part.is_empty() {
                        stem.clone()
                    } else {
                        format!("{stem}.{}", slug(&c.part))
                    };
                    if !used_names.insert(name.clone()) {
                        let e = o
                            .path
                            .extension()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        name = format!("{name}_{e}");
                        used_names.insert(name.clone());
                    }
                    if table {
                        // A hive partition value: one name per trace, no `=` or `/`.
                        let mut source = slug(&name);
                        let mut k = 2;
                        while !used_names.insert(format!("source={source}")) {
                            source = format!("{}_{k}", slug(&name));
                            k += 1;
                        }
                        let out = self
                            .output
                            .join(TRACES_DIR)
                            .join(format!("source={source}"))
                            .join("part-0.parquet");
                        (out, None)
                    } else {
                        let out = self.output.join(format!("{name}.{ext}"));
                        let rep = self.output.join(format!("{name}.report.json"));
                        (out, Some(rep))
                    }
                };
                let written = self.written(&c, &input, single, &out, rep.as_deref(), table);
                let source = out
                    .parent()
                    .and_then(|p| p.file_name())
                    .and_then(|n| n.to_str())
                    .and_then(|n| n.strip_prefix("source="))
                    .map(str::to_string);
                let mut row = ReportRow::ok(&input, source.filter(|_| table), &c.part, &c.report);
                row.privacy_removed_s = written.privacy_removed_s;
                row.privacy_removed_m = written.privacy_removed_m;
                let part = c.part.clone();
                // One trace that cannot be written does not stop the others.
                if let Err(e) = self.write_outputs(c, &out, rep.as_deref()) {
                    if crate::output::is_broken_pipe(&e) {
                        return Err(e);
                    }
                    report_rows.push(ReportRow::failed(&input, &part, "not_written", &e));
                    summary.write_failed.push(Failed {
                        input: input.clone(),
                        error: format!("{e:#}"),
                    });
                    continue;
                }
                report_rows.push(row);
                summary.written.push(written);
            }
            summary.files_ok += 1;
        }
        if table {
            let bytes = crate::parquet::records_bytes(&report_rows)?;
            crate::output::write_file(&self.output.join(REPORTS_FILE), |w| {
                Ok(w.write_all(&bytes)?)
            })?;
        }

        self.finish(&summary, file_mode)
    }

    /// Where the traces go: one named file, or a folder (of CSV or MCAP files, or one
    /// partitioned Parquet table); refuses flags that do not apply and outputs that are inputs.
    fn plan(&self, files: &[PathBuf]) -> anyhow::Result<Plan> {
        let ext = match self.format() {
            OutFormat::Csv => "csv",
            OutFormat::Parquet => "parquet",
            OutFormat::Mcap => "mcap",
        };
        // One named input file and an output that looks like a file: write exactly there.
        let file_mode = self.inputs.len() == 1
            && !self.inputs[0].is_dir()
            && !self.output.is_dir()
            && (self.output.extension().is_some()
                || is_stdout(&self.output)
                || crate::output::is_stream(&self.output));
        // Into a folder, Parquet is one partitioned table and one reports table.
        let table = !file_mode && self.format() == OutFormat::Parquet;
        if table && self.split_segments {
            bail!("--split-segments does not apply to a Parquet folder: each trace's segments are its rows with the same `segment`, one table for all");
        }
        if !file_mode && self.report.is_some() {
            bail!("--report names one report file; with several inputs or an output folder each trace gets `<name>.report.json`");
        }
        let known_outputs: Vec<PathBuf> = if file_mode {
            std::iter::once(self.output.clone())
                .chain(self.report.clone().or_else(|| report_beside(&self.output)))
                .collect()
        } else {
            Vec::new()
        };
        crate::output::guard(
            files.iter().map(PathBuf::as_path),
            known_outputs.iter().map(PathBuf::as_path),
        )?;
        Ok(Plan {
            ext,
            file_mode,
            table,
        })
    }

    /// The summary's line of a trace about to be written to `out` (and `rep`).
    fn written(
        &self,
        c: &Track,
        input: &str,
        single: bool,
        out: &Path,
        rep: Option<&Path>,
        table: bool,
    ) -> Written {
        let (samples, segments, duration_s, distance_m, max_speed_kmh, filled_share) =
            match (&c.privacy, &c.body) {
                (Some(_), Body::Whole(t)) => figures(t),
                _ => (
                    c.report.samples,
                    c.report.segments.len(),
                    c.report.duration_s,
                    c.report.distance_m,
                    c.report.max_speed_kmh,
                    c.report.filled_share,
                ),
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
                None if table => self.output.join(REPORTS_FILE).display().to_string(),
                None => String::new(),
            },
            samples,
            segments,
            duration_s,
            distance_km: distance_m / 1000.0,
            max_speed_kmh,
            filled_share,
            fixes_read: c.report.fixes_read,
            fixes_dropped: c.report.dropped.total(),
            privacy_removed_s: c.privacy.as_ref().map(|p| p.removed_s),
            privacy_removed_m: c.privacy.as_ref().map(|p| p.removed_m),
            gaps_split: c.report.gaps.split.count,
            speeds_capped: c.report.speeds_capped,
        }
    }

    /// Reads and cleans every file, in parallel, with a progress bar of files done. A CSV
    /// trace streams from the input to a temporary file, one track per cleaner, in memory
    /// bounded whatever the input's size; MCAP and Parquet output and `--split-segments` and
    /// `--privacy` need the whole trace.
    fn read_all(
        &self,
        files: &[PathBuf],
        read: &ReadOptions,
        clean: &CleanOptions,
        privacy: Option<&PrivacyOptions>,
        file_mode: bool,
    ) -> Vec<Outcome> {
        let stream = self.format() == OutFormat::Csv && !self.split_segments && privacy.is_none();
        let bar = crate::term::bar(files.len() as u64, "ingest");
        let mut outcomes: Vec<Outcome> = if stream {
            let near = if file_mode {
                self.output.clone()
            } else {
                self.output.join("trace.csv")
            };
            files
                .par_iter()
                .map(|p| {
                    let mut open = || Ok(Spooled::new(&near));
                    let o = Outcome::from(stream_path(p, read, clean, &mut open));
                    bar.inc(1);
                    o
                })
                .collect()
        } else {
            files
                .par_iter()
                .map(|p| {
                    let o = Outcome::from(ingest_path(p, read, clean));
                    bar.inc(1);
                    o
                })
                .collect()
        };
        bar.finish_and_clear();
        if let Some(p) = privacy {
            for o in &mut outcomes {
                for t in o.tracks.iter_mut().flatten() {
                    if let Ok(c) = t {
                        if let Err(e) = c.scrub(p) {
                            *t = Err(e);
                        }
                    }
                }
            }
        }
        outcomes
    }

    /// Prints the summary and turns what failed into the command's outcome: some traces
    /// written and some not is a partial failure (exit 3), none written a failure.
    fn finish(&self, summary: &Summary, file_mode: bool) -> anyhow::Result<()> {
        // With the trace on stdout, the summary goes to stderr so as not to mix with it.
        let on_stdout = file_mode && is_stdout(&self.output);
        let quiet = crate::term::level() == crate::term::Level::Quiet;
        if self.json && !on_stdout {
            crate::output::print_json(summary)?;
        } else if on_stdout && quiet {
            // --quiet: nothing on stderr.
        } else if self.json {
            let mut e = std::io::stderr().lock();
            serde_json::to_writer_pretty(&mut e, summary)?;
            writeln!(e)?;
        } else if on_stdout {
            print_table(&mut std::io::stderr().lock(), summary)?;
        } else {
            print_table(&mut std::io::stdout().lock(), summary)?;
        }
        let failed = if summary.files_failed > 0 {
            format!(
                "{} of {} files gave no trace (listed above)",
                summary.files_failed, summary.files
            )
        } else if !summary.write_failed.is_empty() {
            format!(
                "{} trace(s) could not be written (listed above)",
                summary.write_failed.len()
            )
        } else {
            return Ok(());
        };
        if summary.written.is_empty() {
            bail!(failed)
        }
        Err(crate::exit::Partial(failed).into())
    }

    /// Writes a trace, its report and its segments: all of them or none.
    fn write_outputs(&self, c: Track, out: &Path, rep: Option<&Path>) -> anyhow::Result<()> {
        let trace = |p: &Path, t: &drivecycle_ingest::Trace| -> anyhow::Result<Pending> {
            match self.format() {
                OutFormat::Csv => prepare(p, |w| Ok(t.write_csv(w)?)),
                OutFormat::Parquet => {
                    // `prepare` creates the partition folder.
                    let bytes = crate::parquet::trace_bytes(t)?;
                    prepare(p, |w| Ok(w.write_all(&bytes)?))
                }
                OutFormat::Mcap => {
                    let bytes = drivecycle_ingest::trace_to_mcap(t)?;
                    prepare(p, |w| Ok(w.write_all(&bytes)?))
                }
            }
        };
        let (first, whole) = match c.body {
            Body::Whole(t) => (trace(out, &t)?, Some(t)),
            Body::Spooled(s) => (s.into_pending(out)?, None),
        };
        let mut pending = vec![first];
        if let Some(rep) = rep {
            let full = FullReport {
                clean: &c.report,
                privacy: c.privacy.as_ref(),
            };
            pending.push(prepare_json(rep, &full)?);
        }
        let split = self.split_segments && c.report.segments.len() > 1;
        if let (true, Some(t)) = (split, whole) {
            for (i, seg) in t.split_segments().iter().enumerate() {
                pending.push(trace(&with_part(out, &format!("seg{i}")), seg)?);
            }
        }
        for p in pending {
            p.commit()?;
        }
        Ok(())
    }
}

/// A trace's `*.report.json`: the cleaner's report (of the trace before `--privacy`), and what
/// `--privacy` then removed.
#[derive(serde::Serialize)]
struct FullReport<'a> {
    #[serde(flatten)]
    clean: &'a CleanReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    privacy: Option<&'a PrivacyReport>,
}

/// Samples, segments, duration (s), distance (m), top speed (km/h) and filled share of a trace.
fn figures(t: &Trace) -> (usize, usize, f64, f64, f64, f64) {
    let filled = t.points.iter().filter(|p| p.filled).count();
    (
        t.len(),
        t.segments().count(),
        t.duration_s(),
        t.distance_m(),
        t.points.iter().map(|p| p.speed_mps).fold(0.0, f64::max) * 3.6,
        if t.is_empty() {
            0.0
        } else {
            filled as f64 / t.len() as f64
        },
    )
}

/// The folder of the partitioned trace table, under the output folder.
const TRACES_DIR: &str = "traces";
/// The reports table, in the output folder.
const REPORTS_FILE: &str = "reports.parquet";

/// One row of `reports.parquet`: a track written (`ok`), a track that could not be cleaned
/// (`track_failed`) or written (`not_written`), or a file that gave no trace (`failed`).
#[derive(serde::Serialize)]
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
struct Track {
    part: String,
    report: CleanReport,
    body: Body,
    /// What `--privacy` removed from the body.
    privacy: Option<PrivacyReport>,
}

impl Track {
    /// Applies `--privacy` to a trace held whole; a trace it leaves empty is an error.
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

/// A cleaned track's samples: held whole, or already written to a temporary file.
enum Body {
    Whole(Trace),
    Spooled(Spooled),
}

/// What became of one input file, read whole or streamed.
struct Outcome {
    path: PathBuf,
    tracks: Result<Vec<Result<Track, IngestError>>, IngestError>,
}

impl From<FileOutcome> for Outcome {
    fn from(o: FileOutcome) -> Self {
        Outcome {
            path: o.path,
            tracks: o.tracks.map(|ts| {
                ts.into_iter()
                    .map(|t| {
                        t.map(|c| Track {
                            part: c.part,
                            report: c.report,
                            body: Body::Whole(c.trace),
                            privacy: None,
                        })
                    })
                    .collect()
            }),
        }
    }
}

impl From<StreamOutcome<Spooled>> for Outcome {
    fn from(o: StreamOutcome<Spooled>) -> Self {
        Outcome {
            path: o.path,
            tracks: o.tracks.map(|ts| {
                ts.into_iter()
                    .map(|t| {
                        t.map(|s| Track {
                            part: s.part,
                            report: s.report,
                            body: Body::Spooled(s.sink),
                            privacy: None,
                        })
                    })
                    .collect()
            }),
        }
    }
}

/// A trace CSV being written sample by sample into a [`Spool`]; the first write error stops it
/// and is kept for when the trace is put in place.
struct Spooled {
    state: anyhow::Result<TraceWriter<Spool>>,
}

impl Spooled {
    fn new(near: &Path) -> Spooled {
        // Every column of the schema, as `Trace::write_csv` writes.
        let state = Spool::new(near).and_then(|s| {
            TraceWriter::new(s, Columns::ALL).context("writing a temporary trace file")
        });
        Spooled { state }
    }

    /// The trace, written, to be put at `to`.
    fn into_pending(self, to: &Path) -> anyhow::Result<Pending> {
        let spool = self
            .state?
            .finish()
            .with_context(|| format!("writing {}", to.display()))?;
        spool.into_pending(to)
    }
}

impl TraceSink for Spooled {
    fn point(&mut self, p: TracePoint) {
        if let Ok(w) = &mut self.state {
            if let Err(e) = w.write(&p) {
                self.state = Err(anyhow::Error::new(e).context("writing a trace sample"));
            }
        }
    }
}

/// Why a file gave no trace: the read error, or each track's cleaning error.
fn failure_reason(o: &Outcome) -> String {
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

/// The report beside a trace: none for stdout (unless --report names one), nor for a device or
/// FIFO (`-o /dev/null`: no `/dev/null.report.json`).
fn report_beside(out: &Path) -> Option<PathBuf> {
    (!is_stdout(out) && !crate::output::is_stream(out)).then(|| report_path(out))
}

fn display_list(p: &[PathBuf]) -> String {
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The label column of the summary; the figures take the other 66 of 80 columns.
const LABEL_W: usize = 14;

/// The summary as a table that fits 80 columns: a label longer than its column gets a line of
/// its own above the figures, the output path goes on the line below them, and messages wrap.
fn print_table(out: &mut impl Write, s: &Summary) -> anyhow::Result<()> {
    if !s.written.is_empty() {
        writeln!(
            out,
            "{:<LABEL_W$} {:>7} {:>7} {:>4} {:>6} {:>7} {:>7} {:>7} {:>6} {:>6}",
            "input",
            "fixes",
            "dropped",
            "segs",
            "splits",
            "samples",
            "dist_km",
            "max_kmh",
            "filled",
            "capped"
        )?;
    }
    for w in &s.written {
        let name = Path::new(&w.input)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| w.input.clone());
        let label = if w.part.is_empty() {
            name
        } else {
            format!("{name} {}", w.part)
        };
        let label = if label.chars().count() > LABEL_W {
            wrap(out, &label, "")?;
            String::new()
        } else {
            label
        };
        writeln!(
            out,
            "{:<LABEL_W$} {:>7} {:>7} {:>4} {:>6} {:>7} {:>7.2} {:>7.1} {:>5.1}% {:>6}",
            label,
            w.fixes_read,
            w.fixes_dropped,
            w.segments,
            w.gaps_split,
            w.samples,
            w.distance_km,
            w.max_speed_kmh,
            100.0 * w.filled_share,
            w.speeds_capped,
        )?;
        wrap(out, &format!("→ {}", w.output), "  ")?;
        if let (Some(sec), Some(m)) = (w.privacy_removed_s, w.privacy_removed_m) {
            let line = format!(
                "privacy: {sec:.0} s and {:.2} km removed at the segments' ends",
                m / 1000.0
            );
            wrap(out, &line, "  ")?;
        }
    }
    for f in &s.skipped_tracks {
        wrap(out, &format!("skipped: {}", f.error), "")?;
    }
    for f in &s.failed {
        wrap(out, &format!("FAILED: {}", f.error), "")?;
    }
    for f in &s.write_failed {
        wrap(out, &format!("NOT WRITTEN: {}: {}", f.input, f.error), "")?;
    }
    writeln!(
        out,
        "{} files: {} ok, {} failed; {} traces written",
        s.files,
        s.files_ok,
        s.files_failed,
        s.written.len()
    )
    .context("writing the summary")?;
    if !s.write_failed.is_empty() {
        writeln!(out, "{} traces could not be written", s.write_failed.len())?;
    }
    Ok(())
}

/// Writes `text` after `indent` in lines of at most 80 columns: broken at spaces where it can,
/// inside a word (a long path) where it must; continuation lines are indented two more.
pub(super) fn wrap(out: &mut impl Write, text: &str, indent: &str) -> std::io::Result<()> {
    const WIDTH: usize = 80;
    let mut first = true;
    let mut rest: Vec<char> = text.chars().collect();
    loop {
        let lead = if first {
            indent.to_string()
        } else {
            format!("{indent}  ")
        };
        let room = WIDTH.saturating_sub(lead.chars().count()).max(20);
        if rest.len() <= room {
            let line: String = rest.iter().collect();
            return writeln!(out, "{lead}{line}");
        }
        let cut = rest
            .get(..=room)
            .and_then(|w| w.iter().rposition(|&c| c == ' '))
            .filter(|&k| k > 0)
            .unwrap_or(room);
        let line: String = rest.drain(..cut).collect();
        writeln!(out, "{lead}{}", line.trim_end())?;
        while rest.first() == Some(&' ') {
            rest.remove(0);
        }
        first = false;
    }
}
