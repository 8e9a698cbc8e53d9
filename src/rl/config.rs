//! Every hyperparameter of a training run ([`PpoConfig`]) and its
//! presets, loading a TOML file merged over a preset, checks whose messages
//! name the key, the learning-rate schedule and the network shapes.

use super::health::HealthRules;
use crate::env::api::EnvError;
use crate::env::blimp_task::{RewardVariant, TrainingConditions};
use crate::env::EnvKind;
use crate::physics::BuoyancyRule;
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
    /// As the authors trained each agent: cyclic under the PID base (their
    /// PID agent's `test_mode`), terminate-on-hit under any other.
    ByBase,
}

/// What the actor's advantage is (see [`PpoConfig::advantage`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Advantage {
    /// GAE: sum_k (gamma lambda)^k delta_{t+k}, the lambda-return minus V.
    Gae,
    /// The lambda-return itself, no state baseline (the authors' code,
    /// RLY/buffer.py:75-79); with normalisation over the buffer its mean
    /// is the only baseline.
    LambdaReturn,
}

/// What the critic regresses (see [`PpoConfig::value_target`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueTarget {
    /// The lambda-return (GAE + V).
    LambdaReturn,
    /// The discounted reward-to-go, bootstrapped with V where a path is
    /// cut (the authors' code, RLY/buffer.py:101-105).
    RewardToGo,
}

/// Over what the advantages are normalised (see [`PpoConfig::norm_adv`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdvNormScope {
    /// Each minibatch (CleanRL's).
    Minibatch,
    /// The whole epoch's buffer, once (the authors' code, RLY/buffer.py:113).
    Buffer,
}

/// What a minibatch above the KL threshold does (see [`PpoConfig::kl_rule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KlRule {
    /// The actor stops for the rest of the epoch; KL by the k3 estimator
    /// mean((r - 1) - log r) (CleanRL's).
    StopEpoch,
    /// That minibatch's step is skipped and the pass goes on; KL by the k1
    /// estimator mean(log pi_old - log pi) (the authors' code,
    /// RLY/my_ppo.py:140, 163-171).
    SkipMinibatch,
}

/// Which form of the Delta rule 5 a blimp agent is trained with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule5Choice {
    /// The paper's (H-infinity) form for every base.
    Hinf,
    /// The base controller's own (the authors' code: the PID form under PID).
    ByBase,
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

/// How the critic's minibatch steps are computed (see [`PpoConfig::critic_update`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CriticUpdate {
    Libtorch,
    Rust,
}

/// How the actor's minibatch steps are computed (see [`PpoConfig::actor_update`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorUpdate {
    Libtorch,
    Rust,
}

/// Every hyperparameter of a training run. A preset gives them all
/// ([`PpoConfig::preset`]: `original`, `paper`, `default`); a TOML file
/// overrides any of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// "original", "paper" or "default": the defaults the other keys override.
    pub preset: String,
    // --- environment-facing ---
    pub episode_mode: EpisodeMode,
    /// Blimp tracking reward: "paper" (the text) or "original" (+14 offset).
    pub reward_variant: RewardVariant,
    /// Blimp: the tracking term from the noisy observation the agent sees
    /// next (the authors' code), not from the noise-free state.
    pub tracking_on_observation: bool,
    /// The agent observes the u and q of the step just taken, one step
    /// older than those its action is mixed with (the authors' code).
    pub observe_previous_command: bool,
    /// Blimp: the form of Delta rule 5, "hinf" or "by_base".
    pub rule5: Rule5Choice,
    /// Blimp: reward added on a failure (ground, divergence, envelope).
    pub failure_penalty: f64,
    /// Blimp: farther than this from the waypoint fails the episode, m
    /// (inf: no envelope, as the authors' env).
    pub envelope_m: f64,
    /// Blimp: the conditions each episode draws (see [`TrainingConditions`]).
    pub randomize_conditions: TrainingConditions,
    /// Blimp: the cap on the applied |thrust| in training (1: the full
    /// range, as the original trained; 0.4: the coil test's cap).
    pub training_thrust_max: f64,
    /// Blimp: the value of the paper's Delta rule 4 (+1 while agent and
    /// controller tilt the servo the same way; 0 drops it, a probe).
    pub agreement_bonus: f64,
    /// Blimp: what the training's buoyancy level 1 means. "authors_test":
    /// the helium the authors' vehicle trained with (its URDF default,
    /// which is also their test's b = 1: 1.61 N heavy on the gazebo plant,
    /// the same fraction of the weight on the physical one;
    /// gazebo-vehicle.md sections 4 and 9). "lift_ratio": neutrally
    /// buoyant, what the trainer did before this key.
    pub training_buoyancy: BuoyancyRule,
    // --- rollout ---
    pub num_envs: usize,
    /// Steps per environment over the whole run (N_step).
    pub steps_per_env: u64,
    /// Steps per environment per epoch (N_epoch).
    pub epoch_steps: usize,
    // --- PPO ---
    pub gamma: f64,
    pub gae_lambda: f64,
    /// The actor's advantage: "gae" or "lambda_return".
    pub advantage: Advantage,
    /// The critic's target: "lambda_return" or "reward_to_go".
    pub value_target: ValueTarget,
    pub clip_coef: f64,
    /// Passes over the buffer per epoch (N_update).
    pub update_epochs: usize,
    pub minibatch_size: usize,
    /// Approximate-KL threshold (inf disables the rule).
    pub target_kl: f64,
    /// The rule fires above `kl_factor * target_kl` (original: 1.5).
    pub kl_factor: f64,
    /// "stop_epoch" or "skip_minibatch".
    pub kl_rule: KlRule,
    /// Normalise the advantages (mean 0, std 1)...
    pub norm_adv: bool,
    /// ...over "minibatch" or "buffer".
    pub adv_norm_scope: AdvNormScope,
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
    /// Recompute the advantages with the critic after each of its passes
    /// (what the authors' code meant to do; there it was a no-op).
    pub recompute_advantages: bool,
    /// Rebuild both Adam optimisers every epoch (the authors' code).
    pub reset_optimizer_each_epoch: bool,
    pub normalize_observations: bool,
    // --- networks ---
    pub actor_lstm: usize,
    /// The tanh layers after the LSTM (the paper's table and the authors'
    /// code: two).
    pub actor_hidden: Vec<usize>,
    pub critic_lstm: usize,
    pub critic_hidden: Vec<usize>,
    pub log_sigma_init: f64,
    /// Gain of the actor's last layer (times tanh's 5/3, Xavier normal).
    pub last_layer_gain: f64,
    /// Gain of the critic's last layer, the same way (0.4253 gives the
    /// original's N(0, 1/196) for 196 units; 0 starts the critic at V = 0).
    pub critic_head_gain: f64,
    // --- compute ---
    /// Which forward pass acts in the rollouts: "rust" (the plain-Rust
    /// networks that fly the policies) or "libtorch" (the networks' own).
    /// The two agree to about 1e-7, so runs differ only by that much.
    pub rollout_forward: RolloutForward,
    /// libtorch intra-op threads (1 measured fastest for these sizes).
    pub torch_threads: usize,
    /// Threads stepping the environments (0: all cores).
    pub env_threads: usize,
    /// 2: the actor's update pass runs beside the critic's next one (the
    /// same numbers as 1, in less wall time on two cores).
    pub update_threads: usize,
    /// The critic's minibatch steps on "libtorch" (autograd and its Adam)
    /// or in plain "rust" (`rl::dense`: the same arithmetic with the Adam
    /// step one pass over the parameters). The two round differently, so a
    /// run is reproduced by the same choice only.
    pub critic_update: CriticUpdate,
    /// The actor's minibatch steps on "libtorch" (autograd and its Adam)
    /// or in plain "rust" (`rl::dense::DenseActor`: the clipped objective's
    /// gradient written out, the same Adam as the critic's). As
    /// `critic_update`, the two round differently.
    pub actor_update: ActorUpdate,
    // --- judging the run ---
    /// The learning-health rules (`[health]`, [`HealthRules`]): they warn,
    /// and stop a `--strict` run, but change no number of the training.
    pub health: HealthRules,
}

/// The critic head gain that gives the authors' N(0, 1/H) head for H = 196
/// hidden units: Xavier's std is gain x 5/3 x sqrt(2 / (H + 1)).
pub const ORIGINAL_CRITIC_HEAD_GAIN: f64 = 0.425_345;

impl PpoConfig {
    /// The preset names, in the order `--preset` lists them.
    pub const PRESETS: [&'static str; 3] = ["original", "paper", "default"];

    /// The preset `name` for `env`.
    pub fn preset(name: &str, env: EnvKind) -> Option<Self> {
        match name {
            "original" => Some(Self::original(env)),
            "paper" => Some(Self::paper(env)),
            "default" => Some(Self::default_preset(env)),
            _ => None,
        }
    }

    /// The authors' code as it ran (review-ppo.md section 1; for the
    /// turtle turtlebot/scripts/RL.py, its PPO the blimp's MyPPO): 864 000
    /// steps per blimp environment (450 epochs of 1920), clip 0.5 (turtle
    /// 0.25), LSTM and two tanh layers, the lambda-return as the advantage
    /// normalised over the buffer once per epoch (their per-pass
    /// recomputation never took effect), the reward-to-go as the critic's
    /// target, Adam rebuilt every epoch, a minibatch above 1.5 x 0.02 of k1
    /// KL skipped, the +14-offset tracking reward with 10 d / 173.2 on the
    /// noisy observation, u and q one step old, H-infinity agents
    /// terminate-on-hit and PID agents cyclic (the turtle: every episode
    /// ends at its goal), the PID form of rule 5 under
    /// PID, no failure penalty and no envelope, the critic's head
    /// N(0, 1/196). What it cannot be: their environments ran on across
    /// epochs and here each epoch starts from a reset (for an exact
    /// checkpoint); their rollout chained the 7 environments through one
    /// LSTM sequence (a bug, review-ppo.md D11); the ground still fails a
    /// blimp episode.
    pub fn original(env: EnvKind) -> Self {
        let blimp = env == EnvKind::Blimp;
        Self {
            preset: "original".into(),
            // The turtle's env ended every episode at the goal, whatever the
            // base (TurtleEnv.py `done = range_criterion`).
            episode_mode: if blimp { EpisodeMode::ByBase } else { EpisodeMode::TerminateOnHit },
            reward_variant: RewardVariant::Original,
            tracking_on_observation: true,
            // The turtle's agent saw the u it was mixed with (only its q was
            // one step old, which is not reproduced).
            observe_previous_command: blimp,
            rule5: Rule5Choice::ByBase,
            failure_penalty: 0.0,
            envelope_m: f64::INFINITY,
            randomize_conditions: TrainingConditions::Nominal,
            training_thrust_max: 1.0,
            agreement_bonus: 1.0,
            training_buoyancy: BuoyancyRule::AuthorsTest,
            num_envs: if blimp { 7 } else { 8 },
            steps_per_env: if blimp { 864_000 } else { 50_000 },
            epoch_steps: if blimp { 1920 } else { 1000 },
            gamma: if blimp { 0.99 } else { 0.999 },
            gae_lambda: if blimp { 0.9 } else { 0.95 },
            advantage: Advantage::LambdaReturn,
            value_target: ValueTarget::RewardToGo,
            clip_coef: if blimp { 0.5 } else { 0.25 },
            update_epochs: 20,
            minibatch_size: if blimp { 128 } else { 100 },
            target_kl: if blimp { 0.02 } else { f64::INFINITY },
            kl_factor: 1.5,
            kl_rule: KlRule::SkipMinibatch,
            norm_adv: true,
            adv_norm_scope: AdvNormScope::Buffer,
            reward_scale: 1.0,
            value_norm: ValueNorm::Off,
            value_norm_rate: 1.0,
            ent_coef: 0.0,
            max_grad_norm: 0.5,
            pi_lr: 5e-5,
            v_lr: 1e-4,
            lr_final: 1e-5,
            recompute_advantages: false,
            reset_optimizer_each_epoch: true,
            normalize_observations: false,
            actor_lstm: if blimp { 64 } else { 24 },
            actor_hidden: if blimp { vec![64, 64] } else { vec![24, 24] },
            critic_lstm: if blimp { 196 } else { 64 },
            critic_hidden: if blimp { vec![196, 196] } else { vec![64, 64] },
            log_sigma_init: -1.0,
            last_layer_gain: 0.01,
            critic_head_gain: ORIGINAL_CRITIC_HEAD_GAIN,
            rollout_forward: RolloutForward::Rust,
            torch_threads: 1,
            env_threads: 0,
            update_threads: 2,
            critic_update: CriticUpdate::Libtorch,
            actor_update: ActorUpdate::Libtorch,
            health: HealthRules::default(),
        }
    }

    /// The paper's text where it differs from the authors' code, the code
    /// where the text is silent: 86 400 steps per blimp environment (its
    /// "N_step" of tex:608, which is the seconds in the authors' one day of
    /// training, 45 epochs), GAE (its "GAE smoothing", tex:630), a
    /// minibatch skipped above a KL of 0.03 (tex:626, the code's
    /// 1.5 x 0.02), the tracking reward -(2|z| + 5 l + 2|theta|) on the
    /// scaled states (tex:269-272; on the observation, as the code, for the
    /// text does not say), the current u and q in the observation (its
    /// s_t), every blimp agent terminate-on-hit ("the environment resets
    /// when the waypoint is triggered"), rule 5 in its one (H-infinity) form
    /// (tex:277). Calm air and nominal buoyancy: the text randomises both
    /// every episode (tex:598) and then recommends training without
    /// disturbance (tex:804), which its Table II agents did.
    pub fn paper(env: EnvKind) -> Self {
        let blimp = env == EnvKind::Blimp;
        Self {
            preset: "paper".into(),
            episode_mode: EpisodeMode::TerminateOnHit,
            reward_variant: RewardVariant::Paper,
            observe_previous_command: false,
            rule5: Rule5Choice::Hinf,
            steps_per_env: if blimp { 86_400 } else { 50_000 },
            advantage: Advantage::Gae,
            target_kl: if blimp { 0.03 } else { f64::INFINITY },
            kl_factor: 1.0,
            ..Self::original(env)
        }
    }

    /// What learns best here: the authors' code as it ran with three
    /// departures, each measured on 15-epoch H-infinity-PPO trainings
    /// (7 x 28 800 steps, q ~ U(0, 1), seed 0; docs/training.md, "The
    /// default preset", has the runs):
    /// - `value_norm = "popart"`: the original's critic dies in its first
    ///   epoch (explained variance 0.000 in every epoch, 99.4-99.8 % of its
    ///   tanh units saturated from epoch 1), with PopArt alone too;
    /// - `value_target = "lambda_return"`: with it and PopArt the critic
    ///   lives (explained variance 0.78 mean against 0.000 with the
    ///   reward-to-go);
    /// - `advantage = "gae"`: with the critic alive, GAE raised the return
    ///   faster than the original's baseline-free lambda-return (21.5
    ///   against 19.8 a step over epochs 10-14; hits 504 against 467).
    ///
    /// At 15 epochs the agent is not measurably better for it (504 hits
    /// against the original's 541, a return of 21.45 against 21.70 a
    /// step): the default is chosen for its live critic.
    ///
    /// - `episode_mode = "cyclic"` (blimp): terminate-on-hit, the
    ///   original's for the H-infinity agent, teaches a live critic to
    ///   delay its hits, since the original reward pays about +24 a step
    ///   to go on against +500 and the end for a hit. Over the authors'
    ///   450 epochs on the gazebo plant (seed 0) its hits fell from 33.8
    ///   an epoch (epochs 100-149) to 21.4 (400-449) while the return rose
    ///   from 7203 to 10822, and the agent flew slower than H-infinity
    ///   alone in all nine test cells (docs/training.md). Cyclic episodes
    ///   are the original's for the PID agent; a 10-epoch run had measured
    ///   them worse early (104 hits against 136).
    ///
    /// Everything else is `original`'s: the project's older choices (3
    /// tanh layers, clip 0.2, Adam kept, the paper's reward) were not
    /// measured one by one, so no measurement justifies them. The turtle
    /// takes the first three departures, unmeasured there, and keeps its
    /// episodes ending at the goal.
    pub fn default_preset(env: EnvKind) -> Self {
        let original = Self::original(env);
        Self {
            preset: "default".into(),
            episode_mode: if env == EnvKind::Blimp { EpisodeMode::Cyclic } else { original.episode_mode },
            value_norm: ValueNorm::Popart,
            value_target: ValueTarget::LambdaReturn,
            advantage: Advantage::Gae,
            // Compute, not the algorithm: the critic's steps in plain Rust,
            // 1.2x faster updates (docs/training.md).
            critic_update: CriticUpdate::Rust,
            // The same for the actor's steps (docs/training.md).
            actor_update: ActorUpdate::Rust,
            ..original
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
    t.insert("critic_update".into(), toml::Value::String("libtorch".into()));
    t.insert("training_buoyancy".into(), toml::Value::String("lift_ratio".into()));
    t.insert("actor_update".into(), toml::Value::String("libtorch".into()));
    for (k, v) in [
        ("advantage", "gae"),
        ("value_target", "lambda_return"),
        ("kl_rule", "stop_epoch"),
        ("adv_norm_scope", "minibatch"),
        ("rule5", "hinf"),
    ] {
        t.insert(k.into(), toml::Value::String(v.into()));
    }
    t.insert("tracking_on_observation".into(), toml::Value::Boolean(false));
    t.insert("observe_previous_command".into(), toml::Value::Boolean(false));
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
            None => Self::default_preset(env),
            Some(toml::Value::String(s)) => Self::preset(s, env)
                .ok_or_else(|| err(format!("preset = \"{s}\": expected one of {}", Self::PRESETS.join(", "))))?,
            Some(v) => {
                return Err(err(format!("preset = {v}: expected a string, one of {}", Self::PRESETS.join(", "))))
            }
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
        Self::load_with_preset(env, path, None)
    }

    /// [`PpoConfig::load`] over `preset` (`--preset`) when the file names
    /// none; a file naming another preset is an error.
    pub fn load_with_preset(env: EnvKind, path: &Path, preset: Option<&str>) -> Result<Self, PpoError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PpoError::Io {
            what: "reading config",
            path: name.clone(),
            source,
        })?;
        let Some(preset) = preset else { return Self::from_toml_str(env, &text, &name) };
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| PpoError::Config { path: name.clone(), message: e.to_string() })?;
        match table.get("preset") {
            Some(toml::Value::String(p)) if p != preset => {
                return Err(PpoError::Config {
                    path: name,
                    message: format!("preset = \"{p}\" in the file, --preset {preset} on the command line"),
                })
            }
            _ => {
                table.insert("preset".into(), toml::Value::String(preset.into()));
            }
        }
        Self::from_toml_str(env, &toml::to_string(&table).unwrap_or_default(), &name)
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
        if self.envelope_m.is_nan() || self.envelope_m <= 0.0 {
            return Err(format!("envelope_m must be positive (inf: none), got {}", self.envelope_m));
        }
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
