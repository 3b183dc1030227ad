//! `hopper study step-heights`: the paper's Fig. 7/8 study — a campaign on the three-step course
//! at each step height, all runs of all heights on one pool.

use std::path::PathBuf;
use std::sync::Mutex;

use hopper_core::campaign::{CampaignConfig, RunResult};
use hopper_core::report::StudyDoc;
use hopper_core::Terrain;
use hopper_host::{FileKind, Progress};

use crate::error::{CliError, CliResult};
use crate::optimize::CampaignArgs;
use crate::runner::{interrupt_flag, run_jobs, Job};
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

/// Runs `hopper study step-heights`.
fn step_heights(a: StepArgs) -> CliResult<()> {
    let heights = ranges::parse_values("--heights", &a.heights)?;
    let _lock = io::prepare_out(&a.out, &[FileKind::document(hopper_core::report::STUDY_SCHEMA)], a.force)?;
    let configs: Vec<CampaignConfig> = heights
        .iter()
        .map(|&h| {
            let t = Terrain::three_steps(h).map_err(|e| CliError::input(format!("--heights: {e}")))?;
            a.campaign.config(t)
        })
        .collect::<CliResult<_>>()?;
    let runs_each = configs[0].runs;
    let episodes = configs.len() as f64 * runs_each as f64 * configs[0].episodes as f64;
    let bytes_each = hopper_core::limits::episode_bytes(configs[0].learner.max_steps);
    hopper_core::limits::check_memory("study", episodes, "episodes", bytes_each)?;
    let jobs: Vec<Job> =
        (0..configs.len()).flat_map(|c| (0..runs_each).map(move |run| Job { config: c, run })).collect();
    let progress = Progress::new("step-heights", (jobs.len() * configs[0].episodes) as u64);
    let interrupted = interrupt_flag();
    let done: Mutex<Vec<(Job, RunResult)>> = Mutex::new(vec![]);
    let on_done = |job: Job, run: RunResult| done.lock().expect("no thread panics while holding it").push((job, run));
    let was_interrupted = run_jobs(&configs, &jobs, a.campaign.jobs, &progress, &interrupted, &on_done)?;
    if was_interrupted {
        return Err(CliError {
            code: 130,
            message: "interrupted: no study file written (a study is short; rerun it)".into(),
        });
    }
    let mut done = done.into_inner().expect("no thread panicked");
    done.sort_by_key(|(j, _)| (j.config, j.run));
    let mut runs: Vec<Vec<RunResult>> = vec![vec![]; configs.len()];
    for (job, run) in done {
        runs[job.config].push(run);
    }
    let doc = StudyDoc::step_heights(&heights, &configs, &runs)?;
    io::write_atomic(&a.out, doc.to_json().as_bytes())?;
    println!(
        "wrote {}: {} heights × {} runs × {} episodes",
        a.out.display(),
        heights.len(),
        runs_each,
        doc.config.episodes
    );
    for r in &doc.heights {
        println!(
            "  height {:+.3} m: last episode distance max {:.2} m, mean {:.2} m; steps max {}, mean {:.1}",
            r.height, r.last.distance_max, r.last.distance_mean, r.last.steps_max, r.last.steps_mean
        );
    }
    Ok(())
}
