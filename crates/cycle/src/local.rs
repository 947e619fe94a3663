//! Local search and simulated annealing over micro-trip sets (`--method local | anneal`).
//!
//! Both start from the best [`BuildOptions::starts`] distinct candidates of the random draw
//! and share its additive scorer, so a move costs one candidate's scoring. A *move* changes the
//! set while keeping its duration within the tolerance: **swap** one micro-trip for one not in
//! the set, **add** one, or **remove** one. The budget [`BuildOptions::evaluations`] (moves
//! scored) is split evenly over the starts; each start has its own ChaCha8 stream, so the
//! result depends on the seed only, not on the number of threads.
//!
//! * **local**: first-improvement hill climbing. The neighbourhood of the current set is listed
//!   (swaps within the same group first, then every other swap, add and remove, each part in a
//!   random order) and scored in that order; the first move that lowers the score is taken and
//!   the neighbourhood listed again. A set no move improves is a local optimum; with budget
//!   left, the search goes on from the best set seen kicked by [`KICK`] random moves (iterated
//!   local search, Lourenço, Martin & Stützle, *Iterated local search*, Handbook of
//!   Metaheuristics, 2003; cited from memory), until the budget is spent.
//! * **anneal**: each step scores one random feasible move (a swap three times in five, within
//!   the same group when it has a micro-trip left; else an add or a remove) and takes it by the
//!   Metropolis rule, always when it does not worsen the score, with probability
//!   `exp(−Δ/T)` when it worsens it by Δ. Geometric schedule: `T` falls from `T₀` = 5 % of the
//!   start's score to `T₀/1000` over the start's budget. The best set seen is kept.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::build::{BuildOptions, Pool, Scratch, Set};
use crate::score::{stream, Scorer};

/// Random moves that kick a local optimum before climbing again.
pub(crate) const KICK: usize = 3;

/// Salt of the seed of the moves' streams, so they differ from the candidate streams.
const MOVE_SALT: u64 = 0x6c6f_6361_6c5f_6d76;

#[derive(Debug, Clone, Copy)]
enum Move {
    /// Replace the micro-trip at this position by that one.
    Swap(usize, u32),
    Add(u32),
    /// Drop the micro-trip at this position.
    Remove(usize),
}

/// What the moves need to know of the pool.
struct Space<'a> {
    pool: &'a Pool,
    scorer: &'a Scorer,
    /// Every drawable micro-trip, ascending.
    drawable: Vec<u32>,
    /// Group of each micro-trip (`u32::MAX`: not drawable).
    group: Vec<u32>,
}

impl Space<'_> {
    fn total_s(&self, set: &[u32]) -> f64 {
        set.iter().map(|&t| self.pool.dur[t as usize]).sum()
    }

    /// The total duration after `mv`, when it stays within the tolerance.
    fn feasible(&self, set: &[u32], total: f64, mv: Move) -> Option<f64> {
        let d = &self.pool.dur;
        let after = match mv {
            Move::Swap(p, u) => total - d[set[p] as usize] + d[u as usize],
            Move::Add(u) => total + d[u as usize],
            Move::Remove(p) if set.len() > 1 => total - d[set[p] as usize],
            Move::Remove(_) => return None,
        };
        (after >= self.pool.lo && after <= self.pool.hi).then_some(after)
    }

    fn apply(set: &[u32], mv: Move, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(set);
        match mv {
            Move::Swap(p, u) => out[p] = u,
            Move::Add(u) => out.push(u),
            Move::Remove(p) => {
                out.remove(p);
            }
        }
    }

    fn score(&self, set: &[u32], sc: &mut Scratch) -> f64 {
        self.pool.score_set(self.scorer, set, sc)
    }
}

/// Improves the best `opts.starts` of `sets` (best first, as redrawn from the random search)
/// and returns every set, improved or not, distinct, best first (ties by candidate index), with
/// the number of moves scored.
pub(crate) fn improve(
    pool: &Pool,
    scorer: &Scorer,
    bins: usize,
    sets: &[Set],
    opts: &BuildOptions,
    anneal: bool,
) -> (Vec<Set>, usize) {
    let mut group = vec![u32::MAX; pool.dur.len()];
    for (g, trips) in pool.by_group.iter().enumerate() {
        for &t in trips {
            group[t as usize] = g as u32;
        }
    }
    let mut drawable: Vec<u32> = pool.by_group.iter().flatten().copied().collect();
    drawable.sort_unstable();
    let space = Space {
        pool,
        scorer,
        drawable,
        group,
    };
    let k = opts.starts.max(1).min(sets.len());
    let budget = opts.evaluations;
    let base = ChaCha8Rng::seed_from_u64(opts.seed ^ MOVE_SALT);
    let improved: Vec<(Set, usize)> = (0..k)
        .into_par_iter()
        .map_init(
            || pool.scratch(bins),
            |sc, i| {
                let b = budget / k + usize::from(i < budget % k);
                let mut rng = stream(&base, i as u64);
                if anneal {
                    anneal_one(&space, &sets[i], b, &mut rng, sc)
                } else {
                    climb(&space, &sets[i], b, &mut rng, sc)
                }
            },
        )
        .collect();
    let used = improved.iter().map(|x| x.1).sum();
    let mut all: Vec<Set> = improved.into_iter().map(|x| x.0).collect();
    all.extend(sets.iter().skip(k).cloned());
    all.sort_by(|a, b| a.score.total_cmp(&b.score).then(a.index.cmp(&b.index)));
    let mut seen = std::collections::HashSet::new();
    all.retain(|s| {
        let mut key = s.order.clone();
        key.sort_unstable();
        seen.insert(key)
    });
    (all, used)
}

/// First-improvement hill climbing from `start`, kicked at each local optimum, with at most
/// `budget` moves scored.
fn climb(
    sp: &Space,
    start: &Set,
    budget: usize,
    rng: &mut ChaCha8Rng,
    sc: &mut Scratch,
) -> (Set, usize) {
    let mut set = start.order.clone();
    let mut cur = sp.score(&set, sc);
    let mut used = 0;
    let (mut best, mut best_set) = (cur, set.clone());
    let mut cand = Vec::new();
    loop {
        used += climb_once(sp, &mut set, &mut cur, budget - used, rng, sc);
        if cur < best - 1e-12 {
            best = cur;
            best_set.clone_from(&set);
        }
        if used >= budget {
            break;
        }
        set.clone_from(&best_set);
        for _ in 0..KICK {
            if let Some(mv) = random_move(sp, &set, sp.total_s(&set), rng) {
                Space::apply(&set, mv, &mut cand);
                std::mem::swap(&mut set, &mut cand);
            }
        }
        cur = sp.score(&set, sc);
        used += 1;
    }
    (
        Set {
            score: best,
            index: start.index,
            order: best_set,
        },
        used,
    )
}

/// Climbs from `set` (score `cur`) to a local optimum or until `budget` moves are scored;
/// returns the moves scored.
fn climb_once(
    sp: &Space,
    set: &mut Vec<u32>,
    cur: &mut f64,
    budget: usize,
    rng: &mut ChaCha8Rng,
    sc: &mut Scratch,
) -> usize {
    let mut total = sp.total_s(set);
    let mut used = 0;
    let (mut same, mut other, mut cand) = (Vec::new(), Vec::new(), Vec::new());
    'climb: while used < budget {
        same.clear();
        other.clear();
        let unused: Vec<u32> = sp
            .drawable
            .iter()
            .copied()
            .filter(|u| !set.contains(u))
            .collect();
        for (p, &t) in set.iter().enumerate() {
            for &u in &unused {
                let mv = Move::Swap(p, u);
                if sp.feasible(set, total, mv).is_some() {
                    if sp.group[u as usize] == sp.group[t as usize] {
                        same.push(mv);
                    } else {
                        other.push(mv);
                    }
                }
            }
            if sp.feasible(set, total, Move::Remove(p)).is_some() {
                other.push(Move::Remove(p));
            }
        }
        for &u in &unused {
            if sp.feasible(set, total, Move::Add(u)).is_some() {
                other.push(Move::Add(u));
            }
        }
        shuffle(&mut same, rng);
        shuffle(&mut other, rng);
        for &mv in same.iter().chain(other.iter()) {
            if used == budget {
                break 'climb;
            }
            used += 1;
            Space::apply(set, mv, &mut cand);
            let s = sp.score(&cand, sc);
            if s < *cur - 1e-12 {
                std::mem::swap(set, &mut cand);
                *cur = s;
                total = sp.total_s(set);
                continue 'climb;
            }
        }
        // No move improves: a local optimum.
        break;
    }
    used
}

fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.gen_range(0..=i);
        v.swap(i, j);
    }
}

/// A random feasible move, or `None` after 100 tries.
fn random_move(sp: &Space, set: &[u32], total: f64, rng: &mut ChaCha8Rng) -> Option<Move> {
    let n = sp.drawable.len();
    if n == 0 || set.is_empty() {
        return None;
    }
    for _ in 0..100 {
        let r: f64 = rng.gen();
        let mv = if r < 0.6 {
            let p = rng.gen_range(0..set.len());
            let g = sp.group[set[p] as usize] as usize;
            let mates = sp.pool.by_group.get(g).map_or(&[][..], |v| &v[..]);
            let u = if !mates.is_empty() && rng.gen_bool(0.5) {
                mates[rng.gen_range(0..mates.len())]
            } else {
                sp.drawable[rng.gen_range(0..n)]
            };
            Move::Swap(p, u)
        } else if r < 0.8 {
            Move::Add(sp.drawable[rng.gen_range(0..n)])
        } else {
            Move::Remove(rng.gen_range(0..set.len()))
        };
        let fresh = match mv {
            Move::Swap(_, u) | Move::Add(u) => !set.contains(&u),
            Move::Remove(_) => true,
        };
        if fresh && sp.feasible(set, total, mv).is_some() {
            return Some(mv);
        }
    }
    None
}

/// Simulated annealing from `start` (schedule in the module documentation).
fn anneal_one(
    sp: &Space,
    start: &Set,
    budget: usize,
    rng: &mut ChaCha8Rng,
    sc: &mut Scratch,
) -> (Set, usize) {
    let mut set = start.order.clone();
    let mut cur = sp.score(&set, sc);
    let mut total = sp.total_s(&set);
    let (mut best, mut best_set) = (cur, set.clone());
    let t0 = (0.05 * cur).max(1e-9);
    let mut cand = Vec::new();
    let mut used = 0;
    while used < budget {
        let Some(mv) = random_move(sp, &set, total, rng) else {
            break;
        };
        let temp = t0 * 1e-3f64.powf(used as f64 / budget as f64);
        used += 1;
        Space::apply(&set, mv, &mut cand);
        let s = sp.score(&cand, sc);
        let take = s <= cur || rng.gen::<f64>() < (-(s - cur) / temp).exp();
        if take {
            std::mem::swap(&mut set, &mut cand);
            cur = s;
            total = sp.total_s(&set);
            if cur < best - 1e-12 {
                best = cur;
                best_set.clone_from(&set);
            }
        }
    }
    (
        Set {
            score: best,
            index: start.index,
            order: best_set,
        },
        used,
    )
}
