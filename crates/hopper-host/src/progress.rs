//! Progress of a long parallel job on stderr: a bar on a terminal, a plain line every 5 s
//! otherwise (a log file, a CI job).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How often a plain progress line is printed when stderr is not a terminal, s: 5.
pub const LINE_EVERY: Duration = Duration::from_secs(5);

/// Progress over a known number of items; safe to tick from every worker.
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

    /// One item finished.
    pub fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        let mut last = self.last_line.lock().expect("no thread panics while holding it");
        if last.elapsed() >= LINE_EVERY || done == self.total {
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

    /// Learning run `run` finished: said on its own line when stderr is not a terminal.
    pub fn run_done(&self, run: usize) {
        match &self.bar {
            Some(b) => b.set_message(format!("run {run} done")),
            None => eprintln!("{}: run {run} done", self.label),
        }
    }

    /// Ends the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
