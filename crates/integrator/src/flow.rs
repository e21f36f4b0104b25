//! A mode's flow inside one step as a Taylor series, for locating stop events to machine
//! precision. With the input held, z(τ) = exp(Ā τ) z₀, so x(τ) − x₀ = Σ_{k=1..K} τᵏ M_k z₀ with
//! M_k = Ā^{k−1} Ā_top / k!; every event function r·z(τ) is then a polynomial in τ whose
//! coefficients r·M_k are kept per event row, so a segment's polynomial is one short
//! matrix-vector product, and its first upward crossing is found by sampling and safeguarded
//! Newton. K is chosen per mode so that the series reproduces the exact step Φ(dt) − I to
//! 1e−13 of each column, else the series is not used and the engine falls back to dyadic
//! bisection.

use hvrs_model::plant::{Event, Mat9, Row9, State, NX};
use nalgebra::SMatrix;

use crate::lanes::{Lane, Lanes};
use crate::propagator::Top;

/// Most terms tried for the series.
pub const MAX_TERMS: usize = 24;

/// Relative agreement with the exact step that the series must reach, per column.
pub const TOLERANCE: f64 = 1e-13;

/// Sample points per segment used to bracket the first crossing.
const SAMPLES: usize = 8;

/// The samples are a dyadic level's chunks apart, dt/2^SAMPLE_LEVEL at most: the series
/// serves modes whose [`check_level`](crate::events::check_level) is no finer.
pub(crate) const SAMPLE_LEVEL: u32 = SAMPLES.ilog2();

/// Coefficients of a polynomial in blocks of eight (c_0..c_{MAX_TERMS}, padded).
const BLOCKS: usize = (MAX_TERMS + 1).div_ceil(8);

/// Columns over z = (x, w, 1), each padded to eight rows (the state's seven and a zero), so
/// that a matrix-vector product is a few whole-register operations.
type Padded = [Lanes<8>; 9];

/// An event function's polynomial coefficients as a linear map of the segment's start z₀:
/// block b, column j holds the coefficients c_{8b}..c_{8b+7} that z_j contributes (c_0 is
/// the row itself, c_k = (r_x M_k) z₀ for k ≥ 1; past K, zeros).
#[derive(Debug, Clone, PartialEq)]
pub struct RowSeries {
    blocks: Vec<Padded>,
}

impl RowSeries {
    /// The series of row `r` over the terms `m` (M_1..M_K).
    fn new(r: &Row9, m: &[Padded]) -> RowSeries {
        let n = m.len() + 1;
        let mut blocks = vec![[Lanes([0.0; 8]); 9]; n.div_ceil(8)];
        for j in 0..9 {
            blocks[0][j].0[0] = r[j];
        }
        for (k, mk) in m.iter().enumerate() {
            let k = k + 1;
            for j in 0..9 {
                let mut c = 0.0;
                for i in 0..NX {
                    c += r[i] * mk[j].0[i];
                }
                blocks[k / 8][j].0[k % 8] = c;
            }
        }
        RowSeries { blocks }
    }
}

/// The series of one mode over steps up to `dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// M_1..M_K (state rows padded to eight).
    m: Vec<Padded>,
    /// Per event of the mode (in the mode's order): its row's series and its guard's.
    events: Vec<(RowSeries, Option<RowSeries>)>,
}

fn padded<const C: usize>(m: &SMatrix<f64, NX, C>) -> Padded {
    let mut p = [Lanes([0.0; 8]); 9];
    for j in 0..C {
        for i in 0..NX {
            p[j].0[i] = m[(i, j)];
        }
    }
    p
}

/// Σ_j cols_j z_j, one fused multiply-add per column in column order.
#[inline(always)]
fn product(cols: &Padded, z: &[f64; 9]) -> Lanes<8> {
    let mut y = cols[0] * Lanes::splat(z[0]);
    for j in 1..9 {
        y = cols[j].fma(Lanes::splat(z[j]), y);
    }
    y
}

impl Flow {
    /// The series of `ż = Ā z` with the polynomials of `events`' rows and guards, if K ≤
    /// MAX_TERMS terms reproduce the exact step `e_dt` = top rows of Φ(dt) − I to [`TOLERANCE`] of
    /// each column's largest entry.
    pub fn new(abar: &Mat9, e_dt: &Top, dt: f64, events: &[Event]) -> Option<Flow> {
        let top: Top = abar.fixed_view::<NX, 9>(0, 0).into_owned();
        let a: SMatrix<f64, NX, NX> = abar.fixed_view::<NX, NX>(0, 0).into_owned();
        // M_k = Ā M_{k−1} / k (the input rows of Ā are zero), and Σ dtᵏ M_k column by column.
        let mut mk: Top = top;
        let mut dtk = dt;
        let mut sum = mk * dtk;
        let mut m = vec![padded(&mk)];
        for k in 2..=MAX_TERMS {
            mk = a * mk * (1.0 / k as f64);
            dtk *= dt;
            sum += mk * dtk;
            m.push(padded(&mk));
            let close = (0..9).all(|j| {
                let scale = e_dt.column(j).amax();
                (sum.column(j) - e_dt.column(j)).amax() <= TOLERANCE * scale
            });
            if close {
                let events = events
                    .iter()
                    .map(|ev| {
                        let guard = ev.guard.as_ref().map(|g| RowSeries::new(g, &m));
                        (RowSeries::new(&ev.row, &m), guard)
                    })
                    .collect();
                return Some(Flow { m, events });
            }
        }
        None
    }

    /// Terms used (K).
    pub fn terms(&self) -> usize {
        self.m.len()
    }

    /// The row and guard series of the mode's event `i`.
    pub fn event(&self, i: usize) -> Option<&(RowSeries, Option<RowSeries>)> {
        self.events.get(i)
    }

    /// The state at τ from the augmented start z₀ = (x₀, w, 1): x₀ + τ(u_1 + τ(u_2 + …)) with
    /// u_k = M_k z₀ (independent products, then one Horner chain), all states at once.
    #[inline(always)]
    pub fn state(&self, z0: &[f64; 9], tau: f64) -> State {
        let t = Lanes::splat(tau);
        let Some((last, rest)) = self.m.split_last() else {
            // No terms: Flow::new makes at least one, so this is never taken.
            return State::from_fn(|i, _| z0[i]);
        };
        let mut acc = product(last, z0);
        for mk in rest.iter().rev() {
            acc = acc.fma(t, product(mk, z0));
        }
        let x0 = Lanes(std::array::from_fn(|i| if i < NX { z0[i] } else { 0.0 }));
        // Kept whole: with only seven lanes read, the compiler splits every product into 4-,
        // 2- and 1-wide pieces (three instructions for one).
        let x = std::hint::black_box(acc.fma(t, x0));
        State::from_fn(|i, _| x.0[i])
    }

    /// The polynomial of an event function (its [`RowSeries`]) from the start z₀.
    #[inline(always)]
    pub fn poly(&self, series: &RowSeries, z0: &[f64; 9]) -> Poly {
        let mut p = Poly::EMPTY;
        self.poly_into(series, z0, &mut p);
        p
    }

    /// [`Flow::poly`] written into `p` (every coefficient): a caller comparing candidates
    /// keeps two and swaps which is which, where moving a polynomial would be a libc copy.
    #[inline(always)]
    pub fn poly_into(&self, series: &RowSeries, z0: &[f64; 9], p: &mut Poly) {
        p.c = [0.0; BLOCKS * 8];
        p.n = self.terms() + 1;
        for (b, block) in series.blocks.iter().enumerate() {
            p.c[8 * b..8 * b + 8].copy_from_slice(&product(block, z0).0);
        }
    }
}

/// A polynomial Σ c_k τᵏ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    c: [f64; BLOCKS * 8],
    n: usize,
}

impl Poly {
    /// A placeholder for [`Flow::poly_into`] to fill: all bytes zero (no terms), so that
    /// making one is a few register stores, not a copy from a constant.
    pub(crate) const EMPTY: Poly = Poly {
        c: [0.0; BLOCKS * 8],
        n: 0,
    };

    /// From coefficients c_0, c_1, ... (at most MAX_TERMS + 1).
    #[cfg(test)]
    pub fn from_coefficients(c: &[f64]) -> Poly {
        let mut p = Poly {
            c: [0.0; BLOCKS * 8],
            n: c.len().clamp(1, MAX_TERMS + 1),
        };
        p.c[..p.n].copy_from_slice(&c[..p.n]);
        p
    }

    /// Value at τ (Horner, fused).
    #[inline(always)]
    pub fn value(&self, tau: f64) -> f64 {
        let mut v = self.c[self.n - 1];
        for k in (0..self.n - 1).rev() {
            v = v.mul_add(tau, self.c[k]);
        }
        v
    }

    /// Values at eight τ at once, each as [`Poly::value`] computes it.
    #[inline(always)]
    fn values(&self, tau: Lanes<SAMPLES>) -> Lanes<SAMPLES> {
        let mut v = Lanes::splat(self.c[self.n - 1]);
        for k in (0..self.n - 1).rev() {
            v = v.fma(tau, Lanes::splat(self.c[k]));
        }
        v
    }

    /// Value and derivative at τ (Horner, fused), and the value's rounding scale 2ε Σ |c_k|
    /// |τ|ᵏ: a value within it is zero to what the evaluation can resolve (the fused Horner's
    /// worst case is n/2 times that).
    #[inline(always)]
    pub fn eval(&self, tau: f64) -> (f64, f64, f64) {
        let (mut v, mut d) = (self.c[self.n - 1], 0.0f64);
        let (t, mut e) = (tau.abs(), self.c[self.n - 1].abs());
        for k in (0..self.n - 1).rev() {
            d = d.mul_add(tau, v);
            v = v.mul_add(tau, self.c[k]);
            e = e.mul_add(t, self.c[k].abs());
        }
        (v, d, e * (2.0 * f64::EPSILON))
    }

    /// The first τ in (0, h] where the function crosses from ≤ 0 to > 0, to rounding of τ:
    /// brackets by sampling, then Newton kept inside the bracket (bisection when it leaves).
    #[inline(always)]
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
    #[inline(always)]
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
            let (g, d, slack) = self.eval(tau);
            if g.abs() <= slack {
                // On the surface to rounding: Newton's last correction (below the rounding
                // scale over the slope) is its fixed point. Iterating on would chase rounding
                // noise until the bracket closes to a few ulp.
                let last = tau - g / d;
                if d > 0.0 && last > lo && last < hi {
                    tau = last;
                }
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
    fn newton_stops_on_the_surface_to_rounding() {
        // 32 τ² + τ/8 − (2⁻¹⁵ + 2⁻¹³) is exactly zero at τ = 2⁻¹⁰ (every coefficient and the
        // root dyadic), inside a 1 ms segment.
        let r = 2f64.powi(-10);
        let p = Poly::from_coefficients(&[-(2f64.powi(-15) + 2f64.powi(-13)), 0.125, 32.0]);
        assert_eq!(p.value(r), 0.0);
        let t = p.first_crossing(1e-3).expect("crossing");
        assert!((t - r).abs() <= 2.0 * f64::EPSILON * r, "τ = {t:e}");
        // Random rising quadratics in a 1 ms segment: the crossing is the root (by the
        // cancellation-free formula) to a few ulp of the segment.
        let mut rng = crate::xorshift::Xorshift(0x1234_5678_9abc_def1);
        let mut found = 0;
        for _ in 0..5000 {
            let c0 = -crate::xorshift::Xorshift::centred(rng.bits()).abs() * 6e-4;
            let c1 = crate::xorshift::Xorshift::centred(rng.bits()).abs() * 0.6;
            let c2 = crate::xorshift::Xorshift::centred(rng.bits()).abs() * 140.0;
            let root = 2.0 * -c0 / (c1 + (c1 * c1 - 4.0 * c2 * c0).sqrt());
            let got = Poly::from_coefficients(&[c0, c1, c2]).first_crossing(1e-3);
            if root < 0.999e-3 && root > 1e-6 {
                let t = got.expect("a root inside the segment is found");
                assert!(
                    (t - root).abs() <= 2.0 * f64::EPSILON * 1e-3,
                    "{t:e} against {root:e}"
                );
                found += 1;
            }
        }
        assert!(found > 1000, "{found}");
    }

    /// Every mode of the bench vehicle (class-E unilateral tyre, so that guarded events are
    /// among them) with its series and events, and random starts of many sizes.
    type ModeEvents = Vec<(Flow, Vec<Event>)>;

    fn modes_and_starts() -> (ModeEvents, Vec<[f64; 9]>, f64) {
        use hvrs_model::plant::Plant;
        use hvrs_model::{presets, Config};
        let mut raw = presets::preset("paper-bench").expect("preset");
        raw.set_str("tyre", "unilateral").expect("tyre");
        let cfg = Config::from_raw(&raw).expect("cfg");
        let plant = Plant::new(&cfg);
        let dt = cfg.sim.dt;
        let flows = plant
            .modes()
            .into_iter()
            .map(|mode| {
                let sys = plant.mode_system(mode, cfg.absorber.c_s());
                let e = crate::propagator::expm1(&sys.abar, dt);
                let top: Top = e.fixed_view::<NX, 9>(0, 0).into_owned();
                let flow = Flow::new(&sys.abar, &top, dt, &sys.events).expect("series converges");
                (flow, sys.events.clone())
            })
            .collect();
        let mut rng = crate::xorshift::Xorshift(0x9e37_79b9_7f4a_7c15);
        let starts = (0..400)
            .map(|n| {
                let mut z = [0.0; 9];
                let scale = 10f64.powi(n % 5 - 4);
                for v in &mut z[..8] {
                    *v = crate::xorshift::Xorshift::centred(rng.bits()) * scale;
                }
                z[8] = 1.0;
                z
            })
            .collect();
        (flows, starts, dt)
    }

    /// Each event row's and guard's polynomial is r·z(τ) of the state the series gives, to
    /// rounding of the terms: a coefficient built from a wrong M_k or a dropped input column
    /// would be off by far more.
    #[test]
    fn an_event_polynomial_is_its_row_along_the_series_state() {
        let (flows, starts, dt) = modes_and_starts();
        let mut guards = 0;
        for (flow, events) in &flows {
            for z in &starts {
                for (i, ev) in events.iter().enumerate() {
                    let (row, guard) = flow.event(i).expect("series of the event");
                    let mut pairs = vec![(ev.row, flow.poly(row, z))];
                    if let (Some(g), Some(gs)) = (ev.guard, guard) {
                        pairs.push((g, flow.poly(gs, z)));
                        guards += 1;
                    }
                    for (r, poly) in pairs {
                        for tau in [0.0, 0.3 * dt, dt] {
                            let x = flow.state(z, tau);
                            let mut want = r[7] * z[7] + r[8];
                            let mut scale = (r[7] * z[7]).abs() + r[8].abs();
                            for i in 0..NX {
                                want += r[i] * x[i];
                                scale += (r[i] * x[i]).abs() + (r[i] * z[i]).abs();
                            }
                            let got = poly.value(tau);
                            assert!(
                                (got - want).abs() <= 1e-12 * scale,
                                "τ = {tau}: {got:e} against {want:e} (scale {scale:e})"
                            );
                        }
                    }
                }
            }
        }
        assert!(guards > 0, "no guarded event among the modes");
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
            let flow = Flow::new(&sys.abar, &top, dt, &sys.events).expect("series converges");
            assert!(flow.terms() <= 14, "{mode:?}: {} terms", flow.terms());
            let z = [0.01, -0.004, 0.002, 0.3, -0.5, 0.8, 0.001, 0.2, 1.0];
            let z0 = crate::propagator::Z::from_column_slice(&z);
            for frac in [0.125, 0.37, 1.0] {
                let tau = dt * frac;
                let exact = crate::propagator::expm1(&sys.abar, tau) * z0;
                let want: State = z0.fixed_rows::<NX>(0) + exact.fixed_rows::<NX>(0);
                let got = flow.state(&z, tau);
                assert!(
                    (got - want).amax() <= 1e-13 * want.amax(),
                    "{mode:?} τ = {tau}: {got} vs {want}"
                );
            }
            let _ = Mode::Free;
        }
    }
}
