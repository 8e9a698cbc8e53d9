//! LTI blocks, Riccati, H-infinity synthesis, the paper's designs and the runtime controllers.
//!
//! One test binary per layer (one link instead of one per file); each file is a module.

#[path = "../common/mod.rs"]
mod common;

mod c2d;
mod hinfsyn;
mod lti;
mod norm;
mod pade;
mod paper;
mod riccati;
mod runtime;
