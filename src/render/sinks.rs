//! Where frames go: an MP4 through ffmpeg, a GIF, or PNG files, each
//! written beside its final path and moved there only once complete.

use super::{FrameSink, RecordOptions};
use anyhow::{anyhow, bail, Context, Result};
use mujoco::render::Image;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use tempfile::TempPath;

/// The output format, from the path given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Format {
    Mp4,
    Gif,
    PngDir,
}

impl Format {
    pub(super) fn of(path: &Path) -> Result<Format> {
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

    pub(super) fn name(self) -> &'static str {
        match self {
            Format::Mp4 => "mp4",
            Format::Gif => "gif",
            Format::PngDir => "png",
        }
    }
}

/// A temporary path beside `path` ([`learner::qfile::temp_beside`]),
/// removed when dropped.
pub(super) fn temp_beside(path: &Path) -> Result<TempPath> {
    learner::qfile::temp_beside(path).with_context(|| path.display().to_string())
}

/// Puts `temp` in place at `path` (the sink's `temp`, once: later calls
/// say the file is already finished).
pub(super) fn rename_into_place(temp: &mut Option<TempPath>, path: &Path) -> Result<()> {
    let temp = temp
        .take()
        .ok_or_else(|| anyhow!("{}: already finished", path.display()))?;
    Ok(learner::qfile::persist(temp, path)?)
}

/// MP4 through Debian's `ffmpeg`, raw RGB frames on its standard input.
pub(super) struct Mp4Sink {
    path: PathBuf,
    temp: Option<TempPath>,
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    stderr: Option<std::thread::JoinHandle<String>>,
}

/// What to install for MP4 output.
pub(super) const FFMPEG_HINT: &str = "install Debian's ffmpeg package (`apt-get install ffmpeg`, or `cargo xtask setup`), or write a .gif or a DIR/ of PNG frames instead";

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
            temp: Some(temp),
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
        rename_into_place(&mut self.temp, &self.path)
    }
}

impl Drop for Mp4Sink {
    /// Stops ffmpeg; the unfinished file goes with `temp`.
    fn drop(&mut self) {
        drop(self.stdin.take());
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// An animated GIF (each frame quantised to its own 256 colours), looping.
pub(super) struct GifSink {
    path: PathBuf,
    temp: Option<TempPath>,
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
            temp: Some(temp),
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
            .map_err(|e| anyhow!("writing {}: {e}", self.path.display()))
    }

    fn finish(&mut self) -> Result<()> {
        let encoder = self
            .encoder
            .take()
            .ok_or_else(|| anyhow!("{}: the GIF is already finished", self.path.display()))?;
        let writer = encoder
            .into_inner()
            .map_err(|e| anyhow!("writing {}: {e}", self.path.display()))?;
        writer
            .into_inner()
            .map_err(|e| anyhow!("writing {}: {}", self.path.display(), e.error()))?
            .sync_all()
            .with_context(|| format!("writing {}", self.path.display()))?;
        rename_into_place(&mut self.temp, &self.path)
    }
}

/// PNG frames `frame-000000.png`, ... in a directory, each written to a
/// temporary file and renamed; frames left from a longer earlier run are
/// removed at the end.
pub(super) struct PngDirSink {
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
        // A frame that fails is removed with `temp`.
        write().with_context(|| format!("writing {}", path.display()))?;
        learner::qfile::persist(temp, &path)?;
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
pub(super) fn sink_for(path: &Path, options: &RecordOptions) -> Result<Box<dyn FrameSink>> {
    let (width, height, fps) = (options.width, options.height, options.fps);
    Ok(match Format::of(path)? {
        Format::Mp4 => Box::new(Mp4Sink::new(path, width, height, fps)?),
        Format::Gif => Box::new(GifSink::new(path, width, height, fps)?),
        Format::PngDir => Box::new(PngDirSink::new(path)?),
    })
}
