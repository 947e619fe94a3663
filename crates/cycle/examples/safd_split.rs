//! Where a cycle's SAFD difference from a population comes from: the difference
//! Σ(cᵢ − pᵢ)² / Σpᵢ² × 100 % split by acceleration band and by speed band, to tell GPS-noise
//! tails (the outer acceleration bins) from missing driving (whole speed bands).
//!
//! `cargo run --release -p drivecycle-cycle --example safd_split -- CYCLE.csv TRACE.csv...`
//! (the cycle as `drivecycle build -o` writes it; trace CSVs as `drivecycle ingest` writes them,
//! walking and cycling set aside as `build` does).

use drivecycle_cycle::screen::{screen, ScreenOptions};
use drivecycle_cycle::{population_stats, stats, Cycle, StatsOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let cycle = Cycle::load(
        &args
            .next()
            .ok_or("usage: safd_split CYCLE.csv TRACE.csv...")?,
    )?;
    let mut pop = Vec::new();
    for path in args {
        for c in Cycle::load_segments(&path)? {
            if screen(&c, &ScreenOptions::default()).is_driving() {
                pop.push(c);
            }
        }
    }
    let opts = StatsOptions::default();
    let p = population_stats(&pop, &opts)?.safd;
    let c = stats(&cycle, &opts)?.safd;
    let p2: f64 = p.time_pct.iter().map(|x| x * x).sum();
    let term = |keep: &dyn Fn(usize, usize) -> bool| -> f64 {
        let mut s = 0.0;
        for i in 0..p.speed_bins {
            for j in 0..p.accel_bins {
                if keep(i, j) {
                    let k = i * p.accel_bins + j;
                    s += (c.time_pct[k] - p.time_pct[k]).powi(2);
                }
            }
        }
        s / p2 * 100.0
    };
    let a = |j: usize| p.accel_centre_mps2[j].abs();
    println!(
        "{} traces; SAFD difference {:.2} %",
        pop.len(),
        term(&|_, _| true)
    );
    println!("by |acceleration| (bin centre):");
    for (name, lo, hi) in [
        ("0 (steady, idle)", 0.0, 0.1),
        ("0.25-0.75", 0.1, 0.8),
        ("1-2", 0.8, 2.1),
        ("2.25-2.75", 2.1, 2.9),
        ("outer bins (>= 2.875)", 2.9, f64::INFINITY),
    ] {
        let part = term(&|_, j| a(j) >= lo && a(j) < hi);
        let pop_pct: f64 = (0..p.speed_bins)
            .flat_map(|i| (0..p.accel_bins).map(move |j| (i, j)))
            .filter(|&(_, j)| a(j) >= lo && a(j) < hi)
            .map(|(i, j)| p.time_pct[i * p.accel_bins + j])
            .sum();
        println!("  {name:<24} {part:8.2} %  (population time {pop_pct:5.1} %)");
    }
    println!("by speed (bin lower edge):");
    for (lo, hi) in [
        (0.0, 5.0),
        (5.0, 50.0),
        (50.0, 70.0),
        (70.0, 110.0),
        (110.0, 1e9),
    ] {
        let part = term(&|i, _| p.speed_lo_kmh[i] >= lo && p.speed_lo_kmh[i] < hi);
        println!("  {lo:>5}-{hi:<5} km/h {part:8.2} %");
    }
    Ok(())
}
