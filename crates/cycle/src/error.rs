use std::path::PathBuf;

/// Everything that can go wrong loading or checking a cycle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CycleError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A row of a cycle CSV could not be parsed.
    #[error("{origin}: line {line}: {message}")]
    Parse {
        /// File path or bundled name.
        origin: String,
        /// 1-based line number in the file.
        line: u64,
        /// What was expected.
        message: String,
    },
    /// A trace CSV that does not follow the trace schema (names the file, line and column).
    #[error(transparent)]
    Trace(#[from] drivecycle_trace::TraceError),
    /// One cycle was asked for but the trace holds several segments: the time between them is
    /// silence, not driving, so they cannot be one cycle.
    #[error(
        "{origin}: holds {segments} segments (the time between segments is not driving); \
         a cycle is one segment"
    )]
    Segments {
        /// File path or trace name.
        origin: String,
        /// How many segments it holds.
        segments: usize,
    },
    /// The values parse but do not make a drive cycle.
    #[error("{origin}: {message}")]
    Invalid {
        /// File path or bundled name.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// An option value (threshold, bin, weight, count) is out of range.
    #[error("{message}")]
    Options {
        /// What is wrong and what was expected.
        message: String,
    },
    /// The input is valid but cannot give the result asked for (a trace that never moves, a
    /// population without usable micro-trips, or one shorter than the target).
    #[error("{origin}: {message}")]
    Degenerate {
        /// The trace, population or cycle concerned.
        origin: String,
        /// What is missing and what would help.
        message: String,
    },
    /// A name that is neither a bundled cycle nor an existing file.
    #[error("no bundled cycle or file named `{name}`; bundled cycles are: {known}")]
    Unknown {
        /// The name given.
        name: String,
        /// The bundled names, comma separated.
        known: String,
    },
    /// The statistics of one of several cycles could not be computed.
    #[error("statistics of {name}")]
    Of {
        /// The cycle's name.
        name: String,
        /// Why.
        source: Box<CycleError>,
    },
}
