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
//! - [`posture`]: the 18 joints in servo-ID order, the home posture and the
//!   one-leg stance.
//! - [`gait`]: the seven phases of the paper's walking gait and its key
//!   postures, from the legs' kinematics.
//! - [`actions`]: the 7 action angles, their mapping onto the servos, and the
//!   24 joint actions (8 directions x 3 magnitudes).
#![deny(missing_docs)]

pub mod actions;
pub mod gait;
pub mod posture;
mod sim;
mod terrain;
mod zmp;

pub use sim::{Robot, RobotConfig, RobotError, Snapshot};
pub use terrain::{ModelFiles, Terrain};
pub use zmp::{median, zmp_from_forces, Foot, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M, FORCE_SENSORS};
