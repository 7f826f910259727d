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

mod camera;
mod error;
mod image;
mod marker;

pub use camera::{Camera, CameraTarget};
pub use error::RenderError;
pub use image::Image;
pub use marker::{Marker, Shape, IDENTITY};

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
        image.copy_from_gl_rows(self.width, self.height, &self.readback);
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
