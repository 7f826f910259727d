//! Ctrl-C and SIGTERM: the torque goes off before anything else.
//!
//! [`install`] starts one thread that receives SIGINT and SIGTERM. On a
//! signal it stops every connected [`crate::HardwareRobot`] (torque off on
//! the whole bus; their next [`bioloid::Backend::step_control`] returns
//! [`crate::HardwareError::Interrupted`]), so the controller can end cleanly.
//! With no robot connected, or at the second signal, the process exits at
//! once with status 128 + the signal number, as it would without handlers.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError, Weak};

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// Something to stop on a signal.
pub(crate) trait Stop: Send + Sync {
    /// Turns the torque off and records `reason`.
    fn stop(&self, reason: &str);
}

static LIVE: Mutex<Vec<Weak<dyn Stop>>> = Mutex::new(Vec::new());
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();
static RECEIVED: AtomicUsize = AtomicUsize::new(0);

/// Installs the SIGINT and SIGTERM handling described in the module (once
/// per process; later calls return the first call's result).
///
/// # Errors
/// The handlers could not be registered.
pub fn install() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| {
            let mut signals = Signals::new([SIGINT, SIGTERM])
                .map_err(|e| format!("cannot install the SIGINT/SIGTERM handlers: {e}"))?;
            std::thread::Builder::new()
                .name("biped-signals".into())
                .spawn(move || {
                    for signal in signals.forever() {
                        on_signal(signal);
                    }
                })
                .map(drop)
                .map_err(|e| format!("cannot start the signal thread: {e}"))
        })
        .clone()
}

/// How many SIGINT or SIGTERM signals arrived since [`install`].
pub fn received() -> usize {
    RECEIVED.load(Ordering::SeqCst)
}

/// Registers a robot to stop on a signal (it stays registered while alive).
pub(crate) fn register(target: Weak<dyn Stop>) {
    let mut live = LIVE.lock().unwrap_or_else(PoisonError::into_inner);
    live.retain(|w| w.strong_count() > 0);
    live.push(target);
}

fn on_signal(signal: i32) {
    let count = RECEIVED.fetch_add(1, Ordering::SeqCst) + 1;
    let name = if signal == SIGINT {
        "SIGINT (Ctrl-C)"
    } else {
        "SIGTERM"
    };
    let live: Vec<Arc<dyn Stop>> = LIVE
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .iter()
        .filter_map(Weak::upgrade)
        .collect();
    for robot in &live {
        robot.stop(name);
    }
    if live.is_empty() || count > 1 {
        eprintln!("{name}: exiting");
        std::process::exit(128 + signal);
    }
    eprintln!("{name}: torque off; send it again to exit at once");
}
