//! Snippets: the micro-trips at a trace's ends that start or end moving (a log switched on or
//! off while driving), made drawable by ramping the moving end to rest.
//!
//! Rule (this tool's, in the spirit of the "snippet" cycle-building methods that cut real
//! driving into pieces other than stop-to-stop micro-trips and stitch them where speeds meet;
//! cited from memory, no paper at hand): a piece that starts moving at `v₀` gets, before it,
//! [`Thresholds::min_stop_s`] at rest (so that where it is joined after another piece there is a
//! stop, as at the start of any micro-trip) and a straight ramp from 0 to `v₀` at the
//! population's average acceleration; a piece that ends moving at `v₁` gets a straight ramp to
//! 0 at the population's average deceleration. Ramps are sampled every second and end exactly
//! at rest. The population's statistics are those of the traces as logged; only the candidate
//! pieces carry the ramps. Off by default; `--snippets` (`BuildOptions::snippets`) turns it on.

use crate::microtrip::{MicroTrip, Place};
use crate::stats::{CycleStats, Param, StatsOptions, Sums, Thresholds};
use crate::{Cycle, CycleError};

/// A ramped piece: its own cycle and its micro-trip over all of it.
pub(crate) struct Snippet {
    /// The piece with its ramps, starting and ending at rest.
    pub(crate) cycle: Cycle,
    /// Its micro-trip (`trace` to be set by the caller), named and numbered as the piece it
    /// comes from.
    pub(crate) trip: MicroTrip,
    /// Time added: idle before, ramps, s.
    pub(crate) ramp_s: f64,
}

/// Times (every second after `t0`) and speeds of a straight ramp from `v` m/s down to 0 at
/// most at `rate` m/s²: it lasts `v/rate` rounded up to whole seconds (so a 1 Hz trace stays on
/// its grid), at the rate that makes it end at rest on its last second.
fn ramp_down(t0: f64, v: f64, rate: f64) -> (Vec<f64>, Vec<f64>) {
    // Rounding noise of v/rate does not add a second.
    let n = (v / rate - 1e-9).ceil().max(1.0);
    let r = v / n;
    let (t, s) = (1..=n as u64)
        .map(|k| {
            let k = k as f64;
            (t0 + k, if k < n { v - r * k } else { 0.0 })
        })
        .unzip();
    (t, s)
}

/// The snippets of every micro-trip of `trips` that is not usable because it starts or ends
/// moving. Empty when the population never accelerates or decelerates (no rate to ramp at).
pub(crate) fn snippets(
    population: &[Cycle],
    trips: &[MicroTrip],
    pop: &CycleStats,
    opts: &StatsOptions,
) -> Result<Vec<Snippet>, CycleError> {
    let accel = pop.value(Param::AvgAccel);
    let decel = -pop.value(Param::AvgDecel);
    if !(accel.is_finite() && accel > 0.0 && decel.is_finite() && decel > 0.0) {
        return Ok(Vec::new());
    }
    let th: &Thresholds = &opts.thresholds;
    let grid = opts.safd.grid();
    let mut out = Vec::new();
    for m in trips.iter().filter(|m| !m.usable()) {
        let Some(c) = population.get(m.trace) else {
            continue;
        };
        if m.last_sample >= c.len() || m.first_sample >= m.last_sample {
            continue;
        }
        let piece = m.first_sample..=m.last_sample;
        let (mut t, mut v) = (Vec::new(), Vec::new());
        let t_first = c.time_s[m.first_sample];
        if !m.starts_at_rest {
            // Idle, then the mirror image of a ramp down at the average acceleration.
            let v0 = c.speed_mps[m.first_sample];
            let (rt, rv) = ramp_down(0.0, v0, accel);
            let up_s = rt.last().copied().unwrap_or(0.0);
            let start = t_first - up_s - th.min_stop_s;
            t.push(start);
            v.push(0.0);
            if th.min_stop_s > 0.0 {
                t.push(start + th.min_stop_s);
                v.push(0.0);
            }
            for (dt, s) in rt.iter().rev().skip(1).zip(rv.iter().rev().skip(1)) {
                t.push(t_first - dt);
                v.push(*s);
            }
        }
        t.extend(piece.clone().map(|i| c.time_s[i]));
        v.extend(piece.map(|i| c.speed_mps[i]));
        let mut ends_ramped = false;
        if !m.ends_at_rest {
            let v1 = c.speed_mps[m.last_sample];
            let (rt, rv) = ramp_down(c.time_s[m.last_sample], v1, decel);
            t.extend(rt);
            v.extend(rv);
            ends_ramped = true;
        }
        let ramp_s = (t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0))
            - (c.time_s[m.last_sample] - t_first);
        let cycle = Cycle::new(format!("{} #{} (snippet)", c.name, m.index), t, v)?;
        let last = cycle.len() - 1;
        let mut sums = Sums::over(&cycle, 0, last, th, &grid, |_, _| {});
        // The stops the piece closes in its trace (on its own, the stop it closes is cut short
        // at its first sample), plus the one its ramp down ends in.
        sums.stops = m.sums.stops + f64::from(u8::from(ends_ramped));
        sums.microtrips = 1.0;
        let trip = MicroTrip::new(
            Place {
                trace: m.trace,
                trace_name: m.trace_name.clone(),
                index: m.index,
                first_sample: 0,
                last_sample: last,
                start_s: cycle.time_s[0],
                end_s: cycle.time_s[last],
                starts_at_rest: true,
                ends_at_rest: true,
                ends_in_stop: m.ends_in_stop || ends_ramped,
            },
            sums,
        );
        out.push(Snippet {
            cycle,
            trip,
            ramp_s,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.5 m/s² from 2 m/s: 4 s, samples at 1, 2, 3 s (1.5, 1.0, 0.5 m/s) and 0 at 4 s.
    #[test]
    fn a_ramp_ends_exactly_at_rest() {
        let (t, v) = ramp_down(10.0, 2.0, 0.5);
        assert_eq!(t, vec![11.0, 12.0, 13.0, 14.0]);
        assert_eq!(v, vec![1.5, 1.0, 0.5, 0.0]);
        // 3 m/s at 2 m/s²: 1.5 s rounds up to 2 s at 1.5 m/s²: 1.5 m/s at 1 s, rest at 2 s.
        let (t, v) = ramp_down(0.0, 3.0, 2.0);
        assert_eq!(t, vec![1.0, 2.0]);
        assert_eq!(v, vec![1.5, 0.0]);
    }

    /// A trace cruising at 10 m/s for 60 s with a stop in the middle: its first piece starts
    /// moving and its last ends moving. With mean acceleration and deceleration of the trace
    /// (by hand below), each becomes a snippet at rest at both ends, keeping its logged samples.
    #[test]
    fn pieces_that_start_or_end_moving_are_ramped_to_rest() {
        let mut v = vec![10.0; 20];
        v.extend([5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0]);
        v.extend(vec![10.0; 20]);
        let t: Vec<f64> = (0..v.len()).map(|i| i as f64).collect();
        let c = Cycle::new("cruise-stop-cruise", t, v.clone()).unwrap();
        let opts = StatsOptions::default();
        let trips = crate::split_microtrips(&c, 0, &opts.thresholds).unwrap();
        assert_eq!(trips.len(), 2);
        assert!(!trips[0].starts_at_rest && !trips[1].ends_at_rest);
        let pop = crate::stats(&c, &opts).unwrap();
        // 5 m/s² over the two 1 s steps down and up: average acceleration and deceleration
        // magnitudes 5 m/s², so a 10 m/s end ramps over 2 s (5 m/s at 1 s, rest at 2 s).
        assert!(
            (pop.avg_accel_mps2 - 5.0).abs() < 1e-9,
            "{}",
            pop.avg_accel_mps2
        );
        let s = snippets(&[c], &trips, &pop, &opts).unwrap();
        assert_eq!(s.len(), 2);
        let first = &s[0].cycle;
        // Idle for the shortest stop, the ramp up, then the logged samples from 10 m/s.
        let n0 = opts.thresholds.min_stop_s;
        assert_eq!(first.speed_mps[..4], [0.0, 0.0, 5.0, 10.0]);
        assert_eq!(first.time_s[1] - first.time_s[0], n0);
        assert_eq!(s[0].ramp_s, n0 + 2.0);
        let last = &s[1].cycle;
        assert_eq!(last.speed_mps[last.len() - 3..], [10.0, 5.0, 0.0]);
        assert_eq!(s[1].ramp_s, 2.0);
        assert!(s.iter().all(|x| x.trip.usable()));
        // The first piece closes the trace's stop; the second closes none, and its ramp ends
        // in one.
        assert_eq!(s[0].trip.sums.stops, 1.0);
        assert_eq!(s[1].trip.sums.stops, 1.0);
    }
}
