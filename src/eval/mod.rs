//! Evaluation: flying test episodes, metrics, sweeps and tables.
//!
//! This layer sits on top of everything else (env, control, policy, rl); the
//! CLI is a thin wrapper around it. Training ([`train`]) needs the `rl`
//! feature; everything else runs without libtorch.

pub mod bench;
pub mod controllers;
pub mod fly;
pub mod identify;
pub mod linearised;
pub mod logged;
pub mod sweep;
#[cfg(feature = "rl")]
pub mod train;
