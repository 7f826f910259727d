//! The servo-bus sequences of the robot, over any [`Port`] (a serial port,
//! the emulator, or a [`dynamixel::DryRunPort`] that records the packets).
//!
//! Start-up ([`prepare`] then [`enable_torque`]): ping every servo of the
//! calibration, write the moving speed and torque limit to all (two
//! SYNC_WRITEs) and read them back, read the present positions, make them
//! the goal (so that enabling torque moves nothing), and only then enable
//! torque (one SYNC_WRITE). Every goal afterwards is one SYNC_WRITE of goal
//! position and moving speed for all 18 servos ([`write_goal`]): the bus
//! never holds half a posture.

use std::io::{Read, Write};
use std::time::Duration;

use bioloid::posture::Posture;
use dynamixel::{
    ax12, Bus, Port, RobotCalibration, ServoError, BROADCAST_ID, JOINT_COUNT, JOINT_NAMES,
};

use crate::HardwareError;

/// A boxed [`Port`], so that one robot type serves every kind of link.
pub struct BoxedPort(pub Box<dyn Port + Send>);

impl std::fmt::Debug for BoxedPort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BoxedPort")
    }
}

impl Read for BoxedPort {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.read(buf)
    }
}

impl Write for BoxedPort {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

impl Port for BoxedPort {
    fn set_timeout(&mut self, timeout: Duration) -> std::io::Result<()> {
        self.0.set_timeout(timeout)
    }

    fn clear_input(&mut self) -> std::io::Result<()> {
        self.0.clear_input()
    }
}

/// The joint driven by servo `id` in `calibration`.
pub fn joint_of(calibration: &RobotCalibration, id: u8) -> Option<&'static str> {
    calibration
        .joints
        .iter()
        .position(|j| j.id == id)
        .map(|i| JOINT_NAMES[i])
}

/// A servo error on bus `port`, naming the servo's joint.
pub fn servo_error(
    port: &str,
    calibration: &RobotCalibration,
    source: ServoError,
) -> HardwareError {
    let id = match &source {
        ServoError::NoAnswer { id, .. }
        | ServoError::BadChecksum { id, .. }
        | ServoError::Malformed { id, .. }
        | ServoError::Status { id, .. } => Some(*id),
        ServoError::WrongId { expected, .. } => Some(*expected),
        _ => None,
    };
    HardwareError::Servo {
        port: port.to_owned(),
        joint: id.and_then(|id| joint_of(calibration, id)),
        error: source,
    }
}

/// Pings every servo of the calibration, in joint order.
///
/// # Errors
/// The first servo that does not answer (or answers with an error bit), named.
pub fn ping_all<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> Result<(), HardwareError> {
    for joint in &calibration.joints {
        bus.ping(joint.id)
            .map_err(|e| servo_error(port, calibration, e))?;
    }
    Ok(())
}

fn ids(calibration: &RobotCalibration) -> [u8; JOINT_COUNT] {
    calibration.joints.clone().map(|j| j.id)
}

/// Writes the calibration's moving speed and torque limit to every servo
/// (one SYNC_WRITE each) and reads them back from each; with `check`, a
/// value read back that differs is an error (a dry run, whose reads give
/// zeros, passes `false`).
///
/// # Errors
/// A servo that does not answer, or holds another value than written.
pub fn write_limits<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
    check: bool,
) -> Result<(), HardwareError> {
    let err = |e| servo_error(port, calibration, e);
    let registers = [
        (ax12::MOVING_SPEED, "moving_speed", calibration.moving_speed),
        (ax12::TORQUE_LIMIT, "torque_limit", calibration.torque_limit),
    ];
    for (address, _, value) in registers {
        let entries = ids(calibration).map(|id| (id, value));
        bus.sync_write_u16(address, &entries).map_err(err)?;
    }
    for (i, joint) in calibration.joints.iter().enumerate() {
        for (address, register, value) in registers {
            let actual = bus.read_u16(joint.id, address).map_err(err)?;
            if check && actual != value {
                return Err(HardwareError::Verify {
                    port: port.to_owned(),
                    id: joint.id,
                    joint: JOINT_NAMES[i],
                    register,
                    expected: value,
                    actual,
                });
            }
        }
    }
    Ok(())
}

/// Reads every servo's present position, as joint angles (radians, servo-ID order).
///
/// # Errors
/// A servo that does not answer or reports an error bit, named.
pub fn read_angles<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> Result<Posture, HardwareError> {
    let mut angles = [0.0; JOINT_COUNT];
    for (angle, joint) in angles.iter_mut().zip(&calibration.joints) {
        let ticks = bus
            .read_u16(joint.id, ax12::PRESENT_POSITION)
            .map_err(|e| servo_error(port, calibration, e))?;
        *angle = joint.ticks_to_angle(ticks);
    }
    Ok(angles)
}

/// `posture` clamped to the calibration's joint limits; `Err` names the
/// first joint whose angle is NaN.
pub fn clamp_to_limits(
    calibration: &RobotCalibration,
    posture: &Posture,
) -> Result<Posture, &'static str> {
    let mut out = *posture;
    for (i, (angle, joint)) in out.iter_mut().zip(&calibration.joints).enumerate() {
        if angle.is_nan() {
            return Err(JOINT_NAMES[i]);
        }
        *angle = angle.clamp(joint.min_deg.to_radians(), joint.max_deg.to_radians());
    }
    Ok(out)
}

/// Sends a whole posture as one SYNC_WRITE of goal position and moving
/// speed (4 bytes per servo at [`ax12::GOAL_POSITION`]), each angle clamped
/// to its joint's limits, every servo at the calibration's moving speed.
///
/// # Errors
/// A NaN angle (nothing is sent), or the port failed.
pub fn write_goal<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    posture: &Posture,
    port: &str,
) -> Result<(), HardwareError> {
    let speeds = [calibration.moving_speed; JOINT_COUNT];
    write_goal_at(bus, calibration, posture, &speeds, port)
}

/// As [`write_goal`], each servo at its own moving speed (AX-12A units,
/// in [`JOINT_NAMES`] order).
///
/// # Errors
/// A NaN angle (nothing is sent), or the port failed.
pub fn write_goal_at<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    posture: &Posture,
    speeds: &[u16; JOINT_COUNT],
    port: &str,
) -> Result<(), HardwareError> {
    let goals = calibration
        .goal_ticks(posture)
        .map_err(|e| HardwareError::Config(format!("goal posture: {e}")))?;
    let mut entries = [(0, [0; 4]); JOINT_COUNT];
    for ((entry, (id, ticks)), speed) in entries.iter_mut().zip(goals).zip(speeds) {
        let (t, v) = (ticks.to_le_bytes(), speed.to_le_bytes());
        *entry = (id, [t[0], t[1], v[0], v[1]]);
    }
    bus.sync_write(ax12::GOAL_POSITION, &entries)
        .map_err(|e| servo_error(port, calibration, e))
}

/// The moving speeds that bring each servo from `from` to `to` in
/// `seconds` (AX-12A units, in [`JOINT_NAMES`] order), none above the
/// calibration's: a scripted motion's goal steps then join into one
/// motion, as the simulation's servos follow a goal moved every physics
/// step, instead of a dash and a halt every step. A servo whose goal
/// stays keeps the calibration's speed, so that one still on its way
/// gets there.
pub fn speeds_between(
    calibration: &RobotCalibration,
    from: &Posture,
    to: &Posture,
    seconds: f64,
) -> [u16; JOINT_COUNT] {
    let most = match calibration.moving_speed {
        0 => ax12::MAX_VALUE,
        units => units,
    };
    std::array::from_fn(|i| {
        if to[i] == from[i] {
            return calibration.moving_speed;
        }
        let rpm = (to[i] - from[i]).abs() / seconds * 60.0 / std::f64::consts::TAU;
        ax12::rpm_to_moving_speed(rpm).min(most)
    })
}

/// Turns torque on in every servo of the calibration (one SYNC_WRITE).
///
/// # Errors
/// The port failed.
pub fn enable_torque<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
) -> Result<(), HardwareError> {
    let entries = ids(calibration).map(|id| (id, [1u8]));
    bus.sync_write(ax12::TORQUE_ENABLE, &entries)
        .map_err(|e| servo_error(port, calibration, e))
}

/// Turns torque off in every servo on the bus: a broadcast WRITE of
/// [`ax12::TORQUE_ENABLE`] = 0, sent twice in case line noise spoils one.
///
/// # Errors
/// The port failed.
pub fn torque_off<P: Port>(bus: &mut Bus<P>) -> Result<(), ServoError> {
    let first = bus.write_u8(BROADCAST_ID, ax12::TORQUE_ENABLE, 0);
    let second = bus.write_u8(BROADCAST_ID, ax12::TORQUE_ENABLE, 0);
    first.and(second)
}

/// The start-up before torque: ping all, write and check the limits, read
/// the present posture and make it the goal. Returns that posture, clamped
/// to the joint limits. `check` as in [`write_limits`].
///
/// # Errors
/// As the steps: a missing servo, a limit that did not stick, a failed port.
pub fn prepare<P: Port>(
    bus: &mut Bus<P>,
    calibration: &RobotCalibration,
    port: &str,
    check: bool,
) -> Result<Posture, HardwareError> {
    ping_all(bus, calibration, port)?;
    write_limits(bus, calibration, port, check)?;
    let present = read_angles(bus, calibration, port)?;
    let goal = clamp_to_limits(calibration, &present)
        .map_err(|joint| HardwareError::Config(format!("joint {joint}: present angle is NaN")))?;
    write_goal(bus, calibration, &goal, port)?;
    Ok(goal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_motion_steps_speeds_reach_its_goal_as_it_ends() {
        let calibration = RobotCalibration {
            moving_speed: 531,
            ..RobotCalibration::default()
        };
        let from = [0.0; JOINT_COUNT];
        let mut to = from;
        to[0] = 0.06; // 2.5 rad/s over 24 ms: 23.87 rpm, 215 units
        to[1] = -0.06;
        to[2] = 1.0; // 398 rpm: above the calibration's 531 units
        let speeds = speeds_between(&calibration, &from, &to, 0.024);
        assert_eq!(&speeds[..3], &[215, 215, 531]);
        assert!(speeds[3..].iter().all(|&s| s == 531), "{speeds:?}");
        let fastest = RobotCalibration {
            moving_speed: 0,
            ..calibration
        };
        assert_eq!(speeds_between(&fastest, &from, &to, 0.024)[2], 1023);
    }
}
