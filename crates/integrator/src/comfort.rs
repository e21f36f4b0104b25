//! The ISO 2631-1 W_k filter inside a run (SPEC §8): eight linear states f driven by the
//! sprung-mass acceleration z̈_s, discretised with the vehicle by the same method. The
//! augmented system [[Ā, 0], [B c, A_f]] (c the mode's z̈_s row) is split by g = f − X z
//! ([`WkMode`]) into the vehicle and the free filter, so a run carries g: each step it takes
//! the filter's own block-diagonal step, and a_w = C g + (C X)·z comes out of the kernel. A
//! step change of the road input, a mode switch, an impact (whose velocity jump is a Dirac in
//! z̈_s) or a new damping moves g so that f stays what it was. The direct form with the full
//! coupling G of the augmented step ([`coupling`], [`WkStep::direct`]) is the check.

// Index loops over rows and blocks mirror the matrix layout.
#![allow(clippy::needless_range_loop)]

use hvrs_model::comfort::{WkFilter, NF};
use hvrs_model::config::Method;
use hvrs_model::plant::{Mat9, Mode, Row9, W, ZR};
use nalgebra::{Complex, SMatrix, SVector};

use crate::complex_lu::{CLanes, ComplexLu};
use crate::lanes::{Lane, Lanes};
use crate::wk_basis::{needs_free, superposed, BasisOne};

/// Size of the augmented system: z = (x, w, 1) and the filter states.
const NA: usize = 9 + NF;

type Aug = SMatrix<f64, NA, NA>;

/// The coupling of the filter to the vehicle over one step, column-major over z like a kernel:
/// `cols[j][i]` is G_ij.
pub type WkCols<L> = [[L; NF]; 9];

/// The filter's own step over dt: E_f = Φ_f − I, block diagonal (two entries per row: the
/// row's block), and the output row C.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkStep {
    /// Row i: (E_f[i][2k], E_f[i][2k+1]) for the block k = i / 2.
    pub e: [[f64; 2]; NF],
    /// a_w = C f.
    pub c: [f64; NF],
}

/// The augmented matrix of a mode at damping setting: Ā on z, the filter driven by z̈_s = c·z.
fn augmented(abar: &Mat9, body_acc: &Row9, filter: &WkFilter) -> Aug {
    let mut m = Aug::zeros();
    for r in 0..9 {
        for j in 0..9 {
            m[(r, j)] = abar[(r, j)];
        }
    }
    for i in 0..NF {
        for j in 0..9 {
            m[(9 + i, j)] = filter.b[i] * body_acc[j];
        }
        for k in 0..NF {
            m[(9 + i, 9 + k)] = filter.a[i][k];
        }
    }
    m
}

/// `exp(M dt) − I` of a dense matrix: scaled to ‖M τ‖₁ ≤ 1/4, a 14-term Taylor series, then
/// doubled with E(2τ) = 2E + E².
fn expm1_dense(m: &Aug, dt: f64) -> Aug {
    let norm = m.abs().row_sum().amax() * dt;
    let s = if norm > 0.25 {
        (norm / 0.25).log2().ceil() as i32
    } else {
        0
    };
    let x = m * (dt / 2f64.powi(s));
    // Horner: X (I + X/2 (I + X/3 (… (I + X/14)))).
    let id = Aug::identity();
    let mut acc = id;
    for k in (2..=14).rev() {
        acc = id + x * acc / k as f64;
    }
    let mut e = x * acc;
    for _ in 0..s {
        e = e * 2.0 + e * e;
    }
    e
}

/// `T₄(M dt) − I`, RK4 of the augmented system as a matrix.
fn rk4_dense(m: &Aug, dt: f64) -> Aug {
    let id = Aug::identity();
    let x = m * dt;
    x * (id + x * (id + x * (id + x / 4.0) / 3.0) / 2.0)
}

/// The step of the augmented system by `method` at `dt`.
fn augmented_step(m: &Aug, dt: f64, method: Method) -> Aug {
    match method {
        Method::Exact => expm1_dense(m, dt),
        Method::Rk4 => rk4_dense(m, dt),
    }
}

/// G of a mode (its z̈_s row over z, its Ā) at dt: the filter rows of the augmented step.
pub fn coupling(
    abar: &Mat9,
    body_acc: &Row9,
    filter: &WkFilter,
    dt: f64,
    method: Method,
) -> WkCols<f64> {
    let e = augmented_step(&augmented(abar, body_acc, filter), dt, method);
    let mut g = [[0.0; NF]; 9];
    for j in 0..9 {
        for i in 0..NF {
            g[j][i] = e[(9 + i, j)];
        }
    }
    g
}

impl WkStep {
    /// The filter's own step at dt (the same for every mode and damping).
    pub fn new(filter: &WkFilter, dt: f64, method: Method) -> WkStep {
        let e = augmented_step(
            &augmented(&Mat9::zeros(), &Row9::zeros(), filter),
            dt,
            method,
        );
        let mut out = WkStep {
            e: [[0.0; 2]; NF],
            c: filter.c,
        };
        for i in 0..NF {
            let b = 2 * (i / 2);
            out.e[i] = [e[(9 + i, 9 + b)], e[(9 + i, 9 + b + 1)]];
        }
        out
    }
}

impl WkStep {
    /// [`WkStep::new`] of the standard's filter ([`filter`]) at dt (s) and method, kept per
    /// thread for the next call: every run and batch of a sweep steps the same filter, and
    /// building it is a 17-state matrix exponential.
    pub fn standard(dt: f64, method: Method) -> WkStep {
        thread_local! {
            static LAST: std::cell::Cell<Option<(u64, Method, WkStep)>> = const { std::cell::Cell::new(None) };
        }
        let key = dt.to_bits();
        LAST.with(|last| match last.get() {
            Some((k, m, step)) if k == key && m == method => step,
            _ => {
                let step = WkStep::new(&filter(), dt, method);
                last.set(Some((key, method, step)));
                step
            }
        })
    }
}

impl WkStep {
    /// C g, the filter's own share of a_w (the rest is r·z, a kernel row).
    #[inline(always)]
    pub fn output<L: Lane>(&self, f: &[L; NF]) -> L {
        let mut a = L::splat(0.0);
        for i in 0..NF {
            a = L::splat(self.c[i]).fma(f[i], a);
        }
        a
    }

    /// The free filter over one full step: g ← g + E_f g (two fused terms per row, from the
    /// step's start values).
    #[inline(always)]
    pub fn advance<L: Lane>(&self, g: &mut [L; NF]) {
        let g0 = *g;
        for i in 0..NF {
            let b = 2 * (i / 2);
            let d = L::splat(self.e[i][0]).fma(g0[b], L::splat(self.e[i][1]) * g0[b + 1]);
            g[i] = g0[i] + d;
        }
    }

    /// The direct form of one step, the independent check of the rebased one: f ← f + (G z +
    /// E_f f) with G from [`coupling`].
    pub fn direct<L: Lane>(&self, g: &WkCols<L>, f: &mut [L; NF], x: &[L; 7], w: L) {
        let z = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w];
        let mut acc = g[8];
        for j in 0..8 {
            for i in 0..NF {
                acc[i] = g[j][i].fma(z[j], acc[i]);
            }
        }
        let f0 = *f;
        for i in 0..NF {
            let b = 2 * (i / 2);
            let d =
                L::splat(self.e[i][0]).fma(f0[b], L::splat(self.e[i][1]).fma(f0[b + 1], acc[i]));
            f[i] = f0[i] + d;
        }
    }
}

/// The filter's states relative to a mode (SPEC §8): with X solving X Ā − A_f X = B c (c the
/// mode's z̈_s row), g = f − X z is free of the vehicle, ġ = A_f g, in every mode and for
/// either method (the similarity [[I, 0], [−X, I]] splits the augmented system into Ā and
/// A_f). So a step costs the filter's own 2×2 blocks, a_w = C g + (C X)·z is one more kernel
/// row, and only a change of z that the step does not carry — the road input's step change,
/// a mode switch, an impact, a new damping — moves g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkMode {
    /// X by columns: `x[j][i]` is row i (filter state i) at z_j, z = (x, w, 1).
    pub x: [[f64; NF]; 9],
}

impl WkMode {
    /// No coupling: the comfort metrics are off (a_w's rows are zero).
    pub const ZERO: WkMode = WkMode { x: [[0.0; NF]; 9] };

    /// X of a mode from its Ā and z̈_s row, block by block in the filter's complex modal
    /// coordinate ζ = f₁ + i f₂ (ζ̇ = p ζ + u): ŷ (Ā − p I) = c, X rows = (Re ŷ, Im ŷ). The
    /// rows of w and 1 in Ā are zero, so ŷ_x (A − p I) = c_x is a 7×7 system; the road row of A
    /// is zero off its diagonal (the road does not feel the vehicle), so its vehicle part is a
    /// 6×6 solve and ŷ_r, ŷ_w, ŷ_1 follow. None when a filter pole is (to rounding) an
    /// eigenvalue of the mode; the residual of the whole 7×7 system checks the result.
    pub fn new(abar: &Mat9, body_acc: &Row9, filter: &WkFilter) -> Option<WkMode> {
        const B: usize = NF / 2;
        const V: usize = ZR;
        let poles = CLanes::<B>::from_fn(|k| filter.pole(k));
        // (A − p I)ᵀ ŷ_xᵀ = c_xᵀ, one block per lane.
        let entry = |r: usize, j: usize| {
            let v = CLanes::splat(Complex::new(abar[(j, r)], 0.0));
            if r == j {
                v.sub(poles)
            } else {
                v
            }
        };
        let rhs: [CLanes<B>; 7] =
            std::array::from_fn(|r| CLanes::splat(Complex::new(body_acc[r], 0.0)));
        // The vehicle's rows do not involve ŷ_r (A's road row is zero there); the road's row
        // then gives ŷ_r.
        let lu = ComplexLu::<V, B>::new(entry);
        let vehicle = lu.solve(&std::array::from_fn(|r| rhs[r]));
        let mut road = rhs[ZR];
        for (j, y) in vehicle.iter().enumerate() {
            road = road.sub(entry(ZR, j).mul(*y));
        }
        let road = road.div(entry(ZR, ZR));
        let sol: [CLanes<B>; 7] = std::array::from_fn(|r| if r < V { vehicle[r] } else { road });
        // The residual m ŷ − c of the whole system, summed over the columns in order.
        let resid: [CLanes<B>; 7] = std::array::from_fn(|r| {
            let mut v = entry(r, 0).mul(sol[0]);
            for j in 1..7 {
                v = entry(r, j).mul(sol[j]).add(v);
            }
            v.sub(rhs[r])
        });
        // Largest |Re| or |Im| (within √2 of the modulus, without a hypot per entry).
        let scale = (0..7)
            .fold(0.0f64, |a, r| a.max(body_acc[r].abs()))
            .max(1e-300);
        let mut x = [[0.0; NF]; 9];
        for k in 0..B {
            lu.lane_of(&vehicle, k)?;
            let yx: [Complex<f64>; 7] = std::array::from_fn(|r| sol[r].lane(k));
            let size = resid
                .iter()
                .fold(0.0f64, |a, c| a.max(c.re[k].abs()).max(c.im[k].abs()));
            if size.is_nan() || size > 1e-9 * scale {
                return None;
            }
            // Columns w and 1: ŷ_x·Ā[:7, j] − p ŷ_j = c_j.
            let tail = |j: usize| {
                let mut v = Complex::new(0.0, 0.0);
                for r in 0..7 {
                    v += yx[r] * abar[(r, j)];
                }
                (v - body_acc[j]) / filter.pole(k)
            };
            let y: [Complex<f64>; 9] = std::array::from_fn(|j| if j < 7 { yx[j] } else { tail(j) });
            if y.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()) {
                return None;
            }
            for j in 0..9 {
                x[j][2 * k] = y[j].re;
                x[j][2 * k + 1] = y[j].im;
            }
        }
        Some(WkMode { x })
    }

    /// X's column for the road input w: how g moves when w steps.
    pub fn input_column(&self) -> [f64; NF] {
        self.x[W]
    }

    /// The kernel row C X over z: a_w = C g + r·z.
    pub fn output_row(&self, filter: &WkFilter) -> [f64; 9] {
        std::array::from_fn(|j| (0..NF).map(|i| filter.c[i] * self.x[j][i]).sum())
    }

    /// X z, every row a sum from −0 over the columns in order (as `Iterator::sum`), all
    /// rows at once.
    #[inline(always)]
    fn apply(&self, z: &[f64; 9]) -> [f64; NF] {
        let mut acc = Lanes::<NF>::splat(-0.0);
        for j in 0..9 {
            acc = acc + Lanes(self.x[j]) * Lanes::splat(z[j]);
        }
        acc.0
    }
}

/// X over a range of damping c (the duty levels of a semi-active run), exact and cheap: c
/// enters Ā and the z̈_s row as a rank-one term δ b dᵀ and δ a dᵀ (δ = c − c₀, the damper
/// force along its velocity), so by Sherman–Morrison each block's ŷ(c) = ŷ₀ + q δ (a − s)/(1 +
/// δ β), with q = dᵀ (Ā₀ − p I)⁻¹, s = ŷ₀·b, β = q·b. (X is a rational function of c with
/// poles near the range where a vehicle mode passes a filter pole; a polynomial in c would
/// need a very high degree.)
#[derive(Debug, Clone, PartialEq)]
pub struct WkDamping {
    c0: f64,
    a: f64,
    y0: [SVector<Complex<f64>, 9>; NF / 2],
    s: [Complex<f64>; NF / 2],
    beta: [Complex<f64>; NF / 2],
    /// q (its only copy) by column: lanes (2k, 2k + 1) of column j are (Re, Im) of block k's
    /// q_j, so that every block's q·z is one register's chain ([`WkDamping::shift`]).
    q_cols: [Lanes<8>; 9],
}

impl WkDamping {
    /// From a mode's Ā and z̈_s row at two dampings c₀ and c₁ (N·s/m); None when the change
    /// is not rank one or a block's solve fails (the levels are then built exactly).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        (c0, abar0, acc0): (f64, &Mat9, &Row9),
        (c1, abar1, acc1): (f64, &Mat9, &Row9),
        filter: &WkFilter,
    ) -> Option<WkDamping> {
        let h = c1 - c0;
        if h == 0.0 || h.is_nan() {
            return None;
        }
        let d_mat = (abar1 - abar0) / h;
        let d_acc = (acc1 - acc0) / h;
        // b dᵀ from the largest entry's column and row, checked entry by entry.
        let (mut i0, mut j0) = (0, 0);
        for i in 0..9 {
            for j in 0..9 {
                if d_mat[(i, j)].abs() > d_mat[(i0, j0)].abs() {
                    (i0, j0) = (i, j);
                }
            }
        }
        let pivot = d_mat[(i0, j0)];
        if pivot == 0.0 {
            return None;
        }
        let b = d_mat.column(j0).into_owned();
        let d = d_mat.row(i0).transpose() / pivot;
        let scale = d_mat.amax();
        if (d_mat - b * d.transpose()).amax() > 1e-12 * scale {
            return None;
        }
        let a = d_acc[j0];
        if (d_acc - d * a).amax() > 1e-12 * d_acc.amax().max(1e-300) {
            return None;
        }
        let cx = |v: &SVector<f64, 9>| v.map(|x| Complex::new(x, 0.0));
        let (bc, dc) = (cx(&b), cx(&d));
        let acc0c: SVector<Complex<f64>, 9> = SVector::from_fn(|r, _| Complex::new(acc0[r], 0.0));
        let zero = SVector::<Complex<f64>, 9>::zeros();
        let mut out = WkDamping {
            c0,
            a,
            y0: [zero; NF / 2],
            s: [Complex::new(0.0, 0.0); NF / 2],
            beta: [Complex::new(0.0, 0.0); NF / 2],
            q_cols: [Lanes::splat(0.0); 9],
        };
        // (Ā₀ − p I)ᵀ, one block per lane, for both right-hand sides.
        let poles = CLanes::<{ NF / 2 }>::from_fn(|k| filter.pole(k));
        let lu = ComplexLu::<9, { NF / 2 }>::new(|r, j| {
            let v = CLanes::splat(Complex::new(abar0[(j, r)], 0.0));
            if r == j {
                v.sub(poles)
            } else {
                v
            }
        });
        let lanes = |v: &SVector<Complex<f64>, 9>| std::array::from_fn(|r| CLanes::splat(v[r]));
        let (y0s, qs) = (lu.solve(&lanes(&acc0c)), lu.solve(&lanes(&dc)));
        for k in 0..NF / 2 {
            let y0 = SVector::from(lu.lane_of(&y0s, k)?);
            let q = SVector::from(lu.lane_of(&qs, k)?);
            out.s[k] = y0.dot(&bc);
            out.beta[k] = q.dot(&bc);
            out.y0[k] = y0;
            for (j, col) in out.q_cols.iter_mut().enumerate() {
                col.0[2 * k] = q[j].re;
                col.0[2 * k + 1] = q[j].im;
            }
        }
        Some(out)
    }

    /// The block factors φ_k(c) = δ (a − s_k)/(1 + δ β_k) at damping c (N·s/m), with the
    /// input column X_w they give.
    pub fn phi(&self, c: f64) -> WkLevel {
        let delta = c - self.c0;
        let phi: [Complex<f64>; NF / 2] =
            std::array::from_fn(|k| (self.a - self.s[k]) * delta / (1.0 + self.beta[k] * delta));
        let xw = std::array::from_fn(|i| {
            let y = self.y0[i / 2][W] + self.q(i / 2, W) * phi[i / 2];
            if i % 2 == 0 {
                y.re
            } else {
                y.im
            }
        });
        WkLevel { phi, xw }
    }

    /// Block k's q over z's entry j (stored by column, [`WkDamping::shift`]).
    #[inline(always)]
    fn q(&self, k: usize, j: usize) -> Complex<f64> {
        Complex::new(self.q_cols[j].0[2 * k], self.q_cols[j].0[2 * k + 1])
    }

    /// X at damping c (N·s/m).
    pub fn at(&self, c: f64) -> WkMode {
        self.at_level(&self.phi(c))
    }

    /// X of a level in rank-one form.
    pub fn at_level(&self, level: &WkLevel) -> WkMode {
        let mut wk = WkMode::ZERO;
        for k in 0..NF / 2 {
            for j in 0..9 {
                let y = self.y0[k][j] + self.q(k, j) * level.phi[k];
                wk.x[j][2 * k] = y.re;
                wk.x[j][2 * k + 1] = y.im;
            }
        }
        wk
    }

    /// The kernel rows C X (a_w = C g + r·z) of eight levels (a chunk of duty levels) from
    /// their rank-one form, one per SIMD lane: the bits of `at_level(level).output_row(filter)`
    /// for each, without building X (a run builds ~1000 levels), compiled for the best
    /// instruction set of this CPU (plain multiply and add: the same bits on every one).
    pub fn output_rows8(&self, levels: &[WkLevel; 8], filter: &WkFilter) -> [[f64; 9]; 8] {
        output_rows8_best(self, levels, filter)
    }
}

crate::simd_dispatch! {
    fn output_rows8_best(fam: &WkDamping, levels: &[WkLevel; 8], filter: &WkFilter) -> [[f64; 9]; 8] => output_rows8
}

/// The body of [`WkDamping::output_rows8`].
#[inline(always)]
fn output_rows8(fam: &WkDamping, levels: &[WkLevel; 8], filter: &WkFilter) -> [[f64; 9]; 8] {
    type L8 = Lanes<8>;
    let (mut re, mut im) = ([L8::splat(0.0); NF / 2], [L8::splat(0.0); NF / 2]);
    for (l, level) in levels.iter().enumerate() {
        for k in 0..NF / 2 {
            re[k].0[l] = level.phi[k].re;
            im[k].0[l] = level.phi[k].im;
        }
    }
    let mut out = [[0.0; 9]; 8];
    for j in 0..9 {
        // y = ŷ₀ + q φ per block as num-complex computes it, then Σ C_i y_i from −0 in
        // order (as `Iterator::sum`).
        let mut acc = L8::splat(-0.0);
        for k in 0..NF / 2 {
            let (q, y0) = (fam.q(k, j), fam.y0[k][j]);
            let (qr, qi) = (L8::splat(q.re), L8::splat(q.im));
            let y_re = L8::splat(y0.re) + (qr * re[k] - qi * im[k]);
            let y_im = L8::splat(y0.im) + (qr * im[k] + qi * re[k]);
            acc = acc + L8::splat(filter.c[2 * k]) * y_re;
            acc = acc + L8::splat(filter.c[2 * k + 1]) * y_im;
        }
        for (l, row) in out.iter_mut().enumerate() {
            row[j] = acc.0[l];
        }
    }
    out
}

impl WkDamping {
    /// How g moves when the damping changes from level `from` to `to` at z (the step's start):
    /// g += (X_from − X_to) z = (Re, Im) of (φ_from − φ_to)(q·z) per block.
    #[inline(always)]
    pub fn shift(&self, from: &WkLevel, to: &WkLevel, z: &[f64; 9], g: &mut [f64; NF]) {
        // Every block's q·z at once, each part summed from zero over j in order (the bits of
        // a complex sum q_0 z_0 + q_1 z_1 + ...).
        let mut qz_all = Lanes::<8>::splat(0.0);
        for j in 0..9 {
            qz_all = qz_all + self.q_cols[j] * Lanes::splat(z[j]);
        }
        for k in 0..NF / 2 {
            let qz = Complex::new(qz_all.0[2 * k], qz_all.0[2 * k + 1]);
            let d = (from.phi[k] - to.phi[k]) * qz;
            g[2 * k] += d.re;
            g[2 * k + 1] += d.im;
        }
    }
}

/// A duty level's X in the rank-one form of [`WkDamping`]: its block factors and the input
/// column X_w.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkLevel {
    /// φ_k per block.
    pub phi: [Complex<f64>; NF / 2],
    /// X_w.
    pub xw: [f64; NF],
}

impl WkLevel {
    /// Nothing (the comfort metrics off).
    pub const ZERO: WkLevel = WkLevel {
        phi: [Complex::new(0.0, 0.0); NF / 2],
        xw: [0.0; NF],
    };
}

/// The road input's change at a step start: g ← g − X_w (w − w_prev), every lane alike.
#[inline(always)]
pub fn enter<L: Lane>(g: &mut [L; NF], xw: &[L; NF], dw: L) {
    for i in 0..NF {
        g[i] = (L::splat(0.0) - xw[i]).fma(dw, g[i]);
    }
}

crate::simd_dispatch! {
    /// A change inside a step at τ (s from its start): the mode `from` at z⁻ becomes `to` at
    /// z⁺, with an impact's velocity jump Δv_s of the sprung mass (m/s, whose Dirac in z̈_s the
    /// filter integrates: f ← f + B Δv_s). f stays as it was; g, kept at the step's start,
    /// takes e^{−A_f τ} (X_from z⁻ − X_to z⁺ + B Δv_s). Compiled per instruction set (the two
    /// X z in whole registers; no multiply-add is fused, so every copy gives the same bits).
    #[allow(clippy::too_many_arguments)]
    pub fn rebase(g: &mut [f64; NF], filter: &WkFilter, from: &WkMode, to: &WkMode, z_minus: &[f64; 9], z_plus: &[f64; 9], dv_s: f64, tau: f64) -> () => rebase_impl
}

/// [`rebase`] for one instruction set.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rebase_impl(
    g: &mut [f64; NF],
    filter: &WkFilter,
    from: &WkMode,
    to: &WkMode,
    z_minus: &[f64; 9],
    z_plus: &[f64; 9],
    dv_s: f64,
    tau: f64,
) {
    let (a, b) = (from.apply(z_minus), to.apply(z_plus));
    if tau == 0.0 {
        // At the step's start e^{−A_f τ} = I.
        for i in 0..NF {
            g[i] += a[i] - b[i] + filter.b[i] * dv_s;
        }
        return;
    }
    let factors = crate::pole_exp::back_factors(filter, tau);
    for k in 0..NF / 2 {
        let i = 2 * k;
        let d = Complex::new(
            a[i] - b[i] + filter.b[i] * dv_s,
            a[i + 1] - b[i + 1] + filter.b[i + 1] * dv_s,
        );
        let back = factors[k] * d;
        g[i] += back.re;
        g[i + 1] += back.im;
    }
}

/// g at a run's start, the filter at rest (f = 0) before the first input: g = −X (x₀, 0, 1).
pub fn at_rest(mode: &WkMode, x0: &[f64; 7]) -> [f64; NF] {
    let z = [x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6], 0.0, 1.0];
    mode.apply(&z).map(|v| -v)
}

/// The W_k realisation every run uses (built once per thread).
pub fn filter() -> WkFilter {
    thread_local! {
        static FILTER: WkFilter = WkFilter::new();
    }
    FILTER.with(|f| *f)
}

/// The W_k filter of one run as it goes: g relative to the mode and damping in force.
#[derive(Debug, Clone)]
pub struct WkTrack {
    /// g = f − X z at the current step's start.
    pub g: [f64; NF],
    /// The road input of the step before, m/s.
    pub w_prev: f64,
    /// The filter's own step.
    pub step: WkStep,
    /// The filter.
    pub filter: WkFilter,
    /// X of the mode and damping g is relative to.
    pub mode: WkMode,
    /// That mode and duty slot.
    pub key: (Mode, usize),
    /// X_w of what g is relative to.
    pub xw: [f64; NF],
    /// With semi-active duty levels from the damping family: X in the rank-one form.
    pub level: Option<WkLevel>,
    /// The MTVV's running window.
    pub window: crate::window::Window<f64>,
    /// Until the run's first mode or damping change, a_w by superposition of the road's unit
    /// responses (as a batch of linear runs takes it); None from that change on.
    pub sup: Option<Box<Superposed>>,
    /// g is kept up to date while superposed (false only for a run that cannot change mode
    /// or damping, which needs only the superposition).
    pub recurse: bool,
}

/// A run's a_w before its first mode or damping change ([`crate::wk_basis`]): its own unit
/// responses, stepped with the road, and its input column and rest state.
#[derive(Debug, Clone)]
pub struct Superposed {
    gen: BasisOne,
    /// 0 − X_w of the mode the run starts in.
    pub nxw: [f64; NF],
    /// g at rest.
    pub g0: [f64; NF],
    /// g₀ ≠ 0: the free responses are needed.
    pub free: bool,
    /// This step's R(k) and Q(k).
    r: [f64; NF],
    q: [f64; NF],
}

impl Superposed {
    fn new(step: &WkStep, xw: &[f64; NF], g0: &[f64; NF]) -> Box<Superposed> {
        Box::new(Superposed {
            gen: BasisOne::new(step),
            nxw: xw.map(|v| 0.0 - v),
            g0: *g0,
            free: needs_free(g0),
            r: [0.0; NF],
            q: [0.0; NF],
        })
    }
}

impl WkTrack {
    /// The filter at rest before a run from x₀ in a mode and slot (`key`) with X `mode`.
    pub fn new(
        dt: f64,
        method: Method,
        mode: &WkMode,
        key: (Mode, usize),
        x0: &[f64; 7],
    ) -> WkTrack {
        let filter = filter();
        let step = WkStep::standard(dt, method);
        let (g, xw) = (at_rest(mode, x0), mode.input_column());
        WkTrack {
            g,
            w_prev: 0.0,
            step,
            filter,
            mode: *mode,
            key,
            xw,
            level: None,
            window: crate::window::Window::new(dt),
            sup: Some(Superposed::new(&step, &xw, &g)),
            recurse: true,
        }
    }

    /// The step's start with road input w (m/s).
    #[inline(always)]
    pub fn enter(&mut self, w: f64) {
        if self.recurse || self.sup.is_none() {
            enter(&mut self.g, &self.xw, w - self.w_prev);
        }
        self.w_prev = w;
        if let Some(s) = self.sup.as_deref_mut() {
            (s.r, s.q) = s.gen.enter(w, s.free);
        }
    }

    /// Leaves the superposition (a mode or damping change comes): g from the unit filters
    /// where it was not kept.
    fn unsuperpose(&mut self) {
        if let Some(s) = self.sup.take() {
            if !self.recurse {
                self.g = s.gen.state(&s.nxw, &s.g0, s.free);
                self.recurse = true;
            }
        }
    }

    /// a_w at the step's start from the kernel's r·z.
    #[inline(always)]
    pub fn weighted(&self, rz: f64) -> f64 {
        match self.sup.as_deref() {
            Some(s) => superposed(rz, &s.nxw, &s.r, &s.g0, s.free.then_some(&s.q)),
            None => self.step.output(&self.g) + rz,
        }
    }

    /// The free filter over the whole step (after any switch inside it).
    #[inline(always)]
    pub fn advance(&mut self) {
        if self.recurse || self.sup.is_none() {
            self.step.advance(&mut self.g);
        }
        if let Some(s) = self.sup.as_deref_mut() {
            s.gen.advance(s.free);
        }
    }

    /// A new mode or damping (X `to`, its mode and slot `key`) at τ (s) into the step, from
    /// z⁻ to z⁺ with the sprung mass's velocity jump Δv_s (m/s) of an impact.
    #[allow(clippy::too_many_arguments)]
    pub fn switch(
        &mut self,
        to: &WkMode,
        key: (Mode, usize),
        z_minus: &[f64; 9],
        z_plus: &[f64; 9],
        dv_s: f64,
        tau: f64,
    ) {
        self.unsuperpose();
        rebase(
            &mut self.g,
            &self.filter,
            &self.mode,
            to,
            z_minus,
            z_plus,
            dv_s,
            tau,
        );
        self.mode = *to;
        self.xw = to.input_column();
        self.key = key;
    }

    /// The filter of a semi-active run on the damping family's levels, at rest at x₀ in the
    /// passive setting `start` (X in rank-one form).
    pub fn on_levels(&mut self, fam: &WkDamping, start: &WkLevel, x0: &[f64; 7]) {
        let x = fam.at_level(start);
        self.g = at_rest(&x, x0);
        self.mode = x;
        self.xw = start.xw;
        self.level = Some(*start);
        self.sup = Some(Superposed::new(&self.step, &self.xw, &self.g));
    }

    /// A new duty level from the family at the step's start (z unchanged); a run on family
    /// levels has no mode switches, so only g, X_w and the key follow. Inlined into the
    /// dispatched loops (a third of the steps change level).
    #[inline(always)]
    pub fn relevel_family(
        &mut self,
        fam: &WkDamping,
        to: &WkLevel,
        key: (Mode, usize),
        z: &[f64; 9],
    ) {
        if key == self.key {
            return;
        }
        if let Some(from) = self.level {
            self.unsuperpose();
            fam.shift(&from, to, z, &mut self.g);
            self.level = Some(*to);
            self.xw = to.xw;
            self.key = key;
        }
    }

    /// A new damping at the step's start (z unchanged): a semi-active level change.
    #[inline]
    pub fn relevel(&mut self, to: &WkMode, key: (Mode, usize), z: &[f64; 9]) {
        if key != self.key {
            self.switch(to, key, z, z, 0.0, 0.0);
        }
    }
}

pub use crate::window::MTVV_TAU;

#[cfg(test)]
mod tests {
    use super::*;
    use hvrs_model::comfort::wk_magnitude;

    #[test]
    fn the_discrete_filter_weights_a_sine_as_the_analogue_w_k() {
        // A sine of z̈_s through the filter alone (z̈_s given as a held input through the
        // coupling of a system whose only state is the input): the steady amplitude ratio is
        // |W_k| at that frequency.
        let filter = WkFilter::new();
        let dt = 1e-4;
        let step = WkStep::new(&filter, dt, Method::Exact);
        for f_hz in [1.0, 4.0, 8.0, 20.0] {
            // z̈_s = the input w itself: Ā = 0, the output row picks w.
            let mut row = Row9::zeros();
            row[7] = 1.0;
            let g = coupling(&Mat9::zeros(), &row, &filter, dt, Method::Exact);
            let mut f = [0.0; NF];
            let (mut peak_in, mut peak_out) = (0.0f64, 0.0f64);
            let n = (20.0 / f_hz / dt) as usize;
            for k in 0..n {
                // The held input over step k is the sine at its midpoint (a smooth input).
                let u = (2.0 * std::f64::consts::PI * f_hz * (k as f64 + 0.5) * dt).sin();
                if k > n / 2 {
                    peak_in = peak_in.max(u.abs());
                    peak_out = peak_out.max(step.output(&f).abs());
                }
                step.direct(&g, &mut f, &[0.0; 7], u);
            }
            let ratio = peak_out / peak_in;
            assert!(
                (ratio / wk_magnitude(f_hz) - 1.0).abs() < 5e-3,
                "{f_hz} Hz: {ratio} vs |W_k| = {}",
                wk_magnitude(f_hz)
            );
        }
    }

    /// The road inputs of a test: a few step changes of either sign.
    fn inputs(n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| ((k * 7919 % 23) as f64 - 11.0) * 0.02)
            .collect()
    }

    #[test]
    fn a_track_that_kept_no_g_recovers_it_from_its_unit_filters() {
        // Two tracks from a raised road (g₀ ≠ 0): one keeps g as it goes, one only the
        // superposition. Both give the same a_w bits; leaving the superposition, the second
        // rebuilds g from its unit filters, to rounding of the first's.
        use hvrs_model::plant::Plant;
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let sys = plant.mode_system(Mode::Free, cfg.absorber.c_s());
        let wk = WkMode::new(&sys.abar, &sys.body_acc, &WkFilter::new()).expect("X");
        let mut x0 = [0.0; 7];
        x0[ZR] = 0.04;
        for method in [Method::Exact, Method::Rk4] {
            let mut kept = WkTrack::new(cfg.sim.dt, method, &wk, (Mode::Free, 0), &x0);
            let mut lean = kept.clone();
            lean.recurse = false;
            for (k, w) in inputs(700).into_iter().enumerate() {
                kept.enter(w);
                lean.enter(w);
                assert_eq!(kept.weighted(0.25).to_bits(), lean.weighted(0.25).to_bits());
                if k == 500 {
                    break;
                }
                kept.advance();
                lean.advance();
            }
            let g = kept.g;
            lean.unsuperpose();
            assert!(lean.recurse && lean.sup.is_none());
            let size = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..NF {
                assert!(
                    (lean.g[i] - g[i]).abs() <= 1e-12 * size,
                    "{method:?} g{i}: {} vs {}",
                    lean.g[i],
                    g[i]
                );
            }
            // From there on, the same filter as the kept track's.
            kept.unsuperpose();
            assert_eq!(kept.g, g, "a kept g is not rebuilt");
        }
    }

    #[test]
    fn the_rebased_filter_gives_the_direct_form_in_every_mode_and_method() {
        use hvrs_model::plant::Plant;
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let filter = WkFilter::new();
        let dt = cfg.sim.dt;
        for method in [Method::Exact, Method::Rk4] {
            let step = WkStep::new(&filter, dt, method);
            for mode in plant.modes() {
                let sys = plant.mode_system(mode, cfg.absorber.c_s());
                let full = match method {
                    Method::Exact => crate::propagator::expm1(&sys.abar, dt),
                    Method::Rk4 => crate::propagator::rk4_matrix(&sys.abar, dt),
                };
                let g_direct = coupling(&sys.abar, &sys.body_acc, &filter, dt, method);
                let wk = WkMode::new(&sys.abar, &sys.body_acc, &filter).expect("X");
                let (xw, r) = (wk.input_column(), wk.output_row(&filter));
                let mut x = [0.0; 7];
                let mut f = [0.0; NF];
                let mut g = at_rest(&wk, &x);
                let mut w_prev = 0.0;
                let (mut worst, mut size) = (0.0f64, 0.0f64);
                for w in inputs(400) {
                    enter(&mut g, &xw, w - w_prev);
                    w_prev = w;
                    let z = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w, 1.0];
                    let rz: f64 = (0..9).map(|j| r[j] * z[j]).sum();
                    let (a_rebased, a_direct) = (step.output(&g) + rz, step.output(&f));
                    worst = worst.max((a_rebased - a_direct).abs());
                    size = size.max(a_direct.abs());
                    step.direct(&g_direct, &mut f, &x, w);
                    step.advance(&mut g);
                    let zv = crate::propagator::augment(&hvrs_model::plant::State::from(x), w);
                    let dx = full * zv;
                    for i in 0..7 {
                        x[i] += dx[i];
                    }
                }
                assert!(
                    size > 1e-4,
                    "{mode:?}: the test must excite the filter: {size}"
                );
                assert!(
                    worst <= 1e-11 * size,
                    "{mode:?} {method:?}: {worst:e} of {size:e}"
                );
            }
        }
    }

    #[test]
    fn a_switch_inside_a_step_keeps_the_filter_continuous() {
        // Half a step in one mode, a switch with a velocity jump, half a step in another: the
        // rebased filter against the augmented system integrated piece by piece.
        use hvrs_model::plant::{Mode, Plant};
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let modes = plant.modes();
        assert!(modes.len() > 1, "the preset has stop modes");
        let filter = WkFilter::new();
        let dt = cfg.sim.dt;
        let (m1, m2) = (
            plant.mode_system(Mode::Free, cfg.absorber.c_s()),
            plant.mode_system(modes[1], cfg.absorber.c_s()),
        );
        let (x1, x2) = (
            WkMode::new(&m1.abar, &m1.body_acc, &filter).expect("X"),
            WkMode::new(&m2.abar, &m2.body_acc, &filter).expect("X"),
        );
        let z0 = [0.01, -0.004, 0.002, 0.3, -0.5, 0.8, 0.001, 0.2, 1.0];
        let f0 = [0.1, -0.2, 0.05, 0.3, -0.01, 0.02, 0.4, -0.3];
        let tau = 0.37 * dt;
        let dv = -0.05;
        // Direct: f over τ in mode 1, the jump, f over dt − τ in mode 2.
        let piece = |f: &[f64; NF], z: &[f64; 9], sys: &hvrs_model::plant::ModeSystem, h: f64| {
            let g = coupling(&sys.abar, &sys.body_acc, &filter, h, Method::Exact);
            let st = WkStep::new(&filter, h, Method::Exact);
            let mut f = *f;
            st.direct(
                &g,
                &mut f,
                &[z[0], z[1], z[2], z[3], z[4], z[5], z[6]],
                z[7],
            );
            let e = crate::propagator::expm1(&sys.abar, h);
            let zv = nalgebra::SVector::<f64, 9>::from_column_slice(z);
            let zn = zv + e * zv;
            let zn: [f64; 9] = std::array::from_fn(|i| zn[i]);
            (f, zn)
        };
        let (mut f, mut z) = piece(&f0, &z0, &m1, tau);
        let z_minus = z;
        z[3] += dv;
        for i in 0..NF {
            f[i] += filter.b[i] * dv;
        }
        let z_plus = z;
        let (f_end, z_end) = piece(&f, &z, &m2, dt - tau);
        // Rebased: g at the start in mode 1, the switch moved back to the start, a full step.
        let mut g: [f64; NF] = std::array::from_fn(|i| f0[i] - x1.apply(&z0)[i]);
        rebase(&mut g, &filter, &x1, &x2, &z_minus, &z_plus, dv, tau);
        WkStep::new(&filter, dt, Method::Exact).advance(&mut g);
        let f_rebased: [f64; NF] = std::array::from_fn(|i| g[i] + x2.apply(&z_end)[i]);
        for i in 0..NF {
            assert!(
                (f_rebased[i] - f_end[i]).abs()
                    <= 1e-12 * f_end.iter().fold(0.0f64, |a, v| a.max(v.abs())),
                "state {i}: {} vs {}",
                f_rebased[i],
                f_end[i]
            );
        }
    }

    #[test]
    fn x_over_the_damping_range_is_exact_from_two_dampings() {
        use hvrs_model::plant::{Mode, Plant};
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let filter = WkFilter::new();
        let (lo, hi) = (200.0, 4000.0);
        let (s0, s1) = (
            plant.mode_system(Mode::Free, lo),
            plant.mode_system(Mode::Free, hi),
        );
        let fam = WkDamping::new(
            (lo, &s0.abar, &s0.body_acc),
            (hi, &s1.abar, &s1.body_acc),
            &filter,
        )
        .expect("rank one");
        for c in [lo, 333.3, 1000.0, 2718.0, hi] {
            let sys = plant.mode_system(Mode::Free, c);
            let want = WkMode::new(&sys.abar, &sys.body_acc, &filter).expect("X");
            let got = fam.at(c);
            let size = want.x.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..NF {
                for j in 0..9 {
                    assert!(
                        (got.x[j][i] - want.x[j][i]).abs() <= 1e-12 * size,
                        "c = {c}: X[{i}][{j}] {} vs {}",
                        got.x[j][i],
                        want.x[j][i]
                    );
                }
            }
        }
        // Levels' output rows from the rank-one form, eight side by side, have the bits of
        // the full X's.
        let cs = [
            lo,
            333.3,
            1000.0,
            2718.0,
            hi,
            17.0,
            0.5 * (lo + hi),
            1e-3 * hi,
        ];
        let levels = cs.map(|c| fam.phi(c));
        let rows = fam.output_rows8(&levels, &filter);
        for ((level, row), c) in levels.iter().zip(&rows).zip(cs) {
            let want = fam.at_level(level).output_row(&filter);
            assert_eq!(row.map(f64::to_bits), want.map(f64::to_bits), "c = {c}");
        }
        // A level change moves g by (X_from − X_to) z: to rounding as the full X give it, and
        // to the bit as block by block complex sums give it.
        let z = [0.01, -0.004, 0.002, 0.3, -0.5, 0.8, 0.001, 0.2, 1.0];
        let (from, to) = (fam.phi(333.3), fam.phi(2718.0));
        let mut g = [0.0; NF];
        fam.shift(&from, &to, &z, &mut g);
        let (xf, xt) = (fam.at_level(&from).apply(&z), fam.at_level(&to).apply(&z));
        for k in 0..NF / 2 {
            let mut qz = Complex::new(0.0, 0.0);
            for j in 0..9 {
                qz += fam.q(k, j) * z[j];
            }
            let d = (from.phi[k] - to.phi[k]) * qz;
            assert_eq!(g[2 * k].to_bits(), (0.0 + d.re).to_bits(), "block {k}");
            assert_eq!(g[2 * k + 1].to_bits(), (0.0 + d.im).to_bits(), "block {k}");
        }
        let size = xf.iter().chain(&xt).fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..NF {
            assert!((g[i] - (xf[i] - xt[i])).abs() <= 1e-12 * size, "g[{i}]");
        }
    }
}
