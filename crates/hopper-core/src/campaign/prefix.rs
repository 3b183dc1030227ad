//! Episodes that share an action prefix share their state at every cycle boundary of it.
//!
//! A simulation is deterministic and [`Episode`] carries everything it needs from one cycle to
//! the next (the integrator included, with its proposed step size), so an episode resumed from a
//! copy taken at a cycle boundary gives the same bits as one run from the start. The cache keeps
//! that copy after every cycle, keyed by (terrain, action prefix); the robot and start are fixed
//! per cache. A learner's proposals share long prefixes (the greedy part of an ε-greedy policy),
//! so part of each episode is read instead of simulated.

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use crate::error::CoreError;
use crate::learn::EpisodeResult;
use crate::sim::{Episode, Robot, SimOptions, Start, Status};
use crate::terrain::Terrain;

use super::run::{episode_result, run_one_with};
use super::{CampaignConfig, RunResult};

/// Most cycle-boundary states one run's cache keeps, and most the campaign-wide one keeps (each a
/// few kB); past it, nothing more is stored and episodes still run, only without new entries.
const MAX_ENTRIES: usize = 1 << 14;

/// (terrain index, action prefix).
type Key = (usize, Vec<usize>);
type Stored<'a> = Episode<Arc<Robot>, &'a Terrain>;

/// Cycle-boundary states published by every run of one campaign, for the others to read.
///
/// The value stored under a key does not depend on which run simulated it, so which run got
/// there first (the thread schedule) changes the time taken, never a result.
pub struct SharedPrefixes<'a> {
    config: &'a CampaignConfig,
    robot: Arc<Robot>,
    states: RwLock<HashMap<Key, Stored<'a>>>,
}

impl<'a> SharedPrefixes<'a> {
    /// An empty cache for the runs of `config` (whose robot it compiles once).
    pub fn new(config: &'a CampaignConfig) -> Result<Self, CoreError> {
        let robot = Arc::new(Robot::new(config.robot.clone())?);
        Ok(SharedPrefixes { config, robot, states: RwLock::new(HashMap::new()) })
    }

    /// Runs learning run `index` of the campaign as [`super::run_one`] does, with the same
    /// result, reading and publishing cycle-boundary states here.
    pub fn run_one(
        &self,
        index: usize,
        on_episode: &(dyn Fn() + Sync),
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<RunResult>, CoreError> {
        run_one_with(self.config, index, Some(self), on_episode, cancelled)
    }

    fn read(&self) -> std::sync::RwLockReadGuard<'_, HashMap<Key, Stored<'a>>> {
        // A panic elsewhere cannot leave a half-inserted entry: reading on is sound.
        self.states.read().unwrap_or_else(|e| e.into_inner())
    }

    fn offer(&self, key: &Key, episode: &Stored<'a>) {
        if self.read().len() >= MAX_ENTRIES {
            return;
        }
        let mut states = self.states.write().unwrap_or_else(|e| e.into_inner());
        if states.len() < MAX_ENTRIES && !states.contains_key(key) {
            states.insert(key.clone(), episode.clone());
        }
    }
}

/// Cycle-boundary states of the episodes one learning run has simulated, in front of the
/// campaign's [`SharedPrefixes`] if it has one.
pub struct PrefixCache<'s, 'a> {
    robot: Arc<Robot>,
    start: Start,
    states: HashMap<Key, Stored<'a>>,
    shared: Option<&'s SharedPrefixes<'a>>,
    /// Cycles read from the caches and cycles simulated.
    reused: u64,
    simulated: u64,
}

impl<'s, 'a> PrefixCache<'s, 'a> {
    /// An empty cache for episodes of `robot` from `start`.
    pub fn new(robot: Arc<Robot>, start: Start) -> Self {
        PrefixCache { robot, start, states: HashMap::new(), shared: None, reused: 0, simulated: 0 }
    }

    /// An empty cache for one run of `shared`'s campaign, reading and publishing there too.
    pub fn with_shared(shared: &'s SharedPrefixes<'a>) -> Self {
        PrefixCache { shared: Some(shared), ..PrefixCache::new(shared.robot.clone(), shared.config.start) }
    }

    fn holds(&self, key: &Key) -> bool {
        self.states.contains_key(key) || self.shared.is_some_and(|s| s.read().contains_key(key))
    }

    fn take(&self, key: &Key) -> Option<Stored<'a>> {
        match self.states.get(key) {
            Some(ep) => Some(ep.clone()),
            None => self.shared.and_then(|s| s.read().get(key).cloned()),
        }
    }

    /// Runs `actions` (indices into `actions_hz`, Hz) on terrain `terrain_index` (`terrain`) as
    /// [`super::run_episode`] does, with the same result to the bit: the episode's result for
    /// the learner, its duration (s) and its status. `Ok(None)` once `cancelled` says true
    /// (asked within every cycle it simulates, [`Episode::advance_cancellable`]).
    pub fn run_episode(
        &mut self,
        terrain_index: usize,
        terrain: &'a Terrain,
        actions_hz: &[f64],
        actions: &[usize],
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Option<(EpisodeResult, f64, Status)>, CoreError> {
        // Every prefix of a stored prefix is stored too, so the longest one is found going up.
        let mut key = (terrain_index, Vec::with_capacity(actions.len()));
        for &a in actions {
            key.1.push(a);
            if !self.holds(&key) {
                key.1.pop();
                break;
            }
        }
        let resumed = if key.1.is_empty() { None } else { self.take(&key) };
        let mut episode = match resumed {
            Some(ep) => ep,
            None => {
                key.1.clear();
                Episode::new(self.robot.clone(), terrain, self.start, SimOptions::default())?
            }
        };
        let mut done = key.1.len();
        self.reused += done as u64;
        while !episode.is_over() && done < actions.len() {
            if episode.advance_cancellable(actions_hz[actions[done]], cancelled)?.is_none() {
                return Ok(None);
            }
            key.1.push(actions[done]);
            done += 1;
            self.simulated += 1;
            if let Some(shared) = self.shared {
                shared.offer(&key, &episode);
            }
            if self.states.len() < MAX_ENTRIES {
                self.states.insert(key.clone(), episode.clone());
            }
        }
        Ok(Some(episode_result(actions, episode.outcome())))
    }

    /// Cycles read from the caches and cycles simulated so far.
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
        let robot = Arc::new(Robot::new(RobotParams::default()).unwrap());
        let steps = Terrain::three_steps(0.01).unwrap();
        let flat = Terrain::flat();
        let hz = [1.5, 2.1, 2.7, 3.3];
        let start = Start::default();
        let mut cache = PrefixCache::new(robot.clone(), start);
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
                let cached = cache.run_episode(ti, t, &hz, p, &|| false).unwrap().unwrap();
                assert_eq!(fresh.0.distance_m.to_bits(), cached.0.distance_m.to_bits(), "policy {i} terrain {ti}");
                assert_eq!(fresh.1.to_bits(), cached.1.to_bits(), "policy {i} terrain {ti}");
                assert_eq!(fresh, cached, "policy {i} terrain {ti}");
            }
        }
        let (reused, simulated) = cache.counts();
        // The second policy reads three cycles, the third four, the fourth and fifth all theirs.
        assert!(reused >= 2 * (3 + 4 + 2 + 6), "reused {reused}, simulated {simulated}");
    }

    #[test]
    fn runs_sharing_states_give_the_results_of_runs_alone_in_any_order() {
        let learner = crate::learn::LearnerConfig { max_cycles: 12, ..Default::default() };
        let c = CampaignConfig::new(RobotParams::default(), Terrain::flat(), learner, 4, 12);
        let alone: Vec<_> =
            (0..4).map(|i| crate::campaign::run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
        let shared = SharedPrefixes::new(&c).unwrap();
        // Two threads, each its own order, so runs read states the other published.
        let (a, b) = std::thread::scope(|s| {
            let forward = s.spawn(|| [0, 1, 2, 3].map(|i| shared.run_one(i, &|| {}, &|| false).unwrap().unwrap()));
            let backward = s.spawn(|| [3, 2, 1, 0].map(|i| shared.run_one(i, &|| {}, &|| false).unwrap().unwrap()));
            (forward.join().unwrap(), backward.join().unwrap())
        });
        for i in 0..4 {
            assert_eq!(a[i], alone[i], "run {i}");
            assert_eq!(b[3 - i], alone[i], "run {i}");
        }
        assert!(!shared.read().is_empty());
    }
}
