//! hvrs-integrator: fixed-step integration of the hvrs suspension models. The default method is
//! the exact discretisation of each linear mode (stable for any step, also the stiff m_r → 0
//! case); RK4 is available and refused beyond its stability or accuracy limit. Stroke-limit
//! events are located inside the step; an optional audit accounts every joule exactly.
//!
//! Layout, by job: [`kernel`] (the step) over `lanes`; `modes` (the kernels of each mode and
//! duty slot, built lazily) with [`propagator`], `flow` and `damping`; `events` (stop
//! events located inside a step); `step` (what every loop does around the step); the loops:
//! [`Engine::run`] (any configuration), [`batch`] (passive, SIMD lanes), [`stops`]
//! (stroke-limited lanes, with `screen_lanes`, their event screen per instruction set), [`semiactive`] (interleaved PWM runs, their samples summed side by side by `group_sums`); results in [`metrics`] and
//! `accumulator` (a_w before a run's first mode change by `wk_basis`, the superposition of the
//! road's W_k unit responses); analyses [`lyapunov`] (with `weighted` for a_w, and `complex_lu` for the small complex solves), [`freq`], [`spectrum`],
//! [`dyno`], [`stability`]. The public surface is what the sweep engine, the CLI, Python and
//! the benchmarks use; the rest is private.
#![warn(missing_docs)]

mod accumulator;
pub mod batch;
pub mod comfort;
mod complex_lu;
mod covariance;
mod damping;
pub mod dyno;
mod engine;
mod error;
mod events;
mod flow;
pub mod freq;
mod group_sums;
pub mod kernel;
mod lanes;
mod levels;
pub mod lyapunov;
pub mod metrics;
mod modes;
mod pole_exp;
pub mod propagator;
mod run;
mod sample;
mod screen_lanes;
pub mod semiactive;
pub mod spectrum;
pub mod stability;
mod step;
pub mod stops;
mod weighted;
mod window;
mod wk_basis;
mod wk_lanes;
#[cfg(test)]
mod xorshift;

pub use engine::{simulate, Engine, LinearKernel, Recorder, RunReport, SliceRoad};
pub use error::{RecordError, SimError};
pub use events::MAX_EVENTS_PER_STEP;
pub use metrics::{EnergyAudit, Metric, MetricDef, Metrics, METRICS};
pub use sample::{Sample, SeriesDef, SERIES, SERIES_COLUMNS};
pub use window::window_fits;
pub use wk_basis::WkBasis;
