//! PX4 ULog: a reader that survives damage, a writer, and pyulog's output formats.
//!
//! The layers, from the bottom:
//! - [`Decoder`]: a sans-I/O state machine. It is handed bytes and yields the next
//!   [`Event`] (header, message, damage) or asks for more. Data of topics the caller did not
//!   select is skipped by message id without being decoded.
//! - [`SliceReader`] (a file in memory, or a memory map the caller made) and [`StreamReader`]
//!   (any `Read`, bounded buffer): [`Item`]s with typed [`Message`]s.
//! - [`Ulog`]: the whole file in memory, as pyulog's `ULog` object holds it.
//! - [`Writer`]: writes ULog files that this reader and pyulog read back.
//!
//! - [`pyfmt`]: what pyulog's `ulog_info`, `ulog_params`, `ulog_messages` and `ulog2csv` print,
//!   byte for byte.
//!
//! The crate forbids `unsafe`, so it does not map files itself: a caller that wants a memory
//! map makes one (memmap2) and hands the reader a byte slice.
//!
//! ```
//! use std::collections::HashMap;
//! use drivecycle_ulog::{Format, Layout, Ulog, Writer};
//!
//! // Write a log with one topic of two samples, then read it back.
//! let def = "speed:uint64_t timestamp;float speed_m_s;";
//! let f = Format::parse(def.as_bytes())?;
//! let layout = Layout::flatten("speed", &HashMap::from([(f.name.clone(), f)]))?;
//! let mut w = Writer::new(Vec::new(), 0)?;
//! w.format_text(def)?;
//! w.add_logged(0, 0, "speed")?;
//! for (t, v) in [(1_000_000u64, 2.5f64), (2_000_000, 3.0)] {
//!     let mut row = vec![0u8; layout.size];
//!     layout.set_u64(&mut row, "timestamp", t);
//!     layout.set(&mut row, "speed_m_s", v);
//!     w.data(0, &row)?;
//! }
//! let bytes = w.finish()?;
//!
//! let log = Ulog::parse(&bytes, "example.ulg")?;
//! let d = log.dataset("speed", 0).ok_or("the topic is missing")?;
//! assert_eq!(d.timestamps().collect::<Vec<_>>(), [1_000_000, 2_000_000]);
//! assert_eq!(d.column_f64("speed_m_s"), Some(vec![2.5, 3.0]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

mod columns;
mod decoder;
mod error;
#[cfg(feature = "px4-events")]
mod events;
mod format;
#[cfg(feature = "json")]
pub mod json;
mod log;
mod message;
pub mod pyfmt;
mod reader;
pub mod table;
pub mod text;
mod types;
mod writer;

pub use columns::Column;
pub use decoder::{
    Damage, DamageKind, DamageReport, DecodeError, Decoder, Event, RawMessage, Step, Subscription,
    TopicFilter,
};
pub use error::UlogError;
#[cfg(feature = "px4-events")]
pub use events::{px4_events, EventParser, LoggedEvent};
pub use format::{Field, Format, FormatField, Layout};
pub use log::{ChangedParameter, Dataset, Dropout, LoggedMessage, ReadOptions, Ulog};
pub use message::{kind, log_level_name, FileHeader, FlagBits, Message, MAGIC, SYNC_MAGIC};
pub use reader::{materialize, Item, SliceReader, StreamReader};
pub use types::{BaseType, InfoValue, Value};
pub use writer::Writer;

/// The README's examples, compiled as doctests so they stay true.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
