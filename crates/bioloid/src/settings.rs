//! The robot's settings (read by the simulation; the control interval and
//! the speeds are what the real robot's controller is asked for too), and
//! the error every setting out of its range gives.

/// A setting out of its range: the robot's, the gait's or the learner's.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: expected {expected}")]
pub struct SettingError {
    /// The setting's name, as in the configuration file.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What is allowed.
    pub expected: String,
}

impl SettingError {
    /// `Ok` when `ok`, else the error for `field = value`.
    pub fn check(ok: bool, field: &'static str, value: f64, expected: &str) -> Result<(), Self> {
        if ok {
            Ok(())
        } else {
            Err(SettingError {
                field,
                value,
                expected: expected.into(),
            })
        }
    }
}

/// Settings of the robot (`[robot]` in a configuration file).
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
            control_interval_s: crate::DEFAULT_CONTROL_INTERVAL_S,
            servo_max_speed_rad_s: MAX_SPEED_RAD_S,
            moving_speed_rad_s: MAX_SPEED_RAD_S,
            median_window: 8,
            payload_kg: 0.0,
        }
    }
}

impl RobotConfig {
    /// The weight of the robot with this payload, by the model's mass
    /// ([`crate::MASS_KG`]): what the real robot's controller takes it to
    /// weigh (N).
    pub fn nominal_weight_n(&self) -> f64 {
        (crate::MASS_KG + self.payload_kg) * crate::GRAVITY_M_S2
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// The first one out of its range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let check = SettingError::check;
        check(
            self.control_interval_s > 0.0 && self.control_interval_s <= 10.0,
            "control_interval_s",
            self.control_interval_s,
            "a time in (0, 10] s",
        )?;
        check(
            self.servo_max_speed_rad_s > 0.0 && self.servo_max_speed_rad_s.is_finite(),
            "servo_max_speed_rad_s",
            self.servo_max_speed_rad_s,
            "a positive speed",
        )?;
        check(
            self.moving_speed_rad_s > 0.0 && self.moving_speed_rad_s <= self.servo_max_speed_rad_s,
            "moving_speed_rad_s",
            self.moving_speed_rad_s,
            "a speed in (0, servo_max_speed_rad_s]",
        )?;
        check(
            self.median_window != 0 && self.median_window <= 1000,
            "median_window",
            self.median_window as f64,
            "1 to 1000 samples",
        )?;
        check(
            self.payload_kg >= 0.0 && self.payload_kg <= 2.0,
            "payload_kg",
            self.payload_kg,
            "a mass in [0, 2] kg",
        )
    }
}
