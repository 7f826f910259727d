//! What the simulated and the real Bioloid share, with neither MuJoCo nor a
//! serial port behind it:
//!
//! - [`posture`]: the 18 joints in servo-ID order, the home posture and the
//!   one-leg stance;
//! - [`Foot`], [`FORCE_SENSORS`], [`Zmp`] and the paper's eq. (2)
//!   ([`zmp_from_forces`], [`foot_zmp`]);
//! - [`stats`]: the median and quantiles the filters and reports share;
//! - [`Backend`]: what a controller needs of a robot, implemented by the
//!   MuJoCo robot (`robot::Robot`) and by the Dynamixel one
//!   (`hardware::HardwareRobot`).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod backend;
pub mod posture;
pub mod stats;
mod zmp;

pub use backend::{Backend, GroundTruth, DEFAULT_CONTROL_INTERVAL_S};
pub use zmp::{
    foot_zmp, zmp_from_forces, Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M, FORCE_SENSORS,
    MIN_FOOT_FORCE_N,
};
