//! Pololu Maestro servo controller, compact serial protocol.
//!
//! A command is a command byte (MSB set) and data bytes (MSB clear). Targets are pulse widths in
//! quarter-microseconds (6000 = 1500 µs), sent as 14 bits split into two 7-bit bytes. Replies
//! carry no framing, so the [`ReplyDecoder`] pairs each reply with the query that asked for it.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::{finite, invalid, Clipped, ServoError};

/// Command byte Set Target: channel, target bits 0–6, target bits 7–13.
pub const CMD_SET_TARGET: u8 = 0x84;
/// Command byte Get Position: channel; the reply is the position, 2 bytes LE, quarter-µs.
pub const CMD_GET_POSITION: u8 = 0x90;
/// Command byte Get Errors; the reply is the error register, 2 bytes LE (reading clears it).
pub const CMD_GET_ERRORS: u8 = 0xA1;
/// Highest channel of the largest Maestro (the Mini Maestro 24).
pub const MAX_CHANNEL: u8 = 23;
/// Largest target a Set Target can carry (14 bits), quarter-µs.
pub const MAX_TARGET: u16 = 0x3FFF;
/// Largest number of queries the [`ReplyDecoder`] lets wait for replies at once.
pub const MAX_OUTSTANDING: usize = 64;

fn check_channel(channel: u8) -> Result<(), ServoError> {
    if channel <= MAX_CHANNEL {
        Ok(())
    } else {
        Err(invalid("channel", f64::from(channel), "must be 0..=23"))
    }
}

/// Set Target of `channel` (0..=23) to `target_qus` quarter-µs (0..=16383; 0 stops the pulses).
pub fn set_target(channel: u8, target_qus: u16) -> Result<[u8; 4], ServoError> {
    check_channel(channel)?;
    if target_qus > MAX_TARGET {
        return Err(invalid("target_qus", f64::from(target_qus), "must fit 14 bits (0..=16383)"));
    }
    Ok([CMD_SET_TARGET, channel, (target_qus & 0x7F) as u8, ((target_qus >> 7) & 0x7F) as u8])
}

/// Get Position of `channel` (0..=23). Prefer [`ReplyDecoder::query`], which also awaits the reply.
pub fn get_position(channel: u8) -> Result<[u8; 2], ServoError> {
    check_channel(channel)?;
    Ok([CMD_GET_POSITION, channel])
}

/// Get Errors. Prefer [`ReplyDecoder::query`], which also awaits the reply.
pub fn get_errors() -> [u8; 1] {
    [CMD_GET_ERRORS]
}

/// A command that the Maestro answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Query {
    /// Get Position of a channel.
    Position {
        /// Channel 0..=23.
        channel: u8,
    },
    /// Get Errors.
    Errors,
}

/// The Maestro's error register (user's guide, section 4.b "Errors"); reading it clears it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MaestroErrors(pub u16);

/// Names of the error register's bits 0–8.
const ERROR_NAMES: [&str; 9] = [
    "serial signal error",
    "serial overrun error",
    "serial RX buffer full",
    "serial CRC error",
    "serial protocol error",
    "serial timeout error",
    "script stack error",
    "script call stack error",
    "script program counter error",
];

impl MaestroErrors {
    /// True when no error bit is set.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// Names of the set bits, lowest first; bits the guide does not define read "bit N".
    pub fn names(&self) -> Vec<String> {
        (0..16)
            .filter(|bit| self.0 & (1 << bit) != 0)
            .map(|bit| ERROR_NAMES.get(bit).map_or_else(|| format!("bit {bit}"), |name| (*name).to_string()))
            .collect()
    }
}

/// A decoded Maestro reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// Answer to Get Position.
    Position {
        /// The channel asked about.
        channel: u8,
        /// Its present pulse width (moving toward the target at the speed limits), quarter-µs.
        position_qus: u16,
    },
    /// Answer to Get Errors.
    Errors(MaestroErrors),
}

/// Pairs the Maestro's 2-byte replies with the queries that asked for them, in order.
///
/// Holds at most [`MAX_OUTSTANDING`] queries and one byte of a partial reply. After a timeout
/// (a lost reply), call [`ReplyDecoder::reset`] before asking again.
#[derive(Debug, Clone, Default)]
pub struct ReplyDecoder {
    outstanding: VecDeque<Query>,
    low_byte: Option<u8>,
}

impl ReplyDecoder {
    /// A decoder awaiting nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes to send for `query`, and the query recorded as awaiting its reply.
    pub fn query(&mut self, query: Query) -> Result<Vec<u8>, ServoError> {
        if self.outstanding.len() >= MAX_OUTSTANDING {
            return Err(ServoError::TooManyOutstanding { outstanding: self.outstanding.len(), max: MAX_OUTSTANDING });
        }
        let bytes = match query {
            Query::Position { channel } => get_position(channel)?.to_vec(),
            Query::Errors => get_errors().to_vec(),
        };
        self.outstanding.push_back(query);
        Ok(bytes)
    }

    /// Queries still awaiting a reply.
    pub fn outstanding(&self) -> usize {
        self.outstanding.len()
    }

    /// Forgets every outstanding query and any partial reply.
    pub fn reset(&mut self) {
        self.outstanding.clear();
        self.low_byte = None;
    }

    /// Consumes received `bytes`; returns the replies they complete, in order. A byte with no
    /// query outstanding is [`ServoError::Unsolicited`] and dropped.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Result<Reply, ServoError>> {
        let mut replies = Vec::new();
        for &byte in bytes {
            let Some(&query) = self.outstanding.front() else {
                replies.push(Err(ServoError::Unsolicited { byte }));
                continue;
            };
            let Some(low) = self.low_byte.take() else {
                self.low_byte = Some(byte);
                continue;
            };
            self.outstanding.pop_front();
            let value = u16::from_le_bytes([low, byte]);
            replies.push(Ok(match query {
                Query::Position { channel } => Reply::Position { channel, position_qus: value },
                Query::Errors => Reply::Errors(MaestroErrors(value)),
            }));
        }
        replies
    }
}

/// Linear map between the model's hip angle θ1 and a hobby servo's pulse width, through two
/// measured points, with pulse limits that are never exceeded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaestroCalibration {
    /// θ1 of the first calibration point, degrees (default: -45).
    pub angle_deg_a: f64,
    /// Pulse width of the first calibration point, µs (default: 1000).
    pub pulse_us_a: f64,
    /// θ1 of the second calibration point, degrees (default: 45).
    pub angle_deg_b: f64,
    /// Pulse width of the second calibration point, µs (default: 2000).
    pub pulse_us_b: f64,
    /// Shortest pulse ever sent, µs (default: 1000).
    pub min_pulse_us: f64,
    /// Longest pulse ever sent, µs (default: 2000).
    pub max_pulse_us: f64,
    /// Pulse for the rest pose, sent before and after a run, µs (default: 1500).
    pub neutral_pulse_us: f64,
}

impl Default for MaestroCalibration {
    fn default() -> Self {
        Self {
            angle_deg_a: -45.0,
            pulse_us_a: 1000.0,
            angle_deg_b: 45.0,
            pulse_us_b: 2000.0,
            min_pulse_us: 1000.0,
            max_pulse_us: 2000.0,
            neutral_pulse_us: 1500.0,
        }
    }
}

impl MaestroCalibration {
    /// Checks every field is finite, the two points differ in angle and pulse, and
    /// `0 < min_pulse_us ≤ neutral_pulse_us ≤ max_pulse_us ≤ 4095.75` with at least one
    /// quarter-µs between the limits.
    pub fn validate(&self) -> Result<(), ServoError> {
        for (field, value) in [
            ("angle_deg_a", self.angle_deg_a),
            ("pulse_us_a", self.pulse_us_a),
            ("angle_deg_b", self.angle_deg_b),
            ("pulse_us_b", self.pulse_us_b),
            ("min_pulse_us", self.min_pulse_us),
            ("max_pulse_us", self.max_pulse_us),
            ("neutral_pulse_us", self.neutral_pulse_us),
        ] {
            finite(field, value)?;
        }
        if self.angle_deg_b == self.angle_deg_a {
            return Err(invalid("angle_deg_b", self.angle_deg_b, "must differ from angle_deg_a"));
        }
        if self.pulse_us_b == self.pulse_us_a {
            return Err(invalid("pulse_us_b", self.pulse_us_b, "must differ from pulse_us_a"));
        }
        if self.min_pulse_us <= 0.0 {
            return Err(invalid(
                "min_pulse_us",
                self.min_pulse_us,
                "must be positive (a target of 0 stops the pulses)",
            ));
        }
        if self.max_pulse_us > f64::from(MAX_TARGET) / 4.0 {
            return Err(invalid("max_pulse_us", self.max_pulse_us, "must be at most 4095.75 (14-bit target)"));
        }
        let (lo, hi) = self.target_limits();
        if lo > hi {
            return Err(invalid(
                "max_pulse_us",
                self.max_pulse_us,
                "must be at least one quarter-µs above min_pulse_us",
            ));
        }
        if !(self.min_pulse_us..=self.max_pulse_us).contains(&self.neutral_pulse_us) {
            return Err(invalid(
                "neutral_pulse_us",
                self.neutral_pulse_us,
                "must lie within min_pulse_us..=max_pulse_us",
            ));
        }
        Ok(())
    }

    /// Lowest and highest target inside the pulse limits, quarter-µs.
    fn target_limits(&self) -> (f64, f64) {
        ((self.min_pulse_us * 4.0).ceil(), (self.max_pulse_us * 4.0).floor())
    }

    fn clip_target(&self, raw_qus: f64) -> Clipped<u16> {
        let (lo, hi) = self.target_limits();
        let (value, clipped) = if raw_qus < lo {
            (lo, true)
        } else if raw_qus > hi {
            (hi, true)
        } else {
            (raw_qus, false)
        };
        Clipped { value: value as u16, clipped }
    }

    /// Target for hip angle `theta1_rad` (rad), quarter-µs, rounded and clipped to the pulse
    /// limits. A non-finite angle is an error, never a command.
    pub fn angle_to_target(&self, theta1_rad: f64) -> Result<Clipped<u16>, ServoError> {
        finite("theta1_rad", theta1_rad)?;
        let slope_us_per_deg = (self.pulse_us_b - self.pulse_us_a) / (self.angle_deg_b - self.angle_deg_a);
        let pulse_us = self.pulse_us_a + (theta1_rad.to_degrees() - self.angle_deg_a) * slope_us_per_deg;
        Ok(self.clip_target((pulse_us * 4.0).round()))
    }

    /// Hip angle θ1 (rad) of a target or reported position `target_qus` (quarter-µs).
    pub fn target_to_angle(&self, target_qus: u16) -> f64 {
        let slope_deg_per_us = (self.angle_deg_b - self.angle_deg_a) / (self.pulse_us_b - self.pulse_us_a);
        let pulse_us = f64::from(target_qus) / 4.0;
        (self.angle_deg_a + (pulse_us - self.pulse_us_a) * slope_deg_per_us).to_radians()
    }

    /// Target of the neutral pulse, quarter-µs, inside the pulse limits.
    pub fn neutral_target(&self) -> u16 {
        self.clip_target((self.neutral_pulse_us * 4.0).round()).value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn set_target_matches_users_guide() {
        // Pololu Maestro Servo Controller User's Guide, section 5.e "Serial Servo Commands",
        // Set Target example: channel 2 to 1500 µs (6000 quarter-µs = 0x1770).
        assert_eq!(set_target(2, 6000).unwrap(), [0x84, 0x02, 0x70, 0x2E]);
        // Same guide, section 5.c "Command Protocols", compact protocol: servo 0 to 1500 µs.
        assert_eq!(set_target(0, 6000).unwrap(), [0x84, 0x00, 0x70, 0x2E]);
        assert_eq!(set_target(23, MAX_TARGET).unwrap(), [0x84, 23, 0x7F, 0x7F]);
    }

    #[test]
    fn commands_reject_bad_channels_and_targets() {
        assert_eq!(set_target(24, 6000).unwrap_err().to_string(), "channel = 24: must be 0..=23");
        assert_eq!(set_target(0, 16384).unwrap_err().to_string(), "target_qus = 16384: must fit 14 bits (0..=16383)");
        assert!(get_position(24).is_err());
        assert_eq!(get_position(5).unwrap(), [0x90, 5]);
        assert_eq!(get_errors(), [0xA1]);
    }

    #[test]
    fn replies_pair_with_queries_across_chunks() {
        let mut decoder = ReplyDecoder::new();
        assert_eq!(decoder.query(Query::Position { channel: 3 }).unwrap(), [0x90, 3]);
        assert_eq!(decoder.query(Query::Errors).unwrap(), [0xA1]);
        assert!(decoder.query(Query::Position { channel: 30 }).is_err());
        assert_eq!(decoder.outstanding(), 2);
        // Get Position reply: low byte then high byte, 6000 = 0x1770.
        assert!(decoder.feed(&[0x70]).is_empty());
        let replies = decoder.feed(&[0x17, 0x11, 0x01, 0x42]);
        assert_eq!(
            replies,
            vec![
                Ok(Reply::Position { channel: 3, position_qus: 6000 }),
                Ok(Reply::Errors(MaestroErrors(0x0111))),
                Err(ServoError::Unsolicited { byte: 0x42 }),
            ]
        );
        assert_eq!(
            MaestroErrors(0x0111).names(),
            ["serial signal error", "serial protocol error", "script program counter error"]
        );
        assert_eq!(MaestroErrors(0x8000).names(), ["bit 15"]);
        assert!(MaestroErrors::default().is_empty());
    }

    #[test]
    fn reset_and_outstanding_limit() {
        let mut decoder = ReplyDecoder::new();
        for _ in 0..MAX_OUTSTANDING {
            decoder.query(Query::Errors).unwrap();
        }
        assert_eq!(decoder.query(Query::Errors), Err(ServoError::TooManyOutstanding { outstanding: 64, max: 64 }));
        assert!(decoder.feed(&[0x01]).is_empty());
        decoder.reset();
        assert_eq!(decoder.outstanding(), 0);
        assert_eq!(decoder.feed(&[0x02]), vec![Err(ServoError::Unsolicited { byte: 0x02 })]);
    }

    #[test]
    fn calibration_maps_points_and_clips() {
        let cal = MaestroCalibration::default();
        cal.validate().unwrap();
        let at = |deg: f64| cal.angle_to_target(deg.to_radians()).unwrap();
        assert_eq!(at(0.0), Clipped { value: 6000, clipped: false });
        assert_eq!(at(-45.0), Clipped { value: 4000, clipped: false });
        assert_eq!(at(45.0), Clipped { value: 8000, clipped: false });
        assert_eq!(at(60.0), Clipped { value: 8000, clipped: true });
        assert_eq!(at(-60.0), Clipped { value: 4000, clipped: true });
        assert_eq!(cal.neutral_target(), 6000);
        assert!((cal.target_to_angle(7000) - 22.5_f64.to_radians()).abs() < 1e-12);
        assert!(cal.angle_to_target(f64::NAN).is_err());
    }

    #[test]
    fn calibration_errors_name_field_and_value() {
        let check = |cal: MaestroCalibration| cal.validate().unwrap_err().to_string();
        let base = MaestroCalibration::default();
        assert_eq!(
            check(MaestroCalibration { angle_deg_b: -45.0, ..base }),
            "angle_deg_b = -45: must differ from angle_deg_a"
        );
        assert_eq!(
            check(MaestroCalibration { pulse_us_b: 1000.0, ..base }),
            "pulse_us_b = 1000: must differ from pulse_us_a"
        );
        assert_eq!(
            check(MaestroCalibration { min_pulse_us: 0.0, ..base }),
            "min_pulse_us = 0: must be positive (a target of 0 stops the pulses)"
        );
        assert_eq!(
            check(MaestroCalibration { max_pulse_us: 5000.0, ..base }),
            "max_pulse_us = 5000: must be at most 4095.75 (14-bit target)"
        );
        assert_eq!(
            check(MaestroCalibration { min_pulse_us: 1000.1, max_pulse_us: 1000.2, neutral_pulse_us: 1000.15, ..base }),
            "max_pulse_us = 1000.2: must be at least one quarter-µs above min_pulse_us"
        );
        assert_eq!(
            check(MaestroCalibration { neutral_pulse_us: 2500.0, ..base }),
            "neutral_pulse_us = 2500: must lie within min_pulse_us..=max_pulse_us"
        );
        assert_eq!(check(MaestroCalibration { pulse_us_a: f64::NAN, ..base }), "pulse_us_a = NaN: must be finite");
    }

    proptest! {
        #[test]
        fn reply_decoder_never_panics(
            queries in prop::collection::vec(prop_oneof![
                (0u8..40).prop_map(|channel| Query::Position { channel }),
                Just(Query::Errors),
            ], 0..100),
            bytes in prop::collection::vec(any::<u8>(), 0..400),
            cut in 0usize..400,
        ) {
            let mut decoder = ReplyDecoder::new();
            for query in queries {
                let _ = decoder.query(query);
            }
            let (a, b) = bytes.split_at(cut.min(bytes.len()));
            let before = decoder.outstanding();
            let replies = [decoder.feed(a), decoder.feed(b)].concat();
            prop_assert!(decoder.outstanding() <= MAX_OUTSTANDING);
            let answered = replies.iter().filter(|r| r.is_ok()).count();
            prop_assert_eq!(answered, before - decoder.outstanding());
        }

        #[test]
        fn calibration_round_trips_within_one_unit(
            angle_a in -90.0f64..0.0,
            angle_b in 1.0f64..90.0,
            pulse_a in 500.0f64..1400.0,
            pulse_b in 1600.0f64..2500.0,
            reversed in any::<bool>(),
            target in 2000u16..10000,
            angle_deg in -120.0f64..120.0,
        ) {
            let (pulse_a, pulse_b) = if reversed { (pulse_b, pulse_a) } else { (pulse_a, pulse_b) };
            let cal = MaestroCalibration {
                angle_deg_a: angle_a, pulse_us_a: pulse_a, angle_deg_b: angle_b, pulse_us_b: pulse_b,
                min_pulse_us: 500.0, max_pulse_us: 2500.0, neutral_pulse_us: 1500.0,
            };
            cal.validate().unwrap();
            let back = cal.angle_to_target(cal.target_to_angle(target)).unwrap();
            prop_assert!(!back.clipped);
            prop_assert!(back.value.abs_diff(target) <= 1);
            let command = cal.angle_to_target(angle_deg.to_radians()).unwrap();
            prop_assert!((2000..=10000).contains(&command.value));
            if !command.clipped {
                let one_unit_rad = (cal.target_to_angle(1) - cal.target_to_angle(0)).abs();
                prop_assert!((cal.target_to_angle(command.value) - angle_deg.to_radians()).abs() <= 0.5 * one_unit_rad + 1e-12);
            }
        }
    }
}
