//! Feedback policies: the §IV.A learner with Q(s, a) over a discretised observation.
//!
//! The paper's learner indexes Q's rows by the leg step. Here a row is a cell of the
//! [`crate::observe`] observation taken at the start of each motor cycle: every configured
//! quantity ([`crate::observe::BinSpec`]) is cut at its edges, and the cells of all quantities combine into one
//! state index (the first quantity most significant). The roulette of eq. 6 and the update of
//! eq. 7–8 are the open-loop learner's own ([`Learner::choose`], [`Learner::update_transitions`]):
//! each executed cycle moves `Q(s_i, a_i)` towards its eq. 7 reward plus γ times the mean of
//! `Q^t(s_{i+1}, ·)`, the row of the state the next cycle began in; the last executed cycle (the
//! failed one, or the last of `max_cycles`) has no successor and its mean term is 0.
//!
//! A learnt policy is played greedily: in state `s`, the action with the largest `Q(s, ·)` (ties
//! to the lowest index). A state the learner never updated (its row still all `q_init`) has
//! learnt nothing, and its argmax would be action 0 by the tie rule; it plays the greedy action
//! of the nearest state that was updated instead ([`FeedbackLearner::greedy`]). It needs only the configuration (actions, bins, `max_cycles`) and the
//! table, which a campaign file holds, so it replays on any terrain and start.

use rand::RngCore;

use super::{argmax, Learner, LearnerConfig, Transition};
use crate::error::{CoreError, LearnError};
use crate::observe::{BinSpec, Observation, STATE_NAMES};
use crate::sim::{Episode, Robot, SimOptions, SimResult, Start, Status};
use crate::terrain::Terrain;

/// Most states (cells over all bins) a feedback learner may have.
pub const MAX_STATES: usize = 100_000;

/// The bins a feedback campaign uses when the learner config gives none: the hip's horizontal
/// speed, its vertical speed (rising, falling, or near an apex) and the ground 0.3 m ahead
/// relative to the foot (an obstacle coming). 5 × 4 × 4 = 80 states. Picked by
/// `scripts/search_bins.py` (docs/generalization.md): the best of eight candidate sets on
/// validation terrains and perturbed starts, none of them the benchmark's test terrains.
pub fn default_bins() -> Vec<BinSpec> {
    let bin = |quantity: &str, edges: &[f64]| BinSpec { quantity: quantity.into(), edges: edges.to_vec() };
    vec![
        bin("xdot", &[0.1, 0.2, 0.3, 0.4]),
        bin("ydot", &[-0.3, 0.0, 0.3]),
        bin("ground_ahead_0.3", &[-0.02, 0.0, 0.02]),
    ]
}

/// Maps an observation to a state index: the observation to take and each bin's column in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Discretiser {
    observation: Observation,
    /// Per bin: its column in the observation vector and its edges.
    columns: Vec<(usize, Vec<f64>)>,
    n_states: usize,
}

impl Discretiser {
    /// Checks `bins` (at least one; known quantities; finite, strictly increasing edges; at most
    /// [`MAX_STATES`] states) and builds the observation they need. Errors name the field, e.g.
    /// `bins[1].edges[2]`.
    pub fn new(bins: &[BinSpec]) -> Result<Self, LearnError> {
        let bad =
            |field: String, value: String, requirement: &'static str| LearnError::Config { field, value, requirement };
        if bins.is_empty() {
            return Err(bad("bins".into(), "[]".into(), "at least one observation quantity to bin"));
        }
        let mut ahead: Vec<f64> = vec![];
        let mut columns = vec![];
        let mut n_states: usize = 1;
        for (b, spec) in bins.iter().enumerate() {
            let column = if let Some(c) = STATE_NAMES.iter().position(|q| *q == spec.quantity) {
                c
            } else if let Some(d) = spec.quantity.strip_prefix("ground_ahead_").and_then(|d| d.parse::<f64>().ok()) {
                if !(0.0..=5.0).contains(&d) {
                    return Err(bad(
                        format!("bins[{b}].quantity"),
                        format!("{:?}", spec.quantity),
                        "a look-ahead in [0, 5] m",
                    ));
                }
                let k = ahead.iter().position(|&a| a == d).unwrap_or_else(|| {
                    ahead.push(d);
                    ahead.len() - 1
                });
                STATE_NAMES.len() + k
            } else {
                return Err(bad(
                    format!("bins[{b}].quantity"),
                    format!("{:?}", spec.quantity),
                    "an observation quantity: foot_clearance, xdot, ydot, theta1, theta2, theta1dot, \
                     theta2dot or ground_ahead_<m>",
                ));
            };
            if spec.edges.is_empty() {
                return Err(bad(format!("bins[{b}].edges"), "[]".into(), "at least one edge"));
            }
            for (j, &e) in spec.edges.iter().enumerate() {
                if !e.is_finite() {
                    return Err(bad(format!("bins[{b}].edges[{j}]"), e.to_string(), "finite"));
                }
                if j > 0 && e <= spec.edges[j - 1] {
                    return Err(bad(
                        format!("bins[{b}].edges[{j}]"),
                        e.to_string(),
                        "edges sorted strictly increasing",
                    ));
                }
            }
            n_states = n_states.saturating_mul(spec.edges.len() + 1);
            if n_states > MAX_STATES {
                return Err(bad("bins".into(), format!("{n_states} states or more"), "at most 100000 states"));
            }
            columns.push((column, spec.edges.clone()));
        }
        if ahead.len() > crate::observe::MAX_AHEAD {
            return Err(bad(
                "bins".into(),
                format!("{} look-ahead points", ahead.len()),
                "at most 32 look-ahead points",
            ));
        }
        let observation = Observation::new(ahead).expect("look-ahead points checked above");
        Ok(Discretiser { observation, columns, n_states })
    }

    /// The observation the bins read.
    pub fn observation(&self) -> &Observation {
        &self.observation
    }

    /// Number of states: the product of every bin's cell count.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// The cell of every bin in state `state`, first bin first: the inverse of the combination
    /// [`Discretiser::state`] makes.
    pub fn cells(&self, state: usize) -> Vec<usize> {
        let mut rest = state;
        let mut cells: Vec<usize> = self
            .columns
            .iter()
            .rev()
            .map(|(_, edges)| {
                let cell = rest % (edges.len() + 1);
                rest /= edges.len() + 1;
                cell
            })
            .collect();
        cells.reverse();
        cells
    }

    /// The state index of observation vector `obs` (as [`Observation::observe`] writes it).
    pub fn state(&self, obs: &[f64]) -> usize {
        self.columns.iter().fold(0, |s, (c, edges)| {
            let cell = edges.partition_point(|&e| e <= obs[*c]);
            s * (edges.len() + 1) + cell
        })
    }
}

/// What one feedback episode did, for the learner: the state and action of every executed
/// cycle, and eq. 7's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackEpisode {
    /// State index at the start of each executed cycle.
    pub states: Vec<usize>,
    /// Action index of each executed cycle.
    pub actions: Vec<usize>,
    /// Cycles completed without failure.
    pub steps_completed: usize,
    /// Whether the last executed cycle failed.
    pub failed: bool,
    /// Final distance, m.
    pub distance_m: f64,
}

/// The §IV.A learner over observed states: a validated configuration (with its bins), the
/// discretiser and the table `Q(s, a)`.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackLearner {
    config: LearnerConfig,
    disc: Discretiser,
    /// The table, kept as an open-loop learner whose rows are states.
    table: Learner,
}

impl FeedbackLearner {
    /// A learner whose every entry is `q_init`; `config.bins` must name at least one quantity.
    pub fn new(config: LearnerConfig) -> Result<Self, LearnError> {
        let (disc, rows) = Self::parts(&config)?;
        Ok(FeedbackLearner { table: Learner::new(rows)?, config, disc })
    }

    /// A learner with a saved table (row-major, `n_states × n_actions`).
    pub fn from_q(config: LearnerConfig, q: Vec<f64>) -> Result<Self, LearnError> {
        let (disc, rows) = Self::parts(&config)?;
        Ok(FeedbackLearner { table: Learner::from_q(rows, q)?, config, disc })
    }

    fn parts(config: &LearnerConfig) -> Result<(Discretiser, LearnerConfig), LearnError> {
        config.validate()?;
        let disc = Discretiser::new(&config.bins)?;
        let rows = LearnerConfig { max_cycles: disc.n_states(), bins: vec![], ..config.clone() };
        Ok((disc, rows))
    }

    /// The configuration.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }

    /// The discretiser.
    pub fn discretiser(&self) -> &Discretiser {
        &self.disc
    }

    /// The table, row-major `n_states × n_actions`.
    pub fn q(&self) -> &[f64] {
        self.table.q()
    }

    /// Eq. 6's roulette on the row of `state`.
    pub fn choose(&self, state: usize, rng: &mut impl RngCore) -> usize {
        self.table.choose(state, rng)
    }

    /// Whether training ever updated the row of `state`: some entry differs from `q_init`.
    /// (An update that lands exactly on `q_init` in every entry would count as unvisited; with
    /// eq. 8's α-weighted averages of distances that does not happen in practice.)
    pub fn visited(&self, state: usize) -> bool {
        self.table.q_row(state).iter().any(|&q| q != self.config.q_init)
    }

    /// The nearest visited state to `state`: the fewest cells between them summed over the bins
    /// (the L1 distance on the grid of cells), ties to the lowest state index; `None` when no
    /// state was visited.
    pub fn nearest_visited(&self, state: usize) -> Option<usize> {
        let here = self.disc.cells(state);
        (0..self.disc.n_states()).filter(|&s| self.visited(s)).min_by_key(|&s| {
            let there = self.disc.cells(s);
            let steps: usize = here.iter().zip(&there).map(|(a, b)| a.abs_diff(*b)).sum();
            (steps, s)
        })
    }

    /// The greedy action of `state`: the largest entry of its row, ties to the lowest index. A
    /// state training never visited plays the greedy action of [`Self::nearest_visited`]
    /// instead (a neighbouring speed, clearance or ground cell), since its own row is still
    /// `q_init` and would always pick action 0; with no visited state at all, action 0.
    pub fn greedy(&self, state: usize) -> usize {
        let row = if self.visited(state) { state } else { self.nearest_visited(state).unwrap_or(state) };
        argmax(self.table.q_row(row))
    }

    /// Eq. 7–8 for one episode; on error the table is unchanged.
    pub fn update(&mut self, ep: &FeedbackEpisode) -> Result<(), LearnError> {
        let executed = ep.steps_completed + usize::from(ep.failed);
        if executed > self.config.max_cycles {
            return Err(LearnError::TooManySteps {
                steps_completed: ep.steps_completed,
                failed: ep.failed,
                max_cycles: self.config.max_cycles,
            });
        }
        if ep.actions.len() < executed || ep.states.len() < executed {
            let len = ep.actions.len().min(ep.states.len());
            return Err(LearnError::MissingActions { len, executed });
        }
        if !ep.distance_m.is_finite() {
            return Err(LearnError::DistanceNotFinite(ep.distance_m));
        }
        let transitions: Vec<Transition> = (0..executed)
            .map(|i| Transition {
                row: ep.states[i],
                action: ep.actions[i],
                reward: if ep.failed && i == ep.steps_completed { self.config.fail_reward } else { ep.distance_m },
                next_row: (i + 1 < executed).then(|| ep.states[i + 1]),
            })
            .collect();
        self.table.update_transitions(&transitions)
    }
}

/// Runs one episode of at most `config.max_cycles` cycles, choosing each cycle's action index
/// from the state at its start with `choose(state)`; the frequency is
/// `config.actions_hz[action]`. Returns what
/// the learner needs and everything the simulator recorded, or `None` once `cancelled` says
/// true (asked within every cycle, [`crate::sim::Episode::advance_cancellable`]). A policy
/// that ignores the state gives bit for bit what [`crate::simulate`] gives for the same
/// frequencies.
#[allow(clippy::too_many_arguments)]
pub fn run_feedback_episode(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    opts: &SimOptions,
    disc: &Discretiser,
    config: &LearnerConfig,
    mut choose: impl FnMut(usize) -> usize,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<(FeedbackEpisode, SimResult)>, CoreError> {
    let mut ep = Episode::new(robot, terrain, *start, *opts)?;
    let (mut states, mut actions, mut obs) = (vec![], vec![], vec![]);
    for _ in 0..config.max_cycles {
        disc.observation().observe(robot, terrain, ep.state(), &mut obs);
        let s = disc.state(&obs);
        let a = choose(s);
        if ep.advance_cancellable(config.actions_hz[a], cancelled)?.is_none() {
            return Ok(None);
        }
        states.push(s);
        actions.push(a);
        if ep.is_over() {
            break;
        }
    }
    let result = ep.finish();
    let o = &result.outcome;
    let fb = FeedbackEpisode {
        states,
        actions,
        steps_completed: o.cycles_completed,
        failed: o.status != Status::Completed,
        distance_m: o.distance,
    };
    Ok(Some((fb, result)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn bins(spec: &[(&str, &[f64])]) -> Vec<BinSpec> {
        spec.iter().map(|(q, e)| BinSpec { quantity: q.to_string(), edges: e.to_vec() }).collect()
    }

    fn config(n_actions: usize, max_cycles: usize, b: Vec<BinSpec>) -> LearnerConfig {
        LearnerConfig {
            actions_hz: (0..n_actions).map(|a| 1.5 + 0.2 * a as f64).collect(),
            max_cycles,
            bins: b,
            ..LearnerConfig::default()
        }
    }

    /// An observation vector of the default observation's length with `xdot` = `v`.
    fn obs_xdot(v: f64) -> Vec<f64> {
        let mut o = vec![0.0; 7];
        o[1] = v;
        o
    }

    #[test]
    fn states_combine_cells_first_bin_most_significant() {
        let d = Discretiser::new(&bins(&[("xdot", &[0.1, 0.2]), ("ground_ahead_0.3", &[0.0])])).unwrap();
        assert_eq!(d.n_states(), 6);
        assert_eq!(d.observation().ahead(), &[0.3]);
        // xdot 0.15 is cell 1; an edge value belongs to the cell above it; ahead 0.01 is cell 1.
        let mut o = obs_xdot(0.15);
        o.push(0.01);
        assert_eq!(d.state(&o), 3);
        o[1] = 0.2;
        o[7] = -0.5;
        assert_eq!(d.state(&o), 4);
        o[1] = -3.0;
        assert_eq!(d.state(&o), 0);
    }

    #[test]
    fn bad_bins_are_named() {
        let cases = [
            (bins(&[("xdoot", &[0.1])]), "bins[0].quantity = \"xdoot\""),
            (bins(&[("xdot", &[0.1]), ("ydot", &[0.2, 0.1])]), "bins[1].edges[1] = 0.1"),
            (bins(&[("xdot", &[0.1, 0.1])]), "edges sorted strictly increasing"),
            (bins(&[("xdot", &[f64::NAN])]), "bins[0].edges[0] = NaN"),
            (bins(&[("xdot", &[])]), "bins[0].edges = []"),
            (bins(&[("ground_ahead_9", &[0.0])]), "bins[0].quantity = \"ground_ahead_9\""),
            (vec![], "bins = []"),
        ];
        for (b, needle) in cases {
            let msg = FeedbackLearner::new(config(2, 3, b)).unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
        }
        let many: Vec<f64> = (0..400).map(f64::from).collect();
        let msg = Discretiser::new(&bins(&[("xdot", &many), ("ydot", &many)])).unwrap_err().to_string();
        assert!(msg.contains("160801 states") && msg.contains("at most 100000"), "{msg}");
    }

    #[test]
    fn update_matches_hand_computation_over_states() {
        // 2 states (xdot below / above 0.5) × 2 actions, α = γ = 0.5, fail reward −5; dyadic
        // numbers, so exact. Q^t: state 0 = [1, 2], state 1 = [4, 0]; row means 1.5 and 2.
        let cfg = LearnerConfig { alpha: 0.5, gamma: 0.5, ..config(2, 4, bins(&[("xdot", &[0.5])])) };
        let mut l = FeedbackLearner::from_q(cfg, vec![1.0, 2.0, 4.0, 0.0]).unwrap();
        // Cycles in states 1, 0, 1, each completed but the third, which failed; d = 3 m.
        let ep = FeedbackEpisode {
            states: vec![1, 0, 1],
            actions: vec![0, 1, 1],
            steps_completed: 2,
            failed: true,
            distance_m: 3.0,
        };
        l.update(&ep).unwrap();
        // (s=1, a=0): next state 0, mean 1.5: 0.5·4 + 0.5·(3 + 0.5·1.5) = 3.875
        // (s=0, a=1): next state 1, mean 2:   0.5·2 + 0.5·(3 + 0.5·2)   = 3
        // (s=1, a=1): failed, no successor:   0.5·0 + 0.5·(−5)          = −2.5
        // The open-loop learner (rows = leg steps) would give other values: its row 1 is not
        // the state the second cycle began in.
        assert_eq!(l.q(), &[1.0, 3.0, 3.875, -2.5]);
    }

    #[test]
    fn cells_invert_the_state_index() {
        let d =
            Discretiser::new(&bins(&[("xdot", &[0.1, 0.2]), ("ydot", &[0.0]), ("theta1", &[0.0, 1.0, 2.0])])).unwrap();
        assert_eq!(d.n_states(), 24);
        for s in 0..24 {
            let c = d.cells(s);
            assert_eq!(s, (c[0] * 2 + c[1]) * 4 + c[2], "{s}: {c:?}");
        }
        assert_eq!(d.cells(23), vec![2, 1, 3]);
    }

    #[test]
    fn unvisited_states_play_the_nearest_visited_states_action() {
        // 3 × 3 cells (xdot, ydot) × 3 actions, q_init 0. Visited: state 0 (cells 0,0) prefers
        // action 2, state 5 (cells 1,2) action 1, state 7 (cells 2,1) action 2 but from a
        // negative row (every entry moved below q_init is still visited).
        let cfg = config(3, 5, bins(&[("xdot", &[0.1, 0.2]), ("ydot", &[0.0, 1.0])]));
        let mut q = vec![0.0; 27];
        q[2] = 1.0;
        q[5 * 3 + 1] = 0.5;
        q[7 * 3..7 * 3 + 3].copy_from_slice(&[-3.0, -2.0, -1.0]);
        let l = FeedbackLearner::from_q(cfg.clone(), q).unwrap();
        let visited: Vec<usize> = (0..9).filter(|&s| l.visited(s)).collect();
        assert_eq!(visited, vec![0, 5, 7]);
        // Visited states play their own argmax.
        assert_eq!((l.greedy(0), l.greedy(5), l.greedy(7)), (2, 1, 2));
        // State 4 (1,1): 0 is 2 cells away, 5 and 7 one each; the tie goes to 5.
        assert_eq!(l.nearest_visited(4), Some(5));
        assert_eq!(l.greedy(4), 1);
        // State 1 (0,1): 0 is one cell away; state 6 (2,0): 7 is one away.
        assert_eq!((l.greedy(1), l.greedy(6)), (2, 2));
        // State 2 (0,2): 5 is one away, 0 two.
        assert_eq!(l.greedy(2), 1);
        // Without the fallback state 4 would take action 0, the lowest frequency.
        assert_eq!(argmax(&l.q()[12..15]), 0);
        // A table nothing visited plays action 0 everywhere.
        let fresh = FeedbackLearner::new(LearnerConfig { q_init: 2.0, ..cfg }).unwrap();
        assert_eq!(fresh.nearest_visited(4), None);
        assert!((0..9).all(|s| fresh.greedy(s) == 0));
    }

    #[test]
    fn update_refuses_bad_episodes_and_leaves_q_alone() {
        let cfg = config(2, 2, bins(&[("xdot", &[0.5])]));
        let mut l = FeedbackLearner::new(cfg).unwrap();
        let ep = |states: Vec<usize>, actions: Vec<usize>, done, failed| FeedbackEpisode {
            states,
            actions,
            steps_completed: done,
            failed,
            distance_m: 1.0,
        };
        for (e, needle) in [
            (ep(vec![0, 0, 0], vec![0, 0, 0], 3, false), "max_cycles = 2"),
            (ep(vec![0], vec![0, 0], 2, false), "1 entries"),
            (ep(vec![0, 2], vec![0, 0], 2, false), "row 2"),
            (ep(vec![0, 1], vec![0, 2], 2, false), "actions[1] = 2"),
        ] {
            let msg = l.update(&e).unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
            assert_eq!(l.q(), &[0.0; 4]);
        }
    }

    /// A toy where the right action depends on a state drawn at random every step: below
    /// xdot 0.5 action 0 is right, above it action 2. A wrong action fails the episode; the
    /// distance is the number of right steps. No fixed sequence passes six steps more than once
    /// in 64 episodes, yet a state-aware table can always pass.
    fn toy_episode(l: &FeedbackLearner, rng: &mut ChaCha8Rng, world: &mut ChaCha8Rng, greedy: bool) -> FeedbackEpisode {
        let (mut states, mut actions) = (vec![], vec![]);
        let mut failed = false;
        for _ in 0..6 {
            let x = if world.next_u32().is_multiple_of(2) { 0.25 } else { 0.75 };
            let s = l.discretiser().state(&obs_xdot(x));
            let a = if greedy { l.greedy(s) } else { l.choose(s, rng) };
            states.push(s);
            actions.push(a);
            if a != if x < 0.5 { 0 } else { 2 } {
                failed = true;
                break;
            }
        }
        let done = actions.len() - usize::from(failed);
        FeedbackEpisode { states, actions, steps_completed: done, failed, distance_m: done as f64 }
    }

    #[test]
    fn feedback_learner_solves_a_task_only_state_dependent_policies_solve() {
        let cfg = LearnerConfig { alpha: 0.5, gamma: 0.9, ..config(3, 6, bins(&[("xdot", &[0.5])])) };
        for seed in 0..6 {
            let mut l = FeedbackLearner::new(cfg.clone()).unwrap();
            let (mut rng, mut world) = (ChaCha8Rng::seed_from_u64(seed), ChaCha8Rng::seed_from_u64(100 + seed));
            for _ in 0..300 {
                let ep = toy_episode(&l, &mut rng, &mut world, false);
                l.update(&ep).unwrap();
            }
            assert_eq!((l.greedy(0), l.greedy(1)), (0, 2), "seed {seed}: {:?}", l.q());
            for _ in 0..20 {
                let ep = toy_episode(&l, &mut rng, &mut world, true);
                assert!(!ep.failed && ep.steps_completed == 6, "seed {seed}: {ep:?}");
            }
        }
        // The open-loop learner on the same task: its best fixed sequence fails most episodes.
        let open = LearnerConfig { alpha: 0.5, gamma: 0.9, ..config(3, 6, vec![]) };
        let mut l = Learner::new(open).unwrap();
        let (mut rng, mut world) = (ChaCha8Rng::seed_from_u64(0), ChaCha8Rng::seed_from_u64(100));
        let mut passed = 0;
        for e in 0..400 {
            let policy = l.propose(&mut rng);
            let mut done = 0;
            while done < 6 {
                let x_low = world.next_u32().is_multiple_of(2);
                if policy[done] != if x_low { 0 } else { 2 } {
                    break;
                }
                done += 1;
            }
            let failed = done < 6;
            passed += usize::from(e >= 300 && !failed);
            let ep =
                crate::learn::EpisodeResult { actions: policy, steps_completed: done, failed, distance_m: done as f64 };
            l.update(&ep).unwrap();
        }
        assert!(passed <= 10, "open loop passed {passed} of the last 100");
    }

    #[test]
    fn a_state_blind_table_replays_the_open_loop_simulation_bit_for_bit() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let start = Start::default();
        let disc = Discretiser::new(&default_bins()).unwrap();
        let cfg = LearnerConfig { max_cycles: 10, ..LearnerConfig::default() };
        let hz = &cfg.actions_hz;
        let actions = [3, 5, 7, 2, 4, 6, 8, 1, 3, 5];
        let mut k = 0;
        let choose = |_| {
            k += 1;
            actions[k - 1]
        };
        let (fb, res) =
            run_feedback_episode(&robot, &terrain, &start, &SimOptions::default(), &disc, &cfg, choose, &|| false)
                .unwrap()
                .unwrap();
        let omegas: Vec<f64> = actions.iter().map(|&a| hz[a]).collect();
        let open = crate::simulate(&robot, &terrain, &start, &omegas, &SimOptions::default()).unwrap();
        assert_eq!(res.outcome, open.outcome);
        assert_eq!(res.final_state, open.final_state);
        assert_eq!(fb.actions.len(), fb.states.len());
        assert_eq!(fb.steps_completed, open.outcome.cycles_completed);
        assert_eq!(fb.distance_m, open.outcome.distance);
        // The states seen differ from cycle to cycle (the robot speeds up from rest).
        assert!(fb.states.iter().any(|&s| s != fb.states[0]), "{:?}", fb.states);
    }
}
