//! The simulated Bioloid humanoid of the reference paper, over MuJoCo.
//!
//! - [`Terrain`] and [`ModelFiles`]: which scene to load (`plain`, `seesaw`,
//!   `slope:DEG`, or any MJCF file that includes the robot) and where the
//!   robot's model files come from.
//! - [`Robot`]: one simulation of the robot: servos with the AX-12A's speed
//!   limit, the 8 foot force sensors (median-filtered as the paper's
//!   controller does), the ZMP of each foot by the paper's eq. (2), the true
//!   centre of pressure from the contacts, a fall test, stepping at a fixed
//!   control interval.
//! - [`posture`], [`Foot`], [`Zmp`], [`Backend`]: re-exported from
//!   `bioloid`, what the simulated and the real robot share; [`Robot`]
//!   implements [`Backend`].
//! - [`gait`]: the seven phases of the paper's walking gait and its key
//!   postures, from the legs' kinematics.
//! - [`actions`]: the 7 action angles, their mapping onto the servos, and the
//!   24 joint actions (8 directions x 3 magnitudes).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod actions;
mod backend;
pub mod gait;
mod sim;
mod terrain;

/// The joints, postures, feet, sensors and ZMP the simulated and the real
/// robot share.
pub use bioloid::{
    foot_zmp, posture, stats, zmp_from_forces, Backend, Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M,
    FORCE_SENSORS, MIN_FOOT_FORCE_N,
};
pub use sim::{Robot, RobotConfig, RobotError, Snapshot};
pub use terrain::{ModelFiles, Terrain};
