//! The one mapping from the engine's errors to Python exceptions. Every user error is an
//! `hvrs.HvrsError` (a `ValueError`) of a subclass that says what was wrong; a bug is an
//! `hvrs.InternalError` (a `RuntimeError`). Messages are the CLI's one line. Errors are built
//! after the GIL-released work, from the typed Rust error.

use hvrs_integrator::SimError;
use hvrs_model::ModelError;
use hvrs_sweep::SweepError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _core,
    HvrsError,
    PyValueError,
    "Bad input to hvrs: the message names the field, the value and the allowed range."
);
pyo3::create_exception!(
    _core,
    ArgumentError,
    HvrsError,
    "An argument of a Python call out of range (decimate, threads, shard, frequencies, road)."
);
pyo3::create_exception!(
    _core,
    ConfigError,
    HvrsError,
    "A configuration that is not physical or not readable (a parameter out of range, an unknown parameter, TOML)."
);
pyo3::create_exception!(
    _core,
    SpecError,
    HvrsError,
    "A sweep spec that cannot run (an axis, a size, the reference)."
);
pyo3::create_exception!(
    _core,
    RunError,
    HvrsError,
    "A valid configuration that cannot be run as asked (RK4 beyond its limit, a diverging or unstable system)."
);
pyo3::create_exception!(
    _core,
    FileError,
    HvrsError,
    "A file that cannot be read or used (a road profile, a table)."
);
pyo3::create_exception!(
    _core,
    InternalError,
    PyRuntimeError,
    "A broken invariant of the engine: a bug, please report it with the message."
);

/// A Python argument out of range.
pub fn argument(message: impl Into<String>) -> PyErr {
    ArgumentError::new_err(message.into())
}

/// A configuration error.
pub fn model(e: &ModelError) -> PyErr {
    match e {
        ModelError::RoadFile { .. } | ModelError::Io { .. } => FileError::new_err(e.to_string()),
        _ => ConfigError::new_err(one_line(e)),
    }
}

/// A run's error.
pub fn sim(e: &SimError) -> PyErr {
    match e {
        SimError::Model(m) => model(m),
        SimError::Internal(_) => InternalError::new_err(e.to_string()),
        _ => RunError::new_err(e.to_string()),
    }
}

/// A sweep's error.
pub fn sweep(e: &SweepError) -> PyErr {
    match e {
        SweepError::Model(m) => model(m),
        SweepError::Spec { .. } => SpecError::new_err(e.to_string()),
        SweepError::Internal(_) => InternalError::new_err(e.to_string()),
        SweepError::Interrupted { .. } => {
            pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string())
        }
        _ => FileError::new_err(e.to_string()),
    }
}

/// A TOML error's message with its excerpt (Python shows a multi-line message as it is).
fn one_line(e: &ModelError) -> String {
    match e.excerpt() {
        "" => e.to_string(),
        x => format!("{e}\n{x}"),
    }
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("HvrsError", py.get_type::<HvrsError>())?;
    m.add("ArgumentError", py.get_type::<ArgumentError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    Ok(())
}
