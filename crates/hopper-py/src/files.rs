//! Files written the one way both shells write them.

use std::path::PathBuf;

use pyo3::prelude::*;

/// Writes the hopper document `text` (JSON with a `schema` tag) to `path` as every hopper
/// output is written: under the output's lock (OSError while another writer holds it), over
/// no file of another kind than `text`'s schema unless `force` (FileExistsError naming what it
/// holds), atomically (a temporary file beside it, flushed to disk, then renamed over the
/// target). ValueError for a text that is no hopper document; OSError naming the path.
#[pyfunction]
#[pyo3(signature = (path, text, force = false))]
fn write_atomic(py: Python<'_>, path: PathBuf, text: &str, force: bool) -> crate::error::Result<()> {
    py.detach(|| crate::convert::save_document(&path, text, force))
}

/// Registers the file functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(write_atomic, m)?)?;
    Ok(())
}
