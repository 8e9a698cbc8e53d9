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
//!   `crate::policy::bench` measures in plain Rust on the same inputs;
//! - `ppo_update_gflops`, `ppo_update_2threads_gflops`: the two update
//!   rates times the update's floating-point work per sample
//!   ([`update_flops_per_sample`]);
//! - `sgemm_peak_gflops` (one 1024^3 sgemm through libtorch's BLAS on one
//!   thread), `sgemm_peak_2threads_gflops` (one on each of two threads at
//!   once) and `sgemm_critic_gates_gflops` (the critic's LSTM gate product
//!   of a 128-sample minibatch, [128 x 204] x [204 x 784]): the limits the
//!   update is measured against, as ratios;
//! - `projected_training_s`: the wall time of a training at the default
//!   preset's scale (7 x 864 000 blimp steps, 450 epochs of 20 passes over
//!   13 440 samples) from the rollout and two-thread update rates.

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
    let mut cfg = PpoConfig::default_preset(EnvKind::Blimp);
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

/// Floating-point operations of one sample in one update pass: the
/// critic's and the actor's forward and backward (multiply-adds as 2;
/// the activations and Adam, linear in the parameters, left out). The
/// forward of a layer of k inputs and n outputs is 2kn; its backward 2kn
/// for the weights' gradient plus 2kn for its input's, except the LSTM
/// gate layer, whose input (observation and stored state) needs none.
pub fn update_flops_per_sample(cfg: &PpoConfig, obs_dim: usize, act_dim: usize) -> f64 {
    let net = |shape: crate::policy::NetShape| {
        let mut layers = vec![(shape.input + shape.lstm, 4 * shape.lstm)];
        let mut prev = shape.lstm;
        for &h in &shape.hidden {
            layers.push((prev, h));
            prev = h;
        }
        layers.push((prev, shape.output));
        let gemm = |&(k, n): &(usize, usize)| 2.0 * (k * n) as f64;
        let forward: f64 = layers.iter().map(gemm).sum();
        let input_grads: f64 = layers[1..].iter().map(gemm).sum();
        2.0 * forward + input_grads
    };
    net(cfg.critic_shape(obs_dim)) + net(cfg.actor_shape(obs_dim, act_dim))
}

/// GFLOP/s of a [m x k] x [k x n] sgemm through libtorch (its BLAS) on
/// `threads` threads at once, each its own product, best of `rounds`.
pub fn sgemm_gflops(m: usize, k: usize, n: usize, threads: usize, rounds: usize) -> f64 {
    let once = || {
        let a = tch::Tensor::randn(&[m as i64, k as i64], (tch::Kind::Float, tch::Device::Cpu));
        let b = tch::Tensor::randn(&[k as i64, n as i64], (tch::Kind::Float, tch::Device::Cpu));
        // The product is written into one buffer, as the update's are.
        let out = a.mm(&b);
        // Enough repetitions for about 0.2 s on a 50 GFLOP/s core.
        let reps = ((1e10 / (2.0 * (m * k * n) as f64)) as usize).clamp(1, 100_000);
        let t = Instant::now();
        for _ in 0..reps {
            let _ = a.mm_out(&out, &b);
        }
        std::hint::black_box(&out);
        2.0 * (m * k * n * reps) as f64 / t.elapsed().as_secs_f64() / 1e9
    };
    let mut best = 0.0f64;
    for _ in 0..rounds.max(1) {
        let total: f64 = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads.max(1)).map(|_| scope.spawn(once)).collect();
            workers.into_iter().map(|w| w.join().unwrap_or(0.0)).sum()
        });
        best = best.max(total);
    }
    best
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
    let cfg = PpoConfig::default_preset(EnvKind::Blimp);
    let flops = update_flops_per_sample(&cfg, 8, 4);
    let peak = sgemm_gflops(1024, 1024, 1024, 1, rounds);
    let peak2 = sgemm_gflops(1024, 1024, 1024, 2, rounds);
    let gates = sgemm_gflops(128, 8 + cfg.critic_lstm, 4 * cfg.critic_lstm, 1, rounds);
    // The default preset's training: every epoch's rollout, then its passes.
    let steps = (cfg.epochs() * cfg.epoch_steps * cfg.num_envs) as f64;
    let sample_passes = steps * cfg.update_epochs as f64;
    let projected = steps / roll + sample_passes / upd2;
    Ok(vec![
        ("ppo_rollout_steps_per_s", roll, "env-steps/s"),
        ("ppo_inference_steps_per_s", inf, "env-steps/s"),
        ("ppo_update_samples_per_s", upd, "samples/s"),
        ("ppo_update_2threads_samples_per_s", upd2, "samples/s"),
        ("policy_forward_tch_us", forward_us, "us/step"),
        ("ppo_update_mflop_per_sample", flops / 1e6, "MFLOP"),
        ("ppo_update_gflops", upd * flops / 1e9, "GFLOP/s"),
        ("ppo_update_2threads_gflops", upd2 * flops / 1e9, "GFLOP/s"),
        ("sgemm_peak_gflops", peak, "GFLOP/s"),
        ("sgemm_peak_2threads_gflops", peak2, "GFLOP/s"),
        ("sgemm_critic_gates_gflops", gates, "GFLOP/s"),
        ("projected_training_s", projected, "s"),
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
