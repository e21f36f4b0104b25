//! The damper test rig of Section 5.4: upper end fixed on a load cell, a sinusoidal displacement
//! x_l = A sin ωt at the lower end. Without HVRS the absorber (c_s ∥ m_r) is driven directly; with
//! HVRS through the node (m_h, k_h ∥ c_h). An optional dead band δ in the rack and pinion (gear
//! backlash) lets the inertia m_r separate from its driver: a stiff, damped contact closes it,
//! and the force oscillation the paper shows appears. RK4 at a small fixed step.

use std::f64::consts::PI;

/// Rig and absorber parameters, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynoSpec {
    /// Damping c_s, N·s/m.
    pub c_s: f64,
    /// Equivalent inertial mass m_r, kg.
    pub m_r: f64,
    /// HVRS node mass, stiffness, damping (None: without HVRS).
    pub hvrs: Option<(f64, f64, f64)>,
    /// Amplitude, m.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Total dead band of the rack and pinion, m (0: none).
    pub backlash: f64,
    /// Contact stiffness closing the dead band, N/m.
    pub contact_stiffness: f64,
    /// Time step, s.
    pub dt: f64,
    /// Cycles run before the recorded one.
    pub settle_cycles: u32,
}

/// One recorded cycle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynoLoop {
    /// Time, s.
    pub t: Vec<f64>,
    /// Lower-end displacement, m.
    pub displacement: Vec<f64>,
    /// Lower-end velocity, m/s.
    pub velocity: Vec<f64>,
    /// Force on the load cell, N.
    pub force: Vec<f64>,
    /// Inertial part m_r ẍ_g, N.
    pub inertial_force: Vec<f64>,
}

impl DynoLoop {
    /// Peak |inertial force| over the cycle, N.
    pub fn peak_inertial(&self) -> f64 {
        peak(&self.inertial_force)
    }
    /// Peak |force|, N.
    pub fn peak_force(&self) -> f64 {
        peak(&self.force)
    }
}

/// max |v|, NaN if any value is NaN (a failed run must not look like zero force).
fn peak(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| {
        if x.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(x.abs())
        }
    })
}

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
    let c_contact = 2.0 * 0.3 * (sp.contact_stiffness * contact_mass(sp)).sqrt();
    let f_c = if pen != 0.0 {
        sp.contact_stiffness * pen + c_contact * (vp - s[1])
    } else {
        0.0
    };
    let a_g = (f_c - sp.c_s * s[1]) / sp.m_r.max(1e-9);
    let mut d = [s[1], a_g, 0.0, 0.0];
    if let Some((m_h, k_h, c_h)) = sp.hvrs {
        d[2] = s[3];
        d[3] = (k_h * (xl - s[2]) + c_h * (vl - s[3]) - f_c) / m_h;
    }
    (d, f_c, sp.m_r * a_g)
}

/// Reduced mass of the two bodies the dead-band contact joins (the node, or the rig's ram), kg.
fn contact_mass(sp: &DynoSpec) -> f64 {
    let m_r = sp.m_r.max(1e-9);
    match sp.hvrs {
        Some((m_h, _, _)) => m_r * m_h / (m_r + m_h),
        None => m_r,
    }
}

/// Runs the rig and returns the last cycle. The step is capped by the contact's own frequency
/// (ω dt ≤ 0.2), so a stiff dead band stays well inside RK4's stability region; a non-finite
/// result shows as NaN peaks.
pub fn run(sp: &DynoSpec) -> DynoLoop {
    let period = 1.0 / sp.frequency;
    let mut dt = sp.dt;
    if sp.backlash > 0.0 || sp.hvrs.is_some() {
        dt = dt.min(0.2 / (sp.contact_stiffness / contact_mass(sp)).sqrt());
    }
    let n_cycle = (period / dt).round().max(8.0) as usize;
    let h = period / n_cycle as f64;
    let w = 2.0 * PI * sp.frequency;
    // Start on the drive's path with the inertia centred in its dead band.
    let v0 = sp.amplitude * w;
    let mut s: S = [0.0, v0, 0.0, v0];
    let mut out = DynoLoop::default();
    let total = n_cycle * (sp.settle_cycles as usize + 1);
    for k in 0..=total {
        let t = k as f64 * h;
        if k >= total - n_cycle {
            let (_, f, fr) = accel(sp, t, &s);
            out.t.push(t);
            out.displacement.push(sp.amplitude * (w * t).sin());
            out.velocity.push(sp.amplitude * w * (w * t).cos());
            out.force.push(f);
            out.inertial_force.push(fr);
        }
        if k == total {
            break;
        }
        let add = |a: &S, b: &S, f: f64| -> S { std::array::from_fn(|i| a[i] + f * b[i]) };
        let k1 = accel(sp, t, &s).0;
        let k2 = accel(sp, t + h / 2.0, &add(&s, &k1, h / 2.0)).0;
        let k3 = accel(sp, t + h / 2.0, &add(&s, &k2, h / 2.0)).0;
        let k4 = accel(sp, t + h, &add(&s, &k3, h)).0;
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    out
}
