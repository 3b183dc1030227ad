//! `hopper scorecard`: the paper's claims measured on one robot (docs/fidelity.md).

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

use hopper_core::report::{ScorecardDoc, SCORECARD_SCHEMA};
use hopper_core::scorecard::{plan, run_task, score, Task, TaskResult};
use hopper_core::Robot;
use hopper_host::{FileKind, Progress};

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::{interrupt_flag, par_map};

/// Flags of `hopper scorecard`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: io::RobotFlags,
    /// Random sequences per random-sequence claim. 1000 by default: at 200 the verdict of
    /// claim 4 (a best-of-N speed) still flips between independent sets (docs/fidelity.md).
    #[arg(long, default_value_t = 1000)]
    random: usize,
    /// Bootstrap resamples of the random sequences: also print each claim's 95% interval and
    /// how often a resample meets it (0: none).
    #[arg(long, default_value_t = 0, value_name = "N")]
    resamples: usize,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output file (JSON); the table is printed either way.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// Most bootstrap resamples.
const MAX_RESAMPLES: usize = 1_000_000;

/// Seed of the bootstrap's resampling.
const BOOTSTRAP_SEED: u64 = 1;

/// Runs `hopper scorecard`.
pub fn run(a: Args) -> CliResult<()> {
    let _lock = match &a.out {
        Some(p) => Some(io::prepare_out(p, &[FileKind::document(SCORECARD_SCHEMA)], a.force)?),
        None => None,
    };
    if a.random == 0 || a.random > 100_000 {
        return Err(CliError::input(format!("--random {}: must be in 1..=100000", a.random)));
    }
    if a.resamples > MAX_RESAMPLES {
        return Err(CliError::input(format!("--resamples {}: must be in 0..={MAX_RESAMPLES}", a.resamples)));
    }
    let robot = Robot::new(a.robot.load()?)?;
    let tasks = plan(a.random);
    let progress = Progress::with_unit("scorecard", tasks.len() as u64, "simulations");
    let t0 = Instant::now();
    let results = par_map(a.jobs, &tasks, &progress, |t| run_task(&robot, t))?;
    let card = score(&robot, &tasks, &results);
    for c in &card.claims {
        println!("{} {:<22} {}", if c.met { "met " } else { "NOT " }, c.id, c.ours);
    }
    println!(
        "{} of {} claims met ({} simulations in {:.1} s)",
        card.met,
        card.claims.len(),
        tasks.len(),
        t0.elapsed().as_secs_f64()
    );
    if a.resamples > 0 {
        print_bootstrap(&robot, &tasks, &results, a.resamples)?;
    }
    if let Some(p) = &a.out {
        io::write_atomic(p, ScorecardDoc::new(robot.params(), a.random, card).to_json().as_bytes())?;
    }
    Ok(())
}

/// Prints each claim's bootstrap interval over `resamples` resamples of the random sequences;
/// exit 130 when Ctrl-C stops it.
fn print_bootstrap(robot: &Robot, tasks: &[Task], results: &[TaskResult], resamples: usize) -> CliResult<()> {
    let interrupted = interrupt_flag();
    let progress = Progress::with_unit("bootstrap", resamples as u64, "resamples");
    let confidence = hopper_core::scorecard::bootstrap_cancellable(
        robot,
        tasks,
        results,
        resamples,
        BOOTSTRAP_SEED,
        &|| progress.tick(),
        &|| interrupted.load(Ordering::SeqCst),
    );
    progress.finish();
    let Some(confidence) = confidence else {
        return Err(CliError { code: 130, message: "interrupted during the bootstrap: nothing written".into() });
    };
    println!("bootstrap over the random sequences ({resamples} resamples):");
    for c in confidence {
        println!(
            "  {:<22} value {:.3}, 95% interval [{:.3}, {:.3}], met in {:.0}% of resamples{}",
            c.id,
            c.value,
            c.lo,
            c.hi,
            100.0 * c.met_share,
            if c.robust() { "" } else { " (not robust)" }
        );
    }
    Ok(())
}
