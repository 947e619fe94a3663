//! Scoring candidates from their additive sums and sparse SAFD during a search, the
//! reproducible random stream of each candidate, and the best few kept while searching; shared
//! by the micro-trip search (`crate::build`) and the Markov generator (`crate::markov`).

use rand_chacha::ChaCha8Rng;

use crate::assess::{deviation_pct, Weights};
use crate::stats::{CycleStats, Param, Sums};

/// Scores candidates from their sums and sparse SAFD.
pub(crate) struct Scorer {
    pop: [f64; Param::ALL.len()],
    active: Vec<(Param, f64)>,
    w_safd: f64,
    pub(crate) pop_safd: Vec<f64>,
    pub(crate) p2: f64,
}

impl Scorer {
    pub(crate) fn new(population: &CycleStats, weights: &Weights) -> Self {
        let mut pop = [0.0; Param::ALL.len()];
        for p in Param::ALL {
            pop[p as usize] = population.value(p);
        }
        let pop_safd: Vec<f64> = population.safd.time_pct.iter().map(|x| x / 100.0).collect();
        let p2 = pop_safd.iter().map(|p| p * p).sum();
        Scorer {
            pop,
            active: weights
                .active()
                .filter(|&p| !p.is_distribution())
                .map(|p| (p, weights.get(p)))
                .collect(),
            w_safd: weights.get(Param::Safd),
            pop_safd,
            p2,
        }
    }

    /// Score without the SAFD part.
    #[inline]
    pub(crate) fn scalar(&self, s: &Sums) -> f64 {
        self.active
            .iter()
            .map(|&(p, w)| w * deviation_pct(s.value(p), self.pop[p as usize]).abs())
            .sum()
    }

    /// The SAFD part from seconds accumulated in `acc` at the bins listed in `touched`; resets
    /// both.
    #[inline]
    pub(crate) fn safd_part(
        &self,
        duration_s: f64,
        acc: &mut [f64],
        touched: &mut Vec<u32>,
    ) -> f64 {
        if self.w_safd <= 0.0 || self.p2 <= 0.0 {
            for &b in touched.iter() {
                acc[b as usize] = 0.0;
            }
            touched.clear();
            return 0.0;
        }
        let inv = if duration_s > 0.0 {
            1.0 / duration_s
        } else {
            0.0
        };
        let mut x = self.p2;
        for &b in touched.iter() {
            let c = acc[b as usize] * inv;
            let p = self.pop_safd[b as usize];
            x += (c - p) * (c - p) - p * p;
            acc[b as usize] = 0.0;
        }
        touched.clear();
        self.w_safd * (x.max(0.0) / self.p2 * 100.0)
    }

    /// The weighted SAFD difference from `x = Σ(c − p)²`.
    #[inline]
    pub(crate) fn safd_term(&self, x: f64) -> f64 {
        if self.p2 > 0.0 {
            self.w_safd * (x.max(0.0) / self.p2 * 100.0)
        } else {
            0.0
        }
    }

    pub(crate) fn wants_safd(&self) -> bool {
        self.w_safd > 0.0
    }
}

/// The stream of candidate `index`.
pub(crate) fn stream(base: &ChaCha8Rng, index: u64) -> ChaCha8Rng {
    let mut r = base.clone();
    r.set_stream(index);
    r
}

/// Keeps the `n` lowest (score, index) pairs, sorted.
#[derive(Debug, Clone, Default)]
pub(crate) struct Top {
    n: usize,
    pub(crate) items: Vec<(f64, u64)>,
}

impl Top {
    pub(crate) fn new(n: usize) -> Self {
        Top {
            n,
            items: Vec::with_capacity(n + 1),
        }
    }

    #[inline]
    pub(crate) fn offer(&mut self, score: f64, index: u64) {
        let key = (score, index);
        let less = |a: &(f64, u64), b: &(f64, u64)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        if self.items.len() == self.n {
            match self.items.last() {
                Some(worst) if less(&key, worst).is_lt() => {}
                _ => return,
            }
        }
        let pos = self.items.partition_point(|x| less(x, &key).is_lt());
        self.items.insert(pos, key);
        self.items.truncate(self.n);
    }

    pub(crate) fn merge(mut self, other: Top) -> Top {
        for (s, i) in other.items {
            self.offer(s, i);
        }
        self
    }
}
