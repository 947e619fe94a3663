//! What the commands built on this crate print: `cycles`, `stats`, `microtrips`, `build`,
//! `compare`, `ingest` and `run`, each typed result as the text a person reads (and `run`'s
//! `--json`, which gathers figures from several results). Tables keep within 80 columns where
//! they can (names shortened, long labels and messages on lines of their own).

use std::fmt::{self, Write};
use std::path::Path;

use drivecycle_cycle::validate::Validation;
use drivecycle_cycle::{
    BuildResult, CycleStats, Groups, Method, Param, ParamRow, Source, StatsOptions, Weights,
    KMH_PER_MPS,
};

use crate::commands::{BuildReport, BundledCycle, CompareReport, MicrotripsReport};
use crate::ingest_job::Summary;
use crate::report::Rendered;
use crate::results::RunInfo;
use crate::{files, Done};

/// The text `f` writes; writing to a `String` cannot fail.
fn text(f: impl FnOnce(&mut String) -> fmt::Result) -> String {
    let mut s = String::new();
    let _ = f(&mut s);
    s
}

/// `stats`: the cycles side by side, then the thresholds and bins they were computed with.
pub fn stats(stats: &[CycleStats], o: &StatsOptions) -> String {
    text(|out| {
        stats_table(out, stats)?;
        writeln!(
            out,
            "\nidle < {} km/h; creep < {} km/h at |a| ≤ {} m/s²; stop ≥ {} s;\n\
         SAFD {} km/h × {} m/s² bins (--json for the values)",
            o.thresholds.idle_speed_kmh,
            o.thresholds.creep_speed_kmh,
            o.thresholds.accel_threshold_mps2,
            o.thresholds.min_stop_s,
            o.safd.speed_step_kmh,
            o.safd.accel_step_mps2
        )
    })
}

/// `microtrips`: each trace's micro-trips, the speed groups, and the thresholds.
pub fn microtrips(r: &MicrotripsReport) -> String {
    text(|out| {
        // Within 80 columns by design: each trace's name on a line of its own above its rows.
        let mut last: Option<&str> = None;
        for m in &r.microtrips {
            if last != Some(m.trace_name.as_str()) {
                writeln!(out, "{}", short(&m.trace_name, 78))?;
                writeln!(
                    out,
                    "  {:>3} {:>8} {:>8} {:>7} {:>8} {:>7} {:>7} {:>7} {:>5} usable",
                    "#",
                    "start_s",
                    "end_s",
                    "dur_s",
                    "dist_m",
                    "avg_kmh",
                    "max_kmh",
                    "idle_s",
                    "group",
                )?;
                last = Some(m.trace_name.as_str());
            }
            writeln!(
                out,
                "  {:>3} {:>8.1} {:>8.1} {:>7.1} {:>8.1} {:>7.2} {:>7.2} {:>7.1} {:>5} {}",
                m.index,
                m.start_s,
                m.end_s,
                m.duration_s,
                m.distance_m,
                m.avg_speed_mps * KMH_PER_MPS,
                m.max_speed_mps * KMH_PER_MPS,
                m.idle_s,
                m.group,
                if m.usable() {
                    "yes"
                } else if !m.starts_at_rest {
                    "no: starts"
                } else {
                    "no: ends"
                }
            )?;
        }
        writeln!(out)?;
        groups(out, &r.groups)?;
        writeln!(
            out,
            "\n{} micro-trips in {} trace(s); stop = below {} km/h for ≥ {} s;\n\
         a micro-trip exceeds {} km/h",
            r.microtrips.len(),
            r.traces,
            r.thresholds.idle_speed_kmh,
            r.thresholds.min_stop_s,
            r.thresholds.creep_speed_kmh
        )
    })
}

/// `build`: the population, the search, the chosen cycle (written to `output`), the groups,
/// the assessment, the ranked candidates, notes and warnings, then the validation.
pub fn build(report: &BuildReport, output: &Path) -> String {
    text(|out| {
        build_lines(out, report, output)?;
        validation(out, &report.result, &report.validation)
    })
}

/// `compare`: every statistic of each cycle against the population, with deviations and the
/// score under `weights`; without a population, the cycles' statistics side by side.
pub fn compare(r: &CompareReport, weights: &Weights) -> String {
    text(|out| {
        let Some(pop) = &r.population else {
            return stats_table(out, &r.cycles);
        };
        let w = 20;
        write!(
            out,
            "{:<24} {:>12} {:>6}",
            "parameter", "population", "weight"
        )?;
        for s in &r.cycles {
            let name = short(&s.name, w);
            write!(out, " {name:>w$}")?;
        }
        writeln!(out)?;
        for (i, p) in Param::ALL.into_iter().enumerate() {
            let (label, pv) = p.display(pop.value(p));
            let pv = if p.is_distribution() {
                "-".into()
            } else {
                format!("{pv:.3}")
            };
            write!(out, "{label:<24} {pv:>12} {:>6}", weights.get(p))?;
            for asm in &r.assessments {
                let row = &asm.rows[i];
                let (_, cv) = p.display(row.candidate);
                let cell = if p.is_distribution() {
                    format!("{cv:.2}")
                } else {
                    format!("{cv:.3} ({:+.1}%)", row.deviation_pct)
                };
                write!(out, " {cell:>w$}")?;
            }
            writeln!(out)?;
        }
        write!(out, "{:<24} {:>12} {:>6}", "score_%", "", "")?;
        for asm in &r.assessments {
            write!(out, " {:>w$.2}", asm.score)?;
        }
        writeln!(out)?;
        writeln!(
            out,
            "\npopulation: {} trace(s), {:.0} s, {:.3} km; score = Σ weight × |deviation|",
            r.population_traces,
            pop.duration_s,
            pop.distance_m / 1000.0
        )
    })
}

/// `cycles`: a row per bundled cycle, its source wrapped under it so the table stays within
/// 80 columns.
pub fn bundled_cycles(rows: &[BundledCycle]) -> String {
    text(|out| {
        writeln!(
            out,
            "{:<13} {:>7} {:>6} {:>10} {:>11} {:>8} {:>8}",
            "name", "samples", "step_s", "duration_s", "distance_km", "avg_kmh", "max_kmh"
        )?;
        for r in rows {
            writeln!(
                out,
                "{:<13} {:>7} {:>6} {:>10} {:>11.3} {:>8.2} {:>8.2}",
                r.name,
                r.samples,
                r.step_s,
                r.duration_s,
                r.distance_km,
                r.avg_speed_kmh,
                r.max_speed_kmh,
            )?;
            wrap(out, r.source, "  ")?;
        }
        Ok(())
    })
}

/// `ingest`: a row per trace written, what failed, and the counts.
pub fn ingest(s: &Summary) -> String {
    text(|out| ingest_lines(out, s))
}

/// `run`: the population, the cycle, the vehicle on it, and the report written under `output`
/// in `seconds`.
pub fn run(output: &Path, done: &Done, info: &RunInfo, charts: usize, seconds: f64) -> String {
    text(|out| run_lines(out, output, done, info, charts, seconds))
}

/// A cycle's name for a table column: the file stem of a path (and `#K` for its segment K), at
/// most `w` characters (the end).
fn short(name: &str, w: usize) -> String {
    if let Some((file, seg)) = name.rsplit_once(" segment ") {
        if seg.parse::<u32>().is_ok() {
            let s = format!("#{seg}");
            return format!("{}{s}", short(file, w.saturating_sub(s.len())));
        }
    }
    let p = Path::new(name);
    let n = if name.contains(std::path::MAIN_SEPARATOR) || p.extension().is_some() {
        p.file_stem()
            .map_or(name.to_string(), |s| s.to_string_lossy().into_owned())
    } else {
        name.to_string()
    };
    let k = n.chars().count();
    n.chars().skip(k.saturating_sub(w)).collect()
}

/// Seconds as `M:SS.s`.
fn min_sec(s: f64) -> String {
    let m = (s / 60.0).floor();
    format!("{}:{:04.1}", m as i64, s - m * 60.0)
}

/// Every statistic a row, each cycle a column (as wide as its shortened name, 10 to 28).
fn stats_table(out: &mut String, stats: &[CycleStats]) -> fmt::Result {
    let w = stats
        .iter()
        .map(|s| short(&s.name, 28).chars().count())
        .max()
        .unwrap_or(0)
        .clamp(10, 28);
    write!(out, "{:<24}", "statistic")?;
    for s in stats {
        let name = short(&s.name, w);
        write!(out, " {name:>w$}")?;
    }
    writeln!(out)?;
    let row = |out: &mut String, label: &str, f: &dyn Fn(&CycleStats) -> String| {
        write!(out, "{label:<24}")?;
        for s in stats {
            write!(out, " {:>w$}", f(s))?;
        }
        writeln!(out)
    };
    row(out, "samples", &|s| s.samples.to_string())?;
    row(out, "step_s", &|s| {
        if (s.step_max_s - s.step_min_s).abs() < 1e-9 {
            format!("{}", s.step_min_s)
        } else {
            format!("{:.3}–{:.3}", s.step_min_s, s.step_max_s)
        }
    })?;
    row(out, "duration_s", &|s| format!("{:.1}", s.duration_s))?;
    row(out, "duration_min:s", &|s| min_sec(s.duration_s))?;
    row(out, "distance_km", &|s| {
        format!("{:.3}", s.distance_m / 1000.0)
    })?;
    for p in Param::ALL {
        if p.is_distribution() {
            continue;
        }
        let (label, _) = p.display(0.0);
        let digits = if p.unit() == "m/s²" { 3 } else { 2 };
        row(out, &label, &|s| {
            format!("{:.digits$}", p.display(s.value(p)).1)
        })?;
    }
    row(out, "stops", &|s| s.stops.to_string())?;
    row(out, "microtrips", &|s| s.microtrips.to_string())?;
    row(out, "safd_bins", &|s| {
        format!("{}x{}", s.safd.speed_bins, s.safd.accel_bins)
    })?;
    Ok(())
}

/// The speed groups, a row each.
fn groups(out: &mut String, g: &Groups) -> fmt::Result {
    writeln!(
        out,
        "{:>5} {:>9} {:>9} {:>10} {:>6} {:>9} {:>8}",
        "group", "from_kmh", "to_kmh", "microtrips", "usable", "time_s", "time_pct"
    )?;
    for gi in &g.groups {
        writeln!(
            out,
            "{:>5} {:>9.2} {:>9.2} {:>10} {:>6} {:>9.1} {:>8.2}",
            gi.group, gi.lo_kmh, gi.hi_kmh, gi.microtrips, gi.usable, gi.duration_s, gi.time_pct
        )?;
    }
    Ok(())
}

/// Each parameter of the chosen cycle against the population, deviation and weight.
fn assessment_rows(out: &mut String, rows: &[ParamRow]) -> fmt::Result {
    writeln!(
        out,
        "{:<24} {:>12} {:>12} {:>12} {:>7} {:>11}",
        "parameter", "population", "chosen", "deviation_%", "weight", "weighted_%"
    )?;
    for r in rows {
        let (label, pop) = r.param.display(r.population);
        let (_, cand) = r.param.display(r.candidate);
        let pop = if r.param.is_distribution() {
            "-".to_string()
        } else {
            format!("{pop:.3}")
        };
        writeln!(
            out,
            "{:<24} {:>12} {:>12.3} {:>12.2} {:>7} {:>11.2}",
            label, pop, cand, r.deviation_pct, r.weight, r.weighted_pct
        )?;
    }
    Ok(())
}

/// The external term, the convergence and the validation, a line each.
fn validation(out: &mut String, r: &BuildResult, v: &Validation) -> fmt::Result {
    if let Some(e) = &r.external {
        writeln!(
            out,
            "{}: chosen {:.2} {} vs population {:.2} ({:+.2} %, weight {}, {} candidates evaluated)",
            e.name,
            e.candidate,
            e.unit,
            e.population,
            e.deviation_pct,
            e.weight,
            e.candidates_evaluated
        )?;
    }
    if !r.convergence.is_empty() {
        let cells: Vec<String> = r
            .convergence
            .iter()
            .map(|c| {
                c.best_search_score.map_or_else(
                    || format!("{}: -", c.candidates),
                    |s| format!("{}: {s:.2}", c.candidates),
                )
            })
            .collect();
        writeln!(
            out,
            "convergence (candidates: best search score %): {}",
            cells.join(", ")
        )?;
    }
    if let Some(h) = &v.holdout {
        writeln!(
            out,
            "hold-out {:.0} % ({} of {} traces held out, split seed {}): score {:.2} % on the {} built on, {:.2} % on the held-out",
            h.holdout_pct,
            h.held_out_traces.len(),
            h.held_out_traces.len() + h.build_traces.len(),
            h.split_seed,
            h.build_score,
            h.build_traces.len(),
            h.holdout_score
        )?;
        if let (Some(b), Some(o)) = (&h.build_external, &h.holdout_external) {
            writeln!(
                out,
                "hold-out {}: {:+.2} % against the built-on traces, {:+.2} % against the held-out",
                b.name, b.deviation_pct, o.deviation_pct
            )?;
        }
    }
    if let Some(s) = &v.seeds {
        writeln!(
            out,
            "{} seeds: score median {:.2} %, min {:.2}, max {:.2}, IQR {:.2} (q1 {:.2}, q3 {:.2}); the cycle is seed {}'s",
            s.seeds.len(),
            s.median,
            s.min,
            s.max,
            s.iqr,
            s.q1,
            s.q3,
            s.chosen_seed
        )?;
    }
    Ok(())
}

/// Micro-trip `k` of the population as `TRACE#INDEX`.
fn trip_label(r: &BuildResult, k: usize) -> String {
    r.microtrips.get(k).map_or_else(
        || format!("?{k}"),
        |m| {
            let name = Path::new(&m.trace_name)
                .file_stem()
                .map_or(m.trace_name.clone(), |s| s.to_string_lossy().into_owned());
            format!("{name}#{}", m.index)
        },
    )
}

/// `build`'s report up to its validation.
fn build_lines(out: &mut String, report: &BuildReport, output: &Path) -> fmt::Result {
    let r = &report.result;
    let usable = r.microtrips.iter().filter(|m| m.usable()).count();
    writeln!(
        out,
        "population: {} trace(s), {} ({:.0} s), {:.3} km; {} micro-trips ({} usable) in {} groups",
        report.population.len(),
        min_sec(r.population.duration_s),
        r.population.duration_s,
        r.population.distance_m / 1000.0,
        r.microtrips.len(),
        usable,
        r.groups.groups.len()
    )?;
    writeln!(
        out,
        "target: {:.0} s ±{:.0} %; {} {} candidates (seed {}), {} outside the tolerance; method {}{}",
        r.target_duration_s,
        r.tolerance * 100.0,
        r.candidates_generated,
        match r.method {
            Method::Markov => "Markov-chain",
            _ => "micro-trip",
        },
        r.seed,
        r.candidates_rejected,
        r.method.name(),
        if r.evaluations > 0 {
            format!(", then {} moves scored", r.evaluations)
        } else {
            String::new()
        }
    )?;
    if let Some(m) = &r.markov {
        writeln!(
            out,
            "markov chain: {} states, {} transitions; idle {:.1} % in the walks vs {:.1} % observed \
             ({:.1} % stationary), mean speed {:.2} vs {:.2} km/h ({:.2} stationary)",
            m.states,
            m.transitions,
            m.walk_idle_pct,
            m.observed_idle_pct,
            m.stationary_idle_pct,
            m.walk_mean_speed_kmh,
            m.observed_mean_speed_kmh,
            m.stationary_mean_speed_kmh
        )?;
    }
    writeln!(
        out,
        "chosen: {} s, {:.3} km, score {:.2} % → {}\n",
        r.chosen.duration_s,
        r.chosen.distance_m / 1000.0,
        r.assessment.score,
        output.display()
    )?;
    groups(out, &r.groups)?;
    writeln!(out)?;
    assessment_rows(out, &r.assessment.rows)?;
    writeln!(out, "{:<24} {:>58.2}\n", "score", r.assessment.score)?;
    writeln!(
        out,
        "{:>4} {:<18} {:>9} {:>9} {:>10} {:>11}  micro-trips",
        "rank", "candidate", "score_%", "search_%", "duration_s", "distance_km"
    )?;
    for c in &r.ranked {
        let who = match &c.source {
            Source::Generated { index } => format!("#{index}"),
            Source::Offered { name } => format!("offered {name}"),
            _ => "?".into(),
        };
        let trips: Vec<String> = c.microtrips.iter().map(|&k| trip_label(r, k)).collect();
        writeln!(
            out,
            "{:>4} {:<18} {:>9.2} {:>9.2} {:>10.1} {:>11.3}  {}",
            c.rank,
            who,
            c.score,
            c.search_score,
            c.duration_s,
            c.distance_m / 1000.0,
            trips.join(" ")
        )?;
    }
    for n in &r.notes {
        writeln!(out, "note: {n}")?;
    }
    for w in &r.warnings {
        writeln!(out, "warning: {}", w.message)?;
    }
    Ok(())
}

/// `report`'s line: the page and the charts drawn into the results directory `dir`.
pub fn report(dir: &Path, r: &Rendered) -> String {
    format!(
        "wrote {} and {} charts in {}\n",
        dir.join(files::REPORT_HTML).display(),
        r.charts.len(),
        dir.join(files::CHARTS_DIR).display()
    )
}

/// `report --json`: the page, the charts folder, the number of charts and every file written.
pub fn report_json(dir: &Path, r: &Rendered) -> serde_json::Value {
    serde_json::json!({
        "report": dir.join(files::REPORT_HTML).display().to_string(),
        "charts_dir": dir.join(files::CHARTS_DIR).display().to_string(),
        "charts": r.charts.len(),
        "files": r.files.iter().map(|f| f.path.clone()).collect::<Vec<_>>(),
    })
}

/// `run --json`: the figures of [`run`]'s text in SI-named keys, and the whole simulation
/// summary.
pub fn run_json(
    output: &Path,
    done: &Done,
    info: &RunInfo,
    charts: usize,
    seconds: f64,
) -> serde_json::Value {
    let built = &done.built.result;
    let cycle = &done.built.cycle;
    serde_json::json!({
        "output": output.display().to_string(),
        "report": output.join(files::REPORT_HTML).display().to_string(),
        "files": info.files.len(),
        "charts": charts,
        "seconds": seconds,
        "population": {
            "traces": done.population.members.len(),
            "distance_m": built.population.distance_m,
            "duration_s": built.population.duration_s,
            "microtrips": built.microtrips.len(),
            "groups": built.groups.groups.len(),
        },
        "cycle": {
            "duration_s": cycle.duration_s(),
            "distance_m": cycle.distance_m(),
            "avg_speed_kmh": built.chosen.avg_speed_mps * KMH_PER_MPS,
            "deviation_pct": built.assessment.score,
            "candidates": built.candidates_generated,
        },
        "vehicle": done.results.vehicle.name,
        "recommended_gear": done.results.analysis.recommendation.gear,
        "simulation": done.results.summary,
        "warnings": built.warnings.iter().map(|w| w.message.clone()).collect::<Vec<_>>(),
        "failed": done
            .ingested
            .failed()
            .map(|i| serde_json::json!({"input": i.path, "error": i.error}))
            .collect::<Vec<_>>(),
    })
}

/// The label column of `ingest`'s summary; the figures take the other 66 of 80 columns.
const LABEL_W: usize = 14;

/// `ingest`'s summary as a table that fits 80 columns: a label longer than its column gets a line of
/// its own above the figures, the output path goes on the line below them, and messages wrap.
fn ingest_lines(out: &mut String, s: &Summary) -> fmt::Result {
    if !s.written.is_empty() {
        writeln!(
            out,
            "{:<LABEL_W$} {:>7} {:>7} {:>4} {:>6} {:>7} {:>7} {:>7} {:>6} {:>6}",
            "input",
            "fixes",
            "dropped",
            "segs",
            "splits",
            "samples",
            "dist_km",
            "max_kmh",
            "filled",
            "capped"
        )?;
    }
    for w in &s.written {
        let name = Path::new(&w.input)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| w.input.clone());
        let label = if w.part.is_empty() {
            name
        } else {
            format!("{name} {}", w.part)
        };
        let label = if label.chars().count() > LABEL_W {
            wrap(out, &label, "")?;
            String::new()
        } else {
            label
        };
        writeln!(
            out,
            "{:<LABEL_W$} {:>7} {:>7} {:>4} {:>6} {:>7} {:>7.2} {:>7.1} {:>5.1}% {:>6}",
            label,
            w.fixes_read,
            w.fixes_dropped,
            w.segments,
            w.gaps_split,
            w.samples,
            w.distance_km,
            w.max_speed_kmh,
            100.0 * w.filled_share,
            w.speeds_capped,
        )?;
        wrap(out, &format!("→ {}", w.output), "  ")?;
        if let (Some(sec), Some(m)) = (w.privacy_removed_s, w.privacy_removed_m) {
            let line = format!(
                "privacy: {sec:.0} s and {:.2} km removed at the segments' ends",
                m / 1000.0
            );
            wrap(out, &line, "  ")?;
        }
    }
    for f in &s.skipped_tracks {
        wrap(out, &format!("skipped: {}", f.error), "")?;
    }
    for f in &s.failed {
        wrap(out, &format!("FAILED: {}", f.error), "")?;
    }
    for f in &s.write_failed {
        wrap(out, &format!("NOT WRITTEN: {}: {}", f.input, f.error), "")?;
    }
    writeln!(
        out,
        "{} files: {} ok, {} failed; {} traces written",
        s.files,
        s.files_ok,
        s.files_failed,
        s.written.len()
    )?;
    if !s.write_failed.is_empty() {
        writeln!(out, "{} traces could not be written", s.write_failed.len())?;
    }
    Ok(())
}

/// Writes `text` after `indent` in lines of at most 80 columns: broken at spaces where it can,
/// inside a word (a long path) where it must; continuation lines are indented two more.
fn wrap(out: &mut String, text: &str, indent: &str) -> fmt::Result {
    const WIDTH: usize = 80;
    let mut first = true;
    let mut rest: Vec<char> = text.chars().collect();
    loop {
        let lead = if first {
            indent.to_string()
        } else {
            format!("{indent}  ")
        };
        let room = WIDTH.saturating_sub(lead.chars().count()).max(20);
        if rest.len() <= room {
            let line: String = rest.iter().collect();
            return writeln!(out, "{lead}{line}");
        }
        let cut = rest
            .get(..=room)
            .and_then(|w| w.iter().rposition(|&c| c == ' '))
            .filter(|&k| k > 0)
            .unwrap_or(room);
        let line: String = rest.drain(..cut).collect();
        writeln!(out, "{lead}{}", line.trim_end())?;
        while rest.first() == Some(&' ') {
            rest.remove(0);
        }
        first = false;
    }
}

/// `run`'s summary, a labelled line each.
fn run_lines(
    out: &mut String,
    output: &Path,
    done: &Done,
    info: &RunInfo,
    charts: usize,
    seconds: f64,
) -> fmt::Result {
    let built = &done.built.result;
    let cycle = &done.built.cycle;
    let s = &done.results.summary;
    let gear = done
        .results
        .analysis
        .recommendation
        .gear
        .map_or_else(|| "none".to_string(), |g| g.to_string());
    let range = |x: Option<f64>| x.map_or_else(|| "–".to_string(), |x| format!("{x:.1}"));
    writeln!(
        out,
        "population   {} trace(s), {:.2} km, {:.1} min, {} micro-trips in {} groups",
        done.population.members.len(),
        built.population.distance_m / 1000.0,
        built.population.duration_s / 60.0,
        built.microtrips.len(),
        built.groups.groups.len()
    )?;
    writeln!(
        out,
        "cycle        {:.0} s, {:.3} km, avg {:.1} km/h, weighted deviation {:.2} % (best of {})",
        cycle.duration_s(),
        cycle.distance_m() / 1000.0,
        built.chosen.avg_speed_mps * KMH_PER_MPS,
        built.assessment.score,
        built.candidates_generated
    )?;
    writeln!(
        out,
        "vehicle      {} (gear {}, regen {:.0} %)",
        done.results.vehicle.name,
        s.gear,
        s.regen_share * 100.0
    )?;
    writeln!(
        out,
        "energy       {:.1} Wh/km, {:.3} kWh net, {:.3} kWh regenerated",
        s.wh_per_km, s.energy.battery_net_kwh, s.energy.regen_kwh
    )?;
    writeln!(
        out,
        "battery      SoC {:.1} → {:.2} %, max {:.1} A discharge, {:.1} A regen",
        s.soc_start_pct, s.soc_final_pct, s.max_discharge_current_a, s.max_regen_current_a
    )?;
    writeln!(
        out,
        "motor        max {:.1} N·m, peak {:.1} kW; recommended gear: {gear}",
        s.max_torque_nm, s.peak_motor_power_kw
    )?;
    writeln!(
        out,
        "range        {} km (SoC method), {} km (usable energy)",
        range(s.range_soc_km),
        range(s.range_energy_km)
    )?;
    for w in &built.warnings {
        writeln!(out, "warning      {}", w.message)?;
    }
    for i in done.ingested.failed() {
        writeln!(
            out,
            "failed       {}: {}",
            i.path,
            i.error.as_deref().unwrap_or("")
        )?;
    }
    writeln!(
        out,
        "wrote        {} ({} files, {} charts) in {:.2} s",
        output.join(files::REPORT_HTML).display(),
        info.files.len(),
        charts,
        seconds
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{min_sec, short, wrap};

    #[test]
    fn a_segment_of_a_trace_file_is_its_stem_and_number_cut_from_the_front() {
        assert_eq!(
            short("traces/d01-mon-peak.csv segment 2", 28),
            "d01-mon-peak#2"
        );
        assert_eq!(short("traces/d01-mon-peak.csv segment 2", 8), "n-peak#2");
        // A bundled name stays as it is.
        assert_eq!(short("kathmandu", 28), "kathmandu");
    }

    #[test]
    fn minutes_and_seconds_keep_a_tenth() {
        assert_eq!(min_sec(75.25), "1:15.2");
        assert_eq!(min_sec(2775.0), "46:15.0");
    }

    #[test]
    fn a_long_path_wraps_inside_the_word_within_80_columns() {
        let path = format!("/{}", "a".repeat(150));
        let mut out = String::new();
        wrap(&mut out, &path, "  ").unwrap();
        let lines: Vec<&str> = out.lines().collect();
        assert!(
            lines.len() == 2 && lines.iter().all(|l| l.chars().count() <= 80),
            "{out}"
        );
        assert!(lines[0].starts_with("  /a") && lines[1].starts_with("    a"));
        let joined: String = lines.iter().map(|l| l.trim_start()).collect();
        assert_eq!(joined, path);
    }
}
