//! Python exceptions for blimpsim's errors, and the one helper every long
//! call goes through (GIL released, error mapped).
//!
//! The tree: `BlimpError` > `ConfigError` (also a `ValueError`),
//! `ActionError` (also a `ValueError`), `NeedsResetError` and
//! `SimulationError` (also `RuntimeError`s). A message is the Rust error
//! chain, outermost first, joined by ": ". A failing episode (divergence,
//! ground, time limit) is no error: it ends the episode (`terminated` or
//! `truncated`) and `info["failure"]` says why.

use blimpsim::env::EnvError;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::PyTypeInfo;

pyo3::create_exception!(_core, BlimpError, PyException, "Base class of blimpsim's errors.");

/// Registers the exception classes on the module. The subclasses also
/// derive from the builtin a caller would catch (ValueError,
/// RuntimeError), which `create_exception!` cannot express, so they are
/// made with `type()` here.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BlimpError", py.get_type::<BlimpError>())?;
    let make = |name: &str, builtin: Bound<'_, pyo3::types::PyType>, doc: &str| -> PyResult<()> {
        let bases = (py.get_type::<BlimpError>(), builtin);
        let ns = pyo3::types::PyDict::new(py);
        ns.set_item("__doc__", doc)?;
        ns.set_item("__module__", "blimpsim")?;
        let ty = py.get_type::<pyo3::types::PyType>().call1((name, bases, ns))?;
        m.add(name, ty)
    };
    make("ConfigError", PyValueError::type_object(py), "An invalid environment configuration.")?;
    make("ActionError", PyValueError::type_object(py), "An action of the wrong shape or not finite.")?;
    make("NeedsResetError", PyRuntimeError::type_object(py), "step() before reset() or after the episode ended.")?;
    make("SimulationError", PyRuntimeError::type_object(py), "An error inside the simulator.")?;
    Ok(())
}

/// The error and its sources, outermost first, joined by ": ".
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut parts = vec![e.to_string()];
    let mut cur = e.source();
    while let Some(s) = cur {
        let text = s.to_string();
        // thiserror's `#[error(transparent)]` and `{0}` wrappers repeat their source.
        if parts.last() != Some(&text) {
            parts.push(text);
        }
        cur = s.source();
    }
    parts.join(": ")
}

fn raise(py: Python<'_>, class: &str, message: String) -> PyErr {
    let module = match py.import("blimpsim._core") {
        Ok(m) => m,
        Err(e) => return e,
    };
    match module.getattr(class) {
        Ok(ty) => PyErr::from_type(ty.cast_into().expect("an exception class"), message),
        Err(e) => e,
    }
}

/// A blimpsim exception of class `class` ("ConfigError", ...).
pub fn error(py: Python<'_>, class: &str, message: impl Into<String>) -> PyErr {
    raise(py, class, message.into())
}

/// The Python exception of an environment error. In a vector the index is
/// kept in the message ("environment 3: ...") and the class is that of
/// the inner error.
pub fn env_error(py: Python<'_>, e: &EnvError) -> PyErr {
    let mut inner = e;
    while let EnvError::InVector { source, .. } = inner {
        inner = source;
    }
    let class = match inner {
        EnvError::ActionShape { .. } | EnvError::NonFiniteAction { .. } => "ActionError",
        EnvError::NeedsReset => "NeedsResetError",
        EnvError::Config(_) => "ConfigError",
        _ => "SimulationError",
    };
    raise(py, class, chain(e))
}

/// Runs `f` with the GIL released and maps its error.
pub fn run<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, EnvError> + Send) -> PyResult<T> {
    py.detach(f).map_err(|e| env_error(py, &e))
}
