//! Arbitrary design points through the sweep engine: a list of values per parameter becomes a
//! zipped sweep (not checked value by value: a point outside a parameter's range is a row
//! `invalid: …`, as a failing configuration of a sweep), run on all threads with the SIMD
//! batches, rows in the points' order. `hvrs optimize` evaluates its generations this way,
//! and Python's `hvrs.evaluate` is this call.

use hvrs_model::files::fnv1a;
use hvrs_model::{presets, Config, RawConfig};

use crate::driver::Prepared;
use crate::error::SweepError;
use crate::rows::{Reference, Row};
use crate::spec::{Analysis, Axis, AxisValue, Combine, Sweep};

/// Most points one evaluation takes (it holds their rows in memory).
pub const MAX_POINTS: usize = 10_000_000;

impl Sweep {
    /// The zipped sweep of `points` (one column of values per named parameter) on a baseline,
    /// the reference of the relative changes being `reference` over the baseline (or the
    /// baseline). No frequency summary.
    pub fn points(
        name: &str,
        baseline: &RawConfig,
        reference: Option<&RawConfig>,
        columns: Vec<(String, Vec<AxisValue>)>,
        analysis: Analysis,
    ) -> Result<Sweep, SweepError> {
        let base = presets::resolve(baseline)?.into_owned();
        Config::from_raw(&base).map_err(|e| SweepError::spec("baseline", e.to_string()))?;
        let reference = match reference {
            Some(r) => {
                let mut r = r.clone().over(&base);
                r.preset = None;
                Config::from_raw(&r).map_err(|e| SweepError::spec("reference", e.to_string()))?;
                r
            }
            None => base.clone(),
        };
        let count = columns.first().map_or(0, |c| c.1.len());
        if count > MAX_POINTS {
            return Err(SweepError::spec(
                "points",
                format!("{count} points in one evaluation; at most {MAX_POINTS}"),
            ));
        }
        let mut axes = Vec::with_capacity(columns.len());
        let mut text = format!("hvrs-points-v1\n{}\n", base.to_toml());
        for (i, (name, values)) in columns.into_iter().enumerate() {
            let param = RawConfig::resolve_key(&name)
                .map_err(|e| SweepError::spec(format!("points[{i}]"), e.to_string()))?;
            if values.len() != count {
                return Err(SweepError::spec(
                    format!("points[{i}]"),
                    format!(
                        "{name} has {} values where the first has {count}",
                        values.len()
                    ),
                ));
            }
            if let Some(j) = axes.iter().position(|a: &Axis| a.param == param) {
                return Err(SweepError::spec(
                    format!("points[{i}]"),
                    format!("{name} is already points[{j}]"),
                ));
            }
            text.push_str(&name);
            for v in &values {
                text.push(',');
                text.push_str(&v.to_string());
            }
            text.push('\n');
            axes.push(Axis {
                name,
                param,
                values,
            });
        }
        Ok(Sweep {
            name: name.into(),
            inputs: Vec::new(),
            baseline: base,
            reference,
            axes,
            combine: Combine::Zip,
            analysis,
            road_per_config: false,
            frequencies: false,
            objectives: crate::objectives::defaults(),
            count: count as u64,
            hash: fnv1a(text.as_bytes()),
        })
    }

    /// For points of a stationary analysis evaluated as given (Python's `hvrs.evaluate`), what
    /// a stationary sweep refuses: a part the free linear system leaves out among the
    /// baseline's parameters the caller gave (`given`, values in `raw`) or in a column, a
    /// column over a setting of the run. An l_h per point had given the free system's row for
    /// each, every one `ok`. (The optimiser says it its own way: a variable that changes no
    /// objective.)
    pub fn check_stationary_points(
        &self,
        given: &[hvrs_model::params::Param],
        raw: &RawConfig,
    ) -> Result<(), SweepError> {
        if self.analysis != Analysis::Stationary {
            return Ok(());
        }
        let cfg = Config::from_raw(&self.baseline)
            .map_err(|e| SweepError::spec("baseline", e.to_string()))?;
        crate::spec::check_stationary(given, raw, &cfg, &self.axes, |i| format!("points[{i}]"))
    }
}

/// The rows of every point of a points sweep, on the current thread pool, in order, with
/// the reference's metrics (for the relative changes).
pub fn evaluate(sweep: &Sweep) -> Result<(Vec<Row>, Reference), SweepError> {
    let prepared = Prepared::new(sweep)?;
    // Chunks of a few batches each: enough to keep every thread's lanes full.
    let chunk = (sweep.count / (4 * rayon::current_num_threads() as u64).max(1)).clamp(8, 256);
    Ok((prepared.rows(0..sweep.count, chunk), prepared.reference))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_give_the_rows_of_the_same_configurations_in_a_sweep() {
        let base = presets::preset("paper-bench").expect("preset");
        let mut base = base;
        base.set_str("t_end", "1").expect("t_end");
        let pts = Sweep::points(
            "p",
            &base,
            None,
            vec![
                (
                    "k_h".into(),
                    vec![AxisValue::Num(20000.0), AxisValue::Num(-5.0)],
                ),
                (
                    "c_h".into(),
                    vec![AxisValue::Num(300.0), AxisValue::Num(300.0)],
                ),
            ],
            Analysis::Time,
        )
        .expect("points");
        let (rows, _) = evaluate(&pts).expect("rows");
        assert_eq!(rows.len(), 2);
        assert!(rows[0].status.is_ok());
        // Out of range: a row with the reason, not a refused evaluation.
        assert_eq!(rows[1].status.kind(), "invalid");
        let mut one = base.clone();
        one.set_str("k_h", "20000").expect("k_h");
        one.set_str("c_h", "300").expect("c_h");
        let single = crate::rows::run_single(
            &Config::from_raw(&presets::resolve(&one).expect("resolve")).expect("cfg"),
            None,
        )
        .expect("run");
        // The shared road of the baseline and a configuration's own road are the same here.
        assert_eq!(rows[0].time.expect("time"), single);
    }
}
