//! Every construction method on one population, at budgets given on the command line, with the
//! CPU time each took: the comparison table of `docs/cycle.md`.
//!
//! `cargo run --release -p drivecycle-cycle --example methods -- TRACE.csv...` (trace CSVs as
//! written by `drivecycle ingest`; segments are traces, walking and cycling set aside as `build`
//! does). `RUNS` (a list like `random:1000000 local:1000:9000`) picks the runs: `METHOD:N` for
//! N candidates, `local|anneal:N:E` for N random candidates then E moves, `markov:N:ORDER`.

use std::time::Instant;

use drivecycle_cycle::screen::{screen, ScreenOptions};
use drivecycle_cycle::{build, BuildOptions, Cycle, MarkovOptions, Method, Param};

/// CPU time of this process (all threads), s, from /proc (Linux).
fn cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut pop = Vec::new();
    for path in std::env::args().skip(1) {
        for c in Cycle::load_segments(&path)? {
            if screen(&c, &ScreenOptions::default()).is_driving() {
                pop.push(c);
            }
        }
    }
    let runs = std::env::var("RUNS").unwrap_or_else(|_| {
        "random:10000 random:1000000 local:1000:9000 anneal:1000:9000 cluster:10000 \
         markov:10000:1 markov:10000:2 markov:10000:3"
            .into()
    });
    let snippets = std::env::var("SNIPPETS").map_or(true, |v| v != "0");
    println!(
        "{} traces; snippets {snippets}; {} threads",
        pop.len(),
        rayon::current_num_threads()
    );
    println!("method   candidates  moves  order  cpu_s  wall_s  score_%  safd_%  duration_s");
    for run in runs.split_whitespace() {
        let f: Vec<&str> = run.split(':').collect();
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<usize>().ok());
        let method = match f.first().copied() {
            Some("random") => Method::Random,
            Some("local") => Method::Local,
            Some("anneal") => Method::Anneal,
            Some("cluster") => Method::Cluster,
            Some("markov") => Method::Markov,
            _ => return Err(format!("unknown run {run}").into()),
        };
        let mut o = BuildOptions {
            method,
            candidates: num(1).unwrap_or(10_000),
            snippets,
            ..BuildOptions::default()
        };
        match method {
            Method::Local | Method::Anneal => o.evaluations = num(2).unwrap_or(9_000),
            Method::Markov => {
                o.markov = MarkovOptions {
                    order: num(2).unwrap_or(1),
                    ..MarkovOptions::default()
                }
            }
            _ => o.evaluations = 0,
        }
        let (c0, t0) = (cpu_s(), Instant::now());
        let r = build(&pop, &o)?;
        let wall = t0.elapsed().as_secs_f64();
        let cpu = cpu_s().zip(c0).map_or(f64::NAN, |(a, b)| a - b);
        let safd = r
            .assessment
            .rows
            .iter()
            .find(|x| x.param == Param::Safd)
            .map_or(f64::NAN, |x| x.weighted_pct);
        println!(
            "{:<8} {:>10} {:>6} {:>6} {:>6.2} {:>7.2} {:>8.2} {:>7.2} {:>10.0}",
            method.name(),
            o.candidates,
            r.evaluations,
            if method == Method::Markov {
                o.markov.order.to_string()
            } else {
                "-".into()
            },
            cpu,
            wall,
            r.assessment.score,
            safd,
            r.cycle.duration_s()
        );
    }
    Ok(())
}
