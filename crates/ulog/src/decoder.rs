//! The sans-I/O ULog decoder: it is handed bytes and either yields the next event or says how
//! many bytes it needs. It never reads, seeks or allocates per message, so the same code runs
//! over a byte slice, a memory map, a file or a socket, and byte-by-byte input gives exactly
//! the result whole-file input gives: every decision waits until the bytes it looks at are
//! there (or the caller says the input has ended).
//!
//! Damage handling follows pyulog where pyulog recovers, and goes further where it gives up:
//! a message with an invalid body is skipped when the next message header is sound; otherwise
//! the decoder scans forward byte by byte for the sync magic or for a message that parses and
//! is followed by another sound header (bounded look-ahead: one message), and reports the
//! skipped byte range.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::ops::Range;
use std::sync::Arc;

use super::format::{Format, Layout};
use super::message::{kind, type_name, validate, FileHeader, FlagBits, Message, MAGIC, SYNC_MAGIC};
use super::types::u16_at;

/// A damaged file can claim anything; pyulog treats unknown messages above this size as garbage.
const MAX_UNKNOWN_SIZE: usize = 10_000;
/// How many damage records are kept in full (the totals count all of them).
const MAX_DAMAGE_RECORDS: usize = 10_000;
const NO_SUB: u32 = u32::MAX;

/// The type bytes a message can have in either section: a resync candidate needs one.
const MESSAGE_TYPES: [bool; 256] = {
    let mut t = [false; 256];
    let types = [
        kind::FLAG_BITS,
        kind::FORMAT,
        kind::INFO,
        kind::INFO_MULTIPLE,
        kind::PARAMETER,
        kind::PARAMETER_DEFAULT,
        kind::ADD_LOGGED,
        kind::REMOVE_LOGGED,
        kind::DATA,
        kind::LOGGING,
        kind::LOGGING_TAGGED,
        kind::SYNC,
        kind::DROPOUT,
    ];
    let mut i = 0;
    while i < types.len() {
        t[types[i] as usize] = true;
        i += 1;
    }
    t
};

/// A fatal problem: the input is not a ULog file, or uses a feature that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("byte {offset}: {message_type}: {message}")]
pub struct DecodeError {
    /// Byte offset of the header or message at fault.
    pub offset: u64,
    /// `header` or the message type (`B`, …).
    pub message_type: String,
    /// What was expected.
    pub message: String,
}

impl DecodeError {
    /// The crate error for file `origin`.
    pub fn into_error(self, origin: &str) -> crate::UlogError {
        crate::UlogError::Ulog {
            origin: origin.to_string(),
            offset: self.offset,
            message_type: self.message_type,
            message: self.message,
        }
    }
}

/// What kind of loss a [`Damage`] record describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DamageKind {
    /// Bytes skipped while looking for the next sound message (garbage, overwritten data).
    Resync,
    /// One message whose framing is sound but whose body is not (wrong size for its topic,
    /// no subscription for its id, an unparsable definition); skipped.
    Rejected,
    /// The input ends inside a message.
    Truncated,
    /// Bytes before an appended-data offset that do not end on a message boundary (the
    /// logger's unfinished last message); skipped as pyulog does.
    AppendedGap,
}

/// One piece of the input that could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Absolute byte offset where the loss starts.
    pub offset: u64,
    /// Bytes lost.
    pub len: u64,
    /// Kind of loss.
    pub kind: DamageKind,
    /// Message type at `offset` when there is one (`Rejected`, `Truncated`).
    pub msg_type: Option<u8>,
    /// What was wrong.
    pub detail: String,
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            DamageKind::Resync => "skipped to resynchronise",
            DamageKind::Rejected => "message rejected",
            DamageKind::Truncated => "file ends inside a message",
            DamageKind::AppendedGap => "skipped before appended data",
        };
        write!(
            f,
            "bytes {}..{} ({} bytes){}: {what}: {}",
            self.offset,
            self.offset + self.len,
            self.len,
            self.msg_type
                .map(|t| format!(", message type {}", type_name(t)))
                .unwrap_or_default(),
            self.detail
        )
    }
}

/// Everything the decoder lost, in total and (up to 10 000 records) one by one.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DamageReport {
    /// The first damage records in file order.
    pub records: Vec<Damage>,
    /// Records not kept in `records`.
    pub records_dropped: u64,
    /// Bytes lost, by kind.
    pub bytes: BTreeMap<DamageKind, u64>,
    /// Messages rejected, by message type.
    pub rejected_messages: BTreeMap<u8, u64>,
}

impl DamageReport {
    /// No damage at all.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty() && self.records_dropped == 0
    }

    /// Total bytes lost.
    pub fn bytes_lost(&self) -> u64 {
        self.bytes.values().sum()
    }

    /// Total messages rejected.
    pub fn messages_rejected(&self) -> u64 {
        self.rejected_messages.values().sum()
    }

    /// One line per kind of loss, for warnings.
    pub fn summary_lines(&self) -> Vec<String> {
        let mut v = Vec::new();
        for (k, b) in &self.bytes {
            let n = self.records.iter().filter(|d| d.kind == *k).count();
            let what = match k {
                DamageKind::Resync => "damaged bytes skipped to resynchronise",
                DamageKind::Rejected => "bytes in rejected messages",
                DamageKind::Truncated => "bytes of a message cut off at the end of the file",
                DamageKind::AppendedGap => "bytes skipped before appended data",
            };
            let ranges: Vec<String> = self
                .records
                .iter()
                .filter(|d| d.kind == *k)
                .take(5)
                .map(|d| format!("{}..{}", d.offset, d.offset + d.len))
                .collect();
            v.push(format!(
                "{b} {what} in {n} place(s) (bytes {}{})",
                ranges.join(", "),
                if n > 5 { ", …" } else { "" }
            ));
        }
        if !self.rejected_messages.is_empty() {
            let per: Vec<String> = self
                .rejected_messages
                .iter()
                .map(|(t, n)| format!("{n} × {}", type_name(*t)))
                .collect();
            v.push(format!("messages rejected: {}", per.join(", ")));
        }
        v
    }

    fn push(&mut self, d: Damage) {
        *self.bytes.entry(d.kind).or_default() += d.len;
        if d.kind == DamageKind::Rejected {
            if let Some(t) = d.msg_type {
                *self.rejected_messages.entry(t).or_default() += 1;
            }
        }
        if self.records.len() < MAX_DAMAGE_RECORDS {
            self.records.push(d);
        } else {
            self.records_dropped += 1;
        }
    }
}

/// A subscription (`A` message) with its flattened layout.
#[derive(Debug, Clone)]
pub struct Subscription {
    /// Id its data messages carry.
    pub msg_id: u16,
    /// Instance.
    pub multi_id: u8,
    /// Topic name.
    pub name: String,
    /// Field layout.
    pub layout: Arc<Layout>,
    /// Whether the caller asked for this topic (unselected data is skipped undecoded).
    pub selected: bool,
}

/// Which topics' data messages the decoder hands out.
#[derive(Debug, Clone, Default)]
pub enum TopicFilter {
    /// Every topic.
    #[default]
    All,
    /// Only these topic names.
    Only(HashSet<String>),
}

impl TopicFilter {
    /// Only the topics named.
    pub fn only<I: IntoIterator<Item = S>, S: Into<String>>(names: I) -> TopicFilter {
        TopicFilter::Only(names.into_iter().map(Into::into).collect())
    }

    /// Whether `name` passes.
    pub fn selects(&self, name: &str) -> bool {
        match self {
            TopicFilter::All => true,
            TopicFilter::Only(s) => s.contains(name),
        }
    }
}

/// One well-framed message, located in the input of the `decode` call that returned it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Type byte.
    pub msg_type: u8,
    /// Absolute byte offset of its 3-byte header.
    pub offset: u64,
    /// Its body within that call's input.
    pub body: Range<usize>,
    /// For data and subscription messages: index of the subscription
    /// (see [`Decoder::subscription_at`]).
    pub sub: Option<u32>,
    /// Whether it lies in the data section (a `P` there is a parameter change; `F`, `B` and
    /// data-section types before the first subscription are ignored, as pyulog does).
    pub data_section: bool,
}

impl RawMessage {
    /// Parses the body, taken from the same input the decoder was given.
    pub fn parse<'a>(&self, input: &'a [u8]) -> Result<Message<'a>, String> {
        let body = input
            .get(self.body.clone())
            .ok_or("message body outside the input it came from")?;
        Message::parse(self.msg_type, body)
    }
}

/// What one `decode` call produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// The file header (the first event).
    Header(FileHeader),
    /// A message: definitions, subscriptions, logged strings, and data of selected topics.
    Message(RawMessage),
    /// Bytes that could not be read; decoding goes on after them.
    Damage(Damage),
    /// Call again with at least this many bytes (counted from the end of what was consumed),
    /// or with `eof = true`.
    NeedMore(usize),
    /// The input is finished.
    End,
}

/// The result of one `decode` call: the caller drops `consumed` bytes from the front of its
/// input after using the event (a message's body lies inside those bytes).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Step {
    /// Bytes of the input this call used up.
    pub consumed: usize,
    /// What they held.
    pub event: Event,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Definitions,
    Data,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Header,
    Messages,
    /// Scanning for a sound message; the loss started at `start`.
    Resync {
        start: u64,
    },
    /// Skipping to an appended-data offset.
    SkipTo {
        start: u64,
        until: u64,
    },
    Done,
}

/// The streaming ULog decoder. See the module documentation.
#[derive(Debug, Clone)]
pub struct Decoder {
    pos: u64,
    state: State,
    phase: Phase,
    filter: TopicFilter,
    formats: HashMap<String, Format>,
    subs: Vec<Subscription>,
    /// By msg_id: the current subscription, for the fast path.
    fast: Vec<Fast>,
    boundaries: Vec<u64>,
    next_boundary: usize,
    header: Option<FileHeader>,
    flags: FlagBits,
    corrupt: bool,
    report: DamageReport,
    counts: [u64; 256],
    warnings: Vec<String>,
}

/// The fast-path view of a subscription.
#[derive(Debug, Clone, Copy)]
struct Fast {
    ix: u32,
    /// Size field of a sound data message for it (payload + 2).
    msg_size: u32,
    selected: bool,
}

impl Fast {
    /// No subscription: a size no message can have, so the fast path never takes it.
    const NONE: Fast = Fast {
        ix: NO_SUB,
        msg_size: u32::MAX,
        selected: false,
    };
}

/// Where the fast path puts data messages.
trait Sink {
    /// Whether data goes to `take` (else each message is returned as an event).
    const TAKES: bool;
    fn take(&mut self, sub: u32, payload: &[u8]);
}

struct NoSink;

impl Sink for NoSink {
    const TAKES: bool = false;
    fn take(&mut self, _: u32, _: &[u8]) {}
}

struct FnSink<'f, F>(&'f mut F);

impl<F: FnMut(u32, &[u8])> Sink for FnSink<'_, F> {
    const TAKES: bool = true;
    #[inline]
    fn take(&mut self, sub: u32, payload: &[u8]) {
        (self.0)(sub, payload)
    }
}

/// The outcome of checking one resync candidate.
enum Candidate {
    Accept(usize),
    Reject,
    NeedMore(usize),
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder::new(TopicFilter::All)
    }
}

impl Decoder {
    /// A decoder at the start of a file that hands out data of the topics `filter` selects.
    pub fn new(filter: TopicFilter) -> Decoder {
        Decoder {
            pos: 0,
            state: State::Header,
            phase: Phase::Definitions,
            filter,
            formats: HashMap::new(),
            subs: Vec::new(),
            fast: Vec::new(),
            boundaries: Vec::new(),
            next_boundary: 0,
            header: None,
            flags: FlagBits::default(),
            corrupt: false,
            report: DamageReport::default(),
            counts: [0; 256],
            warnings: Vec::new(),
        }
    }

    /// Absolute offset of the next byte the decoder expects.
    pub fn position(&self) -> u64 {
        self.pos
    }

    /// The file header, once read.
    pub fn header(&self) -> Option<FileHeader> {
        self.header
    }

    /// The flag bits (all zero when the file has none).
    pub fn flags(&self) -> &FlagBits {
        &self.flags
    }

    /// The format definitions read so far.
    pub fn formats(&self) -> &HashMap<String, Format> {
        &self.formats
    }

    /// The format definitions, moved out: for a reader that is done with the decoder.
    pub(crate) fn take_formats(&mut self) -> HashMap<String, Format> {
        std::mem::take(&mut self.formats)
    }

    /// Subscription number `ix` (from [`RawMessage::sub`]).
    pub fn subscription_at(&self, ix: u32) -> Option<&Subscription> {
        self.subs.get(ix as usize)
    }

    /// The current subscription for `msg_id`.
    pub fn subscription(&self, msg_id: u16) -> Option<&Subscription> {
        match self.fast.get(msg_id as usize) {
            Some(f) if f.ix != NO_SUB => self.subs.get(f.ix as usize),
            _ => None,
        }
    }

    /// Every subscription seen, in file order.
    pub fn subscriptions(&self) -> &[Subscription] {
        &self.subs
    }

    /// pyulog's `file_corruption`: set by garbage, rejected messages of selected topics and
    /// resynchronisation; not by a file that merely ends early.
    pub fn corrupt(&self) -> bool {
        self.corrupt
    }

    /// What was lost so far.
    pub fn damage(&self) -> &DamageReport {
        &self.report
    }

    /// Messages read so far, by type byte (rejected ones not included).
    pub fn message_counts(&self) -> BTreeMap<u8, u64> {
        self.counts
            .iter()
            .enumerate()
            .filter(|(_, &n)| n > 0)
            .map(|(t, &n)| (t as u8, n))
            .collect()
    }

    /// Things that are odd but did not lose data (a version above 1, flag bits out of place).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Decodes the next event from `input`, which must start at [`Decoder::position`].
    /// `eof` says no bytes will follow `input`.
    pub fn decode(&mut self, input: &[u8], eof: bool) -> Result<Step, DecodeError> {
        self.run(input, eof, &mut NoSink)
    }

    /// Like [`Decoder::decode`], but sound data messages of selected topics go to
    /// `on_data(subscription index, payload)` instead of being returned one by one: the bulk
    /// path of full reads, with no per-message event.
    pub fn decode_with<F: FnMut(u32, &[u8])>(
        &mut self,
        input: &[u8],
        eof: bool,
        on_data: &mut F,
    ) -> Result<Step, DecodeError> {
        self.run(input, eof, &mut FnSink(on_data))
    }

    fn run<S: Sink>(&mut self, input: &[u8], eof: bool, sink: &mut S) -> Result<Step, DecodeError> {
        let mut at = 0usize;
        let r = self.decode_inner(input, eof, &mut at, sink);
        self.pos += at as u64;
        r.map(|event| Step {
            consumed: at,
            event,
        })
    }

    fn lose(&mut self, d: Damage) -> Event {
        self.report.push(d.clone());
        Event::Damage(d)
    }

    fn decode_inner<S: Sink>(
        &mut self,
        input: &[u8],
        eof: bool,
        at: &mut usize,
        sink: &mut S,
    ) -> Result<Event, DecodeError> {
        loop {
            match self.state {
                State::Done => return Ok(Event::End),
                State::Header => {
                    if input.len() < 16 {
                        if !eof {
                            return Ok(Event::NeedMore(16));
                        }
                        return Err(DecodeError {
                            offset: 0,
                            message_type: "header".into(),
                            message: format!(
                                "file has {} bytes, a ULog header needs 16",
                                input.len()
                            ),
                        });
                    }
                    if input[..7] != MAGIC {
                        return Err(DecodeError {
                            offset: 0,
                            message_type: "header".into(),
                            message: "not a ULog file (the magic bytes `ULog\\x01\\x12\\x35` are missing)".into(),
                        });
                    }
                    let h = FileHeader {
                        version: input[7],
                        timestamp_us: super::types::u64_at(input, 8).unwrap_or(0),
                    };
                    if h.version > 1 {
                        self.warnings.push(format!(
                            "ULog version {} is newer than this reader knows (1); reading it anyway",
                            h.version
                        ));
                    }
                    self.header = Some(h);
                    self.state = State::Messages;
                    *at = 16;
                    return Ok(Event::Header(h));
                }
                State::SkipTo { start, until } => {
                    let want = (until - (self.pos + *at as u64)) as usize;
                    let have = input.len() - *at;
                    if have < want {
                        if eof {
                            *at = input.len();
                            self.state = State::Done;
                            let len = self.pos + *at as u64 - start;
                            return Ok(self.lose(Damage {
                                offset: start,
                                len,
                                kind: DamageKind::Truncated,
                                msg_type: None,
                                detail: format!("the file ends before appended data at {until}"),
                            }));
                        }
                        *at = input.len();
                        return Ok(Event::NeedMore(1));
                    }
                    *at += want;
                    self.state = State::Messages;
                    self.next_boundary += 1;
                    return Ok(self.lose(Damage {
                        offset: start,
                        len: until - start,
                        kind: DamageKind::AppendedGap,
                        msg_type: None,
                        detail: format!("appended data starts at {until}"),
                    }));
                }
                State::Resync { start } => {
                    if let Some(ev) = self.resync(input, eof, at, start) {
                        return Ok(ev);
                    }
                }
                State::Messages => {
                    if let Some(ev) = self.messages(input, eof, at, sink)? {
                        return Ok(ev);
                    }
                }
            }
        }
    }

    /// The message loop. `None` means the state changed: go round again.
    fn messages<S: Sink>(
        &mut self,
        input: &[u8],
        eof: bool,
        at: &mut usize,
        sink: &mut S,
    ) -> Result<Option<Event>, DecodeError> {
        let len = input.len();
        let boundary = self
            .boundaries
            .get(self.next_boundary)
            .copied()
            .unwrap_or(u64::MAX);
        // Fast path: sound data messages of known topics, the bulk of every log. Unselected
        // ones are skipped by id without being looked at further.
        if self.phase == Phase::Data {
            let limit =
                len.min(usize::try_from(boundary.saturating_sub(self.pos)).unwrap_or(usize::MAX));
            let mut a = *at;
            let mut n = 0u64;
            let fast = &self.fast;
            let mut hit = None;
            while let Some(h) = input.get(a..a + 5) {
                let size = u16::from_le_bytes([h[0], h[1]]) as usize;
                let end = a + 3 + size;
                if h[2] != kind::DATA || end > limit {
                    break;
                }
                let id = u16::from_le_bytes([h[3], h[4]]) as usize;
                let Some(f) = fast.get(id) else { break };
                if f.msg_size as usize != size {
                    // Unknown id (msg_size 0 never matches: size ≥ 2 here) or wrong size.
                    break;
                }
                n += 1;
                if f.selected {
                    if S::TAKES {
                        sink.take(f.ix, &input[a + 5..end]);
                    } else {
                        hit = Some((a, end, f.ix));
                        break;
                    }
                }
                a = end;
            }
            self.counts[kind::DATA as usize] += n;
            if let Some((a, end, ix)) = hit {
                *at = end;
                return Ok(Some(Event::Message(RawMessage {
                    msg_type: kind::DATA,
                    offset: self.pos + a as u64,
                    body: a + 3..end,
                    sub: Some(ix),
                    data_section: true,
                })));
            }
            *at = a;
        }

        let a = *at;
        let Some(h) = input.get(a..a + 3) else {
            if !eof {
                return Ok(Some(Event::NeedMore(3)));
            }
            self.state = State::Done;
            let rem = len - a;
            if rem == 0 {
                return Ok(Some(Event::End));
            }
            *at = len;
            return Ok(Some(self.lose(Damage {
                offset: self.pos + a as u64,
                len: rem as u64,
                kind: DamageKind::Truncated,
                msg_type: None,
                detail: format!("{rem} byte(s) after the last message, too few for a header"),
            })));
        };
        let size = u16::from_le_bytes([h[0], h[1]]) as usize;
        let ty = h[2];
        let off = self.pos + a as u64;
        let total = 3 + size;

        if self.phase == Phase::Data && boundary != u64::MAX {
            if boundary <= off {
                self.next_boundary += 1;
                return Ok(None);
            }
            if off + total as u64 > boundary {
                self.state = State::SkipTo {
                    start: off,
                    until: boundary,
                };
                return Ok(None);
            }
        }

        if a + total > len {
            if !eof {
                return Ok(Some(Event::NeedMore(total)));
            }
            if self.framing_plausible(ty, size) {
                *at = len;
                self.state = State::Done;
                return Ok(Some(self.lose(Damage {
                    offset: off,
                    len: (len - a) as u64,
                    kind: DamageKind::Truncated,
                    msg_type: Some(ty),
                    detail: format!(
                        "message of {size} bytes, only {} left in the file",
                        len - a - 3
                    ),
                })));
            }
            self.start_resync(off, at);
            return Ok(None);
        }
        let body = &input[a + 3..a + total];

        match self.phase {
            Phase::Definitions => match ty {
                kind::ADD_LOGGED | kind::LOGGING | kind::LOGGING_TAGGED => {
                    self.phase = Phase::Data;
                    Ok(None)
                }
                kind::FLAG_BITS | kind::FORMAT => match Message::parse(ty, body) {
                    Ok(m) => {
                        if let Message::FlagBits(fb) = &m {
                            self.take_flags(fb, off)?;
                        }
                        if let Message::Format(f) = m {
                            self.formats.insert(f.name.clone(), f);
                        }
                        Ok(Some(self.accept(ty, off, a, total, at)))
                    }
                    Err(e) => Ok(self.reject(input, eof, at, ty, size, e, true)),
                },
                kind::INFO | kind::INFO_MULTIPLE | kind::PARAMETER | kind::PARAMETER_DEFAULT => {
                    match validate(ty, body) {
                        Ok(()) => Ok(Some(self.accept(ty, off, a, total, at))),
                        Err(e) => Ok(self.reject(input, eof, at, ty, size, e, true)),
                    }
                }
                _ => {
                    if ty == 0 || size == 0 || size > MAX_UNKNOWN_SIZE {
                        self.start_resync(off, at);
                        return Ok(None);
                    }
                    // Data-section messages before the first subscription, and types this
                    // reader does not know: skipped, as pyulog and the format spec do.
                    *at = a + total;
                    self.counts[ty as usize] += 1;
                    Ok(Some(Event::Message(RawMessage {
                        msg_type: ty,
                        offset: off,
                        body: a + 3..a + total,
                        sub: None,
                        data_section: self.phase == Phase::Data,
                    })))
                }
            },
            Phase::Data => match ty {
                kind::DATA => {
                    // The fast path took every sound data message; this one is not.
                    let detail = match u16_at(body, 0) {
                        None => "data message shorter than its msg_id".to_string(),
                        Some(id) => match self.subscription(id) {
                            None => format!("no subscription for msg_id {id}"),
                            Some(s) => format!(
                                "{} bytes for {} (multi_id {}), whose samples have {}",
                                size.saturating_sub(2),
                                s.name,
                                s.multi_id,
                                s.layout.size
                            ),
                        },
                    };
                    let selected = u16_at(body, 0)
                        .and_then(|id| self.subscription(id))
                        .is_none_or(|s| s.selected);
                    Ok(self.reject(input, eof, at, ty, size, detail, selected))
                }
                kind::ADD_LOGGED => {
                    let parsed = Message::parse(ty, body).and_then(|m| match m {
                        Message::AddLogged {
                            multi_id,
                            msg_id,
                            name,
                        } => Layout::flatten(&name, &self.formats)
                            .map(|l| (multi_id, msg_id, name, l)),
                        _ => Err("not a subscription".into()),
                    });
                    match parsed {
                        Ok((multi_id, msg_id, name, layout)) => {
                            let selected = self.filter.selects(&name);
                            let ix = self.subs.len() as u32;
                            self.subs.push(Subscription {
                                msg_id,
                                multi_id,
                                name,
                                layout: Arc::new(layout),
                                selected,
                            });
                            let id = msg_id as usize;
                            if self.fast.len() <= id {
                                self.fast.resize(id + 1, Fast::NONE);
                            }
                            let msg_size = (self.subs[ix as usize].layout.size + 2) as u32;
                            self.fast[id] = Fast {
                                ix,
                                msg_size,
                                selected,
                            };
                            let ev = self.accept(ty, off, a, total, at);
                            Ok(Some(match ev {
                                Event::Message(mut m) => {
                                    m.sub = Some(ix);
                                    Event::Message(m)
                                }
                                other => other,
                            }))
                        }
                        Err(e) => Ok(self.reject(input, eof, at, ty, size, e, true)),
                    }
                }
                kind::SYNC
                | kind::DROPOUT
                | kind::LOGGING
                | kind::LOGGING_TAGGED
                | kind::PARAMETER
                | kind::INFO
                | kind::INFO_MULTIPLE
                | kind::PARAMETER_DEFAULT
                | kind::REMOVE_LOGGED => match validate(ty, body) {
                    Ok(()) => Ok(Some(self.accept(ty, off, a, total, at))),
                    Err(e) => Ok(self.reject(input, eof, at, ty, size, e, true)),
                },
                _ => {
                    if ty == 0 || size == 0 || size > MAX_UNKNOWN_SIZE {
                        self.start_resync(off, at);
                        return Ok(None);
                    }
                    // An unknown type is skipped when what follows it is a sound header; when
                    // not, the "message" was garbage and we resynchronise.
                    match self.next_sound(input, eof, a + total) {
                        None => Ok(Some(Event::NeedMore(total + 5))),
                        Some(true) => {
                            *at = a + total;
                            self.counts[ty as usize] += 1;
                            Ok(Some(Event::Message(RawMessage {
                                msg_type: ty,
                                offset: off,
                                body: a + 3..a + total,
                                sub: None,
                                data_section: true,
                            })))
                        }
                        Some(false) => {
                            self.start_resync(off, at);
                            Ok(None)
                        }
                    }
                }
            },
        }
    }

    fn accept(&mut self, ty: u8, off: u64, a: usize, total: usize, at: &mut usize) -> Event {
        self.counts[ty as usize] += 1;
        *at = a + total;
        Event::Message(RawMessage {
            msg_type: ty,
            offset: off,
            body: a + 3..a + total,
            sub: None,
            data_section: self.phase == Phase::Data,
        })
    }

    fn take_flags(&mut self, fb: &FlagBits, off: u64) -> Result<(), DecodeError> {
        if off != 16 {
            self.warnings.push(format!(
                "flag bits message at byte {off}; it must be the first message (byte 16)"
            ));
        }
        if fb.incompat[0] & !1 != 0 || fb.incompat[1..].iter().any(|&b| b != 0) {
            return Err(DecodeError {
                offset: off,
                message_type: "B".into(),
                message: format!(
                    "unknown incompatible flag set ({:?}): cannot parse the log",
                    fb.incompat
                ),
            });
        }
        self.flags = fb.clone();
        if fb.incompat[0] & 1 != 0 {
            self.boundaries = fb.appended_offsets.clone();
        }
        Ok(())
    }

    /// A message with sound framing but a bad body: skip it when the next header is sound,
    /// else resynchronise from the byte after its header start.
    #[allow(clippy::too_many_arguments)]
    fn reject(
        &mut self,
        input: &[u8],
        eof: bool,
        at: &mut usize,
        ty: u8,
        size: usize,
        detail: String,
        flags_corrupt: bool,
    ) -> Option<Event> {
        let a = *at;
        let total = 3 + size;
        let off = self.pos + a as u64;
        match self.next_sound(input, eof, a + total) {
            None => Some(Event::NeedMore(total + 5)),
            Some(true) => {
                *at = a + total;
                if flags_corrupt {
                    self.corrupt = true;
                }
                Some(self.lose(Damage {
                    offset: off,
                    len: total as u64,
                    kind: DamageKind::Rejected,
                    msg_type: Some(ty),
                    detail,
                }))
            }
            Some(false) => {
                self.start_resync(off, at);
                None
            }
        }
    }

    fn start_resync(&mut self, off: u64, at: &mut usize) {
        self.corrupt = true;
        self.state = State::Resync { start: off };
        *at += 1;
    }

    /// Whether a header with this type and size could be a real message in this phase.
    fn framing_plausible(&self, ty: u8, size: usize) -> bool {
        match self.phase {
            Phase::Definitions => match ty {
                kind::FLAG_BITS => size >= 40,
                kind::FORMAT => size >= 3,
                kind::INFO | kind::PARAMETER => size >= 2,
                kind::INFO_MULTIPLE | kind::PARAMETER_DEFAULT => size >= 3,
                kind::ADD_LOGGED => size >= 4,
                kind::LOGGING => size >= 9,
                kind::LOGGING_TAGGED => size >= 11,
                _ => false,
            },
            Phase::Data => match ty {
                kind::DATA => size >= 2,
                kind::SYNC => size == 8,
                kind::DROPOUT | kind::REMOVE_LOGGED => size == 2,
                kind::LOGGING => size >= 9,
                kind::LOGGING_TAGGED => size >= 11,
                kind::ADD_LOGGED => size >= 4,
                kind::INFO | kind::PARAMETER => size >= 2,
                kind::INFO_MULTIPLE | kind::PARAMETER_DEFAULT => size >= 3,
                _ => false,
            },
        }
    }

    /// Whether a sound header starts at `q`: `None` = need more bytes; at the end of the
    /// input, ending exactly at `q` counts as sound.
    fn next_sound(&self, input: &[u8], eof: bool, q: usize) -> Option<bool> {
        if q >= input.len() {
            return if eof { Some(q == input.len()) } else { None };
        }
        if input.len() < q + 5 && !eof {
            return None;
        }
        let Some(h) = input.get(q..q + 3) else {
            return Some(false);
        };
        let size = u16::from_le_bytes([h[0], h[1]]) as usize;
        let ty = h[2];
        if self.phase == Phase::Definitions
            && matches!(ty, kind::ADD_LOGGED | kind::LOGGING | kind::LOGGING_TAGGED)
        {
            // The data section may start here; judge it by data-section rules.
            return Some(size >= 4);
        }
        if !self.framing_plausible(ty, size) {
            return Some(false);
        }
        if ty == kind::DATA && self.phase == Phase::Data {
            return Some(match u16_at(input, q + 3) {
                Some(id) => self
                    .subscription(id)
                    .is_some_and(|s| s.layout.size + 2 == size),
                None => false,
            });
        }
        Some(true)
    }

    /// Scans for the next sound message. `None` = resynchronised, go on parsing.
    fn resync(&mut self, input: &[u8], eof: bool, at: &mut usize, start: u64) -> Option<Event> {
        let boundary = if self.phase == Phase::Data {
            self.boundaries.get(self.next_boundary).copied()
        } else {
            None
        };
        let mut q = *at;
        loop {
            if let Some(b) = boundary {
                if self.pos + q as u64 >= b {
                    // The appended data starts here: read on from it, as pyulog does.
                    let rel = (b - self.pos) as usize;
                    *at = rel;
                    self.state = State::Messages;
                    self.next_boundary += 1;
                    return Some(self.lose(Damage {
                        offset: start,
                        len: b - start,
                        kind: DamageKind::Resync,
                        msg_type: None,
                        detail: "no sound message before the appended data".into(),
                    }));
                }
            }
            if q >= input.len() && eof {
                *at = input.len();
                self.state = State::Done;
                return Some(self.lose(Damage {
                    offset: start,
                    len: self.pos + input.len() as u64 - start,
                    kind: DamageKind::Resync,
                    msg_type: None,
                    detail: "no sound message before the end of the file".into(),
                }));
            }
            // Most bytes of garbage can start nothing: no message type at q + 2 and no sync
            // marker at q. Skip those without the full check (which would reject them too).
            let lim = boundary
                .and_then(|b| usize::try_from(b.saturating_sub(self.pos)).ok())
                .unwrap_or(usize::MAX)
                .min(input.len().saturating_sub(2));
            while q < lim && !MESSAGE_TYPES[input[q + 2] as usize] && input[q] != SYNC_MAGIC[0] {
                q += 1;
            }
            // The skip may end on the appended data's offset: that ends the resync there
            // (the check above), however much of the input this call has been given.
            if boundary.is_some_and(|b| self.pos + q as u64 >= b) {
                continue;
            }
            match self.candidate(input, eof, q) {
                Candidate::Reject => q += 1,
                Candidate::NeedMore(n) => {
                    *at = q;
                    return Some(Event::NeedMore(n));
                }
                Candidate::Accept(r) => {
                    *at = r;
                    self.state = State::Messages;
                    let end = self.pos + r as u64;
                    let how = if r > q {
                        "resumed after a sync marker"
                    } else {
                        "resumed at a sound message"
                    };
                    return Some(self.lose(Damage {
                        offset: start,
                        len: end - start,
                        kind: DamageKind::Resync,
                        msg_type: None,
                        detail: how.into(),
                    }));
                }
            }
        }
    }

    /// Whether a sound message (or a sync marker) starts at `q`.
    fn candidate(&self, input: &[u8], eof: bool, q: usize) -> Candidate {
        let rest = &input[q.min(input.len())..];
        if rest.len() >= 8 {
            if rest[..8] == SYNC_MAGIC {
                return Candidate::Accept(q + 8);
            }
        } else if !eof && SYNC_MAGIC.starts_with(rest) {
            return Candidate::NeedMore(8);
        }
        if rest.len() < 3 {
            return if eof {
                Candidate::Reject
            } else {
                Candidate::NeedMore(3)
            };
        }
        let size = u16::from_le_bytes([rest[0], rest[1]]) as usize;
        let ty = rest[2];
        let start_of_data = self.phase == Phase::Definitions
            && matches!(ty, kind::ADD_LOGGED | kind::LOGGING | kind::LOGGING_TAGGED);
        if !start_of_data && !self.framing_plausible(ty, size) {
            return Candidate::Reject;
        }
        // Flag bits belong at byte 16 only; found anywhere else while scanning they are
        // garbage, and taking them could make the log unreadable (unknown incompat flags).
        if ty == kind::FLAG_BITS && self.pos + q as u64 != 16 {
            return Candidate::Reject;
        }
        let total = 3 + size;
        if rest.len() < total + 5 && !eof {
            return Candidate::NeedMore(total + 5);
        }
        let Some(body) = rest.get(3..total) else {
            return Candidate::Reject;
        };
        let content_ok = match (self.phase, ty) {
            (Phase::Data, kind::DATA) => u16_at(body, 0)
                .and_then(|id| self.subscription(id))
                .is_some_and(|s| s.layout.size + 2 == size),
            (_, kind::SYNC) => body == SYNC_MAGIC,
            (_, kind::LOGGING) | (_, kind::LOGGING_TAGGED) => {
                let text = body.get(if ty == kind::LOGGING { 9 } else { 11 }..);
                // A NUL ends the check early: text never holds one, and zero bytes are
                // common in garbage (they are valid UTF-8, so from_utf8 alone would scan on).
                body.first().is_some_and(|l| (b'0'..=b'7').contains(l))
                    && text.is_some_and(|t| !t.contains(&0) && std::str::from_utf8(t).is_ok())
            }
            // multi_id, msg_id, then a name that must be a known format: checked on the raw
            // bytes (garbage is rejected at its first non-ASCII byte, with no allocation).
            (_, kind::ADD_LOGGED) => body.get(3..).is_some_and(|name| {
                !name.is_empty()
                    && name.iter().all(|c| c.is_ascii_graphic())
                    && std::str::from_utf8(name).is_ok_and(|n| self.formats.contains_key(n))
            }),
            (_, kind::FORMAT) => {
                body.iter().all(|c| c.is_ascii_graphic() || *c == b' ')
                    && Message::parse(ty, body).is_ok()
            }
            (_, kind::INFO | kind::PARAMETER | kind::INFO_MULTIPLE | kind::PARAMETER_DEFAULT) => {
                let kb = if matches!(ty, kind::INFO_MULTIPLE | kind::PARAMETER_DEFAULT) {
                    body.get(1..).unwrap_or_default()
                } else {
                    body
                };
                let klen = kb.first().copied().unwrap_or(0) as usize;
                klen > 2
                    && kb
                        .get(1..1 + klen)
                        .is_some_and(|k| k.iter().all(|c| c.is_ascii_graphic() || *c == b' '))
                    // The check the message loop makes, which copies nothing (parsing would
                    // copy the value, up to 64 KiB, for every candidate).
                    && validate(ty, body).is_ok()
            }
            _ => Message::parse(ty, body).is_ok(),
        };
        if !content_ok {
            return Candidate::Reject;
        }
        match self.next_sound(input, eof, q + total) {
            Some(true) => Candidate::Accept(q),
            Some(false) => Candidate::Reject,
            None => Candidate::NeedMore(total + 5),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_all(data: &[u8]) -> Result<Vec<Event>, DecodeError> {
        let mut dec = Decoder::new(TopicFilter::All);
        let mut pos = 0;
        let mut v = Vec::new();
        loop {
            let step = dec.decode(&data[pos..], true)?;
            pos += step.consumed;
            if step.event == Event::End {
                return Ok(v);
            }
            v.push(step.event);
        }
    }

    #[test]
    fn regression_zero_size_logged_string_found_while_resynchronising_definitions() {
        // Found by the fuzzer: a zero-size, type-0 header right after the file header starts a
        // resync, whose first candidate is a zero-size `C` message; checking its log level
        // read past its (empty) body.
        let data = b"ULog\x01\x12\x35\x3e\xff\xff\x00\x00CJCJ\x00\x00\x00C";
        let ev = run_all(data).unwrap();
        assert!(
            matches!(ev.last(), Some(Event::Damage(d)) if d.kind == DamageKind::Resync && d.offset == 16 && d.len == 4)
        );
    }

    #[test]
    fn regression_flag_bits_found_while_resynchronising_are_garbage_not_fatal() {
        // A 110 MB log with its formats overwritten failed with "unknown incompatible flag
        // set": the resync scan took data bytes for a flag-bits message.
        let mut data = MAGIC.to_vec();
        data.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0, 0]);
        data.extend_from_slice(&[0, 0, 0]); // a zero-size, type-0 header: resync
        data.extend_from_slice(&[40, 0, kind::FLAG_BITS]);
        data.extend_from_slice(&[0; 8]);
        data.extend_from_slice(&[0x3e, 0x89, 0x98, 0x3f, 0x1e, 0, 0x44, 0x1a]);
        data.extend_from_slice(&[0; 24]);
        let ev = run_all(&data).unwrap();
        assert!(
            matches!(ev.last(), Some(Event::Damage(d)) if d.kind == DamageKind::Resync && d.offset == 16),
            "{ev:?}"
        );
    }

    #[test]
    fn regression_zero_size_data_header_is_not_taken_for_a_known_topic() {
        // A `D` header with size 0 used to match the "no subscription" entry (size 0) of the
        // fast path's table and was skipped as sound data.
        let mut w = super::super::Writer::new(Vec::new(), 0).unwrap();
        w.format_text("t:uint64_t timestamp;").unwrap();
        w.add_logged(0, 3, "t").unwrap();
        let mut data = w.finish().unwrap();
        data.extend_from_slice(&[0, 0, b'D', 0, 0]);
        let ev = run_all(&data).unwrap();
        assert!(ev.iter().any(|e| matches!(e, Event::Damage(_))), "{ev:?}");
    }
}
