//! Semi-active control through the PWM duty of the load switch (SPEC §6, Eq. 27): the law gives a
//! wanted c_s, Eqs. 25–26 inverted give the duty, quantised to the PWM resolution and held for one
//! control period; c_min and c_max are the damping at the smallest and largest duty.

use crate::config::{Absorber, ControlLaw, ControlSpec};

/// A controller ready to map measured velocities to a duty level.
#[derive(Debug, Clone, Copy)]
pub struct Controller {
    spec: ControlSpec,
    absorber: Absorber,
    k_min: u32,
    k_max: u32,
    c_min: f64,
    c_max: f64,
}

impl Controller {
    /// Prepares the PWM range of a validated control spec.
    pub fn new(spec: ControlSpec, absorber: Absorber) -> Self {
        let n = spec.pwm_levels as f64;
        let k_min = (spec.duty_min * n - 1e-9).ceil().max(0.0) as u32;
        let k_max = ((spec.duty_max * n + 1e-9).floor() as u32)
            .min(spec.pwm_levels)
            .max(k_min);
        let c_min = absorber.c_s_at_duty(k_min as f64 / n);
        let c_max = absorber.c_s_at_duty(k_max as f64 / n);
        Controller {
            spec,
            absorber,
            k_min,
            k_max,
            c_min,
            c_max,
        }
    }

    /// True for any law but passive.
    pub fn is_active(&self) -> bool {
        self.spec.law != ControlLaw::Passive
    }

    /// Control period in steps.
    pub fn period_steps(&self) -> u32 {
        self.spec.period_steps
    }

    /// Smallest and largest damping the PWM range reaches, N·s/m.
    pub fn c_range(&self) -> (f64, f64) {
        (self.c_min, self.c_max)
    }

    /// Number of PWM levels (duty = k / levels).
    pub fn levels(&self) -> u32 {
        self.spec.pwm_levels
    }

    /// Duty of level k.
    pub fn duty(&self, k: u32) -> f64 {
        k as f64 / self.spec.pwm_levels as f64
    }

    /// Damping of level k, N·s/m.
    pub fn c_s(&self, k: u32) -> f64 {
        self.absorber.c_s_at_duty(self.duty(k))
    }

    /// The damping the law wants, before PWM limits (N·s/m), from the sprung-mass velocity and
    /// the velocity of the damper's lower end (HVRS node, or wheel without HVRS), m/s.
    pub fn wanted_c_s(&self, v_s: f64, v_lower: f64) -> f64 {
        let v_rel = v_s - v_lower;
        if v_rel == 0.0 {
            return self.c_min;
        }
        let s = &self.spec;
        let force = match s.law {
            ControlLaw::Passive => return self.absorber.c_s(),
            // Eq. 27: c_s = c_sky v_s / (v_s − v_h) when v_s (v_s − v_h) > 0, else c_min.
            ControlLaw::Skyhook => s.c_sky * v_s,
            ControlLaw::Groundhook => -s.c_ground * v_lower,
            ControlLaw::Hybrid => {
                s.hybrid_weight * s.c_sky * v_s - (1.0 - s.hybrid_weight) * s.c_ground * v_lower
            }
        };
        let c = force / v_rel;
        if c > 0.0 {
            c
        } else {
            self.c_min
        }
    }

    /// The PWM level commanded for the measured velocities.
    pub fn level(&self, v_s: f64, v_lower: f64) -> u32 {
        let c = self.wanted_c_s(v_s, v_lower).clamp(self.c_min, self.c_max);
        let d = self.absorber.duty_for(c);
        let k = (d * self.spec.pwm_levels as f64).round();
        if k.is_nan() {
            return self.k_min;
        }
        (k.min(self.k_max as f64).max(self.k_min as f64)) as u32
    }
}
