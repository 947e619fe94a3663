//! The speed–acceleration frequency distributions (SAFD) of the population and the built cycle
//! as heat maps side by side with their difference, and the study's Kathmandu cycle assessed
//! against the same population. Every value is from `stats.json` but the Kathmandu cycle's,
//! which is the bundled cycle's statistics computed here on the run's bins.

use drivecycle_cycle::{assess, stats, Cycle, Param, StatsOptions, Weights};
use drivecycle_report::html::{Block, Cell, Column, Section, Table};
use drivecycle_report::{heat_map, HeatMap, HeatPanel, HeatScale};

use super::{f, Charts};
use crate::results::RunResults;
use crate::stages::stat_label;

/// The study's own cycle, set beside the built one in this section.
const STUDY_CYCLE: &str = "kathmandu";

pub(super) fn section(r: &RunResults, charts: &mut Charts) -> Section {
    let (pop, cyc) = (&r.stats.population.safd, &r.stats.cycle.safd);
    let mut blocks = Vec::new();
    let b = pop.bins;
    blocks.push(Block::Paragraph(format!(
        "The speed–acceleration frequency distribution (SAFD) is the share of the driving time \
         spent in each speed × acceleration bin: {} km/h by {} m/s² (the last speed bin holds \
         everything from {} km/h, the outer acceleration bins everything beyond ±{} m/s²). Left \
         the population's, in the middle the built cycle's, on the right the cycle's minus the \
         population's in percentage points of time: red where the cycle spends more of its time \
         than the population, blue where less. Their SAFD difference, Σ(cycle − population)² / \
         Σ population², is {} %. Only the bins any of them uses are drawn.",
        f(b.speed_step_kmh, 0),
        f(b.accel_step_mps2, 2),
        f(b.speed_max_kmh - b.speed_step_kmh, 0),
        f(b.accel_max_mps2, 2),
        f(cyc.difference_pct(pop).unwrap_or(f64::NAN), 2)
    )));
    if pop.bins == cyc.bins && pop.time_pct.len() == cyc.time_pct.len() {
        let diff: Vec<f64> = cyc
            .time_pct
            .iter()
            .zip(&pop.time_pct)
            .map(|(c, p)| c - p)
            .collect();
        // Bin edges: speed from each bin's lower edge; acceleration around each centre.
        let mut x_edges = pop.speed_lo_kmh.clone();
        x_edges.push(
            pop.speed_lo_kmh
                .last()
                .map_or(0.0, |v| v + b.speed_step_kmh),
        );
        let half = b.accel_step_mps2 / 2.0;
        let mut y_edges: Vec<f64> = pop.accel_centre_mps2.iter().map(|a| a - half).collect();
        y_edges.push(pop.accel_centre_mps2.last().map_or(0.0, |a| a + half));
        blocks.push(charts.add_or_note(
            "safd",
            "Speed–acceleration frequency distributions of the population and the built cycle, \
             and their difference (cycle − population)",
            heat_map(&HeatMap {
                title: "Speed–acceleration frequency distribution",
                x_label: "speed (km/h)",
                y_label: "acceleration (m/s²)",
                value_label: "share of time (%)",
                x_edges: &x_edges,
                y_edges: &y_edges,
                panels: vec![
                    HeatPanel {
                        label: "population",
                        values: &pop.time_pct,
                        scale: HeatScale::Sequential,
                    },
                    HeatPanel {
                        label: "built cycle",
                        values: &cyc.time_pct,
                        scale: HeatScale::Sequential,
                    },
                    HeatPanel {
                        label: "cycle − population",
                        values: &diff,
                        scale: HeatScale::Diverging,
                    },
                ],
                crop: true,
                size: (1440, 460),
            }),
        ));
    } else {
        blocks.push(Block::Note(
            "The population's and the cycle's SAFDs are on different bins; not drawn.".into(),
        ));
    }
    blocks.extend(study_cycle(r));
    Section {
        id: "safd".into(),
        heading: "Speed–acceleration distribution, and the study's cycle".into(),
        blocks,
    }
}

/// The study's Kathmandu cycle assessed against the run's population with the run's weights,
/// beside the built cycle.
fn study_cycle(r: &RunResults) -> Vec<Block> {
    let opts = StatsOptions {
        safd: r.stats.population.safd.bins,
        ..StatsOptions::default()
    };
    let study = match Cycle::load(STUDY_CYCLE).and_then(|c| stats(&c, &opts)) {
        Ok(s) => s,
        Err(e) => {
            return vec![Block::Note(format!(
                "The study's {STUDY_CYCLE} cycle: not assessed ({e})"
            ))]
        }
    };
    let mut weights = Weights::none();
    for row in &r.stats.rows {
        if let Some(p) = Param::from_name(&row.name) {
            // The run's own weights, read back from stats.json, are valid.
            let _ = weights.set(p, row.weight);
        }
    }
    let a = assess(&study, &r.stats.population, &weights);
    let pct = |v: Option<f64>| v.map_or_else(|| "–".to_string(), |x| f(x, 1));
    let rows: Vec<Vec<Cell>> = r
        .stats
        .rows
        .iter()
        .filter_map(|row| {
            let p = Param::from_name(&row.name)?;
            let k = a.rows.iter().find(|x| x.param == p)?;
            let (_, factor) = stat_label(p);
            let study_value = if p == Param::Safd {
                k.candidate
            } else {
                study.value(p) * factor
            };
            Some(vec![
                Cell::new(row.label.clone()),
                Cell::new(if p == Param::Safd {
                    "–".into()
                } else {
                    f(row.population, 2)
                }),
                Cell::new(f(row.cycle, 2)),
                Cell::new(pct(row.deviation_pct)),
                Cell::new(f(study_value, 2)),
                Cell::new(pct(k.deviation_pct.is_finite().then_some(k.deviation_pct))),
            ])
        })
        .collect();
    vec![
        Block::Paragraph(format!(
            "The study's Kathmandu drive cycle (its Appendix B, bundled as `{STUDY_CYCLE}`) \
             measured against this run's population with the same statistics and weights: its \
             weighted deviation is {} %, the built cycle's {} %. A built cycle far closer to \
             the population than the study's says the population drives differently from the \
             drives the study recorded.",
            f(a.score, 2),
            f(r.stats.score, 2)
        )),
        Block::Table(Table {
            caption: "Population, built cycle and the study's Kathmandu cycle".into(),
            columns: vec![
                Column::text("statistic"),
                Column::num("population"),
                Column::num("built cycle"),
                Column::num("deviation (%)"),
                Column::num("Kathmandu cycle"),
                Column::num("deviation (%)"),
            ],
            rows,
        }),
    ]
}
