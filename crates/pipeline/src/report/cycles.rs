//! The study's per-cycle figures (its Figures 21–26 and 36–43) for every cycle the run set
//! beside the built one: HWFET, WLTC class 2 and any `--compare-cycle`. The built cycle's are
//! in the sections before. Each cycle is read again by the name `analysis.json` gives it (a
//! bundled cycle, or a file by its absolute path) and the vehicle of `vehicle.toml` is run on
//! it here, so the report stays a function of the run folder.

use std::path::Path;

use drivecycle_cycle::Cycle;
use drivecycle_report::html::{Block, Section};
use drivecycle_report::{line_chart, LineChart, Series, Style};
use drivecycle_sim::{SimOptions, SimResult, Vehicle};

use super::{f, Charts};
use crate::results::RunResults;
use crate::stages::REGEN_SHARES;

pub(super) fn section(
    r: &RunResults,
    charts: &mut Charts,
    progress: &mut dyn FnMut(&str),
) -> Section {
    let mut blocks = vec![Block::Paragraph(
        "The study draws its torque, power, state-of-charge, loss and energy figures for each \
         cycle it compares; here they are for each cycle set beside the built one (the built \
         cycle's own are in the sections above)."
            .into(),
    )];
    for (k, a) in r.analysis.cycles.iter().enumerate().skip(1) {
        progress(&format!("cycle {}", short(&a.cycle)));
        match Cycle::load(&a.cycle) {
            Ok(c) => blocks.extend(figures(&r.vehicle, &c, k, charts)),
            Err(e) => blocks.push(Block::Note(format!(
                "{}: not drawn, the cycle cannot be read again ({e})",
                a.cycle
            ))),
        }
    }
    Section {
        id: "cycles".into(),
        heading: "Every cycle compared".into(),
        blocks,
    }
}

/// A cycle's display name: a file's name without its folder.
fn short(name: &str) -> String {
    if Path::new(name).is_absolute() {
        Path::new(name)
            .file_stem()
            .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned())
    } else {
        name.to_string()
    }
}

/// A chart file stem from a cycle name: letters and digits, others `_`.
fn stem(k: usize, name: &str) -> String {
    let s: String = short(name)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    format!("cycle{k}_{s}")
}

fn figures(v: &Vehicle, c: &Cycle, k: usize, charts: &mut Charts) -> Vec<Block> {
    let name = short(&c.name);
    let st = stem(k, &c.name);
    let mut blocks = Vec::new();
    let t = &c.time_s;
    // Figures 21–23: the quasi-static torque demand in each gear.
    let force = drivecycle_sim::traction_force_n(v, c);
    let demand: Vec<(String, Vec<f64>)> = (1..=v.gearbox.ratios.len())
        .filter_map(|g| {
            let gear = u8::try_from(g).ok()?;
            let ratio = v.overall_ratio(gear)?;
            Some((
                format!("gear {g}"),
                force.iter().map(|f| f * v.wheel.radius_m / ratio).collect(),
            ))
        })
        .collect();
    let title = format!("Torque {name} asks of the motor in each gear");
    let height = 100 + 190 * u32::try_from(demand.len()).unwrap_or(5);
    let mut chart = LineChart::new(&title, "time (s)", "motor torque demand (N·m)")
        .panels()
        .size(960, height)
        .ref_line("motor peak torque", v.motor.peak_torque_nm);
    for (i, (label, y)) in demand.iter().enumerate() {
        chart = chart.series(Series::new(label, t, y).color(i));
    }
    blocks.push(charts.add_or_note(
        &format!("{st}_torque_demand_gears"),
        &format!("{name}: quasi-static motor torque demand T = F·r/G in each gear (the study's Figures 21–23)"),
        line_chart(&chart),
    ));

    let runs: Vec<(f64, SimResult)> = REGEN_SHARES
        .iter()
        .filter_map(|&share| {
            drivecycle_sim::simulate(
                v,
                c,
                &SimOptions {
                    regen_share: Some(share),
                    record_steps: true,
                    ..SimOptions::default()
                },
            )
            .ok()
            .map(|r| (share, r))
        })
        .collect();
    if runs.len() != REGEN_SHARES.len() {
        blocks.push(Block::Note(format!(
            "{name}: the forward model did not run on it"
        )));
        return blocks;
    }
    // Figures 24–26 and 40–42: power and loss at the vehicle's own regeneration share.
    let own = v.brakes.regen_share;
    if let Ok(main) = drivecycle_sim::simulate(
        v,
        c,
        &SimOptions {
            record_steps: true,
            ..SimOptions::default()
        },
    ) {
        let col = |pick: fn(&drivecycle_sim::Step) -> f64| -> Vec<f64> {
            main.steps.iter().map(pick).collect()
        };
        let (ts, pm, pb, loss) = (
            col(|s| s.time_s),
            col(|s| s.motor_power_kw),
            col(|s| s.battery_power_kw),
            col(|s| s.motor_loss_kw),
        );
        let s = &main.summary;
        let title = format!("Motor power and loss on {name}, gear {}", s.gear);
        blocks.push(
            charts.add_or_note(
                &format!("{st}_motor_power"),
                &format!(
                    "{name}: motor shaft power, battery power and motor loss in gear {} at {} % \
                 regeneration; peak {} kW, loss {}–{} kW, {} Wh/km (the study's Figures 24–26 \
                 and 40–42)",
                    s.gear,
                    f(own * 100.0, 0),
                    f(s.peak_motor_power_kw, 1),
                    f(s.min_motor_loss_kw, 2),
                    f(s.max_motor_loss_kw, 2),
                    f(s.wh_per_km, 1)
                ),
                line_chart(
                    &LineChart::new(&title, "time (s)", "power (kW)")
                        .series(Series::new("battery power", &ts, &pb).color(4))
                        .series(
                            Series::new("motor shaft power", &ts, &pm)
                                .style(Style::Area)
                                .color(0),
                        )
                        .series(Series::new("motor loss", &ts, &loss).color(2))
                        .ref_line("motor peak power", v.motor.peak_power_kw),
                ),
            ),
        );
    }
    // Figures 36–38 and 43: state of charge and net energy at each share.
    let labels: Vec<String> = runs
        .iter()
        .map(|(s, _)| format!("regen {} %", f(s * 100.0, 0)))
        .collect();
    let series = |pick: fn(&drivecycle_sim::Step) -> f64| -> Vec<(Vec<f64>, Vec<f64>)> {
        runs.iter()
            .map(|(_, r)| {
                (
                    r.steps.iter().map(|s| s.time_s).collect(),
                    r.steps.iter().map(pick).collect(),
                )
            })
            .collect()
    };
    let soc = series(|s| s.soc_pct);
    let title = format!("State of charge on {name} at each regeneration share");
    let mut chart = LineChart::new(&title, "time (s)", "state of charge (%)").free_y();
    for (i, (x, y)) in soc.iter().enumerate() {
        chart = chart.series(Series::new(&labels[i], x, y));
    }
    blocks.push(charts.add_or_note(
        &format!("{st}_soc_regen"),
        &format!("{name}: state of charge at regeneration shares 0, 30, 50 and 80 % (the study's Figures 36–38)"),
        line_chart(&chart),
    ));
    let energy = series(|s| s.energy_out_kwh - s.energy_in_kwh);
    let title = format!("Net battery energy on {name}, with and without regeneration");
    let mut chart = LineChart::new(&title, "time (s)", "net battery energy (kWh)");
    for (i, (x, y)) in energy.iter().enumerate() {
        let s = Series::new(&labels[i], x, y);
        chart = chart.series(if i == 0 { s.style(Style::Dashed) } else { s });
    }
    let base = runs[0].1.summary.energy.battery_net_kwh;
    let saves: Vec<String> = runs
        .iter()
        .skip(1)
        .map(|(s, r)| {
            format!(
                "{} kWh at {} %",
                f(base - r.summary.energy.battery_net_kwh, 3),
                f(s * 100.0, 0)
            )
        })
        .collect();
    blocks.push(charts.add_or_note(
        &format!("{st}_energy_regen"),
        &format!(
            "{name}: cumulative net battery energy, out − in at the terminals; regeneration saves \
             {} against 0 % (the study's Figure 43)",
            saves.join(", ")
        ),
        line_chart(&chart),
    ));
    // Figure 39's currents and the energy, as a table.
    blocks.push(super::sections::regen_summaries_table(
        format!("{name} at each regeneration share"),
        runs.iter().map(|(share, r)| (*share, &r.summary)),
    ));
    blocks
}
