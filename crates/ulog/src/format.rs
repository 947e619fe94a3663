//! Format definitions (`F` messages) and the flat field layout of a logged topic.

use std::collections::HashMap;

use super::types::{utf8_ignore, BaseType, Value};

/// One field of a format definition, as written: `float[3] accel` is type `float`, array size 3.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatField {
    /// A primitive type name (`float`) or the name of another format (a nested type).
    pub type_name: String,
    /// Array length; 0 when the field is not an array (pyulog's convention).
    pub array_size: u16,
    /// Field name.
    pub name: String,
}

/// A format definition: `name:type field;type field;…`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Format {
    /// Topic or nested type name.
    pub name: String,
    /// The fields in order, padding included.
    pub fields: Vec<FormatField>,
}

impl Format {
    /// Parses the body of an `F` message the way pyulog does (text after a second `:` is ignored).
    pub fn parse(body: &[u8]) -> Result<Format, String> {
        // Borrowed when valid UTF-8 (always, in a sound log): no copy of the whole text.
        let text: std::borrow::Cow<'_, str> = match std::str::from_utf8(body) {
            Ok(t) => t.into(),
            Err(_) => utf8_ignore(body).into(),
        };
        let mut parts = text.split(':');
        let name = parts.next().unwrap_or_default().to_string();
        let Some(spec) = parts.next() else {
            return Err(format!("format `{name}` has no `:`"));
        };
        let mut fields = Vec::with_capacity(spec.bytes().filter(|&b| b == b';').count());
        for f in spec.split(';').filter(|f| !f.is_empty()) {
            let mut words = f.split(' ');
            let type_str = words.next().unwrap_or_default();
            let Some(field_name) = words.next() else {
                return Err(format!("format `{name}`: field `{f}` has no name"));
            };
            let (type_name, array_size) = match type_str.find('[') {
                None => (type_str, 0),
                Some(a) => {
                    let close = type_str[a..]
                        .find(']')
                        .map(|c| a + c)
                        .ok_or_else(|| format!("format `{name}`: `{type_str}` lacks `]`"))?;
                    let n: u16 = type_str[a + 1..close]
                        .trim()
                        .parse()
                        .map_err(|_| format!("format `{name}`: bad array size in `{type_str}`"))?;
                    (&type_str[..a], n)
                }
            };
            fields.push(FormatField {
                type_name: type_name.to_string(),
                array_size,
                name: field_name.to_string(),
            });
        }
        Ok(Format { name, fields })
    }

    /// The definition text as written in an `F` message.
    pub fn to_definition(&self) -> String {
        let mut s = format!("{}:", self.name);
        for f in &self.fields {
            if f.array_size > 0 {
                s.push_str(&format!("{}[{}] {};", f.type_name, f.array_size, f.name));
            } else {
                s.push_str(&format!("{} {};", f.type_name, f.name));
            }
        }
        s
    }
}

/// One primitive field of a topic after nested types and arrays are flattened
/// (`esc[0].esc_rpm`, `accel[2]`), at its byte offset in a data message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Flattened name, as pyulog and its CSV files spell it.
    pub name: String,
    /// Primitive type.
    pub ty: BaseType,
    /// Byte offset in the message payload (after the 2-byte msg_id).
    pub offset: usize,
}

/// The flattened layout of a topic: the fields of every data message for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// Topic (format) name.
    pub name: String,
    /// Fields in order; trailing top-level `_padding` fields are dropped (they are not logged).
    pub fields: Vec<Field>,
    /// Payload size of a data message (sum of the field sizes).
    pub size: usize,
    /// Byte offset of the top-level `timestamp` field, if there is one.
    pub timestamp_offset: Option<usize>,
    /// Field indices sorted by name (the first of equal names first): lookups by binary search
    /// without a copy of every name.
    index: Vec<u32>,
}

/// Nesting deeper than this is taken as a loop in the definitions.
const MAX_DEPTH: usize = 32;
/// A payload can never be larger than a message (u16 size minus the msg_id).
const MAX_PAYLOAD: usize = u16::MAX as usize - 2;
/// Nested types that expand to nothing could otherwise take exponential time.
const MAX_NODES: usize = 1 << 17;

impl Layout {
    /// Flattens topic `name` using the known `formats`, as pyulog does.
    pub fn flatten(name: &str, formats: &HashMap<String, Format>) -> Result<Layout, String> {
        let mut fields = Vec::new();
        let mut size = 0usize;
        let mut budget = MAX_NODES;
        flatten_into(name, "", formats, 0, &mut budget, &mut fields, &mut size)?;
        while fields
            .last()
            .is_some_and(|f| f.name.starts_with("_padding"))
        {
            if let Some(f) = fields.pop() {
                size -= f.ty.size();
            }
        }
        let timestamp_offset = fields
            .iter()
            .find(|f| f.name == "timestamp")
            .map(|f| f.offset);
        let mut index: Vec<u32> = (0..fields.len() as u32).collect();
        // Stable: of two fields with one name (never in a sound log), the first is found.
        index.sort_by(|&a, &b| fields[a as usize].name.cmp(&fields[b as usize].name));
        Ok(Layout {
            name: name.to_string(),
            fields,
            size,
            timestamp_offset,
            index,
        })
    }

    /// Builds a layout directly from primitive fields (for writing logs).
    pub fn from_fields(name: &str, fields: &[(&str, BaseType)]) -> Layout {
        let mut out = Vec::new();
        let mut off = 0;
        for (n, t) in fields {
            out.push(Field {
                name: n.to_string(),
                ty: *t,
                offset: off,
            });
            off += t.size();
        }
        let mut formats = HashMap::new();
        formats.insert(
            name.to_string(),
            Format {
                name: name.to_string(),
                fields: out
                    .iter()
                    .map(|f| FormatField {
                        type_name: f.ty.c_name().to_string(),
                        array_size: 0,
                        name: f.name.clone(),
                    })
                    .collect(),
            },
        );
        Layout::flatten(name, &formats).unwrap_or(Layout {
            name: name.to_string(),
            fields: Vec::new(),
            size: 0,
            timestamp_offset: None,
            index: Vec::new(),
        })
    }

    /// The field called `name`.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.field_index(name).and_then(|i| self.fields.get(i))
    }

    /// Index of the field called `name`.
    pub fn field_index(&self, name: &str) -> Option<usize> {
        let name_of = |i: u32| self.fields.get(i as usize).map_or("", |f| f.name.as_str());
        let at = self.index.partition_point(|&i| name_of(i) < name);
        self.index
            .get(at)
            .filter(|&&i| name_of(i) == name)
            .map(|&i| i as usize)
    }

    /// The `timestamp` of one payload (0 when the topic has none or the payload is short).
    #[inline]
    pub fn timestamp(&self, payload: &[u8]) -> u64 {
        self.timestamp_offset
            .and_then(|o| super::types::u64_at(payload, o))
            .unwrap_or(0)
    }

    /// Decodes field `f` of `payload`.
    #[inline]
    pub fn value(&self, f: &Field, payload: &[u8]) -> Option<Value> {
        f.ty.decode(payload.get(f.offset..)?)
    }

    /// Writes `v` into field `name` of `row` (a payload of `self.size` bytes), converting
    /// to the field's type. Returns false when there is no such field.
    pub fn set(&self, row: &mut [u8], name: &str, v: f64) -> bool {
        let Some(f) = self.field(name) else {
            return false;
        };
        let Some(dst) = row.get_mut(f.offset..f.offset + f.ty.size()) else {
            return false;
        };
        match f.ty {
            BaseType::Int8 => dst.copy_from_slice(&(v as i8).to_le_bytes()),
            BaseType::UInt8 | BaseType::Char => dst.copy_from_slice(&(v as u8).to_le_bytes()),
            BaseType::Bool => dst.copy_from_slice(&[(v != 0.0) as u8]),
            BaseType::Int16 => dst.copy_from_slice(&(v as i16).to_le_bytes()),
            BaseType::UInt16 => dst.copy_from_slice(&(v as u16).to_le_bytes()),
            BaseType::Int32 => dst.copy_from_slice(&(v as i32).to_le_bytes()),
            BaseType::UInt32 => dst.copy_from_slice(&(v as u32).to_le_bytes()),
            BaseType::Int64 => dst.copy_from_slice(&(v as i64).to_le_bytes()),
            BaseType::UInt64 => dst.copy_from_slice(&(v as u64).to_le_bytes()),
            BaseType::Float => dst.copy_from_slice(&(v as f32).to_le_bytes()),
            BaseType::Double => dst.copy_from_slice(&v.to_le_bytes()),
        }
        true
    }

    /// Writes an unsigned 64-bit integer exactly (for timestamps beyond 2^53).
    pub fn set_u64(&self, row: &mut [u8], name: &str, v: u64) -> bool {
        match self.field(name) {
            Some(f) if matches!(f.ty, BaseType::UInt64 | BaseType::Int64) => {
                match row.get_mut(f.offset..f.offset + 8) {
                    Some(dst) => {
                        dst.copy_from_slice(&v.to_le_bytes());
                        true
                    }
                    None => false,
                }
            }
            _ => self.set(row, name, v as f64),
        }
    }
}

/// `{prefix}{name}[{i}]{suffix}`, without the formatting machinery (a layout has thousands).
fn element_name(prefix: &str, name: &str, i: usize, suffix: &str) -> String {
    let mut digits = [0u8; 20];
    let mut k = digits.len();
    let mut v = i;
    loop {
        k -= 1;
        digits[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    let digits = std::str::from_utf8(&digits[k..]).unwrap_or_default();
    let mut s = String::with_capacity(prefix.len() + name.len() + digits.len() + 2 + suffix.len());
    s.push_str(prefix);
    s.push_str(name);
    s.push('[');
    s.push_str(digits);
    s.push(']');
    s.push_str(suffix);
    s
}

fn flatten_into(
    type_name: &str,
    prefix: &str,
    formats: &HashMap<String, Format>,
    depth: usize,
    budget: &mut usize,
    out: &mut Vec<Field>,
    size: &mut usize,
) -> Result<(), String> {
    *budget = budget
        .checked_sub(1)
        .ok_or_else(|| format!("type `{type_name}` expands to too many nested fields"))?;
    if depth > MAX_DEPTH {
        return Err(format!(
            "type `{type_name}` nests deeper than {MAX_DEPTH} levels"
        ));
    }
    let fmt = formats
        .get(type_name)
        .ok_or_else(|| format!("no format definition for type `{type_name}`"))?;
    for f in &fmt.fields {
        let n = f.array_size as usize;
        if let Some(t) = BaseType::parse(&f.type_name) {
            let count = n.max(1);
            if *size + count * t.size() > MAX_PAYLOAD {
                return Err(format!(
                    "type `{type_name}` is larger than a ULog message can hold"
                ));
            }
            if n > 0 {
                for i in 0..n {
                    out.push(Field {
                        name: element_name(prefix, &f.name, i, ""),
                        ty: t,
                        offset: *size,
                    });
                    *size += t.size();
                }
            } else {
                let mut name = String::with_capacity(prefix.len() + f.name.len());
                name.push_str(prefix);
                name.push_str(&f.name);
                out.push(Field {
                    name,
                    ty: t,
                    offset: *size,
                });
                *size += t.size();
            }
        } else if n > 0 {
            for i in 0..n {
                let p = element_name(prefix, &f.name, i, ".");
                flatten_into(&f.type_name, &p, formats, depth + 1, budget, out, size)?;
            }
        } else {
            let p = format!("{prefix}{}.", f.name);
            flatten_into(&f.type_name, &p, formats, depth + 1, budget, out, size)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_arrays_flatten_like_pyulog() {
        let mut formats = HashMap::new();
        for def in [
            "esc_report:uint32_t esc_rpm;float esc_voltage;uint8_t[3] _padding0;",
            "esc_status:uint64_t timestamp;uint8_t esc_count;esc_report[2] esc;uint8_t[7] _padding0;",
        ] {
            let f = Format::parse(def.as_bytes()).unwrap();
            formats.insert(f.name.clone(), f);
        }
        let l = Layout::flatten("esc_status", &formats).unwrap();
        let names: Vec<&str> = l.fields.iter().map(|f| f.name.as_str()).collect();
        // Inner padding stays (pyulog keeps `esc[0]._padding0[0]`), the trailing one goes.
        assert_eq!(
            names,
            [
                "timestamp",
                "esc_count",
                "esc[0].esc_rpm",
                "esc[0].esc_voltage",
                "esc[0]._padding0[0]",
                "esc[0]._padding0[1]",
                "esc[0]._padding0[2]",
                "esc[1].esc_rpm",
                "esc[1].esc_voltage",
                "esc[1]._padding0[0]",
                "esc[1]._padding0[1]",
                "esc[1]._padding0[2]",
            ]
        );
        // 8 + 1 + 2 × (4 + 4 + 3) = 31 bytes.
        assert_eq!(l.size, 31);
        assert_eq!(l.field("esc[1].esc_rpm").unwrap().offset, 20);
        assert_eq!(l.timestamp_offset, Some(0));
        assert_eq!(l.field_index("esc[1]._padding0[2]"), Some(11));
        assert_eq!(l.field_index("esc[2].esc_rpm"), None);
        assert_eq!(l.field_index(""), None);
    }

    #[test]
    fn array_names_past_ten_and_the_first_of_two_equal_names() {
        let mut formats = HashMap::new();
        let f = Format::parse(b"t:uint64_t timestamp;float[12] x;int8_t x[3];").unwrap();
        formats.insert(f.name.clone(), f);
        let l = Layout::flatten("t", &formats).unwrap();
        assert_eq!(l.fields[12].name, "x[11]");
        assert_eq!(l.field("x[10]").map(|f| f.offset), Some(8 + 10 * 4));
        // `int8_t x[3]` is a field named `x[3]` (pyulog reads the name as written), after
        // the array's own `x[3]`: the array's is found.
        assert_eq!(l.fields[13].name, "x[3]");
        assert_eq!(l.field("x[3]").map(|f| f.ty), Some(BaseType::Float));
    }

    #[test]
    fn self_nesting_and_oversize_types_are_errors_not_hangs() {
        let mut formats = HashMap::new();
        let f = Format::parse(b"loop:uint64_t timestamp;loop[2] again;").unwrap();
        formats.insert(f.name.clone(), f);
        assert!(Layout::flatten("loop", &formats).is_err());
        let f = Format::parse(b"big:uint64_t timestamp;double[9000] x;").unwrap();
        formats.insert(f.name.clone(), f);
        assert!(Layout::flatten("big", &formats).is_err());
        assert!(Format::parse(b"bad:float[x] y;").is_err());
        assert!(Format::parse(b"noname:float;").is_err());
    }
}
