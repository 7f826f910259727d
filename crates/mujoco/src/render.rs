//! Offscreen rendering with MuJoCo's own renderer (`mjv_*`, `mjr_*`) on a
//! headless OpenGL context (EGL, Mesa's surfaceless platform: no display,
//! no GPU).
//!
//! A [`Renderer`] owns a GL context, MuJoCo's `mjrContext` (an offscreen
//! framebuffer of exactly the requested size) and an `mjvScene`. Each
//! [`Renderer::render`] call builds the scene from a [`Data`] seen by a
//! [`Camera`], adds the caller's [`Marker`]s (extra visual geoms such as a
//! ZMP dot), draws it and reads it back as an RGB [`Image`].
//!
//! A renderer is neither `Send` nor `Sync`: its GL context is current on the
//! thread that created it, and it must be used and dropped there. Several
//! renderers may live on one thread (each makes its context current before
//! drawing).
//!
//! `libEGL.so.1` is loaded at run time; the environment variable
//! `BIPED_EGL_LIBRARY` names another file to load instead.

use crate::{egl, sys, Data, Model, ModelHandle};
use std::marker::PhantomData;
use std::sync::Mutex;

/// The largest image side, in pixels, that a renderer accepts (well inside
/// Mesa's framebuffer limits).
pub const MAX_IMAGE_SIDE: u32 = 4096;

/// Room for visual geoms in the scene: the model's own, their decorations,
/// and the caller's markers.
const MAX_SCENE_GEOMS: i32 = 4000;

/// `mjr_makeContext` loads GL function pointers into MuJoCo's globals: one
/// at a time.
static MAKE_CONTEXT_LOCK: Mutex<()> = Mutex::new(());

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
    /// The data passed to [`Renderer::render`] is not of the renderer's model.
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

/// Quality settings of a [`Renderer`]: what costs the most time on Mesa's
/// CPU renderer. They replace the model's `<visual><quality offsamples
/// shadowsize/>` for this renderer only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSettings {
    /// Multisample anti-aliasing samples per pixel: 0 (none), 2, 4 or 8.
    /// 4 (MuJoCo's default) costs about a third of the frame rate on Mesa's
    /// CPU renderer.
    pub samples: u32,
    /// Side of the shadow map (pixels, a power of two from 256 to 8192);
    /// MuJoCo's default is 4096, more than a small scene needs.
    pub shadow_size: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            samples: 4,
            shadow_size: 2048,
        }
    }
}

impl RenderSettings {
    fn validate(&self) -> Result<(), RenderError> {
        if ![0, 2, 4, 8].contains(&self.samples) {
            return Err(RenderError::BadSettings(format!(
                "{} anti-aliasing samples: expected 0, 2, 4 or 8",
                self.samples
            )));
        }
        if !(256..=8192).contains(&self.shadow_size) || !self.shadow_size.is_power_of_two() {
            return Err(RenderError::BadSettings(format!(
                "shadow map size {}: expected a power of two from 256 to 8192",
                self.shadow_size
            )));
        }
        Ok(())
    }
}

/// An RGB image, 8 bits per channel, rows from the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            rgb: vec![0; width as usize * height as usize * 3],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, `width * height * 3` bytes, row by row from the top.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The pixels, writable (to draw panels or text into the frame).
    pub fn rgb_mut(&mut self) -> &mut [u8] {
        &mut self.rgb
    }

    /// The pixel at column `x`, row `y` (from the top), or `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// The bytes, consuming the image.
    pub fn into_rgb(self) -> Vec<u8> {
        self.rgb
    }
}

/// What a camera looks at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraTarget {
    /// Follows the centre of mass of a body's subtree (MuJoCo's
    /// `mjCAMERA_TRACKING`), by body index.
    Body(usize),
    /// A fixed point in the world (`mjCAMERA_FREE`).
    Point([f64; 3]),
}

/// A camera orbiting its target: MuJoCo's free and tracking cameras.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// What the camera looks at.
    pub target: CameraTarget,
    /// Distance from the target (m).
    pub distance: f64,
    /// Heading of the view direction (degrees about z, from +x toward +y):
    /// 0 looks along +x, 90 along +y.
    pub azimuth_deg: f64,
    /// Pitch of the view direction (degrees): negative looks down.
    pub elevation_deg: f64,
}

impl Camera {
    /// A camera following body `body`'s subtree centre of mass.
    pub fn tracking(body: usize, distance: f64, azimuth_deg: f64, elevation_deg: f64) -> Camera {
        Camera {
            target: CameraTarget::Body(body),
            distance,
            azimuth_deg,
            elevation_deg,
        }
    }

    /// A camera looking at a fixed point.
    pub fn free(lookat: [f64; 3], distance: f64, azimuth_deg: f64, elevation_deg: f64) -> Camera {
        Camera {
            target: CameraTarget::Point(lookat),
            distance,
            azimuth_deg,
            elevation_deg,
        }
    }

    fn raw<M: ModelHandle>(&self, data: &Data<M>) -> Result<sys::mjvCamera, RenderError> {
        let bad = |what: String| Err(RenderError::BadCamera(what));
        if !(self.distance > 0.0 && self.distance.is_finite()) {
            return bad(format!(
                "distance {}: expected a positive finite distance",
                self.distance
            ));
        }
        if !self.azimuth_deg.is_finite() || !(-90.0..=90.0).contains(&self.elevation_deg) {
            return bad(format!(
                "azimuth {} deg, elevation {} deg: expected a finite azimuth and an elevation in [-90, 90]",
                self.azimuth_deg, self.elevation_deg
            ));
        }
        let mut camera = sys::mjvCamera::default();
        // SAFETY: writes the defaults into a valid struct.
        unsafe { sys::mjv_defaultCamera(&mut camera) };
        camera.distance = self.distance;
        camera.azimuth = self.azimuth_deg;
        camera.elevation = self.elevation_deg;
        match self.target {
            CameraTarget::Body(body) => {
                let count = data.model().nbody();
                if body >= count {
                    return bad(format!(
                        "body {body} does not exist (the model has {count})"
                    ));
                }
                camera.type_ = sys::mjCAMERA_TRACKING as i32;
                camera.trackbodyid = body as i32;
                // Start on the target, so no smoothing lags behind it.
                camera.lookat = data.subtree_com(body);
            }
            CameraTarget::Point(point) => {
                if !point.iter().all(|v| v.is_finite()) {
                    return bad(format!(
                        "look-at point {point:?}: expected finite coordinates"
                    ));
                }
                camera.type_ = sys::mjCAMERA_FREE as i32;
                camera.lookat = point;
            }
        }
        Ok(camera)
    }
}

/// The shape of a [`Marker`] (sizes in metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A box.
    Box {
        /// Half the side along each of the marker's axes.
        half_sizes: [f64; 3],
    },
    /// A cylinder along the marker's z axis.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Half the length.
        half_length: f64,
    },
}

impl Shape {
    /// MuJoCo's geom type and size vector.
    fn raw(&self) -> (i32, [f64; 3]) {
        match *self {
            Shape::Sphere { radius } => (sys::mjGEOM_SPHERE as i32, [radius, 0.0, 0.0]),
            Shape::Box { half_sizes } => (sys::mjGEOM_BOX as i32, half_sizes),
            Shape::Cylinder {
                radius,
                half_length,
            } => (sys::mjGEOM_CYLINDER as i32, [radius, half_length, 0.0]),
        }
    }

    fn sizes(&self) -> Vec<f64> {
        match *self {
            Shape::Sphere { radius } => vec![radius],
            Shape::Box { half_sizes } => half_sizes.to_vec(),
            Shape::Cylinder {
                radius,
                half_length,
            } => vec![radius, half_length],
        }
    }
}

/// An extra visual geom drawn into the scene (not part of the model, no
/// physics): a marker such as a ZMP dot or a region on the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Its shape.
    pub shape: Shape,
    /// Centre, world frame (m).
    pub pos: [f64; 3],
    /// Orientation, a row-major rotation matrix like [`Data::xmat`].
    pub rot: [f64; 9],
    /// Colour and opacity, each in `[0, 1]`; below 1 opacity is drawn see-through.
    pub rgba: [f32; 4],
}

/// The identity rotation, for axis-aligned markers.
pub const IDENTITY: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

impl Marker {
    /// A sphere at `pos`.
    pub fn sphere(pos: [f64; 3], radius: f64, rgba: [f32; 4]) -> Marker {
        Marker {
            shape: Shape::Sphere { radius },
            pos,
            rot: IDENTITY,
            rgba,
        }
    }

    /// A box at `pos` with orientation `rot`.
    pub fn cuboid(pos: [f64; 3], rot: [f64; 9], half_sizes: [f64; 3], rgba: [f32; 4]) -> Marker {
        Marker {
            shape: Shape::Box { half_sizes },
            pos,
            rot,
            rgba,
        }
    }

    fn check(&self) -> Result<(), String> {
        let sizes = self.shape.sizes();
        if !sizes.iter().all(|s| *s > 0.0 && s.is_finite()) {
            return Err(format!("sizes {sizes:?}: expected positive finite sizes"));
        }
        if !self.pos.iter().chain(&self.rot).all(|v| v.is_finite()) {
            return Err(format!(
                "position {:?}, rotation {:?}: expected finite numbers",
                self.pos, self.rot
            ));
        }
        if !self.rgba.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(format!(
                "colour {:?}: expected each channel in [0, 1]",
                self.rgba
            ));
        }
        Ok(())
    }
}

/// An offscreen renderer for one model. See the [module documentation](self).
pub struct Renderer<M: ModelHandle> {
    model: M,
    width: u32,
    height: u32,
    option: sys::mjvOption,
    perturb: sys::mjvPerturb,
    /// Boxed: the scene and the context are large C structs that MuJoCo
    /// points into; they must not move while allocated.
    scene: Box<sys::mjvScene>,
    context: Box<sys::mjrContext>,
    /// Opacity overrides for model geoms, by geom index.
    geom_alpha: Vec<Option<f32>>,
    readback: Vec<u8>,
    /// Dropped after `Drop::drop` has freed MuJoCo's GL objects.
    gl: egl::Context,
    /// The GL context is current on the creating thread: not `Send`, not `Sync`.
    _thread_bound: PhantomData<*const ()>,
}

impl<M: ModelHandle> Renderer<M> {
    /// A renderer of `width x height` RGB images of `model`'s scenes, with
    /// the default [`RenderSettings`].
    ///
    /// The model's own offscreen size (`<visual><global offwidth offheight/>`,
    /// 640 x 480 by default) does not limit the image: MuJoCo's context is
    /// made from a private copy of the model whose offscreen size is the
    /// image's.
    ///
    /// # Errors
    /// [`RenderError::BadSize`] for a side outside `1..=MAX_IMAGE_SIDE`;
    /// [`RenderError::Library`] or [`RenderError::Egl`] when there is no
    /// headless OpenGL (the message names the Debian packages to install);
    /// [`RenderError::NoOffscreen`] when MuJoCo could not make its framebuffer.
    pub fn new(model: M, width: u32, height: u32) -> Result<Renderer<M>, RenderError> {
        Self::with_settings(model, width, height, &RenderSettings::default())
    }

    /// As [`Renderer::new`], with explicit anti-aliasing and shadow settings.
    ///
    /// # Errors
    /// As [`Renderer::new`]; [`RenderError::BadSettings`] for settings out
    /// of range.
    pub fn with_settings(
        model: M,
        width: u32,
        height: u32,
        settings: &RenderSettings,
    ) -> Result<Renderer<M>, RenderError> {
        let sides = 1..=MAX_IMAGE_SIDE;
        if !sides.contains(&width) || !sides.contains(&height) {
            return Err(RenderError::BadSize { width, height });
        }
        settings.validate()?;
        crate::install_handlers();
        let gl = egl::Context::new()?;

        let mut option = sys::mjvOption::default();
        let mut perturb = sys::mjvPerturb::default();
        let mut scene: Box<sys::mjvScene> = Box::default();
        let mut context: Box<sys::mjrContext> = Box::default();
        // SAFETY: each call initialises a valid, owned struct to defaults.
        unsafe {
            sys::mjv_defaultOption(&mut option);
            sys::mjv_defaultPerturb(&mut perturb);
            sys::mjv_defaultScene(&mut *scene);
            sys::mjr_defaultContext(&mut *context);
        }

        // A private copy of the model with the offscreen size of the image
        // and the settings: the shared model is never mutated.
        // SAFETY: `model` is a valid model; a NULL destination asks MuJoCo to
        // allocate the copy, which is freed below.
        let copy = unsafe { sys::mj_copyModel(std::ptr::null_mut(), model.as_ptr()) };
        if copy.is_null() {
            return Err(RenderError::OutOfMemory);
        }
        {
            let _guard = MAKE_CONTEXT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
            // SAFETY: `copy` is a valid model owned here; the GL context is
            // current on this thread (made so by `egl::Context::new`), which
            // is what `mjr_makeContext` needs; `context` holds defaults. The
            // copy is deleted once, after MuJoCo has uploaded what it needs
            // (the context keeps no pointer into the model).
            unsafe {
                (*copy).vis.global.offwidth = width as i32;
                (*copy).vis.global.offheight = height as i32;
                (*copy).vis.quality.offsamples = settings.samples as i32;
                (*copy).vis.quality.shadowsize = settings.shadow_size as i32;
                sys::mjr_makeContext(copy, &mut *context, sys::mjFONTSCALE_100 as i32);
                sys::mj_deleteModel(copy);
            }
        }
        // SAFETY: the scene holds defaults; MuJoCo allocates its buffers for
        // this model (freed in Drop).
        unsafe { sys::mjv_makeScene(model.as_ptr(), &mut *scene, MAX_SCENE_GEOMS) };
        let mut renderer = Renderer {
            geom_alpha: vec![None; model.raw().ngeom as usize],
            model,
            width,
            height,
            option,
            perturb,
            scene,
            context,
            readback: vec![0; width as usize * height as usize * 3],
            gl,
            _thread_bound: PhantomData,
        };
        // SAFETY: the context was made by mjr_makeContext and is current.
        unsafe { sys::mjr_setBuffer(sys::mjFB_OFFSCREEN as i32, &mut *renderer.context) };
        let context = &renderer.context;
        if context.currentBuffer != sys::mjFB_OFFSCREEN as i32
            || context.offWidth < width as i32
            || context.offHeight < height as i32
        {
            return Err(RenderError::NoOffscreen {
                width,
                height,
                vendor: renderer.gl.vendor().to_string(),
            });
        }
        Ok(renderer)
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The model the renderer draws.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The OpenGL implementation's vendor, as EGL names it (e.g. `Mesa Project`).
    pub fn vendor(&self) -> &str {
        self.gl.vendor()
    }

    /// Draws model geom `geom` with opacity `alpha` (0 invisible, 1 opaque)
    /// in every later image, e.g. to see a marker under a foot; `None`
    /// restores its own colour.
    ///
    /// # Errors
    /// [`RenderError::NoSuchGeom`] for an index outside the model's geoms.
    pub fn set_geom_alpha(&mut self, geom: usize, alpha: Option<f32>) -> Result<(), RenderError> {
        let count = self.geom_alpha.len();
        let slot = self
            .geom_alpha
            .get_mut(geom)
            .ok_or(RenderError::NoSuchGeom { index: geom, count })?;
        *slot = alpha.map(|a| {
            if a.is_finite() {
                a.clamp(0.0, 1.0)
            } else {
                1.0
            }
        });
        Ok(())
    }

    /// Renders `data` (of this renderer's model) seen by `camera`, with the
    /// extra `markers`.
    ///
    /// # Errors
    /// [`RenderError::WrongModel`] for data of another model; a bad camera
    /// or marker, named; an OpenGL error.
    pub fn render<D: ModelHandle>(
        &mut self,
        data: &Data<D>,
        camera: &Camera,
        markers: &[Marker],
    ) -> Result<Image, RenderError> {
        let mut image = Image::new(self.width, self.height);
        self.render_into(data, camera, markers, &mut image)?;
        Ok(image)
    }

    /// As [`Renderer::render`], into an existing image (resized if need be).
    ///
    /// # Errors
    /// As [`Renderer::render`].
    pub fn render_into<D: ModelHandle>(
        &mut self,
        data: &Data<D>,
        camera: &Camera,
        markers: &[Marker],
        image: &mut Image,
    ) -> Result<(), RenderError> {
        if !std::ptr::eq(data.model(), &*self.model) {
            return Err(RenderError::WrongModel);
        }
        let mut raw_camera = camera.raw(data)?;
        for (index, marker) in markers.iter().enumerate() {
            marker
                .check()
                .map_err(|reason| RenderError::BadMarker { index, reason })?;
        }
        self.gl.make_current()?;
        // SAFETY: model, data and scene belong together (checked above; the
        // scene was made for this model); option, perturbation and camera are
        // valid (the body index is checked). MuJoCo's visualiser reads the
        // data's state and may only use its scratch stack: no Rust reference
        // into that memory exists, and `Data` is not `Sync`, so no other
        // thread touches it meanwhile.
        unsafe {
            sys::mjv_updateScene(
                self.model.as_ptr(),
                data.as_mut_ptr(),
                &self.option,
                &self.perturb,
                &mut raw_camera,
                sys::mjCAT_ALL as i32,
                &mut *self.scene,
            );
        }
        let scene = &mut *self.scene;
        let ngeom = scene.ngeom.max(0) as usize;
        let room = (scene.maxgeom.max(0) as usize).saturating_sub(ngeom);
        if markers.len() > room {
            return Err(RenderError::TooManyMarkers {
                markers: markers.len(),
                room,
            });
        }
        // SAFETY: MuJoCo allocated `maxgeom` geoms at `geoms`, of which the
        // first `ngeom` are filled; the slice covers exactly that allocation.
        let geoms =
            unsafe { std::slice::from_raw_parts_mut(scene.geoms, scene.maxgeom.max(0) as usize) };
        for geom in &mut geoms[..ngeom] {
            if geom.objtype != sys::mjOBJ_GEOM as i32 {
                continue;
            }
            if let Some(Some(alpha)) = usize::try_from(geom.objid)
                .ok()
                .and_then(|id| self.geom_alpha.get(id))
            {
                geom.rgba[3] = *alpha;
                geom.transparent = u8::from(*alpha < 1.0);
            }
        }
        for (k, marker) in markers.iter().enumerate() {
            let slot = &mut geoms[ngeom + k];
            *slot = sys::mjvGeom::default();
            let (kind, size) = marker.shape.raw();
            // SAFETY: `slot` is a scene geom; the arrays have the lengths
            // mjv_initGeom reads (3 sizes, 3 position, 9 rotation, 4 colour).
            unsafe {
                sys::mjv_initGeom(
                    slot,
                    kind,
                    size.as_ptr(),
                    marker.pos.as_ptr(),
                    marker.rot.as_ptr(),
                    marker.rgba.as_ptr(),
                );
            }
            slot.objtype = sys::mjOBJ_UNKNOWN as i32;
            slot.objid = -1;
            slot.category = sys::mjCAT_DECOR as i32;
            slot.segid = (ngeom + k) as i32;
            slot.transparent = u8::from(marker.rgba[3] < 1.0);
        }
        scene.ngeom = (ngeom + markers.len()) as i32;

        let viewport = sys::mjrRect {
            left: 0,
            bottom: 0,
            width: self.width as i32,
            height: self.height as i32,
        };
        // SAFETY: the GL context is current; the scene and context are
        // valid; `readback` holds width * height * 3 bytes, what
        // mjr_readPixels writes for the viewport; no depth is asked for.
        let error = unsafe {
            sys::mjr_setBuffer(sys::mjFB_OFFSCREEN as i32, &mut *self.context);
            sys::mjr_render(viewport, &mut *self.scene, &*self.context);
            sys::mjr_readPixels(
                self.readback.as_mut_ptr(),
                std::ptr::null_mut(),
                viewport,
                &*self.context,
            );
            sys::mjr_getError()
        };
        if error != 0 {
            return Err(RenderError::Gl(error));
        }
        // OpenGL's rows run from the bottom.
        if image.width != self.width || image.height != self.height {
            *image = Image::new(self.width, self.height);
        }
        let row = self.width as usize * 3;
        for (dst, src) in image
            .rgb
            .chunks_exact_mut(row)
            .zip(self.readback.chunks_exact(row).rev())
        {
            dst.copy_from_slice(src);
        }
        Ok(())
    }
}

impl<M: ModelHandle> Drop for Renderer<M> {
    fn drop(&mut self) {
        // MuJoCo's GL objects must be freed with their context current; if
        // that fails they are left to the context's destruction.
        let current = self.gl.make_current().is_ok();
        // SAFETY: context and scene were made by MuJoCo and are freed once;
        // mjr_freeContext runs with the owning GL context current.
        unsafe {
            if current {
                sys::mjr_freeContext(&mut *self.context);
            }
            sys::mjv_freeScene(&mut *self.scene);
        }
    }
}
