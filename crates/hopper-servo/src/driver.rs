//! Protocol drivers: what to send for each step of a run and how to wait for the answers, on top
//! of the sans-I/O codecs [`crate::dynamixel`] and [`crate::maestro`].
//!
//! Every wait is bounded by the configured reply timeout, and a reply that is late, damaged or
//! malformed is asked for again up to the configured number of retries before the driver fails.

use std::time::{Duration, Instant};

use crate::dynamixel::{self, DynamixelCalibration, StatusError, StatusPacket};
use crate::link::Link;
use crate::maestro::{self, MaestroCalibration, Query, Reply, ReplyDecoder};
use crate::{Fault, ServoError};

/// How long to wait for a reply and how often to ask again.
#[derive(Debug, Clone, Copy)]
pub struct Patience {
    /// Longest wait for one reply.
    pub timeout: Duration,
    /// Extra attempts after a late, damaged or malformed reply.
    pub retries: u32,
}

/// A position read from the servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Raw value: Dynamixel position units, or Maestro quarter-µs.
    pub raw: i64,
    /// The hip angle θ1 it stands for, rad.
    pub angle_rad: f64,
}

/// A set-point ready to send.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// The exact bytes of the command.
    pub bytes: Vec<u8>,
    /// Raw value sent: Dynamixel position units, or Maestro quarter-µs.
    pub raw: i64,
    /// Hip angle θ1 of the raw value, after rounding, rad.
    pub angle_rad: f64,
    /// True when the calibration's raw limits changed the value.
    pub clipped: bool,
}

/// One servo protocol, driven over a [`Link`].
pub trait Driver: Send {
    /// Words for messages, e.g. `Dynamixel id 1`.
    fn describe(&self) -> String;

    /// Checks that the servo answers (nothing to do when the link never answers).
    fn connect(&mut self, link: &mut dyn Link) -> Result<(), Fault>;

    /// The servo's present position; `None` when the link or protocol cannot tell.
    fn read_position(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault>;

    /// Hip angle of the pose the servo is left in after a run, if it has one (Maestro's neutral
    /// pulse), rad.
    fn rest_angle(&self) -> Option<f64>;

    /// Powers the servo for a run (Dynamixel: Torque Enable on).
    fn enable(&mut self, link: &mut dyn Link) -> Result<(), Fault>;

    /// The command for hip angle `theta1_rad` (rad), clipped to the calibration's raw limits.
    fn prepare(&self, theta1_rad: f64) -> Result<Prepared, Fault>;

    /// Sends a prepared command and, where the protocol acknowledges it, checks the answer.
    fn send(&mut self, link: &mut dyn Link, command: &Prepared) -> Result<(), Fault>;

    /// The position after a command when read-back is on; `None` otherwise.
    fn measure(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault>;

    /// Makes the servo safe: Dynamixel torque off, Maestro neutral pulse. Sends even when the
    /// servo last reported an error; fails only if the command could not be sent or confirmed.
    fn release(&mut self, link: &mut dyn Link) -> Result<(), Fault>;

    /// Checks for errors the servo accumulated during a run (Maestro's error register).
    fn final_check(&mut self, _link: &mut dyn Link) -> Result<(), Fault> {
        Ok(())
    }

    /// Requests sent again so far after a late, damaged or malformed reply.
    fn retries_used(&self) -> u64;
}

fn config(e: ServoError) -> Fault {
    Fault::Config(e.to_string())
}

/// Why one attempt at a request failed.
enum Miss {
    Timeout,
    Bad(String),
}

fn give_up(who: &str, what: &str, attempts: u32, patience: Patience, miss: Miss) -> Fault {
    match miss {
        Miss::Timeout => Fault::Timeout(format!(
            "{who}: no reply to {what} within {:.0} ms ({attempts} attempt{})",
            patience.timeout.as_secs_f64() * 1e3,
            if attempts == 1 { "" } else { "s" }
        )),
        Miss::Bad(why) => Fault::Protocol(format!(
            "{who}: no valid reply to {what} in {attempts} attempt{}; last: {why}",
            if attempts == 1 { "" } else { "s" }
        )),
    }
}

/// Dynamixel Protocol 2.0 servo, position control mode, Goal Position per sample.
pub struct Dynamixel {
    id: u8,
    calibration: DynamixelCalibration,
    patience: Patience,
    /// Whether WRITE instructions are answered (Status Return Level 2, the factory setting).
    acks: bool,
    read_back: bool,
    retries_used: u64,
}

impl Dynamixel {
    /// A driver for servo `id` (0..=252) with a validated calibration.
    pub fn new(
        id: u8,
        calibration: DynamixelCalibration,
        patience: Patience,
        acks: bool,
        read_back: bool,
    ) -> Result<Self, Fault> {
        calibration.validate().map_err(config)?;
        // READ refuses the broadcast id and ids above 252: check once, here.
        dynamixel::read_present_position(id).map_err(config)?;
        Ok(Self { id, calibration, patience, acks, read_back, retries_used: 0 })
    }

    /// Sends `request` and waits for this servo's status packet, parsed by `parse`.
    ///
    /// `strict`: a status reporting an error fails the request (a CRC error on the servo's side is
    /// asked again); otherwise any status from this id is accepted.
    fn transact<T>(
        &mut self,
        link: &mut dyn Link,
        request: &[u8],
        what: &str,
        strict: bool,
        parse: impl Fn(&StatusPacket) -> Result<T, ServoError>,
    ) -> Result<T, Fault> {
        let attempts = self.patience.retries + 1;
        let mut miss = Miss::Timeout;
        for attempt in 0..attempts {
            if attempt > 0 {
                self.retries_used += 1;
                link.discard_input()?;
            }
            link.send(request)?;
            let mut decoder = dynamixel::StatusDecoder::new();
            let deadline = Instant::now() + self.patience.timeout;
            let mut buf = [0u8; 256];
            miss = 'wait: loop {
                let n = link.receive(&mut buf, deadline)?;
                if n == 0 {
                    break 'wait Miss::Timeout;
                }
                for event in decoder.feed(&buf[..n]) {
                    match event {
                        Ok(status) if status.id != self.id => {
                            break 'wait Miss::Bad(format!("status from id {}", status.id));
                        }
                        Ok(status) if strict && status.error == Some(StatusError::CrcError) => {
                            break 'wait Miss::Bad("the servo saw a CRC error".to_string());
                        }
                        Ok(status) => {
                            let status =
                                if strict { status.check().map_err(|e| Fault::Device(e.to_string()))? } else { status };
                            match parse(&status) {
                                Ok(value) => return Ok(value),
                                Err(e) => break 'wait Miss::Bad(e.to_string()),
                            }
                        }
                        // Our own instruction echoed by a half-duplex adapter: not an answer.
                        Err(ServoError::NotStatus { .. }) => {}
                        Err(e) => break 'wait Miss::Bad(e.to_string()),
                    }
                }
            };
        }
        Err(give_up(&self.describe(), what, attempts, self.patience, miss))
    }

    fn write_acked(&mut self, link: &mut dyn Link, request: &[u8], what: &str, strict: bool) -> Result<(), Fault> {
        if self.acks && link.answers() {
            self.transact(link, request, what, strict, |_| Ok(()))
        } else {
            link.send(request)
        }
    }
}

impl Driver for Dynamixel {
    fn describe(&self) -> String {
        format!("Dynamixel id {}", self.id)
    }

    fn connect(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        if !link.answers() {
            return Ok(());
        }
        let request = dynamixel::ping(self.id).map_err(config)?;
        self.transact(link, &request, "PING", true, |s| s.as_ping()).map(|_| ()).map_err(|e| match e {
            Fault::Timeout(_) => e.note("check the servo id, its baud rate (factory setting 57600), power and wiring"),
            other => other,
        })
    }

    fn read_position(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault> {
        if !link.answers() {
            return Ok(None);
        }
        let request = dynamixel::read_present_position(self.id).map_err(config)?;
        let raw = self.transact(link, &request, "READ Present Position", true, |s| s.as_i32())?;
        Ok(Some(Reading { raw: raw.into(), angle_rad: self.calibration.position_to_angle(raw) }))
    }

    fn rest_angle(&self) -> Option<f64> {
        None
    }

    fn enable(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        let request = dynamixel::write_torque_enable(self.id, true).map_err(config)?;
        self.write_acked(link, &request, "WRITE Torque Enable = 1", true)
    }

    fn prepare(&self, theta1_rad: f64) -> Result<Prepared, Fault> {
        let position = self.calibration.angle_to_position(theta1_rad).map_err(config)?;
        Ok(Prepared {
            bytes: dynamixel::write_goal_position(self.id, position.value).map_err(config)?,
            raw: position.value.into(),
            angle_rad: self.calibration.position_to_angle(position.value),
            clipped: position.clipped,
        })
    }

    fn send(&mut self, link: &mut dyn Link, command: &Prepared) -> Result<(), Fault> {
        self.write_acked(link, &command.bytes, "WRITE Goal Position", true)
    }

    fn measure(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault> {
        if self.read_back {
            self.read_position(link)
        } else {
            Ok(None)
        }
    }

    fn release(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        let request = dynamixel::write_torque_enable(self.id, false).map_err(config)?;
        self.write_acked(link, &request, "WRITE Torque Enable = 0", false)
    }

    fn retries_used(&self) -> u64 {
        self.retries_used
    }
}

/// Pololu Maestro channel driving a hobby servo: Set Target per sample. Its Get Position reports
/// the pulse width the Maestro outputs (after its own speed and acceleration limits), not a
/// measured shaft angle, so read-back is off by default.
pub struct Maestro {
    channel: u8,
    calibration: MaestroCalibration,
    patience: Patience,
    read_back: bool,
    retries_used: u64,
}

impl Maestro {
    /// A driver for `channel` (0..=23) with a validated calibration.
    pub fn new(
        channel: u8,
        calibration: MaestroCalibration,
        patience: Patience,
        read_back: bool,
    ) -> Result<Self, Fault> {
        calibration.validate().map_err(config)?;
        maestro::get_position(channel).map_err(config)?;
        Ok(Self { channel, calibration, patience, read_back, retries_used: 0 })
    }

    /// Sends `query` and waits for its 2-byte reply.
    fn transact(&mut self, link: &mut dyn Link, query: Query, what: &str) -> Result<Reply, Fault> {
        let attempts = self.patience.retries + 1;
        let mut miss = Miss::Timeout;
        for attempt in 0..attempts {
            if attempt > 0 {
                self.retries_used += 1;
                link.discard_input()?;
            }
            let mut decoder = ReplyDecoder::new();
            let request = decoder.query(query).map_err(config)?;
            link.send(&request)?;
            let deadline = Instant::now() + self.patience.timeout;
            let mut buf = [0u8; 16];
            miss = 'wait: loop {
                let n = link.receive(&mut buf, deadline)?;
                if n == 0 {
                    break 'wait Miss::Timeout;
                }
                let mut replies = decoder.feed(&buf[..n]).into_iter();
                match replies.next() {
                    None => {}
                    Some(Err(e)) => break 'wait Miss::Bad(e.to_string()),
                    Some(Ok(_)) if replies.next().is_some() => {
                        break 'wait Miss::Bad("bytes beyond the 2-byte reply".to_string())
                    }
                    Some(Ok(reply)) => return Ok(reply),
                }
            };
        }
        Err(give_up(&self.describe(), what, attempts, self.patience, miss))
    }

    fn errors(&mut self, link: &mut dyn Link) -> Result<maestro::MaestroErrors, Fault> {
        match self.transact(link, Query::Errors, "Get Errors")? {
            Reply::Errors(errors) => Ok(errors),
            Reply::Position { .. } => {
                Err(Fault::Protocol(format!("{}: position reply to Get Errors", self.describe())))
            }
        }
    }
}

impl Driver for Maestro {
    fn describe(&self) -> String {
        format!("Maestro channel {}", self.channel)
    }

    fn connect(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        if link.answers() {
            // Reading the register clears errors left from before (e.g. baud-rate detection).
            self.errors(link).map_err(|e| match e {
                Fault::Timeout(_) => {
                    e.note("is this the Maestro's command port, in serial mode USB Dual Port or UART?")
                }
                other => other,
            })?;
        }
        Ok(())
    }

    fn read_position(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault> {
        if !link.answers() {
            return Ok(None);
        }
        let query = Query::Position { channel: self.channel };
        match self.transact(link, query, "Get Position")? {
            // 0: the channel sends no pulses, so there is no position to report.
            Reply::Position { position_qus: 0, .. } => Ok(None),
            Reply::Position { position_qus, .. } => Ok(Some(Reading {
                raw: position_qus.into(),
                angle_rad: self.calibration.target_to_angle(position_qus),
            })),
            Reply::Errors(_) => Err(Fault::Protocol(format!("{}: error reply to Get Position", self.describe()))),
        }
    }

    fn rest_angle(&self) -> Option<f64> {
        Some(self.calibration.target_to_angle(self.calibration.neutral_target()))
    }

    fn enable(&mut self, _link: &mut dyn Link) -> Result<(), Fault> {
        Ok(())
    }

    fn prepare(&self, theta1_rad: f64) -> Result<Prepared, Fault> {
        let target = self.calibration.angle_to_target(theta1_rad).map_err(config)?;
        Ok(Prepared {
            bytes: maestro::set_target(self.channel, target.value).map_err(config)?.to_vec(),
            raw: target.value.into(),
            angle_rad: self.calibration.target_to_angle(target.value),
            clipped: target.clipped,
        })
    }

    fn send(&mut self, link: &mut dyn Link, command: &Prepared) -> Result<(), Fault> {
        link.send(&command.bytes)
    }

    fn measure(&mut self, link: &mut dyn Link) -> Result<Option<Reading>, Fault> {
        if self.read_back {
            self.read_position(link)
        } else {
            Ok(None)
        }
    }

    fn release(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        let neutral = self.calibration.neutral_target();
        let request = maestro::set_target(self.channel, neutral).map_err(config)?;
        link.send(&request)
    }

    fn final_check(&mut self, link: &mut dyn Link) -> Result<(), Fault> {
        if !link.answers() {
            return Ok(());
        }
        let errors = self.errors(link)?;
        if errors.is_empty() {
            Ok(())
        } else {
            Err(Fault::Device(format!(
                "{} reports errors: {} (register 0x{:04X})",
                self.describe(),
                errors.names().join(", "),
                errors.0
            )))
        }
    }

    fn retries_used(&self) -> u64 {
        self.retries_used
    }
}
