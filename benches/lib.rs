//! Shared set-up of the benchmarks: the paper's configurations with overrides.

use hvrs_model::{presets, Config};

/// A preset with `key=value` overrides.
pub fn config(preset: &str, sets: &[(&str, &str)]) -> Config {
    let mut raw = presets::preset(preset).expect("preset");
    for (k, v) in sets {
        raw.set_str(k, v).expect("override");
    }
    Config::from_raw(&raw).expect("valid")
}
