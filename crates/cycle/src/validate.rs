//! Validation of a built cycle: a hold-out (build on part of the population, assess the cycle
//! on the rest) and the spread of the score over several search seeds.
//!
//! Seeds differ by several points of score at 10⁴ candidates; one seed's score says little
//! about how good the method is on a population. The chosen cycle stays `--seed`'s: the other
//! seeds only measure the spread (taking the best of N seeds is a search N times as long, which
//! `candidates` already offers, and would make the spread look better than one run is).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::assess::assess;
use crate::build::{build, BuildOptions, BuildResult};
use crate::stats::population_stats;
use crate::term::TermRow;
use crate::{Cycle, CycleError};

/// What to validate. With the `clap` feature, `build`'s `--holdout-pct` and `--seeds`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ValidationOptions {
    /// Also build on the rest after holding out this share of the traces (seeded by --seed)
    /// and assess that cycle on the held-out ones, %.
    // `None`: no hold-out.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PCT"))]
    pub holdout_pct: Option<f64>,
    /// Search with this many seeds (--seed, --seed + 1, …) and report the spread of the score;
    /// the cycle written stays --seed's.
    // Below 2: no spread.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = ValidationOptions::default().seeds))]
    pub seeds: usize,
}

impl Default for ValidationOptions {
    /// No hold-out, and the build's own seed only.
    fn default() -> Self {
        ValidationOptions {
            holdout_pct: None,
            seeds: 1,
        }
    }
}

/// The validation of a build.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Validation {
    /// The hold-out, when asked for.
    #[serde(default)]
    pub holdout: Option<Holdout>,
    /// The spread over seeds, when asked for.
    #[serde(default)]
    pub seeds: Option<SeedSpread>,
}

/// A cycle built on part of the population and assessed on the rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Holdout {
    /// Share of the traces held out, % (asked for; the count is rounded, at least one each
    /// side).
    pub holdout_pct: f64,
    /// Seed of the split (the build's seed).
    pub split_seed: u64,
    /// The traces built on.
    pub build_traces: Vec<String>,
    /// The traces held out.
    pub held_out_traces: Vec<String>,
    /// The score of the cycle built on `build_traces` against them (with the external term's
    /// weighted deviation, if any), %.
    pub build_score: f64,
    /// The same cycle's score against the held-out traces, %.
    pub holdout_score: f64,
    /// The external term against the built-on traces.
    #[serde(default)]
    pub build_external: Option<TermRow>,
    /// The external term against the held-out traces.
    #[serde(default)]
    pub holdout_external: Option<TermRow>,
}

/// The score of the chosen cycle over several seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedSpread {
    /// The seeds, the build's first.
    pub seeds: Vec<u64>,
    /// The chosen cycle's score with each seed, %.
    pub scores: Vec<f64>,
    /// Median, %.
    pub median: f64,
    /// Lowest, %.
    pub min: f64,
    /// Highest, %.
    pub max: f64,
    /// First quartile, % (linear interpolation between order statistics).
    pub q1: f64,
    /// Third quartile, %.
    pub q3: f64,
    /// q3 − q1, %.
    pub iqr: f64,
    /// The seed whose cycle is the build's (the first).
    pub chosen_seed: u64,
}

/// The score by which a build ranks its chosen cycle: the statistics' score plus the external
/// term's weighted deviation.
pub fn rank_score(r: &BuildResult) -> f64 {
    r.ranked.first().map_or(r.assessment.score, |x| x.score)
}

/// Validates `built`, the build of `population` with `opts` (see the module documentation).
///
/// Errors: a hold-out share outside (0, 100) or a population of fewer than two traces, and
/// those of building on the kept part.
pub fn validate(
    population: &[Cycle],
    opts: &BuildOptions,
    built: &BuildResult,
    v: &ValidationOptions,
) -> Result<Validation, CycleError> {
    let holdout = match v.holdout_pct {
        Some(p) => Some(holdout(population, opts, p)?),
        None => None,
    };
    let seeds = if v.seeds >= 2 {
        let mut seeds = vec![opts.seed];
        let mut scores = vec![rank_score(built)];
        for k in 1..v.seeds as u64 {
            let o = BuildOptions {
                seed: opts.seed.wrapping_add(k),
                ..opts.clone()
            };
            let r = build(population, &o)?;
            seeds.push(o.seed);
            scores.push(rank_score(&r));
        }
        Some(spread(seeds, scores))
    } else {
        None
    };
    Ok(Validation { holdout, seeds })
}

/// The split of `n` traces into (kept, held out) index lists, seeded; at least one each side.
pub fn split(n: usize, pct: f64, seed: u64) -> Result<(Vec<usize>, Vec<usize>), CycleError> {
    if !(pct.is_finite() && pct > 0.0 && pct < 100.0) {
        return Err(CycleError::Options {
            message: format!("the hold-out share is {pct} %; expected between 0 and 100"),
        });
    }
    if n < 2 {
        return Err(CycleError::Options {
            message: format!(
                "a hold-out needs at least two traces (one to build on, one to assess on); the \
                 population has {n}"
            ),
        });
    }
    let held = ((n as f64 * pct / 100.0).round() as usize).clamp(1, n - 1);
    let mut idx: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for i in (1..n).rev() {
        let j = rng.gen_range(0..=i);
        idx.swap(i, j);
    }
    let mut out = idx.split_off(n - held);
    idx.sort_unstable();
    out.sort_unstable();
    Ok((idx, out))
}

/// Builds on the traces kept by [`split`] and assesses the cycle on the held-out ones.
pub fn holdout(population: &[Cycle], opts: &BuildOptions, pct: f64) -> Result<Holdout, CycleError> {
    let (keep, held) = split(population.len(), pct, opts.seed)?;
    let pick = |ix: &[usize]| -> Vec<Cycle> {
        ix.iter()
            .filter_map(|&i| population.get(i).cloned())
            .collect()
    };
    let (build_on, held_out) = (pick(&keep), pick(&held));
    let r = build(&build_on, opts).map_err(|e| CycleError::Degenerate {
        origin: format!("hold-out build ({} traces)", build_on.len()),
        message: e.to_string(),
    })?;
    let held_stats = population_stats(&held_out, &opts.stats)?;
    let a = assess(&r.chosen, &held_stats, &opts.weights);
    let holdout_external = match (&opts.external, &r.external) {
        (Some(t), Some(row)) => {
            let pop = t.population_value(&held_out)?;
            Some(t.row(pop, row.candidate, 1))
        }
        _ => None,
    };
    let holdout_score = a.score + holdout_external.as_ref().map_or(0.0, |x| x.weighted_pct);
    Ok(Holdout {
        holdout_pct: pct,
        split_seed: opts.seed,
        build_traces: build_on.iter().map(|c| c.name.clone()).collect(),
        held_out_traces: held_out.iter().map(|c| c.name.clone()).collect(),
        build_score: rank_score(&r),
        holdout_score,
        build_external: r.external.clone(),
        holdout_external,
    })
}

/// Median, extremes and quartiles of `scores`.
pub fn spread(seeds: Vec<u64>, scores: Vec<f64>) -> SeedSpread {
    let mut s = scores.clone();
    s.sort_by(f64::total_cmp);
    let q = |f: f64| quantile(&s, f);
    let (q1, q3) = (q(0.25), q(0.75));
    SeedSpread {
        chosen_seed: seeds.first().copied().unwrap_or(0),
        seeds,
        scores,
        median: q(0.5),
        min: s.first().copied().unwrap_or(f64::NAN),
        max: s.last().copied().unwrap_or(f64::NAN),
        q1,
        q3,
        iqr: q3 - q1,
    }
}

/// The `f` quantile of sorted values, interpolating linearly between order statistics (R's
/// type 7, NumPy's default): position `f·(n − 1)`.
fn quantile(sorted: &[f64], f: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = f * (n - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    let (a, b) = (sorted[lo.min(n - 1)], sorted[hi]);
    a + (h - lo as f64) * (b - a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_by_hand() {
        // 1, 2, 3, 4: median at position 1.5 → 2.5; q1 at 0.75 → 1.75; q3 at 2.25 → 3.25
        // (numpy.percentile([1, 2, 3, 4], [25, 50, 75]) gives the same).
        let s = spread(vec![7, 8, 9, 10], vec![4.0, 1.0, 3.0, 2.0]);
        assert_eq!((s.median, s.q1, s.q3), (2.5, 1.75, 3.25));
        assert_eq!((s.min, s.max, s.iqr), (1.0, 4.0, 1.5));
        assert_eq!(s.chosen_seed, 7);
        // Odd count: 5 values, the median is the third.
        let s = spread(vec![1; 5], vec![10.0, 50.0, 20.0, 40.0, 30.0]);
        assert_eq!((s.median, s.q1, s.q3), (30.0, 20.0, 40.0));
    }

    /// A search split into ranges and merged logs the same convergence as the whole search:
    /// the property that keeps a distributed run's build.json byte for byte a local one's.
    #[test]
    fn split_search_logs_the_same_convergence() {
        let pop: Vec<Cycle> = ["kathmandu", "udds", "wltc1", "nedc"]
            .iter()
            .map(|n| Cycle::load(n).unwrap())
            .collect();
        let opts = BuildOptions {
            candidates: 1500,
            duration_s: Some(1200.0),
            ..BuildOptions::default()
        };
        let whole = build(&pop, &opts).unwrap();
        assert_eq!(whole.convergence.len(), crate::checkpoints(1500).len());
        let a = crate::search_range(&pop, &opts, 0, 130).unwrap();
        let b = crate::search_range(&pop, &opts, 130, 1500).unwrap();
        let part = b.merge(a, &opts);
        let split = crate::build_searched(&pop, &opts, &part).unwrap();
        assert_eq!(split.convergence, whole.convergence);
        assert_eq!(split.ranked, whole.ranked);
    }

    #[test]
    fn checkpoints_are_1_2_5_per_decade() {
        assert_eq!(crate::checkpoints(1), [1]);
        assert_eq!(crate::checkpoints(0), Vec::<usize>::new());
        assert_eq!(crate::checkpoints(20), [1, 2, 5, 10, 20]);
        assert_eq!(crate::checkpoints(21), [1, 2, 5, 10, 20, 21]);
        assert_eq!(
            crate::checkpoints(1500),
            [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 1500]
        );
    }

    #[test]
    fn split_is_seeded_disjoint_and_whole() {
        let (a, b) = split(10, 30.0, 5).unwrap();
        assert_eq!((a.len(), b.len()), (7, 3));
        let mut all: Vec<usize> = a.iter().chain(&b).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(split(10, 30.0, 5).unwrap(), (a.clone(), b.clone()));
        assert_ne!(
            split(10, 30.0, 6).unwrap().1,
            b,
            "another seed, another split"
        );
        // Rounded, at least one each side.
        assert_eq!(split(2, 1.0, 1).unwrap().1.len(), 1);
        assert_eq!(split(3, 99.0, 1).unwrap().0.len(), 1);
        assert!(split(1, 30.0, 1).is_err());
        assert!(split(10, 0.0, 1).is_err());
        assert!(split(10, 100.0, 1).is_err());
        assert!(split(10, f64::NAN, 1).is_err());
    }
}
