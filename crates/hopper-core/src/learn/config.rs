//! The learner's settings, shared by the open-loop learner and its feedback form.

use serde::{Deserialize, Serialize};

use crate::error::LearnError;
use crate::observe::BinSpec;

/// The roulette rule `F_roulette` of eq. 6 that turns a row of Q into a choice of action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RouletteRule {
    /// Boltzmann wheel `p(a) ∝ exp(Q(i, a) / ε)`; ε is a temperature (serde: `"softmax"`).
    #[default]
    Softmax,
    /// Uniform choice with probability ε, else the row's argmax with ties to the lowest index
    /// (serde: `"epsilon_greedy"`).
    EpsilonGreedy,
}

/// The paper's ten actions, Hz (§IV.A): the learner's default and the scorecard's frequencies.
pub const PAPER_ACTIONS_HZ: [f64; 10] = [1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7, 2.9, 3.1, 3.3];

/// Every tunable of the §IV.A learner.
///
/// Missing fields take their defaults when deserialised; unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    /// The discrete motor frequencies ω the learner chooses among, Hz; column `a` of Q commands
    /// `actions_hz[a]` (§IV.A: 10 actions; default: [`PAPER_ACTIONS_HZ`]).
    pub actions_hz: Vec<f64>,
    /// Number of rows of Q, i.e. the longest policy in leg cycles `N = 1..=max_cycles`
    /// (default: 50; `max_steps` in learner files and in campaign files before
    /// `hopper.campaign/5`, still read).
    #[serde(alias = "max_steps")]
    pub max_cycles: usize,
    /// Value every entry of Q starts from (default: 0).
    pub q_init: f64,
    /// Learning rate α of eq. 8, in `(0, 1]` (default: 0.2; the paper gives no value, this one
    /// makes a typical flat-ground run look like Fig. 5: `scripts/calibrate_learner.py`).
    pub alpha: f64,
    /// Discount rate γ of eq. 8, in `[0, 1]` (default: 0.95, chosen with α).
    pub gamma: f64,
    /// Exploration parameter ε of eq. 6: the softmax temperature (> 0), or for ε-greedy the
    /// probability of a uniform choice (in `[0, 1]`) (default: 1.0, chosen with α).
    pub epsilon: f64,
    /// Reward of the failed leg step, eq. 7 (default: -5.0).
    pub fail_reward: f64,
    /// Roulette rule of eq. 6 (default: softmax).
    pub rule: RouletteRule,
    /// Feedback policies only: the observation quantities Q's rows are binned by, and their
    /// edges (see [`super::feedback`]); empty for the open-loop learner, and then not written.
    #[serde(skip_serializing_if = "Vec::is_empty", deserialize_with = "given_bins")]
    pub bins: Vec<BinSpec>,
}

/// `bins` as a file gives it: a list that is there holds at least one bin (leaving `bins` out
/// is how a feedback campaign asks for the defaults, so `bins = []` would silently mean them).
fn given_bins<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<BinSpec>, D::Error> {
    let bins = <Vec<BinSpec> as Deserialize>::deserialize(d)?;
    if bins.is_empty() {
        return Err(serde::de::Error::custom(
            "bins = []: give at least one [[bins]] table, or leave bins out for the default bins",
        ));
    }
    Ok(bins)
}

impl Default for LearnerConfig {
    fn default() -> Self {
        Self {
            actions_hz: PAPER_ACTIONS_HZ.to_vec(),
            max_cycles: 50,
            q_init: 0.0,
            alpha: 0.2,
            gamma: 0.95,
            epsilon: 1.0,
            fail_reward: -5.0,
            rule: RouletteRule::Softmax,
            bins: vec![],
        }
    }
}

impl LearnerConfig {
    /// Checks every field's range; the error names the first offending field and its value.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |field: &str, value: String, requirement: &'static str| LearnError::Config {
            field: field.to_owned(),
            value,
            requirement,
        };
        if self.actions_hz.is_empty() {
            return Err(bad("actions_hz", "[]".into(), "at least one action"));
        }
        if self.actions_hz.len() > 255 {
            return Err(bad("actions_hz", format!("{} actions", self.actions_hz.len()), "at most 255 actions"));
        }
        for (a, &hz) in self.actions_hz.iter().enumerate() {
            if !(hz.is_finite() && hz > 0.0 && hz <= 100.0) {
                return Err(bad(&format!("actions_hz[{a}]"), crate::error::num(hz), "a frequency in (0, 100] Hz"));
            }
        }
        if self.max_cycles == 0 || self.max_cycles > 100_000 {
            return Err(bad("max_cycles", self.max_cycles.to_string(), "in 1..=100000"));
        }
        if !self.q_init.is_finite() {
            return Err(bad("q_init", crate::error::num(self.q_init), "finite"));
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(bad("alpha", crate::error::num(self.alpha), "in (0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(bad("gamma", crate::error::num(self.gamma), "in [0, 1]"));
        }
        match self.rule {
            RouletteRule::Softmax if !(self.epsilon.is_finite() && self.epsilon > 0.0) => {
                return Err(bad("epsilon", crate::error::num(self.epsilon), "a finite softmax temperature > 0"));
            }
            RouletteRule::EpsilonGreedy if !(0.0..=1.0).contains(&self.epsilon) => {
                return Err(bad(
                    "epsilon",
                    crate::error::num(self.epsilon),
                    "an ε-greedy exploration probability in [0, 1]",
                ));
            }
            _ => {}
        }
        if !self.fail_reward.is_finite() {
            return Err(bad("fail_reward", crate::error::num(self.fail_reward), "finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_serde_uses_defaults_and_rejects_unknown_fields() {
        let cfg: LearnerConfig = serde_json::from_str(r#"{"rule": "epsilon_greedy", "epsilon": 0.2}"#).unwrap();
        assert_eq!(cfg.rule, RouletteRule::EpsilonGreedy);
        assert_eq!(cfg.epsilon, 0.2);
        assert_eq!(cfg.actions_hz.len(), 10);
        assert_eq!(cfg.actions_hz[9], 3.3);
        assert_eq!(cfg.max_cycles, 50);
        assert!(serde_json::from_str::<LearnerConfig>(r#"{"alpah": 0.2}"#).is_err());
        // The older key (learner files, campaigns before hopper.campaign/5) is still read.
        let old: LearnerConfig = toml::from_str("max_steps = 7").unwrap();
        assert_eq!(old.max_cycles, 7);
        let json = serde_json::to_string(&LearnerConfig::default()).unwrap();
        assert!(json.contains(r#""rule":"softmax""#) && json.contains(r#""max_cycles":50"#), "{json}");
        let back: LearnerConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, LearnerConfig::default());
    }
}
