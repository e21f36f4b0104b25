//! hvrs-integrator: fixed-step integration of the hvrs suspension models. The default method is
//! the exact discretisation of each linear mode (stable for any step, also the stiff m_r → 0
//! case); RK4 is available and refused beyond its stability limit. Stroke-limit events are
//! located inside the step; an optional audit accounts every joule exactly.
#![warn(missing_docs)]

pub mod damping;
pub mod dyno;
pub mod engine;
pub mod error;
pub mod flow;
pub mod freq;
pub mod kernel;
pub mod lyapunov;
pub mod metrics;
pub mod propagator;
pub mod semiactive;
pub mod spectrum;
pub mod stability;
pub mod stops;

pub use engine::{simulate, Engine, LinearKernel, RunReport, Sample, SliceRoad, SERIES_COLUMNS};
pub use error::SimError;
pub use metrics::{EnergyAudit, Metrics};
