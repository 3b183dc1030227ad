//! The `hopper` command line inside the extension, for the wheel's `hopper` console script
//! (`hopper._cli:main`): the same `hopper_cli::run_from` as the cargo-built binary.

use pyo3::prelude::*;

/// Runs the `hopper` command line on `argv` (argv[0] is the program name) with the GIL
/// released and returns its exit status. Campaigns install their own SIGINT handler, which
/// replaces Python's KeyboardInterrupt for the rest of the process: this is for the console
/// script, not for use inside a Python session. A panic (a bug) has printed its message and
/// exits 101, as the binary's does, rather than becoming a Python traceback.
#[pyfunction]
fn _cli_main(py: Python<'_>, argv: Vec<String>) -> i32 {
    py.detach(|| std::panic::catch_unwind(|| hopper_cli::run_from(argv)).unwrap_or(101))
}

/// Registers `_cli_main`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_cli_main, m)?)?;
    Ok(())
}
