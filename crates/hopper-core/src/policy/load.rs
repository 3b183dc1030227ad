//! The one reader of policy files: it dispatches on the file's schema tag to the kind's own
//! reader, which builds the policy and says where it was recorded.

use serde::Deserialize;

use super::mlp::{MLP_SCHEMA, MLP_SCHEMA_V1, MLP_SCHEMA_V2};
use super::Policy;
use crate::campaign::{
    CampaignDoc, CampaignUse, PolicyKind, CAMPAIGN_SCHEMA, CAMPAIGN_SCHEMA_V1, CAMPAIGN_SCHEMA_V2, CAMPAIGN_SCHEMA_V3,
    CAMPAIGN_SCHEMA_V4,
};
use crate::error::CoreError;
use crate::linear::LINEAR_SCHEMA;
use crate::params::RobotParams;
use crate::sim::Start;
use crate::terrain::Terrain;

/// Where a policy file's policy was recorded: a replay runs there unless told otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The robot it ran on.
    pub robot: RobotParams,
    /// The terrain it ran on.
    pub terrain: Terrain,
    /// The start it ran from.
    pub start: Start,
    /// The distance the file records for it there, m (`None` where the file records none).
    pub distance: Option<f64>,
    /// What training it cost, in simulated episodes, as the file records it (`None` where the
    /// file records none).
    pub training_episodes: Option<u64>,
}

impl Recorded {
    /// A campaign's robot, (first) terrain and start, with the distance the picked policy went.
    pub(super) fn of_campaign(doc: CampaignDoc, distance: Option<f64>) -> Self {
        let c = doc.config;
        let training_episodes = Some((c.runs * c.episodes) as u64);
        Recorded { robot: c.robot, terrain: c.terrain, start: c.start, distance, training_episodes }
    }
}

/// A policy read from a file.
pub struct Loaded {
    /// Its kind: `open_loop`, `feedback`, `linear` or `mlp`.
    pub kind: &'static str,
    /// The policy, ready to play ([`super::play`]).
    pub policy: Box<dyn Policy>,
    /// The campaign run it was taken from (`None` for a file of one policy).
    pub run: Option<usize>,
    /// Where it was recorded.
    pub recorded: Recorded,
}

impl Loaded {
    /// Whether the policy is open-loop ([`Policy::is_open_loop`]): the servo plays only those.
    pub fn is_open_loop(&self) -> bool {
        self.policy.is_open_loop()
    }
}

/// How one kind of policy file is read: the text and the run asked for (`FILE#RUN`).
type Reader = fn(&str, Option<usize>) -> Result<Loaded, CoreError>;

/// Every policy file, by schema tag. A new kind of file adds its line here.
const READERS: &[(&str, Reader)] = &[
    (CAMPAIGN_SCHEMA, campaign),
    (CAMPAIGN_SCHEMA_V4, campaign),
    (CAMPAIGN_SCHEMA_V3, campaign),
    (CAMPAIGN_SCHEMA_V2, campaign),
    (CAMPAIGN_SCHEMA_V1, campaign),
    (LINEAR_SCHEMA, super::linear::read),
    (MLP_SCHEMA, super::mlp::read),
    (MLP_SCHEMA_V2, super::mlp::read),
    (MLP_SCHEMA_V1, super::mlp::read),
];

/// Reads the policy of a policy file's `text`, run `run` of a campaign (`None`: its best run),
/// by the file's `schema` tag: a `hopper.campaign/5` (or older `/4`, `/3`, `/2`, `/1`) file (open-loop or feedback, as
/// its `config.policy` says), a `hopper.linear/3` (or `/2`, `/1`) one or a `hopper.mlp/3` (or `/2`, `/1`) one
/// ([`crate::report::OLDER_SCHEMAS`]). Errors name the field and its value
/// (`schema = "hopper.sweep/1"`, `run = 7`).
pub fn load(text: &str, run: Option<usize>) -> Result<Loaded, CoreError> {
    /// The tag alone; the kind's reader reads the rest.
    #[derive(Deserialize)]
    struct Tag {
        schema: Option<String>,
    }
    let tag: Tag = serde_json::from_str(text).map_err(|e| CoreError::parse("policy file", e))?;
    let schema = tag.schema.unwrap_or_default();
    let current = crate::report::current_schema(&schema);
    match READERS.iter().find(|(s, _)| *s == schema || *s == current) {
        Some((_, read)) => read(text, run),
        None => {
            let known: Vec<&str> = READERS.iter().map(|(s, _)| *s).collect();
            Err(CoreError::invalid(
                "schema",
                format!("{schema:?}"),
                &format!("a policy file is {}", known.join(" or ")),
            ))
        }
    }
}

/// A campaign file, checked as every reader checks one ([`CampaignDoc::read`]: its config's and
/// runs' digests): its best open-loop episode or its learnt feedback table.
fn campaign(text: &str, run: Option<usize>) -> Result<Loaded, CoreError> {
    let doc = CampaignDoc::read(text, CampaignUse::Replay)?;
    match doc.config.policy {
        PolicyKind::OpenLoop => super::open_loop::from_campaign(doc, run),
        PolicyKind::Feedback => super::feedback::from_campaign(doc, run),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{run_one, CampaignConfig};
    use crate::learn::LearnerConfig;
    use crate::linear::{LinearDoc, LinearPolicy, LinearTraining};
    use crate::report::to_json;

    /// The file of a small campaign learning `policy`, written as `hopper optimize` writes it.
    fn campaign_file(policy: PolicyKind) -> (CampaignDoc, String) {
        let learner = LearnerConfig { max_cycles: 6, ..LearnerConfig::default() };
        let c = CampaignConfig::new(RobotParams::default().resolved().unwrap(), Terrain::flat(), learner, 3, 4)
            .with_policy(policy);
        let runs = (0..3).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        let doc = CampaignDoc::new(c, runs);
        let text = to_json(&doc);
        (doc, text)
    }

    #[test]
    fn an_open_loop_campaign_gives_its_best_episode_or_the_run_asked_for() {
        let (doc, text) = campaign_file(PolicyKind::OpenLoop);
        let best = doc.summary.as_ref().unwrap().best_run;
        let l = load(&text, None).unwrap();
        assert_eq!((l.kind, l.run, l.is_open_loop()), ("open_loop", Some(best), true));
        assert_eq!(l.policy.frequencies(), Some(&doc.runs[best].best.policy[..]));
        assert_eq!(l.recorded.distance, Some(doc.runs[best].best.distance));
        assert_eq!((&l.recorded.terrain, &l.recorded.start), (&doc.config.terrain, &doc.config.start));
        let other = (best + 1) % 3;
        let l = load(&text, Some(other)).unwrap();
        assert_eq!(l.policy.frequencies(), Some(&doc.runs[other].best.policy[..]));
        assert!(load(&text, Some(7)).err().unwrap().to_string().contains("run = 7"));
    }

    #[test]
    fn a_feedback_campaign_gives_a_table_that_reads_the_state() {
        let (doc, text) = campaign_file(PolicyKind::Feedback);
        let l = load(&text, Some(1)).unwrap();
        assert_eq!((l.kind, l.run, l.is_open_loop()), ("feedback", Some(1), false));
        assert_eq!(l.policy.max_cycles(), Some(6));
        assert_eq!(l.recorded.distance, doc.runs[1].greedy.as_ref().map(|g| g.distance));
    }

    #[test]
    fn a_linear_file_gives_its_policy_and_refuses_a_run() {
        let policy = LinearPolicy {
            ahead_m: vec![],
            scale: vec![1.0; 7],
            weights: vec![0.0; 7],
            bias: 0.0,
            center_hz: 2.7,
            half_range_hz: 0.5,
        };
        let doc = LinearDoc {
            schema: LINEAR_SCHEMA.into(),
            version: "test".into(),
            robot: RobotParams::default(),
            terrain: Terrain::flat(),
            start: Start::default(),
            max_cycles: 9,
            policy,
            training: LinearTraining { optimiser: "none".into(), episodes: 0, settings: Default::default() },
            replay: crate::score::EpisodeScore {
                distance: 1.5,
                cycles: 9,
                outcome: Some(crate::sim::Status::Completed),
            },
        };
        let text = to_json(&doc);
        let l = load(&text, None).unwrap();
        assert_eq!((l.kind, l.run, l.is_open_loop()), ("linear", None, false));
        assert_eq!((l.policy.max_cycles(), l.recorded.distance), (Some(9), Some(1.5)));
        let e = load(&text, Some(0)).err().unwrap().to_string();
        assert!(e.starts_with("run = 0: ") && e.contains("drop '#0'"), "{e}");
        let e = load(&text.replace("\"weights\":[0.0", "\"weights\":[1e999"), None).err().unwrap().to_string();
        assert!(e.starts_with("linear policy: "), "{e}");
    }

    #[test]
    fn a_file_of_another_schema_is_refused_by_name() {
        let e = load(r#"{"schema": "hopper.sweep/1", "rows": []}"#, None).err().unwrap().to_string();
        assert!(
            e.contains(r#"schema = "hopper.sweep/1""#)
                && e.contains(
                    "hopper.campaign/5 or hopper.campaign/4 or hopper.campaign/3 or hopper.campaign/2 or hopper.campaign/1 or hopper.linear/3 or hopper.mlp/3 or hopper.mlp/2 or hopper.mlp/1"
                ),
            "{e}"
        );
        let e = load(r#"{"rows": []}"#, None).err().unwrap().to_string();
        assert!(e.starts_with(r#"schema = "": "#), "{e}");
        let e = load("[mass]\nmb = 1", None).err().unwrap().to_string();
        assert!(e.starts_with("policy file: "), "{e}");
    }
}
