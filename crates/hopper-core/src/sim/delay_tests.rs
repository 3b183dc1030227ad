//! The servo delay (`hip.delay_s`): a stiff servo with a delay τ tracks eq. 5 shifted by τ,
//! cycle boundaries included, checked against eq. 5 evaluated here from its definition.

use super::*;

/// A robot whose stiff, well-damped servo tracks its target closely, in a long, slow fall
/// (weak gravity) with the knee free to flex, so the whole policy runs in flight.
fn stiff_servo(delay_s: f64) -> Robot {
    let mut p = RobotParams::default();
    p.hip.kp = 2000.0;
    p.hip.kd = 5.0;
    p.hip.delay_s = delay_s;
    p.ground.gravity = 0.5;
    p.knee.fail_min_deg = 30.0;
    p.knee.fail_max_deg = 179.0;
    p.solver.rtol = 1e-9;
    p.solver.atol = 1e-11;
    Robot::new(p).unwrap()
}

/// Eq. 5 for `omegas` at time `s`: B + A·sin(2π·ω_k·(s − t_k) + φ0) in the cycle k holding s,
/// the first cycle's sinusoid continued before 0.
fn eq5(omegas: &[f64], s: f64) -> f64 {
    let (a, b, phi) = (35f64.to_radians(), 40f64.to_radians(), std::f64::consts::PI);
    let mut start = 0.0;
    for (k, &w) in omegas.iter().enumerate() {
        if s < start + 1.0 / w || k == omegas.len() - 1 {
            return b + a * (2.0 * std::f64::consts::PI * w * (s - start) + phi).sin();
        }
        start += 1.0 / w;
    }
    unreachable!()
}

#[test]
fn a_delayed_servo_follows_the_target_of_delay_seconds_ago() {
    let omegas = [3.0, 5.0, 4.0];
    let tau = 0.025;
    let opts = SimOptions { sample_rate_hz: Some(2000.0), ..Default::default() };
    let run = |delay: f64| {
        simulate(&stiff_servo(delay), &Terrain::flat(), &Start { y0: 1.0, xdot0: 0.0 }, &omegas, &opts).unwrap()
    };
    let delayed = run(tau);
    assert_eq!(delayed.outcome.status, Status::Completed);
    assert_eq!(delayed.outcome.cycles_completed, 3);
    let tr = delayed.trajectory.as_ref().unwrap();
    // After the start transient (the start state is the undelayed target's), the joint is within
    // a small tracking error of the delayed target and far from the undelayed one.
    let (mut err_delayed, mut err_now, mut err_at_switch) = (0f64, 0f64, 0f64);
    let boundaries = [1.0 / 3.0, 1.0 / 3.0 + 0.2];
    for (&t, &th) in tr.t.iter().zip(&tr.theta1) {
        if t < 0.06 {
            continue;
        }
        let e = (th - eq5(&omegas, t - tau)).abs();
        err_delayed = err_delayed.max(e);
        err_now = err_now.max((th - eq5(&omegas, t)).abs());
        // Between a commanded switch and the servo's, the servo still follows the old cycle.
        if boundaries.iter().any(|&tb| t > tb && t < tb + tau) {
            err_at_switch = err_at_switch.max(e);
        }
    }
    assert!(err_delayed < 0.01, "tracking error of the delayed target {err_delayed} rad");
    assert!(err_at_switch < 0.01, "tracking error between the switches {err_at_switch} rad");
    assert!(err_now > 0.2, "distance from the undelayed target {err_now} rad");
    // The cycles (the commands) keep their times; only the servo lags.
    assert!((delayed.cycles[1].t_start - 1.0 / 3.0).abs() < 1e-12);
    // The ideal servo tracks the undelayed target.
    let ideal = run(0.0);
    let tr0 = ideal.trajectory.as_ref().unwrap();
    let err_ideal = tr0
        .t
        .iter()
        .zip(&tr0.theta1)
        .filter(|(&t, _)| t >= 0.06)
        .map(|(&t, &th)| (th - eq5(&omegas, t)).abs())
        .fold(0.0, f64::max);
    assert!(err_ideal < 0.01, "ideal servo tracking error {err_ideal} rad");
}

#[test]
fn the_delay_is_validated_and_left_out_of_documents_while_zero() {
    let p = RobotParams::default();
    assert!(!serde_json::to_string(&p.hip).unwrap().contains("delay_s"));
    let mut d = p.clone();
    d.hip.delay_s = 0.02;
    assert!(serde_json::to_string(&d.hip).unwrap().contains("\"delay_s\":0.02"));
    let err = RobotParams::from_toml_str("[hip]\ndelay_s = -0.01").unwrap_err().to_string();
    assert!(err.contains("hip.delay_s") && err.contains("-0.01"), "{err}");
    assert!(RobotParams::from_toml_str("[hip]\ndelay_s = 0.8").is_err());
    assert_eq!(RobotParams::from_toml_str("[hip]\ndelay_s = 0.03").unwrap().hip.delay_s, 0.03);
    let over = p.with_overrides(&[("delay_s".into(), serde_json::json!(0.01))]).unwrap();
    assert_eq!(over.hip.delay_s, 0.01);
}
