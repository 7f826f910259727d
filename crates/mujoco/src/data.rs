//! Simulation state: stepping, state arrays, poses, contacts.

use crate::{sys, Model};
use std::ops::Deref;
use std::ptr::NonNull;
use std::sync::Arc;

/// Why a simulation step failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// MuJoCo raised a warning: the state is no longer trustworthy (it resets
    /// the state on a bad number rather than stopping).
    #[error("MuJoCo warning at t = {time:.4} s: {what} (info {info})")]
    Warning {
        /// MuJoCo's description of the warning.
        what: &'static str,
        /// MuJoCo's extra information (e.g. the index of the bad number).
        info: i32,
        /// Simulated time when it was raised.
        time: f64,
    },
    /// `mj_makeData` could not allocate.
    #[error("MuJoCo could not allocate its simulation data")]
    OutOfMemory,
    /// A model given to data made for another structure.
    #[error("a model of another structure than the data's (its sizes differ)")]
    OtherStructure,
    /// A keyframe index outside the model's keyframes.
    #[error("keyframe {index} does not exist (the model has {count})")]
    NoSuchKeyframe {
        /// Index asked for.
        index: usize,
        /// Keyframes in the model.
        count: usize,
    },
}

/// The warnings that make a simulation invalid, with their meaning.
const FATAL_WARNINGS: [(u32, &str); 7] = [
    (sys::mjWARN_INERTIA, "(near) singular inertia matrix"),
    (
        sys::mjWARN_CONTACTFULL,
        "too many contacts in the contact list",
    ),
    (sys::mjWARN_CNSTRFULL, "too many constraints"),
    (
        sys::mjWARN_BADQPOS,
        "bad number in qpos (unstable simulation)",
    ),
    (
        sys::mjWARN_BADQVEL,
        "bad number in qvel (unstable simulation)",
    ),
    (
        sys::mjWARN_BADQACC,
        "bad number in qacc (unstable simulation)",
    ),
    (sys::mjWARN_BADCTRL, "bad number in ctrl"),
];

/// One contact of the current state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// The two geoms in contact.
    pub geoms: [usize; 2],
    /// Contact point (world frame, midway between the surfaces).
    pub pos: [f64; 3],
    /// Contact frame, rows: normal (from geom 0 to geom 1), then two tangents.
    pub frame: [f64; 9],
    /// Signed distance (negative: penetration).
    pub dist: f64,
    /// Force and torque in the contact frame, normal force first (`mj_contactForce`).
    pub force: [f64; 6],
}

mod sealed {
    /// Only this crate's handles may hold a model for [`super::Data`].
    pub trait Sealed {}
    impl Sealed for &crate::Model {}
    impl Sealed for std::sync::Arc<crate::Model> {}
}

/// How [`Data`] holds its model: `&Model` or `Arc<Model>`, whose `Deref`
/// (and `Clone`) always yield the very model the data was made for, so safe
/// code cannot pair data with another model's sizes. Sealed: no other type
/// can implement it.
pub trait ModelHandle: Deref<Target = Model> + sealed::Sealed {}

impl ModelHandle for &Model {}
impl ModelHandle for Arc<Model> {}

/// Simulation data for one model; one per thread.
pub struct Data<M: ModelHandle> {
    ptr: NonNull<sys::mjData>,
    model: M,
}

// SAFETY: an `mjData` has no thread affinity; it is only touched through
// `&self`/`&mut self`, so moving it to another thread is sound. It is not
// `Sync`: MuJoCo functions write scratch memory inside it.
unsafe impl<M: ModelHandle + Send> Send for Data<M> {}

impl<M: ModelHandle> Drop for Data<M> {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from `mj_makeData` and is freed exactly once.
        unsafe { sys::mj_deleteData(self.ptr.as_ptr()) }
    }
}

impl<M: ModelHandle + Clone> Clone for Data<M> {
    fn clone(&self) -> Self {
        // SAFETY: both data belong to the same model; `mj_copyData` with a
        // NULL destination allocates a new copy, or returns NULL when out of memory.
        let raw = unsafe {
            sys::mj_copyData(std::ptr::null_mut(), self.model.as_ptr(), self.ptr.as_ptr())
        };
        let ptr = NonNull::new(raw).unwrap_or_else(|| {
            std::alloc::handle_alloc_error(std::alloc::Layout::new::<sys::mjData>())
        });
        Data {
            ptr,
            model: self.model.clone(),
        }
    }
}

impl Data<Arc<Model>> {
    /// Simulates from now on, the state kept, with `model`: a copy of this
    /// data's model ([`Model::clone`]) with other parameters.
    ///
    /// # Errors
    /// [`SimError::OtherStructure`] for a model whose sizes differ, which
    /// this data's memory does not fit.
    pub fn swap_model(&mut self, model: Arc<Model>) -> Result<(), SimError> {
        if model.data_sizes() != self.model.data_sizes() {
            return Err(SimError::OtherStructure);
        }
        self.model = model;
        Ok(())
    }
}

impl<M: ModelHandle> Data<M> {
    /// Fresh data at the model's reference configuration, with `mj_forward` run.
    ///
    /// # Errors
    /// [`SimError::OutOfMemory`] when MuJoCo cannot allocate.
    pub fn new(model: M) -> Result<Self, SimError> {
        // SAFETY: the model is valid for as long as `model` lives, which the
        // returned value holds.
        let raw = unsafe { sys::mj_makeData(model.as_ptr()) };
        let ptr = NonNull::new(raw).ok_or(SimError::OutOfMemory)?;
        let mut data = Data { ptr, model };
        data.forward();
        Ok(data)
    }

    /// The model this data simulates.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The handle through which this data holds its model.
    pub fn model_handle(&self) -> &M {
        &self.model
    }

    /// The raw pointer, for MuJoCo functions that take a non-const
    /// `mjData*` but only read the state (the visualiser).
    pub(crate) fn as_mut_ptr(&self) -> *mut sys::mjData {
        self.ptr.as_ptr()
    }

    fn raw(&self) -> &sys::mjData {
        // SAFETY: `ptr` is valid for our lifetime.
        unsafe { self.ptr.as_ref() }
    }

    /// Resets to the reference configuration and runs `mj_forward`.
    pub fn reset(&mut self) {
        // SAFETY: data and model are valid and belong together.
        unsafe { sys::mj_resetData(self.model.as_ptr(), self.ptr.as_ptr()) };
        self.forward();
    }

    /// Resets to keyframe `index` and runs `mj_forward`.
    ///
    /// # Errors
    /// [`SimError::NoSuchKeyframe`] for an index outside the model's keyframes.
    pub fn reset_keyframe(&mut self, index: usize) -> Result<(), SimError> {
        let count = self.model.nkey();
        if index >= count {
            return Err(SimError::NoSuchKeyframe { index, count });
        }
        // SAFETY: `index` is a valid keyframe of this model.
        unsafe { sys::mj_resetDataKeyframe(self.model.as_ptr(), self.ptr.as_ptr(), index as i32) };
        self.forward();
        Ok(())
    }

    /// Recomputes positions, contacts, forces and sensors for the current state.
    pub fn forward(&mut self) {
        // SAFETY: data and model are valid and belong together.
        unsafe { sys::mj_forward(self.model.as_ptr(), self.ptr.as_ptr()) };
    }

    /// Advances one timestep.
    ///
    /// # Errors
    /// [`SimError::Warning`] when MuJoCo flagged the step (an unstable
    /// simulation, a full contact buffer, ...). The warning counters are
    /// cleared, so the next step reports only new warnings.
    pub fn step(&mut self) -> Result<(), SimError> {
        // SAFETY: data and model are valid and belong together.
        unsafe { sys::mj_step(self.model.as_ptr(), self.ptr.as_ptr()) };
        self.take_warning()
    }

    fn take_warning(&mut self) -> Result<(), SimError> {
        let time = self.time();
        // SAFETY: exclusive access through `&mut self`.
        let warnings = unsafe { &mut self.ptr.as_mut().warning };
        for (index, what) in FATAL_WARNINGS {
            let stat = &mut warnings[index as usize];
            if stat.number > 0 {
                let info = stat.lastinfo;
                for stat in warnings.iter_mut() {
                    stat.number = 0;
                }
                return Err(SimError::Warning { what, info, time });
            }
        }
        Ok(())
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.raw().time
    }

    /// Generalised positions.
    pub fn qpos(&self) -> &[f64] {
        self.slice(self.raw().qpos, self.model.nq())
    }

    /// Generalised positions, writable (call [`Data::forward`] after editing
    /// if derived quantities are read before the next step).
    pub fn qpos_mut(&mut self) -> &mut [f64] {
        let n = self.model.nq();
        self.slice_mut(self.raw().qpos, n)
    }

    /// Generalised velocities.
    pub fn qvel(&self) -> &[f64] {
        self.slice(self.raw().qvel, self.model.nv())
    }

    /// Generalised velocities, writable.
    pub fn qvel_mut(&mut self) -> &mut [f64] {
        let n = self.model.nv();
        self.slice_mut(self.raw().qvel, n)
    }

    /// Actuator controls.
    pub fn ctrl(&self) -> &[f64] {
        self.slice(self.raw().ctrl, self.model.nu())
    }

    /// Actuator controls, writable.
    pub fn ctrl_mut(&mut self) -> &mut [f64] {
        let n = self.model.nu();
        self.slice_mut(self.raw().ctrl, n)
    }

    /// The force and torque applied to each body at its centre of mass,
    /// six numbers a body (force, then torque, world frame), writable.
    /// [`Data::reset`] zeroes them.
    pub fn xfrc_applied_mut(&mut self) -> &mut [f64] {
        let n = 6 * self.model.nbody();
        self.slice_mut(self.raw().xfrc_applied, n)
    }

    /// Actuator forces of the last step.
    pub fn actuator_force(&self) -> &[f64] {
        self.slice(self.raw().actuator_force, self.model.nu())
    }

    /// All sensor readings, laid out by [`Model::sensor_slot`].
    pub fn sensordata(&self) -> &[f64] {
        self.slice(self.raw().sensordata, self.model.raw().nsensordata as usize)
    }

    /// World position of body `id`.
    pub fn xpos(&self, id: usize) -> [f64; 3] {
        self.vec3(self.raw().xpos, self.model.nbody(), id)
    }

    /// World rotation matrix (row-major) of body `id`.
    pub fn xmat(&self, id: usize) -> [f64; 9] {
        self.mat3(self.raw().xmat, self.model.nbody(), id)
    }

    /// Centre of mass of the subtree rooted at body `id` (world frame).
    pub fn subtree_com(&self, id: usize) -> [f64; 3] {
        self.vec3(self.raw().subtree_com, self.model.nbody(), id)
    }

    /// World position of joint `id`'s anchor.
    pub fn xanchor(&self, id: usize) -> [f64; 3] {
        self.vec3(self.raw().xanchor, self.model.njnt(), id)
    }

    /// World position of site `id`.
    pub fn site_xpos(&self, id: usize) -> [f64; 3] {
        self.vec3(self.raw().site_xpos, self.model.raw().nsite as usize, id)
    }

    /// World rotation matrix (row-major) of site `id`.
    pub fn site_xmat(&self, id: usize) -> [f64; 9] {
        self.mat3(self.raw().site_xmat, self.model.raw().nsite as usize, id)
    }

    /// Number of contacts in the current state.
    pub fn contact_count(&self) -> usize {
        self.raw().ncon as usize
    }

    /// Contact `index` of the current state with its force.
    ///
    /// # Panics
    /// When `index >= contact_count()`.
    pub fn contact(&self, index: usize) -> Contact {
        let contacts = self.slice(self.raw().contact, self.contact_count());
        let c = &contacts[index];
        let mut force = [0.0; 6];
        // SAFETY: `index` is a valid contact (checked by the indexing above)
        // and `force` has the 6 entries MuJoCo writes.
        unsafe {
            sys::mj_contactForce(
                self.model.as_ptr(),
                self.ptr.as_ptr(),
                index as i32,
                force.as_mut_ptr(),
            )
        };
        Contact {
            geoms: [c.geom1 as usize, c.geom2 as usize],
            pos: c.pos,
            frame: c.frame,
            dist: c.dist,
            force,
        }
    }

    /// Every contact of the current state.
    pub fn contacts(&self) -> impl Iterator<Item = Contact> + '_ {
        (0..self.contact_count()).map(|i| self.contact(i))
    }

    fn vec3(&self, ptr: *const f64, count: usize, id: usize) -> [f64; 3] {
        let v = &self.slice(ptr, 3 * count)[3 * id..3 * id + 3];
        [v[0], v[1], v[2]]
    }

    fn mat3(&self, ptr: *const f64, count: usize, id: usize) -> [f64; 9] {
        let mut m = [0.0; 9];
        m.copy_from_slice(&self.slice(ptr, 9 * count)[9 * id..9 * id + 9]);
        m
    }

    fn slice<T>(&self, ptr: *const T, len: usize) -> &[T] {
        if len == 0 || ptr.is_null() {
            return &[];
        }
        // SAFETY: MuJoCo allocates each data array with the length given by
        // the model's sizes, for the data's lifetime.
        unsafe { std::slice::from_raw_parts(ptr, len) }
    }

    fn slice_mut<T>(&mut self, ptr: *mut T, len: usize) -> &mut [T] {
        if len == 0 || ptr.is_null() {
            return &mut [];
        }
        // SAFETY: as `slice`, and `&mut self` makes the borrow exclusive.
        unsafe { std::slice::from_raw_parts_mut(ptr, len) }
    }
}
