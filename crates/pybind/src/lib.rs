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
use hvrs_model::road::{Prescribed, RoadSource};
use hvrs_model::{presets as model_presets, RawConfig};
use hvrs_sweep::columns::{cells, columns, layout, Cell};
use hvrs_sweep::{Prepared, Sweep};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn bad(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn config(
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<(RawConfig, Config)> {
    let raw = model_presets::compose(preset, toml, &overrides).map_err(bad)?;
    let cfg = Config::from_raw(&raw).map_err(bad)?;
    Ok((raw, cfg))
}

/// A run's metrics as a dict: the samples counted, then every time-domain metric.
fn metrics_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("samples", m.samples)?;
    for (k, v) in m.fields(TIME) {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Stationary metrics as a dict (the metrics the schema flags as stationary).
fn stationary_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m.fields(STAT) {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn audit_dict<'py>(py: Python<'py>, a: &EnergyAudit) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in a.fields() {
        d.set_item(k, v)?;
    }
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
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new(), road=None, record=true, decimate=1))]
fn simulate<'py>(
    py: Python<'py>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    road: Option<PyReadonlyArray1<'py, f64>>,
    record: bool,
    decimate: u64,
) -> PyResult<Bound<'py, PyDict>> {
    if decimate == 0 {
        return Err(bad("decimate = 0 is out of range: must be ≥ 1"));
    }
    let (_, cfg) = config(preset, toml, overrides)?;
    let steps = cfg.sim.steps;
    let heights: Option<Vec<f64>> = match road {
        Some(a) => {
            let v = a.as_slice().map_err(bad)?.to_vec();
            if v.len() as u64 != steps + 1 {
                return Err(bad(format!(
                    "road: {} heights given, the run needs steps + 1 = {} (one per time step, t = 0..t_end)",
                    v.len(),
                    steps + 1
                )));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(format!("road[{i}] = {} is not finite", v[i])));
            }
            Some(v)
        }
        None => None,
    };
    let g_j = cfg.vehicle.static_wheel_load();
    let n_rec = if record {
        (steps / decimate + 1) as usize
    } else {
        0
    };
    let result = py.detach(move || -> Result<_, String> {
        let t0 = std::time::Instant::now();
        let mut engine = Engine::new(&cfg).map_err(|e| e.to_string())?;
        let mut src: Box<dyn RoadSource> = match heights {
            Some(h) => Box::new(Prescribed::new(move |n| h[n as usize], cfg.sim.dt)),
            None => {
                hvrs_model::road::source(&cfg.road, cfg.sim.dt, steps).map_err(|e| e.to_string())?
            }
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
        let report = engine
            .run(src.as_mut(), recorder, decimate)
            .map_err(|e| e.to_string())?;
        Ok((report, cols, t0.elapsed().as_secs_f64()))
    });
    let (report, cols, rust_seconds) = result.map_err(bad)?;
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

/// Exact stationary RMS of the configuration's linear system under its filtered road.
#[pyfunction]
#[pyo3(signature = (preset=None, toml=None, overrides=Vec::new()))]
fn stationary<'py>(
    py: Python<'py>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
) -> PyResult<Bound<'py, PyDict>> {
    let (_, cfg) = config(preset, toml, overrides)?;
    let s = stationary_rms(&cfg).map_err(bad)?;
    stationary_dict(py, &s)
}

/// |H| relative to road velocity per channel at the given frequencies (Hz).
#[pyfunction]
#[pyo3(signature = (freqs, preset=None, toml=None, overrides=Vec::new(), stroke_limited=false, l_s=0.1))]
fn freq_response<'py>(
    py: Python<'py>,
    freqs: Vec<f64>,
    preset: Option<&str>,
    toml: Option<&str>,
    overrides: Vec<(String, String)>,
    stroke_limited: bool,
    l_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if freqs.is_empty() || freqs.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(bad("freqs: every frequency must be finite and > 0 Hz"));
    }
    if !(l_s > 0.0 && l_s.is_finite()) {
        return Err(bad(format!("l_s = {l_s} is out of range: must be > 0")));
    }
    let (_, cfg) = config(preset, toml, overrides)?;
    let (r, p) = if stroke_limited {
        freq::stroke_limited(&cfg, &freqs, l_s)
    } else {
        (freq::response(&cfg, &freqs), vec![1.0; freqs.len()])
    };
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
    let z = hvrs_model::road::heights(&cfg.road, cfg.sim.dt, cfg.sim.steps).map_err(bad)?;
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
        Some(t) => Sweep::from_toml(t).map_err(bad),
        None => Ok(Sweep::default_sweep()),
    }
}

/// Runs a sweep (or shard i of n) in memory: {"columns", "data": {column: ndarray | list}, "reference"}.
#[pyfunction]
#[pyo3(signature = (spec=None, shard=None, threads=None, window=1024))]
fn sweep<'py>(
    py: Python<'py>,
    spec: Option<&str>,
    shard: Option<(u64, u64)>,
    threads: Option<usize>,
    window: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let s = load_sweep(spec)?;
    if let Some((i, n)) = shard {
        hvrs_sweep::parse_shard(&format!("{i}/{n}")).map_err(bad)?;
    }
    if threads == Some(0) {
        return Err(bad("threads = 0 is out of range: must be ≥ 1"));
    }
    if window == 0 {
        return Err(bad("window = 0 is out of range: must be ≥ 1"));
    }
    let range = hvrs_sweep::driver::shard_range(s.count, shard);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let cols = columns(&s);
    let lay = layout(&s);
    let mut data: Vec<Vec<Cell>> =
        vec![Vec::with_capacity((range.end - range.start) as usize); cols.len()];
    // The shared road and the reference are computed once for the whole sweep.
    let prepared = py
        .detach(|| pool.install(|| Prepared::new(&s)))
        .map_err(bad)?;
    let mut start = range.start;
    while start < range.end {
        let end = (start + window).min(range.end);
        let rows = py.detach(|| pool.install(|| prepared.rows(start..end, 64)));
        for row in &rows {
            for (c, cell) in data
                .iter_mut()
                .zip(cells(&s, &lay, row, &prepared.reference))
            {
                c.push(cell);
            }
        }
        start = end;
        // Ctrl-C reaches Python only here: windows keep this to about half a second.
        if let Err(e) = py.check_signals() {
            if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                return Err(e);
            }
            return Err(e);
        }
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
                    Cell::Num(x) => format!("{x}"),
                    Cell::Text(t) => t,
                    Cell::Empty => String::new(),
                })
                .collect();
            d.set_item(name, PyList::new(py, v)?)?;
        }
    }
    out.set_item("columns", cols)?;
    out.set_item("data", d)?;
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
    m.add("DEFAULT_SWEEP", hvrs_sweep::spec::DEFAULT_SWEEP)?;
    Ok(())
}
