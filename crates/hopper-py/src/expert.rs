//! The model-predictive controller as an expert for imitation learning: `ModelPredictive`
//! (one controller, its tree kept from one decision to the next) and `label_states` (many
//! cycle-start states labelled with the controller's action on the parallel map, the GIL
//! released).

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::dynamics::DIM;
use hopper_core::error::parse_toml;
use hopper_core::policy::{ModelPredictive as Core, MpcSettings, Policy};

use crate::convert::jobs;
use crate::error::{guarded, Error, Result};
use crate::robot::{Robot, Terrain};

/// The settings of TOML text `settings` (None: the defaults).
fn settings(settings: Option<&str>) -> Result<MpcSettings> {
    Ok(match settings {
        Some(text) => parse_toml("mpc settings", text)?,
        None => MpcSettings::default(),
    })
}

/// The model-predictive controller planning with `robot` over `terrain`; `settings` is the
/// TOML text of `hopper simulate --mpc` (None: the defaults).
#[pyclass(module = "hopper._hopper", unsendable)]
pub struct ModelPredictive {
    inner: Core,
}

#[pymethods]
impl ModelPredictive {
    #[new]
    #[pyo3(signature = (robot, terrain, settings = None))]
    fn new(robot: &Robot, terrain: &Terrain, settings: Option<&str>) -> Result<Self> {
        let s = self::settings(settings)?;
        let inner = guarded(|| Core::new(s, robot.params.clone(), terrain.terrain.clone()))?;
        Ok(ModelPredictive { inner })
    }

    /// The index into `actions_hz` of cycle `cycle`'s action from the observed state `state`
    /// (`[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`, m, rad, m/s, rad/s).
    fn decide(&mut self, py: Python<'_>, cycle: usize, state: [f64; DIM]) -> Result<usize> {
        let inner = &mut self.inner;
        py.detach(|| guarded(|| inner.decide(cycle, &state)))
    }

    /// The controller as the shield of another policy's action `proposed` (an index into
    /// `actions_hz`) at cycle `cycle` from the observed `state`: `(action, overridden)`, the
    /// action to play (`proposed` unless its lookahead finds no way on after it, then the
    /// nearest that has one) and whether it is not `proposed`; it counts as this cycle's decision.
    fn shield(&mut self, py: Python<'_>, cycle: usize, state: [f64; DIM], proposed: usize) -> Result<(usize, bool)> {
        let inner = &mut self.inner;
        py.detach(|| guarded(|| inner.shield(cycle, &state, proposed)))
    }

    /// The frequencies it chooses among, Hz.
    #[getter]
    fn actions_hz(&self) -> Vec<f64> {
        self.inner.settings().actions_hz.clone()
    }

    /// Its lookahead levels: motor cycles simulated ahead of each decision.
    #[getter]
    fn depth(&self) -> usize {
        self.inner.settings().depth
    }

    /// The state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` its last decision planned from: with a
    /// `[filter]` in its settings the filter's estimate, else the state observed (None before
    /// its first decision).
    #[getter]
    fn planned_from(&self) -> Option<[f64; DIM]> {
        self.inner.planned_from().copied()
    }

    /// The last cycle was played at `omega_hz` Hz, not at its choice: the next decision (and
    /// its filter's prediction) starts from that frequency.
    fn played_elsewhere(&mut self, omega_hz: f64) -> Result<()> {
        if !(omega_hz.is_finite() && omega_hz > 0.0) {
            return Err(Error::value(format!("omega_hz = {omega_hz}: must be finite and > 0 Hz")));
        }
        self.inner.played_elsewhere(omega_hz);
        Ok(())
    }

    /// Forgets the kept tree (a new episode begins).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Work spent deciding so far: a dict of `decisions`, `cycles_simulated`, `rhs_evals`.
    fn work<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let w = self.inner.work();
        let d = PyDict::new(py);
        d.set_item("decisions", self.inner.decisions())?;
        d.set_item("cycles_simulated", w.cycles_simulated)?;
        d.set_item("rhs_evals", w.rhs_evals)?;
        Ok(d)
    }
}

/// Labels cycle-start states with the controller's action. `episodes` is a list of
/// `(terrain_index, first_cycle, states)`: consecutive cycle-start states of one episode over
/// `terrains[terrain_index]` from cycle `first_cycle` on, each `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`.
/// One controller per episode decides its states in order (its tree reused where it predicted
/// the next state), the episodes on `jobs` threads (None: one per core) with the GIL released;
/// the labels do not depend on the thread count. Returns `(labels, work)`: one int array of
/// action indices per episode, and a dict of `decisions`, `cycles_simulated`, `rhs_evals`.
#[pyfunction]
#[pyo3(signature = (robot, terrains, episodes, settings = None, jobs = None))]
#[allow(clippy::type_complexity)]
fn label_states<'py>(
    py: Python<'py>,
    robot: &Robot,
    terrains: Vec<Terrain>,
    episodes: Vec<(usize, usize, Vec<[f64; DIM]>)>,
    settings: Option<&str>,
    jobs: Option<i64>,
) -> Result<(Vec<Bound<'py, PyArray1<i64>>>, Bound<'py, PyDict>)> {
    let s = self::settings(settings)?;
    s.validate()?;
    for (e, (t, first, states)) in episodes.iter().enumerate() {
        if *t >= terrains.len() {
            return Err(Error::value(format!("episodes[{e}]: terrain_index = {t}: only {} terrains", terrains.len())));
        }
        if first.checked_add(states.len()).is_none_or(|n| n > 100_000) {
            return Err(Error::value(format!("episodes[{e}]: first_cycle = {first}: must be below 100000")));
        }
        if let Some(i) = states.iter().position(|y| y.iter().any(|v| !v.is_finite())) {
            return Err(Error::value(format!("episodes[{e}]: states[{i}]: not finite")));
        }
    }
    let terrains: Vec<hopper_core::Terrain> = terrains.into_iter().map(|t| t.terrain).collect();
    let params = robot.params.clone();
    let jobs = self::jobs(jobs)?;
    let out = crate::parallel::par_map(py, jobs, &episodes, |(t, first, states), cancelled| {
        let mut mpc = Core::new(s.clone(), params.clone(), terrains[*t].clone())?;
        let mut labels = Vec::with_capacity(states.len());
        for (k, y) in states.iter().enumerate() {
            if cancelled() {
                return Ok(None);
            }
            labels.push(mpc.decide(first + k, y)? as i64);
        }
        Ok(Some((labels, mpc.work(), mpc.decisions())))
    })?;
    let work = PyDict::new(py);
    let (mut d, mut c, mut r) = (0u64, 0u64, 0u64);
    let mut labels = Vec::with_capacity(out.len());
    for (l, w, n) in out {
        d += n;
        c += w.cycles_simulated;
        r += w.rhs_evals;
        labels.push(l.into_pyarray(py));
    }
    work.set_item("decisions", d)?;
    work.set_item("cycles_simulated", c)?;
    work.set_item("rhs_evals", r)?;
    Ok((labels, work))
}

/// Registers `ModelPredictive` and `label_states`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ModelPredictive>()?;
    m.add_function(wrap_pyfunction!(label_states, m)?)
}
