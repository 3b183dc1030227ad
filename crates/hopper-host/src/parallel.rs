//! The worker pool and the one parallel map both shells run their grids and campaigns on.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use hopper_core::CoreError;
use rayon::prelude::*;

use crate::HostError;

/// How often the calling thread runs the watcher while the workers run, s: 0.05.
pub const WATCH_EVERY: Duration = Duration::from_millis(50);

/// A pool of `jobs` threads named `hopper-N` (`None`: one per core, or `RAYON_NUM_THREADS`).
/// A count of 0 or above [`hopper_core::limits::MAX_JOBS`] is refused, the error naming
/// `name` (the flag or argument that gave it).
pub fn thread_pool(name: &str, jobs: Option<usize>) -> Result<rayon::ThreadPool, HostError> {
    let mut b = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("hopper-{i}"));
    if let Some(n) = jobs {
        hopper_core::limits::check_jobs(name, n)?;
        b = b.num_threads(n);
    }
    b.build().map_err(|e| HostError::Threads(e.to_string()))
}

/// What became of one item.
enum Outcome<R> {
    Done(R),
    Cancelled,
    Failed(CoreError),
    Panicked(String),
}

/// `f` over every item on `pool`, one item per task, the results in item order.
///
/// `f` gets the item and a `cancelled` check for long items to poll, and returns `Ok(None)`
/// when it stopped because of it. Items stop when `cancel` is set: by the caller (a Ctrl-C
/// handler), by a failure or a panic of any item, or when `watch` returns true. `watch` runs
/// on the calling thread every [`WATCH_EVERY`] until the workers finish or it returns true
/// (Python's signal check must run there). Errors: the first failure or panic in item order,
/// else [`HostError::Cancelled`] if any item did not finish.
pub fn par_map<T, R, F>(
    pool: &rayon::ThreadPool,
    items: &[T],
    cancel: &AtomicBool,
    watch: &mut dyn FnMut() -> bool,
    f: F,
) -> Result<Vec<R>, HostError>
where
    T: Sync,
    R: Send,
    F: Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, CoreError> + Sync,
{
    let f = &f;
    let joined = std::thread::scope(|s| {
        let (tx, rx) = channel::<()>();
        let worker = s.spawn(move || {
            let cancelled = || cancel.load(Ordering::Relaxed);
            let out: Vec<Outcome<R>> = pool
                .install(|| items.par_iter().with_max_len(1).map(|item| one(item, cancel, &cancelled, f)).collect());
            // The receiver is gone only if the watching thread panicked.
            let _ = tx.send(());
            out
        });
        let mut watching = true;
        loop {
            match rx.recv_timeout(WATCH_EVERY) {
                Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) if watching && watch() => {
                    cancel.store(true, Ordering::SeqCst);
                    watching = false;
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
        }
        worker.join()
    });
    let outcomes = joined.map_err(|p| HostError::Panicked(panic_message(p.as_ref())))?;
    let mut done = Vec::with_capacity(outcomes.len());
    let mut cancelled = false;
    for o in outcomes {
        match o {
            Outcome::Done(r) => done.push(r),
            Outcome::Cancelled => cancelled = true,
            Outcome::Failed(e) => return Err(HostError::Core(e)),
            Outcome::Panicked(m) => return Err(HostError::Panicked(m)),
        }
    }
    if cancelled {
        return Err(HostError::Cancelled);
    }
    Ok(done)
}

/// One item of [`par_map`]: skipped once cancelled; a failure or panic cancels the rest.
fn one<T, R, F>(item: &T, cancel: &AtomicBool, cancelled: &(dyn Fn() -> bool + Sync), f: &F) -> Outcome<R>
where
    F: Fn(&T, &(dyn Fn() -> bool + Sync)) -> Result<Option<R>, CoreError> + Sync,
{
    if cancelled() {
        return Outcome::Cancelled;
    }
    match catch_unwind(AssertUnwindSafe(|| f(item, cancelled))) {
        Ok(Ok(Some(r))) => Outcome::Done(r),
        Ok(Ok(None)) => Outcome::Cancelled,
        Ok(Err(e)) => {
            cancel.store(true, Ordering::SeqCst);
            Outcome::Failed(e)
        }
        Err(p) => {
            cancel.store(true, Ordering::SeqCst);
            Outcome::Panicked(panic_message(p.as_ref()))
        }
    }
}

/// The text of a caught panic's payload.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// A model-predictive controller's lookahead batches run on a pool: one decision's independent
/// branches spread over `--jobs` threads. Its choices and work counts are those of the serial
/// search ([`hopper_core::policy::LookaheadMap`]).
pub struct PoolLookahead(pub rayon::ThreadPool);

impl hopper_core::policy::LookaheadMap for PoolLookahead {
    fn map(
        &self,
        count: usize,
        run: &(dyn Fn(usize) -> hopper_core::policy::Lookahead + Sync),
    ) -> Vec<hopper_core::policy::Lookahead> {
        self.0.install(|| (0..count).into_par_iter().with_max_len(1).map(run).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    fn pool(n: usize) -> rayon::ThreadPool {
        thread_pool("jobs", Some(n)).unwrap()
    }

    #[test]
    fn results_keep_the_item_order_whatever_the_thread_count() {
        let items: Vec<u64> = (0..200).collect();
        for n in [1, 2, 7] {
            let out = par_map(&pool(n), &items, &AtomicBool::new(false), &mut || false, |&x, _| Ok(Some(x * x)));
            assert_eq!(out.unwrap(), items.iter().map(|x| x * x).collect::<Vec<_>>());
        }
    }

    #[test]
    fn the_first_failure_in_item_order_is_returned_and_stops_the_rest() {
        let items: Vec<usize> = (0..50).collect();
        let ran = AtomicUsize::new(0);
        let err = par_map(&pool(1), &items, &AtomicBool::new(false), &mut || false, |&i, _| {
            ran.fetch_add(1, Ordering::SeqCst);
            if i >= 3 {
                return Err(CoreError::invalid("item", i, "must be below 3"));
            }
            Ok(Some(i))
        })
        .unwrap_err();
        assert!(err.to_string().contains("item = 3"), "{err}");
        assert_eq!(ran.load(Ordering::SeqCst), 4, "one thread: items after the failure are skipped");
    }

    #[test]
    fn a_panic_comes_back_as_an_error_with_its_message() {
        let err = par_map(&pool(2), &[1, 2, 3], &AtomicBool::new(false), &mut || false, |&i: &i32, _| {
            if i == 2 {
                panic!("item two broke");
            }
            Ok(Some(i))
        })
        .unwrap_err();
        assert!(matches!(&err, HostError::Panicked(m) if m == "item two broke"), "{err:?}");
    }

    #[test]
    fn the_watcher_cancels_items_in_flight() {
        // One long item polls `cancelled`; the watcher says stop on its second look.
        let mut looks = 0;
        let err = par_map(
            &pool(1),
            &[()],
            &AtomicBool::new(false),
            &mut || {
                looks += 1;
                looks == 2
            },
            |_, cancelled| {
                while !cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
                Ok(None::<()>)
            },
        )
        .unwrap_err();
        assert!(matches!(err, HostError::Cancelled), "{err:?}");
        assert_eq!(looks, 2, "the watcher is not asked again once it said stop");
    }

    #[test]
    fn a_flag_set_beforehand_runs_nothing() {
        let ran = AtomicUsize::new(0);
        let err = par_map(&pool(2), &[1, 2, 3], &AtomicBool::new(true), &mut || false, |&i: &i32, _| {
            ran.fetch_add(1, Ordering::SeqCst);
            Ok(Some(i))
        })
        .unwrap_err();
        assert!(matches!(err, HostError::Cancelled));
        assert_eq!(ran.load(Ordering::SeqCst), 0);
    }

    #[test]
    fn thread_counts_outside_the_limit_are_refused_naming_the_argument() {
        assert!(thread_pool("--jobs", Some(0)).unwrap_err().to_string().starts_with("--jobs = 0"));
        assert!(thread_pool("threads", Some(100_000)).unwrap_err().to_string().contains("threads = 100000"));
        assert_eq!(thread_pool("jobs", Some(3)).unwrap().current_num_threads(), 3);
    }

    #[test]
    fn a_decision_on_two_threads_chooses_and_works_as_on_one() {
        use hopper_core::policy::{ModelPredictive, MpcSettings};
        use hopper_core::sim::{Episode, SimOptions, Start};
        use hopper_core::{Robot, RobotParams, Terrain};
        use std::sync::Arc;
        let robot = Robot::new(RobotParams::preset(hopper_core::params::DEFAULT_PRESET).unwrap()).unwrap();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let s = MpcSettings { actions_hz: vec![1.7, 2.3, 2.7, 3.1], expand: 2, ..MpcSettings::default() };
        let play = |jobs: Option<usize>| {
            let mut mpc = ModelPredictive::new(s.clone(), robot.params().clone(), terrain.clone()).unwrap();
            if let Some(j) = jobs {
                mpc.set_lookahead_map(Some(Arc::new(PoolLookahead(pool(j)))));
            }
            let mut ep =
                Episode::new(&robot, &terrain, Start { y0: 0.045, xdot0: 0.15 }, SimOptions::default()).unwrap();
            let mut chosen = vec![];
            for k in 0..6 {
                let a = mpc.decide(k, ep.state()).unwrap();
                chosen.push(a);
                ep.advance(s.actions_hz[a]).unwrap();
                if ep.is_over() {
                    break;
                }
            }
            (chosen, mpc.record(), ep.finish())
        };
        let (serial, one, two) = (play(None), play(Some(1)), play(Some(2)));
        assert_eq!(serial, one);
        assert_eq!(one, two);
        assert!(two.1.work.cycles_simulated > 6 * 4, "{:?}", two.1.work);
    }
}
