//! ULog: parity with pyulog 1.3.0 on every shared log (the reference outputs in
//! `../shared/data/ref/<log>/`, made by pyulog 1.3.0 — see `ref/README.md`), damage,
//! streaming, GPS extraction, the writer, and the `drivecycle ulog` commands.

use std::path::{Path, PathBuf};

use drivecycle_ingest::ulog::*;
use serde_json::Value as J;

use crate::util::*;

/// Every `.ulg` with a reference folder: (log, ref folder).
fn shared_logs(shared: &Path) -> Vec<(PathBuf, PathBuf)> {
    let mut v: Vec<(PathBuf, PathBuf)> = std::fs::read_dir(shared.join("data/ulog"))
        .expect("data/ulog")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ulg"))
        .map(|p| {
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            (p, shared.join("data/ref").join(stem))
        })
        .collect();
    v.sort();
    assert!(
        v.len() >= 12,
        "expected the 12 shared logs, found {}",
        v.len()
    );
    v
}

/// Python's `math.fsum`: the correctly rounded sum (Shewchuk's partials, then CPython's
/// half-way correction), so float checksums compare exactly.
fn fsum(xs: impl IntoIterator<Item = f64>) -> f64 {
    let mut partials: Vec<f64> = Vec::new();
    for mut x in xs {
        let mut i = 0;
        for j in 0..partials.len() {
            let mut y = partials[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            let lo = y - (hi - x);
            if lo != 0.0 {
                partials[i] = lo;
                i += 1;
            }
            x = hi;
        }
        partials.truncate(i);
        partials.push(x);
    }
    let Some(mut n) = partials.len().checked_sub(1) else {
        return 0.0;
    };
    let mut hi = partials[n];
    let mut lo = 0.0;
    while n > 0 {
        let x = hi;
        n -= 1;
        let y = partials[n];
        hi = x + y;
        lo = y - (hi - x);
        if lo != 0.0 {
            break;
        }
    }
    if n > 0 && ((lo < 0.0 && partials[n - 1] < 0.0) || (lo > 0.0 && partials[n - 1] > 0.0)) {
        let y = lo * 2.0;
        let x = hi + y;
        if y == x - hi {
            hi = x;
        }
    }
    hi
}

#[test]
fn fsum_is_exact_where_naive_summation_is_not() {
    // Hand check: 1e16 + 1 + (-1e16) is exactly 1; naive left-to-right summation gives 0.
    assert_eq!(fsum([1e16, 1.0, -1e16]), 1.0);
    assert_eq!(fsum([0.1; 10]), 1.0);
    assert_eq!(fsum([]), 0.0);
}

fn numpy_type(t: BaseType) -> &'static str {
    match t {
        BaseType::Int8 | BaseType::Bool | BaseType::Char => "int8",
        BaseType::UInt8 => "uint8",
        BaseType::Int16 => "int16",
        BaseType::UInt16 => "uint16",
        BaseType::Int32 => "int32",
        BaseType::UInt32 => "uint32",
        BaseType::Int64 => "int64",
        BaseType::UInt64 => "uint64",
        BaseType::Float => "float32",
        BaseType::Double => "float64",
    }
}

fn info_json(v: &InfoValue) -> J {
    match v {
        InfoValue::Str(s) => J::from(s.clone()),
        InfoValue::Scalar(Value::Int(i)) => J::from(*i),
        InfoValue::Scalar(Value::UInt(u)) => J::from(*u),
        InfoValue::Scalar(Value::F32(f)) => J::from(*f as f64),
        InfoValue::Scalar(Value::F64(f)) => J::from(*f),
        InfoValue::Scalar(Value::Bool(b)) => J::from(*b != 0),
        other => J::from(pyfmt::py_str(other)),
    }
}

/// Mismatches against pyulog, gathered.
#[derive(Default)]
struct Mismatches(std::cell::RefCell<Vec<String>>);

impl Mismatches {
    fn eq(&self, what: &str, ours: J, theirs: &J) {
        if !close(&ours, theirs) {
            self.push(format!("{what}: ours {ours}, pyulog {theirs}"));
        }
    }

    fn push(&self, line: String) {
        self.0.borrow_mut().push(line);
    }
}

/// serde_json's default float parser may misround the last bit of a 17-digit number, so floats
/// from the JSON compare within 4 ulp; the sums themselves are exact (fsum).
fn close(a: &J, b: &J) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) if a.is_f64() || b.is_f64() => {
            x == y || (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs())
        }
        _ => a == b,
    }
}

/// Compares a log read by us with pyulog's summary.json; returns every mismatch.
fn compare_summary(u: &Ulog, s: &J) -> Vec<String> {
    let m = Mismatches::default();
    let eq = |what: &str, ours: J, theirs: &J| m.eq(what, ours, theirs);
    eq(
        "ulog_file_version",
        J::from(u.file_version),
        &s["ulog_file_version"],
    );
    eq(
        "header_start_timestamp_us",
        J::from(u.start_timestamp_us),
        &s["header_start_timestamp_us"],
    );
    eq(
        "last_timestamp_us",
        J::from(u.last_timestamp_us),
        &s["last_timestamp_us"],
    );
    eq(
        "compat_flags",
        J::from(u.flags.compat.to_vec()),
        &s["compat_flags"],
    );
    eq(
        "incompat_flags",
        J::from(u.flags.incompat.to_vec()),
        &s["incompat_flags"],
    );
    eq(
        "appended_offsets",
        J::from(u.flags.appended_offsets.clone()),
        &s["appended_offsets"],
    );
    eq(
        "has_data_appended",
        J::from(u.has_data_appended()),
        &s["has_data_appended"],
    );
    eq(
        "file_corruption",
        J::from(u.file_corruption),
        &s["file_corruption"],
    );
    eq("sync_count", J::from(u.sync_count), &s["sync_count"]);
    let info: serde_json::Map<String, J> = u
        .info
        .iter()
        .map(|(k, (_, v))| (k.clone(), info_json(v)))
        .collect();
    eq("info", J::Object(info), &s["info"]);
    let im: serde_json::Map<String, J> = u
        .info_multiple
        .iter()
        .map(|(k, (_, v))| (k.clone(), J::from(v.len())))
        .collect();
    eq(
        "info_multiple_keys",
        J::Object(im),
        &s["info_multiple_keys"],
    );
    eq(
        "n_initial_parameters",
        J::from(u.initial_parameters.len()),
        &s["n_initial_parameters"],
    );
    eq(
        "n_changed_parameters",
        J::from(u.changed_parameters.len()),
        &s["n_changed_parameters"],
    );
    let dp: serde_json::Map<String, J> = u
        .default_parameters
        .iter()
        .map(|(k, v)| (k.to_string(), J::from(v.len())))
        .collect();
    eq(
        "n_default_parameters",
        J::Object(dp),
        &s["n_default_parameters"],
    );
    eq(
        "n_logged_messages",
        J::from(u.logged_messages.len()),
        &s["n_logged_messages"],
    );
    eq(
        "n_logged_messages_tagged",
        J::from(u.tagged_messages.len()),
        &s["n_logged_messages_tagged"],
    );
    let mut tags: serde_json::Map<String, J> = serde_json::Map::new();
    for m in &u.tagged_messages {
        let e = tags
            .entry(m.tag.unwrap_or(0).to_string())
            .or_insert(J::from(0));
        *e = J::from(e.as_u64().unwrap_or(0) + 1);
    }
    eq(
        "logged_messages_tags",
        J::Object(tags),
        &s["logged_messages_tags"],
    );
    eq("n_dropouts", J::from(u.dropouts.len()), &s["n_dropouts"]);
    let total: u64 = u.dropouts.iter().map(|d| d.duration_ms as u64).sum();
    eq("dropout_total_ms", J::from(total), &s["dropout_total_ms"]);
    eq(
        "n_message_formats",
        J::from(u.formats.len()),
        &s["n_message_formats"],
    );
    compare_formats_and_topics(u, s, &m);
    m.0.into_inner()
}

/// The formats, topics and GPS checksums of pyulog's summary.json against ours.
fn compare_formats_and_topics(u: &Ulog, s: &J, m: &Mismatches) {
    let eq = |what: &str, ours: J, theirs: &J| m.eq(what, ours, theirs);
    let mf: serde_json::Map<String, J> = u
        .formats
        .iter()
        .map(|(k, f)| {
            let fields: Vec<J> = f
                .fields
                .iter()
                .map(|x| serde_json::json!([x.type_name, x.array_size, x.name]))
                .collect();
            (k.clone(), J::from(fields))
        })
        .collect();
    eq("message_formats", J::Object(mf), &s["message_formats"]);
    let topics: Vec<J> = u
        .datasets
        .iter()
        .map(|d| {
            let ts: Vec<u64> = d.timestamps().collect();
            let fields: Vec<J> = d
                .fields()
                .iter()
                .map(|f| serde_json::json!([f.name, f.ty.c_name()]))
                .collect();
            serde_json::json!({
                "name": d.name, "multi_id": d.multi_id, "msg_id": d.msg_id,
                "n_samples": d.len(), "first_timestamp_us": ts.first(),
                "last_timestamp_us": ts.last(), "fields": fields,
            })
        })
        .collect();
    eq("topics", J::from(topics), &s["topics"]);
    for c in s["gps_checksums"].as_array().into_iter().flatten() {
        let name = c["name"].as_str().unwrap_or_default();
        let mid = c["multi_id"].as_u64().unwrap_or(0) as u8;
        let Some(d) = u.dataset(name, mid) else {
            m.push(format!("gps_checksums: no dataset {name}[{mid}]"));
            continue;
        };
        eq(&format!("{name} count"), J::from(d.len()), &c["count"]);
        let tsum: u128 = d.timestamps().map(|t| t as u128).sum();
        eq(
            &format!("{name} timestamp_sum_exact"),
            J::from(tsum as u64),
            &c["timestamp_sum_exact"],
        );
        for (field, want) in c["sums"].as_object().into_iter().flatten() {
            let Some(f) = d.layout.field(field) else {
                m.push(format!("{name}: no field {field}"));
                continue;
            };
            let vals = d.column(field).unwrap_or_default();
            eq(
                &format!("{name}.{field} type"),
                J::from(numpy_type(f.ty)),
                &want["type"],
            );
            if let Some(exact) = want.get("exact_int_sum") {
                let sum: i128 = vals.iter().filter_map(|v| v.as_i128()).sum();
                let theirs = exact
                    .as_i64()
                    .map(i128::from)
                    .or(exact.as_u64().map(i128::from));
                if Some(sum) != theirs {
                    m.push(format!(
                        "{name}.{field} exact_int_sum: ours {sum}, pyulog {exact}"
                    ));
                }
            } else {
                let xs: Vec<f64> = vals.iter().map(|v| v.as_f64()).collect();
                let nan = xs.iter().filter(|x| x.is_nan()).count();
                let finite: Vec<f64> = xs.iter().copied().filter(|x| !x.is_nan()).collect();
                eq(
                    &format!("{name}.{field} nan_count"),
                    J::from(nan),
                    &want["nan_count"],
                );
                // Exact comparison: both sides are correctly rounded sums of the same values.
                let ours = if nan > 0 {
                    f64::NAN
                } else {
                    fsum(finite.iter().copied())
                };
                match want["fsum"].as_f64() {
                    Some(t) if close(&J::from(ours), &J::from(t)) => {}
                    None if ours.is_nan() => {}
                    t => m.push(format!("{name}.{field} fsum: ours {ours:?}, pyulog {t:?}")),
                }
                let min = finite.iter().copied().fold(f64::INFINITY, f64::min);
                let max = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if !finite.is_empty() {
                    eq(&format!("{name}.{field} min"), J::from(min), &want["min"]);
                    eq(&format!("{name}.{field} max"), J::from(max), &want["max"]);
                }
            }
        }
    }
}

fn read_json(p: &Path) -> J {
    serde_json::from_str(&std::fs::read_to_string(p).expect("reference json")).expect("json")
}

#[test]
fn ulog_every_shared_log_matches_pyulog_summary() {
    let Some(shared) = shared() else { return };
    let mut all = Vec::new();
    for (log, refdir) in shared_logs(&shared) {
        let data = std::fs::read(&log).unwrap();
        let u = Ulog::parse(&data, &log.display().to_string()).unwrap();
        let s = read_json(&refdir.join("summary.json"));
        for b in compare_summary(&u, &s) {
            all.push(format!("{}: {b}", log.display()));
        }
    }
    assert!(
        all.is_empty(),
        "{} mismatches:\n{}",
        all.len(),
        all.join("\n")
    );
}

#[test]
fn ulog_truncated_log_reads_what_pyulog_reads_and_reports_the_cut() {
    let Some(shared) = shared() else { return };
    let p = shared.join("data/ulog/derived_truncated_sample_log_small.ulg");
    let data = std::fs::read(&p).unwrap();
    let u = Ulog::parse(&data, "cut.ulg").unwrap();
    // PROVENANCE.md: pyulog reads 20 of the 32 GPS samples and sets no corruption flag.
    assert_eq!(u.dataset("vehicle_gps_position", 0).unwrap().len(), 20);
    assert!(!u.file_corruption);
    // The cut is the only loss: one message whose header starts before byte 600001 and
    // whose body would run past it.
    assert_eq!(u.damage.records.len(), 1, "{:?}", u.damage.records);
    let d = &u.damage.records[0];
    assert_eq!(d.kind, DamageKind::Truncated);
    assert_eq!(d.offset + d.len, 600_001);
    assert_eq!(d.msg_type, Some(b'D'));
    // The full log has a message starting at that very offset (so the cut is mid-message).
    let full = std::fs::read(shared.join("data/ulog/pyulog_sample_log_small.ulg")).unwrap();
    assert_eq!(&full[..600_001], &data[..]);
    let mut dec = Decoder::new(TopicFilter::All);
    let mut pos = 0usize;
    let mut starts = Vec::new();
    loop {
        let step = dec.decode(&full[pos..], true).unwrap();
        if let Event::Message(m) = &step.event {
            starts.push(m.offset);
        }
        pos += step.consumed;
        if step.event == Event::End {
            break;
        }
    }
    assert!(starts.contains(&d.offset));
}

/// The shared log with `len` bytes overwritten by `0xA5` at `at`, in a temp dir.
fn corrupt_copy(full: &[u8], at: usize, len: usize) -> Vec<u8> {
    let mut bad = full.to_vec();
    for b in &mut bad[at..at + len] {
        *b = 0xA5;
    }
    bad
}

/// Header offsets of every data message of a sound log, by (topic, multi_id).
fn data_offsets(data: &[u8]) -> Vec<(u64, String, u8)> {
    let mut r = SliceReader::new(data, "x", TopicFilter::All);
    let mut v = Vec::new();
    while let Some(item) = r.next().unwrap() {
        if let Item::Message {
            offset,
            sub: Some(s),
            msg: Message::Data { .. },
            ..
        } = item
        {
            let sub = r.decoder().subscription_at(s).unwrap();
            v.push((offset, sub.name.clone(), sub.multi_id));
        }
    }
    v
}

#[test]
fn ulog_corrupt_copy_is_read_to_the_end_with_the_damage_reported() {
    let Some(shared) = shared() else { return };
    let full = std::fs::read(shared.join("data/ulog/pyulog_sample_log_small.ulg")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // Two damaged spots in the data section: 4000 bytes at 400 000 and 37 bytes at 700 000.
    let spots = [(400_000usize, 4000usize), (700_000, 37)];
    let mut bad = full.clone();
    for (at, len) in spots {
        bad = corrupt_copy(&bad, at, len);
    }
    let path = dir.path().join("corrupt.ulg");
    std::fs::write(&path, &bad).unwrap();
    let clean = Ulog::parse(&full, "clean").unwrap();
    let reread = std::fs::read(&path).unwrap();
    let u = Ulog::parse(&reread, "corrupt").unwrap();
    assert!(u.file_corruption);
    // Every damaged spot ends inside a reported loss, which starts at the first header the
    // damage destroyed (a message whose header is intact before the spot is read).
    for (at, len) in spots {
        let end = (at + len) as u64;
        assert!(
            u.damage
                .records
                .iter()
                .any(|d| d.offset >= at as u64 && d.offset < end && d.offset + d.len >= end),
            "spot {at}+{len} not reported: {:?}",
            u.damage.records
        );
    }
    // What is lost is exactly the messages whose header lies in a damaged spot: every other
    // sample of every topic is read (a message whose body alone is overwritten still reads,
    // with wrong values; ULog has no checksums).
    let offs = data_offsets(&full);
    for d in &clean.datasets {
        let lost = offs
            .iter()
            .filter(|(o, n, m)| {
                n == &d.name
                    && *m == d.multi_id
                    && spots.iter().any(|(at, len)| {
                        let (a, b) = (*at as u64, (*at + *len) as u64);
                        *o + 5 > a && *o < b
                    })
            })
            .count();
        let got = u.dataset(&d.name, d.multi_id).map_or(0, |x| x.len());
        assert_eq!(got, d.len() - lost, "{}[{}]", d.name, d.multi_id);
    }
    // The GPS extraction says what happened.
    let t = read_ulog_gps(&bad, "corrupt.ulg", &UlogGpsOptions::default()).unwrap();
    assert!(
        t.warnings.iter().any(|w| w.contains("damaged log")),
        "{:?}",
        t.warnings
    );
}

/// Drives the decoder with one more byte per call, whatever it asks for.
fn decode_byte_by_byte(data: &[u8]) -> (Vec<(Event, Vec<u8>)>, Decoder) {
    let mut dec = Decoder::new(TopicFilter::All);
    let mut out = Vec::new();
    let (mut start, mut end) = (0usize, 0usize);
    loop {
        let eof = end == data.len();
        let step = dec.decode(&data[start..end], eof).unwrap();
        let body = match &step.event {
            Event::Message(m) => data[start + m.body.start..start + m.body.end].to_vec(),
            _ => Vec::new(),
        };
        start += step.consumed;
        match step.event {
            Event::NeedMore(_) => end += 1,
            Event::End => break,
            ev => {
                let ev = match ev {
                    Event::Message(mut m) => {
                        m.body = 0..0;
                        Event::Message(m)
                    }
                    e => e,
                };
                out.push((ev, body));
            }
        }
    }
    (out, dec)
}

fn decode_whole(data: &[u8]) -> (Vec<(Event, Vec<u8>)>, Decoder) {
    let mut dec = Decoder::new(TopicFilter::All);
    let mut out = Vec::new();
    let mut pos = 0;
    loop {
        let step = dec.decode(&data[pos..], true).unwrap();
        let body = match &step.event {
            Event::Message(m) => data[pos + m.body.start..pos + m.body.end].to_vec(),
            _ => Vec::new(),
        };
        pos += step.consumed;
        match step.event {
            Event::End => break,
            Event::NeedMore(_) => panic!("NeedMore with eof"),
            Event::Message(mut m) => {
                m.body = 0..0;
                out.push((Event::Message(m), body));
            }
            ev => out.push((ev, body)),
        }
    }
    (out, dec)
}

#[test]
fn ulog_byte_by_byte_streaming_gives_the_whole_file_result() {
    let Some(shared) = shared() else { return };
    let full = std::fs::read(shared.join("data/ulog/pyulog_sample_log_small.ulg")).unwrap();
    let mut inputs: Vec<(String, Vec<u8>)> = vec![(
        "corrupt".into(),
        corrupt_copy(&corrupt_copy(&full, 400_000, 4000), 700_000, 37),
    )];
    for (log, _) in shared_logs(&shared) {
        inputs.push((log.display().to_string(), std::fs::read(&log).unwrap()));
    }
    for (name, data) in inputs {
        let (a, da) = decode_whole(&data);
        let (b, db) = decode_byte_by_byte(&data);
        assert!(a == b, "{name}: events differ");
        assert_eq!(da.damage(), db.damage(), "{name}");
        assert_eq!(da.message_counts(), db.message_counts(), "{name}");
        // And the `Read` convenience, one byte per read call, builds the same log.
        let whole = Ulog::parse(&data, &name).unwrap();
        let mut r = StreamReader::with_chunk(&data[..], &name, TopicFilter::All, 1);
        let streamed = Ulog::read_from(&mut r, &name).unwrap();
        assert!(whole == streamed, "{name}: streamed log differs");
    }
}

#[test]
fn ulog_gps_of_the_70mai_drive_reproduces_the_reference_series() {
    let Some(shared) = shared() else { return };
    let p = shared.join("data/derived/drive_70mai_v1_11.ulg");
    let data = std::fs::read(&p).unwrap();
    let t = read_ulog_gps(&data, "drive_70mai_v1_11.ulg", &UlogGpsOptions::default()).unwrap();
    assert!(t.name.contains("vehicle_gps_position[0]"), "{}", t.name);
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    // ref/drive_70mai_v1_11.csv: one row per fix, time_s from the first fix (%.3f),
    // speed_kmh = vel_m_s × 3.6 (%.6f).
    let csv =
        std::fs::read_to_string(shared.join("data/derived/ref/drive_70mai_v1_11.csv")).unwrap();
    let rows: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert_eq!(t.fixes.len(), rows.len());
    let t0 = t.fixes[0].time_s;
    for (f, (rt, rv)) in t.fixes.iter().zip(&rows) {
        assert!(
            (f.time_s - t0 - rt).abs() < 0.0005 + 1e-9,
            "time {} vs {rt}",
            f.time_s - t0
        );
        let v = f.speed_mps.unwrap() * 3.6;
        assert!((v - rv).abs() < 0.0000005 + 1e-9, "speed {v} vs {rv}");
    }
    // ref/drive_70mai_v1_11.json: first/last timestamps, UTC and lat/lon sums.
    let j = read_json(&shared.join("data/derived/ref/drive_70mai_v1_11.json"));
    assert_eq!(t0, j["first_timestamp_us"].as_f64().unwrap() / 1e6);
    assert_eq!(
        t.fixes[0].utc_s,
        Some(j["first_time_utc_usec"].as_f64().unwrap() / 1e6)
    );
    let lat: f64 = fsum(t.fixes.iter().map(|f| f.lat_deg));
    assert!((lat - j["sum_lat_deg"].as_f64().unwrap()).abs() < 1e-6);
    let counts = Ulog::parse(&data, "x").unwrap().message_counts;
    for (k, v) in j["message_counts"].as_object().unwrap() {
        assert_eq!(
            counts.get(&k.as_bytes()[0]).copied(),
            v.as_u64(),
            "count of {k}"
        );
    }
}

#[test]
fn ulog_gps_fixes_match_the_gps_checksums_of_every_shared_log() {
    let Some(shared) = shared() else { return };
    for (log, refdir) in shared_logs(&shared) {
        let s = read_json(&refdir.join("summary.json"));
        let data = std::fs::read(&log).unwrap();
        for c in s["gps_checksums"].as_array().unwrap() {
            let topic = c["name"].as_str().unwrap().to_string();
            let opts = UlogGpsOptions {
                topic: Some(topic.clone()),
                multi_id: Some(c["multi_id"].as_u64().unwrap() as u8),
            };
            let t = read_ulog_gps(&data, "x", &opts).unwrap();
            let sums = &c["sums"];
            assert_eq!(
                t.fixes.len() as u64,
                c["count"].as_u64().unwrap(),
                "{} {topic}",
                log.display()
            );
            let ts: u128 = t
                .fixes
                .iter()
                .map(|f| (f.time_s * 1e6).round() as u128)
                .sum();
            assert_eq!(ts as u64, c["timestamp_sum_exact"].as_u64().unwrap());
            let (lat, scale) = if sums.get("lat").is_some() && sums["lat"]["type"] == "int32" {
                (&sums["lat"]["exact_int_sum"], 1e7)
            } else if sums.get("latitude_deg").is_some() {
                (&sums["latitude_deg"]["fsum"], 1.0)
            } else {
                (&sums["lat"]["fsum"], 1.0)
            };
            let ours = fsum(
                t.fixes
                    .iter()
                    .map(|f| (f.lat_deg * scale).round_ties_even_if(scale > 1.0)),
            );
            let want = lat.as_f64().unwrap();
            assert!(
                (ours - want).abs() <= want.abs() * 1e-12,
                "{} {topic}: lat {ours} vs {want}",
                log.display()
            );
            let fixes_with_type = t
                .fixes
                .iter()
                .filter_map(|f| f.fix_type)
                .map(|x| x as u64)
                .sum::<u64>();
            if let Some(ft) = sums.get("fix_type") {
                assert_eq!(fixes_with_type, ft["exact_int_sum"].as_u64().unwrap());
            }
        }
    }
}

trait RoundIf {
    fn round_ties_even_if(self, c: bool) -> f64;
}
impl RoundIf for f64 {
    fn round_ties_even_if(self, c: bool) -> f64 {
        if c {
            self.round()
        } else {
            self
        }
    }
}

fn same_content(a: &Ulog, b: &Ulog) -> Result<(), String> {
    macro_rules! same {
        ($f:ident) => {
            if a.$f != b.$f {
                return Err(format!("{} differs", stringify!($f)));
            }
        };
    }
    same!(file_version);
    same!(start_timestamp_us);
    same!(last_timestamp_us);
    same!(info);
    same!(info_multiple);
    same!(initial_parameters);
    same!(changed_parameters);
    same!(default_parameters);
    same!(formats);
    same!(logged_messages);
    same!(tagged_messages);
    same!(dropouts);
    same!(datasets);
    Ok(())
}

#[test]
fn ulog_write_then_read_gives_the_same_log() {
    let Some(shared) = shared() else { return };
    for (log, _) in shared_logs(&shared) {
        let data = std::fs::read(&log).unwrap();
        let a = Ulog::parse(&data, "a").unwrap();
        let bytes = a.write(Vec::new()).unwrap();
        let b = Ulog::parse(&bytes, "b").unwrap();
        same_content(&a, &b).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
        assert!(
            !b.file_corruption && b.damage.is_empty(),
            "{}",
            log.display()
        );
    }
}

/// A Python with pyulog 1.3.0, or `None` with the reason printed.
fn pyulog_python() -> Option<String> {
    // scripts/bench-ingest.sh installs pyulog into $CARGO_TARGET_DIR/bench-venv.
    let target = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| root().join("target").display().to_string());
    let candidates = [
        std::env::var("PYULOG_PYTHON").ok(),
        Some(format!("{target}/bench-venv/bin/python")),
        Some("python3".to_string()),
    ];
    for py in candidates.into_iter().flatten() {
        let ok = std::process::Command::new(&py)
            .args([
                "-c",
                "import importlib.metadata as m, sys; sys.exit(m.version('pyulog') != '1.3.0')",
            ])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(py);
        }
    }
    eprintln!("skipped: no python with pyulog 1.3.0 (set PYULOG_PYTHON, or run scripts/bench-ingest.sh once)");
    None
}

#[test]
fn ulog_pyulog_reads_what_the_writer_writes() {
    let Some(shared) = shared() else { return };
    let Some(py) = pyulog_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "pyulog_sample_log_small.ulg",
        "pyulog_sample_logging_tagged_and_default_params.ulg",
    ] {
        let data = std::fs::read(shared.join("data/ulog").join(name)).unwrap();
        let a = Ulog::parse(&data, name).unwrap();
        let out = dir.path().join(name);
        std::fs::write(&out, a.write(Vec::new()).unwrap()).unwrap();
        let script = r#"
import sys, json
from pyulog import ULog
u = ULog(sys.argv[1])
print(json.dumps({"corrupt": bool(u.file_corruption), "params": len(u.initial_parameters),
  "defaults": {str(k): len(v) for k, v in u._default_parameters.items()},
  "logged": len(u.logged_messages), "info": len(u.msg_info_dict),
  "topics": {f"{d.name}[{d.multi_id}]": len(d.data["timestamp"]) for d in u.data_list},
  "lat_sum": int(u.get_dataset("vehicle_gps_position").data["lat"].astype("int64").sum())}))
"#;
        let o = std::process::Command::new(&py)
            .args(["-c", script, out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let j: J = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["corrupt"], false);
        assert_eq!(j["params"], a.initial_parameters.len());
        assert_eq!(j["logged"], a.logged_messages.len());
        assert_eq!(j["info"], a.info.len());
        for d in &a.datasets {
            assert_eq!(
                j["topics"][format!("{}[{}]", d.name, d.multi_id)],
                d.len(),
                "{name} {}",
                d.name
            );
        }
        let lat: i64 = a
            .dataset("vehicle_gps_position", 0)
            .unwrap()
            .column("lat")
            .unwrap()
            .iter()
            .map(|v| v.as_i128().unwrap() as i64)
            .sum();
        assert_eq!(j["lat_sum"], lat);
    }
}

#[test]
fn ulog_pyulog_reads_the_demo_log() {
    let Some(py) = pyulog_python() else { return };
    let demo = root().join("data/kathmandu-demo.ulg");
    let script = "import sys; from pyulog import ULog; u = ULog(sys.argv[1]); \
        d = u.get_dataset('vehicle_gps_position'); \
        print(u.file_corruption, len(d.data['timestamp']), int(d.data['fix_type'].sum()))";
    let o = std::process::Command::new(&py)
        .args(["-c", script, demo.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 1407 fixes, 1405 of them 3D (fix_type 3) and two without a fix: 1405 × 3 = 4215.
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "False 1407 4215");
}

#[test]
fn ulog_not_a_ulog_file_is_an_error_naming_file_offset_and_type() {
    let e = Ulog::parse(b"PK\x03\x04 this is a zip file, not a log", "photo.zip").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("photo.zip: byte 0: header: not a ULog file"),
        "{msg}"
    );
    let e = Ulog::parse(b"ULog", "short.ulg").unwrap_err().to_string();
    assert!(
        e.contains("short.ulg: byte 0: header:") && e.contains("16"),
        "{e}"
    );
    // A log with an incompatible flag this reader does not know.
    let mut w = Writer::with_flags(
        Vec::new(),
        0,
        &FlagBits {
            incompat: [2, 0, 0, 0, 0, 0, 0, 0],
            ..Default::default()
        },
    )
    .unwrap();
    w.format_text("t:uint64_t timestamp;").unwrap();
    let bytes = w.finish().unwrap();
    let e = Ulog::parse(&bytes, "new.ulg").unwrap_err().to_string();
    assert!(
        e.starts_with("new.ulg: byte 16: B: unknown incompatible flag"),
        "{e}"
    );
}

#[test]
fn ulog_garbage_and_impossible_sizes_never_panic() {
    // A header followed by every kind of nonsense: random bytes, sizes beyond the end,
    // zero sizes, known types with short bodies.
    let mut w = Writer::new(Vec::new(), 5).unwrap();
    w.format_text("t:uint64_t timestamp;float x;").unwrap();
    w.add_logged(0, 1, "t").unwrap();
    let mut base = w.finish().unwrap();
    let mut seed = 0x1234_5678u32;
    for round in 0..200 {
        let mut data = base.clone();
        for _ in 0..(round % 50) {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            data.push((seed >> 24) as u8);
        }
        data.extend_from_slice(&[0xff, 0xff, b'D', 1, 0]);
        let _ = Ulog::parse(&data, "fuzz");
        let _ = read_ulog_gps(&data, "fuzz", &UlogGpsOptions::default());
    }
    base.extend_from_slice(&[2, 0, b'O']);
    let u = Ulog::parse(&base, "short").unwrap();
    assert_eq!(u.damage.records[0].kind, DamageKind::Truncated);
}

// ---- the `drivecycle ulog` commands against pyulog's own output ----

fn ulog_cli(args: &[&str]) -> String {
    ok(args)
}

#[test]
fn ulog_info_prints_what_ulog_info_v_prints() {
    let Some(shared) = shared() else { return };
    for (log, refdir) in shared_logs(&shared) {
        let ours = ulog_cli(&["ulog", "info", log.to_str().unwrap()]);
        let ours = ours
            .split("\nDamage (not in pyulog's output):")
            .next()
            .unwrap()
            .to_string();
        let theirs = std::fs::read_to_string(refdir.join("ulog_info_v.txt")).unwrap();
        assert_eq!(ours, theirs, "{}", log.display());
    }
}

#[test]
fn ulog_params_print_what_ulog_params_prints() {
    let Some(shared) = shared() else { return };
    for (log, refdir) in shared_logs(&shared) {
        let l = log.to_str().unwrap();
        for (args, file) in [
            (vec!["ulog", "params", l], "ulog_params.csv"),
            (
                vec!["ulog", "params", "-t", l],
                "ulog_params_timestamps.csv",
            ),
            (
                vec!["ulog", "params", "-d", "system", l],
                "ulog_params_default_system.csv",
            ),
            (
                vec!["ulog", "params", "-d", "current_setup", l],
                "ulog_params_default_current_setup.csv",
            ),
        ] {
            let r = refdir.join(file);
            if r.exists() {
                assert_eq!(
                    ulog_cli(&args),
                    std::fs::read_to_string(&r).unwrap(),
                    "{l} {file}"
                );
            } else {
                // pyulog exits 1 "Log does not contain default parameters" (commands.json).
                let o = run(&args);
                assert!(!o.status.success(), "{l} {file}");
                assert!(String::from_utf8_lossy(&o.stderr)
                    .contains("does not contain default parameters"));
            }
        }
    }
}

#[test]
fn ulog_messages_print_what_ulog_messages_prints() {
    let Some(shared) = shared() else { return };
    for (log, refdir) in shared_logs(&shared) {
        let ours = ulog_cli(&["ulog", "messages", log.to_str().unwrap()]);
        let theirs = std::fs::read_to_string(refdir.join("ulog_messages.txt")).unwrap();
        // Without network pyulog prints why it could not fetch PX4's event definitions.
        let theirs: String = theirs
            .lines()
            .filter(|l| !l.starts_with("Failed to get event parser"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(ours, theirs, "{}", log.display());
    }
}

#[test]
fn ulog_csv_writes_the_files_ulog2csv_writes() {
    let Some(shared) = shared() else { return };
    let mut compared = 0;
    for (log, refdir) in shared_logs(&shared) {
        let refcsv = refdir.join("csv");
        if !refcsv.is_dir() {
            continue;
        }
        let dir = tempfile::tempdir().unwrap();
        ulog_cli(&[
            "ulog",
            "csv",
            log.to_str().unwrap(),
            "-o",
            dir.path().to_str().unwrap(),
            "-m",
            "vehicle_gps_position,sensor_gps,vehicle_global_position",
        ]);
        let mut want: Vec<String> = std::fs::read_dir(&refcsv)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        let mut got: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        want.sort();
        got.sort();
        assert_eq!(got, want, "{}", log.display());
        for f in want {
            let a = std::fs::read_to_string(dir.path().join(&f)).unwrap();
            let b = std::fs::read_to_string(refcsv.join(&f)).unwrap();
            assert!(a == b, "{f} differs from ulog2csv's");
            compared += 1;
        }
    }
    assert!(compared >= 10, "only {compared} CSV files compared");
}

#[test]
fn ulog_demo_log_carries_the_kathmandu_cycle_and_its_bad_fixes() {
    // data/README.md: 1 Hz samples of cycles/kathmandu.csv (0.5 s steps), speed noise
    // σ = 0.08 m/s, a 350 m jump at t = 300 s, no fix at t = 700 and 701 s.
    let data = std::fs::read(root().join("data/kathmandu-demo.ulg")).unwrap();
    let t = read_ulog_gps(&data, "kathmandu-demo.ulg", &UlogGpsOptions::default()).unwrap();
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    assert_eq!(t.fixes.len(), 1407);
    let cycle = drivecycle_cycle::Cycle::load("kathmandu").unwrap();
    let t0 = t.fixes[0].time_s;
    for (k, f) in t.fixes.iter().enumerate() {
        // Timestamps are 1 s apart plus a few ms of jitter.
        assert!(
            (f.time_s - t0 - k as f64).abs() < 0.02,
            "fix {k} at {}",
            f.time_s - t0
        );
        let want = cycle.speed_mps[(2 * k).min(cycle.len() - 1)];
        let v = f.speed_mps;
        if k == 700 || k == 701 {
            assert_eq!(f.fix_type, Some(0));
            assert_eq!(v, None, "no fix, no velocity");
            continue;
        }
        assert_eq!(f.fix_type, Some(3));
        // 0.4 m/s is 5 σ of the speed noise.
        assert!((v.unwrap() - want).abs() < 0.4, "fix {k}: {v:?} vs {want}");
    }
    let dist = |a: &drivecycle_ingest::Fix, b: &drivecycle_ingest::Fix| {
        let m_lat = 6_371_008.8 * std::f64::consts::PI / 180.0;
        let dn = (a.lat_deg - b.lat_deg) * m_lat;
        let de = (a.lon_deg - b.lon_deg) * m_lat * a.lat_deg.to_radians().cos();
        dn.hypot(de)
    };
    let f = &t.fixes;
    assert!(dist(&f[300], &f[299]) > 300.0 && dist(&f[301], &f[299]) < 30.0);
    // Starts at Tinkune, ends at Radhe Radhe (within the 1.2 m noise, 5 σ).
    let tinkune = drivecycle_ingest::Fix {
        lat_deg: 27.6866,
        lon_deg: 85.3493,
        ..f[0]
    };
    let radhe = drivecycle_ingest::Fix {
        lat_deg: 27.6790,
        lon_deg: 85.4000,
        ..f[0]
    };
    assert!(dist(&f[0], &tinkune) < 9.0);
    assert!(dist(&f[f.len() - 1], &radhe) < 9.0);
}

#[test]
fn ulog_commands_on_the_derived_drive_print_what_pyulog_printed() {
    // derived/ref/drive_70mai_v1_11.ulog_info.txt: `ulog_info -v`, then `== ulog_params`
    // and `== ulog_messages` sections, all from pyulog 1.3.0.
    let Some(shared) = shared() else { return };
    let log = shared.join("data/derived/drive_70mai_v1_11.ulg");
    let l = log.to_str().unwrap();
    let text =
        std::fs::read_to_string(shared.join("data/derived/ref/drive_70mai_v1_11.ulog_info.txt"))
            .unwrap();
    let (info, rest) = text.split_once("\n== ulog_params\n").unwrap();
    let (params, messages) = rest.split_once("== ulog_messages\n").unwrap();
    assert_eq!(ulog_cli(&["ulog", "info", l]), info);
    assert_eq!(ulog_cli(&["ulog", "params", l]), params);
    assert_eq!(ulog_cli(&["ulog", "messages", l]), messages);
}

// ---- damage inside values: timestamps, bools, topic choice ----

/// Byte offset of the `timestamp` of the `n`th data message of `topic` (after the 3-byte
/// header and the 2-byte msg_id).
fn data_timestamp_offset(data: &[u8], topic: &str, n: usize) -> usize {
    let (off, ..) = data_offsets(data)
        .into_iter()
        .filter(|(_, t, _)| t == topic)
        .nth(n)
        .unwrap();
    off as usize + 5
}

/// Haversine length of a series of fixes, m (R = 6371 km, as the reference JSON uses).
fn haversine_m(f: &[drivecycle_ingest::Fix]) -> f64 {
    let r = 6_371_000.0_f64;
    f.windows(2)
        .map(|w| {
            let (p1, p2) = (w[0].lat_deg.to_radians(), w[1].lat_deg.to_radians());
            let dp = p2 - p1;
            let dl = (w[1].lon_deg - w[0].lon_deg).to_radians();
            let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
            2.0 * r * a.sqrt().asin()
        })
        .sum()
}

// One flipped bit in one GPS timestamp once made ingest keep 100 of 1,516 fixes (2.1 km of 43).
#[test]
fn ulog_one_flipped_gps_timestamp_costs_that_fix_not_the_track() {
    let Some(shared) = shared() else { return };
    let full = std::fs::read(shared.join("data/derived/drive_70mai_v1_11.ulg")).unwrap();
    let j = read_json(&shared.join("data/derived/ref/drive_70mai_v1_11.json"));
    let want_m = j["distance_haversine_m"].as_f64().unwrap();
    // Bit 40 set (the stamp jumps 12.7 days ahead), then a high bit cleared (back to boot), in
    // sample 100, and the same at the first and the last sample.
    for (n, bit) in [(100, 40), (100, 31), (0, 40), (1515, 40), (700, 62)] {
        let mut bad = full.clone();
        let at = data_timestamp_offset(&full, "vehicle_gps_position", n) + bit / 8;
        bad[at] ^= 1 << (bit % 8);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("flipped.ulg");
        std::fs::write(&p, &bad).unwrap();
        let data = std::fs::read(&p).unwrap();
        let t = read_ulog_gps(&data, "flipped.ulg", &UlogGpsOptions::default()).unwrap();
        assert_eq!(t.fixes.len(), 1515, "sample {n} bit {bit}");
        assert!(
            t.warnings
                .iter()
                .any(|w| w.contains("1 vehicle_gps_position[0] sample(s) dropped: timestamp")),
            "sample {n} bit {bit}: {:?}",
            t.warnings
        );
        let (trace, report) =
            drivecycle_ingest::clean(&t, &drivecycle_ingest::CleanOptions::default()).unwrap();
        assert_eq!(report.fixes_kept, 1515, "sample {n} bit {bit}");
        // Losing one of 1,516 fixes shortens the path by at most one fix interval (≤ 7 s at
        // ≤ 103 km/h, 200 m); the trace stays within 1 % of the reference haversine length.
        let got = haversine_m(&t.fixes);
        assert!(
            (got - want_m).abs() < 200.0,
            "sample {n} bit {bit}: {got} m"
        );
        assert!(
            (trace.distance_m() - want_m).abs() < 0.01 * want_m,
            "sample {n} bit {bit}: trace {} m vs {want_m} m",
            trace.distance_m()
        );
        assert!(
            report.span_s > 2400.0,
            "sample {n} bit {bit}: {}",
            report.span_s
        );
    }
}

// A bool byte that is neither 0 nor 1 was written as 1. pyulog 1.3.0 holds bools as int8
// (`_UNPACK_TYPES['bool'] = ['?', 1, np.int8]`), so `ulog2csv` writes the byte: checked by
// patching the same two bytes and running `ulog2csv -m actuator_armed`, which wrote
// `armed` as -1 and 2 in the first two rows.
#[test]
fn ulog_csv_writes_a_bool_byte_as_ulog2csv_does() {
    let Some(shared) = shared() else { return };
    let full = std::fs::read(shared.join("data/ulog/pyulog_sample_log_small.ulg")).unwrap();
    let mut bad = full.clone();
    // `armed` is at byte 12 of actuator_armed's fields (after the uint64 timestamp and the
    // uint32 armed_time_ms).
    for (n, byte) in [(0, 0xff), (1, 0x02)] {
        let at = data_timestamp_offset(&full, "actuator_armed", n) + 12;
        assert_eq!(bad[at], 1);
        bad[at] = byte;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bools.ulg");
    std::fs::write(&p, &bad).unwrap();
    let out = dir.path().join("csv");
    ulog_cli(&[
        "ulog",
        "csv",
        p.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-m",
        "actuator_armed",
    ]);
    let csv = std::fs::read_to_string(out.join("bools_actuator_armed_0.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head.iter().position(|h| *h == "armed").unwrap();
    let armed: Vec<&str> = lines.map(|l| l.split(',').nth(col).unwrap()).collect();
    assert_eq!(&armed[..3], &["-1", "2", "1"]);
}

// A receiver topic too short to use gave a failure with no fallback to the estimator.
#[test]
fn ulog_gps_falls_back_to_global_position_when_the_receiver_topic_is_too_short() {
    let Some(shared) = shared() else { return };
    // auterion_6ba1abc7: vehicle_gps_position 260 samples, vehicle_global_position 129
    // (PROVENANCE.md). Keep only the first 5 receiver samples by renaming the msg_id of the
    // rest to one no subscription has.
    let full =
        std::fs::read(shared.join("data/ulog/auterion_6ba1abc7-b433-4029-b8f5-3b2bb12d3b6c.ulg"))
            .unwrap();
    let t = read_ulog_gps(&full, "x", &UlogGpsOptions::default()).unwrap();
    assert!(t.name.contains("vehicle_gps_position[0]"), "{}", t.name);
    assert_eq!(t.fixes.len(), 260);
    let mut short = full.clone();
    let gps: Vec<u64> = data_offsets(&full)
        .into_iter()
        .filter(|(_, t, _)| t == "vehicle_gps_position")
        .map(|(o, ..)| o)
        .collect();
    for o in &gps[5..] {
        let at = *o as usize + 3;
        short[at..at + 2].copy_from_slice(&0xfff0u16.to_le_bytes());
    }
    let t = read_ulog_gps(&short, "x", &UlogGpsOptions::default()).unwrap();
    assert!(t.name.contains("vehicle_global_position[0]"), "{}", t.name);
    assert_eq!(t.fixes.len(), 129);
    assert!(
        t.warnings
            .iter()
            .any(|w| w.contains("too short to use")
                && w.contains("vehicle_gps_position[0] 5 usable")),
        "{:?}",
        t.warnings
    );
}

// Resynchronising through data whose formats were lost ran at 1.5–3 MB/s: each candidate
// checked up to 64 KiB of garbage as a subscription name.
#[test]
fn ulog_lost_formats_are_skipped_and_reported_fast() {
    let Some(shared) = shared() else { return };
    let full = std::fs::read(shared.join("data/ulog/pyulog_sample_log_small.ulg")).unwrap();
    // The format definitions lie between the first `F` (byte 626) and the first `A` (byte
    // 60954): found by walking the message headers (size u16, type u8) from byte 16.
    let bad = corrupt_copy(&full, 626, 60954 - 626);
    let t = std::time::Instant::now();
    let u = Ulog::parse(&bad, "lost").unwrap();
    let el = t.elapsed();
    assert!(u.datasets.iter().all(|d| d.is_empty()));
    let lost: u64 = u.damage.bytes.values().sum();
    assert!(lost > 600_000 && lost < bad.len() as u64, "{lost}");
    assert!(u.file_corruption);
    // 0.9 MB: 1.3 ms in a release build, about 600 ms before; a debug build on a loaded
    // machine stays well under 10 s.
    assert!(el.as_secs_f64() < 10.0, "{el:?}");
}
