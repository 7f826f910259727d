//! The real Bioloid: 18 AX-12A servos on a Dynamixel bus and 8 foot force
//! sensors on a serial link, behind [`Backend`].

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, Weak};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bioloid::posture::Posture;
use dynamixel::{Bus, BusConfig, FootCalibration, Port, RobotCalibration, SensorFrame};

use crate::sensor::{read_some, LinkStats, SensorReader};
use crate::servos::{self, BoxedPort};
use crate::{signals, HardwareError};
use bioloid::Backend;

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

/// Everything [`HardwareRobot::connect`] needs besides the two ports.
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

/// Why the torque went off, latched until [`HardwareRobot::rearm`].
#[derive(Debug, Clone)]
enum Stop {
    Servo(String),
    Silent {
        silent: Duration,
        limit: Duration,
    },
    Fallen(String),
    Interrupted(String),
    Link(String),
    /// The controller called [`Backend::torque_off`].
    TorqueOff,
}

impl Stop {
    fn error(&self, sensor_port: &str) -> HardwareError {
        match self {
            Self::Servo(m) => HardwareError::Halted(m.clone()),
            Self::TorqueOff => {
                HardwareError::Halted("the controller turned the torque off; rearm to go on".into())
            }
            Self::Link(m) => HardwareError::Port {
                port: sensor_port.to_owned(),
                message: m.clone(),
            },
            Self::Silent { silent, limit } => HardwareError::SensorSilent {
                port: sensor_port.to_owned(),
                silent: *silent,
                limit: *limit,
            },
            Self::Fallen(m) => HardwareError::Fallen(format!(
                "{m}; torque is off: stand the robot up and rearm it"
            )),
            Self::Interrupted(m) => HardwareError::Interrupted(m.clone()),
        }
    }

    fn describe(&self, sensor_port: &str) -> String {
        match self {
            Self::Servo(m) => m.clone(),
            other => other.error(sensor_port).to_string(),
        }
    }
}

struct Monitor {
    reader: SensorReader,
    stop: Option<Stop>,
    silence_armed: bool,
    fall_armed: bool,
    unloaded_since: Option<Instant>,
    fallen: bool,
}

struct Shared {
    servo_port: String,
    sensor_port: String,
    bus: Mutex<Bus<BoxedPort>>,
    monitor: Mutex<Monitor>,
    quit: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    /// Latches `stop` (the first one wins) and turns the torque off.
    fn trip(&self, stop: Stop) {
        {
            let mut m = lock(&self.monitor);
            m.fall_armed = false;
            m.silence_armed = false;
            if let Stop::Fallen(_) = stop {
                m.fallen = true;
            }
            // why: a signal is final, even after another stop (no rearm then).
            if m.stop.is_none() || matches!(stop, Stop::Interrupted(_)) {
                m.stop = Some(stop);
            }
        }
        if let Err(e) = servos::torque_off(&mut lock(&self.bus)) {
            eprintln!(
                "warning: servo bus {}: could not send torque off: {e}",
                self.servo_port
            );
        }
    }

    fn stopped(&self) -> Option<Stop> {
        lock(&self.monitor).stop.clone()
    }
}

impl signals::Stop for Shared {
    fn stop(&self, reason: &str) {
        self.trip(Stop::Interrupted(reason.to_owned()));
    }
}

/// Stops a [`HardwareRobot`] from another thread: torque off, and its next
/// [`Backend::step_control`] returns [`HardwareError::Interrupted`].
#[derive(Clone)]
pub struct StopHandle(Weak<Shared>);

impl StopHandle {
    /// Stops the robot, if it still exists, recording `reason`.
    pub fn stop(&self, reason: &str) {
        if let Some(shared) = self.0.upgrade() {
            shared.trip(Stop::Interrupted(reason.to_owned()));
        }
    }
}

/// The sensor thread: reads frames, and trips on silence, a fall, or a
/// failed link.
fn monitor_loop(shared: Arc<Shared>, mut port: Box<dyn Read + Send>, safety: SafetyConfig) {
    let mut buf = [0u8; 512];
    while !shared.quit.load(Ordering::SeqCst) {
        let started = Instant::now();
        let n = match read_some(port.as_mut(), &mut buf) {
            Ok(n) => n,
            Err(e) => {
                shared.trip(Stop::Link(format!("reading the sensor link failed: {e}")));
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
        };
        if n == 0 && started.elapsed() < Duration::from_millis(1) {
            // A port that returns at once with nothing would spin.
            std::thread::sleep(Duration::from_millis(5));
        }
        let now = Instant::now();
        let trip = {
            let mut m = lock(&shared.monitor);
            let frames = m.reader.push(&buf[..n], now);
            check(&mut m, frames, now, &safety)
        };
        if let Some(stop) = trip {
            shared.trip(stop);
        }
    }
}

fn check(m: &mut Monitor, frames: usize, now: Instant, safety: &SafetyConfig) -> Option<Stop> {
    if m.stop.is_some() {
        return None;
    }
    if m.silence_armed {
        let silent = m.reader.silent_for(now).unwrap_or_default();
        if silent > safety.sensor_timeout {
            return Some(Stop::Silent {
                silent,
                limit: safety.sensor_timeout,
            });
        }
    }
    if !m.fall_armed || frames == 0 {
        return None;
    }
    let forces = m.reader.forces();
    match &safety.fall {
        FallCheck::Disabled => None,
        FallCheck::Custom(fallen) => {
            fallen(&forces).then(|| Stop::Fallen("the fall check fired on the foot forces".into()))
        }
        FallCheck::Unloaded { min_total_n, hold } => {
            let total: f64 = forces.iter().sum();
            if total >= *min_total_n {
                m.unloaded_since = None;
                return None;
            }
            let since = *m.unloaded_since.get_or_insert(now);
            (now.duration_since(since) >= *hold).then(|| {
                Stop::Fallen(format!(
                    "the feet carry {total:.1} N in all, below {min_total_n} N for {} ms",
                    hold.as_millis()
                ))
            })
        }
    }
}

/// The real robot. [`HardwareRobot::connect`] opens both links, prepares the
/// servos (see [`crate::servos`]), waits for the first sensor frame, and
/// enables torque holding the present posture. A thread reads the sensor
/// link all the time; the torque goes off on Ctrl-C or SIGTERM, a servo
/// status error bit or a servo that stops answering, a sensor link silent
/// for longer than [`SafetyConfig::sensor_timeout`], or a fall
/// ([`FallCheck`]), and when the robot is dropped.
///
/// Each [`Backend::step_control`] sends the goal posture (one SYNC_WRITE),
/// waits the control interval on the wall clock, takes the filtered forces
/// and reads every servo's present position (which also checks its error
/// bits). A fall is an observation: that interval returns `Ok` with
/// [`Backend::fallen`] true, the torque off; the next call returns the
/// error until [`HardwareRobot::rearm`].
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
    fn wait_first_frame(&mut self) -> Result<(), HardwareError> {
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

    fn torque_on(&mut self) -> Result<(), HardwareError> {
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

    /// Sends the goal, waits `wall` on the wall clock watching for a stop,
    /// takes the filtered forces and, with `read_angles`, reads every
    /// servo's present position (which also checks its error bits).
    fn wait_with_goal(&mut self, wall: Duration, read_angles: bool) -> Result<(), HardwareError> {
        self.latched()?;
        if let Some(message) = self.goal_error.take() {
            return Err(HardwareError::Config(message));
        }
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

    fn latched(&self) -> Result<(), HardwareError> {
        match self.shared.stopped() {
            None => Ok(()),
            Some(stop) => Err(stop.error(&self.shared.sensor_port)),
        }
    }

    /// A stop that arrived during this interval: a fall is reported through
    /// [`Backend::fallen`], anything else as the error.
    fn interval_stop(&self) -> Result<bool, HardwareError> {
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
        self.wait_with_goal(self.interval, true)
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
        self.wait_with_goal(self.motion_interval, read)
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
