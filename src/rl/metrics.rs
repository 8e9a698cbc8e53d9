//! What a training run measures: a row of `metrics.csv` per epoch (and
//! reading one back), the update's running sums, the rollout's episode
//! tally, explained variance and the moments of values and targets.

use serde::{Deserialize, Serialize};

/// One row of metrics.csv.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    pub epoch: usize,
    pub steps: u64,
    /// Mean return of the episodes that ended in the epoch (epoch-end cuts
    /// included).
    pub episode_return: f64,
    pub mean_step_reward: f64,
    /// Fraction of ended episodes with at least one waypoint hit / goal.
    pub success_rate: f64,
    pub hits: u64,
    pub episodes: u64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub approx_kl: f64,
    pub entropy: f64,
    pub clip_fraction: f64,
    pub explained_variance: f64,
    /// Mean and standard deviation of the rollout's values V(s) (what the
    /// critic predicted, in reward units) and of the value targets it was
    /// then trained on: a dead critic has a value std near 0 against a
    /// target std of hundreds.
    #[serde(default = "nan")]
    pub value_mean: f64,
    #[serde(default = "nan")]
    pub value_std: f64,
    #[serde(default = "nan")]
    pub target_mean: f64,
    #[serde(default = "nan")]
    pub target_std: f64,
    /// Fraction of the hidden tanh units' outputs beyond +-0.99 over the
    /// epoch's rollout inputs ([`super::nets::Net::saturation`]): a
    /// saturated layer passes no gradient.
    #[serde(default = "nan")]
    pub actor_saturation: f64,
    #[serde(default = "nan")]
    pub critic_saturation: f64,
    pub actor_steps: u64,
    pub pi_lr: f64,
    pub v_lr: f64,
    /// Wall clock: the only column that differs between identical runs.
    pub steps_per_s: f64,
}

impl EpochMetrics {
    /// The columns, the wall clock last (the one that differs between
    /// identical runs).
    pub const HEADER: &'static str = "epoch,steps,return,mean_step_reward,success_rate,waypoint_hits,episodes,policy_loss,value_loss,approx_kl,entropy,clip_fraction,explained_variance,value_mean,value_std,target_mean,target_std,actor_saturation,critic_saturation,actor_steps,pi_lr,v_lr,steps_per_s";
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:.6},{:.6},{:.4},{},{},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{},{:.6e},{:.6e},{:.1}",
            self.epoch,
            self.steps,
            self.episode_return,
            self.mean_step_reward,
            self.success_rate,
            self.hits,
            self.episodes,
            self.policy_loss,
            self.value_loss,
            self.approx_kl,
            self.entropy,
            self.clip_fraction,
            self.explained_variance,
            self.value_mean,
            self.value_std,
            self.target_mean,
            self.target_std,
            self.actor_saturation,
            self.critic_saturation,
            self.actor_steps,
            self.pi_lr,
            self.v_lr,
            self.steps_per_s
        )
    }

    /// Reads a metrics.csv by its header's names; columns a file from an
    /// older version lacks read as NaN (0 for counts).
    pub fn read_csv(text: &str) -> Result<Vec<Self>, String> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header: Vec<&str> = lines.next().ok_or("empty metrics.csv")?.split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name);
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(format!("line {}: {} cells for {} columns", n + 2, cells.len(), header.len()));
            }
            let f = |name: &str| -> Result<f64, String> {
                match col(name) {
                    None => Ok(f64::NAN),
                    Some(i) => cells[i].parse().map_err(|_| format!("line {}: {name} = '{}'", n + 2, cells[i])),
                }
            };
            let u = |name: &str| -> Result<u64, String> { f(name).map(|v| if v.is_finite() { v as u64 } else { 0 }) };
            rows.push(Self {
                epoch: u("epoch")? as usize,
                steps: u("steps")?,
                episode_return: f("return")?,
                mean_step_reward: f("mean_step_reward")?,
                success_rate: f("success_rate")?,
                hits: u("waypoint_hits")?,
                episodes: u("episodes")?,
                policy_loss: f("policy_loss")?,
                value_loss: f("value_loss")?,
                approx_kl: f("approx_kl")?,
                entropy: f("entropy")?,
                clip_fraction: f("clip_fraction")?,
                explained_variance: f("explained_variance")?,
                value_mean: f("value_mean")?,
                value_std: f("value_std")?,
                target_mean: f("target_mean")?,
                target_std: f("target_std")?,
                actor_saturation: f("actor_saturation")?,
                critic_saturation: f("critic_saturation")?,
                actor_steps: u("actor_steps")?,
                pi_lr: f("pi_lr")?,
                v_lr: f("v_lr")?,
                steps_per_s: f("steps_per_s")?,
            });
        }
        Ok(rows)
    }
}

fn nan() -> f64 {
    f64::NAN
}

/// The rollout's episode bookkeeping over an epoch: returns of the
/// episodes that ended (epoch-end cuts included), how many hit at least
/// one waypoint (goal), the hits and the summed reward.
pub(super) struct EpisodeTally {
    ret: Vec<f64>,
    hit: Vec<bool>,
    pub returns: Vec<f64>,
    pub successes: u64,
    pub hits: u64,
    pub reward_sum: f64,
}

impl EpisodeTally {
    pub fn new(envs: usize) -> Self {
        Self {
            ret: vec![0.0; envs],
            hit: vec![false; envs],
            returns: Vec::new(),
            successes: 0,
            hits: 0,
            reward_sum: 0.0,
        }
    }

    /// Environment `e`'s step: its reward, whether it hit a waypoint (goal),
    /// whether its episode ended here (or the epoch did).
    pub fn record(&mut self, e: usize, reward: f64, hit: bool, ended: bool) {
        self.reward_sum += reward;
        self.ret[e] += reward;
        if hit {
            self.hits += 1;
            self.hit[e] = true;
        }
        if ended {
            self.returns.push(self.ret[e]);
            self.successes += self.hit[e] as u64;
            self.ret[e] = 0.0;
            self.hit[e] = false;
        }
    }
}

/// The actor's running sums over an epoch's update.
#[derive(Default)]
pub(super) struct ActorStats {
    pub policy_loss: f64,
    pub approx_kl: f64,
    pub entropy: f64,
    pub clip_fraction: f64,
    pub approx_kl_last: f64,
    pub steps: usize,
    /// The KL stop fired: no more actor steps this epoch.
    pub stopped: bool,
}

/// The learner's state as an epoch's rollout found it.
pub(super) struct LearningHealth {
    pub explained_variance: f64,
    /// (mean, std) of the rollout's values and of the value targets.
    pub value: (f64, f64),
    pub target: (f64, f64),
    pub actor_saturation: f64,
    pub critic_saturation: f64,
}

/// An epoch's update, averaged over its steps.
#[derive(Default)]
pub(super) struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub approx_kl: f64,
    pub entropy: f64,
    pub clip_fraction: f64,
    pub actor_steps: u64,
}

pub(super) fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// (mean, standard deviation) of `x` (population; NaN when empty).
pub fn moments(x: &[f64]) -> (f64, f64) {
    let m = mean(x);
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len().max(1) as f64;
    (m, var.sqrt())
}

/// 1 - Var(returns - values) / Var(returns).
pub fn explained_variance(values: &[f64], returns: &[f64]) -> f64 {
    let var = |x: &[f64]| {
        let m = mean(x);
        x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len().max(1) as f64
    };
    let diff: Vec<f64> = returns.iter().zip(values).map(|(r, v)| r - v).collect();
    let vr = var(returns);
    if vr == 0.0 {
        f64::NAN
    } else {
        1.0 - var(&diff) / vr
    }
}
