//! A mode's flow inside one step as a Taylor series, for locating stop events to machine
//! precision. With the input held, z(τ) = exp(Ā τ) z₀, so x(τ) − x₀ = Σ_{k=1..K} τᵏ u_k with
//! u_k = Ā u_{k−1} / k; every event function r·z(τ) is then a polynomial in τ whose first
//! upward crossing is found by sampling and safeguarded Newton. K is chosen per mode so that
//! the series reproduces the exact step Φ(dt) − I to 1e−13 of each column, else the series is
//! not used and the engine falls back to dyadic bisection.

use hvrs_model::plant::{Mat9, Row9, State, NX};
use nalgebra::SMatrix;

use crate::lanes::{Lane, Lanes};
use crate::propagator::{Top, Z};

/// Most terms tried for the series.
pub const MAX_TERMS: usize = 24;

/// Relative agreement with the exact step that the series must reach, per column.
pub const TOLERANCE: f64 = 1e-13;

/// Sample points per segment used to bracket the first crossing.
const SAMPLES: usize = 8;

/// Columns padded to eight rows (the state's seven and a zero), so that a matrix-vector
/// product is a few whole-register operations.
type Padded = [Lanes<8>; 9];

/// The series of one mode over steps up to `dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// Columns of the state block of Ā (7×7, padded): u_k = a u_{k−1} / k for k ≥ 2 (the
    /// input rows of Ā are zero).
    a: Padded,
    /// Columns of the top rows of Ā (7×9, padded): u_1 = Ā_top z₀.
    top: Padded,
    /// Terms used.
    pub terms: usize,
}

/// The Taylor vectors of one segment from its start z₀: `u[k]` is u_{k+1}, state i in lane i
/// (lane 7 zero), as the series' matrix-vector products give them, so that the state at τ is
/// one Horner chain of whole registers.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    x0: Lanes<8>,
    u: [Lanes<8>; MAX_TERMS],
    n: usize,
}

/// `m z` over the first `cols` columns as nalgebra's matrix-vector product computes it: the
/// first column's products, then each further column's product added, row by row.
#[inline(always)]
fn product(m: &Padded, z: &[f64], cols: usize) -> Lanes<8> {
    let mut y = m[0] * Lanes::splat(z[0]);
    for j in 1..cols {
        y = m[j] * Lanes::splat(z[j]) + y;
    }
    y
}

/// 1/(k + 1) for the series' terms, as the recursion divides.
const RECIPROCALS: [f64; MAX_TERMS] = {
    let mut r = [0.0; MAX_TERMS];
    let mut k = 0;
    while k < MAX_TERMS {
        r[k] = 1.0 / (k + 1) as f64;
        k += 1;
    }
    r
};

fn padded<const C: usize>(m: &SMatrix<f64, NX, C>) -> Padded {
    let mut p = [Lanes([0.0; 8]); 9];
    for j in 0..C {
        for i in 0..NX {
            p[j].0[i] = m[(i, j)];
        }
    }
    p
}

impl Flow {
    /// The series of `ż = Ā z`, if `terms` ≤ MAX_TERMS reproduce the exact step `e_dt` =
    /// top rows of Φ(dt) − I to [`TOLERANCE`] of each column's largest entry.
    pub fn new(abar: &Mat9, e_dt: &Top, dt: f64) -> Option<Flow> {
        let top: Top = abar.fixed_view::<NX, 9>(0, 0).into_owned();
        let a: SMatrix<f64, NX, NX> = abar.fixed_view::<NX, NX>(0, 0).into_owned();
        // Σ dtᵏ Āᵏ/k! column by column: term_k = Ā term_{k−1} dt / k.
        let mut term: Top = top * dt;
        let mut sum = term;
        for k in 2..=MAX_TERMS {
            term = a * term * (dt / k as f64);
            sum += term;
            let close = (0..9).all(|j| {
                let scale = e_dt.column(j).amax();
                (sum.column(j) - e_dt.column(j)).amax() <= TOLERANCE * scale
            });
            if close {
                return Some(Flow {
                    a: padded(&a),
                    top: padded(&top),
                    terms: k,
                });
            }
        }
        None
    }

    /// Taylor vectors u_1..u_K from the augmented start z₀, into `seg` (reused from segment to
    /// segment: only its first K vectors are written and read).
    pub fn segment(&self, z0: &Z, seg: &mut Segment) {
        let z: [f64; 9] = std::array::from_fn(|i| z0[i]);
        seg.x0.0[..NX].copy_from_slice(&z[..NX]);
        seg.n = self.terms;
        let mut u = product(&self.top, &z, 9);
        seg.u[0] = u;
        for (uk, &rk) in seg.u[1..self.terms].iter_mut().zip(&RECIPROCALS[1..]) {
            u = product(&self.a, &u.0, NX) * Lanes::splat(rk);
            *uk = u;
        }
    }
}

impl Segment {
    /// A segment to be filled by [`Flow::segment`].
    pub fn empty() -> Segment {
        Segment {
            x0: Lanes([0.0; 8]),
            u: [Lanes([0.0; 8]); MAX_TERMS],
            n: 1,
        }
    }

    /// The state at τ into the segment (Horner, all states at once).
    pub fn state(&self, tau: f64) -> State {
        let t = Lanes::splat(tau);
        let mut acc = self.u[self.n - 1];
        for k in (0..self.n - 1).rev() {
            acc = self.u[k] + acc * t;
        }
        let x = self.x0 + acc * t;
        State::from_fn(|i, _| x.0[i])
    }

    /// The event function r·z at the segment's start (c_0 of [`Segment::event_poly`]).
    fn start_value(&self, row: &Row9, w: f64) -> f64 {
        let mut c0 = 0.0;
        for i in 0..NX {
            c0 += row[i] * self.x0.0[i];
        }
        c0 + row[NX] * w + row[NX + 1]
    }

    /// Per state, Σ_k |u_k| hᵏ: how far the state can move from its start within h (s).
    pub fn reach(&self, h: f64) -> Lanes<8> {
        let (mut s, mut hk) = (Lanes([0.0; 8]), 1.0);
        for u in &self.u[..self.n] {
            hk *= h;
            s = s + Lanes(u.0.map(f64::abs)) * Lanes::splat(hk);
        }
        s
    }

    /// False when the event function surely stays below zero over the segment: its start
    /// value plus Σ |r_i| reach_i (`reach` from [`Segment::reach`]) bounds from above the
    /// c_0 + Σ max(c_k, 0) hᵏ that [`Poly::first_crossing`] screens with, so when it is
    /// negative by more than rounding, skipping the polynomial changes no result.
    pub fn may_cross(&self, row: &Row9, w: f64, reach: &Lanes<8>) -> bool {
        let mut spread = 0.0;
        for i in 0..NX {
            spread += row[i].abs() * reach.0[i];
        }
        // Not `>= 0`: a NaN start or reach must not skip the polynomial.
        let below = self.start_value(row, w) + spread * (1.0 + 1e-9) < 0.0;
        !below
    }

    /// Coefficients c_0..c_K of the event function r·z(τ) (r over z = (x, w, 1)), each a
    /// sum from zero over the states in order (nalgebra's dot product of seven). States the
    /// row does not weigh are left out: adding their +0 products changes no sum.
    pub fn event_poly(&self, row: &Row9, w: f64) -> Poly {
        let mut p = Poly {
            c: [0.0; MAX_TERMS + 1],
            n: self.n + 1,
        };
        p.c[0] = self.start_value(row, w);
        let mut used = [0usize; NX];
        let mut m = 0;
        for i in 0..NX {
            if row[i] != 0.0 {
                used[m] = i;
                m += 1;
            }
        }
        for (ck, uk) in p.c[1..=self.n].iter_mut().zip(&self.u[..self.n]) {
            let mut c = 0.0;
            for &i in &used[..m] {
                c += row[i] * uk.0[i];
            }
            *ck = c;
        }
        p
    }
}

/// A polynomial Σ c_k τᵏ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    c: [f64; MAX_TERMS + 1],
    n: usize,
}

impl Poly {
    /// From coefficients c_0, c_1, ... (at most MAX_TERMS + 1).
    #[cfg(test)]
    pub fn from_coefficients(c: &[f64]) -> Poly {
        let mut p = Poly {
            c: [0.0; MAX_TERMS + 1],
            n: c.len().clamp(1, MAX_TERMS + 1),
        };
        p.c[..p.n].copy_from_slice(&c[..p.n]);
        p
    }

    /// Value at τ (Horner).
    pub fn value(&self, tau: f64) -> f64 {
        let mut v = self.c[self.n - 1];
        for k in (0..self.n - 1).rev() {
            v = v * tau + self.c[k];
        }
        v
    }

    /// Values at eight τ at once, each as [`Poly::value`] computes it.
    fn values(&self, tau: Lanes<SAMPLES>) -> Lanes<SAMPLES> {
        let mut v = Lanes::splat(self.c[self.n - 1]);
        for k in (0..self.n - 1).rev() {
            v = v * tau + Lanes::splat(self.c[k]);
        }
        v
    }

    /// Value and derivative at τ.
    pub fn eval(&self, tau: f64) -> (f64, f64) {
        let (mut v, mut d) = (self.c[self.n - 1], 0.0);
        for k in (0..self.n - 1).rev() {
            d = d * tau + v;
            v = v * tau + self.c[k];
        }
        (v, d)
    }

    /// The first τ in (0, h] where the function crosses from ≤ 0 to > 0, to rounding of τ:
    /// brackets by sampling, then Newton kept inside the bracket (bisection when it leaves).
    pub fn first_crossing(&self, h: f64) -> Option<f64> {
        // Most stops are far: c_0 + Σ max(c_k, 0) hᵏ bounds the function on [0, h] from above.
        let (mut bound, mut hk) = (self.c[0], 1.0);
        for k in 1..self.n {
            hk *= h;
            bound += self.c[k].max(0.0) * hk;
        }
        if bound <= 0.0 {
            return None;
        }
        self.crossing_after(0.0, h)
    }

    /// The first crossing from ≤ 0 to > 0 in (start, h], to rounding of τ.
    pub fn crossing_after(&self, start: f64, h: f64) -> Option<f64> {
        let mut a = start;
        let mut ga = self.value(start);
        let mut bracket = None;
        // The samples side by side (each lane the scalar Horner's operations).
        let b = Lanes(std::array::from_fn(|i| {
            start + (h - start) * (i + 1) as f64 / SAMPLES as f64
        }));
        let gb = self.values(b);
        for i in 0..SAMPLES {
            let (b, gb) = (b.0[i], gb.0[i]);
            if ga <= 0.0 && gb > 0.0 {
                bracket = Some((a, b, ga, gb));
                break;
            }
            (a, ga) = (b, gb);
        }
        let (mut lo, mut hi, glo, ghi) = bracket?;
        // Newton from the secant point of the bracket: two or three steps to rounding.
        let secant = lo - glo * (hi - lo) / (ghi - glo);
        let mut tau = if secant > lo && secant < hi {
            secant
        } else {
            hi
        };
        let mut converged = false;
        for _ in 0..64 {
            let (g, d) = self.eval(tau);
            if g == 0.0 {
                // On the surface to rounding: Newton's fixed point. (Newton would stay put at
                // the bracket's end, so the safeguard would bisect some forty times towards
                // it and end a few ulp past.)
                converged = true;
                break;
            }
            if g > 0.0 {
                hi = tau;
            } else {
                lo = tau;
            }
            let newton = tau - g / d;
            let next = if d > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= 4.0 * f64::EPSILON * h {
                break;
            }
            if (next - tau).abs() <= 2.0 * f64::EPSILON * h {
                converged = true;
                tau = next;
                break;
            }
            tau = next;
        }
        // Newton's fixed point, else the bracket's end past the crossing.
        Some(if converged { tau } else { hi })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_of_known_polynomials() {
        // (τ − 0.3)(τ − 0.7): negative between the roots; rises through 0.7.
        let p = Poly::from_coefficients(&[0.21, -1.0, 1.0]);
        let t = p.first_crossing(1.0).expect("crossing");
        assert!((t - 0.7).abs() < 1e-15, "{t}");
        // Starting above zero, it must come down first: 0.3 is a downward crossing.
        assert!(p.first_crossing(0.5).is_none());
        // A cubic with a crossing close to the start.
        let q = Poly::from_coefficients(&[-1e-9, 1.0, 0.0, -2.0]);
        let t = q.first_crossing(0.5).expect("crossing");
        // The root is 1e-9 + 2e-27; τ is resolved to rounding of the segment length.
        assert!((t - 1e-9).abs() <= 4.0 * f64::EPSILON * 0.5, "{t}");
        assert!(Poly::from_coefficients(&[-1.0, 0.5])
            .first_crossing(1.0)
            .is_none());
    }

    #[test]
    fn a_root_newton_lands_on_is_the_crossing() {
        // A quadratic in a 1 ms segment on which Newton lands where the polynomial is exactly
        // zero (common: about half of random such cases). That τ is the crossing, to the bit;
        // the bisection that used to follow ended some ulp past it after about forty halvings.
        let p = Poly::from_coefficients(&[
            -0.0001694993509167986,
            0.14592459935051777,
            35.45104687794864,
        ]);
        let t = p.first_crossing(1e-3).expect("crossing");
        assert_eq!(p.value(t), 0.0, "τ = {t:e}");
        assert_eq!(t, 0.0009447272810725942);
    }

    /// Every mode of the bench vehicle with its series, and random starts of many sizes.
    type ModeRows = Vec<(Flow, Vec<Row9>)>;

    fn modes_and_starts() -> (ModeRows, Vec<Z>, f64) {
        use hvrs_model::plant::Plant;
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let dt = cfg.sim.dt;
        let flows = plant
            .modes()
            .into_iter()
            .map(|mode| {
                let sys = plant.mode_system(mode, cfg.absorber.c_s());
                let e = crate::propagator::expm1(&sys.abar, dt);
                let top: Top = e.fixed_view::<NX, 9>(0, 0).into_owned();
                let flow = Flow::new(&sys.abar, &top, dt).expect("series converges");
                (flow, sys.events.iter().map(|ev| ev.row).collect())
            })
            .collect();
        let mut rng = crate::xorshift::Xorshift(0x9e37_79b9_7f4a_7c15);
        let starts = (0..400)
            .map(|n| {
                let mut z = Z::zeros();
                let scale = 10f64.powi(n % 5 - 4);
                for i in 0..NX {
                    z[i] = crate::xorshift::Xorshift::centred(rng.bits()) * scale;
                }
                z[NX] = crate::xorshift::Xorshift::centred(rng.bits()) * scale;
                z[NX + 1] = 1.0;
                z
            })
            .collect();
        (flows, starts, dt)
    }

    #[test]
    fn the_state_in_registers_is_the_scalar_horner_to_the_bit() {
        let (flows, starts, dt) = modes_and_starts();
        let mut seg = Segment::empty();
        for (flow, _) in &flows {
            for z in &starts {
                flow.segment(z, &mut seg);
                for tau in [0.0, 0.3 * dt, dt] {
                    let got = seg.state(tau);
                    for i in 0..NX {
                        let mut acc = seg.u[seg.n - 1].0[i];
                        for k in (0..seg.n - 1).rev() {
                            acc = seg.u[k].0[i] + acc * tau;
                        }
                        let want = seg.x0.0[i] + acc * tau;
                        assert_eq!(got[i].to_bits(), want.to_bits(), "state {i} at {tau}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_reach_screen_skips_only_events_the_polynomial_cannot_fire() {
        let (flows, starts, dt) = modes_and_starts();
        let mut seg = Segment::empty();
        let (mut skipped, mut kept) = (0, 0);
        for (flow, rows) in &flows {
            for z in &starts {
                flow.segment(z, &mut seg);
                for h in [dt, 0.25 * dt, 1e-3 * dt] {
                    let reach = seg.reach(h);
                    for row in rows {
                        // Each stop row as it is, and shifted so that the start sits below the
                        // surface by a fraction of how far the state can move.
                        let spread: f64 = (0..NX).map(|i| row[i].abs() * reach.0[i]).sum();
                        let c0 = seg.start_value(row, z[NX]);
                        for frac in [
                            None,
                            Some(0.001),
                            Some(0.1),
                            Some(0.5),
                            Some(0.9),
                            Some(1.1),
                        ] {
                            let mut r = *row;
                            if let Some(f) = frac {
                                r[NX + 1] -= c0 + f * spread;
                            }
                            let poly = seg.event_poly(&r, z[NX]);
                            if seg.may_cross(&r, z[NX], &reach) {
                                kept += 1;
                            } else {
                                skipped += 1;
                                assert!(poly.first_crossing(h).is_none(), "{r:?} from {z:?}");
                            }
                        }
                    }
                }
            }
        }
        // Both outcomes occur.
        assert!(
            skipped > 1000 && kept > 1000,
            "{skipped} skipped, {kept} kept"
        );
    }

    #[test]
    fn the_series_reproduces_the_exact_flow_inside_the_step() {
        use hvrs_model::plant::{Mode, Plant};
        use hvrs_model::{presets, Config};
        let cfg = Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("cfg");
        let plant = Plant::new(&cfg);
        let dt = cfg.sim.dt;
        for mode in plant.modes() {
            let sys = plant.mode_system(mode, cfg.absorber.c_s());
            let e = crate::propagator::expm1(&sys.abar, dt);
            let top: Top = e.fixed_view::<NX, 9>(0, 0).into_owned();
            let flow = Flow::new(&sys.abar, &top, dt).expect("series converges");
            assert!(flow.terms <= 14, "{mode:?}: {} terms", flow.terms);
            let mut z0 = Z::zeros();
            for (i, v) in [0.01, -0.004, 0.002, 0.3, -0.5, 0.8, 0.001, 0.2, 1.0]
                .iter()
                .enumerate()
            {
                z0[i] = *v;
            }
            let mut seg = Segment::empty();
            flow.segment(&z0, &mut seg);
            for frac in [0.125, 0.37, 1.0] {
                let tau = dt * frac;
                let exact = crate::propagator::expm1(&sys.abar, tau) * z0;
                let want: State = z0.fixed_rows::<NX>(0) + exact.fixed_rows::<NX>(0);
                let got = seg.state(tau);
                assert!(
                    (got - want).amax() <= 1e-13 * want.amax(),
                    "{mode:?} τ = {tau}: {got} vs {want}"
                );
            }
            let _ = Mode::Free;
        }
    }
}
