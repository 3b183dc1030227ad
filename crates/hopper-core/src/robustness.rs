//! Robustness to the robot a policy meets (`hopper study robustness`, docs/robustness.md): robot
//! variants as data, each a change of the nominal robot and an optional noise on the state the
//! policies observe.
//!
//! A variants file (TOML) is a list of `[[variant]]` tables:
//!
//! ```toml
//! [[variant]]
//! name = "friction -30 %"
//! [variant.scale]          # factors on the nominal robot's resolved values
//! ground.mu_stick = 0.7
//! ground.mu_slide = 0.7
//! [variant.robot]          # absolute values, robot.toml's keys
//! hip.delay_s = 0.02
//! [variant.noise]          # observation noise, as the controller's `Noise`
//! position_m = 0.002
//! velocity_mps = 0.02
//! angle_rad = 0.0175
//! rate_radps = 0.175
//! seed = 1
//! ```
//!
//! Scales apply to the nominal robot after it is resolved, so the inertias that default to
//! uniform rods (`mass.i1`, `mass.i2`) can be scaled with the masses; the overlay then sets
//! absolute values. A key may not be both scaled and set. [`DEFAULT_VARIANTS`] is the default
//! set.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::dynamics::DIM;
use crate::error::{check, parse_toml, CoreError};
use crate::generalization::{Protocol, TestTerrain};
use crate::params::RobotParams;
use crate::policy::{
    self, load, AdaptRecord, AdaptSettings, Adaptive, ModelPredictive, MpcSettings, Noise, OpenLoop, Policy, Shielded,
    View,
};
use crate::score::EpisodeScore;
use crate::sim::{Episode, Robot, SimOptions, SimResult, Start};
use crate::terrain::Terrain;

/// The default variants file: the nominal robot, masses ±10 % (inertias too), knee spring
/// −20 %, friction −30 %, hip gains −30 %, a 20 ms hip delay, observation noise (2 mm, 2 cm/s,
/// 1°, 10°/s), and that noise with masses +10 %.
pub const DEFAULT_VARIANTS: &str = include_str!("../variants/default.toml");

/// One robot variant: a change of the nominal robot and an optional observation noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Its name, the row label of the study's tables.
    pub name: String,
    /// Factors on the nominal robot's resolved values, by `section.field` (dimensionless;
    /// none: no factors).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<toml::Table>,
    /// Absolute values, by `section.field`, in robot.toml's units (none: no values set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<toml::Table>,
    /// Noise on the state the policies that read it observe (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<Noise>,
}

/// A variants file: `[[variant]]` tables, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variants {
    /// The variants, in the file's order.
    pub variant: Vec<Variant>,
}

impl Variants {
    /// Parses a variants file's text; checks that there is at least one variant, that names
    /// are unique and that every noise is in range (each variant's robot is checked when it is
    /// resolved against the nominal one, [`Variant::robot`]).
    pub fn from_toml_str(text: &str) -> Result<Self, CoreError> {
        let v: Variants = parse_toml("variants", text)?;
        if v.variant.is_empty() {
            return Err(CoreError::invalid("variant", "[]", "a variants file needs at least one [[variant]]"));
        }
        for (i, a) in v.variant.iter().enumerate() {
            if v.variant[..i].iter().any(|b| b.name == a.name) {
                return Err(CoreError::invalid("variant.name", format!("{:?}", a.name), "is given twice"));
            }
            if let Some(n) = &a.noise {
                check_noise(&a.name, n)?;
            }
            // An empty table would play the nominal robot under a name that says otherwise.
            for (field, table) in [("scale", &a.scale), ("robot", &a.robot)] {
                if table.as_ref().is_some_and(|t| flat_keys(t).is_empty()) {
                    return Err(CoreError::invalid(
                        &format!("variant {:?}: {field}", a.name),
                        "{}",
                        "names no parameter; leave the table out for the nominal robot",
                    ));
                }
            }
        }
        Ok(v)
    }

    /// The default set, [`DEFAULT_VARIANTS`].
    pub fn default_set() -> Self {
        Variants::from_toml_str(DEFAULT_VARIANTS).expect("the embedded variants file parses")
    }

    /// Every variant's robot over `nominal` ([`Variant::robot`]), in order.
    pub fn robots(&self, nominal: &RobotParams) -> Result<Vec<RobotParams>, CoreError> {
        self.variant.iter().map(|v| v.robot(nominal)).collect()
    }
}

/// Checks a variant's noise; errors name the variant and the field.
fn check_noise(name: &str, n: &Noise) -> Result<(), CoreError> {
    for (field, v) in [
        ("position_m", n.position_m),
        ("velocity_mps", n.velocity_mps),
        ("angle_rad", n.angle_rad),
        ("rate_radps", n.rate_radps),
    ] {
        check(&format!("variant {name:?}: noise.{field}"), v, (0.0..=1.0).contains(&v), "must be in [0, 1]")?;
    }
    Ok(())
}

/// A table's flat `section.field` keys and their values, in order.
fn flat_keys(table: &toml::Table) -> BTreeMap<String, toml::Value> {
    let mut out = BTreeMap::new();
    flatten("", table, &mut out);
    out
}

/// A table of `section.field = value` keys (TOML's dotted keys are nested tables) as its
/// flat keys, in order.
fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, toml::Value>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => {
                out.insert(key, other.clone());
            }
        }
    }
}

impl Variant {
    /// This variant's robot: `nominal` resolved, its scaled values multiplied by their factors,
    /// then its overlay's values set; validated and resolved. Errors name the variant and the
    /// key (`variant "x": scale.ground.mu = 0.7: is not a robot parameter`).
    pub fn robot(&self, nominal: &RobotParams) -> Result<RobotParams, CoreError> {
        let named = |e: CoreError| CoreError::parse(&format!("variant {:?}", self.name), e);
        let base = nominal.clone().resolved().map_err(named)?;
        let doc = serde_json::to_value(&base).expect("parameters are plain values");
        let none = toml::Table::new();
        let scales = flat_keys(self.scale.as_ref().unwrap_or(&none));
        let sets = flat_keys(self.robot.as_ref().unwrap_or(&none));
        let mut overrides: Vec<(String, serde_json::Value)> = vec![];
        for (key, factor) in &scales {
            let bad = |why: &str| named(CoreError::invalid(&format!("scale.{key}"), factor, why));
            let f = factor.as_float().or_else(|| factor.as_integer().map(|i| i as f64));
            let f = f.filter(|f| f.is_finite() && *f >= 0.0).ok_or_else(|| bad("must be a finite factor ≥ 0"))?;
            if sets.contains_key(key) {
                return Err(bad("is also set in [variant.robot]; give one of the two"));
            }
            let value = key
                .split_once('.')
                .and_then(|(s, k)| doc.get(s).and_then(|s| s.get(k)))
                .and_then(|v| v.as_f64())
                .ok_or_else(|| bad("is not a numeric robot parameter (section.field)"))?;
            overrides.push((key.clone(), serde_json::json!(value * f)));
        }
        for (key, value) in sets {
            let v = serde_json::to_value(&value).map_err(|e| named(CoreError::parse(&key, e)))?;
            overrides.push((key, v));
        }
        base.with_overrides(&overrides).map_err(named)
    }
}

/// Schema tag of a robustness-study document (revision 1: the leg cycles under `max_steps`,
/// `steps`, `median_steps`, `mean_steps`, `min_steps`).
pub const ROBUSTNESS_SCHEMA: &str = "hopper.robustness/2";

/// Frequency of the study's fixed floor, Hz (the paper's gait).
pub const FLOOR_HZ: f64 = 2.7;

/// A policy of the study.
#[derive(Debug, Clone, PartialEq)]
pub enum Contender {
    /// A policy file ([`crate::policy::load`]: any kind it knows), by its label and text.
    File {
        /// Its label in the tables (the file's name).
        name: String,
        /// The file's text.
        text: String,
    },
    /// A policy file under the shield of the controller of these settings planning on the
    /// nominal robot ([`crate::policy::Shielded`]); with the variant's noise both read the same
    /// noisy state.
    Shielded {
        /// The file's label in the tables (the file's name).
        name: String,
        /// The file's text.
        text: String,
        /// The shield's settings (their own noise is not used: the variant's is).
        settings: MpcSettings,
        /// The adaptation of an adapting shield ([`Adaptive::shield`]: it judges on the model it
        /// fits, starting from the nominal robot); `None`: the fixed-model controller.
        adapt: Option<AdaptSettings>,
    },
    /// One frequency every cycle, Hz.
    Fixed(f64),
    /// The model-predictive controller planning on the nominal robot (its noise is the
    /// variant's).
    ModelPredictive(MpcSettings),
    /// The adapting controller ([`Adaptive`]): planning first on the nominal robot, then on
    /// its model re-fitted to the cycles it observed (its noise is the variant's).
    Adaptive(MpcSettings, AdaptSettings),
}

impl Contender {
    /// Whether it is a model-predictive controller, fixed-model or adapting.
    pub fn is_controller(&self) -> bool {
        matches!(self, Contender::ModelPredictive(_) | Contender::Adaptive(..))
    }

    /// Its label in the tables.
    pub fn name(&self) -> String {
        match self {
            Contender::File { name, .. } => name.clone(),
            Contender::Shielded { name, settings, adapt: None, .. } => {
                format!("{name}, shielded (depth {}, on the nominal robot)", settings.depth)
            }
            Contender::Shielded { name, settings, adapt: Some(_), .. } => {
                format!(
                    "{name}, shielded by the adapting controller (depth {}, from the nominal robot)",
                    settings.depth
                )
            }
            Contender::Fixed(hz) => format!("fixed {hz} Hz"),
            Contender::ModelPredictive(s) => format!("model-predictive (depth {}, on the nominal robot)", s.depth),
            Contender::Adaptive(s, _) => {
                format!("adapting model-predictive (depth {}, from the nominal robot)", s.depth)
            }
        }
    }
}

/// What the study runs: every contender on every variant, on the held-out terrains and the
/// perturbed starts of `protocol` (its `test_seeds`, `max_height`, `max_cycles`, `start`,
/// `start_y0` and `start_xdot0`; its training fields are not used).
#[derive(Debug, Clone)]
pub struct Study {
    /// The nominal robot: the variants' base and the controller's model.
    pub nominal: RobotParams,
    /// The robot variants.
    pub variants: Variants,
    /// The policies, in table order.
    pub contenders: Vec<Contender>,
    /// The benchmark's terrains, starts and episode length.
    pub protocol: Protocol,
}

/// One episode of the study: a contender on a variant, episode `episode` (the test terrains in
/// seed order, then the perturbed starts on flat ground).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Task {
    /// Index into the variants.
    pub variant: usize,
    /// Index into the contenders.
    pub contender: usize,
    /// Index of the episode.
    pub episode: usize,
}

/// A study made ready: its robots, terrains and tasks.
pub struct Plan {
    study: Study,
    robots: Vec<Robot>,
    variant_params: Vec<RobotParams>,
    terrains: Vec<Terrain>,
    starts: Vec<Start>,
    tasks: Vec<Task>,
}

/// How one episode went.
#[derive(Debug, Clone, PartialEq)]
pub struct Played {
    /// Its score.
    pub score: EpisodeScore,
    /// For the controller: the distance between the hip position its model predicted for each
    /// cycle it played and the one observed after it, m (cycles it predicted to fail left out).
    pub prediction_errors_m: Vec<f64>,
    /// For the adapting controller: its fits.
    pub adaptation: Option<AdaptRecord>,
}

impl Plan {
    /// Checks `study` and builds its robots and terrains. Errors name the field.
    pub fn new(study: Study) -> Result<Self, CoreError> {
        study.protocol.validate()?;
        if study.contenders.is_empty() {
            return Err(CoreError::invalid("policies", "[]", "the study needs at least one policy"));
        }
        for c in &study.contenders {
            match c {
                Contender::File { name, text } => {
                    load(text, None).map_err(|e| CoreError::parse(&format!("policy {name}"), e))?;
                }
                Contender::Shielded { name, text, settings, adapt } => {
                    load(text, None).map_err(|e| CoreError::parse(&format!("policy {name}"), e))?;
                    settings.validate()?;
                    if let Some(a) = adapt {
                        a.validate()?;
                    }
                }
                Contender::Fixed(hz) => crate::sim::check_policy(&[*hz])?,
                Contender::ModelPredictive(s) => s.validate()?,
                Contender::Adaptive(s, a) => {
                    s.validate()?;
                    a.validate()?;
                }
            }
        }
        let variant_params = study.variants.robots(&study.nominal)?;
        let robots = variant_params.iter().map(|p| Robot::new(p.clone())).collect::<Result<Vec<_>, _>>()?;
        let terrains = study.protocol.test_terrains()?;
        let starts: Vec<Start> = study.protocol.starts().iter().map(|&(y0, xdot0)| Start { y0, xdot0 }).collect();
        let episodes = terrains.len() + starts.len();
        let tasks = (0..variant_params.len())
            .flat_map(|v| {
                (0..study.contenders.len())
                    .flat_map(move |c| (0..episodes).map(move |e| Task { variant: v, contender: c, episode: e }))
            })
            .collect();
        Ok(Plan { study, robots, variant_params, terrains, starts, tasks })
    }

    /// Every episode of the study, variants outermost, then contenders, then episodes.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Decisions of the model-predictive controller the study takes at most (a size to warn of).
    pub fn controller_cycles(&self) -> usize {
        let mpc = self.study.contenders.iter().filter(|c| c.is_controller()).count();
        mpc * self.robots.len() * (self.terrains.len() + self.starts.len()) * self.study.protocol.max_cycles
    }

    /// The terrain and start of episode `e`.
    fn episode(&self, e: usize) -> (Terrain, Start) {
        match self.terrains.get(e) {
            Some(t) => (t.clone(), self.study.protocol.start),
            None => (Terrain::flat(), self.starts[e - self.terrains.len()]),
        }
    }

    /// Plays one task. Noise, where the variant has one, is seeded by its seed plus the
    /// episode's index, and applies to the policies that read the state.
    pub fn run_task(&self, task: &Task) -> Result<Played, CoreError> {
        let variant = &self.study.variants.variant[task.variant];
        let robot = &self.robots[task.variant];
        let (terrain, start) = self.episode(task.episode);
        let max_cycles = self.study.protocol.max_cycles;
        let noise = variant.noise.clone().map(|n| Noise { seed: n.seed.wrapping_add(task.episode as u64), ..n });
        let opts = SimOptions::default();
        let played = |r: SimResult| Played {
            score: EpisodeScore::reached(&r.outcome),
            prediction_errors_m: vec![],
            adaptation: None,
        };
        match &self.study.contenders[task.contender] {
            Contender::File { text, .. } => {
                let policy = load(text, None)?.policy;
                let mut policy: Box<dyn Policy> = match noise {
                    Some(n) if !policy.is_open_loop() => Box::new(Noisy::new(policy, &n)),
                    _ => policy,
                };
                Ok(played(policy::play(policy.as_mut(), robot, &terrain, &start, &opts, max_cycles)?))
            }
            Contender::Shielded { text, settings, adapt, .. } => {
                let (settings, nominal) = (MpcSettings { noise: None, ..settings.clone() }, self.study.nominal.clone());
                let file = load(text, None)?.policy;
                let shielded: Box<dyn Policy> = match adapt {
                    Some(a) => {
                        let shield = Adaptive::new(settings, a.clone(), nominal, terrain.clone())?;
                        Box::new(Shielded::new(file, shield))
                    }
                    None => Box::new(Shielded::new(file, ModelPredictive::new(settings, nominal, terrain.clone())?)),
                };
                let mut policy: Box<dyn Policy> = match noise {
                    Some(n) => Box::new(Noisy::new(shielded, &n)),
                    None => shielded,
                };
                Ok(played(policy::play(policy.as_mut(), robot, &terrain, &start, &opts, max_cycles)?))
            }
            Contender::Fixed(hz) => {
                let mut fixed = OpenLoop::new(vec![*hz; max_cycles])?;
                Ok(played(policy::play(&mut fixed, robot, &terrain, &start, &opts, max_cycles)?))
            }
            Contender::ModelPredictive(s) => {
                let settings = MpcSettings { noise, ..s.clone() };
                let mut mpc = ModelPredictive::new(settings, self.study.nominal.clone(), terrain.clone())?;
                let (score, errors) = controlled(
                    |cycle, y| mpc.decide_hz(cycle, y).map(|w| (w, mpc.prediction().copied())),
                    robot,
                    &terrain,
                    start,
                    max_cycles,
                )?;
                Ok(Played { score, prediction_errors_m: errors, adaptation: None })
            }
            Contender::Adaptive(s, a) => {
                let settings = MpcSettings { noise, ..s.clone() };
                let mut c = Adaptive::new(settings, a.clone(), self.study.nominal.clone(), terrain.clone())?;
                let (score, errors) = controlled(
                    |cycle, y| c.decide_hz(cycle, y).map(|w| (w, c.prediction().copied())),
                    robot,
                    &terrain,
                    start,
                    max_cycles,
                )?;
                Ok(Played { score, prediction_errors_m: errors, adaptation: Some(c.record()) })
            }
        }
    }

    /// The document of the study from every task's result, in [`Plan::tasks`]'s order.
    pub fn assemble(&self, results: &[Played]) -> RobustnessDoc {
        let per = self.terrains.len() + self.starts.len();
        let n_c = self.study.contenders.len();
        let variants = self
            .study
            .variants
            .variant
            .iter()
            .enumerate()
            .map(|(v, variant)| {
                let rows = (0..n_c)
                    .map(|c| {
                        let first = (v * n_c + c) * per;
                        let mine = &results[first..first + per];
                        let scores: Vec<EpisodeScore> = mine.iter().map(|p| p.score.clone()).collect();
                        let is_mpc = self.study.contenders[c].is_controller();
                        let fits: Vec<&AdaptRecord> = mine.iter().filter_map(|p| p.adaptation.as_ref()).collect();
                        let errors: Vec<f64> =
                            mine.iter().flat_map(|p| p.prediction_errors_m.iter().copied()).collect();
                        Row {
                            policy: self.study.contenders[c].name(),
                            all: Summary::of(&scores),
                            terrains: Summary::of(&scores[..self.terrains.len()]),
                            starts: Summary::of(&scores[self.terrains.len()..]),
                            prediction_error_m: is_mpc.then(|| ErrorStats::of(&errors)).flatten(),
                            adaptation: AdaptStats::of(&fits),
                            scores,
                        }
                    })
                    .collect();
                VariantRows { variant: variant.clone(), robot: self.variant_params[v].clone(), rows }
            })
            .collect();
        let p = &self.study.protocol;
        RobustnessDoc {
            schema: ROBUSTNESS_SCHEMA.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            test_terrains: self.terrains.iter().zip(p.test_seeds[0]..).map(|(t, s)| TestTerrain::of(s, t)).collect(),
            protocol: p.clone(),
            nominal: self.study.nominal.clone(),
            variants,
        }
    }
}

/// Plays a controller `decide` (the frequency of a cycle from its index and the observed state,
/// and the state it predicts for the cycle's end) on `robot` for at most `max_cycles` cycles: its
/// score and the distance between each predicted and observed hip position, m.
fn controlled(
    mut decide: impl FnMut(usize, &[f64; DIM]) -> Result<(f64, Option<[f64; DIM]>), CoreError>,
    robot: &Robot,
    terrain: &Terrain,
    start: Start,
    max_cycles: usize,
) -> Result<(EpisodeScore, Vec<f64>), CoreError> {
    let mut ep = Episode::new(robot, terrain, start, SimOptions::default())?;
    let mut errors = vec![];
    for cycle in 0..max_cycles {
        let (omega_hz, predicted) = decide(cycle, ep.state())?;
        ep.advance(omega_hz)?;
        if let Some(p) = predicted {
            let y = ep.state();
            errors.push((p[0] - y[0]).hypot(p[1] - y[1]));
        }
        if ep.is_over() {
            break;
        }
    }
    Ok((EpisodeScore::reached(&ep.finish().outcome), errors))
}

/// A state-reading policy fed a noisy observation: Gaussian noise of [`Noise`]'s deviations on
/// every entry of the state, seeded.
struct Noisy {
    inner: Box<dyn Policy>,
    rng: ChaCha8Rng,
    sigma: [f64; DIM],
}

impl Noisy {
    fn new(inner: Box<dyn Policy>, n: &Noise) -> Self {
        Noisy { inner, rng: ChaCha8Rng::seed_from_u64(n.seed), sigma: n.sigma() }
    }
}

impl Policy for Noisy {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        let mut y = *view.state;
        for (x, s) in y.iter_mut().zip(self.sigma) {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            *x += s * z;
        }
        self.inner.decide(&View { state: &y, ..*view })
    }

    fn max_cycles(&self) -> Option<usize> {
        self.inner.max_cycles()
    }
}

/// Statistics of episodes: leg cycles and distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Episodes.
    pub n: usize,
    /// Median leg cycles (the mean of the middle two for an even count; `median_steps` before
    /// `hopper.robustness/2`, as are the next two's `mean_steps`, `min_steps`: still read).
    #[serde(alias = "median_steps")]
    pub median_cycles: f64,
    /// Mean leg cycles.
    #[serde(alias = "mean_steps")]
    pub mean_cycles: f64,
    /// Fewest leg cycles.
    #[serde(alias = "min_steps")]
    pub min_cycles: usize,
    /// Median distance, m.
    pub median_distance_m: f64,
    /// Mean distance, m.
    pub mean_distance_m: f64,
    /// Least distance, m.
    pub min_distance_m: f64,
}

/// The median of sorted values (the mean of the middle two for an even count).
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

impl Summary {
    /// The statistics of `scores` (`None` for none).
    pub fn of(scores: &[EpisodeScore]) -> Option<Self> {
        if scores.is_empty() {
            return None;
        }
        let n = scores.len();
        let mut cycles: Vec<f64> = scores.iter().map(|s| s.cycles as f64).collect();
        let mut dist: Vec<f64> = scores.iter().map(|s| s.distance).collect();
        cycles.sort_by(f64::total_cmp);
        dist.sort_by(f64::total_cmp);
        Some(Summary {
            n,
            median_cycles: median(&cycles),
            mean_cycles: cycles.iter().sum::<f64>() / n as f64,
            min_cycles: scores.iter().map(|s| s.cycles).min().unwrap_or(0),
            median_distance_m: median(&dist),
            mean_distance_m: dist.iter().sum::<f64>() / n as f64,
            min_distance_m: dist[0],
        })
    }
}

/// Statistics of the controller's one-cycle prediction errors of the hip position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Cycles with a prediction.
    pub cycles: usize,
    /// Median error, m.
    pub median_m: f64,
    /// Mean error, m.
    pub mean_m: f64,
    /// 90th percentile (nearest rank), m.
    pub p90_m: f64,
    /// Largest error, m.
    pub max_m: f64,
}

impl ErrorStats {
    /// The statistics of `errors` (m; `None` for none).
    pub fn of(errors: &[f64]) -> Option<Self> {
        if errors.is_empty() {
            return None;
        }
        let mut e = errors.to_vec();
        e.sort_by(f64::total_cmp);
        let n = e.len();
        Some(ErrorStats {
            cycles: n,
            median_m: median(&e),
            mean_m: e.iter().sum::<f64>() / n as f64,
            p90_m: e[(9 * n).div_ceil(10) - 1],
            max_m: e[n - 1],
        })
    }
}

/// What the adapting controller's fits found over a row's episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptStats {
    /// The fitted parameters' names ([`crate::policy::AdaptParam::name`]).
    pub parameters: Vec<String>,
    /// Fits over all episodes.
    pub fits: usize,
    /// Median of each episode's last estimate, per parameter, in its unit.
    pub final_estimate_median: Vec<f64>,
    /// Per parameter, the median over all fits of the Jacobian's column norm: how much a
    /// typical change of it alone moves the residuals.
    pub sensitivity_median: Vec<f64>,
    /// Median over all fits of each singular value of the Jacobian, largest first (per typical
    /// change of a parameter).
    pub singular_values_median: Vec<f64>,
}

impl AdaptStats {
    /// The statistics of `records` (`None` for none, or none with a fit).
    pub fn of(records: &[&AdaptRecord]) -> Option<Self> {
        let first = records.first()?;
        let n = first.parameters.len();
        let fits: Vec<&crate::policy::adaptive::Fit> = records.iter().flat_map(|r| r.fits.iter()).collect();
        if fits.is_empty() {
            return None;
        }
        let med = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            median(&v)
        };
        Some(AdaptStats {
            parameters: first.parameters.clone(),
            fits: fits.len(),
            final_estimate_median: (0..n).map(|i| med(records.iter().map(|r| r.estimate[i]).collect())).collect(),
            sensitivity_median: (0..n).map(|i| med(fits.iter().map(|f| f.sensitivity[i]).collect())).collect(),
            singular_values_median: (0..n)
                .map(|i| med(fits.iter().map(|f| f.singular_values.get(i).copied().unwrap_or(0.0)).collect()))
                .collect(),
        })
    }
}

/// One policy on one variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The policy's label.
    pub policy: String,
    /// Over every episode.
    pub all: Option<Summary>,
    /// Over the test terrains.
    pub terrains: Option<Summary>,
    /// Over the perturbed starts.
    pub starts: Option<Summary>,
    /// The controller's one-cycle prediction error of the hip position (absent for the
    /// other policies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction_error_m: Option<ErrorStats>,
    /// The adapting controller's fits (absent for the other policies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<AdaptStats>,
    /// Every episode's score: the test terrains in seed order, then the starts.
    pub scores: Vec<EpisodeScore>,
}

/// The table of one variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantRows {
    /// The variant as given.
    pub variant: Variant,
    /// The robot it resolves to.
    pub robot: RobotParams,
    /// One row per policy, in the study's order.
    pub rows: Vec<Row>,
}

/// A `hopper.robustness/2` document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessDoc {
    /// [`ROBUSTNESS_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The benchmark's protocol (its test seeds, starts and episode length are used).
    pub protocol: Protocol,
    /// The nominal robot.
    pub nominal: RobotParams,
    /// The test terrains.
    pub test_terrains: Vec<TestTerrain>,
    /// One table per variant, in the variants file's order.
    pub variants: Vec<VariantRows>,
}

impl RobustnessDoc {
    /// The document as JSON, keys sorted.
    pub fn to_json(&self) -> String {
        crate::report::to_sorted_json(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;

    /// Every parameter of `p` by its `section.field` key.
    fn fields(p: &RobotParams) -> BTreeMap<String, serde_json::Value> {
        let doc = serde_json::to_value(p).unwrap();
        let mut out = BTreeMap::new();
        for (s, v) in doc.as_object().unwrap() {
            match v.as_object() {
                Some(o) => out.extend(o.iter().map(|(k, x)| (format!("{s}.{k}"), x.clone()))),
                None => {
                    out.insert(s.clone(), v.clone());
                }
            }
        }
        out.entry("hip.delay_s".into()).or_insert(serde_json::json!(p.hip.delay_s));
        out
    }

    #[test]
    fn a_variant_changes_exactly_the_parameters_it_names() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap().resolved().unwrap();
        let before = fields(&nominal);
        let set = Variants::default_set();
        assert_eq!(set.variant.len(), 9);
        for v in &set.variant {
            let after = fields(&v.robot(&nominal).unwrap());
            let none = toml::Table::new();
            let named = flat_keys(v.scale.as_ref().unwrap_or(&none));
            let flat = flat_keys(v.robot.as_ref().unwrap_or(&none));
            let changed: Vec<&String> = before.keys().filter(|k| before[*k] != after[*k]).collect();
            let names: Vec<&String> = named.keys().chain(flat.keys()).collect();
            let mut names = names;
            names.sort();
            assert_eq!(changed, names, "{}", v.name);
            for (k, f) in &named {
                let (b, a) = (before[k].as_f64().unwrap(), after[k].as_f64().unwrap());
                assert_eq!(a, b * f.as_float().unwrap(), "{}: {k}", v.name);
            }
            for (k, x) in &flat {
                assert_eq!(after[k].as_f64(), x.as_float(), "{}: {k}", v.name);
            }
        }
        // The scaled masses scale the inertias too, and the delay is 20 ms.
        let heavy = set.variant[1].robot(&nominal).unwrap();
        assert!((heavy.mass.i1.unwrap() / nominal.mass.i1.unwrap() - 1.1).abs() < 1e-12);
        assert_eq!(set.variant[6].robot(&nominal).unwrap().hip.delay_s, 0.02);
        assert!(set.variant[7].noise.is_some() && set.variant[0].noise.is_none());
    }

    /// A toy study: the nominal robot and hip gains −30 %, the floor and a depth-1 controller,
    /// one test terrain and one start, 3 cycles.
    fn toy() -> Plan {
        let variants = Variants::from_toml_str(
            "[[variant]]\nname = \"nominal\"\n[[variant]]\nname = \"weak hip\"\n[variant.scale]\nhip.kp = 0.7\nhip.kd = 0.7\n",
        )
        .unwrap();
        let protocol = Protocol {
            test_seeds: [1000, 1000],
            max_cycles: 3,
            start_y0: vec![0.03],
            start_xdot0: vec![0.1],
            ..Protocol::default()
        };
        let mpc = MpcSettings { depth: 1, ..MpcSettings::default() };
        let contenders = vec![Contender::Fixed(FLOOR_HZ), Contender::ModelPredictive(mpc)];
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        Plan::new(Study { nominal, variants, contenders, protocol }).unwrap()
    }

    #[test]
    fn the_controller_predicts_the_nominal_robot_exactly_and_not_a_weaker_hip() {
        let plan = toy();
        assert_eq!(plan.tasks().len(), 2 * 2 * 2);
        let results: Vec<Played> = plan.tasks().iter().map(|t| plan.run_task(t).unwrap()).collect();
        let doc = plan.assemble(&results);
        assert_eq!(doc.schema, ROBUSTNESS_SCHEMA);
        let (nominal, weak) = (&doc.variants[0].rows[1], &doc.variants[1].rows[1]);
        let e0 = nominal.prediction_error_m.as_ref().unwrap();
        assert_eq!((e0.max_m, e0.cycles), (0.0, 6), "{e0:?}");
        assert!(weak.prediction_error_m.as_ref().unwrap().median_m > 1e-4, "{:?}", weak.prediction_error_m);
        assert!(doc.variants[0].rows[0].prediction_error_m.is_none());
        // The floor's row is what simulate gives for 2.7 Hz on each robot.
        let fixed = crate::simulate(
            &plan.robots[1],
            &plan.terrains[0],
            &Start::default(),
            &[FLOOR_HZ; 3],
            &SimOptions::default(),
        )
        .unwrap();
        assert_eq!(doc.variants[1].rows[0].scores[0], EpisodeScore::reached(&fixed.outcome));
        let all = doc.variants[1].rows[0].all.as_ref().unwrap();
        let s = &doc.variants[1].rows[0].scores;
        assert_eq!(all.min_distance_m, s[0].distance.min(s[1].distance));
        // Tasks in any order give the same document.
        let mut shuffled: Vec<(usize, Played)> =
            plan.tasks().iter().enumerate().rev().map(|(i, t)| (i, plan.run_task(t).unwrap())).collect();
        shuffled.sort_by_key(|p| p.0);
        let again: Vec<Played> = shuffled.into_iter().map(|p| p.1).collect();
        assert_eq!(plan.assemble(&again).to_json(), doc.to_json());
    }

    #[test]
    fn noise_reaches_a_state_reading_policy_and_repeats() {
        let noise = Noise { position_m: 0.002, velocity_mps: 0.2, angle_rad: 0.1, rate_radps: 1.0, seed: 3 };
        let mut seen = vec![];
        for seed in [3, 3, 4] {
            let echoed = std::rc::Rc::new(std::cell::Cell::new(0.0));
            let mut p = Noisy::new(Box::new(Echo(echoed.clone())), &Noise { seed, ..noise.clone() });
            let robot = Robot::new(RobotParams::default()).unwrap();
            let y = [0.0; DIM];
            p.decide(&View { cycle: 0, state: &y, robot: &robot, terrain: &Terrain::flat() }).unwrap();
            seen.push(echoed.get());
        }
        assert_eq!(seen[0], seen[1]);
        assert_ne!(seen[0], seen[2]);
        assert!(seen[0] != 0.0 && seen[0].abs() < 10.0 * 0.2, "{seen:?}");
    }

    /// Records the ẋ it observes.
    struct Echo(std::rc::Rc<std::cell::Cell<f64>>);

    impl Policy for Echo {
        fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
            self.0.set(view.state[4]);
            Ok(FLOOR_HZ)
        }
        fn max_cycles(&self) -> Option<usize> {
            None
        }
    }

    #[test]
    fn bad_variants_are_named() {
        let nominal = RobotParams::default();
        let one = |body: &str| {
            let text = format!("[[variant]]\nname = \"v\"\n{body}");
            Variants::from_toml_str(&text).and_then(|s| s.variant[0].robot(&nominal)).unwrap_err().to_string()
        };
        assert!(one("[variant.scale]\nground.mu = 0.7\n").contains("scale.ground.mu = 0.7"));
        assert!(one("[variant.scale]\nground.mu_stick = -1.0\n").contains("scale.ground.mu_stick = -1"));
        assert!(one("[variant.robot]\nhip.delay_s = 0.9\n").contains("hip.delay_s"));
        assert!(one("[variant.robot]\nhip.kp = 1.0\n[variant.scale]\nhip.kp = 0.5\n").contains("also set"));
        let noise =
            "[variant.noise]\nposition_m = 2.0\nvelocity_mps = 0.0\nangle_rad = 0.0\nrate_radps = 0.0\nseed = 1\n";
        assert!(one(noise).contains("noise.position_m = 2"));
        assert!(one("colour = 1\n").contains("colour"));
        assert!(one("[variant.scale]\n").contains("variant \"v\": scale = {}: names no parameter"));
        assert!(one("[variant.robot.hip]\n").contains("variant \"v\": robot = {}"));
        let twice = "[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n";
        assert!(Variants::from_toml_str(twice).unwrap_err().to_string().contains("given twice"));
        assert!(Variants::from_toml_str("variant = []\n").unwrap_err().to_string().contains("at least one"));
    }
}
