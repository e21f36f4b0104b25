//! Semi-active runs without stop events, several interleaved in one loop. A single run waits
//! every step on one chain: velocities → control law (a division) → PWM level → that level's
//! kernel → next state. Interleaving independent runs lets the core overlap their chains. A
//! run visits about a thousand duty levels, more than the second-level cache holds, so each
//! run decides its next step's level at the end of its step and asks for that level's memory
//! then, while the other runs step. Each run does the operations of the general loop in
//! [`Engine::run`] in the same order, so a configuration gets the same bits alone, interleaved
//! or recorded.

use hvrs_model::control::Controller;
use hvrs_model::plant::{Mode, VS};
use hvrs_model::road::RoadSource;

use crate::accumulator::Accumulator;
use crate::comfort::WkTrack;
use crate::engine::Engine;
use crate::error::SimError;
use crate::group_sums::{GroupSums, Seat, SumKind};
use crate::kernel::PaddedStep;
use crate::levels::LevelTable;
use crate::metrics::Metrics;
use crate::step::{check_due, diverged, shared_input, ControlClock};

pub use crate::levels::GROUP;

/// One run's loop state.
struct Run {
    /// State, and z̈_s of the last step in the 8th entry (the layout of `step_padded`).
    x: [f64; 8],
    slot: usize,
    clock: ControlClock,
    warmup: u64,
    lower: usize,
    has_node: bool,
    controller: Controller,
    levels: LevelTable,
    acc: Accumulator,
    /// Where its samples are summed.
    seat: Seat,
    failed: Option<SimError>,
}

impl Run {
    fn new(engine: &mut Engine, z0: f64, seat: Seat) -> Run {
        let sim = engine.config().sim;
        let rest = hvrs_model::plant::rest_state(z0);
        let mut x = [0.0; 8];
        x[..7].copy_from_slice(&rest);
        let mut acc = engine.accumulator(None);
        if engine.modes.comfort() {
            let passive = engine.modes.current(Mode::Free, 0).wk;
            let x0 = [x[0], x[1], x[2], x[3], x[4], x[5], x[6]];
            let mut wk = WkTrack::new(sim.dt, sim.method, &passive, (Mode::Free, 0), &x0);
            if let (Some(fam), Some(start)) = (
                engine.modes.wk_damping.as_ref(),
                engine.modes.passive_level(),
            ) {
                wk.on_levels(fam, &start, &x0);
            }
            acc.wk = Some(Box::new(wk));
        }
        Run {
            x,
            slot: 0,
            clock: ControlClock::new(engine.controller().period_steps(), sim.warmup_steps),
            warmup: sim.warmup_steps,
            lower: engine.plant().damper_lower_end(),
            has_node: engine.plant().has_node(),
            controller: *engine.controller(),
            levels: engine.take_levels(),
            acc,
            seat,
            failed: None,
        }
    }

    /// How this run's samples are summed, with its static tyre force F_st (N).
    fn sum_kind(&self) -> (SumKind, f64) {
        let kind = SumKind {
            warmup: self.warmup,
            lower: self.lower,
            has_node: self.has_node,
            comfort: self.acc.wk.is_some(),
            settle: self.acc.info.settle.is_some(),
        };
        (kind, self.acc.info.f_st)
    }

    /// The control decision for step n (from the state at its start): the duty slot, its
    /// level built if not yet visited, and that level's memory asked for, so that it arrives
    /// while the loop steps the group's other runs.
    #[inline(always)]
    fn decide(&mut self, engine: &mut Engine, n: u64) {
        let (v_s, v_l) = (self.x[VS], self.x[3 + self.lower]);
        let c = &self.controller;
        let before = self.slot;
        self.slot = self
            .clock
            .slot(c, v_s, v_l, self.slot, n, &mut self.acc.switches);
        if self.levels.get(self.slot).is_none() {
            self.build(engine);
        } else if self.slot != before {
            self.levels.prefetch(self.slot);
        }
    }

    /// One step of this run over input w at step n (of `steps`), its decision taken
    /// ([`Run::decide`]).
    #[inline(always)]
    fn step<K: PaddedStep>(
        &mut self,
        engine: &mut Engine,
        sums: &mut GroupSums,
        (n, steps): (u64, u64),
        w: f64,
        dt: f64,
    ) {
        if let Some(wk) = self.acc.wk.as_deref_mut() {
            wk.enter(w);
        }
        let Some(level) = self.levels.get(self.slot) else {
            return;
        };
        let b = self.x;
        if let Some(wk) = self.acc.wk.as_deref_mut() {
            if wk.key != (Mode::Free, self.slot) {
                if let Some(fam) = engine.modes.wk_damping.as_ref() {
                    let z = [b[0], b[1], b[2], b[3], b[4], b[5], b[6], w, 1.0];
                    wk.relevel_family(fam, level.wk, (Mode::Free, self.slot), &z);
                }
            }
        }
        // SAFETY: `advance_best` picks K for this CPU and compiles this loop for it.
        let [f_d, f_r, rz] = unsafe { K::step(level.cols, &mut self.x, w) };
        let before = [b[0], b[1], b[2], b[3], b[4], b[5], b[6]];
        if n >= self.warmup {
            // The sample as `Accumulator::add_sample` takes it (a semi-active run stays in
            // the free mode: nothing at a stop, airborne or on a bump stop), summed side by
            // side with the group's other runs.
            let a_w = self.acc.wk.as_deref().map_or(0.0, |wk| wk.weighted(rz));
            let setting = [level.c_s, level.share, level.duty];
            sums.put(self.seat, &before, [self.x[7], f_d, f_r], a_w, setting);
        }
        if let Some(wk) = self.acc.wk.as_deref_mut() {
            wk.advance();
        }
        if check_due(n, steps) && diverged(&self.x[..7]) {
            // As the general loop says it: the end of step n.
            self.failed = Some(SimError::Diverged {
                t: n as f64 * dt + dt,
            });
        }
    }

    #[cold]
    #[inline(never)]
    fn build(&mut self, engine: &mut Engine) {
        let modes = &mut engine.modes;
        if !self
            .levels
            .build(self.slot, |first, chunk| modes.family_chunk(first, chunk))
        {
            self.failed = Some(SimError::Internal(
                "semi-active run without a converged damping family".into(),
            ));
        }
    }
}

/// Where a loop's road inputs come from: a sweep's shared inputs (zero past their end, as
/// [`crate::SliceRoad`]) or a run's own source.
enum Inputs<'a> {
    Shared(&'a [f64]),
    Source(&'a mut dyn RoadSource),
}

impl Inputs<'_> {
    #[inline(always)]
    fn at(&mut self, n: u64) -> f64 {
        match self {
            Inputs::Shared(w) => shared_input(w, n),
            Inputs::Source(r) => r.next_input(),
        }
    }
}

/// Steps every run of the group over `steps` inputs, interleaved, with the step variant K.
#[inline(always)]
fn advance<K: PaddedStep>(
    engines: &mut [Engine],
    runs: &mut [Run],
    sums: &mut GroupSums,
    steps: u64,
    dt: f64,
    inputs: &mut Inputs<'_>,
    _variant: K,
) {
    if steps > 0 {
        for (engine, run) in engines.iter_mut().zip(runs.iter_mut()) {
            run.decide(engine, 0);
        }
    }
    for n in 0..steps {
        let w = inputs.at(n);
        for (engine, run) in engines.iter_mut().zip(runs.iter_mut()) {
            if run.failed.is_none() {
                run.step::<K>(engine, sums, (n, steps), w, dt);
            }
            // The next step's decision now, from this step's end state: its level's memory
            // is fetched while the other runs step.
            if run.failed.is_none() && n + 1 < steps {
                run.decide(engine, n + 1);
            }
        }
        sums.end_step(n);
    }
    sums.flush();
}

crate::simd_dispatch! {
    #[doc = "[`advance`] compiled for, and with the step variant of, the best instruction set of this CPU (detected at run time; the same bits on every one)."]
    fn advance_best(engines: &mut [Engine], runs: &mut [Run], sums: &mut GroupSums, steps: u64, dt: f64, inputs: &mut Inputs<'_>) -> () => advance, with step
}

/// Ends each run: its level table back to its engine, its metrics or why it stopped.
fn finish(
    engines: &mut [Engine],
    runs: Vec<Run>,
    sums: &GroupSums,
) -> Vec<Result<(Metrics, [f64; 7]), SimError>> {
    engines
        .iter_mut()
        .zip(runs)
        .map(|(engine, mut run)| {
            sums.hand_over(run.seat, &mut run.acc);
            engine.put_levels(run.levels);
            let failed = run.failed.or_else(|| engine.check_comfort().err());
            match failed {
                Some(e) => Err(e),
                None => {
                    let x = run.x;
                    let state = [x[0], x[1], x[2], x[3], x[4], x[5], x[6]];
                    let t = engine.config().sim.steps as f64 * engine.config().sim.dt;
                    let m = run.acc.finish().checked(run.acc.wk.is_some(), t)?;
                    Ok((m, state))
                }
            }
        })
        .collect()
}

/// Each engine's run from road height `z0` (m), seated among the group's sums at step `dt` (s).
fn start(engines: &mut [Engine], z0: f64, dt: f64) -> (Vec<Run>, GroupSums) {
    let unseated = Seat::default();
    let mut runs: Vec<Run> = engines
        .iter_mut()
        .map(|e| Run::new(e, z0, unseated))
        .collect();
    let kinds: Vec<(SumKind, f64)> = runs.iter().map(Run::sum_kind).collect();
    let (sums, seats) = GroupSums::new(&kinds, dt);
    for (run, seat) in runs.iter_mut().zip(seats) {
        run.seat = seat;
    }
    (runs, sums)
}

/// Runs up to [`GROUP`] engines that pass [`Engine::pwm_groupable`] and share the step count,
/// interleaved, over the held inputs `w` (zero past its end) from road height `z0`: per engine,
/// its metrics or why it stopped.
pub fn run_group(engines: &mut [Engine], w: &[f64], z0: f64) -> Vec<Result<Metrics, SimError>> {
    let n = engines.len();
    let steps = engines.first().map_or(0, |e| e.config().sim.steps);
    let fits = n <= GROUP
        && engines
            .iter_mut()
            .all(|e| e.config().sim.steps == steps && e.pwm_groupable());
    if !fits {
        let why = SimError::Internal(format!(
            "semi-active group of {n} engines, not all groupable with {steps} steps (at most {GROUP})"
        ));
        return (0..n).map(|_| Err(why.clone())).collect();
    }
    let dt = engines.first().map_or(0.0, |e| e.config().sim.dt);
    let (mut runs, mut sums) = start(engines, z0, dt);
    advance_best(
        engines,
        &mut runs,
        &mut sums,
        steps,
        dt,
        &mut Inputs::Shared(w),
    );
    finish(engines, runs, &sums)
        .into_iter()
        .map(|r| r.map(|(m, _)| m))
        .collect()
}

/// One run of an engine that passes [`Engine::pwm_groupable`] over its own road source, as a
/// group of one: its metrics and final state.
pub(crate) fn run_one(
    engine: &mut Engine,
    road: &mut dyn RoadSource,
) -> Result<(Metrics, [f64; 7]), SimError> {
    let sim = engine.config().sim;
    let z0 = road.initial_height();
    let engines = std::slice::from_mut(engine);
    let (mut runs, mut sums) = start(engines, z0, sim.dt);
    advance_best(
        engines,
        &mut runs,
        &mut sums,
        sim.steps,
        sim.dt,
        &mut Inputs::Source(road),
    );
    finish(engines, runs, &sums)
        .pop()
        .unwrap_or_else(|| Err(SimError::Internal("empty semi-active group".into())))
}
