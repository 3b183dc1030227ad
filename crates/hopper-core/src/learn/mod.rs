//! The Q-matrix learners of §IV.A (eq. 6–8): the paper's open-loop one, `Q(N, a)` over leg steps
//! ([`Learner`]), and its feedback form, `Q(s, a)` over observed states ([`feedback`]), with the
//! settings they share ([`LearnerConfig`]).
//!
//! The hopper's only control parameter is the hip motor frequency ω, chosen once per leg step and
//! held for that whole cycle. The learner keeps a matrix `Q(N, a)`: one row per leg step
//! `N = 1..=max_cycles` (stored 0-based, row `N - 1`) and one column per discrete action. No sensory
//! state is used; the leg-step count alone indexes the rows. A policy is a list of action indices,
//! one per leg step, and the frequency commanded at a step is `actions_hz[index]` in Hz.
//!
//! One learning episode `t` goes:
//!
//! 1. [`Learner::propose`] spins a roulette wheel on every row of `Q^t` (eq. 6). With
//!    [`RouletteRule::Softmax`] the wheel is `p(a) ∝ exp(Q(i, a) / ε)`, so a higher ε gives more
//!    random choices, as the paper says; with [`RouletteRule::EpsilonGreedy`] it is uniform with
//!    probability ε and otherwise the row's argmax (ties go to the lowest index).
//! 2. The caller runs the episode (this module knows nothing of the simulator) and reports an
//!    [`EpisodeResult`].
//! 3. [`Learner::update`] rewards each executed step (eq. 7): the failed step gets
//!    [`LearnerConfig::fail_reward`] and every other executed step gets the episode's final
//!    distance in m. Each executed step `i` then moves towards that reward plus the discounted
//!    mean of the next row of `Q^t` (eq. 8). Steps after the failure were never run and are left
//!    alone.
//!
//! # Reproducibility contract
//!
//! Given the same configuration, Q matrix and RNG state, [`Learner::propose`] returns the same
//! policy on any machine. To make that hold, the way random numbers are consumed is fixed and is
//! part of the contract: for every leg step, in order, the learner takes uniform numbers
//! `u = (rng.next_u64() >> 11) as f64 * 2^-53` in `[0, 1)` — exactly one per step for softmax,
//! exactly two per step for ε-greedy (the second is drawn even when the first says "exploit").
//! Softmax picks the first action whose cumulative probability exceeds `u`; ε-greedy explores when
//! `u₁ < ε` and then takes action `⌊u₂ · n_actions⌋`. The one platform dependence left is
//! `f64::exp` in the softmax wheel, which may differ by an ulp between math libraries; a draw can
//! only change if it lands within that ulp of a wheel boundary.

mod config;
pub mod feedback;
mod open_loop;

pub use crate::error::LearnError;
pub use config::{LearnerConfig, RouletteRule, PAPER_ACTIONS_HZ};
pub(crate) use open_loop::argmax;
pub use open_loop::{EpisodeResult, Learner, Transition};
