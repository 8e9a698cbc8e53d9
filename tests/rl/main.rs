//! PPO: GAE, loss, checkpoints, training runs, the RL-facing environment terms, libtorch smoke,
//! and the torch-free policy forward pass against libtorch's.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod dense;
mod env;
mod health;
mod policy;
mod ppo;
mod presets;
mod torch;
mod value_norm;
