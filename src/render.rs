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

use crate::commands::SceneArgs;
use anyhow::{anyhow, bail, Context, Result};
use learner::IdealRegion;
use mujoco::render::{Camera, Image, Marker, RenderSettings, Renderer};
use plotters::prelude::*;
use robot::{posture, Foot, Robot, RobotConfig, Zmp, FOOT_LENGTH_M, FOOT_WIDTH_M};
use serde_json::json;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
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

/// The stance foot: the one carrying more of the weight, but with `current`
/// kept until the other carries half as much again, so that standing on
/// both feet does not flicker between them.
fn loaded_foot(robot: &Robot, current: Option<Foot>) -> Foot {
    let load = |foot| robot.foot_forces(foot).iter().sum::<f64>();
    match current {
        Some(foot) if load(foot.other()) <= 1.5 * load(foot) => foot,
        Some(foot) => foot.other(),
        None if load(Foot::Left) > load(Foot::Right) => Foot::Left,
        None => Foot::Right,
    }
}

/// Draws both feet (sole plate and pads) see-through, so that the markers on
/// the soles show from any view.
fn see_through_feet(
    robot: &Robot,
    renderer: &mut Renderer<std::sync::Arc<mujoco::Model>>,
) -> Result<()> {
    let model = robot.model();
    for foot in Foot::BOTH {
        let site = model.id(mujoco::ObjKind::Site, &format!("{}_sole", foot.prefix()))?;
        let body = model.site_body(site);
        for (geom, &owner) in model.geom_body().iter().enumerate() {
            if owner as usize == body {
                renderer.set_geom_alpha(geom, Some(0.35))?;
            }
        }
    }
    Ok(())
}

/// The ideal region and the ZMP as markers on a sole.
fn sole_markers(robot: &Robot, foot: Foot, zmp: Option<&Zmp>, ideal: &IdealRegion) -> Vec<Marker> {
    let (origin, rot) = robot.sole_frame(foot);
    // A point (forward, right, up) of the sole frame in the world.
    let at = |forward: f64, right: f64, up: f64| {
        [0, 1, 2].map(|k| {
            origin[k] + forward * rot[3 * k] - right * rot[3 * k + 1] + up * rot[3 * k + 2]
        })
    };
    let mut markers = vec![Marker::cuboid(
        at(ideal.center.forward, ideal.center.right, 0.0008),
        rot,
        [ideal.half_length_m, ideal.half_width_m, 0.0008],
        [0.1, 0.8, 0.2, 0.6],
    )];
    if let Some(zmp) = zmp {
        // A dot, and a cross-hair through it reaching 3 cm past the sole's
        // edges, so that its position reads from any view even where the
        // ankle hides the dot.
        markers.push(Marker::sphere(
            at(zmp.forward, zmp.right, 0.005),
            0.005,
            ZMP_RGBA,
        ));
        let (reach, line, up) = (0.03, 0.002, 0.0022);
        markers.push(Marker::cuboid(
            at(zmp.forward, 0.0, up),
            rot,
            [line, FOOT_WIDTH_M / 2.0 + reach, 0.0006],
            ZMP_RGBA,
        ));
        markers.push(Marker::cuboid(
            at(0.0, zmp.right, up),
            rot,
            [FOOT_LENGTH_M / 2.0 + reach, line, 0.0006],
            ZMP_RGBA,
        ));
    }
    markers
}

/// The ZMP's colour, on the sole and in the panel (the pads are red).
const ZMP_RGBA: [f32; 4] = [1.0, 0.85, 0.0, 1.0];

/// The inset with the ZMP's trajectory on the stance sole, in the top right
/// corner: the sole seen from above, toe up, the robot's right to the right.
struct Panel {
    /// ZMP samples on `foot`, oldest first (`None`: the foot carried nothing).
    trail: Vec<Option<Zmp>>,
    /// The sole of the trail.
    foot: Option<Foot>,
    /// The ideal region drawn, on the sole and in the panel (a walk's
    /// changes with its phase).
    ideal: IdealRegion,
    shown: bool,
}

/// Frames of trajectory the panel keeps (10 s at 25 frames per second).
const TRAIL_FRAMES: usize = 250;

impl Panel {
    fn new(options: &RecordOptions) -> Result<Panel> {
        let shown = options.height >= 120 && options.width >= 160;
        if shown {
            crate::plots::register_font()?;
        }
        Ok(Panel {
            trail: Vec::new(),
            foot: None,
            ideal: options.ideal,
            shown,
        })
    }

    /// Adds a sample; a change of stance foot starts a new trail.
    fn push(&mut self, foot: Foot, zmp: Option<Zmp>) {
        if self.foot != Some(foot) {
            self.foot = Some(foot);
            self.trail.clear();
        }
        if self.trail.len() == TRAIL_FRAMES {
            self.trail.remove(0);
        }
        self.trail.push(zmp);
    }

    fn draw(&self, image: &mut Image, foot: Foot, time: f64) -> Result<()> {
        if !self.shown {
            return Ok(());
        }
        let (width, height) = (image.width(), image.height());
        let root = BitMapBackend::with_buffer(image.rgb_mut(), (width, height)).into_drawing_area();
        let h = height as i32;
        let font = (h / 28).max(9);
        // Sole drawn `sole_h` pixels long; the panel adds margins and text.
        let sole_h = (f64::from(height) * 0.32) as i32;
        let scale = f64::from(sole_h) / FOOT_LENGTH_M;
        let sole_w = (FOOT_WIDTH_M * scale) as i32;
        let margin = font / 2 + 4;
        let panel_w = (sole_w + 2 * margin).max(font * 7);
        let panel_h = sole_h + 2 * margin + 2 * font + 6;
        let left = width as i32 - panel_w - 8;
        let top = 8;
        let draw = |e: DrawingAreaErrorKind<_>| anyhow!("drawing the ZMP panel: {e}");
        root.draw(&Rectangle::new(
            [(left, top), (left + panel_w, top + panel_h)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(draw)?;
        let title = format!("ZMP, {} sole", foot_name(foot));
        root.draw(&Text::new(
            title,
            (left + margin / 2, top + 3),
            ("sans-serif", font).into_font().color(&BLACK),
        ))
        .map_err(draw)?;
        // Sole centre in pixels; forward is up, right is to the right.
        let cx = left + panel_w / 2;
        let cy = top + font + 6 + margin + sole_h / 2;
        let px = |zmp: &Zmp| {
            (
                cx + (zmp.right * scale).round() as i32,
                cy - (zmp.forward * scale).round() as i32,
            )
        };
        let corner = |forward: f64, right: f64| px(&Zmp { forward, right });
        let (half_l, half_w) = (FOOT_LENGTH_M / 2.0, FOOT_WIDTH_M / 2.0);
        root.draw(&Rectangle::new(
            [corner(half_l, -half_w), corner(-half_l, half_w)],
            RGBColor(200, 210, 235).filled(),
        ))
        .map_err(draw)?;
        root.draw(&Rectangle::new(
            [corner(half_l, -half_w), corner(-half_l, half_w)],
            RGBColor(50, 90, 200).stroke_width(1),
        ))
        .map_err(draw)?;
        let ideal = &self.ideal;
        let (fc, rc) = (ideal.center.forward, ideal.center.right);
        root.draw(&Rectangle::new(
            [
                corner(fc + ideal.half_length_m, rc - ideal.half_width_m),
                corner(fc - ideal.half_length_m, rc + ideal.half_width_m),
            ],
            RGBColor(25, 200, 50).mix(0.5).filled(),
        ))
        .map_err(draw)?;
        // The trail, one polyline per loaded stretch.
        for stretch in self.trail.split(Option::is_none) {
            let points: Vec<(i32, i32)> = stretch.iter().flatten().map(px).collect();
            if points.len() > 1 {
                root.draw(&PathElement::new(
                    points,
                    RGBColor(30, 30, 160).stroke_width(1),
                ))
                .map_err(draw)?;
            }
        }
        let now = self.trail.last().copied().flatten();
        let status = match &now {
            Some(zmp) => {
                let [r, g, b, _] = ZMP_RGBA.map(|c| (c * 255.0) as u8);
                let dot = px(zmp);
                root.draw(&Circle::new(
                    dot,
                    (font / 3).max(3),
                    RGBColor(r, g, b).filled(),
                ))
                .map_err(draw)?;
                root.draw(&Circle::new(dot, (font / 3).max(3), BLACK.stroke_width(1)))
                    .map_err(draw)?;
                format!(
                    "t {time:.1} s  {:+.0}, {:+.0} mm",
                    zmp.forward * 1e3,
                    zmp.right * 1e3
                )
            }
            None => format!("t {time:.1} s  no load"),
        };
        root.draw(&Text::new(
            status,
            (left + margin / 2, top + panel_h - font - 3),
            ("sans-serif", (font * 4 / 5).max(8))
                .into_font()
                .color(&BLACK),
        ))
        .map_err(draw)?;
        root.present().map_err(draw)?;
        Ok(())
    }
}

fn foot_name(foot: Foot) -> &'static str {
    match foot {
        Foot::Right => "right",
        Foot::Left => "left",
    }
}

/// The output format, from the path given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Mp4,
    Gif,
    PngDir,
}

impl Format {
    fn of(path: &Path) -> Result<Format> {
        let text = path.to_string_lossy();
        if text.ends_with('/') || path.is_dir() {
            return Ok(Format::PngDir);
        }
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("mp4") => Ok(Format::Mp4),
            Some("gif") => Ok(Format::Gif),
            _ => bail!(
                "--out {text}: expected FILE.mp4, FILE.gif or DIR/ (a directory for PNG frames)"
            ),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Format::Mp4 => "mp4",
            Format::Gif => "gif",
            Format::PngDir => "png",
        }
    }
}

/// A temporary path beside `path`, in the same directory (so the final
/// rename stays on one file system).
fn temp_beside(path: &Path) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| anyhow!("{}: expected a file name", path.display()))?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: the directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    Ok(dir.join(format!(
        ".{}.partial-{}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

fn rename_into_place(temp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(temp, path)
        .with_context(|| format!("moving {} to {}", temp.display(), path.display()))
}

/// MP4 through Debian's `ffmpeg`, raw RGB frames on its standard input.
struct Mp4Sink {
    path: PathBuf,
    temp: PathBuf,
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    stderr: Option<std::thread::JoinHandle<String>>,
}

/// What to install for MP4 output.
const FFMPEG_HINT: &str = "install Debian's ffmpeg package (`apt-get install ffmpeg`, or `cargo xtask setup`), or write a .gif or a DIR/ of PNG frames instead";

impl Mp4Sink {
    fn new(path: &Path, width: u32, height: u32, fps: u32) -> Result<Mp4Sink> {
        if width % 2 != 0 || height % 2 != 0 {
            bail!("--width {width} --height {height}: an MP4 (H.264, yuv420p) needs an even width and height");
        }
        let temp = temp_beside(path)?;
        let mut child = Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-video_size", &format!("{width}x{height}")])
            .args(["-framerate", &fps.to_string()])
            .args(["-i", "pipe:0", "-an"])
            .args(["-c:v", "libx264", "-preset", "veryfast", "-crf", "20"])
            .args([
                "-pix_fmt",
                "yuv420p",
                "-movflags",
                "+faststart",
                "-f",
                "mp4",
            ])
            .arg(&temp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => anyhow!(
                    "--out {}: the `ffmpeg` command is not installed; {FFMPEG_HINT}",
                    path.display()
                ),
                _ => anyhow!("--out {}: could not start ffmpeg: {e}", path.display()),
            })?;
        let stdin = child.stdin.take();
        let stderr = child.stderr.take().map(|mut err| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = err.read_to_string(&mut text);
                text
            })
        });
        Ok(Mp4Sink {
            path: path.to_path_buf(),
            temp,
            child: Some(child),
            stdin,
            stderr,
        })
    }

    /// Waits for ffmpeg and turns its failure into an error with its message.
    fn wait(&mut self) -> Result<()> {
        drop(self.stdin.take());
        let Some(mut child) = self.child.take() else {
            return Ok(());
        };
        let status = child.wait().context("waiting for ffmpeg")?;
        let message = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        if !status.success() {
            bail!(
                "ffmpeg failed ({status}) writing {}: {}",
                self.path.display(),
                message.trim()
            );
        }
        Ok(())
    }
}

impl FrameSink for Mp4Sink {
    fn push(&mut self, frame: &Image) -> Result<()> {
        let stdin = self
            .stdin
            .as_mut()
            .ok_or_else(|| anyhow!("{}: the video is already finished", self.path.display()))?;
        if let Err(e) = stdin.write_all(frame.rgb()) {
            // ffmpeg quit: its own message says why.
            self.wait()?;
            bail!(
                "ffmpeg stopped reading frames for {}: {e}",
                self.path.display()
            );
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.wait()?;
        rename_into_place(&self.temp, &self.path)
    }
}

impl Drop for Mp4Sink {
    fn drop(&mut self) {
        drop(self.stdin.take());
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = std::fs::remove_file(&self.temp);
    }
}

/// An animated GIF (each frame quantised to its own 256 colours), looping.
struct GifSink {
    path: PathBuf,
    temp: PathBuf,
    encoder: Option<gif::Encoder<BufWriter<File>>>,
    delay_cs: u16,
}

impl GifSink {
    fn new(path: &Path, width: u32, height: u32, fps: u32) -> Result<GifSink> {
        let temp = temp_beside(path)?;
        let file = File::create(&temp).with_context(|| format!("creating {}", temp.display()))?;
        let gif_error = |e: gif::EncodingError| anyhow!("writing {}: {e}", temp.display());
        let mut encoder = gif::Encoder::new(BufWriter::new(file), width as u16, height as u16, &[])
            .map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(GifSink {
            path: path.to_path_buf(),
            temp,
            encoder: Some(encoder),
            // GIF delays are in hundredths of a second.
            delay_cs: (100.0 / f64::from(fps)).round().max(1.0) as u16,
        })
    }
}

impl FrameSink for GifSink {
    fn push(&mut self, frame: &Image) -> Result<()> {
        let encoder = self
            .encoder
            .as_mut()
            .ok_or_else(|| anyhow!("{}: the GIF is already finished", self.path.display()))?;
        let mut gif_frame = gif::Frame::from_rgb_speed(
            frame.width() as u16,
            frame.height() as u16,
            frame.rgb(),
            10,
        );
        gif_frame.delay = self.delay_cs;
        encoder
            .write_frame(&gif_frame)
            .map_err(|e| anyhow!("writing {}: {e}", self.temp.display()))
    }

    fn finish(&mut self) -> Result<()> {
        let encoder = self
            .encoder
            .take()
            .ok_or_else(|| anyhow!("{}: the GIF is already finished", self.path.display()))?;
        let writer = encoder
            .into_inner()
            .map_err(|e| anyhow!("writing {}: {e}", self.temp.display()))?;
        writer
            .into_inner()
            .map_err(|e| anyhow!("writing {}: {}", self.temp.display(), e.error()))?
            .sync_all()
            .with_context(|| format!("writing {}", self.temp.display()))?;
        rename_into_place(&self.temp, &self.path)
    }
}

impl Drop for GifSink {
    fn drop(&mut self) {
        if self.encoder.take().is_some() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// PNG frames `frame-000000.png`, ... in a directory, each written to a
/// temporary file and renamed; frames left from a longer earlier run are
/// removed at the end.
struct PngDirSink {
    dir: PathBuf,
    next: usize,
}

impl PngDirSink {
    fn new(dir: &Path) -> Result<PngDirSink> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(PngDirSink {
            dir: dir.to_path_buf(),
            next: 0,
        })
    }

    fn frame_path(&self, index: usize) -> PathBuf {
        self.dir.join(format!("frame-{index:06}.png"))
    }
}

impl FrameSink for PngDirSink {
    fn push(&mut self, frame: &Image) -> Result<()> {
        let path = self.frame_path(self.next);
        let temp = temp_beside(&path)?;
        let write = || -> Result<()> {
            let file = File::create(&temp)?;
            let mut encoder =
                png::Encoder::new(BufWriter::new(file), frame.width(), frame.height());
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header()?;
            writer.write_image_data(frame.rgb())?;
            writer.finish()?;
            Ok(())
        };
        if let Err(e) = write() {
            let _ = std::fs::remove_file(&temp);
            return Err(e.context(format!("writing {}", path.display())));
        }
        rename_into_place(&temp, &path)?;
        self.next += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        let mut stale = self.next;
        while self.frame_path(stale).exists() {
            std::fs::remove_file(self.frame_path(stale)).with_context(|| {
                format!(
                    "removing the old frame {}",
                    self.frame_path(stale).display()
                )
            })?;
            stale += 1;
        }
        Ok(())
    }
}

/// The sink for an output path.
fn sink_for(path: &Path, options: &RecordOptions) -> Result<Box<dyn FrameSink>> {
    let (width, height, fps) = (options.width, options.height, options.fps);
    Ok(match Format::of(path)? {
        Format::Mp4 => Box::new(Mp4Sink::new(path, width, height, fps)?),
        Format::Gif => Box::new(GifSink::new(path, width, height, fps)?),
        Format::PngDir => Box::new(PngDirSink::new(path)?),
    })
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

/// Films a saved Q-table balancing greedily from start `args.start`, until
/// `args.steps` actions or the stance is lost.
fn replay(q: &Path, args: &RenderArgs, options: &RecordOptions) -> Result<Recording> {
    let file = learner::qfile::QFile::load_any(q)?;
    let robot = args.scene.robot_with(file.config.robot.clone())?;
    if file.config.scenario == learner::config::Scenario::Walk {
        return replay_walk(&file, robot, args.steps, &args.out, options);
    }
    let balance = learner::balance::Balance::new(&robot)?;
    if args.start >= balance.start_count() {
        bail!(
            "--start {}: expected a start posture from 0 to {}",
            args.start,
            balance.start_count() - 1
        );
    }
    let table = file.table();
    let mut robot = balance.start(args.start);
    record_to(&args.out, &mut robot, args.steps, options, |robot, _| {
        let seen = balance.observe(robot);
        if seen.zmp.is_none() {
            return Ok(ControlFlow::Break(()));
        }
        balance.command(robot, table.greedy(seen.state));
        Ok(ControlFlow::Continue(()))
    })
}

/// Films a walking table greedily on `robot`'s scene for `actions` actions
/// or until it falls: the walk is simulated first, keeping a snapshot per
/// frame, then drawn, each frame with the ideal region of the phase it
/// belongs to (the one the paradigm motion is carrying the gait into).
///
/// # Errors
/// The gait does not start, the simulation or the renderer fails.
pub fn replay_walk(
    file: &learner::qfile::QFile,
    robot: Robot,
    actions: usize,
    out: &Path,
    options: &RecordOptions,
) -> Result<Recording> {
    use learner::episode::Environment;
    // Whichever foot carries the weight: the stance changes every phase.
    let options = &RecordOptions {
        stance: None,
        ..options.clone()
    };
    options.validate()?;
    let started = Instant::now();
    let walk = learner::walk::Walk::new(&robot, file.config.gait)?;
    let table = file.table();
    let mut episode = walk.episode(false);
    let per_frame = frame_steps(&episode.robot, options);
    let (start_time, first) = (episode.robot.time(), episode.robot.clone());
    episode.robot.start_trace(per_frame);
    let mut seen = episode.observe();
    // From which snapshot on each region is drawn.
    let mut regions = vec![(0, seen.region)];
    let mut taken = 0;
    while taken < actions && seen.zmp.is_some() {
        let reached = episode.act(table.greedy(seen.state))?;
        taken += 1;
        if reached.zmp.is_some() {
            let motion_starts = episode.robot.trace_len();
            seen = episode.advance(&reached)?;
            regions.push((motion_starts, learner::walk::ideal_region(episode.phase())));
        } else {
            seen = reached;
        }
    }
    let trace = episode.robot.take_trace();
    let mut sink = sink_for(out, options)?;
    let mut robot = first;
    let mut filmer = Filmer::new(&robot, options, trace.len() as u64 + 1, started)?;
    filmer.panel.ideal = regions[0].1;
    filmer.film(&robot, start_time, sink.as_mut())?;
    let mut upcoming = regions.iter().peekable();
    for (k, snapshot) in trace.iter().enumerate() {
        robot.show(snapshot);
        while let Some((_, region)) = upcoming.next_if(|(from, _)| *from <= k) {
            filmer.panel.ideal = *region;
        }
        filmer.film(&robot, snapshot.time, sink.as_mut())?;
    }
    let fell = seen.zmp.is_none();
    filmer.finish(sink.as_mut(), taken, episode.robot.time(), fell, None)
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
