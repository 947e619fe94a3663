//! The motor's envelope and efficiency in vehicle-speed terms, for the torque–speed and
//! power–speed charts (the study's Figure 34).

use drivecycle_cycle::KMH_PER_MPS;
use drivecycle_sim::components::{Driveline, Motor};
use drivecycle_sim::Vehicle;

/// Points along each curve.
const N: usize = 121;

/// The envelope in `gear` against vehicle speed: peak torque up to base speed, constant power
/// above it, nothing past the top speed; the regeneration limit below zero after a NaN break.
pub(super) struct Envelope {
    pub speed_kmh: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub power_kw: Vec<f64>,
}

/// The drive's motor and gearing in `gear`, or `None` if the gearbox has no such gear.
fn drive(v: &Vehicle, gear: u8) -> Option<(Motor, Driveline)> {
    let ratio = v.overall_ratio(gear)?;
    Some((Motor::new(v), Driveline::new(v, ratio)))
}

pub(super) fn envelope(v: &Vehicle, gear: u8) -> Option<Envelope> {
    let (m, d) = drive(v, gear)?;
    let mut e = Envelope {
        speed_kmh: Vec::new(),
        torque_nm: Vec::new(),
        power_kw: Vec::new(),
    };
    // Just under the top speed, so the curve ends on its constant-power branch, then drops.
    let top = m.max_speed_radps * (1.0 - 1e-9);
    for (sign, limit) in [(1.0, 1.0), (-1.0, m.regen_fraction)] {
        if limit <= 0.0 {
            continue;
        }
        if !e.speed_kmh.is_empty() {
            e.speed_kmh.push(f64::NAN);
            e.torque_nm.push(f64::NAN);
            e.power_kw.push(f64::NAN);
        }
        for k in 0..N {
            let w = top * k as f64 / (N - 1) as f64;
            let t = sign * limit * m.max_torque_nm(w);
            e.speed_kmh.push(d.vehicle_speed_mps(w) * KMH_PER_MPS);
            e.torque_nm.push(t);
            e.power_kw.push(t * w / 1000.0);
        }
        let v_top = d.vehicle_speed_mps(m.max_speed_radps) * KMH_PER_MPS;
        e.speed_kmh.push(v_top);
        e.torque_nm.push(0.0);
        e.power_kw.push(0.0);
    }
    Some(e)
}

/// Vehicle speed (km/h), torque (N·m) or power (kW), and efficiency `z[y][speed]`.
pub(super) type Grid = (Vec<f64>, Vec<f64>, Vec<Vec<f64>>);

/// The motor's efficiency (shaft power over electrical power while driving, from its loss model
/// or its efficiency map) on a grid of vehicle speed × torque (or × power with `power`), NaN
/// outside the envelope: `(speed_kmh, y, z[y][speed])`.
pub(super) fn efficiency_grid(v: &Vehicle, gear: u8, power: bool) -> Option<Grid> {
    let (m, d) = drive(v, gear)?;
    let (nx, ny) = (80, 50);
    let w: Vec<f64> = (0..nx)
        .map(|i| m.max_speed_radps * i as f64 / (nx - 1) as f64)
        .collect();
    let y_top = if power {
        m.peak_power_w / 1000.0
    } else {
        m.peak_torque_nm
    };
    let ys: Vec<f64> = (0..ny)
        .map(|j| y_top * j as f64 / (ny - 1) as f64)
        .collect();
    let z = ys
        .iter()
        .map(|&y| {
            w.iter()
                .map(|&w| {
                    if w <= 0.0 || y <= 0.0 {
                        return f64::NAN;
                    }
                    let t = if power { y * 1000.0 / w } else { y };
                    if t > m.max_torque_nm(w) * (1.0 + 1e-9) {
                        return f64::NAN;
                    }
                    let shaft = t * w;
                    shaft / (shaft + m.loss_w(t, w))
                })
                .collect()
        })
        .collect();
    let speed = w
        .iter()
        .map(|&w| d.vehicle_speed_mps(w) * KMH_PER_MPS)
        .collect();
    Some((speed, ys, z))
}

/// Efficiency levels worth a contour: those the grid spans, at most four.
pub(super) fn levels(z: &[Vec<f64>]) -> Vec<f64> {
    let (lo, hi) = z
        .iter()
        .flatten()
        .filter(|e| e.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| {
            (a.min(e), b.max(e))
        });
    let mut out: Vec<f64> = [0.95, 0.93, 0.9, 0.85, 0.8, 0.7]
        .into_iter()
        .filter(|l| *l > lo && *l < hi)
        .take(4)
        .collect();
    out.reverse();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_is_peak_torque_to_base_speed_then_constant_power() {
        let v = Vehicle::default_study();
        let gear = v.gearbox.selected_gear;
        let e = envelope(&v, gear).expect("the selected gear exists");
        let (t_max, p_max) = (v.motor.peak_torque_nm, v.motor.peak_power_kw);
        // Base speed by hand: ω_b = P/T; vehicle speed ω_b · r / G.
        let ratio = v.overall_ratio(gear).expect("ratio");
        let base_kmh = p_max * 1000.0 / t_max * v.wheel.radius_m / ratio * 3.6;
        let top_kmh =
            v.motor.max_speed_rpm * std::f64::consts::PI / 30.0 * v.wheel.radius_m / ratio * 3.6;
        for ((s, t), p) in e.speed_kmh.iter().zip(&e.torque_nm).zip(&e.power_kw) {
            if !(s.is_finite() && *t > 0.0) {
                continue;
            }
            if *s < base_kmh * 0.999 {
                assert!((t - t_max).abs() < 1e-9, "{t} N·m at {s} km/h");
            } else if *s < top_kmh * 0.999 {
                assert!((p - p_max).abs() < 1e-6, "{p} kW at {s} km/h");
            }
        }
        let last_top = e
            .speed_kmh
            .iter()
            .filter(|s| s.is_finite())
            .fold(0.0_f64, |a, &b| a.max(b));
        assert!((last_top - top_kmh).abs() < 1e-6);
    }
}
