//! The PPO figures of `blimpsim bench`, with the paper's blimp networks:
//! - `ppo_inference_steps_per_s`: actor + critic forward and sampling for
//!   7 environments batched, in env-steps/s;
//! - `ppo_update_samples_per_s`: one critic and one actor gradient step on
//!   a 128-sample minibatch, in samples/s, on one thread (the anchor's
//!   setting);
//! - `ppo_update_2threads_samples_per_s`: the same over 4 passes with the
//!   actor's pass beside the critic's next (`update_threads = 2`, what
//!   training uses);
//! - `ppo_rollout_steps_per_s`: env-steps/s of a rollout through the given
//!   vectorised runner with the policy in the loop;
//! - `policy_forward_tch_us`: the bundled blimp actor's forward pass for one
//!   batched step of 7 environments on tch, the figure
//!   `crate::policy::bench` measures in plain Rust on the same inputs.

use super::buffer::Buffer;
use super::ppo::{Ppo, PpoConfig, PpoError, RunInfo};
use crate::env::api::Env;
use crate::env::vector::VecEnv;
use crate::env::EnvKind;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// A learner with the paper's blimp networks (obs 8, actions 4) for timing.
pub fn blimp_learner(num_envs: usize) -> Result<Ppo, super::PpoError> {
    let mut cfg = PpoConfig::paper(EnvKind::Blimp);
    cfg.num_envs = num_envs;
    cfg.epoch_steps = 256;
    cfg.steps_per_env = 256;
    cfg.update_epochs = 1;
    let run = RunInfo {
        env: "blimp".into(),
        base: "hinf".into(),
        q_dist: "uniform:0,1".into(),
        seed: 0,
        obs_dim: 8,
        act_dim: 4,
    };
    Ppo::new(cfg, run)
}

/// (inference env-steps/s, update samples/s on one thread, on two), best
/// of `rounds`, with libtorch on `torch_threads` threads.
pub fn network_rates(rounds: usize, torch_threads: usize) -> Result<(f64, f64, f64), super::PpoError> {
    super::set_torch_threads(torch_threads);
    let n = 7;
    let ppo = blimp_learner(n)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let obs: Vec<f32> = (0..n * 8).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
    let mut state = ppo.zero_state(n);
    let (mut inf, mut upd, mut upd2) = (0.0f64, 0.0f64, 0.0f64);
    let mut ppo = ppo;
    for _ in 0..rounds.max(1) {
        let steps = 2000;
        let t = Instant::now();
        for _ in 0..steps {
            std::hint::black_box(ppo.policy_step(&obs, &mut state, Some(&mut rng)));
        }
        inf = inf.max((steps * n) as f64 / t.elapsed().as_secs_f64());
        let (samples, secs) = ppo.bench_update(128, 40, 1, 1)?;
        upd = upd.max(samples as f64 / secs);
        let (samples, secs) = ppo.bench_update(128, 20, 4, 2)?;
        upd2 = upd2.max(samples as f64 / secs);
    }
    Ok((inf, upd, upd2))
}

/// Env-steps/s of `steps` rollout steps through `envs` with the blimp
/// policy sampling actions (no update).
pub fn rollout_rate<E: Env + 'static>(envs: &mut VecEnv<E>, steps: usize, seed: u64) -> Result<f64, super::PpoError> {
    let n = envs.num_envs();
    let ppo = blimp_learner(n)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obs = envs.reset(seed)?;
    let mut state = ppo.zero_state(n);
    let t = Instant::now();
    for _ in 0..steps {
        let x = ppo.prepare_obs(&obs);
        let step = ppo.policy_step(&x, &mut state, Some(&mut rng));
        obs = envs.step(&step.actions)?.into_iter().map(|r| r.observation).collect();
    }
    Ok((steps * n) as f64 / t.elapsed().as_secs_f64())
}

/// Microseconds per batched step of the bundled blimp actor on tch (the
/// inputs of [`crate::policy::bench`], the state carried, the outputs
/// copied back as a rollout does), best of `rounds`.
pub fn tch_forward_us(rounds: usize) -> Result<f64, super::PpoError> {
    use crate::policy::bench::{inputs, ROWS, STEPS};
    let file = crate::policy::default_policy_dir("physical-blimp-hinf-ppo").join(crate::policy::POLICY_FILE);
    let (meta, tensors) = super::checkpoint::read_checkpoint(&file)?;
    let cfg = PpoConfig::from_toml_str(EnvKind::Blimp, &meta.config_toml, &file.display().to_string())?;
    let shape = cfg.actor_shape(meta.run.obs_dim, meta.run.act_dim);
    let flat = tensors.iter().find(|(k, _)| k == "actor").map(|(_, t)| super::buffer::to_f32(t)).unwrap_or_default();
    let net = super::nets::Net::from_flat(shape.clone(), &flat)
        .map_err(|message| super::PpoError::Checkpoint { path: file.display().to_string(), message })?;
    let (d, hn) = (shape.input, shape.lstm);
    let xs: Vec<Vec<f32>> = (0..16).map(|t| inputs(d, t)).collect();
    let (mut h, mut c) = (vec![0.0f32; ROWS * hn], vec![0.0f32; ROWS * hn]);
    let mut mean = vec![0.0f32; ROWS * shape.output];
    let rows = |v: &[f32], cols: usize| tch::Tensor::of_slice(v).view([(v.len() / cols) as i64, cols as i64]);
    let mut best = f64::INFINITY;
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        tch::no_grad(|| {
            for k in 0..STEPS {
                let (mu, h2, c2) = net.forward(&rows(&xs[k % xs.len()], d), &rows(&h, hn), &rows(&c, hn));
                h2.view([-1]).copy_data(&mut h, ROWS * hn);
                c2.view([-1]).copy_data(&mut c, ROWS * hn);
                mu.view([-1]).copy_data(&mut mean, ROWS * shape.output);
                std::hint::black_box(&mean);
            }
        });
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / STEPS as f64);
    }
    Ok(best)
}

/// The PPO figures as (name, value, unit), best of `rounds`: the
/// rollout through `envs` (7 blimp environments for the reported figure).
pub fn figures<E: Env + 'static>(
    envs: &mut VecEnv<E>,
    rounds: usize,
) -> Result<Vec<(&'static str, f64, &'static str)>, super::PpoError> {
    let (inf, upd, upd2) = network_rates(rounds, 1)?;
    let forward_us = tch_forward_us(rounds)?;
    let mut roll = 0.0f64;
    for r in 0..rounds.max(1) {
        roll = roll.max(rollout_rate(envs, 300, r as u64)?);
    }
    Ok(vec![
        ("ppo_rollout_steps_per_s", roll, "env-steps/s"),
        ("ppo_inference_steps_per_s", inf, "env-steps/s"),
        ("ppo_update_samples_per_s", upd, "samples/s"),
        ("ppo_update_2threads_samples_per_s", upd2, "samples/s"),
        ("policy_forward_tch_us", forward_us, "us/step"),
    ])
}

impl Ppo {
    /// Times `passes` update passes over `batches` minibatches of
    /// `minibatch` synthetic samples (no KL stop) with `threads` update
    /// threads; returns (samples trained on, seconds).
    pub fn bench_update(
        &mut self,
        minibatch: usize,
        batches: usize,
        passes: usize,
        threads: usize,
    ) -> Result<(usize, f64), PpoError> {
        let m = minibatch * batches;
        let (d, a, hp, hv) = (self.run.obs_dim, self.run.act_dim, self.cfg.actor_lstm, self.cfg.critic_lstm);
        let wave = |n: usize, k: f32| (0..n).map(|i| (i as f32 * k).sin() * 0.5).collect::<Vec<f32>>();
        let buf = Buffer {
            obs: wave(m * d, 0.37),
            h_pi: wave(m * hp, 0.11),
            c_pi: wave(m * hp, 0.13),
            h_v: wave(m * hv, 0.17),
            c_v: wave(m * hv, 0.19),
            actions: wave(m * a, 0.23),
            logp: vec![-3.0; m],
            values: vec![0.0; m],
            rewards: vec![0.0; m],
            next_values: vec![0.0; m],
            episode_end: vec![false; m],
        };
        let adv: Vec<f64> = (0..m).map(|i| ((i as f64) * 0.7).sin()).collect();
        let ret: Vec<f64> = (0..m).map(|i| ((i as f64) * 0.3).cos()).collect();
        let saved = self.cfg.clone();
        self.cfg.update_epochs = passes;
        self.cfg.update_threads = threads;
        self.cfg.minibatch_size = minibatch;
        self.cfg.target_kl = f64::INFINITY;
        self.cfg.recompute_advantages = false;
        let t = std::time::Instant::now();
        let r = self.update(&buf, adv, ret, 0);
        let secs = t.elapsed().as_secs_f64();
        self.cfg = saved;
        r.map(|_| (m * passes, secs))
    }
}
