//! Hardware links of the Bioloid humanoid: its AX-12A servo bus (Dynamixel
//! Protocol 1.0), an emulated bus for simulation and tests, the robot's
//! calibration file and its foot force sensors.
//!
//! # Servo bus: Dynamixel Protocol 1.0
//!
//! The master sends instruction packets; the addressed servo answers with a
//! status packet (see [`protocol`]):
//!
//! ```text
//! instruction  FF FF ID LEN INST  PARAM.. CHK
//! status       FF FF ID LEN ERROR PARAM.. CHK
//! LEN = number of PARAMs + 2        CHK = !(ID + LEN + INST/ERROR + sum(PARAM)) & 0xFF
//! ```
//!
//! Instructions: PING `01`, READ `02` (address, length), WRITE `03`
//! (address, data..), REG_WRITE `04` (as WRITE, executed on ACTION), ACTION
//! `05`, RESET `06`, SYNC_WRITE `83` (address, data length L, then per servo
//! its ID and L data bytes, always to the broadcast ID `FE`). Servos never
//! answer broadcasts, and their status return level (control table address
//! 16) limits answers: 0 = PING only, 1 = PING and READ, 2 = all. The error
//! byte's bits are [`StatusErrors`]. The control table and its units are in
//! [`ax12`].
//!
//! [`Bus`] is the master, over any [`Port`]: a serial port ([`open_serial`]),
//! an [`IoPort`] around any stream, a [`DryRunPort`] that records what would
//! be sent, or an [`EmulatedPort`] wired to a [`ServoEmulator`].
//!
//! ```
//! use dynamixel::{ax12, Bus, BusConfig, EmulatedPort, ServoEmulator};
//!
//! let mut bus = Bus::new(EmulatedPort::new(ServoEmulator::bioloid()), BusConfig::default());
//! bus.ping(1)?;
//! bus.sync_write_u16(ax12::GOAL_POSITION, &[(1, 600), (2, 400)])?;
//! assert_eq!(bus.read_u16(2, ax12::GOAL_POSITION)?, 400);
//! assert_eq!(bus.port().emulator().goal_position(1), Some(600));
//! # Ok::<(), dynamixel::ServoError>(())
//! ```
//!
//! # Robot calibration file
//!
//! TOML, described at [`RobotCalibration`]: bus port and baud rate, moving
//! speed and torque limit, and per joint of [`JOINT_NAMES`] its servo ID,
//! direction, zero offset and limits.
//!
//! # Foot sensors
//!
//! An ADC streams 20-byte frames of 8 channels ([`CHANNEL_NAMES`]):
//!
//! ```text
//! AA 55 SEQ C0lo C0hi .. C7lo C7hi CHK     CHK = !(SEQ + sum(C bytes)) & 0xFF
//! ```
//!
//! `SEQ` counts frames modulo 256 and each count is a little-endian `u16`.
//! [`FrameDecoder`] finds frames in a byte stream, skipping garbage and
//! corrupt frames. [`FootCalibration`] (TOML, one `gain`/`offset` table per
//! channel) turns counts into newtons, and [`FootFilter`] takes each
//! channel's median of the last 8 samples.
#![forbid(unsafe_code)]

pub mod ax12;
pub mod bus;
pub mod calibration;
pub mod foot;
pub mod protocol;
pub mod servo_emulator;

pub use bus::{open_serial, Bus, BusConfig, DryRunPort, IoPort, Port, ServoError, DEFAULT_BAUD};
pub use calibration::{
    CalibrationError, Direction, JointCalibration, RobotCalibration, JOINT_COUNT, JOINT_NAMES,
};
pub use foot::{
    ChannelCalibration, FitError, FootCalibration, FootFilter, FrameDecoder, FrameError,
    MedianFilter, SensorFrame, CHANNEL_COUNT, CHANNEL_NAMES,
};
pub use protocol::{
    decode_instruction, decode_status, DecodeError, Decoded, EncodeError, Instruction,
    InstructionPacket, StatusErrors, StatusPacket, BROADCAST_ID,
};
pub use servo_emulator::{EmulatedPort, Fault, ServoEmulator};
