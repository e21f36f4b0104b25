//! What a sweep's summary and Pareto front optimise: metrics with a direction, from the spec's
//! `objectives = [...]` ("rms_body_acc_wk", "max:mean_recoverable_power", "min:impacts") or
//! the schema's defaults. An objective named without a direction takes the metric's own (power
//! and energy higher, everything else lower).

use hvrs_integrator::metrics::{STAT, TIME};
use hvrs_integrator::{Metric, METRICS};

use crate::analysis::Analysis;
use crate::error::SweepError;

/// Most objectives a spec may name.
pub const MAX_OBJECTIVES: usize = 8;

/// One objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Objective {
    /// The metric.
    pub metric: Metric,
    /// True when higher is better.
    pub higher: bool,
}

impl Objective {
    /// The metric's column name (without the `stat_` prefix).
    pub fn name(&self) -> &'static str {
        self.metric.def().name
    }

    /// As a spec writes it: `max:name` or `min:name`.
    pub fn spelled(&self) -> String {
        format!(
            "{}:{}",
            if self.higher { "max" } else { "min" },
            self.name()
        )
    }
}

/// The schema's default objectives (σ z̈_s, σ F_d/G_j, σ s_d lower; recoverable power higher).
pub fn defaults() -> Vec<Objective> {
    METRICS
        .iter()
        .filter_map(|d| {
            d.objective().map(|higher| Objective {
                metric: d.id,
                higher,
            })
        })
        .collect()
}

/// The objectives a spec names, checked against the metrics its analysis produces.
pub fn parse(names: &[String], analysis: Analysis) -> Result<Vec<Objective>, SweepError> {
    let field = |i: usize| format!("objectives[{i}]");
    if names.is_empty() || names.len() > MAX_OBJECTIVES {
        return Err(SweepError::spec(
            "objectives",
            format!(
                "{} objectives given; name 1 to {MAX_OBJECTIVES} metrics",
                names.len()
            ),
        ));
    }
    let mut out: Vec<Objective> = Vec::new();
    for (i, text) in names.iter().enumerate() {
        let (dir, name) = match text.split_once(':') {
            Some((d, n)) => (Some(d.trim()), n.trim()),
            None => (None, text.trim()),
        };
        let Some(metric) = Metric::lookup(name) else {
            let known: Vec<&str> = METRICS.iter().map(|d| d.name).collect();
            return Err(SweepError::spec(
                field(i),
                format!("'{name}' is not a metric; one of {}", known.join(", ")),
            ));
        };
        let d = metric.def();
        let higher = match dir {
            None => d.higher_is_better(),
            Some("max") => true,
            Some("min") => false,
            Some(other) => {
                return Err(SweepError::spec(
                    field(i),
                    format!("direction '{other}' in '{text}': write max:{name} or min:{name}"),
                ))
            }
        };
        let needs = match analysis {
            Analysis::Stationary => STAT,
            Analysis::Time | Analysis::Both => TIME,
        };
        if !d.has(needs) {
            return Err(SweepError::spec(
                field(i),
                format!(
                    "{name} is not produced by the {} analysis this sweep runs",
                    if needs == STAT {
                        "stationary"
                    } else {
                        "time-domain"
                    }
                ),
            ));
        }
        if let Some(j) = out.iter().position(|o| o.metric == metric) {
            return Err(SweepError::spec(
                field(i),
                format!("{name} is already objectives[{j}]"),
            ));
        }
        out.push(Objective { metric, higher });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_take_the_metrics_direction_unless_given() {
        let o = parse(
            &[
                "rms_body_acc_wk".into(),
                "recoverable_energy".into(),
                "max:impacts".into(),
            ],
            Analysis::Time,
        )
        .expect("valid");
        assert_eq!(
            o.iter().map(|o| o.higher).collect::<Vec<_>>(),
            [false, true, true]
        );
        assert_eq!(o[0].spelled(), "min:rms_body_acc_wk");
        for (bad, words) in [
            (
                vec!["rms_body_acc_wk".to_string(), "rms_body_acc_wk".into()],
                "already",
            ),
            (vec!["bogus".into()], "not a metric"),
            (vec!["up:impacts".into()], "direction"),
            (vec![], "1 to"),
        ] {
            let e = parse(&bad, Analysis::Time)
                .expect_err("refused")
                .to_string();
            assert!(e.contains(words) && e.contains("objectives"), "{e}");
        }
        let e = parse(&["vdv_wk".into()], Analysis::Stationary).expect_err("time only");
        assert!(e.to_string().contains("stationary"), "{e}");
        assert_eq!(defaults().len(), 4);
    }
}
