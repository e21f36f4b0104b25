//! The per-sample sums of a semi-active group's runs, taken side by side: each run's step
//! writes its sample into a short block, and the block is summed for all the runs at once, one
//! SIMD lane per run, with the operations of a single run's
//! [`Accumulator::add_sample`](crate::accumulator::Accumulator::add_sample) in the same order
//! per lane (the same bits). Runs whose sums differ in kind (warm-up, damper layout, comfort,
//! settling) are summed in separate classes.

// Index loops over lanes and sample entries mirror the block layout.
#![allow(clippy::needless_range_loop)]

use crate::accumulator::{
    accumulate, accumulate_setting, accumulate_wk, Accumulator, SampleCtx, SettingSums, Sums,
    Window,
};
use crate::lanes::{Lane, Lanes};

/// Lanes of a class: at least a group's runs.
const SIDE: usize = 4;
const _: () = assert!(crate::levels::GROUP <= SIDE);

/// Samples held before they are summed (a block stays in the first-level cache).
const BLOCK: usize = 16;

/// Entries of a sample: the state at the step's start (7), z̈_s, F_d, F_r, a_w, then the
/// setting c_s, share, duty.
const Q: usize = 14;
const AW: usize = 10;
const SETTING: usize = 11;

/// What decides how a run's samples are summed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SumKind {
    /// Steps before the first counted sample.
    pub(crate) warmup: u64,
    /// The damper's lower end (1 node, 2 wheel).
    pub(crate) lower: usize,
    /// The HVRS node exists (its stroke is summed).
    pub(crate) has_node: bool,
    /// The comfort sums are taken.
    pub(crate) comfort: bool,
    /// The settling of a transient road is tracked.
    pub(crate) settle: bool,
}

/// A run's place among the sums: its class and lane.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Seat {
    class: usize,
    lane: usize,
}

/// The runs of one kind, side by side.
struct SumClass {
    kind: SumKind,
    ctx: SampleCtx<Lanes<SIDE>>,
    sums: Sums<Lanes<SIDE>>,
    setting: SettingSums<Lanes<SIDE>>,
    window: Window<Lanes<SIDE>>,
    block: Vec<[Lanes<SIDE>; Q]>,
    filled: usize,
    counted: u64,
    lanes: usize,
}

/// The sums of a group's runs.
pub(crate) struct GroupSums {
    classes: Vec<SumClass>,
}

impl GroupSums {
    /// Seats for runs of the given kinds with their static tyre force F_st (N), at step `dt`
    /// (s): runs of one kind share a class, in order, [`SIDE`] at most per class.
    pub(crate) fn new(runs: &[(SumKind, f64)], dt: f64) -> (GroupSums, Vec<Seat>) {
        let mut classes: Vec<SumClass> = Vec::new();
        let zero = Lanes::<SIDE>::splat(0.0);
        let seats = runs
            .iter()
            .map(|&(kind, f_st)| {
                let at = classes
                    .iter()
                    .position(|c| c.kind == kind && c.lanes < SIDE)
                    .unwrap_or_else(|| {
                        classes.push(SumClass {
                            kind,
                            ctx: SampleCtx {
                                k: zero,
                                neg_fst: zero,
                                settle: kind.settle,
                            },
                            sums: Sums::zero(),
                            setting: SettingSums {
                                recoverable: zero,
                                duty: zero,
                                duty2: zero,
                                c_s: zero,
                            },
                            window: Window::new(dt),
                            block: vec![[zero; Q]; BLOCK],
                            filled: 0,
                            counted: 0,
                            lanes: 0,
                        });
                        classes.len() - 1
                    });
                let c = &mut classes[at];
                let lane = c.lanes;
                c.lanes += 1;
                c.ctx.neg_fst.0[lane] = -f_st;
                Seat { class: at, lane }
            })
            .collect();
        (GroupSums { classes }, seats)
    }

    /// A run's sample of the current step: the state `before` at its start, (z̈_s, F_d, F_r)
    /// over it, a_w (m/s², when comfort is on) and the setting (c_s, share, duty).
    #[inline(always)]
    pub(crate) fn put(
        &mut self,
        seat: Seat,
        before: &[f64; 7],
        y: [f64; 3],
        a_w: f64,
        setting: [f64; 3],
    ) {
        let c = &mut self.classes[seat.class];
        let Some(q) = c.block.get_mut(c.filled) else {
            return;
        };
        let l = seat.lane;
        for i in 0..7 {
            q[i].0[l] = before[i];
        }
        for i in 0..3 {
            q[7 + i].0[l] = y[i];
            q[SETTING + i].0[l] = setting[i];
        }
        q[AW].0[l] = a_w;
    }

    /// The end of step n: a class past its warm-up moves to the next sample, and sums its
    /// block when it is full.
    #[inline(always)]
    pub(crate) fn end_step(&mut self, n: u64) {
        for c in &mut self.classes {
            if n >= c.kind.warmup {
                c.filled += 1;
                if c.filled == BLOCK {
                    c.sum_block();
                }
            }
        }
    }

    /// Sums every sample still held (at the end of the runs).
    #[inline(always)]
    pub(crate) fn flush(&mut self) {
        for c in &mut self.classes {
            c.sum_block();
        }
    }

    /// A run's sums and sample count into its accumulator.
    pub(crate) fn hand_over(&self, seat: Seat, acc: &mut Accumulator) {
        let c = &self.classes[seat.class];
        let l = seat.lane;
        acc.n = c.counted;
        acc.sums = c.sums.lane(l);
        let s = &c.setting;
        acc.set_settings(&SettingSums {
            recoverable: s.recoverable.0[l],
            duty: s.duty.0[l],
            duty2: s.duty2.0[l],
            c_s: s.c_s.0[l],
        });
    }
}

impl SumClass {
    /// The held samples into the sums, in order, as `add_sample` adds them.
    #[inline(always)]
    fn sum_block(&mut self) {
        let SumKind {
            lower,
            has_node,
            comfort,
            ..
        } = self.kind;
        for k in 0..self.filled.min(BLOCK) {
            let q = &self.block[k];
            let x = [q[0], q[1], q[2], q[3], q[4], q[5], q[6]];
            let y = [q[7], q[8], q[9], Lanes::splat(0.0)];
            let c_s = q[SETTING];
            self.ctx.k = Lanes::splat(self.counted as f64);
            self.counted += 1;
            accumulate(&mut self.sums, &x, &y, lower, c_s, has_node, &self.ctx);
            if comfort {
                accumulate_wk(&mut self.sums, q[AW], &mut self.window);
            }
            let v_d = x[3 + lower] - x[3];
            accumulate_setting(&mut self.setting, v_d, c_s, q[SETTING + 1], q[SETTING + 2]);
        }
        self.filled = 0;
    }
}
