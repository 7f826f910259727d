//! Compiled models: loading, names, and the model arrays the project reads.

use crate::sys;
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::ptr::NonNull;
use std::sync::Mutex;

/// MuJoCo's XML parser keeps global state: one load at a time.
static LOAD_LOCK: Mutex<()> = Mutex::new(());

/// Why a model could not be loaded or looked up.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The library is not the version the bindings were made for.
    #[error("MuJoCo library version {library} does not match the bindings' header version {header}; install Debian's libmujoco-dev 2.2.2 or regenerate the bindings with `cargo xtask codegen`")]
    VersionMismatch {
        /// `mj_version()` of the library.
        library: i32,
        /// `mjVERSION_HEADER` of the bindings.
        header: i32,
    },
    /// MuJoCo's parser or compiler refused the model; its own message.
    #[error("{path}: {message}")]
    Mujoco {
        /// The file MuJoCo was asked to load.
        path: PathBuf,
        /// MuJoCo's error text.
        message: String,
    },
    /// A path or file content that cannot be passed to C.
    #[error("{0}: contains a NUL byte or is too long for MuJoCo's virtual file system")]
    BadName(String),
    /// A name the project needs is not in the model.
    #[error("the model has no {kind} named `{name}`")]
    MissingName {
        /// What kind of element.
        kind: ObjKind,
        /// The name looked up.
        name: String,
    },
}

/// The kinds of named model elements the project looks up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjKind {
    /// A body.
    Body,
    /// A joint.
    Joint,
    /// A geom.
    Geom,
    /// A site.
    Site,
    /// An actuator.
    Actuator,
    /// A sensor.
    Sensor,
    /// A keyframe.
    Key,
}

impl ObjKind {
    fn raw(self) -> sys::mjtObj {
        match self {
            ObjKind::Body => sys::mjOBJ_BODY,
            ObjKind::Joint => sys::mjOBJ_JOINT,
            ObjKind::Geom => sys::mjOBJ_GEOM,
            ObjKind::Site => sys::mjOBJ_SITE,
            ObjKind::Actuator => sys::mjOBJ_ACTUATOR,
            ObjKind::Sensor => sys::mjOBJ_SENSOR,
            ObjKind::Key => sys::mjOBJ_KEY,
        }
    }
}

impl std::fmt::Display for ObjKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = match self {
            ObjKind::Body => "body",
            ObjKind::Joint => "joint",
            ObjKind::Geom => "geom",
            ObjKind::Site => "site",
            ObjKind::Actuator => "actuator",
            ObjKind::Sensor => "sensor",
            ObjKind::Key => "keyframe",
        };
        f.write_str(name)
    }
}

/// A compiled MuJoCo model.
pub struct Model {
    ptr: NonNull<sys::mjModel>,
}

// SAFETY: an `mjModel` is a plain block of memory that MuJoCo's simulation
// functions only read (`const mjModel*`); the wrapper mutates it only through
// `&mut self`, so sharing `&Model` between threads is sound.
unsafe impl Sync for Model {}
// SAFETY: the model owns its memory and has no thread affinity.
unsafe impl Send for Model {}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from `mj_loadXML` or `mj_copyModel` and is
        // freed exactly once here.
        unsafe { sys::mj_deleteModel(self.ptr.as_ptr()) }
    }
}

impl Clone for Model {
    /// A deep copy (`mj_copyModel`): the same structure, parameters of its
    /// own to change.
    fn clone(&self) -> Model {
        // SAFETY: `ptr` is a valid model; with a NULL destination
        // `mj_copyModel` allocates the copy, or returns NULL when out of memory.
        let raw = unsafe { sys::mj_copyModel(std::ptr::null_mut(), self.ptr.as_ptr()) };
        let ptr = NonNull::new(raw).unwrap_or_else(|| {
            std::alloc::handle_alloc_error(std::alloc::Layout::new::<sys::mjModel>())
        });
        Model { ptr }
    }
}

/// A boxed MuJoCo virtual file system (the struct is about 2 MB: never on the stack).
struct Vfs(Box<sys::mjVFS>);

impl Vfs {
    fn new() -> Self {
        let layout = std::alloc::Layout::new::<sys::mjVFS>();
        // SAFETY: `mjVFS` is plain C data (counts, names, pointers), for
        // which all-zero bytes are a valid value; allocated zeroed straight
        // on the heap, since it is too large for a thread's stack.
        let mut vfs = unsafe {
            let raw = std::alloc::alloc_zeroed(layout).cast::<sys::mjVFS>();
            if raw.is_null() {
                std::alloc::handle_alloc_error(layout);
            }
            Box::from_raw(raw)
        };
        // SAFETY: `vfs` points to writable memory of the right size.
        unsafe { sys::mj_defaultVFS(&mut *vfs) };
        Vfs(vfs)
    }

    /// Adds a file under its base name (MuJoCo strips directories).
    fn add(&mut self, name: &str, contents: &[u8]) -> Result<(), LoadError> {
        let bad = || LoadError::BadName(name.to_string());
        // MuJoCo would cut a longer name silently.
        if name.len() >= sys::mjMAXVFSNAME as usize {
            return Err(bad());
        }
        let c_name = CString::new(name).map_err(|_| bad())?;
        // MuJoCo's XML reader wants the text NUL-terminated within the file size.
        let size = i32::try_from(contents.len() + 1).map_err(|_| bad())?;
        // SAFETY: `c_name` is NUL-terminated; on success MuJoCo allocated
        // `size` zeroed bytes for the new last file, which we fill below.
        let status = unsafe { sys::mj_makeEmptyFileVFS(&mut *self.0, c_name.as_ptr(), size) };
        if status != 0 {
            return Err(bad());
        }
        let index = (self.0.nfile - 1) as usize;
        // SAFETY: file `index` was just allocated with `contents.len() + 1` bytes.
        unsafe {
            std::ptr::copy_nonoverlapping(
                contents.as_ptr(),
                self.0.filedata[index] as *mut u8,
                contents.len(),
            );
        }
        Ok(())
    }
}

impl Drop for Vfs {
    fn drop(&mut self) {
        // SAFETY: frees the buffers MuJoCo allocated for this VFS, once.
        unsafe { sys::mj_deleteVFS(&mut *self.0) }
    }
}

impl Model {
    /// Loads an MJCF file; includes resolve against its directory.
    ///
    /// # Errors
    /// MuJoCo's own message, prefixed with the path, when the file is missing
    /// or malformed; a version mismatch between library and bindings.
    pub fn from_xml_file(path: &Path) -> Result<Model, LoadError> {
        Self::load(path, None)
    }

    /// Compiles MJCF text as if it were the file `dir/name`: its includes are
    /// looked up first among `files` (name and contents, matched by base
    /// name), then on disk under `dir`.
    ///
    /// # Errors
    /// As [`Model::from_xml_file`].
    pub fn from_xml_str(
        xml: &str,
        dir: &Path,
        name: &str,
        files: &[(&str, &[u8])],
    ) -> Result<Model, LoadError> {
        let mut vfs = Vfs::new();
        vfs.add(name, xml.as_bytes())?;
        for (file, contents) in files {
            vfs.add(file, contents)?;
        }
        Self::load(&dir.join(name), Some(&vfs))
    }

    fn load(path: &Path, vfs: Option<&Vfs>) -> Result<Model, LoadError> {
        crate::check_version()?;
        crate::install_handlers();
        let text = path.to_string_lossy().into_owned();
        let c_path = CString::new(text.clone()).map_err(|_| LoadError::BadName(text))?;
        let mut error = vec![0 as std::os::raw::c_char; 1000];
        let vfs_ptr = vfs.map_or(std::ptr::null(), |v| &*v.0 as *const sys::mjVFS);
        let _guard = LOAD_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: the path and error buffer are valid for the call, the VFS
        // (if any) is initialised, and the lock keeps loads from overlapping.
        // On failure MuJoCo frees what it half-built and returns NULL.
        let raw = unsafe {
            sys::mj_loadXML(
                c_path.as_ptr(),
                vfs_ptr,
                error.as_mut_ptr(),
                error.len() as i32,
            )
        };
        NonNull::new(raw).map(|ptr| Model { ptr }).ok_or_else(|| {
            // SAFETY: MuJoCo wrote a NUL-terminated message into `error`.
            let message = unsafe { CStr::from_ptr(error.as_ptr()) }
                .to_string_lossy()
                .trim()
                .to_string();
            LoadError::Mujoco {
                path: path.to_path_buf(),
                message,
            }
        })
    }

    pub(crate) fn raw(&self) -> &sys::mjModel {
        // SAFETY: `ptr` is valid for the model's lifetime.
        unsafe { self.ptr.as_ref() }
    }

    pub(crate) fn as_ptr(&self) -> *const sys::mjModel {
        self.ptr.as_ptr()
    }

    /// Index of the named element.
    ///
    /// # Errors
    /// [`LoadError::MissingName`] when the model has no such element.
    pub fn id(&self, kind: ObjKind, name: &str) -> Result<usize, LoadError> {
        let missing = || LoadError::MissingName {
            kind,
            name: name.to_string(),
        };
        let c_name = CString::new(name).map_err(|_| missing())?;
        // SAFETY: the model is valid and `c_name` NUL-terminated.
        let id = unsafe { sys::mj_name2id(self.as_ptr(), kind.raw() as i32, c_name.as_ptr()) };
        usize::try_from(id).map_err(|_| missing())
    }

    /// Name of element `id` of `kind`, if it has one.
    pub fn name(&self, kind: ObjKind, id: usize) -> Option<String> {
        // SAFETY: MuJoCo bounds-checks `id` and returns NULL when unnamed.
        let ptr = unsafe { sys::mj_id2name(self.as_ptr(), kind.raw() as i32, id as i32) };
        (!ptr.is_null()).then(|| crate::c_text(ptr))
    }

    /// Physics timestep in seconds.
    pub fn timestep(&self) -> f64 {
        self.raw().opt.timestep
    }

    /// Gravity vector (m/s²).
    pub fn gravity(&self) -> [f64; 3] {
        self.raw().opt.gravity
    }

    /// Number of generalised coordinates.
    pub fn nq(&self) -> usize {
        self.raw().nq as usize
    }

    /// Number of degrees of freedom.
    pub fn nv(&self) -> usize {
        self.raw().nv as usize
    }

    /// Number of actuators.
    pub fn nu(&self) -> usize {
        self.raw().nu as usize
    }

    /// Number of bodies (the world is body 0).
    pub fn nbody(&self) -> usize {
        self.raw().nbody as usize
    }

    /// Number of joints.
    pub fn njnt(&self) -> usize {
        self.raw().njnt as usize
    }

    /// Number of keyframes.
    pub fn nkey(&self) -> usize {
        self.raw().nkey as usize
    }

    /// Mass of each body (kg).
    pub fn body_mass(&self) -> &[f64] {
        self.slice(self.raw().body_mass, self.nbody())
    }

    /// Parent of each body.
    pub fn body_parent(&self) -> &[i32] {
        self.slice(self.raw().body_parentid, self.nbody())
    }

    /// Body each geom belongs to.
    pub fn geom_body(&self) -> &[i32] {
        self.slice(self.raw().geom_bodyid, self.raw().ngeom as usize)
    }

    /// Address in `qpos` of each joint.
    pub fn jnt_qposadr(&self) -> &[i32] {
        self.slice(self.raw().jnt_qposadr, self.njnt())
    }

    /// Address in `qvel` of each joint.
    pub fn jnt_dofadr(&self) -> &[i32] {
        self.slice(self.raw().jnt_dofadr, self.njnt())
    }

    /// Range `[lo, hi]` of joint `id` (radians for hinges), or `None` when
    /// the joint is not limited.
    pub fn jnt_range(&self, id: usize) -> Option<[f64; 2]> {
        let limited = self.slice(self.raw().jnt_limited, self.njnt())[id] != 0;
        let range = self.slice(self.raw().jnt_range, 2 * self.njnt());
        limited.then(|| [range[2 * id], range[2 * id + 1]])
    }

    /// Joint that actuator `id` drives, or `None` for other transmissions.
    pub fn actuator_joint(&self, id: usize) -> Option<usize> {
        let trntype = self.slice(self.raw().actuator_trntype, self.nu())[id];
        let trnid = self.slice(self.raw().actuator_trnid, 2 * self.nu())[2 * id];
        (trntype == sys::mjTRN_JOINT as i32).then_some(trnid as usize)
    }

    /// Force range `[lo, hi]` of actuator `id`, or `None` when unlimited.
    pub fn actuator_forcerange(&self, id: usize) -> Option<[f64; 2]> {
        let limited = self.slice(self.raw().actuator_forcelimited, self.nu())[id] != 0;
        let range = self.slice(self.raw().actuator_forcerange, 2 * self.nu());
        limited.then(|| [range[2 * id], range[2 * id + 1]])
    }

    /// The first gain parameter and the first three bias parameters of
    /// actuator `id`: for an affine position servo `kp` and `[0, -kp, -kv]`.
    pub fn actuator_gain_bias(&self, id: usize) -> (f64, [f64; 3]) {
        let (ngain, nbias) = (sys::mjNGAIN as usize, sys::mjNBIAS as usize);
        let gain = self.slice(self.raw().actuator_gainprm, ngain * self.nu())[ngain * id];
        let bias = self.slice(self.raw().actuator_biasprm, nbias * self.nu());
        let b = &bias[nbias * id..nbias * id + 3];
        (gain, [b[0], b[1], b[2]])
    }

    /// Address in `sensordata` and dimension of sensor `id`.
    pub fn sensor_slot(&self, id: usize) -> (usize, usize) {
        let n = self.raw().nsensor as usize;
        let adr = self.slice(self.raw().sensor_adr, n)[id] as usize;
        let dim = self.slice(self.raw().sensor_dim, n)[id] as usize;
        (adr, dim)
    }

    /// Site that sensor `id` is attached to, when it is a site sensor.
    pub fn sensor_site(&self, id: usize) -> Option<usize> {
        let n = self.raw().nsensor as usize;
        let objtype = self.slice(self.raw().sensor_objtype, n)[id];
        let objid = self.slice(self.raw().sensor_objid, n)[id];
        (objtype == sys::mjOBJ_SITE as i32).then_some(objid as usize)
    }

    /// Body that site `id` is attached to.
    pub fn site_body(&self, id: usize) -> usize {
        self.slice(self.raw().site_bodyid, self.raw().nsite as usize)[id] as usize
    }

    /// Position of site `id` in its body's frame.
    pub fn site_pos(&self, id: usize) -> [f64; 3] {
        let pos = self.slice(self.raw().site_pos, 3 * self.raw().nsite as usize);
        [pos[3 * id], pos[3 * id + 1], pos[3 * id + 2]]
    }

    /// `qpos` of keyframe `id`.
    pub fn key_qpos(&self, id: usize) -> &[f64] {
        let nq = self.nq();
        &self.slice(self.raw().key_qpos, nq * self.nkey())[nq * id..nq * (id + 1)]
    }

    /// Reference configuration `qpos0`.
    pub fn qpos0(&self) -> &[f64] {
        self.slice(self.raw().qpos0, self.nq())
    }

    /// Sets the mass of body `id`, scaling its inertia with it, then
    /// recomputes the model's derived constants. A body of zero mass gets the
    /// inertia of a uniform cube of side `side_m`.
    pub fn set_body_mass(&mut self, id: usize, mass: f64, side_m: f64) {
        let nbody = self.nbody();
        // SAFETY: `&mut self` gives exclusive access; the arrays have
        // `nbody` and `3 * nbody` entries and `id < nbody` is checked by indexing.
        unsafe {
            let raw = self.ptr.as_mut();
            let masses = std::slice::from_raw_parts_mut(raw.body_mass, nbody);
            let inertia = std::slice::from_raw_parts_mut(raw.body_inertia, 3 * nbody);
            let old = masses[id];
            for axis in 0..3 {
                inertia[3 * id + axis] = if old > 0.0 {
                    inertia[3 * id + axis] * mass / old
                } else {
                    mass * side_m * side_m / 6.0
                };
            }
            masses[id] = mass;
            let data = sys::mj_makeData(raw);
            if !data.is_null() {
                sys::mj_setConst(raw, data);
                sys::mj_deleteData(data);
            }
        }
    }

    /// Multiplies each body's mass and inertia by its factor (`factors`
    /// has one per body, the world first), then recomputes the model's
    /// derived constants once.
    ///
    /// # Panics
    /// `factors` does not have one entry per body (a caller's bug).
    pub fn scale_body_masses(&mut self, factors: &[f64]) {
        let nbody = self.nbody();
        assert_eq!(factors.len(), nbody, "one mass factor per body");
        // SAFETY: `&mut self` gives exclusive access; the arrays have
        // `nbody` and `3 * nbody` entries.
        unsafe {
            let raw = self.ptr.as_mut();
            let masses = std::slice::from_raw_parts_mut(raw.body_mass, nbody);
            let inertia = std::slice::from_raw_parts_mut(raw.body_inertia, 3 * nbody);
            for (body, &factor) in factors.iter().enumerate() {
                masses[body] *= factor;
                inertia[3 * body..3 * body + 3]
                    .iter_mut()
                    .for_each(|i| *i *= factor);
            }
            let data = sys::mj_makeData(raw);
            if !data.is_null() {
                sys::mj_setConst(raw, data);
                sys::mj_deleteData(data);
            }
        }
    }

    /// Every geom's sliding friction (the first of its three coefficients).
    pub fn geom_sliding_friction(&self) -> Vec<f64> {
        let ngeom = self.ngeom();
        let all = self.slice(self.raw().geom_friction, 3 * ngeom);
        all.iter().step_by(3).copied().collect()
    }

    /// Multiplies every geom's sliding friction by `factor`.
    pub fn scale_sliding_friction(&mut self, factor: f64) {
        let ngeom = self.ngeom();
        // SAFETY: `&mut self` gives exclusive access; `geom_friction` has
        // `3 * ngeom` entries.
        let friction =
            unsafe { std::slice::from_raw_parts_mut(self.ptr.as_mut().geom_friction, 3 * ngeom) };
        friction.iter_mut().step_by(3).for_each(|f| *f *= factor);
    }

    /// Number of geoms.
    pub fn ngeom(&self) -> usize {
        self.raw().ngeom as usize
    }

    /// The sizes an `mjData` is allocated by: two models with the same can
    /// share one's data.
    pub(crate) fn data_sizes(&self) -> [i32; 12] {
        let m = self.raw();
        [
            m.nq,
            m.nv,
            m.nu,
            m.na,
            m.nbody,
            m.njnt,
            m.ngeom,
            m.nsite,
            m.nsensordata,
            m.nmocap,
            m.nstack,
            m.nuserdata,
        ]
    }

    fn slice<T>(&self, ptr: *const T, len: usize) -> &[T] {
        if len == 0 || ptr.is_null() {
            return &[];
        }
        // SAFETY: MuJoCo allocates each model array with the length given by
        // the model's sizes, for the model's lifetime.
        unsafe { std::slice::from_raw_parts(ptr, len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WORLD: &str = "<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>";

    #[test]
    fn data_takes_a_copy_of_its_model_and_refuses_another_structure() {
        let load = |xml: &str| {
            std::sync::Arc::new(
                Model::from_xml_str(xml, Path::new("/nonexistent"), "w.xml", &[]).unwrap(),
            )
        };
        let model = load(WORLD);
        let mut data = crate::Data::new(std::sync::Arc::clone(&model)).unwrap();
        let mut copy = Model::clone(&model);
        copy.scale_sliding_friction(0.5);
        assert_eq!(
            copy.geom_sliding_friction(),
            vec![0.5 * model.geom_sliding_friction()[0]]
        );
        data.swap_model(std::sync::Arc::new(copy)).unwrap();
        assert_eq!(
            data.model().geom_sliding_friction()[0],
            0.5 * model.geom_sliding_friction()[0]
        );
        let two =
            load("<mujoco><worldbody><geom size=\"1\"/><geom size=\"2\"/></worldbody></mujoco>");
        assert!(matches!(
            data.swap_model(two),
            Err(crate::SimError::OtherStructure)
        ));
    }

    #[test]
    fn a_file_name_too_long_for_the_virtual_file_system_is_refused() {
        let fits = "a".repeat(sys::mjMAXVFSNAME as usize - 5) + ".xml";
        assert!(Model::from_xml_str(WORLD, Path::new("/nonexistent"), &fits, &[]).is_ok());
        let long = "a".repeat(sys::mjMAXVFSNAME as usize) + ".xml";
        let Err(error) = Model::from_xml_str(WORLD, Path::new("/nonexistent"), &long, &[]) else {
            panic!("a name MuJoCo would cut was taken");
        };
        assert!(
            matches!(error, LoadError::BadName(ref n) if *n == long),
            "{error}"
        );
    }
}
