//! Values formatted the way pyulog's tools print them (Python `str`/`repr`, NumPy scalars),
//! so `drivecycle ulog …` output can be compared with theirs byte for byte.

use std::fmt::Write as _;
use std::io::{self, Write};

use super::format::Field;
use super::log::Dataset;
use super::types::{BaseType, InfoValue, Value};

/// Shortest round-trip digits (sign, digits, decimal exponent of the first digit), with ties
/// between two shortest candidates broken to even as Python's and NumPy's dtoa do (Rust's
/// shortest formatting may round such a tie up: 1.03095245361328125 → …813, Python …812).
fn digits_of(
    shortest: String,
    exact: impl Fn(usize) -> String,
    round_trips: impl Fn(&str) -> bool,
) -> (bool, String, i32) {
    let (neg, d, e) = split_e(&shortest);
    if d.len() > 1 {
        let alt = exact(d.len() - 1);
        if alt != shortest && round_trips(&alt) {
            return split_e(&alt);
        }
    }
    (neg, d, e)
}

fn split_e(e_fmt: &str) -> (bool, String, i32) {
    let (neg, s) = match e_fmt.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, e_fmt),
    };
    let (m, e) = s.split_once('e').unwrap_or((s, "0"));
    let d: String = m.chars().filter(|c| c.is_ascii_digit()).collect();
    (neg, d, e.parse().unwrap_or(0))
}

fn digits64(x: f64) -> (bool, String, i32) {
    digits_of(
        format!("{x:e}"),
        |p| format!("{x:.p$e}"),
        |s| s.parse::<f64>().is_ok_and(|y| y == x),
    )
}

fn digits32(x: f32) -> (bool, String, i32) {
    digits_of(
        format!("{x:e}"),
        |p| format!("{x:.p$e}"),
        |s| s.parse::<f32>().is_ok_and(|y| y == x),
    )
}

fn positional(neg: bool, d: &str, exp: i32) -> String {
    let mut s = String::new();
    if neg {
        s.push('-');
    }
    if exp < 0 {
        s.push_str("0.");
        for _ in 0..(-exp - 1) {
            s.push('0');
        }
        s.push_str(d);
    } else {
        let int_len = exp as usize + 1;
        if d.len() <= int_len {
            s.push_str(d);
            for _ in d.len()..int_len {
                s.push('0');
            }
            s.push_str(".0");
        } else {
            s.push_str(&d[..int_len]);
            s.push('.');
            s.push_str(&d[int_len..]);
        }
    }
    s
}

fn scientific(neg: bool, d: &str, exp: i32) -> String {
    let mut s = String::new();
    if neg {
        s.push('-');
    }
    s.push_str(&d[..1]);
    if d.len() > 1 {
        s.push('.');
        s.push_str(&d[1..]);
    }
    let _ = write!(s, "e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs());
    s
}

fn special(x: f64) -> Option<String> {
    if x.is_nan() {
        Some("nan".into())
    } else if x.is_infinite() {
        Some(if x > 0.0 { "inf" } else { "-inf" }.into())
    } else if x == 0.0 {
        Some(if x.is_sign_negative() { "-0.0" } else { "0.0" }.into())
    } else {
        None
    }
}

/// Python's `repr(float)`: positional for decimal exponents −4 … 15, else scientific.
pub fn py_float(x: f64) -> String {
    if let Some(s) = special(x) {
        return s;
    }
    let (neg, d, exp) = digits64(x);
    if (-4..16).contains(&exp) {
        positional(neg, &d, exp)
    } else {
        scientific(neg, &d, exp)
    }
}

/// NumPy's `str(np.float32(x))`: float32 shortest digits, positional for 1e-4 ≤ |x| < 1e6.
pub fn np_float32(x: f32) -> String {
    if let Some(s) = special(x as f64) {
        return s;
    }
    let (neg, d, exp) = digits32(x);
    let a = (x as f64).abs();
    if (1e-4..1e6).contains(&a) {
        positional(neg, &d, exp)
    } else {
        scientific(neg, &d, exp)
    }
}

/// NumPy's `str(np.float64(x))`: positional for 1e-4 ≤ |x| < 1e16.
pub fn np_float64(x: f64) -> String {
    if let Some(s) = special(x) {
        return s;
    }
    let (neg, d, exp) = digits64(x);
    if (1e-4..1e16).contains(&x.abs()) {
        positional(neg, &d, exp)
    } else {
        scientific(neg, &d, exp)
    }
}

fn printable(c: char) -> bool {
    let u = c as u32;
    !(u < 0x20
        || (0x7f..0xa1).contains(&u)
        || u == 0xad
        || (0x2000..=0x200f).contains(&u)
        || (0x2028..=0x202f).contains(&u)
        || (0x205f..=0x2064).contains(&u)
        || u == 0x3000
        || u == 0xfeff
        || (0xd800..0xe000).contains(&u)
        || (0xe000..0xf900).contains(&u)
        || (0xfff9..=0xfffb).contains(&u))
}

/// Python's `repr(str)`.
pub fn py_str_repr(s: &str) -> String {
    let q = if s.contains('\'') && !s.contains('"') {
        '"'
    } else {
        '\''
    };
    let mut o = String::with_capacity(s.len() + 2);
    o.push(q);
    for c in s.chars() {
        match c {
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\r' => o.push_str("\\r"),
            '\t' => o.push_str("\\t"),
            c if c == q => {
                o.push('\\');
                o.push(c);
            }
            c if printable(c) => o.push(c),
            c => {
                let u = c as u32;
                let _ = if u < 0x100 {
                    write!(o, "\\x{u:02x}")
                } else if u < 0x10000 {
                    write!(o, "\\u{u:04x}")
                } else {
                    write!(o, "\\U{u:08x}")
                };
            }
        }
    }
    o.push(q);
    o
}

/// Python's `repr(bytes)`.
pub fn py_bytes_repr(b: &[u8]) -> String {
    let q = if b.contains(&b'\'') && !b.contains(&b'"') {
        b'"'
    } else {
        b'\''
    };
    let mut o = String::with_capacity(b.len() + 3);
    o.push('b');
    o.push(q as char);
    for &c in b {
        match c {
            b'\\' => o.push_str("\\\\"),
            b'\n' => o.push_str("\\n"),
            b'\r' => o.push_str("\\r"),
            b'\t' => o.push_str("\\t"),
            c if c == q => {
                o.push('\\');
                o.push(c as char);
            }
            0x20..=0x7e => o.push(c as char),
            c => {
                let _ = write!(o, "\\x{c:02x}");
            }
        }
    }
    o.push(q as char);
    o
}

/// Python's `str()` of a value as pyulog holds it (`struct.unpack` results: floats widened to
/// double, `bool` as `True`/`False`, `char` as a one-byte `bytes`).
pub fn py_scalar(v: Value) -> String {
    match v {
        Value::Int(i) => i.to_string(),
        Value::UInt(u) => u.to_string(),
        Value::F32(f) => py_float(f as f64),
        Value::F64(f) => py_float(f),
        Value::Bool(b) => if b != 0 { "True" } else { "False" }.into(),
        Value::Char(c) => py_bytes_repr(&[c]),
    }
}

/// Python's `str()` of an info or parameter value.
pub fn py_str(v: &InfoValue) -> String {
    match v {
        InfoValue::Scalar(s) => py_scalar(*s),
        InfoValue::Str(s) => s.clone(),
        InfoValue::Bytes(b) => py_bytes_repr(b),
    }
}

/// Python's `repr()` of an info value (as it appears inside a printed list).
pub fn py_repr(v: &InfoValue) -> String {
    match v {
        InfoValue::Str(s) => py_str_repr(s),
        other => py_str(other),
    }
}

/// Python's `str()` of a list of lists of values (pyulog's multi-info values).
pub fn py_nested_list(v: &[Vec<InfoValue>]) -> String {
    let mut s = String::from("[");
    for (i, inner) in v.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push('[');
        for (j, x) in inner.iter().enumerate() {
            if j > 0 {
                s.push_str(", ");
            }
            s.push_str(&py_repr(x));
        }
        s.push(']');
    }
    s.push(']');
    s
}

/// One field value as NumPy prints it in pyulog's CSV files (bool and char as int8).
pub fn np_value(v: Value) -> String {
    match v {
        Value::Int(i) => i.to_string(),
        Value::UInt(u) => u.to_string(),
        Value::F32(f) => np_float32(f),
        Value::F64(f) => np_float64(f),
        Value::Bool(b) => (b as i8).to_string(),
        Value::Char(c) => (c as i8).to_string(),
    }
}

enum Column<'a> {
    Plain(&'a Field),
    /// A `char` array read as a string: its fields in index order.
    Text(Vec<&'a Field>),
}

/// `name[i]` split into (`name`, i) when the name ends in an index.
fn array_suffix(name: &str) -> Option<(&str, usize)> {
    let inner = name.strip_suffix(']')?;
    let open = inner.rfind('[')?;
    let idx = inner[open + 1..].parse().ok()?;
    Some((&inner[..open], idx))
}

/// The file `ulog2csv` writes a dataset of the log file `log_file` (its name, no folder) to:
/// `<log stem>_<topic>_<multi_id>.csv`, a `/` in the topic as `_`.
pub fn csv_file_name(log_file: &str, d: &Dataset<'_>) -> String {
    let stem = if log_file.to_lowercase().ends_with(".ulg") {
        log_file.get(..log_file.len() - 4).unwrap_or(log_file)
    } else {
        log_file
    };
    format!("{stem}_{}_{}.csv", d.name.replace('/', "_"), d.multi_id)
}

/// The columns pyulog's `ulog2csv` writes for a dataset: fields in log order without
/// `_padding…`, `char` arrays joined into one text column, `timestamp` first.
pub fn csv_columns(d: &Dataset<'_>) -> Vec<String> {
    columns(d)
        .iter()
        .map(|c| match c {
            Column::Plain(f) => f.name.clone(),
            Column::Text(fs) => fs
                .first()
                .and_then(|f| array_suffix(&f.name))
                .map(|(n, _)| n.to_string())
                .unwrap_or_default(),
        })
        .collect()
}

fn columns<'d>(d: &'d Dataset<'_>) -> Vec<Column<'d>> {
    let mut cols: Vec<Column<'_>> = Vec::new();
    let mut text_ix: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for f in d.fields() {
        if f.name.starts_with("_padding") {
            continue;
        }
        match array_suffix(&f.name) {
            Some((base, _)) if f.ty == BaseType::Char => match text_ix.get(base) {
                Some(&i) => {
                    if let Some(Column::Text(v)) = cols.get_mut(i) {
                        v.push(f);
                    }
                }
                None => {
                    text_ix.insert(base, cols.len());
                    cols.push(Column::Text(vec![f]));
                }
            },
            _ => cols.push(Column::Plain(f)),
        }
    }
    if let Some(i) = cols
        .iter()
        .position(|c| matches!(c, Column::Plain(f) if f.name == "timestamp"))
    {
        let t = cols.remove(i);
        cols.insert(0, t);
    }
    cols
}

/// The settings of `ulog2csv` (with the `clap` feature, `drivecycle ulog csv`'s flags but the
/// output folder).
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct CsvExportOptions {
    /// Only these topics, comma-separated (`vehicle_gps_position,sensor_gps`).
    #[cfg_attr(feature = "clap", arg(short = 'm', long, value_name = "TOPICS"))]
    pub messages: Option<String>,
    /// Field delimiter.
    #[cfg_attr(feature = "clap", arg(short = 'd', long,
        default_value_t = CsvExportOptions::default().delimiter))]
    pub delimiter: String,
}

impl Default for CsvExportOptions {
    fn default() -> Self {
        CsvExportOptions {
            messages: None,
            delimiter: ",".into(),
        }
    }
}

impl CsvExportOptions {
    /// The topics to read: those of `messages`, else all (so a log is decoded only as far as
    /// the export needs).
    pub fn topics(&self) -> crate::TopicFilter {
        match &self.messages {
            Some(m) => crate::TopicFilter::only(m.split(',')),
            None => crate::TopicFilter::All,
        }
    }
}

/// Writes a dataset as pyulog's `ulog2csv` does: header row, then one row per sample.
pub fn write_csv(d: &Dataset<'_>, delimiter: &str, w: &mut dyn Write) -> io::Result<()> {
    let cols = columns(d);
    writeln!(w, "{}", csv_columns(d).join(delimiter))?;
    let mut line = String::new();
    for row in d.rows() {
        line.clear();
        for (k, c) in cols.iter().enumerate() {
            if k > 0 {
                line.push_str(delimiter);
            }
            match c {
                Column::Plain(f) => {
                    if let Some(v) = d.layout.value(f, row) {
                        line.push_str(&np_value(v));
                    }
                }
                Column::Text(fs) => {
                    for f in fs {
                        match row.get(f.offset) {
                            Some(0) | None => break,
                            Some(&b) => line.push(b as char),
                        }
                    }
                }
            }
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `-m a,b` reads topics a and b only; no `-m`, every topic.
    #[test]
    fn csv_export_reads_the_topics_named() {
        let only = CsvExportOptions {
            messages: Some("vehicle_gps_position,sensor_gps".into()),
            ..CsvExportOptions::default()
        }
        .topics();
        assert!(only.selects("sensor_gps") && only.selects("vehicle_gps_position"));
        assert!(!only.selects("battery_status"));
        assert!(CsvExportOptions::default()
            .topics()
            .selects("battery_status"));
        assert_eq!(CsvExportOptions::default().delimiter, ",");
    }

    #[test]
    // The literals are the exact values under test (a tie, the smallest normal float32).
    #[allow(clippy::excessive_precision)]
    fn floats_print_as_python_and_numpy_do() {
        // Expected strings from Python 3.11 / NumPy 2.4 (`repr(x)`, `str(np.float32(x))`).
        assert_eq!(py_float(0.30000001192092896), "0.30000001192092896");
        assert_eq!(py_float(1e-5), "1e-05");
        assert_eq!(py_float(0.0001), "0.0001");
        assert_eq!(py_float(1e16), "1e+16");
        assert_eq!(py_float(1e15), "1000000000000000.0");
        assert_eq!(py_float(123456789.0), "123456789.0");
        assert_eq!(py_float(-0.0), "-0.0");
        assert_eq!(py_float(2.5e-7), "2.5e-07");
        // A tie between two 17-digit candidates goes to even, as in Python.
        assert_eq!(py_float(1.03095245361328125), "1.0309524536132812");
        assert_eq!(np_float32(0.651), "0.651");
        assert_eq!(np_float32(1e-4), "1e-04");
        assert_eq!(np_float32(999999.94), "999999.94");
        assert_eq!(np_float32(1e6), "1e+06");
        assert_eq!(np_float32(123456789.0), "1.2345679e+08");
        assert_eq!(np_float32(1.17549435e-38), "1.1754944e-38");
        assert_eq!(np_float32(0.00010000001), "0.00010000001");
        assert_eq!(np_float32(3.2600002), "3.2600002");
        assert_eq!(np_float32(f32::NAN), "nan");
        assert_eq!(np_float64(1e15), "1000000000000000.0");
        assert_eq!(np_float64(9.99e-5), "9.99e-05");
        assert_eq!(np_float64(5e-324), "5e-324");
    }

    #[test]
    fn strings_and_bytes_repr_as_python() {
        assert_eq!(py_str_repr("a'b"), "\"a'b\"");
        assert_eq!(py_str_repr("x\ny\x1b[K"), "'x\\ny\\x1b[K'");
        assert_eq!(py_str_repr("it's \"q\""), "'it\\'s \"q\"'");
        assert_eq!(py_bytes_repr(b"\xfd7zXZ\x00"), "b'\\xfd7zXZ\\x00'");
        assert_eq!(py_scalar(Value::Bool(1)), "True");
        // struct.unpack('?', b'\x02') is True in Python.
        assert_eq!(py_scalar(Value::Bool(2)), "True");
        // pyulog's dtype for bool is int8: numpy prints the byte 0xff as -1, 0x02 as 2.
        assert_eq!(np_value(Value::Bool(0xff)), "-1");
        assert_eq!(np_value(Value::Bool(2)), "2");
        assert_eq!(np_value(Value::Bool(1)), "1");
    }
}
