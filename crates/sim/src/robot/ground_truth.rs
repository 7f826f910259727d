//! What only the simulation knows: where the robot and its centre of
//! mass are, the seesaw's tilt, the finish line and the fall test.

use super::*;

impl Robot {
    /// World position of the torso (its origin, at hip height).
    pub fn torso_position(&self) -> Point3<f64> {
        self.data.xpos(self.layout.torso).into()
    }

    /// The robot's centre of mass (world frame).
    pub fn center_of_mass(&self) -> Point3<f64> {
        self.data.subtree_com(self.layout.torso).into()
    }

    /// The torso's heading about the vertical (degrees, counter-clockwise
    /// seen from above, 0 with its forward axis along +x, the walking
    /// direction): the direction of that axis in the horizontal plane.
    pub fn torso_heading_deg(&self) -> f64 {
        let r = self.data.xmat(self.layout.torso);
        r[3].atan2(r[0]).to_degrees()
    }

    /// Cosine of the torso's tilt from the vertical (1 upright).
    pub fn torso_uprightness(&self) -> f64 {
        self.data.xmat(self.layout.torso)[8]
    }

    /// Tilt of the seesaw board (degrees), or `None` without a `seesaw` joint.
    pub fn seesaw_tilt_deg(&self) -> Option<f64> {
        self.layout
            .seesaw_qpos
            .map(|adr| self.data.qpos()[adr].to_degrees())
    }

    /// Where the seesaw board's hinge lies along x, the walking direction
    /// (m, world frame), or `None` without a `seesaw` joint.
    pub fn seesaw_pivot_x(&self) -> Option<f64> {
        self.layout.seesaw_joint.map(|j| self.data.xanchor(j)[0])
    }

    /// Whether the torso has passed the scene's `finish` site along x, the
    /// walking direction (never in a scene without one): a walk ends there,
    /// before the terrain does.
    pub fn past_finish(&self) -> bool {
        self.layout
            .finish_site
            .is_some_and(|s| self.torso_position()[0] > self.data.site_xpos(s)[0])
    }

    /// The fall test: the robot has fallen when its torso tilts more than
    /// 45 degrees from the vertical, when the torso origin (at hip height)
    /// drops below 60% of its standing height above the start, or when any
    /// robot part other than the foot pads touches the terrain.
    pub fn fallen(&self) -> bool {
        if self.torso_uprightness() < std::f64::consts::FRAC_1_SQRT_2 {
            return true;
        }
        let height = self.torso_position()[2] - self.start_position()[2];
        if height < 0.6 * self.start_height {
            return true;
        }
        let pads = &self.layout.pad_geoms;
        let is_pad = |g: usize| pads.iter().any(|foot| foot.contains(&g));
        self.data.contacts().any(|c| {
            let [a, b] = c.geoms;
            let robot_part = |g: usize| self.layout.robot_geoms[g] && !is_pad(g);
            (robot_part(a) && !self.layout.robot_geoms[b])
                || (robot_part(b) && !self.layout.robot_geoms[a])
        })
    }
}
