//! A campaign's document: its runs, their summary, and the one way a campaign file is read.

use serde::{Deserialize, Serialize};

use super::{digest_in, digest_of, in_revision, select_run, CampaignConfig, PolicyKind};
use crate::error::CoreError;
use crate::learn::feedback::FeedbackLearner;
use crate::score::EpisodeScore;
use crate::sim::Status;

/// Schema tag of a campaign document: its `config` carries a digest (`config_digest`), as each
/// run does, and its keys are [`RENAMED_KEYS`]' new names.
pub const CAMPAIGN_SCHEMA: &str = "hopper.campaign/5";

/// Schema tag of the campaign documents with the runs' leg cycles under `cycles` but the
/// learner's `max_steps` and the greedy play's `steps` ([`RENAMED_KEYS`]): read, resumed and
/// written back with their keys and digests as they were.
pub const CAMPAIGN_SCHEMA_V4: &str = "hopper.campaign/4";

/// Schema tag of the campaign documents with the terrain's `edge` but the leg cycles still
/// `steps` ([`RENAMED_KEYS`]): read, resumed and written back with their keys and digests as
/// they were.
pub const CAMPAIGN_SCHEMA_V3: &str = "hopper.campaign/3";

/// Schema tag of the campaign documents of hoppers before [`RENAMED_KEYS`]: read, resumed and
/// written back with their keys and digests as they were.
pub const CAMPAIGN_SCHEMA_V2: &str = "hopper.campaign/2";

/// Schema tag of the campaign documents of older hoppers, whose `config` has no digest: they
/// are read to replay a policy, never resumed ([`CampaignUse`]).
pub const CAMPAIGN_SCHEMA_V1: &str = "hopper.campaign/1";

/// Every campaign schema tag this hopper reads, the newest first.
pub const CAMPAIGN_SCHEMAS: [&str; 5] =
    [CAMPAIGN_SCHEMA, CAMPAIGN_SCHEMA_V4, CAMPAIGN_SCHEMA_V3, CAMPAIGN_SCHEMA_V2, CAMPAIGN_SCHEMA_V1];

/// The keys renamed since revision 2, (new, old, the revision that renamed it, the object it
/// was renamed in: `""` anywhere, else only inside the objects under that key): files of an
/// older revision have the old names (read by serde aliases), and their digests are over them.
pub const RENAMED_KEYS: [(&str, &str, u32, &str); 6] = [
    ("edge", "step", 3, ""),
    ("cycles", "steps", 4, ""),
    ("cycles_mean", "steps_mean", 4, ""),
    ("cycles_max", "steps_max", 4, ""),
    ("max_cycles", "max_steps", 5, ""),
    ("cycles", "steps", 5, "greedy"),
];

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

/// The best episode of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestEpisode {
    /// 0-based episode index.
    pub episode: usize,
    /// Distance travelled, m.
    pub distance: f64,
    /// Leg cycles completed (`steps` in files before `hopper.campaign/4`, still read).
    #[serde(alias = "steps")]
    pub cycles: usize,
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
    /// Leg cycles completed in every episode (`steps` before `hopper.campaign/4`, still read).
    #[serde(alias = "steps")]
    pub cycles: Vec<usize>,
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
    pub greedy: Option<EpisodeScore>,
    /// SHA-256 of the run's canonical bytes ([`RunResult::compute_digest`]), in hex: a resumed
    /// campaign keeps only runs whose bytes are as written.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub digest: String,
}

impl RunResult {
    /// SHA-256 of the run's compact JSON without its digest, in lowercase hex.
    pub fn compute_digest(&self) -> String {
        digest_of(&RunResult { digest: String::new(), ..self.clone() })
    }

    /// The run's digest as a file of revision `schema` has it (over that revision's keys).
    fn digest_in(&self, schema: &str) -> String {
        digest_in(&RunResult { digest: String::new(), ..self.clone() }, schema)
    }

    /// Checks that the run belongs to `config` and is as written: index below `runs`, one
    /// entry per episode, Q of `max_cycles` × actions, the best episode among the episodes, and
    /// the digest of its bytes. Errors name `runs[position]`.
    pub fn validate(&self, config: &CampaignConfig, position: usize) -> Result<(), CoreError> {
        self.validate_in(config, position, CAMPAIGN_SCHEMA)
    }

    /// [`RunResult::validate`] for a run of a file of revision `schema`, whose digest is over
    /// that revision's keys.
    fn validate_in(&self, config: &CampaignConfig, position: usize, schema: &str) -> Result<(), CoreError> {
        let field = format!("runs[{position}]");
        let bad = |value: String, why: &str| Err(CoreError::invalid(&field, value, why));
        let n = config.episodes;
        if self.run >= config.runs {
            return bad(
                format!("run {}", self.run),
                &format!("is not below seeds = {} (the number of runs)", config.runs),
            );
        }
        let lengths = [self.distance.len(), self.cycles.len(), self.outcome.len(), self.actions.len()];
        if lengths.iter().any(|&l| l != n) {
            return bad(
                format!("run {} with {lengths:?} distance/cycles/outcome/actions entries", self.run),
                &format!("needs episodes = {n} of each"),
            );
        }
        let actions = config.learner.actions_hz.len();
        let rows_ok = !config.policy.is_open_loop() || self.q.len() == config.learner.max_cycles;
        if !rows_ok || self.q.iter().any(|row| row.len() != actions) {
            return bad(
                format!("run {}", self.run),
                &format!(
                    "needs Q rows of {actions} actions (open-loop: max_cycles = {} rows)",
                    config.learner.max_cycles
                ),
            );
        }
        let b = &self.best;
        if b.episode >= n || self.distance[b.episode] != b.distance || self.cycles[b.episode] != b.cycles {
            return bad(format!("run {}", self.run), "its best episode is not one of its episodes");
        }
        if self.digest.is_empty() {
            return bad(format!("run {}", self.run), "has no digest (written by an older hopper?)");
        }
        if self.digest != self.digest_in(schema) {
            return bad(format!("run {}", self.run), "its bytes do not match its digest (edited or corrupted)");
        }
        Ok(())
    }
}

/// Per-episode statistics over the runs: what Figs. 5 and 8 plot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mean and max distance per episode, m.
    pub distance_mean: Vec<f64>,
    /// See `distance_mean`.
    pub distance_max: Vec<f64>,
    /// Mean and max leg cycles per episode (`steps_mean`, `steps_max` before
    /// `hopper.campaign/4`, still read).
    #[serde(alias = "steps_mean")]
    pub cycles_mean: Vec<f64>,
    /// See `cycles_mean`.
    #[serde(alias = "steps_max")]
    pub cycles_max: Vec<usize>,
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
        Self::from_runs_in(config, runs, CAMPAIGN_SCHEMA)
    }

    /// [`CampaignDoc::from_runs`] for runs of a file of revision `schema`: each checked by its
    /// digest over that revision's keys, then given its digest over the current ones.
    fn from_runs_in(config: CampaignConfig, mut runs: Vec<RunResult>, schema: &str) -> Result<Self, CoreError> {
        let mut seen = std::collections::BTreeSet::new();
        for (i, run) in runs.iter_mut().enumerate() {
            run.validate_in(&config, i, schema)?;
            run.digest = run.compute_digest();
            if !seen.insert(run.run) {
                return Err(CoreError::invalid(&format!("runs[{i}]"), format!("run {}", run.run), "appears twice"));
            }
        }
        Ok(CampaignDoc::new(config, runs))
    }

    /// The document as hopper writes it: compact JSON, its keys as its revision names them (a
    /// file of an older revision is written back in its own bytes).
    pub fn to_json(&self) -> String {
        in_revision(crate::report::to_json(self), &self.schema)
    }

    /// The document at the current revision ([`CAMPAIGN_SCHEMA`]): an older file's runs, once
    /// checked by their digests over the older keys ([`CampaignDoc::read`]), with their digests
    /// over the current keys, and the config's digest; what a resumed campaign continues.
    pub fn upgraded(self) -> Self {
        let runs = self
            .runs
            .into_iter()
            .map(|mut r| {
                r.digest = r.compute_digest();
                r
            })
            .collect();
        CampaignDoc::new(self.config, runs)
    }

    /// Parses a campaign document of any schema this hopper reads ([`CAMPAIGN_SCHEMAS`]),
    /// without checking it: readers use [`CampaignDoc::read`].
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let doc: CampaignDoc = serde_json::from_str(text).map_err(|e| CoreError::parse("campaign", e))?;
        if !CAMPAIGN_SCHEMAS.contains(&doc.schema.as_str()) {
            return Err(CoreError::invalid(
                "schema",
                &doc.schema,
                &format!("expected {CAMPAIGN_SCHEMA} (or an older {CAMPAIGN_SCHEMA_V2} or {CAMPAIGN_SCHEMA_V1})"),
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
        if self.schema != CAMPAIGN_SCHEMA_V1 || !self.config_digest.is_empty() {
            if self.config_digest.is_empty() {
                return Err(CoreError::invalid(
                    "config_digest",
                    "missing",
                    &format!("a {} file carries one", self.schema),
                ));
            }
            if self.config_digest != digest_in(&self.config, &self.schema) {
                return Err(CoreError::invalid(
                    "config",
                    "as written",
                    "its bytes do not match config_digest (edited or corrupted)",
                ));
            }
        }
        self.config.validate()?;
        let rebuilt = CampaignDoc::from_runs_in(self.config.clone(), self.runs.clone(), &self.schema)?;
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

/// Per-episode mean and max over runs; `None` without runs.
pub fn summarize(runs: &[RunResult], episodes: usize) -> Option<Summary> {
    let first = runs.first()?;
    let n = runs.len() as f64;
    let col = |e: usize| runs.iter().map(move |r| (r.distance[e], r.cycles[e]));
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
        cycles_mean: (0..episodes).map(|e| col(e).map(|c| c.1 as f64).sum::<f64>() / n).collect(),
        cycles_max: (0..episodes).map(|e| col(e).map(|c| c.1).max().unwrap_or(0)).collect(),
        best_run,
        best: best.clone(),
    })
}
