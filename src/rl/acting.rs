//! How the learner acts in its rollouts: the observations as the networks
//! see them, one batched policy step (means, sampled actions, their
//! log-probabilities, values), through the plain-Rust copies of the
//! networks ([`crate::policy::Network`], refreshed after every update) or,
//! with `rollout_forward = "libtorch"`, the networks themselves.

use super::buffer::{tensor2, to_f32, PolicyStep, Recurrent};
use super::config::RolloutForward;
use super::nets::{gaussian_log_prob, Net};
use super::ppo::Ppo;
use crate::policy::{Network, Scratch};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A network's parameters as the plain-Rust network that acts with them.
pub(super) fn copy(net: &Net) -> Network {
    Network::from_flat(net.shape.clone(), &net.to_vec()).expect("a network's own shape")
}

impl Ppo {
    pub fn zero_state(&self, n: usize) -> Recurrent {
        Recurrent::zeros(n, self.cfg.actor_lstm, self.cfg.critic_lstm)
    }

    /// Observations as the networks see them (normalised if configured).
    pub fn prepare_obs(&self, obs: &[Vec<f64>]) -> Vec<f32> {
        let flat = obs.concat();
        let mut out = vec![0.0f32; flat.len()];
        crate::policy::prepare_obs(self.normalizer.as_ref(), &flat, self.run.obs_dim, &mut out);
        out
    }

    /// Evaluates actor and critic on a batch, advances `state` and samples
    /// actions with `rng` (or takes the means when `rng` is None).
    pub fn policy_step(&self, obs: &[f32], state: &mut Recurrent, rng: Option<&mut ChaCha8Rng>) -> PolicyStep {
        let a_dim = self.run.act_dim;
        let n = obs.len() / self.run.obs_dim;
        let (mean, values) = self.forward(obs, state);
        let log_sigma = self.log_sigma();
        let mut actions = Vec::with_capacity(n);
        let mut logp = Vec::with_capacity(n);
        let mut rng = rng;
        for e in 0..n {
            let m: Vec<f64> = mean[e * a_dim..(e + 1) * a_dim].iter().map(|&x| x as f64).collect();
            let a: Vec<f64> = match rng.as_deref_mut() {
                Some(r) => m
                    .iter()
                    .zip(&log_sigma)
                    .map(|(m, ls)| {
                        let z: f64 = StandardNormal.sample(r);
                        // Round through f32 so the stored sample is the one scored.
                        (m + ls.exp() * z) as f32 as f64
                    })
                    .collect(),
                None => m.clone(),
            };
            logp.push(gaussian_log_prob(&a, &m, &log_sigma));
            actions.push(a);
        }
        PolicyStep { actions, mean, logp, values }
    }

    /// Copies the networks' current parameters into the plain-Rust
    /// networks the rollouts act with (after an update or a restore).
    pub fn refresh_acting_copies(&mut self) {
        self.actor_act = copy(&self.actor);
        self.critic_act = copy(&self.critic);
    }

    /// The actor's means and the critic's values for a batch, advancing `state`.
    pub(super) fn forward(&self, obs: &[f32], state: &mut Recurrent) -> (Vec<f32>, Vec<f64>) {
        let n = obs.len() / self.run.obs_dim;
        match self.cfg.rollout_forward {
            RolloutForward::Rust => {
                let (mut mean, mut v) = (vec![0.0f32; n * self.run.act_dim], vec![0.0f32; n]);
                self.actor_act.step(obs, &mut state.h_pi, &mut state.c_pi, &mut mean, &mut state.scratch);
                self.critic_act.step(obs, &mut state.h_v, &mut state.c_v, &mut v, &mut state.scratch);
                (mean, v.into_iter().map(|o| self.value_stats.denormalise(f64::from(o))).collect())
            }
            RolloutForward::Libtorch => self.libtorch_step(obs, state),
        }
    }

    /// The actor's log-sigma.
    pub(super) fn log_sigma(&self) -> Vec<f64> {
        self.actor_act.log_sigma().iter().map(|&x| f64::from(x)).collect()
    }

    /// (actor means, values) of a batch on libtorch, advancing `state`.
    fn libtorch_step(&self, obs: &[f32], state: &mut Recurrent) -> (Vec<f32>, Vec<f64>) {
        let n = obs.len() / self.run.obs_dim;
        let (hp, hv) = (self.cfg.actor_lstm, self.cfg.critic_lstm);
        tch::no_grad(|| {
            let x = tensor2(obs, self.run.obs_dim);
            let (mu, h, c) = self.actor.forward(&x, &tensor2(&state.h_pi, hp), &tensor2(&state.c_pi, hp));
            let (v, h2, c2) = self.critic.forward(&x, &tensor2(&state.h_v, hv), &tensor2(&state.c_v, hv));
            h.view([-1]).copy_data(&mut state.h_pi, n * hp);
            c.view([-1]).copy_data(&mut state.c_pi, n * hp);
            h2.view([-1]).copy_data(&mut state.h_v, n * hv);
            c2.view([-1]).copy_data(&mut state.c_v, n * hv);
            (to_f32(&mu), to_f32(&v).into_iter().map(|o| self.value_stats.denormalise(f64::from(o))).collect())
        })
    }

    /// V of each (environment, final observation) from that environment's
    /// critic state after the step: the bootstrap of a truncation.
    pub(super) fn final_values(&self, finals: &[(usize, Vec<f64>)], state: &Recurrent) -> Vec<(usize, f64)> {
        if finals.is_empty() {
            return Vec::new();
        }
        let hv = self.cfg.critic_lstm;
        let obs: Vec<Vec<f64>> = finals.iter().map(|(_, o)| o.clone()).collect();
        let x = self.prepare_obs(&obs);
        let (mut h, mut c) = (Vec::new(), Vec::new());
        for &(e, _) in finals {
            h.extend_from_slice(&state.h_v[e * hv..(e + 1) * hv]);
            c.extend_from_slice(&state.c_v[e * hv..(e + 1) * hv]);
        }
        let values = self.value_of(&x, &h, &c);
        finals.iter().map(|&(e, _)| e).zip(values).collect()
    }

    /// V of `obs` from the given recurrent critic state (no state update).
    pub(super) fn value_of(&self, obs: &[f32], h_v: &[f32], c_v: &[f32]) -> Vec<f64> {
        if self.cfg.rollout_forward == RolloutForward::Rust {
            let (mut h, mut c, mut v) = (h_v.to_vec(), c_v.to_vec(), vec![0.0f32; obs.len() / self.run.obs_dim]);
            self.critic_act.step(obs, &mut h, &mut c, &mut v, &mut Scratch::default());
            return v.into_iter().map(|o| self.value_stats.denormalise(f64::from(o))).collect();
        }
        tch::no_grad(|| {
            let (v, _, _) = self.critic.forward(
                &tensor2(obs, self.run.obs_dim),
                &tensor2(h_v, self.cfg.critic_lstm),
                &tensor2(c_v, self.cfg.critic_lstm),
            );
            to_f32(&v).into_iter().map(|o| self.value_stats.denormalise(f64::from(o))).collect()
        })
    }
}
