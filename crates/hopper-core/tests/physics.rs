//! Physics checked against references outside the code: the paper's stated parameter values,
//! and the energy balance of the knee damper.

use std::f64::consts::PI;

use hopper_core::dynamics::{Contact, Drive, Model, Regime, DIM};
use hopper_core::RobotParams;

#[test]
fn defaults_and_presets_keep_the_papers_stated_values() {
    // Table I (lengths, body, total mass, rest angle), the Appendix (spring, damper, ground,
    // friction, PD gains), §II (A = 35°, B = 40°) and standard gravity (MODEL.md §1).
    for p in [RobotParams::default(), RobotParams::preset("paper").unwrap(), RobotParams::preset("calibrated").unwrap()]
    {
        let g = &p.geometry;
        assert_eq!((g.l0, g.l1, g.l2, g.l3, g.body_back), (0.150, 0.030, 0.030, 0.120, -0.110), "{}", p.name);
        assert!((p.mass.mb + p.mass.m1 + p.mass.m2 - 0.80).abs() < 1e-12, "{}: total mass", p.name);
        assert_eq!((p.knee.rest_deg, p.knee.k, p.knee.d), (120.0, 600.0, 10.0), "{}", p.name);
        let gr = &p.ground;
        assert_eq!((gr.a, gr.b, gr.mu_slide, gr.mu_stick, gr.gravity), (2.5e5, 3.3, 0.5, 0.6, 9.81), "{}", p.name);
        assert_eq!((p.hip.kp, p.hip.kd, p.hip.amplitude_deg, p.hip.offset_deg), (15.0, 0.01, 35.0, 40.0), "{}", p.name);
        // And the compiled model uses them in SI units.
        let m = Model::new(&p);
        assert_eq!(m.g, 9.81);
        assert!((m.amplitude - 35.0 * PI / 180.0).abs() < 1e-15 && (m.rest - 120.0 * PI / 180.0).abs() < 1e-15);
    }
}

#[test]
fn a_falling_robot_accelerates_at_g() {
    // In flight the only external force is gravity: the centre of mass accelerates at −g
    // whatever the spring and the servo do inside. With the joints at rest that acceleration
    // is ∂y_com/∂q · q̈, with y_com from the bodies' positions (not from the model's mass matrix).
    let p = RobotParams::default().resolved().unwrap();
    let m = Model::new(&p);
    let (c1, c2) = (p.mass.c1.unwrap(), p.mass.c2.unwrap());
    let com_y = |q: [f64; 4]| {
        let a1 = q[2];
        let a2 = a1 - (PI - q[3]);
        let h1 = q[1] - c1 * a1.cos();
        let h2 = q[1] - m.l3 * a1.cos() - c2 * a2.cos();
        (m.mb * q[1] + m.m1 * h1 + m.m2 * h2) / m.total_mass()
    };
    let drive = Drive { omega_hz: 2.7, t_start: 0.0 };
    for y in [[0.0, 0.5, 0.6, 2.2, 0.3, -0.2, 0.0, 0.0], [0.2, 0.4, 1.1, 1.9, 0.0, 0.5, 0.0, 0.0]] {
        let e = m.eval(0.05, &y, Contact::Flight, &Regime { taut: true, ..Default::default() }, &drive, -10.0);
        let q = [y[0], y[1], y[2], y[3]];
        let acc: f64 = (0..4)
            .map(|i| {
                let (mut up, mut down) = (q, q);
                up[i] += 1e-6;
                down[i] -= 1e-6;
                (com_y(up) - com_y(down)) / 2e-6 * e.qdd[i]
            })
            .sum();
        assert!((acc + 9.81).abs() < 1e-4, "centre of mass accelerates at {acc} m/s² from {y:?}");
    }
}

/// ∂d/∂θ2 of the outside spring, d = √(l1² + l2² + 2·l1·l2·cos θ2) (MODEL.md §3, σ = −1),
/// by central differences of that formula.
fn spring_lever(p: &RobotParams, theta2: f64) -> f64 {
    let (l1, l2) = (p.geometry.l1, p.geometry.l2);
    let d = |th: f64| (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * th.cos()).sqrt();
    (d(theta2 + 1e-6) - d(theta2 - 1e-6)) / 2e-6
}

#[test]
fn energy_falls_at_exactly_the_knee_dampers_rate() {
    // Every other loss off: a bilateral spring, undamped stops, the servo a pure torsion spring
    // Kp holding B (no amplitude, no Kd), and no ground contact. The rate of change of the
    // total energy along the motion must then equal the damper's power −D·(∂d/∂θ2·θ̇2)².
    let mut p = RobotParams::default();
    p.knee.tension_only = false;
    p.knee.c_stop = 0.0;
    p.hip.kd = 0.0;
    p.hip.amplitude_deg = 0.0;
    let p = p.resolved().unwrap();
    let m = Model::new(&p);
    let energy = |y: &[f64; DIM]| m.energy(y) + 0.5 * m.kp * (y[2] - m.offset).powi(2);
    let drive = Drive { omega_hz: 2.0, t_start: 0.0 };
    let regime = Regime { taut: true, ..Default::default() };
    let mut checked = 0;
    for (th1, th2, w1, w2) in
        [(0.7, 2.09, 1.0, 3.0), (0.3, 2.07, -2.0, -4.0), (1.0, 2.12, 0.5, 6.0), (0.6, 2.1, 0.0, -1.5)]
    {
        let y = [0.1, 0.6, th1, th2, 0.4, -0.3, w1, w2];
        let e = m.eval(0.1, &y, Contact::Flight, &regime, &drive, -10.0);
        assert!(e.sw_flex < 0.0 && e.sw_ext < 0.0, "a stop engaged at θ2 = {th2}");
        let ydot: [f64; DIM] = std::array::from_fn(|i| if i < 4 { y[4 + i] } else { e.qdd[i - 4] });
        let h = 1e-6;
        let rate = (energy(&std::array::from_fn(|i| y[i] + h * ydot[i]))
            - energy(&std::array::from_fn(|i| y[i] - h * ydot[i])))
            / (2.0 * h);
        let damper = -p.knee.d * (spring_lever(&p, th2) * w2).powi(2);
        assert!((rate - damper).abs() < 1e-5 * (1.0 + damper.abs()), "dE/dt = {rate} W, damper {damper} W");
        checked += usize::from(damper < -1e-3);
    }
    assert!(checked >= 3, "the damper must be working for this test");
}

#[test]
fn the_hip_target_is_eq_5_from_the_cycle_start() {
    // θd(t) = B + A·sin(2π·ω·(t − t_k) + φ0) (MODEL.md §3), for a cycle that starts at a time
    // that is no whole number of periods, so (t − t_k) cannot be confused with (t + t_k).
    let m = Model::new(&RobotParams::default());
    let (a, b) = (35.0f64.to_radians(), 40.0f64.to_radians());
    let drive = Drive { omega_hz: 2.0, t_start: 0.3 };
    // φ0 = 180°: at the start the target is B and falling at A·2π·ω; a quarter period later B − A.
    let (th, rate) = drive.target(&m, 0.3);
    assert!((th - b).abs() < 1e-12 && (rate + a * 2.0 * PI * 2.0).abs() < 1e-9, "{th} {rate}");
    let (th, rate) = drive.target(&m, 0.3 + 0.125);
    assert!((th - (b - a)).abs() < 1e-12 && rate.abs() < 1e-9, "{th} {rate}");
}

#[test]
fn a_torque_beyond_either_limit_saturates_the_servo() {
    let mut p = RobotParams::default();
    p.hip.torque_limit = Some(0.5);
    let m = Model::new(&p.resolved().unwrap());
    let saturation = |tau: f64| {
        let e = hopper_core::dynamics::Eval { hip_torque_raw: tau, ..Default::default() };
        hopper_core::dynamics::regime_of(&e, &m).hip_saturated
    };
    assert_eq!(
        [saturation(-2.0), saturation(-0.4), saturation(0.0), saturation(0.4), saturation(2.0)],
        [-1, 0, 0, 0, 1]
    );
}

#[test]
fn the_foot_and_its_velocity_follow_the_leg_geometry() {
    // Positions checked by the segment lengths and the joint angles they make (θ1 of the upper
    // segment from straight down, θ2 the knee's interior angle); the foot velocity by
    // differencing the foot position along the motion.
    let p = RobotParams::default().resolved().unwrap();
    let m = Model::new(&p);
    let drive = Drive { omega_hz: 2.7, t_start: 0.0 };
    let regime = Regime { taut: true, ..Default::default() };
    let foot_at = |y: &[f64; DIM]| m.eval(0.0, y, Contact::Flight, &regime, &drive, -10.0).foot;
    for y in [[0.1, 0.3, 0.7, 2.0, 0.3, -0.4, 2.0, -1.0], [-0.2, 0.25, -0.3, 2.4, -0.5, 0.6, -3.0, 4.0]] {
        let e = m.eval(0.0, &y, Contact::Flight, &regime, &drive, -10.0);
        let (hip, knee, foot) = ([y[0], y[1]], e.knee, e.foot);
        let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!((dist(hip, knee) - m.l3).abs() < 1e-12 && (dist(knee, foot) - m.l0).abs() < 1e-12);
        let upper = (knee[0] - hip[0]).atan2(hip[1] - knee[1]);
        assert!((upper - y[2]).abs() < 1e-12, "upper segment at {upper} rad, θ1 = {}", y[2]);
        let (u, v) = ([hip[0] - knee[0], hip[1] - knee[1]], [foot[0] - knee[0], foot[1] - knee[1]]);
        let interior = ((u[0] * v[0] + u[1] * v[1]) / (m.l3 * m.l0)).acos();
        assert!((interior - y[3]).abs() < 1e-9, "knee angle {interior} rad, θ2 = {}", y[3]);
        let h = 1e-6;
        let (ahead, behind) = (
            foot_at(&std::array::from_fn(|i| if i < 4 { y[i] + h * y[4 + i] } else { y[i] })),
            foot_at(&std::array::from_fn(|i| if i < 4 { y[i] - h * y[4 + i] } else { y[i] })),
        );
        for k in 0..2 {
            let fd = (ahead[k] - behind[k]) / (2.0 * h);
            assert!((e.foot_vel[k] - fd).abs() < 1e-6, "foot velocity[{k}] {} vs {fd}", e.foot_vel[k]);
        }
    }
}
