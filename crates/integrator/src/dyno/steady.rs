//! The rig without backlash: the drive is rigid, the system linear, and its settled cycle the
//! phasor solution. Without HVRS the inertia follows x_l; with HVRS node and inertia move as
//! one mass M = m_h + m_r: (k_h − Mω² + iω(c_h + c_s)) X = (k_h + iωc_h) A.

use nalgebra::Complex;

use super::{samples_per_cycle, DynoLoop, DynoSpec};

/// The inertia's displacement phasor X, m: x_g(t) = Im(X e^{iωt}).
pub(super) fn phasor(sp: &DynoSpec) -> Complex<f64> {
    let w = std::f64::consts::TAU * sp.frequency;
    let i = Complex::new(0.0, 1.0);
    match sp.hvrs {
        None => Complex::new(sp.amplitude, 0.0),
        Some((m_h, k_h, c_h)) => {
            let drive = (k_h + i * w * c_h) * sp.amplitude;
            drive / (k_h - (m_h + sp.m_r) * w * w + i * w * (c_h + sp.c_s))
        }
    }
}

/// The settled cycle, sampled on the grid a backlash run records.
pub(super) fn run(sp: &DynoSpec) -> DynoLoop {
    let w = std::f64::consts::TAU * sp.frequency;
    let i = Complex::new(0.0, 1.0);
    let x = phasor(sp);
    // F = c_s ẋ_g + m_r ẍ_g and its inertial part, as phasors.
    let force = (i * w * sp.c_s - w * w * sp.m_r) * x;
    let inertial = -w * w * sp.m_r * x;
    let n = samples_per_cycle(sp);
    let h = 1.0 / sp.frequency / n as f64;
    let first = n * sp.settle_cycles as usize;
    let mut out = DynoLoop::default();
    for k in first..=first + n {
        let t = k as f64 * h;
        let turn = Complex::from_polar(1.0, w * t);
        out.push(t, sp, (force * turn).im, (inertial * turn).im);
    }
    out.peak_force = force.norm();
    out.peak_inertial = inertial.norm();
    out.cycles = 0;
    out
}
