//! Loading, checking and deriving from a [`PpoConfig`] (the struct and
//! its presets, every hyperparameter with its default, are in
//! [`super::ppo`]): a TOML file merged over a preset, checks whose messages
//! name the key, the learning-rate schedule and the network shapes.

use super::ppo::PpoConfig;
use crate::env::api::EnvError;
use crate::env::EnvKind;
use crate::policy::NetShape;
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

impl PpoConfig {
    /// Parses a TOML file's text: `preset` picks the defaults, every other
    /// key overrides one; unknown keys are an error.
    pub fn from_toml_str(env: EnvKind, text: &str, path: &str) -> Result<Self, PpoError> {
        let err = |message: String| PpoError::Config { path: path.to_string(), message };
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| err(e.to_string()))?;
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
        Ok(())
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
