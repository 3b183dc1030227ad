//! The hip target of eq. 5 (MODEL.md §3), in one place for the simulated servo
//! ([`crate::dynamics::Drive`]) and the real one (the streaming schedule of `hopper-servo`), so a
//! policy asks both for the same angles, bit for bit.
//!
//! In motor cycle k, started at t_k, the target is θd(t) = B + A·sin(2π·ω_k·(t − t_k) + φ0):
//! the paper's eq. 5 with amplitude A and offset B (§II names them so), restarted at phase φ0
//! at every cycle start so that θd is continuous when the frequency changes.

use std::f64::consts::PI;

/// Eq. 5 `since_start_s` s (t − t_k) into a motor cycle of frequency `omega_hz` (ω_k, Hz), for
/// offset `offset_rad` (B), amplitude `amplitude_rad` (A) and cycle-start phase `phase_rad` (φ0),
/// all rad: the target angle θd (rad) and its rate θ̇d = 2π·ω·A·cos(…) (rad/s).
#[inline]
pub fn target(offset_rad: f64, amplitude_rad: f64, phase_rad: f64, omega_hz: f64, since_start_s: f64) -> (f64, f64) {
    let w = 2.0 * PI * omega_hz;
    let (s, c) = (w * since_start_s + phase_rad).sin_cos();
    (offset_rad + amplitude_rad * s, amplitude_rad * w * c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_periods_reach_offset_and_peaks() {
        // B = 0.7, A = 0.6, φ0 = 0 at 2 Hz: a quarter period is 0.125 s.
        let at = |tau: f64| target(0.7, 0.6, 0.0, 2.0, tau);
        let w = 4.0 * PI;
        let close = |(a, r): (f64, f64), (a0, r0): (f64, f64)| (a - a0).abs() < 1e-12 && (r - r0).abs() < 1e-12;
        assert!(close(at(0.0), (0.7, 0.6 * w)), "{:?}", at(0.0));
        assert!(close(at(0.125), (1.3, 0.0)), "{:?}", at(0.125));
        assert!(close(at(0.25), (0.7, -0.6 * w)), "{:?}", at(0.25));
        assert!(close(at(0.375), (0.1, 0.0)), "{:?}", at(0.375));
    }

    #[test]
    fn the_phase_shifts_the_cycle_start() {
        // φ0 = π (the default): the foot first swings backward, θd falls from B.
        let (angle, rate) = target(0.7, 0.6, PI, 3.0, 0.0);
        assert!((angle - 0.7).abs() < 1e-15);
        assert!((rate + 0.6 * 6.0 * PI).abs() < 1e-12);
        // A phase of φ is the same as starting φ/(2π·ω) s later.
        let (a1, r1) = target(0.7, 0.6, 0.3, 3.0, 0.05);
        let (a2, r2) = target(0.7, 0.6, 0.0, 3.0, 0.05 + 0.3 / (6.0 * PI));
        assert!((a1 - a2).abs() < 1e-12 && (r1 - r2).abs() < 1e-10);
    }

    #[test]
    fn the_rate_is_the_derivative_of_the_angle() {
        let (h, tau) = (1e-6, 0.07);
        let slope = (target(0.2, 0.5, 1.0, 2.7, tau + h).0 - target(0.2, 0.5, 1.0, 2.7, tau - h).0) / (2.0 * h);
        assert!((slope - target(0.2, 0.5, 1.0, 2.7, tau).1).abs() < 1e-6);
    }
}
