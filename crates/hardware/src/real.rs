//! The real Bioloid: 18 AX-12A servos on a Dynamixel bus and 8 foot force
//! sensors on a serial link, behind [`Backend`](bioloid::Backend).

mod control;

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bioloid::posture::Posture;
use dynamixel::{Bus, Port, RobotCalibration, SensorFrame};

use crate::config::*;
use crate::monitor::*;
use crate::sensor::{LinkStats, SensorReader};
use crate::servos::{self, BoxedPort};
use crate::{signals, HardwareError};

/// The real robot. [`HardwareRobot::connect`] opens both links, prepares the
/// servos (see [`crate::servos`]), waits for the first sensor frame, and
/// enables torque holding the present posture. A thread reads the sensor
/// link all the time; the torque goes off on Ctrl-C or SIGTERM, a servo
/// status error bit or a servo that stops answering, a sensor link silent
/// for longer than [`SafetyConfig::sensor_timeout`], or a fall
/// ([`FallCheck`]), and when the robot is dropped.
///
/// Each [`Backend::step_control`](bioloid::Backend::step_control) sends the
/// goal posture (one SYNC_WRITE), waits the control interval on the wall
/// clock, takes the filtered forces and reads every servo's present position
/// (which also checks its error bits). A fall is an observation: that
/// interval returns `Ok` with [`Backend::fallen`](bioloid::Backend::fallen)
/// true, the torque off; the next call returns the error until
/// [`HardwareRobot::rearm`].
pub struct HardwareRobot {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    calibration: RobotCalibration,
    /// The control interval and the motion step, in the robot's time and
    /// on the wall clock.
    control_interval_s: f64,
    interval: Duration,
    motion_step_s: f64,
    motion_interval: Duration,
    time_scale: f64,
    connected: Instant,
    /// Motion steps since the servos were last read back.
    unread_motion_steps: usize,
    safety: SafetyConfig,
    goal: Posture,
    /// The goal last written to the servos.
    sent: Posture,
    goal_error: Option<String>,
    angles: Posture,
    forces: [f64; 8],
    fallen: bool,
}

impl std::fmt::Debug for HardwareRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HardwareRobot")
            .field("servo_port", &self.shared.servo_port)
            .field("sensor_port", &self.shared.sensor_port)
            .field("goal", &self.goal)
            .finish_non_exhaustive()
    }
}

/// Opens a serial port for the robot, 8N1, reads timing out after `timeout`.
/// A serial port is opened exclusively (no second program can open it), a
/// pseudo-terminal (`/dev/pts/N`, the emulator's) not: the kernel keeps a
/// pseudo-terminal's exclusive flag after its user is killed, which would
/// lock every later user out.
///
/// # Errors
/// [`HardwareError::Port`] naming the port.
pub fn open_port(
    path: &str,
    baud: u32,
    timeout: Duration,
    what: &str,
) -> Result<Box<dyn serialport::SerialPort>, HardwareError> {
    serialport::new(path, baud)
        .timeout(timeout)
        .exclusive(!path.starts_with("/dev/pts/"))
        .open()
        .map_err(|e| HardwareError::Port {
            port: path.to_owned(),
            message: format!("cannot open the {what} at {baud} baud: {e}"),
        })
}

impl HardwareRobot {
    /// Connects to the robot on two serial ports (see the type's documentation).
    ///
    /// ```no_run
    /// use bioloid::Backend;
    /// use hardware::{HardwareConfig, HardwareRobot};
    /// let mut robot = HardwareRobot::connect("/dev/ttyUSB0", "/dev/rfcomm0", HardwareConfig::default())?;
    /// robot.set_goal(&bioloid::posture::HOME);
    /// robot.step_control()?;
    /// println!("{:?}", robot.zmp(bioloid::Foot::Right));
    /// # Ok::<(), hardware::HardwareError>(())
    /// ```
    ///
    /// # Errors
    /// A port that cannot be opened, a servo that does not answer or holds
    /// other limits than written, no sensor frame within the sensor timeout,
    /// a bad setting; each names the port, servo or setting. The torque is
    /// off after any of them.
    pub fn connect(
        servo_port: &str,
        sensor_port: &str,
        config: HardwareConfig,
    ) -> Result<Self, HardwareError> {
        config.validate()?;
        let baud = config.servo_baud.unwrap_or(config.calibration.baud);
        let servo = open_port(servo_port, baud, config.bus.timeout, "servo bus")?;
        let sensor = open_port(
            sensor_port,
            config.sensor_baud,
            Duration::from_millis(10),
            "sensor link",
        )?;
        sensor
            .clear(serialport::ClearBuffer::Input)
            .map_err(|e| HardwareError::Port {
                port: sensor_port.to_owned(),
                message: format!("cannot flush the sensor link: {e}"),
            })?;
        Self::from_ports(
            Box::new(servo),
            servo_port,
            Box::new(sensor),
            sensor_port,
            config,
        )
    }

    /// As [`HardwareRobot::connect`], over links already open: any [`Port`]
    /// for the servos and any reader for the sensor frames, whose reads must
    /// time out within about 10 ms (a serial port, or a test's stream).
    /// The names are used in messages.
    ///
    /// # Errors
    /// As [`HardwareRobot::connect`].
    pub fn from_ports(
        servo: Box<dyn Port + Send>,
        servo_name: &str,
        sensor: Box<dyn Read + Send>,
        sensor_name: &str,
        config: HardwareConfig,
    ) -> Result<Self, HardwareError> {
        config.validate()?;
        if config.safety.handle_signals {
            signals::install().map_err(HardwareError::Config)?;
        }
        let mut bus = Bus::new(BoxedPort(servo), config.bus.clone());
        let goal = match servos::prepare(&mut bus, &config.calibration, servo_name, true) {
            Ok(goal) => goal,
            Err(e) => {
                // why: the servos may hold torque from an earlier program.
                let _ = servos::torque_off(&mut bus);
                return Err(e);
            }
        };
        let shared = Arc::new(Shared {
            servo_port: servo_name.to_owned(),
            sensor_port: sensor_name.to_owned(),
            bus: Mutex::new(bus),
            monitor: Mutex::new(Monitor {
                reader: SensorReader::new(config.foot),
                stop: None,
                silence_armed: false,
                fall_armed: false,
                unloaded_since: None,
                fallen: false,
            }),
            quit: AtomicBool::new(false),
        });
        let thread = {
            let shared = Arc::clone(&shared);
            let safety = config.safety.clone();
            std::thread::Builder::new()
                .name("biped-sensors".into())
                .spawn(move || monitor_loop(shared, sensor, safety))
                .map_err(|e| {
                    HardwareError::Config(format!("cannot start the sensor thread: {e}"))
                })?
        };
        let weak: Weak<Shared> = Arc::downgrade(&shared);
        signals::register(weak);
        let mut robot = Self {
            shared,
            thread: Some(thread),
            calibration: config.calibration,
            control_interval_s: config.control_interval_s,
            interval: Duration::from_secs_f64(config.control_interval_s / config.time_scale),
            motion_step_s: config.motion_step_s,
            motion_interval: Duration::from_secs_f64(config.motion_step_s / config.time_scale),
            time_scale: config.time_scale,
            connected: Instant::now(),
            unread_motion_steps: 0,
            safety: config.safety,
            goal,
            sent: goal,
            goal_error: None,
            angles: goal,
            forces: [0.0; 8],
            fallen: false,
        };
        robot.wait_first_frame()?;
        if config.enable_torque {
            robot.torque_on()?;
        }
        robot.forces = lock(&robot.shared.monitor).reader.forces();
        Ok(robot)
    }

    /// Waits until the median window holds [`dynamixel::foot::MEDIAN_WINDOW`]
    /// frames (so the first forces are a full median), at most the sensor timeout.
    pub(crate) fn wait_first_frame(&mut self) -> Result<(), HardwareError> {
        let started = Instant::now();
        loop {
            {
                let mut m = lock(&self.shared.monitor);
                let frames = m.reader.stats().frames;
                if frames >= dynamixel::foot::MEDIAN_WINDOW as u64
                    || (frames > 0 && started.elapsed() > self.safety.sensor_timeout)
                {
                    m.silence_armed = true;
                    return Ok(());
                }
            }
            if started.elapsed() > self.safety.sensor_timeout {
                return Err(HardwareError::SensorSilent {
                    port: self.shared.sensor_port.clone(),
                    silent: started.elapsed(),
                    limit: self.safety.sensor_timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    pub(crate) fn torque_on(&mut self) -> Result<(), HardwareError> {
        let result = servos::enable_torque(
            &mut lock(&self.shared.bus),
            &self.calibration,
            &self.shared.servo_port,
        );
        if let Err(e) = result {
            self.shared.trip(Stop::Servo(e.to_string()));
            return Err(e);
        }
        let mut m = lock(&self.shared.monitor);
        m.fall_armed = true;
        m.unloaded_since = None;
        Ok(())
    }

    /// Clears a latched stop (not a signal's) once the cause is dealt with
    /// (the robot stood up again, the link back): prepares the servos again,
    /// holds the present posture and enables torque.
    ///
    /// # Errors
    /// The robot was interrupted by a signal or [`StopHandle`], or as
    /// [`HardwareRobot::connect`].
    pub fn rearm(&mut self) -> Result<(), HardwareError> {
        if let Some(stop @ Stop::Interrupted(_)) = self.shared.stopped() {
            return Err(stop.error(&self.shared.sensor_port));
        }
        {
            let mut m = lock(&self.shared.monitor);
            m.stop = None;
            m.fallen = false;
            m.silence_armed = false;
            m.unloaded_since = None;
        }
        self.fallen = false;
        let goal = {
            let mut bus = lock(&self.shared.bus);
            servos::prepare(&mut bus, &self.calibration, &self.shared.servo_port, true)
        }?;
        self.goal = goal;
        self.angles = goal;
        {
            let mut m = lock(&self.shared.monitor);
            m.reader.clear();
        }
        self.wait_first_frame()?;
        self.torque_on()
    }

    /// A handle that stops this robot from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle(Arc::downgrade(&self.shared))
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &RobotCalibration {
        &self.calibration
    }

    /// The servo bus's port name.
    pub fn servo_port(&self) -> &str {
        &self.shared.servo_port
    }

    /// The sensor link's port name.
    pub fn sensor_port(&self) -> &str {
        &self.shared.sensor_port
    }

    /// The sensor link's counters.
    pub fn link_stats(&self) -> LinkStats {
        lock(&self.shared.monitor).reader.stats()
    }

    /// The last sensor frame (raw counts), with when it arrived.
    pub fn last_frame(&self) -> Option<(Instant, SensorFrame)> {
        lock(&self.shared.monitor).reader.last_frame()
    }

    /// Runs `f` on the bus (for reads beyond the backend's, e.g. temperatures).
    pub fn with_bus<R>(&self, f: impl FnOnce(&mut Bus<BoxedPort>) -> R) -> R {
        f(&mut lock(&self.shared.bus))
    }
}

impl Drop for HardwareRobot {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        if self.safety.torque_off_on_drop {
            if let Err(e) = servos::torque_off(&mut lock(&self.shared.bus)) {
                eprintln!(
                    "warning: servo bus {}: could not send torque off: {e}",
                    self.shared.servo_port
                );
            }
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
