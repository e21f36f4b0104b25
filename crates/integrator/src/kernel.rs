//! The exact-discretisation step and the metric sums, written once over a "lane" type: `f64` for
//! one configuration, [`Lanes<N>`] for N configurations side by side (one per SIMD lane,
//! structure of arrays). Every operation is element-wise with fused multiply-adds in a fixed
//! order, so a configuration gets the same bits alone or batched, on any instruction set.

// Index loops over lanes and rows are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Mul, Sub};

/// Rows of a kernel column: 7 state increments, then z̈_s, F_d, F_r.
pub const KR: usize = 10;

/// Arithmetic a kernel needs from a lane type.
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// All lanes equal to v.
    fn splat(v: f64) -> Self;
    /// `self × a + b`, fused (one rounding).
    fn fma(self, a: Self, b: Self) -> Self;
    /// Lane-wise max of |self| and m.
    fn max_abs(self, m: Self) -> Self;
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
}

/// Column-major step matrix over z = (x, w, 1): `cols[j][r]`.
pub type Cols<L> = [[L; KR]; 9];

/// Running sums of one configuration's metrics (or N of them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sums<L> {
    /// Σ z̈_s².
    pub acc2: L,
    /// Σ F_d².
    pub load2: L,
    /// Σ s_d².
    pub defl2: L,
    /// Σ F_r².
    pub fr2: L,
    /// max |F_r|.
    pub fr_peak: L,
    /// Σ v_d².
    pub vd2: L,
    /// Σ s².
    pub s2: L,
    /// Σ c_s v_d².
    pub power: L,
}

impl<const N: usize> Sums<Lanes<N>> {
    /// The sums of lane `l` alone.
    pub fn lane(&self, l: usize) -> Sums<f64> {
        Sums {
            acc2: self.acc2.0[l],
            load2: self.load2.0[l],
            defl2: self.defl2.0[l],
            fr2: self.fr2.0[l],
            fr_peak: self.fr_peak.0[l],
            vd2: self.vd2.0[l],
            s2: self.s2.0[l],
            power: self.power.0[l],
        }
    }
}

impl<L: Lane> Sums<L> {
    /// All zero.
    pub fn zero() -> Self {
        let z = L::splat(0.0);
        Sums {
            acc2: z,
            load2: z,
            defl2: z,
            fr2: z,
            fr_peak: z,
            vd2: z,
            s2: z,
            power: z,
        }
    }
}

/// Outputs at z and the state after a full step: `x ← x + E₀ z`, y = (z̈_s, F_d, F_r).
#[inline(always)]
pub fn step<L: Lane>(cols: &Cols<L>, x: &mut [L; 7], w: L) -> [L; 3] {
    let z = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w];
    // The constant column starts every row; then the eight z columns, fused, in order.
    let mut acc = cols[8];
    for j in 0..8 {
        for r in 0..KR {
            acc[r] = cols[j][r].fma(z[j], acc[r]);
        }
    }
    for r in 0..7 {
        x[r] = x[r] + acc[r];
    }
    [acc[7], acc[8], acc[9]]
}

/// Adds one sample to the sums; `lower` is the damper's lower end (1 node, 2 wheel).
#[inline(always)]
pub fn accumulate<L: Lane>(
    s: &mut Sums<L>,
    x: &[L; 7],
    y: &[L; 3],
    lower: usize,
    c_s: L,
    has_node: bool,
) {
    let vd = x[3 + lower] - x[3];
    let sd = x[0] - x[2];
    s.acc2 = y[0].fma(y[0], s.acc2);
    s.load2 = y[1].fma(y[1], s.load2);
    s.defl2 = sd.fma(sd, s.defl2);
    s.fr2 = y[2].fma(y[2], s.fr2);
    s.fr_peak = y[2].max_abs(s.fr_peak);
    s.vd2 = vd.fma(vd, s.vd2);
    s.power = (c_s * vd).fma(vd, s.power);
    if has_node {
        let sh = x[1] - x[2];
        s.s2 = sh.fma(sh, s.s2);
    }
}

/// Which instruction set the run-time dispatch picked.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx2+fma";
        }
        "sse2 (software fma)"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "portable"
    }
}

/// Defines `fn $name(args) -> ret` that calls the `#[inline(always)]` function `$inner` from a
/// copy compiled for AVX-512 or AVX2+FMA when the CPU has them (detected at run time), so that
/// the fused multiply-adds are single instructions; results are the same bits on every path.
#[macro_export]
macro_rules! simd_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) -> $ret:ty => $inner:path) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                unsafe fn v512($($arg: $ty),*) -> $ret {
                    $inner($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn v256($($arg: $ty),*) -> $ret {
                    $inner($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: the features were detected on this CPU just above.
                    return unsafe { v512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: as above.
                    return unsafe { v256($($arg),*) };
                }
            }
            $inner($($arg),*)
        }
    };
}
