//! Campaigns (§IV): the configuration, its runs on a rayon pool or one at a time (for an outside
//! executor), and the `hopper.campaign/5` document, the same bytes `hopper optimize` writes.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyType;

use hopper_core::campaign::{
    run_one, CampaignConfig, CampaignDoc, CampaignUse, PolicyKind, RunResult, SharedPrefixes, CAMPAIGN_SCHEMAS,
};
use hopper_core::{report, Start};
use hopper_host::FileKind;

use crate::convert::{count, jobs as jobs_arg, lock_for_writing, read_text, refused, seed_value, write_atomic};
use crate::error::{guarded, Error, Result};
use crate::learner::{learner_config, LearnerArg};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot, Terrain};

/// A campaign's configuration, checked once when made (by `campaign_config`, or from its JSON):
/// what `run_campaign`, `run_one` and `Campaign.from_runs` take. It pickles as its JSON, checked
/// again when unpickled, so that an outside executor can send it to its workers.
#[pyclass(module = "hopper._hopper", name = "CampaignConfig", frozen, eq)]
#[derive(PartialEq)]
pub struct Config {
    config: CampaignConfig,
}

#[pymethods]
impl Config {
    /// Parses and checks a configuration's JSON, as [`Config::to_json`] writes it. Checking
    /// runs one short simulation of the start, with the GIL released.
    #[new]
    fn new(py: Python<'_>, json: &str) -> Result<Self> {
        let config: CampaignConfig =
            serde_json::from_str(json).map_err(|e| Error::value(format!("CampaignConfig: {e}")))?;
        py.detach(|| guarded(|| config.validate()))?;
        Ok(Config { config })
    }

    /// The configuration as JSON: the `config` of the campaign document.
    fn to_json(&self) -> String {
        report::to_json(&self.config)
    }

    /// Learning runs in the campaign (`seeds` in its JSON).
    #[getter]
    fn runs(&self) -> usize {
        self.config.runs
    }

    /// Episodes in each learning run.
    #[getter]
    fn episodes(&self) -> usize {
        self.config.episodes
    }

    /// Pickles as `CampaignConfig(json)`.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> (Bound<'py, PyType>, (String,)) {
        (slf.get_type(), (slf.get().to_json(),))
    }

    fn __repr__(&self) -> String {
        format!(
            "CampaignConfig(runs={}, episodes={}, seed={})",
            self.config.runs, self.config.episodes, self.config.seed
        )
    }
}

impl Config {
    /// The checked configuration.
    pub(crate) fn get(&self) -> &CampaignConfig {
        &self.config
    }
}

/// A `hopper.campaign/5` document (or an older `/4`, `/3`, `/2` or `/1` one): configuration, finished runs and their summary.
#[pyclass(module = "hopper._hopper", frozen)]
pub struct Campaign {
    doc: CampaignDoc,
}

#[pymethods]
impl Campaign {
    /// Parses a campaign document and checks it as every reader does ([`CampaignDoc::read`]:
    /// the config's digest, each run's, no run twice, the summary). ValueError naming the field.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> Result<Self> {
        let doc = py.detach(|| guarded(|| CampaignDoc::read(text, CampaignUse::Replay)))?;
        Ok(Campaign { doc })
    }

    /// Reads a campaign file (`hopper optimize`'s `results.json`), checked as
    /// [`Campaign::from_json`] checks it. OSError if it cannot be read, ValueError naming the
    /// path if it is not a campaign or not as hopper wrote it.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> Result<Self> {
        let doc = py.detach(|| {
            let text = read_text(&path)?;
            CampaignDoc::read(&text, CampaignUse::Replay).map_err(|e| Error::from(e).within(path.display()))
        })?;
        Ok(Campaign { doc })
    }

    /// The campaign of `config` from runs made one at a time by `run_one`, in any
    /// order; missing runs make it partial. ValueError for a run that is not one of this
    /// campaign's (bad index, duplicate, wrong number of episodes) or not as `run_one` wrote
    /// it (its digest).
    #[staticmethod]
    fn from_runs(py: Python<'_>, config: &Config, runs: Vec<String>) -> Result<Self> {
        let config = config.config.clone();
        let parsed = runs
            .iter()
            .enumerate()
            .map(|(i, text)| serde_json::from_str(text).map_err(|e| Error::value(format!("runs[{i}]: {e}"))))
            .collect::<Result<Vec<RunResult>>>()?;
        let doc = py.detach(|| guarded(|| CampaignDoc::from_runs(config, parsed)))?;
        Ok(Campaign { doc })
    }

    /// The best policy of run `run` (None: the campaign's best run), by the rule of `hopper
    /// simulate --policy FILE#RUN`: (run index, frequencies Hz, distance m). ValueError if the
    /// campaign has no such run.
    #[pyo3(signature = (run = None))]
    fn best_policy(&self, run: Option<i64>) -> Result<(usize, Vec<f64>, f64)> {
        let run = run.map(|r| count("run", r)).transpose()?;
        let (index, best) = self.doc.best_policy(run)?;
        Ok((index, best.policy.clone(), best.distance))
    }

    /// What the runs learn: `"open_loop"` or `"feedback"`.
    #[getter]
    fn policy(&self) -> &'static str {
        match self.doc.config.policy {
            PolicyKind::OpenLoop => "open_loop",
            PolicyKind::Feedback => "feedback",
        }
    }

    /// The `hopper.campaign/5` document, byte-identical to `hopper optimize`'s file.
    fn to_json(&self, py: Python<'_>) -> String {
        py.detach(|| self.doc.to_json())
    }

    /// Writes the document to `path` atomically (a temporary file renamed over it), under the
    /// lock every hopper writer takes, as `hopper optimize --out` does: FileExistsError naming
    /// the path and what it holds when it holds a file of another kind or another campaign's
    /// results (a campaign of another configuration) unless `force`; OSError while another
    /// writer holds it.
    #[pyo3(signature = (path, force = false))]
    fn save(&self, py: Python<'_>, path: PathBuf, force: bool) -> Result<()> {
        let text = self.to_json(py);
        py.detach(|| {
            let kinds: Vec<FileKind> = CAMPAIGN_SCHEMAS.iter().map(|t| FileKind::document(t)).collect();
            let _lock = lock_for_writing(&path, &kinds, force)?;
            if !force {
                let held = std::fs::read_to_string(&path).ok().and_then(|t| CampaignDoc::from_json(&t).ok());
                if held.is_some_and(|d| d.config != self.doc.config) {
                    return Err(refused(&path, "holds another campaign's results: give another path, or force=True"));
                }
            }
            write_atomic(&path, text.as_bytes())
        })
    }

    /// The configuration (the input of `run_one` and `from_runs`).
    fn config(&self) -> Config {
        Config { config: self.doc.config.clone() }
    }

    /// Whether runs are missing (an interrupted campaign).
    #[getter]
    fn partial(&self) -> bool {
        self.doc.partial
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign(runs={}/{}, episodes={}{})",
            self.doc.runs.len(),
            self.doc.config.runs,
            self.doc.config.episodes,
            if self.doc.partial { ", partial" } else { "" }
        )
    }
}

/// A campaign's `terrain` argument: one terrain, or the training terrains (at least one; the
/// first is where a replay runs), as `hopper optimize --terrain A --terrain B` gives them.
#[derive(FromPyObject)]
pub enum TerrainsArg<'py> {
    /// One terrain.
    #[pyo3(annotation = "Terrain")]
    One(PyRef<'py, Terrain>),
    /// Several: each episode draws one, as the campaign's terrain stream says.
    #[pyo3(annotation = "Sequence[Terrain]")]
    Many(Vec<PyRef<'py, Terrain>>),
}

/// The checked configuration of a campaign: `runs` learning runs of `episodes` episodes each
/// on `robot` (default preset) and `terrain` (flat; a sequence of terrains trains over them all,
/// the first the replay terrain), learner `config` (None, a dict of learner
/// fields or a `learn.toml` path), campaign `seed`, every episode from an apex `y0` m above the
/// ground moving at `xdot0` m/s, learning `policy` (`"open-loop"` or `"feedback"`, whose bins
/// come from `config` or the defaults). Checks the start with one short simulation, as the CLI
/// does.
// Python keyword arguments, not a Rust API: the count is the user's interface.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (terrain = None, robot = None, runs = 100, episodes = 100, config = None, seed = None, y0 = 0.03, xdot0 = 0.0, policy = "open-loop"))]
pub fn campaign_config(
    py: Python<'_>,
    terrain: Option<TerrainsArg<'_>>,
    robot: Option<&Robot>,
    runs: i64,
    episodes: i64,
    config: Option<LearnerArg<'_>>,
    seed: Option<&Bound<'_, PyAny>>,
    y0: f64,
    xdot0: f64,
    policy: &str,
) -> Result<Config> {
    let learner = learner_config(config)?;
    let policy = PolicyKind::parse(policy)?;
    let mut terrains: Vec<hopper_core::Terrain> = match &terrain {
        None => vec![hopper_core::Terrain::default()],
        Some(TerrainsArg::One(t)) => vec![t.terrain.clone()],
        Some(TerrainsArg::Many(ts)) => ts.iter().map(|t| t.terrain.clone()).collect(),
    };
    if terrains.is_empty() {
        return Err(Error::value("terrain = []: give at least one terrain"));
    }
    let first = terrains.remove(0);
    let mut c =
        CampaignConfig::new(robot_params(robot)?, first, learner, count("runs", runs)?, count("episodes", episodes)?)
            .with_policy(policy);
    c.extra_terrains = terrains;
    c.seed = match seed {
        Some(s) if !s.is_none() => seed_value(s)?,
        _ => 0,
    };
    c.start = Start { y0, xdot0 };
    // Validation runs one cycle to check the start state: release the GIL for it.
    py.detach(|| guarded(|| c.validate()))?;
    Ok(Config { config: c })
}

/// Runs every seed of the campaign `config` on a rayon pool of `jobs` threads (None: one
/// per core) with the GIL released. The result does not depend on `jobs`. Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (config, jobs = None))]
pub fn run_campaign(py: Python<'_>, config: &Config, jobs: Option<i64>) -> Result<Campaign> {
    let config = config.config.clone();
    let jobs = jobs_arg(jobs)?;
    let indices: Vec<usize> = (0..config.runs).collect();
    // The runs share their cycle-boundary states: same results, less work.
    let shared = SharedPrefixes::new(&config)?;
    let runs = par_map(py, jobs, &indices, |&i, cancelled| shared.run_one(i, &|| {}, cancelled))?;
    drop(shared);
    let doc = py.detach(|| guarded(|| Ok::<_, Error>(CampaignDoc::new(config, runs))))?;
    Ok(Campaign { doc })
}

/// Runs learning run `index` of the campaign `config` on this thread with the GIL
/// released; returns the run as JSON for `Campaign.from_runs`. For outside executors.
#[pyfunction(name = "run_one")]
pub fn run_one_json(py: Python<'_>, config: &Config, index: i64) -> Result<String> {
    let config = &config.config;
    let index = count("index", index)?;
    if index >= config.runs {
        return Err(Error::value(format!("index = {index}: the campaign has runs 0..{}", config.runs)));
    }
    let run = py.detach(|| guarded(|| run_one(config, index, &|| {}, &|| false)))?;
    let run = run.ok_or_else(|| Error::internal("an uncancelled run stopped"))?;
    Ok(report::to_json(&run))
}

/// Splits a `FILE#RUN` selection into the file and the run index (None without `#RUN`), as
/// every reader of a campaign does. ValueError for a `#` not followed by a run index.
#[pyfunction]
pub fn split_run_spec(spec: &str) -> Result<(String, Option<usize>)> {
    let spec = hopper_core::campaign::PolicySpec::parse(spec)?;
    Ok((spec.file, spec.run))
}

/// The list position of run index `run` among `runs` (the run indices in a campaign file's
/// order), or of the campaign's best run `best_run` when `run` is None: the one selection rule
/// of `hopper simulate --policy FILE#RUN`, `hopper.servo` and `hopper.figures`.
#[pyfunction]
#[pyo3(signature = (runs, best_run, run = None))]
pub fn select_run(runs: Vec<usize>, best_run: Option<usize>, run: Option<i64>) -> Result<usize> {
    let run = run.map(|r| count("run", r)).transpose()?;
    Ok(hopper_core::campaign::select_run(&runs, best_run, run)?)
}

/// Registers the campaign class and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(split_run_spec, m)?)?;
    m.add_function(wrap_pyfunction!(select_run, m)?)?;
    m.add_class::<Campaign>()?;
    m.add_class::<Config>()?;
    m.add_function(wrap_pyfunction!(campaign_config, m)?)?;
    m.add_function(wrap_pyfunction!(run_campaign, m)?)?;
    m.add_function(wrap_pyfunction!(run_one_json, m)?)?;
    Ok(())
}
