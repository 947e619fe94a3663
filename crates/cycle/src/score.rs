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

#[cfg(test)]
mod tests {
    use rand::{RngCore, SeedableRng};

    use super::*;
    use crate::stats::{stats, StatsOptions};
    use crate::Cycle;

    /// Steady 10 m/s for 10 s: every speed statistic of it is 10 m/s, by hand.
    fn steady_population() -> CycleStats {
        let c = Cycle::new("steady", vec![0.0, 10.0], vec![10.0, 10.0]).unwrap();
        stats(&c, &StatsOptions::default()).unwrap()
    }

    /// A scorer of the SAFD part only, on a four-bin population distribution (shares, not %).
    fn safd_scorer(w_safd: f64, pop_safd: Vec<f64>) -> Scorer {
        let p2 = pop_safd.iter().map(|p| p * p).sum();
        Scorer {
            pop: [0.0; Param::ALL.len()],
            active: Vec::new(),
            w_safd,
            pop_safd,
            p2,
        }
    }

    #[test]
    fn scalar_part_is_the_weighted_sum_of_absolute_deviations() {
        let mut w = Weights::none();
        w.set(Param::AvgSpeed, 2.0).unwrap();
        w.set(Param::AvgRunningSpeed, 1.0).unwrap();
        let scorer = Scorer::new(&steady_population(), &w);
        // 110 m in 10 s, never idle: 11 m/s average and running speed against the population's
        // 10 m/s, +10 % each; 2·10 + 1·10 = 30.
        let fast = Sums {
            duration_s: 10.0,
            distance_m: 110.0,
            ..Sums::ZERO
        };
        assert!(
            (scorer.scalar(&fast) - 30.0).abs() < 1e-9,
            "{}",
            scorer.scalar(&fast)
        );
        // 90 m: −10 % each, the same 30 (absolute deviations).
        let slow = Sums {
            distance_m: 90.0,
            ..fast
        };
        assert!(
            (scorer.scalar(&slow) - 30.0).abs() < 1e-9,
            "{}",
            scorer.scalar(&slow)
        );
        // The SAFD weight is not a scalar term.
        assert!(!scorer.wants_safd());
    }

    #[test]
    fn safd_part_is_the_weighted_squared_difference_and_resets_its_buffers() {
        // Population shares p = (0.5, 0.5, 0, 0), Σp² = 0.5. The candidate spends 10 s in bin 0
        // and 10 s in bin 2 of 20 s: c = (0.5, 0, 0.5, 0), Σ(c − p)² = 0 + 0.25 + 0.25 + 0 = 0.5,
        // so the difference is 0.5 / 0.5 × 100 = 100 %, × weight 2 = 200.
        let s = safd_scorer(2.0, vec![0.5, 0.5, 0.0, 0.0]);
        assert!(s.wants_safd());
        let mut acc = vec![10.0, 0.0, 10.0, 0.0];
        let mut touched = vec![0, 2];
        let part = s.safd_part(20.0, &mut acc, &mut touched);
        assert!((part - 200.0).abs() < 1e-9, "{part}");
        assert_eq!(acc, vec![0.0; 4]);
        assert!(touched.is_empty());
        // The same distribution: 0 %.
        let mut acc = vec![10.0, 10.0, 0.0, 0.0];
        let mut touched = vec![0, 1];
        assert!(s.safd_part(20.0, &mut acc, &mut touched).abs() < 1e-12);
        // No time at all: c = 0 everywhere (touched bins too), Σ(c − p)² = Σp², 100 % × 2.
        let mut acc = vec![0.0; 4];
        let part = s.safd_part(0.0, &mut acc, &mut vec![0, 1]);
        assert!((part - 200.0).abs() < 1e-9, "{part}");
        // safd_term from x = Σ(c − p)² = 0.25: 0.25 / 0.5 × 100 × 2 = 100.
        assert!(
            (s.safd_term(0.25) - 100.0).abs() < 1e-9,
            "{}",
            s.safd_term(0.25)
        );
    }

    #[test]
    fn safd_part_is_zero_without_weight_or_population_distribution() {
        for s in [
            safd_scorer(0.0, vec![0.5, 0.5, 0.0, 0.0]),
            safd_scorer(1.0, vec![0.0; 4]),
        ] {
            let mut acc = vec![10.0, 0.0, 10.0, 0.0];
            let mut touched = vec![0, 2];
            assert_eq!(s.safd_part(20.0, &mut acc, &mut touched), 0.0);
            // The buffers are reset on this path too.
            assert_eq!(acc, vec![0.0; 4]);
            assert!(touched.is_empty());
            assert_eq!(s.safd_term(0.25), 0.0);
        }
        assert!(!safd_scorer(0.0, vec![0.5, 0.5, 0.0, 0.0]).wants_safd());
    }

    #[test]
    fn a_candidate_stream_is_the_base_seed_on_stream_index() {
        // rand_chacha's own definition: same seed, stream number = candidate index.
        let base = ChaCha8Rng::seed_from_u64(7);
        for index in [0, 1, 41] {
            let r = stream(&base, index);
            assert_eq!(r.get_seed(), base.get_seed());
            assert_eq!(r.get_stream(), index);
        }
        let (mut a, mut b) = (stream(&base, 1), stream(&base, 2));
        assert_ne!(a.next_u64(), b.next_u64());
    }

    #[test]
    fn top_keeps_the_lowest_scores_in_order_ties_by_index() {
        let mut t = Top::new(3);
        for (score, index) in [(5.0, 0), (1.0, 1), (3.0, 2), (4.0, 3), (0.0, 4), (3.0, 1)] {
            t.offer(score, index);
        }
        // All six sorted by (score, index): (0,4) (1,1) (3,1) (3,2) (4,3) (5,0); keep three.
        assert_eq!(t.items, vec![(0.0, 4), (1.0, 1), (3.0, 1)]);
        // A worse score than the third does not enter; a better one pushes (3,1) out.
        t.offer(3.5, 9);
        assert_eq!(t.items, vec![(0.0, 4), (1.0, 1), (3.0, 1)]);
        t.offer(2.0, 8);
        assert_eq!(t.items, vec![(0.0, 4), (1.0, 1), (2.0, 8)]);

        let mut other = Top::new(3);
        other.offer(0.5, 20);
        other.offer(9.0, 21);
        // The union's three lowest: (0,4) (0.5,20) (1,1).
        assert_eq!(t.merge(other).items, vec![(0.0, 4), (0.5, 20), (1.0, 1)]);
    }
}
