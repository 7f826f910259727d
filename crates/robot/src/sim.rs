//! One simulated robot: servos, sensors, ZMP, fall test, stepping.

use crate::posture::{Posture, HOME, JOINTS};
use crate::{
    stats, zmp_from_forces, Foot, ModelFiles, Terrain, Zmp, FORCE_SENSORS, MIN_FOOT_FORCE_N,
};
use mujoco::{Data, LoadError, Model, ObjKind, SimError};
use nalgebra::{Matrix3, Point3, Quaternion, Rotation3, UnitQuaternion};
use std::sync::Arc;

/// Why the robot could not be built or simulated.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The scene could not be loaded, or lacks a name the robot needs.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The simulation became invalid.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A scene that cannot be built (unknown file, bad slope).
    #[error("{0}")]
    Scene(String),
    /// A setting out of its range.
    #[error("{field} = {value}: {expected}")]
    Setting {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

/// Settings of the simulated robot.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Time between two decisions of a controller (s). Long enough for the
    /// servos to reach an action's posture and for most of the sway to die
    /// before the ZMP is read, so that the ZMP label is (nearly) the state:
    /// at 0.1 s the reading is dominated by the motion's reaction and
    /// one-leg balance is not learned; at 0.2 s it is learned, but some
    /// seeds still fall often after 1000 episodes; 0.3 s (38 physics steps)
    /// learns reliably (measured in issue 3).
    pub control_interval_s: f64,
    /// Servo speed limit (rad/s): 59 rpm, the AX-12A's no-load speed. No
    /// commanded position moves faster.
    pub servo_max_speed_rad_s: f64,
    /// The moving speed the controller asks of the servos (rad/s, at most
    /// the limit), as the paper's controller sends a velocity with each
    /// position. The servos' damping already smooths each move, so the
    /// default is the limit.
    pub moving_speed_rad_s: f64,
    /// Samples in the median filter of each force sensor (the paper's 8).
    pub median_window: usize,
    /// Mass carried on the torso's back (kg): the paper's item is 0.2.
    pub payload_kg: f64,
}

/// The AX-12A's no-load speed, 59 rpm (rad/s).
const MAX_SPEED_RAD_S: f64 = 59.0 * std::f64::consts::TAU / 60.0;

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            control_interval_s: bioloid::DEFAULT_CONTROL_INTERVAL_S,
            servo_max_speed_rad_s: MAX_SPEED_RAD_S,
            moving_speed_rad_s: MAX_SPEED_RAD_S,
            median_window: 8,
            payload_kg: 0.0,
        }
    }
}

impl RobotConfig {
    /// Checks every setting.
    ///
    /// # Errors
    /// [`RobotError::Setting`] naming the first bad one.
    pub fn validate(&self) -> Result<(), RobotError> {
        let bad = |field, value, expected| {
            Err(RobotError::Setting {
                field,
                value,
                expected,
            })
        };
        if !(self.control_interval_s > 0.0 && self.control_interval_s <= 10.0) {
            return bad(
                "control_interval_s",
                self.control_interval_s,
                "expected a time in (0, 10] s",
            );
        }
        if !(self.servo_max_speed_rad_s > 0.0 && self.servo_max_speed_rad_s.is_finite()) {
            return bad(
                "servo_max_speed_rad_s",
                self.servo_max_speed_rad_s,
                "expected a positive speed",
            );
        }
        if !(self.moving_speed_rad_s > 0.0 && self.moving_speed_rad_s <= self.servo_max_speed_rad_s)
        {
            return bad(
                "moving_speed_rad_s",
                self.moving_speed_rad_s,
                "expected a speed in (0, servo_max_speed_rad_s]",
            );
        }
        if self.median_window == 0 || self.median_window > 1000 {
            return bad(
                "median_window",
                self.median_window as f64,
                "expected 1 to 1000 samples",
            );
        }
        if !(self.payload_kg >= 0.0 && self.payload_kg <= 2.0) {
            return bad(
                "payload_kg",
                self.payload_kg,
                "expected a mass in [0, 2] kg",
            );
        }
        Ok(())
    }
}

/// Model indices the robot needs, resolved once per model.
#[derive(Clone, Debug)]
struct Layout {
    actuators: [usize; 18],
    /// Each servo's `kv / kp` (s): how far ahead of the commanded position
    /// its target is set, per rad/s the command moves, so that the servo's
    /// damping does not hold back a commanded motion.
    servo_lead_s: [f64; 18],
    joint_qpos: [usize; 18],
    joint_range: [[f64; 2]; 18],
    sensor_adr: [usize; 8],
    sensor_site: [usize; 8],
    sole_site: [usize; 2],
    pad_geoms: [[usize; 4]; 2],
    robot_geoms: Vec<bool>,
    torso: usize,
    root_qpos: usize,
    start_site: Option<usize>,
    finish_site: Option<usize>,
    seesaw_joint: Option<usize>,
    seesaw_qpos: Option<usize>,
    mass: f64,
}

impl Layout {
    fn resolve(model: &Model) -> Result<Layout, RobotError> {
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
            mass: 0.0,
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
        layout.mass = (0..model.nbody())
            .filter(|&b| in_robot(b))
            .map(|b| model.body_mass()[b])
            .sum();
        Ok(layout)
    }
}

fn foot_index(foot: Foot) -> usize {
    match foot {
        Foot::Right => 0,
        Foot::Left => 1,
    }
}

/// One simulated Bioloid in its scene.
///
/// Stepping is at the physics timestep ([`Robot::step_physics`]) or at the
/// control interval ([`Robot::step_control`]). Each physics step moves every
/// servo's commanded position toward its goal by at most `speed x timestep`
/// (the AX-12A's speed limit), then records the 8 force sensors; the forces
/// a controller reads are the median of the last `median_window` samples.
#[derive(Clone)]
pub struct Robot {
    data: Data<Arc<Model>>,
    layout: Arc<Layout>,
    config: RobotConfig,
    goal: Posture,
    command: Posture,
    /// How fast each commanded position moved in the last step (rad/s).
    command_rate: Posture,
    history: Vec<[f64; 8]>,
    history_next: usize,
    start_height: f64,
    trace: Option<Trace>,
}

/// One recorded instant of a simulation: enough to draw it again.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Simulated time (s).
    pub time: f64,
    /// Joint positions (MuJoCo's `qpos`).
    pub qpos: Vec<f64>,
    /// The filtered force sensors, as [`Robot::forces`] gave them (N).
    pub forces: [f64; 8],
}

/// Snapshots taken every `every` physics steps.
#[derive(Clone, Debug)]
struct Trace {
    every: usize,
    steps: usize,
    snapshots: Vec<Snapshot>,
}

impl Robot {
    /// Loads a terrain's scene with the robot in it, with the payload of `config`.
    ///
    /// # Errors
    /// A bad setting, an unreadable or malformed scene, or a scene without
    /// a joint, actuator, sensor or site the robot needs, named.
    pub fn load_model(
        files: &ModelFiles,
        terrain: &Terrain,
        config: &RobotConfig,
    ) -> Result<Arc<Model>, RobotError> {
        config.validate()?;
        let (xml, name, dir) = files.scene(terrain).map_err(RobotError::Scene)?;
        // A user's scene directory may hold its own copy of the robot: files
        // on disk win over the embedded ones.
        let extra: Vec<(&str, &[u8])> = files
            .iter()
            .filter(|(file, _)| !dir.join(file).exists() || dir == std::path::Path::new("."))
            .filter(|(file, _)| *file != name)
            .map(|(file, text)| (file, text.as_bytes()))
            .collect();
        let mut model = Model::from_xml_str(&xml, &dir, &name, &extra)?;
        if config.payload_kg > 0.0 {
            let payload = model.id(ObjKind::Body, "payload")?;
            model.set_body_mass(payload, config.payload_kg, 0.05);
        }
        Layout::resolve(&model)?;
        Ok(Arc::new(model))
    }

    /// A robot in `model` (from [`Robot::load_model`]), reset to home.
    ///
    /// # Errors
    /// A name the robot needs is missing, or the first steps fail.
    pub fn new(model: Arc<Model>, config: RobotConfig) -> Result<Robot, RobotError> {
        config.validate()?;
        let layout = Arc::new(Layout::resolve(&model)?);
        let data = Data::new(model)?;
        let mut robot = Robot {
            data,
            layout,
            history: vec![[0.0; 8]; config.median_window],
            config,
            goal: HOME,
            command: HOME,
            command_rate: [0.0; 18],
            history_next: 0,
            start_height: 0.0,
            trace: None,
        };
        robot.reset()?;
        Ok(robot)
    }

    /// Loads the scene and builds the robot in one call.
    ///
    /// # Errors
    /// As [`Robot::load_model`] and [`Robot::new`].
    pub fn load(
        files: &ModelFiles,
        terrain: &Terrain,
        config: RobotConfig,
    ) -> Result<Robot, RobotError> {
        let model = Robot::load_model(files, terrain, &config)?;
        Robot::new(model, config)
    }

    /// Puts the robot in the home posture, standing at the scene's `start`
    /// site (the world origin if there is none), at rest.
    ///
    /// # Errors
    /// As [`Robot::reset_to`].
    pub fn reset(&mut self) -> Result<(), RobotError> {
        self.reset_to(&HOME, None)
    }

    /// Puts the robot at rest in `posture` (servos holding it) on the start
    /// site: with `stance` given, that foot's sole lies on the start site
    /// (centred, toe along the site's x); otherwise both soles' midpoint does
    /// and the torso is upright. The sensor history is refilled with the
    /// forces of this first instant.
    ///
    /// # Errors
    /// None today; kept fallible for scenes that need settling.
    pub fn reset_to(&mut self, posture: &Posture, stance: Option<Foot>) -> Result<(), RobotError> {
        self.data.reset();
        let posture = self.clamped(posture);
        self.place_at_start(&posture, stance);
        self.goal = posture;
        self.command = posture;
        self.command_rate = [0.0; 18];
        self.write_ctrl();
        self.data.forward();
        self.start_height = self.torso_position()[2] - self.start_position()[2];
        self.fill_history();
        Ok(())
    }

    fn clamped(&self, posture: &Posture) -> Posture {
        let mut out = *posture;
        for (value, [lo, hi]) in out.iter_mut().zip(self.layout.joint_range) {
            *value = value.clamp(lo, hi);
        }
        out
    }

    /// The world position of the start site.
    fn start_position(&self) -> Point3<f64> {
        self.layout
            .start_site
            .map_or(Point3::origin(), |s| self.data.site_xpos(s).into())
    }

    /// Sets the joints to `posture` and the root so that the sole(s) rest on
    /// the start site's plane (see [`Robot::reset_to`]).
    fn place_at_start(&mut self, posture: &Posture, stance: Option<Foot>) {
        let layout = Arc::clone(&self.layout);
        let q = self.data.qpos_mut();
        for (i, &adr) in layout.joint_qpos.iter().enumerate() {
            q[adr] = posture[i];
        }
        let root = layout.root_qpos;
        q[root..root + 7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        self.data.forward();
        // Where the reference point and its frame are with the root at the
        // origin, unrotated.
        let site_pose = |site: usize| site_pose(&self.data, site);
        let (anchor, anchor_rot) = match stance {
            Some(foot) => site_pose(layout.sole_site[foot_index(foot)]),
            None => {
                let [r, l] = layout
                    .sole_site
                    .map(|s| Point3::from(self.data.site_xpos(s)));
                (nalgebra::center(&r, &l), Rotation3::identity())
            }
        };
        let (start, start_rot) = layout
            .start_site
            .map_or((Point3::origin(), Rotation3::identity()), site_pose);
        // The root rotation that puts the anchor frame on the start frame,
        // and the root position that puts the anchor on the start, lifted
        // 0.1 mm along the start's normal so nothing starts in penetration.
        let rot = start_rot * anchor_rot.inverse();
        let lifted = start + 1e-4 * start_rot.matrix().column(2);
        let position = lifted - rot * anchor.coords;
        let quat = quaternion_of(&rot);
        let q = self.data.qpos_mut();
        q[root..root + 3].copy_from_slice(position.coords.as_slice());
        q[root + 3..root + 7].copy_from_slice(&[quat.w, quat.i, quat.j, quat.k]);
        self.data.qvel_mut().iter_mut().for_each(|v| *v = 0.0);
        self.data.forward();
    }

    fn fill_history(&mut self) {
        let now = self.raw_forces();
        self.history.iter_mut().for_each(|h| *h = now);
        self.history_next = 0;
    }

    fn write_ctrl(&mut self) {
        let layout = Arc::clone(&self.layout);
        let (command, rate) = (self.command, self.command_rate);
        let ctrl = self.data.ctrl_mut();
        for (i, &a) in layout.actuators.iter().enumerate() {
            ctrl[a] = command[i] + layout.servo_lead_s[i] * rate[i];
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        self.data.model()
    }

    /// The shared model, for building more robots in it (one per thread).
    pub fn shared_model(&self) -> Arc<Model> {
        Arc::clone(self.data.model_handle())
    }

    /// The simulation state, read-only (for rendering or inspection).
    pub fn data(&self) -> &Data<Arc<Model>> {
        &self.data
    }

    /// World pose of a sole's frame (the `r_sole`/`l_sole` site, on the pads'
    /// contact plane, centred): its origin and row-major rotation, whose
    /// columns are the sole's x (toward the toe), y (left) and z (up). A
    /// [`Zmp`] `(forward, right)` of that foot lies at
    /// `origin + forward * x - right * y`.
    pub fn sole_frame(&self, foot: Foot) -> (Point3<f64>, Rotation3<f64>) {
        let site = self.layout.sole_site[foot_index(foot)];
        site_pose(&self.data, site)
    }

    /// Index of the torso body, the root of the robot's subtree (a tracking
    /// camera on it follows the robot's centre of mass).
    pub fn torso_body(&self) -> usize {
        self.layout.torso
    }

    /// The settings.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// Physics timestep (s).
    pub fn timestep(&self) -> f64 {
        self.model().timestep()
    }

    /// Physics steps per control interval (at least one).
    pub fn steps_per_control(&self) -> usize {
        ((self.config.control_interval_s / self.timestep()).round() as usize).max(1)
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Total mass of the robot, payload included (kg).
    pub fn mass(&self) -> f64 {
        self.layout.mass
    }

    /// The robot's weight (N).
    pub fn weight(&self) -> f64 {
        let g = self.model().gravity();
        self.mass() * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
    }

    /// Range `[lo, hi]` of each joint (rad), in servo-ID order.
    pub fn joint_ranges(&self) -> [[f64; 2]; 18] {
        self.layout.joint_range
    }

    /// The goal posture the servos are moving to.
    pub fn goal(&self) -> &Posture {
        &self.goal
    }

    /// Sets the servos' goal, clamped to each joint's range; the servos get
    /// there at their speed limit over the next steps.
    pub fn set_goal(&mut self, posture: &Posture) {
        for (i, (goal, &target)) in self.goal.iter_mut().zip(posture).enumerate() {
            let [lo, hi] = self.layout.joint_range[i];
            *goal = target.clamp(lo, hi);
        }
    }

    /// True when every servo's commanded position has reached its goal.
    pub fn servos_arrived(&self) -> bool {
        self.command == self.goal
    }

    /// The measured joint angles, in servo-ID order.
    pub fn joint_angles(&self) -> Posture {
        let q = self.data.qpos();
        self.layout.joint_qpos.map(|adr| q[adr])
    }

    /// One physics step: servos slew toward their goals at the speed limit,
    /// MuJoCo steps, and the force sensors are sampled.
    ///
    /// # Errors
    /// The simulation became invalid (MuJoCo warned).
    pub fn step_physics(&mut self) -> Result<(), RobotError> {
        let speed = self
            .config
            .moving_speed_rad_s
            .min(self.config.servo_max_speed_rad_s);
        let max_move = speed * self.timestep();
        let dt = self.timestep();
        for ((command, rate), goal) in self
            .command
            .iter_mut()
            .zip(&mut self.command_rate)
            .zip(&self.goal)
        {
            let step = (goal - *command).clamp(-max_move, max_move);
            *command += step;
            *rate = step / dt;
        }
        self.write_ctrl();
        self.data.step()?;
        let now = self.raw_forces();
        self.history[self.history_next] = now;
        self.history_next = (self.history_next + 1) % self.history.len();
        let due = self.trace.as_mut().is_some_and(|trace| {
            trace.steps += 1;
            trace.steps % trace.every == 0
        });
        if due {
            let snapshot = Snapshot {
                time: self.data.time(),
                qpos: self.data.qpos().to_vec(),
                forces: self.forces(),
            };
            if let Some(trace) = &mut self.trace {
                trace.snapshots.push(snapshot);
            }
        }
        Ok(())
    }

    /// Physics steps for one control interval.
    ///
    /// # Errors
    /// As [`Robot::step_physics`].
    pub fn step_control(&mut self) -> Result<(), RobotError> {
        for _ in 0..self.steps_per_control() {
            self.step_physics()?;
        }
        Ok(())
    }

    /// One bare `mj_step`, with no servo model and no sensor reads: the
    /// reference loop of `biped bench`.
    ///
    /// # Errors
    /// As [`Robot::step_physics`].
    pub fn step_engine_only(&mut self) -> Result<(), RobotError> {
        Ok(self.data.step()?)
    }

    /// The 8 force sensors as the last physics step left them (N), in
    /// [`FORCE_SENSORS`] order.
    pub fn raw_forces(&self) -> [f64; 8] {
        let data = self.data.sensordata();
        self.layout.sensor_adr.map(|adr| data[adr])
    }

    /// The 8 force sensors as a controller reads them: each the median of
    /// its last `median_window` samples (N), in [`FORCE_SENSORS`] order.
    pub fn forces(&self) -> [f64; 8] {
        let mut out = [0.0; 8];
        let mut window = vec![0.0; self.history.len()];
        for (k, value) in out.iter_mut().enumerate() {
            for (w, sample) in window.iter_mut().zip(&self.history) {
                *w = sample[k];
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
        let weight = self.weight();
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

    /// World position of the torso (its origin, at hip height).
    pub fn torso_position(&self) -> Point3<f64> {
        self.data.xpos(self.layout.torso).into()
    }

    /// The robot's centre of mass (world frame).
    pub fn center_of_mass(&self) -> Point3<f64> {
        self.data.subtree_com(self.layout.torso).into()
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

    /// From now on, keeps a [`Snapshot`] every `every_steps` physics steps
    /// (for filming a run whose steps someone else drives, e.g. a walk).
    pub fn start_trace(&mut self, every_steps: usize) {
        self.trace = Some(Trace {
            every: every_steps.max(1),
            steps: 0,
            snapshots: Vec::new(),
        });
    }

    /// How many snapshots [`Robot::start_trace`] has kept so far.
    pub fn trace_len(&self) -> usize {
        self.trace.as_ref().map_or(0, |t| t.snapshots.len())
    }

    /// The snapshots kept since [`Robot::start_trace`]; stops keeping them.
    pub fn take_trace(&mut self) -> Vec<Snapshot> {
        self.trace.take().map_or_else(Vec::new, |t| t.snapshots)
    }

    /// Puts the robot where `snapshot` was, for drawing: positions,
    /// kinematics and the force readings (velocities are zeroed; not for
    /// simulating on).
    pub fn show(&mut self, snapshot: &Snapshot) {
        self.data.qpos_mut().copy_from_slice(&snapshot.qpos);
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        self.history.fill(snapshot.forces);
    }

    /// Positions and velocities, for comparing runs bit for bit.
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        (self.data.qpos().to_vec(), self.data.qvel().to_vec())
    }

    /// Steps the simulation for `seconds`, the servos moving toward their goals.
    ///
    /// # Errors
    /// As [`Robot::step_physics`].
    pub fn wait(&mut self, seconds: f64) -> Result<(), RobotError> {
        for _ in 0..(seconds / self.timestep()).round() as usize {
            self.step_physics()?;
        }
        Ok(())
    }

    /// Moves the servos to `posture` and waits until they have arrived and
    /// `settle_s` more seconds have passed.
    ///
    /// # Errors
    /// As [`Robot::step_physics`].
    pub fn move_to(&mut self, posture: &Posture, settle_s: f64) -> Result<(), RobotError> {
        self.set_goal(posture);
        while !self.servos_arrived() {
            self.step_physics()?;
        }
        self.wait(settle_s)
    }
}

/// Where site `id` is and how it is turned (world frame).
fn site_pose(data: &Data<Arc<Model>>, id: usize) -> (Point3<f64>, Rotation3<f64>) {
    let rot = Matrix3::from_row_slice(&data.site_xmat(id));
    (
        data.site_xpos(id).into(),
        Rotation3::from_matrix_unchecked(rot),
    )
}

/// The rotation as a unit quaternion, by Shepperd's method, normalised.
/// Not nalgebra's
/// `UnitQuaternion::from_rotation_matrix`: that rounds some start postures'
/// quaternions differently in the last bit, which would change every table
/// trained from them.
fn quaternion_of(rot: &Rotation3<f64>) -> UnitQuaternion<f64> {
    let m = rot.matrix();
    let trace = m.trace();
    let (w, i, j, k) = if trace > 0.0 {
        let s = (trace + 1.0).sqrt() * 2.0;
        (
            0.25 * s,
            (m[(2, 1)] - m[(1, 2)]) / s,
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(1, 0)] - m[(0, 1)]) / s,
        )
    } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
        let s = (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt() * 2.0;
        (
            (m[(2, 1)] - m[(1, 2)]) / s,
            0.25 * s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
        )
    } else if m[(1, 1)] > m[(2, 2)] {
        let s = (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt() * 2.0;
        (
            (m[(0, 2)] - m[(2, 0)]) / s,
            (m[(0, 1)] + m[(1, 0)]) / s,
            0.25 * s,
            (m[(1, 2)] + m[(2, 1)]) / s,
        )
    } else {
        let s = (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt() * 2.0;
        (
            (m[(1, 0)] - m[(0, 1)]) / s,
            (m[(0, 2)] + m[(2, 0)]) / s,
            (m[(1, 2)] + m[(2, 1)]) / s,
            0.25 * s,
        )
    };
    let n = (w * w + i * i + j * j + k * k).sqrt();
    UnitQuaternion::new_unchecked(Quaternion::new(w / n, i / n, j / n, k / n))
}
