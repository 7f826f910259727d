//! The simulated robot's settings and their checks.

use super::*;

/// Settings of the simulated robot.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Time between two decisions of a controller (s). Long enough for the
    /// servos to reach an action's posture and for most of the sway to die
    /// before the ZMP is read, so that the ZMP label is (nearly) the state:
    /// at 0.1 s the reading is dominated by the motion's reaction and
    /// one-leg balance is not learned; at 0.2 s it is learned, but some
    /// seeds still fall often after 1000 episodes; 0.3 s (38 physics steps)
    /// learns reliably (measured in issue 3).
    pub control_interval_s: f64,
    /// Servo speed limit (rad/s): 59 rpm, the AX-12A's no-load speed. No
    /// commanded position moves faster.
    pub servo_max_speed_rad_s: f64,
    /// The moving speed the controller asks of the servos (rad/s, at most
    /// the limit), as the paper's controller sends a velocity with each
    /// position. The servos' damping already smooths each move, so the
    /// default is the limit.
    pub moving_speed_rad_s: f64,
    /// Samples in the median filter of each force sensor (the paper's 8).
    pub median_window: usize,
    /// Mass carried on the torso's back (kg): the paper's item is 0.2.
    pub payload_kg: f64,
}

/// The AX-12A's no-load speed, 59 rpm (rad/s).
const MAX_SPEED_RAD_S: f64 = 59.0 * std::f64::consts::TAU / 60.0;

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            control_interval_s: bioloid::DEFAULT_CONTROL_INTERVAL_S,
            servo_max_speed_rad_s: MAX_SPEED_RAD_S,
            moving_speed_rad_s: MAX_SPEED_RAD_S,
            median_window: 8,
            payload_kg: 0.0,
        }
    }
}

impl RobotConfig {
    /// Checks every setting.
    ///
    /// # Errors
    /// [`RobotError::Setting`] naming the first bad one.
    pub fn validate(&self) -> Result<(), RobotError> {
        let bad = |field, value, expected: &str| {
            Err(RobotError::Setting {
                field,
                value,
                expected: expected.into(),
            })
        };
        if !(self.control_interval_s > 0.0 && self.control_interval_s <= 10.0) {
            return bad(
                "control_interval_s",
                self.control_interval_s,
                "a time in (0, 10] s",
            );
        }
        if !(self.servo_max_speed_rad_s > 0.0 && self.servo_max_speed_rad_s.is_finite()) {
            return bad(
                "servo_max_speed_rad_s",
                self.servo_max_speed_rad_s,
                "a positive speed",
            );
        }
        if !(self.moving_speed_rad_s > 0.0 && self.moving_speed_rad_s <= self.servo_max_speed_rad_s)
        {
            return bad(
                "moving_speed_rad_s",
                self.moving_speed_rad_s,
                "a speed in (0, servo_max_speed_rad_s]",
            );
        }
        if self.median_window == 0 || self.median_window > 1000 {
            return bad(
                "median_window",
                self.median_window as f64,
                "1 to 1000 samples",
            );
        }
        if !(self.payload_kg >= 0.0 && self.payload_kg <= 2.0) {
            return bad("payload_kg", self.payload_kg, "a mass in [0, 2] kg");
        }
        Ok(())
    }
}
