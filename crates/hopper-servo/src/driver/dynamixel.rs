//! The Dynamixel Protocol 2.0 driver ([`Dynamixel`]) and its registration ([`PROTOCOL`]).

use std::time::Instant;

use super::{config, give_up, Driver, Miss, Patience, Prepared, Reading};
use crate::dynamixel::{self, DynamixelCalibration, StatusError, StatusPacket};
use crate::link::Link;
use crate::protocol::{calibration, DriverSettings, Protocol};
use crate::{Fault, ServoError};

/// Dynamixel X series over Protocol 2.0: 1 Mbps by default (the factory setting is 57600; set
/// Baud Rate = 3 for 200 Hz with read-back), the servo id as its address, and read-back on by
/// default since Present Position is the measured shaft angle.
pub const PROTOCOL: Protocol = Protocol {
    name: "dynamixel",
    default_baud: 1_000_000,
    read_back: true,
    address: "servo_id",
    open: |s: &DriverSettings<'_>| {
        let cal: DynamixelCalibration = calibration("dynamixel", s.calibration_json)?;
        Ok(Box::new(Dynamixel::new(s.address, cal, s.patience, s.acks, s.read_back)?))
    },
};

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
