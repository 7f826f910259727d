//! Foot force sensors: the ADC's serial frames, counts-to-newtons calibration
//! and a median filter.
//!
//! Frame (20 bytes): `AA 55 SEQ C0 .. C7 CHK`, where `SEQ` counts frames
//! modulo 256, each `Ci` is a little-endian `u16` count of channel `i` in
//! [`CHANNEL_NAMES`] order, and `CHK = !(SEQ + sum of the 16 count bytes) & 0xFF`
//! (the Dynamixel checksum). A gap in `SEQ` means frames were lost.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;
use thiserror::Error;

use crate::calibration::{by_name, read_file, CalibrationError};
use crate::protocol::checksum;

/// Number of force channels (4 per foot).
pub const CHANNEL_COUNT: usize = bioloid::FORCE_SENSORS.len();

/// Channel names in frame order (the simulation's force sensors' order).
pub const CHANNEL_NAMES: [&str; CHANNEL_COUNT] = bioloid::FORCE_SENSORS;

/// The two bytes every frame starts with.
pub const FRAME_SYNC: [u8; 2] = [0xAA, 0x55];

/// Bytes in a frame: sync, sequence number, 8 counts, checksum.
pub const FRAME_LEN: usize = 2 + 1 + 2 * CHANNEL_COUNT + 1;

/// One sample of every channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorFrame {
    /// Frame counter, wrapping at 256.
    pub seq: u8,
    /// Raw ADC counts in [`CHANNEL_NAMES`] order.
    pub counts: [u16; CHANNEL_COUNT],
}

impl SensorFrame {
    /// The frame's bytes on the wire.
    pub fn to_bytes(&self) -> [u8; FRAME_LEN] {
        let mut out = [0u8; FRAME_LEN];
        out[..2].copy_from_slice(&FRAME_SYNC);
        out[2] = self.seq;
        for (i, count) in self.counts.iter().enumerate() {
            out[3 + 2 * i..5 + 2 * i].copy_from_slice(&count.to_le_bytes());
        }
        out[FRAME_LEN - 1] = checksum(&out[2..FRAME_LEN - 1]);
        out
    }
}

/// A problem in the sensor byte stream; decoding goes on after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum FrameError {
    /// Bytes that are not part of a frame were skipped.
    #[error("skipped {skipped} bytes outside any frame")]
    Garbage {
        /// How many.
        skipped: usize,
    },
    /// A frame's checksum was wrong; it was dropped.
    #[error("sensor frame {seq} has checksum {actual:#04x}, expected {expected:#04x}")]
    BadChecksum {
        /// The frame's sequence byte (unreliable, since the frame is corrupt).
        seq: u8,
        /// Checksum computed from the contents.
        expected: u8,
        /// Checksum byte received.
        actual: u8,
    },
}

/// A streaming frame decoder: [`FrameDecoder::push`] bytes as they come, then
/// call [`FrameDecoder::next_frame`] until it returns `None`.
#[derive(Debug, Clone, Default)]
pub struct FrameDecoder {
    buf: Vec<u8>,
}

impl FrameDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes held, waiting for the rest of a frame.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// The next frame or stream error, or `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<Result<SensorFrame, FrameError>> {
        let sync = self.buf.windows(2).position(|w| w == FRAME_SYNC);
        // Without a sync, keep a trailing first sync byte: its pair may follow.
        let garbage =
            sync.unwrap_or(self.buf.len() - usize::from(self.buf.last() == Some(&FRAME_SYNC[0])));
        if garbage > 0 {
            self.buf.drain(..garbage);
            return Some(Err(FrameError::Garbage { skipped: garbage }));
        }
        let frame = self.buf.get(..FRAME_LEN)?;
        let expected = checksum(&frame[2..FRAME_LEN - 1]);
        let actual = frame[FRAME_LEN - 1];
        if expected != actual {
            let seq = frame[2];
            // why: drop only the sync so that a real frame starting inside
            // this corrupt one (after lost bytes) is still found.
            self.buf.drain(..2);
            return Some(Err(FrameError::BadChecksum {
                seq,
                expected,
                actual,
            }));
        }
        let decoded = SensorFrame {
            seq: frame[2],
            counts: std::array::from_fn(|i| {
                u16::from_le_bytes([frame[3 + 2 * i], frame[4 + 2 * i]])
            }),
        };
        self.buf.drain(..FRAME_LEN);
        Some(Ok(decoded))
    }
}

/// Why a channel calibration could not be fitted.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FitError {
    /// Fewer than two samples.
    #[error("need at least 2 samples, got {0}")]
    TooFewSamples(usize),
    /// All samples have the same count, so the gain is undetermined.
    #[error("all samples have the same count; load the sensor with different weights")]
    NoCountSpread,
    /// A load was NaN or infinite.
    #[error("sample {0} has a non-finite load")]
    NonFinite(usize),
}

/// Linear calibration of one channel: `newtons = gain * counts + offset`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelCalibration {
    /// Newtons per count.
    pub gain: f64,
    /// Newtons at zero counts.
    pub offset: f64,
}

impl Default for ChannelCalibration {
    /// A nominal 0.02 N per count (1023 counts = about 20 N), no offset.
    fn default() -> Self {
        Self {
            gain: 0.02,
            offset: 0.0,
        }
    }
}

impl ChannelCalibration {
    /// The force for a count.
    pub fn newtons(&self, counts: u16) -> f64 {
        self.gain * f64::from(counts) + self.offset
    }

    /// Least-squares line through `(counts, newtons)` samples, e.g. the
    /// readings under known weights.
    pub fn fit(samples: &[(u16, f64)]) -> Result<Self, FitError> {
        if samples.len() < 2 {
            return Err(FitError::TooFewSamples(samples.len()));
        }
        if let Some(i) = samples.iter().position(|(_, n)| !n.is_finite()) {
            return Err(FitError::NonFinite(i));
        }
        let n = samples.len() as f64;
        let mean_x = samples.iter().map(|&(c, _)| f64::from(c)).sum::<f64>() / n;
        let mean_y = samples.iter().map(|&(_, y)| y).sum::<f64>() / n;
        let (sxx, sxy) = samples.iter().fold((0.0, 0.0), |(sxx, sxy), &(c, y)| {
            let dx = f64::from(c) - mean_x;
            (sxx + dx * dx, sxy + dx * (y - mean_y))
        });
        if sxx == 0.0 {
            return Err(FitError::NoCountSpread);
        }
        let gain = sxy / sxx;
        Ok(Self {
            gain,
            offset: mean_y - gain * mean_x,
        })
    }
}

/// Calibration of all channels. TOML format (one optional table per channel
/// name; a missing table or key takes [`ChannelCalibration::default`]):
///
/// ```toml
/// # newtons = gain * counts + offset
/// [r_front_right]
/// gain = 0.0213
/// offset = -0.41
/// # ... one table per name of CHANNEL_NAMES
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootCalibration {
    /// Per channel, in [`CHANNEL_NAMES`] order.
    pub channels: [ChannelCalibration; CHANNEL_COUNT],
}

impl FootCalibration {
    /// Parses and validates a calibration file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, CalibrationError> {
        let raw: BTreeMap<String, ChannelCalibration> = toml::from_str(text)?;
        let channels =
            by_name("foot calibration", raw, &CHANNEL_NAMES)?.map(Option::unwrap_or_default);
        for (name, channel) in CHANNEL_NAMES.iter().zip(&channels) {
            for (key, value) in [("gain", channel.gain), ("offset", channel.offset)] {
                if !value.is_finite() {
                    return Err(CalibrationError::invalid(
                        format!("{name}.{key}"),
                        "a finite number",
                        value,
                    ));
                }
            }
        }
        Ok(Self { channels })
    }

    /// Reads, parses and validates a calibration file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CalibrationError> {
        Self::from_toml_str(&read_file(path.as_ref())?)
    }

    /// The file's text; [`FootCalibration::from_toml_str`] reads it back.
    pub fn to_toml_string(&self) -> String {
        let mut out = String::from("# Foot sensor calibration: newtons = gain * counts + offset\n");
        for (name, c) in CHANNEL_NAMES.iter().zip(&self.channels) {
            // why: writing to a String cannot fail.
            let _ = writeln!(
                out,
                "\n[{name}]\ngain = {:?}\noffset = {:?}",
                c.gain, c.offset
            );
        }
        out
    }

    /// Forces in newtons of a frame's counts.
    pub fn newtons(&self, counts: &[u16; CHANNEL_COUNT]) -> [f64; CHANNEL_COUNT] {
        std::array::from_fn(|i| self.channels[i].newtons(counts[i]))
    }

    /// ADC counts that sensors with this calibration read under `newtons`
    /// (the inverse of [`FootCalibration::newtons`]), rounded and clamped
    /// to `0..=adc_max`. A zero gain reads 0.
    pub fn counts_for(&self, newtons: &[f64; CHANNEL_COUNT], adc_max: u16) -> [u16; CHANNEL_COUNT] {
        std::array::from_fn(|i| {
            let c = self.channels[i];
            let counts = (newtons[i] - c.offset) / c.gain;
            if counts.is_finite() {
                // why: the clamp makes the cast exact.
                counts.round().clamp(0.0, f64::from(adc_max)) as u16
            } else {
                0
            }
        })
    }
}

/// Samples a [`MedianFilter`] keeps.
pub const MEDIAN_WINDOW: usize = 8;

/// Median of the last [`MEDIAN_WINDOW`] samples (of fewer while filling up);
/// with an even count, the mean of the two middle samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MedianFilter {
    window: [f64; MEDIAN_WINDOW],
    len: usize,
    next: usize,
}

impl MedianFilter {
    /// An empty filter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sample and returns the new median.
    pub fn push(&mut self, sample: f64) -> f64 {
        self.window[self.next] = sample;
        self.next = (self.next + 1) % MEDIAN_WINDOW;
        self.len = (self.len + 1).min(MEDIAN_WINDOW);
        self.median().unwrap_or(sample)
    }

    /// The median, `None` before the first sample.
    pub fn median(&self) -> Option<f64> {
        bioloid::stats::median(&self.window[..self.len])
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// One [`MedianFilter`] per channel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootFilter {
    /// The filters, in [`CHANNEL_NAMES`] order.
    pub channels: [MedianFilter; CHANNEL_COUNT],
}

impl FootFilter {
    /// Adds one sample per channel and returns the medians.
    pub fn push(&mut self, samples: &[f64; CHANNEL_COUNT]) -> [f64; CHANNEL_COUNT] {
        std::array::from_fn(|i| self.channels[i].push(samples[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(seq: u8) -> SensorFrame {
        SensorFrame {
            seq,
            counts: std::array::from_fn(|i| 100 * i as u16 + u16::from(seq)),
        }
    }

    fn drain(decoder: &mut FrameDecoder) -> Vec<Result<SensorFrame, FrameError>> {
        std::iter::from_fn(|| decoder.next_frame()).collect()
    }

    #[test]
    fn frame_layout() {
        let bytes = SensorFrame {
            seq: 7,
            counts: [0x0102, 0, 0, 0, 0, 0, 0, 0x0300],
        }
        .to_bytes();
        assert_eq!(&bytes[..5], &[0xAA, 0x55, 7, 0x02, 0x01]);
        assert_eq!(&bytes[17..19], &[0x00, 0x03]);
        assert_eq!(bytes[19], !(7u8 + 2 + 1 + 3));
    }

    #[test]
    fn decoder_resynchronises_after_garbage_and_corruption() {
        let mut decoder = FrameDecoder::new();
        let mut corrupt = frame(2).to_bytes();
        corrupt[10] ^= 0x40;
        let mut stream = vec![0x00, 0xAA, 0x13];
        stream.extend(frame(1).to_bytes());
        stream.extend(corrupt);
        stream.extend(frame(3).to_bytes());
        stream.push(0xAA);
        // Bytes arrive in small pieces.
        let mut results = Vec::new();
        for piece in stream.chunks(3) {
            decoder.push(piece);
            results.extend(drain(&mut decoder));
        }
        let frames: Vec<u8> = results
            .iter()
            .filter_map(|r| r.ok())
            .map(|f| f.seq)
            .collect();
        assert_eq!(frames, [1, 3]);
        assert!(results.contains(&Err(FrameError::Garbage { skipped: 3 })));
        assert!(results
            .iter()
            .any(|r| matches!(r, Err(FrameError::BadChecksum { seq: 2, .. }))));
        assert_eq!(decoder.buffered(), 1); // the trailing 0xAA may start a frame
        assert_eq!(results.last().copied().and_then(Result::ok), Some(frame(3)));
    }

    #[test]
    fn frame_after_lost_bytes_is_found() {
        let mut decoder = FrameDecoder::new();
        let first = frame(1).to_bytes();
        decoder.push(&first[..12]); // the rest of frame 1 was lost
        decoder.push(&frame(2).to_bytes());
        let results = drain(&mut decoder);
        assert_eq!(results.last().copied().and_then(Result::ok), Some(frame(2)));
    }

    #[test]
    fn least_squares_fit() {
        let samples: Vec<(u16, f64)> = [(100, 1.5), (300, 5.5), (500, 9.5), (700, 13.5)].into();
        let fit = ChannelCalibration::fit(&samples).unwrap_or_default();
        assert!((fit.gain - 0.02).abs() < 1e-12 && (fit.offset + 0.5).abs() < 1e-9);
        assert_eq!(
            ChannelCalibration::fit(&[(1, 1.0)]),
            Err(FitError::TooFewSamples(1))
        );
        assert_eq!(
            ChannelCalibration::fit(&[(5, 1.0), (5, 2.0)]),
            Err(FitError::NoCountSpread)
        );
        assert_eq!(
            ChannelCalibration::fit(&[(5, 1.0), (6, f64::NAN)]),
            Err(FitError::NonFinite(1))
        );
    }

    #[test]
    fn calibration_file_round_trips() {
        let mut calibration = FootCalibration::default();
        calibration.channels[5] = ChannelCalibration {
            gain: 0.031,
            offset: -1.25,
        };
        let text = calibration.to_toml_string();
        assert_eq!(
            FootCalibration::from_toml_str(&text).ok(),
            Some(calibration)
        );
        let err = FootCalibration::from_toml_str("[l_heel]\ngain = 1.0\n")
            .err()
            .map(|e| e.to_string());
        assert!(err.is_some_and(|e| e.contains("l_heel") && e.contains("l_rear_left")));
        let err = FootCalibration::from_toml_str("[l_rear_left]\ngain = \"x\"\n")
            .err()
            .map(|e| e.to_string());
        assert!(err.is_some_and(|e| e.contains("gain") && e.contains("f64")));
        let newtons = calibration.newtons(&[100; CHANNEL_COUNT]);
        assert_eq!(newtons[0], 2.0);
        assert!((newtons[5] - 1.85).abs() < 1e-12);
    }

    #[test]
    fn median_of_last_eight() {
        let mut filter = MedianFilter::new();
        assert_eq!(filter.median(), None);
        assert_eq!(filter.push(5.0), 5.0);
        assert_eq!(filter.push(1.0), 3.0);
        assert_eq!(filter.push(100.0), 5.0); // a spike is ignored
        for _ in 0..8 {
            filter.push(2.0);
        }
        assert_eq!(filter.push(1000.0), 2.0);
        let mut feet = FootFilter::default();
        assert_eq!(feet.push(&[4.0; CHANNEL_COUNT]), [4.0; CHANNEL_COUNT]);
    }
}
