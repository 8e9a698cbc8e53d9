//! The residual PPO agent on tch (libtorch 1.13), behind the `rl` feature.
//! Acting needs none of it: trained policies run in plain Rust
//! ([`crate::policy`]).
//!
//! - [`ppo`] - the config, GAE, the clipped loss, rollouts and updates
//!   (one readable file, CleanRL style).
//! - [`checkpoint`] - saving and restoring the full training state.
//! - [`nets`] - the recurrent actor and critic, flat parameters, Adam.
//! - [`policy`] - writing the deployable policy file.
//! - [`bench`] - the `blimpsim bench` PPO figures.
//! - [`blas`] - which BLAS libtorch is running on.

pub mod bench;
pub mod blas;
pub mod checkpoint;
pub mod nets;
pub mod policy;
pub mod ppo;

pub use ppo::{EpisodeMode, Ppo, PpoConfig, PpoError};

/// Sets libtorch's intra-op and inter-op thread counts (once per process;
/// inter-op can only be set before the first parallel op).
pub fn set_torch_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
    static INTEROP: std::sync::Once = std::sync::Once::new();
    INTEROP.call_once(|| tch::set_num_interop_threads(1));
}
