//! The assessment of a candidate cycle against a population (the study's section 3.11.5): for
//! each target parameter, the absolute percentage deviation of the candidate from the population,
//! times the parameter's weight, summed into one score. Lower is better; 0 is a perfect match.

use serde::{Deserialize, Serialize};

use crate::stats::{CycleStats, Param};
use crate::CycleError;

/// The weight of each target parameter. A weight of 0 drops the parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    w: [f64; Param::ALL.len()],
}

impl Default for Weights {
    /// The study's four targets (average speed, average running speed, average acceleration and
    /// deceleration) plus the idle, acceleration, deceleration and cruise shares, RPA, PKE and the
    /// SAFD difference, all at weight 1. Creep share, RMS acceleration, stops per km and the
    /// maxima are reported but weigh 0.
    fn default() -> Self {
        let mut w = [0.0; Param::ALL.len()];
        for p in [
            Param::AvgSpeed,
            Param::AvgRunningSpeed,
            Param::AvgAccel,
            Param::AvgDecel,
            Param::IdlePct,
            Param::AccelPct,
            Param::DecelPct,
            Param::CruisePct,
            Param::Rpa,
            Param::Pke,
            Param::Safd,
        ] {
            w[p as usize] = 1.0;
        }
        Weights { w }
    }
}

impl Weights {
    /// All weights 0.
    pub fn none() -> Self {
        Weights {
            w: [0.0; Param::ALL.len()],
        }
    }

    /// The weight of `p`.
    pub fn get(&self, p: Param) -> f64 {
        self.w[p as usize]
    }

    /// Sets the weight of `p`; it must be finite and ≥ 0.
    pub fn set(&mut self, p: Param, weight: f64) -> Result<(), CycleError> {
        if !weight.is_finite() || weight < 0.0 {
            return Err(CycleError::Options {
                message: format!(
                    "the weight of {} is {weight}; expected a finite value ≥ 0",
                    p.name()
                ),
            });
        }
        self.w[p as usize] = weight;
        Ok(())
    }

    /// The default weights with each `name=weight` of `settings` set, in order
    /// ([`Weights::set_from_str`]).
    pub fn with_settings(settings: &[impl AsRef<str>]) -> Result<Weights, CycleError> {
        let mut w = Weights::default();
        for s in settings {
            w.set_from_str(s.as_ref())?;
        }
        Ok(w)
    }

    /// Parses `name=weight` (e.g. `avg_speed=2`) and sets it.
    pub fn set_from_str(&mut self, s: &str) -> Result<(), CycleError> {
        let names = || {
            Param::ALL
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (name, value) = s.split_once('=').ok_or_else(|| CycleError::Options {
            message: format!("weight `{s}` is not NAME=VALUE; names are {}", names()),
        })?;
        let p = Param::from_name(name.trim()).ok_or_else(|| CycleError::Options {
            message: format!("unknown parameter `{name}`; names are {}", names()),
        })?;
        let w: f64 = value.trim().parse().map_err(|_| CycleError::Options {
            message: format!("weight `{value}` of {name} is not a number"),
        })?;
        self.set(p, w)
    }

    /// Parameters with a weight above 0.
    pub fn active(&self) -> impl Iterator<Item = Param> + '_ {
        Param::ALL.into_iter().filter(|&p| self.get(p) > 0.0)
    }

    /// True when every weight is 0.
    pub fn is_empty(&self) -> bool {
        self.active().next().is_none()
    }
}

/// Weights as `NAME=W` settings, the form a command line gives ([`Weights::with_settings`]).
/// With the `clap` feature, `build`'s and `compare`'s `--weight`.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct WeightSettings {
    /// Weight of a target parameter, NAME=W (repeatable; 0 drops it). Names: avg_speed,
    /// avg_running_speed, avg_accel, avg_decel, idle_pct, accel_pct, decel_pct, cruise_pct,
    /// creep_pct, rpa (EU RDE), rpa_forward, pke, rms_accel, stops_per_km, max_speed, max_accel,
    /// max_decel, safd, kinetic_intensity, vsp.
    // Every `Param::name`: the test below checks that none is missing.
    #[cfg_attr(feature = "clap", arg(long = "weight", value_name = "NAME=W"))]
    pub weights: Vec<String>,
}

impl WeightSettings {
    /// The default weights with each setting applied, in order.
    pub fn weights(&self) -> Result<Weights, CycleError> {
        Weights::with_settings(&self.weights)
    }
}

impl Serialize for Weights {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(Param::ALL.len()))?;
        for p in Param::ALL {
            m.serialize_entry(p.name(), &self.get(p))?;
        }
        m.end()
    }
}

/// Percentage deviation of a candidate value from the population's, `(c − p)/|p| × 100`.
/// When the population value is 0 it is 0 if the candidate's is too, else ±100 %.
#[inline]
pub fn deviation_pct(candidate: f64, population: f64) -> f64 {
    const TINY: f64 = 1e-12;
    if population.abs() > TINY {
        (candidate - population) / population.abs() * 100.0
    } else if candidate.abs() <= TINY {
        0.0
    } else {
        100.0 * candidate.signum()
    }
}

/// One row of an assessment table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamRow {
    /// The parameter.
    pub param: Param,
    /// Unit of the two values (SI; `%` for shares and the SAFD difference).
    pub unit: String,
    /// Population value (0 for the SAFD difference).
    pub population: f64,
    /// Candidate value (for `safd`, its SAFD difference from the population).
    pub candidate: f64,
    /// Percentage deviation (for `safd`, the SAFD difference itself).
    pub deviation_pct: f64,
    /// Weight.
    pub weight: f64,
    /// `weight × |deviation|`, the row's part of the score.
    pub weighted_pct: f64,
}

/// A candidate's assessment: one row per parameter (weighted or not) and the score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// The candidate's name.
    pub name: String,
    /// Every parameter, in [`Param::ALL`] order.
    pub rows: Vec<ParamRow>,
    /// Σ weight × |deviation|, % (lower is better).
    pub score: f64,
}

/// Assesses a candidate against the population.
///
/// The SAFD difference needs both distributions on the same bins; otherwise it is reported as
/// 100 % (the caller computed them with different options).
pub fn assess(candidate: &CycleStats, population: &CycleStats, weights: &Weights) -> Assessment {
    let mut rows = Vec::with_capacity(Param::ALL.len());
    let mut score = 0.0;
    for p in Param::ALL {
        let (pop, cand, dev) = if p == Param::Safd {
            let d = candidate
                .safd
                .difference_pct(&population.safd)
                .unwrap_or(100.0);
            (0.0, d, d)
        } else if p == Param::Vsp {
            let d = candidate
                .vsp
                .difference_pct(&population.vsp)
                .unwrap_or(100.0);
            (0.0, d, d)
        } else {
            let (pv, cv) = (population.value(p), candidate.value(p));
            (pv, cv, deviation_pct(cv, pv))
        };
        let w = weights.get(p);
        let weighted = w * dev.abs();
        score += weighted;
        rows.push(ParamRow {
            param: p,
            unit: p.unit().to_string(),
            population: pop,
            candidate: cand,
            deviation_pct: dev,
            weight: w,
            weighted_pct: weighted,
        });
    }
    Assessment {
        name: candidate.name.clone(),
        rows,
        score,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{stats, Cycle, StatsOptions};

    #[test]
    fn deviation_by_hand() {
        assert_eq!(deviation_pct(11.0, 10.0), 10.0);
        assert_eq!(deviation_pct(-0.55, -0.5), -10.000000000000009);
        assert_eq!(deviation_pct(0.0, 0.0), 0.0);
        assert_eq!(deviation_pct(3.0, 0.0), 100.0);
    }

    #[test]
    fn weight_settings_apply_in_order_over_the_defaults() {
        let s = WeightSettings {
            weights: vec!["pke=0".into(), "vsp=2".into(), "vsp=3".into()],
        };
        let w = s.weights().unwrap();
        assert_eq!((w.get(Param::Pke), w.get(Param::Vsp)), (0.0, 3.0));
        assert_eq!(w.get(Param::AvgSpeed), 1.0);
        assert_eq!(
            WeightSettings::default().weights().unwrap(),
            Weights::default()
        );
    }

    /// `--weight`'s help names every parameter a weight can be set on.
    #[cfg(feature = "clap")]
    #[test]
    fn weight_help_lists_every_name() {
        use clap::Args;
        let cmd = WeightSettings::augment_args(clap::Command::new("t"));
        let arg = cmd
            .get_arguments()
            .find(|a| a.get_id() == "weights")
            .unwrap();
        let help = arg.get_help().unwrap().to_string();
        for p in Param::ALL {
            assert!(help.contains(p.name()), "{} missing from {help}", p.name());
        }
    }

    #[test]
    fn weights_parse_and_reject() {
        let mut w = Weights::default();
        w.set_from_str("avg_speed=2.5").unwrap();
        assert_eq!(w.get(Param::AvgSpeed), 2.5);
        w.set_from_str("safd=0").unwrap();
        assert!(!w.active().any(|p| p == Param::Safd));
        assert!(w
            .set_from_str("speed=1")
            .unwrap_err()
            .to_string()
            .contains("avg_speed"));
        assert!(w.set_from_str("pke=-1").is_err());
        assert!(w.set_from_str("pke").is_err());
    }

    /// A cycle assessed against itself scores 0; a cycle twice as fast (same shape, speeds ×2)
    /// deviates by +100 % in average speed and in average acceleration and deceleration, and
    /// the idle, acceleration and deceleration shares move only by the time the ramps spend
    /// below 1 km/h (by hand below).
    #[test]
    fn self_scores_zero_and_doubled_speed_by_hand() {
        let t: Vec<f64> = (0..13).map(f64::from).collect();
        let v = [0., 0., 0., 2., 4., 4., 4., 2., 0., 0., 0., 0., 0.];
        let a = Cycle::new("a", t.clone(), v.to_vec()).unwrap();
        let b = Cycle::new("b", t, v.iter().map(|x| x * 2.0).collect()).unwrap();
        let o = StatsOptions::default();
        let (sa, sb) = (stats(&a, &o).unwrap(), stats(&b, &o).unwrap());
        assert_eq!(assess(&sa, &sa, &Weights::default()).score, 0.0);
        let r = assess(&sb, &sa, &Weights::default());
        let dev = |p: Param| r.rows.iter().find(|r| r.param == p).unwrap().deviation_pct;
        let near = |p: Param, want: f64| {
            assert!((dev(p) - want).abs() < 1e-9, "{p:?} {} vs {want}", dev(p));
        };
        // Deceleration doubles too, to −4 from −2 m/s²: (−4 + 2)/|−2| = −100 %.
        near(Param::AvgSpeed, 100.0);
        near(Param::AvgAccel, 100.0);
        near(Param::AvgDecel, -100.0);
        // u = 1 km/h in m/s. Idle: a's ramps at ±2 m/s² are below u for u/2 s each, b's at
        // ±4 m/s² for u/4 s: 6 + u against 6 + u/2 s. Accelerating: 2 − u/2 against 2 − u/4 s,
        // decelerating the same; cruising 2 s in both.
        let u = 1.0 / 3.6;
        near(Param::IdlePct, -(u / 2.0) / (6.0 + u) * 100.0);
        near(Param::AccelPct, (u / 4.0) / (2.0 - u / 2.0) * 100.0);
        near(Param::DecelPct, (u / 4.0) / (2.0 - u / 2.0) * 100.0);
        near(Param::CruisePct, 0.0);
        // Running speed: 16 m / (6 − u) s against 32 m / (6 − u/2) s.
        near(
            Param::AvgRunningSpeed,
            (32.0 / (6.0 - u / 2.0)) / (16.0 / (6.0 - u)) * 100.0 - 100.0,
        );
        // RPA (RDE): b's central differences 2, 4, 2 m/s² at 0, 4, 8 m/s give 32 m²/s² over
        // 32 m = 1 m/s², a's 0.5 (stats test): +100 %. Forward differences and PKE scale the same.
        near(Param::Rpa, 100.0);
        near(Param::RpaForward, 100.0);
        near(Param::Pke, 100.0);
        // SAFD, seconds per (speed bin, acceleration column), each interval's time split where
        // its speed line crosses a 5 km/h edge. a: flat idle 6 s at (0, 0); ramps at ±2 m/s²
        // (column ±8) over 0–7.2–14.4 km/h: bins 0, 1, 2 hold 5/7.2, 5/7.2, 4.4/7.2 s each way;
        // cruise 2 s at 14.4 km/h (bin 2, column 0). b: idle 6 s at (0, 0); ramps at ±4 m/s²
        // (outer columns ±12) over 0–14.4–28.8 km/h: bins 0–4 hold 5/14.4 s each, bin 5
        // 3.8/14.4 s, each way; cruise 2 s at 28.8 km/h (bin 5, column 0). Only the idle bin is
        // shared, equal in both (50 %): Σ(c − p)² = Σ_moving p² + Σ_moving c², Σp² = 50² + Σ_moving p².
        let pct = |sec: f64| sec / 12.0 * 100.0;
        let sq = |secs: &[f64]| secs.iter().map(|&x| pct(x) * pct(x)).sum::<f64>();
        let a_ramp = [5.0 / 7.2, 5.0 / 7.2, 4.4 / 7.2];
        let b_ramp = [
            5.0 / 14.4,
            5.0 / 14.4,
            5.0 / 14.4,
            5.0 / 14.4,
            5.0 / 14.4,
            3.8 / 14.4,
        ];
        let p_moving = 2.0 * sq(&a_ramp) + sq(&[2.0]);
        let c_moving = 2.0 * sq(&b_ramp) + sq(&[2.0]);
        near(
            Param::Safd,
            (p_moving + c_moving) / (50.0 * 50.0 + p_moving) * 100.0,
        );
    }

    #[test]
    fn deviation_at_the_zero_population_limit() {
        // |population| ≤ 10⁻¹² counts as 0: then a candidate within 10⁻¹² of 0 deviates by 0,
        // any other by ±100 %.
        assert_eq!(deviation_pct(0.0, 1e-12), 0.0);
        assert_eq!(deviation_pct(5e-13, 0.0), 0.0);
        assert_eq!(deviation_pct(1e-12, 0.0), 0.0);
        assert_eq!(deviation_pct(-3.0, 0.0), -100.0);
        // Just above the limit it is a plain ratio: (0 − 2·10⁻¹²)/2·10⁻¹² = −100 %.
        assert_eq!(deviation_pct(0.0, 2e-12), -100.0);
        // A negative population divides by its magnitude: (−1 + 2)/2 = +50 %.
        assert_eq!(deviation_pct(-1.0, -2.0), 50.0);
    }

    #[test]
    fn weights_none_default_and_active() {
        let none = Weights::none();
        assert!(none.is_empty());
        assert_eq!(none.active().count(), 0);
        assert!(Param::ALL.iter().all(|&p| none.get(p) == 0.0));
        // The default: the eleven terms of `Weights::default`'s list at 1, the rest 0.
        let d = Weights::default();
        assert!(!d.is_empty());
        assert_eq!(d.active().count(), 11);
        assert_eq!(d.get(Param::Pke), 1.0);
        assert_eq!(d.get(Param::CreepPct), 0.0);
        let mut one = Weights::none();
        one.set(Param::RmsAccel, 0.5).unwrap();
        assert_eq!(one.active().collect::<Vec<_>>(), vec![Param::RmsAccel]);
        assert!(!one.is_empty());
        // Not finite or negative: refused, the weight unchanged.
        for bad in [f64::NAN, f64::INFINITY, -0.5] {
            assert!(one.set(Param::RmsAccel, bad).is_err());
        }
        assert_eq!(one.get(Param::RmsAccel), 0.5);
    }

    /// Steady 12.5 m/s against a steady 10 m/s population, 10 s each, three weighted rows.
    #[test]
    fn score_is_the_weighted_sum_of_the_rows() {
        let o = StatsOptions::default();
        let steady = |v: f64| {
            let c = Cycle::new("s", vec![0.0, 10.0], vec![v, v]).unwrap();
            stats(&c, &o).unwrap()
        };
        // 10 m/s = 36 km/h and 12.5 m/s = 45 km/h are in different 5 km/h bins, each holding
        // 100 % of its cycle at 0 m/s²: SAFD difference (100² + 100²)/100² = 200 %.
        let (pop, cand) = (steady(10.0), steady(12.5));
        let mut w = Weights::none();
        w.set(Param::AvgSpeed, 2.0).unwrap();
        w.set(Param::MaxSpeed, 1.0).unwrap();
        w.set(Param::Safd, 0.5).unwrap();
        let a = assess(&cand, &pop, &w);
        // Average and top speed +25 %: 2·25 + 1·25 + 0.5·200 = 175.
        assert!((a.score - 175.0).abs() < 1e-9, "{}", a.score);
        let row = |p: Param| a.rows.iter().find(|r| r.param == p).unwrap().clone();
        assert!((row(Param::AvgSpeed).weighted_pct - 50.0).abs() < 1e-9);
        assert_eq!(row(Param::Safd).candidate, 200.0);
        assert_eq!(row(Param::Safd).population, 0.0);
        assert_eq!(a.rows.len(), Param::ALL.len());
    }
}
