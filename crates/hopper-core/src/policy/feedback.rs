//! A feedback learner's table played greedily ([`FeedbackLearner::greedy`]): each cycle's
//! frequency is the best action of the state the observation at its start falls in.

use std::borrow::Borrow;

use super::load::{Loaded, Recorded};
use super::{Policy, View};
use crate::campaign::CampaignDoc;
use crate::error::CoreError;
use crate::learn::feedback::FeedbackLearner;

/// The greedy play of a feedback table, for the learner's `max_cycles` cycles. `L` is the
/// learner or a reference to one, so a table can be played where it is kept.
#[derive(Debug, Clone)]
pub struct Greedy<L: Borrow<FeedbackLearner> = FeedbackLearner> {
    learner: L,
    /// The observation vector, reused from cycle to cycle.
    obs: Vec<f64>,
}

impl<L: Borrow<FeedbackLearner>> Greedy<L> {
    /// The greedy play of `learner`'s table.
    pub fn new(learner: L) -> Self {
        Greedy { learner, obs: vec![] }
    }
}

impl<L: Borrow<FeedbackLearner>> Policy for Greedy<L> {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        let learner = self.learner.borrow();
        let disc = learner.discretiser();
        disc.observation().observe(view.robot, view.terrain, view.state, &mut self.obs);
        Ok(learner.config().actions_hz[learner.greedy(disc.state(&self.obs))])
    }

    fn max_cycles(&self) -> Option<usize> {
        Some(self.learner.borrow().config().max_cycles)
    }
}

/// A feedback campaign's policy: the table of run `run`, or of the run whose greedy replay went
/// farthest ([`CampaignDoc::feedback_policy`]).
pub(super) fn from_campaign(doc: CampaignDoc, run: Option<usize>) -> Result<Loaded, CoreError> {
    let (index, learner) = doc.feedback_policy(run)?;
    let distance = doc.runs.iter().find(|r| r.run == index).and_then(|r| r.greedy.as_ref()).map(|g| g.distance);
    Ok(Loaded {
        kind: "feedback",
        policy: Box::new(Greedy::new(learner)),
        run: Some(index),
        recorded: Recorded::of_campaign(doc, distance),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::feedback::{default_bins, run_feedback_episode};
    use crate::learn::LearnerConfig;
    use crate::params::RobotParams;
    use crate::sim::{Robot, SimOptions, Start};
    use crate::terrain::Terrain;

    #[test]
    fn it_plays_the_greedy_action_of_each_observed_state_and_reads_the_state() {
        let config = LearnerConfig { max_cycles: 12, bins: default_bins(), ..LearnerConfig::default() };
        let n = config.actions_hz.len();
        // A table whose best action climbs with the state index: different states, different
        // frequencies.
        let blank = FeedbackLearner::new(config.clone()).unwrap();
        let states = blank.discretiser().n_states();
        let q: Vec<f64> = (0..states).flat_map(|s| (0..n).map(move |a| if a == s % n { 1.0 } else { 0.0 })).collect();
        let learner = FeedbackLearner::from_q(config.clone(), q).unwrap();
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let start = Start { y0: 0.035, xdot0: 0.1 };
        let opts = SimOptions::default();
        let mut greedy = Greedy::new(&learner);
        assert!(!greedy.is_open_loop());
        assert_eq!(greedy.max_cycles(), Some(12));
        let played = super::super::play(&mut greedy, &robot, &terrain, &start, &opts, usize::MAX).unwrap();
        let never = || false;
        let (ep, want) = run_feedback_episode(
            &robot,
            &terrain,
            &start,
            &opts,
            learner.discretiser(),
            &config,
            |s| learner.greedy(s),
            &never,
        )
        .unwrap()
        .unwrap();
        assert_eq!(played, want);
        assert!(ep.states.windows(2).any(|w| w[0] != w[1]), "one state all along: {:?}", ep.states);
    }
}
