//! The step kernel as a function of the damping coefficient, for semi-active control: a PWM
//! controller visits hundreds of duty levels per run and each needs Φ(dt) of its own c_s. The
//! kernel columns (Φ(dt) − I and the output rows) are entire functions of c_s, so a Chebyshev
//! interpolant on [c_min, c_max] reproduces them to rounding with a few exact evaluations;
//! the degree grows until the trailing coefficients vanish and the interpolant matches exact
//! evaluations between the nodes to [`TOLERANCE`] of each entry, else it is not used.

// Index loops over columns and rows mirror the kernel layout.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;

use crate::kernel::{Cols, KR};

/// Relative agreement, per kernel entry, with exact evaluations at check points.
pub const TOLERANCE: f64 = 1e-13;

/// Entries of the kernel columns, flattened.
const L: usize = 9 * KR;

/// Degrees tried.
const DEGREES: [usize; 3] = [12, 18, 26];

/// Chebyshev coefficients of every entry of the kernel columns over [lo, hi].
#[derive(Debug, Clone, PartialEq)]
pub struct DampingFamily {
    lo: f64,
    hi: f64,
    coef: Vec<[f64; L]>,
}

fn flat(m: &Cols<f64>) -> [f64; L] {
    let mut f = [0.0; L];
    for j in 0..9 {
        f[j * KR..(j + 1) * KR].copy_from_slice(&m[j]);
    }
    f
}

impl DampingFamily {
    /// Interpolates `exact(c)` over [lo, hi]; None when no degree reaches the tolerance (or the
    /// range is empty, where a family is not needed).
    pub fn new(lo: f64, hi: f64, exact: &mut dyn FnMut(f64) -> Cols<f64>) -> Option<DampingFamily> {
        if !(hi > lo && lo.is_finite() && hi.is_finite()) {
            return None;
        }
        for n in DEGREES {
            let values: Vec<Cols<f64>> = (0..n)
                .map(|j| {
                    let x = (PI * (j as f64 + 0.5) / n as f64).cos();
                    exact(0.5 * (lo + hi) + 0.5 * (hi - lo) * x)
                })
                .collect();
            let mut coef = vec![[0.0; L]; n];
            for (k, ck) in coef.iter_mut().enumerate() {
                for (j, v) in values.iter().enumerate() {
                    let w = (PI * k as f64 * (j as f64 + 0.5) / n as f64).cos() * 2.0 / n as f64;
                    for (i, x) in flat(v).iter().enumerate() {
                        ck[i] += w * x;
                    }
                }
            }
            let family = DampingFamily { lo, hi, coef };
            // Each entry is judged against its own size over the range (entries differ by
            // many orders: Φ − I against the output rows).
            let mut scale = [[0.0f64; KR]; 9];
            for v in &values {
                for c in 0..9 {
                    for r in 0..KR {
                        scale[c][r] = scale[c][r].max(v[c][r].abs());
                    }
                }
            }
            let within = |c: usize, r: usize, err: f64| err <= TOLERANCE * scale[c][r];
            // Trailing coefficients must be at rounding level, and the interpolant must match
            // exact columns at the ends and between nodes.
            let tail_small = (0..9).all(|c| {
                (0..KR).all(|r| (n - 2..n).all(|k| within(c, r, family.coef[k][c * KR + r].abs())))
            });
            if !tail_small {
                continue;
            }
            let checks = [
                lo,
                hi,
                0.5 * (lo + hi) + 0.25 * (hi - lo) * (PI / n as f64).cos(),
            ];
            let close = checks.iter().all(|&c| {
                let (want, got) = (exact(c), family.eval(c));
                (0..9).all(|j| (0..KR).all(|r| within(j, r, (want[j][r] - got[j][r]).abs())))
            });
            if close {
                return Some(family);
            }
        }
        None
    }

    /// The kernel columns at damping c (Clenshaw's recurrence), c in [lo, hi]. Inlined so
    /// that the step loop's instruction set vectorises it.
    #[inline(always)]
    pub fn eval(&self, c: f64) -> Cols<f64> {
        let x2 = 2.0 * (2.0 * c - (self.lo + self.hi)) / (self.hi - self.lo);
        // b_k = a_k + 2x b_{k+1} − b_{k+2}, kept in two buffers updated in place.
        let (mut b1, mut b2) = ([0.0; L], [0.0; L]);
        for k in (1..self.coef.len()).rev() {
            let a = &self.coef[k];
            for i in 0..L {
                let b0 = a[i] + x2 * b1[i] - b2[i];
                b2[i] = b1[i];
                b1[i] = b0;
            }
        }
        let a0 = &self.coef[0];
        let mut out = [[0.0; KR]; 9];
        for j in 0..9 {
            for r in 0..KR {
                let i = j * KR + r;
                out[j][r] = 0.5 * a0[i] + 0.5 * x2 * b1[i] - b2[i];
            }
        }
        out
    }

    /// Degree used.
    pub fn degree(&self) -> usize {
        self.coef.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_entire_function_is_reproduced_to_rounding() {
        let mut f = |c: f64| {
            let mut cols = [[0.0; KR]; 9];
            for j in 0..9 {
                for r in 0..KR {
                    cols[j][r] = (1e-4 * c * (j + 1) as f64).exp() * (r as f64 + 1.0) + c * 1e-4;
                }
            }
            cols
        };
        let fam = DampingFamily::new(0.0, 3000.0, &mut f).expect("converges");
        for c in [0.0, 17.0, 1234.5, 2999.0, 3000.0] {
            let (a, b) = (f(c), fam.eval(c));
            for j in 0..9 {
                for r in 0..KR {
                    assert!((a[j][r] - b[j][r]).abs() <= 1e-12 * a[j][r].abs(), "{c}");
                }
            }
        }
        assert!(DampingFamily::new(1.0, 1.0, &mut f).is_none());
    }

    #[test]
    fn a_function_with_a_kink_is_refused() {
        let mut f = |c: f64| [[(c - 1000.0).abs(); KR]; 9];
        assert!(DampingFamily::new(0.0, 3000.0, &mut f).is_none());
    }
}
