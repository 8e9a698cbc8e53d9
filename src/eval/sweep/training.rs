//! Training variants of the ablation sweeps ("train what they compare"),
//! cached by a hash of everything that defines them:
//! `POLICY_CACHE/<hash>/` holds `sweep-spec.json` (the spec that was hashed)
//! and whatever the trainer wrote. A directory appears under its final name
//! only once training finished (it is trained in `<hash>.partial-<pid>` and
//! renamed), so an interrupted training is never mistaken for a policy.
//!
//! The trainer is reached through one seam, a [`Trainer`]: a function of
//! the training spec and an output directory ([`train_policy`] in process,
//! or the training binary run with [`TrainRequest::args`]).

use super::SweepError;
use crate::env::blimp_task::TrainingConditions;
use crate::env::mixer::QDistribution;
use crate::eval::controllers::{ControllerKind, EnvKind};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A `[training.NAME]` table of a sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingVariant {
    /// The training q distribution: "const:Q", "uniform:A,B" or "beta:A,B"
    /// [default: the paper's U(0, 1)].
    #[serde(default = "default_q")]
    pub q: QDistribution,
    /// Random mean wind per training episode (the paper's ablation: +-1 m/s
    /// horizontal, +-0.1 m/s vertical) [default: calm, as the paper recommends].
    #[serde(default)]
    pub wind: bool,
    /// Random buoyancy in [0.9, 1.1] per episode [default: false].
    #[serde(default)]
    pub random_buoyancy: bool,
    /// Training seed.
    #[serde(default)]
    pub seed: u64,
    /// Environment steps [default: the trainer's].
    pub total_steps: Option<u64>,
    /// Further trainer settings, passed through as given (and hashed).
    #[serde(default)]
    pub ppo: toml::Table,
}

fn default_q() -> QDistribution {
    QDistribution::Uniform { low: 0.0, high: 1.0 }
}

impl TrainingVariant {
    pub fn validate(&self, key: &str) -> Result<(), SweepError> {
        if self.total_steps == Some(0) {
            return Err(SweepError::config(&format!("{key}.total_steps"), "must be at least 1"));
        }
        Ok(())
    }
}

/// Everything a training run depends on: the variant plus the environment
/// and the base controller the agent is trained with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingSpec {
    /// Bumped when the meaning of a field changes, so old caches are not reused.
    pub schema: u32,
    pub env: EnvKind,
    /// hinf-ppo, pid-ppo or none (pure agent).
    pub controller: ControllerKind,
    pub variant: String,
    pub q: QDistribution,
    pub wind: bool,
    pub random_buoyancy: bool,
    pub seed: u64,
    pub total_steps: Option<u64>,
    pub ppo: toml::Table,
    /// The plant trained on; None (and left out of the hash, so caches of
    /// physical-plant policies stay valid) for the physical plant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<crate::physics::plant::PlantSpec>,
}

/// 2: the blimp trains in cyclic episodes by default; wind, random
/// buoyancy and PPO overrides reach the trainer.
pub const TRAINING_SCHEMA: u32 = 2;

impl TrainingSpec {
    pub fn new(env: EnvKind, controller: ControllerKind, name: &str, v: &TrainingVariant) -> Self {
        Self {
            schema: TRAINING_SCHEMA,
            env,
            controller,
            variant: name.to_string(),
            q: v.q,
            wind: v.wind,
            random_buoyancy: v.random_buoyancy,
            seed: v.seed,
            total_steps: v.total_steps,
            ppo: v.ppo.clone(),
            plant: None,
        }
    }

    /// The same spec on `model`'s plant (the sweep's).
    pub fn on_plant(mut self, model: &Path) -> Self {
        use crate::physics::plant::PlantSpec;
        self.plant = match PlantSpec::from_model_path(model) {
            PlantSpec::Physical => None,
            other => Some(other),
        };
        self
    }

    /// The cache key: SHA-256 (first 16 hex digits) of the canonical JSON
    /// of the spec without its variant name, so renaming a variant reuses
    /// its policy. serde_json's maps are sorted, so key order in the file
    /// does not matter.
    pub fn hash(&self) -> String {
        let mut v = serde_json::to_value(self).expect("a training spec serialises");
        if let Some(o) = v.as_object_mut() {
            o.remove("variant");
        }
        let digest = Sha256::digest(v.to_string().as_bytes());
        digest[..8].iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// A training function: trains `spec` and writes the policy into `out_dir`
/// (which exists and is empty). Returns a message on failure.
pub type Trainer<'a> = &'a (dyn Fn(&TrainingSpec, &Path) -> Result<(), String> + Sync);

/// What training one spec asks of the trainer: `blimpsim train`'s options.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRequest {
    pub env: EnvKind,
    /// hinf, pid or none.
    pub base: ControllerKind,
    pub q: QDistribution,
    pub steps_per_env: Option<u64>,
    pub seed: u64,
    /// `requested.toml` in the output directory.
    pub config: PathBuf,
    pub out: PathBuf,
}

impl TrainRequest {
    /// The request for `spec` into `out_dir`. The variant becomes a trainer
    /// config (`requested.toml` in `out_dir`, written here): the default
    /// preset's settings, its training conditions (wind, random buoyancy) and its
    /// `ppo` overrides, which the trainer validates (an unknown key is an
    /// error naming it).
    pub fn prepare(spec: &TrainingSpec, out_dir: &Path) -> Result<Self, String> {
        let base = match spec.controller {
            ControllerKind::HinfPpo => ControllerKind::Hinf,
            ControllerKind::PidPpo => ControllerKind::Pid,
            _ => ControllerKind::None,
        };
        let mut table = spec.ppo.clone();
        if spec.wind || spec.random_buoyancy {
            let conditions = TrainingConditions::from_flags(spec.wind, spec.random_buoyancy);
            let value = toml::Value::try_from(conditions).map_err(|e| e.to_string())?;
            table.insert("randomize_conditions".into(), value);
        }
        let config = out_dir.join("requested.toml");
        let text = format!(
            "# training variant '{}' of a sweep\n{}",
            spec.variant,
            toml::to_string(&table).map_err(|e| e.to_string())?
        );
        std::fs::write(&config, text).map_err(|e| format!("writing {}: {e}", config.display()))?;
        let envs = if spec.env == EnvKind::Blimp { 7 } else { 8 };
        Ok(Self {
            env: spec.env,
            base,
            q: spec.q,
            steps_per_env: spec.total_steps.map(|t| t / envs),
            seed: spec.seed,
            config,
            out: out_dir.to_path_buf(),
        })
    }

    /// The command line of `blimpsim train` (and `blimpsim-train train`) for it.
    pub fn args(&self) -> Vec<std::ffi::OsString> {
        let mut a: Vec<std::ffi::OsString> =
            ["train", "--env", self.env.as_str(), "--base", self.base.as_str()].into_iter().map(Into::into).collect();
        a.extend(["--q-dist".into(), self.q.to_string().into()]);
        if let Some(n) = self.steps_per_env {
            a.extend(["--steps-per-env".into(), n.to_string().into()]);
        }
        a.extend(["--seed".into(), self.seed.to_string().into()]);
        a.extend(["--config".into(), self.config.clone().into_os_string()]);
        a.extend(["--out".into(), self.out.clone().into_os_string()]);
        a
    }
}

/// The in-process trainer: `eval::train::train` writing its policy into
/// `out_dir`, the directory `fly --policy` reads. (The `blimpsim` binary
/// runs `blimpsim-train` with [`TrainRequest::args`] instead, so that it
/// never loads libtorch itself.)
#[cfg(feature = "rl")]
pub fn train_policy(spec: &TrainingSpec, out_dir: &Path) -> Result<(), String> {
    let r = TrainRequest::prepare(spec, out_dir)?;
    let opts = crate::eval::train::TrainOptions {
        env: r.env,
        base: r.base,
        q_dist: r.q,
        envs: None,
        steps_per_env: r.steps_per_env,
        seed: r.seed,
        config: Some(r.config),
        out: r.out,
        resume: false,
        model: spec.plant.clone().unwrap_or_default().model_path(),
        preset: None,
        strict: false,
    };
    crate::eval::train::train(&opts, |_, _, _| {}).map(|_| ()).map_err(|e| format!("{e:#}"))
}

/// Trains every spec not yet in `cache` (in order, one at a time: training
/// uses all cores itself) and returns the policy directory of each.
pub fn ensure_policies(
    specs: &[TrainingSpec],
    cache: &Path,
    trainer: Trainer<'_>,
    mut on_train: impl FnMut(&TrainingSpec, &Path),
) -> Result<Vec<PathBuf>, SweepError> {
    if !specs.is_empty() {
        std::fs::create_dir_all(cache).map_err(|e| SweepError::io(cache, e))?;
    }
    let mut out = Vec::new();
    for spec in specs {
        let dir = cache.join(spec.hash());
        if !dir.is_dir() {
            on_train(spec, &dir);
            let partial = cache.join(format!("{}.partial-{}", spec.hash(), std::process::id()));
            if partial.exists() {
                std::fs::remove_dir_all(&partial).map_err(|e| SweepError::io(&partial, e))?;
            }
            std::fs::create_dir_all(&partial).map_err(|e| SweepError::io(&partial, e))?;
            let json = serde_json::to_string_pretty(spec).expect("a training spec serialises") + "\n";
            if let Err(message) = trainer(spec, &partial) {
                let _ = std::fs::remove_dir_all(&partial);
                return Err(SweepError::Training {
                    variant: spec.variant.clone(),
                    controller: spec.controller.as_str().into(),
                    message,
                });
            }
            let meta = partial.join("sweep-spec.json");
            std::fs::write(&meta, json).map_err(|e| SweepError::io(&meta, e))?;
            if let Err(e) = std::fs::rename(&partial, &dir) {
                // Another process finished the same spec first: use its policy.
                if !dir.is_dir() {
                    return Err(SweepError::io(&dir, e));
                }
                let _ = std::fs::remove_dir_all(&partial);
            }
        }
        out.push(dir);
    }
    Ok(out)
}
