//! The control step of the real robot: the goal sent, the interval waited
//! out on the wall clock watching for a stop, the sensors and servos read
//! back; and the [`Backend`] built on it.

use std::time::{Duration, Instant};

use bioloid::posture::Posture;
use bioloid::Backend;
use dynamixel::JOINT_COUNT;

use super::HardwareRobot;
use crate::monitor::{lock, Stop};
use crate::{servos, HardwareError};

/// Periods without an interval after which the control loop counts a
/// pause and starts its schedule afresh instead of making up the time.
const PAUSE_PERIODS: u32 = 10;

impl HardwareRobot {
    /// Sends the goal, waits `wall` on the wall clock watching for a stop,
    /// takes the filtered forces and reads `servo_reads` servos' present
    /// positions, taking turns from where the last read stopped (which
    /// also checks their error bits).
    pub(crate) fn wait_with_goal(
        &mut self,
        wall: Duration,
        servo_reads: usize,
    ) -> Result<(), HardwareError> {
        self.latched()?;
        if let Some(message) = self.goal_error.take() {
            return Err(HardwareError::Config(message));
        }
        let started = Instant::now();
        let sent = {
            let mut bus = lock(&self.shared.bus);
            servos::write_goal(
                &mut bus,
                &self.calibration,
                &self.goal,
                &self.shared.servo_port,
            )
        };
        if let Err(e) = sent {
            self.shared.trip(Stop::Servo(e.to_string()));
            return Err(e);
        }
        let deadline = self.interval_deadline(started, wall);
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
            if let Some((arrived, _)) = m.reader.last_frame() {
                let age = arrived.elapsed().as_secs_f64();
                self.timing.worst_frame_age_s = self.timing.worst_frame_age_s.max(age);
            }
        }
        if fell {
            return self.interval_stop().map(drop);
        }
        for _ in 0..servo_reads {
            let joint = self.next_servo_read;
            let angle = {
                let mut bus = lock(&self.shared.bus);
                servos::read_angle(&mut bus, &self.calibration, &self.shared.servo_port, joint)
            };
            match angle {
                Ok(angle) => self.angles[joint] = angle,
                Err(e) => {
                    self.shared.trip(Stop::Servo(e.to_string()));
                    return Err(e);
                }
            }
            self.next_servo_read = (joint + 1) % JOINT_COUNT;
        }
        self.interval_stop().map(drop)
    }

    /// When an interval of `wall` whose bus work began at `started` ends:
    /// a period after the previous interval ended, so that an interval the
    /// bus or the machine delayed is made up by the next ones; unless the
    /// previous one ended [`PAUSE_PERIODS`] periods ago (a pause between
    /// walks), which restarts the schedule from `started`.
    fn interval_deadline(&mut self, started: Instant, wall: Duration) -> Instant {
        let now = Instant::now();
        self.timing.intervals += 1;
        let deadline = match self.interval_end {
            Some(end) if started.saturating_duration_since(end) <= wall * PAUSE_PERIODS => {
                let bus = now.saturating_duration_since(end);
                self.timing.worst_bus_s = self.timing.worst_bus_s.max(bus.as_secs_f64());
                if bus > wall {
                    self.timing.late += 1;
                }
                end + wall
            }
            _ => {
                self.timing.restarts += 1;
                started + wall
            }
        };
        self.interval_end = Some(deadline);
        deadline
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
        self.wait_with_goal(self.interval, JOINT_COUNT)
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

    /// As [`Backend::step_control`] over a motion step, reading a few
    /// servos back (and so their error bits) in turn, so that each servo is
    /// read once a control interval of motion steps and no step waits for
    /// all 18 answers.
    /// Once a fall has stopped the robot, a motion step does nothing: the
    /// fall is the motion's outcome, which its caller reads from
    /// [`Backend::fallen`] at the end of the control interval.
    fn step_motion(&mut self) -> Result<(), HardwareError> {
        if self.fallen() && matches!(self.shared.stopped(), Some(Stop::Fallen(_))) {
            return Ok(());
        }
        let reads = JOINT_COUNT.div_ceil(self.motion_steps_per_control());
        self.wait_with_goal(self.motion_interval, reads)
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
