//! Episodes that share an action prefix share their state at every cycle boundary of it.
//!
//! A simulation is deterministic and [`Episode`] carries everything it needs from one cycle to
//! the next (the integrator included, with its proposed step size), so an episode resumed from a
//! copy taken at a cycle boundary gives the same bits as one run from the start. The cache keeps
//! that copy after every cycle, keyed by (terrain, action prefix); the robot and start are fixed
//! per cache. A learner's proposals share long prefixes (the greedy part of an ε-greedy policy),
//! so part of each episode is read instead of simulated.

use std::collections::HashMap;

use crate::error::CoreError;
use crate::learn::EpisodeResult;
use crate::sim::{Episode, Robot, SimOptions, Start};
use crate::terrain::Terrain;

/// Most cycle-boundary states one cache keeps (each a few kB); past it, nothing more is stored
/// and episodes still run, only without new entries.
const MAX_ENTRIES: usize = 1 << 14;

/// Cycle-boundary states of the episodes run so far, for one robot and start.
pub struct PrefixCache<'a> {
    robot: &'a Robot,
    start: Start,
    states: HashMap<(usize, Vec<usize>), Episode<&'a Robot, &'a Terrain>>,
    /// Cycles read from the cache and cycles simulated, for the benchmarks.
    reused: u64,
    simulated: u64,
}

impl<'a> PrefixCache<'a> {
    /// An empty cache for episodes of `robot` from `start`.
    pub fn new(robot: &'a Robot, start: Start) -> Self {
        PrefixCache { robot, start, states: HashMap::new(), reused: 0, simulated: 0 }
    }

    /// Runs `actions` (indices into `actions_hz`, Hz) on terrain `terrain_index` (`terrain`) as
    /// [`super::run_episode`] does, with the same result to the bit: the episode's result for
    /// the learner, its duration (s) and its status.
    pub fn run_episode(
        &mut self,
        terrain_index: usize,
        terrain: &'a Terrain,
        actions_hz: &[f64],
        actions: &[usize],
    ) -> Result<(EpisodeResult, f64, String), CoreError> {
        // Every prefix of a stored prefix is stored too, so the longest one is found going up.
        let mut key = (terrain_index, Vec::with_capacity(actions.len()));
        let mut resumed = None;
        for &a in actions {
            key.1.push(a);
            match self.states.get(&key) {
                Some(ep) => resumed = Some(ep),
                None => {
                    key.1.pop();
                    break;
                }
            }
        }
        let mut episode = match resumed {
            Some(ep) => ep.clone(),
            None => Episode::new(self.robot, terrain, self.start, SimOptions::default())?,
        };
        let mut done = key.1.len();
        self.reused += done as u64;
        while !episode.is_over() && done < actions.len() {
            episode.advance(actions_hz[actions[done]])?;
            done += 1;
            self.simulated += 1;
            key.1.push(actions[done - 1]);
            if self.states.len() < MAX_ENTRIES {
                self.states.insert(key.clone(), episode.clone());
            }
        }
        let o = episode.outcome();
        let failed = o.status != "completed";
        let result = EpisodeResult {
            actions: actions.to_vec(),
            steps_completed: o.cycles_completed,
            failed,
            distance_m: o.distance,
        };
        Ok((result, o.duration, o.status))
    }

    /// Cycles read from the cache and cycles simulated so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.reused, self.simulated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::run_episode;
    use crate::params::RobotParams;

    #[test]
    fn shared_prefixes_give_the_bits_of_a_fresh_run() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let steps = Terrain::three_steps(0.01).unwrap();
        let flat = Terrain::flat();
        let hz = [1.5, 2.1, 2.7, 3.3];
        let start = Start::default();
        let mut cache = PrefixCache::new(&robot, start);
        // Policies that share prefixes of several lengths, on two terrains, and one repeated.
        let policies: [&[usize]; 6] = [
            &[2, 2, 2, 2, 2, 2],
            &[2, 2, 2, 1, 1, 1],
            &[2, 2, 2, 1, 3, 0],
            &[2, 2],
            &[2, 2, 2, 2, 2, 2],
            &[0, 3, 0, 3, 0, 3],
        ];
        for (i, p) in policies.iter().enumerate() {
            for (ti, t) in [(0, &flat), (1, &steps)] {
                let fresh = run_episode(&robot, t, &start, &hz, p).unwrap();
                let cached = cache.run_episode(ti, t, &hz, p).unwrap();
                assert_eq!(fresh.0.distance_m.to_bits(), cached.0.distance_m.to_bits(), "policy {i} terrain {ti}");
                assert_eq!(fresh.1.to_bits(), cached.1.to_bits(), "policy {i} terrain {ti}");
                assert_eq!(fresh, cached, "policy {i} terrain {ti}");
            }
        }
        let (reused, simulated) = cache.counts();
        // The second policy reads three cycles, the third four, the fourth and fifth all theirs.
        assert!(reused >= 2 * (3 + 4 + 2 + 6), "reused {reused}, simulated {simulated}");
    }
}
