//! The shield's cost beside the controller's (docs/performance.md, "The shield"): `cargo bench
//! --bench shield -- [TERRAINS]` plays, one after the other on one thread, the controller at its
//! defaults, `examples/policies/student.json` under its shield and the student alone on the
//! benchmark's 12 perturbed flat starts and test terrains 1000.. (default 5), 50 cycles each. It
//! prints each one's decisions, lookahead cycles and wall time a decision, and the ratios; nothing
//! is asserted.

use std::time::Instant;

use hopper_core::generalization::Protocol;
use hopper_core::policy::{self, ModelPredictive, MpcSettings, Policy, Shielded};
use hopper_core::sim::{SimOptions, Start};
use hopper_core::{Robot, RobotParams, Terrain};

/// Decisions, lookahead cycles, leg cycles completed and seconds over all episodes.
#[derive(Default)]
struct Tally {
    decisions: u64,
    lookahead: u64,
    completed: usize,
    seconds: f64,
}

fn main() {
    let args: Vec<u64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let terrains = args.first().copied().unwrap_or(5);
    let student = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/policies/student.json"))
        .expect("the committed student");
    let params = RobotParams::default();
    let robot = Robot::new(params.clone()).unwrap();
    let p = Protocol::default();
    let mut cases: Vec<(Terrain, Start)> =
        p.starts().iter().map(|&(y0, xdot0)| (Terrain::flat(), Start { y0, xdot0 })).collect();
    cases.extend((1000..1000 + terrains).map(|s| (p.terrain(s).unwrap(), p.start)));
    let names = ["the controller", "the student under its shield", "the student alone"];
    let mut tallies: Vec<Tally> = names.iter().map(|_| Tally::default()).collect();
    for (terrain, start) in &cases {
        for (k, t) in tallies.iter_mut().enumerate() {
            let mpc = || ModelPredictive::new(MpcSettings::default(), params.clone(), terrain.clone()).unwrap();
            let file = || policy::load(&student, None).unwrap().policy;
            let mut player: Box<dyn Policy> = match k {
                0 => Box::new(mpc()),
                1 => Box::new(Shielded::new(file(), mpc())),
                _ => file(),
            };
            let clock = Instant::now();
            let r = policy::play(player.as_mut(), &robot, terrain, start, &SimOptions::default(), 50).unwrap();
            t.seconds += clock.elapsed().as_secs_f64();
            t.decisions += r.cycles.len() as u64;
            t.lookahead += player.work().cycles_simulated;
            t.completed += r.outcome.cycles_completed;
        }
    }
    println!("{} episodes of 50 cycles at most, one thread", cases.len());
    let per = |t: &Tally| t.seconds * 1e3 / t.decisions.max(1) as f64;
    for (name, t) in names.iter().zip(&tallies) {
        println!(
            "{name}: {} leg cycles completed, {} decisions, {:.1} lookahead cycles a decision, \
             {:.2} ms a cycle played (its own simulation included), {:.3}× the controller's",
            t.completed,
            t.decisions,
            t.lookahead as f64 / t.decisions.max(1) as f64,
            per(t),
            per(t) / per(&tallies[0])
        );
    }
}
