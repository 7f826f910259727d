//! [`Marker`]s: extra visual geoms the caller adds to a scene, their
//! [`Shape`]s and their checks.

use crate::sys;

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
    pub(super) fn raw(&self) -> (i32, [f64; 3]) {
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
    /// Orientation, a row-major rotation matrix like
    /// [`Data::xmat`](crate::Data::xmat).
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

    /// Why the marker cannot be drawn, if it cannot.
    pub(super) fn check(&self) -> Result<(), String> {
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
