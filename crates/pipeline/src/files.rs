//! Names of everything a run writes, relative to its results folder.

/// What was run, on what, with which settings, and the manifest of every other file.
pub const RUN_JSON: &str = "run.json";
/// One entry per input file: its traces and cleaning reports, or why it failed.
pub const INGEST_JSON: &str = "ingest.json";
/// The clean traces, one CSV each.
pub const TRACES_DIR: &str = "traces";
/// The built drive cycle.
pub const CYCLE_CSV: &str = "cycle.csv";
/// The candidate search: groups, micro-trips, the chosen and the best candidates.
pub const BUILD_JSON: &str = "build.json";
/// Statistics of the population and the built cycle, with deviations.
pub const STATS_JSON: &str = "stats.json";
/// Quasi-static analysis per gear.
pub const ANALYSIS_JSON: &str = "analysis.json";
/// The vehicle the simulations used.
pub const VEHICLE_TOML: &str = "vehicle.toml";
/// Forward simulation of the built cycle: summary.
pub const SIM_SUMMARY_JSON: &str = "sim_summary.json";
/// Forward simulation of the built cycle: every step.
pub const SIM_STEPS_CSV: &str = "sim_steps.csv";
/// Summaries at the regeneration shares of the study's section 4.4.
pub const REGEN_JSON: &str = "regen.json";
/// State of charge and energy over time at each regeneration share.
pub const SIM_REGEN_CSV: &str = "sim_regen.csv";
/// Motor torque and power over time in each gear.
pub const SIM_GEARS_CSV: &str = "sim_gears.csv";
/// Sensitivity to mass and rolling coefficient.
pub const SWEEP_JSON: &str = "sweep.json";
/// The route, the cycle and the simulation for Foxglove.
pub const RUN_MCAP: &str = "run.mcap";
/// Charts, SVG (and PNG).
pub const CHARTS_DIR: &str = "charts";
/// The report.
pub const REPORT_HTML: &str = "report.html";

/// The files every run writes, whatever its inputs.
pub const FIXED: [&str; 15] = [
    RUN_JSON,
    INGEST_JSON,
    CYCLE_CSV,
    BUILD_JSON,
    STATS_JSON,
    ANALYSIS_JSON,
    VEHICLE_TOML,
    SIM_SUMMARY_JSON,
    SIM_STEPS_CSV,
    REGEN_JSON,
    SIM_REGEN_CSV,
    SIM_GEARS_CSV,
    SWEEP_JSON,
    RUN_MCAP,
    REPORT_HTML,
];

/// Whether the report draws this file (so `report` rewrites it rather than checking it).
pub fn is_rendered(rel: &str) -> bool {
    rel == REPORT_HTML || rel == RUN_MCAP || rel.starts_with("charts/")
}

/// What a file of a run holds, for the report's list of files.
pub fn describe(name: &str) -> &'static str {
    match name {
        RUN_JSON => "what was run, on what, with which settings",
        INGEST_JSON => "each input's traces and cleaning report (fixes kept and dropped, gaps)",
        CYCLE_CSV => "the built drive cycle (time_s, speed_kmh)",
        BUILD_JSON => "speed groups, micro-trips and the best candidates of the search",
        STATS_JSON => "statistics of the population and the cycle, with deviations",
        ANALYSIS_JSON => "quasi-static torque, power and energy per gear",
        VEHICLE_TOML => "the vehicle the simulations used",
        SIM_SUMMARY_JSON => "forward simulation summary",
        SIM_STEPS_CSV => "forward simulation, one row per step",
        REGEN_JSON => "simulation summaries at regeneration shares 0, 30, 50 and 80 %",
        SIM_REGEN_CSV => "state of charge and battery energy over time at each regeneration share",
        SIM_GEARS_CSV => "motor torque and power over time in each gear",
        SWEEP_JSON => "sensitivity to vehicle mass and rolling coefficient",
        RUN_MCAP => "the route, the cycle and the simulation's steps for Foxglove (MCAP)",
        REPORT_HTML => "this report",
        n if n.starts_with("traces/") => "a clean trace (time_s, speed_kmh, lat_deg, lon_deg, …)",
        n if n.starts_with("charts/") => "charts of this report, SVG and PNG",
        _ => "",
    }
}
