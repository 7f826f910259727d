//! What the robot's sensors read: the force sensors, raw and filtered as
//! a controller sees them, and the ZMP and support they give.

use super::*;

impl Robot {
    /// The 8 force sensors as the last physics step left them (N), in
    /// [`FORCE_SENSORS`] order.
    pub fn raw_forces(&self) -> [f64; 8] {
        let data = self.data.sensordata();
        self.layout.sensor_adr.map(|adr| data[adr])
    }

    /// The newest sample the force sensors give (N), as the sensor hardware
    /// sends it before any filter: the physics' forces with the
    /// perturbation's gain, offset and noise, as old as its latency.
    pub fn sensed_forces(&self) -> [f64; 8] {
        let len = self.history.len();
        self.history[(self.history_next + self.config.median_window - 1) % len]
    }

    /// The 8 force sensors as a controller reads them: each the median of
    /// its last `median_window` samples (N), in [`FORCE_SENSORS`] order;
    /// with a sensor latency, of the samples that long ago.
    pub fn forces(&self) -> [f64; 8] {
        let mut out = [0.0; 8];
        let mut window = vec![0.0; self.config.median_window];
        let len = self.history.len();
        for (k, value) in out.iter_mut().enumerate() {
            // The ring's oldest samples: the next to be overwritten first.
            for (i, w) in window.iter_mut().enumerate() {
                *w = self.history[(self.history_next + i) % len][k];
            }
            // `median_window`, validated at least 1, samples.
            *value = stats::median(&window).unwrap_or(0.0);
        }
        out
    }

    /// The four filtered forces of one foot.
    pub fn foot_forces(&self, foot: Foot) -> [f64; 4] {
        let f = self.forces();
        let o = foot.sensor_offset();
        [f[o], f[o + 1], f[o + 2], f[o + 3]]
    }

    /// The ZMP of one foot by the paper's eq. (2) from the filtered forces,
    /// or `None` when the foot carries (almost) nothing.
    pub fn zmp(&self, foot: Foot) -> Option<Zmp> {
        zmp_from_forces(self.foot_forces(foot), MIN_FOOT_FORCE_N)
    }

    /// The feet carrying at least `fraction` of the robot's weight.
    pub fn support(&self, fraction: f64) -> Vec<Foot> {
        let weight = self.believed_weight();
        Foot::BOTH
            .into_iter()
            .filter(|&foot| self.foot_forces(foot).iter().sum::<f64>() >= fraction * weight)
            .collect()
    }

    /// The true centre of pressure of one foot, from MuJoCo's contacts of its
    /// four pads with the terrain, in the sole frame of [`Zmp`]; `None` when
    /// the foot carries (almost) nothing. This is what eq. (2) estimates.
    pub fn contact_cop(&self, foot: Foot) -> Option<Zmp> {
        let pads = &self.layout.pad_geoms[foot_index(foot)];
        let site = self.layout.sole_site[foot_index(foot)];
        let (origin, rot) = (self.data.site_xpos(site), self.data.site_xmat(site));
        let (mut sum, mut forward, mut right) = (0.0, 0.0, 0.0);
        for contact in self.data.contacts() {
            if !contact.geoms.iter().any(|g| pads.contains(g)) {
                continue;
            }
            let normal_force = contact.force[0];
            let d = [0, 1, 2].map(|k| contact.pos[k] - origin[k]);
            // Sole frame: column 0 of the site's rotation is the sole's x
            // (forward), column 1 its y (left).
            let x = (0..3).map(|k| rot[3 * k] * d[k]).sum::<f64>();
            let y = (0..3).map(|k| rot[3 * k + 1] * d[k]).sum::<f64>();
            sum += normal_force;
            forward += normal_force * x;
            right -= normal_force * y;
        }
        (sum > MIN_FOOT_FORCE_N).then(|| Zmp {
            forward: forward / sum,
            right: right / sum,
        })
    }

    /// The centre of mass projected on a sole, in that sole's [`Zmp`] frame:
    /// where a static robot's ZMP would be.
    pub fn com_on_sole(&self, foot: Foot) -> Zmp {
        let (origin, rot) = self.sole_frame(foot);
        let d = self.center_of_mass() - origin;
        let axes = rot.matrix();
        Zmp {
            forward: axes.column(0).dot(&d),
            right: -axes.column(1).dot(&d),
        }
    }

    /// Height of the lower sole above the world origin (m).
    pub fn sole_height(&self) -> f64 {
        let [r, l] = self.layout.sole_site.map(|s| self.data.site_xpos(s)[2]);
        r.min(l)
    }
}
