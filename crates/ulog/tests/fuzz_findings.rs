//! Inputs the fuzz targets found (docs/fuzzing.md), kept as tests.

use drivecycle_ulog::{
    Decoder, Event, FlagBits, InfoValue, ReadOptions, StreamReader, TopicFilter, Ulog, Value,
    Writer, SYNC_MAGIC,
};

/// A log with NaN in a parameter, an info value and a sample, written by our own writer.
fn nan_log() -> Vec<u8> {
    let mut w = Writer::new(Vec::new(), 0).unwrap();
    w.info("ver_sw", &InfoValue::Str("fuzz".into())).unwrap();
    w.info("sensor_gain", &InfoValue::Scalar(Value::F32(f32::NAN)))
        .unwrap();
    w.parameter("CAL_OFF", &InfoValue::Scalar(Value::F32(f32::NAN)))
        .unwrap();
    w.format_text("statistical:uint64_t timestamp;float gaussian;float poisson;")
        .unwrap();
    w.add_logged(0, 1, "statistical").unwrap();
    let mut row = Vec::new();
    row.extend_from_slice(&1_000u64.to_le_bytes());
    row.extend_from_slice(&f32::NAN.to_le_bytes());
    row.extend_from_slice(&1.5f32.to_le_bytes());
    w.data(1, &row).unwrap();
    w.finish().unwrap()
}

/// 2026-12-17, CI's ulog target: a NaN parameter made the stream reader's log "differ" from
/// the slice reader's, since `NaN != NaN`. A value now equals itself bit for bit.
#[test]
fn a_log_with_nan_values_equals_itself_read_both_ways() {
    let data = nan_log();
    let sliced = Ulog::parse(&data, "nan").unwrap();
    assert_eq!(
        sliced.initial_parameters["CAL_OFF"]
            .as_f64()
            .map(f64::is_nan),
        Some(true)
    );
    let mut r = StreamReader::with_chunk(&data[..], "nan", ReadOptions::default().topics, 7);
    let streamed = Ulog::read_from(&mut r, "nan").unwrap();
    assert!(sliced == streamed);
}

#[test]
fn values_compare_by_their_logged_bits() {
    assert_eq!(Value::F32(f32::NAN), Value::F32(f32::NAN));
    assert_eq!(Value::F64(f64::NAN), Value::F64(f64::NAN));
    assert_ne!(Value::F32(0.0), Value::F32(-0.0));
    assert_ne!(Value::F32(1.0), Value::F64(1.0));
    assert_eq!(Value::UInt(3), Value::UInt(3));
}

/// Every event of `data` fed to the decoder in pieces of `piece` bytes (the whole input when
/// `piece` is its length), message bodies as ranges of `data`, as the fuzz target compares them.
fn events(data: &[u8], piece: usize) -> Vec<Event> {
    let mut dec = Decoder::new(TopicFilter::All);
    let (mut out, mut start, mut end) = (Vec::new(), 0usize, 0usize);
    loop {
        let eof = end == data.len();
        let step = dec.decode(&data[start..end], eof).unwrap();
        match step.event {
            Event::Message(mut m) => {
                m.body = start + m.body.start..start + m.body.end;
                out.push(Event::Message(m));
            }
            Event::NeedMore(_) => end = (end + piece).min(data.len()),
            Event::End => break,
            e => out.push(e),
        }
        start += step.consumed;
    }
    out
}

/// 2026-12-18, the `ulog` target's 10⁷ run (at 6 595 736 executions): garbage in the data
/// section that runs up to the appended data's offset, with a sound message right there. Fed
/// whole, the resynchronisation's skip ran onto the offset and took the message there as "a
/// sound message"; fed in pieces, it stopped at the offset as appended data. Same events but
/// the damage's detail. Both now stop at the appended data.
#[test]
fn a_resync_that_reaches_the_appended_data_says_so_however_the_input_arrives() {
    let log = |flags: &FlagBits| {
        let mut w = Writer::with_flags(Vec::new(), 0, flags).unwrap();
        w.format_text("statistical:uint64_t timestamp;float gaussian;")
            .unwrap();
        w.add_logged(0, 1, "statistical").unwrap();
        let mut row = 1_000u64.to_le_bytes().to_vec();
        row.extend_from_slice(&1.5f32.to_le_bytes());
        w.data(1, &row).unwrap();
        w.finish().unwrap()
    };
    // Zero bytes start no message (type 0) and no sync marker.
    let garbage = [0u8; 37];
    let appended_at = (log(&FlagBits::default()).len() + garbage.len()) as u64;
    let mut flags = FlagBits::default();
    flags.incompat[0] = 1;
    flags.appended_offsets = vec![appended_at];
    let mut data = log(&flags);
    data.extend_from_slice(&garbage);
    assert_eq!(data.len() as u64, appended_at);
    // A sync message where the appended data begins.
    data.extend_from_slice(&8u16.to_le_bytes());
    data.push(b'S');
    data.extend_from_slice(&SYNC_MAGIC);
    let whole = events(&data, data.len());
    for piece in [1, 2, 3, 5, 16] {
        assert_eq!(events(&data, piece), whole, "in pieces of {piece}");
    }
    let resync: Vec<_> = whole
        .iter()
        .filter_map(|e| match e {
            Event::Damage(d) => Some(d),
            _ => None,
        })
        .collect();
    assert_eq!(resync.len(), 1, "{whole:?}");
    assert_eq!(resync[0].offset + resync[0].len, appended_at);
    assert_eq!(
        resync[0].detail,
        "no sound message before the appended data"
    );
}
