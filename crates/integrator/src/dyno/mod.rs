//! The damper test rig of Section 5.4: upper end fixed on a load cell, a sinusoidal displacement
//! x_l = A sin ωt at the lower end. Without HVRS the absorber (c_s ∥ m_r) is driven directly; with
//! HVRS through the node (m_h, k_h ∥ c_h). Without backlash the drive is rigid and the settled
//! cycle is the exact phasor solution ([`steady`]); an optional dead band δ in the rack and pinion
//! (gear backlash) lets the inertia m_r separate from its driver: a stiff, damped contact closes
//! it, the force oscillation the paper shows appears, and the rig runs RK4 at a step that
//! resolves every rate of the configuration ([`backlash`]).

mod backlash;
mod steady;

/// Rig and absorber parameters, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynoSpec {
    /// Damping c_s, N·s/m.
    pub c_s: f64,
    /// Equivalent inertial mass m_r, kg.
    pub m_r: f64,
    /// HVRS node mass (kg), stiffness (N/m), damping (N·s/m); None: without HVRS.
    pub hvrs: Option<(f64, f64, f64)>,
    /// Amplitude, m.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Total dead band of the rack and pinion, m (0: none, a rigid drive).
    pub backlash: f64,
    /// Contact stiffness closing the dead band, N/m.
    pub contact_stiffness: f64,
    /// Sampling interval of the recorded cycle, s (the RK4 step may be shorter).
    pub dt: f64,
    /// Fewest cycles run before the recorded one (backlash only, which then runs until a cycle
    /// repeats; the rigid rig is settled exactly).
    pub settle_cycles: u32,
}

/// Most samples a recorded cycle holds (0.05 Hz at 20 µs: 10⁶, 40 MB).
pub const MAX_SAMPLES: f64 = 2e6;
/// Most RK4 steps per cycle a backlash run takes (about 1 s per cycle here).
pub const MAX_STEPS_PER_CYCLE: f64 = 1e7;
/// Most RK4 steps a backlash run takes to settle, over all its cycles.
pub const MAX_TOTAL_STEPS: f64 = 4e7;
/// Most cycles a backlash run takes to settle.
pub const MAX_CYCLES: u32 = 2000;

/// Why a rig run is refused or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynoError {
    /// A mass so light that the motion it sets is too fast to step through a cycle.
    #[error(
        "{param} = {} kg is too light for the rig with backlash at {} Hz: {why}, which needs {steps:.3e} RK4 steps per cycle (at most {}); use {param} ≥ {min:.4e} kg",
        hvrs_model::fmt::num(*value),
        hvrs_model::fmt::num(*frequency),
        hvrs_model::fmt::num(MAX_STEPS_PER_CYCLE)
    )]
    TooLight {
        /// The parameter, dotted as in a configuration (`absorber.m_r`, `hvrs.m_h`).
        param: &'static str,
        /// Its value, kg.
        value: f64,
        /// The lightest value that runs, kg (rounded up).
        min: f64,
        /// The fast motion, in words.
        why: String,
        /// Steps per cycle it would take.
        steps: f64,
        /// Drive frequency, Hz.
        frequency: f64,
    },
    /// A rig setting outside its range (frequency, amplitude, sampling interval).
    #[error("dyno {field} = {} is out of range: {range}", hvrs_model::fmt::num(*value))]
    OutOfRange {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// A backlash run whose cycle does not repeat within the cycles it may take.
    #[error(
        "the rig with backlash did not settle into a repeating cycle within {cycles} cycles at {} Hz: its state still changed by {change:.1e} of the drive's amplitude over the last one (a repeating cycle: at most 1e-9); the dead band's impacts may not settle at this frequency and amplitude, or settle more slowly than 4e7 steps allow",
        hvrs_model::fmt::num(*frequency)
    )]
    NotSettled {
        /// Cycles run.
        cycles: u32,
        /// Drive frequency, Hz.
        frequency: f64,
        /// Last change of the state over a cycle, relative to the drive's amplitude.
        change: f64,
    },
    /// The response is not finite (an undamped resonance hit exactly, or a failed run).
    #[error("the rig's response is not finite at t = {} s (an undamped resonance at the drive frequency?)", hvrs_model::fmt::num(*t))]
    NotFinite {
        /// First time it is not, s.
        t: f64,
    },
}

/// One recorded cycle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynoLoop {
    /// Time, s.
    pub t: Vec<f64>,
    /// Lower-end displacement, m.
    pub displacement: Vec<f64>,
    /// Lower-end velocity, m/s.
    pub velocity: Vec<f64>,
    /// Force on the load cell, N.
    pub force: Vec<f64>,
    /// Inertial part m_r ẍ_g, N.
    pub inertial_force: Vec<f64>,
    /// Cycles run before the recorded one settled (0: the exact settled cycle, no run).
    pub cycles: u32,
    /// Peak |force| over the cycle, every step (not only the recorded samples), N.
    peak_force: f64,
    /// Peak |inertial force| over the cycle, every step, N.
    peak_inertial: f64,
}

impl DynoLoop {
    /// Peak |inertial force| over the cycle, N.
    pub fn peak_inertial(&self) -> f64 {
        self.peak_inertial
    }
    /// Peak |force|, N.
    pub fn peak_force(&self) -> f64 {
        self.peak_force
    }

    /// Appends a recorded sample.
    fn push(&mut self, t: f64, spec: &DynoSpec, force: f64, inertial: f64) {
        let w = std::f64::consts::TAU * spec.frequency;
        self.t.push(t);
        self.displacement.push(spec.amplitude * (w * t).sin());
        self.velocity.push(spec.amplitude * w * (w * t).cos());
        self.force.push(force);
        self.inertial_force.push(inertial);
    }

    /// Takes a step's forces into the peaks.
    fn see(&mut self, force: f64, inertial: f64) {
        self.peak_force = self.peak_force.max(force.abs());
        self.peak_inertial = self.peak_inertial.max(inertial.abs());
    }

    /// Refuses a cycle with a non-finite value, naming its first time.
    fn checked(self) -> Result<DynoLoop, DynoError> {
        let bad = (0..self.t.len())
            .find(|&k| !(self.force[k].is_finite() && self.inertial_force[k].is_finite()));
        match bad {
            Some(k) => Err(DynoError::NotFinite { t: self.t[k] }),
            None if !(self.peak_force.is_finite() && self.peak_inertial.is_finite()) => {
                Err(DynoError::NotFinite {
                    t: self.t.last().copied().unwrap_or(0.0),
                })
            }
            None => Ok(self),
        }
    }
}

/// Runs the rig and returns the last, settled cycle, sampled every `dt` (at least 8 samples).
pub fn run(sp: &DynoSpec) -> Result<DynoLoop, DynoError> {
    check_settings(sp)?;
    // A backlash run plans its step itself, refusing a mass too light to step.
    let out = if sp.backlash == 0.0 {
        steady::run(sp)
    } else {
        backlash::run(sp)?
    };
    out.checked()
}

/// Refuses, without running it, a rig setting out of range or a mass too light to step.
pub fn check(sp: &DynoSpec) -> Result<(), DynoError> {
    check_settings(sp)?;
    if sp.backlash > 0.0 {
        backlash::plan(sp)?;
    }
    Ok(())
}

/// Refuses a frequency, amplitude, sampling interval or backlash out of range.
fn check_settings(sp: &DynoSpec) -> Result<(), DynoError> {
    let finite_pos = |v: f64| v.is_finite() && v > 0.0;
    if !finite_pos(sp.frequency) {
        return Err(DynoError::OutOfRange {
            field: "frequency",
            value: sp.frequency,
            range: "must be finite and > 0 Hz",
        });
    }
    if !finite_pos(sp.amplitude) {
        return Err(DynoError::OutOfRange {
            field: "amplitude",
            value: sp.amplitude,
            range: "must be finite and > 0 m",
        });
    }
    if !(finite_pos(sp.dt) && 1.0 / sp.frequency / sp.dt <= MAX_SAMPLES) {
        return Err(DynoError::OutOfRange {
            field: "dt",
            value: sp.dt,
            range: "must be > 0 s and give at most 2e6 samples per cycle",
        });
    }
    if !(sp.backlash.is_finite() && sp.backlash >= 0.0) {
        return Err(DynoError::OutOfRange {
            field: "backlash",
            value: sp.backlash,
            range: "must be finite and ≥ 0 m",
        });
    }
    Ok(())
}

/// Samples per recorded cycle.
fn samples_per_cycle(sp: &DynoSpec) -> usize {
    (1.0 / sp.frequency / sp.dt).round().max(8.0) as usize
}
