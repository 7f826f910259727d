//! Why the real robot stopped.

use std::time::Duration;

use thiserror::Error;

/// Why the real robot stopped: every variant but [`HardwareError::Config`]
/// comes with the torque turned off.
#[derive(Debug, Error)]
pub enum HardwareError {
    /// A servo transaction failed: no answer, a corrupt answer, or an error bit.
    #[error("servo bus {port}: {error}{}", joint_suffix(*joint))]
    Servo {
        /// The servo bus port.
        port: String,
        /// The joint of the servo, when one was addressed.
        joint: Option<&'static str>,
        /// What happened.
        error: dynamixel::ServoError,
    },
    /// A servo read back another value than the one written.
    #[error(
        "servo bus {port}: servo {id} ({joint}) holds {register} = {actual}, wrote {expected}"
    )]
    Verify {
        /// The servo bus port.
        port: String,
        /// The servo.
        id: u8,
        /// Its joint.
        joint: &'static str,
        /// The register, e.g. `moving_speed`.
        register: &'static str,
        /// The value written.
        expected: u16,
        /// The value read back.
        actual: u16,
    },
    /// A serial port could not be opened or used.
    #[error("{port}: {message}")]
    Port {
        /// The port.
        port: String,
        /// What failed.
        message: String,
    },
    /// A posture the robot did not stand in (a balance start, say).
    #[error(transparent)]
    NotStanding(#[from] bioloid::NotStanding),
    /// No valid sensor frame arrived for too long.
    #[error("sensor link {port}: no valid frame for {:.0} ms (limit {:.0} ms)", silent.as_secs_f64() * 1e3, limit.as_secs_f64() * 1e3)]
    SensorSilent {
        /// The sensor port.
        port: String,
        /// How long it had been silent.
        silent: Duration,
        /// The configured limit.
        limit: Duration,
    },
    /// The fall check fired.
    #[error("fall detected: {0}")]
    Fallen(String),
    /// Ctrl-C, SIGTERM or a stop request.
    #[error("stopped by {0}")]
    Interrupted(String),
    /// The robot stopped earlier for this reason and stays stopped.
    #[error("the robot is stopped (torque off): {0}")]
    Halted(String),
    /// A bad setting, named.
    #[error("{0}")]
    Config(String),
}

fn joint_suffix(joint: Option<&'static str>) -> String {
    joint.map(|j| format!(" (joint {j})")).unwrap_or_default()
}
