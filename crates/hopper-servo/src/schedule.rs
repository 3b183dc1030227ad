//! The hip target of MODEL.md §3 (eq. 5), sampled at a fixed rate for a streaming player, and the
//! safety clipper every set-point passes before it is sent.
//!
//! During motor cycle `k` (starting at `t_k`, lasting `1/ω_k`) the target is
//! `θd(t) = B + A·sin(2π·ω_k·(t − t_k) + φ0)`, so every cycle starts at phase `φ0` and the target is
//! continuous at each boundary; its rate `θ̇d` jumps there when `ω` changes. The formula is
//! `hopper_core::hip::target`, the simulated servo's too.

use serde::{Deserialize, Serialize};

use crate::{finite, invalid, Clipped, ServoError};

/// Fraction of a sample period by which a sample may precede a cycle boundary and still count
/// as after it, so that rounding in the sum of cycle durations never moves a switch by a sample.
const BOUNDARY_TOLERANCE_SAMPLES: f64 = 1e-9;

/// One sample of the hip target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Sample index n (time n / rate).
    pub sample: u64,
    /// Time since the start of the policy, s.
    pub time_s: f64,
    /// Target hip angle θd, rad.
    pub angle_rad: f64,
    /// Target hip rate θ̇d, rad/s.
    pub rate_rad_s: f64,
    /// Motor cycle k the sample lies in (0-based index into the policy).
    pub cycle: usize,
}

/// Eq. 5 cycle by cycle through a policy's frequencies, sampled at a fixed rate.
#[derive(Debug, Clone, PartialEq)]
pub struct HipSchedule {
    offset_rad: f64,
    amplitude_rad: f64,
    phase_rad: f64,
    frequencies_hz: Vec<f64>,
    /// End time of each cycle, s (t_{k+1}; the last is the policy's duration).
    cycle_ends_s: Vec<f64>,
    sample_rate_hz: f64,
}

impl HipSchedule {
    /// A schedule of offset `B` (rad), amplitude `A` (rad), phase at each cycle start `φ0` (rad),
    /// one cycle per entry of `frequencies_hz` (ω_k, Hz), sampled at `sample_rate_hz` (Hz).
    ///
    /// All values must be finite; frequencies and the rate positive; the policy non-empty.
    pub fn new(
        offset_rad: f64,
        amplitude_rad: f64,
        phase_rad: f64,
        frequencies_hz: &[f64],
        sample_rate_hz: f64,
    ) -> Result<Self, ServoError> {
        finite("offset_rad", offset_rad)?;
        finite("amplitude_rad", amplitude_rad)?;
        finite("phase_rad", phase_rad)?;
        positive("sample_rate_hz", sample_rate_hz)?;
        if frequencies_hz.is_empty() {
            return Err(invalid("frequencies_hz.len()", 0.0, "a policy needs at least one cycle"));
        }
        let mut cycle_ends_s = Vec::with_capacity(frequencies_hz.len());
        let mut end_s = 0.0;
        for (k, &omega) in frequencies_hz.iter().enumerate() {
            positive(&format!("frequencies_hz[{k}]"), omega)?;
            end_s += 1.0 / omega;
            cycle_ends_s.push(end_s);
        }
        Ok(Self {
            offset_rad,
            amplitude_rad,
            phase_rad,
            frequencies_hz: frequencies_hz.to_vec(),
            cycle_ends_s,
            sample_rate_hz,
        })
    }

    /// Duration of the whole policy, s (the sum of `1/ω_k`).
    pub fn duration_s(&self) -> f64 {
        self.cycle_ends_s.last().copied().unwrap_or(0.0)
    }

    /// Start time `t_k` of cycle `k`, s; `None` past the last cycle.
    pub fn cycle_start_s(&self, k: usize) -> Option<f64> {
        match k {
            0 => Some(0.0),
            _ if k < self.cycle_ends_s.len() => Some(self.cycle_ends_s[k - 1]),
            _ => None,
        }
    }

    /// Sample `n`, at time n / rate; `None` once the policy is over.
    ///
    /// A sample within a billionth of a sample period before a cycle boundary counts as after it.
    pub fn sample(&self, n: u64) -> Option<Setpoint> {
        let time_s = n as f64 / self.sample_rate_hz;
        let shifted_s = time_s + BOUNDARY_TOLERANCE_SAMPLES / self.sample_rate_hz;
        let cycle = self.cycle_ends_s.partition_point(|&end| end <= shifted_s);
        let omega = *self.frequencies_hz.get(cycle)?;
        let start_s = self.cycle_start_s(cycle)?;
        let (angle_rad, rate_rad_s) =
            hopper_core::hip::target(self.offset_rad, self.amplitude_rad, self.phase_rad, omega, time_s - start_s);
        Some(Setpoint { sample: n, time_s, angle_rad, rate_rad_s, cycle })
    }

    /// Every sample from n = 0 until the policy is over.
    pub fn samples(&self) -> impl Iterator<Item = Setpoint> + '_ {
        (0..=u64::MAX).map_while(|n| self.sample(n))
    }
}

fn positive(field: &str, value: f64) -> Result<(), ServoError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "must be positive and finite"))
    }
}

/// Hard limits on the hip set-points sent to a real servo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyLimits {
    /// Lowest hip angle ever commanded, rad.
    pub min_angle_rad: f64,
    /// Highest hip angle ever commanded, rad.
    pub max_angle_rad: f64,
    /// Largest commanded hip rate, rad/s: consecutive set-points differ by at most this × dt.
    pub max_rate_rad_s: f64,
}

/// A clipped set-point sequence and how many of its samples were changed.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipReport {
    /// The set-points to send, rad.
    pub setpoints_rad: Vec<f64>,
    /// Number of samples that differ from the requested ones.
    pub clipped: usize,
}

impl SafetyLimits {
    /// Checks the limits are finite, `min_angle_rad < max_angle_rad` and `max_rate_rad_s > 0`.
    pub fn validate(&self) -> Result<(), ServoError> {
        finite("min_angle_rad", self.min_angle_rad)?;
        finite("max_angle_rad", self.max_angle_rad)?;
        if self.min_angle_rad >= self.max_angle_rad {
            return Err(invalid("max_angle_rad", self.max_angle_rad, "must be above min_angle_rad"));
        }
        positive("max_rate_rad_s", self.max_rate_rad_s)
    }

    /// A clipper for set-points at `sample_rate_hz` (Hz) starting from the servo's present angle
    /// `start_rad` (rad), which must lie within the angle limits.
    pub fn clipper(&self, sample_rate_hz: f64, start_rad: f64) -> Result<SafetyClipper, ServoError> {
        self.validate()?;
        positive("sample_rate_hz", sample_rate_hz)?;
        if !(self.min_angle_rad..=self.max_angle_rad).contains(&start_rad) {
            return Err(invalid("start_rad", start_rad, "must lie within min_angle_rad..=max_angle_rad"));
        }
        Ok(SafetyClipper {
            limits: *self,
            max_step_rad: self.max_rate_rad_s / sample_rate_hz,
            last_rad: start_rad,
            clipped: 0,
            skipped: 0,
        })
    }

    /// Clips a whole sequence sampled at `sample_rate_hz` (Hz), starting from `start_rad` (rad).
    pub fn clip(&self, setpoints_rad: &[f64], sample_rate_hz: f64, start_rad: f64) -> Result<ClipReport, ServoError> {
        let mut clipper = self.clipper(sample_rate_hz, start_rad)?;
        let setpoints_rad = setpoints_rad.iter().map(|&target| clipper.clip(target).value).collect();
        Ok(ClipReport { setpoints_rad, clipped: clipper.clipped_count() })
    }
}

/// Applies [`SafetyLimits`] one set-point at a time: first the angle limits, then the largest
/// change per sample from the previous output. Outputs never leave the angle limits.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyClipper {
    limits: SafetyLimits,
    max_step_rad: f64,
    last_rad: f64,
    clipped: usize,
    /// Sample periods passed without a set-point since the last one.
    skipped: u64,
}

impl SafetyClipper {
    /// The set-point to send for `target_rad` (rad). A non-finite target repeats the previous
    /// output. Every changed sample counts as clipped. The largest change is one sample's
    /// worth for every period since the previous output (see [`SafetyClipper::skip`]).
    pub fn clip(&mut self, target_rad: f64) -> Clipped<f64> {
        let max_step = self.max_step_rad * (1 + self.skipped) as f64;
        self.skipped = 0;
        let value = if target_rad.is_finite() {
            let bounded = target_rad.max(self.limits.min_angle_rad).min(self.limits.max_angle_rad);
            let change = bounded - self.last_rad;
            if change.abs() <= max_step {
                bounded
            } else {
                self.last_rad + max_step.copysign(change)
            }
        } else {
            self.last_rad
        };
        let clipped = value != target_rad;
        if clipped {
            self.clipped += 1;
        }
        self.last_rad = value;
        Clipped { value, clipped }
    }

    /// A sample period passes without a set-point (a stale sample skipped): the rate limit
    /// allows the next one to move that much farther, so it does not lag the schedule.
    pub fn skip(&mut self) {
        self.skipped += 1;
    }

    /// Samples clipped so far.
    pub fn clipped_count(&self) -> usize {
        self.clipped
    }

    /// The last set-point output (the start angle before the first), rad.
    pub fn last_rad(&self) -> f64 {
        self.last_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{PI, TAU};

    fn schedule(frequencies: &[f64], rate: f64) -> HipSchedule {
        HipSchedule::new(0.1, 0.3, PI, frequencies, rate).unwrap()
    }

    #[test]
    fn a_skipped_period_widens_the_next_step() {
        // 10 rad/s at 100 Hz: 0.1 rad per sample period.
        let limits = SafetyLimits { min_angle_rad: -1.0, max_angle_rad: 1.0, max_rate_rad_s: 10.0 };
        let mut c = limits.clipper(100.0, 0.0).unwrap();
        assert_eq!(c.clip(0.25).value, 0.1);
        c.skip();
        c.skip();
        // Three periods since 0.1: up to 0.4 is within the rate.
        let next = c.clip(0.35);
        assert_eq!((next.value, next.clipped), (0.35, false));
        // The allowance is used up: one period again.
        assert!((c.clip(0.9).value - 0.45).abs() < 1e-12);
    }

    #[test]
    fn switches_frequency_at_the_right_sample() {
        // 2 Hz then 4 Hz at 100 Hz: cycle 0 is samples 0..50, cycle 1 samples 50..75.
        let s = schedule(&[2.0, 4.0], 100.0);
        let samples: Vec<Setpoint> = s.samples().collect();
        assert_eq!(samples.len(), 75);
        assert!(samples[..50].iter().all(|p| p.cycle == 0));
        assert!(samples[50..].iter().all(|p| p.cycle == 1));
        assert_eq!(s.sample(75), None);
        // At each cycle start the phase is φ0 = π: θd = B, θ̇d = −A·2π·ω.
        for (n, omega) in [(0, 2.0), (50, 4.0)] {
            let p = s.sample(n).unwrap();
            assert!((p.angle_rad - 0.1).abs() < 1e-12);
            assert!((p.rate_rad_s + 0.3 * TAU * omega).abs() < 1e-9);
        }
        assert_eq!(s.duration_s(), 0.75);
        assert_eq!(s.cycle_start_s(1), Some(0.5));
        assert_eq!(s.cycle_start_s(2), None);
    }

    #[test]
    fn rounding_in_cycle_sums_does_not_move_a_switch() {
        // Ten cycles of 1/3 s: t_k is a rounded sum, yet sample 100·k must open cycle k.
        let s = schedule(&[3.0; 10], 300.0);
        for k in 1..10u64 {
            assert_eq!(s.sample(100 * k).unwrap().cycle, k as usize);
            assert_eq!(s.sample(100 * k - 1).unwrap().cycle, k as usize - 1);
        }
        assert_eq!(s.samples().count(), 1000);
    }

    #[test]
    fn target_is_continuous_across_cycle_boundaries() {
        // Frequencies whose boundaries fall between samples; the largest step between samples
        // must stay below the largest rate times dt.
        let frequencies = [1.7, 2.9, 1.5, 3.4, 2.2];
        let rate = 250.0;
        let s = schedule(&frequencies, rate);
        let max_rate = 0.3 * TAU * 3.4;
        let samples: Vec<Setpoint> = s.samples().collect();
        for pair in samples.windows(2) {
            assert!((pair[1].angle_rad - pair[0].angle_rad).abs() <= max_rate / rate);
        }
        // The rate is the derivative of the angle (central difference away from boundaries).
        for w in samples.windows(3).filter(|w| w[0].cycle == w[2].cycle) {
            let slope = (w[2].angle_rad - w[0].angle_rad) * rate / 2.0;
            assert!((slope - w[1].rate_rad_s).abs() < 1e-2 * max_rate);
        }
        assert_eq!(samples.last().unwrap().cycle, frequencies.len() - 1);
    }

    #[test]
    fn samples_are_the_simulated_servos_target_bit_for_bit() {
        use hopper_core::dynamics::{Drive, Model};
        // What the real servo is sent is what the simulated one (no delay) tracks at that time.
        let m = Model::new(&hopper_core::RobotParams::default());
        let frequencies = [2.7, 1.9, 3.3];
        let s = HipSchedule::new(m.offset, m.amplitude, m.phase, &frequencies, 200.0).unwrap();
        for p in s.samples() {
            let drive = Drive { omega_hz: frequencies[p.cycle], t_start: s.cycle_start_s(p.cycle).unwrap() };
            assert_eq!(drive.target(&m, p.time_s), (p.angle_rad, p.rate_rad_s), "sample {}", p.sample);
        }
    }

    #[test]
    fn invalid_inputs_name_the_value() {
        let err = |r: Result<HipSchedule, ServoError>| r.unwrap_err().to_string();
        assert_eq!(
            err(HipSchedule::new(0.0, 0.1, 0.0, &[2.0], 0.0)),
            "sample_rate_hz = 0: must be positive and finite"
        );
        assert_eq!(
            err(HipSchedule::new(0.0, 0.1, 0.0, &[2.0, f64::INFINITY], 100.0)),
            "frequencies_hz[1] = inf: must be positive and finite"
        );
        assert_eq!(
            err(HipSchedule::new(0.0, 0.1, 0.0, &[2.0, -1.0], 100.0)),
            "frequencies_hz[1] = -1: must be positive and finite"
        );
        assert_eq!(
            err(HipSchedule::new(0.0, 0.1, 0.0, &[], 100.0)),
            "frequencies_hz.len() = 0: a policy needs at least one cycle"
        );
        assert_eq!(err(HipSchedule::new(f64::NAN, 0.1, 0.0, &[2.0], 100.0)), "offset_rad = NaN: must be finite");
    }

    fn limits() -> SafetyLimits {
        SafetyLimits { min_angle_rad: -0.5, max_angle_rad: 0.5, max_rate_rad_s: 10.0 }
    }

    #[test]
    fn clipper_limits_angle_and_rate_and_counts() {
        // 100 Hz: at most 0.1 rad per sample.
        let report = limits().clip(&[0.05, 0.3, 0.35, 0.9, f64::NAN, -0.2], 100.0, 0.0).unwrap();
        let expected = [0.05, 0.15, 0.25, 0.35, 0.35, 0.25];
        for (got, want) in report.setpoints_rad.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{:?}", report.setpoints_rad);
        }
        assert_eq!(report.clipped, 5);
        let mut clipper = limits().clipper(100.0, 0.45).unwrap();
        assert_eq!(clipper.clip(0.49), Clipped { value: 0.49, clipped: false });
        assert_eq!(clipper.clip(0.6), Clipped { value: 0.5, clipped: true });
        assert_eq!(clipper.last_rad(), 0.5);
        assert_eq!(clipper.clipped_count(), 1);
    }

    #[test]
    fn clipper_rejects_bad_limits_and_start() {
        let msg = |r: Result<SafetyClipper, ServoError>| r.unwrap_err().to_string();
        assert_eq!(msg(limits().clipper(100.0, 0.7)), "start_rad = 0.7: must lie within min_angle_rad..=max_angle_rad");
        assert_eq!(msg(limits().clipper(-1.0, 0.0)), "sample_rate_hz = -1: must be positive and finite");
        let flat = SafetyLimits { max_angle_rad: -0.5, ..limits() };
        assert_eq!(msg(flat.clipper(100.0, -0.5)), "max_angle_rad = -0.5: must be above min_angle_rad");
        let still = SafetyLimits { max_rate_rad_s: 0.0, ..limits() };
        assert_eq!(msg(still.clipper(100.0, 0.0)), "max_rate_rad_s = 0: must be positive and finite");
    }

    proptest! {
        #[test]
        fn clipped_output_always_within_limits(
            targets in prop::collection::vec(prop_oneof![
                -2.0f64..2.0, Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY)
            ], 0..200),
            start in -0.5f64..=0.5,
            rate in 1.0f64..2000.0,
        ) {
            let report = limits().clip(&targets, rate, start).unwrap();
            let mut last = start;
            for (&out, &target) in report.setpoints_rad.iter().zip(&targets) {
                prop_assert!((-0.5..=0.5).contains(&out));
                prop_assert!((out - last).abs() <= 10.0 / rate * (1.0 + 1e-12));
                if target.is_finite() && (-0.5..=0.5).contains(&target) && (target - last).abs() <= 10.0 / rate {
                    prop_assert_eq!(out, target);
                }
                last = out;
            }
            let changed = report.setpoints_rad.iter().zip(&targets).filter(|(o, t)| o != t).count();
            prop_assert_eq!(report.clipped, changed);
        }
    }
}
