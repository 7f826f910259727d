//! The controller's view of a robot, simulated or real.

use crate::posture::Posture;
use crate::{foot_zmp, Foot, Zmp};

/// The time between two decisions of a controller (s) unless configured
/// otherwise: long enough for the servos to reach an action's posture and
/// for most of the sway to die before the ZMP is read.
pub const DEFAULT_CONTROL_INTERVAL_S: f64 = 0.3;

/// Where a simulated robot is, beyond what its sensors tell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// The torso's position along the walking direction (m, world frame).
    pub torso_x_m: f64,
    /// The torso's heading about the vertical (degrees, counter-clockwise
    /// seen from above, 0 facing the walking direction), in (-180, 180].
    pub torso_heading_deg: f64,
    /// The seesaw board's tilt (degrees), on a scene with one.
    pub seesaw_tilt_deg: Option<f64>,
    /// Where the seesaw's hinge lies along the walking direction (m).
    pub seesaw_pivot_x_m: Option<f64>,
    /// Whether the torso has passed the scene's finish line.
    pub past_finish: bool,
}

/// What a controller (the learner, `biped eval`, a gait) needs of a robot:
/// set a goal posture, wait one control interval, read the 8 filtered foot
/// forces and the ZMP, know whether the robot fell or failed, and cut the
/// torque.
pub trait Backend {
    /// Why the robot could not go on: the simulation's failure, or on
    /// hardware a safety stop (with the torque turned off).
    type Error: std::error::Error + Send + Sync + 'static + From<NotStanding>;

    /// A short name for reports: `"sim"` or `"hardware"`.
    fn name(&self) -> &'static str;

    /// Sets the goal posture (servo-ID order, radians), clamped to the joint
    /// limits. It takes effect at once in simulation and with the next
    /// [`Backend::step_control`] on hardware, always as one whole posture.
    fn set_goal(&mut self, posture: &Posture);

    /// The goal posture, as clamped.
    fn goal(&self) -> &Posture;

    /// The measured joint angles (radians, servo-ID order) at the end of the
    /// last control interval.
    fn joint_angles(&self) -> Posture;

    /// Lets one control interval pass (physics steps, or wall-clock time on
    /// hardware), then refreshes the forces and the fall state.
    ///
    /// # Errors
    /// The simulation became invalid, or on hardware a safety stop (the
    /// torque is then off).
    fn step_control(&mut self) -> Result<(), Self::Error>;

    /// The 8 foot forces (N) as a controller reads them, each the median of
    /// its last 8 samples, in [`crate::FORCE_SENSORS`] order.
    fn forces(&self) -> [f64; 8];

    /// The force on one foot's four sensors together (N).
    fn foot_load_n(&self, foot: Foot) -> f64 {
        let first = foot.sensor_offset();
        self.forces()[first..first + 4].iter().sum()
    }

    /// The ZMP of one foot by the paper's eq. (2) from [`Backend::forces`],
    /// `None` when the foot carries less than [`crate::MIN_FOOT_FORCE_N`].
    fn zmp(&self, foot: Foot) -> Option<Zmp> {
        foot_zmp(&self.forces(), foot)
    }

    /// Whether the robot has fallen (the simulation's fall test, or on
    /// hardware the sensors' fall check).
    fn fallen(&self) -> bool;

    /// Why the robot stopped, once it has: the safety stop that turned the
    /// torque off. `None` while it runs (and always in simulation).
    fn fault(&self) -> Option<String>;

    /// The control interval (s of the robot's own time).
    fn control_interval_s(&self) -> f64;

    /// The time between two goal updates of a scripted motion, such as the
    /// gait's paradigm motion (s of the robot's own time): the physics step
    /// in simulation, the servo update period on hardware.
    fn motion_step_s(&self) -> f64;

    /// Lets one motion step pass with the present goal, then refreshes the
    /// forces and the fall state (on hardware without reading the joint
    /// angles back).
    ///
    /// # Errors
    /// As [`Backend::step_control`].
    fn step_motion(&mut self) -> Result<(), Self::Error>;

    /// Motion steps in one control interval (at least one).
    fn motion_steps_per_control(&self) -> usize {
        ((self.control_interval_s() / self.motion_step_s()).round() as usize).max(1)
    }

    /// The robot's clock (s): the simulated time, or on hardware the time
    /// since it connected, in the robot's own time.
    fn time_s(&self) -> f64;

    /// What only a simulation knows of where the robot is: `None` on
    /// hardware, whose distance is measured on the floor.
    fn ground_truth(&self) -> Option<GroundTruth> {
        None
    }

    /// Turns every servo's torque off (a no-op in simulation).
    ///
    /// # Errors
    /// On hardware, the bus could not be written.
    fn torque_off(&mut self) -> Result<(), Self::Error>;
}

/// A posture or a motion the robot does not stand in: it falls, or loses
/// the foot it should stand on. Every backend's error can carry one, so a
/// scenario built on any backend says why its start does not stand.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct NotStanding(pub String);

/// A backend whose state can be set directly and copied: the simulation.
/// A scenario settles its start states on one once and copies them for
/// every episode; the real robot moves to its start instead.
pub trait Simulated: Backend + Clone {
    /// Resets to `posture` at rest, placed on the ground on the `stance`
    /// foot (`None`: both feet), the goal `posture`.
    ///
    /// # Errors
    /// The simulation fails.
    fn reset_to(&mut self, posture: &Posture, stance: Option<Foot>) -> Result<(), Self::Error>;

    /// Runs with the goal held for `seconds` (whole physics steps).
    ///
    /// # Errors
    /// The simulation fails.
    fn wait(&mut self, seconds: f64) -> Result<(), Self::Error>;

    /// The robot's weight, payload included, as its controller takes it
    /// to be (N).
    fn weight_n(&self) -> f64;

    /// From now on, resets included, the robot `perturb` describes in all
    /// that can change between episodes: the ground's tilt, the weight and
    /// a load on the back (as forces), the masses, the friction, the force
    /// sensors' gains, offset, noise and latency, the servos' play.
    ///
    /// # Errors
    /// The simulation cannot take it.
    fn set_live_perturbation(&mut self, perturb: &crate::Perturbation) -> Result<(), Self::Error>;

    /// From now on, resets included, the controller reaches the robot over
    /// `channel`: the goal period of a motion and the force frames' rate.
    ///
    /// # Errors
    /// The simulation cannot take it.
    fn set_live_channel(&mut self, channel: &crate::Channel) -> Result<(), Self::Error>;
}

/// The Bioloid's mass without a payload (kg), as `models/bioloid.xml` has
/// it: what the real robot's controller takes its weight from.
pub const MASS_KG: f64 = 1.768;

/// Standard gravity (m/s^2), MuJoCo's default and the scenes'.
pub const GRAVITY_M_S2: f64 = 9.81;

/// A borrowed backend is one too, so a controller can drive a robot it
/// does not own (the real robot across many episodes).
impl<T: Backend + ?Sized> Backend for &mut T {
    type Error = T::Error;

    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn set_goal(&mut self, posture: &Posture) {
        (**self).set_goal(posture);
    }

    fn goal(&self) -> &Posture {
        (**self).goal()
    }

    fn joint_angles(&self) -> Posture {
        (**self).joint_angles()
    }

    fn step_control(&mut self) -> Result<(), Self::Error> {
        (**self).step_control()
    }

    fn forces(&self) -> [f64; 8] {
        (**self).forces()
    }

    fn zmp(&self, foot: Foot) -> Option<Zmp> {
        (**self).zmp(foot)
    }

    fn fallen(&self) -> bool {
        (**self).fallen()
    }

    fn fault(&self) -> Option<String> {
        (**self).fault()
    }

    fn control_interval_s(&self) -> f64 {
        (**self).control_interval_s()
    }

    fn motion_step_s(&self) -> f64 {
        (**self).motion_step_s()
    }

    fn step_motion(&mut self) -> Result<(), Self::Error> {
        (**self).step_motion()
    }

    fn motion_steps_per_control(&self) -> usize {
        (**self).motion_steps_per_control()
    }

    fn time_s(&self) -> f64 {
        (**self).time_s()
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        (**self).ground_truth()
    }

    fn torque_off(&mut self) -> Result<(), Self::Error> {
        (**self).torque_off()
    }
}
