//! The generalisation benchmark (`hopper study generalization`, docs/generalization.md):
//! policies trained once and run on terrains and starts they never saw.
//!
//! This module holds the protocol's pieces — its terrains, the scoring of one episode, the
//! statistics per obstacle-height bin, each method's share of the controller — and the
//! `hopper.generalization/5` document; the study itself (plan, tasks, assembly) is in
//! [`study`], the model-predictive controller is the policy [`crate::policy::ModelPredictive`].
//! The caller schedules the tasks (the shells on hopper-host's pool); every piece is a pure
//! function of its inputs, so the document does not depend on how.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;
use crate::score::EpisodeScore;
use crate::sim::Start;
use crate::terrain::{RandomKind, RandomTerrain, Terrain};

pub mod study;
pub use study::{EvalTask, Evaluation, Plan, Played, PolicyFile, Study, TrainTask, Trained, Training, BUILT_IN_KEYS};

/// Schema tag of a generalisation-benchmark document.
pub const GENERALIZATION_SCHEMA: &str = "hopper.generalization/5";

/// Schema tag of the generalisation documents before the leg cycles were named so (`max_steps`,
/// `steps`, `median_steps`, `mean_steps`): read (`--reuse`) by their keys' aliases, checked by
/// their digest over their own bytes.
pub const GENERALIZATION_SCHEMA_V4: &str = "hopper.generalization/4";

/// Step heights of the paper's Fig. 7 course the benchmark plays every method on, m: three
/// up-steps of each at 0.6, 1.2 and 1.8 m ([`Terrain::three_steps`]).
pub const COURSE_HEIGHTS_M: [f64; 4] = [0.03, 0.05, 0.07, 0.09];

/// The fixed protocol; the defaults are the issue's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// Training terrains: generator seeds `[A, B]`, both included (default 0–99).
    pub train_seeds: [u64; 2],
    /// Test terrains: generator seeds `[A, B]`, never trained on (default 1000–1099).
    pub test_seeds: [u64; 2],
    /// Largest obstacle of the terrain set, m: seed `s` gets `mixed` obstacles up to
    /// `(s mod 5 + 1) / 5 × max_height`, so every 1 cm bin up to 5 cm is populated (default 0.05).
    pub max_height: f64,
    /// Motor cycles per episode (default 50; `max_steps` before `hopper.generalization/5` and
    /// `hopper.robustness/2`, still read).
    #[serde(alias = "max_steps")]
    pub max_cycles: usize,
    /// Start of every terrain episode (default y0 = 0.03 m at rest).
    pub start: Start,
    /// The perturbed starts on flat ground: every `y0` (m) with every `xdot0` (m/s), `y0`
    /// outermost (default {0.02, 0.03, 0.04, 0.05} × {0, 0.1, 0.2}).
    pub start_y0: Vec<f64>,
    /// See `start_y0`.
    pub start_xdot0: Vec<f64>,
    /// Learning runs of the flat-trained open-loop learner and of the feedback learner (10).
    pub runs: usize,
    /// Episodes per open-loop run, flat-trained and re-trained alike (the paper: 100).
    pub episodes: usize,
    /// Episodes per feedback run (default 2000).
    pub feedback_episodes: usize,
    /// How many test terrains (the first ones) get a re-trained open-loop run (default: all).
    pub retrain_terrains: usize,
    /// Campaign seed of every learner (default 0).
    pub seed: u64,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            train_seeds: [0, 99],
            test_seeds: [1000, 1099],
            max_height: 0.05,
            max_cycles: 50,
            start: Start::default(),
            start_y0: vec![0.02, 0.03, 0.04, 0.05],
            start_xdot0: vec![0.0, 0.1, 0.2],
            runs: 10,
            episodes: 100,
            feedback_episodes: 2000,
            retrain_terrains: 100,
            seed: 0,
        }
    }
}

impl Protocol {
    /// Checks the protocol; errors name the field (`test_seeds`, `runs`).
    pub fn validate(&self) -> Result<(), CoreError> {
        for (field, [a, b]) in [("train_seeds", self.train_seeds), ("test_seeds", self.test_seeds)] {
            if b < a {
                return Err(CoreError::invalid(field, format!("{a}:{b}"), "the last seed is below the first"));
            }
            if b - a >= 10_000 {
                return Err(CoreError::invalid(field, format!("{a}:{b}"), "at most 10000 terrains"));
            }
        }
        let ([ta, tb], [sa, sb]) = (self.train_seeds, self.test_seeds);
        if sa <= tb && ta <= sb {
            return Err(CoreError::invalid(
                "test_seeds",
                format!("{sa}:{sb}"),
                &format!("must not overlap the training seeds {ta}:{tb} (test terrains are never trained on)"),
            ));
        }
        crate::error::check(
            "max_height",
            self.max_height,
            self.max_height > 0.0 && self.max_height <= 0.2,
            "must be in (0, 0.2] m",
        )?;
        for (field, n, hi) in [
            ("max_cycles", self.max_cycles, 100_000),
            ("runs", self.runs, 1_000_000),
            ("episodes", self.episodes, 1_000_000),
            ("feedback_episodes", self.feedback_episodes, 1_000_000),
        ] {
            if n == 0 || n > hi {
                return Err(CoreError::invalid(field, n, &format!("must be in 1..={hi}")));
            }
        }
        if self.start_y0.is_empty() || self.start_xdot0.is_empty() {
            return Err(CoreError::invalid("start_y0", "[]", "needs at least one y0 and one xdot0"));
        }
        for &(y0, xdot0) in &self.starts() {
            Start { y0, xdot0 }.validate()?;
        }
        self.start.validate()
    }

    /// The protocol's terrain of generator seed `seed`.
    pub fn terrain(&self, seed: u64) -> Result<Terrain, CoreError> {
        let cap = self.max_height * (seed % 5 + 1) as f64 / 5.0;
        RandomTerrain { kind: RandomKind::Mixed, max_height: cap, ..RandomTerrain::default() }.generate(seed)
    }

    /// The training terrains, in seed order.
    pub fn train_terrains(&self) -> Result<Vec<Terrain>, CoreError> {
        (self.train_seeds[0]..=self.train_seeds[1]).map(|s| self.terrain(s)).collect()
    }

    /// The test terrains, in seed order.
    pub fn test_terrains(&self) -> Result<Vec<Terrain>, CoreError> {
        (self.test_seeds[0]..=self.test_seeds[1]).map(|s| self.terrain(s)).collect()
    }

    /// The perturbed starts `(y0, xdot0)`, `y0` outermost.
    pub fn starts(&self) -> Vec<(f64, f64)> {
        self.start_y0.iter().flat_map(|&y| self.start_xdot0.iter().map(move |&x| (y, x))).collect()
    }
}

/// A test terrain: its seed, largest single level change and last edge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestTerrain {
    /// Generator seed.
    pub seed: u64,
    /// Largest single level change, m (the height bin it falls in).
    pub largest_obstacle_m: f64,
    /// Position of the last edge, m: a hip past it has crossed every obstacle.
    pub last_edge_m: f64,
}

impl TestTerrain {
    /// The record of `terrain`, generated from `seed`.
    pub fn of(seed: u64, terrain: &Terrain) -> Self {
        let mut level = 0.0f64;
        let mut largest = 0.0f64;
        for s in &terrain.edges {
            largest = largest.max((s.height - level).abs());
            level = s.height;
        }
        let last_edge_m = terrain.edges.iter().map(|s| s.x).fold(0.0, f64::max);
        TestTerrain { seed, largest_obstacle_m: largest, last_edge_m }
    }
}

/// Statistics over episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Episodes.
    pub n: usize,
    /// Median leg cycles (the mean of the middle two for an even count; `median_steps` before
    /// `hopper.generalization/5`, still read).
    #[serde(alias = "median_steps")]
    pub median_cycles: f64,
    /// Mean leg cycles (`mean_steps` before `hopper.generalization/5`, still read).
    #[serde(alias = "mean_steps")]
    pub mean_cycles: f64,
    /// Share of terrains whose last edge the hip passed (absent for flat ground).
    pub all_crossed: Option<f64>,
    /// Mean distance, m.
    pub mean_distance: f64,
}

impl Stats {
    /// Statistics of `scores`; with `last_edges` (m, one per score), the share that crossed
    /// them. `None` for no scores.
    pub fn of(scores: &[&EpisodeScore], last_edges: Option<&[f64]>) -> Option<Self> {
        if scores.is_empty() {
            return None;
        }
        let n = scores.len();
        let mut cycles: Vec<usize> = scores.iter().map(|s| s.cycles).collect();
        cycles.sort_unstable();
        let median_cycles =
            if n % 2 == 1 { cycles[n / 2] as f64 } else { (cycles[n / 2 - 1] + cycles[n / 2]) as f64 / 2.0 };
        let all_crossed =
            last_edges.map(|edges| scores.iter().zip(edges).filter(|(s, &e)| s.distance > e).count() as f64 / n as f64);
        Some(Stats {
            n,
            median_cycles,
            mean_cycles: cycles.iter().sum::<usize>() as f64 / n as f64,
            all_crossed,
            mean_distance: scores.iter().map(|s| s.distance).sum::<f64>() / n as f64,
        })
    }
}

/// The height bins of the test terrains' largest obstacle: label (cm) and `[lo, hi)` in m. The
/// last pools every terrain up to 3 cm, the goal's range. The upper ends carry 0.1 mm (the
/// generator's rounding) so a 5 cm or 3 cm obstacle falls in its bin.
pub const HEIGHT_BINS: [(&str, f64, f64); 6] = [
    ("0–1", 0.0, 0.01),
    ("1–2", 0.01, 0.02),
    ("2–3", 0.02, 0.03),
    ("3–4", 0.03, 0.04),
    ("4–5", 0.04, 0.0501),
    ("0–3", 0.0, 0.0301),
];

/// The statistics of one height bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BinStats {
    /// The bin, cm (`0–3` pools the first three).
    pub cm: String,
    /// Lower end, m (included).
    pub lo_m: f64,
    /// Upper end, m (excluded).
    pub hi_m: f64,
    /// The episodes of the test terrains in the bin.
    #[serde(flatten)]
    pub stats: Stats,
}

/// One method's episode on the Fig. 7 course of one step height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CourseScore {
    /// Height of each of the three up-steps, m.
    pub height_m: f64,
    /// The episode's distance and leg cycles (of `max_cycles`).
    #[serde(flatten)]
    pub score: EpisodeScore,
    /// Whether the hip ended past the last up-step's edge (1.8 m): all three cleared.
    pub cleared: bool,
}

impl CourseScore {
    /// The record of `score` on the course of `height_m` whose last edge is at `last_edge_m`.
    pub fn new(height_m: f64, score: EpisodeScore, last_edge_m: f64) -> Self {
        let cleared = score.distance > last_edge_m;
        CourseScore { height_m, score, cleared }
    }
}

/// Mean leg cycles and mean distance as fractions of the controller's over the same episodes
/// (`None` where the controller's mean is 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Share {
    /// Mean leg cycles ÷ the controller's (`steps` before `hopper.generalization/5`, still read).
    #[serde(alias = "steps")]
    pub cycles: Option<f64>,
    /// Mean distance ÷ the controller's.
    pub distance: Option<f64>,
}

impl Share {
    /// The share of `mine` in `theirs` (the same episodes, in the same order); `None` for no
    /// episodes.
    fn of(mine: &[(usize, f64)], theirs: &[(usize, f64)]) -> Option<Self> {
        if mine.is_empty() || mine.len() != theirs.len() {
            return None;
        }
        let sum = |v: &[(usize, f64)]| v.iter().fold((0.0, 0.0), |(s, d), &(n, x)| (s + n as f64, d + x));
        let ((s, d), (cs, cd)) = (sum(mine), sum(theirs));
        let ratio = |a: f64, b: f64| (b != 0.0).then(|| a / b);
        Some(Share { cycles: ratio(s, cs), distance: ratio(d, cd) })
    }
}

/// A share of one height bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BinShare {
    /// The bin, cm, as in [`BinStats::cm`].
    pub cm: String,
    /// The share over the bin's test terrains the method played.
    #[serde(flatten)]
    pub share: Share,
}

/// A method as a share of the model-predictive controller: per height bin (over the test
/// terrains the method played, against the controller on the same terrains), over the
/// perturbed starts and over the Fig. 7 course's heights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerShare {
    /// Per height bin, as in [`Method::bins`].
    pub bins: Vec<BinShare>,
    /// Over the perturbed starts (absent where the method has none).
    pub starts: Option<Share>,
    /// Over the course's heights.
    pub course: Option<Share>,
}

impl ControllerShare {
    /// The share of `m` in the controller's row `c` over `terrains` (the test terrains).
    pub fn of(m: &Method, c: &Method, terrains: &[TestTerrain]) -> Self {
        let pair = |s: &EpisodeScore| (s.cycles, s.distance);
        let bins = HEIGHT_BINS
            .iter()
            .filter_map(|&(cm, lo, hi)| {
                let (mine, theirs): (Vec<_>, Vec<_>) = m
                    .test
                    .iter()
                    .zip(&c.test)
                    .zip(terrains)
                    .filter(|(_, t)| lo <= t.largest_obstacle_m && t.largest_obstacle_m < hi)
                    .map(|((a, b), _)| (pair(a), pair(b)))
                    .unzip();
                Share::of(&mine, &theirs).map(|share| BinShare { cm: cm.into(), share })
            })
            .collect();
        let starts = m.starts.as_ref().zip(c.starts.as_ref()).and_then(|(a, b)| {
            Share::of(&a.iter().map(pair).collect::<Vec<_>>(), &b.iter().map(pair).collect::<Vec<_>>())
        });
        let course = |r: &Method| r.course.iter().map(|s| (s.score.cycles, s.score.distance)).collect::<Vec<_>>();
        ControllerShare { bins, starts, course: Share::of(&course(m), &course(c)) }
    }
}

/// One method of the benchmark and its results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Method {
    /// Short name (`fixed`, `open_loop_flat`, `open_loop_retrained`, `feedback`,
    /// `model_predictive`, or a policy file's row name).
    pub key: String,
    /// The name in tables and figures.
    pub name: String,
    /// Training cost in simulated episodes (the controller: 0, it simulates at run time; a
    /// policy file: what it records, 0 where it records none).
    pub training_episodes: u64,
    /// SHA-256 of a policy file's text, in hex (absent for the methods the study trains).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_digest: Option<String>,
    /// One score per test terrain (the re-trained method: the first `retrain_terrains`).
    pub test: Vec<EpisodeScore>,
    /// One score per perturbed start (absent for the re-trained method).
    pub starts: Option<Vec<EpisodeScore>>,
    /// One episode per height of the Fig. 7 course (the re-trained method: re-trained on each).
    pub course: Vec<CourseScore>,
    /// Statistics per height bin (bins with no terrain left out).
    pub bins: Vec<BinStats>,
    /// Statistics over the perturbed starts.
    pub start_stats: Option<Stats>,
    /// Share of the model-predictive controller (absent for the controller and without it).
    pub share_of_controller: Option<ControllerShare>,
    /// What its decisions cost, for a policy that simulates to decide (the controller, and a
    /// shielded policy file's row).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_work: Option<MethodWork>,
    /// The controller's settings where a policy file's row played under its shield
    /// ([`crate::policy::Shielded`]; absent: the file alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<crate::policy::MpcSettings>,
}

/// The work a method spent deciding over all its episodes, in work units (they do not depend
/// on the machine or `--jobs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodWork {
    /// Decisions taken (one per cycle played).
    pub decisions: u64,
    /// Motor cycles simulated in lookahead.
    pub cycles_simulated: u64,
    /// RHS evaluations of those cycles.
    pub rhs_evals: u64,
    /// Cycles simulated a decision.
    pub cycles_per_decision: f64,
    /// RHS evaluations a decision.
    pub rhs_evals_per_decision: f64,
}

impl MethodWork {
    /// The work of `decisions` decisions that cost `work` in all.
    pub fn new(decisions: u64, work: crate::policy::DecisionWork) -> Self {
        let per = |x: u64| if decisions > 0 { x as f64 / decisions as f64 } else { 0.0 };
        MethodWork {
            decisions,
            cycles_simulated: work.cycles_simulated,
            rhs_evals: work.rhs_evals,
            cycles_per_decision: per(work.cycles_simulated),
            rhs_evals_per_decision: per(work.rhs_evals),
        }
    }
}

impl Method {
    /// A method's record with its statistics over `terrains` (the test terrains, in order).
    pub fn new(
        key: &str,
        name: String,
        training_episodes: u64,
        test: Vec<EpisodeScore>,
        starts: Option<Vec<EpisodeScore>>,
        terrains: &[TestTerrain],
    ) -> Self {
        let bins = HEIGHT_BINS
            .iter()
            .filter_map(|&(cm, lo, hi)| {
                let (scores, edges): (Vec<&EpisodeScore>, Vec<f64>) = test
                    .iter()
                    .zip(terrains)
                    .filter(|(_, t)| lo <= t.largest_obstacle_m && t.largest_obstacle_m < hi)
                    .map(|(s, t)| (s, t.last_edge_m))
                    .unzip();
                let stats = Stats::of(&scores, Some(&edges))?;
                Some(BinStats { cm: cm.into(), lo_m: lo, hi_m: hi, stats })
            })
            .collect();
        let start_stats = starts.as_ref().and_then(|s| Stats::of(&s.iter().collect::<Vec<_>>(), None));
        Method {
            key: key.into(),
            name,
            training_episodes,
            policy_digest: None,
            test,
            starts,
            course: vec![],
            bins,
            start_stats,
            share_of_controller: None,
            decision_work: None,
            shield: None,
        }
    }

    /// The statistics of bin `cm`.
    pub fn bin(&self, cm: &str) -> Option<&Stats> {
        self.bins.iter().find(|b| b.cm == cm).map(|b| &b.stats)
    }
}

/// The `hopper.generalization/5` document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneralizationDoc {
    /// Always [`GENERALIZATION_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The protocol.
    pub protocol: Protocol,
    /// The robot.
    pub robot: crate::params::RobotParams,
    /// The feedback learner's configuration (its bins included).
    pub feedback_learner: crate::learn::LearnerConfig,
    /// The model-predictive controller's settings (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<crate::policy::MpcSettings>,
    /// Step heights of the Fig. 7 course every method plays, m.
    pub course_heights_m: Vec<f64>,
    /// The test terrains, in seed order.
    pub test_terrains: Vec<TestTerrain>,
    /// The methods, in table order.
    pub methods: Vec<Method>,
    /// SHA-256 of the document's compact JSON with this field empty, in hex: what `--reuse`
    /// checks before it copies a row.
    pub digest: String,
}

impl GeneralizationDoc {
    /// The document of `methods`, its digest filled in; each method's share of the
    /// `model_predictive` one is filled in when it is among them.
    pub fn new(
        protocol: Protocol,
        robot: crate::params::RobotParams,
        feedback_learner: crate::learn::LearnerConfig,
        controller: Option<crate::policy::MpcSettings>,
        course_heights_m: Vec<f64>,
        test_terrains: Vec<TestTerrain>,
        mut methods: Vec<Method>,
    ) -> Self {
        if let Some(c) = methods.iter().find(|m| m.key == "model_predictive").cloned() {
            for m in methods.iter_mut().filter(|m| m.key != "model_predictive") {
                m.share_of_controller = Some(ControllerShare::of(m, &c, &test_terrains));
            }
        }
        let mut doc = GeneralizationDoc {
            schema: GENERALIZATION_SCHEMA.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            protocol,
            robot,
            feedback_learner,
            controller,
            course_heights_m,
            test_terrains,
            methods,
            digest: String::new(),
        };
        doc.digest = doc.compute_digest();
        doc
    }

    /// SHA-256 of the document's compact JSON with an empty `digest`, in hex.
    pub fn compute_digest(&self) -> String {
        crate::report::sha256_hex(
            crate::report::to_json(&GeneralizationDoc { digest: String::new(), ..self.clone() }).as_bytes(),
        )
    }

    /// Reads a document written by [`GeneralizationDoc::new`] (or by a hopper of
    /// [`GENERALIZATION_SCHEMA_V4`], its older keys read as the new ones), refusing another schema
    /// (older ones: they carry no digest) and one whose content does not match its digest. A
    /// `/4` file's digest is over its own bytes as written (with the digest empty): its keys
    /// are not this revision's.
    pub fn read(text: &str) -> Result<Self, CoreError> {
        #[derive(Deserialize)]
        struct Tag {
            schema: Option<String>,
        }
        let tag: Tag = serde_json::from_str(text).map_err(|e| CoreError::parse("generalization document", e))?;
        let schema = tag.schema.unwrap_or_default();
        if schema != GENERALIZATION_SCHEMA && schema != GENERALIZATION_SCHEMA_V4 {
            return Err(CoreError::invalid(
                "schema",
                format!("{schema:?}"),
                &format!("expected {GENERALIZATION_SCHEMA} or {GENERALIZATION_SCHEMA_V4}"),
            ));
        }
        let doc: GeneralizationDoc =
            serde_json::from_str(text).map_err(|e| CoreError::parse("generalization document", e))?;
        let content = if schema == GENERALIZATION_SCHEMA { doc.compute_digest() } else { digest_as_written(text) };
        if doc.digest != content {
            return Err(CoreError::invalid(
                "digest",
                &doc.digest,
                "does not match the document's content (it was edited after it was written)",
            ));
        }
        Ok(doc)
    }
}

/// SHA-256 of a document's text as written, its last `"digest"` emptied: the digest
/// [`GeneralizationDoc::compute_digest`] gave it when its writer's keys were the file's.
fn digest_as_written(text: &str) -> String {
    let key = "\"digest\":\"";
    let emptied = match text.rfind(key) {
        Some(i) => {
            let value = i + key.len();
            let end = text[value..].find('"').map_or(text.len(), |j| value + j);
            format!("{}{}", &text[..value], &text[end..])
        }
        None => text.to_string(),
    };
    crate::report::sha256_hex(emptied.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::terrain::Edge;

    #[test]
    fn stats_take_medians_means_and_crossings() {
        let s = |cycles, distance| EpisodeScore { distance, cycles, outcome: None };
        let scores = [s(3, 1.0), s(50, 4.0), s(10, 2.0), s(7, 0.5)];
        let refs: Vec<&EpisodeScore> = scores.iter().collect();
        let st = Stats::of(&refs, Some(&[0.8, 3.5, 2.5, 0.4])).unwrap();
        assert_eq!((st.n, st.median_cycles, st.mean_cycles), (4, 8.5, 17.5));
        assert_eq!(st.all_crossed, Some(0.75));
        assert_eq!(st.mean_distance, 1.875);
        assert_eq!(Stats::of(&refs[..3], None).unwrap().median_cycles, 10.0);
        assert!(Stats::of(&[], None).is_none());
    }

    #[test]
    fn test_terrains_record_their_largest_change_and_bins_sort_them() {
        let t = Terrain::new(
            "t",
            vec![Edge { x: 0.5, height: 0.01 }, Edge { x: 1.0, height: -0.015 }, Edge { x: 1.4, height: 0.0 }],
        )
        .unwrap();
        let rec = TestTerrain::of(7, &t);
        assert!((rec.largest_obstacle_m - 0.025).abs() < 1e-15 && rec.last_edge_m == 1.4, "{rec:?}");
        let terrains = [rec, TestTerrain { seed: 8, largest_obstacle_m: 0.05, last_edge_m: 3.0 }];
        let m = Method::new(
            "x",
            "x".into(),
            0,
            vec![
                EpisodeScore { distance: 2.0, cycles: 4, outcome: None },
                EpisodeScore { distance: 1.0, cycles: 9, outcome: None },
            ],
            None,
            &terrains,
        );
        let cms: Vec<&str> = m.bins.iter().map(|b| b.cm.as_str()).collect();
        assert_eq!(cms, ["2–3", "4–5", "0–3"]);
        assert_eq!(m.bin("2–3").unwrap().all_crossed, Some(1.0));
        assert_eq!(m.bin("4–5").unwrap().all_crossed, Some(0.0));
    }

    #[test]
    fn shares_of_the_controller_divide_means_over_the_same_episodes() {
        let terrains = [
            TestTerrain { seed: 0, largest_obstacle_m: 0.005, last_edge_m: 1.0 },
            TestTerrain { seed: 1, largest_obstacle_m: 0.035, last_edge_m: 1.0 },
        ];
        let method = |key: &str, test: &[(usize, f64)], course: (usize, f64)| {
            let s: Vec<EpisodeScore> =
                test.iter().map(|&(cycles, distance)| EpisodeScore { distance, cycles, outcome: None }).collect();
            let mut m = Method::new(key, key.into(), 0, s.clone(), Some(s[..1].to_vec()), &terrains);
            m.course =
                vec![CourseScore::new(0.05, EpisodeScore { distance: course.1, cycles: course.0, outcome: None }, 1.8)];
            m
        };
        let mut retrained = method("open_loop_retrained", &[(5, 0.5)], (8, 1.9));
        retrained.starts = None;
        let doc = GeneralizationDoc::new(
            Protocol::default(),
            RobotParams::default(),
            crate::learn::LearnerConfig::default(),
            None,
            COURSE_HEIGHTS_M[1..2].to_vec(),
            terrains.to_vec(),
            vec![
                method("fixed", &[(10, 1.0), (6, 3.0)], (5, 1.0)),
                retrained,
                method("model_predictive", &[(40, 8.0), (30, 2.0)], (20, 4.0)),
            ],
        );
        let share = doc.methods[0].share_of_controller.as_ref().unwrap();
        let bin = |s: &ControllerShare, cm: &str| s.bins.iter().find(|b| b.cm == cm).map(|b| b.share.clone());
        assert_eq!(bin(share, "0–1"), Some(Share { cycles: Some(0.25), distance: Some(0.125) }));
        assert_eq!(bin(share, "3–4"), Some(Share { cycles: Some(0.2), distance: Some(1.5) }));
        assert_eq!(bin(share, "1–2"), None);
        assert_eq!(share.starts, Some(Share { cycles: Some(0.25), distance: Some(0.125) }));
        assert_eq!(share.course, Some(Share { cycles: Some(0.25), distance: Some(0.25) }));
        // The re-trained method played the first terrain only: its share is against the
        // controller's episode there, not the controller's mean over both.
        let share = doc.methods[1].share_of_controller.as_ref().unwrap();
        assert_eq!(bin(share, "0–3"), Some(Share { cycles: Some(0.125), distance: Some(0.0625) }));
        assert_eq!((share.starts.as_ref(), doc.methods[1].course[0].cleared), (None, true));
        assert!(doc.methods[2].share_of_controller.is_none());
        // The digest covers the rows: an edited score no longer matches it.
        let text = crate::report::to_json(&doc);
        assert_eq!(GeneralizationDoc::read(&text).unwrap(), doc);
        let edited = text.replacen("\"cycles\":10", "\"cycles\":11", 1);
        assert_ne!(edited, text);
        assert!(GeneralizationDoc::read(&edited).unwrap_err().to_string().starts_with("digest = "));
        let old = text.replace(GENERALIZATION_SCHEMA, "hopper.generalization/3");
        assert!(GeneralizationDoc::read(&old).unwrap_err().to_string().contains("expected hopper.generalization/5"));
        // A /4 file (the older keys) is checked by its digest over its own bytes.
        let mut v4 = text.replace(GENERALIZATION_SCHEMA, GENERALIZATION_SCHEMA_V4).replace("\"cycles\":", "\"steps\":");
        let digest = digest_as_written(&v4);
        v4 = v4.replace(&doc.digest, &digest);
        assert_eq!(GeneralizationDoc::read(&v4).unwrap().methods, doc.methods);
        let edited = v4.replacen("\"steps\":10", "\"steps\":11", 1);
        assert!(GeneralizationDoc::read(&edited).unwrap_err().to_string().starts_with("digest = "));
    }

    #[test]
    fn protocols_refuse_overlapping_or_reversed_seeds() {
        let bad = |p: Protocol| p.validate().unwrap_err().to_string();
        assert!(bad(Protocol { test_seeds: [50, 60], ..Protocol::default() }).contains("test_seeds = 50:60"));
        assert!(bad(Protocol { train_seeds: [9, 3], ..Protocol::default() }).contains("train_seeds = 9:3"));
        assert!(bad(Protocol { runs: 0, ..Protocol::default() }).contains("runs = 0"));
        assert!(bad(Protocol { max_height: 0.5, ..Protocol::default() }).contains("max_height = 0.5"));
        Protocol::default().validate().unwrap();
        // Seed s caps obstacles at (s mod 5 + 1) cm.
        let p = Protocol::default();
        for s in 1000..1010 {
            let rec = TestTerrain::of(s, &p.terrain(s).unwrap());
            assert!(rec.largest_obstacle_m <= 0.01 * (s % 5 + 1) as f64 + 1e-4, "{rec:?}");
        }
    }
}
