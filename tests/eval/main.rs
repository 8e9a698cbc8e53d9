//! End to end: fly, the coil protocol, identification, sweeps and rendering.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod coil;
mod fly;
mod identify;
mod plants;
mod render;
mod slurm;
mod sweep;
