//! The command line: info, synth, physics-check and bench.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod info;
mod physics;
mod synth;
