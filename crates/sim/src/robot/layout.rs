//! The model indices the robot needs, resolved once per model by name.

use super::*;

/// Model indices the robot needs, resolved once per model.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    pub(super) actuators: [usize; 18],
    /// Each servo's `kv / kp` (s): how far ahead of the commanded position
    /// its target is set, per rad/s the command moves, so that the servo's
    /// damping does not hold back a commanded motion.
    pub(super) servo_lead_s: [f64; 18],
    pub(super) joint_qpos: [usize; 18],
    pub(super) joint_range: [[f64; 2]; 18],
    pub(super) sensor_adr: [usize; 8],
    pub(super) sensor_site: [usize; 8],
    pub(super) sole_site: [usize; 2],
    pub(super) pad_geoms: [[usize; 4]; 2],
    pub(super) robot_geoms: Vec<bool>,
    pub(super) torso: usize,
    pub(super) root_qpos: usize,
    pub(super) start_site: Option<usize>,
    pub(super) finish_site: Option<usize>,
    pub(super) seesaw_joint: Option<usize>,
    pub(super) seesaw_qpos: Option<usize>,
    /// The bodies of the robot's subtree, the payload among them.
    pub(super) robot_bodies: Vec<usize>,
    /// The payload's body on the torso's back, if the model has one.
    pub(super) payload: Option<usize>,
}

impl Layout {
    pub(super) fn resolve(model: &Model) -> Result<Layout, RobotError> {
        let mut layout = Layout {
            actuators: [0; 18],
            servo_lead_s: [0.0; 18],
            joint_qpos: [0; 18],
            joint_range: [[0.0; 2]; 18],
            sensor_adr: [0; 8],
            sensor_site: [0; 8],
            sole_site: [0; 2],
            pad_geoms: [[0; 4]; 2],
            robot_geoms: Vec::new(),
            torso: model.id(ObjKind::Body, "torso")?,
            root_qpos: 0,
            start_site: model.id(ObjKind::Site, "start").ok(),
            finish_site: model.id(ObjKind::Site, "finish").ok(),
            seesaw_joint: model.id(ObjKind::Joint, "seesaw").ok(),
            seesaw_qpos: None,
            robot_bodies: Vec::new(),
            payload: model.id(ObjKind::Body, "payload").ok(),
        };
        for (i, name) in JOINTS.iter().enumerate() {
            let joint = model.id(ObjKind::Joint, name)?;
            let actuator = model.id(ObjKind::Actuator, name)?;
            if model.actuator_joint(actuator) != Some(joint) {
                return Err(RobotError::Scene(format!(
                    "actuator `{name}` does not drive joint `{name}`"
                )));
            }
            layout.actuators[i] = actuator;
            let (kp, bias) = model.actuator_gain_bias(actuator);
            layout.servo_lead_s[i] = if kp > 0.0 { -bias[2] / kp } else { 0.0 };
            layout.joint_qpos[i] = model.jnt_qposadr()[joint] as usize;
            layout.joint_range[i] = model
                .jnt_range(joint)
                .unwrap_or([-std::f64::consts::PI, std::f64::consts::PI]);
        }
        for (i, name) in FORCE_SENSORS.iter().enumerate() {
            let sensor = model.id(ObjKind::Sensor, name)?;
            layout.sensor_adr[i] = model.sensor_slot(sensor).0;
            layout.sensor_site[i] = model.sensor_site(sensor).ok_or_else(|| {
                RobotError::Scene(format!("force sensor `{name}` is not attached to a site"))
            })?;
            layout.pad_geoms[i / 4][i % 4] = model.id(ObjKind::Geom, name)?;
        }
        for foot in Foot::BOTH {
            layout.sole_site[foot_index(foot)] =
                model.id(ObjKind::Site, &format!("{}_sole", foot.prefix()))?;
        }
        let root = model.id(ObjKind::Joint, "root")?;
        layout.root_qpos = model.jnt_qposadr()[root] as usize;
        layout.seesaw_qpos = layout.seesaw_joint.map(|j| model.jnt_qposadr()[j] as usize);
        // The robot is the torso's subtree.
        let parents = model.body_parent();
        let in_robot = |mut body: usize| loop {
            if body == layout.torso {
                return true;
            }
            if body == 0 {
                return false;
            }
            body = parents[body] as usize;
        };
        layout.robot_geoms = model
            .geom_body()
            .iter()
            .map(|&b| in_robot(b as usize))
            .collect();
        layout.robot_bodies = (0..model.nbody()).filter(|&b| in_robot(b)).collect();
        Ok(layout)
    }
}

pub(super) fn foot_index(foot: Foot) -> usize {
    match foot {
        Foot::Right => 0,
        Foot::Left => 1,
    }
}
