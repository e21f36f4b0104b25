//! The step kernel as a function of the damping coefficient, for semi-active control: a PWM
//! controller visits hundreds of duty levels per run and each needs Φ(dt) of its own c_s. The
//! kernel columns (Φ(dt) − I and the output rows) are entire functions of c_s, so a Chebyshev
//! interpolant on [c_min, c_max] reproduces them to rounding with a few exact evaluations;
//! the degree grows until the trailing coefficients vanish and the interpolant matches exact
//! evaluations between the nodes to [`TOLERANCE`] of each entry, else it is not used.

// Index loops over columns and rows mirror the kernel layout.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;

use crate::kernel::PaddedStep;
use crate::lanes::{Lane, Lanes};

/// Relative agreement, per kernel entry, with exact evaluations at check points.
pub const TOLERANCE: f64 = 1e-13;

/// Degrees tried.
const DEGREES: [usize; 3] = [12, 18, 26];

/// Dampings evaluated side by side by [`DampingFamily::eval8`].
pub const LANES: usize = 8;

/// Entries whose recurrences [`DampingFamily::eval8`] advances together.
const SUB: usize = 6;

/// Entries per block: as many as [`DampingFamily::eval8`] advances together, so that each
/// block takes only the terms of its own entries (entries are packed by their term counts,
/// which range from 2 to the full degree; blocks of 48 padded them all to the longest, twice
/// the work). An entry's leading zero coefficients leave the recurrence at zero, so the block
/// size changes no bit.
const PER_BLOCK: usize = SUB;

/// A trailing Chebyshev coefficient below this fraction of its entry's size is dropped: each
/// such term moves the entry by less than that, far inside [`TOLERANCE`].
const DROP: f64 = 1e-2 * TOLERANCE;

/// Up to [`PER_BLOCK`] kernel entries evaluated together with as many Chebyshev terms as the
/// first needs: `coef[k][e]`, zero past an entry's own terms and in padding.
#[derive(Debug, Clone, PartialEq)]
struct Block {
    coef: Vec<[f64; PER_BLOCK]>,
    /// Flat kernel index (column × KR + row) of each entry; entries past its length are padding.
    entries: Vec<usize>,
}

/// Chebyshev coefficients of the kernel entries over [lo, hi], packed by the terms each entry
/// needs: on the paper's set 48 entries of Φ − I take 4 to 12 terms (12 the degree), the output
/// rows are affine or constant in c_s, and the constant column is zero (skipped).
#[derive(Debug, Clone, PartialEq)]
pub struct DampingFamily {
    lo: f64,
    hi: f64,
    degree: usize,
    blocks: Vec<Block>,
    /// Entries that are zero for every c.
    zeros: Vec<usize>,
    /// Entries of a kernel (its flat length).
    len: usize,
}

/// Packs per-entry coefficients `coef[k][i]`, each entry trimmed to the terms above DROP of
/// its size `scale[i]`, into blocks of entries needing about as many terms.
fn pack(coef: &[Vec<f64>], scale: &[f64]) -> Vec<Block> {
    let len = scale.len();
    let terms = |i: usize| {
        (0..coef.len())
            .rev()
            .find(|&k| coef[k][i].abs() > DROP * scale[i])
            .map_or(0, |k| k + 1)
    };
    let mut order: Vec<(usize, usize)> = (0..len)
        .map(|i| (terms(i), i))
        .filter(|t| t.0 > 0)
        .collect();
    // Most terms first; ties by entry, so the packing is the same on every run.
    order.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    order
        .chunks(PER_BLOCK)
        .map(|part| {
            let coef = (0..part[0].0)
                .map(|k| {
                    let mut row = [0.0; PER_BLOCK];
                    for (e, &(t, i)) in part.iter().enumerate() {
                        if k < t {
                            row[e] = coef[k][i];
                        }
                    }
                    row
                })
                .collect();
            Block {
                coef,
                entries: part.iter().map(|t| t.1).collect(),
            }
        })
        .collect()
}

impl DampingFamily {
    /// Interpolates `exact(c)` over [lo, hi]; None when no degree reaches the tolerance (or the
    /// range is empty, where a family is not needed).
    pub fn new(lo: f64, hi: f64, exact: &mut dyn FnMut(f64) -> Vec<f64>) -> Option<DampingFamily> {
        if !(hi > lo && lo.is_finite() && hi.is_finite()) {
            return None;
        }
        for n in DEGREES {
            let values: Vec<Vec<f64>> = (0..n)
                .map(|j| {
                    let x = (PI * (j as f64 + 0.5) / n as f64).cos();
                    exact(0.5 * (lo + hi) + 0.5 * (hi - lo) * x)
                })
                .collect();
            let len = values[0].len();
            let mut coef = vec![vec![0.0; len]; n];
            for (k, ck) in coef.iter_mut().enumerate() {
                for (j, v) in values.iter().enumerate() {
                    let w = (PI * k as f64 * (j as f64 + 0.5) / n as f64).cos() * 2.0 / n as f64;
                    for (i, x) in v.iter().enumerate() {
                        ck[i] += w * x;
                    }
                }
            }
            // Each entry is judged against its own size over the range (entries differ by
            // many orders: Φ − I against the output rows).
            let mut scale = vec![0.0f64; len];
            for v in &values {
                for (i, x) in v.iter().enumerate() {
                    scale[i] = scale[i].max(x.abs());
                }
            }
            let within = |i: usize, err: f64| err <= TOLERANCE * scale[i];
            // Trailing coefficients must be at rounding level, and the interpolant must match
            // exact columns at the ends and between nodes.
            let tail_small = (0..len).all(|i| (n - 2..n).all(|k| within(i, coef[k][i].abs())));
            if !tail_small {
                continue;
            }
            let family = DampingFamily {
                lo,
                hi,
                degree: n,
                blocks: pack(&coef, &scale),
                zeros: Vec::new(),
                len,
            };
            let mut family = family;
            let kept: Vec<usize> = family
                .blocks
                .iter()
                .flat_map(|b| b.entries.iter().copied())
                .collect();
            family.zeros = (0..len).filter(|i| !kept.contains(i)).collect();
            let checks = [
                lo,
                hi,
                0.5 * (lo + hi) + 0.25 * (hi - lo) * (PI / n as f64).cos(),
            ];
            let close = checks.iter().all(|&c| {
                let (want, got) = (exact(c), family.eval(c));
                (0..len).all(|i| within(i, (want[i] - got[i]).abs()))
            });
            if close {
                return Some(family);
            }
        }
        None
    }

    /// The kernel at damping c, flat (Clenshaw's recurrence on a block of entries at a time,
    /// kept in registers), c in [lo, hi]. Inlined so that a dispatched caller vectorises it.
    #[inline(always)]
    pub fn eval(&self, c: f64) -> Vec<f64> {
        let x2 = 2.0 * (2.0 * c - (self.lo + self.hi)) / (self.hi - self.lo);
        let mut out = vec![0.0; self.len];
        for block in &self.blocks {
            // b_k = 2x b_{k+1} + (a_k − b_{k+2}): the bracket is off the dependent chain.
            // f = a_0/2 + x b_1 − b_2.
            let (mut b1, mut b2) = ([0.0; PER_BLOCK], [0.0; PER_BLOCK]);
            for a in block.coef[1..].iter().rev() {
                for e in 0..PER_BLOCK {
                    let b0 = x2 * b1[e] + (a[e] - b2[e]);
                    b2[e] = b1[e];
                    b1[e] = b0;
                }
            }
            let a0 = &block.coef[0];
            let mut f = [0.0; PER_BLOCK];
            for e in 0..PER_BLOCK {
                f[e] = 0.5 * a0[e] + 0.5 * x2 * b1[e] - b2[e];
            }
            for (&i, &v) in block.entries.iter().zip(&f) {
                if let Some(o) = out.get_mut(i) {
                    *o = v;
                }
            }
        }
        out
    }

    /// Entries of one kernel.
    pub fn len(&self) -> usize {
        self.len
    }

    /// [`DampingFamily::eval`] at eight dampings at once, one per SIMD lane, lane l's kernel
    /// into `out[l]` (at least `len` entries; the same bits per lane as `eval`: the same
    /// operations in the same order, none fused), advancing `S` entries' recurrences together
    /// (each entry's recurrence is its own chain, so the bits do not depend on `S`).
    #[inline(always)]
    pub fn eval8<const S: usize>(&self, c: &[f64; LANES], out: &mut [&mut [f64]; LANES]) {
        let l_len = self.len;
        assert!(
            out.iter().all(|k| k.len() >= l_len),
            "room for eight kernels"
        );
        let mut x2 = Lanes([0.0; LANES]);
        for l in 0..LANES {
            x2.0[l] = 2.0 * (2.0 * c[l] - (self.lo + self.hi)) / (self.hi - self.lo);
        }
        let half = Lanes::<LANES>::splat(0.5);
        // The zero entries one kernel at a time (its stores close together).
        for kernel in out.iter_mut() {
            for &i in &self.zeros {
                kernel[i] = 0.0;
            }
        }
        for block in &self.blocks {
            for e0 in (0..block.entries.len()).step_by(S) {
                let f = sub_block::<S>(&block.coef, e0, x2, half);
                for (e, &i) in block.entries[e0..].iter().take(S).enumerate() {
                    for (l, kernel) in out.iter_mut().enumerate() {
                        kernel[i] = f[e].0[l];
                    }
                }
            }
        }
    }

    /// [`DampingFamily::eval8`] compiled for the best instruction set of this CPU (same bits on
    /// every one), for callers outside a dispatched loop.
    pub fn eval8_dispatched(&self, c: &[f64; LANES], out: &mut [&mut [f64]; LANES]) {
        eval8_best(self, c, out)
    }

    /// Degree used (number of Chebyshev terms of the entries that need the most).
    #[cfg(test)]
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Kernel entries evaluated (the others are zero for every c).
    #[cfg(test)]
    pub fn entries(&self) -> usize {
        self.blocks.iter().map(|b| b.entries.len()).sum()
    }

    /// Chebyshev terms per evaluation, summed over entries (padding included): the work of one
    /// evaluation against `degree() × 90` unpacked.
    #[cfg(test)]
    pub fn terms(&self) -> usize {
        self.blocks.iter().map(|b| b.coef.len() * PER_BLOCK).sum()
    }
}

/// Clenshaw's recurrence for entries e0..e0+S of a block at eight x2 = 2x: the operations of
/// [`DampingFamily::eval`] per lane. The three-term rotation is unrolled by two so that b_{k+1}
/// and b_{k+2} swap roles instead of being copied.
#[inline(always)]
fn sub_block<const S: usize>(
    coef: &[[f64; PER_BLOCK]],
    e0: usize,
    x2: Lanes<LANES>,
    half: Lanes<LANES>,
) -> [Lanes<LANES>; S] {
    let zero = Lanes::<LANES>::splat(0.0);
    let (mut b1, mut b2) = ([zero; S], [zero; S]);
    let a = |k: usize, e: usize| Lanes::splat(coef[k][e0 + e]);
    let mut k = coef.len() - 1;
    // Invariant: b1 = b_{k+1}, b2 = b_{k+2}.
    while k >= 2 {
        for e in 0..S {
            b2[e] = x2 * b1[e] + (a(k, e) - b2[e]);
        }
        for e in 0..S {
            b1[e] = x2 * b2[e] + (a(k - 1, e) - b1[e]);
        }
        k -= 2;
    }
    if k == 1 {
        for e in 0..S {
            let b0 = x2 * b1[e] + (a(1, e) - b2[e]);
            b2[e] = b1[e];
            b1[e] = b0;
        }
    }
    // Plain loops, not closures handed to std: those may be compiled outside the caller's
    // instruction set.
    let mut f = [zero; S];
    for e in 0..S {
        f[e] = half * a(0, e) + half * x2 * b1[e] - b2[e];
    }
    f
}

/// [`DampingFamily::eval8`] with as many entries together as the instruction set's registers
/// hold (three on AVX2, whose eight lanes take two registers; [`SUB`] otherwise).
#[inline(always)]
fn eval8_for<K: PaddedStep>(
    family: &DampingFamily,
    c: &[f64; LANES],
    out: &mut [&mut [f64]; LANES],
    _variant: K,
) {
    if K::NARROW {
        family.eval8::<NARROW_SUB>(c, out)
    } else {
        family.eval8::<SUB>(c, out)
    }
}

/// Entries advanced together where eight lanes take two registers.
const NARROW_SUB: usize = 3;
const _: () = assert!(PER_BLOCK.is_multiple_of(NARROW_SUB));

crate::simd_dispatch! {
    fn eval8_best(family: &DampingFamily, c: &[f64; LANES], out: &mut [&mut [f64]; LANES]) -> () => eval8_for, with step
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Cols, KR};

    /// Eight kernels of `len` entries side by side in `v`, one slice each.
    fn kernels(v: &mut [f64], len: usize) -> [&mut [f64]; LANES] {
        let mut parts = v.chunks_exact_mut(len);
        std::array::from_fn(|_| parts.next().expect("eight kernels"))
    }

    fn flat(m: &Cols<f64>) -> Vec<f64> {
        m.iter().flatten().copied().collect()
    }

    #[test]
    fn an_entire_function_is_reproduced_to_rounding() {
        let f = |c: f64| {
            let mut cols = [[0.0; KR]; 9];
            for j in 0..9 {
                for r in 0..KR {
                    cols[j][r] = (1e-4 * c * (j + 1) as f64).exp() * (r as f64 + 1.0) + c * 1e-4;
                }
            }
            cols
        };
        let mut g = |c: f64| flat(&f(c));
        let fam = DampingFamily::new(0.0, 3000.0, &mut g).expect("converges");
        for c in [0.0, 17.0, 1234.5, 2999.0, 3000.0] {
            let (a, b) = (flat(&f(c)), fam.eval(c));
            for i in 0..9 * KR {
                assert!((a[i] - b[i]).abs() <= 1e-12 * a[i].abs(), "{c}");
            }
        }
        assert!(DampingFamily::new(1.0, 1.0, &mut g).is_none());
    }

    #[test]
    fn eight_lanes_give_the_bits_of_one_and_constant_entries_need_one_term() {
        // Entries of every kind: zero, constant, affine and entire in c.
        let f = |c: f64| {
            let mut cols = [[0.0; KR]; 9];
            for j in 0..9 {
                for r in 0..KR {
                    cols[j][r] = match (j + r) % 4 {
                        0 => 0.0,
                        1 => 0.25 * (r as f64 + 1.0),
                        2 => 1e-3 * c - j as f64,
                        _ => (-2e-4 * c * (j + 1) as f64).exp() * (r as f64 - 4.5),
                    };
                }
            }
            cols
        };
        let mut g = |c: f64| flat(&f(c));
        let fam = DampingFamily::new(10.0, 3000.0, &mut g).expect("converges");
        assert!(
            fam.entries() < 90 && fam.entries() > 60,
            "{}",
            fam.entries()
        );
        assert!(fam.terms() < fam.degree() * 90, "{} terms", fam.terms());
        let c = [10.0, 11.5, 400.0, 1234.5, 2000.0, 2999.0, 3000.0, 77.0];
        let len = 9 * KR;
        let mut out = vec![f64::NAN; LANES * len];
        fam.eval8_dispatched(&c, &mut kernels(&mut out, len));
        // However many entries advance together: the same bits.
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for together in [1, NARROW_SUB, SUB] {
            let mut other = vec![f64::NAN; LANES * len];
            let mut k = kernels(&mut other, len);
            match together {
                1 => fam.eval8::<1>(&c, &mut k),
                NARROW_SUB => fam.eval8::<NARROW_SUB>(&c, &mut k),
                _ => fam.eval8::<SUB>(&c, &mut k),
            }
            assert_eq!(bits(&other), bits(&out), "{together} together");
        }
        for (l, &cl) in c.iter().enumerate() {
            let (one, want) = (fam.eval(cl), flat(&f(cl)));
            for i in 0..len {
                assert_eq!(out[l * len + i].to_bits(), one[i].to_bits(), "lane {l}");
                let tol = 1e-12 * want[i].abs().max(1.0);
                assert!((one[i] - want[i]).abs() <= tol, "{cl}: {i}");
            }
        }
    }

    #[test]
    fn a_function_with_a_kink_is_refused() {
        let mut f = |c: f64| vec![(c - 1000.0).abs(); 9 * KR];
        assert!(DampingFamily::new(0.0, 3000.0, &mut f).is_none());
    }
}
