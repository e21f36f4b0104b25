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
    /// For such m this is `m.max(self.abs())` to the bit, in one max instruction (no NaN
    /// fix-up), for a peak the loop holds in registers.
    fn max_abs(self, m: Self) -> Self;
    /// Lane-wise `self` where it exceeds `m`, else `m`: a running peak m (never NaN) in one
    /// max instruction, for a peak the loop holds in registers (a NaN `self` leaves `m`).
    fn peak(self, m: Self) -> Self;
    /// [`Lane::max_abs`] for a peak kept in memory by a loop too large for its registers:
    /// the same bits, as maxnum, because a select stored back where `m` was read becomes a
    /// masked store (LLVM), which AMD machines run slowly on AVX2 and a later load waits for.
    fn max_abs_kept(self, m: Self) -> Self;
    /// [`Lane::peak`] for a peak kept in memory (see [`Lane::max_abs_kept`]), over values
    /// that never tie as +0 against −0 (maxnum may take either).
    fn peak_kept(self, m: Self) -> Self;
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
    fn peak(self, m: Self) -> Self {
        if self > m {
            self
        } else {
            m
        }
    }
    #[inline(always)]
    fn max_abs_kept(self, m: Self) -> Self {
        self.max_abs(m)
    }
    #[inline(always)]
    fn peak_kept(self, m: Self) -> Self {
        self.peak(m)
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
    fn peak(self, m: Self) -> Self {
        let mut r = m.0;
        for i in 0..N {
            r[i] = if self.0[i] > m.0[i] {
                self.0[i]
            } else {
                m.0[i]
            };
        }
        Lanes(r)
    }
    // maxnum (`m.max(v)`): a NaN v leaves m, and otherwise the scalar's `v > m` but for
    // +0/−0 ties, which these peaks' values never make (|·| and squares are never −0); a
    // whole register with a NaN test more, never a masked store.
    #[inline(always)]
    fn max_abs_kept(self, m: Self) -> Self {
        Lanes(std::array::from_fn(|i| m.0[i].max(self.0[i].abs())))
    }
    #[inline(always)]
    fn peak_kept(self, m: Self) -> Self {
        Lanes(std::array::from_fn(|i| m.0[i].max(self.0[i])))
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

    /// The comfort sums keep the peak of a_w as max a_w² and take its root at the end: the
    /// root of a square is the magnitude to the bit over the range a_w can have, and the
    /// peak of squares from +0 (NaN samples left out) is the square of the peak of
    /// magnitudes.
    #[test]
    fn the_root_of_the_peak_square_is_the_peak_magnitude_to_the_bit() {
        let mut rng = crate::xorshift::Xorshift(0x5851_f42d_4c95_7f2d);
        let (mut p2, mut p) = (Lanes::<4>::splat(0.0), Lanes::<4>::splat(0.0));
        for n in 0..200_000 {
            let b = rng.bits();
            // Mantissas over [1, 2), exponents over ±150 (squares stay normal), both signs.
            let a = f64::from_bits((b & 0x800f_ffff_ffff_ffff) | ((1023 + (n % 301) - 150) << 52));
            assert_eq!((a * a).sqrt().to_bits(), a.abs().to_bits(), "{a:e}");
            let v = Lanes([a, -a, if n % 7 == 0 { f64::NAN } else { a }, 0.0]);
            p2 = (v * v).peak(p2);
            p = v.max_abs(p);
        }
        for l in 0..4 {
            assert_eq!(p2.0[l].sqrt().to_bits(), p.0[l].to_bits(), "lane {l}");
        }
    }

    /// Per sample of `v`, `o`, `y`: the running max_abs of v and peak of v² (held and kept
    /// forms), and v where v > o else y; inlined into each instruction set's copy below.
    #[inline(always)]
    fn lane_peaks(v: &[Lanes<8>], o: &[Lanes<8>], y: &[Lanes<8>]) -> Vec<[Lanes<8>; 5]> {
        let zero = Lanes::<8>::splat(0.0);
        let (mut abs, mut sq, mut abs_k, mut sq_k) = (zero, zero, zero, zero);
        let mut out = Vec::with_capacity(v.len());
        for k in 0..v.len() {
            abs = v[k].max_abs(abs);
            abs_k = v[k].max_abs_kept(abs_k);
            // Squares are never −0: the peak's +0/−0 ties cannot occur.
            sq = (v[k] * v[k]).peak(sq);
            sq_k = (v[k] * v[k]).peak_kept(sq_k);
            out.push([abs, abs_k, sq, sq_k, v[k].select_gt(o[k], y[k], v[k])]);
        }
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn lane_peaks_avx512(
        v: &[Lanes<8>],
        o: &[Lanes<8>],
        y: &[Lanes<8>],
    ) -> Vec<[Lanes<8>; 5]> {
        lane_peaks(v, o, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lane_peaks_avx2(
        v: &[Lanes<8>],
        o: &[Lanes<8>],
        y: &[Lanes<8>],
    ) -> Vec<[Lanes<8>; 5]> {
        lane_peaks(v, o, y)
    }

    /// Eight lanes take every running peak and select to the bit as a single run's f64 does,
    /// on every instruction set this CPU has, through NaN, ±∞, ±0, subnormals and ties: the
    /// lanes' held peaks are selects, their kept ones maxnum, the scalar's a comparison, and
    /// all must agree for every value a peak is given (m never NaN, no +0/−0 tie).
    #[test]
    fn eight_lanes_take_peaks_and_selects_as_a_single_run() {
        let special = [
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            f64::MIN_POSITIVE / 4.0,
            1.0,
            -1.0,
        ];
        let mut rng = crate::xorshift::Xorshift(0x2545_f491_4f6c_dd1d);
        let mut lanes = |n: usize| -> Vec<Lanes<8>> {
            (0..n)
                .map(|_| {
                    Lanes(std::array::from_fn(|_| {
                        let b = rng.bits();
                        if b.is_multiple_of(5) {
                            special[(b >> 8) as usize % special.len()]
                        } else {
                            // Values on a coarse grid repeat exactly, for ties.
                            ((b >> 20) % 64) as f64 / 8.0 - 4.0
                                + if b.is_multiple_of(3) {
                                    0.0
                                } else {
                                    crate::xorshift::Xorshift::centred(b)
                                }
                        }
                    }))
                })
                .collect()
        };
        let n = 50_000;
        let (v, o, y) = (lanes(n), lanes(n), lanes(n));
        let (mut abs, mut sq) = ([0.0f64; 8], [0.0f64; 8]);
        let want: Vec<[[f64; 8]; 5]> = (0..n)
            .map(|k| {
                let mut sel = [0.0; 8];
                for l in 0..8 {
                    let x = v[k].0[l];
                    abs[l] = x.max_abs(abs[l]);
                    sq[l] = (x * x).peak(sq[l]);
                    sel[l] = x.select_gt(o[k].0[l], y[k].0[l], x);
                }
                [abs, abs, sq, sq, sel]
            })
            .collect();
        assert!(
            abs.iter().all(|m| *m == f64::INFINITY),
            "the specials were drawn"
        );
        let check = |got: Vec<[Lanes<8>; 5]>, set: &str| {
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                for (what, (gv, wv)) in
                    ["max_abs", "max_abs_kept", "peak", "peak_kept", "select_gt"]
                        .iter()
                        .zip(g.iter().zip(w))
                {
                    for l in 0..8 {
                        assert_eq!(
                            gv.0[l].to_bits(),
                            wv[l].to_bits(),
                            "{set} {what}, lane {l}, sample {k}"
                        );
                    }
                }
            }
        };
        check(lane_peaks(&v, &o, &y), "portable");
        #[cfg(target_arch = "x86_64")]
        {
            use crate::kernel::{Avx2Step, Avx512Step, PaddedStep};
            if Avx512Step::available() {
                // SAFETY: detected just above.
                check(unsafe { lane_peaks_avx512(&v, &o, &y) }, "AVX-512");
            }
            if Avx2Step::available() {
                // SAFETY: as above.
                check(unsafe { lane_peaks_avx2(&v, &o, &y) }, "AVX2");
            }
        }
    }
}
