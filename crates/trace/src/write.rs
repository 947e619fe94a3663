use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::{self, BufWriter, Write};

use crate::{Columns, TracePoint, KMH_PER_MPS};

/// Decimals written per column: time to the nanosecond (any logger's clock survives), speed
/// to 1e-6 km/h, position to 1e-8° (about 1 mm), altitude to the millimetre, grade to 1e-6 %.
/// Trailing zeros are dropped, so a cycle's `0.5,12` stays `0.5,12` and m/s → km/h noise
/// (0.9530000000000001) is not written.
const TIME_DP: usize = 9;
const SPEED_DP: usize = 6;
const POS_DP: usize = 8;
const ALT_DP: usize = 3;
const GRADE_DP: usize = 6;

/// Writes a trace CSV point by point to any `io::Write`: the header on creation, one row per
/// [`TraceWriter::write`], nothing held back but the buffer (so a streaming cleaner can use it).
///
/// It refuses (an `InvalidInput` error) what the reader would refuse: a time or speed that is
/// not finite, a negative speed, time not increasing within a segment, a segment that starts
/// again after another, or a second segment when the `segment` column is not written.
pub struct TraceWriter<W: Write> {
    w: BufWriter<W>,
    columns: Columns,
    row: String,
    /// Segment and time of the last row.
    last: Option<(u32, f64)>,
    /// Segments already finished.
    done: BTreeSet<u32>,
    rows: u64,
}

impl<W: Write> TraceWriter<W> {
    /// Starts a CSV with the given columns and writes its header.
    pub fn new(w: W, columns: Columns) -> io::Result<Self> {
        let mut w = BufWriter::new(w);
        writeln!(w, "{}", columns.header().join(","))?;
        Ok(TraceWriter {
            w,
            columns,
            row: String::with_capacity(128),
            last: None,
            done: BTreeSet::new(),
            rows: 0,
        })
    }

    /// Writes one sample. Optional values the sample lacks are empty cells; values for columns
    /// this writer does not write are left out.
    pub fn write(&mut self, p: &TracePoint) -> io::Result<()> {
        self.check(p)?;
        let c = self.columns;
        let r = &mut self.row;
        r.clear();
        push(r, p.time_s, TIME_DP);
        r.push(',');
        push(r, p.speed_mps * KMH_PER_MPS, SPEED_DP);
        if c.segment {
            let _ = write!(r, ",{}", p.segment);
        }
        if c.position {
            r.push(',');
            if let Some((lat, lon)) = p.position() {
                push(r, lat, POS_DP);
                r.push(',');
                push(r, lon, POS_DP);
            } else {
                r.push(',');
            }
        }
        if c.altitude {
            r.push(',');
            if let Some(a) = p.alt_m.filter(|a| a.is_finite()) {
                push(r, a, ALT_DP);
            }
        }
        if c.grade {
            r.push(',');
            if let Some(g) = p.grade.filter(|g| g.is_finite()) {
                push(r, g * 100.0, GRADE_DP);
            }
        }
        if c.fix_type {
            r.push(',');
            if let Some(f) = p.fix_type {
                let _ = write!(r, "{f}");
            }
        }
        if c.filled {
            r.push_str(if p.filled { ",1" } else { ",0" });
        }
        r.push('\n');
        self.w.write_all(r.as_bytes())?;
        self.rows += 1;
        Ok(())
    }

    /// Flushes and gives back the inner writer.
    pub fn finish(self) -> io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }

    fn check(&mut self, p: &TracePoint) -> io::Result<()> {
        let n = self.rows;
        let bad = |m: String| {
            Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("trace sample {n}: {m}"),
            ))
        };
        if !p.time_s.is_finite() {
            return bad(format!("time {} s is not a finite number", p.time_s));
        }
        if !p.speed_mps.is_finite() || p.speed_mps < 0.0 {
            return bad(format!(
                "speed {} m/s: expected a finite value ≥ 0",
                p.speed_mps
            ));
        }
        match self.last {
            Some((seg, t)) if seg == p.segment && p.time_s <= t => {
                return bad(format!(
                    "time goes from {t} s to {} s within segment {seg}; it must strictly increase",
                    p.time_s
                ));
            }
            Some((seg, _)) if seg != p.segment => {
                if !self.columns.segment {
                    return bad(format!(
                        "segment {} follows segment {seg} but the `segment` column is not written",
                        p.segment
                    ));
                }
                self.done.insert(seg);
                if self.done.contains(&p.segment) {
                    return bad(format!(
                        "segment {} starts again after segment {seg}; segments must be contiguous",
                        p.segment
                    ));
                }
            }
            _ => {}
        }
        self.last = Some((p.segment, p.time_s));
        Ok(())
    }
}

/// `x` to `dp` decimals, trailing zeros (and a bare point) dropped, `-0` written as `0`.
fn push(s: &mut String, x: f64, dp: usize) {
    if !push_fast(s, x, dp) {
        push_fmt(s, x, dp);
    }
}

/// Powers of ten up to the most decimals any column writes.
const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// [`push`] without `core::fmt`'s exact float formatting, which is most of a row's cost: the
/// integer part is exact (`trunc`), and the fraction times 10^dp (below 10⁹, so off by under
/// 10⁻⁷ from the exact product) rounds to the same integer as the exact value unless it lies
/// within 10⁻³ of a half, which is left to `core::fmt` (false: nothing written).
fn push_fast(s: &mut String, x: f64, dp: usize) -> bool {
    let Some(&scale) = POW10.get(dp) else {
        return false;
    };
    let a = x.abs();
    // Below 2⁵², every integer part is exact and `a - trunc(a)` is computed exactly (NaN and
    // infinities fail the test too).
    if a.is_nan() || a >= 4.5e15 {
        return false;
    }
    let int = a.trunc();
    let y = (a - int) * scale as f64;
    if (y - y.floor() - 0.5).abs() < 1e-3 {
        return false;
    }
    let (mut int, mut frac) = (int as u64, y.round() as u64);
    if frac == scale {
        int += 1;
        frac = 0;
    }
    if int == 0 && frac == 0 {
        s.push('0');
        return true;
    }
    if x < 0.0 {
        s.push('-');
    }
    push_digits(s, int, 1);
    if frac != 0 {
        let mut width = dp;
        while frac % 10 == 0 {
            frac /= 10;
            width -= 1;
        }
        s.push('.');
        push_digits(s, frac, width);
    }
    true
}

/// `n` in decimal, zero-padded to at least `width` digits.
fn push_digits(s: &mut String, mut n: u64, width: usize) {
    let mut buf = [b'0'; 20];
    let mut i = buf.len();
    while n > 0 {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
    }
    let start = i.min(buf.len() - width.min(buf.len()));
    for &b in &buf[start..] {
        s.push(b as char);
    }
}

fn push_fmt(s: &mut String, x: f64, dp: usize) {
    let start = s.len();
    let _ = write!(s, "{x:.dp$}");
    if s[start..].contains('.') {
        let keep = s[start..].trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(start + keep);
    }
    if &s[start..] == "-0" {
        s.truncate(start);
        s.push('0');
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(x: f64, dp: usize) -> String {
        let mut s = String::new();
        push(&mut s, x, dp);
        s
    }

    #[test]
    fn the_fast_path_writes_what_core_fmt_writes() {
        // Values at every scale the columns see, ties and near-ties among them (0.0000005 is
        // below a half at 6 decimals in binary, 2.5e-7 exactly a quarter), negative and tiny.
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            0.000_000_5,
            0.000_000_25,
            -0.000_000_4,
            9.999_999_999_5,
            0.999_999_999_9,
            1_700_000_000.123_456_7,
            47.000_006_4,
            -8.000_009_4,
            123_456.000_5,
            4.4e15,
            1e300,
            f64::MIN_POSITIVE,
        ];
        // And a pseudo-random spread over 20 orders of magnitude (xorshift, fixed seed).
        let mut r = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..200_000 {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            let m = (r >> 11) as f64 / (1u64 << 53) as f64;
            let e = (r % 20) as i32 - 8;
            let x = m * 10f64.powi(e);
            xs.push(if r & 1 == 0 { x } else { -x });
        }
        let (mut tried, mut fast_ones) = (0, 0);
        for x in xs {
            for dp in [3, 6, 8, 9] {
                let mut fast = String::new();
                let mut slow = String::new();
                tried += 1;
                if push_fast(&mut fast, x, dp) {
                    fast_ones += 1;
                    push_fmt(&mut slow, x, dp);
                    assert_eq!(fast, slow, "{x:e} to {dp} decimals");
                }
            }
        }
        // Only values within 10⁻³ of a half (0.2 %) and those beyond 2⁵² take the slow path.
        assert!(fast_ones * 100 > tried * 99, "{fast_ones} of {tried} fast");
    }

    #[test]
    fn numbers_drop_trailing_zeros_and_float_noise() {
        assert_eq!(one(0.953_000_000_000_000_1, 6), "0.953");
        assert_eq!(one(12.0, 6), "12");
        assert_eq!(one(-0.000_000_1, 6), "0");
        assert_eq!(one(1500.0, 3), "1500");
        assert_eq!(one(0.175_000_071_525_573_73, 9), "0.175000072");
    }

    #[test]
    fn a_second_segment_without_the_segment_column_is_refused() {
        let mut w = TraceWriter::new(Vec::new(), Columns::CYCLE).unwrap();
        w.write(&TracePoint::new(0.0, 1.0)).unwrap();
        let p = TracePoint {
            segment: 1,
            ..TracePoint::new(5.0, 1.0)
        };
        let e = w.write(&p).unwrap_err();
        assert!(e.to_string().contains("sample 1"), "{e}");
    }

    #[test]
    fn time_must_increase_within_a_segment_and_segments_not_return() {
        let mut w = TraceWriter::new(Vec::new(), Columns::ALL).unwrap();
        let at = |t: f64, segment: u32| TracePoint {
            segment,
            ..TracePoint::new(t, 0.0)
        };
        w.write(&at(0.0, 0)).unwrap();
        assert!(w.write(&at(0.0, 0)).is_err());
        w.write(&at(10.0, 1)).unwrap();
        assert!(w.write(&at(20.0, 0)).is_err());
    }
}
