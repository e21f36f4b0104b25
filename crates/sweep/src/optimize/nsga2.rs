//! NSGA-II (Deb et al. 2002) on the unit cube, as ask/tell over whole populations: fast
//! non-dominated sorting, crowding distance, binary tournaments, SBX crossover and
//! polynomial mutation; constraints by Deb's feasibility rules (a feasible point beats an
//! infeasible one, two infeasible ones compare by their total violation). Deterministic for a
//! seed: every random draw comes from one stream in a fixed order.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One evaluated point: its position in [0, 1]^d, objectives (minimised) and total
/// constraint violation (0: feasible).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Position in the unit cube.
    pub x: Vec<f64>,
    /// Objectives, all minimised.
    pub f: Vec<f64>,
    /// Σ of the constraint violations (0 feasible; ∞ for a failed evaluation).
    pub violation: f64,
}

impl Point {
    /// True when it satisfies every constraint.
    pub fn feasible(&self) -> bool {
        self.violation == 0.0
    }
}

/// Settings of NSGA-II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Population size (even).
    pub population: usize,
    /// Crossover probability per pair.
    pub crossover: f64,
    /// SBX distribution index η_c.
    pub eta_c: f64,
    /// Polynomial-mutation distribution index η_m.
    pub eta_m: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            population: 40,
            crossover: 0.9,
            eta_c: 15.0,
            eta_m: 20.0,
        }
    }
}

/// True when a constrained-dominates b (Deb's rules).
pub fn dominates(a: &Point, b: &Point) -> bool {
    match (a.feasible(), b.feasible()) {
        (true, false) => true,
        (false, true) => false,
        (false, false) => a.violation < b.violation,
        (true, true) => {
            a.f.iter().zip(&b.f).all(|(x, y)| x <= y) && a.f.iter().zip(&b.f).any(|(x, y)| x < y)
        }
    }
}

/// Fronts of non-dominated sorting (indices into `pts`, ascending within a front), best
/// first: a point's front is the length of the longest chain of points dominating it. The
/// points are visited in an order no dominance goes against (feasible first, then by violation,
/// then by objectives), so each point's front follows from those before it: O(n²) comparisons
/// as Deb's fast sort, but O(n) memory where its lists of dominated points take O(n²).
pub fn fronts(pts: &[Point]) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| before(&pts[a], &pts[b]).then(a.cmp(&b)));
    let mut rank = vec![0usize; pts.len()];
    let mut most = 0;
    for (p, &i) in order.iter().enumerate() {
        let r = order[..p]
            .iter()
            .filter(|&&j| dominates(&pts[j], &pts[i]))
            .map(|&j| rank[j] + 1)
            .max()
            .unwrap_or(0);
        rank[i] = r;
        most = most.max(r);
    }
    let mut out = vec![Vec::new(); if pts.is_empty() { 0 } else { most + 1 }];
    for (i, &r) in rank.iter().enumerate() {
        out[r].push(i);
    }
    out
}

/// An order of points that puts every point after all that dominate it: feasible ones
/// first, infeasible ones by their violation, feasible ones by their objectives in turn (−0
/// taken as +0, so that equal values compare equal as in [`dominates`]).
fn before(a: &Point, b: &Point) -> std::cmp::Ordering {
    match (a.feasible(), b.feasible()) {
        (true, false) => std::cmp::Ordering::Less,
        (false, true) => std::cmp::Ordering::Greater,
        (false, false) => (a.violation + 0.0).total_cmp(&(b.violation + 0.0)),
        (true, true) => {
            a.f.iter()
                .zip(&b.f)
                .map(|(x, y)| (x + 0.0).total_cmp(&(y + 0.0)))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        }
    }
}

/// Crowding distance of each member of one front (same order as `front`).
pub fn crowding(pts: &[Point], front: &[usize]) -> Vec<f64> {
    let m = front.len();
    let mut d = vec![0.0; m];
    if m == 0 {
        return d;
    }
    let k = pts[front[0]].f.len();
    for obj in 0..k {
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| {
            pts[front[a]].f[obj]
                .total_cmp(&pts[front[b]].f[obj])
                .then(front[a].cmp(&front[b]))
        });
        let (lo, hi) = (pts[front[order[0]]].f[obj], pts[front[order[m - 1]]].f[obj]);
        d[order[0]] = f64::INFINITY;
        d[order[m - 1]] = f64::INFINITY;
        let span = hi - lo;
        if span > 0.0 && span.is_finite() {
            for w in 1..m.saturating_sub(1) {
                let (a, b) = (
                    pts[front[order[w - 1]]].f[obj],
                    pts[front[order[w + 1]]].f[obj],
                );
                d[order[w]] += (b - a) / span;
            }
        }
    }
    d
}

/// The N best of `pts` by (front, crowding): the survivors, indices in selection order.
pub fn select(pts: &[Point], n: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    for front in fronts(pts) {
        if out.len() + front.len() <= n {
            out.extend(&front);
            if out.len() == n {
                break;
            }
            continue;
        }
        let d = crowding(pts, &front);
        let mut order: Vec<usize> = (0..front.len()).collect();
        order.sort_by(|&a, &b| d[b].total_cmp(&d[a]).then(front[a].cmp(&front[b])));
        for &w in order.iter().take(n - out.len()) {
            out.push(front[w]);
        }
        break;
    }
    out
}

/// Ranks and crowding of a population, for tournaments: (front index, distance) per member.
fn rank_and_crowding(pts: &[Point]) -> Vec<(usize, f64)> {
    let mut r = vec![(0, 0.0); pts.len()];
    for (k, front) in fronts(pts).iter().enumerate() {
        for (&i, d) in front.iter().zip(crowding(pts, front)) {
            r[i] = (k, d);
        }
    }
    r
}

/// The NSGA-II state: the population and the random stream.
#[derive(Debug, Clone)]
pub struct Nsga2 {
    /// Settings.
    pub settings: Settings,
    /// Dimension.
    pub dim: usize,
    /// The current population (evaluated).
    pub population: Vec<Point>,
    rng: Xoshiro256PlusPlus,
}

impl Nsga2 {
    /// A fresh optimiser in `dim` dimensions.
    pub fn new(dim: usize, settings: Settings, seed: u64) -> Nsga2 {
        Nsga2 {
            settings,
            dim,
            population: Vec::new(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The first population: a Latin hypercube of `population` points, the first of them
    /// replaced by corners of the cube (up to a quarter of the population): engineering optima
    /// sit on bounds often, and variation rarely reaches a bound exactly.
    pub fn ask_initial(&mut self) -> Vec<Vec<f64>> {
        let mut pts = self.latin_hypercube();
        let corners = (1usize << self.dim.min(20)).min(self.settings.population / 4);
        for (c, p) in pts.iter_mut().take(corners).enumerate() {
            for (k, v) in p.iter_mut().enumerate() {
                *v = if (c >> k) & 1 == 1 { 1.0 } else { 0.0 };
            }
        }
        pts
    }

    fn latin_hypercube(&mut self) -> Vec<Vec<f64>> {
        let n = self.settings.population;
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(self.dim);
        for _ in 0..self.dim {
            let mut strata: Vec<usize> = (0..n).collect();
            // Fisher–Yates with the one stream.
            for i in (1..n).rev() {
                let j = self.rng.random_range(0..=i);
                strata.swap(i, j);
            }
            cols.push(
                strata
                    .iter()
                    .map(|&s| (s as f64 + self.rng.random::<f64>()) / n as f64)
                    .collect(),
            );
        }
        (0..n)
            .map(|i| cols.iter().map(|c| c[i]).collect())
            .collect()
    }

    /// Offspring of the current population: tournaments, SBX, polynomial mutation.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let n = self.settings.population;
        let rc = rank_and_crowding(&self.population);
        let mut kids = Vec::with_capacity(n);
        while kids.len() < n {
            let a = self.tournament(&rc);
            let b = self.tournament(&rc);
            let (mut c1, mut c2) = (self.population[a].x.clone(), self.population[b].x.clone());
            if self.rng.random::<f64>() < self.settings.crossover {
                self.sbx(&mut c1, &mut c2);
            }
            self.mutate(&mut c1);
            self.mutate(&mut c2);
            kids.push(c1);
            if kids.len() < n {
                kids.push(c2);
            }
        }
        kids
    }

    /// Takes evaluated points: the first call sets the population, later ones select the
    /// survivors of population ∪ offspring.
    pub fn tell(&mut self, evaluated: Vec<Point>) {
        if self.population.is_empty() {
            self.population = evaluated;
            return;
        }
        let mut all = std::mem::take(&mut self.population);
        all.extend(evaluated);
        let keep = select(&all, self.settings.population);
        self.population = keep.iter().map(|&i| all[i].clone()).collect();
    }

    fn tournament(&mut self, rc: &[(usize, f64)]) -> usize {
        let n = self.population.len();
        let (a, b) = (self.rng.random_range(0..n), self.rng.random_range(0..n));
        let (pa, pb) = (&self.population[a], &self.population[b]);
        if dominates(pa, pb) {
            return a;
        }
        if dominates(pb, pa) {
            return b;
        }
        match rc[a].0.cmp(&rc[b].0) {
            std::cmp::Ordering::Less => a,
            std::cmp::Ordering::Greater => b,
            std::cmp::Ordering::Equal => {
                if rc[a].1 >= rc[b].1 {
                    a
                } else {
                    b
                }
            }
        }
    }

    /// Simulated binary crossover (bounded, on [0, 1]) per variable with probability ½.
    fn sbx(&mut self, c1: &mut [f64], c2: &mut [f64]) {
        let eta = self.settings.eta_c;
        for i in 0..self.dim {
            let u: f64 = self.rng.random();
            let swap: f64 = self.rng.random();
            if u > 0.5 {
                continue;
            }
            let (y1, y2) = (c1[i].min(c2[i]), c1[i].max(c2[i]));
            if y2 - y1 < 1e-14 {
                continue;
            }
            let r: f64 = self.rng.random();
            let child = |beta: f64| {
                let alpha = 2.0 - beta.powf(-(eta + 1.0));
                if r <= 1.0 / alpha {
                    (r * alpha).powf(1.0 / (eta + 1.0))
                } else {
                    (1.0 / (2.0 - r * alpha)).powf(1.0 / (eta + 1.0))
                }
            };
            let b1 = child(1.0 + 2.0 * y1 / (y2 - y1));
            let b2 = child(1.0 + 2.0 * (1.0 - y2) / (y2 - y1));
            let mut v1 = (0.5 * ((y1 + y2) - b1 * (y2 - y1))).clamp(0.0, 1.0);
            let mut v2 = (0.5 * ((y1 + y2) + b2 * (y2 - y1))).clamp(0.0, 1.0);
            if swap < 0.5 {
                std::mem::swap(&mut v1, &mut v2);
            }
            c1[i] = v1;
            c2[i] = v2;
        }
    }

    /// Polynomial mutation, each variable with probability 1/d.
    fn mutate(&mut self, c: &mut [f64]) {
        let eta = self.settings.eta_m;
        let p = 1.0 / self.dim as f64;
        for v in c.iter_mut() {
            let r: f64 = self.rng.random();
            if r >= p {
                continue;
            }
            let u: f64 = self.rng.random();
            let (d1, d2) = (*v, 1.0 - *v);
            let m = 1.0 / (eta + 1.0);
            let dq = if u < 0.5 {
                let xy = 1.0 - d1;
                let val = 2.0 * u + (1.0 - 2.0 * u) * xy.powf(eta + 1.0);
                val.powf(m) - 1.0
            } else {
                let xy = 1.0 - d2;
                let val = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * xy.powf(eta + 1.0);
                1.0 - val.powf(m)
            };
            *v = (*v + dq).clamp(0.0, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ZDT1 and ZDT2 on d variables.
    fn zdt(x: &[f64], second: bool) -> Vec<f64> {
        let f1 = x[0];
        let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (x.len() - 1) as f64;
        let h = if second {
            1.0 - (f1 / g).powi(2)
        } else {
            1.0 - (f1 / g).sqrt()
        };
        vec![f1, g * h]
    }

    /// Inverted generational distance of a set to the true front sampled at 500 points.
    fn igd(pts: &[Point], second: bool) -> f64 {
        let truth: Vec<(f64, f64)> = (0..500)
            .map(|i| {
                let f1 = i as f64 / 499.0;
                (
                    f1,
                    if second {
                        1.0 - f1 * f1
                    } else {
                        1.0 - f1.sqrt()
                    },
                )
            })
            .collect();
        truth
            .iter()
            .map(|&(a, b)| {
                pts.iter()
                    .map(|p| ((p.f[0] - a).powi(2) + (p.f[1] - b).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min)
            })
            .sum::<f64>()
            / truth.len() as f64
    }

    fn run(second: bool, seed: u64) -> Vec<Point> {
        let settings = Settings {
            population: 60,
            ..Settings::default()
        };
        let mut opt = Nsga2::new(10, settings, seed);
        let eval = |xs: Vec<Vec<f64>>| -> Vec<Point> {
            xs.into_iter()
                .map(|x| Point {
                    f: zdt(&x, second),
                    x,
                    violation: 0.0,
                })
                .collect()
        };
        let first = eval(opt.ask_initial());
        opt.tell(first);
        for _ in 0..150 {
            let kids = eval(opt.ask());
            opt.tell(kids);
        }
        opt.population
    }

    #[test]
    fn it_reaches_the_known_fronts_of_zdt1_and_zdt2() {
        for second in [false, true] {
            let pop = run(second, 7);
            let d = igd(&pop, second);
            // 9000 evaluations on 10 variables: within 1 % of the front's extent.
            assert!(d < 0.01, "ZDT{}: IGD {d}", if second { 2 } else { 1 });
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_population_and_another_seed_another() {
        let (a, b, c) = (run(false, 3), run(false, 3), run(false, 4));
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn feasible_points_come_first_and_violations_order_the_rest() {
        // Minimise x₀ subject to x₀ ≥ 0.6 (violation 0.6 − x₀): the population moves to 0.6.
        let mut opt = Nsga2::new(2, Settings::default(), 1);
        let eval = |xs: Vec<Vec<f64>>| -> Vec<Point> {
            xs.into_iter()
                .map(|x| Point {
                    f: vec![x[0]],
                    violation: (0.6 - x[0]).max(0.0),
                    x,
                })
                .collect()
        };
        let first = eval(opt.ask_initial());
        opt.tell(first);
        for _ in 0..60 {
            let kids = eval(opt.ask());
            opt.tell(kids);
        }
        let best = opt
            .population
            .iter()
            .filter(|p| p.feasible())
            .map(|p| p.f[0])
            .fold(f64::INFINITY, f64::min);
        assert!(opt.population.iter().all(Point::feasible));
        assert!((best - 0.6).abs() < 1e-3, "{best}");
        let a = Point {
            x: vec![],
            f: vec![5.0],
            violation: 0.0,
        };
        let b = Point {
            x: vec![],
            f: vec![0.0],
            violation: 0.1,
        };
        let c = Point {
            x: vec![],
            f: vec![0.0],
            violation: 0.2,
        };
        assert!(dominates(&a, &b) && dominates(&b, &c) && !dominates(&c, &b));
    }

    /// Deb's fast non-dominated sort with its lists of dominated points, as published: what
    /// [`fronts`] must equal.
    fn deb_fronts(pts: &[Point]) -> Vec<Vec<usize>> {
        let n = pts.len();
        let mut count = vec![0usize; n];
        let mut dominated: Vec<Vec<usize>> = vec![Vec::new(); n];
        for i in 0..n {
            for j in 0..n {
                if dominates(&pts[i], &pts[j]) {
                    dominated[i].push(j);
                    count[j] += 1;
                }
            }
        }
        let mut out = Vec::new();
        let mut current: Vec<usize> = (0..n).filter(|&i| count[i] == 0).collect();
        while !current.is_empty() {
            let mut next = Vec::new();
            for &i in &current {
                for &j in &dominated[i] {
                    count[j] -= 1;
                    if count[j] == 0 {
                        next.push(j);
                    }
                }
            }
            next.sort_unstable();
            out.push(std::mem::take(&mut current));
            current = next;
        }
        out
    }

    #[test]
    fn fronts_are_debs_sort_with_ties_signed_zeros_nans_and_violations() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let values = [-1.0, -0.0, 0.0, 0.5, 1.0, 2.0, f64::NAN, f64::INFINITY];
        let violations = [0.0, 0.0, 0.0, 0.1, 0.2, f64::INFINITY, f64::NAN];
        let mut tried = 0;
        for n in [0, 1, 2, 5, 17, 64, 200] {
            for objectives in 1..=3 {
                for _ in 0..20 {
                    let pts: Vec<Point> = (0..n)
                        .map(|_| Point {
                            x: vec![],
                            f: (0..objectives)
                                .map(|_| values[rng.random_range(0..values.len())])
                                .collect(),
                            violation: violations[rng.random_range(0..violations.len())],
                        })
                        .collect();
                    assert_eq!(fronts(&pts), deb_fronts(&pts), "{pts:?}");
                    tried += 1;
                }
            }
        }
        assert_eq!(tried, 7 * 3 * 20);
    }
}
