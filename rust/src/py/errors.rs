//! Maps [`crate::Error`] to the Python exception classes of `gzmp.errors`, and turns a Rust
//! panic into a Python exception instead of letting it reach the interpreter.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::error::Error;

/// Instantiates `gzmp.errors.<class>(message)`; falls back to a builtin class when the Python
/// package is not importable (the extension used on its own).
fn raise(py: Python<'_>, class: &str, message: String, caller_fault: bool) -> PyErr {
    let made = py
        .import("gzmp.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|cls| cls.call1((message.clone(),)));
    match made {
        Ok(instance) => PyErr::from_value(instance),
        Err(_) if caller_fault => PyValueError::new_err(message),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

/// The Python exception for a gzmp error.
pub fn to_py(py: Python<'_>, err: Error) -> PyErr {
    let message = err.to_string();
    match err {
        Error::InvalidArgument(_) => raise(py, "InvalidArgumentError", message, true),
        Error::NoStabilizingSolution(_) => raise(py, "NoStabilizingSolutionError", message, true),
        Error::NotConverged { .. } => raise(py, "NotConvergedError", message, false),
        Error::EmptyQueue(_) => raise(py, "EmptyQueueError", message, true),
        Error::InvalidModel(_) => raise(py, "InvalidModelError", message, true),
        Error::Internal(_) => raise(py, "InternalError", message, false),
        Error::SimulationDiverged(_) => raise(py, "SimulationDivergedError", message, false),
    }
}

/// An `InternalError` with `message` (a bug in gzmp).
pub fn raise_internal(py: Python<'_>, message: String) -> PyErr {
    raise(py, "InternalError", message, false)
}

/// The `ConcurrentUseError` of a stateful object (`what`) called from a second thread while a
/// first is inside one of its methods.
pub fn in_use(py: Python<'_>, what: &str) -> PyErr {
    raise(
        py,
        "ConcurrentUseError",
        format!(
            "this {what} is in use by another thread: its calls change its state and cannot \
             interleave; give each thread its own (copy())"
        ),
        false,
    )
}

/// An `InvalidArgumentError` with `message`.
pub fn invalid(py: Python<'_>, message: String) -> PyErr {
    raise(py, "InvalidArgumentError", message, true)
}

/// Runs `f`, converting a panic into `gzmp.errors.InternalError` (a bug in gzmp, never an
/// abort) and a gzmp error into its Python class.
pub fn guarded<T>(py: Python<'_>, f: impl FnOnce() -> crate::Result<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(err)) => Err(to_py(py, err)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(
                py,
                "InternalError",
                format!("internal error in gzmp (please report): {what}"),
                false,
            ))
        }
    }
}

/// Like [`guarded`], with the GIL released while `f` runs.
pub fn guarded_detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> crate::Result<T> + Send,
) -> PyResult<T> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    guarded(py, move || match outcome {
        Ok(result) => result,
        Err(panic) => std::panic::resume_unwind(panic),
    })
}

/// Panics inside the guard: lets the tests check that a Rust panic reaches Python as
/// `gzmp.errors.InternalError` and leaves the interpreter running (never called otherwise).
#[pyfunction]
#[pyo3(name = "_panic_for_tests")]
pub fn py_panic_for_tests(py: Python<'_>, message: String) -> PyResult<()> {
    guarded(py, || -> crate::Result<()> { panic!("{message}") })
}
