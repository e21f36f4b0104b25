//! The stop-event screen of eight lanes of configurations, spelled per instruction set: the
//! generic lane code is right for any lane type, but inside the batched stop loop compilers
//! split it into gathers and half-width pieces that cost more than the vehicle's step. Every
//! variant computes [`crate::events::event_value`]'s operations in its order (a product, then
//! a sum, never fused), so a lane decides on the bits a single run decides on.

// Index loops over rows mirror the event functions' layout.
#![allow(clippy::needless_range_loop)]

use crate::events::event_value;
use crate::kernel::PortableStep;
use crate::lanes::{Lane, Lanes};

/// Eight lanes.
pub type L8 = Lanes<8>;

/// Per instruction set: the largest of R event functions per lane, as a bit mask.
pub trait ScreenLanes {
    /// Bit l set when some row's r·z of lane l is ≥ 0 (`strict`: > 0), z = (x, w, 1). A
    /// NaN value never fires, as a single run's comparison never fires on it.
    ///
    /// # Safety
    /// The CPU must have the variant's instruction set and the caller be compiled with it.
    unsafe fn fires<const R: usize>(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8;
}

impl ScreenLanes for PortableStep {
    #[inline(always)]
    unsafe fn fires<const R: usize>(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8 {
        let wl = L8::splat(w);
        let mut hit = 0u8;
        for row in &rows[..R] {
            let g = event_value(row, x, wl);
            for l in 0..8 {
                let on = if strict { g.0[l] > 0.0 } else { g.0[l] >= 0.0 };
                hit |= (on as u8) << l;
            }
        }
        hit
    }
}

#[cfg(target_arch = "x86_64")]
impl ScreenLanes for crate::kernel::Avx512Step {
    #[inline(always)]
    unsafe fn fires<const R: usize>(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8 {
        use std::arch::x86_64::*;
        // SAFETY: AVX-512F per the caller; Lanes<8> is 64 bytes, 64-byte aligned, and the
        // caller passes at least R rows.
        unsafe {
            let ld = |v: &L8| _mm512_load_pd(v.0.as_ptr());
            let xs: [__m512d; 7] = std::array::from_fn(|i| ld(&x[i]));
            let wv = _mm512_set1_pd(w);
            let mut top = _mm512_set1_pd(f64::NEG_INFINITY);
            for row in &rows[..R] {
                let mut g = _mm512_add_pd(ld(&row[8]), _mm512_mul_pd(ld(&row[7]), wv));
                for i in 0..7 {
                    g = _mm512_add_pd(g, _mm512_mul_pd(ld(&row[i]), xs[i]));
                }
                // max(g, top) gives top where g is NaN (top never is).
                top = _mm512_max_pd(g, top);
            }
            let zero = _mm512_setzero_pd();
            if strict {
                _mm512_cmp_pd_mask::<_CMP_GT_OQ>(top, zero)
            } else {
                _mm512_cmp_pd_mask::<_CMP_GE_OQ>(top, zero)
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl ScreenLanes for crate::kernel::Avx2Step {
    #[inline(always)]
    unsafe fn fires<const R: usize>(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8 {
        use std::arch::x86_64::*;
        // SAFETY: AVX2 per the caller; each half is 32 bytes inside a 64-byte lane set.
        unsafe {
            let mut hit = 0u8;
            for h in [0usize, 4] {
                let ld = |v: &L8| _mm256_load_pd(v.0.as_ptr().add(h));
                let xs: [__m256d; 7] = std::array::from_fn(|i| ld(&x[i]));
                let wv = _mm256_set1_pd(w);
                let mut top = _mm256_set1_pd(f64::NEG_INFINITY);
                for row in &rows[..R] {
                    let mut g = _mm256_add_pd(ld(&row[8]), _mm256_mul_pd(ld(&row[7]), wv));
                    for i in 0..7 {
                        g = _mm256_add_pd(g, _mm256_mul_pd(ld(&row[i]), xs[i]));
                    }
                    top = _mm256_max_pd(g, top);
                }
                let zero = _mm256_setzero_pd();
                let on = if strict {
                    _mm256_cmp_pd::<_CMP_GT_OQ>(top, zero)
                } else {
                    _mm256_cmp_pd::<_CMP_GE_OQ>(top, zero)
                };
                hit |= (_mm256_movemask_pd(on) as u8) << h;
            }
            hit
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variant this CPU has gives the portable screen's bits, NaN and ±0 included.
    #[test]
    fn every_instruction_set_screens_as_the_portable_code() {
        let mut rng = crate::xorshift::Xorshift(0x9e37_79b9_7f4a_7c15);
        let mut next = || {
            let b = rng.bits();
            match b % 17 {
                0 => f64::NAN,
                1 => 0.0,
                2 => -0.0,
                _ => crate::xorshift::Xorshift::centred(b) * 4.0,
            }
        };
        for _ in 0..500 {
            let rows: Vec<[L8; 9]> = (0..4)
                .map(|_| std::array::from_fn(|_| Lanes(std::array::from_fn(|_| next()))))
                .collect();
            let x: [L8; 7] = std::array::from_fn(|_| Lanes(std::array::from_fn(|_| next())));
            let w = next();
            for strict in [false, true] {
                // SAFETY: the portable code needs nothing.
                let want = unsafe { PortableStep::fires::<4>(&rows, &x, w, strict) };
                #[cfg(target_arch = "x86_64")]
                {
                    use crate::kernel::{Avx2Step, Avx512Step, PaddedStep};
                    if Avx512Step::available() {
                        // SAFETY: detected just above.
                        let got = unsafe { avx512(&rows, &x, w, strict) };
                        assert_eq!(got, want, "AVX-512");
                    }
                    if Avx2Step::available() {
                        // SAFETY: as above.
                        let got = unsafe { avx2(&rows, &x, w, strict) };
                        assert_eq!(got, want, "AVX2");
                    }
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn avx512(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8 {
        // SAFETY: the features are enabled for this function.
        unsafe { crate::kernel::Avx512Step::fires::<4>(rows, x, w, strict) }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2(rows: &[[L8; 9]], x: &[L8; 7], w: f64, strict: bool) -> u8 {
        // SAFETY: as above.
        unsafe { crate::kernel::Avx2Step::fires::<4>(rows, x, w, strict) }
    }
}
