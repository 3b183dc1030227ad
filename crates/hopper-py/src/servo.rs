//! `hopper._hopper` servo binding: the Python face of `hopper-servo`, which streams the hip target
//! of MODEL.md §3 to a real servo over a serial port (or to a dry-run file), reading the position
//! back where the protocol allows.
//!
//! The Python package `hopper.servo` wraps [`ServoPort`] in a context manager and turns the run's
//! dictionary into a `ServoLog`. The streaming loop runs with the GIL released and looks for
//! KeyboardInterrupt between samples; whatever ends a run, the servo is made safe (Dynamixel
//! torque off, Maestro neutral pulse).

use std::sync::Mutex;
use std::time::Duration;

use numpy::IntoPyArray;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_servo::driver::{Driver, Patience};
use hopper_servo::link::{DryRunLink, Link, SerialLink};
use hopper_servo::player::{self, Outcome, Plan};
use hopper_servo::protocol::{DriverSettings, PROTOCOLS};
use hopper_servo::schedule::{HipSchedule, SafetyLimits};
use hopper_servo::{Fault, Stop};

use crate::error::{Error, Result};

pyo3::create_exception!(
    _hopper,
    ServoError,
    PyOSError,
    "A servo or its serial port failed: no such port, port gone mid-stream, or one of the \
     subclasses ServoTimeoutError, ServoProtocolError, ServoFaultError."
);
pyo3::create_exception!(
    _hopper,
    ServoTimeoutError,
    ServoError,
    "The servo did not answer within the reply timeout, after every retry."
);
pyo3::create_exception!(
    _hopper,
    ServoProtocolError,
    ServoError,
    "The servo's replies stayed damaged or malformed (bad CRC, bad framing), after every retry."
);
pyo3::create_exception!(
    _hopper,
    ServoFaultError,
    ServoError,
    "The servo reported an error (Dynamixel error byte or hardware alert, Maestro error register)."
);

/// A servo fault raises its own exception class; bad configuration is a `ValueError`.
impl From<Fault> for Error {
    fn from(fault: Fault) -> Error {
        Error::Python(match fault {
            Fault::Config(m) => PyValueError::new_err(m),
            Fault::Port(m) => ServoError::new_err(m),
            Fault::Timeout(m) => ServoTimeoutError::new_err(m),
            Fault::Protocol(m) => ServoProtocolError::new_err(m),
            Fault::Device(m) => ServoFaultError::new_err(m),
        })
    }
}

/// What ended a run: a fault's exception, or the interrupt (KeyboardInterrupt) re-raised as is.
impl From<Stop<PyErr>> for Error {
    fn from(stop: Stop<PyErr>) -> Error {
        match stop {
            Stop::Fault(fault) => fault.into(),
            Stop::Interrupted(e) => Error::Python(e),
        }
    }
}

/// A schedule or safety limit refused by the codecs: a `ValueError`.
impl From<hopper_servo::ServoError> for Error {
    fn from(e: hopper_servo::ServoError) -> Error {
        Error::value(e.to_string())
    }
}

/// An open link and the driver speaking over it.
struct Session {
    link: Box<dyn Link>,
    driver: Box<dyn Driver>,
    protocol: &'static str,
}

/// One servo on a serial port (or a dry-run file), ready to play policies.
///
/// Made by `hopper.servo.open`; use that, not this class.
#[pyclass(module = "hopper._hopper", frozen)]
pub struct ServoPort {
    session: Mutex<Option<Session>>,
    description: String,
}

fn seconds(field: &str, value: f64) -> Result<Duration> {
    if value.is_finite() && value > 0.0 && value <= 10.0 {
        Ok(Duration::from_secs_f64(value))
    } else {
        Err(Error::value(format!("{field} = {value}: must be a positive number of seconds, at most 10")))
    }
}

impl ServoPort {
    fn with_session<T>(&self, f: impl FnOnce(&mut Session) -> Result<T, Fault>) -> Result<T> {
        let mut guard = self
            .session
            .try_lock()
            .map_err(|_| ServoError::new_err(format!("{}: busy in another thread", self.description)))?;
        let session = guard.as_mut().ok_or_else(|| ServoError::new_err(format!("{}: closed", self.description)))?;
        Ok(f(session)?)
    }
}

#[pymethods]
impl ServoPort {
    /// Opens `port` (or the dry-run file `dry_run`) and checks the servo answers.
    ///
    /// `protocol`: a name of `hopper-servo`'s registry (`SERVO_PROTOCOLS`): "dynamixel"
    /// (`address` = servo id) or "maestro" (`address` = channel);
    /// `baudrate` in bit/s; `calibration_json`: a JSON object of the protocol's calibration
    /// fields (None: defaults); `timeout_s`: longest wait for one reply, s; `retries`: extra
    /// attempts after a late or damaged reply; `read_back`: read the position after every
    /// sample; `acks`: Dynamixel WRITEs are answered (Status Return Level 2).
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (protocol, port, dry_run, baudrate, address, calibration_json, timeout_s, retries, read_back, acks))]
    fn new(
        py: Python<'_>,
        protocol: &str,
        port: Option<String>,
        dry_run: Option<std::path::PathBuf>,
        baudrate: u32,
        address: u8,
        calibration_json: Option<&str>,
        timeout_s: f64,
        retries: u32,
        read_back: bool,
        acks: bool,
    ) -> Result<Self> {
        let patience = Patience { timeout: seconds("timeout_s", timeout_s)?, retries };
        if retries > 100 {
            return Err(Error::value(format!("retries = {retries}: at most 100")));
        }
        let protocol = hopper_servo::protocol::find(protocol)?;
        let settings = DriverSettings { address, calibration_json, patience, read_back, acks };
        let driver = (protocol.open)(&settings)?;
        let (protocol, what) = (protocol.name, driver.describe());
        let link: Box<dyn Link> = match (port, dry_run) {
            (Some(path), None) => Box::new(py.detach(|| SerialLink::open(&path, baudrate))?),
            (None, Some(path)) => Box::new(DryRunLink::create(&path, &format!("{what}, {baudrate} baud"))?),
            _ => return Err(Error::value("give exactly one of port (a serial device) and dry_run (a file path)")),
        };
        let description = format!("{what} on {}", link.name());
        let mut session = Session { link, driver, protocol };
        py.detach(|| session.driver.connect(session.link.as_mut()))?;
        Ok(Self { session: Mutex::new(Some(session)), description })
    }

    /// Words for the servo and its port, e.g. `Dynamixel id 1 on /dev/ttyUSB0 at 1000000 baud`.
    #[getter]
    fn description(&self) -> String {
        self.description.clone()
    }

    /// Plays eq. 5 through the policy's `frequencies_hz` (Hz, one per motor cycle) with offset
    /// `offset_rad`, amplitude `amplitude_rad` and phase `phase_rad` (rad) at `rate_hz` (Hz),
    /// within the angle limits `min_angle_rad..=max_angle_rad` (rad) and `max_rate_rad_s`
    /// (rad/s). Returns the run as a dict of numpy arrays and scalars; on failure raises with
    /// that dict as the exception's `log` attribute.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (frequencies_hz, amplitude_rad, offset_rad, phase_rad, rate_hz, min_angle_rad, max_angle_rad, max_rate_rad_s))]
    fn play<'py>(
        &self,
        py: Python<'py>,
        frequencies_hz: Vec<f64>,
        amplitude_rad: f64,
        offset_rad: f64,
        phase_rad: f64,
        rate_hz: f64,
        min_angle_rad: f64,
        max_angle_rad: f64,
        max_rate_rad_s: f64,
    ) -> Result<Bound<'py, PyDict>> {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 5000.0) {
            return Err(Error::value(format!("rate_hz = {rate_hz}: must be positive, at most 5000")));
        }
        let schedule = HipSchedule::new(offset_rad, amplitude_rad, phase_rad, &frequencies_hz, rate_hz)?;
        let limits = SafetyLimits { min_angle_rad, max_angle_rad, max_rate_rad_s };
        limits.validate()?;
        let plan = Plan { schedule, limits, rate_hz };
        let (outcome, protocol, retries) = self.with_session(|s| {
            let mut check = || Python::attach(|py| py.check_signals());
            let retries_before = s.driver.retries_used();
            let outcome = py.detach(|| player::play(s.link.as_mut(), s.driver.as_mut(), &plan, &mut check));
            Ok((outcome, s.protocol, s.driver.retries_used() - retries_before))
        })?;
        let log = log_dict(py, &outcome, protocol, &self.description, retries, &plan, &frequencies_hz)?;
        match outcome.result {
            Ok(()) => Ok(log),
            Err(stop) => {
                log.set_item("error", stop.message())?;
                let err = PyErr::from(Error::from(stop));
                err.value(py).setattr("log", &log)?;
                Err(err.into())
            }
        }
    }

    /// The present position: `(raw, theta1_rad)`, or None where it cannot be read (dry run,
    /// Maestro channel sending no pulses). Does not move the servo.
    fn read_position(&self, py: Python<'_>) -> Result<Option<(i64, f64)>> {
        self.with_session(|s| {
            let reading = py.detach(|| s.driver.read_position(s.link.as_mut()))?;
            Ok(reading.map(|r| (r.raw, r.angle_rad)))
        })
    }

    /// Makes the servo safe now (Dynamixel torque off, Maestro neutral pulse).
    fn release(&self, py: Python<'_>) -> Result<()> {
        self.with_session(|s| py.detach(|| s.driver.release(s.link.as_mut())))
    }

    /// Closes the port (or dry-run file). Later calls raise `ServoError`; closing twice is fine.
    fn close(&self, py: Python<'_>) -> Result<()> {
        let mut guard = self
            .session
            .try_lock()
            .map_err(|_| ServoError::new_err(format!("{}: busy in another thread", self.description)))?;
        match guard.take() {
            Some(mut session) => Ok(py.detach(|| session.link.flush())?),
            None => Ok(()),
        }
    }

    /// True once closed.
    #[getter]
    fn closed(&self) -> bool {
        self.session.lock().map_or(true, |s| s.is_none())
    }
}

/// The run as a Python dict: numpy arrays per sample and the run's settings and counters.
fn log_dict<'py>(
    py: Python<'py>,
    outcome: &Outcome<PyErr>,
    protocol: &str,
    description: &str,
    retries: u64,
    plan: &Plan,
    frequencies_hz: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let tr = &outcome.trace;
    d.set_item("sample", tr.sample.clone().into_pyarray(py))?;
    d.set_item("t", tr.t.clone().into_pyarray(py))?;
    d.set_item("requested", tr.requested.clone().into_pyarray(py))?;
    d.set_item("target", tr.target.clone().into_pyarray(py))?;
    d.set_item("target_raw", tr.target_raw.clone().into_pyarray(py))?;
    d.set_item("measured", tr.measured.clone().into_pyarray(py))?;
    d.set_item("measured_raw", tr.measured_raw.clone().into_pyarray(py))?;
    d.set_item("late", tr.late.clone().into_pyarray(py))?;
    d.set_item("cycle", tr.cycle.clone().into_pyarray(py))?;
    d.set_item("clipped", tr.clipped.clone().into_pyarray(py))?;
    d.set_item("protocol", protocol)?;
    d.set_item("device", description)?;
    d.set_item("rate_hz", plan.rate_hz)?;
    d.set_item("frequencies_hz", frequencies_hz.to_vec())?;
    d.set_item("min_angle_rad", plan.limits.min_angle_rad)?;
    d.set_item("max_angle_rad", plan.limits.max_angle_rad)?;
    d.set_item("max_rate_rad_s", plan.limits.max_rate_rad_s)?;
    d.set_item("start_rad", outcome.start_rad)?;
    d.set_item("start_from", outcome.start_from.as_str())?;
    d.set_item("clipped_count", outcome.clipped)?;
    d.set_item("skipped", outcome.skipped)?;
    d.set_item("retries", retries)?;
    d.set_item("release_error", outcome.release_error.clone())?;
    d.set_item("error", py.None())?;
    Ok(d)
}

/// `SERVO_PROTOCOLS`: `hopper-servo`'s registry as a tuple of dicts, one per protocol in its
/// order: `name`, `default_baudrate` (bit/s), `read_back` (on by default) and `address` (the
/// keyword of `hopper.servo.open` that gives its address).
fn protocols(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyTuple>> {
    let entries = PROTOCOLS
        .iter()
        .map(|p| {
            let d = PyDict::new(py);
            d.set_item("name", p.name)?;
            d.set_item("default_baudrate", p.default_baud)?;
            d.set_item("read_back", p.read_back)?;
            d.set_item("address", p.address)?;
            Ok(d)
        })
        .collect::<PyResult<Vec<_>>>()?;
    pyo3::types::PyTuple::new(py, entries)
}

/// Adds the servo classes, exceptions and the protocol registry to `_hopper`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SERVO_PROTOCOLS", protocols(py)?)?;
    m.add("ServoError", py.get_type::<ServoError>())?;
    m.add("ServoTimeoutError", py.get_type::<ServoTimeoutError>())?;
    m.add("ServoProtocolError", py.get_type::<ServoProtocolError>())?;
    m.add("ServoFaultError", py.get_type::<ServoFaultError>())?;
    m.add_class::<ServoPort>()?;
    Ok(())
}
