//! The Pololu Maestro driver ([`Maestro`]) and its registration ([`PROTOCOL`]).

use std::time::Instant;

use super::{config, give_up, Driver, Miss, Patience, Prepared, Reading};
use crate::link::Link;
use crate::maestro::{self, MaestroCalibration, Query, Reply, ReplyDecoder};
use crate::protocol::{calibration, DriverSettings, Protocol};
use crate::Fault;

/// Pololu Maestro compact protocol: 115200 baud by default (its USB command port ignores the
/// rate), the channel as its address, and read-back off by default since Get Position reports
/// the pulse it outputs, not a measured angle.
pub const PROTOCOL: Protocol = Protocol {
    name: "maestro",
    default_baud: 115_200,
    read_back: false,
    address: "channel",
    open: |s: &DriverSettings<'_>| {
        let cal: MaestroCalibration = calibration("maestro", s.calibration_json)?;
        Ok(Box::new(Maestro::new(s.address, cal, s.patience, s.read_back)?))
    },
};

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
