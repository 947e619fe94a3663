//! Thin conveniences over the [`Decoder`]: one over a byte slice (a file read into memory or a
//! memory map the caller made), one over any `std::io::Read` with a bounded buffer.

use std::io::Read;

use super::decoder::{Damage, Decoder, Event, TopicFilter};
use super::message::{FileHeader, Message};
use crate::UlogError;

/// One thing read from a log, with message bodies borrowed from the input.
#[derive(Debug, Clone, PartialEq)]
pub enum Item<'a> {
    /// The file header (always first).
    Header(FileHeader),
    /// A message.
    Message {
        /// Absolute byte offset of its header.
        offset: u64,
        /// Whether it lies in the data section.
        data_section: bool,
        /// Subscription index for data and subscription messages.
        sub: Option<u32>,
        /// The message.
        msg: Message<'a>,
    },
    /// Lost bytes; reading goes on after them.
    Damage(Damage),
}

/// The item an [`Event`] from [`Decoder::decode`] stands for, its body borrowed from `input`
/// (the bytes that call was given); `None` for [`Event::NeedMore`] and [`Event::End`].
pub fn materialize<'a>(ev: Event, input: &'a [u8]) -> Option<Item<'a>> {
    match ev {
        Event::Header(h) => Some(Item::Header(h)),
        Event::Damage(d) => Some(Item::Damage(d)),
        Event::Message(m) => Some(match m.parse(input) {
            Ok(msg) => Item::Message {
                offset: m.offset,
                data_section: m.data_section,
                sub: m.sub,
                msg,
            },
            // The decoder has already checked every body it hands out; should one still
            // fail, it is reported as damage rather than trusted.
            Err(e) => Item::Damage(Damage {
                offset: m.offset,
                len: (m.body.len() + 3) as u64,
                kind: super::decoder::DamageKind::Rejected,
                msg_type: Some(m.msg_type),
                detail: e,
            }),
        }),
        Event::NeedMore(_) | Event::End => None,
    }
}

/// Reads a whole log held in memory, without copying.
#[derive(Debug)]
pub struct SliceReader<'a> {
    data: &'a [u8],
    pos: usize,
    decoder: Decoder,
    origin: String,
}

impl<'a> SliceReader<'a> {
    /// A reader over `data` (named `origin` in errors) that decodes the topics `filter` selects.
    pub fn new(data: &'a [u8], origin: &str, filter: TopicFilter) -> SliceReader<'a> {
        SliceReader {
            data,
            pos: 0,
            decoder: Decoder::new(filter),
            origin: origin.to_string(),
        }
    }

    /// The next item, or `None` at the end.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<Item<'a>>, UlogError> {
        {
            let input = self.data.get(self.pos..).unwrap_or_default();
            let step = self
                .decoder
                .decode(input, true)
                .map_err(|e| e.into_error(&self.origin))?;
            self.pos += step.consumed;
            match step.event {
                Event::End => Ok(None),
                // Only possible with eof = false; the whole input is here.
                Event::NeedMore(_) => Ok(None),
                ev => Ok(materialize(ev, input)),
            }
        }
    }

    /// The decoder (subscriptions, damage report, counts).
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }
}

/// Reads a log from any `Read` through a buffer that never holds more than about two
/// messages plus one read chunk, so memory stays bounded whatever the file size.
#[derive(Debug)]
pub struct StreamReader<R> {
    inner: R,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    decoder: Decoder,
    origin: String,
    chunk: usize,
}

impl<R: Read> StreamReader<R> {
    /// A reader over `inner` with 256 KiB reads.
    pub fn new(inner: R, origin: &str, filter: TopicFilter) -> StreamReader<R> {
        StreamReader::with_chunk(inner, origin, filter, 256 * 1024)
    }

    /// A reader that asks `inner` for up to `chunk` bytes at a time.
    pub fn with_chunk(
        inner: R,
        origin: &str,
        filter: TopicFilter,
        chunk: usize,
    ) -> StreamReader<R> {
        StreamReader {
            inner,
            buf: Vec::new(),
            start: 0,
            end: 0,
            eof: false,
            decoder: Decoder::new(filter),
            origin: origin.to_string(),
            chunk: chunk.max(1),
        }
    }

    /// The decoder (subscriptions, damage report, counts).
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }

    pub(crate) fn decoder_mut(&mut self) -> &mut Decoder {
        &mut self.decoder
    }

    fn fill(&mut self, need: usize) -> Result<(), UlogError> {
        if self.start > 0 && (self.start >= self.buf.len() / 2 || self.end + need > self.buf.len())
        {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        }
        while self.end - self.start < need && !self.eof {
            let want = (self.start + need).max(self.end + self.chunk);
            if self.buf.len() < want {
                self.buf.resize(want, 0);
            }
            let limit = (self.end + self.chunk).min(self.buf.len());
            match self.inner.read(&mut self.buf[self.end..limit]) {
                Ok(0) => self.eof = true,
                Ok(n) => self.end += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(UlogError::Io {
                        path: self.origin.clone().into(),
                        source: e,
                    })
                }
            }
        }
        Ok(())
    }

    /// The next item, or `None` at the end, with the decoder (for subscriptions). Items
    /// borrow the reader's buffer.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Result<Option<(Item<'_>, &Decoder)>, UlogError> {
        self.next_inner(None::<&mut fn(u32, &[u8])>)
    }

    /// Like [`StreamReader::next`], but sound data of selected topics goes to
    /// `on_data(subscription index, payload)` (see [`Decoder::decode_with`]).
    pub fn next_with<F: FnMut(u32, &[u8])>(
        &mut self,
        on_data: &mut F,
    ) -> Result<Option<(Item<'_>, &Decoder)>, UlogError> {
        self.next_inner(Some(on_data))
    }

    fn next_inner<F: FnMut(u32, &[u8])>(
        &mut self,
        mut on_data: Option<&mut F>,
    ) -> Result<Option<(Item<'_>, &Decoder)>, UlogError> {
        loop {
            let input = &self.buf[self.start..self.end];
            let step = match on_data.as_mut() {
                Some(f) => self.decoder.decode_with(input, self.eof, *f),
                None => self.decoder.decode(input, self.eof),
            }
            .map_err(|e| e.into_error(&self.origin))?;
            let base = self.start;
            self.start += step.consumed;
            match step.event {
                Event::End => return Ok(None),
                Event::NeedMore(n) => self.fill(n)?,
                // `materialize` is `None` only for the two events handled above.
                ev => {
                    return Ok(
                        materialize(ev, &self.buf[base..self.end]).map(|i| (i, &self.decoder))
                    )
                }
            }
        }
    }
}
