//! Optimisation campaigns: many independent learning runs of the §IV.A learner over one robot
//! and terrain (or several), each from its own random stream, and the summaries Figs. 5 and 8
//! plot. A run learns either the paper's open-loop sequence or a feedback policy
//! ([`crate::feedback`]).
//!
//! Run `i` of a campaign with seed `s` draws from `ChaCha8Rng::seed_from_u64(s)` on stream `i`,
//! so a run's result depends only on (configuration, `s`, `i`): never on which thread ran it or
//! in what order. The caller decides how to schedule runs (the CLI uses rayon). With several
//! training terrains, episode `e` of run `i` runs on terrain `next_u64() % n` of a second
//! stream, `TERRAIN_STREAM + i` of the same seed, so the learner's own draws are unchanged.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use rand::RngCore;

use crate::distribution::RobotDistribution;
use crate::error::CoreError;
use crate::feedback::{default_bins, run_feedback_episode, FeedbackLearner};
use crate::learn::{EpisodeResult, Learner, LearnerConfig};
use crate::params::RobotParams;
use crate::sim::{simulate, Outcome, Robot, SimOptions, Start, Status};
use crate::terrain::Terrain;

mod prefix;

pub use prefix::{PrefixCache, SharedPrefixes};

/// Schema tag of a campaign document: its `config` carries a digest (`config_digest`), as each
/// run does.
pub const CAMPAIGN_SCHEMA: &str = "hopper.campaign/2";

/// Schema tag of the campaign documents of older hoppers, whose `config` has no digest: they
/// are read to replay a policy, never resumed ([`CampaignUse`]).
pub const CAMPAIGN_SCHEMA_V1: &str = "hopper.campaign/1";

/// Every campaign schema tag this hopper reads, the newest first.
pub const CAMPAIGN_SCHEMAS: [&str; 2] = [CAMPAIGN_SCHEMA, CAMPAIGN_SCHEMA_V1];

/// What a campaign file is read for, which decides what its digests must vouch for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CampaignUse {
    /// Replaying or inspecting its runs (`simulate --policy`, a warm start, `Campaign.load`):
    /// an older file without a config digest is read, its runs still checked by theirs.
    Replay,
    /// Continuing it (`optimize --resume`): the missing runs are made with its `config`, so
    /// the config must carry its digest.
    Resume,
}

/// The stream offset of the terrain draws: run `i` draws its episodes' terrains from stream
/// `TERRAIN_STREAM + i` (run streams are below 10⁶, so the two never meet).
pub const TERRAIN_STREAM: u64 = 1 << 63;

/// First stream of a randomised campaign's robots: episode `e` of run `i` plays on robot
/// `ROBOT_STREAM + i · episodes + e` (below 2⁶³ for any campaign the limits allow, and far above
/// the run streams).
pub const ROBOT_STREAM: u64 = 1 << 62;

/// What a campaign's runs learn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// The paper's policy: one frequency per leg step, Q(N, a) (serde: `"open_loop"`).
    #[default]
    OpenLoop,
    /// A frequency chosen from the observed state each cycle, Q(s, a) (serde: `"feedback"`).
    Feedback,
}

impl PolicyKind {
    /// Whether this is the open-loop default (which campaign files do not write).
    pub fn is_open_loop(&self) -> bool {
        *self == PolicyKind::OpenLoop
    }

    /// Parses `open-loop` / `open_loop` or `feedback`.
    pub fn parse(name: &str) -> Result<Self, CoreError> {
        match name {
            "open-loop" | "open_loop" => Ok(PolicyKind::OpenLoop),
            "feedback" => Ok(PolicyKind::Feedback),
            _ => Err(CoreError::invalid("policy", format!("{name:?}"), "must be open-loop or feedback")),
        }
    }
}

/// Everything that determines a campaign's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// The robot.
    pub robot: RobotParams,
    /// The ground.
    pub terrain: Terrain,
    /// The learner's parameters.
    pub learner: LearnerConfig,
    /// The start state of every episode.
    pub start: Start,
    /// Number of independent learning runs (the paper: 100 on flat ground, 50 per step height).
    /// Written as `seeds`, the key campaign files have always had.
    #[serde(rename = "seeds")]
    pub runs: usize,
    /// Episodes per run (the paper: 100).
    pub episodes: usize,
    /// Campaign seed: run `i` uses stream `i` of this seed.
    pub seed: u64,
    /// The hopper version that made the campaign.
    pub hopper_version: String,
    /// What the runs learn (default, and not written: open loop).
    #[serde(default, skip_serializing_if = "PolicyKind::is_open_loop")]
    pub policy: PolicyKind,
    /// More training terrains beside `terrain` (not written when none): each episode runs on
    /// one of the `1 + extra_terrains.len()` drawn as the module says.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_terrains: Vec<Terrain>,
    /// Domain randomisation (not written when none): episode `e` of run `i` plays on robot
    /// [`ROBOT_STREAM`] `+ i · episodes + e` of this distribution around `robot`, seeded by the
    /// campaign seed ([`RobotDistribution::sample`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_distribution: Option<RobotDistribution>,
}

impl CampaignConfig {
    /// A campaign of `runs` learning runs × `episodes` episodes with campaign seed 0.
    pub fn new(robot: RobotParams, terrain: Terrain, learner: LearnerConfig, runs: usize, episodes: usize) -> Self {
        CampaignConfig {
            robot,
            terrain,
            learner,
            start: Start::default(),
            runs,
            episodes,
            seed: 0,
            hopper_version: env!("CARGO_PKG_VERSION").to_string(),
            policy: PolicyKind::OpenLoop,
            extra_terrains: vec![],
            robot_distribution: None,
        }
    }

    /// This campaign learning `policy`; a feedback campaign without bins gets
    /// [`default_bins`], so its file names the bins it used.
    pub fn with_policy(mut self, policy: PolicyKind) -> Self {
        self.policy = policy;
        if policy == PolicyKind::Feedback && self.learner.bins.is_empty() {
            self.learner.bins = default_bins();
        }
        self
    }

    /// SHA-256 of the configuration's compact JSON, in lowercase hex: a campaign file's
    /// `config_digest`.
    pub fn compute_digest(&self) -> String {
        digest_of(self)
    }

    /// Every training terrain: `terrain`, then `extra_terrains`.
    pub fn terrains(&self) -> impl Iterator<Item = &Terrain> {
        std::iter::once(&self.terrain).chain(&self.extra_terrains)
    }

    /// Checks the counts, the learner, the terrain, the robot and the start state (by one
    /// cycle's simulation), so that a long campaign does not fail at its first episode.
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.runs == 0 || self.runs > 1_000_000 {
            return Err(CoreError::invalid("runs", self.runs, "must be in 1..=1000000"));
        }
        if self.episodes == 0 || self.episodes > 1_000_000 {
            return Err(CoreError::invalid("episodes", self.episodes, "must be in 1..=1000000"));
        }
        self.learner.validate()?;
        match self.policy {
            PolicyKind::OpenLoop if !self.learner.bins.is_empty() => {
                return Err(CoreError::Learn(crate::learn::LearnError::Config {
                    field: "bins".into(),
                    value: format!("{} bins", self.learner.bins.len()),
                    requirement: "none for an open-loop policy (bins are read by the feedback policy only)",
                }));
            }
            PolicyKind::Feedback | PolicyKind::OpenLoop => {}
        }
        let slowest = self.learner.actions_hz.iter().copied().fold(f64::INFINITY, f64::min);
        crate::limits::check_episode_time(
            "episode",
            self.learner.max_steps as f64 / slowest,
            &format!("max_steps = {} at the slowest action, {} Hz", self.learner.max_steps, crate::error::num(slowest)),
        )?;
        if self.policy == PolicyKind::Feedback {
            let states = crate::feedback::Discretiser::new(&self.learner.bins)?.n_states() as f64;
            let values = states * self.learner.actions_hz.len() as f64 * self.runs as f64;
            crate::limits::check_memory("feedback Q tables", values, "Q values", crate::limits::Q_VALUE_BYTES)?;
        }
        let episodes = self.runs as f64 * self.episodes as f64;
        crate::limits::check_memory(
            "campaign",
            episodes,
            "episodes",
            crate::limits::episode_bytes(self.learner.max_steps),
        )?;
        if self.extra_terrains.len() > 100_000 {
            return Err(CoreError::invalid("terrains", self.extra_terrains.len() + 1, "must be at most 100001"));
        }
        for t in self.terrains() {
            t.validate()?;
        }
        let robot = Robot::new(self.robot.clone())?;
        // One cycle shows that the robot, terrain and start simulate: the fastest action's, and
        // at most 1 s of it, so that a slow action (up to the whole episode budget) is not
        // simulated here before the campaign, where no interrupt is looked for.
        let fastest = self.learner.actions_hz.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        simulate(&robot, &self.terrain, &self.start, &[fastest.max(1.0)], &SimOptions::default())?;
        if let Some(d) = &self.robot_distribution {
            d.validate(&self.robot).map_err(|e| CoreError::parse("robot_distribution", e))?;
        }
        Ok(())
    }

    /// The robot episode `episode` of run `index` plays on: `robot`, or with a
    /// `robot_distribution` its draw for that episode.
    pub fn episode_robot(&self, index: usize, episode: usize) -> Result<Option<Robot>, CoreError> {
        let Some(d) = &self.robot_distribution else { return Ok(None) };
        let stream = ROBOT_STREAM + index as u64 * self.episodes as u64 + episode as u64;
        Ok(Some(Robot::new(d.sample(&self.robot, self.seed, stream)?)?))
    }
}

/// The best episode of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestEpisode {
    /// 0-based episode index.
    pub episode: usize,
    /// Distance travelled, m.
    pub distance: f64,
    /// Leg steps completed.
    pub steps: usize,
    /// distance / duration, m/s.
    pub speed: f64,
    /// ω of every executed leg step (the completed ones and the failed one), Hz.
    pub policy: Vec<f64>,
}

/// One learning run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Run index: the RNG stream of the campaign seed. Written as `seed`, the key campaign
    /// files have always had (and the run's digest is over).
    #[serde(rename = "seed")]
    pub run: usize,
    /// Distance of every episode, m.
    pub distance: Vec<f64>,
    /// Leg steps completed in every episode.
    pub steps: Vec<usize>,
    /// How every episode ended: `completed` or the failure.
    pub outcome: Vec<Status>,
    /// Action indices of every episode's executed leg steps (Fig. 6).
    pub actions: Vec<Vec<u8>>,
    /// The episode that went farthest (the first of equals).
    pub best: BestEpisode,
    /// Q after the last episode, one row per leg step (feedback: per state).
    pub q: Vec<Vec<f64>>,
    /// Feedback runs: the training terrain of every episode, an index into `terrain`,
    /// `extra_terrains…` (not written for one terrain).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub terrain_index: Vec<usize>,
    /// Feedback runs: the learnt table played greedily on `terrain` from `start`, the
    /// distance `hopper simulate --policy` reproduces.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub greedy: Option<GreedyResult>,
    /// SHA-256 of the run's canonical bytes ([`RunResult::compute_digest`]), in hex: a resumed
    /// campaign keeps only runs whose bytes are as written.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub digest: String,
}

/// SHA-256 of `doc`'s compact JSON ([`crate::report::to_json`]), in lowercase hex: the digest
/// every digest of a campaign file is.
fn digest_of<T: Serialize>(doc: &T) -> String {
    crate::report::sha256_hex(crate::report::to_json(doc).as_bytes())
}

impl RunResult {
    /// SHA-256 of the run's compact JSON without its digest, in lowercase hex.
    pub fn compute_digest(&self) -> String {
        digest_of(&RunResult { digest: String::new(), ..self.clone() })
    }

    /// Checks that the run belongs to `config` and is as written: index below `runs`, one
    /// entry per episode, Q of `max_steps` × actions, the best episode among the episodes, and
    /// the digest of its bytes. Errors name `runs[position]`.
    pub fn validate(&self, config: &CampaignConfig, position: usize) -> Result<(), CoreError> {
        let field = format!("runs[{position}]");
        let bad = |value: String, why: &str| Err(CoreError::invalid(&field, value, why));
        let n = config.episodes;
        if self.run >= config.runs {
            return bad(
                format!("run {}", self.run),
                &format!("is not below seeds = {} (the number of runs)", config.runs),
            );
        }
        let lengths = [self.distance.len(), self.steps.len(), self.outcome.len(), self.actions.len()];
        if lengths.iter().any(|&l| l != n) {
            return bad(
                format!("run {} with {lengths:?} distance/steps/outcome/actions entries", self.run),
                &format!("needs episodes = {n} of each"),
            );
        }
        let actions = config.learner.actions_hz.len();
        let rows_ok = !config.policy.is_open_loop() || self.q.len() == config.learner.max_steps;
        if !rows_ok || self.q.iter().any(|row| row.len() != actions) {
            return bad(
                format!("run {}", self.run),
                &format!(
                    "needs Q rows of {actions} actions (open-loop: max_steps = {} rows)",
                    config.learner.max_steps
                ),
            );
        }
        let b = &self.best;
        if b.episode >= n || self.distance[b.episode] != b.distance || self.steps[b.episode] != b.steps {
            return bad(format!("run {}", self.run), "its best episode is not one of its episodes");
        }
        if self.digest.is_empty() {
            return bad(format!("run {}", self.run), "has no digest (written by an older hopper?)");
        }
        if self.digest != self.compute_digest() {
            return bad(format!("run {}", self.run), "its bytes do not match its digest (edited or corrupted)");
        }
        Ok(())
    }
}

/// A feedback policy played greedily on the campaign's first terrain from its start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GreedyResult {
    /// Distance travelled, m.
    pub distance: f64,
    /// Cycles completed.
    pub steps: usize,
    /// `completed` or the failure.
    pub outcome: Status,
}

/// Per-episode statistics over the runs: what Figs. 5 and 8 plot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mean and max distance per episode, m.
    pub distance_mean: Vec<f64>,
    /// See `distance_mean`.
    pub distance_max: Vec<f64>,
    /// Mean and max leg steps per episode.
    pub steps_mean: Vec<f64>,
    /// See `steps_mean`.
    pub steps_max: Vec<usize>,
    /// The campaign's best episode: run index and its record.
    pub best_run: usize,
    /// See `best_run`.
    pub best: BestEpisode,
}

/// A campaign's document: its configuration, its runs, and their summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignDoc {
    /// [`CAMPAIGN_SCHEMA`] (as written), or [`CAMPAIGN_SCHEMA_V1`] for an older file.
    pub schema: String,
    /// The configuration.
    pub config: CampaignConfig,
    /// SHA-256 of the configuration's canonical bytes ([`CampaignConfig::compute_digest`]), in
    /// hex: a file's runs were made with the configuration it claims. Absent in older files.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub config_digest: String,
    /// Whether runs are missing (an interrupted campaign).
    pub partial: bool,
    /// The finished runs, by index.
    pub runs: Vec<RunResult>,
    /// Statistics over the finished runs (absent when none finished).
    pub summary: Option<Summary>,
}

impl CampaignDoc {
    /// The document for the finished `runs` (any order; they are sorted by index).
    pub fn new(config: CampaignConfig, mut runs: Vec<RunResult>) -> Self {
        runs.sort_by_key(|r| r.run);
        let partial = runs.len() < config.runs;
        let summary = summarize(&runs, config.episodes);
        let config_digest = config.compute_digest();
        CampaignDoc { schema: CAMPAIGN_SCHEMA.into(), config, config_digest, partial, runs, summary }
    }

    /// The document for `runs` made elsewhere (another process, an outside executor, a file
    /// being resumed), in any order: each checked against `config` ([`RunResult::validate`],
    /// its digest included) and none twice. Errors name `runs[position]`.
    pub fn from_runs(config: CampaignConfig, runs: Vec<RunResult>) -> Result<Self, CoreError> {
        let mut seen = std::collections::BTreeSet::new();
        for (i, run) in runs.iter().enumerate() {
            run.validate(&config, i)?;
            if !seen.insert(run.run) {
                return Err(CoreError::invalid(&format!("runs[{i}]"), format!("run {}", run.run), "appears twice"));
            }
        }
        Ok(CampaignDoc::new(config, runs))
    }

    /// Parses a campaign document of any schema this hopper reads ([`CAMPAIGN_SCHEMAS`]),
    /// without checking it: readers use [`CampaignDoc::read`].
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let doc: CampaignDoc = serde_json::from_str(text).map_err(|e| CoreError::parse("campaign", e))?;
        if !CAMPAIGN_SCHEMAS.contains(&doc.schema.as_str()) {
            return Err(CoreError::invalid(
                "schema",
                &doc.schema,
                &format!("expected {CAMPAIGN_SCHEMA} (or an older {CAMPAIGN_SCHEMA_V1})"),
            ));
        }
        Ok(doc)
    }

    /// The one way every reader of a campaign file reads it (`hopper simulate --policy`,
    /// `hopper optimize --resume`, `Campaign.load`, a warm start): parsed, then checked in full
    /// ([`CampaignDoc::validate`]: the config's digest, every run's digest, no run twice, the
    /// summary). A file of the older [`CAMPAIGN_SCHEMA_V1`], whose config has no digest, is
    /// refused for [`CampaignUse::Resume`].
    pub fn read(text: &str, purpose: CampaignUse) -> Result<Self, CoreError> {
        let doc = CampaignDoc::from_json(text)?;
        if purpose == CampaignUse::Resume && doc.schema == CAMPAIGN_SCHEMA_V1 {
            return Err(CoreError::invalid(
                "schema",
                CAMPAIGN_SCHEMA_V1,
                &format!(
                    "written by an older hopper, without a digest over its config: it can be replayed \
                     but not resumed (run the campaign again to get a {CAMPAIGN_SCHEMA} file)"
                ),
            ));
        }
        doc.validate()?;
        Ok(doc)
    }

    /// The learnt feedback table of run `index`, or of the run whose greedy replay went
    /// farthest (the first of equals), rebuilt as a learner ready to play.
    pub fn feedback_policy(&self, index: Option<usize>) -> Result<(usize, FeedbackLearner), CoreError> {
        if self.config.policy != PolicyKind::Feedback {
            return Err(CoreError::invalid("policy", "open_loop", "this campaign learnt no feedback policy"));
        }
        let greedy = |r: &RunResult| r.greedy.as_ref().map_or(f64::NEG_INFINITY, |g| g.distance);
        let run = match index {
            Some(i) => &self.runs[select_run(&self.runs.iter().map(|r| r.run).collect::<Vec<_>>(), None, Some(i))?],
            None => self
                .runs
                .iter()
                .reduce(|best, r| if greedy(r) > greedy(best) { r } else { best })
                .ok_or_else(|| CoreError::invalid("runs", 0, "no finished run"))?,
        };
        let q = run.q.concat();
        Ok((run.run, FeedbackLearner::from_q(self.config.learner.clone(), q)?))
    }

    /// Checks the whole document: its configuration, every run ([`RunResult::validate`]),
    /// no run twice, and `partial` and `summary` as the runs give them. A file that passes is
    /// one this hopper wrote, unedited, so a resumed campaign can trust it.
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.schema == CAMPAIGN_SCHEMA || !self.config_digest.is_empty() {
            if self.config_digest.is_empty() {
                return Err(CoreError::invalid("config_digest", "missing", "a hopper.campaign/2 file carries one"));
            }
            if self.config_digest != self.config.compute_digest() {
                return Err(CoreError::invalid(
                    "config",
                    "as written",
                    "its bytes do not match config_digest (edited or corrupted)",
                ));
            }
        }
        self.config.validate()?;
        let rebuilt = CampaignDoc::from_runs(self.config.clone(), self.runs.clone())?;
        if self.partial != rebuilt.partial {
            return Err(CoreError::invalid(
                "partial",
                self.partial,
                &format!("does not match {} of {} runs", self.runs.len(), self.config.runs),
            ));
        }
        if self.summary != rebuilt.summary {
            return Err(CoreError::invalid("summary", "as written", "does not match the runs (edited or corrupted)"));
        }
        Ok(())
    }

    /// The best episode of run `index`, or of the campaign's best run ([`select_run`]), and
    /// that run's index.
    pub fn best_policy(&self, index: Option<usize>) -> Result<(usize, &BestEpisode), CoreError> {
        let indices: Vec<usize> = self.runs.iter().map(|r| r.run).collect();
        let position = select_run(&indices, self.summary.as_ref().map(|s| s.best_run), index)?;
        Ok((indices[position], &self.runs[position].best))
    }
}

/// A campaign file and the run picked in it, as every reader of campaigns names them:
/// `FILE` (the campaign's best run) or `FILE#RUN` (the run with index RUN).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicySpec {
    /// The campaign file's path, as given.
    pub file: String,
    /// The run index after `#`, if any.
    pub run: Option<usize>,
}

impl PolicySpec {
    /// Parses `FILE` or `FILE#RUN` (the last `#` splits); a `#` not followed by digits is an
    /// error naming what follows it.
    pub fn parse(spec: &str) -> Result<Self, CoreError> {
        match spec.rsplit_once('#') {
            Some((file, run)) => match run.parse::<usize>() {
                Ok(i) if run.bytes().all(|b| b.is_ascii_digit()) => {
                    Ok(PolicySpec { file: file.to_string(), run: Some(i) })
                }
                _ => Err(CoreError::invalid("run", format!("{run:?}"), "after # comes a run index (0, 1, …)")),
            },
            None => Ok(PolicySpec { file: spec.to_string(), run: None }),
        }
    }
}

/// The one rule every reader of a campaign uses to pick a run: the list position of run index
/// `requested` among `runs` (the run indices in the file's order), or, when none is requested,
/// of the campaign's best run `best_run` (the summary's). A partial campaign holding runs
/// [0, 4] has no run 1, and `#4` is its second entry.
pub fn select_run(runs: &[usize], best_run: Option<usize>, requested: Option<usize>) -> Result<usize, CoreError> {
    let wanted = match (requested, best_run) {
        (Some(i), _) => i,
        (None, Some(b)) => b,
        (None, None) => return Err(CoreError::invalid("runs", runs.len(), "the campaign has no finished run")),
    };
    runs.iter().position(|&r| r == wanted).ok_or_else(|| {
        let held: Vec<String> = runs.iter().take(10).map(|r| r.to_string()).collect();
        let more = if runs.len() > 10 { ", …" } else { "" };
        CoreError::invalid("run", wanted, &format!("is not among the finished runs ({}{more})", held.join(", ")))
    })
}

/// Per-episode mean and max over runs; `None` without runs.
pub fn summarize(runs: &[RunResult], episodes: usize) -> Option<Summary> {
    let first = runs.first()?;
    let n = runs.len() as f64;
    let col = |e: usize| runs.iter().map(move |r| (r.distance[e], r.steps[e]));
    let mut best_run = first.run;
    let mut best = &first.best;
    for r in runs {
        if r.best.distance > best.distance {
            best_run = r.run;
            best = &r.best;
        }
    }
    Some(Summary {
        distance_mean: (0..episodes).map(|e| col(e).map(|c| c.0).sum::<f64>() / n).collect(),
        distance_max: (0..episodes).map(|e| col(e).map(|c| c.0).fold(f64::NEG_INFINITY, f64::max)).collect(),
        steps_mean: (0..episodes).map(|e| col(e).map(|c| c.1 as f64).sum::<f64>() / n).collect(),
        steps_max: (0..episodes).map(|e| col(e).map(|c| c.1).max().unwrap_or(0)).collect(),
        best_run,
        best: best.clone(),
    })
}

/// The random stream of run `index` of a campaign seeded `seed`.
pub fn run_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// One episode's policy run on the robot: its result for the learner, its duration (s).
pub fn run_episode(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    actions_hz: &[f64],
    actions: &[usize],
) -> Result<(EpisodeResult, f64, Status), CoreError> {
    let omegas: Vec<f64> = actions.iter().map(|&a| actions_hz[a]).collect();
    let res = simulate(robot, terrain, start, &omegas, &SimOptions::default())?;
    Ok(episode_result(actions, res.outcome))
}

/// What the learner is told of an episode that played `actions`, with its duration (s) and status.
pub(crate) fn episode_result(actions: &[usize], o: Outcome) -> (EpisodeResult, f64, Status) {
    let episode = EpisodeResult {
        actions: actions.to_vec(),
        steps_completed: o.cycles_completed,
        failed: o.status != Status::Completed,
        distance_m: o.distance,
    };
    (episode, o.duration, o.status)
}

/// The terrain stream of run `index` of a campaign seeded `seed` (see the module).
pub fn terrain_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(TERRAIN_STREAM + index as u64);
    rng
}

/// Per-episode terrain choice of one run: always terrain 0 when there is one.
struct TerrainDraw {
    rng: Option<ChaCha8Rng>,
    n: usize,
    drawn: Vec<usize>,
}

impl TerrainDraw {
    fn new(config: &CampaignConfig, index: usize) -> Self {
        let n = 1 + config.extra_terrains.len();
        TerrainDraw { rng: (n > 1).then(|| terrain_rng(config.seed, index)), n, drawn: vec![] }
    }

    fn next(&mut self) -> usize {
        match &mut self.rng {
            None => 0,
            Some(rng) => {
                let i = (rng.next_u64() % self.n as u64) as usize;
                self.drawn.push(i);
                i
            }
        }
    }
}

fn terrain_at(config: &CampaignConfig, i: usize) -> &Terrain {
    if i == 0 {
        &config.terrain
    } else {
        &config.extra_terrains[i - 1]
    }
}

/// Runs learning run `index` of `config` (open-loop or feedback, as `config.policy` says).
/// `on_episode` is told after every episode; when `cancelled` turns true the run stops and
/// returns `Ok(None)`. [`SharedPrefixes::run_one`] gives the same result, faster when several
/// runs of one campaign share it.
pub fn run_one(
    config: &CampaignConfig,
    index: usize,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    run_one_with(config, index, None, on_episode, cancelled)
}

fn run_one_with<'a>(
    config: &'a CampaignConfig,
    index: usize,
    shared: Option<&SharedPrefixes<'a>>,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let run = match config.policy {
        PolicyKind::OpenLoop => run_open_loop(config, index, shared, on_episode, cancelled)?,
        PolicyKind::Feedback => run_feedback(config, index, on_episode, cancelled)?,
    };
    Ok(run.map(|mut r| {
        r.digest = r.compute_digest();
        r
    }))
}

/// Per-episode records of one run, and its best episode so far.
struct Records {
    distance: Vec<f64>,
    steps: Vec<usize>,
    outcome: Vec<Status>,
    actions: Vec<Vec<u8>>,
    best: Option<BestEpisode>,
}

impl Records {
    fn new(n: usize) -> Self {
        Records {
            distance: Vec::with_capacity(n),
            steps: Vec::with_capacity(n),
            outcome: Vec::with_capacity(n),
            actions: Vec::with_capacity(n),
            best: None,
        }
    }

    /// Records episode `e`: its executed action indices, distance, steps, duration and status.
    fn push(&mut self, e: usize, hz: &[f64], executed: &[usize], ep: (f64, usize, f64), status: Status) {
        let (distance, steps, duration) = ep;
        if self.best.as_ref().is_none_or(|b| distance > b.distance) {
            self.best = Some(BestEpisode {
                episode: e,
                distance,
                steps,
                speed: if duration > 0.0 { distance / duration } else { 0.0 },
                policy: executed.iter().map(|&a| hz[a]).collect(),
            });
        }
        self.distance.push(distance);
        self.steps.push(steps);
        self.outcome.push(status);
        // Action indices fit a byte: validation caps the action list well below 256.
        self.actions.push(executed.iter().map(|&a| a as u8).collect());
    }

    fn finish(self, index: usize, q: &[f64], n_actions: usize, draw: TerrainDraw) -> RunResult {
        RunResult {
            run: index,
            distance: self.distance,
            steps: self.steps,
            outcome: self.outcome,
            actions: self.actions,
            best: self.best.expect("at least one episode ran"),
            q: q.chunks(n_actions).map(|r| r.to_vec()).collect(),
            terrain_index: draw.drawn,
            greedy: None,
            digest: String::new(),
        }
    }
}

fn run_open_loop<'a>(
    config: &'a CampaignConfig,
    index: usize,
    shared: Option<&SharedPrefixes<'a>>,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let mut cache = match shared {
        Some(s) => PrefixCache::with_shared(s),
        None => PrefixCache::new(std::sync::Arc::new(Robot::new(config.robot.clone())?), config.start),
    };
    let mut learner = Learner::new(config.learner.clone())?;
    let mut rng = run_rng(config.seed, index);
    let mut draw = TerrainDraw::new(config, index);
    let hz = &config.learner.actions_hz;
    let mut rec = Records::new(config.episodes);
    for e in 0..config.episodes {
        if cancelled() {
            return Ok(None);
        }
        let policy = learner.propose(&mut rng);
        let terrain_index = draw.next();
        let terrain = terrain_at(config, terrain_index);
        let played = match config.episode_robot(index, e)? {
            // A robot of its own: no prefix is shared with another episode.
            Some(robot) => Some(run_episode(&robot, terrain, &config.start, hz, &policy)?),
            None => cache.run_episode(terrain_index, terrain, hz, &policy, cancelled)?,
        };
        let Some((ep, duration, status)) = played else {
            return Ok(None);
        };
        let executed = (ep.steps_completed + usize::from(ep.failed)).min(policy.len());
        rec.push(e, hz, &policy[..executed], (ep.distance_m, ep.steps_completed, duration), status);
        learner.update(&ep)?;
        on_episode();
    }
    Ok(Some(rec.finish(index, learner.q(), hz.len(), draw)))
}

fn run_feedback(
    config: &CampaignConfig,
    index: usize,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let robot = Robot::new(config.robot.clone())?;
    let mut learner = FeedbackLearner::new(config.learner.clone())?;
    let mut rng = run_rng(config.seed, index);
    let mut draw = TerrainDraw::new(config, index);
    let hz = &config.learner.actions_hz;
    let opts = SimOptions::default();
    let mut rec = Records::new(config.episodes);
    for e in 0..config.episodes {
        if cancelled() {
            return Ok(None);
        }
        let terrain = terrain_at(config, draw.next());
        let choose = |s| learner.choose(s, &mut rng);
        let drawn = config.episode_robot(index, e)?;
        let Some((ep, res)) = run_feedback_episode(
            drawn.as_ref().unwrap_or(&robot),
            terrain,
            &config.start,
            &opts,
            learner.discretiser(),
            &config.learner,
            choose,
            cancelled,
        )?
        else {
            return Ok(None);
        };
        let o = &res.outcome;
        rec.push(e, hz, &ep.actions, (o.distance, o.cycles_completed, o.duration), o.status);
        learner.update(&ep)?;
        on_episode();
    }
    let Some(greedy) = crate::policy::play_cancellable(
        &mut crate::policy::Greedy::new(&learner),
        &robot,
        &config.terrain,
        &config.start,
        &opts,
        usize::MAX,
        cancelled,
    )?
    else {
        return Ok(None);
    };
    let greedy = greedy.outcome;
    let mut run = rec.finish(index, learner.q(), hz.len(), draw);
    run.greedy =
        Some(GreedyResult { distance: greedy.distance, steps: greedy.cycles_completed, outcome: greedy.status });
    Ok(Some(run))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> CampaignConfig {
        let learner = LearnerConfig { max_steps: 8, ..Default::default() };
        CampaignConfig::new(RobotParams::default().resolved().unwrap(), Terrain::flat(), learner, 3, 4)
    }

    #[test]
    fn a_run_is_selected_by_its_index_not_its_position() {
        assert_eq!(select_run(&[0, 4], None, Some(4)).unwrap(), 1);
        assert_eq!(select_run(&[0, 4], Some(4), None).unwrap(), 1);
        let e = select_run(&[0, 4], None, Some(1)).unwrap_err().to_string();
        assert!(e.contains("run = 1") && e.contains("0, 4"), "{e}");
        assert!(select_run(&[], None, None).is_err());
        assert_eq!(PolicySpec::parse("a/c.json#12").unwrap(), PolicySpec { file: "a/c.json".into(), run: Some(12) });
        assert_eq!(PolicySpec::parse("c.json").unwrap(), PolicySpec { file: "c.json".into(), run: None });
        for bad in ["c.json#", "c.json#x", "c.json#+1", "c.json#-1"] {
            assert!(PolicySpec::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn runs_depend_only_on_their_index() {
        let c = small();
        let none = || false;
        let a = run_one(&c, 2, &|| {}, &none).unwrap().unwrap();
        let b = run_one(&c, 2, &|| {}, &none).unwrap().unwrap();
        assert_eq!(a, b);
        let other = run_one(&c, 1, &|| {}, &none).unwrap().unwrap();
        assert_ne!(a.actions, other.actions);
        assert_eq!(a.distance.len(), 4);
        assert!(a.best.distance >= a.distance.iter().cloned().fold(f64::MIN, f64::max));
        assert_eq!(a.q.len(), 8);
    }

    #[test]
    fn the_best_policy_replays_to_the_best_distance() {
        let c = small();
        let r = run_one(&c, 0, &|| {}, &|| false).unwrap().unwrap();
        let robot = Robot::new(c.robot.clone()).unwrap();
        let res = simulate(&robot, &c.terrain, &c.start, &r.best.policy, &SimOptions::default()).unwrap();
        assert_eq!(res.outcome.distance, r.best.distance);
        assert_eq!(res.outcome.cycles_completed, r.best.steps);
    }

    #[test]
    fn cancelling_drops_the_run_and_summaries_cover_all_runs() {
        let c = small();
        assert_eq!(run_one(&c, 0, &|| {}, &|| true).unwrap(), None);
        let runs: Vec<_> = (0..3).rev().map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        let doc = CampaignDoc::new(c.clone(), runs.clone());
        assert!(!doc.partial);
        assert_eq!(doc.runs.iter().map(|r| r.run).collect::<Vec<_>>(), vec![0, 1, 2]);
        let s = doc.summary.as_ref().unwrap();
        let mean0 = runs.iter().map(|r| r.distance[0]).sum::<f64>() / 3.0;
        assert!((s.distance_mean[0] - mean0).abs() < 1e-12);
        assert_eq!(s.steps_max[3], runs.iter().map(|r| r.steps[3]).max().unwrap());
        let text = crate::report::to_json(&doc);
        assert_eq!(CampaignDoc::from_json(&text).unwrap(), doc);
        assert!(CampaignDoc::new(c, runs[..1].to_vec()).partial);
    }

    fn small_feedback() -> CampaignConfig {
        let mut c = small().with_policy(PolicyKind::Feedback);
        c.extra_terrains = vec![Terrain::three_steps(0.01).unwrap(), Terrain::three_steps(0.02).unwrap()];
        c
    }

    #[test]
    fn feedback_runs_replay_their_greedy_distance_from_the_file() {
        let c = small_feedback();
        c.validate().unwrap();
        assert_eq!(c.learner.bins, default_bins());
        let runs: Vec<_> = (0..2).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        assert_eq!(runs[1], run_one(&c, 1, &|| {}, &|| false).unwrap().unwrap());
        // The table has one row per state; terrains were drawn per episode, from all three.
        assert_eq!(runs[0].q.len(), 80);
        assert_eq!(runs[0].terrain_index.len(), 4);
        let all: Vec<usize> = runs.iter().flat_map(|r| r.terrain_index.clone()).collect();
        assert!(all.iter().all(|&t| t < 3) && all.iter().any(|&t| t != all[0]), "{all:?}");
        // Through the file: the chosen run's table, played greedily, goes its recorded distance.
        let doc = CampaignDoc::from_json(&crate::report::to_json(&CampaignDoc::new(c.clone(), runs.clone()))).unwrap();
        let (run, learner) = doc.feedback_policy(None).unwrap();
        let g = runs[run].greedy.clone().unwrap();
        assert!(runs.iter().all(|r| r.greedy.as_ref().unwrap().distance <= g.distance));
        let robot = Robot::new(c.robot.clone()).unwrap();
        let mut greedy = crate::policy::Greedy::new(learner);
        let res =
            crate::policy::play(&mut greedy, &robot, &c.terrain, &c.start, &SimOptions::default(), usize::MAX).unwrap();
        assert_eq!((res.outcome.distance, res.outcome.cycles_completed), (g.distance, g.steps));
        assert!(doc.feedback_policy(Some(7)).unwrap_err().to_string().contains("run = 7"));
    }

    #[test]
    fn open_loop_files_do_not_change_and_refuse_bins() {
        let c = small();
        let json = serde_json::to_string(&c).unwrap();
        assert!(!json.contains("policy") && !json.contains("bins") && !json.contains("extra_terrains"), "{json}");
        let run = run_one(&c, 0, &|| {}, &|| false).unwrap().unwrap();
        let json = serde_json::to_string(&run).unwrap();
        assert!(!json.contains("greedy") && !json.contains("terrain_index"), "{json}");
        let mut bad = c.clone();
        bad.learner.bins = default_bins();
        assert!(bad.validate().unwrap_err().to_string().contains("bins = 3 bins is invalid"));
        let mut bad = small_feedback();
        bad.learner.bins[0].edges = vec![0.3, 0.1];
        assert!(bad.validate().unwrap_err().to_string().contains("bins[0].edges[1] = 0.1"));
        assert!(CampaignDoc::new(c, vec![run]).feedback_policy(None).is_err());
    }

    #[test]
    fn a_file_is_read_only_as_far_as_its_digests_vouch() {
        let c = small();
        let runs: Vec<_> = (0..2).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        let text = crate::report::to_json(&CampaignDoc::new(c.clone(), runs));
        let doc = CampaignDoc::read(&text, CampaignUse::Resume).unwrap();
        assert_eq!(doc.config_digest, c.compute_digest());
        // An edited config, with its runs untouched, is refused for every use.
        let edited = text.replacen("\"seed\":0", "\"seed\":5", 1);
        assert_ne!(edited, text);
        for purpose in [CampaignUse::Replay, CampaignUse::Resume] {
            let e = CampaignDoc::read(&edited, purpose).unwrap_err().to_string();
            assert!(e.contains("config_digest"), "{e}");
        }
        // The older tag without a config digest: replayed, never resumed.
        let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
        old["schema"] = CAMPAIGN_SCHEMA_V1.into();
        old.as_object_mut().unwrap().remove("config_digest");
        let old = old.to_string();
        assert!(CampaignDoc::read(&old, CampaignUse::Replay).is_ok());
        let e = CampaignDoc::read(&old, CampaignUse::Resume).unwrap_err().to_string();
        assert!(e.contains(CAMPAIGN_SCHEMA_V1) && e.contains("not resumed"), "{e}");
    }

    #[test]
    fn runs_made_elsewhere_make_the_same_document_and_bad_ones_are_named() {
        let c = small();
        let runs: Vec<_> = (0..3).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        let shuffled = vec![runs[2].clone(), runs[0].clone(), runs[1].clone()];
        let doc = CampaignDoc::from_runs(c.clone(), shuffled).unwrap();
        assert_eq!(doc, CampaignDoc::new(c.clone(), runs.clone()));
        doc.validate().unwrap();
        let twice = CampaignDoc::from_runs(c.clone(), vec![runs[1].clone(), runs[1].clone()]).unwrap_err();
        assert!(twice.to_string().contains("runs[1] = run 1: appears twice"), "{twice}");
        let mut edited = runs[0].clone();
        edited.distance[0] += 1.0;
        let e = CampaignDoc::from_runs(c.clone(), vec![runs[1].clone(), edited]).unwrap_err().to_string();
        assert!(e.contains("runs[1]") && e.contains("digest"), "{e}");
        // The replayed policy is the best run's best episode, or the one asked for.
        let best = doc.summary.as_ref().unwrap().best_run;
        assert_eq!(doc.best_policy(None).unwrap(), (best, &runs[best].best));
        assert_eq!(doc.best_policy(Some(2)).unwrap(), (2, &runs[2].best));
    }
}
