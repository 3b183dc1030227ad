//! Files written the one way both shells write them.

use std::path::PathBuf;

use pyo3::prelude::*;

/// Writes `text` to `path` atomically, as every hopper output is written: a temporary file
/// beside it, flushed to disk, then renamed over the target. OSError naming the path.
#[pyfunction]
fn write_atomic(py: Python<'_>, path: PathBuf, text: &str) -> crate::error::Result<()> {
    py.detach(|| crate::convert::write_atomic(&path, text.as_bytes()))
}

/// Registers the file functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(write_atomic, m)?)?;
    Ok(())
}
