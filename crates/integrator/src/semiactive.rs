//! Semi-active runs without stop events, several interleaved in one loop. A single run waits
//! every step on one chain: velocities → control law (a division) → PWM level → that level's
//! kernel → next state. Interleaving independent runs lets the core overlap their chains. Each
//! run does the operations of the general loop in [`Engine::run`] in the same order, so a
//! configuration gets the same bits alone, interleaved or recorded.

use hvrs_model::control::Controller;
use hvrs_model::plant::{VS, ZR};
use hvrs_model::road::RoadSource;

use crate::engine::Engine;
use crate::error::SimError;
use crate::kernel::{self, Cols, PaddedStep};
use crate::metrics::{Accumulator, Metrics};

/// Runs interleaved in one loop: enough to cover the chain's latency with independent work.
pub const GROUP: usize = 3;

/// Duty levels built together, one per lane of [`DampingFamily::eval8`]: eight consecutive
/// duty slots, whose kernels a run at neighbouring duties soon needs anyway.
///
/// [`DampingFamily::eval8`]: crate::damping::DampingFamily::eval8
pub(crate) const CHUNK: usize = crate::damping::LANES;

/// The kernels and settings of [`CHUNK`] consecutive duty slots.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LevelChunk {
    pub(crate) cols: [Cols<f64>; CHUNK],
    /// Damping per slot, N·s/m.
    pub(crate) c_s: [f64; CHUNK],
    /// Recoverable share R_d/(R_d+R_m) per slot.
    pub(crate) share: [f64; CHUNK],
    /// PWM duty per slot.
    pub(crate) duty: [f64; CHUNK],
}

/// One duty level as the step loop uses it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Level<'a> {
    pub(crate) cols: &'a Cols<f64>,
    pub(crate) c_s: f64,
    pub(crate) share: f64,
    pub(crate) duty: f64,
}

/// The duty levels a run has visited, built a chunk of consecutive slots at a time, found by
/// slot through a small index. The chunks' memory is recycled through a per-thread spare list:
/// a sweep builds hundreds of levels per configuration, and fresh memory each time costs more
/// in page faults than the levels cost to compute.
#[derive(Debug, Default)]
pub(crate) struct LevelTable {
    /// Per chunk of slots: position in `chunks`, or `MISSING`.
    index: Vec<u32>,
    chunks: Vec<LevelChunk>,
}

const MISSING: u32 = u32::MAX;

/// Chunk stores kept per thread for reuse (a group's worth and then some).
const SPARES: usize = 2 * GROUP;

thread_local! {
    static SPARE: std::cell::RefCell<Vec<Vec<LevelChunk>>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Drop for LevelTable {
    fn drop(&mut self) {
        let mut chunks = std::mem::take(&mut self.chunks);
        if chunks.capacity() == 0 {
            return;
        }
        chunks.clear();
        // During thread teardown the spare list may be gone; the memory is then just freed.
        let _ = SPARE.try_with(|s| {
            if let Ok(mut s) = s.try_borrow_mut() {
                if s.len() < SPARES {
                    s.push(chunks);
                }
            }
        });
    }
}

impl LevelTable {
    /// An empty table over `slots` duty slots.
    pub(crate) fn new(slots: usize) -> Self {
        let chunks = SPARE
            .try_with(|s| s.try_borrow_mut().ok().and_then(|mut s| s.pop()))
            .ok()
            .flatten()
            .unwrap_or_default();
        LevelTable {
            index: vec![MISSING; slots.div_ceil(CHUNK)],
            chunks,
        }
    }

    /// The level of `slot`, if its chunk is built.
    #[inline(always)]
    pub(crate) fn get(&self, slot: usize) -> Option<Level<'_>> {
        let at = *self.index.get(slot / CHUNK)?;
        let c = self.chunks.get(at as usize)?;
        let l = slot % CHUNK;
        Some(Level {
            cols: &c.cols[l],
            c_s: c.c_s[l],
            share: c.share[l],
            duty: c.duty[l],
        })
    }

    /// Builds the chunk holding `slot` with `build(first slot of the chunk, chunk)`; false if
    /// `build` cannot (no converged family).
    pub(crate) fn build(
        &mut self,
        slot: usize,
        build: impl FnOnce(usize, &mut LevelChunk) -> bool,
    ) -> bool {
        let ci = slot / CHUNK;
        if ci >= self.index.len() {
            self.index.resize(ci + 1, MISSING);
        }
        self.chunks.push(LevelChunk {
            cols: [[[0.0; crate::kernel::KR]; 9]; CHUNK],
            c_s: [0.0; CHUNK],
            share: [0.0; CHUNK],
            duty: [0.0; CHUNK],
        });
        let at = self.chunks.len() - 1;
        if !build(ci * CHUNK, &mut self.chunks[at]) {
            self.chunks.pop();
            return false;
        }
        self.index[ci] = at as u32;
        true
    }
}

/// One run's loop state.
struct Run {
    /// State, and z̈_s of the last step in the 8th entry (the layout of `step_padded`).
    x: [f64; 8],
    slot: usize,
    until_control: u64,
    period: u64,
    warmup: u64,
    lower: usize,
    has_node: bool,
    controller: Controller,
    levels: LevelTable,
    acc: Accumulator,
    failed: Option<SimError>,
}

impl Run {
    fn new(engine: &mut Engine, z0: f64) -> Run {
        let sim = engine.config().sim;
        let mut x = [0.0; 8];
        x[ZR] = z0;
        Run {
            x,
            slot: 0,
            until_control: 0,
            period: engine.controller().period_steps().max(1) as u64,
            warmup: sim.warmup_steps,
            lower: engine.plant().damper_lower_end(),
            has_node: engine.plant().has_node(),
            controller: *engine.controller(),
            levels: engine.take_levels(),
            acc: Accumulator::new(None),
            failed: None,
        }
    }

    /// One step of this run over input w at step n (of `steps`); a level not yet visited is
    /// built from the engine's damping family.
    #[inline(always)]
    fn step<K: PaddedStep>(&mut self, engine: &mut Engine, n: u64, steps: u64, w: f64, dt: f64) {
        let lower_v = 3 + self.lower;
        if self.until_control == 0 {
            self.until_control = self.period;
            let new_slot = self.controller.level(self.x[VS], self.x[lower_v]) as usize + 1;
            // Counted without a branch: a switch happens on about a third of the steps.
            self.acc.switches += (new_slot != self.slot && n > 0) as u64;
            self.slot = new_slot;
        }
        self.until_control -= 1;
        if self.levels.get(self.slot).is_none() {
            self.build(engine);
            if self.failed.is_some() {
                return;
            }
        }
        let Some(level) = self.levels.get(self.slot) else {
            return;
        };
        let b = self.x;
        // SAFETY: `advance_best` picks K for this CPU and compiles this loop for it.
        let [f_d, f_r] = unsafe { K::step(level.cols, &mut self.x, w) };
        let y = [self.x[7], f_d, f_r];
        let before = [b[0], b[1], b[2], b[3], b[4], b[5], b[6]];
        if n >= self.warmup {
            let acc = &mut self.acc;
            let c_s = level.c_s;
            acc.n += 1;
            kernel::accumulate(&mut acc.sums, &before, &y, self.lower, c_s, self.has_node);
            acc.add_setting(before[lower_v] - before[VS], c_s, level.share, level.duty);
        }
        if n & 7 == 7 || n + 1 == steps {
            let size: f64 = self.x[..7].iter().map(|v| v * v).sum();
            if size.is_nan() || size >= 1e12 {
                // As the general loop says it: the end of step n.
                self.failed = Some(SimError::Diverged {
                    t: n as f64 * dt + dt,
                });
            }
        }
    }

    #[cold]
    #[inline(never)]
    fn build(&mut self, engine: &mut Engine) {
        if !self
            .levels
            .build(self.slot, |first, chunk| engine.family_chunk(first, chunk))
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
            Inputs::Shared(w) => w.get(n as usize).copied().unwrap_or(0.0),
            Inputs::Source(r) => r.next_input(),
        }
    }
}

/// Steps every run of the group over `steps` inputs, interleaved, with the step variant K.
#[inline(always)]
fn advance<K: PaddedStep>(
    engines: &mut [Engine],
    runs: &mut [Run],
    steps: u64,
    dt: f64,
    inputs: &mut Inputs<'_>,
    _variant: K,
) {
    for n in 0..steps {
        let w = inputs.at(n);
        for (engine, run) in engines.iter_mut().zip(runs.iter_mut()) {
            if run.failed.is_none() {
                run.step::<K>(engine, n, steps, w, dt);
            }
        }
    }
}

crate::simd_dispatch! {
    #[doc = "[`advance`] compiled for, and with the step variant of, the best instruction set of this CPU (detected at run time; the same bits on every one)."]
    fn advance_best(engines: &mut [Engine], runs: &mut [Run], steps: u64, dt: f64, inputs: &mut Inputs<'_>) -> () => advance, with step
}

/// Ends each run: its level table back to its engine, its metrics or why it stopped.
fn finish(
    engines: &mut [Engine],
    runs: Vec<Run>,
    dt: f64,
) -> Vec<Result<(Metrics, [f64; 7]), SimError>> {
    engines
        .iter_mut()
        .zip(runs)
        .map(|(engine, run)| {
            engine.put_levels(run.levels);
            match run.failed {
                Some(e) => Err(e),
                None => {
                    let x = run.x;
                    let state = [x[0], x[1], x[2], x[3], x[4], x[5], x[6]];
                    Ok((run.acc.finish(engine.static_wheel_load(), dt), state))
                }
            }
        })
        .collect()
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
    let mut runs: Vec<Run> = engines.iter_mut().map(|e| Run::new(e, z0)).collect();
    advance_best(engines, &mut runs, steps, dt, &mut Inputs::Shared(w));
    finish(engines, runs, dt)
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
    let mut runs = vec![Run::new(&mut engines[0], z0)];
    advance_best(
        engines,
        &mut runs,
        sim.steps,
        sim.dt,
        &mut Inputs::Source(road),
    );
    finish(engines, runs, sim.dt)
        .pop()
        .unwrap_or_else(|| Err(SimError::Internal("empty semi-active group".into())))
}
