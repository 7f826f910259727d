//! A headless OpenGL context through EGL, loaded at run time with the
//! `khronos-egl` crate.
//!
//! `libEGL.so.1` (Debian's `libegl1`, the GLVND dispatcher) is opened with
//! `dlopen` rather than linked, so a machine without it gets a
//! [`RenderError::Library`] naming the package instead of a link failure.
//! The display is Mesa's surfaceless platform (`EGL_PLATFORM_SURFACELESS_MESA`,
//! from `libegl-mesa0`): no window system, no GPU needed (llvmpipe renders on
//! the CPU with `libgl1-mesa-dri`). It is initialised once per process and
//! never terminated, so that renderers on several threads can share it.
//!
//! MuJoCo's renderer finds the GL functions itself: `mjr_makeContext` looks
//! for an already loaded `libEGL.so` among the process's libraries and asks
//! it for `eglGetProcAddress`, so all that is needed here is a context made
//! current before MuJoCo is called.

use crate::render::RenderError;
use khronos_egl as egl;
use std::sync::OnceLock;

/// The EGL of a process: the library with every entry point up to EGL 1.5.
type Instance = egl::DynamicInstance<egl::EGL1_5>;

/// Mesa's surfaceless platform (`EGL_MESA_platform_surfaceless`).
const PLATFORM_SURFACELESS_MESA: egl::Enum = 0x31DD;

/// The library, by its run-time name (the unversioned `libEGL.so` is only
/// in the `-dev` package).
const LIBRARY: &str = "libEGL.so.1";

/// An environment variable naming another EGL library to load (a path or a
/// file name), for unusual installs and for testing the missing-library error.
pub(crate) const LIBRARY_VAR: &str = "BIPED_EGL_LIBRARY";

/// What to install when something of EGL is missing.
pub(crate) const PACKAGES_HINT: &str =
    "install Debian's libegl1, libegl-mesa0 and libgl1-mesa-dri (`apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri`, or `cargo xtask setup`)";

/// The loaded library and the initialised surfaceless display.
struct Egl {
    instance: Instance,
    display: egl::Display,
    config: egl::Config,
    vendor: String,
}

// SAFETY: EGL is thread-safe by specification (EGL 1.5, section 3.0): a
// display and a config may be used from any thread. The struct only holds
// those handles and the library's entry points.
unsafe impl Send for Egl {}
// SAFETY: as above; nothing here is mutated after initialisation.
unsafe impl Sync for Egl {}

static EGL: OnceLock<Result<Egl, RenderError>> = OnceLock::new();

fn egl() -> Result<&'static Egl, RenderError> {
    EGL.get_or_init(Egl::load).as_ref().map_err(Clone::clone)
}

/// An EGL call's failure, named.
fn failed(call: &'static str) -> impl FnOnce(egl::Error) -> RenderError {
    move |error| RenderError::Egl {
        call,
        error: format!("{error:?}: {error}"),
    }
}

impl Egl {
    fn load() -> Result<Egl, RenderError> {
        let path = std::env::var_os(LIBRARY_VAR).unwrap_or_else(|| LIBRARY.into());
        let name = path.to_string_lossy().into_owned();
        // MuJoCo recognises the loaded EGL by its file name (see the module
        // documentation); with another name mjr_makeContext would end the process.
        let file = std::path::Path::new(&path).file_name().unwrap_or_default();
        if !file.to_string_lossy().starts_with("libEGL.so") {
            return Err(RenderError::Library {
                library: name,
                reason: format!(
                    "{LIBRARY_VAR} must name a file called libEGL.so*, the name MuJoCo's renderer looks for"
                ),
            });
        }
        // SAFETY: loading libEGL runs its initialisers, which have no
        // preconditions; GLVND's libEGL is made to be dlopen'ed, and the
        // crate gives each entry point its EGL 1.5 signature.
        let instance = unsafe { Instance::load_required_from_filename(&path) }.map_err(|e| {
            RenderError::Library {
                library: name.clone(),
                reason: match e {
                    egl::LoadError::Library(e) => e.to_string(),
                    other => other.to_string(),
                },
            }
        })?;
        // The surfaceless platform is a client extension of Mesa's EGL.
        let client = instance
            .query_string(None, egl::EXTENSIONS)
            .map_err(failed("eglQueryString(EGL_EXTENSIONS)"))?
            .to_string_lossy()
            .into_owned();
        if !client
            .split_whitespace()
            .any(|e| e == "EGL_MESA_platform_surfaceless")
        {
            return Err(RenderError::Egl {
                call: "eglQueryString(EGL_EXTENSIONS)",
                error: format!(
                    "no EGL_MESA_platform_surfaceless among the client extensions `{client}` (is libegl-mesa0 installed?)"
                ),
            });
        }
        // SAFETY: the platform is supported (checked above); its native
        // display is EGL_DEFAULT_DISPLAY.
        let display = unsafe {
            instance.get_platform_display(
                PLATFORM_SURFACELESS_MESA,
                egl::DEFAULT_DISPLAY,
                &[egl::ATTRIB_NONE],
            )
        }
        .map_err(failed(
            "eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA)",
        ))?;
        instance
            .initialize(display)
            .map_err(failed("eglInitialize"))?;
        let attributes = [
            egl::RED_SIZE,
            8,
            egl::GREEN_SIZE,
            8,
            egl::BLUE_SIZE,
            8,
            egl::ALPHA_SIZE,
            8,
            egl::DEPTH_SIZE,
            24,
            egl::STENCIL_SIZE,
            8,
            egl::COLOR_BUFFER_TYPE,
            egl::RGB_BUFFER,
            egl::SURFACE_TYPE,
            egl::PBUFFER_BIT,
            egl::RENDERABLE_TYPE,
            egl::OPENGL_BIT,
            egl::NONE,
        ];
        let config = instance
            .choose_first_config(display, &attributes)
            .map_err(failed("eglChooseConfig"))?
            .ok_or_else(|| RenderError::Egl {
                call: "eglChooseConfig",
                error: "no config with 8-bit RGBA, 24-bit depth, 8-bit stencil and desktop OpenGL"
                    .into(),
            })?;
        let vendor = instance
            .query_string(Some(display), egl::VENDOR)
            .map_or_else(|_| String::new(), |v| v.to_string_lossy().into_owned());
        Ok(Egl {
            instance,
            display,
            config,
            vendor,
        })
    }
}

/// One desktop-OpenGL context on the surfaceless display, with no surface
/// (MuJoCo draws into its own framebuffer objects).
pub(crate) struct Context {
    egl: &'static Egl,
    context: egl::Context,
}

impl Context {
    /// Creates a context (compatibility profile, as MuJoCo's fixed-function
    /// renderer needs) and makes it current on this thread.
    pub(crate) fn new() -> Result<Context, RenderError> {
        let egl = egl()?;
        egl.instance
            .bind_api(egl::OPENGL_API)
            .map_err(failed("eglBindAPI(EGL_OPENGL_API)"))?;
        let context = egl
            .instance
            .create_context(egl.display, egl.config, None, &[egl::NONE])
            .map_err(failed("eglCreateContext"))?;
        let context = Context { egl, context };
        context.make_current()?;
        Ok(context)
    }

    /// Makes this context current on the calling thread (a no-op when it
    /// is). Its owner is neither `Send` nor `Sync`, so it is never current
    /// on another thread; surfaceless contexts take no draw or read surface.
    pub(crate) fn make_current(&self) -> Result<(), RenderError> {
        self.egl
            .instance
            .make_current(self.egl.display, None, None, Some(self.context))
            .map_err(failed("eglMakeCurrent"))
    }

    /// The EGL vendor string (e.g. `Mesa Project`).
    pub(crate) fn vendor(&self) -> &str {
        &self.egl.vendor
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // Released from this thread, where its owner lives, then destroyed
        // once; a failure leaves nothing more to do.
        let egl = &self.egl.instance;
        let _ = egl.make_current(self.egl.display, None, None, None);
        let _ = egl.destroy_context(self.egl.display, self.context);
    }
}
