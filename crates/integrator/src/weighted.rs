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

/// The vehicle's states: all but the road state z_r, the last.
const V: usize = ZR;

/// The W_k filter's second-order blocks.
const BLOCKS: usize = NF / 2;

/// Largest estimated relative error of a reported stationary a_w (as for the other σ).
const SIGMA_ERROR: f64 = crate::covariance::SIGMA_ERROR;

crate::simd_dispatch! {
    /// σ of a_w, m/s², from the vehicle's stationary covariance `p` (7×7), its step `e` = Φ − I
    /// over z (9×9), the noise variance var_w of the held input, the mode's X and dt. Compiled
    /// per instruction set (plain multiply and add, no FMA: the same bits on every one).
    pub fn stationary_weighted(p: &Cov, e: &Mat9, var_w: f64, wk: &WkMode, filter: &WkFilter, dt: f64) -> Result<f64, SimError> => weighted
}

/// The body of [`stationary_weighted`].
#[inline(always)]
fn weighted(
    p: &Cov,
    e: &Mat9,
    var_w: f64,
    wk: &WkMode,
    filter: &WkFilter,
    dt: f64,
) -> Result<f64, SimError> {
    // One filter block per lane throughout.
    type B = CLanes<BLOCKS>;
    let phi: Cov = Cov::identity() + e.fixed_view::<NX, NX>(0, 0);
    let gamma: SVector<f64, NX> = e.fixed_view::<NX, 1>(0, W).into_owned();
    // Φ's road row is zero off its diagonal (the road does not feel the vehicle), so the road
    // entry of U_kᵀ below is R_r / (1 − μ_k ρ) and the vehicle's six follow from a 6×6 solve.
    if crate::covariance::road_feels_vehicle(&phi) {
        return Err(SimError::IllConditioned {
            reason: "the road state is driven by the vehicle: no stationary weighted acceleration"
                .into(),
        });
    }
    let one = B::splat(C::new(1.0, 0.0));
    // Per block: μ_k, the output ĉ_k, and ŷ_k = X_{2k} + i X_{2k+1} over z.
    let mu = B::from_fn(|k| (filter.pole(k) * dt).exp());
    let out = B::from_fn(|k| C::new(filter.c[2 * k], -filter.c[2 * k + 1]));
    let y: [B; 9] =
        std::array::from_fn(|j| B::from_fn(|k| C::new(wk.x[j][2 * k], wk.x[j][2 * k + 1])));
    // The coupling h_k = ŷ_k (I + E) − μ_k ŷ_k over (x, w) (the constant's column is not
    // needed), summed over the rows of I + E in order.
    let zstep = |m: usize, j: usize| e[(m, j)] + if m == j { 1.0 } else { 0.0 };
    let coupling: [B; NX + 1] = std::array::from_fn(|j| {
        let mut v = y[0].scale(zstep(0, j));
        for (m, ym) in y.iter().enumerate().skip(1) {
            v = v.add(ym.scale(zstep(m, j)));
        }
        v.sub(mu.mul(y[j]))
    });
    let h: [B; NX] = std::array::from_fn(|j| coupling[j]);
    let hw = coupling[W];
    // A real matrix times the lanes' vectors, summed over the columns in order.
    let mat_vec = |m: &Cov, v: &[B; NX]| -> [B; NX] {
        std::array::from_fn(|i| {
            let mut acc = v[0].scale(m[(i, 0)]);
            for j in 1..NX {
                acc = v[j].scale(m[(i, j)]).add(acc);
            }
            acc
        })
    };
    // U_k = E[ζ_k xᵀ]: U_k = μ_k U_k Φᵀ + h_k P Φᵀ + h_w γᵀ var_w, i.e. (I − μ_k Φ) U_kᵀ = R_kᵀ
    // with R_k = Φ P h_k + γ h_w var_w (P is real: P h̄ = conj(P h)).
    let ph = mat_vec(p, &h);
    let phi_ph = mat_vec(&phi, &ph);
    let drive = hw.scale(var_w);
    let rhs: [B; NX] = std::array::from_fn(|i| phi_ph[i].add(drive.scale(gamma[i])));
    let road = rhs[ZR].div(one.sub(mu.scale(phi[(ZR, ZR)])));
    let lu = ComplexLu::<V, BLOCKS>::new(|i, j| {
        let diag = if i == j {
            one
        } else {
            B::splat(C::new(0.0, 0.0))
        };
        diag.sub(mu.scale(phi[(i, j)]))
    });
    let vehicle = lu.solve(&std::array::from_fn(|i| {
        rhs[i].add(mu.mul(road).scale(phi[(i, ZR)]))
    }));
    let u: [B; NX] = std::array::from_fn(|i| if i < V { vehicle[i] } else { road });
    for k in 0..BLOCKS {
        let finite = road.re[k].is_finite() && road.im[k].is_finite();
        if lu.lane_of(&vehicle, k).is_none() || !finite {
            return Err(SimError::IllConditioned {
                reason: "the weighted acceleration's stationary cross-covariance is singular"
                    .into(),
            });
        }
    }
    // E[ζ_k ζ_l] and E[ζ_k ζ̄_l]; a_w = Σ Re(ĉ_k ζ_k), so σ² = ½ Σ Re(ĉ_k ĉ_l S + ĉ_k ĉ̄_l T).
    // For each block k, all blocks l at once (lanes over l).
    let dots = |a: &[C; NX], b: &[B; NX], conj: bool| {
        let mut acc = B::splat(C::new(0.0, 0.0));
        for j in 0..NX {
            let bj = if conj { b[j].conj() } else { b[j] };
            acc = acc.add(B::splat(a[j]).mul(bj));
        }
        acc
    };
    let (mut var, mut amp) = (0.0f64, 0.0f64);
    for k in 0..BLOCKS {
        let uk: [C; NX] = std::array::from_fn(|j| u[j].lane(k));
        let hk: [C; NX] = std::array::from_fn(|j| h[j].lane(k));
        let (mu_k, hw_k, out_k) = (
            B::splat(mu.lane(k)),
            B::splat(hw.lane(k)),
            B::splat(out.lane(k)),
        );
        // E[ζ_k ζ_l] (S), and E[ζ_k ζ̄_l] (T): the same sum with block l conjugated.
        let moment = |conj: bool| {
            let l = |v: B| if conj { v.conj() } else { v };
            mu_k.mul(dots(&uk, &h, conj))
                .add(l(mu).mul(dots(&hk, &u, conj)))
                .add(dots(&hk, &ph, conj))
                .add(hw_k.mul(l(hw)).scale(var_w))
                .div(one.sub(mu_k.mul(l(mu))))
        };
        let (s, t) = (moment(false), moment(true));
        let terms = out_k.mul(out).mul(s).add(out_k.mul(out.conj()).mul(t));
        for l in 0..BLOCKS {
            let term = 0.5 * terms.re[l];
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
