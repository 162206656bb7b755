//! A video of a run (feature `video`): MuJoCo's offscreen renderer (headless EGL on Linux,
//! no window) draws the model's `track` camera (or a free camera if it has none), and
//! the raw RGB frames are piped into `ffmpeg`, which writes an MP4 (libx264) or, for a
//! `.gif` file name, a palette-optimised GIF. Needs `ffmpeg` on `PATH`
//! (Debian: `apt-get install -y --no-install-recommends ffmpeg`).
//!
//! Rendering only reads the simulation: a run with a video gives the same log as one
//! without.

use crate::error::SimError;
use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;

/// Frame width, px.
pub const WIDTH: u32 = 480;
/// Frame height, px.
pub const HEIGHT: u32 = 360;

/// Renders frames of a run and streams them to ffmpeg.
pub struct VideoWriter {
    path: PathBuf,
    renderer: MjRenderer,
    ffmpeg: Child,
    stdin: Option<ChildStdin>,
    frame_period: f64,
    next_frame: f64,
    frames: u32,
}

impl std::fmt::Debug for VideoWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoWriter")
            .field("path", &self.path)
            .field("frames", &self.frames)
            .finish()
    }
}

fn video_error(path: &Path, message: impl Into<String>) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(message.into()),
    }
}

impl VideoWriter {
    /// A writer for `path` at `fps` frames per second of simulated time.
    pub fn new(model: &MjModel, path: &Path, fps: u32) -> Result<VideoWriter, SimError> {
        let camera = match model.name_to_id(MjtObjBase::mjOBJ_CAMERA, "track") {
            Some(id) => MjvCamera::new_fixed(id),
            None => MjvCamera::new_free(model),
        };
        let renderer = MjRenderer::builder()
            .width(WIDTH)
            .height(HEIGHT)
            .camera(camera)
            .build(model)
            .map_err(|e| video_error(path, format!("the offscreen renderer failed (EGL): {e}")))?;
        let gif = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gif"));
        let size = format!("{WIDTH}x{HEIGHT}");
        let rate = fps.to_string();
        let mut cmd = Command::new("ffmpeg");
        cmd.args([
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .args(["-s", &size, "-r", &rate, "-i", "-"]);
        if gif {
            cmd.args([
                "-vf",
                "fps=15,scale=360:-1:flags=lanczos,split[a][b];[a]palettegen[p];[b][p]paletteuse",
            ]);
        } else {
            cmd.args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "23"]);
        }
        cmd.arg(path).stdin(Stdio::piped()).stdout(Stdio::null());
        let mut ffmpeg = cmd.spawn().map_err(|e| {
            video_error(
                path,
                format!("cannot start ffmpeg (apt-get install ffmpeg): {e}"),
            )
        })?;
        let stdin = ffmpeg.stdin.take();
        Ok(VideoWriter {
            path: path.to_path_buf(),
            renderer,
            ffmpeg,
            stdin,
            frame_period: 1.0 / f64::from(fps.max(1)),
            next_frame: 0.0,
            frames: 0,
        })
    }

    /// The same writer, its first frame at simulated time `start` s (the frames before
    /// are not rendered: a video of only the part of a run that matters).
    pub fn starting_at(mut self, start: f64) -> VideoWriter {
        self.next_frame = start;
        self
    }

    /// Renders a frame if one is due at simulated time `time`.
    pub fn frame(&mut self, data: &mut MjData<Arc<MjModel>>, time: f64) -> Result<(), SimError> {
        if time + 1e-9 < self.next_frame {
            return Ok(());
        }
        self.next_frame += self.frame_period;
        let path = self.path.clone();
        self.renderer
            .sync_data(data)
            .map_err(|e| video_error(&path, format!("rendering failed: {e}")))?;
        self.renderer
            .render()
            .map_err(|e| video_error(&path, format!("rendering failed: {e}")))?;
        let rgb = self
            .renderer
            .rgb_flat()
            .ok_or_else(|| video_error(&path, "the renderer produced no RGB image"))?;
        // mujoco-rs has already flipped OpenGL's bottom-up rows: top row first.
        let stdin = self
            .stdin
            .as_mut()
            .ok_or_else(|| video_error(&path, "ffmpeg's input is closed"))?;
        stdin
            .write_all(rgb)
            .map_err(|e| video_error(&path, format!("ffmpeg stopped: {e}")))?;
        self.frames += 1;
        Ok(())
    }

    /// Closes the stream and waits for ffmpeg; returns the number of frames.
    pub fn finish(mut self) -> Result<u32, SimError> {
        drop(self.stdin.take());
        let status = self
            .ffmpeg
            .wait()
            .map_err(|e| video_error(&self.path, format!("ffmpeg: {e}")))?;
        if status.success() {
            Ok(self.frames)
        } else {
            Err(video_error(&self.path, format!("ffmpeg failed ({status})")))
        }
    }
}
