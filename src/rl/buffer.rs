//! The rollout's storage: the recurrent state of both networks per
//! environment, the step-major buffer of an epoch, and the buffer as the
//! update's tensors.

use crate::policy::Scratch;
use tch::Tensor;

/// Per-environment recurrent state of both networks.
pub struct Recurrent {
    n: usize,
    pub h_pi: Vec<f32>,
    pub c_pi: Vec<f32>,
    pub h_v: Vec<f32>,
    pub c_v: Vec<f32>,
    /// The plain-Rust forward pass's buffers.
    pub(super) scratch: Scratch,
}

impl Recurrent {
    /// The state of `n` environments at the start of their episodes.
    pub fn zeros(n: usize, actor_lstm: usize, critic_lstm: usize) -> Self {
        Self {
            n,
            h_pi: vec![0.0; n * actor_lstm],
            c_pi: vec![0.0; n * actor_lstm],
            h_v: vec![0.0; n * critic_lstm],
            c_v: vec![0.0; n * critic_lstm],
            scratch: Scratch::default(),
        }
    }

    /// Zeroes the state of environment `e` only (its episode ended).
    pub fn reset_env(&mut self, e: usize) {
        let hp = self.h_pi.len() / self.envs();
        let hv = self.h_v.len() / self.envs();
        self.h_pi[e * hp..(e + 1) * hp].fill(0.0);
        self.c_pi[e * hp..(e + 1) * hp].fill(0.0);
        self.h_v[e * hv..(e + 1) * hv].fill(0.0);
        self.c_v[e * hv..(e + 1) * hv].fill(0.0);
    }
    fn envs(&self) -> usize {
        self.n.max(1)
    }
}

/// The rollout buffer, step-major: index t * num_envs + e.
#[derive(Default)]
pub(super) struct Buffer {
    pub obs: Vec<f32>,
    pub h_pi: Vec<f32>,
    pub c_pi: Vec<f32>,
    pub h_v: Vec<f32>,
    pub c_v: Vec<f32>,
    pub actions: Vec<f32>,
    pub logp: Vec<f64>,
    pub values: Vec<f64>,
    pub rewards: Vec<f64>,
    pub next_values: Vec<f64>,
    pub episode_end: Vec<bool>,
}

impl Buffer {
    /// A step's inputs: the observations as the networks see them and the
    /// recurrent state before the step.
    pub fn push_inputs(&mut self, obs: &[f32], state: &Recurrent) {
        self.obs.extend_from_slice(obs);
        self.h_pi.extend_from_slice(&state.h_pi);
        self.c_pi.extend_from_slice(&state.c_pi);
        self.h_v.extend_from_slice(&state.h_v);
        self.c_v.extend_from_slice(&state.c_v);
    }

    /// A step's sampled actions (as f32, the precision they were scored
    /// at), their log-probabilities and the values.
    pub fn push_step(&mut self, step: &PolicyStep) {
        for a in &step.actions {
            self.actions.extend(a.iter().map(|&v| v as f32));
        }
        self.logp.extend_from_slice(&step.logp);
        self.values.extend_from_slice(&step.values);
    }

    /// The buffer as the update's tensors: the critic's (with the returns)
    /// and the actor's (with the advantages), for observations of `d`,
    /// actions of `a` and LSTMs of `hp` (actor) and `hv` (critic) units.
    pub fn update_data(
        &self,
        d: usize,
        a: usize,
        hp: usize,
        hv: usize,
        adv: &[f64],
        ret: &[f64],
    ) -> (CriticData, ActorData) {
        let critic = CriticData {
            obs: tensor2(&self.obs, d),
            h: tensor2(&self.h_v, hv),
            c: tensor2(&self.c_v, hv),
            ret: f32_tensor(ret),
        };
        let actor = ActorData {
            obs: tensor2(&self.obs, d),
            h: tensor2(&self.h_pi, hp),
            c: tensor2(&self.c_pi, hp),
            actions: tensor2(&self.actions, a),
            logp_old: f32_tensor(&self.logp),
            adv: f32_tensor(adv),
        };
        (critic, actor)
    }
}

/// Every `stride`-th row of a step-major buffer: observations of `d` and
/// each network's LSTM state before the step, as tensors.
pub(super) struct SampledRows {
    pub obs: Tensor,
    pub h_pi: Tensor,
    pub c_pi: Tensor,
    pub h_v: Tensor,
    pub c_v: Tensor,
}

impl Buffer {
    /// At most `max_rows` rows, evenly spaced (the first included).
    pub fn sample_rows(&self, d: usize, hp: usize, hv: usize, max_rows: usize) -> SampledRows {
        let m = self.obs.len() / d.max(1);
        let stride = m.div_ceil(max_rows.max(1)).max(1);
        let take = |v: &[f32], cols: usize| {
            let rows: Vec<f32> = v.chunks_exact(cols).step_by(stride).flatten().copied().collect();
            tensor2(&rows, cols)
        };
        SampledRows {
            obs: take(&self.obs, d),
            h_pi: take(&self.h_pi, hp),
            c_pi: take(&self.c_pi, hp),
            h_v: take(&self.h_v, hv),
            c_v: take(&self.c_v, hv),
        }
    }
}

/// Rows of `cols` values as a [rows, cols] tensor.
pub(super) fn tensor2(v: &[f32], cols: usize) -> Tensor {
    Tensor::of_slice(v).view([(v.len() / cols.max(1)) as i64, cols as i64])
}

pub(crate) fn to_f32(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::from(&t.contiguous())
}

/// f64 values as an f32 tensor.
pub(super) fn f32_tensor(v: &[f64]) -> Tensor {
    Tensor::of_slice(&v.iter().map(|&x| x as f32).collect::<Vec<_>>())
}

/// Output of one batched policy evaluation.
pub struct PolicyStep {
    pub actions: Vec<Vec<f64>>,
    pub mean: Vec<f32>,
    pub logp: Vec<f64>,
    pub values: Vec<f64>,
}

/// The critic's inputs to the update, read only by the thread training it.
pub(super) struct CriticData {
    pub obs: Tensor,
    pub h: Tensor,
    pub c: Tensor,
    pub ret: Tensor,
}

/// The actor's inputs to the update (`adv` is rewritten between passes
/// when `recompute_advantages` is on).
pub(super) struct ActorData {
    pub obs: Tensor,
    pub h: Tensor,
    pub c: Tensor,
    pub actions: Tensor,
    pub logp_old: Tensor,
    pub adv: Tensor,
}
