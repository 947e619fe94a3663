//! What both demo generators share: PX4's GPS topic layout, the route and how to walk it.

use std::f64::consts::PI;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// vehicle_gps_position as PX4 v1.11 logs it (the definition in real v1.11.2 logs).
pub const GPS_FORMAT: &str = "vehicle_gps_position:uint64_t timestamp;uint64_t time_utc_usec;\
int32_t lat;int32_t lon;int32_t alt;int32_t alt_ellipsoid;float s_variance_m_s;\
float c_variance_rad;float eph;float epv;float hdop;float vdop;int32_t noise_per_ms;\
int32_t jamming_indicator;float vel_m_s;float vel_n_m_s;float vel_e_m_s;float vel_d_m_s;\
float cog_rad;int32_t timestamp_time_relative;float heading;float heading_offset;\
uint8_t fix_type;bool vel_ned_valid;uint8_t satellites_used;uint8_t[5] _padding0;";

/// Tinkune → Koteshwor → Araniko Highway (Jadibuti, Lokanthali, Kaushaltar, Gatthaghar,
/// Thimi) → Radhe Radhe; degrees N, E. A plausible route, not the surveyed one.
pub const ROUTE: [(f64, f64); 8] = [
    (27.6866, 85.3493),
    (27.6781, 85.3494),
    (27.6738, 85.3610),
    (27.6735, 85.3700),
    (27.6745, 85.3790),
    (27.6755, 85.3870),
    (27.6775, 85.3950),
    (27.6790, 85.4000),
];

/// The mean Earth radius (IUGG), m.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Great-circle distance on the mean sphere, m.
pub fn haversine_m(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la1, lo1, la2, lo2) = (
        a.0.to_radians(),
        a.1.to_radians(),
        b.0.to_radians(),
        b.1.to_radians(),
    );
    let h = ((la2 - la1) / 2.0).sin().powi(2)
        + la1.cos() * la2.cos() * ((lo2 - lo1) / 2.0).sin().powi(2);
    2.0 * EARTH_RADIUS_M * h.sqrt().asin()
}

/// Initial bearing from `a` to `b`, radians clockwise from north.
pub fn bearing_rad(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (la1, la2) = (a.0.to_radians(), b.0.to_radians());
    let dlo = (b.1 - a.1).to_radians();
    let y = dlo.sin() * la2.cos();
    let x = la1.cos() * la2.sin() - la1.sin() * la2.cos() * dlo.cos();
    y.atan2(x).rem_euclid(2.0 * PI)
}

/// Point at `s` metres along the route, and the bearing of its segment.
pub fn along(s: f64, seg: &[f64]) -> ((f64, f64), f64) {
    let mut s = s.max(0.0);
    for (i, len) in seg.iter().enumerate() {
        if s <= *len || i == seg.len() - 1 {
            let f = (s / len).min(1.0);
            let (a, b) = (ROUTE[i], ROUTE[i + 1]);
            return (
                (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)),
                bearing_rad(a, b),
            );
        }
        s -= len;
    }
    (ROUTE[ROUTE.len() - 1], 0.0)
}

/// A standard normal variate (Box–Muller).
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-12);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// The route's segment lengths, m.
pub fn segments() -> Vec<f64> {
    ROUTE.windows(2).map(|w| haversine_m(w[0], w[1])).collect()
}
