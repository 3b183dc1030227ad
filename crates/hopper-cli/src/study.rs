//! `hopper study step-heights`: the paper's Fig. 7/8 study — a campaign on the three-step course
//! at each step height ([`hopper_core::step_heights`]), all runs of all heights on one pool.

use std::path::{Path, PathBuf};

use hopper_core::report::StudyDoc;
use hopper_core::step_heights::Plan;
use hopper_core::{CoreError, Terrain};
use hopper_host::{FileKind, Progress};

use crate::error::{CliError, CliResult};
use crate::optimize::CampaignArgs;
use crate::runner::{interrupt_flag, study_map};
use crate::{io, ranges};

/// The studies.
#[derive(clap::Subcommand)]
pub enum Study {
    /// Fig. 7/8: campaigns on three steps of each height (edges at 0.6, 1.2, 1.8 m).
    StepHeights(StepArgs),
    /// The generalisation benchmark (docs/generalization.md): open-loop, feedback, linear and
    /// fixed-frequency policies and a model-predictive upper bound, trained on generated
    /// terrains and run on held-out ones and perturbed starts.
    Generalization(crate::generalization::Args),
    /// Policies on robots that differ from their model (docs/robustness.md): the given policy
    /// files, the fixed 2.7 Hz floor and the model-predictive controller planning on the
    /// nominal robot, on every robot variant, the benchmark's held-out terrains and perturbed
    /// starts.
    Robustness(crate::robustness::Args),
}

/// Flags of `hopper study step-heights`.
#[derive(clap::Args)]
pub struct StepArgs {
    /// Step heights, m (negative: down-steps): start:stop:step or a list.
    #[arg(long, default_value = "-0.05:0.05:0.01", allow_hyphen_values = true)]
    heights: String,
    #[command(flatten)]
    campaign: CampaignArgs,
    /// Output file.
    #[arg(long, default_value = "study.json")]
    out: PathBuf,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// Runs a study.
pub fn run(s: Study) -> CliResult<()> {
    match s {
        Study::StepHeights(a) => step_heights(a),
        Study::Generalization(a) => crate::generalization::run(a),
        Study::Robustness(a) => crate::robustness::run(a),
    }
}

/// Said when Ctrl-C stops the study.
const INTERRUPTED: &str = "interrupted: no study file written (a study is short; rerun it)";

/// Runs `hopper study step-heights`: the plan, the learning runs and the document are
/// `hopper_core::step_heights`'s; this maps the runs over the pool.
fn step_heights(a: StepArgs) -> CliResult<()> {
    let heights = ranges::parse_values("--heights", &a.heights)?;
    let _lock = io::prepare_out(&a.out, &[FileKind::document(hopper_core::report::STUDY_SCHEMA)], a.force)?;
    let plan = plan(&a, &heights)?;
    let progress = Progress::new("step-heights", plan.episodes());
    let (pool, interrupted) = (io::thread_pool(a.campaign.jobs)?, interrupt_flag());
    let runner = plan.runner()?;
    let runs = study_map(&pool, plan.tasks(), &interrupted, &progress, INTERRUPTED, |task, cancelled| {
        let run = runner.run_task(task, &|| progress.tick(), cancelled)?;
        if run.is_some() {
            progress.run_done(task.run);
        }
        Ok(run)
    })?;
    let doc = plan.assemble(runs)?;
    io::write_atomic(&a.out, doc.to_json().as_bytes())?;
    print_summary(&a.out, &doc);
    Ok(())
}

/// The study the flags ask for: their campaign on the course of each height, checked (the
/// flags as a campaign's on the first course, then every course by the core).
fn plan(a: &StepArgs, heights: &[f64]) -> CliResult<Plan> {
    let course = |h: f64| Terrain::three_steps(h).map_err(|e| CliError::input(format!("--heights: {e}")));
    let first = *heights.first().ok_or_else(|| CliError::input("--heights: no height given"))?;
    let base = a.campaign.config(course(first)?)?;
    Plan::new(heights, &base).map_err(|e| match e {
        CoreError::Invalid { ref field, .. } if field == "height" => CliError::input(format!("--heights: {e}")),
        e => e.into(),
    })
}

/// What was written, and one line per height: its runs' last episodes.
fn print_summary(out: &Path, doc: &StudyDoc) {
    println!(
        "wrote {}: {} heights × {} runs × {} episodes",
        out.display(),
        doc.heights.len(),
        doc.config.runs,
        doc.config.episodes
    );
    for r in &doc.heights {
        println!(
            "  height {:+.3} m: last episode distance max {:.2} m, mean {:.2} m; steps max {}, mean {:.1}",
            r.height, r.last.distance_max, r.last.distance_mean, r.last.cycles_max, r.last.cycles_mean
        );
    }
}
