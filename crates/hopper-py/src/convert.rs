//! Small conversions shared by the bindings: arguments checked and named, files read and
//! written.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use hopper_host::{FileKind, LockError, OutputLock};

use crate::error::{Error, Result};

/// Reads a text file; failures are `OSError` (`FileNotFoundError`, …) naming the path.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, &e))
}

/// Writes `contents` to `path` atomically, as the CLI does ([`hopper_host::write_atomic`]).
/// Failures are `OSError` naming the path (`ValueError` for a path without a file name).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    hopper_host::write_atomic(path, contents).map_err(|e| match e.kind() {
        std::io::ErrorKind::InvalidInput => Error::value(format!("{}: {e}", path.display())),
        _ => Error::io(path, &e),
    })
}

/// Takes `path`'s output lock and checks that a writer of the kinds `writes` may replace what
/// it holds, as every CLI `--out` is checked ([`hopper_host::lock_output`],
/// [`hopper_host::check_replace`]): `OSError` while another writer holds it, `FileExistsError`
/// naming what it holds when that is of another kind, unless `force`. The lock is held until
/// the returned guard drops.
pub fn lock_for_writing(path: &Path, writes: &[FileKind], force: bool) -> Result<OutputLock> {
    let lock = hopper_host::lock_output(path).map_err(|e| match e {
        LockError::Io(lock, e) => Error::io(&lock, &e),
        held => Error::io(path, &std::io::Error::other(held.to_string())),
    })?;
    hopper_host::check_replace(path, writes, force)
        .map_err(|why| refused(path, &why.replace("--force", "force=True")))?;
    Ok(lock)
}

/// `FileExistsError` naming `path` and why it is not replaced.
pub fn refused(path: &Path, why: &str) -> Error {
    Error::io(path, &std::io::Error::new(std::io::ErrorKind::AlreadyExists, why))
}

/// Writes the hopper document `text` (its kind is its own `schema` tag) to `path` as every
/// hopper writer does: under the output's lock, over no file of another kind unless `force`
/// ([`lock_for_writing`]), atomically ([`write_atomic`]).
pub fn save_document(path: &Path, text: &str, force: bool) -> Result<()> {
    let doc: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| Error::value(format!("{}: the text to write is not JSON: {e}", path.display())))?;
    let Some(tag) = doc["schema"].as_str().filter(|t| t.starts_with("hopper.")) else {
        return Err(Error::value(format!("{}: the text to write has no hopper schema tag", path.display())));
    };
    let _lock = lock_for_writing(path, &[FileKind::document(tag)], force)?;
    write_atomic(path, text.as_bytes())
}

/// A count argument: a non-negative int, else `ValueError` naming `name`.
pub fn count(name: &str, value: i64) -> Result<usize> {
    usize::try_from(value).map_err(|_| Error::value(format!("{name} = {value}: must not be negative")))
}

/// The `jobs` argument: a thread count in 1..=[`hopper_core::limits::MAX_JOBS`] (`None`: one
/// per core), checked before any work by the check the pool makes.
pub fn jobs(value: Option<i64>) -> Result<Option<usize>> {
    let n = value.map(|n| count("jobs", n)).transpose()?;
    if let Some(n) = n {
        hopper_core::limits::check_jobs("jobs", n)?;
    }
    Ok(n)
}

/// A 64-bit seed argument: an int in `0..=2^64 - 1`.
pub fn seed_value(obj: &Bound<'_, PyAny>) -> Result<u64> {
    if let Ok(v) = obj.extract::<u64>() {
        return Ok(v);
    }
    if obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>() {
        return Err(Error::value(format!("seed = {obj}: must be an int in 0..=18446744073709551615")));
    }
    Err(Error::type_error(format!("seed: expected an int, got {}", obj.get_type().name()?)))
}

/// A list of values each finite and the list not empty, else `ValueError` naming `name`.
pub fn finite_values(name: &str, values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(Error::value(format!("{name}: no values")));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::value(format!("{name}[{i}] = {}: must be a finite number", values[i])));
    }
    Ok(())
}

/// Decodes JSON text into Python objects with the standard `json` module.
pub fn json_loads<'py>(py: Python<'py>, text: &str) -> Result<Bound<'py, PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?)
}

/// A Python scalar keyword value as JSON: bool, int, float, str or None.
pub fn json_value(key: &str, v: &Bound<'_, PyAny>) -> Result<serde_json::Value> {
    if v.is_none() {
        Ok(serde_json::Value::Null)
    } else if v.is_instance_of::<PyBool>() {
        Ok(serde_json::Value::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() || v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        serde_json::Number::from_f64(x)
            .map(serde_json::Value::Number)
            .ok_or_else(|| Error::value(format!("{key} = {x}: must be a finite number")))
    } else if v.is_instance_of::<PyString>() {
        Ok(serde_json::Value::String(v.extract()?))
    } else {
        Err(Error::type_error(format!("{key}: expected a number, bool or str, got {}", v.get_type().name()?)))
    }
}

/// Keyword arguments as (name, JSON value) pairs.
pub fn overrides(kwargs: Option<&Bound<'_, PyDict>>) -> Result<Vec<(String, serde_json::Value)>> {
    let mut out = vec![];
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let key: String = k.extract()?;
            out.push((key.clone(), json_value(&key, &v)?));
        }
    }
    Ok(out)
}
