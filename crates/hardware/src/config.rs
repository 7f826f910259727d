//! The real robot's settings: the links, the control loop's timing and
//! the safety limits, with their checks.

use std::sync::Arc;
use std::time::Duration;

use dynamixel::{BusConfig, FootCalibration, RobotCalibration};

use crate::HardwareError;

/// The foot sensors' default baud rate.
pub const DEFAULT_SENSOR_BAUD: u32 = 115_200;

/// A custom fall test: given the 8 filtered forces (N), whether the robot fell.
pub type FallTest = Arc<dyn Fn(&[f64; 8]) -> bool + Send + Sync>;

/// How a fall is recognised from the filtered foot forces.
#[derive(Clone)]
pub enum FallCheck {
    /// Never: only the controller decides.
    Disabled,
    /// Fallen when both feet together carry less than `min_total_n`
    /// newtons for `hold` without a break (the robot lies on its side, or
    /// was lifted).
    Unloaded {
        /// Least total force of a standing robot (N).
        min_total_n: f64,
        /// How long the force must stay below it.
        hold: Duration,
    },
    /// Fallen when the function, given the 8 filtered forces (N) after each
    /// frame, returns true.
    Custom(FallTest),
}

impl std::fmt::Debug for FallCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Disabled => f.write_str("Disabled"),
            Self::Unloaded { min_total_n, hold } => f
                .debug_struct("Unloaded")
                .field("min_total_n", min_total_n)
                .field("hold", hold)
                .finish(),
            Self::Custom(_) => f.write_str("Custom(..)"),
        }
    }
}

impl Default for FallCheck {
    /// [`FallCheck::Unloaded`] below 3 N (the robot weighs about 17 N) for 0.3 s.
    fn default() -> Self {
        Self::Unloaded {
            min_total_n: 3.0,
            hold: Duration::from_millis(300),
        }
    }
}

/// When the torque goes off by itself.
#[derive(Debug, Clone)]
pub struct SafetyConfig {
    /// The sensor link may stay without a valid frame this long (also the
    /// wait for the first frame at connection).
    pub sensor_timeout: Duration,
    /// The fall check, armed while torque is on.
    pub fall: FallCheck,
    /// Install the SIGINT/SIGTERM handling of [`crate::signals`].
    pub handle_signals: bool,
    /// Turn torque off when the robot is dropped (a controller that ends
    /// leaves the servos limp: hold the robot).
    pub torque_off_on_drop: bool,
}

impl Default for SafetyConfig {
    /// A 0.5 s sensor timeout, the default fall check, signals handled,
    /// torque off on drop.
    fn default() -> Self {
        Self {
            sensor_timeout: Duration::from_millis(500),
            fall: FallCheck::default(),
            handle_signals: true,
            torque_off_on_drop: true,
        }
    }
}

/// The servo update period of a scripted motion (s): three of the
/// simulation's physics steps, one SYNC_WRITE of about 100 bytes each, a
/// millisecond of the bus at 1 Mbps.
pub const DEFAULT_MOTION_STEP_S: f64 = 0.024;

/// Everything [`HardwareRobot::connect`](crate::HardwareRobot::connect) needs besides the two ports.
#[derive(Debug, Clone)]
pub struct HardwareConfig {
    /// Which servo drives which joint, directions, offsets, limits, speed,
    /// torque limit, baud rate.
    pub calibration: RobotCalibration,
    /// Foot sensor counts to newtons.
    pub foot: FootCalibration,
    /// Baud rate of the servo bus; `None` takes the calibration's.
    pub servo_baud: Option<u32>,
    /// Baud rate of the sensor link.
    pub sensor_baud: u32,
    /// Time between two decisions (s of the robot's own time).
    pub control_interval_s: f64,
    /// Time between two goal updates of a scripted motion, such as the
    /// gait's paradigm motion (s of the robot's own time).
    pub motion_step_s: f64,
    /// The robot's seconds per wall-clock second: 1 on the real robot; the
    /// emulator's speed when it runs faster than real time.
    pub time_scale: f64,
    /// Bus timeouts, retries and status return level.
    pub bus: BusConfig,
    /// When the torque goes off by itself.
    pub safety: SafetyConfig,
    /// Enable torque at connection (false: only read the robot).
    pub enable_torque: bool,
}

impl Default for HardwareConfig {
    /// Default calibrations, the sensors at [`DEFAULT_SENSOR_BAUD`], the
    /// simulation's control interval, default bus and safety settings, torque on.
    fn default() -> Self {
        Self {
            calibration: RobotCalibration::default(),
            foot: FootCalibration::default(),
            servo_baud: None,
            sensor_baud: DEFAULT_SENSOR_BAUD,
            control_interval_s: bioloid::DEFAULT_CONTROL_INTERVAL_S,
            motion_step_s: DEFAULT_MOTION_STEP_S,
            time_scale: 1.0,
            bus: BusConfig::default(),
            safety: SafetyConfig::default(),
            enable_torque: true,
        }
    }
}

impl HardwareConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`HardwareError::Config`] naming the first bad one.
    pub fn validate(&self) -> Result<(), HardwareError> {
        self.calibration
            .validate()
            .map_err(|e| HardwareError::Config(format!("robot calibration: {e}")))?;
        if !(self.control_interval_s > 0.0 && self.control_interval_s <= 10.0) {
            return Err(HardwareError::Config(format!(
                "control_interval_s = {}: expected a time in (0, 10] s",
                self.control_interval_s
            )));
        }
        if !(self.motion_step_s > 0.0 && self.motion_step_s <= self.control_interval_s) {
            return Err(HardwareError::Config(format!(
                "motion_step_s = {}: expected a time in (0, control_interval_s = {}] s",
                self.motion_step_s, self.control_interval_s
            )));
        }
        if !(self.time_scale > 0.0 && self.time_scale <= 100.0) {
            return Err(HardwareError::Config(format!(
                "time_scale = {}: expected a factor in (0, 100]",
                self.time_scale
            )));
        }
        if self.sensor_baud == 0 || self.servo_baud == Some(0) {
            return Err(HardwareError::Config(
                "baud rate 0: expected a positive baud rate".into(),
            ));
        }
        if self.safety.sensor_timeout.is_zero() {
            return Err(HardwareError::Config(
                "sensor_timeout = 0: expected a positive duration".into(),
            ));
        }
        if let FallCheck::Unloaded { min_total_n, .. } = self.safety.fall {
            if !min_total_n.is_finite() || min_total_n < 0.0 {
                return Err(HardwareError::Config(format!(
                    "fall check min_total_n = {min_total_n}: expected a force >= 0 N"
                )));
            }
        }
        Ok(())
    }
}
