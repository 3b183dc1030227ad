//! The bindings' one error type. Every function returns [`Result`], so `?` takes a core error, a
//! learner error or a Python exception alike; pyo3 raises it through `From<Error> for PyErr`,
//! the one place where core errors become Python exception classes.

use std::fmt::Display;
use std::path::Path;

use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyMemoryError, PyOSError, PyPermissionError, PyRuntimeError, PyTypeError,
    PyValueError,
};
use pyo3::prelude::*;

use hopper_core::error::LearnError;
use hopper_core::CoreError;

pyo3::create_exception!(
    _hopper,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "The integrator could not go on (step-size underflow, non-finite state, chattering events)."
);

/// An error on its way to Python: a core error not yet given its exception class, or an
/// exception already made (a bad argument, an I/O failure, KeyboardInterrupt).
#[derive(Debug)]
pub enum Error {
    /// From `hopper-core`; raised as described at [`Error::into_pyerr_in`].
    Core(CoreError),
    /// Raised as it is.
    Python(PyErr),
}

/// The result of every binding.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<CoreError> for Error {
    fn from(e: CoreError) -> Self {
        Error::Core(e)
    }
}

impl From<LearnError> for Error {
    fn from(e: LearnError) -> Self {
        Error::Core(CoreError::Learn(e))
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Python(e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        e.into_pyerr_in(None)
    }
}

impl Error {
    /// The Python exception, its message led by `context` where given (the file or the
    /// environment it is about). Bad input is `ValueError`, a request too large for memory
    /// `MemoryError`, a numerical failure `hopper.SimulationError`.
    fn into_pyerr_in(self, context: Option<&dyn Display>) -> PyErr {
        let lead = |msg: String| match context {
            Some(c) => format!("{c}: {msg}"),
            None => msg,
        };
        match self {
            Error::Core(e @ (CoreError::Numerical(_) | CoreError::Chattering { .. })) => {
                SimulationError::new_err(lead(e.to_string()))
            }
            Error::Core(e @ CoreError::TooLarge { .. }) => PyMemoryError::new_err(lead(e.to_string())),
            Error::Core(e) => PyValueError::new_err(lead(e.to_string())),
            Error::Python(e) if context.is_none() => e,
            Error::Python(e) => Python::attach(|py| {
                let msg = lead(e.value(py).to_string());
                PyErr::from_type(e.get_type(py), msg)
            }),
        }
    }

    /// The same error, its message led by what it is about (`results.json: …`, `env 3: …`).
    pub fn within(self, context: impl Display) -> Error {
        Error::Python(self.into_pyerr_in(Some(&context)))
    }

    /// A `ValueError` with `message`.
    pub fn value(message: impl Into<String>) -> Error {
        Error::Python(PyValueError::new_err(message.into()))
    }

    /// A `TypeError` with `message`.
    pub fn type_error(message: impl Into<String>) -> Error {
        Error::Python(PyTypeError::new_err(message.into()))
    }

    /// A panic caught at the boundary: a bug in hopper, raised as `RuntimeError`.
    pub fn internal(message: &str) -> Error {
        Error::Python(PyRuntimeError::new_err(format!("hopper internal error (please report it): {message}")))
    }

    /// An I/O error as the matching `OSError` subclass, its message naming the path.
    pub fn io(path: &Path, e: &std::io::Error) -> Error {
        let msg = format!("{}: {e}", path.display());
        Error::Python(match e.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
            std::io::ErrorKind::AlreadyExists => PyFileExistsError::new_err(msg),
            _ => PyOSError::new_err(msg),
        })
    }
}

pub use hopper_host::parallel::panic_message;

/// Runs a core call, a panic becoming [`Error::internal`], so that neither an error nor a panic
/// crosses into Python as a `PanicException`. Safe without the GIL.
pub fn guarded<R, E: Into<Error>>(f: impl FnOnce() -> std::result::Result<R, E>) -> Result<R> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(Into::into),
        Err(payload) => Err(Error::internal(&panic_message(payload.as_ref()))),
    }
}
