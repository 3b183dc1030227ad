//! `hopper scorecard`: the paper's claims measured on one robot (docs/fidelity.md).

use std::path::PathBuf;
use std::time::Instant;

use hopper_core::report::ScorecardDoc;
use hopper_core::scorecard::{plan, run_task, score};
use hopper_core::Robot;
use hopper_host::Progress;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::par_map;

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
}

/// Most bootstrap resamples.
const MAX_RESAMPLES: usize = 1_000_000;

/// Seed of the bootstrap's resampling.
const BOOTSTRAP_SEED: u64 = 1;

/// Runs `hopper scorecard`.
pub fn run(a: Args) -> CliResult<()> {
    if let Some(p) = &a.out {
        io::check_out_dir(p)?;
    }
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
        println!("bootstrap over the random sequences ({} resamples):", a.resamples);
        for c in hopper_core::scorecard::bootstrap(&robot, &tasks, &results, a.resamples, BOOTSTRAP_SEED) {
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
    }
    if let Some(p) = &a.out {
        io::write_atomic(p, ScorecardDoc::new(robot.params(), a.random, card).to_json().as_bytes())?;
    }
    Ok(())
}
