//! The robot calibration file: which servo drives which joint, and how.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;
use thiserror::Error;

use crate::ax12::{CENTER_TICKS, DEG_PER_TICK, MAX_VALUE};
use crate::bus::DEFAULT_BAUD;
use crate::protocol::MAX_SERVO_ID;

/// Number of joints (and servos) of the Bioloid type-A humanoid.
pub const JOINT_COUNT: usize = bioloid::posture::JOINTS.len();

/// Joint names in servo-ID order: joint `i` is driven by servo `i + 1` by
/// default (the list the simulation names its joints by).
pub const JOINT_NAMES: [&str; JOINT_COUNT] = bioloid::posture::JOINTS;

/// A malformed or invalid calibration file (robot or foot sensors).
#[derive(Debug, Error)]
pub enum CalibrationError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML, or a value of the wrong type (the message names the key).
    #[error("{0}")]
    Toml(#[from] toml::de::Error),
    /// A value of the right type but out of range.
    #[error("{field}: expected {expected}, got {value}")]
    Invalid {
        /// The key, e.g. `joints.r_knee.direction`.
        field: String,
        /// What is accepted.
        expected: String,
        /// What was found.
        value: String,
    },
    /// A joint angle to convert was NaN.
    #[error("joint {joint}: angle is NaN")]
    NotANumber {
        /// The joint's name.
        joint: &'static str,
    },
}

impl CalibrationError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        expected: impl Into<String>,
        value: impl ToString,
    ) -> Self {
        Self::Invalid {
            field: field.into(),
            expected: expected.into(),
            value: value.to_string(),
        }
    }
}

pub(crate) fn read_file(path: &Path) -> Result<String, CalibrationError> {
    std::fs::read_to_string(path).map_err(|source| CalibrationError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Sorts a table keyed by names into `names` order, rejecting unknown names.
pub(crate) fn by_name<T, const N: usize>(
    section: &str,
    mut map: BTreeMap<String, T>,
    names: &[&str; N],
) -> Result<[Option<T>; N], CalibrationError> {
    let ordered = names.map(|name| map.remove(name));
    match map.into_keys().next() {
        Some(unknown) => Err(CalibrationError::invalid(
            section,
            format!("one of {}", names.join(", ")),
            unknown,
        )),
        None => Ok(ordered),
    }
}

/// Quotes a string as a TOML basic string.
pub(crate) fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// Sign from joint angle to servo ticks: how the servo is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(try_from = "i8")]
pub enum Direction {
    /// `+1`: a positive joint angle is a counter-clockwise servo turn.
    #[default]
    Normal,
    /// `-1`: a positive joint angle is a clockwise servo turn.
    Reversed,
}

impl Direction {
    /// `1.0` or `-1.0`.
    pub fn sign(self) -> f64 {
        match self {
            Self::Normal => 1.0,
            Self::Reversed => -1.0,
        }
    }
}

impl TryFrom<i8> for Direction {
    type Error = String;
    fn try_from(value: i8) -> Result<Self, String> {
        match value {
            1 => Ok(Self::Normal),
            -1 => Ok(Self::Reversed),
            other => Err(format!("direction: expected 1 or -1, got {other}")),
        }
    }
}

/// How one joint maps to its servo.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCalibration {
    /// Servo ID.
    pub id: u8,
    /// Mounting direction.
    pub direction: Direction,
    /// Ticks added to the centre (512) for joint angle 0.
    pub zero_offset: i16,
    /// Lowest joint angle commanded, degrees.
    pub min_deg: f64,
    /// Highest joint angle commanded, degrees.
    pub max_deg: f64,
}

impl JointCalibration {
    /// Default calibration of joint `index` (0-based): servo `index + 1`,
    /// normal direction, no offset, ±150°.
    pub fn default_for(index: usize) -> Self {
        Self {
            // why: JOINT_COUNT is far below 254, so the cast cannot truncate.
            id: (index + 1) as u8,
            direction: Direction::Normal,
            zero_offset: 0,
            min_deg: -150.0,
            max_deg: 150.0,
        }
    }

    /// Goal ticks for a joint angle in radians: clamped to the joint limits,
    /// rounded to the nearest tick and clamped to 0..=1023. `None` for NaN.
    pub fn angle_to_ticks(&self, angle: f64) -> Option<u16> {
        if angle.is_nan() {
            return None;
        }
        let degrees = angle.to_degrees().clamp(self.min_deg, self.max_deg);
        let ticks = f64::from(CENTER_TICKS)
            + f64::from(self.zero_offset)
            + self.direction.sign() * degrees / DEG_PER_TICK;
        Some(ticks.round().clamp(0.0, f64::from(MAX_VALUE)) as u16)
    }

    /// Joint angle in radians of a servo position (not clamped to the limits).
    pub fn ticks_to_angle(&self, ticks: u16) -> f64 {
        let from_zero = f64::from(ticks) - f64::from(CENTER_TICKS) - f64::from(self.zero_offset);
        (self.direction.sign() * from_zero * DEG_PER_TICK).to_radians()
    }
}

/// The robot calibration file. Its TOML format ([`RobotCalibration::to_toml_string`]
/// writes it with comments; every key is optional and defaults as in [`Default`]):
///
/// ```toml
/// port = "/dev/ttyUSB0"   # serial device of the servo bus
/// baud = 1000000          # bits per second
/// moving_speed = 200      # AX-12A units, 1..=1023 (0.111 rpm each); 0 = fastest
/// torque_limit = 1023     # 0..=1023 of stall torque
///
/// [joints.r_shoulder_pitch]
/// id = 1                  # servo ID, 0..=253, one per joint
/// direction = 1           # 1 or -1
/// zero_offset = 0         # ticks, -1023..=1023: goal = 512 + offset at angle 0
/// min_deg = -150.0        # joint limits, degrees, min < max
/// max_deg = 150.0
/// # ... one table per joint of JOINT_NAMES
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RobotCalibration {
    /// Serial device of the servo bus.
    pub port: String,
    /// Baud rate.
    pub baud: u32,
    /// Moving speed written to every servo, raw units.
    pub moving_speed: u16,
    /// Torque limit written to every servo, raw units.
    pub torque_limit: u16,
    /// The joints, in [`JOINT_NAMES`] order.
    pub joints: [JointCalibration; JOINT_COUNT],
}

impl Default for RobotCalibration {
    /// `/dev/ttyUSB0` at 1 Mbps, speed 200 (about 22 rpm), full torque,
    /// servo IDs 1..=18 with [`JointCalibration::default_for`].
    fn default() -> Self {
        Self {
            port: "/dev/ttyUSB0".to_owned(),
            baud: DEFAULT_BAUD,
            moving_speed: 200,
            torque_limit: 1023,
            joints: std::array::from_fn(JointCalibration::default_for),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    port: Option<String>,
    baud: Option<u32>,
    moving_speed: Option<u16>,
    torque_limit: Option<u16>,
    #[serde(default)]
    joints: BTreeMap<String, RawJoint>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    id: Option<u8>,
    direction: Option<Direction>,
    zero_offset: Option<i16>,
    min_deg: Option<f64>,
    max_deg: Option<f64>,
}

impl RobotCalibration {
    /// Parses and validates a calibration file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, CalibrationError> {
        let raw: RawFile = toml::from_str(text)?;
        let default = Self::default();
        let joints = by_name("joints", raw.joints, &JOINT_NAMES)?;
        let mut index = 0;
        let joints = joints.map(|raw| {
            let d = JointCalibration::default_for(index);
            index += 1;
            match raw {
                None => d,
                Some(r) => JointCalibration {
                    id: r.id.unwrap_or(d.id),
                    direction: r.direction.unwrap_or(d.direction),
                    zero_offset: r.zero_offset.unwrap_or(d.zero_offset),
                    min_deg: r.min_deg.unwrap_or(d.min_deg),
                    max_deg: r.max_deg.unwrap_or(d.max_deg),
                },
            }
        });
        let calibration = Self {
            port: raw.port.unwrap_or(default.port),
            baud: raw.baud.unwrap_or(default.baud),
            moving_speed: raw.moving_speed.unwrap_or(default.moving_speed),
            torque_limit: raw.torque_limit.unwrap_or(default.torque_limit),
            joints,
        };
        calibration.validate()?;
        Ok(calibration)
    }

    /// Reads, parses and validates a calibration file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CalibrationError> {
        Self::from_toml_str(&read_file(path.as_ref())?)
    }

    /// Checks every value's range and that servo IDs are unique.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        if self.baud == 0 {
            return Err(CalibrationError::invalid("baud", "a positive baud rate", 0));
        }
        for (field, value) in [
            ("moving_speed", self.moving_speed),
            ("torque_limit", self.torque_limit),
        ] {
            if value > MAX_VALUE {
                return Err(CalibrationError::invalid(field, "0..=1023", value));
            }
        }
        let mut ids = HashMap::new();
        for (name, joint) in JOINT_NAMES.iter().zip(&self.joints) {
            let field = |key: &str| format!("joints.{name}.{key}");
            if joint.id > MAX_SERVO_ID {
                return Err(CalibrationError::invalid(
                    field("id"),
                    "a servo ID in 0..=253",
                    joint.id,
                ));
            }
            if let Some(other) = ids.insert(joint.id, name) {
                return Err(CalibrationError::invalid(
                    field("id"),
                    format!("an ID not used by joint {other}"),
                    joint.id,
                ));
            }
            if !(-1023..=1023).contains(&joint.zero_offset) {
                return Err(CalibrationError::invalid(
                    field("zero_offset"),
                    "-1023..=1023",
                    joint.zero_offset,
                ));
            }
            if !joint.min_deg.is_finite() {
                return Err(CalibrationError::invalid(
                    field("min_deg"),
                    "a finite number",
                    joint.min_deg,
                ));
            }
            if !joint.max_deg.is_finite() || joint.max_deg <= joint.min_deg {
                return Err(CalibrationError::invalid(
                    field("max_deg"),
                    format!("a finite number above min_deg ({})", joint.min_deg),
                    joint.max_deg,
                ));
            }
        }
        Ok(())
    }

    /// The file's text, with comments; [`RobotCalibration::from_toml_str`] reads it back.
    pub fn to_toml_string(&self) -> String {
        let mut out = String::new();
        // why: writing to a String cannot fail.
        let _ = writeln!(
            out,
            "# Bioloid servo calibration. Joint angle 0 = servo goal 512 + zero_offset.\n\
             port = {}  # serial device of the servo bus\n\
             baud = {}  # bits per second\n\
             moving_speed = {}  # AX-12A units 1..=1023 (0.111 rpm each); 0 = fastest\n\
             torque_limit = {}  # 0..=1023 of stall torque",
            toml_string(&self.port),
            self.baud,
            self.moving_speed,
            self.torque_limit
        );
        for (name, j) in JOINT_NAMES.iter().zip(&self.joints) {
            let direction = if j.direction == Direction::Normal {
                1
            } else {
                -1
            };
            let _ = writeln!(
                out,
                "\n[joints.{name}]\nid = {}\ndirection = {direction}  # 1 or -1\nzero_offset = {}  # ticks\nmin_deg = {:?}\nmax_deg = {:?}",
                j.id, j.zero_offset, j.min_deg, j.max_deg
            );
        }
        out
    }

    /// The calibration of joint `name`.
    pub fn joint(&self, name: &str) -> Option<&JointCalibration> {
        JOINT_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| &self.joints[i])
    }

    /// `(servo ID, goal ticks)` for joint angles in radians in [`JOINT_NAMES`]
    /// order, each clamped to its joint's limits (ready for
    /// [`crate::Bus::sync_write_u16`] at [`crate::ax12::GOAL_POSITION`]).
    pub fn goal_ticks(
        &self,
        angles: &[f64; JOINT_COUNT],
    ) -> Result<[(u8, u16); JOINT_COUNT], CalibrationError> {
        let mut goals = [(0, 0); JOINT_COUNT];
        for (i, (joint, &angle)) in self.joints.iter().zip(angles).enumerate() {
            let ticks = joint
                .angle_to_ticks(angle)
                .ok_or(CalibrationError::NotANumber {
                    joint: JOINT_NAMES[i],
                })?;
            goals[i] = (joint.id, ticks);
        }
        Ok(goals)
    }

    /// Joint angles in radians of servo positions given in [`JOINT_NAMES`] order.
    pub fn angles(&self, ticks: &[u16; JOINT_COUNT]) -> [f64; JOINT_COUNT] {
        std::array::from_fn(|i| self.joints[i].ticks_to_angle(ticks[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let mut calibration = RobotCalibration {
            port: "/dev/tty \"odd\"".into(),
            ..RobotCalibration::default()
        };
        calibration.joints[3].direction = Direction::Reversed;
        calibration.joints[3].zero_offset = -12;
        calibration.joints[12].min_deg = -5.5;
        let text = calibration.to_toml_string();
        assert_eq!(
            RobotCalibration::from_toml_str(&text).ok(),
            Some(calibration)
        );
        assert_eq!(
            RobotCalibration::from_toml_str("").ok(),
            Some(RobotCalibration::default())
        );
    }

    #[test]
    fn errors_name_field_and_expectation() {
        let message = |text: &str| match RobotCalibration::from_toml_str(text) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        };
        let m = message("[joints.r_knee]\ndirection = 2\n");
        assert!(
            m.contains("direction") && m.contains("expected 1 or -1, got 2"),
            "{m}"
        );
        let m = message("[joints.r_kne]\nid = 3\n");
        assert!(
            m.contains("joints") && m.contains("r_kne") && m.contains("r_knee"),
            "{m}"
        );
        let m = message("[joints.r_knee]\nid = 1\n");
        assert!(
            m.contains("joints.r_knee.id") && m.contains("r_shoulder_pitch"),
            "{m}"
        );
        let m = message("[joints.r_knee]\nmin_deg = 10\nmax_deg = -10\n");
        assert!(m.contains("joints.r_knee.max_deg"), "{m}");
        let m = message("baud = \"fast\"\n");
        assert!(m.contains("baud") && m.contains("u32"), "{m}");
        let m = message("torque_limit = 2000\n");
        assert!(
            m.contains("torque_limit: expected 0..=1023, got 2000"),
            "{m}"
        );
        let m = message("speed = 3\n");
        assert!(m.contains("speed"), "{m}");
    }

    #[test]
    fn angles_map_to_clamped_ticks_and_back() {
        let mut calibration = RobotCalibration::default();
        calibration.joints[1].direction = Direction::Reversed;
        calibration.joints[2].zero_offset = 10;
        calibration.joints[3].max_deg = 30.0;
        let mut angles = [0.0; JOINT_COUNT];
        angles[1] = 0.5;
        angles[3] = 1.0;
        let goals = calibration
            .goal_ticks(&angles)
            .unwrap_or([(0, 0); JOINT_COUNT]);
        assert_eq!(goals[0], (1, 512));
        assert_eq!(goals[1], (2, 512 - 98)); // 0.5 rad = 28.65° = 97.7 ticks
        assert_eq!(goals[2], (3, 522));
        assert_eq!(goals[3], (4, 512 + 102)); // clamped to 30° = 102.3 ticks
        let back = calibration.angles(&goals.map(|(_, t)| t));
        assert!((back[1] - 0.5).abs() < DEG_PER_TICK.to_radians());
        assert!((back[3] - 30f64.to_radians()).abs() < DEG_PER_TICK.to_radians());
        angles[5] = f64::NAN;
        assert!(matches!(
            calibration.goal_ticks(&angles),
            Err(CalibrationError::NotANumber { joint: "l_elbow" })
        ));
    }
}
