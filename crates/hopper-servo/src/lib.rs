//! hopper-servo: the real robot's hip servo, from protocol bytes to the real-time loop.
//!
//! Two layers. The sans-I/O codecs open no port, read no clock and print nothing: they build the
//! exact bytes a servo expects and parse the bytes it answers with.
//!
//! - [`dynamixel`]: ROBOTIS Dynamixel Protocol 2.0 (X-series smart servos).
//! - [`maestro`]: Pololu Maestro compact protocol (hobby servos driven by pulse width).
//! - [`schedule`]: the hip target of MODEL.md §3 (eq. 5, `hopper_core::hip`, the one formula the
//!   simulator uses too) sampled at a fixed rate, and the safety clipper a streaming player
//!   applies before any set-point leaves the host.
//!
//! Every decoder accepts arbitrary bytes in arbitrary chunks, never panics and holds a bounded
//! amount of memory however much garbage it is fed.
//!
//! On top of them, the host side that owns the serial line and the timing:
//!
//! - [`link`]: the byte pipe, a serial port or a dry-run file.
//! - [`driver`]: what each protocol sends for each step of a run, with bounded waits and retries.
//! - [`protocol`]: the registry of protocols (name, default baud rate, read-back, address, how its
//!   driver is built); adding a protocol is its codec, its driver and one line there.
//! - [`player`]: the streaming loop on absolute deadlines, which makes the servo safe however a
//!   run ends.
//!
//! Nothing here knows Python: the caller's check between samples returns its own error type
//! ([`Stop::Interrupted`]), which the binding in `hopper-py` maps back to KeyboardInterrupt.

pub mod driver;
pub mod dynamixel;
mod error;
pub mod link;
pub mod maestro;
pub mod player;
pub mod protocol;
pub mod schedule;

pub(crate) use error::{finite, invalid};
pub use error::{Fault, ServoError, Stop};

/// A value that may have been limited to a safe range, with a flag saying whether it was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clipped<T> {
    /// The value to send, always inside the limits it was clipped to.
    pub value: T,
    /// True when the requested value lay outside the limits and `value` is the nearest limit.
    pub clipped: bool,
}
