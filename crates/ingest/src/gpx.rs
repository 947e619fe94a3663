//! GPX 1.0 and 1.1 tracks.
//!
//! A small reader over `quick-xml` rather than the `gpx` crate: `gpx` 0.10 reads `<speed>` only in
//! GPX 1.0 and throws `<extensions>` away, so the speed that GPX 1.1 loggers write there (Garmin
//! `gpxtpx:speed`, OsmAnd `<speed>`) would be lost, and its errors carry no line number. Here every
//! `<trk>` is one track (its `<trkseg>`s joined: a segment break is just a gap to the cleaner), and
//! a point's speed is a `<speed>` child or any `…:speed` inside its `<extensions>`, in m/s.

use std::io::BufRead;

use quick_xml::errors::{Error as XmlError, SyntaxError};
use quick_xml::events::{BytesStart, BytesText, Event};
use quick_xml::Reader;

use crate::gpscsv::parse_time_cell;
use crate::{Fix, IngestError, Track, TrackFix};

/// What the text inside the current element means for the current point.
#[derive(Clone, Copy, PartialEq)]
enum Slot {
    Ele,
    Time,
    Speed,
    Course,
    Fix,
    Hdop,
    Sat,
    Name,
}

/// Element nesting kept at most (a deeper file is not a GPX a logger wrote).
const MAX_DEPTH: usize = 256;

/// Streaming GPX reader: an iterator of timed [`TrackFix`]es, one per `<trkpt>` with a
/// `<time>`, in file order; `track` counts the file's `<trk>` elements from 0.
///
/// A pull iterator for the same reasons as [`crate::CsvFixes`]. Memory: quick-xml's event
/// buffer, the element stack and the point being read; nothing grows with the file but the
/// list of track labels. Points without a `<time>` are counted ([`GpxFixes::untimed`]) and left
/// out: a time–speed trace cannot place them. A file cut short ends the iteration after the
/// last complete point, with a note in [`GpxFixes::warnings`].
pub struct GpxFixes<R: BufRead> {
    r: Reader<R>,
    buf: Vec<u8>,
    origin: String,
    /// The line the next event starts on.
    line: u64,
    stack: Vec<String>,
    in_trk: bool,
    point: Option<(Fix, u64)>,
    slot: Option<Slot>,
    saw_gpx: bool,
    labels: Vec<String>,
    points: Vec<usize>,
    untimed: Vec<usize>,
    n_wpt: usize,
    n_rtept: usize,
    warnings: Vec<String>,
    done: bool,
    eof: bool,
}

impl<R: BufRead> GpxFixes<R> {
    /// A reader over `input`; `origin` names it in errors.
    pub fn new(input: R, origin: &str) -> Self {
        let mut r = Reader::from_reader(input);
        // Whitespace text is kept so that every line break passes through an event.
        r.config_mut().trim_text(false);
        GpxFixes {
            r,
            buf: Vec::new(),
            origin: origin.to_string(),
            line: 1,
            stack: Vec::new(),
            in_trk: false,
            point: None,
            slot: None,
            saw_gpx: false,
            labels: Vec::new(),
            points: Vec::new(),
            untimed: Vec::new(),
            n_wpt: 0,
            n_rtept: 0,
            warnings: Vec::new(),
            done: false,
            eof: false,
        }
    }

    /// The `<name>` of `<trk>` number `i` (empty when it has none).
    pub fn track_label(&self, i: usize) -> &str {
        self.labels.get(i).map_or("", String::as_str)
    }

    /// `<trk>` elements seen so far.
    pub fn track_count(&self) -> usize {
        self.labels.len()
    }

    /// Points without a `<time>` in track `i`, left out.
    pub fn untimed(&self, i: usize) -> usize {
        self.untimed.get(i).copied().unwrap_or(0)
    }

    /// Damage the reader met and recovered from (a file cut short).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn err(&self, line: u64, column: Option<String>, message: String) -> IngestError {
        IngestError::Text {
            origin: self.origin.clone(),
            line,
            column,
            message,
        }
    }

    /// A finished point: handed out when timed, counted when not.
    fn finish_point(&mut self, p: Fix) -> Option<TrackFix> {
        let track = self.labels.len().checked_sub(1)?;
        if p.time_s.is_nan() {
            if let Some(n) = self.untimed.get_mut(track) {
                *n += 1;
            }
            return None;
        }
        if let Some(n) = self.points.get_mut(track) {
            *n += 1;
        }
        Some(TrackFix { track, fix: p })
    }

    fn end_of_file(&mut self) -> Option<Result<TrackFix, IngestError>> {
        self.done = true;
        if !self.saw_gpx {
            return Some(Err(IngestError::Format {
                origin: self.origin.clone(),
                message: "XML without a <gpx> element: not a GPX file".into(),
            }));
        }
        if let Some(open) = self.stack.last() {
            self.cut(format!("the file ends inside <{open}>"));
        }
        None
    }

    /// A logger that died mid-write: keep the complete points read so far.
    fn cut(&mut self, what: String) {
        let partial = if self.point.take().is_some() {
            " (the point it was writing is left out)"
        } else {
            ""
        };
        self.warnings.push(format!(
            "{}: line {}: {what} (truncated?); the {} complete points before it are kept{partial}",
            self.origin,
            self.line,
            self.points.iter().sum::<usize>()
        ));
    }

    fn step(&mut self) -> Result<Option<TrackFix>, IngestError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = self.step_with(&mut buf);
        self.buf = buf;
        r
    }

    fn step_with(&mut self, buf: &mut Vec<u8>) -> Result<Option<TrackFix>, IngestError> {
        let line = self.line;
        let ev = match self.r.read_event_into(buf) {
            Ok(ev) => ev,
            // Unclosed constructs are only ever reported at the end of the input.
            Err(XmlError::Syntax(
                e @ (SyntaxError::UnclosedTag
                | SyntaxError::UnclosedSingleQuotedAttributeValue
                | SyntaxError::UnclosedDoubleQuotedAttributeValue
                | SyntaxError::UnclosedComment
                | SyntaxError::UnclosedCData
                | SyntaxError::UnclosedPI
                | SyntaxError::UnclosedXmlDecl
                | SyntaxError::UnclosedDoctype),
            )) if self.saw_gpx => {
                self.cut(format!("the file ends in the middle of markup ({e})"));
                self.done = true;
                return Ok(None);
            }
            Err(e) => return Err(self.err(line, None, format!("XML is broken here: {e}"))),
        };
        let raw: &[u8] = match &ev {
            Event::Start(e) | Event::Empty(e) => e.as_ref(),
            Event::End(e) => e.as_ref(),
            Event::Text(e) => e.as_ref(),
            Event::CData(e) => e.as_ref(),
            Event::Comment(e) => e.as_ref(),
            Event::PI(e) => e.as_ref(),
            Event::Decl(e) => e.as_ref(),
            Event::DocType(e) => e.as_ref(),
            _ => &[],
        };
        self.line += memchr::memchr_iter(b'\n', raw).count() as u64;
        match ev {
            Event::Start(ref e) => self.start_element(e, false, line),
            Event::Empty(ref e) => self.start_element(e, true, line),
            Event::Text(t) => self.text(&t, line),
            Event::End(e) => Ok(self.end_element(e.local_name().as_ref())),
            Event::Eof => {
                self.done = true;
                self.eof = true;
                Ok(None)
            }
            _ => Ok(None),
        }
    }

    /// A start (or empty) element: a track, a point, or a point's field.
    fn start_element(
        &mut self,
        e: &BytesStart,
        empty: bool,
        line: u64,
    ) -> Result<Option<TrackFix>, IngestError> {
        let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let mut out = None;
        match name.as_str() {
            "gpx" => self.saw_gpx = true,
            "trk" => {
                self.in_trk = true;
                self.labels.push(String::new());
                self.points.push(0);
                self.untimed.push(0);
            }
            "trkpt" if self.in_trk => {
                let (lat, lon) = lat_lon(e).map_err(|(a, m)| self.err(line, Some(a), m))?;
                let f = Fix {
                    lat_deg: lat,
                    lon_deg: lon,
                    time_s: f64::NAN,
                    ..Fix::default()
                };
                if empty {
                    out = self.finish_point(f);
                } else {
                    self.point = Some((f, line));
                }
            }
            "wpt" => self.n_wpt += 1,
            "rtept" => self.n_rtept += 1,
            _ => {}
        }
        if !empty {
            self.slot = match (self.point.is_some(), name.as_str()) {
                (true, "ele") => Some(Slot::Ele),
                (true, "time") => Some(Slot::Time),
                (true, "speed") => Some(Slot::Speed),
                (true, "course") => Some(Slot::Course),
                (true, "fix") => Some(Slot::Fix),
                (true, "hdop") => Some(Slot::Hdop),
                (true, "sat") => Some(Slot::Sat),
                (false, "name") if self.in_trk && self.stack.last().is_some_and(|s| s == "trk") => {
                    Some(Slot::Name)
                }
                _ => None,
            };
            if self.stack.len() >= MAX_DEPTH {
                return Err(self.err(
                    line,
                    None,
                    format!("elements nested deeper than {MAX_DEPTH}"),
                ));
            }
            self.stack.push(name);
        }
        Ok(out)
    }

    /// Text inside the element the last start opened: a point's field or a track's name.
    fn text(&mut self, t: &BytesText, line: u64) -> Result<Option<TrackFix>, IngestError> {
        let Some(s) = self.slot else { return Ok(None) };
        let v = t
            .decode()
            .map_err(|e| self.err(line, None, format!("bad text: {e}")))?;
        let v = v.trim();
        if s == Slot::Name {
            if let Some(l) = self.labels.last_mut() {
                l.push_str(v);
            }
            return Ok(None);
        }
        let elem = self.stack.last().cloned();
        let err = |m: String| IngestError::Text {
            origin: self.origin.clone(),
            line,
            column: elem.clone(),
            message: m,
        };
        let Some((p, _)) = self.point.as_mut() else {
            return Ok(None);
        };
        let number = || {
            v.parse::<f64>()
                .map_err(|_| err(format!("`{v}` is not a number")))
        };
        match s {
            Slot::Ele => p.alt_m = Some(number()?),
            Slot::Speed => p.speed_mps = Some(number()?),
            Slot::Course => p.course_deg = Some(number()?),
            Slot::Hdop => p.hdop = Some(number()?),
            Slot::Sat => p.satellites = Some(number()?.clamp(0.0, 65535.0) as u16),
            Slot::Fix => {
                p.fix_type = Some(match v {
                    "none" => 0,
                    "2d" => 2,
                    "3d" | "pps" => 3,
                    "dgps" => 4,
                    _ => {
                        return Err(err(format!(
                            "`{v}` is not a GPX fix (none, 2d, 3d, dgps, pps)"
                        )))
                    }
                })
            }
            Slot::Time => {
                let (t, utc) = parse_time_cell(v).map_err(err)?;
                p.time_s = t;
                p.utc_s = utc;
            }
            Slot::Name => {}
        }
        Ok(None)
    }

    /// An end element: a finished point, or the end of a track.
    fn end_element(&mut self, local: &[u8]) -> Option<TrackFix> {
        let name = String::from_utf8_lossy(local).into_owned();
        self.stack.pop();
        self.slot = None;
        match name.as_str() {
            "trkpt" => self.point.take().and_then(|(p, _)| self.finish_point(p)),
            "trk" => {
                self.in_trk = false;
                None
            }
            _ => None,
        }
    }
}

impl<R: BufRead> Iterator for GpxFixes<R> {
    type Item = Result<TrackFix, IngestError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.done {
                return None;
            }
            match self.step() {
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Ok(Some(f)) => return Some(Ok(f)),
                Ok(None) if self.eof => {
                    self.eof = false;
                    return self.end_of_file();
                }
                Ok(None) => {}
            }
        }
    }
}

/// Reads every `<trk>` of a GPX file as one track each.
pub fn read_gpx(data: &[u8], origin: &str) -> Result<Vec<Track>, IngestError> {
    let mut rdr = GpxFixes::new(data, origin);
    let mut tracks: Vec<Track> = Vec::new();
    for tf in rdr.by_ref() {
        let tf = tf?;
        while tracks.len() <= tf.track {
            tracks.push(Track::default());
        }
        tracks[tf.track].fixes.push(tf.fix);
    }
    let n = rdr.track_count();
    while tracks.len() < n {
        tracks.push(Track::default());
    }
    let untimed: usize = (0..n).map(|i| rdr.untimed(i)).sum();
    for (i, t) in tracks.iter_mut().enumerate() {
        t.name = rdr.track_label(i).to_string();
        t.warnings = rdr.warnings().to_vec();
        let u = rdr.untimed(i);
        if u > 0 {
            t.warnings.push(format!(
                "{origin}: {u} of the track's {} points have no <time> (untimed) and are left out",
                u + t.fixes.len()
            ));
        }
    }
    tracks.retain(|t| !t.fixes.is_empty());
    if tracks.is_empty() {
        return Err(IngestError::NoGps {
            origin: origin.to_string(),
            message: if untimed > 0 {
                format!(
                    "the {untimed} <trkpt> in {n} <trk> have no <time>: an untimed track gives no time–speed trace"
                )
            } else {
                format!(
                    "no <trkpt> in {n} <trk>; the file has {} <wpt> and {} <rtept> (routes and waypoints carry no drive)",
                    rdr.n_wpt, rdr.n_rtept
                )
            },
        });
    }
    let many = tracks.len() > 1;
    for (i, t) in tracks.iter_mut().enumerate() {
        let label = std::mem::take(&mut t.name);
        t.name = match (many, label.is_empty()) {
            (false, _) => origin.to_string(),
            (true, true) => format!("{origin} track {}", i + 1),
            (true, false) => format!("{origin} track {} ({label})", i + 1),
        };
    }
    Ok(tracks)
}

fn lat_lon(e: &BytesStart<'_>) -> Result<(f64, f64), (String, String)> {
    let (mut lat, mut lon) = (None, None);
    for a in e.attributes().flatten() {
        let key = a.key.local_name();
        let v = String::from_utf8_lossy(&a.value).trim().to_string();
        let parse = |name: &str| {
            v.parse::<f64>()
                .map_err(|_| (name.to_string(), format!("`{v}` is not a number")))
        };
        match key.as_ref() {
            b"lat" => lat = Some(parse("lat")?),
            b"lon" => lon = Some(parse("lon")?),
            _ => {}
        }
    }
    match (lat, lon) {
        (Some(a), Some(o)) => Ok((a, o)),
        _ => Err((
            "trkpt".into(),
            "a <trkpt> needs both lat and lon attributes".into(),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GPX11: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1"
     xmlns:gpxtpx="http://www.garmin.com/xmlschemas/TrackPointExtension/v2">
  <trk><name>Morning drive</name>
    <trkseg>
      <trkpt lat="47.0" lon="8.0"><ele>400.5</ele><time>2024-05-01T10:00:00Z</time>
        <extensions><gpxtpx:TrackPointExtension><gpxtpx:speed>12.5</gpxtpx:speed></gpxtpx:TrackPointExtension></extensions>
      </trkpt>
    </trkseg>
    <trkseg>
      <trkpt lat="47.001" lon="8.0"><time>2024-05-01T10:00:09.5Z</time><fix>2d</fix><hdop>1.2</hdop><sat>7</sat></trkpt>
    </trkseg>
  </trk>
  <trk><trkseg><trkpt lat="1" lon="2"><time>2024-05-02T00:00:00+02:00</time></trkpt></trkseg></trk>
</gpx>"#;

    #[test]
    fn tracks_segments_and_extension_speed() {
        let t = read_gpx(GPX11.as_bytes(), "a.gpx").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].name, "a.gpx track 1 (Morning drive)");
        assert_eq!(t[0].fixes.len(), 2);
        let (a, b) = (&t[0].fixes[0], &t[0].fixes[1]);
        assert_eq!((a.speed_mps, a.alt_m), (Some(12.5), Some(400.5)));
        assert_eq!(a.utc_s, Some(1_714_557_600.0));
        assert_eq!(b.time_s - a.time_s, 9.5);
        assert_eq!(
            (b.fix_type, b.hdop, b.satellites),
            (Some(2), Some(1.2), Some(7))
        );
        // Midnight at +02:00 is 22:00 UTC the day before: 2024-05-01T22:00:00Z.
        assert_eq!(t[1].fixes[0].utc_s, Some(1_714_600_800.0));
    }

    #[test]
    fn broken_xml_names_the_line() {
        let bad = GPX11.replace("</trkseg>\n    <trkseg>", "</trkseg>\n    </trkpt>");
        let e = read_gpx(bad.as_bytes(), "a.gpx").unwrap_err().to_string();
        assert!(e.starts_with("a.gpx: line 10: XML is broken here"), "{e}");
        let bad = GPX11.replace("lat=\"47.001\"", "lat=\"4x\"");
        let e = read_gpx(bad.as_bytes(), "a.gpx").unwrap_err().to_string();
        assert!(
            e.contains("line 11, column `lat`: `4x` is not a number"),
            "{e}"
        );
    }

    #[test]
    fn truncated_file_keeps_what_was_read() {
        let cut = &GPX11[..GPX11.find("<trkseg>\n      <trkpt lat=\"47.001\"").unwrap()];
        let t = read_gpx(cut.as_bytes(), "a.gpx").unwrap();
        assert_eq!(t[0].fixes.len(), 1);
        assert!(
            t[0].warnings[0].contains("ends inside <trk>"),
            "{:?}",
            t[0].warnings
        );
    }

    #[test]
    fn waypoints_only_is_no_gps() {
        let s = r#"<gpx version="1.1"><wpt lat="1" lon="2"/></gpx>"#;
        let e = read_gpx(s.as_bytes(), "w.gpx").unwrap_err().to_string();
        assert!(e.contains("1 <wpt>"), "{e}");
    }
}
