//! The simulated robot as a [`Backend`].

use crate::posture::Posture;
use crate::{Backend, Foot, Robot, RobotError, Zmp};

impl Backend for Robot {
    type Error = RobotError;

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

    fn step_control(&mut self) -> Result<(), RobotError> {
        Robot::step_control(self)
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

    fn torque_off(&mut self) -> Result<(), RobotError> {
        Ok(())
    }
}
