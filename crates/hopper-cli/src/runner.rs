//! The parallel campaign runner: learning runs on a rayon pool, progress on stderr, Ctrl-C.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hopper_core::campaign::{CampaignConfig, RunResult, SharedPrefixes};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::error::{CliError, CliResult};

/// One learning run to do: run `run` of configuration `config`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Job {
    /// Index into the configurations.
    pub config: usize,
    /// Run index within that campaign.
    pub run: usize,
}

/// Set by Ctrl-C (SIGINT): runs in flight stop at their next episode and are dropped.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second handler cannot be installed in one process; the first one's flag serves.
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
    flag
}

/// Progress over a known number of episodes: a bar on a terminal, plain lines otherwise.
pub struct Progress {
    bar: Option<ProgressBar>,
    done: AtomicU64,
    total: u64,
    started: Instant,
    last_line: Mutex<Instant>,
    label: String,
    unit: String,
}

impl Progress {
    /// Progress of `label` over `total` episodes.
    pub fn new(label: &str, total: u64) -> Self {
        Progress::with_unit(label, total, "episodes")
    }

    /// Progress of `label` over `total` items counted in `unit`.
    pub fn with_unit(label: &str, total: u64, unit: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(&format!(
                    "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}, {{per_sec}}, ETA {{eta}}"
                ))
                .expect("the template is valid")
                .progress_chars("=> "),
            );
            b.set_prefix(label.to_string());
            b
        });
        Progress {
            bar,
            done: AtomicU64::new(0),
            total,
            started: Instant::now(),
            last_line: Mutex::new(Instant::now()),
            label: label.to_string(),
            unit: unit.to_string(),
        }
    }

    /// One episode finished.
    pub fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        let mut last = self.last_line.lock().expect("no thread panics while holding it");
        if last.elapsed() >= Duration::from_secs(5) || done == self.total {
            *last = Instant::now();
            let secs = self.started.elapsed().as_secs_f64();
            let eta = if done > 0 { secs / done as f64 * (self.total - done) as f64 } else { 0.0 };
            eprintln!(
                "{}: {done}/{} {} ({:.0}%), {secs:.1} s elapsed, ETA {eta:.0} s",
                self.label,
                self.total,
                self.unit,
                100.0 * done as f64 / self.total as f64
            );
        }
    }

    /// A learning run finished: said on its own line when stderr is not a terminal.
    pub fn run_done(&self, job: Job) {
        match &self.bar {
            Some(b) => b.set_message(format!("run {} done", job.run)),
            None => eprintln!("{}: run {} done", self.label, job.run),
        }
    }

    /// Ends the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs `jobs` on `threads` threads (all cores if `None`), calling `on_done` as each run
/// finishes (from the worker that ran it). Returns whether the runner was interrupted.
pub fn run_jobs(
    configs: &[CampaignConfig],
    jobs: &[Job],
    threads: Option<usize>,
    progress: &Progress,
    interrupted: &AtomicBool,
    on_done: &(dyn Fn(Job, RunResult) + Sync),
) -> CliResult<bool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(|e| CliError::runtime(format!("starting {threads:?} threads: {e}")))?;
    let tick = || progress.tick();
    let cancelled = || interrupted.load(Ordering::Relaxed);
    // Runs of one campaign share their cycle-boundary states: same results, less work.
    let shared = configs.iter().map(SharedPrefixes::new).collect::<Result<Vec<_>, _>>()?;
    let result: Result<(), hopper_core::CoreError> = pool.install(|| {
        jobs.par_iter().with_max_len(1).try_for_each(|&job| {
            if let Some(run) = shared[job.config].run_one(job.run, &tick, &cancelled)? {
                on_done(job, run);
                progress.run_done(job);
            }
            Ok(())
        })
    });
    progress.finish();
    result?;
    Ok(interrupted.load(Ordering::SeqCst))
}
