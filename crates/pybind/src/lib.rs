//! The `hvrs._core` extension: thin wrappers over the Rust engine. Configurations are described
//! as (preset, TOML text, key=value overrides), exactly like the CLI; errors of bad input are
//! `ValueError` with the CLI's one-line message; the GIL is released while Rust computes and
//! a sweep checks for Ctrl-C between windows (about every half second).

use hvrs_integrator::lyapunov::stationary_rms;
use hvrs_integrator::metrics::{STAT, TIME};
use hvrs_integrator::{
    freq, EnergyAudit, Engine, Metrics, RecordError, Recorder, Sample, SERIES_COLUMNS,
};
use hvrs_model::config::Config;
use hvrs_model::params::Section;
use hvrs_model::road::{Prescribed, RoadSource};
use hvrs_model::{presets as model_presets, RawConfig};
use hvrs_sweep::columns::{cells, columns, layout, Cell};
use hvrs_sweep::{Prepared, Sweep};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

mod design;
mod errors;

/// A whole number argument ≥ `min`, from a Python int of any size (a negative or huge value is
/// an `ArgumentError` naming the argument, never an `OverflowError`). A bool is refused:
/// Python counts True as 1, so `threads=True` would have run on one thread.
fn whole(name: &str, v: &Bound<'_, PyAny>, min: i128, max: i128) -> PyResult<u64> {
    let boolean = v.is_instance_of::<pyo3::types::PyBool>();
    let v: i128 = match v.extract::<i128>() {
        Ok(_) if boolean => {
            return Err(errors::argument(format!(
                "{name}: expected a whole number in {min}..={max}, got bool"
            )))
        }
        Ok(v) => v,
        Err(_) if v.is_instance_of::<pyo3::types::PyInt>() => {
            let text = v.str().map(|s| s.to_string()).unwrap_or_default();
            let shown = if text.len() > 24 {
                format!("{}…({} digits)", &text[..12], text.len())
            } else {
                text
            };
            return Err(errors::argument(format!(
                "{name} = {shown} is out of range: must be in {min}..={max}"
            )));
        }
        Err(_) => {
            let kind = v
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default();
            return Err(errors::argument(format!(
                "{name}: expected a whole number in {min}..={max}, got {kind}"
            )));
        }
    };
    if v < min || v > max {
        return Err(errors::argument(format!(
            "{name} = {v} is out of range: must be in {min}..={max}"
        )));
    }
    Ok(v as u64)
}

fn config(
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<(RawConfig, Config)> {
    let c =
        model_presets::compose_given(preset, toml, &overrides).map_err(|e| errors::model(&e))?;
    let cfg = c.config().map_err(|e| errors::model(&e))?;
    Ok((c.raw, cfg))
}

/// The configuration of a run whose road heights are given: those are the road, so a road
/// parameter given with them would not be read.
fn config_of_given_road(
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<Config> {
    let c =
        model_presets::compose_given(preset, toml, &overrides).map_err(|e| errors::model(&e))?;
    if let Some(p) = c.given.iter().find(|p| p.def().section == Section::Road) {
        return Err(errors::model(&hvrs_model::ModelError::Unused {
            field: p.def().dotted(),
            value: c.raw.get(*p).map_or_else(String::new, ToString::to_string),
            why: "the heights given as road are the road".into(),
        }));
    }
    c.config().map_err(|e| errors::model(&e))
}

/// A run's metrics as a dict: the samples counted, then every time-domain metric.
fn metrics_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("samples", m.samples)?;
    // A metric not computed (NaN) is None, as in the CLI's JSON.
    for (k, v) in m.fields(TIME) {
        d.set_item(k, (!v.is_nan()).then_some(v))?;
    }
    Ok(d)
}

/// Stationary metrics as a dict (the metrics the schema flags as stationary).
fn stationary_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m.fields(STAT) {
        d.set_item(k, (!v.is_nan()).then_some(v))?;
    }
    Ok(d)
}

fn audit_dict<'py>(py: Python<'py>, a: &EnergyAudit) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in a.fields() {
        d.set_item(k, v)?;
    }
    d.set_item("relative_residual", a.relative_residual())?;
    d.set_item("balanced", a.balanced())?;
    Ok(d)
}

/// Names and descriptions of the built-in presets.
#[pyfunction]
fn presets() -> Vec<(&'static str, &'static str)> {
    model_presets::PRESETS
        .iter()
        .map(|p| (p.name, p.doc))
        .collect()
}

/// Every parameter name `--set` and sweep axes accept, as (section, name).
#[pyfunction]
fn parameters() -> Vec<(&'static str, &'static str)> {
    hvrs_model::params::TABLE
        .iter()
        .map(|d| (d.section.name(), d.name))
        .collect()
}

/// Validates a configuration; returns its one-line description and its full TOML.
#[pyfunction]
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new()))]
fn describe(
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<(String, String)> {
    let (raw, cfg) = config(preset, toml, overrides)?;
    Ok((cfg.describe(), raw.to_toml()))
}

/// Runs one configuration; returns metrics, optional energy audit and the time series (numpy).
#[pyfunction]
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new(), road=None, record=true, decimate=None))]
fn simulate<'py>(
    py: Python<'py>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    road: Option<PyReadonlyArray1<'py, f64>>,
    record: bool,
    decimate: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let given = decimate.is_some();
    let decimate = decimate.map_or(Ok(1), |d| whole("decimate", &d, 1, u64::MAX as i128))?;
    if given && !record {
        return Err(errors::argument(format!(
            "decimate = {decimate} thins the recorded series, and record=False records none: leave it out"
        )));
    }
    let cfg = match road {
        Some(_) => config_of_given_road(preset, toml, overrides)?,
        None => config(preset, toml, overrides)?.1,
    };
    let steps = cfg.sim.steps;
    if record {
        hvrs_model::limits::check_buffer(
            "sim.t_end",
            &hvrs_model::fmt::num(cfg.sim.dt * steps as f64),
            "the recorded series",
            (steps / decimate + 1) * SERIES_COLUMNS.len() as u64,
            8,
            "pass record=False for the metrics alone, or decimate=N to keep every N-th sample",
        )
        .map_err(|e| errors::argument(e.to_string()))?;
    }
    let heights: Option<Vec<f64>> = match road {
        Some(a) => {
            let v = a
                .as_slice()
                .map_err(|e| errors::argument(format!("road: {e}")))?
                .to_vec();
            if v.len() as u64 != steps + 1 {
                return Err(errors::argument(format!(
                    "road: {} heights given, the run needs steps + 1 = {} (one per time step, t = 0..t_end)",
                    v.len(),
                    steps + 1
                )));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(errors::argument(format!(
                    "road[{i}] = {} is not finite",
                    v[i]
                )));
            }
            Some(v)
        }
        None => None,
    };
    // Given heights are the road: the run takes them as a prescribed road (ż_r = w, the mean
    // road velocity over each step), not as the noise of the road the configuration names,
    // whose filter would have scaled and smoothed them.
    let mut cfg = cfg;
    if heights.is_some() {
        cfg.road = hvrs_model::config::RoadSpec::Flat;
    }
    let g_j = cfg.vehicle.static_wheel_load();
    let n_rec = if record {
        (steps / decimate + 1) as usize
    } else {
        0
    };
    let result = py.detach(move || -> Result<_, hvrs_integrator::SimError> {
        let t0 = std::time::Instant::now();
        let mut engine = Engine::new(&cfg)?;
        let mut src: Box<dyn RoadSource> = match heights {
            Some(h) => Box::new(Prescribed::new(move |n| h[n as usize], cfg.sim.dt)),
            None => hvrs_model::road::source(&cfg.road, cfg.sim.dt, steps)?,
        };
        let mut cols: Vec<Vec<f64>> = (0..SERIES_COLUMNS.len())
            .map(|_| Vec::with_capacity(n_rec))
            .collect();
        let mut rec = |s: &Sample| -> Result<(), RecordError> {
            let v = s.values(g_j);
            for (c, x) in cols.iter_mut().zip(v) {
                c.push(x);
            }
            Ok(())
        };
        let recorder: Option<Recorder<'_>> = if record { Some(&mut rec) } else { None };
        let report = engine.run(src.as_mut(), recorder, decimate)?;
        Ok((report, cols, t0.elapsed().as_secs_f64()))
    });
    let (report, cols, rust_seconds) = result.map_err(|e| errors::sim(&e))?;
    let out = PyDict::new(py);
    out.set_item("rust_seconds", rust_seconds)?;
    out.set_item("metrics", metrics_dict(py, &report.metrics)?)?;
    match report.audit {
        Some(a) => out.set_item("audit", audit_dict(py, &a)?)?,
        None => out.set_item("audit", py.None())?,
    }
    let series = PyDict::new(py);
    if record {
        for (name, c) in SERIES_COLUMNS.iter().zip(cols) {
            series.set_item(*name, c.into_pyarray(py))?;
        }
    }
    out.set_item("series", series)?;
    Ok(out)
}

/// Refuses a parameter given to the call `what` (its keyword arguments, `direct`) that it
/// `ignores` (`why` says why): refused, not silently dropped.
fn refuse_direct(
    direct: &[String],
    what: &str,
    ignores: impl Fn(hvrs_model::params::Param) -> bool,
    why: &str,
) -> PyResult<()> {
    for key in direct {
        let p = hvrs_model::RawConfig::resolve_key(key).map_err(|e| errors::model(&e))?;
        if ignores(p) {
            return Err(errors::argument(format!(
                "{key}: {what} does not use {} ({why}); leave it out",
                p.def().dotted()
            )));
        }
    }
    Ok(())
}

/// Refuses a keyword parameter (`direct`) whose value in `raw` asks for a part the linear
/// analysis `what` leaves out (`beyond`; `why` says what it is).
fn refuse_beyond(
    direct: &[String],
    raw: &RawConfig,
    what: &str,
    beyond: fn(hvrs_model::params::Param, Option<&hvrs_model::raw::Value>) -> bool,
    why: &str,
) -> PyResult<()> {
    for key in direct {
        let p = hvrs_model::RawConfig::resolve_key(key).map_err(|e| errors::model(&e))?;
        if beyond(p, raw.get(p)) {
            return Err(errors::argument(format!(
                "{key}: {what} does not use {} = {} ({why}); leave it out, or run simulate",
                p.def().dotted(),
                raw.get(p).map_or_else(String::new, ToString::to_string),
            )));
        }
    }
    Ok(())
}

/// Exact stationary RMS of the configuration's linear system under its filtered road.
#[pyfunction]
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new(), direct=Vec::new()))]
fn stationary<'py>(
    py: Python<'py>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    direct: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    refuse_direct(
        &direct,
        "stationary_rms",
        hvrs_integrator::lyapunov::stationary_ignores,
        hvrs_integrator::lyapunov::STATIONARY_IGNORES,
    )?;
    let (raw, cfg) = config(preset, toml, overrides)?;
    refuse_beyond(
        &direct,
        &raw,
        "stationary_rms",
        hvrs_integrator::lyapunov::beyond_free_linear,
        hvrs_integrator::lyapunov::FREE_LINEAR_ONLY,
    )?;
    let s = py
        .detach(|| stationary_rms(&cfg))
        .map_err(|e| errors::sim(&e))?;
    stationary_dict(py, &s)
}

/// |H| relative to road velocity per channel at the given frequencies (Hz).
#[pyfunction]
#[pyo3(signature = (freqs, preset=None, toml=None, overrides=Vec::new(), stroke_limited=false, l_s=0.1, direct=Vec::new()))]
#[allow(clippy::too_many_arguments)]
fn freq_response<'py>(
    py: Python<'py>,
    freqs: Vec<f64>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    stroke_limited: bool,
    l_s: f64,
    direct: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    refuse_direct(
        &direct,
        "freq_response",
        |p| !freq::uses_section(p.def().section),
        freq::USES_NO_RUN,
    )?;
    freq::check_grid(&freqs).map_err(|m| errors::argument(format!("freqs: {m}")))?;
    if !(l_s > 0.0 && l_s.is_finite()) {
        return Err(errors::argument(format!(
            "l_s = {} is out of range: must be finite and > 0",
            hvrs_model::fmt::num(l_s)
        )));
    }
    let (raw, cfg) = config(preset, toml, overrides)?;
    refuse_beyond(
        &direct,
        &raw,
        "freq_response",
        freq::beyond_linear,
        freq::LINEAR_ONLY,
    )?;
    let (r, p) = py
        .detach(|| {
            if stroke_limited {
                freq::stroke_limited(&cfg, &freqs, l_s)
            } else {
                freq::response(&cfg, &freqs).map(|r| (r, vec![1.0; freqs.len()]))
            }
        })
        .map_err(|e| errors::sim(&e))?;
    if let Some(f) = r.first_non_finite() {
        return Err(errors::RunError::new_err(format!(
            "the response at {} Hz is not finite (the system is singular there)",
            hvrs_model::fmt::num(f)
        )));
    }
    let d = PyDict::new(py);
    d.set_item("freq", freqs.into_pyarray(py))?;
    for ((name, _), m) in freq::CHANNELS.iter().zip(r.mag) {
        d.set_item(*name, m.into_pyarray(py))?;
    }
    d.set_item("p_h", p.into_pyarray(py))?;
    Ok(d)
}

/// Two numpy arrays, e.g. (t, z_r).
type ArrayPair<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

/// Road heights z_r(t_n) of the configuration's road on its time grid: (t, z_r).
#[pyfunction]
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new()))]
fn road_heights<'py>(
    py: Python<'py>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<ArrayPair<'py>> {
    let (_, cfg) = config(preset, toml, overrides)?;
    let z = py
        .detach(|| hvrs_model::road::heights(&cfg.road, cfg.sim.dt, cfg.sim.steps))
        .map_err(|e| errors::model(&e))?;
    let t: Vec<f64> = (0..z.len()).map(|n| n as f64 * cfg.sim.dt).collect();
    Ok((t.into_pyarray(py), z.into_pyarray(py)))
}

/// Number of configurations and the spec hash of a sweep spec (None: the embedded default).
#[pyfunction]
#[pyo3(signature = (spec=None))]
fn sweep_info(spec: Option<&str>) -> PyResult<(u64, String, Vec<String>)> {
    let s = load_sweep(spec)?;
    Ok((s.count, format!("{:016x}", s.hash), columns(&s)))
}

fn load_sweep(spec: Option<&str>) -> PyResult<Sweep> {
    match spec {
        Some(t) => Sweep::from_toml(t).map_err(|e| errors::sweep(&e)),
        None => Ok(Sweep::default_sweep()),
    }
}

/// Runs a sweep (or shard i of n) in memory: {"columns", "data": {column: ndarray | list}, "reference"}.
#[pyfunction]
#[pyo3(signature = (spec=None, shard=None, threads=None, window=None, progress=None))]
fn sweep<'py>(
    py: Python<'py>,
    spec: Option<&str>,
    shard: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    threads: Option<Bound<'py, PyAny>>,
    window: Option<Bound<'py, PyAny>>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = load_sweep(spec)?;
    let shard = match shard {
        Some((i, n)) => {
            let (i, n) = (
                whole("shard[0]", &i, 0, u64::MAX as i128)?,
                whole("shard[1]", &n, 1, u64::MAX as i128)?,
            );
            Some(
                hvrs_sweep::driver::check_shard(i, n)
                    .map_err(|m| errors::argument(format!("shard = ({i}, {n}): {m}")))?,
            )
        }
        None => None,
    };
    let window = window.map_or(Ok(1024), |w| whole("window", &w, 1, u64::MAX as i128))?;
    let range = hvrs_sweep::driver::shard_range(s.count, shard);
    hvrs_model::limits::check_buffer(
        "spec",
        &format!("{} rows", range.end - range.start),
        "the sweep's rows in memory",
        (range.end - range.start) * hvrs_sweep::columns::layout(&s).len() as u64,
        16,
        "run it with `hvrs sweep` into a file, or take a shard=(i, n) at a time",
    )
    .map_err(|e| errors::argument(e.to_string()))?;
    let pool = pool(threads)?;
    // The shared road and the reference are computed once for the whole sweep.
    let prepared = py
        .detach(|| pool.install(|| Prepared::new(&s)))
        .map_err(|e| errors::sweep(&e))?;
    let (first, total) = (range.start, range.end - range.start);
    // `progress(done, total)` after each window (a tqdm bar from hvrs.sweep).
    table(
        py,
        &pool,
        &s,
        &prepared,
        range,
        window,
        64,
        &mut |_| (),
        &mut |n| match &progress {
            Some(cb) => cb.call1((n - first, total)).map(|_| ()),
            None => Ok(()),
        },
    )
}

/// The rows `range` of a prepared sweep as {"columns", "data": {column: ndarray | list},
/// "reference"}, computed a window of rows at a time with the GIL released, checking for
/// Ctrl-C between windows; `each` sees every row as it comes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn table<'py>(
    py: Python<'py>,
    pool: &rayon::ThreadPool,
    s: &Sweep,
    prepared: &Prepared,
    range: std::ops::Range<u64>,
    window: u64,
    chunk: u64,
    each: &mut dyn FnMut(&hvrs_sweep::rows::Row),
    window_done: &mut dyn FnMut(u64) -> PyResult<()>,
) -> PyResult<Bound<'py, PyDict>> {
    let cols = columns(s);
    let lay = layout(s);
    let mut data: Vec<Vec<Cell>> =
        vec![Vec::with_capacity((range.end - range.start) as usize); cols.len()];
    let mut start = range.start;
    // Windows are sized to take about a quarter second each (at most `window` rows), so that
    // Ctrl-C is seen within a second however slow the configurations or busy the machine.
    let mut size = window.min(chunk.max(8));
    while start < range.end {
        let end = (start + size).min(range.end);
        let began = std::time::Instant::now();
        let rows = py.detach(|| pool.install(|| prepared.rows(start..end, chunk)));
        let took = began.elapsed().as_secs_f64().max(1e-6);
        let next = ((end - start) as f64 * 0.25 / took).clamp(8.0, 1e12) as u64;
        size = next.min(window).min(size.saturating_mul(4)).max(1);
        for row in &rows {
            each(row);
            for (c, cell) in data
                .iter_mut()
                .zip(cells(s, &lay, row, &prepared.reference))
            {
                c.push(cell);
            }
        }
        start = end;
        // Ctrl-C reaches Python only here: windows keep this to about half a second.
        py.check_signals()?;
        window_done(end)?;
    }
    let out = PyDict::new(py);
    let d = PyDict::new(py);
    for (name, col) in cols.iter().zip(data) {
        if col.iter().all(|c| matches!(c, Cell::Num(_) | Cell::Empty)) {
            let v: Vec<f64> = col
                .iter()
                .map(|c| if let Cell::Num(x) = c { *x } else { f64::NAN })
                .collect();
            d.set_item(name, v.into_pyarray(py))?;
        } else {
            let v: Vec<String> = col
                .into_iter()
                .map(|c| match c {
                    Cell::Num(x) => hvrs_model::fmt::num(x),
                    Cell::Text(t) => t,
                    Cell::Empty => String::new(),
                })
                .collect();
            d.set_item(name, PyList::new(py, v)?)?;
        }
    }
    out.set_item("columns", cols)?;
    out.set_item("data", d)?;
    let units = PyDict::new(py);
    for (name, c) in columns(s).iter().zip(&lay) {
        units.set_item(name, c.unit(s))?;
    }
    out.set_item("units", units)?;
    // The axes (name, values as written) and how they combine: a grid's rows are in C
    // order (the last axis fastest), so xarray can reshape them.
    let axes = PyList::empty(py);
    for a in &s.axes {
        let vals: Vec<String> = a.values.iter().map(ToString::to_string).collect();
        axes.append((a.name.clone(), vals))?;
    }
    out.set_item("axes", axes)?;
    out.set_item("grid", matches!(s.combine, hvrs_sweep::spec::Combine::Grid))?;
    let r = &prepared.reference;
    let rd = PyDict::new(py);
    if let Some(t) = &r.time {
        rd.set_item("time", metrics_dict(py, t)?)?;
    }
    if let Some(st) = &r.stationary {
        rd.set_item("stationary", stationary_dict(py, st)?)?;
    }
    out.set_item("reference", rd)?;
    Ok(out)
}

/// A thread pool of `threads` (None: RAYON_NUM_THREADS or all cores).
pub(crate) fn pool(threads: Option<Bound<'_, PyAny>>) -> PyResult<rayon::ThreadPool> {
    let most = hvrs_sweep::threads::MAX_THREADS as i128;
    let threads = threads.map(|t| whole("threads", &t, 1, most)).transpose()?;
    hvrs_sweep::threads::pool(threads.map(|t| t as usize), "threads").map_err(|e| errors::sweep(&e))
}

/// The text of a TOML spec file, read as the CLI reads one (at most 4 MB, UTF-8), or an
/// `ArgumentError` naming the file.
#[pyfunction]
fn read_spec(path: &str) -> PyResult<String> {
    hvrs_model::files::read_spec_file(std::path::Path::new(path)).map_err(errors::argument)
}

/// The instruction set the engine's run-time dispatch uses on this CPU.
#[pyfunction]
fn instruction_set() -> &'static str {
    hvrs_integrator::kernel::instruction_set()
}

/// The module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(stationary, m)?)?;
    m.add_function(wrap_pyfunction!(freq_response, m)?)?;
    m.add_function(wrap_pyfunction!(road_heights, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_info, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(instruction_set, m)?)?;
    m.add_function(wrap_pyfunction!(read_spec, m)?)?;
    design::register(m)?;
    m.add("DEFAULT_SWEEP", hvrs_sweep::spec::DEFAULT_SWEEP)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    Ok(())
}
