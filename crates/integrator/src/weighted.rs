//! The exact stationary RMS of the W_k-weighted acceleration a_w (SPEC §8): the sampled
//! vehicle x and the filter f at step starts form the augmented discrete system
//! x' = Φ x + γ w, f' = Φ_f f + G_x x + g_w w (G from [`WkMode`]: G = X (I + E) − Φ_f X), whose
//! stationary covariance is solved block by block in the filter's complex modal coordinates
//! ζ_k = f_{2k} + i f_{2k+1} (Φ_f acts on each as a complex scalar μ_k): first U_k = E[ζ_k xᵀ]
//! (four 7×7 solves), then E[ζ_k ζ_l] and E[ζ_k ζ̄_l] in closed form. This is what a long
//! weighted run converges to, at the run's dt.

// Index loops mirror the block layout.
#![allow(clippy::needless_range_loop)]

use hvrs_model::comfort::{WkFilter, NF};
use hvrs_model::plant::{Mat9, NX, W};
use nalgebra::{Complex, SMatrix, SVector};

use crate::comfort::WkMode;
use crate::complex_lu::{CLanes, ComplexLu};
use crate::covariance::Cov;
use crate::error::SimError;

type C = Complex<f64>;
type CRow = SVector<C, NX>;

/// Largest estimated relative error of a reported stationary a_w (as for the other σ).
const SIGMA_ERROR: f64 = crate::covariance::SIGMA_ERROR;

/// σ of a_w, m/s², from the vehicle's stationary covariance `p` (7×7), its step `e` = Φ − I
/// over z (9×9), the noise variance var_w of the held input, the mode's X and dt.
pub fn stationary_weighted(
    p: &Cov,
    e: &Mat9,
    var_w: f64,
    wk: &WkMode,
    filter: &WkFilter,
    dt: f64,
) -> Result<f64, SimError> {
    let blocks = NF / 2;
    let phi: Cov = Cov::identity() + e.fixed_view::<NX, NX>(0, 0);
    let gamma: SVector<f64, NX> = e.fixed_view::<NX, 1>(0, W).into_owned();
    // Per block: μ_k, the complex coupling h_k = G_{2k} + i G_{2k+1} over z, the output ĉ_k.
    let mut mu = [C::new(0.0, 0.0); NF / 2];
    let mut hx = [CRow::zeros(); NF / 2];
    let mut hw = [C::new(0.0, 0.0); NF / 2];
    let mut out = [C::new(0.0, 0.0); NF / 2];
    let zstep = Mat9::identity() + e;
    for k in 0..blocks {
        let i = 2 * k;
        let pole = C::new(filter.a[i][i], filter.a[i + 1][i]);
        mu[k] = (pole * dt).exp();
        // ŷ_k = X_{2k} + i X_{2k+1}; h_k = ŷ_k (I + E) − μ_k ŷ_k.
        let y: SVector<C, 9> = SVector::from_fn(|j, _| C::new(wk.x[i][j], wk.x[i + 1][j]));
        let h: SVector<C, 9> = SVector::from_fn(|j, _| {
            let mut v = C::new(0.0, 0.0);
            for m in 0..9 {
                v += y[m] * zstep[(m, j)];
            }
            v - mu[k] * y[j]
        });
        hx[k] = CRow::from_fn(|j, _| h[j]);
        hw[k] = h[W];
        out[k] = C::new(filter.c[i], -filter.c[i + 1]);
    }
    // U_k = E[ζ_k xᵀ]: U_k = μ_k U_k Φᵀ + h_k P Φᵀ + h_w γᵀ var_w, i.e. (I − μ_k Φ) U_kᵀ = R_kᵀ.
    let phic: SMatrix<C, NX, NX> = phi.map(|v| C::new(v, 0.0));
    let pc: SMatrix<C, NX, NX> = p.map(|v| C::new(v, 0.0));
    let gc: CRow = gamma.map(|v| C::new(v, 0.0));
    // One block per lane.
    let mul = CLanes::<{ NF / 2 }>::from_fn(|k| mu[k]);
    let lu = ComplexLu::<NX, { NF / 2 }>::new(|i, j| {
        let one = CLanes::splat(C::new(if i == j { 1.0 } else { 0.0 }, 0.0));
        one.sub(CLanes::splat(phic[(i, j)]).mul(mul))
    });
    // P h_l once per block (P is real: P h̄ = conj(P h)).
    let ph: [CRow; NF / 2] = std::array::from_fn(|l| pc * hx[l]);
    let r: [CRow; NF / 2] = std::array::from_fn(|k| phic * ph[k] + gc * (hw[k] * var_w));
    let rhs: [CLanes<{ NF / 2 }>; NX] = std::array::from_fn(|j| CLanes::from_fn(|k| r[k][j]));
    let sol = lu.solve(&rhs);
    let mut u = [CRow::zeros(); NF / 2];
    for k in 0..blocks {
        u[k] = CRow::from(
            lu.lane_of(&sol, k)
                .ok_or_else(|| SimError::IllConditioned {
                    reason: "the weighted acceleration's stationary cross-covariance is singular"
                        .into(),
                })?,
        );
    }
    // E[ζ_k ζ_l] and E[ζ_k ζ̄_l]; a_w = Σ Re(ĉ_k ζ_k), so σ² = ½ Σ Re(ĉ_k ĉ_l S + ĉ_k ĉ̄_l T).
    let dot = |a: &CRow, b: &CRow| {
        a.iter()
            .zip(b.iter())
            .fold(C::new(0.0, 0.0), |s, (x, y)| s + x * y)
    };
    let (mut var, mut amp) = (0.0f64, 0.0f64);
    for k in 0..blocks {
        for l in 0..blocks {
            let s = (mu[k] * dot(&u[k], &hx[l])
                + mu[l] * dot(&hx[k], &u[l])
                + dot(&hx[k], &ph[l])
                + hw[k] * hw[l] * var_w)
                / (C::new(1.0, 0.0) - mu[k] * mu[l]);
            let (hlc, ulc) = (hx[l].map(|v| v.conj()), u[l].map(|v| v.conj()));
            let phc = ph[l].map(|v| v.conj());
            let t = (mu[k] * dot(&u[k], &hlc)
                + mu[l].conj() * dot(&hx[k], &ulc)
                + dot(&hx[k], &phc)
                + hw[k] * hw[l].conj() * var_w)
                / (C::new(1.0, 0.0) - mu[k] * mu[l].conj());
            let term = 0.5 * (out[k] * out[l] * s + out[k] * out[l].conj() * t).re;
            var += term;
            amp += term.abs();
        }
    }
    let sigma = var.max(0.0).sqrt();
    // Rounding of about 1e-15 of each term, amplified by the cancellation between them.
    let error = if var > 0.0 {
        1e-15 * amp / var
    } else {
        f64::INFINITY
    };
    if error.is_nan() || error > SIGMA_ERROR || !sigma.is_finite() {
        return Err(SimError::IllConditioned {
            reason: format!(
                "the stationary weighted acceleration a_w is known to {error:.1e} relative only (limit {SIGMA_ERROR:e})"
            ),
        });
    }
    Ok(sigma)
}
