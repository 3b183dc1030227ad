//! Continuous margins of the scorecard's claims, for a search over robots to optimise, and
//! bootstrap confidence of each verdict over the random-sequence sample (docs/fidelity.md).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{score, Scorecard, Task, TaskResult};
use crate::sim::Robot;

/// How far each claim is from its threshold, on the side of the verdict: a claim is met
/// exactly when its margin is ≥ 0 (`step_limit`: > 0). Unlike the met count, every margin moves
/// with the robot, so candidates that meet no more claims can still be ranked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// Claim 1: share of the action frequencies hopping forward for 30 cycles, − 0.7.
    pub self_stable: f64,
    /// Claim 4: best random 20-step speed over the best fixed one, − 1.5.
    pub sequences_beat_fixed: f64,
    /// Claim 5: the smallest of half the mean 1–3 cm climb share minus the mean 4–5 cm one,
    /// and the climb shares at 1, 2, 3 cm and the −5 cm drop (each must be > 0).
    pub step_limit: f64,
    /// Claim 6: mean stance knee excursion over the failure range, − 0.25.
    pub knee_spring: f64,
    /// Claim 7: 0.2 − share of random 50-step sequences surviving 20 steps.
    pub learning_needed: f64,
}

impl Margins {
    /// The margins of a scorecard.
    pub fn of(card: &Scorecard) -> Margins {
        let value = |id: &str| card.claims.iter().find(|c| c.id == id).map_or(f64::NAN, |c| c.value);
        let rate = |h: f64| card.steps.iter().find(|s| (s.0 - h).abs() < 1e-12).map_or(0.0, |s| s.1);
        let (r1, r2, r3) = (rate(0.01), rate(0.02), rate(0.03));
        let tall = (rate(0.04) + rate(0.05)) / 2.0;
        let ratio_margin = 0.5 * (r1 + r2 + r3) / 3.0 - tall;
        Margins {
            self_stable: value("self_stable") - 0.7,
            sequences_beat_fixed: value("sequences_beat_fixed") - 1.5,
            step_limit: [ratio_margin, r1, r2, r3, rate(-0.05)].into_iter().fold(f64::INFINITY, f64::min),
            knee_spring: value("knee_spring") - 0.25,
            learning_needed: 0.2 - value("learning_needed"),
        }
    }
}

/// One claim's verdict under resampling of the random sequences.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confidence {
    /// The claim's id.
    pub id: String,
    /// Its value on the sample itself (the scorecard's `value`).
    pub value: f64,
    /// 2.5% and 97.5% percentiles of the value over the resamples (equal to `value` for a claim
    /// that no random sequence enters).
    pub lo: f64,
    /// See `lo`.
    pub hi: f64,
    /// Share of the resamples in which the claim is met.
    pub met_share: f64,
}

impl Confidence {
    /// Whether at least 95% of the resamples agree on the verdict.
    pub fn robust(&self) -> bool {
        self.met_share >= 0.95 || self.met_share <= 0.05
    }
}

/// Bootstrap of the scorecard: `resamples` times, each group of random sequences (one per
/// terrain and length) is redrawn with replacement from itself, and the results scored again.
/// Deterministic for a `seed`. The fixed frequencies and the return map are not resampled.
pub fn bootstrap(
    robot: &Robot,
    tasks: &[Task],
    results: &[TaskResult],
    resamples: usize,
    seed: u64,
) -> Vec<Confidence> {
    bootstrap_cancellable(robot, tasks, results, resamples, seed, &|| {}, &|| false)
        .expect("a bootstrap that is never cancelled runs to its end")
}

/// [`bootstrap`], telling `on_resample` after every resample and asking `cancelled` before
/// each: `None` as soon as it says true, for callers that show progress and answer Ctrl-C.
pub fn bootstrap_cancellable(
    robot: &Robot,
    tasks: &[Task],
    results: &[TaskResult],
    resamples: usize,
    seed: u64,
    on_resample: &dyn Fn(),
    cancelled: &dyn Fn() -> bool,
) -> Option<Vec<Confidence>> {
    let card = score(robot, tasks, results);
    // Positions of each group's tasks, in task order.
    let mut groups: Vec<((u64, usize), Vec<usize>)> = vec![];
    for (i, t) in tasks.iter().enumerate() {
        if let Task::Random { height, steps, .. } = t {
            let key = (height.to_bits(), *steps);
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push(i),
                None => groups.push((key, vec![i])),
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut values: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); card.claims.len()];
    let mut met = vec![0usize; card.claims.len()];
    let mut drawn = results.to_vec();
    for _ in 0..resamples {
        if cancelled() {
            return None;
        }
        for (_, pos) in &groups {
            for &p in pos {
                drawn[p] = results[pos[rng.random_range(0..pos.len())]].clone();
            }
        }
        let c = score(robot, tasks, &drawn);
        for (k, claim) in c.claims.iter().enumerate() {
            values[k].push(claim.value);
            met[k] += usize::from(claim.met);
        }
        on_resample();
    }
    let confidence = card
        .claims
        .iter()
        .enumerate()
        .map(|(k, claim)| {
            let v = &mut values[k];
            v.sort_by(f64::total_cmp);
            let q = |f: f64| if v.is_empty() { claim.value } else { v[((v.len() - 1) as f64 * f).round() as usize] };
            Confidence {
                id: claim.id.clone(),
                value: claim.value,
                lo: q(0.025),
                hi: q(0.975),
                met_share: if resamples == 0 {
                    f64::from(u8::from(claim.met))
                } else {
                    met[k] as f64 / resamples as f64
                },
            }
        })
        .collect();
    Some(confidence)
}

#[cfg(test)]
mod tests {
    use super::super::{plan, plan_with, STEP_HEIGHTS};
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::{Failure, Status};

    fn robot() -> Robot {
        Robot::new(RobotParams::default()).unwrap()
    }

    /// Results for `plan_with(n, 0, false)` without simulating: fixed run `i` completes when
    /// `stable(i)`, and random task `j` gets what `random(j, task)` says.
    fn fabricate(
        tasks: &[Task],
        stable: impl Fn(usize) -> bool,
        random: impl Fn(usize, &Task) -> TaskResult,
    ) -> Vec<TaskResult> {
        let (mut i, mut j) = (0, 0);
        tasks
            .iter()
            .map(|t| match t {
                Task::Fixed(w) => {
                    i += 1;
                    let ok = stable(i - 1);
                    TaskResult::Fixed {
                        status: if ok { Status::Completed } else { Status::Failed(Failure::KneeTouch) },
                        cycles: if ok { 30 } else { 4 },
                        distance: 1.0,
                        speed: 0.1 * w,
                        knee_excursion: 0.2,
                    }
                }
                _ => {
                    j += 1;
                    random(j - 1, t)
                }
            })
            .collect()
    }

    fn run(status: &str, cycles: usize, speed: f64, x_end: f64) -> TaskResult {
        let status = if status == "completed" { Status::Completed } else { Status::Failed(Failure::KneeTouch) };
        TaskResult::Random { status, cycles, distance: x_end, speed, x_end }
    }

    #[test]
    fn plan_with_offsets_the_sequences_and_drops_the_map() {
        assert_eq!(plan(10), plan_with(10, 0, true));
        let t = plan_with(10, 30, false);
        assert!(!t.iter().any(|t| matches!(t, Task::Map(..))));
        assert_eq!(t.len(), 10 + 2 * 10 + STEP_HEIGHTS.len() * 5);
        let idx: Vec<usize> =
            t.iter().filter_map(|t| if let Task::Random { index, .. } = t { Some(*index) } else { None }).collect();
        assert_eq!((idx.iter().min(), idx.iter().max()), (Some(&30), Some(&39)));
    }

    #[test]
    fn margins_have_the_sign_of_the_verdicts() {
        let r = robot();
        let tasks = plan_with(40, 0, false);
        // A family of fabricated samples crossing every threshold.
        for k in 0..12usize {
            let results = fabricate(
                &tasks,
                |i| i < k,
                |j, t| match t {
                    Task::Random { height, steps: 30, index } => {
                        let pass = if *height > 0.035 { index % 12 < k / 3 } else { index % 12 < (k + 1) % 5 };
                        run("completed", 30, 0.1, if pass { 2.0 } else { 0.5 })
                    }
                    Task::Random { steps: 50, index, .. } => {
                        run("knee_touch", if index % 11 < k { 25 } else { 5 }, 0.1, 0.3)
                    }
                    _ => run("completed", 20, 0.05 * (j % 7) as f64 * k as f64 / 4.0, 1.0),
                },
            );
            let card = score(&r, &tasks, &results);
            let m = Margins::of(&card);
            let met = |id: &str| card.claims.iter().find(|c| c.id == id).unwrap().met;
            assert_eq!(met("self_stable"), m.self_stable >= -1e-12, "k {k}: {m:?}");
            assert_eq!(met("sequences_beat_fixed"), m.sequences_beat_fixed >= 0.0, "k {k}: {m:?}");
            assert_eq!(met("step_limit"), m.step_limit > 0.0, "k {k}: {m:?} {:?}", card.steps);
            assert_eq!(met("knee_spring"), m.knee_spring >= 0.0, "k {k}: {m:?}");
            assert_eq!(met("learning_needed"), m.learning_needed >= -1e-12, "k {k}: {m:?}");
        }
    }

    #[test]
    fn margins_of_known_shares() {
        let r = robot();
        let tasks = plan_with(20, 0, false);
        // 7 of 10 frequencies stable; 5 of 20 long sequences survive 20 steps.
        let results = fabricate(
            &tasks,
            |i| i < 7,
            |_, t| match t {
                Task::Random { steps: 50, index, .. } => run("knee_touch", if *index < 5 { 20 } else { 3 }, 0.1, 0.3),
                _ => run("knee_touch", 3, 0.0, 0.3),
            },
        );
        let m = Margins::of(&score(&r, &tasks, &results));
        assert!(m.self_stable.abs() < 1e-12, "{m:?}");
        assert!((m.learning_needed - (0.2 - 0.25)).abs() < 1e-12, "{m:?}");
        // No climbs at all: the step claim is not met and its margin is zero, not positive.
        assert_eq!(m.step_limit, 0.0);
    }

    #[test]
    fn bootstrap_of_one_winner_in_n_meets_like_the_binomial() {
        let r = robot();
        let n = 50;
        let tasks = plan_with(n, 0, false);
        // Best fixed speed 0.33 m/s (3.3 Hz × 0.1); one 20-step sequence of n at 0.6 m/s beats
        // 1.5× it, the rest crawl. The claim is met on the sample; a resample of n keeps the
        // winner with probability 1 − (1 − 1/n)^n ≈ 0.636.
        let results = fabricate(
            &tasks,
            |_| true,
            |_, t| match t {
                Task::Random { steps: 20, index: 0, .. } => run("completed", 20, 0.6, 3.0),
                _ => run("completed", 20, 0.1, 1.0),
            },
        );
        let conf = bootstrap(&r, &tasks, &results, 4000, 1);
        let c = conf.iter().find(|c| c.id == "sequences_beat_fixed").unwrap();
        let expected = 1.0 - (1.0 - 1.0 / n as f64).powi(n as i32);
        assert!((c.met_share - expected).abs() < 0.03, "{c:?} vs {expected}");
        assert!(!c.robust());
        assert!((c.value - 0.6 / 0.33).abs() < 1e-9 && c.hi == c.value && c.lo < c.value, "{c:?}");
        // Claims no random sequence enters do not move.
        let s = conf.iter().find(|c| c.id == "self_stable").unwrap();
        assert_eq!((s.lo, s.hi, s.met_share), (1.0, 1.0, 1.0));
        assert!(s.robust());
        // The same seed, the same answer.
        assert_eq!(conf, bootstrap(&r, &tasks, &results, 4000, 1));
    }

    #[test]
    fn bootstrap_interval_covers_a_share() {
        let r = robot();
        let tasks = plan_with(100, 0, false);
        // 30 of 100 long sequences survive: the share's 95% interval is about ±0.09.
        let results = fabricate(
            &tasks,
            |_| true,
            |_, t| match t {
                Task::Random { steps: 50, index, .. } => {
                    run("knee_touch", if *index % 10 < 3 { 30 } else { 2 }, 0.1, 0.3)
                }
                _ => run("knee_touch", 2, 0.0, 0.3),
            },
        );
        let conf = bootstrap(&r, &tasks, &results, 2000, 7);
        let c = conf.iter().find(|c| c.id == "learning_needed").unwrap();
        assert!((c.value - 0.3).abs() < 1e-12);
        assert!(c.lo > 0.19 && c.lo < 0.23 && c.hi > 0.37 && c.hi < 0.41, "{c:?}");
        assert!(c.met_share < 0.05 && c.robust(), "{c:?}");
    }
}
