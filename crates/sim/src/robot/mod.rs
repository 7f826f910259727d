//! One simulated robot: loading and placing it, the servo model and
//! stepping (this file); what its sensors read (`sensing.rs`); what only
//! the simulation knows, the fall test among it (`ground_truth.rs`); and
//! snapshots for filming (`trace.rs`).

mod ground_truth;
mod layout;
mod perturb;
mod sensing;
mod trace;

use layout::{foot_index, Layout};
pub use trace::Snapshot;
use trace::Trace;

use crate::posture::{Posture, HOME, JOINTS};
use crate::{
    stats, zmp_from_forces, Foot, ModelFiles, RobotConfig, Terrain, Zmp, FORCE_SENSORS,
    MIN_FOOT_FORCE_N,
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
    /// A setting of the robot out of its range.
    #[error(transparent)]
    Setting(#[from] bioloid::SettingError),
    /// A posture that does not stand.
    #[error(transparent)]
    NotStanding(#[from] bioloid::NotStanding),
}

/// One simulated Bioloid in its scene.
///
/// Stepping is at the physics timestep ([`Robot::step_physics`]) or at the
/// control interval ([`Robot::step_control`]). Each physics step moves every
/// servo's commanded position toward its goal by at most `speed x timestep`
/// (the AX-12A's speed limit), then records the 8 force sensors; the forces
/// a controller reads are the median of the last `median_window` samples.
/// A [`bioloid::Perturbation`] in the settings makes it a robot unlike the
/// model: other masses and friction, sensors with gains, offset, noise and
/// latency, servos with play.
#[derive(Clone)]
pub struct Robot {
    data: Data<Arc<Model>>,
    layout: Arc<Layout>,
    config: RobotConfig,
    goal: Posture,
    command: Posture,
    /// Where the servos' outputs are: the command, less any play.
    played: Posture,
    /// How fast each commanded position moved in the last step (rad/s).
    command_rate: Posture,
    /// Each servo's speed for the motion step under way (rad/s), as the
    /// hardware path sets it ([`Robot::step_motion_spread`]); `None`: the
    /// configured speed.
    motion_speed_rad_s: Option<Posture>,
    history: Vec<[f64; 8]>,
    history_next: usize,
    start_height: f64,
    trace: Option<Trace>,
    /// The perturbation the robot is now ([`Robot::set_live_perturbation`],
    /// [`Robot::set_ground_tilt_deg`]): its tilt, weight and back load are
    /// the applied forces, its masses and friction the data's model's.
    live: bioloid::Perturbation,
    effects: perturb::Effects,
    /// The model as loaded (the data's, unless a live perturbation changed
    /// its masses or friction on a copy).
    loaded_model: Arc<Model>,
    /// The weight a controller takes the robot to have (N): the model's.
    believed_weight_n: f64,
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
        let bodies = Layout::resolve(&model)?.robot_bodies;
        perturb::apply_to_model(&mut model, &config.perturb, &bodies);
        Ok(Arc::new(model))
    }

    /// A robot in `model` (from [`Robot::load_model`]), reset to home.
    ///
    /// # Errors
    /// A name the robot needs is missing, or the first steps fail.
    pub fn new(model: Arc<Model>, config: RobotConfig) -> Result<Robot, RobotError> {
        config.validate()?;
        let layout = Arc::new(Layout::resolve(&model)?);
        let sample_s = sample_period_s(&config.channel, model.timestep());
        let effects = perturb::Effects::new(&config.perturb, sample_s);
        let believed_weight_n =
            perturb::believed_mass(&config.perturb, &model, &layout.robot_bodies)
                * gravity_m_s2(&model);
        let data = Data::new(Arc::clone(&model))?;
        let mut robot = Robot {
            loaded_model: model,
            live: config.perturb,
            believed_weight_n,
            data,
            layout,
            history: vec![[0.0; 8]; config.median_window + effects.latency_steps],
            config,
            goal: HOME,
            command: HOME,
            played: HOME,
            command_rate: [0.0; 18],
            motion_speed_rad_s: None,
            history_next: 0,
            start_height: 0.0,
            trace: None,
            effects,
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
        self.apply_world_forces();
        let posture = self.clamped(posture);
        self.place_at_start(&posture, stance);
        self.goal = posture;
        self.command = posture;
        self.played = posture;
        self.command_rate = [0.0; 18];
        self.write_ctrl();
        self.data.forward();
        self.start_height = self.torso_position()[2] - self.start_position()[2];
        self.fill_history();
        Ok(())
    }

    /// Tilts the ground by `degrees` about the lateral (y) axis, uphill
    /// along +x positive, as a slope of that many degrees would: gravity
    /// turns by the angle, each body's extra weight applied at its centre of
    /// mass, so the feet, the sensors and the scene's start stay where they
    /// are. It lasts through resets; 0 is the scene as it is.
    pub fn set_ground_tilt_deg(&mut self, degrees: f64) {
        self.live.tilt_deg = degrees;
        self.apply_world_forces();
    }

    /// From now on, resets included, the robot `perturb` describes in all
    /// that can change without loading the scene again: the ground's tilt,
    /// the weight and a load on the back (as forces), the masses and the
    /// friction (a copy of the model), the force sensors' gains, offset,
    /// noise and latency, the servos' play. The controller keeps the
    /// loaded model's weight. A change of the sensors refills their history
    /// from this instant's forces.
    ///
    /// # Errors
    /// None in practice: a copy of the model always fits its data.
    pub fn set_live_perturbation(
        &mut self,
        perturb: &bioloid::Perturbation,
    ) -> Result<(), RobotError> {
        if perturb::model_part(perturb) != perturb::model_part(&self.live) {
            let loaded = &self.config.perturb;
            let model = if perturb::model_part(perturb) == perturb::model_part(loaded) {
                Arc::clone(&self.loaded_model)
            } else {
                let mut copy = Model::clone(&self.loaded_model);
                perturb::change_model(&mut copy, loaded, perturb, &self.layout.robot_bodies);
                Arc::new(copy)
            };
            self.data.swap_model(model)?;
        }
        self.live = *perturb;
        self.apply_world_forces();
        if self.effects.set_live(perturb, self.sample_period_s()) {
            self.refill_history();
        }
        Ok(())
    }

    /// From now on, resets included, the controller reaches the robot over
    /// `channel` (goal period, force frame rate), the force filter's
    /// history refilled with the present forces.
    ///
    /// # Errors
    /// A channel setting out of its range.
    pub fn set_live_channel(&mut self, channel: &bioloid::Channel) -> Result<(), RobotError> {
        channel.validate()?;
        if *channel != self.config.channel {
            self.config.channel = *channel;
            self.effects.set_live(&self.live, self.sample_period_s());
            self.refill_history();
        }
        Ok(())
    }

    /// Writes the applied forces of the tilt, the weight scale and the
    /// load on the back: each body's mass times the turned gravity less
    /// the scene's; the robot's bodies' turned weight times the scale less
    /// one; the load's turned weight at the payload.
    fn apply_world_forces(&mut self) {
        let g = self.model().gravity();
        let (sin, cos) = self.live.tilt_deg.to_radians().sin_cos();
        // The scene's gravity turned about +y: an uphill tilt pulls back (-x).
        let turned = [g[0] * cos + g[2] * sin, g[1], g[2] * cos - g[0] * sin];
        let extra = [0, 1, 2].map(|k| turned[k] - g[k]);
        let masses = self.model().body_mass().to_vec();
        let layout = Arc::clone(&self.layout);
        let (scale, load) = (self.live.weight_scale, self.live.back_load_kg);
        let forces = self.data.xfrc_applied_mut();
        for (body, mass) in masses.iter().enumerate() {
            forces[6 * body..6 * body + 3].copy_from_slice(&extra.map(|a| mass * a));
        }
        // Only when set, so that the model as it is stays bit for bit.
        if scale != 1.0 {
            for &body in &layout.robot_bodies {
                for k in 0..3 {
                    forces[6 * body + k] += (scale - 1.0) * masses[body] * turned[k];
                }
            }
        }
        if let (Some(body), true) = (layout.payload, load > 0.0) {
            for k in 0..3 {
                forces[6 * body + k] += load * turned[k];
            }
        }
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

    /// A force filter history as long as the median and the latency, filled
    /// with the present forces.
    fn refill_history(&mut self) {
        self.history = vec![[0.0; 8]; self.config.median_window + self.effects.latency_steps];
        self.fill_history();
    }

    fn fill_history(&mut self) {
        let now = self.raw_forces();
        for slot in 0..self.history.len() {
            self.history[slot] = self.effects.sample(now);
        }
        self.history_next = 0;
    }

    fn write_ctrl(&mut self) {
        let layout = Arc::clone(&self.layout);
        let (command, rate) = (self.played, self.command_rate);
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

    /// Time between two force samples (s): a physics step, or a frame of
    /// `[robot.channel] sensor_rate_hz`.
    pub fn sample_period_s(&self) -> f64 {
        sample_period_s(&self.config.channel, self.timestep())
    }

    /// Physics steps between two servo goals of a scripted motion: 1, or
    /// as `[robot.channel] motion_step_s` says.
    pub fn physics_steps_per_motion(&self) -> usize {
        let period = self.config.channel.motion_step_s;
        if period > 0.0 {
            ((period / self.timestep()).round() as usize).max(1)
        } else {
            1
        }
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Total mass of the robot, payload included (kg).
    pub fn mass(&self) -> f64 {
        let masses = self.model().body_mass();
        self.layout.robot_bodies.iter().map(|&b| masses[b]).sum()
    }

    /// The robot's weight (N).
    pub fn weight(&self) -> f64 {
        self.mass() * gravity_m_s2(self.model())
    }

    /// The weight a controller takes the robot to have (N): the model's,
    /// whatever a perturbation did to the masses (the payload counted).
    pub fn believed_weight(&self) -> f64 {
        self.believed_weight_n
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
        let dt = self.timestep();
        let speeds = self
            .motion_speed_rad_s
            .unwrap_or([self.servo_speed_rad_s(); 18]);
        for (((command, rate), goal), speed) in self
            .command
            .iter_mut()
            .zip(&mut self.command_rate)
            .zip(&self.goal)
            .zip(speeds)
        {
            let max_move = speed * dt;
            let step = (goal - *command).clamp(-max_move, max_move);
            *command += step;
            *rate = step / dt;
        }
        let half_play = self.effects.backlash_rad / 2.0;
        for (played, command) in self.played.iter_mut().zip(&self.command) {
            *played = if half_play > 0.0 {
                played.clamp(command - half_play, command + half_play)
            } else {
                *command
            };
        }
        self.write_ctrl();
        let before = self.data.time();
        self.data.step()?;
        let rate = self.config.channel.sensor_rate_hz;
        // A frame of the sensor board is due when the clock passes one of
        // its instants.
        let frame_due = rate == 0.0 || (self.data.time() * rate).floor() > (before * rate).floor();
        if frame_due {
            let now = self.effects.sample(self.raw_forces());
            self.history[self.history_next] = now;
            self.history_next = (self.history_next + 1) % self.history.len();
        }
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

    /// The speed the servos move at (rad/s): the configured moving speed,
    /// within the servos' own limit.
    fn servo_speed_rad_s(&self) -> f64 {
        self.config
            .moving_speed_rad_s
            .min(self.config.servo_max_speed_rad_s)
    }

    /// The physics steps of one motion step of `[robot.channel]
    /// motion_step_s`, each servo at the speed that brings it to the goal
    /// as the step ends (the configured speed at most, and for a servo
    /// already there), as the hardware path sets the servos' speeds.
    ///
    /// # Errors
    /// As [`Robot::step_physics`].
    pub fn step_motion_spread(&mut self) -> Result<(), RobotError> {
        let steps = self.physics_steps_per_motion();
        let most = self.servo_speed_rad_s();
        let period = steps as f64 * self.timestep();
        self.motion_speed_rad_s = Some(std::array::from_fn(|i| {
            let distance = (self.goal[i] - self.command[i]).abs();
            if distance > 0.0 {
                (distance / period).min(most)
            } else {
                most
            }
        }));
        let stepped = (0..steps).try_for_each(|_| self.step_physics());
        self.motion_speed_rad_s = None;
        stepped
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

/// The magnitude of `model`'s gravity (m/s^2).
fn gravity_m_s2(model: &Model) -> f64 {
    let g = model.gravity();
    (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
}

/// Time between two force samples over `channel` (s).
fn sample_period_s(channel: &bioloid::Channel, timestep: f64) -> f64 {
    if channel.sensor_rate_hz > 0.0 {
        1.0 / channel.sensor_rate_hz
    } else {
        timestep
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
