//! [`Camera`]: where a frame is seen from, checked and turned into MuJoCo's
//! `mjvCamera`.

use super::RenderError;
use crate::{sys, Data, ModelHandle};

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

    /// MuJoCo's camera for this one over `data`, or why the settings are
    /// out of range.
    pub(super) fn raw<M: ModelHandle>(
        &self,
        data: &Data<M>,
    ) -> Result<sys::mjvCamera, RenderError> {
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
