//! CMA-ES (Hansen's (μ/μ_w, λ) with rank-one and rank-μ updates and step-size adaptation)
//! for one objective on the unit cube, ask/tell over whole populations. A sample outside the
//! cube is evaluated at its projection and ranked with the squared distance added (Hansen's
//! boundary handling by penalty); infeasible points rank after feasible ones by violation.
//! Deterministic for a seed.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::nsga2::Point;

/// The CMA-ES state.
#[derive(Debug, Clone)]
pub struct CmaEs {
    dim: usize,
    /// Offspring per generation λ.
    pub lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    mean: DVector<f64>,
    sigma: f64,
    cov: DMatrix<f64>,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    /// The unprojected samples of the last ask.
    samples: Vec<DVector<f64>>,
    generation: usize,
    rng: Xoshiro256PlusPlus,
    /// The best point told so far.
    pub best: Option<Point>,
}

impl CmaEs {
    /// A fresh optimiser in `dim` dimensions from the cube's centre, σ = 0.3, λ offspring (at
    /// least the default 4 + ⌊3 ln d⌋).
    pub fn new(dim: usize, lambda: usize, seed: u64) -> CmaEs {
        let default = 4 + (3.0 * (dim as f64).ln()).floor() as usize;
        let lambda = lambda.max(default).max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        CmaEs {
            dim,
            lambda,
            mu,
            weights,
            mu_eff,
            mean: DVector::from_element(dim, 0.5),
            sigma: 0.3,
            cov: DMatrix::identity(dim, dim),
            p_sigma: DVector::zeros(dim),
            p_c: DVector::zeros(dim),
            samples: Vec::new(),
            generation: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            best: None,
        }
    }

    /// λ new positions in the cube (samples projected onto it).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let eig = SymmetricEigen::new(self.cov.clone());
        let d = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
        let b = eig.eigenvectors;
        self.samples = (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.dim, |_, _| {
                    let n: f64 = StandardNormal.sample(&mut self.rng);
                    n
                });
                &self.mean + (&b * z.component_mul(&d)) * self.sigma
            })
            .collect();
        self.samples
            .iter()
            .map(|s| s.iter().map(|v| v.clamp(0.0, 1.0)).collect())
            .collect()
    }

    /// Takes the evaluations of the last ask, in its order, and updates the distribution.
    pub fn tell(&mut self, evaluated: &[Point]) {
        let n = self.dim as f64;
        // Rank: feasible by objective plus the boundary penalty, then infeasible by violation.
        let key = |i: usize| {
            let p = &evaluated[i];
            let out: f64 = self.samples[i]
                .iter()
                .map(|v| (v - v.clamp(0.0, 1.0)).powi(2))
                .sum();
            (p.violation, p.f[0] + out)
        };
        let mut order: Vec<usize> = (0..evaluated.len()).collect();
        order.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(a.cmp(&b))
        });
        for &i in &order[..1] {
            let p = &evaluated[i];
            if self
                .best
                .as_ref()
                .is_none_or(|b| (p.violation, p.f[0]) < (b.violation, b.f[0]))
            {
                self.best = Some(p.clone());
            }
        }
        let old = self.mean.clone();
        let mut mean = DVector::zeros(self.dim);
        for (w, &i) in self.weights.iter().zip(&order) {
            mean += &self.samples[i] * *w;
        }
        self.mean = mean;
        let (c_sigma, d_sigma, c_c, c1, c_mu) = self.rates();
        let eig = SymmetricEigen::new(self.cov.clone());
        let inv_sqrt = &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v.max(1e-300).sqrt()))
            * eig.eigenvectors.transpose();
        let step = (&self.mean - &old) / self.sigma;
        self.p_sigma = &self.p_sigma * (1.0 - c_sigma)
            + (&inv_sqrt * &step) * (c_sigma * (2.0 - c_sigma) * self.mu_eff).sqrt();
        self.generation += 1;
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        let ps_norm = self.p_sigma.norm();
        let threshold = (1.4 + 2.0 / (n + 1.0))
            * chi_n
            * (1.0 - (1.0 - c_sigma).powi(2 * self.generation as i32)).sqrt();
        let h_sigma = if ps_norm < threshold { 1.0 } else { 0.0 };
        self.p_c =
            &self.p_c * (1.0 - c_c) + &step * (h_sigma * (c_c * (2.0 - c_c) * self.mu_eff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.dim, self.dim);
        for (w, &i) in self.weights.iter().zip(&order) {
            let y = (&self.samples[i] - &old) / self.sigma;
            rank_mu += &y * y.transpose() * *w;
        }
        let delta = (1.0 - h_sigma) * c_c * (2.0 - c_c);
        self.cov = &self.cov * (1.0 - c1 - c_mu + c1 * delta)
            + &self.p_c * self.p_c.transpose() * c1
            + rank_mu * c_mu;
        // Keep it symmetric against rounding.
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
        self.sigma *= ((c_sigma / d_sigma) * (ps_norm / chi_n - 1.0)).exp();
        self.sigma = self.sigma.clamp(1e-12, 1.0);
    }

    /// (c_σ, d_σ, c_c, c₁, c_μ) of the standard settings.
    fn rates(&self) -> (f64, f64, f64, f64, f64) {
        let n = self.dim as f64;
        let me = self.mu_eff;
        let c_sigma = (me + 2.0) / (n + me + 5.0);
        let d_sigma = 1.0 + 2.0 * (((me - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + me / n) / (n + 4.0 + 2.0 * me / n);
        let c1 = 2.0 / ((n + 1.3).powi(2) + me);
        let c_mu = (1.0 - c1).min(2.0 * (me - 2.0 + 1.0 / me) / ((n + 2.0).powi(2) + me));
        let _ = self.mu;
        (c_sigma, d_sigma, c_c, c1, c_mu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimise(f: impl Fn(&[f64]) -> f64, dim: usize, gens: usize, seed: u64) -> Point {
        let mut es = CmaEs::new(dim, 0, seed);
        for _ in 0..gens {
            let xs = es.ask();
            let pts: Vec<Point> = xs
                .into_iter()
                .map(|x| Point {
                    f: vec![f(&x)],
                    x,
                    violation: 0.0,
                })
                .collect();
            es.tell(&pts);
        }
        es.best.expect("evaluated")
    }

    #[test]
    fn it_finds_the_minimum_of_a_shifted_sphere_and_of_rosenbrock() {
        let sphere = |x: &[f64]| x.iter().map(|v| (v - 0.3).powi(2)).sum::<f64>();
        let b = minimise(sphere, 5, 150, 1);
        assert!(b.f[0] < 1e-10, "{}", b.f[0]);
        // Rosenbrock on [0, 1]⁴ (minimum 0 at x = (0.75, …) after scaling u = 4x − 2).
        let rosen = |x: &[f64]| {
            let u: Vec<f64> = x.iter().map(|v| 4.0 * v - 2.0).collect();
            (0..u.len() - 1)
                .map(|i| 100.0 * (u[i + 1] - u[i] * u[i]).powi(2) + (1.0 - u[i]).powi(2))
                .sum::<f64>()
        };
        let r = minimise(rosen, 4, 400, 2);
        assert!(r.f[0] < 1e-8, "{}", r.f[0]);
    }

    #[test]
    fn a_minimum_on_the_boundary_is_reached() {
        let f = |x: &[f64]| x.iter().sum::<f64>();
        let b = minimise(f, 3, 120, 5);
        assert!(b.f[0] < 1e-6, "{}", b.f[0]);
    }

    #[test]
    fn the_same_seed_gives_the_same_search() {
        let f = |x: &[f64]| (x[0] - 0.2).powi(2) + (x[1] - 0.9).powi(2);
        assert_eq!(minimise(f, 2, 30, 9), minimise(f, 2, 30, 9));
    }
}
