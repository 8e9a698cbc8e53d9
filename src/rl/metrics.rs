//! What a training run measures: a row of `metrics.csv` per epoch, the
//! update's running sums, the rollout's episode tally, explained variance.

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
    pub actor_steps: u64,
    pub pi_lr: f64,
    pub v_lr: f64,
    /// Wall clock: the only column that differs between identical runs.
    pub steps_per_s: f64,
}

impl EpochMetrics {
    pub const HEADER: &'static str = "epoch,steps,return,mean_step_reward,success_rate,waypoint_hits,episodes,policy_loss,value_loss,approx_kl,entropy,clip_fraction,explained_variance,actor_steps,pi_lr,v_lr,steps_per_s";
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:.6},{:.6},{:.4},{},{},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6},{},{:.6e},{:.6e},{:.1}",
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
            self.actor_steps,
            self.pi_lr,
            self.v_lr,
            self.steps_per_s
        )
    }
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
