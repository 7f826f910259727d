//! [`DryRunPort`]: a port with no servos behind it, recording what is sent
//! and answering as if every servo were there.

use std::io::{self, Read, Write};
use std::time::Duration;

use super::Port;
use crate::protocol::{
    decode_instruction, to_hex, Decoded, Instruction, StatusErrors, StatusPacket, BROADCAST_ID,
};

/// A [`Port`] for dry runs: records every byte sent and acknowledges each
/// packet sent to a single ID with an error-free status packet (zeros for a
/// READ), as if every servo were present.
#[derive(Debug, Default)]
pub struct DryRunPort {
    sent: Vec<u8>,
    pending: Vec<u8>,
    packets: Vec<Vec<u8>>,
    reply: Vec<u8>,
}

impl DryRunPort {
    /// An empty recorder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Every byte written so far.
    pub fn sent(&self) -> &[u8] {
        &self.sent
    }

    /// The complete packets written so far, one entry per packet.
    pub fn packets(&self) -> &[Vec<u8>] {
        &self.packets
    }

    /// The packets as hex, one line per packet.
    pub fn hex(&self) -> String {
        self.packets.iter().map(|p| to_hex(p) + "\n").collect()
    }

    /// Forgets what was recorded.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

impl Read for DryRunPort {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = buf.len().min(self.reply.len());
        buf[..n].copy_from_slice(&self.reply[..n]);
        self.reply.drain(..n);
        Ok(n)
    }
}

impl Write for DryRunPort {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.sent.extend_from_slice(buf);
        self.pending.extend_from_slice(buf);
        loop {
            match decode_instruction(&self.pending) {
                Decoded::Complete { packet, consumed } => {
                    self.packets.push(self.pending[..consumed].to_vec());
                    self.pending.drain(..consumed);
                    if packet.id() != BROADCAST_ID {
                        let data_len = match packet.instruction() {
                            Instruction::Read => packet.params().get(1).copied().unwrap_or(0),
                            _ => 0,
                        };
                        let status = StatusPacket {
                            id: packet.id(),
                            errors: StatusErrors::empty(),
                            params: vec![0; usize::from(data_len)],
                        };
                        self.reply.extend(status.to_bytes());
                    }
                }
                Decoded::Invalid { consumed, .. } => {
                    self.packets.push(self.pending[..consumed].to_vec());
                    self.pending.drain(..consumed);
                }
                Decoded::NeedMore { consumed } => {
                    self.pending.drain(..consumed);
                    break;
                }
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Port for DryRunPort {
    fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.reply.clear();
        Ok(())
    }
}
