//! Linear passive configurations advanced side by side, one per SIMD lane (structure of
//! arrays), with the same kernel as a single run: a configuration's row has the same bits
//! batched or alone, and on any instruction set.

use hvrs_model::comfort::NF;
use hvrs_model::config::Method;

use crate::accumulator::Window;
use crate::accumulator::{
    accumulate_start, accumulate_wk_at, passive_metrics, RunInfo, SampleCtx, StartState, Sums,
};
use crate::comfort::{at_rest, WkMode, WkStep};
use crate::engine::LinearKernel;
use crate::kernel::{step_blocked, Cols, PaddedStep, KR};
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;
use crate::step::diverged;
use crate::wk_basis::{lanes_need_free, superposed, BasisGen, RowSpan, WkBasis};
use crate::wk_lanes::WkLanes;

/// Configurations per batch: one AVX-512 register (two AVX2) per row; wider batches spill registers.
pub const LANES: usize = 8;

/// Outcome of one lane: metrics and final state, or None when the state left the finite range.
pub type LaneResult = Option<(Metrics, [f64; 7])>;

/// Runs up to [`LANES`] kernels that share the damper layout over the same held inputs `w`
/// from road height `z0`, counting samples from `warmup`. The W_k filter's own step follows
/// the method, so kernels of mixed methods run as two batches. `basis` is the road's shared
/// W_k response ([`WkBasis`]), used where it is of this road's step and method; without it
/// the batch makes its own, to the same bits.
pub fn run_batch(
    kernels: &[LinearKernel],
    w: &[f64],
    z0: f64,
    warmup: u64,
    dt: f64,
    basis: &[&WkBasis],
) -> Vec<LaneResult> {
    let n = kernels.len();
    if kernels.iter().all(|k| k.method == kernels[0].method) {
        return run_same(kernels, w, z0, warmup, dt, basis);
    }
    let (same, other): (Vec<usize>, Vec<usize>) =
        (0..n).partition(|&i| kernels[i].method == kernels[0].method);
    let pick = |idx: &[usize]| idx.iter().map(|&i| kernels[i]).collect::<Vec<_>>();
    let (a, b) = (
        run_same(&pick(&same), w, z0, warmup, dt, basis),
        run_same(&pick(&other), w, z0, warmup, dt, basis),
    );
    let mut out = vec![None; n];
    for (i, r) in same.iter().zip(a).chain(other.iter().zip(b)) {
        out[*i] = r;
    }
    out
}

crate::simd_dispatch! {
    fn run_same(kernels: &[LinearKernel], w: &[f64], z0: f64, warmup: u64, dt: f64, basis: &[&WkBasis]) -> Vec<LaneResult> => run_batch_impl, with step
}

#[inline(always)]
fn run_batch_impl<K: WkLanes + PaddedStep>(
    kernels: &[LinearKernel],
    w: &[f64],
    z0: f64,
    warmup: u64,
    dt: f64,
    basis: &[&WkBasis],
    _variant: K,
) -> Vec<LaneResult> {
    let n = kernels.len();
    assert!(n > 0 && n <= LANES, "batch of {n}");
    // Unused lanes repeat the first kernel; their results are dropped.
    let pick = |l: usize| &kernels[l.min(n - 1)];
    let mut lanes = BatchLanes {
        cols: [[Lanes::splat(0.0); KR]; 9],
        c_s: Lanes::splat(0.0),
        neg_fst: Lanes::splat(0.0),
        settle: kernels[0].info.settle.is_some(),
        xw: [Lanes::splat(0.0); NF],
        g: [Lanes::splat(0.0); NF],
        wk_step: WkStep::standard(dt, kernels[0].method),
        method: kernels[0].method,
        lower: kernels[0].lower,
        has_node: kernels[0].has_node,
    };
    for (j, col) in lanes.cols.iter_mut().enumerate() {
        for (r, cell) in col.iter_mut().enumerate() {
            for l in 0..LANES {
                cell.0[l] = pick(l).cols[j][r];
            }
        }
    }
    let x0 = hvrs_model::plant::rest_state(z0);
    for l in 0..LANES {
        let k = pick(l);
        lanes.c_s.0[l] = k.c_s;
        lanes.neg_fst.0[l] = -k.info.f_st;
        let wk = k.wk.unwrap_or(WkMode::ZERO);
        let (xw, g) = (wk.input_column(), at_rest(&wk, &x0));
        for i in 0..NF {
            lanes.xw[i].0[l] = xw[i];
            lanes.g[i].0[l] = g[i];
        }
    }
    let comfort = kernels.iter().any(|k| k.wk.is_some());
    let (sums, x) = if comfort {
        lanes.run::<K, true>(w, z0, warmup, dt, basis)
    } else {
        lanes.run::<K, false>(w, z0, warmup, dt, basis)
    };
    let counted = (w.len() - (warmup as usize).min(w.len())) as u64;
    (0..n)
        .map(|l| {
            let s = sums.lane(l);
            let xf: [f64; 7] = std::array::from_fn(|i| x[i].0[l]);
            let finite = !diverged(&xf);
            let k = &kernels[l];
            let info = RunInfo {
                comfort: k.wk.is_some(),
                ..k.info
            };
            let m = passive_metrics(&s, counted, k.share, (k.duty, k.c_s), &info);
            (finite && m.non_finite(info.comfort).is_none()).then_some((m, xf))
        })
        .collect()
}

/// The lanes of a batch: kernels, damping, the W_k filter's input column and state.
struct BatchLanes {
    cols: Cols<Lanes<LANES>>,
    c_s: Lanes<LANES>,
    /// −F_st per lane, N.
    neg_fst: Lanes<LANES>,
    /// The road is transient: track the settling.
    settle: bool,
    /// X_w per lane (the input column of the W_k filter's g).
    xw: [Lanes<LANES>; NF],
    /// g at rest per lane.
    g: [Lanes<LANES>; NF],
    wk_step: WkStep,
    method: Method,
    lower: usize,
    has_node: bool,
}

/// Steps per block: the vehicle pass stores each step's r·z, then the filter pass takes the
/// block (two short loops keep their few live values in registers; one long loop spills).
const BLOCK: usize = crate::wk_basis::BASIS_BLOCK;

impl BatchLanes {
    /// Every step over the inputs, the comfort sums taken when `WK`: the sums and the final
    /// state. Each lane does what a single run does, in the same order.
    #[inline(always)]
    fn run<K: WkLanes + PaddedStep, const WK: bool>(
        &self,
        w: &[f64],
        z0: f64,
        warmup: u64,
        dt: f64,
        basis: &[&WkBasis],
    ) -> (Sums<Lanes<LANES>>, [Lanes<LANES>; 7]) {
        // Locals, so that nothing the loop writes can alias what it reads.
        let cols = self.cols;
        let (c_s, lower, has_node) = (self.c_s, self.lower, self.has_node);
        let mut ctx = SampleCtx {
            k: Lanes::splat(0.0),
            neg_fst: self.neg_fst,
            settle: self.settle,
        };
        let x0 = hvrs_model::plant::rest_state(z0);
        let mut x: [Lanes<LANES>; 7] = std::array::from_fn(|i| Lanes::splat(x0[i]));
        let mut sums = Sums::<Lanes<LANES>>::zero();
        let free = lanes_need_free(&self.g);
        let mut filter = FilterPass {
            // 0 − X_w once for the run.
            nxw: self.xw.map(|v| Lanes::splat(0.0) - v),
            g0: self.g,
            free,
            stored: WkBasis::shared_rows(basis, w, (dt, self.method), free, w.len()),
            step: self.wk_step,
            gen: BasisGen::new(),
            window: Window::new(dt),
            next: 0,
            r: [[0.0; NF]; BLOCK],
            q: [[0.0; NF]; BLOCK],
        };
        let warm = (warmup as usize).min(w.len());
        let mut rz = [Lanes::<LANES>::splat(0.0); BLOCK];
        for (b, block) in w.chunks(BLOCK).enumerate() {
            let first = b * BLOCK;
            // The block's warm-up steps, then its counted ones: two loops, so that the counted
            // loop holds one step whatever the compiler makes of a test inside it.
            let counted = warm.saturating_sub(first).min(block.len());
            for &wn in &block[..counted] {
                step_blocked::<_, { KR - 1 }>(&cols, &mut x, Lanes::splat(wn), K::ROWS_TOGETHER);
            }
            for (k, &wn) in block.iter().enumerate().skip(counted) {
                let wl = Lanes::splat(wn);
                let start = StartState::of(&x, lower);
                let y = if WK {
                    step_blocked::<_, KR>(&cols, &mut x, wl, K::ROWS_TOGETHER)
                } else {
                    step_blocked::<_, { KR - 1 }>(&cols, &mut x, wl, K::ROWS_TOGETHER)
                };
                ctx.k = Lanes::splat((first + k - warm) as f64);
                // The batch's sums stay in registers: peaks in one instruction each.
                accumulate_start::<_, true>(&mut sums, start, &y, c_s, has_node, &ctx);
                rz[k] = y[3];
            }
            if WK {
                filter.block::<K>(block, &rz[..block.len()], counted, &mut sums);
            }
        }
        (sums, x)
    }
}

/// The W_k filter's share of a batch's a_w over blocks of steps, by superposition of the
/// road's unit responses (a linear run never changes mode, so g is the road's alone): r·z +
/// Σᵢ (−X_w)ᵢ R_i + Σᵢ g₀ᵢ Q_i per lane ([`superposed`]).
struct FilterPass<'a> {
    /// 0 − X_w per lane.
    nxw: [Lanes<LANES>; NF],
    /// g at rest per lane.
    g0: [Lanes<LANES>; NF],
    /// Some lane starts with g₀ ≠ 0 (the road starts off zero): the Q terms are needed.
    free: bool,
    /// The road's shared series over the whole run, when it fits.
    stored: Option<RowSpan<'a>>,
    step: WkStep,
    /// Makes the series block by block when there is no shared one.
    gen: BasisGen,
    window: Window<Lanes<LANES>>,
    /// The first step of the next block.
    next: usize,
    /// A block's R and Q rows when made here.
    r: [[f64; NF]; BLOCK],
    q: [[f64; NF]; BLOCK],
}

impl FilterPass<'_> {
    /// One block of inputs `w` with the vehicle's r·z per step; the steps from `from` on are
    /// counted (the earlier ones are warm-up).
    #[inline(always)]
    fn block<K: WkLanes>(
        &mut self,
        w: &[f64],
        rz: &[Lanes<LANES>],
        from: usize,
        sums: &mut Sums<Lanes<LANES>>,
    ) {
        let n = w.len();
        let first = self.next;
        self.next += n;
        let (r, q) = match self.stored {
            Some((r, q)) => (&r[first..first + n], q.map(|q| &q[first..first + n])),
            None => {
                let q = self.free.then_some(&mut self.q[..n]);
                // SAFETY: K is the variant this copy of the loop is compiled for (`run_same`).
                unsafe { self.gen.fill::<K>(&self.step, w, &mut self.r[..n], q) };
                (&self.r[..n], self.free.then_some(&self.q[..n]))
            }
        };
        let (nxw, g0) = (&self.nxw, &self.g0);
        // a_w and its sums step by step over runs of the MTVV window's slots.
        let mut s = *sums;
        let mut k = from.min(n);
        while k < n {
            let ahead = self.window.ahead();
            let m = ahead.len().min(n - k);
            let (rz, r) = (&rz[k..k + m], &r[k..k + m]);
            match q {
                // One loop each, with no test inside (most roads start at zero: no Q).
                None => {
                    for ((&z, rk), slot) in rz.iter().zip(r).zip(&mut ahead[..m]) {
                        accumulate_wk_at::<_, true>(&mut s, superposed(z, nxw, rk, g0, None), slot);
                    }
                }
                Some(q) => {
                    let q = &q[k..k + m];
                    for (((&z, rk), qk), slot) in rz.iter().zip(r).zip(q).zip(&mut ahead[..m]) {
                        accumulate_wk_at::<_, true>(
                            &mut s,
                            superposed(z, nxw, rk, g0, Some(qk)),
                            slot,
                        );
                    }
                }
            }
            self.window.pushed(m);
            k += m;
        }
        *sums = s;
    }
}
