//! Simulator tests: conservation laws, friction, the stick constraint, events located on their
//! surfaces, terrain rules.

use super::segment::Segment;
use super::*;
use crate::dynamics::{regime_of, Drive, Eval, Regime};
use crate::ode::{Dopri5, NoEvents};
use crate::terrain::Edge;

/// Most integrator steps one smooth stretch may take in these tests. The longest stretch here
/// takes under 1000 (a stretch at rtol 1e-9); a broken integrator whose step size collapses then fails in seconds
/// with `TooManySteps` instead of crawling on for minutes at the default 10⁷.
const STEP_BUDGET: u64 = 20_000;

/// A robot whose integrator has the test step budget.
fn budgeted(p: RobotParams) -> Robot {
    let mut r = Robot::new(p).unwrap();
    r.options.max_steps = STEP_BUDGET;
    r
}

fn robot() -> Robot {
    budgeted(RobotParams::default())
}

fn with_events() -> SimOptions {
    SimOptions { record_events: true, ..Default::default() }
}

/// Total energy of a conservative variant: kinetic + gravity + bilateral spring + the hip
/// servo holding B (a torsion spring Kp) + elastic stops + the ground's a·pen⁴/4.
fn conservative_energy(m: &Model, y: &[f64; DIM]) -> f64 {
    let (_, foot) = m.knee_and_foot(y);
    let pen = (-foot[1]).max(0.0);
    let below = (m.flex_stop - y[3]).max(0.0);
    let above = (y[3] - m.ext_stop).max(0.0);
    m.energy(y)
        + 0.5 * m.kp * (y[2] - m.offset).powi(2)
        + 0.5 * m.k_stop * (below * below + above * above)
        + m.a * pen.powi(4) / 4.0
}

fn conservative_params(mu: f64) -> RobotParams {
    let mut p = RobotParams::default();
    p.knee.d = 0.0;
    p.knee.tension_only = false;
    p.knee.c_stop = 0.0;
    p.hip.kd = 0.0;
    p.hip.amplitude_deg = 0.0;
    p.ground.b = 0.0;
    p.ground.mu_slide = mu;
    p.ground.mu_stick = mu * 1.2;
    p.solver.rtol = 1e-9;
    p.solver.atol = 1e-12;
    p
}

#[test]
fn free_flight_conserves_energy_for_seconds() {
    // Damping, servo and ground removed: a leg swinging on its spring while the robot falls.
    let mut p = conservative_params(0.5);
    p.hip.kp = 0.0;
    let r = Robot::new(p).unwrap();
    let m = r.model();
    let seg = Segment {
        model: m,
        terrain: &Terrain::flat(),
        contact: Contact::Flight,
        regime: Regime { taut: true, ..Default::default() },
        drive: Drive { omega_hz: 1.0, t_start: 0.0 },
        level: 0,
        ground: -1e9,
        apex_terminal: false,
    };
    let y0 = [0.0, 1.0, 0.7, 2.0, 0.3, 0.5, 4.0, -3.0];
    let mut o = Options::uniform(1e-10, 1e-12, 0.01);
    o.max_steps = STEP_BUDGET;
    let mut s = Dopri5::new(o).unwrap();
    s.start(&seg, 0.0, y0).unwrap();
    let e0 = m.energy(&y0);
    s.solve(&seg, &NoEvents, 3.0, &mut ()).unwrap();
    let e1 = m.energy(s.y());
    // The fall converts ~23 J of potential energy; the total must not move.
    assert!((e1 - e0).abs() < 1e-7 * 30.0, "energy {e0} → {e1}");
    assert!(s.y()[1] < -40.0);
}

fn energies(r: &Robot, res: &SimResult) -> Vec<f64> {
    let t = res.trajectory.as_ref().unwrap();
    (0..t.t.len())
        .map(|i| {
            let y = [t.x[i], t.y[i], t.theta1[i], t.theta2[i], t.xdot[i], t.ydot[i], t.theta1dot[i], t.theta2dot[i]];
            conservative_energy(r.model(), &y)
        })
        .collect()
}

#[test]
fn frictionless_contact_conserves_energy() {
    let r = budgeted(conservative_params(0.0));
    let opts = SimOptions { sample_rate_hz: Some(1000.0), ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.03, xdot0: 0.4 }, &[1.0; 3], &opts).unwrap();
    let touchdowns = res.events.iter().filter(|e| e.kind == EventKind::Touchdown).count();
    assert!(touchdowns >= 2, "needs contact to test: {:?}", res.outcome);
    let e = energies(&r, &res);
    let (lo, hi) = e.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(hi - lo < 1e-5, "energy wanders by {} J over {} s", hi - lo, res.outcome.duration);
}

#[test]
fn sliding_never_adds_energy() {
    let r = budgeted(conservative_params(0.5));
    let opts = SimOptions { sample_rate_hz: Some(1000.0), ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.03, xdot0: 0.6 }, &[1.0; 3], &opts).unwrap();
    let slides = res.trajectory.as_ref().unwrap().mode.iter().filter(|&&m| m == 1 || m == 2).count();
    assert!(slides > 10, "the foot must slide for this test");
    let e = energies(&r, &res);
    for w in e.windows(2) {
        assert!(w[1] <= w[0] + 1e-6, "energy rose from {} to {}", w[0], w[1]);
    }
    assert!(e.last().unwrap() < &(e[0] - 1e-3), "friction must dissipate: {} → {}", e[0], e.last().unwrap());
}

/// The dynamics at a trajectory sample, with the regime the state implies.
fn eval_at(r: &Robot, res: &SimResult, i: usize, contact: Contact) -> Eval {
    let t = res.trajectory.as_ref().unwrap();
    let y = [t.x[i], t.y[i], t.theta1[i], t.theta2[i], t.xdot[i], t.ydot[i], t.theta1dot[i], t.theta2dot[i]];
    let c = res.cycles.iter().rev().find(|c| c.t_start <= t.t[i]).unwrap();
    let drive = Drive { omega_hz: c.omega_hz, t_start: c.t_start };
    let m = r.model();
    let probe = m.eval(t.t[i], &y, contact, &Regime::default(), &drive, 0.0);
    m.eval(t.t[i], &y, contact, &regime_of(&probe, m), &drive, 0.0)
}

#[test]
fn stick_holds_the_foot_within_friction() {
    let r = robot();
    let opts = SimOptions { sample_rate_hz: Some(2000.0), ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[2.7; 10], &opts).unwrap();
    let tr = res.trajectory.as_ref().unwrap();
    let mut checked = 0;
    let mut run_start: Option<usize> = None;
    for i in 0..tr.t.len() {
        if tr.mode[i] == 3 {
            let e = eval_at(&r, &res, i, Contact::Stick);
            assert!(e.foot_vel[0].abs() < 1e-5, "foot slides at {} m/s in stick", e.foot_vel[0]);
            assert!(
                e.gx.abs() <= r.model().mu_stick * e.gy * (1.0 + 1e-6) + 1e-9,
                "|λ| = {} > μ·Gy = {}",
                e.gx.abs(),
                r.model().mu_stick * e.gy
            );
            let s = *run_start.get_or_insert(i);
            assert!((tr.foot_x[i] - tr.foot_x[s]).abs() < 1e-6, "stuck foot moved");
            checked += 1;
        } else {
            run_start = None;
        }
    }
    assert!(checked > 50, "only {checked} stick samples");
    assert!(res.events.iter().any(|e| e.kind == EventKind::Slip));
}

#[test]
fn events_lie_on_their_surfaces() {
    let r = robot();
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[2.7; 10], &with_events()).unwrap();
    let m = r.model();
    let mut seen = [0; 4];
    for ev in &res.events {
        let (_, foot) = m.knee_and_foot(&ev.state);
        match ev.kind {
            EventKind::Touchdown | EventKind::Liftoff => {
                assert!(foot[1].abs() < 1e-9, "{:?} at foot height {}", ev.kind, foot[1]);
                seen[0] += 1;
            }
            EventKind::Apex => {
                assert!(ev.state[5].abs() < 1e-8, "apex with ẏ = {}", ev.state[5]);
                seen[1] += 1;
            }
            EventKind::Stick | EventKind::SlideReverse => {
                let e = Segment {
                    model: m,
                    terrain: &Terrain::flat(),
                    contact: Contact::Stick,
                    regime: Regime { taut: true, ground_damped: true, ..Default::default() },
                    drive: Drive { omega_hz: 2.7, t_start: 0.0 },
                    level: 0,
                    ground: 0.0,
                    apex_terminal: false,
                }
                .eval(ev.t, &ev.state);
                assert!(e.foot_vel[0].abs() < 1e-8, "{:?} with foot ẋ = {}", ev.kind, e.foot_vel[0]);
                seen[2] += 1;
            }
            EventKind::CycleEnd => seen[3] += 1,
            _ => {}
        }
    }
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
    // Cycle boundaries fall exactly at k/ω.
    for (k, c) in res.cycles.iter().enumerate() {
        assert!((c.t_end - (k + 1) as f64 / 2.7).abs() < 1e-12);
    }
}

#[test]
fn cycle_records_are_consistent() {
    let r = robot();
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[2.0, 2.7, 3.1, 1.5], &with_events()).unwrap();
    assert_eq!(res.cycles.len(), 4);
    let mut t = 0.0;
    for (c, w) in res.cycles.iter().zip([2.0, 2.7, 3.1, 1.5]) {
        assert_eq!(c.omega_hz, w);
        assert!((c.t_start - t).abs() < 1e-12);
        t += 1.0 / w;
        if let (Some(td), Some(lo)) = (c.touchdown_s, c.liftoff_s) {
            assert!(c.t_start <= td && td < lo && lo <= c.t_end);
        }
        if c.gait.is_some() {
            assert!(c.touchdown_s.is_some());
        }
    }
    assert_eq!(res.outcome.status, Status::Completed);
    assert!((res.outcome.distance - (res.final_state[0])).abs() < 1e-12);
}

#[test]
fn the_first_apex_mode_stops_after_one_flight() {
    let r = robot();
    let opts = SimOptions { until: Until::FirstApex, ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[2.7], &opts).unwrap();
    let last = res.events.last().unwrap();
    assert_eq!(last.kind, EventKind::Apex);
    let kinds: Vec<_> = res.events.iter().map(|e| e.kind).collect();
    let lift = kinds.iter().position(|k| *k == EventKind::Liftoff).unwrap();
    assert!(kinds.iter().position(|k| *k == EventKind::Touchdown).unwrap() < lift);
    assert!(res.cycles[0].apex_height_m.is_some());
}

#[test]
fn a_tall_up_step_trips_and_a_down_step_is_survivable() {
    let r = robot();
    let wall = Terrain::new("wall", vec![Edge { x: 0.3, height: 0.15 }]).unwrap();
    let res = simulate(&r, &wall, &Start::default(), &[3.0; 30], &with_events()).unwrap();
    assert!(
        matches!(res.outcome.status, Status::Failed(Failure::Tripped | Failure::KneeTouch | Failure::BodyTouch)),
        "{:?}",
        res.outcome
    );
    assert!(res.final_state[0] < 0.3);
    // The ground under the foot changes at the edges: a terrain edge event is recorded.
    let drop = Terrain::new("drop", vec![Edge { x: 0.5, height: -0.05 }]).unwrap();
    let res = simulate(&r, &drop, &Start::default(), &[2.7; 30], &with_events()).unwrap();
    assert!(res.events.iter().any(|e| e.kind == EventKind::TerrainEdge), "{:?}", res.outcome);
}

#[test]
fn bad_starts_and_policies_are_refused() {
    let r = robot();
    let t = Terrain::flat();
    let o = SimOptions::default();
    assert!(simulate(&r, &t, &Start::default(), &[], &o).unwrap_err().to_string().contains("omegas"));
    assert!(simulate(&r, &t, &Start::default(), &[2.0, f64::NAN], &o).unwrap_err().to_string().contains("omega[2]"));
    assert!(simulate(&r, &t, &Start { y0: -0.01, xdot0: 0.0 }, &[2.0], &o).unwrap_err().to_string().contains("y0"));
    let bad_rate = SimOptions { sample_rate_hz: Some(0.0), ..o };
    assert!(simulate(&r, &t, &Start::default(), &[2.0], &bad_rate).unwrap_err().to_string().contains("sample_rate"));
}

#[test]
fn trajectory_samples_follow_the_rate_and_the_dense_output() {
    let r = robot();
    let opts = SimOptions { sample_rate_hz: Some(500.0), ..Default::default() };
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[2.5; 4], &opts).unwrap();
    let tr = res.trajectory.unwrap();
    assert_eq!(tr.t.len(), (1.6 * 500.0) as usize + 1);
    for (i, &t) in tr.t.iter().enumerate() {
        assert!((t - i as f64 / 500.0).abs() < 1e-12);
    }
    // Samples agree with a run that stops right there.
    let short = simulate(&r, &Terrain::flat(), &Start::default(), &[2.5; 2], &opts).unwrap();
    let n = short.trajectory.as_ref().unwrap().t.len() - 1;
    assert!((short.final_state[0] - tr.x[n]).abs() < 1e-6);
}

/// |λ|/Gy, the friction a sticking foot would need at a stop event, from the dynamics with the
/// foot held (the regime and motor cycle the state implies).
fn stick_friction_ratio(r: &Robot, res: &SimResult, ev: &EventRecord) -> f64 {
    let m = r.model();
    let c = res.cycles.iter().rev().find(|c| c.t_start <= ev.t).unwrap();
    let drive = Drive { omega_hz: c.omega_hz, t_start: c.t_start };
    let probe = m.eval(ev.t, &ev.state, Contact::Stick, &Regime::default(), &drive, 0.0);
    let e = m.eval(ev.t, &ev.state, Contact::Stick, &regime_of(&probe, m), &drive, 0.0);
    e.gx.abs() / e.gy
}

#[test]
fn a_foot_stopping_in_the_friction_band_sticks() {
    // Coulomb's law (MODEL.md §4): a sliding foot that stops is held by static friction when
    // |λ| ≤ μ_stick·Gy. A wide band μ_slide < |λ|/Gy ≤ μ_stick makes stops land in it, where a
    // decision with μ_slide would wrongly slide the foot back.
    let mut p = RobotParams::default();
    p.ground.mu_slide = 0.2;
    p.ground.mu_stick = 1.0;
    let r = budgeted(p);
    let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.03, xdot0: 0.3 }, &[2.7; 6], &with_events()).unwrap();
    let mut in_band = 0;
    for ev in res.events.iter().filter(|e| matches!(e.kind, EventKind::Stick | EventKind::SlideReverse)) {
        let ratio = stick_friction_ratio(&r, &res, ev);
        let holds = ratio <= 1.0;
        assert_eq!(ev.kind == EventKind::Stick, holds, "{:?} at t = {} with |λ|/Gy = {ratio}", ev.kind, ev.t);
        in_band += usize::from(ratio > 0.2 && holds);
    }
    assert!(in_band >= 2, "only {in_band} stops in the band: the test needs them");
}

#[test]
fn the_start_state_is_an_apex_moving_with_the_servo_target() {
    // MODEL.md §5: the hip at l_nom + y0 above the ground, the leg at (B, θ2rest), the body at
    // rest vertically, and θ̇1 equal to the target's rate at t = 0, A·2πω·cos φ0 = −A·2πω.
    let r = robot();
    let m = r.model();
    let y = r.start_state(&Terrain::flat(), &Start { y0: 0.04, xdot0: 0.2 }, 2.5);
    let a = 35.0f64.to_radians();
    assert_eq!((y[0], y[2], y[3], y[4], y[5], y[7]), (0.0, m.offset, m.rest, 0.2, 0.0, 0.0));
    assert!((y[1] - (m.l_nom + 0.04)).abs() < 1e-15);
    assert!((y[6] + a * 2.0 * std::f64::consts::PI * 2.5).abs() < 1e-12, "θ̇1 = {}", y[6]);
}

#[test]
fn policy_frequencies_must_lie_in_the_half_open_range() {
    assert!(check_policy(&[100.0, 0.5]).is_ok());
    assert!(check_policy(&[2.0, 0.0]).unwrap_err().to_string().contains("omega[2]"));
    assert!(check_policy(&[100.5]).unwrap_err().to_string().contains("omega[1]"));
}

#[test]
fn apex_heights_are_the_foot_clearance_at_the_first_apex_of_each_cycle() {
    // On a raised floor, so that clearance and height differ.
    let r = robot();
    let floor = Terrain::new("raised", vec![Edge { x: -10.0, height: 0.05 }]).unwrap();
    let res = simulate(&r, &floor, &Start::default(), &[2.7; 6], &with_events()).unwrap();
    let mut checked = 0;
    for c in &res.cycles {
        let apex = res.events.iter().find(|e| e.kind == EventKind::Apex && e.t >= c.t_start && e.t <= c.t_end);
        if let (Some(h), Some(ev)) = (c.apex_height_m, apex) {
            let (_, foot) = r.model().knee_and_foot(&ev.state);
            assert!((h - (foot[1] - 0.05)).abs() < 1e-12, "cycle {}: {h} vs {}", c.index, foot[1] - 0.05);
            checked += 1;
        }
    }
    assert!(checked >= 3, "only {checked} apexes");
}

#[test]
fn the_return_map_runs_an_extra_cycle_at_the_last_frequency_when_no_apex_came() {
    // At 10 Hz the first cycle (0.1 s) ends in stance, before any apex after a lift-off.
    let r = robot();
    let opts = SimOptions { until: Until::FirstApex, ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &[10.0], &opts).unwrap();
    assert!(res.cycles.len() >= 2, "{:?}", res.cycles);
    assert!(res.cycles.iter().all(|c| c.omega_hz == 10.0));
    // And a start at zero clearance is refused: the foot must start above the ground.
    let e = simulate(&r, &Terrain::flat(), &Start { y0: 0.0, xdot0: 0.0 }, &[2.0], &opts).unwrap_err();
    assert!(e.to_string().contains("y0"), "{e}");
}

#[test]
fn the_knee_extension_limit_ends_the_run_where_it_is_crossed() {
    let mut p = RobotParams::default();
    p.knee.fail_max_deg = 123.0;
    let r = budgeted(p);
    let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.2, xdot0: 0.0 }, &[2.7; 10], &with_events()).unwrap();
    assert_eq!(res.outcome.status, Status::Failed(Failure::KneeExtLimit));
    let last = res.events.last().unwrap();
    assert_eq!(last.kind, EventKind::Failure(Failure::KneeExtLimit));
    assert!((last.state[3] - 123.0f64.to_radians()).abs() < 1e-9, "θ2 = {}", last.state[3]);
}

#[test]
fn a_foot_that_meets_a_riser_trips_at_its_edge() {
    let r = robot();
    let wall = Terrain::new("wall", vec![Edge { x: 0.3, height: 0.15 }]).unwrap();
    let res = simulate(&r, &wall, &Start::default(), &[2.5; 30], &with_events()).unwrap();
    assert_eq!(res.outcome.status, Status::Failed(Failure::Tripped));
    let last = res.events.last().unwrap();
    let (_, foot) = r.model().knee_and_foot(&last.state);
    assert!((foot[0] - 0.3).abs() < 1e-9 && foot[1] < 0.15, "foot at {foot:?}");
}

#[test]
fn a_stuck_foot_whose_friction_jumps_past_the_limit_at_a_restart_slips() {
    // A new motor cycle changes the servo's target rate at once, and with it the friction the
    // stuck foot needs. Over many frequency changes no stick sample may exceed μ_stick·Gy.
    let r = robot();
    let policy: Vec<f64> = (0..16).map(|k| if k % 2 == 0 { 1.9 } else { 3.3 }).collect();
    let opts = SimOptions { sample_rate_hz: Some(4000.0), ..with_events() };
    let res = simulate(&r, &Terrain::flat(), &Start::default(), &policy, &opts).unwrap();
    let tr = res.trajectory.as_ref().unwrap();
    let mut checked = 0;
    for i in (0..tr.t.len()).filter(|&i| tr.mode[i] == 3) {
        let e = eval_at(&r, &res, i, Contact::Stick);
        let limit = r.model().mu_stick * e.gy;
        assert!(e.gx.abs() <= limit * (1.0 + 1e-6) + 1e-9, "|λ| = {} > {limit} at t = {}", e.gx.abs(), tr.t[i]);
        checked += 1;
    }
    assert!(checked > 50, "only {checked} stick samples");
}

#[test]
fn the_knee_flexion_limit_ends_the_run_where_it_is_crossed() {
    let mut p = RobotParams::default();
    p.knee.fail_min_deg = 117.0;
    let r = budgeted(p);
    let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.2, xdot0: 0.0 }, &[2.7; 10], &with_events()).unwrap();
    assert_eq!(res.outcome.status, Status::Failed(Failure::KneeFlexLimit));
    let last = res.events.last().unwrap();
    assert_eq!(last.kind, EventKind::Failure(Failure::KneeFlexLimit));
    assert!((last.state[3] - 117.0f64.to_radians()).abs() < 1e-9, "θ2 = {}", last.state[3]);
}

#[test]
fn a_foot_moving_backward_crosses_the_edge_behind_it() {
    // An edge (of no height) behind the start; the robot starts moving backward.
    let r = robot();
    let behind = Terrain::new("behind", vec![Edge { x: -0.1, height: 0.0 }]).unwrap();
    let res = simulate(&r, &behind, &Start { y0: 0.03, xdot0: -0.8 }, &[2.7; 3], &with_events()).unwrap();
    let edge = res.events.iter().find(|e| e.kind == EventKind::TerrainEdge);
    let edge = edge.unwrap_or_else(|| panic!("no edge crossed: {:?}", res.outcome));
    let (_, foot) = r.model().knee_and_foot(&edge.state);
    assert!((foot[0] + 0.1).abs() < 1e-9, "edge event with the foot at x = {}", foot[0]);
}

/// The JSON of a status is the name the documents have always held (`completed` or the
/// failure's), read back as the same status; another name is refused and named.
#[test]
fn statuses_are_written_by_name_and_read_back() {
    let failures =
        [Failure::KneeTouch, Failure::BodyTouch, Failure::KneeFlexLimit, Failure::KneeExtLimit, Failure::Tripped];
    let statuses = std::iter::once(Status::Completed).chain(failures.map(Status::Failed));
    let names = ["completed", "knee_touch", "body_touch", "knee_flex_limit", "knee_ext_limit", "tripped"];
    for (s, name) in statuses.zip(names) {
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(json, format!("\"{name}\""));
        assert_eq!((s.to_string(), serde_json::from_str::<Status>(&json).unwrap()), (name.to_string(), s));
    }
    let err = serde_json::from_str::<Status>("\"ok\"").unwrap_err().to_string();
    assert!(err.contains("`ok`") && err.contains("`completed`") && err.contains("`tripped`"), "{err}");
}

#[test]
fn an_episode_refuses_a_cycle_past_its_simulated_time_budget() {
    let r = robot();
    let flat = Terrain::flat();
    let mut ep = Episode::new(&r, &flat, Start::default(), SimOptions::default()).unwrap();
    let e = ep.advance(0.5 / crate::limits::MAX_EPISODE_S).unwrap_err();
    assert!(matches!(e, CoreError::TooLarge { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("s of simulated time") && msg.contains("100000 s per episode"), "{msg}");
    // The same episode still runs a cycle within the budget.
    assert!(ep.advance(2.7).is_ok());
    let e = simulate(&r, &Terrain::flat(), &Start::default(), &[1e-300], &SimOptions::default()).unwrap_err();
    assert!(e.to_string().contains("1 cycles"), "{e}");
}

#[test]
fn a_cancel_check_is_answered_within_one_long_cycle() {
    // One cycle of the whole simulated-time budget (1e5 s): millions of integrator steps,
    // which a check asked only between cycles would never interrupt.
    let mut r = Robot::new(RobotParams::default()).unwrap();
    r.options.max_steps = 200_000;
    let flat = Terrain::flat();
    let opts = SimOptions { sample_rate_hz: None, ..Default::default() };
    let mut ep = Episode::new(&r, &flat, Start::default(), opts).unwrap();
    let asked = std::cell::Cell::new(0u32);
    let on_the_third_look = || {
        asked.set(asked.get() + 1);
        asked.get() >= 3
    };
    let out = ep.advance_cancellable(1.0 / crate::limits::MAX_EPISODE_S, &on_the_third_look).unwrap();
    assert!(out.is_none(), "the cycle ran to its end");
    assert_eq!(asked.get(), 3);
    let accepted = ep.counters().accepted;
    assert!((3 * u64::from(CANCEL_POLL_STEPS)..4 * u64::from(CANCEL_POLL_STEPS)).contains(&accepted), "{accepted}");
    assert!(ep.time() > 0.0 && ep.time() < crate::limits::MAX_EPISODE_S, "{}", ep.time());
    assert!(ep.is_over() && ep.advance(2.7).is_err());
    // simulate asks before each cycle too: the first look is before cycle 1, the second
    // before cycle 2 (50000 s long), the third within it.
    asked.set(0);
    let cancelled = simulate_cancellable(&r, &flat, &Start::default(), &[2.7, 2e-5], &opts, &on_the_third_look);
    assert!(cancelled.unwrap().is_none() && asked.get() == 3);
    // A check that never says stop changes no bit.
    let mut plain = Episode::new(&r, &flat, Start::default(), with_events()).unwrap();
    let mut checked = Episode::new(&r, &flat, Start::default(), with_events()).unwrap();
    for w in [2.7, 3.1, 2.2, 2.9] {
        let a = plain.advance(w).unwrap().clone();
        assert_eq!(checked.advance_cancellable(w, &|| false).unwrap(), Some(&a));
    }
    assert_eq!(plain.finish(), checked.finish());
}
