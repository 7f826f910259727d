//! `biped render`: films the robot headless, with MuJoCo's own renderer on
//! Mesa's EGL (see `mujoco::render`), into an MP4 (through Debian's `ffmpeg`
//! command), a GIF, or a directory of PNG frames.
//!
//! Each frame shows the robot seen by a camera that follows it, the stance
//! foot's ZMP (a yellow dot and cross-hair) and the ideal region (a green
//! box) on the sole,
//! with the feet drawn see-through so both show, and a panel in the top
//! right corner with the ZMP's trajectory on the sole. [`record`] drives the
//! simulation and the camera, what the robot does being the caller's policy
//! (a held posture, a balance table); a walking table's gait steps the
//! physics itself, so [`replay_walk`] simulates the walk with snapshots
//! first and draws them after.

mod markers;
mod replay;
mod sinks;

use markers::{loaded_foot, see_through_feet, sole_markers, Panel};
use replay::replay;
pub use replay::replay_walk;
use sinks::{sink_for, Format};

use crate::cli::SceneArgs;
use anyhow::{bail, Result};
use bioloid::{posture, Foot, RobotConfig};
use learner::IdealRegion;
use mujoco::render::{Camera, Image, RenderSettings, Renderer};
use serde_json::json;
use sim::Robot;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which way the camera looks at the robot; every view follows the robot's
/// centre of mass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// Three-quarter view from the front right, from above.
    Track,
    /// From the robot's right side.
    Side,
    /// From the front.
    Front,
}

impl View {
    /// The camera on the robot's torso subtree.
    fn camera(self, robot: &Robot) -> Camera {
        let (azimuth, elevation) = match self {
            View::Track => (150.0, -20.0),
            View::Side => (90.0, -15.0),
            View::Front => (180.0, -15.0),
        };
        Camera::tracking(robot.torso_body(), 0.8, azimuth, elevation)
    }
}

/// The posture `biped render` holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PostureArg {
    /// Both feet down (the home posture).
    Home,
    /// Standing on the right foot (the one-leg stance).
    OneLeg,
}

/// Options of `biped render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Control intervals to simulate (of the robot's `control_interval_s`
    /// each); for a walking --q, actions (each with the paradigm motion
    /// that follows it).
    #[arg(long, default_value_t = 50)]
    steps: usize,
    /// Output: FILE.mp4 (needs ffmpeg), FILE.gif, or DIR/ for PNG frames.
    #[arg(long)]
    out: PathBuf,
    /// Image width (pixels).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height (pixels).
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frames per second of simulated time (the video plays in real time).
    #[arg(long, default_value_t = 25)]
    fps: u32,
    /// Camera view; every view follows the robot.
    #[arg(long, value_enum, default_value_t = View::Track)]
    camera: View,
    /// The posture the robot holds when no --q is given.
    #[arg(long, value_enum, default_value_t = PostureArg::Home)]
    posture: PostureArg,
    /// A Q-table from `biped train` (qtables/seed-NNNN.json): replay it
    /// greedily instead of holding a posture: a balance table on one leg
    /// from start posture --start, a walking table along its gait.
    /// --terrain and --payload-kg still choose the scene; the
    /// table's robot settings (control interval, servo speeds) are used.
    #[arg(long)]
    q: Option<PathBuf>,
    /// The start posture (0 to 7, see `learner::balance::START_POSTURES`) of
    /// a replayed table.
    #[arg(long, default_value_t = 0)]
    start: usize,
    /// Anti-aliasing samples per pixel: 0, 2, 4 or 8 (0 renders about 1.5
    /// times faster on the CPU, with jagged edges).
    #[arg(long, default_value_t = 4)]
    samples: u32,
}

/// How [`record`] films.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Frames per second of simulated time.
    pub fps: u32,
    /// Camera view.
    pub view: View,
    /// The foot whose ZMP is drawn; `None`: the foot carrying more weight,
    /// frame by frame.
    pub stance: Option<Foot>,
    /// The ideal region drawn on the stance sole.
    pub ideal: IdealRegion,
    /// Anti-aliasing samples per pixel: 0, 2, 4 or 8.
    pub samples: u32,
    /// Show a progress bar over the frames (on a terminal).
    pub progress: bool,
}

impl Default for RecordOptions {
    /// 640 x 480 at 25 frames per second, the tracking view, the loaded
    /// foot's ZMP, the sole-centre ideal region, 4 samples, a progress bar.
    fn default() -> Self {
        RecordOptions {
            width: 640,
            height: 480,
            fps: 25,
            view: View::Track,
            stance: None,
            ideal: IdealRegion::sole_center(),
            samples: 4,
            progress: true,
        }
    }
}

impl RecordOptions {
    /// Checks sizes and rate.
    ///
    /// # Errors
    /// The first bad option, named as its flag.
    pub fn validate(&self) -> Result<()> {
        for (flag, value) in [("--width", self.width), ("--height", self.height)] {
            if !(16..=mujoco::render::MAX_IMAGE_SIDE).contains(&value) {
                bail!(
                    "{flag} {value}: expected 16 to {} pixels",
                    mujoco::render::MAX_IMAGE_SIDE
                );
            }
        }
        if !(1..=60).contains(&self.fps) {
            bail!("--fps {}: expected 1 to 60 frames per second", self.fps);
        }
        if ![0, 2, 4, 8].contains(&self.samples) {
            bail!("--samples {}: expected 0, 2, 4 or 8", self.samples);
        }
        Ok(())
    }
}

/// What [`record`] did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Recording {
    /// Frames written.
    pub frames: usize,
    /// Control intervals simulated.
    pub control_steps: usize,
    /// Physics steps between two frames.
    pub physics_steps_per_frame: usize,
    /// Simulated time (s).
    pub simulated_s: f64,
    /// Whether the robot fell at some point.
    pub fell: bool,
    /// Why the simulation stopped before `steps` (MuJoCo found it
    /// unstable), if it did; the frames until then are written.
    pub stopped: Option<String>,
    /// Frames per second of wall time spent in MuJoCo's renderer (scene,
    /// drawing, read-back), excluding physics, panel and encoding.
    pub render_fps: f64,
    /// Wall time of the whole recording (s).
    pub wall_s: f64,
}

/// Where frames go: an MP4, a GIF or PNG files. Nothing is visible at the
/// final path until [`FrameSink::finish`] succeeds.
pub trait FrameSink {
    /// Appends one frame.
    ///
    /// # Errors
    /// The encoder or the file system failed.
    fn push(&mut self, frame: &Image) -> Result<()>;
    /// Completes the output and moves it into place.
    ///
    /// # Errors
    /// The encoder or the file system failed.
    fn finish(&mut self) -> Result<()>;
}

/// Films `robot` for up to `steps` control intervals, from its current state.
///
/// Before each interval, `policy(robot, k)` may set the servos' goal
/// (`Robot::set_goal`); `ControlFlow::Break` ends the recording early. The
/// intervals are simulated exactly as `Robot::step_control` does, physics
/// step by physics step; a frame is taken every `1 / fps` simulated seconds
/// (rounded to whole physics steps), the first before any step. A
/// simulation that becomes invalid ends the recording, which is still
/// written ([`Recording::stopped`] says why).
///
/// # Errors
/// No headless OpenGL (the message names the packages), a failing
/// simulation, policy or sink.
pub fn record<P>(
    robot: &mut Robot,
    steps: usize,
    options: &RecordOptions,
    mut policy: P,
    sink: &mut dyn FrameSink,
) -> Result<Recording>
where
    P: FnMut(&mut Robot, usize) -> Result<ControlFlow<()>>,
{
    options.validate()?;
    let started = Instant::now();
    let per_frame = frame_steps(robot, options);
    let per_control = robot.steps_per_control();
    let frames = (steps * per_control / per_frame + 1) as u64;
    let mut filmer = Filmer::new(robot, options, frames, started)?;
    filmer.film(robot, robot.time(), sink)?;
    let (mut control_steps, mut fell, mut physics) = (0, robot.fallen(), 0usize);
    let mut stopped = None;
    'steps: for k in 0..steps {
        if policy(robot, k)?.is_break() {
            break;
        }
        for _ in 0..per_control {
            if let Err(e) = robot.step_physics() {
                // The film up to here shows what went wrong: keep it.
                stopped = Some(format!("control interval {k}: {e}"));
                break 'steps;
            }
            physics += 1;
            if physics % per_frame == 0 {
                filmer.film(robot, robot.time(), sink)?;
            }
        }
        control_steps += 1;
        fell |= robot.fallen();
    }
    filmer.finish(sink, control_steps, robot.time(), fell, stopped)
}

/// Physics steps between two frames at the options' rate.
fn frame_steps(robot: &Robot, options: &RecordOptions) -> usize {
    ((1.0 / (f64::from(options.fps) * robot.timestep())).round() as usize).max(1)
}

/// The renderer, camera, panel and counters of one recording.
struct Filmer<'a> {
    options: &'a RecordOptions,
    renderer: Renderer<std::sync::Arc<mujoco::Model>>,
    camera: Camera,
    panel: Panel,
    image: Image,
    foot: Foot,
    start_time: f64,
    per_frame: usize,
    started: Instant,
    frames: usize,
    render_s: f64,
    bar: indicatif::ProgressBar,
}

impl<'a> Filmer<'a> {
    /// A filmer for about `frames` frames of `robot`, the recording's wall
    /// time counted from `started`.
    fn new(
        robot: &Robot,
        options: &'a RecordOptions,
        frames: u64,
        started: Instant,
    ) -> Result<Filmer<'a>> {
        let settings = RenderSettings {
            samples: options.samples,
            ..RenderSettings::default()
        };
        let mut renderer = Renderer::with_settings(
            robot.shared_model(),
            options.width,
            options.height,
            &settings,
        )?;
        see_through_feet(robot, &mut renderer)?;
        Ok(Filmer {
            options,
            renderer,
            camera: options.view.camera(robot),
            panel: Panel::new(options)?,
            image: Image::new(options.width, options.height),
            foot: options.stance.unwrap_or_else(|| loaded_foot(robot, None)),
            start_time: robot.time(),
            per_frame: frame_steps(robot, options),
            started,
            frames: 0,
            render_s: 0.0,
            bar: progress_bar(options.progress, frames),
        })
    }

    /// One frame of `robot` as it is, stamped `time` (simulated s).
    fn film(&mut self, robot: &Robot, time: f64, sink: &mut dyn FrameSink) -> Result<()> {
        if self.options.stance.is_none() {
            self.foot = loaded_foot(robot, Some(self.foot));
        }
        let zmp = robot.zmp(self.foot);
        let markers = sole_markers(robot, self.foot, zmp.as_ref(), &self.panel.ideal);
        let t = Instant::now();
        self.renderer
            .render_into(robot.data(), &self.camera, &markers, &mut self.image)?;
        self.render_s += t.elapsed().as_secs_f64();
        self.panel.push(self.foot, zmp);
        self.panel
            .draw(&mut self.image, self.foot, time - self.start_time)?;
        sink.push(&self.image)?;
        self.frames += 1;
        self.bar.inc(1);
        Ok(())
    }

    /// Completes the output; `end_time` is the simulated time reached.
    fn finish(
        self,
        sink: &mut dyn FrameSink,
        control_steps: usize,
        end_time: f64,
        fell: bool,
        stopped: Option<String>,
    ) -> Result<Recording> {
        sink.finish()?;
        self.bar.finish_and_clear();
        Ok(Recording {
            frames: self.frames,
            control_steps,
            physics_steps_per_frame: self.per_frame,
            simulated_s: end_time - self.start_time,
            fell,
            stopped,
            render_fps: self.frames as f64 / self.render_s.max(1e-9),
            wall_s: self.started.elapsed().as_secs_f64(),
        })
    }
}

fn progress_bar(show: bool, frames: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(frames);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "render {bar:40} {pos}/{len} frames ({per_sec}, eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar
}

/// Films `robot` into `out` (`FILE.mp4`, `FILE.gif` or `DIR/`): [`record`]
/// with the sink the path asks for. Nothing appears at `out` unless the
/// whole recording succeeds.
///
/// # Errors
/// A bad path or option, named; as [`record`].
pub fn record_to<P>(
    out: &Path,
    robot: &mut Robot,
    steps: usize,
    options: &RecordOptions,
    policy: P,
) -> Result<Recording>
where
    P: FnMut(&mut Robot, usize) -> Result<ControlFlow<()>>,
{
    options.validate()?;
    let mut sink = sink_for(out, options)?;
    record(robot, steps, options, policy, sink.as_mut())
}

/// `biped render`.
pub fn render(args: &RenderArgs) -> Result<()> {
    if !(1..=100_000).contains(&args.steps) {
        bail!(
            "--steps {}: expected 1 to 100000 control intervals",
            args.steps
        );
    }
    let stance = match (&args.q, args.posture) {
        (Some(_), _) => Some(learner::balance::STANCE),
        (None, PostureArg::Home) => None,
        (None, PostureArg::OneLeg) => Some(Foot::Right),
    };
    let options = RecordOptions {
        width: args.width,
        height: args.height,
        fps: args.fps,
        view: args.camera,
        stance,
        samples: args.samples,
        progress: !args.scene.json,
        ..RecordOptions::default()
    };
    options.validate()?;
    let format = Format::of(&args.out)?;
    let recording = match &args.q {
        Some(q) => replay(q, args, &options)?,
        None => {
            let mut robot = args.scene.robot_with(RobotConfig::default())?;
            match stance {
                None => robot.reset_to(&posture::HOME, None)?,
                Some(foot) => robot.reset_to(&posture::one_leg_stance(foot), Some(foot))?,
            }
            // Hold the posture: the servos keep the goal `reset_to` set.
            record_to(&args.out, &mut robot, args.steps, &options, |_, _| {
                Ok(ControlFlow::Continue(()))
            })?
        }
    };
    let value = json!({
        "out": args.out,
        "format": format.name(),
        "terrain": args.scene.terrain,
        "camera": options.view,
        "width": options.width,
        "height": options.height,
        "fps": options.fps,
        "samples": options.samples,
        "recording": recording,
    });
    if let Some(why) = &recording.stopped {
        eprintln!("warning: the simulation stopped early: {why}");
    }
    if args.scene.json {
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "wrote {} ({} frames, {} x {}, {} fps, {:.1} s simulated{}); MuJoCo rendered {:.0} frames/s, {:.1} s in all",
            args.out.display(),
            recording.frames,
            options.width,
            options.height,
            options.fps,
            recording.simulated_s,
            if recording.fell { ", the robot fell" } else { "" },
            recording.render_fps,
            recording.wall_s
        );
    }
    Ok(())
}
