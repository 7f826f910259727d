//! [`EmulatedPort`]: a [`Port`] that hands what is written to a
//! [`ServoEmulator`] and reads back its answers, all in memory.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::Duration;

use super::ServoEmulator;
use crate::bus::Port;

/// An in-memory [`Port`] wired to a [`ServoEmulator`]: each write is answered
/// at once, and reads return the answers (`Ok(0)` when there are none).
#[derive(Debug, Clone, Default)]
pub struct EmulatedPort {
    emulator: ServoEmulator,
    answers: VecDeque<u8>,
    writes: usize,
}

impl EmulatedPort {
    /// A port to `emulator`.
    pub fn new(emulator: ServoEmulator) -> Self {
        Self {
            emulator,
            ..Self::default()
        }
    }

    /// The emulator.
    pub fn emulator(&self) -> &ServoEmulator {
        &self.emulator
    }

    /// The emulator, mutably (to inject faults or set present positions).
    pub fn emulator_mut(&mut self) -> &mut ServoEmulator {
        &mut self.emulator
    }

    /// Number of `write` calls so far.
    pub fn writes(&self) -> usize {
        self.writes
    }
}

impl Read for EmulatedPort {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.answers.read(buf)
    }
}

impl Write for EmulatedPort {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writes += 1;
        let answers = self.emulator.feed(buf);
        self.answers.extend(answers);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Port for EmulatedPort {
    fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.answers.clear();
        Ok(())
    }
}
