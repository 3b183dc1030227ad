//! `Episodes`: a batch of cycle-by-cycle episodes for `hopper.gym`, stepped together in one call
//! with the GIL released, on a rayon pool the batch keeps.

use std::sync::{Arc, Mutex};

use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyIndexError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::observe::{History, Observation};
use hopper_core::sim::{Episode, SimOptions};
use hopper_core::Start;

use crate::error::{guarded, Error, Result};
use crate::robot::{Robot, Terrain};

type Slot = Episode<Arc<hopper_core::Robot>, Arc<hopper_core::Terrain>>;

/// `num_envs` episode slots; each is (re)started by `reset` and advanced by `step`.
#[pyclass(module = "hopper._hopper")]
pub struct Episodes {
    slots: Vec<Option<Slot>>,
    /// Each slot's cycles since its reset, for an observation that reads them.
    histories: Vec<History>,
    observation: Observation,
    pool: rayon::ThreadPool,
}

/// What one cycle left: the observation after it and the cycle's record.
struct CycleOut {
    obs: Vec<f64>,
    delta_x: f64,
    failed: bool,
    index: i64,
    t_start: f64,
    t_end: f64,
    touchdown: f64,
    liftoff: f64,
    apex: f64,
    gait: i64,
    failure: &'static str,
    distance: f64,
    counters: [i64; 4],
}

/// The observation of `ep`'s state, then `history`'s entries.
fn observe(ep: &Slot, observation: &Observation, history: &History) -> Vec<f64> {
    let mut obs = Vec::with_capacity(observation.len() + history.len());
    observation.observe(ep.robot(), ep.terrain(), ep.state(), &mut obs);
    history.append_to(&mut obs);
    obs
}

fn cycle_out(ep: &Slot, observation: &Observation, history: &History) -> CycleOut {
    let c = ep.cycles().last().expect("a cycle was run");
    let x_start = ep.cycles().len().checked_sub(2).map_or(0.0, |i| ep.cycles()[i].x_end);
    let obs = observe(ep, observation, history);
    let k = ep.counters();
    CycleOut {
        obs,
        delta_x: c.x_end - x_start,
        failed: c.failure.is_some(),
        index: c.index as i64,
        t_start: c.t_start,
        t_end: c.t_end,
        touchdown: c.touchdown_s.unwrap_or(f64::NAN),
        liftoff: c.liftoff_s.unwrap_or(f64::NAN),
        apex: c.apex_height_m.unwrap_or(f64::NAN),
        gait: c.gait.map_or(0, i64::from),
        failure: c.failure.map_or("", |f| f.name()),
        distance: ep.distance(),
        counters: [k.rhs_evals, k.accepted, k.rejected, k.segments].map(|v| v as i64),
    }
}

#[pymethods]
impl Episodes {
    /// `num_envs` empty slots observing the ground `ahead` m ahead of the foot and the last
    /// `history` cycles (`hopper_core::observe::History`: 0..=8), stepped on `threads` threads
    /// (None: one per core).
    #[new]
    #[pyo3(signature = (num_envs, ahead, threads = None, history = 0))]
    fn new(num_envs: usize, ahead: Vec<f64>, threads: Option<usize>, history: usize) -> Result<Self> {
        if num_envs == 0 || num_envs > 65_536 {
            return Err(Error::value(format!("num_envs = {num_envs}: must be in 1..=65536")));
        }
        let observation = Observation::new(ahead)?;
        let history =
            History::new(history).map_err(|e| Error::value(e.to_string().replace("history_cycles", "history")))?;
        let pool = crate::parallel::thread_pool("threads", threads)?;
        Ok(Episodes {
            slots: (0..num_envs).map(|_| None).collect(),
            histories: vec![history; num_envs],
            observation,
            pool,
        })
    }

    /// Slot `i`'s cycles run so far and its state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` (m, rad,
    /// m/s, rad/s): what the next cycle starts from.
    fn state<'py>(&self, py: Python<'py>, i: usize) -> Result<(usize, Bound<'py, PyArray1<f64>>)> {
        let n = self.slots.len();
        let slot = self.slots.get(i).ok_or_else(|| PyIndexError::new_err(format!("slot {i} of {n}")))?;
        let ep = slot.as_ref().ok_or_else(|| PyRuntimeError::new_err(format!("slot {i} was never reset")))?;
        Ok((ep.cycles().len(), ep.state().to_vec().into_pyarray(py)))
    }

    /// Names of the observation's entries, in order (the history's last).
    fn observation_names(&self) -> Vec<String> {
        let mut names = self.observation.names();
        names.extend(self.histories[0].names());
        names
    }

    /// Lower and upper bounds of the observation's entries.
    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (mut lo, mut hi) = self.observation.bounds();
        let (hlo, hhi) = self.histories[0].bounds();
        lo.extend(hlo);
        hi.extend(hhi);
        (lo.into_pyarray(py), hi.into_pyarray(py))
    }

    /// Starts slot `i` afresh: `robot` over `terrain` from an apex `y0` m above the ground at
    /// `xdot0` m/s. Returns the observation before the first cycle.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        robot: &Robot,
        terrain: &Terrain,
        y0: f64,
        xdot0: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let n = self.slots.len();
        let slot = self.slots.get_mut(i).ok_or_else(|| PyIndexError::new_err(format!("slot {i} of {n}")))?;
        let (params, terrain) = (robot.params.clone(), terrain.terrain.clone());
        let ep = guarded(|| {
            let robot = Arc::new(hopper_core::Robot::new(params)?);
            let opts = SimOptions { sample_rate_hz: None, record_events: false, ..Default::default() };
            Episode::new(robot, Arc::new(terrain), Start { y0, xdot0 }, opts)
        })?;
        let history = &mut self.histories[i];
        history.clear();
        let obs = observe(&ep, &self.observation, history);
        *slot = Some(ep);
        Ok(obs.into_pyarray(py))
    }

    /// Runs one motor cycle in every slot where `active` is true, slot `i` at `omegas[i]` Hz,
    /// in parallel with the GIL released; Ctrl-C is answered within a cycle (KeyboardInterrupt,
    /// the slots it stopped over and to be reset). Returns a dict of arrays over the active slots, in
    /// slot order: `obs` (n × entries), `delta_x` (m), `failed`, `cycle`, `t_start`, `t_end`,
    /// `touchdown_s`, `liftoff_s`, `apex_height_m` (s, s, s, s, m; NaN where none), `gait` (0
    /// where none), `failure` (list of str, "" where none), `distance` (m), `rhs_evals`,
    /// `accepted`, `rejected`, `segments`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        omegas: PyReadonlyArray1<'py, f64>,
        active: PyReadonlyArray1<'py, bool>,
    ) -> Result<Bound<'py, PyDict>> {
        let (omegas, active) =
            (omegas.as_slice().map_err(PyErr::from)?.to_vec(), active.as_slice().map_err(PyErr::from)?.to_vec());
        let n = self.slots.len();
        if omegas.len() != n || active.len() != n {
            return Err(Error::value(format!(
                "omegas and active: expected {n} values each, got {} and {}",
                omegas.len(),
                active.len()
            )));
        }
        if let Some(i) = (0..n).find(|&i| active[i] && self.slots[i].is_none()) {
            return Err(PyRuntimeError::new_err(format!("slot {i} was never reset")).into());
        }
        let observation = &self.observation;
        // Each active slot behind a lock of its own, so the shared map can hand it to a worker.
        let items: Vec<(usize, Mutex<(&mut Slot, &mut History)>)> = (self.slots.iter_mut().zip(&mut self.histories))
            .enumerate()
            .filter(|(i, _)| active[*i])
            .map(|(i, (slot, history))| (i, Mutex::new((slot.as_mut().expect("checked above"), history))))
            .collect();
        // A core error is one slot's result (raised after all have run), not the map's failure.
        let results = crate::parallel::par_map_on(py, &self.pool, &items, |(i, slot), cancelled| {
            let mut guard = slot.lock().unwrap_or_else(|e| e.into_inner());
            let (ep, history) = &mut *guard;
            if !history.is_empty() {
                let mut start = Vec::with_capacity(observation.len());
                observation.observe(ep.robot(), ep.terrain(), ep.state(), &mut start);
                history.record(&start, omegas[*i]);
            }
            Ok(match ep.advance_cancellable(omegas[*i], cancelled) {
                Ok(Some(_)) => Some(Ok(cycle_out(ep, observation, history))),
                Ok(None) => None,
                Err(e) => Some(Err((*i, e))),
            })
        })?;
        let outs: Vec<CycleOut> = results
            .into_iter()
            .collect::<Result<_, _>>()
            .map_err(|(i, e)| Error::from(e).within(format_args!("env {i}")))?;
        let d = PyDict::new(py);
        let rows = outs.len();
        let cols = self.observation.len() + self.histories[0].len();
        let flat: Vec<f64> = outs.iter().flat_map(|o| o.obs.iter().copied()).collect();
        let arr = flat.into_pyarray(py).reshape([rows, cols])?;
        d.set_item("obs", arr)?;
        let f = |g: fn(&CycleOut) -> f64| outs.iter().map(g).collect::<Vec<_>>().into_pyarray(py);
        let i = |g: fn(&CycleOut) -> i64| outs.iter().map(g).collect::<Vec<_>>().into_pyarray(py);
        d.set_item("delta_x", f(|o| o.delta_x))?;
        d.set_item("failed", outs.iter().map(|o| o.failed).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("cycle", i(|o| o.index))?;
        d.set_item("t_start", f(|o| o.t_start))?;
        d.set_item("t_end", f(|o| o.t_end))?;
        d.set_item("touchdown_s", f(|o| o.touchdown))?;
        d.set_item("liftoff_s", f(|o| o.liftoff))?;
        d.set_item("apex_height_m", f(|o| o.apex))?;
        d.set_item("gait", i(|o| o.gait))?;
        d.set_item("failure", outs.iter().map(|o| o.failure).collect::<Vec<_>>())?;
        d.set_item("distance", f(|o| o.distance))?;
        for (k, name) in ["rhs_evals", "accepted", "rejected", "segments"].iter().enumerate() {
            d.set_item(*name, outs.iter().map(|o| o.counters[k]).collect::<Vec<_>>().into_pyarray(py))?;
        }
        Ok(d)
    }
}

/// Registers the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Episodes>()
}
