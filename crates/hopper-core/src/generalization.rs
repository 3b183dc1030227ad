//! The generalisation benchmark (`hopper study generalization`, docs/generalization.md):
//! policies trained once and run on terrains and starts they never saw.
//!
//! This module holds the protocol's pieces — its terrains, the scoring of one episode, the
//! statistics per obstacle-height bin — and the `hopper.generalization/3` document; the
//! model-predictive upper bound is the policy [`crate::policy::ModelPredictive`]. The caller schedules the episodes (the CLI on a rayon
//! pool); every piece is a pure function of its inputs, so the document does not depend on how.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;
use crate::sim::{SimResult, Start};
use crate::terrain::{RandomKind, RandomTerrain, Terrain};

/// Schema tag of a generalisation-benchmark document.
pub const GENERALIZATION_SCHEMA: &str = "hopper.generalization/3";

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
    /// Motor cycles per episode (default 50).
    pub max_steps: usize,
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
            max_steps: 50,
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
            ("max_steps", self.max_steps, 100_000),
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

/// One episode of a method: how far it got.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Leg steps completed (of `max_steps`).
    pub steps: usize,
    /// Distance travelled, m.
    pub distance: f64,
}

impl Score {
    /// The score of a simulation.
    pub fn of(result: &SimResult) -> Self {
        Score { steps: result.outcome.cycles_completed, distance: result.outcome.distance }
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
        for s in &terrain.steps {
            largest = largest.max((s.height - level).abs());
            level = s.height;
        }
        let last_edge_m = terrain.steps.iter().map(|s| s.x).fold(0.0, f64::max);
        TestTerrain { seed, largest_obstacle_m: largest, last_edge_m }
    }
}

/// Statistics over episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Episodes.
    pub n: usize,
    /// Median leg steps (the mean of the middle two for an even count).
    pub median_steps: f64,
    /// Mean leg steps.
    pub mean_steps: f64,
    /// Share of terrains whose last edge the hip passed (absent for flat ground).
    pub all_crossed: Option<f64>,
    /// Mean distance, m.
    pub mean_distance: f64,
}

impl Stats {
    /// Statistics of `scores`; with `last_edges` (m, one per score), the share that crossed
    /// them. `None` for no scores.
    pub fn of(scores: &[&Score], last_edges: Option<&[f64]>) -> Option<Self> {
        if scores.is_empty() {
            return None;
        }
        let n = scores.len();
        let mut steps: Vec<usize> = scores.iter().map(|s| s.steps).collect();
        steps.sort_unstable();
        let median_steps =
            if n % 2 == 1 { steps[n / 2] as f64 } else { (steps[n / 2 - 1] + steps[n / 2]) as f64 / 2.0 };
        let all_crossed =
            last_edges.map(|edges| scores.iter().zip(edges).filter(|(s, &e)| s.distance > e).count() as f64 / n as f64);
        Some(Stats {
            n,
            median_steps,
            mean_steps: steps.iter().sum::<usize>() as f64 / n as f64,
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

/// A method's statistics as a share of the upper bound's: mean leg steps and mean distance,
/// over the test terrains up to 3 cm and over the perturbed starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundShare {
    /// Mean steps ÷ the bound's, test terrains up to 3 cm.
    pub test_steps: f64,
    /// Mean distance ÷ the bound's, test terrains up to 3 cm.
    pub test_distance: f64,
    /// Mean steps ÷ the bound's, perturbed starts (absent where the method has none).
    pub starts_steps: Option<f64>,
    /// Mean distance ÷ the bound's, perturbed starts.
    pub starts_distance: Option<f64>,
}

/// One method of the benchmark and its results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Method {
    /// Short name (`fixed`, `open_loop_flat`, `open_loop_retrained`, `feedback`, `linear`,
    /// `model_predictive`).
    pub key: String,
    /// The name in tables and figures.
    pub name: String,
    /// Training cost in simulated episodes (the bound: 0, it simulates at run time).
    pub training_episodes: u64,
    /// One score per test terrain (the re-trained method: the first `retrain_terrains`).
    pub test: Vec<Score>,
    /// One score per perturbed start (absent for the re-trained method).
    pub starts: Option<Vec<Score>>,
    /// Statistics per height bin (bins with no terrain left out).
    pub bins: Vec<BinStats>,
    /// Statistics over the perturbed starts.
    pub start_stats: Option<Stats>,
    /// Share of the model-predictive upper bound (absent for the bound and without it).
    pub share_of_bound: Option<BoundShare>,
    /// What its decisions cost, for a policy that simulates to decide (the controller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decision_work: Option<MethodWork>,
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
        test: Vec<Score>,
        starts: Option<Vec<Score>>,
        terrains: &[TestTerrain],
    ) -> Self {
        let bins = HEIGHT_BINS
            .iter()
            .filter_map(|&(cm, lo, hi)| {
                let (scores, edges): (Vec<&Score>, Vec<f64>) = test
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
            test,
            starts,
            bins,
            start_stats,
            share_of_bound: None,
            decision_work: None,
        }
    }

    /// The statistics of bin `cm`.
    pub fn bin(&self, cm: &str) -> Option<&Stats> {
        self.bins.iter().find(|b| b.cm == cm).map(|b| &b.stats)
    }
}

/// The `hopper.generalization/3` document.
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
    /// The test terrains, in seed order.
    pub test_terrains: Vec<TestTerrain>,
    /// The methods, in the order run.
    pub methods: Vec<Method>,
}

impl GeneralizationDoc {
    /// The document of `methods`; each method's share of the `model_predictive` one is filled
    /// in when it is among them.
    pub fn new(
        protocol: Protocol,
        robot: crate::params::RobotParams,
        feedback_learner: crate::learn::LearnerConfig,
        controller: Option<crate::policy::MpcSettings>,
        test_terrains: Vec<TestTerrain>,
        mut methods: Vec<Method>,
    ) -> Self {
        if let Some(bound) = methods.iter().find(|m| m.key == "model_predictive").cloned() {
            let ratio = |a: f64, b: f64| if b != 0.0 { a / b } else { f64::NAN };
            for m in methods.iter_mut().filter(|m| m.key != "model_predictive") {
                let (Some(mine), Some(theirs)) = (m.bin("0–3"), bound.bin("0–3")) else { continue };
                let starts = m.start_stats.as_ref().zip(bound.start_stats.as_ref());
                m.share_of_bound = Some(BoundShare {
                    test_steps: ratio(mine.mean_steps, theirs.mean_steps),
                    test_distance: ratio(mine.mean_distance, theirs.mean_distance),
                    starts_steps: starts.map(|(a, b)| ratio(a.mean_steps, b.mean_steps)),
                    starts_distance: starts.map(|(a, b)| ratio(a.mean_distance, b.mean_distance)),
                });
            }
        }
        GeneralizationDoc {
            schema: GENERALIZATION_SCHEMA.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            protocol,
            robot,
            feedback_learner,
            controller,
            test_terrains,
            methods,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::terrain::Step;

    #[test]
    fn stats_take_medians_means_and_crossings() {
        let s = |steps, distance| Score { steps, distance };
        let scores = [s(3, 1.0), s(50, 4.0), s(10, 2.0), s(7, 0.5)];
        let refs: Vec<&Score> = scores.iter().collect();
        let st = Stats::of(&refs, Some(&[0.8, 3.5, 2.5, 0.4])).unwrap();
        assert_eq!((st.n, st.median_steps, st.mean_steps), (4, 8.5, 17.5));
        assert_eq!(st.all_crossed, Some(0.75));
        assert_eq!(st.mean_distance, 1.875);
        assert_eq!(Stats::of(&refs[..3], None).unwrap().median_steps, 10.0);
        assert!(Stats::of(&[], None).is_none());
    }

    #[test]
    fn test_terrains_record_their_largest_change_and_bins_sort_them() {
        let t = Terrain::new(
            "t",
            vec![Step { x: 0.5, height: 0.01 }, Step { x: 1.0, height: -0.015 }, Step { x: 1.4, height: 0.0 }],
        )
        .unwrap();
        let rec = TestTerrain::of(7, &t);
        assert!((rec.largest_obstacle_m - 0.025).abs() < 1e-15 && rec.last_edge_m == 1.4, "{rec:?}");
        let terrains = [rec, TestTerrain { seed: 8, largest_obstacle_m: 0.05, last_edge_m: 3.0 }];
        let m = Method::new(
            "x",
            "x".into(),
            0,
            vec![Score { steps: 4, distance: 2.0 }, Score { steps: 9, distance: 1.0 }],
            None,
            &terrains,
        );
        let cms: Vec<&str> = m.bins.iter().map(|b| b.cm.as_str()).collect();
        assert_eq!(cms, ["2–3", "4–5", "0–3"]);
        assert_eq!(m.bin("2–3").unwrap().all_crossed, Some(1.0));
        assert_eq!(m.bin("4–5").unwrap().all_crossed, Some(0.0));
    }

    #[test]
    fn shares_of_the_bound_divide_means() {
        let terrains = [TestTerrain { seed: 0, largest_obstacle_m: 0.01, last_edge_m: 1.0 }];
        let method = |key: &str, steps, distance| {
            let s = vec![Score { steps, distance }];
            Method::new(key, key.into(), 0, s.clone(), Some(s), &terrains)
        };
        let doc = GeneralizationDoc::new(
            Protocol::default(),
            RobotParams::default(),
            crate::learn::LearnerConfig::default(),
            None,
            terrains.to_vec(),
            vec![method("fixed", 10, 1.0), method("model_predictive", 40, 8.0)],
        );
        let share = doc.methods[0].share_of_bound.as_ref().unwrap();
        assert_eq!((share.test_steps, share.test_distance, share.starts_steps), (0.25, 0.125, Some(0.25)));
        assert!(doc.methods[1].share_of_bound.is_none());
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
