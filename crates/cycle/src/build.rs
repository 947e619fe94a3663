//! Building a representative cycle from a population of traces: many candidate cycles, each
//! assessed against the population ([`crate::assess`]), the best one chosen.
//!
//! The micro-trip method (the study's): a candidate draws micro-trips from each speed group in
//! proportion to the group's share of the population's time until the target duration is met
//! within a tolerance, and is joined in a random order. Every micro-trip starts and ends at rest,
//! so the joined speed stays continuous.
//!
//! Speed: each micro-trip's [`Sums`] and its sparse SAFD (bin, seconds) are computed once; a
//! candidate's statistics are the sums of its micro-trips' sums and its SAFD the sum of their
//! histograms, so assessing a candidate costs a few dozen additions per micro-trip and allocates
//! nothing. Candidate `i` draws from its own ChaCha8 stream (`seed`, stream `i`), so the result
//! does not depend on the number of threads.
//!
//! The chosen cycle's table is computed from the joined cycle itself (where two micro-trips meet,
//! the shared sample takes the first one's value; both are at rest), and the top candidates are
//! re-ranked on those exact figures.

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assess::{assess, Assessment, Weights};
use crate::markov::{MarkovInfo, MarkovOptions};
use crate::microtrip::{join, split_population, Grouping, Groups, MicroTrip};
use crate::score::{stream, Scorer, Top};
use crate::stats::{population_stats, stats, CycleStats, SafdGrid, StatsOptions, Sums, Thresholds};
use crate::term::{ExternalTerm, TermRow};
use crate::{Cycle, CycleError};

/// How candidates are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Method {
    /// Micro-trips drawn at random from the speed groups in proportion (the study's method);
    /// `microtrips` is accepted as its old name.
    #[default]
    #[serde(alias = "microtrips")]
    #[cfg_attr(feature = "clap", value(alias = "microtrips"))]
    Random,
    /// The best random candidates improved by hill climbing (swap, add, remove micro-trips),
    /// first improvement first.
    // See [`crate::local`].
    Local,
    /// Simulated annealing over the same moves as `local`.
    // See [`crate::local`].
    Anneal,
    /// Random draws from k-means clusters of the micro-trips' statistics, in proportion to the
    /// clusters' time.
    // See [`crate::cluster`].
    Cluster,
    /// Random walks on a speed × acceleration Markov chain learnt from the population.
    Markov,
}

impl Method {
    /// The name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Random => "random",
            Method::Local => "local",
            Method::Anneal => "anneal",
            Method::Cluster => "cluster",
            Method::Markov => "markov",
        }
    }
}

/// Everything [`build`] needs besides the population. With the `clap` feature, the settings
/// of the search are `drivecycle build`'s flags; the statistics, speed groups, weights and the
/// cycles offered are set by the caller.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct BuildOptions {
    /// Thresholds and SAFD bins for every statistic.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub stats: StatsOptions,
    /// Speed groups of the micro-trips.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub grouping: Grouping,
    /// Target parameter weights.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub weights: Weights,
    /// Target duration, s (default: the population's mean trace duration, kept within
    /// 1200–1800 s and within the usable micro-trips' total).
    // `None` takes [`default_target_s`] of the population.
    #[cfg_attr(feature = "clap", arg(long = "duration", value_name = "S"))]
    pub duration_s: Option<f64>,
    /// When the chosen cycle is flagged as not representing the population.
    #[cfg_attr(feature = "clap", command(flatten))]
    pub gates: Gates,
    /// Accepted relative distance from the target duration (0.05 = ±5 %).
    #[cfg_attr(feature = "clap", arg(long, value_name = "FRACTION",
        default_value_t = BuildOptions::default().tolerance))]
    pub tolerance: f64,
    /// Number of candidates to generate.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = BuildOptions::default().candidates))]
    pub candidates: usize,
    /// Seed of the candidate streams (same seed, same cycle).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = BuildOptions::default().seed))]
    pub seed: u64,
    /// Number of ranked candidates to show.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = BuildOptions::default().top))]
    pub top: usize,
    /// How candidates are made.
    #[cfg_attr(feature = "clap", arg(long, value_enum, default_value_t = Method::Random))]
    pub method: Method,
    /// local, anneal: moves scored after the random draws, all starts together.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = BuildOptions::default().evaluations))]
    pub evaluations: usize,
    /// local, anneal: number of the best random candidates to start from.
    #[cfg_attr(feature = "clap", arg(long, value_name = "K",
        default_value_t = BuildOptions::default().starts))]
    pub starts: usize,
    /// cluster: number of k-means clusters (default: the number of speed groups).
    #[cfg_attr(feature = "clap", arg(long, value_name = "K"))]
    pub clusters: Option<usize>,
    /// Draw the micro-trips at trace ends that start or end moving as snippets, ramped to rest
    /// (by default they are left out).
    // See [`crate::snippet`].
    #[cfg_attr(feature = "clap", arg(long))]
    pub snippets: bool,
    /// Markov-chain settings (for [`Method::Markov`]).
    #[cfg_attr(feature = "clap", command(flatten))]
    pub markov: MarkovOptions,
    /// Whole cycles assessed and ranked alongside the generated candidates.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub offered: Vec<Cycle>,
    /// A term this crate cannot compute (the vehicle's energy per km), evaluated on the joined
    /// candidates; `None`: none.
    #[cfg_attr(feature = "clap", arg(skip))]
    pub external: Option<ExternalTerm>,
    /// Joined candidates re-ranked on exact figures when the vehicle's energy or the VSP
    /// distribution is weighted (else --top).
    // The vehicle's energy is the external term, a term the search cannot add up.
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = BuildOptions::default().rerank))]
    pub rerank: usize,
}

/// Limits past which [`build`] warns that the chosen cycle does not represent the population
/// (see `docs/cycle.md` for the defaults' sources).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct Gates {
    /// Warn when a speed group holding at least this share of the population's time is
    /// missing from the chosen cycle, %.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PCT",
        default_value_t = Gates::default().min_group_share_pct))]
    pub min_group_share_pct: f64,
    /// Warn when the weighted deviation per scored statistic (score / Σ weights) is above this,
    /// %; a scored statistic whose |deviation| is above it is named in that warning.
    #[cfg_attr(feature = "clap", arg(long, value_name = "PCT",
        default_value_t = Gates::default().max_deviation_pct))]
    pub max_deviation_pct: f64,
}

impl Default for Gates {
    fn default() -> Self {
        Gates {
            min_group_share_pct: 5.0,
            max_deviation_pct: 10.0,
        }
    }
}

/// Shortest and longest default target duration, s: the length of the regulatory and most
/// constructed drive cycles (NEDC 1180 s, WLTC 1800 s; see `docs/cycle.md`).
pub const DEFAULT_TARGET_RANGE_S: (f64, f64) = (1200.0, 1800.0);

/// Something the user should act on: the chosen cycle may not represent the population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// What is wrong, with its numbers.
    #[serde(flatten)]
    pub kind: WarningKind,
    /// The same in a sentence.
    pub message: String,
}

/// The kinds of [`Warning`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
#[non_exhaustive]
pub enum WarningKind {
    /// A speed group with a share of the population's time has no time in the cycle.
    MissingGroup {
        /// Group index.
        group: usize,
        /// Its range of micro-trip average speed, km/h.
        lo_kmh: f64,
        /// Upper edge, km/h.
        hi_kmh: f64,
        /// Its share of the population's time, %.
        population_time_pct: f64,
    },
    /// The chosen cycle deviates from the population more than the threshold.
    Deviation {
        /// The score, Σ weight × |deviation|, %.
        score_pct: f64,
        /// score / Σ weights, %.
        mean_deviation_pct: f64,
        /// The threshold, %.
        threshold_pct: f64,
        /// Scored statistics whose own |deviation| is above the threshold.
        params: Vec<String>,
    },
    /// The population's usable micro-trips are shorter in total than the shortest default
    /// target: the cycle is all of them.
    ShortPopulation {
        /// Their total duration, s.
        usable_s: f64,
        /// The shortest default target, s.
        min_target_s: f64,
    },
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            stats: StatsOptions::default(),
            grouping: Grouping::default(),
            weights: Weights::default(),
            duration_s: None,
            tolerance: 0.05,
            candidates: 20_000,
            seed: 1,
            top: 10,
            method: Method::Random,
            markov: MarkovOptions::default(),
            evaluations: 20_000,
            starts: 8,
            clusters: None,
            snippets: false,
            offered: Vec::new(),
            gates: Gates::default(),
            external: None,
            rerank: 256,
        }
    }
}

/// What a ranked candidate is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
#[non_exhaustive]
pub enum Source {
    /// Generated candidate number `index` (its stream in the search).
    Generated {
        /// Candidate index.
        index: u64,
    },
    /// An offered cycle.
    Offered {
        /// Its name.
        name: String,
    },
}

/// One of the best candidates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    /// 1 for the chosen cycle.
    pub rank: usize,
    /// Where it comes from.
    pub source: Source,
    /// Score from the micro-trip sums during the search (equal to `score` for offered and
    /// Markov candidates).
    pub search_score: f64,
    /// Score of the joined cycle itself, %.
    pub score: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Distance, m.
    pub distance_m: f64,
    /// Indices into [`BuildResult::microtrips`], in the order joined (empty for offered and
    /// Markov candidates).
    pub microtrips: Vec<usize>,
    /// Its value of the external term (the vehicle's energy per km), when there is one; its
    /// weighted deviation is part of `score`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<f64>,
}

/// The outcome of [`build`].
#[derive(Debug, Clone, Serialize)]
pub struct BuildResult {
    /// The chosen cycle.
    #[serde(skip)]
    pub cycle: Cycle,
    /// How candidates were made.
    pub method: Method,
    /// Seed used.
    pub seed: u64,
    /// Target duration, s.
    pub target_duration_s: f64,
    /// Accepted relative distance from it.
    pub tolerance: f64,
    /// Weights used.
    pub weights: Weights,
    /// Statistics of the population.
    pub population: CycleStats,
    /// Statistics of the chosen cycle.
    pub chosen: CycleStats,
    /// The chosen cycle against the population, parameter by parameter.
    pub assessment: Assessment,
    /// The best candidates, best first.
    pub ranked: Vec<Ranked>,
    /// Every micro-trip of the population, with its group; then the snippets (see
    /// [`BuildOptions::snippets`]), each with its piece's trace, index, samples and times, and
    /// the duration, distance and sums of the piece with its ramps.
    pub microtrips: Vec<MicroTrip>,
    /// The speed groups.
    pub groups: Groups,
    /// Candidates generated.
    pub candidates_generated: usize,
    /// Of those, the ones that missed the target duration's tolerance.
    pub candidates_rejected: usize,
    /// Moves evaluated after the random draws ([`Method::Local`], [`Method::Anneal`]).
    pub evaluations: usize,
    /// The Markov chain, for [`Method::Markov`].
    pub markov: Option<MarkovInfo>,
    /// Things the user should know (unusable traces, empty groups).
    pub notes: Vec<String>,
    /// Reasons to doubt that the chosen cycle represents the population.
    pub warnings: Vec<Warning>,
    /// The external term (the vehicle's energy per km) of the chosen cycle against the
    /// population's; its `weighted_pct` is part of the ranked scores, not of `assessment`.
    pub external: Option<TermRow>,
    /// The best search score after growing numbers of candidates (micro-trip search only).
    pub convergence: Vec<Checkpoint>,
}

/// The best search score after the first `candidates` candidates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Candidates generated so far.
    pub candidates: usize,
    /// The lowest search score among them, % (`None`: none within the duration tolerance yet).
    pub best_search_score: Option<f64>,
}

/// Checkpoints 1, 2, 5, 10, 20, 50, … below `n`, and `n`.
pub fn checkpoints(n: usize) -> Vec<usize> {
    let mut out = Vec::new();
    let mut decade = 1usize;
    'outer: loop {
        for m in [1, 2, 5] {
            match decade.checked_mul(m) {
                Some(k) if k < n => out.push(k),
                _ => break 'outer,
            }
        }
        match decade.checked_mul(10) {
            Some(d) => decade = d,
            None => break,
        }
    }
    if n > 0 {
        out.push(n);
    }
    out
}

/// The micro-trip pool: usable micro-trips per group, their sums and sparse SAFD.
pub(crate) struct Pool {
    /// Each micro-trip's sums, packed for the inner loop.
    sums: Vec<Sums>,
    /// Drawable micro-trips per group (speed group, or cluster for [`Method::Cluster`]).
    pub(crate) by_group: Vec<Vec<u32>>,
    /// Each group's share of the target.
    pub(crate) share: Vec<f64>,
    /// Each micro-trip's duration, s.
    pub(crate) dur: Vec<f64>,
    safd_off: Vec<u32>,
    safd_bin: Vec<u32>,
    safd_sec: Vec<f64>,
    target: f64,
    /// Shortest and longest accepted candidate, s.
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

/// Per-worker buffers, reused from candidate to candidate.
pub(crate) struct Scratch {
    perm: Vec<Vec<u32>>,
    used: Vec<usize>,
    swaps: Vec<(u32, u32, u32)>,
    chosen: Vec<u32>,
    group_time: Vec<f64>,
    acc: Vec<f64>,
}

impl Pool {
    pub(crate) fn scratch(&self, bins: usize) -> Scratch {
        Scratch {
            perm: self.by_group.clone(),
            used: vec![0; self.by_group.len()],
            swaps: Vec::with_capacity(64),
            chosen: Vec::with_capacity(64),
            group_time: vec![0.0; self.by_group.len()],
            acc: vec![0.0; bins],
        }
    }

    /// Draws candidate micro-trips into `sc.chosen`; true when the total duration is within the
    /// tolerance. Leaves `perm` as it found it.
    fn draw(&self, rng: &mut ChaCha8Rng, sc: &mut Scratch) -> bool {
        sc.chosen.clear();
        sc.group_time.iter_mut().for_each(|x| *x = 0.0);
        let mut total = 0.0;
        while total < self.target {
            // The group furthest below its share of the target, among those with trips left.
            let mut best: Option<(usize, f64)> = None;
            for g in 0..self.by_group.len() {
                if sc.used[g] < sc.perm[g].len() {
                    let d = self.share[g] * self.target - sc.group_time[g];
                    if best.is_none_or(|(_, bd)| d > bd) {
                        best = Some((g, d));
                    }
                }
            }
            let Some((g, _)) = best else { break };
            let u = sc.used[g];
            let j = rng.gen_range(u..sc.perm[g].len());
            sc.perm[g].swap(u, j);
            sc.swaps.push((g as u32, u as u32, j as u32));
            sc.used[g] += 1;
            let t = sc.perm[g][u];
            let d = self.dur[t as usize];
            if total + d > self.hi {
                if total >= self.lo {
                    break;
                }
                continue;
            }
            sc.chosen.push(t);
            total += d;
            sc.group_time[g] += d;
        }
        for (g, u, j) in sc.swaps.drain(..).rev() {
            sc.perm[g as usize].swap(u as usize, j as usize);
        }
        sc.used.iter_mut().for_each(|x| *x = 0);
        total >= self.lo && total <= self.hi
    }

    /// The score of the micro-trips `set` (any order), using `sc`'s buffers.
    pub(crate) fn score_set(&self, scorer: &Scorer, set: &[u32], sc: &mut Scratch) -> f64 {
        sc.chosen.clear();
        sc.chosen.extend_from_slice(set);
        self.score(scorer, sc)
    }

    fn score(&self, scorer: &Scorer, sc: &mut Scratch) -> f64 {
        let mut s = Sums::ZERO;
        for &t in &sc.chosen {
            s.add(&self.sums[t as usize]);
        }
        let mut score = scorer.scalar(&s);
        if scorer.wants_safd() {
            let acc = &mut sc.acc;
            let range =
                |t: u32| self.safd_off[t as usize] as usize..self.safd_off[t as usize + 1] as usize;
            for &t in &sc.chosen {
                for k in range(t) {
                    acc[self.safd_bin[k] as usize] += self.safd_sec[k];
                }
            }
            // Σ(c − p)² = Σp² + Σ over the bins this candidate touches of [(c − p)² − p²]; a bin
            // is counted on its first visit and cleared, so the buffer is clean for the next one.
            let inv = if s.duration_s > 0.0 {
                1.0 / s.duration_s
            } else {
                0.0
            };
            let mut x = scorer.p2;
            for &t in &sc.chosen {
                for k in range(t) {
                    let b = self.safd_bin[k] as usize;
                    let a = acc[b];
                    if a != 0.0 {
                        let (c, p) = (a * inv, scorer.pop_safd[b]);
                        x += (c - p) * (c - p) - p * p;
                        acc[b] = 0.0;
                    }
                }
            }
            score += scorer.safd_term(x);
        }
        score
    }
}

/// Candidate search result before re-ranking.
pub(crate) struct Searched {
    pub(crate) top: Top,
    pub(crate) rejected: usize,
}

fn search(
    pool: &Pool,
    scorer: &Scorer,
    bins: usize,
    opts: &BuildOptions,
    done: &AtomicUsize,
) -> Searched {
    search_in(pool, scorer, bins, opts, 0..opts.candidates, done)
}

/// [`search_in`] over `range` in pieces cut at the [`checkpoints`], noting at each checkpoint
/// `k` the best score among the range's indices below `k`: the same candidates and outcome,
/// since candidate `i` has its own stream, and the logs of disjoint ranges merge by minimum
/// ([`merge_logs`]) into the log of the whole.
fn search_logged(
    pool: &Pool,
    scorer: &Scorer,
    bins: usize,
    opts: &BuildOptions,
    range: std::ops::Range<usize>,
    done: &AtomicUsize,
) -> (Searched, Vec<Checkpoint>) {
    let mut all = Searched {
        top: Top::new(search_keep(opts)),
        rejected: 0,
    };
    let mut log = Vec::new();
    let mut from = range.start;
    for k in checkpoints(opts.candidates) {
        let to = k.min(range.end);
        if to > from {
            let part = search_in(pool, scorer, bins, opts, from..to, done);
            all = Searched {
                top: all.top.merge(part.top),
                rejected: all.rejected + part.rejected,
            };
            from = to;
        }
        log.push(Checkpoint {
            candidates: k,
            best_search_score: all.top.items.first().map(|x| x.0),
        });
    }
    (all, log)
}

/// The convergence log of two disjoint ranges' searches: the lower best at each checkpoint.
fn merge_logs(a: Vec<Checkpoint>, b: Vec<Checkpoint>) -> Vec<Checkpoint> {
    if a.is_empty() {
        return b;
    }
    if b.is_empty() || a.len() != b.len() {
        return a;
    }
    a.into_iter()
        .zip(b)
        .map(|(x, y)| Checkpoint {
            candidates: x.candidates,
            best_search_score: match (x.best_search_score, y.best_search_score) {
                (Some(p), Some(q)) => Some(p.min(q)),
                (p, q) => p.or(q),
            },
        })
        .collect()
}

/// How many joined candidates are re-ranked: `rerank` when a term the search cannot add up is
/// weighted, else `top`.
fn rerank_n(opts: &BuildOptions) -> usize {
    let late = opts.external.as_ref().is_some_and(|t| t.weight > 0.0)
        || opts.weights.get(crate::Param::Vsp) > 0.0;
    if late {
        opts.top.max(opts.rerank).max(1)
    } else {
        opts.top.max(1)
    }
}

/// How many of the best candidates a search keeps: room for candidates that repeat another's
/// micro-trips in another order (dropped when the best are joined).
fn search_keep(opts: &BuildOptions) -> usize {
    let starts = match opts.method {
        Method::Local | Method::Anneal => opts.starts,
        _ => 0,
    };
    rerank_n(opts).max(starts) * 4
}

/// [`search`] over the candidate indices in `range` only.
fn search_in(
    pool: &Pool,
    scorer: &Scorer,
    bins: usize,
    opts: &BuildOptions,
    range: std::ops::Range<usize>,
    done: &AtomicUsize,
) -> Searched {
    const CHUNK: usize = 2048;
    let base = ChaCha8Rng::seed_from_u64(opts.seed);
    let (start, n) = (range.start, range.end.max(range.start));
    let chunks = (n - start).div_ceil(CHUNK);
    let keep = search_keep(opts);
    (0..chunks)
        .into_par_iter()
        .map_init(
            || pool.scratch(bins),
            |sc, c| {
                let mut top = Top::new(keep);
                let mut rejected = 0;
                for i in start + c * CHUNK..(start + (c + 1) * CHUNK).min(n) {
                    let mut rng = stream(&base, i as u64);
                    if pool.draw(&mut rng, sc) {
                        top.offer(pool.score(scorer, sc), i as u64);
                    } else {
                        rejected += 1;
                    }
                }
                done.fetch_add(
                    (start + (c + 1) * CHUNK).min(n) - (start + c * CHUNK),
                    Ordering::Relaxed,
                );
                Searched { top, rejected }
            },
        )
        .reduce(
            || Searched {
                top: Top::new(keep),
                rejected: 0,
            },
            |a, b| Searched {
                top: a.top.merge(b.top),
                rejected: a.rejected + b.rejected,
            },
        )
}

/// The default target duration, s: the population's mean trip (trace) duration, kept within
/// [`DEFAULT_TARGET_RANGE_S`], and no longer than all its usable micro-trips together. Pass the
/// total duration of the usable micro-trips as `usable_s`.
pub fn default_target_s(population: &[Cycle], usable_s: f64) -> f64 {
    let (lo, hi) = DEFAULT_TARGET_RANGE_S;
    let n = population.len().max(1) as f64;
    let mean = population.iter().map(Cycle::duration_s).sum::<f64>() / n;
    mean.clamp(lo, hi).min(usable_s)
}

fn check_options(o: &BuildOptions) -> Result<(), CycleError> {
    o.stats.validate()?;
    let bad = |message: String| Err(CycleError::Options { message });
    if !(o.tolerance.is_finite() && o.tolerance > 0.0 && o.tolerance < 1.0) {
        return bad(format!(
            "the duration tolerance is {}; expected a fraction between 0 and 1 (0.05 = ±5 %)",
            o.tolerance
        ));
    }
    if o.candidates == 0 && o.offered.is_empty() {
        return bad("at least one candidate is needed".into());
    }
    if let Some(d) = o.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return bad(format!("the target duration is {d} s; expected > 0"));
        }
    }
    let g = o.gates;
    if !(g.min_group_share_pct.is_finite() && (0.0..=100.0).contains(&g.min_group_share_pct)) {
        return bad(format!(
            "the minimum group share is {} %; expected 0–100",
            g.min_group_share_pct
        ));
    }
    if !(g.max_deviation_pct.is_finite() && g.max_deviation_pct > 0.0) {
        return bad(format!(
            "the deviation threshold is {} %; expected > 0",
            g.max_deviation_pct
        ));
    }
    if o.weights.is_empty() {
        return bad("every weight is 0: nothing to assess candidates by".into());
    }
    if matches!(o.method, Method::Local | Method::Anneal) && o.starts == 0 {
        return bad(format!(
            "{} search needs to start from at least one random candidate (starts is 0)",
            o.method.name()
        ));
    }
    if o.clusters == Some(0) {
        return bad("the number of clusters is 0; expected at least 1".into());
    }
    Ok(())
}

/// The speed group a micro-trip of average speed `v_mps` falls in, by the groups' edges (as
/// [`Groups::assign`] puts it).
fn group_of(groups: &Groups, v_mps: f64) -> usize {
    let n = groups.groups.len();
    let inner = groups.edges_kmh.get(1..n).unwrap_or(&[]);
    let v = v_mps * crate::KMH_PER_MPS;
    inner.iter().take_while(|&&e| v >= e).count()
}

/// What `build` and `search_only` both start from: the population's statistics, its
/// micro-trips in their groups, and the target duration with its tolerance band.
struct Setup {
    th: Thresholds,
    pop_stats: CycleStats,
    trips: Vec<MicroTrip>,
    groups: Groups,
    target: f64,
    lo: f64,
    hi: f64,
    /// Total duration of the usable micro-trips, s.
    usable_s: f64,
    /// The population followed by the ramped snippets (see [`crate::snippet`]), which the
    /// snippet micro-trips' `trace` indices point into.
    all: Vec<Cycle>,
    /// Notes on the snippets made.
    snippet_notes: Vec<String>,
    /// For each ramped snippet in `all` after the population, the trace of its piece.
    snippet_of: Vec<usize>,
}

impl Setup {
    fn new(population: &[Cycle], opts: &BuildOptions) -> Result<Self, CycleError> {
        check_options(opts)?;
        let th = opts.stats.thresholds;
        let pop_stats = population_stats(population, &opts.stats)?;
        let mut trips = split_population(population, &th)?;
        let groups = Groups::assign(&mut trips, &opts.grouping)?;
        let mut all = population.to_vec();
        let mut snippet_notes = Vec::new();
        let mut snippet_of = Vec::new();
        if opts.snippets && opts.method != Method::Markov {
            let made = crate::snippet::snippets(population, &trips, &pop_stats, &opts.stats)?;
            if !made.is_empty() {
                let ramp_s: f64 = made.iter().map(|s| s.ramp_s).sum();
                snippet_notes.push(format!(
                    "{} micro-trip(s) at trace ends that start or end moving made usable as \
                     snippets, ramped to rest at the population's mean acceleration and \
                     deceleration ({ramp_s:.0} s of ramps in all)",
                    made.len()
                ));
            }
            for s in made {
                let mut m = s.trip;
                snippet_of.push(m.trace);
                m.trace = all.len();
                m.group = group_of(&groups, m.avg_speed_mps);
                trips.push(m);
                all.push(s.cycle);
            }
        }
        let usable_s: f64 = trips
            .iter()
            .filter(|m| m.usable())
            .map(|m| m.duration_s)
            .sum();
        let target = match opts.duration_s {
            Some(d) => d,
            // A population with nothing usable fails later with its own message.
            None if usable_s > 0.0 => default_target_s(population, usable_s),
            None => DEFAULT_TARGET_RANGE_S.0,
        };
        Ok(Setup {
            th,
            pop_stats,
            trips,
            groups,
            target,
            lo: target * (1.0 - opts.tolerance),
            hi: target * (1.0 + opts.tolerance),
            usable_s,
            all,
            snippet_notes,
            snippet_of,
        })
    }
}

/// Builds a representative cycle from `population` (see the module documentation).
///
/// Errors, each with what would help: invalid options; a population with no usable micro-trip
/// (no stops, or none that starts and ends at rest); usable micro-trips shorter in total than
/// the target; no candidate within the duration tolerance.
pub fn build(population: &[Cycle], opts: &BuildOptions) -> Result<BuildResult, CycleError> {
    build_counted(population, opts, &AtomicUsize::new(0))
}

/// [`build`], adding to `done` the candidates assessed as the search goes (from any thread), so
/// a front end can show how far it is.
pub fn build_counted(
    population: &[Cycle],
    opts: &BuildOptions,
    done: &AtomicUsize,
) -> Result<BuildResult, CycleError> {
    build_with(population, opts, None, done)
}

/// [`build`], with the micro-trip search's outcome given (`None`: search here, counting in
/// `done`).
fn build_with(
    population: &[Cycle],
    opts: &BuildOptions,
    given: Option<(Searched, Vec<Checkpoint>)>,
    done: &AtomicUsize,
) -> Result<BuildResult, CycleError> {
    let st = Setup::new(population, opts)?;
    let (th, target, lo, hi, usable_s) = (st.th, st.target, st.lo, st.hi, st.usable_s);
    let mut notes = usable_notes(population, &st.trips, &th);
    notes.extend(st.snippet_notes.iter().cloned());
    let scorer = Scorer::new(&st.pop_stats, &opts.weights);
    let weights = &opts.weights;

    let mut ranked: Vec<(Ranked, Option<Cycle>)> = Vec::new();
    let mut generated = 0;
    let mut rejected = 0;
    let mut markov_info = None;
    let mut convergence = Vec::new();
    let mut evaluations = 0;
    if opts.candidates > 0 {
        match opts.method {
            Method::Random | Method::Local | Method::Anneal | Method::Cluster => {
                let bins = opts.stats.safd.grid().len();
                let pool = pool_for(&st, population.len(), opts, &mut notes)?;
                let found = match given {
                    Some((f, log)) => {
                        convergence = log;
                        f
                    }
                    None => {
                        let (f, log) =
                            search_logged(&pool, &scorer, bins, opts, 0..opts.candidates, done);
                        convergence = log;
                        f
                    }
                };
                generated = opts.candidates;
                rejected = found.rejected;
                let mut sets = redraw(&pool, &found, opts);
                if matches!(opts.method, Method::Local | Method::Anneal) {
                    let anneal = opts.method == Method::Anneal;
                    let (better, used) =
                        crate::local::improve(&pool, &scorer, bins, &sets, opts, anneal);
                    sets = better;
                    evaluations = used;
                    done.fetch_add(used, Ordering::Relaxed);
                }
                ranked = join_sets(&sets, &st.trips, &st.all, opts)?;
            }
            Method::Markov => {
                let walks = crate::markov::WalkSearch {
                    stats: &opts.stats,
                    markov: &opts.markov,
                    seed: opts.seed,
                    candidates: opts.candidates,
                    top: opts.top,
                    tolerance: opts.tolerance,
                    lo,
                    hi,
                };
                let (found, info) = crate::markov::search(population, &scorer, &walks)?;
                generated = opts.candidates;
                rejected = found.rejected;
                markov_info = Some(info);
                for (cyc, search_score, index) in found.best {
                    ranked.push((
                        Ranked {
                            rank: 0,
                            source: Source::Generated { index },
                            search_score,
                            score: f64::NAN,
                            duration_s: cyc.duration_s(),
                            distance_m: cyc.distance_m(),
                            microtrips: Vec::new(),
                            external: None,
                        },
                        Some(cyc),
                    ));
                }
            }
        }
    }
    for c in &opts.offered {
        ranked.push((
            Ranked {
                rank: 0,
                source: Source::Offered {
                    name: c.name.clone(),
                },
                search_score: f64::NAN,
                score: f64::NAN,
                duration_s: c.duration_s(),
                distance_m: c.distance_m(),
                microtrips: Vec::new(),
                external: None,
            },
            Some(c.clone()),
        ));
    }
    if ranked.is_empty() {
        return Err(CycleError::Degenerate {
            origin: st.pop_stats.name.clone(),
            message: format!(
                "none of the {generated} candidates came within ±{:.0} % of the target {target:.0} s; \
                 the micro-trips are long against the target: widen the tolerance, change the \
                 duration or add traces",
                opts.tolerance * 100.0
            ),
        });
    }
    let external = match &opts.external {
        Some(t) => Some((t, t.population_value(population)?)),
        None => None,
    };
    let (out_ranked, (mut cycle, chosen, assessment), chosen_term) =
        rerank(ranked, &st.pop_stats, external, opts)?;
    cycle.name = format!("built from {}", st.pop_stats.name);
    let mut warnings = Vec::new();
    if opts.duration_s.is_none() && usable_s < DEFAULT_TARGET_RANGE_S.0 {
        warnings.push(Warning {
            kind: WarningKind::ShortPopulation {
                usable_s,
                min_target_s: DEFAULT_TARGET_RANGE_S.0,
            },
            message: format!(
                "the population's usable micro-trips last {usable_s:.0} s in all, less than the \
                 {:.0} s of a test cycle: the cycle is all of them; add traces for a \
                 representative one",
                DEFAULT_TARGET_RANGE_S.0
            ),
        });
    }
    let chosen_trips = out_ranked.first().map_or(&[][..], |r| &r.microtrips[..]);
    warnings.extend(gate_warnings(
        &cycle,
        chosen_trips,
        &st.trips,
        &st.groups,
        &assessment,
        weights,
        opts,
    ));
    Ok(BuildResult {
        cycle,
        method: opts.method,
        seed: opts.seed,
        target_duration_s: target,
        tolerance: opts.tolerance,
        weights: weights.clone(),
        population: st.pop_stats,
        chosen,
        assessment,
        ranked: out_ranked,
        microtrips: as_logged(st.trips, population.len(), &st.snippet_of),
        groups: st.groups,
        candidates_generated: generated,
        candidates_rejected: rejected,
        evaluations,
        markov: markov_info,
        notes,
        warnings,
        external: chosen_term,
        convergence,
    })
}

/// The micro-trips as the result lists them: each snippet (`trace ≥ n_traces`, pointing into
/// the ramped pieces during the build) takes its piece's trace, samples and times, so that it
/// refers to the logged trace like every other; its duration, distance and sums keep the ramps.
/// `snippet_of[j]` is the trace of the piece that ramped cycle `n_traces + j` comes from.
fn as_logged(mut trips: Vec<MicroTrip>, n_traces: usize, snippet_of: &[usize]) -> Vec<MicroTrip> {
    let logged: std::collections::HashMap<(usize, usize), (usize, usize, f64, f64)> = trips
        .iter()
        .filter(|m| m.trace < n_traces)
        .map(|m| {
            (
                (m.trace, m.index),
                (m.first_sample, m.last_sample, m.start_s, m.end_s),
            )
        })
        .collect();
    for m in trips.iter_mut().filter(|m| m.trace >= n_traces) {
        let Some(&trace) = snippet_of.get(m.trace - n_traces) else {
            continue;
        };
        if let Some(&(first, last, start_s, end_s)) = logged.get(&(trace, m.index)) {
            m.trace = trace;
            m.first_sample = first;
            m.last_sample = last;
            m.start_s = start_s;
            m.end_s = end_s;
        }
    }
    trips
}

/// A note for each trace with micro-trips that cannot be drawn, and why.
fn usable_notes(population: &[Cycle], trips: &[MicroTrip], th: &Thresholds) -> Vec<String> {
    let mut notes = Vec::new();
    for (k, c) in population.iter().enumerate() {
        let mine: Vec<&MicroTrip> = trips.iter().filter(|m| m.trace == k).collect();
        let usable = mine.iter().filter(|m| m.usable()).count();
        if usable < mine.len() {
            let why = if mine.len() == 1 {
                format!(
                    "no stop (speed below {} km/h for at least {} s)",
                    th.idle_speed_kmh, th.min_stop_s
                )
            } else {
                "it starts or ends moving".to_string()
            };
            notes.push(format!(
                "{}: {} of {} micro-trips usable ({why}); the rest count in the population's \
                 statistics only",
                c.name,
                usable,
                mine.len()
            ));
        }
    }
    notes
}

/// A candidate's micro-trips in the order they are joined, with its search score and index.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Set {
    pub(crate) score: f64,
    pub(crate) index: u64,
    pub(crate) order: Vec<u32>,
}

/// How many distinct sets are redrawn from a search: the ranked ones, and for the local
/// methods their starts.
fn redraw_limit(opts: &BuildOptions) -> usize {
    match opts.method {
        Method::Local | Method::Anneal => rerank_n(opts).max(opts.starts),
        _ => rerank_n(opts),
    }
}

/// The best distinct micro-trip sets of a search, each redrawn from its stream and put in a
/// random order drawn from the same stream.
fn redraw(pool: &Pool, found: &Searched, opts: &BuildOptions) -> Vec<Set> {
    let base = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut sc = pool.scratch(opts.stats.safd.grid().len());
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for &(score, index) in &found.top.items {
        if seen.len() == redraw_limit(opts) {
            break;
        }
        let mut rng = stream(&base, index);
        pool.draw(&mut rng, &mut sc);
        // The same micro-trips in another order have the same statistics: keep one.
        let mut set = sc.chosen.clone();
        set.sort_unstable();
        if !seen.insert(set) {
            continue;
        }
        let mut order: Vec<u32> = sc.chosen.clone();
        for i in (1..order.len()).rev() {
            let j = rng.gen_range(0..=i);
            order.swap(i, j);
        }
        out.push(Set {
            score,
            index,
            order,
        });
    }
    out
}

/// The sets joined into cycles, as many as are re-ranked.
fn join_sets(
    sets: &[Set],
    trips: &[MicroTrip],
    all: &[Cycle],
    opts: &BuildOptions,
) -> Result<Vec<(Ranked, Option<Cycle>)>, CycleError> {
    let mut ranked = Vec::new();
    for s in sets.iter().take(rerank_n(opts)) {
        let refs: Vec<&MicroTrip> = s.order.iter().map(|&t| &trips[t as usize]).collect();
        let name = format!("candidate {} (seed {})", s.index, opts.seed);
        let mut cyc = join(name, all, &refs)?;
        // A built cycle starts at t = 0 whichever micro-trip comes first.
        let t0 = cyc.time_s[0];
        cyc.time_s.iter_mut().for_each(|t| *t -= t0);
        ranked.push((
            Ranked {
                rank: 0,
                source: Source::Generated { index: s.index },
                search_score: s.score,
                score: f64::NAN,
                duration_s: cyc.duration_s(),
                distance_m: cyc.distance_m(),
                microtrips: s.order.iter().map(|&t| t as usize).collect(),
                external: None,
            },
            Some(cyc),
        ));
    }
    Ok(ranked)
}

/// The chosen cycle with its statistics and assessment.
type Chosen = (Cycle, CycleStats, Assessment);

/// Assesses every ranked cycle on the cycle itself (and the external term with the
/// population's value, if any) and re-ranks on those exact figures; the first is the chosen one.
fn rerank(
    ranked: Vec<(Ranked, Option<Cycle>)>,
    pop_stats: &CycleStats,
    external: Option<(&ExternalTerm, f64)>,
    opts: &BuildOptions,
) -> Result<(Vec<Ranked>, Chosen, Option<TermRow>), CycleError> {
    let mut scored = Vec::with_capacity(ranked.len());
    let evaluated = ranked.len();
    for (mut r, c) in ranked {
        let Some(c) = c else { continue };
        let s = stats(&c, &opts.stats)?;
        let a = assess(&s, pop_stats, &opts.weights);
        r.score = a.score;
        let mut row = None;
        if let Some((t, pop)) = external {
            let x = t.row(pop, t.value(&c)?, evaluated);
            r.score += x.weighted_pct;
            r.external = Some(x.candidate);
            row = Some(x);
        }
        if r.search_score.is_nan() {
            r.search_score = r.score;
        }
        scored.push((r, c, (s, a, row)));
    }
    // Ties keep the order above: generated by index, then offered.
    scored.sort_by(|a, b| a.0.score.total_cmp(&b.0.score));
    scored.truncate(opts.top.max(1));
    let mut out_ranked = Vec::with_capacity(scored.len());
    let mut best = None;
    let mut best_row = None;
    for (k, (mut r, c, (s, a, row))) in scored.into_iter().enumerate() {
        r.rank = k + 1;
        out_ranked.push(r);
        if k == 0 {
            best = Some((c, s, a));
            best_row = row;
        }
    }
    let Some(best) = best else {
        return Err(CycleError::Degenerate {
            origin: pop_stats.name.clone(),
            message: "no candidate could be assessed".into(),
        });
    };
    Ok((out_ranked, best, best_row))
}

/// The quality gates on the chosen cycle: speed groups it leaves out, and a deviation above the
/// threshold. `chosen_trips` indexes `trips` (empty for offered and Markov cycles, whose own
/// micro-trips are then grouped by the population's edges).
fn gate_warnings(
    cycle: &Cycle,
    chosen_trips: &[usize],
    trips: &[MicroTrip],
    groups: &Groups,
    assessment: &Assessment,
    weights: &Weights,
    opts: &BuildOptions,
) -> Vec<Warning> {
    let g = opts.gates;
    let mut out = Vec::new();
    let n = groups.groups.len();
    let mut time_s = vec![0.0; n];
    if chosen_trips.is_empty() {
        if let Ok(own) = crate::split_microtrips(cycle, 0, &opts.stats.thresholds) {
            let inner = groups.edges_kmh.get(1..n).unwrap_or(&[]);
            for m in own {
                let v = m.avg_speed_mps * crate::KMH_PER_MPS;
                let k = inner.iter().take_while(|&&e| v >= e).count();
                if let Some(t) = time_s.get_mut(k) {
                    *t += m.duration_s;
                }
            }
        }
    } else {
        for m in chosen_trips.iter().filter_map(|&k| trips.get(k)) {
            if let Some(t) = time_s.get_mut(m.group) {
                *t += m.duration_s;
            }
        }
    }
    for (gi, &t) in groups.groups.iter().zip(&time_s) {
        if t <= 0.0 && gi.time_pct >= g.min_group_share_pct && gi.time_pct > 0.0 {
            out.push(Warning {
                kind: WarningKind::MissingGroup {
                    group: gi.group,
                    lo_kmh: gi.lo_kmh,
                    hi_kmh: gi.hi_kmh,
                    population_time_pct: gi.time_pct,
                },
                message: format!(
                    "speed group {} ({:.1}–{:.1} km/h average) holds {:.1} % of the population's \
                     time but is missing from the cycle",
                    gi.group, gi.lo_kmh, gi.hi_kmh, gi.time_pct
                ),
            });
        }
    }
    let w_sum: f64 = weights.active().map(|p| weights.get(p)).sum();
    let mean = if w_sum > 0.0 {
        assessment.score / w_sum
    } else {
        0.0
    };
    if mean > g.max_deviation_pct {
        let params: Vec<String> = assessment
            .rows
            .iter()
            .filter(|r| r.weight > 0.0 && r.deviation_pct.abs() > g.max_deviation_pct)
            .map(|r| r.param.name().to_string())
            .collect();
        out.push(Warning {
            message: format!(
                "weighted deviation {:.1} % is {mean:.1} % per scored statistic, above the {:.0} % \
                 threshold{}: the cycle does not represent the population",
                assessment.score,
                g.max_deviation_pct,
                if params.is_empty() {
                    String::new()
                } else {
                    format!(" (over it: {})", params.join(", "))
                }
            ),
            kind: WarningKind::Deviation {
                score_pct: assessment.score,
                mean_deviation_pct: mean,
                threshold_pct: g.max_deviation_pct,
                params,
            },
        });
    }
    out
}

/// The pool of `make_pool` for the setup's target, regrouped into clusters for
/// [`Method::Cluster`].
fn pool_for(
    st: &Setup,
    n_traces: usize,
    opts: &BuildOptions,
    notes: &mut Vec<String>,
) -> Result<Pool, CycleError> {
    let mut pool = make_pool(
        &st.trips, &st.groups, &st.all, n_traces, opts, st.target, st.lo, st.hi, notes,
    )?;
    if opts.method == Method::Cluster {
        let k = opts.clusters.unwrap_or(st.groups.groups.len());
        notes.push(crate::cluster::regroup(
            &mut pool, &st.trips, n_traces, k, opts.seed,
        )?);
    }
    Ok(pool)
}

#[allow(clippy::too_many_arguments)]
fn make_pool(
    trips: &[MicroTrip],
    groups: &Groups,
    population: &[Cycle],
    n_traces: usize,
    opts: &BuildOptions,
    target: f64,
    lo: f64,
    hi: f64,
    notes: &mut Vec<String>,
) -> Result<Pool, CycleError> {
    let th = opts.stats.thresholds;
    let n_groups = groups.groups.len();
    let mut by_group = vec![Vec::new(); n_groups];
    let mut too_long = vec![0usize; n_groups];
    for (k, m) in trips.iter().enumerate() {
        if m.usable() {
            // A micro-trip longer than the longest accepted cycle can never be drawn.
            if m.duration_s > hi {
                too_long[m.group] += 1;
            } else {
                by_group[m.group].push(k as u32);
            }
        }
    }
    for (g, &n) in too_long.iter().enumerate() {
        if n > 0 {
            notes.push(format!(
                "group {g}: {n} usable micro-trip(s) last longer than the longest accepted cycle \
                 ({hi:.0} s) and are left out"
            ));
        }
    }
    let usable_time: f64 = by_group
        .iter()
        .flatten()
        .map(|&k| trips[k as usize].duration_s)
        .sum();
    let origin = format!("population ({n_traces} traces)");
    if usable_time <= 0.0 {
        return Err(CycleError::Degenerate {
            origin,
            message: format!(
                "no micro-trip starts and ends at rest and fits the target (a stop is speed below {} km/h for at \
                 least {} s): a trace without stops cannot be cut into pieces; lower the \
                 minimum stop time or add traces with stops",
                th.idle_speed_kmh, th.min_stop_s
            ),
        });
    }
    if usable_time < lo {
        return Err(CycleError::Degenerate {
            origin,
            message: format!(
                "the usable micro-trips last {usable_time:.0} s in total, shorter than the target \
                 {target:.0} s (−{:.0} % tolerance): give a shorter duration or more traces",
                opts.tolerance * 100.0
            ),
        });
    }
    // Shares of the population's time, over the groups that have something to draw.
    let mut share: Vec<f64> = groups
        .groups
        .iter()
        .enumerate()
        .map(|(g, gi)| {
            if by_group[g].is_empty() {
                0.0
            } else {
                gi.duration_s
            }
        })
        .collect();
    for (g, gi) in groups.groups.iter().enumerate() {
        if by_group[g].is_empty() && gi.microtrips > 0 {
            notes.push(format!(
                "group {g} ({:.1}–{:.1} km/h, {:.1} % of the time) has no usable micro-trip; the \
                 other groups share its time",
                gi.lo_kmh, gi.hi_kmh, gi.time_pct
            ));
        }
    }
    let s: f64 = share.iter().sum();
    share.iter_mut().for_each(|x| *x /= s);
    if by_group.iter().map(Vec::len).sum::<usize>() == 1 {
        notes.push(
            "the population has a single usable micro-trip: every candidate is that micro-trip"
                .into(),
        );
    }
    // Sparse SAFD per micro-trip.
    let grid: SafdGrid = opts.stats.safd.grid();
    let mut safd_off = Vec::with_capacity(trips.len() + 1);
    let mut safd_bin = Vec::new();
    let mut safd_sec = Vec::new();
    let mut dense = vec![0.0; grid.len()];
    let mut touched: Vec<usize> = Vec::new();
    for m in trips {
        safd_off.push(safd_bin.len() as u32);
        if let Some(c) = population.get(m.trace) {
            Sums::over(c, m.first_sample, m.last_sample, &th, &grid, |b, dt| {
                if dense[b] == 0.0 {
                    touched.push(b);
                }
                dense[b] += dt;
            });
        }
        touched.sort_unstable();
        for &b in &touched {
            safd_bin.push(b as u32);
            safd_sec.push(dense[b]);
            dense[b] = 0.0;
        }
        touched.clear();
    }
    safd_off.push(safd_bin.len() as u32);
    Ok(Pool {
        sums: trips.iter().map(|m| m.sums).collect(),
        by_group,
        share,
        dur: trips.iter().map(|m| m.duration_s).collect(),
        safd_off,
        safd_bin,
        safd_sec,
        target,
        lo,
        hi,
    })
}

/// Builds the candidate pool and scorer for a population and runs only the search (no joining):
/// the benchmark's entry point. Returns (candidates within tolerance, best search score).
pub fn search_only(population: &[Cycle], opts: &BuildOptions) -> Result<(usize, f64), CycleError> {
    let st = Setup::new(population, opts)?;
    let mut notes = Vec::new();
    let pool = pool_for(&st, population.len(), opts, &mut notes)?;
    let scorer = Scorer::new(&st.pop_stats, &opts.weights);
    let found = search(
        &pool,
        &scorer,
        opts.stats.safd.grid().len(),
        opts,
        &AtomicUsize::new(0),
    );
    let best = found.top.items.first().map_or(f64::NAN, |x| x.0);
    Ok((opts.candidates - found.rejected, best))
}

/// The best candidates among some candidate indices of a micro-trip search: what one task of a
/// distributed search finds. Candidate `i` is drawn from its own stream (`seed`, stream `i`),
/// so the parts of disjoint ranges, [`SearchPart::merge`]d, are exactly the search [`build`]
/// runs over all of them, and [`build_searched`] then picks the cycle `build` picks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchPart {
    /// The candidate index ranges searched, `[start, end)`, sorted.
    pub ranges: Vec<(usize, usize)>,
    /// Of those candidates, the ones that missed the target duration's tolerance.
    pub rejected: usize,
    /// The best (search score, candidate index) pairs, lowest score first, ties by lowest
    /// index; as many as `build` keeps (4 × `top`, or 4 × `rerank` with a late term).
    pub best: Vec<(f64, u64)>,
    /// At each of [`checkpoints`]`(candidates)`, the best search score among these ranges'
    /// indices below it.
    #[serde(default)]
    pub convergence: Vec<Checkpoint>,
}

impl SearchPart {
    /// Both parts as one: ranges joined, rejections added, the best of both kept (the same
    /// pairs whatever the order of merging).
    pub fn merge(self, other: SearchPart, opts: &BuildOptions) -> SearchPart {
        let keep = search_keep(opts);
        let mut top = Top::new(keep);
        for (s, i) in self.best.into_iter().chain(other.best) {
            top.offer(s, i);
        }
        let mut ranges = self.ranges;
        ranges.extend(other.ranges);
        ranges.sort_unstable();
        SearchPart {
            ranges,
            rejected: self.rejected + other.rejected,
            best: top.items,
            convergence: merge_logs(self.convergence, other.convergence),
        }
    }

    /// Whether the ranges cover `0..n` once each, with nothing missing or twice.
    pub fn covers(&self, n: usize) -> bool {
        let mut next = 0;
        for &(a, b) in &self.ranges {
            if a != next || b < a {
                return false;
            }
            next = b;
        }
        next == n
    }
}

/// Searches only the candidate indices `start..end` of the micro-trip search `build` would run
/// with `opts` on `population` (see [`SearchPart`]).
///
/// Errors: those of [`build`]'s set-up, the Markov method (its walks are not split here), and a
/// range past `opts.candidates`.
pub fn search_range(
    population: &[Cycle],
    opts: &BuildOptions,
    start: usize,
    end: usize,
) -> Result<SearchPart, CycleError> {
    if opts.method == Method::Markov {
        return Err(CycleError::Options {
            message: "only the micro-trip method's search can be split into ranges".into(),
        });
    }
    if start > end || end > opts.candidates {
        return Err(CycleError::Options {
            message: format!(
                "candidate range {start}..{end} is not within 0..{}",
                opts.candidates
            ),
        });
    }
    let st = Setup::new(population, opts)?;
    let mut notes = Vec::new();
    let pool = pool_for(&st, population.len(), opts, &mut notes)?;
    let scorer = Scorer::new(&st.pop_stats, &opts.weights);
    let (found, convergence) = search_logged(
        &pool,
        &scorer,
        opts.stats.safd.grid().len(),
        opts,
        start..end,
        &AtomicUsize::new(0),
    );
    Ok(SearchPart {
        ranges: vec![(start, end)],
        rejected: found.rejected,
        best: found.top.items,
        convergence,
    })
}

/// [`build`] from a search already run (the merged [`SearchPart`]s of every range): the same
/// joining of the best candidates, re-ranking, assessment and warnings, so the same result as
/// `build` when the part covers `0..opts.candidates`.
///
/// Errors: those of [`build`], and a part that does not cover every candidate exactly once.
pub fn build_searched(
    population: &[Cycle],
    opts: &BuildOptions,
    part: &SearchPart,
) -> Result<BuildResult, CycleError> {
    if opts.method == Method::Markov {
        return Err(CycleError::Options {
            message: "only the micro-trip method's search can be split into ranges".into(),
        });
    }
    if !part.covers(opts.candidates) {
        return Err(CycleError::Options {
            message: format!(
                "the search covers candidate ranges {:?}, not 0..{} once each",
                part.ranges, opts.candidates
            ),
        });
    }
    let mut top = Top::new(search_keep(opts));
    for &(s, i) in &part.best {
        top.offer(s, i);
    }
    let given = Searched {
        top,
        rejected: part.rejected,
    };
    build_with(
        population,
        opts,
        Some((given, part.convergence.clone())),
        &AtomicUsize::new(0),
    )
}

/// What one member of a population adds to the population's statistics: its sums (with its
/// stops and micro-trips), its SAFD seconds per bin, its samples and step range. Computed per
/// member anywhere, and reduced by [`reduce_partials`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemberPartial {
    /// Its additive sums.
    pub sums: Sums,
    /// SAFD bins (indices into the grid) with time in them, ascending.
    pub safd_bins: Vec<u32>,
    /// Seconds in each of those bins.
    pub safd_s: Vec<f64>,
    /// Seconds in each VSP bin (`crate::stats::VSP_BINS` of them).
    #[serde(default)]
    pub vsp_s: Vec<f64>,
    /// Number of samples.
    pub samples: usize,
    /// Shortest sampling step, s.
    pub step_min_s: f64,
    /// Longest sampling step, s.
    pub step_max_s: f64,
}

/// One member's part of [`population_stats`].
pub fn member_partial(c: &Cycle, opts: &StatsOptions) -> Result<MemberPartial, CycleError> {
    opts.validate()?;
    c.validate()?;
    let grid = opts.safd.grid();
    let mut dense = vec![0.0; grid.len()];
    let mut s = Sums::over(c, 0, c.len() - 1, &opts.thresholds, &grid, |b, dt| {
        dense[b] += dt
    });
    let cuts = crate::stats::cut(&c.time_s, &c.speed_mps, &opts.thresholds);
    s.stops = cuts.stops.len() as f64;
    s.microtrips = cuts.spans.len() as f64;
    let (step_min_s, step_max_s) = crate::stats::step_range(c);
    let mut vsp_s = vec![0.0; crate::stats::VSP_BINS];
    crate::stats::vsp_seconds(&c.time_s, &c.speed_mps, &mut vsp_s);
    let (mut safd_bins, mut safd_s) = (Vec::new(), Vec::new());
    for (b, &x) in dense.iter().enumerate() {
        if x != 0.0 {
            safd_bins.push(b as u32);
            safd_s.push(x);
        }
    }
    Ok(MemberPartial {
        sums: s,
        safd_bins,
        safd_s,
        vsp_s,
        samples: c.len(),
        step_min_s,
        step_max_s,
    })
}

/// The population's statistics from its members' parts, in the members' order: the sums (so
/// every statistic but the SAFD) are added exactly as [`population_stats`] adds them, bit for
/// bit; the SAFD seconds per bin are added member by member, not interval by interval, so the
/// SAFD differs from `population_stats`' by rounding only.
pub fn reduce_partials(
    parts: &[MemberPartial],
    opts: &StatsOptions,
) -> Result<CycleStats, CycleError> {
    opts.validate()?;
    if parts.is_empty() {
        return Err(CycleError::Options {
            message: "the population has no traces".into(),
        });
    }
    let grid = opts.safd.grid();
    let mut hist = vec![0.0; grid.len()];
    let mut total = Sums::ZERO;
    let mut vsp = vec![0.0; crate::stats::VSP_BINS];
    let (mut lo, mut hi, mut samples) = (f64::INFINITY, 0.0f64, 0);
    for (k, p) in parts.iter().enumerate() {
        total.add(&p.sums);
        for (acc, x) in vsp.iter_mut().zip(&p.vsp_s) {
            *acc += x;
        }
        for (&b, &x) in p.safd_bins.iter().zip(&p.safd_s) {
            let Some(h) = hist.get_mut(b as usize) else {
                return Err(CycleError::Options {
                    message: format!(
                        "member {k}: SAFD bin {b} is outside the grid of {} bins (computed with \
                         other SAFD bins?)",
                        grid.len()
                    ),
                });
            };
            *h += x;
        }
        lo = lo.min(p.step_min_s);
        hi = hi.max(p.step_max_s);
        samples += p.samples;
    }
    crate::stats::finish(
        format!("population ({} traces)", parts.len()),
        samples,
        (lo, hi),
        &total,
        crate::stats::Safd::from_seconds(opts.safd, &hist, total.duration_s),
        crate::stats::VspDistribution::from_seconds(&vsp, total.duration_s),
    )
}

/// Every statistic of each cycle against the population: one assessment per cycle.
pub fn compare(
    cycles: &[Cycle],
    population: &[Cycle],
    opts: &StatsOptions,
    weights: &Weights,
) -> Result<(CycleStats, Vec<(CycleStats, Assessment)>), CycleError> {
    let pop = population_stats(population, opts)?;
    let mut out = Vec::with_capacity(cycles.len());
    for c in cycles {
        let s = stats(c, opts)?;
        let a = assess(&s, &pop, weights);
        out.push((s, a));
    }
    Ok((pop, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Thresholds, KMH_PER_MPS};

    /// A pool of micro-trips of the given durations (s), one list per speed group, with the
    /// groups' shares of the target and the accepted range; no statistics (draws only).
    fn pool_of(groups: &[&[f64]], share: &[f64], target: f64, lo: f64, hi: f64) -> Pool {
        let dur: Vec<f64> = groups.iter().flat_map(|g| g.iter().copied()).collect();
        let mut by_group = Vec::new();
        let mut k = 0u32;
        for g in groups {
            by_group.push((k..k + g.len() as u32).collect());
            k += g.len() as u32;
        }
        Pool {
            sums: vec![Sums::ZERO; dur.len()],
            by_group,
            share: share.to_vec(),
            safd_off: vec![0; dur.len() + 1],
            safd_bin: Vec::new(),
            safd_sec: Vec::new(),
            dur,
            target,
            lo,
            hi,
        }
    }

    /// (accepted, total duration, chosen trips) of draws with seeds 0..n.
    fn draws(pool: &Pool, n: u64) -> Vec<(bool, f64, Vec<u32>)> {
        let mut sc = pool.scratch(0);
        (0..n)
            .map(|seed| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let ok = pool.draw(&mut rng, &mut sc);
                let total = sc.chosen.iter().map(|&t| pool.dur[t as usize]).sum();
                (ok, total, sc.chosen.clone())
            })
            .collect()
    }

    #[test]
    fn a_draw_is_accepted_exactly_when_its_duration_is_within_the_tolerance() {
        // 300 s ± 5 % from trips of 100, 150 and 400 s: 100 + 150 = 250 s and the 400 s trip
        // would pass 315 s, so no draw is accepted, and none takes a trip past 315 s.
        let pool = pool_of(&[&[100.0, 150.0, 400.0]], &[1.0], 300.0, 285.0, 315.0);
        for (ok, total, _) in draws(&pool, 64) {
            assert!(!ok && total <= 315.0, "{ok} {total}");
        }
        // A trip that lands exactly on the upper bound is taken: 100 + 200 = 300 s of 285–300.
        let pool = pool_of(&[&[100.0, 200.0]], &[1.0], 300.0, 285.0, 300.0);
        for (ok, total, _) in draws(&pool, 64) {
            assert!(ok && total == 300.0, "{ok} {total}");
        }
    }

    #[test]
    fn a_draw_stops_at_a_trip_too_long_once_within_the_tolerance() {
        // 290 s first, then the 100 s trip would pass 315 s: the draw stops at 290 s (within
        // 285–315) rather than looking for the 10 s trip; drawn 10 s first it ends at 300 s.
        let pool = pool_of(&[&[290.0, 100.0, 10.0]], &[1.0], 300.0, 285.0, 315.0);
        let all = draws(&pool, 200);
        assert!(all
            .iter()
            .all(|(ok, t, _)| *ok == (285.0..=315.0).contains(t)));
        assert!(
            all.iter().any(|(_, t, c)| *t == 290.0 && c == &[0]),
            "{all:?}"
        );
        assert!(all.iter().any(|(_, t, _)| *t == 300.0));
    }

    #[test]
    fn a_draw_fills_the_group_furthest_below_its_share_first() {
        // Shares 90 % and 10 % of 1000 s, trips of 100 s: group 0 is furthest below its share
        // (by seconds) until it holds 900 s; group 1's only trip comes last.
        let g0 = [100.0; 12];
        let pool = pool_of(&[&g0, &[100.0, 100.0]], &[0.9, 0.1], 1000.0, 950.0, 1050.0);
        for (ok, total, chosen) in draws(&pool, 16) {
            assert!(ok && total == 1000.0);
            let groups: Vec<bool> = chosen.iter().map(|&t| t >= 12).collect();
            assert_eq!(
                groups,
                [[false; 9].as_slice(), &[true]].concat(),
                "{chosen:?}"
            );
        }
    }

    /// A term that gives every cycle 1 Wh over 1 km (its value does not matter here).
    struct Flat;
    impl crate::PerKm for Flat {
        fn over(&self, _: &Cycle) -> Result<(f64, f64), String> {
            Ok((1.0, 1.0))
        }
    }

    #[test]
    fn more_candidates_are_joined_and_reranked_only_when_a_late_term_is_weighted() {
        // top 5, rerank 50: no external term and no VSP weight, 5; the VSP weighted, 50; an
        // external term weighted 0 (reported only), 5; weighted 1, 50. The search keeps four
        // times as many (repeats in another order are dropped when joined), or four times the
        // local search's starts when they are more: 30 starts, 120.
        let mut o = BuildOptions {
            top: 5,
            rerank: 50,
            starts: 30,
            ..BuildOptions::default()
        };
        assert_eq!((rerank_n(&o), search_keep(&o)), (5, 20));
        o.weights.set(crate::Param::Vsp, 1.0).unwrap();
        assert_eq!((rerank_n(&o), search_keep(&o)), (50, 200));
        o.weights.set(crate::Param::Vsp, 0.0).unwrap();
        let term = |weight: f64| crate::ExternalTerm {
            name: "flat".into(),
            unit: "Wh/km".into(),
            weight,
            eval: std::sync::Arc::new(Flat),
        };
        o.external = Some(term(0.0));
        assert_eq!(rerank_n(&o), 5);
        o.external = Some(term(1.0));
        assert_eq!(rerank_n(&o), 50);
        o.external = None;
        for (method, keep) in [
            (Method::Local, 120),
            (Method::Anneal, 120),
            (Method::Random, 20),
            (Method::Cluster, 20),
        ] {
            o.method = method;
            assert_eq!(search_keep(&o), keep, "{method:?}");
        }
        // A top of 0 still ranks one.
        o.top = 0;
        o.method = Method::Random;
        assert_eq!(rerank_n(&o), 1);
    }

    #[test]
    fn a_duration_tolerance_is_a_fraction_between_0_and_1() {
        for bad in [0.0, -0.1, 1.0, 1.5, f64::NAN, f64::INFINITY] {
            let o = BuildOptions {
                tolerance: bad,
                ..BuildOptions::default()
            };
            assert!(check_options(&o).is_err(), "{bad}");
        }
        for good in [0.001, 0.05, 0.999] {
            let o = BuildOptions {
                tolerance: good,
                ..BuildOptions::default()
            };
            assert!(check_options(&o).is_ok(), "{good}");
        }
    }

    #[test]
    fn each_option_s_bound_is_checked_by_itself() {
        let with = |f: &dyn Fn(&mut BuildOptions)| {
            let mut o = BuildOptions::default();
            f(&mut o);
            check_options(&o).map_err(|e| e.to_string())
        };
        // Target duration: positive and finite.
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = with(&|o| o.duration_s = Some(bad)).unwrap_err();
            assert!(e.contains("target duration"), "{bad}: {e}");
        }
        assert!(with(&|o| o.duration_s = Some(1.0)).is_ok());
        // The smallest group share that must be in the cycle: 0–100 % inclusive.
        for bad in [-0.1, 100.1, f64::NAN, f64::INFINITY] {
            let e = with(&|o| o.gates.min_group_share_pct = bad).unwrap_err();
            assert!(e.contains("minimum group share"), "{bad}: {e}");
        }
        for good in [0.0, 100.0] {
            assert!(
                with(&|o| o.gates.min_group_share_pct = good).is_ok(),
                "{good}"
            );
        }
        // The deviation threshold: positive and finite.
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            let e = with(&|o| o.gates.max_deviation_pct = bad).unwrap_err();
            assert!(e.contains("deviation threshold"), "{bad}: {e}");
        }
        assert!(with(&|o| o.gates.max_deviation_pct = 0.5).is_ok());
        // No candidates is fine when whole cycles are offered.
        assert!(with(&|o| o.candidates = 0).is_err());
        let offered = Cycle::load("udds").unwrap();
        assert!(with(&|o| {
            o.candidates = 0;
            o.offered = vec![offered.clone()];
        })
        .is_ok());
        // A local search needs a start; clusters at least one.
        assert!(with(&|o| {
            o.method = Method::Local;
            o.starts = 0;
        })
        .is_err());
        assert!(with(&|o| o.starts = 0).is_ok());
        assert!(with(&|o| o.clusters = Some(0)).is_err());
        assert!(with(&|o| o.clusters = Some(1)).is_ok());
    }

    #[test]
    fn the_search_ranks_every_candidate_of_its_range_once() {
        // 5 000 candidates are three chunks of 2 048. Against one candidate at a time in index
        // order (each from its own stream): the same kept best (score, index) pairs, the same
        // rejected count and every candidate counted as done, for the whole range and for
        // ranges that start inside a chunk; the logged search's checkpoints hold the best of
        // the range's candidates below each.
        let pop: Vec<Cycle> = ["udds", "kathmandu", "wltc2", "hwfet"]
            .iter()
            .map(|n| Cycle::load(n).unwrap())
            .collect();
        let n = 5_000;
        let opts = BuildOptions {
            candidates: n,
            tolerance: 0.01,
            top: 3,
            ..BuildOptions::default()
        };
        let st = Setup::new(&pop, &opts).unwrap();
        let pool = pool_for(&st, pop.len(), &opts, &mut Vec::new()).unwrap();
        let scorer = Scorer::new(&st.pop_stats, &opts.weights);
        let bins = opts.stats.safd.grid().len();
        let keep = search_keep(&opts);
        let base = ChaCha8Rng::seed_from_u64(opts.seed);
        let mut sc = pool.scratch(bins);
        let mut scored: Vec<(f64, u64)> = Vec::new();
        let mut rejected_at = Vec::new();
        for i in 0..n as u64 {
            if pool.draw(&mut stream(&base, i), &mut sc) {
                scored.push((pool.score(&scorer, &mut sc), i));
            } else {
                rejected_at.push(i);
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert!(
            rejected_at.len() > 100 && scored.len() > 100,
            "{}",
            rejected_at.len()
        );
        // The benchmark's entry point: candidates within the tolerance and the best score.
        assert_eq!(
            search_only(&pop, &opts).unwrap(),
            (scored.len(), scored[0].0)
        );
        // Two parts of a distributed search, merged: the whole range's.
        let a = search_range(&pop, &opts, 0, 2_500).unwrap();
        let b = search_range(&pop, &opts, 2_500, n).unwrap();
        let whole = b.merge(a, &opts);
        assert!(whole.covers(n));
        assert_eq!(whole.rejected, rejected_at.len());
        assert_eq!(whole.best, scored[..keep].to_vec());
        // An empty range is a part with nothing in it; a reversed or too long one an error.
        let empty = search_range(&pop, &opts, 100, 100).unwrap();
        assert_eq!((empty.rejected, empty.best.len()), (0, 0));
        assert!(search_range(&pop, &opts, 200, 100).is_err());
        assert!(search_range(&pop, &opts, 0, n + 1).is_err());
        for range in [0..n, 1_000..n, 2_047..4_100] {
            let within = |i: u64| range.contains(&(i as usize));
            let want: Vec<(f64, u64)> = scored
                .iter()
                .copied()
                .filter(|&(_, i)| within(i))
                .take(keep)
                .collect();
            let want_rejected = rejected_at.iter().filter(|&&i| within(i)).count();
            let done = AtomicUsize::new(0);
            let got = search_in(&pool, &scorer, bins, &opts, range.clone(), &done);
            assert_eq!(got.top.items, want, "{range:?}");
            assert_eq!(got.rejected, want_rejected, "{range:?}");
            assert_eq!(done.load(Ordering::Relaxed), range.len(), "{range:?}");
            let (logged, log) = search_logged(&pool, &scorer, bins, &opts, range.clone(), &done);
            assert_eq!(logged.top.items, want, "{range:?}");
            assert_eq!(logged.rejected, want_rejected, "{range:?}");
            assert!(!log.is_empty());
            for c in &log {
                let best = scored
                    .iter()
                    .find(|&&(_, i)| within(i) && (i as usize) < c.candidates)
                    .map(|x| x.0);
                assert_eq!(c.best_search_score, best, "{range:?} at {}", c.candidates);
            }
        }
    }

    #[test]
    fn two_ranges_logs_merge_to_the_lower_best_at_each_checkpoint() {
        let log = |v: &[(usize, Option<f64>)]| -> Vec<Checkpoint> {
            v.iter()
                .map(|&(candidates, best_search_score)| Checkpoint {
                    candidates,
                    best_search_score,
                })
                .collect()
        };
        let a = log(&[(10, Some(5.0)), (20, Some(3.0)), (30, None)]);
        let b = log(&[(10, Some(4.0)), (20, None), (30, Some(7.0))]);
        assert_eq!(
            merge_logs(a.clone(), b.clone()),
            log(&[(10, Some(4.0)), (20, Some(3.0)), (30, Some(7.0))])
        );
        assert_eq!(merge_logs(Vec::new(), b.clone()), b);
        assert_eq!(merge_logs(a.clone(), Vec::new()), a);
        // Logs of different checkpoints (other options) are not mixed: the first is kept.
        assert_eq!(merge_logs(a.clone(), b[..2].to_vec()), a);
    }

    #[test]
    fn a_snippet_goes_to_the_group_its_average_speed_falls_in() {
        // Groups [0, 20), [20, 40), [40, 60] km/h: 10 km/h (2.78 m/s) in 0, 25 km/h in 1,
        // exactly 40 km/h in 2 (each group is closed below), 70 km/h (past the range) in 2.
        let info = |group: usize| crate::microtrip::GroupInfo {
            group,
            lo_kmh: 20.0 * group as f64,
            hi_kmh: 20.0 * (group + 1) as f64,
            microtrips: 1,
            usable: 1,
            duration_s: 1.0,
            time_pct: 100.0 / 3.0,
        };
        let groups = Groups {
            edges_kmh: vec![0.0, 20.0, 40.0, 60.0],
            groups: (0..3).map(info).collect(),
        };
        for (kmh, want) in [
            (10.0, 0),
            (25.0, 1),
            (40.0, 2),
            (39.9, 1),
            (70.0, 2),
            (0.0, 0),
        ] {
            assert_eq!(group_of(&groups, kmh / KMH_PER_MPS), want, "{kmh} km/h");
        }
    }

    /// A trace at 1 Hz from speeds in m/s.
    fn at_1hz(name: &str, v: &[f64]) -> Cycle {
        Cycle::new(name, (0..v.len()).map(|i| i as f64).collect(), v.to_vec()).unwrap()
    }

    #[test]
    fn each_trace_with_undrawable_micro_trips_gets_a_note_saying_why() {
        // "moving": starts at 5 m/s, stops 3 s, drives again and stops: two micro-trips, the
        // first starting moving. "never stops": one micro-trip, no stop. "clean": from rest to
        // rest, both usable, no note.
        let pop = vec![
            at_1hz(
                "moving",
                &[
                    5.0, 5.0, 5.0, 0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 0.0, 0.0, 0.0,
                ],
            ),
            at_1hz("never stops", &[5.0, 5.0, 5.0, 5.0, 5.0]),
            at_1hz(
                "clean",
                &[0.0, 0.0, 0.0, 5.0, 5.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
            ),
        ];
        let th = Thresholds::default();
        let trips = split_population(&pop, &th).unwrap();
        let notes = usable_notes(&pop, &trips, &th);
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(
            notes[0].starts_with("moving: 1 of 2 micro-trips usable (it starts or ends moving)"),
            "{notes:?}"
        );
        assert!(
            notes[1].starts_with(&format!(
                "never stops: 0 of 1 micro-trips usable (no stop (speed below {} km/h for at \
                 least {} s))",
                th.idle_speed_kmh, th.min_stop_s
            )),
            "{notes:?}"
        );
    }

    #[test]
    fn a_snippet_is_listed_with_its_logged_trace_samples_and_times() {
        // Two traces; cycle 2 is the ramped piece of trace 1's micro-trip 0. Listed, that
        // micro-trip takes trace 1's samples 0–3 and times 0–3 s, and keeps its own duration
        // (the ramps); trace 0's micro-trip and a snippet of no known piece are left as they are.
        let pop = vec![
            at_1hz("a", &[0.0, 0.0, 5.0, 5.0, 0.0, 0.0, 0.0]),
            at_1hz("b", &[5.0, 5.0, 0.0, 0.0, 0.0]),
        ];
        let trips = split_population(&pop, &Thresholds::default()).unwrap();
        let logged_b = trips.iter().find(|m| m.trace == 1).unwrap().clone();
        let mut snippet = logged_b.clone();
        snippet.trace = 2;
        snippet.first_sample = 0;
        snippet.last_sample = 9;
        snippet.start_s = 0.0;
        snippet.end_s = 9.0;
        snippet.duration_s = 9.0;
        let mut stray = snippet.clone();
        stray.trace = 3;
        let mut all = trips.clone();
        all.push(snippet);
        all.push(stray.clone());
        let listed = as_logged(all, 2, &[1]);
        assert_eq!(listed[..trips.len()], trips[..]);
        let s = &listed[trips.len()];
        assert_eq!(s.trace, 1);
        assert_eq!(
            (s.first_sample, s.last_sample),
            (logged_b.first_sample, logged_b.last_sample)
        );
        assert_eq!((s.start_s, s.end_s), (logged_b.start_s, logged_b.end_s));
        assert_eq!(s.duration_s, 9.0);
        assert_eq!(listed[trips.len() + 1], stray);
    }

    #[test]
    fn a_population_shorter_than_the_shortest_default_target_is_warned_of() {
        // Usable micro-trips of 1 200 s and more leave the default target alone; here there
        // are a few seconds, so the target is all of them and the result says so.
        let pop = vec![at_1hz("short", &[0.0, 0.0, 0.0, 5.0, 5.0, 0.0, 0.0, 0.0])];
        let r = build(
            &pop,
            &BuildOptions {
                candidates: 10,
                ..BuildOptions::default()
            },
        )
        .unwrap();
        assert!(
            r.warnings
                .iter()
                .any(|w| matches!(w.kind, WarningKind::ShortPopulation { .. })),
            "{:?}",
            r.warnings
        );
        let long = build(&[Cycle::load("udds").unwrap()], &BuildOptions::default()).unwrap();
        assert!(!long
            .warnings
            .iter()
            .any(|w| matches!(w.kind, WarningKind::ShortPopulation { .. })));
    }

    #[test]
    fn with_no_candidates_only_the_offered_cycles_are_ranked() {
        let pop = vec![
            Cycle::load("udds").unwrap(),
            Cycle::load("kathmandu").unwrap(),
        ];
        for method in [Method::Random, Method::Markov] {
            let o = BuildOptions {
                candidates: 0,
                offered: vec![Cycle::load("wltc2").unwrap()],
                method,
                ..BuildOptions::default()
            };
            let r = build(&pop, &o).unwrap();
            assert_eq!(r.ranked.len(), 1, "{method:?}");
            assert_eq!(r.candidates_generated, 0, "{method:?}");
            assert!(r.markov.is_none(), "{method:?}");
            assert!(r.convergence.is_empty(), "{method:?}");
        }
    }

    #[test]
    fn local_methods_redraw_their_starts_too() {
        let mut o = BuildOptions {
            top: 5,
            starts: 30,
            ..BuildOptions::default()
        };
        for (method, n) in [
            (Method::Local, 30),
            (Method::Anneal, 30),
            (Method::Random, 5),
            (Method::Cluster, 5),
        ] {
            o.method = method;
            assert_eq!(redraw_limit(&o), n, "{method:?}");
        }
        o.starts = 2;
        o.method = Method::Local;
        assert_eq!(redraw_limit(&o), 5);
    }

    /// A term of a cycle's seconds per km (its idle shows in it): varies from cycle to cycle.
    struct SecondsPerKm;
    impl crate::PerKm for SecondsPerKm {
        fn over(&self, c: &Cycle) -> Result<(f64, f64), String> {
            Ok((c.duration_s(), c.distance_m() / 1000.0))
        }
    }

    #[test]
    fn the_external_term_is_added_to_each_ranked_score_and_ranks_count_from_one() {
        let pop = vec![
            Cycle::load("udds").unwrap(),
            Cycle::load("kathmandu").unwrap(),
        ];
        let o = BuildOptions {
            candidates: 300,
            top: 4,
            external: Some(crate::ExternalTerm {
                name: "s_per_km".into(),
                unit: "s/km".into(),
                weight: 2.0,
                eval: std::sync::Arc::new(SecondsPerKm),
            }),
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let row = r.external.as_ref().unwrap();
        // The chosen cycle's: its weighted deviation, 2 × |c − p| / p × 100, on top of its
        // assessment's score.
        let dev = (row.candidate - row.population) / row.population * 100.0;
        assert!((row.weighted_pct - 2.0 * dev.abs()).abs() < 1e-9);
        assert!(row.weighted_pct > 0.1, "{}", row.weighted_pct);
        assert!((r.ranked[0].score - (r.assessment.score + row.weighted_pct)).abs() < 1e-9);
        let ranks: Vec<usize> = r.ranked.iter().map(|x| x.rank).collect();
        assert_eq!(ranks, (1..=r.ranked.len()).collect::<Vec<_>>());
        assert!(r.ranked.len() > 1);
        assert!(r.ranked.windows(2).all(|w| w[0].score <= w[1].score));
    }

    #[test]
    fn an_offered_cycle_s_own_micro_trips_fill_the_population_s_groups() {
        // UDDS and HWFET in three speed groups: HWFET's one micro-trip is the fast group, the
        // urban ones the others. Offered alone, UDDS leaves the fast group out; HWFET leaves out
        // the groups UDDS fills; the two joined leave out none.
        let udds = Cycle::load("udds").unwrap();
        let hwfet = Cycle::load("hwfet").unwrap();
        let pop = vec![udds.clone(), hwfet.clone()];
        let mut t = udds.time_s.clone();
        let mut v = udds.speed_mps.clone();
        let t_end = t[t.len() - 1];
        t.extend(hwfet.time_s.iter().skip(1).map(|x| x + t_end));
        v.extend(hwfet.speed_mps.iter().skip(1));
        let both = Cycle::new("both", t, v).unwrap();
        let missing = |offered: &Cycle| -> Vec<usize> {
            let o = BuildOptions {
                candidates: 0,
                offered: vec![offered.clone()],
                ..BuildOptions::default()
            };
            build(&pop, &o)
                .unwrap()
                .warnings
                .iter()
                .filter_map(|w| match w.kind {
                    WarningKind::MissingGroup { group, .. } => Some(group),
                    _ => None,
                })
                .collect()
        };
        assert_eq!(missing(&both), Vec::<usize>::new());
        assert_eq!(missing(&udds), vec![2]);
        let without_urban = missing(&hwfet);
        assert!(
            !without_urban.is_empty() && !without_urban.contains(&2),
            "{without_urban:?}"
        );
    }

    #[test]
    fn an_empty_speed_group_is_never_missing() {
        // Micro-trips at about 5 and 25 m/s in three fixed groups: the middle one holds none
        // (0 % of the time), so even with no smallest share (0 %) it is not reported missing.
        let trip = |v: f64| [0.0, 0.0, 0.0, v, v, v, v, 0.0, 0.0, 0.0];
        let pop = vec![
            at_1hz("slow", &[trip(5.0), trip(5.0)].concat()),
            at_1hz("fast", &trip(25.0)),
        ];
        let joined = at_1hz("joined", &[trip(5.0), trip(25.0)].concat());
        let mut o = BuildOptions {
            candidates: 0,
            offered: vec![joined],
            duration_s: Some(20.0),
            ..BuildOptions::default()
        };
        o.gates.min_group_share_pct = 0.0;
        let r = build(&pop, &o).unwrap();
        assert_eq!(r.groups.groups[1].time_pct, 0.0);
        assert!(
            !r.warnings
                .iter()
                .any(|w| matches!(w.kind, WarningKind::MissingGroup { .. })),
            "{:?}",
            r.warnings
        );
        // Nor noted, when drawing from the groups, as a group without usable micro-trips:
        // it has none at all.
        o.candidates = 20;
        let r = build(&pop, &o).unwrap();
        assert!(
            !r.notes
                .iter()
                .any(|n| n.contains("has no usable micro-trip")),
            "{:?}",
            r.notes
        );
    }

    #[test]
    fn the_deviation_warning_names_exactly_the_scored_statistics_over_its_threshold() {
        // HWFET offered for an urban population deviates on most statistics; the warning
        // lists those with a weight whose own |deviation| is over the threshold, and no
        // statistic reported only (weight 0), however far off.
        let pop = vec![
            Cycle::load("udds").unwrap(),
            Cycle::load("kathmandu").unwrap(),
        ];
        let o = BuildOptions {
            candidates: 0,
            offered: vec![Cycle::load("hwfet").unwrap()],
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let th = o.gates.max_deviation_pct;
        let listed = r
            .warnings
            .iter()
            .find_map(|w| match &w.kind {
                WarningKind::Deviation { params, .. } => Some(params.clone()),
                _ => None,
            })
            .expect("a deviation warning");
        let want: Vec<String> = r
            .assessment
            .rows
            .iter()
            .filter(|x| x.weight > 0.0 && x.deviation_pct.abs() > th)
            .map(|x| x.param.name().to_string())
            .collect();
        assert_eq!(listed, want);
        let unscored_far = r
            .assessment
            .rows
            .iter()
            .filter(|x| x.weight == 0.0 && x.deviation_pct.abs() > th)
            .count();
        assert!(unscored_far > 0 && want.len() > 2, "{want:?}");
    }

    #[test]
    fn usable_micro_trips_longer_than_the_longest_cycle_are_left_out_with_a_note() {
        // A 20 s target ±5 % takes at most 21 s; of the slow trace's micro-trips (10 s each)
        // none is too long, the long trace's one of 3 + 30 + 3 s is, and the note counts it.
        let trip = |v: f64, n: usize| [vec![0.0; 3], vec![v; n], vec![0.0; 3]].concat();
        let pop = vec![
            at_1hz("slow", &[trip(5.0, 4), trip(5.0, 4), trip(5.0, 4)].concat()),
            at_1hz("long", &trip(5.0, 30)),
        ];
        let o = BuildOptions {
            candidates: 50,
            duration_s: Some(20.0),
            grouping: Grouping::Fixed { groups: 1 },
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let notes: Vec<&String> = r
            .notes
            .iter()
            .filter(|n| n.contains("longer than"))
            .collect();
        assert_eq!(notes.len(), 1, "{:?}", r.notes);
        assert!(
            notes[0].starts_with(
                "group 0: 1 usable micro-trip(s) last longer than the longest \
                                  accepted cycle (21 s)"
            ),
            "{notes:?}"
        );
        let short = BuildOptions {
            duration_s: Some(40.0),
            ..o
        };
        let r = build(&pop, &short).unwrap();
        assert!(
            !r.notes.iter().any(|n| n.contains("longer than")),
            "{:?}",
            r.notes
        );
    }

    #[test]
    fn parts_cover_a_range_when_they_follow_on_from_zero() {
        let part = |ranges: &[(usize, usize)]| SearchPart {
            ranges: ranges.to_vec(),
            rejected: 0,
            best: Vec::new(),
            convergence: Vec::new(),
        };
        assert!(part(&[(0, 10), (10, 20)]).covers(20));
        // An empty part anywhere is harmless.
        assert!(part(&[(0, 10), (10, 10), (10, 20)]).covers(20));
        assert!(!part(&[(0, 10), (10, 20)]).covers(21));
        assert!(!part(&[(0, 10), (9, 20)]).covers(20));
        assert!(!part(&[(0, 10), (11, 20)]).covers(20));
        assert!(!part(&[(1, 20)]).covers(20));
        assert!(!part(&[(0, 10), (10, 5), (5, 20)]).covers(20));
    }

    #[test]
    fn a_group_with_micro_trips_but_none_usable_is_noted_and_shares_its_time() {
        // Two groups: slow trips from rest to rest, and one fast trip that starts moving (not
        // usable): the fast group is noted, the slow one is not.
        let trip = |v: f64| [vec![0.0; 3], vec![v; 4], vec![0.0; 3]].concat();
        let pop = vec![
            at_1hz("slow", &[trip(5.0), trip(5.0), trip(5.0)].concat()),
            at_1hz("fast", &[vec![25.0; 4], vec![0.0; 3]].concat()),
        ];
        let o = BuildOptions {
            candidates: 50,
            duration_s: Some(20.0),
            grouping: Grouping::Fixed { groups: 2 },
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let noted: Vec<&String> = r
            .notes
            .iter()
            .filter(|n| n.contains("has no usable micro-trip"))
            .collect();
        assert_eq!(noted.len(), 1, "{:?}", r.notes);
        assert!(noted[0].starts_with("group 1 ("), "{noted:?}");
    }

    #[test]
    fn a_method_s_name_is_its_command_line_and_json_name() {
        let all = [
            (Method::Random, "random"),
            (Method::Local, "local"),
            (Method::Anneal, "anneal"),
            (Method::Cluster, "cluster"),
            (Method::Markov, "markov"),
        ];
        for (m, want) in all {
            assert_eq!(m.name(), want);
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{want}\""));
        }
    }

    /// A 1 Hz trace of micro-trips: each is 10 s idle, a 1 m/s² ramp to `peak` m/s, `cruise` s
    /// at that speed and a 1 m/s² ramp down to 0: 10 + 2·peak + cruise seconds.
    fn trace(name: &str, trips: &[(u32, u32)]) -> Cycle {
        let mut v = vec![0.0];
        for &(peak, cruise) in trips {
            v.extend(std::iter::repeat_n(0.0, 10));
            v.extend((1..=peak).map(f64::from));
            v.extend(std::iter::repeat_n(f64::from(peak), cruise as usize));
            v.extend((0..peak).rev().map(f64::from));
        }
        let t = (0..v.len()).map(|i| i as f64).collect();
        Cycle::new(name, t, v).unwrap()
    }

    const SLOW: (u32, u32) = (5, 20); // 40 s, 125 m: 11.25 km/h
    const MEDIUM: (u32, u32) = (14, 40); // 78 s, 756 m: 34.9 km/h
    const FAST: (u32, u32) = (25, 60); // 120 s, 2125 m: 63.75 km/h

    fn mixed() -> Cycle {
        let mut trips = Vec::new();
        for k in 0..15 {
            trips.push(SLOW);
            if k % 3 == 0 {
                trips.push(FAST);
            }
            if k % 3 != 2 {
                trips.push(MEDIUM);
            }
        }
        trace("mixed", &trips)
    }

    #[test]
    fn synthetic_microtrips_are_what_they_were_made_of() {
        let c = mixed();
        let m = crate::split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert_eq!(m.len(), 30);
        let slow = m.iter().find(|m| m.duration_s == 40.0).unwrap();
        assert!((slow.distance_m - 125.0).abs() < 1e-9);
        assert!((slow.avg_speed_mps * KMH_PER_MPS - 11.25).abs() < 1e-9);
    }

    /// 15 slow (600 s), 10 medium (780 s) and 5 fast (600 s) micro-trips: groups of 30.3 %,
    /// 39.4 % and 30.3 % of the 1980 s. Fixed groups over 11.25–63.75 km/h have edges 28.75 and
    /// 46.25 km/h, one speed per group. A 990 s candidate needs ~300 s slow, ~390 s medium and
    /// ~300 s fast; each group must be within one of its micro-trips of that.
    #[test]
    fn every_group_appears_in_proportion() {
        let pop = [mixed()];
        let o = BuildOptions {
            duration_s: Some(990.0),
            candidates: 500,
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let pct: Vec<f64> = r.groups.groups.iter().map(|g| g.time_pct).collect();
        assert!((pct[0] - 600.0 / 19.8).abs() < 1e-9, "{pct:?}");
        assert!((pct[1] - 780.0 / 19.8).abs() < 1e-9);
        assert_eq!(r.ranked.len(), 10);
        for c in &r.ranked {
            let mut t = [0.0; 3];
            for &k in &c.microtrips {
                t[r.microtrips[k].group] += r.microtrips[k].duration_s;
            }
            let total: f64 = t.iter().sum();
            assert!((total - 990.0).abs() <= 990.0 * 0.05, "{total}");
            for (g, trip_s) in [(0, 40.0), (1, 78.0), (2, 120.0)] {
                let want = total * pct[g] / 100.0;
                assert!(
                    (t[g] - want).abs() <= trip_s,
                    "group {g}: {} vs {want}",
                    t[g]
                );
            }
        }
    }

    #[test]
    fn same_seed_same_cycle_whatever_the_threads() {
        let pop = [
            Cycle::load("kathmandu").unwrap(),
            Cycle::load("udds").unwrap(),
            mixed(),
        ];
        let o = BuildOptions {
            duration_s: Some(1200.0),
            candidates: 3000,
            seed: 42,
            ..BuildOptions::default()
        };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| build(&pop, &o).unwrap())
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.cycle, b.cycle);
        assert_eq!(a.ranked, b.ranked);
        let c = build(
            &pop,
            &BuildOptions {
                seed: 43,
                ..o.clone()
            },
        )
        .unwrap();
        assert_ne!(a.ranked, c.ranked);
    }

    /// Population A, B and AB (A then B): its sums are 2·(A + B), so every ratio statistic of
    /// AB equals the population's and AB scores 0 (stops per km and the maxima, which weigh 0 by
    /// default, aside). Offered beside A, B and the bundled udds, AB ranks first.
    #[test]
    fn the_population_s_most_typical_trip_scores_best_when_offered() {
        let a = trace("A", &[SLOW, MEDIUM, SLOW]);
        let b = trace("B", &[FAST, FAST]);
        let ma = crate::split_microtrips(&a, 0, &Thresholds::default()).unwrap();
        let mb = crate::split_microtrips(&b, 1, &Thresholds::default()).unwrap();
        let ab_pop = [a.clone(), b.clone()];
        let refs: Vec<&MicroTrip> = ma.iter().chain(&mb).collect();
        let ab = join("AB", &ab_pop, &refs).unwrap();
        assert_eq!(ab.duration_s(), a.duration_s() + b.duration_s());
        let pop = [a.clone(), b.clone(), ab.clone()];
        let o = BuildOptions {
            candidates: 0,
            offered: vec![a, Cycle::load("udds").unwrap(), b, ab],
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        assert_eq!(r.ranked[0].source, Source::Offered { name: "AB".into() });
        assert!(r.ranked[0].score < 1e-9, "{}", r.ranked[0].score);
        assert!(r.ranked[1].score > 1.0);
        assert_eq!(r.assessment.score, r.ranked[0].score);
    }

    /// The search split into uneven ranges, searched in any order and merged in any order,
    /// gives `build`'s cycle and ranking exactly; a part missing a range is refused.
    #[test]
    fn a_search_split_into_ranges_and_merged_is_build_s_search() {
        let pop = [
            Cycle::load("kathmandu").unwrap(),
            Cycle::load("udds").unwrap(),
            mixed(),
        ];
        let o = BuildOptions {
            duration_s: Some(1200.0),
            candidates: 5000,
            seed: 7,
            ..BuildOptions::default()
        };
        let whole = build(&pop, &o).unwrap();
        let cuts = [0, 1, 2047, 2048, 3333, 5000];
        let mut parts: Vec<SearchPart> = cuts
            .windows(2)
            .map(|w| search_range(&pop, &o, w[0], w[1]).unwrap())
            .collect();
        parts.reverse();
        let merged = parts.iter().cloned().reduce(|a, b| a.merge(b, &o)).unwrap();
        assert!(merged.covers(5000));
        assert_eq!(merged.rejected, whole.candidates_rejected);
        let split = build_searched(&pop, &o, &merged).unwrap();
        assert_eq!(split.cycle, whole.cycle);
        assert_eq!(split.ranked, whole.ranked);
        assert_eq!(split.assessment, whole.assessment);
        assert_eq!(split.warnings, whole.warnings);
        // A lost task (one range missing) or one counted twice is an error, not another cycle.
        let short = parts[1..]
            .iter()
            .cloned()
            .reduce(|a, b| a.merge(b, &o))
            .unwrap();
        assert!(build_searched(&pop, &o, &short).is_err());
        let twice = merged.clone().merge(parts[0].clone(), &o);
        assert!(!twice.covers(5000));
        assert!(search_range(&pop, &o, 10, 5001).is_err());
    }

    /// Per-member parts reduced: every statistic but the SAFD bit for bit as
    /// `population_stats`, the SAFD within rounding.
    #[test]
    fn member_partials_reduce_to_the_population_s_statistics() {
        let pop = [
            Cycle::load("kathmandu").unwrap(),
            Cycle::load("udds").unwrap(),
            mixed(),
        ];
        let so = StatsOptions::default();
        let want = population_stats(&pop, &so).unwrap();
        let parts: Vec<MemberPartial> = pop
            .iter()
            .map(|c| member_partial(c, &so).unwrap())
            .collect();
        let got = reduce_partials(&parts, &so).unwrap();
        for p in crate::Param::ALL {
            if p != crate::Param::Safd {
                assert_eq!(got.value(p).to_bits(), want.value(p).to_bits(), "{p:?}");
            }
        }
        assert_eq!(got.samples, want.samples);
        assert_eq!(got.name, want.name);
        assert_eq!(got.safd.time_pct.len(), want.safd.time_pct.len());
        for (a, b) in got.safd.time_pct.iter().zip(&want.safd.time_pct) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        }
        // The VSP distribution likewise (a distribution: no scalar value above).
        assert_eq!(got.vsp.time_pct.len(), want.vsp.time_pct.len());
        assert!(want.vsp.time_pct.iter().filter(|&&x| x > 0.0).count() > 10);
        for (a, b) in got.vsp.time_pct.iter().zip(&want.vsp.time_pct) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "VSP {a} vs {b}");
        }
        assert!(reduce_partials(&[], &so).is_err());
    }

    #[test]
    fn kathmandu_alone_rebuilds_its_own_six_microtrips() {
        let pop = [Cycle::load("kathmandu").unwrap()];
        let r = build(
            &pop,
            &BuildOptions {
                candidates: 200,
                ..Default::default()
            },
        )
        .unwrap();
        // Target = the only trace's duration; the six micro-trips add up to exactly 1406 s.
        assert_eq!(r.target_duration_s, 1406.0);
        let mut used = r.ranked[0].microtrips.clone();
        used.sort_unstable();
        assert_eq!(used, [0, 1, 2, 3, 4, 5]);
        assert_eq!(r.cycle.duration_s(), 1406.0);
        assert_eq!(r.cycle.time_s[0], 0.0);
        // In another order the five seams take the earlier micro-trip's last speed (< 1 km/h)
        // for the later one's first: each moves one 0.5 s interval's mean speed by less than
        // 0.5 km/h, < 0.07 m, so < 0.35 m in all.
        let dd = (r.cycle.distance_m() - pop[0].distance_m()).abs();
        assert!(dd < 0.35, "{dd}");
    }

    #[test]
    fn degenerate_populations_say_why() {
        let o = BuildOptions::default();
        let idle = Cycle::new("idle", (0..60).map(f64::from).collect(), vec![0.1; 60]).unwrap();
        let m = build(&[idle], &o).unwrap_err().to_string();
        assert!(m.contains("never moves"), "{m}");
        let cruise = Cycle::new(
            "cruise",
            (0..60).map(f64::from).collect(),
            (0..60).map(|i| 10.0 + f64::from(i % 7)).collect(),
        )
        .unwrap();
        let plain = BuildOptions::default();
        let m = build(std::slice::from_ref(&cruise), &plain)
            .unwrap_err()
            .to_string();
        assert!(m.contains("no micro-trip starts and ends at rest"), "{m}");
        // With snippets the cruise, ramped at both ends, is the cycle: it starts and ends at
        // rest and holds every logged sample.
        let r = build(
            std::slice::from_ref(&cruise),
            &BuildOptions {
                candidates: 10,
                snippets: true,
                ..BuildOptions::default()
            },
        )
        .unwrap();
        assert_eq!(r.cycle.speed_mps[0], 0.0);
        assert_eq!(*r.cycle.speed_mps.last().unwrap(), 0.0);
        assert!(r.cycle.len() > cruise.len());
        assert!(
            r.notes.iter().any(|n| n.contains("snippets")),
            "{:?}",
            r.notes
        );
        let k = Cycle::load("kathmandu").unwrap();
        let long = BuildOptions {
            duration_s: Some(3600.0),
            ..BuildOptions::default()
        };
        let m = build(&[k], &long).unwrap_err().to_string();
        assert!(
            m.contains("1406 s in total, shorter than the target 3600 s"),
            "{m}"
        );
        // One micro-trip: it is the cycle, with a note.
        let one = trace("one", &[MEDIUM]);
        let r = build(
            std::slice::from_ref(&one),
            &BuildOptions {
                candidates: 10,
                ..o
            },
        )
        .unwrap();
        assert_eq!(r.cycle.speed_mps, one.speed_mps);
        assert!(r
            .notes
            .iter()
            .any(|n| n.contains("single usable micro-trip")));
    }

    #[test]
    fn the_default_target_is_the_mean_trip_held_to_20_to_30_minutes() {
        let idle = |d: usize| {
            Cycle::new("t", (0..=d).map(|i| i as f64).collect(), vec![0.0; d + 1]).unwrap()
        };
        // Mean 750 s → raised to 1200 s; mean 3000 s → cut to 1800 s; 1406 s stays.
        assert_eq!(default_target_s(&[idle(600), idle(900)], 1e9), 1200.0);
        assert_eq!(default_target_s(&[idle(3000), idle(3000)], 1e9), 1800.0);
        assert_eq!(default_target_s(&[idle(1400), idle(1412)], 1e9), 1406.0);
        // Never longer than the usable micro-trips together.
        assert_eq!(default_target_s(&[idle(3000)], 500.0), 500.0);
        // Through build: `mixed` is one 1980 s trace, so the target is 1800 s.
        let r = build(
            &[mixed()],
            &BuildOptions {
                candidates: 50,
                ..BuildOptions::default()
            },
        )
        .unwrap();
        assert_eq!(r.target_duration_s, 1800.0);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    }

    /// A: 20 slow micro-trips, 800 s, all usable. B: 300 s at 25 m/s from the first sample, then
    /// 25 s of braking: its one micro-trip starts moving, so it cannot be drawn, and its speed
    /// group (the fastest of three) holds B's share of the time but none of the cycle.
    #[test]
    fn a_speed_group_missing_from_the_cycle_is_a_warning_with_its_share() {
        let a = trace("A", &[SLOW; 20]);
        let mut v = vec![25.0; 301];
        v.extend((0..25).rev().map(f64::from));
        let b = Cycle::new("B", (0..v.len()).map(|i| i as f64).collect(), v).unwrap();
        let share = b.duration_s() / (a.duration_s() + b.duration_s()) * 100.0;
        let o = BuildOptions {
            candidates: 100,
            duration_s: Some(400.0),
            ..BuildOptions::default()
        };
        let r = build(&[a.clone(), b.clone()], &o).unwrap();
        let missing: Vec<&Warning> = r
            .warnings
            .iter()
            .filter(|w| matches!(w.kind, WarningKind::MissingGroup { .. }))
            .collect();
        assert_eq!(missing.len(), 1, "{:?}", r.warnings);
        let WarningKind::MissingGroup {
            group,
            population_time_pct,
            ..
        } = missing[0].kind
        else {
            unreachable!()
        };
        assert_eq!(group, 2);
        assert!(
            (population_time_pct - share).abs() < 1e-9,
            "{population_time_pct} vs {share}"
        );
        assert!(
            missing[0].message.contains(&format!("{share:.1} %")),
            "{}",
            missing[0].message
        );
        // Below the share limit it is not a warning.
        let lenient = BuildOptions {
            gates: Gates {
                min_group_share_pct: share + 1.0,
                ..Gates::default()
            },
            ..o
        };
        let r = build(&[a, b], &lenient).unwrap();
        assert!(r
            .warnings
            .iter()
            .all(|w| !matches!(w.kind, WarningKind::MissingGroup { .. })));
    }

    #[test]
    fn a_deviation_above_the_threshold_is_a_warning() {
        let pop = [
            Cycle::load("kathmandu").unwrap(),
            Cycle::load("udds").unwrap(),
        ];
        let o = |pct: f64| BuildOptions {
            duration_s: Some(1200.0),
            candidates: 200,
            gates: Gates {
                max_deviation_pct: pct,
                ..Gates::default()
            },
            ..BuildOptions::default()
        };
        let r = build(&pop, &o(1e-6)).unwrap();
        let dev: Vec<&WarningKind> = r
            .warnings
            .iter()
            .map(|w| &w.kind)
            .filter(|k| matches!(k, WarningKind::Deviation { .. }))
            .collect();
        let [WarningKind::Deviation {
            score_pct,
            mean_deviation_pct,
            params,
            ..
        }] = dev[..]
        else {
            panic!("{:?}", r.warnings)
        };
        // Eleven statistics weigh 1 by default (the study's four, four time shares, RPA, PKE,
        // SAFD difference).
        assert_eq!(*score_pct, r.assessment.score);
        assert!((mean_deviation_pct - r.assessment.score / 11.0).abs() < 1e-12);
        assert!(!params.is_empty());
        let r = build(&pop, &o(1e6)).unwrap();
        assert!(
            r.warnings
                .iter()
                .all(|w| !matches!(w.kind, WarningKind::Deviation { .. })),
            "{:?}",
            r.warnings
        );
    }

    #[test]
    fn markov_walks_end_at_rest_near_the_target_and_repeat() {
        let pop = [
            Cycle::load("kathmandu").unwrap(),
            Cycle::load("udds").unwrap(),
        ];
        let o = BuildOptions {
            method: Method::Markov,
            duration_s: Some(900.0),
            candidates: 300,
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let d = r.cycle.duration_s();
        assert!((855.0..=945.0).contains(&d), "{d}");
        assert!(*r.cycle.speed_mps.last().unwrap() < 1.0 / KMH_PER_MPS);
        let info = r.markov.as_ref().unwrap();
        // What the walks drive reproduces the resampled population: idle share within 1 point,
        // mean speed within 1 km/h (20.0 % against 20.4 %, 23.6 against 23.4 km/h here). The
        // chain's stationary shares match the observed ones by construction, so they cannot
        // check the walk; this can: with each moving speed bin placed one bin too high in the
        // walk, the walks' mean speed is 27.5 km/h and this fails.
        assert!(
            (info.walk_idle_pct - info.observed_idle_pct).abs() < 1.0,
            "{info:?}"
        );
        assert!(
            (info.walk_mean_speed_kmh - info.observed_mean_speed_kmh).abs() < 1.0,
            "{info:?}"
        );
        let again = build(&pop, &o).unwrap();
        assert_eq!(r.cycle, again.cycle);
    }
}
