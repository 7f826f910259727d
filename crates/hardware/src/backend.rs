//! The controller's view of a robot, simulated or real.

use std::time::Duration;

use robot::posture::Posture;
use robot::{zmp_from_forces, Foot, Robot, RobotError, Zmp};
use thiserror::Error;

/// A foot carrying less than this (N) has no ZMP: the same threshold as the
/// simulated robot's ([`Robot::zmp`]; a test checks they agree).
pub const MIN_FOOT_FORCE_N: f64 = 0.5;

/// The ZMP of one foot by the paper's eq. (2) from 8 forces in
/// [`robot::FORCE_SENSORS`] order; `None` below [`MIN_FOOT_FORCE_N`].
pub fn foot_zmp(forces: &[f64; 8], foot: Foot) -> Option<Zmp> {
    let (f, o) = (forces, foot.sensor_offset());
    zmp_from_forces([f[o], f[o + 1], f[o + 2], f[o + 3]], MIN_FOOT_FORCE_N)
}

/// What a controller (the learner, `biped eval`, a gait) needs of a robot:
/// set a goal posture, wait one control interval, read the 8 filtered foot
/// forces and the ZMP, know whether the robot fell or failed, and cut the
/// torque. [`Robot`] (MuJoCo) and [`crate::HardwareRobot`] (Dynamixel bus
/// and foot sensors) implement it.
pub trait Backend {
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
    /// torque is then off): see [`BackendError`].
    fn step_control(&mut self) -> Result<(), BackendError>;

    /// The 8 foot forces (N) as a controller reads them, each the median of
    /// its last 8 samples, in [`robot::FORCE_SENSORS`] order.
    fn forces(&self) -> [f64; 8];

    /// The ZMP of one foot by the paper's eq. (2) from [`Backend::forces`],
    /// `None` when the foot carries less than [`MIN_FOOT_FORCE_N`].
    fn zmp(&self, foot: Foot) -> Option<Zmp> {
        foot_zmp(&self.forces(), foot)
    }

    /// Whether the robot has fallen (the simulation's fall test, or on
    /// hardware the sensors' fall check).
    fn fallen(&self) -> bool;

    /// Why the robot stopped, once it has: the safety stop that turned the
    /// torque off. `None` while it runs (and always in simulation).
    fn fault(&self) -> Option<String>;

    /// The control interval (s).
    fn control_interval_s(&self) -> f64;

    /// Turns every servo's torque off (a no-op in simulation).
    ///
    /// # Errors
    /// On hardware, the bus could not be written.
    fn torque_off(&mut self) -> Result<(), BackendError>;
}

/// Why a backend stopped. On hardware every variant but [`BackendError::Sim`]
/// and [`BackendError::Config`] comes with the torque turned off.
#[derive(Debug, Error)]
pub enum BackendError {
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] RobotError),
    /// A servo transaction failed: no answer, a corrupt answer, or an error bit.
    #[error("servo bus {port}: {error}{}", joint_suffix(*joint))]
    Servo {
        /// The servo bus port.
        port: String,
        /// The joint of the servo, when one was addressed.
        joint: Option<&'static str>,
        /// What happened.
        error: dynamixel::ServoError,
    },
    /// A servo read back another value than the one written.
    #[error(
        "servo bus {port}: servo {id} ({joint}) holds {register} = {actual}, wrote {expected}"
    )]
    Verify {
        /// The servo bus port.
        port: String,
        /// The servo.
        id: u8,
        /// Its joint.
        joint: &'static str,
        /// The register, e.g. `moving_speed`.
        register: &'static str,
        /// The value written.
        expected: u16,
        /// The value read back.
        actual: u16,
    },
    /// A serial port could not be opened or used.
    #[error("{port}: {message}")]
    Port {
        /// The port.
        port: String,
        /// What failed.
        message: String,
    },
    /// No valid sensor frame arrived for too long.
    #[error("sensor link {port}: no valid frame for {:.0} ms (limit {:.0} ms)", silent.as_secs_f64() * 1e3, limit.as_secs_f64() * 1e3)]
    SensorSilent {
        /// The sensor port.
        port: String,
        /// How long it had been silent.
        silent: Duration,
        /// The configured limit.
        limit: Duration,
    },
    /// The fall check fired.
    #[error("fall detected: {0}")]
    Fallen(String),
    /// Ctrl-C, SIGTERM or a stop request.
    #[error("stopped by {0}")]
    Interrupted(String),
    /// The robot stopped earlier for this reason and stays stopped.
    #[error("the robot is stopped (torque off): {0}")]
    Halted(String),
    /// A bad setting, named.
    #[error("{0}")]
    Config(String),
}

fn joint_suffix(joint: Option<&'static str>) -> String {
    joint.map(|j| format!(" (joint {j})")).unwrap_or_default()
}

impl Backend for Robot {
    fn name(&self) -> &'static str {
        "sim"
    }

    fn set_goal(&mut self, posture: &Posture) {
        Robot::set_goal(self, posture);
    }

    fn goal(&self) -> &Posture {
        Robot::goal(self)
    }

    fn joint_angles(&self) -> Posture {
        Robot::joint_angles(self)
    }

    fn step_control(&mut self) -> Result<(), BackendError> {
        Ok(Robot::step_control(self)?)
    }

    fn forces(&self) -> [f64; 8] {
        Robot::forces(self)
    }

    fn zmp(&self, foot: Foot) -> Option<Zmp> {
        Robot::zmp(self, foot)
    }

    fn fallen(&self) -> bool {
        Robot::fallen(self)
    }

    fn fault(&self) -> Option<String> {
        None
    }

    fn control_interval_s(&self) -> f64 {
        self.config().control_interval_s
    }

    fn torque_off(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
}

/// A borrowed backend is one too, so a controller can drive a robot it
/// does not own (the real robot across many episodes).
impl<T: Backend + ?Sized> Backend for &mut T {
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

    fn step_control(&mut self) -> Result<(), BackendError> {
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

    fn torque_off(&mut self) -> Result<(), BackendError> {
        (**self).torque_off()
    }
}
