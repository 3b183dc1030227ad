//! A small neural network (a multilayer perceptron) over the [`Observation`], played as its
//! `hopper.mlp/3` file records it: the students distilled from the model-predictive controller
//! (`python -m hopper.dagger`) and policies exported from a reinforcement-learning library
//! (`python -m hopper.sb3_export`). `hopper.mlp/1` files (ReLU, no input clip) are still read.
//!
//! The forward pass, per cycle: the observation `o` (its `ahead_m` look-ahead points; none for a
//! blind student; then, where `history_cycles` is above 0, that many past cycles' state entries
//! and frequencies, [`History`]) is standardised, `x_j = (o_j − input_mean_j) / input_scale_j`, and, where the
//! file gives an `input_clip` `c`, clipped to `[−c, c]` (as SB3's `VecNormalize` does); each
//! hidden layer computes `h ← f(W h + b)`, `f` the file's `hidden_activation` (`relu` or
//! `tanh`); the last layer gives one logit per entry of `actions_hz`,
//! `z = W h + b`, and the policy plays the frequency of the largest logit (ties to the lower
//! index). `W` is stored row-major, one row per output unit (`weights[i][j]` multiplies input
//! `j` of output `i`); a trainer whose library stores it input-major (scikit-learn's `coefs_`)
//! transposes it. Only the argmax is played, so a softmax (scikit-learn's `predict`) picks the
//! same action.

use serde::{Deserialize, Serialize};

use super::load::{Loaded, Recorded};
use super::{Policy, View};
use crate::error::{check, CoreError};
use crate::observe::{History, Observation};
use crate::params::RobotParams;
use crate::score::EpisodeScore;
use crate::sim::Start;
use crate::terrain::Terrain;

/// Schema tag of an MLP-policy document (its terrain's level changes under `edge`, its cycles
/// `max_cycles` and its replay's `cycles`; the files written before, `/1` and `/2`, may have
/// `step`, `max_steps` and `steps`, still read).
pub const MLP_SCHEMA: &str = "hopper.mlp/3";
/// The MLP-policy tag before the cycles' keys (`max_steps`, `replay.steps`): still read.
pub const MLP_SCHEMA_V2: &str = "hopper.mlp/2";
/// The first MLP-policy tag (ReLU hidden layers, no input clip, DAgger's `training`): still read.
pub const MLP_SCHEMA_V1: &str = "hopper.mlp/1";

/// Most layers and most units in one layer: a bound on what a file may ask the core to allocate.
const MAX_LAYERS: usize = 16;
const MAX_UNITS: usize = 4096;

/// One fully connected layer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpLayer {
    /// Weights, one row per output unit, each with one entry per input (dimensionless).
    pub weights: Vec<Vec<f64>>,
    /// Biases, one per output unit (dimensionless).
    pub biases: Vec<f64>,
}

/// The network and what it reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpPolicy {
    /// The observation's look-ahead distances, m (see [`Observation::new`]; empty: blind).
    pub ahead_m: Vec<f64>,
    /// Past cycles the input also reads ([`History`]; 0..=8, 0: none, left out of the file).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub history_cycles: usize,
    /// Mean subtracted from each observation entry, in its unit (m, m/s, rad, rad/s).
    pub input_mean: Vec<f64>,
    /// Scale each centred entry is divided by, in its unit; finite and positive.
    pub input_scale: Vec<f64>,
    /// Where each standardised entry is clipped, `[−input_clip, input_clip]` (dimensionless;
    /// finite and positive; `None`: not clipped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_clip: Option<f64>,
    /// Activation of every hidden layer: `relu` or `tanh` (the output layer has none).
    pub hidden_activation: String,
    /// The layers, input to output; the last has one unit per action.
    pub layers: Vec<MlpLayer>,
    /// The frequency of each output unit, Hz.
    pub actions_hz: Vec<f64>,
}

/// How a network was trained, as its trainer records it: by imitation (`labelled_states`,
/// `rounds`) or by reinforcement learning (`algorithm`, `cycles`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpTraining {
    /// The library and model, in words (`scikit-learn 1.5.2 MLPClassifier`).
    pub library: String,
    /// The learning algorithm, in words (`PPO`), where the trainer names one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    /// The trainer's settings, for the record.
    pub settings: serde_json::Map<String, serde_json::Value>,
    /// States labelled by the expert and trained on (imitation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labelled_states: Option<u64>,
    /// DAgger rounds (1: behaviour cloning alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<u64>,
    /// Environment steps (motor cycles) trained on, over all environments (reinforcement learning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles: Option<u64>,
}

/// Observations recorded by the trainer with the action its own library chose for each
/// (`hopper.mlp/2` on): a reader's play of the network must choose the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpLibraryActions {
    /// How the actions were computed, in words (`stable-baselines3 2.4.0 PPO.predict(deterministic=True)`).
    pub library: String,
    /// Where the observations were recorded, in words.
    pub recorded_on: String,
    /// The observation vectors, as [`Observation::observe`] writes them (its units).
    pub observations: Vec<Vec<f64>>,
    /// The library's action for each, an index into `actions_hz`.
    pub actions: Vec<usize>,
    /// The episodes they are the cycle-start observations of, in order.
    pub episodes: Vec<MlpRecordedEpisode>,
}

/// One recorded episode: the library's policy played on a benchmark training terrain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpRecordedEpisode {
    /// The benchmark training terrain's generator seed (`hopper.benchmark_protocol`).
    pub terrain_seed: u64,
    /// Start height of the foot, m.
    pub y0: f64,
    /// Start forward speed, m/s.
    pub xdot0: f64,
    /// Cycles it played (the observations it contributes, the failing cycle's included).
    pub cycles: usize,
}

/// A `hopper.mlp/3` (or `/2`, `/1`) document: a network, where it was recorded, (optionally) its
/// replay and the actions its training library chose on recorded observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpDoc {
    /// [`MLP_SCHEMA`] (or [`MLP_SCHEMA_V2`], [`MLP_SCHEMA_V1`]).
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The robot it was trained on.
    pub robot: RobotParams,
    /// The terrain a replay runs on unless told otherwise.
    pub terrain: Terrain,
    /// The start a replay runs from unless told otherwise.
    pub start: Start,
    /// Motor cycles per episode (the benchmark: 50; `max_steps` before `hopper.mlp/3`, still
    /// read).
    #[serde(alias = "max_steps")]
    pub max_cycles: usize,
    /// The network.
    pub policy: MlpPolicy,
    /// Its training.
    pub training: MlpTraining,
    /// The policy played on `terrain` from `start`, where the trainer recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<EpisodeScore>,
    /// The training library's own actions on recorded observations (`hopper.mlp/2` on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub library_actions: Option<MlpLibraryActions>,
}

impl MlpDoc {
    /// Parses and checks an MLP-policy document (schema, network, `max_cycles` in 1..=100000,
    /// the recorded library actions' shapes; a `/1` file has what `/1` had: ReLU, no input
    /// clip, DAgger's `training`, no library actions). Errors name the field
    /// (`policy.layers[1].weights[3]`).
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let doc: MlpDoc = serde_json::from_str(text).map_err(|e| CoreError::parse("mlp policy", e))?;
        if ![MLP_SCHEMA, MLP_SCHEMA_V2, MLP_SCHEMA_V1].contains(&doc.schema.as_str()) {
            return Err(CoreError::invalid(
                "schema",
                &doc.schema,
                &format!("expected {MLP_SCHEMA}, {MLP_SCHEMA_V2} or {MLP_SCHEMA_V1}"),
            ));
        }
        let net = doc.policy.network()?;
        if doc.schema == MLP_SCHEMA_V1 {
            doc.check_v1()?;
        }
        if doc.max_cycles == 0 || doc.max_cycles > 100_000 {
            return Err(CoreError::invalid("max_cycles", doc.max_cycles, "must be in 1..=100000"));
        }
        if let Some(rec) = &doc.library_actions {
            if rec.observations.len() != rec.actions.len() {
                return Err(CoreError::invalid(
                    "library_actions.actions",
                    format!("{} entries", rec.actions.len()),
                    &format!("needs one per observation: {}", rec.observations.len()),
                ));
            }
            let cycles: usize = rec.episodes.iter().map(|e| e.cycles).sum();
            if cycles != rec.observations.len() {
                return Err(CoreError::invalid(
                    "library_actions.episodes",
                    format!("{cycles} cycles in all"),
                    &format!("needs one per observation: {}", rec.observations.len()),
                ));
            }
            let n = net.inputs();
            for (k, (o, &a)) in rec.observations.iter().zip(&rec.actions).enumerate() {
                if o.len() != n {
                    return Err(CoreError::invalid(
                        &format!("library_actions.observations[{k}]"),
                        format!("{} entries", o.len()),
                        &format!("needs one per observation entry: {n}"),
                    ));
                }
                for (j, &v) in o.iter().enumerate() {
                    check(&format!("library_actions.observations[{k}][{j}]"), v, true, "")?;
                }
                if a >= doc.policy.actions_hz.len() {
                    return Err(CoreError::invalid(
                        &format!("library_actions.actions[{k}]"),
                        a,
                        &format!("must index actions_hz: 0..{}", doc.policy.actions_hz.len()),
                    ));
                }
            }
        }
        Ok(doc)
    }

    /// A `hopper.mlp/1` file holds only what that tag had.
    fn check_v1(&self) -> Result<(), CoreError> {
        let why = format!("a {MLP_SCHEMA_V1} file has none (write {MLP_SCHEMA})");
        if let Some(c) = self.policy.input_clip {
            return Err(CoreError::invalid("policy.input_clip", c, &why));
        }
        if self.policy.hidden_activation != "relu" {
            return Err(CoreError::invalid(
                "policy.hidden_activation",
                &self.policy.hidden_activation,
                &format!("a {MLP_SCHEMA_V1} file's is \"relu\" (write {MLP_SCHEMA})"),
            ));
        }
        let t = &self.training;
        if t.labelled_states.is_none() || t.rounds.is_none() {
            let field = if t.labelled_states.is_none() { "training.labelled_states" } else { "training.rounds" };
            return Err(CoreError::invalid(field, "missing", &format!("a {MLP_SCHEMA_V1} file records it")));
        }
        for (field, present) in [
            ("training.algorithm", t.algorithm.is_some()),
            ("training.cycles", t.cycles.is_some()),
            ("library_actions", self.library_actions.is_some()),
        ] {
            if present {
                return Err(CoreError::invalid(field, "present", &why));
            }
        }
        Ok(())
    }

    /// The indices of the recorded observations where the network's action differs from the
    /// library's (empty: it plays as the library did; also empty where none are recorded).
    pub fn library_mismatches(&self) -> Result<Vec<usize>, CoreError> {
        let net = self.policy.network()?;
        let Some(rec) = &self.library_actions else { return Ok(vec![]) };
        Ok(rec
            .observations
            .iter()
            .zip(&rec.actions)
            .enumerate()
            .filter(|(_, (o, &a))| net.action(o) != a)
            .map(|(k, _)| k)
            .collect())
    }
}

/// Whether a count is zero (a default left out of a file).
fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl MlpPolicy {
    /// Checks the network's shapes and values and builds it. Errors name the field.
    pub fn network(&self) -> Result<Mlp, CoreError> {
        let observation = Observation::new(self.ahead_m.clone())
            .map_err(|e| CoreError::invalid("policy.ahead_m", format!("{:?}", self.ahead_m), &e.to_string()))?;
        let history = History::new(self.history_cycles)
            .map_err(|e| CoreError::invalid("policy.history_cycles", self.history_cycles, &e.to_string()))?;
        let n = observation.len() + history.len();
        for (field, v) in [("policy.input_mean", &self.input_mean), ("policy.input_scale", &self.input_scale)] {
            if v.len() != n {
                return Err(CoreError::invalid(
                    field,
                    format!("{} entries", v.len()),
                    &format!(
                        "needs one per observation entry: {n} (7 state entries + {} ahead + {} of history)",
                        self.ahead_m.len(),
                        history.len()
                    ),
                ));
            }
        }
        for (j, &m) in self.input_mean.iter().enumerate() {
            check(&format!("policy.input_mean[{j}]"), m, true, "")?;
        }
        for (j, &s) in self.input_scale.iter().enumerate() {
            check(&format!("policy.input_scale[{j}]"), s, s > 0.0, "must be finite and positive")?;
        }
        let activation = match self.hidden_activation.as_str() {
            "relu" => Activation::Relu,
            "tanh" => Activation::Tanh,
            other => return Err(CoreError::invalid("policy.hidden_activation", other, "must be \"relu\" or \"tanh\"")),
        };
        if let Some(c) = self.input_clip {
            check("policy.input_clip", c, c > 0.0, "must be finite and positive")?;
        }
        crate::sim::check_policy(&self.actions_hz)
            .map_err(|e| CoreError::invalid("policy.actions_hz", format!("{:?}", self.actions_hz), &e.to_string()))?;
        if self.actions_hz.len() > MAX_UNITS {
            return Err(CoreError::invalid("policy.actions_hz", self.actions_hz.len(), "too many actions"));
        }
        if self.layers.is_empty() || self.layers.len() > MAX_LAYERS {
            return Err(CoreError::invalid(
                "policy.layers",
                format!("{} layers", self.layers.len()),
                &format!("needs 1..={MAX_LAYERS}"),
            ));
        }
        let mut inputs = n;
        let mut layers = Vec::with_capacity(self.layers.len());
        for (l, layer) in self.layers.iter().enumerate() {
            let at = format!("policy.layers[{l}]");
            let outputs = layer.weights.len();
            let last = l + 1 == self.layers.len();
            if last && outputs != self.actions_hz.len() {
                return Err(CoreError::invalid(
                    &format!("{at}.weights"),
                    format!("{outputs} rows"),
                    &format!("the last layer needs one row per action: {}", self.actions_hz.len()),
                ));
            }
            if outputs == 0 || outputs > MAX_UNITS {
                return Err(CoreError::invalid(
                    &format!("{at}.weights"),
                    format!("{outputs} rows"),
                    &format!("needs 1..={MAX_UNITS}"),
                ));
            }
            if layer.biases.len() != outputs {
                return Err(CoreError::invalid(
                    &format!("{at}.biases"),
                    format!("{} entries", layer.biases.len()),
                    &format!("needs one per row of weights: {outputs}"),
                ));
            }
            for (i, row) in layer.weights.iter().enumerate() {
                if row.len() != inputs {
                    return Err(CoreError::invalid(
                        &format!("{at}.weights[{i}]"),
                        format!("{} entries", row.len()),
                        &format!("needs one per input of the layer: {inputs}"),
                    ));
                }
                for (j, &w) in row.iter().enumerate() {
                    check(&format!("{at}.weights[{i}][{j}]"), w, true, "")?;
                }
            }
            for (i, &b) in layer.biases.iter().enumerate() {
                check(&format!("{at}.biases[{i}]"), b, true, "")?;
            }
            layers.push(Dense { inputs, weights: layer.weights.concat(), biases: layer.biases.clone() });
            inputs = outputs;
        }
        Ok(Mlp {
            observation,
            history,
            mean: self.input_mean.clone(),
            scale: self.input_scale.clone(),
            clip: self.input_clip,
            activation,
            layers,
        })
    }
}

/// A hidden layer's activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Activation {
    /// `max(0, v)`.
    Relu,
    /// `tanh(v)`.
    Tanh,
}

/// A checked layer: its weights flattened row-major.
#[derive(Debug, Clone)]
struct Dense {
    inputs: usize,
    weights: Vec<f64>,
    biases: Vec<f64>,
}

impl Dense {
    /// `W x + b`, each row summed in input order, the bias added last.
    fn apply(&self, x: &[f64]) -> Vec<f64> {
        let rows = self.weights.chunks_exact(self.inputs);
        rows.zip(&self.biases).map(|(row, b)| row.iter().zip(x).fold(0.0, |z, (w, v)| z + w * v) + b).collect()
    }
}

/// A checked network, ready to evaluate ([`MlpPolicy::network`]).
#[derive(Debug, Clone)]
pub struct Mlp {
    observation: Observation,
    /// The past it reads, empty of cycles (each player keeps its own copy).
    history: History,
    mean: Vec<f64>,
    scale: Vec<f64>,
    clip: Option<f64>,
    activation: Activation,
    layers: Vec<Dense>,
}

impl Mlp {
    /// The observation it reads.
    pub fn observation(&self) -> &Observation {
        &self.observation
    }

    /// Entries of its input: the observation's and the history's.
    pub fn inputs(&self) -> usize {
        self.observation.len() + self.history.len()
    }

    /// The logits of observation vector `obs` (as [`Observation::observe`] writes it), one per
    /// action.
    pub fn logits(&self, obs: &[f64]) -> Vec<f64> {
        let mut h: Vec<f64> = obs.iter().zip(&self.mean).zip(&self.scale).map(|((o, m), s)| (o - m) / s).collect();
        if let Some(c) = self.clip {
            h.iter_mut().for_each(|v| *v = v.clamp(-c, c));
        }
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            h = layer.apply(&h);
            if l < last {
                match self.activation {
                    Activation::Relu => h.iter_mut().for_each(|v| *v = v.max(0.0)),
                    Activation::Tanh => h.iter_mut().for_each(|v| *v = v.tanh()),
                }
            }
        }
        h
    }

    /// The index of the action it plays for `obs`: the largest logit, ties to the lower index.
    pub fn action(&self, obs: &[f64]) -> usize {
        let z = self.logits(obs);
        let mut best = 0;
        for (i, &v) in z.iter().enumerate() {
            if v > z[best] {
                best = i;
            }
        }
        best
    }
}

/// An MLP policy: each cycle's frequency from the observation at its start (and, for a network
/// with `history_cycles`, the episode's last cycles, which it records as it plays).
#[derive(Debug, Clone)]
pub struct MlpStudent {
    net: Mlp,
    actions_hz: Vec<f64>,
    max_cycles: Option<usize>,
    /// The cycles of this episode it has played, for a network that reads them.
    history: History,
    /// The input vector, reused from cycle to cycle.
    obs: Vec<f64>,
}

impl MlpStudent {
    /// Checks `policy` ([`MlpPolicy::network`]); it plays at most `max_cycles` cycles (`None`:
    /// as many as the caller allows).
    pub fn new(policy: &MlpPolicy, max_cycles: Option<usize>) -> Result<Self, CoreError> {
        let net = policy.network()?;
        let history = net.history.clone();
        Ok(MlpStudent { net, actions_hz: policy.actions_hz.clone(), max_cycles, history, obs: vec![] })
    }

    /// The index into `actions_hz` it plays from state `y` of `robot` over `terrain`; cycle 0
    /// begins a new episode, and the cycle is recorded as played.
    pub fn action(&mut self, view: &View<'_>) -> usize {
        if view.cycle == 0 {
            self.history.clear();
        }
        self.net.observation.observe(view.robot, view.terrain, view.state, &mut self.obs);
        self.history.append_to(&mut self.obs);
        let a = self.net.action(&self.obs);
        self.history.record(&self.obs, self.actions_hz[a]);
        a
    }

    /// The cycle it last decided was played at `omega_hz` Hz (another policy's choice): its
    /// history records that frequency in place of its own.
    pub fn played(&mut self, omega_hz: f64) {
        self.history.set_last_omega(omega_hz);
    }

    /// Whether its input holds past cycles.
    pub fn reads_history(&self) -> bool {
        !self.history.is_empty()
    }

    /// Its input at the last decision: the observation, then the past cycles it read.
    pub fn input(&self) -> &[f64] {
        &self.obs
    }
}

impl Policy for MlpStudent {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        let a = self.action(view);
        Ok(self.actions_hz[a])
    }

    fn max_cycles(&self) -> Option<usize> {
        self.max_cycles
    }

    fn played(&mut self, omega_hz: f64) {
        MlpStudent::played(self, omega_hz);
    }
}

/// A `hopper.mlp/3` (or `/2`, `/1`) file: its network, for its `max_cycles` cycles. It holds one policy, so a run
/// may not be asked for.
pub(super) fn read(text: &str, run: Option<usize>) -> Result<Loaded, CoreError> {
    if let Some(r) = run {
        return Err(CoreError::invalid("run", r, &format!("a {MLP_SCHEMA} file holds one policy; drop '#{r}'")));
    }
    let doc = MlpDoc::from_json(text)?;
    Ok(Loaded {
        kind: "mlp",
        policy: Box::new(MlpStudent::new(&doc.policy, Some(doc.max_cycles))?),
        run: None,
        recorded: Recorded {
            robot: doc.robot,
            terrain: doc.terrain,
            start: doc.start,
            distance: doc.replay.map(|r| r.distance),
            training_episodes: None,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::to_json;
    use crate::sim::{Robot, SimOptions};

    /// A one-hidden-layer network whose first hidden unit reads `xdot` (entry 1): action 1
    /// when ẋ > 0.05 m/s, else action 0.
    fn policy() -> MlpPolicy {
        let mut hidden = vec![vec![0.0; 7]; 2];
        hidden[0][1] = 1.0;
        MlpPolicy {
            ahead_m: vec![],
            history_cycles: 0,
            input_mean: vec![0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
            input_scale: vec![1.0; 7],
            input_clip: None,
            hidden_activation: "relu".into(),
            layers: vec![
                MlpLayer { weights: hidden, biases: vec![0.0, 0.0] },
                MlpLayer { weights: vec![vec![0.0, 0.0], vec![1.0, 0.0]], biases: vec![0.0, 0.0] },
            ],
            actions_hz: vec![2.5, 2.9],
        }
    }

    fn doc(policy: MlpPolicy) -> MlpDoc {
        MlpDoc {
            schema: MLP_SCHEMA.into(),
            version: "test".into(),
            robot: RobotParams::default(),
            terrain: Terrain::flat(),
            start: Start::default(),
            max_cycles: 6,
            policy,
            training: MlpTraining {
                library: "by hand".into(),
                algorithm: None,
                settings: Default::default(),
                labelled_states: Some(0),
                rounds: Some(0),
                cycles: None,
            },
            replay: None,
            library_actions: None,
        }
    }

    #[test]
    fn the_network_reads_the_state_and_ties_go_to_the_lower_action() {
        let net = policy().network().unwrap();
        let mut obs = vec![0.0; 7];
        obs[1] = 0.3;
        assert_eq!(net.logits(&obs), [0.0, 0.25]);
        assert_eq!(net.action(&obs), 1);
        obs[1] = 0.05; // both logits 0: the lower index
        assert_eq!(net.action(&obs), 0);
        obs[1] = -1.0; // relu clips the hidden unit: both logits 0 again
        assert_eq!(net.logits(&obs), [0.0, 0.0]);
    }

    #[test]
    fn a_file_of_revision_2_reads_its_older_keys() {
        let mut d = doc(policy());
        d.replay = Some(EpisodeScore { distance: 1.25, cycles: 6, outcome: Some(crate::sim::Status::Completed) });
        let text = to_json(&d);
        assert!(text.contains("\"max_cycles\":6") && text.contains("\"cycles\":6,\"outcome\""), "{text}");
        let old = text
            .replace(MLP_SCHEMA, MLP_SCHEMA_V2)
            .replace("\"max_cycles\":", "\"max_steps\":")
            .replace("\"cycles\":6,\"outcome\"", "\"steps\":6,\"outcome\"");
        let read = MlpDoc::from_json(&old).unwrap();
        assert_eq!(MlpDoc { schema: MLP_SCHEMA.into(), ..read }, d);
        let e = MlpDoc::from_json(&text.replace(MLP_SCHEMA, "hopper.mlp/9")).unwrap_err().to_string();
        assert!(e.contains("expected hopper.mlp/3, hopper.mlp/2 or hopper.mlp/1"), "{e}");
    }

    #[test]
    fn a_file_plays_what_its_network_decides_and_a_damaged_one_is_refused_by_field() {
        let text = to_json(&doc(policy()));
        let l = super::super::load(&text, None).unwrap();
        assert_eq!((l.kind, l.run, l.is_open_loop(), l.policy.max_cycles()), ("mlp", None, false, Some(6)));
        let robot = Robot::new(RobotParams::default()).unwrap();
        let (terrain, start) = (Terrain::flat(), Start { y0: 0.03, xdot0: 0.2 });
        let mut student = l.policy;
        let opts = SimOptions::default();
        let res = super::super::play(student.as_mut(), &robot, &terrain, &start, &opts, 100).unwrap();
        // Each cycle's frequency is the network's choice from the state at its start.
        let mut y = *crate::sim::Episode::new(&robot, &terrain, start, opts).unwrap().state();
        let mut obs = vec![];
        let net = policy().network().unwrap();
        for (k, c) in res.cycles.iter().enumerate() {
            net.observation().observe(&robot, &terrain, &y, &mut obs);
            assert_eq!(c.omega_hz, [2.5, 2.9][net.action(&obs)], "cycle {k}");
            let omegas: Vec<f64> = res.cycles[..=k].iter().map(|c| c.omega_hz).collect();
            y = crate::simulate(&robot, &terrain, &start, &omegas, &opts).unwrap().final_state;
        }
        assert!(super::super::load(&text, Some(0)).err().unwrap().to_string().starts_with("run = 0: "));
        let refused = |p: MlpPolicy| MlpDoc::from_json(&to_json(&doc(p))).unwrap_err().to_string();
        let mut p = policy();
        p.layers[0].weights[1].pop();
        assert!(refused(p).starts_with("policy.layers[0].weights[1] = 6 entries"));
        let mut p = policy();
        p.layers[1].weights.pop();
        p.layers[1].biases.pop();
        assert!(refused(p).starts_with("policy.layers[1].weights = 1 rows"));
        let mut p = policy();
        p.layers[0].biases.push(0.0);
        assert!(refused(p).starts_with("policy.layers[0].biases = 3 entries"));
        let mut p = policy();
        p.input_scale[4] = 0.0;
        assert!(refused(p).starts_with("policy.input_scale[4] = 0"));
        let mut p = policy();
        p.input_mean.push(0.0);
        assert!(refused(p).starts_with("policy.input_mean = 8 entries"));
        let mut p = policy();
        p.hidden_activation = "sigmoid".into();
        assert!(refused(p).starts_with("policy.hidden_activation = sigmoid"));
        let mut p = policy();
        p.input_clip = Some(-1.0);
        assert!(refused(p).starts_with("policy.input_clip = -1"));
        let e = MlpDoc::from_json(&text.replace("[1.0,0.0]]", "[1e999,0.0]]")).unwrap_err().to_string();
        assert!(e.starts_with("mlp policy: "), "{e}");
        let e = MlpDoc::from_json(&text.replace(MLP_SCHEMA, "hopper.mlp/0")).unwrap_err().to_string();
        assert!(e.starts_with("schema = hopper.mlp/0"), "{e}");
    }

    /// A network of the last cycle's frequency alone (input 14, `past1_omega_hz`): action 1
    /// (2.9 Hz) where it was below 2.6 Hz, none run yet included, else action 0 (2.5 Hz).
    fn remembering() -> MlpPolicy {
        let mut w = vec![vec![0.0; 15]; 2];
        w[1][14] = -1.0;
        MlpPolicy {
            history_cycles: 1,
            input_mean: vec![0.0; 15],
            input_scale: vec![1.0; 15],
            layers: vec![MlpLayer { weights: w, biases: vec![0.0, 2.6] }],
            ..policy()
        }
    }

    #[test]
    fn a_network_with_history_reads_its_own_last_cycle_and_forgets_it_between_episodes() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let (terrain, start, opts) = (Terrain::flat(), Start { y0: 0.03, xdot0: 0.1 }, SimOptions::default());
        let mut student = MlpStudent::new(&remembering(), None).unwrap();
        for episode in 0..2 {
            let res = super::super::play(&mut student, &robot, &terrain, &start, &opts, 5).unwrap();
            let played: Vec<f64> = res.cycles.iter().map(|c| c.omega_hz).collect();
            assert_eq!(played, [2.9, 2.5, 2.9, 2.5, 2.9], "episode {episode}");
        }
        // The input: the observation, then the last cycle's seven state entries and frequency.
        let mut ep = crate::sim::Episode::new(&robot, &terrain, start, opts).unwrap();
        let net = remembering().network().unwrap();
        let mut first = vec![];
        net.observation().observe(&robot, &terrain, ep.state(), &mut first);
        ep.advance(2.9).unwrap();
        let view = View { cycle: 1, state: ep.state(), robot: &robot, terrain: &terrain };
        let mut s = MlpStudent::new(&remembering(), None).unwrap();
        s.action(&View { cycle: 0, state: &[0.0, 0.03, 0.0, 2.1, 0.1, 0.0, 0.0, 0.0], ..view });
        s.history.clear();
        s.history.record(&first, 2.9);
        assert_eq!(s.action(&view), 0);
        assert_eq!((s.obs.len(), &s.obs[7..14], s.obs[14]), (15, &first[..], 2.9));
        let mut p = remembering();
        p.history_cycles = 9;
        let e = MlpDoc::from_json(&to_json(&doc(p))).unwrap_err().to_string();
        assert!(e.starts_with("policy.history_cycles = 9"), "{e}");
        let mut p = remembering();
        p.history_cycles = 2;
        let e = MlpDoc::from_json(&to_json(&doc(p))).unwrap_err().to_string();
        assert!(e.starts_with("policy.input_mean = 15 entries") && e.contains("16 of history"), "{e}");
        assert!(!to_json(&doc(policy())).contains("history_cycles"), "a file without history stays as it was");
    }

    /// The committed SB3 exports (the `hopper.mlp/2` or `/3` files of `examples/policies/` that record
    /// library actions, written by `python -m hopper.sb3_export`): the network as the core plays
    /// it picks the library's own action on every one of the 1,000 or more states recorded.
    #[test]
    fn the_committed_sb3_exports_play_what_the_library_chose() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/policies");
        let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
        files.sort();
        let mut exports = 0;
        for f in files {
            let doc = MlpDoc::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
            let Some(rec) = doc.library_actions.as_ref() else { continue };
            exports += 1;
            // Written as /2 (before the cycles' keys) or /3: either is read.
            assert!([MLP_SCHEMA, MLP_SCHEMA_V2].contains(&doc.schema.as_str()), "{}", f.display());
            assert_eq!(doc.policy.hidden_activation, "tanh");
            assert!(rec.actions.len() >= 1000, "{}: {} states", f.display(), rec.actions.len());
            assert!(rec.actions.iter().any(|&a| a != rec.actions[0]), "{}: one action only", f.display());
            assert_eq!(doc.library_mismatches().unwrap(), Vec::<usize>::new(), "{}", f.display());
        }
        assert!(exports >= 1, "no SB3 export in {}", dir.display());
    }

    #[test]
    fn tanh_and_the_input_clip_shape_the_logits() {
        let mut p = policy();
        p.hidden_activation = "tanh".into();
        let mut obs = vec![0.0; 7];
        obs[1] = 0.3; // x = 0.25: tanh(0.25) = 0.2449…
        assert_eq!(p.network().unwrap().logits(&obs), [0.0, 0.25f64.tanh()]);
        obs[1] = -1.0; // tanh keeps the sign that relu clips: action 0 now wins
        let net = p.network().unwrap();
        assert_eq!(net.logits(&obs), [0.0, (-1.05f64).tanh()]);
        assert_eq!(net.action(&obs), 0);
        p.input_clip = Some(0.1); // x = -1.05 clipped to -0.1 before the layer
        assert_eq!(p.network().unwrap().logits(&obs), [0.0, (-0.1f64).tanh()]);
        obs[1] = 5.0;
        assert_eq!(p.network().unwrap().logits(&obs), [0.0, 0.1f64.tanh()]);
    }

    #[test]
    fn a_v1_file_is_read_with_what_v1_had_and_library_actions_are_checked() {
        let mut d = doc(policy());
        d.schema = MLP_SCHEMA_V1.into();
        let text = to_json(&d);
        assert_eq!(super::super::load(&text, None).unwrap().kind, "mlp");
        // The committed DAgger student, written by the real trainer at /1, still plays.
        let student =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/policies/dagger-student-blind.json");
        let old = MlpDoc::from_json(&std::fs::read_to_string(student).unwrap()).unwrap();
        assert_eq!((old.schema.as_str(), old.training.rounds.is_some()), (MLP_SCHEMA_V1, true));
        let refused = |d: &MlpDoc| MlpDoc::from_json(&to_json(d)).unwrap_err().to_string();
        let mut v1 = d.clone();
        v1.policy.hidden_activation = "tanh".into();
        assert!(refused(&v1).starts_with("policy.hidden_activation = tanh: a hopper.mlp/1 file's is \"relu\""));
        let mut v1 = d.clone();
        v1.policy.input_clip = Some(10.0);
        assert!(refused(&v1).starts_with("policy.input_clip = 10: a hopper.mlp/1 file has none"));
        let mut v1 = d.clone();
        v1.training.rounds = None;
        assert!(refused(&v1).starts_with("training.rounds = missing"));
        let mut v1 = d.clone();
        v1.training.cycles = Some(5);
        assert!(refused(&v1).starts_with("training.cycles = present"));
        // A /2 file: the library's actions are what the network plays, or the mismatches say where.
        let mut d2 = doc(policy());
        let (mut slow, mut fast) = (vec![0.0; 7], vec![0.0; 7]);
        slow[1] = -0.2;
        fast[1] = 0.4;
        d2.library_actions = Some(MlpLibraryActions {
            library: "by hand".into(),
            recorded_on: "two states".into(),
            observations: vec![slow.clone(), fast.clone(), fast.clone()],
            actions: vec![0, 1, 0],
            episodes: vec![MlpRecordedEpisode { terrain_seed: 0, y0: 0.03, xdot0: 0.0, cycles: 3 }],
        });
        let read = MlpDoc::from_json(&to_json(&d2)).unwrap();
        assert_eq!(read.library_mismatches().unwrap(), [2]);
        let mut bad = d2.clone();
        bad.library_actions.as_mut().unwrap().actions[1] = 2;
        assert!(refused(&bad).starts_with("library_actions.actions[1] = 2"));
        let mut bad = d2.clone();
        bad.library_actions.as_mut().unwrap().observations[2].pop();
        assert!(refused(&bad).starts_with("library_actions.observations[2] = 6 entries"));
        let mut bad = d2.clone();
        bad.library_actions.as_mut().unwrap().actions.pop();
        assert!(refused(&bad).starts_with("library_actions.actions = 2 entries"));
        let mut bad = d2.clone();
        bad.library_actions.as_mut().unwrap().episodes[0].cycles = 2;
        assert!(refused(&bad).starts_with("library_actions.episodes = 2 cycles in all"));
        let mut v1 = d2;
        v1.schema = MLP_SCHEMA_V1.into();
        assert!(refused(&v1).starts_with("library_actions = present"));
    }
}
