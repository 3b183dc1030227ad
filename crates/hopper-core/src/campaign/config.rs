//! A campaign's configuration: everything that determines its result, and its checks.

use serde::{Deserialize, Serialize};

use super::digest_of;
use crate::distribution::RobotDistribution;
use crate::error::{CoreError, LearnError};
use crate::learn::feedback::{default_bins, Discretiser};
use crate::learn::LearnerConfig;
use crate::params::RobotParams;
use crate::sim::{simulate, Robot, SimOptions, Start};
use crate::terrain::Terrain;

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
                return Err(CoreError::Learn(LearnError::Config {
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
            self.learner.max_cycles as f64 / slowest,
            &format!(
                "max_cycles = {} at the slowest action, {} Hz",
                self.learner.max_cycles,
                crate::error::num(slowest)
            ),
        )?;
        if self.policy == PolicyKind::Feedback {
            let states = Discretiser::new(&self.learner.bins)?.n_states() as f64;
            let values = states * self.learner.actions_hz.len() as f64 * self.runs as f64;
            crate::limits::check_memory("feedback Q tables", values, "Q values", crate::limits::Q_VALUE_BYTES)?;
        }
        let episodes = self.runs as f64 * self.episodes as f64;
        crate::limits::check_memory(
            "campaign",
            episodes,
            "episodes",
            crate::limits::episode_bytes(self.learner.max_cycles),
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
