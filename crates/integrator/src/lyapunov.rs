//! Exact stationary statistics of a linear configuration under the filtered white-noise road.
//!
//! With the noise held over each step (the simulation's convention, SPEC §4) the sampled state
//! obeys `x_{n+1} = Φ x_n + γ w_n`, `Var w_n = q/dt`, so its stationary covariance solves the
//! discrete Lyapunov equation `P = Φ P Φᵀ + γ γᵀ q/dt`; an output `y = c x + d w` then has
//! `σ² = cᵀ P c + d² q/dt`. This is what a long run converges to, feedthrough terms included.
//! The continuous equation `A P + P Aᵀ + B q Bᵀ = 0` is the dt → 0 limit for outputs
//! without feedthrough (deflections, velocities).

use hvrs_model::config::{Config, Kind, RoadSpec};
use hvrs_model::plant::{Mode, Plant, Row9, NX, VH, W, ZH, ZS, ZU};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::error::SimError;
use crate::lanes::Lanes;
use crate::metrics::Metrics;
use crate::propagator::expm1;

/// 7×7 covariance.
pub type Cov = SMatrix<f64, NX, NX>;

/// Discrete stationary covariance of `x+ = Φ x + γ w`, Var w = var_w, by the doubling
/// algorithm (P ← P + A P Aᵀ, A ← A²); None if it does not converge (unstable system).
pub fn discrete_covariance(phi: &Cov, gamma: &SVector<f64, NX>, var_w: f64) -> Option<Cov> {
    let mut p = gamma * gamma.transpose() * var_w;
    let mut a = *phi;
    for _ in 0..80 {
        let inc = a * p * a.transpose();
        p += inc;
        if inc.amax() <= 1e-17 * p.amax() {
            return p.iter().all(|v| v.is_finite()).then_some(p);
        }
        a *= a;
    }
    None
}

/// Number of symmetric unknowns of a 7×7 covariance.
const NSYM: usize = NX * (NX + 1) / 2;

/// Columns of the augmented system, padded from NSYM + 1 = 29 to whole SIMD registers.
const WIDTH: usize = 32;

/// One row of the augmented system as whole 8-wide registers.
type Row = [Lanes<8>; WIDTH / 8];

crate::simd_dispatch! {
    fn solve_dispatched(m: &mut [[f64; WIDTH]; NSYM]) -> Option<[f64; NSYM]> => solve_augmented
}

/// Gaussian elimination with partial pivoting of the augmented system (right-hand side in
/// column NSYM). Each row update runs over the whole padded width in 8-wide registers; entries
/// left of the pivot are never read again. Plain multiply and subtract (no FMA): the same bits
/// on every instruction set.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn solve_augmented(a: &mut [[f64; WIDTH]; NSYM]) -> Option<[f64; NSYM]> {
    let mut m = [[Lanes([0.0; 8]); WIDTH / 8]; NSYM];
    for (row, src) in m.iter_mut().zip(a.iter()) {
        for (q, lane) in row.iter_mut().enumerate() {
            lane.0.copy_from_slice(&src[q * 8..q * 8 + 8]);
        }
    }
    let at = |row: &Row, c: usize| row[c / 8].0[c % 8];
    for c in 0..NSYM {
        let mut piv = c;
        for r in c + 1..NSYM {
            if at(&m[r], c).abs() > at(&m[piv], c).abs() {
                piv = r;
            }
        }
        let p = at(&m[piv], c);
        if p == 0.0 || p.is_nan() {
            return None;
        }
        m.swap(c, piv);
        let (top, rest) = m.split_at_mut(c + 1);
        let pivot_row = &top[c];
        let inv = 1.0 / p;
        for row in rest.iter_mut() {
            let f = at(row, c) * inv;
            if f != 0.0 {
                let fl = Lanes([f; 8]);
                for q in 0..WIDTH / 8 {
                    row[q] = row[q] - fl * pivot_row[q];
                }
            }
        }
    }
    let mut x = [0.0f64; NSYM];
    for c in (0..NSYM).rev() {
        let mut v = at(&m[c], NSYM);
        for k in c + 1..NSYM {
            v -= at(&m[c], k) * x[k];
        }
        x[c] = v / at(&m[c], c);
    }
    Some(x)
}

/// Discrete stationary covariance by a direct solve of `P − Φ P Φᵀ = γ γᵀ var_w` for the 28
/// symmetric unknowns (fixed size, on the stack); states outside `active` are held at zero.
#[allow(clippy::needless_range_loop)]
pub fn discrete_covariance_direct(
    phi: &Cov,
    gamma: &SVector<f64, NX>,
    var_w: f64,
    active: &[usize],
) -> Option<Cov> {
    let mut pos = [[0usize; NX]; NX];
    let mut r = 0;
    for i in 0..NX {
        for j in i..NX {
            pos[i][j] = r;
            pos[j][i] = r;
            r += 1;
        }
    }
    let mut on = [false; NX];
    for &i in active {
        on[i] = true;
    }
    // Augmented system [A | b], one row per unknown P_ij (i ≤ j), padded to WIDTH columns.
    let mut m = [[0.0f64; WIDTH]; NSYM];
    for i in 0..NX {
        for j in i..NX {
            let row = &mut m[pos[i][j]];
            row[pos[i][j]] += 1.0;
            if !(on[i] && on[j]) {
                continue;
            }
            // (Φ P Φᵀ)_ij = Σ_kl Φ_ik Φ_jl P_kl over the active states.
            for &k in active {
                let fik = phi[(i, k)];
                if fik != 0.0 {
                    for &l in active {
                        row[pos[k][l]] -= fik * phi[(j, l)];
                    }
                }
            }
            row[NSYM] = gamma[i] * gamma[j] * var_w;
        }
    }
    let x = solve_dispatched(&mut m)?;
    let mut p = Cov::zeros();
    for i in 0..NX {
        for j in 0..NX {
            p[(i, j)] = x[pos[i][j]];
        }
    }
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// Continuous stationary covariance on the active states (Kronecker solve).
pub fn continuous_covariance(plant: &Plant, c_s: f64, q: f64) -> Option<Cov> {
    let sys = plant.mode_system(Mode::Free, c_s);
    let idx: Vec<usize> = (0..NX)
        .filter(|&i| plant.has_node() || (i != ZH && i != VH))
        .collect();
    let n = idx.len();
    let a = DMatrix::from_fn(n, n, |i, j| sys.abar[(idx[i], idx[j])]);
    let b = DVector::from_fn(n, |i, _| sys.abar[(idx[i], W)]);
    let eye = DMatrix::<f64>::identity(n, n);
    let kron = eye.kronecker(&a) + a.kronecker(&eye);
    let rhs = -(&b * b.transpose() * q);
    let sol = kron
        .lu()
        .solve(&DVector::from_column_slice(rhs.as_slice()))?;
    let mut p = Cov::zeros();
    for (j, &jj) in idx.iter().enumerate() {
        for (i, &ii) in idx.iter().enumerate() {
            p[(ii, jj)] = sol[j * n + i];
        }
    }
    Some(p)
}

/// σ of an output row c over z = (x, w, 1) given the state covariance and Var w.
pub fn output_rms(p: &Cov, row: &Row9, var_w: f64) -> f64 {
    let c: SVector<f64, NX> = row.fixed_rows::<NX>(0).into_owned();
    ((c.transpose() * p * c)[(0, 0)] + row[W] * row[W] * var_w)
        .max(0.0)
        .sqrt()
}

/// Exact stationary RMS of a configuration's free (unlimited, passive) linear system under its
/// filtered white-noise road, at the configuration's dt: the metrics flagged
/// [`crate::metrics::STAT`] (the others stay zero).
pub fn stationary_rms(cfg: &Config) -> Result<Metrics, SimError> {
    let q = match cfg.road {
        RoadSpec::IsoFiltered { .. } => cfg.road.intensity(),
        _ => {
            return Err(SimError::Model(hvrs_model::ModelError::Conflict {
                field: "road.kind".into(),
                message: "the exact stationary RMS needs the iso-filtered road".into(),
            }))
        }
    };
    let plant = Plant::new(cfg);
    let c_s = cfg.absorber.c_s();
    let sys = plant.mode_system(Mode::Free, c_s);
    let dt = cfg.sim.dt;
    let e0 = expm1(&sys.abar, dt);
    let phi = Cov::identity() + e0.fixed_view::<NX, NX>(0, 0);
    let gamma: SVector<f64, NX> = e0.fixed_view::<NX, 1>(0, W).into_owned();
    let var_w = q / dt;
    let active: Vec<usize> = (0..NX)
        .filter(|&i| plant.has_node() || (i != ZH && i != VH))
        .collect();
    let p = discrete_covariance_direct(&phi, &gamma, var_w, &active)
        .ok_or(SimError::Diverged { t: f64::INFINITY })?;
    let mut sd = Row9::zeros();
    sd[ZS] = 1.0;
    sd[ZU] = -1.0;
    let mut s = Row9::zeros();
    if cfg.kind == Kind::Hvrs {
        s[ZH] = 1.0;
        s[ZU] = -1.0;
    }
    let vd = output_rms(&p, &sys.damper_velocity, var_w);
    let power = c_s * vd * vd;
    let share =
        hvrs_model::config::Absorber::recoverable_share(cfg.absorber.r_d(), cfg.absorber.r_m);
    Ok(Metrics {
        rms_body_acc: output_rms(&p, &sys.body_acc, var_w),
        rms_rel_dynamic_load: output_rms(&p, &sys.tyre_load, var_w)
            / cfg.vehicle.static_wheel_load(),
        rms_suspension_deflection: output_rms(&p, &sd, var_w),
        rms_inertial_force: output_rms(&p, &sys.inertial_force, var_w),
        rms_damper_velocity: vd,
        rms_hvrs_deflection: output_rms(&p, &s, var_w),
        mean_power: power,
        mean_recoverable_power: power * share,
        ..Metrics::default()
    })
}
