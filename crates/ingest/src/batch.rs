//! Any file to tracks (format detected), and many files to traces in parallel.

use std::cell::RefCell;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::rc::Rc;

use rayon::prelude::*;

use crate::detect::{detect, Format, KNOWN_EXTENSIONS};
use crate::{
    clean, CleanOptions, CleanReport, Cleaner, CsvOptions, IngestError, Trace, TracePoint,
    TraceSink, Track, TrackFix,
};

/// How to read input files, whatever their format. With the `clap` feature, `ingest`'s flags
/// but for the CSV's, which the caller sets.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ReadOptions {
    /// Read every input as this format instead of detecting it.
    #[cfg_attr(
        feature = "clap",
        arg(
            id = "input_format",
            long = "input-format",
            value_name = "INPUT_FORMAT",
            value_enum
        )
    )]
    pub format: Option<Format>,
    /// CSV column mapping, speed unit and vehicle choice.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub csv: CsvOptions,
    /// MCAP or ULog topic to read (default: the best GPS topic).
    #[cfg_attr(feature = "clap", arg(long))]
    pub topic: Option<String>,
    /// ULog instance (multi_id) to read.
    // Default: chosen automatically.
    #[cfg_attr(feature = "clap", arg(long))]
    pub multi_id: Option<u8>,
}

/// Reads one file into tracks with the reader its content (or extension) calls for.
pub fn read_path(path: &Path, opts: &ReadOptions) -> Result<(Format, Vec<Track>), IngestError> {
    let io = |source| IngestError::Io {
        path: path.to_path_buf(),
        source,
    };
    // Detection looks at the first 8 KiB only; a ULog is then streamed in bounded memory
    // rather than read whole (a flight log can be gigabytes).
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut data = Vec::new();
    file.by_ref()
        .take(8192)
        .read_to_end(&mut data)
        .map_err(io)?;
    let format = opts.format.unwrap_or_else(|| detect(path, &data));
    let origin = path.display().to_string();
    if format == Format::Ulog {
        let o = crate::UlogGpsOptions {
            topic: opts.topic.clone(),
            multi_id: opts.multi_id,
        };
        let stream = std::io::Cursor::new(data).chain(file);
        return crate::read_ulog_gps_from(stream, &origin, &o).map(|t| (format, vec![t]));
    }
    file.read_to_end(&mut data).map_err(io)?;
    read_bytes(&data, &origin, format, opts).map(|t| (format, t))
}

/// Reads bytes already in memory; `origin` names them in errors and track names.
pub fn read_bytes(
    data: &[u8],
    origin: &str,
    format: Format,
    opts: &ReadOptions,
) -> Result<Vec<Track>, IngestError> {
    if let (Format::Csv | Format::Gpx | Format::Nmea, Some((text, name))) =
        (format, crate::detect::utf16_text(data))
    {
        let mut tracks = read_bytes(text.as_bytes(), origin, format, opts)?;
        for t in &mut tracks {
            t.warnings
                .insert(0, format!("{origin}: {name} text, read as UTF-8"));
        }
        return Ok(tracks);
    }
    match format {
        Format::Csv => crate::gpscsv::read_csv(data, origin, &opts.csv),
        Format::Gpx => crate::gpx::read_gpx(data, origin),
        Format::Nmea => crate::nmea::read_nmea(data, origin).map(|t| vec![t]),
        Format::Mcap => read_mcap(data, origin, opts),
        Format::Ulog => read_ulog(data, origin, opts),
    }
}

#[cfg(feature = "mcap")]
fn read_mcap(data: &[u8], origin: &str, opts: &ReadOptions) -> Result<Vec<Track>, IngestError> {
    crate::mcap::read_mcap_gps(data, origin, opts.topic.as_deref()).map(|t| vec![t])
}

#[cfg(not(feature = "mcap"))]
fn read_mcap(_: &[u8], origin: &str, _: &ReadOptions) -> Result<Vec<Track>, IngestError> {
    Err(IngestError::Format {
        origin: origin.to_string(),
        message: "this build has no MCAP support (cargo feature `mcap`)".into(),
    })
}

fn read_ulog(data: &[u8], origin: &str, opts: &ReadOptions) -> Result<Vec<Track>, IngestError> {
    let o = crate::UlogGpsOptions {
        topic: opts.topic.clone(),
        multi_id: opts.multi_id,
    };
    crate::read_ulog_gps(data, origin, &o).map(|t| vec![t])
}

/// One cleaned track.
#[derive(Debug, Clone)]
pub struct Cleaned {
    /// The part of the track name after the file name (`vehicle 2205`, `trip 2`, `/gps/fix`),
    /// empty when the file holds one track.
    pub part: String,
    /// The trace.
    pub trace: Trace,
    /// What cleaning did.
    pub report: CleanReport,
}

/// What became of one input file.
#[derive(Debug)]
pub struct FileOutcome {
    /// The file.
    pub path: PathBuf,
    /// Its format, once known.
    pub format: Option<Format>,
    /// The file's tracks, each cleaned or not; `Err` when the file could not be read at all.
    pub tracks: Result<Vec<Result<Cleaned, IngestError>>, IngestError>,
}

impl FileOutcome {
    /// Cleaned traces.
    pub fn ok(&self) -> impl Iterator<Item = &Cleaned> {
        self.tracks.iter().flatten().filter_map(|r| r.as_ref().ok())
    }

    /// Tracks that could not be cleaned.
    pub fn failed_tracks(&self) -> impl Iterator<Item = &IngestError> {
        self.tracks
            .iter()
            .flatten()
            .filter_map(|r| r.as_ref().err())
    }
}

/// Reads and cleans one file.
pub fn ingest_path(path: &Path, read: &ReadOptions, clean_opts: &CleanOptions) -> FileOutcome {
    cleaned(path, read_path(path, read), clean_opts)
}

/// [`ingest_path`] on a file's bytes already in memory (fetched from object storage, say):
/// `path` names them, and with the first bytes decides the format as it would for a file.
pub fn ingest_bytes(
    data: &[u8],
    path: &Path,
    read: &ReadOptions,
    clean_opts: &CleanOptions,
) -> FileOutcome {
    let format = read
        .format
        .unwrap_or_else(|| detect(path, &data[..data.len().min(8192)]));
    let tracks = read_bytes(data, &path.display().to_string(), format, read);
    cleaned(path, tracks.map(|t| (format, t)), clean_opts)
}

/// True when a folder's entry of this name is one of the logs [`expand_inputs`] takes from it:
/// not hidden, with a log's extension.
pub fn is_log_name(name: &str) -> bool {
    !name.starts_with('.')
        && Path::new(name)
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| KNOWN_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
}

fn cleaned(
    path: &Path,
    read: Result<(Format, Vec<Track>), IngestError>,
    clean_opts: &CleanOptions,
) -> FileOutcome {
    let origin = path.display().to_string();
    match read {
        Err(e) => FileOutcome {
            path: path.to_path_buf(),
            format: None,
            tracks: Err(e),
        },
        Ok((format, tracks)) => FileOutcome {
            path: path.to_path_buf(),
            format: Some(format),
            tracks: Ok(tracks
                .iter()
                .map(|t| {
                    let part = part_of(&t.name, &origin);
                    clean(t, clean_opts).map(|(trace, report)| Cleaned {
                        part,
                        trace,
                        report,
                    })
                })
                .collect()),
        },
    }
}

/// Reads and cleans many files in parallel (rayon); one bad file does not stop the others.
/// Outcomes come back in the order of `paths`.
pub fn ingest_paths(
    paths: &[PathBuf],
    read: &ReadOptions,
    clean_opts: &CleanOptions,
) -> Vec<FileOutcome> {
    paths
        .par_iter()
        .map(|p| ingest_path(p, read, clean_opts))
        .collect()
}

/// Files named directly, plus the files with a known GPS extension inside named folders
/// (not recursive, hidden files skipped), sorted within each folder.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, IngestError> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|source| IngestError::Io {
                path: p.clone(),
                source,
            })?;
            let mut files = Vec::new();
            for e in rd {
                let e = e.map_err(|source| IngestError::Io {
                    path: p.clone(),
                    source,
                })?;
                let path = e.path();
                if path.is_file() && is_log_name(&e.file_name().to_string_lossy()) {
                    files.push(path);
                }
            }
            files.sort();
            out.extend(files);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// One track cleaned by [`stream_path`]: its samples went to `sink` as they were made.
#[derive(Debug)]
pub struct Streamed<S> {
    /// The part of the track name after the file name, as in [`Cleaned::part`].
    pub part: String,
    /// The sink, with every sample of the trace in it.
    pub sink: S,
    /// What cleaning did.
    pub report: CleanReport,
}

/// What became of one input file read by [`stream_path`].
#[derive(Debug)]
pub struct StreamOutcome<S> {
    /// The file.
    pub path: PathBuf,
    /// Its format, once known.
    pub format: Option<Format>,
    /// The file's tracks, each cleaned or not; `Err` when the file could not be read at all.
    pub tracks: Result<Vec<Result<Streamed<S>, IngestError>>, IngestError>,
}

/// A sink the cleaner writes to while the caller keeps a handle to take it back at the end
/// ([`Cleaner::finish`] consumes the cleaner and its sink).
struct Shared<S>(Rc<RefCell<S>>);

impl<S: TraceSink> TraceSink for Shared<S> {
    fn point(&mut self, p: TracePoint) {
        self.0.borrow_mut().point(p);
    }
}

/// One track of a file being streamed: its cleaner (or why it has none) and its sink.
struct Slot<S: TraceSink> {
    track: usize,
    /// Fixes the reader gave for it.
    fixes: usize,
    state: Result<Live<S>, IngestError>,
}

/// A track's cleaner and the caller's handle on its sink.
type Live<S> = (Cleaner<Shared<S>>, Rc<RefCell<S>>);

/// Reads, cleans and hands out one file's traces sample by sample, in memory bounded by the
/// cleaners' look-ahead whatever the file's size: CSV, GPX and NMEA are parsed as they stream,
/// each track going through its own [`Cleaner`] into a sink that `open` makes when the track
/// first appears. ULog and MCAP are read as [`read_path`] reads them, then cleaned into sinks.
///
/// Outcomes (reports, errors, track names) are those of [`ingest_path`]. A fleet CSV whose rows
/// of one vehicle are not in time order is read whole instead, since its rows must be sorted
/// first; so is a file that gives no fix (to give the reader's own reason).
pub fn stream_path<S: TraceSink>(
    path: &Path,
    read: &ReadOptions,
    clean_opts: &CleanOptions,
    open: &mut dyn FnMut() -> Result<S, IngestError>,
) -> StreamOutcome<S> {
    let outcome = |format, tracks| StreamOutcome {
        path: path.to_path_buf(),
        format,
        tracks,
    };
    let whole = |open: &mut dyn FnMut() -> Result<S, IngestError>| match read_path(path, read) {
        Err(e) => outcome(None, Err(e)),
        Ok((format, tracks)) => {
            let origin = path.display().to_string();
            let out = tracks
                .iter()
                .map(|t| {
                    let sink = open()?;
                    clean_into(t, clean_opts, sink).map(|(report, sink)| Streamed {
                        part: part_of(&t.name, &origin),
                        sink,
                        report,
                    })
                })
                .collect();
            outcome(Some(format), Ok(out))
        }
    };
    let (format, head, file) = match sniff(path, read) {
        Ok(x) => x,
        Err(e) => return outcome(None, Err(e)),
    };
    if crate::detect::utf16_bom(&head).is_some() {
        // The streaming readers take UTF-8: decoded whole.
        return whole(open);
    }
    let origin = path.display().to_string();
    let input = std::io::Cursor::new(head).chain(file);
    let streamed = match format {
        Format::Csv => match crate::CsvFixes::new(input, &origin, &read.csv) {
            Err(e) => return outcome(Some(format), Err(e)),
            Ok(rdr) => stream_csv(rdr, &origin, clean_opts, open),
        },
        Format::Gpx => {
            let rdr = crate::GpxFixes::new(BufReader::with_capacity(1 << 16, input), &origin);
            stream_gpx(rdr, &origin, clean_opts, open)
        }
        Format::Nmea => {
            let rdr = crate::NmeaFixes::new(BufReader::with_capacity(1 << 16, input), &origin);
            stream_nmea(rdr, &origin, clean_opts, open)
        }
        Format::Ulog | Format::Mcap => return whole(open),
    };
    match streamed {
        Some(tracks) => outcome(Some(format), tracks),
        None => whole(open),
    }
}

/// The format of `path` and its first 8 KiB, with the file positioned after them.
fn sniff(path: &Path, read: &ReadOptions) -> Result<(Format, Vec<u8>, File), IngestError> {
    let io = |source| IngestError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io)?;
    let mut head = Vec::new();
    file.by_ref()
        .take(8192)
        .read_to_end(&mut head)
        .map_err(io)?;
    let format = read.format.unwrap_or_else(|| detect(path, &head));
    Ok((format, head, file))
}

/// A file's tracks, or `None` when the file must be read whole instead.
type Tracks<S> = Option<Result<Vec<Result<Streamed<S>, IngestError>>, IngestError>>;

/// Fixes read on a thread of their own and handed to `consume` on this one in batches, so that
/// parsing and cleaning run side by side (each about half of a CSV ingest's work); the reader
/// comes back when `consume` is done, with its warnings and track names. Batches are few and
/// bounded (the channel holds four), so memory stays independent of the file.
fn pipelined<I, T>(rdr: I, consume: impl FnOnce(&mut dyn Iterator<Item = I::Item>) -> T) -> (I, T)
where
    I: Iterator + Send,
    I::Item: Send,
{
    const BATCH: usize = 2048;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<I::Item>>(4);
        let reader = scope.spawn(move || {
            let mut rdr = rdr;
            loop {
                let batch: Vec<I::Item> = rdr.by_ref().take(BATCH).collect();
                let end = batch.len() < BATCH;
                // A closed channel: the consumer stopped early (an error, or a fleet file that
                // must be sorted first); what is left of the file is not wanted.
                if batch.is_empty() || tx.send(batch).is_err() || end {
                    return rdr;
                }
            }
        });
        let out = consume(&mut rx.iter().flatten());
        drop(rx);
        let rdr = reader
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (rdr, out)
    })
}

/// Feeds track fixes to one cleaner per track. `sorted` asks that each track's fixes come in
/// time order; `None` when one does not.
fn feed<S: TraceSink>(
    fixes: &mut dyn Iterator<Item = Result<TrackFix, IngestError>>,
    clean_opts: &CleanOptions,
    open: &mut dyn FnMut() -> Result<S, IngestError>,
    sorted: &dyn Fn() -> bool,
) -> Option<Result<Vec<Slot<S>>, IngestError>> {
    let mut slots: Vec<Slot<S>> = Vec::new();
    // Track index → slot, and the last fix time of each track.
    let mut index: Vec<Option<(usize, f64)>> = Vec::new();
    for tf in fixes {
        let tf = match tf {
            Ok(tf) => tf,
            Err(e) => return Some(Err(e)),
        };
        if index.len() <= tf.track {
            index.resize(tf.track + 1, None);
        }
        let entry = &mut index[tf.track];
        let (i, last) = entry.get_or_insert_with(|| {
            let state = open().and_then(|s| {
                let rc = Rc::new(RefCell::new(s));
                Cleaner::new(clean_opts, Shared(Rc::clone(&rc))).map(|c| (c, rc))
            });
            slots.push(Slot {
                track: tf.track,
                fixes: 0,
                state,
            });
            (slots.len() - 1, f64::NEG_INFINITY)
        });
        if tf.fix.time_s < *last && sorted() {
            return None;
        }
        *last = tf.fix.time_s;
        if let Some(s) = slots.get_mut(*i) {
            s.fixes += 1;
            if let Ok((c, _)) = s.state.as_mut() {
                c.push(&tf.fix);
            }
        }
    }
    if slots.is_empty() {
        return None;
    }
    slots.sort_by_key(|s| s.track);
    Some(Ok(slots))
}

/// Finishes one slot's cleaner as [`clean`] would: the track's name and warnings in the report
/// and in its error.
fn finish<S: TraceSink>(
    slot: Slot<S>,
    name: &str,
    origin: &str,
    mut warnings: Vec<String>,
) -> Result<Streamed<S>, IngestError> {
    let (cleaner, rc) = slot.state?;
    let mut report = cleaner.finish().map_err(|e| named(e, name))?;
    report.name = name.to_string();
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    // The cleaner, the only other holder, is gone by now.
    let sink = Rc::try_unwrap(rc)
        .map_err(|_| IngestError::Format {
            origin: name.to_string(),
            message: "internal: a trace sink is still in use after cleaning".into(),
        })?
        .into_inner();
    Ok(Streamed {
        part: part_of(name, origin),
        sink,
        report,
    })
}

fn stream_csv<R: Read + Send, S: TraceSink>(
    rdr: crate::CsvFixes<R>,
    origin: &str,
    clean_opts: &CleanOptions,
    open: &mut dyn FnMut() -> Result<S, IngestError>,
) -> Tracks<S> {
    let sorted = rdr.has_vehicle_column();
    let (rdr, slots) = pipelined(rdr, |fixes| feed(fixes, clean_opts, open, &|| sorted));
    let slots = match slots? {
        Ok(s) => s,
        Err(e) => return Some(Err(e)),
    };
    let warnings: Vec<String> = rdr
        .warnings()
        .iter()
        .map(|w| format!("{origin}: {w}"))
        .collect();
    let alone = rdr.is_dashcam() && slots.len() == 1;
    Some(Ok(slots
        .into_iter()
        .map(|s| {
            let name = if alone {
                origin.to_string()
            } else {
                rdr.track_name(s.track).to_string()
            };
            finish(s, &name, origin, warnings.clone())
        })
        .collect()))
}

fn stream_gpx<R: BufRead + Send, S: TraceSink>(
    rdr: crate::GpxFixes<R>,
    origin: &str,
    clean_opts: &CleanOptions,
    open: &mut dyn FnMut() -> Result<S, IngestError>,
) -> Tracks<S> {
    let (rdr, slots) = pipelined(rdr, |fixes| feed(fixes, clean_opts, open, &|| false));
    let slots = match slots? {
        Ok(s) => s,
        Err(e) => return Some(Err(e)),
    };
    let many = slots.len() > 1;
    Some(Ok(slots
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            // Numbered among the tracks that have fixes, as `read_gpx` numbers them.
            let label = rdr.track_label(s.track);
            let name = match (many, label.is_empty()) {
                (false, _) => origin.to_string(),
                (true, true) => format!("{origin} track {}", i + 1),
                (true, false) => format!("{origin} track {} ({label})", i + 1),
            };
            let mut warnings = rdr.warnings().to_vec();
            let u = rdr.untimed(s.track);
            if u > 0 {
                warnings.push(format!(
                    "{origin}: {u} of the track's {} points have no <time> (untimed) and are left out",
                    u + s.fixes
                ));
            }
            finish(s, &name, origin, warnings)
        })
        .collect()))
}

fn stream_nmea<R: BufRead + Send, S: TraceSink>(
    rdr: crate::NmeaFixes<R>,
    origin: &str,
    clean_opts: &CleanOptions,
    open: &mut dyn FnMut() -> Result<S, IngestError>,
) -> Tracks<S> {
    let (rdr, slots) = pipelined(rdr, |fixes| feed(fixes, clean_opts, open, &|| false));
    let slots = match slots? {
        Ok(s) => s,
        Err(e) => return Some(Err(e)),
    };
    let warnings = rdr.warnings().to_vec();
    Some(Ok(slots
        .into_iter()
        .map(|s| finish(s, origin, origin, warnings.clone()))
        .collect()))
}

/// Cleans a whole track into `sink`, as [`clean`] does into a trace.
fn clean_into<S: TraceSink>(
    t: &Track,
    o: &CleanOptions,
    sink: S,
) -> Result<(CleanReport, S), IngestError> {
    let rc = Rc::new(RefCell::new(sink));
    let mut c = Cleaner::new(o, Shared(Rc::clone(&rc)))?;
    for f in &t.fixes {
        c.push(f);
    }
    let slot = Slot {
        track: 0,
        fixes: t.fixes.len(),
        state: Ok((c, rc)),
    };
    let s = finish(slot, &t.name, "", t.warnings.clone())?;
    Ok((s.report, s.sink))
}

/// A cleaning error names the track.
fn named(e: IngestError, name: &str) -> IngestError {
    match e {
        IngestError::Unusable { message, .. } => IngestError::Unusable {
            origin: name.to_string(),
            message,
        },
        e => e,
    }
}

/// The part of a track name after its file name: `f.csv vehicle 2205` → `vehicle 2205`.
fn part_of(name: &str, origin: &str) -> String {
    name.strip_prefix(origin)
        .unwrap_or(name)
        .trim_start_matches([' ', ':'])
        .trim_end()
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default)]
    struct Points(Vec<TracePoint>);

    impl TraceSink for Points {
        fn point(&mut self, p: TracePoint) {
            self.0.push(p);
        }
    }

    /// A file in the system's temporary folder, removed when dropped.
    struct TempPath(PathBuf);

    impl Drop for TempPath {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    fn temp(name: &str, content: &str) -> TempPath {
        let p = std::env::temp_dir().join(format!("drivecycle-{}-{name}", std::process::id()));
        std::fs::write(&p, content).unwrap();
        TempPath(p)
    }

    /// Streaming must give what the whole-file path gives: same traces, reports and names.
    fn same_as_whole(path: &Path) -> usize {
        let (read, o) = (ReadOptions::default(), CleanOptions::default());
        let whole = ingest_path(path, &read, &o);
        let mut open = || Ok(Points::default());
        let streamed = stream_path(path, &read, &o, &mut open);
        assert_eq!(whole.format, streamed.format);
        let (w, s) = (whole.tracks.unwrap(), streamed.tracks.unwrap());
        assert_eq!(w.len(), s.len());
        for (w, s) in w.iter().zip(&s) {
            let (w, s) = (w.as_ref().unwrap(), s.as_ref().unwrap());
            assert_eq!(w.part, s.part);
            assert_eq!(w.trace.points, s.sink.0);
            assert_eq!(
                serde_json::to_value(&w.report).unwrap(),
                serde_json::to_value(&s.report).unwrap()
            );
        }
        s.len()
    }

    fn gpx_track(name: &str, t0: u32, lat0: f64) -> String {
        let mut s = format!("<trk><name>{name}</name><trkseg>");
        for i in 0..60 {
            // 10 m north a second: 36 km/h.
            s += &format!(
                r#"<trkpt lat="{:.7}" lon="8.0"><time>2024-05-01T10:{:02}:{:02}Z</time></trkpt>"#,
                lat0 + 10.0 * f64::from(i) / 111_195.0,
                t0 + i / 60,
                i % 60
            );
        }
        s + "<trkpt lat=\"47\" lon=\"8\"></trkpt></trkseg></trk>"
    }

    #[test]
    fn streaming_gpx_with_two_tracks_equals_the_whole_file_path() {
        let gpx = format!(
            r#"<?xml version="1.0"?><gpx version="1.1" creator="t">{}<trk></trk>{}</gpx>"#,
            gpx_track("morning", 0, 47.0),
            gpx_track("", 5, 47.1)
        );
        let f = temp("two.gpx", &gpx);
        assert_eq!(same_as_whole(&f.0), 2);
    }

    #[test]
    fn streaming_nmea_and_csv_equal_the_whole_file_path() {
        let mut csv = String::from("time,lat,lon,speed_kmh\n");
        for i in 0..100 {
            csv += &format!(
                "{},{:.7},8.0,36\n",
                1000 + i,
                47.0 + 10.0 * f64::from(i) / 111_195.0
            );
        }
        let f = temp("one.csv", &csv);
        assert_eq!(same_as_whole(&f.0), 1);
        // RMC sentences 1 s apart heading south at 10 knots, each with its XOR checksum.
        let mut nmea = String::new();
        for i in 0..30 {
            let body = format!(
                "GPRMC,0329{:02}.000,A,{:.4},N,08807.3033,W,10.0,180.0,070804,,",
                10 + i,
                4231.8291 - 0.0833 * f64::from(i) / 60.0
            );
            let sum = body.bytes().fold(0u8, |a, b| a ^ b);
            nmea += &format!("${body}*{sum:02X}\n");
        }
        let f = temp("n.nmea", &nmea);
        assert_eq!(same_as_whole(&f.0), 1);
    }

    #[test]
    fn a_utf16_file_reads_as_its_utf8_text_with_a_warning() {
        let mut csv = String::from("time,lat,lon,speed_kmh\r\n");
        for i in 0..20 {
            csv += &format!(
                "{},{:.7},8.0,36\r\n",
                1000 + i,
                47.0 + 10.0 * f64::from(i) / 111_195.0
            );
        }
        let utf8 = temp("u8.csv", &csv);
        let utf16 = temp("u16.csv", "");
        let mut b = vec![0xFF, 0xFE];
        b.extend(csv.encode_utf16().flat_map(u16::to_le_bytes));
        std::fs::write(&utf16.0, b).unwrap();
        let (read, o) = (ReadOptions::default(), CleanOptions::default());
        let plain = ingest_path(&utf8.0, &read, &o).tracks.unwrap();
        let wide = ingest_path(&utf16.0, &read, &o).tracks.unwrap();
        let (plain, wide) = (plain[0].as_ref().unwrap(), wide[0].as_ref().unwrap());
        assert_eq!(plain.trace.points, wide.trace.points);
        let origin = utf16.0.display().to_string();
        assert_eq!(
            wide.report.warnings.first(),
            Some(&format!("{origin}: UTF-16LE text, read as UTF-8"))
        );
        // Streamed, it is read whole, to the same trace.
        assert_eq!(same_as_whole(&utf16.0), 1);
    }

    #[test]
    fn a_file_without_fixes_gives_the_readers_reason() {
        let f = temp("empty.csv", "time,lat,lon\n");
        let mut open = || Ok(Points::default());
        let o = stream_path(
            &f.0,
            &ReadOptions::default(),
            &CleanOptions::default(),
            &mut open,
        );
        let e = o.tracks.unwrap_err().to_string();
        assert!(e.contains("header but no rows"), "{e}");
    }
}
