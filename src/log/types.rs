//! The records a run log holds: one [`RunMetadata`] per run, one
//! [`StepRecord`] per control step and any number of [`EventRecord`]s.

use super::LogError;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;
use std::path::Path;

/// Measured flap and stick angles (the `/blimpsim/servos` channel).
pub use crate::env::api::ServoAngles;
/// Which environment produced the run.
pub use crate::env::EnvKind;

/// A file the run depended on (model, policy), pinned by the SHA-256 of its bytes
/// so that a re-run can refuse to use a file that has changed since.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileDigest {
    /// The path as given on the command line of the logged run.
    pub path: String,
    /// Lower-case hex SHA-256 of the file's bytes (64 characters).
    pub sha256: String,
}

impl FileDigest {
    /// Hashes the file at `path`.
    pub fn of_file(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| LogError::Io { path: path.to_path_buf(), source })?;
        Ok(FileDigest { path: path.display().to_string(), sha256: sha256_hex(&bytes) })
    }

    /// Re-hashes the file at `self.path` and checks it still has the logged digest.
    pub fn check_unchanged(&self) -> Result<(), LogError> {
        let now = FileDigest::of_file(&self.path)?;
        if now.sha256 != self.sha256 {
            return Err(LogError::FileChanged {
                path: self.path.clone(),
                logged: self.sha256.clone(),
                now: now.sha256,
            });
        }
        Ok(())
    }
}

/// Lower-case hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// Everything needed to re-run a logged run. Stored once per log as the MCAP
/// metadata record named [`super::METADATA_NAME`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetadata {
    /// The command line of the logged run, program name first.
    pub command_line: Vec<String>,
    pub seed: u64,
    pub env: EnvKind,
    /// Controller name, e.g. "hinf", "pid", "hinf-ppo".
    pub controller: String,
    /// Mixing-factor specification as given, e.g. "0.5" or "beta(2,8)".
    pub q: String,
    /// Mean wind speed, m/s (None for the turtle).
    pub wind_mean_mps: Option<f64>,
    /// Buoyancy level as a fraction of nominal lift, e.g. 1.07 (None for the turtle).
    pub buoyancy_level: Option<f64>,
    /// Trajectory / task name, e.g. "coil".
    pub trajectory: String,
    /// MJCF model (None for the turtle, which has none).
    pub model: Option<FileDigest>,
    /// The plant the model declares (`physical`, `gazebo`, ...; None for
    /// the turtle and for logs written before plants had names).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    /// Trained policy, if the controller uses one.
    pub policy: Option<FileDigest>,
    pub blimpsim_version: String,
    /// The whole run configuration as the CLI resolved it; the re-run reads this.
    pub config: serde_json::Value,
}

impl RunMetadata {
    /// A metadata record with this build's version and no files.
    pub fn new(command_line: Vec<String>, seed: u64, env: EnvKind, controller: &str) -> Self {
        RunMetadata {
            command_line,
            seed,
            env,
            controller: controller.to_string(),
            q: String::new(),
            wind_mean_mps: None,
            buoyancy_level: None,
            trajectory: String::new(),
            model: None,
            plant: None,
            policy: None,
            blimpsim_version: env!("CARGO_PKG_VERSION").to_string(),
            config: serde_json::Value::Null,
        }
    }
}

/// The reward split into the paper's three terms and their weighted total.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RewardTerms {
    pub success: f64,
    pub track: f64,
    pub penalty: f64,
    pub total: f64,
}

/// One control step as the environment saw it.
///
/// Vectors are in the environment's layouts (see `crate::env`): `action`,
/// `base_command` and `mixed` are normalised commands in [-1, 1].
/// `time_s` is time since the start of the run (not of the episode) and must
/// not decrease from one step to the next: it is the log time in Foxglove.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepRecord {
    pub step: u64,
    pub time_s: f64,
    /// Vehicle position in the world frame (z up), metres.
    pub position_m: [f64; 3],
    /// Vehicle attitude, world <- body, unit quaternion (w, x, y, z) as in MuJoCo.
    pub quat_wxyz: [f64; 4],
    /// Velocity in the world frame, m/s.
    pub velocity_world_mps: [f64; 3],
    /// The agent's observation vector.
    pub observation: Vec<f64>,
    /// The agent action a.
    pub action: Vec<f64>,
    /// The base-controller command u.
    pub base_command: Vec<f64>,
    /// Mixing factor q in [0, 1].
    pub q: f64,
    /// The mixed command sent to the vehicle.
    pub mixed: Vec<f64>,
    pub reward: RewardTerms,
    /// Wind velocity in the world frame at the vehicle, m/s.
    pub wind_world_mps: [f64; 3],
    /// Buoyancy as a fraction of nominal lift (None for the turtle).
    pub buoyancy_level: Option<f64>,
    /// Index of the active waypoint in `waypoints_m`.
    pub active_waypoint: usize,
    /// Position of the active waypoint, metres.
    pub active_waypoint_m: [f64; 3],
    /// Distance from the vehicle to the active waypoint, metres.
    pub distance_to_waypoint_m: f64,
    /// All waypoints of the task. Logged only when the list changes; the
    /// reader carries it forward, so every read-back step holds the full list.
    pub waypoints_m: Vec<[f64; 3]>,
    /// Measured flap and stick angles (blimp; None in logs written before
    /// the `/blimpsim/servos` channel existed, and for the turtle).
    pub servo_angles: Option<ServoAngles>,
}

/// What happened at an event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    EpisodeStart,
    EpisodeEnd,
    /// Waypoint `index` was reached; `hit_count` counts hits in the run so far, this one included.
    WaypointHit {
        index: usize,
        hit_count: u64,
    },
    /// The turtle reached goal `index` (goals drawn so far, from 0);
    /// `hit_count` counts goals reached in the run so far, this one included.
    GoalReached {
        index: usize,
        hit_count: u64,
    },
    /// The turtle did not reach goal `index` in time and a new one was drawn.
    GoalTimedOut {
        index: usize,
    },
    Success,
    Failure {
        reason: String,
    },
}

impl EventKind {
    /// Short name, as in the JSON `kind` field.
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::EpisodeStart => "episode_start",
            EventKind::EpisodeEnd => "episode_end",
            EventKind::WaypointHit { .. } => "waypoint_hit",
            EventKind::GoalReached { .. } => "goal_reached",
            EventKind::GoalTimedOut { .. } => "goal_timed_out",
            EventKind::Success => "success",
            EventKind::Failure { .. } => "failure",
        }
    }
}

impl fmt::Display for EventKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EventKind::WaypointHit { index, hit_count } => {
                write!(f, "waypoint_hit(index={index}, hit_count={hit_count})")
            }
            EventKind::GoalReached { index, hit_count } => {
                write!(f, "goal_reached(index={index}, hit_count={hit_count})")
            }
            EventKind::GoalTimedOut { index } => write!(f, "goal_timed_out(index={index})"),
            EventKind::Failure { reason } => write!(f, "failure({reason})"),
            other => f.write_str(other.name()),
        }
    }
}

/// An episode event at a control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    pub step: u64,
    pub time_s: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

/// A log read back from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLog {
    pub metadata: RunMetadata,
    /// Steps in order. Contiguous from the first logged step unless the log
    /// is damaged: then the steps of skipped chunks are missing
    /// ([`Damage::missing_steps`]).
    pub steps: Vec<StepRecord>,
    /// Events in the order they were written.
    pub events: Vec<EventRecord>,
    /// True when the file did not end with a complete MCAP footer (e.g. the
    /// process was killed): everything up to the last complete chunk was read.
    pub truncated: bool,
    /// What the reader found damaged and skipped (empty for an intact file).
    pub damage: Damage,
}

impl RunLog {
    /// A log with no steps or events yet, as a writer starts it.
    pub fn new(metadata: RunMetadata) -> Self {
        RunLog { metadata, steps: Vec::new(), events: Vec::new(), truncated: false, damage: Damage::default() }
    }

    /// Complete, truncated (a killed writer) or damaged.
    pub fn integrity(&self) -> Integrity {
        if self.damage.is_damaged() {
            Integrity::Damaged
        } else if self.truncated {
            Integrity::Truncated
        } else {
            Integrity::Complete
        }
    }
}

/// How much of a log could be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrity {
    /// Every record checked out and the file ends with its footer.
    Complete,
    /// The file ends early (a killed writer): every complete chunk was read,
    /// nothing is damaged.
    Truncated,
    /// Something failed a check (CRC, decompression, record structure): the
    /// damaged chunks were skipped, the rest was read. It may also be truncated.
    Damaged,
}

/// An inclusive range of step indices; `last = None` means "to the end of
/// the run" (a range after the last step that survived).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct StepRange {
    pub first: u64,
    pub last: Option<u64>,
}

impl fmt::Display for StepRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.last {
            Some(l) if l == self.first => write!(f, "{l}"),
            Some(l) => write!(f, "{}-{l}", self.first),
            None => write!(f, "{}-end", self.first),
        }
    }
}

/// One chunk the reader could not use.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SkippedChunk {
    /// Byte offset of the chunk record in the file.
    pub offset: u64,
    /// Why it was skipped, e.g. "CRC mismatch".
    pub reason: String,
}

/// Damage found while reading a log.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct Damage {
    /// Chunks skipped, in file order.
    pub skipped_chunks: Vec<SkippedChunk>,
    /// Damage outside the chunks' messages (the summary section, the footer,
    /// bytes between records, the data-section CRC), one line each.
    pub other: Vec<String>,
    /// Step ranges lost with the skipped chunks: gaps between the steps that
    /// survived (a loss after the last surviving step shows only in a re-run).
    pub missing_steps: Vec<StepRange>,
}

impl Damage {
    pub fn is_damaged(&self) -> bool {
        !self.skipped_chunks.is_empty() || !self.other.is_empty()
    }
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts: Vec<String> = Vec::new();
        if !self.skipped_chunks.is_empty() {
            parts.push(format!("{} chunk(s) skipped", self.skipped_chunks.len()));
        }
        if !self.missing_steps.is_empty() {
            let r: Vec<String> = self.missing_steps.iter().map(|r| r.to_string()).collect();
            parts.push(format!("steps {} missing", r.join(", ")));
        }
        if !self.other.is_empty() {
            parts.push(format!("{} other problem(s)", self.other.len()));
        }
        f.write_str(&parts.join(", "))
    }
}
