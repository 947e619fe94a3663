//! Micro-trips clustered by their statistics (`--method cluster`): k-means on standardised
//! statistics, then the random draw of [`crate::build`] with the clusters in place of the speed
//! groups, each cluster drawn in proportion to its share of the micro-trips' time.
//!
//! The approach is that of Fotouhi & Montazeri-Gh, *Tehran driving cycle development using the
//! k-means clustering method*, Scientia Iranica 20 (2013), who cluster micro-trips by average
//! speed, maximum speed, duration, idle share and acceleration statistics and build the cycle
//! from the clusters in proportion to their time (cited from memory; the feature list here is
//! this tool's). Features: duration, average and average running speed, maximum speed, average
//! acceleration and deceleration, idle, acceleration, deceleration and cruise shares, RPA and
//! PKE, each standardised to zero mean and unit variance over the micro-trips (a feature that
//! does not vary is left at 0). Initial centres by k-means++ from the seed; Lloyd iterations
//! until no micro-trip changes cluster (at most 100).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::build::Pool;
use crate::microtrip::MicroTrip;
use crate::score::stream;
use crate::stats::Param;
use crate::CycleError;

/// The statistics clustered on, besides the duration.
const FEATURES: [Param; 10] = [
    Param::AvgSpeed,
    Param::AvgRunningSpeed,
    Param::MaxSpeed,
    Param::AvgAccel,
    Param::AvgDecel,
    Param::IdlePct,
    Param::AccelPct,
    Param::DecelPct,
    Param::CruisePct,
    Param::Rpa,
];

/// Standardised features of every micro-trip (PKE appended to [`FEATURES`], duration first).
fn features(trips: &[MicroTrip]) -> Vec<Vec<f64>> {
    let mut x: Vec<Vec<f64>> = trips
        .iter()
        .map(|m| {
            let mut f = vec![m.duration_s];
            f.extend(FEATURES.iter().map(|&p| m.sums.value(p)));
            f.push(m.sums.value(Param::Pke));
            f.iter_mut()
                .for_each(|v| *v = if v.is_finite() { *v } else { 0.0 });
            f
        })
        .collect();
    let n = x.len().max(1) as f64;
    let dim = x.first().map_or(0, Vec::len);
    for j in 0..dim {
        let mean = x.iter().map(|f| f[j]).sum::<f64>() / n;
        let sd = (x.iter().map(|f| (f[j] - mean).powi(2)).sum::<f64>() / n).sqrt();
        for f in x.iter_mut() {
            f[j] = if sd > 0.0 { (f[j] - mean) / sd } else { 0.0 };
        }
    }
    x
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// k-means of `x` into `k` clusters (see the module documentation); the cluster of each point.
pub(crate) fn kmeans(x: &[Vec<f64>], k: usize, seed: u64) -> Vec<usize> {
    let n = x.len();
    let k = k.min(n).max(1);
    if n == 0 {
        return Vec::new();
    }
    let mut rng = stream(&ChaCha8Rng::seed_from_u64(seed), u64::MAX - 1);
    // k-means++: the first centre uniformly, each next one with probability ∝ squared distance
    // to the nearest centre chosen.
    let mut centres: Vec<Vec<f64>> = vec![x[rng.gen_range(0..n)].clone()];
    while centres.len() < k {
        let d: Vec<f64> = x
            .iter()
            .map(|p| {
                centres
                    .iter()
                    .map(|c| dist2(p, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let total: f64 = d.iter().sum();
        if total <= 0.0 {
            break;
        }
        let mut r = rng.gen_range(0.0..total);
        let mut pick = n - 1;
        for (i, di) in d.iter().enumerate() {
            if r < *di {
                pick = i;
                break;
            }
            r -= di;
        }
        centres.push(x[pick].clone());
    }
    let mut assign = vec![usize::MAX; n];
    for _ in 0..100 {
        let mut changed = false;
        for (i, p) in x.iter().enumerate() {
            let best = (0..centres.len())
                .min_by(|&a, &b| dist2(p, &centres[a]).total_cmp(&dist2(p, &centres[b])))
                .unwrap_or(0);
            if assign[i] != best {
                assign[i] = best;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<&Vec<f64>> = x
                .iter()
                .zip(&assign)
                .filter(|(_, &a)| a == c)
                .map(|(p, _)| p)
                .collect();
            if members.is_empty() {
                continue;
            }
            for (j, v) in centre.iter_mut().enumerate() {
                *v = members.iter().map(|p| p[j]).sum::<f64>() / members.len() as f64;
            }
        }
    }
    assign
}

/// Replaces the pool's groups by `k` clusters of all the micro-trips; returns a note on them.
/// Micro-trips of `trace ≥ n_traces` are snippets ([`crate::snippet`]): the time of the piece
/// each stands for counts once, as the snippet's.
pub(crate) fn regroup(
    pool: &mut Pool,
    trips: &[MicroTrip],
    n_traces: usize,
    k: usize,
    seed: u64,
) -> Result<String, CycleError> {
    if k == 0 {
        return Err(CycleError::Options {
            message: "the number of clusters is 0; expected at least 1".into(),
        });
    }
    let assign = kmeans(&features(trips), k, seed);
    let k = assign.iter().copied().max().map_or(1, |m| m + 1);
    let drawable: Vec<u32> = pool.by_group.iter().flatten().copied().collect();
    let mut by_group = vec![Vec::new(); k];
    for &t in &drawable {
        if let Some(&c) = assign.get(t as usize) {
            by_group[c].push(t);
        }
    }
    by_group.iter_mut().for_each(|v| v.sort_unstable());
    let twins: std::collections::HashSet<(&str, usize)> = trips
        .iter()
        .filter(|m| m.trace >= n_traces)
        .map(|m| (m.trace_name.as_str(), m.index))
        .collect();
    let mut time = vec![0.0; k];
    for (m, &c) in trips.iter().zip(&assign) {
        let replaced = m.trace < n_traces && twins.contains(&(m.trace_name.as_str(), m.index));
        if !replaced {
            time[c] += m.duration_s;
        }
    }
    let all_s: f64 = time.iter().sum();
    let mut share: Vec<f64> = (0..k)
        .map(|c| if by_group[c].is_empty() { 0.0 } else { time[c] })
        .collect();
    let s: f64 = share.iter().sum();
    if s > 0.0 {
        share.iter_mut().for_each(|x| *x /= s);
    }
    let desc: Vec<String> = (0..k)
        .map(|c| {
            format!(
                "{} ({} drawable, {:.1} % of the time)",
                assign.iter().filter(|&&a| a == c).count(),
                by_group[c].len(),
                if all_s > 0.0 {
                    time[c] / all_s * 100.0
                } else {
                    0.0
                }
            )
        })
        .collect();
    pool.by_group = by_group;
    pool.share = share;
    Ok(format!(
        "k-means: {k} clusters of the micro-trips on standardised statistics: {}",
        desc.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two tight blobs far apart: k = 2 separates them whatever the seed.
    #[test]
    fn two_blobs_are_two_clusters() {
        let x: Vec<Vec<f64>> = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2]
            .iter()
            .map(|&v| vec![v, -v])
            .collect();
        for seed in 0..5 {
            let a = kmeans(&x, 2, seed);
            assert_eq!(a[0], a[1]);
            assert_eq!(a[1], a[2]);
            assert_eq!(a[3], a[4]);
            assert_eq!(a[4], a[5]);
            assert_ne!(a[0], a[3]);
        }
    }
}
