//! Parallel maps with the GIL released, on the map both shells share
//! ([`hopper_host::par_map`]): Ctrl-C stops them, panics and core errors come back as Python
//! exceptions, results keep the input order.

use std::sync::atomic::AtomicBool;

use hopper_core::CoreError;
use hopper_host::HostError;
use pyo3::prelude::*;

use crate::error::{Error, Result};

impl From<HostError> for Error {
    /// Core errors as every core error is raised; a panic, or a pool that would not start, as
    /// `RuntimeError`.
    fn from(e: HostError) -> Self {
        match e {
            HostError::Core(e) => e.into(),
            HostError::Panicked(m) => Error::internal(&m),
            HostError::Threads(m) => {
                Error::Python(pyo3::exceptions::PyRuntimeError::new_err(format!("starting threads: {m}")))
            }
            HostError::Cancelled => Error::internal("items were cancelled without a cause"),
        }
    }
}

/// A pool of `threads` threads (`None`: one per core), the count checked; `name` is the
/// argument that gave it.
pub fn thread_pool(name: &str, threads: Option<usize>) -> Result<rayon::ThreadPool> {
    Ok(hopper_host::thread_pool(name, threads)?)
}

/// `f` over every item on a pool of `jobs` threads, one item per task, with the GIL released.
///
/// `f` gets the item and a `cancelled` check for long items to poll; it returns `Ok(None)` when
/// it stopped because of it. The first failure in item order is raised (after the other items
/// stop); KeyboardInterrupt (looked for every 50 ms while waiting, on the calling thread, where
/// Python runs its signal handlers) stops every item and is re-raised.
pub fn par_map<T, R, F>(py: Python<'_>, jobs: Option<usize>, items: &[T], f: F) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
    F: Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, CoreError> + Sync,
{
    par_map_on(py, &thread_pool("jobs", jobs)?, items, f)
}

/// [`par_map`] on a pool the caller keeps (an environment batch steps on its own).
pub fn par_map_on<T, R, F>(py: Python<'_>, pool: &rayon::ThreadPool, items: &[T], f: F) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
    F: Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, CoreError> + Sync,
{
    let cancel = AtomicBool::new(false);
    let (mut interrupt, f) = (None, &f);
    let result = py.detach(|| {
        let mut watch = || match Python::attach(|py| py.check_signals()) {
            Ok(()) => false,
            Err(e) => {
                interrupt = Some(e);
                true
            }
        };
        hopper_host::par_map(pool, items, &cancel, &mut watch, f)
    });
    match interrupt {
        Some(e) => Err(e.into()),
        None => Ok(result?),
    }
}
