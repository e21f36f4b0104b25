//! Exact stationary statistics of a linear configuration under the filtered white-noise road.
//!
//! With the noise held over each step (the simulation's convention, SPEC §4) the sampled state
//! obeys `x_{n+1} = Φ x_n + γ w_n`, `Var w_n = q/dt`, so its stationary covariance solves the
//! discrete Lyapunov equation `P = Φ P Φᵀ + γ γᵀ q/dt`; an output `y = c x + d w` then has
//! `σ² = cᵀ P c + d² q/dt`. This is what a long run converges to, feedthrough terms included.
//! The continuous equation `A P + P Aᵀ + B q Bᵀ = 0` is the dt → 0 limit for outputs
//! without feedthrough (deflections, velocities).

use hvrs_model::config::{Config, Kind, RoadSpec};
use hvrs_model::plant::{Mode, Plant, Row9, NX, VH, W, ZH, ZR, ZS, ZU};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::error::SimError;
use crate::lanes::Lanes;
use crate::metrics::Metrics;
use crate::propagator::expm1;

pub use crate::covariance::Cov;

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

/// The vehicle's states: all but the road state z_r, the last, which nothing of the vehicle
/// drives (the road row of Φ is zero off its diagonal).
const NV: usize = ZR;

/// Number of symmetric unknowns of the vehicle block P_vv (6×6).
const NSYM: usize = NV * (NV + 1) / 2;

/// Columns of the vehicle block's augmented system, padded from NSYM + 1 = 22 to whole SIMD
/// registers.
const WIDTH: usize = 24;

/// One row of the augmented system as whole 8-wide registers.
type Row = [Lanes<8>; WIDTH / 8];

/// The packed symmetric unknowns of P_vv: column c is P_{k l} with (k, l) = (K[c], L[c]),
/// k ≤ l, in the order of the rows (i, j ≥ i).
const PACKED: ([usize; NSYM], [usize; NSYM]) = {
    let (mut k, mut l) = ([0; NSYM], [0; NSYM]);
    let (mut i, mut c) = (0, 0);
    while i < NV {
        let mut j = i;
        while j < NV {
            (k[c], l[c]) = (i, j);
            c += 1;
            j += 1;
        }
        i += 1;
    }
    (k, l)
};

/// Column of the packed unknown P_ij of the vehicle block (either order).
const PACKED_ROW: [[usize; NV]; NV] = {
    let mut pos = [[0; NV]; NV];
    let mut c = 0;
    while c < NSYM {
        let (k, l) = (PACKED.0[c], PACKED.1[c]);
        pos[k][l] = c;
        pos[l][k] = c;
        c += 1;
    }
    pos
};

/// The identity's rows over the packed columns (row (i, j) has its 1 in its own column),
/// the right-hand side's column zero.
const IDENTITY: [Row; NSYM] = {
    let mut m = [[Lanes([0.0; 8]); WIDTH / 8]; NSYM];
    let mut c = 0;
    while c < NSYM {
        m[c][c / 8].0[c % 8] = 1.0;
        c += 1;
    }
    m
};

/// The vehicle block of Φ, zero in the rows and columns of inactive states.
type Block = [[f64; NV]; NV];

crate::simd_dispatch! {
    fn solve_vehicle_dispatched(a: &Block, q: &Block, on: &[bool; NX]) -> Option<([f64; NSYM], Pivots)> => solve_vehicle
}

/// The smallest and largest pivot magnitudes of an elimination.
#[derive(Debug, Clone, Copy)]
struct Pivots {
    small: f64,
    large: f64,
}

impl Pivots {
    const NONE: Pivots = Pivots {
        small: f64::INFINITY,
        large: 0.0,
    };

    /// Records one pivot; false when it is zero or NaN (the system is singular).
    fn take(&mut self, p: f64) -> bool {
        if p == 0.0 || p.is_nan() {
            return false;
        }
        self.small = self.small.min(p.abs());
        self.large = self.large.max(p.abs());
        true
    }

    /// Takes in another elimination's pivots.
    fn merge(&mut self, other: Pivots) {
        self.small = self.small.min(other.small);
        self.large = self.large.max(other.large);
    }
}

/// Solves `P − A P Aᵀ = Q` for the 21 symmetric unknowns of the vehicle block by Gaussian
/// elimination with partial pivoting on the augmented system [I − (A ⊗ A) | Q].
///
/// Row (i, j) has, in column (k, l), δ − A_ik A_jl − A_il A_jk (k < l) or δ − A_ik A_jk
/// (k = l): each of the 21 rows is three register-wide multiply-subtracts of A's rows laid out
/// over the packed columns. Each row update of the elimination runs over the padded width from
/// the pivot's register on, in 8-wide registers. Plain multiply and subtract (no FMA): the
/// same bits on every instruction set.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn solve_vehicle(a: &Block, q: &Block, on: &[bool; NX]) -> Option<([f64; NSYM], Pivots)> {
    const R: usize = WIDTH / 8;
    let (kk, ll) = PACKED;
    // A's rows over the packed columns: first[r][c] = A_{r,K[c]}, second[r][c] = A_{r,L[c]},
    // and `off` the same with the diagonal columns zero (their second term is absent). Each
    // register is put together whole and then stored: entries stored one by one into a
    // register's memory and read back whole cannot be forwarded (the load waits for the
    // stores to reach the cache). Plain loops: closures handed to std may be compiled
    // outside this function's instruction set.
    let zero = Lanes([0.0; 8]);
    let (mut first, mut second, mut off) = ([[zero; R]; NV], [[zero; R]; NV], [[zero; R]; NV]);
    for r in 0..NV {
        for s in 0..R {
            let (mut by_k, mut by_l, mut by_l_off) = ([0.0; 8], [0.0; 8], [0.0; 8]);
            for i in 0..8 {
                let c = 8 * s + i;
                if c < NSYM {
                    let (k, l) = (kk[c], ll[c]);
                    by_k[i] = a[r][k];
                    by_l[i] = a[r][l];
                    if k != l {
                        by_l_off[i] = a[r][l];
                    }
                }
            }
            first[r][s] = Lanes(by_k);
            second[r][s] = Lanes(by_l);
            off[r][s] = Lanes(by_l_off);
        }
    }
    let mut m = [[zero; R]; NSYM];
    for (c, row) in m.iter_mut().enumerate() {
        let (i, j) = (kk[c], ll[c]);
        let mut v = IDENTITY[c];
        if on[i] && on[j] {
            for s in 0..R {
                v[s] = v[s] - first[i][s] * second[j][s] - off[i][s] * first[j][s];
            }
            // The right-hand side's column, put into its register whole.
            let (s, lane) = (NSYM / 8, NSYM % 8);
            let mut rhs = v[s].0;
            rhs[lane] = q[i][j];
            v[s] = Lanes(rhs);
        }
        *row = v;
    }
    let at = |row: &Row, c: usize| row[c / 8].0[c % 8];
    let mut pivots = Pivots::NONE;
    for c in 0..NSYM {
        let mut piv = c;
        for r in c + 1..NSYM {
            if at(&m[r], c).abs() > at(&m[piv], c).abs() {
                piv = r;
            }
        }
        let p = at(&m[piv], c);
        if !pivots.take(p) {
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
                for s in c / 8..R {
                    row[s] = row[s] - fl * pivot_row[s];
                }
            }
        }
    }
    // Back substitution by columns: each unknown, once known, is taken out of the rows above
    // (independent updates; the dependent chain is one division and one update per unknown).
    let mut x: [f64; NSYM] = std::array::from_fn(|r| at(&m[r], NSYM));
    for c in (0..NSYM).rev() {
        let xc = x[c] / at(&m[c], c);
        x[c] = xc;
        for r in 0..c {
            x[r] -= at(&m[r], c) * xc;
        }
    }
    Some((x, pivots))
}

/// Discrete stationary covariance by a direct solve of `P − Φ P Φᵀ = γ γᵀ var_w` (fixed
/// size, on the stack); states outside `active` are held at zero. None when the system is
/// singular or Φ's road row is not the road's own (the road must not feel the vehicle).
pub fn discrete_covariance_direct(
    phi: &Cov,
    gamma: &SVector<f64, NX>,
    var_w: f64,
    active: &[usize],
) -> Option<Cov> {
    solve_covariance(phi, gamma, var_w, active).map(|(p, _)| p)
}

/// [`discrete_covariance_direct`] with the ratio of the smallest to the largest pivot of the
/// eliminations (a measure of how well the solution is determined).
///
/// The road state z_r is driven by w alone, so Φ is block-triangular, Φ = [[A, b], [0, ρ]]
/// with A the vehicle block, and the equation splits into three solved in turn:
/// p_rr (1 − ρ²) = γ_r² var_w; (I − ρ A) p_vr = ρ b p_rr + γ_v γ_r var_w; and
/// P_vv − A P_vv Aᵀ = γ_v γ_vᵀ var_w + m bᵀ + b mᵀ + p_rr b bᵀ with m = A p_vr
/// (21 unknowns instead of the full equation's 28, about 0.4 of its elimination).
fn solve_covariance(
    phi: &Cov,
    gamma: &SVector<f64, NX>,
    var_w: f64,
    active: &[usize],
) -> Option<(Cov, f64)> {
    let mut on = [false; NX];
    for &i in active {
        on[i] = true;
    }
    if !on[ZR] || crate::covariance::road_feels_vehicle(phi) {
        return None;
    }
    let live = |i: usize| if on[i] { 1.0 } else { 0.0 };
    let a: Block =
        std::array::from_fn(|i| std::array::from_fn(|j| phi[(i, j)] * live(i) * live(j)));
    let b: [f64; NV] = std::array::from_fn(|i| phi[(i, ZR)] * live(i));
    let g: [f64; NV] = std::array::from_fn(|i| gamma[i] * live(i));
    let rho = phi[(ZR, ZR)];
    let mut pivots = Pivots::NONE;
    let d_rr = 1.0 - rho * rho;
    if !pivots.take(d_rr) {
        return None;
    }
    let p_rr = gamma[ZR] * gamma[ZR] * var_w / d_rr;
    // (I − ρ A) p_vr = ρ b p_rr + γ_v γ_r var_w, by nalgebra's LU (its pivots are U's diagonal).
    let m_vr = (SMatrix::<f64, NV, NV>::identity()
        - SMatrix::<f64, NV, NV>::from_fn(|i, j| rho * a[i][j]))
    .lu();
    let r_vr = SVector::<f64, NV>::from_fn(|i, _| rho * b[i] * p_rr + g[i] * gamma[ZR] * var_w);
    let p_vr = m_vr.solve(&r_vr)?;
    let u = m_vr.u();
    for i in 0..NV {
        if !pivots.take(u[(i, i)]) {
            return None;
        }
    }
    let m: [f64; NV] = std::array::from_fn(|i| (0..NV).map(|j| a[i][j] * p_vr[j]).sum());
    let q: Block = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            g[i] * g[j] * var_w + (m[i] * b[j] + b[i] * m[j]) + p_rr * b[i] * b[j]
        })
    });
    let (x, vehicle) = solve_vehicle_dispatched(&a, &q, &on)?;
    pivots.merge(vehicle);
    let p = Cov::from_fn(|i, j| match (i == ZR, j == ZR) {
        (true, true) => p_rr,
        (true, false) => p_vr[j],
        (false, true) => p_vr[i],
        (false, false) => x[PACKED_ROW[i][j]],
    });
    p.iter()
        .all(|v| v.is_finite())
        .then_some((p, pivots.small / pivots.large))
}

/// Pivot ratio of the elimination below which the system's modes are examined: a nearly
/// singular equation means a mode that is undamped or growing, or states of very different
/// scales (a stiff k_h), which the error estimate then judges.
pub const PIVOT_RATIO: f64 = 1e-12;

pub use crate::covariance::SIGMA_ERROR;

/// The residual of a Lyapunov solution, entry by entry relative to the scale of the states it
/// couples: max |R_ij| / (σ_i σ_j) with R = P − Φ P Φᵀ − Q (what the solve's rounding left).
fn scaled_residual(phi: &Cov, q: &Cov, p: &Cov, active: &[usize]) -> f64 {
    let r = p - phi * p * phi.transpose() - q;
    let sigma: [f64; NX] = std::array::from_fn(|i| p[(i, i)].max(0.0).sqrt());
    let mut worst: f64 = 0.0;
    for &i in active {
        for &j in active {
            let d = sigma[i] * sigma[j];
            let e = if d > 0.0 {
                r[(i, j)].abs() / d
            } else {
                r[(i, j)].abs()
            };
            worst = worst.max(e);
        }
    }
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst
    }
}

/// The estimated relative error of an output's σ: the residual times the cancellation in
/// cᵀ P c + d² var_w (how much larger the sum of its terms' sizes is than the sum).
fn sigma_error(
    p: &Cov,
    row: &Row9,
    sigma: f64,
    var_w: f64,
    active: &[usize],
    residual: f64,
) -> f64 {
    let mut amp = row[W].abs() * var_w.sqrt();
    for &i in active {
        amp += row[i].abs() * p[(i, i)].max(0.0).sqrt();
    }
    if amp == 0.0 {
        return 0.0;
    }
    if sigma.is_nan() || sigma <= 0.0 {
        return f64::INFINITY;
    }
    0.5 * residual * (amp / sigma).powi(2)
}

/// Checks a stationary solution before it is reported: a nearly singular solve sends the
/// system's modes to be examined (an undamped or growing mode: no stationary statistics
/// exist); the covariance must be positive semi-definite; and every reported σ must be known
/// to [`SIGMA_ERROR`] (the solve's residual times the cancellation in the output). Returns
/// the covariance and the outputs' σ.
#[allow(clippy::too_many_arguments)]
fn validate<const N: usize>(
    phi: &Cov,
    q: &Cov,
    solved: Option<(Cov, f64)>,
    active: &[usize],
    abar: &hvrs_model::plant::Mat9,
    outputs: &[(&str, &Row9); N],
    var_w: f64,
) -> Result<(Cov, [f64; N]), SimError> {
    let singular = solved
        .as_ref()
        .is_none_or(|(_, ratio)| *ratio < PIVOT_RATIO);
    if singular {
        if let Some(reason) = undamped_mode(abar) {
            return Err(SimError::Unstable { reason });
        }
    }
    let Some((p, _)) = solved else {
        return Err(SimError::IllConditioned {
            reason: "the Lyapunov equation is singular at this step".into(),
        });
    };
    if !positive_semidefinite(&p, active) {
        return Err(SimError::IllConditioned {
            reason: "the stationary covariance came out indefinite (rounding swamped it)".into(),
        });
    }
    let residual = scaled_residual(phi, q, &p, active);
    let sigmas = outputs.map(|(_, row)| output_rms(&p, row, var_w));
    for ((name, row), &sigma) in outputs.iter().zip(&sigmas) {
        let e = sigma_error(&p, row, sigma, var_w, active, residual);
        if e.is_nan() || e > SIGMA_ERROR {
            return Err(SimError::IllConditioned {
                reason: format!(
                    "σ of {name} is known to {} only (limit {SIGMA_ERROR:e}): its terms cancel, as when one stiffness is far beyond the others",
                    if e.is_finite() { format!("{e:.1e} relative") } else { "no digit".into() }
                ),
            });
        }
    }
    Ok((p, sigmas))
}

/// True when the active block of P is positive semi-definite (Cholesky with a tolerance for
/// rounding).
fn positive_semidefinite(p: &Cov, active: &[usize]) -> bool {
    let n = active.len();
    let tol = 1e-10 * p.amax();
    let mut l = [[0.0f64; NX]; NX];
    for i in 0..n {
        for j in 0..=i {
            let mut v = p[(active[i], active[j])];
            for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                v -= a * b;
            }
            if i == j {
                if v.is_nan() || v < -tol {
                    return false;
                }
                l[i][i] = v.max(0.0).sqrt();
            } else {
                l[i][j] = if l[j][j] > 0.0 { v / l[j][j] } else { 0.0 };
            }
        }
    }
    true
}

/// A mode of the free system that does not decay (Re λ ≥ −1e-9 |λ|), in words, if any.
fn undamped_mode(abar: &hvrs_model::plant::Mat9) -> Option<String> {
    let eigs = crate::stability::eigenvalues(abar);
    let fastest = eigs.iter().map(|l| l.norm()).fold(0.0, f64::max);
    // Eigenvalues are known to about ε‖A‖: below that a real part is zero.
    let noise = |l: &nalgebra::Complex<f64>| 1e-9 * l.norm() + 1e-13 * abar.amax();
    let worst = eigs
        .iter()
        .filter(|l| l.norm() > 1e-9 * fastest)
        .max_by(|a, b| (a.re / a.norm()).total_cmp(&(b.re / b.norm())))?;
    if worst.re < -noise(worst) {
        return None;
    }
    let f = worst.im.abs() / (2.0 * std::f64::consts::PI);
    Some(if worst.re > noise(worst) {
        format!(
            "the free linear system has a mode at {f:.4} Hz that grows at {:.3e} 1/s: no stationary RMS exists",
            worst.re
        )
    } else {
        format!(
            "the free linear system has an undamped mode at {f:.4} Hz: no stationary RMS exists (give it some damping)"
        )
    })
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

/// Why [`stationary_rms`] takes no run length, warm-up, method, audit or road seed: said when
/// one is given for it.
pub const STATIONARY_IGNORES: &str = "the exact stationary RMS is that of an infinitely long run of the exact step: no duration, warm-up, method, energy audit or road realisation";

/// True for the parameters [`stationary_rms`] does not depend on ([`STATIONARY_IGNORES`]).
pub fn stationary_ignores(p: hvrs_model::params::Param) -> bool {
    use hvrs_model::params::Param;
    matches!(
        p,
        Param::TEnd | Param::TWarmup | Param::Method | Param::EnergyAudit | Param::Seed
    )
}

/// Why the exact stationary RMS leaves out what [`beyond_free_linear`] flags.
pub const FREE_LINEAR_ONLY: &str = "the exact stationary RMS is the free linear system's: no HVRS stroke limit or end stops, no bump stops, no tyre lift-off";

/// True when value `v` of parameter `p` asks for a part the free linear system leaves out: a
/// finite stroke limit or an end-stop setting, bump stops or their settings, the unilateral
/// tyre. The free values (`l_h = inf`, `bump_stops = false`, `tyre = "linear"`) are what the
/// stationary RMS computes, and pass. `None` (a sweep axis over `p`): true for any of them, as
/// an axis over one takes at least one value the stationary RMS does not honour.
pub fn beyond_free_linear(
    p: hvrs_model::params::Param,
    v: Option<&hvrs_model::raw::Value>,
) -> bool {
    use hvrs_model::params::Param as P;
    use hvrs_model::raw::Value;
    match (p, v) {
        (P::LH | P::BumpStops | P::Tyre, None) => true,
        (P::LH, Some(v)) => !matches!(v, Value::Real(x) if x.is_infinite()),
        (P::BumpStops, Some(v)) => !matches!(v, Value::Flag(false)),
        (P::Tyre, Some(v)) => !matches!(v, Value::Text(t) if t.eq_ignore_ascii_case("linear")),
        (P::EndStop | P::KStop | P::CStop | P::LS | P::KBump | P::CBump, _) => true,
        _ => false,
    }
}

/// Exact stationary RMS of a configuration's free (unlimited, passive) linear system under its
/// filtered white-noise road, at the configuration's dt: the metrics flagged
/// [`crate::metrics::STAT`] (the others stay zero). A semi-active law is refused: it switches
/// the damping, so there is no such linear system.
pub fn stationary_rms(cfg: &Config) -> Result<Metrics, SimError> {
    // A semi-active law switches the damping with the state: the system is not linear, and
    // the passive setting's RMS would be reported for every c_sky alike.
    cfg.check_linear("the exact stationary RMS")?;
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
    let (mut states, mut count) = ([0; NX], 0);
    for i in (0..NX).filter(|&i| plant.has_node() || (i != ZH && i != VH)) {
        states[count] = i;
        count += 1;
    }
    let active = &states[..count];
    let mut sd = Row9::zeros();
    sd[ZS] = 1.0;
    sd[ZU] = -1.0;
    let mut s = Row9::zeros();
    if cfg.kind == Kind::Hvrs {
        s[ZH] = 1.0;
        s[ZU] = -1.0;
    }
    let q = gamma * gamma.transpose() * var_w;
    let outputs = [
        ("z̈_s", &sys.body_acc),
        ("F_d", &sys.tyre_load),
        ("s_d", &sd),
        ("F_r", &sys.inertial_force),
        ("the damper velocity", &sys.damper_velocity),
        ("s_h", &s),
    ];
    let solved = solve_covariance(&phi, &gamma, var_w, active);
    let (p, sigma) = validate(&phi, &q, solved, active, &sys.abar, &outputs, var_w)?;
    let [body_acc, tyre_load, deflection, inertial_force, vd, hvrs_deflection] = sigma;
    let power = c_s * vd * vd;
    let share =
        hvrs_model::config::Absorber::recoverable_share(cfg.absorber.r_d(), cfg.absorber.r_m);
    let a_w = if cfg.sim.comfort {
        let filter = crate::comfort::filter();
        let wk = crate::comfort::WkMode::new(&sys.abar, &sys.body_acc, &filter).ok_or_else(|| {
            SimError::IllConditioned {
                reason: "a pole of the W_k filter is an eigenvalue of the vehicle: the weighted acceleration is not determined".into(),
            }
        })?;
        crate::weighted::stationary_weighted(&p, &e0, var_w, &wk, &filter, dt)?
    } else {
        f64::NAN
    };
    Ok(Metrics {
        rms_body_acc_wk: a_w,
        rms_body_acc: body_acc,
        rms_rel_dynamic_load: tyre_load / cfg.vehicle.static_wheel_load(),
        rms_suspension_deflection: deflection,
        rms_inertial_force: inertial_force,
        rms_damper_velocity: vd,
        rms_hvrs_deflection: hvrs_deflection,
        mean_power: power,
        mean_recoverable_power: power * share,
        ..Metrics::default()
    })
}
