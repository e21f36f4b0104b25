//! Frequency responses relative to road velocity ż_r (SPEC §5, Eqs. 5–16 in matrix form):
//! `(−ω² M + jω C + K) X = (k_road + jω c_road) Z_r`, divided by jω Z_r. The stroke-limited
//! HVRS response weights the HVRS and traditional magnitudes with P(H) = min(1, M_h/S_h)
//! (Eqs. 17–24), M_h = M·L_h/L_s with M the peak deflection response of the traditional layout.

use std::f64::consts::PI;

use hvrs_model::config::{Config, Kind};
use hvrs_model::plant::{Mode, Plant};
use nalgebra::Complex;
use serde::Serialize;

use crate::complex_lu::{CLanes, ComplexLu};
use crate::error::SimError;

/// What a semi-active configuration is refused for ([`Config::check_linear`]).
const ANALYSIS: &str = "the frequency response";

/// Why a response takes no road and no run settings: said when one is given for it.
pub const USES_NO_RUN: &str =
    "a response relative to road velocity is the vehicle's alone: no road, time step or method";

/// True for the parameter sections a frequency response depends on (not the road's, not the
/// time stepping's).
pub fn uses_section(section: hvrs_model::params::Section) -> bool {
    use hvrs_model::params::Section;
    !matches!(section, Section::Road | Section::Sim)
}

/// Why a frequency response leaves out what [`beyond_linear`] flags.
pub const LINEAR_ONLY: &str = "a frequency response is the linear system's, the HVRS stroke limit through its stroke-limited equivalent: no end stops, no bump stops, no tyre lift-off";

/// True when value `v` of `p` (None: an axis over it) asks for a part a frequency response
/// leaves out: [`crate::lyapunov::beyond_free_linear`] but the stroke limit, which the
/// stroke-limited response reads.
pub fn beyond_linear(p: hvrs_model::params::Param, v: Option<&hvrs_model::raw::Value>) -> bool {
    p != hvrs_model::params::Param::LH && crate::lyapunov::beyond_free_linear(p, v)
}

/// Frequencies solved side by side by [`FreeSystem`]'s amplitudes.
const FREQ_LANES: usize = 8;

/// Response channels, in output order, with units of |H| (per m/s of road velocity).
pub const CHANNELS: [(&str, &str); 8] = [
    ("body_acc", "1/s"),
    ("body_acc_wk", "1/s"),
    ("rel_dynamic_load", "s/m"),
    ("suspension_deflection", "s"),
    ("damper_velocity", "–"),
    ("inertial_force", "N·s/m"),
    ("hvrs_velocity", "–"),
    ("hvrs_deflection", "s"),
];

/// |H| of every channel on a frequency grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Response {
    /// Frequencies, Hz.
    pub freq: Vec<f64>,
    /// One magnitude vector per entry of [`CHANNELS`].
    pub mag: Vec<Vec<f64>>,
}

/// Highest frequency a response is computed at, Hz (beyond it the mass terms swamp the rest
/// and the numbers mean nothing).
pub const MAX_FREQUENCY: f64 = 1e6;

/// Checks a frequency grid: every entry finite, > 0 and at most [`MAX_FREQUENCY`].
pub fn check_grid(freq: &[f64]) -> Result<(), String> {
    if freq.is_empty() {
        return Err("no frequencies given".into());
    }
    match freq
        .iter()
        .position(|f| !(f.is_finite() && *f > 0.0 && *f <= MAX_FREQUENCY))
    {
        Some(i) => Err(format!(
            "frequency {} = {} Hz is out of range: every frequency must be in (0, {}] Hz",
            i,
            hvrs_model::fmt::num(freq[i]),
            hvrs_model::fmt::num(MAX_FREQUENCY)
        )),
        None => Ok(()),
    }
}

impl Response {
    /// The first frequency (Hz) where some channel is not finite (a singular system), if any.
    pub fn first_non_finite(&self) -> Option<f64> {
        (0..self.freq.len())
            .find(|&k| self.mag.iter().any(|m| !m[k].is_finite()))
            .map(|k| self.freq[k])
    }

    /// The magnitudes of a channel by name.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        CHANNELS
            .iter()
            .position(|(n, _)| *n == name)
            .map(|i| self.mag[i].as_slice())
    }
}

/// A log-spaced grid of `n` frequencies from `f0` to `f1`, Hz.
pub fn log_grid(f0: f64, f1: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| match k {
            0 => f0,
            _ if k == n - 1 => f1,
            _ => f0 * (f1 / f0).powf(k as f64 / (n - 1) as f64),
        })
        .collect()
}

fn c(v: f64) -> Complex<f64> {
    Complex::new(v, 0.0)
}

/// The free (unlimited, passive) linear system of a configuration in the frequency domain:
/// what every response channel is computed from.
#[derive(Debug, Clone, PartialEq)]
struct FreeSystem {
    form: hvrs_model::plant::MatrixForm,
    /// Static wheel load G_j, N.
    g_j: f64,
    /// Tyre stiffness (N/m) and damping (N·s/m).
    k_u: f64,
    c_u: f64,
    /// Inertance, kg.
    m_r: f64,
    hvrs: bool,
    /// Share of the inertance acting between wheel and body (HVRS only).
    alpha: f64,
    /// The damper's lower end (index into the amplitudes).
    lower: usize,
}

impl FreeSystem {
    fn new(cfg: &Config) -> FreeSystem {
        let plant = Plant::new(cfg);
        let hvrs = cfg.kind == Kind::Hvrs;
        FreeSystem {
            form: plant.matrix_form(Mode::Free, cfg.absorber.c_s()),
            g_j: cfg.vehicle.static_wheel_load(),
            k_u: cfg.vehicle.k_u,
            c_u: cfg.vehicle.c_u,
            m_r: cfg.absorber.m_r,
            hvrs,
            alpha: if hvrs { cfg.hvrs.inertance_split } else { 0.0 },
            lower: plant.damper_lower_end(),
        }
    }

    /// jω and the amplitudes (x_s, x_h or x_u, x_u) per unit road displacement at each
    /// frequency of `freq` (Hz); a singular system (no response defined) gives NaN, never a
    /// silent zero.
    fn amplitudes(&self, freq: &[f64]) -> Vec<(Complex<f64>, [Complex<f64>; 3])> {
        amplitudes_dispatched(&self.form, freq)
    }

    /// x_h of the amplitudes: the HVRS node, or the wheel without one.
    fn node(&self, x: &[Complex<f64>; 3]) -> Complex<f64> {
        if self.hvrs {
            x[1]
        } else {
            x[2]
        }
    }

    /// |z̈_s/ż_r| (1/s) at each frequency of `freq` (Hz), with |(z_s − z_u)/ż_r| (s) and
    /// |s_h/ż_r| (s) of the HVRS (zero without one) where `wanted` asks for them (NaN
    /// otherwise: each costs a division and a hypot per frequency), as [`response`] computes
    /// them.
    fn body_acc_and(&self, freq: &[f64], wanted: Wanted) -> Vec<(f64, f64, f64)> {
        self.amplitudes(freq)
            .iter()
            .map(|(jw, x)| {
                let (xs, xu, xh) = (x[0], x[2], self.node(x));
                let per_v = |v: Complex<f64>| v / jw;
                let acc = per_v(jw * jw * xs).norm();
                let deflection = if wanted.deflection {
                    per_v(xs - xu).norm()
                } else {
                    f64::NAN
                };
                let stroke = match (wanted.stroke, self.hvrs) {
                    (false, _) => f64::NAN,
                    (true, true) => per_v(xh - xu).norm(),
                    (true, false) => 0.0,
                };
                (acc, deflection, stroke)
            })
            .collect()
    }
}

/// The channels beside |z̈_s/ż_r| that [`FreeSystem::body_acc_and`] computes.
#[derive(Debug, Clone, Copy)]
struct Wanted {
    deflection: bool,
    stroke: bool,
}

crate::simd_dispatch! {
    fn amplitudes_dispatched(form: &hvrs_model::plant::MatrixForm, freq: &[f64]) -> Vec<(Complex<f64>, [Complex<f64>; 3])> => amplitudes_lanes
}

/// [`FreeSystem::amplitudes`] with [`FREQ_LANES`] frequencies solved side by side, compiled
/// per instruction set (each lane has nalgebra's bits, so every instruction set gives them).
#[inline(always)]
fn amplitudes_lanes(
    form: &hvrs_model::plant::MatrixForm,
    freq: &[f64],
) -> Vec<(Complex<f64>, [Complex<f64>; 3])> {
    type L = CLanes<FREQ_LANES>;
    let mut out = Vec::with_capacity(freq.len());
    for chunk in freq.chunks(FREQ_LANES) {
        // The last chunk's spare lanes repeat its last frequency.
        let jw = L::from_fn(|l| Complex::new(0.0, 2.0 * PI * chunk[l.min(chunk.len() - 1)]));
        let jw2 = jw.mul(jw);
        // A function, not a closure, so that it is inlined into this instruction set's copy.
        #[inline(always)]
        fn entry(jw: L, jw2: L, m: f64, c_: f64, k: f64) -> L {
            L::splat(c(m))
                .mul(jw2)
                .add(L::splat(c(c_)).mul(jw))
                .add(L::splat(c(k)))
        }
        let lu = ComplexLu::<3, FREQ_LANES>::new(
            #[inline(always)]
            |r, j| entry(jw, jw2, form.m[(r, j)], form.c[(r, j)], form.k[(r, j)]),
        );
        let rhs: [L; 3] = std::array::from_fn(|r| {
            L::splat(c(form.k_road[r])).add(L::splat(c(form.c_road[r])).mul(jw))
        });
        let x = lu.solve(&rhs);
        for l in 0..chunk.len() {
            let nan = Complex::new(f64::NAN, f64::NAN);
            out.push((jw.lane(l), lu.lane_of(&x, l).unwrap_or([nan; 3])));
        }
    }
    out
}

/// Responses of the free (unlimited, passive) linear system of a configuration; a semi-active
/// law is refused (it switches the damping, so there is no such linear system).
pub fn response(cfg: &Config, freq: &[f64]) -> Result<Response, SimError> {
    cfg.check_linear(ANALYSIS)?;
    let sys = FreeSystem::new(cfg);
    let (g_j, k_u, c_u, m_r, alpha, hvrs) =
        (sys.g_j, sys.k_u, sys.c_u, sys.m_r, sys.alpha, sys.hvrs);
    let mut mag = vec![Vec::with_capacity(freq.len()); CHANNELS.len()];
    for (jw, x) in sys.amplitudes(freq) {
        let xh = sys.node(&x);
        // Per unit road velocity: divide displacements by jω.
        let per_v = |v: Complex<f64>| v / jw;
        let (xs, xu) = (x[0], x[2]);
        let xl = x[sys.lower];
        let acc = per_v(jw * jw * xs);
        let vals = [
            acc,
            acc * hvrs_model::comfort::wk(jw),
            per_v((c(k_u) + jw * c_u) * (c(1.0) - xu)) / g_j,
            per_v(xs - xu),
            per_v(jw * (xl - xs)),
            per_v(jw * jw * ((xh - xs) * ((1.0 - alpha) * m_r) + (xu - xs) * (alpha * m_r))),
            if hvrs { per_v(jw * (xh - xu)) } else { c(0.0) },
            if hvrs { per_v(xh - xu) } else { c(0.0) },
        ];
        for (m, v) in mag.iter_mut().zip(vals) {
            m.push(v.norm());
        }
    }
    Ok(Response {
        freq: freq.to_vec(),
        mag,
    })
}

/// The stroke-limited |z̈_s/ż_r| (1/s) alone, with the bits of [`stroke_limited`]'s
/// `body_acc` channel, for sweep rows: only the three channels it needs are computed, and
/// the traditional layout's (the same for every HVRS design of one vehicle) is kept per
/// thread for the next row. A semi-active law is refused, as by [`response`].
pub fn stroke_limited_body_acc(cfg: &Config, freq: &[f64], l_s: f64) -> Result<Vec<f64>, SimError> {
    cfg.check_linear(ANALYSIS)?;
    let free = FreeSystem::new(cfg);
    let limited = cfg.kind == Kind::Hvrs && cfg.hvrs.l_h.is_finite();
    let point = free.body_acc_and(
        freq,
        Wanted {
            deflection: false,
            stroke: limited,
        },
    );
    if !limited {
        return Ok(point.iter().map(|p| p.0).collect());
    }
    let mut trad_cfg = cfg.clone();
    trad_cfg.kind = Kind::Traditional;
    let trad = FreeSystem::new(&trad_cfg);
    Ok(TRADITIONAL.with_borrow_mut(|last| {
        let fresh = last
            .as_ref()
            .is_none_or(|(sys, f, _, _)| *sys != trad || f.as_slice() != freq);
        if fresh {
            let t = trad.body_acc_and(
                freq,
                Wanted {
                    deflection: true,
                    stroke: false,
                },
            );
            let m_peak = t.iter().map(|p| p.1).fold(0.0, f64::max);
            *last = Some((trad, freq.to_vec(), t.iter().map(|p| p.0).collect(), m_peak));
        }
        let Some((_, _, t_acc, m_peak)) = last.as_ref() else {
            return Vec::new();
        };
        let m_h = m_peak * cfg.hvrs.l_h / l_s;
        point
            .iter()
            .zip(t_acc)
            .map(|(&(h, _, s), &t)| weighted(h, t, p_h(s, m_h)))
            .collect()
    }))
}

/// P(H), the probability that the HVRS works (SPEC §5, Eqs. 17–24): min(1, M_h/S_h), for
/// its stroke response S_h and the limit M_h.
fn p_h(s_h: f64, m_h: f64) -> f64 {
    if s_h <= m_h {
        1.0
    } else {
        m_h / s_h
    }
}

/// A channel of the stroke-limited response (Eq. 24): the HVRS's while it works (P), the
/// traditional layout's otherwise.
fn weighted(hvrs: f64, traditional: f64, p: f64) -> f64 {
    hvrs * p + traditional * (1.0 - p)
}

/// One traditional system per thread with its body acceleration response and peak deflection
/// response on a grid: the sweep's rows of one vehicle all share it.
type TraditionalCache = Option<(FreeSystem, Vec<f64>, Vec<f64>, f64)>;

thread_local! {
    static TRADITIONAL: std::cell::RefCell<TraditionalCache> = const { std::cell::RefCell::new(None) };
}

/// Stroke-limited HVRS responses (Eqs. 17–24) with suspension stroke `l_s` (m): the HVRS works
/// with probability P(H) = min(1, M_h/S_h); the rest of the time the traditional layout acts.
/// Returns the weighted response and P(H) per frequency; a semi-active law is refused, as by
/// [`response`].
pub fn stroke_limited(
    cfg: &Config,
    freq: &[f64],
    l_s: f64,
) -> Result<(Response, Vec<f64>), SimError> {
    let free = response(cfg, freq)?;
    if cfg.kind != Kind::Hvrs || cfg.hvrs.l_h.is_infinite() {
        return Ok((free, vec![1.0; freq.len()]));
    }
    let mut trad_cfg = cfg.clone();
    trad_cfg.kind = Kind::Traditional;
    let trad = response(&trad_cfg, freq)?;
    let at = |name: &str| CHANNELS.iter().position(|(n, _)| *n == name).unwrap_or(0);
    let m_peak = trad.mag[at("suspension_deflection")]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let m_h = m_peak * cfg.hvrs.l_h / l_s;
    let s_h = &free.mag[at("hvrs_deflection")];
    let first_hvrs = at("hvrs_velocity");
    let p: Vec<f64> = s_h.iter().map(|&s| p_h(s, m_h)).collect();
    let mag = free
        .mag
        .iter()
        .zip(&trad.mag)
        .enumerate()
        .map(|(ch, (h, t))| {
            h.iter()
                .zip(t)
                .zip(&p)
                // Eq. 24: the HVRS channels exist only while the HVRS works.
                .map(|((h, t), p)| {
                    if ch >= first_hvrs {
                        h * p
                    } else {
                        weighted(*h, *t, *p)
                    }
                })
                .collect()
        })
        .collect();
    Ok((
        Response {
            freq: freq.to_vec(),
            mag,
        },
        p,
    ))
}

/// Local maxima of a magnitude curve: (frequency, value), in frequency order.
pub fn peaks(freq: &[f64], mag: &[f64]) -> Vec<(f64, f64)> {
    (1..mag.len().saturating_sub(1))
        .filter(|&i| mag[i] > mag[i - 1] && mag[i] >= mag[i + 1])
        .map(|i| {
            // Parabolic refinement in log-frequency.
            let (y0, y1, y2) = (mag[i - 1], mag[i], mag[i + 1]);
            let den = y0 - 2.0 * y1 + y2;
            let d = if den != 0.0 {
                0.5 * (y0 - y2) / den
            } else {
                0.0
            };
            let lf = freq[i].ln() + d * (freq[i + 1].ln() - freq[i - 1].ln()) / 2.0;
            (lf.exp(), y1 - 0.25 * (y0 - y2) * d)
        })
        .collect()
}

/// Relative difference of two responses below which its sign is rounding: |H| is computed to
/// a few ulp (two runs 1 ulp of k_h apart differ by 2e-15 relative), so a smaller difference
/// says nothing about which curve is above.
pub const CROSSING_FLOOR: f64 = 1e-12;

/// Frequencies where two curves on the same grid cross (log-linear interpolation between
/// neighbouring points). Where they agree to [`CROSSING_FLOOR`] their order is rounding: a
/// change of sign across such points is not located, and neither is any later crossing (they
/// would be numbered wrongly), so the list stops there; two curves equal to rounding (a
/// configuration a hair from the reference) have none.
pub fn crossings(freq: &[f64], a: &[f64], b: &[f64]) -> Vec<f64> {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let determined = |i: usize| d[i].abs() > CROSSING_FLOOR * a[i].abs().max(b[i].abs());
    let mut out = Vec::new();
    let mut last: Option<usize> = None;
    for i in (0..d.len()).filter(|&i| determined(i)) {
        if let Some(j) = last {
            if d[j].signum() != d[i].signum() {
                if j + 1 != i {
                    break;
                }
                let t = d[j] / (d[j] - d[i]);
                out.push((freq[j].ln() + t * (freq[i].ln() - freq[j].ln())).exp());
            }
        }
        last = Some(i);
    }
    out
}
