//! The command line: info, synth, physics-check, bench and the training binary.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod info;
mod launch;
mod physics;
mod synth;
