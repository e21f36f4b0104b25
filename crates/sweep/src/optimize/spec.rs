//! An optimisation problem as written (TOML) and validated: the design variables with their
//! bounds and scale, the objectives, the constraints, the algorithm and its settings. Every
//! message names the field, the value and what is allowed.

use hvrs_integrator::metrics::{STAT, TIME};
use hvrs_integrator::{Metric, Metrics, METRICS};
use hvrs_model::config::ControlLaw;
use hvrs_model::fmt::num;
use hvrs_model::{Param, RawConfig};
use serde::{Deserialize, Serialize};

use crate::error::SweepError;
use crate::rows::Row;
use crate::spec::{Analysis, AxisValue, Sweep};

/// The optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// NSGA-II, for one or more objectives.
    Nsga2,
    /// CMA-ES, for one objective.
    Cmaes,
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Algorithm::Nsga2 => "NSGA-II",
            Algorithm::Cmaes => "CMA-ES",
        })
    }
}

/// What runs before the time domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Screen {
    /// Every candidate runs in the time domain.
    #[default]
    None,
    /// Candidates are ranked with the parents on their exact stationary RMS first; only those
    /// that would survive run in the time domain.
    Stationary,
}

/// A variable's spacing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum VarScale {
    /// Uniform between the bounds.
    #[default]
    Linear,
    /// Uniform in log10 (both bounds > 0).
    Log,
    /// Whole numbers between the bounds.
    Integer,
}

/// One `[[variable]]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawVariable {
    /// Parameter (`k_h`, `hvrs.k_h`, `absorber.r_d`, …).
    pub param: String,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
    /// Spacing.
    pub scale: Option<VarScale>,
    /// A choice of values instead of bounds.
    pub values: Option<Vec<toml::Value>>,
}

/// One `[[objective]]` as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawGoal {
    /// A metric (`rms_body_acc_wk`), `stat_` for its stationary value.
    pub metric: String,
    /// `min` or `max` (default: the metric's own sense).
    pub sense: Option<String>,
}

/// One `[[constraint]]` as written: `expr = "rms_suspension_deflection <= 0.012"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawConstraint {
    /// `metric <= value` or `metric >= value`.
    pub expr: String,
}

/// A problem as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawProblem {
    /// Name.
    pub name: Option<String>,
    /// Seed of the optimiser.
    pub seed: Option<u64>,
    /// nsga2 or cmaes (default: nsga2, cmaes for a single objective).
    pub algorithm: Option<Algorithm>,
    /// Candidates per generation.
    pub population: Option<u64>,
    /// Generations after the first.
    pub generations: Option<u64>,
    /// Stationary screening.
    pub screen: Option<Screen>,
    /// The analyses each candidate gets (default: time, or both when screening).
    pub analysis: Option<Analysis>,
    /// Hypervolume reference point, one value per objective in its unit (default: from the
    /// first generation).
    pub reference_point: Option<Vec<f64>>,
    /// The configuration every candidate starts from.
    pub baseline: RawConfig,
    /// Overrides on the baseline for the relative changes.
    pub reference: Option<RawConfig>,
    /// Design variables.
    #[serde(default, rename = "variable")]
    pub variables: Vec<RawVariable>,
    /// Objectives.
    #[serde(default, rename = "objective")]
    pub objectives: Vec<RawGoal>,
    /// Constraints.
    #[serde(default, rename = "constraint")]
    pub constraints: Vec<RawConstraint>,
}

/// A validated design variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Column name (as written).
    pub name: String,
    /// The parameter.
    pub param: Param,
    /// How a position u ∈ [0, 1] maps to a value.
    pub kind: VarKind,
}

/// How a variable maps [0, 1] to values.
#[derive(Debug, Clone, PartialEq)]
pub enum VarKind {
    /// lo + u (hi − lo).
    Linear(f64, f64),
    /// 10^(log lo + u (log hi − log lo)).
    Log(f64, f64),
    /// round(lo − ½ + u (hi − lo + 1)) clamped.
    Integer(i64, i64),
    /// The ⌊u k⌋-th of k values.
    Choice(Vec<AxisValue>),
}

impl Variable {
    /// The value at position u ∈ [0, 1].
    pub fn value(&self, u: f64) -> AxisValue {
        let u = u.clamp(0.0, 1.0);
        match &self.kind {
            VarKind::Linear(lo, hi) => AxisValue::Num(lo + u * (hi - lo)),
            VarKind::Log(lo, hi) => {
                let (a, b) = (lo.log10(), hi.log10());
                AxisValue::Num(10f64.powf(a + u * (b - a)).clamp(*lo, *hi))
            }
            VarKind::Integer(lo, hi) => {
                let span = (hi - lo + 1) as f64;
                AxisValue::Num(((*lo as f64) + (u * span).floor()).min(*hi as f64))
            }
            VarKind::Choice(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        }
    }
}

/// A validated objective or constrained quantity: a metric of the time domain or (`stat`)
/// of the stationary analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quantity {
    /// The metric.
    pub metric: Metric,
    /// Its stationary value.
    pub stat: bool,
}

impl Quantity {
    /// Its column name.
    pub fn column(&self) -> String {
        format!(
            "{}{}",
            if self.stat { "stat_" } else { "" },
            self.metric.def().name
        )
    }

    /// Its value in a row (None: not computed, or the row failed).
    pub fn of(&self, row: &Row) -> Option<f64> {
        let m: &Metrics = if self.stat {
            row.stationary.as_ref()?
        } else {
            row.time.as_ref()?
        };
        Some(m.get(self.metric)).filter(|v| v.is_finite())
    }
}

/// A validated objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Goal {
    /// What.
    pub quantity: Quantity,
    /// True when higher is better.
    pub higher: bool,
}

/// A validated constraint: quantity ≤ bound (`upper`) or ≥ bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    /// What.
    pub quantity: Quantity,
    /// True for ≤.
    pub upper: bool,
    /// The bound, in the metric's unit.
    pub bound: f64,
}

impl Constraint {
    /// Its signed margin at a value, ≤ 0 when satisfied: v − bound for ≤, bound − v for ≥.
    pub fn margin(&self, v: f64) -> f64 {
        if self.upper {
            v - self.bound
        } else {
            self.bound - v
        }
    }

    /// A margin as a violation relative to the bound's size (0 when satisfied).
    pub fn relative(&self, margin: f64) -> f64 {
        (margin / self.bound.abs().max(1e-12)).max(0.0)
    }

    /// Its violation at a value, relative to the bound's size (0 when satisfied).
    pub fn violation(&self, v: f64) -> f64 {
        self.relative(self.margin(v))
    }
}

/// A validated problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// Name.
    pub name: String,
    /// Seed.
    pub seed: u64,
    /// Algorithm.
    pub algorithm: Algorithm,
    /// Candidates per generation.
    pub population: usize,
    /// Generations after the first.
    pub generations: usize,
    /// Screening.
    pub screen: Screen,
    /// Analyses.
    pub analysis: Analysis,
    /// Hypervolume reference point, if given.
    pub reference_point: Option<Vec<f64>>,
    /// Baseline.
    pub baseline: RawConfig,
    /// Reference overrides.
    pub reference: Option<RawConfig>,
    /// Variables.
    pub variables: Vec<Variable>,
    /// Objectives.
    pub objectives: Vec<Goal>,
    /// Constraints.
    pub constraints: Vec<Constraint>,
    /// Hash of the canonical problem (outputs carry it).
    pub hash: u64,
}

/// Most candidates per generation and generations.
pub const MAX_POPULATION: u64 = 100_000;
/// Most generations.
pub const MAX_GENERATIONS: u64 = 100_000;
/// Most evaluations of one optimisation, the first population's included (about 3 GB of
/// evaluations held in memory).
pub const MAX_EVALUATIONS: u64 = 1_000_000;

/// The embedded default problem: the default sweep's design space (k_h, c_h, L_h) and
/// objectives, 600 evaluations.
pub const DEFAULT_PROBLEM: &str = r#"
# The default sweep's design space and objectives, searched by NSGA-II: 60 candidates in the
# first generation and in each of 9 more, 600 evaluations in all.
name = "paper-bench HVRS design (k_h, c_h, L_h)"
seed = 1
algorithm = "nsga2"
population = 60
generations = 9
[baseline]
preset = "paper-bench"
[reference]
kind = "traditional"
[[variable]]
param = "k_h"
min = 10000.0
max = 120000.0
scale = "log"
[[variable]]
param = "c_h"
min = 50.0
max = 2000.0
scale = "log"
[[variable]]
param = "l_h"
min = 0.002
max = 0.04
scale = "log"
[[objective]]
metric = "rms_body_acc"
[[objective]]
metric = "rms_rel_dynamic_load"
[[objective]]
metric = "rms_suspension_deflection"
[[objective]]
metric = "mean_recoverable_power"
"#;

impl Problem {
    /// Parses and validates problem TOML.
    pub fn from_toml(text: &str) -> Result<Problem, SweepError> {
        let raw: RawProblem =
            toml::from_str(text).map_err(|e| hvrs_model::raw::toml_error(text, &e))?;
        Problem::from_raw(raw)
    }

    /// The embedded default problem.
    pub fn default_problem() -> Problem {
        Problem::from_toml(DEFAULT_PROBLEM).expect("the embedded default problem is valid")
    }

    /// Validates a raw problem.
    pub fn from_raw(raw: RawProblem) -> Result<Problem, SweepError> {
        // Road files by their contents: the same problem run from another folder names them
        // otherwise, and a changed road must not be resumed with the old one's evaluations.
        let mut hashed = raw.clone();
        hvrs_model::files::road_by_content(&mut hashed.baseline);
        if let Some(c) = hashed.reference.as_mut() {
            hvrs_model::files::road_by_content(c);
        }
        for v in hashed.variables.iter_mut() {
            hvrs_model::files::roads_by_content(&v.param, v.values.iter_mut().flatten());
        }
        let canonical = toml::to_string(&hashed).unwrap_or_default();
        let hash = hvrs_model::files::fnv1a(format!("hvrs-optimize-v1\n{canonical}").as_bytes());
        let screen = raw.screen.unwrap_or_default();
        let analysis = raw.analysis.unwrap_or(match screen {
            Screen::Stationary => Analysis::Both,
            Screen::None => Analysis::Time,
        });
        if screen == Screen::Stationary && analysis != Analysis::Both {
            return Err(SweepError::spec(
                "analysis",
                "screen = \"stationary\" needs analysis = \"both\" (the stationary RMS of every candidate, the time domain of the survivors)",
            ));
        }
        let variables = variables(&raw.variables)?;
        let objectives = objectives(&raw.objectives, analysis)?;
        let constraints = raw
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| constraint(&c.expr, analysis, &format!("constraint[{i}].expr")))
            .collect::<Result<Vec<_>, _>>()?;
        if screen == Screen::Stationary {
            screenable(&objectives, &constraints)?;
        }
        let algorithm = raw.algorithm.unwrap_or(if objectives.len() == 1 {
            Algorithm::Cmaes
        } else {
            Algorithm::Nsga2
        });
        if algorithm == Algorithm::Cmaes && objectives.len() != 1 {
            return Err(SweepError::spec(
                "algorithm",
                format!(
                    "cmaes optimises one objective; {} are given (use nsga2)",
                    objectives.len()
                ),
            ));
        }
        let population = bounded(
            raw.population.unwrap_or(40),
            4,
            MAX_POPULATION,
            "population",
        )?;
        let generations = bounded(
            raw.generations.unwrap_or(20),
            0,
            MAX_GENERATIONS,
            "generations",
        )?;
        // Every evaluation stays in memory (for the front and --resume): the total is bounded.
        let evaluations = (population + population % 2) * (generations + 1);
        if evaluations > MAX_EVALUATIONS {
            return Err(SweepError::spec(
                "generations",
                format!(
                    "= {generations}: {} candidates × {} generations = {evaluations} evaluations is out of range: at most {MAX_EVALUATIONS} (fewer candidates or generations)",
                    population + population % 2,
                    generations + 1
                ),
            ));
        }
        if let Some(r) = &raw.reference_point {
            if r.len() != objectives.len() || r.iter().any(|v| !v.is_finite()) {
                return Err(SweepError::spec(
                    "reference_point",
                    format!(
                        "{} finite values for {} objectives: give one per objective",
                        r.len(),
                        objectives.len()
                    ),
                ));
            }
        }
        let problem = Problem {
            name: raw.name.clone().unwrap_or_else(|| "optimisation".into()),
            seed: raw.seed.unwrap_or(1),
            algorithm,
            population: population as usize + (population as usize % 2),
            generations: generations as usize,
            screen,
            analysis,
            reference_point: raw.reference_point.clone(),
            baseline: raw.baseline.clone(),
            reference: raw.reference.clone(),
            variables,
            objectives,
            constraints,
            hash,
        };
        if let Some(r) = &problem.reference {
            let baseline = hvrs_model::presets::resolve(&problem.baseline)?;
            crate::reads::check_reference(r, &baseline)?;
        }
        problem.check_bounds()?;
        problem.check_read()?;
        Ok(problem)
    }

    /// Refuses a variable or a baseline field over the preset that no candidate reads
    /// ([`Sweep::check_read`]): the candidates are every combination of the deciding
    /// variables' choices or bounds (`road.kind`, `control.law`, `hvrs.l_h`, …), the others at
    /// their lower bound. Not checked when there are more than 4096 combinations.
    fn check_read(&self) -> Result<(), SweepError> {
        let mut rows: Vec<Vec<AxisValue>> = vec![Vec::new()];
        for v in &self.variables {
            let values = match &v.kind {
                VarKind::Choice(c) if hvrs_model::uses::DECIDERS.contains(&v.param) => c.clone(),
                _ if hvrs_model::uses::DECIDERS.contains(&v.param) => {
                    vec![v.value(0.0), v.value(1.0)]
                }
                _ => vec![v.value(0.0)],
            };
            if rows.len().saturating_mul(values.len()) > 4096 {
                return Ok(());
            }
            rows = rows
                .iter()
                .flat_map(|r| {
                    values.iter().map(move |x| {
                        let mut r = r.clone();
                        r.push(x.clone());
                        r
                    })
                })
                .collect();
        }
        let columns = self
            .variables
            .iter()
            .enumerate()
            .map(|(k, v)| (v.name.clone(), rows.iter().map(|r| r[k].clone()).collect()))
            .collect();
        let pts = Sweep::points(
            "reads",
            &self.baseline,
            self.reference.as_ref(),
            columns,
            Analysis::Time,
        )?;
        pts.check_read(&self.baseline.given_over_preset(), |i| {
            format!("variable[{i}].param")
        })
    }

    /// The configurations at every variable's bounds must be valid: a bound outside a
    /// parameter's range is refused now, naming it, rather than as rows of failures.
    fn check_bounds(&self) -> Result<(), SweepError> {
        let stat = self.screen == Screen::Stationary
            || self.analysis == Analysis::Stationary
            || self.objectives.iter().any(|g| g.quantity.stat)
            || self.constraints.iter().any(|c| c.quantity.stat);
        for (i, v) in self.variables.iter().enumerate() {
            for (end, u) in [("min", 0.0), ("max", 1.0)] {
                let value = v.value(u);
                let pts = Sweep::points(
                    "bounds",
                    &self.baseline,
                    self.reference.as_ref(),
                    vec![(v.name.clone(), vec![value.clone()])],
                    Analysis::Time,
                )?;
                let field = || {
                    if matches!(v.kind, VarKind::Choice(_)) {
                        format!("variable[{i}].values")
                    } else {
                        format!("variable[{i}].{end}")
                    }
                };
                match pts.config_at(0) {
                    Err(e) => {
                        return Err(SweepError::spec(
                            field(),
                            format!("{} = {value}: {e}", v.name),
                        ))
                    }
                    // A semi-active damper switches: it has no stationary RMS to rank or
                    // screen by (every candidate would tie).
                    Ok(cfg) if stat && cfg.control.law != ControlLaw::Passive => {
                        // The law is this variable's, or the baseline's.
                        let field = if RawConfig::resolve_key(&v.name).ok() == Some(Param::Law) {
                            field()
                        } else {
                            "baseline.control.law".into()
                        };
                        return Err(SweepError::spec(
                            field,
                            format!(
                                "= {}: a semi-active law has no exact stationary RMS, which screen = \"stationary\" and stat_* objectives or constraints need; use time-domain ones",
                                cfg.control.law.word()
                            ),
                        ));
                    }
                    Ok(cfg) => {
                        if (i, end) == (0, "min") {
                            self.check_measured(&cfg)?;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Every objective and constraint must be measured in some candidate: one that no
    /// configuration of this problem has (a_w with the comfort metrics off, a settling time on
    /// a road without an obstacle) had every evaluation computed and none ranked. `cfg` is a
    /// candidate; a variable over a parameter that decides it leaves the question open.
    fn check_measured(&self, cfg: &hvrs_model::Config) -> Result<(), SweepError> {
        let goals = self
            .objectives
            .iter()
            .enumerate()
            .map(|(i, g)| (format!("objective[{i}].metric"), g.quantity));
        let limits = self
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| (format!("constraint[{i}].expr"), c.quantity));
        for (field, q) in goals.chain(limits) {
            let decided = q.metric.decided_by();
            if self.variables.iter().any(|v| decided.contains(&v.param)) {
                continue;
            }
            if let Some(why) = q.metric.never_in(cfg) {
                return Err(SweepError::spec(
                    field,
                    format!("{} is never measured in this problem: {why}", q.column()),
                ));
            }
        }
        Ok(())
    }

    /// Every variable must change some objective between its bounds (the others at the
    /// baseline): one whose objectives have the same bits at both (a stroke limit under
    /// stationary objectives, a bump stop's stiffness with no bump stops) would tie every
    /// candidate. Two evaluations per variable, so it is checked once per optimisation (and
    /// by an outside optimiser's set-up), not each time a problem is read.
    pub fn check_variables_matter(&self) -> Result<(), SweepError> {
        (0..self.variables.len()).try_for_each(|i| self.check_matters(i))
    }

    /// [`Problem::check_variables_matter`] for variable i.
    fn check_matters(&self, i: usize) -> Result<(), SweepError> {
        let v = &self.variables[i];
        let (lo, hi) = (v.value(0.0), v.value(1.0));
        // A choice of one value is a constant: nothing to compare.
        if lo == hi {
            return Ok(());
        }
        let pts = Sweep::points(
            "ties",
            &self.baseline,
            self.reference.as_ref(),
            vec![(v.name.clone(), vec![lo.clone(), hi.clone()])],
            self.analysis,
        )?;
        let values: Vec<Vec<f64>> = crate::rows::compute_rows(&pts, None, 0..2)
            .iter()
            .map(|r| self.minimised(r))
            .collect();
        let bits = |f: &[f64]| f.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        let [a, b] = values.as_slice() else {
            return Ok(());
        };
        if a.iter().chain(b).any(|x| !x.is_finite()) || bits(a) != bits(b) {
            return Ok(());
        }
        let why = if self.objectives.iter().all(|g| g.quantity.stat) {
            "the stationary RMS is the free linear system's (no stroke limit, stops or tyre lift-off)"
        } else {
            "the objectives have the same bits at both"
        };
        Err(SweepError::spec(
            format!("variable[{i}]"),
            format!(
                "{} changes no objective between {lo} and {hi}: {why}, so every candidate would tie; choose objectives it changes, or leave the variable out",
                v.name
            ),
        ))
    }

    /// A row's objectives as minimised values (a maximised one negated); +∞ where the row
    /// failed or the value is missing.
    pub fn minimised(&self, row: &Row) -> Vec<f64> {
        self.objectives
            .iter()
            .map(|g| match self.value(&g.quantity, row) {
                Some(v) if g.higher => -v,
                Some(v) => v,
                None => f64::INFINITY,
            })
            .collect()
    }

    /// A row's constraints as signed margins, ≤ 0 when satisfied (value − bound for ≤,
    /// bound − value for ≥); +∞ where the row failed or the value is missing.
    pub fn margins(&self, row: &Row) -> Vec<f64> {
        self.constraints
            .iter()
            .map(|c| {
                self.value(&c.quantity, row)
                    .map_or(f64::INFINITY, |v| c.margin(v))
            })
            .collect()
    }

    /// A quantity of an ok row (None for a failed row or a value not computed).
    fn value(&self, q: &Quantity, row: &Row) -> Option<f64> {
        if row.status.is_ok() {
            q.of(row)
        } else {
            None
        }
    }

    /// The zipped sweep that evaluates `positions` (each in [0, 1]^d) with `analysis`.
    pub fn sweep_of(
        &self,
        positions: &[Vec<f64>],
        analysis: Analysis,
    ) -> Result<Sweep, SweepError> {
        let columns = self
            .variables
            .iter()
            .enumerate()
            .map(|(k, v)| {
                (
                    v.name.clone(),
                    positions.iter().map(|x| v.value(x[k])).collect(),
                )
            })
            .collect();
        Sweep::points(
            &self.name,
            &self.baseline,
            self.reference.as_ref(),
            columns,
            analysis,
        )
    }
}

/// The validated variables, each parameter at most once.
fn variables(raw: &[RawVariable]) -> Result<Vec<Variable>, SweepError> {
    if raw.is_empty() {
        return Err(SweepError::spec(
            "variable",
            "no [[variable]]: give at least one",
        ));
    }
    let mut variables: Vec<Variable> = Vec::new();
    for (i, v) in raw.iter().enumerate() {
        let var = variable(v, i)?;
        if let Some(j) = variables.iter().position(|w| w.param == var.param) {
            return Err(SweepError::spec(
                format!("variable[{i}].param"),
                format!("{} is already variable[{j}]", v.param),
            ));
        }
        variables.push(var);
    }
    Ok(variables)
}

/// The validated objectives (sense defaulting to the metric's better direction), each
/// quantity at most once.
fn objectives(raw: &[RawGoal], analysis: Analysis) -> Result<Vec<Goal>, SweepError> {
    if raw.is_empty() {
        return Err(SweepError::spec(
            "objective",
            "no [[objective]]: give at least one",
        ));
    }
    let mut objectives: Vec<Goal> = Vec::new();
    for (i, g) in raw.iter().enumerate() {
        let field = format!("objective[{i}]");
        let quantity = quantity(&g.metric, analysis, &format!("{field}.metric"))?;
        let higher = match g.sense.as_deref() {
            None => quantity.metric.def().higher_is_better(),
            Some("max") => true,
            Some("min") => false,
            Some(s) => {
                return Err(SweepError::spec(
                    format!("{field}.sense"),
                    format!("'{s}': write \"min\" or \"max\""),
                ))
            }
        };
        if objectives.iter().any(|o| o.quantity == quantity) {
            return Err(SweepError::spec(
                field,
                format!("{} is named twice", g.metric),
            ));
        }
        objectives.push(Goal { quantity, higher });
    }
    Ok(objectives)
}

/// With screen = "stationary" every objective and constraint is ranked by its stationary
/// value first: each must have one.
fn screenable(objectives: &[Goal], constraints: &[Constraint]) -> Result<(), SweepError> {
    let goals = objectives
        .iter()
        .enumerate()
        .map(|(i, g)| (format!("objective[{i}].metric"), g.quantity));
    let limits = constraints
        .iter()
        .enumerate()
        .map(|(i, c)| (format!("constraint[{i}].expr"), c.quantity));
    for (field, q) in goals.chain(limits) {
        if !q.metric.def().has(STAT) {
            let what = if field.starts_with("objective") {
                "objective"
            } else {
                "constraint"
            };
            return Err(SweepError::spec(
                field,
                format!(
                    "{} has no stationary value, so screen = \"stationary\" cannot rank by it: drop the screen or this {what}",
                    q.column(),
                ),
            ));
        }
    }
    Ok(())
}

fn bounded(v: u64, lo: u64, hi: u64, field: &str) -> Result<u64, SweepError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(SweepError::spec(
            field,
            format!("= {v} is out of range: must be in {lo}..={hi}"),
        ))
    }
}

fn variable(v: &RawVariable, i: usize) -> Result<Variable, SweepError> {
    let field = |f: &str| format!("variable[{i}].{f}");
    let param = RawConfig::resolve_key(&v.param)
        .map_err(|e| SweepError::spec(field("param"), e.to_string()))?;
    // The run's own settings and the road's realisation: an optimum over them is the run that
    // scores best (the shortest, the coarsest step, the luckiest road), not a design.
    let def = param.def();
    if def.section == hvrs_model::params::Section::Sim || param == Param::Seed {
        return Err(SweepError::spec(
            field("param"),
            format!(
                "{} is a setting of the run, not of the suspension: an optimum over it would be the run that scores best (the shortest, the coarsest step, the luckiest road), not a better design; fix it in [baseline]",
                def.dotted()
            ),
        ));
    }
    let kind = match (&v.values, v.min, v.max) {
        (Some(_), None, None) if v.scale.is_some() => {
            let word = match v.scale.unwrap_or_default() {
                VarScale::Linear => "linear",
                VarScale::Log => "log",
                VarScale::Integer => "integer",
            };
            return Err(SweepError::spec(
                field("scale"),
                format!("= \"{word}\" spaces the range between min and max; listed values are taken as listed: leave it out"),
            ));
        }
        (Some(vs), None, None) => {
            if vs.is_empty() {
                return Err(SweepError::spec(
                    field("values"),
                    "is empty: give at least one value",
                ));
            }
            VarKind::Choice(
                vs.iter()
                    .map(|t| match t {
                        toml::Value::Integer(n) => AxisValue::Num(*n as f64),
                        toml::Value::Float(x) => AxisValue::Num(*x),
                        toml::Value::String(s) => AxisValue::Text(s.clone()),
                        toml::Value::Boolean(b) => AxisValue::Text(b.to_string()),
                        _ => AxisValue::Text(t.to_string()),
                    })
                    .collect(),
            )
        }
        (Some(_), _, _) => {
            return Err(SweepError::spec(
                field("values"),
                "give either values or min and max, not both",
            ))
        }
        (None, Some(lo), Some(hi)) => {
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(SweepError::spec(
                    field("max"),
                    format!(
                        "= {} for {}: the bounds must be finite with max > min = {}",
                        num(hi),
                        v.param,
                        num(lo)
                    ),
                ));
            }
            match v.scale.unwrap_or_default() {
                VarScale::Linear => VarKind::Linear(lo, hi),
                VarScale::Log if lo > 0.0 => VarKind::Log(lo, hi),
                VarScale::Log => {
                    return Err(SweepError::spec(
                        field("min"),
                        format!("= {} for {}: a log scale needs min > 0", num(lo), v.param),
                    ))
                }
                VarScale::Integer if lo.fract() == 0.0 && hi.fract() == 0.0 && hi.abs() < 1e15 => {
                    VarKind::Integer(lo as i64, hi as i64)
                }
                VarScale::Integer => {
                    return Err(SweepError::spec(
                        field("min"),
                        format!(
                            "an integer variable needs whole bounds, got {} and {}",
                            num(lo),
                            num(hi)
                        ),
                    ))
                }
            }
        }
        _ => {
            return Err(SweepError::spec(
                field("min"),
                "give min and max (with an optional scale), or values",
            ))
        }
    };
    Ok(Variable {
        name: v.param.clone(),
        param,
        kind,
    })
}

/// A metric name (`stat_` for the stationary value) checked against the analyses run.
fn quantity(name: &str, analysis: Analysis, field: &str) -> Result<Quantity, SweepError> {
    let (stat, bare) = match name.trim().strip_prefix("stat_") {
        Some(b) => (true, b),
        None => (false, name.trim()),
    };
    let metric = Metric::lookup(bare).ok_or_else(|| {
        let known: Vec<&str> = METRICS.iter().map(|d| d.name).collect();
        SweepError::spec(
            field,
            format!("'{name}' is not a metric; one of {}", known.join(", ")),
        )
    })?;
    let d = metric.def();
    let ok = if stat {
        d.has(STAT) && matches!(analysis, Analysis::Stationary | Analysis::Both)
    } else {
        d.has(TIME) && matches!(analysis, Analysis::Time | Analysis::Both)
    };
    if !ok {
        return Err(SweepError::spec(
            field,
            format!(
                "{name} is not produced by analysis = \"{}\"",
                match analysis {
                    Analysis::Time => "time",
                    Analysis::Stationary => "stationary",
                    Analysis::Both => "both",
                }
            ),
        ));
    }
    Ok(Quantity { metric, stat })
}

/// `metric <= value` or `metric >= value`.
fn constraint(expr: &str, analysis: Analysis, field: &str) -> Result<Constraint, SweepError> {
    let (name, upper, bound) = if let Some((a, b)) = expr.split_once("<=") {
        (a, true, b)
    } else if let Some((a, b)) = expr.split_once(">=") {
        (a, false, b)
    } else {
        return Err(SweepError::spec(
            field,
            format!("'{expr}': write \"metric <= value\" or \"metric >= value\""),
        ));
    };
    let bound: f64 = bound.trim().parse().map_err(|_| {
        SweepError::spec(
            field,
            format!("'{expr}': '{}' is not a number", bound.trim()),
        )
    })?;
    if !bound.is_finite() {
        return Err(SweepError::spec(
            field,
            format!("'{expr}': the bound must be finite"),
        ));
    }
    Ok(Constraint {
        quantity: quantity(name, analysis, field)?,
        upper,
        bound,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_problem_is_valid_and_bad_problems_name_their_field() {
        let p = Problem::default_problem();
        assert_eq!(p.variables.len(), 3);
        assert_eq!(p.objectives.len(), 4);
        assert_eq!(p.algorithm, Algorithm::Nsga2);
        let base = "[baseline]\npreset = \"paper-bench\"\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n";
        assert_eq!(
            Problem::from_toml(base).expect("ok").algorithm,
            Algorithm::Cmaes
        );
        for (bad, words) in [
            (base.replace("min = 1e4", "min = -1e4"), "variable[0].min"),
            (base.replace("max = 1e5", "max = 1e3"), "variable[0].max"),
            (base.replace("rms_body_acc", "bogus"), "objective[0].metric"),
            (
                format!("{base}[[constraint]]\nexpr = \"rms_suspension_deflection < 0.01\"\n"),
                "constraint[0].expr",
            ),
            (format!("population = 2\n{base}"), "population"),
        ] {
            let e = Problem::from_toml(&bad).expect_err(words).to_string();
            assert!(e.contains(words), "{e}");
        }
        // The run's settings and the road's realisation are no design variables: the optimum
        // over a seed is the luckiest road, over t_end or dt the run that scores best.
        for (param, dotted) in [
            ("seed", "road.seed"),
            ("road.seed", "road.seed"),
            ("t_end", "sim.t_end"),
            ("dt", "sim.dt"),
            ("sim.t_warmup", "sim.t_warmup"),
        ] {
            let bad = base
                .replace("\"k_h\"", &format!("\"{param}\""))
                .replace("min = 1e4\nmax = 1e5", "min = 1\nmax = 5");
            let e = Problem::from_toml(&bad).expect_err(param).to_string();
            assert!(
                e.contains(&format!(
                    "variable[0].param: {dotted} is a setting of the run, not of the suspension"
                )),
                "{e}"
            );
        }
        // An operating condition stays a variable (the worst speed of a design, say).
        let speed = base
            .replace("\"k_h\"", "\"speed_kmh\"")
            .replace("min = 1e4\nmax = 1e5", "min = 30\nmax = 90");
        assert!(Problem::from_toml(&speed).is_ok());
        let v = Variable {
            name: "x".into(),
            param: Param::KH,
            kind: VarKind::Integer(1, 3),
        };
        let vals: Vec<String> = [0.0, 0.34, 0.67, 1.0]
            .iter()
            .map(|&u| v.value(u).to_string())
            .collect();
        assert_eq!(vals, ["1", "2", "3", "3"]);
        let c = Constraint {
            quantity: Quantity {
                metric: Metric::impacts,
                stat: false,
            },
            upper: true,
            bound: 10.0,
        };
        assert_eq!(c.violation(5.0), 0.0);
        assert!((c.violation(15.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_quantity_no_candidate_has_is_refused_unless_a_variable_decides_it() {
        let problem = |sim: &str, variable: &str, metric: &str| {
            Problem::from_toml(&format!(
                "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\n{sim}\n[[variable]]\n{variable}\n[[objective]]\nmetric = \"{metric}\"\n[[objective]]\nmetric = \"rms_body_acc\"\n"
            ))
        };
        let k_h = "param = \"k_h\"\nmin = 1e4\nmax = 1e5";
        for (sim, metric, why) in [
            (
                "comfort = false",
                "rms_body_acc_wk",
                "the comfort metrics are off",
            ),
            (
                "comfort = false",
                "crest_factor_wk",
                "the comfort metrics are off",
            ),
            (
                "t_end = 1.5\nt_warmup = 1.0",
                "mtvv_wk",
                "counted for 0.5 s after its warm-up",
            ),
            (
                "t_end = 5.0",
                "settling_time",
                "(road.kind = iso-filtered) has no obstacle",
            ),
        ] {
            let e = problem(sim, k_h, metric).expect_err(metric).to_string();
            assert!(
                e.starts_with(&format!(
                    "objective[0].metric: {metric} is never measured in this problem: "
                )) && e.contains(why),
                "{e}"
            );
        }
        // What decides those (the run's length, the comfort switch) is a setting of the run,
        // no design variable; the run long enough, they are measured.
        let t_end = "param = \"t_end\"\nmin = 1.5\nmax = 3.0";
        let comfort = "param = \"comfort\"\nvalues = [false, true]";
        for (sim, variable, metric) in [
            ("t_end = 1.5\nt_warmup = 1.0", t_end, "mtvv_wk"),
            ("comfort = false", comfort, "vdv_wk"),
        ] {
            let e = problem(sim, variable, metric)
                .expect_err(metric)
                .to_string();
            assert!(
                e.contains("is a setting of the run, not of the suspension"),
                "{e}"
            );
        }
        assert!(problem("t_end = 2.5\nt_warmup = 1.0", k_h, "mtvv_wk").is_ok());
        assert!(problem("t_end = 5.0", k_h, "vdv_wk").is_ok());
    }
}
