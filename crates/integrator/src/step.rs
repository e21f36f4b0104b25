//! What every run loop does around the kernel step, written once and shared by single runs
//! ([`crate::Engine::run`]), stroke-limited lanes ([`crate::stops`]), semi-active groups
//! ([`crate::semiactive`]) and passive batches ([`crate::batch`]): the road input of step n,
//! the control decision at each control period, and the divergence check. The sample a step
//! adds to the metrics is [`crate::accumulator::Accumulator::add_sample`] (one run) and
//! [`crate::accumulator::accumulate`] (lanes).

use hvrs_model::control::Controller;

/// The held road input of step n from a run's shared inputs: zero past their end.
#[inline(always)]
pub(crate) fn shared_input(w: &[f64], n: u64) -> f64 {
    w.get(n as usize).copied().unwrap_or(0.0)
}

/// The control period of a semi-active run: a new PWM decision every `period` steps.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ControlClock {
    until: u64,
    period: u64,
    /// The first step whose duty change is counted: the warm-up's end, and never step 0 (the
    /// first decision is no switch).
    counted_from: u64,
}

impl ControlClock {
    /// A clock that decides at step 0 and then every `period_steps` steps, counting duty
    /// changes from step `warmup_steps` on (as the samples are counted).
    pub(crate) fn new(period_steps: u32, warmup_steps: u64) -> Self {
        ControlClock {
            until: 0,
            period: period_steps.max(1) as u64,
            counted_from: warmup_steps.max(1),
        }
    }

    /// The duty slot in force at step n: at each period start the controller's level for the
    /// sprung-mass and damper-lower-end velocities (m/s), counted in `switches` when it
    /// changes at a counted step (past the warm-up, after the first); otherwise `slot` as it
    /// was.
    #[inline(always)]
    pub(crate) fn slot(
        &mut self,
        controller: &Controller,
        v_s: f64,
        v_lower: f64,
        slot: usize,
        n: u64,
        switches: &mut u64,
    ) -> usize {
        let mut now = slot;
        if self.until == 0 {
            self.until = self.period;
            now = controller.level(v_s, v_lower) as usize + 1;
            // Counted without a branch: a switch happens on about a third of the steps.
            *switches += (now != slot && n >= self.counted_from) as u64;
        }
        self.until -= 1;
        now
    }
}

/// True on the steps where a loop checks for divergence: every 8th and the last. A diverging
/// state stays non-finite or large, and the check is a serial chain the step does not need.
#[inline(always)]
pub(crate) fn check_due(n: u64, steps: u64) -> bool {
    n & 7 == 7 || n + 1 == steps
}

/// True when a state is no longer finite or absurdly large (Σ x² ≥ 1e12).
#[inline(always)]
pub(crate) fn diverged(x: &[f64]) -> bool {
    too_large(x.iter().map(|v| v * v).sum())
}

/// True when a state's Σ x² (summed in order) says it diverged: NaN (some entry is not
/// finite) or ≥ 1e12.
#[inline(always)]
pub(crate) fn too_large(size: f64) -> bool {
    size.is_nan() || size >= 1e12
}
