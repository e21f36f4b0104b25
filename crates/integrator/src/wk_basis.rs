//! The W_k filter's response to the road alone, shared by every configuration on that road.
//!
//! The filter state g = f − X z sees the road only through its steps Δw (through a
//! configuration's input column −X_w) and starts from a configuration's rest value g₀, so
//! until a run's first mode or damping change its share of a_w is a sum of unit responses
//! that do not depend on the configuration: C g(k) = Σᵢ (−X_w)ᵢ R_i(k) + Σᵢ g₀ᵢ Q_i(k), with
//! R_i the response to a unit input column e_i and Q_i the free response from g = e_i. A sweep
//! computes R (and Q when the road starts off zero) once per road and method; a configuration
//! then pays eight multiply-adds per step for its a_w instead of the filter's forty.

use hvrs_model::comfort::NF;
use hvrs_model::config::Method;

use crate::comfort::WkStep;
use crate::lanes::{Lane, Lanes};
use crate::wk_lanes::{WkLanes, L8};

/// One step's unit responses (R_i or Q_i, i over the filter's states).
pub type Rows = [f64; NF];

/// A run of steps' R rows and, where kept, their Q rows.
pub type RowSpan<'a> = (&'a [Rows], Option<&'a [Rows]>);

/// Steps the generator takes at a time.
pub const BASIS_BLOCK: usize = 256;

/// r·z = 0 for a block of unit filters (their output is C g alone).
static NO_RZ: [L8; BASIS_BLOCK] = [Lanes([0.0; 8]); BASIS_BLOCK];

/// The unit filters that produce R and Q step by step: lane i of `r` is the filter driven
/// through the unit input column e_i, lane i of `q` the free filter from g = e_i. Every path
/// (a shared series, a batch on its own, a single run) steps them with this code, so R and Q
/// have the same bits wherever they are made.
#[derive(Debug, Clone)]
pub struct BasisGen {
    r: [L8; NF],
    q: [L8; NF],
    unit: [L8; NF],
    w_prev: f64,
}

impl Default for BasisGen {
    fn default() -> Self {
        Self::new()
    }
}

impl BasisGen {
    /// The unit filters at rest before the first input (the road input before it is 0).
    pub fn new() -> BasisGen {
        let unit: [L8; NF] = std::array::from_fn(|i| {
            let mut v = L8::splat(0.0);
            v.0[i] = 1.0;
            v
        });
        BasisGen {
            r: [L8::splat(0.0); NF],
            q: unit,
            unit,
            w_prev: 0.0,
        }
    }

    /// The next `w.len()` (≤ [`BASIS_BLOCK`]) steps of road input `w` (m/s): R(k) into `r`, and
    /// Q(k) into `q` when given (the free filters are stepped only then, so a caller that asks
    /// for Q must ask from the first step on).
    ///
    /// # Safety
    /// The CPU must have K's instruction set and the caller be compiled with it.
    #[inline(always)]
    pub unsafe fn fill<K: WkLanes>(
        &mut self,
        step: &WkStep,
        w: &[f64],
        r: &mut [[f64; NF]],
        q: Option<&mut [[f64; NF]]>,
    ) {
        let n = w.len();
        assert!(
            n <= BASIS_BLOCK && r.len() >= n,
            "a basis block of {n} steps"
        );
        let mut dw = [0.0; BASIS_BLOCK];
        for (d, &wn) in dw.iter_mut().zip(w) {
            *d = wn - self.w_prev;
            self.w_prev = wn;
        }
        let zero = &NO_RZ[..n];
        let mut out = [L8::splat(0.0); BASIS_BLOCK];
        // SAFETY: per the caller.
        unsafe {
            K::block(
                step,
                &mut self.r,
                &self.unit,
                &dw[..n],
                &zero[..n],
                &mut out[..n],
            )
        };
        for (row, o) in r.iter_mut().zip(&out[..n]) {
            *row = o.0;
        }
        if let Some(q) = q {
            let none = [L8::splat(0.0); NF];
            // SAFETY: per the caller.
            unsafe {
                K::block(
                    step,
                    &mut self.q,
                    &none,
                    &dw[..n],
                    &zero[..n],
                    &mut out[..n],
                )
            };
            for (row, o) in q.iter_mut().zip(&out[..n]) {
                *row = o.0;
            }
        }
    }
}

/// [`BasisGen`] one step at a time, for a single run (and a batch of event lanes). A unit
/// filter's states outside its own 2×2 block stay +0 in [`BasisGen::fill`] (their inputs are
/// zero, and +0 plus a zero is +0), and a +0 term changes no fused sum, so each unit filter
/// keeps only its block's two states, side by side over the eight unit filters: eleven lane
/// operations per step instead of the full filter's forty-one, to the same bits (tested).
#[derive(Debug, Clone)]
pub struct BasisOne {
    /// Unit filter i's own block states (g_b, g_{b+1}) in lane i, b = 2⌊i/2⌋, driven
    /// through e_i.
    r: [L8; 2],
    /// The free filters' block states, from g = e_i.
    q: [L8; 2],
    /// Lane i: 1 where state b + j is the unit filter's input (i = b + j), else 0.
    unit: [L8; 2],
    /// Lane i: C and the rows of E_f of its block (c_b, c_{b+1}; E_{b+j} = (e0, e1)).
    c: [L8; 2],
    e: [[L8; 2]; 2],
    w_prev: f64,
}

impl BasisOne {
    /// At rest before the first input, as [`BasisGen::new`], for the filter's `step`.
    pub fn new(step: &WkStep) -> BasisOne {
        let lanes = |f: &dyn Fn(usize) -> f64| Lanes(std::array::from_fn(f));
        let unit = [
            lanes(&|i| (i % 2 == 0) as u8 as f64),
            lanes(&|i| (i % 2 == 1) as u8 as f64),
        ];
        let b = |i: usize| 2 * (i / 2);
        BasisOne {
            r: [L8::splat(0.0); 2],
            q: unit,
            unit,
            c: [lanes(&|i| step.c[b(i)]), lanes(&|i| step.c[b(i) + 1])],
            e: [
                [lanes(&|i| step.e[b(i)][0]), lanes(&|i| step.e[b(i)][1])],
                [
                    lanes(&|i| step.e[b(i) + 1][0]),
                    lanes(&|i| step.e[b(i) + 1][1]),
                ],
            ],
            w_prev: 0.0,
        }
    }

    /// The step's start with road input `w` (m/s): R(k) and, when `free`, Q(k) (else zeros);
    /// a caller that asks for Q must ask from the first step on. [`BasisOne::advance`] ends
    /// the step.
    #[inline(always)]
    pub fn enter(&mut self, w: f64, free: bool) -> ([f64; NF], [f64; NF]) {
        let dw = L8::splat(w - self.w_prev);
        self.w_prev = w;
        // `enter` with the unit column (1 × Δw + g on its entry, 0 × Δw + g on the other).
        for j in 0..2 {
            self.r[j] = self.unit[j].fma(dw, self.r[j]);
        }
        let r = self.output(&self.r).0;
        let q = if free {
            self.output(&self.q).0
        } else {
            [0.0; NF]
        };
        (r, q)
    }

    /// `WkLanes::output` of the unit filters with r·z = 0: the fused chain from +0 over
    /// their blocks.
    #[inline(always)]
    fn output(&self, g: &[L8; 2]) -> L8 {
        self.c[1].fma(g[1], self.c[0].fma(g[0], L8::splat(0.0))) + L8::splat(0.0)
    }

    /// The unit filters over the whole step: g ← g + (E₀ g_b + E₁ g_{b+1}).
    #[inline(always)]
    pub fn advance(&mut self, free: bool) {
        block_advance(&self.e, &mut self.r);
        if free {
            block_advance(&self.e, &mut self.q);
        }
    }

    /// g of a run with input column `nxw` (0 − X_w) and rest state `g0` at this point of the
    /// step, from the unit filters' states (the Q part when `free`).
    pub fn state(&self, nxw: &[f64; NF], g0: &[f64; NF], free: bool) -> [f64; NF] {
        std::array::from_fn(|s| {
            let (b, j) = (2 * (s / 2), s % 2);
            let (r, q) = (&self.r[j].0, &self.q[j].0);
            let mut v = nxw[b] * r[b] + nxw[b + 1] * r[b + 1];
            if free {
                v += g0[b] * q[b] + g0[b + 1] * q[b + 1];
            }
            v
        })
    }
}

/// `WkLanes::advance` of the unit filters' blocks: g ← g + (E₀ g_b + E₁ g_{b+1}).
#[inline(always)]
fn block_advance(e: &[[L8; 2]; 2], g: &mut [L8; 2]) {
    let g0 = *g;
    for j in 0..2 {
        g[j] = g0[j] + e[j][0].fma(g0[0], e[j][1] * g0[1]);
    }
}

crate::simd_dispatch! {
    fn fill_dispatched(
        gen: &mut BasisGen,
        step: &WkStep,
        w: &[f64],
        r: &mut [[f64; NF]],
        q: Option<&mut [[f64; NF]]>,
    ) -> () => fill_impl, with step
}

#[inline(always)]
fn fill_impl<K: WkLanes>(
    gen: &mut BasisGen,
    step: &WkStep,
    w: &[f64],
    r: &mut [[f64; NF]],
    q: Option<&mut [[f64; NF]]>,
    _variant: K,
) {
    // SAFETY: K is the variant this copy is compiled for (`fill_dispatched`).
    unsafe { gen.fill::<K>(step, w, r, q) }
}

/// R (and Q) over a whole road, for every configuration of a sweep on it.
#[derive(Debug, Clone)]
pub struct WkBasis {
    /// The inputs it was made from (address and length): a series is only ever used with them.
    inputs: (usize, usize),
    dt_bits: u64,
    method: Method,
    r: Vec<[f64; NF]>,
    q: Option<Vec<[f64; NF]>>,
}

/// The largest series a sweep keeps, bytes; a longer road's batches make their own block by
/// block (the same bits, a little slower).
pub const MAX_BASIS_BYTES: usize = 128 << 20;

impl WkBasis {
    /// The series over road inputs `w` (m/s) at step `dt` (s) with the filter's step of
    /// `method`, with Q when `free`; None when it would take more than [`MAX_BASIS_BYTES`].
    pub fn new(w: &[f64], dt: f64, method: Method, free: bool) -> Option<WkBasis> {
        let bytes = w
            .len()
            .checked_mul(std::mem::size_of::<[f64; NF]>() * (1 + free as usize))?;
        if bytes > MAX_BASIS_BYTES {
            return None;
        }
        let step = WkStep::standard(dt, method);
        let mut gen = BasisGen::new();
        let mut r = vec![[0.0; NF]; w.len()];
        let mut q = free.then(|| vec![[0.0; NF]; w.len()]);
        for (b, block) in w.chunks(BASIS_BLOCK).enumerate() {
            let at = b * BASIS_BLOCK..b * BASIS_BLOCK + block.len();
            let qb = q.as_mut().map(|q| &mut q[at.clone()]);
            fill_dispatched(&mut gen, &step, block, &mut r[at], qb);
        }
        Some(WkBasis {
            inputs: (w.as_ptr() as usize, w.len()),
            dt_bits: dt.to_bits(),
            method,
            r,
            q,
        })
    }

    /// The rows of steps 0..n from the series among `bases` that was made from the inputs
    /// `w` themselves, at this step and method (with Q when `free`): what a batch uses instead
    /// of making its own.
    pub fn shared_rows<'a>(
        bases: &[&'a WkBasis],
        w: &[f64],
        (dt, method): (f64, Method),
        free: bool,
        n: usize,
    ) -> Option<RowSpan<'a>> {
        bases
            .iter()
            .filter(|b| b.of(w))
            .find_map(|&b| b.rows(dt, method, free, 0, n))
    }

    /// Whether this is the series of the inputs `w` themselves (the same slice).
    pub fn of(&self, w: &[f64]) -> bool {
        self.inputs == (w.as_ptr() as usize, w.len())
    }

    /// The series' rows from step `first` on, `n` of them, when it is the series of this
    /// step, method and length at least (and has Q when `free`).
    pub fn rows(
        &self,
        dt: f64,
        method: Method,
        free: bool,
        first: usize,
        n: usize,
    ) -> Option<RowSpan<'_>> {
        let fits = self.dt_bits == dt.to_bits()
            && self.method == method
            && first + n <= self.r.len()
            && (!free || self.q.is_some());
        fits.then(|| {
            (
                &self.r[first..first + n],
                self.q.as_ref().map(|q| &q[first..first + n]),
            )
        })
    }
}

/// a_w before a run's first mode change: r·z + Σᵢ (−X_w)ᵢ R_i + Σᵢ g₀ᵢ Q_i (the Q terms when
/// `free`), one fused chain in this order, for one run or a batch's lanes alike.
#[inline(always)]
pub fn superposed<L: Lane>(
    rz: L,
    nxw: &[L; NF],
    r: &[f64; NF],
    g0: &[L; NF],
    q: Option<&[f64; NF]>,
) -> L {
    let mut acc = rz;
    for i in 0..NF {
        acc = nxw[i].fma(L::splat(r[i]), acc);
    }
    if let Some(q) = q {
        for i in 0..NF {
            acc = g0[i].fma(L::splat(q[i]), acc);
        }
    }
    acc
}

/// Whether a rest state needs the free responses Q (some entry is not zero).
pub fn needs_free(g0: &[f64; NF]) -> bool {
    g0.iter().any(|&v| v != 0.0)
}

/// Lanes' view of [`needs_free`].
pub fn lanes_need_free(g0: &[Lanes<8>; NF]) -> bool {
    g0.iter().any(|v| v.0.iter().any(|&x| x != 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::PortableStep;
    use crate::xorshift::Xorshift;

    #[test]
    fn the_shared_series_the_blocks_and_single_steps_have_the_same_bits() {
        // A road of random steps, not a whole number of blocks; R and Q made three ways:
        // the single-step form keeps only each unit filter's own block.
        let mut rng = Xorshift(0x9e37_79b9_7f4a_7c15);
        // Some steps hold the input (Δw = 0), and the road starts at rest.
        let mut w: Vec<f64> = (0..1000)
            .map(|_| 0.3 * Xorshift::centred(rng.bits()))
            .collect();
        for k in (0..1000).step_by(7) {
            w[k] = if k == 0 { 0.0 } else { w[k - 1] };
        }
        let dt = 1e-3;
        for method in [Method::Exact, Method::Rk4] {
            let basis = WkBasis::new(&w, dt, method, true).expect("small");
            let step = WkStep::standard(dt, method);
            let mut one = BasisOne::new(&step);
            let mut blocks = BasisGen::new();
            let (mut r, mut q) = ([[0.0; NF]; BASIS_BLOCK], [[0.0; NF]; BASIS_BLOCK]);
            for (b, block) in w.chunks(100).enumerate() {
                let n = block.len();
                // SAFETY: the portable variant runs on any CPU.
                unsafe {
                    blocks.fill::<PortableStep>(&step, block, &mut r[..n], Some(&mut q[..n]))
                };
                let (rs, qs) = basis
                    .rows(dt, method, true, b * 100, n)
                    .expect("the series of this road");
                for k in 0..n {
                    let (r1, q1) = one.enter(block[k], true);
                    one.advance(true);
                    assert_eq!(
                        r1.map(f64::to_bits),
                        rs[k].map(f64::to_bits),
                        "R {method:?} {k}"
                    );
                    assert_eq!(q1.map(f64::to_bits), qs.expect("Q")[k].map(f64::to_bits));
                    assert_eq!(r[k].map(f64::to_bits), rs[k].map(f64::to_bits));
                    assert_eq!(q[k].map(f64::to_bits), qs.expect("Q")[k].map(f64::to_bits));
                }
            }
            // Another step, method, length or a series without Q is not this one.
            assert!(basis.rows(2e-3, method, true, 0, 10).is_none());
            assert!(basis.rows(dt, method, true, 990, 11).is_none());
            let plain = WkBasis::new(&w, dt, method, false).expect("small");
            assert!(plain.rows(dt, method, true, 0, 10).is_none());
            assert!(basis.of(&w) && !basis.of(&w[1..]));
        }
        // Q decays from the unit states; R starts at the first step's input.
        let step = WkStep::standard(dt, Method::Exact);
        let (r0, q0) = BasisOne::new(&step).enter(1.0, true);
        assert!(r0.iter().any(|&v| v != 0.0) && q0.iter().any(|&v| v != 0.0));
    }
}
