//! The scorecard: the paper's claims, each measured on a robot by a fixed, seeded set of
//! simulations (docs/fidelity.md explains every line).
//!
//! The work is a list of independent [`Task`]s, so a caller can run them in parallel; the
//! [`score`] of their results depends only on the robot and the task list.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::analysis::{return_map_point, ReturnRow};
use crate::error::CoreError;
use crate::learn::PAPER_ACTIONS_HZ;
use crate::sim::{simulate, Robot, SimOptions, Start, Status};
use crate::terrain::Terrain;

mod confidence;
pub use confidence::{bootstrap, bootstrap_cancellable, Confidence, Margins};

/// Seed of the scorecard's random sequences.
const SEED: u64 = 20_070_612;

/// One simulation of the scorecard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Task {
    /// 30 cycles at a fixed frequency (Hz) from y0 = 0.03 m, with the knee's stance excursion.
    Fixed(f64),
    /// One return-map cycle: (y0 m, ẋ0 m/s, ω Hz).
    Map(f64, f64, f64),
    /// A uniformly random sequence of `steps` actions on three steps of `height` m (0: flat);
    /// `index` picks the sequence.
    Random {
        /// Height of the three steps, m (0: flat ground).
        height: f64,
        /// Number of actions (leg steps) in the sequence.
        steps: usize,
        /// Which random sequence: its stream index.
        index: usize,
    },
}

/// What a task measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TaskResult {
    /// A fixed-frequency run: status, cycles completed, distance m, speed m/s, and the mean
    /// over stances of the knee's excursion (max − min θ2), rad.
    Fixed {
        /// How the run ended.
        status: Status,
        /// Cycles completed.
        cycles: usize,
        /// Distance travelled, m.
        distance: f64,
        /// Mean forward speed, m/s.
        speed: f64,
        /// Mean over stances of the knee's excursion, max − min θ2, rad.
        knee_excursion: f64,
    },
    /// A return-map row.
    Map(ReturnRow),
    /// A random sequence: status, cycles completed, distance m, speed m/s, final hip x m.
    Random {
        /// How the run ended.
        status: Status,
        /// Cycles completed.
        cycles: usize,
        /// Distance travelled, m.
        distance: f64,
        /// Mean forward speed, m/s.
        speed: f64,
        /// Final hip x, m.
        x_end: f64,
    },
}

/// Heights of the step-climbing claim, m (negative: the large down-step).
pub const STEP_HEIGHTS: [f64; 6] = [0.01, 0.02, 0.03, 0.04, 0.05, -0.05];

/// The scorecard's tasks: 10 fixed frequencies, a return map over the 0.02–0.06 m band and
/// above it, and random sequences on flat ground and on the Fig. 7 course.
pub fn plan(random_sequences: usize) -> Vec<Task> {
    plan_with(random_sequences, 0, true)
}

/// [`plan`] with the random sequences numbered from `first` (an independent set of the same
/// size for each `first` a multiple of `random_sequences` apart), and without the return map
/// (claims 2 and 3 then read as not met) unless `return_map`.
pub fn plan_with(random_sequences: usize, first: usize, return_map: bool) -> Vec<Task> {
    let mut t: Vec<Task> = PAPER_ACTIONS_HZ.iter().map(|&w| Task::Fixed(w)).collect();
    if return_map {
        push_map(&mut t);
    }
    for index in first..first + random_sequences {
        t.push(Task::Random { height: 0.0, steps: 20, index });
        t.push(Task::Random { height: 0.0, steps: 50, index });
    }
    for &h in &STEP_HEIGHTS {
        for index in first..first + random_sequences / 2 {
            t.push(Task::Random { height: h, steps: 30, index });
        }
    }
    t
}

/// The return-map tasks of [`plan`].
fn push_map(t: &mut Vec<Task>) {
    for i in 0..=16 {
        let y0 = 0.02 + 0.0025 * i as f64;
        for xd in [0.0, 0.2, 0.4] {
            for k in 0..=20 {
                t.push(Task::Map(round(y0), xd, round(1.5 + 0.1 * k as f64)));
            }
        }
    }
    for y0 in [0.07, 0.08, 0.09, 0.10] {
        for xd in [0.0, 0.2, 0.4] {
            for k in 0..=20 {
                t.push(Task::Map(y0, xd, round(1.5 + 0.1 * k as f64)));
            }
        }
    }
}

fn round(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

/// The random action sequence `index` of `steps` steps, Hz.
pub fn random_sequence(steps: usize, index: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    rng.set_stream(index as u64);
    (0..steps).map(|_| PAPER_ACTIONS_HZ[(rng.next_u64() % PAPER_ACTIONS_HZ.len() as u64) as usize]).collect()
}

/// Runs one task.
pub fn run_task(robot: &Robot, task: &Task) -> Result<TaskResult, CoreError> {
    match *task {
        Task::Fixed(w) => {
            let opts = SimOptions { sample_rate_hz: Some(1000.0), ..Default::default() };
            let res = simulate(robot, &Terrain::flat(), &Start::default(), &[w; 30], &opts)?;
            let tr = res.trajectory.as_ref().expect("a rate was given");
            // Excursion of θ2 over each contiguous stance (contact samples).
            let (mut sum, mut n, mut lo, mut hi, mut inside) = (0.0, 0, f64::MAX, f64::MIN, false);
            for (i, &m) in tr.mode.iter().enumerate() {
                if m > 0 {
                    lo = lo.min(tr.theta2[i]);
                    hi = hi.max(tr.theta2[i]);
                    inside = true;
                } else if inside {
                    sum += hi - lo;
                    n += 1;
                    (lo, hi, inside) = (f64::MAX, f64::MIN, false);
                }
            }
            let o = res.outcome;
            let knee_excursion = if n > 0 { sum / n as f64 } else { 0.0 };
            Ok(TaskResult::Fixed {
                status: o.status,
                cycles: o.cycles_completed,
                distance: o.distance,
                speed: o.speed,
                knee_excursion,
            })
        }
        Task::Map(y0, xd, w) => Ok(TaskResult::Map(return_map_point(robot, y0, xd, w)?)),
        Task::Random { height, steps, index } => {
            let terrain = if height == 0.0 { Terrain::flat() } else { Terrain::three_steps(height)? };
            let res =
                simulate(robot, &terrain, &Start::default(), &random_sequence(steps, index), &SimOptions::default())?;
            let o = res.outcome;
            Ok(TaskResult::Random {
                status: o.status,
                cycles: o.cycles_completed,
                distance: o.distance,
                speed: o.speed,
                x_end: res.final_state[0],
            })
        }
    }
}

/// One claim: the paper's value, ours, and whether ours reproduces it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// Short name.
    pub id: String,
    /// What the paper reports.
    pub paper: String,
    /// What we measured, in words.
    pub ours: String,
    /// The measured number the verdict rests on.
    pub value: f64,
    /// Whether the claim is met.
    pub met: bool,
}

/// The scorecard of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scorecard {
    /// The claims in the order of docs/fidelity.md.
    pub claims: Vec<Claim>,
    /// How many are met.
    pub met: usize,
    /// Step-climbing success fraction per height (m → fraction of random sequences that pass
    /// the third edge without failing).
    pub steps: Vec<(f64, f64)>,
}

fn claim(id: &str, paper: &str, ours: String, value: f64, met: bool) -> Claim {
    Claim { id: id.into(), paper: paper.into(), ours, value, met }
}

/// The results of [`plan`]'s tasks sorted by kind, for the claims to read.
struct Sorted<'a> {
    /// (ω Hz, hopped forward for all cycles, speed m/s, knee excursion rad) per fixed frequency.
    fixed: Vec<(f64, bool, f64, f64)>,
    /// The return-map rows.
    map: Vec<&'a ReturnRow>,
    /// (step height m, steps, result) per random sequence.
    random: Vec<(f64, usize, &'a TaskResult)>,
}

/// Scores the results of [`plan`]'s tasks (in the same order).
pub fn score(robot: &Robot, tasks: &[Task], results: &[TaskResult]) -> Scorecard {
    let mut r = Sorted { fixed: vec![], map: vec![], random: vec![] };
    for (t, res) in tasks.iter().zip(results) {
        match (t, res) {
            (Task::Fixed(w), TaskResult::Fixed { status, distance, speed, knee_excursion, .. }) => {
                r.fixed.push((*w, *status == Status::Completed && *distance > 0.0, *speed, *knee_excursion))
            }
            (Task::Map(..), TaskResult::Map(row)) => r.map.push(row),
            (Task::Random { height, steps, .. }, res) => r.random.push((*height, *steps, res)),
            _ => {}
        }
    }
    let (step_limit, steps) = step_limit(&r);
    let claims = vec![
        self_stable(&r),
        hold_apex(&r),
        gait_clusters(&r),
        sequences_beat_fixed(&r),
        step_limit,
        knee_spring(robot, &r),
        learning_needed(&r),
    ];
    let met = claims.iter().filter(|c| c.met).count();
    Scorecard { claims, met, steps }
}

/// Claim 1. Self-stability of open-loop hopping.
fn self_stable(r: &Sorted) -> Claim {
    let ok = r.fixed.iter().filter(|f| f.1).count();
    let frac = ok as f64 / r.fixed.len().max(1) as f64;
    claim(
        "self_stable",
        "open-loop hopping is self-stable over a broad part of 1.5–3.5 Hz",
        format!("{ok} of {} action frequencies hop forward for 30 cycles", r.fixed.len()),
        frac,
        frac >= 0.7,
    )
}

/// Claim 2. Holding any apex height in 0.02–0.06 m; higher starts map lower.
fn hold_apex(r: &Sorted) -> Claim {
    let band: Vec<&&ReturnRow> = r.map.iter().filter(|r| r.y0 <= 0.06 + 1e-9).collect();
    let mut starts: Vec<(f64, f64)> = band.iter().map(|r| (r.y0, r.xdot0)).collect();
    starts.dedup();
    let held = starts
        .iter()
        .filter(|s| band.iter().any(|r| (r.y0, r.xdot0) == **s && r.y1.is_some_and(|y1| (y1 - r.y0).abs() < 0.005)))
        .count();
    let held_frac = held as f64 / starts.len().max(1) as f64;
    let strict = band.iter().filter(|r| r.y1.is_some_and(|y1| (y1 - r.y0).abs() < 0.01)).count() as f64
        / band.len().max(1) as f64;
    let high: Vec<&&ReturnRow> = r.map.iter().filter(|r| r.y0 >= 0.07 - 1e-9 && r.y1.is_some()).collect();
    let lower = high.iter().filter(|r| r.y1.unwrap_or(f64::MAX) < r.y0).count() as f64 / high.len().max(1) as f64;
    claim(
        "hold_apex",
        "Fig. 3(a): every apex height 0.02–0.06 m can be held; higher starts map lower",
        format!(
            "{held} of {} starts have an ω with |y1 − y0| < 5 mm; {:.0}% of all (y0, ẋ0, ω) in the band land within 10 mm; {:.0}% of ok starts at 0.07–0.10 m map lower",
            starts.len(),
            100.0 * strict,
            100.0 * lower
        ),
        held_frac,
        held_frac >= 0.95 && lower >= 0.8,
    )
}

/// Claim 3. Gait clusters.
fn gait_clusters(r: &Sorted) -> Claim {
    let mean = |g: u8, f: fn(&ReturnRow) -> f64| {
        let v: Vec<f64> = r.map.iter().filter(|r| r.y1.is_some() && r.gait == Some(g)).map(|r| f(r)).collect();
        (v.iter().sum::<f64>() / v.len().max(1) as f64, v.len())
    };
    let (w1, n1) = mean(1, |r| r.omega);
    let (w2, n2) = mean(2, |r| r.omega);
    let (h1, _) = mean(1, |r| r.y0);
    let (h2, _) = mean(2, |r| r.y0);
    claim(
        "gait_clusters",
        "two clusters: Gait 1 at lower heights and frequencies, Gait 2 at higher",
        format!("Gait 1: {n1} cycles, mean ω {w1:.2} Hz, y0 {h1:.3} m; Gait 2: {n2} cycles, mean ω {w2:.2} Hz, y0 {h2:.3} m"),
        w2 - w1,
        n1 > 0 && n2 > 0 && w1 < w2 && h1 < h2,
    )
}

/// Claim 4. Per-step sequences beat the best fixed frequency.
fn sequences_beat_fixed(r: &Sorted) -> Claim {
    let best_fixed = r.fixed.iter().filter(|f| f.1).map(|f| f.2).fold(0.0, f64::max);
    let best_random = r
        .random
        .iter()
        .filter(|(h, s, _)| *h == 0.0 && *s == 20)
        .filter_map(|(_, _, r)| match r {
            TaskResult::Random { status, distance, speed, .. } if *status == Status::Completed && *distance > 0.0 => {
                Some(*speed)
            }
            _ => None,
        })
        .fold(0.0, f64::max);
    let ratio = if best_fixed > 0.0 { best_random / best_fixed } else { 0.0 };
    claim(
        "sequences_beat_fixed",
        "optimised per-step sequences 0.48 m/s vs the best fixed frequency 0.18 m/s (2.7×)",
        format!("best random 20-step sequence {best_random:.3} m/s vs best fixed {best_fixed:.3} m/s ({ratio:.2}×)"),
        ratio,
        ratio >= 1.5,
    )
}

/// Claim 6. The knee works as a spring.
fn knee_spring(robot: &Robot, r: &Sorted) -> Claim {
    let m = robot.model();
    let range = m.fail_max - m.fail_min;
    let exc = r.fixed.iter().map(|f| f.3).sum::<f64>() / r.fixed.len().max(1) as f64;
    claim(
        "knee_spring",
        "the passive knee stores and returns energy: its stance excursion is a large part of its range",
        format!(
            "mean stance excursion {:.1}° of a {:.0}° failure range ({:.0}%)",
            exc.to_degrees(),
            range.to_degrees(),
            100.0 * exc / range
        ),
        exc / range,
        exc / range >= 0.25,
    )
}

/// Claim 7. Learning is needed.
fn learning_needed(r: &Sorted) -> Claim {
    let long: Vec<usize> = r
        .random
        .iter()
        .filter(|(h, s, _)| *h == 0.0 && *s == 50)
        .map(|(_, _, r)| match r {
            TaskResult::Random { cycles, .. } => *cycles,
            _ => 0,
        })
        .collect();
    let survive = long.iter().filter(|&&c| c >= 20).count() as f64 / long.len().max(1) as f64;
    let mean_steps = long.iter().sum::<usize>() as f64 / long.len().max(1) as f64;
    claim(
        "learning_needed",
        "Fig. 5: near-random sequences fail within a few leg steps; learnt ones reach ~26",
        format!(
            "{:.0}% of random 50-step sequences survive 20 steps; they complete {mean_steps:.1} steps on average",
            100.0 * survive
        ),
        survive,
        survive <= 0.2,
    )
}

/// Claim 5. Up-steps above ~0.03 m mostly not climbable; large down-steps survivable., and the climbing success per step height.
fn step_limit(r: &Sorted) -> (Claim, Vec<(f64, f64)>) {
    let mut steps = vec![];
    for &h in &STEP_HEIGHTS {
        let runs: Vec<bool> = r
            .random
            .iter()
            .filter(|(hh, s, _)| *hh == h && *s == 30)
            .map(|(_, _, r)| match r {
                TaskResult::Random { status, x_end, .. } => {
                    // Past the third edge (1.8 m) with at least one more landing, and not failed.
                    *x_end > 1.9 || (*status == Status::Completed && *x_end > 1.8)
                }
                _ => false,
            })
            .collect();
        steps.push((h, runs.iter().filter(|&&b| b).count() as f64 / runs.len().max(1) as f64));
    }
    let rate = |h: f64| steps.iter().find(|s| (s.0 - h).abs() < 1e-12).map_or(0.0, |s| s.1);
    let low = (rate(0.01) + rate(0.02) + rate(0.03)) / 3.0;
    let tall = (rate(0.04) + rate(0.05)) / 2.0;
    let claim = claim(
        "step_limit",
        "up-steps above ~0.03 m are mostly not climbable; large down-steps are survivable",
        format!(
            "random sequences pass three steps of 0.01/0.02/0.03/0.04/0.05 m: {:.0}/{:.0}/{:.0}/{:.0}/{:.0}%; a −0.05 m drop: {:.0}%",
            100.0 * rate(0.01),
            100.0 * rate(0.02),
            100.0 * rate(0.03),
            100.0 * rate(0.04),
            100.0 * rate(0.05),
            100.0 * rate(-0.05)
        ),
        low - tall,
        [0.01, 0.02, 0.03].iter().all(|&h| rate(h) > 0.0) && tall < 0.5 * low && rate(-0.05) > 0.0,
    );
    (claim, steps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    #[test]
    fn random_sequences_are_fixed_by_their_index() {
        assert_eq!(random_sequence(20, 3), random_sequence(20, 3));
        assert_ne!(random_sequence(20, 3), random_sequence(20, 4));
        assert!(random_sequence(50, 0).iter().all(|w| PAPER_ACTIONS_HZ.contains(w)));
    }

    #[test]
    fn scoring_reads_each_task_kind() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let tasks =
            vec![Task::Fixed(2.5), Task::Map(0.04, 0.0, 2.5), Task::Random { height: 0.0, steps: 50, index: 0 }];
        let results: Vec<_> = tasks.iter().map(|t| run_task(&robot, t).unwrap()).collect();
        let card = score(&robot, &tasks, &results);
        assert_eq!(card.claims.len(), 7);
        let TaskResult::Fixed { knee_excursion, .. } = results[0] else { panic!() };
        assert!(knee_excursion > 0.0 && knee_excursion < robot.model().fail_max - robot.model().fail_min);
        let stable = &card.claims[0];
        assert_eq!(
            stable.value,
            if matches!(&results[0], TaskResult::Fixed { status, distance, .. } if *status == Status::Completed && *distance > 0.0)
            {
                1.0
            } else {
                0.0
            }
        );
    }
}
