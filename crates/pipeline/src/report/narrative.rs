//! The report's plain-language parts: where the data came from, how far the cycle can be
//! trusted to represent it, and what the results mean for the vehicle. Every number is one the
//! run already has; nothing here is computed anew but ratios of them.

use drivecycle_report::html::{Block, Section};

use super::{f, opt};
use crate::results::RunResults;

/// How the bundled demo fleet was made (`crates/ingest/examples/make_demo_fleet/`).
const DEMO_MADE: &str = "The input is the bundled demo fleet, and it is synthetic: ten made-up \
drives, not recordings. The project's own writers made them (crates/ingest/examples/make_demo_fleet, \
seed 20260614, described in data/README.md): each drive is the study's Kathmandu drive cycle \
(its Appendix B) cut into its micro-trips, drawn again at random and stretched for that drive's \
traffic (heavy, moderate or light; slower speeds and longer stops in heavy traffic) until it \
covers a plausible route from Tinkune to Bhaktapur, then logged at 1 Hz with seeded GPS noise on \
different days and at different times as PX4 ULog, GPX and GPS CSV files. Some carry the faults \
real loggers have, for the cleaner to deal with: a cold start without a fix, a GPS dropout, a \
position jump, a log cut short, duplicated rows, a log switched on mid-drive. It shows what the \
tool does; its numbers say nothing about real traffic, and since the drives are made from the \
Kathmandu cycle, that cycle is close to them by construction.";

pub(super) fn data_source(r: &RunResults) -> Section {
    let mut blocks = Vec::new();
    if r.info.demo {
        blocks.push(Block::Note(DEMO_MADE.into()));
    }
    let ok: Vec<&str> = r
        .ingest
        .inputs
        .iter()
        .filter(|i| i.error.is_none())
        .map(|i| i.path.as_str())
        .collect();
    let failed = r.ingest.inputs.len() - ok.len();
    let traces: usize = r.ingest.inputs.iter().map(|i| i.traces.len()).sum();
    blocks.push(Block::Paragraph(format!(
        "{} input file(s) read ({}), giving {} clean trace(s){}; {} trace(s) set aside as not \
         road driving. The ingest section lists every fix the cleaner dropped and why.",
        ok.len(),
        ok.join(", "),
        traces,
        if failed > 0 {
            format!("; {failed} input(s) could not be read")
        } else {
            String::new()
        },
        r.build.set_aside.len()
    )));
    Section {
        id: "data".into(),
        heading: "Where the data came from".into(),
        blocks,
    }
}

pub(super) fn representativeness(r: &RunResults) -> Section {
    let b = &r.build;
    let n = b.population.traces.len();
    let mut blocks = vec![Block::Paragraph(format!(
        "The population is {n} trace(s), {} km and {} min of driving, cut into {} micro-trips \
         in {} speed groups. The built cycle's statistics deviate from the population's by a \
         weighted {} % (the best of {} candidates, seed {}).",
        f(b.population.distance_m / 1000.0, 2),
        f(b.population.duration_s / 60.0, 1),
        b.microtrips.len(),
        b.groups.len(),
        f(b.score, 2),
        b.candidates,
        b.seed
    ))];
    if n <= 1 {
        blocks.push(Block::Note(
            "The population is one trace, so the cycle is that trace's own micro-trips put in \
             another order. A small deviation then says only that the cycle matches this one \
             drive, not that it represents driving on the route: that needs many drives, on \
             different days and in different traffic."
                .into(),
        ));
    }
    let missing: Vec<String> = b
        .groups
        .iter()
        .filter(|g| {
            g.microtrips > 0 && !b.microtrips.iter().any(|m| m.group == g.group && m.chosen)
        })
        .map(|g| format!("{}–{} km/h", f(g.lo_kmh, 0), f(g.hi_kmh, 0)))
        .collect();
    blocks.push(if missing.is_empty() {
        Block::Paragraph(
            "Every speed group of the population has a micro-trip in the cycle.".into(),
        )
    } else {
        Block::Note(format!(
            "Speed groups with no micro-trip in the cycle: {}; the cycle does not show that \
             driving.",
            missing.join(", ")
        ))
    });
    blocks.push(Block::Paragraph(
        "This run assesses no hold-out traces and no spread over seeds: the deviation is for \
         the population the cycle was built from, at one seed."
            .into(),
    ));
    Section {
        id: "representative".into(),
        heading: "How representative the cycle is".into(),
        blocks,
    }
}

pub(super) fn vehicle(r: &RunResults) -> Section {
    let s = &r.summary;
    let m = &r.analysis.motor;
    let battery = &r.vehicle.battery;
    let mut blocks = Vec::new();
    // Range in the SoC window: the run's SoC-method range, from the start to the floor.
    blocks.push(Block::Paragraph(format!(
        "Range on this cycle: {} km using the state of charge from {} % down to the {} % floor \
         ({} Wh/km in gear {}, regeneration {} %); {} km by usable energy.",
        opt(s.range_soc_km, 1),
        f(s.soc_start_pct, 0),
        f(battery.soc_min_pct, 0),
        f(s.wh_per_km, 1),
        s.gear,
        f(s.regen_share * 100.0, 0),
        opt(s.range_energy_km, 1)
    )));
    // Each component's peak on the cycle as a share of its limit; the largest limits first.
    let mut uses = vec![
        ("motor torque", s.max_torque_nm, m.peak_torque_nm, "N·m"),
        ("motor power", s.peak_motor_power_kw, m.peak_power_kw, "kW"),
        ("motor speed", s.max_motor_speed_rpm, m.max_speed_rpm, "rpm"),
        (
            "battery discharge current",
            s.max_discharge_current_a,
            s.pack_max_discharge_current_a,
            "A",
        ),
        (
            "battery charge current",
            s.max_regen_current_a,
            s.pack_max_charge_current_a,
            "A",
        ),
    ];
    uses.retain(|u| u.2 > 0.0 && u.1.is_finite());
    uses.sort_by(|a, b| (b.1 / b.2).total_cmp(&(a.1 / a.2)));
    if let Some((what, peak, limit, unit)) = uses.first() {
        let rest: Vec<String> = uses
            .iter()
            .skip(1)
            .map(|u| format!("{} {} %", u.0, f(100.0 * u.1 / u.2, 0)))
            .collect();
        blocks.push(Block::Paragraph(format!(
            "The limiting component on this cycle is the {what}: its peak {} {unit} is {} % of \
             the {} {unit} it can give (then {}).",
            f(*peak, 1),
            f(100.0 * peak / limit, 0),
            f(*limit, 1),
            rest.join(", ")
        )));
    }
    blocks.push(Block::Paragraph(match r.analysis.recommendation.gear {
        Some(g) => format!(
            "Recommended gear: {g}. {}",
            r.analysis.recommendation.reason
        ),
        None => format!(
            "No gear keeps the motor inside its envelope on every cycle. {}",
            r.analysis.recommendation.reason
        ),
    }));
    // The battery for the study's 120 km design range (its section 4.5) at this cycle's
    // consumption: usable energy = range × Wh/km, nominal = usable over the SoC window.
    let window = (s.soc_start_pct - battery.soc_min_pct) / 100.0;
    if let (Some(range_km), true) = (s.range_energy_km, window > 0.0) {
        let usable_now = range_km * s.wh_per_km / 1000.0;
        let usable_120 = 120.0 * s.wh_per_km / 1000.0;
        blocks.push(Block::Paragraph(format!(
            "Battery: the pack gives {} kWh in its SoC window ({} → {} %). For the study's 120 km \
             design range at this cycle's {} Wh/km it would need {} kWh usable, {} kWh nominal \
             over the same window ({} the present pack); its peak current {} A is {} the \
             pack's {} A limit.",
            f(usable_now, 1),
            f(s.soc_start_pct, 0),
            f(battery.soc_min_pct, 0),
            f(s.wh_per_km, 1),
            f(usable_120, 1),
            f(usable_120 / window, 1),
            if usable_120 > usable_now * 1.005 {
                format!("{} ×", f(usable_120 / usable_now, 2))
            } else {
                "no more than".into()
            },
            f(s.max_discharge_current_a, 1),
            if s.max_discharge_current_a <= s.pack_max_discharge_current_a {
                "within"
            } else {
                "above"
            },
            f(s.pack_max_discharge_current_a, 0)
        )));
    }
    Section {
        id: "vehicle".into(),
        heading: "What this means for the vehicle".into(),
        blocks,
    }
}
