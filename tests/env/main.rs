//! The environments: blimp navigation task, TurtleSim, the action mixer, vectorised runs.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod blimp_nav;
mod blimp_task;
mod mixer;
mod turtle;
mod vector;
