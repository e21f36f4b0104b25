//! Step propagators. The exact one keeps `E_j = Φ(dt/2^j) − I` for j = 0..=LEVELS (Φ the
//! matrix exponential of the augmented mode matrix, input held), built by scaling and squaring
//! on E (E(2τ) = 2E + E², which keeps the digits that Φ = I + small would lose). The dyadic
//! levels let an event be bracketed to dt/2^LEVELS with one mat-vec per bisection level.

use hvrs_model::plant::{Mat9, State, NX};
use nalgebra::{SMatrix, SVector};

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

/// `Φ(dt) − I` alone, by scaling to ‖Ā τ‖ ≤ 1e−2, Taylor, and doubling on E (no tables kept):
/// what the stationary statistics need. The input rows of Ā are zero, so E = [[E_A, E_B], [0, 0]]
/// and every product is a 7×7 and a 7×2 block (E² = [[E_A², E_A E_B], [0, 0]]).
pub fn expm1(abar: &Mat9, dt: f64) -> Mat9 {
    let norm = abar.abs().row_sum().amax() * dt;
    let s = if norm > 1e-2 {
        (norm / 1e-2).log2().ceil() as i32
    } else {
        0
    };
    let tau = dt / 2f64.powi(s);
    let a: SMatrix<f64, NX, NX> = abar.fixed_view::<NX, NX>(0, 0) * tau;
    let b: SMatrix<f64, NX, 2> = abar.fixed_view::<NX, 2>(0, NX) * tau;
    // Taylor: E_A = Σ_{k≥1} A^k/k!, E_B = Σ_{k≥1} A^{k−1} B/k!.
    let (mut ta, mut tb) = (a, b);
    let (mut ea, mut eb) = (a, b);
    for k in 2..30 {
        tb = a * tb / k as f64;
        ta = ta * a / k as f64;
        ea += ta;
        eb += tb;
        if ta.amax() <= 1e-18 * ea.amax().max(1e-300) && tb.amax() <= 1e-18 * eb.amax().max(1e-300)
        {
            break;
        }
    }
    for _ in 0..s {
        eb = eb * 2.0 + ea * eb;
        ea = ea * 2.0 + ea * ea;
    }
    let mut e = Mat9::zeros();
    e.fixed_view_mut::<NX, NX>(0, 0).copy_from(&ea);
    e.fixed_view_mut::<NX, 2>(0, NX).copy_from(&eb);
    e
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
