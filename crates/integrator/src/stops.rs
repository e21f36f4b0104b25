//! Stroke-limited passive configurations advanced side by side, one per SIMD lane: every step
//! is the lane kernel of each lane's current mode, the stop-event screens run on all lanes at
//! once, and the few lanes whose screen fires (a few per cent of steps) are settled or advanced
//! through the event by their own engine, exactly as [`Engine::run`] does it; a lane whose mode
//! changed gets the new mode's kernel. Every lane performs the operations of a single run in the
//! same order, so a configuration gets the same bits batched or alone, on any instruction set.

// Index loops over lanes and rows are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use hvrs_model::plant::{Mode, State, VH, VU, ZH, ZU};

use hvrs_model::comfort::NF;

use crate::accumulator::Window;
use crate::accumulator::{accumulate, accumulate_wk, Accumulator, SampleCtx, Sums};
use crate::comfort::{WkStep, WkTrack};
use crate::engine::Engine;
use crate::error::SimError;
use crate::events::{advance_series, settle, At};
use crate::kernel::{step_blocked_into, Cols, PaddedStep, KR};
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;
use crate::modes::ModeEntry;
use crate::screen_lanes::ScreenLanes;
use crate::step::{check_due, shared_input, too_large};
use crate::wk_basis::{superposed, BasisOne, RowSpan, WkBasis};
use crate::wk_lanes::WkLanes;

/// Configurations per batch (one AVX-512 register per kernel row).
pub const LANES: usize = 8;

/// Event rows per lane screened together: the HVRS stop's two, the tyre's two and the bump
/// stops' four at most; a batch screens only as many as its modes have.
const ROWS: usize = 8;

crate::simd_dispatch! {
    #[doc = "Runs up to [`LANES`] engines that pass [`Engine::stops_batchable`] and share the damper layout, warm-up and step over the same held inputs `w` from road height `z0`; per engine, its metrics or why it stopped. `basis` is the road's shared W_k response ([`WkBasis`]), used where it fits; without it the batch makes its own, to the same bits."]
    pub fn run_batch(engines: &mut [Engine], w: &[f64], z0: f64, basis: &[&WkBasis]) -> Vec<Result<Metrics, SimError>> => run_batch_impl, with step
}

/// What every lane steps with: kernels, event rows, damping and the W_k filter's input
/// column (negated: 0 − X_w), each lane its current mode's.
struct LaneKernels {
    cols: Cols<Lanes<LANES>>,
    rows: [[Lanes<LANES>; 9]; ROWS],
    c_s: Lanes<LANES>,
    nxw: [Lanes<LANES>; NF],
}

/// Lane `l` of the batch takes the kernel and the first `screened` event rows of a mode's entry
/// (the screen reads no more: [`screened_rows`]). A mode change costs a scalar store per
/// entry, and the next step's whole-register loads wait for them.
#[inline(always)]
fn load_lane(k: &mut LaneKernels, l: usize, cur: &ModeEntry, comfort: bool, screened: usize) {
    let (cols, rows) = (&mut k.cols, &mut k.rows);
    for j in 0..9 {
        for r in 0..KR {
            cols[j][r].0[l] = cur.cols[j][r];
        }
    }
    let xw = if comfort {
        cur.wk.input_column()
    } else {
        [0.0; NF]
    };
    for i in 0..NF {
        k.nxw[i].0[l] = 0.0 - xw[i];
    }
    for e in 0..screened.min(ROWS) {
        // A missing row never fires: g = −1 whatever the state.
        let row = cur.event_rows.get(e).map_or([0.0; 9], |r| r.0);
        for i in 0..9 {
            rows[e][i].0[l] = row[i];
        }
        if e >= cur.event_rows.len() {
            rows[e][8].0[l] = -1.0;
        }
    }
    k.c_s.0[l] = cur.sys.c_s;
}

/// Lane l's W_k state into its run's filter, before the run's event code moves it.
fn wk_out(g: &[Lanes<LANES>; NF], l: usize, acc: &mut Accumulator) {
    if let Some(wk) = acc.wk.as_deref_mut() {
        wk.g = std::array::from_fn(|i| g[i].0[l]);
    }
}

/// The run's filter back into lane l: its state, and the input column of the mode it is now
/// relative to (the next step's start needs it before the lane's kernel is reloaded).
fn wk_in(g: &mut [Lanes<LANES>; NF], nxw: &mut [Lanes<LANES>; NF], l: usize, acc: &Accumulator) {
    if let Some(wk) = acc.wk.as_deref() {
        for i in 0..NF {
            g[i].0[l] = wk.g[i];
            nxw[i].0[l] = 0.0 - wk.xw[i];
        }
    }
}

/// The event screen of every lane, as a single run screens its events: bit l set when some
/// event function of lane l is ≥ 0 (`strict`: > 0). A row a lane's mode lacks is −1
/// everywhere, so rounding `used` up changes nothing; fixed row counts keep the rows in
/// registers.
///
/// # Safety
/// As [`ScreenLanes::fires`].
#[inline(always)]
unsafe fn screen<K: ScreenLanes>(
    rows: &[[Lanes<LANES>; 9]; ROWS],
    used: usize,
    x: &[Lanes<LANES>; 7],
    w: f64,
    strict: bool,
) -> u8 {
    // SAFETY: per the caller.
    unsafe {
        match screened_rows(used) {
            0 => 0,
            1 => K::fires::<1>(rows, x, w, strict),
            2 => K::fires::<2>(rows, x, w, strict),
            4 => K::fires::<4>(rows, x, w, strict),
            _ => K::fires::<ROWS>(rows, x, w, strict),
        }
    }
}

/// The event rows [`screen`] reads when the lanes' modes have at most `used` events: a fixed
/// count of 0, 1, 2, 4 or [`ROWS`].
fn screened_rows(used: usize) -> usize {
    match used {
        0..=2 => used,
        3 | 4 => 4,
        _ => ROWS,
    }
}

/// The lanes set in `mask`, lowest first.
fn lanes_of(mut mask: u8) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            l
        })
    })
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
fn run_batch_impl<K: WkLanes + ScreenLanes + PaddedStep>(
    engines: &mut [Engine],
    w: &[f64],
    z0: f64,
    basis: &[&WkBasis],
    _variant: K,
) -> Vec<Result<Metrics, SimError>> {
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
    let used = rows_used(engines);
    let screened = screened_rows(used);
    let (mut k, mut cur, comfort) = free_kernels(engines);
    let mut runs = LaneRuns {
        acc: lane_accumulators(engines, &comfort, z0, (dt, sim.method)),
        mode: [Mode::Free; LANES],
        failed: vec![None; n],
        g: [zero; NF],
        live: first_lanes(n),
    };
    for (l, a) in runs.acc.iter().enumerate() {
        wk_in(&mut runs.g, &mut k.nxw, l, a);
    }
    let wk_step = WkStep::standard(dt, sim.method);
    // Lanes whose a_w is still the superposition of the road's unit responses (no mode
    // change yet), as their single runs take it.
    let mut sup = LaneSuperposition::new(&runs.acc, &wk_step);
    let steps = sim.steps as usize;
    sup.stored = WkBasis::shared_rows(basis, w, (dt, sim.method), sup.free, steps);
    let mut ctx = sample_ctx(engines);
    let mut window = Window::<Lanes<LANES>>::new(dt);
    let any_comfort = comfort.iter().any(|&c| c);
    let mut w_prev = 0.0;
    // The state and the step's start state, two buffers swapped each step (a copy of eight
    // lanes' state is a libc call per step).
    let (mut now, mut then) = ([zero; 7], [zero; 7]);
    for (lane, v) in now.iter_mut().zip(hvrs_model::plant::rest_state(z0)) {
        *lane = Lanes::splat(v);
    }
    let (mut x, mut before) = (&mut now, &mut then);
    let mut sums = Sums::<Lanes<LANES>>::zero();
    let l_h: Vec<f64> = engines.iter().map(|e| e.plant().l_h).collect();
    let mut flags = LaneModes::new(&runs.mode, &l_h, &runs.acc);
    // Lanes whose mode may have changed since their kernel was loaded.
    let mut dirty = 0u8;
    let mut counted = 0u64;
    if any_comfort && sim.steps > 0 {
        // SAFETY: K is the variant this copy of the loop is compiled for (`run_batch`). The
        // first step's input change; every later one is entered at the end of the step before.
        unsafe { K::enter(&mut runs.g, &k.nxw, shared_input(w, 0) - 0.0) };
    }
    for n_step in 0..sim.steps {
        let t = n_step as f64 * dt;
        let wn = shared_input(w, n_step);
        let wl = Lanes::splat(wn);
        if any_comfort {
            w_prev = wn;
            sup.enter(wn);
        }
        // SAFETY: as above.
        let start = unsafe { screen::<K>(&k.rows, used, x, wn, false) } & runs.live;
        if start != 0 {
            let at = At {
                slot: 0,
                w: wn,
                t,
                tau: 0.0,
            };
            runs.settle_at_start(engines, &mut k.nxw, start, x, at);
            flags.refresh(start, &runs.mode, &l_h, &runs.acc);
            sup.refresh(start, &runs.acc);
            dirty |= start;
        }
        // As a single run: the screen above used the rows of the mode the lane was in, and a
        // mode entered since (here or in the last step's event) takes over now.
        for l in lanes_of(dirty) {
            let m = runs.mode[l];
            if m != cur[l] {
                cur[l] = m;
                load_lane(
                    &mut k,
                    l,
                    engines[l].modes.entry(m, 0),
                    comfort[l],
                    screened,
                );
            }
        }
        dirty = 0;
        std::mem::swap(&mut x, &mut before);
        let y = step_blocked_into::<_, KR>(&k.cols, before, x, wl, K::ROWS_TOGETHER);
        let before: &[Lanes<LANES>; 7] = before;
        if n_step >= sim.warmup_steps {
            ctx.k = Lanes::splat(counted as f64);
            counted += 1;
            accumulate(&mut sums, before, &y, lower, k.c_s, has_node, &ctx);
            if any_comfort {
                // SAFETY: as above.
                let a = unsafe { K::output(&wk_step, &runs.g, y[3]) };
                accumulate_wk(&mut sums, sup.weighted(a, y[3]), &mut window);
            }
            flags.count(before, &runs.mode, &mut runs.acc);
        }
        // SAFETY: as above.
        let end = unsafe { screen::<K>(&k.rows, used, x, wn, true) } & runs.live;
        // `Engine::snap` on every lane: a locked node stays exactly on its stop (a lane whose
        // screen fired is stepped again below, from `before`).
        flags.snap(x);
        if end != 0 {
            runs.advance_through_events(engines, &mut k.nxw, end, x, before, (wn, t, dt));
            flags.refresh(end, &runs.mode, &l_h, &runs.acc);
            sup.refresh(end, &runs.acc);
            dirty = end;
        }
        if any_comfort {
            // The filter over this step, and the next step's input change (what its start
            // would enter), in one pass.
            let next = n_step + 1;
            // SAFETY: as above.
            unsafe {
                if next < sim.steps {
                    let dw = shared_input(w, next) - w_prev;
                    K::advance_enter(&wk_step, &mut runs.g, &k.nxw, dw);
                } else {
                    K::advance(&wk_step, &mut runs.g);
                }
            }
        }
        if check_due(n_step, sim.steps) {
            check_divergence(x, &mut runs.failed, t + dt);
            runs.live &= alive(&runs.failed);
        }
    }
    flags.add_counts(&mut runs.acc);
    finish(
        engines,
        &mut runs.acc,
        &mut runs.failed,
        &sums,
        counted,
        sim.steps as f64 * dt,
    )
}

/// The lanes whose a_w is still by superposition ([`crate::wk_basis`]): their input columns
/// and rest states from their runs' tracks, and the unit responses (the road's shared series,
/// or made here while any lane needs them).
struct LaneSuperposition<'a> {
    /// Bit l: lane l's track is still superposed.
    mask: u8,
    /// 1 in the lanes of `mask`, 0 elsewhere (for a blend).
    sel: Lanes<LANES>,
    /// The road's shared series, when it fits.
    stored: Option<RowSpan<'a>>,
    /// The step the next `enter` is.
    next: usize,
    nxw: [Lanes<LANES>; NF],
    g0: [Lanes<LANES>; NF],
    free: bool,
    gen: BasisOne,
    r: [f64; NF],
    q: [f64; NF],
}

impl LaneSuperposition<'_> {
    fn new(acc: &[Accumulator], step: &WkStep) -> LaneSuperposition<'static> {
        let zero = Lanes::<LANES>::splat(0.0);
        let mut s = LaneSuperposition {
            mask: 0,
            sel: zero,
            stored: None,
            next: 0,
            nxw: [zero; NF],
            g0: [zero; NF],
            free: false,
            gen: BasisOne::new(step),
            r: [0.0; NF],
            q: [0.0; NF],
        };
        for (l, a) in acc.iter().enumerate().take(LANES) {
            if let Some(p) = a.wk.as_deref().and_then(|w| w.sup.as_deref()) {
                s.mask |= 1 << l;
                s.sel.0[l] = 1.0;
                for i in 0..NF {
                    s.nxw[i].0[l] = p.nxw[i];
                    s.g0[i].0[l] = p.g0[i];
                }
                s.free |= p.free;
            }
        }
        s
    }

    /// The step's start with road input `wn` (m/s).
    #[inline(always)]
    fn enter(&mut self, wn: f64) {
        if self.mask != 0 {
            match self.stored {
                Some((r, q)) => {
                    self.r = r[self.next];
                    self.q = q.map_or([0.0; NF], |q| q[self.next]);
                }
                None => {
                    (self.r, self.q) = self.gen.enter(wn, self.free);
                    self.gen.advance(self.free);
                }
            }
        }
        self.next += 1;
    }

    /// The lanes in `changed` whose runs have left the superposition since.
    fn refresh(&mut self, changed: u8, acc: &[Accumulator]) {
        for l in lanes_of(changed & self.mask) {
            if acc[l].wk.as_deref().is_none_or(|w| w.sup.is_none()) {
                self.mask &= !(1 << l);
                self.sel.0[l] = 0.0;
            }
        }
    }

    /// a_w per lane: `filtered` (from the lanes' g) where a lane has left the superposition,
    /// the superposition with the kernel's r·z `rz` where not.
    #[inline(always)]
    fn weighted(&self, filtered: Lanes<LANES>, rz: Lanes<LANES>) -> Lanes<LANES> {
        if self.mask == 0 {
            return filtered;
        }
        let q = self.free.then_some(&self.q);
        let s = superposed(rz, &self.nxw, &self.r, &self.g0, q);
        self.sel.select_gt(Lanes::splat(0.5), s, filtered)
    }
}

/// Event rows the batch screens: the most events any mode of its engines has.
fn rows_used(engines: &[Engine]) -> usize {
    engines
        .iter()
        .map(|e| e.plant().max_events())
        .max()
        .unwrap_or(0)
        .min(ROWS)
}

/// Every lane's free-mode kernel; unused lanes repeat the last engine's (never settled, their
/// results dropped). Also each lane's current mode and whether it takes the comfort metrics.
fn free_kernels(engines: &mut [Engine]) -> (LaneKernels, [Mode; LANES], Vec<bool>) {
    let n = engines.len();
    let zero = Lanes::<LANES>::splat(0.0);
    let mut k = LaneKernels {
        cols: [[zero; KR]; 9],
        rows: [[zero; 9]; ROWS],
        c_s: zero,
        nxw: [zero; NF],
    };
    let comfort: Vec<bool> = (0..LANES)
        .map(|l| engines[l.min(n - 1)].modes.comfort())
        .collect();
    for l in 0..LANES {
        let e = engines[l.min(n - 1)].modes.entry(Mode::Free, 0);
        load_lane(&mut k, l, e, comfort[l], ROWS);
    }
    (k, [Mode::Free; LANES], comfort)
}

/// Each engine's accumulator, with its W_k track from rest at road height `z0` (m), at the
/// batch's step `dt` (s) and method.
fn lane_accumulators(
    engines: &mut [Engine],
    comfort: &[bool],
    z0: f64,
    (dt, method): (f64, hvrs_model::config::Method),
) -> Vec<Accumulator> {
    let x0 = hvrs_model::plant::rest_state(z0);
    engines
        .iter_mut()
        .zip(comfort)
        .map(|(e, &on)| {
            let mut a = e.passive_accumulator();
            if on {
                let passive = e.modes.current(Mode::Free, 0).wk;
                let wk = WkTrack::new(dt, method, &passive, (Mode::Free, 0), &x0);
                a.wk = Some(Box::new(wk));
            }
            a
        })
        .collect()
}

/// What the lanes' samples need: each lane's static tyre force, and whether settling is
/// timed.
fn sample_ctx(engines: &[Engine]) -> SampleCtx<Lanes<LANES>> {
    let n = engines.len();
    let zero = Lanes::<LANES>::splat(0.0);
    let mut ctx = SampleCtx {
        k: zero,
        neg_fst: zero,
        settle: engines[0].info.settle.is_some(),
    };
    for l in 0..LANES {
        ctx.neg_fst.0[l] = -engines[l.min(n - 1)].info.f_st;
    }
    ctx
}

/// `yes` in the lanes whose `mask` bits are all set, `no` where they are clear, by bits: a
/// select stored back where `no` was read would become a masked store, which AMD machines run
/// slowly on AVX2 (and which the next step's loads wait for).
#[inline(always)]
fn blend(mask: &[u64; LANES], yes: Lanes<LANES>, no: Lanes<LANES>) -> Lanes<LANES> {
    Lanes(std::array::from_fn(|l| {
        f64::from_bits((yes.0[l].to_bits() & mask[l]) | (no.0[l].to_bits() & !mask[l]))
    }))
}

/// Lanes whose state has left every physical bound stop with `Diverged` at time `t` (s).
fn check_divergence(x: &[Lanes<LANES>; 7], failed: &mut [Option<SimError>], t: f64) {
    // Every lane's Σ x² at once, summed in the order `diverged` sums a single run's.
    let mut size = x[0] * x[0];
    for v in &x[1..] {
        size = size + *v * *v;
    }
    for (l, f) in failed.iter_mut().enumerate() {
        if f.is_none() && too_large(size.0[l]) {
            *f = Some(SimError::Diverged { t });
        }
    }
}

/// Bits 0..n set: the batch's first n lanes (n ≤ [`LANES`]).
fn first_lanes(n: usize) -> u8 {
    ((1u16 << n.min(LANES)) - 1) as u8
}

/// Bit l set for every lane l that has not failed.
fn alive(failed: &[Option<SimError>]) -> u8 {
    failed
        .iter()
        .enumerate()
        .fold(0, |m, (l, f)| m | ((f.is_none() as u8) << l))
}

/// What every step needs of each lane's mode, as vectors: whether its node is locked and
/// where (for the snap), its counts at the stop and airborne, and whether it is on a bump
/// stop with bump metrics. Refreshed for the lanes whose events were handled.
struct LaneModes {
    /// All bits set where the lane's node is locked on its stop, else 0 (the snap's blend).
    lock: [u64; LANES],
    /// Stop side × L_h per lane, m (ZH − ZU of a locked node).
    offset: Lanes<LANES>,
    /// Bit l: lane l's node is locked.
    locked: u8,
    /// 1 where the lane is at its stop / airborne, per sample.
    at_stop: [u64; LANES],
    airborne: [u64; LANES],
    /// Samples so far at the stop / airborne.
    at_stop_n: [u64; LANES],
    airborne_n: [u64; LANES],
    /// Bit l: lane l is on a bump stop and reports its force.
    bump: u8,
}

impl LaneModes {
    fn new(mode: &[Mode; LANES], l_h: &[f64], acc: &[Accumulator]) -> LaneModes {
        let zero = Lanes::splat(0.0);
        let mut f = LaneModes {
            lock: [0; LANES],
            offset: zero,
            locked: 0,
            at_stop: [0; LANES],
            airborne: [0; LANES],
            at_stop_n: [0; LANES],
            airborne_n: [0; LANES],
            bump: 0,
        };
        f.refresh(first_lanes(acc.len()), mode, l_h, acc);
        f
    }

    /// The lanes in `mask` take their current modes.
    fn refresh(&mut self, mask: u8, mode: &[Mode; LANES], l_h: &[f64], acc: &[Accumulator]) {
        for l in lanes_of(mask) {
            let (m, bit) = (mode[l], 1u8 << l);
            let locked = m.locked();
            self.lock[l] = if locked { u64::MAX } else { 0 };
            self.offset.0[l] = m.side() * l_h[l];
            self.locked = (self.locked & !bit) | ((locked as u8) << l);
            self.at_stop[l] = m.at_stop() as u64;
            self.airborne[l] = m.airborne() as u64;
            let bump = acc[l].bump.is_some() && m.bump_side() != 0.0;
            self.bump = (self.bump & !bit) | ((bump as u8) << l);
        }
    }

    /// One sample of each lane's mode (the state `before` for the bump-stop force).
    #[inline(always)]
    fn count(&mut self, before: &[Lanes<LANES>; 7], mode: &[Mode; LANES], acc: &mut [Accumulator]) {
        for l in 0..LANES {
            self.at_stop_n[l] += self.at_stop[l];
            self.airborne_n[l] += self.airborne[l];
        }
        for l in lanes_of(self.bump) {
            let xl: [f64; 7] = std::array::from_fn(|i| before[i].0[l]);
            acc[l].add_bump(&xl, mode[l]);
        }
    }

    /// A locked node stays exactly on its stop: v_h = v_u, z_h = z_u + side·L_h.
    #[inline(always)]
    fn snap(&self, x: &mut [Lanes<LANES>; 7]) {
        if self.locked != 0 {
            x[VH] = blend(&self.lock, x[VU], x[VH]);
            x[ZH] = blend(&self.lock, x[ZU] + self.offset, x[ZH]);
        }
    }

    /// The counts into each lane's accumulator.
    fn add_counts(&self, acc: &mut [Accumulator]) {
        for (l, a) in acc.iter_mut().enumerate() {
            a.at_stop += self.at_stop_n[l];
            a.airborne += self.airborne_n[l];
        }
    }
}

/// What the batch keeps of each lane's own run: its accumulator, mode and failure, the W_k
/// filter states (one register per state), and which lanes still run (bit l: lane l). Events
/// are handed from here to each lane's engine one lane at a time.
struct LaneRuns {
    acc: Vec<Accumulator>,
    mode: [Mode; LANES],
    failed: Vec<Option<SimError>>,
    g: [Lanes<LANES>; NF],
    live: u8,
}

impl LaneRuns {
    /// Lanes whose screen fired at the step's start (bits of `start`) are settled by their
    /// own engine (a contact that must release, a stop already reached), as a single run
    /// does; `nxw` is the lanes' W_k input column (0 − X_w).
    #[inline(never)]
    fn settle_at_start(
        &mut self,
        engines: &mut [Engine],
        nxw: &mut [Lanes<LANES>; NF],
        start: u8,
        x: &mut [Lanes<LANES>; 7],
        at: At,
    ) {
        for l in lanes_of(start) {
            let mut xs = lane_state(x, l);
            wk_out(&self.g, l, &mut self.acc[l]);
            let done = settle(
                &mut engines[l].modes,
                &mut xs,
                &mut self.mode[l],
                at,
                &mut self.acc[l],
            );
            self.lane_done(l, done.map(|_| ()), x, &xs);
            wk_in(&mut self.g, nxw, l, &self.acc[l]);
        }
    }

    /// Lanes whose screen fired at the step's end (bits of `end`) are stepped again from
    /// `before` through the event by their own engine. `(w, t, dt)`: the held input, the
    /// step's start and length.
    #[inline(never)]
    fn advance_through_events(
        &mut self,
        engines: &mut [Engine],
        nxw: &mut [Lanes<LANES>; NF],
        end: u8,
        x: &mut [Lanes<LANES>; 7],
        before: &[Lanes<LANES>; 7],
        (wn, t, dt): (f64, f64, f64),
    ) {
        for l in lanes_of(end) {
            let mut xs = lane_state(before, l);
            wk_out(&self.g, l, &mut self.acc[l]);
            let m = &mut engines[l].modes;
            let done = advance_series(
                m,
                &mut xs,
                &mut self.mode[l],
                0,
                (wn, t, dt),
                &mut self.acc[l],
            );
            self.lane_done(l, done.map(|_| ()), x, &xs);
            wk_in(&mut self.g, nxw, l, &self.acc[l]);
        }
    }

    /// Lane l's engine handled its event: its new state into the batch, or it stops.
    fn lane_done(
        &mut self,
        l: usize,
        done: Result<(), SimError>,
        x: &mut [Lanes<LANES>; 7],
        xs: &State,
    ) {
        match done {
            Ok(()) => set_lane(x, l, xs),
            Err(e) => {
                self.failed[l] = Some(e);
                self.live &= !(1 << l);
            }
        }
    }
}

/// Each engine's metrics from its lane of the sums (or why it stopped).
fn finish(
    engines: &mut [Engine],
    acc: &mut [Accumulator],
    failed: &mut [Option<SimError>],
    sums: &Sums<Lanes<LANES>>,
    counted: u64,
    t_end: f64,
) -> Vec<Result<Metrics, SimError>> {
    (0..engines.len())
        .map(|l| {
            if let Some(e) = failed[l].take() {
                return Err(e);
            }
            engines[l].check_comfort()?;
            let a = &mut acc[l];
            a.n = counted;
            a.sums = sums.lane(l);
            a.end(t_end);
            a.finish().checked(a.wk.is_some(), t_end)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::step::diverged;

    #[test]
    fn the_lanes_divergence_check_is_a_single_runs() {
        let mut rng = crate::xorshift::Xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = || {
            let b = rng.bits();
            match b % 23 {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => f64::NEG_INFINITY,
                3 => 0.0,
                // Near the bound: Σ x² around 1e12 over seven states.
                4..=8 => crate::xorshift::Xorshift::centred(b) * 8e5,
                _ => crate::xorshift::Xorshift::centred(b) * 10.0,
            }
        };
        let mut hits = 0;
        for _ in 0..2000 {
            let x: [Lanes<LANES>; 7] =
                std::array::from_fn(|_| Lanes(std::array::from_fn(|_| next())));
            let mut failed: Vec<Option<SimError>> = vec![None; LANES];
            check_divergence(&x, &mut failed, 1.5);
            for (l, f) in failed.iter().enumerate() {
                let xl: [f64; 7] = std::array::from_fn(|i| x[i].0[l]);
                assert_eq!(f.is_some(), diverged(&xl), "lane {l}: {xl:?}");
                hits += f.is_some() as usize;
            }
        }
        // Both outcomes occur.
        assert!(hits > 1000 && hits < 15000, "{hits}");
    }
}
