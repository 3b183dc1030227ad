//! The streaming loop: eq. 5 sampled at a fixed rate, sent on absolute deadlines, logged sample by
//! sample, and the servo made safe however the run ends.
//!
//! Sample n is due at `t0 + n / rate`. The loop sleeps until shortly before the deadline, spins
//! the rest, sends, and only then reads back the position, so a slow reply delays the next
//! sample's send but never shifts the deadlines: a late sample is followed by on-time ones. A
//! sample whose successor is already due when its turn comes is skipped (and counted), so a stall
//! of the host never turns into a burst of stale set-points.

use std::time::{Duration, Instant};

use crate::driver::Driver;
use crate::link::Link;
use crate::schedule::{HipSchedule, SafetyLimits};
use crate::{Fault, Stop};

/// The loop sleeps until this long before a deadline, then spins (OS sleeps overshoot).
const SPIN: Duration = Duration::from_micros(300);
/// Interval between checks for Ctrl-C while time is to spare.
pub const CHECK_EVERY: Duration = Duration::from_millis(10);
/// A check is made only with at least this long left before the next deadline (the Python
/// binding's takes the GIL, which another Python thread may hold for a few ms)...
const CHECK_MARGIN: Duration = Duration::from_millis(1);
/// ...unless the last check is this old: Ctrl-C is always seen within about this long.
pub const CHECK_AT_LEAST: Duration = Duration::from_millis(50);

/// What to play.
pub struct Plan {
    /// The hip target θd(t) of MODEL.md §3, sampled at the streaming rate.
    pub schedule: HipSchedule,
    /// Limits every set-point passes before it is sent.
    pub limits: SafetyLimits,
    /// Streaming rate, Hz (the schedule's sample rate).
    pub rate_hz: f64,
}

/// Every sample sent, one entry per sample in each vector.
#[derive(Debug, Default, Clone)]
pub struct Trace {
    /// Sample index n.
    pub sample: Vec<i64>,
    /// Scheduled time n / rate since the first sample, s.
    pub t: Vec<f64>,
    /// θd of eq. 5 before any clipping, rad.
    pub requested: Vec<f64>,
    /// Hip angle of the raw value actually sent, rad.
    pub target: Vec<f64>,
    /// Raw value sent (Dynamixel position units, Maestro quarter-µs).
    pub target_raw: Vec<i64>,
    /// Hip angle read back after the send, rad (NaN when not read).
    pub measured: Vec<f64>,
    /// Raw value read back (NaN when not read).
    pub measured_raw: Vec<f64>,
    /// How far past its deadline the send began, s.
    pub late: Vec<f64>,
    /// Motor cycle k of the sample (index into the policy).
    pub cycle: Vec<i64>,
    /// Whether the safety limits or the calibration's raw limits changed the set-point.
    pub clipped: Vec<bool>,
}

/// Where the run started from.
#[derive(Debug, Clone, Copy)]
pub enum StartFrom {
    /// The position read from the servo.
    Measured,
    /// The pose the servo rests in between runs (Maestro's neutral pulse).
    Rest,
    /// Nothing known (dry run): the first target is taken as the present pose.
    FirstTarget,
}

impl StartFrom {
    /// Lower-case words for the log.
    pub fn as_str(self) -> &'static str {
        match self {
            StartFrom::Measured => "measured",
            StartFrom::Rest => "rest pose",
            StartFrom::FirstTarget => "first target",
        }
    }
}

/// Everything a run produced, including how it ended; `E` is the error of the caller's check.
pub struct Outcome<E> {
    /// The samples sent before the run ended.
    pub trace: Trace,
    /// Angle the rate limit starts from, rad (inside the angle limits).
    pub start_rad: f64,
    /// Where `start_rad` came from.
    pub start_from: StartFrom,
    /// Samples whose set-point was clipped.
    pub clipped: usize,
    /// Samples skipped because the next one was already due.
    pub skipped: usize,
    /// Ok, or what ended the run (a fault with a note if making the servo safe failed too).
    pub result: Result<(), Stop<E>>,
    /// Why making the servo safe failed, if it did (also part of the fault's message).
    pub release_error: Option<String>,
}

/// Calls the caller's check (Ctrl-C) between samples, when it cannot delay a send.
struct Interrupts<'a, E> {
    check: &'a mut dyn FnMut() -> Result<(), E>,
    last: Instant,
}

impl<E> Interrupts<'_, E> {
    /// Checks now, whatever the time.
    fn now(&mut self) -> Result<(), Stop<E>> {
        self.last = Instant::now();
        (self.check)().map_err(Stop::Interrupted)
    }

    /// Checks if the last check is at least `every` old and `deadline` leaves time to spare, or
    /// if the last check is older than [`CHECK_AT_LEAST`].
    fn poll(&mut self, deadline: Instant, every: Duration) -> Result<(), Stop<E>> {
        let now = Instant::now();
        let since = now - self.last;
        let spare = deadline.saturating_duration_since(now) >= CHECK_MARGIN;
        if (spare && since >= every) || since >= CHECK_AT_LEAST {
            self.now()
        } else {
            Ok(())
        }
    }

    /// Waits until `deadline`: sleeps, then spins the last [`SPIN`], checking every
    /// [`CHECK_EVERY`] while time is to spare.
    fn wait_until(&mut self, deadline: Instant) -> Result<(), Stop<E>> {
        loop {
            self.poll(deadline, CHECK_EVERY)?;
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            let left = deadline - now;
            if left > SPIN {
                std::thread::sleep((left - SPIN).min(CHECK_EVERY));
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Plays `plan` through `driver` over `link`; `check` is called between samples (every sample
/// when time is to spare, every [`CHECK_EVERY`] during long waits, and at least every
/// [`CHECK_AT_LEAST`]), and an error from it ends the run as [`Stop::Interrupted`].
///
/// Before the first sample the present position is read where possible (it is where the rate
/// limit starts) and the servo is enabled. Whatever happens, `driver.release` is then called.
pub fn play<E>(
    link: &mut dyn Link,
    driver: &mut dyn Driver,
    plan: &Plan,
    check: &mut dyn FnMut() -> Result<(), E>,
) -> Outcome<E> {
    let mut outcome = Outcome {
        trace: Trace::default(),
        start_rad: f64::NAN,
        start_from: StartFrom::FirstTarget,
        clipped: 0,
        skipped: 0,
        result: Ok(()),
        release_error: None,
    };
    let mut result = stream(link, driver, plan, check, &mut outcome);
    if let Err(e) = driver.release(link) {
        let why = format!("making the servo safe failed too: {}", e.message());
        outcome.release_error = Some(why.clone());
        result = match result {
            Ok(()) => Err(e.into()),
            Err(stop) => Err(stop.note(&why)),
        };
    } else if result.is_ok() {
        result = driver.final_check(link).map_err(Stop::Fault);
    }
    if let Err(e) = link.flush() {
        if result.is_ok() {
            result = Err(e.into());
        }
    }
    outcome.result = result;
    outcome
}

fn stream<E>(
    link: &mut dyn Link,
    driver: &mut dyn Driver,
    plan: &Plan,
    check: &mut dyn FnMut() -> Result<(), E>,
    outcome: &mut Outcome<E>,
) -> Result<(), Stop<E>> {
    let limits = plan.limits;
    let clamp = |angle: f64| angle.clamp(limits.min_angle_rad, limits.max_angle_rad);
    let first = plan.schedule.sample(0).ok_or_else(|| Fault::Config("the policy has no samples".to_string()))?;
    let (start, from) = match (driver.read_position(link)?, driver.rest_angle()) {
        (Some(reading), _) => (reading.angle_rad, StartFrom::Measured),
        (None, Some(rest)) => (rest, StartFrom::Rest),
        (None, None) => (first.angle_rad, StartFrom::FirstTarget),
    };
    outcome.start_rad = clamp(start);
    outcome.start_from = from;
    let mut clipper = limits.clipper(plan.rate_hz, outcome.start_rad).map_err(|e| Fault::Config(e.to_string()))?;
    driver.enable(link)?;
    let mut interrupts = Interrupts { check, last: Instant::now() };
    interrupts.now()?;

    let t0 = Instant::now();
    let due = |time_s: f64| t0 + Duration::from_secs_f64(time_s);
    let trace = &mut outcome.trace;
    for setpoint in plan.schedule.samples() {
        let deadline = due(setpoint.time_s);
        interrupts.poll(deadline, Duration::ZERO)?;
        interrupts.wait_until(deadline)?;
        if let Some(next) = plan.schedule.sample(setpoint.sample + 1) {
            if Instant::now() >= due(next.time_s) {
                outcome.skipped += 1;
                clipper.skip();
                continue;
            }
        }
        let safe = clipper.clip(setpoint.angle_rad);
        let command = driver.prepare(safe.value)?;
        let late = Instant::now().saturating_duration_since(deadline).as_secs_f64();
        driver.send(link, &command)?;
        let reading = driver.measure(link)?;

        let clipped = safe.clipped || command.clipped;
        outcome.clipped += usize::from(clipped);
        trace.sample.push(setpoint.sample as i64);
        trace.t.push(setpoint.time_s);
        trace.requested.push(setpoint.angle_rad);
        trace.target.push(command.angle_rad);
        trace.target_raw.push(command.raw);
        trace.measured.push(reading.map_or(f64::NAN, |r| r.angle_rad));
        trace.measured_raw.push(reading.map_or(f64::NAN, |r| r.raw as f64));
        trace.late.push(late);
        trace.cycle.push(setpoint.cycle as i64);
        trace.clipped.push(clipped);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::dynamixel::Dynamixel;
    use crate::driver::maestro::Maestro;
    use crate::driver::Patience;
    use crate::dynamixel::{DynamixelCalibration, PacketDecoder};
    use crate::maestro::MaestroCalibration;
    use std::f64::consts::PI;

    /// Records what is sent, and when it was handed over; answers nothing.
    #[derive(Default)]
    struct Recorder {
        sent: Vec<(Instant, Vec<u8>)>,
        fail_after: Option<usize>,
        /// The first goal's send takes this long (a host stall at the worst moment).
        stall_first_goal: Duration,
    }

    impl Link for Recorder {
        fn name(&self) -> &str {
            "recorder"
        }
        fn send(&mut self, bytes: &[u8]) -> Result<(), Fault> {
            if self.fail_after.is_some_and(|n| self.sent.len() >= n) {
                return Err(Fault::Port("recorder: unplugged".to_string()));
            }
            if self.sent.len() == 1 {
                std::thread::sleep(self.stall_first_goal);
            }
            self.sent.push((Instant::now(), bytes.to_vec()));
            Ok(())
        }
        fn receive(&mut self, _: &mut [u8], _: Instant) -> Result<usize, Fault> {
            Ok(0)
        }
        fn discard_input(&mut self) -> Result<(), Fault> {
            Ok(())
        }
        fn answers(&self) -> bool {
            false
        }
        fn flush(&mut self) -> Result<(), Fault> {
            Ok(())
        }
    }

    fn patience() -> Patience {
        Patience { timeout: Duration::from_millis(10), retries: 1 }
    }

    fn plan(frequencies: &[f64], rate_hz: f64, max_rate_rad_s: f64) -> Plan {
        Plan {
            schedule: HipSchedule::new(0.7, 0.6, PI, frequencies, rate_hz).unwrap(),
            limits: SafetyLimits { min_angle_rad: 0.0, max_angle_rad: 1.4, max_rate_rad_s },
            rate_hz,
        }
    }

    /// Goal positions of the WRITE Goal Position packets sent, and the torque writes.
    fn decode(sent: &[(Instant, Vec<u8>)]) -> (Vec<i32>, Vec<u8>) {
        let mut decoder = PacketDecoder::new();
        let (mut goals, mut torque) = (vec![], vec![]);
        for (_, bytes) in sent {
            for packet in decoder.feed(bytes) {
                let p = packet.unwrap();
                match u16::from_le_bytes([p.params[0], p.params[1]]) {
                    116 => goals.push(i32::from_le_bytes(p.params[2..6].try_into().unwrap())),
                    64 => torque.push(p.params[2]),
                    other => panic!("write to {other}"),
                }
            }
        }
        (goals, torque)
    }

    #[test]
    fn streams_the_schedule_then_turns_torque_off() {
        // The first set-point goes out 2 ms late, as on a loaded machine: the later ones still
        // keep their own deadlines.
        let mut link = Recorder { stall_first_goal: Duration::from_millis(2), ..Recorder::default() };
        let cal = DynamixelCalibration::default();
        let mut driver = Dynamixel::new(1, cal, patience(), true, true).unwrap();
        let plan = plan(&[20.0, 40.0], 400.0, 1000.0);
        // The first check comes just before the clock of the deadlines starts.
        let mut first_check: Option<Instant> = None;
        let out = play::<&str>(&mut link, &mut driver, &plan, &mut || {
            first_check.get_or_insert_with(Instant::now);
            Ok(())
        });
        let before_t0 = first_check.unwrap();
        assert!(out.result.is_ok());
        let (goals, torque) = decode(&link.sent);
        assert_eq!(torque, vec![1, 0]);
        // A loaded test machine may make the loop skip a stale sample: it is counted, not sent.
        assert_eq!(goals.len(), out.trace.sample.len());
        assert_eq!(goals.len() + out.skipped, 30);
        for (&n, goal) in out.trace.sample.iter().zip(&goals) {
            let want = cal.angle_to_position(plan.schedule.sample(n as u64).unwrap().angle_rad).unwrap().value;
            assert_eq!(*goal, want, "sample {n}");
        }
        for (&n, &k) in out.trace.sample.iter().zip(&out.trace.cycle) {
            assert_eq!(k, i64::from(n >= 20), "sample {n}");
        }
        assert!(out.trace.measured.iter().all(|m| m.is_nan()));
        assert_eq!(out.clipped, 0);
        // Absolute deadlines: no send precedes its own deadline (n / 400 s after the clock's
        // start, which is after the first check), however late an earlier send was.
        for (i, &n) in out.trace.sample.iter().enumerate() {
            let sent = link.sent[1 + i].0;
            assert!(sent >= before_t0 + Duration::from_secs_f64(n as f64 / 400.0), "sample {n} sent early");
        }
    }

    #[test]
    fn rate_limit_and_angle_limits_clip_and_count() {
        let mut link = Recorder::default();
        let mut driver = Maestro::new(
            0,
            MaestroCalibration {
                angle_deg_a: 0.0,
                pulse_us_a: 1000.0,
                angle_deg_b: 90.0,
                pulse_us_b: 2000.0,
                ..MaestroCalibration::default()
            },
            patience(),
            false,
        )
        .unwrap();
        // Starts from the neutral pulse (45°); the first target is 0.7 rad ≈ 40°.
        let plan = plan(&[50.0], 1000.0, 1.0);
        let out = play::<&str>(&mut link, &mut driver, &plan, &mut || Ok(()));
        assert!(out.result.is_ok());
        assert!(matches!(out.start_from, StartFrom::Rest));
        assert_eq!(out.clipped, out.trace.sample.len());
        assert_eq!(out.clipped + out.skipped, 20);
        // One rate-limited step (1e-3 rad) per period between two sends, however many periods a
        // loaded machine skipped, plus one step of the pulse's quantisation.
        let sends: Vec<(i64, f64)> = out.trace.sample.iter().copied().zip(out.trace.target.iter().copied()).collect();
        for pair in sends.windows(2) {
            let periods = (pair[1].0 - pair[0].0) as f64;
            assert!((pair[1].1 - pair[0].1).abs() <= periods * 1e-3 + 1e-3, "{pair:?}");
        }
        // Neutral pulse last: 1500 µs = 6000 quarter-µs.
        assert_eq!(link.sent.last().unwrap().1, vec![0x84, 0, 0x70, 0x2E]);
    }

    #[test]
    fn a_fault_mid_stream_still_releases_and_keeps_the_samples() {
        let mut link = Recorder { fail_after: Some(5), ..Recorder::default() };
        let mut driver = Dynamixel::new(1, DynamixelCalibration::default(), patience(), true, true).unwrap();
        let out = play::<&str>(&mut link, &mut driver, &plan(&[5.0], 200.0, 100.0), &mut || Ok(()));
        let err = out.result.unwrap_err();
        assert!(err.message().contains("unplugged"), "{}", err.message());
        assert!(err.message().contains("making the servo safe failed too"));
        assert_eq!(out.trace.t.len(), 4);
    }

    #[test]
    fn a_stall_skips_stale_samples_instead_of_bursting() {
        let mut link = Recorder::default();
        let mut driver = Dynamixel::new(1, DynamixelCalibration::default(), patience(), true, true).unwrap();
        // The 5th check (just after sample 2 is sent at 4 ms) stalls for 11 ms: samples 3..=6
        // (due at 6..=12 ms) are stale by the time the loop wakes at 15 ms.
        let mut calls = 0;
        let out = play::<&str>(&mut link, &mut driver, &plan(&[25.0], 500.0, 1000.0), &mut || {
            calls += 1;
            if calls == 5 {
                std::thread::sleep(Duration::from_millis(11));
            }
            Ok(())
        });
        assert!(out.result.is_ok());
        assert!(out.skipped >= 4, "{}", out.skipped);
        assert_eq!(out.trace.sample.len() + out.skipped, 20);
        let sent: Vec<Instant> = link.sent[1..link.sent.len() - 1].iter().map(|s| s.0).collect();
        assert_eq!(sent.len(), out.trace.sample.len());
        assert_eq!(*out.trace.sample.last().unwrap(), 19);
    }

    #[test]
    fn a_stall_does_not_make_the_rate_limit_lag_the_schedule() {
        let mut link = Recorder::default();
        let mut driver = Dynamixel::new(1, DynamixelCalibration::default(), patience(), true, true).unwrap();
        // 25 Hz at 500 Hz moves at most A·2π·25/500 = 0.19 rad a sample; the limit allows 0.2.
        // After an 11 ms stall the next sample is five periods on: it must not be clipped.
        let mut calls = 0;
        let plan = plan(&[25.0], 500.0, 100.0);
        let out = play::<&str>(&mut link, &mut driver, &plan, &mut || {
            calls += 1;
            if calls == 5 {
                std::thread::sleep(Duration::from_millis(11));
            }
            Ok(())
        });
        assert!(out.result.is_ok());
        assert!(out.skipped >= 4, "{}", out.skipped);
        assert_eq!(out.clipped, 0, "set-points clipped after the stall");
        for (&n, &target) in out.trace.sample.iter().zip(&out.trace.target) {
            let want = plan.schedule.sample(n as u64).unwrap().angle_rad;
            assert!((target - want).abs() < 0.002, "sample {n}: sent {target}, scheduled {want}");
        }
    }

    #[test]
    fn check_failure_stops_the_run() {
        let mut link = Recorder::default();
        let mut driver = Dynamixel::new(1, DynamixelCalibration::default(), patience(), true, true).unwrap();
        let mut calls = 0;
        let out = play::<&str>(&mut link, &mut driver, &plan(&[1.0], 100.0, 100.0), &mut || {
            calls += 1;
            if calls > 10 {
                Err("stop")
            } else {
                Ok(())
            }
        });
        assert!(matches!(out.result, Err(Stop::Interrupted("stop"))));
        // Stopped early (a check comes at least every 50 ms, however loaded the machine).
        assert!(out.trace.t.len() + out.skipped < 100, "{}", out.trace.t.len());
        let (_, torque) = decode(&link.sent);
        assert_eq!(torque, vec![1, 0]);
    }
}
