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
use hvrs_model::plant::{Mat9, NX, W, ZR};
use nalgebra::{Complex, SVector};

use crate::comfort::WkMode;
use crate::complex_lu::{CLanes, ComplexLu};
use crate::covariance::Cov;
use crate::error::SimError;

type C = Complex<f64>;
type CRow = SVector<C, NX>;

/// The vehicle's states: all but the road state z_r, the last.
const V: usize = ZR;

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
        mu[k] = (filter.pole(k) * dt).exp();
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
    // One block per lane throughout; every product and dot product sums its terms in the
    // order nalgebra's complex ones do (the same bits, in registers).
    type B = CLanes<{ NF / 2 }>;
    let real = |v: f64| B::splat(C::new(v, 0.0));
    // A real matrix times the lanes' vectors, column by column as nalgebra sums it.
    let mat_vec = |m: &Cov, v: &[B; NX]| -> [B; NX] {
        std::array::from_fn(|i| {
            let mut acc = real(m[(i, 0)]).mul(v[0]);
            for j in 1..NX {
                acc = real(m[(i, j)]).mul(v[j]).add(acc);
            }
            acc
        })
    };
    let conj = |v: &[B; NX]| -> [B; NX] {
        std::array::from_fn(|j| B {
            re: v[j].re,
            im: v[j].im.map(|x| -x),
        })
    };
    let mul = B::from_fn(|k| mu[k]);
    // Φ's road row is zero off its diagonal (the road does not feel the vehicle), so the road
    // entry of U_kᵀ is R_r / (1 − μ_k ρ) and the vehicle's six follow from a 6×6 solve.
    if (0..V).any(|j| phi[(ZR, j)] != 0.0) {
        return Err(SimError::IllConditioned {
            reason: "the road state is driven by the vehicle: no stationary weighted acceleration"
                .into(),
        });
    }
    let lu = ComplexLu::<V, { NF / 2 }>::new(|i, j| {
        let one = real(if i == j { 1.0 } else { 0.0 });
        one.sub(real(phi[(i, j)]).mul(mul))
    });
    let h: [B; NX] = std::array::from_fn(|j| B::from_fn(|k| hx[k][j]));
    // P h_l (P is real: P h̄ = conj(P h)), and R_k = Φ P h_k + γ h_w var_w.
    let ph = mat_vec(p, &h);
    let drive = B::from_fn(|k| hw[k] * var_w);
    let phi_ph = mat_vec(&phi, &ph);
    let rhs: [B; NX] = std::array::from_fn(|i| phi_ph[i].add(real(gamma[i]).mul(drive)));
    let road = rhs[ZR].div(real(1.0).sub(real(phi[(ZR, ZR)]).mul(mul)));
    let vehicle = lu.solve(&std::array::from_fn(|i| {
        rhs[i].add(real(phi[(i, ZR)]).mul(mul).mul(road))
    }));
    let u: [B; NX] = std::array::from_fn(|i| if i < V { vehicle[i] } else { road });
    for k in 0..blocks {
        let finite = road.re[k].is_finite() && road.im[k].is_finite();
        if lu.lane_of(&vehicle, k).is_none() || !finite {
            return Err(SimError::IllConditioned {
                reason: "the weighted acceleration's stationary cross-covariance is singular"
                    .into(),
            });
        }
    }
    // E[ζ_k ζ_l] and E[ζ_k ζ̄_l]; a_w = Σ Re(ĉ_k ζ_k), so σ² = ½ Σ Re(ĉ_k ĉ_l S + ĉ_k ĉ̄_l T).
    // Dot products of block k's vector with every block l's at once (lanes over l).
    let dots = |a: &[C; NX], b: &[B; NX]| {
        let mut acc = B::splat(C::new(0.0, 0.0));
        for j in 0..NX {
            acc = acc.add(B::splat(a[j]).mul(b[j]));
        }
        acc
    };
    let (hc, uc, phc) = (conj(&h), conj(&u), conj(&ph));
    let (mut var, mut amp) = (0.0f64, 0.0f64);
    for k in 0..blocks {
        let uk: [C; NX] = std::array::from_fn(|j| u[j].lane(k));
        let hk: [C; NX] = std::array::from_fn(|j| hx[k][j]);
        let (d1, d2, d3) = (dots(&uk, &h), dots(&hk, &u), dots(&hk, &ph));
        let (d4, d5, d6) = (dots(&uk, &hc), dots(&hk, &uc), dots(&hk, &phc));
        for l in 0..blocks {
            let s = (mu[k] * d1.lane(l) + mu[l] * d2.lane(l) + d3.lane(l) + hw[k] * hw[l] * var_w)
                / (C::new(1.0, 0.0) - mu[k] * mu[l]);
            let t = (mu[k] * d4.lane(l)
                + mu[l].conj() * d5.lane(l)
                + d6.lane(l)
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
