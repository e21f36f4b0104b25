//! Stability limit of RK4 for a linear mode: every eigenvalue λ of A must keep
//! |R(λh)| ≤ 1 with R(z) = 1 + z + z²/2 + z³/6 + z⁴/24.

use hvrs_model::plant::Mat9;
use nalgebra::{Complex, SMatrix};

/// Eigenvalues of the 7×7 state block of Ā, 1/s.
pub fn eigenvalues(abar: &Mat9) -> Vec<Complex<f64>> {
    let a: SMatrix<f64, 7, 7> = abar.fixed_view::<7, 7>(0, 0).into_owned();
    a.complex_eigenvalues().iter().copied().collect()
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
    use hvrs_model::plant::Plant;
    use hvrs_model::{presets, Config};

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
