//! Linear passive configurations advanced side by side, one per SIMD lane (structure of
//! arrays), with the same kernel as a single run: a configuration's row has the same bits
//! batched or alone, and on any instruction set.

use hvrs_model::comfort::NF;

use crate::accumulator::Window;
use crate::accumulator::{accumulate, accumulate_wk, passive_metrics, RunInfo, SampleCtx, Sums};
use crate::comfort::{at_rest, WkMode, WkStep};
use crate::engine::LinearKernel;
use crate::kernel::{step_blocked, Cols, PaddedStep, KR};
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;
use crate::step::diverged;
use crate::wk_lanes::WkLanes;

/// Configurations per batch: one AVX-512 register (two AVX2) per row; wider batches spill registers.
pub const LANES: usize = 8;

/// Outcome of one lane: metrics and final state, or None when the state left the finite range.
pub type LaneResult = Option<(Metrics, [f64; 7])>;

/// Runs up to [`LANES`] kernels that share the damper layout over the same held inputs `w`
/// from road height `z0`, counting samples from `warmup`. The W_k filter's own step follows
/// the method, so kernels of mixed methods run as two batches.
pub fn run_batch(
    kernels: &[LinearKernel],
    w: &[f64],
    z0: f64,
    warmup: u64,
    dt: f64,
) -> Vec<LaneResult> {
    let n = kernels.len();
    if kernels.iter().all(|k| k.method == kernels[0].method) {
        return run_same(kernels, w, z0, warmup, dt);
    }
    let (same, other): (Vec<usize>, Vec<usize>) =
        (0..n).partition(|&i| kernels[i].method == kernels[0].method);
    let pick = |idx: &[usize]| idx.iter().map(|&i| kernels[i]).collect::<Vec<_>>();
    let (a, b) = (
        run_same(&pick(&same), w, z0, warmup, dt),
        run_same(&pick(&other), w, z0, warmup, dt),
    );
    let mut out = vec![None; n];
    for (i, r) in same.iter().zip(a).chain(other.iter().zip(b)) {
        out[*i] = r;
    }
    out
}

crate::simd_dispatch! {
    fn run_same(kernels: &[LinearKernel], w: &[f64], z0: f64, warmup: u64, dt: f64) -> Vec<LaneResult> => run_batch_impl, with step
}

#[inline(always)]
fn run_batch_impl<K: WkLanes + PaddedStep>(
    kernels: &[LinearKernel],
    w: &[f64],
    z0: f64,
    warmup: u64,
    dt: f64,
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
    let mut x0 = [0.0; 7];
    x0[6] = z0;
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
        lanes.run::<K, true>(w, z0, warmup, dt)
    } else {
        lanes.run::<K, false>(w, z0, warmup, dt)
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
            finite.then(|| {
                (
                    passive_metrics(&s, counted, k.share, (k.duty, k.c_s), &info),
                    xf,
                )
            })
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
    xw: [Lanes<LANES>; NF],
    g: [Lanes<LANES>; NF],
    wk_step: WkStep,
    lower: usize,
    has_node: bool,
}

/// Steps per block: the vehicle pass stores each step's r·z, then the filter pass takes the
/// block (two short loops keep their few live values in registers; one long loop spills).
const BLOCK: usize = 256;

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
    ) -> (Sums<Lanes<LANES>>, [Lanes<LANES>; 7]) {
        // Locals, so that nothing the loop writes can alias what it reads.
        let cols = self.cols;
        let (c_s, lower, has_node) = (self.c_s, self.lower, self.has_node);
        let mut ctx = SampleCtx {
            k: Lanes::splat(0.0),
            neg_fst: self.neg_fst,
            settle: self.settle,
        };
        let mut x = [Lanes::<LANES>::splat(0.0); 7];
        x[6] = Lanes::splat(z0);
        let mut sums = Sums::<Lanes<LANES>>::zero();
        let mut filter = FilterPass {
            g: self.g,
            // 0 − X_w once for the run (the generic step computes it every step: the same bits).
            nxw: self.xw.map(|v| Lanes::splat(0.0) - v),
            step: self.wk_step,
            window: Window::new(dt),
            w_prev: 0.0,
            dw: [0.0; BLOCK],
            a: [Lanes::splat(0.0); BLOCK],
        };
        let warm = (warmup as usize).min(w.len());
        let mut rz = [Lanes::<LANES>::splat(0.0); BLOCK];
        for (b, block) in w.chunks(BLOCK).enumerate() {
            let first = b * BLOCK;
            for (k, &wn) in block.iter().enumerate() {
                let wl = Lanes::splat(wn);
                if first + k < warm {
                    step_blocked::<_, { KR - 1 }>(&cols, &mut x, wl, K::ROWS_TOGETHER);
                    continue;
                }
                let before = x;
                let y = if WK {
                    step_blocked::<_, KR>(&cols, &mut x, wl, K::ROWS_TOGETHER)
                } else {
                    step_blocked::<_, { KR - 1 }>(&cols, &mut x, wl, K::ROWS_TOGETHER)
                };
                ctx.k = Lanes::splat((first + k - warm) as f64);
                accumulate(&mut sums, &before, &y, lower, c_s, has_node, &ctx);
                rz[k] = y[3];
            }
            if WK {
                let counted = warm.saturating_sub(first).min(block.len());
                filter.block::<K>(block, &rz[..block.len()], counted, &mut sums);
            }
        }
        (sums, x)
    }
}

/// The W_k filter of a batch's lanes over blocks of steps (it depends on the vehicle only
/// through r·z, and on the road through its steps Δw).
struct FilterPass {
    g: [Lanes<LANES>; NF],
    /// 0 − X_w per lane.
    nxw: [Lanes<LANES>; NF],
    step: WkStep,
    window: Window<Lanes<LANES>>,
    w_prev: f64,
    /// A block's road input steps Δw, m/s (each block writes what it reads).
    dw: [f64; BLOCK],
    /// A block's a_w, m/s² (likewise).
    a: [Lanes<LANES>; BLOCK],
}

impl FilterPass {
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
        for (d, &wn) in self.dw.iter_mut().zip(w) {
            *d = wn - self.w_prev;
            self.w_prev = wn;
        }
        // The filter over the whole block first (its state in registers), then the sums.
        let (dw, a) = (&self.dw[..n], &mut self.a[..n]);
        // SAFETY: K is the variant this copy of the loop is compiled for (`run_same`).
        unsafe { K::block(&self.step, &mut self.g, &self.nxw, dw, &rz[..n], a) };
        let mut s = *sums;
        for &ak in &self.a[from.min(n)..n] {
            accumulate_wk(&mut s, ak, &mut self.window);
        }
        *sums = s;
    }
}
