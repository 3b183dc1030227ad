//! The open-loop learner of §IV.A: `Q(N, a)`, one row per leg step (see [`super`] for eq. 6–8
//! and the reproducibility contract).

use rand::RngCore;
use serde::{Deserialize, Serialize};

use super::{LearnerConfig, RouletteRule};
use crate::error::LearnError;

/// What one episode of policy `π^t` did, as reported by the caller after running it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The action index (into [`LearnerConfig::actions_hz`]) executed at each leg step, usually
    /// the policy [`Learner::propose`] returned; entries past the executed steps are ignored.
    pub actions: Vec<usize>,
    /// Leg steps completed without failure; they are steps `0..steps_completed`.
    pub steps_completed: usize,
    /// Whether the episode ended by failing at step `steps_completed` (eq. 7's FailedStep).
    pub failed: bool,
    /// Final travelled distance, m: eq. 7's FinalDistance, the reward of every executed step
    /// but the failed one.
    pub distance_m: f64,
}

impl EpisodeResult {
    /// Number of executed leg steps: the completed ones plus the failed one, if any.
    fn executed(&self) -> usize {
        self.steps_completed.saturating_add(usize::from(self.failed))
    }
}

/// One executed step for eq. 8: in row `row` action `action` earned `reward`, and the next step
/// began in `next_row` (`None`: the episode ended there, the mean term is 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Row of Q the step was chosen from (a leg step, or an observed state).
    pub row: usize,
    /// Action index taken.
    pub action: usize,
    /// Eq. 7's reward: the final distance in m, or the fail reward for the failed step.
    pub reward: f64,
    /// Row of the next executed step, if any.
    pub next_row: Option<usize>,
}

/// The §IV.A learner: a validated [`LearnerConfig`] and the matrix `Q(N, a)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Learner {
    config: LearnerConfig,
    /// Row-major, `max_cycles × n_actions`; always finite.
    q: Vec<f64>,
}

impl Learner {
    /// A learner whose every Q entry is [`LearnerConfig::q_init`].
    pub fn new(config: LearnerConfig) -> Result<Self, LearnError> {
        config.validate()?;
        let q = vec![config.q_init; config.max_cycles * config.actions_hz.len()];
        Ok(Self { config, q })
    }

    /// A learner resuming from a saved Q matrix (row-major, `max_cycles × n_actions`), e.g. one
    /// returned by [`Learner::q`]; checks the configuration, the shape and that every entry is
    /// finite.
    pub fn from_q(config: LearnerConfig, q: Vec<f64>) -> Result<Self, LearnError> {
        config.validate()?;
        let n_actions = config.actions_hz.len();
        if q.len() != config.max_cycles * n_actions {
            return Err(LearnError::QShape { len: q.len(), max_cycles: config.max_cycles, n_actions });
        }
        if let Some(k) = q.iter().position(|v| !v.is_finite()) {
            return Err(LearnError::QNotFinite { step: k / n_actions, action: k % n_actions, value: q[k] });
        }
        Ok(Self { config, q })
    }

    /// The configuration this learner was built with.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }

    /// The whole Q matrix, row-major `max_cycles × n_actions`.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Row `step` of Q (0-based; leg step N = step + 1), one entry per action.
    ///
    /// # Panics
    /// If `step >= max_cycles`.
    pub fn q_row(&self, step: usize) -> &[f64] {
        let n = self.n_actions();
        &self.q[step * n..(step + 1) * n]
    }

    /// The roulette wheel of eq. 6 for row `step`: the probability of choosing each action.
    ///
    /// Softmax: `p(a) = exp((Q(i, a) − max Q(i, ·)) / ε) / Σ`, shifted by the row maximum so it
    /// cannot overflow. ε-greedy: `ε / n_actions` everywhere plus `1 − ε` on the argmax.
    ///
    /// # Panics
    /// If `step >= max_cycles`.
    pub fn probabilities(&self, step: usize) -> Vec<f64> {
        let row = self.q_row(step);
        let eps = self.config.epsilon;
        match self.config.rule {
            RouletteRule::Softmax => {
                let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let weights: Vec<f64> = row.iter().map(|&v| ((v - max) / eps).exp()).collect();
                let total: f64 = weights.iter().sum();
                weights.into_iter().map(|w| w / total).collect()
            }
            RouletteRule::EpsilonGreedy => {
                let best = argmax(row);
                let explore = eps / row.len() as f64;
                (0..row.len()).map(|a| explore + if a == best { 1.0 - eps } else { 0.0 }).collect()
            }
        }
    }

    /// Draws the policy `π^t` of eq. 6: one action index per leg step, `max_cycles` long; leg step
    /// `i` runs the motor at `actions_hz[policy[i]]` Hz. The RNG is consumed exactly as the
    /// module's reproducibility contract states.
    pub fn propose(&self, rng: &mut impl RngCore) -> Vec<usize> {
        (0..self.config.max_cycles).map(|step| self.draw(step, rng)).collect()
    }

    /// Learns from one episode: rewards by eq. 7 and updates by eq. 8,
    /// `Q(i, a_i) ← (1 − α) Q(i, a_i) + α (R(i) + γ · mean_a Q^t(i + 1, a))`, for every executed
    /// step `i`, where the mean is over the row of Q as it was before this episode (`Q^t`) and is
    /// 0 for the last row. On error Q is unchanged.
    pub fn update(&mut self, episode: &EpisodeResult) -> Result<(), LearnError> {
        let n_actions = self.n_actions();
        let max_cycles = self.config.max_cycles;
        let executed = episode.executed();
        if executed > max_cycles {
            return Err(LearnError::TooManySteps {
                steps_completed: episode.steps_completed,
                failed: episode.failed,
                max_cycles,
            });
        }
        if episode.actions.len() < executed {
            return Err(LearnError::MissingActions { len: episode.actions.len(), executed });
        }
        if let Some(step) = episode.actions[..executed].iter().position(|&a| a >= n_actions) {
            return Err(LearnError::ActionOutOfRange { step, index: episode.actions[step], n_actions });
        }
        if !episode.distance_m.is_finite() {
            return Err(LearnError::DistanceNotFinite(episode.distance_m));
        }

        let fail_reward = self.config.fail_reward;
        let transitions: Vec<Transition> = episode.actions[..executed]
            .iter()
            .enumerate()
            .map(|(step, &action)| Transition {
                row: step,
                action,
                // Eq. 7.
                reward: if episode.failed && step == episode.steps_completed {
                    fail_reward
                } else {
                    episode.distance_m
                },
                next_row: (step + 1 < max_cycles).then_some(step + 1),
            })
            .collect();
        self.update_transitions(&transitions)
    }

    /// Eq. 8 over any rows: `Q(r, a) ← (1 − α) Q(r, a) + α (R + γ · mean_a Q^t(r', a))` for every
    /// transition, the mean term 0 where there is no next row, every new value computed from
    /// `Q^t` before any is written back. [`Learner::update`] is this with row = leg step; a
    /// feedback learner passes observed states. On error Q is unchanged.
    pub fn update_transitions(&mut self, transitions: &[Transition]) -> Result<(), LearnError> {
        let n_actions = self.n_actions();
        let rows = self.config.max_cycles;
        for (step, t) in transitions.iter().enumerate() {
            if t.action >= n_actions {
                return Err(LearnError::ActionOutOfRange { step, index: t.action, n_actions });
            }
            if t.row >= rows || t.next_row.is_some_and(|r| r >= rows) {
                return Err(LearnError::RowOutOfRange { step, row: t.row.max(t.next_row.unwrap_or(0)), rows });
            }
        }
        let LearnerConfig { alpha, gamma, .. } = self.config;
        let mut new_values = Vec::with_capacity(transitions.len());
        for t in transitions {
            let next_mean = match t.next_row {
                Some(r) => self.q_row(r).iter().sum::<f64>() / n_actions as f64,
                None => 0.0,
            };
            let k = t.row * n_actions + t.action;
            let value = (1.0 - alpha) * self.q[k] + alpha * (t.reward + gamma * next_mean);
            if !value.is_finite() {
                return Err(LearnError::NonFiniteUpdate { step: t.row, action: t.action, value });
            }
            new_values.push((k, value));
        }
        for (k, value) in new_values {
            self.q[k] = value;
        }
        Ok(())
    }

    /// Spins the wheel of row `row` (eq. 6), consuming the RNG as the reproducibility contract
    /// states for one leg step.
    ///
    /// # Panics
    /// If `row >= max_cycles`.
    pub fn choose(&self, row: usize, rng: &mut impl RngCore) -> usize {
        self.draw(row, rng)
    }

    fn n_actions(&self) -> usize {
        self.config.actions_hz.len()
    }

    /// Spins the wheel of row `step`, consuming the RNG as the reproducibility contract states.
    fn draw(&self, step: usize, rng: &mut impl RngCore) -> usize {
        match self.config.rule {
            RouletteRule::Softmax => {
                let u = uniform(rng);
                let p = self.probabilities(step);
                let mut cumulative = 0.0;
                for (a, &pa) in p.iter().enumerate() {
                    cumulative += pa;
                    if u < cumulative {
                        return a;
                    }
                }
                // Rounding left the wheel's total just below u: take the last action that can
                // be chosen at all.
                p.iter().rposition(|&pa| pa > 0.0).unwrap_or(0)
            }
            RouletteRule::EpsilonGreedy => {
                let explore = uniform(rng);
                let pick = uniform(rng);
                let n = self.n_actions();
                if explore < self.config.epsilon {
                    ((pick * n as f64) as usize).min(n - 1)
                } else {
                    argmax(self.q_row(step))
                }
            }
        }
    }
}

/// A uniform f64 in `[0, 1)` from the top 53 bits of one `next_u64`: the portable conversion the
/// reproducibility contract fixes.
fn uniform(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Index of the largest entry, ties to the lowest index (both learners' greedy choice).
pub(crate) fn argmax(row: &[f64]) -> usize {
    let mut best = 0;
    for (a, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = a;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn config(max_cycles: usize, n_actions: usize) -> LearnerConfig {
        LearnerConfig {
            actions_hz: (0..n_actions).map(|a| 1.5 + 0.2 * a as f64).collect(),
            max_cycles,
            ..LearnerConfig::default()
        }
    }

    fn episode(actions: &[usize], steps_completed: usize, failed: bool, d: f64) -> EpisodeResult {
        EpisodeResult { actions: actions.to_vec(), steps_completed, failed, distance_m: d }
    }

    /// 3 steps × 2 actions, α = γ = 0.5, fail_reward = −5. Every number is dyadic, so the
    /// arithmetic is exact and compared with `==`.
    fn hand_learner() -> Learner {
        let cfg = LearnerConfig { alpha: 0.5, gamma: 0.5, ..config(3, 2) };
        // Q^t rows: [1, 2], [4, 0], [2, 6]; row means 1.5, 2, 4.
        Learner::from_q(cfg, vec![1.0, 2.0, 4.0, 0.0, 2.0, 6.0]).unwrap()
    }

    #[test]
    fn update_matches_hand_computation_with_failure_on_last_row() {
        let mut l = hand_learner();
        // Actions [1, 0, 1]; steps 0 and 1 completed, step 2 (the last row) failed; d = 3 m.
        l.update(&episode(&[1, 0, 1], 2, true, 3.0)).unwrap();
        // step 0, a = 1: R = 3,  mean Q^t row 1 = (4 + 0)/2 = 2 → 0.5·2 + 0.5·(3 + 0.5·2) = 3
        // step 1, a = 0: R = 3,  mean Q^t row 2 = (2 + 6)/2 = 4 → 0.5·4 + 0.5·(3 + 0.5·4) = 4.5
        // step 2, a = 1: R = −5, last row, mean term 0      → 0.5·6 + 0.5·(−5)          = 0.5
        // Updating in place from the last step back would feed step 1 the new row 2 (mean 1.25,
        // giving 3.8125) and step 0 that new row 1 (mean 1.90625, giving 2.9765625): only Q^t
        // gives the values below.
        assert_eq!(l.q(), &[1.0, 3.0, 4.5, 0.0, 2.0, 0.5]);
    }

    #[test]
    fn update_success_rewards_last_row_with_distance() {
        let mut l = hand_learner();
        // All 3 steps completed, no failure, d = 1 m, actions [0, 0, 0]:
        // step 0: 0.5·1 + 0.5·(1 + 0.5·2) = 1.5
        // step 1: 0.5·4 + 0.5·(1 + 0.5·4) = 3.5
        // step 2: 0.5·2 + 0.5·(1 + 0)     = 1.5   (last row: no successor)
        l.update(&episode(&[0, 0, 0], 3, false, 1.0)).unwrap();
        assert_eq!(l.q(), &[1.5, 2.0, 3.5, 0.0, 1.5, 6.0]);
    }

    #[test]
    fn update_touches_only_executed_steps() {
        // Failure at the very first step: only step 0 changes, and it gets −5, not the 10 m.
        // step 0, a = 0: 0.5·1 + 0.5·(−5 + 0.5·2) = −1.5
        let mut l = hand_learner();
        l.update(&episode(&[0, 1, 1], 0, true, 10.0)).unwrap();
        assert_eq!(l.q(), &[-1.5, 2.0, 4.0, 0.0, 2.0, 6.0]);
        // One completed step, then the episode stopped without failing; extra actions ignored.
        // step 0, a = 1: 0.5·2 + 0.5·(2 + 0.5·2) = 2.5
        let mut l = hand_learner();
        l.update(&episode(&[1, 1, 1], 1, false, 2.0)).unwrap();
        assert_eq!(l.q(), &[1.0, 2.5, 4.0, 0.0, 2.0, 6.0]);
    }

    #[test]
    fn update_rejects_bad_episodes_and_leaves_q_alone() {
        let mut l = hand_learner();
        let before = l.q().to_vec();
        let cases = [
            (episode(&[0, 0, 0], 3, true, 1.0), "steps_completed = 3"),
            (episode(&[0, 0, 0], 4, false, 1.0), "max_cycles = 3"),
            (episode(&[0], 1, true, 1.0), "actions has 1 entries"),
            (episode(&[0, 2, 0], 2, false, 1.0), "actions[1] = 2"),
            (episode(&[0, 0, 0], 1, false, f64::NAN), "distance_m = NaN"),
        ];
        for (ep, needle) in cases {
            let msg = l.update(&ep).unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
            assert_eq!(l.q(), before.as_slice());
        }
        // An action index past the executed steps is not checked: it was never run.
        l.update(&episode(&[0, 9], 1, false, 1.0)).unwrap();
    }

    #[test]
    fn update_refuses_to_overflow_q() {
        let cfg = LearnerConfig { alpha: 1.0, gamma: 1.0, ..config(2, 2) };
        // Row 1 sums to +inf, so eq. 8's mean term overflows for step 0.
        let mut l = Learner::from_q(cfg, vec![0.0, 0.0, f64::MAX, f64::MAX]).unwrap();
        let err = l.update(&episode(&[0], 1, false, 1.0)).unwrap_err();
        assert!(matches!(err, LearnError::NonFiniteUpdate { step: 0, action: 0, .. }), "{err}");
        assert_eq!(l.q(), &[0.0, 0.0, f64::MAX, f64::MAX]);
    }

    /// Pearson χ² statistic of `counts` against `probs`.
    fn chi_square(counts: &[usize], probs: &[f64]) -> f64 {
        let n: usize = counts.iter().sum();
        counts
            .iter()
            .zip(probs)
            .map(|(&c, &p)| {
                let expected = p * n as f64;
                (c as f64 - expected).powi(2) / expected
            })
            .sum()
    }

    /// Critical values of χ² at p = 0.001 by degrees of freedom.
    fn chi_square_critical(dof: usize) -> f64 {
        match dof {
            3 => 16.266,
            9 => 27.877,
            _ => unreachable!("no table entry for {dof} degrees of freedom"),
        }
    }

    const DRAWS: usize = 20_000;

    /// Counts `DRAWS` spins of row 0's wheel.
    fn spin(l: &Learner, seed: u64) -> Vec<usize> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut counts = vec![0; l.config().actions_hz.len()];
        for _ in 0..DRAWS {
            counts[l.draw(0, &mut rng)] += 1;
        }
        counts
    }

    fn one_row(rule: RouletteRule, epsilon: f64, row: &[f64]) -> Learner {
        let cfg = LearnerConfig { rule, epsilon, ..config(1, row.len()) };
        Learner::from_q(cfg, row.to_vec()).unwrap()
    }

    #[test]
    fn softmax_frequencies_match_probabilities() {
        let row = [0.0, 1.0, 2.0, 0.5];
        let l = one_row(RouletteRule::Softmax, 1.0, &row);
        let p = l.probabilities(0);
        let z: f64 = row.iter().map(|v| v.exp()).sum();
        for (pa, v) in p.iter().zip(row) {
            assert!((pa - v.exp() / z).abs() < 1e-12);
        }
        let stat = chi_square(&spin(&l, 11), &p);
        assert!(stat < chi_square_critical(3), "χ² = {stat}");
        // The test has power: the same counts are far from a uniform wheel.
        assert!(chi_square(&spin(&l, 11), &[0.25; 4]) > 100.0);
    }

    #[test]
    fn epsilon_greedy_frequencies_match_probabilities() {
        // Tie between actions 1 and 3: the argmax is the lower index, 1.
        let l = one_row(RouletteRule::EpsilonGreedy, 0.3, &[0.0, 3.0, 1.0, 3.0]);
        let p = l.probabilities(0);
        let expected = [0.075, 0.775, 0.075, 0.075];
        for (pa, e) in p.iter().zip(expected) {
            assert!((pa - e).abs() < 1e-12, "{p:?}");
        }
        let stat = chi_square(&spin(&l, 12), &p);
        assert!(stat < chi_square_critical(3), "χ² = {stat}");
        // ε = 0 is pure greedy.
        let greedy = one_row(RouletteRule::EpsilonGreedy, 0.0, &[0.0, 3.0, 1.0, 3.0]);
        assert_eq!(spin(&greedy, 13), [0, DRAWS, 0, 0]);
    }

    #[test]
    fn uniform_row_gives_uniform_choice() {
        // Softmax on equal Q values is uniform at any temperature; ε-greedy is uniform at ε = 1
        // (below that, ties go to action 0).
        for (rule, epsilon) in [(RouletteRule::Softmax, 0.5), (RouletteRule::EpsilonGreedy, 1.0)] {
            let l = one_row(rule, epsilon, &[0.7; 10]);
            assert!(l.probabilities(0).iter().all(|&p| (p - 0.1).abs() < 1e-15));
            let stat = chi_square(&spin(&l, 14), &[0.1; 10]);
            assert!(stat < chi_square_critical(9), "{rule:?}: χ² = {stat}");
        }
    }

    #[test]
    fn temperature_controls_randomness() {
        let row = [0.0, 1.0, 2.0, 0.5];
        let hot = one_row(RouletteRule::Softmax, 1e6, &row);
        assert!(hot.probabilities(0).iter().all(|&p| (p - 0.25).abs() < 1e-5));
        let stat = chi_square(&spin(&hot, 15), &[0.25; 4]);
        assert!(stat < chi_square_critical(3), "χ² = {stat}");
        let cold = one_row(RouletteRule::Softmax, 1e-3, &row);
        assert_eq!(cold.probabilities(0), [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(spin(&cold, 16), [0, 0, DRAWS, 0]);
        // Extreme but valid inputs stay finite.
        let wide = one_row(RouletteRule::Softmax, f64::MIN_POSITIVE, &[-1e308, 1e308]);
        assert_eq!(wide.probabilities(0), [0.0, 1.0]);
    }

    /// Hidden-target toy: the episode fails at the first step whose action differs from the
    /// target, and the distance is the number of correct steps (m).
    fn run_toy(target: &[usize], policy: &[usize]) -> EpisodeResult {
        let correct = target.iter().zip(policy).take_while(|(t, p)| t == p).count();
        episode(policy, correct, correct < target.len(), correct as f64)
    }

    #[test]
    fn learner_finds_hidden_sequence() {
        let target = [2, 0, 1, 1, 0, 2];
        let softmax = LearnerConfig { alpha: 0.5, gamma: 0.9, epsilon: 1.0, ..config(6, 3) };
        let greedy = LearnerConfig { rule: RouletteRule::EpsilonGreedy, epsilon: 0.3, ..softmax.clone() };
        for cfg in [softmax, greedy] {
            for seed in 0..8 {
                let mut l = Learner::new(cfg.clone()).unwrap();
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                for _ in 0..300 {
                    let policy = l.propose(&mut rng);
                    l.update(&run_toy(&target, &policy)).unwrap();
                }
                // The target's entry is strictly the best of its row, so no tie decides it.
                for (i, &best) in target.iter().enumerate() {
                    let row = l.q_row(i);
                    let rivals = (0..3).filter(|&a| a != best).map(|a| row[a]);
                    assert!(
                        rivals.fold(f64::NEG_INFINITY, f64::max) < row[best],
                        "{:?}, seed {seed}, step {i}: {row:?}",
                        cfg.rule
                    );
                }
                let greedy: Vec<usize> = (0..6).map(|i| argmax(l.q_row(i))).collect();
                assert_eq!(greedy, target, "{:?}, seed {seed}", cfg.rule);
            }
        }
    }

    #[test]
    fn same_seed_same_policy() {
        let l = hand_learner();
        let a = l.propose(&mut ChaCha8Rng::seed_from_u64(7));
        let b = l.propose(&mut ChaCha8Rng::seed_from_u64(7));
        assert_eq!(a, b);
        assert_eq!(a.len(), 3);
        // Pinned draws on a uniform 10-action wheel (no `exp` rounding involved): changing how
        // the RNG is consumed breaks the reproducibility contract and this test.
        let flat = Learner::new(config(12, 10)).unwrap();
        let pinned = flat.propose(&mut ChaCha8Rng::seed_from_u64(2024));
        assert_eq!(pinned, [1, 9, 6, 9, 6, 4, 0, 3, 4, 8, 9, 6]);
    }

    #[test]
    fn validation_errors_name_field_and_value() {
        let base = LearnerConfig::default();
        let greedy = LearnerConfig { rule: RouletteRule::EpsilonGreedy, ..base.clone() };
        let cases = [
            (LearnerConfig { actions_hz: vec![], ..base.clone() }, "actions_hz = []"),
            (LearnerConfig { actions_hz: vec![1.5, -2.0], ..base.clone() }, "actions_hz[1] = -2"),
            (LearnerConfig { actions_hz: vec![f64::INFINITY], ..base.clone() }, "actions_hz[0] = inf"),
            (LearnerConfig { max_cycles: 0, ..base.clone() }, "max_cycles = 0"),
            (LearnerConfig { q_init: f64::NAN, ..base.clone() }, "q_init = NaN"),
            (LearnerConfig { alpha: 0.0, ..base.clone() }, "alpha = 0"),
            (LearnerConfig { alpha: 1.5, ..base.clone() }, "alpha = 1.5"),
            (LearnerConfig { gamma: -0.1, ..base.clone() }, "gamma = -0.1"),
            (LearnerConfig { gamma: f64::NAN, ..base.clone() }, "gamma = NaN"),
            (LearnerConfig { epsilon: 0.0, ..base.clone() }, "epsilon = 0"),
            (LearnerConfig { epsilon: f64::INFINITY, ..base.clone() }, "epsilon = inf"),
            (LearnerConfig { epsilon: 1.5, ..greedy.clone() }, "epsilon = 1.5"),
            (LearnerConfig { fail_reward: f64::NEG_INFINITY, ..base.clone() }, "fail_reward = -inf"),
        ];
        for (cfg, needle) in cases {
            let msg = Learner::new(cfg).unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
        }
        base.validate().unwrap();
        LearnerConfig { epsilon: 0.0, ..greedy }.validate().unwrap();
        LearnerConfig { epsilon: 5.0, ..base }.validate().unwrap();
    }

    #[test]
    fn from_q_checks_shape_and_finiteness() {
        let msg = Learner::from_q(config(3, 2), vec![0.0; 5]).unwrap_err().to_string();
        assert!(msg.contains("5 entries") && msg.contains("3 × 2"), "{msg}");
        let mut q = vec![0.0; 6];
        q[3] = f64::NAN;
        let err = Learner::from_q(config(3, 2), q).unwrap_err();
        assert!(matches!(err, LearnError::QNotFinite { step: 1, action: 1, .. }));
        let l = hand_learner();
        assert_eq!(l.q_row(2), &[2.0, 6.0]);
        assert_eq!(Learner::from_q(l.config().clone(), l.q().to_vec()).unwrap(), l);
    }
}
