//! The report's sections after the summary, each from the typed result it shows.

use std::collections::BTreeMap;
use std::path::Path;

use drivecycle_report::html::{Block, Cell, Column, Mark, Section, Table};
use drivecycle_report::{
    bar_chart, contour, line_chart, speed_trace, BarChart, BarSeries, LineChart, Series, Span,
    SpeedTrace, Style,
};
use drivecycle_sim::SweepRow;
use drivecycle_trace::Trace;
use serde_json::Value;

use super::{distance_duration, f, flatten, motor, opt, speed_kmh, Charts};
use crate::results::{
    AnalysisFile, BuildSummary, IngestSummary, MotorLimits, RegenRun, RunResults, SeriesTable,
    StatRow, StatsSummary, SweepFile,
};

pub(super) fn ingest(ing: &IngestSummary) -> Section {
    let mut t = Table {
        caption: "Inputs and what the cleaner kept".into(),
        columns: vec![
            Column::text("input"),
            Column::text("trace"),
            Column::num("fixes read"),
            Column::num("fixes kept"),
            Column::num("gaps"),
            Column::num("segments"),
            Column::num("filled (%)"),
            Column::num("duration (min)"),
            Column::num("distance (km)"),
            Column::num("max speed (km/h)"),
        ],
        rows: Vec::new(),
    };
    let mut reasons: BTreeMap<String, u64> = BTreeMap::new();
    let mut warnings = Vec::new();
    for input in &ing.inputs {
        let file = Path::new(&input.path)
            .file_name()
            .map_or_else(|| input.path.clone(), |f| f.to_string_lossy().into_owned());
        if let Some(e) = &input.error {
            let mut row = vec![
                Cell::new(file.clone()),
                Cell::marked(format!("failed: {e}"), Mark::Bad),
            ];
            row.resize(10, Cell::new(""));
            t.rows.push(row);
            continue;
        }
        for tr in &input.traces {
            let Some(r) = &tr.report else {
                let mut row = vec![
                    Cell::new(file.clone()),
                    Cell::new("read as a time–speed trace"),
                ];
                row.resize(10, Cell::new("–"));
                t.rows.push(row);
                continue;
            };
            if let Some(Value::Object(m)) = r.get("dropped") {
                for (k, v) in m {
                    *reasons.entry(k.replace('_', " ")).or_default() += v.as_u64().unwrap_or(0);
                }
            }
            if let Some(Value::Array(ws)) = r.get("warnings") {
                warnings.extend(
                    ws.iter()
                        .filter_map(|w| w.as_str())
                        .map(|w| format!("{}: {w}", tr.name)),
                );
            }
            // The trace's name is the input's path and then its part (trip, vehicle, topic).
            let part = tr.name.strip_prefix(&input.path).unwrap_or(&tr.name).trim();
            t.rows.push(cleaned_row(&file, part, r));
        }
    }
    let mut blocks = vec![Block::Table(t)];
    let nonzero: Vec<(String, u64)> = reasons.into_iter().filter(|(_, n)| *n > 0).collect();
    if !nonzero.is_empty() {
        blocks.push(Block::Table(Table {
            caption: "Fixes dropped, by reason".into(),
            columns: vec![Column::text("reason"), Column::num("fixes")],
            rows: nonzero
                .into_iter()
                .map(|(k, n)| vec![Cell::new(k), Cell::new(n.to_string())])
                .collect(),
        }));
    }
    blocks.extend(warnings.into_iter().map(Block::Note));
    if let Some(line) = crate::stages::privacy_line(ing) {
        blocks.push(Block::Note(format!(
            "{line}. The table gives the cleaner's figures, before the scrubbing; the traces, \
             the population and everything after them are scrubbed."
        )));
    }
    Section {
        id: "ingest".into(),
        heading: "Ingest".into(),
        blocks,
    }
}

/// One row of the ingest table from a cleaner's report.
fn cleaned_row(file: &str, part: &str, r: &Value) -> Vec<Cell> {
    let num = |k: &str| r.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let gaps = r
        .get("gaps")
        .and_then(|g| g.get("count"))
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let segments = r
        .get("segments")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    vec![
        Cell::new(file.to_string()),
        Cell::new(if part.is_empty() { "–" } else { part }),
        Cell::new(f(num("fixes_read"), 0)),
        Cell::new(f(num("fixes_kept"), 0)),
        Cell::new(gaps.to_string()),
        Cell::new(segments.to_string()),
        Cell::new(f(num("filled_share") * 100.0, 1)),
        Cell::new(f(num("duration_s") / 60.0, 1)),
        Cell::new(f(num("distance_m") / 1000.0, 3)),
        Cell::new(f(num("max_speed_kmh"), 1)),
    ]
}

/// All traces on one time axis, one after the other, with the silences between a trace's
/// segments (where the logger stopped) left out so that days between drives take no room;
/// the micro-trips as spans on that axis. Also whether any silence was left out.
fn population_axis(
    b: &BuildSummary,
    traces: &[(&str, &Trace)],
) -> (Vec<f64>, Vec<f64>, Vec<Span>, bool) {
    let (mut t_all, mut v_all, mut spans) = (Vec::new(), Vec::new(), Vec::new());
    let mut offset = 0.0;
    let mut gaps_removed = false;
    for (k, (_, trace)) in traces.iter().enumerate() {
        let v = speed_kmh(trace);
        // (first time, last time, where it starts on the shared axis) of each segment.
        let mut segs: Vec<(f64, f64, f64)> = Vec::new();
        for (i, p) in trace.points.iter().enumerate() {
            let new_seg = i == 0 || trace.points[i - 1].segment != p.segment;
            if new_seg {
                if i > 0 {
                    t_all.push(f64::NAN);
                    v_all.push(f64::NAN);
                    gaps_removed = true;
                }
                segs.push((p.time_s, p.time_s, offset));
            }
            if let Some(last) = segs.last_mut() {
                last.1 = p.time_s;
                let x = last.2 + (p.time_s - last.0);
                t_all.push(x);
                v_all.push(v[i]);
                offset = x + 1.0;
            }
        }
        let map = |x: f64| -> f64 {
            segs.iter()
                .rev()
                .find(|s| x >= s.0 - 1e-9)
                .or(segs.first())
                .map_or(x, |s| s.2 + (x - s.0))
        };
        for m in b.microtrips.iter().filter(|m| m.trace == k) {
            spans.push(Span {
                start_s: map(m.start_s),
                end_s: map(m.end_s),
                group: m.group,
                chosen: m.chosen,
            });
        }
        // A NaN breaks the line between traces.
        t_all.push(f64::NAN);
        v_all.push(f64::NAN);
    }
    (t_all, v_all, spans, gaps_removed)
}

pub(super) fn population(
    b: &BuildSummary,
    traces: &[(&str, &Trace)],
    charts: &mut Charts,
) -> Section {
    let mut blocks = vec![Block::Paragraph(
        "The population is cut into micro-trips at its stops (each micro-trip is a leading idle \
         plus the motion up to the next stop) and grouped by average speed. The shaded bands \
         below are the micro-trips, coloured by group; those under a black bar make up the \
         chosen cycle."
            .into(),
    )];
    let (t_all, v_all, spans, gaps_removed) = population_axis(b, traces);
    let x_label = if traces.len() > 1 || gaps_removed {
        "time in the population, traces end to end, silent gaps left out (s)"
    } else {
        "time (s)"
    };
    let labels: Vec<String> = b
        .groups
        .iter()
        .map(|g| format!("{}–{} km/h", f(g.lo_kmh, 0), f(g.hi_kmh, 0)))
        .collect();
    let label_refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    if !t_all.is_empty() {
        blocks.push(charts.add_or_note(
            "population",
            "The population's speed with its micro-trips shaded by speed group; black bars mark the micro-trips of the chosen cycle",
            speed_trace(&SpeedTrace {
                spans: &spans,
                group_labels: &label_refs,
                size: (960, 420),
                x_label,
                ..SpeedTrace::new("Population and its micro-trips", &t_all, &v_all)
            }),
        ));
    }
    blocks.push(Block::Table(Table {
        caption: "Speed groups".into(),
        columns: vec![
            Column::text("group"),
            Column::num("average speed (km/h)"),
            Column::num("micro-trips"),
            Column::num("share of time (%)"),
            Column::num("in the chosen cycle"),
        ],
        rows: b
            .groups
            .iter()
            .map(|g| {
                let chosen = b
                    .microtrips
                    .iter()
                    .filter(|m| m.group == g.group && m.chosen)
                    .count();
                vec![
                    Cell::new((g.group + 1).to_string()),
                    Cell::new(format!("{} – {}", f(g.lo_kmh, 1), f(g.hi_kmh, 1))),
                    Cell::new(g.microtrips.to_string()),
                    Cell::new(f(g.time_pct, 1)),
                    Cell::new(chosen.to_string()),
                ]
            })
            .collect(),
    }));
    Section {
        id: "population".into(),
        heading: "Population and micro-trips".into(),
        blocks,
    }
}

pub(super) fn cycle(r: &RunResults, charts: &mut Charts) -> Section {
    let t = r.cycle.time_s();
    let v = speed_kmh(&r.cycle);
    let (d, dur) = distance_duration(&t, &v);
    let mut blocks = vec![
        Block::Paragraph(format!(
            "The built cycle runs {} km in {} s ({} min).",
            f(d / 1000.0, 3),
            f(dur, 1),
            f(dur / 60.0, 1)
        )),
        charts.add_or_note(
            "cycle",
            "Speed of the built cycle (the study's Figure 44)",
            speed_trace(&SpeedTrace::new("The built drive cycle", &t, &v)),
        ),
    ];
    blocks.extend(stats_blocks(&r.stats, charts));
    let b = &r.build;
    if !b.top.is_empty() {
        blocks.push(Block::Table(Table {
            caption: format!(
                "Best of {} candidates (seed {}); rank 1 is the built cycle",
                b.candidates, b.seed
            ),
            columns: vec![
                Column::num("rank"),
                Column::num("weighted deviation (%)"),
                Column::num("duration (s)"),
                Column::text("micro-trips (trace:index)"),
            ],
            rows: b
                .top
                .iter()
                .map(|c| {
                    vec![
                        Cell::new(c.rank.to_string()),
                        Cell::new(f(c.score, 3)),
                        Cell::new(f(c.duration_s, 1)),
                        Cell::new(c.microtrips.join(" ")),
                    ]
                })
                .collect(),
        }));
    }
    Section {
        id: "cycle".into(),
        heading: "The built cycle".into(),
        blocks,
    }
}

/// The statistics table and the bars of every weighted target relative to the population.
fn stats_blocks(s: &StatsSummary, charts: &mut Charts) -> Vec<Block> {
    let mut t = Table {
        caption: format!(
            "Population against the built cycle; weighted deviation {} %",
            f(s.score, 2)
        ),
        columns: vec![
            Column::text("statistic"),
            Column::num("population"),
            Column::num("built cycle"),
            Column::num("deviation (%)"),
            Column::num("weight"),
            Column::num("weighted (%)"),
        ],
        rows: Vec::new(),
    };
    for r in &s.rows {
        let dev = r.deviation_pct;
        let mark = match dev {
            Some(d) if r.weight > 0.0 && d.abs() > 10.0 => Mark::Bad,
            Some(_) if r.weight > 0.0 => Mark::Good,
            _ => Mark::Plain,
        };
        t.rows.push(vec![
            Cell::new(r.label.clone()),
            Cell::new(f(r.population, 3)),
            Cell::new(f(r.cycle, 3)),
            Cell::marked(opt(dev, 2), mark),
            Cell::new(f(r.weight, 2)),
            Cell::new(f(r.weighted_pct, 2)),
        ]);
    }
    let mut blocks = vec![Block::Table(t)];
    let rows: Vec<&StatRow> = s
        .rows
        .iter()
        .filter(|r| r.weight > 0.0 && r.population.abs() > 1e-12 && r.name != "safd")
        .collect();
    if rows.is_empty() {
        return blocks;
    }
    let cats: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
    let pop = vec![100.0; rows.len()];
    let rel: Vec<f64> = rows
        .iter()
        .map(|r| r.cycle / r.population * 100.0)
        .collect();
    let notes_pop: Vec<String> = rows.iter().map(|r| f(r.population, 3)).collect();
    let notes_cyc: Vec<String> = rows
        .iter()
        .map(|r| {
            format!(
                "{} ({} %)",
                f(r.cycle, 3),
                opt(r.deviation_pct.map(|d| d.abs()), 1)
            )
        })
        .collect();
    blocks.push(charts.add_or_note(
        "stats",
        "Each target statistic of the built cycle relative to the population (= 100 %); the numbers are the values and the absolute deviations",
        bar_chart(&BarChart {
            title: "Built cycle against the population",
            value_label: "relative to the population (%)",
            categories: cats,
            series: vec![
                BarSeries {
                    label: "population",
                    values: &pop,
                    notes: notes_pop,
                },
                BarSeries {
                    label: "built cycle",
                    values: &rel,
                    notes: notes_cyc,
                },
            ],
            ref_line: None,
            width_px: 960,
        }),
    ));
    blocks
}

/// Tables 6–10 of the study for the built and the reference cycles.
fn analysis_tables(a: &AnalysisFile) -> Vec<Block> {
    let speeds = Table {
        caption: "Vehicle speed in each gear (the study's Table 6)".into(),
        columns: vec![
            Column::num("gear"),
            Column::num("overall ratio"),
            Column::num("at max motor speed (km/h)"),
            Column::num("at base speed (km/h)"),
        ],
        rows: a
            .gear_speeds
            .iter()
            .map(|g| {
                vec![
                    Cell::new(g.gear.to_string()),
                    Cell::new(f(g.overall_ratio, 4)),
                    Cell::new(f(g.speed_at_max_rpm_kmh, 2)),
                    Cell::new(f(g.speed_at_base_rpm_kmh, 2)),
                ]
            })
            .collect(),
    };
    let energy = Table {
        caption: "Traction demand per cycle (the study's Table 10)".into(),
        columns: vec![
            Column::text("cycle"),
            Column::num("distance (km)"),
            Column::num("peak traction power (kW)"),
            Column::num("traction energy (Wh)"),
            Column::num("energy per km (Wh/km)"),
        ],
        rows: a
            .cycles
            .iter()
            .map(|c| {
                vec![
                    Cell::new(c.cycle.clone()),
                    Cell::new(f(c.distance_km, 3)),
                    Cell::new(f(c.peak_power_kw, 2)),
                    Cell::new(f(c.traction_energy_wh, 0)),
                    Cell::new(f(c.wh_per_km, 1)),
                ]
            })
            .collect(),
    };
    let mut torque = Table {
        caption: format!(
            "Largest motor torque per gear and cycle, N·m (the study's Tables 7–9); motor limits {} N·m, {} kW, {} rpm",
            f(a.motor.peak_torque_nm, 0),
            f(a.motor.peak_power_kw, 0),
            f(a.motor.max_speed_rpm, 0)
        ),
        columns: std::iter::once(Column::num("gear"))
            .chain(a.cycles.iter().map(|c| Column::num(c.cycle.clone())))
            .collect(),
        rows: Vec::new(),
    };
    let n_gears = a.cycles.iter().map(|c| c.gears.len()).max().unwrap_or(0);
    for gi in 0..n_gears {
        let mut row = vec![Cell::new((gi + 1).to_string())];
        for c in &a.cycles {
            row.push(match c.gears.get(gi) {
                Some(g) if g.violations.is_empty() => {
                    Cell::marked(f(g.max_torque_nm, 1), Mark::Good)
                }
                Some(g) => {
                    let limits: Vec<&str> = g.violations.iter().map(|v| v.limit.as_str()).collect();
                    Cell::marked(
                        format!("{} (over: {})", f(g.max_torque_nm, 1), limits.join(", ")),
                        Mark::Bad,
                    )
                }
                None => Cell::new("–"),
            });
        }
        torque.rows.push(row);
    }
    vec![
        Block::Table(speeds),
        Block::Table(torque),
        Block::Table(energy),
        Block::Note(format!("Recommended gear: {}.", a.recommendation.reason)),
    ]
}

/// One panel per gear of `cols` (`(gear, values)`), on shared axes, with the motor's limit.
fn per_gear_chart(
    title: &str,
    y_label: &str,
    time_s: &[f64],
    cols: &[(u8, &[f64])],
    peak_torque_nm: f64,
) -> Result<drivecycle_report::Svg, drivecycle_report::ReportError> {
    let labels: Vec<String> = cols.iter().map(|(k, _)| format!("gear {k}")).collect();
    // One panel per gear on the same axes: five lines on one axis tangle.
    let height = 100 + 190 * u32::try_from(cols.len()).unwrap_or(5);
    let mut chart = LineChart::new(title, "time (s)", y_label)
        .panels()
        .size(960, height)
        .ref_line("motor peak torque", peak_torque_nm);
    for (i, (_, y)) in cols.iter().enumerate() {
        chart = chart.series(Series::new(&labels[i], time_s, y).color(i));
    }
    line_chart(&chart)
}

pub(super) fn analysis(a: &AnalysisFile, gears: &SeriesTable, charts: &mut Charts) -> Section {
    let mut blocks = analysis_tables(a);
    let t = &gears.time_s;
    let torque = gears.numbered::<u8>("torque_nm_gear_");
    blocks.push(charts.add_or_note(
        "torque_gears",
        "Motor torque against time in each gear, forward model (the study's Figure 45): the motor holds its envelope",
        per_gear_chart(
            "Motor torque in each gear on the built cycle",
            "motor torque (N·m)",
            t,
            &torque,
            a.motor.peak_torque_nm,
        ),
    ));
    let demand = gears.numbered::<u8>("demand_torque_nm_gear_");
    if !demand.is_empty() {
        blocks.push(charts.add_or_note(
            "torque_demand_gears",
            "Quasi-static motor torque demand T = F·r/G in each gear (the study's Figures 21–23); where a gear's line passes the motor's peak torque, that gear cannot follow the cycle",
            per_gear_chart(
                "Torque the built cycle asks of the motor in each gear",
                "motor torque demand (N·m)",
                t,
                &demand,
                a.motor.peak_torque_nm,
            ),
        ));
    }
    let st = &a.steady_state;
    let title = format!("Motor torque at constant speed, gear {}", st.gear);
    blocks.push(charts.add_or_note(
        "steady_torque",
        "Motor torque to hold each speed on the level: rolling resistance plus drag, quadratic in speed (the study's Figure 35)",
        line_chart(
            &LineChart::new(&title, "vehicle speed (km/h)", "motor torque (N·m)")
                .series(Series::new("constant speed", &st.speed_kmh, &st.torque_nm))
                .ref_line("motor peak torque", a.motor.peak_torque_nm),
        ),
    ));
    let title = format!("Traction power at constant speed, gear {}", st.gear);
    blocks.push(charts.add_or_note(
        "steady_power",
        "Traction power to hold each speed on the level, cubic in speed at the top (the study's Figure 35)",
        line_chart(
            &LineChart::new(&title, "vehicle speed (km/h)", "traction power (kW)")
                .series(Series::new("constant speed", &st.speed_kmh, &st.power_kw).color(1))
                .ref_line("motor peak power", a.motor.peak_power_kw),
        ),
    ));
    Section {
        id: "analysis".into(),
        heading: "Motor demand per gear".into(),
        blocks,
    }
}

/// The summary as a two-pair-per-row table of its flattened fields, keys sorted.
fn summary_table(s: &drivecycle_sim::Summary) -> Block {
    let mut rows = Vec::new();
    if let Ok(v) = serde_json::to_value(s) {
        flatten("", &v, &mut rows);
    }
    let half = rows.len().div_ceil(2);
    let mut t = Table {
        caption: "Simulation summary (sim_summary.json)".into(),
        columns: vec![
            Column::text("quantity"),
            Column::num("value"),
            Column::text("quantity"),
            Column::num("value"),
        ],
        rows: Vec::new(),
    };
    for (i, (k, v)) in rows.iter().take(half).enumerate() {
        let mut row = vec![Cell::new(k.clone()), Cell::new(v.clone())];
        if let Some((k, v)) = rows.get(i + half) {
            row.push(Cell::new(k.clone()));
            row.push(Cell::new(v.clone()));
        }
        t.rows.push(row);
    }
    Block::Table(t)
}

pub(super) fn simulation(r: &RunResults, charts: &mut Charts) -> Section {
    let s = &r.summary;
    let m = &r.analysis.motor;
    let mut blocks = vec![
        Block::Paragraph(format!(
            "The default vehicle driven through the built cycle ({}) in gear {} with {} % \
             regeneration: {} km, {} Wh/km, state of charge {} % → {} %.",
            s.cycle,
            s.gear,
            f(s.regen_share * 100.0, 0),
            f(s.distance_km, 3),
            f(s.wh_per_km, 1),
            f(s.soc_start_pct, 1),
            f(s.soc_final_pct, 2)
        )),
        summary_table(s),
    ];
    let col =
        |pick: fn(&drivecycle_sim::Step) -> f64| -> Vec<f64> { r.steps.iter().map(pick).collect() };
    let t = col(|s| s.time_s);
    let pm = col(|s| s.motor_power_kw);
    let loss = col(|s| s.motor_loss_kw);
    let pb = col(|s| s.battery_power_kw);
    let i = col(|s| s.current_a);
    let tq = col(|s| s.torque_nm);
    let v = col(|s| s.speed_kmh);
    let target = col(|s| s.target_speed_kmh);
    // The simulated speed first, the cycle dashed on top of it: where the driver keeps up the
    // two coincide, and a solid line under a dashed one shows both.
    blocks.push(
        charts.add_or_note(
            "speed_follow",
            "Cycle speed (dashed, on top) and the speed the simulated driver achieved",
            line_chart(
                &LineChart::new("Speed: cycle and simulated", "time (s)", "speed (km/h)")
                    .series(Series::new("simulated vehicle", &t, &v).color(0))
                    .series(
                        Series::new("cycle", &t, &target)
                            .style(Style::Dashed)
                            .color(1),
                    ),
            ),
        ),
    );
    blocks.push(
        charts.add_or_note(
            "torque",
            "Motor torque on the built cycle; negative is regeneration (the study's Figure 45)",
            line_chart(
                &LineChart::new("Motor torque", "time (s)", "motor torque (N·m)")
                    .series(Series::new("motor torque", &t, &tq).style(Style::Area))
                    .ref_line("motor peak torque", m.peak_torque_nm),
            ),
        ),
    );
    blocks.push(charts.add_or_note(
        "motor_power",
        "Motor shaft power, battery power and motor loss (the study's Figures 24–26, 40–42 and 46)",
        line_chart(
            &LineChart::new("Motor power and loss", "time (s)", "power (kW)")
                .series(Series::new("battery power", &t, &pb).color(4))
                .series(
                    Series::new("motor shaft power", &t, &pm)
                        .style(Style::Area)
                        .color(0),
                )
                .series(Series::new("motor loss", &t, &loss).color(2))
                .ref_line("motor peak power", m.peak_power_kw),
        ),
    ));
    blocks.push(
        charts.add_or_note(
            "current",
            "Battery current; negative is charging by regeneration (the study's Figure 47)",
            line_chart(
                &LineChart::new("Battery current", "time (s)", "current (A)").series(
                    Series::new("battery current", &t, &i)
                        .style(Style::Area)
                        .color(6),
                ),
            ),
        ),
    );
    for (stem, power) in [("torque_speed", false), ("power_speed", true)] {
        blocks.push(operating_points(
            r,
            stem,
            power,
            &v,
            if power { &pm } else { &tq },
            charts,
        ));
    }
    Section {
        id: "simulation".into(),
        heading: "Forward simulation".into(),
        blocks,
    }
}

/// Torque (or power) against vehicle speed, one dot per step, inside the motor's envelope in the
/// gear run, with the motor's efficiency contours (the study's Figure 34).
fn operating_points(
    r: &RunResults,
    stem: &str,
    power: bool,
    speed_kmh: &[f64],
    y: &[f64],
    charts: &mut Charts,
) -> Block {
    let gear = r.summary.gear;
    let (what, y_label) = if power {
        ("Motor power", "motor shaft power (kW)")
    } else {
        ("Motor torque", "motor torque (N·m)")
    };
    let title = format!("{what} against vehicle speed, gear {gear}");
    let env = motor::envelope(&r.vehicle, gear);
    let env_label = format!("motor envelope, gear {gear}");
    let grid = motor::efficiency_grid(&r.vehicle, gear, power);
    let levels = grid
        .as_ref()
        .map(|g| motor::levels(&g.2))
        .unwrap_or_default();
    // Each efficiency level's label and contour (x, y with NaN breaks).
    type Contour = (String, (Vec<f64>, Vec<f64>));
    let lines: Vec<Contour> = match &grid {
        Some((gx, gy, z)) => levels
            .iter()
            .map(|l| {
                (
                    format!("efficiency {} %", f(l * 100.0, 0)),
                    contour(gx, gy, z, *l),
                )
            })
            .collect(),
        None => Vec::new(),
    };
    let mut chart = LineChart::new(&title, "vehicle speed (km/h)", y_label).series(
        Series::new("steps", speed_kmh, y)
            .style(Style::Points)
            .color(if power { 1 } else { 0 }),
    );
    for (i, (label, (x, yy))) in lines.iter().enumerate() {
        chart = chart.series(Series::new(label, x, yy).style(Style::Dashed).color(6 + i));
    }
    if let Some(e) = &env {
        let ey = if power { &e.power_kw } else { &e.torque_nm };
        chart = chart.series(Series::new(&env_label, &e.speed_kmh, ey).color(2));
    }
    let model = if r.vehicle.motor.efficiency_map.is_some() {
        "its efficiency map"
    } else {
        "its loss model"
    };
    charts.add_or_note(
        stem,
        &format!(
            "{what} against vehicle speed, one dot per step, inside the motor's envelope in gear              {gear} (peak torque to base speed, constant power above, up to the top speed), with              the motor's efficiency from {model} as contours (the study's Figure 34)"
        ),
        line_chart(&chart),
    )
}

fn regen_table(runs: &[RegenRun]) -> Block {
    regen_summaries_table(
        "The built cycle at the regeneration shares of the study's section 4.4".into(),
        runs.iter().map(|r| (r.regen_share, &r.summary)),
    )
}

/// One row per regeneration share: energy, regenerated energy, Wh/km, final SoC, range and
/// peak currents of each run.
pub(super) fn regen_summaries_table<'a>(
    caption: String,
    runs: impl Iterator<Item = (f64, &'a drivecycle_sim::Summary)>,
) -> Block {
    Block::Table(Table {
        caption,
        columns: vec![
            Column::num("regen share (%)"),
            Column::num("battery energy (kWh)"),
            Column::num("regenerated (kWh)"),
            Column::num("energy per km (Wh/km)"),
            Column::num("final SoC (%)"),
            Column::num("range, SoC (km)"),
            Column::num("max discharge current (A)"),
            Column::num("max regen current (A)"),
        ],
        rows: runs
            .map(|(share, s)| {
                vec![
                    Cell::new(f(share * 100.0, 0)),
                    Cell::new(f(s.energy.battery_net_kwh, 3)),
                    Cell::new(f(s.energy.regen_kwh, 3)),
                    Cell::new(f(s.wh_per_km, 1)),
                    Cell::new(f(s.soc_final_pct, 2)),
                    Cell::new(opt(s.range_soc_km, 1)),
                    Cell::new(f(s.max_discharge_current_a, 1)),
                    Cell::new(f(s.max_regen_current_a, 1)),
                ]
            })
            .collect(),
    })
}

pub(super) fn regeneration(runs: &[RegenRun], c: &SeriesTable, charts: &mut Charts) -> Section {
    let mut blocks = vec![regen_table(runs)];
    let time = &c.time_s;
    let shares = c.numbered::<u32>("soc_pct_regen_");
    let labels: Vec<String> = shares.iter().map(|(k, _)| format!("regen {k} %")).collect();
    let mut soc = LineChart::new(
        "State of charge at each regeneration share",
        "time (s)",
        "state of charge (%)",
    )
    .free_y();
    for (i, (_, y)) in shares.iter().enumerate() {
        soc = soc.series(Series::new(&labels[i], time, y));
    }
    blocks.push(charts.add_or_note(
        "soc_regen",
        "State of charge over the built cycle at regeneration shares 0, 30, 50 and 80 % (the study's Figures 36–38 and 49)",
        line_chart(&soc),
    ));
    let mut energy = LineChart::new(
        "Battery energy used, with and without regeneration",
        "time (s)",
        "net battery energy (kWh)",
    );
    for (i, (k, _)) in shares.iter().enumerate() {
        if let Some(y) = c.get(&format!("energy_net_kwh_regen_{k}")) {
            let s = Series::new(&labels[i], time, y);
            energy = energy.series(if *k == 0 { s.style(Style::Dashed) } else { s });
        }
    }
    // What regeneration saves, read from the table's own numbers: battery energy at 0 % less
    // battery energy at each share (both out − in at the terminals).
    let net = |share: f64| {
        runs.iter()
            .find(|r| (r.regen_share - share).abs() < 1e-9)
            .map(|r| r.summary.energy.battery_net_kwh)
    };
    let saves: Vec<String> = runs
        .iter()
        .filter(|r| r.regen_share > 0.0)
        .filter_map(|r| {
            let base = net(0.0)?;
            Some(format!(
                "{} kWh at {} %",
                f(base - r.summary.energy.battery_net_kwh, 3),
                f(r.regen_share * 100.0, 0)
            ))
        })
        .collect();
    let caption = if saves.is_empty() {
        "Cumulative net battery energy, out − in at the terminals (the study's Figures 43 and 48)"
            .to_string()
    } else {
        format!(
            "Cumulative net battery energy, out − in at the terminals; the gap to the dashed 0 % \
             line at the end is what regeneration saves: {} (the table's battery energy at 0 % \
             less that at each share; the study's Figures 43 and 48)",
            saves.join(", ")
        )
    };
    blocks.push(charts.add_or_note("energy_regen", &caption, line_chart(&energy)));
    let cats: Vec<String> = runs
        .iter()
        .map(|r| format!("regen {} %", f(r.regen_share * 100.0, 0)))
        .collect();
    let dis: Vec<f64> = runs
        .iter()
        .map(|r| r.summary.max_discharge_current_a)
        .collect();
    let reg: Vec<f64> = runs.iter().map(|r| r.summary.max_regen_current_a).collect();
    blocks.push(charts.add_or_note(
        "current_regen",
        "Largest discharge and regeneration current at each regeneration share (the study's Figure 39)",
        bar_chart(&BarChart {
            title: "Largest battery current by regeneration share",
            value_label: "current (A)",
            categories: cats.iter().map(String::as_str).collect(),
            series: vec![
                BarSeries {
                    label: "discharge",
                    values: &dis,
                    notes: dis.iter().map(|x| format!("{} A", f(*x, 1))).collect(),
                },
                BarSeries {
                    label: "regeneration",
                    values: &reg,
                    notes: reg.iter().map(|x| format!("{} A", f(*x, 1))).collect(),
                },
            ],
            ref_line: None,
            width_px: 960,
        }),
    ));
    Section {
        id: "regeneration".into(),
        heading: "Regenerative braking".into(),
        blocks,
    }
}

pub(super) fn sweeps(sw: &SweepFile, motor: &MotorLimits, charts: &mut Charts) -> Section {
    let mut blocks = vec![Block::Paragraph(
        "Quasi-static maximum torque and peak power, and the forward model's energy per km, as one \
         vehicle parameter varies (the study's section 4.3)."
            .into(),
    )];
    type Pick = fn(&SweepRow) -> f64;
    for set in &sw.sweeps {
        // Cycles in order of first appearance.
        let mut cycles: Vec<&str> = Vec::new();
        for r in &set.rows {
            if !cycles.contains(&r.cycle.as_str()) {
                cycles.push(&r.cycle);
            }
        }
        let figs: [(&str, &str, &str, Pick, Option<f64>); 3] = [
            (
                "torque",
                "maximum motor torque (N·m)",
                "Maximum torque",
                |r| r.qs_max_torque_nm,
                Some(motor.peak_torque_nm),
            ),
            (
                "power",
                "peak traction power (kW)",
                "Peak power",
                |r| r.qs_peak_power_kw,
                Some(motor.peak_power_kw),
            ),
            (
                "whkm",
                "energy per km (Wh/km)",
                "Energy per km",
                |r| r.wh_per_km,
                None,
            ),
        ];
        for (stem, y_label, what, pick, limit) in figs {
            let data: Vec<(Vec<f64>, Vec<f64>)> = cycles
                .iter()
                .map(|c| {
                    set.rows
                        .iter()
                        .filter(|r| r.cycle == *c)
                        .map(|r| (r.value, pick(r)))
                        .unzip()
                })
                .collect();
            let quantity = set.label.split(" (").next().unwrap_or(&set.label);
            let title = format!("{what} against {quantity}");
            // A dimensionless parameter still says so on its axis.
            let x_label = if set.label.contains('(') {
                set.label.clone()
            } else {
                format!("{} (–)", set.label)
            };
            let mut chart = LineChart::new(&title, &x_label, y_label);
            for (c, (x, y)) in cycles.iter().zip(&data) {
                chart = chart.series(Series::new(c, x, y).style(Style::LineMarkers));
            }
            if let Some(l) = limit {
                chart = chart.ref_line("motor limit", l);
            }
            let fig = match (set.param.as_str(), stem) {
                ("mass_kg", "torque") => "Figure 28",
                ("rolling_coeff", "torque") => "Figure 29",
                ("mass_kg", "whkm") => "Figure 30",
                ("rolling_coeff", "whkm") => "Figure 31",
                ("mass_kg", "power") => "Figure 32",
                ("rolling_coeff", "power") => "Figure 33",
                _ => "section 4.3",
            };
            blocks.push(charts.add_or_note(
                &format!("sweep_{}_{stem}", set.param),
                &format!("{title} (the study's {fig})"),
                line_chart(&chart),
            ));
        }
    }
    Section {
        id: "sweeps".into(),
        heading: "Sensitivity".into(),
        blocks,
    }
}
