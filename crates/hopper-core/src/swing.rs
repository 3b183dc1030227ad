//! The leg swinging in the air about a held hip: the rehearsal of docs/servo.md, with the
//! robot lifted off the ground, from which servo identification (`hopper.servo.identify`)
//! fits the hip's PD gains and delay.
//!
//! The simulator's hip servo is eq. 5's PD on the delayed target (MODEL.md §3): torque
//! `Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1)`, with τ the servo's delay (`hip.delay_s`). With
//! the body held and the knee at its rest angle, the leg is one rigid pendulum about the hip,
//!
//! `J·θ̈1 = Kp·(θd(t − τ) − θ1) + Kd·(θ̇d(t − τ) − θ̇1) + G(θ1)`,
//!
//! with J the θ1 entry of eq. 1's mass matrix ([`crate::dynamics::Model::mass_matrix`]) at the
//! knee's rest angle and G eq. 1's gravity torque on θ1 there, both from the robot's masses and
//! lengths. [`SwingingLeg::response`] integrates it by fixed-step RK4 (the step at most half the
//! sample spacing and small against the servo's own time constants, so the integration error
//! stays far below a servo's position unit) through a [`CycleTarget`].

use std::f64::consts::PI;

use crate::error::{check, CoreError};
use crate::hip::CycleTarget;
use crate::params::RobotParams;
use crate::sim::Robot;

/// Most RK4 stage points one response may take (two per step and the first sample): a longer
/// request is refused up front, naming both numbers.
pub const MAX_STAGES: u64 = 4_000_000;

/// The leg as a rigid pendulum about a held hip, its knee at the rest angle.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingingLeg {
    /// Inertia about the hip J, kg·m².
    inertia_kg_m2: f64,
    /// m1·c1 + m2·l3 and m2·c2, kg·m: the gravity torque's lever arms times the masses.
    p: f64,
    q: f64,
    /// Hip sign s1.
    s1: f64,
    /// The lower segment's angle behind the upper one, s2·(π − θ2rest), rad.
    bend_rad: f64,
    /// Gravity, m/s².
    g: f64,
}

impl SwingingLeg {
    /// The leg of `robot` (checked and resolved as every simulation's robot is).
    pub fn new(robot: &RobotParams) -> Result<Self, CoreError> {
        let robot = Robot::new(robot.clone())?;
        let m = robot.model();
        Ok(SwingingLeg {
            inertia_kg_m2: m.mass_matrix(0.0, m.rest)[2][2],
            p: m.m1 * m.c1 + m.m2 * m.l3,
            q: m.m2 * m.c2,
            s1: m.s1,
            bend_rad: m.s2 * (PI - m.rest),
            g: m.g,
        })
    }

    /// The leg's inertia about the hip J, kg·m².
    pub fn inertia(&self) -> f64 {
        self.inertia_kg_m2
    }

    /// Gravity torque about the hip at hip angle `theta1_rad` (rad), N·m:
    /// `−g·s1·(p·sin a1 + q·sin(a1 − bend))` with `a1 = s1·θ1`.
    pub fn gravity_torque(&self, theta1_rad: f64) -> f64 {
        let a1 = self.s1 * theta1_rad;
        -self.g * self.s1 * (self.p * a1.sin() + self.q * (a1 - self.bend_rad).sin())
    }

    /// RK4 sub-steps between consecutive times `t_s` (s, finite and increasing, at least two):
    /// each at most half the smallest spacing and 0.3 of the fastest servo time constant at gains
    /// `kp` (N·m/rad) and `kd` (N·m·s/rad), as floats (a wild spacing must not overflow).
    fn sub_steps(&self, t_s: &[f64], kp: f64, kd: f64) -> Vec<f64> {
        let fastest = (kp.max(0.0) / self.inertia_kg_m2).sqrt().max(kd.max(0.0) / self.inertia_kg_m2).max(1e-9);
        let smallest = t_s.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
        let h_max = (0.5 * smallest).min(0.3 / fastest);
        t_s.windows(2).map(|w| ((w[1] - w[0]) / h_max).ceil().max(1.0)).collect()
    }

    /// RK4 stage points a response at times `t_s` through gains `kp`, `kd` takes: two per step
    /// and the first sample (saturating; compare with [`MAX_STAGES`]).
    pub fn stages(&self, t_s: &[f64], kp: f64, kd: f64) -> Result<u64, CoreError> {
        check_times(t_s)?;
        let steps: f64 = self.sub_steps(t_s, kp, kd).iter().sum();
        Ok((2.0 * steps + 1.0).min(u64::MAX as f64) as u64)
    }

    /// θ1 (rad) at the times `t_s` (s, finite and increasing, at least two) of the leg driven by
    /// `target` through gains `kp` (N·m/rad) and `kd` (N·m·s/rad) and the delay `delay_s` (s),
    /// starting at rest at `theta0_rad` (rad) at `t_s[0]`. More than [`MAX_STAGES`] stages is
    /// refused ([`CoreError::TooLarge`]).
    pub fn response(
        &self,
        t_s: &[f64],
        target: &CycleTarget,
        kp: f64,
        kd: f64,
        delay_s: f64,
        theta0_rad: f64,
    ) -> Result<Vec<f64>, CoreError> {
        check("kp", kp, kp >= 0.0, "must be at least 0 N·m/rad")?;
        check("kd", kd, kd >= 0.0, "must be at least 0 N·m·s/rad")?;
        check("delay_s", delay_s, delay_s >= 0.0, "must be at least 0 s")?;
        check("theta0_rad", theta0_rad, true, "")?;
        let stages = self.stages(t_s, kp, kd)?;
        if stages > MAX_STAGES {
            return Err(CoreError::TooLarge {
                what: "hip response".into(),
                size: format!("{stages} integration stages"),
                limit: format!("{MAX_STAGES} (a log of at most a few minutes at a steady rate)"),
            });
        }
        let subs = self.sub_steps(t_s, kp, kd);
        let j = self.inertia_kg_m2;
        let input = |t: f64| target.at(t - delay_s);
        let acc =
            |(u, ud): (f64, f64), th: f64, om: f64| (kp * (u - th) + kd * (ud - om) + self.gravity_torque(th)) / j;
        let mut out = Vec::with_capacity(t_s.len());
        let (mut th, mut om) = (theta0_rad, 0.0);
        out.push(th);
        let mut at_start = input(t_s[0]);
        for (i, &n) in subs.iter().enumerate() {
            let (t0, t1) = (t_s[i], t_s[i + 1]);
            // Stage times as one grid of 2n + 1 points over the interval, its end exactly t1.
            let stage = (t1 - t0) / (2.0 * n);
            let h = (t1 - t0) / n;
            let n = n as u64;
            for s in 0..n {
                let mid = input((2 * s + 1) as f64 * stage + t0);
                let end = input(if s + 1 == n { t1 } else { (2 * s + 2) as f64 * stage + t0 });
                let a1 = acc(at_start, th, om);
                let om2 = om + 0.5 * h * a1;
                let a2 = acc(mid, th + 0.5 * h * om, om2);
                let om3 = om + 0.5 * h * a2;
                let a3 = acc(mid, th + 0.5 * h * om2, om3);
                let om4 = om + h * a3;
                let a4 = acc(end, th + h * om3, om4);
                th += h * (om + 2.0 * om2 + 2.0 * om3 + om4) / 6.0;
                om += h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0;
                at_start = end;
            }
            out.push(th);
        }
        Ok(out)
    }
}

/// Fails unless `t_s` holds at least two finite, strictly increasing times.
fn check_times(t_s: &[f64]) -> Result<(), CoreError> {
    if t_s.len() < 2 {
        return Err(CoreError::invalid("t", format!("{} samples", t_s.len()), "needs at least two times"));
    }
    for (i, &t) in t_s.iter().enumerate() {
        check(&format!("t[{i}]"), t, i == 0 || t > t_s[i - 1], "must be after the time before it, s")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;

    fn robot() -> RobotParams {
        RobotParams::preset(DEFAULT_PRESET).unwrap()
    }

    #[test]
    fn the_pendulum_is_the_simulators_leg_at_the_rest_angle() {
        // J from the segments' centre-of-mass speeds, G as the slope of their potential energy:
        // the definitions, by finite differences, against the mass-matrix entry and eq. 1's term.
        let p = robot().resolved().unwrap();
        let leg = SwingingLeg::new(&p).unwrap();
        let model = Robot::new(p).unwrap();
        let m = model.model();
        let coms = |th: f64| {
            let a1 = m.s1 * th;
            let a2 = a1 - m.s2 * (PI - m.rest);
            let knee = [m.l3 * a1.sin(), -m.l3 * a1.cos()];
            ([m.c1 * a1.sin(), -m.c1 * a1.cos()], [knee[0] + m.c2 * a2.sin(), knee[1] - m.c2 * a2.cos()])
        };
        let (h, th) = (1e-6, 0.3);
        let ((u1, l1), (u0, l0)) = (coms(th + h), coms(th - h));
        let speed2 =
            |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]) / (2.0 * h)).powi(2) + ((a[1] - b[1]) / (2.0 * h)).powi(2);
        let inertia = m.m1 * speed2(u1, u0) + m.m2 * speed2(l1, l0) + m.i1 + m.i2;
        assert!((leg.inertia() - inertia).abs() < 1e-6 * inertia, "{} vs {inertia}", leg.inertia());
        let potential = |th: f64| {
            let (u, l) = coms(th);
            m.g * (m.m1 * u[1] + m.m2 * l[1])
        };
        let torque = -(potential(th + h) - potential(th - h)) / (2.0 * h);
        assert!((leg.gravity_torque(th) - torque).abs() < 1e-6, "{} vs {torque}", leg.gravity_torque(th));
    }

    #[test]
    fn a_stiff_servo_follows_a_slow_target_and_a_delay_shifts_it() {
        // Far below the servo's natural frequency the leg tracks θd up to the gravity sag
        // G/Kp; a delay of τ shifts the response by τ.
        let p = robot().resolved().unwrap();
        let leg = SwingingLeg::new(&p).unwrap();
        let target = CycleTarget::new(0.0, 0.2, 0.0, &[0.5; 4], -3.0, 3.0).unwrap();
        let t: Vec<f64> = (0..=400).map(|i| i as f64 * 0.01).collect();
        let (kp, kd) = (2000.0, 2.0 * (2000.0 * leg.inertia()).sqrt());
        let theta = leg.response(&t, &target, kp, kd, 0.0, 0.0).unwrap();
        for (i, (&ti, &th)) in t.iter().zip(&theta).enumerate().skip(100) {
            let want = target.at(ti).0 + leg.gravity_torque(th) / kp;
            assert!((th - want).abs() < 2e-3, "t = {ti}: {th} vs {want} ({i})");
        }
        let late = leg.response(&t, &target, kp, kd, 0.05, 0.0).unwrap();
        for k in 150..400 {
            assert!((late[k] - theta[k - 5]).abs() < 1e-3, "t = {}: {} vs {}", t[k], late[k], theta[k - 5]);
        }
    }

    #[test]
    fn the_integration_converges_as_the_samples_get_denser() {
        // The step follows the samples: 4× denser samples, 4× smaller steps, and the response
        // moves towards the densest one's (at least 3× closer: the target's rate jumps at cycle
        // boundaries, so about first order), already well within a servo position unit.
        let leg = SwingingLeg::new(&robot().resolved().unwrap()).unwrap();
        let target = CycleTarget::new(0.7, 0.6, PI, &[2.5, 3.0, 2.0], -0.2, 1.6).unwrap();
        let at = |rate: f64| {
            let t: Vec<f64> = (0..=(1.2 * rate) as usize).map(|i| i as f64 / rate).collect();
            leg.response(&t, &target, 15.0, 0.01, 0.02, 0.7).unwrap()
        };
        let (a, b, c) = (at(100.0), at(400.0), at(1600.0));
        let gap = |x: &[f64], every: usize| {
            x.iter().zip(c.iter().step_by(every)).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
        };
        let (coarse, fine) = (gap(&a, 16), gap(&b, 4));
        assert!(coarse < 1e-3 && fine < coarse / 3.0, "{coarse} {fine}");
        assert!(a.iter().any(|&th| (th - 0.7).abs() > 0.1), "the leg moved");
    }

    #[test]
    fn bad_times_gains_and_lengths_are_named() {
        let leg = SwingingLeg::new(&robot().resolved().unwrap()).unwrap();
        let target = CycleTarget::new(0.7, 0.6, PI, &[2.5], -0.2, 1.6).unwrap();
        let e =
            |t: &[f64], kp: f64, delay: f64| leg.response(t, &target, kp, 0.01, delay, 0.7).unwrap_err().to_string();
        assert!(e(&[0.0], 15.0, 0.0).contains("t = 1 samples"), "{}", e(&[0.0], 15.0, 0.0));
        assert!(e(&[0.0, 0.1, 0.1], 15.0, 0.0).contains("t[2] = 0.1"), "{}", e(&[0.0, 0.1, 0.1], 15.0, 0.0));
        assert!(e(&[0.0, f64::NAN], 15.0, 0.0).contains("t[1] = NaN"));
        assert!(e(&[0.0, 0.1], -1.0, 0.0).contains("kp = -1"));
        assert!(e(&[0.0, 0.1], 15.0, -0.01).contains("delay_s = -0.01"));
        let long = e(&[0.0, 1e6], 15.0, 0.0);
        assert!(long.contains("integration stages") && long.contains("4000000"), "{long}");
        assert!(leg.stages(&[0.0, 1e6], 15.0, 0.01).unwrap() > MAX_STAGES);
    }
}
