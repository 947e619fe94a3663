//! From the fixes a receiver logged to a trace a simulation can drive: drop bad fixes, derive
//! speed where the receiver gave none, fill or split gaps, resample to a uniform step.
//!
//! Distances are geodesics on the WGS-84 ellipsoid: on its tangent plane for fixes under 0.01°
//! apart (within 3e-9 of the geodesic), else Karney's (`geo::Geodesic`, Karney 2013). A haversine
//! on a sphere is off by up to 0.5 % depending on latitude and heading, which would show up
//! directly as a speed and energy error.

use std::collections::VecDeque;

use geo::{Distance, Geodesic, Point};

use crate::spread::Spread;
use crate::trace::{Trace, TracePoint};
use crate::{Fix, IngestError, Track};

/// km/h in one m/s (exact).
const KMH_PER_MPS: f64 = 3.6;
/// Tolerance for comparing sample times, s.
const T_EPS: f64 = 1e-9;
/// Consecutive fixes that must agree with each other to outvote the last kept fix.
const RUN_TO_ACCEPT: usize = 3;

/// The cleaning limits. Every field has a documented default ([`CleanOptions::default`]).
/// With the `clap` feature they are `drivecycle ingest`'s flags, but for the resampling step,
/// which the caller sets.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct CleanOptions {
    /// Drop fixes whose fix type is below this (3 = 3D; 2D and no-fix dropped).
    ///
    /// PX4 meaning: 2 = 2D, 3 = 3D, …; a fix of unknown type is kept. Default 3: a 2D fix has
    /// no altitude solution and its position is often poor.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().min_fix_type))]
    pub min_fix_type: u8,
    /// Drop fixes whose horizontal accuracy (eph) is above this, m.
    ///
    /// Default 10 m: PX4 logs 0.3–3 m on a clear sky; beyond 10 m a 1 s speed from positions is
    /// mostly noise.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().max_eph_m))]
    pub max_eph_m: f64,
    /// Drop fixes whose HDOP is above this.
    ///
    /// Default 5 (the usual "moderate" boundary).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().max_hdop))]
    pub max_hdop: f64,
    /// Drop a fix when reaching it from the last kept one needs more than this speed, m/s; also
    /// the largest receiver speed believed. Default 70 m/s (252 km/h), beyond any road vehicle.
    #[cfg_attr(feature = "clap", arg(long = "max-speed-kmh", value_name = "MAX_SPEED_KMH",
        default_value = "252", value_parser = kmh_as_mps, long_help = None,
        help = "Drop fixes that need more than this speed to reach, km/h; also the largest \
                receiver speed believed"))]
    pub max_speed_mps: f64,
    /// The physical acceleration bound, m/s²: fixes whose receiver speed changes faster, or that
    /// lie farther than their receiver speeds allow at it, are dropped; gaps it can't bridge
    /// split the trace.
    ///
    /// Braking or accelerating. A fix is dropped when its receiver speed changes faster than
    /// this from the last kept fix, or when its position lies farther from the last kept one
    /// than their two receiver speeds allow with this acceleration (plus `position_noise_m`); a
    /// gap whose distance can't be covered with it between the speeds at its ends is a segment
    /// break. Default 10 m/s² (1.02 g): tyre–road adhesion on dry asphalt peaks at μ ≈ 0.8–0.9
    /// (Wong, *Theory of Ground Vehicles*, 4th ed., table 1.3), so no road vehicle on road tyres
    /// brakes or accelerates harder.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().max_accel_mps2))]
    pub max_accel_mps2: f64,
    /// Position error allowed per fix when a jump is checked against the receiver's speed, m
    /// (a fix's own accuracy estimate is used where there is one).
    ///
    /// The estimate is the fix's `eph_m`. Default 5 m (a consumer receiver's 1σ on open sky is
    /// 2–5 m).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().position_noise_m))]
    pub position_noise_m: f64,
    /// Interpolate gaps in which the vehicle moved up to this long, s (longer ones split).
    ///
    /// Default 180 s, so 30–120 s bus pings still make one trace.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().max_interp_gap_s))]
    pub max_interp_gap_s: f64,
    /// Split the trace at any gap longer than this, s.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().split_gap_s))]
    pub split_gap_s: f64,
    /// Intervals between fixes up to this long are interpolated straight; longer ones are gaps,
    /// checked for stops and matched to their distance, s.
    ///
    /// Straight: speed between the two fixes' speeds. Default 2.5 s: a 1 Hz logger's jittered
    /// 1–2 s intervals are its normal rhythm.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().min_gap_s))]
    pub min_gap_s: f64,
    /// A gap ending within this distance of its start is idle (zero speed), m.
    ///
    /// Default 5 m: GPS scatter of a parked receiver.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().idle_radius_m))]
    pub idle_radius_m: f64,
    /// A gap also holds a stop when it covers less than this fraction of the distance the
    /// slower of its end speeds would cover.
    ///
    /// And ramps down to zero and back fit in it. Default 0.8, from the DG-100 drive: its stops
    /// of 27, 14, 9 and 8 s (8.6–14 m between fixes at 1.2–5 m/s) are caught; its 3–5 s gaps
    /// while moving are not.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().stop_distance_ratio))]
    pub stop_distance_ratio: f64,
    /// Fill moving gaps so they cover the distance between their fixes (ramps at a bounded
    /// acceleration to a plateau no faster than 1.1 × the fixes' speed; a gap that can't be
    /// covered so is a split) rather than with the straight line between the end speeds alone.
    /// Default true; false gives plain linear interpolation of speed.
    #[cfg_attr(feature = "clap", arg(long = "linear-fill", action = clap::ArgAction::SetFalse,
        long_help = None,
        help = "Fill moving gaps by straight-line speed interpolation instead of matching the \
                distance between their fixes"))]
    pub match_gap_distance: bool,
    /// Resample to this uniform step, s; `None` keeps the kept fixes as they are (no filling).
    /// Default 1 s.
    #[cfg_attr(feature = "clap", arg(skip = CleanOptions::default().step_s))]
    pub step_s: Option<f64>,
    /// Centred moving average of speed over this window, seconds (0 = off), after resampling.
    #[cfg_attr(feature = "clap", arg(long = "smooth", value_name = "SECONDS",
        default_value_t = CleanOptions::default().smooth_s))]
    pub smooth_s: f64,
    /// Drop segments with fewer fixes than this.
    ///
    /// Default 2 (one fix is not a trace).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = CleanOptions::default().min_segment_fixes))]
    pub min_segment_fixes: usize,
    /// Scale the receiver's speed so the trace covers the chords between the fixes (a window
    /// of 15 intervals each side): for receivers whose speed under- or over-reads (MTK loggers,
    /// about 6 % low). Off by default: the trace carries the receiver's own series.
    // The window is `SCALE_WINDOW`; see [`Cleaner::distance_true_speed`].
    #[cfg_attr(feature = "clap", arg(long = "distance-true"))]
    pub distance_true_speed: bool,
}

/// [`CleanOptions::step_s`] as two settings, the form a command line gives: a step, and a
/// switch that turns resampling off. With the `clap` feature, `ingest`'s `--step` and
/// `--no-resample`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct ResampleSettings {
    /// Resampling step, seconds.
    #[cfg_attr(feature = "clap", arg(long, value_name = "SECONDS",
        default_value_t = ResampleSettings::default().step, conflicts_with = "no_resample"))]
    pub step: f64,
    /// Keep the fixes that survive cleaning as they are: no resampling, no filling.
    #[cfg_attr(feature = "clap", arg(long))]
    pub no_resample: bool,
}

impl Default for ResampleSettings {
    /// [`CleanOptions::default`]'s 1 s.
    fn default() -> Self {
        ResampleSettings {
            step: 1.0,
            no_resample: false,
        }
    }
}

impl ResampleSettings {
    /// The step the settings ask for; `None`: no resampling.
    pub fn step_s(&self) -> Option<f64> {
        (!self.no_resample).then_some(self.step)
    }
}

/// `--max-speed-kmh`: km/h given, m/s kept.
#[cfg(feature = "clap")]
fn kmh_as_mps(s: &str) -> Result<f64, std::num::ParseFloatError> {
    Ok(s.parse::<f64>()? / KMH_PER_MPS)
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            min_fix_type: 3,
            max_eph_m: 10.0,
            max_hdop: 5.0,
            max_speed_mps: 70.0,
            max_accel_mps2: 10.0,
            position_noise_m: 5.0,
            max_interp_gap_s: 180.0,
            split_gap_s: 300.0,
            min_gap_s: 2.5,
            idle_radius_m: 5.0,
            stop_distance_ratio: 0.8,
            match_gap_distance: true,
            step_s: Some(1.0),
            smooth_s: 0.0,
            min_segment_fixes: 2,
            distance_true_speed: false,
        }
    }
}

impl CleanOptions {
    /// Checks that every limit is a usable number.
    pub fn validate(&self) -> Result<(), IngestError> {
        let bad = |option: &str, message: String| {
            Err(IngestError::BadOption {
                option: option.to_string(),
                message,
            })
        };
        for (name, v) in [
            ("max_eph_m", self.max_eph_m),
            ("max_hdop", self.max_hdop),
            ("max_speed_mps", self.max_speed_mps),
            ("max_accel_mps2", self.max_accel_mps2),
            ("position_noise_m", self.position_noise_m),
            ("max_interp_gap_s", self.max_interp_gap_s),
            ("split_gap_s", self.split_gap_s),
            ("min_gap_s", self.min_gap_s),
            ("idle_radius_m", self.idle_radius_m),
            ("stop_distance_ratio", self.stop_distance_ratio),
            ("smooth_s", self.smooth_s),
        ] {
            if v.is_nan() || v < 0.0 {
                return bad(name, format!("{v} must be a number ≥ 0"));
            }
        }
        if self.max_speed_mps <= 0.0 {
            return bad("max_speed_mps", "must be > 0".into());
        }
        if self.max_accel_mps2 <= 0.0 {
            return bad("max_accel_mps2", "must be > 0".into());
        }
        if let Some(s) = self.step_s {
            if !(s.is_finite() && s > 0.0) {
                return bad("step_s", format!("{s} must be a finite number > 0"));
            }
        }
        Ok(())
    }
}

/// Fixes dropped, by reason.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Dropped {
    /// Latitude/longitude/time missing, not finite, out of range, or exactly (0, 0).
    pub invalid_position: usize,
    /// Fix type known and below `min_fix_type`.
    pub no_3d_fix: usize,
    /// Horizontal accuracy above `max_eph_m`.
    pub eph_above_limit: usize,
    /// HDOP above `max_hdop`.
    pub hdop_above_limit: usize,
    /// Same time as the previous fix.
    pub duplicate_time: usize,
    /// Earlier than the previous fix.
    pub time_backwards: usize,
    /// Reaching it from the last kept fix needs more than `max_speed_mps`.
    pub implied_speed_above_limit: usize,
    /// Receiver speed changed faster than `max_accel_mps2`.
    pub acceleration_above_limit: usize,
    /// Farther from the last kept fix than the two receiver speeds allow with `max_accel_mps2`
    /// (plus the position noise).
    pub jump_against_receiver_speed: usize,
    /// In a segment with fewer than `min_segment_fixes` fixes.
    pub short_segment: usize,
}

impl Dropped {
    /// ` (dropped: 3 no_3d_fix, 1 short_segment)`, or empty when nothing was dropped.
    fn describe(&self) -> String {
        let v = serde_json::to_value(self).unwrap_or_default();
        let parts: Vec<String> = v
            .as_object()
            .into_iter()
            .flatten()
            .filter_map(|(k, n)| n.as_u64().filter(|&n| n > 0).map(|n| format!("{n} {k}")))
            .collect();
        if parts.is_empty() {
            String::new()
        } else {
            format!(" (dropped: {})", parts.join(", "))
        }
    }

    /// All dropped fixes.
    pub fn total(&self) -> usize {
        self.invalid_position
            + self.no_3d_fix
            + self.eph_above_limit
            + self.hdop_above_limit
            + self.duplicate_time
            + self.time_backwards
            + self.implied_speed_above_limit
            + self.acceleration_above_limit
            + self.jump_against_receiver_speed
            + self.short_segment
    }
}

/// How a gap between two kept fixes was treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapKind {
    /// The vehicle stopped in it: speed ramps down to zero, stays there, ramps up again, with
    /// the ramps covering the distance between the fixes.
    Idle,
    /// The vehicle kept moving: speed interpolated (distance-matched unless disabled),
    /// position linearly.
    Interpolated,
    /// Too long to fill, or impossible to fill plausibly: the trace is split here.
    Split,
}

/// Why the trace was split between two kept fixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SplitReason {
    /// Silent for longer than `split_gap_s`.
    Silence,
    /// Moving, and silent for longer than `max_interp_gap_s`.
    TooLongToFill,
    /// The position stepped by more than the limits and the receiver's speed allow, and the
    /// fixes after the step agree with each other: nothing tells how the vehicle got there.
    PositionStep,
    /// Covering the gap's distance between the speeds at its ends needs more than
    /// `max_accel_mps2` (or `max_speed_mps`).
    Unbridgeable,
}

/// One segment break: where, how long, how far, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SplitNote {
    /// Time of the last sample before the break (trace time), s.
    pub at_s: f64,
    /// Silence between the two fixes, s.
    pub duration_s: f64,
    /// Distance between them, m.
    pub distance_m: f64,
    /// Speed it would take to cover it in that time, km/h.
    pub implied_speed_kmh: f64,
    /// Why it could not be filled.
    pub reason: SplitReason,
}

/// One gap between kept fixes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gap {
    /// Time of the fix before the gap (trace time), s.
    pub start_s: f64,
    /// Length, s.
    pub duration_s: f64,
    /// Distance from the fix before to the fix after, m.
    pub distance_m: f64,
    /// What was done with it.
    pub kind: GapKind,
    /// For a split: why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split_reason: Option<SplitReason>,
}

/// Count and total length of gaps of one kind.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct GapTally {
    /// Number of gaps.
    pub count: usize,
    /// Their total length, s.
    pub total_s: f64,
}

/// Gaps: intervals between kept fixes longer than `threshold_s`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct GapReport {
    /// Twice the step (twice the median fix interval when not resampling), s.
    pub threshold_s: f64,
    /// All gaps.
    pub count: usize,
    /// Filled with zero speed.
    pub idle: GapTally,
    /// Interpolated.
    pub interpolated: GapTally,
    /// Split the trace.
    pub split: GapTally,
    /// The longest gaps (up to 10), longest first.
    pub longest: Vec<Gap>,
    /// Every segment break in time order (the first 100), with its reason.
    pub splits: Vec<SplitNote>,
}

/// One segment of the output.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SegmentReport {
    /// Segment number (the trace's `segment` column).
    pub index: u32,
    /// First sample time, s.
    pub start_s: f64,
    /// Last sample time, s.
    pub end_s: f64,
    /// Fixes kept in it.
    pub fixes: usize,
    /// Output samples.
    pub samples: usize,
    /// Output samples that were filled.
    pub filled_samples: usize,
    /// Trapezoidal integral of the output speed, m.
    pub distance_m: f64,
    /// Geodesic length through the kept fixes, m.
    pub path_length_m: f64,
}

/// Gap fills whose speed was capped, by the bound that held them.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CappedGaps {
    /// Held at 1.1 × the fixes' speed by ramps steeper than the everyday 1.5 m/s² but below the
    /// acceleration bound.
    pub plateau: usize,
    /// Needed ramps at the acceleration bound (`max_accel_mps2`) to stay within 1.1 × the
    /// fixes' speed.
    pub accel_bound: usize,
}

/// What cleaning did, for a person to check (written as `*.report.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CleanReport {
    /// The track's name.
    pub name: String,
    /// Fixes the reader produced.
    pub fixes_read: usize,
    /// Fixes in the output's segments.
    pub fixes_kept: usize,
    /// Dropped fixes by reason.
    pub dropped: Dropped,
    /// Kept fixes whose speed came from the receiver (Doppler).
    pub speed_from_receiver: usize,
    /// Kept fixes whose speed was derived from positions (no receiver speed, or one that
    /// disagrees with the positions; see `speed_from_receiver_rejected`).
    pub speed_from_positions: usize,
    /// Kept fixes whose receiver speed was set aside because the positions around them
    /// disagree with it.
    pub speed_from_receiver_rejected: usize,
    /// Kept fixes whose receiver speed, scaled so the trace covers the chords between the fixes
    /// around it, would need a factor outside [`SCALE_MIN`, `SCALE_MAX`]: speed from positions
    /// instead (counted in `speed_from_positions` too). Mostly a receiver reading near 0 while
    /// the positions scatter.
    pub speed_scale_out_of_bounds: usize,
    /// Kept fixes whose receiver speed was scaled to the chords between the fixes around them
    /// (distance-true speed; 0 when it is off).
    pub speed_scaled_to_chords: usize,
    /// The largest of those scales, % (negative: speed scaled down).
    pub speed_scale_max_pct: f64,
    /// Kept fixes whose speed from positions was scaled to the chords around them (always on:
    /// uneven fix intervals bend a central difference off the distance the fixes cover).
    pub positions_speed_scaled_to_chords: usize,
    /// The largest of those scales, % (negative: speed scaled down).
    pub positions_speed_scale_max_pct: f64,
    /// Resampled samples whose speed the cleaner capped: inside a gap fill whose plateau, at
    /// the everyday ramp rate, would pass 1.1 × the fastest speed the fixes around it show, and
    /// is held within that by steeper ramps (`capped_gaps` says which bound held it).
    pub speeds_capped: usize,
    /// The gaps whose fill was capped, by what bounded it.
    pub capped_gaps: CappedGaps,
    /// Median interval between kept fixes, s.
    pub median_fix_interval_s: Option<f64>,
    /// Gaps and what was done with them.
    pub gaps: GapReport,
    /// The output's segments.
    pub segments: Vec<SegmentReport>,
    /// Resampling step, s; `None` when the fixes were kept as they are.
    pub step_s: Option<f64>,
    /// Output samples.
    pub samples: usize,
    /// Output samples that were filled rather than measured.
    pub filled_samples: usize,
    /// `filled_samples / samples`.
    pub filled_share: f64,
    /// Time covered by the segments, s.
    pub duration_s: f64,
    /// First to last sample, including silence between segments, s.
    pub span_s: f64,
    /// Trapezoidal integral of the output speed, m.
    pub distance_m: f64,
    /// Geodesic length through the kept fixes within segments, m.
    pub path_length_m: f64,

    /// Highest output speed, km/h.
    pub max_speed_kmh: f64,
    /// UTC of the first sample (RFC 3339), when the source has wall-clock time.
    pub start_utc: Option<String>,
    /// The limits used.
    pub options: CleanOptions,
    /// Reader warnings, then cleaning notes.
    pub warnings: Vec<String>,
}

/// Why a fix was not taken after the last kept one.
#[derive(Clone, Copy)]
enum Reject {
    Speed,
    Accel,
    Receiver,
}

/// WGS-84 semi-major axis, m, and first eccentricity squared.
const WGS84_A_M: f64 = 6_378_137.0;
const WGS84_E2: f64 = 6.694_379_990_141_3e-3;
/// Fixes closer than this in latitude and longitude, degrees (about 1 km), are measured on the
/// ellipsoid's local tangent plane; farther ones with Karney's geodesic.
const LOCAL_SPAN_DEG: f64 = 0.01;

/// Geodesic distance between two fixes on the WGS-84 ellipsoid, m. Consecutive fixes are
/// metres apart, where the ellipsoid's tangent plane at their mid-latitude (meridional radius
/// M, prime-vertical radius N) gives the geodesic to within 1e-6 of its length (the unit test
/// checks it against Karney's) at a fiftieth of the cost; the ingest of 20 M fixes makes two
/// of these a fix.
fn dist_m(a: &Fix, b: &Fix) -> f64 {
    let (dlat, dlon) = (b.lat_deg - a.lat_deg, b.lon_deg - a.lon_deg);
    if dlat.abs() < LOCAL_SPAN_DEG && dlon.abs() < LOCAL_SPAN_DEG {
        let phi = (0.5 * (a.lat_deg + b.lat_deg)).to_radians();
        let (sin, cos) = phi.sin_cos();
        let w2 = 1.0 - WGS84_E2 * sin * sin;
        let n = WGS84_A_M / w2.sqrt();
        let m = n * (1.0 - WGS84_E2) / w2;
        let (y, x) = (m * dlat.to_radians(), n * cos * dlon.to_radians());
        return (x * x + y * y).sqrt();
    }
    Geodesic.distance(
        Point::new(a.lon_deg, a.lat_deg),
        Point::new(b.lon_deg, b.lat_deg),
    )
}

fn valid_position(f: &Fix) -> bool {
    f.time_s.is_finite()
        && f.lat_deg.is_finite()
        && f.lon_deg.is_finite()
        && f.lat_deg.abs() <= 90.0
        && f.lon_deg.abs() <= 180.0
        && !(f.lat_deg == 0.0 && f.lon_deg == 0.0)
}

fn receiver_speed(f: &Fix, o: &CleanOptions) -> Option<f64> {
    f.speed_mps
        .filter(|v| v.is_finite() && *v >= 0.0 && *v <= o.max_speed_mps)
}

/// 1σ position error of a fix, m: its own estimate where the receiver gives a usable one.
fn noise_m(f: &Fix, o: &CleanOptions) -> f64 {
    f.eph_m
        .filter(|e| e.is_finite() && *e > 0.0)
        .unwrap_or(o.position_noise_m)
}

/// Farthest a vehicle can go in `dt` seconds from speed `va` to speed `vb` with acceleration at
/// most `a` and speed at most `vmax`: accelerate, cruise at the top, brake, m.
fn reach_max_m(va: f64, vb: f64, dt: f64, a: f64, vmax: f64) -> f64 {
    // Peak of the triangle profile: (v − va)/a + (v − vb)/a = dt.
    let peak = (0.5 * (a * dt + va + vb)).min(vmax).max(va.max(vb));
    let t_up = (peak - va) / a;
    let t_down = (peak - vb) / a;
    let cruise = (dt - t_up - t_down).max(0.0);
    0.5 * (va + peak) * t_up + 0.5 * (vb + peak) * t_down + peak * cruise
}

/// Distance of the profile va → v (at rate `a`), v held, v → vb (at rate `a`) over `dt`, m;
/// `None` when the ramps don't fit in `dt`.
fn plateau_distance_m(va: f64, vb: f64, v: f64, dt: f64, a: f64) -> Option<f64> {
    let (t1, t2) = ((v - va).abs() / a, (v - vb).abs() / a);
    let hold = dt - t1 - t2;
    (hold >= -T_EPS).then(|| 0.5 * (va + v) * t1 + 0.5 * (vb + v) * t2 + v * hold.max(0.0))
}

/// The plateau speed that covers `d` in `dt` between `va` and `vb` with ramps at `a`, found by
/// bisection (the distance grows with the plateau speed over the feasible range); `None` when
/// no plateau within [0, vmax] covers it.
fn plateau_for(d: f64, va: f64, vb: f64, dt: f64, a: f64, vmax: f64) -> Option<f64> {
    // The feasible plateaus form one interval around the end speeds; find its ends first.
    let lo_end = (0.5 * (va + vb - a * dt)).max(0.0);
    let hi_end = (0.5 * (va + vb + a * dt)).min(vmax);
    let (d_lo, d_hi) = (
        plateau_distance_m(va, vb, lo_end, dt, a)?,
        plateau_distance_m(va, vb, hi_end, dt, a)?,
    );
    if d < d_lo - 1e-6 || d > d_hi + 1e-6 {
        return None;
    }
    let (mut lo, mut hi) = (lo_end, hi_end);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match plateau_distance_m(va, vb, mid, dt, a) {
            Some(x) if x < d => lo = mid,
            _ => hi = mid,
        }
    }
    Some(0.5 * (lo + hi))
}

/// The last distances measured, so that the jump check's distance from the last kept fix to a
/// new one is not measured again for the interval between them (which the cleaner takes one
/// fix later: the filter holds the last kept fix back).
#[derive(Default)]
struct DistMemo([std::cell::Cell<MemoEntry>; 2]);

/// The bits of two fixes' latitude and longitude, and the distance between them (an entry
/// never filled says 0 m between two fixes at 0° 0°, which is true).
type MemoEntry = ([u64; 4], f64);

impl DistMemo {
    fn dist_m(&self, a: &Fix, b: &Fix) -> f64 {
        let key = [
            a.lat_deg.to_bits(),
            a.lon_deg.to_bits(),
            b.lat_deg.to_bits(),
            b.lon_deg.to_bits(),
        ];
        // Entry by entry, each compared in place: copying both out and back on every call
        // cost more than the distance itself.
        for e in &self.0 {
            let (k, d) = e.get();
            if k == key {
                return d;
            }
        }
        let d = dist_m(a, b);
        self.0[1].set(self.0[0].get());
        self.0[0].set((key, d));
        d
    }
}

/// Can `b` follow `a` (already kept)?
fn check(a: &Fix, b: &Fix, o: &CleanOptions, memo: &DistMemo) -> Result<(), Reject> {
    let dt = b.time_s - a.time_s;
    let d = memo.dist_m(a, b);
    if d > o.max_speed_mps * dt {
        return Err(Reject::Speed);
    }
    if let (Some(va), Some(vb)) = (receiver_speed(a, o), receiver_speed(b, o)) {
        if (vb - va).abs() > o.max_accel_mps2 * dt {
            return Err(Reject::Accel);
        }
        // Both ends have a measured speed: the distance between them must be reachable with
        // those speeds at the physical acceleration bound, up to both fixes' position errors.
        let allowance = 2.0 * (noise_m(a, o) + noise_m(b, o));
        if d > reach_max_m(va, vb, dt, o.max_accel_mps2, o.max_speed_mps) + allowance {
            return Err(Reject::Receiver);
        }
    }
    Ok(())
}

fn count(d: &mut Dropped, r: Reject) {
    match r {
        Reject::Speed => d.implied_speed_above_limit += 1,
        Reject::Accel => d.acceleration_above_limit += 1,
        Reject::Receiver => d.jump_against_receiver_speed += 1,
    }
}

/// Notes listed one by one for jump drops before they are only counted.
const MAX_JUMP_NOTES: usize = 20;
/// Cleaning notes kept in the report; beyond this they are only counted.
const MAX_NOTES: usize = 100;
/// Segment breaks listed in the report one by one.
const MAX_SPLIT_NOTES: usize = 100;
/// Gap fills ramp at this rate, m/s², where that covers the gap without a peak more than
/// `FILL_PEAK_RATIO` above the gap's own mean speed and its end speeds; else at the least rate
/// up to the physical bound that does. 1.5 m/s² is a brisk everyday acceleration (WLTC class 3's steepest is 1.58 m/s²).
const FILL_ACCEL_MPS2: f64 = 1.5;
/// See `FILL_ACCEL_MPS2`.
const FILL_PEAK_RATIO: f64 = 1.1;
/// Distinct fix intervals held for the median before they are binned more coarsely.
const MAX_INTERVAL_BINS: usize = 50_000;

/// A kept fix, final (no later fix can take it back), with what the filter knows of the
/// interval before it.
#[derive(Clone, Copy)]
struct KeptFix {
    f: Fix,
    /// The interval before it is a break the filter found (a position step).
    step_before: bool,
}

/// First stage: quality limits, time order and jumps, one fix at a time. Holds the last kept
/// fix back until a later one is kept (a run of fixes that outvotes it may still take it back),
/// plus at most `RUN_TO_ACCEPT` pending fixes.
#[derive(Default)]
struct Filter {
    prev_t: Option<f64>,
    /// The kept fix before `last`, already passed on.
    before_last: Option<Fix>,
    /// The last kept fix, not yet passed on.
    last: Option<KeptFix>,
    /// Kept fixes in the current run of mutually consistent fixes (1 = `last` alone).
    run_len: usize,
    pending: Vec<(Fix, Reject)>,
    memo: DistMemo,
}

/// What the filter hands on and records.
struct FilterOut<'a> {
    dropped: &'a mut Dropped,
    notes: &'a mut Notes,
    kept: &'a mut Vec<KeptFix>,
}

/// Cleaning notes, capped at `MAX_NOTES`.
#[derive(Default)]
struct Notes {
    list: Vec<String>,
    more: usize,
}

impl Notes {
    fn push(&mut self, s: String) {
        if self.list.len() < MAX_NOTES {
            self.list.push(s);
        } else {
            self.more += 1;
        }
    }
}

impl Filter {
    fn keep(&mut self, f: Fix, step_before: bool, out: &mut FilterOut<'_>) {
        if let Some(l) = self.last.take() {
            out.kept.push(l);
            self.before_last = Some(l.f);
        }
        self.last = Some(KeptFix { f, step_before });
        self.run_len += 1;
    }

    /// Drops the pending fixes for good, counting and noting each.
    fn flush(&mut self, out: &mut FilterOut<'_>, o: &CleanOptions) {
        for (f, r) in self.pending.drain(..) {
            count(out.dropped, r);
            let d = &out.dropped;
            let n = d.implied_speed_above_limit
                + d.acceleration_above_limit
                + d.jump_against_receiver_speed;
            if n <= MAX_JUMP_NOTES {
                out.notes.push(match r {
                    Reject::Speed => format!(
                        "fix at log time {:.3} s dropped: reaching it needs more than {:.0} km/h",
                        f.time_s,
                        o.max_speed_mps * KMH_PER_MPS
                    ),
                    Reject::Accel => format!(
                        "fix at log time {:.3} s dropped: its speed changes faster than {} m/s²",
                        f.time_s, o.max_accel_mps2
                    ),
                    Reject::Receiver => format!(
                        "fix at log time {:.3} s dropped: it lies farther from the last kept fix \
                         than their receiver speeds allow at {} m/s²",
                        f.time_s, o.max_accel_mps2
                    ),
                });
            }
        }
    }

    fn push(&mut self, f: &Fix, o: &CleanOptions, out: &mut FilterOut<'_>) {
        let d = &mut *out.dropped;
        if !valid_position(f) {
            d.invalid_position += 1;
            return;
        }
        if f.fix_type.is_some_and(|t| t < o.min_fix_type) {
            d.no_3d_fix += 1;
            return;
        }
        if f.eph_m.is_some_and(|e| e > o.max_eph_m) {
            d.eph_above_limit += 1;
            return;
        }
        if f.hdop.is_some_and(|h| h > o.max_hdop) {
            d.hdop_above_limit += 1;
            return;
        }
        if let Some(p) = self.prev_t {
            if f.time_s == p {
                d.duplicate_time += 1;
                return;
            }
            if f.time_s < p {
                d.time_backwards += 1;
                return;
            }
        }
        self.prev_t = Some(f.time_s);
        let Some(last) = self.last.map(|k| k.f) else {
            self.run_len = 0;
            self.keep(*f, false, out);
            return;
        };
        if f.time_s - last.time_s > o.split_gap_s {
            // Nothing to compare with across a long silence: a new start.
            self.flush(out, o);
            self.run_len = 0;
            self.keep(*f, false, out);
            return;
        }
        match check(&last, f, o, &self.memo) {
            Ok(()) => {
                self.flush(out, o);
                self.keep(*f, false, out);
            }
            Err(r) => {
                let follows_run = self
                    .pending
                    .last()
                    .is_some_and(|(p, _)| check(p, f, o, &self.memo).is_ok());
                if !follows_run {
                    self.flush(out, o);
                }
                self.pending.push((*f, r));
                if self.pending.len() >= RUN_TO_ACCEPT {
                    self.accept_run(last, out, o);
                }
            }
        }
    }

    /// Several fixes agree with each other and not with the last kept one: either that one was
    /// a spike (its predecessor agrees with the run) or the position really stepped.
    fn accept_run(&mut self, last: Fix, out: &mut FilterOut<'_>, o: &CleanOptions) {
        let Some(&(first, first_reject)) = self.pending.first() else {
            return;
        };
        let spike = self.run_len == 1
            || (self.run_len >= 2
                && self
                    .before_last
                    .is_some_and(|b| check(&b, &first, o, &self.memo).is_ok()));
        if spike {
            self.last = None;
            count(out.dropped, first_reject);
            out.notes.push(format!(
                "fix at log time {:.3} s dropped: the {RUN_TO_ACCEPT} fixes after it disagree with it",
                last.time_s
            ));
        } else {
            out.notes.push(format!(
                "position steps {:.0} m in {:.3} s at log time {:.3} s; kept because the next \
                 {RUN_TO_ACCEPT} fixes agree with it, and the trace is split there",
                dist_m(&last, &first),
                first.time_s - last.time_s,
                last.time_s
            ));
        }
        // Whatever now precedes the run: if it can't lead to the run's first fix, nothing
        // says how the vehicle got there.
        let before = if spike { self.before_last } else { Some(last) };
        let step = before.is_some_and(|b| {
            first.time_s - b.time_s <= o.split_gap_s && check(&b, &first, o, &self.memo).is_err()
        });
        self.run_len = 0;
        let run: Vec<Fix> = self.pending.drain(..).map(|(f, _)| f).collect();
        for (i, f) in run.into_iter().enumerate() {
            self.keep(f, i == 0 && step, out);
        }
    }

    fn finish(&mut self, out: &mut FilterOut<'_>, o: &CleanOptions) {
        self.flush(out, o);
        if let Some(l) = self.last.take() {
            out.kept.push(l);
        }
    }
}

/// One interval between consecutive kept fixes.
#[derive(Clone, Copy)]
struct Interval {
    dt: f64,
    d: f64,
    kind: GapKind,
    split_reason: Option<SplitReason>,
    /// Idle: the deceleration and acceleration of the ramps, m/s² (infinite: straight to zero).
    ramp_mps2: f64,
    /// Interpolated, distance-matched: the plateau speed and the ramps' rate to and from it.
    plateau: Option<(f64, f64)>,
    /// What held the fill's speed down, when something did.
    capped: Option<Cap>,
}

/// What bounded a gap fill's speed.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Cap {
    /// At the everyday ramp rate the plateau would pass `FILL_PEAK_RATIO` × the fixes' speed;
    /// steeper ramps, below the acceleration bound, hold it within that.
    Plateau,
    /// Only ramps at the acceleration bound itself keep the plateau within the bound.
    AccelBound,
}

impl Interval {
    fn new(dt: f64, d: f64) -> Self {
        Interval {
            dt,
            d,
            kind: GapKind::Interpolated,
            split_reason: None,
            ramp_mps2: 0.0,
            plateau: None,
            capped: None,
        }
    }

    fn split(mut self, reason: SplitReason) -> Self {
        self.kind = GapKind::Split;
        self.split_reason = Some(reason);
        self
    }
}

/// Decides what an interval is, given the speeds at its ends.
fn classify(mut iv: Interval, va: f64, vb: f64, step_before: bool, o: &CleanOptions) -> Interval {
    let (dt, d) = (iv.dt, iv.d);
    if dt > o.split_gap_s {
        return iv.split(SplitReason::Silence);
    }
    if step_before {
        return iv.split(SplitReason::PositionStep);
    }
    if dt <= o.min_gap_s {
        // The logger's own rhythm: the end speeds say what happened in between, and position
        // noise (a metre or two) would swamp a distance match over a second or two.
        return iv;
    }
    // Ramps 0 → v covering distance d at one constant rate: a = (va² + vb²) / 2d.
    let a_cover = if d > 0.0 {
        (va * va + vb * vb) / (2.0 * d)
    } else {
        f64::INFINITY
    };
    let ramps_s = if a_cover > 0.0 {
        (va + vb) / a_cover
    } else {
        0.0
    };
    // Ramps to zero and back cover the distance only when the end speeds carry some; with
    // both at zero and the end elsewhere, the fill must move (a creep at the distance's pace).
    let ramps_cover = d == 0.0 || (a_cover > 0.0 && ramps_s <= dt);
    let (idle, a) = if d <= o.idle_radius_m {
        // The end lies within GPS scatter of the start: it stood still, if the ramps that
        // cover the distance (the trace's length stays the chords') fit in the gap.
        (ramps_cover, a_cover)
    } else {
        // Too little distance for the speeds: a stop, if the ramps fit in the gap.
        let hint = d < o.stop_distance_ratio * va.min(vb) * dt;
        (hint && ramps_cover, a_cover)
    };
    if !idle && dt > o.max_interp_gap_s {
        return iv.split(SplitReason::TooLongToFill);
    }
    if idle {
        iv.kind = GapKind::Idle;
        iv.ramp_mps2 = if a > 0.0 { a } else { f64::INFINITY };
        if d > o.idle_radius_m && a > o.max_accel_mps2 {
            // Braking to a stop and starting again within the distance needs more than tyres
            // give: this is no stop we can draw.
            return iv.split(SplitReason::Unbridgeable);
        }
        return iv;
    }
    if o.match_gap_distance {
        // The flattest profile that covers the distance: ramps to a plateau and from it. A
        // brisk everyday rate where that keeps the plateau near the gap's own mean speed, else
        // the physical bound; beyond that, no plausible drive covers the gap.
        let cap = FILL_PEAK_RATIO * (d / dt).max(va).max(vb);
        // The plateau stays within `FILL_PEAK_RATIO` of the fastest speed the fixes show (the
        // gap's mean, its end speeds): a faster one is a speed nothing measured. The ramps are
        // as gentle as that allows: the everyday rate, else the least rate up to the physical
        // bound that keeps the plateau within it.
        let within = |a: f64, cap: f64| {
            plateau_for(d, va, vb, dt, a, o.max_speed_mps)
                .filter(|v| *v <= cap)
                .map(|v| (v, a))
        };
        let easy_a = FILL_ACCEL_MPS2.min(o.max_accel_mps2);
        let easy = within(easy_a, cap);
        // The least rate is sought for a plateau halfway within the cap, so that it does not
        // sit on the cap itself (where the 0.5 % between a geodesic and a haversine, or any
        // other reckoning of the gap's mean, would put it over).
        let soft_cap = cap * (1.0 + FILL_PEAK_RATIO) / (2.0 * FILL_PEAK_RATIO);
        let hard = || {
            let mut best = (within(o.max_accel_mps2, cap)?, Cap::AccelBound);
            let (mut lo, mut hi) = (easy_a, o.max_accel_mps2);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                match within(mid, soft_cap) {
                    Some(p) => {
                        best = (p, Cap::Plateau);
                        hi = mid;
                    }
                    None => lo = mid,
                }
            }
            Some(best)
        };
        match easy
            .map(|p| (p, None))
            .or_else(|| hard().map(|(p, c)| (p, Some(c))))
        {
            Some((p, c)) => {
                iv.plateau = Some(p);
                // Held down, not dipping: a fill that must slow between its ends more
                // steeply than the everyday rate has its ramps, not its speed, bounded.
                iv.capped = c.filter(|_| p.0 >= va.max(vb));
            }
            None => return iv.split(SplitReason::Unbridgeable),
        }
    }
    iv
}

/// The speed profile inside an interval from `ta` to `tb` (trace time), as the vertices of a
/// piecewise-linear function: the straight line between the end speeds, the ramps of a stop,
/// or the ramps to and from a fill's plateau. A vertical step (a stop with no room to ramp)
/// is two vertices at one time.
fn profile(iv: &Interval, va: f64, vb: f64, ta: f64, tb: f64) -> ([(f64, f64); 4], usize) {
    let corners = |t1: f64, t2: f64, v: f64| {
        let m1 = (ta + t1).min(tb);
        let m2 = (tb - t2).clamp(m1, tb);
        ([(ta, va), (m1, v), (m2, v), (tb, vb)], 4)
    };
    match (iv.kind, iv.plateau) {
        (GapKind::Idle, _) => {
            let a = iv.ramp_mps2;
            if a.is_finite() && a > 0.0 {
                corners(va / a, vb / a, 0.0)
            } else {
                corners(0.0, 0.0, 0.0)
            }
        }
        (_, Some((v, a))) => corners((v - va).abs() / a, (v - vb).abs() / a, v),
        _ => ([(ta, va), (tb, vb), (tb, vb), (tb, vb)], 2),
    }
}

/// One resampled sample not yet final: its value waits for the grid step after it.
#[derive(Clone, Copy)]
struct GridSample {
    p: TracePoint,
    /// Its share of the residual of the grid step before it, m.
    share_before_m: f64,
    /// Time of the sample before it (its own time for a segment's first sample), s.
    t_before_s: f64,
    /// Highest profile speed over the step before it, m/s.
    peak_before_mps: f64,
}

/// Resampling that keeps the distance. Sampling the speed profile at the grid times alone
/// loses whatever happens between them (a ramp shorter than a step, two 0.5 s fixes inside a
/// 1 s step), so the trace's trapezoid would not integrate to the profile's distance. Each
/// grid step's residual (the profile's integral over it less the trapezoid of its end samples)
/// is shared between its two end samples (a deficit in proportion to their speeds, a surplus
/// in proportion to their distance below the step's peak), each share divided by that sample's trapezoid weight (half the time from the
/// sample before it to the one after); the trapezoid of the samples then integrates exactly to
/// the profile. A step inside one straight piece of
/// the profile has no residual, so samples on fixes with straight interpolation between them
/// keep the fixes' speeds exactly. A sample is kept within [0, the highest profile speed on
/// either side of it]; what that clips is carried on to the next sample.
struct Grid {
    step_s: f64,
    /// Trace time of the segment's first fix, where its grid starts, s.
    t0_s: f64,
    /// Next grid index.
    next_k: i64,
    /// How far the profile has been integrated: time and speed there.
    cur_t_s: f64,
    cur_v_mps: f64,
    /// The profile's integral from the pending sample to `cur_t_s`, m.
    acc_m: f64,
    /// Highest profile speed since the pending sample, m/s.
    peak_mps: f64,
    pending: Option<GridSample>,
    /// Distance clipped from earlier samples, to be given to the next, m.
    carry_m: f64,
}

/// The fixes and fill around the grid points of one interval.
struct GridContext<'a> {
    a: &'a Fix,
    b: &'a Fix,
    ta: f64,
    tb: f64,
    va: f64,
    vb: f64,
    capped: bool,
    segment: u32,
}

impl Grid {
    fn new(step_s: f64, t0_s: f64) -> Self {
        Grid {
            step_s,
            t0_s,
            next_k: 0,
            cur_t_s: t0_s,
            cur_v_mps: 0.0,
            acc_m: 0.0,
            peak_mps: 0.0,
            pending: None,
            carry_m: 0.0,
        }
    }

    fn integrate_to(&mut self, t: f64, v: f64) {
        if self.pending.is_some() {
            self.acc_m += (t - self.cur_t_s) * 0.5 * (self.cur_v_mps + v);
            self.peak_mps = self.peak_mps.max(v);
        }
        self.cur_t_s = t;
        self.cur_v_mps = v;
    }

    /// The profile through these vertices (the first at the current point); grid samples
    /// that become final go to `out`. Returns the number of samples strictly inside the
    /// interval (for the capped count).
    fn feed(
        &mut self,
        verts: &[(f64, f64)],
        cx: &GridContext<'_>,
        out: &mut Vec<TracePoint>,
    ) -> usize {
        let mut inside = 0;
        if let Some(&(t, v)) = verts.first() {
            if self.pending.is_none() && self.next_k == 0 {
                self.cur_t_s = t;
                self.cur_v_mps = v;
            }
        }
        for w in verts.windows(2) {
            let ((s0, p0), (s1, p1)) = (w[0], w[1]);
            loop {
                let tg = self.t0_s + self.next_k as f64 * self.step_s;
                if tg > s1 + T_EPS {
                    self.integrate_to(s1, p1);
                    break;
                }
                // On a fix the sample takes the fix's own speed (a stop's vertical step may
                // sit on the same instant).
                let (at_a, at_b) = ((tg - cx.ta).abs() <= T_EPS, (tg - cx.tb).abs() <= T_EPS);
                let v = if at_a {
                    cx.va
                } else if at_b {
                    cx.vb
                } else if s1 <= s0 {
                    p1
                } else {
                    lerp(p0, p1, ((tg - s0) / (s1 - s0)).clamp(0.0, 1.0))
                };
                self.integrate_to(tg.max(self.cur_t_s), v);
                let p = if at_a {
                    point_at_fix(cx.a, v, tg, cx.segment)
                } else if at_b {
                    point_at_fix(cx.b, v, tg, cx.segment)
                } else {
                    inside += usize::from(cx.capped);
                    let u = ((tg - cx.ta) / (cx.tb - cx.ta)).clamp(0.0, 1.0);
                    let filled = (tg - cx.ta).min(cx.tb - tg) > 0.5 * self.step_s + T_EPS;
                    point_between(cx.a, cx.b, u, tg, v, filled, cx.segment)
                };
                self.hit(p, out);
                self.next_k += 1;
            }
        }
        inside
    }

    /// A grid sample at the current point: the pending one before it becomes final.
    fn hit(&mut self, p: TracePoint, out: &mut Vec<TracePoint>) {
        let v = p.speed_mps;
        let next = match self.pending.take() {
            Some(q) => {
                let r = self.acc_m - (p.time_s - q.p.time_s) * 0.5 * (q.p.speed_mps + v);
                // Each end takes the residual in proportion to its room: a deficit (the
                // profile dips below the chord: a ramp to a stop inside the step) to its speed,
                // so neither goes below 0; a surplus (a ramp to a plateau inside the step) to
                // its distance from the step's peak, so neither passes it.
                let (room_q, room_p) = if r < 0.0 {
                    (q.p.speed_mps, v)
                } else {
                    (self.peak_mps - q.p.speed_mps, self.peak_mps - v)
                };
                let share = if room_q + room_p > 0.0 {
                    room_q / (room_q + room_p)
                } else {
                    0.5
                };
                let (to_q, to_p) = (r * share, r * (1.0 - share));
                out.push(self.finalize(q, to_q, p.time_s, self.peak_mps));
                GridSample {
                    p,
                    share_before_m: to_p,
                    t_before_s: q.p.time_s,
                    peak_before_mps: self.peak_mps,
                }
            }
            None => GridSample {
                p,
                share_before_m: 0.0,
                t_before_s: p.time_s,
                peak_before_mps: v,
            },
        };
        self.pending = Some(next);
        self.acc_m = 0.0;
        self.peak_mps = v;
    }

    /// Sample `q` with its share of the step after it (whose end is at `t_after_s`): its
    /// speed takes both shares and the carry over its trapezoid weight.
    fn finalize(
        &mut self,
        q: GridSample,
        share_after_m: f64,
        t_after_s: f64,
        peak_after: f64,
    ) -> TracePoint {
        let weight_s = 0.5 * (t_after_s - q.t_before_s);
        let mut p = q.p;
        let extra = q.share_before_m + share_after_m + self.carry_m;
        if weight_s > 0.0 && extra != 0.0 {
            let raw = q.p.speed_mps + extra / weight_s;
            let v = raw.clamp(0.0, q.peak_before_mps.max(peak_after).max(q.p.speed_mps));
            self.carry_m = (raw - v) * weight_s;
            p.speed_mps = v;
        }
        p
    }

    /// The segment ends on the current point: a last sample there if it is off the grid,
    /// then every pending sample is final.
    fn finish(&mut self, last: TracePoint, out: &mut Vec<TracePoint>) {
        let on_grid = self
            .pending
            .is_some_and(|q| (q.p.time_s - last.time_s).abs() <= T_EPS);
        if !on_grid {
            self.hit(last, out);
        }
        if let Some(q) = self.pending.take() {
            let t = q.p.time_s;
            out.push(self.finalize(q, 0.0, t, q.peak_before_mps));
        }
        self.carry_m = 0.0;
    }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn lerp(a: f64, b: f64, u: f64) -> f64 {
    a + (b - a) * u
}

/// Unix seconds as RFC 3339 UTC.
pub(crate) fn rfc3339(utc_s: f64) -> Option<String> {
    let secs = utc_s.floor();
    let nanos = ((utc_s - secs) * 1e9).round().clamp(0.0, 999_999_999.0) as u32;
    chrono::DateTime::from_timestamp(secs as i64, nanos)
        .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::AutoSi, true))
}

/// The output sample at a kept fix (its own values).
fn point_at_fix(f: &Fix, speed_mps: f64, time_s: f64, segment: u32) -> TracePoint {
    TracePoint {
        time_s,
        speed_mps,
        lat_deg: f.lat_deg,
        lon_deg: f.lon_deg,
        alt_m: f.alt_m,
        filled: false,
        segment,
        grade: None,
        fix_type: f.fix_type,
    }
}

/// An output sample `u` of the way from fix `a` to fix `b`: position and altitude linearly.
fn point_between(
    a: &Fix,
    b: &Fix,
    u: f64,
    time_s: f64,
    speed_mps: f64,
    filled: bool,
    segment: u32,
) -> TracePoint {
    TracePoint {
        time_s,
        speed_mps,
        lat_deg: lerp(a.lat_deg, b.lat_deg, u),
        lon_deg: lerp(a.lon_deg, b.lon_deg, u),
        alt_m: match (a.alt_m, b.alt_m) {
            (Some(x), Some(y)) => Some(lerp(x, y, u)),
            (x, y) => {
                if u < 0.5 {
                    x
                } else {
                    y
                }
            }
        },
        filled,
        segment,
        grade: None,
        fix_type: if u < 0.5 { a.fix_type } else { b.fix_type },
    }
}

/// Where clean trace samples go, as soon as they are final.
pub trait TraceSink {
    /// One sample; samples arrive in time order.
    fn point(&mut self, p: TracePoint);
}

impl<F: FnMut(TracePoint)> TraceSink for F {
    fn point(&mut self, p: TracePoint) {
        self(p)
    }
}

/// A kept fix with the speed the trace uses at it.
#[derive(Clone, Copy)]
struct Node {
    f: Fix,
    step_before: bool,
    speed_mps: f64,
    /// The speed before scaling to the chords (the receiver's, or from positions).
    base_mps: f64,
    from_receiver: bool,
    receiver_rejected: bool,
    scale_out_of_bounds: bool,
    /// The distance-true scale has been applied (or does not apply).
    scaled: bool,
    /// Its speed is the receiver's scaled towards the chords (by this factor, else 1).
    rescaled: bool,
    scale: f64,
}

/// Bounds of the factor that scales the receiver's speed to the chords between fixes. A
/// Doppler speed is off its chord rate by a few per cent (MTK loggers ~6 % under at walking
/// pace); a factor beyond these says the two disagree, not that one needs a correction.
pub const SCALE_MIN: f64 = 0.5;
/// See [`SCALE_MIN`].
pub const SCALE_MAX: f64 = 2.0;
/// Intervals on each side of a fix over which the distance-true scale is taken: about 15 s each
/// way at 1 Hz, long enough that the metre-level scatter of the positions averages out of the
/// chords, short enough to follow a receiver whose bias changes with speed.
pub const SCALE_WINDOW: usize = 15;

/// Fix intervals for the median and the gap tallies, binned (1 µs at first, coarser if there
/// are too many distinct ones), so memory does not grow with the track.
struct IntervalBins {
    res_s: f64,
    /// Bin → count and total seconds, by kind (idle, interpolated, split).
    bins: std::collections::BTreeMap<i64, [(u64, f64); 3]>,
}

impl IntervalBins {
    fn new() -> Self {
        IntervalBins {
            res_s: 1e-6,
            bins: Default::default(),
        }
    }

    fn kind_index(k: GapKind) -> usize {
        match k {
            GapKind::Idle => 0,
            GapKind::Interpolated => 1,
            GapKind::Split => 2,
        }
    }

    fn add(&mut self, dt: f64, kind: GapKind) {
        let key = (dt / self.res_s).round() as i64;
        let e = self.bins.entry(key).or_default();
        let k = Self::kind_index(kind);
        e[k].0 += 1;
        e[k].1 += dt;
        if self.bins.len() > MAX_INTERVAL_BINS {
            self.res_s *= 10.0;
            let old = std::mem::take(&mut self.bins);
            for (key, v) in old {
                let nk = (key as f64 / 10.0).round() as i64;
                let e = self.bins.entry(nk).or_default();
                for i in 0..3 {
                    e[i].0 += v[i].0;
                    e[i].1 += v[i].1;
                }
            }
        }
    }

    /// Median of the intervals inside segments (not the splits between them), s.
    fn median(&self) -> Option<f64> {
        let inside = |v: &[(u64, f64); 3]| v[0].0 + v[1].0;
        let n: u64 = self.bins.values().map(inside).sum();
        if n == 0 {
            return None;
        }
        let value = |rank: u64| {
            let mut seen = 0;
            for (k, v) in &self.bins {
                seen += inside(v);
                if seen > rank {
                    return *k as f64 * self.res_s;
                }
            }
            0.0
        };
        Some(if n % 2 == 1 {
            value(n / 2)
        } else {
            0.5 * (value(n / 2 - 1) + value(n / 2))
        })
    }

    /// Count and seconds of the intervals of one kind longer than `threshold_s` (every split).
    fn tally(&self, kind: GapKind, threshold_s: f64) -> GapTally {
        let k = Self::kind_index(kind);
        let mut t = GapTally::default();
        for (key, v) in &self.bins {
            if kind == GapKind::Split || *key as f64 * self.res_s > threshold_s {
                t.count += v[k].0 as usize;
                t.total_s += v[k].1;
            }
        }
        t
    }
}

/// Centred moving average of speed over a window, one segment at a time, holding only the
/// samples within the window.
struct Smoother {
    half_s: f64,
    /// Samples with their raw speed; those from `done` on are not yet emitted.
    win: VecDeque<TracePoint>,
    done: usize,
}

impl Smoother {
    fn new(window_s: f64) -> Self {
        Smoother {
            half_s: 0.5 * window_s + T_EPS,
            win: VecDeque::new(),
            done: 0,
        }
    }

    fn smoothed(&self, i: usize) -> TracePoint {
        let p = self.win[i];
        let (n, sum) = self
            .win
            .iter()
            .filter(|q| (q.time_s - p.time_s).abs() <= self.half_s)
            .fold((0usize, 0.0), |(n, s), q| (n + 1, s + q.speed_mps));
        TracePoint {
            speed_mps: (sum / n.max(1) as f64).max(0.0),
            ..p
        }
    }

    /// Takes a sample; returns those now final.
    fn push(&mut self, p: TracePoint, out: &mut Vec<TracePoint>) {
        self.win.push_back(p);
        while self.done < self.win.len() && self.win[self.done].time_s + self.half_s < p.time_s {
            out.push(self.smoothed(self.done));
            self.done += 1;
        }
        self.trim();
    }

    fn trim(&mut self) {
        while let (Some(front), Some(next)) = (self.win.front(), self.win.get(self.done)) {
            if front.time_s < next.time_s - self.half_s && self.done > 0 {
                self.win.pop_front();
                self.done -= 1;
            } else {
                break;
            }
        }
    }

    /// The segment ended: everything left is final.
    fn finish(&mut self, out: &mut Vec<TracePoint>) {
        while self.done < self.win.len() {
            out.push(self.smoothed(self.done));
            self.done += 1;
        }
        self.win.clear();
        self.done = 0;
    }
}

/// The segment being written.
struct OpenSegment {
    report: SegmentReport,
    /// The resampling grid (counted from the segment's first fix); `None` without resampling.
    grid: Option<Grid>,
    last_point: Option<TracePoint>,
}

/// Cleans a track one fix at a time: [`Cleaner::push`] each fix in log order; samples go to the
/// sink as soon as no later fix can change them; [`Cleaner::finish`] gives the report.
///
/// Memory holds a few fixes (the jump check's look-ahead, the speed and gap decisions), the
/// smoothing window and the first `min_segment_fixes` fixes of a segment, never the track.
pub struct Cleaner<S: TraceSink> {
    o: CleanOptions,
    sink: S,
    fixes_read: usize,
    dropped: Dropped,
    notes: Notes,
    spread: Spread,
    filter: Filter,
    kept_buf: Vec<KeptFix>,
    /// Kept fixes whose speed or outgoing interval is not decided yet (at most three).
    nodes: VecDeque<Node>,
    /// Intervals between `nodes` (len = nodes − 1), measured but not yet classified.
    raw: VecDeque<Interval>,
    /// The first fixes of a segment not yet long enough to keep, with the intervals after them.
    unconfirmed: Vec<(Node, Option<Interval>)>,
    /// Time of the trace's first sample (log time), once a segment is kept.
    t0: Option<f64>,
    start_utc_s: Option<f64>,
    open: Option<OpenSegment>,
    smoother: Option<Smoother>,
    segments: Vec<SegmentReport>,
    bins: IntervalBins,
    longest: Vec<Gap>,
    splits: Vec<SplitNote>,
    /// A split after the last kept segment, waiting to see if another segment is kept.
    split_pending: Option<(f64, Interval)>,
    last_fix_t: f64,
    fixes_in: usize,
    from_rx: usize,
    from_pos: usize,
    rx_rejected: usize,
    scale_oob: usize,
    rescaled: usize,
    rescale_max_pct: f64,
    pos_rescaled: usize,
    pos_rescale_max_pct: f64,
    speeds_capped: usize,
    capped_gaps: CappedGaps,
    samples: usize,
    filled: usize,
    distance_m: f64,
    path_m: f64,
    max_speed_mps: f64,
    duration_s: f64,
    last_time_s: f64,
    scratch: Vec<TracePoint>,
    distance_true: bool,
    /// The scale terms of the intervals just behind the window's front (at most
    /// `SCALE_WINDOW`).
    behind: VecDeque<ScaleTerm>,
}

/// What one interval adds to a fix's scale.
#[derive(Clone, Copy)]
struct ScaleTerm {
    /// Geodesic chord, m.
    chord_m: f64,
    /// Trapezoid of the end fixes' unscaled speeds, m.
    trapezoid_m: f64,
    dt_s: f64,
    /// Both ends' speeds are from positions.
    positions: bool,
}

impl<S: TraceSink> Cleaner<S> {
    /// A cleaner with these limits, writing samples to `sink`. Errors when an option is unusable.
    pub fn new(o: &CleanOptions, sink: S) -> Result<Self, IngestError> {
        o.validate()?;
        Ok(Cleaner {
            o: o.clone(),
            sink,
            fixes_read: 0,
            dropped: Dropped::default(),
            notes: Notes::default(),
            spread: Spread::default(),
            filter: Filter::default(),
            kept_buf: Vec::new(),
            nodes: VecDeque::new(),
            raw: VecDeque::new(),
            unconfirmed: Vec::new(),
            t0: None,
            start_utc_s: None,
            open: None,
            smoother: (o.smooth_s > 0.0).then(|| Smoother::new(o.smooth_s)),
            segments: Vec::new(),
            bins: IntervalBins::new(),
            longest: Vec::new(),
            splits: Vec::new(),
            split_pending: None,
            last_fix_t: 0.0,
            fixes_in: 0,
            from_rx: 0,
            from_pos: 0,
            rx_rejected: 0,
            scale_oob: 0,
            rescaled: 0,
            rescale_max_pct: 0.0,
            pos_rescaled: 0,
            pos_rescale_max_pct: 0.0,
            speeds_capped: 0,
            capped_gaps: CappedGaps::default(),
            samples: 0,
            filled: 0,
            distance_m: 0.0,
            path_m: 0.0,
            max_speed_mps: 0.0,
            duration_s: 0.0,
            last_time_s: 0.0,
            scratch: Vec::new(),
            distance_true: o.distance_true_speed,
            behind: VecDeque::new(),
        })
    }

    /// Distance-true speed, off by default: each fix's receiver speed is scaled so that over
    /// the short intervals (up to `min_gap_s`) on either side of it the trace covers the
    /// geodesic chords between the fixes — the receiver's speed keeps the shape of the profile,
    /// the positions give its length; a factor outside [`SCALE_MIN`, `SCALE_MAX`] takes the
    /// speed from positions instead (`speed_scale_out_of_bounds`). Off by default because,
    /// scaled over one interval on each side, the 1 Hz position scatter goes into the speed
    /// (the 70mai dash cam: 0.60 km/h RMS off its recorded speed; the Kathmandu demo log:
    /// 4.9 km/h RMS off its cycle), so the trace no longer carries the receiver's series.
    pub fn distance_true_speed(mut self, on: bool) -> Self {
        self.distance_true = on;
        self
    }

    /// UTC of the trace's `time_s = 0` as Unix seconds, once known (the first kept segment's
    /// first fix, when the source has wall-clock time).
    pub fn start_utc_s(&self) -> Option<f64> {
        self.start_utc_s
    }

    /// Takes the next fix in log order.
    pub fn push(&mut self, f: &Fix) {
        self.fixes_read += 1;
        let mut spread = std::mem::take(&mut self.spread);
        spread.push(f, &mut |g| self.filter_fix(g));
        self.spread = spread;
    }

    /// First stage, after whole seconds are spread: the filter.
    fn filter_fix(&mut self, f: &Fix) {
        let mut out = FilterOut {
            dropped: &mut self.dropped,
            notes: &mut self.notes,
            kept: &mut self.kept_buf,
        };
        self.filter.push(f, &self.o, &mut out);
        self.drain_kept();
    }

    fn drain_kept(&mut self) {
        let kept = std::mem::take(&mut self.kept_buf);
        for k in &kept {
            self.take_kept(*k);
        }
        self.kept_buf = kept;
        self.kept_buf.clear();
    }

    /// Second stage: a final kept fix. Its speed needs the interval after it; the interval
    /// before it needs its speed.
    fn take_kept(&mut self, k: KeptFix) {
        if let Some(prev) = self.nodes.back() {
            let dt = k.f.time_s - prev.f.time_s;
            let d = self.filter.memo.dist_m(&prev.f, &k.f);
            self.raw.push_back(Interval::new(dt, d));
        }
        self.nodes.push_back(Node {
            f: k.f,
            step_before: k.step_before,
            speed_mps: 0.0,
            base_mps: 0.0,
            from_receiver: false,
            receiver_rejected: false,
            scale_out_of_bounds: false,
            rescaled: false,
            scale: 1.0,
            scaled: false,
        });
        // Nodes: [.., i−1, i, i+1]: node i's speed is decided now (back and forward intervals
        // known); interval i−1 → i is decided once both speeds are.
        let n = self.nodes.len();
        if n >= 2 {
            self.decide_speed(n - 2);
        }
        // A scale looks `SCALE_WINDOW` intervals ahead of the fix it scales; fixes that take
        // none (the receiver's speed as it is) pass on at once.
        while self.nodes.len() >= 3 + self.look_ahead() {
            self.decide_interval();
        }
    }

    /// Fixes the window must hold past the first two before their interval is decided.
    fn look_ahead(&self) -> usize {
        if self.nodes.iter().take(2).any(|n| !n.scaled) {
            SCALE_WINDOW
        } else {
            0
        }
    }

    /// Does interval `j` (between nodes j and j+1) keep the speed-from-positions run going?
    fn same_run(&self, j: usize) -> bool {
        match (self.raw.get(j), self.nodes.get(j + 1)) {
            (Some(iv), Some(b)) => iv.dt <= self.o.split_gap_s && !b.step_before,
            _ => false,
        }
    }

    /// Speed from positions at node `i`, from the intervals on either side of it within its run.
    fn positions_speed_at(&self, i: usize) -> Option<(f64, f64)> {
        let back = i
            .checked_sub(1)
            .filter(|&j| self.same_run(j))
            .and_then(|j| self.raw.get(j).copied());
        let fwd = Some(i)
            .filter(|&j| self.same_run(j))
            .and_then(|j| self.raw.get(j).copied());
        speed_from_positions(back, fwd, 2.0 * self.o.min_gap_s)
    }

    fn decide_speed(&mut self, i: usize) {
        let from_positions = self.positions_speed_at(i);
        let o = &self.o;
        let distance_true = self.distance_true;
        let Some(node) = self.nodes.get_mut(i) else {
            return;
        };
        let rx = receiver_speed(&node.f, o);
        match (rx, from_positions) {
            (Some(v), Some((p, span_s))) if !receiver_agrees(v, p, span_s, &node.f, o) => {
                node.speed_mps = p;
                node.receiver_rejected = true;
            }
            (Some(v), _) => {
                node.speed_mps = v;
                node.from_receiver = true;
            }
            (None, p) => node.speed_mps = p.map_or(0.0, |(p, _)| p),
        }
        node.base_mps = node.speed_mps;
        // Speed from positions is always scaled to the chords (the fixes' timing bends a
        // central difference, not the distance); the receiver's only when distance-true.
        node.scaled = node.from_receiver && !distance_true;
    }

    /// Interval `j`'s chord and the trapezoid of its ends' unscaled speeds, when it may count
    /// towards a scale: up to 3 × `min_gap_s`, so a 5 s logger's fixes (all of them gaps) are
    /// scaled too; longer gaps may hold stops, where the end speeds say nothing of the distance.
    fn scale_terms(&self, j: usize) -> Option<ScaleTerm> {
        let (a, b) = (self.nodes.get(j)?, self.nodes.get(j + 1)?);
        let iv = self
            .raw
            .get(j)
            .filter(|iv| iv.dt <= 3.0 * self.o.min_gap_s)?;
        Some(ScaleTerm {
            chord_m: iv.d,
            trapezoid_m: 0.5 * (a.base_mps + b.base_mps) * iv.dt,
            dt_s: iv.dt,
            positions: !a.from_receiver && !b.from_receiver,
        })
    }

    /// The scaled speed for node `k` (distance-true for a receiver's speed, always for one from
    /// positions): the unscaled speed gives the shape of the profile, scaled so that over the
    /// short intervals of the `SCALE_WINDOW` on either side the trace covers the chords
    /// between the fixes (their sum against the trapezoid of the unscaled speeds). Gaps are
    /// left out: their fill is matched to their distance already. A receiver's factor out of
    /// bounds means the two disagree rather than need a correction: speed from positions; a
    /// speed from positions out of bounds stays unscaled.
    fn scale_node(&mut self, k: usize) {
        if self.nodes.get(k).is_none_or(|n| n.scaled) {
            return;
        }
        // Scaled over the logger's rhythm (intervals up to `min_gap_s`), where the profile is
        // the straight line between the fixes' speeds: a gap's fill covers its distance
        // already. A receiver's speed with no such interval in reach (a 5 s logger) over the
        // gaps up to 3 × `min_gap_s`, so that its fills start from speeds that fit them. A
        // speed from positions only beside other speeds from positions: a receiver's says
        // nothing of the central differences.
        let positions_node = self.nodes.get(k).is_some_and(|n| !n.from_receiver);
        // What a receiver's speed falls back to when its factor is out of bounds.
        let fallback = if positions_node {
            None
        } else {
            self.positions_speed_at(k)
        };
        let min_gap_s = self.o.min_gap_s;
        // (chord, trapezoid) over the rhythm, and over every interval in reach.
        let (mut short, mut wide) = ((0.0, 0.0), (0.0, 0.0));
        let mut add = |t: ScaleTerm| {
            if positions_node && !t.positions {
                return;
            }
            if t.dt_s <= min_gap_s {
                short.0 += t.chord_m;
                short.1 += t.trapezoid_m;
            }
            wide.0 += t.chord_m;
            wide.1 += t.trapezoid_m;
        };
        // Behind: the intervals still held, then those passed on, up to a break in the run.
        let mut count = 0;
        let mut broken = false;
        for j in (0..k).rev() {
            if !self.same_run(j) {
                broken = true;
                break;
            }
            if let Some(t) = self.scale_terms(j) {
                add(t);
            }
            count += 1;
        }
        if !broken {
            for &t in self
                .behind
                .iter()
                .rev()
                .take(SCALE_WINDOW.saturating_sub(count))
            {
                add(t);
            }
        }
        for j in k..k + SCALE_WINDOW {
            if !self.same_run(j) {
                break;
            }
            if let Some(t) = self.scale_terms(j) {
                add(t);
            }
        }
        let Some(node) = self.nodes.get_mut(k) else {
            return;
        };
        node.scaled = true;
        let (chord_m, integral_m) = if short != (0.0, 0.0) || positions_node {
            short
        } else {
            wide
        };
        if chord_m == 0.0 && integral_m == 0.0 {
            return;
        }
        let scale = chord_m / integral_m;
        if (SCALE_MIN..=SCALE_MAX).contains(&scale) {
            node.speed_mps = node.base_mps * scale;
            node.rescaled = true;
            node.scale = scale;
        } else if let Some((p, _)) = fallback {
            node.speed_mps = p;
            node.from_receiver = false;
            node.scale_out_of_bounds = true;
        }
    }

    /// Classifies the interval between the first two nodes and passes the first node on.
    fn decide_interval(&mut self) {
        self.scale_node(0);
        self.scale_node(1);
        // The interval leaves the window: its terms stay behind for the scales still to come.
        if !self.same_run(0) {
            self.behind.clear();
        } else if let Some(t) = self.scale_terms(0) {
            self.behind.push_back(t);
            if self.behind.len() > SCALE_WINDOW {
                self.behind.pop_front();
            }
        }
        let (Some(a), Some(b), Some(raw)) = (
            self.nodes.front().copied(),
            self.nodes.get(1).copied(),
            self.raw.pop_front(),
        ) else {
            return;
        };
        let iv = classify(raw, a.speed_mps, b.speed_mps, b.step_before, &self.o);
        self.nodes.pop_front();
        self.segment_fix(a, Some(iv));
    }

    /// Third stage: fixes with their outgoing interval (`None` for the track's last fix), in
    /// order. A split ends the segment.
    fn segment_fix(&mut self, n: Node, iv: Option<Interval>) {
        let split = iv.filter(|iv| iv.kind == GapKind::Split);
        let ends = iv.is_none() || split.is_some();
        let inner = iv.filter(|iv| iv.kind != GapKind::Split);
        if self.open.is_some() {
            self.resample_fix(&n, inner);
        } else {
            self.unconfirmed.push((n, inner));
            if self.unconfirmed.len() >= self.o.min_segment_fixes.max(1) {
                self.confirm();
            }
        }
        if ends {
            if self.open.is_some() {
                self.close_segment();
                if let Some(iv) = split {
                    self.split_pending = Some((n.f.time_s, iv));
                }
            } else {
                self.dropped.short_segment += self.unconfirmed.len();
                self.unconfirmed.clear();
            }
        }
    }

    /// The unconfirmed segment is long enough: open it and write its buffered fixes.
    fn confirm(&mut self) {
        let buf = std::mem::take(&mut self.unconfirmed);
        let Some((first, _)) = buf.first() else {
            return;
        };
        let t0 = *self.t0.get_or_insert(first.f.time_s);
        if self.segments.is_empty() && self.open.is_none() {
            self.start_utc_s = first.f.utc_s;
        }
        if let Some((t, iv)) = self.split_pending.take() {
            self.record_gap(t - t0, iv);
        }
        // Each segment's grid starts on its first fix, so the trace covers it from its start.
        let ts = first.f.time_s - t0;
        self.open = Some(OpenSegment {
            report: SegmentReport {
                index: self.segments.len() as u32,
                start_s: 0.0,
                end_s: 0.0,
                fixes: 0,
                samples: 0,
                filled_samples: 0,
                distance_m: 0.0,
                path_length_m: 0.0,
            },
            grid: self.o.step_s.map(|step| Grid::new(step, ts)),
            last_point: None,
        });
        // The buffered fixes' intervals: the next fix is the following buffered one, or the
        // first node still waiting in the window.
        for (i, (n, iv)) in buf.iter().enumerate() {
            let next = buf
                .get(i + 1)
                .map(|x| x.0)
                .or_else(|| self.nodes.front().copied());
            self.resample_with(n, *iv, next);
        }
    }

    fn resample_fix(&mut self, n: &Node, iv: Option<Interval>) {
        let next = self.nodes.front().copied();
        self.resample_with(n, iv, next);
    }

    fn record_gap(&mut self, start_s: f64, iv: Interval) {
        self.bins.add(iv.dt, iv.kind);
        let threshold = 2.0 * self.o.step_s.unwrap_or(0.0);
        let counts = iv.kind == GapKind::Split || iv.dt > threshold;
        if counts {
            self.longest.push(Gap {
                start_s,
                duration_s: iv.dt,
                distance_m: iv.d,
                kind: iv.kind,
                split_reason: iv.split_reason,
            });
            self.longest
                .sort_by(|a, b| b.duration_s.total_cmp(&a.duration_s));
            self.longest.truncate(10);
        }
        if let (GapKind::Split, Some(reason)) = (iv.kind, iv.split_reason) {
            if self.splits.len() < MAX_SPLIT_NOTES {
                self.splits.push(SplitNote {
                    at_s: start_s,
                    duration_s: iv.dt,
                    distance_m: iv.d,
                    implied_speed_kmh: if iv.dt > 0.0 {
                        iv.d / iv.dt * KMH_PER_MPS
                    } else {
                        0.0
                    },
                    reason,
                });
            }
        }
    }

    /// Writes the samples from fix `n` up to (not including) fix `next`, or, at the end of a
    /// segment (`iv` is `None`), the samples on `n` itself.
    fn resample_with(&mut self, n: &Node, iv: Option<Interval>, next: Option<Node>) {
        let Some(t0) = self.t0 else {
            return;
        };
        self.fixes_in += 1;
        self.last_fix_t = n.f.time_s;
        if n.from_receiver {
            self.from_rx += 1;
        } else {
            self.from_pos += 1;
        }
        if n.receiver_rejected {
            self.rx_rejected += 1;
        }
        if n.scale_out_of_bounds {
            self.scale_oob += 1;
        }
        if n.rescaled {
            let pct = (n.scale - 1.0) * 100.0;
            let (count, max_pct) = if n.from_receiver {
                (&mut self.rescaled, &mut self.rescale_max_pct)
            } else {
                (&mut self.pos_rescaled, &mut self.pos_rescale_max_pct)
            };
            *count += 1;
            if pct.abs() > max_pct.abs() {
                *max_pct = pct;
            }
        }
        let seg = self.segments.len() as u32;
        let ta = n.f.time_s - t0;
        let mut pts = std::mem::take(&mut self.scratch);
        pts.clear();
        if let (Some(iv), Some(b)) = (iv, next) {
            self.record_gap(ta, iv);
            match iv.capped {
                Some(Cap::Plateau) => self.capped_gaps.plateau += 1,
                Some(Cap::AccelBound) => self.capped_gaps.accel_bound += 1,
                None => {}
            }
            if let Some(open) = self.open.as_mut() {
                open.report.path_length_m += iv.d;
            }
            let tb = b.f.time_s - t0;
            let grid = self.open.as_mut().and_then(|s| s.grid.as_mut());
            match grid {
                None => {
                    if self.open.as_ref().is_some_and(|s| s.last_point.is_none()) {
                        pts.push(point_at_fix(&n.f, n.speed_mps, ta, seg));
                    }
                    pts.push(point_at_fix(&b.f, b.speed_mps, tb, seg));
                }
                Some(grid) => {
                    let (verts, len) = profile(&iv, n.speed_mps, b.speed_mps, ta, tb);
                    let cx = GridContext {
                        a: &n.f,
                        b: &b.f,
                        ta,
                        tb,
                        va: n.speed_mps,
                        vb: b.speed_mps,
                        capped: iv.capped.is_some(),
                        segment: seg,
                    };
                    self.speeds_capped += grid.feed(&verts[..len], &cx, &mut pts);
                }
            }
        } else {
            let grid = self.open.as_mut().and_then(|s| s.grid.as_mut());
            match grid {
                None => {
                    if self.open.as_ref().is_some_and(|s| s.last_point.is_none()) {
                        pts.push(point_at_fix(&n.f, n.speed_mps, ta, seg));
                    }
                }
                Some(grid) => {
                    // The segment ends on its last fix, off the grid if need be (a last step
                    // shorter than `step_s`), so the trace covers it to its end.
                    let cx = GridContext {
                        a: &n.f,
                        b: &n.f,
                        ta,
                        tb: ta,
                        va: n.speed_mps,
                        vb: n.speed_mps,
                        capped: false,
                        segment: seg,
                    };
                    let at = [(ta, n.speed_mps)];
                    grid.feed(&at, &cx, &mut pts);
                    grid.finish(point_at_fix(&n.f, n.speed_mps, ta, seg), &mut pts);
                }
            }
        }
        if let Some(s) = self.open.as_mut() {
            s.report.fixes += 1;
        }
        for p in pts.drain(..) {
            self.smooth_or_emit(p);
        }
        self.scratch = pts;
    }

    fn smooth_or_emit(&mut self, p: TracePoint) {
        // Mark a point even if it is not emitted yet, so the no-resample path knows the
        // segment's first fix is written.
        if let Some(s) = self.open.as_mut() {
            s.last_point.get_or_insert(p);
        }
        match self.smoother.as_mut() {
            None => self.emit(p),
            Some(sm) => {
                let mut ready = Vec::new();
                sm.push(p, &mut ready);
                for q in ready {
                    self.emit(q);
                }
            }
        }
    }

    /// A final sample: into the segment's report and the sink.
    fn emit(&mut self, p: TracePoint) {
        let Some(s) = self.open.as_mut() else {
            return;
        };
        let r = &mut s.report;
        if r.samples == 0 {
            r.start_s = p.time_s;
        } else if let Some(q) = s.last_point.filter(|_| r.samples > 0) {
            r.distance_m += (p.time_s - q.time_s) * 0.5 * (p.speed_mps + q.speed_mps);
        }
        r.end_s = p.time_s;
        r.samples += 1;
        r.filled_samples += usize::from(p.filled);
        s.last_point = Some(p);
        self.samples += 1;
        self.filled += usize::from(p.filled);
        self.max_speed_mps = self.max_speed_mps.max(p.speed_mps);
        self.last_time_s = p.time_s;
        self.sink.point(p);
    }

    fn close_segment(&mut self) {
        if let Some(sm) = self.smoother.as_mut() {
            let mut ready = Vec::new();
            sm.finish(&mut ready);
            for q in ready {
                self.emit(q);
            }
        }
        if let Some(s) = self.open.take() {
            let r = s.report;
            self.distance_m += r.distance_m;
            self.path_m += r.path_length_m;
            self.duration_s += r.end_s - r.start_s;
            self.segments.push(r);
        }
    }

    /// No more fixes: decides what was held back and gives the report. Errors when fewer than
    /// two samples came out.
    pub fn finish(mut self) -> Result<CleanReport, IngestError> {
        let mut spread = std::mem::take(&mut self.spread);
        spread.finish(&mut |g| self.filter_fix(g));
        if let Some(rate) = spread.first_rate {
            self.notes.push(format!(
                "times are whole seconds with {rate} fixes in most seconds: {} fixes spread \
                 evenly within their second ({rate} Hz)",
                spread.moved
            ));
        }
        let mut out = FilterOut {
            dropped: &mut self.dropped,
            notes: &mut self.notes,
            kept: &mut self.kept_buf,
        };
        self.filter.finish(&mut out, &self.o);
        self.drain_kept();
        if let Some(last) = self.nodes.len().checked_sub(1) {
            self.decide_speed(last);
        }
        while self.nodes.len() >= 2 {
            self.decide_interval();
        }
        self.scale_node(0);
        if let Some(n) = self.nodes.pop_front() {
            self.segment_fix(n, None);
        }
        let o = &self.o;
        if self.segments.is_empty() || self.fixes_in < 2 {
            return Err(IngestError::Unusable {
                origin: String::new(),
                message: format!(
                    "{} read, {} left after cleaning; a trace needs 2{}",
                    plural(self.fixes_read, "fix", "fixes"),
                    self.fixes_in,
                    self.dropped.describe()
                ),
            });
        }
        if self.samples < 2 {
            return Err(IngestError::Unusable {
                origin: String::new(),
                message: format!(
                    "{} fixes kept but they span only {:.3} s: fewer than 2 samples at the {} s step",
                    self.fixes_in,
                    self.last_fix_t - self.t0.unwrap_or(0.0),
                    o.step_s.unwrap_or(0.0)
                ),
            });
        }
        let median_dt = self.bins.median();
        // Resampled: any interval longer than two steps is filled, so it is a gap. Not
        // resampled: intervals longer than twice the logger's usual one.
        let threshold_s = 2.0 * o.step_s.or(median_dt).unwrap_or(0.0);
        let idle = self.bins.tally(GapKind::Idle, threshold_s);
        let interpolated = self.bins.tally(GapKind::Interpolated, threshold_s);
        let split = self.bins.tally(GapKind::Split, threshold_s);
        let mut longest = std::mem::take(&mut self.longest);
        longest.retain(|g| g.kind == GapKind::Split || g.duration_s > threshold_s);
        let gaps = GapReport {
            threshold_s,
            count: idle.count + interpolated.count + split.count,
            idle,
            interpolated,
            split,
            longest,
            splits: std::mem::take(&mut self.splits),
        };
        let mut warnings = std::mem::take(&mut self.notes.list);
        if self.notes.more > 0 {
            warnings.push(format!("… and {} more cleaning notes", self.notes.more));
        }
        Ok(CleanReport {
            name: String::new(),
            fixes_read: self.fixes_read,
            fixes_kept: self.fixes_in,
            dropped: self.dropped,
            speed_from_receiver: self.from_rx,
            speed_from_positions: self.from_pos,
            speed_from_receiver_rejected: self.rx_rejected,
            speed_scale_out_of_bounds: self.scale_oob,
            speed_scaled_to_chords: self.rescaled,
            speed_scale_max_pct: self.rescale_max_pct,
            positions_speed_scaled_to_chords: self.pos_rescaled,
            positions_speed_scale_max_pct: self.pos_rescale_max_pct,
            speeds_capped: self.speeds_capped,
            capped_gaps: std::mem::take(&mut self.capped_gaps),
            median_fix_interval_s: median_dt,
            gaps,
            step_s: o.step_s,
            samples: self.samples,
            filled_samples: self.filled,
            filled_share: self.filled as f64 / self.samples as f64,
            duration_s: self.duration_s,
            span_s: self.last_time_s,
            distance_m: self.distance_m,
            path_length_m: self.path_m,
            max_speed_kmh: self.max_speed_mps * KMH_PER_MPS,
            start_utc: self.start_utc_s.and_then(rfc3339),
            segments: self.segments,
            options: self.o,
            warnings,
        })
    }
}

/// Two sides' chord rates that differ by more than this across the time between their
/// midpoints, m/s², are taken as timing jitter rather than driving: twice the everyday
/// `FILL_ACCEL_MPS2` (WLTC class 3's steepest is 1.58 m/s²).
const JITTER_ACCEL_MPS2: f64 = 2.0 * FILL_ACCEL_MPS2;

/// Speed at a fix from positions: the central difference where the intervals on both sides are
/// alike, or where both are within `rhythm_s` and their rates differ by more than
/// `JITTER_ACCEL_MPS2` allows; else the shorter side. With the time span it was taken over, s.
fn speed_from_positions(
    back: Option<Interval>,
    fwd: Option<Interval>,
    rhythm_s: f64,
) -> Option<(f64, f64)> {
    let rate = |x: &Interval| (if x.dt > 0.0 { x.d / x.dt } else { 0.0 }, x.dt);
    // Uneven sides within the logger's rhythm whose rates differ by more than driving does
    // between their midpoints are the fixes' timing (whole-second stamps on a receiver that
    // fixes when it can): the shorter side alone would carry all of that error.
    let jitter = |b: &Interval, f: &Interval| {
        b.dt.max(f.dt) <= rhythm_s
            && (rate(b).0 - rate(f).0).abs() > JITTER_ACCEL_MPS2 * 0.5 * (b.dt + f.dt)
    };
    match (back, fwd) {
        (Some(b), Some(f)) => Some(
            if (b.dt <= 2.0 * f.dt && f.dt <= 2.0 * b.dt) || jitter(&b, &f) {
                ((b.d + f.d) / (b.dt + f.dt), b.dt + f.dt)
            } else if b.dt < f.dt {
                rate(&b)
            } else {
                rate(&f)
            },
        ),
        (Some(x), None) | (None, Some(x)) => Some(rate(&x)),
        (None, None) => None,
    }
}

/// Share of the speed by which the receiver's and the positions' speed may differ at a fix,
/// beyond what position noise explains.
const RECEIVER_SPEED_TOLERANCE: f64 = 0.3;

/// Is the receiver's speed `v` borne out by the speed `p` from positions over `span_s`? They
/// may differ by what two position errors over that span explain, what the acceleration bound
/// allows within it, plus 30 %: Doppler speed is
/// the better measurement (0.1 m/s against metres of position scatter), so only a gross
/// disagreement (a stuck field, a wrong unit, a receiver that reports 0 while the positions
/// move on) sets it aside.
///
/// Only judged over spans up to twice `min_gap_s`: over a longer one the positions give a mean
/// speed, which the speed at one instant may rightly differ from (a bus ping 120 s apart).
fn receiver_agrees(v: f64, p: f64, span_s: f64, f: &Fix, o: &CleanOptions) -> bool {
    if span_s <= 0.0 || span_s > 2.0 * o.min_gap_s {
        return true;
    }
    // Errors of fixes under a second apart are not independent (the receiver's own filter
    // carries them over): no less than a second's worth of scatter is allowed for, and no
    // more, so that a 10 Hz log's 0.2 s spans do not excuse any speed at all.
    let noise = 2.0 * std::f64::consts::SQRT_2 * noise_m(f, o) / span_s.max(1.0);
    // Within the span the speed may change by up to half the span at the acceleration bound
    // (a start from standstill moves the positions on while the receiver still reads 0).
    let change = 0.5 * o.max_accel_mps2 * span_s;
    (v - p).abs() <= noise + change + RECEIVER_SPEED_TOLERANCE * v.max(p)
}

/// Cleans one track into a trace; see [`CleanOptions`] for every rule and its default. A thin
/// wrapper over [`Cleaner`].
///
/// Steps: drop fixes with an invalid position, without a 3D fix, or above the accuracy limits;
/// drop repeated and backward timestamps; drop jumps (implied speed, receiver acceleration, or a
/// distance the receiver's speeds can't cover at the acceleration bound, against the last kept
/// fix) unless several following fixes agree with the jump, in which case the trace is split
/// there; take the receiver's speed where valid and borne out by the positions, else speed from
/// positions; classify each interval between kept fixes as idle, interpolated (distance-matched
/// with bounded acceleration) or a split (too long, or not coverable plausibly); drop segments
/// that are too short; resample each segment on a grid of `step_s` counted from the first kept
/// fix, marking samples with no fix within half a step as filled; smooth if asked.
///
/// Errors when the options are unusable or fewer than two samples survive.
pub fn clean(track: &Track, o: &CleanOptions) -> Result<(Trace, CleanReport), IngestError> {
    clean_with(track, o, o.distance_true_speed)
}

/// [`clean`] with the distance-true speed of [`Cleaner::distance_true_speed`], whatever
/// `o.distance_true_speed` says.
pub fn clean_distance_true(
    track: &Track,
    o: &CleanOptions,
) -> Result<(Trace, CleanReport), IngestError> {
    clean_with(track, o, true)
}

fn clean_with(
    track: &Track,
    o: &CleanOptions,
    distance_true: bool,
) -> Result<(Trace, CleanReport), IngestError> {
    let mut points = Vec::new();
    let mut c = Cleaner::new(o, |p: TracePoint| points.push(p))?.distance_true_speed(distance_true);
    for f in &track.fixes {
        c.push(f);
    }
    let start_utc_s = c.start_utc_s();
    let mut report = c.finish().map_err(|e| match e {
        IngestError::Unusable { message, .. } => IngestError::Unusable {
            origin: track.name.clone(),
            message,
        },
        e => e,
    })?;
    report.name = track.name.clone();
    let mut warnings = track.warnings.clone();
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    let trace = Trace {
        name: track.name.clone(),
        start_utc_s,
        step_s: o.step_s,
        points,
    };
    Ok((trace, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use drivecycle_trace::segment_distance_m;

    #[test]
    fn resample_settings_give_the_step_or_none() {
        let d = ResampleSettings::default();
        assert_eq!(d.step_s(), CleanOptions::default().step_s);
        let half = ResampleSettings { step: 0.5, ..d };
        assert_eq!(half.step_s(), Some(0.5));
        let off = ResampleSettings {
            no_resample: true,
            ..half
        };
        assert_eq!(off.step_s(), None);
    }

    /// A fix `x_m` metres east of 45°N 0°E at time `t`, with receiver speed `v`.
    fn fx(t: f64, x_m: f64, v: Option<f64>) -> Fix {
        // 1° of longitude at 45°N on WGS 84 is 78 846.8 m (geodesic along the parallel is a
        // hair shorter, which the tolerances below allow for).
        Fix {
            time_s: t,
            lat_deg: 45.0,
            lon_deg: x_m / 78_846.8,
            speed_mps: v,
            fix_type: Some(3),
            ..Fix::default()
        }
    }

    fn track(fixes: Vec<Fix>) -> Track {
        Track {
            name: "t".into(),
            fixes,
            warnings: vec![],
        }
    }

    #[test]
    fn the_local_distance_is_the_geodesic_to_a_millionth() {
        // Pairs up to the local span apart at latitudes 0–89°, every heading, against
        // Karney's geodesic (geo::Geodesic).
        let mut worst: f64 = 0.0;
        for lat in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 89.0, -33.9] {
            for k in 0..36 {
                let h = (k as f64 * 10.0).to_radians();
                for span in [1e-5, 1e-4, 1e-3, 0.009] {
                    let a = Fix {
                        lat_deg: lat,
                        lon_deg: 8.0,
                        ..Fix::default()
                    };
                    let b = Fix {
                        lat_deg: lat + span * h.cos(),
                        lon_deg: 8.0 + span * h.sin(),
                        ..Fix::default()
                    };
                    let g = Geodesic.distance(
                        Point::new(a.lon_deg, a.lat_deg),
                        Point::new(b.lon_deg, b.lat_deg),
                    );
                    worst = worst.max((dist_m(&a, &b) - g).abs() / g);
                }
            }
        }
        assert!(worst < 1e-6, "worst relative difference {worst:e}");
    }

    #[test]
    fn drops_bad_fixes_by_reason() {
        let mut bad_fix = fx(3.0, 30.0, Some(10.0));
        bad_fix.fix_type = Some(2);
        let mut bad_eph = fx(4.0, 40.0, Some(10.0));
        bad_eph.eph_m = Some(25.0);
        let mut null_island = fx(5.0, 0.0, Some(10.0));
        null_island.lon_deg = 0.0;
        null_island.lat_deg = 0.0;
        let t = track(vec![
            fx(0.0, 0.0, Some(10.0)),
            fx(1.0, 10.0, Some(10.0)),
            fx(1.0, 10.0, Some(10.0)), // duplicate
            fx(0.5, 5.0, Some(10.0)),  // backwards
            bad_fix,
            bad_eph,
            null_island,
            fx(6.0, 60.0, Some(10.0)),
            fx(7.0, 500.0, Some(10.0)), // 440 m in 1 s
            fx(8.0, 80.0, Some(10.0)),
            fx(9.0, 90.0, Some(30.0)), // +20 m/s in 1 s
            fx(10.0, 100.0, Some(10.0)),
        ]);
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&t, &o).unwrap();
        let d = &rep.dropped;
        assert_eq!(
            (
                d.duplicate_time,
                d.time_backwards,
                d.no_3d_fix,
                d.eph_above_limit,
                d.invalid_position,
                d.implied_speed_above_limit,
                d.acceleration_above_limit
            ),
            (1, 1, 1, 1, 1, 1, 1)
        );
        assert_eq!(tr.time_s(), vec![0.0, 1.0, 6.0, 8.0, 10.0]);
        assert_eq!(rep.fixes_kept, 5);
        assert_eq!(rep.fixes_read, 12);
    }

    #[test]
    fn a_real_position_step_is_kept_once_the_next_fixes_agree() {
        // Constant 10 m/s, then the position steps by 1 km and carries on from there.
        let mut f = Vec::new();
        for i in 0..5 {
            f.push(fx(i as f64, 10.0 * i as f64, Some(10.0)));
        }
        for i in 5..10 {
            f.push(fx(i as f64, 1000.0 + 10.0 * i as f64, Some(10.0)));
        }
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(tr.len(), 10);
        assert_eq!(rep.dropped.total(), 0);
        assert!(
            rep.warnings[0].contains("position steps 1010 m"),
            "{:?}",
            rep.warnings
        );
    }

    #[test]
    fn a_wild_first_fix_is_outvoted() {
        let mut f = vec![fx(0.0, 5000.0, Some(10.0))];
        for i in 1..6 {
            f.push(fx(i as f64, 10.0 * i as f64, Some(10.0)));
        }
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(tr.len(), 5);
        assert_eq!(rep.dropped.implied_speed_above_limit, 1);
        // The trace starts at the first good fix.
        assert_eq!(tr.points[0].time_s, 0.0);
        assert!((tr.points[1].lon_deg - 20.0 / 78_846.8).abs() < 1e-12);
    }

    #[test]
    fn idle_gap_is_zero_moving_gap_is_interpolated_long_gap_splits() {
        // 0–2 s at 2 m/s; silent 2→12 s without moving (idle); 12–14 s at 2 m/s; a 5 s gap
        // covering 50 m (moving: interpolated); 19–20 s; silence of 400 s (split); 420–421 s.
        let f = vec![
            fx(0.0, 0.0, Some(2.0)),
            fx(1.0, 2.0, Some(2.0)),
            fx(2.0, 4.0, Some(2.0)),
            fx(12.0, 5.0, Some(2.0)),
            fx(13.0, 7.0, Some(2.0)),
            // 2 → 10 m/s in the second before: 6 m, so the receiver's speeds match the chords.
            fx(14.0, 13.0, Some(10.0)),
            fx(19.0, 63.0, Some(10.0)),
            fx(20.0, 73.0, Some(10.0)),
            fx(420.0, 73.0, Some(0.0)),
            fx(421.0, 73.0, Some(0.0)),
        ];
        let (tr, rep) = clean(&track(f), &CleanOptions::default()).unwrap();
        let v = |t: f64| {
            tr.points
                .iter()
                .find(|p| (p.time_s - t).abs() < 1e-9)
                .unwrap()
        };
        for t in 3..12 {
            assert_eq!(v(t as f64).speed_mps, 0.0, "idle at {t}");
            assert!(v(t as f64).filled);
        }
        // The stop's ramp from 2 m/s covers the 1 m to the next fix in 0.5 s (a = (2² + 2²) /
        // (2 × 1 m) = 4 m/s² down and up again): the step 2 → 3 s holds 0.5 m, where its
        // trapezoid of 2 and 0 m/s would hold 1 m. The 0.5 m deficit goes to the sample at 2 s
        // (the one at 3 s is 0), over its trapezoid weight of 1 s: 2 − 0.5 = 1.5 m/s.
        assert!(
            (v(2.0).speed_mps - 1.5).abs() < 1e-6,
            "{}",
            v(2.0).speed_mps
        );
        assert!(
            (v(12.0).speed_mps - 1.5).abs() < 1e-6,
            "{}",
            v(12.0).speed_mps
        );
        assert!(!v(2.0).filled);
        for t in 15..19 {
            // 50 m in 5 s at 10 m/s at both ends: the distance-matched fill is flat (to the
            // millimetre the test's metres-per-degree allows).
            assert!(
                (v(t as f64).speed_mps - 10.0).abs() < 1e-3,
                "interpolated at {t}"
            );
        }
        assert!(v(15.0).filled && v(16.0).filled && !v(19.0).filled);
        assert_eq!(v(420.0).segment, 1);
        assert_eq!(v(20.0).segment, 0);
        assert!(tr
            .points
            .iter()
            .all(|p| p.time_s <= 20.0 || p.time_s >= 420.0));
        assert_eq!(rep.segments.len(), 2);
        assert_eq!((rep.gaps.idle.count, rep.gaps.interpolated.count), (1, 1));
        assert_eq!(rep.gaps.split.count, 1);
        // Samples 0..=20 and 420, 421; filled: 3..=11 (9) and 15..=18 (4): 13 of 23.
        assert_eq!(rep.samples, 23);
        assert_eq!(rep.filled_samples, 13);
        assert!((rep.duration_s - 21.0).abs() < 1e-9);
    }

    #[test]
    fn a_stop_inside_a_gap_ramps_down_waits_and_ramps_up_over_its_distance() {
        // The DG-100 case: 2.22 m/s, silence for 27 s, 9.2 m further on at 5.83 m/s.
        // Ramps at a = (2.22² + 5.83²) / (2 · 9.2) = 2.115 m/s²: 1.05 s down, 2.76 s up.
        let f = vec![
            fx(0.0, 0.0, Some(2.22)),
            fx(1.0, 2.22, Some(2.22)),
            fx(28.0, 11.42, Some(5.83)),
            fx(29.0, 17.25, Some(5.83)),
        ];
        let o = CleanOptions {
            step_s: Some(0.01),
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(rep.gaps.idle.count, 1);
        let at = |t: f64| tr.points[(t / 0.01).round() as usize].speed_mps;
        assert!((at(1.5) - (2.22 - 2.115 * 0.5)).abs() < 0.01, "{}", at(1.5));
        assert_eq!(at(10.0), 0.0);
        assert!((at(27.0) - (5.83 - 2.115)).abs() < 0.01, "{}", at(27.0));
        // Distance: 2.22 + 9.2 + 5.83 m, to the centimetre of the 0.01 s grid.
        assert!(
            (tr.distance_m() - 17.25).abs() < 0.02,
            "{}",
            tr.distance_m()
        );
    }

    #[test]
    fn a_bus_ping_gap_covers_the_distance_between_the_pings() {
        // Pings 120 s apart at 10 and 8 m/s but only 200 m apart: the bus stopped in between.
        // Then 120 s covering 1500 m from 5 to 5 m/s: it drove faster in between.
        let f = vec![
            fx(0.0, 0.0, Some(10.0)),
            fx(120.0, 200.0, Some(8.0)),
            fx(240.0, 1700.0, Some(5.0)),
        ];
        let (tr, rep) = clean(&track(f), &CleanOptions::default()).unwrap();
        assert_eq!((rep.gaps.idle.count, rep.gaps.interpolated.count), (1, 1));
        let first: Vec<&TracePoint> = tr.points.iter().filter(|p| p.time_s <= 120.0).collect();
        assert!(
            (segment_distance_m(&first.iter().map(|p| **p).collect::<Vec<_>>()) - 200.0).abs()
                < 2.0
        );
        assert!(
            (tr.distance_m() - 1700.0).abs() < 3.0,
            "{}",
            tr.distance_m()
        );
        // The straight line alone would make 1080 m + 780 m.
        let lin = CleanOptions {
            match_gap_distance: false,
            ..CleanOptions::default()
        };
        let (tr, _) = clean(
            &track(vec![fx(0.0, 0.0, Some(5.0)), fx(120.0, 1500.0, Some(5.0))]),
            &lin,
        )
        .unwrap();
        assert!((tr.distance_m() - 600.0).abs() < 1e-9);
    }

    #[test]
    fn a_receiver_speed_is_judged_over_no_less_than_a_second_of_scatter() {
        // skytraq-miniHomer2_8.gpx at 10 Hz: the receiver reads 57 m/s while the fixes move
        // 0.26 m in 0.2 s (1.3 m/s). Allowed: 2√2 × 5 m over 1 s (14.1 m/s, not 141 over the
        // 0.2 s), 0.5 × 10 m/s² × 0.2 s (1 m/s), 30 % of 57 (17.1): 32.2 m/s < 55.7 m/s.
        let f = fx(0.0, 0.0, Some(57.0));
        let o = CleanOptions::default();
        assert!(!receiver_agrees(57.0, 1.3, 0.2, &f, &o));
        // Over 1 s and more the scatter is as before, over the span: 20 against 2 m/s over
        // 2 s is within 7.1 + 10 + 6 = 23.1 m/s; 30 against 2 is not within 7.1 + 10 + 9.
        assert!(receiver_agrees(20.0, 2.0, 2.0, &f, &o));
        assert!(!receiver_agrees(30.0, 2.0, 2.0, &f, &o));
    }

    #[test]
    fn ten_fixes_a_second_under_one_stamp_are_all_kept() {
        // 10 Hz at 10 m/s, each second's fixes stamped with the whole second: spread a tenth
        // apart, none is a repeated time, and the trace covers the 79 m from first to last.
        let f: Vec<Fix> = (0..80)
            .map(|i| fx((i / 10) as f64, i as f64, Some(10.0)))
            .collect();
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!((rep.fixes_kept, rep.dropped.duplicate_time), (80, 0));
        assert!((tr.points[79].time_s - 7.9).abs() < 1e-9);
        assert!((segment_distance_m(&tr.points) - 79.0).abs() < 0.01);
        assert!(rep.warnings.iter().any(|w| w
            == "times are whole seconds with 10 fixes in most seconds: 72 fixes spread evenly \
                within their second (10 Hz)"));
    }

    #[test]
    fn uneven_sides_take_the_shorter_unless_their_rates_say_timing() {
        let iv = |dt: f64, d: f64| Some(Interval::new(dt, d));
        // garmin_xt_atrk.gpx, the fix at 72 s: 19.6 m in the 3 s before it, 20.5 m in the 1 s
        // after (whole-second stamps; the next 1 s moves 0 m). 6.53 against 20.5 m/s across
        // the 2 s between the sides' midpoints is 7.0 m/s², over the 3 m/s² driving gives:
        // both sides, 40.1 m in 4 s.
        let (v, span) = speed_from_positions(iv(3.0, 19.6), iv(1.0, 20.5), 5.0).unwrap();
        assert!(
            (v - 40.1 / 4.0).abs() < 1e-12 && span == 4.0,
            "{v} over {span}"
        );
        // The same sides beyond the rhythm (a 6 s side): the shorter one.
        assert_eq!(
            speed_from_positions(iv(6.0, 39.2), iv(1.0, 20.5), 5.0),
            Some((20.5, 1.0))
        );
        // Rates 10 and 11 m/s: 1 m/s across 3 s is driving, the shorter side tells it best.
        assert_eq!(
            speed_from_positions(iv(5.0, 50.0), iv(1.0, 11.0), 5.0),
            Some((11.0, 1.0))
        );
        // 3 m/s² exactly is still driving: 10 and 14.5 m/s across 1.5 s.
        assert_eq!(
            speed_from_positions(iv(0.5, 5.0), iv(2.5, 36.25), 5.0),
            Some((10.0, 0.5))
        );
        // Alike sides (within a factor 2): the central difference.
        assert_eq!(
            speed_from_positions(iv(1.0, 10.0), iv(2.0, 40.0), 0.0),
            Some((50.0 / 3.0, 3.0))
        );
    }

    #[test]
    fn a_speed_from_positions_beside_receiver_speeds_is_not_scaled_by_them() {
        // The first fix has no receiver speed: 12 m/s from its 12 m in 1 s. The receiver reads
        // 10 m/s at every other fix, under the chords (off by default, distance-true would
        // scale those). Scaled by the intervals to receiver fixes, the first fix would be
        // 180 m over 11 + 14 × 10 m = × 1.19; it keeps its 12 m/s.
        let mut f = vec![fx(0.0, 0.0, None)];
        f.extend((1..=20).map(|k| fx(k as f64, 12.0 * k as f64, Some(10.0))));
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(rep.positions_speed_scaled_to_chords, 0);
        assert!(
            (tr.points[0].speed_mps - 12.0).abs() < 0.01,
            "{:?}",
            tr.points[0]
        );
        assert!((tr.points[1].speed_mps - 10.0).abs() < 1e-12);
    }

    #[test]
    fn speed_from_positions_is_scaled_to_the_chords_it_came_from() {
        // Fixes 0.5 s and 2 s apart in turn, 5 m and 24 m: 10 and 12 m/s, too close to be
        // timing, so each fix takes its 0.5 s side, 10 m/s, and the 2 s intervals' trapezoids
        // come to 20 m of their 24 (25 m of every 29, −13.8 %). Fixes 15–24 see 15 intervals
        // of each within ±15 (short of the last fix, which takes its 2 s side, 12 m/s):
        // 435 m of chords over 375 m of trapezoid, × 1.16, 11.6 m/s.
        let mut f = vec![fx(0.0, 0.0, None)];
        for k in 0..40 {
            let (t, x) = (f[f.len() - 1].time_s, f[f.len() - 1].lon_deg * 78_846.8);
            let (dt, dx) = if k % 2 == 0 { (0.5, 5.0) } else { (2.0, 24.0) };
            f.push(fx(t + dt, x + dx, None));
        }
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(rep.positions_speed_scaled_to_chords, 41);
        assert_eq!((rep.speed_scaled_to_chords, rep.segments.len()), (0, 1));
        for p in &tr.points[15..25] {
            assert!((p.speed_mps - 11.6).abs() < 0.01, "{p:?}");
        }
        assert!((rep.positions_speed_scale_max_pct - 16.0).abs() < 0.5);
        // The whole trace within 0.5 % of its 580 m (the ends' windows are one-sided).
        let off = rep.distance_m / rep.path_length_m - 1.0;
        assert!(off.abs() < 0.005, "{:.2} %", 100.0 * off);
        assert!((rep.path_length_m - 580.0).abs() < 0.2);
    }

    #[test]
    fn speed_from_positions_when_the_receiver_has_none() {
        // 15 m/s east, no receiver speed, one 3 s hole (central difference falls back to the
        // shorter side next to it).
        let f: Vec<Fix> = [0.0, 1.0, 2.0, 5.0, 6.0, 7.0]
            .iter()
            .map(|&t| fx(t, 15.0 * t, None))
            .collect();
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean(&track(f), &o).unwrap();
        assert_eq!(rep.speed_from_positions, 6);
        for p in &tr.points {
            assert!((p.speed_mps - 15.0).abs() < 0.02, "{p:?}");
        }
        // Geodesic along the parallel at 45°N vs the 78 846.8 m/° used to place the fixes:
        // 105 m to within 2 cm.
        assert!(
            (rep.path_length_m - 105.0).abs() < 0.02,
            "{}",
            rep.path_length_m
        );
    }

    #[test]
    fn resampling_an_irregular_logger_reports_what_it_filled() {
        // A 6 s logger at 10 m/s resampled to 1 s: 5 of every 6 samples are filled except the
        // ones within half a step of a fix.
        let f: Vec<Fix> = (0..5)
            .map(|i| fx(6.0 * i as f64, 60.0 * i as f64, Some(10.0)))
            .collect();
        let (tr, rep) = clean(&track(f), &CleanOptions::default()).unwrap();
        assert_eq!(rep.samples, 25);
        assert_eq!(rep.filled_samples, 20);
        assert!((rep.filled_share - 0.8).abs() < 1e-12);
        assert!(
            (tr.distance_m() - 240.0).abs() < 0.01,
            "{}",
            tr.distance_m()
        );
        // Every 6 s interval is longer than two 1 s steps: four interpolated gaps.
        assert_eq!((rep.gaps.count, rep.gaps.interpolated.count), (4, 4));
    }

    #[test]
    fn any_step_lands_on_multiples_of_the_step() {
        let f: Vec<Fix> = (0..4)
            .map(|i| fx(i as f64, 10.0 * i as f64, Some(10.0)))
            .collect();
        let o = CleanOptions {
            step_s: Some(0.25),
            ..CleanOptions::default()
        };
        let (tr, _) = clean(&track(f), &o).unwrap();
        assert_eq!(tr.len(), 13);
        assert_eq!(tr.points[5].time_s, 1.25);
    }

    #[test]
    fn distance_true_speed_scales_the_receiver_to_the_chords() {
        // 1 Hz, the receiver reads 10 m/s while the fixes are 9.4 m apart (an MTK-like 6 %
        // under): scaled, every fix reads 9.4 m/s (chords of 9.4 m over a trapezoid of 10 m on
        // each side), and the trace is as long as the path.
        let f: Vec<Fix> = (0..6)
            .map(|i| fx(i as f64, 9.4 * i as f64, Some(10.0)))
            .collect();
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean_with(&track(f.clone()), &o, true).unwrap();
        for p in &tr.points {
            assert!((p.speed_mps - 9.4).abs() < 1e-4, "{p:?}");
        }
        assert!((segment_distance_m(&tr.points) - rep.path_length_m).abs() < 1e-3);
        // Off: the receiver's 10 m/s as it is.
        let (tr, _) = clean_with(&track(f), &o, false).unwrap();
        assert!(tr.points.iter().all(|p| p.speed_mps == 10.0));
        // A receiver at 0 while the positions move 3 m a second: no factor in [0.5, 2] helps,
        // so the speed comes from positions and the report counts it.
        let f: Vec<Fix> = (0..6)
            .map(|i| fx(i as f64, 3.0 * i as f64, Some(0.0)))
            .collect();
        let (tr, rep) = clean_with(&track(f), &o, true).unwrap();
        assert_eq!(rep.speed_scale_out_of_bounds, 6);
        assert!(tr.points.iter().all(|p| (p.speed_mps - 3.0).abs() < 1e-4));
    }

    #[test]
    fn distance_true_scales_over_the_rhythm_and_over_gaps_only_without_one() {
        // 1 Hz, the receiver reads 10 m/s over chords of 11 m, and one 6 s gap in the middle
        // covers only 30 m (a stop: ramps at (11² + 11²) / 60 = 4.03 m/s² fit in 5.45 s). The
        // gap's own fill covers its 30 m: over the 1 s intervals the scale is 11 / 10, 11 m/s
        // at every fix. Were the gap counted, a fix beside it would read 10 × (14 × 11 + 30) /
        // (14 × 10 + 60) = 9.2 m/s.
        let mut f: Vec<Fix> = (0..=15)
            .map(|i| fx(i as f64, 11.0 * i as f64, Some(10.0)))
            .collect();
        f.extend((0..=15).map(|i| fx(21.0 + i as f64, 195.0 + 11.0 * i as f64, Some(10.0))));
        let o = CleanOptions {
            step_s: None,
            ..CleanOptions::default()
        };
        let (tr, rep) = clean_with(&track(f), &o, true).unwrap();
        assert_eq!((rep.speed_scaled_to_chords, rep.gaps.idle.count), (32, 1));
        for p in &tr.points {
            assert!((p.speed_mps - 11.0).abs() < 0.01, "{p:?}");
        }
        // A 5 s logger has no interval within the rhythm: its gaps up to 3 × `min_gap_s`
        // give the scale, 55 m over a trapezoid of 50, 11 m/s.
        let f: Vec<Fix> = (0..8)
            .map(|i| fx(5.0 * i as f64, 55.0 * i as f64, Some(10.0)))
            .collect();
        let (tr, _) = clean_with(&track(f), &o, true).unwrap();
        for p in &tr.points {
            assert!((p.speed_mps - 11.0).abs() < 0.01, "{p:?}");
        }
    }

    #[test]
    fn each_segment_is_covered_from_its_first_to_its_last_fix() {
        // Fixes up to 4.8 s: the grid starts on the first fix and a last sample sits on the
        // last one, off the 1 s grid.
        let f: Vec<Fix> = [0.0, 1.3, 2.6, 3.5, 4.8]
            .iter()
            .map(|&t| fx(t, 5.0 * t, Some(5.0)))
            .collect();
        let (tr, _) = clean(&track(f), &CleanOptions::default()).unwrap();
        let times: Vec<f64> = tr.points.iter().map(|p| p.time_s).collect();
        assert_eq!(times, vec![0.0, 1.0, 2.0, 3.0, 4.0, 4.8]);
        // 5 m/s over 4.8 s.
        assert!((segment_distance_m(&tr.points) - 24.0).abs() < 1e-9);
    }

    #[test]
    fn smoothing_averages_within_the_window() {
        // Positions that move as the speeds 0, 0, 3, 0, 0 m/s say (trapezoids of 0, 1.5, 1.5,
        // 0 m), so the distance-true scaling leaves the receiver's speeds as they are.
        let x = [0.0, 0.0, 1.5, 3.0, 3.0];
        let f: Vec<Fix> = (0..5)
            .map(|i| fx(i as f64, x[i], Some(if i == 2 { 3.0 } else { 0.0 })))
            .collect();
        let o = CleanOptions {
            smooth_s: 2.0,
            ..CleanOptions::default()
        };
        let (tr, _) = clean(&track(f), &o).unwrap();
        let v: Vec<f64> = tr.speed_mps();
        assert_eq!(v, vec![0.0, 1.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn too_few_fixes_is_an_error_naming_the_track() {
        let e = clean(
            &track(vec![fx(0.0, 0.0, Some(1.0))]),
            &CleanOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("t: "), "{e}");
        assert!(e.contains("1 fix read, 0 left"), "{e}");
    }
}
