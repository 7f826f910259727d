//! A small safe wrapper over MuJoCo 2.2.2, the one place besides `biped-sys`
//! where `unsafe` code lives.
//!
//! - [`Model`] owns a compiled `mjModel`. It is immutable once built (edits
//!   take `&mut self`), so one model is shared by many threads (`Arc<Model>`).
//! - [`Data`] owns an `mjData` and holds its model through any
//!   [`ModelHandle`] (`&Model` or `Arc<Model>`): one per thread.
//! - Loads are serialised behind one process-wide lock, because MuJoCo's
//!   XML parser keeps global state.
//! - MuJoCo's warnings (unstable simulation, full contact buffer, ...) become
//!   [`SimError`]s from [`Data::step`] instead of silent resets; its fatal
//!   error handler is replaced by one that reports and aborts without
//!   unwinding into C.
//! - [`render`]: offscreen images of a simulation through MuJoCo's own
//!   renderer on a headless OpenGL context (EGL, Mesa's surfaceless platform),
//!   with extra marker geoms; `libEGL` is loaded at run time, so a machine
//!   without it gets an error naming the packages to install.
#![deny(missing_docs)]

mod data;
mod egl;
mod model;
pub mod render;

pub use data::{Contact, Data, ModelHandle, SimError};
pub use model::{LoadError, Model, ObjKind};
pub use render::{Camera, Image, Marker, RenderError, RenderSettings, Renderer};

use biped_sys as sys;
use std::sync::Once;

/// The MuJoCo version the bindings were generated for (`222` is 2.2.2).
pub const HEADER_VERSION: i32 = sys::HEADER_VERSION;

/// The version of the MuJoCo library loaded at run time (`222` is 2.2.2).
pub fn library_version() -> i32 {
    // SAFETY: `mj_version` reads a constant and has no preconditions.
    unsafe { sys::mj_version() }
}

/// The library version as MuJoCo prints it, e.g. `"2.2.2"`.
pub fn library_version_string() -> String {
    let v = library_version();
    format!("{}.{}.{}", v / 100, (v / 10) % 10, v % 10)
}

/// Checks that the library loaded at run time is the one the bindings
/// describe; struct layouts differ between versions.
///
/// # Errors
/// [`LoadError::VersionMismatch`] naming both versions.
pub fn check_version() -> Result<(), LoadError> {
    let library = library_version();
    if library == HEADER_VERSION {
        Ok(())
    } else {
        Err(LoadError::VersionMismatch {
            library,
            header: HEADER_VERSION,
        })
    }
}

static INSTALL_HANDLERS: Once = Once::new();

/// Replaces MuJoCo's process-ending error handler and its log-writing warning
/// handler. Called before the first load.
fn install_handlers() {
    INSTALL_HANDLERS.call_once(|| {
        // SAFETY: the handlers are plain `extern "C"` functions that never
        // unwind; they are installed once, before any model exists, so no
        // MuJoCo call can be reading the pointers concurrently.
        unsafe {
            sys::mju_user_error = Some(on_fatal_error);
            sys::mju_user_warning = Some(on_warning);
        }
    });
}

/// MuJoCo calls this for errors it cannot recover from (out of memory in its
/// stack, a corrupt model). MuJoCo assumes the handler does not return, and a
/// Rust panic must not unwind into C, so it reports and aborts.
extern "C" fn on_fatal_error(message: *const std::os::raw::c_char) {
    let text = c_text(message);
    eprintln!("MuJoCo fatal error: {text}");
    std::process::abort();
}

/// MuJoCo's warnings are also recorded in `mjData::warning`, which
/// [`Data::step`] turns into errors; the text is dropped here so that MuJoCo
/// does not write `MUJOCO_LOG.TXT` into the working directory.
extern "C" fn on_warning(_message: *const std::os::raw::c_char) {}

fn c_text(message: *const std::os::raw::c_char) -> String {
    if message.is_null() {
        return String::new();
    }
    // SAFETY: MuJoCo passes a NUL-terminated string that outlives the call.
    unsafe { std::ffi::CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned()
}
