//! Off-screen rendering of logged flights (`blimpsim render`, `fly --render`).
//!
//! A run log is replayed visually: the blimp model at the logged pose, with
//! its flaps and thrust-vector stick at the logged angles
//! (`/blimpsim/servos`), the waypoints (active red and larger, pending
//! yellow, hit ones grey and translucent), the flown path as a magenta
//! trail, the mean wind as a cyan arrow above the blimp, and a text overlay
//! (time, q, wind, buoyancy, hits). Cameras: `follow`, `orbit`, `top`,
//! `side` ([`CameraKind`]). MuJoCo's own renderer draws on an OSMesa
//! context (software, headless: no display, no GPU).
//!
//! The log only observes the simulation and the renderer only reads logs:
//! nothing here feeds back into physics or control.

pub mod bench;
pub mod camera;
pub mod output;
pub mod scene;
pub mod timeline;

pub use camera::{camera_for, Bounds, CameraKind};
pub use output::{OutputKind, Sink};
pub use scene::{next_target, overlay_text, Quality, Renderer};
pub use timeline::{frame_times, FrameState, Timeline};

use crate::log::{read_log, EnvKind, LogError, RunLog};
use crate::mujoco::{FreeCamera, MjError, Model};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{0}")]
    Option(String),
    #[error("cannot render this log: {0}")]
    Unsupported(String),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("renderer: {0}")]
    Mujoco(#[from] MjError),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: PNG encoding failed: {detail}", path.display())]
    Png { path: PathBuf, detail: String },
    #[error("{0}")]
    Ffmpeg(String),
}

/// What to render and how.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Frames per second of the video, and of real-time frame spacing
    /// when `frames` is None.
    pub fps: f64,
    /// Spread this many frames evenly over the time range (a time-lapse
    /// when fewer than real time needs).
    pub frames: Option<usize>,
    pub camera: CameraKind,
    /// Time range of the run, s (None: its start / end).
    pub from_s: Option<f64>,
    pub to_s: Option<f64>,
    pub overlay: bool,
    pub quality: Quality,
    /// MJCF to draw (None: the bundled models/blimp.xml).
    pub model: Option<PathBuf>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 640,
            height: 480,
            fps: 30.0,
            frames: None,
            camera: CameraKind::Follow,
            from_s: None,
            to_s: None,
            overlay: true,
            quality: Quality::default(),
            model: None,
        }
    }
}

impl RenderOptions {
    /// Checks what can be checked without the log.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |m: String| Err(RenderError::Option(m));
        if self.width == 0 || self.height == 0 {
            return bad(format!("--width and --height must be at least 1, got {}x{}", self.width, self.height));
        }
        let max = crate::mujoco::MAX_OFFSCREEN_SIDE;
        if self.width > max || self.height > max {
            return bad(format!("--width and --height must be at most {max}, got {}x{}", self.width, self.height));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return bad(format!("--fps must be in (0, 1000], got {}", crate::text::number(self.fps)));
        }
        if self.frames == Some(0) {
            return bad("--frames must be at least 1".into());
        }
        for (name, v) in [("--from", self.from_s), ("--to", self.to_s)] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(format!("{name} must be a time >= 0 s, got {}", crate::text::number(v)));
                }
            }
        }
        if let (Some(a), Some(b)) = (self.from_s, self.to_s) {
            if a > b {
                let n = crate::text::number;
                return bad(format!("--from {} s is after --to {} s", n(a), n(b)));
            }
        }
        Ok(())
    }
}

/// A render ready to run: the log checked, the frames chosen, the warnings known.
pub struct Job<'a> {
    timeline: Timeline<'a>,
    opts: RenderOptions,
    model: Model,
    times_s: Vec<f64>,
    range_s: (f64, f64),
    bounds: Bounds,
    warnings: Vec<String>,
}

/// What a finished render did.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderReport {
    pub out: PathBuf,
    pub kind: OutputKind,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub from_s: f64,
    pub to_s: f64,
    pub wall_s: f64,
    pub warnings: Vec<String>,
}

impl std::fmt::Display for RenderReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "rendered {} frame(s) {}x{} of t = {:.1}..{:.1} s to {} in {:.1} s ({:.1} frames/s)",
            self.frames,
            self.width,
            self.height,
            self.from_s,
            self.to_s,
            self.out.display(),
            self.wall_s,
            self.frames as f64 / self.wall_s.max(1e-9)
        )
    }
}

/// Reads `path` (a damaged or cut log renders what the reader recovers).
pub fn read_for_render(path: &Path) -> Result<(RunLog, Vec<String>), RenderError> {
    let log = read_log(path)?;
    let mut warnings = Vec::new();
    if log.truncated {
        warnings.push(format!(
            "{} is damaged or was cut off: rendering the {} step(s) that survived",
            path.display(),
            log.steps.len()
        ));
    }
    Ok((log, warnings))
}

impl<'a> Job<'a> {
    /// Checks the options against the log and loads the model.
    pub fn new(log: &'a RunLog, opts: &RenderOptions) -> Result<Job<'a>, RenderError> {
        opts.validate()?;
        if log.metadata.env != EnvKind::Blimp {
            return Err(RenderError::Unsupported(format!(
                "it is a {} run; only blimp runs can be rendered",
                log.metadata.env.as_str()
            )));
        }
        if log.steps.is_empty() {
            return Err(RenderError::Unsupported("it holds no steps".into()));
        }
        let mut warnings = Vec::new();
        let model_path = opts.model.clone().unwrap_or_else(crate::physics::default_model_path);
        let model = Model::from_xml_path(&model_path)?;
        match &log.metadata.model {
            Some(logged) => {
                let bytes = std::fs::read(&model_path)
                    .map_err(|source| RenderError::Io { path: model_path.clone(), source })?;
                let now = crate::log::types::sha256_hex(&bytes);
                if now != logged.sha256 {
                    warnings.push(format!(
                        "the log was written with another model ({}, sha256 {}); drawing {} (sha256 {}): geometry may differ",
                        logged.path,
                        short(&logged.sha256),
                        model_path.display(),
                        short(&now)
                    ));
                }
            }
            None => warnings.push(format!("the log names no model; drawing {}", model_path.display())),
        }
        let timeline = Timeline::new(log);
        if !timeline.has_servos() {
            warnings
                .push("the log has no flap/stick angles (/blimpsim/servos, older logs): drawing them neutral".into());
        }
        let (t0, t1) = timeline.span_s();
        let n = crate::text::number;
        let from = opts.from_s.unwrap_or(t0).max(t0);
        let to = opts.to_s.unwrap_or(t1);
        if from > t1 {
            return Err(RenderError::Option(format!("--from {} s is after the end of the run ({t1:.1} s)", n(from))));
        }
        if to < t0 {
            return Err(RenderError::Option(format!("--to {} s is before the start of the run ({t0:.1} s)", n(to))));
        }
        if to > t1 + 1e-9 {
            warnings.push(format!("--to {} s is after the end of the run: stopping at {t1:.1} s", n(to)));
        }
        let to = to.min(t1);
        let times_s = frame_times(from, to, opts.fps, opts.frames);
        let wps = log.steps.iter().flat_map(|s| s.waypoints_m.iter().copied());
        let bounds = Bounds::around(timeline.positions().chain(wps));
        Ok(Job { timeline, opts: opts.clone(), model, times_s, range_s: (from, to), bounds, warnings })
    }

    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Run times of the frames, s.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// The rendered time range, s.
    pub fn range_s(&self) -> (f64, f64) {
        self.range_s
    }

    /// The moment a still (.png) shows, with the trail up to it: `--from`
    /// when given, else the end of the range (`--to`, or the run's end).
    pub fn still_time_s(&self) -> f64 {
        match self.opts.from_s {
            Some(_) => self.range_s.0,
            None => self.range_s.1,
        }
    }

    /// The state and camera of frame `k`.
    pub fn frame(&self, k: usize) -> (FrameState, FreeCamera) {
        let n = self.times_s.len();
        let phase = if n > 1 { k as f64 / (n - 1) as f64 } else { 0.0 };
        self.frame_at(self.times_s[k], phase)
    }

    /// The state and camera at run time `t_s`, `phase` of the way through
    /// the render (the orbit camera's angle).
    pub fn frame_at(&self, t_s: f64, phase: f64) -> (FrameState, FreeCamera) {
        let state = self.timeline.state_at(t_s);
        let aspect = self.opts.width as f64 / self.opts.height as f64;
        let cam = camera_for(self.opts.camera, &self.bounds, &state, phase, aspect, self.model.fovy_deg());
        (state, cam)
    }

    /// A renderer for this job (made on the calling thread, which must
    /// then do the drawing).
    pub fn renderer(&self) -> Result<Renderer, RenderError> {
        Renderer::new(&self.model, self.opts.width, self.opts.height, self.opts.quality)
    }

    /// Renders every frame to `out`; `progress(done, total)` after each.
    pub fn run(&self, out: &Path, progress: &mut dyn FnMut(usize, usize)) -> Result<RenderReport, RenderError> {
        let start = std::time::Instant::now();
        let kind = OutputKind::of(out);
        let frames: Vec<(f64, f64)> = match kind {
            OutputKind::Still => vec![(self.still_time_s(), 1.0)],
            _ => {
                let n = self.times_s.len();
                self.times_s.iter().enumerate().map(|(k, t)| (*t, k as f64 / (n.max(2) - 1) as f64)).collect()
            }
        };
        let mut renderer = self.renderer()?;
        let mut sink = Sink::open(out, self.opts.width, self.opts.height, self.opts.fps)?;
        let mut warnings = self.warnings.clone();
        let mut dropped_total = 0usize;
        for (done, &(t, phase)) in frames.iter().enumerate() {
            let (state, cam) = self.frame_at(t, phase);
            let (rgb, dropped) = renderer.draw(&state, &cam, self.opts.overlay)?;
            sink.write(rgb)?;
            dropped_total += dropped;
            progress(done + 1, frames.len());
        }
        sink.finish()?;
        if dropped_total > 0 {
            warnings.push(format!("{dropped_total} marker geom(s) did not fit in the scene and were left out"));
        }
        let (from_s, to_s) = (frames[0].0, frames[frames.len() - 1].0);
        Ok(RenderReport {
            out: out.to_path_buf(),
            kind,
            frames: frames.len(),
            width: self.opts.width,
            height: self.opts.height,
            from_s,
            to_s,
            wall_s: start.elapsed().as_secs_f64(),
            warnings,
        })
    }
}

fn short(sha: &str) -> &str {
    sha.get(..12).unwrap_or(sha)
}

/// Reads and renders the log at `log_path` to `out`. Warnings come first
/// through `warn` (before the frames are drawn), then progress.
pub fn render_file(
    log_path: &Path,
    out: &Path,
    opts: &RenderOptions,
    warn: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RenderReport, RenderError> {
    opts.validate()?;
    let (log, read_warnings) = read_for_render(log_path)?;
    render_log(&log, out, opts, read_warnings, warn, progress)
}

/// Renders a log already in memory (`fly --render`).
pub fn render_log(
    log: &RunLog,
    out: &Path,
    opts: &RenderOptions,
    mut extra_warnings: Vec<String>,
    warn: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RenderReport, RenderError> {
    let job = Job::new(log, opts)?;
    extra_warnings.extend(job.warnings().iter().cloned());
    if OutputKind::of(out) == OutputKind::Still && opts.from_s.is_some() && opts.to_s.is_some() {
        let at = crate::text::number(job.still_time_s());
        extra_warnings.push(format!("a .png still shows one moment, --from ({at} s); --to is not used"));
    }
    for w in &extra_warnings {
        warn(w);
    }
    let mut report = job.run(out, progress)?;
    let mut all = extra_warnings;
    all.extend(report.warnings.into_iter().skip(job.warnings().len()));
    report.warnings = all;
    Ok(report)
}
