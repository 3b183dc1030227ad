//! DAgger's rollouts from Python (`hopper.dagger`): many episodes of a student network mixed
//! with the model-predictive expert ([`hopper_core::policy::dagger`]), on the parallel map
//! with the GIL released, every visited cycle-start state returned with its label.

use std::path::PathBuf;

use hopper_host::FileKind;
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::dynamics::DIM;
use hopper_core::error::parse_toml;
use hopper_core::policy::dagger::{rollout, Rollout, RolloutSpec};
use hopper_core::policy::mlp::MlpPolicy;
use hopper_core::policy::MpcSettings;
use hopper_core::Start;

use crate::convert::jobs as jobs_arg;
use crate::error::{guarded, Error, Result};
use crate::parallel::par_map;
use crate::robot::{Robot, Terrain};

/// Plays `episodes`, each `(terrain_index, y0, xdot0, plant_index, expert_index)`: `robots[plant_index]`
/// over `terrains[terrain_index]` from an apex `y0` m high at `xdot0` m/s, for `max_cycles`
/// cycles at most. With `expert`, the controller of TOML `settings` (None: the defaults),
/// planning on `robots[expert_index]`, labels every cycle-start state; `student` (the JSON
/// text of a `hopper.mlp/3` file's `policy`, None: the expert plays) plays each cycle unless
/// the cycle's draw (stream = the episode's index of seed `seed`) is below `beta`. The
/// observations recorded read the ground `ahead_m` m ahead, then the last `history_cycles`
/// cycles' start states and frequencies played (0..=8). With `shield` (needs the expert and a
/// student) the expert plays its own action wherever the student's would not survive its whole
/// lookahead (`hopper_core::policy::dagger::RolloutSpec::shield`). Episodes run on `jobs` threads
/// (None: one per core); `progress` (a label) shows a bar on stderr. The result does not
/// depend on the thread count.
///
/// Returns a dict of per-cycle arrays, episodes in order: `episode`, `cycle` (int), `states`
/// (n × 8), `observations` (n × (7 + len(ahead_m) + 8 · history_cycles); for a student
/// with `history_cycles`, playing alone, its whole input), `labels` (int; empty without `expert`),
/// `played` (int); `score_cycles`, `score_next` (int) and `score_progress_m` (float, m), each
/// n_labels × actions: how the expert's search ranked every action at each labelled state (the
/// lookahead cycles its best branch survived, the actions surviving one more cycle after its
/// best scored branch, that branch's progress from the state, −inf where the first cycle
/// failed; `hopper_core::policy::model_predictive::ActionScore`, whose rule over them gives the
/// label); with `shield`, `shielded` (bool, per cycle: the expert overrode the student there); per-episode arrays `cycles` (leg cycles completed), `distance` (m) and the list `outcome` (`completed` or the failure); and `work`, a dict
/// of the expert's `decisions`, `cycles_simulated`, `rhs_evals`.
#[pyfunction]
#[pyo3(signature = (robots, terrains, episodes, student = None, beta = 1.0, expert = true, settings = None, seed = 0, max_cycles = 50, ahead_m = vec![], history_cycles = 0, shield = false, jobs = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn dagger_rollouts<'py>(
    py: Python<'py>,
    robots: Vec<Robot>,
    terrains: Vec<Terrain>,
    episodes: Vec<(usize, f64, f64, usize, usize)>,
    student: Option<&str>,
    beta: f64,
    expert: bool,
    settings: Option<&str>,
    seed: u64,
    max_cycles: usize,
    ahead_m: Vec<f64>,
    history_cycles: usize,
    shield: bool,
    jobs: Option<i64>,
    progress: Option<&str>,
) -> Result<Bound<'py, PyDict>> {
    let settings: MpcSettings = match settings {
        Some(text) => parse_toml("mpc settings", text)?,
        None => MpcSettings::default(),
    };
    settings.validate()?;
    let student: Option<MlpPolicy> = match student {
        Some(text) => {
            let p: MlpPolicy = serde_json::from_str(text).map_err(|e| Error::value(format!("student: {e}")))?;
            p.network().map_err(|e| Error::value(format!("student: {e}")))?;
            Some(p)
        }
        None => None,
    };
    if !expert && student.is_none() {
        return Err(Error::value("student = None: without the expert a rollout needs a student"));
    }
    if max_cycles == 0 || max_cycles > 100_000 {
        return Err(Error::value(format!("max_cycles = {max_cycles}: must be in 1..=100000")));
    }
    for (e, &(t, y0, xdot0, p, x)) in episodes.iter().enumerate() {
        if t >= terrains.len() {
            return Err(Error::value(format!("episodes[{e}]: terrain_index = {t}: only {} terrains", terrains.len())));
        }
        for (name, i) in [("plant_index", p), ("expert_index", x)] {
            if i >= robots.len() {
                return Err(Error::value(format!("episodes[{e}]: {name} = {i}: only {} robots", robots.len())));
            }
        }
        Start { y0, xdot0 }.validate().map_err(|err| Error::from(err).within(format_args!("episodes[{e}]")))?;
    }
    let plants: Vec<hopper_core::Robot> =
        guarded(|| robots.iter().map(|r| hopper_core::Robot::new(r.params.clone())).collect())?;
    let jobs = jobs_arg(jobs)?;
    let bar = progress.map(|label| hopper_host::Progress::with_unit(label, episodes.len() as u64, "episodes"));
    let indexed: Vec<_> = episodes.iter().enumerate().collect();
    let out = par_map(py, jobs, &indexed, |&(e, &(t, y0, xdot0, p, x)), _| {
        let spec = RolloutSpec {
            plant: &plants[p],
            terrain: &terrains[t].terrain,
            start: Start { y0, xdot0 },
            max_cycles,
            expert: expert.then(|| (robots[x].params.clone(), settings.clone())),
            student: student.as_ref(),
            beta,
            seed,
            stream: e as u64,
            ahead_m: ahead_m.clone(),
            history_cycles,
            shield,
        };
        let r = rollout(&spec)?;
        if let Some(b) = &bar {
            b.tick();
        }
        Ok(Some(r))
    });
    if let Some(b) = &bar {
        b.finish();
    }
    let out = out?;
    // A student that reads its past records its whole input, the others the present observation.
    let width =
        out.iter().find_map(|r| r.observations.first()).map_or(7 + ahead_m.len() + 8 * history_cycles, Vec::len);
    let actions = student.as_ref().map_or(settings.actions_hz.len(), |s| s.actions_hz.len());
    let (mut score_cycles, mut score_next, mut score_progress) = (vec![], vec![], vec![]);
    let (mut episode, mut cycle, mut states, mut obs, mut labels, mut played) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut shielded: Vec<bool> = vec![];
    let (mut decisions, mut cycles_simulated, mut rhs_evals) = (0u64, 0u64, 0u64);
    for (e, r) in out.iter().enumerate() {
        for k in 0..r.states.len() {
            episode.push(e as i64);
            cycle.push(k as i64);
            states.extend_from_slice(&r.states[k]);
            obs.extend_from_slice(&r.observations[k]);
        }
        labels.extend(r.labels.iter().map(|&a| a as i64));
        for s in r.scores.iter().flatten() {
            score_cycles.push(s.cycles as i64);
            score_next.push(s.next_survivors as i64);
            score_progress.push(s.progress_m);
        }
        played.extend(r.played.iter().map(|&a| a as i64));
        shielded.extend_from_slice(&r.shielded);
        decisions += r.labels.len() as u64;
        cycles_simulated += r.work.cycles_simulated;
        rhs_evals += r.work.rhs_evals;
    }
    let n = episode.len();
    let labelled = labels.len();
    let d = PyDict::new(py);
    d.set_item("episode", episode.into_pyarray(py))?;
    d.set_item("cycle", cycle.into_pyarray(py))?;
    d.set_item("states", states.into_pyarray(py).reshape([n, DIM])?)?;
    d.set_item("observations", obs.into_pyarray(py).reshape([n, width])?)?;
    d.set_item("labels", labels.into_pyarray(py))?;
    d.set_item("played", played.into_pyarray(py))?;
    if shield {
        d.set_item("shielded", shielded.into_pyarray(py))?;
    }
    d.set_item("score_cycles", score_cycles.into_pyarray(py).reshape([labelled, actions])?)?;
    d.set_item("score_next", score_next.into_pyarray(py).reshape([labelled, actions])?)?;
    d.set_item("score_progress_m", score_progress.into_pyarray(py).reshape([labelled, actions])?)?;
    d.set_item("cycles", out.iter().map(|r| r.score.cycles as i64).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("distance", out.iter().map(|r| r.score.distance).collect::<Vec<_>>().into_pyarray(py))?;
    let outcome = |r: &Rollout| r.score.outcome.map_or("", |s| s.name());
    d.set_item("outcome", out.iter().map(outcome).collect::<Vec<_>>())?;
    let work = PyDict::new(py);
    work.set_item("decisions", decisions)?;
    work.set_item("cycles_simulated", cycles_simulated)?;
    work.set_item("rhs_evals", rhs_evals)?;
    d.set_item("work", work)?;
    Ok(d)
}

/// Writes `contents` to `path` as every hopper output is written: holding `.NAME.lock` beside
/// it, refusing a file that is not a document of one of the schema tags `schemas` unless
/// `force` (no tags: no check), then atomically. OSError naming the path.
#[pyfunction]
#[pyo3(signature = (path, contents, schemas = vec![], force = false))]
pub fn write_output(py: Python<'_>, path: PathBuf, contents: &[u8], schemas: Vec<String>, force: bool) -> Result<()> {
    py.detach(|| {
        let _lock = hopper_host::lock_output(&path).map_err(|e| match e {
            hopper_host::LockError::Io(lock, e) => Error::io(&lock, &e),
            held => Error::io(&path, &std::io::Error::other(held.to_string())),
        })?;
        if !schemas.is_empty() {
            let kinds: Vec<FileKind> = schemas.iter().map(|t| FileKind::document(t)).collect();
            hopper_host::check_replace(&path, &kinds, force)
                .map_err(|why| Error::io(&path, &std::io::Error::new(std::io::ErrorKind::AlreadyExists, why)))?;
        }
        crate::convert::write_atomic(&path, contents)
    })
}

/// Registers `dagger_rollouts` and `write_output`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(dagger_rollouts, m)?)?;
    m.add_function(wrap_pyfunction!(write_output, m)?)
}
