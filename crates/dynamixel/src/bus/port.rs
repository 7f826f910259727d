//! The [`Port`] a bus talks through, and the real links behind it: a serial
//! port and any timed stream.

use std::io::{self, Read, Write};
use std::time::Duration;

use super::{BusConfig, ServoError};

/// The AX-12A's factory baud rate, 1 Mbps.
pub const DEFAULT_BAUD: u32 = 1_000_000;

/// A byte link to the servos.
///
/// A read that returns `Ok(0)`, or fails with [`io::ErrorKind::TimedOut`] or
/// [`io::ErrorKind::WouldBlock`], means no byte arrived within the timeout.
pub trait Port: Read + Write {
    /// Sets how long one read may wait for a byte.
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()>;
    /// Discards received bytes not read yet.
    fn clear_input(&mut self) -> io::Result<()>;
}

impl Port for Box<dyn serialport::SerialPort> {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        serialport::SerialPort::set_timeout(self.as_mut(), timeout).map_err(io::Error::from)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.clear(serialport::ClearBuffer::Input)
            .map_err(io::Error::from)
    }
}

/// Opens a serial port (8N1, no flow control) at any baud rate, e.g. [`DEFAULT_BAUD`].
pub fn open_serial(path: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>, ServoError> {
    serialport::new(path, baud)
        .timeout(BusConfig::default().timeout)
        .open()
        .map_err(|source| ServoError::Open {
            path: path.to_owned(),
            source,
        })
}

/// A [`Port`] over any `Read + Write` stream, which must itself bound how long
/// a read blocks (a timed or non-blocking stream). Timeouts and clearing are no-ops.
#[derive(Debug, Default)]
pub struct IoPort<S>(pub S);

impl<S: Read> Read for IoPort<S> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}

impl<S: Write> Write for IoPort<S> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

impl<S: Read + Write> Port for IoPort<S> {
    fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }

    fn clear_input(&mut self) -> io::Result<()> {
        Ok(())
    }
}
