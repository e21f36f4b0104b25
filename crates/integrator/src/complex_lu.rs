//! Small complex solves side by side (the W_k filter's blocks, the frequency response at
//! several frequencies): L independent N×N systems, one per lane, each factorised by LU with
//! its own partial pivoting. Each lane runs nalgebra's algorithm in nalgebra's operation
//! order (num-complex arithmetic, no fused multiply-add), so a lane gives nalgebra's bits,
//! while the arithmetic of all lanes runs in SIMD registers.

// Index loops over lanes and rows mirror the element-wise structure.
#![allow(clippy::needless_range_loop)]

use nalgebra::Complex;

type C = Complex<f64>;

/// L complex numbers side by side (structure of arrays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CLanes<const L: usize> {
    /// Real parts.
    pub re: [f64; L],
    /// Imaginary parts.
    pub im: [f64; L],
}

impl<const L: usize> CLanes<L> {
    /// All lanes equal to v.
    #[inline(always)]
    pub fn splat(v: C) -> Self {
        CLanes {
            re: [v.re; L],
            im: [v.im; L],
        }
    }

    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> C) -> Self {
        let mut out = Self::splat(C::new(0.0, 0.0));
        for l in 0..L {
            let v = f(l);
            out.re[l] = v.re;
            out.im[l] = v.im;
        }
        out
    }

    /// Lane l.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> C {
        C::new(self.re[l], self.im[l])
    }

    /// (a + ib)(c + id) = (ac − bd) + i(ad + bc), as num-complex computes it.
    #[inline(always)]
    pub fn mul(self, o: Self) -> Self {
        let mut r = self;
        for l in 0..L {
            r.re[l] = self.re[l] * o.re[l] - self.im[l] * o.im[l];
            r.im[l] = self.re[l] * o.im[l] + self.im[l] * o.re[l];
        }
        r
    }

    /// self times a real s (two products per lane).
    #[inline(always)]
    pub fn scale(self, s: f64) -> Self {
        let mut r = self;
        for l in 0..L {
            r.re[l] = self.re[l] * s;
            r.im[l] = self.im[l] * s;
        }
        r
    }

    /// The complex conjugates.
    #[inline(always)]
    pub fn conj(self) -> Self {
        let mut r = self;
        for l in 0..L {
            r.im[l] = -self.im[l];
        }
        r
    }

    /// self − o.
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        let mut r = self;
        for l in 0..L {
            r.re[l] = self.re[l] - o.re[l];
            r.im[l] = self.im[l] - o.im[l];
        }
        r
    }

    /// self + o.
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        let mut r = self;
        for l in 0..L {
            r.re[l] = self.re[l] + o.re[l];
            r.im[l] = self.im[l] + o.im[l];
        }
        r
    }

    /// self / o as num-complex computes it (through |o|², not Smith's algorithm).
    #[inline(always)]
    pub fn div(self, o: Self) -> Self {
        let mut r = self;
        for l in 0..L {
            let n = o.re[l] * o.re[l] + o.im[l] * o.im[l];
            let re = self.re[l] * o.re[l] + self.im[l] * o.im[l];
            let im = self.im[l] * o.re[l] - self.re[l] * o.im[l];
            r.re[l] = re / n;
            r.im[l] = im / n;
        }
        r
    }

    /// |re| + |im| per lane, the size nalgebra's pivot search compares.
    #[inline(always)]
    fn norm1(self) -> [f64; L] {
        let mut r = [0.0; L];
        for l in 0..L {
            r[l] = self.re[l].abs() + self.im[l].abs();
        }
        r
    }

    /// Exchanges the lanes marked in `lanes` with the same lanes of `other` (blends).
    #[inline(always)]
    fn exchange(&mut self, other: &mut Self, lanes: &[bool; L]) {
        // The rows as they were, through memory: a select between a value and the one just
        // loaded from where it is stored back would become a masked store (slow on AMD
        // cores) where this is inlined into a per-instruction-set loop.
        let (a, b) = std::hint::black_box((*self, *other));
        for l in 0..L {
            let m = lanes[l];
            self.re[l] = if m { b.re[l] } else { a.re[l] };
            self.im[l] = if m { b.im[l] } else { a.im[l] };
            other.re[l] = if m { a.re[l] } else { b.re[l] };
            other.im[l] = if m { a.im[l] } else { b.im[l] };
        }
    }
}

/// LU factorisations P m = L U of L complex N×N matrices (row-major), one per lane.
#[derive(Debug, Clone)]
pub struct ComplexLu<const N: usize, const L: usize> {
    lu: [[CLanes<L>; N]; N],
    swaps: [[u8; L]; N],
    regular: [bool; L],
}

impl<const N: usize, const L: usize> ComplexLu<N, L> {
    /// Factorises the matrices whose entry (r, c) is `entry(r, c)` (one matrix per lane).
    /// Inlined, with [`ComplexLu::solve`], so that a caller compiled per instruction set (the
    /// frequency response's lanes) takes it at that width: out of line it was SSE2 code, two
    /// thirds of a sweep's frequency summary. The operations, and so the bits, are the same.
    #[inline(always)]
    pub fn new(entry: impl Fn(usize, usize) -> CLanes<L>) -> ComplexLu<N, L> {
        // Filled in place: nested `array::from_fn` copied every row through memcpy (8 % of
        // a stationary configuration's time).
        let mut a = [[CLanes::splat(C::new(0.0, 0.0)); N]; N];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = entry(r, c);
            }
        }
        let mut swaps = [[0u8; L]; N];
        let mut regular = [true; L];
        for i in 0..N {
            // Per lane, the first entry of largest |re| + |im| on or below the diagonal.
            let mut best = a[i][i].norm1();
            let mut piv = [i; L];
            for r in i + 1..N {
                let v = a[r][i].norm1();
                for l in 0..L {
                    if v[l] > best[l] {
                        best[l] = v[l];
                        piv[l] = r;
                    }
                }
            }
            for l in 0..L {
                swaps[i][l] = piv[l] as u8;
            }
            // Each lane exchanges row i with its own pivot row, as whole-register blends (no
            // lane-by-lane stores for the next loads to wait on).
            for r in i + 1..N {
                let lanes: [bool; L] = std::array::from_fn(|l| piv[l] == r);
                if lanes.contains(&true) {
                    let (top, rest) = a.split_at_mut(r);
                    for (x, y) in top[i].iter_mut().zip(rest[0].iter_mut()) {
                        x.exchange(y, &lanes);
                    }
                }
            }
            let diag = a[i][i];
            for l in 0..L {
                // A zero pivot column: nalgebra's solve gives no solution either.
                if diag.re[l] == 0.0 && diag.im[l] == 0.0 {
                    regular[l] = false;
                }
            }
            let inv = CLanes::splat(C::new(1.0, 0.0)).div(diag);
            let (top, rest) = a.split_at_mut(i + 1);
            let pivot_row = &top[i];
            for row in rest.iter_mut() {
                let f = row[i].mul(inv);
                row[i] = f;
                for k in i + 1..N {
                    row[k] = row[k].sub(pivot_row[k].mul(f));
                }
            }
        }
        ComplexLu {
            lu: a,
            swaps,
            regular,
        }
    }

    /// The solutions x of m x = b, lane by lane.
    #[inline(always)]
    pub fn solve(&self, b: &[CLanes<L>; N]) -> [CLanes<L>; N] {
        let mut x = *b;
        for i in 0..N {
            for r in i + 1..N {
                let lanes: [bool; L] = std::array::from_fn(|l| self.swaps[i][l] as usize == r);
                if lanes.contains(&true) {
                    let (top, rest) = x.split_at_mut(r);
                    top[i].exchange(&mut rest[0], &lanes);
                }
            }
        }
        for i in 0..N {
            let coeff = x[i];
            for r in i + 1..N {
                x[r] = x[r].sub(coeff.mul(self.lu[r][i]));
            }
        }
        for i in (0..N).rev() {
            let coeff = x[i].div(self.lu[i][i]);
            x[i] = coeff;
            for r in 0..i {
                x[r] = x[r].sub(coeff.mul(self.lu[r][i]));
            }
        }
        x
    }

    /// Lane l of a solution, None when that lane's matrix is singular.
    #[inline]
    pub fn lane_of(&self, x: &[CLanes<L>; N], l: usize) -> Option<[C; N]> {
        self.regular[l].then(|| std::array::from_fn(|r| x[r].lane(l)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A deterministic pseudo-random complex number in [−1, 1]² (a linear congruential stream).
    fn next(seed: &mut u64) -> C {
        let mut draw = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        C::new(draw(), draw())
    }

    fn same_bits(a: C, b: C) -> bool {
        (a.re == b.re || (a.re.is_nan() && b.re.is_nan()))
            && (a.im == b.im || (a.im.is_nan() && b.im.is_nan()))
    }

    /// Four lanes of random systems (with exact zeros every `zero_every` entries, and one
    /// singular lane when asked) against nalgebra's LU (the same code for every size), lane by
    /// lane.
    fn check<const N: usize>(seed: &mut u64, zero_every: usize, singular_lane: Option<usize>) {
        const L: usize = 4;
        let mut vals = vec![[C::new(0.0, 0.0); L]; N * N];
        for (i, v) in vals.iter_mut().enumerate() {
            for (l, x) in v.iter_mut().enumerate() {
                let zero = (zero_every > 0 && (i + l) % zero_every == 0)
                    || (singular_lane == Some(l) && i % N == 1);
                *x = if zero { C::new(0.0, 0.0) } else { next(seed) };
            }
        }
        let mut b = [CLanes::<L>::splat(C::new(0.0, 0.0)); N];
        for v in b.iter_mut() {
            for l in 0..L {
                let x = next(seed);
                (v.re[l], v.im[l]) = (x.re, x.im);
            }
        }
        let lu = ComplexLu::<N, L>::new(|r, c| CLanes::from_fn(|l| vals[r * N + c][l]));
        let x = lu.solve(&b);
        for l in 0..L {
            let m = DMatrix::<C>::from_fn(N, N, |r, c| vals[r * N + c][l]);
            let rhs = DVector::<C>::from_fn(N, |r, _| b[r].lane(l));
            match (lu.lane_of(&x, l), m.lu().solve(&rhs)) {
                (Some(ours), Some(theirs)) => {
                    for (a, b) in ours.iter().zip(theirs.iter()) {
                        assert!(same_bits(*a, *b), "lane {l}: {a} against nalgebra's {b}");
                    }
                }
                (None, None) => {}
                (ours, theirs) => {
                    panic!("lane {l}: solvability differs: {ours:?} against {theirs:?}")
                }
            }
        }
    }

    #[test]
    fn every_lane_gives_nalgebras_bits_for_3_7_and_9_states() {
        let mut seed = 7;
        for round in 0..300 {
            let zero_every = [0, 2, 3, 5][round % 4];
            let singular = (round % 5 == 0).then_some(round % 4);
            check::<3>(&mut seed, zero_every, singular);
            check::<7>(&mut seed, zero_every, singular);
            check::<9>(&mut seed, zero_every, singular);
        }
    }

    #[test]
    fn a_singular_lane_has_no_solution_and_leaves_the_others_exact() {
        // Lane 0: a zero column (no pivot); lane 1: diag(1, 2i, −4).
        let d = [C::new(1.0, 0.0), C::new(0.0, 2.0), C::new(-4.0, 0.0)];
        let lu = ComplexLu::<3, 2>::new(|r, c| {
            CLanes::from_fn(|l| match (l, r == c) {
                (0, _) if c == 1 => C::new(0.0, 0.0),
                (0, _) => C::new((r + 2 * c) as f64, 1.0),
                (_, true) => d[r],
                _ => C::new(0.0, 0.0),
            })
        });
        let x = lu.solve(&[CLanes::splat(C::new(1.0, 0.0)); 3]);
        assert!(lu.lane_of(&x, 0).is_none());
        let y = lu.lane_of(&x, 1).expect("regular");
        assert_eq!(y, [C::new(1.0, 0.0), C::new(0.0, -0.5), C::new(-0.25, 0.0)]);
    }
}
