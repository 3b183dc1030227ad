//! The runners: a campaign's learning runs and a study's tasks on the shared parallel map
//! ([`hopper_host::par_map`]), progress on stderr, Ctrl-C.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use hopper_core::campaign::{CampaignConfig, RunResult, SharedPrefixes};
use hopper_host::{HostError, Progress};

use crate::error::{CliError, CliResult};
use crate::io;

/// Set by Ctrl-C (SIGINT): runs in flight stop at their next episode and are dropped.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second handler cannot be installed in one process; the first one's flag serves.
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
    flag
}

/// Runs the learning runs `runs` of `config` on `threads` threads (all cores if `None`),
/// calling `on_done` as each run finishes (from the worker that ran it). Returns whether the
/// runner was interrupted.
pub fn run_jobs(
    config: &CampaignConfig,
    runs: &[usize],
    threads: Option<usize>,
    progress: &Progress,
    interrupted: &AtomicBool,
    on_done: &(dyn Fn(RunResult) + Sync),
) -> CliResult<bool> {
    let pool = io::thread_pool(threads)?;
    let tick = || progress.tick();
    // The runs of one campaign share their cycle-boundary states: same results, less work.
    let shared = SharedPrefixes::new(config)?;
    let result = hopper_host::par_map(&pool, runs, interrupted, &mut || false, |&run, cancelled| {
        let Some(result) = shared.run_one(run, &tick, cancelled)? else { return Ok(None) };
        on_done(result);
        progress.run_done(run);
        Ok(Some(()))
    });
    progress.finish();
    match result {
        Ok(_) => Ok(interrupted.load(Ordering::SeqCst)),
        Err(HostError::Cancelled) => Ok(true),
        Err(e) => Err(e.into()),
    }
}

/// A study's tasks: `f` over `items` on `pool`, a tick of `progress` each (or as `f` ticks
/// it); exit 130 with `interrupted_message` when Ctrl-C stopped it.
pub fn study_map<T: Sync, R: Send>(
    pool: &rayon::ThreadPool,
    items: &[T],
    interrupted: &AtomicBool,
    progress: &Progress,
    interrupted_message: &str,
    f: impl Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, hopper_core::CoreError> + Sync,
) -> CliResult<Vec<R>> {
    let out = hopper_host::par_map(pool, items, interrupted, &mut || false, |item, cancelled| f(item, cancelled));
    progress.finish();
    match out {
        Err(HostError::Cancelled) => Err(CliError { code: 130, message: interrupted_message.into() }),
        _ if interrupted.load(Ordering::SeqCst) => Err(CliError { code: 130, message: interrupted_message.into() }),
        out => Ok(out?),
    }
}

/// `f` over `items` on `--jobs` threads with a tick of `progress` per item, in item order;
/// the first failure in item order is returned.
pub fn par_map<T, R, F>(jobs: Option<usize>, items: &[T], progress: &Progress, f: F) -> CliResult<Vec<R>>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> Result<R, hopper_core::CoreError> + Sync,
{
    let pool = io::thread_pool(jobs)?;
    let never = AtomicBool::new(false);
    let out = hopper_host::par_map(&pool, items, &never, &mut || false, |item, _| {
        let r = f(item);
        progress.tick();
        r.map(Some)
    });
    progress.finish();
    Ok(out?)
}
