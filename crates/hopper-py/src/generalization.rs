//! The generalisation benchmark (docs/generalization.md) from Python: the same plan, learning
//! runs, episodes and document as `hopper study generalization`, run in parallel with the GIL
//! released.

use pyo3::prelude::*;

use hopper_core::generalization::{GeneralizationDoc, Plan, PolicyFile, Protocol, Study};
use hopper_core::learn::LearnerConfig;
use hopper_core::policy::MpcSettings;
use hopper_core::Start;

use crate::convert::jobs as jobs_arg;
use crate::error::{guarded, Result};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot};

/// The `hopper.generalization/5` document, as JSON (the bytes of the CLI's `--out` file), of
/// the benchmark on `robot` (default: the default preset) with the protocol's fields as
/// arguments, the feedback learner of `learner_toml` (TOML; `None`: the defaults), the policy
/// files `policies` (row name, text), then `shielded` (the same, each played under the
/// controller's shield), the controller of `mpc_toml` (TOML; `None`: the
/// defaults) unless `mpc` is false, and the rows of the document `reuse` (JSON text) copied
/// where it claims the same study.
#[pyfunction]
#[pyo3(signature = (robot = None, train_seeds = (0, 99), test_seeds = (1000, 1099), max_height = 0.05, max_cycles = 50, runs = 10, episodes = 100, feedback_episodes = 2000, retrain_terrains = 100, seed = 0, learner_toml = None, policies = vec![], mpc = true, mpc_toml = None, reuse = None, jobs = None, shielded = vec![]))]
#[allow(clippy::too_many_arguments)]
pub fn study_generalization(
    py: Python<'_>,
    robot: Option<&Robot>,
    train_seeds: (u64, u64),
    test_seeds: (u64, u64),
    max_height: f64,
    max_cycles: usize,
    runs: usize,
    episodes: usize,
    feedback_episodes: usize,
    retrain_terrains: usize,
    seed: u64,
    learner_toml: Option<String>,
    policies: Vec<(String, String)>,
    mpc: bool,
    mpc_toml: Option<String>,
    reuse: Option<String>,
    jobs: Option<i64>,
    shielded: Vec<(String, String)>,
) -> Result<String> {
    let jobs = jobs_arg(jobs)?;
    let protocol = Protocol {
        train_seeds: [train_seeds.0, train_seeds.1],
        test_seeds: [test_seeds.0, test_seeds.1],
        max_height,
        max_cycles,
        start: Start::default(),
        runs,
        episodes,
        feedback_episodes,
        retrain_terrains,
        seed,
        ..Protocol::default()
    };
    let mut study = Study::new(protocol, robot_params(robot)?);
    if let Some(text) = &learner_toml {
        study.learner = hopper_core::error::parse_toml::<LearnerConfig>("learner", text)?;
    }
    study.controller = match (&mpc_toml, mpc) {
        (_, false) => None,
        (None, true) => Some(MpcSettings::default()),
        (Some(text), true) => Some(hopper_core::error::parse_toml("mpc", text)?),
    };
    study.policies = policies.into_iter().map(|(name, text)| PolicyFile::new(name, text)).collect();
    study
        .policies
        .extend(shielded.into_iter().map(|(name, text)| PolicyFile { shielded: true, ..PolicyFile::new(name, text) }));
    study.reuse = reuse.map(|text| GeneralizationDoc::read(&text)).transpose()?;
    let plan = guarded(|| Plan::new(study))?;
    let training = plan.training()?;
    let trained = par_map(py, jobs, plan.tasks(), |t, cancelled| training.run_task(t, &|| {}, cancelled))?;
    let evaluation = plan.evaluation(&trained)?;
    let played = par_map(py, jobs, evaluation.tasks(), |t, cancelled| evaluation.run_task(t, cancelled))?;
    Ok(py.detach(|| hopper_core::report::to_json(&evaluation.assemble(&played))))
}

/// Adds the study to the module.
pub fn register(m: &Bound<'_, PyModule>) -> Result<()> {
    m.add_function(wrap_pyfunction!(study_generalization, m)?)?;
    Ok(())
}
