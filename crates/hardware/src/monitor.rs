//! The safety monitor: a thread that reads the foot-sensor link, checks
//! every frame against the limits and cuts the torque on a breach, and the
//! stop it latches.

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, Weak};
use std::time::{Duration, Instant};

use dynamixel::Bus;

use crate::config::*;
use crate::sensor::{read_some, SensorReader};
use crate::servos::{self, BoxedPort};
use crate::{signals, HardwareError};

/// Why the torque went off, latched until [`HardwareRobot::rearm`].
#[derive(Debug, Clone)]
pub(crate) enum Stop {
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
    pub(crate) fn error(&self, sensor_port: &str) -> HardwareError {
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

    pub(crate) fn describe(&self, sensor_port: &str) -> String {
        match self {
            Self::Servo(m) => m.clone(),
            other => other.error(sensor_port).to_string(),
        }
    }
}

pub(crate) struct Monitor {
    pub(crate) reader: SensorReader,
    pub(crate) stop: Option<Stop>,
    pub(crate) silence_armed: bool,
    pub(crate) fall_armed: bool,
    pub(crate) unloaded_since: Option<Instant>,
    pub(crate) fallen: bool,
}

pub(crate) struct Shared {
    pub(crate) servo_port: String,
    pub(crate) sensor_port: String,
    pub(crate) bus: Mutex<Bus<BoxedPort>>,
    pub(crate) monitor: Mutex<Monitor>,
    pub(crate) quit: AtomicBool,
}

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    /// Latches `stop` (the first one wins) and turns the torque off.
    pub(crate) fn trip(&self, stop: Stop) {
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

    pub(crate) fn stopped(&self) -> Option<Stop> {
        lock(&self.monitor).stop.clone()
    }
}

impl signals::Stop for Shared {
    fn stop(&self, reason: &str) {
        self.trip(Stop::Interrupted(reason.to_owned()));
    }
}

/// Stops a [`HardwareRobot`](crate::HardwareRobot) from another thread: torque off, and its next
/// [`Backend::step_control`](bioloid::Backend::step_control) returns [`HardwareError::Interrupted`].
#[derive(Clone)]
pub struct StopHandle(pub(crate) Weak<Shared>);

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
pub(crate) fn monitor_loop(
    shared: Arc<Shared>,
    mut port: Box<dyn Read + Send>,
    safety: SafetyConfig,
) {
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

pub(crate) fn check(
    m: &mut Monitor,
    frames: usize,
    now: Instant,
    safety: &SafetyConfig,
) -> Option<Stop> {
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
