//! Drive cycles: the time–speed trace type, the bundled standard cycles, their statistics,
//! micro-trips and speed groups, and the search for a representative cycle (micro-trip
//! candidates or a Markov chain) by the study's weighted-deviation criterion.
#![forbid(unsafe_code)]

pub mod assess;
pub mod build;
mod bundled;
mod cluster;
mod error;
pub mod fastsim;
mod local;
pub mod markov;
pub mod microtrip;
pub mod resample;
mod score;
pub mod screen;
mod snippet;
pub mod stats;
pub mod term;
mod trace;
pub mod validate;

pub use assess::{assess, deviation_pct, Assessment, ParamRow, WeightSettings, Weights};
pub use build::{
    build, build_counted, build_searched, checkpoints, compare, default_target_s, member_partial,
    reduce_partials, search_range, BuildOptions, BuildResult, Checkpoint, Gates, MemberPartial,
    Method, Ranked, SearchPart, Source, Warning, WarningKind, DEFAULT_TARGET_RANGE_S,
};
pub use bundled::{bundled, Bundled, BUNDLED};
pub use error::CycleError;
pub use markov::{MarkovInfo, MarkovOptions};
pub use microtrip::{
    join, split_microtrips, split_population, GroupInfo, Grouping, GroupingKind, GroupingSettings,
    Groups, MicroTrip,
};
pub use resample::resample;
pub use stats::{
    population_stats, stats, stats_each, CycleStats, Param, Safd, SafdBins, StatsOptions, Sums,
    Thresholds,
};
pub use term::{ExternalTerm, PerKm, TermRow};
pub use trace::{Cycle, KMH_PER_MPS};
