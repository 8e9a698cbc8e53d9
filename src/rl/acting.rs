//! The rollouts' forward passes: the plain-Rust copies of the networks
//! ([`crate::policy::Network`], refreshed after every update) or, with
//! `rollout_forward = "libtorch"`, the networks themselves.

use super::buffer::{tensor2, to_f32, Recurrent};
use super::nets::Net;
use super::ppo::{Ppo, RolloutForward};
use crate::policy::{Network, Scratch};

/// A network's parameters as the plain-Rust network that acts with them.
pub(super) fn copy(net: &Net) -> Network {
    Network::from_flat(net.shape.clone(), &net.to_vec()).expect("a network's own shape")
}

impl Ppo {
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
                (mean, v.into_iter().map(f64::from).collect())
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
            (to_f32(&mu), to_f32(&v).into_iter().map(f64::from).collect())
        })
    }

    /// V of `obs` from the given recurrent critic state (no state update).
    pub(super) fn value_of(&self, obs: &[f32], h_v: &[f32], c_v: &[f32]) -> Vec<f64> {
        if self.cfg.rollout_forward == RolloutForward::Rust {
            let (mut h, mut c, mut v) = (h_v.to_vec(), c_v.to_vec(), vec![0.0f32; obs.len() / self.run.obs_dim]);
            self.critic_act.step(obs, &mut h, &mut c, &mut v, &mut Scratch::default());
            return v.into_iter().map(f64::from).collect();
        }
        tch::no_grad(|| {
            let (v, _, _) = self.critic.forward(
                &tensor2(obs, self.run.obs_dim),
                &tensor2(h_v, self.cfg.critic_lstm),
                &tensor2(c_v, self.cfg.critic_lstm),
            );
            to_f32(&v).into_iter().map(f64::from).collect()
        })
    }
}
