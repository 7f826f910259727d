//! The simulated robot as a [`Backend`] and a [`Simulated`] one.

use crate::posture::Posture;
use crate::{Backend, Foot, Robot, RobotError, Simulated, Zmp};
use bioloid::GroundTruth;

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

    fn motion_step_s(&self) -> f64 {
        self.timestep() * self.physics_steps_per_motion() as f64
    }

    fn step_motion(&mut self) -> Result<(), RobotError> {
        match self.physics_steps_per_motion() {
            // Directly, as before: a goal reached in one step stays exact.
            1 => self.step_physics(),
            _ => self.step_motion_spread(),
        }
    }

    fn motion_steps_per_control(&self) -> usize {
        let per_motion = self.physics_steps_per_motion() as f64;
        (self.steps_per_control() as f64 / per_motion)
            .round()
            .max(1.0) as usize
    }

    fn time_s(&self) -> f64 {
        self.time()
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        Some(GroundTruth {
            torso_x_m: self.torso_position()[0],
            torso_heading_deg: self.torso_heading_deg(),
            seesaw_tilt_deg: self.seesaw_tilt_deg(),
            seesaw_pivot_x_m: self.seesaw_pivot_x(),
            past_finish: self.past_finish(),
        })
    }

    fn torque_off(&mut self) -> Result<(), RobotError> {
        Ok(())
    }
}

impl Simulated for Robot {
    fn reset_to(&mut self, posture: &Posture, stance: Option<Foot>) -> Result<(), RobotError> {
        Robot::reset_to(self, posture, stance)
    }

    fn wait(&mut self, seconds: f64) -> Result<(), RobotError> {
        Robot::wait(self, seconds)
    }

    fn weight_n(&self) -> f64 {
        self.believed_weight()
    }

    fn set_live_perturbation(&mut self, perturb: &bioloid::Perturbation) -> Result<(), RobotError> {
        Robot::set_live_perturbation(self, perturb)
    }

    fn set_live_channel(&mut self, channel: &bioloid::Channel) -> Result<(), RobotError> {
        Robot::set_live_channel(self, channel)
    }
}
