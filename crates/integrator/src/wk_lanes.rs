//! The W_k filter's step for eight lanes of configurations, spelled per instruction set. The
//! generic [`crate::comfort`] code is right for any lane type, but compilers pack its eight
//! filter states across lanes with gathers and scatters, which costs more than the vehicle's
//! step; these keep one register per state. Every variant performs the generic code's
//! operations in its order, so the bits are those of a single run.

// Index loops over states mirror the block layout.
#![allow(clippy::needless_range_loop)]

use hvrs_model::comfort::NF;

use crate::comfort::WkStep;
use crate::kernel::PortableStep;
use crate::lanes::{Lane, Lanes};

/// Eight lanes.
pub type L8 = Lanes<8>;

/// The filter's per-step operations on eight lanes, one variant per instruction set (the same
/// marker types as [`crate::kernel::PaddedStep`]).
pub trait WkLanes {
    /// The road input's step change: g ← (0 − X_w)·Δw + g, per state, given `nxw` = 0 − X_w.
    ///
    /// # Safety
    /// The CPU must have the variant's instruction set and the caller be compiled with it.
    unsafe fn enter(g: &mut [L8; NF], nxw: &[L8; NF], dw: f64);
    /// a_w = C g + r·z (the fused chain from zero, then the sum).
    ///
    /// # Safety
    /// As [`WkLanes::enter`].
    unsafe fn output(step: &WkStep, g: &[L8; NF], rz: L8) -> L8;
    /// The free filter over one step: g ← g + (E₀ g_b + E₁ g_{b+1}).
    ///
    /// # Safety
    /// As [`WkLanes::enter`].
    unsafe fn advance(step: &WkStep, g: &mut [L8; NF]);
    /// [`WkLanes::advance`] at a step's end, then [`WkLanes::enter`] of the next step's
    /// input change `dw`: the same operations, with each state loaded and stored once.
    ///
    /// # Safety
    /// As [`WkLanes::enter`].
    #[inline(always)]
    unsafe fn advance_enter(step: &WkStep, g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        // SAFETY: as the caller's.
        unsafe {
            Self::advance(step, g);
            Self::enter(g, nxw, dw);
        }
    }
    /// A block of steps, each [`WkLanes::enter`] of `dw[k]`, a_w = [`WkLanes::output`] with
    /// `rz[k]` into `out[k]`, then [`WkLanes::advance`]: the same operations, with the state
    /// kept in registers across the block (the per-instruction-set variants).
    ///
    /// # Safety
    /// As [`WkLanes::enter`].
    #[inline(always)]
    unsafe fn block(
        step: &WkStep,
        g: &mut [L8; NF],
        nxw: &[L8; NF],
        dw: &[f64],
        rz: &[L8],
        out: &mut [L8],
    ) {
        for ((&d, &r), a) in dw.iter().zip(rz).zip(out.iter_mut()) {
            // SAFETY: as the caller's.
            unsafe {
                Self::enter(g, nxw, d);
                *a = Self::output(step, g, r);
                Self::advance(step, g);
            }
        }
    }
}

impl WkLanes for PortableStep {
    #[inline(always)]
    unsafe fn enter(g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        for i in 0..NF {
            g[i] = nxw[i].fma(L8::splat(dw), g[i]);
        }
    }
    #[inline(always)]
    unsafe fn output(step: &WkStep, g: &[L8; NF], rz: L8) -> L8 {
        step.output(g) + rz
    }
    #[inline(always)]
    unsafe fn advance(step: &WkStep, g: &mut [L8; NF]) {
        step.advance(g);
    }
}

#[cfg(target_arch = "x86_64")]
impl WkLanes for crate::kernel::Avx512Step {
    #[inline(always)]
    unsafe fn enter(g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        use std::arch::x86_64::*;
        // SAFETY: AVX-512F per the caller; Lanes<8> is 64 bytes, 64-byte aligned.
        unsafe {
            let d = _mm512_set1_pd(dw);
            for i in 0..NF {
                let n = _mm512_load_pd(nxw[i].0.as_ptr());
                let v = _mm512_fmadd_pd(n, d, _mm512_load_pd(g[i].0.as_ptr()));
                _mm512_store_pd(g[i].0.as_mut_ptr(), v);
            }
        }
    }
    #[inline(always)]
    unsafe fn output(step: &WkStep, g: &[L8; NF], rz: L8) -> L8 {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            let mut a = _mm512_setzero_pd();
            for i in 0..NF {
                a = _mm512_fmadd_pd(
                    _mm512_set1_pd(step.c[i]),
                    _mm512_load_pd(g[i].0.as_ptr()),
                    a,
                );
            }
            let mut out = L8::splat(0.0);
            _mm512_store_pd(
                out.0.as_mut_ptr(),
                _mm512_add_pd(a, _mm512_load_pd(rz.0.as_ptr())),
            );
            out
        }
    }
    #[inline(always)]
    unsafe fn advance(step: &WkStep, g: &mut [L8; NF]) {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            let g0: [__m512d; NF] = std::array::from_fn(|i| _mm512_load_pd(g[i].0.as_ptr()));
            for i in 0..NF {
                let b = 2 * (i / 2);
                let t = _mm512_mul_pd(_mm512_set1_pd(step.e[i][1]), g0[b + 1]);
                let d = _mm512_fmadd_pd(_mm512_set1_pd(step.e[i][0]), g0[b], t);
                _mm512_store_pd(g[i].0.as_mut_ptr(), _mm512_add_pd(g0[i], d));
            }
        }
    }
    #[inline(always)]
    unsafe fn advance_enter(step: &WkStep, g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            let dv = _mm512_set1_pd(dw);
            let g0: [__m512d; NF] = std::array::from_fn(|i| _mm512_load_pd(g[i].0.as_ptr()));
            for i in 0..NF {
                let b = 2 * (i / 2);
                let t = _mm512_mul_pd(_mm512_set1_pd(step.e[i][1]), g0[b + 1]);
                let d = _mm512_fmadd_pd(_mm512_set1_pd(step.e[i][0]), g0[b], t);
                let v = _mm512_add_pd(g0[i], d);
                let n = _mm512_load_pd(nxw[i].0.as_ptr());
                _mm512_store_pd(g[i].0.as_mut_ptr(), _mm512_fmadd_pd(n, dv, v));
            }
        }
    }

    #[inline(always)]
    unsafe fn block(
        step: &WkStep,
        g: &mut [L8; NF],
        nxw: &[L8; NF],
        dw: &[f64],
        rz: &[L8],
        out: &mut [L8],
    ) {
        use std::arch::x86_64::*;
        // SAFETY: as above; the loop performs `enter`, `output` and `advance` in their order.
        unsafe {
            let c: [__m512d; NF] = std::array::from_fn(|i| _mm512_set1_pd(step.c[i]));
            let e0: [__m512d; NF] = std::array::from_fn(|i| _mm512_set1_pd(step.e[i][0]));
            let e1: [__m512d; NF] = std::array::from_fn(|i| _mm512_set1_pd(step.e[i][1]));
            let n: [__m512d; NF] = std::array::from_fn(|i| _mm512_load_pd(nxw[i].0.as_ptr()));
            let mut v: [__m512d; NF] = std::array::from_fn(|i| _mm512_load_pd(g[i].0.as_ptr()));
            for ((&d, r), a) in dw.iter().zip(rz).zip(out.iter_mut()) {
                let d = _mm512_set1_pd(d);
                for i in 0..NF {
                    v[i] = _mm512_fmadd_pd(n[i], d, v[i]);
                }
                let mut acc = _mm512_setzero_pd();
                for i in 0..NF {
                    acc = _mm512_fmadd_pd(c[i], v[i], acc);
                }
                _mm512_store_pd(
                    a.0.as_mut_ptr(),
                    _mm512_add_pd(acc, _mm512_load_pd(r.0.as_ptr())),
                );
                let v0 = v;
                for i in 0..NF {
                    let b = 2 * (i / 2);
                    let t = _mm512_mul_pd(e1[i], v0[b + 1]);
                    v[i] = _mm512_add_pd(v0[i], _mm512_fmadd_pd(e0[i], v0[b], t));
                }
            }
            for i in 0..NF {
                _mm512_store_pd(g[i].0.as_mut_ptr(), v[i]);
            }
        }
    }
}

/// The lanes `h..h + 4` of every state after the free filter's step, g + (E₀ g_b + E₁ g_{b+1}),
/// in registers (AVX2).
///
/// # Safety
/// AVX2 and FMA, as [`WkLanes::enter`]; `h` is 0 or 4.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn advanced_half(step: &WkStep, g: &[L8; NF], h: usize) -> [std::arch::x86_64::__m256d; NF] {
    use std::arch::x86_64::*;
    // SAFETY: per the caller; each half is 32 bytes inside a 64-byte lane set.
    unsafe {
        let g0: [__m256d; NF] = std::array::from_fn(|i| _mm256_load_pd(g[i].0.as_ptr().add(h)));
        std::array::from_fn(|i| {
            let b = 2 * (i / 2);
            let t = _mm256_mul_pd(_mm256_set1_pd(step.e[i][1]), g0[b + 1]);
            let d = _mm256_fmadd_pd(_mm256_set1_pd(step.e[i][0]), g0[b], t);
            _mm256_add_pd(g0[i], d)
        })
    }
}

#[cfg(target_arch = "x86_64")]
impl WkLanes for crate::kernel::Avx2Step {
    #[inline(always)]
    unsafe fn enter(g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        use std::arch::x86_64::*;
        // SAFETY: AVX2 and FMA per the caller; each half is 32 bytes inside a 64-byte lane set.
        unsafe {
            let d = _mm256_set1_pd(dw);
            for i in 0..NF {
                for h in [0, 4] {
                    let n = _mm256_load_pd(nxw[i].0.as_ptr().add(h));
                    let v = _mm256_fmadd_pd(n, d, _mm256_load_pd(g[i].0.as_ptr().add(h)));
                    _mm256_store_pd(g[i].0.as_mut_ptr().add(h), v);
                }
            }
        }
    }
    #[inline(always)]
    unsafe fn output(step: &WkStep, g: &[L8; NF], rz: L8) -> L8 {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            let mut out = L8::splat(0.0);
            for h in [0, 4] {
                let mut a = _mm256_setzero_pd();
                for i in 0..NF {
                    a = _mm256_fmadd_pd(
                        _mm256_set1_pd(step.c[i]),
                        _mm256_load_pd(g[i].0.as_ptr().add(h)),
                        a,
                    );
                }
                let r = _mm256_load_pd(rz.0.as_ptr().add(h));
                _mm256_store_pd(out.0.as_mut_ptr().add(h), _mm256_add_pd(a, r));
            }
            out
        }
    }
    #[inline(always)]
    unsafe fn advance(step: &WkStep, g: &mut [L8; NF]) {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            for h in [0, 4] {
                let v = advanced_half(step, g, h);
                for i in 0..NF {
                    _mm256_store_pd(g[i].0.as_mut_ptr().add(h), v[i]);
                }
            }
        }
    }
    #[inline(always)]
    unsafe fn advance_enter(step: &WkStep, g: &mut [L8; NF], nxw: &[L8; NF], dw: f64) {
        use std::arch::x86_64::*;
        // SAFETY: as above.
        unsafe {
            let dv = _mm256_set1_pd(dw);
            for h in [0, 4] {
                let v = advanced_half(step, g, h);
                for i in 0..NF {
                    let n = _mm256_load_pd(nxw[i].0.as_ptr().add(h));
                    _mm256_store_pd(g[i].0.as_mut_ptr().add(h), _mm256_fmadd_pd(n, dv, v[i]));
                }
            }
        }
    }

    #[inline(always)]
    unsafe fn block(
        step: &WkStep,
        g: &mut [L8; NF],
        nxw: &[L8; NF],
        dw: &[f64],
        rz: &[L8],
        out: &mut [L8],
    ) {
        use std::arch::x86_64::*;
        // SAFETY: as above; each half of the lanes runs the block in turn (the halves never
        // meet), with `enter`, `output` and `advance` in their order.
        unsafe {
            for h in [0, 4] {
                let n: [__m256d; NF] =
                    std::array::from_fn(|i| _mm256_load_pd(nxw[i].0.as_ptr().add(h)));
                let mut v: [__m256d; NF] =
                    std::array::from_fn(|i| _mm256_load_pd(g[i].0.as_ptr().add(h)));
                for ((&d, r), a) in dw.iter().zip(rz).zip(out.iter_mut()) {
                    let d = _mm256_set1_pd(d);
                    for i in 0..NF {
                        v[i] = _mm256_fmadd_pd(n[i], d, v[i]);
                    }
                    let mut acc = _mm256_setzero_pd();
                    for i in 0..NF {
                        acc = _mm256_fmadd_pd(_mm256_set1_pd(step.c[i]), v[i], acc);
                    }
                    let r = _mm256_load_pd(r.0.as_ptr().add(h));
                    _mm256_store_pd(a.0.as_mut_ptr().add(h), _mm256_add_pd(acc, r));
                    let v0 = v;
                    for i in 0..NF {
                        let b = 2 * (i / 2);
                        let t = _mm256_mul_pd(_mm256_set1_pd(step.e[i][1]), v0[b + 1]);
                        let dd = _mm256_fmadd_pd(_mm256_set1_pd(step.e[i][0]), v0[b], t);
                        v[i] = _mm256_add_pd(v0[i], dd);
                    }
                }
                for i in 0..NF {
                    _mm256_store_pd(g[i].0.as_mut_ptr().add(h), v[i]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hvrs_model::config::Method;

    /// Reproducible numbers in [−0.5, 0.5) from a seed (xorshift).
    fn numbers(s: u64) -> impl FnMut() -> f64 {
        let mut rng = crate::xorshift::Xorshift(s);
        move || rng.uniform()
    }

    /// The filter's step and numbers from `seed`, when this CPU has K's instruction set.
    fn ready<K: WkLanes + crate::kernel::PaddedStep>(
        seed: u64,
    ) -> Option<(WkStep, impl FnMut() -> f64)> {
        if !K::available() {
            eprintln!("skipped: this CPU lacks the variant's instruction set");
            return None;
        }
        let step = WkStep::new(&crate::comfort::filter(), 1e-3, Method::Exact);
        Some((step, numbers(seed)))
    }

    /// Eight lanes of random filter states.
    fn states(num: &mut impl FnMut() -> f64) -> [L8; NF] {
        std::array::from_fn(|_| Lanes(std::array::from_fn(|_| num())))
    }

    fn assert_same_bits(g: &[L8; NF], h: &[L8; NF]) {
        assert_eq!(
            g.map(|v| v.0.map(f64::to_bits)),
            h.map(|v| v.0.map(f64::to_bits))
        );
    }

    /// A check run for every variant this build has.
    macro_rules! each_variant {
        ($check:ident) => {{
            #[cfg(target_arch = "x86_64")]
            {
                $check::<crate::kernel::Avx512Step>();
                $check::<crate::kernel::Avx2Step>();
            }
            $check::<PortableStep>();
        }};
    }

    fn variant_matches<K: WkLanes + crate::kernel::PaddedStep>() {
        let Some((step, mut num)) = ready::<K>(0x1234_5678_9abc_def1) else {
            return;
        };
        let mut g = states(&mut num);
        let xw = states(&mut num);
        let nxw = xw.map(|v| L8::splat(0.0) - v);
        let mut h = g;
        for _ in 0..50 {
            let (dw, rz) = (num(), Lanes(std::array::from_fn(|_| num())));
            // SAFETY: `available` said the CPU has the instruction set.
            let (a, b) = unsafe {
                K::enter(&mut g, &nxw, dw);
                let a = K::output(&step, &g, rz);
                K::advance(&step, &mut g);
                crate::comfort::enter(&mut h, &xw, L8::splat(dw));
                let b = PortableStep::output(&step, &h, rz);
                PortableStep::advance(&step, &mut h);
                (a, b)
            };
            assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
            assert_same_bits(&g, &h);
        }
    }

    fn block_matches<K: WkLanes + crate::kernel::PaddedStep>() {
        let Some((step, mut num)) = ready::<K>(0x0fed_cba9_8765_4321) else {
            return;
        };
        let g0 = states(&mut num);
        let nxw = states(&mut num);
        let dw: Vec<f64> = (0..300).map(|_| num()).collect();
        let rz: Vec<L8> = (0..300)
            .map(|_| Lanes(std::array::from_fn(|_| num())))
            .collect();
        let (mut g, mut h) = (g0, g0);
        let mut out = vec![L8::splat(0.0); dw.len()];
        // SAFETY: `available` said the CPU has the instruction set.
        unsafe { K::block(&step, &mut g, &nxw, &dw, &rz, &mut out) };
        for (k, (&d, &r)) in dw.iter().zip(&rz).enumerate() {
            // SAFETY: the portable variant needs no instruction set.
            let a = unsafe {
                PortableStep::enter(&mut h, &nxw, d);
                let a = PortableStep::output(&step, &h, r);
                PortableStep::advance(&step, &mut h);
                a
            };
            assert_eq!(
                out[k].0.map(f64::to_bits),
                a.0.map(f64::to_bits),
                "step {k}"
            );
        }
        assert_same_bits(&g, &h);
    }

    #[test]
    fn a_block_of_steps_gives_the_bits_of_step_by_step() {
        each_variant!(block_matches);
    }

    fn advance_enter_matches<K: WkLanes + crate::kernel::PaddedStep>() {
        let Some((step, mut num)) = ready::<K>(0x2545_f491_4f6c_dd1d) else {
            return;
        };
        let mut g = states(&mut num);
        let nxw = states(&mut num);
        let mut h = g;
        for _ in 0..50 {
            let dw = num();
            // SAFETY: `available` said the CPU has the instruction set; the portable variant
            // needs none.
            unsafe {
                K::advance_enter(&step, &mut g, &nxw, dw);
                PortableStep::advance(&step, &mut h);
                PortableStep::enter(&mut h, &nxw, dw);
            }
            assert_same_bits(&g, &h);
        }
    }

    #[test]
    fn a_step_end_and_the_next_start_together_give_their_bits_apart() {
        each_variant!(advance_enter_matches);
    }

    #[test]
    fn every_variant_gives_the_generic_bits() {
        each_variant!(variant_matches);
    }
}
