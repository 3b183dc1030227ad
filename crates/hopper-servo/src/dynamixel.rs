//! ROBOTIS Dynamixel Protocol 2.0, as spoken by the X-series servos.
//!
//! A packet is `FF FF FD 00 | ID | LEN_L LEN_H | INSTRUCTION | PARAMS… | CRC_L CRC_H`. LENGTH counts
//! the instruction, the parameters and the two CRC bytes *after* byte stuffing; the CRC (CRC-16,
//! polynomial 0x8005, initial value 0, no reflection, no final xor) covers every byte from the
//! header to the last parameter as sent. Byte stuffing: inside instruction + parameters, every
//! `FF FF FD` is followed by an extra `FD`, so that a header never appears inside a packet.
//!
//! Builders return the exact bytes to write; [`PacketDecoder`] and [`StatusDecoder`] take the
//! received bytes in any chunks and give back packets or typed errors.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::{finite, invalid, Clipped, ServoError};

/// The four header bytes that start every packet (the fourth is "reserved", always 0).
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Id addressing every servo on the bus; servos do not answer READ or WRITE sent to it.
pub const BROADCAST_ID: u8 = 0xFE;
/// Largest id a single servo can have.
pub const MAX_DEVICE_ID: u8 = 252;
/// Largest whole packet (header to CRC) the decoders accept, bytes; longer ones are reported as
/// [`ServoError::BadLength`]. Bounds the decoders' memory.
pub const MAX_PACKET_BYTES: usize = 1024;

/// Instruction PING: asks a servo for its model number and firmware version.
pub const INST_PING: u8 = 0x01;
/// Instruction READ: parameters are address (u16 LE) and byte count (u16 LE).
pub const INST_READ: u8 = 0x02;
/// Instruction WRITE: parameters are address (u16 LE) and the data.
pub const INST_WRITE: u8 = 0x03;
/// Instruction SYNC_WRITE: address (u16 LE), data length (u16 LE), then per servo its id and data.
pub const INST_SYNC_WRITE: u8 = 0x83;
/// Instruction byte of a status packet (a servo's reply): ERROR byte, then parameters.
pub const INST_STATUS: u8 = 0x55;

/// Control table, X-series: Torque Enable (1 byte; 1 = on, 0 = off).
pub const ADDR_TORQUE_ENABLE: u16 = 64;
/// Control table, X-series: Goal Position (4 bytes, i32 LE, position units).
pub const ADDR_GOAL_POSITION: u16 = 116;
/// Control table, X-series: Present Position (4 bytes, i32 LE, position units, read-only).
pub const ADDR_PRESENT_POSITION: u16 = 132;
/// Size of Goal Position and Present Position, bytes.
pub const POSITION_BYTES: u16 = 4;
/// Position units per revolution of the output shaft (one unit ≈ 0.088°).
pub const POSITIONS_PER_REV: f64 = 4096.0;
/// Position of the centre of the single-turn range (servo angle 180°).
pub const CENTRE_POSITION: i32 = 2048;

/// Shortest LENGTH of any packet: instruction + CRC, bytes.
const MIN_LENGTH: u16 = 3;
/// Longest LENGTH the decoders accept, bytes.
const MAX_LENGTH: u16 = (MAX_PACKET_BYTES - 7) as u16;

/// CRC-16 of the protocol (polynomial 0x8005, init 0, unreflected, no xorout) over `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &byte in bytes {
        crc ^= u16::from(byte) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x8005 } else { crc << 1 };
        }
    }
    crc
}

/// Tracks how much of `FF FF FD` the last bytes of a stream end with; `true` once it is complete.
fn advance_stuffing_match(matched: &mut u8, byte: u8) -> bool {
    *matched = match (*matched, byte) {
        (0 | 1, 0xFF) => *matched + 1,
        (2, 0xFF) => 2,
        (2, 0xFD) => 3,
        _ => 0,
    };
    if *matched == 3 {
        *matched = 0;
        true
    } else {
        false
    }
}

/// Appends `payload` to `out` with byte stuffing.
fn stuff_into(payload: impl IntoIterator<Item = u8>, out: &mut Vec<u8>) {
    let mut matched = 0;
    for byte in payload {
        out.push(byte);
        if advance_stuffing_match(&mut matched, byte) {
            out.push(0xFD);
        }
    }
}

/// Removes byte stuffing from a received instruction + parameters field.
fn destuff(id: u8, stuffed: &[u8]) -> Result<Vec<u8>, ServoError> {
    let mut out = Vec::with_capacity(stuffed.len());
    let mut matched = 0;
    let mut expect_stuffing = false;
    for (offset, &byte) in stuffed.iter().enumerate() {
        if expect_stuffing {
            if byte != 0xFD {
                return Err(ServoError::BadStuffing { id, offset: offset - 1 });
            }
            expect_stuffing = false;
            continue;
        }
        out.push(byte);
        expect_stuffing = advance_stuffing_match(&mut matched, byte);
    }
    if expect_stuffing {
        return Err(ServoError::BadStuffing { id, offset: stuffed.len().saturating_sub(1) });
    }
    Ok(out)
}

fn check_target_id(id: u8) -> Result<(), ServoError> {
    if id <= MAX_DEVICE_ID || id == BROADCAST_ID {
        Ok(())
    } else {
        Err(ServoError::InvalidId { id, reason: "a packet goes to 0..=252 or 254 (broadcast)" })
    }
}

/// Builds a complete packet: header, `id`, LENGTH, `instruction`, stuffed `params`, CRC.
///
/// `id` must be 0..=252 or [`BROADCAST_ID`]. Used for instruction packets and, to emulate a servo,
/// for status packets (`instruction` = [`INST_STATUS`], `params` = ERROR byte then data).
pub fn encode_packet(id: u8, instruction: u8, params: &[u8]) -> Result<Vec<u8>, ServoError> {
    check_target_id(id)?;
    let mut out = Vec::with_capacity(HEADER.len() + 5 + params.len() + params.len() / 3 + 2);
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[id, 0, 0]);
    stuff_into(std::iter::once(instruction).chain(params.iter().copied()), &mut out);
    let length = out.len() - 7 + 2;
    let length_field = u16::try_from(length).map_err(|_| ServoError::PacketTooLong { id, length })?;
    out[5..7].copy_from_slice(&length_field.to_le_bytes());
    let crc = crc16(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// PING `id`: the servo answers with model number and firmware version ([`StatusPacket::as_ping`]).
pub fn ping(id: u8) -> Result<Vec<u8>, ServoError> {
    encode_packet(id, INST_PING, &[])
}

/// READ `length` bytes from control-table `address` of servo `id` (0..=252).
pub fn read(id: u8, address: u16, length: u16) -> Result<Vec<u8>, ServoError> {
    if id == BROADCAST_ID {
        return Err(ServoError::InvalidId { id, reason: "READ needs a single servo, 0..=252" });
    }
    let [a0, a1] = address.to_le_bytes();
    let [l0, l1] = length.to_le_bytes();
    encode_packet(id, INST_READ, &[a0, a1, l0, l1])
}

/// WRITE `data` to control-table `address` of servo `id`.
pub fn write(id: u8, address: u16, data: &[u8]) -> Result<Vec<u8>, ServoError> {
    let mut params = Vec::with_capacity(2 + data.len());
    params.extend_from_slice(&address.to_le_bytes());
    params.extend_from_slice(data);
    encode_packet(id, INST_WRITE, &params)
}

/// SYNC_WRITE: one broadcast packet writing `data_length` bytes at `address` of several servos.
///
/// Each entry is (servo id 0..=252, its data); every data must be `data_length` bytes long.
pub fn sync_write(address: u16, data_length: u16, entries: &[(u8, &[u8])]) -> Result<Vec<u8>, ServoError> {
    if entries.is_empty() {
        return Err(ServoError::EmptySyncWrite);
    }
    let mut params = Vec::with_capacity(4 + entries.len() * (1 + usize::from(data_length)));
    params.extend_from_slice(&address.to_le_bytes());
    params.extend_from_slice(&data_length.to_le_bytes());
    for &(id, data) in entries {
        if id > MAX_DEVICE_ID {
            return Err(ServoError::InvalidId { id, reason: "a SYNC_WRITE entry names a single servo, 0..=252" });
        }
        if data.len() != usize::from(data_length) {
            return Err(ServoError::SyncWriteDataLength { id, expected: usize::from(data_length), got: data.len() });
        }
        params.push(id);
        params.extend_from_slice(data);
    }
    encode_packet(BROADCAST_ID, INST_SYNC_WRITE, &params)
}

/// READ Present Position of servo `id`; the reply's value is [`StatusPacket::as_i32`].
pub fn read_present_position(id: u8) -> Result<Vec<u8>, ServoError> {
    read(id, ADDR_PRESENT_POSITION, POSITION_BYTES)
}

/// WRITE Torque Enable of servo `id`: `true` powers the motor, `false` lets it go limp.
pub fn write_torque_enable(id: u8, enable: bool) -> Result<Vec<u8>, ServoError> {
    write(id, ADDR_TORQUE_ENABLE, &[u8::from(enable)])
}

/// WRITE Goal Position of servo `id`, position units (4096 per revolution).
pub fn write_goal_position(id: u8, position: i32) -> Result<Vec<u8>, ServoError> {
    write(id, ADDR_GOAL_POSITION, &position.to_le_bytes())
}

/// SYNC_WRITE Goal Position: (servo id, position units) for each servo, in one packet.
pub fn sync_write_goal_positions(goals: &[(u8, i32)]) -> Result<Vec<u8>, ServoError> {
    let data: Vec<(u8, [u8; 4])> = goals.iter().map(|&(id, position)| (id, position.to_le_bytes())).collect();
    let entries: Vec<(u8, &[u8])> = data.iter().map(|(id, d)| (*id, &d[..])).collect();
    sync_write(ADDR_GOAL_POSITION, POSITION_BYTES, &entries)
}

/// A received packet with its CRC checked and its byte stuffing removed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// Id byte (sender of a status packet, target of an instruction).
    pub id: u8,
    /// Instruction byte ([`INST_STATUS`] for a servo's reply).
    pub instruction: u8,
    /// Parameters after removing byte stuffing (for a status packet: ERROR byte first).
    pub params: Vec<u8>,
}

/// Incremental decoder of any Protocol 2.0 packet.
///
/// Feed it received bytes in chunks of any size. It skips bytes until a header, frames the packet
/// by its LENGTH, checks the CRC and removes byte stuffing. After a bad id, LENGTH or CRC it drops
/// only the first header byte and searches again from the next one, so a good packet hidden in or
/// right after a damaged one is still found. It holds at most [`MAX_PACKET_BYTES`] bytes.
#[derive(Debug, Clone, Default)]
pub struct PacketDecoder {
    /// Bytes of the packet being framed, from its header on.
    frame: Vec<u8>,
    /// Bytes of a rejected frame still to be searched for a header (never more than one frame).
    replay: VecDeque<u8>,
    /// Bytes dropped so far while searching for headers or rejecting frames.
    discarded: u64,
}

impl PacketDecoder {
    /// A decoder waiting for a header.
    pub fn new() -> Self {
        Self::default()
    }

    /// Consumes `bytes`; returns the packets completed by them and the errors met, in order.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Result<Packet, ServoError>> {
        let mut events = Vec::new();
        for &byte in bytes {
            self.step(byte, &mut events);
            while let Some(replayed) = self.replay.pop_front() {
                self.step(replayed, &mut events);
            }
        }
        events
    }

    /// Bytes dropped so far: garbage before headers and the first byte of each rejected frame.
    pub fn discarded_bytes(&self) -> u64 {
        self.discarded
    }

    /// Bytes held for a packet not yet complete (at most [`MAX_PACKET_BYTES`]).
    pub fn buffered_bytes(&self) -> usize {
        self.frame.len() + self.replay.len()
    }

    fn step(&mut self, byte: u8, events: &mut Vec<Result<Packet, ServoError>>) {
        let len = self.frame.len();
        if len < HEADER.len() {
            if byte == HEADER[len] {
                self.frame.push(byte);
            } else {
                // Keep the longest run of the header's leading FF bytes that still fits.
                let keep = match (byte, len) {
                    (0xFF, 2) => 2,
                    (0xFF, _) => 1,
                    _ => 0,
                };
                self.discarded += (len + 1 - keep) as u64;
                self.frame.clear();
                self.frame.resize(keep, 0xFF);
            }
            return;
        }
        self.frame.push(byte);
        let id = self.frame[4];
        let event = match self.frame.len() {
            5 if id > MAX_DEVICE_ID && id != BROADCAST_ID => {
                Err(self.reject(ServoError::InvalidId { id, reason: "a received packet comes from 0..=252 or 254" }))
            }
            7 if !(MIN_LENGTH..=MAX_LENGTH).contains(&self.length_field()) => {
                let length = self.length_field();
                Err(self.reject(ServoError::BadLength { id, length, min: MIN_LENGTH, max: MAX_LENGTH }))
            }
            n if n > 7 && n == 7 + usize::from(self.length_field()) => self.finish(id),
            _ => return,
        };
        events.push(event);
    }

    fn length_field(&self) -> u16 {
        u16::from_le_bytes([self.frame[5], self.frame[6]])
    }

    /// Checks and unpacks a complete frame.
    fn finish(&mut self, id: u8) -> Result<Packet, ServoError> {
        let n = self.frame.len();
        let received = u16::from_le_bytes([self.frame[n - 2], self.frame[n - 1]]);
        let computed = crc16(&self.frame[..n - 2]);
        if received != computed {
            return Err(self.reject(ServoError::BadCrc { id, computed, received }));
        }
        // The CRC holds, so the frame is real: consume it whole whatever its contents.
        let payload = destuff(id, &self.frame[7..n - 2]);
        self.frame.clear();
        let payload = payload.inspect_err(|_| self.discarded += n as u64)?;
        match payload.split_first() {
            Some((&instruction, params)) => Ok(Packet { id, instruction, params: params.to_vec() }),
            None => Err(ServoError::BadLength { id, length: MIN_LENGTH - 1, min: MIN_LENGTH, max: MAX_LENGTH }),
        }
    }

    /// Drops the frame's first byte and queues the rest to be searched again.
    fn reject(&mut self, error: ServoError) -> ServoError {
        for &byte in self.frame[1..].iter().rev() {
            self.replay.push_front(byte);
        }
        self.frame.clear();
        self.discarded += 1;
        error
    }
}

/// The error number in the low 7 bits of a status packet's ERROR byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StatusError {
    /// 0x01: the servo failed to process the instruction.
    #[error("result fail (1)")]
    ResultFail,
    /// 0x02: undefined instruction, or ACTION without REG_WRITE.
    #[error("instruction error (2)")]
    InstructionError,
    /// 0x03: the CRC of the instruction packet was wrong.
    #[error("CRC error (3)")]
    CrcError,
    /// 0x04: data to write is outside the item's range.
    #[error("data range error (4)")]
    DataRangeError,
    /// 0x05: data shorter than the item being written.
    #[error("data length error (5)")]
    DataLengthError,
    /// 0x06: data outside the item's configured limits (e.g. Goal Position past a limit).
    #[error("data limit error (6)")]
    DataLimitError,
    /// 0x07: write to a read-only item, read of a write-only one, or write with torque on to EEPROM.
    #[error("access error (7)")]
    AccessError,
    /// An error number the protocol does not define.
    #[error("unknown error number {0}")]
    Unknown(u8),
}

impl StatusError {
    /// The error number of an ERROR byte (bit 7, the hardware alert, ignored); `None` for 0.
    pub fn from_error_byte(error: u8) -> Option<Self> {
        Some(match error & 0x7F {
            0 => return None,
            1 => Self::ResultFail,
            2 => Self::InstructionError,
            3 => Self::CrcError,
            4 => Self::DataRangeError,
            5 => Self::DataLengthError,
            6 => Self::DataLimitError,
            7 => Self::AccessError,
            other => Self::Unknown(other),
        })
    }
}

/// A servo's reply (instruction 0x55), with its ERROR byte decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StatusPacket {
    /// Id of the replying servo.
    pub id: u8,
    /// Error number of the ERROR byte, `None` when the instruction succeeded.
    pub error: Option<StatusError>,
    /// Bit 7 of the ERROR byte: the servo has a hardware error (read Hardware Error Status, 70).
    pub hardware_alert: bool,
    /// Parameters after the ERROR byte (the data read, for a READ).
    pub params: Vec<u8>,
}

/// Reply to a PING.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingReply {
    /// Model number (1030 = 0x0406 in the e-Manual's PING example).
    pub model_number: u16,
    /// Firmware version.
    pub firmware_version: u8,
}

impl TryFrom<Packet> for StatusPacket {
    type Error = ServoError;

    fn try_from(packet: Packet) -> Result<Self, ServoError> {
        if packet.instruction != INST_STATUS {
            return Err(ServoError::NotStatus { id: packet.id, instruction: packet.instruction });
        }
        let Some((&error, params)) = packet.params.split_first() else {
            return Err(ServoError::BadLength {
                id: packet.id,
                length: MIN_LENGTH,
                min: MIN_LENGTH + 1,
                max: MAX_LENGTH,
            });
        };
        Ok(Self {
            id: packet.id,
            error: StatusError::from_error_byte(error),
            hardware_alert: error & 0x80 != 0,
            params: params.to_vec(),
        })
    }
}

impl StatusPacket {
    /// The packet itself when it reports neither an error nor a hardware alert, else
    /// [`ServoError::DeviceStatus`].
    pub fn check(self) -> Result<Self, ServoError> {
        if self.error.is_none() && !self.hardware_alert {
            Ok(self)
        } else {
            Err(ServoError::DeviceStatus { id: self.id, error: self.error, hardware_alert: self.hardware_alert })
        }
    }

    /// The parameters as one i32 LE (a READ of Present Position, position units).
    pub fn as_i32(&self) -> Result<i32, ServoError> {
        let bytes: [u8; 4] = self.params.as_slice().try_into().map_err(|_| self.param_count(4))?;
        Ok(i32::from_le_bytes(bytes))
    }

    /// The parameters as a PING reply: model number (u16 LE) then firmware version.
    pub fn as_ping(&self) -> Result<PingReply, ServoError> {
        match self.params[..] {
            [m0, m1, firmware_version] => {
                Ok(PingReply { model_number: u16::from_le_bytes([m0, m1]), firmware_version })
            }
            _ => Err(self.param_count(3)),
        }
    }

    fn param_count(&self, expected: usize) -> ServoError {
        ServoError::ParamCount { id: self.id, expected, got: self.params.len() }
    }
}

/// Incremental decoder of status packets: a [`PacketDecoder`] whose packets are then read as
/// [`StatusPacket`]s. Other packets (e.g. our own instructions echoed by a half-duplex adapter)
/// come out as [`ServoError::NotStatus`].
#[derive(Debug, Clone, Default)]
pub struct StatusDecoder {
    packets: PacketDecoder,
}

impl StatusDecoder {
    /// A decoder waiting for a header.
    pub fn new() -> Self {
        Self::default()
    }

    /// Consumes `bytes`; returns the status packets completed by them and the errors met.
    ///
    /// A status packet reporting a servo error is returned as `Ok`; call
    /// [`StatusPacket::check`] to turn it into an error.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Result<StatusPacket, ServoError>> {
        self.packets.feed(bytes).into_iter().map(|packet| packet.and_then(StatusPacket::try_from)).collect()
    }

    /// Bytes dropped so far while resynchronising (see [`PacketDecoder::discarded_bytes`]).
    pub fn discarded_bytes(&self) -> u64 {
        self.packets.discarded_bytes()
    }

    /// Bytes held for a packet not yet complete (at most [`MAX_PACKET_BYTES`]).
    pub fn buffered_bytes(&self) -> usize {
        self.packets.buffered_bytes()
    }
}

/// Map between the model's hip angle θ1 and a Dynamixel's position.
///
/// Servo angle (degrees) = position × 360 / 4096; θ1 = 0 sits at servo angle `zero_offset_deg`
/// and θ1 grows with the servo angle when `direction` = +1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamixelCalibration {
    /// Servo angle at which the model's θ1 = 0, degrees (default: 180, the centre position 2048).
    pub zero_offset_deg: f64,
    /// +1 when θ1 increases with the servo position, −1 when it decreases (default: +1).
    pub direction: i8,
    /// Lowest position ever commanded, position units (default: 0).
    pub min_position: i32,
    /// Highest position ever commanded, position units (default: 4095).
    pub max_position: i32,
}

impl Default for DynamixelCalibration {
    fn default() -> Self {
        Self { zero_offset_deg: 180.0, direction: 1, min_position: 0, max_position: 4095 }
    }
}

impl DynamixelCalibration {
    /// A validated calibration (see [`DynamixelCalibration::validate`]).
    pub fn new(zero_offset_deg: f64, direction: i8, min_position: i32, max_position: i32) -> Result<Self, ServoError> {
        let calibration = Self { zero_offset_deg, direction, min_position, max_position };
        calibration.validate()?;
        Ok(calibration)
    }

    /// Checks `zero_offset_deg` is finite, `direction` is ±1 and `min_position < max_position`.
    pub fn validate(&self) -> Result<(), ServoError> {
        finite("zero_offset_deg", self.zero_offset_deg)?;
        if self.direction != 1 && self.direction != -1 {
            return Err(invalid("direction", f64::from(self.direction), "must be +1 or -1"));
        }
        if self.min_position >= self.max_position {
            return Err(invalid("min_position", f64::from(self.min_position), "must be below max_position"));
        }
        Ok(())
    }

    /// Position for hip angle `theta1_rad` (rad), rounded to the nearest unit and clipped to
    /// `min_position..=max_position`. A non-finite angle is an error, never a command.
    pub fn angle_to_position(&self, theta1_rad: f64) -> Result<Clipped<i32>, ServoError> {
        finite("theta1_rad", theta1_rad)?;
        let servo_deg = self.zero_offset_deg + f64::from(self.direction) * theta1_rad.to_degrees();
        let raw = (servo_deg * POSITIONS_PER_REV / 360.0).round();
        let (lo, hi) = (f64::from(self.min_position), f64::from(self.max_position));
        Ok(if raw < lo {
            Clipped { value: self.min_position, clipped: true }
        } else if raw > hi {
            Clipped { value: self.max_position, clipped: true }
        } else {
            Clipped { value: raw as i32, clipped: false }
        })
    }

    /// Hip angle θ1 (rad) of a servo `position` (position units).
    pub fn position_to_angle(&self, position: i32) -> f64 {
        let servo_deg = f64::from(position) * 360.0 / POSITIONS_PER_REV;
        (f64::from(self.direction) * (servo_deg - self.zero_offset_deg)).to_radians()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace().map(|b| u8::from_str_radix(b, 16).unwrap()).collect()
    }

    // ROBOTIS e-Manual, "DYNAMIXEL Protocol 2.0", section "Ping" example: PING to ID 1.
    const PING_ID1: &str = "FF FF FD 00 01 03 00 01 19 4E";
    // Same section: status reply of an XM430. Its parameters 06 04 26 are model number
    // 0x0406 = 1030 and firmware 0x26 (not 1060 = 0x0424, which these bytes cannot encode).
    const PING_REPLY_XM430: &str = "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D";
    // Same page, section "Read" example: READ Present Position (132, 4 bytes) from ID 1.
    const READ_PRESENT_POSITION_ID1: &str = "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15";
    // Section "Read": status reply carrying Present Position 166 (0xA6).
    const READ_REPLY_166: &str = "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0";
    // Section "Write" example: WRITE Goal Position 512 (0x200) to ID 1 at address 116.
    const WRITE_GOAL_512_ID1: &str = "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89";
    // Section "Sync Write" example: Goal Position 150 (0x96) to ID 1 and 170 (0xAA) to ID 2.
    const SYNC_WRITE_150_170: &str = "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87";

    const ALL_EXAMPLES: [&str; 6] =
        [PING_ID1, PING_REPLY_XM430, READ_PRESENT_POSITION_ID1, READ_REPLY_166, WRITE_GOAL_512_ID1, SYNC_WRITE_150_170];

    #[test]
    fn crc_of_every_emanual_example_checks() {
        for example in ALL_EXAMPLES {
            let bytes = hex(example);
            let n = bytes.len();
            let carried = u16::from_le_bytes([bytes[n - 2], bytes[n - 1]]);
            assert_eq!(crc16(&bytes[..n - 2]), carried, "{example}");
            // LENGTH counts instruction, parameters and CRC (no stuffing occurs in these).
            assert_eq!(usize::from(u16::from_le_bytes([bytes[5], bytes[6]])), n - 7);
        }
    }

    #[test]
    fn builders_match_emanual_examples() {
        assert_eq!(ping(1).unwrap(), hex(PING_ID1));
        assert_eq!(read_present_position(1).unwrap(), hex(READ_PRESENT_POSITION_ID1));
        assert_eq!(write_goal_position(1, 512).unwrap(), hex(WRITE_GOAL_512_ID1));
        assert_eq!(sync_write_goal_positions(&[(1, 150), (2, 170)]).unwrap(), hex(SYNC_WRITE_150_170));
    }

    #[test]
    fn status_replies_of_emanual_examples_decode() {
        let mut decoder = StatusDecoder::new();
        let ping_reply = decoder.feed(&hex(PING_REPLY_XM430));
        let [Ok(status)] = &ping_reply[..] else {
            panic!("{ping_reply:?}");
        };
        assert_eq!(status.id, 1);
        assert_eq!(status.as_ping().unwrap(), PingReply { model_number: 1030, firmware_version: 0x26 });
        let read_reply = decoder.feed(&hex(READ_REPLY_166));
        let [Ok(status)] = &read_reply[..] else {
            panic!("{read_reply:?}");
        };
        assert_eq!(status.clone().check().unwrap().as_i32().unwrap(), 166);
        assert!(status.as_ping().is_err());
        assert_eq!(decoder.discarded_bytes(), 0);
        assert_eq!(decoder.buffered_bytes(), 0);
    }

    #[test]
    fn torque_enable_packet_layout() {
        for (enable, value) in [(true, 1), (false, 0)] {
            let bytes = write_torque_enable(7, enable).unwrap();
            assert_eq!(bytes[..11], [0xFF, 0xFF, 0xFD, 0x00, 7, 6, 0, 0x03, 64, 0, value][..]);
            let packets = PacketDecoder::new().feed(&bytes);
            assert_eq!(packets, vec![Ok(Packet { id: 7, instruction: INST_WRITE, params: vec![64, 0, value] })]);
        }
    }

    #[test]
    fn byte_stuffing_round_trip() {
        // One pattern mid-parameters, two back to back, one at the very end.
        let data = [0x01, 0xFF, 0xFF, 0xFD, 0x02, 0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD];
        let bytes = write(1, 0x0100, &data).unwrap();
        let stuffed = &bytes[7..bytes.len() - 2];
        let expected =
            [0x03, 0x00, 0x01, 0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0x02, 0xFF, 0xFF, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD];
        assert_eq!(stuffed, expected);
        assert_eq!(usize::from(u16::from_le_bytes([bytes[5], bytes[6]])), expected.len() + 2);
        let packets = PacketDecoder::new().feed(&bytes);
        let mut params = vec![0x00, 0x01];
        params.extend_from_slice(&data);
        assert_eq!(packets, vec![Ok(Packet { id: 1, instruction: INST_WRITE, params })]);
    }

    #[test]
    fn unstuffed_pattern_is_a_typed_error() {
        // A CRC-valid frame whose parameters contain FF FF FD 00 without the stuffing byte.
        let mut frame = vec![0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x55, 0x00, 0xFF, 0xFF, 0xFD];
        frame.push(0x00);
        frame[5] = (frame.len() - 7 + 2) as u8;
        let crc = crc16(&frame);
        frame.extend_from_slice(&crc.to_le_bytes());
        let mut decoder = StatusDecoder::new();
        let mut events = decoder.feed(&frame);
        events.extend(decoder.feed(&hex(READ_REPLY_166)));
        assert_eq!(events.len(), 2, "{events:?}");
        assert_eq!(events[0], Err(ServoError::BadStuffing { id: 1, offset: 4 }));
        assert_eq!(events[1].as_ref().unwrap().as_i32().unwrap(), 166);
    }

    #[test]
    fn resynchronises_after_garbage() {
        let garbage = [0x00, 0xFF, 0x13, 0xFF, 0xFF, 0xFF, 0xFD, 0x01, 0xFF];
        let mut stream = garbage.to_vec();
        stream.extend(hex(READ_REPLY_166));
        let mut decoder = StatusDecoder::new();
        let events = decoder.feed(&stream);
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!(events[0].as_ref().unwrap().as_i32().unwrap(), 166);
        assert_eq!(decoder.discarded_bytes(), garbage.len() as u64);
    }

    #[test]
    fn resynchronises_after_corrupted_crc() {
        let mut corrupted = hex(PING_REPLY_XM430);
        let n = corrupted.len();
        corrupted[n - 1] ^= 0x01;
        let mut stream = corrupted;
        stream.extend(hex(READ_REPLY_166));
        let events = StatusDecoder::new().feed(&stream);
        assert_eq!(events.len(), 2, "{events:?}");
        assert_eq!(events[0], Err(ServoError::BadCrc { id: 1, computed: 0x5D65, received: 0x5C65 }));
        assert_eq!(events[1].as_ref().unwrap().as_i32().unwrap(), 166);
    }

    #[test]
    fn good_packet_inside_a_truncated_one_is_found() {
        // A header whose packet is cut short by the next real packet: the bogus frame swallows
        // the real one, fails its CRC, and the real one is recovered from the replay.
        let mut stream = hex("FF FF FD 00 01 10 00 55");
        stream.extend(hex(READ_REPLY_166));
        stream.extend([0u8; 8]);
        let events = StatusDecoder::new().feed(&stream);
        assert!(matches!(events[0], Err(ServoError::BadCrc { .. })), "{events:?}");
        assert_eq!(events[1].as_ref().unwrap().as_i32().unwrap(), 166);
    }

    #[test]
    fn malformed_lengths_and_ids_are_typed_errors() {
        let mut stream = hex("FF FF FD 00 01 02 00");
        stream.extend(hex("FF FF FD 00 01 FF FF"));
        stream.extend(hex("FF FF FD 00 FD"));
        stream.extend(hex(READ_REPLY_166));
        let events = StatusDecoder::new().feed(&stream);
        assert_eq!(events.len(), 4, "{events:?}");
        assert_eq!(events[0], Err(ServoError::BadLength { id: 1, length: 2, min: 3, max: 1017 }));
        assert!(matches!(events[1], Err(ServoError::BadLength { length: 0xFFFF, .. })));
        assert!(matches!(events[2], Err(ServoError::InvalidId { id: 0xFD, .. })));
        assert_eq!(events[3].as_ref().unwrap().as_i32().unwrap(), 166);
    }

    #[test]
    fn echoed_instruction_is_not_a_status() {
        let events = StatusDecoder::new().feed(&hex(PING_ID1));
        assert_eq!(events, vec![Err(ServoError::NotStatus { id: 1, instruction: INST_PING })]);
    }

    #[test]
    fn status_error_byte_decodes_to_typed_errors() {
        let names = [
            (1, StatusError::ResultFail),
            (2, StatusError::InstructionError),
            (3, StatusError::CrcError),
            (4, StatusError::DataRangeError),
            (5, StatusError::DataLengthError),
            (6, StatusError::DataLimitError),
            (7, StatusError::AccessError),
            (0x7F, StatusError::Unknown(0x7F)),
        ];
        for (number, expected) in names {
            for alert in [0x00, 0x80] {
                let bytes = encode_packet(3, INST_STATUS, &[number | alert]).unwrap();
                let events = StatusDecoder::new().feed(&bytes);
                let status = events[0].clone().unwrap();
                assert_eq!(status.error, Some(expected));
                assert_eq!(status.hardware_alert, alert != 0);
                assert_eq!(
                    status.check(),
                    Err(ServoError::DeviceStatus { id: 3, error: Some(expected), hardware_alert: alert != 0 })
                );
            }
        }
        let alert_only = encode_packet(3, INST_STATUS, &[0x80]).unwrap();
        let status = StatusDecoder::new().feed(&alert_only)[0].clone().unwrap();
        assert_eq!(status.error, None);
        let message = status.check().unwrap_err().to_string();
        assert_eq!(message, "Dynamixel id 3 reports no error with hardware alert");
        let empty = encode_packet(3, INST_STATUS, &[]).unwrap();
        assert!(matches!(StatusDecoder::new().feed(&empty)[0], Err(ServoError::BadLength { length: 3, min: 4, .. })));
    }

    #[test]
    fn builders_reject_bad_ids_and_lengths() {
        assert!(matches!(ping(253), Err(ServoError::InvalidId { id: 253, .. })));
        assert!(matches!(ping(255), Err(ServoError::InvalidId { id: 255, .. })));
        assert!(ping(BROADCAST_ID).is_ok());
        assert!(read(BROADCAST_ID, 0, 1).is_err());
        assert_eq!(sync_write_goal_positions(&[]), Err(ServoError::EmptySyncWrite));
        assert!(matches!(sync_write_goal_positions(&[(BROADCAST_ID, 0)]), Err(ServoError::InvalidId { id: 254, .. })));
        assert_eq!(
            sync_write(116, 4, &[(1, &[0, 0, 0])]),
            Err(ServoError::SyncWriteDataLength { id: 1, expected: 4, got: 3 })
        );
        assert!(matches!(write(1, 0, &vec![0u8; 70_000]), Err(ServoError::PacketTooLong { id: 1, .. })));
    }

    #[test]
    fn calibration_maps_centre_and_validates() {
        let cal = DynamixelCalibration::default();
        assert_eq!(cal.angle_to_position(0.0).unwrap().value, CENTRE_POSITION);
        assert_eq!(cal.angle_to_position(std::f64::consts::FRAC_PI_2).unwrap().value, 3072);
        // Servo angle 90° + 45° = 135° = position 1536.
        let flipped = DynamixelCalibration::new(90.0, -1, 0, 4095).unwrap();
        let position = flipped.angle_to_position(-std::f64::consts::FRAC_PI_4).unwrap();
        assert_eq!(position.value, 1536);
        let clipped = cal.angle_to_position(4.0).unwrap();
        assert_eq!((clipped.value, clipped.clipped), (4095, true));
        assert!(cal.angle_to_position(f64::NAN).is_err());
        let err = DynamixelCalibration::new(180.0, 0, 0, 4095).unwrap_err();
        assert_eq!(err.to_string(), "direction = 0: must be +1 or -1");
        let err = DynamixelCalibration::new(180.0, 1, 100, 100).unwrap_err();
        assert_eq!(err.to_string(), "min_position = 100: must be below max_position");
        let err = DynamixelCalibration::new(f64::INFINITY, 1, 0, 1).unwrap_err();
        assert_eq!(err.to_string(), "zero_offset_deg = inf: must be finite");
    }

    fn chunked(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
        let mut chunks = Vec::new();
        let mut rest = bytes;
        for &cut in cuts {
            let (head, tail) = rest.split_at(cut.min(rest.len()));
            chunks.push(head.to_vec());
            rest = tail;
        }
        chunks.push(rest.to_vec());
        chunks
    }

    /// Bytes rich in the protocol's special values, so headers and stuffing actually occur.
    fn protocol_byte() -> impl Strategy<Value = u8> {
        prop_oneof![Just(0xFF), Just(0xFD), Just(0x00), Just(0x55), any::<u8>()]
    }

    proptest! {
        #[test]
        fn decoders_never_panic_and_stay_bounded(
            bytes in prop::collection::vec(protocol_byte(), 0..3000),
            cuts in prop::collection::vec(0usize..200, 0..20),
        ) {
            let mut packets = PacketDecoder::new();
            let mut statuses = StatusDecoder::new();
            for chunk in chunked(&bytes, &cuts) {
                let _ = packets.feed(&chunk);
                let _ = statuses.feed(&chunk);
                prop_assert!(packets.buffered_bytes() <= MAX_PACKET_BYTES);
                prop_assert!(statuses.buffered_bytes() <= MAX_PACKET_BYTES);
            }
        }

        #[test]
        fn encode_decode_round_trip(
            id in prop_oneof![0u8..=MAX_DEVICE_ID, Just(BROADCAST_ID)],
            instruction in protocol_byte(),
            params in prop::collection::vec(protocol_byte(), 0..600),
            garbage in prop::collection::vec(any::<u8>().prop_filter("no FD", |&b| b != 0xFD), 0..40),
            cuts in prop::collection::vec(0usize..100, 0..10),
        ) {
            let bytes = encode_packet(id, instruction, &params).unwrap();
            prop_assert!(bytes.len() <= MAX_PACKET_BYTES);
            // Garbage without FD holds no header but may end in FF bytes that run into ours.
            let mut stream = garbage;
            stream.extend_from_slice(&bytes);
            let mut decoder = PacketDecoder::new();
            let mut events = Vec::new();
            for chunk in chunked(&stream, &cuts) {
                events.extend(decoder.feed(&chunk));
            }
            let expected = Packet { id, instruction, params };
            prop_assert_eq!(events.last(), Some(&Ok(expected)));
        }

        #[test]
        fn calibration_round_trips_within_one_unit(
            zero in -360.0f64..360.0,
            direction in prop_oneof![Just(1i8), Just(-1i8)],
            position in 0i32..=4095,
            angle in -3.0f64..3.0,
        ) {
            let cal = DynamixelCalibration::new(zero, direction, 0, 4095).unwrap();
            let back = cal.angle_to_position(cal.position_to_angle(position)).unwrap();
            prop_assert_eq!(back, Clipped { value: position, clipped: false });
            let command = cal.angle_to_position(angle).unwrap();
            if !command.clipped {
                let unit = std::f64::consts::TAU / POSITIONS_PER_REV;
                prop_assert!((cal.position_to_angle(command.value) - angle).abs() <= 0.5 * unit + 1e-12);
            }
        }
    }
}
