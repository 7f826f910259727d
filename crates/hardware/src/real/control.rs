//! The control step of the real robot: the goal sent, the interval waited
//! out on the wall clock watching for a stop, the sensors and servos read
//! back; and the [`Backend`] built on it.

use std::time::{Duration, Instant};

use bioloid::posture::Posture;
use bioloid::Backend;

use super::HardwareRobot;
use crate::monitor::{lock, Stop};
use crate::{servos, HardwareError};

impl HardwareRobot {
    /// Sends the goal (for a `motion` step at the speeds that reach it as
    /// the step ends, else at the calibration's), waits `wall` on the wall
    /// clock watching for a stop, takes the filtered forces and, with
    /// `read_angles`, reads every servo's present position (which also
    /// checks its error bits).
    pub(crate) fn wait_with_goal(
        &mut self,
        wall: Duration,
        read_angles: bool,
        motion: bool,
    ) -> Result<(), HardwareError> {
        self.latched()?;
        if let Some(message) = self.goal_error.take() {
            return Err(HardwareError::Config(message));
        }
        let speeds = if motion {
            servos::speeds_between(
                &self.calibration,
                &self.sent,
                &self.goal,
                self.motion_step_s,
            )
        } else {
            [self.calibration.moving_speed; dynamixel::JOINT_COUNT]
        };
        let sent = {
            let mut bus = lock(&self.shared.bus);
            servos::write_goal_at(
                &mut bus,
                &self.calibration,
                &self.goal,
                &speeds,
                &self.shared.servo_port,
            )
        };
        if let Err(e) = sent {
            self.shared.trip(Stop::Servo(e.to_string()));
            return Err(e);
        }
        self.sent = self.goal;
        let deadline = Instant::now() + wall;
        let mut fell = false;
        loop {
            fell = fell || self.interval_stop()?;
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(5)));
        }
        {
            let m = lock(&self.shared.monitor);
            self.forces = m.reader.forces();
            self.fallen = m.fallen;
        }
        if fell || !read_angles {
            return self.interval_stop().map(drop);
        }
        let angles = {
            let mut bus = lock(&self.shared.bus);
            servos::read_angles(&mut bus, &self.calibration, &self.shared.servo_port)
        };
        match angles {
            Ok(angles) => self.angles = angles,
            Err(e) => {
                self.shared.trip(Stop::Servo(e.to_string()));
                return Err(e);
            }
        }
        self.interval_stop().map(drop)
    }

    pub(crate) fn latched(&self) -> Result<(), HardwareError> {
        match self.shared.stopped() {
            None => Ok(()),
            Some(stop) => Err(stop.error(&self.shared.sensor_port)),
        }
    }

    /// A stop that arrived during this interval: a fall is reported through
    /// [`Backend::fallen`], anything else as the error.
    pub(crate) fn interval_stop(&self) -> Result<bool, HardwareError> {
        match self.shared.stopped() {
            None => Ok(false),
            Some(Stop::Fallen(_)) => Ok(true),
            Some(stop) => Err(stop.error(&self.shared.sensor_port)),
        }
    }
}

impl Backend for HardwareRobot {
    type Error = HardwareError;

    fn name(&self) -> &'static str {
        "hardware"
    }

    /// Clamps to the calibration's joint limits; a posture with a NaN is
    /// refused whole (the previous goal stays) and the next
    /// [`Backend::step_control`] reports it.
    fn set_goal(&mut self, posture: &Posture) {
        match servos::clamp_to_limits(&self.calibration, posture) {
            Ok(goal) => self.goal = goal,
            Err(joint) => {
                self.goal_error = Some(format!("goal posture refused: joint {joint} is NaN"));
            }
        }
    }

    fn goal(&self) -> &Posture {
        &self.goal
    }

    fn joint_angles(&self) -> Posture {
        self.angles
    }

    fn step_control(&mut self) -> Result<(), HardwareError> {
        self.unread_motion_steps = 0;
        self.wait_with_goal(self.interval, true, false)
    }

    fn forces(&self) -> [f64; 8] {
        self.forces
    }

    fn fallen(&self) -> bool {
        self.fallen || lock(&self.shared.monitor).fallen
    }

    fn fault(&self) -> Option<String> {
        self.shared
            .stopped()
            .map(|s| s.describe(&self.shared.sensor_port))
    }

    fn control_interval_s(&self) -> f64 {
        self.control_interval_s
    }

    fn motion_step_s(&self) -> f64 {
        self.motion_step_s
    }

    /// As [`Backend::step_control`] over a motion step, reading the joint
    /// angles back (and so the servos' error bits) once a control interval
    /// of motion steps has passed, not at every step.
    /// Once a fall has stopped the robot, a motion step does nothing: the
    /// fall is the motion's outcome, which its caller reads from
    /// [`Backend::fallen`] at the end of the control interval.
    fn step_motion(&mut self) -> Result<(), HardwareError> {
        if self.fallen() && matches!(self.shared.stopped(), Some(Stop::Fallen(_))) {
            return Ok(());
        }
        self.unread_motion_steps += 1;
        let read = self.unread_motion_steps >= self.motion_steps_per_control();
        if read {
            self.unread_motion_steps = 0;
        }
        self.wait_with_goal(self.motion_interval, read, true)
    }

    fn time_s(&self) -> f64 {
        self.connected.elapsed().as_secs_f64() * self.time_scale
    }

    /// Turns the torque off and stops the robot: later
    /// [`Backend::step_control`] calls fail until [`HardwareRobot::rearm`].
    fn torque_off(&mut self) -> Result<(), HardwareError> {
        {
            let mut m = lock(&self.shared.monitor);
            m.fall_armed = false;
            m.silence_armed = false;
            if m.stop.is_none() {
                m.stop = Some(Stop::TorqueOff);
            }
        }
        servos::torque_off(&mut lock(&self.shared.bus))
            .map_err(|e| servos::servo_error(&self.shared.servo_port, &self.calibration, e))
    }
}
