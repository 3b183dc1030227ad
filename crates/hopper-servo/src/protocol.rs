//! The registry of servo protocols: for each, its name, its default baud rate, whether its
//! position read-back measures the shaft, which address it takes, and how its driver is built.
//! `hopper.servo` (its `open`, and `python -m hopper.servo`'s flags) reads the names, baud rates
//! and read-back defaults from here.
//!
//! # Adding a protocol
//! Two files and their registration: the sans-I/O codec (`src/my_servo.rs`, `pub mod my_servo;`
//! in `lib.rs`), and the driver with its `pub const PROTOCOL: Protocol` (`src/driver/my_servo.rs`,
//! `pub mod my_servo;` in `driver/mod.rs`), listed by one line in [`PROTOCOLS`]. Python then
//! offers it with no change (an address other than `servo_id` or `channel` also needs its keyword
//! in `hopper.servo.open`).

use serde::de::DeserializeOwned;

use crate::driver::{self, Driver, Patience};
use crate::Fault;

/// What a protocol's driver is built from: the settings every protocol is given.
#[derive(Debug, Clone, Copy)]
pub struct DriverSettings<'a> {
    /// The servo's address on its bus: a Dynamixel id, a Maestro channel.
    pub address: u8,
    /// The protocol's calibration, a JSON object of its fields (`None`: its defaults).
    pub calibration_json: Option<&'a str>,
    /// How long to wait for a reply and how often to ask again.
    pub patience: Patience,
    /// Whether to read the position back after every sample.
    pub read_back: bool,
    /// Whether the servo answers every write (Dynamixel Status Return Level 2); protocols that
    /// never acknowledge writes ignore it.
    pub acks: bool,
}

/// One servo protocol hopper speaks.
#[derive(Clone, Copy)]
pub struct Protocol {
    /// Its name, as `hopper.servo.open(protocol=…)` and `--protocol` take it.
    pub name: &'static str,
    /// Baud rate used when none is given, bit/s.
    pub default_baud: u32,
    /// Whether its read-back measures the shaft's position, and so is on by default.
    pub read_back: bool,
    /// The keyword of `hopper.servo.open` that gives its address: `servo_id` or `channel`.
    pub address: &'static str,
    /// Builds its driver: validates the calibration and the address; errors are
    /// [`Fault::Config`] naming the field.
    pub open: fn(&DriverSettings<'_>) -> Result<Box<dyn Driver>, Fault>,
}

impl std::fmt::Debug for Protocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Protocol")
            .field("name", &self.name)
            .field("default_baud", &self.default_baud)
            .field("read_back", &self.read_back)
            .field("address", &self.address)
            .finish_non_exhaustive()
    }
}

/// Every protocol, in the order they are offered (the first is the default where one is needed).
pub const PROTOCOLS: &[Protocol] = &[driver::dynamixel::PROTOCOL, driver::maestro::PROTOCOL];

/// The protocol named `name`; an error naming it and the known ones otherwise.
pub fn find(name: &str) -> Result<&'static Protocol, Fault> {
    PROTOCOLS.iter().find(|p| p.name == name).ok_or_else(|| {
        let known: Vec<String> = PROTOCOLS.iter().map(|p| format!("{:?}", p.name)).collect();
        Fault::Config(format!("protocol = {name:?}: expected {}", known.join(" or ")))
    })
}

/// A protocol's calibration from an optional JSON object of its fields, or its default; the
/// error names the protocol.
pub(crate) fn calibration<T: Default + DeserializeOwned>(protocol: &str, json: Option<&str>) -> Result<T, Fault> {
    match json {
        None => Ok(T::default()),
        Some(text) => serde_json::from_str(text).map_err(|e| Fault::Config(format!("{protocol} calibration: {e}"))),
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    fn settings(calibration_json: Option<&str>) -> DriverSettings<'_> {
        let patience = Patience { timeout: Duration::from_millis(10), retries: 0 };
        DriverSettings { address: 1, calibration_json, patience, read_back: false, acks: true }
    }

    #[test]
    fn names_are_unique_and_found() {
        let names: Vec<&str> = PROTOCOLS.iter().map(|p| p.name).collect();
        assert_eq!(names, ["dynamixel", "maestro"]);
        for p in PROTOCOLS {
            assert_eq!(find(p.name).unwrap().name, p.name);
            assert!(p.default_baud > 0 && ["servo_id", "channel"].contains(&p.address), "{p:?}");
        }
        // Only the Dynamixel measures the shaft: the Maestro reports the pulse it sends.
        assert!(find("dynamixel").unwrap().read_back && !find("maestro").unwrap().read_back);
    }

    #[test]
    fn an_unknown_name_is_refused_naming_it_and_the_known_ones() {
        let Err(Fault::Config(m)) = find("herkulex") else { panic!("an unknown protocol was found") };
        assert_eq!(m, r#"protocol = "herkulex": expected "dynamixel" or "maestro""#);
    }

    #[test]
    fn each_driver_describes_itself_and_checks_its_calibration() {
        let d = (find("dynamixel").unwrap().open)(&settings(None)).unwrap();
        assert_eq!(d.describe(), "Dynamixel id 1");
        let m = (find("maestro").unwrap().open)(&settings(None)).unwrap();
        assert_eq!(m.describe(), "Maestro channel 1");
        for p in PROTOCOLS {
            let Err(Fault::Config(e)) = (p.open)(&settings(Some(r#"{"colour": 1}"#))) else {
                panic!("{}: an unknown calibration field was accepted", p.name)
            };
            assert!(e.starts_with(&format!("{} calibration: ", p.name)) && e.contains("colour"), "{e}");
        }
    }
}
