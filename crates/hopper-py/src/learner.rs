//! The §IV.A learner in pieces (`Learner`, `Rng`, `run_episode`), for a learning loop written in
//! Python; and the conversion of a learner configuration given from Python.

use std::path::PathBuf;

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyMapping};
use rand_chacha::ChaCha8Rng;

use hopper_core::campaign::run_rng;
use hopper_core::learn::{self, EpisodeResult, LearnerConfig};
use hopper_core::{report, Start};

use crate::convert::{count, json_loads, read_text, seed_value};
use crate::error::{guarded, Error, Result};
use crate::robot::{robot_params, Robot, Terrain};

/// Names the value at `path` in an error: `config["bins"][0].edges` or `bins[0].edges`.
fn label(prefix: &str, path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = prefix.to_string();
    for (i, segment) in path.iter().enumerate() {
        match segment {
            Segment::Map { key } if i == 0 && !prefix.is_empty() => out.push_str(&format!("[{key:?}]")),
            Segment::Map { key } if out.is_empty() => out.push_str(key),
            Segment::Map { key } => out.push_str(&format!(".{key}")),
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    out
}

/// The `repr` of the value at `path` in `fields`, or `?` if it is not there (a missing field).
fn repr_at(fields: &Bound<'_, PyAny>, path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut v = fields.clone();
    for segment in path.iter() {
        let next = match segment {
            Segment::Map { key } => v.get_item(key),
            Segment::Seq { index } => v.get_item(index),
            Segment::Enum { .. } | Segment::Unknown => continue,
        };
        match next {
            Ok(n) => v = n,
            Err(_) => return "?".into(),
        }
    }
    v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
}

/// A validated learner configuration from `(field, value)` pairs over the defaults; a value of
/// None keeps the default. serde reads the fields into the core's `LearnerConfig` (pythonize),
/// so a value of the wrong kind is a `TypeError` and one out of range a `ValueError`, each
/// naming the field; an unknown name is a `ValueError` naming every unknown one and listing the
/// known ones. `max_steps`, the old name of `max_cycles`, is read as it (a `TypeError` where
/// both are given).
pub fn config_from_pairs(prefix: &str, pairs: &[(String, Bound<'_, PyAny>)]) -> Result<LearnerConfig> {
    let pairs: Vec<(String, Bound<'_, PyAny>)> = pairs
        .iter()
        .map(|(k, v)| (if k == "max_steps" { "max_cycles".to_string() } else { k.clone() }, v.clone()))
        .collect();
    if pairs.iter().filter(|(k, _)| k == "max_cycles").count() > 1 {
        return Err(Error::type_error("max_steps is the old name of max_cycles: give one of them"));
    }
    let known = match serde_json::to_value(LearnerConfig::default()) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect::<Vec<_>>(),
        _ => unreachable!("LearnerConfig serialises to an object"),
    };
    let what = if prefix.is_empty() { "learner" } else { prefix };
    // The feedback bins are not written while empty, so they are not among the defaults' keys.
    let unknown: Vec<String> =
        pairs.iter().filter(|(k, _)| k != "bins" && !known.contains(k)).map(|(k, _)| format!("{k:?}")).collect();
    if !unknown.is_empty() {
        return Err(Error::value(format!(
            "{what}: unknown field{} {}; the fields are {}",
            if unknown.len() > 1 { "s" } else { "" },
            unknown.join(", "),
            known.join(", ")
        )));
    }
    let Some(py) = pairs.first().map(|(_, v)| v.py()) else {
        return Ok(LearnerConfig::default());
    };
    let fields = PyDict::new(py);
    for (key, v) in pairs.iter().filter(|(_, v)| !v.is_none()) {
        // No field is a bool, and Python would take True for 1; numpy values become Python ones.
        if v.is_instance_of::<PyBool>() {
            let what = if prefix.is_empty() { key.clone() } else { format!("{prefix}[{key:?}]") };
            return Err(Error::type_error(format!("{what} = {v}: expected a number, str or list, not bool")));
        }
        let plain = if v.hasattr("tolist")? { v.call_method0("tolist")? } else { v.clone() };
        fields.set_item(key, plain)?;
    }
    let config: LearnerConfig =
        serde_path_to_error::deserialize(&mut pythonize::Depythonizer::from_object(fields.as_any())).map_err(|e| {
            let (what, value) = (label(prefix, e.path()), repr_at(fields.as_any(), e.path()));
            let err = PyErr::from(e.into_inner());
            let msg = format!("{what} = {value}: {}", err.value(py));
            if err.is_instance_of::<PyTypeError>(py) {
                Error::type_error(msg)
            } else {
                Error::value(msg)
            }
        })?;
    config.validate()?;
    Ok(config)
}

/// A learner `config` argument: a mapping of `LearnerConfig` fields, or the path (str or
/// os.PathLike) of a `learn.toml` file as `hopper optimize --config` reads it.
#[derive(FromPyObject)]
pub enum LearnerArg<'py> {
    /// `{"max_cycles": 10, "alpha": 0.3}`: fields over the defaults (`max_steps`, the old
    /// name of `max_cycles`, still read).
    #[pyo3(annotation = "dict")]
    Fields(Bound<'py, PyMapping>),
    /// A `learn.toml` file.
    #[pyo3(annotation = "str | os.PathLike")]
    File(PathBuf),
}

/// The learner configuration `config` describes (None: the defaults).
pub fn learner_config(config: Option<LearnerArg<'_>>) -> Result<LearnerConfig> {
    let path = match config {
        None => return Ok(LearnerConfig::default()),
        Some(LearnerArg::File(path)) => path,
        Some(LearnerArg::Fields(mapping)) => {
            let mut pairs = vec![];
            for item in mapping.items()?.iter() {
                let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
                let key: String =
                    k.extract().map_err(|_| Error::type_error(format!("config: keys must be str, got {k:?}")))?;
                pairs.push((key, v));
            }
            return config_from_pairs("config", &pairs);
        }
    };
    let text = read_text(&path)?;
    let parsed: LearnerConfig =
        hopper_core::error::parse_toml("learner", &text).map_err(|e| Error::from(e).within(path.display()))?;
    parsed.validate().map_err(|e| Error::from(e).within(path.display()))?;
    Ok(parsed)
}

/// A learner configuration as a Python dict.
pub fn config_dict<'py>(py: Python<'py>, config: &LearnerConfig) -> Result<Bound<'py, PyAny>> {
    json_loads(py, &report::to_json(config))
}

/// The random stream of run `run` of a campaign seeded `seed`: ChaCha8 seeded with `seed`, on
/// stream `run`. `Rng(seed, run)` given to `Learner.propose` episode after episode draws
/// exactly what run `run` of `hopper.optimize(seed=seed)` draws.
#[pyclass(module = "hopper._hopper")]
pub struct Rng {
    rng: ChaCha8Rng,
    seed: u64,
    run: usize,
}

#[pymethods]
impl Rng {
    #[new]
    #[pyo3(signature = (seed, run = 0))]
    fn new(seed: &Bound<'_, PyAny>, run: i64) -> Result<Self> {
        let s = seed_value(seed)?;
        let run = count("run", run)?;
        Ok(Rng { rng: run_rng(s, run), seed: s, run })
    }

    /// The campaign seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The run index: the stream of the seed.
    #[getter]
    fn run(&self) -> usize {
        self.run
    }

    /// How many 32-bit words of the stream have been used: with `seed` and `run` the whole
    /// state. `Rng.at(seed, run, word_pos)` continues exactly where this one is.
    #[getter]
    fn word_pos(&self) -> u128 {
        self.rng.get_word_pos()
    }

    /// The stream of run `run` of campaign seed `seed`, `word_pos` words in (see `word_pos`):
    /// a journal's saved state, restored.
    #[staticmethod]
    fn at(seed: &Bound<'_, PyAny>, run: i64, word_pos: u128) -> Result<Self> {
        let mut rng = Rng::new(seed, run)?;
        rng.rng.set_word_pos(word_pos);
        Ok(rng)
    }

    /// An independent copy in the same state: it draws what this one would draw next.
    fn copy(&self) -> Self {
        Rng { rng: self.rng.clone(), seed: self.seed, run: self.run }
    }

    fn __repr__(&self) -> String {
        format!("Rng(seed={}, run={})", self.seed, self.run)
    }
}

/// What `Learner.propose` draws from: a stream it advances, or the start of one.
#[derive(FromPyObject)]
pub enum RngArg<'py> {
    /// A `hopper.Rng`, advanced by the draw.
    #[pyo3(annotation = "hopper.Rng")]
    Stream(Bound<'py, Rng>),
    /// A campaign seed: the draw starts its stream `run`.
    #[pyo3(annotation = "int")]
    Seed(Bound<'py, PyInt>),
}

/// The Q-matrix learner of §IV.A: Q has one row per leg step and one column per action.
#[pyclass(module = "hopper._hopper")]
pub struct Learner {
    inner: learn::Learner,
}

impl Learner {
    fn columns(&self) -> usize {
        self.inner.config().actions_hz.len()
    }

    /// Action indices from Python ints, each a column of Q.
    fn indices(&self, actions: &[i64]) -> Result<Vec<usize>> {
        let n = self.columns();
        actions
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                usize::try_from(a).ok().filter(|&a| a < n).ok_or_else(|| {
                    Error::from(PyIndexError::new_err(format!("actions[{i}] = {a}: not an action index (0..{n})")))
                })
            })
            .collect()
    }
}

#[pymethods]
impl Learner {
    /// A learner with every Q entry `q_init`, or resuming from `q` (max_cycles × n_actions).
    /// None keeps a field's default (see `LearnerConfig` in the core); `max_steps` is the old
    /// name of `max_cycles`.
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (actions_hz = None, max_cycles = None, alpha = None, gamma = None, epsilon = None, q_init = None, fail_reward = None, rule = None, q = None, max_steps = None))]
    fn new(
        actions_hz: Option<Bound<'_, PyAny>>,
        max_cycles: Option<Bound<'_, PyAny>>,
        alpha: Option<Bound<'_, PyAny>>,
        gamma: Option<Bound<'_, PyAny>>,
        epsilon: Option<Bound<'_, PyAny>>,
        q_init: Option<Bound<'_, PyAny>>,
        fail_reward: Option<Bound<'_, PyAny>>,
        rule: Option<Bound<'_, PyAny>>,
        q: Option<Vec<Vec<f64>>>,
        max_steps: Option<Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let named = [
            ("actions_hz", actions_hz),
            ("max_cycles", max_cycles),
            ("max_steps", max_steps),
            ("alpha", alpha),
            ("gamma", gamma),
            ("epsilon", epsilon),
            ("q_init", q_init),
            ("fail_reward", fail_reward),
            ("rule", rule),
        ];
        let pairs: Vec<(String, Bound<'_, PyAny>)> =
            named.into_iter().filter_map(|(k, v)| v.map(|v| (k.to_string(), v))).collect();
        let config = config_from_pairs("", &pairs)?;
        let inner = match q {
            None => learn::Learner::new(config),
            Some(rows) => {
                let n = config.actions_hz.len();
                if let Some(i) = rows.iter().position(|r| r.len() != n) {
                    return Err(Error::value(format!(
                        "q: row {i} has {} entries, expected n_actions = {n}",
                        rows[i].len()
                    )));
                }
                learn::Learner::from_q(config, rows.concat())
            }
        };
        Ok(Learner { inner: inner? })
    }

    /// The configuration: a dict of `actions_hz` (Hz), `max_cycles`, `q_init`, `alpha`, `gamma`,
    /// `epsilon`, `fail_reward` (m) and `rule`. `Learner(**learner.config)` makes a fresh one.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        config_dict(py, self.inner.config())
    }

    /// The actions' frequencies, Hz: column `a` of Q commands `actions_hz[a]`.
    #[getter]
    fn actions_hz(&self) -> Vec<f64> {
        self.inner.config().actions_hz.clone()
    }

    /// Rows of Q: the longest policy, in leg cycles.
    #[getter]
    fn max_cycles(&self) -> usize {
        self.inner.config().max_cycles
    }

    /// `max_cycles` by its old name.
    #[getter]
    fn max_steps(&self) -> usize {
        self.inner.config().max_cycles
    }

    /// Columns of Q: the number of actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.columns()
    }

    /// A copy of Q (max_cycles × n_actions, read-only numpy array).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyArray2<f64>>> {
        let a = self.inner.q().to_vec().into_pyarray(py).reshape([self.inner.config().max_cycles, self.columns()])?;
        a.getattr("flags")?.setattr("writeable", false)?;
        Ok(a)
    }

    /// Draws a policy (eq. 6): one action index per leg step, max_cycles long. `rng` is an
    /// `Rng`, advanced by the draw; or an int campaign seed, with `run` the run index, for a
    /// one-off draw from the start of that stream.
    #[pyo3(signature = (rng, run = None))]
    fn propose<'py>(&self, py: Python<'py>, rng: RngArg<'py>, run: Option<i64>) -> Result<Bound<'py, PyArray1<i64>>> {
        let policy = match rng {
            RngArg::Stream(_) if run.is_some() => {
                return Err(Error::type_error("run: give it with an int seed, not with an Rng (it has its run)"));
            }
            RngArg::Stream(r) => self.inner.propose(&mut r.try_borrow_mut().map_err(PyErr::from)?.rng),
            RngArg::Seed(seed) => self.inner.propose(&mut run_rng(seed_value(&seed)?, count("run", run.unwrap_or(0))?)),
        };
        Ok(policy.into_iter().map(|a| a as i64).collect::<Vec<_>>().into_pyarray(py))
    }

    /// The frequencies (Hz) of action indices: `actions_hz[a]` for each.
    fn omegas<'py>(&self, py: Python<'py>, actions: Vec<i64>) -> Result<Bound<'py, PyArray1<f64>>> {
        let hz = &self.inner.config().actions_hz;
        let idx = self.indices(&actions)?;
        Ok(idx.into_iter().map(|a| hz[a]).collect::<Vec<_>>().into_pyarray(py))
    }

    /// Learns from one episode (eq. 7–8): the executed `actions`, the leg steps completed, whether
    /// it failed at step `steps_completed`, and the distance travelled, m. On error Q is unchanged.
    fn update(&mut self, actions: Vec<i64>, steps_completed: i64, failed: bool, distance: f64) -> Result<()> {
        let steps_completed = count("steps_completed", steps_completed)?;
        let executed = (steps_completed + usize::from(failed)).min(actions.len());
        // Indices past the executed steps were never run; the core ignores them.
        let mut idx = self.indices(&actions[..executed])?;
        idx.extend(actions[executed..].iter().map(|&a| a.max(0) as usize));
        let episode = EpisodeResult { actions: idx, steps_completed, failed, distance_m: distance };
        Ok(self.inner.update(&episode)?)
    }

    /// The roulette wheel of eq. 6 for leg step `step` (0-based row of Q): the probability of
    /// each action. IndexError unless `0 <= step < max_cycles`.
    fn probabilities<'py>(&self, py: Python<'py>, step: i64) -> Result<Bound<'py, PyArray1<f64>>> {
        let rows = self.inner.config().max_cycles;
        let step = usize::try_from(step)
            .ok()
            .filter(|&s| s < rows)
            .ok_or_else(|| PyIndexError::new_err(format!("step = {step}: Q has rows 0..{rows}")))?;
        Ok(self.inner.probabilities(step).into_pyarray(py))
    }

    /// An independent copy (same configuration and Q).
    fn copy(&self) -> Self {
        Learner { inner: self.inner.clone() }
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Learner(max_cycles={}, n_actions={}, rule={:?})",
            c.max_cycles,
            c.actions_hz.len(),
            serde_json::to_value(c.rule).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
        )
    }
}

/// Runs one episode of a policy, as a campaign does: the frequencies `omegas` (Hz, one per leg
/// step) from an apex `y0` m above the ground moving at `xdot0` m/s. Returns
/// `(steps_completed, failed, distance_m)` for `Learner.update`. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (omegas, robot = None, terrain = None, y0 = 0.03, xdot0 = 0.0))]
pub fn run_episode(
    py: Python<'_>,
    omegas: Vec<f64>,
    robot: Option<&Robot>,
    terrain: Option<&Terrain>,
    y0: f64,
    xdot0: f64,
) -> Result<(usize, bool, f64)> {
    let params = robot_params(robot)?;
    let terrain = terrain.map(|t| t.terrain.clone()).unwrap_or_default();
    let start = Start { y0, xdot0 };
    let actions: Vec<usize> = (0..omegas.len()).collect();
    let (episode, _, _) = py.detach(|| {
        guarded(|| {
            let robot = hopper_core::Robot::new(params)?;
            hopper_core::campaign::run_episode(&robot, &terrain, &start, &omegas, &actions)
        })
    })?;
    Ok((episode.steps_completed, episode.failed, episode.distance_m))
}

/// Registers the learner's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Learner>()?;
    m.add_class::<Rng>()?;
    m.add_function(wrap_pyfunction!(run_episode, m)?)?;
    Ok(())
}
