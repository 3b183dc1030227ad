//! The robustness study (docs/robustness.md) from Python: the same plan, episodes and document
//! as `hopper study robustness`, its episodes in parallel with the GIL released.

use pyo3::prelude::*;

use hopper_core::generalization::Protocol;
use hopper_core::policy::{AdaptSettings, MpcSettings};
use hopper_core::robustness::{Contender, Plan, Study, Variants, FLOOR_HZ};

use crate::convert::jobs as jobs_arg;
use crate::error::{guarded, Error, Result};
use crate::parallel::par_map;
use crate::robot::{robot_params, Robot};

/// The `hopper.robustness/2` document, as JSON, of the policy files `policies` (label, text),
/// those of `shielded` under the controller's shield and those of `adapt_shielded` under the
/// adapting controller's (its settings `adapt_toml`), the fixed 2.7 Hz floor and, with `mpc`, the model-predictive controller of settings
/// `mpc_toml` (TOML; `None`: the defaults) and, with `adapt`, the adapting controller of those
/// settings and adaptation settings `adapt_toml` (TOML; `None`: the defaults), as
/// `--adapt [adapt.toml]`, on every variant of `variants_toml` (TOML; `None`: the default set)
/// over `robot` (default: the default preset), on test terrains `test_seeds` and the
/// benchmark's perturbed starts, `max_cycles` cycles each.
#[pyfunction]
#[pyo3(signature = (robot = None, variants_toml = None, policies = vec![], mpc = true, mpc_toml = None, adapt = false, adapt_toml = None, test_seeds = (1000, 1099), max_height = 0.05, max_cycles = 50, jobs = None, shielded = vec![], adapt_shielded = vec![]))]
#[allow(clippy::too_many_arguments)]
pub fn study_robustness(
    py: Python<'_>,
    robot: Option<&Robot>,
    variants_toml: Option<String>,
    policies: Vec<(String, String)>,
    mpc: bool,
    mpc_toml: Option<String>,
    adapt: bool,
    adapt_toml: Option<String>,
    test_seeds: (u64, u64),
    max_height: f64,
    max_cycles: usize,
    jobs: Option<i64>,
    shielded: Vec<(String, String)>,
    adapt_shielded: Vec<(String, String)>,
) -> Result<String> {
    let jobs = jobs_arg(jobs)?;
    let nominal = robot_params(robot)?;
    let variants = match &variants_toml {
        Some(text) => Variants::from_toml_str(text)?,
        None => Variants::default_set(),
    };
    let mut contenders: Vec<Contender> =
        policies.into_iter().map(|(name, text)| Contender::File { name, text }).collect();
    let settings: MpcSettings = match &mpc_toml {
        Some(text) => hopper_core::error::parse_toml("mpc", text)?,
        None => MpcSettings::default(),
    };
    let adaptation: AdaptSettings = match &adapt_toml {
        Some(text) => hopper_core::error::parse_toml("adapt", text)?,
        None => AdaptSettings::default(),
    };
    let adapting = adapt_shielded.into_iter().map(|f| (f, Some(adaptation.clone())));
    for ((name, text), adapt) in shielded.into_iter().map(|f| (f, None)).chain(adapting) {
        contenders.push(Contender::Shielded { name, text, settings: settings.clone(), adapt });
    }
    contenders.push(Contender::Fixed(FLOOR_HZ));
    if mpc {
        contenders.push(Contender::ModelPredictive(settings.clone()));
    }
    if adapt {
        contenders.push(Contender::Adaptive(settings, adaptation));
    }
    let protocol = Protocol { test_seeds: [test_seeds.0, test_seeds.1], max_height, max_cycles, ..Protocol::default() };
    let plan = guarded(|| Plan::new(Study { nominal, variants, contenders, protocol }))?;
    if plan.tasks().is_empty() {
        return Err(Error::value("the study has no episodes"));
    }
    let results = par_map(py, jobs, plan.tasks(), |t, _| plan.run_task(t).map(Some))?;
    Ok(py.detach(|| plan.assemble(&results).to_json()))
}

/// Adds the study to the module.
pub fn register(m: &Bound<'_, PyModule>) -> Result<()> {
    m.add_function(wrap_pyfunction!(study_robustness, m)?)?;
    Ok(())
}
