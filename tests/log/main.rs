//! MCAP run logs: round trip, schema, truncation, damage, kill, replay CLI, Python reader.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod damage;
mod env;
mod kill;
mod python;
mod roundtrip;
mod schema;
mod truncation;
