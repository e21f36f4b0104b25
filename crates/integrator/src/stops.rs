//! Stroke-limited passive configurations advanced side by side, one per SIMD lane: every step
//! is the lane kernel of each lane's current mode, the stop-event screens run on all lanes at
//! once, and the few lanes whose screen fires (a few per cent of steps) are settled or advanced
//! through the event by their own engine, exactly as [`Engine::run`] does it; a lane whose mode
//! changed gets the new mode's kernel. Every lane performs the operations of a single run in the
//! same order, so a configuration gets the same bits batched or alone, on any instruction set.

// Index loops over lanes and rows are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use hvrs_model::plant::{Mode, State, VH, VU, ZH, ZR, ZU};

use crate::accumulator::{accumulate, Accumulator, Sums};
use crate::engine::Engine;
use crate::error::SimError;
use crate::events::{advance_series, event_value, settle};
use crate::kernel::{step, Cols, KR};
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;
use crate::modes::Current;
use crate::step::{check_due, diverged, shared_input};

/// Configurations per batch (one AVX-512 register per kernel row).
pub const LANES: usize = 8;

/// Event rows per lane screened together (modes have at most two).
const ROWS: usize = 2;

crate::simd_dispatch! {
    #[doc = "Runs up to [`LANES`] engines that pass [`Engine::stops_batchable`] and share the damper layout, warm-up and step over the same held inputs `w` from road height `z0`; per engine, its metrics or why it stopped."]
    pub fn run_batch(engines: &mut [Engine], w: &[f64], z0: f64) -> Vec<Result<Metrics, SimError>> => run_batch_impl
}

/// Lane `l` of the batch takes the kernel and event rows of `cur`.
#[inline(always)]
fn load_lane(
    cols: &mut Cols<Lanes<LANES>>,
    rows: &mut [[Lanes<LANES>; 9]; ROWS],
    c_s: &mut Lanes<LANES>,
    l: usize,
    cur: &Current,
) {
    for j in 0..9 {
        for r in 0..KR {
            cols[j][r].0[l] = cur.cols[j][r];
        }
    }
    for e in 0..ROWS {
        // A missing row never fires: g = −1 whatever the state.
        let row = cur.events.get(e).map_or([0.0; 9], |r| r.0);
        for i in 0..9 {
            rows[e][i].0[l] = row[i];
        }
        if e >= cur.events.len() {
            rows[e][8].0[l] = -1.0;
        }
    }
    c_s.0[l] = cur.c_s;
}

/// The event screen of every lane, as a single run screens its events: per lane, whether
/// some event function is ≥ 0 (`strict`: > 0).
#[inline(always)]
fn screen(
    rows: &[[Lanes<LANES>; 9]; ROWS],
    x: &[Lanes<LANES>; 7],
    w: Lanes<LANES>,
    strict: bool,
) -> [bool; LANES] {
    let mut hit = [false; LANES];
    for row in rows {
        let g = event_value(row, x, w);
        for l in 0..LANES {
            hit[l] |= if strict { g.0[l] > 0.0 } else { g.0[l] >= 0.0 };
        }
    }
    hit
}

fn lane_state(x: &[Lanes<LANES>; 7], l: usize) -> State {
    State::from_fn(|i, _| x[i].0[l])
}

fn set_lane(x: &mut [Lanes<LANES>; 7], l: usize, v: &State) {
    for i in 0..7 {
        x[i].0[l] = v[i];
    }
}

#[inline(always)]
fn run_batch_impl(engines: &mut [Engine], w: &[f64], z0: f64) -> Vec<Result<Metrics, SimError>> {
    let n = engines.len();
    if n == 0 || n > LANES || !engines.iter_mut().all(|e| e.stops_batchable()) {
        let why = SimError::Internal(format!(
            "stop-event batch of {n} engines, not all batchable (at most {LANES})"
        ));
        return (0..n).map(|_| Err(why.clone())).collect();
    }
    let sim = engines[0].config().sim;
    let dt = sim.dt;
    let lower = engines[0].plant().damper_lower_end();
    let has_node = engines[0].plant().has_node();
    let zero = Lanes::<LANES>::splat(0.0);
    let mut cols: Cols<Lanes<LANES>> = [[zero; KR]; 9];
    let mut rows = [[zero; 9]; ROWS];
    let mut c_s = zero;
    // Unused lanes repeat the last engine's kernel and are never settled; results dropped.
    let mut cur: Vec<Current> = (0..LANES)
        .map(|l| engines[l.min(n - 1)].modes.current(Mode::Free, 0))
        .collect();
    for l in 0..LANES {
        load_lane(&mut cols, &mut rows, &mut c_s, l, &cur[l]);
    }
    let mut mode = [Mode::Free; LANES];
    let mut acc: Vec<Accumulator> = engines
        .iter_mut()
        .map(|e| e.passive_accumulator())
        .collect();
    let mut failed: Vec<Option<SimError>> = vec![None; n];
    let mut x = [zero; 7];
    x[ZR] = Lanes::splat(z0);
    let mut sums = Sums::<Lanes<LANES>>::zero();
    let mut at_stop = [0u64; LANES];
    let l_h: Vec<f64> = engines.iter().map(|e| e.plant().l_h).collect();
    let mut counted = 0u64;
    for k in 0..sim.steps {
        let t = k as f64 * dt;
        let wn = shared_input(w, k);
        let wl = Lanes::splat(wn);
        let start = screen(&rows, &x, wl, false);
        for l in 0..n {
            if !start[l] || failed[l].is_some() {
                continue;
            }
            let mut xs = lane_state(&x, l);
            match settle(
                &mut engines[l].modes,
                &mut xs,
                &mut mode[l],
                0,
                wn,
                &mut acc[l],
            ) {
                Ok(_) => set_lane(&mut x, l, &xs),
                Err(e) => failed[l] = Some(e),
            }
        }
        // As a single run: the screen above used the rows of the mode the lane was in, and a
        // mode entered since (here or in the last step's event) takes over now.
        for l in 0..n {
            if mode[l] != cur[l].mode {
                cur[l] = engines[l].modes.current(mode[l], 0);
                load_lane(&mut cols, &mut rows, &mut c_s, l, &cur[l]);
            }
        }
        let before = x;
        let y = step(&cols, &mut x, wl);
        if k >= sim.warmup_steps {
            counted += 1;
            accumulate(&mut sums, &before, &y, lower, c_s, has_node);
            for l in 0..LANES {
                at_stop[l] += mode[l].at_stop() as u64;
            }
        }
        let end = screen(&rows, &x, wl, true);
        for l in 0..n {
            if failed[l].is_some() {
                continue;
            }
            if !end[l] {
                // `Engine::snap` on the lane: a locked node stays exactly on its stop.
                if matches!(mode[l], Mode::LockedUpper | Mode::LockedLower) {
                    x[VH].0[l] = x[VU].0[l];
                    x[ZH].0[l] = x[ZU].0[l] + mode[l].side() * l_h[l];
                }
                continue;
            }
            let mut xs = lane_state(&before, l);
            let m = &mut engines[l].modes;
            match advance_series(m, &mut xs, &mut mode[l], 0, wn, t, dt, &mut acc[l]) {
                Ok(_) => set_lane(&mut x, l, &xs),
                Err(e) => failed[l] = Some(e),
            }
        }
        if check_due(k, sim.steps) {
            for l in 0..n {
                let xl: [f64; 7] = std::array::from_fn(|i| x[i].0[l]);
                if failed[l].is_none() && diverged(&xl) {
                    failed[l] = Some(SimError::Diverged { t: t + dt });
                }
            }
        }
    }
    (0..n)
        .map(|l| {
            if let Some(e) = failed[l].take() {
                return Err(e);
            }
            let a = &mut acc[l];
            a.n = counted;
            a.at_stop = at_stop[l];
            a.sums = sums.lane(l);
            Ok(a.finish(engines[l].static_wheel_load(), dt))
        })
        .collect()
}
