//! blimpsim: autonomous-blimp simulation on MuJoCo 2.2.2 with H-infinity
//! base controllers and residual reinforcement learning.

// `unsafe` lives in mujoco-sys and `mod mujoco` only; everything else is safe Rust.
#![deny(unsafe_code)]

pub mod control;
pub mod env;
pub mod eval;
pub mod info;
pub mod log;
#[allow(unsafe_code)]
pub mod mujoco;
pub mod physics;
pub mod policy;
pub mod render;
#[cfg(feature = "rl")]
pub mod rl;
pub mod text;
