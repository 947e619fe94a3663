//! Any bytes through the ULog reader: no panic, no hang, the same events whether the input
//! arrives whole or in pieces (piece sizes taken from the input itself), and the same log (and
//! the same every-field columns) from the stream reader as from the slice reader.
#![no_main]

use drivecycle_ingest::{read_ulog_gps, UlogGpsOptions};
use drivecycle_ulog::{Decoder, Event, ReadOptions, StreamReader, TopicFilter, Ulog};
use libfuzzer_sys::fuzz_target;

/// Every event, with message bodies as absolute ranges of `data` (the same range is the same
/// bytes, so no copy is needed to compare them), feeding `data` in pieces of `piece(i)` bytes.
fn events(data: &[u8], piece: impl Fn(usize) -> usize) -> Result<Vec<Event>, String> {
    let mut dec = Decoder::new(TopicFilter::All);
    let mut out = Vec::new();
    let (mut start, mut end, mut calls) = (0usize, 0usize, 0usize);
    loop {
        let eof = end == data.len();
        let step = dec
            .decode(&data[start..end], eof)
            .map_err(|e| e.to_string())?;
        let ev = match step.event {
            Event::Message(mut m) => {
                assert!(start + m.body.end <= data.len(), "body past the input");
                m.body = start + m.body.start..start + m.body.end;
                Some(Event::Message(m))
            }
            Event::NeedMore(_) => {
                assert!(!eof, "NeedMore at the end of the input");
                end = (end + piece(calls).max(1)).min(data.len());
                None
            }
            Event::End => break,
            e => Some(e),
        };
        start += step.consumed;
        out.extend(ev);
        calls += 1;
        assert!(
            calls < 64 * data.len() + 64,
            "the decoder does not make progress"
        );
    }
    Ok(out)
}

fuzz_target!(|data: &[u8]| {
    let whole = events(data, |_| data.len());
    let pieces = events(data, |i| {
        data.get(i % data.len().max(1))
            .map_or(1, |&b| b as usize % 17 + 1)
    });
    assert_eq!(whole, pieces, "whole and piecewise decoding differ");
    let sliced = Ulog::parse(data, "fuzz");
    // A small chunk so the stream reader's buffer refills many times on a short input.
    let mut r = StreamReader::with_chunk(data, "fuzz", ReadOptions::default().topics, 64);
    let streamed = Ulog::read_from(&mut r, "fuzz");
    match (sliced, streamed) {
        (Ok(a), Ok(b)) => {
            assert!(a == b, "streamed log differs from the sliced one");
            // The every-field decode: a column per field, a value per sample, the same from
            // samples kept in place as from copied ones.
            let cols = a.columns();
            for (d, c) in a.datasets.iter().zip(&cols) {
                assert_eq!(c.len(), d.fields().len(), "columns of {}", d.name);
                assert!(
                    c.iter().all(|c| c.len() == d.len()),
                    "column length of {}",
                    d.name
                );
            }
            assert!(
                cols == b.columns(),
                "streamed columns differ from the sliced ones"
            );
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("slice {:?} but stream {:?}", a.is_ok(), b.is_ok()),
    }
    let _ = read_ulog_gps(data, "fuzz", &UlogGpsOptions::default());
});
