//! Micro-trips: a trace cut at its stops, and micro-trips grouped by average speed.
//!
//! A *stop* is a run of idle samples (slower than [`Thresholds::idle_speed_kmh`]) that comes
//! after the vehicle has moved and during which the speed line (straight between samples) stays
//! below the idle speed for at least [`Thresholds::min_stop_s`]: from where the line down from
//! the last moving sample crosses the idle speed to where the line up to the next moving sample
//! crosses it (or to the last sample). So a stop lasts the same at any sampling of the line; two
//! samples at 0 between samples at 10 km/h, 1 s apart, idle for 1.2 s.
//!
//! A *micro-trip* is the leading idle of a stop plus the motion up to the next stop: the trace is
//! cut at the first sample of each stop, and neighbouring micro-trips share that sample. The first
//! micro-trip starts at the first sample; the last keeps the trailing idle. A crawl between two
//! stops that never reaches [`Thresholds::creep_speed_kmh`] is not a micro-trip of its own: it
//! belongs to the stop (GPS speeds of a car inching forward in a queue would otherwise cut one
//! stop into several).
//!
//! Because neighbours share their cut sample and every interval belongs to exactly one
//! micro-trip, re-joining the micro-trips of a trace gives back the trace sample for sample.

use serde::{Deserialize, Serialize};

use crate::stats::{cut, Safd, SafdBins, Sums, Thresholds};
use crate::{Cycle, CycleError, KMH_PER_MPS};

/// One micro-trip of a population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MicroTrip {
    /// Index of its trace in the population.
    pub trace: usize,
    /// Name of its trace.
    pub trace_name: String,
    /// Position within its trace, from 0.
    pub index: usize,
    /// First sample index in the trace.
    pub first_sample: usize,
    /// Last sample index in the trace (shared with the next micro-trip).
    pub last_sample: usize,
    /// Time of the first sample, s.
    pub start_s: f64,
    /// Time of the last sample, s.
    pub end_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Distance, m.
    pub distance_m: f64,
    /// Distance over duration, m/s.
    pub avg_speed_mps: f64,
    /// Largest speed, m/s.
    pub max_speed_mps: f64,
    /// Idle time (leading idle plus any trailing idle), s.
    pub idle_s: f64,
    /// Starts slower than the idle speed.
    pub starts_at_rest: bool,
    /// Ends slower than the idle speed.
    pub ends_at_rest: bool,
    /// Ends in a stop.
    pub ends_in_stop: bool,
    /// Its speed group (see [`Groups`]); set by [`Groups::assign`].
    pub group: usize,
    /// Additive sums of its intervals.
    pub sums: Sums,
}

/// Where a micro-trip lies in its trace and how it begins and ends; [`MicroTrip::new`] takes
/// its figures from its sums.
pub(crate) struct Place {
    pub trace: usize,
    pub trace_name: String,
    pub index: usize,
    pub first_sample: usize,
    pub last_sample: usize,
    pub start_s: f64,
    pub end_s: f64,
    pub starts_at_rest: bool,
    pub ends_at_rest: bool,
    pub ends_in_stop: bool,
}

impl MicroTrip {
    /// The micro-trip at `p` with the figures of `sums` (group 0 until grouped).
    pub(crate) fn new(p: Place, sums: Sums) -> Self {
        MicroTrip {
            trace: p.trace,
            trace_name: p.trace_name,
            index: p.index,
            first_sample: p.first_sample,
            last_sample: p.last_sample,
            start_s: p.start_s,
            end_s: p.end_s,
            duration_s: sums.duration_s,
            distance_m: sums.distance_m,
            avg_speed_mps: if sums.duration_s > 0.0 {
                sums.distance_m / sums.duration_s
            } else {
                0.0
            },
            max_speed_mps: sums.max_speed_mps,
            idle_s: sums.idle_s,
            starts_at_rest: p.starts_at_rest,
            ends_at_rest: p.ends_at_rest,
            ends_in_stop: p.ends_in_stop,
            group: 0,
            sums,
        }
    }

    /// It can be a piece of a candidate cycle: it starts and ends at rest, so speed stays
    /// continuous wherever it is placed.
    pub fn usable(&self) -> bool {
        self.starts_at_rest && self.ends_at_rest
    }
}

/// Splits a trace into micro-trips (see the module documentation). `trace` is the index stored in
/// each [`MicroTrip::trace`]. Groups are left at 0.
pub fn split_microtrips(
    c: &Cycle,
    trace: usize,
    th: &Thresholds,
) -> Result<Vec<MicroTrip>, CycleError> {
    th.validate()?;
    c.validate()?;
    let grid = SafdBins::default().grid();
    let idle = th.idle_mps();
    let cuts = cut(&c.time_s, &c.speed_mps, th);
    Ok(cuts
        .spans
        .into_iter()
        .enumerate()
        .map(|(k, sp)| {
            let mut sums = Sums::over(c, sp.first, sp.last, th, &grid, |_, _| {});
            // Each stop is counted by the micro-trip it closes (or holds), so the micro-trips of
            // a trace add up to its stops.
            sums.stops = cuts
                .stops
                .iter()
                .filter(|&&s| s > sp.first && s <= sp.last)
                .count() as f64;
            sums.microtrips = 1.0;
            MicroTrip::new(
                Place {
                    trace,
                    trace_name: c.name.clone(),
                    index: k,
                    first_sample: sp.first,
                    last_sample: sp.last,
                    start_s: c.time_s[sp.first],
                    end_s: c.time_s[sp.last],
                    starts_at_rest: c.speed_mps[sp.first] < idle,
                    ends_at_rest: c.speed_mps[sp.last] < idle,
                    ends_in_stop: sp.ends_in_stop,
                },
                sums,
            )
        })
        .collect())
}

/// Splits every trace of a population; micro-trips are numbered per trace.
pub fn split_population(
    population: &[Cycle],
    th: &Thresholds,
) -> Result<Vec<MicroTrip>, CycleError> {
    let mut out = Vec::new();
    for (k, c) in population.iter().enumerate() {
        out.extend(split_microtrips(c, k, th)?);
    }
    Ok(out)
}

/// Joins micro-trips end to end into one cycle named `name`.
///
/// Each micro-trip's samples follow the previous one's, shifted in time so that its first sample
/// falls on the previous last sample; that shared sample is written once, with the previous
/// micro-trip's value (both are at rest). Joining the micro-trips of one trace in order gives back
/// that trace exactly. `population` must be the slice the micro-trips were split from.
pub fn join(
    name: impl Into<String>,
    population: &[Cycle],
    trips: &[&MicroTrip],
) -> Result<Cycle, CycleError> {
    let name = name.into();
    let mut time_s = Vec::new();
    let mut speed_mps = Vec::new();
    let mut grade: Option<Vec<f64>> = None;
    let any_grade = trips
        .iter()
        .any(|m| population.get(m.trace).is_some_and(|c| c.grade.is_some()));
    if any_grade {
        grade = Some(Vec::new());
    }
    for m in trips {
        let c = population.get(m.trace).ok_or_else(|| CycleError::Options {
            message: format!("micro-trip of trace {} outside the population", m.trace),
        })?;
        if m.last_sample >= c.len() || m.first_sample > m.last_sample {
            return Err(CycleError::Options {
                message: format!(
                    "micro-trip {} of {} has samples {}..={} but the trace has {}",
                    m.index,
                    c.name,
                    m.first_sample,
                    m.last_sample,
                    c.len()
                ),
            });
        }
        let skip = usize::from(!time_s.is_empty());
        let offset = match time_s.last() {
            Some(&t_end) => t_end - c.time_s[m.first_sample],
            None => 0.0,
        };
        for i in m.first_sample + skip..=m.last_sample {
            time_s.push(c.time_s[i] + offset);
            speed_mps.push(c.speed_mps[i]);
            if let Some(g) = grade.as_mut() {
                g.push(c.grade_at(i));
            }
        }
    }
    let mut out = Cycle::new(name, time_s, speed_mps)?;
    out.grade = grade;
    Ok(out)
}

/// How micro-trips are grouped by average speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Grouping {
    /// `groups` bins of equal width between the slowest and fastest micro-trip.
    Fixed {
        /// Number of groups.
        groups: usize,
    },
    /// Bins with these inner edges, km/h (ascending); n edges give n + 1 groups.
    Edges {
        /// Inner edges, km/h.
        edges_kmh: Vec<f64>,
    },
    /// `groups` bins holding (nearly) equal numbers of micro-trips.
    Quantiles {
        /// Number of groups.
        groups: usize,
    },
}

impl Default for Grouping {
    fn default() -> Self {
        Grouping::Fixed { groups: 3 }
    }
}

/// How [`GroupingSettings`] chooses the edges from a number of groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum GroupingKind {
    /// Bins of equal width over the population's range of average speeds.
    Fixed,
    /// Bins with equal numbers of micro-trips.
    Quantiles,
}

/// A [`Grouping`] as three flat settings, the form a command line or a settings file gives:
/// a number of groups and how their edges are chosen, or explicit edges, which win. With the
/// `clap` feature, `microtrips`' and `build`'s `--groups`, `--grouping` and `--group-edges-kmh`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct GroupingSettings {
    /// Number of speed groups.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = GroupingSettings::default().groups))]
    pub groups: usize,
    /// How the group edges are chosen.
    #[cfg_attr(feature = "clap", arg(long, value_enum,
        default_value_t = GroupingSettings::default().grouping))]
    pub grouping: GroupingKind,
    /// Explicit inner group edges of average speed, km/h (e.g. `15,30`); overrides the two above.
    #[cfg_attr(
        feature = "clap",
        arg(long, value_name = "KMH,…", value_delimiter = ',')
    )]
    pub group_edges_kmh: Vec<f64>,
}

impl Default for GroupingSettings {
    /// [`Grouping::default`]'s three fixed groups.
    fn default() -> Self {
        GroupingSettings {
            groups: 3,
            grouping: GroupingKind::Fixed,
            group_edges_kmh: Vec::new(),
        }
    }
}

impl GroupingSettings {
    /// The grouping the settings describe: the edges when any are given, else `groups` bins.
    pub fn grouping(&self) -> Grouping {
        if !self.group_edges_kmh.is_empty() {
            return Grouping::Edges {
                edges_kmh: self.group_edges_kmh.clone(),
            };
        }
        let groups = self.groups;
        match self.grouping {
            GroupingKind::Fixed => Grouping::Fixed { groups },
            GroupingKind::Quantiles => Grouping::Quantiles { groups },
        }
    }
}

/// Speed groups: bin edges and per-group totals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Groups {
    /// Group `k` holds average speeds in `[edges_kmh[k], edges_kmh[k+1])` (the last also its
    /// upper edge; the outer edges are the population's range).
    pub edges_kmh: Vec<f64>,
    /// Per group: micro-trips, usable ones, time and share of the population's time.
    pub groups: Vec<GroupInfo>,
}

/// One speed group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupInfo {
    /// Group index.
    pub group: usize,
    /// Lower edge of average speed, km/h.
    pub lo_kmh: f64,
    /// Upper edge, km/h.
    pub hi_kmh: f64,
    /// Micro-trips in it.
    pub microtrips: usize,
    /// Of those, the ones that start and end at rest.
    pub usable: usize,
    /// Their total duration, s.
    pub duration_s: f64,
    /// Share of the population's time, %.
    pub time_pct: f64,
}

impl Groups {
    /// Computes the groups of `trips` and writes each trip's group into it.
    pub fn assign(trips: &mut [MicroTrip], how: &Grouping) -> Result<Groups, CycleError> {
        if trips.is_empty() {
            return Err(CycleError::Options {
                message: "no micro-trips to group".into(),
            });
        }
        let speeds: Vec<f64> = trips
            .iter()
            .map(|m| m.avg_speed_mps * KMH_PER_MPS)
            .collect();
        let lo = speeds.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = speeds.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let edges = match how {
            Grouping::Fixed { groups } | Grouping::Quantiles { groups } if *groups == 0 => {
                return Err(CycleError::Options {
                    message: "the number of groups must be at least 1".into(),
                })
            }
            Grouping::Fixed { groups } => {
                let w = (hi - lo) / *groups as f64;
                (0..=*groups).map(|k| lo + w * k as f64).collect::<Vec<_>>()
            }
            Grouping::Edges { edges_kmh } => {
                if edges_kmh.iter().any(|e| !e.is_finite())
                    || edges_kmh.windows(2).any(|w| w[1] <= w[0])
                {
                    return Err(CycleError::Options {
                        message: format!(
                            "group edges {edges_kmh:?} km/h must be finite and strictly ascending"
                        ),
                    });
                }
                let mut e = vec![lo.min(edges_kmh.first().copied().unwrap_or(lo))];
                e.extend(edges_kmh.iter().copied());
                e.push(hi.max(edges_kmh.last().copied().unwrap_or(hi)));
                e
            }
            Grouping::Quantiles { groups } => {
                let mut s = speeds.clone();
                s.sort_by(f64::total_cmp);
                let mut e = vec![lo];
                for k in 1..*groups {
                    e.push(s[(k * s.len()) / groups]);
                }
                e.push(hi);
                e
            }
        };
        let n = edges.len() - 1;
        let mut infos: Vec<GroupInfo> = (0..n)
            .map(|k| GroupInfo {
                group: k,
                lo_kmh: edges[k],
                hi_kmh: edges[k + 1],
                microtrips: 0,
                usable: 0,
                duration_s: 0.0,
                time_pct: 0.0,
            })
            .collect();
        let total: f64 = trips.iter().map(|m| m.duration_s).sum();
        for (m, v) in trips.iter_mut().zip(speeds) {
            // The first inner edge above v; equal to an edge goes to the upper group.
            let g = edges[1..n].iter().take_while(|&&e| v >= e).count();
            m.group = g;
            let gi = &mut infos[g];
            gi.microtrips += 1;
            gi.usable += usize::from(m.usable());
            gi.duration_s += m.duration_s;
        }
        for gi in &mut infos {
            gi.time_pct = if total > 0.0 {
                gi.duration_s / total * 100.0
            } else {
                0.0
            };
        }
        Ok(Groups {
            edges_kmh: edges,
            groups: infos,
        })
    }
}

/// SAFD of a set of micro-trips, used by the listing and the tests.
pub fn safd_of(
    population: &[Cycle],
    trips: &[&MicroTrip],
    th: &Thresholds,
    bins: SafdBins,
) -> Safd {
    let grid = bins.grid();
    let mut hist = vec![0.0; grid.len()];
    let mut dur = 0.0;
    for m in trips {
        if let Some(c) = population.get(m.trace) {
            let s = Sums::over(c, m.first_sample, m.last_sample, th, &grid, |b, dt| {
                hist[b] += dt
            });
            dur += s.duration_s;
        }
    }
    Safd::from_seconds(bins, &hist, dur)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grouping_settings_edges_win_over_the_count() {
        assert_eq!(GroupingSettings::default().grouping(), Grouping::default());
        let quantiles = GroupingSettings {
            groups: 4,
            grouping: GroupingKind::Quantiles,
            group_edges_kmh: Vec::new(),
        };
        assert_eq!(quantiles.grouping(), Grouping::Quantiles { groups: 4 });
        let edges = GroupingSettings {
            group_edges_kmh: vec![15.0, 30.0],
            ..quantiles
        };
        assert_eq!(
            edges.grouping(),
            Grouping::Edges {
                edges_kmh: vec![15.0, 30.0]
            }
        );
    }

    fn kmh(name: &str, t: &[f64], v: &[f64]) -> Cycle {
        Cycle::new(
            name,
            t.to_vec(),
            v.iter().map(|x| x / KMH_PER_MPS).collect(),
        )
        .unwrap()
    }

    fn ones(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64).collect()
    }

    #[test]
    fn a_stop_and_a_trailing_idle_make_two_microtrips() {
        // idle 3 s, move, stop 4 s, move, stop 3 s at the end.
        let v = [
            0., 0., 0., 20., 30., 20., 0., 0., 0., 0., 10., 40., 10., 0., 0., 0.,
        ];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        // Stop at sample 6: the speed line is below 1 km/h from 5.95 s (on 20 → 0 km/h) to
        // 9.1 s (on 0 → 10 km/h), 3.15 s. The trailing idle (12.9–15 s, 2.1 s) is kept in the
        // last micro-trip and counts as its stop.
        let ranges: Vec<_> = m.iter().map(|m| (m.first_sample, m.last_sample)).collect();
        assert_eq!(ranges, vec![(0, 6), (6, 15)]);
        assert!(m[0].ends_in_stop && m[1].ends_in_stop);
        assert!(m.iter().all(MicroTrip::usable));
        // Idle time is the time the speed line is below 1 km/h: 6–9 (3 s), 0.1 s of each of the
        // ramps 0 → 10 km/h and 10 → 0 km/h, 13–15 (2 s).
        assert!(
            (m[1].idle_s - (3.0 + 0.1 + 0.1 + 2.0)).abs() < 1e-12,
            "{}",
            m[1].idle_s
        );
    }

    #[test]
    fn a_short_idle_is_not_a_stop() {
        // One idle sample (1 s) in the middle: below the 2 s minimum, no cut.
        let v = [0., 0., 20., 0., 20., 0., 0., 0.];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert_eq!(m.len(), 1);
        assert!(m[0].ends_in_stop);
    }

    #[test]
    fn a_crawl_between_stops_belongs_to_the_stop() {
        // Stop, crawl at 3 km/h (< 5 km/h creep), stop again, then drive: one cut, at the first stop.
        let v = [
            0., 30., 0., 0., 0., 3., 3., 0., 0., 0., 30., 40., 0., 0., 0.,
        ];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        let ranges: Vec<_> = m.iter().map(|m| (m.first_sample, m.last_sample)).collect();
        assert_eq!(ranges, vec![(0, 2), (2, 14)]);
    }

    #[test]
    fn a_trace_without_stops_is_one_microtrip_that_is_not_usable() {
        let v = [30., 40., 50., 40., 30.];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert_eq!(m.len(), 1);
        assert!(!m[0].usable() && !m[0].ends_in_stop);
    }

    #[test]
    fn rejoining_gives_back_the_trace() {
        // At 0.5 s a stop needs 5 idle samples or more (2 s from crossing to crossing).
        let v = [
            0., 0., 0., 20., 30., 20., 0., 0., 0., 0., 0., 0., 10., 40., 10., 0., 0., 0., 0., 0.,
            5., 9., 0.2, 0., 0., 0., 0., 0.,
        ];
        let t: Vec<f64> = (0..v.len()).map(|i| i as f64 * 0.5 + 3.0).collect();
        let c = kmh("a", &t, &v);
        let pop = [c.clone()];
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert_eq!(m.len(), 3);
        let refs: Vec<&MicroTrip> = m.iter().collect();
        let j = join("a", &pop, &refs).unwrap();
        assert_eq!(j.time_s, c.time_s);
        assert_eq!(j.speed_mps, c.speed_mps);
        let d: f64 = m.iter().map(|m| m.distance_m).sum();
        assert!((d - c.distance_m()).abs() < 1e-9);
        let dur: f64 = m.iter().map(|m| m.duration_s).sum();
        assert!((dur - c.duration_s()).abs() < 1e-9);
    }

    #[test]
    fn fixed_and_quantile_groups() {
        let mk = |v: f64| {
            let c = kmh("g", &[0., 1., 2., 3.], &[0., v, v, 0.]);
            split_microtrips(&c, 0, &Thresholds::default()).unwrap()
        };
        // Average speeds: v·(0.5 + 1 + 0.5)/3 = 2v/3 → 6, 12, 18, 60 km/h.
        let mut trips: Vec<MicroTrip> = [9.0, 18.0, 27.0, 90.0]
            .iter()
            .flat_map(|&v| mk(v))
            .collect();
        let g = Groups::assign(&mut trips, &Grouping::Fixed { groups: 3 }).unwrap();
        // Range 6–60, width 18: edges 6, 24, 42, 60 → groups 0, 0, 0, 2.
        assert_eq!(
            trips.iter().map(|m| m.group).collect::<Vec<_>>(),
            [0, 0, 0, 2]
        );
        assert_eq!(g.groups[1].microtrips, 0);
        assert!((g.groups[0].time_pct - 75.0).abs() < 1e-12);
        Groups::assign(&mut trips, &Grouping::Quantiles { groups: 2 }).unwrap();
        assert_eq!(
            trips.iter().map(|m| m.group).collect::<Vec<_>>(),
            [0, 0, 1, 1]
        );
    }

    /// The bundled Kathmandu trace at the default thresholds (idle < 1 km/h, stop ≥ 2 s, a
    /// micro-trip must exceed 5 km/h). Checked by eye on a plot of cycles/kathmandu.csv (rendered
    /// with matplotlib at 10 s grid lines): clear stops begin at about 93 s, 465 s, 675 s, 753 s
    /// and 1063 s, and the trace idles from 1384 s to its end. The creep to 4 km/h at 170–185 s
    /// and the bumps under 5 km/h at 1065–1145 s stay inside their stops; the dip at 342 s only
    /// reaches 0.8 km/h for 1.5 s, so it is not a stop. Six micro-trips. The fifth cut is at
    /// 1071 s, not 1063 s: at 1063 s the speed line is below 1 km/h for only 1.56 s
    /// (1062.97–1064.54 s) before a creep to 4.8 km/h, so the stop that cuts is the next one
    /// (1070.95–1073.08 s); tests/reference.py, written from docs/cycle.md, gives the same cuts.
    #[test]
    fn kathmandu_has_six_microtrips() {
        let c = Cycle::load("kathmandu").unwrap();
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        let starts: Vec<f64> = m.iter().map(|m| m.start_s).collect();
        assert_eq!(starts, [0.0, 93.0, 465.5, 675.0, 753.5, 1071.0]);
        assert_eq!(m.last().unwrap().end_s, 1406.0);
        assert!(m.iter().all(|m| m.usable() && m.ends_in_stop));
        let d: f64 = m.iter().map(|m| m.distance_m).sum();
        assert!((d - c.distance_m()).abs() < 1e-6);
        let refs: Vec<&MicroTrip> = m.iter().collect();
        let j = join("kathmandu", std::slice::from_ref(&c), &refs).unwrap();
        assert_eq!(j.speed_mps, c.speed_mps);
        assert_eq!(j.time_s, c.time_s);
    }

    /// Trips of one shape each, 1 Hz: 0, v, v, 0 km/h, so the average speed is
    /// v·(0.5 + 1 + 0.5)/3 = 2v/3; all start and end at rest and last 3 s.
    fn shaped(peaks_kmh: &[f64]) -> Vec<MicroTrip> {
        peaks_kmh
            .iter()
            .flat_map(|&v| {
                let c = kmh("g", &[0., 1., 2., 3.], &[0., v, v, 0.]);
                split_microtrips(&c, 0, &Thresholds::default()).unwrap()
            })
            .collect()
    }

    fn groups_of(trips: &[MicroTrip]) -> Vec<usize> {
        trips.iter().map(|m| m.group).collect()
    }

    #[test]
    fn fixed_groups_report_their_edges_counts_and_time() {
        // Average speeds 6, 12, 18, 60 km/h; three groups of width (60 − 6)/3 = 18 km/h.
        let mut trips = shaped(&[9.0, 18.0, 27.0, 90.0]);
        let g = Groups::assign(&mut trips, &Grouping::Fixed { groups: 3 }).unwrap();
        let want = [6.0, 24.0, 42.0, 60.0];
        assert_eq!(g.edges_kmh.len(), want.len());
        for (e, w) in g.edges_kmh.iter().zip(want) {
            assert!((e - w).abs() < 1e-9, "{:?}", g.edges_kmh);
        }
        // Three trips of 3 s in group 0, none in 1, one in 2; 12 s in all.
        let counts: Vec<_> = g
            .groups
            .iter()
            .map(|i| (i.microtrips, i.usable, i.duration_s))
            .collect();
        assert_eq!(counts, vec![(3, 3, 9.0), (0, 0, 0.0), (1, 1, 3.0)]);
        assert!((g.groups[2].time_pct - 25.0).abs() < 1e-12);
        assert!((g.groups[2].lo_kmh - 42.0).abs() < 1e-9);
        assert!((g.groups[2].hi_kmh - 60.0).abs() < 1e-9);
    }

    #[test]
    fn groups_of_trips_without_duration_have_no_time_share() {
        // Time shares are of the trips' total duration; with none, every share is 0, not 0/0.
        let mut trips = shaped(&[9.0, 18.0]);
        for m in &mut trips {
            m.duration_s = 0.0;
        }
        let g = Groups::assign(&mut trips, &Grouping::Fixed { groups: 2 }).unwrap();
        assert!(g.groups.iter().all(|i| i.time_pct == 0.0), "{:?}", g.groups);
    }

    #[test]
    fn given_edges_in_kmh_make_the_groups() {
        // Speeds 6, 12, 18, 60 km/h against inner edges 10 and 20 km/h: groups 0, 1, 1, 2, the
        // outer edges the population's range.
        let mut trips = shaped(&[9.0, 18.0, 27.0, 90.0]);
        let how = Grouping::Edges {
            edges_kmh: vec![10.0, 20.0],
        };
        let g = Groups::assign(&mut trips, &how).unwrap();
        assert_eq!(groups_of(&trips), [0, 1, 1, 2]);
        assert!((g.edges_kmh[0] - 6.0).abs() < 1e-9 && (g.edges_kmh[3] - 60.0).abs() < 1e-9);
        assert_eq!(&g.edges_kmh[1..3], &[10.0, 20.0]);
        // Edges beyond the range widen it: 5 and 100 km/h hold every trip in the middle group.
        let how = Grouping::Edges {
            edges_kmh: vec![5.0, 100.0],
        };
        let g = Groups::assign(&mut trips, &how).unwrap();
        assert_eq!(g.edges_kmh, vec![5.0, 5.0, 100.0, 100.0]);
        assert_eq!(groups_of(&trips), [1, 1, 1, 1]);
    }

    #[test]
    fn quantile_edges_are_the_sorted_speeds_at_k_n_over_groups() {
        // Six speeds 6, 12, 18, 24, 30, 60 km/h in four groups: inner edges at sorted indices
        // ⌊k·6/4⌋ = 1, 3, 4, i.e. 12, 24, 30 km/h; a speed equal to an edge goes up.
        let mut trips = shaped(&[9.0, 18.0, 27.0, 36.0, 45.0, 90.0]);
        let g = Groups::assign(&mut trips, &Grouping::Quantiles { groups: 4 }).unwrap();
        assert_eq!(groups_of(&trips), [0, 1, 1, 2, 3, 3]);
        assert_eq!(g.edges_kmh[1], trips[1].avg_speed_mps * KMH_PER_MPS);
        assert_eq!(g.edges_kmh[3], trips[4].avg_speed_mps * KMH_PER_MPS);
    }

    #[test]
    fn bad_groupings_are_errors() {
        let mut trips = shaped(&[9.0, 18.0]);
        for how in [
            Grouping::Fixed { groups: 0 },
            Grouping::Quantiles { groups: 0 },
            Grouping::Edges {
                edges_kmh: vec![20.0, 10.0],
            },
            Grouping::Edges {
                edges_kmh: vec![10.0, f64::NAN],
            },
        ] {
            assert!(Groups::assign(&mut trips, &how).is_err(), "{how:?}");
        }
        assert!(Groups::assign(&mut [], &Grouping::default()).is_err());
    }

    #[test]
    fn each_microtrip_counts_the_stop_it_closes() {
        // The trace of `a_stop_and_a_trailing_idle_make_two_microtrips`: stops start at samples
        // 6 and 13; the first micro-trip (0–6) closes the first, the second (6–15) the trailing one.
        let v = [
            0., 0., 0., 20., 30., 20., 0., 0., 0., 0., 10., 40., 10., 0., 0., 0.,
        ];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 3, &Thresholds::default()).unwrap();
        let counts: Vec<_> = m
            .iter()
            .map(|m| (m.sums.stops, m.sums.microtrips))
            .collect();
        assert_eq!(counts, vec![(1.0, 1.0), (1.0, 1.0)]);
        assert!(m.iter().all(|m| m.trace == 3 && m.trace_name == "a"));
        // Its intervals 0–0, 0–0, 0–20, 20–30, 30–20, 20–0 km/h of 1 s: 0 + 0 + 10 + 25 + 25 + 10
        // = 70 km/h·s over 6 s.
        assert!((m[0].avg_speed_mps * KMH_PER_MPS - 70.0 / 6.0).abs() < 1e-9);
    }

    #[test]
    fn a_sample_at_the_idle_speed_is_not_at_rest() {
        // "Slower than the idle speed" is idle: starting at exactly 1 km/h is not at rest.
        let v = [1., 20., 20., 1.];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert!(!m[0].starts_at_rest && !m[0].ends_at_rest);
        // Starting at rest but ending on the move is not usable either.
        let v = [0., 0., 20., 30., 40.];
        let c = kmh("a", &ones(v.len()), &v);
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        assert!(m[0].starts_at_rest && !m[0].ends_at_rest && !m[0].usable());
    }

    #[test]
    fn safd_of_a_microtrip_by_hand() {
        // The hand-computed trace of `stats::tests::hand_computed_trace` (m/s), one micro-trip
        // ending in its trailing stop: the flat idle 6 s of 12 s sit in the idle bin (50 %),
        // the 2 s at 4 m/s = 14.4 km/h in the 10–15 km/h, 0 m/s² bin (16.67 %).
        let v = [0., 0., 0., 2., 4., 4., 4., 2., 0., 0., 0., 0., 0.];
        let c = Cycle::new("h", ones(v.len()), v.to_vec()).unwrap();
        let pop = [kmh("other", &[0., 1.], &[5., 5.]), c.clone()];
        let m = split_microtrips(&c, 1, &Thresholds::default()).unwrap();
        assert_eq!(m.len(), 1);
        let refs: Vec<&MicroTrip> = m.iter().collect();
        let bins = SafdBins::default();
        let s = safd_of(&pop, &refs, &Thresholds::default(), bins);
        let g = bins.grid();
        assert!((s.time_pct[g.bin(0.0, 0.0)] - 50.0).abs() < 1e-12);
        assert!((s.time_pct[g.bin(4.0, 0.0)] - 200.0 / 12.0).abs() < 1e-12);
        assert!((s.time_pct.iter().sum::<f64>() - 100.0).abs() < 1e-9);
    }

    #[test]
    fn joining_a_microtrip_outside_its_trace_is_an_error() {
        let v = [0., 0., 0., 20., 30., 20., 0., 0., 0., 0.];
        let c = kmh("a", &ones(v.len()), &v);
        let pop = [c.clone()];
        let m = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
        let mut past_end = m[0].clone();
        past_end.last_sample = v.len();
        let mut reversed = m[0].clone();
        (reversed.first_sample, reversed.last_sample) = (5, 4);
        let mut other_trace = m[0].clone();
        other_trace.trace = 1;
        for bad in [past_end, reversed.clone(), other_trace] {
            assert!(join("j", &pop, &[&bad]).is_err(), "{bad:?}");
        }
        // After a good one too (alone, a reversed trip would also fail as an empty cycle).
        assert!(join("j", &pop, &[&m[0], &reversed]).is_err());
        // One sample is a micro-trip (first == last): after another it adds nothing, its
        // sample being the one they share.
        let mut one = m[0].clone();
        one.first_sample = one.last_sample;
        assert_eq!(
            join("j", &pop, &[&m[0], &one]).unwrap().len(),
            join("j", &pop, &[&m[0]]).unwrap().len()
        );
        // The last sample itself is in range.
        let mut to_end = m[0].clone();
        to_end.last_sample = v.len() - 1;
        assert_eq!(
            join("j", &pop, &[&to_end]).unwrap().len(),
            v.len() - m[0].first_sample
        );
    }
}
