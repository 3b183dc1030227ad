//! Parallel maps over a rayon pool with the GIL released: Ctrl-C stops them, panics and core
//! errors come back as Python exceptions, results keep the input order.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use pyo3::prelude::*;
use rayon::prelude::*;

use hopper_core::CoreError;

use crate::error::{panic_message, Error, Result};

/// How often the waiting thread looks for KeyboardInterrupt.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// What became of one item.
enum Outcome<R> {
    Done(R),
    Cancelled,
    Failed(CoreError),
    Panicked(String),
}

/// A pool of `jobs` threads (`None`: one per core, or `RAYON_NUM_THREADS`).
fn thread_pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("hopper-{i}"));
    if let Some(n) = jobs {
        b = b.num_threads(n);
    }
    b.build().map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("starting {jobs:?} threads: {e}")).into())
}

/// `f` over every item on a pool of `jobs` threads, one item per task, with the GIL released.
///
/// `f` gets the item and a `cancelled` check for long items to poll; it returns `Ok(None)` when
/// it stopped because of it. The first failure in item order is raised (after the other items
/// stop); KeyboardInterrupt (looked for every 50 ms while waiting, on the main thread) stops
/// every item and is re-raised.
pub fn par_map<T, R, F>(py: Python<'_>, jobs: Option<usize>, items: &[T], f: F) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
    F: Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, CoreError> + Sync,
{
    let pool = thread_pool(jobs)?;
    let cancel = AtomicBool::new(false);
    let (pool, cancel_ref, f) = (&pool, &cancel, &f);
    let (joined, interrupt) = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = channel::<()>();
            let worker = s.spawn(move || {
                let cancelled = || cancel_ref.load(Ordering::Relaxed);
                let out: Vec<Outcome<R>> = pool.install(|| {
                    items
                        .par_iter()
                        .with_max_len(1)
                        .map(|item| {
                            if cancelled() {
                                return Outcome::Cancelled;
                            }
                            match catch_unwind(AssertUnwindSafe(|| f(item, &cancelled))) {
                                Ok(Ok(Some(r))) => Outcome::Done(r),
                                Ok(Ok(None)) => Outcome::Cancelled,
                                Ok(Err(e)) => {
                                    cancel_ref.store(true, Ordering::Relaxed);
                                    Outcome::Failed(e)
                                }
                                Err(p) => {
                                    cancel_ref.store(true, Ordering::Relaxed);
                                    Outcome::Panicked(panic_message(p.as_ref()))
                                }
                            }
                        })
                        .collect()
                });
                // The receiver may be gone only if the waiting thread panicked.
                let _ = tx.send(());
                out
            });
            let mut interrupt = None;
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                    Err(RecvTimeoutError::Timeout) if interrupt.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            cancel_ref.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                }
            }
            (worker.join(), interrupt)
        })
    });
    if let Some(e) = interrupt {
        return Err(e.into());
    }
    let outcomes = joined.map_err(|p| Error::internal(&panic_message(p.as_ref())))?;
    let mut done = Vec::with_capacity(outcomes.len());
    let mut first_error = None;
    for o in outcomes {
        match o {
            Outcome::Done(r) => done.push(r),
            Outcome::Cancelled => {}
            Outcome::Failed(e) => {
                first_error.get_or_insert(Error::Core(e));
            }
            Outcome::Panicked(m) => {
                first_error.get_or_insert_with(|| Error::internal(&m));
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if done.len() != items.len() {
        return Err(Error::internal("items were cancelled without a cause"));
    }
    Ok(done)
}
