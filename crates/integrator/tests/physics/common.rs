//! Shared helpers: configurations from presets with overrides, a configuration's road inputs,
//! and what every topic module uses.
#![allow(unused_imports)]

pub use crate::problems::*;
pub use hvrs_integrator::lyapunov::{continuous_covariance, output_rms, stationary_rms};
pub use hvrs_integrator::spectrum::welch;
pub use hvrs_integrator::{simulate, Engine, SimError};
pub use hvrs_model::config::{Config, RoadSpec};
pub use hvrs_model::plant::{plastic_impact, Mode, Plant, Row9, ZS, ZU};
pub use hvrs_model::road;
pub use nalgebra::{Complex, Matrix3, Vector3};

use hvrs_model::{presets, RawConfig};

/// A preset with `key=value` overrides, validated.
pub fn cfg(preset: &str, sets: &[(&str, &str)]) -> Config {
    let mut raw: RawConfig = presets::preset(preset).expect("preset");
    for (k, v) in sets {
        raw.set_str(k, v).expect("override");
    }
    Config::from_raw(&raw).expect("valid config")
}

/// A configuration's metrics run alone over held road inputs `w` (zero past their end) from road
/// height `z0` (m): what every batched loop's lane must equal.
pub fn run_alone(c: &Config, w: &[f64], z0: f64) -> hvrs_integrator::Metrics {
    let mut e = Engine::new(c).expect("engine");
    e.run(&mut hvrs_integrator::SliceRoad::new(w, z0), None, 1)
        .expect("run")
        .metrics
}

/// The held road inputs w_n of a configuration's whole run, to share between runs.
pub fn road_inputs(c: &Config) -> Vec<f64> {
    let mut r = hvrs_model::road::source(&c.road, c.sim.dt, c.sim.steps).expect("road");
    (0..c.sim.steps).map(|_| r.next_input()).collect()
}
