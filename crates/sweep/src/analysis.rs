//! What each configuration of a sweep gets: a time-domain run, the exact stationary RMS, or
//! both (shared by specs, objectives and optimisation problems).

use serde::{Deserialize, Serialize};

/// What each configuration gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Analysis {
    /// Time-domain run (every configuration kind).
    #[default]
    Time,
    /// Exact stationary RMS of the linear (free, passive) system: microseconds each.
    Stationary,
    /// Both.
    Both,
}
