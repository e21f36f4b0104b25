//! The integrator layer's error type.

use hvrs_model::ModelError;

/// What a recorder returns when it cannot take a sample.
pub type RecordError = Box<dyn std::error::Error + Send + Sync>;

/// Why a run could not be carried out or did not finish.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    /// The configuration was invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An explicit step too large for the fastest mode.
    #[error(
        "sim.dt = {} s is beyond the RK4 stability limit {limit:.4e} s of this configuration (fastest mode λ = {lambda} 1/s, {mode} mode); use method = exact, stable for every step, or dt ≤ {limit:.4e} s",
        hvrs_model::fmt::num(*dt)
    )]
    UnstableStep {
        /// Step asked for, s.
        dt: f64,
        /// Largest stable RK4 step, s.
        limit: f64,
        /// The eigenvalue that limits it.
        lambda: String,
        /// Mode where it occurs.
        mode: String,
    },
    /// An explicit step that is stable but misrepresents a mode's transition.
    #[error(
        "sim.dt = {} s is beyond the RK4 accuracy limit {limit:.4e} s of this configuration: its step is off the exact transition of the {mode} mode (λ = {lambda} 1/s) by {error:.3e}, more than {}; use method = exact, exact at every step, or dt ≤ {limit:.4e} s{}",
        hvrs_model::fmt::num(*dt), crate::stability::RK4_STEP_ERROR,
        if mode.contains("W_k") { " (or comfort = false: the vehicle's own modes may allow the step)" } else { "" }
    )]
    InaccurateStep {
        /// Step asked for, s.
        dt: f64,
        /// Longest RK4 step within the accuracy limit, s.
        limit: f64,
        /// The eigenvalue that limits it.
        lambda: String,
        /// Mode where it occurs.
        mode: String,
        /// |R(λ dt) − e^{λ dt}| at the step asked for.
        error: f64,
    },
    /// A mode with events rings too fast for them to be checked within the step.
    #[error(
        "sim.dt = {} s is too long to follow the {mode} mode, which rings at {hz:.4e} Hz: its contacts would be checked more than 65536 times per step; use dt ≤ {limit:.3e} s",
        hvrs_model::fmt::num(*dt)
    )]
    TooFastForStep {
        /// Step asked for, s.
        dt: f64,
        /// Longest step that would do, s, rounded down to four significant digits.
        limit: f64,
        /// The mode's fastest oscillation, Hz.
        hz: f64,
        /// Mode where it occurs.
        mode: String,
    },
    /// A mode of a configuration with events rings too fast for the samples to read its peaks
    /// and RMS: each contact would be seen at a random phase of its ringing.
    #[error(
        "sim.dt = {} s samples the {mode} mode, which rings at {} Hz, {angle:.3} rad per step: its peaks and RMS would be read at random phases of its ringing; use dt ≤ {limit:.3e} s (at most {} rad per step){}",
        hvrs_model::fmt::num(*dt), hvrs_model::fmt::bound(*hz, 4, false), crate::stability::SAMPLE_ANGLE, softer_spring(mode)
    )]
    UnsampledRinging {
        /// Step asked for, s.
        dt: f64,
        /// Longest step that samples the ringing finely enough, s, rounded down to four
        /// significant digits.
        limit: f64,
        /// The mode's fastest ringing |Im λ|/2π, Hz.
        hz: f64,
        /// |Im λ|·dt, rad.
        angle: f64,
        /// Mode where it occurs.
        mode: String,
    },
    /// The state became non-finite or absurdly large.
    #[error("diverged at t = {} s: the state is no longer finite (|x| > 1e6)", hvrs_model::fmt::num(*t))]
    Diverged {
        /// Time of detection, s.
        t: f64,
    },
    /// A metric of a run came out infinite, or NaN where it is measured, though the state
    /// stayed finite: its sums overflowed or a filter step was unstable.
    #[error("{metric} came out {value} by t = {} s though the state stayed finite (a sum overflowed or a filter's step was unstable): no metric of this run can be trusted", hvrs_model::fmt::num(*t))]
    NotFinite {
        /// The metric's name.
        metric: &'static str,
        /// Its value (infinite or NaN).
        value: f64,
        /// End of the run, s.
        t: f64,
    },
    /// The linear system has no stationary statistics (a growing or undamped mode).
    #[error("{reason}")]
    Unstable {
        /// Which mode, in words.
        reason: String,
    },
    /// A stationary solution that cannot be trusted to the digits reported.
    #[error("{reason}")]
    IllConditioned {
        /// What check failed, with the numbers.
        reason: String,
    },
    /// Too many stop events inside one step.
    #[error("stroke-limit chattering at t = {} s: more than {count} end-stop events in one step; use a compliant end stop or a smaller dt", hvrs_model::fmt::num(*t))]
    Chatter {
        /// Time, s.
        t: f64,
        /// Events counted.
        count: u32,
    },
    /// The recorder a run writes its time series to failed (a full disk, a closed pipe).
    #[error("{0}")]
    Record(std::sync::Arc<dyn std::error::Error + Send + Sync>),
    /// A broken invariant of the engine: a bug, not a property of the input.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// The spring that sets a stop mode's ringing, as a hint for [`SimError::UnsampledRinging`].
fn softer_spring(mode: &str) -> &'static str {
    if mode.starts_with("contact-") {
        " or a softer hvrs.k_stop"
    } else if mode.contains("bump-") {
        " or a softer vehicle.k_bump"
    } else {
        ""
    }
}
