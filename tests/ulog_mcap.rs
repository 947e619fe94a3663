//! `drivecycle ulog mcap`: every shared ULog converted, then read back with the `mcap` crate and
//! compared with the ULog reader field by field, sample by sample — the topic schemas decoded
//! by a ROS 1 definition parser written here (not the converter's), logged and tagged
//! messages, parameter changes, dropouts, GPS LocationFix, metadata.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use drivecycle_ingest::ulog::{pyfmt, BaseType, Dataset, Ulog, Value};
use serde_json::Value as J;

use crate::util::*;

fn shared_ulogs(shared: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = ["data/ulog", "data/derived"]
        .iter()
        .flat_map(|d| std::fs::read_dir(shared.join(d)).expect("shared ULog folder"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ulg"))
        .collect();
    v.sort();
    assert!(
        v.len() >= 13,
        "expected the 13 shared logs, found {}",
        v.len()
    );
    v
}

/// One field of a ROS 1 message definition.
#[derive(Debug)]
struct RosField {
    ty: String,
    len: Option<usize>,
    name: String,
}

/// Parses a ROS 1 definition as `gendeps --cat` writes it: the top-level fields, then
/// `===…` / `MSG: pkg/Type` sections. Keyed by type (`""` for the top level).
fn parse_ros1(def: &str) -> HashMap<String, Vec<RosField>> {
    let mut types: HashMap<String, Vec<RosField>> = HashMap::new();
    let mut cur = String::new();
    types.insert(cur.clone(), Vec::new());
    for line in def.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if line.starts_with("==") || line.starts_with('#') {
            continue;
        }
        if let Some(t) = line.strip_prefix("MSG: ") {
            cur = t.trim().to_string();
            types.insert(cur.clone(), Vec::new());
            continue;
        }
        let (ty, name) = line.split_once(' ').expect("`type name`");
        assert!(
            name.starts_with(|c: char| c.is_ascii_alphabetic())
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "field name `{name}` is not a ROS 1 name"
        );
        let (ty, len) = match ty.split_once('[') {
            Some((t, n)) => (
                t,
                Some(n.trim_end_matches(']').parse().expect("array size")),
            ),
            None => (ty, None),
        };
        types.get_mut(&cur).unwrap().push(RosField {
            ty: ty.to_string(),
            len,
            name: name.to_string(),
        });
    }
    types
}

/// Decodes ROS 1 serialized `b` (little-endian, packed, fixed arrays without a length) into
/// flattened `(name, type, value)` triples named as pyulog flattens (`esc[0].esc_rpm`).
fn decode_ros1(
    types: &HashMap<String, Vec<RosField>>,
    ty: &str,
    b: &[u8],
    at: &mut usize,
    prefix: &str,
    out: &mut Vec<(String, BaseType, Value)>,
) {
    for f in &types[ty] {
        let n = f.len.unwrap_or(1);
        for i in 0..n {
            let name = match f.len {
                Some(_) => format!("{prefix}{}[{i}]", f.name),
                None => format!("{prefix}{}", f.name),
            };
            let mut take = |k: usize| {
                let s = &b[*at..*at + k];
                *at += k;
                s
            };
            let (t, v) = match f.ty.as_str() {
                "int8" => (BaseType::Int8, Value::Int(take(1)[0] as i8 as i64)),
                "uint8" => (BaseType::UInt8, Value::UInt(take(1)[0] as u64)),
                "char" => (BaseType::Char, Value::Char(take(1)[0])),
                "bool" => (BaseType::Bool, Value::Bool(take(1)[0])),
                "int16" => (
                    BaseType::Int16,
                    Value::Int(i16::from_le_bytes(take(2).try_into().unwrap()) as i64),
                ),
                "uint16" => (
                    BaseType::UInt16,
                    Value::UInt(u16::from_le_bytes(take(2).try_into().unwrap()) as u64),
                ),
                "int32" => (
                    BaseType::Int32,
                    Value::Int(i32::from_le_bytes(take(4).try_into().unwrap()) as i64),
                ),
                "uint32" => (
                    BaseType::UInt32,
                    Value::UInt(u32::from_le_bytes(take(4).try_into().unwrap()) as u64),
                ),
                "int64" => (
                    BaseType::Int64,
                    Value::Int(i64::from_le_bytes(take(8).try_into().unwrap())),
                ),
                "uint64" => (
                    BaseType::UInt64,
                    Value::UInt(u64::from_le_bytes(take(8).try_into().unwrap())),
                ),
                "float32" => (
                    BaseType::Float,
                    Value::F32(f32::from_le_bytes(take(4).try_into().unwrap())),
                ),
                "float64" => (
                    BaseType::Double,
                    Value::F64(f64::from_le_bytes(take(8).try_into().unwrap())),
                ),
                nested => {
                    let p = match f.len {
                        Some(_) => format!("{prefix}{}[{i}].", f.name),
                        None => format!("{prefix}{}.", f.name),
                    };
                    decode_ros1(types, nested, b, at, &p, out);
                    continue;
                }
            };
            out.push((name, t, v));
        }
    }
}

/// A pyulog field name with every part renamed as ROS 1 needs (`_padding0` → `x_padding0`).
fn ros1_path(ulog_name: &str) -> String {
    ulog_name
        .split('.')
        .map(|part| {
            if part.starts_with('_') {
                format!("x{part}")
            } else {
                part.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(".")
}

/// One message: sequence, log time, publish time, data.
type Msg = (u32, u64, u64, Vec<u8>);

struct Read {
    /// Channel id → (topic, schema name, schema encoding, schema data, message encoding).
    channels: BTreeMap<u16, (String, String, String, Vec<u8>, String)>,
    /// Channel id → messages (sequence, log time, publish time, data), in file order.
    messages: BTreeMap<u16, Vec<Msg>>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
}

fn read_mcap(path: &Path) -> Read {
    let bytes = std::fs::read(path).unwrap();
    let mut r = Read {
        channels: BTreeMap::new(),
        messages: BTreeMap::new(),
        metadata: BTreeMap::new(),
    };
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a sound message");
        let s = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        r.channels.entry(m.channel.id).or_insert_with(|| {
            (
                m.channel.topic.clone(),
                s.name.clone(),
                s.encoding.clone(),
                s.data.to_vec(),
                m.channel.message_encoding.clone(),
            )
        });
        r.messages.entry(m.channel.id).or_default().push((
            m.sequence,
            m.log_time,
            m.publish_time,
            m.data.to_vec(),
        ));
    }
    let summary = mcap::Summary::read(&bytes)
        .expect("a summary")
        .expect("a summary section");
    for ix in &summary.metadata_indexes {
        let md = mcap::read::metadata(&bytes, ix).expect("a metadata record");
        assert!(
            r.metadata.insert(md.name.clone(), md.metadata).is_none(),
            "metadata record {} twice",
            md.name
        );
    }
    r
}

fn topic_of(d: &Dataset<'_>) -> String {
    if d.multi_id == 0 {
        format!("/{}", d.name)
    } else {
        format!("/{}/{}", d.name, d.multi_id)
    }
}

fn convert(log: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "ulog",
        "mcap",
        log.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    ok(&args);
}

/// The MCAP channels of each topic instance, in the order `Ulog` lists their datasets.
fn topic_channels(r: &Read) -> HashMap<String, Vec<u16>> {
    let mut m: HashMap<String, Vec<u16>> = HashMap::new();
    for (id, (topic, _, _, _, enc)) in &r.channels {
        if enc == "ros1" || (enc == "json" && r.channels[id].1.starts_with("ulog.")) {
            m.entry(topic.clone()).or_default().push(*id);
        }
    }
    m
}

fn chans_count(r: &Read, topic: &str) -> usize {
    r.channels
        .iter()
        .filter(|(_, c)| c.0 == topic)
        .map(|(id, _)| r.messages[id].len())
        .sum()
}

fn foxglove_level(ulog_level_name: &str) -> u64 {
    // foxglove.Log: UNKNOWN 0, DEBUG 1, INFO 2, WARNING 3, ERROR 4, FATAL 5.
    match ulog_level_name {
        "DEBUG" => 1,
        "INFO" | "NOTICE" => 2,
        "WARNING" => 3,
        "ERROR" => 4,
        "CRITICAL" | "ALERT" | "EMERGENCY" => 5,
        _ => 0,
    }
}

fn fox_ns(v: &J) -> u64 {
    v["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
        + v["timestamp"]["nsec"].as_u64().unwrap()
}

/// Everything but the topic samples: logged messages, parameter changes, dropouts, GPS fixes
/// and metadata, against the ULog reader.
fn check_the_rest(u: &Ulog<'_>, r: &Read, name: &str) {
    let by_topic = |t: &str| -> Vec<J> {
        r.channels
            .iter()
            .filter(|(_, c)| c.0 == t)
            .flat_map(|(id, _)| r.messages[id].iter())
            .map(|m| {
                let v: J = serde_json::from_slice(&m.3).unwrap();
                assert_eq!(fox_ns(&v), m.1, "{name} {t}: header time = log time");
                v
            })
            .collect()
    };
    // Logged strings, untagged and tagged, in one list.
    let mut want: Vec<(u64, u64, Option<u64>, String)> = u
        .logged_messages
        .iter()
        .chain(&u.tagged_messages)
        .map(|m| {
            (
                m.timestamp_us * 1000,
                foxglove_level(drivecycle_ingest::ulog::log_level_name(m.level)),
                m.tag.map(u64::from),
                m.text.clone(),
            )
        })
        .collect();
    let mut got: Vec<(u64, u64, Option<u64>, String)> = by_topic("/log")
        .iter()
        .map(|v| {
            (
                fox_ns(v),
                v["level"].as_u64().unwrap(),
                v["tag"].as_u64(),
                v["message"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    want.sort();
    got.sort();
    assert_eq!(got, want, "{name}: /log");
    for v in by_topic("/log") {
        match v["tag"].as_u64() {
            Some(t) => assert_eq!(v["name"], format!("tag {t}"), "{name}"),
            None => assert_eq!(v["name"], "log", "{name}"),
        }
    }
    // Parameter changes at the time the reader gives them.
    let got: Vec<(u64, String, Option<f64>)> = by_topic("/parameter_changes")
        .iter()
        .map(|v| {
            (
                fox_ns(v),
                v["name"].as_str().unwrap().into(),
                v["value"].as_f64(),
            )
        })
        .collect();
    let want: Vec<(u64, String, Option<f64>)> = u
        .changed_parameters
        .iter()
        .map(|c| (c.timestamp_us * 1000, c.name.clone(), c.value.as_f64()))
        .collect();
    assert_eq!(got, want, "{name}: /parameter_changes");
    let got: Vec<(u64, u64)> = by_topic("/dropouts")
        .iter()
        .map(|v| (fox_ns(v), v["duration_ms"].as_u64().unwrap()))
        .collect();
    let want: Vec<(u64, u64)> = u
        .dropouts
        .iter()
        .map(|d| (d.timestamp_us * 1000, d.duration_ms as u64))
        .collect();
    assert_eq!(got, want, "{name}: /dropouts");

    // GPS: one LocationFix per sample with a position, lat/lon computed here from the fields.
    for d in &u.datasets {
        if ![
            "vehicle_gps_position",
            "sensor_gps",
            "vehicle_global_position",
        ]
        .contains(&d.name.as_str())
        {
            continue;
        }
        let l = &d.layout;
        let deg = |lat: &str, lon: &str| -> Option<Vec<(f64, f64)>> {
            let (fa, fo) = (l.field(lat)?, l.field(lon)?);
            let scale = if fa.ty.is_float() { 1.0 } else { 1e-7 };
            Some(
                d.rows()
                    .map(|r| {
                        (
                            l.value(fa, r).unwrap().as_f64() * scale,
                            l.value(fo, r).unwrap().as_f64() * scale,
                        )
                    })
                    .collect(),
            )
        };
        let Some(pos) = deg("latitude_deg", "longitude_deg").or_else(|| deg("lat", "lon")) else {
            continue;
        };
        let want: Vec<(u64, f64, f64)> = d
            .timestamps()
            .zip(pos)
            .filter(|(_, (a, o))| {
                a.is_finite() && o.is_finite() && a.abs() <= 90.0 && o.abs() <= 180.0
            })
            .map(|(t, (a, o))| (t * 1000, a, o))
            .collect();
        let fixes = by_topic(&format!("{}/fix", topic_of(d)));
        let got: Vec<(u64, f64, f64)> = fixes
            .iter()
            .map(|v| {
                (
                    fox_ns(v),
                    v["latitude"].as_f64().unwrap(),
                    v["longitude"].as_f64().unwrap(),
                )
            })
            .collect();
        assert_eq!(got, want, "{name}: {}/fix", topic_of(d));
        let fix_channel = r
            .channels
            .values()
            .find(|c| c.0 == format!("{}/fix", topic_of(d)));
        if let Some(c) = fix_channel {
            assert_eq!(
                (c.1.as_str(), c.4.as_str()),
                ("foxglove.LocationFix", "json")
            );
        }
    }

    check_metadata(u, r, name);
}

/// The metadata records (info, parameters initial, changed and default, the file record)
/// against the ULog reader.
fn check_metadata(u: &Ulog<'_>, r: &Read, name: &str) {
    // Metadata: info, parameters (initial, changed, defaults), the file record.
    let md = &r.metadata;
    let strs =
        |m: &BTreeMap<String, drivecycle_ingest::ulog::InfoValue>| -> BTreeMap<String, String> {
            m.iter()
                .map(|(k, v)| (k.clone(), pyfmt::py_str(v)))
                .collect()
        };
    let info: BTreeMap<String, String> = u
        .info
        .iter()
        .map(|(k, (_, v))| (k.clone(), pyfmt::py_str(v)))
        .collect();
    assert_eq!(md["ulog.info"], info, "{name}: ulog.info");
    assert_eq!(md["ulog.parameters"], strs(&u.initial_parameters), "{name}");
    let multi: BTreeMap<String, String> = u
        .info_multiple
        .iter()
        .map(|(k, (_, v))| (k.clone(), pyfmt::py_nested_list(v)))
        .collect();
    assert_eq!(
        md.get("ulog.info_multiple").cloned().unwrap_or_default(),
        multi,
        "{name}: ulog.info_multiple"
    );
    let mut changed: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for c in &u.changed_parameters {
        changed.entry(c.name.clone()).or_default().push(format!(
            "[{}, {}]",
            c.timestamp_us,
            pyfmt::py_str(&c.value)
        ));
    }
    let changed: BTreeMap<String, String> = changed
        .into_iter()
        .map(|(k, v)| (k, format!("[{}]", v.join(", "))))
        .collect();
    assert_eq!(
        md.get("ulog.parameters.changed")
            .cloned()
            .unwrap_or_default(),
        changed,
        "{name}"
    );
    for (bit, key) in [(0u8, "system"), (1, "current_setup")] {
        assert_eq!(
            md.get(&format!("ulog.parameters.default.{key}"))
                .cloned()
                .unwrap_or_default(),
            u.default_parameters.get(&bit).map(strs).unwrap_or_default(),
            "{name}: default parameters {key}"
        );
    }
    let f = &md["ulog.file"];
    assert_eq!(
        f["start_timestamp_us"],
        u.start_timestamp_us.to_string(),
        "{name}"
    );
    assert_eq!(
        f["last_timestamp_us"],
        u.last_timestamp_us.to_string(),
        "{name}"
    );
    assert_eq!(
        f["file_corruption"],
        u.file_corruption.to_string(),
        "{name}"
    );
    assert_eq!(f["sync_count"], u.sync_count.to_string(), "{name}");
    assert_eq!(f["dropouts"], u.dropouts.len().to_string(), "{name}");
    assert_eq!(f["damage"], u.damage.summary_lines().join("; "), "{name}");
}

#[test]
fn every_field_of_every_sample_reads_back_from_mcap() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mut totals = (0usize, 0usize, 0usize, 0usize);
    for log in shared_ulogs(&shared) {
        let name = log.file_name().unwrap().to_string_lossy().into_owned();
        let out = dir.path().join(format!("{name}.mcap"));
        convert(&log, &out, &[]);
        let data = std::fs::read(&log).unwrap();
        let u = Ulog::parse(&data, &name).unwrap();
        let r = read_mcap(&out);
        let chans = topic_channels(&r);
        let mut seen: HashMap<String, usize> = HashMap::new();
        for d in &u.datasets {
            let topic = topic_of(d);
            let k = seen.entry(topic.clone()).or_default();
            let id = *chans
                .get(&topic)
                .and_then(|v| v.get(*k))
                .unwrap_or_else(|| panic!("{name}: no channel for {topic}"));
            *k += 1;
            let (_, schema_name, schema_enc, schema, _) = &r.channels[&id];
            assert_eq!(schema_enc, "ros1msg", "{name} {topic}");
            assert_eq!(schema_name, &format!("ulog/{}", d.name), "{name} {topic}");
            let types = parse_ros1(std::str::from_utf8(schema).unwrap());
            let msgs = &r.messages[&id];
            assert_eq!(msgs.len(), d.len(), "{name} {topic}: samples");
            for (i, (row, m)) in d.rows().zip(msgs).enumerate() {
                let t = d.layout.timestamp(row);
                assert_eq!(
                    (m.0 as usize, m.1, m.2),
                    (i, t * 1000, t * 1000),
                    "{name} {topic} #{i}"
                );
                let mut at = 0;
                let mut fields = Vec::new();
                decode_ros1(&types, "", &m.3, &mut at, "", &mut fields);
                assert_eq!(
                    at,
                    m.3.len(),
                    "{name} {topic} #{i}: the schema covers the message"
                );
                assert_eq!(fields.len(), d.layout.fields.len(), "{name} {topic}");
                for (f, (n, ty, v)) in d.layout.fields.iter().zip(&fields) {
                    assert_eq!(
                        (n.as_str(), *ty, *v),
                        (
                            ros1_path(&f.name).as_str(),
                            f.ty,
                            d.layout.value(f, row).unwrap()
                        ),
                        "{name} {topic} #{i}"
                    );
                }
                totals.2 += fields.len();
            }
            totals.1 += d.len();
        }
        // No topic channel beyond the datasets.
        assert_eq!(
            chans.values().map(Vec::len).sum::<usize>(),
            u.datasets.len(),
            "{name}: topic channels"
        );
        check_the_rest(&u, &r, &name);
        // Counts against pyulog 1.3.0's reference summary, where there is one.
        let stem = log.file_stem().unwrap().to_string_lossy().into_owned();
        let refs = [
            shared.join("data/ref").join(&stem),
            shared.join("data/derived/ref").join(&stem),
        ];
        if let Some(s) = refs
            .iter()
            .map(|d| d.join("summary.json"))
            .find(|p| p.exists())
        {
            let s: J = serde_json::from_slice(&std::fs::read(s).unwrap()).unwrap();
            let count = |t: &str| chans_count(&r, t);
            let logged = count("/log") as u64;
            assert_eq!(
                logged,
                s["n_logged_messages"].as_u64().unwrap()
                    + s["n_logged_messages_tagged"].as_u64().unwrap(),
                "{name}: /log against pyulog"
            );
            assert_eq!(
                count("/parameter_changes") as u64,
                s["n_changed_parameters"].as_u64().unwrap(),
                "{name}"
            );
            assert_eq!(
                count("/dropouts") as u64,
                s["n_dropouts"].as_u64().unwrap(),
                "{name}"
            );
            let mut pyulog: BTreeMap<String, u64> = BTreeMap::new();
            for t in s["topics"].as_array().unwrap() {
                let (n, id) = (t["name"].as_str().unwrap(), t["multi_id"].as_u64().unwrap());
                let topic = if id == 0 {
                    format!("/{n}")
                } else {
                    format!("/{n}/{id}")
                };
                *pyulog.entry(topic).or_default() += t["n_samples"].as_u64().unwrap();
            }
            pyulog.retain(|_, n| *n > 0);
            let ours: BTreeMap<String, u64> = chans
                .keys()
                .map(|t| (t.clone(), chans_count(&r, t) as u64))
                .collect();
            assert_eq!(ours, pyulog, "{name}: samples per topic against pyulog");
            totals.3 += 1;
        }
        totals.0 += 1;
    }
    eprintln!(
        "{} logs ({} with pyulog counts), {} samples, {} field values checked",
        totals.0, totals.3, totals.1, totals.2
    );
    assert!(totals.1 > 150_000, "{totals:?}");
}

/// A JSON value of a ULog field as the converter writes it: integers exactly, floats as the
/// shortest text of their own width, non-finite floats as null.
fn json_matches(j: &J, v: Value) -> bool {
    match v {
        Value::Int(x) => j.as_i64() == Some(x),
        Value::UInt(x) => j.as_u64() == Some(x),
        Value::Bool(x) | Value::Char(x) => j.as_u64() == Some(x as u64),
        Value::F32(x) if !x.is_finite() => j.is_null(),
        Value::F64(x) if !x.is_finite() => j.is_null(),
        Value::F32(x) => j.as_f64().map(|f| (f as f32).to_bits()) == Some(x.to_bits()),
        Value::F64(x) => j.as_f64().map(f64::to_bits) == Some(x.to_bits()),
    }
}

/// The JSON value at a pyulog field name (`esc[0].esc_rpm`).
fn json_at<'a>(mut j: &'a J, name: &str) -> &'a J {
    for part in name.split('.') {
        let (key, idx) = match part.split_once('[') {
            Some((k, i)) => (k, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
            None => (part, None),
        };
        j = &j[key];
        if let Some(i) = idx {
            j = &j[i];
        }
    }
    j
}

#[test]
fn json_encoding_holds_every_field_too() {
    let Some(shared) = shared() else { return };
    let dir = tempfile::tempdir().unwrap();
    // Nested arrays of types (esc_status), and a log with tagged messages and defaults.
    for log in [
        "auterion_esc_status_log.ulg",
        "pyulog_sample_logging_tagged_and_default_params.ulg",
    ] {
        let log = shared.join("data/ulog").join(log);
        let out = dir.path().join("j.mcap");
        convert(&log, &out, &["--encoding", "json", "--compression", "lz4"]);
        let data = std::fs::read(&log).unwrap();
        let u = Ulog::parse(&data, "log").unwrap();
        let r = read_mcap(&out);
        let chans = topic_channels(&r);
        let mut nested = 0;
        for d in &u.datasets {
            let topic = topic_of(d);
            let id = chans[&topic][0];
            let (_, schema_name, schema_enc, schema, enc) = &r.channels[&id];
            assert_eq!(
                (schema_name.as_str(), schema_enc.as_str(), enc.as_str()),
                (format!("ulog.{}", d.name).as_str(), "jsonschema", "json")
            );
            let schema: J = serde_json::from_slice(schema).unwrap();
            for (row, m) in d.rows().zip(&r.messages[&id]) {
                let j: J = serde_json::from_slice(&m.3).unwrap();
                for f in &d.layout.fields {
                    let v = d.layout.value(f, row).unwrap();
                    assert!(
                        json_matches(json_at(&j, &f.name), v),
                        "{topic} {}: {v:?} vs {}",
                        f.name,
                        json_at(&j, &f.name)
                    );
                    nested += f.name.contains("].") as usize;
                }
                assert_eq!(m.1, d.layout.timestamp(row) * 1000);
            }
            // The schema names every top-level key of the message.
            let props = schema["properties"].as_object().unwrap();
            let first: J = serde_json::from_slice(&r.messages[&id][0].3).unwrap();
            for k in first.as_object().unwrap().keys() {
                assert!(props.contains_key(k), "{topic}: `{k}` not in the schema");
            }
        }
        if log.ends_with("auterion_esc_status_log.ulg") {
            assert!(nested > 0, "esc_status has nested arrays of a type");
        }
        check_the_rest(&u, &r, "json");
    }
}

#[test]
fn tagged_messages_keep_their_tag() {
    // pyulog_sample_logging_tagged_and_default_params.ulg has 3 tagged strings
    // (`ulog_messages` lists them; pyulog's summary.json in ref/ counts them).
    let Some(shared) = shared() else { return };
    let log = shared.join("data/ulog/pyulog_sample_logging_tagged_and_default_params.ulg");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.mcap");
    convert(&log, &out, &[]);
    let r = read_mcap(&out);
    let log_ch = r.channels.iter().find(|(_, c)| c.0 == "/log").unwrap();
    assert_eq!(
        (log_ch.1 .1.as_str(), log_ch.1 .4.as_str()),
        ("foxglove.Log", "json")
    );
    let tagged: Vec<J> = r.messages[log_ch.0]
        .iter()
        .map(|m| serde_json::from_slice::<J>(&m.3).unwrap())
        .filter(|v| !v["tag"].is_null())
        .collect();
    // pyulog 1.3.0's reference summary: 3 tagged strings, all with tag 1.
    let summary: J = serde_json::from_slice(
        &std::fs::read(
            shared.join("data/ref/pyulog_sample_logging_tagged_and_default_params/summary.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(summary["n_logged_messages_tagged"], 3);
    assert_eq!(summary["logged_messages_tags"]["1"], 3);
    assert_eq!(tagged.len(), 3);
    assert!(tagged.iter().all(|v| v["tag"] == 1 && v["name"] == "tag 1"));
}

#[test]
fn help_says_what_goes_where_and_bad_input_names_the_file() {
    let h = ok(&["ulog", "mcap", "--help"]);
    for s in [
        "/log",
        "foxglove.Log",
        "foxglove.LocationFix",
        "/parameter_changes",
        "/dropouts",
        "ulog.parameters",
        "ros1msg",
        "x_padding0",
    ] {
        assert!(h.contains(s), "--help lacks `{s}`:\n{h}");
    }
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ulg");
    std::fs::write(&bad, b"not a ULog file at all").unwrap();
    let out = dir.path().join("bad.mcap");
    let o = run(&[
        "ulog",
        "mcap",
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.ulg") && e.contains("byte 0"), "{e}");
    assert!(!out.exists(), "no half-written output");
}
