//! Step propagators. The exact one keeps `E_j = Φ(dt/2^j) − I` for j = 0..=LEVELS (Φ the
//! matrix exponential of the augmented mode matrix, input held), built by scaling and squaring
//! on E (E(2τ) = 2E + E², which keeps the digits that Φ = I + small would lose). The dyadic
//! levels let an event be bracketed to dt/2^LEVELS with one mat-vec per bisection level.

use hvrs_model::plant::{Mat9, State, NX};
use nalgebra::{SMatrix, SVector};

use crate::kernel::PaddedStep;

const _: () = assert!(TERMS.is_multiple_of(3));

/// Bisection depth: events are located to dt / 2^LEVELS.
pub const LEVELS: u32 = 24;

/// Top 7 rows of an augmented 9×9 propagator.
pub type Top = SMatrix<f64, NX, 9>;
/// Augmented vector z = (x, w, 1).
pub type Z = SVector<f64, 9>;

/// `exp(X) − I` by Taylor series for a small X (‖X‖ ≤ 1e−2).
fn expm1_small(x: &Mat9) -> Mat9 {
    let mut term = *x;
    let mut sum = *x;
    for k in 2..30 {
        term = term * x / k as f64;
        sum += term;
        if term.amax() <= 1e-18 * sum.amax().max(1e-300) {
            break;
        }
    }
    sum
}

/// `E_j = Φ(dt/2^j) − I` for j = 0..=LEVELS of `ż = Ā z`.
pub fn dyadic_expm1(abar: &Mat9, dt: f64) -> Vec<Mat9> {
    let tau = dt / (1u64 << LEVELS) as f64;
    let norm = abar.abs().row_sum().amax() * tau;
    let extra = if norm > 1e-2 {
        (norm / 1e-2).log2().ceil() as u32
    } else {
        0
    };
    let mut e = expm1_small(&(abar * (tau / (1u64 << extra) as f64)));
    for _ in 0..extra {
        e = e * 2.0 + e * e;
    }
    let mut levels = vec![e];
    for _ in 0..LEVELS {
        let last = levels[levels.len() - 1];
        levels.push(last * 2.0 + last * last);
    }
    levels.reverse();
    levels
}

/// Scaling target of [`expm1`]: ‖Ā τ‖₁ ≤ THETA before the series.
const THETA: f64 = 0.25;

/// Taylor terms of [`expm1`]: at ‖X‖ ≤ 1/4 the first omitted term, ‖X‖¹³/13!, is 2e−18.
const TERMS: usize = 12;

/// `Φ(dt) − I` alone, by scaling to ‖Ā τ‖₁ ≤ 1/4, a 12-term Taylor series evaluated by
/// Paterson–Stockmeyer, and doubling on E (no tables kept): what kernels and stationary
/// statistics need. The input rows of Ā are zero, so with X = τĀ = [[A, B], [0, 0]] every power
/// is X^k = A^{k−1} [A, B]: E = P(A) [A, B] with P(A) = Σ_{k=1}^{12} A^{k−1}/k!, five 7×7
/// products in powers of A³, and each doubling E ← 2E + E_A E is one 7×7 by 7×9 product.
///
/// Compiled per instruction set: the 7-row products run a column at a time in 8-wide
/// registers, with nalgebra's order of terms, so the bits are nalgebra's.
pub fn expm1(abar: &Mat9, dt: f64) -> Mat9 {
    expm1_dispatched(abar, dt)
}

crate::simd_dispatch! {
    fn expm1_dispatched(abar: &Mat9, dt: f64) -> Mat9 => expm1_impl, with step
}

/// A 7-row product A B (A 7×7, given by its column-major entries: a 7×7 matrix's slice or the
/// first 49 of a 7×9 one's), a column of the result at a time over A's columns padded to
/// 8-wide registers, each entry summed over k in order from a plain product (no FMA), as
/// nalgebra's product sums it, each entry then passed through `finish(i, j, ·)`: with
/// `v + X_ij` the same bits as nalgebra's `X + A * B` (IEEE addition commutes).
#[inline(always)]
fn mul7_plus<K: PaddedStep, const C: usize>(
    a: &[f64],
    b: &SMatrix<f64, NX, C>,
    finish: impl Fn(usize, usize, f64) -> f64,
) -> SMatrix<f64, NX, C> {
    let cols: [[f64; 8]; NX] = std::array::from_fn(|k| {
        let mut c = [0.0; 8];
        c[..NX].copy_from_slice(&a[k * NX..(k + 1) * NX]);
        c
    });
    let mut out = SMatrix::<f64, NX, C>::zeros();
    for j in 0..C {
        // Opaque except on AVX2: on AVX-512 the compiler vectorised this loop across the
        // columns with gathers and scatters (slow on Zen 4: the stationary RMS 1.07x faster
        // without them); an opaque index keeps each column's loop down its rows.
        let j = if K::NARROW {
            j
        } else {
            std::hint::black_box(j)
        };
        let b0 = b[(0, j)];
        let mut acc = cols[0].map(|v| v * b0);
        for k in 1..NX {
            let bk = b[(k, j)];
            for (s, v) in acc.iter_mut().zip(cols[k].iter()) {
                *s += v * bk;
            }
        }
        for (i, v) in out.column_mut(j).iter_mut().enumerate() {
            *v = finish(i, j, acc[i]);
        }
    }
    out
}

/// A B for a 7×7 A, as [`mul7_plus`] computes it.
#[inline(always)]
fn mul7<K: PaddedStep, const C: usize>(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, C>,
) -> SMatrix<f64, NX, C> {
    mul7_plus::<K, C>(a.as_slice(), b, |_, _, v| v)
}

/// [`expm1`] on the instruction set `K` stands for.
#[inline(always)]
fn expm1_impl<K: PaddedStep>(abar: &Mat9, dt: f64, _variant: K) -> Mat9 {
    type M7 = SMatrix<f64, NX, NX>;
    type T = SMatrix<f64, NX, 9>;
    // ‖Ā‖₁, the largest column sum of |Ā|, each summed down the column in order.
    let norm = (0..9)
        .map(|j| (0..9).fold(0.0, |sum: f64, i| sum + abar[(i, j)].abs()))
        .fold(0.0, f64::max)
        * dt;
    let s = if norm > THETA {
        (norm / THETA).log2().ceil() as i32
    } else {
        0
    };
    let tau = dt / 2f64.powi(s);
    let top = T::from_fn(|i, j| abar[(i, j)] * tau);
    let a = M7::from_column_slice(&top.as_slice()[..NX * NX]);
    let a2 = mul7::<K, NX>(&a, &a);
    let a3 = mul7::<K, NX>(&a2, &a);
    let id = M7::identity();
    // c_i = 1/(i+1)!, i = 0..TERMS−1, in blocks of three: P = Σ_q (A³)^q (c_3q + c_3q+1 A + c_3q+2 A²).
    let mut c = [0.0; TERMS];
    let mut f = 1.0;
    for (i, ci) in c.iter_mut().enumerate() {
        f *= (i + 1) as f64;
        *ci = 1.0 / f;
    }
    let block = |q: usize| id * c[3 * q] + a * c[3 * q + 1] + a2 * c[3 * q + 2];
    let mut p = block(TERMS / 3 - 1);
    for q in (0..TERMS / 3 - 1).rev() {
        let b = block(q);
        p = mul7_plus::<K, NX>(p.as_slice(), &a3, |i, j, v| v + b[(i, j)]);
    }
    let mut e: T = mul7::<K, 9>(&p, &top);
    for _ in 0..s {
        // E ← 2E + E_A E (E_A: E's first seven columns, contiguous in its column-major data).
        e = mul7_plus::<K, 9>(&e.as_slice()[..NX * NX], &e, |i, j, v| v + e[(i, j)] * 2.0);
    }
    Mat9::from_fn(|i, j| if i < NX { e[(i, j)] } else { 0.0 })
}

/// Van Loan integrals `W_j = ∫₀^{dt/2^j} Φ(s)ᵀ Q Φ(s) ds` of a quadratic form Q, for all levels,
/// by doubling `W(2τ) = W(τ) + Φ(τ)ᵀ W(τ) Φ(τ)`.
pub fn dyadic_quadrature(abar: &Mat9, q: &Mat9, e: &[Mat9], dt: f64) -> Vec<Mat9> {
    let tau = dt / (1u64 << LEVELS) as f64;
    let a = abar;
    let at = a.transpose();
    let mut w = q * tau
        + (at * q + q * a) * (tau * tau / 2.0)
        + (at * at * q + at * q * a * 2.0 + q * a * a) * (tau * tau * tau / 6.0);
    let mut out = vec![w];
    for j in (1..=LEVELS as usize).rev() {
        let phi = e[j] + Mat9::identity();
        w = w + phi.transpose() * w * phi;
        out.push(w);
    }
    out.reverse();
    out
}

/// The top rows of each level, what a step needs.
pub fn tops(e: &[Mat9]) -> Vec<Top> {
    e.iter()
        .map(|m| m.fixed_view::<NX, 9>(0, 0).into_owned())
        .collect()
}

/// RK4 as a matrix: for the linear mode `ż = Ā z` with the input held, one classic RK4 step of
/// size τ maps z to `T₄(τĀ) z`, `T₄(X) = I + X + X²/2 + X³/6 + X⁴/24` exactly (the four stages
/// expand to this polynomial). Returns `T₄(Ā dt/2^j) − I` for j = 0..=LEVELS, so RK4 shares the
/// step kernel, the event bisection and the SIMD lanes with the exact method.
pub fn dyadic_rk4(abar: &Mat9, dt: f64) -> Vec<Mat9> {
    (0..=LEVELS)
        .map(|j| rk4_matrix(abar, dt / (1u64 << j) as f64))
        .collect()
}

/// `T₄(τĀ) − I`, one RK4 step of size τ as a matrix.
pub fn rk4_matrix(abar: &Mat9, tau: f64) -> Mat9 {
    let id = Mat9::identity();
    let x = abar * tau;
    // Horner: X (I + X/2 (I + X/3 (I + X/4))).
    x * (id + x * (id + x * (id + x / 4.0) / 3.0) / 2.0)
}

/// Builds z = (x, w, 1).
#[inline]
pub fn augment(x: &State, w: f64) -> Z {
    let mut z = Z::zeros();
    z.fixed_rows_mut::<NX>(0).copy_from(x);
    z[7] = w;
    z[8] = 1.0;
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm1_of_an_undamped_oscillator_with_a_held_force_is_analytic() {
        // ẍ = −ω² x + u with u held: Φ(t) − I and the input column are known in closed form.
        for (omega, dt) in [(3.0f64, 1e-3), (40.0, 1e-3), (400.0, 2e-2), (2.0, 0.0)] {
            let mut abar = Mat9::zeros();
            abar[(0, 3)] = 1.0;
            abar[(3, 0)] = -omega * omega;
            abar[(3, 7)] = 1.0;
            let e = expm1(&abar, dt);
            // cos θ − 1 = −2 sin²(θ/2), without the cancellation.
            let (cm1, sn) = (-2.0 * (0.5 * omega * dt).sin().powi(2), (omega * dt).sin());
            let want = [
                ((0, 0), cm1),
                ((0, 3), sn / omega),
                ((3, 0), -omega * sn),
                ((3, 3), cm1),
                ((0, 7), -cm1 / (omega * omega)),
                ((3, 7), sn / omega),
            ];
            for ((r, k), v) in want {
                assert!(
                    (e[(r, k)] - v).abs() <= 1e-14 * v.abs(),
                    "ω = {omega}, dt = {dt}, ({r},{k}): {} vs {v}",
                    e[(r, k)]
                );
            }
            assert!(
                e.fixed_view::<2, 9>(7, 0).amax() == 0.0,
                "input rows stay zero"
            );
        }
    }

    #[test]
    fn expm1_agrees_with_the_dyadic_table_on_a_stiff_coupled_system() {
        // A dense, stiff, damped 7-state matrix with both inputs: the series-and-doubling
        // routes (12 terms at 1/4, and many at 1e−2 from dt/2^24) agree to rounding.
        let mut abar = Mat9::zeros();
        let mut rng = crate::xorshift::Xorshift(0x1234_5678_9abc_def1);
        for r in 0..NX {
            for k in 0..9 {
                abar[(r, k)] = rng.uniform() * 200.0;
            }
            abar[(r, r)] -= 900.0;
        }
        for dt in [1e-4, 1e-3, 1e-2] {
            let (a, b) = (expm1(&abar, dt), dyadic_expm1(&abar, dt)[0]);
            let scale = b.amax();
            assert!(
                (a - b).amax() <= 1e-12 * scale,
                "dt = {dt}: {}",
                (a - b).amax() / scale
            );
        }
    }
}
