//! Times one forward simulation of a vehicle on a bundled cycle, for `scripts/bench-fastsim.sh`
//! (FASTSim's `SimDrive.run()` beside it). The vehicle is a drivecycle TOML file or a FASTSim 3
//! YAML file (imported as `drivecycle vehicle import` does).
//!   cargo run --release -p drivecycle-sim --example sim_time -- VEHICLE CYCLE [RUNS] [MAX_STEP_S]
//! MAX_STEP_S sets `solver.max_step_s` (0: one step per sample). Prints one JSON object:
//! {"vehicle", "cycle", "runs", "max_step_s", "power_step_kw", "median_us", "min_us",
//!  "battery_net_kwh"}.

use std::time::Instant;

use drivecycle_cycle::Cycle;
use drivecycle_sim::{fastsim::import_fastsim_yaml, simulate_summary, SimOptions, Vehicle};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, cycle, rest @ ..] = args.as_slice() else {
        return Err("usage: sim_time VEHICLE CYCLE [RUNS] [MAX_STEP_S]".into());
    };
    let runs: usize = rest.first().map_or(Ok(200), |r| r.parse())?;
    let mut v = if path.ends_with(".yaml") || path.ends_with(".yml") {
        import_fastsim_yaml(&std::fs::read_to_string(path)?, path)?.vehicle
    } else {
        Vehicle::from_path(std::path::Path::new(path))?
    };
    if let Some(s) = rest.get(1) {
        v.solver.max_step_s = s.parse()?;
    }
    let c = Cycle::load(cycle)?;
    let opts = SimOptions::default();
    // One untimed run: warms the caches and checks that the vehicle runs the cycle.
    let first = simulate_summary(&v, &c, &opts)?;
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t0 = Instant::now();
        let s = simulate_summary(&v, &c, &opts)?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(s);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"vehicle\": {:?}, \"cycle\": {:?}, \"runs\": {runs}, \"max_step_s\": {}, \"power_step_kw\": {}, \"median_us\": {:.2}, \"min_us\": {:.2}, \"battery_net_kwh\": {:.6}}}",
        path,
        cycle,
        v.solver.max_step_s,
        v.solver.power_step_kw,
        times[runs / 2],
        times[0],
        first.energy.battery_net_kwh
    );
    Ok(())
}
