//! Policy files as the core's loader reads them ([`hopper_core::policy::load`]): Python asks it
//! what a file's policy is rather than reading the schema itself; linear policies are played and
//! recorded by the core's own ([`hopper_core::policy::Linear`]), for `scripts/train_linear_cmaes.py`.

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::linear::{LinearPolicy, LinearTraining};
use hopper_core::policy::Linear;
use hopper_core::{SimOptions, Start};

use crate::convert::count;
use crate::error::{Error, Result};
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

/// Plays every linear policy of `policies` (each a `hopper.linear/3` file's `policy` table, a
/// dict) on every terrain of `terrains` from (`y0` m, `xdot0` m/s) for at most `max_cycles`
/// cycles, by the core's linear policy and its one play loop, the pairs in parallel on
/// `threads` threads with the GIL released. Returns a dict of `cycles` (cycles completed, an
/// int64 array of shape policies × terrains), `distance` (m, the same shape) and `status` (how
/// each ended, a list of lists of str). ValueError naming the field for a bad policy.
#[pyfunction]
#[pyo3(signature = (policies, robot, terrains, y0, xdot0, max_cycles, threads = None))]
#[allow(clippy::too_many_arguments)]
pub fn play_linear<'py>(
    py: Python<'py>,
    policies: Vec<Bound<'py, PyAny>>,
    robot: &Robot,
    terrains: Vec<Terrain>,
    y0: f64,
    xdot0: f64,
    max_cycles: i64,
    threads: Option<i64>,
) -> Result<Bound<'py, PyDict>> {
    let max_cycles = count("max_cycles", max_cycles)?;
    let policies = policies
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let policy: LinearPolicy =
                pythonize::depythonize(p).map_err(|e| Error::value(format!("policies[{i}]: {e}")))?;
            policy.observation().map_err(|e| Error::from(e).within(format!("policies[{i}]")))?;
            Ok(policy)
        })
        .collect::<Result<Vec<_>>>()?;
    let start = Start { y0, xdot0 };
    start.validate()?;
    let robot = hopper_core::Robot::new(robot.params.clone())?;
    let terrains: Vec<hopper_core::Terrain> = terrains.into_iter().map(|t| t.terrain).collect();
    let pairs: Vec<(usize, usize)> =
        (0..policies.len()).flat_map(|p| (0..terrains.len()).map(move |t| (p, t))).collect();
    let opts = SimOptions::default();
    let pool = crate::parallel::thread_pool("threads", crate::convert::jobs(threads)?)?;
    let out = crate::parallel::par_map_on(py, &pool, &pairs, |&(p, t), cancelled| {
        let mut linear = Linear::new(policies[p].clone(), Some(max_cycles))?;
        let played = hopper_core::policy::play_cancellable(
            &mut linear,
            &robot,
            &terrains[t],
            &start,
            &opts,
            max_cycles,
            cancelled,
        )?;
        Ok(played.map(|r| r.outcome))
    })?;
    let shape = [policies.len(), terrains.len()];
    let cycles: Vec<i64> = out.iter().map(|o| o.cycles_completed as i64).collect();
    let distance: Vec<f64> = out.iter().map(|o| o.distance).collect();
    let status: Vec<Vec<String>> =
        out.chunks(terrains.len().max(1)).map(|row| row.iter().map(|o| o.status.to_string()).collect()).collect();
    let d = PyDict::new(py);
    d.set_item("cycles", cycles.into_pyarray(py).reshape(shape)?)?;
    d.set_item("distance", distance.into_pyarray(py).reshape(shape)?)?;
    d.set_item("status", status)?;
    Ok(d)
}

/// The `hopper.linear/3` document, as the JSON text the core writes, of `policy` (a
/// `hopper.linear/3` file's `policy` table, a dict) trained as `training` records (a dict of
/// `optimiser`, `episodes`, `settings`): its replay is the policy played by `robot` on
/// `terrain` from (`y0` m, `xdot0` m/s) for at most `max_cycles` cycles, what `hopper simulate
/// --policy` reproduces. ValueError naming the field for a bad policy or record.
#[pyfunction]
#[pyo3(signature = (policy, robot, terrain, y0, xdot0, max_cycles, training))]
#[allow(clippy::too_many_arguments)]
pub fn linear_document(
    py: Python<'_>,
    policy: Bound<'_, PyAny>,
    robot: &Robot,
    terrain: &Terrain,
    y0: f64,
    xdot0: f64,
    max_cycles: i64,
    training: Bound<'_, PyAny>,
) -> Result<String> {
    let max_cycles = count("max_cycles", max_cycles)?;
    let policy: LinearPolicy = pythonize::depythonize(&policy).map_err(|e| Error::value(format!("policy: {e}")))?;
    let training: LinearTraining =
        pythonize::depythonize(&training).map_err(|e| Error::value(format!("training: {e}")))?;
    let start = Start { y0, xdot0 };
    start.validate()?;
    let (params, terrain) = (robot.params.clone(), terrain.terrain.clone());
    let doc =
        py.detach(|| hopper_core::policy::linear_document(policy, params, terrain, start, max_cycles, training))?;
    Ok(hopper_core::report::to_json(&doc))
}

/// Registers `policy_info`, `play_linear` and `linear_document`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(policy_info, m)?)?;
    m.add_function(wrap_pyfunction!(play_linear, m)?)?;
    m.add_function(wrap_pyfunction!(linear_document, m)?)
}
