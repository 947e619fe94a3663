//! Statistics of a drive cycle or a logged trace.
//!
//! Every statistic is a property of the speed trace drawn as straight lines between its samples,
//! so it works on any sampling step (0.5 s, 1 s, 20 Hz, or uneven) and does not move when the
//! same trace is resampled finer: an interval from sample `i` to `i + 1` lasts `Δt`, covers
//! `Δt·(vᵢ + vᵢ₊₁)/2` metres (the trapezoid [`Cycle::distance_m`] uses), and has the constant
//! acceleration `aᵢ = (vᵢ₊₁ − vᵢ)/Δt`. Where the line crosses the idle or creep speed or a SAFD
//! speed edge, the interval's time is split at the crossing. Because each statistic is a ratio
//! of sums over intervals, the statistics of a sequence of micro-trips are ratios of the sums of
//! their sums ([`Sums`]); the candidate search relies on that.

use serde::{Deserialize, Serialize};

use crate::{Cycle, CycleError, KMH_PER_MPS};

/// Speed and acceleration limits that sort each interval into a driving mode and find stops.
///
/// The defaults and where they come from are in `docs/cycle.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// A sample slower than this is idle, km/h (also the stop speed).
    // GPS speeds of a standing car rarely read exactly 0 (the Kathmandu trace idles at
    // 0.02–0.9 km/h), hence a small positive limit.
    #[cfg_attr(feature = "clap", arg(long = "idle-kmh", value_name = "KMH",
        default_value_t = Thresholds::default().idle_speed_kmh))]
    pub idle_speed_kmh: f64,
    /// Moving slower than this at steady speed is creeping, km/h; a micro-trip must exceed it.
    // Steady: |a| within the acceleration threshold. A micro-trip must go faster than this
    // somewhere; a crawl between two stops belongs to the stop.
    #[cfg_attr(feature = "clap", arg(long = "creep-kmh", value_name = "KMH",
        default_value_t = Thresholds::default().creep_speed_kmh))]
    pub creep_speed_kmh: f64,
    /// |acceleration| above this is accelerating or decelerating, m/s².
    // An interval with a > this is accelerating, with a < −this decelerating.
    #[cfg_attr(feature = "clap", arg(long, value_name = "MPS2",
        default_value_t = Thresholds::default().accel_threshold_mps2))]
    pub accel_threshold_mps2: f64,
    /// An idle period must last this long to be a stop, s.
    // An idle period is the speed line below the idle speed.
    #[cfg_attr(feature = "clap", arg(long, value_name = "S",
        default_value_t = Thresholds::default().min_stop_s))]
    pub min_stop_s: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            idle_speed_kmh: 1.0,
            creep_speed_kmh: 5.0,
            accel_threshold_mps2: 0.1,
            min_stop_s: 2.0,
        }
    }
}

impl Thresholds {
    /// Checks that the limits are finite and ordered.
    pub fn validate(&self) -> Result<(), CycleError> {
        let bad = |message: String| Err(CycleError::Options { message });
        let t = self;
        for (name, v) in [
            ("idle speed", t.idle_speed_kmh),
            ("creep speed", t.creep_speed_kmh),
            ("acceleration threshold", t.accel_threshold_mps2),
            ("minimum stop time", t.min_stop_s),
        ] {
            if !v.is_finite() || v < 0.0 {
                return bad(format!("the {name} is {v}; expected a finite value ≥ 0"));
            }
        }
        if t.idle_speed_kmh <= 0.0 {
            return bad("the idle speed must be > 0 km/h".into());
        }
        if t.creep_speed_kmh < t.idle_speed_kmh {
            return bad(format!(
                "the creep speed ({} km/h) must not be below the idle speed ({} km/h)",
                t.creep_speed_kmh, t.idle_speed_kmh
            ));
        }
        Ok(())
    }

    pub(crate) fn idle_mps(&self) -> f64 {
        self.idle_speed_kmh / KMH_PER_MPS
    }

    pub(crate) fn creep_mps(&self) -> f64 {
        self.creep_speed_kmh / KMH_PER_MPS
    }
}

/// The bins of the speed–acceleration frequency distribution (SAFD).
///
/// Speed bins are `[k·step, (k+1)·step)` from 0; the last one also holds every faster interval.
/// Acceleration bins are centred on multiples of the step, `[(k−½)·step, (k+½)·step)` for
/// `k = −K…K`, `K = round(accel_max/step)`, so steady driving and idling fall into the middle
/// bin rather than on an edge; the outer bins hold everything beyond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct SafdBins {
    /// SAFD speed bin width, km/h.
    #[cfg_attr(feature = "clap", arg(long = "safd-speed-step-kmh", value_name = "KMH",
        default_value_t = SafdBins::default().speed_step_kmh))]
    pub speed_step_kmh: f64,
    /// SAFD top speed (the last bin holds everything faster), km/h.
    #[cfg_attr(feature = "clap", arg(long = "safd-speed-max-kmh", value_name = "KMH",
        default_value_t = SafdBins::default().speed_max_kmh))]
    pub speed_max_kmh: f64,
    /// SAFD acceleration bin width, m/s².
    #[cfg_attr(feature = "clap", arg(long = "safd-accel-step-mps2", value_name = "MPS2",
        default_value_t = SafdBins::default().accel_step_mps2))]
    pub accel_step_mps2: f64,
    /// SAFD outermost acceleration bin centre, ±m/s².
    #[cfg_attr(feature = "clap", arg(long = "safd-accel-max-mps2", value_name = "MPS2",
        default_value_t = SafdBins::default().accel_max_mps2))]
    pub accel_max_mps2: f64,
}

impl Default for SafdBins {
    fn default() -> Self {
        SafdBins {
            speed_step_kmh: 5.0,
            speed_max_kmh: 140.0,
            accel_step_mps2: 0.25,
            accel_max_mps2: 3.0,
        }
    }
}

/// Fraction of a bin width within which a value just below an edge is taken as on it (floating
/// rounding of unit conversions, not measurement resolution).
pub(crate) const EDGE_SNAP: f64 = 1e-9;

/// Bin layout precomputed from [`SafdBins`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct SafdGrid {
    speed_step_mps: f64,
    pub(crate) n_speed: usize,
    accel_step: f64,
    half: i64,
    pub(crate) n_accel: usize,
}

impl SafdBins {
    /// Checks that the bins are finite, positive and not absurdly many.
    pub fn validate(&self) -> Result<(), CycleError> {
        let b = self;
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let accel_ok = b.accel_max_mps2.is_finite() && b.accel_max_mps2 >= 0.0;
        if !(ok(b.speed_step_kmh) && ok(b.speed_max_kmh) && ok(b.accel_step_mps2) && accel_ok) {
            return Err(CycleError::Options {
                message: format!("SAFD bins need positive finite steps and ranges, got {b:?}"),
            });
        }
        let g = self.grid();
        if g.n_speed * g.n_accel > 1_000_000 {
            return Err(CycleError::Options {
                message: format!(
                    "SAFD bins {} × {} are more than a million; use wider steps",
                    g.n_speed, g.n_accel
                ),
            });
        }
        Ok(())
    }

    pub(crate) fn grid(&self) -> SafdGrid {
        let n_speed = ((self.speed_max_kmh / self.speed_step_kmh).ceil() as usize).max(1);
        let half = (self.accel_max_mps2 / self.accel_step_mps2).round() as i64;
        SafdGrid {
            speed_step_mps: self.speed_step_kmh / KMH_PER_MPS,
            n_speed,
            accel_step: self.accel_step_mps2,
            half,
            n_accel: (2 * half + 1) as usize,
        }
    }
}

impl SafdGrid {
    pub(crate) fn len(&self) -> usize {
        self.n_speed * self.n_accel
    }

    /// The bin of an interval with mean speed `v` (m/s) and acceleration `a` (m/s²).
    ///
    /// Bins are closed below and open above, `[k·w, (k+1)·w)` for speed and
    /// `[(k−½)·w, (k+½)·w)` for acceleration, so `a = −w/2` is in the middle bin and `a = +w/2`
    /// in the next one up. A value within [`EDGE_SNAP`] of a bin width below an edge counts as on
    /// it: a speed logged as 10 km/h is 2.777… m/s, which divided by the 5 km/h step in m/s
    /// lands a rounding error below 2.
    pub(crate) fn bin(&self, v: f64, a: f64) -> usize {
        let s = self.speed_bin(v);
        let k =
            ((a / self.accel_step + 0.5 + EDGE_SNAP).floor() as i64).clamp(-self.half, self.half);
        s * self.n_accel + (k + self.half) as usize
    }

    /// Hands `on_bin` the seconds an interval from `v0` to `v1` (m/s) at acceleration `a` spends
    /// in each speed bin: the time the speed line is within the bin, so a trace resampled finer
    /// along the same lines has the same SAFD.
    #[inline]
    pub(crate) fn split(
        &self,
        v0: f64,
        v1: f64,
        a: f64,
        dt: f64,
        on_bin: &mut impl FnMut(usize, f64),
    ) {
        let col = self.bin(0.0, a);
        let (lo, hi) = if v0 <= v1 { (v0, v1) } else { (v1, v0) };
        let (b_lo, b_hi) = (self.speed_bin(lo), self.speed_bin(hi));
        if b_lo == b_hi || hi <= lo {
            on_bin(b_lo * self.n_accel + col, dt);
            return;
        }
        let w = self.speed_step_mps;
        for b in b_lo..=b_hi {
            let e0 = if b == b_lo { lo } else { b as f64 * w };
            let e1 = if b == b_hi { hi } else { (b + 1) as f64 * w };
            let part = dt * ((e1 - e0) / (hi - lo)).max(0.0);
            if part > 0.0 {
                on_bin(b * self.n_accel + col, part);
            }
        }
    }

    /// The speed bin (row) of speed `v`, m/s.
    pub(crate) fn speed_bin(&self, v: f64) -> usize {
        ((v / self.speed_step_mps + EDGE_SNAP).floor().max(0.0) as usize).min(self.n_speed - 1)
    }
}

/// Speed–acceleration frequency distribution: the share of time spent in each speed ×
/// acceleration bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Safd {
    /// The bins used.
    pub bins: SafdBins,
    /// Number of speed bins (rows).
    pub speed_bins: usize,
    /// Number of acceleration bins (columns).
    pub accel_bins: usize,
    /// Lower edge of each speed bin, km/h.
    pub speed_lo_kmh: Vec<f64>,
    /// Centre of each acceleration bin, m/s².
    pub accel_centre_mps2: Vec<f64>,
    /// Share of the duration in each bin, percent, row-major (speed bin × acceleration bins + acceleration bin).
    pub time_pct: Vec<f64>,
}

impl Safd {
    pub(crate) fn from_seconds(bins: SafdBins, seconds: &[f64], duration_s: f64) -> Self {
        let g = bins.grid();
        let scale = if duration_s > 0.0 {
            100.0 / duration_s
        } else {
            0.0
        };
        Safd {
            bins,
            speed_bins: g.n_speed,
            accel_bins: g.n_accel,
            speed_lo_kmh: (0..g.n_speed)
                .map(|k| k as f64 * bins.speed_step_kmh)
                .collect(),
            accel_centre_mps2: (-g.half..=g.half)
                .map(|k| k as f64 * bins.accel_step_mps2)
                .collect(),
            time_pct: seconds.iter().map(|s| s * scale).collect(),
        }
    }

    /// SAFD difference of `self` from a reference distribution `p`, percent:
    /// `Σ (cᵢ − pᵢ)² / Σ pᵢ² × 100`. `None` when the bins differ.
    pub fn difference_pct(&self, p: &Safd) -> Option<f64> {
        if self.bins != p.bins || self.time_pct.len() != p.time_pct.len() {
            return None;
        }
        Some(distribution_difference_pct(&self.time_pct, &p.time_pct))
    }
}

/// Vehicle-specific power of a light-duty vehicle on level road, kW/t (= W/kg): Jiménez-Palacios
/// (1999), `VSP = v·(1.1·a + 9.81·grade + 0.132) + 0.000302·v³` with `v` in m/s, `a` in m/s²
/// and grade 0 (the traces carry no road grade).
#[inline]
pub fn vsp_kw_per_t(v_mps: f64, a_mps2: f64) -> f64 {
    v_mps * (1.1 * a_mps2 + 0.132) + 0.000302 * v_mps * v_mps * v_mps
}

/// Lower edge of the first VSP bin, kW/t; time below it is counted in the first bin.
pub const VSP_LO_KW_PER_T: f64 = -20.0;
/// Width of a VSP bin, kW/t.
pub const VSP_BIN_KW_PER_T: f64 = 1.0;
/// Number of VSP bins: 1 kW/t wide from −20 to +40 kW/t (time at or above +40 is counted in the
/// last bin).
pub const VSP_BINS: usize = 60;

/// The VSP bin of a VSP value: the 1 kW/t bin it falls in, the ends catching what lies beyond.
#[inline]
fn vsp_bin(vsp: f64) -> usize {
    // A float-to-integer `as` saturates: below the first bin (and NaN) it gives 0.
    let k = ((vsp - VSP_LO_KW_PER_T) / VSP_BIN_KW_PER_T).floor() as usize;
    k.min(VSP_BINS - 1)
}

/// Adds to `seconds` (of [`VSP_BINS`] bins) each interval's duration at the bin of its VSP, from
/// its mean speed and its acceleration.
pub(crate) fn vsp_seconds(t: &[f64], v: &[f64], seconds: &mut [f64]) {
    for (tw, vw) in t.windows(2).zip(v.windows(2)) {
        let dt = tw[1] - tw[0];
        if dt > 0.0 {
            let p = vsp_kw_per_t(0.5 * (vw[0] + vw[1]), (vw[1] - vw[0]) / dt);
            if let Some(s) = seconds.get_mut(vsp_bin(p)) {
                *s += dt;
            }
        }
    }
}

/// Vehicle-specific power distribution: the share of time in each 1 kW/t VSP bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VspDistribution {
    /// Lower edge of each bin, kW/t (the first bin also holds everything below its edge, the
    /// last everything above).
    pub lo_kw_per_t: Vec<f64>,
    /// Share of the duration in each bin, %.
    pub time_pct: Vec<f64>,
}

impl Default for VspDistribution {
    fn default() -> Self {
        VspDistribution::from_seconds(&[0.0; VSP_BINS], 0.0)
    }
}

impl VspDistribution {
    pub(crate) fn from_seconds(seconds: &[f64], duration_s: f64) -> Self {
        let scale = if duration_s > 0.0 {
            100.0 / duration_s
        } else {
            0.0
        };
        VspDistribution {
            lo_kw_per_t: (0..seconds.len())
                .map(|k| VSP_LO_KW_PER_T + k as f64 * VSP_BIN_KW_PER_T)
                .collect(),
            time_pct: seconds.iter().map(|s| s * scale).collect(),
        }
    }

    /// Difference from a reference distribution `p` as for the SAFD,
    /// `Σ (cᵢ − pᵢ)² / Σ pᵢ² × 100`, %. `None` when the bins differ.
    pub fn difference_pct(&self, p: &VspDistribution) -> Option<f64> {
        if self.lo_kw_per_t != p.lo_kw_per_t || self.time_pct.len() != p.time_pct.len() {
            return None;
        }
        Some(distribution_difference_pct(&self.time_pct, &p.time_pct))
    }
}

/// What the statistics are computed with.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields)]
pub struct StatsOptions {
    /// Mode and stop limits.
    #[cfg_attr(feature = "clap", command(flatten))]
    pub thresholds: Thresholds,
    /// SAFD bins.
    #[cfg_attr(feature = "clap", command(flatten))]
    pub safd: SafdBins,
}

impl StatsOptions {
    /// Checks both parts.
    pub fn validate(&self) -> Result<(), CycleError> {
        self.thresholds.validate()?;
        self.safd.validate()
    }
}

/// The statistics of one cycle or trace. SI units, named in each field; shares in percent of the
/// duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleStats {
    /// The cycle's name.
    pub name: String,
    /// Number of samples.
    pub samples: usize,
    /// Shortest and longest sampling step, s.
    pub step_min_s: f64,
    /// Longest sampling step, s.
    pub step_max_s: f64,
    /// Last time minus first time, s.
    pub duration_s: f64,
    /// Trapezoidal distance, m.
    pub distance_m: f64,
    /// Distance over duration (idle included), m/s.
    pub avg_speed_mps: f64,
    /// Distance over the time not idle, m/s.
    pub avg_running_speed_mps: f64,
    /// Largest sample speed, m/s.
    pub max_speed_mps: f64,
    /// Largest forward-difference acceleration, m/s².
    pub max_accel_mps2: f64,
    /// Most negative forward-difference acceleration (a negative number), m/s².
    pub max_decel_mps2: f64,
    /// Time-weighted mean acceleration over the accelerating intervals, m/s².
    pub avg_accel_mps2: f64,
    /// Time-weighted mean acceleration over the decelerating intervals (negative), m/s².
    pub avg_decel_mps2: f64,
    /// Root mean square of the acceleration over the whole duration, m/s².
    pub rms_accel_mps2: f64,
    /// Idle time share, %.
    pub idle_pct: f64,
    /// Creeping time share, %.
    pub creep_pct: f64,
    /// Accelerating time share, %.
    pub accel_pct: f64,
    /// Decelerating time share, %.
    pub decel_pct: f64,
    /// Cruising time share, %.
    pub cruise_pct: f64,
    /// Number of stops: idle periods lasting at least the minimum stop time after the vehicle
    /// has moved (a plain count; see `microtrips` for the cuts).
    pub stops: u32,
    /// Stops per kilometre, 1/km.
    pub stops_per_km: f64,
    /// Number of micro-trips the trace is cut into (stops inside a crawl do not cut).
    pub microtrips: u32,
    /// Relative positive acceleration by the EU RDE definition, on the trace interpolated to
    /// 1 Hz: `Σ vₖ·aₖ·1 s / distance` over samples with central-difference `aₖ > 0.1 m/s²`, m/s².
    pub rpa_mps2: f64,
    /// Relative positive acceleration with forward differences at the trace's own step,
    /// `Σ vᵢ·aᵢ⁺·Δt / distance` (this tool's definition before the RDE one), m/s².
    pub rpa_forward_mps2: f64,
    /// Positive kinetic energy `Σ (vᵢ₊₁² − vᵢ²)⁺ / distance`, m/s².
    pub pke_mps2: f64,
    /// Speed–acceleration frequency distribution.
    pub safd: Safd,
    /// Kinetic intensity, characteristic acceleration over aerodynamic speed² (O'Keefe et al.
    /// 2007), 1/km.
    #[serde(default)]
    pub kinetic_intensity_per_km: f64,
    /// Vehicle-specific power distribution.
    #[serde(default)]
    pub vsp: VspDistribution,
}

/// Additive sums over a run of intervals. The statistics of any sequence of runs are functions of
/// the element-wise sum (and max) of their `Sums`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sums {
    /// Σ Δt, s.
    pub duration_s: f64,
    /// Σ distance, m.
    pub distance_m: f64,
    /// Idle time, s.
    pub idle_s: f64,
    /// Creeping time, s.
    pub creep_s: f64,
    /// Accelerating time, s.
    pub accel_s: f64,
    /// Decelerating time, s.
    pub decel_s: f64,
    /// Cruising time, s.
    pub cruise_s: f64,
    /// Σ a·Δt over accelerating intervals, m/s.
    pub accel_dv_mps: f64,
    /// Σ a·Δt over decelerating intervals (negative), m/s.
    pub decel_dv_mps: f64,
    /// Σ a²·Δt, m²/s³.
    pub a2dt: f64,
    /// Σ vₖ·aₖ·1 s over the 1 Hz samples with central-difference aₖ > 0.1 m/s² (RDE), m²/s².
    pub rpa_m2ps2: f64,
    /// Σ vᵢ·aᵢ⁺·Δt with forward differences, m²/s².
    pub rpa_forward_m2ps2: f64,
    /// Σ (vᵢ₊₁² − vᵢ²)⁺, m²/s².
    pub pke_m2ps2: f64,
    /// ∫ v³ dt along the speed line, straight between samples (the numerator of kinetic
    /// intensity's aerodynamic speed squared), m³/s².
    #[serde(default)]
    pub v3dt_m3ps2: f64,
    /// Number of stops.
    pub stops: f64,
    /// Number of micro-trips.
    pub microtrips: f64,
    /// Largest sample speed, m/s.
    pub max_speed_mps: f64,
    /// Largest interval acceleration, m/s².
    pub max_accel_mps2: f64,
    /// Most negative interval acceleration, m/s².
    pub min_accel_mps2: f64,
}

impl Sums {
    /// Sums of nothing: neutral for [`Sums::add`].
    pub const ZERO: Sums = Sums {
        duration_s: 0.0,
        distance_m: 0.0,
        idle_s: 0.0,
        creep_s: 0.0,
        accel_s: 0.0,
        decel_s: 0.0,
        cruise_s: 0.0,
        accel_dv_mps: 0.0,
        decel_dv_mps: 0.0,
        a2dt: 0.0,
        rpa_m2ps2: 0.0,
        rpa_forward_m2ps2: 0.0,
        pke_m2ps2: 0.0,
        v3dt_m3ps2: 0.0,
        stops: 0.0,
        microtrips: 0.0,
        max_speed_mps: 0.0,
        max_accel_mps2: f64::NEG_INFINITY,
        min_accel_mps2: f64::INFINITY,
    };

    /// Adds another run's sums to these.
    #[inline]
    pub fn add(&mut self, o: &Sums) {
        self.duration_s += o.duration_s;
        self.distance_m += o.distance_m;
        self.idle_s += o.idle_s;
        self.creep_s += o.creep_s;
        self.accel_s += o.accel_s;
        self.decel_s += o.decel_s;
        self.cruise_s += o.cruise_s;
        self.accel_dv_mps += o.accel_dv_mps;
        self.decel_dv_mps += o.decel_dv_mps;
        self.a2dt += o.a2dt;
        self.rpa_m2ps2 += o.rpa_m2ps2;
        self.rpa_forward_m2ps2 += o.rpa_forward_m2ps2;
        self.pke_m2ps2 += o.pke_m2ps2;
        self.v3dt_m3ps2 += o.v3dt_m3ps2;
        self.stops += o.stops;
        self.microtrips += o.microtrips;
        self.max_speed_mps = self.max_speed_mps.max(o.max_speed_mps);
        self.max_accel_mps2 = self.max_accel_mps2.max(o.max_accel_mps2);
        self.min_accel_mps2 = self.min_accel_mps2.min(o.min_accel_mps2);
    }

    /// Sums over samples `first..=last` of `c` (the intervals between them); `on_bin(bin, Δt)`
    /// receives each interval's SAFD bin.
    pub(crate) fn over(
        c: &Cycle,
        first: usize,
        last: usize,
        th: &Thresholds,
        grid: &SafdGrid,
        on_bin: impl FnMut(usize, f64),
    ) -> Sums {
        Sums::over_slices(&c.time_s, &c.speed_mps, first, last, th, grid, on_bin)
    }

    /// [`Sums::over`] on bare time (s) and speed (m/s) slices of equal length.
    pub(crate) fn over_slices(
        t: &[f64],
        v: &[f64],
        first: usize,
        last: usize,
        th: &Thresholds,
        grid: &SafdGrid,
        mut on_bin: impl FnMut(usize, f64),
    ) -> Sums {
        let (idle, creep, athr) = (th.idle_mps(), th.creep_mps(), th.accel_threshold_mps2);
        let mut s = Sums::ZERO;
        let last = last.min(t.len().min(v.len()).saturating_sub(1));
        if let Some(vs) = v.get(first..=last) {
            s.max_speed_mps = vs.iter().fold(0.0, |m: f64, &x| m.max(x));
        }
        for i in first..last {
            let dt = t[i + 1] - t[i];
            let (v0, v1) = (v[i], v[i + 1]);
            let a = (v1 - v0) / dt;
            s.duration_s += dt;
            s.distance_m += 0.5 * (v0 + v1) * dt;
            s.a2dt += a * a * dt;
            // ∫v³dt on the straight line from v0 to v1, exact: the same at any sampling of it.
            s.v3dt_m3ps2 += 0.25 * dt * (v0 + v1) * (v0 * v0 + v1 * v1);
            s.max_accel_mps2 = s.max_accel_mps2.max(a);
            s.min_accel_mps2 = s.min_accel_mps2.min(a);
            if a > 0.0 {
                s.rpa_forward_m2ps2 += v0 * a * dt;
                s.pke_m2ps2 += v1 * v1 - v0 * v0;
            }
            // The time the speed line spends below the idle speed is idle whatever the
            // acceleration; the rest takes the interval's mode.
            let below_idle = share_below(v0, v1, idle);
            let idle_t = dt * below_idle;
            let moving_t = dt - idle_t;
            s.idle_s += idle_t;
            if a > athr {
                s.accel_s += moving_t;
                s.accel_dv_mps += a * moving_t;
            } else if a < -athr {
                s.decel_s += moving_t;
                s.decel_dv_mps += a * moving_t;
            } else {
                let creep_t = (dt * (share_below(v0, v1, creep) - below_idle)).clamp(0.0, moving_t);
                s.creep_s += creep_t;
                s.cruise_s += moving_t - creep_t;
            }
            grid.split(v0, v1, a, dt, &mut on_bin);
        }
        s.rpa_m2ps2 = rde_rpa_m2ps2(t, v, first, last);
        s
    }

    /// Time not idle, s.
    pub fn running_s(&self) -> f64 {
        self.duration_s - self.idle_s
    }

    /// The statistic `p` of these sums (SAFD excluded: see [`Param::Safd`]).
    #[inline]
    pub fn value(&self, p: Param) -> f64 {
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        let pct = |x: f64| ratio(x, self.duration_s) * 100.0;
        match p {
            Param::AvgSpeed => ratio(self.distance_m, self.duration_s),
            Param::AvgRunningSpeed => ratio(self.distance_m, self.running_s()),
            Param::AvgAccel => ratio(self.accel_dv_mps, self.accel_s),
            Param::AvgDecel => ratio(self.decel_dv_mps, self.decel_s),
            Param::IdlePct => pct(self.idle_s),
            Param::AccelPct => pct(self.accel_s),
            Param::DecelPct => pct(self.decel_s),
            Param::CruisePct => pct(self.cruise_s),
            Param::CreepPct => pct(self.creep_s),
            Param::Rpa => ratio(self.rpa_m2ps2, self.distance_m),
            Param::RpaForward => ratio(self.rpa_forward_m2ps2, self.distance_m),
            Param::Pke => ratio(self.pke_m2ps2, self.distance_m),
            Param::RmsAccel => ratio(self.a2dt, self.duration_s).sqrt(),
            // O'Keefe et al. 2007: characteristic acceleration Σ(½Δv²)⁺/D over aerodynamic speed²
            // ∫v³dt/D; the distances cancel. Per m, × 1000 for per km.
            Param::KineticIntensity => ratio(self.pke_m2ps2, 2.0 * self.v3dt_m3ps2) * 1000.0,
            Param::StopsPerKm => ratio(self.stops, self.distance_m / 1000.0),
            Param::MaxSpeed => self.max_speed_mps,
            Param::MaxAccel => finite_or_zero(self.max_accel_mps2),
            Param::MaxDecel => finite_or_zero(self.min_accel_mps2),
            Param::Safd | Param::Vsp => 0.0,
        }
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Share of an interval during which the straight line from `v0` to `v1` is below `u`.
#[inline]
pub(crate) fn share_below(v0: f64, v1: f64, u: f64) -> f64 {
    let (lo, hi) = if v0 <= v1 { (v0, v1) } else { (v1, v0) };
    if hi <= lo {
        return if lo < u { 1.0 } else { 0.0 };
    }
    ((u - lo) / (hi - lo)).clamp(0.0, 1.0)
}

/// Acceleration above which an RDE 1 Hz sample counts as accelerating, m/s² (Regulation (EU)
/// 2017/1151, Annex IIIA, Appendix 7a: `a > 0.1 m/s²` for v·a_pos and RPA).
pub const RDE_POSITIVE_ACCEL_MPS2: f64 = 0.1;

/// The RDE numerator of RPA over samples `first..=last`: the speed line sampled at 1 Hz from
/// `t[first]`, `aₖ = (vₖ₊₁ − vₖ₋₁)/2 s` (central difference; the first and last 1 Hz samples
/// have none), and `Σ vₖ·aₖ·1 s` over `aₖ > 0.1 m/s²`, m²/s².
pub(crate) fn rde_rpa_m2ps2(t: &[f64], v: &[f64], first: usize, last: usize) -> f64 {
    let (Some(&t0), Some(&t_end)) = (t.get(first), t.get(last)) else {
        return 0.0;
    };
    let n = ((t_end - t0) + 1e-9).floor();
    // Fewer than three 1 Hz samples (or a NaN time) have no central difference.
    if n.is_nan() || n < 2.0 {
        return 0.0;
    }
    let n = n as usize;
    let mut j = first;
    let mut at = |time: f64| -> f64 {
        while j + 1 < last && t[j + 1] <= time {
            j += 1;
        }
        let (ta, tb) = (t[j], t[j + 1]);
        let f = if tb > ta {
            ((time - ta) / (tb - ta)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        v[j] + (v[j + 1] - v[j]) * f
    };
    let (mut prev, mut cur) = (at(t0), at(t0 + 1.0));
    let mut sum = 0.0;
    for k in 1..n {
        let next = at(t0 + (k + 1) as f64);
        let a = 0.5 * (next - prev);
        if a > RDE_POSITIVE_ACCEL_MPS2 {
            sum += cur * a;
        }
        prev = cur;
        cur = next;
    }
    sum
}

/// A statistic that can be a target of the cycle assessment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Param {
    /// Average speed, m/s.
    AvgSpeed,
    /// Average running speed, m/s.
    AvgRunningSpeed,
    /// Average acceleration, m/s².
    AvgAccel,
    /// Average deceleration, m/s².
    AvgDecel,
    /// Idle share, %.
    IdlePct,
    /// Accelerating share, %.
    AccelPct,
    /// Decelerating share, %.
    DecelPct,
    /// Cruising share, %.
    CruisePct,
    /// Creeping share, %.
    CreepPct,
    /// Relative positive acceleration (EU RDE definition), m/s².
    Rpa,
    /// Relative positive acceleration with forward differences at the trace's step, m/s².
    RpaForward,
    /// Positive kinetic energy, m/s².
    Pke,
    /// RMS acceleration, m/s².
    RmsAccel,
    /// Stops per km.
    StopsPerKm,
    /// Maximum speed, m/s.
    MaxSpeed,
    /// Maximum acceleration, m/s².
    MaxAccel,
    /// Maximum deceleration, m/s².
    MaxDecel,
    /// SAFD difference from the population, % (its population value is 0 by definition).
    Safd,
    /// Kinetic intensity (O'Keefe et al. 2007), 1/km.
    KineticIntensity,
    /// VSP-distribution difference from the population, % (like `Safd`: population value 0).
    Vsp,
}

impl Param {
    /// Every parameter, in table order.
    pub const ALL: [Param; 20] = [
        Param::AvgSpeed,
        Param::AvgRunningSpeed,
        Param::AvgAccel,
        Param::AvgDecel,
        Param::IdlePct,
        Param::AccelPct,
        Param::DecelPct,
        Param::CruisePct,
        Param::CreepPct,
        Param::Rpa,
        Param::RpaForward,
        Param::Pke,
        Param::RmsAccel,
        Param::StopsPerKm,
        Param::MaxSpeed,
        Param::MaxAccel,
        Param::MaxDecel,
        Param::Safd,
        Param::KineticIntensity,
        Param::Vsp,
    ];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Param::AvgSpeed => "avg_speed",
            Param::AvgRunningSpeed => "avg_running_speed",
            Param::AvgAccel => "avg_accel",
            Param::AvgDecel => "avg_decel",
            Param::IdlePct => "idle_pct",
            Param::AccelPct => "accel_pct",
            Param::DecelPct => "decel_pct",
            Param::CruisePct => "cruise_pct",
            Param::CreepPct => "creep_pct",
            Param::Rpa => "rpa",
            Param::RpaForward => "rpa_forward",
            Param::Pke => "pke",
            Param::RmsAccel => "rms_accel",
            Param::StopsPerKm => "stops_per_km",
            Param::MaxSpeed => "max_speed",
            Param::MaxAccel => "max_accel",
            Param::MaxDecel => "max_decel",
            Param::Safd => "safd",
            Param::KineticIntensity => "kinetic_intensity",
            Param::Vsp => "vsp",
        }
    }

    /// The SI unit of [`Sums::value`] for this parameter.
    pub fn unit(self) -> &'static str {
        match self {
            Param::AvgSpeed | Param::AvgRunningSpeed | Param::MaxSpeed => "m/s",
            Param::AvgAccel
            | Param::AvgDecel
            | Param::Rpa
            | Param::RpaForward
            | Param::Pke
            | Param::RmsAccel
            | Param::MaxAccel
            | Param::MaxDecel => "m/s²",
            Param::IdlePct
            | Param::AccelPct
            | Param::DecelPct
            | Param::CruisePct
            | Param::CreepPct
            | Param::Safd
            | Param::Vsp => "%",
            Param::StopsPerKm | Param::KineticIntensity => "1/km",
        }
    }

    /// The statistic as people read it: its name with the unit shown (`avg_speed_kmh`,
    /// `max_accel_mps2`, `safd_diff_pct`) and `v`, in the parameter's SI unit, in that unit.
    pub fn display(self, v: f64) -> (String, f64) {
        match self.unit() {
            "m/s" => (format!("{}_kmh", self.name()), v * KMH_PER_MPS),
            "m/s²" => (format!("{}_mps2", self.name()), v),
            _ if self.is_distribution() => (format!("{}_diff_pct", self.name()), v),
            _ => (self.name().to_string(), v),
        }
    }

    /// A distribution difference from the population (SAFD, VSP) rather than a value: its
    /// population value is 0 and the candidate's is the difference itself, %.
    pub fn is_distribution(self) -> bool {
        matches!(self, Param::Safd | Param::Vsp)
    }

    /// Looks a parameter up by [`Param::name`].
    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.iter().copied().find(|p| p.name() == name)
    }
}

/// Sample range of a micro-trip within its trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Span {
    pub first: usize,
    pub last: usize,
    /// The micro-trip ends in a stop (every one but possibly the last).
    pub ends_in_stop: bool,
}

/// A trace's stops and its micro-trips (see `crate::microtrip` for the rules).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Cuts {
    /// First idle sample of each stop.
    pub stops: Vec<usize>,
    /// The micro-trips, in order; neighbours share their cut sample.
    pub spans: Vec<Span>,
}

/// The first idle sample of each stop of bare time (s) and speed (m/s) slices: a run of samples
/// slower than the idle speed, after some sample at or above it, whose speed line stays below the
/// idle speed for at least the minimum stop time. The run's idle time starts where the line
/// from the last moving sample crosses the idle speed and ends where the line to the next moving
/// sample crosses it (or at the last sample), so it is the same at any sampling of the line.
pub(crate) fn stop_starts(t: &[f64], v: &[f64], th: &Thresholds) -> Vec<usize> {
    let n = v.len().min(t.len());
    let idle = th.idle_mps();
    let crossing = |i: usize, j: usize| -> f64 {
        // Time where the line from sample i to sample j (one each side of the idle speed) crosses.
        let f = share_below(v[i], v[j], idle);
        if v[i] < idle {
            t[i] + (t[j] - t[i]) * f
        } else {
            t[j] - (t[j] - t[i]) * f
        }
    };
    let mut stops = Vec::new();
    let mut moved = false;
    let mut i = 0;
    while i < n {
        if v[i] >= idle {
            moved = true;
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < n && v[j + 1] < idle {
            j += 1;
        }
        if moved {
            let begin = crossing(i - 1, i);
            let end = if j + 1 < n { crossing(j, j + 1) } else { t[j] };
            if end - begin >= th.min_stop_s {
                stops.push(i);
            }
        }
        i = j + 1;
    }
    stops
}

/// Cuts bare time (s) and speed (m/s) slices of equal length into micro-trips at their stops.
pub(crate) fn cut(t: &[f64], v: &[f64], th: &Thresholds) -> Cuts {
    let n = v.len().min(t.len());
    if n < 2 {
        return Cuts {
            stops: Vec::new(),
            spans: vec![Span {
                first: 0,
                last: n.saturating_sub(1),
                ends_in_stop: false,
            }],
        };
    }
    let creep = th.creep_mps();
    let stops = stop_starts(t, v, th);
    // Keep a stop as a cut only if the micro-trip it closes went faster than the creep speed.
    let peak = |a: usize, b: usize| v[a..=b].iter().fold(0.0f64, |m, &x| m.max(x));
    let mut cuts: Vec<usize> = Vec::new();
    let mut from = 0;
    for &s in &stops {
        // Otherwise everything since the last cut was a crawl, and this stop joins it.
        if peak(from, s) >= creep {
            cuts.push(s);
            from = s;
        }
    }
    // A last micro-trip that only crawls is merged into the one before.
    if let Some(&last_cut) = cuts.last() {
        if peak(last_cut, n - 1) < creep {
            cuts.pop();
        }
    }
    // The last micro-trip ends in a stop if one starts after its last fast sample.
    let first_of_last = cuts.last().copied().unwrap_or(0);
    let ends_in_stop = (first_of_last..n)
        .rev()
        .find(|&k| v[k] >= creep)
        .is_some_and(|f| stops.iter().any(|&s| s > f));
    let mut spans = Vec::with_capacity(cuts.len() + 1);
    let mut first = 0;
    for &c in &cuts {
        spans.push(Span {
            first,
            last: c,
            ends_in_stop: true,
        });
        first = c;
    }
    spans.push(Span {
        first,
        last: n - 1,
        ends_in_stop,
    });
    Cuts { stops, spans }
}

/// [`stats`] of each cycle; an error names the cycle it concerns.
pub fn stats_each(cycles: &[Cycle], opts: &StatsOptions) -> Result<Vec<CycleStats>, CycleError> {
    cycles
        .iter()
        .map(|c| {
            stats(c, opts).map_err(|e| CycleError::Of {
                name: c.name.clone(),
                source: Box::new(e),
            })
        })
        .collect()
}

/// Statistics of a whole cycle or trace.
///
/// Errors when the options are invalid or the trace never moves (distance and running time are
/// then 0 and the per-distance statistics undefined).
pub fn stats(c: &Cycle, opts: &StatsOptions) -> Result<CycleStats, CycleError> {
    opts.validate()?;
    c.validate()?;
    let grid = opts.safd.grid();
    let mut hist = vec![0.0; grid.len()];
    let mut s = Sums::over(c, 0, c.len() - 1, &opts.thresholds, &grid, |b, dt| {
        hist[b] += dt
    });
    let cuts = cut(&c.time_s, &c.speed_mps, &opts.thresholds);
    s.stops = cuts.stops.len() as f64;
    s.microtrips = cuts.spans.len() as f64;
    let mut vsp = vec![0.0; VSP_BINS];
    vsp_seconds(&c.time_s, &c.speed_mps, &mut vsp);
    finish(
        c.name.clone(),
        c.len(),
        step_range(c),
        &s,
        Safd::from_seconds(opts.safd, &hist, s.duration_s),
        VspDistribution::from_seconds(&vsp, s.duration_s),
    )
}

/// Shortest and longest sampling step of a cycle, s.
pub(crate) fn step_range(c: &Cycle) -> (f64, f64) {
    c.time_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
            (lo.min(d), hi.max(d))
        })
}

/// Statistics of a population: every interval of every trace, as if the traces were one.
pub fn population_stats(
    population: &[Cycle],
    opts: &StatsOptions,
) -> Result<CycleStats, CycleError> {
    opts.validate()?;
    if population.is_empty() {
        return Err(CycleError::Options {
            message: "the population has no traces".into(),
        });
    }
    let grid = opts.safd.grid();
    let mut hist = vec![0.0; grid.len()];
    let mut total = Sums::ZERO;
    let mut vsp = vec![0.0; VSP_BINS];
    let (mut lo, mut hi, mut samples) = (f64::INFINITY, 0.0f64, 0);
    for c in population {
        c.validate()?;
        vsp_seconds(&c.time_s, &c.speed_mps, &mut vsp);
        let mut s = Sums::over(c, 0, c.len() - 1, &opts.thresholds, &grid, |b, dt| {
            hist[b] += dt
        });
        let cuts = cut(&c.time_s, &c.speed_mps, &opts.thresholds);
        s.stops = cuts.stops.len() as f64;
        s.microtrips = cuts.spans.len() as f64;
        total.add(&s);
        let (a, b) = step_range(c);
        lo = lo.min(a);
        hi = hi.max(b);
        samples += c.len();
    }
    let name = format!("population ({} traces)", population.len());
    finish(
        name,
        samples,
        (lo, hi),
        &total,
        Safd::from_seconds(opts.safd, &hist, total.duration_s),
        VspDistribution::from_seconds(&vsp, total.duration_s),
    )
}

/// Statistics from sums (of a whole trace, or of the micro-trips making up a candidate).
pub(crate) fn finish(
    name: String,
    samples: usize,
    (step_min_s, step_max_s): (f64, f64),
    s: &Sums,
    safd: Safd,
    vsp: VspDistribution,
) -> Result<CycleStats, CycleError> {
    if s.running_s() <= 0.0 || s.distance_m <= 0.0 {
        return Err(CycleError::Degenerate {
            origin: name,
            message: format!(
                "it never moves (top speed {:.2} km/h over {} s): distance and running time are 0, \
                 so the per-distance statistics are undefined",
                s.max_speed_mps * KMH_PER_MPS,
                s.duration_s
            ),
        });
    }
    Ok(CycleStats {
        name,
        samples,
        step_min_s,
        step_max_s,
        duration_s: s.duration_s,
        distance_m: s.distance_m,
        avg_speed_mps: s.value(Param::AvgSpeed),
        avg_running_speed_mps: s.value(Param::AvgRunningSpeed),
        max_speed_mps: s.value(Param::MaxSpeed),
        max_accel_mps2: s.value(Param::MaxAccel),
        max_decel_mps2: s.value(Param::MaxDecel),
        avg_accel_mps2: s.value(Param::AvgAccel),
        avg_decel_mps2: s.value(Param::AvgDecel),
        rms_accel_mps2: s.value(Param::RmsAccel),
        idle_pct: s.value(Param::IdlePct),
        creep_pct: s.value(Param::CreepPct),
        accel_pct: s.value(Param::AccelPct),
        decel_pct: s.value(Param::DecelPct),
        cruise_pct: s.value(Param::CruisePct),
        stops: s.stops.round() as u32,
        stops_per_km: s.value(Param::StopsPerKm),
        microtrips: s.microtrips.round() as u32,
        rpa_mps2: s.value(Param::Rpa),
        rpa_forward_mps2: s.value(Param::RpaForward),
        pke_mps2: s.value(Param::Pke),
        safd,
        kinetic_intensity_per_km: s.value(Param::KineticIntensity),
        vsp,
    })
}

impl CycleStats {
    /// The value of a parameter (SI, as in [`Sums::value`]); `Safd` gives 0.
    pub fn value(&self, p: Param) -> f64 {
        match p {
            Param::AvgSpeed => self.avg_speed_mps,
            Param::AvgRunningSpeed => self.avg_running_speed_mps,
            Param::AvgAccel => self.avg_accel_mps2,
            Param::AvgDecel => self.avg_decel_mps2,
            Param::IdlePct => self.idle_pct,
            Param::AccelPct => self.accel_pct,
            Param::DecelPct => self.decel_pct,
            Param::CruisePct => self.cruise_pct,
            Param::CreepPct => self.creep_pct,
            Param::Rpa => self.rpa_mps2,
            Param::RpaForward => self.rpa_forward_mps2,
            Param::Pke => self.pke_mps2,
            Param::RmsAccel => self.rms_accel_mps2,
            Param::StopsPerKm => self.stops_per_km,
            Param::MaxSpeed => self.max_speed_mps,
            Param::MaxAccel => self.max_accel_mps2,
            Param::MaxDecel => self.max_decel_mps2,
            Param::KineticIntensity => self.kinetic_intensity_per_km,
            Param::Safd | Param::Vsp => 0.0,
        }
    }
}

/// `Σ (cᵢ − pᵢ)² / Σ pᵢ² × 100` of two distributions over the same bins (Lin & Niemeier 2002),
/// 0 when the reference is empty.
fn distribution_difference_pct(c: &[f64], p: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (c, p) in c.iter().zip(p) {
        num += (c - p) * (c - p);
        den += p * p;
    }
    if den > 0.0 {
        num / den * 100.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cyc(t: &[f64], v_kmh: &[f64]) -> Cycle {
        Cycle::new(
            "t",
            t.to_vec(),
            v_kmh.iter().map(|v| v / KMH_PER_MPS).collect(),
        )
        .unwrap()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// A trace computed by hand, 1 s steps, speeds in m/s:
    /// t: 0  1  2  3  4  5  6  7  8  9  10 11 12
    /// v: 0  0  0  2  4  4  4  2  0  0  0  0  0
    /// (the trailing idle lasts 4 s ≥ 2 s, after motion → one stop).
    #[test]
    fn hand_computed_trace() {
        let v_mps = [0., 0., 0., 2., 4., 4., 4., 2., 0., 0., 0., 0., 0.];
        let t: Vec<f64> = (0..13).map(f64::from).collect();
        let v_kmh: Vec<f64> = v_mps.iter().map(|v| v * KMH_PER_MPS).collect();
        let s = stats(&cyc(&t, &v_kmh), &StatsOptions::default()).unwrap();
        // Intervals: [0,0] [0,0] [0,2] [2,4] [4,4] [4,4] [4,2] [2,0] [0,0]×4.
        // Distance: 1 + 3 + 4 + 4 + 3 + 1 = 16 m over 12 s.
        assert!(close(s.distance_m, 16.0, 1e-12), "{}", s.distance_m);
        assert_eq!(s.duration_s, 12.0);
        assert!(close(s.avg_speed_mps, 16.0 / 12.0, 1e-12));
        // Idle: the line is below u = 1 km/h = 1/3.6 m/s for 2 + 4 s of flat 0 and for u/2 s
        // on each ramp between 0 and 2 m/s (slope 2 m/s²): 6 + u s. Running 6 − u s.
        let u = 1.0 / 3.6;
        assert!(
            close(s.idle_pct, (6.0 + u) / 12.0 * 100.0, 1e-9),
            "{}",
            s.idle_pct
        );
        assert!(close(s.avg_running_speed_mps, 16.0 / (6.0 - u), 1e-9));
        // Accelerating: the two +2 m/s² intervals less the idle u/2 s: 2 − u/2 s; decelerating
        // the same; cruising the two at 4 m/s = 14.4 km/h ≥ 5 km/h (2 s); no creep.
        assert!(close(s.accel_pct, (2.0 - u / 2.0) / 12.0 * 100.0, 1e-9));
        assert!(close(s.decel_pct, (2.0 - u / 2.0) / 12.0 * 100.0, 1e-9));
        assert!(close(s.cruise_pct, 200.0 / 12.0, 1e-12));
        assert_eq!(s.creep_pct, 0.0);
        assert!(close(s.avg_accel_mps2, 2.0, 1e-12));
        assert!(close(s.avg_decel_mps2, -2.0, 1e-12));
        assert!(close(s.max_accel_mps2, 2.0, 1e-12));
        assert!(close(s.max_decel_mps2, -2.0, 1e-12));
        // RMS: √(4·4·1 / 12) = √(16/12).
        assert!(close(s.rms_accel_mps2, (16.0f64 / 12.0).sqrt(), 1e-12));
        // RPA (RDE, 1 Hz = these samples): central differences aₖ = (vₖ₊₁ − vₖ₋₁)/2 are 1, 2,
        // 1 at t = 2, 3, 4 (speeds 0, 2, 4), the rest ≤ 0: Σ vₖ·aₖ = 0 + 4 + 4 = 8 m²/s², / 16 m
        // = 0.5 m/s².
        assert!(close(s.rpa_mps2, 0.5, 1e-12), "{}", s.rpa_mps2);
        // Forward differences: Σ vᵢ·aᵢ·Δt over a > 0 = 0·2 + 2·2 = 4 m²/s², / 16 m = 0.25.
        assert!(close(s.rpa_forward_mps2, 0.25, 1e-12));
        // PKE: (2² − 0) + (4² − 2²) = 16 m²/s², / 16 m = 1 m/s².
        assert!(close(s.pke_mps2, 1.0, 1e-12));
        // One stop: the trailing idle, from 7 + (2 − u)/2 s to 12 s (4.1 s ≥ 2 s) after motion;
        // the leading idle comes before any motion. It closes the only micro-trip.
        assert_eq!(s.stops, 1);
        assert_eq!(s.microtrips, 1);
        assert!(close(s.stops_per_km, 1.0 / 0.016, 1e-9));
        assert_eq!(s.max_speed_mps, 4.0);
        // SAFD: the flat idle 6 s sit in speed bin 0 (0–5 km/h), accel bin 0: 50 %.
        let g = StatsOptions::default().safd.grid();
        let idle_bin = g.bin(0.0, 0.0);
        assert!(close(s.safd.time_pct[idle_bin], 50.0, 1e-12));
        assert!(close(s.safd.time_pct.iter().sum::<f64>(), 100.0, 1e-9));
        // Cruise at 14.4 km/h → speed bin 2 (10–15), accel centre 0.
        assert!(close(s.safd.time_pct[g.bin(4.0, 0.0)], 200.0 / 12.0, 1e-12));
        // The ramp 0 → 2 m/s (0 → 7.2 km/h) at +2 m/s² (accel bin +8) spends 5/7.2 s below
        // 5 km/h and 2.2/7.2 s above; the ramp 2 → 4 m/s (7.2 → 14.4 km/h) 2.8/7.2 s in 5–10 and
        // 4.4/7.2 s in 10–15 km/h. So bin (0–5, +8) holds 5/7.2 s, (5–10, +8) 5/7.2 s.
        let pct = |kmh: f64, a: f64| s.safd.time_pct[g.bin(kmh / KMH_PER_MPS, a)];
        assert!(close(pct(2.0, 2.0), 5.0 / 7.2 / 12.0 * 100.0, 1e-9));
        assert!(close(pct(7.0, 2.0), 5.0 / 7.2 / 12.0 * 100.0, 1e-9));
        assert!(close(pct(12.0, 2.0), 4.4 / 7.2 / 12.0 * 100.0, 1e-9));
        assert!(close(pct(2.0, -2.0), 5.0 / 7.2 / 12.0 * 100.0, 1e-9));
    }

    /// The same lines sampled at 0.5 s give the same statistics as at 1 s (idle, modes, SAFD,
    /// stops and the RDE RPA, which samples the line at 1 Hz): only the forward-difference RPA
    /// moves with the step. On the ramp vᵢ = 0, 1, 2, 3 m/s with Δv = 1 each,
    /// Σ vᵢ·aᵢ·Δt = Σ vᵢ·Δv = 6, / 16 m = 0.375 m/s² (0.25 at 1 s; PKE/2 = 0.5 as Δt → 0).
    #[test]
    fn half_second_steps_agree_with_one_second() {
        let line = |t: f64| match t {
            t if t <= 2.0 => 0.0,
            t if t <= 4.0 => 2.0 * (t - 2.0),
            t if t <= 6.0 => 4.0,
            t if t <= 8.0 => 4.0 - 2.0 * (t - 6.0),
            _ => 0.0,
        };
        let at = |step: f64, n: usize| {
            let t: Vec<f64> = (0..n).map(|i| i as f64 * step).collect();
            let v = t.iter().map(|&t| line(t)).collect();
            stats(&Cycle::new("h", t, v).unwrap(), &StatsOptions::default()).unwrap()
        };
        let (s1, s2) = (at(1.0, 13), at(0.5, 25));
        for p in Param::ALL {
            if p == Param::RpaForward || p == Param::Safd {
                continue;
            }
            assert!(
                close(s1.value(p), s2.value(p), 1e-12),
                "{p:?}: {} vs {}",
                s1.value(p),
                s2.value(p)
            );
        }
        assert_eq!((s1.stops, s1.microtrips), (s2.stops, s2.microtrips));
        assert!(s2.safd.difference_pct(&s1.safd).unwrap() < 1e-20);
        assert!(
            close(s2.rpa_forward_mps2, 0.375, 1e-12),
            "{}",
            s2.rpa_forward_mps2
        );
        assert!(close(s1.rpa_forward_mps2, 0.25, 1e-12));
    }

    /// Acceleration bins by hand at the default 0.25 m/s² step: bin k holds
    /// `[(k−½)·0.25, (k+½)·0.25)`, so +0.125 opens bin +1, −0.125 opens bin 0 and −0.375 opens
    /// bin −1; beyond ±2.875 the outer bins (centres ±3) hold everything. Each 1 s interval's
    /// mean speed is 2–2.4 m/s (7.2–8.6 km/h, speed bin 1); the speeds are exact binary fractions
    /// so the accelerations land exactly on the edges.
    #[test]
    fn safd_acceleration_bins_at_their_edges() {
        // Accelerations: +0.2, −0.2, +0.125, −0.125, +0.375, −0.375, +0.0625, −0.0625.
        let v = [2.0, 2.2, 2.0, 2.125, 2.0, 2.375, 2.0, 2.0625, 2.0];
        let t: Vec<f64> = (0..v.len()).map(|i| i as f64).collect();
        let c = Cycle::new("edges", t, v.to_vec()).unwrap();
        let s = stats(&c, &StatsOptions::default()).unwrap();
        let g = StatsOptions::default().safd.grid();
        let col = |k: i64| g.n_accel + (k + 12) as usize; // speed bin 1, acceleration bin k
        let pct = |k: i64| s.safd.time_pct[col(k)];
        let each = 100.0 / 8.0;
        assert!(close(pct(1), 2.0 * each, 1e-9), "+1: {}", pct(1)); // +0.2, +0.125
        assert!(close(pct(-1), 2.0 * each, 1e-9), "−1: {}", pct(-1)); // −0.2, −0.375
        assert!(close(pct(2), each, 1e-9), "+2: {}", pct(2)); // +0.375
        assert!(close(pct(0), 3.0 * each, 1e-9), "0: {}", pct(0)); // −0.125, ±0.0625
                                                                   // Outer bins: intervals +3.2, −3.2, −3.5, +3.5, +2.875, −2.875, −2.875 m/s². Above
                                                                   // +2.875 (closed) is bin +12; below −2.875 (open) is bin −12; −2.875 itself opens −11.
        let v = [20.0, 23.2, 20.0, 16.5, 20.0, 22.875, 20.0, 17.125];
        let t: Vec<f64> = (0..v.len()).map(|i| i as f64).collect();
        let mut o = StatsOptions::default();
        // One speed bin for all (0–200 km/h), so the acceleration bin is the column.
        o.safd.speed_step_kmh = 200.0;
        o.safd.speed_max_kmh = 200.0;
        let s = stats(&Cycle::new("outer", t, v.to_vec()).unwrap(), &o).unwrap();
        let pct = |k: i64| s.safd.time_pct[(k + 12) as usize];
        let each = 100.0 / 7.0;
        assert!(close(pct(12), 3.0 * each, 1e-9), "+12: {}", pct(12));
        assert!(close(pct(-12), 2.0 * each, 1e-9), "−12: {}", pct(-12));
        assert!(close(pct(-11), 2.0 * each, 1e-9), "−11: {}", pct(-11));
    }

    /// Speed bins are `[k·5, (k+1)·5)` km/h: steady driving logged at exactly 5, 10, … 135 km/h
    /// is in the bin that starts there, whatever the rounding of km/h → m/s; 140 km/h and
    /// faster is in the last bin (135–140, open above).
    #[test]
    fn safd_speed_bins_at_their_edges() {
        let g = StatsOptions::default().safd.grid();
        for k in 1..28 {
            let kmh = 5.0 * f64::from(k);
            let c = cyc(&[0.0, 10.0], &[kmh, kmh]);
            let s = stats(&c, &StatsOptions::default()).unwrap();
            let at = s.safd.time_pct.iter().position(|&x| x > 0.0).unwrap();
            assert_eq!(at, k as usize * g.n_accel + 12, "{kmh} km/h");
        }
        let c = cyc(&[0.0, 10.0], &[150.0, 150.0]);
        let s = stats(&c, &StatsOptions::default()).unwrap();
        assert_eq!(s.safd.time_pct[27 * g.n_accel + 12], 100.0);
    }

    #[test]
    fn creeping_and_cruising_split_at_the_creep_speed() {
        // 3 km/h steady for 10 s (creep), then 20 km/h steady (cruise), joined by a ramp.
        let t = [0., 10., 11., 21.];
        let v = [3., 3., 20., 20.];
        let s = stats(&cyc(&t, &v), &StatsOptions::default()).unwrap();
        // Ramp: 17 km/h in 1 s = 4.72 m/s² → accelerating, 1 s of 21.
        assert!(close(s.creep_pct, 1000.0 / 21.0, 1e-12));
        assert!(close(s.cruise_pct, 1000.0 / 21.0, 1e-12));
        assert!(close(s.accel_pct, 100.0 / 21.0, 1e-12));
        assert_eq!(s.idle_pct, 0.0);
        assert_eq!(s.stops, 0);
    }

    #[test]
    fn all_idle_trace_is_a_clear_error() {
        let t: Vec<f64> = (0..100).map(f64::from).collect();
        let v = vec![0.3; 100];
        let e = stats(&cyc(&t, &v), &StatsOptions::default()).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("never moves"), "{m}");
    }

    #[test]
    fn safd_difference_of_itself_is_zero_and_of_disjoint_is_200() {
        let b = SafdBins::default();
        let n = b.grid().len();
        let mut a = vec![0.0; n];
        let mut c = vec![0.0; n];
        a[0] = 10.0;
        c[1] = 10.0;
        let sa = Safd::from_seconds(b, &a, 10.0);
        let sc = Safd::from_seconds(b, &c, 10.0);
        assert_eq!(sa.difference_pct(&sa), Some(0.0));
        // (100² + 100²) / 100² × 100 = 200 %.
        assert_eq!(sc.difference_pct(&sa), Some(200.0));
    }

    /// The study's Table 13 against the bundled Appendix B trace (cycles/kathmandu.csv).
    #[test]
    fn kathmandu_matches_table_13_where_the_appendix_allows() {
        let c = Cycle::load("kathmandu").unwrap();
        let s = stats(&c, &StatsOptions::default()).unwrap();
        // "Vehicle Run Time 23 minutes 26 seconds" = 1406 s: equal.
        assert_eq!(s.duration_s, 1406.0);
        // "Distance Covered 6.09 km": the appendix trace integrates to 6.064 km (trapezoid),
        // 0.4 % short; the table was likely made from the raw log (cycles/PROVENANCE.md).
        assert!((s.distance_m - 6064.07).abs() < 0.01, "{}", s.distance_m);
        // "Average Speed 15.5 km/h": 6064.07 m / 1406 s = 15.53 km/h, equal to 3 digits.
        assert!((s.avg_speed_mps * KMH_PER_MPS - 15.527).abs() < 0.001);
        // "Maximum Speed 53.6 km/h": the largest sample in the appendix is 53.315 km/h.
        assert!((s.max_speed_mps * KMH_PER_MPS - 53.315).abs() < 1e-9);
        // "Maximum Acceleration 1.766 m/s²": forward difference over 0.5 s at t = 1367 s,
        // 8.53 → 11.71 km/h (3.18 km/h = 0.883 m/s in 0.5 s): equal.
        assert!(
            (s.max_accel_mps2 - 1.766).abs() < 0.0005,
            "{}",
            s.max_accel_mps2
        );
        // Not in Table 13, from the same file: the largest deceleration −4.07 m/s² at t = 619 s
        // (26.896 → 19.563 km/h in 0.5 s, a GPS jump: (19.563 − 26.896) / 3.6 / 0.5 = −4.07389,
        // as numpy's diff(v)/diff(t) also gives).
        assert!((s.max_decel_mps2 + 4.0739).abs() < 1e-4);
        // 15 stops and 6 micro-trips (tests/reference.py, written from docs/cycle.md: 15 idle
        // stretches of the speed line lasting ≥ 2 s after motion; the crawls between most of
        // them never pass 5 km/h, so they cut the trace only 5 times). A count of idle samples
        // instead (first idle sample to the next moving one) gives 16, 2.0 s at 1063 s where
        // the line is below 1 km/h for 1.56 s.
        assert_eq!((s.stops, s.microtrips), (15, 6));
        // Idle 21.229 %, RPA 0.15690 (RDE) and 0.18667 m/s² (forward), tests/reference.py.
        assert!((s.idle_pct - 21.2291).abs() < 1e-4, "{}", s.idle_pct);
        assert!((s.rpa_mps2 - 0.15690).abs() < 1e-5, "{}", s.rpa_mps2);
        assert!((s.rpa_forward_mps2 - 0.18667).abs() < 1e-5);
    }

    /// A constant-acceleration ramp, 1 s steps: v = 0, 1, 2, 3, 4 m/s (a = 1 m/s²).
    #[test]
    fn energy_terms_of_a_ramp_by_hand() {
        let t: Vec<f64> = (0..5).map(f64::from).collect();
        let v_kmh: Vec<f64> = (0..5).map(|k| f64::from(k) * KMH_PER_MPS).collect();
        let s = stats(&cyc(&t, &v_kmh), &StatsOptions::default()).unwrap();
        // Distance 8 m; PKE Σ(Δv²)⁺ = 16 m²/s², / 8 m = 2 m/s².
        assert!(close(s.pke_mps2, 2.0, 1e-12), "{}", s.pke_mps2);
        // v = t: ∫₀⁴ t³ dt = 64 m³/s². KI = characteristic acceleration (16/2)/8 = 1 m/s² over
        // aerodynamic speed² 64/8 = 8 m²/s²: 1/8 1/m = 125 1/km.
        assert!(
            close(s.kinetic_intensity_per_km, 125.0, 1e-9),
            "{}",
            s.kinetic_intensity_per_km
        );
        // VSP = v̄·(1.1·1 + 0.132) + 0.000302·v̄³: 0.616, 1.849, 3.085, 4.325 kW/t, so bins
        // [0, 1), [1, 2), [3, 4), [4, 5) hold 25 % each.
        let pct = |lo: f64| {
            let k = s.vsp.lo_kw_per_t.iter().position(|&x| x == lo).unwrap();
            s.vsp.time_pct[k]
        };
        for lo in [0.0, 1.0, 3.0, 4.0] {
            assert!(close(pct(lo), 25.0, 1e-12), "bin {lo}: {}", pct(lo));
        }
        assert!(close(pct(2.0), 0.0, 0.0));
        assert_eq!(s.vsp.time_pct.len(), VSP_BINS);
        assert!(close(s.vsp.time_pct.iter().sum::<f64>(), 100.0, 1e-9));
    }

    /// A trapezoid: 0 → 10 m/s in 10 s, 20 s at 10 m/s, 10 → 0 m/s in 10 s (1 s steps).
    #[test]
    fn energy_terms_of_a_trapezoid_by_hand() {
        let mut v = Vec::new();
        v.extend((0..=10).map(f64::from));
        v.extend(std::iter::repeat_n(10.0, 20));
        v.extend((0..=9).rev().map(f64::from));
        let t: Vec<f64> = (0..v.len()).map(|k| k as f64).collect();
        assert_eq!(t.len(), 41);
        let v_kmh: Vec<f64> = v.iter().map(|x| x * KMH_PER_MPS).collect();
        let s = stats(&cyc(&t, &v_kmh), &StatsOptions::default()).unwrap();
        // Distance 50 + 200 + 50 = 300 m; PKE 100 m²/s² / 300 m.
        assert!(close(s.distance_m, 300.0, 1e-9));
        assert!(close(s.pke_mps2, 100.0 / 300.0, 1e-12));
        // ∫v³dt: each ramp ∫₀¹⁰ t³ dt = 2500, the cruise 20 · 1000: 25000 m³/s².
        // KI = (100/2/300) / (25000/300) = 50/25000 1/m = 2 1/km.
        assert!(
            close(s.kinetic_intensity_per_km, 2.0, 1e-9),
            "{}",
            s.kinetic_intensity_per_km
        );
        let pct = |lo: f64| {
            let k = s.vsp.lo_kw_per_t.iter().position(|&x| x == lo).unwrap();
            s.vsp.time_pct[k]
        };
        // Cruise: 10·0.132 + 0.000302·1000 = 1.622 kW/t, bin [1, 2): 20 s, plus the ramp
        // interval at v̄ = 1.5 m/s, a = +1 (1.849 kW/t): 21 of 40 s, 52.5 %.
        assert!(close(pct(1.0), 52.5, 1e-12), "{}", pct(1.0));
        // Braking at −1 m/s² from v̄ = 9.5 m/s: 9.5·(−1.1 + 0.132) + 0.000302·9.5³ = −8.937
        // kW/t, and from 8.5 m/s: −8.043 kW/t, both in bin [−9, −8): 2 s of 40 = 5 %.
        assert!(close(pct(-9.0), 5.0, 1e-12), "{}", pct(-9.0));
        // Accelerating at v̄ = 9.5 m/s: 9.5·1.232 + 0.259 = 11.963 kW/t, bin [11, 12).
        assert!(close(pct(11.0), 2.5, 1e-12), "{}", pct(11.0));
        assert!(close(s.vsp.time_pct.iter().sum::<f64>(), 100.0, 1e-9));
        // A distribution against itself differs by 0; against the ramp's by Σ(c − p)²/Σp².
        assert_eq!(s.vsp.difference_pct(&s.vsp), Some(0.0));
    }

    #[test]
    fn vsp_bins_catch_the_ends() {
        assert_eq!(vsp_bin(-100.0), 0);
        assert_eq!(vsp_bin(-20.0), 0);
        assert_eq!(vsp_bin(-19.5), 0);
        assert_eq!(vsp_bin(-19.0), 1);
        assert_eq!(vsp_bin(0.0), 20);
        assert_eq!(vsp_bin(39.99), VSP_BINS - 1);
        assert_eq!(vsp_bin(1e9), VSP_BINS - 1);
        assert_eq!(vsp_bin(f64::NAN), 0);
    }

    #[test]
    fn stats_each_names_the_cycle_that_fails() {
        let moving = Cycle::load("hwfet").unwrap();
        let still = Cycle::new("parked", vec![0.0, 1.0, 2.0], vec![0.0; 3]).unwrap();
        let o = StatsOptions::default();
        assert_eq!(
            stats_each(std::slice::from_ref(&moving), &o).unwrap()[0],
            stats(&moving, &o).unwrap()
        );
        let e = stats_each(&[moving, still], &o).unwrap_err();
        assert_eq!(e.to_string(), "statistics of parked");
        let cause = std::error::Error::source(&e).unwrap().to_string();
        assert!(cause.starts_with("parked:"), "{cause}");
    }

    #[test]
    fn a_statistic_is_shown_in_km_h_or_as_a_difference() {
        assert_eq!(
            Param::AvgSpeed.display(10.0),
            ("avg_speed_kmh".into(), 36.0)
        );
        assert_eq!(Param::MaxAccel.display(1.5), ("max_accel_mps2".into(), 1.5));
        assert_eq!(Param::Safd.display(4.0), ("safd_diff_pct".into(), 4.0));
        assert_eq!(Param::IdlePct.display(12.0), ("idle_pct".into(), 12.0));
    }

    /// The message an options check gives, or "ok".
    fn verdict(r: Result<(), CycleError>) -> String {
        match r {
            Ok(()) => "ok".into(),
            Err(CycleError::Options { message }) => message,
            Err(e) => panic!("not an options error: {e}"),
        }
    }

    #[test]
    fn thresholds_take_zero_limits_and_refuse_negative_or_unordered_ones() {
        let d = Thresholds::default();
        let with = |f: fn(&mut Thresholds)| {
            let mut t = d;
            f(&mut t);
            verdict(t.validate())
        };
        assert_eq!(verdict(d.validate()), "ok");
        // Zero acceleration threshold and zero stop time are limits like any other.
        assert_eq!(with(|t| t.accel_threshold_mps2 = 0.0), "ok");
        assert_eq!(with(|t| t.min_stop_s = 0.0), "ok");
        // A creep speed equal to the idle speed: no creeping band, allowed.
        assert_eq!(with(|t| t.creep_speed_kmh = 1.0), "ok");
        assert_eq!(
            with(|t| t.creep_speed_kmh = 0.5),
            "the creep speed (0.5 km/h) must not be below the idle speed (1 km/h)"
        );
        assert_eq!(
            with(|t| t.idle_speed_kmh = 0.0),
            "the idle speed must be > 0 km/h"
        );
        assert_eq!(
            with(|t| t.min_stop_s = -1.0),
            "the minimum stop time is -1; expected a finite value ≥ 0"
        );
        assert_eq!(
            with(|t| t.accel_threshold_mps2 = f64::NAN),
            "the acceleration threshold is NaN; expected a finite value ≥ 0"
        );
        assert_eq!(
            with(|t| t.creep_speed_kmh = f64::INFINITY),
            "the creep speed is inf; expected a finite value ≥ 0"
        );
        assert_eq!(
            with(|t| t.idle_speed_kmh = -0.5),
            "the idle speed is -0.5; expected a finite value ≥ 0"
        );
    }

    #[test]
    fn the_limits_in_m_s_are_the_km_h_ones_over_3_6() {
        let t = Thresholds::default();
        // 1 km/h = 1/3.6 m/s; 5 km/h = 1.3888… m/s (not 5 mod 3.6 = 1.4).
        assert_eq!(t.idle_mps(), 1.0 / 3.6);
        assert_eq!(t.creep_mps(), 5.0 / 3.6);
    }

    #[test]
    fn safd_bins_need_positive_steps_and_ranges_and_at_most_a_million() {
        let d = SafdBins::default();
        let with = |f: fn(&mut SafdBins)| {
            let mut b = d;
            f(&mut b);
            verdict(b.validate()).starts_with("SAFD bins need positive finite")
        };
        assert_eq!(verdict(d.validate()), "ok");
        // Acceleration bins reaching 0 only: one bin, allowed.
        assert_eq!(
            verdict(
                SafdBins {
                    accel_max_mps2: 0.0,
                    ..d
                }
                .validate()
            ),
            "ok"
        );
        for (bad, what) in [
            (with(|b| b.speed_step_kmh = 0.0), "speed step 0"),
            (with(|b| b.speed_step_kmh = f64::NAN), "speed step NaN"),
            (with(|b| b.speed_max_kmh = -5.0), "speed range −5"),
            (with(|b| b.speed_max_kmh = f64::INFINITY), "speed range ∞"),
            (with(|b| b.accel_step_mps2 = 0.0), "acceleration step 0"),
            (
                with(|b| b.accel_max_mps2 = -0.25),
                "acceleration range −0.25",
            ),
            (
                with(|b| b.accel_max_mps2 = f64::NAN),
                "acceleration range NaN",
            ),
        ] {
            assert!(bad, "{what} was taken");
        }
        // 1000 speed bins × 1001 acceleration bins (K = 500): 1 001 000 > 10⁶.
        let many = SafdBins {
            speed_step_kmh: 0.1,
            speed_max_kmh: 100.0,
            accel_step_mps2: 0.01,
            accel_max_mps2: 5.0,
        };
        assert_eq!(
            verdict(many.validate()),
            "SAFD bins 1000 × 1001 are more than a million; use wider steps"
        );
        // Exactly a million, 8000 speed bins × 125 (K = 62), is allowed.
        let million = SafdBins {
            speed_step_kmh: 0.1,
            speed_max_kmh: 800.0,
            accel_step_mps2: 0.01,
            accel_max_mps2: 0.62,
        };
        assert_eq!(million.grid().len(), 1_000_000);
        assert_eq!(verdict(million.validate()), "ok");
        // 1000 × 999 (K = 499): 999 000, allowed.
        assert_eq!(
            verdict(
                SafdBins {
                    accel_max_mps2: 4.99,
                    ..many
                }
                .validate()
            ),
            "ok"
        );
    }

    #[test]
    fn a_vsp_interval_takes_its_acceleration_over_its_own_step() {
        // 0 → 1 m/s in 0.5 s: a = 2 m/s² at the mean 0.5 m/s, VSP = 0.5·(1.1·2 + 0.132)
        // + 0.000302·0.125 = 1.166 kW/t: the bin [1, 2), index 21, for 0.5 s.
        let mut seconds = [0.0; VSP_BINS];
        vsp_seconds(&[0.0, 0.5], &[0.0, 1.0], &mut seconds);
        assert_eq!(seconds[21], 0.5);
        assert_eq!(seconds.iter().sum::<f64>(), 0.5);
        // A repeated time adds nothing.
        vsp_seconds(&[1.0, 1.0], &[0.0, 30.0], &mut seconds);
        assert_eq!(seconds.iter().sum::<f64>(), 0.5);
    }

    #[test]
    fn a_safd_names_its_bins_and_shares_time_of_a_zero_duration_as_zero() {
        let bins = SafdBins::default();
        let g = bins.grid();
        // Each bin 1 s of a 2 s duration: 50 % (from_seconds only scales).
        let s = Safd::from_seconds(bins, &vec![1.0; g.len()], 2.0);
        // 140 km/h in 5 km/h rows from 0; ±3 m/s² in 0.25 m/s² columns centred on multiples.
        assert_eq!((s.speed_bins, s.accel_bins), (28, 25));
        assert_eq!(s.speed_lo_kmh[1], 5.0);
        assert_eq!(s.speed_lo_kmh[27], 135.0);
        assert_eq!(s.accel_centre_mps2[0], -3.0);
        assert_eq!(s.accel_centre_mps2[1], -2.75);
        assert_eq!(s.accel_centre_mps2[12], 0.0);
        assert_eq!(s.accel_centre_mps2[24], 3.0);
        assert!(s.time_pct.iter().all(|&p| p == 50.0));
        let none = Safd::from_seconds(bins, &vec![0.0; g.len()], 0.0);
        assert!(none.time_pct.iter().all(|&p| p == 0.0));
    }

    #[test]
    fn safds_on_other_bins_have_no_difference_even_with_as_many_bins() {
        let a = SafdBins::default();
        // 139 km/h in 5 km/h steps is 28 rows too, but rows of other speeds.
        let b = SafdBins {
            speed_max_kmh: 139.0,
            ..a
        };
        let n = a.grid().len();
        assert_eq!(n, b.grid().len());
        let sa = Safd::from_seconds(a, &vec![1.0; n], n as f64);
        let sb = Safd::from_seconds(b, &vec![1.0; n], n as f64);
        assert_eq!(sa.difference_pct(&sb), None);
        assert_eq!(sa.difference_pct(&sa), Some(0.0));
    }

    #[test]
    fn sums_add_field_by_field_and_keep_the_extremes() {
        // Every field of `a` a distinct power of two, of `b` three times it: every sum exact
        // and each field's sum its own (4·2ⁱ); the extremes take the larger (smaller) one.
        let fill = |scale: f64| {
            let mut m = serde_json::to_value(Sums::default()).unwrap();
            for (i, (_, v)) in m.as_object_mut().unwrap().iter_mut().enumerate() {
                *v = (scale * f64::powi(2.0, i as i32)).into();
            }
            serde_json::from_value::<Sums>(m).unwrap()
        };
        let (a, b) = (fill(1.0), fill(3.0));
        let mut sum = a;
        sum.add(&b);
        let [a, b, sum] = [a, b, sum].map(|s| serde_json::to_value(s).unwrap());
        let fields = sum.as_object().unwrap();
        assert_eq!(fields.len(), 19);
        for (name, got) in fields {
            let (x, y) = (a[name].as_f64().unwrap(), b[name].as_f64().unwrap());
            let want = match name.as_str() {
                "max_speed_mps" | "max_accel_mps2" => x.max(y),
                "min_accel_mps2" => x.min(y),
                _ => x + y,
            };
            assert_eq!(got.as_f64().unwrap(), want, "{name}");
        }
    }

    #[test]
    fn options_check_both_their_parts() {
        let mut o = StatsOptions::default();
        assert!(o.validate().is_ok());
        o.thresholds.idle_speed_kmh = 0.0;
        assert!(o.validate().is_err());
        let mut o = StatsOptions::default();
        o.safd.speed_step_kmh = 0.0;
        assert!(o.validate().is_err());
    }

    #[test]
    fn vsp_difference_is_the_safd_formula_on_the_same_bins_only() {
        // c = (50, 50) against p = (100, 0): Σ(c − p)² / Σp² = (2500 + 2500) / 10⁴ = 50 %.
        let c = VspDistribution::from_seconds(&[1.0, 1.0], 2.0);
        let p = VspDistribution::from_seconds(&[2.0, 0.0], 2.0);
        assert_eq!(c.lo_kw_per_t, [-20.0, -19.0]);
        assert_eq!(c.difference_pct(&p), Some(50.0));
        assert_eq!(c.difference_pct(&c), Some(0.0));
        // Other edges, as many bins: no difference; other counts: none either.
        let shifted = VspDistribution {
            lo_kw_per_t: vec![-10.0, -9.0],
            ..p.clone()
        };
        assert_eq!(c.difference_pct(&shifted), None);
        let three = VspDistribution::from_seconds(&[1.0, 1.0, 0.0], 2.0);
        assert_eq!(c.difference_pct(&three), None);
        // A zero duration: no shares rather than NaN.
        let none = VspDistribution::from_seconds(&[0.0, 0.0], 0.0);
        assert_eq!(none.time_pct, [0.0, 0.0]);
    }

    #[test]
    fn a_slow_interval_splits_into_idle_creep_and_cruise_at_its_crossings() {
        let th = Thresholds::default();
        let grid = SafdBins::default().grid();
        // 0 → 2 m/s in 25 s (0.08 m/s², under the 0.1 threshold: no mode by acceleration).
        // Below 1 km/h = 0.2778 m/s for 0.2778/2 of the time: 3.4722 s idle; below 5 km/h =
        // 1.3889 m/s for 0.6944 of it: 25·(0.6944 − 0.1389) = 13.8889 s creeping; the
        // remaining 7.6389 s cruising.
        let s = Sums::over_slices(&[0.0, 25.0], &[0.0, 2.0], 0, 1, &th, &grid, |_, _| {});
        assert!((s.idle_s - 25.0 / 7.2).abs() < 1e-12, "{}", s.idle_s);
        assert!(
            (s.creep_s - 25.0 * 4.0 / 7.2).abs() < 1e-12,
            "{}",
            s.creep_s
        );
        assert!(
            (s.cruise_s - (25.0 - 25.0 * 5.0 / 7.2)).abs() < 1e-12,
            "{}",
            s.cruise_s
        );
        assert_eq!((s.accel_s, s.decel_s), (0.0, 0.0));
    }

    #[test]
    fn an_acceleration_exactly_at_the_threshold_is_cruising() {
        // ±0.5 m/s² against a 0.5 m/s² threshold ("a > this is accelerating, a < −this
        // decelerating"), at 2–2.5 m/s, above the creep speed: both intervals cruise.
        let th = Thresholds {
            accel_threshold_mps2: 0.5,
            ..Thresholds::default()
        };
        let grid = SafdBins::default().grid();
        let t = [0.0, 1.0, 2.0];
        let s = Sums::over_slices(&t, &[2.0, 2.5, 2.0], 0, 2, &th, &grid, |_, _| {});
        assert_eq!((s.cruise_s, s.accel_s, s.decel_s), (2.0, 0.0, 0.0));
        // Just past it: one second of each.
        let s = Sums::over_slices(&t, &[2.0, 2.5625, 2.0], 0, 2, &th, &grid, |_, _| {});
        assert_eq!((s.cruise_s, s.accel_s, s.decel_s), (0.0, 1.0, 1.0));
    }

    #[test]
    fn a_steady_line_is_below_a_speed_only_when_slower() {
        assert_eq!(share_below(2.0, 2.0, 2.0), 0.0);
        assert_eq!(share_below(1.0, 1.0, 2.0), 1.0);
        // 0 → 4 m/s crosses 1 m/s a quarter of the way.
        assert_eq!(share_below(4.0, 0.0, 1.0), 0.25);
    }

    #[test]
    fn rde_rpa_sums_the_inner_1_hz_samples_of_the_slice() {
        // 0, 1, 2 m/s at 1 s: one inner sample, v = 1 m/s, a = (2 − 0)/2 = 1 m/s²: 1 m²/s².
        assert_eq!(rde_rpa_m2ps2(&[0.0, 1.0, 2.0], &[0.0, 1.0, 2.0], 0, 2), 1.0);
        // An acceleration of exactly 0.1 m/s² is not above the RDE's 0.1: nothing.
        assert_eq!(rde_rpa_m2ps2(&[0.0, 1.0, 2.0], &[0.0, 0.1, 0.2], 0, 2), 0.0);
        // Two samples have no inner one.
        assert_eq!(rde_rpa_m2ps2(&[0.0, 1.0], &[0.0, 1.0], 0, 1), 0.0);
        // Samples 2..=5 of 0, 0, 0, 1, 2, 3 m/s: inner samples at 3 s (v 1, a 1) and 4 s (v 2,
        // a 1): 3 m²/s²; the last sample, 3 m/s at 5 s, has no central difference.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let v = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0];
        assert_eq!(rde_rpa_m2ps2(&t, &v, 2, 5), 3.0);
    }

    #[test]
    fn rde_rpa_reads_the_speed_line_at_whole_seconds_between_samples() {
        // 0, 0, 4, 4 m/s at 0, 0.5, 2.5, 3 s: at 1 s the line is at 4·0.5/2 = 1 m/s, at 2 s
        // 4·1.5/2 = 3 m/s. Inner 1 Hz samples: 1 m/s with a = (3 − 0)/2 = 1.5 m/s², 3 m/s with
        // a = (4 − 1)/2 = 1.5 m/s²: 1.5 + 4.5 = 6 m²/s².
        let t = [0.0, 0.5, 2.5, 3.0];
        let v = [0.0, 0.0, 4.0, 4.0];
        assert_eq!(rde_rpa_m2ps2(&t, &v, 0, 3), 6.0);
    }

    #[test]
    fn a_sample_exactly_at_the_idle_speed_is_where_the_stop_begins() {
        // 1 km/h is the idle speed: 3.6, 1, 0, 0, 3.6 km/h at 1 s. The second sample is at it,
        // not below, so the idle line starts there (1 s) and ends where 0 → 1 m/s crosses
        // 1/3.6 m/s (3.278 s): 2.278 s ≥ 2 s, one stop, its first idle sample the third.
        let th = Thresholds::default();
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, th.idle_mps(), 0.0, 0.0, 1.0];
        assert_eq!(stop_starts(&t, &v, &th), [2]);
        // A sample at it between two idle runs ends the first: two stops, 2.278 s each (from
        // 0.722 s to 3 s, from 3 s to 5.278 s), not one.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let v = [1.0, 0.0, 0.0, th.idle_mps(), 0.0, 0.0, 1.0];
        assert_eq!(stop_starts(&t, &v, &th), [1, 4]);
    }

    #[test]
    fn a_stop_s_idle_time_runs_from_crossing_to_crossing() {
        // 2u, 0, 0, 2u (u the 1 km/h idle speed) at 0, 2, 2.4, 3.4 s: the line falls through u
        // halfway to the second sample (1 s) and rises through it halfway to the last (2.9 s):
        // 1.9 s of idle, short of a 2 s stop; with the third sample at 2.6 s, 2.1 s: a stop.
        let th = Thresholds::default();
        let u = th.idle_mps();
        let v = [2.0 * u, 0.0, 0.0, 2.0 * u];
        assert!(stop_starts(&[0.0, 2.0, 2.4, 3.4], &v, &th).is_empty());
        assert_eq!(stop_starts(&[0.0, 2.0, 2.6, 3.6], &v, &th), [1]);
    }

    #[test]
    fn two_samples_can_end_in_a_stop() {
        // 18 km/h, then 0 ten seconds later: the line is below 1 km/h (0.2778 m/s) for the
        // last 10 × 0.2778/5 = 0.56 s, short of 2 s: no stop. A hundred seconds later: 5.6 s
        // below it at the end, a stop, and the one micro-trip ends in it.
        let th = Thresholds::default();
        let c = cut(&[0.0, 10.0], &[5.0, 0.0], &th);
        assert!(c.stops.is_empty());
        assert!(!c.spans[0].ends_in_stop);
        let c = cut(&[0.0, 100.0], &[5.0, 0.0], &th);
        assert_eq!(c.stops, [1]);
        assert_eq!(c.spans.len(), 1);
        assert!(c.spans[0].ends_in_stop);
    }

    #[test]
    fn the_step_range_is_the_shortest_and_longest_interval() {
        let c = Cycle::new("uneven", vec![0.0, 0.5, 2.0, 3.0], vec![0.0, 1.0, 2.0, 0.0]).unwrap();
        assert_eq!(step_range(&c), (0.5, 1.5));
        let s = stats(&c, &StatsOptions::default()).unwrap();
        assert_eq!((s.step_min_s, s.step_max_s), (0.5, 1.5));
    }
}
