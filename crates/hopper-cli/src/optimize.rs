//! `hopper optimize`: a campaign of independent learning runs (the paper's §IV).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use hopper_core::campaign::{CampaignConfig, CampaignDoc, CampaignUse, PolicyKind, RunResult, CAMPAIGN_SCHEMAS};
use hopper_core::learn::LearnerConfig;
use hopper_host::{FileKind, Progress};

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::{interrupt_flag, run_jobs};
use crate::terrains::TerrainFlags;

/// Flags shared by the campaign commands.
#[derive(clap::Args)]
pub struct CampaignArgs {
    #[command(flatten)]
    pub robot: io::RobotFlags,
    /// Learner parameters (TOML: actions_hz, max_cycles (or its old name max_steps), q_init,
    /// alpha, gamma, epsilon, fail_reward, rule; for --policy feedback also [[bins]] tables of
    /// quantity and edges).
    #[arg(long, value_name = "learn.toml")]
    pub config: Option<PathBuf>,
    /// Independent learning runs (default 100); `--seeds` is its old name.
    #[arg(long, value_name = "N", visible_alias = "seeds")]
    pub runs: Option<usize>,
    /// Episodes per run (default 100: the paper's open-loop budget; too few for --policy
    /// feedback, whose policy then survives about half as long as a fixed 2.7 Hz on held-out
    /// terrains, and no budget measured beats it: docs/generalization.md).
    #[arg(long, value_name = "N")]
    pub episodes: Option<usize>,
    /// Campaign seed: run i draws from stream i of it (default 0).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Foot clearance at the start apex, m (default 0.03).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub y0: Option<f64>,
    /// Horizontal speed at the start, m/s (default 0).
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub xdot: Option<f64>,
    /// Domain randomisation: a robot distribution (TOML `[[parameter]]` tables,
    /// docs/robustness.md); every episode plays on its own robot drawn from the campaign seed.
    #[arg(long, value_name = "D.toml")]
    pub robot_distribution: Option<PathBuf>,
}

impl CampaignArgs {
    /// The campaign configuration these flags describe over `base`: flags not given keep its
    /// values.
    fn over(&self, base: CampaignConfig) -> CliResult<CampaignConfig> {
        let mut c = base;
        if self.robot.given() {
            c.robot = self.robot.load()?;
        }
        if let Some(path) = &self.config {
            c.learner = hopper_core::error::parse_toml::<LearnerConfig>("learner", &io::read_text("--config", path)?)
                .map_err(|e| CliError::input(format!("--config {}: {e}", path.display())))?;
        }
        if let Some(path) = &self.robot_distribution {
            let text = io::read_text("--robot-distribution", path)?;
            let d = hopper_core::distribution::RobotDistribution::from_toml_str(&text, &c.robot)
                .map_err(|e| CliError::input(format!("--robot-distribution {}: {e}", path.display())))?;
            c.robot_distribution = Some(d);
        }
        c.runs = self.runs.unwrap_or(c.runs);
        c.episodes = self.episodes.unwrap_or(c.episodes);
        c.seed = self.seed.unwrap_or(c.seed);
        c.start = io::start(self.y0.unwrap_or(c.start.y0), self.xdot.unwrap_or(c.start.xdot0))?;
        if let Some(n) = self.jobs {
            io::check_jobs(n)?;
        }
        Ok(c)
    }

    /// The open-loop campaign configuration these flags describe, over `terrain`, checked.
    pub fn config(&self, terrain: hopper_core::Terrain) -> CliResult<CampaignConfig> {
        self.config_over(vec![terrain], PolicyKind::OpenLoop)
    }

    /// The campaign configuration these flags describe, learning `policy` over `terrains`
    /// (at least one: the first is the replay terrain), checked.
    pub fn config_over(
        &self,
        mut terrains: Vec<hopper_core::Terrain>,
        policy: PolicyKind,
    ) -> CliResult<CampaignConfig> {
        let robot = hopper_core::RobotParams::preset(hopper_core::params::DEFAULT_PRESET)?;
        let terrain = terrains.remove(0);
        let mut base = CampaignConfig::new(robot, terrain, LearnerConfig::default(), 100, 100);
        base.extra_terrains = terrains;
        let c = self.over(base)?.with_policy(policy);
        c.validate().map_err(|e| match &self.config {
            Some(p) if matches!(e, hopper_core::CoreError::Learn(_)) => {
                CliError::input(format!("--config {}: {e}", p.display()))
            }
            // Only a field's error names a flag; the rest (a size, a numerical failure) stand alone.
            _ if matches!(e, hopper_core::CoreError::Invalid { .. }) => CliError::input(format!("--{e}")),
            _ => CliError::input(e),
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
    /// per observed state, Q(s, a) over the --config bins; see docs/generalization.md)
    /// [default: open-loop].
    #[arg(long, value_name = "KIND")]
    policy: Option<String>,
    /// Output file (default: results.json, or the --resume file).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Continue an interrupted campaign from its partial results file, with the configuration
    /// it holds (flags given with it must agree).
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
    /// Replace an --out file that holds another campaign's results, or a file of another kind
    /// (another document, a file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// Refuses to replace a campaign file (complete or partial) that is not being resumed.
fn refuse_to_replace(out: &Path) -> CliResult<()> {
    let Ok(text) = std::fs::read_to_string(out) else { return Ok(()) };
    let Ok(doc) = CampaignDoc::from_json(&text) else { return Ok(()) };
    let (n, runs, o) = (doc.runs.len(), doc.config.runs, out.display());
    Err(CliError::input(if doc.partial {
        format!("--out {o} holds a partial campaign ({n} of {runs} runs): continue it with --resume {o}, or give --force to replace it")
    } else {
        format!("--out {o} holds a complete campaign ({n} runs): give another --out, or --force to replace it")
    }))
}

/// Checkpoints a partial campaign at most this often.
const CHECKPOINT_EVERY: Duration = Duration::from_secs(10);

/// The flag that sets each top-level field of a campaign's configuration.
fn flag_of(field: &str) -> &'static str {
    match field {
        "robot" => "--robot/--preset",
        "terrain" | "extra_terrains" => "--terrain",
        "policy" => "--policy",
        "learner" => "--config",
        "start" => "--y0/--xdot",
        "seeds" => "--runs/--seeds",
        "episodes" => "--episodes",
        "seed" => "--seed",
        "robot_distribution" => "--robot-distribution",
        _ => "the hopper version",
    }
}

/// The dotted path of the first place where `a` and `b` differ (`robot.mass.mb`).
fn first_difference(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<String> {
    let join = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    match (a, b) {
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => x
            .iter()
            .find_map(|(k, v)| first_difference(v, y.get(k).unwrap_or(&serde_json::Value::Null), &join(k)))
            .or_else(|| y.keys().find(|k| !x.contains_key(*k)).map(|k| join(k))),
        _ if a == b => None,
        _ => Some(path.to_string()),
    }
}

/// The campaign in `path` to resume, checked in full, and its configuration: the file's, with
/// any flag given that differs from it refused, naming the field.
fn resumed(path: &Path, a: &Args, policy: Option<PolicyKind>) -> CliResult<CampaignDoc> {
    let bad = |e: &dyn std::fmt::Display| CliError::input(format!("--resume {}: {e}", path.display()));
    let doc = CampaignDoc::read(&io::read_text("--resume", path)?, CampaignUse::Resume).map_err(|e| bad(&e))?;
    let mut asked = a.campaign.over(doc.config.clone())?;
    if a.terrains.given() {
        let mut terrains = a.terrains.load()?;
        asked.terrain = terrains.remove(0);
        asked.extra_terrains = terrains;
    }
    let asked = asked.with_policy(policy.unwrap_or(doc.config.policy));
    let (file, asked) =
        (serde_json::to_value(&doc.config).expect("plain"), serde_json::to_value(&asked).expect("plain"));
    if let Some(field) = first_difference(&file, &asked, "") {
        let top = field.split('.').next().unwrap_or_default();
        let show = |v: &serde_json::Value| field.split('.').fold(v, |v, k| &v[k]).to_string();
        return Err(bad(&format!(
            "{} asks for {field} = {}, but the campaign has {field} = {}; drop the flag or give the campaign's value",
            flag_of(top),
            show(&asked),
            show(&file)
        )));
    }
    Ok(doc)
}

/// The campaign to run and the runs it has already: the `--resume` file's, or the flags' new
/// one.
fn campaign(a: &Args, policy: Option<PolicyKind>) -> CliResult<(CampaignConfig, Vec<RunResult>)> {
    Ok(match &a.resume {
        Some(p) => {
            // An older revision's runs carry on under the current one's keys and digests.
            let doc = resumed(p, a, policy)?.upgraded();
            (doc.config, doc.runs)
        }
        None => (a.campaign.config_over(a.terrains.load()?, policy.unwrap_or(PolicyKind::OpenLoop))?, vec![]),
    })
}

/// The finished runs of a campaign in progress, written to `out` as a partial campaign at most
/// every [`CHECKPOINT_EVERY`]; a checkpoint that fails sets `interrupted` (the work would be
/// lost on a crash) and is kept to report.
struct Checkpoints<'a> {
    config: &'a CampaignConfig,
    out: &'a Path,
    interrupted: &'a AtomicBool,
    runs: Mutex<Vec<RunResult>>,
    last: Mutex<Instant>,
    error: Mutex<Option<CliError>>,
}

impl<'a> Checkpoints<'a> {
    /// Checkpoints of `config` into `out`, starting from the runs `done`.
    fn new(config: &'a CampaignConfig, out: &'a Path, done: Vec<RunResult>, interrupted: &'a AtomicBool) -> Self {
        let (runs, last, error) = (Mutex::new(done), Mutex::new(Instant::now()), Mutex::new(None));
        Checkpoints { config, out, interrupted, runs, last, error }
    }

    /// Adds a finished run, and writes a checkpoint if the last is old enough.
    fn add(&self, run: RunResult) {
        let mut runs = self.runs.lock().expect("no thread panics while holding it");
        runs.push(run);
        let mut last = self.last.lock().expect("no thread panics while holding it");
        if last.elapsed() >= CHECKPOINT_EVERY && runs.len() < self.config.runs {
            *last = Instant::now();
            let doc = CampaignDoc::new(self.config.clone(), runs.clone());
            if let Err(e) = io::write_atomic(self.out, doc.to_json().as_bytes()) {
                self.error.lock().expect("no thread panics while holding it").get_or_insert(e);
                self.interrupted.store(true, Ordering::SeqCst);
            }
        }
    }

    /// The campaign of every run added, or the first checkpoint's failure.
    fn finish(self) -> CliResult<CampaignDoc> {
        if let Some(e) = self.error.into_inner().expect("no thread panicked") {
            return Err(CliError::runtime(format!("stopped: a checkpoint failed: {}", e.message)));
        }
        Ok(CampaignDoc::new(self.config.clone(), self.runs.into_inner().expect("no thread panicked")))
    }
}

/// Runs `hopper optimize`.
pub fn run(a: Args) -> CliResult<()> {
    let policy =
        a.policy.as_deref().map(PolicyKind::parse).transpose().map_err(|e| CliError::input(format!("--{e}")))?;
    let (config, done) = campaign(&a, policy)?;
    let out = a.out.clone().or_else(|| a.resume.clone()).unwrap_or_else(|| PathBuf::from("results.json"));
    let campaigns: Vec<FileKind> = CAMPAIGN_SCHEMAS.iter().map(|t| FileKind::document(t)).collect();
    let _lock = io::prepare_out(&out, &campaigns, a.force)?;
    if a.resume.as_deref() != Some(out.as_path()) && !a.force {
        refuse_to_replace(&out)?;
    }
    let runs: Vec<usize> = (0..config.runs).filter(|i| !done.iter().any(|r| r.run == *i)).collect();
    let interrupted = interrupt_flag();
    let progress = Progress::new("optimize", (runs.len() * config.episodes) as u64);
    let checkpoints = Checkpoints::new(&config, &out, done, &interrupted);
    let t0 = Instant::now();
    let was_interrupted =
        run_jobs(&config, &runs, a.campaign.jobs, &progress, &interrupted, &|run| checkpoints.add(run))?;
    let doc = checkpoints.finish()?;
    io::write_atomic(&out, doc.to_json().as_bytes())?;
    if was_interrupted {
        let (n, of, o) = (doc.runs.len(), doc.config.runs, out.display());
        return Err(CliError {
            code: 130,
            message: format!("interrupted: wrote {n} of {of} runs to {o} (marked partial); continue with --resume {o}"),
        });
    }
    print_summary(&out, &doc, t0.elapsed());
    Ok(())
}

/// What was written, in `took`: the last episode's statistics, the best policy, and a
/// feedback policy's greedy replay.
fn print_summary(out: &Path, doc: &CampaignDoc, took: Duration) {
    let s = doc.summary.as_ref().expect("every run finished");
    let last = doc.config.episodes - 1;
    println!(
        "wrote {}: {} runs × {} episodes in {:.1} s; last episode: mean {:.2} m / {:.1} steps, max {:.2} m / {} steps; best policy {:.2} m at {:.3} m/s (run {}, episode {})",
        out.display(),
        doc.config.runs,
        doc.config.episodes,
        took.as_secs_f64(),
        s.distance_mean[last],
        s.cycles_mean[last],
        s.distance_max[last],
        s.cycles_max[last],
        s.best.distance,
        s.best.speed,
        s.best_run,
        s.best.episode
    );
    if let Ok((run, learner)) = doc.feedback_policy(None) {
        let g = doc.runs.iter().find(|r| r.run == run).and_then(|r| r.greedy.as_ref()).expect("feedback runs replay");
        println!(
            "feedback policy of run {run} ({} states), played greedily on the first terrain: {} after {} steps, {:.2} m",
            learner.discretiser().n_states(),
            g.outcome.map_or("", |s| s.name()),
            g.cycles,
            g.distance
        );
    }
}
