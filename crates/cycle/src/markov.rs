//! A Markov-chain cycle generator (beyond the study): states are speed × acceleration bins,
//! the transition matrix is counted from the population, and candidates are random walks on it,
//! assessed by the same weighted-deviation criterion as the micro-trip candidates.
//!
//! The chain needs a uniform step, so every trace is first resampled ([`crate::resample`]) to
//! [`MarkovOptions::step_s`]. The state of sample `i` is (speed bin of `vᵢ`, acceleration bin of
//! the forward difference `aᵢ`); speed bin 0 is idle (below the idle speed), bin `k ≥ 1` covers
//! `[idle + (k−1)·w, idle + k·w)`. A walk starts at rest in the most frequent idle state; each
//! step applies its state's mean observed acceleration, moves to a next state drawn from the
//! transition row, and keeps the speed inside that state's speed bin (0 in an idle state). It
//! ends at the first idle state after the target duration minus the tolerance; a walk still
//! moving at the target plus the tolerance is rejected.
//!
//! nalgebra solves for the chain's stationary distribution, reported beside the population's
//! observed state shares as a check that the chain reproduces the population's idle time and
//! mean speed.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::resample::resample;
use crate::score::{stream, Scorer, Top};
use crate::stats::{StatsOptions, Sums};
use crate::{Cycle, CycleError, KMH_PER_MPS};

/// Markov-chain settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct MarkovOptions {
    /// Markov: uniform step the traces are resampled to, s.
    #[cfg_attr(feature = "clap", arg(long = "markov-step-s", value_name = "S",
        default_value_t = MarkovOptions::default().step_s))]
    pub step_s: f64,
    /// Markov: width of a moving speed bin, km/h.
    #[cfg_attr(feature = "clap", arg(long = "markov-speed-bin-kmh", value_name = "KMH",
        default_value_t = MarkovOptions::default().speed_bin_kmh))]
    pub speed_bin_kmh: f64,
    /// Markov: acceleration bin width (the bins are centred on multiples of it), m/s².
    #[cfg_attr(feature = "clap", arg(long = "markov-accel-bin-mps2", value_name = "MPS2",
        default_value_t = MarkovOptions::default().accel_bin_mps2))]
    pub accel_bin_mps2: f64,
    /// Markov: order of the chain (a state is the last N speed × acceleration bins), 1–3.
    #[serde(default = "one")]
    #[cfg_attr(feature = "clap", arg(long, value_name = "N",
        default_value_t = MarkovOptions::default().order))]
    pub order: usize,
    /// Markov: reject walks whose SAFD difference from the population is above this, % (the
    /// weighted criterion picks among the rest; unset, every walk is kept).
    #[serde(default)]
    #[cfg_attr(
        feature = "clap",
        arg(long = "markov-max-safd-pct", value_name = "PCT")
    )]
    pub max_safd_pct: Option<f64>,
}

fn one() -> usize {
    1
}

/// Highest chain order: past it the states are mostly seen once on a day of driving.
pub const MAX_ORDER: usize = 3;

impl Default for MarkovOptions {
    fn default() -> Self {
        MarkovOptions {
            step_s: 1.0,
            speed_bin_kmh: 5.0,
            accel_bin_mps2: 0.25,
            order: 1,
            max_safd_pct: None,
        }
    }
}

/// What the chain looks like, and how its long-run behaviour compares with the population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkovInfo {
    /// Settings used.
    pub options: MarkovOptions,
    /// Number of states seen in the population.
    pub states: usize,
    /// Number of distinct transitions seen.
    pub transitions: usize,
    /// Share of the population's resampled samples in idle states, %.
    pub observed_idle_pct: f64,
    /// Share of idle states in the chain's stationary distribution, %.
    pub stationary_idle_pct: f64,
    /// Mean speed of the population's resampled samples, km/h.
    pub observed_mean_speed_kmh: f64,
    /// Mean speed under the stationary distribution, km/h.
    pub stationary_mean_speed_kmh: f64,
    /// Share of idle samples (slower than the idle speed) over every walk generated, accepted
    /// or not, %. Unlike the stationary share, which a chain of counted transitions reproduces
    /// by construction, this is what the walks actually drive: it departs from the observed
    /// share when the walk's speed update or its ending distorts the chain.
    pub walk_idle_pct: f64,
    /// Mean sample speed over every walk generated, km/h.
    pub walk_mean_speed_kmh: f64,
}

struct Chain {
    speed_bin: Vec<u32>,
    mean_accel: Vec<f64>,
    /// Per state: (next state, cumulative count).
    rows: Vec<Vec<(u32, f64)>>,
    start: u32,
    idle: f64,
    width: f64,
    v_max: f64,
    step: f64,
}

impl Chain {
    fn learn(
        population: &[Cycle],
        o: &MarkovOptions,
        idle_mps: f64,
    ) -> Result<(Chain, MarkovInfo), CycleError> {
        if !(o.speed_bin_kmh.is_finite()
            && o.speed_bin_kmh > 0.0
            && o.accel_bin_mps2.is_finite()
            && o.accel_bin_mps2 > 0.0)
        {
            return Err(CycleError::Options {
                message: format!("Markov bins need positive widths, got {o:?}"),
            });
        }
        if !(1..=MAX_ORDER).contains(&o.order) {
            return Err(CycleError::Options {
                message: format!(
                    "the Markov chain's order is {}; expected 1 to {MAX_ORDER}",
                    o.order
                ),
            });
        }
        if let Some(m) = o.max_safd_pct {
            if !(m.is_finite() && m > 0.0) {
                return Err(CycleError::Options {
                    message: format!("the Markov SAFD limit is {m} %; expected > 0"),
                });
            }
        }
        let width = o.speed_bin_kmh / KMH_PER_MPS;
        let sbin = |v: f64| {
            if v < idle_mps {
                0
            } else {
                ((v - idle_mps) / width).floor() as u32 + 1
            }
        };
        let abin = |a: f64| (a / o.accel_bin_mps2).round() as i32;
        // Base states (speed bin, acceleration bin), and the chain's states: the last `order`
        // base states, padded with `u32::MAX` (sparse: only those seen get an id).
        let mut base: HashMap<(u32, i32), u32> = HashMap::new();
        let mut ids: HashMap<[u32; MAX_ORDER], u32> = HashMap::new();
        let mut speed_bin = Vec::new();
        let mut sum_a = Vec::new();
        let mut sum_v = Vec::new();
        let mut seen = Vec::new();
        let mut counts: HashMap<(u32, u32), f64> = HashMap::new();
        let mut v_max: f64 = 0.0;
        for c in population {
            let r = match resample(c, o.step_s) {
                Ok(r) => r,
                Err(CycleError::Degenerate { .. }) => continue,
                Err(e) => return Err(e),
            };
            let v = &r.speed_mps;
            let mut prev: Option<u32> = None;
            let mut hist: Vec<u32> = Vec::with_capacity(o.order + 1);
            for i in 0..v.len() - 1 {
                let a = (v[i + 1] - v[i]) / o.step_s;
                let bkey = (sbin(v[i]), abin(a));
                let next_base = base.len() as u32;
                hist.push(*base.entry(bkey).or_insert(next_base));
                if hist.len() > o.order {
                    hist.remove(0);
                }
                if hist.len() < o.order {
                    continue;
                }
                let mut key = [u32::MAX; MAX_ORDER];
                key[..o.order].copy_from_slice(&hist);
                let id = *ids.entry(key).or_insert_with(|| {
                    speed_bin.push(bkey.0);
                    sum_a.push(0.0);
                    sum_v.push(0.0);
                    seen.push(0.0);
                    (speed_bin.len() - 1) as u32
                });
                sum_a[id as usize] += a;
                sum_v[id as usize] += v[i];
                seen[id as usize] += 1.0;
                v_max = v_max.max(v[i]);
                if let Some(p) = prev {
                    *counts.entry((p, id)).or_insert(0.0) += 1.0;
                }
                prev = Some(id);
            }
        }
        let n = speed_bin.len();
        let origin = || format!("population ({} traces)", population.len());
        if n == 0 || counts.is_empty() {
            return Err(CycleError::Degenerate {
                origin: origin(),
                message: "too short to learn a Markov chain from".into(),
            });
        }
        let mean_accel: Vec<f64> = sum_a.iter().zip(&seen).map(|(a, k)| a / k).collect();
        let mean_speed: Vec<f64> = sum_v.iter().zip(&seen).map(|(a, k)| a / k).collect();
        // Most frequent idle state: where walks start.
        let start = (0..n)
            .filter(|&s| speed_bin[s] == 0)
            .max_by(|&a, &b| seen[a].total_cmp(&seen[b]).then(b.cmp(&a)))
            .ok_or_else(|| CycleError::Degenerate {
                origin: origin(),
                message: "it is never at rest, so a walk has nowhere to start".into(),
            })? as u32;
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut sorted: Vec<_> = counts.iter().map(|(&(a, b), &c)| (a, b, c)).collect();
        sorted.sort_by_key(|x| (x.0, x.1));
        for (a, b, c) in sorted {
            rows[a as usize].push((b, c));
        }
        // A state seen only at the end of a trace has no way out: send it to the start state.
        for r in rows.iter_mut() {
            if r.is_empty() {
                r.push((start, 1.0));
            }
        }
        let transitions = rows.iter().map(Vec::len).sum();
        let pi = stationary(&rows, &seen);
        let tot_seen: f64 = seen.iter().sum();
        let idle_states = |w: &dyn Fn(usize) -> f64| -> f64 {
            (0..n).filter(|&s| speed_bin[s] == 0).map(w).sum::<f64>()
        };
        let info = MarkovInfo {
            options: *o,
            states: n,
            transitions,
            observed_idle_pct: idle_states(&|s| seen[s]) / tot_seen * 100.0,
            stationary_idle_pct: idle_states(&|s| pi[s]) * 100.0,
            observed_mean_speed_kmh: sum_v.iter().sum::<f64>() / tot_seen * KMH_PER_MPS,
            stationary_mean_speed_kmh: (0..n).map(|s| pi[s] * mean_speed[s]).sum::<f64>()
                * KMH_PER_MPS,
            walk_idle_pct: f64::NAN,
            walk_mean_speed_kmh: f64::NAN,
        };
        // Cumulative counts for drawing.
        for r in rows.iter_mut() {
            let mut acc = 0.0;
            for x in r.iter_mut() {
                acc += x.1;
                x.1 = acc;
            }
        }
        Ok((
            Chain {
                speed_bin,
                mean_accel,
                rows,
                start,
                idle: idle_mps,
                width,
                v_max,
                step: o.step_s,
            },
            info,
        ))
    }

    fn bin_range(&self, b: u32) -> (f64, f64) {
        if b == 0 {
            (0.0, self.idle * 0.999)
        } else {
            let lo = self.idle + (b - 1) as f64 * self.width;
            (lo, lo + self.width)
        }
    }

    /// One walk into `t`/`v` (cleared first); true when it ended at rest within the tolerance.
    fn walk(
        &self,
        rng: &mut ChaCha8Rng,
        lo: f64,
        hi: f64,
        t: &mut Vec<f64>,
        v: &mut Vec<f64>,
    ) -> bool {
        t.clear();
        v.clear();
        let mut s = self.start as usize;
        let mut speed = 0.0;
        let mut time = 0.0;
        t.push(0.0);
        v.push(0.0);
        loop {
            let row = &self.rows[s];
            let total = row.last().map_or(0.0, |x| x.1);
            let x = rng.gen_range(0.0..total);
            let k = row.partition_point(|e| e.1 <= x).min(row.len() - 1);
            let next = row[k].0 as usize;
            let (blo, bhi) = self.bin_range(self.speed_bin[next]);
            // Idle states are written at rest (GPS idle noise is not worth reproducing).
            speed = if self.speed_bin[next] == 0 {
                0.0
            } else {
                (speed + self.mean_accel[s] * self.step)
                    .clamp(blo, bhi)
                    .min(self.v_max)
            };
            time += self.step;
            t.push(time);
            v.push(speed);
            s = next;
            if time >= lo && self.speed_bin[s] == 0 {
                return time <= hi;
            }
            if time > hi {
                return false;
            }
        }
    }
}

/// Above this many states the dense LU (n³) would take longer than the walks: the stationary
/// distribution is iterated on the sparse rows instead.
const DENSE_STATES: usize = 800;

/// The chain's stationary distribution from its counted rows: πᵀ(P − I) = 0 with Σπ = 1 (the
/// last equation replaced), by LU. A reducible chain has no unique solution: then the observed
/// state shares `seen` stand in. Past [`DENSE_STATES`] states (higher orders), power iteration
/// πₖ₊₁ = πₖP on the sparse rows from the observed shares, until the L1 change is under 10⁻¹⁰
/// or after 2 000 steps.
fn stationary(rows: &[Vec<(u32, f64)>], seen: &[f64]) -> DVector<f64> {
    let n = rows.len();
    if n > DENSE_STATES {
        let tot: f64 = seen.iter().sum();
        let mut pi: Vec<f64> = seen.iter().map(|k| k / tot).collect();
        let row_tot: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x.1).sum()).collect();
        let mut next = vec![0.0; n];
        for _ in 0..2000 {
            next.iter_mut().for_each(|x| *x = 0.0);
            for (s, r) in rows.iter().enumerate() {
                for &(t, c) in r {
                    next[t as usize] += pi[s] * c / row_tot[s];
                }
            }
            let change: f64 = pi.iter().zip(&next).map(|(a, b)| (a - b).abs()).sum();
            std::mem::swap(&mut pi, &mut next);
            if change < 1e-10 {
                break;
            }
        }
        return DVector::from_vec(pi);
    }
    let mut a = DMatrix::<f64>::zeros(n, n);
    for (s, r) in rows.iter().enumerate() {
        let tot: f64 = r.iter().map(|x| x.1).sum();
        for &(t, c) in r {
            a[(t as usize, s)] += c / tot;
        }
    }
    for i in 0..n {
        a[(i, i)] -= 1.0;
    }
    for j in 0..n {
        a[(n - 1, j)] = 1.0;
    }
    let mut rhs = DVector::<f64>::zeros(n);
    rhs[n - 1] = 1.0;
    a.lu()
        .solve(&rhs)
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .unwrap_or_else(|| {
            let tot: f64 = seen.iter().sum();
            DVector::from_iterator(n, seen.iter().map(|k| k / tot))
        })
}

/// Sample counts over generated walks, to compare with the population's samples.
#[derive(Debug, Clone, Copy, Default)]
struct Walked {
    samples: f64,
    idle: f64,
    speed_sum: f64,
}

impl Walked {
    /// Counts the samples that have a successor (as the observed shares do).
    fn add(&mut self, v: &[f64], idle_mps: f64) {
        for &x in v.iter().take(v.len().saturating_sub(1)) {
            self.samples += 1.0;
            self.speed_sum += x;
            if x < idle_mps {
                self.idle += 1.0;
            }
        }
    }

    fn merge(self, o: Walked) -> Walked {
        Walked {
            samples: self.samples + o.samples,
            idle: self.idle + o.idle,
            speed_sum: self.speed_sum + o.speed_sum,
        }
    }
}

pub(crate) struct MarkovFound {
    pub(crate) best: Vec<(Cycle, f64, u64)>,
    pub(crate) rejected: usize,
}

/// What a Markov search needs besides the population and the scorer.
pub(crate) struct WalkSearch<'a> {
    pub(crate) stats: &'a StatsOptions,
    pub(crate) markov: &'a MarkovOptions,
    pub(crate) seed: u64,
    pub(crate) candidates: usize,
    pub(crate) top: usize,
    /// Accepted relative distance from the target (for the error message).
    pub(crate) tolerance: f64,
    /// Shortest and longest accepted walk, s.
    pub(crate) lo: f64,
    pub(crate) hi: f64,
}

/// Runs the Markov search: `opts.candidates` walks, each assessed, the best `opts.top` returned
/// as cycles.
pub(crate) fn search(
    population: &[Cycle],
    scorer: &Scorer,
    opts: &WalkSearch,
) -> Result<(MarkovFound, MarkovInfo), CycleError> {
    let (lo, hi) = (opts.lo, opts.hi);
    let th = opts.stats.thresholds;
    let (chain, info) = Chain::learn(population, opts.markov, th.idle_mps())?;
    let grid = opts.stats.safd.grid();
    let base = ChaCha8Rng::seed_from_u64(opts.seed);
    const CHUNK: usize = 256;
    let n = opts.candidates;
    let keep = opts.top.max(1);
    let score_walk = |t: &[f64], v: &[f64], acc: &mut Vec<f64>, touched: &mut Vec<u32>| {
        let mut s = Sums::over_slices(t, v, 0, t.len() - 1, &th, &grid, |b, dt| {
            if acc[b] == 0.0 {
                touched.push(b as u32);
            }
            acc[b] += dt;
        });
        let cuts = crate::stats::cut(t, v, &th);
        s.stops = cuts.stops.len() as f64;
        s.microtrips = cuts.spans.len() as f64;
        let Some(limit) = opts.markov.max_safd_pct else {
            return Some(scorer.scalar(&s) + scorer.safd_part(s.duration_s, acc, touched));
        };
        // SAFD matching: Σ(c − p)² over the bins, as `Scorer::safd_part` forms it.
        let inv = if s.duration_s > 0.0 {
            1.0 / s.duration_s
        } else {
            0.0
        };
        let mut x = scorer.p2;
        for &b in touched.iter() {
            let c = acc[b as usize] * inv;
            let p = scorer.pop_safd[b as usize];
            x += (c - p) * (c - p) - p * p;
            acc[b as usize] = 0.0;
        }
        touched.clear();
        let diff_pct = if scorer.p2 > 0.0 {
            x.max(0.0) / scorer.p2 * 100.0
        } else {
            0.0
        };
        (diff_pct <= limit).then(|| scorer.scalar(&s) + scorer.safd_term(x))
    };
    let idle = th.idle_mps();
    let (top, rejected, walked) = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new(), vec![0.0; grid.len()], Vec::new()),
            |(t, v, acc, touched), c| {
                let mut top = Top::new(keep);
                let mut rejected = 0usize;
                let mut walked = Walked::default();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let mut rng = stream(&base, i as u64);
                    let ok = chain.walk(&mut rng, lo, hi, t, v);
                    walked.add(v, idle);
                    match ok.then(|| score_walk(t, v, acc, touched)).flatten() {
                        Some(score) => top.offer(score, i as u64),
                        None => rejected += 1,
                    }
                }
                (top, rejected, walked)
            },
        )
        .reduce(
            || (Top::new(keep), 0, Walked::default()),
            |a, b| (a.0.merge(b.0), a.1 + b.1, a.2.merge(b.2)),
        );
    let mut info = info;
    if walked.samples > 0.0 {
        info.walk_idle_pct = walked.idle / walked.samples * 100.0;
        info.walk_mean_speed_kmh = walked.speed_sum / walked.samples * KMH_PER_MPS;
    }
    let mut best = Vec::new();
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for &(score, i) in &top.items {
        let mut rng = stream(&base, i);
        chain.walk(&mut rng, lo, hi, &mut t, &mut v);
        let c = Cycle::new(
            format!("markov walk {i} (seed {})", opts.seed),
            t.clone(),
            v.clone(),
        )?;
        best.push((c, score, i));
    }
    if best.is_empty() {
        return Err(CycleError::Degenerate {
            origin: format!("population ({} traces)", population.len()),
            message: match opts.markov.max_safd_pct {
                Some(m) => format!(
                    "none of the {n} Markov walks came to rest within ±{:.0} % of the target \
                     with a SAFD difference under {m} %: widen the tolerance, raise the SAFD \
                     limit or generate more walks",
                    opts.tolerance * 100.0
                ),
                None => format!(
                    "none of the {n} Markov walks came to rest within ±{:.0} % of the target: \
                     the population rarely stops; widen the tolerance or change the duration",
                    opts.tolerance * 100.0
                ),
            },
        });
    }
    Ok((MarkovFound { best, rejected }, info))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One trace at a 2 s step: rest, up to 2 and 4 m/s, hold, down, rest. With the idle speed
    /// at 2 m/s and 5 km/h (1.3889 m/s) speed bins, 0.25 m/s² acceleration bins, order 1, its
    /// seven samples (v, a = Δv / 2 s) are the states, in order of first sight:
    /// s0 (idle, 0) at 0 m/s twice, s1 (idle, +4) at 0, s2 (bin 1, +4) at 2 (2 is not below the
    /// idle speed, and (2 − 2) / 1.3889 floors to 0, + 1), s3 (bin 2, 0) at 4, s4 (bin 2, −4) at
    /// 4, s5 (bin 1, −4) at 2: one ring s0 → s1 → … → s5 → s0 of six transitions. The
    /// population is the trace twice, so each state's means are over two samples or more.
    fn ring() -> (Chain, MarkovInfo) {
        let c = Cycle::new(
            "ring",
            (0..8).map(|i| 2.0 * f64::from(i)).collect(),
            vec![0.0, 0.0, 2.0, 4.0, 4.0, 2.0, 0.0, 0.0],
        )
        .unwrap();
        let o = MarkovOptions {
            step_s: 2.0,
            ..MarkovOptions::default()
        };
        Chain::learn(&[c.clone(), c], &o, 2.0).unwrap()
    }

    #[test]
    fn a_chain_learnt_from_a_ring_is_that_ring() {
        let (ch, info) = ring();
        let w = 5.0 / KMH_PER_MPS;
        assert_eq!(ch.speed_bin, [0, 0, 1, 2, 2, 1]);
        // Mean accelerations, m/s²: Δv / 2 s of each state's samples.
        assert_eq!(ch.mean_accel, [0.0, 1.0, 1.0, 0.0, -1.0, -1.0]);
        // Each row one way on, seen once in each trace (cumulative count 2); the ring closes
        // at s5 → s0.
        let rows: Vec<Vec<(u32, f64)>> = (0..6).map(|s| vec![((s + 1) % 6, 2.0)]).collect();
        assert_eq!(ch.rows, rows);
        assert_eq!((ch.start, ch.v_max, ch.step), (0, 4.0, 2.0));
        assert!((ch.width - w).abs() < 1e-15);
        assert_eq!((info.states, info.transitions), (6, 6));
        // Observed: 6 of 14 samples idle (s0 four times, s1 twice); mean speed 24 / 14 m/s.
        assert!((info.observed_idle_pct - 300.0 / 7.0).abs() < 1e-12);
        assert!((info.observed_mean_speed_kmh - 12.0 / 7.0 * 3.6).abs() < 1e-12);
        // Stationary: a ring is uniform, 1/6 each; 2 of 6 idle; mean speed (2+4+4+2)/6 m/s.
        assert!((info.stationary_idle_pct - 100.0 / 3.0).abs() < 1e-9);
        assert!((info.stationary_mean_speed_kmh - 2.0 * 3.6).abs() < 1e-9);
        // Speed bins: idle below 2 m/s, then 1.3889 m/s wide from there.
        assert_eq!(ch.bin_range(0), (0.0, 2.0 * 0.999));
        let (lo, hi) = ch.bin_range(2);
        assert!((lo - (2.0 + w)).abs() < 1e-15 && (hi - (2.0 + 2.0 * w)).abs() < 1e-15);
    }

    #[test]
    fn a_walk_on_the_ring_drives_its_speeds_back() {
        let (ch, _) = ring();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut t, mut v) = (Vec::new(), Vec::new());
        // From s0: s1 at rest; s2 at 0 + 1 m/s² × 2 s = 2 (bin 1 is [2, 3.39)); s3 at 2 + 2 = 4
        // (bin 2 is [3.39, 4.78)); s4 holds 4 (s3's mean acceleration is 0); s5 at 4 − 2 = 2;
        // s0 at rest at 12 s, within [10, 20] s: accepted.
        assert!(ch.walk(&mut rng, 10.0, 20.0, &mut t, &mut v));
        assert_eq!(t, [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0]);
        assert_eq!(v, [0.0, 0.0, 2.0, 4.0, 4.0, 2.0, 0.0]);
        // At rest only at 12 s, past a 10 s limit: rejected.
        assert!(!ch.walk(&mut rng, 5.0, 10.0, &mut t, &mut v));
    }

    #[test]
    fn a_population_without_a_transition_cannot_teach_a_chain() {
        // Two samples at rest: one state and no transition between two.
        let c = Cycle::new("still", vec![0.0, 1.0], vec![0.0, 0.0]).unwrap();
        let e = Chain::learn(&[c], &MarkovOptions::default(), 0.5)
            .err()
            .unwrap();
        assert!(e.to_string().contains("too short"), "{e}");
    }

    #[test]
    fn unusable_markov_options_are_refused_each_by_itself() {
        let c = Cycle::new(
            "c",
            (0..8).map(|i| 2.0 * f64::from(i)).collect(),
            vec![0.0, 0.0, 2.0, 4.0, 4.0, 2.0, 0.0, 0.0],
        )
        .unwrap();
        let d = MarkovOptions::default();
        let bad = [
            MarkovOptions {
                speed_bin_kmh: 0.0,
                ..d
            },
            MarkovOptions {
                speed_bin_kmh: f64::INFINITY,
                ..d
            },
            MarkovOptions {
                speed_bin_kmh: f64::NAN,
                ..d
            },
            MarkovOptions {
                accel_bin_mps2: 0.0,
                ..d
            },
            MarkovOptions {
                accel_bin_mps2: f64::INFINITY,
                ..d
            },
            MarkovOptions { order: 0, ..d },
            MarkovOptions {
                order: MAX_ORDER + 1,
                ..d
            },
            MarkovOptions {
                max_safd_pct: Some(0.0),
                ..d
            },
            MarkovOptions {
                max_safd_pct: Some(f64::INFINITY),
                ..d
            },
        ];
        for o in bad {
            let e = Chain::learn(std::slice::from_ref(&c), &o, 0.5).err();
            assert!(
                matches!(e, Some(CycleError::Options { .. })),
                "{o:?} gave {e:?}"
            );
        }
        for o in [
            d,
            MarkovOptions {
                order: MAX_ORDER,
                max_safd_pct: Some(50.0),
                ..d
            },
        ] {
            assert!(
                Chain::learn(std::slice::from_ref(&c), &o, 0.5).is_ok(),
                "{o:?}"
            );
        }
    }

    /// A star of `leaves`: state 0 to each leaf and each leaf back to 0 (counts 1); with
    /// `lazy`, 0 also stays, as often as it leaves (count `leaves`), which makes it aperiodic.
    /// By balance, πₖ = π₀ · P(0 → k): lazy, π₀ = 2/3 and πₖ = 1/(3·leaves); not, π₀ = 1/2 and
    /// πₖ = 1/(2·leaves).
    fn star(leaves: usize, lazy: bool) -> Vec<Vec<(u32, f64)>> {
        let mut zero: Vec<(u32, f64)> = (1..=leaves as u32).map(|k| (k, 1.0)).collect();
        if lazy {
            zero.insert(0, (0, leaves as f64));
        }
        std::iter::once(zero)
            .chain((0..leaves).map(|_| vec![(0, 1.0)]))
            .collect()
    }

    #[test]
    fn the_stationary_distribution_by_lu_and_by_iteration() {
        // Dense (LU), a small lazy star.
        let pi = stationary(&star(9, true), &[1.0; 10]);
        assert!((pi[0] - 2.0 / 3.0).abs() < 1e-12 && (pi[5] - 1.0 / 27.0).abs() < 1e-12);
        // Past DENSE_STATES states: power iteration, from shares far from the answer.
        let leaves = DENSE_STATES + 100;
        let mut seen = vec![1.0; leaves + 1];
        seen[0] = 1000.0;
        let pi = stationary(&star(leaves, true), &seen);
        assert!((pi[0] - 2.0 / 3.0).abs() < 1e-9, "{}", pi[0]);
        assert!(
            (pi[7] - 1.0 / (3.0 * leaves as f64)).abs() < 1e-12,
            "{}",
            pi[7]
        );
        // At DENSE_STATES states exactly still LU: the periodic star, which iteration would
        // swing on for ever, solved exactly.
        let pi = stationary(&star(DENSE_STATES - 1, false), &seen[..DENSE_STATES]);
        assert!((pi[0] - 0.5).abs() < 1e-12, "{}", pi[0]);
        // Two rings that never meet (0 ↔ 1, 2 ↔ 3): no unique solution, so the observed
        // shares stand in, 1 : 2 : 3 : 4 of 10.
        let apart = vec![
            vec![(1, 1.0)],
            vec![(0, 1.0)],
            vec![(3, 1.0)],
            vec![(2, 1.0)],
        ];
        let pi = stationary(&apart, &[1.0, 2.0, 3.0, 4.0]);
        for (k, want) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
            assert!((pi[k] - want).abs() < 1e-15, "{pi:?}");
        }
    }

    #[test]
    fn options_without_an_order_are_first_order() {
        let o: MarkovOptions =
            serde_json::from_str(r#"{"step_s": 1, "speed_bin_kmh": 5, "accel_bin_mps2": 0.25}"#)
                .unwrap();
        assert_eq!(o, MarkovOptions::default());
    }
}
