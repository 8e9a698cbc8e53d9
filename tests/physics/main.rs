//! The MuJoCo wrapper and the blimp plant: loading, stepping, forces, signs, scenarios.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod blimp;
mod mujoco;
mod plants;
mod scenarios;
mod signs;
