//! Shared helpers: configurations from presets with overrides, and a small Welch PSD.
#![allow(dead_code)]

use hvrs_model::{presets, Config, RawConfig};

/// A preset with `key=value` overrides, validated.
pub fn cfg(preset: &str, sets: &[(&str, &str)]) -> Config {
    let mut raw: RawConfig = presets::preset(preset).expect("preset");
    for (k, v) in sets {
        raw.set_str(k, v).expect("override");
    }
    Config::from_raw(&raw).expect("valid config")
}

pub use hvrs_integrator::spectrum::welch;
