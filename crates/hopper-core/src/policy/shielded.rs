//! A policy with the model-predictive controller as its shield: it plays another policy's
//! frequency unless the controller's lookahead finds no way on after it, and then the least
//! change that has one ([`ModelPredictive::shield`]). Where the policy is right the controller
//! only judges its action, a few lookahead cycles, instead of searching the whole tree.

use serde::{Deserialize, Serialize};

use super::{Adaptive, ControllerRecord, DecisionWork, ModelPredictive, Policy, View};
use crate::dynamics::DIM;
use crate::error::CoreError;

/// A controller that can shield another policy's action: the fixed-model controller, or the
/// adapting one judging on its fitted model.
pub trait Shield {
    /// The action to play at cycle `cycle` from the observed state `y` in place of `proposed`
    /// (indices into the planner's `actions_hz`), and whether it is not `proposed`
    /// ([`ModelPredictive::shield`]).
    fn shield(&mut self, cycle: usize, y: &[f64; DIM], proposed: usize) -> Result<(usize, bool), CoreError>;

    /// The planner that judges: its settings, model and lookahead work.
    fn planner(&self) -> &ModelPredictive;

    /// All the work spent deciding so far (an adapting shield's fits and ensemble included).
    fn work(&self) -> DecisionWork;

    /// Forgets the episode (cycle 0 begins a new one).
    fn reset(&mut self);
}

impl Shield for ModelPredictive {
    fn shield(&mut self, cycle: usize, y: &[f64; DIM], proposed: usize) -> Result<(usize, bool), CoreError> {
        ModelPredictive::shield(self, cycle, y, proposed)
    }

    fn planner(&self) -> &ModelPredictive {
        self
    }

    fn work(&self) -> DecisionWork {
        Policy::work(self)
    }

    fn reset(&mut self) {
        ModelPredictive::reset(self);
    }
}

impl Shield for Adaptive {
    fn shield(&mut self, cycle: usize, y: &[f64; DIM], proposed: usize) -> Result<(usize, bool), CoreError> {
        Adaptive::shield(self, cycle, y, proposed)
    }

    fn planner(&self) -> &ModelPredictive {
        Adaptive::planner(self)
    }

    fn work(&self) -> DecisionWork {
        Policy::work(self)
    }

    /// Its window and fit restart at cycle 0 by themselves; the planner's tree is forgotten.
    fn reset(&mut self) {
        self.planner_mut().reset();
    }
}

/// What a shield did over an episode: the `shield` of a simulation document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldRecord {
    /// The controller that shielded, and the work of each of its decisions.
    pub controller: ControllerRecord,
    /// The 0-based cycles where it played another frequency than the policy's.
    pub overridden: Vec<usize>,
}

/// `policy` played under a controller's shield ([`Shield`]: by default the fixed-model one).
pub struct Shielded<S: Shield = ModelPredictive> {
    policy: Box<dyn Policy>,
    controller: S,
    overridden: Vec<usize>,
}

impl<S: Shield> Shielded<S> {
    /// `policy` shielded by `controller`; every frequency `policy` plays must be one of the
    /// controller's `actions_hz` (checked as it plays).
    pub fn new(policy: Box<dyn Policy>, controller: S) -> Self {
        Shielded { policy, controller, overridden: vec![] }
    }

    /// The controller.
    pub fn controller(&self) -> &S {
        &self.controller
    }

    /// The 0-based cycles of this episode where the shield overrode the policy.
    pub fn overridden(&self) -> &[usize] {
        &self.overridden
    }

    /// The controller's settings, model and work, and where it overrode the policy.
    pub fn record(&self) -> ShieldRecord {
        ShieldRecord { controller: self.controller.planner().record(), overridden: self.overridden.clone() }
    }
}

impl<S: Shield> Policy for Shielded<S> {
    /// The policy's frequency, or the shield's where it has no way on. Cycle 0 begins a new
    /// episode: the controller's tree and the overrides are forgotten. Errors name the field: a
    /// frequency of the policy's that is not one of the controller's actions.
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        if view.cycle == 0 {
            self.controller.reset();
            self.overridden.clear();
        }
        let hz = self.policy.decide(view)?;
        let actions = &self.controller.planner().settings().actions_hz;
        let Some(proposed) = actions.iter().position(|&a| a == hz) else {
            let list: Vec<String> = actions.iter().map(|a| a.to_string()).collect();
            return Err(CoreError::invalid(
                "shield",
                format!("{hz} Hz"),
                &format!("the policy played a frequency not among the controller's actions_hz [{}]", list.join(", ")),
            ));
        };
        let (a, overridden) = self.controller.shield(view.cycle, view.state, proposed)?;
        let played = self.controller.planner().settings().actions_hz[a];
        if overridden {
            self.overridden.push(view.cycle);
            self.policy.played(played);
        }
        Ok(played)
    }

    fn max_cycles(&self) -> Option<usize> {
        self.policy.max_cycles()
    }

    /// The controller's work ([`Shield::work`]; the policy's own, if any, is not counted).
    fn work(&self) -> DecisionWork {
        Shield::work(&self.controller)
    }
}
