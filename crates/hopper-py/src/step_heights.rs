//! The step-heights study (the paper's Fig. 7/8) from Python: the same plan, learning runs and
//! document as `hopper study step-heights`, the runs in parallel with the GIL released.

use pyo3::prelude::*;

use hopper_core::step_heights::Plan;

use crate::campaign::Config;
use crate::convert::jobs as jobs_arg;
use crate::error::{guarded, Result};
use crate::parallel::par_map;

/// The `hopper.study/4` document, as JSON (the bytes of the CLI's `--out` file), of the
/// campaign `config` (an open-loop `CampaignConfig`: robot, learner, runs, episodes, seed,
/// start) on the three-step course of each of `heights` (m, negative: down-steps), its runs on
/// `jobs` threads (None: one per core).
#[pyfunction]
#[pyo3(signature = (heights, config, jobs = None))]
pub fn study_step_heights(py: Python<'_>, heights: Vec<f64>, config: &Config, jobs: Option<i64>) -> Result<String> {
    let jobs = jobs_arg(jobs)?;
    // Checking runs one short simulation per course: release the GIL for it.
    let plan = py.detach(|| guarded(|| Plan::new(&heights, config.get())))?;
    let runner = plan.runner()?;
    let runs = par_map(py, jobs, plan.tasks(), |task, cancelled| runner.run_task(task, &|| {}, cancelled))?;
    py.detach(|| guarded(|| plan.assemble(runs).map(|doc| doc.to_json())))
}

/// Adds the study to the module.
pub fn register(m: &Bound<'_, PyModule>) -> Result<()> {
    m.add_function(wrap_pyfunction!(study_step_heights, m)?)?;
    Ok(())
}
