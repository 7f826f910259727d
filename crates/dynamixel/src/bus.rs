//! A Protocol 1.0 bus master over any [`Port`].

mod dry_run;
mod port;

pub use dry_run::DryRunPort;
pub use port::{open_serial, IoPort, Port, DEFAULT_BAUD};

use std::io;
use std::time::{Duration, Instant};

use thiserror::Error;

use crate::protocol::{
    decode_status, DecodeError, Decoded, EncodeError, Instruction, InstructionPacket, StatusErrors,
    StatusPacket, BROADCAST_ID,
};

/// A failed servo transaction.
#[derive(Debug, Error)]
pub enum ServoError {
    /// No status packet arrived in time, after every retry.
    #[error("servo {id}: no answer after {attempts} attempts")]
    NoAnswer {
        /// The servo asked.
        id: u8,
        /// How many times the packet was sent.
        attempts: u32,
    },
    /// The status packet's checksum was wrong.
    #[error("servo {id}: status packet checksum {actual:#04x}, expected {expected:#04x}")]
    BadChecksum {
        /// The servo asked.
        id: u8,
        /// Checksum computed from the contents.
        expected: u8,
        /// Checksum byte received.
        actual: u8,
    },
    /// The answer was malformed or truncated.
    #[error("servo {id}: malformed answer: {reason}")]
    Malformed {
        /// The servo asked.
        id: u8,
        /// What was wrong.
        reason: DecodeError,
    },
    /// Another servo answered.
    #[error("asked servo {expected}, servo {actual} answered")]
    WrongId {
        /// The servo asked.
        expected: u8,
        /// The ID in the answer.
        actual: u8,
    },
    /// The servo answered with error bits set.
    #[error("servo {id} reported: {errors}")]
    Status {
        /// The servo.
        id: u8,
        /// The bits it set.
        errors: StatusErrors,
    },
    /// The request could not be encoded.
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// The serial port could not be opened.
    #[error("cannot open serial port {path}")]
    Open {
        /// The port's path.
        path: String,
        /// Why.
        source: serialport::Error,
    },
    /// Reading or writing the port failed.
    #[error("servo bus I/O: {0}")]
    Io(#[from] io::Error),
}

impl ServoError {
    fn from_decode(id: u8, error: DecodeError) -> Self {
        match error {
            DecodeError::BadChecksum {
                expected, actual, ..
            } => Self::BadChecksum {
                id,
                expected,
                actual,
            },
            DecodeError::WrongId { expected, actual } => Self::WrongId { expected, actual },
            reason => Self::Malformed { id, reason },
        }
    }

    /// Whether sending the packet again may help (line noise, a lost byte).
    fn is_transient(&self) -> bool {
        match self {
            Self::NoAnswer { .. }
            | Self::BadChecksum { .. }
            | Self::Malformed { .. }
            | Self::WrongId { .. } => true,
            Self::Status { errors, .. } => errors.contains(StatusErrors::CHECKSUM),
            Self::Encode(_) | Self::Open { .. } | Self::Io(_) => false,
        }
    }
}

/// How a [`Bus`] talks to its servos.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusConfig {
    /// How long to wait for a whole status packet.
    pub timeout: Duration,
    /// How many times to resend after a lost or corrupted answer.
    pub retries: u32,
    /// The servos' status return level: at 2 every instruction waits for an
    /// answer; below 2 only PING and READ do. Broadcasts never wait.
    pub status_return_level: u8,
    /// Error bits that do not fail a transaction (e.g. overheating while reading temperature).
    pub tolerated_errors: StatusErrors,
}

impl Default for BusConfig {
    /// 20 ms timeout, 2 retries, status return level 2, no tolerated error.
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(20),
            retries: 2,
            status_return_level: 2,
            tolerated_errors: StatusErrors::empty(),
        }
    }
}

/// A bus master: sends instruction packets and waits for status packets.
#[derive(Debug)]
pub struct Bus<P> {
    port: P,
    config: BusConfig,
    received: Vec<u8>,
}

impl<P: Port> Bus<P> {
    /// A bus over `port`.
    pub fn new(port: P, config: BusConfig) -> Self {
        Self {
            port,
            config,
            received: Vec::new(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// The configuration, to change.
    pub fn config_mut(&mut self) -> &mut BusConfig {
        &mut self.config
    }

    /// The port.
    pub fn port(&self) -> &P {
        &self.port
    }

    /// The port, mutably.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// Gives the port back.
    pub fn into_port(self) -> P {
        self.port
    }

    /// Checks that servo `id` answers.
    pub fn ping(&mut self, id: u8) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::ping(id)?).map(drop)
    }

    /// Reads `len` bytes from `address` of servo `id`.
    pub fn read(&mut self, id: u8, address: u8, len: u8) -> Result<Vec<u8>, ServoError> {
        let packet = InstructionPacket::read(id, address, len)?;
        let status = self
            .transact(&packet)?
            .ok_or(ServoError::NoAnswer { id, attempts: 0 })?;
        if status.params.len() != usize::from(len) {
            return Err(ServoError::Malformed {
                id,
                reason: DecodeError::WrongParamCount {
                    expected: usize::from(len),
                    actual: status.params.len(),
                },
            });
        }
        Ok(status.params)
    }

    /// Reads one byte.
    pub fn read_u8(&mut self, id: u8, address: u8) -> Result<u8, ServoError> {
        Ok(self.read(id, address, 1)?[0])
    }

    /// Reads a little-endian two-byte value.
    pub fn read_u16(&mut self, id: u8, address: u8) -> Result<u16, ServoError> {
        let bytes = self.read(id, address, 2)?;
        Ok(u16::from_le_bytes([bytes[0], bytes[1]]))
    }

    /// Writes `data` at `address` of servo `id` (or every servo, with [`BROADCAST_ID`]).
    pub fn write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::write(id, address, data)?)
            .map(drop)
    }

    /// Writes one byte.
    pub fn write_u8(&mut self, id: u8, address: u8, value: u8) -> Result<(), ServoError> {
        self.write(id, address, &[value])
    }

    /// Writes a little-endian two-byte value.
    pub fn write_u16(&mut self, id: u8, address: u8, value: u16) -> Result<(), ServoError> {
        self.write(id, address, &value.to_le_bytes())
    }

    /// Registers a write that servo `id` executes on [`Bus::action`].
    pub fn reg_write(&mut self, id: u8, address: u8, data: &[u8]) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::reg_write(id, address, data)?)
            .map(drop)
    }

    /// Executes registered writes, usually with [`BROADCAST_ID`] for all at once.
    pub fn action(&mut self, id: u8) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::action(id)?).map(drop)
    }

    /// Resets servo `id` to factory defaults (its ID becomes 1).
    pub fn reset(&mut self, id: u8) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::reset(id)?).map(drop)
    }

    /// Writes each servo's data at `address` in one broadcast packet (no answer).
    pub fn sync_write<D: AsRef<[u8]>>(
        &mut self,
        address: u8,
        entries: &[(u8, D)],
    ) -> Result<(), ServoError> {
        self.transact(&InstructionPacket::sync_write(address, entries)?)
            .map(drop)
    }

    /// [`Bus::sync_write`] of one little-endian two-byte value per servo,
    /// e.g. goal positions from [`crate::RobotCalibration::goal_ticks`].
    pub fn sync_write_u16(&mut self, address: u8, entries: &[(u8, u16)]) -> Result<(), ServoError> {
        let entries: Vec<(u8, [u8; 2])> = entries
            .iter()
            .map(|&(id, value)| (id, value.to_le_bytes()))
            .collect();
        self.sync_write(address, &entries)
    }

    /// Sends `packet`, waits for its status packet if one is due and retries
    /// transient failures. Returns the status packet, or `None` when none is
    /// due (broadcast, or a status return level that skips this instruction).
    pub fn transact(
        &mut self,
        packet: &InstructionPacket,
    ) -> Result<Option<StatusPacket>, ServoError> {
        let bytes = packet.to_bytes();
        let id = packet.id();
        let mut attempts = 0;
        loop {
            attempts += 1;
            self.port.clear_input()?;
            self.port.write_all(&bytes)?;
            self.port.flush()?;
            if !self.answer_due(packet) {
                return Ok(None);
            }
            let result = self.receive(id).and_then(|status| {
                let errors = status.errors.difference(self.config.tolerated_errors);
                if errors.is_empty() {
                    Ok(status)
                } else {
                    Err(ServoError::Status { id, errors })
                }
            });
            match result {
                Err(e) if e.is_transient() && attempts <= self.config.retries => continue,
                Err(ServoError::NoAnswer { id, .. }) => {
                    return Err(ServoError::NoAnswer { id, attempts })
                }
                other => return other.map(Some),
            }
        }
    }

    fn answer_due(&self, packet: &InstructionPacket) -> bool {
        if packet.id() == BROADCAST_ID {
            return false;
        }
        // why: PING and READ are useless unanswered, so they always wait; a
        // servo at level 0 then times out on READ as the level says it should.
        matches!(packet.instruction(), Instruction::Ping | Instruction::Read)
            || self.config.status_return_level >= 2
    }

    fn receive(&mut self, id: u8) -> Result<StatusPacket, ServoError> {
        let deadline = Instant::now() + self.config.timeout;
        let mut total = 0;
        let mut chunk = [0u8; 64];
        self.received.clear();
        loop {
            match decode_status(&self.received, Some(id)) {
                Decoded::Complete { packet, .. } => return Ok(packet),
                Decoded::Invalid { error, .. } => return Err(ServoError::from_decode(id, error)),
                Decoded::NeedMore { consumed } => {
                    self.received.drain(..consumed);
                }
            }
            let remaining = deadline.saturating_duration_since(Instant::now());
            let n = if remaining.is_zero() {
                0
            } else {
                self.port.set_timeout(remaining)?;
                match self.port.read(&mut chunk) {
                    Ok(n) => n,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(e)
                        if matches!(
                            e.kind(),
                            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                        ) =>
                    {
                        0
                    }
                    Err(e) => return Err(e.into()),
                }
            };
            if n == 0 {
                return Err(match (total, self.received.len()) {
                    (0, _) => ServoError::NoAnswer { id, attempts: 1 },
                    (received, 0) => ServoError::Malformed {
                        id,
                        reason: DecodeError::Garbage { received },
                    },
                    (_, received) => ServoError::Malformed {
                        id,
                        reason: DecodeError::Truncated { received },
                    },
                });
            }
            total += n;
            self.received.extend_from_slice(&chunk[..n]);
        }
    }
}
