//! `hopper._hopper`: the compiled half of the Python module. It converts arguments, calls
//! `hopper-core` with the GIL released, and maps errors; the Python package around it
//! (`python/hopper/`) gives the friendly API.

mod analysis;
mod benchmark;
mod campaign;
mod cli;
mod convert;
mod dagger;
mod error;
mod expert;
mod files;
mod generalization;
mod gym;
mod learner;
mod parallel;
mod policy;
mod robot;
mod robustness;
mod scorecard;
mod servo;
mod simulate;
mod step_heights;
mod swing;

use pyo3::prelude::*;

#[pymodule]
fn _hopper(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SimulationError", m.py().get_type::<error::SimulationError>())?;
    // The schema tags of the documents hopper writes, for readers to compare against.
    for (name, tag) in hopper_core::report::SCHEMAS {
        m.add(name, tag)?;
    }
    // The older tags still read, each with the current tag of its kind: {old: current}.
    let older = pyo3::types::PyDict::new(m.py());
    for (old, current) in hopper_core::report::OLDER_SCHEMAS {
        older.set_item(old, current)?;
    }
    m.add("OLDER_SCHEMAS", older)?;
    // Every campaign tag read back (the newest first): older files are still replayed.
    m.add("CAMPAIGN_SCHEMAS", hopper_core::campaign::CAMPAIGN_SCHEMAS.to_vec())?;
    // The paper's ten hip frequencies (Hz), one list for the learner, the scorecard and the gym.
    m.add("PAPER_ACTIONS_HZ", hopper_core::learn::PAPER_ACTIONS_HZ.to_vec())?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<robot::Terrain>()?;
    m.add_class::<robot::RobotDistribution>()?;
    m.add_class::<simulate::SimResult>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    campaign::register(m)?;
    learner::register(m)?;
    analysis::register(m)?;
    scorecard::register(m)?;
    robustness::register(m)?;
    generalization::register(m)?;
    step_heights::register(m)?;
    servo::register(m)?;
    gym::register(m)?;
    policy::register(m)?;
    expert::register(m)?;
    benchmark::register(m)?;
    dagger::register(m)?;
    files::register(m)?;
    swing::register(m)?;
    cli::register(m)?;
    Ok(())
}
