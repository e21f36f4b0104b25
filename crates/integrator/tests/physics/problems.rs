//! Test problems that carry their reference solution (after diffsol's `test_models`): a
//! configuration together with what theory says it must give.

use hvrs_model::config::Config;
use nalgebra::Complex;

use crate::common::cfg;

/// The textbook quarter car: no inerter, no HVRS node, no tyre damping, c_s given directly,
/// with its closed-form transmissibility Z_s/Z_r =
/// k_u (cs + k) / [(m_s s² + cs + k)(m_u s² + cs + k + k_u) − (cs + k)²].
pub struct ClassicQuarterCar {
    /// The configuration (paper-bench vehicle, traditional layout).
    pub config: Config,
    m_s: f64,
    m_u: f64,
    k_s: f64,
    k_u: f64,
    c_s: f64,
}

impl ClassicQuarterCar {
    /// The paper-bench vehicle with c_s = 1500 N·s/m, plus `sets` (road, time).
    pub fn new(sets: &[(&str, &str)]) -> Self {
        let mut all = vec![("m_r", "0"), ("c_u", "0"), ("c_s", "1500")];
        all.extend_from_slice(sets);
        let config = cfg("paper-bench-traditional", &all);
        let v = config.vehicle;
        ClassicQuarterCar {
            m_s: v.m_s,
            m_u: v.m_u,
            k_s: v.k_s,
            k_u: v.k_u,
            c_s: config.absorber.c_s(),
            config,
        }
    }

    /// The damping coefficient, N·s/m.
    pub fn c_s(&self) -> f64 {
        self.c_s
    }

    /// Z_s/Z_r at frequency f (Hz), closed form.
    pub fn transmissibility(&self, f: f64) -> Complex<f64> {
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
        let (ms, mu, ks, ku, cs) = (self.m_s, self.m_u, self.k_s, self.k_u, self.c_s);
        ku * (cs * s + ks)
            / ((ms * s * s + cs * s + ks) * (mu * s * s + cs * s + ks + ku)
                - (cs * s + ks) * (cs * s + ks))
    }
}

/// A preset with overrides and the modal frequencies SPEC §3 gives for it, Hz.
pub struct PaperModes {
    /// Preset.
    pub preset: &'static str,
    /// Overrides.
    pub sets: &'static [(&'static str, &'static str)],
    /// Damped modal frequencies, Hz, ascending.
    pub hz: &'static [f64],
}

/// The modal frequencies SPEC §3 gives for the Table 5 set.
pub fn paper_modes() -> [PaperModes; 2] {
    [
        PaperModes {
            preset: "paper-bench-traditional",
            sets: &[],
            hz: &[1.13, 7.23],
        },
        PaperModes {
            preset: "paper-bench",
            sets: &[("l_h", "inf")],
            hz: &[1.21, 3.32, 11.6],
        },
    ]
}
