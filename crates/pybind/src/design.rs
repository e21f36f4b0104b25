//! Design work from Python: arbitrary design points through the batched engine
//! (`evaluate`, the primitive of scipy.optimize, pymoo, optuna and SALib users), an
//! optimisation problem as pymoo sees it (`problem_info`, `problem_evaluate`), and
//! `optimize`, the `hvrs optimize` run with a progress callback.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use hvrs_model::presets as model_presets;
use hvrs_sweep::optimize::spec::{Problem, VarKind, DEFAULT_PROBLEM};
use hvrs_sweep::optimize::{run, side_files, Progress};
use hvrs_sweep::spec::{Analysis, AxisValue};
use hvrs_sweep::{Prepared, Sweep};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{errors, pool, table};

/// A configuration described as (preset, TOML text, overrides).
type Described = (Option<String>, Option<String>, Vec<(String, String)>);

fn analysis(name: &str) -> PyResult<Analysis> {
    match name {
        "time" => Ok(Analysis::Time),
        "stationary" => Ok(Analysis::Stationary),
        "both" => Ok(Analysis::Both),
        _ => Err(errors::argument(format!(
            "analysis = '{name}': one of 'time', 'stationary', 'both'"
        ))),
    }
}

/// One column of design values: numbers (a float64 array) or words (a list of str).
fn values(name: &str, col: &Bound<'_, PyAny>) -> PyResult<Vec<AxisValue>> {
    if let Ok(a) = col.extract::<PyReadonlyArray1<f64>>() {
        return Ok(a.as_array().iter().map(|v| AxisValue::Num(*v)).collect());
    }
    if let Ok(words) = col.extract::<Vec<String>>() {
        return Ok(words.into_iter().map(AxisValue::Text).collect());
    }
    Err(errors::argument(format!(
        "points['{name}']: expected a 1-D array of numbers or a list of str"
    )))
}

/// Chunks of a few batches per thread: every thread's lanes full, rows in order.
fn chunk(count: u64, threads: usize) -> u64 {
    (count / (4 * threads as u64).max(1)).clamp(8, 256)
}

/// Rows of design points (one column of values per parameter) on a baseline, the same rows a
/// zipped sweep of them gives: {"columns", "data", "reference"}.
#[pyfunction]
#[pyo3(signature = (names, columns, preset=None, toml=None, overrides=Vec::new(), reference=None, analysis_name="time", threads=None))]
#[allow(clippy::too_many_arguments)]
fn evaluate<'py>(
    py: Python<'py>,
    names: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    reference: Option<Described>,
    analysis_name: &str,
    threads: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    if names.len() != columns.len() {
        return Err(errors::argument(format!(
            "points: {} names for {} columns",
            names.len(),
            columns.len()
        )));
    }
    let analysis = analysis(analysis_name)?;
    let base =
        model_presets::compose_given(preset, toml, &overrides).map_err(|e| errors::model(&e))?;
    let reference = match &reference {
        Some((p, t, o)) => Some(
            model_presets::compose(p.as_deref(), t.as_deref(), o).map_err(|e| errors::model(&e))?,
        ),
        None => None,
    };
    let mut cols = Vec::with_capacity(names.len());
    for (name, col) in names.iter().zip(&columns) {
        cols.push((name.clone(), values(name, col)?));
    }
    let s = Sweep::points("points", &base.raw, reference.as_ref(), cols, analysis)
        .map_err(|e| errors::sweep(&e))?;
    // A column or keyword no point reads would change nothing without a word.
    s.check_read(&base.given, |i| format!("points[{i}]"))
        .map_err(|e| errors::sweep(&e))?;
    s.check_stationary_points(&base.given, &base.raw)
        .map_err(|e| errors::sweep(&e))?;
    let pool = pool(threads)?;
    let prepared = py
        .detach(|| pool.install(|| Prepared::new(&s)))
        .map_err(|e| errors::sweep(&e))?;
    let chunk = chunk(s.count, pool.current_num_threads());
    let window = (chunk * 8 * pool.current_num_threads() as u64).max(1024);
    table(
        py,
        &pool,
        &s,
        &prepared,
        0..s.count,
        window,
        chunk,
        &mut |_| (),
        &mut |_| Ok(()),
    )
}

fn problem(spec: Option<&str>) -> PyResult<Problem> {
    Problem::from_toml(spec.unwrap_or(DEFAULT_PROBLEM)).map_err(|e| errors::sweep(&e))
}

/// A problem as an optimiser outside hvrs needs it: variables (name, kind, bounds or
/// values), objectives (column, "min" | "max"), constraints (column, "<=" | ">=", bound) and
/// the run settings.
#[pyfunction]
#[pyo3(signature = (spec=None))]
fn problem_info<'py>(py: Python<'py>, spec: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
    let p = problem(spec)?;
    // Once, when an outside optimiser sets the problem up (its evaluations read it each time).
    py.detach(|| p.check_variables_matter())
        .map_err(|e| errors::sweep(&e))?;
    let out = PyDict::new(py);
    let vars = PyList::empty(py);
    for v in &p.variables {
        let d = PyDict::new(py);
        d.set_item("name", &v.name)?;
        let (kind, lo, hi) = match &v.kind {
            VarKind::Linear(a, b) => ("linear", *a, *b),
            VarKind::Log(a, b) => ("log", *a, *b),
            VarKind::Integer(a, b) => ("integer", *a as f64, *b as f64),
            VarKind::Choice(vs) => {
                let words: Vec<String> = vs.iter().map(ToString::to_string).collect();
                d.set_item("values", words)?;
                ("choice", 0.0, (vs.len() - 1) as f64)
            }
        };
        d.set_item("kind", kind)?;
        d.set_item("min", lo)?;
        d.set_item("max", hi)?;
        vars.append(d)?;
    }
    out.set_item("name", &p.name)?;
    out.set_item("variables", vars)?;
    let goals: Vec<(String, &str)> = p
        .objectives
        .iter()
        .map(|g| (g.quantity.column(), if g.higher { "max" } else { "min" }))
        .collect();
    out.set_item("objectives", goals)?;
    let cons: Vec<(String, &str, f64)> = p
        .constraints
        .iter()
        .map(|c| {
            (
                c.quantity.column(),
                if c.upper { "<=" } else { ">=" },
                c.bound,
            )
        })
        .collect();
    out.set_item("constraints", cons)?;
    out.set_item("population", p.population)?;
    out.set_item("generations", p.generations)?;
    out.set_item("seed", p.seed)?;
    out.set_item("algorithm", p.algorithm.to_string())?;
    Ok(out)
}

/// Positions in the unit cube (one row per candidate) through a problem: its objectives as
/// minimised values "F" (n × objectives; a failed run: +∞), its constraints as "G" (n ×
/// constraints, ≤ 0 when satisfied: value − bound for ≤, bound − value for ≥; failed: +∞),
/// and the rows themselves.
#[pyfunction]
#[pyo3(signature = (x, spec=None, threads=None))]
fn problem_evaluate<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    spec: Option<&str>,
    threads: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = problem(spec)?;
    let positions = positions(&p, &x)?;
    let s = p
        .sweep_of(&positions, p.analysis)
        .map_err(|e| errors::sweep(&e))?;
    let pool = pool(threads)?;
    let prepared = py
        .detach(|| pool.install(|| Prepared::new(&s)))
        .map_err(|e| errors::sweep(&e))?;
    let (m, c) = (p.objectives.len(), p.constraints.len());
    let mut f = Vec::with_capacity(positions.len() * m);
    let mut g = Vec::with_capacity(positions.len() * c);
    let chunk = chunk(s.count, pool.current_num_threads());
    let window = (chunk * 8 * pool.current_num_threads() as u64).max(1024);
    let rows = table(
        py,
        &pool,
        &s,
        &prepared,
        0..s.count,
        window,
        chunk,
        &mut |row| {
            f.extend(p.minimised(row));
            g.extend(p.margins(row));
        },
        &mut |_| Ok(()),
    )?;
    let n = positions.len();
    let to_array = |v: Vec<f64>, cols: usize| {
        Array2::from_shape_vec((n, cols), v)
            .map_err(|e| errors::InternalError::new_err(format!("objective array: {e}")))
    };
    let out = PyDict::new(py);
    out.set_item("F", to_array(f, m)?.into_pyarray(py))?;
    out.set_item("G", to_array(g, c)?.into_pyarray(py))?;
    out.set_item("rows", rows)?;
    Ok(out)
}

/// The design values at positions in the unit cube (one row per candidate): {variable: values},
/// numbers as float64 arrays, words as lists.
#[pyfunction]
#[pyo3(signature = (x, spec=None))]
fn problem_decode<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    spec: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = problem(spec)?;
    let positions = positions(&p, &x)?;
    let out = PyDict::new(py);
    for (k, v) in p.variables.iter().enumerate() {
        let vals: Vec<AxisValue> = positions.iter().map(|u| v.value(u[k])).collect();
        if vals.iter().all(|a| matches!(a, AxisValue::Num(_))) {
            let nums: Vec<f64> = vals
                .iter()
                .map(|a| {
                    if let AxisValue::Num(n) = a {
                        *n
                    } else {
                        f64::NAN
                    }
                })
                .collect();
            out.set_item(&v.name, nums.into_pyarray(py))?;
        } else {
            let words: Vec<String> = vals.iter().map(ToString::to_string).collect();
            out.set_item(&v.name, words)?;
        }
    }
    Ok(out)
}

/// Checked positions: as many columns as variables, every value in 0..=1.
fn positions(p: &Problem, x: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Vec<f64>>> {
    let x = x.as_array();
    let d = p.variables.len();
    if x.ncols() != d {
        return Err(errors::argument(format!(
            "x has {} columns: the problem has {d} variables",
            x.ncols()
        )));
    }
    if let Some(v) = x.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(errors::argument(format!(
            "x = {v} is out of range: positions are in 0..=1 (decode maps them to values)"
        )));
    }
    Ok(x.rows().into_iter().map(|r| r.to_vec()).collect())
}

/// Runs `hvrs optimize` on a problem into `out` (the front; its .evals.csv and .history.csv
/// beside it), calling `progress(generation, generations, evaluations, front, hypervolume)`
/// after each generation. Returns the outcome; Ctrl-C stops after the running generation with
/// every finished evaluation on disk.
#[pyfunction]
#[pyo3(signature = (out, spec=None, resume=false, threads=None, progress=None))]
fn optimize<'py>(
    py: Python<'py>,
    out: PathBuf,
    spec: Option<&str>,
    resume: bool,
    threads: Option<Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = problem(spec)?;
    let (evals, history) = side_files(&out);
    for target in [&out, &evals, &history] {
        hvrs_sweep::sink::check_target(target, &[]).map_err(|e| errors::sweep(&e))?;
    }
    let pool = pool(threads)?;
    let cancel = AtomicBool::new(false);
    let mut raised: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut report = |g: &Progress| {
            Python::attach(|py| {
                let called = match &progress {
                    Some(cb) => cb
                        .call1(
                            py,
                            (
                                g.generation,
                                g.generations,
                                g.evaluations,
                                g.front,
                                g.hypervolume,
                            ),
                        )
                        .map(|_| ()),
                    None => Ok(()),
                };
                if let Err(e) = called.and_then(|()| py.check_signals()) {
                    raised.get_or_insert(e);
                    cancel.store(true, Ordering::SeqCst);
                }
            })
        };
        pool.install(|| run(&p, &out, resume, &cancel, &mut report))
    });
    if let Some(e) = raised {
        return Err(e);
    }
    let o = result.map_err(|e| errors::sweep(&e))?;
    let d = PyDict::new(py);
    d.set_item("evaluations", o.evaluations)?;
    d.set_item("reused", o.reused)?;
    d.set_item(
        "dropped",
        o.dropped.as_ref().map(|(n, why)| (*n, why.clone())),
    )?;
    d.set_item("screened", o.screened)?;
    let hist: Vec<(usize, usize, usize, Option<f64>)> = o
        .history
        .iter()
        .map(|h| (h.generation, h.evaluations, h.front, h.hypervolume))
        .collect();
    d.set_item("history", hist)?;
    d.set_item("reference_point", o.reference_point)?;
    d.set_item("front", o.front)?;
    d.set_item("best", o.best)?;
    d.set_item("files", o.files.to_vec())?;
    Ok(d)
}

/// Registers the functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(problem_info, m)?)?;
    m.add_function(wrap_pyfunction!(problem_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(problem_decode, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add("DEFAULT_PROBLEM", DEFAULT_PROBLEM)?;
    Ok(())
}
