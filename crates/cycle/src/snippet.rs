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
//! pieces carry the ramps. `--no-snippets` (`BuildOptions::snippets = false`) leaves such pieces
//! out as before.

use crate::microtrip::MicroTrip;
use crate::stats::{cut, CycleStats, Param, StatsOptions, Sums, Thresholds};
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

/// Times (after `t0`, every second, ending at `t0 + v/rate`) and speeds of a straight ramp from
/// `v` m/s down to 0 at `rate` m/s².
fn ramp_down(t0: f64, v: f64, rate: f64) -> (Vec<f64>, Vec<f64>) {
    let dur = v / rate;
    let (mut t, mut s) = (Vec::new(), Vec::new());
    let mut k = 1.0;
    // Steps closer than 1 ms to the end merge into it.
    while k < dur - 1e-3 {
        t.push(t0 + k);
        s.push(v - rate * k);
        k += 1.0;
    }
    t.push(t0 + dur);
    s.push(0.0);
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
            let up_s = v0 / accel;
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
        // Stops as `split_microtrips` counts them: those the piece closes, plus the one its
        // ramp down ends in.
        let cuts = cut(&cycle.time_s, &cycle.speed_mps, th);
        sums.stops = cuts.stops.iter().filter(|&&s| s > 0 && s <= last).count() as f64
            + f64::from(u8::from(ends_ramped));
        sums.microtrips = 1.0;
        let trip = MicroTrip {
            trace: m.trace,
            trace_name: m.trace_name.clone(),
            index: m.index,
            first_sample: 0,
            last_sample: last,
            start_s: cycle.time_s[0],
            end_s: cycle.time_s[last],
            duration_s: sums.duration_s,
            distance_m: sums.distance_m,
            avg_speed_mps: if sums.duration_s > 0.0 {
                sums.distance_m / sums.duration_s
            } else {
                0.0
            },
            max_speed_mps: sums.max_speed_mps,
            idle_s: sums.idle_s,
            starts_at_rest: true,
            ends_at_rest: true,
            ends_in_stop: m.ends_in_stop || ends_ramped,
            group: 0,
            sums,
        };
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
        // 3 m/s at 2 m/s²: 1.5 s, one sample at 1 s (1 m/s) and rest at 1.5 s.
        let (t, v) = ramp_down(0.0, 3.0, 2.0);
        assert_eq!(t, vec![1.0, 1.5]);
        assert_eq!(v, vec![1.0, 0.0]);
    }
}
