//! The canonical "vehicle on cycle" benchmark: one forward simulation of UDDS and of WLTC
//! class 2 with the full model (driver, motor envelope and losses, brakes, battery current),
//! with and without per-step records, with a new file's 0.1 s sub-steps and with every optional
//! model on; the quasi-static analysis; and a 10 000-run parameter sweep spread over all cores. `scripts/bench-sim.sh` runs it beside FASTSim 3.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use drivecycle_cycle::Cycle;
use drivecycle_sim::{analyze, simulate, sweep, LimitMode, Param, SimOptions, Vehicle};

fn forward(c: &mut Criterion) {
    let v = Vehicle::default_study();
    for name in ["udds", "wltc2"] {
        let cycle = Cycle::load(name).expect("bundled cycle");
        let summary = SimOptions::default();
        let record = SimOptions {
            record_steps: true,
            ..SimOptions::default()
        };
        c.bench_function(&format!("sim/{name}/summary"), |b| {
            b.iter(|| simulate(&v, &cycle, &summary).expect("runs"))
        });
        c.bench_function(&format!("sim/{name}/steps"), |b| {
            b.iter(|| simulate(&v, &cycle, &record).expect("runs"))
        });
        c.bench_function(&format!("analyze/{name}"), |b| {
            b.iter(|| analyze(&v, &cycle))
        });
        // What a new vehicle file gets: limits enforced, 0.1 s sub-steps (ten per UDDS sample).
        let mut fresh = v.clone();
        fresh.limits.mode = LimitMode::Enforce;
        fresh.solver.max_step_s = 0.1;
        fresh.motor.constant_loss_at_standstill = false;
        c.bench_function(&format!("sim/{name}/substeps"), |b| {
            b.iter(|| simulate(&fresh, &cycle, &summary).expect("runs"))
        });
        // The same with every optional model of the vehicle file on.
        let every = every_model(&v);
        c.bench_function(&format!("sim/{name}/every_model"), |b| {
            b.iter(|| simulate(&every, &cycle, &summary).expect("runs"))
        });
    }
}

/// The study vehicle with every optional model on (docs/vehicle.md): LiFePO4 voltage curve,
/// resistance table, thermal model, inertias, speed shifting, rear-axle adhesion, barometric
/// air, HVAC table and a motor efficiency map.
fn every_model(base: &Vehicle) -> Vehicle {
    use drivecycle_sim::motor_map::EfficiencyMap;
    let mut v = base.clone();
    v.limits.mode = LimitMode::Enforce;
    v.solver.max_step_s = 0.1;
    v.motor.constant_loss_at_standstill = false;
    common::every_optional_model(&mut v);
    let mut csv = String::from("speed_rpm,torque_nm,efficiency_pct\n");
    for i in 0..=6 {
        for j in 0..=8 {
            let (n, t) = (1000.0 * f64::from(i), 25.0 * f64::from(j));
            let e = 93.0 - 15.0 * (-t / 30.0_f64).exp() - 12.0 * (-n / 800.0_f64).exp();
            csv += &format!("{n},{t},{e:.1}\n");
        }
    }
    v.motor.efficiency_map_csv = Some("bench map".into());
    v.motor.efficiency_map = Some(std::sync::Arc::new(
        EfficiencyMap::from_csv_str(&csv, "bench map").expect("valid map"),
    ));
    v.validate().expect("valid vehicle");
    v
}

fn sweeps(c: &mut Criterion) {
    let v = Vehicle::default_study();
    let udds = vec![Cycle::load("udds").expect("bundled cycle")];
    let values = Param::MassKg
        .values(1360.0, 2127.0, 10_000)
        .expect("valid range");
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.bench_function("udds/mass_kg/10000", |b| {
        b.iter_batched(
            || values.clone(),
            |vals| sweep(&v, Param::MassKg, &vals, &udds).expect("runs"),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, forward, sweeps);
criterion_main!(benches);
