//! The foot-sensor link as a controller reads it: frames decoded from the
//! byte stream, counts turned into newtons, each channel's median of its
//! last 8 samples, and how long the link has been silent.

use std::io::{self, Read};
use std::time::{Duration, Instant};

use dynamixel::{
    FootCalibration, FootFilter, FrameDecoder, FrameError, SensorFrame, CHANNEL_COUNT,
};

/// Decodes and filters the sensor stream. Feed it bytes with
/// [`SensorReader::push`]; read [`SensorReader::forces`].
#[derive(Debug, Clone)]
pub struct SensorReader {
    decoder: FrameDecoder,
    calibration: FootCalibration,
    filter: FootFilter,
    forces: [f64; CHANNEL_COUNT],
    last_frame: Option<(Instant, SensorFrame)>,
    stats: LinkStats,
}

/// Counters of a sensor link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkStats {
    /// Valid frames decoded.
    pub frames: u64,
    /// Frames dropped for a wrong checksum.
    pub bad_frames: u64,
    /// Bytes skipped outside any frame.
    pub garbage_bytes: u64,
    /// Frames missing from the sequence numbers (lost on the link).
    pub lost_frames: u64,
}

impl SensorReader {
    /// A reader with a counts-to-newtons calibration.
    pub fn new(calibration: FootCalibration) -> Self {
        Self {
            decoder: FrameDecoder::new(),
            calibration,
            filter: FootFilter::default(),
            forces: [0.0; CHANNEL_COUNT],
            last_frame: None,
            stats: LinkStats::default(),
        }
    }

    /// Takes bytes received at `now`; returns how many valid frames they completed.
    pub fn push(&mut self, bytes: &[u8], now: Instant) -> usize {
        self.push_frames(bytes, now).len()
    }

    /// As [`SensorReader::push`], returning the valid frames completed.
    pub fn push_frames(&mut self, bytes: &[u8], now: Instant) -> Vec<SensorFrame> {
        self.decoder.push(bytes);
        let mut frames = Vec::new();
        while let Some(result) = self.decoder.next_frame() {
            match result {
                Ok(frame) => {
                    if let Some((_, last)) = self.last_frame {
                        let gap = frame.seq.wrapping_sub(last.seq).wrapping_sub(1);
                        self.stats.lost_frames += u64::from(gap);
                    }
                    self.forces = self.filter.push(&self.calibration.newtons(&frame.counts));
                    self.last_frame = Some((now, frame));
                    self.stats.frames += 1;
                    frames.push(frame);
                }
                Err(FrameError::BadChecksum { .. }) => self.stats.bad_frames += 1,
                Err(FrameError::Garbage { skipped }) => {
                    self.stats.garbage_bytes += skipped as u64;
                }
            }
        }
        frames
    }

    /// Forgets the samples and the partial frame (e.g. after a stale buffer was flushed).
    pub fn clear(&mut self) {
        *self = Self::new(self.calibration);
    }

    /// The filtered forces (N) in [`dynamixel::CHANNEL_NAMES`] order: zeros before the first frame.
    pub fn forces(&self) -> [f64; CHANNEL_COUNT] {
        self.forces
    }

    /// The last valid frame, with the time it arrived.
    pub fn last_frame(&self) -> Option<(Instant, SensorFrame)> {
        self.last_frame
    }

    /// Time since the last valid frame; `None` before the first.
    pub fn silent_for(&self, now: Instant) -> Option<Duration> {
        self.last_frame
            .map(|(at, _)| now.saturating_duration_since(at))
    }

    /// The link's counters.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &FootCalibration {
        &self.calibration
    }
}

/// Reads once from a port whose reads time out; a timeout or `WouldBlock` is
/// 0 bytes.
pub(crate) fn read_some(port: &mut dyn Read, buf: &mut [u8]) -> io::Result<usize> {
    match port.read(buf) {
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
            ) =>
        {
            Ok(0)
        }
        Err(e) => Err(e),
    }
}

/// Reads a sensor link for `duration` and returns every valid frame, with
/// the reader (its filtered forces and counters). The port's reads must time
/// out (a serial port opened with a short timeout).
///
/// # Errors
/// A read failed.
pub fn collect_frames(
    port: &mut dyn Read,
    calibration: FootCalibration,
    duration: Duration,
) -> io::Result<(Vec<SensorFrame>, SensorReader)> {
    let mut reader = SensorReader::new(calibration);
    let mut frames = Vec::new();
    let mut buf = [0u8; 512];
    let start = Instant::now();
    while start.elapsed() < duration {
        let n = read_some(port, &mut buf)?;
        if n == 0 {
            std::thread::sleep(Duration::from_millis(2));
            continue;
        }
        frames.extend(reader.push_frames(&buf[..n], Instant::now()));
    }
    Ok((frames, reader))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynamixel::ChannelCalibration;

    #[test]
    fn frames_become_filtered_newtons() {
        let mut calibration = FootCalibration::default();
        calibration.channels[2] = ChannelCalibration {
            gain: 0.05,
            offset: -1.0,
        };
        let mut reader = SensorReader::new(calibration);
        let now = Instant::now();
        assert_eq!(reader.silent_for(now), None);
        let newtons = [1.0, 2.0, 3.0, 4.0, 0.0, 0.0, 0.0, 8.0];
        let counts = calibration.counts_for(&newtons, 1023);
        assert_eq!(counts[0], 50);
        assert_eq!(counts[2], 80);
        let mut bytes = Vec::new();
        for seq in [0u8, 1, 3] {
            bytes.extend(SensorFrame { seq, counts }.to_bytes());
        }
        bytes.insert(5, 0x00); // corrupts frame 0
        assert_eq!(reader.push(&bytes, now), 2);
        let stats = reader.stats();
        assert_eq!((stats.frames, stats.lost_frames), (2, 1));
        assert!(stats.bad_frames + stats.garbage_bytes > 0);
        for (got, want) in reader.forces().iter().zip(newtons) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        assert_eq!(calibration.counts_for(&[1e9; 8], 1023), [1023; 8]);
        assert_eq!(calibration.counts_for(&[-5.0; 8], 1023), [0; 8]);
    }

    #[test]
    fn random_bytes_never_panic() {
        // A bounded fuzz run: garbage, truncated and corrupted frames mixed.
        let mut reader = SensorReader::new(FootCalibration::default());
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let now = Instant::now();
        let good = SensorFrame {
            seq: 1,
            counts: [300; 8],
        }
        .to_bytes();
        for round in 0..2000 {
            let mut bytes = Vec::new();
            for _ in 0..(round % 37) {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                bytes.push((x >> 24) as u8);
            }
            if round % 3 == 0 {
                let cut = (x as usize) % (good.len() + 1);
                bytes.extend_from_slice(&good[..cut]);
            }
            reader.push(&bytes, now);
        }
        let stats = reader.stats();
        assert!(stats.garbage_bytes > 0);
        assert!(reader.forces().iter().all(|f| f.is_finite()));
    }
}
