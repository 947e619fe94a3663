//! A whole ULog file read into memory: what pyulog's `ULog` object holds.

use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::sync::Arc;

use super::columns::{Block, Column};
use super::decoder::Event;
use super::decoder::{DamageReport, Decoder, TopicFilter};
use super::format::{Field, Format, Layout};
use super::message::kind;
use super::message::{FileHeader, FlagBits, Message};
use super::reader::{materialize, Item, StreamReader};
use super::types::{BaseType, InfoValue, Value};
use crate::UlogError;

/// A parameter change in the data section.
#[derive(Debug, Clone, PartialEq)]
pub struct ChangedParameter {
    /// Log time of the change (the latest data timestamp before it, as pyulog takes it), µs.
    pub timestamp_us: u64,
    /// Name.
    pub name: String,
    /// New value.
    pub value: InfoValue,
}

/// A logged string (`L`, or `C` with a tag).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggedMessage {
    /// Level byte, `'0'` … `'7'`.
    pub level: u8,
    /// Tag of a tagged message.
    pub tag: Option<u16>,
    /// µs.
    pub timestamp_us: u64,
    /// Text.
    pub text: String,
}

/// A dropout: the logger lost data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dropout {
    /// Log time (the latest data timestamp before it), µs.
    pub timestamp_us: u64,
    /// ms.
    pub duration_ms: u16,
}

/// Where a dataset's samples are: copied out of a stream, or found in place in a file held
/// in memory (then only their offsets are kept: no copy, a few bytes per sample).
#[derive(Debug, Clone)]
enum Rows<'a> {
    Owned { bytes: Vec<u8>, n: usize },
    Borrowed { data: &'a [u8], offsets: Vec<usize> },
}

/// All samples of one topic instance, kept as raw payloads (fields decode on access).
#[derive(Debug, Clone)]
pub struct Dataset<'a> {
    /// Topic name.
    pub name: String,
    /// Instance.
    pub multi_id: u8,
    /// Subscription id.
    pub msg_id: u16,
    /// Field layout.
    pub layout: Arc<Layout>,
    rows: Rows<'a>,
}

impl PartialEq for Dataset<'_> {
    fn eq(&self, o: &Self) -> bool {
        self.name == o.name
            && self.multi_id == o.multi_id
            && self.msg_id == o.msg_id
            && self.layout == o.layout
            && self.len() == o.len()
            && self.rows().eq(o.rows())
    }
}

impl<'a> Dataset<'a> {
    fn new(
        name: &str,
        multi_id: u8,
        msg_id: u16,
        layout: Arc<Layout>,
        data: Option<&'a [u8]>,
    ) -> Dataset<'a> {
        Dataset {
            name: name.to_string(),
            multi_id,
            msg_id,
            layout,
            rows: match data {
                Some(data) => Rows::Borrowed {
                    data,
                    offsets: Vec::new(),
                },
                None => Rows::Owned {
                    bytes: Vec::new(),
                    n: 0,
                },
            },
        }
    }

    #[inline]
    fn push(&mut self, payload: &[u8]) {
        match &mut self.rows {
            Rows::Owned { bytes, n } => {
                bytes.extend_from_slice(payload);
                *n += 1;
            }
            Rows::Borrowed { data, offsets } => {
                // The payload lies inside `data` (the decoder hands out slices of it).
                offsets.push(payload.as_ptr() as usize - data.as_ptr() as usize);
            }
        }
    }

    fn reserve(&mut self, samples: usize) {
        match &mut self.rows {
            Rows::Owned { bytes, .. } => bytes.reserve(samples.saturating_mul(self.layout.size)),
            Rows::Borrowed { offsets, .. } => offsets.reserve(samples),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        match &self.rows {
            Rows::Owned { n, .. } => *n,
            Rows::Borrowed { offsets, .. } => offsets.len(),
        }
    }

    /// Bytes of its samples' payloads.
    fn bytes(&self) -> usize {
        self.len().saturating_mul(self.layout.size)
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample `i` as raw bytes.
    pub fn row(&self, i: usize) -> Option<&[u8]> {
        let s = self.layout.size;
        match &self.rows {
            Rows::Owned { bytes, .. } => bytes.get(i * s..(i + 1) * s),
            Rows::Borrowed { data, offsets } => {
                let o = *offsets.get(i)?;
                data.get(o..o + s)
            }
        }
    }

    /// Every sample's raw bytes.
    pub fn rows(&self) -> impl Iterator<Item = &[u8]> + '_ {
        (0..self.len()).map(move |i| self.row(i).unwrap_or_default())
    }

    /// The `timestamp` of every sample, µs.
    pub fn timestamps(&self) -> impl Iterator<Item = u64> + '_ {
        self.rows().map(|r| self.layout.timestamp(r))
    }

    /// Field `name` of every sample.
    pub fn column(&self, name: &str) -> Option<Vec<Value>> {
        let f = self.layout.field(name)?;
        Some(
            self.rows()
                .filter_map(|r| self.layout.value(f, r))
                .collect(),
        )
    }

    /// Field `name` of every sample as `f64`.
    pub fn column_f64(&self, name: &str) -> Option<Vec<f64>> {
        let f = self.layout.field(name)?;
        let mut out = Vec::new();
        self.decode_f64(f, &mut out);
        Some(out)
    }

    /// Appends field `f` of every sample to `out` as `f64` (as [`Value::as_f64`] gives it): the
    /// column decode, one loop per type rather than a type dispatch per value. A sample too
    /// short for the field (never in a sound log) is skipped.
    pub fn decode_f64(&self, f: &Field, out: &mut Vec<f64>) {
        fn run<const N: usize>(
            d: &Dataset<'_>,
            at: usize,
            out: &mut Vec<f64>,
            cv: fn([u8; N]) -> f64,
        ) {
            out.reserve(d.len());
            let s = d.layout.size;
            let end = at + N;
            let mut one = |r: &[u8]| {
                if let Some(b) = r.get(at..end).and_then(|b| <[u8; N]>::try_from(b).ok()) {
                    out.push(cv(b));
                }
            };
            match &d.rows {
                Rows::Owned { bytes, .. } if s > 0 => bytes.chunks_exact(s).for_each(&mut one),
                Rows::Owned { .. } => {}
                Rows::Borrowed { data, offsets } => {
                    for &o in offsets {
                        if let Some(r) = data.get(o..o + s) {
                            one(r);
                        }
                    }
                }
            }
        }
        let at = f.offset;
        match f.ty {
            BaseType::Int8 => run::<1>(self, at, out, |b| i8::from_le_bytes(b) as f64),
            BaseType::UInt8 | BaseType::Char => run::<1>(self, at, out, |b| b[0] as f64),
            BaseType::Bool => run::<1>(self, at, out, |b| b[0] as i8 as f64),
            BaseType::Int16 => run::<2>(self, at, out, |b| i16::from_le_bytes(b) as f64),
            BaseType::UInt16 => run::<2>(self, at, out, |b| u16::from_le_bytes(b) as f64),
            BaseType::Int32 => run::<4>(self, at, out, |b| i32::from_le_bytes(b) as f64),
            BaseType::UInt32 => run::<4>(self, at, out, |b| u32::from_le_bytes(b) as f64),
            BaseType::Int64 => run::<8>(self, at, out, |b| i64::from_le_bytes(b) as f64),
            BaseType::UInt64 => run::<8>(self, at, out, |b| u64::from_le_bytes(b) as f64),
            BaseType::Float => run::<4>(self, at, out, |b| f32::from_le_bytes(b) as f64),
            BaseType::Double => run::<8>(self, at, out, f64::from_le_bytes),
        }
    }

    /// Every field of every sample, one typed [`Column`] per entry of [`Dataset::fields`] (in
    /// that order), each as long as the dataset: the whole topic decoded, as pyulog's `ULog`
    /// holds it in NumPy arrays. Values are the ones [`Layout::value`] gives, bit for bit.
    pub fn columns(&self) -> Vec<Column> {
        let n = self.len();
        let fields = &self.layout.fields;
        let mut cols: Vec<Column> = fields
            .iter()
            .map(|f| Column::with_capacity(f.ty, n))
            .collect();
        let s = self.layout.size;
        // Rows per block: the block's rows stay in L1/L2 while each of their fields is read
        // (a row in a log is its payload plus a header and other topics' messages around it).
        let block = (COLUMN_BLOCK_BYTES / (s + 64)).clamp(16, 4096);
        match &self.rows {
            Rows::Owned { .. } if s == 0 => {}
            Rows::Owned { bytes, .. } => {
                for rows in bytes.chunks(block * s) {
                    for (c, f) in cols.iter_mut().zip(fields) {
                        c.extend_from(Block::Packed { rows, size: s }, f.offset);
                    }
                }
            }
            Rows::Borrowed { data, offsets } => {
                for offsets in offsets.chunks(block) {
                    for (c, f) in cols.iter_mut().zip(fields) {
                        c.extend_from(Block::Scattered { data, offsets }, f.offset);
                    }
                }
            }
        }
        cols
    }

    /// The flattened fields.
    pub fn fields(&self) -> &[Field] {
        &self.layout.fields
    }

    /// The same samples, copied out of the input they point into.
    pub fn into_owned(self) -> Dataset<'static> {
        let rows = match self.rows {
            Rows::Owned { bytes, n } => Rows::Owned { bytes, n },
            Rows::Borrowed { .. } => {
                let mut bytes = Vec::with_capacity(self.len() * self.layout.size);
                for r in (0..self.len()).filter_map(|i| self.row(i)) {
                    bytes.extend_from_slice(r);
                }
                Rows::Owned {
                    n: self.len(),
                    bytes,
                }
            }
        };
        Dataset {
            name: self.name,
            multi_id: self.multi_id,
            msg_id: self.msg_id,
            layout: self.layout,
            rows,
        }
    }
}

/// Bytes of rows [`Dataset::columns`] decodes at a time.
const COLUMN_BLOCK_BYTES: usize = 64 << 10;

/// Bytes of input [`Ulog::columns`] decodes at a time: half an L2 cache (on the 110 MB
/// benchmark log 64 KiB took 40 % more CPU time, 4 MiB 25 % more, one dataset at a time 2.6×).
const COLUMN_WINDOW_BYTES: usize = 256 << 10;

/// Sample bytes above which [`Ulog::columns`] decodes on several threads: below it, starting
/// a thread (tens of µs) costs about what it saves.
pub const PARALLEL_COLUMN_BYTES: usize = 1 << 20;

/// The most threads [`Ulog::columns`] starts: the decode is bound by memory (page faults of
/// the fresh columns, the input's cache misses), which a few cores saturate.
const MAX_COLUMN_THREADS: usize = 4;

/// How to read a log.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Which topics to decode (others are skipped by message id).
    pub topics: TopicFilter,
}

/// A ULog file, read whole. The fields follow pyulog's `ULog` object. Read from memory
/// ([`Ulog::parse`]), its samples stay in the input (`'a`); read from a stream, they are copied.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ulog<'a> {
    /// File name or caller-chosen name.
    pub origin: String,
    /// ULog format version from the header.
    pub file_version: u8,
    /// Header timestamp, µs.
    pub start_timestamp_us: u64,
    /// Largest data timestamp of the decoded topics (or the start), µs.
    pub last_timestamp_us: u64,
    /// Flag bits.
    pub flags: FlagBits,
    /// Info messages: key → (type, value).
    pub info: BTreeMap<String, (String, InfoValue)>,
    /// Multi-info messages: key → (type, values; each value is its continued parts in order).
    pub info_multiple: BTreeMap<String, (String, Vec<Vec<InfoValue>>)>,
    /// Parameters of the definitions section.
    pub initial_parameters: BTreeMap<String, InfoValue>,
    /// Parameter changes in the data section, in file order.
    pub changed_parameters: Vec<ChangedParameter>,
    /// Default parameters by type bit (0: system, 1: current setup).
    pub default_parameters: BTreeMap<u8, BTreeMap<String, InfoValue>>,
    /// Format definitions.
    pub formats: BTreeMap<String, Format>,
    /// Logged strings (`L`).
    pub logged_messages: Vec<LoggedMessage>,
    /// Tagged logged strings (`C`).
    pub tagged_messages: Vec<LoggedMessage>,
    /// Dropouts.
    pub dropouts: Vec<Dropout>,
    /// Sync messages in the data section.
    pub sync_count: u64,
    /// Topic instances with at least one sample, sorted by (name, multi_id).
    pub datasets: Vec<Dataset<'a>>,
    /// pyulog's `file_corruption` flag.
    pub file_corruption: bool,
    /// Everything that was lost.
    pub damage: DamageReport,
    /// Messages read by type byte.
    pub message_counts: BTreeMap<u8, u64>,
    /// Oddities that lost nothing.
    pub warnings: Vec<String>,
}

#[derive(Default)]
struct Builder<'a> {
    log: Ulog<'a>,
    /// The whole input, when samples are kept in place.
    data: Option<&'a [u8]>,
    by_sub: Vec<u32>,
    by_key: HashMap<(String, u8), usize>,
    /// Samples per subscription, when known ahead (big in-memory files): room is reserved
    /// once instead of growing each dataset by doubling.
    expected: Vec<u64>,
}

/// Above this size a first, skip-only pass counts the samples of every topic.
const PRECOUNT_BYTES: usize = 16 << 20;

fn count_samples(data: &[u8], topics: &TopicFilter) -> Vec<u64> {
    let mut dec = Decoder::new(topics.clone());
    let mut counts: Vec<u64> = Vec::new();
    let mut pos = 0;
    loop {
        let mut on_data = |ix: u32, _: &[u8]| {
            let ix = ix as usize;
            if counts.len() <= ix {
                counts.resize(ix + 1, 0);
            }
            counts[ix] += 1;
        };
        match dec.decode_with(data.get(pos..).unwrap_or_default(), true, &mut on_data) {
            Ok(step) if !matches!(step.event, Event::End | Event::NeedMore(_)) => {
                pos += step.consumed
            }
            _ => break,
        }
    }
    counts
}

const NONE: u32 = u32::MAX;

impl<'a> Builder<'a> {
    #[inline]
    fn data(&mut self, sub: u32, payload: &[u8]) {
        let Some(&ix) = self.by_sub.get(sub as usize) else {
            return;
        };
        if let Some(ds) = self.log.datasets.get_mut(ix as usize) {
            let t = ds.layout.timestamp(payload);
            ds.push(payload);
            if t > self.log.last_timestamp_us {
                self.log.last_timestamp_us = t;
            }
        }
    }

    fn item(&mut self, item: Item<'_>, dec: &Decoder) {
        let l = &mut self.log;
        match item {
            Item::Header(FileHeader {
                version,
                timestamp_us,
            }) => {
                l.file_version = version;
                l.start_timestamp_us = timestamp_us;
                l.last_timestamp_us = timestamp_us;
            }
            Item::Damage(_) => {}
            Item::Message {
                data_section,
                sub,
                msg,
                ..
            } => match msg {
                Message::Data { payload, .. } => {
                    if let Some(s) = sub {
                        self.data(s, payload);
                    }
                }
                Message::FlagBits(f) if !data_section => l.flags = f,
                Message::Info {
                    key,
                    type_name,
                    value,
                } => {
                    l.info.insert(key, (type_name, value));
                }
                Message::InfoMultiple {
                    is_continued,
                    key,
                    type_name,
                    value,
                } => match l.info_multiple.get_mut(&key) {
                    Some((_, values)) => match values.last_mut() {
                        Some(last) if is_continued => last.push(value),
                        _ => values.push(vec![value]),
                    },
                    None => {
                        l.info_multiple.insert(key, (type_name, vec![vec![value]]));
                    }
                },
                Message::Parameter { key, value, .. } => {
                    if data_section {
                        l.changed_parameters.push(ChangedParameter {
                            timestamp_us: l.last_timestamp_us,
                            name: key,
                            value,
                        });
                    } else {
                        l.initial_parameters.insert(key, value);
                    }
                }
                Message::ParameterDefault {
                    default_types,
                    key,
                    value,
                    ..
                } => {
                    for bit in 0..8u8 {
                        if default_types & (1 << bit) != 0 {
                            l.default_parameters
                                .entry(bit)
                                .or_default()
                                .insert(key.clone(), value.clone());
                        }
                    }
                }
                Message::AddLogged {
                    multi_id,
                    msg_id,
                    name,
                } => {
                    let Some(six) = sub else { return };
                    let Some(s) = dec.subscription_at(six) else {
                        return;
                    };
                    if self.by_sub.len() <= six as usize {
                        self.by_sub.resize(six as usize + 1, NONE);
                    }
                    if !s.selected {
                        return;
                    }
                    // A topic subscribed again (appended data, a restarted logger) goes on in
                    // the same dataset when its layout is the same.
                    let key = (name.clone(), multi_id);
                    let ix = match self.by_key.get(&key) {
                        Some(&ix) if l.datasets[ix].layout == s.layout => ix,
                        _ => {
                            l.datasets.push(Dataset::new(
                                &name,
                                multi_id,
                                msg_id,
                                s.layout.clone(),
                                self.data,
                            ));
                            let ix = l.datasets.len() - 1;
                            self.by_key.insert(key, ix);
                            ix
                        }
                    };
                    self.by_sub[six as usize] = ix as u32;
                    if let Some(&n) = self.expected.get(six as usize) {
                        l.datasets[ix].reserve(n as usize);
                    }
                }
                Message::Logging {
                    level,
                    timestamp_us,
                    text,
                } if data_section => l.logged_messages.push(LoggedMessage {
                    level,
                    tag: None,
                    timestamp_us,
                    text,
                }),
                Message::LoggingTagged {
                    level,
                    tag,
                    timestamp_us,
                    text,
                } if data_section => l.tagged_messages.push(LoggedMessage {
                    level,
                    tag: Some(tag),
                    timestamp_us,
                    text,
                }),
                Message::Sync if data_section => l.sync_count += 1,
                Message::Dropout { duration_ms } if data_section => l.dropouts.push(Dropout {
                    timestamp_us: l.last_timestamp_us,
                    duration_ms,
                }),
                _ => {}
            },
        }
    }

    /// The log, with the decoder's formats moved into it (the decoder is done).
    fn finish(mut self, dec: &mut Decoder) -> Ulog<'a> {
        let l = &mut self.log;
        l.formats = dec.take_formats().into_iter().collect();
        l.datasets.retain(|d| !d.is_empty());
        l.datasets
            .sort_by(|a, b| (&a.name, a.multi_id).cmp(&(&b.name, b.multi_id)));
        l.file_corruption = dec.corrupt();
        l.damage = dec.damage().clone();
        l.message_counts = dec.message_counts();
        l.warnings = dec.warnings().to_vec();
        self.log
    }
}

impl Ulog<'static> {
    /// Reads a log from a stream.
    pub fn read<R: Read>(
        reader: R,
        origin: &str,
        opts: &ReadOptions,
    ) -> Result<Ulog<'static>, UlogError> {
        let mut r = StreamReader::new(reader, origin, opts.topics.clone());
        Ulog::read_from(&mut r, origin)
    }

    /// Reads a log from a [`StreamReader`] the caller set up (its chunk size, for instance).
    pub fn read_from<R: Read>(
        r: &mut StreamReader<R>,
        origin: &str,
    ) -> Result<Ulog<'static>, UlogError> {
        let mut b = Builder::default();
        b.log.origin = origin.to_string();
        loop {
            let next = {
                let mut on_data = |ix: u32, p: &[u8]| b.data(ix, p);
                r.next_with(&mut on_data)?
            };
            match next {
                Some((item, dec)) => b.item(item, dec),
                None => break,
            }
        }
        Ok(b.finish(r.decoder_mut()))
    }

    /// Reads a file into memory and parses it.
    pub fn open(path: &std::path::Path) -> Result<Ulog<'static>, UlogError> {
        let data = std::fs::read(path).map_err(|e| UlogError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Ok(Ulog::parse(&data, &path.display().to_string())?.into_owned())
    }
}

impl<'a> Ulog<'a> {
    /// Reads every topic of a log held in memory; the samples stay in `data`.
    pub fn parse(data: &'a [u8], origin: &str) -> Result<Ulog<'a>, UlogError> {
        Ulog::parse_with(data, origin, &ReadOptions::default())
    }

    /// Reads a log held in memory; the samples stay in `data`.
    pub fn parse_with(
        data: &'a [u8],
        origin: &str,
        opts: &ReadOptions,
    ) -> Result<Ulog<'a>, UlogError> {
        let mut dec = Decoder::new(opts.topics.clone());
        let mut b = Builder {
            data: Some(data),
            ..Builder::default()
        };
        b.log.origin = origin.to_string();
        if data.len() > PRECOUNT_BYTES {
            b.expected = count_samples(data, &opts.topics);
        }
        let mut pos = 0;
        loop {
            let input = data.get(pos..).unwrap_or_default();
            let step = {
                let mut on_data = |ix: u32, p: &[u8]| b.data(ix, p);
                dec.decode_with(input, true, &mut on_data)
            }
            .map_err(|e| e.into_error(origin))?;
            pos += step.consumed;
            match step.event {
                Event::End | Event::NeedMore(_) => break,
                // Formats come from the decoder at the end (it has parsed them already).
                Event::Message(m) if m.msg_type == kind::FORMAT => {}
                ev => {
                    if let Some(item) = materialize(ev, input) {
                        b.item(item, &dec);
                    }
                }
            }
        }
        Ok(b.finish(&mut dec))
    }

    /// The same log with its samples copied out of the input.
    pub fn into_owned(self) -> Ulog<'static> {
        Ulog {
            origin: self.origin,
            file_version: self.file_version,
            start_timestamp_us: self.start_timestamp_us,
            last_timestamp_us: self.last_timestamp_us,
            flags: self.flags,
            info: self.info,
            info_multiple: self.info_multiple,
            initial_parameters: self.initial_parameters,
            changed_parameters: self.changed_parameters,
            default_parameters: self.default_parameters,
            formats: self.formats,
            logged_messages: self.logged_messages,
            tagged_messages: self.tagged_messages,
            dropouts: self.dropouts,
            sync_count: self.sync_count,
            datasets: self.datasets.into_iter().map(Dataset::into_owned).collect(),
            file_corruption: self.file_corruption,
            damage: self.damage,
            message_counts: self.message_counts,
            warnings: self.warnings,
        }
    }
    /// Every field of every sample of every dataset: for each entry of `datasets`, what
    /// [`Dataset::columns`] gives. Samples kept in place in the input are decoded window by
    /// window of the input, every dataset's rows of one window before the next, so each part of
    /// the input is read from memory once (a dataset at a time, a large log's rows of one topic
    /// lie far apart and each costs a cache miss).
    ///
    /// A log with more than [`PARALLEL_COLUMN_BYTES`] of samples is decoded on up to
    /// [`std::thread::available_parallelism`] threads, each taking a share of the datasets
    /// (balanced by their bytes); [`Ulog::columns_on`] sets the number. The columns are the
    /// same on any number of threads.
    pub fn columns(&self) -> Vec<Vec<Column>> {
        let threads = if self.sample_bytes() > PARALLEL_COLUMN_BYTES {
            std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_COLUMN_THREADS))
        } else {
            1
        };
        self.columns_on(threads)
    }

    /// [`Ulog::columns`] on `threads` threads (0 or 1: the calling thread alone).
    pub fn columns_on(&self, threads: usize) -> Vec<Vec<Column>> {
        let all: Vec<usize> = (0..self.datasets.len()).collect();
        if threads <= 1 || self.datasets.len() < 2 {
            return self.columns_of(&all).into_iter().map(|(_, c)| c).collect();
        }
        // Largest first, each to the share with the fewest bytes so far.
        let mut order = all;
        order.sort_by_key(|&i| std::cmp::Reverse(self.datasets[i].bytes()));
        let mut shares: Vec<(usize, Vec<usize>)> = vec![(0, Vec::new()); threads];
        for i in order {
            if let Some(share) = shares.iter_mut().min_by_key(|(bytes, _)| *bytes) {
                share.0 += self.datasets[i].bytes();
                share.1.push(i);
            }
        }
        let mut out: Vec<Vec<Column>> = vec![Vec::new(); self.datasets.len()];
        std::thread::scope(|scope| {
            let running: Vec<_> = shares
                .iter()
                .skip(1)
                .map(|(_, which)| scope.spawn(|| self.columns_of(which)))
                .collect();
            let mut place = |done: Vec<(usize, Vec<Column>)>| {
                for (i, cols) in done {
                    if let Some(slot) = out.get_mut(i) {
                        *slot = cols;
                    }
                }
            };
            place(self.columns_of(&shares[0].1));
            for r in running {
                match r.join() {
                    Ok(done) => place(done),
                    Err(panic) => std::panic::resume_unwind(panic),
                }
            }
        });
        out
    }

    /// Bytes of sample payloads over all datasets.
    fn sample_bytes(&self) -> usize {
        self.datasets.iter().map(Dataset::bytes).sum()
    }

    /// The columns of the datasets `which` (indices into `datasets`), paired with their index.
    fn columns_of(&self, which: &[usize]) -> Vec<(usize, Vec<Column>)> {
        let mut out: Vec<(usize, Vec<Column>)> = Vec::with_capacity(which.len());
        let mut scattered = Vec::new();
        for &i in which {
            let Some(d) = self.datasets.get(i) else {
                continue;
            };
            match &d.rows {
                Rows::Borrowed { data, offsets } => {
                    scattered.push((out.len(), *data, offsets.as_slice(), &d.layout.fields));
                    out.push((
                        i,
                        d.layout
                            .fields
                            .iter()
                            .map(|f| Column::with_capacity(f.ty, offsets.len()))
                            .collect(),
                    ));
                }
                Rows::Owned { .. } => out.push((i, d.columns())),
            }
        }
        let mut end = 0usize;
        while !scattered.is_empty() {
            let start = end;
            end = end.saturating_add(COLUMN_WINDOW_BYTES);
            if let Some((_, data, _, _)) = scattered.first() {
                // One read per cache line in address order: the hardware prefetcher streams the
                // window into cache, so the scattered reads below hit it (a third less CPU
                // time on the 110 MB benchmark log).
                let w = data.get(start..end.min(data.len())).unwrap_or_default();
                std::hint::black_box(w.iter().step_by(64).fold(0u8, |a, &b| a ^ b));
            }
            for (slot, data, offsets, fields) in &mut scattered {
                let k = offsets.partition_point(|&o| o < end);
                let (now, rest) = offsets.split_at(k);
                let Some((_, cols)) = out.get_mut(*slot) else {
                    continue;
                };
                for (c, f) in cols.iter_mut().zip(fields.iter()) {
                    c.extend_from(Block::Scattered { data, offsets: now }, f.offset);
                }
                *offsets = rest;
            }
            scattered.retain(|(_, _, o, _)| !o.is_empty());
        }
        out
    }

    /// The dataset of topic `name`, instance `multi_id`.
    pub fn dataset(&self, name: &str, multi_id: u8) -> Option<&Dataset<'a>> {
        self.datasets
            .iter()
            .find(|d| d.name == name && d.multi_id == multi_id)
    }

    /// Whether the log has default-parameter messages (compat flag bit 0, as pyulog checks).
    pub fn has_default_parameters(&self) -> bool {
        self.flags.compat[0] & 1 != 0
    }

    /// Whether the log has appended data (incompat flag bit 0).
    pub fn has_data_appended(&self) -> bool {
        self.flags.incompat[0] & 1 != 0
    }

    /// `ver_sw_release` as pyulog's `get_version_info_str` prints it (`v1.2.3 (RC)`), or
    /// `None` for development builds and logs without it.
    pub fn version_string(&self) -> Option<String> {
        let (_, v) = self.info.get("ver_sw_release")?;
        let v = match v {
            InfoValue::Scalar(Value::UInt(u)) => *u as i64,
            InfoValue::Scalar(Value::Int(i)) => *i,
            _ => return None,
        };
        let (major, minor, patch, ty) = (
            (v >> 24) & 0xff,
            (v >> 16) & 0xff,
            (v >> 8) & 0xff,
            v & 0xff,
        );
        if ty < 64 {
            return None;
        }
        let t = if ty < 128 {
            " (alpha)"
        } else if ty < 192 {
            " (beta)"
        } else if ty < 255 {
            " (RC)"
        } else {
            ""
        };
        Some(format!("v{major}.{minor}.{patch}{t}"))
    }
}
