//! What the commands say on stderr besides errors: notes and warnings, progress bars and
//! spinners. `--quiet` silences all of it, `--verbose` adds each stage's record even when
//! stderr is not a terminal; bars and spinners are drawn only on a terminal.

use std::io::{IsTerminal, Write};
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

/// A command's text on stdout.
pub fn print(text: &str) -> std::io::Result<()> {
    std::io::stdout().lock().write_all(text.as_bytes())
}

/// A command's text on stdout or, when stdout carries the command's data (`-o -`), on stderr
/// unless `--quiet`, so that the two do not mix.
pub fn print_beside(text: &str, data_on_stdout: bool) -> std::io::Result<()> {
    if !data_on_stdout {
        print(text)
    } else if level() > Level::Quiet {
        std::io::stderr().lock().write_all(text.as_bytes())
    } else {
        Ok(())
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

/// The notes of a library call (`drivecycle_pipeline::commands`) as [`note`]s, as they come.
pub struct Notes;

impl drivecycle_pipeline::Progress for Notes {
    fn note(&mut self, line: &str) {
        note(line);
    }
}
