//! Support shared by every test suite (each suite includes this module with
//! `#[path = "../common/mod.rs"] mod common;` and uses the parts it needs).
//!
//! - [`control`] - pointwise transfer-function algebra and the paper's designs.
//! - [`env`] - small controllers and a kinematic blimp stand-in.
//! - [`log`] - a deterministic synthetic flight for the log tests.
//! - here: scratch paths, the CLI binary, the bundled model.
#![allow(dead_code)]

pub mod control;
pub mod env;
pub mod log;

use blimpsim::mujoco::Model;
use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;

/// `name` inside the scratch folder `dir` of the target directory (created).
pub fn tmp_in(dir: &str, name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// An empty scratch folder `dir/name` (whatever an earlier run left is removed).
pub fn fresh_dir(dir: &str, name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(dir).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `blimpsim` binary, run from the package root (where `models/` lives),
/// with the training binary of this build (so it never reaches for cargo,
/// whose `CARGO` the tests inherit).
pub fn blimpsim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_blimpsim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    match option_env!("CARGO_BIN_EXE_blimpsim-train") {
        Some(t) => c.env("BLIMPSIM_TRAIN", t),
        None => c.env_remove("CARGO"),
    };
    c
}

/// The bundled blimp model.
pub fn blimp_model() -> Arc<Model> {
    Arc::new(Model::from_xml_path(blimpsim::physics::default_model_path()).expect("bundled model loads"))
}
