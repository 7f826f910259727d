//! Headless rendering of the robot, and `biped render` end to end: GIF,
//! MP4 (checked with ffprobe), PNG frames, and the errors of a machine
//! without ffmpeg or without EGL.

mod common;
use common::*;

use bioloid::posture::{Side, HOME};
use bioloid::{Foot, RobotConfig, Terrain};
use mujoco::render::{Camera, Image, Renderer};
use serde_json::Value;
use sim::{ModelFiles, Robot};
use std::path::Path;
use std::process::Command;

fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// No temporary file (`.NAME.` and random characters,
/// `learner::qfile::temp_beside`) is left beside the outputs.
fn no_leftovers(dir: &Path) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "left behind: {name}");
    }
}

#[test]
fn the_robots_pixels_move_when_it_moves() {
    let files =
        ModelFiles::from_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models")).unwrap();
    let mut robot = Robot::load(&files, &Terrain::Plain, RobotConfig::default()).unwrap();
    let mut renderer = Renderer::new(robot.shared_model(), 320, 240).unwrap();
    // A camera fixed on the start, from the robot's right.
    let camera = Camera::free([0.0, 0.0, 0.2], 0.9, 90.0, -10.0);
    let before = renderer.render(robot.data(), &camera, &[]).unwrap();
    assert_eq!(before, renderer.render(robot.data(), &camera, &[]).unwrap());
    let colours = {
        let mut c: Vec<&[u8]> = before.rgb().chunks_exact(3).collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    };
    assert!(colours > 100, "a (nearly) blank image: {colours} colours");

    // Swing both arms forward.
    let mut raised = HOME;
    for foot in Foot::BOTH {
        raised[Side::of(foot).shoulder_pitch] = if foot == Foot::Right { -1.4 } else { 1.4 };
    }
    robot.move_to(&raised, 0.5).unwrap();
    let after = renderer.render(robot.data(), &camera, &[]).unwrap();
    let changed = changed_box(&before, &after);
    let (count, [x0, y0, x1, y1]) = changed.expect("the robot moved but no pixel changed");
    // The arms moved: a fair number of pixels, all in the middle of the
    // picture where the robot is, not the whole floor.
    assert!(count > 300, "{count} pixels changed");
    assert!(
        x0 > 60 && x1 < 260 && y0 > 10 && y1 < 230,
        "changes in {x0}..{x1} x {y0}..{y1}"
    );
}

/// Pixels that differ clearly between two images, and their bounding box.
fn changed_box(a: &Image, b: &Image) -> Option<(usize, [u32; 4])> {
    let (mut count, mut bounds) = (0, [u32::MAX, u32::MAX, 0, 0]);
    for y in 0..a.height() {
        for x in 0..a.width() {
            let (p, q) = (a.pixel(x, y).unwrap(), b.pixel(x, y).unwrap());
            if p.iter().zip(&q).any(|(u, v)| u.abs_diff(*v) > 24) {
                count += 1;
                bounds = [
                    bounds[0].min(x),
                    bounds[1].min(y),
                    bounds[2].max(x),
                    bounds[3].max(y),
                ];
            }
        }
    }
    (count > 0).then_some((count, bounds))
}

/// The frames a recording reports, checked against its simulated time: one
/// every 1/25 s of simulated time, and the first before any step.
fn expected_frames(out: &Value) -> u64 {
    let recording = &out["recording"];
    let frames = recording["frames"].as_u64().unwrap();
    let simulated = recording["simulated_s"].as_f64().unwrap();
    assert!(recording["control_steps"].as_u64().unwrap() > 0);
    assert_eq!(
        frames,
        (simulated * 25.0 + 1e-6).floor() as u64 + 1,
        "{recording}"
    );
    frames
}

#[test]
fn render_writes_a_gif() {
    let dir = scratch("gif");
    let gif = dir.join("x.gif");
    let out = json(&[
        "render",
        "--steps",
        "5",
        "--out",
        text(&gif),
        "--width",
        "320",
        "--height",
        "240",
        "--json",
    ]);
    let frames = expected_frames(&out);
    assert_eq!(out["format"], "gif");
    let mut decoder = gif::DecodeOptions::new();
    decoder.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = decoder
        .read_info(std::fs::File::open(&gif).unwrap())
        .unwrap();
    assert_eq!((decoder.width(), decoder.height()), (320, 240));
    let mut decoded = 0;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!(frame.delay, 4, "25 fps is 4 hundredths of a second a frame");
        decoded += 1;
    }
    assert_eq!(decoded, frames);
    no_leftovers(&dir);
}

#[test]
fn render_writes_an_mp4_that_ffprobe_reads() {
    let dir = scratch("mp4");
    let mp4 = dir.join("x.mp4");
    let out = json(&[
        "render",
        "--steps",
        "10",
        "--out",
        text(&mp4),
        "--width",
        "320",
        "--height",
        "240",
        "--posture",
        "one-leg",
        "--camera",
        "side",
        "--json",
    ]);
    let frames = expected_frames(&out);
    assert_eq!(out["recording"]["fell"], false);
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=codec_name,width,height,nb_read_frames,r_frame_rate",
        ])
        .args(["-of", "json"])
        .arg(&mp4)
        .output()
        .expect("ffprobe runs (Debian's ffmpeg package; `cargo xtask setup` installs it)");
    assert!(
        probe.status.success(),
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let probe: Value = serde_json::from_slice(&probe.stdout).unwrap();
    let stream = &probe["streams"][0];
    assert_eq!(stream["codec_name"], "h264");
    assert_eq!(
        (stream["width"].as_u64(), stream["height"].as_u64()),
        (Some(320), Some(240))
    );
    assert_eq!(stream["nb_read_frames"], frames.to_string());
    assert_eq!(stream["r_frame_rate"], "25/1");
    no_leftovers(&dir);
}

#[test]
fn render_writes_png_frames_with_the_zmp_drawn() {
    let dir = scratch("png");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    // A frame left from a longer run goes.
    std::fs::write(frames.join("frame-000099.png"), b"old").unwrap();
    std::fs::write(frames.join("frame-000003.png"), b"old").unwrap();
    let out = json(&[
        "render",
        "--steps",
        "1",
        "--out",
        &format!("{}/", text(&frames)),
        "--posture",
        "one-leg",
        "--json",
    ]);
    let count = expected_frames(&out);
    let mut names: Vec<String> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected: Vec<String> = (0..count).map(|k| format!("frame-{k:06}.png")).collect();
    expected.push("frame-000099.png".into());
    assert_eq!(names, expected);
    let last = frames.join(format!("frame-{:06}.png", count - 1));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(last).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut rgb = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut rgb).unwrap();
    assert_eq!(
        (info.width, info.height, info.color_type),
        (640, 480, png::ColorType::Rgb)
    );
    // The ZMP's yellow, in the 3D view (left of the panel) and in the panel.
    let yellow = |x_range: std::ops::Range<u32>| {
        (0..480u32)
            .flat_map(|y| x_range.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let i = 3 * (y as usize * 640 + x as usize);
                rgb[i] > 200 && rgb[i + 1] > 160 && rgb[i + 2] < 80
            })
            .count()
    };
    assert!(yellow(0..480) > 10, "no ZMP marker under the foot");
    assert!(yellow(480..640) > 10, "no ZMP in the panel");
}

#[test]
fn render_errors_name_what_to_install_or_fix() {
    let dir = scratch("errors");
    let mp4 = dir.join("x.mp4");
    // No ffmpeg on the PATH.
    fails_naming(
        biped_with_env(
            &["render", "--steps", "1", "--out", text(&mp4)],
            &[("PATH", "/nonexistent")],
        ),
        &["ffmpeg", "apt-get install ffmpeg"],
    );
    assert!(!mp4.exists());
    // No EGL library.
    fails_naming(
        biped_with_env(
            &["render", "--steps", "1", "--out", text(&dir.join("x.gif"))],
            &[("BIPED_EGL_LIBRARY", "/nonexistent/libEGL.so.1")],
        ),
        &["/nonexistent/libEGL.so.1", "libegl1", "libegl-mesa0"],
    );
    assert!(!dir.join("x.gif").exists());
    fails_naming(
        biped(&["render", "--out", text(&dir.join("x.avi"))]),
        &["x.avi", "FILE.mp4"],
    );
    fails_naming(
        biped(&["render", "--out", text(&mp4), "--width", "321"]),
        &["--width 321", "even"],
    );
    fails_naming(
        biped(&["render", "--out", text(&mp4), "--fps", "0"]),
        &["--fps 0"],
    );
    fails_naming(
        biped(&["render", "--out", text(&mp4), "--width", "5000"]),
        &["--width 5000"],
    );
    fails_naming(
        biped(&["render", "--out", text(&mp4), "--steps", "0"]),
        &["--steps 0"],
    );
    fails_naming(
        biped(&["render", "--out", text(&mp4), "--samples", "3"]),
        &["--samples 3"],
    );
    fails_naming(
        biped(&["render", "--out", "/nonexistent/dir/x.gif"]),
        &["/nonexistent/dir"],
    );
    no_leftovers(&dir);
}

#[test]
fn render_replays_a_trained_table_and_refuses_a_bad_start() {
    let dir = scratch("replay");
    let run = dir.join("run");
    let q = train_one_seed(&run, 2, 3, &[]);
    let gif = dir.join("replay.gif");
    let out = json(&[
        "render",
        "--q",
        text(&q),
        "--start",
        "3",
        "--steps",
        "2",
        "--width",
        "160",
        "--height",
        "120",
        "--out",
        text(&gif),
        "--json",
    ]);
    assert_eq!(
        out["recording"]["frames"].as_u64(),
        Some(expected_frames(&out))
    );
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);
    fails_naming(
        biped(&[
            "render",
            "--q",
            text(&q),
            "--start",
            "8",
            "--steps",
            "2",
            "--out",
            text(&gif),
        ]),
        &["--start 8"],
    );
}
