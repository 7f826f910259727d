//! Decoding: finding a checksummed frame in received bytes and reading it as a
//! status or an instruction packet.

use thiserror::Error;

use super::{checksum, Instruction, InstructionPacket, StatusErrors, StatusPacket};

/// What a decoder found at the front of a byte buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decoded<T> {
    /// A complete, valid packet.
    Complete {
        /// The packet.
        packet: T,
        /// Bytes at the front of the buffer used up, leading garbage included.
        consumed: usize,
    },
    /// No complete packet yet: append bytes and decode again.
    NeedMore {
        /// Leading garbage bytes that can be dropped already.
        consumed: usize,
    },
    /// A framed but invalid packet.
    Invalid {
        /// What is wrong with it.
        error: DecodeError,
        /// Bytes to drop before decoding again.
        consumed: usize,
    },
}

/// Why bytes are not a valid packet.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// The checksum byte disagrees with the packet's contents.
    #[error("packet from ID {id} has checksum {actual:#04x}, expected {expected:#04x}")]
    BadChecksum {
        /// ID byte of the packet.
        id: u8,
        /// Checksum computed from the contents.
        expected: u8,
        /// Checksum byte received.
        actual: u8,
    },
    /// `LEN` is below 2, the smallest possible.
    #[error("packet from ID {id} has length byte {length}, at least 2 expected")]
    BadLength {
        /// ID byte of the packet.
        id: u8,
        /// The length byte.
        length: u8,
    },
    /// A status packet came from another servo than the one asked.
    #[error("status packet from ID {actual}, expected ID {expected}")]
    WrongId {
        /// The servo that was asked.
        expected: u8,
        /// The ID in the packet.
        actual: u8,
    },
    /// The input ended inside a packet (reported by callers that know it ended).
    #[error("input ended {received} bytes into a packet")]
    Truncated {
        /// Bytes of the packet received, header included.
        received: usize,
    },
    /// The input ended with bytes but no packet header at all.
    #[error("{received} bytes received without a packet header")]
    Garbage {
        /// Bytes received.
        received: usize,
    },
    /// A status packet carried another number of data bytes than asked for.
    #[error("status packet has {actual} data bytes, expected {expected}")]
    WrongParamCount {
        /// Data bytes asked for.
        expected: usize,
        /// Data bytes received.
        actual: usize,
    },
    /// An instruction packet with an unknown instruction code.
    #[error("packet for ID {id} has unknown instruction {code:#04x}")]
    UnknownInstruction {
        /// ID byte of the packet.
        id: u8,
        /// The instruction byte.
        code: u8,
    },
}

/// A checksummed frame found in a buffer: `(id, code, params)` and its end.
type RawFrame<'a> = (u8, u8, &'a [u8]);

fn decode_frame(buf: &[u8]) -> Decoded<RawFrame<'_>> {
    // Find `FF FF ID` with ID != FF: in a run of FFs the header is its last two.
    let mut start = 0;
    loop {
        let Some(offset) = buf[start..].iter().position(|&b| b == 0xFF) else {
            return Decoded::NeedMore {
                consumed: buf.len(),
            };
        };
        start += offset;
        match (buf.get(start + 1), buf.get(start + 2)) {
            (None, _) | (Some(0xFF), None) => return Decoded::NeedMore { consumed: start },
            (Some(0xFF), Some(0xFF)) => start += 1,
            (Some(0xFF), Some(_)) => break,
            (Some(_), _) => start += 2,
        }
    }
    let id = buf[start + 2];
    let Some(&length) = buf.get(start + 3) else {
        return Decoded::NeedMore { consumed: start };
    };
    if length < 2 {
        return Decoded::Invalid {
            error: DecodeError::BadLength { id, length },
            consumed: start + 2,
        };
    }
    let end = start + 4 + usize::from(length);
    let Some(packet) = buf.get(start..end) else {
        return Decoded::NeedMore { consumed: start };
    };
    let expected = checksum(&packet[2..packet.len() - 1]);
    let actual = packet[packet.len() - 1];
    if expected != actual {
        return Decoded::Invalid {
            error: DecodeError::BadChecksum {
                id,
                expected,
                actual,
            },
            consumed: end,
        };
    }
    Decoded::Complete {
        packet: (id, packet[4], &packet[5..packet.len() - 1]),
        consumed: end,
    }
}

/// Decodes a status packet at the front of `buf`, skipping leading garbage.
///
/// With `expected_id`, a packet from another ID is [`DecodeError::WrongId`].
pub fn decode_status(buf: &[u8], expected_id: Option<u8>) -> Decoded<StatusPacket> {
    match decode_frame(buf) {
        Decoded::Complete {
            packet: (id, errors, params),
            consumed,
        } => match expected_id {
            Some(expected) if expected != id => Decoded::Invalid {
                error: DecodeError::WrongId {
                    expected,
                    actual: id,
                },
                consumed,
            },
            _ => Decoded::Complete {
                packet: StatusPacket {
                    id,
                    errors: StatusErrors::from_bits(errors),
                    params: params.to_vec(),
                },
                consumed,
            },
        },
        Decoded::NeedMore { consumed } => Decoded::NeedMore { consumed },
        Decoded::Invalid { error, consumed } => Decoded::Invalid { error, consumed },
    }
}

/// Decodes an instruction packet at the front of `buf`, skipping leading garbage
/// (what a servo, or [`crate::ServoEmulator`], does with its input).
pub fn decode_instruction(buf: &[u8]) -> Decoded<InstructionPacket> {
    match decode_frame(buf) {
        Decoded::Complete {
            packet: (id, code, params),
            consumed,
        } => match Instruction::from_code(code) {
            Some(instruction) => Decoded::Complete {
                packet: InstructionPacket {
                    id,
                    instruction,
                    params: params.to_vec(),
                },
                consumed,
            },
            None => Decoded::Invalid {
                error: DecodeError::UnknownInstruction { id, code },
                consumed,
            },
        },
        Decoded::NeedMore { consumed } => Decoded::NeedMore { consumed },
        Decoded::Invalid { error, consumed } => Decoded::Invalid { error, consumed },
    }
}
