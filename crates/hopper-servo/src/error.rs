//! What can go wrong: [`ServoError`] for the sans-I/O codecs, calibrations and schedules, [`Fault`]
//! for a servo on a link, and [`Stop`] for a run, which the caller's check can end too.

use std::fmt::Display;

use crate::dynamixel::StatusError;

/// Every error of the servo codecs, calibrations and schedules.
///
/// Messages name the offending field or packet and the value found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ServoError {
    /// A configuration or input value is out of its allowed range.
    #[error("{field} = {value}: {reason}")]
    InvalidValue {
        /// Name of the field or argument, e.g. `direction` or `frequencies_hz[3]`.
        field: String,
        /// The value that was rejected (integers are shown exactly up to 2^53).
        value: f64,
        /// What the value should have been.
        reason: &'static str,
    },
    /// A Dynamixel id outside 0..=252 (or 254, broadcast, where that is allowed).
    #[error("Dynamixel id {id} is not allowed here ({reason})")]
    InvalidId {
        /// The id byte.
        id: u8,
        /// Which ids are allowed in this place.
        reason: &'static str,
    },
    /// An instruction packet whose byte-stuffed length does not fit the 16-bit LENGTH field.
    #[error("Dynamixel packet for id {id}: {length} bytes after stuffing do not fit LENGTH (max 65535)")]
    PacketTooLong {
        /// Target id.
        id: u8,
        /// Instruction + parameters + CRC after byte stuffing, bytes.
        length: usize,
    },
    /// A SYNC_WRITE with no servos in it.
    #[error("SYNC_WRITE needs at least one servo")]
    EmptySyncWrite,
    /// A SYNC_WRITE entry whose data is not the announced data length.
    #[error("SYNC_WRITE entry for id {id}: {got} data bytes, expected {expected}")]
    SyncWriteDataLength {
        /// Servo id of the entry.
        id: u8,
        /// Announced data length, bytes.
        expected: usize,
        /// Data length of this entry, bytes.
        got: usize,
    },
    /// A received packet's LENGTH field is outside what this decoder accepts.
    #[error("Dynamixel packet from id {id}: LENGTH = {length} is outside {min}..={max}")]
    BadLength {
        /// Id byte of the packet.
        id: u8,
        /// LENGTH field, bytes.
        length: u16,
        /// Smallest LENGTH accepted here, bytes.
        min: u16,
        /// Largest LENGTH accepted here, bytes.
        max: u16,
    },
    /// A received packet whose CRC does not match its contents.
    #[error("Dynamixel packet from id {id}: CRC 0x{received:04X} received, 0x{computed:04X} computed")]
    BadCrc {
        /// Id byte of the packet.
        id: u8,
        /// CRC computed over the received header..parameters.
        computed: u16,
        /// CRC carried by the packet.
        received: u16,
    },
    /// A received packet containing `FF FF FD` not followed by the stuffing byte `FD`.
    #[error("Dynamixel packet from id {id}: FF FF FD at payload byte {offset} is not byte-stuffed")]
    BadStuffing {
        /// Id byte of the packet.
        id: u8,
        /// Offset of the pattern's last byte within instruction..parameters, bytes.
        offset: usize,
    },
    /// A valid packet that is not a status packet (instruction 0x55), e.g. an echoed instruction.
    #[error("Dynamixel packet from id {id}: instruction 0x{instruction:02X} is not a status packet (0x55)")]
    NotStatus {
        /// Id byte of the packet.
        id: u8,
        /// Its instruction byte.
        instruction: u8,
    },
    /// A status packet reporting an error or a hardware alert.
    #[error("Dynamixel id {id} reports {}", status_summary(.error, .hardware_alert))]
    DeviceStatus {
        /// Servo id.
        id: u8,
        /// The error number of the ERROR byte, if any.
        error: Option<StatusError>,
        /// Bit 7 of the ERROR byte: the servo has a hardware error (see its Hardware Error Status).
        hardware_alert: bool,
    },
    /// A Dynamixel status packet with the wrong number of parameter bytes for what was asked.
    #[error("reply from id {id}: {got} parameter bytes, expected {expected}")]
    ParamCount {
        /// Servo id.
        id: u8,
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// A Maestro byte that arrived with no query waiting for a reply.
    #[error("Maestro byte 0x{byte:02X} arrived with no query outstanding")]
    Unsolicited {
        /// The byte.
        byte: u8,
    },
    /// Too many Maestro queries awaiting replies.
    #[error("{outstanding} Maestro queries already await replies (max {max})")]
    TooManyOutstanding {
        /// Queries waiting.
        outstanding: usize,
        /// The limit.
        max: usize,
    },
}

/// Words for a status packet's ERROR byte, for [`ServoError::DeviceStatus`].
fn status_summary(error: &Option<StatusError>, hardware_alert: &bool) -> String {
    let error = error.map_or_else(|| "no error".to_string(), |e| e.to_string());
    if *hardware_alert {
        format!("{error} with hardware alert")
    } else {
        error
    }
}

/// Builds [`ServoError::InvalidValue`].
pub(crate) fn invalid(field: impl Into<String>, value: f64, reason: &'static str) -> ServoError {
    ServoError::InvalidValue { field: field.into(), value, reason }
}

/// Checks that `value` is finite.
pub(crate) fn finite(field: &str, value: f64) -> Result<(), ServoError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, value, "must be finite"))
    }
}

/// Why a servo operation failed; the Python binding maps each kind to its own exception.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Bad configuration or argument.
    Config(String),
    /// The port could not be opened, or failed while in use.
    Port(String),
    /// No reply in time, after every retry.
    Timeout(String),
    /// Damaged or malformed replies, after every retry.
    Protocol(String),
    /// The servo reported an error.
    Device(String),
}

impl Fault {
    /// The message, without the kind.
    pub fn message(&self) -> String {
        match self {
            Fault::Config(m) | Fault::Port(m) | Fault::Timeout(m) | Fault::Protocol(m) | Fault::Device(m) => m.clone(),
        }
    }

    /// The same fault with `; note` appended to its message.
    pub fn note(self, note: &str) -> Self {
        let add = |m: String| format!("{m}; {note}");
        match self {
            Fault::Config(m) => Fault::Config(add(m)),
            Fault::Port(m) => Fault::Port(add(m)),
            Fault::Timeout(m) => Fault::Timeout(add(m)),
            Fault::Protocol(m) => Fault::Protocol(add(m)),
            Fault::Device(m) => Fault::Device(add(m)),
        }
    }
}

/// Why a run ended early: a [`Fault`], or an error `E` from the caller's check between samples
/// (the Python binding's KeyboardInterrupt), passed through untouched.
#[derive(Debug)]
pub enum Stop<E> {
    /// The servo or its link failed.
    Fault(Fault),
    /// The caller's check failed.
    Interrupted(E),
}

impl<E> From<Fault> for Stop<E> {
    fn from(fault: Fault) -> Self {
        Stop::Fault(fault)
    }
}

impl<E: Display> Stop<E> {
    /// The message: the fault's, or the check error's `Display`.
    pub fn message(&self) -> String {
        match self {
            Stop::Fault(f) => f.message(),
            Stop::Interrupted(e) => e.to_string(),
        }
    }
}

impl<E> Stop<E> {
    /// A fault with `; note` appended to its message; a check error is kept as is.
    pub fn note(self, note: &str) -> Self {
        match self {
            Stop::Fault(f) => Stop::Fault(f.note(note)),
            interrupted => interrupted,
        }
    }
}
