//! `cargo bench`: the simulator's hot path and the paper's workloads, with the work done
//! (RHS evaluations, steps) printed beside the time.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use hopper_core::analysis::return_map_point;
use hopper_core::campaign::{run_episode, run_one, CampaignConfig, PrefixCache};
use hopper_core::dynamics::{Contact, Drive, Regime, SlideDir};
use hopper_core::learn::LearnerConfig;
use hopper_core::ode::{Dopri5, NoEvents, OdeSystem, Options};
use hopper_core::params::DEFAULT_PRESET;
use hopper_core::sim::SimOptions;
use hopper_core::{simulate, Robot, RobotParams, Start, Terrain};
use rayon::prelude::*;

fn robot() -> Robot {
    Robot::new(RobotParams::default()).unwrap()
}

/// The dynamics at one state, as the integrator sees it.
struct Rhs<'a> {
    robot: &'a Robot,
    contact: Contact,
    regime: Regime,
}

impl OdeSystem<8> for Rhs<'_> {
    fn rhs(&self, t: f64, y: &[f64; 8], d: &mut [f64; 8]) {
        let drive = Drive { omega_hz: 2.7, t_start: 0.0 };
        let e = self.robot.model().eval(t, y, self.contact, &self.regime, &drive, 0.0);
        d[..4].copy_from_slice(&y[4..]);
        d[4..].copy_from_slice(&e.qdd);
    }
}

fn rhs(c: &mut Criterion) {
    let r = robot();
    let y = [0.0, 0.21, 0.6, 2.05, 0.3, -0.2, 3.0, -1.0];
    let regime = Regime { taut: true, ground_damped: true, ..Default::default() };
    let mut g = c.benchmark_group("rhs");
    for (name, contact) in
        [("flight", Contact::Flight), ("slide", Contact::Slide(SlideDir::Forward)), ("stick", Contact::Stick)]
    {
        let sys = Rhs { robot: &r, contact, regime };
        g.bench_function(name, |b| {
            let mut d = [0.0; 8];
            b.iter(|| {
                sys.rhs(black_box(0.1), black_box(&y), &mut d);
                black_box(d[7])
            })
        });
    }
    g.finish();
}

fn dopri_step(c: &mut Criterion) {
    let r = robot();
    let sys = Rhs { robot: &r, contact: Contact::Flight, regime: Regime { taut: true, ..Default::default() } };
    let y0 = [0.0, 0.26, 0.6, 2.09, 0.3, 0.0, 3.0, 0.0];
    c.bench_function("dopri5/one step (6 RHS)", |b| {
        b.iter_batched(
            || {
                // Loose tolerances accept the first step: h_init = h_max = t_end, one step.
                let mut o = Options::uniform(1e3, 1e3, 1e-4);
                o.h_init = Some(1e-4);
                let mut s = Dopri5::new(o).unwrap();
                s.start(&sys, 0.0, y0).unwrap();
                s
            },
            |mut s| {
                s.solve(&sys, &NoEvents, 1e-4, &mut ()).unwrap();
                assert_eq!(s.stats().accepted, 1);
                black_box(s.y()[0])
            },
            BatchSize::SmallInput,
        )
    });
}

fn hopping(c: &mut Criterion) {
    let r = robot();
    let flat = Terrain::flat();
    // 2.7 Hz × 27 cycles = 10 simulated seconds.
    let policy = vec![2.7; 27];
    let res = simulate(&r, &flat, &Start::default(), &policy, &SimOptions::default()).unwrap();
    let secs = res.outcome.duration;
    let k = &res.counters;
    eprintln!(
        "work per simulated second at rtol 1e-6: {:.0} RHS evaluations, {:.0} accepted, {:.0} rejected steps ({:.1}% rejected), {:.0} restarts",
        k.rhs_evals as f64 / secs,
        k.accepted as f64 / secs,
        k.rejected as f64 / secs,
        100.0 * k.rejected as f64 / (k.accepted + k.rejected) as f64,
        k.segments as f64 / secs
    );
    let mut g = c.benchmark_group("simulate");
    g.throughput(Throughput::Elements(1));
    g.bench_function("10 simulated s at 2.7 Hz", |b| {
        b.iter(|| {
            black_box(simulate(&r, &flat, &Start::default(), &policy, &SimOptions::default()).unwrap().outcome.distance)
        })
    });
    g.finish();
}

fn episode(c: &mut Criterion) {
    // One learning episode as a campaign runs it: a 50-step policy from the learner's first
    // (untrained) proposal on the default robot, until it fails or completes.
    let robot = Robot::new(RobotParams::preset(DEFAULT_PRESET).unwrap()).unwrap();
    let learner = hopper_core::learn::Learner::new(LearnerConfig::default()).unwrap();
    let actions = learner.propose(&mut hopper_core::campaign::run_rng(0, 0));
    let hz = LearnerConfig::default().actions_hz;
    let (ep, duration, status) = run_episode(&robot, &Terrain::flat(), &Start::default(), &hz, &actions).unwrap();
    eprintln!("the benchmarked episode: {status} after {} steps, {duration:.2} simulated s", ep.steps_completed);
    // What the prefix cache saves over one learning run's 100 episodes.
    let mut learner = hopper_core::learn::Learner::new(LearnerConfig::default()).unwrap();
    let mut rng = hopper_core::campaign::run_rng(0, 0);
    let flat = Terrain::flat();
    let mut cache = PrefixCache::new(std::sync::Arc::new(robot.clone()), Start::default());
    for _ in 0..100 {
        let policy = learner.propose(&mut rng);
        learner.update(&cache.run_episode(0, &flat, &hz, &policy, &|| false).unwrap().unwrap().0).unwrap();
    }
    let (reused, simulated) = cache.counts();
    eprintln!(
        "run 0 of the campaign: {reused} of {} cycles ({:.1}%) read from the prefix cache",
        reused + simulated,
        100.0 * reused as f64 / (reused + simulated) as f64
    );
    c.bench_function("one episode (learner's first proposal, default robot)", |b| {
        b.iter(|| {
            black_box(run_episode(&robot, &Terrain::flat(), &Start::default(), &hz, &actions).unwrap().0.distance_m)
        })
    });
}

fn return_map(c: &mut Criterion) {
    let r = robot();
    let grid: Vec<(f64, f64, f64)> = [0.02, 0.04, 0.06]
        .iter()
        .flat_map(|&y| [0.0, 0.4].map(move |x| (y, x)))
        .flat_map(|(y, x)| (0..10).map(move |k| (y, x, 1.5 + 0.2 * k as f64)))
        .collect();
    let mut g = c.benchmark_group("return map");
    g.throughput(Throughput::Elements(grid.len() as u64));
    g.bench_function("60 cycles, one thread", |b| {
        b.iter(|| grid.iter().map(|&(y, x, w)| return_map_point(&r, y, x, w).unwrap().y1.unwrap_or(0.0)).sum::<f64>())
    });
    g.finish();
}

fn campaign(c: &mut Criterion) {
    // The paper's flat campaign is 100 runs × 100 episodes on the default robot; 4 × 10 is a
    // 1/250 slice of it (episodes are alike, so time scales with runs × episodes).
    let robot = RobotParams::preset(DEFAULT_PRESET).unwrap();
    let config = CampaignConfig::new(robot, Terrain::flat(), LearnerConfig::default(), 4, 10);
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("4 runs × 10 episodes (1/250 of 100 × 100), {threads} thread(s)"), |b| {
            b.iter(|| {
                pool.install(|| {
                    (0..4)
                        .into_par_iter()
                        .map(|i| run_one(&config, i, &|| {}, &|| false).unwrap().unwrap().best.distance)
                        .sum::<f64>()
                })
            })
        });
    }
    g.finish();
}

/// One decision of the committed student (`examples/policies/student.json`: the observation and
/// the network's forward pass, no simulation) beside one simulated cycle at 2.7 Hz from the
/// default start: the cost of playing it, as a ratio to a cycle.
fn student(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/policies/student.json");
    let doc = hopper_core::policy::MlpDoc::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
    let net = doc.policy.network().unwrap();
    let r = robot();
    let flat = Terrain::flat();
    let one = simulate(&r, &flat, &Start::default(), &[2.7], &SimOptions::default()).unwrap();
    let y = one.final_state;
    let mut obs = Vec::new();
    let mut g = c.benchmark_group("student");
    g.bench_function("one decision (observe + MLP forward pass)", |b| {
        b.iter(|| {
            net.observation().observe(&r, &flat, black_box(&y), &mut obs);
            black_box(net.action(&obs))
        })
    });
    g.bench_function("one simulated cycle at 2.7 Hz", |b| {
        b.iter(|| {
            black_box(simulate(&r, &flat, &Start::default(), &[2.7], &SimOptions::default()).unwrap().outcome.distance)
        })
    });
    g.finish();
}

criterion_group!(benches, rhs, dopri_step, hopping, episode, return_map, campaign, student);
criterion_main!(benches);
