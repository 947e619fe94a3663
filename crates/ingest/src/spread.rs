//! Whole-second stamps on a receiver faster than 1 Hz: every fix of a second carries the same
//! time, and the cleaner would keep the first of each second as the rest are duplicates (a
//! 10 Hz GPX loses 9 fixes in 10). The fixes of such a second are spread evenly inside it.
//!
//! The CSV reader does the same from the first seconds of a file (`gpscsv`); this stage runs
//! in the cleaner for every format and follows the rate through the track, since loggers
//! switch (a SkyTraq that logs every 5 s, then at 10 Hz).

use std::collections::VecDeque;

use crate::Fix;

/// Seconds on either side of one whose rows decide the rate it is spread at.
const REACH: usize = 4;

/// Fixes of one whole-second stamp.
type Group = Vec<Fix>;

/// Spreads the fixes of whole seconds that hold several, at the rate the seconds around them
/// show. Holds `REACH` seconds of fixes.
#[derive(Default)]
pub(crate) struct Spread {
    /// The second being read.
    cur: Group,
    /// Read seconds not yet passed on, oldest first; the one passed on next is at
    /// `ahead.len() - REACH` once full.
    ahead: VecDeque<Group>,
    /// Row counts of the last `REACH` seconds passed on, and whether each was a whole second.
    behind: VecDeque<(usize, bool)>,
    /// Some second has been passed on.
    started: bool,
    /// The rate of the first spread, for the note.
    pub(crate) first_rate: Option<usize>,
    /// Fixes whose time was moved.
    pub(crate) moved: usize,
}

impl Spread {
    pub(crate) fn push(&mut self, f: &Fix, out: &mut impl FnMut(&Fix)) {
        if self.cur.first().is_some_and(|c| c.time_s != f.time_s) {
            let g = std::mem::take(&mut self.cur);
            self.ahead.push_back(g);
            // A second of one row is never spread: it goes on at once unless a second before
            // it still waits for the rows after it.
            while self
                .ahead
                .front()
                .is_some_and(|g| g.len() < 2 || self.ahead.len() > REACH)
            {
                self.pass_on(out);
            }
        }
        self.cur.push(*f);
    }

    pub(crate) fn finish(&mut self, out: &mut impl FnMut(&Fix)) {
        if !self.cur.is_empty() {
            let g = std::mem::take(&mut self.cur);
            self.ahead.push_back(g);
        }
        while !self.ahead.is_empty() {
            self.pass_on(out);
        }
    }

    /// Passes on the oldest second held, spread if the seconds around it say so.
    fn pass_on(&mut self, out: &mut impl FnMut(&Fix)) {
        let Some(mut g) = self.ahead.pop_front() else {
            return;
        };
        // Whole seconds only, and only among whole seconds: a log with fractional stamps that
        // lands on a whole one now and then is not stamping seconds.
        let whole = |g: &Group| g.first().is_some_and(|f| f.time_s.fract() == 0.0);
        let this_whole = whole(&g);
        let all_whole =
            this_whole && self.behind.iter().all(|&(_, w)| w) && self.ahead.iter().all(whole);
        let around = self
            .behind
            .iter()
            .map(|&(k, _)| k)
            .chain(std::iter::once(g.len()))
            .chain(self.ahead.iter().map(Vec::len));
        if let Some(rate) = rate(around).filter(|_| all_whole) {
            self.spread(&mut g, rate);
        }
        self.started = true;
        self.behind.push_back((g.len(), this_whole));
        if self.behind.len() > REACH {
            self.behind.pop_front();
        }
        for f in &g {
            out(f);
        }
    }

    /// Row `i` of `k` at +i / max(k, rate) s: a second with fewer rows than the rate (a
    /// dropped fix) keeps the rate's spacing; the track's first second, when short, ends its
    /// second (the log began part way in), as the CSV reader places it. Only rows that are not
    /// all one position (a receiver repeating its fix is a duplicate, which the cleaner drops).
    fn spread(&mut self, g: &mut Group, rate: usize) {
        let k = g.len();
        let moves = g
            .iter()
            .any(|f| (f.lat_deg, f.lon_deg) != (g[0].lat_deg, g[0].lon_deg));
        if k < 2 || !moves {
            return;
        }
        let step = 1.0 / k.max(rate) as f64;
        let lead = if self.started {
            0
        } else {
            rate.saturating_sub(k)
        };
        for (i, f) in g.iter_mut().enumerate() {
            let dt = (lead + i) as f64 * step;
            f.time_s += dt;
            if let Some(u) = f.utc_s.as_mut() {
                *u += dt;
            }
        }
        self.moved += if lead > 0 { k } else { k - 1 };
        self.first_rate.get_or_insert(rate);
    }
}

/// The rate of a run of seconds from their row counts: the commonest count, if it is at least
/// 2 and holds in at least half of at least 3 seconds; ties go to the lower count.
fn rate(counts: impl Iterator<Item = usize>) -> Option<usize> {
    let counts: Vec<usize> = counts.collect();
    if counts.len() < 3 {
        return None;
    }
    let mut best: Option<(usize, usize)> = None;
    for &k in &counts {
        let c = counts.iter().filter(|&&x| x == k).count();
        if best.is_none_or(|(bk, bc)| c > bc || (c == bc && k < bk)) {
            best = Some((k, c));
        }
    }
    best.filter(|&(k, c)| k >= 2 && 2 * c >= counts.len())
        .map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(t: f64, x: f64) -> Fix {
        Fix {
            time_s: t,
            lat_deg: 45.0,
            lon_deg: x,
            ..Fix::default()
        }
    }

    fn run(fixes: &[Fix]) -> (Vec<f64>, Spread) {
        let mut s = Spread::default();
        let mut times = Vec::new();
        let mut out = |f: &Fix| times.push(f.time_s);
        for f in fixes {
            s.push(f, &mut out);
        }
        s.finish(&mut out);
        (times, s)
    }

    #[test]
    fn ten_rows_a_second_are_spread_a_tenth_apart_once_the_rate_shows() {
        // 1 Hz for 6 s, then 10 Hz with whole-second stamps for 6 s, one fix of the last
        // second missing. The first 10 Hz second sees 4 seconds of 1 row behind it and 4 of
        // 10 ahead with itself: 5 of 9 at 10 → spread; the 1 Hz seconds stay.
        let mut f: Vec<Fix> = (0..6).map(|t| fx(t as f64, t as f64)).collect();
        for t in 6..12 {
            let rows = if t == 11 { 9 } else { 10 };
            f.extend((0..rows).map(|i| fx(t as f64, t as f64 + i as f64 * 0.1)));
        }
        let (times, s) = run(&f);
        assert_eq!(times.len(), f.len());
        assert_eq!(&times[..6], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        for (i, t) in times[6..16].iter().enumerate() {
            assert!((t - (6.0 + 0.1 * i as f64)).abs() < 1e-12, "{t}");
        }
        // 9 rows at a rate of 10: a tenth apart, the last tenth empty.
        assert!((times[times.len() - 1] - 11.8).abs() < 1e-12);
        assert_eq!((s.first_rate, s.moved), (Some(10), 5 * 9 + 8));
    }

    #[test]
    fn a_short_first_second_ends_its_second() {
        // The CSV reader's case (tests/formats.rs): 4 rows at the end of second 100, then
        // four seconds of 10: 100.6 … 104.9, 44 fixes a tenth apart.
        let mut f = Vec::new();
        for (sec, n) in [(100, 4), (101, 10), (102, 10), (103, 10), (104, 10)] {
            for _ in 0..n {
                f.push(fx(sec as f64, f.len() as f64));
            }
        }
        let (times, s) = run(&f);
        for (i, t) in times.iter().enumerate() {
            assert!((t - (100.6 + 0.1 * i as f64)).abs() < 1e-9, "#{i}: {t}");
        }
        assert_eq!(s.moved, 4 + 4 * 9);
    }

    #[test]
    fn repeats_fractional_times_and_a_lone_duplicate_are_left() {
        // A 1 Hz log that repeats every fix (one position twice): not spread.
        let f: Vec<Fix> = (0..8)
            .flat_map(|t| [fx(t as f64, t as f64), fx(t as f64, t as f64)])
            .collect();
        assert_eq!(run(&f).1.moved, 0);
        // 5 Hz with fractional stamps that repeat (two rows at 0.2 s): left to the cleaner.
        let f: Vec<Fix> = (0..20)
            .flat_map(|i| {
                let t = 0.2 * i as f64 + 0.2;
                [fx(t, i as f64), fx(t, i as f64 + 0.5)]
            })
            .collect();
        assert_eq!(run(&f).1.moved, 0);
        // 1 Hz with one second of two different rows: the seconds around it are 1 row.
        let mut f: Vec<Fix> = (0..8).map(|t| fx(t as f64, t as f64)).collect();
        f.insert(4, fx(3.0, 3.5));
        let (times, s) = run(&f);
        assert_eq!((s.moved, times[4]), (0, 3.0));
    }

    #[test]
    fn the_rate_is_the_commonest_count_in_half_the_seconds() {
        assert_eq!(rate([10, 10, 1].into_iter()), Some(10));
        assert_eq!(rate([10, 1, 1].into_iter()), None);
        assert_eq!(rate([10, 10].into_iter()), None);
        // A tie between 5 and 10 (2 each of 4): the lower.
        assert_eq!(rate([5, 10, 5, 10].into_iter()), Some(5));
        assert_eq!(rate([2, 3, 4, 5].into_iter()), None);
    }
}
