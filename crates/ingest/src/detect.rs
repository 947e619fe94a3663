//! Which reader a file needs: by its first bytes, then by its extension.

use std::path::Path;

/// The input formats drivecycle reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// PX4 ULog (`.ulg`).
    Ulog,
    /// MCAP (ROS 2 bags, Foxglove recordings).
    Mcap,
    /// GPX 1.0 / 1.1.
    Gpx,
    /// NMEA 0183 sentences.
    Nmea,
    /// GPS CSV (any header, PX4 `ulog2csv`, 70mai dash cam, AVL feeds).
    Csv,
}

impl Format {
    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Format::Ulog => "ulog",
            Format::Mcap => "mcap",
            Format::Gpx => "gpx",
            Format::Nmea => "nmea",
            Format::Csv => "csv",
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// ULog file magic: `ULog` then 0x01 0x12 0x35.
const ULOG_MAGIC: &[u8] = b"ULog\x01\x12\x35";
/// MCAP file magic.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Extensions a folder scan picks up.
pub const KNOWN_EXTENSIONS: &[&str] = &["ulg", "mcap", "gpx", "nmea", "nma", "csv", "txt", "log"];

/// The format of a file from its first bytes (a few kB are plenty), falling back to the
/// extension, then to CSV.
pub fn detect(path: &Path, head: &[u8]) -> Format {
    if head.starts_with(ULOG_MAGIC) {
        return Format::Ulog;
    }
    if head.starts_with(MCAP_MAGIC) {
        return Format::Mcap;
    }
    if let Some((text, _)) = utf16_text(head) {
        return detect(path, text.as_bytes());
    }
    let text = String::from_utf8_lossy(&head[..head.len().min(8192)]);
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with("<?xml") || t.starts_with("<gpx") {
        return Format::Gpx;
    }
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    if first.is_some_and(is_nmea_sentence) {
        return Format::Nmea;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("ulg") => Format::Ulog,
        Some("mcap") => Format::Mcap,
        Some("gpx") => Format::Gpx,
        Some("nmea") | Some("nma") => Format::Nmea,
        _ => Format::Csv,
    }
}

/// `$GPRMC,…` / `!AIVDM,…`: a talker id and sentence type, then fields. (A 70mai dash-cam `$V02`
/// trip line has no comma, so it stays CSV.)
fn is_nmea_sentence(l: &str) -> bool {
    let b = l.as_bytes();
    b.len() > 7
        && (b[0] == b'$' || b[0] == b'!')
        && b[1..6].iter().all(|c| c.is_ascii_alphanumeric())
        && b[6] == b','
}

/// The UTF-16 encoding whose byte-order mark `data` begins with.
pub fn utf16_bom(data: &[u8]) -> Option<&'static str> {
    match data {
        [0xFF, 0xFE, ..] => Some("UTF-16LE"),
        [0xFE, 0xFF, ..] => Some("UTF-16BE"),
        _ => None,
    }
}

/// The text of UTF-16 bytes that begin with a byte-order mark (Windows tools write GPS logs so),
/// with the encoding's name; `None` for anything else. An odd last byte (a file cut short) and
/// unpaired surrogates become U+FFFD.
pub fn utf16_text(data: &[u8]) -> Option<(String, &'static str)> {
    let name = utf16_bom(data)?;
    let unit: fn([u8; 2]) -> u16 = if name == "UTF-16LE" {
        u16::from_le_bytes
    } else {
        u16::from_be_bytes
    };
    let units = data[2..].chunks(2).map(|c| match c {
        [a, b] => unit([*a, *b]),
        _ => 0xFFFD,
    });
    let text = char::decode_utf16(units)
        .map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER))
        .collect();
    Some((text, name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_wins_over_extension() {
        let p = Path::new("x.txt");
        assert_eq!(detect(p, b"ULog\x01\x12\x35\x01"), Format::Ulog);
        assert_eq!(detect(p, b"\x89MCAP0\r\n"), Format::Mcap);
        assert_eq!(
            detect(p, b"\xef\xbb\xbf<?xml version=\"1.0\"?><gpx"),
            Format::Gpx
        );
        assert_eq!(
            detect(p, b"# receiver log\n$GNRMC,091232.000,A,4813.0535,N"),
            Format::Nmea
        );
        assert_eq!(
            detect(p, b"$V02\n1740170756,A,46.840330,29.463088"),
            Format::Csv
        );
        assert_eq!(detect(Path::new("a.GPX"), b"garbage"), Format::Gpx);
        assert_eq!(detect(Path::new("a.bin"), b"lat,lon,time\n"), Format::Csv);
    }

    /// `text` as UTF-16 with its byte-order mark, little- or big-endian.
    fn utf16(text: &str, le: bool) -> Vec<u8> {
        let mut b = if le {
            vec![0xFF, 0xFE]
        } else {
            vec![0xFE, 0xFF]
        };
        for u in text.encode_utf16() {
            b.extend(if le { u.to_le_bytes() } else { u.to_be_bytes() });
        }
        b
    }

    #[test]
    fn utf16_text_is_decoded_and_detected_by_its_content() {
        // A character outside the BMP (a surrogate pair), as GPSBabel's
        // testsupplementalplane.nmea has in a waypoint name.
        let text = "$GPWPL,3605.441,N,08640.773,W,GC1A37\u{1F601}*57\n";
        for le in [true, false] {
            let b = utf16(text, le);
            let (decoded, name) = utf16_text(&b).unwrap();
            assert_eq!(decoded, text);
            assert_eq!(name, if le { "UTF-16LE" } else { "UTF-16BE" });
            assert_eq!(detect(Path::new("x.txt"), &b), Format::Nmea);
        }
        let gpx = utf16("<?xml version=\"1.0\"?><gpx>", true);
        assert_eq!(detect(Path::new("x.txt"), &gpx), Format::Gpx);
        // A file cut inside a code unit: the odd byte is U+FFFD, the rest kept.
        let mut cut = utf16("ab", true);
        cut.push(0x41);
        assert_eq!(utf16_text(&cut).unwrap().0, "ab\u{FFFD}");
        // UTF-8 (with or without its own mark) is not UTF-16.
        assert!(utf16_text(b"\xef\xbb\xbf<gpx").is_none());
        assert!(utf16_text(b"lat,lon").is_none());
    }
}
