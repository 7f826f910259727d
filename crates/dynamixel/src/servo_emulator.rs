//! An emulated AX-12A bus: servos that answer instruction packets from their
//! own control tables, in memory ([`EmulatedPort`]) or behind any stream
//! ([`ServoEmulator::serve`]).
//!
//! There is no physics: a simulation reads [`ServoEmulator::goal_position`]
//! and writes back [`ServoEmulator::set_present_position`].

mod port;
mod servo;

pub use port::EmulatedPort;

use std::io::{self, Read, Write};

use crate::ax12;
use crate::protocol::{
    decode_instruction, DecodeError, Decoded, InstructionPacket, StatusErrors, StatusPacket,
    BROADCAST_ID,
};
use servo::Servo;

/// Firmware version the emulated servos report.
pub const EMULATED_FIRMWARE_VERSION: u8 = 24;

/// A misbehaviour injected into one emulated servo.
///
/// All but [`Fault::Silent`] execute instructions normally and only spoil the answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fault {
    /// Unplugged: executes nothing and never answers.
    Silent,
    /// Adds these error bits to every status packet.
    ErrorBits(StatusErrors),
    /// Status packets carry a wrong checksum.
    CorruptChecksum,
    /// Only the first this many bytes of each status packet are sent.
    Truncate(usize),
    /// Status packets carry this ID instead.
    AnswerAs(u8),
    /// These bytes are sent instead of each status packet.
    Raw(Vec<u8>),
}

/// Emulated AX-12A servos sharing one bus.
///
/// Servos are found by the ID in their control table, so writing
/// [`ax12::ID`] or a RESET (which sets ID 1) moves a servo; several servos
/// with one ID all execute and all answer, colliding as on a real bus.
#[derive(Debug, Clone, Default)]
pub struct ServoEmulator {
    servos: Vec<Servo>,
    input: Vec<u8>,
    packets_received: usize,
}

impl ServoEmulator {
    /// Servos with factory tables and these IDs.
    pub fn new(ids: impl IntoIterator<Item = u8>) -> Self {
        Self {
            servos: ids.into_iter().map(Servo::new).collect(),
            ..Self::default()
        }
    }

    /// The Bioloid type-A humanoid's 18 servos, IDs 1..=18.
    pub fn bioloid() -> Self {
        Self::new(1..=18)
    }

    /// Adds a servo with a factory table and `id`.
    pub fn add_servo(&mut self, id: u8) {
        self.servos.push(Servo::new(id));
    }

    /// The servos' IDs, in the order they were added.
    pub fn ids(&self) -> Vec<u8> {
        self.servos.iter().map(Servo::id).collect()
    }

    /// Instruction packets (valid or not) received so far.
    pub fn packets_received(&self) -> usize {
        self.packets_received
    }

    /// Takes bytes from the bus master; returns the bytes the servos send back.
    /// A partial packet is kept until the rest arrives.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<u8> {
        self.input.extend_from_slice(bytes);
        let mut out = Vec::new();
        loop {
            match decode_instruction(&self.input) {
                Decoded::Complete { packet, consumed } => {
                    self.input.drain(..consumed);
                    self.packets_received += 1;
                    self.handle(&packet, &mut out);
                }
                Decoded::Invalid { error, consumed } => {
                    self.input.drain(..consumed);
                    self.packets_received += 1;
                    self.handle_invalid(&error, &mut out);
                }
                Decoded::NeedMore { consumed } => {
                    self.input.drain(..consumed);
                    return out;
                }
            }
        }
    }

    /// Reads what `stream` has (one read), answers it and writes the answers
    /// back. Returns the number of bytes read; a read that times out or would
    /// block counts as 0.
    pub fn serve<S: Read + Write>(&mut self, stream: &mut S) -> io::Result<usize> {
        let mut buf = [0u8; 256];
        let n = match stream.read(&mut buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                0
            }
            Err(e) => return Err(e),
        };
        let out = self.feed(&buf[..n]);
        if !out.is_empty() {
            stream.write_all(&out)?;
            stream.flush()?;
        }
        Ok(n)
    }

    fn handle(&mut self, packet: &InstructionPacket, out: &mut Vec<u8>) {
        let id = packet.id();
        for servo in self
            .servos
            .iter_mut()
            .filter(|s| id == BROADCAST_ID || s.id() == id)
        {
            let fault = servo.take_fault();
            if fault == Some(Fault::Silent) {
                continue;
            }
            let (errors, params) = servo.execute(packet);
            if id != BROADCAST_ID && servo.answers(Some(packet.instruction())) {
                out.extend(answer(id, errors, params, fault));
            }
        }
    }

    /// A servo that gets a corrupted packet answers with the checksum (or
    /// instruction) bit and executes nothing.
    fn handle_invalid(&mut self, error: &DecodeError, out: &mut Vec<u8>) {
        let (id, errors) = match *error {
            DecodeError::BadChecksum { id, .. } => (id, StatusErrors::CHECKSUM),
            DecodeError::UnknownInstruction { id, .. } => (id, StatusErrors::INSTRUCTION),
            _ => return,
        };
        if id == BROADCAST_ID {
            return;
        }
        for servo in self.servos.iter_mut().filter(|s| s.id() == id) {
            let fault = servo.take_fault();
            if fault != Some(Fault::Silent) && servo.answers(None) {
                out.extend(answer(id, errors, Vec::new(), fault));
            }
        }
    }

    fn servo(&self, id: u8) -> Option<&Servo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    fn servos_mut(&mut self, id: u8) -> impl Iterator<Item = &mut Servo> {
        self.servos.iter_mut().filter(move |s| s.id() == id)
    }

    /// The control table of servo `id` (the first, if several share it).
    pub fn table(&self, id: u8) -> Option<&[u8]> {
        self.servo(id).map(|s| &s.table[..])
    }

    /// Overwrites control-table bytes of servo `id` with no checks (read-only
    /// registers included), e.g. to set a temperature. Returns false if no
    /// servo has this ID or the bytes run past the table.
    pub fn poke(&mut self, id: u8, addr: u8, data: &[u8]) -> bool {
        let range = usize::from(addr)..usize::from(addr) + data.len();
        if range.end > ax12::CONTROL_TABLE_LEN {
            return false;
        }
        let mut found = false;
        for servo in self.servos_mut(id) {
            servo.table[range.clone()].copy_from_slice(data);
            found = true;
        }
        found
    }

    /// A little-endian two-byte register of servo `id` (`addr` up to 48).
    pub fn u16_at(&self, id: u8, addr: u8) -> Option<u16> {
        (usize::from(addr) < ax12::CONTROL_TABLE_LEN - 1)
            .then(|| self.servo(id).map(|s| s.u16_at(addr)))
            .flatten()
    }

    /// Goal position of servo `id`, ticks.
    pub fn goal_position(&self, id: u8) -> Option<u16> {
        self.u16_at(id, ax12::GOAL_POSITION)
    }

    /// Moving speed of servo `id`, raw units.
    pub fn moving_speed(&self, id: u8) -> Option<u16> {
        self.u16_at(id, ax12::MOVING_SPEED)
    }

    /// Torque limit of servo `id`, raw units.
    pub fn torque_limit(&self, id: u8) -> Option<u16> {
        self.u16_at(id, ax12::TORQUE_LIMIT)
    }

    /// Whether servo `id` has its torque on.
    pub fn torque_enabled(&self, id: u8) -> Option<bool> {
        self.servo(id)
            .map(|s| s.table[usize::from(ax12::TORQUE_ENABLE)] != 0)
    }

    /// Sets the present position of servo `id` (from a simulation); returns
    /// false if no servo has this ID.
    pub fn set_present_position(&mut self, id: u8, ticks: u16) -> bool {
        self.poke(
            id,
            ax12::PRESENT_POSITION,
            &ticks.min(ax12::MAX_VALUE).to_le_bytes(),
        )
    }

    /// Injects `fault` into servo `id` until [`ServoEmulator::clear_fault`];
    /// returns false if no servo has this ID.
    pub fn set_fault(&mut self, id: u8, fault: Fault) -> bool {
        self.inject(id, fault, None)
    }

    /// Injects `fault` into servo `id` for the next `packets` packets it receives.
    pub fn set_fault_for(&mut self, id: u8, fault: Fault, packets: u32) -> bool {
        self.inject(id, fault, Some(packets))
    }

    /// Removes the fault of servo `id`.
    pub fn clear_fault(&mut self, id: u8) {
        for servo in self.servos_mut(id) {
            servo.fault = None;
            servo.fault_packets = None;
        }
    }

    fn inject(&mut self, id: u8, fault: Fault, packets: Option<u32>) -> bool {
        if packets == Some(0) {
            return self.servo(id).is_some();
        }
        let mut found = false;
        for servo in self.servos_mut(id) {
            servo.fault = Some(fault.clone());
            servo.fault_packets = packets;
            found = true;
        }
        found
    }
}

fn answer(id: u8, errors: StatusErrors, params: Vec<u8>, fault: Option<Fault>) -> Vec<u8> {
    let mut status = StatusPacket { id, errors, params };
    match fault {
        Some(Fault::ErrorBits(bits)) => status.errors |= bits,
        Some(Fault::AnswerAs(other)) => status.id = other,
        Some(Fault::Raw(bytes)) => return bytes,
        _ => {}
    }
    let mut bytes = status.to_bytes();
    match fault {
        Some(Fault::CorruptChecksum) => {
            if let Some(last) = bytes.last_mut() {
                *last = last.wrapping_add(1);
            }
        }
        Some(Fault::Truncate(n)) => bytes.truncate(n),
        _ => {}
    }
    bytes
}
