//! `hvrs optimize`: the best designs instead of a grid. Each generation of candidates is one
//! batch through the sweep engine (all threads, SIMD lanes), optionally screened by the exact
//! stationary RMS first. Every evaluation is a row of `FRONT.evals.csv`, appended and synced
//! generation by generation; the front of all feasible evaluations goes to `FRONT.csv` and
//! the hypervolume per generation to `FRONT.history.csv`. A resumed run replays the recorded
//! evaluations (checking that they are this problem's) and continues: the optimiser sees the
//! same numbers, so the files come out byte for byte as without the interruption.

pub mod cmaes;
pub mod history;
pub mod hypervolume;
pub mod nsga2;
pub mod spec;

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::columns::{cells, layout, Cell, Column};
use crate::error::SweepError;
use crate::sink::{partial_path, OutputLock};
use crate::spec::Analysis;
use crate::status::Status;
use crate::table::{finish_table, LineEncoder, TableReader};

use nsga2::Point;
use spec::{Algorithm, Problem, Screen};

/// What `run` reports after each generation.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Generation just finished (0 is the first).
    pub generation: usize,
    /// Generations in all (the first included).
    pub generations: usize,
    /// Evaluations so far.
    pub evaluations: usize,
    /// Feasible points on the front.
    pub front: usize,
    /// Its hypervolume (None: more than four objectives and too many points).
    pub hypervolume: Option<f64>,
}

/// What a finished optimisation leaves.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Evaluations (time-domain runs, or stationary ones for a stationary problem).
    pub evaluations: usize,
    /// Of which replayed from an earlier run's file.
    pub reused: usize,
    /// Damaged rows of that file dropped and computed again, with the reason for the first.
    pub dropped: Option<(usize, String)>,
    /// Candidates screened out by their stationary RMS.
    pub screened: usize,
    /// Per generation.
    pub history: Vec<Progress>,
    /// The hypervolume's reference point, per objective in its unit.
    pub reference_point: Vec<f64>,
    /// Evaluation indices on the front.
    pub front: Vec<usize>,
    /// Per objective: (column, best value, evaluation index).
    pub best: Vec<(String, f64, usize)>,
    /// Why evaluations are not feasible, so that an empty front says why.
    pub infeasible: Infeasible,
    /// The files written.
    pub files: [PathBuf; 3],
}

/// The evaluations that are not feasible, by reason.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Infeasible {
    /// Failed runs, or runs without a value of some objective or constrained metric.
    pub unusable: usize,
    /// Runs that violate a constraint.
    pub violating: usize,
    /// The violating run with the least violation: (evaluation index, Σ violation relative to
    /// each bound's size).
    pub least: Option<(usize, f64)>,
}

impl Infeasible {
    /// Counts the reasons over points.
    fn of<'a>(points: impl Iterator<Item = &'a Point>) -> Infeasible {
        let mut n = Infeasible::default();
        for (i, p) in points.enumerate() {
            if p.feasible() {
                continue;
            }
            if !p.violation.is_finite() {
                n.unusable += 1;
                continue;
            }
            n.violating += 1;
            if n.least.is_none_or(|(_, v)| p.violation < v) {
                n.least = Some((i, p.violation));
            }
        }
        n
    }
}

/// `FRONT.evals.csv` and `FRONT.history.csv` beside the front file.
pub fn side_files(front: &Path) -> (PathBuf, PathBuf) {
    let stem = front
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    (
        front.with_file_name(format!("{stem}.evals.csv")),
        front.with_file_name(format!("{stem}.history.csv")),
    )
}

/// One evaluation: its cells as written and the optimiser's view of it.
struct Record {
    cells: Vec<String>,
    point: Point,
}

/// The evaluations file: the rows so far, and the open file appended to.
struct Evals {
    path: PathBuf,
    file: File,
    header: Vec<String>,
    /// Rows recorded by an earlier run, not yet replayed.
    replay: Vec<Vec<String>>,
    /// Damaged rows of the earlier run's file, dropped to be computed again, with the reason
    /// for the first.
    dropped: Option<(usize, String)>,
    /// Rows replayed so far.
    replayed: usize,
    records: Vec<Record>,
}

/// The first line of the evaluations and front files.
fn magic(problem: &Problem, what: &str) -> String {
    format!(
        "{}optimize spec={:016x} {what}",
        crate::table::MAGIC_PREFIX,
        problem.hash
    )
}

/// Only this problem's front is replaced: a sweep's table or another problem's front named as
/// the output had been replaced without a word.
pub fn check_front(problem: &Problem, out: &Path) -> Result<(), SweepError> {
    crate::sink::check_replaced_by(out, &magic(problem, "front"), None)
}

/// Runs an optimisation into `out` (the front file) with its side files.
pub fn run(
    problem: &Problem,
    out: &Path,
    resume: bool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Outcome, SweepError> {
    // Before anything is written: a variable no objective depends on would tie every candidate.
    problem.check_variables_matter()?;
    let _lock = OutputLock::acquire(out)?;
    check_front(problem, out)?;
    let (evals_path, history_path) = side_files(out);
    // The table's layout: that of a generation's sweep (the same for every generation).
    let probe = problem.sweep_of(&[vec![0.5; problem.variables.len()]], problem.analysis)?;
    let lay = layout(&probe);
    let mut header = vec!["index".to_string(), "generation".to_string()];
    header.extend(lay.iter().skip(1).map(|c| c.name(&probe)));
    let mut evals = Evals::open(problem, &evals_path, header, resume)?;
    let mut opt = Optimiser::new(problem);
    let mut history: Vec<Progress> = Vec::new();
    let mut reference: Option<Vec<f64>> = problem.reference_point.clone();
    let total = problem.generations + 1;
    let mut screened = 0usize;
    for generation in 0..total {
        if cancel.load(Ordering::Relaxed) {
            return Err(SweepError::Interrupted {
                done: evals.records.len() as u64,
                total: (total * problem.population) as u64,
            });
        }
        let candidates = opt.ask(generation);
        let (run, skipped) = screen(problem, &opt, &candidates, generation)?;
        screened += skipped;
        let xs: Vec<Vec<f64>> = run.iter().map(|&i| candidates[i].clone()).collect();
        let points = evals.evaluate(problem, generation, &xs, &lay)?;
        opt.tell(generation, &candidates, &run, points);
        let (front, hv) = front_and_hypervolume(problem, &evals.records, &mut reference);
        let p = Progress {
            generation,
            generations: total,
            evaluations: evals.records.len(),
            front: front.len(),
            hypervolume: hv,
        };
        progress(&p);
        history.push(p);
    }
    let (front, _) = front_and_hypervolume(problem, &evals.records, &mut reference);
    let reference_point = reference.unwrap_or_default();
    write_front(problem, out, &evals, &front)?;
    history::write(&history_path, &history, &reference_point, problem)?;
    let best = problem
        .objectives
        .iter()
        .enumerate()
        .filter_map(|(k, g)| {
            evals
                .records
                .iter()
                .enumerate()
                .filter(|(_, r)| r.point.feasible())
                .min_by(|a, b| a.1.point.f[k].total_cmp(&b.1.point.f[k]))
                .map(|(i, r)| {
                    let v = if g.higher {
                        -r.point.f[k]
                    } else {
                        r.point.f[k]
                    };
                    (g.quantity.column(), v, i)
                })
        })
        .collect();
    let infeasible = Infeasible::of(evals.records.iter().map(|r| &r.point));
    Ok(Outcome {
        evaluations: evals.records.len(),
        reused: evals.replayed,
        dropped: evals.dropped.clone(),
        screened,
        history,
        reference_point,
        front,
        best,
        infeasible,
        files: [out.to_path_buf(), evals_path, history_path],
    })
}

/// NSGA-II or CMA-ES behind one ask/tell.
enum Optimiser {
    Nsga2(nsga2::Nsga2),
    Cmaes(Box<cmaes::CmaEs>),
}

impl Optimiser {
    fn new(p: &Problem) -> Optimiser {
        let d = p.variables.len();
        match p.algorithm {
            Algorithm::Nsga2 => Optimiser::Nsga2(nsga2::Nsga2::new(
                d,
                nsga2::Settings {
                    population: p.population,
                    ..nsga2::Settings::default()
                },
                p.seed,
            )),
            Algorithm::Cmaes => {
                Optimiser::Cmaes(Box::new(cmaes::CmaEs::new(d, p.population, p.seed)))
            }
        }
    }

    fn ask(&mut self, generation: usize) -> Vec<Vec<f64>> {
        match self {
            Optimiser::Nsga2(o) if generation == 0 => o.ask_initial(),
            Optimiser::Nsga2(o) => o.ask(),
            Optimiser::Cmaes(o) => o.ask(),
        }
    }

    /// The evaluated points of the candidates that ran (`run` indexes `candidates`); the
    /// screened-out ones never enter (NSGA-II) or rank last (CMA-ES).
    fn tell(
        &mut self,
        _generation: usize,
        candidates: &[Vec<f64>],
        run: &[usize],
        pts: Vec<Point>,
    ) {
        match self {
            Optimiser::Nsga2(o) => o.tell(pts),
            Optimiser::Cmaes(o) => {
                let mut all: Vec<Point> = candidates
                    .iter()
                    .map(|x| Point {
                        x: x.clone(),
                        f: vec![f64::INFINITY],
                        violation: f64::INFINITY,
                    })
                    .collect();
                for (&i, p) in run.iter().zip(pts) {
                    all[i] = p;
                }
                o.tell(&all);
            }
        }
    }
}

/// The candidates to run in the time domain: all, or (screen = "stationary", NSGA-II after
/// the first generation) those that survive selection with the parents on their stationary
/// objectives. Returns their indices and how many were screened out.
fn screen(
    problem: &Problem,
    opt: &Optimiser,
    candidates: &[Vec<f64>],
    generation: usize,
) -> Result<(Vec<usize>, usize), SweepError> {
    let all: Vec<usize> = (0..candidates.len()).collect();
    let Optimiser::Nsga2(o) = opt else {
        return Ok((all, 0));
    };
    if problem.screen != Screen::Stationary || generation == 0 {
        return Ok((all, 0));
    }
    let stat_problem = stationary_view(problem);
    let parents: Vec<Vec<f64>> = o.population.iter().map(|p| p.x.clone()).collect();
    let mut xs = parents.clone();
    xs.extend(candidates.iter().cloned());
    let sweep = problem.sweep_of(&xs, Analysis::Stationary)?;
    let (rows, _) = crate::evaluate::evaluate(&sweep)?;
    let pts: Vec<Point> = rows
        .iter()
        .zip(&xs)
        .map(|(r, x)| point_of_row(&stat_problem, r, x))
        .collect();
    let keep = nsga2::select(&pts, o.settings.population);
    let run: Vec<usize> = keep
        .iter()
        .filter(|&&i| i >= parents.len())
        .map(|&i| i - parents.len())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    Ok((run.clone(), candidates.len() - run.len()))
}

/// The problem with every objective and constraint read from the stationary analysis.
fn stationary_view(p: &Problem) -> Problem {
    let mut s = p.clone();
    for g in &mut s.objectives {
        g.quantity.stat = true;
    }
    for c in &mut s.constraints {
        c.quantity.stat = true;
    }
    s
}

/// The optimiser's view of a row: objectives made minimised, violations summed; a failed row
/// or a missing value is infeasible without limit.
fn point_of_row(problem: &Problem, row: &crate::rows::Row, x: &[f64]) -> Point {
    let f = problem.minimised(row);
    let mut violation = if f.iter().all(|v| v.is_finite()) {
        0.0
    } else {
        f64::INFINITY
    };
    for (c, m) in problem.constraints.iter().zip(problem.margins(row)) {
        violation += c.relative(m);
    }
    Point {
        x: x.to_vec(),
        f,
        violation,
    }
}

/// The same from a row's cells as written (replayed or fresh: one path, so both agree).
fn point_of_cells(problem: &Problem, header: &[String], cells: &[String], x: &[f64]) -> Point {
    let at = |name: &str| header.iter().position(|h| h == name);
    let ok = at("status").and_then(|i| cells.get(i)).map(String::as_str) == Some("ok");
    let value = |q: &spec::Quantity| -> Option<f64> {
        let v: f64 = cells.get(at(&q.column())?)?.parse().ok()?;
        (ok && v.is_finite()).then_some(v)
    };
    let f: Vec<f64> = problem
        .objectives
        .iter()
        .map(|g| match value(&g.quantity) {
            Some(v) if g.higher => -v,
            Some(v) => v,
            None => f64::INFINITY,
        })
        .collect();
    let mut violation = if f.iter().all(|v| v.is_finite()) {
        0.0
    } else {
        f64::INFINITY
    };
    for c in &problem.constraints {
        violation += value(&c.quantity).map_or(f64::INFINITY, |v| c.violation(v));
    }
    Point {
        x: x.to_vec(),
        f,
        violation,
    }
}

impl Evals {
    fn open(
        problem: &Problem,
        path: &Path,
        header: Vec<String>,
        resume: bool,
    ) -> Result<Evals, SweepError> {
        let first = magic(problem, "evals");
        let mut replay = Vec::new();
        let exists = path.exists();
        if exists && !resume {
            return Err(SweepError::table(
                path,
                "exists: pass --resume to continue this optimisation, or remove it",
            ));
        }
        let mut keep_bytes: Option<u64> = None;
        let mut dropped: Option<(usize, String)> = None;
        if exists {
            let reader = TableReader::open(path)?;
            if reader.magic != first || reader.header != header {
                return Err(SweepError::table(
                    path,
                    format!(
                        "belongs to another problem ({}); this one is {first}",
                        reader.magic
                    ),
                ));
            }
            let mut end = reader.header_end;
            // A damaged row (unreadable, out of order, or not what a run writes) and the rows
            // after it are computed again: the same rows, as a resumed sweep's damaged tail.
            for rec in reader {
                if let Some((n, _)) = dropped.as_mut() {
                    *n += 1;
                    continue;
                }
                let rec = match rec {
                    Ok(rec) => rec,
                    Err(e) => {
                        dropped = Some((1, e.to_string()));
                        continue;
                    }
                };
                if !rec.complete {
                    break;
                }
                let index = replay.len().to_string();
                let why = if rec.fields.first() != Some(&index) {
                    Some(format!(
                        "index '{}' where {index} belongs",
                        crate::columns::shown(rec.fields.first().map_or("", String::as_str))
                    ))
                } else {
                    crate::columns::row_problem(&header, &rec.fields)
                };
                if let Some(why) = why {
                    dropped = Some((1, format!("line {}: {why}", rec.line)));
                    continue;
                }
                end = rec.end;
                replay.push(rec.fields);
            }
            keep_bytes = Some(end);
        }
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .read(true)
            .open(path)
            .map_err(|e| SweepError::io("open", path, e))?;
        match keep_bytes {
            // A cut-off last line goes; the rows before it stay.
            Some(n) => file
                .set_len(n)
                .map_err(|e| SweepError::io("truncate", path, e))?,
            None => {
                let mut enc = LineEncoder::default();
                enc.push(&header);
                file.write_all(format!("{first}\n").as_bytes())
                    .and_then(|_| file.write_all(&enc.finish()))
                    .and_then(|_| file.sync_all())
                    .map_err(|e| SweepError::io("write", path, e))?;
            }
        }
        Ok(Evals {
            path: path.to_path_buf(),
            file,
            header,
            replay,
            dropped,
            replayed: 0,
            records: Vec::new(),
        })
    }

    /// Evaluates the candidates `run` of a generation: the recorded ones are replayed, the
    /// others computed and appended.
    fn evaluate(
        &mut self,
        problem: &Problem,
        generation: usize,
        run: &[Vec<f64>],
        lay: &[Column],
    ) -> Result<Vec<Point>, SweepError> {
        let first = self.records.len();
        let values = |x: &[f64]| -> Vec<String> {
            problem
                .variables
                .iter()
                .zip(x)
                .map(|(v, &u)| v.value(u).to_string())
                .collect()
        };
        let mut fresh: Vec<usize> = Vec::new();
        let mut cells_of: Vec<Option<Vec<String>>> = vec![None; run.len()];
        for (k, x) in run.iter().enumerate() {
            let i = first + k;
            match self.replay.get(i) {
                Some(rec) => {
                    let want = values(x);
                    let nv = want.len();
                    if rec.get(1).map(String::as_str) != Some(generation.to_string().as_str())
                        || rec.get(2..2 + nv) != Some(&want[..])
                    {
                        // The problem's hash matched, so an earlier row's values were changed
                        // (the optimiser then asks for other candidates) or this row's were:
                        // which, only computing them all again can tell.
                        return Err(SweepError::table(
                            &self.path,
                            format!("evaluation {i} is not the candidate this problem and seed ask for: a recorded value was changed (here or in an earlier row); remove the file to compute every evaluation again"),
                        ));
                    }
                    cells_of[k] = Some(rec.clone());
                    self.replayed += 1;
                }
                None => fresh.push(k),
            }
        }
        if !fresh.is_empty() {
            let xs: Vec<Vec<f64>> = fresh.iter().map(|&k| run[k].clone()).collect();
            let sweep = problem.sweep_of(&xs, problem.analysis)?;
            let (rows, reference) = crate::evaluate::evaluate(&sweep)?;
            let mut enc = LineEncoder::default();
            for (&k, row) in fresh.iter().zip(&rows) {
                let mut line = vec![(first + k).to_string(), generation.to_string()];
                line.extend(
                    cells(&sweep, lay, row, &reference)
                        .iter()
                        .skip(1)
                        .map(Cell::text),
                );
                enc.push(&line);
                cells_of[k] = Some(line);
            }
            self.file
                .write_all(&enc.finish())
                .and_then(|_| self.file.sync_data())
                .map_err(|e| SweepError::io("write", &self.path, e))?;
        }
        let mut pts = Vec::with_capacity(run.len());
        for (k, x) in run.iter().enumerate() {
            let cells = cells_of[k].take().unwrap_or_default();
            let point = point_of_cells(problem, &self.header, &cells, x);
            pts.push(point.clone());
            self.records.push(Record { cells, point });
        }
        Ok(pts)
    }
}

/// The feasible evaluations no other feasible one dominates, and their hypervolume against
/// the reference point (fixed from the first generation when the problem gives none).
fn front_and_hypervolume(
    problem: &Problem,
    records: &[Record],
    reference: &mut Option<Vec<f64>>,
) -> (Vec<usize>, Option<f64>) {
    let feasible: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].point.feasible())
        .collect();
    let k = problem.objectives.len();
    let keys: Vec<f64> = feasible
        .iter()
        .flat_map(|&i| records[i].point.f.iter().copied())
        .collect();
    let mask = crate::pareto::front_mask_k(&keys, k);
    let front: Vec<usize> = feasible
        .iter()
        .zip(mask)
        .filter(|(_, on)| *on)
        .map(|(&i, _)| i)
        .collect();
    if reference.is_none() && !feasible.is_empty() {
        // 10 % beyond the worst of the first generation's feasible points, per objective.
        *reference = Some(
            (0..k)
                .map(|j| {
                    let vals = feasible.iter().map(|&i| records[i].point.f[j]);
                    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                    let span = if hi > lo {
                        hi - lo
                    } else {
                        hi.abs().max(1e-12)
                    };
                    let r = hi + 0.1 * span;
                    if problem.objectives[j].higher {
                        -r
                    } else {
                        r
                    }
                })
                .collect(),
        );
    }
    let hv = reference.as_ref().and_then(|r| {
        // In minimised form.
        let r_min: Vec<f64> = r
            .iter()
            .zip(&problem.objectives)
            .map(|(v, g)| if g.higher { -v } else { *v })
            .collect();
        let pts: Vec<Vec<f64>> = front.iter().map(|&i| records[i].point.f.clone()).collect();
        hypervolume::hypervolume(&pts, &r_min)
    });
    (front, hv)
}

fn write_front(
    problem: &Problem,
    out: &Path,
    evals: &Evals,
    front: &[usize],
) -> Result<(), SweepError> {
    let tmp = partial_path(out);
    let mut enc = LineEncoder::default();
    enc.push(&evals.header);
    for &i in front {
        enc.push(&evals.records[i].cells);
    }
    let text = [
        format!("{}\n", magic(problem, "front")).into_bytes(),
        enc.finish(),
    ]
    .concat();
    let result = std::fs::write(&tmp, text)
        .map_err(|e| SweepError::io("write", &tmp, e))
        .and_then(|_| finish_table(&tmp, out));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Refuses a table to compare with (`--compare`) that is not of this problem's design space:
/// one without the objectives' columns, one over a parameter that is not a variable, or one
/// whose first feasible row, computed again with this problem's baseline, does not give its
/// objectives bit for bit. Checked before the optimisation runs, and again by [`table_front`].
pub fn check_comparable(problem: &Problem, path: &Path) -> Result<(), SweepError> {
    let reader = TableReader::open(path)?;
    let header = reader.header.clone();
    for g in &problem.objectives {
        let col = g.quantity.column();
        if !header.contains(&col) {
            return Err(SweepError::table(path, format!("lacks column {col}")));
        }
    }
    let params = same_design_space(problem, path, &header)?;
    for rec in reader {
        let cells = rec?.fields;
        let point = point_of_cells(problem, &header, &cells, &[]);
        if point.violation.is_finite() {
            return same_rows(problem, path, &params, &Record { cells, point });
        }
    }
    Ok(())
}

/// The parameter columns of a table to compare with (between `index`, or `generation`, and
/// `status`), each a variable of the problem: a table over another parameter is of another
/// design space, and its front is no yardstick. Returns (column, its index).
fn same_design_space(
    problem: &Problem,
    path: &Path,
    header: &[String],
) -> Result<Vec<(String, usize)>, SweepError> {
    let status = header
        .iter()
        .position(|h| h == "status")
        .unwrap_or(header.len());
    let mut params = Vec::new();
    for (i, name) in header.iter().enumerate().take(status) {
        if name == "index" || name == "generation" {
            continue;
        }
        let known = hvrs_model::RawConfig::resolve_key(name)
            .ok()
            .is_some_and(|p| problem.variables.iter().any(|v| v.param == p));
        if !known {
            let vars: Vec<&str> = problem.variables.iter().map(|v| v.name.as_str()).collect();
            return Err(SweepError::table(
                path,
                format!(
                    "varies {name}, which is not a variable of this problem ({}): its rows are of another design space",
                    vars.join(", ")
                ),
            ));
        }
        params.push((name.clone(), i));
    }
    Ok(params)
}

/// A table's ok row computed again with this problem's baseline must give its objectives
/// bit for bit: a table made on another vehicle, road or run length (its fixed parameters are
/// not in its rows) would be compared as if it were this design space's. One evaluation.
fn same_rows(
    problem: &Problem,
    path: &Path,
    params: &[(String, usize)],
    row: &Record,
) -> Result<(), SweepError> {
    let value = |i: usize| {
        let cell = row.cells.get(i).map(String::as_str).unwrap_or_default();
        match cell.parse::<f64>() {
            Ok(v) => crate::spec::AxisValue::Num(v),
            Err(_) => crate::spec::AxisValue::Text(cell.to_string()),
        }
    };
    let columns = params
        .iter()
        .map(|(name, i)| (name.clone(), vec![value(*i)]))
        .collect();
    let pts = crate::Sweep::points(
        "compare",
        &problem.baseline,
        problem.reference.as_ref(),
        columns,
        problem.analysis,
    )?;
    let again = crate::rows::compute_rows(&pts, None, 0..1);
    let ours = again
        .first()
        .map(|r| problem.minimised(r))
        .unwrap_or_default();
    let bits = |f: &[f64]| f.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    if bits(&ours) == bits(&row.point.f) {
        return Ok(());
    }
    let index = row.cells.first().map(String::as_str).unwrap_or("?");
    let (k, g) = problem
        .objectives
        .iter()
        .enumerate()
        .find(|(k, _)| {
            ours.get(*k).map(|v| v.to_bits()) != row.point.f.get(*k).map(|v| v.to_bits())
        })
        .unwrap_or((0, &problem.objectives[0]));
    let shown = |v: Option<&f64>| {
        v.map_or("–".into(), |v| {
            hvrs_model::fmt::num(if g.higher { -v } else { *v })
        })
    };
    Err(SweepError::table(
        path,
        format!(
            "row {index} is not what this problem computes for its parameters ({} = {} in the table, {} here): the table was made with another baseline (vehicle, road, run length or seed); compare a table of this problem's design space",
            g.quantity.column(),
            shown(row.point.f.get(k)),
            shown(ours.get(k))
        ),
    ))
}

/// Why a status is not ok, for a summary.
pub fn failed(status: &Status) -> bool {
    !status.is_ok()
}

/// The front and hypervolume of another table's ok rows (a sweep, or an optimisation's
/// evaluations) on this problem's objectives and constraints, against `reference` (per
/// objective, in its unit): what a grid of the same design space reaches.
pub fn table_front(
    problem: &Problem,
    path: &Path,
    reference: &[f64],
) -> Result<(usize, usize, Option<f64>), SweepError> {
    check_comparable(problem, path)?;
    let reader = TableReader::open(path)?;
    let header = reader.header.clone();
    let mut records = Vec::new();
    for rec in reader {
        let cells = rec?.fields;
        let point = point_of_cells(problem, &header, &cells, &[]);
        records.push(Record { cells, point });
    }
    let mut r = Some(reference.to_vec());
    let (front, hv) = front_and_hypervolume(problem, &records, &mut r);
    Ok((records.len(), front.len(), hv))
}
