//! The report's validation section: the vehicle's energy per km on the cycle against the
//! population's, the search's convergence, the hold-out and the spread over seeds
//! (`build.json`'s `energy`, `convergence` and `validation`).

use drivecycle_report::html::{Block, Cell, Column, Section, Table};
use drivecycle_report::{line_chart, LineChart, Series};

use super::{f, Charts};
use crate::results::BuildSummary;

pub(super) fn section(b: &BuildSummary, charts: &mut Charts) -> Section {
    let mut blocks = Vec::new();
    if let Some(e) = &b.energy {
        blocks.push(Block::Table(Table {
            caption: format!(
                "The vehicle's net battery energy per km (forward model) on the cycle and over \
                 the population (every trace, distance-weighted); weight {} in the score, \
                 evaluated on {} joined candidates",
                e.weight, e.candidates_evaluated
            ),
            columns: vec![
                Column::text("term"),
                Column::num(format!("population ({})", e.unit)),
                Column::num(format!("cycle ({})", e.unit)),
                Column::num("deviation (%)"),
            ],
            rows: vec![vec![
                Cell::new(e.name.clone()),
                Cell::new(f(e.population, 2)),
                Cell::new(f(e.candidate, 2)),
                Cell::new(format!("{:+.2}", e.deviation_pct)),
            ]],
        }));
    }
    let v = b.validation.clone().unwrap_or_default();
    if let Some(h) = &v.holdout {
        let dev = |r: &Option<drivecycle_cycle::TermRow>| {
            r.as_ref()
                .map_or_else(|| "–".to_string(), |x| format!("{:+.2}", x.deviation_pct))
        };
        blocks.push(Block::Table(Table {
            caption: format!(
                "Hold-out: a cycle built on {} traces, {:.0} % of {} held out (split seed {}), \
                 scored against each part",
                h.build_traces.len(),
                h.holdout_pct,
                h.build_traces.len() + h.held_out_traces.len(),
                h.split_seed
            ),
            columns: vec![
                Column::text("assessed against"),
                Column::num("traces"),
                Column::num("score (%)"),
                Column::num("energy deviation (%)"),
            ],
            rows: vec![
                vec![
                    Cell::new("the traces built on"),
                    Cell::new(h.build_traces.len().to_string()),
                    Cell::new(f(h.build_score, 2)),
                    Cell::new(dev(&h.build_external)),
                ],
                vec![
                    Cell::new("the held-out traces"),
                    Cell::new(h.held_out_traces.len().to_string()),
                    Cell::new(f(h.holdout_score, 2)),
                    Cell::new(dev(&h.holdout_external)),
                ],
            ],
        }));
    }
    if let Some(s) = &v.seeds {
        blocks.push(Block::Table(Table {
            caption: format!(
                "The chosen cycle's score over {} seeds ({}–{}); the cycle shown is seed {}'s",
                s.seeds.len(),
                s.seeds.first().copied().unwrap_or(0),
                s.seeds.last().copied().unwrap_or(0),
                s.chosen_seed
            ),
            columns: ["median", "min", "max", "q1", "q3", "IQR"]
                .into_iter()
                .map(|c| Column::num(format!("{c} (%)")))
                .collect(),
            rows: vec![[s.median, s.min, s.max, s.q1, s.q3, s.iqr]
                .into_iter()
                .map(|x| Cell::new(f(x, 2)))
                .collect()],
        }));
    }
    let pts: Vec<(f64, f64)> = b
        .convergence
        .iter()
        .filter_map(|c| Some(((c.candidates as f64).log10(), c.best_search_score?)))
        .collect();
    if pts.len() >= 2 {
        let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
        blocks.push(
            charts.add_or_note(
                "convergence",
                "Best search score against the candidates generated (1, 2, 5, 10, 20, 50, … on a \
             log scale): where the curve flattens, more candidates gain little",
                line_chart(
                    &LineChart::new(
                        "Convergence of the candidate search",
                        "candidates generated, log₁₀ (3 = 1000, 4 = 10 000)",
                        "best search score (%)",
                    )
                    .series(Series::new("best so far", &x, &y)),
                ),
            ),
        );
    }
    if v.holdout.is_none() && v.seeds.is_none() {
        blocks.push(Block::Paragraph(
            "No hold-out or multi-seed validation was asked for (drivecycle run --holdout-pct 30 \
             --seeds 5)."
                .into(),
        ));
    }
    Section {
        id: "validation".into(),
        heading: "Energy and validation".into(),
        blocks,
    }
}
