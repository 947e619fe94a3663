//! What the commands say on stderr besides errors: notes and warnings, progress bars and
//! spinners. `--quiet` silences all of it, `--verbose` adds each stage's record even when
//! stderr is not a terminal; bars and spinners are drawn only on a terminal.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// How much the commands say on stderr.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
pub enum Level {
    /// Errors only.
    Quiet = 0,
    /// Notes, warnings and (on a terminal) progress.
    Normal = 1,
    /// Also each stage's record and timings, terminal or not.
    Verbose = 2,
}

static LEVEL: AtomicU8 = AtomicU8::new(Level::Normal as u8);

/// Sets the level for the rest of the process (from `--quiet` / `--verbose`).
pub fn set_level(l: Level) {
    LEVEL.store(l as u8, Ordering::Relaxed);
}

pub fn level() -> Level {
    match LEVEL.load(Ordering::Relaxed) {
        0 => Level::Quiet,
        1 => Level::Normal,
        _ => Level::Verbose,
    }
}

/// A note or warning on stderr, unless `--quiet`.
pub fn note(line: &str) {
    if level() > Level::Quiet {
        eprintln!("{line}");
    }
}

/// A line on stderr only with `--verbose`.
pub fn detail(line: &str) {
    if level() >= Level::Verbose {
        eprintln!("{line}");
    }
}

/// True when progress is drawn: stderr is a terminal and not `--quiet`.
pub fn draws() -> bool {
    level() > Level::Quiet && std::io::stderr().is_terminal()
}

/// A bar of `total` steps with count, percentage and time left; hidden unless [`draws`].
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let b = if draws() {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    b.set_style(
        ProgressStyle::with_template(
            // The bar takes what the terminal's width leaves, so the line never wraps.
            "{msg} [{wide_bar}] {human_pos}/{human_len} {percent:>3}% {eta} left",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b.enable_steady_tick(Duration::from_millis(200));
    b
}

/// Runs `work` under a bar of `total` steps that follows the count `work` adds to (from any
/// thread), cleared when it returns.
pub fn counted<T>(total: u64, what: &str, work: impl FnOnce(&AtomicUsize) -> T) -> T {
    let bar = bar(total, what);
    let done = AtomicUsize::new(0);
    std::thread::scope(|s| {
        s.spawn(|| {
            while !bar.is_finished() {
                bar.set_position(done.load(Ordering::Relaxed) as u64);
                std::thread::sleep(Duration::from_millis(100));
            }
        });
        let out = work(&done);
        bar.finish_and_clear();
        out
    })
}

/// A spinner for work of unknown length, with a count of what is done; hidden unless
/// [`draws`].
pub fn spinner(what: &str) -> ProgressBar {
    let b = if draws() {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    b.set_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed:.dim}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    b.set_message(what.to_string());
    b.enable_steady_tick(Duration::from_millis(80));
    b
}

/// `text` with every line over 80 columns wrapped at spaces, continuation lines indented to
/// where the line's value starts (after a label and a run of two or more spaces), so label–value
/// summaries stay within 80 columns.
pub fn fit_80(text: &str) -> String {
    const WIDTH: usize = 80;
    let mut out = String::with_capacity(text.len() + 64);
    for line in text.lines() {
        let chars: Vec<char> = line.chars().collect();
        if chars.len() <= WIDTH {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        // The value starts after the first run of two spaces that follows a non-space.
        let lead = chars.iter().take_while(|c| **c == ' ').count();
        let hang = (lead..chars.len().saturating_sub(1))
            .find(|&i| chars[i] == ' ' && chars[i + 1] == ' ' && i > lead)
            .map(|i| i + chars[i..].iter().take_while(|c| **c == ' ').count())
            .filter(|&h| h < WIDTH / 2)
            .unwrap_or(lead + 2);
        let mut rest: &[char] = &chars;
        let mut first = true;
        while !rest.is_empty() {
            let room = if first { WIDTH } else { WIDTH - hang };
            if !first {
                out.extend(std::iter::repeat_n(' ', hang));
            }
            if rest.len() <= room {
                out.extend(rest);
                out.push('\n');
                break;
            }
            // Break at the last space that leaves the line within the width.
            let cut = rest[..=room]
                .iter()
                .rposition(|&c| c == ' ')
                .filter(|&k| k > 0 && (!first || k > hang))
                .unwrap_or(room);
            out.extend(
                rest[..cut]
                    .iter()
                    .rev()
                    .skip_while(|c| **c == ' ')
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev(),
            );
            out.push('\n');
            rest = &rest[cut..];
            while rest.first() == Some(&' ') {
                rest = &rest[1..];
            }
            first = false;
        }
    }
    out
}

/// The notes of a library call (`drivecycle_pipeline::commands`) as [`note`]s, as they come.
pub struct Notes;

impl drivecycle_pipeline::Progress for Notes {
    fn note(&mut self, line: &str) {
        note(line);
    }
}

#[cfg(test)]
mod tests {
    use super::fit_80;

    #[test]
    fn long_label_value_lines_wrap_under_their_value() {
        // 21 columns of label, then a value of 30 five-letter words (179 columns in all):
        // broken at spaces into lines of at most 80, continued at column 21.
        let value = vec!["abcde"; 30].join(" ");
        let line = format!("  limits             {value}");
        let out = fit_80(&format!("short line\n{line}\n"));
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], "short line");
        assert!(lines.iter().all(|l| l.chars().count() <= 80), "{out}");
        assert!(lines[1].starts_with("  limits             abcde"));
        assert!(
            lines[2..]
                .iter()
                .all(|l| l.starts_with(&" ".repeat(21)) && !l[21..].starts_with(' ')),
            "{out}"
        );
        // Nothing lost: the words, in order.
        let words: Vec<&str> = out.split_whitespace().collect();
        assert_eq!(words.len(), 2 + 1 + 30);
        assert!(words[3..].iter().all(|w| *w == "abcde"));
    }
}
