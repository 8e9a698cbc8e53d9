//! The residual PPO agent on tch (libtorch 1.13), behind the `rl` feature.
//! Acting needs none of it: trained policies run in plain Rust
//! ([`crate::policy`]).
//!
//! - [`ppo`] - the algorithm in one readable file, CleanRL style:
//!   rollouts, GAE, the clipped loss and the update loop.
//! - [`config`] - every hyperparameter with its default, the presets,
//!   loading and checking a config; `acting` - the rollouts' forward
//!   passes; [`buffer`] - recurrent state and the rollout buffer;
//!   [`metrics`] - metrics.csv and the update's sums; `passes` - the
//!   update's passes on one or two threads; [`adam`] - the optimiser.
//! - [`value_norm`] - the running statistics of a normalised critic's targets.
//! - [`health`] - the rules that tell a dead critic or a dying learner
//!   from the metrics.
//! - [`checkpoint`] - saving and restoring the full training state.
//! - [`nets`] - the recurrent actor and critic on flat parameters.
//! - [`policy`] - writing the deployable policy file.
//! - [`bench`] - the `blimpsim bench` PPO figures.
//! - [`blas`] - which BLAS libtorch is running on.

mod acting;
pub mod adam;
pub mod bench;
pub mod blas;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod dense;
pub mod health;
pub mod metrics;
pub mod nets;
mod passes;
pub mod policy;
pub mod ppo;
pub mod value_norm;

pub use ppo::{EpisodeMode, Ppo, PpoConfig, PpoError};

/// Sets libtorch's intra-op and inter-op thread counts (once per process;
/// inter-op can only be set before the first parallel op).
pub fn set_torch_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
    static INTEROP: std::sync::Once = std::sync::Once::new();
    INTEROP.call_once(|| tch::set_num_interop_threads(1));
}
