//! What the simulated and the real Bioloid share, with neither MuJoCo nor a
//! serial port behind it:
//!
//! - [`posture`]: the 18 joints in servo-ID order, the home posture and the
//!   one-leg stance;
//! - [`actions`]: the 7 action angles, their mapping onto the servos, and
//!   the 24 joint actions (8 directions x 3 magnitudes) of the paper's
//!   Figure 6;
//! - [`gait`]: the seven phases of the paper's walking gait and its key
//!   postures, from the legs' kinematics;
//! - [`Foot`], [`FORCE_SENSORS`], [`Zmp`] and the paper's eq. (2)
//!   ([`zmp_from_forces`], [`foot_zmp`]);
//! - [`Terrain`]: the ground, by name; [`RobotConfig`]: the robot's
//!   settings; [`SettingError`]: a setting out of its range;
//! - [`stats`]: the median and quantiles the filters and reports share;
//! - [`Backend`]: what a controller needs of a robot, implemented by the
//!   MuJoCo robot (`sim::Robot`) and by the Dynamixel one
//!   (`hardware::HardwareRobot`); [`Simulated`]: a backend whose state can
//!   be set and copied.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod actions;
mod backend;
pub mod gait;
pub mod posture;
mod settings;
pub mod stats;
mod terrain;
mod zmp;

pub use backend::{
    Backend, GroundTruth, NotStanding, Simulated, DEFAULT_CONTROL_INTERVAL_S, GRAVITY_M_S2, MASS_KG,
};
pub use settings::{Channel, Perturbation, RobotConfig, SettingError, PERTURBATIONS};
pub use terrain::Terrain;
pub use zmp::{
    foot_zmp, zmp_from_forces, Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M, FORCE_SENSORS,
    MIN_FOOT_FORCE_N,
};
