//! A linear policy of the observation ([`LinearPolicy`]), played as its
//! `hopper.linear/3` file records it.

use super::load::{Loaded, Recorded};
use super::{Policy, View};
use crate::error::CoreError;
use crate::linear::{LinearDoc, LinearPolicy, LinearTraining, LINEAR_SCHEMA};
use crate::observe::Observation;
use crate::params::RobotParams;
use crate::score::EpisodeScore;
use crate::sim::{Robot, SimOptions, Start};
use crate::terrain::Terrain;

/// A linear policy, each cycle's frequency from the observation at its start.
#[derive(Debug, Clone)]
pub struct Linear {
    policy: LinearPolicy,
    observation: Observation,
    max_cycles: Option<usize>,
    /// The observation vector, reused from cycle to cycle.
    obs: Vec<f64>,
}

impl Linear {
    /// Checks `policy` ([`LinearPolicy::observation`]); it plays at most `max_cycles` cycles
    /// (`None`: as many as the caller allows).
    pub fn new(policy: LinearPolicy, max_cycles: Option<usize>) -> Result<Self, CoreError> {
        let observation = policy.observation()?;
        Ok(Linear { policy, observation, max_cycles, obs: vec![] })
    }
}

impl Policy for Linear {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        self.observation.observe(view.robot, view.terrain, view.state, &mut self.obs);
        Ok(self.policy.omega(&self.obs))
    }

    fn max_cycles(&self) -> Option<usize> {
        self.max_cycles
    }
}

/// The `hopper.linear/3` document of `policy`, trained as `training` records: its replay is the
/// policy played by `robot` on `terrain` from `start` for at most `max_cycles` cycles through
/// the one play loop, what `hopper simulate --policy` reproduces from the file. Errors name the
/// field (`max_cycles`, `policy.scale[3]`, the robot's or the terrain's).
pub fn document(
    policy: LinearPolicy,
    robot: RobotParams,
    terrain: Terrain,
    start: Start,
    max_cycles: usize,
    training: LinearTraining,
) -> Result<LinearDoc, CoreError> {
    if max_cycles == 0 || max_cycles > 100_000 {
        return Err(CoreError::invalid("max_cycles", max_cycles, "must be in 1..=100000"));
    }
    terrain.validate()?;
    let mut linear = Linear::new(policy.clone(), Some(max_cycles))?;
    let played =
        super::play(&mut linear, &Robot::new(robot.clone())?, &terrain, &start, &SimOptions::default(), max_cycles)?;
    let o = played.outcome;
    Ok(LinearDoc {
        schema: LINEAR_SCHEMA.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        robot,
        terrain,
        start,
        max_cycles,
        policy,
        training,
        replay: EpisodeScore::of(&o),
    })
}

/// A `hopper.linear/3` (or older) file: its policy, for its `max_cycles` cycles. It holds one policy, so a
/// run may not be asked for.
pub(super) fn read(text: &str, run: Option<usize>) -> Result<Loaded, CoreError> {
    if let Some(r) = run {
        return Err(CoreError::invalid("run", r, &format!("a {LINEAR_SCHEMA} file holds one policy; drop '#{r}'")));
    }
    let doc = LinearDoc::from_json(text)?;
    Ok(Loaded {
        kind: "linear",
        policy: Box::new(Linear::new(doc.policy, Some(doc.max_cycles))?),
        run: None,
        recorded: Recorded {
            robot: doc.robot,
            terrain: doc.terrain,
            start: doc.start,
            distance: Some(doc.replay.distance),
            training_episodes: Some(doc.training.episodes),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::{Robot, SimOptions, Start};
    use crate::terrain::Terrain;

    fn policy(weights: Vec<f64>) -> LinearPolicy {
        LinearPolicy {
            ahead_m: vec![0.3],
            scale: vec![0.05, 0.5, 1.0, 1.0, 1.0, 50.0, 50.0, 0.05],
            weights,
            bias: 0.0,
            center_hz: 2.7,
            half_range_hz: 0.8,
        }
    }

    #[test]
    fn a_constant_policy_replays_the_fixed_frequency_bit_for_bit_and_weights_read_the_state() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let start = Start { y0: 0.035, xdot0: 0.1 };
        let opts = SimOptions::default();
        let mut constant = Linear::new(policy(vec![0.0; 8]), Some(20)).unwrap();
        assert!(!constant.is_open_loop());
        let res = super::super::play(&mut constant, &robot, &terrain, &start, &opts, usize::MAX).unwrap();
        assert_eq!(res, crate::simulate(&robot, &terrain, &start, &[2.7; 20], &opts).unwrap());
        // Weights on the speeds: the frequency follows the state, within the band.
        let mut reading = Linear::new(policy(vec![0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), None).unwrap();
        let res = super::super::play(&mut reading, &robot, &terrain, &start, &opts, 8).unwrap();
        let omegas: Vec<f64> = res.cycles.iter().map(|c| c.omega_hz).collect();
        assert!(omegas.windows(2).any(|w| w[0] != w[1]), "{omegas:?}");
        assert!(omegas.iter().all(|w| (1.9..=3.5).contains(w)), "{omegas:?}");
        assert!(Linear::new(policy(vec![0.0; 7]), None).unwrap_err().to_string().contains("policy.weights"));
    }

    #[test]
    fn a_document_records_the_replay_its_file_plays_back() {
        let (terrain, start) = (Terrain::three_steps(0.01).unwrap(), Start { y0: 0.035, xdot0: 0.1 });
        let training = LinearTraining { optimiser: "none".into(), episodes: 3, settings: Default::default() };
        let weights = vec![0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let doc = document(policy(weights), RobotParams::default(), terrain, start, 12, training.clone()).unwrap();
        assert_eq!(doc.schema, LINEAR_SCHEMA);
        // Through the file and the loader, as `hopper simulate --policy` plays it.
        let mut loaded = super::super::load(&crate::report::to_json(&doc), None).unwrap();
        let robot = Robot::new(doc.robot.clone()).unwrap();
        let res = super::super::play(
            &mut *loaded.policy,
            &robot,
            &doc.terrain,
            &doc.start,
            &SimOptions::default(),
            usize::MAX,
        )
        .unwrap();
        assert_eq!((res.outcome.distance, res.outcome.cycles_completed), (doc.replay.distance, doc.replay.cycles));
        assert!(doc.replay.distance > 0.0, "{:?}", doc.replay);
        // A /2 file (`max_steps`, `replay.steps`) reads as the same document.
        let text = crate::report::to_json(&doc);
        let old = text
            .replace(LINEAR_SCHEMA, "hopper.linear/2")
            .replace("\"max_cycles\":", "\"max_steps\":")
            .replace("\"cycles\":", "\"steps\":");
        assert!(old.contains("\"replay\":{\"distance\":") && old.contains("\"steps\":"));
        let read = LinearDoc::from_json(&old).unwrap();
        assert_eq!(LinearDoc { schema: LINEAR_SCHEMA.into(), ..read }, doc);
        assert_eq!(super::super::load(&old, None).unwrap().recorded.distance, Some(doc.replay.distance));
        let e = document(policy(vec![0.0; 8]), RobotParams::default(), Terrain::flat(), start, 0, training);
        assert!(e.unwrap_err().to_string().contains("max_cycles = 0"));
    }
}
