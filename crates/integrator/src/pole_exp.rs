//! e^{−p τ} for the W_k filter's four poles over part of a step, as a mode switch inside a
//! step needs it to take g back to the step's start ([`crate::comfort::rebase`]). The poles'
//! |σ| and |ω| are at most 444 rad/s and τ is less than the step, so for dt ≤ 1.1 ms (the
//! default is 1 ms) every |σ τ| and |ω τ| is at most 1/2: there Taylor polynomials of e^a,
//! cos b and sin b give the value within rounding, four poles at once (callgrind: about 160
//! instructions where libm's four `exp` and `sincos` took 630; a stroke-limited run switches
//! about 550 times per 20 s). Larger arguments take libm. Plain multiplies and adds, never
//! fused: the same bits on every instruction set.

use hvrs_model::comfort::{WkFilter, NF};
use nalgebra::Complex;

/// The filter's complex blocks (one pole each, upper half-plane).
const B: usize = NF / 2;

/// Largest |σ τ| and |ω τ| the polynomials take (their truncation is below 2⁻⁵⁸ there).
pub(crate) const SMALL: f64 = 0.5;

/// 1/n! for n = 0..=16.
const INV_FACT: [f64; 17] = {
    let mut c = [1.0; 17];
    let mut n = 1;
    while n < 17 {
        c[n] = c[n - 1] / n as f64;
        n += 1;
    }
    c
};

/// e^{−p_k τ} for each block k of `filter`, τ ≥ 0 in seconds.
pub(crate) fn back_factors(filter: &WkFilter, tau: f64) -> [Complex<f64>; B] {
    // −p τ = a + i b, a = −σ τ ≥ 0 for the stable poles.
    let a: [f64; B] = std::array::from_fn(|k| -filter.pole(k).re * tau);
    let b: [f64; B] = std::array::from_fn(|k| -filter.pole(k).im * tau);
    let small = (0..B).all(|k| a[k].abs() <= SMALL && b[k].abs() <= SMALL);
    if !small {
        return std::array::from_fn(|k| Complex::new(a[k], b[k]).exp());
    }
    let (re, im) = small_factors(a, b);
    std::array::from_fn(|k| Complex::new(re[k], im[k]))
}

/// (Re, Im) of e^{a + i b} = e^a (cos b + i sin b) for every |a|, |b| ≤ [`SMALL`]: in one
/// AVX register where the CPU has AVX2 (the compiler's own vectorisation of the four Horner
/// chains is mostly scalar), else lane by lane; the same operations, so the same bits.
fn small_factors(a: [f64; B], b: [f64; B]) -> ([f64; B], [f64; B]) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        unsafe fn v256(a: [f64; B], b: [f64; B]) -> ([f64; B], [f64; B]) {
            let (re, im) = polynomials(avx::Quad::load(&a), avx::Quad::load(&b));
            (re.store(), im.store())
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected on this CPU just above.
            return unsafe { v256(a, b) };
        }
    }
    polynomials(a, b)
}

/// Four values side by side and the three operations the polynomials use (never fused).
trait Quad: Copy {
    fn splat(v: f64) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
}

impl Quad for [f64; B] {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        [v; B]
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        std::array::from_fn(|k| self[k] + o[k])
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        std::array::from_fn(|k| self[k] - o[k])
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        std::array::from_fn(|k| self[k] * o[k])
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    /// One AVX register of four f64 (only built inside an AVX2 function).
    #[derive(Clone, Copy)]
    pub(super) struct Quad(__m256d);

    impl Quad {
        #[inline(always)]
        pub(super) fn load(v: &[f64; super::B]) -> Quad {
            // SAFETY: four f64 in bounds; built only where AVX2 is enabled.
            Quad(unsafe { _mm256_loadu_pd(v.as_ptr()) })
        }
        #[inline(always)]
        pub(super) fn store(self) -> [f64; super::B] {
            let mut out = [0.0; super::B];
            // SAFETY: as in `load`.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
    }

    impl super::Quad for Quad {
        #[inline(always)]
        fn splat(v: f64) -> Self {
            // SAFETY: only built inside an AVX2 function.
            Quad(unsafe { _mm256_set1_pd(v) })
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: as above.
            Quad(unsafe { _mm256_add_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: as above.
            Quad(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: as above.
            Quad(unsafe { _mm256_mul_pd(self.0, o.0) })
        }
    }
}

/// e^a cos b and e^a sin b from the three polynomials.
#[inline(always)]
fn polynomials<Q: Quad>(a: Q, b: Q) -> (Q, Q) {
    let x2 = b.mul(b);
    let (r, c, s) = (exp_small(a), cos_small(x2), sin_small(b, x2));
    (r.mul(c), r.mul(s))
}

/// e^a for |a| ≤ [`SMALL`]: Σ aⁿ/n! to n = 15 by Horner (the next term is below 2⁻⁶⁰ of 1).
#[inline(always)]
fn exp_small<Q: Quad>(a: Q) -> Q {
    let mut r = Q::splat(INV_FACT[15]);
    for n in (0..15).rev() {
        r = r.mul(a).add(Q::splat(INV_FACT[n]));
    }
    r
}

/// cos b for |b| ≤ [`SMALL`] from x² = b²: Σ (−1)ᵐ x²ᵐ/(2m)! to m = 7 by Horner in x².
#[inline(always)]
fn cos_small<Q: Quad>(x2: Q) -> Q {
    let mut v = Q::splat(INV_FACT[14]);
    for m in (0..7).rev() {
        v = Q::splat(INV_FACT[2 * m]).sub(v.mul(x2));
    }
    v
}

/// sin b for |b| ≤ [`SMALL`], x² = b²: b Σ (−1)ᵐ x²ᵐ/(2m+1)! to m = 7 by Horner in x².
#[inline(always)]
fn sin_small<Q: Quad>(b: Q, x2: Q) -> Q {
    let mut v = Q::splat(INV_FACT[15]);
    for m in (0..7).rev() {
        v = Q::splat(INV_FACT[2 * m + 1]).sub(v.mul(x2));
    }
    b.mul(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of the larger of the two.
    fn ulps(x: f64, want: f64) -> f64 {
        let scale = f64::EPSILON * want.abs().max(x.abs()).max(f64::MIN_POSITIVE);
        (x - want).abs() / scale
    }

    /// Arguments spread over [0, 1/2] with the ends and tiny values.
    fn arguments() -> Vec<f64> {
        let mut v: Vec<f64> = (0..=4000).map(|i| i as f64 / 8000.0).collect();
        v.extend([1e-300, 1e-12, 1e-6, SMALL, SMALL - 1e-17, 0.25 + 1e-16]);
        v
    }

    #[test]
    fn the_polynomials_give_libm_to_within_two_ulps() {
        let mut worst = [0.0f64; 3];
        for x in arguments() {
            for b in [x, -x] {
                let (x4, b4) = ([x; B], [b; B]);
                let (e, c, s) = (
                    exp_small(x4),
                    cos_small(b4.mul(b4)),
                    sin_small(b4, b4.mul(b4)),
                );
                worst[0] = worst[0].max(ulps(e[0], x.exp()));
                worst[1] = worst[1].max(ulps(c[0], b.cos()));
                worst[2] = worst[2].max(ulps(s[0], b.sin()));
                assert_eq!(s[0].is_sign_negative(), b.is_sign_negative(), "sin({b:e})");
            }
        }
        assert!(
            worst.iter().all(|&w| w <= 2.0),
            "exp, cos, sin: {worst:?} ulps"
        );
        // Exact where the series is: e^0 = cos 0 = 1, sin 0 = 0.
        assert_eq!(exp_small([0.0; B]), [1.0; B]);
        assert_eq!(cos_small([0.0; B]), [1.0; B]);
        assert_eq!(sin_small([0.0; B], [0.0; B]), [0.0; B]);
    }

    #[test]
    fn the_factors_are_the_complex_exponential_on_both_paths() {
        let filter = WkFilter::new();
        let largest = (0..B)
            .map(|k| filter.pole(k))
            .fold(0.0f64, |m, p| m.max(p.re.abs()).max(p.im.abs()));
        // 100 Hz band limit: σ = ω = 2π·100/√2 (rad/s); the polynomials cover dt = 1 ms.
        assert!(
            (largest - 444.288).abs() < 1e-2,
            "largest |σ|, |ω|: {largest}"
        );
        assert!(largest * 1e-3 <= SMALL);
        let edge = SMALL / largest;
        for tau in [
            0.0,
            1e-9,
            1e-4,
            5e-4,
            1e-3,
            edge,
            edge * (1.0 + 1e-12),
            2e-3,
            0.02,
        ] {
            let got = back_factors(&filter, tau);
            for (k, f) in got.iter().enumerate() {
                let want = (-filter.pole(k) * tau).exp();
                let err = (f - want).norm() / want.norm();
                assert!(err < 4.0 * f64::EPSILON, "τ = {tau:e}, block {k}: {err:e}");
            }
            if tau > edge {
                // libm beyond the polynomials' range, to the bit.
                for (k, f) in got.iter().enumerate() {
                    assert_eq!(*f, (-filter.pole(k) * tau).exp(), "τ = {tau:e}");
                }
            }
        }
    }

    #[test]
    fn the_vector_and_the_lane_by_lane_polynomials_give_the_same_bits() {
        // The dispatched path (AVX2 where the CPU has it) against the portable one.
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 * SMALL - SMALL
        };
        for _ in 0..20_000 {
            let a: [f64; B] = std::array::from_fn(|_| next().abs());
            let b: [f64; B] = std::array::from_fn(|_| next());
            let (want_re, want_im) = polynomials(a, b);
            let (re, im) = small_factors(a, b);
            assert_eq!(
                re.map(f64::to_bits),
                want_re.map(f64::to_bits),
                "{a:?} {b:?}"
            );
            assert_eq!(
                im.map(f64::to_bits),
                want_im.map(f64::to_bits),
                "{a:?} {b:?}"
            );
        }
    }
}
