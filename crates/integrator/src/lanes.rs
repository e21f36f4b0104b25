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
    /// Lane-wise max of |self| and m.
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
        m.max(self.abs())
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
            r[i] = m.0[i].max(self.0[i].abs());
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
