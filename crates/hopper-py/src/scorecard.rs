//! The scorecard (docs/fidelity.md) from Python: its tasks run in parallel with the GIL
//! released, scored by the same core functions as `hopper scorecard`, with the claims'
//! continuous margins and bootstrap confidence for searches over robots.

use pyo3::prelude::*;
use serde_json::json;

use hopper_core::scorecard::{bootstrap, plan_with, run_task, score, Margins};
use hopper_core::{report, Robot as CoreRobot};

use crate::convert::jobs as jobs_arg;
use crate::error::{guarded, Error, Result};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot};

/// Most random sequences per claim (as `hopper scorecard --random`).
const MAX_RANDOM: usize = 100_000;

/// Most bootstrap resamples.
const MAX_RESAMPLES: usize = 1_000_000;

/// The scorecard of `robot` over `random` random sequences per claim numbered from `first`
/// (the return map only if `return_map`), as JSON: `scorecard` (as in `hopper scorecard`'s
/// file), `margins`, and `confidence` (`resamples` bootstrap resamples, seeded by `seed`;
/// empty for 0).
#[pyfunction]
#[pyo3(signature = (robot = None, random = 1000, first = 0, return_map = true, resamples = 0, seed = 0, jobs = None))]
#[allow(clippy::too_many_arguments)]
pub fn scorecard(
    py: Python<'_>,
    robot: Option<&Robot>,
    random: usize,
    first: usize,
    return_map: bool,
    resamples: usize,
    seed: u64,
    jobs: Option<i64>,
) -> Result<String> {
    if random == 0 || random > MAX_RANDOM {
        return Err(Error::value(format!("random = {random}: must be in 1..={MAX_RANDOM}")));
    }
    if first > usize::MAX / 2 {
        return Err(Error::value(format!("first = {first}: too large")));
    }
    if resamples > MAX_RESAMPLES {
        return Err(Error::value(format!("resamples = {resamples}: must be in 0..={MAX_RESAMPLES}")));
    }
    let jobs = jobs_arg(jobs)?;
    let params = robot_params(robot)?;
    let robot = guarded(|| CoreRobot::new(params))?;
    let tasks = plan_with(random, first, return_map);
    let results = par_map(py, jobs, &tasks, |t, _| run_task(&robot, t).map(Some))?;
    let doc = py.detach(|| {
        let card = score(&robot, &tasks, &results);
        let confidence = if resamples > 0 { bootstrap(&robot, &tasks, &results, resamples, seed) } else { vec![] };
        json!({
            "robot": robot.params(),
            "random": random,
            "first": first,
            "margins": Margins::of(&card),
            "confidence": confidence,
            "scorecard": card,
        })
    });
    Ok(report::to_json(&doc))
}

/// Adds the scorecard to the module.
pub fn register(m: &Bound<'_, PyModule>) -> Result<()> {
    m.add_function(wrap_pyfunction!(scorecard, m)?)?;
    Ok(())
}
