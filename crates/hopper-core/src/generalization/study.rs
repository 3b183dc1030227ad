//! The benchmark as a study on the scorecard's pattern: [`Plan::new`] checks a [`Study`] and
//! lists its learning tasks, [`Training::run_task`] runs one, [`Plan::evaluation`] turns their
//! results into the trained policies and the evaluation episodes, [`Evaluation::run_task`]
//! plays one, and [`Evaluation::assemble`] writes the document. The shells only map the tasks
//! over their pool, so the document is the same bytes for any schedule.

use crate::campaign::{CampaignConfig, CampaignDoc, PolicyKind, RunResult, SharedPrefixes};
use crate::error::CoreError;
use crate::learn::feedback::FeedbackLearner;
use crate::learn::LearnerConfig;
use crate::params::RobotParams;
use crate::policy::{self, DecisionWork, Greedy, ModelPredictive, MpcSettings, OpenLoop, Policy, Shielded};
use crate::sim::{simulate, Robot, SimOptions, SimResult, Start};
use crate::terrain::Terrain;

use super::{CourseScore, GeneralizationDoc, Method, MethodWork, Protocol, TestTerrain, COURSE_HEIGHTS_M};
use crate::score::EpisodeScore;

/// Keys of the methods the study trains or plays itself, in table order; a policy file's row
/// may not take one.
pub const BUILT_IN_KEYS: [&str; 5] = ["fixed", "open_loop_flat", "open_loop_retrained", "feedback", "model_predictive"];

/// A policy file to score: its row's name and the file's text ([`crate::policy::load`] reads it).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyFile {
    /// The row's key and name.
    pub name: String,
    /// The file's text.
    pub text: String,
    /// Whether it plays under the study's controller's shield ([`crate::policy::Shielded`]: the
    /// controller overrides it only where its lookahead finds no way on); needs the controller.
    pub shielded: bool,
}

impl PolicyFile {
    /// The row `name` of a file of text `text`, played alone.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Self {
        PolicyFile { name: name.into(), text: text.into(), shielded: false }
    }
}

/// What the benchmark runs.
#[derive(Debug, Clone)]
pub struct Study {
    /// The terrains, starts, episode length and learning budgets.
    pub protocol: Protocol,
    /// The robot every method plays on (and the controller plans with).
    pub robot: RobotParams,
    /// The feedback learner's settings (its `max_cycles` becomes the protocol's; no bins: the
    /// default ones).
    pub learner: LearnerConfig,
    /// Policy files, one row each, after the feedback row.
    pub policies: Vec<PolicyFile>,
    /// The model-predictive controller's settings (`None`: no controller row, no shares).
    pub controller: Option<MpcSettings>,
    /// Step heights of the paper's Fig. 7 course, m (default [`COURSE_HEIGHTS_M`]).
    pub course_heights_m: Vec<f64>,
    /// A previous document of the same protocol whose rows are copied instead of recomputed:
    /// the learnt methods always, the controller's where its settings are the same, a policy
    /// file's where its name and text are (read it with [`GeneralizationDoc::read`]).
    pub reuse: Option<GeneralizationDoc>,
}

impl Study {
    /// The benchmark of `protocol` on `robot` with the default learner, the default
    /// controller, the default course and no policy files.
    pub fn new(protocol: Protocol, robot: RobotParams) -> Self {
        Study {
            protocol,
            robot,
            learner: LearnerConfig::default(),
            policies: vec![],
            controller: Some(MpcSettings::default()),
            course_heights_m: COURSE_HEIGHTS_M.to_vec(),
            reuse: None,
        }
    }
}

/// One learning task: a floor candidate on a training terrain, or one learning run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainTask {
    /// Action `action` of the learner's set every cycle, on training terrain `terrain`.
    Floor {
        /// Index into the learner's actions.
        action: usize,
        /// Index into the training terrains.
        terrain: usize,
    },
    /// Run `run` of campaign `campaign` (0: flat-trained open loop, 1: feedback, then one per
    /// re-trained test terrain and one per course height).
    Run {
        /// Index into the campaigns.
        campaign: usize,
        /// Run index within it.
        run: usize,
    },
}

/// What a learning task gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Trained {
    /// Cycles the floor candidate completed.
    Floor(usize),
    /// The learning run.
    Run(Box<RunResult>),
}

/// Where a method's row comes from.
#[derive(Debug, Clone)]
enum Source {
    /// Complete already: copied from the reused document, or the re-trained method's.
    Ready(Box<Method>),
    /// Played in the evaluation.
    Played,
}

/// A study made ready: its robot, terrains, campaigns and learning tasks.
pub struct Plan {
    study: Study,
    robot: Robot,
    train: Vec<Terrain>,
    test: Vec<Terrain>,
    records: Vec<TestTerrain>,
    course: Vec<Terrain>,
    starts: Vec<Start>,
    campaigns: Vec<CampaignConfig>,
    tasks: Vec<TrainTask>,
    /// The learnt rows of the reused document (fixed, flat, re-trained, feedback), if any.
    learnt: Option<Vec<Method>>,
}

/// A field of a reused document that differs from the study's, by its path.
fn first_difference(path: &str, ours: &serde_json::Value, theirs: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match (ours, theirs) {
        (Value::Object(a), Value::Object(b)) => {
            let keys = a.keys().chain(b.keys().filter(|k| !a.contains_key(*k)));
            keys.filter_map(|k| {
                let null = Value::Null;
                first_difference(&format!("{path}.{k}"), a.get(k).unwrap_or(&null), b.get(k).unwrap_or(&null))
            })
            .next()
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            a.iter().zip(b).enumerate().find_map(|(i, (x, y))| first_difference(&format!("{path}[{i}]"), x, y))
        }
        _ => (ours != theirs).then(|| format!("{path} = {theirs} there, {ours} here")),
    }
}

impl Plan {
    /// Checks `study` (errors name the field: `runs`, `policy NAME`, `reuse: protocol.max_cycles`)
    /// and builds its terrains, campaigns and learning tasks.
    pub fn new(study: Study) -> Result<Self, CoreError> {
        let mut study = study;
        study.protocol.validate()?;
        let robot = Robot::new(study.robot.clone())?;
        let train = study.protocol.train_terrains()?;
        let test = study.protocol.test_terrains()?;
        let records: Vec<TestTerrain> =
            test.iter().zip(study.protocol.test_seeds[0]..).map(|(t, s)| TestTerrain::of(s, t)).collect();
        // More re-trained terrains than test terrains runs (and records) every test terrain.
        study.protocol.retrain_terrains = study.protocol.retrain_terrains.min(test.len());
        if study.course_heights_m.is_empty() {
            return Err(CoreError::invalid("course_heights_m", "[]", "needs at least one height"));
        }
        let course = study
            .course_heights_m
            .iter()
            .map(|&h| {
                crate::error::check("course_heights_m", h, h > 0.0 && h <= 0.2, "must be in (0, 0.2] m")?;
                Terrain::three_steps(h)
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (i, f) in study.policies.iter().enumerate() {
            let field = format!("policy {}", f.name);
            if f.name.is_empty()
                || BUILT_IN_KEYS.contains(&f.name.as_str())
                || study.policies[..i].iter().any(|g| g.name == f.name)
            {
                return Err(CoreError::invalid(&field, format!("{:?}", f.name), "the row's name is taken or empty"));
            }
            if f.shielded && study.controller.is_none() {
                return Err(CoreError::invalid(&field, "shielded", "needs the controller, which the study leaves out"));
            }
            let loaded = policy::load(&f.text, None).map_err(|e| CoreError::parse(&field, e))?;
            if loaded.recorded.robot != study.robot {
                return Err(CoreError::invalid(&field, "robot", "differs from the study's robot"));
            }
        }
        if let Some(s) = &study.controller {
            s.validate()?;
        }
        study.learner.max_cycles = study.protocol.max_cycles;
        let p = &study.protocol;
        let campaign = |terrains: &[Terrain], learner: &LearnerConfig, policy, runs, episodes| {
            let mut c = CampaignConfig::new(study.robot.clone(), terrains[0].clone(), learner.clone(), runs, episodes);
            c.extra_terrains = terrains[1..].to_vec();
            c.seed = p.seed;
            c.start = p.start;
            let c = c.with_policy(policy);
            c.validate()?;
            Ok::<_, CoreError>(c)
        };
        let open_loop = LearnerConfig { bins: vec![], ..study.learner.clone() };
        let mut campaigns = vec![
            campaign(&[Terrain::flat()], &open_loop, PolicyKind::OpenLoop, p.runs, p.episodes)?,
            campaign(&train, &study.learner, PolicyKind::Feedback, p.runs, p.feedback_episodes)?,
        ];
        for t in test[..p.retrain_terrains].iter().chain(&course) {
            campaigns.push(campaign(std::slice::from_ref(t), &open_loop, PolicyKind::OpenLoop, 1, p.episodes)?);
        }
        let starts = p.starts().iter().map(|&(y0, xdot0)| Start { y0, xdot0 }).collect();
        let mut plan =
            Plan { study, robot, train, test, records, course, starts, campaigns, tasks: vec![], learnt: None };
        plan.learnt = plan.check_reuse()?;
        if plan.learnt.is_none() {
            // The longest first: the learning runs, then the floor's single episodes.
            let runs = plan
                .campaigns
                .iter()
                .enumerate()
                .flat_map(|(c, config)| (0..config.runs).map(move |run| TrainTask::Run { campaign: c, run }));
            let n_train = plan.train.len();
            let floor = (0..plan.actions_hz().len())
                .flat_map(|action| (0..n_train).map(move |terrain| TrainTask::Floor { action, terrain }));
            plan.tasks = runs.chain(floor).collect();
        }
        Ok(plan)
    }

    /// The reused document's learnt rows, after checking that it claims what this study would:
    /// the same protocol, robot, feedback learner, course and test terrains.
    fn check_reuse(&self) -> Result<Option<Vec<Method>>, CoreError> {
        let Some(prev) = &self.study.reuse else { return Ok(None) };
        fn value<T: serde::Serialize>(v: &T) -> serde_json::Value {
            serde_json::to_value(v).expect("documents hold only numbers and strings")
        }
        let pairs: [(&str, serde_json::Value, serde_json::Value); 5] = [
            ("protocol", value(&self.study.protocol), value(&prev.protocol)),
            ("robot", value(&self.study.robot), value(&prev.robot)),
            ("feedback_learner", value(&self.campaigns[1].learner), value(&prev.feedback_learner)),
            ("course_heights_m", value(&self.study.course_heights_m), value(&prev.course_heights_m)),
            ("test_terrains", value(&self.records), value(&prev.test_terrains)),
        ];
        for (field, ours, theirs) in &pairs {
            if let Some(d) = first_difference(field, ours, theirs) {
                return Err(CoreError::invalid("reuse", d, "the reused document is of another study"));
            }
        }
        let learnt: Option<Vec<Method>> =
            BUILT_IN_KEYS[..4].iter().map(|k| prev.methods.iter().find(|m| m.key == *k).cloned()).collect();
        learnt.map(Some).ok_or_else(|| CoreError::invalid("reuse", "methods", "lacks a learnt method's row"))
    }

    /// The learner's (and the floor's and the controller's) action set, Hz.
    fn actions_hz(&self) -> &[f64] {
        &self.campaigns[0].learner.actions_hz
    }

    /// Every learning task: the learning runs, then the floor's episodes (none when a reused
    /// document gives the learnt rows).
    pub fn tasks(&self) -> &[TrainTask] {
        &self.tasks
    }

    /// Episodes the learning tasks simulate (a floor task is one), for a progress bar.
    pub fn training_episodes(&self) -> u64 {
        self.tasks
            .iter()
            .map(|t| match *t {
                TrainTask::Floor { .. } => 1,
                TrainTask::Run { campaign, .. } => self.campaigns[campaign].episodes as u64,
            })
            .sum()
    }

    /// The learning tasks' runner: the campaigns' shared cycle-boundary states.
    pub fn training(&self) -> Result<Training<'_>, CoreError> {
        let prefixes = self.campaigns.iter().map(SharedPrefixes::new).collect::<Result<_, _>>()?;
        Ok(Training { plan: self, prefixes })
    }

    /// The trained policies of the learning tasks' `results` (in [`Plan::tasks`]'s order) and
    /// the evaluation's episodes: every method not copied from the reused document, on every
    /// test terrain, every perturbed start and every course height.
    pub fn evaluation(&self, results: &[Trained]) -> Result<Evaluation<'_>, CoreError> {
        let mut runs: Vec<Vec<RunResult>> = vec![vec![]; self.campaigns.len()];
        let mut floor = vec![0usize; self.actions_hz().len()];
        for (task, result) in self.tasks.iter().zip(results) {
            match (*task, result) {
                (TrainTask::Floor { action, .. }, Trained::Floor(cycles)) => floor[action] += cycles,
                (TrainTask::Run { campaign, .. }, Trained::Run(run)) => runs[campaign].push((**run).clone()),
                _ => return Err(CoreError::invalid("results", "kind", "do not match the plan's tasks")),
            }
        }
        let mut players: Vec<(String, Player)> = vec![];
        let mut rows: Vec<(String, Source)> = vec![];
        match &self.learnt {
            Some(learnt) => rows.extend(learnt.iter().map(|m| (m.key.clone(), Source::Ready(Box::new(m.clone()))))),
            None => {
                if results.len() != self.tasks.len() {
                    return Err(CoreError::invalid("results", results.len(), "one per learning task"));
                }
                let best = (0..floor.len()).fold(0, |b, i| if floor[i] > floor[b] { i } else { b });
                let fixed_hz = self.actions_hz()[best];
                let flat = CampaignDoc::new(self.campaigns[0].clone(), runs[0].clone());
                let flat_best = flat.summary.as_ref().expect("every run finished").best.policy.clone();
                let feedback = CampaignDoc::new(self.campaigns[1].clone(), runs[1].clone()).feedback_policy(None)?.1;
                players.push(("fixed".into(), Player::Fixed(fixed_hz)));
                players.push(("open_loop_flat".into(), Player::OpenLoop(flat_best)));
                players.push(("feedback".into(), Player::Feedback(Box::new(feedback))));
                rows.push(("fixed".into(), Source::Played));
                rows.push(("open_loop_flat".into(), Source::Played));
                rows.push(("open_loop_retrained".into(), Source::Ready(Box::new(self.retrained_row(&runs[2..])))));
                rows.push(("feedback".into(), Source::Played));
            }
        }
        let prev = self.study.reuse.as_ref();
        let reused = |key: &str, same: &dyn Fn(&Method) -> bool| {
            prev.and_then(|d| d.methods.iter().find(|m| m.key == key && same(m))).cloned()
        };
        for f in &self.study.policies {
            let digest = crate::report::sha256_hex(f.text.as_bytes());
            let shield = self.study.controller.as_ref().filter(|_| f.shielded);
            let same = |m: &Method| m.policy_digest.as_deref() == Some(digest.as_str()) && m.shield.as_ref() == shield;
            match reused(&f.name, &same) {
                Some(m) => rows.push((f.name.clone(), Source::Ready(Box::new(m)))),
                None => {
                    let player = match shield {
                        Some(s) => Player::ShieldedFile(f.text.clone(), s.clone()),
                        None => Player::File(f.text.clone()),
                    };
                    players.push((f.name.clone(), player));
                    rows.push((f.name.clone(), Source::Played));
                }
            }
        }
        if let Some(settings) = &self.study.controller {
            let same = prev.is_some_and(|d| d.controller.as_ref() == Some(settings));
            match reused("model_predictive", &|_| same) {
                Some(m) => rows.push(("model_predictive".into(), Source::Ready(Box::new(m)))),
                None => {
                    players.push(("model_predictive".into(), Player::Controller(settings.clone())));
                    rows.push(("model_predictive".into(), Source::Played));
                }
            }
        }
        let per = self.test.len() + self.starts.len() + self.course.len();
        let tasks =
            (0..players.len()).flat_map(|m| (0..per).map(move |e| EvalTask { player: m, episode: e })).collect();
        Ok(Evaluation { plan: self, players, rows, tasks })
    }

    /// The re-trained method's row: the best episode of each re-trained test terrain's run and
    /// of each course height's.
    fn retrained_row(&self, runs: &[Vec<RunResult>]) -> Method {
        let best =
            |r: &[RunResult]| EpisodeScore { distance: r[0].best.distance, cycles: r[0].best.cycles, outcome: None };
        let n = self.study.protocol.retrain_terrains;
        let test: Vec<EpisodeScore> = runs[..n].iter().map(|r| best(r)).collect();
        let course: Vec<EpisodeScore> = runs[n..].iter().map(|r| best(r)).collect();
        let mut m = Method::new(
            "open_loop_retrained",
            "2. open-loop, re-trained per terrain".into(),
            ((n + self.course.len()) * self.study.protocol.episodes) as u64,
            test,
            None,
            &self.records,
        );
        m.course = self.course_scores(&course);
        m
    }

    /// The course records of one score per course height.
    fn course_scores(&self, scores: &[EpisodeScore]) -> Vec<CourseScore> {
        scores
            .iter()
            .zip(&self.study.course_heights_m)
            .zip(&self.course)
            .map(|((s, &height_m), t)| CourseScore::new(height_m, s.clone(), TestTerrain::of(0, t).last_edge_m))
            .collect()
    }

    /// The terrain and start of evaluation episode `e`: the test terrains, the perturbed starts
    /// on flat ground, then the course heights.
    fn episode(&self, e: usize) -> (&Terrain, Start) {
        static FLAT: std::sync::OnceLock<Terrain> = std::sync::OnceLock::new();
        let (n_test, n_starts) = (self.test.len(), self.starts.len());
        if e < n_test {
            (&self.test[e], self.study.protocol.start)
        } else if e < n_test + n_starts {
            (FLAT.get_or_init(Terrain::flat), self.starts[e - n_test])
        } else {
            (&self.course[e - n_test - n_starts], self.study.protocol.start)
        }
    }
}

/// Runs the learning tasks of a [`Plan`]; the runs of one campaign share their cycle-boundary
/// states (same results, less work).
pub struct Training<'p> {
    plan: &'p Plan,
    prefixes: Vec<SharedPrefixes<'p>>,
}

impl Training<'_> {
    /// Runs one learning task, calling `on_episode` after each episode; `Ok(None)` when
    /// `cancelled` stopped it.
    pub fn run_task(
        &self,
        task: &TrainTask,
        on_episode: &(dyn Fn() + Sync),
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<Trained>, CoreError> {
        let plan = self.plan;
        match *task {
            TrainTask::Floor { action, terrain } => {
                let p = &plan.study.protocol;
                let omegas = vec![plan.actions_hz()[action]; p.max_cycles];
                let r = simulate(&plan.robot, &plan.train[terrain], &p.start, &omegas, &SimOptions::default())?;
                on_episode();
                Ok(Some(Trained::Floor(r.outcome.cycles_completed)))
            }
            TrainTask::Run { campaign, run } => {
                let r = self.prefixes[campaign].run_one(run, on_episode, cancelled)?;
                Ok(r.map(|r| Trained::Run(Box::new(r))))
            }
        }
    }
}

/// How a method is played.
enum Player {
    /// One frequency every cycle, Hz.
    Fixed(f64),
    /// A frequency list, Hz.
    OpenLoop(Vec<f64>),
    /// A feedback table, greedily.
    Feedback(Box<FeedbackLearner>),
    /// A policy file's text (each episode plays a fresh load of it).
    File(String),
    /// A policy file's text under the shield of the controller of these settings, planning on
    /// the study's robot with the whole terrain in view.
    ShieldedFile(String, MpcSettings),
    /// The model-predictive controller planning on the study's robot with the whole terrain in view.
    Controller(MpcSettings),
}

/// One evaluation episode: a method's player on episode `episode` (the test terrains, the
/// perturbed starts, then the course heights).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalTask {
    /// Index of the method's player.
    pub player: usize,
    /// Index of the episode.
    pub episode: usize,
}

/// How one evaluation episode went.
#[derive(Debug, Clone, PartialEq)]
pub struct Played {
    /// Its score.
    pub score: EpisodeScore,
    /// Decisions taken (cycles played).
    pub decisions: u64,
    /// The work those decisions took.
    pub work: DecisionWork,
}

/// The trained policies and the evaluation episodes of a [`Plan`].
pub struct Evaluation<'p> {
    plan: &'p Plan,
    players: Vec<(String, Player)>,
    rows: Vec<(String, Source)>,
    tasks: Vec<EvalTask>,
}

impl Evaluation<'_> {
    /// Every evaluation episode, methods outermost.
    pub fn tasks(&self) -> &[EvalTask] {
        &self.tasks
    }

    /// Decisions of the model-predictive controller among the tasks, at most (a size to warn of).
    pub fn controller_cycles(&self) -> usize {
        let n = self.players.iter().filter(|p| matches!(p.1, Player::Controller(_) | Player::ShieldedFile(..))).count();
        n * self.plan.study.protocol.max_cycles * (self.tasks.len() / self.players.len().max(1))
    }

    /// Plays one evaluation episode, asking `cancelled` within every cycle: `Ok(None)` once it
    /// says true.
    pub fn run_task(
        &self,
        task: &EvalTask,
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<Played>, CoreError> {
        let plan = self.plan;
        let (terrain, start) = plan.episode(task.episode);
        let max_cycles = plan.study.protocol.max_cycles;
        let opts = SimOptions::default();
        let play = |p: &mut dyn Policy| -> Result<Option<Played>, CoreError> {
            let played = policy::play_cancellable(p, &plan.robot, terrain, &start, &opts, max_cycles, cancelled)?;
            Ok(played.map(|r: SimResult| Played {
                score: EpisodeScore::reached(&r.outcome),
                decisions: r.cycles.len() as u64,
                work: p.work(),
            }))
        };
        match &self.players[task.player].1 {
            Player::Fixed(hz) => play(&mut OpenLoop::new(vec![*hz; max_cycles])?),
            Player::OpenLoop(omegas) => play(&mut OpenLoop::new(omegas.clone())?),
            Player::Feedback(learner) => play(&mut Greedy::new(learner.as_ref())),
            Player::File(text) => play(policy::load(text, None)?.policy.as_mut()),
            Player::ShieldedFile(text, settings) => {
                let shield = ModelPredictive::new(settings.clone(), plan.study.robot.clone(), terrain.clone())?;
                play(&mut Shielded::new(policy::load(text, None)?.policy, shield))
            }
            Player::Controller(settings) => {
                play(&mut ModelPredictive::new(settings.clone(), plan.study.robot.clone(), terrain.clone())?)
            }
        }
    }

    /// The document of the study from every evaluation task's result, in [`Evaluation::tasks`]'s order.
    pub fn assemble(&self, results: &[Played]) -> GeneralizationDoc {
        let plan = self.plan;
        let p = &plan.study.protocol;
        let (n_test, n_starts) = (plan.test.len(), plan.starts.len());
        let per = n_test + n_starts + plan.course.len();
        let played = |key: &str| {
            let m = self.players.iter().position(|(k, _)| k == key).expect("a played row has a player");
            &results[m * per..(m + 1) * per]
        };
        let methods = self
            .rows
            .iter()
            .map(|(key, source)| {
                let mine = match source {
                    Source::Ready(m) => return (**m).clone(),
                    Source::Played => played(key),
                };
                let scores: Vec<EpisodeScore> = mine.iter().map(|r| r.score.clone()).collect();
                let (name, cost, digest) = self.describe(key);
                let mut m = Method::new(
                    key,
                    name,
                    cost,
                    scores[..n_test].to_vec(),
                    Some(scores[n_test..n_test + n_starts].to_vec()),
                    &plan.records,
                );
                m.course = plan.course_scores(&scores[n_test + n_starts..]);
                m.policy_digest = digest;
                let shielded = matches!(self.player(key), Some(Player::ShieldedFile(..)));
                if shielded {
                    m.shield = plan.study.controller.clone();
                }
                if key == "model_predictive" || shielded {
                    let (mut decisions, mut work) = (0, DecisionWork::default());
                    for r in mine {
                        decisions += r.decisions;
                        work.cycles_simulated += r.work.cycles_simulated;
                        work.rhs_evals += r.work.rhs_evals;
                    }
                    m.decision_work = Some(MethodWork::new(decisions, work));
                }
                m
            })
            .collect();
        GeneralizationDoc::new(
            p.clone(),
            plan.study.robot.clone(),
            plan.campaigns[1].learner.clone(),
            plan.study.controller.clone(),
            plan.study.course_heights_m.clone(),
            plan.records.clone(),
            methods,
        )
    }

    /// The player of row `key`, if it is played.
    fn player(&self, key: &str) -> Option<&Player> {
        self.players.iter().find(|(k, _)| k == key).map(|(_, p)| p)
    }

    /// A played row's name, training cost and policy file digest.
    fn describe(&self, key: &str) -> (String, u64, Option<String>) {
        let plan = self.plan;
        let p = &plan.study.protocol;
        match key {
            "fixed" => {
                let hz = self.players.iter().find_map(|(_, pl)| match pl {
                    Player::Fixed(hz) => Some(*hz),
                    _ => None,
                });
                (
                    format!("fixed {} Hz (floor)", hz.unwrap_or(f64::NAN)),
                    (plan.actions_hz().len() * plan.train.len()) as u64,
                    None,
                )
            }
            "open_loop_flat" => ("1. open-loop, flat-trained".into(), (p.runs * p.episodes) as u64, None),
            "feedback" => ("3. feedback (binned Q)".into(), (p.runs * p.feedback_episodes) as u64, None),
            "model_predictive" => ("model-predictive controller (the reference)".into(), 0, None),
            name => {
                let text = plan.study.policies.iter().find(|f| f.name == name).map(|f| f.text.as_str()).unwrap_or("");
                let cost = policy::load(text, None).ok().and_then(|l| l.recorded.training_episodes).unwrap_or(0);
                (name.to_string(), cost, Some(crate::report::sha256_hex(text.as_bytes())))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A toy benchmark: one training and one test terrain, one start, three cycles, one
    /// episode a learner.
    fn toy() -> Plan {
        let protocol = Protocol {
            train_seeds: [0, 0],
            test_seeds: [1000, 1000],
            max_cycles: 3,
            start_y0: vec![0.03],
            start_xdot0: vec![0.0],
            runs: 1,
            episodes: 1,
            feedback_episodes: 1,
            retrain_terrains: 1,
            ..Protocol::default()
        };
        Plan::new(Study::new(protocol, RobotParams::default())).unwrap()
    }

    #[test]
    fn an_evaluation_episode_answers_its_cancel_check_within_the_episode() {
        let plan = toy();
        let training = plan.training().unwrap();
        let trained: Vec<Trained> =
            plan.tasks().iter().map(|t| training.run_task(t, &|| {}, &|| false).unwrap().unwrap()).collect();
        let evaluation = plan.evaluation(&trained).unwrap();
        // Every method's first episode (the controller's included) plays to its end unasked and
        // stops at the first check once cancelled.
        for task in evaluation.tasks().iter().step_by(evaluation.tasks().len() / evaluation.players.len()) {
            assert!(evaluation.run_task(task, &|| false).unwrap().is_some(), "{task:?}");
            assert!(evaluation.run_task(task, &|| true).unwrap().is_none(), "{task:?}");
        }
    }
}
