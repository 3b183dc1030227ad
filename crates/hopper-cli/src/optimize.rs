//! `hopper optimize`: a campaign of independent learning runs (the paper's §IV).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use hopper_core::campaign::{CampaignConfig, CampaignDoc, PolicyKind, RunResult};
use hopper_core::learn::LearnerConfig;
use hopper_core::report;
use hopper_core::sim::Start;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::{interrupt_flag, run_jobs, Job, Progress};
use crate::terrains::TerrainFlags;

/// Flags shared by the campaign commands.
#[derive(clap::Args)]
pub struct CampaignArgs {
    #[command(flatten)]
    pub robot: io::RobotFlags,
    /// Learner parameters (TOML: actions_hz, max_steps, q_init, alpha, gamma, epsilon,
    /// fail_reward, rule; for --policy feedback also [[bins]] tables of quantity and edges).
    #[arg(long, value_name = "learn.toml")]
    pub config: Option<PathBuf>,
    /// Independent learning runs.
    #[arg(long, default_value_t = 100)]
    pub seeds: usize,
    /// Episodes per run.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Campaign seed: run i draws from stream i of it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Foot clearance at the start apex, m.
    #[arg(long, default_value_t = 0.03, value_name = "M")]
    pub y0: f64,
    /// Horizontal speed at the start, m/s.
    #[arg(long, default_value_t = 0.0, value_name = "M/S")]
    pub xdot: f64,
}

impl CampaignArgs {
    /// The open-loop campaign configuration these flags describe, over `terrain`.
    pub fn config(&self, terrain: hopper_core::Terrain) -> CliResult<CampaignConfig> {
        self.config_over(vec![terrain], PolicyKind::OpenLoop)
    }

    /// The campaign configuration these flags describe, learning `policy` over `terrains`
    /// (at least one: the first is the replay terrain).
    pub fn config_over(
        &self,
        mut terrains: Vec<hopper_core::Terrain>,
        policy: PolicyKind,
    ) -> CliResult<CampaignConfig> {
        let robot = self.robot.load()?;
        let learner = match &self.config {
            None => LearnerConfig::default(),
            Some(path) => toml::from_str::<LearnerConfig>(&io::read_text("--config", path)?)
                .map_err(|e| CliError::input(format!("--config {}: {}", path.display(), e.to_string().trim_end())))?,
        };
        if self.jobs == Some(0) {
            return Err(CliError::input("--jobs 0: must be at least 1"));
        }
        let terrain = terrains.remove(0);
        let mut c = CampaignConfig::new(robot, terrain, learner, self.seeds, self.episodes).with_policy(policy);
        c.extra_terrains = terrains;
        c.seed = self.seed;
        c.start = Start { y0: self.y0, xdot0: self.xdot };
        c.validate().map_err(|e| match &self.config {
            Some(p) if matches!(e, hopper_core::CoreError::Learn(_)) => {
                CliError::input(format!("--config {}: {e}", p.display()))
            }
            None if matches!(e, hopper_core::CoreError::Learn(_)) => CliError::input(format!("--policy: {e}")),
            _ => CliError::input(format!("--{e}")),
        })?;
        Ok(c)
    }
}

/// Flags of `hopper optimize`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    campaign: CampaignArgs,
    #[command(flatten)]
    terrains: TerrainFlags,
    /// What to learn: open-loop (the paper's frequency per leg step) or feedback (a frequency
    /// per observed state, Q(s, a) over the --config bins; see docs/generalization.md).
    #[arg(long, default_value = "open-loop", value_name = "KIND")]
    policy: String,
    /// Output file (default: results.json, or the --resume file).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Continue an interrupted campaign from its partial results file.
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
}

/// Checkpoints a partial campaign at most this often.
const CHECKPOINT_EVERY: Duration = Duration::from_secs(10);

/// The runs of an earlier, interrupted campaign with the same configuration.
fn resumed_runs(path: &Path, config: &CampaignConfig) -> CliResult<Vec<RunResult>> {
    let doc = CampaignDoc::from_json(&io::read_text("--resume", path)?)
        .map_err(|e| CliError::input(format!("--resume {}: {e}", path.display())))?;
    let (a, b) = (serde_json::to_value(&doc.config).expect("plain"), serde_json::to_value(config).expect("plain"));
    if a != b {
        let field = a
            .as_object()
            .and_then(|o| o.iter().find(|(k, v)| b.get(k.as_str()) != Some(v)).map(|(k, _)| k.clone()))
            .unwrap_or_default();
        return Err(CliError::input(format!(
            "--resume {}: its campaign differs from this one in `{field}`; give the same flags and files",
            path.display()
        )));
    }
    Ok(doc.runs)
}

/// Runs `hopper optimize`.
pub fn run(a: Args) -> CliResult<()> {
    let policy = PolicyKind::parse(&a.policy).map_err(|e| CliError::input(format!("--{e}")))?;
    let config = a.campaign.config_over(a.terrains.load()?, policy)?;
    let out = a.out.clone().or_else(|| a.resume.clone()).unwrap_or_else(|| PathBuf::from("results.json"));
    io::check_out_dir(&out)?;
    let done = match &a.resume {
        Some(p) => resumed_runs(p, &config)?,
        None => vec![],
    };
    let jobs: Vec<Job> =
        (0..config.seeds).filter(|i| !done.iter().any(|r| r.seed == *i)).map(|run| Job { config: 0, run }).collect();
    let interrupted = interrupt_flag();
    let progress = Progress::new("optimize", (jobs.len() * config.episodes) as u64);
    let finished = Mutex::new(done);
    let last_checkpoint = Mutex::new(Instant::now());
    let configs = [config.clone()];
    let on_done = |_: Job, run: RunResult| {
        let mut runs = finished.lock().expect("no thread panics while holding it");
        runs.push(run);
        let mut last = last_checkpoint.lock().expect("no thread panics while holding it");
        if last.elapsed() >= CHECKPOINT_EVERY && runs.len() < config.seeds {
            *last = Instant::now();
            let doc = CampaignDoc::new(config.clone(), runs.clone());
            // A failed checkpoint is not fatal: the final write reports any real problem.
            let _ = io::write_atomic(&out, report::to_json(&doc).as_bytes());
        }
    };
    let t0 = Instant::now();
    let was_interrupted = run_jobs(&configs, &jobs, a.campaign.jobs, &progress, &interrupted, &on_done)?;
    let runs = finished.into_inner().expect("no thread panicked");
    let doc = CampaignDoc::new(config, runs);
    io::write_atomic(&out, report::to_json(&doc).as_bytes())?;
    if was_interrupted {
        return Err(CliError {
            code: 130,
            message: format!(
                "interrupted: wrote {} of {} runs to {} (marked partial); continue with --resume {}",
                doc.runs.len(),
                doc.config.seeds,
                out.display(),
                out.display()
            ),
        });
    }
    let s = doc.summary.as_ref().expect("every run finished");
    let last = doc.config.episodes - 1;
    println!(
        "wrote {}: {} runs × {} episodes in {:.1} s; last episode: mean {:.2} m / {:.1} steps, max {:.2} m / {} steps; best policy {:.2} m at {:.3} m/s (run {}, episode {})",
        out.display(),
        doc.config.seeds,
        doc.config.episodes,
        t0.elapsed().as_secs_f64(),
        s.distance_mean[last],
        s.steps_mean[last],
        s.distance_max[last],
        s.steps_max[last],
        s.best.distance,
        s.best.speed,
        s.best_run,
        s.best.episode
    );
    if let Ok((run, learner)) = doc.feedback_policy(None) {
        let g = doc.runs.iter().find(|r| r.seed == run).and_then(|r| r.greedy.as_ref()).expect("feedback runs replay");
        println!(
            "feedback policy of run {run} ({} states), played greedily on the first terrain: {} after {} steps, {:.2} m",
            learner.discretiser().n_states(),
            g.outcome,
            g.steps,
            g.distance
        );
    }
    Ok(())
}
