//! Recurrent PPO for the residual agent, CleanRL style: a rollout through
//! the vectorised runner with the policy evaluated batched over the
//! environments, GAE, and the clipped update.
//!
//! As the original code (robot-perception-group/robust_deep_residual_blimp,
//! `my_ppo.py`, `buffer.py`, `model.py`; review-ppo.md section 1.4):
//! - LSTM with sequence length 1: each step's (h, c) is stored and fed back
//!   in the update, so a minibatch is a set of independent single steps.
//! - 20 update passes per epoch over the whole buffer in minibatches (not 20
//!   gradient steps): per pass the critic runs over every minibatch, then the
//!   actor does.
//! - The two networks share nothing, so with `update_threads = 2` (the
//!   default) the actor's pass k runs on a second thread beside the
//!   critic's pass k + 1: the same operations on the same inputs, so the
//!   same numbers as one thread (tested), in 0.7 of the wall time. With
//!   both networks' steps in plain Rust (`critic_update` and
//!   `actor_update` "rust", the default preset) the passes run in turn and
//!   each critic minibatch is split between the threads instead (again the
//!   same numbers on one thread: `rl::dense::DenseCritic`).
//! - Learning rates decay geometrically per epoch from their initial values
//!   to `lr_final` at the last epoch; separate Adam optimisers for actor and
//!   critic.
//!
//! The original's choices where others exist are named options, each
//! preset setting them ([`super::config`]): the advantage (the lambda-return
//! without a baseline, or GAE) and its normalisation (over the buffer, or
//! per minibatch), the critic's target (the reward-to-go, or the
//! lambda-return) and its scaling (`value_norm`), the KL rule (skip the
//! minibatch, or stop the actor for the epoch), Adam rebuilt every epoch or
//! kept. The original computed its advantages once per epoch: its per-pass
//! recomputation was a no-op (review-ppo.md 1.4); `recompute_advantages`
//! does what it meant. Not reproduced: the original reset the LSTM state of
//! every environment whenever one finished and chained its environments
//! through one LSTM sequence (we keep a state per environment), and treated
//! the time limit as terminal (we bootstrap the truncated final observation).
//!
//! Epoch boundaries: every epoch starts all environments from a reset (seed
//! derived from the run seed and the epoch) and ends with a value-bootstrapped
//! truncation. A checkpoint at an epoch boundary therefore holds the complete
//! training state, and `--resume` continues exactly (saving and loading:
//! [`super::checkpoint`]).
//!
//! Read top-down, this file is the algorithm: [`Ppo::train_epoch`] is a
//! rollout ([`Ppo::rollout`]), the advantages ([`gae`]), and the update
//! passes ([`Ppo::update`], [`critic_pass`], [`actor_pass`]). The machinery
//! is beside it: [`super::config`] (every hyperparameter, the presets,
//! loading and checking), [`super::buffer`] (recurrent state, rollout
//! buffer), `acting` (the rollouts' forward passes: plain Rust, or libtorch
//! for `rollout_forward = "libtorch"`), [`super::metrics`], `passes` (the
//! update's passes on one or two threads), [`super::adam`],
//! [`super::checkpoint`].

use super::adam::Adam;
use super::buffer::{f32_tensor, to_f32, ActorData, Buffer, CriticData};
use super::dense::{ActorRows, CriticRows, DenseActor, DenseAdam, DenseCritic, PpoLoss};
use super::metrics::{explained_variance, mean, moments, ActorStats, EpisodeTally, LearningHealth, UpdateStats};
use super::nets::Net;
use super::value_norm::ValueStats;
use crate::env::api::{splitmix64, Env, Event};
use crate::env::vector::VecEnv;
use crate::policy::Network;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Kind, Tensor};

// The machinery beside the algorithm, re-exported so `rl::ppo::...` paths keep working.
pub use super::buffer::{PolicyStep, Recurrent};
pub use super::checkpoint::{read_checkpoint, write_atomically, CheckpointMeta, CHECKPOINT_FORMAT};
pub use super::config::{
    ActorUpdate, AdvNormScope, Advantage, CriticUpdate, EpisodeMode, KlRule, PpoConfig, PpoError, RolloutForward,
    Rule5Choice, ValueNorm, ValueTarget,
};
pub use super::metrics::EpochMetrics;
// Torch-free types that acting and the sweep configs share with training.
pub use crate::env::blimp_task::TrainingConditions;
pub use crate::policy::{ObsNormalizer, RunInfo};

/// The learner: networks, optimisers, normaliser and run state.
pub struct Ppo {
    pub cfg: PpoConfig,
    pub run: RunInfo,
    pub actor: Net,
    pub critic: Net,
    pub actor_opt: Adam,
    pub critic_opt: Adam,
    /// The networks' parameters in plain Rust for the rollouts, copied
    /// after every update ([`Ppo::refresh_acting_copies`]).
    pub(super) actor_act: Network,
    pub(super) critic_act: Network,
    pub normalizer: Option<ObsNormalizer>,
    /// The value targets' statistics: the critic's output o stands for
    /// V = mean + std o (the identity unless `value_norm` is on).
    pub value_stats: ValueStats,
    pub epochs_done: usize,
    pub metrics: Vec<EpochMetrics>,
    pub sim_s: f64,
    pub update_s: f64,
    pub wall_s: f64,
}

impl Ppo {
    pub fn new(cfg: PpoConfig, run: RunInfo) -> Result<Self, PpoError> {
        cfg.validate().map_err(|message| PpoError::Config { path: "(in memory)".into(), message })?;
        let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(run.seed ^ 0xA11CE));
        let a_shape = cfg.actor_shape(run.obs_dim, run.act_dim);
        let c_shape = cfg.critic_shape(run.obs_dim);
        let a0 = a_shape.init(&mut rng, cfg.last_layer_gain, cfg.log_sigma_init);
        let c0 = c_shape.init(&mut rng, cfg.critic_head_gain, 0.0);
        let actor =
            Net::from_flat(a_shape, &a0).map_err(|m| PpoError::Config { path: "(in memory)".into(), message: m })?;
        let critic =
            Net::from_flat(c_shape, &c0).map_err(|m| PpoError::Config { path: "(in memory)".into(), message: m })?;
        let actor_opt = Adam::new(actor.shape.num_params());
        let critic_opt = Adam::new(critic.shape.num_params());
        let normalizer = cfg.normalize_observations.then(|| ObsNormalizer::new(run.obs_dim));
        let (actor_act, critic_act) = (super::acting::copy(&actor), super::acting::copy(&critic));
        Ok(Self {
            cfg,
            run,
            actor,
            critic,
            actor_opt,
            critic_opt,
            actor_act,
            critic_act,
            normalizer,
            value_stats: ValueStats::default(),
            epochs_done: 0,
            metrics: Vec::new(),
            sim_s: 0.0,
            update_s: 0.0,
            wall_s: 0.0,
        })
    }

    fn epoch_rng(&self, epoch: usize, stream: u64) -> ChaCha8Rng {
        let mut r =
            ChaCha8Rng::seed_from_u64(splitmix64(self.run.seed.wrapping_add(0x5EED)) ^ splitmix64(epoch as u64));
        r.set_stream(stream);
        r
    }

    /// One epoch: a rollout of `epoch_steps` steps in every environment,
    /// the advantages, the update passes. Returns the epoch's metrics.
    pub fn train_epoch<E: Env + 'static>(
        &mut self,
        envs: &mut VecEnv<E>,
        on_step: impl FnMut(u64),
    ) -> Result<EpochMetrics, PpoError> {
        let t_epoch = std::time::Instant::now();
        let epoch = self.epochs_done;
        let n = envs.num_envs();
        if n != self.cfg.num_envs {
            return Err(PpoError::Config {
                path: "(in memory)".into(),
                message: format!("{} environments for a config of {}", n, self.cfg.num_envs),
            });
        }
        let (buf, tally, sim_s) = self.rollout(envs, epoch, on_step)?;

        let t_update = std::time::Instant::now();
        let (adv, ret) = Self::advantages(&self.cfg, &buf, &buf.values, n);
        let health = self.learning_health(&buf, &ret);
        let stats = self.update(&buf, adv, ret, epoch)?;
        let update_s = t_update.elapsed().as_secs_f64();

        let steps_epoch = (self.cfg.epoch_steps * n) as u64;
        self.epochs_done += 1;
        let wall = t_epoch.elapsed().as_secs_f64();
        self.sim_s += sim_s;
        self.update_s += update_s;
        self.wall_s += wall;
        let m = EpochMetrics {
            epoch,
            steps: self.epochs_done as u64 * steps_epoch,
            episode_return: mean(&tally.returns),
            mean_step_reward: tally.reward_sum / steps_epoch as f64,
            success_rate: tally.successes as f64 / tally.returns.len().max(1) as f64,
            hits: tally.hits,
            episodes: tally.returns.len() as u64,
            policy_loss: stats.policy_loss,
            value_loss: stats.value_loss,
            approx_kl: stats.approx_kl,
            entropy: stats.entropy,
            clip_fraction: stats.clip_fraction,
            explained_variance: health.explained_variance,
            value_mean: health.value.0,
            value_std: health.value.1,
            target_mean: health.target.0,
            target_std: health.target.1,
            actor_saturation: health.actor_saturation,
            critic_saturation: health.critic_saturation,
            actor_steps: stats.actor_steps,
            pi_lr: self.cfg.lr_at(self.cfg.pi_lr, epoch),
            v_lr: self.cfg.lr_at(self.cfg.v_lr, epoch),
            steps_per_s: steps_epoch as f64 / wall.max(1e-9),
        };
        self.metrics.push(m.clone());
        Ok(m)
    }

    /// The epoch's rollout: every environment from a reset (its seed from
    /// the run seed and the epoch), `epoch_steps` batched policy steps, each
    /// environment's LSTM state reset when its episode ends, and the value
    /// of every truncated final observation (and of the epoch's last) as its
    /// bootstrap. Returns the buffer, the episode tally and the seconds spent
    /// in the simulation.
    fn rollout<E: Env + 'static>(
        &mut self,
        envs: &mut VecEnv<E>,
        epoch: usize,
        mut on_step: impl FnMut(u64),
    ) -> Result<(Buffer, EpisodeTally, f64), PpoError> {
        let n = envs.num_envs();
        let t_len = self.cfg.epoch_steps;
        let mut rng = self.epoch_rng(epoch, 1);
        let mut buf = Buffer::default();
        let mut sim_s = 0.0;
        let env_seed = splitmix64(self.run.seed ^ splitmix64(0xE0C0 + epoch as u64));
        let t0 = std::time::Instant::now();
        let mut obs = envs.reset(env_seed)?;
        sim_s += t0.elapsed().as_secs_f64();
        let mut state = self.zero_state(n);
        let mut tally = EpisodeTally::new(n);

        for t in 0..t_len {
            if let Some(norm) = &mut self.normalizer {
                for o in &obs {
                    norm.update(o);
                }
            }
            let x = self.prepare_obs(&obs);
            // The state before the step is what the update feeds back in.
            buf.push_inputs(&x, &state);
            let step = self.policy_step(&x, &mut state, Some(&mut rng));
            buf.push_step(&step);

            let t0 = std::time::Instant::now();
            let results = envs.step(&step.actions)?;
            sim_s += t0.elapsed().as_secs_f64();
            let last = t + 1 == t_len;
            let mut bootstrap = Vec::new();
            for (e, r) in results.iter().enumerate() {
                let hit =
                    r.info.events.iter().any(|ev| matches!(ev, Event::WaypointHit { .. } | Event::GoalReached { .. }));
                let done = r.terminated || r.truncated;
                tally.record(e, r.reward, hit, done || last);
                buf.rewards.push(r.reward);
                buf.episode_end.push(done || last);
                // 0 after a termination; a truncation's is filled in below.
                buf.next_values.push(0.0);
                if (r.truncated && !r.terminated) || (last && !done) {
                    let fin = r.final_observation.as_ref().unwrap_or(&r.observation);
                    bootstrap.push((e, fin.clone()));
                }
            }
            for (e, v) in self.final_values(&bootstrap, &state) {
                buf.next_values[t * n + e] = v;
            }
            for (e, r) in results.iter().enumerate() {
                if r.terminated || r.truncated {
                    state.reset_env(e);
                }
            }
            obs = results.into_iter().map(|r| r.observation).collect();
            on_step(n as u64);
        }
        Ok((buf, tally, sim_s))
    }

    /// The actor's advantages and the critic's targets over the
    /// step-major buffer, per environment, with the state values `values`:
    /// GAE or the lambda-return (normalised over the buffer when
    /// `adv_norm_scope = "buffer"`), the lambda-return or the reward-to-go.
    fn advantages(cfg: &PpoConfig, buf: &Buffer, values: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
        let t_len = buf.rewards.len() / n;
        let mut adv = vec![0.0; buf.rewards.len()];
        let mut targets = vec![0.0; buf.rewards.len()];
        for e in 0..n {
            let idx: Vec<usize> = (0..t_len).map(|t| t * n + e).collect();
            let r: Vec<f64> = idx.iter().map(|&i| buf.rewards[i] * cfg.reward_scale).collect();
            let v: Vec<f64> = idx.iter().map(|&i| values[i]).collect();
            let end: Vec<bool> = idx.iter().map(|&i| buf.episode_end[i]).collect();
            let nv: Vec<f64> = (0..t_len).map(|t| if end[t] { buf.next_values[idx[t]] } else { v[t + 1] }).collect();
            let (gae_adv, lambda_return) = gae(&r, &v, &nv, &end, cfg.gamma, cfg.gae_lambda);
            let a = match cfg.advantage {
                Advantage::Gae => gae_adv,
                Advantage::LambdaReturn => lambda_return.clone(),
            };
            let target = match cfg.value_target {
                ValueTarget::LambdaReturn => lambda_return,
                ValueTarget::RewardToGo => reward_to_go(&r, &nv, &end, cfg.gamma),
            };
            for (k, &i) in idx.iter().enumerate() {
                adv[i] = a[k];
                targets[i] = target[k];
            }
        }
        if cfg.norm_adv && cfg.adv_norm_scope == AdvNormScope::Buffer {
            let (m, sd) = moments(&adv);
            adv.iter_mut().for_each(|a| *a = (*a - m) / (sd + 1e-8));
        }
        (adv, targets)
    }

    /// What tells a dead or dying learner, measured on the rollout before
    /// the update: how much of its targets' variance the critic explained,
    /// the moments of its values and of the targets, and how many hidden
    /// tanh units of each network sit saturated (on up to 2048 of the
    /// rollout's inputs, evenly spaced).
    fn learning_health(&self, buf: &Buffer, targets: &[f64]) -> LearningHealth {
        const SATURATED: f64 = 0.99;
        let (d, hp, hv) = (self.run.obs_dim, self.cfg.actor_lstm, self.cfg.critic_lstm);
        let rows = buf.sample_rows(d, hp, hv, 2048);
        LearningHealth {
            explained_variance: explained_variance(&buf.values, targets),
            value: moments(&buf.values),
            target: moments(targets),
            actor_saturation: self.actor.saturation(&rows.obs, &rows.h_pi, &rows.c_pi, SATURATED),
            critic_saturation: self.critic.saturation(&rows.obs, &rows.h_v, &rows.c_v, SATURATED),
        }
    }

    /// The update passes ([`super::passes`]: with `update_threads = 2` the
    /// actor's pass k runs beside the critic's pass k + 1, with the same
    /// numbers as on one thread).
    pub(super) fn update(
        &mut self,
        buf: &Buffer,
        adv: Vec<f64>,
        ret: Vec<f64>,
        epoch: usize,
    ) -> Result<UpdateStats, PpoError> {
        let cfg = self.cfg.clone();
        let (d, a_dim, hp, hv) = (self.run.obs_dim, self.run.act_dim, cfg.actor_lstm, cfg.critic_lstm);
        let m = buf.rewards.len();
        let pi_lr = cfg.lr_at(cfg.pi_lr, epoch);
        let v_lr = cfg.lr_at(cfg.v_lr, epoch);
        // The critic regresses standardised targets: the statistics follow
        // this epoch's, and PopArt rescales the last layer so that V of
        // every input is what it was.
        if cfg.value_norm != ValueNorm::Off {
            let old = self.value_stats;
            self.value_stats.update(&ret, cfg.value_norm_rate);
            let new = self.value_stats;
            if cfg.value_norm == ValueNorm::Popart {
                self.critic.rescale_head(old.std() / new.std(), (old.mean - new.mean) / new.std());
            }
        }
        let stats = self.value_stats;
        let ret: Vec<f64> = ret.iter().map(|&t| stats.normalise(t)).collect();
        let (critic_data, actor_data) = buf.update_data(d, a_dim, hp, hv, &adv, &ret);
        if cfg.reset_optimizer_each_epoch {
            self.actor_opt.reset();
            self.critic_opt.reset();
        }
        // Every pass's minibatch order up front, drawn as the sequential loop drew them.
        let mut rng = self.epoch_rng(epoch, 2);
        let mut order: Vec<i64> = (0..m as i64).collect();
        let orders: Vec<Vec<i64>> = (0..cfg.update_epochs)
            .map(|_| {
                order.shuffle(&mut rng);
                order.clone()
            })
            .collect();
        // The plain-Rust critic steps work on copies of the parameters and
        // Adam's moments: the parameters written back after every pass (what
        // the advantage recomputation reads), the moments after the last.
        let dense = (cfg.critic_update == CriticUpdate::Rust).then(|| {
            let adam = DenseAdam {
                m: to_f32(&self.critic_opt.m),
                v: to_f32(&self.critic_opt.v),
                steps: self.critic_opt.steps,
            };
            let rows = CriticRows {
                obs: to_f32(&critic_data.obs),
                h: to_f32(&critic_data.h),
                c: to_f32(&critic_data.c),
                ret: to_f32(&critic_data.ret),
            };
            (DenseCritic::new(self.critic.shape.clone(), self.critic.to_vec(), adam), rows)
        });
        // The plain-Rust actor steps likewise; nothing reads the actor
        // during the passes, so its parameters and moments go back once.
        let dense_actor = (cfg.actor_update == ActorUpdate::Rust).then(|| {
            let adam =
                DenseAdam { m: to_f32(&self.actor_opt.m), v: to_f32(&self.actor_opt.v), steps: self.actor_opt.steps };
            let rows = ActorRows {
                obs: to_f32(&actor_data.obs),
                h: to_f32(&actor_data.h),
                c: to_f32(&actor_data.c),
                actions: to_f32(&actor_data.actions),
                logp_old: to_f32(&actor_data.logp_old),
                adv: to_f32(&actor_data.adv),
            };
            (DenseActor::new(self.actor.shape.clone(), self.actor.to_vec(), adam), rows)
        });
        let loss = PpoLoss {
            clip: cfg.clip_coef as f32,
            ent_coef: cfg.ent_coef as f32,
            norm_adv_minibatch: cfg.norm_adv && cfg.adv_norm_scope == AdvNormScope::Minibatch,
            kl_rule: cfg.kl_rule,
        };
        let mut critic =
            CriticSide { net: &mut self.critic, opt: &mut self.critic_opt, data: critic_data, loss: (0.0, 0), dense };
        let mut actor = ActorSide {
            net: &mut self.actor,
            opt: &mut self.actor_opt,
            data: actor_data,
            stats: ActorStats::default(),
            dense: dense_actor,
        };
        // Both networks in Rust: the critic's minibatches split between the
        // two threads (its steps are nine in ten of the update's time), the
        // passes one after the other; otherwise the actor's pass beside the
        // critic's next.
        let split = cfg.critic_update == CriticUpdate::Rust && cfg.actor_update == ActorUpdate::Rust;
        let (pass_threads, critic_threads) = if split { (1, cfg.update_threads) } else { (cfg.update_threads, 1) };
        super::passes::run(
            pass_threads,
            &orders,
            &mut critic,
            &mut actor,
            |c, order| match c.dense.as_mut() {
                Some((dense, rows)) => {
                    let (loss, steps) =
                        dense.pass(rows, order, cfg.minibatch_size, v_lr, cfg.max_grad_norm, critic_threads);
                    c.loss.0 += loss;
                    c.loss.1 += steps;
                    c.net.load_values(&dense.params);
                }
                None => critic_pass(c.net, c.opt, &c.data, order, &cfg, v_lr, &mut c.loss),
            },
            |a, order| match a.dense.as_mut() {
                Some((dense, rows)) => dense_actor_pass(dense, rows, order, &cfg, &loss, pi_lr, &mut a.stats),
                None => actor_pass(a.net, a.opt, &a.data, order, &cfg, pi_lr, &mut a.stats),
            },
            |c, a| {
                if cfg.recompute_advantages {
                    // The advantages with the critic as it is after its pass k.
                    let values = tch::no_grad(|| {
                        let (v, _, _) = c.net.forward(&c.data.obs, &c.data.h, &c.data.c);
                        to_f32(&v).into_iter().map(|o| stats.denormalise(f64::from(o))).collect::<Vec<f64>>()
                    });
                    let (adv, _) = Self::advantages(&cfg, buf, &values, cfg.num_envs);
                    a.data.adv = f32_tensor(&adv);
                    if let Some((_, rows)) = a.dense.as_mut() {
                        rows.adv = adv.iter().map(|&x| x as f32).collect();
                    }
                }
            },
        );
        // Only the checkpoint reads Adam's moments: written back once.
        if let Some((dense, _)) = &critic.dense {
            critic.opt.m.copy_(&Tensor::of_slice(&dense.adam.m));
            critic.opt.v.copy_(&Tensor::of_slice(&dense.adam.v));
            critic.opt.steps = dense.adam.steps;
        }
        if let Some((dense, _)) = &actor.dense {
            actor.net.load_values(&dense.params);
            actor.opt.m.copy_(&Tensor::of_slice(&dense.adam.m));
            actor.opt.v.copy_(&Tensor::of_slice(&dense.adam.v));
            actor.opt.steps = dense.adam.steps;
        }
        let (value, pi) = (critic.loss, actor.stats);
        self.refresh_acting_copies();
        let k = pi.steps.max(1) as f64;
        Ok(UpdateStats {
            policy_loss: pi.policy_loss / k,
            value_loss: value.0 / value.1.max(1) as f64,
            approx_kl: if pi.steps > 0 { pi.approx_kl / k } else { pi.approx_kl_last },
            entropy: if pi.steps > 0 { pi.entropy / k } else { f64::NAN },
            clip_fraction: pi.clip_fraction / k,
            actor_steps: pi.steps as u64,
        })
    }
}

/// Generalised advantage estimation over one environment's trajectory.
///
/// `next_values[t]` is the value of the state after step t: V(s_{t+1}) inside
/// an episode, 0 after a termination, V(final observation) after a
/// truncation. `episode_end[t]` cuts the lambda-chain after step t.
/// Returns (advantages, returns = advantages + values).
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    next_values: &[f64],
    episode_end: &[bool],
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    let mut adv = vec![0.0; n];
    let mut carry = 0.0;
    for t in (0..n).rev() {
        if episode_end[t] {
            carry = 0.0;
        }
        let delta = rewards[t] + gamma * next_values[t] - values[t];
        carry = delta + gamma * lambda * carry;
        adv[t] = carry;
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// The discounted reward-to-go over one environment's trajectory:
/// R_t = r_t + gamma R_{t+1}, and r_t + gamma next_values[t] where
/// `episode_end[t]` cuts it (0 after a termination, V after a truncation).
pub fn reward_to_go(rewards: &[f64], next_values: &[f64], episode_end: &[bool], gamma: f64) -> Vec<f64> {
    let mut out = vec![0.0; rewards.len()];
    let mut carry = 0.0;
    for t in (0..rewards.len()).rev() {
        let next = if episode_end[t] { next_values[t] } else { carry };
        carry = rewards[t] + gamma * next;
        out[t] = carry;
    }
    out
}

/// The critic's share of an update: its network, optimiser, inputs and
/// (loss sum, steps).
struct CriticSide<'a> {
    net: &'a mut Net,
    opt: &'a mut Adam,
    data: CriticData,
    loss: (f64, usize),
    /// `critic_update = "rust"`: the steps' network and Adam, and the data as vectors.
    dense: Option<(DenseCritic, CriticRows)>,
}

/// The actor's share of an update, handed to the second thread whole.
struct ActorSide<'a> {
    net: &'a mut Net,
    opt: &'a mut Adam,
    data: ActorData,
    stats: ActorStats,
    /// `actor_update = "rust"`: the steps' network and Adam, and the data as vectors.
    dense: Option<(DenseActor, ActorRows)>,
}

/// One pass of value regression over the minibatches of `order`; adds
/// (loss sum, steps) to `acc`.
fn critic_pass(
    critic: &mut Net,
    opt: &mut Adam,
    data: &CriticData,
    order: &[i64],
    cfg: &PpoConfig,
    lr: f64,
    acc: &mut (f64, usize),
) {
    for chunk in order.chunks(cfg.minibatch_size) {
        let idx = Tensor::of_slice(chunk);
        let (v, _, _) = critic.forward_rows(&data.obs, &data.h, &data.c, &idx);
        let loss = (v.view([-1]) - data.ret.index_select(0, &idx)).square().mean(Kind::Float);
        critic.zero_grad();
        loss.backward();
        opt.step_net(critic, lr, cfg.max_grad_norm);
        acc.0 += loss.double_value(&[]);
        acc.1 += 1;
    }
}

/// The clipped surrogate loss -mean(min(r A, clip(r, 1-e, 1+e) A)) and the
/// clip fraction, for a batch of ratios r and advantages A.
pub fn clipped_surrogate(ratio: &Tensor, adv: &Tensor, clip: f64) -> (Tensor, Tensor) {
    let unclipped = ratio * adv;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * adv;
    let loss = -unclipped.min_other(&clipped).mean(Kind::Float);
    let frac = (ratio - 1.0).abs().gt(clip).to_kind(Kind::Float).mean(Kind::Float);
    (loss, frac)
}

/// One pass of the clipped policy objective over the minibatches of
/// `order`, until a minibatch's approximate KL exceeds the threshold.
fn actor_pass(
    actor: &mut Net,
    opt: &mut Adam,
    data: &ActorData,
    order: &[i64],
    cfg: &PpoConfig,
    lr: f64,
    s: &mut ActorStats,
) {
    const HALF_LN_2PI_E: f64 = 1.418_938_533_204_672_7; // 0.5 + 0.5 ln(2 pi)
    if s.stopped {
        return;
    }
    for chunk in order.chunks(cfg.minibatch_size) {
        let idx = Tensor::of_slice(chunk);
        let (mu, _, _) = actor.forward_rows(&data.obs, &data.h, &data.c, &idx);
        let ls = actor.log_sigma();
        let a = data.actions.index_select(0, &idx);
        let z = (a - &mu) * (-ls).exp();
        let logp =
            (z.square() * -0.5 - ls - 0.918_938_533_204_672_7).sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
        let logratio = logp - data.logp_old.index_select(0, &idx);
        let ratio = logratio.exp();
        let mut a_b = data.adv.index_select(0, &idx);
        if cfg.norm_adv && cfg.adv_norm_scope == AdvNormScope::Minibatch && a_b.size()[0] > 1 {
            a_b = (&a_b - a_b.mean(Kind::Float)) / (a_b.std(true) + 1e-8);
        }
        let (pg, clip_frac) = clipped_surrogate(&ratio, &a_b, cfg.clip_coef);
        let entropy = (ls + HALF_LN_2PI_E).sum(Kind::Float);
        let kl = tch::no_grad(|| match cfg.kl_rule {
            KlRule::StopEpoch => ((ratio.shallow_clone() - 1.0) - &logratio).mean(Kind::Float).double_value(&[]),
            KlRule::SkipMinibatch => (-&logratio).mean(Kind::Float).double_value(&[]),
        });
        if cfg.target_kl.is_finite() && kl > cfg.kl_factor * cfg.target_kl {
            s.approx_kl_last = kl;
            match cfg.kl_rule {
                KlRule::StopEpoch => {
                    s.stopped = true;
                    return;
                }
                KlRule::SkipMinibatch => continue,
            }
        }
        let loss = &pg - &entropy * cfg.ent_coef;
        actor.zero_grad();
        loss.backward();
        opt.step_net(actor, lr, cfg.max_grad_norm);
        s.policy_loss += pg.double_value(&[]);
        s.approx_kl += kl;
        s.entropy += entropy.double_value(&[]);
        s.clip_fraction += clip_frac.double_value(&[]);
        s.approx_kl_last = kl;
        s.steps += 1;
    }
}

/// [`actor_pass`] with the steps in plain Rust (`actor_update = "rust"`):
/// the same objective, KL rule and statistics.
fn dense_actor_pass(
    actor: &mut DenseActor,
    rows: &ActorRows,
    order: &[i64],
    cfg: &PpoConfig,
    loss: &PpoLoss,
    lr: f64,
    s: &mut ActorStats,
) {
    if s.stopped {
        return;
    }
    for chunk in order.chunks(cfg.minibatch_size) {
        let e = actor.evaluate(rows, chunk, loss);
        if cfg.target_kl.is_finite() && e.approx_kl > cfg.kl_factor * cfg.target_kl {
            s.approx_kl_last = e.approx_kl;
            match cfg.kl_rule {
                KlRule::StopEpoch => {
                    s.stopped = true;
                    return;
                }
                KlRule::SkipMinibatch => continue,
            }
        }
        actor.apply(lr, cfg.max_grad_norm);
        s.policy_loss += e.policy_loss;
        s.approx_kl += e.approx_kl;
        s.entropy += e.entropy;
        s.clip_fraction += e.clip_fraction;
        s.approx_kl_last = e.approx_kl;
        s.steps += 1;
    }
}
