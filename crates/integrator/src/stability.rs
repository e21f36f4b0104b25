//! Stability and accuracy limits of RK4 for a linear mode: every eigenvalue λ of A must keep
//! |R(λh)| ≤ 1 with R(z) = 1 + z + z²/2 + z³/6 + z⁴/24, and R(λh) near the exact e^{λh}.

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

/// Largest angle, rad, that a mode of a configuration with events may ring through in one
/// step. A stop's contact excites its ringing at every hit, and samples further apart read it
/// at random phases: measured on a cosine bump (k_stop = 1e8 N/m, 330 Hz), the peak z̈_s came
/// out 0.14 % low at 0.52 rad per step and 9 % low at 1.04, σ z̈_s 2.5 % low at 2.08. At half a
/// radian a sampled peak of the ringing is at most 1 − cos ¼ ≈ 3 % below the true one.
pub const SAMPLE_ANGLE: f64 = 0.5;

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

/// Largest error of RK4's one-step transition R(λh) against the exact e^{λh} allowed in any
/// mode: |R(z) − e^z| ≈ |z|⁵/120 reaches it at |λ h| ≈ 1.04–1.07 (the stability limit is at
/// about 2.8). A mode the step misrepresents more is visible wherever that mode is excited
/// (an impact, a bump, a switch): on the paper bench with L_h = 10 mm, RK4 at 4 ms, inside its
/// stability limit, gave an a_w 88 % off the exact one; at this limit the error is about 0.2 %.
pub const RK4_STEP_ERROR: f64 = 1e-2;

/// |R(z) − e^z|: how far RK4's step is from the exact transition of a mode with z = λh.
pub fn transition_error(z: Complex<f64>) -> f64 {
    let z2 = z * z;
    (Complex::new(1.0, 0.0) + z + z2 / 2.0 + z2 * z / 6.0 + z2 * z2 / 24.0 - z.exp()).norm()
}

/// True when RK4 with step h keeps every physical mode's transition within
/// [`RK4_STEP_ERROR`] of the exact one.
pub fn rk4_accurate(eigs: &[Complex<f64>], h: f64) -> bool {
    physical(eigs).all(|l| transition_error(l * h) <= RK4_STEP_ERROR)
}

/// Longest RK4 step that [`rk4_accurate`] accepts, and the eigenvalue limiting it. The error
/// grows monotonically with |λh| up to |λh| = 2 in every direction of the left half-plane
/// (a test checks it), where it is above 0.19: a bisection per eigenvalue over h ≤ 2/|λ|.
pub fn rk4_accuracy_limit(eigs: &[Complex<f64>]) -> (f64, Complex<f64>) {
    let mut best = (f64::INFINITY, Complex::new(0.0, 0.0));
    for &l in physical(eigs) {
        let (mut lo, mut hi) = (0.0, 2.0 / l.norm());
        if transition_error(l * hi) <= RK4_STEP_ERROR {
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if transition_error(l * mid) <= RK4_STEP_ERROR {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if lo < best.0 {
            best = (lo, l);
        }
    }
    best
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

    #[test]
    fn rk4_transition_error_grows_with_the_step_and_sets_a_limit_inside_stability() {
        // Every direction of the left half-plane: monotone in |z| up to 2, 1e-2 crossed at
        // |z| ≈ 1.04 (imaginary axis) to 1.07 (real axis), well inside the stability limit.
        for a in 0..=90 {
            let th = std::f64::consts::FRAC_PI_2 * (1.0 + a as f64 / 90.0);
            let dir = Complex::from_polar(1.0, th);
            let mut prev = 0.0;
            for i in 1..=400 {
                let e = transition_error(dir * (2.0 * i as f64 / 400.0));
                assert!(e >= prev, "not monotone at angle {th}, step {i}");
                prev = e;
            }
            let (limit, lam) = rk4_accuracy_limit(&[dir]);
            assert_eq!(lam, dir);
            assert!(
                (1.03..1.08).contains(&limit),
                "angle {th}: limit |z| = {limit}"
            );
            assert!((transition_error(dir * limit) - RK4_STEP_ERROR).abs() < 1e-9);
            assert!(rk4_stable(&[dir], limit) && rk4_accurate(&[dir], 0.999 * limit));
            assert!(!rk4_accurate(&[dir], 1.001 * limit));
        }
        // The small-step form |z|⁵/120 of the error (RK4 is exact to fourth order).
        let z = Complex::new(-1e-2, 1e-2);
        let e = transition_error(z);
        assert!((e / (z.norm().powi(5) / 120.0) - 1.0).abs() < 0.02, "{e}");
    }
}
