//! Stability limit of RK4 for a linear mode: every eigenvalue λ of A must keep
//! |R(λh)| ≤ 1 with R(z) = 1 + z + z²/2 + z³/6 + z⁴/24.

use hvrs_model::plant::{Mat9, MatrixForm};
use nalgebra::{Complex, SMatrix};

/// Eigenvalues of the 7×7 state block of Ā, 1/s.
pub fn eigenvalues(abar: &Mat9) -> Vec<Complex<f64>> {
    let a: SMatrix<f64, 7, 7> = abar.fixed_view::<7, 7>(0, 0).into_owned();
    a.complex_eigenvalues().iter().copied().collect()
}

/// The fastest a mode can ring, rad/s: the largest undamped natural frequency √λ_max(M⁻¹K)
/// of its second-order form. With M, C and K symmetric and M positive definite, every
/// eigenvalue's |Im λ| is at most this (λ² m + λ c + k = 0 along its eigenvector u, with
/// m = u*Mu, c = u*Cu, k = u*Ku: |Im λ| = √(4mk − c²)/2m ≤ √(k/m)), and a lock only narrows
/// the Rayleigh quotient. Unlike a general eigensolver it stays accurate for a stop a
/// thousand million times stiffer than the suspension. Infinite when M is not positive
/// definite (never, for valid masses).
pub fn ringing(form: &MatrixForm) -> f64 {
    let Some(chol) = form.m.cholesky() else {
        return f64::INFINITY;
    };
    let Some(l_inv) = chol.l().try_inverse() else {
        return f64::INFINITY;
    };
    let s = l_inv * form.k * l_inv.transpose();
    let s = (s + s.transpose()) * 0.5;
    let top = s.symmetric_eigenvalues().max();
    top.max(0.0).sqrt()
}

fn amplification(z: Complex<f64>) -> f64 {
    let z2 = z * z;
    (Complex::new(1.0, 0.0) + z + z2 / 2.0 + z2 * z / 6.0 + z2 * z2 / 24.0).norm()
}

/// Eigenvalues below this fraction of the fastest are numerical zeros: a locked mode's
/// constrained coordinate is a double zero eigenvalue (a Jordan block), which rounding splits
/// into ±√ε·‖A‖ (≈ ±3e-7 1/s on the paper bench), and R(λh) of such a λ must not decide the limit.
pub const NEUTRAL_FRACTION: f64 = 1e-6;

fn physical(eigs: &[Complex<f64>]) -> impl Iterator<Item = &Complex<f64>> {
    let fastest = eigs.iter().map(|l| l.norm()).fold(0.0, f64::max);
    eigs.iter()
        .filter(move |l| l.norm() > NEUTRAL_FRACTION * fastest)
}

/// True when RK4 with step h is stable for all eigenvalues (neutral ones allowed).
pub fn rk4_stable(eigs: &[Complex<f64>], h: f64) -> bool {
    physical(eigs).all(|l| amplification(l * h) <= 1.0 + 1e-9)
}

/// Largest stable RK4 step (bisection, relative accuracy 1e−6) and the eigenvalue limiting it.
pub fn rk4_limit(eigs: &[Complex<f64>]) -> (f64, Complex<f64>) {
    let fastest = eigs
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap_or(Complex::new(0.0, 0.0));
    if fastest.norm() == 0.0 {
        return (f64::INFINITY, fastest);
    }
    let (mut lo, mut hi) = (0.0, 4.0 / fastest.norm());
    while rk4_stable(eigs, hi) {
        hi *= 2.0;
        if hi > 1e6 {
            return (f64::INFINITY, fastest);
        }
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rk4_stable(eigs, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let limiting = physical(eigs)
        .copied()
        .find(|l| amplification(l * hi) > 1.0 + 1e-9)
        .unwrap_or(fastest);
    (lo, limiting)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hvrs_model::plant::{Mode, Plant};
    use hvrs_model::{presets, Config};

    fn with(sets: &[(&str, &str)]) -> Config {
        let mut raw = presets::preset("paper-bench").expect("preset");
        for (k, v) in sets {
            raw.set_str(k, v).expect("override");
        }
        Config::from_raw(&raw).expect("cfg")
    }

    #[test]
    fn ringing_bounds_every_eigenvalues_oscillation_and_is_tight_for_a_stiff_stop() {
        let cases: [&[(&str, &str)]; 5] = [
            &[],
            &[("end_stop", "compliant")],
            &[("end_stop", "compliant"), ("k_stop", "2e10")],
            &[
                ("tyre", "unilateral"),
                ("bump_stops", "true"),
                ("k_bump", "5e9"),
            ],
            &[("m_r", "0"), ("c_h", "2000")],
        ];
        for sets in cases {
            let cfg = with(sets);
            let plant = Plant::new(&cfg);
            for mode in plant.modes() {
                let c = cfg.absorber.c_s();
                let omega = ringing(&plant.matrix_form(mode, c));
                let eigs = eigenvalues(&plant.mode_system(mode, c).abar);
                let im = eigs.iter().map(|l| l.im.abs()).fold(0.0, f64::max);
                assert!(
                    im <= omega * (1.0 + 1e-9),
                    "{sets:?} {mode}: {im} > {omega}"
                );
                // Lightly damped: the bound is the ringing itself, to the damping's share.
                if sets.contains(&("k_stop", "2e10")) && mode.at_stop() {
                    assert!(omega < 1.01 * im, "{sets:?} {mode}: {omega} vs {im}");
                }
            }
        }
        // A stop 1e15 N/m stiff, the stiffest a configuration may have: the bound keeps
        // √(k/m) of the node against the wheel and body.
        let cfg = with(&[("end_stop", "compliant"), ("k_stop", "1e15")]);
        let plant = Plant::new(&cfg);
        let omega = ringing(&plant.matrix_form(Mode::ContactUpper, cfg.absorber.c_s()));
        let soft = with(&[("end_stop", "compliant"), ("k_stop", "1e10")]);
        let base = ringing(&Plant::new(&soft).matrix_form(Mode::ContactUpper, soft.absorber.c_s()));
        let ratio = omega / base;
        assert!(
            (ratio / 1e5f64.sqrt() - 1.0).abs() < 1e-3,
            "√(1e15/1e10) = 316.2, got {ratio}"
        );
    }

    #[test]
    fn the_limit_of_every_mode_is_set_by_a_physical_eigenvalue() {
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        for mode in plant.modes() {
            let eigs = eigenvalues(&plant.mode_system(mode, cfg.absorber.c_s()).abar);
            let (limit, lam) = rk4_limit(&eigs);
            let fastest = eigs.iter().map(|l| l.norm()).fold(0.0, f64::max);
            println!("{mode:?}: {eigs:?} limit {limit} at {lam}");
            assert!(lam.norm() > 1e-3 * fastest, "{mode:?}: limited by {lam}");
            // Just inside the limit is stable, just beyond it is not.
            assert!(rk4_stable(&eigs, limit * 0.999), "{mode:?}");
            assert!(!rk4_stable(&eigs, limit * 1.001), "{mode:?}");
        }
    }
}
