//! The deployable part of a learner: `policy.pt` (actor weights, normaliser
//! and run description, no critic or optimiser), which [`crate::policy`]
//! reads and runs without libtorch.

use super::checkpoint::{write_atomically, CheckpointMeta, CHECKPOINT_FORMAT};
use super::ppo::{Ppo, PpoError};
use crate::policy::{Network, Policy, POLICY_FILE};
use std::path::Path;
use tch::Tensor;

/// Writes the deployable part of a learner to `dir/policy.pt`.
pub fn save_policy(ppo: &Ppo, dir: &Path) -> Result<(), PpoError> {
    let meta = CheckpointMeta {
        format: CHECKPOINT_FORMAT,
        config_toml: ppo.cfg.to_toml(),
        run: ppo.run.clone(),
        epochs_done: ppo.epochs_done,
        actor_adam_steps: 0,
        critic_adam_steps: 0,
        normalizer: ppo.normalizer.clone(),
        value_stats: ppo.value_stats,
        metrics: Vec::new(),
        sim_s: 0.0,
        update_s: 0.0,
        wall_s: 0.0,
    };
    let bytes = serde_json::to_vec(&meta)
        .map_err(|e| PpoError::Checkpoint { path: dir.display().to_string(), message: e.to_string() })?;
    let named = [("actor", ppo.actor.flat.shallow_clone()), ("meta", Tensor::of_slice(&bytes))];
    write_atomically(&dir.join(POLICY_FILE), |tmp| Tensor::save_multi(&named, tmp))
}

/// The learner's current actor as a torch-free [`Policy`].
pub fn current_policy(ppo: &Ppo) -> Policy {
    let actor = Network::from_flat(ppo.actor.shape.clone(), &ppo.actor.to_vec()).expect("the actor's own shape");
    Policy::from_parts(ppo.run.clone(), ppo.cfg.to_toml(), actor, ppo.normalizer.clone())
}
