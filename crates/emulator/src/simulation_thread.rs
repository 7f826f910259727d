//! The emulator thread: the servo port answered, the physics stepped in
//! real time with the emulated servos in the loop, and the sensor frames sent.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use bioloid::posture::Posture;
use dynamixel::{ax12, JointCalibration, RobotCalibration, SensorFrame, ServoEmulator};
use sim::Robot;

use crate::pty::Pty;
use crate::{EmulatorConfig, EmulatorError, SensorMode};

/// What the emulator thread and its handle share, behind one mutex.
pub(crate) struct State {
    pub(crate) robot: Robot,
    pub(crate) servos: ServoEmulator,
    pub(crate) calibration: RobotCalibration,
    pub(crate) mode: SensorMode,
    /// The position command sent to the simulation's actuators.
    pub(crate) command: Posture,
    /// Joint angles of the previous step, for the present-speed registers.
    pub(crate) previous: Posture,
    /// Whether a program has enabled torque yet (till then the start posture holds).
    pub(crate) torque_seen: bool,
    pub(crate) seq: u8,
    pub(crate) next_frame_s: f64,
    pub(crate) frames_sent: u64,
    pub(crate) frames_dropped: u64,
    pub(crate) lag_s: f64,
    pub(crate) error: Option<String>,
}

/// Locks the state, poisoned or not.
pub(crate) fn lock(m: &Mutex<State>) -> MutexGuard<'_, State> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Ticks of a servo at joint angle `angle` (rad): the calibration's mapping,
/// not clamped to the joint limits, only to 0..=1023.
pub fn present_ticks(joint: &JointCalibration, angle: f64) -> u16 {
    let ticks = f64::from(ax12::CENTER_TICKS)
        + f64::from(joint.zero_offset)
        + joint.direction.sign() * angle.to_degrees() / ax12::DEG_PER_TICK;
    if ticks.is_nan() {
        return ax12::CENTER_TICKS;
    }
    // why: the clamp makes the cast exact.
    ticks.round().clamp(0.0, f64::from(ax12::MAX_VALUE)) as u16
}

/// Present-speed register of a joint speed (rad/s): magnitude in moving-speed
/// units, bit 10 set for clockwise.
fn speed_register(joint: &JointCalibration, rad_s: f64) -> u16 {
    let servo = joint.direction.sign() * rad_s;
    let rpm = servo.abs() * 60.0 / std::f64::consts::TAU;
    let magnitude = (rpm / ax12::RPM_PER_SPEED_UNIT)
        .round()
        .clamp(0.0, f64::from(ax12::MAX_VALUE)) as u16;
    if servo < 0.0 {
        magnitude | 0x400
    } else {
        magnitude
    }
}

/// Most physics steps done in one go before the emulator gives up catching
/// up with the wall clock (and counts the rest as lag).
const MAX_CATCH_UP_STEPS: usize = 50;

/// The emulator thread: serves the servo port, steps the physics in real
/// time (or `config.speed` times faster) and sends sensor frames, until `quit`.
pub(crate) fn run(
    state: &Mutex<State>,
    quit: &AtomicBool,
    mut servo: Pty,
    mut sensor: Pty,
    config: &EmulatorConfig,
) -> Result<(), EmulatorError> {
    let (dt, sim_start) = {
        let s = lock(state);
        (s.robot.timestep(), s.robot.time())
    };
    let mut wall_start = Instant::now();
    let mut sim_origin = sim_start;
    let mut buf = [0u8; 1024];
    while !quit.load(Ordering::SeqCst) {
        let sim_now = lock(state).robot.time();
        let due = wall_start
            + Duration::from_secs_f64(((sim_now + dt - sim_origin) / config.speed).max(0.0));
        let wait = due
            .saturating_duration_since(Instant::now())
            .min(Duration::from_millis(2));
        if servo.wait_readable(wait)? {
            loop {
                let n = servo.read_available(&mut buf)?;
                if n == 0 {
                    break;
                }
                let answers = lock(state).servos.feed(&buf[..n]);
                if !answers.is_empty() {
                    servo.write_available(&answers)?;
                }
            }
        }
        // Whatever a program sends on the sensor port is dropped.
        while sensor.read_available(&mut buf)? > 0 {}
        let target = sim_origin + wall_start.elapsed().as_secs_f64() * config.speed;
        let mut s = lock(state);
        let mut steps = 0;
        while s.robot.time() + 0.5 * dt <= target {
            if steps == MAX_CATCH_UP_STEPS {
                let behind = target - s.robot.time();
                s.lag_s += behind / config.speed;
                sim_origin = s.robot.time();
                wall_start = Instant::now();
                break;
            }
            step(&mut s, dt)?;
            steps += 1;
            if s.robot.time() + 1e-9 >= s.next_frame_s {
                s.next_frame_s += 1.0 / config.frame_rate_hz;
                send_frame(&mut s, &mut sensor, config)?;
            }
        }
    }
    Ok(())
}

/// One physics step with the emulated servos in the loop.
fn step(s: &mut State, dt: f64) -> Result<(), EmulatorError> {
    let measured = s.robot.joint_angles();
    let ranges = s.robot.joint_ranges();
    let max_speed = s.robot.config().servo_max_speed_rad_s;
    let joints = s.calibration.joints.clone();
    for (i, joint) in joints.iter().enumerate() {
        let torque = s.servos.torque_enabled(joint.id).unwrap_or(false);
        s.torque_seen |= torque;
        if torque {
            let goal_ticks = s
                .servos
                .goal_position(joint.id)
                .unwrap_or(ax12::CENTER_TICKS);
            let goal = joint.ticks_to_angle(goal_ticks);
            let speed = s
                .servos
                .moving_speed(joint.id)
                .and_then(ax12::moving_speed_to_rpm)
                .map_or(max_speed, |rpm| {
                    (rpm * std::f64::consts::TAU / 60.0).min(max_speed)
                });
            let max_move = speed * dt;
            let [lo, hi] = ranges[i];
            s.command[i] =
                (s.command[i] + (goal - s.command[i]).clamp(-max_move, max_move)).clamp(lo, hi);
        } else if s.torque_seen {
            s.command[i] = measured[i];
        }
    }
    let command = s.command;
    s.robot.set_goal(&command);
    s.robot.step_physics()?;
    let angles = s.robot.joint_angles();
    for (i, joint) in joints.iter().enumerate() {
        let ticks = present_ticks(joint, angles[i]);
        let velocity = (angles[i] - s.previous[i]) / dt;
        let moving = u8::from(velocity.abs() > 0.01);
        s.servos.set_present_position(joint.id, ticks);
        s.servos.poke(
            joint.id,
            ax12::PRESENT_SPEED,
            &speed_register(joint, velocity).to_le_bytes(),
        );
        s.servos.poke(joint.id, ax12::MOVING, &[moving]);
    }
    s.previous = angles;
    Ok(())
}

fn send_frame(
    s: &mut State,
    sensor: &mut Pty,
    config: &EmulatorConfig,
) -> Result<(), EmulatorError> {
    let newtons = match s.mode {
        SensorMode::Silent => return Ok(()),
        SensorMode::Simulated => s.robot.sensed_forces(),
        SensorMode::Fixed(forces) => forces,
    };
    let frame = SensorFrame {
        seq: s.seq,
        counts: config.foot.counts_for(&newtons, config.adc_max),
    };
    s.seq = s.seq.wrapping_add(1);
    let bytes = frame.to_bytes();
    if sensor.write_available(&bytes)? == bytes.len() {
        s.frames_sent += 1;
    } else {
        s.frames_dropped += 1;
    }
    Ok(())
}
