//! The lane type every kernel is written over: `f64` for one configuration, [`Lanes<N>`] for N
//! configurations side by side (one per SIMD lane, structure of arrays). Every operation is
//! element-wise, and the multiply-add is fused, so a lane computes what a single run computes.

// Index loops over lanes are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Mul, Sub};

/// Arithmetic a kernel needs from a lane type.
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// All lanes equal to v.
    fn splat(v: f64) -> Self;
    /// `self × a + b`, fused (one rounding).
    fn fma(self, a: Self, b: Self) -> Self;
    /// Lane-wise max of |self| and a running peak m ≥ +0 (never NaN): a NaN self leaves m.
    /// For such m this is `m.max(self.abs())` to the bit, in one max instruction (no NaN fix-up).
    fn max_abs(self, m: Self) -> Self;
    /// Lane-wise max of self and m.
    fn max(self, m: Self) -> Self;
    /// Lane-wise min of self and m.
    fn min(self, m: Self) -> Self;
    /// Lane-wise: `yes` where self > other, else `no`.
    fn select_gt(self, other: Self, yes: Self, no: Self) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        self.mul_add(a, b)
    }
    #[inline(always)]
    fn max_abs(self, m: Self) -> Self {
        let a = self.abs();
        if a > m {
            a
        } else {
            m
        }
    }
    #[inline(always)]
    fn max(self, m: Self) -> Self {
        m.max(self)
    }
    #[inline(always)]
    fn min(self, m: Self) -> Self {
        m.min(self)
    }
    #[inline(always)]
    fn select_gt(self, other: Self, yes: Self, no: Self) -> Self {
        if self > other {
            yes
        } else {
            no
        }
    }
}

/// N configurations processed together.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f64; N]);

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Lanes(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);

impl<const N: usize> Lane for Lanes<N> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; N])
    }
    #[inline(always)]
    fn fma(self, a: Self, b: Self) -> Self {
        let mut r = self.0;
        for i in 0..N {
            r[i] = self.0[i].mul_add(a.0[i], b.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn max_abs(self, m: Self) -> Self {
        let mut r = m.0;
        for i in 0..N {
            let a = self.0[i].abs();
            r[i] = if a > m.0[i] { a } else { m.0[i] };
        }
        Lanes(r)
    }
    #[inline(always)]
    fn max(self, m: Self) -> Self {
        let mut r = m.0;
        for i in 0..N {
            r[i] = m.0[i].max(self.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn min(self, m: Self) -> Self {
        let mut r = m.0;
        for i in 0..N {
            r[i] = m.0[i].min(self.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn select_gt(self, other: Self, yes: Self, no: Self) -> Self {
        let mut r = no.0;
        for i in 0..N {
            if self.0[i] > other.0[i] {
                r[i] = yes.0[i];
            }
        }
        Lanes(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A running peak from +0 through samples with NaN, ±0, ±∞ and ties: the same bits as
    /// `m.max(|a|)`, for f64 and for lanes.
    #[test]
    fn a_running_peak_is_the_max_of_magnitudes_to_the_bit() {
        let samples = [
            0.0,
            -0.0,
            1.5,
            f64::NAN,
            -1.5,
            -f64::NAN,
            2.0,
            -3.0,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NAN,
            -f64::INFINITY,
            1.0,
        ];
        let (mut m, mut want) = (0.0f64, 0.0f64);
        let mut lanes = Lanes::<4>::splat(0.0);
        for (k, &a) in samples.iter().enumerate() {
            m = a.max_abs(m);
            want = want.max(a.abs());
            assert_eq!(m.to_bits(), want.to_bits(), "sample {k}");
            let v = Lanes([a, -a, samples[(k + 3) % samples.len()], 0.0]);
            let next = v.max_abs(lanes);
            for l in 0..4 {
                assert_eq!(
                    next.0[l].to_bits(),
                    lanes.0[l].max(v.0[l].abs()).to_bits(),
                    "lane {l} sample {k}"
                );
            }
            lanes = next;
        }
        assert!(m.is_infinite() && lanes.0.iter().all(|v| !v.is_nan()));
    }
}
