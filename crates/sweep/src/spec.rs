//! The sweep spec (TOML): a baseline configuration, an optional reference for the "Changed"
//! row, and axes over any parameter, combined as a Cartesian grid or zipped. Every
//! configuration has a stable index; the spec's hash goes into every output file.

use hvrs_model::raw::parse_real;
use hvrs_model::{presets, Config, RawConfig};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::error::SweepError;

/// Largest number of configurations a sweep may have.
pub const MAX_CONFIGS: u64 = 100_000_000;
/// Largest number of values on one axis.
pub const MAX_AXIS_VALUES: u64 = 10_000_000;

/// How axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Combine {
    /// Cartesian product, first axis slowest.
    #[default]
    Grid,
    /// Element-wise: all axes have the same length.
    Zip,
}

/// What each configuration gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Analysis {
    /// Time-domain run (every configuration kind).
    #[default]
    Time,
    /// Exact stationary RMS of the linear (free, passive) system: microseconds each.
    Stationary,
    /// Both.
    Both,
}

/// Axis spacing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    /// Even steps.
    #[default]
    Linear,
    /// Even steps in log10.
    Log,
}

/// Random designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// Independent uniform draws.
    Random,
    /// Latin hypercube: one draw per stratum, strata permuted per axis.
    Lhs,
}

/// One axis as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawAxis {
    /// Parameter name (`k_h`, `hvrs.k_h`, `kind`, `road.class`, …).
    pub param: String,
    /// Explicit values (numbers or words).
    pub values: Option<Vec<toml::Value>>,
    /// Range start (or lower bound of a sample).
    pub start: Option<f64>,
    /// Range stop, inclusive (or upper bound of a sample).
    pub stop: Option<f64>,
    /// Number of points.
    pub count: Option<u64>,
    /// Step of a linear range (point i = start + i·step).
    pub step: Option<f64>,
    /// Spacing.
    pub scale: Option<Scale>,
    /// Random design instead of a range.
    pub sample: Option<Sampling>,
}

/// A sweep as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawSweep {
    /// Name shown in summaries.
    pub name: Option<String>,
    /// Seed of random and Latin-hypercube axes.
    pub seed: Option<u64>,
    /// Grid or zip.
    pub combine: Option<Combine>,
    /// Time, stationary or both.
    pub analysis: Option<Analysis>,
    /// Give configuration i the road seed `road.seed + i` instead of one shared road.
    pub road_per_config: Option<bool>,
    /// Add main frequencies, peaks and crossings of the body-acceleration response to each row
    /// (default: yes unless the analysis is stationary only).
    pub frequencies: Option<bool>,
    /// The configuration every axis starts from.
    pub baseline: RawConfig,
    /// Overrides on the baseline that make the reference of the relative changes.
    pub reference: Option<RawConfig>,
    /// Axes.
    #[serde(default, rename = "axis")]
    pub axes: Vec<RawAxis>,
}

/// A value an axis takes.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValue {
    /// A number.
    Num(f64),
    /// A word (kind, class, law…).
    Text(String),
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Num(v) => write!(f, "{v}"),
            AxisValue::Text(s) => write!(f, "{s}"),
        }
    }
}

/// A validated axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Parameter as given.
    pub param: String,
    /// Its values in order.
    pub values: Vec<AxisValue>,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Name.
    pub name: String,
    /// Baseline (preset merged).
    pub baseline: RawConfig,
    /// Reference configuration.
    pub reference: RawConfig,
    /// Axes.
    pub axes: Vec<Axis>,
    /// Combination.
    pub combine: Combine,
    /// Analysis.
    pub analysis: Analysis,
    /// One road seed per configuration.
    pub road_per_config: bool,
    /// Frequency summary columns.
    pub frequencies: bool,
    /// Number of configurations.
    pub count: u64,
    /// FNV-1a hash of the canonical spec, stored in outputs.
    pub hash: u64,
}

/// The embedded default sweep: Table 5 vehicle, traditional reference, HVRS grid over
/// k_h × c_h × L_h (12 × 12 × 12 = 1728 configurations), class C at 60 km/h for 20 s.
pub const DEFAULT_SWEEP: &str = r#"
name = "paper-bench HVRS design grid"
analysis = "both"
[baseline]
preset = "paper-bench"
[reference]
kind = "traditional"
[[axis]]
param = "k_h"
start = 10000.0
stop = 120000.0
count = 12
scale = "log"
[[axis]]
param = "c_h"
start = 50.0
stop = 2000.0
count = 12
scale = "log"
[[axis]]
param = "l_h"
values = [0.002, 0.004, 0.006, 0.008, 0.01, 0.0125, 0.015, 0.02, 0.025, 0.03, 0.04, "inf"]
"#;

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn one_line(s: &str) -> String {
    hvrs_model::raw::one_line(s)
}

impl Sweep {
    /// Parses and validates sweep TOML.
    pub fn from_toml(text: &str) -> Result<Sweep, SweepError> {
        let raw: RawSweep = toml::from_str(text)
            .map_err(|e| SweepError::spec("sweep", one_line(&e.to_string())))?;
        Sweep::from_raw(raw)
    }

    /// The embedded default sweep.
    pub fn default_sweep() -> Sweep {
        Sweep::from_toml(DEFAULT_SWEEP).expect("the embedded default sweep is valid")
    }

    /// Validates a raw sweep: every axis value is checked against the baseline, so a range
    /// that leaves the physical domain is refused before anything runs.
    pub fn from_raw(raw: RawSweep) -> Result<Sweep, SweepError> {
        let canonical = toml::to_string(&raw).unwrap_or_default();
        let hash = fnv1a(format!("hvrs-sweep-v1\n{canonical}").as_bytes());
        let mut baseline = raw.baseline.clone();
        if let Some(p) = baseline.preset.clone() {
            baseline = baseline.over(&presets::preset(&p)?);
        }
        baseline.preset = None;
        Config::from_raw(&baseline).map_err(|e| SweepError::spec("baseline", e.to_string()))?;
        let reference = match &raw.reference {
            Some(r) => {
                let mut r = r.clone();
                if r.preset.is_some() {
                    return Err(SweepError::spec(
                        "reference.preset",
                        "the reference overrides the baseline; give fields, not a preset",
                    ));
                }
                r = r.over(&baseline);
                r.preset = None;
                Config::from_raw(&r).map_err(|e| SweepError::spec("reference", e.to_string()))?;
                r
            }
            None => baseline.clone(),
        };
        let seed = raw.seed.unwrap_or(1);
        let mut axes = Vec::new();
        for (i, a) in raw.axes.iter().enumerate() {
            axes.push(build_axis(a, i, seed, &baseline)?);
        }
        let combine = raw.combine.unwrap_or_default();
        let count = match combine {
            Combine::Grid => {
                let mut n: u64 = 1;
                for a in &axes {
                    n = n.saturating_mul(a.values.len() as u64);
                }
                n
            }
            Combine::Zip => {
                let n = axes.first().map_or(1, |a| a.values.len() as u64);
                if let Some((i, a)) = axes
                    .iter()
                    .enumerate()
                    .find(|(_, a)| a.values.len() as u64 != n)
                {
                    return Err(SweepError::spec(
                        format!("axis[{i}]"),
                        format!(
                            "zip needs equal lengths: {} has {} values, axis[0] has {n}",
                            a.param,
                            a.values.len()
                        ),
                    ));
                }
                n
            }
        };
        if count > MAX_CONFIGS {
            return Err(SweepError::spec(
                "axis",
                format!("the sweep has {count} configurations; at most {MAX_CONFIGS} (split it or use shards)"),
            ));
        }
        Ok(Sweep {
            name: raw.name.clone().unwrap_or_else(|| "sweep".into()),
            baseline,
            reference,
            axes,
            combine,
            analysis: raw.analysis.unwrap_or_default(),
            road_per_config: raw.road_per_config.unwrap_or(false),
            frequencies: raw
                .frequencies
                .unwrap_or(raw.analysis.unwrap_or_default() != Analysis::Stationary),
            count,
            hash,
        })
    }

    /// The axis values of configuration `index`.
    pub fn values_at(&self, index: u64) -> Vec<&AxisValue> {
        match self.combine {
            Combine::Zip => self
                .axes
                .iter()
                .map(|a| &a.values[index as usize])
                .collect(),
            Combine::Grid => {
                // Mixed radix, first axis slowest; a sweep without axes is its baseline alone.
                let mut rest = index;
                let mut digits = vec![0usize; self.axes.len()];
                for (k, a) in self.axes.iter().enumerate().rev() {
                    let n = a.values.len() as u64;
                    digits[k] = (rest % n) as usize;
                    rest /= n;
                }
                self.axes
                    .iter()
                    .zip(digits)
                    .map(|(a, d)| &a.values[d])
                    .collect()
            }
        }
    }

    /// The raw configuration of `index` (baseline with the axis values applied).
    pub fn raw_at(&self, index: u64) -> Result<RawConfig, hvrs_model::ModelError> {
        let mut raw = self.baseline.clone();
        for (axis, v) in self.axes.iter().zip(self.values_at(index)) {
            apply(&mut raw, &axis.param, v)?;
        }
        if self.road_per_config {
            let s = raw.road.seed.unwrap_or(1);
            raw.road.seed = Some(s.wrapping_add(index));
        }
        Ok(raw)
    }

    /// The validated configuration of `index`.
    pub fn config_at(&self, index: u64) -> Result<Config, hvrs_model::ModelError> {
        Config::from_raw(&self.raw_at(index)?)
    }
}

fn apply(raw: &mut RawConfig, param: &str, v: &AxisValue) -> Result<(), hvrs_model::ModelError> {
    match v {
        AxisValue::Num(x) => raw.set_f64(param, *x),
        AxisValue::Text(s) => raw.set_str(param, s),
    }
}

fn build_axis(a: &RawAxis, i: usize, seed: u64, baseline: &RawConfig) -> Result<Axis, SweepError> {
    let field = |f: &str| format!("axis[{i}].{f}");
    RawConfig::resolve_key(&a.param)
        .map_err(|e| SweepError::spec(field("param"), e.to_string()))?;
    let values = if let Some(vs) = &a.values {
        if a.start.is_some()
            || a.stop.is_some()
            || a.count.is_some()
            || a.step.is_some()
            || a.sample.is_some()
        {
            return Err(SweepError::spec(
                field("values"),
                "give either values or a range/sample, not both",
            ));
        }
        if vs.is_empty() {
            return Err(SweepError::spec(
                field("values"),
                "is empty: give at least one value",
            ));
        }
        vs.iter()
            .map(|v| match v {
                toml::Value::Integer(n) => Ok(AxisValue::Num(*n as f64)),
                toml::Value::Float(x) => Ok(AxisValue::Num(*x)),
                toml::Value::String(s) => Ok(match parse_real(s) {
                    Some(x) if s.trim().eq_ignore_ascii_case("inf") || s.parse::<f64>().is_ok() => {
                        AxisValue::Num(x)
                    }
                    _ => AxisValue::Text(s.clone()),
                }),
                toml::Value::Boolean(b) => Ok(AxisValue::Text(b.to_string())),
                other => Err(SweepError::spec(
                    field("values"),
                    format!("{other} is neither a number nor a word"),
                )),
            })
            .collect::<Result<Vec<_>, _>>()?
    } else {
        let start = a
            .start
            .ok_or_else(|| SweepError::spec(field("start"), "is missing (or give values)"))?;
        let stop = a
            .stop
            .ok_or_else(|| SweepError::spec(field("stop"), "is missing"))?;
        if !start.is_finite() || !stop.is_finite() {
            return Err(SweepError::spec(
                field("start"),
                format!("range {start}..{stop} must be finite"),
            ));
        }
        let scale = a.scale.unwrap_or_default();
        if scale == Scale::Log && (start <= 0.0 || stop <= 0.0) {
            return Err(SweepError::spec(
                field("scale"),
                format!("log range {start}..{stop} needs start, stop > 0"),
            ));
        }
        let count = match (a.count, a.step) {
            (Some(_), Some(_)) => {
                return Err(SweepError::spec(
                    field("step"),
                    "give count or step, not both",
                ))
            }
            (Some(0), _) => {
                return Err(SweepError::spec(
                    field("count"),
                    "= 0 is out of range: must be ≥ 1",
                ))
            }
            (Some(n), None) => n,
            (None, Some(step)) => {
                if a.sample.is_some() || scale == Scale::Log {
                    return Err(SweepError::spec(
                        field("step"),
                        "a step applies to linear ranges only; give count",
                    ));
                }
                if !(step.is_finite() && step != 0.0) || (stop - start) * step < 0.0 {
                    return Err(SweepError::spec(
                        field("step"),
                        format!("= {step} does not lead from {start} to {stop}: the range would be empty"),
                    ));
                }
                // Point i = start + i·step; the 1e−9 keeps 0..1 step 0.1 at exactly 11 points.
                ((stop - start) / step + 1e-9).floor() as u64 + 1
            }
            (None, None) => {
                return Err(SweepError::spec(
                    field("count"),
                    "is missing: give count or step",
                ))
            }
        };
        if count > MAX_AXIS_VALUES {
            return Err(SweepError::spec(
                field("count"),
                format!("= {count} is out of range: at most {MAX_AXIS_VALUES}"),
            ));
        }
        if a.sample.is_none() && start == stop && count > 1 {
            return Err(SweepError::spec(
                field("stop"),
                format!("= start = {start}: the range is empty"),
            ));
        }
        let (lo, hi) = match scale {
            Scale::Linear => (start, stop),
            Scale::Log => (start.log10(), stop.log10()),
        };
        let map = |u: f64| match scale {
            Scale::Linear => lo + u * (hi - lo),
            Scale::Log => 10f64.powf(lo + u * (hi - lo)),
        };
        let n = count as usize;
        let pts: Vec<f64> = match (a.sample, a.step) {
            (None, Some(step)) => (0..n).map(|k| start + k as f64 * step).collect(),
            // Ends are given exactly; inner points from the (log) spacing.
            (None, None) => (0..n)
                .map(|k| match k {
                    0 => start,
                    _ if k == n - 1 => stop,
                    _ => map(k as f64 / (n - 1) as f64),
                })
                .collect(),
            (Some(kind), _) => {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(
                    seed ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                match kind {
                    Sampling::Random => (0..n).map(|_| map(rng.random::<f64>())).collect(),
                    Sampling::Lhs => {
                        let mut perm: Vec<usize> = (0..n).collect();
                        for k in (1..n).rev() {
                            let j = rng.random_range(0..=k);
                            perm.swap(k, j);
                        }
                        perm.iter()
                            .map(|&p| map((p as f64 + rng.random::<f64>()) / n as f64))
                            .collect()
                    }
                }
            }
        };
        pts.into_iter().map(AxisValue::Num).collect()
    };
    // Refuse values that leave the physical domain, naming the field and the value.
    let mut seen_ok = false;
    for v in &values {
        let mut raw = baseline.clone();
        apply(&mut raw, &a.param, v)
            .map_err(|e| SweepError::spec(field("values"), e.to_string()))?;
        match Config::from_raw(&raw) {
            Ok(_) => seen_ok = true,
            Err(e) => {
                let (sec, name) = RawConfig::resolve_key(&a.param).unwrap_or(("", ""));
                let msg = e.to_string();
                if msg.contains(&format!("{sec}.{name}")) || msg.starts_with(&format!("{name} ")) {
                    return Err(SweepError::spec(format!("axis[{i}] ({})", a.param), msg));
                }
            }
        }
        if values.len() > 1000 && seen_ok {
            // Long axes: the first valid value shows the field is usable; ranges are monotone,
            // so check the two ends as well and let the rest be rows with a status.
            break;
        }
    }
    if values.len() > 1000 {
        for v in [&values[0], &values[values.len() - 1]] {
            let mut raw = baseline.clone();
            apply(&mut raw, &a.param, v)
                .map_err(|e| SweepError::spec(field("values"), e.to_string()))?;
            if let Err(e) = Config::from_raw(&raw) {
                return Err(SweepError::spec(
                    format!("axis[{i}] ({})", a.param),
                    e.to_string(),
                ));
            }
        }
    }
    Ok(Axis {
        param: a.param.clone(),
        values,
    })
}
