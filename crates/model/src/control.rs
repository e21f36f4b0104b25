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
    #[inline]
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

    /// The PWM level commanded for the measured velocities, with one division: the wanted
    /// c = F/v_rel is compared with c_min and c_max as F against c v_rel, and the duty of Eqs.
    /// 25–26 inverted, d = R_r c / (K − R_m c), is written over F and v_rel. Inlined into the
    /// step loop, which calls it every control period.
    #[inline(always)]
    pub fn level(&self, v_s: f64, v_lower: f64) -> u32 {
        let v_rel = v_s - v_lower;
        let s = &self.spec;
        let force = match s.law {
            ControlLaw::Passive => return self.passive_level(),
            // Eq. 27: c_s = c_sky v_s / (v_s − v_h) when v_s (v_s − v_h) > 0, else c_min.
            ControlLaw::Skyhook => s.c_sky * v_s,
            ControlLaw::Groundhook => -s.c_ground * v_lower,
            ControlLaw::Hybrid => {
                s.hybrid_weight * s.c_sky * v_s - (1.0 - s.hybrid_weight) * s.c_ground * v_lower
            }
        };
        if v_rel == 0.0 {
            return self.k_min;
        }
        // c = f / v with v > 0.
        let (f, v) = if v_rel < 0.0 {
            (-force, -v_rel)
        } else {
            (force, v_rel)
        };
        // c ≤ c_min, c ≤ 0 (the law wants no damping) or NaN: the smallest duty.
        if f.partial_cmp(&(self.c_min * v)) != Some(std::cmp::Ordering::Greater) {
            return self.k_min;
        }
        if f >= self.c_max * v {
            return self.k_max;
        }
        let a = &self.absorber;
        let d = a.r_r * f / (a.motor_constant * v - a.r_m * f);
        let k = (d * s.pwm_levels as f64).round();
        if k.is_nan() {
            return self.k_min;
        }
        (k.min(self.k_max as f64).max(self.k_min as f64)) as u32
    }

    /// The level nearest the passive setting (a passive law never switches).
    fn passive_level(&self) -> u32 {
        let d = self.absorber.duty_for(self.absorber.c_s());
        let k = (d * self.spec.pwm_levels as f64).round();
        if k.is_nan() {
            return self.k_min;
        }
        (k.min(self.k_max as f64).max(self.k_min as f64)) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{presets, Config};

    /// The level by the textbook route: wanted c, clamped, duty by Eqs. 25–26 inverted.
    fn reference_level(c: &Controller, v_s: f64, v_lower: f64) -> u32 {
        let want = c.wanted_c_s(v_s, v_lower).clamp(c.c_min, c.c_max);
        let k = (c.absorber.duty_for(want) * c.spec.pwm_levels as f64).round();
        (k.min(c.k_max as f64).max(c.k_min as f64)) as u32
    }

    #[test]
    fn the_one_division_level_is_the_textbook_level() {
        let cfg = Config::from_raw(&presets::preset("paper-bench-skyhook").expect("preset"))
            .expect("cfg");
        let c = Controller::new(cfg.control, cfg.absorber);
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut same, mut spread) = (0, std::collections::HashSet::new());
        for _ in 0..100_000 {
            let (v_s, v_l) = (next(), next());
            let (a, b) = (c.level(v_s, v_l), reference_level(&c, v_s, v_l));
            assert!(
                a.abs_diff(b) <= 1,
                "v_s = {v_s}, v_lower = {v_l}: {a} vs {b}"
            );
            same += (a == b) as u32;
            spread.insert(a);
        }
        assert!(same >= 99_990, "{same} of 100000 equal");
        assert!(
            spread.len() > 100,
            "the test visits many levels: {}",
            spread.len()
        );
        assert_eq!(c.level(0.3, 0.3), c.k_min, "no relative velocity: c_min");
        assert_eq!(c.level(1.0, 0.999_999), c.k_max, "tiny v_rel: saturated");
        assert_eq!(
            c.level(1.0, 2.0),
            c.k_min,
            "skyhook off (v_s v_rel < 0): c_min"
        );
    }
}
