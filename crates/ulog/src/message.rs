//! The ULog message kinds and the typed parse of each message body.

use super::format::Format;
use super::types::{arr, decode_info_value, u16_at, u64_at, utf8_ignore, InfoValue};

/// `ULog` magic at the start of every file (7 bytes; the version byte follows).
pub const MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];
/// Body of a sync message.
pub const SYNC_MAGIC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];

/// Message type bytes.
pub mod kind {
    /// Flag bits (`B`).
    pub const FLAG_BITS: u8 = b'B';
    /// Format definition (`F`).
    pub const FORMAT: u8 = b'F';
    /// Information (`I`).
    pub const INFO: u8 = b'I';
    /// Multi information (`M`).
    pub const INFO_MULTIPLE: u8 = b'M';
    /// Parameter (`P`).
    pub const PARAMETER: u8 = b'P';
    /// Default parameter (`Q`).
    pub const PARAMETER_DEFAULT: u8 = b'Q';
    /// Subscription (`A`).
    pub const ADD_LOGGED: u8 = b'A';
    /// Unsubscription (`R`).
    pub const REMOVE_LOGGED: u8 = b'R';
    /// Data (`D`).
    pub const DATA: u8 = b'D';
    /// Logged string (`L`).
    pub const LOGGING: u8 = b'L';
    /// Tagged logged string (`C`).
    pub const LOGGING_TAGGED: u8 = b'C';
    /// Synchronisation (`S`).
    pub const SYNC: u8 = b'S';
    /// Dropout (`O`).
    pub const DROPOUT: u8 = b'O';
}

/// The 16-byte file header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileHeader {
    /// ULog file format version (0 or 1 so far).
    pub version: u8,
    /// Timestamp of the file start, µs.
    pub timestamp_us: u64,
}

/// The flag-bits message: compatibility flags and the offsets of appended data.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FlagBits {
    /// Compatible flags (bit 0 of byte 0: DEFAULT_PARAMETERS).
    pub compat: [u8; 8],
    /// Incompatible flags (bit 0 of byte 0: DATA_APPENDED).
    pub incompat: [u8; 8],
    /// File offsets of appended data, trailing zeros removed.
    pub appended_offsets: Vec<u64>,
}

impl FlagBits {
    fn parse(b: &[u8]) -> Result<FlagBits, String> {
        if b.len() < 40 {
            return Err(format!("flag bits message has {} bytes, needs 40", b.len()));
        }
        let compat = arr(b).ok_or("short")?;
        let incompat = arr(&b[8..]).ok_or("short")?;
        let mut appended_offsets: Vec<u64> = (0..3).filter_map(|i| u64_at(b, 16 + 8 * i)).collect();
        while appended_offsets.last() == Some(&0) {
            appended_offsets.pop();
        }
        Ok(FlagBits {
            compat,
            incompat,
            appended_offsets,
        })
    }
}

/// One message, parsed. Strings are owned; data payloads borrow from the input.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Message<'a> {
    /// `B`
    FlagBits(FlagBits),
    /// `F`
    Format(Format),
    /// `I`: key, C type, value.
    Info {
        /// Key (`sys_name`).
        key: String,
        /// Declared type (`char[3]`, `uint32_t`).
        type_name: String,
        /// Value.
        value: InfoValue,
    },
    /// `M`: one part of a multi-info value.
    InfoMultiple {
        /// Whether this part continues the previous value of the same key.
        is_continued: bool,
        /// Key.
        key: String,
        /// Declared type.
        type_name: String,
        /// Value of this part.
        value: InfoValue,
    },
    /// `P`: a parameter (initial in the definitions, a change in the data section).
    Parameter {
        /// Name.
        key: String,
        /// Declared type (`int32_t` or `float`).
        type_name: String,
        /// Value.
        value: InfoValue,
    },
    /// `Q`: a default parameter value.
    ParameterDefault {
        /// Bit 0: system default, bit 1: current-setup default.
        default_types: u8,
        /// Name.
        key: String,
        /// Declared type.
        type_name: String,
        /// Value.
        value: InfoValue,
    },
    /// `A`: a subscription.
    AddLogged {
        /// Instance of the topic.
        multi_id: u8,
        /// Id its data messages carry.
        msg_id: u16,
        /// Topic name.
        name: String,
    },
    /// `R`: an unsubscription.
    RemoveLogged {
        /// Id of the subscription removed.
        msg_id: u16,
    },
    /// `D`: one sample of a subscribed topic.
    Data {
        /// Subscription id.
        msg_id: u16,
        /// The sample, laid out as the topic's [`super::Layout`] says.
        payload: &'a [u8],
    },
    /// `L`: a logged string.
    Logging {
        /// Log level, ASCII `'0'` (emergency) … `'7'` (debug).
        level: u8,
        /// µs.
        timestamp_us: u64,
        /// Text.
        text: String,
    },
    /// `C`: a tagged logged string.
    LoggingTagged {
        /// Log level.
        level: u8,
        /// Tag.
        tag: u16,
        /// µs.
        timestamp_us: u64,
        /// Text.
        text: String,
    },
    /// `S`
    Sync,
    /// `O`: the logger lost data for this long.
    Dropout {
        /// ms.
        duration_ms: u16,
    },
    /// A message type this reader does not know (skipped, as the format requires).
    Unknown {
        /// Type byte.
        msg_type: u8,
        /// Body.
        body: &'a [u8],
    },
}

fn key_value(b: &[u8]) -> Result<(String, String, InfoValue), String> {
    let key_len = *b.first().ok_or("empty body")? as usize;
    let key = b
        .get(1..1 + key_len)
        .ok_or_else(|| format!("key length {key_len} beyond the message"))?;
    // Borrowed when valid UTF-8 (always, in a sound log): the parts are the only copies.
    let key: std::borrow::Cow<'_, str> = match std::str::from_utf8(key) {
        Ok(k) => k.into(),
        Err(_) => utf8_ignore(key).into(),
    };
    let mut split = key.split(' ');
    let type_name = split.next().unwrap_or_default().to_string();
    let name = split
        .next()
        .ok_or_else(|| format!("key `{key}` is not `type name`"))?
        .to_string();
    let value = decode_info_value(&type_name, &b[1 + key_len..])?;
    Ok((name, type_name, value))
}

fn log_text(b: &[u8]) -> String {
    utf8_ignore(b)
}

impl<'a> Message<'a> {
    /// Parses a message body of type `msg_type`.
    pub fn parse(msg_type: u8, body: &'a [u8]) -> Result<Message<'a>, String> {
        Ok(match msg_type {
            kind::FLAG_BITS => Message::FlagBits(FlagBits::parse(body)?),
            kind::FORMAT => Message::Format(Format::parse(body)?),
            kind::INFO => {
                let (key, type_name, value) = key_value(body)?;
                Message::Info {
                    key,
                    type_name,
                    value,
                }
            }
            kind::INFO_MULTIPLE => {
                let c = *body.first().ok_or("empty body")?;
                let (key, type_name, value) = key_value(&body[1..])?;
                Message::InfoMultiple {
                    is_continued: c != 0,
                    key,
                    type_name,
                    value,
                }
            }
            kind::PARAMETER => {
                let (key, type_name, value) = key_value(body)?;
                Message::Parameter {
                    key,
                    type_name,
                    value,
                }
            }
            kind::PARAMETER_DEFAULT => {
                let d = *body.first().ok_or("empty body")?;
                let (key, type_name, value) = key_value(&body[1..])?;
                Message::ParameterDefault {
                    default_types: d,
                    key,
                    type_name,
                    value,
                }
            }
            kind::ADD_LOGGED => {
                if body.len() < 3 {
                    return Err(format!("subscription has {} bytes, needs 3", body.len()));
                }
                Message::AddLogged {
                    multi_id: body[0],
                    msg_id: u16_at(body, 1).ok_or("short")?,
                    name: utf8_ignore(&body[3..]),
                }
            }
            kind::REMOVE_LOGGED => Message::RemoveLogged {
                msg_id: match body.len() {
                    2 => u16_at(body, 0).ok_or("short")?,
                    n => return Err(format!("unsubscription has {n} bytes, needs 2")),
                },
            },
            kind::DATA => Message::Data {
                msg_id: u16_at(body, 0).ok_or("data message shorter than its msg_id")?,
                payload: &body[2..],
            },
            kind::LOGGING => {
                if body.len() < 9 {
                    return Err(format!("logged string has {} bytes, needs 9", body.len()));
                }
                Message::Logging {
                    level: body[0],
                    timestamp_us: u64_at(body, 1).ok_or("short")?,
                    text: log_text(&body[9..]),
                }
            }
            kind::LOGGING_TAGGED => {
                if body.len() < 11 {
                    return Err(format!(
                        "tagged logged string has {} bytes, needs 11",
                        body.len()
                    ));
                }
                Message::LoggingTagged {
                    level: body[0],
                    tag: u16_at(body, 1).ok_or("short")?,
                    timestamp_us: u64_at(body, 3).ok_or("short")?,
                    text: log_text(&body[11..]),
                }
            }
            kind::SYNC => Message::Sync,
            kind::DROPOUT => Message::Dropout {
                duration_ms: match body.len() {
                    2 => u16_at(body, 0).ok_or("short")?,
                    n => return Err(format!("dropout has {n} bytes, needs 2")),
                },
            },
            t => Message::Unknown { msg_type: t, body },
        })
    }
}

/// The name pyulog and the ULog spec give a log level byte.
pub fn log_level_name(level: u8) -> &'static str {
    match level {
        b'0' => "EMERGENCY",
        b'1' => "ALERT",
        b'2' => "CRITICAL",
        b'3' => "ERROR",
        b'4' => "WARNING",
        b'5' => "NOTICE",
        b'6' => "INFO",
        b'7' => "DEBUG",
        _ => "UNKNOWN",
    }
}

/// A printable name of a message type byte for error messages (`D`, `0x00`).
pub fn type_name(t: u8) -> String {
    if t.is_ascii_graphic() {
        (t as char).to_string()
    } else {
        format!("0x{t:02x}")
    }
}

fn check_key_value(b: &[u8]) -> Result<(), String> {
    let key_len = *b.first().ok_or("empty body")? as usize;
    let key = b
        .get(1..1 + key_len)
        .ok_or_else(|| format!("key length {key_len} beyond the message"))?;
    let space = key
        .iter()
        .position(|&c| c == b' ')
        .ok_or("key is not `type name`")?;
    let ty = &key[..space];
    let value = &b[1 + key_len..];
    if ty.starts_with(b"char[") {
        return Ok(());
    }
    if let Some(t) = std::str::from_utf8(ty)
        .ok()
        .and_then(super::types::BaseType::parse)
    {
        if value.len() != t.size() {
            return Err(format!(
                "value of type {} has {} bytes, expected {}",
                t.c_name(),
                value.len(),
                t.size()
            ));
        }
    }
    Ok(())
}

/// Checks a message body the way [`Message::parse`] would, without building it (no
/// allocation): the decoder validates every message it hands out, most of which the caller
/// never looks at.
pub(crate) fn validate(msg_type: u8, body: &[u8]) -> Result<(), String> {
    match msg_type {
        kind::INFO | kind::PARAMETER => check_key_value(body),
        kind::INFO_MULTIPLE | kind::PARAMETER_DEFAULT => {
            check_key_value(body.get(1..).ok_or("empty body")?)
        }
        kind::LOGGING if body.len() < 9 => {
            Err(format!("logged string has {} bytes, needs 9", body.len()))
        }
        kind::LOGGING_TAGGED if body.len() < 11 => Err(format!(
            "tagged logged string has {} bytes, needs 11",
            body.len()
        )),
        kind::DROPOUT | kind::REMOVE_LOGGED if body.len() != 2 => {
            Err(format!("message has {} bytes, needs 2", body.len()))
        }
        kind::DATA if body.len() < 2 => Err("data message shorter than its msg_id".into()),
        kind::FLAG_BITS | kind::FORMAT | kind::ADD_LOGGED => {
            Message::parse(msg_type, body).map(|_| ())
        }
        _ => Ok(()),
    }
}
