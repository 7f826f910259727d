//! A headless OpenGL context through EGL, loaded at run time.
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
use std::ffi::{c_char, c_void, CStr};
use std::sync::OnceLock;

type EGLDisplay = *mut c_void;
type EGLConfig = *mut c_void;
type EGLContext = *mut c_void;
type EGLSurface = *mut c_void;
type EGLint = i32;
type EGLenum = u32;
type EGLBoolean = u32;
type EGLAttrib = isize;

const EGL_NONE: EGLint = 0x3038;
const EGL_RED_SIZE: EGLint = 0x3024;
const EGL_GREEN_SIZE: EGLint = 0x3023;
const EGL_BLUE_SIZE: EGLint = 0x3022;
const EGL_ALPHA_SIZE: EGLint = 0x3021;
const EGL_DEPTH_SIZE: EGLint = 0x3025;
const EGL_STENCIL_SIZE: EGLint = 0x3026;
const EGL_COLOR_BUFFER_TYPE: EGLint = 0x303F;
const EGL_RGB_BUFFER: EGLint = 0x308E;
const EGL_SURFACE_TYPE: EGLint = 0x3033;
const EGL_PBUFFER_BIT: EGLint = 0x0001;
const EGL_RENDERABLE_TYPE: EGLint = 0x3040;
const EGL_OPENGL_BIT: EGLint = 0x0008;
const EGL_OPENGL_API: EGLenum = 0x30A2;
const EGL_EXTENSIONS: EGLint = 0x3055;
const EGL_VENDOR: EGLint = 0x3053;
const EGL_PLATFORM_SURFACELESS_MESA: EGLenum = 0x31DD;

/// The library, by its run-time name (the unversioned `libEGL.so` is only
/// in the `-dev` package).
const LIBRARY: &str = "libEGL.so.1";

/// An environment variable naming another EGL library to load (a path or a
/// file name), for unusual installs and for testing the missing-library error.
pub(crate) const LIBRARY_VAR: &str = "BIPED_EGL_LIBRARY";

/// What to install when something of EGL is missing.
pub(crate) const PACKAGES_HINT: &str =
    "install Debian's libegl1, libegl-mesa0 and libgl1-mesa-dri (`apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri`, or `cargo xtask setup`)";

/// The EGL entry points the renderer uses.
struct Functions {
    get_error: unsafe extern "C" fn() -> EGLint,
    query_string: unsafe extern "C" fn(EGLDisplay, EGLint) -> *const c_char,
    get_platform_display:
        unsafe extern "C" fn(EGLenum, *mut c_void, *const EGLAttrib) -> EGLDisplay,
    initialize: unsafe extern "C" fn(EGLDisplay, *mut EGLint, *mut EGLint) -> EGLBoolean,
    choose_config: unsafe extern "C" fn(
        EGLDisplay,
        *const EGLint,
        *mut EGLConfig,
        EGLint,
        *mut EGLint,
    ) -> EGLBoolean,
    bind_api: unsafe extern "C" fn(EGLenum) -> EGLBoolean,
    create_context:
        unsafe extern "C" fn(EGLDisplay, EGLConfig, EGLContext, *const EGLint) -> EGLContext,
    make_current:
        unsafe extern "C" fn(EGLDisplay, EGLSurface, EGLSurface, EGLContext) -> EGLBoolean,
    destroy_context: unsafe extern "C" fn(EGLDisplay, EGLContext) -> EGLBoolean,
}

/// The loaded library and the initialised surfaceless display.
struct Egl {
    functions: Functions,
    display: EGLDisplay,
    config: EGLConfig,
    vendor: String,
    /// Keeps the library mapped for the process's lifetime.
    _library: libloading::Library,
}

// SAFETY: EGL is thread-safe by specification (EGL 1.5, section 3.0): a
// display and a config may be used from any thread. The struct only holds
// those handles, function pointers and the library handle.
unsafe impl Send for Egl {}
// SAFETY: as above; nothing here is mutated after initialisation.
unsafe impl Sync for Egl {}

static EGL: OnceLock<Result<Egl, RenderError>> = OnceLock::new();

fn egl() -> Result<&'static Egl, RenderError> {
    EGL.get_or_init(Egl::load).as_ref().map_err(Clone::clone)
}

/// The name of an EGL error code.
fn error_name(code: EGLint) -> String {
    let name = match code {
        0x3000 => "EGL_SUCCESS",
        0x3001 => "EGL_NOT_INITIALIZED",
        0x3002 => "EGL_BAD_ACCESS",
        0x3003 => "EGL_BAD_ALLOC",
        0x3004 => "EGL_BAD_ATTRIBUTE",
        0x3005 => "EGL_BAD_CONFIG",
        0x3006 => "EGL_BAD_CONTEXT",
        0x3007 => "EGL_BAD_CURRENT_SURFACE",
        0x3008 => "EGL_BAD_DISPLAY",
        0x3009 => "EGL_BAD_MATCH",
        0x300A => "EGL_BAD_NATIVE_PIXMAP",
        0x300B => "EGL_BAD_NATIVE_WINDOW",
        0x300C => "EGL_BAD_PARAMETER",
        0x300D => "EGL_BAD_SURFACE",
        0x300E => "EGL_CONTEXT_LOST",
        _ => return format!("EGL error 0x{code:04X}"),
    };
    name.to_string()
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
        // preconditions; GLVND's libEGL is made to be dlopen'ed.
        let library =
            unsafe { libloading::Library::new(&path) }.map_err(|e| RenderError::Library {
                library: name.clone(),
                reason: e.to_string(),
            })?;
        macro_rules! symbol {
            ($name:literal) => {
                // SAFETY: the symbol is looked up by its EGL name and given
                // the signature of the EGL 1.5 specification.
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }.map_err(|e| {
                    RenderError::Library {
                        library: name.clone(),
                        reason: format!("no {}: {e}", $name),
                    }
                })?
            };
        }
        let functions = Functions {
            get_error: symbol!("eglGetError"),
            query_string: symbol!("eglQueryString"),
            get_platform_display: symbol!("eglGetPlatformDisplay"),
            initialize: symbol!("eglInitialize"),
            choose_config: symbol!("eglChooseConfig"),
            bind_api: symbol!("eglBindAPI"),
            create_context: symbol!("eglCreateContext"),
            make_current: symbol!("eglMakeCurrent"),
            destroy_context: symbol!("eglDestroyContext"),
        };
        let f = &functions;
        let fail = |call: &'static str| {
            // SAFETY: eglGetError has no preconditions.
            let code = unsafe { (f.get_error)() };
            RenderError::Egl {
                call,
                error: error_name(code),
            }
        };

        // The surfaceless platform is a client extension of Mesa's EGL.
        // SAFETY: querying EGL_NO_DISPLAY's extensions is allowed (EGL 1.5)
        // and returns a static NUL-terminated string or NULL.
        let client = unsafe { (f.query_string)(std::ptr::null_mut(), EGL_EXTENSIONS) };
        let client = c_string(client);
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
        // SAFETY: the platform is supported (checked above); the native
        // display is EGL_DEFAULT_DISPLAY and there are no attributes.
        let display = unsafe {
            (f.get_platform_display)(
                EGL_PLATFORM_SURFACELESS_MESA,
                std::ptr::null_mut(),
                std::ptr::null(),
            )
        };
        if display.is_null() {
            return Err(fail("eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA)"));
        }
        let (mut major, mut minor) = (0, 0);
        // SAFETY: `display` is a valid display; the out-pointers are valid.
        if unsafe { (f.initialize)(display, &mut major, &mut minor) } == 0 {
            return Err(fail("eglInitialize"));
        }
        let attributes = [
            EGL_RED_SIZE,
            8,
            EGL_GREEN_SIZE,
            8,
            EGL_BLUE_SIZE,
            8,
            EGL_ALPHA_SIZE,
            8,
            EGL_DEPTH_SIZE,
            24,
            EGL_STENCIL_SIZE,
            8,
            EGL_COLOR_BUFFER_TYPE,
            EGL_RGB_BUFFER,
            EGL_SURFACE_TYPE,
            EGL_PBUFFER_BIT,
            EGL_RENDERABLE_TYPE,
            EGL_OPENGL_BIT,
            EGL_NONE,
        ];
        let mut config: EGLConfig = std::ptr::null_mut();
        let mut count = 0;
        // SAFETY: the attribute list ends with EGL_NONE; room for one config.
        let chosen =
            unsafe { (f.choose_config)(display, attributes.as_ptr(), &mut config, 1, &mut count) };
        if chosen == 0 {
            return Err(fail("eglChooseConfig"));
        }
        if count < 1 {
            return Err(RenderError::Egl {
                call: "eglChooseConfig",
                error: "no config with 8-bit RGBA, 24-bit depth, 8-bit stencil and desktop OpenGL"
                    .into(),
            });
        }
        // SAFETY: the display is initialised; the string is static.
        let vendor = c_string(unsafe { (f.query_string)(display, EGL_VENDOR) });
        Ok(Egl {
            functions,
            display,
            config,
            vendor,
            _library: library,
        })
    }

    fn fail(&self, call: &'static str) -> RenderError {
        // SAFETY: eglGetError has no preconditions.
        let code = unsafe { (self.functions.get_error)() };
        RenderError::Egl {
            call,
            error: error_name(code),
        }
    }
}

fn c_string(ptr: *const c_char) -> String {
    if ptr.is_null() {
        return String::new();
    }
    // SAFETY: EGL returns NUL-terminated strings that live as long as the display.
    unsafe { CStr::from_ptr(ptr) }
        .to_string_lossy()
        .into_owned()
}

/// One desktop-OpenGL context on the surfaceless display, with no surface
/// (MuJoCo draws into its own framebuffer objects).
pub(crate) struct Context {
    egl: &'static Egl,
    context: EGLContext,
}

impl Context {
    /// Creates a context (compatibility profile, as MuJoCo's fixed-function
    /// renderer needs) and makes it current on this thread.
    pub(crate) fn new() -> Result<Context, RenderError> {
        let egl = egl()?;
        let f = &egl.functions;
        // SAFETY: EGL_OPENGL_API is a valid API; binding is per thread.
        if unsafe { (f.bind_api)(EGL_OPENGL_API) } == 0 {
            return Err(egl.fail("eglBindAPI(EGL_OPENGL_API)"));
        }
        // SAFETY: display and config are valid; no sharing, no attributes.
        let context = unsafe {
            (f.create_context)(
                egl.display,
                egl.config,
                std::ptr::null_mut(),
                [EGL_NONE].as_ptr(),
            )
        };
        if context.is_null() {
            return Err(egl.fail("eglCreateContext"));
        }
        let context = Context { egl, context };
        context.make_current()?;
        Ok(context)
    }

    /// Makes this context current on the calling thread (a no-op when it is).
    pub(crate) fn make_current(&self) -> Result<(), RenderError> {
        let f = &self.egl.functions;
        // SAFETY: the context belongs to the display and is never current on
        // another thread (its owner is neither Send nor Sync); surfaceless
        // contexts take no draw or read surface.
        let ok = unsafe {
            (f.make_current)(
                self.egl.display,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                self.context,
            )
        };
        if ok == 0 {
            return Err(self.egl.fail("eglMakeCurrent"));
        }
        Ok(())
    }

    /// The EGL vendor string (e.g. `Mesa Project`).
    pub(crate) fn vendor(&self) -> &str {
        &self.egl.vendor
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        let f = &self.egl.functions;
        // SAFETY: releases the context from this thread, where its owner
        // lives, then destroys it, once.
        unsafe {
            (f.make_current)(
                self.egl.display,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
            );
            (f.destroy_context)(self.egl.display, self.context);
        }
    }
}
