//! [`RenderError`]: every way making a renderer or an image can fail.

use super::MAX_IMAGE_SIDE;
use crate::egl;

/// Why rendering failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The EGL library could not be loaded.
    #[error(
        "cannot load {library} for headless rendering: {reason}; {}",
        egl::PACKAGES_HINT
    )]
    Library {
        /// The library's file name.
        library: String,
        /// The loader's message.
        reason: String,
    },
    /// An EGL call failed.
    #[error(
        "headless OpenGL through EGL failed: {call}: {error}; {}",
        egl::PACKAGES_HINT
    )]
    Egl {
        /// The failing call.
        call: &'static str,
        /// EGL's error code, or what was missing.
        error: String,
    },
    /// A width or height outside `1..=MAX_IMAGE_SIDE`.
    #[error("image size {width} x {height}: expected 1 to {max} pixels each way", max = MAX_IMAGE_SIDE)]
    BadSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// MuJoCo could not make its offscreen framebuffer.
    #[error("MuJoCo could not make a {width} x {height} offscreen framebuffer on this OpenGL ({vendor})")]
    NoOffscreen {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
        /// The EGL vendor.
        vendor: String,
    },
    /// The data passed to [`Renderer::render`](super::Renderer::render) is
    /// not of the renderer's model.
    #[error("the data belongs to another model than the one the renderer was made for")]
    WrongModel,
    /// A camera setting out of range.
    #[error("camera: {0}")]
    BadCamera(String),
    /// A marker that cannot be drawn.
    #[error("marker {index}: {reason}")]
    BadMarker {
        /// Position in the marker list.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// More markers than the scene has room for.
    #[error("{markers} markers do not fit in the scene: room for {room} more visual geoms")]
    TooManyMarkers {
        /// Markers asked for.
        markers: usize,
        /// Free slots in the scene.
        room: usize,
    },
    /// A geom index outside the model's geoms.
    #[error("geom {index} does not exist (the model has {count})")]
    NoSuchGeom {
        /// The index given.
        index: usize,
        /// Geoms in the model.
        count: usize,
    },
    /// OpenGL reported an error while drawing.
    #[error("OpenGL error 0x{0:04X} while rendering")]
    Gl(i32),
    /// A model could not be copied (out of memory).
    #[error("MuJoCo could not allocate a copy of the model")]
    OutOfMemory,
    /// Anti-aliasing or shadow settings out of range.
    #[error("{0}")]
    BadSettings(String),
}
