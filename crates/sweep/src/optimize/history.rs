//! `FRONT.history.csv`: the hypervolume of an optimisation's front after each generation,
//! written at the end of a run and read back (checked) for `hvrs plot convergence`. The front
//! is that of every feasible evaluation so far, below one reference point, so its
//! hypervolume never falls and the evaluations never go back.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::spec::{Problem, MAX_EVALUATIONS, MAX_GENERATIONS};
use super::Progress;
use crate::error::SweepError;
use crate::sink::partial_path;
use crate::table::{Bounded, LineEncoder};

/// The history's columns, in order.
const HEADER: [&str; 4] = ["generation", "evaluations", "front_size", "hypervolume"];

/// How far a hypervolume may fall from one generation to the next and still be the same
/// front's, relative to the largest so far (the sums of boxes round differently as the
/// front grows).
const FALL_TOLERANCE: f64 = 1e-9;

/// Writes the history of a run with the final reference point (temporary file, then rename).
pub(super) fn write(
    path: &Path,
    history: &[Progress],
    reference: &[f64],
    problem: &Problem,
) -> Result<(), SweepError> {
    let tmp = partial_path(path);
    let mut enc = LineEncoder::default();
    enc.push(HEADER);
    for h in history {
        enc.push([
            h.generation.to_string(),
            h.evaluations.to_string(),
            h.front.to_string(),
            h.hypervolume.map(hvrs_model::fmt::num).unwrap_or_default(),
        ]);
    }
    let names: Vec<String> = problem
        .objectives
        .iter()
        .map(|g| g.quantity.column())
        .collect();
    let reference: Vec<String> = reference.iter().map(|v| hvrs_model::fmt::num(*v)).collect();
    let head = format!(
        "{} below the reference point ({}) = ({})\n",
        hvrs_model::files::HISTORY_FIRST_LINE,
        names.join(", "),
        reference.join(", ")
    );
    let text = [head.into_bytes(), enc.finish()].concat();
    let result = std::fs::write(&tmp, text)
        .map_err(|e| SweepError::io("write", &tmp, e))
        .and_then(|_| std::fs::rename(&tmp, path).map_err(|e| SweepError::io("create", path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Reads a history as [`write`] wrote it, refusing anything else: another file, a damaged or
/// edited one (a generation out of order, evaluations that go back, a front larger than the
/// evaluations, a hypervolume that is negative, not finite or falls).
pub fn read(path: &Path) -> Result<Vec<Progress>, SweepError> {
    let bad = |message: String| SweepError::table(path, message);
    let file = std::fs::File::open(path).map_err(|e| SweepError::io("read", path, e))?;
    let mut lines = BufReader::new(Bounded::new(file)).lines();
    let mut next = |what: &str| -> Result<Option<String>, SweepError> {
        lines
            .next()
            .transpose()
            .map_err(|e| bad(format!("cannot read its {what}: {e}")))
    };
    let first = next("first line")?.unwrap_or_default();
    if !first.starts_with(hvrs_model::files::HISTORY_FIRST_LINE) {
        return Err(bad(format!(
            "not the hypervolume history hvrs optimize writes (its first line begins '{}'): give the front written by hvrs optimize --out, or its .history.csv",
            hvrs_model::files::HISTORY_FIRST_LINE
        )));
    }
    let header = next("header")?.unwrap_or_default();
    if header.trim_end() != HEADER.join(",") {
        return Err(bad(format!(
            "its header is '{}', expected '{}'",
            header.trim_end(),
            HEADER.join(",")
        )));
    }
    let mut out: Vec<Progress> = Vec::new();
    let mut peak = 0.0f64;
    while let Some(line) = next("rows")? {
        let line_no = out.len() + 3;
        let at = |what: String| bad(format!("line {line_no}: {what}"));
        if out.len() as u64 > MAX_GENERATIONS {
            return Err(at(format!(
                "more than {} generations (at most {MAX_GENERATIONS} + 1)",
                MAX_GENERATIONS + 1
            )));
        }
        let fields: Vec<&str> = line.trim_end().split(',').collect();
        let [generation, evaluations, front, hypervolume] = fields[..] else {
            return Err(at(format!(
                "{} fields, expected {} ({})",
                fields.len(),
                HEADER.len(),
                HEADER.join(",")
            )));
        };
        let count = |name: &str, v: &str, max: u64| -> Result<usize, SweepError> {
            v.parse::<u64>()
                .ok()
                .filter(|&n| n <= max)
                .map(|n| n as usize)
                .ok_or_else(|| {
                    at(format!(
                        "{name} = '{v}' must be a whole number in [0, {max}]"
                    ))
                })
        };
        let generation = count("generation", generation, MAX_GENERATIONS)?;
        if generation != out.len() {
            return Err(at(format!(
                "generation = {generation}, expected {} (the generations in order from 0)",
                out.len()
            )));
        }
        let evaluations = count("evaluations", evaluations, MAX_EVALUATIONS)?;
        let before = out.last().map_or(0, |p| p.evaluations);
        if evaluations < before {
            return Err(at(format!(
                "evaluations = {evaluations} is fewer than the {before} of the generation before (they only add up)"
            )));
        }
        let front = count("front_size", front, evaluations as u64)?;
        let hypervolume = match hypervolume {
            "" => None,
            v => {
                let h: f64 = v
                    .parse()
                    .ok()
                    .filter(|h: &f64| h.is_finite() && *h >= 0.0)
                    .ok_or_else(|| {
                        at(format!(
                            "hypervolume = '{v}' must be a finite number ≥ 0 (or empty)"
                        ))
                    })?;
                if h < peak - FALL_TOLERANCE * peak {
                    return Err(at(format!(
                        "hypervolume = {h} is below the {peak} of an earlier generation (the front of every evaluation so far never loses volume)"
                    )));
                }
                peak = peak.max(h);
                Some(h)
            }
        };
        out.push(Progress {
            generation,
            generations: 0,
            evaluations,
            front,
            hypervolume,
        });
    }
    if out.is_empty() {
        return Err(bad("no generation in it".into()));
    }
    let total = out.len();
    for p in &mut out {
        p.generations = total;
    }
    Ok(out)
}

/// [`read`] of in-memory text (through a file of its own in the temporary folder).
#[cfg(test)]
fn read_text(text: &str) -> Result<Vec<Progress>, SweepError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("hvrs-{}-{n}.history.csv", std::process::id()));
    std::fs::write(&path, text).map_err(|e| SweepError::io("write", &path, e))?;
    let r = read(&path);
    let _ = std::fs::remove_file(&path);
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "# hypervolume of the front below the reference point (a, b) = (1, 2)\ngeneration,evaluations,front_size,hypervolume\n";

    #[test]
    fn a_history_reads_back_and_a_damaged_one_is_refused_naming_the_line() {
        let good = format!("{HEAD}0,8,6,0.5\n1,16,12,0.75\n2,16,12,0.75\n3,24,3,\n");
        let h = read_text(&good).expect("reads");
        assert_eq!(h.len(), 4);
        assert_eq!(h[1].evaluations, 16);
        assert_eq!(h[3].hypervolume, None);
        assert!(h.iter().all(|p| p.generations == 4));
        for (rows, words) in [
            (
                "0,8,6,NaN\n",
                "line 3: hypervolume = 'NaN' must be a finite number",
            ),
            ("0,8,6,-5\n", "hypervolume = '-5'"),
            ("0,8,6,inf\n", "hypervolume = 'inf'"),
            (
                "0,8,6,0.5\n1,16,6,0.4\n",
                "line 4: hypervolume = 0.4 is below the 0.5",
            ),
            ("0,-8,6,0.5\n", "evaluations = '-8' must be a whole number"),
            (
                "0,8,6,0.5\n1,4,3,0.5\n",
                "evaluations = 4 is fewer than the 8",
            ),
            (
                "0,8,99,0.5\n",
                "front_size = '99' must be a whole number in [0, 8]",
            ),
            ("1,8,6,0.5\n", "generation = 1, expected 0"),
            ("0,8,6\n", "3 fields, expected 4"),
            ("", "no generation in it"),
        ] {
            let e = read_text(&format!("{HEAD}{rows}"))
                .expect_err(rows)
                .to_string();
            assert!(e.contains(words), "{rows:?}: {e}");
        }
        let e = read_text("index,freq_hz\n1,2\n")
            .expect_err("foreign")
            .to_string();
        assert!(e.contains("not the hypervolume history"), "{e}");
        let e = read_text(&HEAD.replace("front_size", "size"))
            .expect_err("header")
            .to_string();
        assert!(e.contains("its header is"), "{e}");
    }
}
