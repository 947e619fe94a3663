//! What the cycle commands say about the traces they read and the cycle they build: each trace
//! file's segments, filled share and the fixes its ingest dropped; traces set aside as not road
//! driving; the quality gates' warnings.

use drivecycle_cycle::screen::{screen, Screen, ScreenOptions};
use drivecycle_cycle::{Cycle, Warning};
pub use drivecycle_ingest::quality::{summarize, InputSummary};

/// Summaries of the inputs that carry any, each also printed on stderr.
pub fn report_inputs(inputs: &[String]) -> Vec<InputSummary> {
    let out: Vec<InputSummary> = inputs.iter().filter_map(|i| summarize(i)).collect();
    for s in &out {
        crate::term::note(&s.line());
    }
    out
}

/// Splits `population` into road driving and the rest (unless `keep`), printing a note on stderr
/// for each trace set aside. Errors when nothing would be left.
pub fn screen_population(
    population: Vec<Cycle>,
    keep: bool,
) -> anyhow::Result<(Vec<Cycle>, Vec<Screen>)> {
    let o = ScreenOptions::default();
    let mut kept = Vec::with_capacity(population.len());
    let mut set_aside = Vec::new();
    let n = population.len();
    for c in population {
        let s = screen(&c, &o);
        if keep || s.is_driving() {
            kept.push(c);
        } else {
            crate::term::note(&format!("note: set aside {}: {}", s.name, s.reason));
            set_aside.push(s);
        }
    }
    if kept.is_empty() {
        anyhow::bail!(
            "none of the {n} trace(s) is road driving (each set aside above); pass \
             --keep-non-driving to build from them anyway"
        );
    }
    if !set_aside.is_empty() {
        crate::term::note(&format!(
            "note: {} of {n} trace(s) set aside as not road driving (--keep-non-driving keeps them)",
            set_aside.len()
        ));
    }
    Ok((kept, set_aside))
}

/// Prints the warnings on stderr.
pub fn print_warnings(warnings: &[Warning]) {
    for w in warnings {
        crate::term::note(&format!("warning: {}", w.message));
    }
}
