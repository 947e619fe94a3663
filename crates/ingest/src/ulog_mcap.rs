//! A whole PX4 ULog as MCAP, for Foxglove and the MCAP tools, read and written as a stream.
//!
//! What goes where:
//! - every topic instance with samples is a channel, `/TOPIC` for instance 0 and `/TOPIC/N`
//!   for instance N, with a schema made from the log's format definitions (nested types and
//!   arrays as they are). Its messages' log and publish times are the sample's `timestamp`
//!   (µs, the log's boot clock) in ns, and its sequence numbers count the samples from 0.
//! - The default encoding is `ros1msg`: a ROS 1 message definition describes a ULog payload
//!   exactly (both are packed little-endian, fixed arrays carry no length), so each message is
//!   the logged payload byte for byte — nothing decoded, nothing rounded, NaN and odd bool bytes
//!   kept. [`McapEncoding::Json`] writes JSON Schema and JSON instead (larger and slower; see
//!   docs/ulog.md for the measurement).
//! - logged strings (`L`) and tagged ones (`C`, the tag in `name` and `tag`) are
//!   `foxglove.Log` messages on `/log`.
//! - GPS topics (`vehicle_gps_position`, `sensor_gps`, `vehicle_global_position`) are also
//!   `foxglove.LocationFix` on `/TOPIC[/N]/fix` for the Map panel.
//! - parameter changes are messages on `/parameter_changes`, dropouts on `/dropouts`.
//! - metadata records: `ulog.file` (header, flags, counts, damage), `ulog.info`,
//!   `ulog.info_multiple`, `ulog.parameters` (initial), `ulog.parameters.changed`,
//!   `ulog.parameters.default.system` / `.current_setup`.
//!
//! Memory stays bounded: the ULog is read through [`StreamReader`]'s buffer and the MCAP
//! writer holds one chunk; only info, parameters and counts are kept to the end.

use std::collections::{BTreeMap, HashMap};
use std::io::{Read, Write};
use std::sync::Arc;

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::write::NoSeek;
use drivecycle_ulog::{
    log_level_name, pyfmt, BaseType, Decoder, Field, Format, InfoValue, Item, Layout, Message,
    StreamReader, TopicFilter,
};

use crate::mcap::{FoxTime, LOCATION_FIX_SCHEMA};
use crate::ulog::{FieldMap, GPS_TOPICS};
use crate::IngestError;

/// How topic samples are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[non_exhaustive]
pub enum McapEncoding {
    /// ROS 1 message definitions with the raw ULog payload as the message (exact, smallest,
    /// fastest; Foxglove and the ROS 1 tools decode it).
    #[default]
    #[cfg_attr(feature = "clap", value(name = "ros1msg"))]
    Ros1Msg,
    /// JSON Schema and one JSON object per sample (NaN and ±inf become `null`).
    Json,
}

/// How MCAP chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[non_exhaustive]
pub enum McapCompression {
    /// zstd (smaller files; what the MCAP CLI writes by default).
    #[default]
    Zstd,
    /// LZ4 (faster to write and read).
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// Options of [`ulog_to_mcap`].
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct UlogMcapOptions {
    /// How topic samples are encoded.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = McapEncoding::Ros1Msg))]
    pub encoding: McapEncoding,
    /// Chunk compression.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = McapCompression::Zstd))]
    pub compression: McapCompression,
}

/// What [`ulog_to_mcap`] wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct UlogMcapSummary {
    /// Topic instances written as channels.
    pub topic_channels: usize,
    /// Topic samples written.
    pub samples: u64,
    /// `foxglove.Log` messages (logged plus tagged strings).
    pub log_messages: u64,
    /// Of those, tagged.
    pub tagged_messages: u64,
    /// `foxglove.LocationFix` messages.
    pub location_fixes: u64,
    /// Parameter changes written as messages.
    pub parameter_changes: u64,
    /// Dropouts written as messages.
    pub dropouts: u64,
    /// Metadata records.
    pub metadata_records: u64,
    /// ULog bytes read.
    pub bytes_read: u64,
    /// pyulog's `file_corruption` flag.
    pub file_corruption: bool,
    /// What damage cost, one line per kind (empty for a sound log).
    pub damage: Vec<String>,
}

/// `ulog mcap --json`: the log, the MCAP file, the seconds it took, and the summary.
#[derive(Debug, serde::Serialize)]
pub struct UlogMcapReport<'a> {
    pub log: String,
    pub output: String,
    pub seconds: f64,
    #[serde(flatten)]
    pub summary: &'a UlogMcapSummary,
}

impl UlogMcapSummary {
    /// A line of what went from the log `from` into the MCAP file `to` in `seconds`.
    pub fn describe(&self, from: &std::path::Path, to: &std::path::Path, seconds: f64) -> String {
        format!(
            "{} → {}: {} topic channels, {} samples, {} log messages ({} tagged), {} GPS fixes, \
             {} parameter changes, {} dropouts, {} metadata records; {:.1} MB read in {:.2} s",
            from.display(),
            to.display(),
            self.topic_channels,
            self.samples,
            self.log_messages,
            self.tagged_messages,
            self.location_fixes,
            self.parameter_changes,
            self.dropouts,
            self.metadata_records,
            self.bytes_read as f64 / 1e6,
            seconds
        )
    }
}

/// The MCAP topic of a ULog topic instance.
pub fn mcap_topic(name: &str, multi_id: u8) -> String {
    if multi_id == 0 {
        format!("/{name}")
    } else {
        format!("/{name}/{multi_id}")
    }
}

/// A ULog field or type name as a ROS 1 name (`[A-Za-z][A-Za-z0-9_]*`): other characters
/// become `_`, and a name not starting with a letter gets an `x` in front (`_padding0` is
/// `x_padding0`; Foxglove's ROS 1 parser rejects a leading underscore).
pub fn ros1_name(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s.insert(0, 'x');
    }
    s
}

fn ros1_type(t: BaseType) -> &'static str {
    match t {
        BaseType::Int8 => "int8",
        BaseType::UInt8 => "uint8",
        BaseType::Int16 => "int16",
        BaseType::UInt16 => "uint16",
        BaseType::Int32 => "int32",
        BaseType::UInt32 => "uint32",
        BaseType::Int64 => "int64",
        BaseType::UInt64 => "uint64",
        BaseType::Float => "float32",
        BaseType::Double => "float64",
        BaseType::Bool => "bool",
        BaseType::Char => "char",
    }
}

/// The fields of `f` that are in a data message: at the top level, trailing `_padding` fields
/// are not logged (the rule [`Layout::flatten`] follows).
fn logged_fields(f: &Format, top: bool) -> &[drivecycle_ulog::FormatField] {
    let mut n = f.fields.len();
    if top {
        while n > 0 && f.fields[n - 1].name.starts_with("_padding") {
            n -= 1;
        }
    }
    &f.fields[..n]
}

fn missing(name: &str) -> String {
    format!("no format definition for type `{name}`")
}

/// The ROS 1 definition of topic `topic`: its fields, then each nested type once after a
/// `===` line, as `gendeps --cat` writes them.
fn ros1_definition(topic: &str, formats: &HashMap<String, Format>) -> Result<String, String> {
    let mut out = String::new();
    let mut done: Vec<String> = Vec::new();
    let mut todo: Vec<String> = Vec::new();
    let mut name = topic.to_string();
    let mut top = true;
    loop {
        let f = formats.get(&name).ok_or_else(|| missing(&name))?;
        if !top {
            out.push_str(&format!(
                "{}\nMSG: ulog/{}\n",
                "=".repeat(80),
                ros1_name(&name)
            ));
        }
        let mut used: Vec<String> = Vec::new();
        for fld in logged_fields(f, top) {
            let ty = match BaseType::parse(&fld.type_name) {
                Some(t) => ros1_type(t).to_string(),
                None => {
                    if fld.type_name != topic
                        && !done.contains(&fld.type_name)
                        && !todo.contains(&fld.type_name)
                    {
                        todo.push(fld.type_name.clone());
                    }
                    format!("ulog/{}", ros1_name(&fld.type_name))
                }
            };
            let mut n = ros1_name(&fld.name);
            while used.contains(&n) {
                n.push('_');
            }
            used.push(n.clone());
            if fld.array_size > 0 {
                out.push_str(&format!("{ty}[{}] {n}\n", fld.array_size));
            } else {
                out.push_str(&format!("{ty} {n}\n"));
            }
        }
        done.push(name);
        top = false;
        match todo.pop() {
            Some(n) => name = n,
            None => break,
        }
    }
    Ok(out)
}

/// One step of writing a sample as JSON: literal text, or the next value of the payload.
#[derive(Debug, Clone)]
enum JsonOp {
    Lit(Vec<u8>),
    Val(BaseType),
}

/// How to write one topic's samples as JSON, and its JSON Schema.
#[derive(Debug)]
struct JsonPlan {
    ops: Vec<JsonOp>,
    schema: serde_json::Value,
}

fn json_plan(topic: &str, formats: &HashMap<String, Format>) -> Result<JsonPlan, String> {
    fn lit(ops: &mut Vec<JsonOp>, s: &str) {
        match ops.last_mut() {
            Some(JsonOp::Lit(v)) => v.extend_from_slice(s.as_bytes()),
            _ => ops.push(JsonOp::Lit(s.as_bytes().to_vec())),
        }
    }
    fn prim_schema(t: BaseType) -> serde_json::Value {
        if t.is_float() {
            serde_json::json!({"type": ["number", "null"]})
        } else {
            serde_json::json!({"type": "integer"})
        }
    }
    fn walk(
        name: &str,
        top: bool,
        formats: &HashMap<String, Format>,
        depth: usize,
        ops: &mut Vec<JsonOp>,
    ) -> Result<serde_json::Value, String> {
        // The decoder's layout of this topic already nests no deeper than this.
        if depth > 64 {
            return Err(format!("type `{name}` nests too deep"));
        }
        let f = formats.get(name).ok_or_else(|| missing(name))?;
        let mut props = serde_json::Map::new();
        lit(ops, "{");
        for (i, fld) in logged_fields(f, top).iter().enumerate() {
            if i > 0 {
                lit(ops, ",");
            }
            let key = serde_json::to_string(&fld.name).map_err(|e| e.to_string())?;
            lit(ops, &format!("{key}:"));
            let n = fld.array_size as usize;
            let one = |ops: &mut Vec<JsonOp>| -> Result<serde_json::Value, String> {
                match BaseType::parse(&fld.type_name) {
                    Some(t) => {
                        ops.push(JsonOp::Val(t));
                        Ok(prim_schema(t))
                    }
                    None => walk(&fld.type_name, false, formats, depth + 1, ops),
                }
            };
            let s = if n > 0 {
                lit(ops, "[");
                let mut item = serde_json::Value::Null;
                for k in 0..n {
                    if k > 0 {
                        lit(ops, ",");
                    }
                    item = one(ops)?;
                }
                lit(ops, "]");
                serde_json::json!({"type": "array", "items": item, "minItems": n, "maxItems": n})
            } else {
                one(ops)?
            };
            props.insert(fld.name.clone(), s);
        }
        lit(ops, "}");
        Ok(serde_json::json!({"type": "object", "properties": props}))
    }
    let mut ops = Vec::new();
    let mut schema = walk(topic, true, formats, 0, &mut ops)?;
    schema["title"] = serde_json::json!(format!("ulog.{topic}"));
    Ok(JsonPlan { ops, schema })
}

fn json_value(out: &mut Vec<u8>, t: BaseType, b: &[u8]) {
    use drivecycle_ulog::Value;
    let _ = match t.decode(b) {
        Some(Value::Int(v)) => write!(out, "{v}"),
        Some(Value::UInt(v)) => write!(out, "{v}"),
        Some(Value::F32(v)) if v.is_finite() => write!(out, "{v:?}"),
        Some(Value::F64(v)) if v.is_finite() => write!(out, "{v:?}"),
        Some(Value::Bool(v) | Value::Char(v)) => write!(out, "{v}"),
        _ => write!(out, "null"),
    };
}

impl JsonPlan {
    fn write(&self, payload: &[u8], out: &mut Vec<u8>) {
        out.clear();
        let mut at = 0;
        for op in &self.ops {
            match op {
                JsonOp::Lit(s) => out.extend_from_slice(s),
                JsonOp::Val(t) => {
                    json_value(out, *t, payload.get(at..).unwrap_or_default());
                    at += t.size();
                }
            }
        }
    }

    fn values(&self) -> usize {
        self.ops
            .iter()
            .filter(|o| matches!(o, JsonOp::Val(_)))
            .count()
    }
}

/// The `foxglove.Log` level of a ULog level byte (`'0'` emergency … `'7'` debug).
pub fn foxglove_log_level(level: u8) -> u8 {
    match level {
        b'7' => 1,
        b'5' | b'6' => 2,
        b'4' => 3,
        b'3' => 4,
        b'0'..=b'2' => 5,
        _ => 0,
    }
}

const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"level":{"type":"integer","minimum":0,"maximum":5},"message":{"type":"string"},"name":{"type":"string"},"file":{"type":"string"},"line":{"type":"integer","minimum":0},"tag":{"type":["integer","null"]},"ulog_level":{"type":"string"}}}"#;
const PARAM_SCHEMA: &str = r#"{"title":"drivecycle.UlogParameterChange","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"name":{"type":"string"},"type":{"type":"string"},"value":{"type":["number","null"]}}}"#;
const DROPOUT_SCHEMA: &str = r#"{"title":"drivecycle.UlogDropout","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"duration_ms":{"type":"integer","minimum":0}}}"#;

/// A channel of ULog samples and, for a GPS topic, its LocationFix channel.
struct Topic {
    name: String,
    multi_id: u8,
    layout: Arc<Layout>,
    channel: u16,
    seq: u32,
    json: Option<Arc<JsonPlan>>,
    gps: Option<Gps>,
}

struct Gps {
    channel: u16,
    seq: u32,
    map: FieldMap,
    epv: Option<Field>,
}

struct Converter<W: Write> {
    w: ::mcap::Writer<NoSeek<W>>,
    encoding: McapEncoding,
    origin: String,
    /// Subscription index → topic index.
    by_sub: Vec<Option<usize>>,
    topics: Vec<Topic>,
    /// Format name → (schema name, encoding, text), made once per format.
    schemas: HashMap<String, (u16, Option<Arc<JsonPlan>>)>,
    log: Option<(u16, u32)>,
    params: Option<(u16, u32)>,
    drops: Option<(u16, u32)>,
    last_timestamp_us: u64,
    start_timestamp_us: u64,
    file_version: u8,
    flags: drivecycle_ulog::FlagBits,
    info: BTreeMap<String, InfoValue>,
    info_multiple: BTreeMap<String, Vec<Vec<InfoValue>>>,
    initial: BTreeMap<String, InfoValue>,
    changed: Vec<(u64, String, InfoValue)>,
    defaults: BTreeMap<u8, BTreeMap<String, InfoValue>>,
    dropout_ms: u64,
    sync_count: u64,
    sum: UlogMcapSummary,
    buf: Vec<u8>,
}

fn ns(us: u64) -> u64 {
    us.saturating_mul(1000)
}

impl<W: Write> Converter<W> {
    fn err(&self, e: ::mcap::McapError) -> IngestError {
        IngestError::Format {
            origin: format!("{} (MCAP output)", self.origin),
            message: e.to_string(),
        }
    }

    fn json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<u16, IngestError> {
        let sid = self
            .w
            .add_schema(schema_name, "jsonschema", schema.as_bytes())
            .map_err(|e| self.err(e))?;
        self.w
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(|e| self.err(e))
    }

    fn put(&mut self, channel: u16, seq: u32, t_us: u64, body: &[u8]) -> Result<(), IngestError> {
        let h = MessageHeader {
            channel_id: channel,
            sequence: seq,
            log_time: ns(t_us),
            publish_time: ns(t_us),
        };
        self.w
            .write_to_known_channel(&h, body)
            .map_err(|e| self.err(e))
    }

    /// The topic for subscription `sub`, made on its first sample.
    fn topic(&mut self, sub: u32, dec: &Decoder) -> Result<Option<usize>, IngestError> {
        if let Some(Some(ix)) = self.by_sub.get(sub as usize) {
            return Ok(Some(*ix));
        }
        let Some(s) = dec.subscription_at(sub) else {
            return Ok(None);
        };
        // A topic subscribed again with the same layout goes on in the same channel, as
        // `Ulog` keeps it in the same dataset.
        let same = self
            .topics
            .iter()
            .position(|t| t.name == s.name && t.multi_id == s.multi_id && t.layout == s.layout);
        let ix = match same {
            Some(ix) => ix,
            None => self.new_topic(&s.name, s.multi_id, s.msg_id, s.layout.clone(), dec)?,
        };
        if self.by_sub.len() <= sub as usize {
            self.by_sub.resize(sub as usize + 1, None);
        }
        self.by_sub[sub as usize] = Some(ix);
        Ok(Some(ix))
    }

    fn new_topic(
        &mut self,
        name: &str,
        multi_id: u8,
        msg_id: u16,
        layout: Arc<Layout>,
        dec: &Decoder,
    ) -> Result<usize, IngestError> {
        let formats = dec.formats();
        let bad = |m: String| IngestError::Format {
            origin: self.origin.clone(),
            message: format!("topic `{name}`: {m}"),
        };
        let format = formats.get(name).ok_or_else(|| bad(missing(name)))?;
        let (schema_id, json) = match self.schemas.get(name) {
            Some((id, j)) => (*id, j.clone()),
            None => {
                let (id, json) = match self.encoding {
                    McapEncoding::Ros1Msg => {
                        let text = ros1_definition(name, formats).map_err(bad)?;
                        let id = self
                            .w
                            .add_schema(
                                &format!("ulog/{}", ros1_name(name)),
                                "ros1msg",
                                text.as_bytes(),
                            )
                            .map_err(|e| self.err(e))?;
                        (id, None)
                    }
                    McapEncoding::Json => {
                        let plan = json_plan(name, formats).map_err(bad)?;
                        if plan.values() != layout.fields.len() {
                            return Err(bad(format!(
                                "the schema has {} fields, the layout {}",
                                plan.values(),
                                layout.fields.len()
                            )));
                        }
                        let id = self
                            .w
                            .add_schema(
                                &format!("ulog.{name}"),
                                "jsonschema",
                                plan.schema.to_string().as_bytes(),
                            )
                            .map_err(|e| self.err(e))?;
                        (id, Some(Arc::new(plan)))
                    }
                };
                self.schemas.insert(name.to_string(), (id, json.clone()));
                (id, json)
            }
        };
        let topic = mcap_topic(name, multi_id);
        let mut md = BTreeMap::new();
        md.insert("ulog_topic".to_string(), name.to_string());
        md.insert("multi_id".to_string(), multi_id.to_string());
        md.insert("msg_id".to_string(), msg_id.to_string());
        md.insert("ulog_format".to_string(), format.to_definition());
        md.insert("payload_bytes".to_string(), layout.size.to_string());
        let enc = match self.encoding {
            McapEncoding::Ros1Msg => "ros1",
            McapEncoding::Json => "json",
        };
        let channel = self
            .w
            .add_channel(schema_id, &topic, enc, &md)
            .map_err(|e| self.err(e))?;
        let gps = match FieldMap::new(&layout) {
            Some(map) if GPS_TOPICS.contains(&name) => {
                let c = self.json_channel(
                    &format!("{topic}/fix"),
                    "foxglove.LocationFix",
                    LOCATION_FIX_SCHEMA,
                )?;
                Some(Gps {
                    channel: c,
                    seq: 0,
                    map,
                    epv: layout.field("epv").cloned(),
                })
            }
            _ => None,
        };
        self.topics.push(Topic {
            name: name.to_string(),
            multi_id,
            layout,
            channel,
            seq: 0,
            json,
            gps,
        });
        self.sum.topic_channels += 1;
        Ok(self.topics.len() - 1)
    }

    fn data(&mut self, sub: u32, payload: &[u8], dec: &Decoder) -> Result<(), IngestError> {
        let Some(ix) = self.topic(sub, dec)? else {
            return Ok(());
        };
        let mut buf = std::mem::take(&mut self.buf);
        let t = &mut self.topics[ix];
        let ts = t.layout.timestamp(payload);
        let (channel, seq) = (t.channel, t.seq);
        t.seq = t.seq.wrapping_add(1);
        let body: &[u8] = match &t.json {
            Some(plan) => {
                plan.write(payload, &mut buf);
                &buf
            }
            None => payload,
        };
        let fix = t.gps.as_mut().and_then(|g| {
            let f = g.map.fix(&t.layout, payload)?;
            let s = g.seq;
            g.seq = g.seq.wrapping_add(1);
            let epv = g
                .epv
                .as_ref()
                .and_then(|e| t.layout.value(e, payload))
                .map(|v| v.as_f64());
            Some((g.channel, s, f, epv))
        });
        let r = self.put(channel, seq, ts, body);
        self.buf = buf;
        r?;
        self.sum.samples += 1;
        if ts > self.last_timestamp_us {
            self.last_timestamp_us = ts;
        }
        if let Some((c, s, f, epv)) = fix {
            let frame = mcap_topic(&self.topics[ix].name, self.topics[ix].multi_id);
            // Covariance from the receiver's standard deviations when it gives them
            // (type 2, DIAGONAL_KNOWN), else unknown.
            let (cov, ty) = match (f.eph_m, epv) {
                (Some(h), Some(v)) if h.is_finite() && v.is_finite() => {
                    ([h * h, 0.0, 0.0, 0.0, h * h, 0.0, 0.0, 0.0, v * v], 2)
                }
                _ => ([0.0; 9], 0),
            };
            let mut m = serde_json::json!({
                "timestamp": FoxTime::from_ns(ns(ts)),
                "frame_id": frame,
                "latitude": f.lat_deg,
                "longitude": f.lon_deg,
                "altitude": f.alt_m.unwrap_or(0.0),
                "position_covariance": cov,
                "position_covariance_type": ty,
            });
            if let Some(v) = f.speed_mps.filter(|v| v.is_finite()) {
                m["speed"] = serde_json::json!(v);
            }
            self.put(c, s, ts, m.to_string().as_bytes())?;
            self.sum.location_fixes += 1;
        }
        Ok(())
    }

    fn counter(&mut self, which: u8) -> Result<(u16, u32), IngestError> {
        let (slot, topic, name, schema) = match which {
            0 => (self.log, "/log", "foxglove.Log", LOG_SCHEMA),
            1 => (
                self.params,
                "/parameter_changes",
                "drivecycle.UlogParameterChange",
                PARAM_SCHEMA,
            ),
            _ => (
                self.drops,
                "/dropouts",
                "drivecycle.UlogDropout",
                DROPOUT_SCHEMA,
            ),
        };
        let (c, s) = match slot {
            Some(x) => x,
            None => (self.json_channel(topic, name, schema)?, 0),
        };
        let next = Some((c, s.wrapping_add(1)));
        match which {
            0 => self.log = next,
            1 => self.params = next,
            _ => self.drops = next,
        }
        Ok((c, s))
    }

    fn logged(
        &mut self,
        level: u8,
        tag: Option<u16>,
        t_us: u64,
        text: &str,
    ) -> Result<(), IngestError> {
        let (c, s) = self.counter(0)?;
        let m = serde_json::json!({
            "timestamp": FoxTime::from_ns(ns(t_us)),
            "level": foxglove_log_level(level),
            "message": text,
            "name": tag.map_or_else(|| "log".to_string(), |t| format!("tag {t}")),
            "file": "",
            "line": 0,
            "tag": tag,
            "ulog_level": log_level_name(level),
        });
        self.put(c, s, t_us, m.to_string().as_bytes())?;
        self.sum.log_messages += 1;
        if tag.is_some() {
            self.sum.tagged_messages += 1;
        }
        Ok(())
    }

    fn item(&mut self, item: Item<'_>, dec: &Decoder) -> Result<(), IngestError> {
        let Item::Message {
            data_section,
            sub,
            msg,
            ..
        } = item
        else {
            if let Item::Header(h) = item {
                self.file_version = h.version;
                self.start_timestamp_us = h.timestamp_us;
                self.last_timestamp_us = h.timestamp_us;
            }
            return Ok(());
        };
        match msg {
            Message::Data { payload, .. } => {
                if let Some(s) = sub {
                    self.data(s, payload, dec)?;
                }
            }
            Message::FlagBits(f) if !data_section => self.flags = f,
            Message::Info { key, value, .. } => {
                self.info.insert(key, value);
            }
            Message::InfoMultiple {
                is_continued,
                key,
                value,
                ..
            } => {
                let values = self.info_multiple.entry(key).or_default();
                match values.last_mut() {
                    Some(last) if is_continued => last.push(value),
                    _ => values.push(vec![value]),
                }
            }
            Message::Parameter {
                key,
                type_name,
                value,
            } => {
                if data_section {
                    let t = self.last_timestamp_us;
                    let (c, s) = self.counter(1)?;
                    let m = serde_json::json!({
                        "timestamp": FoxTime::from_ns(ns(t)),
                        "name": key,
                        "type": type_name,
                        "value": value.as_f64().filter(|v| v.is_finite()),
                    });
                    self.put(c, s, t, m.to_string().as_bytes())?;
                    self.sum.parameter_changes += 1;
                    self.changed.push((t, key, value));
                } else {
                    self.initial.insert(key, value);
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
                        self.defaults
                            .entry(bit)
                            .or_default()
                            .insert(key.clone(), value.clone());
                    }
                }
            }
            Message::Logging {
                level,
                timestamp_us,
                text,
            } if data_section => self.logged(level, None, timestamp_us, &text)?,
            Message::LoggingTagged {
                level,
                tag,
                timestamp_us,
                text,
            } if data_section => self.logged(level, Some(tag), timestamp_us, &text)?,
            Message::Sync if data_section => self.sync_count += 1,
            Message::Dropout { duration_ms } if data_section => {
                let t = self.last_timestamp_us;
                let (c, s) = self.counter(2)?;
                let m = serde_json::json!({
                    "timestamp": FoxTime::from_ns(ns(t)),
                    "duration_ms": duration_ms,
                });
                self.put(c, s, t, m.to_string().as_bytes())?;
                self.sum.dropouts += 1;
                self.dropout_ms += duration_ms as u64;
            }
            _ => {}
        }
        Ok(())
    }

    fn metadata(&mut self, name: &str, kv: BTreeMap<String, String>) -> Result<(), IngestError> {
        self.w
            .write_metadata(&Metadata {
                name: name.to_string(),
                metadata: kv,
            })
            .map_err(|e| self.err(e))?;
        self.sum.metadata_records += 1;
        Ok(())
    }

    fn finish(mut self, dec: &Decoder) -> Result<UlogMcapSummary, IngestError> {
        self.sum.file_corruption = dec.corrupt();
        self.sum.damage = dec.damage().summary_lines();
        self.sum.bytes_read = dec.position();
        let hex = |b: &[u8; 8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
        let mut file = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            file.insert(k.to_string(), v);
        };
        put("origin", self.origin.clone());
        put("file_version", self.file_version.to_string());
        put("start_timestamp_us", self.start_timestamp_us.to_string());
        put("last_timestamp_us", self.last_timestamp_us.to_string());
        put("compat_flags", hex(&self.flags.compat));
        put("incompat_flags", hex(&self.flags.incompat));
        put(
            "appended_offsets",
            format!("{:?}", self.flags.appended_offsets),
        );
        put("file_corruption", self.sum.file_corruption.to_string());
        put("sync_count", self.sync_count.to_string());
        put("dropouts", self.sum.dropouts.to_string());
        put("dropout_total_ms", self.dropout_ms.to_string());
        put("bytes_read", self.sum.bytes_read.to_string());
        put("damage", self.sum.damage.join("; "));
        put(
            "converter",
            concat!("drivecycle-ingest ", env!("CARGO_PKG_VERSION")).to_string(),
        );
        self.metadata("ulog.file", file)?;
        let strs = |m: &BTreeMap<String, InfoValue>| {
            m.iter()
                .map(|(k, v)| (k.clone(), pyfmt::py_str(v)))
                .collect::<BTreeMap<_, _>>()
        };
        let info = strs(&self.info);
        self.metadata("ulog.info", info)?;
        if !self.info_multiple.is_empty() {
            let kv = self
                .info_multiple
                .iter()
                .map(|(k, v)| (k.clone(), pyfmt::py_nested_list(v)))
                .collect();
            self.metadata("ulog.info_multiple", kv)?;
        }
        let initial = strs(&self.initial);
        self.metadata("ulog.parameters", initial)?;
        if !self.changed.is_empty() {
            let mut kv: BTreeMap<String, Vec<String>> = BTreeMap::new();
            for (t, k, v) in &self.changed {
                kv.entry(k.clone())
                    .or_default()
                    .push(format!("[{t}, {}]", pyfmt::py_str(v)));
            }
            let kv = kv
                .into_iter()
                .map(|(k, v)| (k, format!("[{}]", v.join(", "))))
                .collect();
            self.metadata("ulog.parameters.changed", kv)?;
        }
        let defaults = std::mem::take(&mut self.defaults);
        for (bit, m) in &defaults {
            let name = match bit {
                0 => "ulog.parameters.default.system".to_string(),
                1 => "ulog.parameters.default.current_setup".to_string(),
                b => format!("ulog.parameters.default.bit{b}"),
            };
            self.metadata(&name, strs(m))?;
        }
        self.w.finish().map_err(|e| self.err(e))?;
        Ok(self.sum)
    }
}

/// Converts the ULog read from `input` (named `origin` in errors) into MCAP written to `out`,
/// in one pass with bounded memory (see the module documentation for what goes where).
pub fn ulog_to_mcap<R: Read, W: Write>(
    input: R,
    origin: &str,
    out: W,
    opts: &UlogMcapOptions,
) -> Result<UlogMcapSummary, IngestError> {
    let compression = match opts.compression {
        McapCompression::Zstd => Some(::mcap::Compression::Zstd),
        McapCompression::Lz4 => Some(::mcap::Compression::Lz4),
        McapCompression::None => None,
    };
    let w = ::mcap::WriteOptions::new()
        .library(concat!("drivecycle-ingest/", env!("CARGO_PKG_VERSION")))
        // No profile: the ros1 profile would have every channel ROS 1, and /log is JSON.
        .compression(compression)
        // Written in one pass to any `Write` (a pipe too): each chunk is finished in memory.
        .disable_seeking(true)
        .create(NoSeek::new(out))
        .map_err(|e| IngestError::Format {
            origin: format!("{origin} (MCAP output)"),
            message: e.to_string(),
        })?;
    let mut c = Converter {
        w,
        encoding: opts.encoding,
        origin: origin.to_string(),
        by_sub: Vec::new(),
        topics: Vec::new(),
        schemas: HashMap::new(),
        log: None,
        params: None,
        drops: None,
        last_timestamp_us: 0,
        start_timestamp_us: 0,
        file_version: 0,
        flags: Default::default(),
        info: BTreeMap::new(),
        info_multiple: BTreeMap::new(),
        initial: BTreeMap::new(),
        changed: Vec::new(),
        defaults: BTreeMap::new(),
        dropout_ms: 0,
        sync_count: 0,
        sum: UlogMcapSummary::default(),
        buf: Vec::new(),
    };
    let mut r = StreamReader::new(input, origin, TopicFilter::All);
    while let Some((item, dec)) = r.next()? {
        c.item(item, dec)?;
    }
    c.finish(r.decoder())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn formats(defs: &[&str]) -> HashMap<String, Format> {
        defs.iter()
            .map(|d| {
                let f = Format::parse(d.as_bytes()).unwrap();
                (f.name.clone(), f)
            })
            .collect()
    }

    #[test]
    fn ros1_definition_of_nested_arrays_drops_only_trailing_top_padding() {
        // Shaped like PX4's esc_status: the inner padding is in every element, the outer
        // trailing padding is not logged.
        let f = formats(&[
            "esc_report:uint32_t esc_rpm;float esc_voltage;uint8_t[3] _padding0;",
            "esc_status:uint64_t timestamp;uint8_t esc_count;esc_report[2] esc;bool armed;uint8_t[7] _padding0;",
        ]);
        let text = ros1_definition("esc_status", &f).unwrap();
        let sep = "=".repeat(80);
        assert_eq!(
            text,
            format!(
                "uint64 timestamp\nuint8 esc_count\nulog/esc_report[2] esc\nbool armed\n\
                 {sep}\nMSG: ulog/esc_report\nuint32 esc_rpm\nfloat32 esc_voltage\nuint8[3] x_padding0\n"
            )
        );
        // The definition's size is the layout's: 8 + 1 + 2 × (4 + 4 + 3) + 1 = 32 bytes.
        let l = Layout::flatten("esc_status", &f).unwrap();
        assert_eq!(l.size, 32);
        let plan = json_plan("esc_status", &f).unwrap();
        assert_eq!(plan.values(), l.fields.len());
    }

    #[test]
    fn json_sample_is_nested_like_the_format() {
        let f = formats(&[
            "v:float x;float y;",
            "t:uint64_t timestamp;int16_t[2] a;v[1] p;double d;bool ok;",
        ]);
        let l = Layout::flatten("t", &f).unwrap();
        let mut row = vec![0u8; l.size];
        l.set_u64(&mut row, "timestamp", u64::MAX);
        l.set(&mut row, "a[0]", -3.0);
        l.set(&mut row, "a[1]", 7.0);
        l.set(&mut row, "p[0].x", 0.1);
        l.set(&mut row, "p[0].y", f64::NAN);
        l.set(&mut row, "d", 1e-300);
        l.set(&mut row, "ok", 1.0);
        let plan = json_plan("t", &f).unwrap();
        let mut out = Vec::new();
        plan.write(&row, &mut out);
        // 0.1 as float32 prints as its own shortest text; NaN has no JSON form.
        assert_eq!(
            std::str::from_utf8(&out).unwrap(),
            r#"{"timestamp":18446744073709551615,"a":[-3,7],"p":[{"x":0.1,"y":null}],"d":1e-300,"ok":1}"#
        );
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["timestamp"].as_u64(), Some(u64::MAX));
    }

    #[test]
    fn names_and_levels() {
        assert_eq!(ros1_name("_padding0"), "x_padding0");
        assert_eq!(ros1_name("accel_m_s2"), "accel_m_s2");
        assert_eq!(ros1_name("2nd-try"), "x2nd_try");
        assert_eq!(mcap_topic("sensor_gps", 0), "/sensor_gps");
        assert_eq!(mcap_topic("sensor_gps", 1), "/sensor_gps/1");
        // ULog levels (ulog spec: '0' EMERG … '7' DEBUG) to foxglove.Log's enum
        // (UNKNOWN 0, DEBUG 1, INFO 2, WARNING 3, ERROR 4, FATAL 5).
        let got: Vec<u8> = (b'0'..=b'7').map(foxglove_log_level).collect();
        assert_eq!(got, [5, 5, 5, 4, 3, 2, 2, 1]);
        assert_eq!(foxglove_log_level(b'x'), 0);
    }
}
