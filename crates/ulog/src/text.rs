//! The texts of pyulog's tools, byte for byte: `ulog_info` ([`info`]), `ulog_params`
//! ([`params`]) and `ulog_messages` ([`messages`] and [`message_lines`]).

use std::collections::BTreeMap;
use std::fmt::{self, Write};

use crate::pyfmt;
use crate::{log_level_name, InfoValue, Ulog};

/// The text `f` writes; writing to a `String` cannot fail.
fn text(f: impl FnOnce(&mut String) -> fmt::Result) -> String {
    let mut s = String::new();
    let _ = f(&mut s);
    s
}

/// µs as pyulog prints a time: `int(t/1e6)`, then divmod into h:mm:ss.
fn hms(us: f64) -> String {
    let s = us / 1e6;
    let s = if s.is_finite() && s > 0.0 {
        s as u64
    } else {
        0
    };
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// `ulog_info -v` (`brief`: without `-v`, multi-info keys as counts and no `perf_*` info),
/// then what was lost to damage, which pyulog does not say.
pub fn info(u: &Ulog<'_>, brief: bool) -> String {
    text(|o| {
        if u.file_corruption {
            writeln!(o, "Warning: file has data corruption(s)")?;
        }
        writeln!(
            o,
            "Logging start time: {}, duration: {}",
            hms(u.start_timestamp_us as f64),
            hms(u.last_timestamp_us as f64 - u.start_timestamp_us as f64)
        )?;
        if u.dropouts.is_empty() {
            writeln!(o, "No Dropouts")?;
        } else {
            let total: u64 = u.dropouts.iter().map(|d| d.duration_ms as u64).sum();
            let max = u.dropouts.iter().map(|d| d.duration_ms).max().unwrap_or(0);
            writeln!(
                o,
                "Dropouts: count: {}, total duration: {:.1} s, max: {} ms, mean: {} ms",
                u.dropouts.len(),
                total as f64 / 1000.0,
                max,
                total / u.dropouts.len() as u64
            )?;
        }
        if let Some(v) = u.version_string() {
            writeln!(o, "SW Version: {v}")?;
        }
        info_messages(o, u, brief)?;
        writeln!(o)?;
        writeln!(
            o,
            "{:<41} {:7}, {:10}",
            "Name (multi id, message size in bytes)", "number of data points", "total bytes"
        )?;
        let mut sets: Vec<_> = u.datasets.iter().collect();
        // pyulog sorts by name + str(multi_id) as one string.
        sets.sort_by_cached_key(|d| format!("{}{}", d.name, d.multi_id));
        for d in sets {
            let name_id = format!("{} ({}, {})", d.name, d.multi_id, d.layout.size);
            writeln!(
                o,
                " {:<40} {:7} {:10}",
                name_id,
                d.len(),
                d.layout.size * d.len()
            )?;
        }
        if !u.damage.is_empty() {
            writeln!(o)?;
            writeln!(o, "Damage (not in pyulog's output):")?;
            for line in u.damage.summary_lines() {
                writeln!(o, " {line}")?;
            }
        }
        Ok(())
    })
}

/// `ulog_info`'s info and multi-info messages.
fn info_messages(o: &mut String, u: &Ulog<'_>, brief: bool) -> fmt::Result {
    writeln!(o, "Info Messages:")?;
    for (k, (_, v)) in &u.info {
        if !brief || !k.starts_with("perf_") {
            writeln!(o, " {k}: {}", pyfmt::py_str(v))?;
        }
    }
    if u.info_multiple.is_empty() {
        return Ok(());
    }
    if brief {
        let parts: Vec<String> = u
            .info_multiple
            .iter()
            .map(|(k, (_, v))| format!("[{k}: {}]", v.len()))
            .collect();
        writeln!(o, "Info Multiple Messages: {}", parts.join(", "))
    } else {
        writeln!(o, "Info Multiple Messages:")?;
        for (k, (_, v)) in &u.info_multiple {
            writeln!(o, " {k}: {}", pyfmt::py_nested_list(v))?;
        }
        Ok(())
    }
}

/// How `ulog_params` lists the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamChanges {
    /// Each value, then its changes on the same line (pyulog's default).
    Values,
    /// The values, and under each a `timestamp,0,…` line with the time of each change (`-t`).
    Timestamps,
    /// The values only (`-i`, and `-d`).
    Initial,
}

/// Which default values `ulog_params -d` lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum DefaultKind {
    /// System-wide defaults.
    System,
    /// Defaults of the current setup (airframe).
    #[cfg_attr(feature = "clap", value(name = "current_setup"))]
    CurrentSetup,
}

/// The settings of `ulog_params` (with the `clap` feature, `drivecycle ulog params`'s flags).
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ParamsOptions {
    /// Add a `timestamp,0,…` line under each parameter with the time of each change.
    #[cfg_attr(feature = "clap", arg(short = 't', long))]
    pub timestamps: bool,
    /// Only the initial values, not the changes.
    #[cfg_attr(feature = "clap", arg(short = 'i', long))]
    pub initial: bool,
    /// Print default values instead of configured ones (implies --initial).
    #[cfg_attr(feature = "clap", arg(short = 'd', long = "default", value_enum))]
    pub default: Option<DefaultKind>,
    /// Field delimiter.
    #[cfg_attr(feature = "clap", arg(short = 'l', long,
        default_value_t = ParamsOptions::default().delimiter))]
    pub delimiter: String,
}

impl Default for ParamsOptions {
    fn default() -> Self {
        ParamsOptions {
            timestamps: false,
            initial: false,
            default: None,
            delimiter: ",".into(),
        }
    }
}

impl ParamsOptions {
    /// Only the initial values: asked for, or implied by listing defaults (which have no
    /// changes).
    pub fn initial_only(&self) -> bool {
        self.initial || self.default.is_some()
    }

    /// How [`params`] lists the changes: the timestamps when asked for, even with `initial`.
    pub fn changes(&self) -> ParamChanges {
        if self.timestamps {
            ParamChanges::Timestamps
        } else if self.initial_only() {
            ParamChanges::Initial
        } else {
            ParamChanges::Values
        }
    }
}

/// The parameters `ulog_params` lists: the initial values, or with `default` the log's default
/// values of that kind (none when it has no defaults of that kind); `None` when the log has no
/// default parameters at all.
pub fn listed_params<'u>(
    u: &'u Ulog<'_>,
    default: Option<DefaultKind>,
) -> Option<&'u BTreeMap<String, InfoValue>> {
    static EMPTY: BTreeMap<String, InfoValue> = BTreeMap::new();
    let Some(kind) = default else {
        return Some(&u.initial_parameters);
    };
    if !u.has_default_parameters() {
        return None;
    }
    // The bit of the default type in the log's parameter-default messages.
    let bit = match kind {
        DefaultKind::System => 0,
        DefaultKind::CurrentSetup => 1,
    };
    Some(u.default_parameters.get(&bit).unwrap_or(&EMPTY))
}

/// `ulog_params`: `params` (the log's initial or default parameters) as `name,value` lines
/// with `delimiter`, and the changes the log records as `changes` says.
pub fn params(
    u: &Ulog<'_>,
    params: &BTreeMap<String, InfoValue>,
    changes: ParamChanges,
    delimiter: &str,
) -> String {
    let d = delimiter;
    text(|o| {
        for (k, v) in params {
            write!(o, "{k}{d}{}", pyfmt::py_str(v))?;
            let changed = u.changed_parameters.iter().filter(|c| &c.name == k);
            match changes {
                ParamChanges::Timestamps => {
                    for c in changed.clone() {
                        write!(o, "{d}{}", pyfmt::py_str(&c.value))?;
                    }
                    write!(o, "\ntimestamp{d}0")?;
                    for c in changed {
                        write!(o, "{d}{}", c.timestamp_us)?;
                    }
                }
                ParamChanges::Values => {
                    for c in changed {
                        write!(o, "{d}{}", pyfmt::py_str(&c.value))?;
                    }
                }
                ParamChanges::Initial => {}
            }
            writeln!(o)?;
        }
        Ok(())
    })
}

/// A line of `ulog_messages`: a logged string, or a PX4 event with its arguments filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct TextMessage {
    /// µs of the log clock.
    pub timestamp_us: u64,
    /// `INFO`, `WARNING`, …
    pub level: &'static str,
    pub text: String,
}

/// The messages `ulog_messages` lists, in time order: on a PX4 log its decoded events first and
/// then the logged strings (a stable sort keeps that order at equal times, as pyulog's does),
/// else the strings. The second value says why the events could not be decoded.
pub fn messages(u: &Ulog<'_>) -> (Vec<TextMessage>, Option<String>) {
    let px4 = matches!(u.info.get("sys_name"), Some((_, v)) if v.as_str() == Some("PX4"));
    let events = if px4 { px4_events(u) } else { None };
    // Without the decoder the events' string copies are all there is of them: those stay.
    let decoded = events.is_some();
    let (mut list, failed) = match events {
        Some(Ok(e)) => (e, None),
        Some(Err(e)) => (Vec::new(), Some(e)),
        None => (Vec::new(), None),
    };
    for m in &u.logged_messages {
        // PX4 also logs each event as a string with a trailing tab; pyulog drops those copies
        // on PX4 logs.
        if decoded && m.text.ends_with('\t') {
            continue;
        }
        list.push(TextMessage {
            timestamp_us: m.timestamp_us,
            level: log_level_name(m.level),
            text: m.text.clone(),
        });
    }
    list.sort_by_key(|m| m.timestamp_us);
    (list, failed)
}

/// The log's PX4 events as messages, or why they could not be decoded.
#[cfg(feature = "px4-events")]
fn px4_events(u: &Ulog<'_>) -> Option<Result<Vec<TextMessage>, String>> {
    Some(crate::px4_events(u).map(|events| {
        events
            .into_iter()
            .map(|e| TextMessage {
                timestamp_us: e.timestamp_us,
                level: e.level,
                text: e.message,
            })
            .collect()
    }))
}

/// Built without the decoder: no events.
#[cfg(not(feature = "px4-events"))]
fn px4_events(_: &Ulog<'_>) -> Option<Result<Vec<TextMessage>, String>> {
    None
}

/// `ulog_messages`: a line per message, its time as h:mm:ss.mmm.
pub fn message_lines(list: &[TextMessage]) -> String {
    text(|o| {
        for m in list {
            // pyulog: int(t / 1000) ms, then h:mm:ss.mmm.
            let total_ms = (m.timestamp_us as f64 / 1000.0) as u64;
            let s = total_ms / 1000;
            writeln!(
                o,
                "{}:{:02}:{:02}.{:03} {}: {}",
                s / 3600,
                s / 60 % 60,
                s % 60,
                total_ms % 1000,
                m.level,
                m.text
            )?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::{hms, message_lines, DefaultKind, ParamChanges, ParamsOptions, TextMessage};

    /// The flag combinations of `ulog_params`: `-t` wins, `-d` implies `-i`.
    #[test]
    fn params_options_choose_the_changes_listed() {
        let o = |timestamps, initial, default| ParamsOptions {
            timestamps,
            initial,
            default,
            ..ParamsOptions::default()
        };
        assert_eq!(ParamsOptions::default().delimiter, ",");
        assert_eq!(o(false, false, None).changes(), ParamChanges::Values);
        assert_eq!(o(false, true, None).changes(), ParamChanges::Initial);
        assert_eq!(o(true, true, None).changes(), ParamChanges::Timestamps);
        let defaults = o(false, false, Some(DefaultKind::System));
        assert!(defaults.initial_only());
        assert_eq!(defaults.changes(), ParamChanges::Initial);
        assert!(!o(true, false, None).initial_only());
    }

    #[test]
    fn times_are_whole_seconds_as_pyulog_prints_them() {
        assert_eq!(hms(3_723_900_000.0), "1:02:03");
        // A log whose last timestamp is before its first: 0, not a wrapped-around time.
        assert_eq!(hms(-5.0), "0:00:00");
    }

    #[test]
    fn a_message_line_has_its_time_to_the_millisecond() {
        let m = TextMessage {
            timestamp_us: 61_234_567,
            level: "INFO",
            text: "[commander] Takeoff detected".into(),
        };
        assert_eq!(
            message_lines(&[m]),
            "0:01:01.234 INFO: [commander] Takeoff detected\n"
        );
    }
}
