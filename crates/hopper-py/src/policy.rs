//! Policy files as the core's loader reads them ([`hopper_core::policy::load`]): Python asks it
//! what a file's policy is rather than reading the schema itself.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::count;
use crate::error::Result;
use crate::robot::{Robot, Terrain};

/// What the policy of a policy file's `text` is (run `run` of a campaign, None: its best run):
/// a dict of `kind` (`open_loop`, `feedback`, `linear`), `open_loop` (bool: the servo plays
/// only those), `omegas` (its frequencies in Hz when open-loop, else None), `run` (the campaign
/// run it came from, None for a file of one policy) and where it was recorded: `robot`
/// (`Robot`), `terrain` (`Terrain`), `start` (dict of `y0`, `xdot0`) and `distance` (m, or None).
/// ValueError naming the field for a bad file (`schema = "hopper.sweep/1"`, `run = 7`).
#[pyfunction]
#[pyo3(signature = (text, run = None))]
pub fn policy_info<'py>(py: Python<'py>, text: &str, run: Option<i64>) -> Result<Bound<'py, PyDict>> {
    let run = run.map(|r| count("run", r)).transpose()?;
    let loaded = hopper_core::policy::load(text, run)?;
    let d = PyDict::new(py);
    d.set_item("kind", loaded.kind)?;
    d.set_item("open_loop", loaded.is_open_loop())?;
    d.set_item("omegas", loaded.policy.frequencies().map(<[f64]>::to_vec))?;
    d.set_item("run", loaded.run)?;
    let r = loaded.recorded;
    d.set_item("robot", Robot { params: r.robot })?;
    d.set_item("terrain", Terrain { terrain: r.terrain })?;
    let start = PyDict::new(py);
    start.set_item("y0", r.start.y0)?;
    start.set_item("xdot0", r.start.xdot0)?;
    d.set_item("start", start)?;
    d.set_item("distance", r.distance)?;
    Ok(d)
}

/// Registers `policy_info`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(policy_info, m)?)
}
