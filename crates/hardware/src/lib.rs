//! One controller interface over the simulated and the real Bioloid.
//!
//! - [`Backend`]: what a controller needs of a robot (set a goal posture,
//!   wait a control interval, read the 8 filtered foot forces and the ZMP,
//!   know whether it fell or failed, cut the torque), implemented by the
//!   MuJoCo [`robot::Robot`] and by [`HardwareRobot`].
//! - [`HardwareRobot`]: 18 AX-12A servos on a Dynamixel Protocol 1.0 bus
//!   ([`dynamixel`]) and the 8 foot sensors on a serial link, with wall-clock
//!   control intervals and the safety stops of [`SafetyConfig`] and
//!   [`signals`]; the bus sequences are in [`servos`].
//! - [`emulator`]: hardware in the loop. A MuJoCo robot served on two
//!   pseudo-terminals, one speaking the servo protocol, one streaming sensor
//!   frames, so that [`HardwareRobot`] and `biped robot` run unchanged
//!   against the simulation.
//!
//! All of it is safe Rust: pseudo-terminals come from `nix`'s safe API, serial
//! ports from `serialport`, signals from `signal-hook`.
#![deny(missing_docs)]

mod backend;
pub mod emulator;
pub mod pty;
mod real;
pub mod sensor;
pub mod servos;
pub mod signals;

pub use backend::{foot_zmp, Backend, BackendError, MIN_FOOT_FORCE_N};
/// The Dynamixel protocol, calibration files and foot-sensor frames.
pub use dynamixel;
pub use real::{
    open_port, FallCheck, FallTest, HardwareConfig, HardwareRobot, SafetyConfig, StopHandle,
    DEFAULT_SENSOR_BAUD,
};
pub use sensor::{LinkStats, SensorReader};
/// The serial-port crate the links are opened with ([`open_port`]).
pub use serialport;
