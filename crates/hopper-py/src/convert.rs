//! Error mapping and small conversions shared by the bindings.

use std::io::Write;
use std::path::{Path, PathBuf};

use pyo3::exceptions::{
    PyFileNotFoundError, PyMemoryError, PyOSError, PyPermissionError, PyRuntimeError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use hopper_core::{CoreError, RobotParams};

use crate::robot::Robot;
use crate::SimulationError;

/// Bad input → `ValueError`; a request too large for memory → `MemoryError`; numerical failure
/// → `hopper.SimulationError`.
pub fn core_err(e: CoreError) -> PyErr {
    match e {
        CoreError::Numerical(_) => SimulationError::new_err(e.to_string()),
        CoreError::TooLarge { .. } => PyMemoryError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// An I/O error as the matching `OSError` subclass, its message naming the path.
pub fn io_err(path: &Path, e: &std::io::Error) -> PyErr {
    let msg = format!("{}: {e}", path.display());
    match e.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
        _ => PyOSError::new_err(msg),
    }
}

/// A panic caught at the boundary: a bug in hopper, raised as `RuntimeError`.
pub fn internal_err(message: &str) -> PyErr {
    PyRuntimeError::new_err(format!("hopper internal error (please report it): {message}"))
}

/// The text of a caught panic's payload.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// Runs a core call, mapping its error through [`core_err`] and a panic to [`internal_err`],
/// so that neither crosses into Python as a `PanicException`. Safe without the GIL.
pub fn guarded<R>(f: impl FnOnce() -> Result<R, CoreError>) -> PyResult<R> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(core_err),
        Err(payload) => Err(internal_err(&panic_message(payload.as_ref()))),
    }
}

/// Reads a text file; failures are `OSError` (`FileNotFoundError`, …) naming the path.
pub fn read_text(path: &Path) -> PyResult<String> {
    std::fs::read_to_string(path).map_err(|e| io_err(path, &e))
}

/// Writes `contents` to `path` atomically, as the CLI does: a temporary file in the same folder,
/// flushed to disk, then renamed over the target. Failures are `OSError` naming the path.
pub fn write_atomic(path: &Path, contents: &[u8]) -> PyResult<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let Some(name) = path.file_name() else {
        return Err(PyValueError::new_err(format!("{}: not a file name", path.display())));
    };
    let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, &e)
    })
}

/// The robot's parameters, or the default preset's.
pub fn robot_params(robot: Option<&Robot>) -> PyResult<RobotParams> {
    match robot {
        Some(r) => Ok(r.params.clone()),
        None => RobotParams::preset(hopper_core::params::DEFAULT_PRESET).map_err(core_err),
    }
}

/// A count argument: a non-negative int, else `ValueError` naming `name`.
pub fn count(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| PyValueError::new_err(format!("{name} = {value}: must not be negative")))
}

/// The `jobs` argument: worker threads in 1..=[`hopper_core::limits::MAX_JOBS`]; `None` for
/// every core.
pub fn jobs(value: Option<i64>) -> PyResult<Option<usize>> {
    let max = hopper_core::limits::MAX_JOBS;
    match value {
        None => Ok(None),
        Some(n) if n >= 1 && n as u64 <= max as u64 => Ok(Some(n as usize)),
        Some(n) => Err(PyValueError::new_err(format!("jobs = {n}: must be in 1..={max} (or None for every core)"))),
    }
}

/// A 64-bit seed argument: an int in `0..=2^64 - 1`.
pub fn seed_value(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    if let Ok(v) = obj.extract::<u64>() {
        return Ok(v);
    }
    if obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>() {
        return Err(PyValueError::new_err(format!("seed = {obj}: must be an int in 0..=18446744073709551615")));
    }
    Err(PyTypeError::new_err(format!("seed: expected an int, got {}", obj.get_type().name()?)))
}

/// A list of values each finite and the list not empty, else `ValueError` naming `name`.
pub fn finite_values(name: &str, values: &[f64]) -> PyResult<()> {
    if values.is_empty() {
        return Err(PyValueError::new_err(format!("{name}: no values")));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}[{i}] = {}: must be a finite number", values[i])));
    }
    Ok(())
}

/// Decodes JSON text into Python objects with the standard `json` module.
pub fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python scalar keyword value as JSON: bool, int, float, str or None.
pub fn json_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    if v.is_none() {
        Ok(serde_json::Value::Null)
    } else if v.is_instance_of::<PyBool>() {
        Ok(serde_json::Value::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() || v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        serde_json::Number::from_f64(x)
            .map(serde_json::Value::Number)
            .ok_or_else(|| PyValueError::new_err(format!("{key} = {x}: must be a finite number")))
    } else if v.is_instance_of::<PyString>() {
        Ok(serde_json::Value::String(v.extract()?))
    } else {
        Err(PyTypeError::new_err(format!("{key}: expected a number, bool or str, got {}", v.get_type().name()?)))
    }
}

/// Keyword arguments as (name, JSON value) pairs.
pub fn overrides(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, serde_json::Value)>> {
    let mut out = vec![];
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let key: String = k.extract()?;
            out.push((key.clone(), json_value(&key, &v)?));
        }
    }
    Ok(out)
}
