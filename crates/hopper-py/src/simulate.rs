//! `simulate`: one run of a frequency policy, with numpy trajectories.

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use hopper_core::report::{self, sim_document};
use hopper_core::sim::{simulate_cancellable, Until};
use hopper_core::{RobotParams, SimOptions, Start};

use crate::error::{Error, Result};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot, Terrain};

/// The result of [`simulate`]: trajectories as numpy arrays, the rest as JSON for the Python
/// wrapper to decode.
#[pyclass(module = "hopper._hopper", frozen)]
pub struct SimResult {
    result: hopper_core::SimResult,
    params: RobotParams,
    terrain: hopper_core::Terrain,
    start: Start,
    omegas: Vec<f64>,
}

fn array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    v.to_vec().into_pyarray(py)
}

#[pymethods]
impl SimResult {
    /// The `hopper.sim/2` document, byte-identical to `hopper simulate --out x.json`.
    fn to_json(&self, py: Python<'_>) -> String {
        py.detach(|| {
            report::to_json(&sim_document(&self.params, &self.terrain, &self.start, &self.omegas, &self.result))
        })
    }

    /// Events, cycles, outcome and counters as JSON.
    fn records_json(&self) -> String {
        let r = &self.result;
        report::to_json(&serde_json::json!({
            "events": r.events, "cycles": r.cycles, "outcome": r.outcome, "counters": r.counters,
        }))
    }

    /// One trajectory array by name (`t`, `x`, `y`, `theta1`, `theta2`, `xdot`, `ydot`,
    /// `theta1dot`, `theta2dot`, `foot_x`, `foot_y`; `mode` as uint8).
    fn array<'py>(&self, py: Python<'py>, name: &str) -> Result<Bound<'py, PyAny>> {
        let Some(t) = self.result.trajectory.as_ref() else {
            return Err(Error::value("no trajectory: sample_rate was None"));
        };
        let v = match name {
            "t" => &t.t,
            "x" => &t.x,
            "y" => &t.y,
            "theta1" => &t.theta1,
            "theta2" => &t.theta2,
            "xdot" => &t.xdot,
            "ydot" => &t.ydot,
            "theta1dot" => &t.theta1dot,
            "theta2dot" => &t.theta2dot,
            "foot_x" => &t.foot_x,
            "foot_y" => &t.foot_y,
            "mode" => return Ok(t.mode.clone().into_pyarray(py).into_any()),
            _ => return Err(pyo3::exceptions::PyKeyError::new_err(format!("no trajectory array {name:?}")).into()),
        };
        Ok(array(py, v).into_any())
    }
}

/// Simulates `omegas` (Hz, one per motor cycle) from an apex `y0` m above the ground moving at
/// `xdot0` m/s; samples the trajectory at `sample_rate` Hz (None for none). Releases the GIL
/// and answers Ctrl-C within 50 ms.
// Python keyword arguments, not a Rust API: the count is the user's interface.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (omegas, robot = None, terrain = None, y0 = 0.03, xdot0 = 0.0, sample_rate = Some(500.0), record_events = true))]
pub fn simulate(
    py: Python<'_>,
    omegas: Vec<f64>,
    robot: Option<&Robot>,
    terrain: Option<&Terrain>,
    y0: f64,
    xdot0: f64,
    sample_rate: Option<f64>,
    record_events: bool,
) -> Result<SimResult> {
    let params = robot_params(robot)?;
    let terrain = terrain.map(|t| t.terrain.clone()).unwrap_or_default();
    let start = Start { y0, xdot0 };
    let opts = SimOptions { sample_rate_hz: sample_rate, record_events, until: Until::AllCycles };
    // On a worker thread, so that this one can look for Ctrl-C while it runs.
    let mut results = par_map(py, Some(1), &[()], |_, cancelled| {
        let robot = hopper_core::Robot::new(params.clone())?;
        simulate_cancellable(&robot, &terrain, &start, &omegas, &opts, cancelled)
    })?;
    let result = results.pop().ok_or_else(|| Error::internal("a simulation returned nothing"))?;
    Ok(SimResult { result, params, terrain, start, omegas })
}
