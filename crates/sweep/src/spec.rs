//! The sweep spec (TOML): a baseline configuration, an optional reference for the "Changed"
//! row, and axes over any parameter, combined as a Cartesian grid or zipped. Every
//! configuration has a stable index; the spec's hash goes into every output file.

use hvrs_model::fmt::num;
use hvrs_model::raw::{parse_real, Value};
use hvrs_model::{presets, Config, Param, RawConfig};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::error::SweepError;
use crate::objectives::Objective;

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

pub use crate::analysis::Analysis;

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

impl Scale {
    /// Its word in a spec.
    pub fn word(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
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
    /// What the summary's best rows and the Pareto front optimise: metric names, each
    /// optionally `max:` or `min:` (default: the schema's four). Not part of the spec's hash:
    /// the rows do not depend on it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub objectives: Option<Vec<String>>,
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
            AxisValue::Num(v) => write!(f, "{}", num(*v)),
            AxisValue::Text(s) => write!(f, "{s}"),
        }
    }
}

/// A validated axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter's name as the spec gives it (the column name).
    pub name: String,
    /// The parameter.
    pub param: Param,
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
    /// The summary's objectives.
    pub objectives: Vec<Objective>,
    /// Number of configurations.
    pub count: u64,
    /// FNV-1a hash of the canonical spec, stored in outputs.
    pub hash: u64,
    /// The files the spec reads (road profiles), with their content hashes.
    pub inputs: Vec<(String, Option<u64>)>,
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

use hvrs_model::files::fnv1a;

impl Sweep {
    /// Parses and validates sweep TOML.
    pub fn from_toml(text: &str) -> Result<Sweep, SweepError> {
        let raw: RawSweep =
            toml::from_str(text).map_err(|e| hvrs_model::raw::toml_error(text, &e))?;
        Sweep::from_raw(raw)
    }

    /// The embedded default sweep.
    pub fn default_sweep() -> Sweep {
        Sweep::from_toml(DEFAULT_SWEEP).expect("the embedded default sweep is valid")
    }

    /// Validates a raw sweep: every axis value is checked against the baseline, so a range
    /// that leaves the physical domain is refused before anything runs.
    pub fn from_raw(raw: RawSweep) -> Result<Sweep, SweepError> {
        let canonical = toml::to_string(&RawSweep {
            objectives: None,
            ..by_content(&raw)
        })
        .unwrap_or_default();
        let hash = fnv1a(format!("hvrs-sweep-v1\n{canonical}").as_bytes());
        let baseline = presets::resolve(&raw.baseline)?.into_owned();
        let base_cfg =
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
                crate::reads::check_reference(&r, &baseline)?;
                r = r.over(&baseline);
                r.preset = None;
                r
            }
            None => baseline.clone(),
        };
        let seed = raw.seed.unwrap_or(1);
        if let Some(given) = raw.seed {
            if raw.axes.iter().all(|a| a.sample.is_none()) {
                return Err(SweepError::spec(
                    "seed",
                    format!("= {given} seeds the draws of sampled axes (sample = \"random\" or \"lhs\"), and no axis is sampled: leave it out (road.seed in [baseline] sets the road)"),
                ));
            }
        }
        let mut axes: Vec<Axis> = Vec::new();
        for (i, a) in raw.axes.iter().enumerate() {
            let axis = build_axis(a, i, seed, &baseline)?;
            if let Some(j) = axes.iter().position(|b| b.param == axis.param) {
                return Err(SweepError::spec(
                    format!("axis[{i}].param"),
                    format!(
                        "{} is already swept by axis[{j}] ({}): give each parameter one axis",
                        axis.param.def().dotted(),
                        raw.axes[j].param
                    ),
                ));
            }
            axes.push(axis);
        }
        if raw.analysis.unwrap_or_default() == Analysis::Stationary {
            check_stationary_inputs(&raw, &axes, &base_cfg)?;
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
                            a.name,
                            a.values.len()
                        ),
                    ));
                }
                n
            }
        };
        if !raw.road_per_config.unwrap_or(false) {
            let forms: Vec<Form> = raw.axes.iter().map(Form::of).collect();
            check_distinct(&axes, &forms, combine)?;
        }
        if count > MAX_CONFIGS {
            return Err(SweepError::spec(
                "axis",
                format!("the sweep has {count} configurations; at most {MAX_CONFIGS} (split it or use shards)"),
            ));
        }
        let inputs = input_files(&baseline, &reference, &axes);
        let sweep = Sweep {
            inputs,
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
            objectives: match &raw.objectives {
                Some(names) => crate::objectives::parse(names, raw.analysis.unwrap_or_default())?,
                None => crate::objectives::defaults(),
            },
            count,
            hash,
        };
        sweep.check_read(&raw.baseline.given_over_preset(), |i| {
            format!("axis[{i}].param")
        })?;
        sweep.check_measured()?;
        Ok(sweep)
    }

    /// Every objective must be measured in some row: one that no configuration of this sweep
    /// has (a_w with the comfort metrics off, a settling time on a road without an obstacle)
    /// gave every row without it and an empty front. The first configuration answers for all
    /// unless an axis is over a parameter that decides it (or that one is invalid: its row
    /// says why).
    fn check_measured(&self) -> Result<(), SweepError> {
        let Ok(cfg) = self.config_at(0) else {
            return Ok(());
        };
        for (i, o) in self.objectives.iter().enumerate() {
            let decided = o.metric.decided_by();
            if self.axes.iter().any(|a| decided.contains(&a.param)) {
                continue;
            }
            if let Some(why) = o.metric.never_in(&cfg) {
                return Err(SweepError::spec(
                    format!("objectives[{i}]"),
                    format!("{} is never measured in this sweep: {why}", o.name()),
                ));
            }
        }
        Ok(())
    }

    /// The first line of every output of this sweep: the spec's hash, its size, and when it
    /// reads files, the hash of their contents (so rows of another road are never mixed in).
    pub fn magic(&self) -> String {
        let mut m = format!(
            "# hvrs-sweep v1 spec={:016x} configs={}",
            self.hash, self.count
        );
        if !self.inputs.is_empty() {
            // The contents alone, in order: the same file is named differently from another
            // folder (an unreadable one keeps its path; its runs fail and say why).
            let mut lines: Vec<String> = self
                .inputs
                .iter()
                .map(|(path, h)| h.map_or(format!("{path}\0unreadable"), |h| format!("{h:016x}")))
                .collect();
            lines.sort();
            m.push_str(&format!(
                " inputs={:016x}",
                fnv1a(lines.join("\n").as_bytes())
            ));
        }
        m
    }

    /// The value of axis `k` at configuration `index`.
    pub fn value_at(&self, index: u64, k: usize) -> &AxisValue {
        let axis = &self.axes[k];
        let digit = match self.combine {
            Combine::Zip => index,
            Combine::Grid => {
                let inner: u64 = self.axes[k + 1..]
                    .iter()
                    .map(|a| a.values.len() as u64)
                    .product();
                (index / inner.max(1)) % axis.values.len().max(1) as u64
            }
        };
        &axis.values[digit as usize]
    }

    /// The axis values of configuration `index`.
    pub fn values_at(&self, index: u64) -> Vec<&AxisValue> {
        (0..self.axes.len())
            .map(|k| self.value_at(index, k))
            .collect()
    }

    /// The raw configuration of `index` (baseline with the axis values applied).
    pub fn raw_at(&self, index: u64) -> Result<RawConfig, hvrs_model::ModelError> {
        let mut raw = self.baseline.clone();
        for (axis, v) in self.axes.iter().zip(self.values_at(index)) {
            apply(&mut raw, axis.param, v)?;
        }
        if self.road_per_config {
            let s = match raw.get(Param::Seed) {
                Some(Value::Whole(s)) => *s,
                _ => 1,
            };
            raw.set(Param::Seed, Value::Whole(s.wrapping_add(index)));
        }
        Ok(raw)
    }

    /// The validated configuration of `index`.
    pub fn config_at(&self, index: u64) -> Result<Config, hvrs_model::ModelError> {
        Config::from_raw(&self.raw_at(index)?)
    }
}

/// The spec as hashed: every road file it names replaced by its contents' hash
/// ([`hvrs_model::files::road_by_content`]).
fn by_content(raw: &RawSweep) -> RawSweep {
    use hvrs_model::files::{road_by_content, roads_by_content};
    let mut r = raw.clone();
    road_by_content(&mut r.baseline);
    if let Some(c) = r.reference.as_mut() {
        road_by_content(c);
    }
    for a in r.axes.iter_mut() {
        roads_by_content(&a.param, a.values.iter_mut().flatten());
    }
    r
}

/// The road files a sweep's configurations read, each once, with their content hashes.
fn input_files(
    baseline: &RawConfig,
    reference: &RawConfig,
    axes: &[Axis],
) -> Vec<(String, Option<u64>)> {
    let mut paths: Vec<String> = Vec::new();
    for raw in [baseline, reference] {
        if let Some(Value::Text(p)) = raw.get(Param::File) {
            paths.push(p.to_string());
        }
    }
    for a in axes.iter().filter(|a| a.param == Param::File) {
        paths.extend(a.values.iter().map(|v| v.to_string()));
    }
    paths.sort();
    paths.dedup();
    paths
        .into_iter()
        .map(|p| {
            let h = hvrs_model::files::content_hash(std::path::Path::new(&p));
            (p, h)
        })
        .collect()
}

fn apply(raw: &mut RawConfig, param: Param, v: &AxisValue) -> Result<(), hvrs_model::ModelError> {
    let d = param.def();
    match v {
        AxisValue::Num(x) => match d.kind {
            hvrs_model::params::Kind::Real(_) => {
                raw.set(param, Value::Real(*x));
                Ok(())
            }
            _ => raw.set_str(&d.dotted(), &hvrs_model::fmt::num(*x)),
        },
        AxisValue::Text(s) => raw.set_str(&d.dotted(), s),
    }
}

fn build_axis(a: &RawAxis, i: usize, seed: u64, baseline: &RawConfig) -> Result<Axis, SweepError> {
    let field = |f: &str| format!("axis[{i}].{f}");
    let param = RawConfig::resolve_key(&a.param)
        .map_err(|e| SweepError::spec(field("param"), e.to_string()))?;
    let values = match &a.values {
        Some(vs) => listed_values(a, vs, &field)?,
        None => range_values(a, i, seed, &field)?,
    };
    check_values(&values, param, i, a, baseline)?;
    Ok(Axis {
        name: a.param.clone(),
        param,
        values,
    })
}

/// The values of an axis that lists them (numbers, `"inf"`, words).
fn listed_values(
    a: &RawAxis,
    vs: &[toml::Value],
    field: &dyn Fn(&str) -> String,
) -> Result<Vec<AxisValue>, SweepError> {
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
    if let Some(scale) = a.scale {
        return Err(SweepError::spec(
            field("scale"),
            format!(
                "= \"{}\" spaces a range (start, stop, count or step); listed values are taken as listed: leave it out",
                scale.word()
            ),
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
        .collect::<Result<Vec<_>, _>>()
}

/// The number of points of a range axis: its count, or how many steps lead from start to stop.
fn range_count(
    a: &RawAxis,
    scale: Scale,
    start: f64,
    stop: f64,
    field: &dyn Fn(&str) -> String,
) -> Result<u64, SweepError> {
    Ok(match (a.count, a.step) {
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
                    format!(
                        "= {} does not lead from {} to {}: the range would be empty",
                        num(step),
                        num(start),
                        num(stop)
                    ),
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
    })
}

/// The values of a range or a random design: ends exact, inner points by the (log) spacing or
/// point i = start + i·step, or seeded draws.
fn range_values(
    a: &RawAxis,
    i: usize,
    seed: u64,
    field: &dyn Fn(&str) -> String,
) -> Result<Vec<AxisValue>, SweepError> {
    let start = a
        .start
        .ok_or_else(|| SweepError::spec(field("start"), "is missing (or give values)"))?;
    let stop = a
        .stop
        .ok_or_else(|| SweepError::spec(field("stop"), "is missing"))?;
    if !start.is_finite() || !stop.is_finite() {
        return Err(SweepError::spec(
            field("start"),
            format!("range {}..{} must be finite", num(start), num(stop)),
        ));
    }
    let scale = a.scale.unwrap_or_default();
    if scale == Scale::Log && (start <= 0.0 || stop <= 0.0) {
        return Err(SweepError::spec(
            field("scale"),
            format!(
                "log range {}..{} needs start, stop > 0",
                num(start),
                num(stop)
            ),
        ));
    }
    let count = range_count(a, scale, start, stop, field)?;
    if count > MAX_AXIS_VALUES {
        return Err(SweepError::spec(
            field("count"),
            format!("= {count} is out of range: at most {MAX_AXIS_VALUES}"),
        ));
    }
    if a.sample.is_none() && start == stop && count > 1 {
        return Err(SweepError::spec(
            field("stop"),
            format!("= start = {}: the range is empty", num(start)),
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
    Ok(pts.into_iter().map(AxisValue::Num).collect())
}

/// Orders axis values so that the same value sorts together: numbers by value (−0 = 0),
/// words as the parameters read them (case and surrounding blanks aside), without copying.
fn value_order(a: &AxisValue, b: &AxisValue) -> std::cmp::Ordering {
    match (a, b) {
        (AxisValue::Num(x), AxisValue::Num(y)) => (x + 0.0).to_bits().cmp(&(y + 0.0).to_bits()),
        (AxisValue::Num(_), AxisValue::Text(_)) => std::cmp::Ordering::Less,
        (AxisValue::Text(_), AxisValue::Num(_)) => std::cmp::Ordering::Greater,
        (AxisValue::Text(s), AxisValue::Text(t)) => {
            let (s, t) = (s.trim().bytes(), t.trim().bytes());
            let lower = |c: u8| c.to_ascii_lowercase();
            s.map(lower).cmp(t.map(lower))
        }
    }
}

/// The first repeat among `n` items ordered by `order`: (j, k), j < k, the earliest k.
fn first_repeat(
    n: usize,
    order: impl Fn(usize, usize) -> std::cmp::Ordering,
) -> Option<(usize, usize)> {
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| order(a, b).then(a.cmp(&b)));
    idx.windows(2)
        .filter(|w| order(w[0], w[1]).is_eq())
        .map(|w| (w[0], w[1]))
        .min_by_key(|&(_, k)| k)
}

/// How an axis gives its values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    /// Listed (`values`): at most what a 4 MB file holds.
    Listed,
    /// A range: ordered, so a repeat (points closer than the numbers resolve) is adjacent.
    Range,
    /// Random draws.
    Sample,
}

impl Form {
    fn of(a: &RawAxis) -> Form {
        match (&a.values, a.sample) {
            (Some(_), _) => Form::Listed,
            (None, None) => Form::Range,
            (None, Some(_)) => Form::Sample,
        }
    }
}

/// Refuses what a stationary-only sweep would ignore: an axis over a parameter the exact
/// stationary RMS does not depend on (its rows would repeat), one road per configuration, or
/// an RK4 baseline (the stationary RMS is the exact step's).
fn check_stationary_inputs(
    raw: &RawSweep,
    axes: &[Axis],
    baseline: &Config,
) -> Result<(), SweepError> {
    use hvrs_integrator::lyapunov::STATIONARY_IGNORES;
    let given = raw.baseline.given_over_preset();
    check_stationary(&given, &raw.baseline, baseline, axes, |i| {
        format!("axis[{i}].param")
    })?;
    if raw.road_per_config == Some(true) {
        return Err(SweepError::spec(
            "road_per_config",
            format!(
                "= true does not enter a stationary sweep ({STATIONARY_IGNORES}); leave it out"
            ),
        ));
    }
    Ok(())
}

/// What a stationary-only sweep or set of points refuses in its baseline and its axes: a part
/// the free linear system leaves out among the parameters a user gave (`given`, their values
/// in `raw`), an RK4 baseline, and an axis over a setting of the run or such a part (its rows
/// would repeat). `axis_field` names axis i.
pub(crate) fn check_stationary(
    given: &[Param],
    raw: &RawConfig,
    baseline: &Config,
    axes: &[Axis],
    axis_field: impl Fn(usize) -> String,
) -> Result<(), SweepError> {
    use hvrs_integrator::lyapunov::{
        beyond_free_linear, stationary_ignores, FREE_LINEAR_ONLY, STATIONARY_IGNORES,
    };
    if let Some(&p) = given.iter().find(|p| beyond_free_linear(**p, raw.get(**p))) {
        return Err(SweepError::spec(
            format!("baseline.{}", p.def().dotted()),
            format!(
                "= {} does not enter a stationary sweep ({FREE_LINEAR_ONLY}); leave it out or use analysis = \"both\"",
                raw.get(p).map_or_else(String::new, ToString::to_string)
            ),
        ));
    }
    // An axis over a setting of the run, or over a part the free linear system leaves out.
    let why = |p| {
        if stationary_ignores(p) {
            Some(STATIONARY_IGNORES)
        } else if beyond_free_linear(p, None) {
            Some(FREE_LINEAR_ONLY)
        } else {
            None
        }
    };
    if let Some((i, a, why)) = axes
        .iter()
        .enumerate()
        .find_map(|(i, a)| why(a.param).map(|w| (i, a, w)))
    {
        return Err(SweepError::spec(
            axis_field(i),
            format!(
                "{} does not enter a stationary sweep ({why}): its {} values would give the same row; sweep it with analysis = \"time\" or \"both\"",
                a.param.def().dotted(),
                a.values.len()
            ),
        ));
    }
    if baseline.sim.method == hvrs_model::config::Method::Rk4 {
        return Err(SweepError::spec(
            "baseline.sim.method",
            format!("= \"rk4\" does not enter a stationary sweep ({STATIONARY_IGNORES}); leave it out or use analysis = \"both\""),
        ));
    }
    Ok(())
}

/// Refuses a sweep whose configurations repeat (an axis value listed twice on a grid, a range
/// finer than its numbers resolve, a zipped point listed twice): a repeated row only costs
/// time, draws two cells at one place of a heatmap and ties the best. Listed values are
/// sorted in place (at most what a 4 MB file lists), a range is scanned, random draws are not
/// looked at. Rows of their own road each (`road_per_config`) are replicates, not repeats,
/// and are not checked.
fn check_distinct(axes: &[Axis], forms: &[Form], combine: Combine) -> Result<(), SweepError> {
    match combine {
        Combine::Grid => {
            for (i, a) in axes.iter().enumerate() {
                let v = &a.values;
                let repeat = match forms[i] {
                    Form::Listed => first_repeat(v.len(), |p, q| value_order(&v[p], &v[q])),
                    Form::Range => (1..v.len())
                        .find(|&k| value_order(&v[k - 1], &v[k]).is_eq())
                        .map(|k| (k - 1, k)),
                    Form::Sample => None,
                };
                if let Some((j, k)) = repeat {
                    return Err(SweepError::spec(
                        format!("axis[{i}] ({})", a.name),
                        format!("the value {} is given twice (values #{j} and #{k}): every configuration with it would run twice; give each value once (or road_per_config = true for replicates on their own roads)", v[k]),
                    ));
                }
            }
        }
        // A zip with a range or a sample in it repeats no point: only all-listed zips are looked at.
        Combine::Zip if forms.iter().all(|&f| f == Form::Listed) => {
            let n = axes.first().map_or(0, |a| a.values.len());
            let order = |p: usize, q: usize| {
                axes.iter()
                    .map(|a| value_order(&a.values[p], &a.values[q]))
                    .find(|o| o.is_ne())
                    .unwrap_or(std::cmp::Ordering::Equal)
            };
            if let Some((j, k)) = first_repeat(n, order) {
                let at: Vec<String> = axes
                    .iter()
                    .map(|a| format!("{} = {}", a.name, a.values[k]))
                    .collect();
                return Err(SweepError::spec(
                    "axis",
                    format!("zipped configurations #{j} and #{k} are the same ({}): it would run twice; give each point once (or road_per_config = true for replicates on their own roads)", at.join(", ")),
                ));
            }
        }
        Combine::Zip => {}
    }
    Ok(())
}

/// Refuses axis values that leave the physical domain, naming the field and the value.
fn check_values(
    values: &[AxisValue],
    param: Param,
    i: usize,
    a: &RawAxis,
    baseline: &RawConfig,
) -> Result<(), SweepError> {
    let field = |f: &str| format!("axis[{i}].{f}");
    let dotted = param.def().dotted();
    let mut seen_ok = false;
    for v in values {
        let mut raw = baseline.clone();
        apply(&mut raw, param, v).map_err(|e| SweepError::spec(field("values"), e.to_string()))?;
        match Config::from_raw(&raw) {
            Ok(_) => seen_ok = true,
            // An error about this axis's own field refuses the spec; others (a combination
            // with another axis) become rows with a status.
            Err(e) if e.field() == Some(dotted.as_str()) => {
                return Err(SweepError::spec(
                    format!("axis[{i}] ({})", a.param),
                    e.to_string(),
                ));
            }
            Err(_) => {}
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
            apply(&mut raw, param, v)
                .map_err(|e| SweepError::spec(field("values"), e.to_string()))?;
            if let Err(e) = Config::from_raw(&raw) {
                return Err(SweepError::spec(
                    format!("axis[{i}] ({})", a.param),
                    e.to_string(),
                ));
            }
        }
    }
    Ok(())
}
