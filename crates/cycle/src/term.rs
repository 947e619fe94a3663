//! A per-distance statistic this crate cannot compute itself, given by the caller: the vehicle's
//! energy per km from the forward model of `crates/sim`, which this crate must not depend on
//! (`docs/architecture.md`). The search cannot add it up from micro-trip sums, so it is
//! evaluated on the joined candidates the build re-ranks ([`crate::BuildOptions::rerank`]) and
//! its weighted deviation added to their scores.

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::assess::deviation_pct;
use crate::{Cycle, CycleError};

/// What a cycle gives of a per-distance quantity.
pub trait PerKm: Send + Sync {
    /// The amount over `cycle` (Wh for energy) and the distance it was gathered over, km.
    /// `Err` says why the cycle cannot be evaluated.
    fn over(&self, cycle: &Cycle) -> Result<(f64, f64), String>;
}

/// A caller's term: its name, unit, weight and evaluator.
#[derive(Clone)]
pub struct ExternalTerm {
    /// Name in tables and JSON (`ev_wh_per_km`).
    pub name: String,
    /// Unit of the value (`Wh/km`).
    pub unit: String,
    /// Weight of its |deviation| in the score; 0 reports the value without scoring it.
    pub weight: f64,
    /// The evaluator.
    pub eval: Arc<dyn PerKm>,
}

impl fmt::Debug for ExternalTerm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ExternalTerm")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .field("weight", &self.weight)
            .finish_non_exhaustive()
    }
}

impl ExternalTerm {
    /// The value over one cycle: amount / distance.
    pub fn value(&self, cycle: &Cycle) -> Result<f64, CycleError> {
        let (amount, km) = self.over(cycle)?;
        per_km(amount, km, &cycle.name, &self.name)
    }

    /// The value over a population, distance-weighted: Σ amount / Σ distance over its traces.
    pub fn population_value(&self, population: &[Cycle]) -> Result<f64, CycleError> {
        let (mut amount, mut km) = (0.0, 0.0);
        for c in population {
            let (a, d) = self.over(c)?;
            amount += a;
            km += d;
        }
        per_km(amount, km, "the population", &self.name)
    }

    fn over(&self, cycle: &Cycle) -> Result<(f64, f64), CycleError> {
        let (a, d) = self
            .eval
            .over(cycle)
            .map_err(|message| CycleError::Degenerate {
                origin: cycle.name.clone(),
                message: format!("{}: {message}", self.name),
            })?;
        if !(a.is_finite() && d.is_finite() && d >= 0.0) {
            return Err(CycleError::Degenerate {
                origin: cycle.name.clone(),
                message: format!("{}: the evaluator gave {a} over {d} km", self.name),
            });
        }
        Ok((a, d))
    }

    /// The row of a cycle whose value is `candidate` against the population's `population`.
    pub fn row(&self, population: f64, candidate: f64, evaluated: usize) -> TermRow {
        let dev = deviation_pct(candidate, population);
        TermRow {
            name: self.name.clone(),
            unit: self.unit.clone(),
            population,
            candidate,
            deviation_pct: dev,
            weight: self.weight,
            weighted_pct: self.weight * dev.abs(),
            candidates_evaluated: evaluated,
        }
    }
}

fn per_km(amount: f64, km: f64, what: &str, name: &str) -> Result<f64, CycleError> {
    if km > 0.0 {
        Ok(amount / km)
    } else {
        Err(CycleError::Degenerate {
            origin: what.to_string(),
            message: format!("{name}: no distance driven, so no value per km"),
        })
    }
}

/// A caller's term on the chosen cycle against the population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermRow {
    /// The term's name.
    pub name: String,
    /// Unit of the two values.
    pub unit: String,
    /// The population's value (distance-weighted over its traces).
    pub population: f64,
    /// The chosen cycle's value.
    pub candidate: f64,
    /// `(candidate − population)/|population| × 100`, %.
    pub deviation_pct: f64,
    /// Weight.
    pub weight: f64,
    /// `weight × |deviation|`, %: added to the statistics' score to rank.
    pub weighted_pct: f64,
    /// Joined candidates it was evaluated on.
    pub candidates_evaluated: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Energy ∝ distance² (a stand-in evaluator): a trace of d km gives d² "Wh".
    struct Square;
    impl PerKm for Square {
        fn over(&self, c: &Cycle) -> Result<(f64, f64), String> {
            let km = c.distance_m() / 1000.0;
            Ok((km * km, km))
        }
    }

    fn flat(name: &str, v_mps: f64, s: usize) -> Cycle {
        let t: Vec<f64> = (0..=s).map(|k| k as f64).collect();
        let v = vec![v_mps; s + 1];
        Cycle::new(name, t, v).unwrap()
    }

    #[test]
    fn population_value_is_distance_weighted() {
        let term = ExternalTerm {
            name: "sq".into(),
            unit: "x/km".into(),
            weight: 2.0,
            eval: Arc::new(Square),
        };
        // 1 km and 3 km: Σ amount 1 + 9 = 10 over 4 km = 2.5 per km (the mean of the per-trace
        // values 1 and 3 would be 2).
        let pop = [flat("a", 10.0, 100), flat("b", 10.0, 300)];
        let p = term.population_value(&pop).unwrap();
        assert!((p - 2.5).abs() < 1e-12, "{p}");
        let c = term.value(&pop[0]).unwrap();
        assert!((c - 1.0).abs() < 1e-12);
        // (1 − 2.5)/2.5 = −60 %, × 2.
        let r = term.row(p, c, 7);
        assert!((r.deviation_pct + 60.0).abs() < 1e-9);
        assert!((r.weighted_pct - 120.0).abs() < 1e-9);
    }

    #[test]
    fn no_distance_is_an_error_naming_the_cycle() {
        let term = ExternalTerm {
            name: "sq".into(),
            unit: "x/km".into(),
            weight: 1.0,
            eval: Arc::new(Square),
        };
        let e = term
            .value(&flat("parked", 0.0, 10))
            .unwrap_err()
            .to_string();
        assert!(e.contains("parked") && e.contains("no distance"), "{e}");
    }
}
