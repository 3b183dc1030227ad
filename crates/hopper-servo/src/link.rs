//! The byte pipe to a servo: a real serial port, or a dry-run file that records what would have
//! been sent and when.
//!
//! Both sit behind [`Link`], so the drivers and the streaming loop never know which one they use.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use crate::Fault;

/// Longest a single write may block before the port counts as gone.
pub const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

/// A half-duplex byte pipe with bounded waits: nothing here blocks past a deadline.
pub trait Link: Send {
    /// Words for messages, e.g. `/dev/ttyUSB0 at 1000000 baud`.
    fn name(&self) -> &str;

    /// Sends every byte of `bytes`, or fails within [`WRITE_TIMEOUT`] (port gone or stuck).
    fn send(&mut self, bytes: &[u8]) -> Result<(), Fault>;

    /// Receives whatever arrives before `deadline` into `buf`; `Ok(0)` when nothing did.
    /// Returns early, with the bytes so far, as soon as some arrived.
    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, Fault>;

    /// Drops any bytes received but not yet read (after a damaged or late reply).
    fn discard_input(&mut self) -> Result<(), Fault>;

    /// False when nothing can ever be received (the dry run): drivers then skip every read.
    fn answers(&self) -> bool;

    /// Pushes buffered output to its destination (the dry-run file).
    fn flush(&mut self) -> Result<(), Fault>;
}

/// A serial port opened with the `serialport` crate (8 data bits, no parity, 1 stop bit, no flow
/// control, exclusive access).
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    name: String,
}

impl SerialLink {
    /// Opens `path` at `baudrate` (bit/s). A missing device is a [`Fault::Port`] naming it.
    pub fn open(path: &str, baudrate: u32) -> Result<Self, Fault> {
        let name = format!("{path} at {baudrate} baud");
        let port = serialport::new(path, baudrate)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(WRITE_TIMEOUT)
            .open()
            .map_err(|e| {
                let why = match e.kind() {
                    serialport::ErrorKind::NoDevice => "no such port",
                    serialport::ErrorKind::Io(io::ErrorKind::NotFound) => "no such port",
                    serialport::ErrorKind::Io(io::ErrorKind::PermissionDenied) => {
                        "permission denied (is the user in the dialout group?)"
                    }
                    serialport::ErrorKind::InvalidInput => "invalid settings",
                    _ => "cannot open",
                };
                Fault::Port(format!("{path}: {why}: {e}"))
            })?;
        Ok(Self { port, name })
    }

    fn io_fault(&self, doing: &str, e: &io::Error) -> Fault {
        Fault::Port(format!("{}: {doing} failed ({e}); the port was closed or unplugged", self.name))
    }
}

impl Link for SerialLink {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), Fault> {
        if let Err(e) = self.port.set_timeout(WRITE_TIMEOUT) {
            return Err(Fault::Port(format!("{}: {e}", self.name)));
        }
        // `write_all` retries writes interrupted by a signal.
        self.port.write_all(bytes).map_err(|e| {
            if e.kind() == io::ErrorKind::TimedOut {
                Fault::Port(format!(
                    "{}: write blocked for {} ms; the port is stuck or gone",
                    self.name,
                    WRITE_TIMEOUT.as_millis()
                ))
            } else {
                self.io_fault("write", &e)
            }
        })
    }

    fn receive(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, Fault> {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(0);
            }
            if let Err(e) = self.port.set_timeout(deadline - now) {
                return Err(Fault::Port(format!("{}: {e}", self.name)));
            }
            match self.port.read(buf) {
                Ok(0) => return Err(self.io_fault("read", &io::ErrorKind::UnexpectedEof.into())),
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::TimedOut => return Ok(0),
                // A signal (Ctrl-C) woke the wait: go on until the deadline; the player calls
                // the caller's check (KeyboardInterrupt in Python) between samples.
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.io_fault("read", &e)),
            }
        }
    }

    fn discard_input(&mut self) -> Result<(), Fault> {
        self.port
            .clear(serialport::ClearBuffer::Input)
            .map_err(|e| Fault::Port(format!("{}: clearing input failed: {e}", self.name)))
    }

    fn answers(&self) -> bool {
        true
    }

    fn flush(&mut self) -> Result<(), Fault> {
        Ok(())
    }
}

/// The dry-run backend: every write becomes a line `TIME tx HEX…` of a text file, where TIME is
/// seconds since the link was opened (µs resolution) and HEX the bytes sent. Nothing is ever
/// received.
pub struct DryRunLink {
    out: BufWriter<File>,
    opened: Instant,
    name: String,
}

impl DryRunLink {
    /// Creates (or truncates) `path` and writes a header: two `#` lines naming `what` (protocol
    /// and address) and the columns.
    pub fn create(path: &Path, what: &str) -> Result<Self, Fault> {
        let name = format!("dry run to {}", path.display());
        let fail = |e: io::Error| Fault::Port(format!("{}: {e}", path.display()));
        let mut out = BufWriter::new(File::create(path).map_err(fail)?);
        writeln!(out, "# hopper.servo dry run: {what}").map_err(fail)?;
        writeln!(out, "# time_s direction bytes_hex").map_err(fail)?;
        Ok(Self { out, opened: Instant::now(), name })
    }
}

impl Link for DryRunLink {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), Fault> {
        let t = self.opened.elapsed().as_secs_f64();
        let mut line = format!("{t:.6} tx");
        for b in bytes {
            line.push_str(&format!(" {b:02X}"));
        }
        writeln!(self.out, "{line}").map_err(|e| Fault::Port(format!("{}: {e}", self.name)))
    }

    fn receive(&mut self, _buf: &mut [u8], _deadline: Instant) -> Result<usize, Fault> {
        Ok(0)
    }

    fn discard_input(&mut self) -> Result<(), Fault> {
        Ok(())
    }

    fn answers(&self) -> bool {
        false
    }

    fn flush(&mut self) -> Result<(), Fault> {
        self.out.flush().map_err(|e| Fault::Port(format!("{}: {e}", self.name)))
    }
}
