//! [`StatusErrors`], the error bits a servo sets in its status packets.

use std::fmt;

/// The error bits of a status packet, a hand-written bit set.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusErrors(u8);

impl StatusErrors {
    /// Bit 0: supply voltage outside the control table's limits.
    pub const INPUT_VOLTAGE: Self = Self(1 << 0);
    /// Bit 1: goal position outside the CW/CCW angle limits.
    pub const ANGLE_LIMIT: Self = Self(1 << 1);
    /// Bit 2: internal temperature above its limit.
    pub const OVERHEATING: Self = Self(1 << 2);
    /// Bit 3: an instruction or value out of range.
    pub const RANGE: Self = Self(1 << 3);
    /// Bit 4: the instruction packet's checksum was wrong.
    pub const CHECKSUM: Self = Self(1 << 4);
    /// Bit 5: the load cannot be controlled with the set maximum torque.
    pub const OVERLOAD: Self = Self(1 << 5);
    /// Bit 6: an undefined instruction, or ACTION without REG_WRITE.
    pub const INSTRUCTION: Self = Self(1 << 6);
    /// Each defined bit with its name, lowest bit first.
    pub const NAMED: [(Self, &'static str); 7] = [
        (Self::INPUT_VOLTAGE, "input voltage"),
        (Self::ANGLE_LIMIT, "angle limit"),
        (Self::OVERHEATING, "overheating"),
        (Self::RANGE, "range"),
        (Self::CHECKSUM, "checksum"),
        (Self::OVERLOAD, "overload"),
        (Self::INSTRUCTION, "instruction"),
    ];

    /// No bit set.
    pub const fn empty() -> Self {
        Self(0)
    }

    /// The set with exactly these bits (the reserved bit 7 is kept).
    pub const fn from_bits(bits: u8) -> Self {
        Self(bits)
    }

    /// The raw byte.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// Whether no bit is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether every bit of `other` is set.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether any bit of `other` is set.
    pub const fn intersects(self, other: Self) -> bool {
        self.0 & other.0 != 0
    }

    /// The bits of `self` not in `other`.
    pub const fn difference(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }
}

impl std::ops::BitOr for StatusErrors {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for StatusErrors {
    fn bitor_assign(&mut self, rhs: Self) {
        self.0 |= rhs.0;
    }
}

impl fmt::Display for StatusErrors {
    /// The set bits' names joined by `", "` (`"no error"` when empty).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("no error");
        }
        let names = Self::NAMED
            .iter()
            .filter(|(bit, _)| self.contains(*bit))
            .map(|(_, name)| *name)
            .chain((self.0 & 0x80 != 0).then_some("reserved bit 7"));
        for (i, name) in names.enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(name)?;
        }
        Ok(())
    }
}

impl fmt::Debug for StatusErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StatusErrors({:#04x}: {self})", self.0)
    }
}
