//! A policy with the model-predictive controller as its shield: it plays another policy's
//! frequency unless the controller's lookahead finds no way on after it, and then the least
//! change that has one ([`ModelPredictive::shield`]). Where the policy is right the controller
//! only judges its action, a few lookahead cycles, instead of searching the whole tree.

use serde::{Deserialize, Serialize};

use super::{ControllerRecord, DecisionWork, ModelPredictive, Policy, View};
use crate::error::CoreError;

/// What a shield did over an episode: the `shield` of a simulation document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldRecord {
    /// The controller that shielded, and the work of each of its decisions.
    pub controller: ControllerRecord,
    /// The 0-based cycles where it played another frequency than the policy's.
    pub overridden: Vec<usize>,
}

/// `policy` played under `controller`'s shield.
pub struct Shielded {
    policy: Box<dyn Policy>,
    controller: ModelPredictive,
    overridden: Vec<usize>,
}

impl Shielded {
    /// `policy` shielded by `controller`; every frequency `policy` plays must be one of the
    /// controller's `actions_hz` (checked as it plays).
    pub fn new(policy: Box<dyn Policy>, controller: ModelPredictive) -> Self {
        Shielded { policy, controller, overridden: vec![] }
    }

    /// The controller.
    pub fn controller(&self) -> &ModelPredictive {
        &self.controller
    }

    /// The 0-based cycles of this episode where the shield overrode the policy.
    pub fn overridden(&self) -> &[usize] {
        &self.overridden
    }

    /// The controller's settings, model and work, and where it overrode the policy.
    pub fn record(&self) -> ShieldRecord {
        ShieldRecord { controller: self.controller.record(), overridden: self.overridden.clone() }
    }
}

impl Policy for Shielded {
    /// The policy's frequency, or the shield's where it has no way on. Cycle 0 begins a new
    /// episode: the controller's tree and the overrides are forgotten. Errors name the field: a
    /// frequency of the policy's that is not one of the controller's actions.
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        if view.cycle == 0 {
            self.controller.reset();
            self.overridden.clear();
        }
        let hz = self.policy.decide(view)?;
        let actions = &self.controller.settings().actions_hz;
        let Some(proposed) = actions.iter().position(|&a| a == hz) else {
            let list: Vec<String> = actions.iter().map(|a| a.to_string()).collect();
            return Err(CoreError::invalid(
                "shield",
                format!("{hz} Hz"),
                &format!("the policy played a frequency not among the controller's actions_hz [{}]", list.join(", ")),
            ));
        };
        let (a, overridden) = self.controller.shield(view.cycle, view.state, proposed)?;
        let played = self.controller.settings().actions_hz[a];
        if overridden {
            self.overridden.push(view.cycle);
            self.policy.played(played);
        }
        Ok(played)
    }

    fn max_cycles(&self) -> Option<usize> {
        self.policy.max_cycles()
    }

    /// The controller's work (the policy's own, if any, is not counted).
    fn work(&self) -> DecisionWork {
        Policy::work(&self.controller)
    }
}
