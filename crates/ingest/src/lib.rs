//! GPS log ingest: PX4 ULog, GPS CSV, GPX, NMEA and MCAP into clean time–speed traces.
#![forbid(unsafe_code)]

mod batch;
mod clean;
mod detect;
mod error;
mod fix;
mod gpscsv;
mod gpx;
#[cfg(feature = "mcap")]
mod mcap;
pub mod names;
mod nmea;
mod privacy;
pub mod quality;
mod spread;
mod trace;
pub mod ulog;
#[cfg(feature = "mcap")]
mod ulog_mcap;

pub use batch::{
    expand_inputs, ingest_bytes, ingest_path, ingest_paths, is_log_name, read_bytes, read_path,
    stream_path, Cleaned, FileOutcome, ReadOptions, StreamOutcome, Streamed,
};
pub use clean::{
    clean, clean_distance_true, CappedGaps, CleanOptions, CleanReport, Cleaner, Dropped, Gap,
    GapKind, GapReport, GapTally, ResampleSettings, SegmentReport, SplitNote, SplitReason,
    TraceSink, SCALE_WINDOW,
};
pub use detect::{detect, Format};
pub use error::IngestError;
pub use fix::{Fix, Track, TrackFix};
pub use gpscsv::{
    read_csv, Column, ColumnMap, CsvFixes, CsvOptions, CsvSettings, Field, SpeedUnit,
};
pub use gpx::{read_gpx, GpxFixes};
#[cfg(feature = "mcap")]
pub use mcap::{mcap_to_trace, read_mcap_gps, trace_to_mcap, SeriesId, SeriesWriter};
pub use nmea::{read_nmea, NmeaFixes};
pub use privacy::{
    apply_privacy, Ends, Positions, PositionsKind, PrivacyOptions, PrivacyReport, PrivacySettings,
    SegmentPrivacy, DEFAULT_GRID_M, DEFAULT_RADIUS_M,
};
pub use trace::{Trace, TracePoint};
pub use ulog::{read_ulog_gps, read_ulog_gps_from, Ulog, UlogGpsOptions};
#[cfg(feature = "mcap")]
pub use ulog_mcap::{
    foxglove_log_level, mcap_topic, ros1_name, ulog_to_mcap, McapCompression, McapEncoding,
    UlogMcapOptions, UlogMcapReport, UlogMcapSummary,
};
