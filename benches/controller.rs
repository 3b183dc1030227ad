//! The controller's levers in work units (docs/performance.md, "Levers, side by side"):
//! `cargo bench --bench controller -- [TERRAINS] [CYCLES]` asks every variant of
//! `MpcSettings` at every state the exact controller visits on the benchmark's episodes (the 12
//! perturbed flat starts and test terrains 1000.., default 10 of them, 50 cycles), then plays each
//! as the controller, and models a lone decision's batches on J threads. It prints the work done
//! next to the time; nothing is asserted.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use hopper_core::generalization::Protocol;
use hopper_core::policy::{self, Lookahead, LookaheadMap, ModelPredictive, MpcSettings, Policy};
use hopper_core::sim::{Episode, SimOptions, Start};
use hopper_core::{Robot, RobotParams, Terrain};
use rayon::prelude::*;

/// Runs each batch one cycle after the other and keeps each cycle's time, s.
struct Timed(Mutex<Vec<Vec<f64>>>);

impl LookaheadMap for Timed {
    fn map(&self, count: usize, run: &(dyn Fn(usize) -> Lookahead + Sync)) -> Vec<Lookahead> {
        let mut times = Vec::with_capacity(count);
        let out = (0..count)
            .map(|i| {
                let t = Instant::now();
                let r = run(i);
                times.push(t.elapsed().as_secs_f64());
                r
            })
            .collect();
        self.0.lock().unwrap().push(times);
        out
    }
}

/// One variant's tally over an episode: same actions, decisions, cycles, RHS evaluations, seconds.
type Tally = (u64, u64, u64, u64, f64);

/// The busiest of `j` threads taking `items` (s each) in index order, s.
fn makespan(items: &[f64], j: usize) -> f64 {
    let mut free = vec![0.0f64; j];
    for &c in items {
        let k = (0..j).min_by(|&a, &b| free[a].total_cmp(&free[b])).unwrap();
        free[k] += c;
    }
    free.into_iter().fold(0.0, f64::max)
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (terrains, cycles) = (args.first().copied().unwrap_or(10) as u64, args.get(1).copied().unwrap_or(50));
    let robot = Robot::new(RobotParams::preset(hopper_core::params::DEFAULT_PRESET).unwrap()).unwrap();
    let p = Protocol::default();
    let mut cases: Vec<(Terrain, Start)> =
        p.starts().iter().map(|&(y0, xdot0)| (Terrain::flat(), Start { y0, xdot0 })).collect();
    cases.extend((1000..1000 + terrains).map(|s| (p.terrain(s).unwrap(), p.start)));
    let d = MpcSettings::default();
    let variants = [
        ("search afresh (9a9b0a1's cycles)", MpcSettings { reuse: false, ..d.clone() }),
        ("default", d.clone()),
        ("expand 2", MpcSettings { expand: 2, ..d.clone() }),
        ("expand 1", MpcSettings { expand: 1, ..d.clone() }),
        ("depth 2", MpcSettings { depth: 2, ..d.clone() }),
        ("expand 2, rtol 1e-4", MpcSettings { expand: 2, rtol: Some(1e-4), ..d.clone() }),
        ("depth 2, rtol 1e-4", MpcSettings { depth: 2, rtol: Some(1e-4), ..d.clone() }),
    ];
    let exact = 1; // the default's index: the states are the ones it visits
    let asked: Vec<Vec<Tally>> = cases
        .par_iter()
        .map(|(terrain, start)| {
            let new =
                |s: &MpcSettings| ModelPredictive::new(s.clone(), robot.params().clone(), terrain.clone()).unwrap();
            let mut mpcs: Vec<ModelPredictive> = variants.iter().map(|(_, s)| new(s)).collect();
            let mut out = vec![(0, 0, 0, 0, 0.0); variants.len()];
            let mut ep = Episode::new(&robot, terrain, *start, SimOptions::default()).unwrap();
            for k in 0..cycles {
                let chosen: Vec<usize> = mpcs
                    .iter_mut()
                    .zip(out.iter_mut())
                    .map(|(m, o)| {
                        let t = Instant::now();
                        let a = m.decide(k, ep.state()).unwrap();
                        o.4 += t.elapsed().as_secs_f64();
                        a
                    })
                    .collect();
                for (o, &a) in out.iter_mut().zip(&chosen) {
                    o.0 += u64::from(a == chosen[exact]);
                }
                ep.advance(d.actions_hz[chosen[exact]]).unwrap();
                if ep.is_over() {
                    break;
                }
            }
            for (o, m) in out.iter_mut().zip(&mpcs) {
                (o.1, o.2, o.3) = (m.decisions(), m.work().cycles_simulated, m.work().rhs_evals);
            }
            out
        })
        .collect();
    let sum = |v: usize, f: fn(&Tally) -> f64| asked.iter().map(|e| f(&e[v])).sum::<f64>();
    let base = sum(0, |o| o.3 as f64) / sum(0, |o| o.1 as f64);
    println!(
        "{} episodes; per decision: cycles, RHS evaluations (vs the search afresh), wall ms, same action",
        cases.len()
    );
    for (v, (name, s)) in variants.iter().enumerate() {
        let n = sum(v, |o| o.1 as f64);
        let rhs = sum(v, |o| o.3 as f64) / n;
        let played: Vec<(usize, f64)> = cases
            .par_iter()
            .map(|(terrain, start)| {
                let mut m = ModelPredictive::new(s.clone(), robot.params().clone(), terrain.clone()).unwrap();
                let r = policy::play(&mut m, &robot, terrain, start, &SimOptions::default(), cycles).unwrap();
                (r.outcome.cycles_completed, r.outcome.distance)
            })
            .collect();
        let (flat, rough) = played.split_at(12);
        let mean =
            |v: &[(usize, f64)], f: fn(&(usize, f64)) -> f64| v.iter().map(f).sum::<f64>() / v.len().max(1) as f64;
        println!(
            "{name:>34}: {:6.1} {:8.0} ({:.2}x) {:6.1} ms {:6.2} % | played: flat {:.3} m; terrains {:.2} steps, {:.3} m",
            sum(v, |o| o.2 as f64) / n,
            rhs,
            base / rhs,
            1e3 * sum(v, |o| o.4) / n,
            100.0 * sum(v, |o| o.0 as f64) / n,
            mean(flat, |r| r.1),
            mean(rough, |r| r.0 as f64),
            mean(rough, |r| r.1)
        );
    }
    // A lone decision's batches on J threads, from each cycle's time on one.
    let timed = Arc::new(Timed(Mutex::new(vec![])));
    for (terrain, start) in &cases {
        let mut m = ModelPredictive::new(d.clone(), robot.params().clone(), terrain.clone()).unwrap();
        m.set_lookahead_map(Some(timed.clone()));
        policy::play(&mut m, &robot, terrain, start, &SimOptions::default(), cycles).unwrap();
    }
    let batches = timed.0.lock().unwrap();
    let total: f64 = batches.iter().flatten().sum();
    for j in [2, 4, 8, 16, 64] {
        let span: f64 = batches.iter().map(|b| makespan(b, j)).sum();
        println!(
            "a decision on {j:>2} threads (model): {:.2}x ({:.0} %)",
            total / span,
            100.0 * total / span / j as f64
        );
    }
}
