//! A small neural network (a multilayer perceptron) over the [`Observation`], played as its
//! `hopper.mlp/1` file records it: the students distilled from the model-predictive controller
//! (`python -m hopper.dagger`).
//!
//! The forward pass, per cycle: the observation `o` (its `ahead_m` look-ahead points; none for a
//! blind student) is standardised, `x_j = (o_j − input_mean_j) / input_scale_j`; each hidden
//! layer computes `h ← relu(W h + b)`; the last layer gives one logit per entry of `actions_hz`,
//! `z = W h + b`, and the policy plays the frequency of the largest logit (ties to the lower
//! index). `W` is stored row-major, one row per output unit (`weights[i][j]` multiplies input
//! `j` of output `i`); a trainer whose library stores it input-major (scikit-learn's `coefs_`)
//! transposes it. Only the argmax is played, so a softmax (scikit-learn's `predict`) picks the
//! same action.

use serde::{Deserialize, Serialize};

use super::load::{Loaded, Recorded};
use super::{Policy, View};
use crate::campaign::GreedyResult;
use crate::error::{check, CoreError};
use crate::observe::Observation;
use crate::params::RobotParams;
use crate::sim::Start;
use crate::terrain::Terrain;

/// Schema tag of an MLP-policy document.
pub const MLP_SCHEMA: &str = "hopper.mlp/1";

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
    /// Mean subtracted from each observation entry, in its unit (m, m/s, rad, rad/s).
    pub input_mean: Vec<f64>,
    /// Scale each centred entry is divided by, in its unit; finite and positive.
    pub input_scale: Vec<f64>,
    /// Activation of every hidden layer: `relu` (the output layer has none).
    pub hidden_activation: String,
    /// The layers, input to output; the last has one unit per action.
    pub layers: Vec<MlpLayer>,
    /// The frequency of each output unit, Hz.
    pub actions_hz: Vec<f64>,
}

/// How a network was trained, as its trainer records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpTraining {
    /// The library and model, in words (`scikit-learn 1.5.2 MLPClassifier`).
    pub library: String,
    /// The trainer's settings, for the record.
    pub settings: serde_json::Map<String, serde_json::Value>,
    /// States labelled by the expert and trained on.
    pub labelled_states: u64,
    /// DAgger rounds (1: behaviour cloning alone).
    pub rounds: u64,
}

/// A `hopper.mlp/1` document: a network, where it was recorded, and (optionally) its replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpDoc {
    /// Always [`MLP_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The robot it was trained on.
    pub robot: RobotParams,
    /// The terrain a replay runs on unless told otherwise.
    pub terrain: Terrain,
    /// The start a replay runs from unless told otherwise.
    pub start: Start,
    /// Motor cycles per episode (the benchmark: 50).
    pub max_steps: usize,
    /// The network.
    pub policy: MlpPolicy,
    /// Its training.
    pub training: MlpTraining,
    /// The policy played on `terrain` from `start`, where the trainer recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<GreedyResult>,
}

impl MlpDoc {
    /// Parses and checks an MLP-policy document (schema, network, `max_steps` in 1..=100000).
    /// Errors name the field (`policy.layers[1].weights[3]`).
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let doc: MlpDoc = serde_json::from_str(text).map_err(|e| CoreError::parse("mlp policy", e))?;
        if doc.schema != MLP_SCHEMA {
            return Err(CoreError::invalid("schema", &doc.schema, &format!("expected {MLP_SCHEMA}")));
        }
        doc.policy.network()?;
        if doc.max_steps == 0 || doc.max_steps > 100_000 {
            return Err(CoreError::invalid("max_steps", doc.max_steps, "must be in 1..=100000"));
        }
        Ok(doc)
    }
}

impl MlpPolicy {
    /// Checks the network's shapes and values and builds it. Errors name the field.
    pub fn network(&self) -> Result<Mlp, CoreError> {
        let observation = Observation::new(self.ahead_m.clone())
            .map_err(|e| CoreError::invalid("policy.ahead_m", format!("{:?}", self.ahead_m), &e.to_string()))?;
        let n = observation.len();
        for (field, v) in [("policy.input_mean", &self.input_mean), ("policy.input_scale", &self.input_scale)] {
            if v.len() != n {
                return Err(CoreError::invalid(
                    field,
                    format!("{} entries", v.len()),
                    &format!("needs one per observation entry: {n} (7 state entries + {} ahead)", self.ahead_m.len()),
                ));
            }
        }
        for (j, &m) in self.input_mean.iter().enumerate() {
            check(&format!("policy.input_mean[{j}]"), m, true, "")?;
        }
        for (j, &s) in self.input_scale.iter().enumerate() {
            check(&format!("policy.input_scale[{j}]"), s, s > 0.0, "must be finite and positive")?;
        }
        if self.hidden_activation != "relu" {
            return Err(CoreError::invalid("policy.hidden_activation", &self.hidden_activation, "must be \"relu\""));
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
        Ok(Mlp { observation, mean: self.input_mean.clone(), scale: self.input_scale.clone(), layers })
    }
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
    mean: Vec<f64>,
    scale: Vec<f64>,
    layers: Vec<Dense>,
}

impl Mlp {
    /// The observation it reads.
    pub fn observation(&self) -> &Observation {
        &self.observation
    }

    /// The logits of observation vector `obs` (as [`Observation::observe`] writes it), one per
    /// action.
    pub fn logits(&self, obs: &[f64]) -> Vec<f64> {
        let mut h: Vec<f64> = obs.iter().zip(&self.mean).zip(&self.scale).map(|((o, m), s)| (o - m) / s).collect();
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            h = layer.apply(&h);
            if l < last {
                h.iter_mut().for_each(|v| *v = v.max(0.0));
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

/// An MLP policy: each cycle's frequency from the observation at its start.
#[derive(Debug, Clone)]
pub struct MlpStudent {
    net: Mlp,
    actions_hz: Vec<f64>,
    max_cycles: Option<usize>,
    /// The observation vector, reused from cycle to cycle.
    obs: Vec<f64>,
}

impl MlpStudent {
    /// Checks `policy` ([`MlpPolicy::network`]); it plays at most `max_cycles` cycles (`None`:
    /// as many as the caller allows).
    pub fn new(policy: &MlpPolicy, max_cycles: Option<usize>) -> Result<Self, CoreError> {
        Ok(MlpStudent { net: policy.network()?, actions_hz: policy.actions_hz.clone(), max_cycles, obs: vec![] })
    }

    /// The index into `actions_hz` it plays from state `y` of `robot` over `terrain`.
    pub fn action(&mut self, view: &View<'_>) -> usize {
        self.net.observation.observe(view.robot, view.terrain, view.state, &mut self.obs);
        self.net.action(&self.obs)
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
}

/// A `hopper.mlp/1` file: its network, for its `max_steps` cycles. It holds one policy, so a run
/// may not be asked for.
pub(super) fn read(text: &str, run: Option<usize>) -> Result<Loaded, CoreError> {
    if let Some(r) = run {
        return Err(CoreError::invalid("run", r, &format!("a {MLP_SCHEMA} file holds one policy; drop '#{r}'")));
    }
    let doc = MlpDoc::from_json(text)?;
    Ok(Loaded {
        kind: "mlp",
        policy: Box::new(MlpStudent::new(&doc.policy, Some(doc.max_steps))?),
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
            input_mean: vec![0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
            input_scale: vec![1.0; 7],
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
            max_steps: 6,
            policy,
            training: MlpTraining {
                library: "by hand".into(),
                settings: Default::default(),
                labelled_states: 0,
                rounds: 0,
            },
            replay: None,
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
        p.hidden_activation = "tanh".into();
        assert!(refused(p).starts_with("policy.hidden_activation = tanh"));
        let e = MlpDoc::from_json(&text.replace("[1.0,0.0]]", "[1e999,0.0]]")).unwrap_err().to_string();
        assert!(e.starts_with("mlp policy: "), "{e}");
        let e = MlpDoc::from_json(&text.replace(MLP_SCHEMA, "hopper.mlp/0")).unwrap_err().to_string();
        assert!(e.starts_with("schema = hopper.mlp/0"), "{e}");
    }
}
