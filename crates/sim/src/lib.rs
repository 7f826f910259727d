//! The simulated Bioloid humanoid of the reference paper, over MuJoCo.
//!
//! - [`ModelFiles`]: where the robot's model files and scenes come from,
//!   and the scene of each [`Terrain`].
//! - [`Robot`]: one simulation of the robot: servos with the AX-12A's speed
//!   limit, the 8 foot force sensors (median-filtered as the paper's
//!   controller does), the ZMP of each foot by the paper's eq. (2), the true
//!   centre of pressure from the contacts, a fall test, stepping at a fixed
//!   control interval. It implements `bioloid`'s [`Backend`] and
//!   [`Simulated`].
//! - [`calibration`]: each joint action's ZMP shift measured in the
//!   simulation (the paper's Figure 6).
//!
//! The joints, postures, actions, gait, feet and ZMP the simulated and the
//! real robot share are the `bioloid` crate's.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod backend;
pub mod calibration;
mod model_files;
mod robot;

use bioloid::{
    actions, posture, stats, zmp_from_forces, Backend, Foot, RobotConfig, Simulated, Terrain, Zmp,
    FORCE_SENSORS, MIN_FOOT_FORCE_N,
};
pub use model_files::ModelFiles;
pub use robot::{Robot, RobotError, Snapshot};
