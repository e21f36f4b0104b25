//! Refuses a sweep that gives a value none of its configurations reads ([`hvrs_model::uses`]):
//! an axis over it would repeat every row, and a baseline field over the preset would change
//! nothing without a word. A sweep over what decides (`road.kind`, `control.law`, …) may read in
//! some rows what the baseline alone ignores: one configuration per combination of the deciding
//! axes' values answers.

use hvrs_model::uses::{ignored, DECIDERS};
use hvrs_model::{Config, Param, RawConfig};

use crate::spec::{AxisValue, Combine, Sweep};
use crate::SweepError;

/// Most combinations of deciding values looked at; a sweep with more is not checked.
const MAX_COMBINATIONS: usize = 4096;
/// Most rows of a zipped sweep scanned for its combinations; a longer one is not checked.
const MAX_ZIP_SCAN: u64 = 1 << 20;

/// Validates a reference (`overrides` over `baseline`) and refuses an override it does not read
/// (`control.c_sky` under the passive law would make the reference the baseline).
pub(crate) fn check_reference(
    overrides: &RawConfig,
    baseline: &RawConfig,
) -> Result<(), SweepError> {
    let mut r = overrides.clone().over(baseline);
    r.preset = None;
    let at = |e: hvrs_model::ModelError| SweepError::spec("reference", e.to_string());
    let cfg = Config::from_raw(&r).map_err(at)?;
    let given = overrides.given();
    hvrs_model::uses::refuse_ignored(&r, &cfg, given).map_err(at)
}

impl Sweep {
    /// Refuses an axis, a `given` baseline field (one the user set over a preset) or one road
    /// per configuration that no configuration of this sweep reads, naming it and why; axis k
    /// is named `axis(k)` (`axis[k].param` in a spec, `variable[k].param` in a problem).
    pub fn check_read(
        &self,
        given: &[Param],
        axis: impl Fn(usize) -> String,
    ) -> Result<(), SweepError> {
        let Some(configs) = self.deciding_configs() else {
            return Ok(());
        };
        let Some((raw0, cfg0)) = configs.first() else {
            return Ok(());
        };
        let read = |p: Param| configs.iter().any(|(r, c)| ignored(r, c, p).is_none());
        let why = |p: Param| ignored(raw0, cfg0, p).unwrap_or_default();
        if let Some((i, a)) = self.axes.iter().enumerate().find(|(_, a)| !read(a.param)) {
            return Err(SweepError::spec(
                axis(i),
                format!(
                    "{} is read by no configuration: {}, so every value of it gives the same rows; leave it out",
                    a.param.def().dotted(),
                    why(a.param),
                ),
            ));
        }
        let swept = |p: Param| self.axes.iter().any(|a| a.param == p);
        if let Some(p) = given.iter().copied().find(|p| !swept(*p) && !read(*p)) {
            let value = self
                .baseline
                .get(p)
                .map_or_else(String::new, ToString::to_string);
            return Err(SweepError::spec(
                format!("baseline.{}", p.def().dotted()),
                format!(
                    "= {value} is read by no configuration: {}; leave it out",
                    why(p)
                ),
            ));
        }
        if self.road_per_config && !read(Param::Seed) {
            return Err(SweepError::spec(
                "road_per_config",
                format!(
                    "= true gives each configuration its own road.seed, which no configuration reads: {}; leave it out",
                    why(Param::Seed)
                ),
            ));
        }
        Ok(())
    }

    /// One valid configuration per combination of the deciding axes' values (a row that has
    /// it); None when there are too many to look at.
    fn deciding_configs(&self) -> Option<Vec<(RawConfig, Config)>> {
        if self.count == 0 {
            return Some(Vec::new());
        }
        let deciding: Vec<usize> = (0..self.axes.len())
            .filter(|k| DECIDERS.contains(&self.axes[*k].param))
            .collect();
        let rows: Vec<u64> = match self.combine {
            Combine::Grid => self.grid_rows(&deciding)?,
            Combine::Zip => self.zip_rows(&deciding)?,
        };
        Some(
            rows.into_iter()
                .filter_map(|i| {
                    let raw = self.raw_at(i).ok()?;
                    let cfg = Config::from_raw(&raw).ok()?;
                    Some((raw, cfg))
                })
                .collect(),
        )
    }

    /// The rows of a grid that take every combination of the deciding axes' values, the other
    /// axes at their first value.
    fn grid_rows(&self, deciding: &[usize]) -> Option<Vec<u64>> {
        let mut rows = vec![0u64];
        for &k in deciding {
            let n = self.axes[k].values.len();
            if rows.len().saturating_mul(n) > MAX_COMBINATIONS {
                return None;
            }
            let stride: u64 = self.axes[k + 1..]
                .iter()
                .map(|a| a.values.len() as u64)
                .product();
            rows = rows
                .iter()
                .flat_map(|r| (0..n as u64).map(move |d| r + d * stride))
                .collect();
        }
        Some(rows)
    }

    /// The first row of a zipped sweep with each combination of the deciding axes' values.
    fn zip_rows(&self, deciding: &[usize]) -> Option<Vec<u64>> {
        if deciding.is_empty() {
            return Some(vec![0]);
        }
        if self.count > MAX_ZIP_SCAN {
            return None;
        }
        let mut seen = std::collections::HashSet::new();
        let mut rows = Vec::new();
        for i in 0..self.count {
            let combo: Vec<(u64, &str)> = deciding
                .iter()
                .map(|&k| value_key(self.value_at(i, k)))
                .collect();
            if !seen.contains(&combo) {
                if seen.len() == MAX_COMBINATIONS {
                    return None;
                }
                seen.insert(combo);
                rows.push(i);
            }
        }
        Some(rows)
    }
}

/// An axis value as a hashable key (a number by its bits).
fn value_key(v: &AxisValue) -> (u64, &str) {
    match v {
        AxisValue::Num(x) => (x.to_bits(), ""),
        AxisValue::Text(t) => (0, t.as_str()),
    }
}
