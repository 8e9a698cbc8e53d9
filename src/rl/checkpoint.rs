//! Checkpoints of the PPO learner: the full training state (networks, Adam
//! moments, normaliser, metrics) in one libtorch file with a JSON `meta`
//! entry, written atomically so a crash keeps the previous checkpoint.

use super::adam::Adam;
use super::buffer::to_f32;
use super::nets::Net;
use super::ppo::{EpochMetrics, ObsNormalizer, Ppo, PpoConfig, PpoError, RunInfo};
use crate::env::EnvKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tch::{Kind, Tensor};

/// Everything besides the tensors that a checkpoint stores.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub format: u32,
    pub config_toml: String,
    pub run: RunInfo,
    pub epochs_done: usize,
    pub actor_adam_steps: i64,
    pub critic_adam_steps: i64,
    pub normalizer: Option<ObsNormalizer>,
    /// The value targets' statistics (the identity in checkpoints from
    /// before value normalisation).
    #[serde(default)]
    pub value_stats: super::value_norm::ValueStats,
    pub metrics: Vec<EpochMetrics>,
    pub sim_s: f64,
    pub update_s: f64,
    pub wall_s: f64,
}

/// The `meta` entry's version, shared with the torch-free policy reader.
pub const CHECKPOINT_FORMAT: u32 = crate::policy::META_FORMAT;

impl Ppo {
    fn meta(&self) -> CheckpointMeta {
        CheckpointMeta {
            format: CHECKPOINT_FORMAT,
            config_toml: self.cfg.to_toml(),
            run: self.run.clone(),
            epochs_done: self.epochs_done,
            actor_adam_steps: self.actor_opt.steps,
            critic_adam_steps: self.critic_opt.steps,
            normalizer: self.normalizer.clone(),
            value_stats: self.value_stats,
            metrics: self.metrics.clone(),
            sim_s: self.sim_s,
            update_s: self.update_s,
            wall_s: self.wall_s,
        }
    }

    /// Writes the full training state to `path` atomically (temp + rename).
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), PpoError> {
        let meta = serde_json::to_vec(&self.meta())
            .map_err(|e| PpoError::Checkpoint { path: path.display().to_string(), message: e.to_string() })?;
        let named = [
            ("actor", self.actor.flat.shallow_clone()),
            ("critic", self.critic.flat.shallow_clone()),
            ("actor_m", self.actor_opt.m.shallow_clone()),
            ("actor_v", self.actor_opt.v.shallow_clone()),
            ("critic_m", self.critic_opt.m.shallow_clone()),
            ("critic_v", self.critic_opt.v.shallow_clone()),
            ("meta", Tensor::of_slice(&meta)),
        ];
        write_atomically(path, |tmp| Tensor::save_multi(&named, tmp))
    }

    /// Restores a learner from a checkpoint file.
    pub fn load_checkpoint(path: &Path) -> Result<Self, PpoError> {
        let (meta, tensors) = read_checkpoint(path)?;
        let bad = |message: String| PpoError::Checkpoint { path: path.display().to_string(), message };
        let env = match meta.run.env.as_str() {
            "blimp" => EnvKind::Blimp,
            "turtle" => EnvKind::Turtle,
            other => return Err(bad(format!("unknown environment '{other}'"))),
        };
        let cfg = PpoConfig::from_toml_str(env, &meta.config_toml, &path.display().to_string())?;
        let mut ppo = Ppo::new(cfg, meta.run.clone())?;
        let get = |name: &str, n: usize| -> Result<Vec<f32>, PpoError> {
            let t = tensors
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, t)| t)
                .ok_or_else(|| bad(format!("no tensor '{name}'")))?;
            if t.kind() != Kind::Float || t.numel() != n {
                return Err(bad(format!("tensor '{name}' has {} {:?} values, expected {n} f32", t.numel(), t.kind())));
            }
            Ok(to_f32(t))
        };
        let (na, nc) = (ppo.actor.shape.num_params(), ppo.critic.shape.num_params());
        ppo.actor = Net::from_flat(ppo.actor.shape.clone(), &get("actor", na)?).map_err(bad)?;
        ppo.critic = Net::from_flat(ppo.critic.shape.clone(), &get("critic", nc)?).map_err(bad)?;
        ppo.actor_opt = Adam::with_moments(
            Tensor::of_slice(&get("actor_m", na)?),
            Tensor::of_slice(&get("actor_v", na)?),
            meta.actor_adam_steps,
        );
        ppo.critic_opt = Adam::with_moments(
            Tensor::of_slice(&get("critic_m", nc)?),
            Tensor::of_slice(&get("critic_v", nc)?),
            meta.critic_adam_steps,
        );
        ppo.refresh_acting_copies();
        ppo.normalizer = meta.normalizer;
        ppo.value_stats = meta.value_stats;
        ppo.epochs_done = meta.epochs_done;
        ppo.metrics = meta.metrics;
        ppo.sim_s = meta.sim_s;
        ppo.update_s = meta.update_s;
        ppo.wall_s = meta.wall_s;
        Ok(ppo)
    }
}

/// Reads a checkpoint (or policy) file: its metadata and named tensors.
pub fn read_checkpoint(path: &Path) -> Result<(CheckpointMeta, Vec<(String, Tensor)>), PpoError> {
    let bad = |message: String| PpoError::Checkpoint { path: path.display().to_string(), message };
    if !path.is_file() {
        return Err(bad("no such file".into()));
    }
    let tensors = Tensor::load_multi(path)
        .map_err(|e| bad(format!("not a readable checkpoint ({})", first_line(&e.to_string()))))?;
    let meta_t =
        tensors.iter().find(|(k, _)| k == "meta").map(|(_, t)| t).ok_or_else(|| bad("no 'meta' entry".into()))?;
    if meta_t.kind() != Kind::Uint8 || meta_t.dim() != 1 {
        return Err(bad("bad 'meta' entry (not a byte vector)".into()));
    }
    let bytes = Vec::<u8>::from(meta_t);
    let meta: CheckpointMeta = serde_json::from_slice(&bytes).map_err(|e| bad(format!("bad metadata: {e}")))?;
    if meta.format != CHECKPOINT_FORMAT {
        return Err(bad(format!("format {} (this build reads {CHECKPOINT_FORMAT})", meta.format)));
    }
    Ok((meta, tensors))
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s)
}

/// Writes through `write(tmp)` then renames onto `path`, so a reader never
/// sees a half-written file and a crash keeps the previous version.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), tch::TchError>) -> Result<(), PpoError> {
    let tmp: PathBuf = path.with_extension(format!("tmp{}", std::process::id()));
    write(&tmp).map_err(|e| PpoError::Checkpoint { path: tmp.display().to_string(), message: e.to_string() })?;
    std::fs::rename(&tmp, path).map_err(|source| PpoError::Io {
        what: "renaming checkpoint",
        path: path.display().to_string(),
        source,
    })
}
