//! The construction methods on planted populations: local search and annealing find a planted
//! optimum that the random draw misses at the same number of scored candidates, clusters and
//! Markov orders do what they say, every method gives the same cycle for the same seed on any
//! number of threads, and bad settings are named.

use drivecycle_cycle::{
    build, split_microtrips, BuildOptions, BuildResult, Cycle, Grouping, MarkovOptions, Method,
    Param, Thresholds,
};

/// 1 Hz micro-trip shapes: `idle` s at rest, a linear ramp over `up` s to `peak` m/s, a cruise,
/// and a linear ramp down over `down` s; every shape lasts 80 s.
fn shape(idle: u32, up: u32, peak: f64, down: u32) -> Vec<f64> {
    let cruise = 80 - idle - up - down;
    let mut v = vec![0.0; idle as usize];
    v.extend((1..=up).map(|k| peak * f64::from(k) / f64::from(up)));
    v.extend(std::iter::repeat_n(peak, cruise as usize));
    v.extend(
        (0..down)
            .rev()
            .map(|k| peak * f64::from(k) / f64::from(down)),
    );
    v
}

/// Twenty-four 80 s shapes with distinct speeds and ramps (so distinct SAFDs), each twice, in
/// one trace: 48 micro-trips. Target 24 × 80 s at ±4 % (±76.8 s) admits exactly 24 micro-trips.
/// A set holding each shape once has sums exactly half the population's, so every ratio
/// statistic and the SAFD equal the population's: score 0 (by hand, each term is
/// |(x/2)/(y/2) − x/y| = 0). Only 2²⁴ of the C(48, 24) ≈ 3.2 × 10¹³ sets (5.2 × 10⁻⁷) are such:
/// 99 100 random draws find one with probability 1 − (1 − 5.2 × 10⁻⁷)⁹⁹¹⁰⁰ ≈ 5 %.
fn planted() -> (Cycle, usize) {
    let shapes: Vec<Vec<f64>> = (0..N as u32)
        .map(|k| {
            shape(
                5 + k,
                5 + (k * 3) % 20,
                4.0 + f64::from(k) * 1.1,
                5 + (k * 7) % 12,
            )
        })
        .collect();
    let mut v = vec![0.0];
    for s in shapes.iter().chain(shapes.iter().rev()) {
        v.extend_from_slice(s);
    }
    let t = (0..v.len()).map(|i| i as f64).collect();
    (Cycle::new("planted", t, v).unwrap(), N)
}

/// Shapes in [`planted`].
const N: usize = 24;

fn options(method: Method, candidates: usize, evaluations: usize, seed: u64) -> BuildOptions {
    BuildOptions {
        method,
        grouping: Grouping::Fixed { groups: 1 },
        duration_s: Some(N as f64 * 80.0),
        tolerance: 0.04,
        starts: 2,
        candidates,
        evaluations,
        seed,
        top: 3,
        ..BuildOptions::default()
    }
}

/// Shape of micro-trip `i` of [`planted`]: `i` for the first copy, `2N − 1 − i` for the
/// reversed second one.
fn shapes_of(r: &BuildResult) -> Vec<usize> {
    let mut s: Vec<usize> = r.ranked[0]
        .microtrips
        .iter()
        .map(|&i| if i < N { i } else { 2 * N - 1 - i })
        .collect();
    s.sort_unstable();
    s
}

#[test]
fn the_planted_population_is_what_it_was_made_of() {
    let (c, n) = planted();
    let trips = split_microtrips(&c, 0, &Thresholds::default()).unwrap();
    assert_eq!(trips.len(), 2 * n);
    assert_eq!(n, N);
    for m in &trips {
        assert!(m.usable() && m.duration_s == 80.0, "{m:?}");
    }
}

/// Local search from the best 2 of 100 random draws with 99 000 moves beats the random draw
/// with the same 99 100 scored candidates on every seed tried, and reaches the planted optimum
/// on seeds 1 and 2. On seed 3 it stops two swaps short: two wrong micro-trips whose effects on
/// the statistics partly cancel, so that fixing either alone scores worse (a local optimum of
/// single moves that the kicks did not leave). The random draw finds the optimum with
/// probability ≈ 5 % per seed (see [`planted`]).
#[test]
fn local_search_beats_random_draws_and_finds_the_planted_optimum() {
    let (c, n) = planted();
    let pop = [c];
    for seed in [1, 2, 3] {
        let local = build(&pop, &options(Method::Local, 100, 99_000, seed)).unwrap();
        assert!(local.evaluations <= 99_000);
        if seed < 3 {
            assert_eq!(shapes_of(&local), (0..n).collect::<Vec<_>>(), "seed {seed}");
            assert!(local.ranked[0].score < 1e-9, "{}", local.ranked[0].score);
        }
        let random = build(&pop, &options(Method::Random, 99_100, 0, seed)).unwrap();
        assert_eq!(random.evaluations, 0);
        assert!(
            local.ranked[0].score <= random.ranked[0].score + 1e-9,
            "seed {seed}: {} vs {}",
            local.ranked[0].score,
            random.ranked[0].score
        );
    }
}

/// Annealing over the same moves improves on the random draws it starts from. (At 19 900
/// moves it does not beat 20 000 random draws here; see `docs/cycle.md`.)
#[test]
fn annealing_improves_on_its_starts() {
    let (c, _) = planted();
    let pop = [c];
    for seed in [1, 2] {
        let r = build(&pop, &options(Method::Anneal, 100, 19_900, seed)).unwrap();
        assert_eq!(r.evaluations, 19_900);
        let start = build(&pop, &options(Method::Random, 100, 0, seed)).unwrap();
        assert!(
            r.ranked[0].score < start.ranked[0].score - 1e-6,
            "seed {seed}: {} vs {}",
            r.ranked[0].score,
            start.ranked[0].score
        );
    }
}

/// Every method: the same seed gives the same cycle and ranking on one thread and on two, and
/// another seed another ranking.
#[test]
fn every_method_is_deterministic_per_seed_whatever_the_threads() {
    let pop = [
        Cycle::load("kathmandu").unwrap(),
        Cycle::load("udds").unwrap(),
    ];
    for method in [
        Method::Random,
        Method::Local,
        Method::Anneal,
        Method::Cluster,
        Method::Markov,
    ] {
        let o = BuildOptions {
            method,
            duration_s: Some(1000.0),
            candidates: 300,
            evaluations: 600,
            seed: 5,
            ..BuildOptions::default()
        };
        let run = |threads: usize, o: &BuildOptions| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| build(&pop, o).unwrap())
        };
        let (a, b) = (run(1, &o), run(2, &o));
        assert_eq!(a.cycle, b.cycle, "{method:?}");
        assert_eq!(a.ranked, b.ranked, "{method:?}");
        assert_eq!(a.evaluations, b.evaluations, "{method:?}");
        let c = run(2, &BuildOptions { seed: 6, ..o });
        assert_ne!(a.ranked, c.ranked, "{method:?}");
    }
}

/// Two kinds of micro-trips, 40 s slow ones (10 s idle, 5 m/s peak) and 120 s fast ones (10 s
/// idle, 25 m/s peak), 12 and 4 of them: 480 s and 480 s, half the time each. Two clusters
/// separate the kinds (their statistics differ in every feature), and each candidate holds each
/// kind within one of its micro-trips of half its time.
#[test]
fn clusters_are_drawn_in_proportion_to_their_time() {
    let slow = |v: &mut Vec<f64>| {
        v.extend(std::iter::repeat_n(0.0, 10));
        v.extend((1..=5).map(f64::from));
        v.extend(std::iter::repeat_n(5.0, 20));
        v.extend((0..5).rev().map(f64::from));
    };
    let fast = |v: &mut Vec<f64>| {
        v.extend(std::iter::repeat_n(0.0, 10));
        v.extend((1..=25).map(f64::from));
        v.extend(std::iter::repeat_n(25.0, 60));
        v.extend((0..25).rev().map(f64::from));
    };
    let mut v = vec![0.0];
    for k in 0..16 {
        if k % 4 == 3 {
            fast(&mut v);
        } else {
            slow(&mut v);
        }
    }
    let t = (0..v.len()).map(|i| i as f64).collect();
    let pop = [Cycle::new("two kinds", t, v).unwrap()];
    let o = BuildOptions {
        method: Method::Cluster,
        // One speed group: without clusters nothing would hold the kinds in proportion.
        grouping: Grouping::Fixed { groups: 1 },
        clusters: Some(2),
        duration_s: Some(480.0),
        candidates: 200,
        ..BuildOptions::default()
    };
    let r = build(&pop, &o).unwrap();
    let note = r.notes.iter().find(|n| n.starts_with("k-means")).unwrap();
    assert!(note.contains("2 clusters"), "{note}");
    assert!(note.contains("50.0 % of the time"), "{note}");
    for c in &r.ranked {
        let (mut s, mut f) = (0.0, 0.0);
        for &k in &c.microtrips {
            let m = &r.microtrips[k];
            if m.duration_s < 100.0 {
                s += m.duration_s;
            } else {
                f += m.duration_s;
            }
        }
        let half = (s + f) / 2.0;
        assert!(
            (s - half).abs() <= 40.0 && (f - half).abs() <= 120.0,
            "{s} {f}"
        );
    }
}

/// Higher orders: more (sparse) states, walks that still end at rest near the target, and the
/// same walk for the same seed.
#[test]
fn markov_orders_two_and_three_walk_to_rest_with_more_states() {
    let pop = [
        Cycle::load("kathmandu").unwrap(),
        Cycle::load("udds").unwrap(),
    ];
    let mut states = Vec::new();
    for order in 1..=3 {
        let o = BuildOptions {
            method: Method::Markov,
            duration_s: Some(900.0),
            candidates: 200,
            markov: MarkovOptions {
                order,
                ..MarkovOptions::default()
            },
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        let d = r.cycle.duration_s();
        assert!((855.0..=945.0).contains(&d), "order {order}: {d}");
        assert_eq!(*r.cycle.speed_mps.last().unwrap(), 0.0);
        let info = r.markov.clone().unwrap();
        assert_eq!(info.options.order, order);
        // A state per distinct run of `order` samples: at most one per resampled sample
        // (kathmandu 1406 s and udds 1369 s at 1 s: under 2 777).
        assert!(info.states < 2_777, "{info:?}");
        states.push(info.states);
        assert_eq!(build(&pop, &o).unwrap().cycle, r.cycle);
    }
    assert!(states[0] < states[1] && states[1] < states[2], "{states:?}");
}

/// SAFD matching rejects walks whose SAFD difference is above the limit: the chosen walk is
/// under it, more walks are rejected than without it, and an unreachable limit is an error
/// that names it.
#[test]
fn markov_safd_matching_rejects_walks_over_the_limit() {
    let pop = [
        Cycle::load("kathmandu").unwrap(),
        Cycle::load("udds").unwrap(),
    ];
    let o = BuildOptions {
        method: Method::Markov,
        duration_s: Some(900.0),
        candidates: 300,
        ..BuildOptions::default()
    };
    let free = build(&pop, &o).unwrap();
    let safd = |r: &BuildResult| {
        r.assessment
            .rows
            .iter()
            .find(|x| x.param == Param::Safd)
            .unwrap()
            .deviation_pct
    };
    // Between the best walk's SAFD difference and the median walk's, so it bites.
    let limit = safd(&free) * 1.5;
    let matched = build(
        &pop,
        &BuildOptions {
            markov: MarkovOptions {
                max_safd_pct: Some(limit),
                ..MarkovOptions::default()
            },
            ..o.clone()
        },
    )
    .unwrap();
    assert!(matched.candidates_rejected > free.candidates_rejected);
    assert!(
        safd(&matched) <= limit * 1.02,
        "{} > {limit}",
        safd(&matched)
    );
    let m = build(
        &pop,
        &BuildOptions {
            markov: MarkovOptions {
                max_safd_pct: Some(0.001),
                ..MarkovOptions::default()
            },
            ..o
        },
    )
    .unwrap_err()
    .to_string();
    assert!(m.contains("SAFD difference under 0.001 %"), "{m}");
}

#[test]
fn bad_method_settings_are_named() {
    let pop = [Cycle::load("kathmandu").unwrap()];
    let err = |o: BuildOptions| build(&pop, &o).unwrap_err().to_string();
    let m = err(BuildOptions {
        method: Method::Markov,
        markov: MarkovOptions {
            order: 4,
            ..MarkovOptions::default()
        },
        ..BuildOptions::default()
    });
    assert!(m.contains("order is 4; expected 1 to 3"), "{m}");
    let m = err(BuildOptions {
        method: Method::Cluster,
        clusters: Some(0),
        ..BuildOptions::default()
    });
    assert!(m.contains("number of clusters is 0"), "{m}");
    let m = err(BuildOptions {
        method: Method::Local,
        starts: 0,
        ..BuildOptions::default()
    });
    assert!(m.contains("start from at least one"), "{m}");
}

/// `microtrips`, the old name of the random draw, still reads as it.
#[test]
fn microtrips_is_read_as_random() {
    let m: Method = serde_json::from_str("\"microtrips\"").unwrap();
    assert_eq!(m, Method::Random);
    let m: Method = serde_json::from_str("\"local\"").unwrap();
    assert_eq!(m, Method::Local);
}

/// A Markov walk's score in the search (its sums over the walk's slices, and with SAFD matching
/// the SAFD term from the matching's own sum) is the score of the walk as a cycle, assessed by
/// `stats` + `assess` like any cycle.
#[test]
fn a_markov_walk_scores_in_the_search_as_the_cycle_it_is() {
    let pop = [
        Cycle::load("kathmandu").unwrap(),
        Cycle::load("udds").unwrap(),
    ];
    for max_safd_pct in [None, Some(400.0)] {
        let o = BuildOptions {
            method: Method::Markov,
            duration_s: Some(1000.0),
            candidates: 300,
            seed: 3,
            markov: MarkovOptions {
                max_safd_pct,
                ..MarkovOptions::default()
            },
            ..BuildOptions::default()
        };
        let r = build(&pop, &o).unwrap();
        assert!(r.ranked.len() > 1, "{max_safd_pct:?}");
        for c in &r.ranked {
            assert!(
                (c.search_score - c.score).abs() < 1e-9,
                "{max_safd_pct:?}: {} against {}",
                c.search_score,
                c.score
            );
        }
    }
}
