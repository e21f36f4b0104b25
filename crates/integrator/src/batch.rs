//! Linear passive configurations advanced side by side, one per SIMD lane (structure of
//! arrays), with the same kernel as a single run: a configuration's row has the same bits
//! batched or alone, and on any instruction set.

use crate::accumulator::{accumulate, passive_metrics, Sums};
use crate::engine::LinearKernel;
use crate::kernel::{step, Cols, KR};
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;
use crate::step::diverged;

/// Configurations per batch: one AVX-512 register (two AVX2) per row; wider batches spill registers.
pub const LANES: usize = 8;

/// Outcome of one lane: metrics and final state, or None when the state left the finite range.
pub type LaneResult = Option<(Metrics, [f64; 7])>;

// Runs up to LANES kernels sharing the damper layout (`lower`, `has_node`) over the same held
// inputs `w` from road height `z0`, counting samples from `warmup`.
crate::simd_dispatch! {
    #[doc = "Runs up to [`LANES`] kernels that share the damper layout over the same held inputs."]
    pub fn run_batch(kernels: &[LinearKernel], w: &[f64], z0: f64, warmup: u64, dt: f64) -> Vec<LaneResult> => run_batch_impl
}

#[inline(always)]
fn run_batch_impl(
    kernels: &[LinearKernel],
    w: &[f64],
    z0: f64,
    warmup: u64,
    dt: f64,
) -> Vec<LaneResult> {
    let n = kernels.len();
    assert!(n > 0 && n <= LANES, "batch of {n}");
    let lower = kernels[0].lower;
    let has_node = kernels[0].has_node;
    // Unused lanes repeat the first kernel; their results are dropped.
    let pick = |l: usize| &kernels[l.min(n - 1)];
    let mut cols: Cols<Lanes<LANES>> = [[Lanes::splat(0.0); KR]; 9];
    for (j, col) in cols.iter_mut().enumerate() {
        for (r, cell) in col.iter_mut().enumerate() {
            for l in 0..LANES {
                cell.0[l] = pick(l).cols[j][r];
            }
        }
    }
    let mut c_s = Lanes::splat(0.0);
    for l in 0..LANES {
        c_s.0[l] = pick(l).c_s;
    }
    let zero = Lanes::<LANES>::splat(0.0);
    let mut x = [zero; 7];
    x[6] = Lanes::splat(z0);
    let mut sums = Sums::<Lanes<LANES>>::zero();
    let warm = (warmup as usize).min(w.len());
    for &wn in &w[..warm] {
        step(&cols, &mut x, Lanes::splat(wn));
    }
    for &wn in &w[warm..] {
        let before = x;
        let y = step(&cols, &mut x, Lanes::splat(wn));
        accumulate(&mut sums, &before, &y, lower, c_s, has_node);
    }
    let counted = (w.len() - warm) as u64;
    (0..n)
        .map(|l| {
            let s = sums.lane(l);
            let xf: [f64; 7] = std::array::from_fn(|i| x[i].0[l]);
            let finite = !diverged(&xf);
            let k = &kernels[l];
            finite.then(|| {
                (
                    passive_metrics(&s, counted, k.share, (k.duty, k.c_s), k.g_j, dt),
                    xf,
                )
            })
        })
        .collect()
}
