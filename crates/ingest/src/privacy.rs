//! Privacy for cleaned traces: each segment is published only from its first exit from a
//! zone around where it begins to its last entry into a zone around where it ends (the
//! "privacy-region strategy" of Legramanti 2018, Strava's hidden start and end), so a trace
//! does not give away where its driver lives, works or parks. Speed and time of the kept
//! samples are left as they are; positions can also be dropped or coarsened to a grid.
//!
//! A drive can come back near an end in the middle (a round trip from home), or pass the end
//! of another segment of the trace (home, on the way from work to the shops): such samples
//! keep their time and speed but lose their position, so no position within the radius of
//! any segment's start or end is left in the trace.

use geo::{Distance, Geodesic, Point};

use crate::trace::{Trace, TracePoint};
use crate::IngestError;

/// Default zone radius, m. Published practice has no single figure: Strava offers hidden
/// start/end zones of 1/8 to 1 mile (200 m to 1.6 km); Seidl, Jankowski and Tsou (2016, on
/// NREL TSDC travel-survey GPS) found a 250 m grid mask the best of those they tested for
/// route anonymity. 500 m is twice that mask and inside Strava's range (see docs/ingest.md).
pub const DEFAULT_RADIUS_M: f64 = 500.0;

/// Default grid cell of [`Positions::Coarsen`], m: the 250 m of Seidl et al. (2016).
pub const DEFAULT_GRID_M: f64 = 250.0;

/// Metres per degree of latitude on the mean Earth radius (6 371 008.8 m), for the grid.
const M_PER_DEG: f64 = 6_371_008.8 * std::f64::consts::PI / 180.0;

/// What becomes of the positions of the kept samples.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Positions {
    /// Kept as measured (outside the zones).
    Keep,
    /// Removed from every sample: time and speed only.
    Drop,
    /// Moved to the centre of their cell of a grid of `grid_m` squares (equal-angle cells
    /// along latitude, the longitude step widened by 1/cos(latitude)).
    Coarsen {
        /// Cell size, m.
        grid_m: f64,
    },
}

/// What becomes of a segment's start and end inside its zones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Ends {
    /// Removed, samples and all: the published drive begins at the first exit from the start
    /// zone and ends at the last entry into the end zone. Removes the slow driving and
    /// idling near home too, so it shifts the trace's statistics (docs/ingest.md).
    Trim,
    /// Kept with time and speed but without position: the statistics stay as they were, only
    /// where the drive was inside the zones is gone.
    Mask,
}

/// How to scrub a trace.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PrivacyOptions {
    /// Zone radius around each segment's first and last position, m (geodesic).
    pub radius_m: f64,
    /// Trim or mask the ends.
    pub ends: Ends,
    /// What to do with the positions that are kept.
    pub positions: Positions,
}

impl Default for PrivacyOptions {
    fn default() -> Self {
        PrivacyOptions {
            radius_m: DEFAULT_RADIUS_M,
            ends: Ends::Trim,
            positions: Positions::Keep,
        }
    }
}

impl PrivacyOptions {
    /// Checks that the radius and grid are usable numbers.
    pub fn validate(&self) -> Result<(), IngestError> {
        if !(self.radius_m.is_finite() && self.radius_m >= 0.0) {
            return Err(IngestError::BadOption {
                option: "privacy radius_m".into(),
                message: format!("{} must be a number of metres ≥ 0", self.radius_m),
            });
        }
        if let Positions::Coarsen { grid_m } = self.positions {
            if !(grid_m.is_finite() && grid_m > 0.0) {
                return Err(IngestError::BadOption {
                    option: "privacy grid_m".into(),
                    message: format!("{grid_m} must be a number of metres > 0"),
                });
            }
        }
        Ok(())
    }
}

/// [`Positions`] without the grid size, which [`PrivacySettings`] holds beside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PositionsKind {
    /// Keep them as measured (outside the zones).
    Keep,
    /// Remove every position: time, speed and altitude only.
    Drop,
    /// Move each to the centre of its cell of a `--privacy-grid-m` grid.
    Coarsen,
}

/// Privacy as flat settings, the form a command line gives: whether to scrub at all, and each
/// of [`PrivacyOptions`]' values as its own (the grid used only to coarsen). With the `clap`
/// feature, `ingest`'s and `run`'s `--privacy` flags.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct PrivacySettings {
    /// Privacy: trim every segment to its first exit from a zone of --privacy-radius-m around
    /// where it begins and its last entry into one around where it ends, and remove positions
    /// inside those zones elsewhere; time and speed of the kept samples are unchanged. The
    /// report's `privacy` part says what was removed (seconds, metres, per segment).
    #[cfg_attr(feature = "clap", arg(long))]
    pub privacy: bool,
    /// Privacy zone radius, m (default: 500, see docs/ingest.md for the sources).
    #[cfg_attr(feature = "clap", arg(long, value_name = "METRES",
        default_value_t = DEFAULT_RADIUS_M, requires = "privacy"))]
    pub privacy_radius_m: f64,
    /// Privacy: `trim` removes the ends inside the zones, samples and all; `mask` keeps their
    /// time and speed without position, so the trace's statistics do not change (trimming
    /// removes the slow driving and idling near home: +21 % mean speed on the DG-100 log).
    #[cfg_attr(feature = "clap", arg(long, value_enum,
        default_value_t = PrivacyOptions::default().ends, requires = "privacy"))]
    pub privacy_ends: Ends,
    /// Privacy: keep, drop or coarsen the positions outside the zones.
    #[cfg_attr(feature = "clap", arg(long, value_enum,
        default_value_t = PositionsKind::Keep, requires = "privacy"))]
    pub privacy_positions: PositionsKind,
    /// Privacy: grid cell for `--privacy-positions coarsen`, m.
    #[cfg_attr(feature = "clap", arg(long, value_name = "METRES",
        default_value_t = DEFAULT_GRID_M, requires = "privacy"))]
    pub privacy_grid_m: f64,
}

impl Default for PrivacySettings {
    /// Off; when turned on, [`PrivacyOptions::default`].
    fn default() -> Self {
        PrivacySettings {
            privacy: false,
            privacy_radius_m: DEFAULT_RADIUS_M,
            privacy_ends: Ends::Trim,
            privacy_positions: PositionsKind::Keep,
            privacy_grid_m: DEFAULT_GRID_M,
        }
    }
}

impl PrivacySettings {
    /// The options the settings ask for, checked; `None` when privacy is off.
    pub fn options(&self) -> Result<Option<PrivacyOptions>, IngestError> {
        if !self.privacy {
            return Ok(None);
        }
        let o = PrivacyOptions {
            radius_m: self.privacy_radius_m,
            ends: self.privacy_ends,
            positions: match self.privacy_positions {
                PositionsKind::Keep => Positions::Keep,
                PositionsKind::Drop => Positions::Drop,
                PositionsKind::Coarsen => Positions::Coarsen {
                    grid_m: self.privacy_grid_m,
                },
            },
        };
        o.validate()?;
        Ok(Some(o))
    }
}

/// What was removed from one segment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SegmentPrivacy {
    /// Segment number (the trace's `segment` column; kept as it was).
    pub index: u32,
    /// False when the whole segment stayed within its zones and was removed.
    pub kept: bool,
    /// The segment had no position at all: there was nothing to trim by, it is kept whole.
    pub no_positions: bool,
    /// Time removed from its start (with [`Ends::Mask`]: whose positions were removed), s.
    pub start_removed_s: f64,
    /// Distance driven in that time (trapezoidal integral of speed), m.
    pub start_removed_m: f64,
    /// Time removed from its end, s.
    pub end_removed_s: f64,
    /// Distance driven in that time, m.
    pub end_removed_m: f64,
    /// Samples removed (none with [`Ends::Mask`]).
    pub samples_removed: usize,
    /// Kept samples whose position was removed: inside a zone (the drive passes near an end
    /// again), or, with [`Ends::Mask`], the masked start and end.
    pub positions_hidden: usize,
    /// Time kept, s.
    pub kept_s: f64,
    /// Distance kept, m.
    pub kept_m: f64,
}

/// What [`apply_privacy`] did to a trace (the `privacy` part of the ingest report).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PrivacyReport {
    /// The options used.
    pub options: PrivacyOptions,
    /// Time removed in all, s (0 with [`Ends::Mask`]: see the segments for what was masked).
    pub removed_s: f64,
    /// Distance removed in all, m (0 with [`Ends::Mask`]).
    pub removed_m: f64,
    /// Samples removed in all.
    pub samples_removed: usize,
    /// Segments removed whole.
    pub segments_removed: usize,
    /// Kept samples whose position was removed inside a zone.
    pub positions_hidden: usize,
    /// Per segment, in order.
    pub segments: Vec<SegmentPrivacy>,
}

fn dist_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    Geodesic.distance(Point::new(a.1, a.0), Point::new(b.1, b.0))
}

/// Whether `a` lies within `r` m of `b` (geodesic), with a cheap test first: the latitude
/// difference alone is a lower bound on the distance (within 0.6 % on the ellipsoid).
fn within(a: (f64, f64), b: (f64, f64), r: f64) -> bool {
    (a.0 - b.0).abs() * M_PER_DEG * 0.99 <= r && dist_m(a, b) <= r
}

/// Trapezoidal integral of speed over consecutive samples, m.
fn integral_m(p: &[TracePoint]) -> f64 {
    p.windows(2)
        .map(|w| 0.5 * (w[0].speed_mps + w[1].speed_mps) * (w[1].time_s - w[0].time_s))
        .sum()
}

fn span_s(p: &[TracePoint]) -> f64 {
    match (p.first(), p.last()) {
        (Some(a), Some(b)) => b.time_s - a.time_s,
        _ => 0.0,
    }
}

/// The centre of the grid cell holding `(lat, lon)`.
fn coarsen(lat: f64, lon: f64, grid_m: f64) -> (f64, f64) {
    let dlat = grid_m / M_PER_DEG;
    let lat_c = ((lat / dlat).floor() + 0.5) * dlat;
    let lat_c = lat_c.clamp(-90.0, 90.0);
    // Cells keep about `grid_m` across at their latitude; near a pole one cell spans all.
    let dlon = (dlat / lat_c.to_radians().cos().max(1e-9)).min(360.0);
    let lon_c = ((lon + 180.0) / dlon).floor().mul_add(dlon, dlon / 2.0) - 180.0;
    (lat_c, lon_c.clamp(-180.0, 180.0))
}

/// The trace with each segment trimmed to its first exit from the zone around its first
/// position and its last entry into the zone around its last position; positions inside
/// either zone removed from the rest, then kept, dropped or coarsened as `opts` says. Time and
/// speed of every kept sample, and the trace's name, start time and step, are unchanged.
/// A segment without any position is kept whole (and reported so).
pub fn apply_privacy(trace: &Trace, opts: &PrivacyOptions) -> (Trace, PrivacyReport) {
    let mut points = Vec::with_capacity(trace.points.len());
    let endpoints: Vec<(f64, f64)> = trace
        .segments()
        .flat_map(|s| {
            [
                s.iter().find_map(TracePoint::position),
                s.iter().rev().find_map(TracePoint::position),
            ]
        })
        .flatten()
        .collect();
    let near = |q: (f64, f64)| endpoints.iter().any(|&e| within(q, e, opts.radius_m));
    let segments: Vec<SegmentPrivacy> = trace
        .segments()
        .map(|seg| scrub_segment(seg, opts, &near, &mut points))
        .collect();
    let mask = opts.ends == Ends::Mask;
    let report = PrivacyReport {
        options: *opts,
        removed_s: if mask { 0.0 } else { 1.0 }
            * segments
                .iter()
                .map(|s| s.start_removed_s + s.end_removed_s)
                .sum::<f64>(),
        removed_m: if mask { 0.0 } else { 1.0 }
            * segments
                .iter()
                .map(|s| s.start_removed_m + s.end_removed_m)
                .sum::<f64>(),
        samples_removed: segments.iter().map(|s| s.samples_removed).sum(),
        segments_removed: segments.iter().filter(|s| !s.kept).count(),
        positions_hidden: segments.iter().map(|s| s.positions_hidden).sum(),
        segments,
    };
    let out = Trace {
        name: trace.name.clone(),
        start_utc_s: trace.start_utc_s,
        step_s: trace.step_s,
        points,
    };
    (out, report)
}

/// One segment of [`apply_privacy`]: its kept samples appended to `points`, what was removed
/// reported. `near` says whether a position lies in any end zone of the trace.
fn scrub_segment(
    seg: &[TracePoint],
    opts: &PrivacyOptions,
    near: &dyn Fn((f64, f64)) -> bool,
    points: &mut Vec<TracePoint>,
) -> SegmentPrivacy {
    let index = seg.first().map_or(0, |p| p.segment);
    let ends = (
        seg.iter().find_map(TracePoint::position),
        seg.iter().rev().find_map(TracePoint::position),
    );
    let (Some(a), Some(b)) = ends else {
        points.extend_from_slice(seg);
        return SegmentPrivacy {
            index,
            kept: true,
            no_positions: true,
            start_removed_s: 0.0,
            start_removed_m: 0.0,
            end_removed_s: 0.0,
            end_removed_m: 0.0,
            samples_removed: 0,
            positions_hidden: 0,
            kept_s: span_s(seg),
            kept_m: integral_m(seg),
        };
    };
    let outside =
        |p: &TracePoint, c: (f64, f64)| p.position().is_some_and(|q| !within(q, c, opts.radius_m));
    let first = seg.iter().position(|p| outside(p, a));
    let last = seg.iter().rposition(|p| outside(p, b));
    let (i, j) = match (first, last) {
        (Some(i), Some(j)) if i <= j => (i, j),
        _ if opts.ends == Ends::Mask => {
            points.extend(seg.iter().map(|p| TracePoint {
                lat_deg: f64::NAN,
                lon_deg: f64::NAN,
                ..*p
            }));
            return SegmentPrivacy {
                index,
                kept: true,
                no_positions: false,
                start_removed_s: span_s(seg),
                start_removed_m: integral_m(seg),
                end_removed_s: 0.0,
                end_removed_m: 0.0,
                samples_removed: 0,
                positions_hidden: seg.len(),
                kept_s: span_s(seg),
                kept_m: integral_m(seg),
            };
        }
        _ => {
            return SegmentPrivacy {
                index,
                kept: false,
                no_positions: false,
                start_removed_s: span_s(seg),
                start_removed_m: integral_m(seg),
                end_removed_s: 0.0,
                end_removed_m: 0.0,
                samples_removed: seg.len(),
                positions_hidden: 0,
                kept_s: 0.0,
                kept_m: 0.0,
            };
        }
    };
    let mut hidden = 0;
    let masked = |p: &TracePoint| TracePoint {
        lat_deg: f64::NAN,
        lon_deg: f64::NAN,
        ..*p
    };
    if opts.ends == Ends::Mask {
        points.extend(seg[..i].iter().map(masked));
        hidden += i;
    }
    for p in &seg[i..=j] {
        let mut p = *p;
        let pos = p.position().map(|(lat, lon)| match opts.positions {
            Positions::Keep => Some((lat, lon)),
            Positions::Drop => None,
            Positions::Coarsen { grid_m } => Some(coarsen(lat, lon, grid_m)),
        });
        let pos = match pos {
            // Checked after coarsening too: a cell centre can fall inside a zone.
            Some(Some(q)) if near(q) || p.position().is_some_and(near) => {
                hidden += 1;
                None
            }
            Some(q) => q,
            None => None,
        };
        (p.lat_deg, p.lon_deg) = pos.unwrap_or((f64::NAN, f64::NAN));
        points.push(p);
    }
    let mask = opts.ends == Ends::Mask;
    if mask {
        points.extend(seg[j + 1..].iter().map(masked));
        hidden += seg.len() - 1 - j;
    }
    SegmentPrivacy {
        index,
        kept: true,
        no_positions: false,
        start_removed_s: span_s(&seg[..=i]),
        start_removed_m: integral_m(&seg[..=i]),
        end_removed_s: span_s(&seg[j..]),
        end_removed_m: integral_m(&seg[j..]),
        samples_removed: if mask { 0 } else { seg.len() - (j + 1 - i) },
        positions_hidden: hidden,
        kept_s: if mask {
            span_s(seg)
        } else {
            span_s(&seg[i..=j])
        },
        kept_m: if mask {
            integral_m(seg)
        } else {
            integral_m(&seg[i..=j])
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn privacy_settings_off_default_and_coarsened() {
        let off = PrivacySettings::default();
        assert_eq!(off.options().unwrap(), None);
        let on = PrivacySettings {
            privacy: true,
            ..off
        };
        assert_eq!(on.options().unwrap(), Some(PrivacyOptions::default()));
        let coarse = PrivacySettings {
            privacy_radius_m: 300.0,
            privacy_ends: Ends::Mask,
            privacy_positions: PositionsKind::Coarsen,
            privacy_grid_m: 100.0,
            ..on.clone()
        };
        let want = PrivacyOptions {
            radius_m: 300.0,
            ends: Ends::Mask,
            positions: Positions::Coarsen { grid_m: 100.0 },
        };
        assert_eq!(coarse.options().unwrap(), Some(want));
        // The grid is checked only when it is used.
        let dropped = PrivacySettings {
            privacy_positions: PositionsKind::Drop,
            privacy_grid_m: 0.0,
            ..on.clone()
        };
        assert_eq!(
            dropped.options().unwrap().unwrap().positions,
            Positions::Drop
        );
        let bad = PrivacySettings {
            privacy_radius_m: -1.0,
            ..on
        };
        assert!(bad.options().is_err());
    }

    /// A straight drive north along 10°E at 10 m/s, one sample a second, positions placed
    /// with the metres per degree used here (a geodesic degree of latitude at 45°N is
    /// 111 132 m, so the placed distances are ≈ 0.06 % short; the test margins allow it).
    fn drive(n: usize, segment: u32) -> Vec<TracePoint> {
        (0..n)
            .map(|k| TracePoint {
                lat_deg: 45.0 + 10.0 * k as f64 / M_PER_DEG,
                lon_deg: 10.0,
                segment,
                ..TracePoint::new(k as f64, 10.0)
            })
            .collect()
    }

    #[test]
    fn a_straight_drive_loses_the_radius_at_each_end() {
        // 3 km in 300 s. Zones of 500 m: the first sample outside the start zone is the one
        // at 51 × 10 m ≈ 509.7 m geodesic (the 50th, 500 m placed, is 499.7 m), the last
        // outside the end zone the 249th (51 samples before the 300th).
        let t = Trace {
            name: "t".into(),
            start_utc_s: Some(1e9),
            step_s: Some(1.0),
            points: drive(301, 0),
        };
        let (out, r) = apply_privacy(&t, &PrivacyOptions::default());
        let s = &r.segments[0];
        assert_eq!(out.points.first().unwrap().time_s, 51.0);
        assert_eq!(out.points.last().unwrap().time_s, 249.0);
        assert_eq!((s.start_removed_s, s.end_removed_s), (51.0, 51.0));
        assert!((s.start_removed_m - 510.0).abs() < 1e-9);
        assert_eq!(s.samples_removed, 102);
        // Speed and time unchanged; kept + removed is the whole.
        assert!(out.points.iter().all(|p| p.speed_mps == 10.0));
        assert!((s.kept_m + s.start_removed_m + s.end_removed_m - t.distance_m()).abs() < 1e-9);
        assert_eq!(out.start_utc_s, Some(1e9));
    }

    #[test]
    fn a_round_trip_hides_positions_near_home_in_the_middle() {
        // Out 2 km and back: the start and end zones are the same place; the turn-around is
        // far from it. Samples returning into the zone lie at the end: trimmed.
        let mut p = drive(201, 0);
        let back: Vec<TracePoint> = (1..=200)
            .map(|k| TracePoint {
                time_s: 200.0 + k as f64,
                ..p[200 - k]
            })
            .collect();
        p.extend(back);
        // A detour back past home in the middle: samples 150–159 moved home.
        let home = (p[0].lat_deg, p[0].lon_deg);
        let mut t = Trace {
            points: p,
            ..Trace::default()
        };
        for q in &mut t.points[150..160] {
            (q.lat_deg, q.lon_deg) = home;
        }
        let (out, r) = apply_privacy(&t, &PrivacyOptions::default());
        assert_eq!(r.segments[0].positions_hidden, 10);
        for q in out.points.iter().filter_map(TracePoint::position) {
            assert!(dist_m(q, home) > 500.0);
        }
        // Their time and speed stay.
        assert_eq!(
            out.points.iter().filter(|q| q.position().is_none()).count(),
            10
        );
    }

    #[test]
    fn a_drive_past_another_segments_end_loses_those_positions() {
        // Segment 0 ends at 3 km north; segment 1 drives from 6 km north back south past it
        // to 0 km. Its samples within 500 m of segment 0's end (3 km) lose their position.
        let mut p = drive(301, 0);
        p.extend((0..=600).map(|k| TracePoint {
            lat_deg: 45.0 + (6000.0 - 10.0 * k as f64) / M_PER_DEG,
            lon_deg: 10.0,
            segment: 1,
            ..TracePoint::new(1000.0 + k as f64, 10.0)
        }));
        let t = Trace {
            points: p,
            ..Trace::default()
        };
        let (out, r) = apply_privacy(&t, &PrivacyOptions::default());
        // 3000 ± 500 m placed is ± 499.7 m geodesic: samples 250–350 of segment 1 lie
        // within 500 m of segment 0's end (101 of them; the zone ends at ±500.3 m placed).
        assert_eq!(r.segments[1].positions_hidden, 101);
        let end0 = (t.points[300].lat_deg, t.points[300].lon_deg);
        for q in out.points.iter().filter_map(TracePoint::position) {
            assert!(dist_m(q, end0) > 500.0);
        }
    }

    #[test]
    fn a_segment_inside_its_zone_goes_and_one_without_positions_stays() {
        let mut p = drive(30, 0); // 290 m: never leaves the zone
        p.extend((0..5).map(|k| TracePoint {
            segment: 1,
            ..TracePoint::new(100.0 + k as f64, 3.0)
        }));
        let t = Trace {
            points: p,
            ..Trace::default()
        };
        let (out, r) = apply_privacy(&t, &PrivacyOptions::default());
        assert!(!r.segments[0].kept && r.segments[1].kept && r.segments[1].no_positions);
        assert_eq!(out.points.len(), 5);
        assert_eq!(r.segments_removed, 1);
        assert!((r.removed_m - 290.0).abs() < 1e-9);
    }

    #[test]
    fn masked_ends_keep_every_sample_without_its_position() {
        let t = Trace {
            points: drive(301, 0),
            ..Trace::default()
        };
        let o = PrivacyOptions {
            ends: Ends::Mask,
            ..PrivacyOptions::default()
        };
        let (out, r) = apply_privacy(&t, &o);
        assert_eq!(out.points.len(), 301);
        assert_eq!(out.distance_m(), t.distance_m());
        // Samples 0–50 and 250–300 lie in the zones (see the straight drive above).
        assert_eq!(r.positions_hidden, 102);
        assert_eq!(r.removed_s, 0.0);
        assert!(out.points[..51].iter().all(|p| p.position().is_none()));
        assert!(out.points[51].position().is_some());
    }

    #[test]
    fn coarse_positions_are_cell_centres() {
        // 250 m cells: 250 / 111 195.08 = 0.0022483° of latitude; 45.0001° lies in cell
        // 20015 (45.0001 / 0.0022483 = 20015.16), centre (20015.5 × 0.0022483)°.
        let (lat, lon) = coarsen(45.0001, 10.0001, 250.0);
        let dlat = 250.0 / M_PER_DEG;
        assert!((lat - 20015.5 * dlat).abs() < 1e-12);
        let dlon = dlat / lat.to_radians().cos();
        assert!((((lon + 180.0) / dlon).fract() - 0.5).abs() < 1e-6);
        // Within half a cell diagonal of the original.
        assert!(
            dist_m((lat, lon), (45.0001, 10.0001)) < 250.0 * std::f64::consts::SQRT_2 / 2.0 + 1.0
        );
        let o = PrivacyOptions {
            positions: Positions::Coarsen { grid_m: 0.0 },
            ..PrivacyOptions::default()
        };
        assert!(o.validate().is_err());
    }
}
