//! What the pyulog-style texts of [`crate::text`] say, as JSON (numbers as numbers, times in µs
//! of the log clock as the keys say): `drivecycle ulog … --json`.

use crate::text::TextMessage;
use crate::{Dataset, InfoValue, Ulog, Value};
use serde_json::{json, Map, Value as Json};

/// A logged value: integers as integers, floats as numbers (NaN and infinities as null),
/// `bool` as the byte logged, `char` as a one-letter string.
pub fn value(v: Value) -> Json {
    match v {
        Value::Int(i) => json!(i),
        Value::UInt(u) => json!(u),
        Value::F32(x) => json!(f64::from(x)),
        Value::F64(x) => json!(x),
        Value::Bool(b) => json!(b),
        Value::Char(c) => json!((c as char).to_string()),
    }
}

/// An info or parameter value (`char[N]` as a string, other arrays as their bytes).
pub fn info_value(v: &InfoValue) -> Json {
    match v {
        InfoValue::Scalar(x) => value(*x),
        InfoValue::Str(s) => json!(s),
        InfoValue::Bytes(b) => json!(b),
    }
}

/// `ulog info --json`.
pub fn info(u: &Ulog<'_>) -> Json {
    let info: Map<String, Json> = u
        .info
        .iter()
        .map(|(k, (_, v))| (k.clone(), info_value(v)))
        .collect();
    let multiple: Map<String, Json> = u
        .info_multiple
        .iter()
        .map(|(k, (_, v))| {
            let lists: Vec<Json> = v
                .iter()
                .map(|l| Json::Array(l.iter().map(info_value).collect()))
                .collect();
            (k.clone(), Json::Array(lists))
        })
        .collect();
    let topics: Vec<Json> = u
        .datasets
        .iter()
        .map(|d| {
            json!({
                "name": d.name,
                "multi_id": d.multi_id,
                "message_size_bytes": d.layout.size,
                "samples": d.len(),
                "total_bytes": d.layout.size * d.len(),
            })
        })
        .collect();
    let dropouts: Vec<Json> = u
        .dropouts
        .iter()
        .map(|d| json!({"timestamp_us": d.timestamp_us, "duration_ms": d.duration_ms}))
        .collect();
    json!({
        "log": u.origin,
        "file_version": u.file_version,
        "start_timestamp_us": u.start_timestamp_us,
        "last_timestamp_us": u.last_timestamp_us,
        "duration_s": u.last_timestamp_us.saturating_sub(u.start_timestamp_us) as f64 / 1e6,
        "software_version": u.version_string(),
        "file_corruption": u.file_corruption,
        "dropouts": dropouts,
        "info": info,
        "info_multiple": multiple,
        "topics": topics,
        "damage": u.damage.summary_lines(),
        "warnings": u.warnings,
    })
}

/// `ulog params --json`: each parameter's value and, unless `initial`, its changes.
pub fn params(
    u: &Ulog<'_>,
    params: &std::collections::BTreeMap<String, InfoValue>,
    initial: bool,
) -> Json {
    let list: Vec<Json> = params
        .iter()
        .map(|(k, v)| {
            let mut p = json!({"name": k, "value": info_value(v)});
            if !initial {
                let changes: Vec<Json> = u
                    .changed_parameters
                    .iter()
                    .filter(|c| &c.name == k)
                    .map(|c| json!({"timestamp_us": c.timestamp_us, "value": info_value(&c.value)}))
                    .collect();
                p["changes"] = Json::Array(changes);
            }
            p
        })
        .collect();
    json!({"log": u.origin, "parameters": list})
}

/// `ulog csv --json`: the log, each file written (its path and dataset) with its topic,
/// instance and sample count, and what damage cost.
pub fn csv_files(origin: &str, files: &[(String, &Dataset<'_>)], damage: &[String]) -> Json {
    let files: Vec<Json> = files
        .iter()
        .map(|(path, d)| {
            json!({"path": path, "topic": d.name, "multi_id": d.multi_id, "samples": d.len()})
        })
        .collect();
    json!({"log": origin, "files": files, "damage": damage})
}

/// `ulog messages --json`: one object per message, in time order.
pub fn messages(origin: &str, list: &[TextMessage]) -> Json {
    let m: Vec<Json> = list
        .iter()
        .map(|m| json!({"timestamp_us": m.timestamp_us, "level": m.level, "text": m.text}))
        .collect();
    json!({"log": origin, "messages": m})
}
