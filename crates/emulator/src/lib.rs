//! Hardware in the loop: a simulated Bioloid served on two pseudo-terminals.
//!
//! [`serve`] opens two pseudo-terminals and starts one thread that
//!
//! - answers the Dynamixel Protocol 1.0 on the *servo port* with one
//!   emulated AX-12A per joint of the calibration ([`dynamixel::ServoEmulator`]:
//!   per-ID control tables, checksum errors, error bits, broadcast, status
//!   return level, injected [`Fault`]s);
//! - advances the MuJoCo [`Robot`] in real time (or `speed` times faster):
//!   each physics step, every servo with torque on slews its joint toward its
//!   goal position at its moving speed (ticks to radians through the
//!   calibration: ID, direction, zero offset), and the joints' angles go back
//!   into the present-position registers;
//! - streams the 8 simulated foot forces on the *sensor port* as frames
//!   (`AA 55 SEQ` + 8 counts + checksum, [`dynamixel::SensorFrame`]) at
//!   `frame_rate_hz` of simulated time, each force turned into ADC counts by
//!   the inverse of the foot calibration.
//!
//! Programs open the two slave paths ([`EmulatorHandle::servo_port`],
//! [`EmulatorHandle::sensor_port`]) as they would the robot's serial ports.
//!
//! Torque: until a program first enables torque, the robot holds its start
//! posture (as if held by hand). After that, a servo with torque off goes
//! limp: its joint's position command follows the measured angle, so only
//! the position servo's damping resists (MuJoCo's position actuators cannot
//! be switched off without changing the model).

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod pty;
mod simulation_thread;

pub use simulation_thread::present_ticks;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use bioloid::posture::Posture;
use bioloid::{Foot, Zmp};
use dynamixel::{
    ax12, Fault, FootCalibration, RobotCalibration, ServoEmulator, CHANNEL_COUNT, JOINT_COUNT,
};
use sim::{Robot, RobotError};
use thiserror::Error;

use crate::pty::Pty;
use crate::simulation_thread::{lock, run, State};

/// How the emulator runs.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// Servo IDs, directions, zero offsets (ticks to joint angles).
    pub calibration: RobotCalibration,
    /// The foot sensors' calibration; frames carry its inverse of the forces.
    pub foot: FootCalibration,
    /// Simulated seconds per wall-clock second (1 = real time).
    pub speed: f64,
    /// Sensor frames per simulated second.
    pub frame_rate_hz: f64,
    /// The ADC's highest count: a force beyond it saturates.
    pub adc_max: u16,
}

impl Default for EmulatorConfig {
    /// Default calibrations, real time, 100 frames/s, a 12-bit ADC.
    fn default() -> Self {
        Self {
            calibration: RobotCalibration::default(),
            foot: FootCalibration::default(),
            speed: 1.0,
            frame_rate_hz: 100.0,
            adc_max: 4095,
        }
    }
}

/// What the sensor port sends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorMode {
    /// The simulated forces.
    Simulated,
    /// Nothing: a link gone silent.
    Silent,
    /// These forces (N) in [`bioloid::FORCE_SENSORS`] order, whatever the
    /// simulation says (zeros: a robot lifted or lying down; one channel
    /// loaded: a weight on that sensor, for calibration).
    Fixed([f64; CHANNEL_COUNT]),
}

/// Why the emulator could not start or stopped.
#[derive(Debug, Error)]
pub enum EmulatorError {
    /// A pseudo-terminal could not be opened or used.
    #[error("pseudo-terminal: {0}")]
    Pty(#[from] std::io::Error),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] RobotError),
    /// A bad setting, named.
    #[error("{0}")]
    Config(String),
}

/// The emulator's state, for tests and the `status` command.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EmulatorStatus {
    /// Simulated time (s).
    pub time_s: f64,
    /// The forces of the last physics step (N).
    pub raw_forces: [f64; CHANNEL_COUNT],
    /// The simulation's own filtered forces (N), as [`Robot::forces`].
    pub forces: [f64; CHANNEL_COUNT],
    /// The simulation's own ZMP of the right foot ([`Robot::zmp`]).
    pub zmp_right: Option<Zmp>,
    /// The simulation's own ZMP of the left foot.
    pub zmp_left: Option<Zmp>,
    /// The simulation's fall test.
    pub fallen: bool,
    /// Where the torso is (m, world frame): what a walk on the emulator
    /// covered, which the real robot cannot tell.
    pub torso_position_m: [f64; 3],
    /// Each servo's goal position as a joint angle (rad, joint order).
    pub goal: Posture,
    /// Measured joint angles (rad).
    pub joint_angles: Posture,
    /// Each servo's torque enable register.
    pub torque_enabled: [bool; JOINT_COUNT],
    /// Instruction packets received on the servo port.
    pub servo_packets: usize,
    /// Sensor frames sent.
    pub frames_sent: u64,
    /// Sensor frames the port did not take (nobody reading).
    pub frames_dropped: u64,
    /// Wall-clock time the simulation skipped to catch up (s).
    pub lag_s: f64,
    /// The sensor mode, as text.
    pub sensor_mode: String,
    /// Why the emulator stopped, if it did.
    pub error: Option<String>,
}

/// A running emulator. Dropping it stops the thread and closes the ports.
pub struct EmulatorHandle {
    servo_path: String,
    sensor_path: String,
    state: Arc<Mutex<State>>,
    quit: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<(), EmulatorError>>>,
}

impl std::fmt::Debug for EmulatorHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmulatorHandle")
            .field("servo_port", &self.servo_path)
            .field("sensor_port", &self.sensor_path)
            .finish_non_exhaustive()
    }
}

/// The fastest the emulator runs: simulated seconds per wall-clock second.
pub const MAX_SPEED: f64 = 100.0;

/// Starts the emulator around `robot` (built with the default
/// [`bioloid::RobotConfig`], whose servo speed is the AX-12A's maximum: the
/// emulated servos then set the pace).
///
/// # Errors
/// A bad setting, or no pseudo-terminal to be had.
pub fn serve(robot: Robot, config: EmulatorConfig) -> Result<EmulatorHandle, EmulatorError> {
    if !(config.speed > 0.0 && config.speed <= MAX_SPEED) {
        return Err(EmulatorError::Config(format!(
            "speed = {}: expected a factor in (0, {MAX_SPEED}]",
            config.speed
        )));
    }
    if !(config.frame_rate_hz >= 1.0 && config.frame_rate_hz <= 5000.0) {
        return Err(EmulatorError::Config(format!(
            "frame_rate_hz = {}: expected a rate in [1, 5000] frames per second",
            config.frame_rate_hz
        )));
    }
    config
        .calibration
        .validate()
        .map_err(|e| EmulatorError::Config(format!("robot calibration: {e}")))?;
    let servo = Pty::open()?;
    let sensor = Pty::open()?;
    let mut servos = ServoEmulator::new(config.calibration.joints.iter().map(|j| j.id));
    let angles = robot.joint_angles();
    for (joint, &angle) in config.calibration.joints.iter().zip(&angles) {
        let ticks = present_ticks(joint, angle).to_le_bytes();
        servos.poke(joint.id, ax12::PRESENT_POSITION, &ticks);
        servos.poke(joint.id, ax12::GOAL_POSITION, &ticks);
    }
    let state = Arc::new(Mutex::new(State {
        next_frame_s: robot.time(),
        command: *robot.goal(),
        previous: angles,
        robot,
        servos,
        calibration: config.calibration.clone(),
        mode: SensorMode::Simulated,
        torque_seen: false,
        seq: 0,
        frames_sent: 0,
        frames_dropped: 0,
        lag_s: 0.0,
        error: None,
    }));
    let quit = Arc::new(AtomicBool::new(false));
    let (servo_path, sensor_path) = (servo.path().to_owned(), sensor.path().to_owned());
    let thread = {
        let (state, quit) = (Arc::clone(&state), Arc::clone(&quit));
        std::thread::Builder::new()
            .name("biped-emulator".into())
            .spawn(move || {
                let result = run(&state, &quit, servo, sensor, &config);
                if let Err(e) = &result {
                    lock(&state).error = Some(e.to_string());
                }
                result
            })?
    };
    Ok(EmulatorHandle {
        servo_path,
        sensor_path,
        state,
        quit,
        thread: Some(thread),
    })
}

impl EmulatorHandle {
    /// The servo bus's device path (open it at any baud rate).
    pub fn servo_port(&self) -> &str {
        &self.servo_path
    }

    /// The sensor link's device path.
    pub fn sensor_port(&self) -> &str {
        &self.sensor_path
    }

    /// A snapshot of the emulator.
    pub fn status(&self) -> EmulatorStatus {
        let s = lock(&self.state);
        let torque_enabled = std::array::from_fn(|i| {
            s.servos
                .torque_enabled(s.calibration.joints[i].id)
                .unwrap_or(false)
        });
        let goal = std::array::from_fn(|i| {
            let joint = &s.calibration.joints[i];
            joint.ticks_to_angle(
                s.servos
                    .goal_position(joint.id)
                    .unwrap_or(ax12::CENTER_TICKS),
            )
        });
        EmulatorStatus {
            time_s: s.robot.time(),
            raw_forces: s.robot.raw_forces(),
            forces: s.robot.forces(),
            zmp_right: s.robot.zmp(Foot::Right),
            zmp_left: s.robot.zmp(Foot::Left),
            fallen: s.robot.fallen(),
            torso_position_m: s.robot.torso_position().into(),
            goal,
            joint_angles: s.robot.joint_angles(),
            torque_enabled,
            servo_packets: s.servos.packets_received(),
            frames_sent: s.frames_sent,
            frames_dropped: s.frames_dropped,
            lag_s: s.lag_s,
            sensor_mode: format!("{:?}", s.mode),
            error: s.error.clone(),
        }
    }

    /// Changes what the sensor port sends.
    pub fn set_sensor_mode(&self, mode: SensorMode) {
        lock(&self.state).mode = mode;
    }

    /// Injects a fault into servo `id` until [`EmulatorHandle::clear_fault`];
    /// false if no servo has this ID.
    pub fn set_fault(&self, id: u8, fault: Fault) -> bool {
        lock(&self.state).servos.set_fault(id, fault)
    }

    /// Removes the fault of servo `id`.
    pub fn clear_fault(&self, id: u8) {
        lock(&self.state).servos.clear_fault(id);
    }

    /// Runs `f` on the simulated robot (the emulator waits meanwhile).
    pub fn with_robot<R>(&self, f: impl FnOnce(&mut Robot) -> R) -> R {
        f(&mut lock(&self.state).robot)
    }

    /// Runs `f` on the emulated servos (the emulator waits meanwhile).
    pub fn with_servos<R>(&self, f: impl FnOnce(&mut ServoEmulator) -> R) -> R {
        f(&mut lock(&self.state).servos)
    }

    /// Whether the emulator thread still runs.
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the emulator and closes the ports.
    ///
    /// # Errors
    /// Why the emulator had stopped on its own, if it had.
    pub fn stop(mut self) -> Result<(), EmulatorError> {
        self.join()
    }

    fn join(&mut self) -> Result<(), EmulatorError> {
        self.quit.store(true, Ordering::SeqCst);
        match self.thread.take().map(JoinHandle::join) {
            None => Ok(()),
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(EmulatorError::Config("the emulator thread panicked".into())),
        }
    }
}

impl Drop for EmulatorHandle {
    fn drop(&mut self) {
        let _ = self.join();
    }
}
