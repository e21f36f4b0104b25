//! The rig with a dead band in the rack and pinion: the inertia m_r separates from its driver
//! (the lower end, or the HVRS node) and a stiff contact, damped at ζ = 0.3, closes the gap.
//! RK4 at a step that resolves every rate the configuration sets, refused when a mass is so
//! light that a cycle would take more than [`MAX_STEPS_PER_CYCLE`] steps.

use std::f64::consts::PI;

use super::{
    samples_per_cycle, DynoError, DynoLoop, DynoSpec, MAX_CYCLES, MAX_STEPS_PER_CYCLE,
    MAX_TOTAL_STEPS,
};

/// Largest ω·h for an oscillation, and rate·h for a decay, per RK4 step (well inside RK4's
/// stability region, |hλ| ≤ 2.78, and accurate to a fraction of a per cent over a period).
const OSC_STEP: f64 = 0.2;
const DECAY_STEP: f64 = 0.5;

/// Contact damping ratio.
const ZETA: f64 = 0.3;

/// State: (x_g, v_g, x_h, v_h): the inertia's rack coordinate and the node (unused without HVRS).
type S = [f64; 4];

fn accel(sp: &DynoSpec, t: f64, s: &S) -> (S, f64, f64) {
    let w = 2.0 * PI * sp.frequency;
    let (xl, vl) = (
        sp.amplitude * (w * t).sin(),
        sp.amplitude * w * (w * t).cos(),
    );
    let (p, vp) = match sp.hvrs {
        Some(_) => (s[2], s[3]),
        None => (xl, vl),
    };
    // Contact through the dead band: force pushing the inertia along +x.
    let e = p - s[0];
    let half = 0.5 * sp.backlash;
    let pen = if e > half {
        e - half
    } else if e < -half {
        e + half
    } else {
        0.0
    };
    let c_contact = 2.0 * ZETA * (sp.contact_stiffness * contact_mass(sp)).sqrt();
    let f_c = if pen != 0.0 {
        sp.contact_stiffness * pen + c_contact * (vp - s[1])
    } else {
        0.0
    };
    let a_g = (f_c - sp.c_s * s[1]) / sp.m_r;
    let mut d = [s[1], a_g, 0.0, 0.0];
    if let Some((m_h, k_h, c_h)) = sp.hvrs {
        d[2] = s[3];
        d[3] = (k_h * (xl - s[2]) + c_h * (vl - s[3]) - f_c) / m_h;
    }
    (d, f_c, sp.m_r * a_g)
}

/// Reduced mass of the two bodies the dead-band contact joins (the node, or the rig's ram), kg.
fn contact_mass(sp: &DynoSpec) -> f64 {
    match sp.hvrs {
        Some((m_h, _, _)) if m_h + sp.m_r > 0.0 => sp.m_r * m_h / (sp.m_r + m_h),
        Some(_) => 0.0,
        None => sp.m_r,
    }
}

/// One fast motion of the rig: the step it allows, s, and the mass that sets it.
struct Rate {
    /// Longest step, s.
    step: f64,
    /// The mass, dotted as in a configuration.
    param: &'static str,
    /// Its value, kg.
    value: f64,
    /// The lightest value that allows `min_step`, kg.
    min: f64,
    /// The motion, in words.
    why: String,
}

/// Every fast motion of a configuration, for a step no shorter than `min_step`.
fn rates(sp: &DynoSpec, min_step: f64) -> Vec<Rate> {
    let num = hvrs_model::fmt::num;
    let hz = |omega: f64| omega / (2.0 * PI);
    let mut out = Vec::new();
    let mu = contact_mass(sp);
    let k_c = sp.contact_stiffness;
    let omega_c = (k_c / mu).sqrt();
    // The lightest reduced mass that allows min_step, and the mass to raise: the lighter one.
    let mu_min = k_c * (min_step / OSC_STEP).powi(2);
    let (param, value, min) = match sp.hvrs {
        None => ("absorber.m_r", sp.m_r, mu_min),
        Some((m_h, _, _)) => {
            let (lp, lv, heavy) = if sp.m_r <= m_h {
                ("absorber.m_r", sp.m_r, m_h)
            } else {
                ("hvrs.m_h", m_h, sp.m_r)
            };
            // μ = L·H/(L + H) ≥ μ_min; when H alone is too light, both must be 2 μ_min.
            let min = if heavy > mu_min {
                mu_min * heavy / (heavy - mu_min)
            } else {
                2.0 * mu_min
            };
            (lp, lv, min)
        }
    };
    out.push(Rate {
        step: OSC_STEP / omega_c,
        param,
        value,
        min,
        why: format!(
            "the gear contact ({} N/m) rings at {:.4e} Hz",
            num(k_c),
            hz(omega_c)
        ),
    });
    if sp.c_s > 0.0 {
        out.push(Rate {
            step: DECAY_STEP * sp.m_r / sp.c_s,
            param: "absorber.m_r",
            value: sp.m_r,
            min: sp.c_s * min_step / DECAY_STEP,
            why: format!(
                "c_s = {} N·s/m moves it in m_r/c_s = {:.4e} s",
                hvrs_model::fmt::significant(sp.c_s, 5),
                sp.m_r / sp.c_s
            ),
        });
    }
    if let Some((m_h, k_h, c_h)) = sp.hvrs {
        let omega_h = (k_h / m_h).sqrt();
        out.push(Rate {
            step: OSC_STEP / omega_h,
            param: "hvrs.m_h",
            value: m_h,
            min: k_h * (min_step / OSC_STEP).powi(2),
            why: format!(
                "the HVRS spring k_h = {} N/m rings at {:.4e} Hz",
                num(k_h),
                hz(omega_h)
            ),
        });
        if c_h > 0.0 {
            out.push(Rate {
                step: DECAY_STEP * m_h / c_h,
                param: "hvrs.m_h",
                value: m_h,
                min: c_h * min_step / DECAY_STEP,
                why: format!(
                    "c_h = {} N·s/m moves the node in m_h/c_h = {:.4e} s",
                    num(c_h),
                    m_h / c_h
                ),
            });
        }
    }
    out
}

/// The RK4 step count per recorded interval (`stride`), refusing a mass too light for any.
pub(super) fn plan(sp: &DynoSpec) -> Result<usize, DynoError> {
    let period = 1.0 / sp.frequency;
    let n = samples_per_cycle(sp);
    let min_step = period / MAX_STEPS_PER_CYCLE;
    let rates = rates(sp, min_step);
    // The fastest motion sets the step; a NaN step (a zero mass) counts as the fastest.
    let fastest = rates.iter().min_by(|a, b| {
        let key = |r: &Rate| if r.step.is_nan() { 0.0 } else { r.step };
        key(a).total_cmp(&key(b))
    });
    let mut step = period / n as f64;
    if let Some(r) = fastest {
        if r.step.is_nan() || r.step < min_step {
            // The lightest value of that mass that every one of its motions allows.
            let min = rates
                .iter()
                .filter(|o| o.param == r.param)
                .fold(r.min, |m, o| m.max(o.min));
            return Err(DynoError::TooLight {
                param: r.param,
                value: r.value,
                min: hvrs_model::fmt::round_bound(min, 4, true),
                why: r.why.clone(),
                steps: period / r.step,
                frequency: sp.frequency,
            });
        }
        step = step.min(r.step);
    }
    // Each recorded interval is split into `stride` equal RK4 steps.
    Ok((period / n as f64 / step).ceil().max(1.0) as usize)
}

/// Runs the rig and returns the last cycle, recorded every `dt`, its peaks over every step.
pub(super) fn run(sp: &DynoSpec) -> Result<DynoLoop, DynoError> {
    let stride = plan(sp)?;
    let period = 1.0 / sp.frequency;
    let n = samples_per_cycle(sp);
    let per_cycle = n * stride;
    let h = period / per_cycle as f64;
    let w = 2.0 * PI * sp.frequency;
    // Start on the rigid drive's settled path, the inertia centred in its dead band.
    let x = super::steady::phasor(sp);
    let (x0, v0) = (x.im, w * x.re);
    let mut s: S = [x0, v0, x0, v0];
    let max_cycles = ((MAX_TOTAL_STEPS / per_cycle as f64) as u32).min(MAX_CYCLES);
    if sp.settle_cycles >= max_cycles {
        return Err(DynoError::OutOfRange {
            field: "settle_cycles",
            value: sp.settle_cycles as f64,
            range: "the cycles settled before the recorded one must leave it within the run's 4e7 steps and 2000 cycles",
        });
    }
    let scale = [
        sp.amplitude,
        sp.amplitude * w,
        sp.amplitude,
        sp.amplitude * w,
    ];
    let mut out = DynoLoop::default();
    let mut change = f64::INFINITY;
    for cycle in 0..max_cycles {
        let record = cycle >= sp.settle_cycles;
        if record {
            out = DynoLoop::default();
        }
        let start = s;
        for j in 0..=per_cycle {
            let t = (cycle as usize * per_cycle + j) as f64 * h;
            if record {
                let (_, f, fr) = accel(sp, t, &s);
                out.see(f, fr);
                if j % stride == 0 {
                    out.push(t, sp, f, fr);
                }
            }
            if j == per_cycle {
                break;
            }
            s = rk4(sp, t, h, &s);
            if !s.iter().all(|v| v.is_finite()) {
                return Err(DynoError::NotFinite { t: t + h });
            }
        }
        let dims = if sp.hvrs.is_some() { 4 } else { 2 };
        change = (0..dims)
            .map(|i| (s[i] - start[i]).abs() / scale[i])
            .fold(0.0, f64::max);
        if record && change <= SETTLED {
            out.cycles = cycle + 1;
            return Ok(out);
        }
    }
    Err(DynoError::NotSettled {
        cycles: max_cycles,
        frequency: sp.frequency,
        change,
    })
}

/// Largest change of the state over a cycle, relative to the drive's amplitude (and its
/// velocity amplitude), at which the cycle counts as repeating.
const SETTLED: f64 = 1e-9;

/// One classical RK4 step of length `h` from `t`.
fn rk4(sp: &DynoSpec, t: f64, h: f64, s: &S) -> S {
    let add = |a: &S, b: &S, f: f64| -> S { std::array::from_fn(|i| a[i] + f * b[i]) };
    let k1 = accel(sp, t, s).0;
    let k2 = accel(sp, t + h / 2.0, &add(s, &k1, h / 2.0)).0;
    let k3 = accel(sp, t + h / 2.0, &add(s, &k2, h / 2.0)).0;
    let k4 = accel(sp, t + h, &add(s, &k3, h)).0;
    std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}
