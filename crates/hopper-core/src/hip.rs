//! The hip target of eq. 5 (MODEL.md §3), in one place for the simulated servo
//! ([`crate::dynamics::Drive`]) and the real one (the streaming schedule of `hopper-servo`), so a
//! policy asks both for the same angles, bit for bit.
//!
//! In motor cycle k, started at t_k, the target is θd(t) = B + A·sin(2π·ω_k·(t − t_k) + φ0):
//! the paper's eq. 5 with amplitude A and offset B (§II names them so), restarted at phase φ0
//! at every cycle start so that θd is continuous when the frequency changes. [`CycleTarget`] is
//! that target through a whole run of cycles as a function of time, for servo identification.

use std::f64::consts::PI;

use crate::error::{check, num, CoreError};

/// Eq. 5 `since_start_s` s (t − t_k) into a motor cycle of frequency `omega_hz` (ω_k, Hz), for
/// offset `offset_rad` (B), amplitude `amplitude_rad` (A) and cycle-start phase `phase_rad` (φ0),
/// all rad: the target angle θd (rad) and its rate θ̇d = 2π·ω·A·cos(…) (rad/s).
#[inline]
pub fn target(offset_rad: f64, amplitude_rad: f64, phase_rad: f64, omega_hz: f64, since_start_s: f64) -> (f64, f64) {
    let w = 2.0 * PI * omega_hz;
    let (s, c) = (w * since_start_s + phase_rad).sin_cos();
    (offset_rad + amplitude_rad * s, amplitude_rad * w * c)
}

/// Eq. 5 through a run of motor cycles as a function of time since the first one began: in
/// cycle k (frequency ω_k, starting at t_k = Σ_{j<k} 1/ω_j) the [`target`] of that cycle; before
/// the run, the first cycle's start value held with rate 0 (a servo just enabled, the leg at
/// rest); after it, the last cycle's sinusoid going on; clipped to the servo's angle limits,
/// where the rate is 0. The input servo identification drives its leg model with
/// ([`crate::swing`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleTarget {
    offset_rad: f64,
    amplitude_rad: f64,
    phase_rad: f64,
    frequencies_hz: Vec<f64>,
    /// Start t_k and end t_{k+1} of every cycle, s.
    starts_s: Vec<f64>,
    ends_s: Vec<f64>,
    min_rad: f64,
    max_rad: f64,
}

impl CycleTarget {
    /// The target of offset `offset_rad` (B), amplitude `amplitude_rad` (A) and cycle-start
    /// phase `phase_rad` (φ0), rad, through one cycle per entry of `frequencies_hz` (ω_k, Hz),
    /// clipped to `[min_rad, max_rad]`. Values finite, frequencies positive and at least one,
    /// `min_rad < max_rad`; an error names the field and the value.
    pub fn new(
        offset_rad: f64,
        amplitude_rad: f64,
        phase_rad: f64,
        frequencies_hz: &[f64],
        min_rad: f64,
        max_rad: f64,
    ) -> Result<Self, CoreError> {
        for (field, v) in [
            ("offset_rad", offset_rad),
            ("amplitude_rad", amplitude_rad),
            ("phase_rad", phase_rad),
            ("min_angle_rad", min_rad),
            ("max_angle_rad", max_rad),
        ] {
            check(field, v, true, "")?;
        }
        if frequencies_hz.is_empty() {
            return Err(CoreError::invalid("frequencies_hz", "[]", "must hold at least one frequency, Hz"));
        }
        let (mut starts_s, mut ends_s) = (Vec::with_capacity(frequencies_hz.len()), vec![]);
        let mut end_s = 0.0;
        for (k, &omega) in frequencies_hz.iter().enumerate() {
            check(&format!("frequencies_hz[{k}]"), omega, omega > 0.0, "must be a positive frequency, Hz")?;
            starts_s.push(end_s);
            end_s += 1.0 / omega;
            ends_s.push(end_s);
        }
        if min_rad >= max_rad {
            return Err(CoreError::invalid(
                "min_angle_rad",
                num(min_rad),
                &format!("must be below max_angle_rad = {}", num(max_rad)),
            ));
        }
        Ok(CycleTarget {
            offset_rad,
            amplitude_rad,
            phase_rad,
            frequencies_hz: frequencies_hz.to_vec(),
            starts_s,
            ends_s,
            min_rad,
            max_rad,
        })
    }

    /// θd (rad) and θ̇d (rad/s) at `t_s` s after the first cycle began.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let (angle, rate) = if t_s < 0.0 {
            (target(self.offset_rad, self.amplitude_rad, self.phase_rad, self.frequencies_hz[0], 0.0).0, 0.0)
        } else {
            let k = self.ends_s.partition_point(|&end| end <= t_s).min(self.ends_s.len() - 1);
            target(self.offset_rad, self.amplitude_rad, self.phase_rad, self.frequencies_hz[k], t_s - self.starts_s[k])
        };
        let inside = (self.min_rad..=self.max_rad).contains(&angle);
        (angle.clamp(self.min_rad, self.max_rad), if inside { rate } else { 0.0 })
    }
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

    #[test]
    fn a_run_of_cycles_restarts_eq_5_at_every_cycle_start_and_holds_before_it() {
        let freqs = [2.5, 3.0, 2.0];
        let run = CycleTarget::new(0.7, 0.6, PI, &freqs, -3.0, 3.0).unwrap();
        // Before the run: the first cycle's start value, rate 0.
        assert_eq!(run.at(-0.5), (target(0.7, 0.6, PI, 2.5, 0.0).0, 0.0));
        // Inside cycle k, eq. 5 of that cycle from its start t_k = Σ 1/ω before it.
        let starts = [0.0, 1.0 / 2.5, 1.0 / 2.5 + 1.0 / 3.0];
        for (k, (&w, &t0)) in freqs.iter().zip(&starts).enumerate() {
            let t = t0 + 0.3 / w;
            let (a, r) = run.at(t);
            let (a0, r0) = target(0.7, 0.6, PI, w, t - t0);
            assert!((a - a0).abs() < 1e-12 && (r - r0).abs() < 1e-9, "cycle {k}: {a} {r} vs {a0} {r0}");
        }
        // Continuous across a boundary (every cycle starts at φ0); after the run, the last cycle goes on.
        let (before, after) = (run.at(starts[1] - 1e-9).0, run.at(starts[1] + 1e-9).0);
        assert!((before - after).abs() < 1e-7, "{before} {after}");
        let end = starts[2] + 0.5;
        let late = run.at(end + 0.1).0;
        assert!((late - target(0.7, 0.6, PI, 2.0, end + 0.1 - starts[2]).0).abs() < 1e-12);
    }

    #[test]
    fn a_run_of_cycles_is_clipped_to_the_angle_limits_where_its_rate_is_zero() {
        let run = CycleTarget::new(0.7, 0.6, 0.0, &[2.0], 0.2, 1.0).unwrap();
        // A quarter period in: θd = 1.3 above the limit 1.0; three quarters: 0.1 below 0.2.
        assert_eq!(run.at(0.125), (1.0, 0.0));
        assert_eq!(run.at(0.375), (0.2, 0.0));
        let (a, r) = run.at(0.0);
        assert_eq!((a, r), target(0.7, 0.6, 0.0, 2.0, 0.0));
        for (args, words) in [
            ((0.7, &[][..], 0.2, 1.0), "frequencies_hz = []"),
            ((0.7, &[2.0, -1.0][..], 0.2, 1.0), "frequencies_hz[1] = -1"),
            ((f64::NAN, &[2.0][..], 0.2, 1.0), "offset_rad = NaN"),
            ((0.7, &[2.0][..], 1.0, 0.2), "min_angle_rad = 1: must be below max_angle_rad = 0.2"),
        ] {
            let (b, f, lo, hi) = args;
            let e = CycleTarget::new(b, 0.6, 0.0, f, lo, hi).unwrap_err().to_string();
            assert!(e.contains(words), "{e}");
        }
    }
}
