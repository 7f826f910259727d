//! Dynamixel Protocol 1.0 packets: encoding, decoding and status error bits.
//!
//! Both packet kinds share one frame, `FF FF ID LEN X PARAMS.. CHK`, where
//! `LEN` counts `X`, the parameters and `CHK`, and
//! `CHK = !(ID + LEN + X + sum(PARAMS)) & 0xFF`. `X` is the instruction in an
//! instruction packet and the error bits in a status packet.

mod decode;
mod status_errors;

pub use decode::{decode_instruction, decode_status, DecodeError, Decoded};
pub use status_errors::StatusErrors;

use thiserror::Error;

/// The two header bytes every packet starts with.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// Broadcast ID: every servo executes the instruction and none answers.
pub const BROADCAST_ID: u8 = 0xFE;
/// Highest ID a single servo can have.
pub const MAX_SERVO_ID: u8 = 0xFD;
/// Most parameter bytes a packet can carry (`LEN` is one byte and counts two more).
pub const MAX_PARAMS: usize = 253;

/// An instruction code of Protocol 1.0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Instruction {
    /// Ask for a status packet; changes nothing.
    Ping = 0x01,
    /// Read `len` bytes of the control table from an address.
    Read = 0x02,
    /// Write bytes into the control table from an address.
    Write = 0x03,
    /// Like [`Instruction::Write`], but held until [`Instruction::Action`].
    RegWrite = 0x04,
    /// Execute the write registered by [`Instruction::RegWrite`].
    Action = 0x05,
    /// Restore the factory control table (including ID 1).
    Reset = 0x06,
    /// Write the same addresses of several servos in one broadcast packet.
    SyncWrite = 0x83,
}

impl Instruction {
    /// The instruction with this code, if there is one.
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0x01 => Self::Ping,
            0x02 => Self::Read,
            0x03 => Self::Write,
            0x04 => Self::RegWrite,
            0x05 => Self::Action,
            0x06 => Self::Reset,
            0x83 => Self::SyncWrite,
            _ => return None,
        })
    }

    /// The code sent on the wire.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// The Protocol 1.0 checksum of the bytes between `LEN`'s predecessor (`ID`)
/// and the checksum itself.
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

/// Formats bytes as upper-case hex separated by spaces, e.g. `FF FF 01 02 01 FB`.
pub fn to_hex(bytes: &[u8]) -> String {
    let hex: Vec<String> = bytes.iter().map(|b| format!("{b:02X}")).collect();
    hex.join(" ")
}

/// Why an instruction packet could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EncodeError {
    /// The ID is `0xFF`, which would read as a header byte.
    #[error("servo ID {0:#04x} is not valid (0..=253, or 254 for broadcast)")]
    InvalidId(u8),
    /// More than [`MAX_PARAMS`] parameter bytes.
    #[error("{0} parameter bytes do not fit a packet (at most 253)")]
    TooLong(usize),
    /// A sync write needs at least one servo and at least one data byte.
    #[error("sync write needs at least one servo and one data byte")]
    EmptySyncWrite,
    /// The servos of a sync write must all get the same number of bytes.
    #[error("sync write: servo {id} has {actual} data bytes, the first servo has {expected}")]
    SyncWriteLength {
        /// The servo whose data length differs.
        id: u8,
        /// Length of the first servo's data.
        expected: usize,
        /// Length of this servo's data.
        actual: usize,
    },
}

/// A validated instruction packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstructionPacket {
    id: u8,
    instruction: Instruction,
    params: Vec<u8>,
}

impl InstructionPacket {
    /// A packet with any instruction and parameters.
    pub fn new(id: u8, instruction: Instruction, params: Vec<u8>) -> Result<Self, EncodeError> {
        if id == 0xFF {
            return Err(EncodeError::InvalidId(id));
        }
        if params.len() > MAX_PARAMS {
            return Err(EncodeError::TooLong(params.len()));
        }
        Ok(Self {
            id,
            instruction,
            params,
        })
    }

    /// PING `id`.
    pub fn ping(id: u8) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::Ping, Vec::new())
    }

    /// READ `len` bytes from `address` of servo `id`.
    pub fn read(id: u8, address: u8, len: u8) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::Read, vec![address, len])
    }

    /// WRITE `data` at `address` of servo `id`.
    pub fn write(id: u8, address: u8, data: &[u8]) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::Write, Self::address_and(address, data))
    }

    /// REG_WRITE `data` at `address` of servo `id`, executed on ACTION.
    pub fn reg_write(id: u8, address: u8, data: &[u8]) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::RegWrite, Self::address_and(address, data))
    }

    /// ACTION: execute registered writes (usually sent to [`BROADCAST_ID`]).
    pub fn action(id: u8) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::Action, Vec::new())
    }

    /// RESET servo `id` to factory defaults.
    pub fn reset(id: u8) -> Result<Self, EncodeError> {
        Self::new(id, Instruction::Reset, Vec::new())
    }

    /// SYNC_WRITE: one broadcast packet writing each servo's `data` at `address`.
    pub fn sync_write<D: AsRef<[u8]>>(
        address: u8,
        entries: &[(u8, D)],
    ) -> Result<Self, EncodeError> {
        let data_len = entries
            .first()
            .map(|(_, d)| d.as_ref().len())
            .filter(|&n| n > 0)
            .ok_or(EncodeError::EmptySyncWrite)?;
        let mut params = Vec::with_capacity(2 + entries.len() * (data_len + 1));
        params.push(address);
        params.push(u8::try_from(data_len).map_err(|_| EncodeError::TooLong(data_len))?);
        for (id, data) in entries {
            let data = data.as_ref();
            if data.len() != data_len {
                return Err(EncodeError::SyncWriteLength {
                    id: *id,
                    expected: data_len,
                    actual: data.len(),
                });
            }
            if *id > MAX_SERVO_ID {
                return Err(EncodeError::InvalidId(*id));
            }
            params.push(*id);
            params.extend_from_slice(data);
        }
        Self::new(BROADCAST_ID, Instruction::SyncWrite, params)
    }

    fn address_and(address: u8, data: &[u8]) -> Vec<u8> {
        let mut params = Vec::with_capacity(1 + data.len());
        params.push(address);
        params.extend_from_slice(data);
        params
    }

    /// The addressed servo ID (or [`BROADCAST_ID`]).
    pub fn id(&self) -> u8 {
        self.id
    }

    /// The instruction.
    pub fn instruction(&self) -> Instruction {
        self.instruction
    }

    /// The parameter bytes.
    pub fn params(&self) -> &[u8] {
        &self.params
    }

    /// The bytes on the wire, header and checksum included.
    pub fn to_bytes(&self) -> Vec<u8> {
        frame(self.id, self.instruction.code(), &self.params)
    }
}

/// A decoded status packet. Error bits are data here; [`crate::Bus`] turns them
/// into [`crate::ServoError::Status`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StatusPacket {
    /// The answering servo.
    pub id: u8,
    /// The error bits it reported.
    pub errors: StatusErrors,
    /// The parameter bytes (the data of a READ).
    pub params: Vec<u8>,
}

impl StatusPacket {
    /// The bytes on the wire, header and checksum included.
    pub fn to_bytes(&self) -> Vec<u8> {
        frame(self.id, self.errors.bits(), &self.params)
    }
}

fn frame(id: u8, code: u8, params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(6 + params.len());
    out.extend_from_slice(&HEADER);
    // why: constructors cap params at MAX_PARAMS, so LEN always fits a byte.
    out.extend_from_slice(&[id, (params.len() + 2) as u8, code]);
    out.extend_from_slice(params);
    out.push(checksum(&out[2..]));
    out
}
