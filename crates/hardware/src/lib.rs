//! The real Bioloid as a [`bioloid::Backend`].
//!
//! - [`HardwareRobot`]: 18 AX-12A servos on a Dynamixel Protocol 1.0 bus
//!   ([`dynamixel`]) and the 8 foot sensors on a serial link, with wall-clock
//!   control intervals and the safety stops of [`SafetyConfig`] and
//!   [`signals`]; the bus sequences are in [`servos`]. A safety stop turns
//!   the torque off and reaches the controller as a [`HardwareError`].
//!
//! No MuJoCo here: the simulated robot is `sim::Robot`, and the emulator
//! that serves it on pseudo-terminals, for this crate's tests and `biped
//! emulate`, is the `emulator` crate. All of it is safe Rust: serial ports
//! come from `serialport`, signals from `signal-hook`.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod config;
mod error;
mod monitor;
mod real;
pub mod sensor;
pub mod servos;
pub mod signals;

pub use config::{
    FallCheck, FallTest, HardwareConfig, SafetyConfig, DEFAULT_MOTION_STEP_S, DEFAULT_SENSOR_BAUD,
};
/// The Dynamixel protocol, calibration files and foot-sensor frames.
pub use dynamixel;
pub use error::HardwareError;
pub use monitor::StopHandle;
pub use real::{open_port, HardwareRobot};
pub use sensor::{LinkStats, SensorReader};
/// The serial-port crate the links are opened with ([`open_port`]).
pub use serialport;
