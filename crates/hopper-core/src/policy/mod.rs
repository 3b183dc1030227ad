//! Policies: what decides each motor cycle's hip frequency, and the one loop that plays them.
//!
//! A [`Policy`] decides from what a robot could sense: the state observed at the cycle's start
//! (exact today), the terrain as previewed and the cycle's index, in a [`View`]; never from the
//! simulator's episode itself. A policy that needs a model (a model-predictive one) owns its
//! own model robot and builds its own episodes from the observed state, and reports the work it
//! spent deciding ([`DecisionWork`]).
//!
//! One file per kind: [`OpenLoop`] (a frequency list, the paper's policy), [`Greedy`] (a
//! feedback learner's table played greedily), [`Linear`] (a linear policy of the
//! observation), [`MlpStudent`] (a small neural network of the observation) [`ModelPredictive`] (a search of its own model, the benchmark's bound) and [`Shielded`] (another policy with that controller as its shield); [`dagger`] plays a student mixed with that expert, recording its labels. [`load`] reads any policy file by its schema tag; adding a kind is its file
//! plus one line in that loader's table (docs/crates.md).

pub mod adaptive;
pub mod dagger;
mod feedback;
mod linear;
mod load;
pub mod mlp;
pub mod model_predictive;
mod open_loop;
mod shielded;
pub mod state_filter;

pub use adaptive::{AdaptParam, AdaptRecord, AdaptSettings, Adaptive};
pub use feedback::Greedy;
pub use linear::{document as linear_document, Linear};
pub use load::{load, Loaded, Recorded};
pub use mlp::{MlpDoc, MlpStudent, MLP_SCHEMA, MLP_SCHEMA_V1, MLP_SCHEMA_V2};
pub use model_predictive::{ControllerRecord, Lookahead, LookaheadMap, ModelPredictive, MpcSettings, Noise};
pub use open_loop::OpenLoop;
pub use shielded::{Shield, ShieldRecord, Shielded};
pub use state_filter::FilterSettings;

use crate::dynamics::DIM;
use crate::error::CoreError;
use crate::sim::{Episode, Robot, SimOptions, SimResult, Start};
use crate::terrain::Terrain;

/// What a policy may read when it decides the frequency of one cycle.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// 0-based index of the cycle being decided.
    pub cycle: usize,
    /// The state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` observed at the cycle's start (m, rad, m/s,
    /// rad/s); exact today. Before the first cycle θ̇1 reads 0 ([`Episode::state`]).
    pub state: &'a [f64; DIM],
    /// The robot the policy believes it is.
    pub robot: &'a Robot,
    /// The terrain as previewed.
    pub terrain: &'a Terrain,
}

/// Work a policy spent deciding, in work units (zero for table and linear policies).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct DecisionWork {
    /// Motor cycles it simulated on its own model.
    pub cycles_simulated: u64,
    /// Right-hand-side evaluations of those simulations.
    pub rhs_evals: u64,
}

/// Decides each motor cycle's hip frequency from what the robot senses.
pub trait Policy {
    /// The frequency of cycle `view.cycle`, Hz, from the state observed at its start.
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError>;

    /// Most cycles it plays (`None`: as many as the caller allows).
    fn max_cycles(&self) -> Option<usize>;

    /// The frequencies it plays whatever the state, Hz, one per cycle: `Some` for an
    /// open-loop policy, `None` for one that reads the state.
    fn frequencies(&self) -> Option<&[f64]> {
        None
    }

    /// Whether it is open-loop (its frequencies do not depend on the state): the servo plays
    /// only those.
    fn is_open_loop(&self) -> bool {
        self.frequencies().is_some()
    }

    /// Work spent deciding so far.
    fn work(&self) -> DecisionWork {
        DecisionWork::default()
    }

    /// The cycle it last decided was played at `omega_hz` Hz instead (another policy overrode
    /// it, e.g. a [`Shielded`] policy's shield): a policy that remembers what it played records
    /// that frequency. The default forgets nothing because it remembers nothing.
    fn played(&mut self, _omega_hz: f64) {}
}

/// Plays `policy` on `robot` over `terrain` from `start`: each cycle's frequency decided from
/// the state at its start, for at most `max_cycles` cycles (fewer when the policy's own
/// [`Policy::max_cycles`] is lower), stopping at a failure. An open-loop policy gives bit for
/// bit what [`crate::simulate`] gives for its frequencies.
pub fn play(
    policy: &mut dyn Policy,
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    opts: &SimOptions,
    max_cycles: usize,
) -> Result<SimResult, CoreError> {
    let result = play_cancellable(policy, robot, terrain, start, opts, max_cycles, &|| false)?;
    Ok(result.expect("a play that is never cancelled runs to its end"))
}

/// [`play`], asking `cancelled` within every cycle ([`Episode::advance_cancellable`]) and
/// returning `Ok(None)` as soon as it says true: for callers that must answer an interrupt.
pub fn play_cancellable(
    policy: &mut dyn Policy,
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    opts: &SimOptions,
    max_cycles: usize,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<SimResult>, CoreError> {
    let cycles = policy.max_cycles().map_or(max_cycles, |n| n.min(max_cycles));
    let mut ep = Episode::new(robot, terrain, *start, *opts)?;
    for cycle in 0..cycles {
        let omega_hz = policy.decide(&View { cycle, state: ep.state(), robot, terrain })?;
        if ep.advance_cancellable(omega_hz, cancelled)?.is_none() {
            return Ok(None);
        }
        if ep.is_over() {
            break;
        }
    }
    Ok(Some(ep.finish()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::Status;

    /// Plays 2.7 Hz every cycle without saying so: a policy that reads the state but ignores it.
    struct Constant(usize);

    impl Policy for Constant {
        fn decide(&mut self, _view: &View<'_>) -> Result<f64, CoreError> {
            Ok(2.7)
        }
        fn max_cycles(&self) -> Option<usize> {
            Some(self.0)
        }
    }

    /// Records every view it is shown and plays its cycle's entry of `omegas`.
    struct Recording {
        omegas: Vec<f64>,
        seen: Vec<(usize, [f64; DIM])>,
    }

    impl Policy for Recording {
        fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
            self.seen.push((view.cycle, *view.state));
            Ok(self.omegas[view.cycle])
        }
        fn max_cycles(&self) -> Option<usize> {
            None
        }
    }

    #[test]
    fn a_constant_policy_plays_what_simulate_gives_bit_for_bit() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let start = Start { y0: 0.035, xdot0: 0.1 };
        let opts = SimOptions { sample_rate_hz: Some(200.0), record_events: true, ..SimOptions::default() };
        let played = play(&mut Constant(20), &robot, &terrain, &start, &opts, usize::MAX).unwrap();
        let open = crate::simulate(&robot, &terrain, &start, &[2.7; 20], &opts).unwrap();
        assert_eq!(played, open);
        assert!(!Constant(1).is_open_loop());
    }

    #[test]
    fn the_lower_limit_wins_and_a_policy_sees_each_cycle_start() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let flat = Terrain::flat();
        let start = Start::default();
        let opts = SimOptions::default();
        let limited = play(&mut Constant(20), &robot, &flat, &start, &opts, 3).unwrap();
        assert_eq!(limited.cycles.len(), 3);
        assert_eq!(play(&mut Constant(2), &robot, &flat, &start, &opts, 30).unwrap().cycles.len(), 2);
        let omegas = vec![2.5, 2.9, 2.7, 3.1, 2.6];
        let mut rec = Recording { omegas: omegas.clone(), seen: vec![] };
        let res = play(&mut rec, &robot, &flat, &start, &opts, 5).unwrap();
        assert_eq!(res.outcome.status, Status::Completed);
        assert_eq!(rec.seen.iter().map(|s| s.0).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
        // Cycle k's view is the state at the end of cycle k − 1, as simulate reaches it.
        let two = crate::simulate(&robot, &flat, &start, &omegas[..2], &opts).unwrap();
        assert_eq!(rec.seen[2].1, two.final_state);
        assert_eq!(res.final_state, crate::simulate(&robot, &flat, &start, &omegas, &opts).unwrap().final_state);
    }
}
