//! The body-dynamics analyses of §III (return map, fixed-frequency sweep, fixed points), run
//! in parallel over their grids; each returns its document, built by the same core function
//! the CLI calls.

use std::path::PathBuf;

use pyo3::prelude::*;

use hopper_core::analysis::{
    fixed_points as core_fixed_points, return_map_point, sweep_point, sweep_point_cancellable,
};
use hopper_core::{report, CoreError, Start};

use crate::convert::{finite_values, jobs as jobs_arg, save_document};
use crate::error::{guarded, Result};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot, Terrain};

/// Longest sweep, in motor cycles (as `hopper sweep --cycles`).
const MAX_SWEEP_CYCLES: usize = 100_000;

/// One analysis document (`hopper.return-map/2`, `hopper.sweep/2`, `hopper.fixed-points/2`).
#[pyclass(module = "hopper._hopper", frozen)]
pub struct Document {
    doc: serde_json::Value,
}

#[pymethods]
impl Document {
    /// The document, byte-identical to the CLI's `--out` file for the same request.
    fn to_json(&self, py: Python<'_>) -> String {
        py.detach(|| report::to_json(&self.doc))
    }

    /// Writes the document to `path` atomically (a temporary file renamed over it), under the
    /// lock every hopper writer takes, as the CLI's `--out` does: FileExistsError naming the
    /// path and what it holds when that is a file of another kind (another document, a file
    /// hopper did not write) unless `force`; OSError while another writer holds it.
    #[pyo3(signature = (path, force = false))]
    fn save(&self, py: Python<'_>, path: PathBuf, force: bool) -> Result<()> {
        let text = self.to_json(py);
        py.detach(|| save_document(&path, &text, force))
    }

    /// The schema tag, e.g. `hopper.sweep/2`.
    #[getter]
    fn schema(&self) -> String {
        self.doc["schema"].as_str().unwrap_or_default().to_string()
    }

    fn __repr__(&self) -> String {
        format!("Document(schema={:?})", self.schema())
    }
}

/// The resolved robot, checked.
fn core_robot(robot: Option<&Robot>) -> Result<hopper_core::Robot> {
    let params = robot_params(robot)?;
    guarded(|| hopper_core::Robot::new(params))
}

/// The return map over the grid `y0` (m) × `xdot0` (m/s) × `omega` (Hz): one motor cycle from
/// each start apex on flat ground, `jobs` threads, GIL released.
#[pyfunction]
#[pyo3(signature = (y0, xdot0, omega, robot = None, jobs = None))]
pub fn return_map(
    py: Python<'_>,
    y0: Vec<f64>,
    xdot0: Vec<f64>,
    omega: Vec<f64>,
    robot: Option<&Robot>,
    jobs: Option<i64>,
) -> Result<Document> {
    finite_values("y0", &y0)?;
    finite_values("xdot0", &xdot0)?;
    finite_values("omega", &omega)?;
    let jobs = jobs_arg(jobs)?;
    let grid = report::return_map_grid(&y0, &xdot0, &omega)?;
    let robot = core_robot(robot)?;
    // The first point checks the values before the rest are spent on.
    let (y, x, w) = grid[0];
    py.detach(|| guarded(|| return_map_point(&robot, y, x, w)))?;
    let rows = par_map(py, jobs, &grid, |&(y, x, w), _| return_map_point(&robot, y, x, w).map(Some))?;
    let doc = report::return_map_document(robot.params(), &y0, &xdot0, &omega, &rows);
    Ok(Document { doc })
}

/// Fixed-frequency runs: `cycles` motor cycles at each `omega` (Hz) on `terrain` from an apex
/// `y0` m above the ground moving at `xdot0` m/s; `jobs` threads, GIL released.
// Python keyword arguments, not a Rust API: the count is the user's interface.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (omega, cycles = 50, robot = None, terrain = None, y0 = 0.03, xdot0 = 0.0, jobs = None))]
pub fn sweep(
    py: Python<'_>,
    omega: Vec<f64>,
    cycles: i64,
    robot: Option<&Robot>,
    terrain: Option<&Terrain>,
    y0: f64,
    xdot0: f64,
    jobs: Option<i64>,
) -> Result<Document> {
    finite_values("omega", &omega)?;
    let cycles = usize::try_from(cycles)
        .ok()
        .filter(|c| (1..=MAX_SWEEP_CYCLES).contains(c))
        .ok_or_else(|| CoreError::invalid("cycles", cycles, &format!("must be in 1..={MAX_SWEEP_CYCLES}")))?;
    hopper_core::limits::check_sweep(omega.len(), cycles)?;
    let jobs = jobs_arg(jobs)?;
    let robot = core_robot(robot)?;
    let terrain = terrain.map(|t| t.terrain.clone()).unwrap_or_default();
    let start = Start { y0, xdot0 };
    py.detach(|| guarded(|| sweep_point(&robot, &terrain, &start, omega[0], 1)))?;
    let rows = par_map(py, jobs, &omega, |&w, cancelled| {
        sweep_point_cancellable(&robot, &terrain, &start, w, cycles, cancelled)
    })?;
    let doc = report::sweep_document(robot.params(), &terrain, &start, cycles, &rows);
    Ok(Document { doc })
}

/// Fixed points of the one-cycle map at each `omega` (Hz), by Newton from every start
/// (`y0_starts` m × `xdot_starts` m/s); `jobs` threads, GIL released.
#[pyfunction]
#[pyo3(signature = (omega, y0_starts, xdot_starts, robot = None, jobs = None))]
pub fn fixed_points(
    py: Python<'_>,
    omega: Vec<f64>,
    y0_starts: Vec<f64>,
    xdot_starts: Vec<f64>,
    robot: Option<&Robot>,
    jobs: Option<i64>,
) -> Result<Document> {
    finite_values("omega", &omega)?;
    finite_values("y0_starts", &y0_starts)?;
    finite_values("xdot_starts", &xdot_starts)?;
    let jobs = jobs_arg(jobs)?;
    let robot = core_robot(robot)?;
    let starts = report::fixed_point_starts(&y0_starts, &xdot_starts, omega.len())?;
    let (y, x, w) = (y0_starts[0], xdot_starts[0], omega[0]);
    py.detach(|| guarded(|| return_map_point(&robot, y, x, w)))?;
    let per_omega = par_map(py, jobs, &omega, |&w, _| core_fixed_points(&robot, w, &starts).map(Some))?;
    let rows: Vec<_> = per_omega.into_iter().flatten().collect();
    let doc = report::fixed_points_document(robot.params(), &starts, &rows);
    Ok(Document { doc })
}

/// Registers the analyses.
pub fn register(m: &Bound<'_, PyModule>) -> Result<()> {
    m.add_class::<Document>()?;
    m.add_function(wrap_pyfunction!(return_map, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(fixed_points, m)?)?;
    Ok(())
}
