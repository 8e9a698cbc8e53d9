//! Every hyperparameter of a training run ([`PpoConfig`]) and its
//! presets, loading a TOML file merged over a preset, checks whose messages
//! name the key, the learning-rate schedule and the network shapes.

use super::health::HealthRules;
use crate::env::api::EnvError;
use crate::env::blimp_task::{RewardVariant, TrainingConditions};
use crate::env::EnvKind;
use crate::policy::NetShape;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    #[error("config {path}: {message}")]
    Config { path: String, message: String },
    #[error("checkpoint {path}: {message}")]
    Checkpoint { path: String, message: String },
    #[error("cannot resume {dir}: {message}")]
    Resume { dir: String, message: String },
    #[error("{what} {path}: {source}")]
    Io { what: &'static str, path: String, source: std::io::Error },
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
}

/// How an episode ends in training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeMode {
    /// The paper's: the first waypoint hit (turtle: goal) ends the episode.
    TerminateOnHit,
    /// Waypoints cycle (turtle: a new goal is drawn) until the time limit.
    Cyclic,
}

/// How the critic's targets are scaled (see [`PpoConfig::value_norm`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueNorm {
    /// The critic regresses the targets in reward units.
    Off,
    /// The critic regresses (target - mean) / std with running statistics
    /// of the targets; V = mean + std x output.
    Running,
    /// `running` whose last layer is rescaled whenever the statistics
    /// change, so V is unchanged by the change (PopArt, van Hasselt et al.
    /// 2016: adaptive rescaling that preserves the outputs).
    Popart,
}

/// The forward pass of the rollouts (see [`PpoConfig::rollout_forward`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RolloutForward {
    Rust,
    Libtorch,
}

/// Every hyperparameter of a training run. Defaults: the paper's table for
/// the environment ([`PpoConfig::paper`]); `preset = "original"` gives the
/// authors' stored values ([`PpoConfig::original`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// "paper" or "original": the defaults the other keys override.
    pub preset: String,
    // --- environment-facing ---
    pub episode_mode: EpisodeMode,
    /// Blimp tracking reward: "paper" (the text) or "original" (+14 offset).
    pub reward_variant: RewardVariant,
    /// Blimp: reward added on a failure (ground, divergence, envelope).
    pub failure_penalty: f64,
    /// Blimp: farther than this from the waypoint fails the episode, m.
    pub envelope_m: f64,
    /// Blimp: the conditions each episode draws (see [`TrainingConditions`]).
    pub randomize_conditions: TrainingConditions,
    /// Blimp: the cap on the applied |thrust| in training (1: the full
    /// range, as the original trained; 0.4: the coil test's cap).
    pub training_thrust_max: f64,
    /// Blimp: the value of the paper's Delta rule 4 (+1 while agent and
    /// controller tilt the servo the same way; 0 drops it, a probe).
    pub agreement_bonus: f64,
    // --- rollout ---
    pub num_envs: usize,
    /// Steps per environment over the whole run (N_step).
    pub steps_per_env: u64,
    /// Steps per environment per epoch (N_epoch).
    pub epoch_steps: usize,
    // --- PPO ---
    pub gamma: f64,
    pub gae_lambda: f64,
    pub clip_coef: f64,
    /// Passes over the buffer per epoch (N_update).
    pub update_epochs: usize,
    pub minibatch_size: usize,
    /// Approximate-KL threshold (inf disables the early stop).
    pub target_kl: f64,
    /// The stop triggers above `kl_factor * target_kl` (original: 1.5).
    pub kl_factor: f64,
    pub norm_adv: bool,
    /// Every reward is multiplied by this before the advantages and the
    /// value targets (metrics.csv's returns stay in reward units).
    pub reward_scale: f64,
    /// Value-target normalisation: "off", "running" or "popart". Returns of
    /// order 10^3 against a critic whose Adam step is about its learning
    /// rate saturate its tanh layers (the dead critic of review-ppo.md 3.1).
    pub value_norm: ValueNorm,
    /// The statistics' update per epoch: mean <- (1 - rate) mean + rate x
    /// the epoch's target mean (likewise the second moment); 1 follows each
    /// epoch's targets.
    pub value_norm_rate: f64,
    pub ent_coef: f64,
    pub max_grad_norm: f64,
    pub pi_lr: f64,
    pub v_lr: f64,
    /// Both learning rates reach this at the last epoch (geometric decay).
    pub lr_final: f64,
    pub recompute_advantages: bool,
    pub reset_optimizer_each_epoch: bool,
    pub normalize_observations: bool,
    // --- networks ---
    pub actor_lstm: usize,
    pub actor_hidden: Vec<usize>,
    pub critic_lstm: usize,
    pub critic_hidden: Vec<usize>,
    pub log_sigma_init: f64,
    /// Gain of the actor's last layer (times tanh's 5/3, Xavier normal).
    pub last_layer_gain: f64,
    /// Gain of the critic's last layer, the same way (0.425 gives the
    /// original's N(0, 1/196) for 196 units; 0 starts the critic at V = 0).
    pub critic_head_gain: f64,
    // --- compute ---
    /// Which forward pass acts in the rollouts: "rust" (the plain-Rust
    /// networks that fly the policies) or "libtorch" (the networks' own,
    /// which trained the bundled agents: it reproduces their metrics.csv).
    /// The two agree to about 1e-7, so runs differ only by that much.
    pub rollout_forward: RolloutForward,
    /// libtorch intra-op threads (1 measured fastest for these sizes).
    pub torch_threads: usize,
    /// Threads stepping the environments (0: all cores).
    pub env_threads: usize,
    /// 2: the actor's update pass runs beside the critic's next one (the
    /// same numbers as 1, in less wall time on two cores).
    pub update_threads: usize,
    // --- judging the run ---
    /// The learning-health rules (`[health]`, [`HealthRules`]): they warn,
    /// and stop a `--strict` run, but change no number of the training.
    pub health: HealthRules,
}

impl PpoConfig {
    /// The paper's table.
    pub fn paper(env: EnvKind) -> Self {
        let blimp = env == EnvKind::Blimp;
        Self {
            preset: "paper".into(),
            // The paper ends an episode on the first hit. For the blimp that
            // pays for lingering: the Delta rule-4 bonus (+10 a step while
            // agent and controller tilt the servo alike) is worth up to
            // 10 / (1 - gamma) = 1000 against the 500 of a hit, and the
            // terminate-on-hit agent learned to delay its hits. Cyclic
            // waypoints remove that incentive and trained the better blimp
            // agents (docs/training.md); the turtle keeps the paper's mode.
            episode_mode: if blimp { EpisodeMode::Cyclic } else { EpisodeMode::TerminateOnHit },
            reward_variant: RewardVariant::Paper,
            failure_penalty: if blimp { -100.0 } else { 0.0 },
            envelope_m: 173.2,
            training_thrust_max: 1.0,
            agreement_bonus: 1.0,
            randomize_conditions: TrainingConditions::Nominal,
            num_envs: if blimp { 7 } else { 8 },
            steps_per_env: if blimp { 86_400 } else { 50_000 },
            epoch_steps: if blimp { 1920 } else { 1000 },
            gamma: if blimp { 0.99 } else { 0.999 },
            gae_lambda: if blimp { 0.9 } else { 0.95 },
            clip_coef: 0.2,
            update_epochs: 20,
            minibatch_size: if blimp { 128 } else { 100 },
            target_kl: if blimp { 0.03 } else { f64::INFINITY },
            kl_factor: 1.5,
            norm_adv: true,
            reward_scale: 1.0,
            value_norm: ValueNorm::Off,
            value_norm_rate: 1.0,
            ent_coef: 0.0,
            max_grad_norm: 0.5,
            pi_lr: 5e-5,
            v_lr: 1e-4,
            lr_final: 1e-5,
            recompute_advantages: false,
            reset_optimizer_each_epoch: false,
            normalize_observations: false,
            actor_lstm: if blimp { 64 } else { 24 },
            actor_hidden: if blimp { vec![64, 64, 64] } else { vec![24, 24] },
            critic_lstm: if blimp { 196 } else { 64 },
            critic_hidden: if blimp { vec![196, 196, 196] } else { vec![64, 64] },
            log_sigma_init: -1.0,
            last_layer_gain: 0.01,
            critic_head_gain: 0.6,
            rollout_forward: RolloutForward::Rust,
            torch_threads: 1,
            env_threads: 0,
            update_threads: 2,
            health: HealthRules::default(),
        }
    }

    /// The authors' stored configs: clip 0.5, target KL 0.02 (blimp), the
    /// optimiser rebuilt every epoch, advantages recomputed every pass, no
    /// advantage normalisation, the original reward.
    pub fn original(env: EnvKind) -> Self {
        let blimp = env == EnvKind::Blimp;
        Self {
            preset: "original".into(),
            clip_coef: 0.5,
            target_kl: if blimp { 0.02 } else { f64::INFINITY },
            recompute_advantages: true,
            reset_optimizer_each_epoch: true,
            norm_adv: false,
            reward_variant: RewardVariant::Original,
            failure_penalty: 0.0,
            ..Self::paper(env)
        }
    }
}

/// Keys every config that `train` has written names (its config.toml, a
/// checkpoint's): a file with all of them is a complete config of its
/// time, and a key it lacks was added later.
const WRITTEN_BEFORE_KEYS: &[&str] = &[
    "preset",
    "episode_mode",
    "num_envs",
    "steps_per_env",
    "epoch_steps",
    "gamma",
    "gae_lambda",
    "clip_coef",
    "update_epochs",
    "minibatch_size",
    "target_kl",
    "kl_factor",
    "norm_adv",
    "ent_coef",
    "max_grad_norm",
    "pi_lr",
    "v_lr",
    "lr_final",
    "recompute_advantages",
    "reset_optimizer_each_epoch",
    "normalize_observations",
    "actor_lstm",
    "actor_hidden",
    "critic_lstm",
    "critic_hidden",
    "log_sigma_init",
    "last_layer_gain",
];

/// For a complete config written before they existed, the keys added
/// since with the values that do what the trainer did then (a preset's
/// value may differ): a bundled run's config.toml and an old checkpoint
/// read as what they ran.
fn legacy_values() -> toml::Table {
    let mut t = toml::Table::new();
    t.insert("critic_head_gain".into(), toml::Value::Float(0.6));
    t.insert("reward_scale".into(), toml::Value::Float(1.0));
    t.insert("value_norm".into(), toml::Value::String("off".into()));
    t
}

impl PpoConfig {
    /// Parses a TOML file's text: `preset` picks the defaults, every other
    /// key overrides one; unknown keys are an error.
    pub fn from_toml_str(env: EnvKind, text: &str, path: &str) -> Result<Self, PpoError> {
        let err = |message: String| PpoError::Config { path: path.to_string(), message };
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| err(e.to_string()))?;
        if WRITTEN_BEFORE_KEYS.iter().all(|k| table.contains_key(*k)) {
            for (k, v) in legacy_values() {
                table.entry(k).or_insert(v);
            }
        }
        let base = match table.get("preset") {
            None => Self::paper(env),
            Some(toml::Value::String(s)) if s == "paper" => Self::paper(env),
            Some(toml::Value::String(s)) if s == "original" => Self::original(env),
            Some(v) => return Err(err(format!("preset = {v}: expected \"paper\" or \"original\""))),
        };
        let mut merged = toml::Table::try_from(&base).map_err(|e| err(e.to_string()))?;
        for (k, v) in table {
            merged.insert(k, v);
        }
        let cfg: Self = merged.try_into().map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        cfg.validate().map_err(err)?;
        Ok(cfg)
    }

    pub fn load(env: EnvKind, path: &Path) -> Result<Self, PpoError> {
        let text = std::fs::read_to_string(path).map_err(|source| PpoError::Io {
            what: "reading config",
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(env, &text, &path.display().to_string())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, n: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{n} must be positive, got {v}"))
            }
        };
        pos(self.pi_lr, "pi_lr")?;
        pos(self.v_lr, "v_lr")?;
        pos(self.lr_final, "lr_final")?;
        pos(self.clip_coef, "clip_coef")?;
        pos(self.max_grad_norm, "max_grad_norm")?;
        pos(self.envelope_m, "envelope_m")?;
        pos(self.reward_scale, "reward_scale")?;
        if !(self.value_norm_rate > 0.0 && self.value_norm_rate <= 1.0) {
            return Err(format!("value_norm_rate = {}: expected a value in (0, 1]", self.value_norm_rate));
        }
        if !(self.critic_head_gain.is_finite() && self.critic_head_gain >= 0.0) {
            return Err(format!("critic_head_gain = {}: expected a finite value >= 0", self.critic_head_gain));
        }
        if !self.agreement_bonus.is_finite() {
            return Err(format!("agreement_bonus = {}: must be finite", self.agreement_bonus));
        }
        if !(self.training_thrust_max > 0.0 && self.training_thrust_max <= 1.0) {
            return Err(format!("training_thrust_max = {}: expected a value in (0, 1]", self.training_thrust_max));
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return Err("gamma and gae_lambda must be in [0, 1]".into());
        }
        if self.target_kl.is_nan() || self.target_kl <= 0.0 || self.kl_factor.is_nan() || self.kl_factor <= 0.0 {
            return Err("target_kl and kl_factor must be positive (inf disables the stop)".into());
        }
        if self.num_envs == 0 || self.epoch_steps == 0 || self.update_epochs == 0 || self.minibatch_size == 0 {
            return Err("num_envs, epoch_steps, update_epochs and minibatch_size must be at least 1".into());
        }
        if self.steps_per_env < self.epoch_steps as u64 {
            return Err(format!(
                "steps_per_env {} is less than one epoch ({} steps)",
                self.steps_per_env, self.epoch_steps
            ));
        }
        if self.actor_lstm == 0
            || self.critic_lstm == 0
            || self.actor_hidden.contains(&0)
            || self.critic_hidden.contains(&0)
        {
            return Err("network sizes must be at least 1".into());
        }
        if !self.failure_penalty.is_finite() || !self.ent_coef.is_finite() || !self.log_sigma_init.is_finite() {
            return Err("failure_penalty, ent_coef and log_sigma_init must be finite".into());
        }
        if self.torch_threads == 0 {
            return Err("torch_threads must be at least 1".into());
        }
        if !(1..=2).contains(&self.update_threads) {
            return Err(format!("update_threads = {}: expected 1 or 2", self.update_threads));
        }
        self.health.validate()
    }

    pub fn epochs(&self) -> usize {
        (self.steps_per_env / self.epoch_steps as u64) as usize
    }

    /// Learning rate of `epoch` (0-based) decaying geometrically from `lr0`
    /// to `lr_final` at the last epoch.
    pub fn lr_at(&self, lr0: f64, epoch: usize) -> f64 {
        let n = self.epochs();
        if n <= 1 {
            return lr0;
        }
        let decay = (self.lr_final / lr0).powf(1.0 / (n - 1) as f64);
        lr0 * decay.powi(epoch as i32)
    }

    pub fn actor_shape(&self, obs_dim: usize, act_dim: usize) -> NetShape {
        NetShape {
            input: obs_dim,
            lstm: self.actor_lstm,
            hidden: self.actor_hidden.clone(),
            output: act_dim,
            log_sigma: true,
        }
    }
    pub fn critic_shape(&self, obs_dim: usize) -> NetShape {
        NetShape {
            input: obs_dim,
            lstm: self.critic_lstm,
            hidden: self.critic_hidden.clone(),
            output: 1,
            log_sigma: false,
        }
    }
}
