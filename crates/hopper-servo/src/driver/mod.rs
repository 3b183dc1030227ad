//! Protocol drivers: what to send for each step of a run and how to wait for the answers, on top
//! of the sans-I/O codecs [`crate::dynamixel`] and [`crate::maestro`]. One module per protocol
//! ([`dynamixel`], [`maestro`]) holds its driver and its entry of the registry
//! ([`crate::protocol::PROTOCOLS`]); this one holds what they share.
//!
//! Every wait is bounded by the configured reply timeout, and a reply that is late, damaged or
//! malformed is asked for again up to the configured number of retries before the driver fails.

pub mod dynamixel;
pub mod maestro;

use std::time::Duration;

use crate::link::Link;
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
