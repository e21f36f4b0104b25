//! hvrs-model: the physics of an energy-regenerative quarter-car suspension with a high-frequency
//! vibration reduction structure (HVRS), per `SPEC.md`: parameters and presets, the M, C, K
//! matrices of every mode, road inputs and semi-active controllers.
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

pub mod comfort;
pub mod config;
pub mod control;
pub mod error;
pub mod files;
pub mod fmt;
pub mod limits;
pub mod params;
pub mod plant;
pub mod presets;
pub mod raw;
pub mod road;
pub mod stiffness;
pub mod uses;
pub mod words;

pub use config::{Config, Kind, Method};
pub use error::ModelError;
pub use params::Param;
pub use plant::{Mode, ModeSystem, Plant};
pub use raw::RawConfig;
