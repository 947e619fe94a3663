//! The `--privacy` flags, shared by `ingest` and `run`.

use clap::{Args, ValueEnum};
use drivecycle_ingest::{Ends, Positions, PrivacyOptions, DEFAULT_GRID_M, DEFAULT_RADIUS_M};

/// What `--privacy` does with the positions it keeps.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PrivacyPositions {
    /// Keep them as measured (outside the zones).
    Keep,
    /// Remove every position: time, speed and altitude only.
    Drop,
    /// Move each to the centre of its cell of a `--privacy-grid-m` grid.
    Coarsen,
}

#[derive(Args)]
pub struct PrivacyArgs {
    /// Privacy: trim every segment to its first exit from a zone of --privacy-radius-m around
    /// where it begins and its last entry into one around where it ends, and remove positions
    /// inside those zones elsewhere; time and speed of the kept samples are unchanged. The
    /// report's `privacy` part says what was removed (seconds, metres, per segment).
    #[arg(long)]
    privacy: bool,
    /// Privacy zone radius, m (default: 500, see docs/ingest.md for the sources).
    #[arg(long, value_name = "METRES", default_value_t = DEFAULT_RADIUS_M, requires = "privacy")]
    privacy_radius_m: f64,
    /// Privacy: `trim` removes the ends inside the zones, samples and all; `mask` keeps their
    /// time and speed without position, so the trace's statistics do not change (trimming
    /// removes the slow driving and idling near home: +21 % mean speed on the DG-100 log).
    #[arg(long, value_enum, default_value = "trim", requires = "privacy")]
    privacy_ends: Ends,
    /// Privacy: keep, drop or coarsen the positions outside the zones.
    #[arg(long, value_enum, default_value = "keep", requires = "privacy")]
    privacy_positions: PrivacyPositions,
    /// Privacy: grid cell for `--privacy-positions coarsen`, m.
    #[arg(long, value_name = "METRES", default_value_t = DEFAULT_GRID_M, requires = "privacy")]
    privacy_grid_m: f64,
}

impl PrivacyArgs {
    /// The options the flags ask for, checked; `None` without `--privacy`.
    pub fn options(&self) -> anyhow::Result<Option<PrivacyOptions>> {
        if !self.privacy {
            return Ok(None);
        }
        let o = PrivacyOptions {
            radius_m: self.privacy_radius_m,
            ends: self.privacy_ends,
            positions: match self.privacy_positions {
                PrivacyPositions::Keep => Positions::Keep,
                PrivacyPositions::Drop => Positions::Drop,
                PrivacyPositions::Coarsen => Positions::Coarsen {
                    grid_m: self.privacy_grid_m,
                },
            },
        };
        o.validate()?;
        Ok(Some(o))
    }
}
