//! One emulated AX-12A: its control table and how it executes instructions
//! on it, with the hardware's range and angle-limit checks.

use super::{Fault, EMULATED_FIRMWARE_VERSION};
use crate::ax12;
use crate::protocol::{Instruction, InstructionPacket, StatusErrors, BROADCAST_ID, MAX_SERVO_ID};

/// One servo on the emulated bus.
#[derive(Debug, Clone)]
pub(super) struct Servo {
    pub(super) table: Table,
    registered: Option<(u8, Vec<u8>)>,
    pub(super) fault: Option<Fault>,
    /// Packets the fault still applies to; `None` = until cleared.
    pub(super) fault_packets: Option<u32>,
}

/// The AX-12A factory control table, with `id`.
fn factory_table(id: u8) -> Table {
    let mut t = [0u8; ax12::CONTROL_TABLE_LEN];
    let put16 = |t: &mut Table, addr: u8, v: u16| {
        t[usize::from(addr)..usize::from(addr) + 2].copy_from_slice(&v.to_le_bytes());
    };
    put16(&mut t, ax12::MODEL_NUMBER, ax12::AX12_MODEL_NUMBER);
    put16(&mut t, ax12::CCW_ANGLE_LIMIT, ax12::MAX_VALUE);
    put16(&mut t, ax12::MAX_TORQUE, ax12::MAX_VALUE);
    put16(&mut t, ax12::GOAL_POSITION, ax12::CENTER_TICKS);
    put16(&mut t, ax12::TORQUE_LIMIT, ax12::MAX_VALUE);
    put16(&mut t, ax12::PRESENT_POSITION, ax12::CENTER_TICKS);
    put16(&mut t, ax12::PUNCH, 32);
    for (addr, value) in [
        (ax12::FIRMWARE_VERSION, EMULATED_FIRMWARE_VERSION),
        (ax12::ID, id),
        (ax12::BAUD_RATE, 1),
        (ax12::RETURN_DELAY_TIME, 250),
        (ax12::HIGHEST_LIMIT_TEMPERATURE, 70),
        (ax12::LOWEST_LIMIT_VOLTAGE, 60),
        (ax12::HIGHEST_LIMIT_VOLTAGE, 140),
        (ax12::STATUS_RETURN_LEVEL, 2),
        (ax12::ALARM_LED, 36),
        (ax12::ALARM_SHUTDOWN, 36),
        (ax12::CW_COMPLIANCE_MARGIN, 1),
        (ax12::CCW_COMPLIANCE_MARGIN, 1),
        (ax12::CW_COMPLIANCE_SLOPE, 32),
        (ax12::CCW_COMPLIANCE_SLOPE, 32),
        (ax12::PRESENT_VOLTAGE, 120),
        (ax12::PRESENT_TEMPERATURE, 30),
    ] {
        t[usize::from(addr)] = value;
    }
    t
}

type Table = [u8; ax12::CONTROL_TABLE_LEN];

fn le16(table: &Table, addr: u8) -> u16 {
    let a = usize::from(addr);
    u16::from_le_bytes([table[a], table[a + 1]])
}

/// Addresses a WRITE cannot change.
fn read_only(addr: usize) -> bool {
    addr <= usize::from(ax12::FIRMWARE_VERSION)
        || (usize::from(ax12::PRESENT_POSITION)..=usize::from(ax12::MOVING)).contains(&addr)
}

/// Two-byte registers whose values go up to 1023.
const TEN_BIT_REGISTERS: [u8; 7] = [
    ax12::CW_ANGLE_LIMIT,
    ax12::CCW_ANGLE_LIMIT,
    ax12::MAX_TORQUE,
    ax12::GOAL_POSITION,
    ax12::MOVING_SPEED,
    ax12::TORQUE_LIMIT,
    ax12::PUNCH,
];

impl Servo {
    /// A servo with the factory table and `id`.
    pub(super) fn new(id: u8) -> Self {
        Self {
            table: factory_table(id),
            registered: None,
            fault: None,
            fault_packets: None,
        }
    }

    /// The ID in its control table (where the bus finds it).
    pub(super) fn id(&self) -> u8 {
        self.table[usize::from(ax12::ID)]
    }

    /// The little-endian two-byte register at `addr`.
    pub(super) fn u16_at(&self, addr: u8) -> u16 {
        le16(&self.table, addr)
    }

    /// Whether a status packet is due for `instruction` at this servo's status return level.
    pub(super) fn answers(&self, instruction: Option<Instruction>) -> bool {
        let level = self.table[usize::from(ax12::STATUS_RETURN_LEVEL)];
        match instruction {
            Some(Instruction::Ping) => true,
            Some(Instruction::Read) => level >= 1,
            _ => level >= 2,
        }
    }

    /// The fault for the packet now received, counting it down.
    pub(super) fn take_fault(&mut self) -> Option<Fault> {
        let fault = self.fault.clone()?;
        if let Some(n) = &mut self.fault_packets {
            *n = n.saturating_sub(1);
            if *n == 0 {
                self.fault = None;
                self.fault_packets = None;
            }
        }
        Some(fault)
    }

    /// Executes `packet`; returns the error bits and data of the answer.
    pub(super) fn execute(&mut self, packet: &InstructionPacket) -> (StatusErrors, Vec<u8>) {
        let params = packet.params();
        let errors = match packet.instruction() {
            Instruction::Ping => StatusErrors::empty(),
            Instruction::Read => match *params {
                [addr, len] => {
                    let (start, end) = (usize::from(addr), usize::from(addr) + usize::from(len));
                    return match self.table.get(start..end) {
                        Some(data) => (StatusErrors::empty(), data.to_vec()),
                        None => (StatusErrors::RANGE, Vec::new()),
                    };
                }
                _ => StatusErrors::INSTRUCTION,
            },
            Instruction::Write => match params {
                [addr, data @ ..] if !data.is_empty() => self.write(*addr, data),
                _ => StatusErrors::INSTRUCTION,
            },
            Instruction::RegWrite => match params {
                [addr, data @ ..] if !data.is_empty() => {
                    self.registered = Some((*addr, data.to_vec()));
                    self.table[usize::from(ax12::REGISTERED)] = 1;
                    StatusErrors::empty()
                }
                _ => StatusErrors::INSTRUCTION,
            },
            Instruction::Action => match self.registered.take() {
                Some((addr, data)) => {
                    self.table[usize::from(ax12::REGISTERED)] = 0;
                    self.write(addr, &data)
                }
                None => StatusErrors::INSTRUCTION,
            },
            Instruction::Reset => {
                let sensors =
                    usize::from(ax12::PRESENT_POSITION)..=usize::from(ax12::PRESENT_TEMPERATURE);
                let mut table = factory_table(1);
                table[sensors.clone()].copy_from_slice(&self.table[sensors]);
                self.table = table;
                self.registered = None;
                StatusErrors::empty()
            }
            Instruction::SyncWrite => {
                if packet.id() != BROADCAST_ID {
                    StatusErrors::INSTRUCTION
                } else {
                    self.sync_write(params)
                }
            }
        };
        (errors, Vec::new())
    }

    fn sync_write(&mut self, params: &[u8]) -> StatusErrors {
        let [addr, len, entries @ ..] = params else {
            return StatusErrors::INSTRUCTION;
        };
        let stride = usize::from(*len) + 1;
        if *len == 0 || entries.len() % stride != 0 {
            return StatusErrors::INSTRUCTION;
        }
        let id = self.id();
        match entries.chunks_exact(stride).find(|entry| entry[0] == id) {
            Some(entry) => self.write(*addr, &entry[1..]),
            None => StatusErrors::empty(),
        }
    }

    /// A WRITE as the AX-12A does it: all or nothing on range errors, and a
    /// goal position outside the angle limits is refused with the angle-limit bit.
    fn write(&mut self, addr: u8, data: &[u8]) -> StatusErrors {
        let start = usize::from(addr);
        let end = start + data.len();
        if end > ax12::CONTROL_TABLE_LEN {
            return StatusErrors::RANGE;
        }
        let locked = self.table[usize::from(ax12::LOCK)] != 0;
        if locked && start < usize::from(ax12::TORQUE_ENABLE) {
            return StatusErrors::RANGE;
        }
        let mut next = self.table;
        for (addr, &byte) in (start..end).zip(data) {
            if !read_only(addr) {
                next[addr] = byte;
            }
        }
        // Only registers this write touches are checked (poked values stay).
        let touched =
            |reg: u8, width: usize| start < usize::from(reg) + width && end > usize::from(reg);
        let out_of_range = TEN_BIT_REGISTERS
            .iter()
            .any(|&reg| touched(reg, 2) && le16(&next, reg) > ax12::MAX_VALUE)
            || (touched(ax12::ID, 1) && next[usize::from(ax12::ID)] > MAX_SERVO_ID)
            || (touched(ax12::STATUS_RETURN_LEVEL, 1)
                && next[usize::from(ax12::STATUS_RETURN_LEVEL)] > 2);
        if out_of_range {
            return StatusErrors::RANGE;
        }
        let mut errors = StatusErrors::empty();
        let goal = usize::from(ax12::GOAL_POSITION);
        let (cw, ccw) = (
            le16(&next, ax12::CW_ANGLE_LIMIT),
            le16(&next, ax12::CCW_ANGLE_LIMIT),
        );
        let wheel_mode = cw == 0 && ccw == 0;
        let goal_written = touched(ax12::GOAL_POSITION, 2);
        if goal_written && !wheel_mode && !(cw..=ccw).contains(&le16(&next, ax12::GOAL_POSITION)) {
            next[goal..goal + 2].copy_from_slice(&self.table[goal..goal + 2]);
            errors |= StatusErrors::ANGLE_LIMIT;
        }
        self.table = next;
        errors
    }
}
